//! The simulated Fetch robot: the 7-joint arm and the two fingers as one rapier multibody (reduced
//! coordinates, as MuJoCo), the robot's body as fixed colliders, and MuJoCo's mocap weld.
//!
//! Everything is read from `robots/urdf/fetch.urdf` (links, inertials, joint origins, axes, limits,
//! damping, collision shapes: the convex hulls MuJoCo collides with) except what URDF has no field for, which is MuJoCo's and named here:
//! the joint armature ([`JOINT_ARMATURE`], carried by rapier's per-DoF armature, which adds to the
//! joint-space inertia's diagonal exactly as MuJoCo's does), the joints MuJoCo holds still
//! ([`HELD_JOINTS`]), and the `solref`/`solimp` of the weld and of the arm's joint limits
//! ([`SoftConstraint`]).
//!
//! **What is held.** The base slides on joints with damping 1e11 and the torso lift has damping 1e7:
//! in MuJoCo they do not move within an episode (the torso creeps up by about 3 mm/s, pushed by its
//! lower limit, which it starts below), so here they are fixed at MuJoCo's reset values, as are the head
//! joints (damping 50 and 1000 with no load worth the name).
//!
//! **The weld and the limits.** MuJoCo's tasks move a mocap body to `gripper + 0.05 action[:3]` with the
//! orientation `normalize(gripper_quat + (1, 0, 1, 0))` each control step, and a soft weld pulls
//! `gripper_link` toward it. MuJoCo solves its soft constraints as a convex problem in joint space: per
//! row, `aref = -b J v - k d r` (`b = 2 / (dmax tau)`, `k = 1 / (dmax^2 tau^2 zeta^2)`, the impedance `d`
//! from `solimp` at the norm of the weld's 6-row error), the regulariser `R = (1 - d) / d diagApprox`
//! with `diagApprox` the body's or DoF's `invweight0` (a constant of the model, not the row's effective
//! mass), and the force `f = (A + R)⁻¹ (aref - J a0)`, `A = J M⁻¹ Jᵀ`, over the rows that are active
//! (the weld's always; a limit's while it pushes). [`Robot::apply_constraints`] does exactly that each
//! step, with `M` (armature included), gravity, the bias forces and the damping from the multibody, the
//! weld's rotation rows as MuJoCo's (the imaginary part of `conj(q_mocap) q_gripper`, Jacobian
//! `0.5 conj(q_mocap) ω q_gripper`). Nothing in the weld is fitted.
//!
//! **The contacts and the step.** By default ([`ContactSolve::WithWeld`]) the contacts join the same
//! problem, as MuJoCo's: computed afresh at the current poses, as MuJoCo's collision gives them (every
//! point of two boxes, the one deepest point of any other convex pair, a cylinder's cap rim point from the
//! true cylinder rather than parry's square cap), each a friction pyramid with
//! MuJoCo's softness, margin and regulariser, the object's six DoFs beside the arm's, solved in MuJoCo's primal
//! form by Newton's method. The arm then takes MuJoCo's Euler step, `v⁺ = v + h (M + h D)⁻¹ (F + Jᵀ f)`
//! and `q⁺ = q + h v⁺`, here ([`Robot::integrate_positions`]): its multibody is kept apart from rapier's
//! world (`ArmChain`), its link poses and Jacobians computed here (`LinkKinematics`), and the world's
//! kinematic copies of the links, which carry the colliders, follow once per action
//! ([`Robot::move_world_links`]); rapier's collision detection finds the contact candidates once per
//! action ([`Robot::detect_collisions`]), and the object's step is rapier's for a body its solver leaves
//! alone (`integrate_free_body` in `fetch.rs`). With [`ContactSolve::Rapier`] the multibody is in the
//! world: the weld's force is applied as the velocity change `h M⁻¹ Jᵀ f`, rapier integrates the arm
//! (through `M + h D`) and solves the contacts after the weld; during that solve a velocity motor per weld
//! row holds the gripper to MuJoCo's end-of-step velocity with the share `A / (A + R)` of any push that
//! MuJoCo's coupled solve gives the weld.

use crate::SimError;
use crate::arm::pose_of;
use crate::fetch::lagged;
use crate::hull::simplified_hull;
use crate::model::parse_urdf;
use crate::named::Named;
use rapier3d::parry::bounding_volume::BoundingSphere;
use rapier3d::parry::query::sat::cuboid_cuboid_find_local_separating_normal_oneway;
use rapier3d::parry::query::{ContactManifold, DefaultQueryDispatcher, PersistentQueryDispatcher};
use rapier3d::prelude::*;
use std::collections::HashSet;
use std::sync::{Mutex, MutexGuard, PoisonError};
use urdf_rs::{Geometry, JointType};

/// The arm joints, shoulder to wrist, in MuJoCo's order (the `q_0..q_6` of traces).
pub use crate::arm::ARM_JOINTS;

/// The finger joints, right then left (MuJoCo's order, hence the observation's).
pub const FINGER_JOINTS: [&str; 2] = ["r_gripper_finger_joint", "l_gripper_finger_joint"];

/// MuJoCo's joint armature (kg m² or kg) from gymnasium-robotics' `fetch/robot.xml`, which URDF has no
/// field for (the URDF keeps each as a comment on its joint).
pub const JOINT_ARMATURE: [(&str, f32); 9] = [
    ("shoulder_pan_joint", 1.0),
    ("shoulder_lift_joint", 1.0),
    ("upperarm_roll_joint", 1.0),
    ("elbow_flex_joint", 1.0),
    ("forearm_roll_joint", 2.7538),
    ("wrist_flex_joint", 1.0),
    ("wrist_roll_joint", 1.0),
    ("r_gripper_finger_joint", 100.0),
    ("l_gripper_finger_joint", 100.0),
];

/// Joints MuJoCo's heavy damping (or the absence of load) holds still, at their values after MuJoCo's
/// reset (`tests/data/mujoco/facts.json`); every other non-arm joint is fixed in the URDF.
pub const HELD_JOINTS: [(&str, f32); 3] =
    [("torso_lift_joint", 0.00126), ("head_pan_joint", 0.0), ("head_tilt_joint", 0.06003)];

/// Joint angles (rad) and finger positions (m), with their rates, in [`ARM_JOINTS`] then
/// [`FINGER_JOINTS`] order: MuJoCo's `qpos`/`qvel` of those joints.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointState {
    /// Positions.
    pub q: [f32; 9],
    /// Velocities.
    pub qd: [f32; 9],
}

/// A MuJoCo soft-constraint setting: `solref = (timeconst, dampratio)` and
/// `solimp = (dmin, dmax, width, midpoint, power)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoftConstraint {
    /// `solref`: time constant (s) and damping ratio.
    pub solref: [f32; 2],
    /// `solimp`: impedance at zero error, impedance from `width` on, width (m or rad), midpoint, power.
    pub solimp: [f32; 5],
}

impl SoftConstraint {
    /// MuJoCo's default, which the Fetch weld (`fetch/shared.xml`: `solref="0.02 1"`,
    /// `solimp="0.9 0.95 0.001"`) and the arm's joint limits (no `solreflimit` set) both use.
    pub const MUJOCO_DEFAULT: SoftConstraint =
        SoftConstraint { solref: [0.02, 1.0], solimp: [0.9, 0.95, 0.001, 0.5, 2.0] };

    /// MuJoCo's reference-acceleration gains `(k, b)` in steps of `h` seconds, for `aref = -b J v - k d r`
    /// (`mj_makeImpedance`: the time constant no shorter than `2 h`, its `refsafe`).
    fn gains(&self, h: f32) -> (f32, f32) {
        let [timeconst, dampratio] = self.solref;
        let tau = timeconst.max(2.0 * h);
        let dmax = self.solimp[1];
        (1.0 / (dmax * dmax * tau * tau * dampratio * dampratio), 2.0 / (dmax * tau))
    }

    /// MuJoCo's impedance `d` at error `r` (`mju_impedance` in `engine_core_constraint.c`).
    pub fn impedance(&self, r: f32) -> f32 {
        let [dmin, dmax, width, mid, power] = self.solimp;
        let x = r.abs() / width;
        if x >= 1.0 || width <= 0.0 {
            return dmax;
        }
        let y = if x <= mid {
            x.powf(power) / mid.powf(power - 1.0)
        } else {
            1.0 - (1.0 - x).powf(power) / (1.0 - mid).powf(power - 1.0)
        };
        dmin + y * (dmax - dmin)
    }
}

/// One link of the tree below `base_link`, in parent-before-child order.
#[derive(Debug, Clone)]
struct LinkModel {
    name: String,
    parent: Option<usize>,
    joint_name: String,
    joint_type: JointType,
    /// Joint origin in the parent link's frame.
    origin: Pose,
    axis: Vector,
    limits: Option<[f32; 2]>,
    damping: f32,
    mass: MassProperties,
    /// Collision shapes in the link frame.
    shapes: Vec<(SharedShape, Pose)>,
}

/// The Fetch robot as read from URDF.
#[derive(Debug, Clone)]
pub struct RobotModel {
    links: Vec<LinkModel>,
    /// Index of each of [`ARM_JOINTS`] then [`FINGER_JOINTS`]' child link.
    dof_links: [usize; 9],
    gripper: usize,
    /// The `grip` site in `gripper_link`'s frame.
    grip_site: Vector,
}

impl RobotModel {
    /// The embedded Fetch model.
    pub fn fetch() -> Result<Self, SimError> {
        Self::from_urdf("fetch.urdf", robots::FETCH_URDF)
    }

    /// Reads the tree below `base_link` from URDF text; `model` names it in errors.
    pub fn from_urdf(model: &str, text: &str) -> Result<Self, SimError> {
        let robot = parse_urdf(model, text)?;
        let error = |what: String| SimError::Model { model: model.to_string(), reason: what };
        let link_data = |name: &str| robot.links.iter().find(|l| l.name == name);
        let mut links: Vec<LinkModel> = Vec::new();
        let mut queue = vec![("base_link".to_string(), None::<usize>, None::<&urdf_rs::Joint>)];
        while let Some((name, parent, joint)) = queue.pop() {
            let data = link_data(&name).ok_or_else(|| error(format!("no link named '{name}'")))?;
            let inertial = &data.inertial;
            let mass = inertial.mass.value as f32;
            let principal =
                Vector::new(inertial.inertia.ixx as f32, inertial.inertia.iyy as f32, inertial.inertia.izz as f32);
            if !(mass.is_finite() && mass >= 0.0 && principal.is_finite() && principal.min_element() >= 0.0) {
                return Err(error(format!("link '{name}': mass and inertia must be finite and non-negative")));
            }
            let frame = pose_of(&inertial.origin);
            let mut shapes = Vec::new();
            for c in &data.collision {
                let shape = match &c.geometry {
                    Geometry::Box { size } => {
                        let half = size.0.map(|s| s as f32 / 2.0);
                        if !half.iter().all(|h| h.is_finite() && *h > 0.0) {
                            return Err(error(format!("link '{name}': collision box sizes must be positive")));
                        }
                        SharedShape::cuboid(half[0], half[1], half[2])
                    }
                    Geometry::Mesh { filename, .. } => {
                        let text = robots::fetch_mesh(filename)
                            .ok_or_else(|| error(format!("link '{name}': no embedded mesh '{filename}'")))?;
                        let points = read_obj_vertices(text).map_err(|e| error(format!("{filename}: {e}")))?;
                        SharedShape::convex_hull(&points)
                            .ok_or_else(|| error(format!("{filename}: the vertices span no volume")))?
                    }
                    other => return Err(error(format!("link '{name}': unsupported collision geometry {other:?}"))),
                };
                shapes.push((shape, pose_of(&c.origin)));
            }
            let (joint_name, joint_type, origin, axis, limits, damping) = match joint {
                None => (String::new(), JointType::Fixed, Pose::IDENTITY, Vector::X, None, 0.0),
                Some(j) => {
                    let axis = Vector::from(j.axis.xyz.0.map(|v| v as f32)).normalize_or_zero();
                    let limited = matches!(j.joint_type, JointType::Revolute | JointType::Prismatic);
                    let limits = limited.then_some([j.limit.lower as f32, j.limit.upper as f32]);
                    if let Some([lo, hi]) = limits
                        && !(lo <= hi)
                    {
                        return Err(error(format!("joint '{}' needs lower <= upper limits", j.name)));
                    }
                    let damping = j.dynamics.as_ref().map_or(0.0, |d| d.damping as f32);
                    (j.name.clone(), j.joint_type.clone(), pose_of(&j.origin), axis, limits, damping)
                }
            };
            let index = links.len();
            links.push(LinkModel {
                name: name.clone(),
                parent,
                joint_name,
                joint_type,
                origin,
                axis,
                limits,
                damping,
                mass: MassProperties::with_principal_inertia_frame(frame.translation, mass, principal, frame.rotation),
                shapes,
            });
            for j in robot.joints.iter().filter(|j| j.parent.link == name).rev() {
                queue.push((j.child.link.clone(), Some(index), Some(j)));
            }
        }
        let find_joint = |joint: &str| {
            links.iter().position(|l| l.joint_name == joint).ok_or_else(|| error(format!("no joint named '{joint}'")))
        };
        let mut dof_links = [0; 9];
        for (k, joint) in ARM_JOINTS.iter().chain(FINGER_JOINTS.iter()).enumerate() {
            dof_links[k] = find_joint(joint)?;
        }
        for (joint, _) in HELD_JOINTS {
            find_joint(joint)?;
        }
        let gripper = links
            .iter()
            .position(|l| l.name == "gripper_link")
            .ok_or_else(|| error("no link named 'gripper_link'".into()))?;
        let grip = links
            .iter()
            .find(|l| l.joint_name == "grip_site")
            .ok_or_else(|| error("no joint named 'grip_site'".into()))?;
        if grip.parent != Some(gripper) {
            return Err(error("joint 'grip_site' must hang from gripper_link".into()));
        }
        let mut model = RobotModel { grip_site: grip.origin.translation, links, dof_links, gripper };
        // Every contact query's support points scan a hull's vertices, the fixed body's as well.
        for link in &mut model.links {
            for (shape, _) in &mut link.shapes {
                if let Some(simpler) =
                    shape.as_convex_polyhedron().and_then(|h| simplified_hull(h.points(), HULL_TOLERANCE))
                {
                    *shape = SharedShape::new(simpler);
                }
            }
        }
        Ok(model)
    }

