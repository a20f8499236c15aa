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
//! weld, nothing fitted (`docs/arm-physics.md`). And a faster approximation, [`PhysicsModel::Gripper`],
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

use crate::SimError;
use crate::env::{Env, GoalEnv, GoalObservation, Info, Step};
use crate::fetch_robot::{ContactSolve, JointState, Robot, RobotModel, RobotOptions, SoftConstraint};
use crate::model::{self, FINGER_ARMATURE, GripperModel, PlacedShape, RigidModel, Shape};
use crate::named::Named;
use crate::rotations::{mat2euler, quat_to_mat};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rapier3d::prelude::*;
use std::str::FromStr;
use std::sync::OnceLock;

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

/// Which of the four Fetch tasks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TaskKind {
    /// `FetchReach-v4`: bring the gripper to a point.
    Reach,
    /// `FetchPush-v4`: push the block to a point on the table.
    Push,
    /// `FetchPickAndPlace-v4`: carry the block to a point on the table or in the air.
    PickAndPlace,
    /// `FetchSlide-v4`: hit the puck so it slides to a point out of reach.
    Slide,
}

impl TaskKind {
    /// All tasks, in the order the CLI lists them.
    pub const ALL: [TaskKind; 4] = [TaskKind::Reach, TaskKind::Push, TaskKind::PickAndPlace, TaskKind::Slide];

    /// The Gymnasium id of the MuJoCo task this one reproduces.
    pub fn gym_id(self) -> &'static str {
        match self {
            TaskKind::Reach => "FetchReach-v4",
            TaskKind::Push => "FetchPush-v4",
            TaskKind::PickAndPlace => "FetchPickAndPlace-v4",
            TaskKind::Slide => "FetchSlide-v4",
        }
    }
}

impl Named for TaskKind {
    const WHAT: &'static str = "Fetch task";
    const VALUES: &'static [Self] = &TaskKind::ALL;

    fn name(self) -> &'static str {
        match self {
            TaskKind::Reach => "reach",
            TaskKind::Push => "push",
            TaskKind::PickAndPlace => "pick-place",
            TaskKind::Slide => "slide",
        }
    }
}

impl FromStr for TaskKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::from_name(s)
    }
}

/// The differences between the Fetch tasks, named as gymnasium-robotics' `MujocoFetchEnv` arguments.
#[derive(Debug, Clone, PartialEq)]
pub struct FetchTask {
    /// Which task.
    pub kind: TaskKind,
    /// A block (or puck) is on the table and the goal is its position.
    pub has_object: bool,
    /// The fingers are held closed.
    pub block_gripper: bool,
    /// Half of the goals are lifted up to 0.45 m above the table.
    pub target_in_the_air: bool,
    /// Added to every sampled goal.
    pub target_offset: [f32; 3],
    /// Half-width of the square the object's start is sampled from, around the gripper.
    pub obj_range: f32,
    /// Half-width of the cube goals are sampled from, around the gripper.
    pub target_range: f32,
    /// Success radius (m).
    pub distance_threshold: f32,
    /// The grip site after MuJoCo's reset (the arm's initial joint angles and its 10-step settle).
    pub initial_gripper_pos: [f32; 3],
    /// Centre of the table box.
    pub table_center: [f32; 3],
    /// The table model.
    pub table_urdf: &'static str,
    /// Friction coefficient of the table (MuJoCo geom friction, combined by maximum as MuJoCo does).
    pub table_friction: f32,
    /// The object model.
    pub object_urdf: &'static str,
    /// Friction of the object.
    pub object_friction: f32,
    /// Where MuJoCo's reset leaves `base_link` (its body position plus the base slides).
    pub base_position: [f32; 3],
    /// The arm and finger joints after MuJoCo's reset (the arm's initial angles, moved for 10 control
    /// steps by the weld toward the start pose), `tests/data/mujoco/facts.json`.
    pub initial_joints: JointState,
}

impl FetchTask {
    /// The task of that kind with gymnasium-robotics' settings.
    pub fn new(kind: TaskKind) -> Self {
        let base = FetchTask {
            kind,
            has_object: true,
            block_gripper: false,
            target_in_the_air: false,
            target_offset: [0.0; 3],
            obj_range: 0.15,
            target_range: 0.15,
            distance_threshold: 0.05,
            initial_gripper_pos: [1.341_935, 0.749_101, 0.534_724],
            table_center: [1.3, 0.75, 0.2],
            table_urdf: robots::TABLE_URDF,
            table_friction: 1.0,
            object_urdf: robots::BLOCK_URDF,
            object_friction: 1.0,
            base_position: [0.6919, 0.7441, 0.0],
            initial_joints: JointState {
                q: [
                    0.00995056,
                    -0.825639,
                    -0.00362417,
                    1.44389,
                    0.00306072,
                    0.953218,
                    0.00551815,
                    3.83588e-06,
                    6.44539e-08,
                ],
                qd: [0.0007464, 0.006471, -0.001392, -0.0022, 0.001103, -0.00116, -0.0009284, -2.47e-05, 1.913e-06],
            },
        };
        match kind {
            TaskKind::Reach => FetchTask {
                has_object: false,
                block_gripper: true,
                target_in_the_air: true,
                initial_gripper_pos: [1.341_835, 0.749_101, 0.534_724],
                base_position: [0.6918, 0.7441, 0.0],
                initial_joints: JointState {
                    q: [
                        0.00995173,
                        -0.825639,
                        -0.00362485,
                        1.44389,
                        0.00305931,
                        0.953219,
                        0.00551964,
                        0.000390056,
                        1.17026e-05,
                    ],
                    qd: [0.0007445, 0.006471, -0.00139, -0.0022, 0.001103, -0.00116, -0.0009285, 0.0001664, -7.355e-05],
                },
                ..base
            },
            TaskKind::Push => FetchTask {
                block_gripper: true,
                initial_gripper_pos: [1.345_541, 0.749_024, 0.413_617],
                initial_joints: JointState {
                    q: [
                        0.0123825,
                        -0.589417,
                        -0.00543522,
                        1.45314,
                        0.00213883,
                        0.699145,
                        0.00758073,
                        -2.45575e-06,
                        0.00121363,
                    ],
                    qd: [0.005322, 0.002758, -0.003969, 0.007774, 0.0002822, 0.02166, 0.003076, 6.279e-06, 0.001871],
                },
                ..base
            },
            TaskKind::PickAndPlace => FetchTask { target_in_the_air: true, ..base },
            TaskKind::Slide => FetchTask {
                block_gripper: true,
                target_offset: [0.4, 0.0, 0.0],
                obj_range: 0.1,
                target_range: 0.3,
                initial_gripper_pos: [0.992_730, 0.749_041, 0.412_661],
                table_center: [1.324_419, 0.750_184, 0.2],
                table_urdf: robots::SLIDE_TABLE_URDF,
                table_friction: 0.1,
                object_urdf: robots::PUCK_URDF,
                object_friction: 0.1,
                base_position: [0.3369, 0.7441, 0.0],
                initial_joints: JointState {
                    q: [
                        0.0139815,
                        -0.586467,
                        -0.00672922,
                        1.45074,
                        0.00103377,
                        0.693259,
                        0.00915512,
                        -4.16428e-06,
                        0.00155594,
                    ],
                    qd: [0.009601, 0.0007918, -0.006938, 0.01193, -0.002065, 0.03572, 0.007464, 5.677e-06, 0.002959],
                },
                ..base
            },
        }
    }

