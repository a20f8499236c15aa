//! Contacts as MuJoCo's collision gives them: the candidates found once per action, the pairs' cheap
//! lower bounds, the points kept per pair, and the contact filter.

use super::{Robot, SoftConstraint};
use crate::Named;
use rapier3d::parry::bounding_volume::BoundingSphere;
use rapier3d::parry::query::sat::cuboid_cuboid_find_local_separating_normal_oneway;
use rapier3d::parry::query::{ContactManifold, DefaultQueryDispatcher, PersistentQueryDispatcher};
use rapier3d::prelude::{
    CoefficientCombineRule, Collider, ColliderHandle, PairFilterContext, PhysicsHooks, PhysicsWorld, Pose,
    RigidBodyHandle, RigidBodySet, Shape, SolverFlags, Vector,
};
use std::collections::HashSet;
use std::sync::{Mutex, MutexGuard, PoisonError};

/// How far beyond the contact margin a convex pair must be apart along its last separating axis for
/// its contact test to be skipped: far above GJK's tolerance, so a skipped pair is one whose test would
/// have given no point within the margin.
pub(super) const SEPARATION_SLACK: f32 = 1e-4;

/// A lower bound on the distance between two convex shapes, `shape2` at `pos12` in `shape1`'s frame:
/// their gap along the unit `axis` (in that frame, from 1 toward 2), negative where they overlap along
/// it. Two support points, where the contact test runs GJK: most convex pairs of the Fetch scene
/// (the arm's hulls near each other and the robot's body) stay apart step after step, and the axis
/// their last test ended on still separates them.
pub(super) fn gap_along(axis: Vector, pos12: &Pose, shape1: &dyn Shape, shape2: &dyn Shape) -> f32 {
    let (Some(g1), Some(g2)) = (shape1.as_support_map(), shape2.as_support_map()) else {
        return f32::NEG_INFINITY;
    };
    g2.support_point(pos12, -axis).dot(axis) - g1.local_support_point(axis).dot(axis)
}

/// The local bounding sphere of `collider` (handle `handle`), computed once and kept in `spheres`:
/// the colliders' shapes do not change.
pub(super) fn bounding_sphere(
    spheres: &mut Vec<Option<BoundingSphere>>,
    handle: ColliderHandle,
    collider: &Collider,
) -> BoundingSphere {
    let index = handle.into_raw_parts().0 as usize;
    if spheres.len() <= index {
        spheres.resize(index + 1, None);
    }
    *spheres[index].get_or_insert_with(|| collider.shape().compute_local_bounding_sphere())
}

/// Keeps, of rapier's full manifolds of a pair, the points MuJoCo's collision gives it: every point of
/// two boxes (`mjc_BoxBox`), the one deepest point of any other convex pair (`mjc_Convex` without
/// `mjENBL_MULTICCD`, which the Fetch tasks leave off).
pub(super) fn keep_mujocos_points(manifolds: &mut [ContactManifold<(), ()>], both_boxes: bool) {
    if both_boxes {
        return;
    }
    let mut deepest: Option<(usize, usize, f32)> = None;
    for (m, manifold) in manifolds.iter().enumerate() {
        for (k, point) in manifold.points.iter().enumerate() {
            if deepest.is_none_or(|(_, _, d)| point.dist < d) {
                deepest = Some((m, k, point.dist));
            }
        }
    }
    for (m, manifold) in manifolds.iter_mut().enumerate() {
        match deepest {
            Some((dm, k, _)) if dm == m => {
                manifold.points.swap(0, k);
                manifold.points.truncate(1);
            }
            _ => manifold.points.clear(),
        }
    }
}

/// One contact point: its position (midway between the two surfaces), the normal from the first shape
/// toward the second, and the signed distance along it (negative when they overlap).
#[derive(Clone, Copy, Debug)]
pub(super) struct PointContact {
    pub(super) point: Vector,
    pub(super) normal: Vector,
    pub(super) dist: f32,
}

