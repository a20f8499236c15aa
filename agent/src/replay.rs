//! Replay buffers: whole episodes with Hindsight Experience Replay relabelling at sample time (the goal
//! tasks), and plain transitions (the cheetah).
//!
//! HER (Algorithm 2, `future` strategy with `k` relabels per real transition) is applied when a batch is
//! drawn, as OpenAI baselines and stable-baselines3 do: each sampled transition keeps its goal with
//! probability `1 / (1 + k)` and otherwise gets a goal achieved later in its episode, with the reward
//! recomputed by the task's `compute_reward`. In expectation this is the report's `k` extra transitions
//! per real one, without storing them, so the buffer holds 1e6 transitions in ~200 MB and sampling is
//! O(batch) whatever the buffer's size.
//!
//! Episodes are drawn uniformly, or, with a rarity exponent above 0, by the rank of how rare their
//! achieved-goal trajectory is ([`HerBuffer::refresh_priorities`]): the rank-based trajectory
//! prioritisation of Zhao, Sun and Tresp, "Maximum Entropy-Regularized Multi-Goal Reinforcement
//! Learning" (ICML 2019), with a diagonal Gaussian as the density model.

use rand::{Rng, RngExt};
use sim::GoalEnv;

/// Length of a goal (a 3-D position).
pub const GOAL_DIM: usize = 3;

/// One finished goal-task episode, as collected.
#[derive(Debug, Clone, Default)]
pub struct Episode {
    /// `[T + 1, obs_dim]` observations, the last one after the final action.
    pub obs: Vec<f32>,
    /// `[T + 1, 3]` achieved goals.
    pub achieved: Vec<f32>,
    /// `[T, 3]` desired goals.
    pub goals: Vec<f32>,
    /// `[T, action_dim]` actions.
    pub actions: Vec<f32>,
}

impl Episode {
    /// Clears the episode for reuse, keeping capacity.
    pub fn clear(&mut self) {
        self.obs.clear();
        self.achieved.clear();
        self.goals.clear();
        self.actions.clear();
    }
}

/// A mini-batch of goal-task transitions, before normalisation.
#[derive(Debug, Clone, Default)]
pub struct GoalBatch {
    /// `[n, obs_dim]` observations s.
    pub obs: Vec<f32>,
    /// `[n, obs_dim]` next observations s'.
    pub next_obs: Vec<f32>,
    /// `[n, 3]` goals (relabelled or original).
    pub goals: Vec<f32>,
    /// `[n, action_dim]` actions.
    pub actions: Vec<f32>,
    /// `[n]` rewards recomputed for `goals`.
    pub rewards: Vec<f32>,
    /// `[n, 3]` achieved goals after the action (scratch for the reward computation).
    achieved_next: Vec<f32>,
}

/// A ring buffer of fixed-length episodes.
#[derive(Debug, Clone)]
pub struct HerBuffer {
    obs_dim: usize,
    action_dim: usize,
    horizon: usize,
    capacity: usize,
    obs: Vec<f32>,
    achieved: Vec<f32>,
    goals: Vec<f32>,
    actions: Vec<f32>,
    len: usize,
    next: usize,
    /// Cumulative sampling weights of episodes `0..len`; empty while episodes are drawn uniformly.
    cumulative_priority: Vec<f64>,
}

/// Points of an episode's achieved-goal trajectory that describe it for the rarity density: every
/// `horizon / RARITY_POINTS` steps, as displacements from the episode's first achieved goal (so that
/// where the object starts, drawn anew each episode, is not what makes an episode rare).
pub const RARITY_POINTS: usize = 10;

impl HerBuffer {
    /// A buffer for episodes of `horizon` steps, holding at least `capacity_transitions` transitions
    /// (rounded up to whole episodes).
    pub fn new(obs_dim: usize, action_dim: usize, horizon: usize, capacity_transitions: usize) -> Self {
        let capacity = capacity_transitions.div_ceil(horizon).max(1);
        HerBuffer {
            obs_dim,
            action_dim,
            horizon,
            capacity,
            obs: Vec::new(),
            achieved: Vec::new(),
            goals: Vec::new(),
            actions: Vec::new(),
            len: 0,
            next: 0,
            cumulative_priority: Vec::new(),
        }
    }

