//! The arm's chain kept apart from rapier's world: its links' poses and Jacobians computed here, and
//! the moving links' data for the joint-space dynamics.

use super::contact::ContactFilter;
use rapier3d::math::VectorExt;
use rapier3d::prelude::{
    AngularInertia, Multibody, MultibodyJointHandle, MultibodyJointSet, MultibodyLink, Pose, RigidBody,
    RigidBodyHandle, RigidBodySet, Rotation, Vector,
};

/// How a moving link hangs from its parent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum DofKind {
    Revolute,
    Prismatic,
    Fixed,
}

/// One moving link, for the joint-space dynamics ([`Robot::apply_constraints`]).
#[derive(Debug, Clone)]
pub(super) struct DynLink {
    pub(super) body: RigidBodyHandle,
    /// Index of the parent in `Robot::dyn_links`; `None` when the parent is fixed.
    pub(super) parent: Option<usize>,
    pub(super) parent_body: RigidBodyHandle,
    /// The joint's origin in the parent body's frame.
    pub(super) anchor: Vector,
    /// The joint axis in the link's frame.
    pub(super) axis: Vector,
    pub(super) kind: DofKind,
    /// The DoF's index in the multibody's generalized coordinates.
    pub(super) dof: Option<usize>,
    /// The multibody link id.
    pub(super) link_id: usize,
}

/// The arm's forward kinematics at each step when the robot integrates the arm: every link's pose
/// (as rapier's `Multibody::forward_kinematics` composes it), its centre of mass, and its Jacobian
/// (the centre of mass's velocity and the angular velocity over the DoFs), with only the columns of
/// the DoFs that move the link computed. rapier's own forward kinematics fills every column of
/// every link's Jacobian through general matrix products, a tenth of slide's step.
#[derive(Debug, Clone, Default)]
pub(super) struct LinkKinematics {
    pub(super) ndofs: usize,
    pub(super) links: Vec<KinematicLink>,
    pub(super) poses: Vec<Pose>,
    pub(super) coms: Vec<Vector>,
    /// Per link, 6 x `ndofs`, column-major as rapier's `Jacobian`: link `l`'s DoF `c` column at
    /// `(l * ndofs + c) * 6`.
    pub(super) jacobians: Vec<f32>,
}

/// What [`LinkKinematics`] keeps of a multibody link: its parent, centre of mass, joint frames and
/// free axes.
#[derive(Debug, Clone)]
pub(super) struct KinematicLink {
    pub(super) parent: Option<usize>,
    pub(super) local_com: Vector,
    /// The joint's frame in the parent (its rotation) and its anchor in the link.
    pub(super) frame1: Rotation,
    pub(super) anchor2: Vector,
    /// (DoF, axis) of each free axis of the joint: 0-2 linear, 3-5 angular, in the joint's frame.
    pub(super) free_axes: Vec<(usize, usize)>,
}

/// (DoF, axis) of each free axis of `link`'s joint: 0-2 linear, 3-5 angular, in the joint's frame.
fn free_axes(link: &MultibodyLink) -> impl Iterator<Item = (usize, usize)> {
    let locked = link.joint.data.locked_axes.bits();
    (link.assembly_id()..).zip((0..6).filter(move |&k| locked & (1 << k) == 0))
}

/// Per multibody link (by link id), the DoFs that move it, its ancestors' and its own, ascending: the
/// columns of its Jacobian that are not zero, the only ones the dynamics and the contacts read.
pub(super) fn dofs_moving_links(mb: &Multibody) -> Vec<Vec<usize>> {
    let mut moved_by: Vec<Vec<usize>> = Vec::with_capacity(mb.num_links());
    for link in mb.links() {
        let mut dofs = link.parent_id().map_or_else(Vec::new, |p| moved_by[p].clone());
        dofs.extend(free_axes(link).map(|(dof, _)| dof));
        moved_by.push(dofs);
    }
    moved_by
}

impl LinkKinematics {
    /// The kinematics of `mb` at its joint coordinates (`bodies` holds its links' mass properties;
    /// `moved_by` is [`dofs_moving_links`]`(mb)`).
    pub(super) fn new(mb: &Multibody, bodies: &RigidBodySet, moved_by: &[Vec<usize>]) -> LinkKinematics {
        let (count, n) = (mb.num_links(), mb.ndofs());
        let links: Vec<KinematicLink> = mb
            .links()
            .map(|link| {
                let free_axes: Vec<(usize, usize)> = free_axes(link).collect();
                // rapier's revolute and prismatic joints, and fixed ones: one free axis at most.
                debug_assert!(free_axes.len() <= 1, "a joint of one DoF or none");
                KinematicLink {
                    parent: link.parent_id(),
                    local_com: bodies[link.rigid_body_handle()].mass_properties().local_mprops.local_com,
                    frame1: link.joint.data.local_frame1.rotation,
                    anchor2: link.joint.data.local_frame2.translation,
                    free_axes,
                }
            })
            .collect();
        let mut kinematics = LinkKinematics {
            ndofs: n,
            links,
            poses: vec![Pose::IDENTITY; count],
            coms: vec![Vector::ZERO; count],
            jacobians: vec![0.0; count * 6 * n],
        };
        kinematics.update(mb, moved_by);
        kinematics
    }

