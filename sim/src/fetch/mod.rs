//! The Fetch tasks of gymnasium-robotics (`FetchReach`, `FetchPush`, `FetchPickAndPlace`, `FetchSlide`,
//! version 4) on rapier.
//!
//! As in gymnasium-robotics there is one base task, [`FetchEnv`], and each task is a small set of
//! differences ([`FetchTask`]: `has_object`, `block_gripper`, `target_in_the_air`, ranges, table).
//!
//! **The controller.** MuJoCo's tasks move a mocap body to `gripper + 0.05 * action[:3]` at the start of
//! each 40 ms control period and let a soft weld pull the gripper link (and the 7-joint arm behind it)
//! toward it. Two models of that are here ([`PhysicsModel`]). The default, the simulated arm
//! ([`PhysicsModel::Arm`], [`crate::fetch_robot`]): the 7-joint chain as a multibody behind MuJoCo's
//! weld, nothing fitted (`docs/physics.md`). And a faster approximation, [`PhysicsModel::SingleBody`],
//! described next, where the arm is not simulated: the gripper link is one rotation-locked rigid body and the
//! weld is the spring-damper `accel = k (target - x) - c (v - v_drift)`, integrated implicitly in each
//! physics substep, where `v_drift` stands for what the arm does to the gripper: its gravity drift at a
//! pose, its recoil after fast moves (a decaying velocity state), and its reach (a pull back toward the
//! region the arm reaches, and a hard stop where MuJoCo's elbow is straight). All of it is fitted to
//! MuJoCo's free-space traces in `tests/data/mujoco` by `tools/mujoco_traces/fit_weld.py`
//! ([`FetchPhysics`]). The fingers
//! are prismatic joints driven like MuJoCo's position actuators (`kp = 30000`, target = finger position +
//! `action[3]`, clipped to `[0, 0.2]`), with MuJoCo's joint damping, and with the joint armature folded
//! into each finger's mass.
//!
//! **The observation**, as gymnasium-robotics' `_get_obs` (velocities are per control step, that is times
//! [`CONTROL_DT`]; positions in m, angles in rad):
//!
//! | index, with an object (25) | index, reach (10) | what |
//! | --- | --- | --- |
//! | 0-2 | 0-2 | `grip_pos`: the gripper's position ([`OBS_GRIPPER_POS`]) |
//! | 3-5 | | `object_pos`: the object's position ([`OBS_OBJECT_POS`]) |
//! | 6-8 | | `object_rel_pos`: object minus gripper |
//! | 9-10 | 3-4 | `gripper_state`: the two finger joints' positions |
//! | 11-13 | | `object_rot`: the object's orientation, Euler angles as MuJoCo's `mat2euler` |
//! | 14-16 | | `object_velp`: the object's linear velocity minus the gripper's |
//! | 17-19 | | `object_velr`: the object's angular velocity |
//! | 20-22 | 5-7 | `grip_velp`: the gripper's linear velocity |
//! | 23-24 | 8-9 | `gripper_vel`: the finger joints' velocities |
//!
//! `achieved_goal` is `object_pos` (reach: `grip_pos`); `desired_goal` is the goal. In pick-and-place the
//! positions and `object_rot` are those of 2 ms before the step's end, as gymnasium-robotics reads MuJoCo's
//! there ([`FetchTask::observation_lag`]).
//!
//! **The files.** `task` holds the four tasks' differences ([`FetchTask`]), `physics` how a scene is
//! simulated ([`FetchPhysics`], [`PhysicsModel`]), `scene` the rapier scene's bodies and colliders; this
//! file is the environment itself: reset, step, observation and reward.

use crate::SimError;
use crate::env::{Env, GoalEnv, GoalObservation, Info, Step};
use crate::fetch_robot::Robot;
use crate::fetch_robot::lagged;
use crate::model::{self, RigidModel};
use crate::named::Named;
use crate::rotations::{mat2euler, quat_to_mat};
use crate::solids::{GOAL_ID, GOAL_RADIUS, Solid, SolidKind};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rapier3d::prelude::*;

