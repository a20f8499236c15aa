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
//! alone (`integrate_free_body` in `sim::fetch`). With [`ContactSolve::Rapier`] the multibody is in the
//! world: the weld's force is applied as the velocity change `h M⁻¹ Jᵀ f`, rapier integrates the arm
//! (through `M + h D`) and solves the contacts after the weld; during that solve a velocity motor per weld
//! row holds the gripper to MuJoCo's end-of-step velocity with the share `A / (A + R)` of any push that
//! MuJoCo's coupled solve gives the weld.
//!
//! **The files.** `model` reads the URDF and the hulls and inserts the robot ([`Robot::insert`]);
//! `kinematics` holds the chain apart from rapier's world, with its own link poses and Jacobians;
//! `contact` finds the contact candidates and points as MuJoCo's collision gives them; `constraint` has
//! MuJoCo's soft rows and the model constants they read; `solve` is the step's solve, the weld and
//! limits in joint space and the contacts with them (Newton's method); `cholesky` factors its matrices.

use rapier3d::prelude::*;

/// The arm joints, shoulder to wrist, in MuJoCo's order (the `q_0..q_6` of traces), as named in the URDF.
pub const ARM_JOINTS: [&str; 7] = [
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "upperarm_roll_joint",
    "elbow_flex_joint",
    "forearm_roll_joint",
    "wrist_flex_joint",
    "wrist_roll_joint",
];

mod contact;
mod kinematics;
mod model;
mod mujoco_constants;
mod solve;
#[cfg(test)]
mod tests;

pub use crate::constraint::SoftConstraint;
use contact::*;
pub use contact::{CONTACT_CANDIDATE_DISTANCE, ContactSolve};
pub(crate) use kinematics::lagged;
use kinematics::*;
use model::*;
pub use model::{HULL_TOLERANCE, RobotModel};
pub use mujoco_constants::{
    FINGER_LIMITS, MUJOCO_ARM_DOF_INVWEIGHT0, MUJOCO_FINGER_DOF_INVWEIGHT0, MUJOCO_GRIPPER_INVWEIGHT0,
};
use solve::*;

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

/// MuJoCo's joint armature of each finger ([`JOINT_ARMATURE`]'s), which the single-body model adds to the
/// finger's mass along its slide axis.
pub const FINGER_ARMATURE: f32 = JOINT_ARMATURE[7].1;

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
    /// Per multibody link id, the DoFs that move the link ([`dofs_moving_links`]).
    moved_by: Vec<Vec<usize>>,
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
        chain.update_kinematics(self.root_joint, &self.moved_by);
    }

    /// Puts the world's links at the arm's pose, once per action when the robot integrates the arm
    /// (after its steps): within them only the robot's own link frames move, and
    /// rapier's collision detection, the observations and anything else that reads the world's bodies
    /// see them here.
    pub fn move_world_links(&mut self, world: &mut PhysicsWorld) {
        let Some(chain) = &self.chain else { return };
        chain.move_proxies(&mut world.bodies);
    }

    /// Drives the fingers like MuJoCo's position actuators: force `kp (target - q)`.
    /// The force is explicit, as MuJoCo's, and applied with the constraints ([`Robot::apply_constraints`]).
    pub fn set_finger_targets(&mut self, targets: [f32; 2], kp: f32) {
        self.finger_drive = Some((targets, kp));
    }
}