/// The contact of a cylinder's cap rim with a face of a box, from the true cylinder: the rim point
/// deepest toward the face, as MuJoCo's convex collision finds it. parry approximates a cylinder's cap
/// by a square turned toward the contact normal, and for a puck tilted by milliradians (where the rim's
/// depths differ by micrometres) the corner it returns wanders around the rim from step to step: a puck
/// rocking on its rim point precessed where MuJoCo's rocks in a plane (docs/physics.md). `None`
/// unless `shape1` and `shape2` are a cylinder and a cuboid (either order) with the cylinder's axis
/// within 30 degrees of the face's normal and its deepest rim point over the face.
pub(super) fn cylinder_cap_on_box_face(
    shape1: &dyn Shape,
    pose1: &Pose,
    shape2: &dyn Shape,
    pose2: &Pose,
) -> Option<PointContact> {
    let (cylinder, cylinder_pose, cuboid, box_pose, box_first) = match (shape1.as_cylinder(), shape2.as_cuboid()) {
        (Some(c), Some(b)) => (c, pose1, b, pose2, false),
        _ => (shape2.as_cylinder()?, pose2, shape1.as_cuboid()?, pose1, true),
    };
    let to_box = box_pose.inverse();
    let half = cuboid.half_extents;
    // The face the cylinder's centre lies farthest beyond.
    let centre = to_box * cylinder_pose.translation;
    let k = (0..3).max_by(|&a, &b| (centre[a].abs() - half[a]).total_cmp(&(centre[b].abs() - half[b])))?;
    let mut face_normal = Vector::ZERO;
    face_normal[k] = centre[k].signum();
    let outward = box_pose.rotation * face_normal;
    // rapier's cylinders stand along their local y.
    let axis = cylinder_pose.rotation * Vector::Y;
    let along = -outward.dot(axis);
    // The direction toward the face across the axis, made normal to the axis again (f32 rounding), and
    // none for a cap within 10 µrad of flat: its rim is level to a quarter of a micrometre.
    let radial = -outward - axis * along;
    let radial = radial - axis * radial.dot(axis);
    if along.abs() < 0.866 || radial.length() < 1e-5 {
        return None;
    }
    let deepest = cylinder_pose.translation
        + axis * (cylinder.half_height * along.signum())
        + radial * (cylinder.radius / radial.length());
    let local = to_box * deepest;
    if (0..3).any(|j| j != k && local[j].abs() > half[j]) {
        return None;
    }
    let dist = local[k] * face_normal[k] - half[k];
    Some(PointContact {
        point: deepest - outward * (dist * 0.5),
        normal: if box_first { outward } else { -outward },
        dist,
    })
}

/// A MuJoCo geom's contact parameters, the ones the coupled contact solve mixes per pair.
#[derive(Debug, Clone, Copy)]
pub(super) struct GeomContact {
    pub(super) solref: [f32; 2],
    pub(super) solimp: [f32; 5],
    pub(super) margin: f32,
    /// Torsional friction where the geom's `condim` is 4 (the fingers).
    pub(super) torsion: Option<f32>,
}

/// `fetch/shared.xml`'s robot geoms: `solref="0.01 1"`, `solimp="0.99 0.99 0.01"`, `margin="0.001"`.
pub(super) const ROBOT_GEOM: GeomContact =
    GeomContact { solref: [0.01, 1.0], solimp: [0.99, 0.99, 0.01, 0.5, 2.0], margin: 0.001, torsion: None };

/// The fingers: as [`ROBOT_GEOM`], `condim="4"`, friction `1 0.05 0.01`.
pub(super) const FINGER_GEOM: GeomContact = GeomContact { torsion: Some(0.05), ..ROBOT_GEOM };

/// The table's and the object's: MuJoCo's defaults.
pub(super) const DEFAULT_GEOM: GeomContact = GeomContact {
    solref: SoftConstraint::MUJOCO_DEFAULT.solref,
    solimp: SoftConstraint::MUJOCO_DEFAULT.solimp,
    margin: 0.0,
    torsion: None,
};

/// A robot body as the coupled contact solve sees it.
#[derive(Debug, Clone, Copy)]
pub(super) struct ContactBody {
    pub(super) body: RigidBodyHandle,
    /// The multibody link id of a moving link; `None` for the fixed body.
    pub(super) link_id: Option<usize>,
    pub(super) invweight: [f32; 2],
    pub(super) geom: GeomContact,
}

/// What a contact's Jacobian moves on one side of a pair: nothing (a fixed body), a link of the arm
/// (multibody link id, the world's body), or the object.
#[derive(Debug, Clone, Copy)]
pub(super) enum ContactSide {
    Fixed,
    Link(usize, RigidBodyHandle),
    Object(RigidBodyHandle),
}