    /// Episodes stored.
    pub fn episodes(&self) -> usize {
        self.len
    }

    /// Transitions stored.
    pub fn transitions(&self) -> usize {
        self.len * self.horizon
    }

    /// Stores a complete episode (exactly `horizon` steps), overwriting the oldest when full.
    pub fn store(&mut self, episode: &Episode) {
        let (t, o, a) = (self.horizon, self.obs_dim, self.action_dim);
        assert_eq!(episode.actions.len(), t * a, "episodes must have exactly `horizon` steps");
        assert_eq!(episode.obs.len(), (t + 1) * o);
        let slot = self.next;
        if slot == self.obs.len() / ((t + 1) * o) {
            // Grow lazily: a 1e6-transition buffer costs memory only as it fills.
            self.obs.extend_from_slice(&episode.obs);
            self.achieved.extend_from_slice(&episode.achieved);
            self.goals.extend_from_slice(&episode.goals);
            self.actions.extend_from_slice(&episode.actions);
        } else {
            self.obs[slot * (t + 1) * o..(slot + 1) * (t + 1) * o].copy_from_slice(&episode.obs);
            self.achieved[slot * (t + 1) * GOAL_DIM..(slot + 1) * (t + 1) * GOAL_DIM]
                .copy_from_slice(&episode.achieved);
            self.goals[slot * t * GOAL_DIM..(slot + 1) * t * GOAL_DIM].copy_from_slice(&episode.goals);
            self.actions[slot * t * a..(slot + 1) * t * a].copy_from_slice(&episode.actions);
        }
        self.next = (self.next + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
    }

    /// Draws `n` transitions from stored episodes, relabelled with the `future` strategy at rate
    /// `1 - 1 / (1 + k)`.
    pub fn sample<E: GoalEnv>(&self, n: usize, k: usize, env: &E, rng: &mut impl Rng, out: &mut GoalBatch) {
        assert!(self.len > 0, "sampling an empty buffer");
        let episodes: Vec<usize> = match self.cumulative_priority.last() {
            Some(&total) if self.cumulative_priority.len() == self.len => (0..n)
                .map(|_| {
                    let u = rng.random::<f64>() * total;
                    self.cumulative_priority.partition_point(|&c| c <= u).min(self.len - 1)
                })
                .collect(),
            _ => (0..n).map(|_| rng.random_range(0..self.len)).collect(),
        };
        self.sample_from(&episodes, k, env, rng, out);
    }

    /// Re-ranks the stored episodes by how rare their achieved-goal trajectories are, for
    /// [`HerBuffer::sample`]: MEP's rank-based prioritisation (Zhao, Sun and Tresp 2019). A density is
    /// fitted to the trajectories ([`RARITY_POINTS`] displacements each; a diagonal Gaussian where MEP
    /// fits a variational Gaussian mixture), the episodes are ranked from the most to the least likely
    /// (rank 1 to `len`), and episode `i` is drawn with probability proportional to `rank_i^exponent`.
    /// Exponent 1 is MEP's; 0 draws uniformly, and so does [`HerBuffer::sample`] after a store until
    /// the next call.
    pub fn refresh_priorities(&mut self, exponent: f32) {
        self.cumulative_priority.clear();
        if exponent <= 0.0 || self.len < 2 {
            return;
        }
        let features = self.trajectory_features();
        let dim = RARITY_POINTS * GOAL_DIM;
        let n = self.len as f64;
        let mut mean = vec![0.0f64; dim];
        let mut var = vec![0.0f64; dim];
        for row in features.chunks_exact(dim) {
            for (m, &x) in mean.iter_mut().zip(row) {
                *m += x as f64 / n;
            }
        }
        for row in features.chunks_exact(dim) {
            for ((v, &m), &x) in var.iter_mut().zip(&mean).zip(row) {
                *v += (x as f64 - m).powi(2) / n;
            }
        }
        // A floor keeps a feature that never varies (a goal axis nothing moves along) from dividing by 0.
        let var: Vec<f64> = var.iter().map(|v| v.max(1e-8)).collect();
        // The negative log-density up to a constant: larger is rarer.
        let rarity: Vec<f64> = features
            .chunks_exact(dim)
            .map(|row| row.iter().zip(&mean).zip(&var).map(|((&x, m), v)| (x as f64 - m).powi(2) / v).sum())
            .collect();
        let mut order: Vec<usize> = (0..self.len).collect();
        order.sort_by(|&a, &b| rarity[a].total_cmp(&rarity[b]).then(a.cmp(&b)));
        let mut weight = vec![0.0f64; self.len];
        for (rank, &episode) in order.iter().enumerate() {
            weight[episode] = ((rank + 1) as f64).powf(exponent as f64);
        }
        let mut total = 0.0;
        self.cumulative_priority = weight
            .iter()
            .map(|w| {
                total += w;
                total
            })
            .collect();
    }

    /// `[len, RARITY_POINTS * 3]`: each stored episode's achieved goals at `RARITY_POINTS` evenly spaced
    /// steps after its start, minus its first achieved goal.
    fn trajectory_features(&self) -> Vec<f32> {
        let t_max = self.horizon;
        let mut features = Vec::with_capacity(self.len * RARITY_POINTS * GOAL_DIM);
        for ep in 0..self.len {
            let at = |step: usize| &self.achieved[(ep * (t_max + 1) + step) * GOAL_DIM..][..GOAL_DIM];
            let start = at(0);
            for p in 1..=RARITY_POINTS {
                let point = at((p * t_max).div_ceil(RARITY_POINTS));
                features.extend(point.iter().zip(start).map(|(x, s)| x - s));
            }
        }
        features
    }

    /// Every transition of the most recently stored episode, relabelled as in [`HerBuffer::sample`]:
    /// what the normalisers are fed (the report's goal normaliser sees relabelled goals too).
    pub fn sample_latest<E: GoalEnv>(&self, k: usize, env: &E, rng: &mut impl Rng, out: &mut GoalBatch) {
        let latest = (self.next + self.capacity - 1) % self.capacity;
        let episodes = vec![latest; self.horizon];
        self.sample_from(&episodes, k, env, rng, out);
    }

    fn sample_from<E: GoalEnv>(&self, episodes: &[usize], k: usize, env: &E, rng: &mut impl Rng, out: &mut GoalBatch) {
        let (t_max, o, a) = (self.horizon, self.obs_dim, self.action_dim);
        let n = episodes.len();
        let future_p = 1.0 - 1.0 / (1.0 + k as f64);
        for v in [&mut out.obs, &mut out.next_obs] {
            v.resize(n * o, 0.0);
        }
        out.goals.resize(n * GOAL_DIM, 0.0);
        out.achieved_next.resize(n * GOAL_DIM, 0.0);
        out.actions.resize(n * a, 0.0);
        out.rewards.resize(n, 0.0);
        for (i, &ep) in episodes.iter().enumerate() {
            let t = rng.random_range(0..t_max);
            let obs_row = |step: usize| (ep * (t_max + 1) + step) * o;
            out.obs[i * o..(i + 1) * o].copy_from_slice(&self.obs[obs_row(t)..obs_row(t) + o]);
            out.next_obs[i * o..(i + 1) * o].copy_from_slice(&self.obs[obs_row(t + 1)..obs_row(t + 1) + o]);
            let act = (ep * t_max + t) * a;
            out.actions[i * a..(i + 1) * a].copy_from_slice(&self.actions[act..act + a]);
            let ag_next = (ep * (t_max + 1) + t + 1) * GOAL_DIM;
            out.achieved_next[i * GOAL_DIM..(i + 1) * GOAL_DIM]
                .copy_from_slice(&self.achieved[ag_next..ag_next + GOAL_DIM]);
            let goal = if rng.random_bool(future_p) {
                // A state achieved after this transition: achieved[t + 1 ..= T].
                let future = rng.random_range(t + 1..=t_max);
                let at = (ep * (t_max + 1) + future) * GOAL_DIM;
                &self.achieved[at..at + GOAL_DIM]
            } else {
                let at = (ep * t_max + t) * GOAL_DIM;
                &self.goals[at..at + GOAL_DIM]
            };
            out.goals[i * GOAL_DIM..(i + 1) * GOAL_DIM].copy_from_slice(goal);
        }
        env.compute_rewards(&out.achieved_next, &out.goals, &mut out.rewards);
    }
}

/// A replay buffer that `--save-buffer` writes and `--resume` reads back: its data as named `f32`
/// arrays plus the ring's `(len, next)`.
pub trait StoredBuffer {
    /// The array names, as [`StoredBuffer::arrays`] returns them.
    const ARRAYS: &'static [&'static str];
    /// The stored data and the ring's `(len, next)`.
    fn arrays(&self) -> (Vec<(&'static str, &[f32])>, usize, usize);
    /// Restores what [`StoredBuffer::arrays`] returned; `Err` says what does not fit this buffer.
    fn restore(&mut self, arrays: Vec<(&str, Vec<f32>)>, len: usize, next: usize) -> Result<(), String>;
}

/// Checks a saved ring position against a capacity (in the buffer's own units).
fn check_ring(len: usize, next: usize, capacity: usize, unit: &str) -> Result<(), String> {
    if len > capacity || next >= capacity || (len < capacity && next != len) {
        return Err(format!("ring position {next} / length {len} does not fit a capacity of {capacity} {unit}"));
    }
    Ok(())
}

impl StoredBuffer for HerBuffer {
    const ARRAYS: &'static [&'static str] = &["obs", "achieved", "goals", "actions"];

    fn arrays(&self) -> (Vec<(&'static str, &[f32])>, usize, usize) {
        (
            vec![("obs", &self.obs), ("achieved", &self.achieved), ("goals", &self.goals), ("actions", &self.actions)],
            self.len,
            self.next,
        )
    }

    fn restore(&mut self, arrays: Vec<(&str, Vec<f32>)>, len: usize, next: usize) -> Result<(), String> {
        let (t, o, a) = (self.horizon, self.obs_dim, self.action_dim);
        check_ring(len, next, self.capacity, "episodes")?;
        for (name, data) in arrays {
            let per_episode = match name {
                "obs" => (t + 1) * o,
                "achieved" => (t + 1) * GOAL_DIM,
                "goals" => t * GOAL_DIM,
                "actions" => t * a,
                _ => return Err(format!("unknown array '{name}'")),
            };
            if data.len() != len * per_episode {
                return Err(format!(
                    "array '{name}' holds {} values, {len} episodes need {}",
                    data.len(),
                    len * per_episode
                ));
            }
            match name {
                "obs" => self.obs = data,
                "achieved" => self.achieved = data,
                "goals" => self.goals = data,
                _ => self.actions = data,
            }
        }
        self.len = len;
        self.next = next;
        Ok(())
    }
}

/// A ring buffer of single transitions `(s, a, r, s', not_done)` for tasks without goals.
#[derive(Debug, Clone)]
pub struct TransitionBuffer {
    obs_dim: usize,
    action_dim: usize,
    capacity: usize,
    obs: Vec<f32>,
    actions: Vec<f32>,
    rewards: Vec<f32>,
    next_obs: Vec<f32>,
    not_done: Vec<f32>,
    len: usize,
    next: usize,
}

impl TransitionBuffer {
    /// A buffer of `capacity` transitions.
    pub fn new(obs_dim: usize, action_dim: usize, capacity: usize) -> Self {
        TransitionBuffer {
            obs_dim,
            action_dim,
            capacity: capacity.max(1),
            obs: Vec::new(),
            actions: Vec::new(),
            rewards: Vec::new(),
            next_obs: Vec::new(),
            not_done: Vec::new(),
            len: 0,
            next: 0,
        }
    }

    /// Transitions stored.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Stores one transition, overwriting the oldest when full.
    pub fn push(&mut self, obs: &[f32], action: &[f32], reward: f32, next_obs: &[f32], not_done: bool) {
        let (o, a, i) = (self.obs_dim, self.action_dim, self.next);
        if i == self.rewards.len() {
            self.obs.extend_from_slice(obs);
            self.actions.extend_from_slice(action);
            self.rewards.push(reward);
            self.next_obs.extend_from_slice(next_obs);
            self.not_done.push(if not_done { 1.0 } else { 0.0 });
        } else {
            self.obs[i * o..(i + 1) * o].copy_from_slice(obs);
            self.actions[i * a..(i + 1) * a].copy_from_slice(action);
            self.rewards[i] = reward;
            self.next_obs[i * o..(i + 1) * o].copy_from_slice(next_obs);
            self.not_done[i] = if not_done { 1.0 } else { 0.0 };
        }
        self.next = (self.next + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
    }

    /// Draws `batch.len` transitions uniformly into `batch`.
    pub fn sample(&self, batch: &mut crate::learn::td3::Batch, rng: &mut impl Rng) {
        let (o, a) = (self.obs_dim, self.action_dim);
        for i in 0..batch.len {
            let j = rng.random_range(0..self.len);
            batch.obs[i * o..(i + 1) * o].copy_from_slice(&self.obs[j * o..(j + 1) * o]);
            batch.next_obs[i * o..(i + 1) * o].copy_from_slice(&self.next_obs[j * o..(j + 1) * o]);
            batch.actions[i * a..(i + 1) * a].copy_from_slice(&self.actions[j * a..(j + 1) * a]);
            batch.rewards[i] = self.rewards[j];
            batch.not_done[i] = self.not_done[j];
        }
    }
}

impl StoredBuffer for TransitionBuffer {
    const ARRAYS: &'static [&'static str] = &["obs", "actions", "rewards", "next_obs", "not_done"];

    fn arrays(&self) -> (Vec<(&'static str, &[f32])>, usize, usize) {
        (
            vec![
                ("obs", &self.obs),
                ("actions", &self.actions),
                ("rewards", &self.rewards),
                ("next_obs", &self.next_obs),
                ("not_done", &self.not_done),
            ],
            self.len,
            self.next,
        )
    }

    fn restore(&mut self, arrays: Vec<(&str, Vec<f32>)>, len: usize, next: usize) -> Result<(), String> {
        check_ring(len, next, self.capacity, "transitions")?;
        // The ring grows by pushing, so a saved one holds `len` rows (all of them once full).
        for (name, data) in arrays {
            let width = match name {
                "obs" | "next_obs" => self.obs_dim,
                "actions" => self.action_dim,
                "rewards" | "not_done" => 1,
                _ => return Err(format!("unknown array '{name}'")),
            };
            if data.len() != len * width {
                return Err(format!(
                    "array '{name}' holds {} values, {len} transitions need {}",
                    data.len(),
                    len * width
                ));
            }
            match name {
                "obs" => self.obs = data,
                "next_obs" => self.next_obs = data,
                "actions" => self.actions = data,
                "rewards" => self.rewards = data,
                _ => self.not_done = data,
            }
        }
        self.len = len;
        self.next = next;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::{Episode, GoalBatch, HerBuffer, TransitionBuffer};
    use rand::SeedableRng;
    use sim::{Env, FetchEnv, TaskKind};

    /// An episode whose achieved goal at step t is (t, 0, 0) and whose desired goal is far away.
    fn line_episode(horizon: usize) -> Episode {
        let mut ep = Episode::default();
        for t in 0..=horizon {
            ep.obs.extend_from_slice(&[t as f32; 10]);
            ep.achieved.extend_from_slice(&[t as f32, 0.0, 0.0]);
        }
        for t in 0..horizon {
            ep.goals.extend_from_slice(&[100.0, 0.0, 0.0]);
            ep.actions.extend_from_slice(&[t as f32; 4]);
        }
        ep
    }

    #[test]
    fn relabelled_goals_come_from_the_future_and_rewards_are_recomputed() {
        let env = FetchEnv::new(TaskKind::Reach);
        let mut buffer = HerBuffer::new(10, 4, 50, 1000);
        buffer.store(&line_episode(50));
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(1);
        let mut batch = GoalBatch::default();
        buffer.sample(20_000, 4, &env, &mut rng, &mut batch);
        let mut relabelled = 0;
        for i in 0..20_000 {
            let t = batch.obs[i * 10] as usize;
            assert_eq!(batch.next_obs[i * 10], (t + 1) as f32);
            assert_eq!(batch.actions[i * 4], t as f32);
            let goal_x = batch.goals[i * 3];
            if goal_x != 100.0 {
                relabelled += 1;
                assert!(goal_x as usize > t && goal_x as usize <= 50, "goal {goal_x} not after step {t}");
            }
            // Reward of reaching (t + 1, 0, 0) when asked for the goal: 0 only when it is that point.
            let expected = if goal_x == (t + 1) as f32 { 0.0 } else { -1.0 };
            assert_eq!(batch.rewards[i], expected);
        }
        // k = 4: relabel probability 0.8.
        let rate = relabelled as f64 / 20_000.0;
        assert!((rate - 0.8).abs() < 0.02, "relabel rate {rate}");
        assert_eq!(env.action_dim(), 4);
    }

    #[test]
    fn rarity_priority_draws_the_rare_trajectory_more_often() {
        let env = FetchEnv::new(TaskKind::Push);
        let mut buffer = HerBuffer::new(10, 4, 50, 100 * 50);
        // 99 episodes whose achieved goal never moves and one whose goal moves along x.
        let mut still = line_episode(50);
        still.achieved.iter_mut().for_each(|x| *x = 1.0);
        for _ in 0..99 {
            buffer.store(&still);
        }
        buffer.store(&line_episode(50));
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(2);
        let mut batch = GoalBatch::default();
        let moving_share = |buffer: &HerBuffer, rng: &mut rand::rngs::Xoshiro256PlusPlus, batch: &mut GoalBatch| {
            buffer.sample(20_000, 0, &env, rng, batch);
            batch.achieved_next.chunks_exact(3).filter(|g| g[0] != 1.0).count() as f64 / 20_000.0
        };
        assert!((moving_share(&buffer, &mut rng, &mut batch) - 0.01).abs() < 0.005, "uniform before a refresh");
        // Exponent 1: the rarest of 100 ranks has weight 100 of 5,050.
        buffer.refresh_priorities(1.0);
        let share = moving_share(&buffer, &mut rng, &mut batch);
        assert!((share - 100.0 / 5050.0).abs() < 0.004, "share {share}");
        buffer.refresh_priorities(3.0);
        let share = moving_share(&buffer, &mut rng, &mut batch);
        assert!(share > 0.03, "share {share} at exponent 3");
        buffer.refresh_priorities(0.0);
        assert!((moving_share(&buffer, &mut rng, &mut batch) - 0.01).abs() < 0.005, "uniform at exponent 0");
    }

    #[test]
    fn ring_buffer_overwrites_the_oldest_episode() {
        let mut buffer = HerBuffer::new(10, 4, 50, 100);
        for _ in 0..5 {
            buffer.store(&line_episode(50));
        }
        assert_eq!(buffer.episodes(), 2);
        assert_eq!(buffer.transitions(), 100);
    }

    #[test]
    fn transition_buffer_samples_what_was_stored() {
        let mut buffer = TransitionBuffer::new(2, 1, 3);
        for i in 0..5 {
            let x = i as f32;
            buffer.push(&[x, x], &[x], x, &[x + 1.0, x + 1.0], i != 4);
        }
        assert_eq!(buffer.len(), 3);
        let mut batch = crate::learn::td3::Batch::new(64, 2, 1);
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(0);
        buffer.sample(&mut batch, &mut rng);
        for i in 0..64 {
            let x = batch.obs[i * 2];
            assert!((2.0..=4.0).contains(&x), "oldest transitions were overwritten");
            assert_eq!(batch.next_obs[i * 2], x + 1.0);
            assert_eq!(batch.rewards[i], x);
            assert_eq!(batch.not_done[i], if x == 4.0 { 0.0 } else { 1.0 });
        }
    }
}