    /// The `grip` site in `gripper_link`'s frame.
    pub fn grip_site(&self) -> Vector {
        self.grip_site
    }

    /// Whether link `i` moves: it is the first arm joint's child or below it.
    fn moves(&self, mut i: usize) -> bool {
        let first = self.dof_links[0];
        loop {
            if i == first {
                return true;
            }
            match self.links[i].parent {
                Some(p) => i = p,
                None => return false,
            }
        }
    }

    /// World pose of every link with `base_link` at `base` and the moving joints at `q`
    /// ([`JointState::q`] order).
    fn link_poses(&self, base: Vector, q: &[f32; 9]) -> Vec<Pose> {
        let mut poses: Vec<Pose> = Vec::with_capacity(self.links.len());
        for (i, l) in self.links.iter().enumerate() {
            let value = match self.dof_links.iter().position(|&d| d == i) {
                Some(k) => q[k],
                None => HELD_JOINTS.iter().find(|(n, _)| *n == l.joint_name).map_or(0.0, |(_, v)| *v),
            };
            let motion = match l.joint_type {
                JointType::Prismatic => Pose::from_translation(l.axis * value),
                JointType::Revolute | JointType::Continuous => {
                    Pose::from_rotation(Rotation::from_axis_angle(l.axis, value))
                }
                _ => Pose::IDENTITY,
            };
            let parent = l.parent.map_or(Pose::from_translation(base), |p| poses[p]);
            poses.push(parent * l.origin * motion);
        }
        poses
    }
}

/// How far (m) a link's collision hull may be from MuJoCo's. Its hull is rebuilt from the fewest vertices
/// within this distance ([`simplified_hull`]), because rapier's per-step bounding box of a moving hull and
/// every support point of a contact query cost one pass over its vertices. MuJoCo's hulls of the arm's
/// links have 262 to 663 vertices, of which 21 to 36 are corners (the fixed body's up to 979): the rest
/// lie on their faces, and a tolerance of 0.01 mm gives the same replays as this one.
pub const HULL_TOLERANCE: f32 = 0.1e-3;

/// The `v x y z` lines of an OBJ file (faces are not needed for a convex hull).
fn read_obj_vertices(text: &str) -> Result<Vec<Vector>, String> {
    let mut points = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let mut fields = line.split_whitespace();
        if fields.next() != Some("v") {
            continue;
        }
        let xyz: Vec<f32> =
            fields.take(3).map(str::parse).collect::<Result<_, _>>().map_err(|e| format!("line {}: {e}", i + 1))?;
        if xyz.len() != 3 || !xyz.iter().all(|v| v.is_finite()) {
            return Err(format!("line {}: a vertex needs three finite coordinates", i + 1));
        }
        points.push(Vector::new(xyz[0], xyz[1], xyz[2]));
    }
    Ok(points)
}

/// Collision groups of the Fetch scenes, as MuJoCo's `contype`/`conaffinity` (all 1 there) leave them:
/// everything collides except a body with its parent, and fixed bodies with each other.
pub mod groups {
    use rapier3d::prelude::Group;
    /// The moving links: arm, gripper, fingers.
    pub const ARM: Group = Group::GROUP_1;
    /// The scene: table, floor, object.
    pub const SCENE: Group = Group::GROUP_2;
    /// The robot's fixed body: base, torso, head.
    pub const BODY: Group = Group::GROUP_3;
    /// The two fingers, which MuJoCo's `fetch/shared.xml` excludes from colliding with each other.
    pub const FINGERS: Group = Group::GROUP_4;
    /// The object (also in [`SCENE`]), the only body that touches the fixed table.
    pub const OBJECT: Group = Group::GROUP_5;
}

/// The robot inside a rapier world.
#[derive(Debug, Clone)]
pub struct Robot {
    /// The first arm joint, which names the multibody.
    root_joint: MultibodyJointHandle,
    /// The multibody link id of each of [`JointState`]'s DoFs, and the DoF's index.
    dof_link_ids: [usize; 9],
    /// `gripper_link`'s body.
    pub gripper: RigidBodyHandle,
    /// The fingers' bodies, right then left.
    pub fingers: [RigidBodyHandle; 2],
    /// The mocap body's pose, which the weld pulls `gripper_link` toward.
    mocap: Pose,
    /// The weld's hold against the contacts within a step ([`Robot::apply_constraints`]); disabled
    /// when the contacts are solved with the weld.
    weld_hold: ImpulseJointHandle,
    /// How the contacts are solved ([`RobotOptions::contacts`]).
    contacts: ContactSolve,
    /// The moving links, parents first, for the joint-space dynamics ([`Robot::apply_constraints`]).
    dyn_links: Vec<DynLink>,
    /// `gripper_link`'s multibody link id.
    gripper_link_id: usize,
    /// Every robot body with colliders, for the coupled contact solve.
    contact_bodies: Vec<ContactBody>,
    /// The arm joints' limits (none for the continuous rolls).
    arm_limits: [Option<[f32; 2]>; 7],
    /// The fingers' limits, `None` when they are held shut (`block_gripper`).
    finger_limits: Option<[f32; 2]>,
    /// The fingers' position actuators: targets and gain.
    finger_drive: Option<([f32; 2], f32)>,
    /// The DoFs held still: the fingers, held shut (`block_gripper`) when the arm is integrated here.
    held_dofs: Vec<usize>,
    /// The arm's multibody when the robot integrates it ([`ContactSolve::WithWeld`]); with
    /// [`ContactSolve::Rapier`] it is in the world, and rapier integrates it.
    chain: Option<ArmChain>,
    grip_site: Vector,
    /// [`Robot::apply_constraints`]'s buffers.
    scratch: ConstraintScratch,
}

/// The buffers of [`Robot::apply_constraints`] and [`Robot::integrate_positions`], kept from step to
/// step so that a warm step allocates nothing; no value in them outlives the call that fills it.
#[derive(Debug, Clone, Default)]
struct ConstraintScratch {
    /// The rows' Jacobians of the last step, for the next step's rows.
    spare_rows: Vec<Vec<f64>>,
    rows: Vec<Row>,
    /// The joint velocities (f64; f32 in `qd`).
    v: Vec<f64>,
    qd: Vec<f32>,
    /// Joint-space inertia, smooth force, finger actuators, per link velocity and bias accelerations.
    m: Vec<f64>,
    force: Vec<f64>,
    actuator: Vec<f64>,
    kin: Vec<(Vector, Vector, Vector)>,
    /// `M`'s factors, the unconstrained acceleration `M⁻¹ F`, `M + h D`'s factors.
    inertia: Cholesky,
    a0: Vec<f64>,
    damped: Cholesky,
    /// The coupled solve's.
    coupled: CoupledScratch,
}

/// The buffers of [`Robot::coupled_solve`]: velocities and unconstrained accelerations of the arm's and
/// the object's DoFs, their inertia, the rows' `D` and nonzero entries, the Newton iterations' vectors
/// and Hessian, the contact manifolds and the contact directions' Jacobians; the arm's constraint
/// acceleration it returns.
#[derive(Debug, Clone, Default)]
struct CoupledScratch {
    vt: Vec<f64>,
    a0t: Vec<f64>,
    mt: Vec<f64>,
    d: Vec<f64>,
    nonzero: Vec<(usize, f64)>,
    nonzero_end: Vec<usize>,
    a: Vec<f64>,
    e: Vec<f64>,
    js: Vec<f64>,
    da: Vec<f64>,
    grad: Vec<f64>,
    step: Vec<f64>,
    ms: Vec<f64>,
    hess: Cholesky,
    /// The equality rows' share of the Hessian, and the rows the last Newton step took as active.
    hess_eq: Vec<f64>,
    active: Vec<bool>,
    /// The contact candidates of the action ([`Robot::detect_collisions`]).
    candidates: Vec<Candidate>,
    manifolds: Vec<ContactManifold<(), ()>>,
    /// A pair's contact points, from its manifolds or its cap contact.
    points: Vec<PointContact>,
    /// Per convex pair (not two boxes), the direction its last contact test ended on, in the first
    /// collider's frame ([`gap_along`]).
    separating_axes: std::collections::HashMap<(ColliderHandle, ColliderHandle), Vector>,
    /// Each collider's local bounding sphere, by the index of its handle ([`bounding_sphere`]).
    bounding_spheres: Vec<Option<BoundingSphere>>,
    directions_j: [Vec<f64>; 4],
    acc: Vec<f64>,
}

/// How far beyond the contact margin a convex pair must be apart along its last separating axis for
/// its contact test to be skipped: far above GJK's tolerance, so a skipped pair is one whose test would
/// have given no point within the margin.
const SEPARATION_SLACK: f32 = 1e-4;

/// A lower bound on the distance between two convex shapes, `shape2` at `pos12` in `shape1`'s frame:
/// their gap along the unit `axis` (in that frame, from 1 toward 2), negative where they overlap along
/// it. Two support points, where the contact test runs GJK: most convex pairs of the Fetch scene
/// (the arm's hulls near each other and the robot's body) stay apart step after step, and the axis
/// their last test ended on still separates them.
fn gap_along(axis: Vector, pos12: &Pose, shape1: &dyn Shape, shape2: &dyn Shape) -> f32 {
    let (Some(g1), Some(g2)) = (shape1.as_support_map(), shape2.as_support_map()) else {
        return f32::NEG_INFINITY;
    };
    g2.support_point(pos12, -axis).dot(axis) - g1.local_support_point(axis).dot(axis)
}