/// A pair of colliders whose contacts the coupled solve computes at each step of an action
/// ([`Robot::detect_collisions`]), with what does not change within it: the two geoms' contact
/// parameters mixed as MuJoCo mixes them.
#[derive(Debug, Clone, Copy)]
pub(super) struct Candidate {
    pub(super) colliders: (ColliderHandle, ColliderHandle),
    pub(super) sides: (ContactSide, ContactSide),
    /// The larger of the two margins.
    pub(super) margin: f32,
    /// The mean of the two `solref`s and of the two `solimp`s.
    pub(super) soft: SoftConstraint,
    /// The torsional friction where either geom has some (the larger; 0.005 is MuJoCo's default).
    pub(super) torsion: Option<f32>,
    /// The sliding friction, as rapier combines the colliders'.
    pub(super) mu: f32,
    /// The two bodies' translational `invweight0`, the `diagApprox` of the pair's pyramid rows.
    pub(super) tran: f32,
    /// The direction the pair's last contact test ended on, in the first collider's frame
    /// ([`gap_along`]); none for two boxes.
    pub(super) separating_axis: Option<Vector>,
    /// A lower bound on the pair's distance found at an earlier step of the action, with the two
    /// colliders' poses there ([`drift`]).
    pub(super) apart: Option<(f32, Pose, Pose)>,
}

/// How far any point of a collider (in its local bounding `sphere`) has moved from pose `from` to
/// `to`: the sphere centre's travel plus what the rotation between them moves a point on the sphere,
/// `2 sin(angle / 2) radius`. Two colliders that were at least `d` apart are still at least `d` less
/// both drifts apart.
pub(super) fn drift(from: &Pose, to: &Pose, sphere: &BoundingSphere) -> f32 {
    let turn = to.rotation * from.rotation.conjugate();
    (*to * sphere.center - *from * sphere.center).length()
        + 2.0 * Vector::new(turn.x, turn.y, turn.z).length() * sphere.radius
}

/// How the robot's and the object's contacts are solved ([`Robot::apply_constraints`]).
/// The arm's default is [`ContactSolve::WithWeld`] ([`crate::FetchPhysics::arm`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactSolve {
    /// By rapier's contact solver, after the weld's joint-space solve, with the weld held by motors
    /// (the only one of the single-body model, and the arm's before 2026-12-18).
    Rapier,
    /// With the weld and the joint limits in one joint-space problem, MuJoCo's way: its contact points
    /// (one per convex pair but boxes), pyramidal friction cones, contact softness and margins, the
    /// object's six DoFs beside the arm's.
    WithWeld,
}

impl Named for ContactSolve {
    const WHAT: &'static str = "contact solve";
    const VALUES: &'static [Self] = &[ContactSolve::Rapier, ContactSolve::WithWeld];

    fn name(self) -> &'static str {
        match self {
            ContactSolve::Rapier => "rapier",
            ContactSolve::WithWeld => "with-weld",
        }
    }
}

impl std::str::FromStr for ContactSolve {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::from_name(s)
    }
}

/// How near (m) two colliders must be, besides the object's own travel in an action, to be contact
/// candidates for the next action ([`Robot::detect_collisions`], once per action). The mocap target is
/// at most 5 cm from the gripper, so in an action's 40 ms no link travels much more than 5 cm; twice
/// that misses no pair. A candidate's contacts are computed at every step, and only those within
/// its margin count: the distance changes how much is tested, not what touches.
pub const CONTACT_CANDIDATE_DISTANCE: f32 = 0.1;

/// The most an object's travel in an action adds to [`CONTACT_CANDIDATE_DISTANCE`] (m): 50 m/s for
/// 40 ms, where the task calls the physics blown up.
pub(super) const MAX_OBJECT_TRAVEL: f32 = 2.0;

/// The contact filter of the robot's collision detection ([`Robot::detect_collisions`]). It keeps apart
/// the pairs of bodies a joint connects (a moving link and its parent), as a multibody's links and their
/// parents are in rapier, and in MuJoCo (`filterparent`), and records every other pair that passes
/// rapier's filters (collision groups, body types) as a contact candidate. It asks rapier for no
/// contact manifold: the coupled solve computes each candidate's contacts itself, at every step.
#[derive(Debug, Default)]
pub(super) struct ContactFilter {
    /// The pairs of the robot's bodies that a joint connects.
    pub(super) jointed: Vec<(RigidBodyHandle, RigidBodyHandle)>,
    /// Every pair of colliders the filter has passed. Whether a pair passes never changes, so a pair
    /// that rapier does not filter again (neither collider has moved) stays a candidate.
    pub(super) passed: Mutex<HashSet<(ColliderHandle, ColliderHandle)>>,
}

