//! The environment interface, shaped like Gymnasium's `Env` and `GoalEnv`.

/// Diagnostic information returned with each step, like Gymnasium's `info` dict.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Info {
    /// Whether the goal is reached (goal tasks; always `false` elsewhere).
    pub is_success: bool,
    /// The physics left its sane range (non-finite or runaway state); the episode is terminated and the
    /// transition must not be learned from.
    pub unstable: bool,
}

/// What [`Env::step`] returns: Gymnasium's `(observation, reward, terminated, truncated, info)`.
#[derive(Debug, Clone)]
pub struct Step<O> {
    /// The observation after the action.
    pub observation: O,
    /// The reward for the transition.
    pub reward: f32,
    /// The episode ended by the task's own rule (a true terminal state: no bootstrapping past it).
    pub terminated: bool,
    /// The episode was cut by the time limit (bootstrapping past it is still correct).
    pub truncated: bool,
    /// Diagnostics.
    pub info: Info,
}

/// A reinforcement-learning environment with continuous actions in `[-1, 1]^action_dim`.
pub trait Env {
    /// What the agent sees: a flat vector, or a [`GoalObservation`] for goal tasks.
    type Observation: Clone;

    /// Length of the action vector.
    fn action_dim(&self) -> usize;

    /// Length of the flat observation vector (without goals).
    fn observation_dim(&self) -> usize;

    /// Steps after which an episode is truncated.
    fn max_episode_steps(&self) -> usize;

    /// Starts a new episode. `Some(seed)` reseeds the environment's generator, so the same seed gives the
    /// same episode; `None` continues the generator's stream, as in Gymnasium.
    fn reset(&mut self, seed: Option<u64>) -> Self::Observation;

    /// Applies one action (clipped to `[-1, 1]`) and advances the simulation by one control period.
    fn step(&mut self, action: &[f32]) -> Step<Self::Observation>;
}

/// The observation of a goal task, as Gymnasium-Robotics' dict observation.
#[derive(Debug, Clone, PartialEq)]
pub struct GoalObservation {
    /// The state: gripper, fingers and, with an object, the object's pose and velocities.
    pub observation: Vec<f32>,
    /// The goal the current state achieves (gripper position, or object position).
    pub achieved_goal: [f32; 3],
    /// The goal to reach.
    pub desired_goal: [f32; 3],
}

/// A multi-goal task whose reward can be recomputed for any goal, which Hindsight Experience Replay needs.
pub trait GoalEnv: Env<Observation = GoalObservation> {
    /// Length of a goal vector.
    const GOAL_DIM: usize = 3;

    /// The sparse reward of achieving `achieved` when `desired` was asked: 0 within the distance threshold,
    /// -1 otherwise.
    fn compute_reward(&self, achieved: &[f32], desired: &[f32]) -> f32;

    /// [`GoalEnv::compute_reward`] over a batch: `achieved` and `desired` hold `out.len()` goals each,
    /// row after row.
    fn compute_rewards(&self, achieved: &[f32], desired: &[f32], out: &mut [f32]) {
        let dim = Self::GOAL_DIM;
        for (i, reward) in out.iter_mut().enumerate() {
            let range = i * dim..(i + 1) * dim;
            *reward = self.compute_reward(&achieved[range.clone()], &desired[range]);
        }
    }
}