/// The local bounding sphere of `collider` (handle `handle`), computed once and kept in `spheres`:
/// the colliders' shapes do not change.
fn bounding_sphere(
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
fn keep_mujocos_points(manifolds: &mut [ContactManifold<(), ()>], both_boxes: bool) {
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
struct PointContact {
    point: Vector,
    normal: Vector,
    dist: f32,
}

/// The contact of a cylinder's cap rim with a face of a box, from the true cylinder: the rim point
/// deepest toward the face, as MuJoCo's convex collision finds it. parry approximates a cylinder's cap
/// by a square turned toward the contact normal, and for a puck tilted by milliradians (where the rim's
/// depths differ by micrometres) the corner it returns wanders around the rim from step to step: a puck
/// rocking on its rim point precessed where MuJoCo's rocks in a plane (docs/arm-physics.md). `None`
/// unless `shape1` and `shape2` are a cylinder and a cuboid (either order) with the cylinder's axis
/// within 30 degrees of the face's normal and its deepest rim point over the face.
fn cylinder_cap_on_box_face(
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

/// The arm's multibody, named by its first joint `root`: in `chain` when the robot integrates the arm,
/// else in the world.
fn arm_multibody<'a>(
    chain: Option<&'a ArmChain>,
    world: &'a PhysicsWorld,
    root: MultibodyJointHandle,
) -> &'a Multibody {
    let joints = chain.map_or(&world.multibody_joints, |c| &c.joints);
    joints.get(root).expect("root joint exists").0
}

/// A zeroed row of length `n`, reusing a spare one's storage.
fn take_row(spare: &mut Vec<Vec<f64>>, n: usize) -> Vec<f64> {
    let mut j = spare.pop().unwrap_or_default();
    zeroed(&mut j, n);
    j
}

/// `buffer` as `n` zeros.
fn zeroed(buffer: &mut Vec<f64>, n: usize) -> &mut Vec<f64> {
    buffer.clear();
    buffer.resize(n, 0.0);
    buffer
}

/// How a moving link hangs from its parent.
#[derive(Debug, Clone, Copy, PartialEq)]
enum DofKind {
    Revolute,
    Prismatic,
    Fixed,
}

/// One moving link, for the joint-space dynamics ([`Robot::apply_constraints`]).
#[derive(Debug, Clone)]
struct DynLink {
    body: RigidBodyHandle,
    /// Index of the parent in `Robot::dyn_links`; `None` when the parent is fixed.
    parent: Option<usize>,
    parent_body: RigidBodyHandle,
    /// The joint's origin in the parent body's frame.
    anchor: Vector,
    /// The joint axis in the link's frame.
    axis: Vector,
    kind: DofKind,
    /// The DoF's index in the multibody's generalized coordinates.
    dof: Option<usize>,
    /// The DoFs that move the link (its own and its ancestors'), ascending: the columns of its Jacobian
    /// that are not zero.
    moved_by: Vec<usize>,
    /// The multibody link id.
    link_id: usize,
}

/// MuJoCo's `body_invweight0` of `gripper_link` (translation, rotation), the weld's `diagApprox`:
/// the mean inverse inertia at MuJoCo's `qpos0`, which scales the weld's regulariser `R = (1 - d) / d
/// diagApprox` (a constant, not the row's effective mass at the current pose). Read off the compiled model
/// by `tools/mujoco_traces/invweight.py`.
pub const MUJOCO_GRIPPER_INVWEIGHT0: [f32; 2] = [0.045_878_98, 0.758_539_9];

/// MuJoCo's `dof_invweight0` of the arm joints ([`ARM_JOINTS`] order): the joint limits' `diagApprox`.
/// Read off the compiled model by `tools/mujoco_traces/invweight.py`.
pub const MUJOCO_ARM_DOF_INVWEIGHT0: [f32; 7] =
    [0.073_663_71, 0.340_356_14, 0.856_391_7, 0.682_978_3, 0.344_622_9, 0.809_459_6, 0.862_377_6];

/// The weld's six axes, translations then rotations.
const WELD_AXES: [JointAxis; 6] =
    [JointAxis::LinX, JointAxis::LinY, JointAxis::LinZ, JointAxis::AngX, JointAxis::AngY, JointAxis::AngZ];

/// Whether the weld holds the gripper against contacts within a step (1) or not (0); for measuring.
const WELD_HOLD: f64 = 1.0;

/// MuJoCo's `dof_invweight0` of the finger joints.
pub const MUJOCO_FINGER_DOF_INVWEIGHT0: f32 = 0.00972635;

/// The finger joints' limit softness, `solreflimit` and `solimplimit` of gymnasium-robotics'
/// `fetch/robot.xml` (as MuJoCo compiles them).
pub const FINGER_LIMITS: SoftConstraint = SoftConstraint { solref: [0.01, 1.0], solimp: [0.99, 0.999, 0.01, 0.5, 2.0] };

/// MuJoCo's `body_invweight0` (translation, rotation) of the robot's bodies, a contact's `diagApprox`
/// (its two bodies' sum). The fixed body's translation term is its base's slides, which MuJoCo keeps as
/// DoFs. Read off FetchPush-v4's compiled model.
const MUJOCO_BODY_INVWEIGHT0: [(&str, [f32; 2]); 17] = [
    ("base_link", [0.0099526, 0.0]),
    ("torso_lift_link", [0.0208904, 0.0]),
    ("head_pan_link", [0.0212561, 0.318188]),
    ("head_tilt_link", [0.0279764, 0.650997]),
    ("shoulder_pan_link", [0.0204915, 0.0245546]),
    ("shoulder_lift_link", [0.0181363, 0.138007]),
    ("upperarm_roll_link", [0.0239231, 0.423471]),
    ("elbow_flex_link", [0.0253707, 0.431075]),
    ("forearm_roll_link", [0.034217, 0.512106]),
    ("wrist_flex_link", [0.0369736, 0.594985]),
    ("wrist_roll_link", [0.0402616, 0.75854]),
    ("gripper_link", [0.045879, 0.75854]),
    ("r_gripper_finger_link", [0.0567499, 0.75854]),
    ("l_gripper_finger_link", [0.0567246, 0.75854]),
    ("estop_link", [0.0099526, 0.0]),
    ("laser_link", [0.0099526, 0.0]),
    ("torso_fixed_link", [0.0099526, 0.0]),
];

/// A MuJoCo geom's contact parameters, the ones the coupled contact solve mixes per pair.
#[derive(Debug, Clone, Copy)]
struct GeomContact {
    solref: [f32; 2],
    solimp: [f32; 5],
    margin: f32,
    /// Torsional friction where the geom's `condim` is 4 (the fingers).
    torsion: Option<f32>,
}

/// `fetch/shared.xml`'s robot geoms: `solref="0.01 1"`, `solimp="0.99 0.99 0.01"`, `margin="0.001"`.
const ROBOT_GEOM: GeomContact =
    GeomContact { solref: [0.01, 1.0], solimp: [0.99, 0.99, 0.01, 0.5, 2.0], margin: 0.001, torsion: None };
/// The fingers: as [`ROBOT_GEOM`], `condim="4"`, friction `1 0.05 0.01`.
const FINGER_GEOM: GeomContact = GeomContact { torsion: Some(0.05), ..ROBOT_GEOM };
/// The table's and the object's: MuJoCo's defaults.
const DEFAULT_GEOM: GeomContact = GeomContact {
    solref: SoftConstraint::MUJOCO_DEFAULT.solref,
    solimp: SoftConstraint::MUJOCO_DEFAULT.solimp,
    margin: 0.0,
    torsion: None,
};

/// A robot body as the coupled contact solve sees it.
#[derive(Debug, Clone, Copy)]
struct ContactBody {
    body: RigidBodyHandle,
    /// The multibody link id of a moving link; `None` for the fixed body.
    link_id: Option<usize>,
    invweight: [f32; 2],
    geom: GeomContact,
}

/// What a contact's Jacobian moves on one side of a pair: nothing (a fixed body), a link of the arm
/// (multibody link id, the world's body), or the object.
#[derive(Debug, Clone, Copy)]
enum ContactSide {
    Fixed,
    Link(usize, RigidBodyHandle),
    Object(RigidBodyHandle),
}

/// A pair of colliders whose contacts the coupled solve computes at each step of an action
/// ([`Robot::detect_collisions`]), with what does not change within it: the two geoms' contact
/// parameters mixed as MuJoCo mixes them.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    colliders: (ColliderHandle, ColliderHandle),
    sides: (ContactSide, ContactSide),
    /// The larger of the two margins.
    margin: f32,
    /// The mean of the two `solref`s and of the two `solimp`s.
    soft: SoftConstraint,
    /// The torsional friction where either geom has some (the larger; 0.005 is MuJoCo's default).
    torsion: Option<f32>,
    /// The sliding friction, as rapier combines the colliders'.
    mu: f32,
    /// The two bodies' translational `invweight0`, the `diagApprox` of the pair's pyramid rows.
    tran: f32,
    /// The direction the pair's last contact test ended on, in the first collider's frame
    /// ([`gap_along`]); none for two boxes.
    separating_axis: Option<Vector>,
    /// A lower bound on the pair's distance found at an earlier step of the action, with the two
    /// colliders' poses there ([`drift`]).
    apart: Option<(f32, Pose, Pose)>,
}

/// How far any point of a collider (in its local bounding `sphere`) has moved from pose `from` to
/// `to`: the sphere centre's travel plus what the rotation between them moves a point on the sphere,
/// `2 sin(angle / 2) radius`. Two colliders that were at least `d` apart are still at least `d` less
/// both drifts apart.
fn drift(from: &Pose, to: &Pose, sphere: &BoundingSphere) -> f32 {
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

/// Newton iterations of the coupled solve at most (it usually ends in a few).
const NEWTON_ITERATIONS: usize = 30;

/// How near (m) two colliders must be, besides the object's own travel in an action, to be contact
/// candidates for the next action ([`Robot::detect_collisions`], once per action). The mocap target is
/// at most 5 cm from the gripper, so in an action's 40 ms no link travels much more than 5 cm; twice
/// that misses no pair. A candidate's contacts are computed at every step, and only those within
/// its margin count: the distance changes how much is tested, not what touches.
pub const CONTACT_CANDIDATE_DISTANCE: f32 = 0.1;

/// The most an object's travel in an action adds to [`CONTACT_CANDIDATE_DISTANCE`] (m): 50 m/s for
/// 40 ms, where the task calls the physics blown up.
const MAX_OBJECT_TRAVEL: f32 = 2.0;

/// One row of MuJoCo's constraint problem.
#[derive(Debug, Clone)]
struct Row {
    j: Vec<f64>,
    /// MuJoCo's reference acceleration `-b J v - k d r`.
    aref: f64,
    /// MuJoCo's regulariser `(1 - d) / d diagApprox`.
    r: f64,
    inequality: bool,
}

impl Row {
    /// The row of Jacobian `j` at velocities `v`: error `err` at impedance `imp`, regulariser `r`, and
    /// its softness's [`SoftConstraint::gains`] `(k, b)`.
    fn new(j: Vec<f64>, err: f32, imp: f32, r: f64, (k, b): (f32, f32), v: &[f64], inequality: bool) -> Row {
        let vel: f64 = j.iter().zip(v).map(|(a, b)| a * b).sum();
        let aref = -(b as f64) * vel - (k * imp * err) as f64;
        Row { j, aref, r, inequality }
    }
}

/// MuJoCo's regulariser `(1 - d) / d diagApprox` of a row at impedance `imp`.
fn regulariser(imp: f32, diag_approx: f32) -> f64 {
    ((1.0 - imp) / imp * diag_approx) as f64
}

/// A dense Cholesky factorisation `L Lᵀ` of a small symmetric positive definite matrix (row-major), of
/// which it reads the lower triangle only.
#[derive(Debug, Clone, Default)]
struct Cholesky {
    l: Vec<f64>,
    n: usize,
    /// Each row's first nonzero column ([`Cholesky::factor`]).
    first: Vec<usize>,
}

impl Cholesky {
    fn new(a: Vec<f64>, n: usize) -> Option<Cholesky> {
        let mut c = Cholesky { l: a, n, first: Vec::new() };
        c.factor().then_some(c)
    }

    /// Factors the `n` x `n` matrix `a` into this one's storage; false where it is not positive definite.
    fn factor_from(&mut self, a: &[f64], n: usize) -> bool {
        self.l.clear();
        self.l.extend_from_slice(a);
        self.n = n;
        self.factor()
    }

    /// Factors `l` (a symmetric matrix, of which only the lower triangle is read) in place.
    fn factor(&mut self) -> bool {
        let n = self.n;
        // Each row's first nonzero column, which the factor keeps (its envelope): the coupled solve's
        // matrix is block-diagonal, the arm's and the object's, whenever no contact joins them. The
        // zeros left out of the sums below add nothing to them, so the factor is the dense one.
        self.first.clear();
        self.first.extend((0..n).map(|i| self.l[i * n..i * n + i].iter().position(|&x| x != 0.0).unwrap_or(i)));
        let first = &self.first;
        // Row by row (each entry's sum is the column-by-column one's), over row slices for the inner
        // products' sake.
        for (i, &first_i) in first.iter().enumerate() {
            let (above, below) = self.l.split_at_mut(i * n);
            let row_i = &mut below[..n];
            for (j, row_j) in above.chunks_exact(n).enumerate().skip(first_i) {
                let k0 = first_i.max(first[j]);
                let mut s = row_i[j];
                for (x, y) in row_i[k0..j].iter().zip(&row_j[k0..j]) {
                    s -= x * y;
                }
                row_i[j] = s / row_j[j];
            }
            let mut d = row_i[i];
            for x in &row_i[first_i..i] {
                d -= x * x;
            }
            if !(d > 0.0) {
                return false;
            }
            row_i[i] = d.sqrt();
        }
        true
    }

    fn solve(&self, b: &mut [f64]) {
        let (l, n, first) = (&self.l, self.n, &self.first);
        for i in 0..n {
            let mut s = b[i];
            for (x, y) in l[i * n + first[i]..i * n + i].iter().zip(&b[first[i]..i]) {
                s -= x * y;
            }
            b[i] = s / l[i * n + i];
        }
        for i in (0..n).rev() {
            let mut s = b[i];
            for k in i + 1..n {
                if first[k] <= i {
                    s -= l[k * n + i] * b[k];
                }
            }
            b[i] = s / l[i * n + i];
        }
    }
}

/// The arm's forward kinematics at each step when the robot integrates the arm: every link's pose
/// (as rapier's `Multibody::forward_kinematics` composes it), its centre of mass, and its Jacobian
/// (the centre of mass's velocity and the angular velocity over the DoFs), with only the columns of
/// the DoFs that move the link computed. rapier's own forward kinematics fills every column of
/// every link's Jacobian through general matrix products, a tenth of slide's step.
#[derive(Debug, Clone, Default)]
struct LinkKinematics {
    ndofs: usize,
    links: Vec<KinematicLink>,
    poses: Vec<Pose>,
    coms: Vec<Vector>,
    /// Per link, 6 x `ndofs`, column-major as rapier's `Jacobian`: link `l`'s DoF `c` column at
    /// `(l * ndofs + c) * 6`.
    jacobians: Vec<f32>,
}

/// What [`LinkKinematics`] keeps of a multibody link: its parent, centre of mass, joint frames and
/// free axes, and the DoFs that move it.
#[derive(Debug, Clone)]
struct KinematicLink {
    parent: Option<usize>,
    local_com: Vector,
    /// The joint's frame in the parent (its rotation) and its anchor in the link.
    frame1: Rotation,
    anchor2: Vector,
    /// (DoF, axis) of each free axis of the joint: 0-2 linear, 3-5 angular, in the joint's frame.
    free_axes: Vec<(usize, usize)>,
    /// The DoFs that move the link (its ancestors' and its own), ascending.
    moved_by: Vec<usize>,
}

impl LinkKinematics {
    /// The kinematics of `mb` at its joint coordinates (`bodies` holds its links' mass properties).
    fn new(mb: &Multibody, bodies: &RigidBodySet) -> LinkKinematics {
        let (count, n) = (mb.num_links(), mb.ndofs());
        let mut links: Vec<KinematicLink> = Vec::with_capacity(count);
        for link in mb.links() {
            let parent = link.parent_id();
            let locked = link.joint.data.locked_axes.bits();
            let free_axes: Vec<(usize, usize)> =
                (link.assembly_id()..).zip((0..6).filter(|&k| locked & (1 << k) == 0)).collect();
            // rapier's revolute and prismatic joints, and fixed ones: one free axis at most.
            debug_assert!(free_axes.len() <= 1, "a joint of one DoF or none");
            let mut moved_by = parent.map_or_else(Vec::new, |p| links[p].moved_by.clone());
            moved_by.extend(free_axes.iter().map(|&(dof, _)| dof));
            links.push(KinematicLink {
                parent,
                local_com: bodies[link.rigid_body_handle()].mass_properties().local_mprops.local_com,
                frame1: link.joint.data.local_frame1.rotation,
                anchor2: link.joint.data.local_frame2.translation,
                free_axes,
                moved_by,
            });
        }
        let mut kinematics = LinkKinematics {
            ndofs: n,
            links,
            poses: vec![Pose::IDENTITY; count],
            coms: vec![Vector::ZERO; count],
            jacobians: vec![0.0; count * 6 * n],
        };
        kinematics.update(mb);
        kinematics
    }

    /// Brings the poses, centres of mass and Jacobians to `mb`'s joint coordinates.
    fn update(&mut self, mb: &Multibody) {
        let n = self.ndofs;
        for (i, (link, joint)) in self.links.iter().zip(mb.links()).enumerate() {
            let parent_pose = link.parent.map_or(Pose::IDENTITY, |p| self.poses[p]);
            let pose = parent_pose * joint.joint.body_to_parent();
            let com = pose * link.local_com;
            self.poses[i] = pose;
            self.coms[i] = com;
            let (before, rest) = self.jacobians.split_at_mut(i * 6 * n);
            let jac = &mut rest[..6 * n];
            // The parent's columns, its centre of mass's velocity carried to this one's.
            if let Some(p) = link.parent {
                let (parent_jac, lever) = (LinkJacobian(&before[p * 6 * n..(p + 1) * 6 * n]), com - self.coms[p]);
                for &c in &self.links[p].moved_by {
                    let (lin, ang) = parent_jac.column(c);
                    let lin = lin + ang.cross(lever);
                    jac[c * 6..c * 6 + 6].copy_from_slice(&[lin.x, lin.y, lin.z, ang.x, ang.y, ang.z]);
                }
            }
            // The joint's own: a free linear axis moves the link along it, a free angular one turns it
            // about it through the joint's anchor, as rapier's joint Jacobian.
            for &(c, k) in &link.free_axes {
                let axis = parent_pose.rotation * link.frame1 * Vector::ith(k % 3, 1.0);
                let (lin, ang) =
                    if k < 3 { (axis, Vector::ZERO) } else { (axis.cross(com - pose * link.anchor2), axis) };
                jac[c * 6..c * 6 + 6].copy_from_slice(&[lin.x, lin.y, lin.z, ang.x, ang.y, ang.z]);
            }
        }
    }

    /// Link `link_id`'s Jacobian.
    fn jacobian(&self, link_id: usize) -> LinkJacobian<'_> {
        let size = 6 * self.ndofs;
        LinkJacobian(&self.jacobians[link_id * size..(link_id + 1) * size])
    }
}