    /// How old the poses are that the task observes and moves the mocap from (s): gymnasium-robotics
    /// refreshes MuJoCo's kinematics after a step (`mj_forward`) only in its `_step_callback`, which
    /// runs for tasks with `block_gripper`. Pick-and-place, whose fingers move, therefore reads the
    /// gripper's and the object's poses from the start of MuJoCo's last 2 ms step (its `site_xpos`
    /// and `xpos`), and `reset_mocap2body_xpos` places the mocap from them too: the gripper and the
    /// object one step back along their velocity (about 1 mm at 0.5 m/s). Its arm then follows other
    /// paths than reach's under the same actions (5 mm apart, `docs/arm-physics.md`). Zero for reach,
    /// push and slide.
    pub fn observation_lag(&self) -> f32 {
        if self.block_gripper { 0.0 } else { MUJOCO_TIMESTEP }
    }
}

/// `pose` as it was `lag` seconds earlier, moving at `velocity` (of its origin) and `angular_velocity`
/// (world frame): exact for the last step of a semi-implicit Euler integrator such as MuJoCo's, which
/// moves the position by the end velocity times the step.
pub(crate) fn lagged(pose: Pose, velocity: Vector, angular_velocity: Vector, lag: f32) -> Pose {
    let rotation = Rotation::from_scaled_axis(-angular_velocity * lag) * pose.rotation;
    Pose::from_parts(pose.translation - velocity * lag, rotation)
}

/// What moves the gripper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PhysicsModel {
    /// The whole arm, simulated as a multibody behind MuJoCo's mocap weld ([`crate::fetch_robot`]).
    Arm,
    /// An approximation: the gripper alone, a rotation-locked body on a spring-damper weld with the
    /// arm's drift, recoil and reach as terms fitted to MuJoCo's free-space traces. Faster, and only as
    /// good as the fit inside the region those traces cover.
    Gripper,
}

impl Named for PhysicsModel {
    const WHAT: &'static str = "physics model";
    const VALUES: &'static [Self] = &[PhysicsModel::Arm, PhysicsModel::Gripper];

    fn name(self) -> &'static str {
        match self {
            PhysicsModel::Arm => "arm",
            PhysicsModel::Gripper => "gripper",
        }
    }
}

impl FromStr for PhysicsModel {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::from_name(s)
    }
}

/// The most rapier steps per action [`FetchPhysics::with_substeps`] takes: steps of 0.2 ms, ten times
/// finer than MuJoCo's.
pub const MAX_SUBSTEPS: usize = 200;

/// Physics settings of the Fetch scenes. The defaults are the ones the MuJoCo cross-check was run with.
#[derive(Debug, Clone, PartialEq)]
pub struct FetchPhysics {
    /// What moves the gripper.
    pub model: PhysicsModel,
    /// rapier steps per action (each of `CONTROL_DT / substeps` seconds).
    pub substeps: usize,
    /// rapier's solver iterations per step (its internal substeps).
    pub solver_iterations: usize,
    /// Gauss-Seidel passes of each solver iteration.
    pub pgs_iterations: usize,
    /// The mocap weld's MuJoCo softness ([`PhysicsModel::Arm`]).
    pub weld: SoftConstraint,
    /// The arm joint limits' MuJoCo softness ([`PhysicsModel::Arm`]).
    pub joint_limits: SoftConstraint,
    /// Weld stiffness `k` (1/s²): acceleration per metre of gripper-to-mocap error.
    pub weld_stiffness: f32,
    /// Weld damping `c` (1/s): acceleration per m/s of gripper velocity.
    pub weld_damping: f32,
    /// Mass the weld moves (kg): the gripper link plus what the arm adds in contact. Large, because the
    /// weld in MuJoCo drags the whole arm and the block barely slows it.
    pub gripper_mass: f32,
    /// The arm's drift under a mocap reset onto the gripper every step (gravity on the stretched or folded
    /// arm, which the simulated gripper does not feel): drift velocity (m/s) = `drift_weights` times
    /// `[dx, dy, dz, dx², dz²]`, `d` the gripper's offset from its reset position, plus the recoil.
    pub drift_weights: [[f32; 5]; 3],
    /// The arm's memory of its own motion, the recoil velocity added to the drift: MuJoCo's arm lags a
    /// fast move and then creeps back for up to a second, more slowly when stretched, which a drift
    /// that depends on the pose alone cannot show. Each substep of length `h`,
    /// `recoil <- lam recoil - (1 - lam) tau (recoil_gain v)` with `lam = exp(-h / tau)`.
    pub recoil_gain: [[f32; 3]; 3],
    /// Per axis, `ln tau` of the recoil's time constant `tau` (s) at the reset pose.
    pub recoil_log_time: [f32; 3],
    /// Change of `ln tau` per metre of the gripper's x offset from its reset pose.
    pub recoil_log_time_per_dx: [f32; 3],
    /// The arm's reach (m). Toward the elbow's full stretch MuJoCo's gripper slows, tilts in the soft
    /// weld and springs back when the command stops. Here the distance `dist` of the point
    /// `reach_offset` (outward from the shoulder-pan axis, up) from the grip site to the circle the
    /// shoulder-lift joint draws around that axis ([`SHOULDER_PAN_XY`], [`SHOULDER_LIFT_RADIUS`],
    /// [`SHOULDER_LIFT_Z`]) is limited: beyond `reach` the drift pulls the gripper back at
    /// `reach_pull` times the excess, and at `reach_hard` it stops. The point and the distances are
    /// fitted rather than the wrist and the arm's length, because the weld's tilt moves them.
    pub reach: f32,
    /// See [`FetchPhysics::reach`]: the limited point's offset from the grip site, [outward, up] (m).
    pub reach_offset: [f32; 2],
    /// See [`FetchPhysics::reach`]: pull-back rate (1/s) per metre beyond `reach`.
    pub reach_pull: f32,
    /// See [`FetchPhysics::reach`]: where the gripper stops (m).
    pub reach_hard: f32,
    /// Softness of contacts with fixed bodies, the table above all: rapier's contact spring, natural
    /// frequency (Hz) and damping ratio. MuJoCo's contacts are soft (solref 0.02 s); on rapier's stiff
    /// default (60 Hz) a block pushed along the table pivots on its front edge and tips or turns where
    /// MuJoCo's slides (push expert 0.755 over 200 episodes; 0.935 at 8 Hz, measured). With the
    /// simulated arm only the object touches fixed bodies: the robot's own contacts are
    /// [`FetchPhysics::robot_contact_hz`]'s.
    pub table_contact_hz: f32,
    /// See [`FetchPhysics::table_contact_hz`].
    pub table_contact_damping: f32,
    /// How deep a body resting on such a soft table sinks into it (m, measured: 3.6 mm at 8 Hz, about
    /// g / (2 pi f)^2). The table is raised by this much, so that a block at rest sits where MuJoCo's
    /// does (checked by the free-space traces' final block positions).
    pub table_sink: f32,
    /// Softness of contacts between moving bodies (rapier's `contact_softness`): natural frequency (Hz)
    /// and damping ratio. With the single-body model that is the fingers on the block, at rapier's
    /// default: softening it lets grasps slip (pick-and-place expert 0.46 at 8 Hz). With the simulated
    /// arm it is the robot's contacts with the table and the object, as in MuJoCo, where the robot's
    /// geoms carry their own stiffer `solref` (0.01 s, `fetch/shared.xml`) and the table and object the
    /// default 0.02 s. The robot touches a kinematic copy of the table for this, which rapier counts as
    /// moving. The arm's contacts with its own fixed body (base, torso, head) stay contacts with a fixed
    /// body, at [`FetchPhysics::table_contact_hz`]: a kinematic root breaks rapier's multibody (the
    /// free-space traces end 54 mm from MuJoCo's, measured).
    pub robot_contact_hz: f32,
    /// See [`FetchPhysics::robot_contact_hz`].
    pub robot_contact_damping: f32,
    /// How the contacts are solved: with the arm's weld, MuJoCo's way (the arm's default;
    /// `docs/arm-physics.md`, "Contacts solved with the weld"), or by rapier (the single-body model's
    /// only one). With the former the contact softness above and `table_sink` do not apply: the
    /// contacts are MuJoCo's.
    pub contacts: ContactSolve,
    /// rapier's continuous collision detection, which stops a body that would pass a fixed collider
    /// within one step at the first impact. MuJoCo has none, no replay of the arm changes without it,
    /// and it recomputes every fast hull's bounding box each step (`docs/arm-physics.md`, "No
    /// continuous collision").
    pub continuous_collision: bool,
}