impl ContactFilter {
    pub(super) fn passed(&self) -> MutexGuard<'_, HashSet<(ColliderHandle, ColliderHandle)>> {
        // The set is whole at any moment: a panic elsewhere while it was held leaves it usable.
        self.passed.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

impl Clone for ContactFilter {
    fn clone(&self) -> Self {
        ContactFilter { jointed: self.jointed.clone(), passed: Mutex::new(self.passed().clone()) }
    }
}

impl PhysicsHooks for ContactFilter {
    fn filter_contact_pair(&self, context: &PairFilterContext) -> Option<SolverFlags> {
        let pair = (context.rigid_body1, context.rigid_body2);
        let jointed = self.jointed.iter().any(|&(a, b)| pair == (Some(a), Some(b)) || pair == (Some(b), Some(a)));
        if !jointed {
            self.passed().insert((context.collider1, context.collider2));
        }
        None
    }
}

impl Robot {
    /// rapier's collision detection, once per action when the contacts are solved with the weld: the
    /// pairs whose bounding boxes come within [`CONTACT_CANDIDATE_DISTANCE`] (plus the object's travel
    /// in an action) and that pass the robot's contact filter are the candidates whose contacts
    /// [`Robot::apply_constraints`] computes afresh at each step's poses (rapier computes none of them).
    /// With [`ContactSolve::Rapier`] rapier's step detects the collisions itself and this does nothing.
    pub fn detect_collisions(&mut self, world: &mut PhysicsWorld, object: Option<RigidBodyHandle>, action_time: f32) {
        let Some(chain) = &self.chain else { return };
        let s = &mut self.scratch.coupled;
        let travel = object.map_or(0.0, |o| {
            let rb = &world.bodies[o];
            let collider = rb.colliders()[0];
            let radius = bounding_sphere(&mut s.bounding_spheres, collider, &world.colliders[collider]).radius;
            action_time * (rb.linvel().length() + rb.angvel().length() * radius)
        });
        // A state gone non-finite or past the blow-up speed is flagged by the step; its candidates
        // need no more than a blow-up's travel.
        let travel = if travel.is_finite() { travel.min(MAX_OBJECT_TRAVEL) } else { 0.0 };
        world.integration_parameters.normalized_prediction_distance =
            (CONTACT_CANDIDATE_DISTANCE + travel) / world.integration_parameters.length_unit;
        world.detect_collisions(&chain.filter, &());
        // The candidates in the narrow phase's order, which the coupled solve's rows follow.
        let passed = chain.filter.passed();
        let side_of = |handle: Option<RigidBodyHandle>| -> (ContactSide, f32, GeomContact) {
            let Some(hd) = handle else { return (ContactSide::Fixed, 0.0, DEFAULT_GEOM) };
            if Some(hd) == object {
                return (ContactSide::Object(hd), 1.0 / world.bodies[hd].mass(), DEFAULT_GEOM);
            }
            match self.contact_bodies.iter().find(|c| c.body == hd) {
                Some(c) => {
                    (c.link_id.map_or(ContactSide::Fixed, |id| ContactSide::Link(id, hd)), c.invweight[0], c.geom)
                }
                None => (ContactSide::Fixed, 0.0, DEFAULT_GEOM),
            }
        };
        for c in &s.candidates {
            match c.separating_axis {
                Some(axis) => s.separating_axes.insert(c.colliders, axis),
                None => s.separating_axes.remove(&c.colliders),
            };
        }
        s.candidates.clear();
        for pair in world.narrow_phase.contact_pairs() {
            let colliders = (pair.collider1, pair.collider2);
            if !passed.contains(&colliders) {
                continue;
            }
            let (c1, c2) = (&world.colliders[pair.collider1], &world.colliders[pair.collider2]);
            let (s1, w1, g1) = side_of(c1.parent());
            let (s2, w2, g2) = side_of(c2.parent());
            if matches!((s1, s2), (ContactSide::Fixed, ContactSide::Fixed)) {
                continue;
            }
            let solref = [(g1.solref[0] + g2.solref[0]) / 2.0, (g1.solref[1] + g2.solref[1]) / 2.0];
            let solimp: [f32; 5] = std::array::from_fn(|k| (g1.solimp[k] + g2.solimp[k]) / 2.0);
            s.candidates.push(Candidate {
                colliders,
                sides: (s1, s2),
                margin: g1.margin.max(g2.margin),
                soft: SoftConstraint { solref, solimp },
                torsion: match (g1.torsion, g2.torsion) {
                    (None, None) => None,
                    (a, b) => Some(a.unwrap_or(0.005).max(b.unwrap_or(0.005))),
                },
                mu: CoefficientCombineRule::combine(
                    c1.friction(),
                    c2.friction(),
                    c1.friction_combine_rule(),
                    c2.friction_combine_rule(),
                ),
                // MuJoCo's pyramid rows all take the regulariser of the first, whose diagApprox is
                // translational: the rotation weights do not enter.
                tran: w1 + w2,
                separating_axis: s.separating_axes.get(&colliders).copied(),
                apart: None,
            });
        }
    }
}

impl Robot {
    /// `co`'s world pose at the arm's current joint coordinates ([`Robot::frame`]).
    fn collider_pose(&self, bodies: &RigidBodySet, co: &Collider) -> Pose {
        match co.parent() {
            Some(p) => self.frame(bodies, p).0 * co.position_wrt_parent().copied().unwrap_or(Pose::IDENTITY),
            None => *co.position(),
        }
    }