/// A link's Jacobian, stored column-major as rapier's: per DoF, the centre of mass's velocity, then the
/// angular velocity.
#[derive(Debug, Clone, Copy)]
struct LinkJacobian<'a>(&'a [f32]);

impl LinkJacobian<'_> {
    /// DoF `c`'s column: (linear, angular).
    fn column(&self, c: usize) -> (Vector, Vector) {
        let col = &self.0[c * 6..c * 6 + 6];
        (Vector::new(col[0], col[1], col[2]), Vector::new(col[3], col[4], col[5]))
    }
}

/// The arm's multibody apart from the world, when the robot integrates it ([`ContactSolve::WithWeld`]):
/// rapier's solver steps every multibody in its world, and a multibody's links must be dynamic bodies
/// there. Here rapier's multibody gives the joints and their integration, the robot's own
/// `LinkKinematics` the poses and Jacobians, and the world holds each moving link as a kinematic body
/// at the link's pose, with its colliders.
#[derive(Debug, Clone)]
struct ArmChain {
    /// The multibody's bodies: the robot's links, with their mass properties and no colliders.
    bodies: RigidBodySet,
    /// The multibody (one).
    joints: MultibodyJointSet,
    /// (multibody link id, the world's kinematic body) of each moving link.
    proxies: Vec<(usize, RigidBodyHandle)>,
    /// The multibody's link poses and Jacobians, at every step.
    kinematics: LinkKinematics,
    /// The multibody link id of each moving link, by the index of its world body's handle
    /// ([`Robot::frame`]): within an action's steps only the kinematics move, and the world's bodies
    /// follow at its end ([`Robot::move_world_links`]).
    link_of_body: Vec<Option<usize>>,
    /// The contact filter, which keeps the pairs of bodies a joint connects apart and records the
    /// contact candidates.
    filter: ContactFilter,
}

/// The contact filter of the robot's collision detection ([`Robot::detect_collisions`]). It keeps apart
/// the pairs of bodies a joint connects (a moving link and its parent), as a multibody's links and their
/// parents are in rapier, and in MuJoCo (`filterparent`), and records every other pair that passes
/// rapier's filters (collision groups, body types) as a contact candidate. It asks rapier for no
/// contact manifold: the coupled solve computes each candidate's contacts itself, at every step.
#[derive(Debug, Default)]
struct ContactFilter {
    /// The pairs of the robot's bodies that a joint connects.
    jointed: Vec<(RigidBodyHandle, RigidBodyHandle)>,
    /// Every pair of colliders the filter has passed. Whether a pair passes never changes, so a pair
    /// that rapier does not filter again (neither collider has moved) stays a candidate.
    passed: Mutex<HashSet<(ColliderHandle, ColliderHandle)>>,
}

impl ContactFilter {
    fn passed(&self) -> MutexGuard<'_, HashSet<(ColliderHandle, ColliderHandle)>> {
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

impl ArmChain {
    /// Puts the world's kinematic links (`proxies`) at the multibody's link poses.
    fn move_proxies(&self, world_bodies: &mut RigidBodySet) {
        for &(link_id, body) in &self.proxies {
            world_bodies[body].set_position(self.kinematics.poses[link_id], false);
        }
    }

