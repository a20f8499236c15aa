//! Scripted experts for the grasping tasks: the physics' sanity check. In MuJoCo the pick-and-place
//! expert succeeds in 200 of 200 episodes (tools/mujoco_traces/record.py, `facts.json`); the same logic drives the
//! MuJoCo recorder in `tools/mujoco_traces/record.py`, so both simulators see the same policy.

use sim::fetch::{ACTION_DIM, OBS_GRIPPER_POS, OBS_OBJECT_POS};
use sim::{Env, FetchEnv, GoalObservation};

/// Proportional gain from position error (m) to action.
const GAIN: f32 = 10.0;

/// The pick-and-place expert's constants (the same as `tools/mujoco_traces/record.py`'s).
mod pick {
    /// Height above the block where the descent starts (m).
    pub const HOVER: f32 = 0.1;
    /// Horizontal distance from the block that counts as above it (m).
    pub const XY_TOL: f32 = 0.01;
    /// Height error at the hover point that counts as there (m).
    pub const HOVER_Z_TOL: f32 = 0.02;
    /// Distance from the block's centre that ends the descent (m).
    pub const REACHED: f32 = 0.01;
    /// Steps after which the descent ends anyway (the fingers may touch the table first).
    pub const DESCEND_STEPS: usize = 15;
    /// Steps the fingers close before carrying.
    pub const CLOSE_STEPS: usize = 5;
}

fn toward(target: [f32; 3], grip: &[f32]) -> [f32; 3] {
    [0, 1, 2].map(|i| (GAIN * (target[i] - grip[i])).clamp(-1.0, 1.0))
}

fn norm2(a: f32, b: f32) -> f32 {
    (a * a + b * b).sqrt()
}

/// The stages of the pick-and-place expert.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum PickPhase {
    Above,
    Descend,
    Close,
    Carry,
}

/// Above the block, descend with open fingers, close for 5 steps, carry to the goal.
#[derive(Debug, Clone)]
pub struct PickPlaceExpert {
    phase: PickPhase,
    steps_in_phase: usize,
}

impl Default for PickPlaceExpert {
    fn default() -> Self {
        PickPlaceExpert { phase: PickPhase::Above, steps_in_phase: 0 }
    }
}

impl PickPlaceExpert {
    fn advance(&mut self, next: PickPhase) {
        self.phase = next;
        self.steps_in_phase = 0;
    }
}

impl Expert for PickPlaceExpert {
    fn act(&mut self, obs: &GoalObservation) -> [f32; ACTION_DIM] {
        let grip = &obs.observation[OBS_GRIPPER_POS..OBS_GRIPPER_POS + 3];
        let object: [f32; 3] = std::array::from_fn(|i| obs.observation[OBS_OBJECT_POS + i]);
        let above = [object[0], object[1], object[2] + pick::HOVER];
        if self.phase == PickPhase::Above
            && norm2(grip[0] - object[0], grip[1] - object[1]) < pick::XY_TOL
            && (grip[2] - above[2]).abs() < pick::HOVER_Z_TOL
        {
            self.advance(PickPhase::Descend);
        }
        if self.phase == PickPhase::Descend {
            let d = [0, 1, 2].map(|i| grip[i] - object[i]);
            if (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() < pick::REACHED
                || self.steps_in_phase >= pick::DESCEND_STEPS
            {
                self.advance(PickPhase::Close);
            }
        }
        if self.phase == PickPhase::Close && self.steps_in_phase >= pick::CLOSE_STEPS {
            self.advance(PickPhase::Carry);
        }
        self.steps_in_phase += 1;
        let (target, fingers) = match self.phase {
            PickPhase::Above => (above, 1.0),
            PickPhase::Descend => (object, 1.0),
            PickPhase::Close => (object, -1.0),
            PickPhase::Carry => (obs.desired_goal, -1.0),
        };
        let m = toward(target, grip);
        [m[0], m[1], m[2], fingers]
    }
}

/// Drives the pick-and-place expert from `obs` until it has closed the fingers on the block, then starts
/// the episode again from there (same goal, step count from zero): a training start with the block in
/// the gripper. The HER paper starts half of its pick-and-place training episodes from such a state,
/// because an arm that explores by chance rarely lifts the block, and goals in the air teach nothing
/// until it does. Gives up after one episode's worth of steps (the physics guard tripped, or the block
/// got away), starting from wherever the arm then is.
pub fn grasp_start(env: &mut FetchEnv, mut obs: GoalObservation) -> GoalObservation {
    let mut expert = PickPlaceExpert::default();
    for _ in 0..env.max_episode_steps() {
        let action = expert.act(&obs);
        if expert.phase == PickPhase::Carry {
            break;
        }
        let step = env.step(&action);
        obs = step.observation;
        if step.terminated {
            break;
        }
    }
    env.restart_episode()
}

/// The stages of the push expert.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum PushPhase {
    Above,
    Lower,
    Push,
}

/// Goes behind the block (seen from the goal) with closed fingers, lowers to the block's height and
/// pushes it along the line to the goal, correcting sideways drift and starting over when the block
/// leaves that line. Tuned in MuJoCo to 200 of 200 episodes (`tools/mujoco_traces/README.md`).
#[derive(Debug, Clone, Default)]
pub struct PushExpert {
    phase: Option<PushPhase>,
    direction: Option<[f32; 2]>,
}