mod physics;
mod scene;
mod task;
#[cfg(test)]
mod tests;

pub use physics::{ArmParameters, FetchPhysics, MAX_SUBSTEPS, ModelParameters, PhysicsModel, SingleBodyFit};
use scene::*;
pub use task::{BASE_POSITION, FetchTask, TaskKind};

/// The shoulder-pan axis of the Fetch arm (world x, y; m), from `robots/urdf/fetch.urdf` at the reset pose.
pub const SHOULDER_PAN_XY: [f32; 2] = [0.7245, 0.7441];

/// Distance of the shoulder-lift joint from the shoulder-pan axis (m).
pub const SHOULDER_LIFT_RADIUS: f32 = 0.117;

/// Height of the shoulder-lift joint at the reset torso height (m).
pub const SHOULDER_LIFT_Z: f32 = 0.78726;

/// Seconds of simulated time per action (MuJoCo: 20 substeps of 2 ms).
pub const CONTROL_DT: f32 = 0.04;

/// MuJoCo's step in gymnasium-robotics' Fetch tasks (s): `CONTROL_DT` is 20 of them.
pub const MUJOCO_TIMESTEP: f32 = CONTROL_DT / 20.0;

/// Steps per episode (Gymnasium's `max_episode_steps` for the Fetch tasks).
pub const EPISODE_STEPS: usize = 50;

/// Length of a Fetch action: the gripper's displacement x, y, z (each in [-1, 1], times
/// [`MAX_DISPLACEMENT`]) and the finger command (-1 closed, 1 open), as gymnasium-robotics' `action_space`.
pub const ACTION_DIM: usize = 4;

/// Largest gripper displacement per action (m), as `pos_ctrl *= 0.05` in gymnasium-robotics.
pub const MAX_DISPLACEMENT: f32 = 0.05;

/// Where the gripper's position starts in a Fetch observation (gymnasium-robotics' layout).
pub const OBS_GRIPPER_POS: usize = 0;

/// Where the object's position starts in a Fetch observation with an object.
pub const OBS_OBJECT_POS: usize = 3;

/// Upper end of the finger actuators' control range (MuJoCo `ctrlrange="0 0.2"`).
const FINGER_CTRL_MAX: f32 = 0.2;

/// Finger actuator gain (MuJoCo `kp="30000"`).
const FINGER_KP: f32 = 30000.0;

/// A body this far from the origin (m) means the physics blew up: the scene is about 2 m across.
const BLOW_UP_DISTANCE: f32 = 20.0;

/// A body this fast (m/s) means the physics blew up: the gripper moves at most 1.25 m/s.
const BLOW_UP_SPEED: f32 = 50.0;

/// Gravity (m/s²), as MuJoCo's default.
const GRAVITY: f32 = -9.81;

/// Control steps the object rests on the table before its height is read as the goal height of on-table
/// goals: gymnasium-robotics' `_env_setup` steps MuJoCo 10 times (0.4 s) before it reads `height_offset`.
const SETTLE_STEPS: usize = 10;

/// The state the rapier world holds between steps.
struct Scene {
    world: PhysicsWorld,
    gripper: RigidBodyHandle,
    fingers: [RigidBodyHandle; 2],
    object: Option<RigidBodyHandle>,
    drive: Drive,
    /// Whether the state has blown up (gone non-finite, or flung past [`BLOW_UP_DISTANCE`] or
    /// [`BLOW_UP_SPEED`]): the episode is unstable, and the physics stands still until the next reset.
    blown_up: bool,
}

/// What moves the gripper ([`PhysicsModel`]).
enum Drive {
    /// The simulated robot (boxed: it is much larger than the other variant).
    Arm(Box<Robot>),
    /// The single gripper body and its fitted weld.
    SingleBody {
        finger_joints: [ImpulseJointHandle; 2],
        finger_axes: [Vector; 2],
        finger_origins: [Vector; 2],
        /// The arm's recoil velocity ([`FetchPhysics::recoil_gain`]), zero at reset.
        arm_recoil: Vector,
    },
}