    /// The multibody's kinematics at its joint coordinates.
    fn update_kinematics(&mut self, root_joint: MultibodyJointHandle) {
        let mb = self.joints.get(root_joint).expect("root joint exists").0;
        self.kinematics.update(mb);
    }
}

/// A body's world-frame inertia about its centre of mass at `rotation`, `R diag(I) Rᵀ` from its
/// principal inertia and axes (parry's `world_inv_inertia` with the principal inertia in place of its
/// inverse; a kinematic body keeps no world inertia of its own).
fn world_inertia(rb: &RigidBody, rotation: &Rotation) -> AngularInertia {
    let local = &rb.mass_properties().local_mprops;
    let mut lhs = rapier3d::math::Matrix::from_quat(rotation * local.principal_inertia_local_frame);
    let rhs = lhs.transpose();
    let principal = local.principal_inertia();
    lhs.x_axis *= principal.x;
    lhs.y_axis *= principal.y;
    lhs.z_axis *= principal.z;
    AngularInertia::from_sdp_matrix(lhs * rhs)
}

/// Options for [`Robot::insert`].
#[derive(Debug, Clone, Copy)]
pub struct RobotOptions {
    /// Hold the fingers closed (`block_gripper`).
    pub block_gripper: bool,
    /// Friction of the robot's colliders (MuJoCo's 1, combined by maximum).
    pub friction: f32,
    /// How the robot's and the object's contacts are solved.
    pub contacts: ContactSolve,
}

impl Robot {
    /// Builds the robot in `world` with `base_link` at `base` and the joints at `state`, the weld's
    /// target on the gripper.
    pub fn insert(
        world: &mut PhysicsWorld,
        model: &RobotModel,
        base: Vector,
        state: &JointState,
        options: RobotOptions,
    ) -> Robot {
        use groups::*;
        let poses = model.link_poses(base, &state.q);
        let arm_groups = InteractionGroups::new(ARM, ARM | FINGERS | SCENE | BODY, InteractionTestMode::And);
        let finger_groups = InteractionGroups::new(FINGERS, ARM | SCENE | BODY, InteractionTestMode::And);
        let body_groups = InteractionGroups::new(BODY, ARM | FINGERS | SCENE, InteractionTestMode::And);
        let finger_links = [model.dof_links[7], model.dof_links[8]];
        // Solved with the weld, the arm is integrated here ([`Robot::integrate_positions`]): its
        // multibody is an `ArmChain` of its own and the world's links are kinematic bodies that carry
        // the colliders, which must still meet the table and the robot's fixed body.
        let own_integration = options.contacts == ContactSolve::WithWeld;
        // MuJoCo's tasks with `block_gripper` put the fingers back at 0 every step.
        let hold_fingers = own_integration && options.block_gripper;
        let mut chain = own_integration.then(|| ArmChain {
            bodies: RigidBodySet::new(),
            joints: MultibodyJointSet::new(),
            proxies: Vec::new(),
            kinematics: LinkKinematics::default(),
            link_of_body: Vec::new(),
            filter: ContactFilter::default(),
        });
        let link_collisions = if own_integration {
            ActiveCollisionTypes::default()
                | ActiveCollisionTypes::KINEMATIC_FIXED
                | ActiveCollisionTypes::KINEMATIC_KINEMATIC
        } else {
            ActiveCollisionTypes::default()
        };
        let mut handles: Vec<Option<RigidBodyHandle>> = vec![None; model.links.len()];
        let mut mb_handles: Vec<Option<RigidBodyHandle>> = vec![None; model.links.len()];
        let mut root_joint = None;
        // (model link index, body, parent body) of each moving link, for `dyn_links`.
        let mut moving = Vec::new();
        let mut contact_bodies = Vec::new();
        for (i, l) in model.links.iter().enumerate() {
            if l.shapes.is_empty() && l.mass.mass() == 0.0 {
                continue; // A site such as `grip`.
            }
            let moves = model.moves(i);
            let builder = if !moves {
                RigidBodyBuilder::fixed()
            } else if own_integration {
                RigidBodyBuilder::kinematic_position_based().additional_mass_properties(l.mass)
            } else {
                RigidBodyBuilder::dynamic().additional_mass_properties(l.mass).can_sleep(false)
            };
            let handle = world.bodies.insert(builder.pose(poses[i]));
            // The body the multibody holds: the world's, or its copy in the chain.
            let mb_handle = match &mut chain {
                Some(c) => {
                    let body = if moves {
                        RigidBodyBuilder::dynamic().additional_mass_properties(l.mass)
                    } else {
                        RigidBodyBuilder::fixed()
                    };
                    c.bodies.insert(body.pose(poses[i]))
                }
                None => handle,
            };
            for (shape, offset) in &l.shapes {
                world.colliders.insert_with_parent(
                    ColliderBuilder::new(shape.clone())
                        .position(*offset)
                        .density(0.0)
                        .friction(options.friction)
                        .friction_combine_rule(CoefficientCombineRule::Max)
                        .active_collision_types(if moves { link_collisions } else { ActiveCollisionTypes::default() })
                        .active_hooks(if own_integration {
                            ActiveHooks::FILTER_CONTACT_PAIRS
                        } else {
                            ActiveHooks::empty()
                        })
                        .collision_groups(if finger_links.contains(&i) {
                            finger_groups
                        } else if moves {
                            arm_groups
                        } else {
                            body_groups
                        }),
                    handle,
                    &mut world.bodies,
                );
            }
            // rapier sums a body's mass properties at its first step; the dynamics here read them before.
            world.bodies[handle].recompute_mass_properties_from_colliders(&world.colliders);
            if let Some(c) = &mut chain {
                c.bodies[mb_handle].recompute_mass_properties_from_colliders(&ColliderSet::new());
            }
            handles[i] = Some(handle);
            mb_handles[i] = Some(mb_handle);
            if !l.shapes.is_empty() {
                let invweight = MUJOCO_BODY_INVWEIGHT0.iter().find(|(n, _)| *n == l.name).map_or([0.0; 2], |(_, w)| *w);
                let geom = if finger_links.contains(&i) { FINGER_GEOM } else { ROBOT_GEOM };
                contact_bodies.push((i, handle, invweight, geom));
            }
            if moves {
                let parent_index = l.parent.expect("moving links have parents");
                let parent = handles[parent_index].expect("parents come first");
                let mb_parent = mb_handles[parent_index].expect("parents come first");
                moving.push((i, handle, parent));
                let frame1 = l.origin;
                let joint: GenericJoint = match l.joint_type {
                    JointType::Revolute | JointType::Continuous => {
                        // The limits are MuJoCo's soft ones, motors set each step (`Robot::update_limits`).
                        RevoluteJointBuilder::new(l.axis)
                            .local_anchor1(frame1.translation)
                            .local_anchor2(Vector::ZERO)
                            .contacts_enabled(false)
                            .build()
                            .into()
                    }
                    JointType::Prismatic => {
                        // Blocked fingers are held shut; free ones have MuJoCo's soft limits
                        // (`Robot::apply_constraints`).
                        let builder = PrismaticJointBuilder::new(l.axis)
                            .local_anchor1(frame1.translation)
                            .local_anchor2(Vector::ZERO)
                            .contacts_enabled(false);
                        let builder = if options.block_gripper { builder.limits([0.0, 0.0]) } else { builder };
                        builder.build().into()
                    }
                    _ => FixedJointBuilder::new().local_frame1(frame1).contacts_enabled(false).build().into(),
                };
                if let Some(c) = &mut chain {
                    // The links meet each other, as a multibody's do, but not their parents.
                    c.filter.jointed.push((parent, handle));
                }
                let joints = chain.as_mut().map_or(&mut world.multibody_joints, |c| &mut c.joints);
                let inserted = joints.insert(mb_parent, mb_handle, joint, true).expect("the robot is a tree");
                if i == model.dof_links[0] {
                    root_joint = Some(inserted);
                }
            }
        }
        let root_joint = root_joint.expect("the arm has a first joint");
        let gripper = handles[model.gripper].expect("gripper_link is a body");
        let fingers = [7, 8].map(|k| handles[model.dof_links[k]].expect("fingers are bodies"));
        let (mb_bodies, mb_joints) = match &mut chain {
            Some(c) => (&mut c.bodies, &mut c.joints),
            None => (&mut world.bodies, &mut world.multibody_joints),
        };
        // The multibody link id of model link `i`.
        let link_of = |joints: &MultibodyJointSet, i: usize| {
            let body = mb_handles[i].expect("moving links are bodies");
            joints.rigid_body_link(body).expect("moving links are multibody links").id
        };
        let dof_link_ids = model.dof_links.map(|i| link_of(mb_joints, i));
        let link_ids: Vec<usize> = moving.iter().map(|&(i, _, _)| link_of(mb_joints, i)).collect();
        let gripper_link_id = link_of(mb_joints, model.gripper);
        let contact_bodies: Vec<ContactBody> = contact_bodies
            .into_iter()
            .map(|(i, body, invweight, geom)| ContactBody {
                body,
                link_id: model.moves(i).then(|| link_of(mb_joints, i)),
                invweight,
                geom,
            })
            .collect();

        let (mb, _) = mb_joints.get_mut(root_joint).expect("root joint exists");
        mb.forward_kinematics(mb_bodies, true);
        debug_assert_eq!(mb.ndofs(), 9, "7 arm joints and 2 fingers");
        let mut q = vec![0.0; mb.ndofs()];
        for (k, &link_id) in dof_link_ids.iter().enumerate() {
            let link = mb.link(link_id).expect("link exists");
            let (l, dof) = (&model.links[model.dof_links[k]], link.assembly_id());
            let name = &l.joint_name;
            let armature = JOINT_ARMATURE.iter().find(|(n, _)| n == name).map_or(0.0, |(_, a)| *a);
            mb.damping_mut()[dof] = l.damping;
            mb.armature_mut()[dof] = armature;
            q[dof] = if hold_fingers && k >= 7 { 0.0 } else { state.q[k] };
        }
        // The bodies were placed at `state.q`; the joint coordinates start at zero, so move them there.
        mb.apply_displacements(&q);
        for (k, &link_id) in dof_link_ids.iter().enumerate() {
            let dof = mb.link(link_id).expect("link exists").assembly_id();
            mb.generalized_velocity_mut()[dof] = if hold_fingers && k >= 7 { 0.0 } else { state.qd[k] };
        }
        mb.forward_kinematics(mb_bodies, false);
        if !own_integration {
            // The links are the world's bodies; in a chain of their own nothing reads their poses, only
            // their kinematic copies' in the world (`ArmChain::move_proxies`).
            mb.update_rigid_bodies(mb_bodies, true);
        }
        if let Some(c) = &mut chain {
            c.proxies = moving.iter().zip(&link_ids).map(|(&(_, body, _), &id)| (id, body)).collect();
            let mb = c.joints.get(root_joint).expect("root joint exists").0;
            c.kinematics = LinkKinematics::new(mb, &c.bodies);
            for &(link_id, body) in &c.proxies {
                let index = body.into_raw_parts().0 as usize;
                if c.link_of_body.len() <= index {
                    c.link_of_body.resize(index + 1, None);
                }
                c.link_of_body[index] = Some(link_id);
            }
            c.move_proxies(&mut world.bodies);
        }
        let mb = arm_multibody(chain.as_ref(), world, root_joint);

        let mut dyn_links: Vec<DynLink> = moving
            .iter()
            .zip(&link_ids)
            .map(|(&(i, body, parent_body), &link_id)| {
                let l = &model.links[i];
                let link = mb.link(link_id).expect("link exists");
                let kind = match l.joint_type {
                    JointType::Revolute | JointType::Continuous => DofKind::Revolute,
                    JointType::Prismatic => DofKind::Prismatic,
                    _ => DofKind::Fixed,
                };
                DynLink {
                    body,
                    parent: moving.iter().position(|&(_, b, _)| b == parent_body),
                    parent_body,
                    anchor: l.origin.translation,
                    axis: l.axis,
                    kind,
                    dof: (kind != DofKind::Fixed).then(|| link.assembly_id()),
                    moved_by: Vec::new(),
                    link_id,
                }
            })
            .collect();
        for k in 0..dyn_links.len() {
            let mut moved_by = dyn_links[k].parent.map_or_else(Vec::new, |p| dyn_links[p].moved_by.clone());
            moved_by.extend(dyn_links[k].dof);
            dyn_links[k].moved_by = moved_by;
        }
        let held_dofs: Vec<usize> = if hold_fingers {
            dof_link_ids[7..].iter().map(|&id| mb.link(id).expect("finger link exists").assembly_id()).collect()
        } else {
            Vec::new()
        };
        let mocap = *world.bodies[gripper].position();
        // The weld's hold on the contacts: a 6-DoF joint from a fixed anchor (frame: the mocap pose) to
        // gripper_link, every axis a velocity motor toward the velocity MuJoCo's solve gives the step
        // (`Robot::apply_constraints`).
        let anchor = world.bodies.insert(RigidBodyBuilder::fixed());
        let mut hold = GenericJoint::default();
        hold.set_contacts_enabled(false);
        hold.set_local_frame1(mocap);
        for axis in WELD_AXES {
            hold.set_motor_model(axis, MotorModel::AccelerationBased);
        }
        // Solved with the weld, the contacts need no hold: rapier computes no contact impulse then.
        hold.set_enabled(options.contacts == ContactSolve::Rapier);
        let weld_hold = world.impulse_joints.insert(anchor, gripper, hold, true);
        let arm_limits = std::array::from_fn(|k| model.links[model.dof_links[k]].limits);
        Robot {
            mocap,
            weld_hold,
            contacts: options.contacts,
            dyn_links,
            gripper_link_id,
            contact_bodies,
            arm_limits,
            finger_limits: (!options.block_gripper)
                .then(|| model.links[model.dof_links[7]].limits.unwrap_or([0.0, 0.05])),
            finger_drive: None,
            held_dofs,
            chain,
            root_joint,
            dof_link_ids,
            gripper,
            fingers,
            grip_site: model.grip_site,
            scratch: ConstraintScratch::default(),
        }
    }

    fn multibody<'a>(&'a self, world: &'a PhysicsWorld) -> &'a Multibody {
        arm_multibody(self.chain.as_ref(), world, self.root_joint)
    }

    /// `body`'s pose and centre of mass at the arm's current joint coordinates: a moving link's from the
    /// multibody when the robot integrates the arm (its world copy moves once per action,
    /// [`Robot::move_world_links`]), any other body's from the world.
    fn frame(&self, bodies: &RigidBodySet, body: RigidBodyHandle) -> (Pose, Vector) {
        let index = body.into_raw_parts().0 as usize;
        match self.chain.as_ref().and_then(|c| Some((c, (*c.link_of_body.get(index)?)?))) {
            Some((c, link)) => (c.kinematics.poses[link], c.kinematics.coms[link]),
            None => (*bodies[body].position(), bodies[body].center_of_mass()),
        }
    }

    /// Link `link_id`'s Jacobian: the robot's own kinematics' when it integrates the arm, rapier's
    /// multibody's otherwise.
    fn jacobian<'a>(&'a self, mb: &'a Multibody, link_id: usize) -> LinkJacobian<'a> {
        match &self.chain {
            Some(chain) => chain.kinematics.jacobian(link_id),
            None => LinkJacobian(mb.body_jacobian(link_id).as_slice()),
        }
    }

    pub(crate) fn multibody_mut<'a>(&'a mut self, world: &'a mut PhysicsWorld) -> &'a mut Multibody {
        let joints = self.chain.as_mut().map_or(&mut world.multibody_joints, |c| &mut c.joints);
        joints.get_mut(self.root_joint).expect("root joint exists").0
    }

    /// The joint positions and velocities.
    pub fn joint_state(&self, world: &PhysicsWorld) -> JointState {
        self.joint_state_of(self.multibody(world))
    }

    fn joint_state_of(&self, mb: &Multibody) -> JointState {
        let v = mb.generalized_velocity();
        let mut state = JointState { q: [0.0; 9], qd: [0.0; 9] };
        for (k, &id) in self.dof_link_ids.iter().enumerate() {
            let link = mb.link(id).expect("link exists");
            let coords = link.joint().coords();
            // Revolute joints turn about their local x (angular coordinate 3), prismatic ones slide along it.
            state.q[k] = if k < 7 { coords[3] } else { coords[0] };
            state.qd[k] = v[link.assembly_id()];
        }
        state
    }

    /// `gripper_link`'s world pose.
    pub fn gripper_pose(&self, world: &PhysicsWorld) -> Pose {
        *world.bodies[self.gripper].position()
    }

    /// The grip site's world position and velocity (what the tasks observe).
    pub fn grip_site(&self, world: &PhysicsWorld) -> (Vector, Vector) {
        let p = world.bodies[self.gripper].position() * self.grip_site;
        (p, self.gripper_point_velocity(world, p).0)
    }

    /// The velocity of `gripper_link`'s point at `p` (world) and the link's angular velocity, from the
    /// joint velocities: rapier keeps no velocity on a kinematic link.
    fn gripper_point_velocity(&self, world: &PhysicsWorld, p: Vector) -> (Vector, Vector) {
        let mb = self.multibody(world);
        let (jac, v) = (self.jacobian(mb, self.gripper_link_id), mb.generalized_velocity());
        let (mut lin, mut ang) = (Vector::ZERO, Vector::ZERO);
        for c in 0..mb.ndofs() {
            let (jl, ja) = jac.column(c);
            lin += jl * v[c];
            ang += ja * v[c];
        }
        (lin + ang.cross(p - world.bodies[self.gripper].center_of_mass()), ang)
    }

    /// MuJoCo's `mocap_set_action`: the mocap moves to the gripper link's position plus `displacement`,
    /// with the orientation `normalize(gripper_quat + (1, 0, 1, 0))`. The gripper link's pose is read
    /// `lag` seconds back, as the task reads MuJoCo's poses ([`crate::FetchTask::observation_lag`]).
    pub fn move_mocap(&mut self, world: &PhysicsWorld, displacement: Vector, lag: f32) {
        let mut pose = self.gripper_pose(world);
        if lag > 0.0 {
            let (origin_velocity, ang) = self.gripper_point_velocity(world, pose.translation);
            pose = lagged(pose, origin_velocity, ang, lag);
        }
        let q = pose.rotation;
        // Quaternions in MuJoCo's (w, x, y, z) order; rapier's `Rotation` is glam's (x, y, z, w).
        let (w, x, y, z) = (q.w + 1.0, q.x, q.y + 1.0, q.z);
        let n = (w * w + x * x + y * y + z * z).sqrt();
        let rotation = Rotation::from_xyzw(x / n, y / n, z / n, w / n);
        self.mocap = Pose::from_parts(pose.translation + displacement, rotation);
    }