impl Default for FetchPhysics {
    /// The simulated arm ([`FetchPhysics::arm`]).
    fn default() -> Self {
        FetchPhysics::arm()
    }
}

impl FetchPhysics {
    /// The physics of `model`: [`FetchPhysics::arm`] or [`FetchPhysics::gripper`].
    pub fn of_model(model: PhysicsModel) -> Self {
        match model {
            PhysicsModel::Arm => FetchPhysics::arm(),
            PhysicsModel::Gripper => FetchPhysics::gripper(),
        }
    }

    /// The physics of `model` with its contacts solved by `contacts`; [`ContactSolve::WithWeld`] needs
    /// the arm (the single-body model has no weld to solve them with).
    pub fn of_model_with(model: PhysicsModel, contacts: ContactSolve) -> Result<Self, String> {
        if contacts != ContactSolve::Rapier && model != PhysicsModel::Arm {
            return Err(format!("contacts {} apply to the arm physics only, not {}", contacts.name(), model.name()));
        }
        Ok(FetchPhysics { contacts, ..FetchPhysics::of_model(model) })
    }

    /// Whether the contacts are solved with the arm's weld ([`ContactSolve::WithWeld`] on the arm): the
    /// robot then integrates the arm itself and steps the object here, rapier's detection finds the
    /// contact candidates once per action, and its solver has nothing to do.
    pub fn contacts_with_weld(&self) -> bool {
        self.model == PhysicsModel::Arm && self.contacts == ContactSolve::WithWeld
    }

    /// These physics with `substeps` rapier steps per action, each of `CONTROL_DT / substeps`; refused
    /// outside `1..=MAX_SUBSTEPS`, with a message that follows the setting's name.
    pub fn with_substeps(self, substeps: usize) -> Result<Self, String> {
        if !(1..=MAX_SUBSTEPS).contains(&substeps) {
            return Err(format!("must be between 1 and {MAX_SUBSTEPS} (steps of 40 ms / N), got {substeps}"));
        }
        Ok(FetchPhysics { substeps, ..self })
    }

    /// The rapier steps per action a `kind` task takes on `model` unless told otherwise: the model's,
    /// except slide on the arm, which takes MuJoCo's 20 of 2 ms. Slide's puck carries any error of the
    /// strike across the table, and at 4 ms the arm brings the gripper into the strike slightly faster
    /// than MuJoCo's does (docs/results.md, "Slide at MuJoCo's 2 ms step, three seeds").
    pub fn default_substeps(kind: TaskKind, model: PhysicsModel) -> usize {
        if kind == TaskKind::Slide && model == PhysicsModel::Arm { 20 } else { FetchPhysics::of_model(model).substeps }
    }

    /// These physics with the steps per action a `kind` task takes unless told otherwise
    /// ([`FetchPhysics::default_substeps`]).
    pub fn for_task(self, kind: TaskKind) -> Self {
        FetchPhysics { substeps: FetchPhysics::default_substeps(kind, self.model), ..self }
    }

    /// The simulated arm ([`PhysicsModel::Arm`]): steps of 4 ms; before each, MuJoCo's weld, joint
    /// limits and contacts are solved in one joint-space problem ([`Robot::apply_constraints`],
    /// [`ContactSolve::WithWeld`]). With [`ContactSolve::Rapier`] rapier's solver takes the contacts
    /// instead (one solver iteration, 4 Gauss-Seidel passes, the contact softness below). 2 ms steps
    /// (MuJoCo's) are closer still and half as fast (`docs/arm-physics.md`).
    pub fn arm() -> Self {
        FetchPhysics {
            model: PhysicsModel::Arm,
            substeps: 10,
            solver_iterations: 1,
            pgs_iterations: 4,
            // The object on the table: critically damped, as MuJoCo's `solref` (0.02, 1); the frequency
            // is tuned (docs/arm-physics.md, "The object on the table").
            table_contact_hz: 16.0,
            table_contact_damping: 1.0,
            table_sink: -GRAVITY / (2.0 * std::f32::consts::PI * 16.0).powi(2),
            // The robot's contacts stiffer than the object's, as in MuJoCo. At the object's softness the
            // weld presses the fingers through the table; at rapier's default for moving bodies (30 Hz)
            // `arm_press_table` ends 12.7 mm from MuJoCo's, at 60 Hz (its default for fixed ones) 8.8 mm.
            robot_contact_hz: 60.0,
            robot_contact_damping: 10.0,
            contacts: ContactSolve::WithWeld,
            continuous_collision: false,
            ..FetchPhysics::gripper()
        }
    }