/// A Fetch task on rapier, with Gymnasium-Robotics' observations, reward and reset distribution.
///
/// ```
/// use sim::{Env, FetchEnv, GoalEnv, TaskKind};
///
/// let mut env = FetchEnv::new(TaskKind::PickAndPlace);
/// let obs = env.reset(Some(0));
/// assert_eq!(obs.observation.len(), 25); // gymnasium-robotics' layout
/// let step = env.step(&[0.0, 0.0, 1.0, -1.0]); // up 5 cm, fingers closing
/// assert!(step.reward == -1.0 || step.info.is_success);
/// // The reward of any goal, as HER relabels: here the block's own position.
/// let achieved = step.observation.achieved_goal;
/// assert_eq!(env.compute_reward(&achieved, &achieved), 0.0);
/// ```
pub struct FetchEnv {
    task: FetchTask,
    physics: FetchPhysics,
    scene: Scene,
    rng: Xoshiro256PlusPlus,
    goal: [f32; 3],
    elapsed_steps: usize,
    /// How old the poses are that MuJoCo's task would read now (s): 0 after a reset, which ends in
    /// `mj_forward`, and [`FetchTask::observation_lag`] after a step.
    kinematics_age: f32,
    height_offset: f32,
    object_model: RigidModel,
    table_model: RigidModel,
}

impl FetchEnv {
    /// The task on the simulated arm, stepped as it trains ([`FetchEnv::with_model`]).
    pub fn new(kind: TaskKind) -> Self {
        Self::with_model(kind, PhysicsModel::Arm)
    }

    /// The task with the physics of `model` ([`FetchPhysics::of_model`]) at the task's steps per action
    /// ([`FetchPhysics::default_substeps`]: MuJoCo's 2 ms for slide on the arm).
    pub fn with_model(kind: TaskKind, model: PhysicsModel) -> Self {
        Self::with_physics(FetchTask::new(kind), FetchPhysics::of_model(model).for_task(kind))
    }

    /// A task with explicit physics settings.
    pub fn with_physics(task: FetchTask, physics: FetchPhysics) -> Self {
        let object_model = model::rigid_from_urdf("object", task.object_urdf).expect("embedded object model is valid");
        let table_model = model::rigid_from_urdf("table", task.table_urdf).expect("embedded table model is valid");
        // Where the object would rest if neither it nor the table gave; `settled_object_height` then lets
        // the contact find its depth.
        let height_offset = task.table_center[2]
            + cuboid_half_extents(&table_model.collider)[2]
            + cuboid_half_extents(&object_model.collider)[2];
        let mut env = FetchEnv {
            scene: build_scene(&task, &physics, &object_model, &table_model, None),
            task,
            physics,
            rng: Xoshiro256PlusPlus::seed_from_u64(0),
            goal: [0.0; 3],
            elapsed_steps: 0,
            kinematics_age: 0.0,
            height_offset,
            object_model,
            table_model,
        };
        if env.task.has_object {
            env.height_offset = env.settled_object_height();
        }
        env.reset(Some(0));
        env
    }

    /// The height of the object's centre once it rests on the table, as gymnasium-robotics measures its
    /// `height_offset` (the goal height of on-table goals) in MuJoCo: placed on the table, left to settle
    /// for [`SETTLE_STEPS`] zero-action steps, then read. It is lower than the shapes alone say by how far
    /// the soft contact sinks the object, which for a puck resting on one point of its rim is millimetres
    /// (docs/physics.md): a goal height that the observation carries, so it must be the simulator's own.
    fn settled_object_height(&mut self) -> f32 {
        self.reset(Some(0));
        for _ in 0..SETTLE_STEPS {
            self.step(&[0.0; ACTION_DIM]);
        }
        self.object_pos().expect("the task has an object")[2]
    }