    /// MuJoCo's constraint solve of the weld and the arm's joint limits, in joint space, for a rapier step
    /// of `h` seconds that follows: the constraint force `f` of MuJoCo's soft constraints (see the module
    /// documentation) at the start of the step, applied as the velocity change `h M⁻¹ Jᵀ f`. rapier's own
    /// step then adds gravity, Coriolis forces and the joint damping through `M + h D`, as MuJoCo's Euler
    /// integrator does, and the contacts.
    ///
    /// Solved with the weld, it sets the arm's end-of-step joint velocities, which
    /// [`Robot::integrate_positions`] moves it by, and the object's. It reads the multibody's link
    /// poses and Jacobians as they are: every step ends in `forward_kinematics` (rapier's integration, or
    /// [`Robot::integrate_positions`]), as does [`Robot::insert`], so they are not recomputed.
    ///
    /// Returns false, leaving the velocities as they were, when a state gone non-finite (a blow-up of
    /// the solve, which the task flags as unstable) leaves no positive definite system to solve.
    pub fn apply_constraints(
        &mut self,
        world: &mut PhysicsWorld,
        weld: &SoftConstraint,
        limits: &SoftConstraint,
        h: f32,
        object: Option<RigidBodyHandle>,
    ) -> bool {
        let mut scratch = std::mem::take(&mut self.scratch);
        let solved = self.solve_constraints(world, weld, limits, h, object, &mut scratch);
        self.scratch = scratch;
        solved
    }

    /// [`Robot::apply_constraints`] in the buffers `s`; false when the state has gone non-finite.
    fn solve_constraints(
        &mut self,
        world: &mut PhysicsWorld,
        weld: &SoftConstraint,
        limits: &SoftConstraint,
        h: f32,
        object: Option<RigidBodyHandle>,
        s: &mut ConstraintScratch,
    ) -> bool {
        let gravity = world.gravity;
        let mb = self.multibody(world);
        let bodies = &world.bodies;
        let n = mb.ndofs();
        s.v.clear();
        s.v.extend(mb.generalized_velocity().iter().map(|&x| x as f64));
        let v = &s.v;
        // Joint-space inertia M (with MuJoCo's armature) and the smooth force: gravity, minus the bias
        // (Coriolis, centrifugal, gyroscopic) forces, minus the joint damping, plus the finger actuators.
        let m = zeroed(&mut s.m, n * n);
        let force = zeroed(&mut s.force, n);
        for i in 0..n {
            m[i * n + i] = mb.armature()[i] as f64;
            force[i] = -(mb.damping()[i] as f64) * v[i];
        }
        // Per link: angular velocity, linear and angular bias acceleration (qdd = 0) at the centre of mass.
        let kin = &mut s.kin;
        kin.clear();
        for l in &self.dyn_links {
            let rb = &bodies[l.body];
            let (pose, c) = self.frame(bodies, l.body);
            let jac = self.jacobian(mb, l.link_id);
            // Only the DoFs that move the link: the other columns of its Jacobian are zero.
            let cols = &l.moved_by;
            let mut w = Vector::ZERO;
            for &c in cols {
                w += jac.column(c).1 * v[c] as f32;
            }
            let (wp, ap, alphap, cp) = match l.parent {
                Some(p) => (kin[p].0, kin[p].1, kin[p].2, self.frame(bodies, self.dyn_links[p].body).1),
                None => (Vector::ZERO, Vector::ZERO, Vector::ZERO, self.frame(bodies, l.parent_body).1),
            };
            let origin = self.frame(bodies, l.parent_body).0 * l.anchor;
            let axis = pose.rotation * l.axis;
            let qd = l.dof.map_or(0.0, |d| v[d] as f32);
            let (r1, r2) = (origin - cp, c - origin);
            let mut alpha = alphap;
            let mut a = ap + alphap.cross(r1) + wp.cross(wp.cross(r1));
            match l.kind {
                DofKind::Revolute => alpha += wp.cross(axis * qd),
                DofKind::Prismatic => a += 2.0 * wp.cross(axis * qd),
                DofKind::Fixed => {}
            }
            a += alpha.cross(r2) + w.cross(w.cross(r2));
            kin.push((w, a, alpha));
            let mass = rb.mass();
            let inertia = world_inertia(rb, &pose.rotation);
            let wrench_lin = gravity * mass - a * mass;
            let wrench_ang = -(inertia * alpha + w.cross(inertia * w));
            for (i1, &c1) in cols.iter().enumerate() {
                // M += Jᵀ diag(m, I) J, column c1 of the linear part and of the angular part.
                let (jl, ja) = jac.column(c1);
                force[c1] += (jl.dot(wrench_lin) + ja.dot(wrench_ang)) as f64;
                let ija = inertia * ja;
                for &c2 in &cols[i1..] {
                    let (kl, ka) = jac.column(c2);
                    let e = (mass * jl.dot(kl) + ija.dot(ka)) as f64;
                    m[c1 * n + c2] += e;
                    if c2 != c1 {
                        m[c2 * n + c1] += e;
                    }
                }
            }
        }
        // The finger actuators' explicit force, which the velocity change carries too.
        let actuator = zeroed(&mut s.actuator, n);
        if let (Some((targets, kp)), Some(_)) = (self.finger_drive, self.finger_limits) {
            for (k, &id) in self.dof_link_ids[7..].iter().enumerate() {
                let link = mb.link(id).expect("finger link exists");
                actuator[link.assembly_id()] = (kp * (targets[k] - link.joint.coords()[0])) as f64;
            }
        }
        for (f, a) in force.iter_mut().zip(actuator.iter()) {
            *f += a;
        }
        // A held DoF leaves the problem: its row and column of M are the identity's and no force or
        // constraint moves it, so its acceleration is zero and the rest is the arm with it locked.
        for &d in &self.held_dofs {
            for c in 0..n {
                m[d * n + c] = 0.0;
                m[c * n + d] = 0.0;
            }
            m[d * n + d] = 1.0;
            force[d] = 0.0;
            actuator[d] = 0.0;
        }
        // Positive definite in any finite state; a state gone non-finite (a solver blow-up) ends the solve.
        if !s.inertia.factor_from(m, n) {
            return false;
        }
        let chol = &s.inertia;
        s.a0.clear();
        s.a0.extend_from_slice(force);
        let a0 = &mut s.a0;
        chol.solve(a0);

        // Constraint rows: Jacobian, error, MuJoCo's reference acceleration and regulariser, inequality.
        // The last step's rows lend their storage.
        let (rows, spare) = (&mut s.rows, &mut s.spare_rows);
        spare.extend(rows.drain(..).map(|r| r.j));
        let (pose, com) = self.frame(bodies, self.gripper);
        let jac = self.jacobian(mb, self.gripper_link_id);
        let d = pose.translation - com;
        let qg = pose.rotation;
        let qm = self.mocap.rotation;
        let lin_err = pose.translation - self.mocap.translation;
        let rot = qm.conjugate() * qg;
        let rot_err = Vector::new(rot.x, rot.y, rot.z);
        let r6 = [lin_err.x, lin_err.y, lin_err.z, rot_err.x, rot_err.y, rot_err.z];
        let norm = r6.iter().map(|x| x * x).sum::<f32>().sqrt();
        let imp = weld.impedance(norm).clamp(1e-4, 0.9999);
        // d/dt imag(conj(qm) qg) = E w, E's column k = imag(0.5 conj(qm) (0, e_k) qg).
        let e_cols = [Vector::X, Vector::Y, Vector::Z].map(|e| {
            let p = qm.conjugate() * Rotation::from_xyzw(e.x, e.y, e.z, 0.0) * qg;
            Vector::new(p.x, p.y, p.z) * 0.5
        });
        for k in 0..6 {
            let mut j = take_row(spare, n);
            for (c, out) in j.iter_mut().enumerate() {
                let (jl, ja) = jac.column(c);
                *out = if k < 3 {
                    (jl + ja.cross(d))[k] as f64
                } else {
                    (e_cols[0] * ja.x + e_cols[1] * ja.y + e_cols[2] * ja.z)[k - 3] as f64
                };
            }
            let invweight = MUJOCO_GRIPPER_INVWEIGHT0[usize::from(k >= 3)];
            rows.push(Row::new(j, r6[k], imp, regulariser(imp, invweight), weld.gains(h), v, false));
        }
        // A joint past a limit gets one inequality row on its own DoF.
        let state = self.joint_state_of(mb);
        let mut limit_rows = |k: usize, [lo, hi]: [f32; 2], invweight: f32, softness: &SoftConstraint| {
            let q = state.q[k];
            let dof = mb.link(self.dof_link_ids[k]).expect("joint link exists").assembly_id();
            for (dist, sign) in [(q - lo, 1.0), (hi - q, -1.0)] {
                if dist < 0.0 {
                    let mut j = take_row(spare, n);
                    j[dof] = sign;
                    let imp = softness.impedance(dist).clamp(1e-4, 0.9999);
                    rows.push(Row::new(j, dist, imp, regulariser(imp, invweight), softness.gains(h), v, true));
                }
            }
        };
        for (k, range) in self.arm_limits.iter().enumerate() {
            if let Some(range) = *range {
                limit_rows(k, range, MUJOCO_ARM_DOF_INVWEIGHT0[k], limits);
            }
        }
        if let Some(range) = self.finger_limits {
            for k in 7..9 {
                limit_rows(k, range, MUJOCO_FINGER_DOF_INVWEIGHT0, &FINGER_LIMITS);
            }
        }

        if self.contacts == ContactSolve::WithWeld {
            let Some(dv_object) = self.coupled_solve(world, mb, rows, spare, m, a0, v, h, object, &mut s.coupled)
            else {
                return false;
            };
            let dv = &s.coupled.acc;
            // MuJoCo's Euler step, implicit in the joint damping: `v + h (M + h D)⁻¹ (F + Jᵀ f)`, with
            // `F` the smooth force above (actuators included) and `Jᵀ f = M dv`.
            let total = force;
            for (r, t) in total.iter_mut().enumerate() {
                *t += (0..n).map(|c| m[r * n + c] * dv[c]).sum::<f64>();
            }
            let mh = m;
            for i in 0..n {
                if !self.held_dofs.contains(&i) {
                    mh[i * n + i] += h as f64 * mb.damping()[i] as f64;
                }
            }
            if !s.damped.factor_from(mh, n) {
                return false;
            }
            s.damped.solve(total);
            let mut vel = self.multibody_mut(world).generalized_velocity_mut();
            for c in 0..n {
                vel[c] = (v[c] + h as f64 * total[c]) as f32;
            }
            if let Some(o) = object {
                let rb = &mut world.bodies[o];
                let lin = Vector::new(dv_object[0], dv_object[1], dv_object[2]) * h;
                let ang = Vector::new(dv_object[3], dv_object[4], dv_object[5]) * h;
                rb.set_linvel(rb.linvel() + lin, true);
                rb.set_angvel(rb.angvel() + ang, true);
            }
            return true;
        }
        // X = M⁻¹ Jᵀ, A = J X; solve (A + R) f = aref - J a0 over the active rows (MuJoCo's soft
        // constraints are exact there: equality rows always, a limit while it pushes).
        let nr = rows.len();
        let mact = actuator;
        chol.solve(mact);
        let x: Vec<Vec<f64>> = rows
            .iter()
            .map(|r| {
                let mut col = r.j.clone();
                chol.solve(&mut col);
                col
            })
            .collect();
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(p, q)| p * q).sum::<f64>();
        let amat: Vec<f64> = (0..nr * nr).map(|ij| dot(&rows[ij / nr].j, &x[ij % nr])).collect();
        let b: Vec<f64> = rows.iter().map(|r| r.aref - dot(&r.j, a0)).collect();
        let mut active: Vec<bool> = vec![true; nr];
        let mut f = vec![0.0f64; nr];
        for _ in 0..8 {
            let idx: Vec<usize> = (0..nr).filter(|&i| active[i]).collect();
            let k = idx.len();
            let mut sys = vec![0.0f64; k * k];
            let mut rhs: Vec<f64> = idx.iter().map(|&i| b[i]).collect();
            for (p, &i) in idx.iter().enumerate() {
                for (q, &jj) in idx.iter().enumerate() {
                    sys[p * k + q] = amat[i * nr + jj];
                }
                sys[p * k + p] += rows[i].r;
            }
            let Some(system) = Cholesky::new(sys, k) else { return false };
            system.solve(&mut rhs);
            f.iter_mut().for_each(|x| *x = 0.0);
            for (p, &i) in idx.iter().enumerate() {
                f[i] = rhs[p];
            }
            // An inequality row is active where it pushes: f >= 0, equivalently J a <= aref.
            let mut changed = false;
            for i in 0..nr {
                if !rows[i].inequality {
                    continue;
                }
                let jar = (0..nr).map(|jj| amat[i * nr + jj] * f[jj]).sum::<f64>() - b[i];
                let want = if active[i] { f[i] > 0.0 } else { jar < 0.0 };
                if want != active[i] {
                    active[i] = want;
                    changed = true;
                }
            }
            if !changed {
                break;
            }
        }
        // MuJoCo's velocity at the end of the step, `v + h (M + h D)⁻¹ (F + Jᵀ f)`, which the weld holds
        // the gripper to while rapier solves the contacts: per row, a velocity motor that takes out the
        // share `A / (A + R)` of a disturbance that MuJoCo's coupled solve lets the weld take.
        let total = force;
        for (row, &fi) in rows.iter().zip(f.iter()).take(nr) {
            for (t, &jc) in total.iter_mut().zip(row.j.iter()).take(n) {
                *t += jc * fi;
            }
        }
        let mh = m;
        for i in 0..n {
            mh[i * n + i] += h as f64 * mb.damping()[i] as f64;
        }
        if !s.damped.factor_from(mh, n) {
            return false;
        }
        s.damped.solve(total);
        let v_end: Vec<f64> = (0..n).map(|c| v[c] + h as f64 * total[c]).collect();
        let lin =
            Vector::new(dot(&rows[0].j, &v_end) as f32, dot(&rows[1].j, &v_end) as f32, dot(&rows[2].j, &v_end) as f32);
        let mut ang = Vector::ZERO;
        for (c, &vc) in v_end.iter().enumerate() {
            ang += jac.column(c).1 * vc as f32;
        }
        let inv = self.mocap.rotation.inverse();
        let (lin, ang) = (inv * lin, inv * ang);
        let targets = [lin.x, lin.y, lin.z, ang.x, ang.y, ang.z];
        let mut vel = self.multibody_mut(world).generalized_velocity_mut();
        for c in 0..n {
            let dv: f64 = ((0..nr).map(|i| x[i][c] * f[i]).sum::<f64>() + mact[c]) * h as f64;
            vel[c] += dv as f32;
        }
        let joint = &mut world.impulse_joints.get_mut(self.weld_hold, false).expect("weld exists").data;
        joint.set_local_frame1(self.mocap);
        for (k, axis) in WELD_AXES.into_iter().enumerate() {
            let share = (amat[k * nr + k] / (amat[k * nr + k] + rows[k].r)).min(0.999) * WELD_HOLD;
            let damping = (share / (h as f64 * (1.0 - share))) as f32;
            joint.set_motor(axis, 0.0, targets[k], 0.0, damping);
        }
        true
    }

