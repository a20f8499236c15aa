//! The four tasks as differences from the one base task ([`FetchTask`]), gymnasium-robotics' way: an
//! object or not, the gripper blocked or not, goals in the air or not, the ranges and the table.

use super::MUJOCO_TIMESTEP;
use crate::Named;
use crate::fetch_robot::JointState;
use std::str::FromStr;

/// Where gymnasium-robotics places the robot's base link in Reach and PickAndPlace (its `base_link` body
/// position plus the reset values of the base slide joints); Push's and Slide's differ slightly.
pub const BASE_POSITION: [f32; 3] = [0.6919, 0.7441, 0.0];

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
            base_position: BASE_POSITION,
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
    /// paths than reach's under the same actions (5 mm apart, `docs/physics.md`). Zero for reach,
    /// push and slide.
    pub fn observation_lag(&self) -> f32 {
        if self.block_gripper { 0.0 } else { MUJOCO_TIMESTEP }
    }
}