    /// The task's settings.
    pub fn task(&self) -> &FetchTask {
        &self.task
    }

    /// The physics settings.
    pub fn physics(&self) -> &FetchPhysics {
        &self.physics
    }

    /// Moves the object to `position` with orientation `quaternion` (MuJoCo's `(w, x, y, z)`), at rest:
    /// for placing it where another simulator has it (`tools/mujoco_render`). False without an object.
    pub fn set_object_pose(&mut self, position: [f32; 3], quaternion: [f32; 4]) -> bool {
        let Some(object) = self.scene.object else { return false };
        let [w, x, y, z] = quaternion;
        let rotation = Rotation::from_xyzw(x, y, z, w).normalize();
        let body = &mut self.scene.world.bodies[object];
        body.set_position(Pose::from_parts(Vector::from(position), rotation), true);
        body.set_linvel(Vector::ZERO, true);
        body.set_angvel(Vector::ZERO, true);
        true
    }

    /// The scene's solids at the current state: the robot's colliders, the object, the table (once:
    /// the arm's kinematic copy of it for its own contacts is left out), the floor and the goal marker.
    pub fn solids(&self) -> Vec<Solid> {
        use crate::fetch_robot::groups::{ARM, BODY, FINGERS, OBJECT, SCENE};
        let world = &self.scene.world;
        let mut solids: Vec<Solid> = world
            .colliders
            .iter()
            .filter_map(|(handle, co)| {
                let groups = co.collision_groups();
                let kind = if groups.memberships.intersects(OBJECT) {
                    SolidKind::Object
                } else if groups.memberships.intersects(ARM | FINGERS | BODY) {
                    SolidKind::Robot
                } else if !groups.memberships.intersects(SCENE) || !groups.filter.intersects(OBJECT) {
                    return None;
                } else if co.position().translation.z < 0.0 {
                    SolidKind::Floor
                } else {
                    SolidKind::Table
                };
                Some(Solid::of_collider(world, handle, kind))
            })
            .collect();
        let g = self.goal;
        solids.push(Solid {
            id: GOAL_ID,
            shape: SharedShape::ball(GOAL_RADIUS),
            pose: Pose::from_translation(Vector::new(g[0], g[1], g[2])),
            kind: SolidKind::Goal,
        });
        solids
    }

    /// The goal of the current episode.
    pub fn goal(&self) -> [f32; 3] {
        self.goal
    }

    /// Height of the object's centre resting on the table in this simulator (the goal height of on-table
    /// goals, and where each episode's object starts), measured at construction as gymnasium-robotics
    /// measures its own.
    pub fn height_offset(&self) -> f32 {
        self.height_offset
    }

    /// Resets like [`Env::reset`], but with the object's start and the goal optionally prescribed; what is
    /// not given is sampled from the generator as reset does (object first, then goal).
    pub fn reset_to(
        &mut self,
        seed: Option<u64>,
        object_xy: Option<[f32; 2]>,
        goal: Option<[f32; 3]>,
    ) -> Result<GoalObservation, SimError> {
        if let Some(seed) = seed {
            self.rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        }
        if let Some(xy) = object_xy {
            if !self.task.has_object {
                return Err(SimError::InvalidState(format!("{} has no object to place", self.task.kind.name())));
            }
            self.check_on_table(xy)?;
        }
        if let Some(g) = goal
            && !g.iter().all(|v| v.is_finite())
        {
            return Err(SimError::InvalidState("the goal must be finite".into()));
        }
        let object = if self.task.has_object {
            let sampled = self.sample_object_xy();
            Some(object_xy.unwrap_or(sampled))
        } else {
            None
        };
        let sampled_goal = self.sample_goal();
        self.goal = goal.unwrap_or(sampled_goal);
        let object_pos = object.map(|xy| [xy[0], xy[1], self.height_offset]);
        self.scene = build_scene(&self.task, &self.physics, &self.object_model, &self.table_model, object_pos);
        self.elapsed_steps = 0;
        self.kinematics_age = 0.0;
        Ok(self.observe())
    }