    /// The single-body approximation ([`PhysicsModel::Gripper`]), as fitted.
    pub fn gripper() -> Self {
        // Fitted to MuJoCo's free-space traces by tools/mujoco_traces/fit_weld.py.
        FetchPhysics {
            model: PhysicsModel::Gripper,
            substeps: 4,
            solver_iterations: 4,
            pgs_iterations: 1,
            weld: SoftConstraint::MUJOCO_DEFAULT,
            joint_limits: SoftConstraint::MUJOCO_DEFAULT,
            weld_stiffness: 2811.1,
            weld_damping: 97.13,
            gripper_mass: 200.0,
            drift_weights: [
                [0.018887, 0.003503, 0.019954, 0.796283, -0.256316],
                [-0.005411, -0.005119, -0.000961, 0.019933, 0.007531],
                [-0.012811, -0.001503, 0.018031, -0.283586, -0.189505],
            ],
            recoil_gain: [
                [1.264599, -0.022086, 0.277994],
                [-0.188985, 1.845814, -0.99773],
                [-0.229087, 0.008971, 0.513685],
            ],
            recoil_log_time: [-2.623986, -6.224131, -3.259479],
            recoil_log_time_per_dx: [8.821381, 11.224245, -14.226546],
            reach: 0.4493,
            reach_offset: [-0.24209, 0.23468],
            reach_pull: 3.043,
            reach_hard: 0.64608,
            table_contact_hz: 8.0,
            table_contact_damping: 5.0,
            table_sink: 0.0036,
            robot_contact_hz: 30.0,
            robot_contact_damping: 10.0,
            contacts: ContactSolve::Rapier,
            continuous_collision: true,
        }
    }
}

/// The parsed models, read once per process.
struct Models {
    gripper: GripperModel,
    robot: RobotModel,
}

fn models() -> &'static Models {
    static MODELS: OnceLock<Models> = OnceLock::new();
    MODELS.get_or_init(|| Models {
        // The embedded model is checked by tests; failing here is a build defect, not user input.
        gripper: model::gripper_from_urdf("fetch.urdf", robots::FETCH_URDF).expect("embedded fetch.urdf is valid"),
        robot: RobotModel::fetch().expect("embedded fetch.urdf is valid"),
    })
}

/// Gripper link frame to world frame for the fixed, downward gripper orientation (MuJoCo's mocap quaternion
/// `(1, 0, 1, 0)`: a quarter turn about y, so the link's x axis points down).
fn gripper_to_world(v: [f32; 3]) -> Vector {
    Vector::new(v[2], v[1], -v[0])
}