    /// Moves the arm by `h` seconds at the joint velocities [`Robot::apply_constraints`] left, when the
    /// contacts are solved with the weld (the world's links are kinematic bodies, and the object is
    /// stepped on its own): the arm's semi-implicit Euler step ends here, as
    /// MuJoCo's (`q + h v⁺`), with the links' poses and Jacobians brought up to date for the next step.
    /// With [`ContactSolve::Rapier`] rapier integrates the arm itself and this does nothing.
    pub fn integrate_positions(&mut self, h: f32) {
        let Some(chain) = &mut self.chain else { return };
        let (mb, _) = chain.joints.get_mut(self.root_joint).expect("root joint exists");
        let v = &mut self.scratch.qd;
        v.clear();
        v.extend(mb.generalized_velocity().iter());
        for link in mb.links_mut() {
            if link.joint.ndofs() > 0 {
                let dof = link.assembly_id();
                link.joint.integrate(h, &v[dof..]);
            }
        }
        chain.update_kinematics(self.root_joint);
    }

    /// Puts the world's links at the arm's pose, once per action when the robot integrates the arm
    /// (after its steps): within them only the robot's own link frames move, and
    /// rapier's collision detection, the observations and anything else that reads the world's bodies
    /// see them here.
    pub fn move_world_links(&mut self, world: &mut PhysicsWorld) {
        let Some(chain) = &self.chain else { return };
        chain.move_proxies(&mut world.bodies);
    }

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