    /// Starts a new episode from the current state and goal: the step count (and so `truncated`) starts
    /// again. For training starts prepared by driving the arm first, such as the HER paper's pick-and-place
    /// episodes that begin with the block already in the gripper.
    pub fn restart_episode(&mut self) -> GoalObservation {
        self.elapsed_steps = 0;
        self.observe()
    }

    fn check_on_table(&self, xy: [f32; 2]) -> Result<(), SimError> {
        let table = cuboid_half_extents(&self.table_model.collider);
        let object = cuboid_half_extents(&self.object_model.collider);
        let c = self.task.table_center;
        let inside = |v: f32, centre: f32, half: f32| v.is_finite() && (v - centre).abs() <= half - object[0];
        if inside(xy[0], c[0], table[0]) && inside(xy[1], c[1], table[1]) {
            Ok(())
        } else {
            Err(SimError::InvalidState(format!(
                "object position ({}, {}) is off the table (x in [{:.3}, {:.3}], y in [{:.3}, {:.3}])",
                xy[0],
                xy[1],
                c[0] - table[0] + object[0],
                c[0] + table[0] - object[0],
                c[1] - table[1] + object[1],
                c[1] + table[1] - object[1]
            )))
        }
    }

    fn sample_object_xy(&mut self) -> [f32; 2] {
        let g = self.task.initial_gripper_pos;
        let r = self.task.obj_range;
        // gymnasium-robotics rejects starts closer than 10 cm to the gripper.
        loop {
            let xy = [g[0] + self.rng.random_range(-r..r), g[1] + self.rng.random_range(-r..r)];
            if ((xy[0] - g[0]).powi(2) + (xy[1] - g[1]).powi(2)).sqrt() >= 0.1 {
                return xy;
            }
        }
    }

    fn sample_goal(&mut self) -> [f32; 3] {
        let g = self.task.initial_gripper_pos;
        let r = self.task.target_range;
        let mut goal = [0.0f32; 3];
        for i in 0..3 {
            goal[i] = g[i] + self.rng.random_range(-r..r) + self.task.target_offset[i];
        }
        if self.task.has_object {
            goal[2] = self.height_offset;
            if self.task.target_in_the_air && self.rng.random::<f32>() < 0.5 {
                goal[2] += self.rng.random_range(0.0..0.45);
            }
        }
        goal
    }

    fn body(&self, handle: RigidBodyHandle) -> &RigidBody {
        &self.scene.world.bodies[handle]
    }

    /// The grip site's world position and velocity.
    fn grip_site(&self) -> (Vector, Vector) {
        match &self.scene.drive {
            Drive::Arm(robot) => robot.grip_site(&self.scene.world),
            Drive::SingleBody { .. } => {
                let body = self.body(self.scene.gripper);
                (body.translation() + gripper_to_world(models().gripper.grip_site), body.linvel())
            }
        }
    }

    /// The finger joint positions (right, left), in metres of opening.
    pub fn finger_positions(&self) -> [f32; 2] {
        self.finger_state().0
    }

    /// The finger joint positions and velocities.
    fn finger_state(&self) -> ([f32; 2], [f32; 2]) {
        match &self.scene.drive {
            Drive::Arm(robot) => {
                let s = robot.joint_state(&self.scene.world);
                ([s.q[7], s.q[8]], [s.qd[7], s.qd[8]])
            }
            Drive::SingleBody { finger_axes, finger_origins, .. } => {
                let gripper = self.body(self.scene.gripper);
                let q = [0, 1].map(|i| {
                    let finger = self.body(self.scene.fingers[i]).translation();
                    (finger - gripper.translation() - finger_origins[i]).dot(finger_axes[i])
                });
                let qd =
                    [0, 1].map(|i| (self.body(self.scene.fingers[i]).linvel() - gripper.linvel()).dot(finger_axes[i]));
                (q, qd)
            }
        }
    }