    /// Brings the poses, centres of mass and Jacobians to `mb`'s joint coordinates (`moved_by` as for
    /// [`LinkKinematics::new`]).
    pub(super) fn update(&mut self, mb: &Multibody, moved_by: &[Vec<usize>]) {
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
                for &c in &moved_by[p] {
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
    pub(super) fn jacobian(&self, link_id: usize) -> LinkJacobian<'_> {
        let size = 6 * self.ndofs;
        LinkJacobian(&self.jacobians[link_id * size..(link_id + 1) * size])
    }
}

/// A link's Jacobian, stored column-major as rapier's: per DoF, the centre of mass's velocity, then the
/// angular velocity.
#[derive(Debug, Clone, Copy)]
pub(super) struct LinkJacobian<'a>(pub(super) &'a [f32]);

impl LinkJacobian<'_> {
    /// DoF `c`'s column: (linear, angular).
    pub(super) fn column(&self, c: usize) -> (Vector, Vector) {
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
pub(super) struct ArmChain {
    /// The multibody's bodies: the robot's links, with their mass properties and no colliders.
    pub(super) bodies: RigidBodySet,
    /// The multibody (one).
    pub(super) joints: MultibodyJointSet,
    /// (multibody link id, the world's kinematic body) of each moving link.
    pub(super) proxies: Vec<(usize, RigidBodyHandle)>,
    /// The multibody's link poses and Jacobians, at every step.
    pub(super) kinematics: LinkKinematics,
    /// The multibody link id of each moving link, by the index of its world body's handle
    /// ([`Robot::frame`]): within an action's steps only the kinematics move, and the world's bodies
    /// follow at its end ([`Robot::move_world_links`]).
    pub(super) link_of_body: Vec<Option<usize>>,
    /// The contact filter, which keeps the pairs of bodies a joint connects apart and records the
    /// contact candidates.
    pub(super) filter: ContactFilter,
}

impl ArmChain {
    /// Makes the world's bodies of the `moving` links (multibody link ids `link_ids`) the chain's
    /// kinematic copies, computes the chain's kinematics and puts the copies at its poses.
    pub(super) fn attach_proxies(
        &mut self,
        moving: &[(usize, RigidBodyHandle, RigidBodyHandle)],
        link_ids: &[usize],
        root_joint: MultibodyJointHandle,
        moved_by: &[Vec<usize>],
        world_bodies: &mut RigidBodySet,
    ) {
        self.proxies = moving.iter().zip(link_ids).map(|(&(_, body, _), &id)| (id, body)).collect();
        let mb = self.joints.get(root_joint).expect("root joint exists").0;
        self.kinematics = LinkKinematics::new(mb, &self.bodies, moved_by);
        for &(link_id, body) in &self.proxies {
            let index = body.into_raw_parts().0 as usize;
            if self.link_of_body.len() <= index {
                self.link_of_body.resize(index + 1, None);
            }
            self.link_of_body[index] = Some(link_id);
        }
        self.move_proxies(world_bodies);
    }

    /// Puts the world's kinematic links (`proxies`) at the multibody's link poses.
    pub(super) fn move_proxies(&self, world_bodies: &mut RigidBodySet) {
        for &(link_id, body) in &self.proxies {
            world_bodies[body].set_position(self.kinematics.poses[link_id], false);
        }
    }

    /// The multibody's kinematics at its joint coordinates.
    pub(super) fn update_kinematics(&mut self, root_joint: MultibodyJointHandle, moved_by: &[Vec<usize>]) {
        let mb = self.joints.get(root_joint).expect("root joint exists").0;
        self.kinematics.update(mb, moved_by);
    }
}

/// A body's world-frame inertia about its centre of mass at `rotation`, `R diag(I) Rᵀ` from its
/// principal inertia and axes (parry's `world_inv_inertia` with the principal inertia in place of its
/// inverse; a kinematic body keeps no world inertia of its own).
pub(super) fn world_inertia(rb: &RigidBody, rotation: &Rotation) -> AngularInertia {
    let local = &rb.mass_properties().local_mprops;
    let mut lhs = rapier3d::math::Matrix::from_quat(rotation * local.principal_inertia_local_frame);
    let rhs = lhs.transpose();
    let principal = local.principal_inertia();
    lhs.x_axis *= principal.x;
    lhs.y_axis *= principal.y;
    lhs.z_axis *= principal.z;
    AngularInertia::from_sdp_matrix(lhs * rhs)
}

/// `pose` as it was `lag` seconds earlier, moving at `velocity` (of its origin) and `angular_velocity`
/// (world frame): exact for the last step of a semi-implicit Euler integrator such as MuJoCo's, which
/// moves the position by the end velocity times the step.
pub(crate) fn lagged(pose: Pose, velocity: Vector, angular_velocity: Vector, lag: f32) -> Pose {
    let rotation = Rotation::from_scaled_axis(-angular_velocity * lag) * pose.rotation;
    Pose::from_parts(pose.translation - velocity * lag, rotation)
}