    /// MuJoCo's constraint solve with the contacts in it ([`ContactSolve::WithWeld`]): the weld
    /// and limit `rows` (over the arm's `n` DoFs) and one row per edge of each contact's friction
    /// pyramid (MuJoCo's default cone, `condim` 3, or 4 with the fingers' torsional friction), over the
    /// arm's DoFs and the object's six (linear, angular velocity, world frame). The contacts of each
    /// candidate pair ([`Robot::detect_collisions`]) are computed afresh at the current poses, as
    /// MuJoCo's collision runs at the start of its step (a finger that passed 5 mm over a block's edge
    /// since the action began would meet its side face); each point
    /// sits midway between the two surfaces. Their `solref`/`solimp` are the two geoms' mean,
    /// their margin the larger, their `diagApprox` and regulariser MuJoCo's (`mj_diagApprox`,
    /// `mj_makeImpedance`). Solved in MuJoCo's primal form by Newton's method. Returns the constraint
    /// acceleration of the arm's DoFs and of the object, or `None` when the state has gone non-finite.
    #[allow(clippy::too_many_arguments)]
    fn coupled_solve(
        &self,
        world: &PhysicsWorld,
        mb: &Multibody,
        rows: &mut Vec<Row>,
        spare: &mut Vec<Vec<f64>>,
        m_arm: &[f64],
        a0: &[f64],
        v_arm: &[f64],
        h: f32,
        object: Option<RigidBodyHandle>,
        s: &mut CoupledScratch,
    ) -> Option<[f32; 6]> {
        let bodies = &world.bodies;
        let n = v_arm.len();
        let no = if object.is_some() { 6 } else { 0 };
        let nt = n + no;
        for r in rows.iter_mut() {
            r.j.resize(nt, 0.0);
        }
        let v = &mut s.vt;
        v.clear();
        v.extend_from_slice(v_arm);
        // The object's mass and world inertia.
        let mut mass = 0.0f32;
        let mut inertia = [[0.0f32; 3]; 3];
        if let Some(o) = object {
            let rb = &bodies[o];
            v.extend([rb.linvel().x, rb.linvel().y, rb.linvel().z].map(f64::from));
            v.extend([rb.angvel().x, rb.angvel().y, rb.angvel().z].map(f64::from));
            mass = rb.mass();
            let i = rb.mass_properties().effective_angular_inertia();
            inertia = [[i.m11, i.m12, i.m13], [i.m12, i.m22, i.m23], [i.m13, i.m23, i.m33]];
        }
        // Adds `sign` times the Jacobian of (linear velocity along `lin` at `p` + angular velocity along `ang`).
        let add = |j: &mut [f64], side: ContactSide, sign: f32, lin: Vector, ang: Vector, p: Vector| match side {
            ContactSide::Fixed => {}
            ContactSide::Link(id, body) => {
                let jac = self.jacobian(mb, id);
                let r = p - self.frame(bodies, body).1;
                let mut add_column = |c: usize| {
                    if !self.held_dofs.contains(&c) {
                        let (jl, ja) = jac.column(c);
                        j[c] += (sign * (lin.dot(jl + ja.cross(r)) + ang.dot(ja))) as f64;
                    }
                };
                // Only the DoFs that move the link: the other columns of its Jacobian are zero.
                match &self.chain {
                    Some(chain) => chain.kinematics.links[id].moved_by.iter().for_each(|&c| add_column(c)),
                    None => (0..n).for_each(add_column),
                }
            }
            ContactSide::Object(body) => {
                let r = p - bodies[body].center_of_mass();
                let rl = r.cross(lin) + ang;
                for k in 0..3 {
                    j[n + k] += (sign * lin[k]) as f64;
                    j[n + 3 + k] += (sign * rl[k]) as f64;
                }
            }
        };
        let collider_pose = |co: &Collider| match co.parent() {
            Some(p) => self.frame(bodies, p).0 * co.position_wrt_parent().copied().unwrap_or(Pose::IDENTITY),
            None => *co.position(),
        };
        let manifolds = &mut s.manifolds;
        let points = &mut s.points;
        let sphere_cache = &mut s.bounding_spheres;
        let directions_j = &mut s.directions_j;
        for j in directions_j.iter_mut() {
            zeroed(j, nt);
        }
        for candidate in s.candidates.iter_mut() {
            let Candidate { colliders: key, sides: (s1, s2), margin, soft, torsion, mu, tran, .. } = *candidate;
            let (c1, c2) = (&world.colliders[key.0], &world.colliders[key.1]);
            let (pose1, pose2) = (collider_pose(c1), collider_pose(c2));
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
                        continue;
                    }
                    None
                }
                _ => {
                    let spheres = (bounding_sphere(sphere_cache, key.0, c1), bounding_sphere(sphere_cache, key.1, c2));
                    if let Some((gap, from1, from2)) = candidate.apart
                        && gap - drift(&from1, &pose1, &spheres.0) - drift(&from2, &pose2, &spheres.1) > far
                    {
                        continue;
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
                    continue;
                }
            }
            let gains = soft.gains(h);
            // The pair's points: a cylinder's cap on a box face is MuJoCo's rim point, any other pair's
            // parry's, of which MuJoCo's collision keeps what `keep_mujocos_points` says.
            points.clear();
            if let Some(cap) = cylinder_cap_on_box_face(c1.shape(), &pose1, c2.shape(), &pose2) {
                points.push(cap);
            } else {
                manifolds.clear();
                // Every pair of the Fetch scene is of convex shapes, which the default dispatcher supports.
                let _ = DefaultQueryDispatcher.contact_manifolds(
                    &pos12,
                    c1.shape(),
                    c2.shape(),
                    margin,
                    manifolds,
                    &mut None,
                );
                if !both_boxes {
                    // Each point lies at least the distance apart along the direction GJK ended on (the
                    // contact normal, or a separating axis where the pair is beyond the margin).
                    candidate.separating_axis =
                        manifolds.first().map(|m| m.local_n1).filter(|n| n.length_squared() > 0.5);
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
            }
            for &PointContact { point: p, normal, dist } in points.iter() {
                if dist >= margin {
                    continue;
                }
                // MuJoCo's contact frame (`mju_makeFrame`): the first tangent is y (or z) made normal.
                let seed = if normal.y.abs() < 0.5 { Vector::Y } else { Vector::Z };
                let t1 = (seed - normal * normal.dot(seed)).normalize();
                let t2 = normal.cross(t1);
                // The Jacobians of the normal, the two tangents and (with torsion) the spin about the normal.
                let directions =
                    [(normal, Vector::ZERO), (t1, Vector::ZERO), (t2, Vector::ZERO), (Vector::ZERO, normal)];
                let count = if torsion.is_some() { 4 } else { 3 };
                for (j, &(lin, ang)) in directions_j.iter_mut().zip(&directions).take(count) {
                    j.fill(0.0);
                    add(j, s2, 1.0, lin, ang, p);
                    add(j, s1, -1.0, lin, ang, p);
                }
                let (jn, tangents) = directions_j.split_first().expect("four directions");
                let frictions = [mu, mu, torsion.unwrap_or(0.0)];
                let imp = soft.impedance(dist - margin).clamp(1e-4, 0.9999);
                let r0 = (1.0 - imp) / imp * tran * (1.0 + mu * mu);
                let rpy = (2.0 * mu * mu * r0).max(1e-12) as f64;
                for (jt, m) in tangents.iter().zip(frictions).take(count - 1) {
                    for sign in [1.0f64, -1.0] {
                        let mut j = take_row(spare, 0);
                        j.extend(jn.iter().zip(jt).map(|(a, b)| a + sign * m as f64 * b));
                        rows.push(Row::new(j, dist - margin, imp, rpy, gains, v, true));
                    }
                }
            }
        }
        // MuJoCo's primal problem (its Newton solver): the acceleration `a` minimising
        // `0.5 (a - a0)ᵀ M (a - a0) + sum 0.5 D (J a - aref)²` over the equality rows and the inequality
        // rows with `J a < aref`, `D = 1 / R`; the force of a row is `-D (J a - aref)`. `M` is
        // block-diagonal (the arm's, the object's); the cost is piecewise quadratic and convex, so Newton
        // steps with an exact line search end on the minimum.
        let rows = &*rows;
        let mt = zeroed(&mut s.mt, nt * nt);
        for r in 0..n {
            mt[r * nt..r * nt + n].copy_from_slice(&m_arm[r * n..r * n + n]);
        }
        if no > 0 {
            for k in 0..3 {
                mt[(n + k) * nt + n + k] = mass as f64;
                for c in 0..3 {
                    mt[(n + 3 + k) * nt + n + 3 + c] = inertia[k][c] as f64;
                }
            }
        }
        let mt = &*mt;
        let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(p, q)| p * q).sum::<f64>();
        let a0t = &mut s.a0t;
        a0t.clear();
        a0t.extend_from_slice(a0);
        if no > 0 {
            a0t.extend([0.0, 0.0, world.gravity.z as f64, 0.0, 0.0, 0.0]);
        }
        let a0t = &*a0t;
        let d = &mut s.d;
        d.clear();
        d.extend(rows.iter().map(|r| 1.0 / r.r));
        let mul_m = |x: &[f64], out: &mut [f64]| {
            for (r, o) in out.iter_mut().enumerate() {
                *o = dot(&mt[r * nt..(r + 1) * nt], x);
            }
        };
        let is_active = |i: usize, e: f64| !rows[i].inequality || e < 0.0;
        // Each row touches few DoFs (a block on the table only the block's six): the products below run
        // over a row's nonzero entries, which gives the same sums as the dense ones.
        // Row i's entries are `nonzero[nonzero_end[i - 1]..nonzero_end[i]]`.
        let (nonzero, nonzero_end) = (&mut s.nonzero, &mut s.nonzero_end);
        nonzero.clear();
        nonzero_end.clear();
        for r in rows {
            nonzero.extend(r.j.iter().copied().enumerate().filter(|&(_, x)| x != 0.0));
            nonzero_end.push(nonzero.len());
        }
        let entries = |i: usize| &nonzero[if i == 0 { 0 } else { nonzero_end[i - 1] }..nonzero_end[i]];
        let row_dot = |i: usize, x: &[f64]| entries(i).iter().map(|&(k, jk)| jk * x[k]).sum::<f64>();
        let (e, js) = (zeroed(&mut s.e, rows.len()), zeroed(&mut s.js, rows.len()));
        let (da, grad) = (zeroed(&mut s.da, nt), zeroed(&mut s.grad, nt));
        let a = &mut s.a;
        a.clear();
        a.extend_from_slice(a0t);
        let (step, ms) = (zeroed(&mut s.step, nt), zeroed(&mut s.ms, nt));
        // The Hessian `M + sum D Jᵀ J` over the active rows, only its lower triangle (the Cholesky
        // factorisation reads no other). The equality rows (the weld's) come first and are always
        // active: their share, summed once here, is the same at every iteration.
        let n_eq = rows.iter().take_while(|r| !r.inequality).count();
        let add_to_hessian = |h: &mut [f64], i: usize| {
            let entries = entries(i);
            for &(p, jp) in entries {
                let (row, djp) = (&mut h[p * nt..(p + 1) * nt], d[i] * jp);
                for &(q, jq) in entries.iter().take_while(|&&(q, _)| q <= p) {
                    row[q] += djp * jq;
                }
            }
        };
        let hess_eq = &mut s.hess_eq;
        hess_eq.clear();
        hess_eq.extend_from_slice(mt);
        for i in 0..n_eq {
            add_to_hessian(hess_eq, i);
        }
        let hess = &mut s.hess;
        zeroed(&mut hess.l, nt * nt);
        hess.n = nt;
        let active = &mut s.active;
        active.clear();
        active.resize(rows.len(), false);
        let mut full_step = false;
        for _ in 0..NEWTON_ITERATIONS {
            for (i, ei) in e.iter_mut().enumerate() {
                *ei = row_dot(i, a) - rows[i].aref;
            }
            // A full Newton step on the piece of the cost where the rows it took as active are the
            // active ones ends on that piece's minimum: if they still are, it is the cost's.
            if full_step && (0..rows.len()).all(|i| is_active(i, e[i]) == active[i]) {
                break;
            }
            for (i, flag) in active.iter_mut().enumerate() {
                *flag = is_active(i, e[i]);
            }
            for ((d, x), y) in da.iter_mut().zip(a.iter()).zip(a0t) {
                *d = x - y;
            }
            mul_m(da, grad);
            hess.l.copy_from_slice(hess_eq);
            for i in 0..rows.len() {
                if !active[i] {
                    continue;
                }
                for &(p, jp) in entries(i) {
                    grad[p] += d[i] * e[i] * jp;
                }
                if i >= n_eq {
                    add_to_hessian(&mut hess.l, i);
                }
            }
            for (s, g) in step.iter_mut().zip(grad.iter()) {
                *s = -g;
            }
            if !hess.factor() {
                return None;
            }
            hess.solve(step);
            // Exact line search on the piecewise quadratic: 1-D Newton from alpha = 1.
            for (i, j) in js.iter_mut().enumerate() {
                *j = row_dot(i, step);
            }
            mul_m(step, ms);
            let (sms, das) = (dot(step, ms), dot(da, ms));
            let mut alpha = 1.0f64;
            for _ in 0..20 {
                let (mut d1, mut d2) = (das + alpha * sms, sms);
                for i in 0..rows.len() {
                    let ei = e[i] + alpha * js[i];
                    if is_active(i, ei) {
                        d1 += d[i] * ei * js[i];
                        d2 += d[i] * js[i] * js[i];
                    }
                }
                let next = alpha - d1 / d2;
                if (next - alpha).abs() <= 1e-12 * alpha.abs().max(1.0) {
                    alpha = next;
                    break;
                }
                alpha = next;
            }
            full_step = (alpha - 1.0).abs() <= 1e-9;
            let mut moved = 0.0f64;
            for (x, s) in a.iter_mut().zip(step.iter()) {
                *x += alpha * s;
                moved = moved.max((alpha * s).abs());
            }
            if moved <= 1e-10 * (1.0 + a.iter().fold(0.0f64, |m, x| m.max(x.abs()))) {
                break;
            }
        }
        let acc = &mut s.acc;
        acc.clear();
        acc.extend(a.iter().zip(a0t).map(|(x, y)| x - y));
        let mut object_acc = [0.0f32; 6];
        for k in 0..no {
            object_acc[k] = acc[n + k] as f32;
        }
        acc.truncate(n);
        Some(object_acc)
    }

    /// Drives the fingers like MuJoCo's position actuators: force `kp (target - q)`.
    /// The force is explicit, as MuJoCo's, and applied with the constraints ([`Robot::apply_constraints`]).
    pub fn set_finger_targets(&mut self, targets: [f32; 2], kp: f32) {
        self.finger_drive = Some((targets, kp));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rapier3d::parry::query::TrackedContact;
    use rapier3d::parry::shape::PackedFeatureId;

    #[test]
    fn the_model_has_mujocos_arm() {
        let m = RobotModel::fetch().unwrap();
        let shoulder = &m.links[m.dof_links[0]];
        assert_eq!(shoulder.joint_name, "shoulder_pan_joint");
        assert_eq!(shoulder.damping, 50.0);
        assert_eq!(shoulder.limits, Some([-1.6056, 1.6056]));
        assert!(m.links[m.dof_links[2]].limits.is_none(), "upperarm roll is continuous");
        assert_eq!(m.grip_site(), Vector::new(0.02, 0.0, 0.0));
        assert!((0..m.links.len()).filter(|&i| m.moves(i)).count() >= 10);
    }

    #[test]
    fn a_gap_along_an_axis_bounds_the_distance_where_parrys_test_sees_an_overlap() {
        // A finger box and the slide's puck from a slide episode: 2.7 mm apart (sampled), where
        // parry's GJK reports the two overlapping by 0.9 mm.
        let finger = Cuboid::new(Vector::new(0.0385, 0.007, 0.0135));
        let puck = Cylinder::new(0.02, 0.025);
        let pos12 = Pose::from_parts(
            Vector::new(0.050832763, 0.021443319, 0.03462263),
            Rotation::from_xyzw(0.5433677, -0.4583044, 0.41782054, 0.5658044),
        );
        let axis = Vector::new(0.20546292, 0.62806606, 0.7505452).normalize();
        let gap = gap_along(axis, &pos12, &finger, &puck);
        assert!(gap > 0.002 && gap < 0.00273, "gap {gap}");
        // Along the axis the other way, or across it, they overlap.
        assert!(gap_along(-axis, &pos12, &finger, &puck) < 0.0);
        let mut manifolds: Vec<ContactManifold<(), ()>> = Vec::new();
        let _ = DefaultQueryDispatcher.contact_manifolds(&pos12, &finger, &puck, 0.0, &mut manifolds, &mut None);
        let deepest = manifolds.iter().flat_map(|m| m.points.iter().map(|p| p.dist)).fold(f32::INFINITY, f32::min);
        assert!(
            deepest < 0.0,
            "parry's test now finds the pair apart ({deepest}): the separating axes only save time (docs/arm-physics.md)"
        );
    }

    #[test]
    fn mujocos_collision_keeps_every_point_of_two_boxes_and_the_deepest_of_other_pairs() {
        let manifold = |dists: &[f32]| {
            let mut m = ContactManifold::<(), ()>::new();
            for &d in dists {
                m.points.push(TrackedContact::new(
                    Vector::ZERO,
                    Vector::ZERO,
                    PackedFeatureId::UNKNOWN,
                    PackedFeatureId::UNKNOWN,
                    d,
                ));
            }
            m
        };
        let mut boxes = vec![manifold(&[0.001, -0.002, 0.0])];
        keep_mujocos_points(&mut boxes, true);
        assert_eq!(boxes[0].points.len(), 3);
        let mut convex = vec![manifold(&[0.001, -0.002]), manifold(&[-0.003, -0.001, -0.003])];
        keep_mujocos_points(&mut convex, false);
        assert!(convex[0].points.is_empty());
        assert_eq!(convex[1].points.iter().map(|p| p.dist).collect::<Vec<_>>(), [-0.003]);
    }

    #[test]
    fn the_arms_own_kinematics_are_rapiers() {
        let model = RobotModel::fetch().expect("the embedded model loads");
        let mut world = PhysicsWorld::new();
        let state = JointState { q: [0.3, -0.4, 0.5, 1.2, -0.6, 0.9, 0.7, 0.02, 0.03], qd: [0.0; 9] };
        let options = RobotOptions { block_gripper: false, friction: 1.0, contacts: ContactSolve::WithWeld };
        let mut robot = Robot::insert(&mut world, &model, Vector::new(0.4, 0.5, 0.0), &state, options);
        // Every joint moved by a step, then rapier's forward kinematics on a copy of the multibody.
        for (c, v) in robot.multibody_mut(&mut world).generalized_velocity_mut().iter_mut().enumerate() {
            *v = 0.3 + 0.1 * c as f32;
        }
        robot.integrate_positions(0.05);
        let chain = robot.chain.as_ref().expect("the arm is integrated here");
        let mut joints = chain.joints.clone();
        let mb = joints.get_mut(robot.root_joint).expect("root joint exists").0;
        mb.forward_kinematics(&chain.bodies, false);
        for id in 0..mb.num_links() {
            let (theirs, ours) = (mb.link(id).expect("link exists").local_to_world(), chain.kinematics.poses[id]);
            assert!((theirs.translation - ours.translation).length() < 1e-6, "link {id}: {theirs:?} {ours:?}");
            assert!(theirs.rotation.dot(ours.rotation).abs() > 1.0 - 1e-6, "link {id}: {theirs:?} {ours:?}");
            let (theirs, ours) = (mb.body_jacobian(id), chain.kinematics.jacobian(id));
            for c in 0..mb.ndofs() {
                let (lin, ang) = ours.column(c);
                for r in 0..6 {
                    let (a, b) = (theirs[(r, c)], if r < 3 { lin[r] } else { ang[r - 3] });
                    assert!((a - b).abs() <= 1e-5 * (1.0 + a.abs()), "link {id} ({r}, {c}): rapier {a}, here {b}");
                }
            }
        }
        // The world's links follow at the end of an action.
        let gripper = chain.kinematics.poses[robot.gripper_link_id];
        robot.move_world_links(&mut world);
        assert_eq!(*world.bodies[robot.gripper].position(), gripper);
    }

    #[test]
    fn the_envelope_factor_is_the_dense_one() {
        // The dense factorisation, as it was before rows skipped their leading zeros.
        fn dense(a: &[f64], n: usize, b: &mut [f64]) {
            let mut l = a.to_vec();
            for j in 0..n {
                let mut d = l[j * n + j];
                for k in 0..j {
                    d -= l[j * n + k] * l[j * n + k];
                }
                let d = d.sqrt();
                l[j * n + j] = d;
                for i in j + 1..n {
                    let mut s = l[i * n + j];
                    for k in 0..j {
                        s -= l[i * n + k] * l[j * n + k];
                    }
                    l[i * n + j] = s / d;
                }
            }
            for i in 0..n {
                let mut s = b[i];
                for k in 0..i {
                    s -= l[i * n + k] * b[k];
                }
                b[i] = s / l[i * n + i];
            }
            for i in (0..n).rev() {
                let mut s = b[i];
                for k in i + 1..n {
                    s -= l[k * n + i] * b[k];
                }
                b[i] = s / l[i * n + i];
            }
        }
        // A 9 + 6 block-diagonal matrix (arm and object apart), then one contact joining them.
        let n = 15;
        let entry = |i: usize, j: usize| ((i * 7 + j * 3) % 11) as f64 * 0.1 - 0.5;
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                let same_block = (i < 9) == (j < 9);
                a[i * n + j] = if i == j {
                    20.0
                } else if same_block {
                    entry(i.max(j), i.min(j))
                } else {
                    0.0
                };
            }
        }
        for joined in [false, true] {
            if joined {
                a[12 * n + 4] = 0.7;
                a[4 * n + 12] = 0.7;
            }
            let rhs: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
            let (mut expected, mut got) = (rhs.clone(), rhs.clone());
            dense(&a, n, &mut expected);
            let c = Cholesky::new(a.clone(), n).expect("positive definite");
            c.solve(&mut got);
            assert_eq!(got, expected, "joined: {joined}");
        }
    }

    #[test]
    fn impedance_is_mujocos() {
        let w = SoftConstraint::MUJOCO_DEFAULT;
        assert!((w.impedance(0.0) - 0.9).abs() < 1e-6 && (w.impedance(0.01) - 0.95).abs() < 1e-6);
    }
}