    /// The arm's joint angles (rad) in MuJoCo's order ([`crate::fetch_robot::ARM_JOINTS`]), with the
    /// simulated arm; `None` with the single-body approximation, which has no arm.
    pub fn arm_joint_angles(&self) -> Option<[f32; 7]> {
        match &self.scene.drive {
            Drive::Arm(robot) => {
                let q = robot.joint_state(&self.scene.world).q;
                Some(std::array::from_fn(|i| q[i]))
            }
            Drive::SingleBody { .. } => None,
        }
    }

    /// The object's position, if the task has one.
    pub fn object_pos(&self) -> Option<[f32; 3]> {
        self.scene.object.map(|h| to_array(self.body(h).translation()))
    }

    /// World poses of the simulated bodies (gripper link, right finger, left finger, object), as
    /// translation and quaternion `(w, x, y, z)`: what a viewer draws.
    pub fn body_poses(&self) -> Vec<([f32; 3], [f32; 4])> {
        let mut handles = vec![self.scene.gripper, self.scene.fingers[0], self.scene.fingers[1]];
        handles.extend(self.scene.object);
        handles
            .into_iter()
            .map(|h| {
                let body = self.body(h);
                let q = body.rotation();
                (to_array(body.translation()), [q.w, q.x, q.y, q.z])
            })
            .collect()
    }

    fn observe(&self) -> GoalObservation {
        let dt = CONTROL_DT;
        let lag = self.kinematics_age;
        let (grip, grip_velocity) = self.grip_site();
        // The positions `lag` back (`FetchTask::observation_lag`); the velocities are the current ones,
        // as MuJoCo's nearly are (its Jacobians at the older pose change them by up to 2 %).
        let grip_pos = to_array(grip - grip_velocity * lag);
        let grip_vel = grip_velocity * dt;
        let (fingers, finger_velocity) = self.finger_state();
        let finger_vel = finger_velocity.map(|v| v * dt);
        let mut observation = Vec::with_capacity(if self.task.has_object { 25 } else { 10 });
        debug_assert_eq!(observation.len(), OBS_GRIPPER_POS);
        observation.extend_from_slice(&grip_pos);
        let achieved_goal = if let Some(handle) = self.scene.object {
            let body = self.body(handle);
            let pose = lagged(*body.position(), body.linvel(), body.angvel(), lag);
            let pos = to_array(pose.translation);
            let q = pose.rotation;
            debug_assert_eq!(observation.len(), OBS_OBJECT_POS);
            let rot = mat2euler(quat_to_mat(q.w, q.x, q.y, q.z));
            let velp = body.linvel() * dt - grip_vel;
            let velr = body.angvel() * dt;
            observation.extend_from_slice(&pos);
            observation.extend_from_slice(&[pos[0] - grip_pos[0], pos[1] - grip_pos[1], pos[2] - grip_pos[2]]);
            observation.extend_from_slice(&fingers);
            observation.extend_from_slice(&rot);
            observation.extend_from_slice(&to_array(velp));
            observation.extend_from_slice(&to_array(velr));
            pos
        } else {
            observation.extend_from_slice(&fingers);
            grip_pos
        };
        observation.extend_from_slice(&to_array(grip_vel));
        observation.extend_from_slice(&finger_vel);
        GoalObservation { observation, achieved_goal, desired_goal: self.goal }
    }

    fn is_unstable(&self) -> bool {
        self.scene.blown_up
            || self.scene.world.bodies.iter().any(|(_, b)| {
                let p = b.translation();
                let v = b.linvel();
                !(p.is_finite() && v.is_finite()) || p.length() > BLOW_UP_DISTANCE || v.length() > BLOW_UP_SPEED
            })
    }

    fn distance(a: &[f32], b: &[f32]) -> f32 {
        a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f32>().sqrt()
    }