    /// The contact points of a candidate pair at the current poses, as MuJoCo's collision gives them,
    /// into `points`; false, leaving `points` as it was, when cheap lower bounds on the pair's distance
    /// show it beyond the margin.
    pub(super) fn pair_contact_points(
        &self,
        world: &PhysicsWorld,
        candidate: &mut Candidate,
        manifolds: &mut Vec<ContactManifold<(), ()>>,
        points: &mut Vec<PointContact>,
        sphere_cache: &mut Vec<Option<BoundingSphere>>,
    ) -> bool {
        let Candidate { colliders: key, margin, .. } = *candidate;
        let (c1, c2) = (&world.colliders[key.0], &world.colliders[key.1]);
        let (pose1, pose2) = (self.collider_pose(&world.bodies, c1), self.collider_pose(&world.bodies, c2));
        let far = margin + SEPARATION_SLACK;
        // Cheap lower bounds on their distance first. Any convex pair but two boxes: a bound found at
        // an earlier step less how far the two have drifted since, then their bounding spheres' gap.
        // Two boxes: their separation along their faces' normals (parry's box test takes the largest
        // over these and the edges' axes, and finds nothing within the margin beyond it; its points
        // lie along a face or edge axis, on which they may be closer than the distance).
        let spheres = match (c1.shape().as_cuboid(), c2.shape().as_cuboid()) {
            (Some(b1), Some(b2)) => {
                let pos12 = pose1.inv_mul(&pose2);
                let apart = cuboid_cuboid_find_local_separating_normal_oneway(b1, b2, &pos12)
                    .0
                    .max(cuboid_cuboid_find_local_separating_normal_oneway(b2, b1, &pos12.inverse()).0);
                if apart > far {
                    return false;
                }
                None
            }
            _ => {
                let spheres = (bounding_sphere(sphere_cache, key.0, c1), bounding_sphere(sphere_cache, key.1, c2));
                if let Some((gap, from1, from2)) = candidate.apart
                    && gap - drift(&from1, &pose1, &spheres.0) - drift(&from2, &pose2, &spheres.1) > far
                {
                    return false;
                }
                Some(spheres)
            }
        };
        let pos12 = pose1.inv_mul(&pose2);
        let both_boxes = spheres.is_none();
        if let Some((s1, s2)) = spheres {
            let apart = (pose1 * s1.center - pose2 * s2.center).length() - s1.radius - s2.radius;
            // A convex pair still apart along its last separating axis has no point within the margin.
            let apart = match candidate.separating_axis {
                Some(axis) if apart <= far => apart.max(gap_along(axis, &pos12, c1.shape(), c2.shape())),
                _ => apart,
            };
            if apart > far {
                candidate.apart = Some((apart, pose1, pose2));
                return false;
            }
        }
        // A cylinder's cap on a box face is MuJoCo's rim point, any other pair's parry's, of which
        // MuJoCo's collision keeps what `keep_mujocos_points` says.
        points.clear();
        if let Some(cap) = cylinder_cap_on_box_face(c1.shape(), &pose1, c2.shape(), &pose2) {
            points.push(cap);
            return true;
        }
        manifolds.clear();
        // Every pair of the Fetch scene is of convex shapes, which the default dispatcher supports.
        let _ = DefaultQueryDispatcher.contact_manifolds(&pos12, c1.shape(), c2.shape(), margin, manifolds, &mut None);
        if !both_boxes {
            // Each point lies at least the distance apart along the direction GJK ended on (the
            // contact normal, or a separating axis where the pair is beyond the margin).
            candidate.separating_axis = manifolds.first().map(|m| m.local_n1).filter(|n| n.length_squared() > 0.5);
        }
        keep_mujocos_points(manifolds, both_boxes);
        for manifold in manifolds.iter() {
            let pose1 = manifold.subshape_pos1().map_or(pose1, |s| pose1 * *s);
            let pose2 = manifold.subshape_pos2().map_or(pose2, |s| pose2 * *s);
            let normal = (pose1.rotation * manifold.local_n1).normalize();
            points.extend(manifold.points.iter().map(|point| PointContact {
                point: (pose1 * point.local_p1 + pose2 * point.local_p2) * 0.5,
                normal,
                dist: point.dist,
            }));
        }
        true
    }
}