/// Constants of the push expert, as in the MuJoCo recorder (m unless said).
mod push {
    /// How far behind the block, along the push direction, the gripper lines up.
    pub const BACKOFF: f32 = 0.06;
    /// Height above the block at which the gripper travels to that point.
    pub const LIFT: f32 = 0.08;
    /// Height above the block below which the gripper first lifts straight up.
    pub const CLEAR: f32 = 0.05;
    /// Horizontal error that counts as lined up.
    pub const XY_TOL: f32 = 0.01;
    /// Height error that counts as lowered to the block.
    pub const Z_TOL: f32 = 0.01;
    /// Largest horizontal action while pushing (of the action's 1).
    pub const PUSH_MAX: f32 = 0.6;
    /// Gain on the sideways offset from the push line (per the position gain).
    pub const PERP_GAIN: f32 = 2.0;
    /// Sideways offset from the push line that starts the approach over.
    pub const OFF_LINE: f32 = 0.03;
    /// How far behind the block's centre the gripper must stay while pushing.
    pub const BEHIND: f32 = 0.01;
    /// Block-to-goal distance at which pushing stops.
    pub const DONE: f32 = 0.015;
    /// Block-to-goal distance below which the approach is never restarted.
    pub const REAPPROACH_MIN: f32 = 0.03;
}

impl Expert for PushExpert {
    fn act(&mut self, obs: &GoalObservation) -> [f32; ACTION_DIM] {
        use push::*;
        let grip = &obs.observation[OBS_GRIPPER_POS..OBS_GRIPPER_POS + 3];
        let object = &obs.observation[OBS_OBJECT_POS..OBS_OBJECT_POS + 3];
        let goal = obs.desired_goal;
        let to_goal = [goal[0] - object[0], goal[1] - object[1]];
        let distance = norm2(to_goal[0], to_goal[1]);
        let d = [to_goal[0] / distance.max(1e-6), to_goal[1] / distance.max(1e-6)];
        let mut dir = *self.direction.get_or_insert(d);
        let mut phase = self.phase.unwrap_or(PushPhase::Above);
        // The gripper's offset from the block: along the push direction and across it.
        let rel = [grip[0] - object[0], grip[1] - object[1]];
        let along = rel[0] * d[0] + rel[1] * d[1];
        let perp = [rel[0] - along * d[0], rel[1] - along * d[1]];
        if phase == PushPhase::Push
            && distance > REAPPROACH_MIN
            && (norm2(perp[0], perp[1]) > OFF_LINE || along > -BEHIND)
        {
            phase = PushPhase::Above;
            dir = d;
        }
        let pre = [object[0] - BACKOFF * dir[0], object[1] - BACKOFF * dir[1]];
        if phase == PushPhase::Above && norm2(grip[0] - pre[0], grip[1] - pre[1]) < XY_TOL {
            phase = PushPhase::Lower;
        }
        if phase == PushPhase::Lower && (grip[2] - object[2]).abs() < Z_TOL {
            phase = PushPhase::Push;
        }
        self.phase = Some(phase);
        self.direction = Some(dir);
        let mut action = [0.0, 0.0, 0.0, -1.0];
        match phase {
            PushPhase::Above => {
                let mut target = [pre[0], pre[1], object[2] + LIFT];
                if grip[2] < object[2] + CLEAR {
                    // Lift in place first: a diagonal climb knocks the block away.
                    target[0] = grip[0];
                    target[1] = grip[1];
                }
                action[..3].copy_from_slice(&toward(target, grip));
            }
            PushPhase::Lower => action[..3].copy_from_slice(&toward([pre[0], pre[1], object[2]], grip)),
            PushPhase::Push if distance >= DONE => {
                let mut v = [GAIN * (to_goal[0] - PERP_GAIN * perp[0]), GAIN * (to_goal[1] - PERP_GAIN * perp[1])];
                let speed = norm2(v[0], v[1]);
                if speed > PUSH_MAX {
                    v = [v[0] * PUSH_MAX / speed, v[1] * PUSH_MAX / speed];
                }
                action[0] = v[0];
                action[1] = v[1];
                action[2] = (GAIN * (object[2] - grip[2])).clamp(-1.0, 1.0);
            }
            PushPhase::Push => {}
        }
        action
    }
}

/// A scripted policy over whole episodes.
pub trait Expert: Default {
    /// The action for this observation (25-vector layout of the object tasks).
    fn act(&mut self, obs: &GoalObservation) -> [f32; ACTION_DIM];
}

/// Runs a fresh expert for one episode from `seed`; returns the actions it took and whether the episode
/// ended in success (success at the last step, as gymnasium-robotics evaluations count it).
pub fn run_episode<E: Expert>(env: &mut FetchEnv, seed: u64) -> (Vec<[f32; ACTION_DIM]>, bool) {
    let mut expert = E::default();
    let mut obs = env.reset(Some(seed));
    let mut actions = Vec::with_capacity(env.max_episode_steps());
    let mut success = false;
    for _ in 0..env.max_episode_steps() {
        let action = expert.act(&obs);
        let step = env.step(&action);
        actions.push(action);
        success = step.info.is_success;
        obs = step.observation;
        if step.terminated {
            break;
        }
    }
    (actions, success)
}