    /// One control step of the simulated arm: MuJoCo's mocap and finger actuators, then the physics.
    fn step_arm(&mut self, displacement: Vector, finger_targets: Option<[f32; 2]>) {
        let scene = &mut self.scene;
        let Drive::Arm(robot) = &mut scene.drive else { unreachable!("step_arm runs the arm drive") };
        robot.move_mocap(&scene.world, displacement, self.kinematics_age);
        if let Some(targets) = finger_targets {
            robot.set_finger_targets(targets, FINGER_KP);
        }
        let h = scene.world.integration_parameters.dt / scene.world.integration_parameters.num_solver_iterations as f32;
        // Solved with the weld, the contacts' candidates are found once per action, and rapier's
        // solver has nothing to do: the robot integrates the arm, and the object is stepped here.
        let coupled = self.physics.contacts_with_weld();
        robot.detect_collisions(&mut scene.world, scene.object, CONTROL_DT);
        let ModelParameters::Arm(arm) = &self.physics.parameters else { unreachable!("step_arm runs the arm") };
        for _ in 0..self.physics.substeps {
            if !robot.apply_constraints(&mut scene.world, &arm.weld, &arm.joint_limits, h, scene.object) {
                // The state has gone non-finite: the step ends here, and `is_unstable` says so.
                scene.blown_up = true;
                break;
            }
            match (coupled, scene.object) {
                (true, Some(object)) => integrate_free_body(&mut scene.world.bodies[object], scene.world.gravity, h),
                (true, None) => {}
                (false, _) => scene.world.step(),
            }
            robot.integrate_positions(h);
        }
        robot.move_world_links(&mut scene.world);
    }

    /// One control step of the single-body approximation.
    fn step_single_body(&mut self, displacement: Vector, finger_targets: Option<[f32; 2]>) {
        let scene = &mut self.scene;
        let Drive::SingleBody { finger_joints, finger_axes, arm_recoil, .. } = &mut scene.drive else {
            unreachable!("step_single_body runs the gripper drive")
        };
        let body = &scene.world.bodies[scene.gripper];
        // Rotation-locked: only the translation ages.
        let target =
            lagged(*body.position(), body.linvel(), Vector::ZERO, self.kinematics_age).translation + displacement;
        if let Some(targets) = finger_targets {
            for i in 0..2 {
                let damping = models().gripper.fingers[i].damping;
                if let Some(joint) = scene.world.impulse_joints.get_mut(finger_joints[i], false) {
                    joint.data.set_motor_position(JointAxis::LinX, targets[i], FINGER_KP, damping);
                }
            }
        }
        let h = scene.world.integration_parameters.dt;
        let ModelParameters::SingleBody(fit) = &self.physics.parameters else {
            unreachable!("step_single_body runs the single-body model")
        };
        let (k, c) = (fit.weld_stiffness, fit.weld_damping);
        let p = self.task.initial_gripper_pos;
        let reset_site = Vector::new(p[0], p[1], p[2]);
        let site = gripper_to_world(models().gripper.grip_site);
        for _ in 0..self.physics.substeps {
            let body = &scene.world.bodies[scene.gripper];
            let (x, v) = (body.translation(), body.linvel());
            let grip = x + site;
            let d = grip - reset_site;
            let (dist, outward) = fit.reach_distance(grip);
            let pull_back = outward * (fit.reach_pull * (dist - fit.reach).max(0.0));
            let v_drift = fit.pose_drift(d) + *arm_recoil - pull_back;
            // Implicit Euler of the weld spring-damper: stable for any substep length.
            let mut v_next = (v + (target - x) * (h * k) + v_drift * (h * c)) / (1.0 + h * c + h * h * k);
            // No outward velocity beyond what lands the limited point on the hard reach.
            let excess = v_next.dot(outward) - (fit.reach_hard - dist) / h;
            if excess > 0.0 {
                v_next -= outward * excess;
            }
            *arm_recoil = fit.next_recoil(*arm_recoil, v_next, d.x, h);
            for (&handle, &axis) in scene.fingers.iter().zip(finger_axes.iter()) {
                // Carry the fingers along so that the joints start each solve satisfied; only their
                // motion along the slide axis is their own.
                let finger = &mut scene.world.bodies[handle];
                let along = (finger.linvel() - v).dot(axis);
                finger.set_linvel(v_next + axis * along, false);
            }
            scene.world.bodies[scene.gripper].set_linvel(v_next, false);
            scene.world.step();
        }
    }
}