const ROBOT_GROUP: Group = crate::fetch_robot::groups::ARM;
const SCENE_GROUP: Group = crate::fetch_robot::groups::SCENE;
const FINGERS_GROUP: Group = crate::fetch_robot::groups::FINGERS;
const OBJECT_GROUP: Group = crate::fetch_robot::groups::OBJECT;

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
    Gripper {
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

fn cuboid_half_extents(shape: &PlacedShape) -> [f32; 3] {
    match shape.shape {
        Shape::Cuboid { half_extents } => half_extents,
        Shape::Cylinder { radius, half_height } => [radius, radius, half_height],
    }
}

fn collider_for(shape: &PlacedShape) -> ColliderBuilder {
    match shape.shape {
        Shape::Cuboid { half_extents: h } => ColliderBuilder::cuboid(h[0], h[1], h[2]),
        // rapier's cylinders stand along y; URDF's along z.
        Shape::Cylinder { radius, half_height } => {
            ColliderBuilder::cylinder(half_height, radius).rotation(Vector::new(std::f32::consts::FRAC_PI_2, 0.0, 0.0))
        }
    }
    .translation(Vector::new(shape.offset[0], shape.offset[1], shape.offset[2]))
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
    /// (docs/arm-physics.md): a goal height that the observation carries, so it must be the simulator's own.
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

    /// The grip site's position (the observed gripper position).
    pub fn gripper_pos(&self) -> [f32; 3] {
        to_array(self.grip_site().0)
    }

    /// The grip site's world position and velocity.
    fn grip_site(&self) -> (Vector, Vector) {
        match &self.scene.drive {
            Drive::Arm(robot) => robot.grip_site(&self.scene.world),
            Drive::Gripper { .. } => {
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
            Drive::Gripper { finger_axes, finger_origins, .. } => {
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
            Drive::Gripper { .. } => None,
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
        for _ in 0..self.physics.substeps {
            let physics = &self.physics;
            if !robot.apply_constraints(&mut scene.world, &physics.weld, &physics.joint_limits, h, scene.object) {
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
    fn step_gripper(&mut self, displacement: Vector, finger_targets: Option<[f32; 2]>) {
        let scene = &mut self.scene;
        let Drive::Gripper { finger_joints, finger_axes, arm_recoil, .. } = &mut scene.drive else {
            unreachable!("step_gripper runs the gripper drive")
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
        let (k, c) = (self.physics.weld_stiffness, self.physics.weld_damping);
        let p = self.task.initial_gripper_pos;
        let reset_site = Vector::new(p[0], p[1], p[2]);
        let site = gripper_to_world(models().gripper.grip_site);
        let physics = &self.physics;
        for _ in 0..physics.substeps {
            let body = &scene.world.bodies[scene.gripper];
            let (x, v) = (body.translation(), body.linvel());
            let grip = x + site;
            let d = grip - reset_site;
            let (dist, outward) = physics.reach_distance(grip);
            let pull_back = outward * (physics.reach_pull * (dist - physics.reach).max(0.0));
            let v_drift = physics.pose_drift(d) + *arm_recoil - pull_back;
            // Implicit Euler of the weld spring-damper: stable for any substep length.
            let mut v_next = (v + (target - x) * (h * k) + v_drift * (h * c)) / (1.0 + h * c + h * h * k);
            // No outward velocity beyond what lands the limited point on the hard reach.
            let excess = v_next.dot(outward) - (physics.reach_hard - dist) / h;
            if excess > 0.0 {
                v_next -= outward * excess;
            }
            *arm_recoil = physics.next_recoil(*arm_recoil, v_next, d.x, h);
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

fn build_scene(
    task: &FetchTask,
    physics: &FetchPhysics,
    object_model: &RigidModel,
    table_model: &RigidModel,
    object_pos: Option<[f32; 3]>,
) -> Scene {
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::new(0.0, 0.0, GRAVITY);
    world.integration_parameters.dt = CONTROL_DT / physics.substeps as f32;
    world.integration_parameters.num_solver_iterations = physics.solver_iterations;
    world.integration_parameters.static_contact_softness =
        SpringCoefficients::new(physics.table_contact_hz, physics.table_contact_damping);
    world.integration_parameters.contact_softness =
        SpringCoefficients::new(physics.robot_contact_hz, physics.robot_contact_damping);

    world.integration_parameters.num_internal_pgs_iterations = physics.pgs_iterations;
    if !physics.continuous_collision {
        world.integration_parameters.max_ccd_substeps = 0;
    }
    let scene_groups = InteractionGroups::new(SCENE_GROUP, Group::ALL, InteractionTestMode::And);
    let (gripper, fingers, drive) = match physics.model {
        PhysicsModel::Arm => {
            let b = task.base_position;
            let options = RobotOptions { block_gripper: task.block_gripper, friction: 1.0, contacts: physics.contacts };
            let robot = Robot::insert(
                &mut world,
                &models().robot,
                Vector::new(b[0], b[1], b[2]),
                &task.initial_joints,
                options,
            );
            (robot.gripper, robot.fingers, Drive::Arm(Box::new(robot)))
        }
        PhysicsModel::Gripper => insert_gripper(&mut world, task, physics),
    };

    let table_half = cuboid_half_extents(&table_model.collider);
    let table_collider = || {
        ColliderBuilder::cuboid(table_half[0], table_half[1], table_half[2])
            .friction(task.table_friction)
            .friction_combine_rule(CoefficientCombineRule::Max)
    };
    let table_at = |sink: f32| Vector::new(task.table_center[0], task.table_center[1], task.table_center[2] + sink);
    // MuJoCo's own contact model (the coupled solve) sinks the object as MuJoCo's does.
    let coupled = physics.contacts_with_weld();
    let sink = if coupled { 0.0 } else { physics.table_sink };
    let table = world.bodies.insert(RigidBodyBuilder::fixed().translation(table_at(sink)));
    let table_groups = match physics.model {
        // The object alone touches the fixed table; the robot touches its kinematic copy below.
        PhysicsModel::Arm => InteractionGroups::new(SCENE_GROUP, OBJECT_GROUP, InteractionTestMode::And),
        PhysicsModel::Gripper => scene_groups,
    };
    world.colliders.insert_with_parent(table_collider().collision_groups(table_groups), table, &mut world.bodies);
    if physics.model == PhysicsModel::Arm {
        // A kinematic body at rest, so that rapier gives its contacts the moving bodies' softness
        // (`robot_contact_hz`). It is not raised by `table_sink`: the stiff contact barely sinks.
        // Solved with the weld, the softness is MuJoCo's (the coupled solve's), so the copy need not
        // count as moving: a fixed body, which the robot's kinematic links meet (`KINEMATIC_FIXED`).
        let body = if coupled { RigidBodyBuilder::fixed() } else { RigidBodyBuilder::kinematic_velocity_based() };
        let robot_table = world.bodies.insert(body.translation(table_at(0.0)));
        let robot_only = InteractionGroups::new(SCENE_GROUP, ROBOT_GROUP | FINGERS_GROUP, InteractionTestMode::And);
        world.colliders.insert_with_parent(
            table_collider().collision_groups(robot_only),
            robot_table,
            &mut world.bodies,
        );
    }
    // MuJoCo's floor plane at z = 0, as a thick slab.
    let floor = world.bodies.insert(RigidBodyBuilder::fixed().translation(Vector::new(0.8, 0.75, -0.5)));
    world.colliders.insert_with_parent(
        ColliderBuilder::cuboid(5.0, 5.0, 0.5).friction(1.0).collision_groups(scene_groups),
        floor,
        &mut world.bodies,
    );

    let object = object_pos.map(|pos| {
        let shape = &object_model.collider;
        // MuJoCo's free-joint damping (0.01 N s/m and N m s/rad) as rapier's per-mass damping rates.
        let h = cuboid_half_extents(shape);
        let inertia = object_model.mass * (h[0] * h[0] + h[2] * h[2]) / 3.0;
        let body = world.bodies.insert(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(pos[0], pos[1], pos[2]))
                .linear_damping(0.01 / object_model.mass)
                .angular_damping(0.01 / inertia)
                .can_sleep(false),
        );
        world.colliders.insert_with_parent(
            collider_for(&PlacedShape { shape: shape.shape, offset: [0.0; 3] })
                .mass(object_model.mass)
                .friction(task.object_friction)
                .friction_combine_rule(CoefficientCombineRule::Max)
                .collision_groups(InteractionGroups::new(
                    SCENE_GROUP | OBJECT_GROUP,
                    Group::ALL,
                    InteractionTestMode::And,
                )),
            body,
            &mut world.bodies,
        );
        body
    });

    if coupled {
        // Every contact is solved with the weld (`Robot::apply_constraints`), none by rapier's solver,
        // and every pair passes the robot's contact filter, which records the candidates.
        for (_, co) in world.colliders.iter_mut() {
            co.set_solver_groups(InteractionGroups::none());
            co.set_active_hooks(ActiveHooks::FILTER_CONTACT_PAIRS);
        }
    }
    Scene { world, gripper, fingers, object, drive, blown_up: false }
}

/// The single-body approximation's gripper and fingers ([`PhysicsModel::Gripper`]).
fn insert_gripper(
    world: &mut PhysicsWorld,
    task: &FetchTask,
    physics: &FetchPhysics,
) -> (RigidBodyHandle, [RigidBodyHandle; 2], Drive) {
    let gripper_model = &models().gripper;
    let robot_groups = InteractionGroups::new(ROBOT_GROUP, SCENE_GROUP, InteractionTestMode::And);
    let site = gripper_to_world(gripper_model.grip_site);
    let p = task.initial_gripper_pos;
    let gripper_origin = Vector::new(p[0], p[1], p[2]) - site;

    let gripper = world.bodies.insert(
        RigidBodyBuilder::dynamic()
            .translation(gripper_origin)
            .lock_rotations()
            .gravity_scale(0.0)
            .additional_mass(physics.gripper_mass)
            .can_sleep(false),
    );
    let palm = &gripper_model.palm;
    let palm_half = gripper_to_world(cuboid_half_extents(palm)).abs();
    world.colliders.insert_with_parent(
        ColliderBuilder::cuboid(palm_half.x, palm_half.y, palm_half.z)
            .translation(gripper_to_world(palm.offset))
            .density(0.0)
            .friction(1.0)
            .friction_combine_rule(CoefficientCombineRule::Max)
            .collision_groups(robot_groups),
        gripper,
        &mut world.bodies,
    );

    let mut fingers = [gripper; 2];
    let mut finger_joints = Vec::with_capacity(2);
    let mut finger_axes = [Vector::ZERO; 2];
    let mut finger_origins = [Vector::ZERO; 2];
    for (i, finger) in gripper_model.fingers.iter().enumerate() {
        let origin = gripper_to_world(finger.origin);
        let axis = gripper_to_world(finger.axis);
        let body = world.bodies.insert(
            RigidBodyBuilder::dynamic()
                .translation(gripper_origin + origin)
                .lock_rotations()
                .gravity_scale(0.0)
                .additional_mass(finger.mass + FINGER_ARMATURE)
                .can_sleep(false),
        );
        let half = gripper_to_world(cuboid_half_extents(&finger.collider)).abs();
        world.colliders.insert_with_parent(
            ColliderBuilder::cuboid(half.x, half.y, half.z)
                .translation(gripper_to_world(finger.collider.offset))
                .density(0.0)
                .friction(1.0)
                .friction_combine_rule(CoefficientCombineRule::Max)
                .collision_groups(robot_groups),
            body,
            &mut world.bodies,
        );
        let range = if task.block_gripper { [0.0, 0.0] } else { finger.range };
        let joint = PrismaticJointBuilder::new(axis)
            .local_anchor1(origin)
            .local_anchor2(Vector::ZERO)
            .limits(range)
            .motor_model(MotorModel::ForceBased)
            .motor_position(0.0, if task.block_gripper { 0.0 } else { FINGER_KP }, finger.damping)
            .motor_max_force(Real::MAX);
        finger_joints.push(world.impulse_joints.insert(gripper, body, joint, true));
        fingers[i] = body;
        finger_axes[i] = axis;
        finger_origins[i] = origin;
    }

    let drive = Drive::Gripper {
        finger_joints: [finger_joints[0], finger_joints[1]],
        finger_axes,
        finger_origins,
        arm_recoil: Vector::ZERO,
    };
    (gripper, fingers, drive)
}

impl FetchPhysics {
    /// The arm's gravity drift (m/s) with the grip site at offset `d` from its reset position.
    fn pose_drift(&self, d: Vector) -> Vector {
        let features = [d.x, d.y, d.z, d.x * d.x, d.z * d.z];
        let row = |weights: &[f32; 5]| weights.iter().zip(&features).map(|(w, f)| w * f).sum::<f32>();
        Vector::new(row(&self.drift_weights[0]), row(&self.drift_weights[1]), row(&self.drift_weights[2]))
    }

    /// The distance that [`FetchPhysics::reach`] limits, with the grip site at `grip`, and the
    /// direction in which it grows (zero on the shoulder's axis or circle, where it has none).
    fn reach_distance(&self, grip: Vector) -> (f32, Vector) {
        let radial = Vector::new(grip.x - SHOULDER_PAN_XY[0], grip.y - SHOULDER_PAN_XY[1], 0.0);
        let rho = radial.length();
        let out_radial = rho + self.reach_offset[0] - SHOULDER_LIFT_RADIUS;
        let out_up = grip.z + self.reach_offset[1] - SHOULDER_LIFT_Z;
        let dist = (out_radial * out_radial + out_up * out_up).sqrt();
        if dist > 0.0 && rho > 0.0 {
            (dist, radial * (out_radial / (rho * dist)) + Vector::Z * (out_up / dist))
        } else {
            (dist, Vector::ZERO)
        }
    }

    /// The recoil after a substep of `h` seconds at gripper velocity `v`, `dx` the grip site's x offset
    /// from its reset position ([`FetchPhysics::recoil_gain`]).
    fn next_recoil(&self, recoil: Vector, v: Vector, dx: f32, h: f32) -> Vector {
        let g = &self.recoil_gain;
        let pull = [0, 1, 2].map(|i| g[i][0] * v.x + g[i][1] * v.y + g[i][2] * v.z);
        let [rx, ry, rz] = [0, 1, 2].map(|i| {
            let tau = (self.recoil_log_time[i] + self.recoil_log_time_per_dx[i] * dx).exp();
            let lam = (-h / tau).exp();
            lam * recoil[i] - (1.0 - lam) * tau * pull[i]
        });
        Vector::new(rx, ry, rz)
    }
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
                Drive::Gripper { .. } => self.step_gripper(displacement, finger_targets),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_free_body_steps_as_rapiers_step_moves_it() {
        // A tilted, spinning, damped box off its centre of mass, falling, 50 steps: rapier's step and
        // `integrate_free_body` from the same state.
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, 0.0, GRAVITY);
        world.integration_parameters.dt = 0.002;
        // One solver iteration, as the arm's physics has it: rapier's step is one substep then.
        world.integration_parameters.num_solver_iterations = 1;
        let body = world.bodies.insert(
            RigidBodyBuilder::dynamic()
                .pose(Pose::from_parts(
                    Vector::new(0.1, 0.2, 0.5),
                    Rotation::from_xyzw(0.1, -0.2, 0.3, 0.9).normalize(),
                ))
                .linvel(Vector::new(0.3, -0.2, 0.1))
                .angvel(Vector::new(4.0, -7.0, 11.0))
                .linear_damping(0.5)
                .angular_damping(0.3),
        );
        world.colliders.insert_with_parent(
            ColliderBuilder::cuboid(0.03, 0.02, 0.01).translation(Vector::new(0.01, 0.0, -0.005)).density(800.0),
            body,
            &mut world.bodies,
        );
        world.bodies[body].recompute_mass_properties_from_colliders(&world.colliders);
        let mut ours = world.bodies[body].clone();
        for _ in 0..50 {
            world.step();
            integrate_free_body(&mut ours, world.gravity, 0.002);
        }
        // The same arithmetic: the same bits.
        let theirs = &world.bodies[body];
        assert_eq!(ours.position(), theirs.position());
        assert_eq!((ours.linvel(), ours.angvel()), (theirs.linvel(), theirs.angvel()));
    }

    #[test]
    fn observation_layout_matches_gymnasium_robotics() {
        let mut env = FetchEnv::new(TaskKind::PickAndPlace);
        let obs = env.reset(Some(3));
        assert_eq!(obs.observation.len(), 25);
        let grip = &obs.observation[0..3];
        let object = &obs.observation[3..6];
        for i in 0..3 {
            assert!((obs.observation[6 + i] - (object[i] - grip[i])).abs() < 1e-6);
            assert!((grip[i] - env.task().initial_gripper_pos[i]).abs() < 1e-5);
        }
        assert_eq!(obs.achieved_goal, [object[0], object[1], object[2]]);
        let reach = FetchEnv::new(TaskKind::Reach).reset(Some(3));
        assert_eq!(reach.observation.len(), 10);
        assert_eq!(reach.achieved_goal, [reach.observation[0], reach.observation[1], reach.observation[2]]);
    }

    #[test]
    fn same_seed_same_episode() {
        let run = |seed| {
            let mut env = FetchEnv::new(TaskKind::Push);
            let mut obs = vec![env.reset(Some(seed))];
            for t in 0..20 {
                let a = [(t as f32 * 0.3).sin(), (t as f32 * 0.2).cos(), -0.5, 0.0];
                obs.push(env.step(&a).observation);
            }
            obs
        };
        assert_eq!(run(7), run(7));
        assert_ne!(run(7)[0].desired_goal, run(8)[0].desired_goal);
    }

    #[test]
    fn reset_distribution_respects_gymnasium_rules() {
        let mut env = FetchEnv::new(TaskKind::PickAndPlace);
        let g = env.task().initial_gripper_pos;
        let (mut in_air, n) = (0, 400);
        for seed in 0..n {
            let obs = env.reset(Some(seed));
            let o = obs.achieved_goal;
            let d = ((o[0] - g[0]).powi(2) + (o[1] - g[1]).powi(2)).sqrt();
            assert!(d >= 0.1 && (o[0] - g[0]).abs() <= 0.15 && (o[1] - g[1]).abs() <= 0.15);
            let goal = obs.desired_goal;
            assert!(goal[2] >= env.height_offset() - 1e-6 && goal[2] <= env.height_offset() + 0.45);
            if goal[2] > env.height_offset() + 1e-6 {
                in_air += 1;
            }
        }
        let fraction = in_air as f32 / n as f32;
        assert!((0.4..0.6).contains(&fraction), "in-air fraction {fraction}");
    }

    #[test]
    fn batch_rewards_use_the_five_centimetre_threshold() {
        let env = FetchEnv::new(TaskKind::Reach);
        let achieved = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0];
        let desired = [0.049, 0.0, 0.0, 0.0, 0.051, 0.0, 1.0, 1.0, 1.0];
        let mut out = [9.0; 3];
        env.compute_rewards(&achieved, &desired, &mut out);
        assert_eq!(out, [0.0, -1.0, 0.0]);
    }

    #[test]
    fn episode_truncates_after_fifty_steps() {
        let mut env = FetchEnv::new(TaskKind::Reach);
        env.reset(Some(1));
        for t in 1..=EPISODE_STEPS {
            let step = env.step(&[0.1, 0.0, 0.0, 0.0]);
            assert_eq!(step.truncated, t == EPISODE_STEPS);
            assert!(!step.terminated);
        }
    }

    #[test]
    fn object_off_the_table_is_rejected() {
        let mut env = FetchEnv::new(TaskKind::Push);
        let err = env.reset_to(Some(0), Some([2.0, 0.75]), None).unwrap_err();
        assert!(err.to_string().contains("off the table"), "{err}");
        assert!(env.reset_to(Some(0), Some([1.3, 0.75]), None).is_ok());
    }

    #[test]
    fn a_blow_up_terminates_the_episode_and_is_flagged() {
        let mut env = FetchEnv::new(TaskKind::Push);
        env.reset(Some(0));
        assert!(!env.step(&[0.0; 4]).info.unstable);
        // What a solver explosion looks like: the block flung at 1 km/s.
        let block = env.scene.object.unwrap();
        env.scene.world.bodies[block].set_linvel(Vector::new(1000.0, 0.0, 0.0), true);
        let step = env.step(&[0.0; 4]);
        assert!(step.info.unstable && step.terminated);
        // A state gone non-finite inside the arm's solve (seen once in a slide run, in the 40th epoch)
        // ends the step and is flagged, rather than failing to factor the joint-space inertia, under
        // either contact solve.
        for contacts in [ContactSolve::WithWeld, ContactSolve::Rapier] {
            let physics = FetchPhysics::of_model_with(PhysicsModel::Arm, contacts).unwrap();
            let mut env = FetchEnv::with_physics(FetchTask::new(TaskKind::Slide), physics);
            env.reset(Some(0));
            let Drive::Arm(robot) = &mut env.scene.drive else { unreachable!("the arm drives") };
            robot.multibody_mut(&mut env.scene.world).generalized_velocity_mut()[3] = f32::NAN;
            let step = env.step(&[0.0; 4]);
            assert!(step.info.unstable && step.terminated, "{contacts:?}");
            // Stepped on regardless (a lockstep rollout does), it stays flagged and stands still.
            assert!(env.step(&[1.0; 4]).info.unstable, "{contacts:?}");
        }
        // NaN actions are treated as zero instead of poisoning the state.
        env.reset(Some(0));
        let step = env.step(&[f32::NAN, 0.0, 0.0, f32::NAN]);
        assert!(!step.info.unstable && step.observation.observation.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn fingers_open_and_close() {
        let mut env = FetchEnv::new(TaskKind::PickAndPlace);
        env.reset(Some(0));
        for _ in 0..3 {
            env.step(&[0.0, 0.0, 0.0, 1.0]);
        }
        let open = env.finger_positions();
        assert!(open.iter().all(|q| (q - 0.05).abs() < 0.003), "{open:?}");
        for _ in 0..5 {
            env.step(&[0.0, 0.0, 0.0, -1.0]);
        }
        // MuJoCo's fingers bounce off the closed limit too: 0.0003 to 0.0026 m over the same steps.
        let closed = env.finger_positions();
        assert!(closed.iter().all(|q| *q < 0.006), "{closed:?}");
    }

    #[test]
    fn the_simulated_arm_starts_where_mujocos_does_and_reports_its_joints() {
        for kind in TaskKind::ALL {
            let mut env = FetchEnv::with_model(kind, PhysicsModel::Arm);
            let obs = env.reset(Some(0));
            let want = env.task().initial_gripper_pos;
            let error = FetchEnv::distance(&obs.observation[0..3], &want);
            assert!(error < 1e-4, "{}: grip site {error} m from MuJoCo's after reset", kind.name());
            let q = env.arm_joint_angles().expect("the arm has joints");
            assert!((q[3] - env.task().initial_joints.q[3]).abs() < 1e-5, "elbow starts at MuJoCo's angle");
            for _ in 0..5 {
                env.step(&[0.0, 0.0, 1.0, 1.0]);
            }
            let moved = env.arm_joint_angles().unwrap();
            assert!(
                moved.iter().zip(&q).any(|(a, b)| (a - b).abs() > 0.01),
                "lifting the gripper turns the arm's joints"
            );
        }
        let mut env = FetchEnv::with_model(TaskKind::PickAndPlace, PhysicsModel::Arm);
        env.reset(Some(0));
        for _ in 0..3 {
            env.step(&[0.0, 0.0, 0.0, 1.0]);
        }
        assert!(env.finger_positions().iter().all(|q| (q - 0.05).abs() < 0.003), "{:?}", env.finger_positions());
        assert!(FetchEnv::new(TaskKind::Reach).arm_joint_angles().is_some(), "the default physics is the arm");
        let single = FetchEnv::with_model(TaskKind::Reach, PhysicsModel::Gripper);
        assert!(single.arm_joint_angles().is_none(), "the single-body model has no arm");
    }

    /// Settles `env`'s object at `[1.1, 0.6]` for 20 steps, launches it at `(vx, vy)` m/s and steps
    /// with zero actions: after each of `checkpoints` steps (in increasing order), how far it went on the
    /// table (m) and how far it turned (rad).
    fn launch(env: FetchEnv, v: (f32, f32), checkpoints: &[usize]) -> Vec<(f32, f32)> {
        launch_from(env, [1.1, 0.6], v, checkpoints)
    }

    /// [`launch`] from `start` on the table.
    fn launch_from(mut env: FetchEnv, start: [f32; 2], (vx, vy): (f32, f32), checkpoints: &[usize]) -> Vec<(f32, f32)> {
        env.reset_to(Some(0), Some(start), None).unwrap();
        for _ in 0..20 {
            env.step(&[0.0; 4]);
        }
        let start = env.object_pos().unwrap();
        let object = env.scene.object.unwrap();
        env.scene.world.bodies[object].set_linvel(Vector::new(vx, vy, 0.0), true);
        let mut stepped = 0;
        let mut out = Vec::with_capacity(checkpoints.len());
        for &steps in checkpoints {
            for _ in stepped..steps {
                env.step(&[0.0; 4]);
            }
            stepped = steps;
            let end = env.object_pos().unwrap();
            let travelled = ((end[0] - start[0]).powi(2) + (end[1] - start[1]).powi(2)).sqrt();
            out.push((travelled, env.scene.world.bodies[object].rotation().to_axis_angle().1));
        }
        out
    }

    /// MuJoCo's FetchSlide-v4 puck rests on one point of its rim (one contact point per convex pair)
    /// and, once friction has slowed it, rocks on that point and creeps on where Coulomb's law would have
    /// stopped it. One launch of it is chaotic: a micrometre changes where it ends by centimetres. So
    /// the two simulators are held to the means of an ensemble, `tools/mujoco_traces/object_slide.py
    /// --ensemble`: 45 launches from (1.6, 0.75) at 0.3-0.7 m/s in nine directions, in MuJoCo 3.3.7 on
    /// average 0.1861 m slid after 1 s and a creep of 22.2 mm over the next second. At MuJoCo's 2 ms
    /// step (slide's default on the arm) and at the arm's 4 ms.
    #[test]
    fn launched_pucks_creep_on_as_mujocos_after_friction_stops_them() {
        let (mujoco_1s, mujoco_creep) = (0.1861f32, 0.0222f32);
        for substeps in [20, 10] {
            let physics = FetchPhysics { contacts: ContactSolve::WithWeld, ..FetchPhysics::arm() }
                .with_substeps(substeps)
                .unwrap();
            let mut sums = (0.0f32, 0.0f32);
            let mut n = 0.0f32;
            for speed in [0.3f32, 0.4, 0.5, 0.6, 0.7] {
                for k in 0..9 {
                    let a = (-110.0f32 + 27.5 * k as f32).to_radians();
                    let env = FetchEnv::with_physics(FetchTask::new(TaskKind::Slide), physics.clone());
                    let path = launch_from(env, [1.6, 0.75], (speed * a.cos(), speed * a.sin()), &[25, 50]);
                    sums.0 += path[0].0;
                    sums.1 += path[1].0 - path[0].0;
                    n += 1.0;
                }
            }
            let (after_1s, creep) = (sums.0 / n, sums.1 / n);
            eprintln!(
                "{substeps} substeps: {after_1s:.4} m after 1 s on average, a creep of {creep:.4} m from 1 s to 2 s"
            );
            assert!(
                (after_1s - mujoco_1s).abs() < 0.005,
                "{substeps} substeps: {after_1s:.4} m after 1 s on average, MuJoCo {mujoco_1s} m"
            );
            assert!(
                (creep - mujoco_creep).abs() < 0.006,
                "{substeps} substeps: a creep of {creep:.4} m on average from 1 s to 2 s, MuJoCo {mujoco_creep} m"
            );
        }
    }

    #[test]
    fn a_launched_block_slides_as_mujocos_when_contacts_are_solved_with_the_weld() {
        // MuJoCo's FetchPush-v4 block launched at 1 m/s (`tools/mujoco_traces/object_slide.py --env
        // FetchPush-v4`): 0.045 m along an axis, 0.071 m along a diagonal, where its pyramidal cone is
        // weaker; it stays upright. With rapier's contacts the block tips over its front edge.
        use std::f32::consts::FRAC_1_SQRT_2;
        let physics = FetchPhysics { contacts: ContactSolve::WithWeld, ..FetchPhysics::arm() };
        for (v, mujoco) in [((1.0f32, 0.0f32), 0.045f32), ((FRAC_1_SQRT_2, FRAC_1_SQRT_2), 0.071)] {
            let env = FetchEnv::with_physics(FetchTask::new(TaskKind::Push), physics.clone());
            let (travelled, tilt) = launch(env, v, &[25])[0];
            assert!((travelled - mujoco).abs() < 0.1 * mujoco, "v = {v:?}: {travelled:.4} m, MuJoCo {mujoco} m");
            assert!(tilt < 0.05, "v = {v:?}: the block turned {tilt:.3} rad");
        }
    }

    /// With rapier's contacts the slide table's friction is Coulomb's: a puck launched at speed `v` stops
    /// after `v² / (2 mu g)`, in every direction. MuJoCo's FetchSlide-v4 does the same with its
    /// multi-point convex collision (`mjENBL_MULTICCD`) along the axes, but not with its default
    /// single-point one, and its pyramidal friction cone (which the contacts solved with the weld share)
    /// is weaker along diagonals (`tools/mujoco_traces/object_slide.py`, docs/physics.md).
    #[test]
    fn a_launched_puck_stops_where_coulomb_friction_says() {
        let rapier = |model| FetchPhysics::of_model_with(model, ContactSolve::Rapier).unwrap();
        for physics in [rapier(PhysicsModel::Arm), rapier(PhysicsModel::Gripper)] {
            let model = physics.model;
            for (vx, vy) in [(0.5f32, 0.0f32), (0.0, 1.0), (0.7, 0.7)] {
                let env = FetchEnv::with_physics(FetchTask::new(TaskKind::Slide), physics.clone());
                let mu = env.task().table_friction.max(env.task().object_friction);
                let (travelled, _) = launch(env, (vx, vy), &[50])[0];
                let coulomb = (vx * vx + vy * vy) / (2.0 * mu * -GRAVITY);
                assert!(
                    (travelled - coulomb).abs() < 0.01 * coulomb.max(0.2),
                    "{model:?} v = ({vx}, {vy}): travelled {travelled:.4} m, Coulomb {coulomb:.4} m"
                );
            }
        }
    }
}