/// One step of `dt` of a dynamic body that no constraint touches in rapier's solver (the object, when
/// the contacts are solved with the weld, which has already changed its velocity), as rapier's step
/// makes it: gravity, the gyroscopic correction, the pose from the velocity (rapier's linearised
/// rotation), then the damping, which rapier applies to the velocity it stores.
fn integrate_free_body(body: &mut RigidBody, gravity: Vector, dt: f32) {
    let linvel = body.linvel() + gravity * (body.gravity_scale() * dt);
    let angvel = if body.gyroscopic_forces_enabled() { body.angvel_with_gyroscopic_forces(dt) } else { body.angvel() };
    let com = body.center_of_mass() + linvel * dt;
    let half = angvel * (dt * 0.5);
    let rotation = (Rotation::from_xyzw(half.x, half.y, half.z, 1.0) * body.rotation()).normalize();
    let local_com = body.mass_properties().local_mprops.local_com;
    body.set_position(Pose::from_parts(com - rotation * local_com, rotation), false);
    let damped = |v: Vector, damping: f32| v * (1.0 / (1.0 + dt * damping));
    body.set_linvel(damped(linvel, body.linear_damping()), false);
    body.set_angvel(damped(angvel, body.angular_damping()), false);
}

fn to_array(v: Vector) -> [f32; 3] {
    [v.x, v.y, v.z]
}

impl Env for FetchEnv {
    type Observation = GoalObservation;

    fn action_dim(&self) -> usize {
        ACTION_DIM
    }

    fn observation_dim(&self) -> usize {
        if self.task.has_object { 25 } else { 10 }
    }

    fn max_episode_steps(&self) -> usize {
        EPISODE_STEPS
    }

    fn reset(&mut self, seed: Option<u64>) -> GoalObservation {
        self.reset_to(seed, None, None).expect("sampled start states are valid")
    }

    fn step(&mut self, action: &[f32]) -> Step<GoalObservation> {
        assert_eq!(action.len(), 4, "Fetch actions have 4 components");
        // NaN actions count as 0, like a zeroed command, rather than poisoning the physics.
        let a = [0, 1, 2, 3].map(|i| if action[i].is_nan() { 0.0 } else { action[i].clamp(-1.0, 1.0) });
        let displacement = Vector::new(a[0], a[1], a[2]) * MAX_DISPLACEMENT;
        let finger_targets = (!self.task.block_gripper).then(|| {
            let fingers = self.finger_positions();
            fingers.map(|q| (q + a[3]).clamp(0.0, FINGER_CTRL_MAX))
        });
        if !self.scene.blown_up {
            match self.scene.drive {
                Drive::Arm(_) => self.step_arm(displacement, finger_targets),
                Drive::SingleBody { .. } => self.step_single_body(displacement, finger_targets),
            }
        }
        self.kinematics_age = self.task.observation_lag();
        self.elapsed_steps += 1;
        let observation = self.observe();
        let unstable = self.is_unstable();
        self.scene.blown_up = unstable;
        let reward = self.compute_reward(&observation.achieved_goal, &observation.desired_goal);
        let is_success =
            Self::distance(&observation.achieved_goal, &observation.desired_goal) < self.task.distance_threshold;
        Step {
            observation,
            reward,
            terminated: unstable,
            truncated: self.elapsed_steps >= EPISODE_STEPS,
            info: Info { is_success, unstable },
        }
    }
}

impl GoalEnv for FetchEnv {
    fn compute_reward(&self, achieved: &[f32], desired: &[f32]) -> f32 {
        if Self::distance(achieved, desired) > self.task.distance_threshold { -1.0 } else { 0.0 }
    }
}
