//! TD3 (Algorithm 1 of the report; Fujimoto et al. 2018), structured like sfujim/TD3's `TD3.py`,
//! with DDPG (the HER authors' learner, the report's comparison) as the same update with TD3's three
//! components off ([`Components`]).
//!
//! One [`Td3::update`] is Algorithm 1 lines 10-22 on a caller-sampled [`Batch`]:
//! 1. target action `a' = clip(pi_t(s') + clip(N(0, policy_noise), -noise_clip, noise_clip), ±max_action)`,
//! 2. `y = r + not_done * discount * min(Q1_t(s', a'), Q2_t(s', a'))`,
//! 3. one Adam step on each critic's MSE to `y`,
//! 4. every `policy_delay`-th call: one Adam step of the actor on `-mean Q1(s, pi(s))` and Polyak
//!    updates of the three target networks.
//!
//! # Parallelism
//! The batch is always processed as two row halves (targets and the actor step) and the two
//! critics as two independent jobs; [`Td3::set_threads`] only decides whether the two halves/jobs
//! run in parallel on the current rayon pool ([`crate::train::parallel`]) or one after the other. The arithmetic is the same either way, so
//! results are bitwise identical for any thread count.
//!
//! Two levels of threading exist and should not be stacked: this coarse split, and
//! matrixmultiply's own split of each large product (`MATMUL_NUM_THREADS`, see [`crate::learn::nn`]).
//! Two threads that both call a threaded sgemm queue on its one helper thread (measured: slower
//! than either alone). So [`Td3::new`] picks 2 threads only when `MATMUL_NUM_THREADS=1`, else 1
//! (and sgemm splits the products itself when the variable is unset or > 1).

use crate::config::at_least;
use crate::learn::nn::{Activation, Adam, Mlp, NnError, Workspace};
use crate::train::parallel;
use rand::{Rng, RngExt};
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// Which actor-critic update rule [`Td3::update`] applies.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Algo {
    /// Twin critics with the min in the target, target policy smoothing and a delayed actor.
    #[default]
    Td3,
    /// DDPG (as used by the HER authors): critic 1 alone (its target without a min), no target
    /// smoothing noise, actor and targets updated every step. `policy_noise`, `noise_clip` and
    /// `policy_delay` are ignored; critic 2 and its target are never touched.
    Ddpg,
}

/// Hyper-parameters of TD3 (defaults: Table 1 of the report and sfujim/TD3).
///
/// Each field is also its command-line flag (`--actor-lr`, ...): its doc comment is the flag's help, and
/// `agent`'s `--help` adds each preset's default ([`crate::config::TrainConfig`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, clap::Args)]
#[serde(default)]
pub struct Td3Config {
    /// Hidden layer widths of the actor and of each critic (report: two ReLU layers of 256).
    #[arg(long, required = false, value_delimiter = ',', num_args = 1, allow_negative_numbers = true)]
    #[arg(value_parser = at_least::<usize>(1))]
    pub hidden: Vec<usize>,
    /// Adam learning rate of the actor. 3e-4 as in sfujim/TD3; baselines' HER uses 1e-3.
    #[arg(long, required = false, allow_negative_numbers = true)]
    pub actor_lr: f32,
    /// Adam learning rate of each critic. 3e-4 as in sfujim/TD3; baselines' HER uses 1e-3.
    #[arg(long, required = false, allow_negative_numbers = true)]
    pub critic_lr: f32,
    /// Discount gamma (Table 1: 0.99; baselines' HER uses 0.98).
    #[arg(long, required = false, allow_negative_numbers = true)]
    pub discount: f32,
    /// Polyak coefficient tau of the soft target update (Table 1: 0.005).
    #[arg(long, required = false, allow_negative_numbers = true)]
    pub tau: f32,
    /// Std of the target-smoothing noise, as a fraction of `max_action` (Table 1: 0.2).
    #[arg(long, required = false, allow_negative_numbers = true)]
    pub policy_noise: f32,
    /// Clip of the target-smoothing noise, as a fraction of `max_action` (Table 1: 0.5).
    #[arg(long, required = false, allow_negative_numbers = true)]
    pub noise_clip: f32,
    /// The actor and the targets are updated every `policy_delay`-th update (Table 1: 2).
    #[arg(long, required = false, allow_negative_numbers = true, value_parser = at_least::<u32>(1))]
    pub policy_delay: u32,
    /// Std of the Gaussian exploration noise, a fraction of `max_action` (Table 1: 0.1).
    #[arg(long, required = false, allow_negative_numbers = true)]
    pub exploration_noise: f32,
    /// Actions lie in `[-max_action, max_action]` (the Fetch tasks clip to 1).
    #[arg(skip = 1.0)]
    pub max_action: f32,
    /// Coefficient of `mean((pi(s) / max_action)^2)` added to the actor loss; baselines' HER uses
    /// 1.0 to keep actions off the tanh saturation, TD3 none (0.0).
    #[arg(long, required = false, allow_negative_numbers = true)]
    pub action_l2: f32,
    /// Clip each target y to `[-1 / (1 - discount), 0]`, the range of discounted returns of rewards
    /// in [-1, 0] (baselines' HER `clip_return`): for the sparse goal tasks, whose early critics
    /// otherwise overshoot. Off for other rewards.
    #[arg(long, required = false, action = clap::ArgAction::Set)]
    pub clip_target: bool,
    /// Probability that an exploration action is drawn uniformly from the action box instead of
    /// from the noisy policy (baselines' HER `random_eps`: 0.3; TD3: 0). Applied per action in the
    /// goal-task rollouts, after the random start.
    #[arg(long, required = false, allow_negative_numbers = true)]
    pub random_action_prob: f32,
    /// TD3 or the DDPG baseline.
    #[arg(long, required = false, value_enum)]
    pub algo: Algo,
}

impl Default for Td3Config {
    fn default() -> Self {
        Self {
            hidden: vec![256, 256],
            actor_lr: 3e-4,
            critic_lr: 3e-4,
            discount: 0.99,
            tau: 0.005,
            policy_noise: 0.2,
            noise_clip: 0.5,
            policy_delay: 2,
            exploration_noise: 0.1,
            max_action: 1.0,
            action_l2: 0.0,
            clip_target: false,
            random_action_prob: 0.0,
            algo: Algo::Td3,
        }
    }
}

impl Td3Config {
    /// What this config's update applies of TD3's three changes to DDPG: all three for TD3, none for
    /// DDPG.
    pub fn components(&self) -> Components {
        match self.algo {
            Algo::Td3 => {
                Components { clipped_double_q: true, target_smoothing: true, policy_delay: self.policy_delay.max(1) }
            }
            Algo::Ddpg => Components { clipped_double_q: false, target_smoothing: false, policy_delay: 1 },
        }
    }
}

/// TD3's three changes to DDPG (Fujimoto et al. 2018, sections 4.2, 5.2 and 5.3). [`Td3::update`] is one
/// iteration with these three switches, so DDPG is TD3 with its components off, as in the paper's
/// ablation, and nothing else in the update depends on the algorithm.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Components {
    /// Clipped double-Q learning: twin critics, and the smaller of their target values in `y`.
    pub clipped_double_q: bool,
    /// Target policy smoothing: clipped noise on the target action.
    pub target_smoothing: bool,
    /// Delayed policy updates: the actor and the targets step every this many critic steps.
    pub policy_delay: u32,
}

/// A mini-batch of transitions as flat row-major buffers. Observations are already normalised
/// and goal-concatenated by the caller; `not_done` is 0 for terminal transitions, else 1.
/// Keep one `Batch` and refill it each update: nothing here is reallocated if `len` stays put.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Batch {
    /// `[len, obs_dim]` states s.
    pub obs: Vec<f32>,
    /// `[len, action_dim]` actions a taken in s.
    pub actions: Vec<f32>,
    /// `[len]` rewards r.
    pub rewards: Vec<f32>,
    /// `[len, obs_dim]` next states s'.
    pub next_obs: Vec<f32>,
    /// `[len]` 1 - done (bootstrapping mask).
    pub not_done: Vec<f32>,
    /// Number of transitions.
    pub len: usize,
}

impl Batch {
    /// A zero-filled batch of `len` transitions.
    pub fn new(len: usize, obs_dim: usize, action_dim: usize) -> Self {
        let mut b = Self::default();
        b.resize(len, obs_dim, action_dim);
        b
    }

    /// Resizes every buffer for `len` transitions (keeps capacity, so refilling is free).
    pub fn resize(&mut self, len: usize, obs_dim: usize, action_dim: usize) {
        self.obs.resize(len * obs_dim, 0.0);
        self.actions.resize(len * action_dim, 0.0);
        self.rewards.resize(len, 0.0);
        self.next_obs.resize(len * obs_dim, 0.0);
        self.not_done.resize(len, 0.0);
        self.len = len;
    }

    fn check(&self, obs_dim: usize, action_dim: usize) {
        let n = self.len;
        assert!(n > 0, "empty batch");
        assert_eq!(self.obs.len(), n * obs_dim, "batch.obs must be [len, obs_dim]");
        assert_eq!(self.next_obs.len(), n * obs_dim, "batch.next_obs must be [len, obs_dim]");
        assert_eq!(self.actions.len(), n * action_dim, "batch.actions must be [len, action_dim]");
        assert_eq!(self.rewards.len(), n, "batch.rewards must be [len]");
        assert_eq!(self.not_done.len(), n, "batch.not_done must be [len]");
    }
}

/// What one [`Td3::update`] measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpdateStats {
    /// Sum of the critics' MSEs to the target (sfujim's `critic_loss`; DDPG: critic 1's alone).
    pub critic_loss: f32,
    /// Actor loss `-mean Q1(s, pi(s))` (+ the action penalty) when the actor was updated.
    pub actor_loss: Option<f32>,
    /// Mean of Q1(s, a) over the batch, before the critic step.
    pub mean_q: f32,
}

/// Per-row-half scratch: workspaces and buffers of the target computation and the actor step.
#[derive(Clone, Debug, Default)]
struct Half {
    ws_actor_t: Workspace,
    ws_c1_t: Workspace,
    ws_c2_t: Workspace,
    ws_actor: Workspace,
    ws_c1_actor: Workspace,
    /// Actor gradient of this half (summed over the halves before the Adam step).
    g_actor: Vec<f32>,
    /// dLoss/d(critic input) `[rows, obs+act]` in the actor step.
    g_crit_in: Vec<f32>,
    /// dLoss/dQ `[rows]` and dLoss/d(tanh output) `[rows, act]` in the actor step.
    g_q: Vec<f32>,
    g_u: Vec<f32>,
    /// `[rows, obs+act]` critic inputs (s', a') of the targets and (s, pi(s)) of the actor step.
    crit_in_next: Vec<f32>,
    crit_in_actor: Vec<f32>,
    /// `[rows]` targets y of this half.
    y: Vec<f32>,
}

/// One critic's training scratch.
#[derive(Clone, Debug, Default)]
struct CriticScratch {
    ws: Workspace,
    grads: Vec<f32>,
    g_q: Vec<f32>,
}

/// Scratch kept across updates so that an update allocates nothing after the first.
#[derive(Clone, Debug, Default)]
struct Scratch {
    halves: [Half; 2],
    c1: CriticScratch,
    c2: CriticScratch,
    /// `[B, obs+act]` critic inputs (s, a).
    crit_in: Vec<f32>,
    /// `[B, act]` clipped target-smoothing noise.
    noise: Vec<f32>,
    /// `[B]` targets y.
    y: Vec<f32>,
}

/// TD3 agent: actor, twin critics, their targets and Adam optimisers (sfujim's `TD3` class).
///
/// ```
/// use agent::learn::td3::{Batch, Td3, Td3Config};
/// use rand::SeedableRng;
///
/// let mut rng = rand::rngs::StdRng::seed_from_u64(0);
/// let config = Td3Config { hidden: vec![16, 16], ..Td3Config::default() };
/// let mut td3 = Td3::new(3, 1, config, &mut rng); // observation 3, action 1
/// let batch = Batch::new(8, 3, 1); // 8 transitions (all zeros here)
/// let first = td3.update(&batch, &mut rng);
/// assert!(first.actor_loss.is_none()); // the policy delay: the actor steps every 2nd update
/// assert!(td3.update(&batch, &mut rng).actor_loss.is_some());
/// assert_eq!(td3.act(&[0.1, 0.2, 0.3]).len(), 1);
/// ```
#[derive(Clone, Debug)]
pub struct Td3 {
    /// Hyper-parameters.
    pub config: Td3Config,
    /// Width of an observation (goal included).
    pub obs_dim: usize,
    /// Width of an action.
    pub action_dim: usize,
    /// pi: obs -> tanh output; actions are `max_action *` that.
    pub actor: Mlp,
    /// Slowly tracking copy of the actor used in the target.
    pub actor_target: Mlp,
    /// Q1: (obs | action) -> Q; the one the actor ascends.
    pub critic1: Mlp,
    /// Q2: (obs | action) -> Q (unused without clipped double-Q, as in DDPG).
    pub critic2: Mlp,
    /// Target of Q1.
    pub critic1_target: Mlp,
    /// Target of Q2 (unused without clipped double-Q).
    pub critic2_target: Mlp,
    /// Adam of the actor.
    pub actor_opt: Adam,
    /// Adam of critic 1.
    pub critic1_opt: Adam,
    /// Adam of critic 2 (sfujim has one Adam over both critics; per-parameter Adam is the same).
    pub critic2_opt: Adam,
    /// Updates done so far (sfujim's `total_it`); the actor steps when it is a multiple of the
    /// policy delay, after incrementing.
    pub total_it: u64,
    threads: usize,
    scratch: Scratch,
}

/// Writes `[obs | action]` rows into `out` (`[rows, obs_dim + action_dim]`).
fn concat_rows(obs: &[f32], obs_dim: usize, actions: &[f32], action_dim: usize, out: &mut [f32]) {
    let w = obs_dim + action_dim;
    for ((row, o), a) in out.chunks_exact_mut(w).zip(obs.chunks_exact(obs_dim)).zip(actions.chunks_exact(action_dim)) {
        row[..obs_dim].copy_from_slice(o);
        row[obs_dim..].copy_from_slice(a);
    }
}

/// 2 when sgemm is single-threaded (`MATMUL_NUM_THREADS=1`) and the machine has two hardware
/// threads, else 1: never stack this crate's split on top of sgemm's (module doc).
fn default_threads() -> usize {
    let gemm_single = std::env::var("MATMUL_NUM_THREADS").is_ok_and(|v| v.trim() == "1");
    if gemm_single { std::thread::available_parallelism().map_or(1, |n| n.get()).min(2) } else { 1 }
}

/// Sets `v` to `len` values (allocates only when the batch size changes).
fn grow(v: &mut Vec<f32>, len: usize) {
    if v.len() != len {
        v.resize(len, 0.0);
    }
}

impl Td3 {
    /// Builds the networks (PyTorch default init, actor first, then critic 1 and 2) and copies
    /// them into the targets (Algorithm 1 lines 1-3). Threads: see the module doc.
    pub fn new(obs_dim: usize, action_dim: usize, config: Td3Config, rng: &mut impl Rng) -> Self {
        assert!(obs_dim > 0 && action_dim > 0, "obs_dim and action_dim must be positive");
        let mut actor_sizes = vec![obs_dim];
        actor_sizes.extend(&config.hidden);
        actor_sizes.push(action_dim);
        let mut critic_sizes = vec![obs_dim + action_dim];
        critic_sizes.extend(&config.hidden);
        critic_sizes.push(1);
        let actor = Mlp::new(&actor_sizes, Activation::Tanh, rng);
        let critic1 = Mlp::new(&critic_sizes, Activation::Identity, rng);
        let critic2 = Mlp::new(&critic_sizes, Activation::Identity, rng);
        let threads = default_threads();
        Self {
            obs_dim,
            action_dim,
            actor_target: actor.clone(),
            critic1_target: critic1.clone(),
            critic2_target: critic2.clone(),
            actor_opt: Adam::new(actor.num_params(), config.actor_lr),
            critic1_opt: Adam::new(critic1.num_params(), config.critic_lr),
            critic2_opt: Adam::new(critic2.num_params(), config.critic_lr),
            actor,
            critic1,
            critic2,
            config,
            total_it: 0,
            threads,
            scratch: Scratch::default(),
        }
    }

    /// Chooses 1 or 2 threads for [`Td3::update`] (more are clamped to 2); results do not depend
    /// on it.
    pub fn set_threads(&mut self, threads: usize) {
        self.threads = threads.clamp(1, 2);
    }

    /// Threads [`Td3::update`] uses.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Deterministic actions `max_action * pi(obs)` for a batch of observations
    /// (`[n, obs_dim]` -> `[n, action_dim]`): all environments in one forward pass.
    pub fn act(&self, obs: &[f32]) -> Vec<f32> {
        assert_eq!(obs.len() % self.obs_dim, 0, "obs must be [n, obs_dim]");
        let mut a = self.actor.predict(obs, obs.len() / self.obs_dim);
        let m = self.config.max_action;
        a.iter_mut().for_each(|v| *v *= m);
        a
    }

    /// Critic 1's value `Q1(obs, action)` of each row (`[n, obs_dim]`, `[n, action_dim]` -> `[n]`): what the
    /// critic expects of acting so, which shows whether it has given a goal up.
    pub fn value(&self, obs: &[f32], actions: &[f32]) -> Vec<f32> {
        assert_eq!(obs.len() % self.obs_dim, 0, "obs must be [n, obs_dim]");
        let n = obs.len() / self.obs_dim;
        assert_eq!(actions.len(), n * self.action_dim, "actions must be [n, action_dim]");
        let mut rows = vec![0.0; n * (self.obs_dim + self.action_dim)];
        concat_rows(obs, self.obs_dim, actions, self.action_dim, &mut rows);
        self.critic1.predict(&rows, n)
    }

    /// The networks by name, for checkpoints (DDPG's leave out the unused critic 2).
    pub fn networks(&self) -> Vec<(&'static str, &Mlp)> {
        let mut v = vec![
            ("actor", &self.actor),
            ("actor_target", &self.actor_target),
            ("critic1", &self.critic1),
            ("critic1_target", &self.critic1_target),
        ];
        if self.config.components().clipped_double_q {
            v.push(("critic2", &self.critic2));
            v.push(("critic2_target", &self.critic2_target));
        }
        v
    }

    /// Every tensor of [`Td3::networks`] as `("<net>.<tensor>", shape, values)`, e.g.
    /// `critic1.l2.weight` `[256, 256]`: ready for `safetensors::serialize`.
    pub fn named_parameters(&self) -> Vec<(String, Vec<usize>, &[f32])> {
        let mut out = Vec::new();
        for (net, mlp) in self.networks() {
            for (name, shape, vals) in mlp.named_parameters() {
                out.push((format!("{net}.{name}"), shape, vals));
            }
        }
        out
    }

    /// Loads one tensor named as in [`Td3::named_parameters`].
    pub fn load_parameter(&mut self, name: &str, shape: &[usize], data: &[f32]) -> Result<(), NnError> {
        let (net, tensor) = name.split_once('.').ok_or_else(|| NnError(format!("bad tensor name {name}")))?;
        let mlp = match net {
            "actor" => &mut self.actor,
            "actor_target" => &mut self.actor_target,
            "critic1" => &mut self.critic1,
            "critic1_target" => &mut self.critic1_target,
            "critic2" => &mut self.critic2,
            "critic2_target" => &mut self.critic2_target,
            _ => return Err(NnError(format!("unknown network in {name}"))),
        };
        mlp.load_parameter(tensor, shape, data)
    }

    /// One training iteration on `batch`: Algorithm 1 of Fujimoto et al. (2018), lines 11-17, as
    /// sfujim/TD3's `train`. `rng` draws the target policy smoothing noise. DDPG (`Algo::Ddpg`) is the
    /// same iteration with TD3's [`Components`] off.
    pub fn update(&mut self, batch: &Batch, rng: &mut impl Rng) -> UpdateStats {
        batch.check(self.obs_dim, self.action_dim);
        self.total_it += 1;
        self.sample_target_noise(batch.len, rng);
        self.compute_targets(batch);
        let (critic_loss, mean_q) = self.critic_step(batch);
        let mut stats = UpdateStats { critic_loss, actor_loss: None, mean_q };
        if self.total_it.is_multiple_of(self.config.components().policy_delay as u64) {
            stats.actor_loss = Some(self.actor_step_and_soft_updates(batch));
        }
        stats
    }

    /// Line 11's noise `eps = clip(N(0, sigma), -c, c)` for every target action, drawn on one thread so
    /// that the stream of random numbers does not depend on threading (zero without target smoothing).
    fn sample_target_noise(&mut self, n: usize, rng: &mut impl Rng) {
        let cfg = &self.config;
        let noise = &mut self.scratch.noise;
        grow(noise, n * self.action_dim);
        if !cfg.components().target_smoothing {
            noise.fill(0.0);
            return;
        }
        let (std, clip) = (cfg.policy_noise * cfg.max_action, cfg.noise_clip * cfg.max_action);
        for e in noise.iter_mut() {
            let z: f32 = rng.sample(StandardNormal);
            *e = (z * std).clamp(-clip, clip);
        }
    }

    /// Lines 11-12: target actions `a' = clip(pi'(s') + eps)` and TD targets
    /// `y = r + gamma (1 - done) min(Q1'(s', a'), Q2'(s', a'))` (without clipped double-Q: `Q1'` alone), clipped to the return
    /// range of -1/0 rewards when `clip_target` is set.
    fn compute_targets(&mut self, batch: &Batch) {
        let (od, ad, cw) = (self.obs_dim, self.action_dim, self.obs_dim + self.action_dim);
        let cfg = &self.config;
        let (max_a, discount, twin) = (cfg.max_action, cfg.discount, cfg.components().clipped_double_q);
        let (y_min, y_max) =
            if cfg.clip_target { (-1.0 / (1.0 - discount), 0.0) } else { (f32::NEG_INFINITY, f32::INFINITY) };
        let (actor_t, c1t, c2t) = (&self.actor_target, &self.critic1_target, &self.critic2_target);
        let noise = &self.scratch.noise;
        on_row_halves(self.threads > 1, &mut self.scratch.halves, batch.len, |h, rows| {
            let n = rows.len();
            grow(&mut h.crit_in_next, n * cw);
            grow(&mut h.y, n);
            if n == 0 {
                return;
            }
            let next_obs = &batch.next_obs[rows.start * od..rows.end * od];
            let u = actor_t.forward(next_obs, n, &mut h.ws_actor_t);
            concat_rows(next_obs, od, u, ad, &mut h.crit_in_next);
            let eps = &noise[rows.start * ad..rows.end * ad];
            for (row, e) in h.crit_in_next.chunks_exact_mut(cw).zip(eps.chunks_exact(ad)) {
                for (a, &e) in row[od..].iter_mut().zip(e) {
                    *a = (*a * max_a + e).clamp(-max_a, max_a);
                }
            }
            let q1 = c1t.forward(&h.crit_in_next, n, &mut h.ws_c1_t);
            let (r, nd) = (&batch.rewards[rows.clone()], &batch.not_done[rows]);
            if twin {
                let q2 = c2t.forward(&h.crit_in_next, n, &mut h.ws_c2_t);
                for i in 0..n {
                    h.y[i] = (r[i] + nd[i] * discount * q1[i].min(q2[i])).clamp(y_min, y_max);
                }
            } else {
                for i in 0..n {
                    h.y[i] = (r[i] + nd[i] * discount * q1[i]).clamp(y_min, y_max);
                }
            }
        });
        let s = &mut self.scratch;
        s.y.clear();
        s.y.extend_from_slice(&s.halves[0].y);
        s.y.extend_from_slice(&s.halves[1].y);
    }

    /// Line 13: one Adam step per critic on `MSE(Q_i(s, a), y)`, the two critics side by side. Returns
    /// the summed loss and the mean of `Q1(s, a)` before the step.
    fn critic_step(&mut self, batch: &Batch) -> (f32, f32) {
        let (od, ad, n) = (self.obs_dim, self.action_dim, batch.len);
        let s = &mut self.scratch;
        grow(&mut s.crit_in, n * (od + ad));
        concat_rows(&batch.obs, od, &batch.actions, ad, &mut s.crit_in);
        let critic_step = |net: &mut Mlp, opt: &mut Adam, cs: &mut CriticScratch, crit_in: &[f32], y: &[f32]| {
            grow(&mut cs.grads, net.num_params());
            grow(&mut cs.g_q, n);
            let q = net.forward(crit_in, n, &mut cs.ws);
            let (mut loss, mut sum_q) = (0.0f64, 0.0f64);
            let scale = 2.0 / n as f32;
            for ((g, &q), &y) in cs.g_q.iter_mut().zip(q).zip(y) {
                let d = q - y;
                loss += (d as f64) * (d as f64);
                sum_q += q as f64;
                *g = scale * d;
            }
            net.backward(&mut cs.ws, crit_in, &cs.g_q, Some(&mut cs.grads), None);
            opt.step(net.parameters_mut(), &cs.grads);
            ((loss / n as f64) as f32, (sum_q / n as f64) as f32)
        };
        let (crit_in, y) = (&s.crit_in[..], &s.y[..]);
        let ((loss1, mean_q), (loss2, _)) = if self.config.components().clipped_double_q {
            let (c1, o1, s1) = (&mut self.critic1, &mut self.critic1_opt, &mut s.c1);
            let (c2, o2, s2) = (&mut self.critic2, &mut self.critic2_opt, &mut s.c2);
            parallel::join(
                self.threads > 1,
                || critic_step(c1, o1, s1, crit_in, y),
                || critic_step(c2, o2, s2, crit_in, y),
            )
        } else {
            (critic_step(&mut self.critic1, &mut self.critic1_opt, &mut s.c1, crit_in, y), (0.0, 0.0))
        };
        (loss1 + loss2, mean_q)
    }

    /// Lines 15-17, every `policy_delay` iterations: one Adam step of the actor on
    /// `-mean Q1(s, pi(s)) + action_l2 mean(pi(s)^2)`, then the soft target updates
    /// `theta' <- tau theta + (1 - tau) theta'`. Returns the actor loss.
    fn actor_step_and_soft_updates(&mut self, batch: &Batch) -> f32 {
        let (od, ad, cw, n) = (self.obs_dim, self.action_dim, self.obs_dim + self.action_dim, batch.len);
        let cfg = &self.config;
        let (max_a, l2) = (cfg.max_action, cfg.action_l2);
        let (inv_n, l2_scale) = (1.0 / n as f32, 2.0 * l2 / (n * ad) as f32);
        let (actor, critic1) = (&self.actor, &self.critic1);
        let ((q0, sq0), (q1, sq1)) = on_row_halves(self.threads > 1, &mut self.scratch.halves, n, |h, rows| {
            let m = rows.len();
            grow(&mut h.g_actor, actor.num_params());
            if m == 0 {
                h.g_actor.fill(0.0);
                return (0.0, 0.0);
            }
            grow(&mut h.crit_in_actor, m * cw);
            grow(&mut h.g_crit_in, m * cw);
            grow(&mut h.g_q, m);
            grow(&mut h.g_u, m * ad);
            let obs = &batch.obs[rows.start * od..rows.end * od];
            let u = actor.forward(obs, m, &mut h.ws_actor);
            let mut sq = 0.0f64;
            for (row, (o, u)) in h.crit_in_actor.chunks_exact_mut(cw).zip(obs.chunks_exact(od).zip(u.chunks_exact(ad)))
            {
                row[..od].copy_from_slice(o);
                for (a, &u) in row[od..].iter_mut().zip(u) {
                    *a = u * max_a;
                    sq += (u as f64) * (u as f64);
                }
            }
            let q = critic1.forward(&h.crit_in_actor, m, &mut h.ws_c1_actor);
            let sum_q: f64 = q.iter().map(|&q| q as f64).sum();
            // Loss = -mean Q1: dLoss/dQ = -1/N; only the input gradient is needed.
            h.g_q.fill(-inv_n);
            critic1.backward(&mut h.ws_c1_actor, &h.crit_in_actor, &h.g_q, None, Some(&mut h.g_crit_in));
            // Chain rule through a = max_action * u, plus the action penalty l2 * mean(u^2).
            let u = h.ws_actor.activation(actor.sizes().len() - 2);
            for ((gu, &u), gin) in
                h.g_u.iter_mut().zip(u).zip(h.g_crit_in.chunks_exact(cw).flat_map(|r| r[od..].iter()))
            {
                *gu = gin * max_a + l2_scale * u;
            }
            actor.backward(&mut h.ws_actor, obs, &h.g_u, Some(&mut h.g_actor), None);
            (sum_q, sq)
        });
        let actor_loss = -(q0 + q1) / n as f64 + l2 as f64 * (sq0 + sq1) / (n * ad) as f64;

        // The actor's step and target, and the critics' targets, touch disjoint networks: two jobs
        // (`agent bench updates --threads 2`: 134.7 and 134.1 updates/s against 133.0 and 132.7 serial).
        let (tau, twin) = (cfg.tau, cfg.components().clipped_double_q);
        let (actor, actor_opt, actor_target) = (&mut self.actor, &mut self.actor_opt, &mut self.actor_target);
        let (critic1, critic1_target) = (&self.critic1, &mut self.critic1_target);
        let (critic2, critic2_target) = (&self.critic2, &mut self.critic2_target);
        let (h0, h1) = self.scratch.halves.split_at_mut(1);
        let (ga, gb) = (&mut h0[0].g_actor, &h1[0].g_actor);
        parallel::join(
            self.threads > 1,
            || {
                // Sum the halves' gradients (always both, in the same order: thread-count independent).
                for (a, &b) in ga.iter_mut().zip(gb.iter()) {
                    *a += b;
                }
                actor_opt.step(actor.parameters_mut(), ga);
                actor_target.soft_update_from(actor, tau);
            },
            || {
                critic1_target.soft_update_from(critic1, tau);
                if twin {
                    critic2_target.soft_update_from(critic2, tau);
                }
            },
        );
        actor_loss as f32
    }
}

/// The one way an update splits its work over two threads: `f` runs on the first and the second half of
/// a batch's `n` rows, each with its own scratch, side by side when `parallel`. The halves are the
/// same whatever the thread count, so the results are too.
fn on_row_halves<R: Send>(
    parallel: bool,
    halves: &mut [Half; 2],
    n: usize,
    f: impl Fn(&mut Half, std::ops::Range<usize>) -> R + Sync,
) -> (R, R) {
    let half = n.div_ceil(2);
    let (h0, h1) = halves.split_at_mut(1);
    parallel::join(parallel, || f(&mut h0[0], 0..half), || f(&mut h1[0], half..n))
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::{Algo, Batch, Td3, Td3Config, concat_rows};
    use crate::learn::nn::Mlp;
    use rand::RngExt;
    use rand::SeedableRng;
    use rand::rngs::StdRng;
    use rand_distr::StandardNormal;

    /// Tiny agent (obs 1, action 1, one hidden layer of 2) with hand-set target networks:
    /// pi_t(s) = tanh(0.5 |s|), Q1_t(s, a) = relu(s) + 2 relu(a) + 0.1, Q2_t = relu(s) + relu(-a) + 0.5.
    fn tiny(config: Td3Config) -> Td3 {
        let mut rng = StdRng::seed_from_u64(5);
        let mut agent = Td3::new(1, 1, Td3Config { hidden: vec![2], ..config }, &mut rng);
        let set = |net: &mut Mlp, vals: &[(&str, &[usize], &[f32])]| {
            for (n, s, v) in vals {
                net.load_parameter(n, s, v).unwrap();
            }
        };
        set(
            &mut agent.actor_target,
            &[
                ("l1.weight", &[2, 1], &[1.0, -1.0]),
                ("l1.bias", &[2], &[0.0, 0.0]),
                ("l2.weight", &[1, 2], &[0.5, 0.5]),
                ("l2.bias", &[1], &[0.0]),
            ],
        );
        set(
            &mut agent.critic1_target,
            &[
                ("l1.weight", &[2, 2], &[1.0, 0.0, 0.0, 1.0]),
                ("l1.bias", &[2], &[0.0, 0.0]),
                ("l2.weight", &[1, 2], &[1.0, 2.0]),
                ("l2.bias", &[1], &[0.1]),
            ],
        );
        set(
            &mut agent.critic2_target,
            &[
                ("l1.weight", &[2, 2], &[1.0, 0.0, 0.0, -1.0]),
                ("l1.bias", &[2], &[0.0, 0.0]),
                ("l2.weight", &[1, 2], &[1.0, 1.0]),
                ("l2.bias", &[1], &[0.5]),
            ],
        );
        agent
    }

    fn relu(x: f64) -> f64 {
        x.max(0.0)
    }
    fn q1_ref(s: f64, a: f64) -> f64 {
        relu(s) + 2.0 * relu(a) + 0.1
    }
    fn q2_ref(s: f64, a: f64) -> f64 {
        relu(s) + relu(-a) + 0.5
    }

    /// Five transitions (odd, so the two row halves differ in size).
    fn tiny_batch() -> Batch {
        Batch {
            obs: vec![0.0; 5],
            actions: vec![0.0; 5],
            rewards: vec![1.0, -1.0, 0.5, 3.0, 0.0],
            next_obs: vec![1.0, -2.0, 0.0, 1.0, -0.5],
            not_done: vec![1.0, 1.0, 1.0, 0.0, 1.0],
            len: 5,
        }
    }

    #[test]
    fn target_matches_hand_computed_values() {
        // max_action 2: a' = 2 tanh(0.5 |s'|). Rows: s' = 1 -> Q1 2.948, Q2 1.5 (min Q2);
        // s' = -2 -> Q1 3.146, Q2 0.5; s' = 0 -> Q1 0.1 (min Q1), Q2 0.5; terminal row -> r;
        // s' = -0.5 -> Q1 1.080, Q2 0.5.
        let cfg = Td3Config { policy_noise: 0.0, max_action: 2.0, ..Default::default() };
        let mut agent = tiny(cfg);
        let b = tiny_batch();
        agent.update(&b, &mut StdRng::seed_from_u64(1));
        let want = [1.0 + 0.99 * 1.5, -1.0 + 0.99 * 0.5, 0.5 + 0.99 * 0.1, 3.0, 0.99 * 0.5];
        for (y, w) in agent.scratch.y.iter().zip(want) {
            assert!((*y as f64 - w).abs() < 1e-5, "y {y} vs {w}");
        }
        // The same by the reference formulas, also checking Q1 is the min in row 2.
        let a = 2.0 * (0.5f64 * 0.0).tanh();
        assert!(q1_ref(0.0, a) < q2_ref(0.0, a));
    }

    #[test]
    fn clipped_targets_stay_in_the_return_range_of_minus_one_zero_rewards() {
        // discount 0.5: y is clipped to [-2, 0]. Unclipped, the rows are 1.75, -0.75, 0.55, -5 (a
        // terminal row with reward -5) and 0.25; clipped: 0, -0.75, 0, -2, 0.
        let cfg =
            Td3Config { policy_noise: 0.0, max_action: 2.0, discount: 0.5, clip_target: true, ..Default::default() };
        let mut agent = tiny(cfg);
        let mut b = tiny_batch();
        b.rewards[3] = -5.0;
        agent.update(&b, &mut StdRng::seed_from_u64(1));
        let want = [0.0, -1.0 + 0.5 * 0.5, 0.0, -2.0, 0.0];
        for (y, w) in agent.scratch.y.iter().zip(want) {
            assert!((*y as f64 - w).abs() < 1e-6, "y {y} vs {w}");
        }
    }

    #[test]
    fn target_noise_is_clipped() {
        // Huge policy noise: every sample is clipped to +-noise_clip * max_action = +-1, then the
        // noisy action is clipped to +-max_action = +-2.
        let cfg = Td3Config { policy_noise: 100.0, noise_clip: 0.5, max_action: 2.0, ..Default::default() };
        let mut agent = tiny(cfg);
        let b = tiny_batch();
        agent.update(&b, &mut StdRng::seed_from_u64(2));
        let noise = agent.scratch.noise.clone();
        assert!(noise.iter().all(|e| e.abs() <= 1.0));
        assert!(noise.iter().filter(|e| e.abs() == 1.0).count() >= 4, "{noise:?}");
        for i in 0..5 {
            let s = b.next_obs[i] as f64;
            let a = (2.0 * (0.5 * s.abs()).tanh() + noise[i] as f64).clamp(-2.0, 2.0);
            let want = b.rewards[i] as f64 + b.not_done[i] as f64 * 0.99 * q1_ref(s, a).min(q2_ref(s, a));
            let y = agent.scratch.y[i] as f64;
            assert!((y - want).abs() < 1e-5, "row {i}: y {y} vs {want}");
        }
    }

    #[test]
    fn ddpg_target_uses_critic1_only_without_noise() {
        let cfg = Td3Config { algo: Algo::Ddpg, max_action: 2.0, ..Default::default() };
        let mut agent = tiny(cfg);
        let (c2, c2t) = (agent.critic2.clone(), agent.critic2_target.clone());
        let mut b = tiny_batch();
        // Non-zero states, so that some hidden units of the random actor are active.
        b.obs = b.next_obs.clone();
        let mut rng = StdRng::seed_from_u64(3);
        agent.update(&b, &mut rng);
        for i in 0..5 {
            let s = b.next_obs[i] as f64;
            let a = 2.0 * (0.5 * s.abs()).tanh();
            let want = b.rewards[i] as f64 + b.not_done[i] as f64 * 0.99 * q1_ref(s, a);
            assert!((agent.scratch.y[i] as f64 - want).abs() < 1e-5);
        }
        // Policy delay 1: the actor steps on every update; critic 2 is never touched.
        let actor0 = agent.actor.clone();
        let stats = agent.update(&b, &mut rng);
        assert!(stats.actor_loss.is_some());
        assert_ne!(agent.actor, actor0);
        assert_eq!(agent.critic2, c2);
        assert_eq!(agent.critic2_target, c2t);
        assert_eq!(agent.networks().len(), 4);
    }

    fn random_batch(rng: &mut StdRng, n: usize, od: usize, ad: usize) -> Batch {
        let mut b = Batch::new(n, od, ad);
        for v in b.obs.iter_mut().chain(b.next_obs.iter_mut()) {
            *v = rng.sample::<f32, _>(StandardNormal);
        }
        for v in b.actions.iter_mut().chain(b.rewards.iter_mut()) {
            *v = rng.random_range(-1.0..1.0);
        }
        for v in &mut b.not_done {
            *v = if rng.random_range(0..10) == 0 { 0.0 } else { 1.0 };
        }
        b
    }

    fn small_config() -> Td3Config {
        Td3Config { hidden: vec![16, 16], ..Default::default() }
    }

    #[test]
    fn policy_delay_and_soft_update() {
        let mut rng = StdRng::seed_from_u64(4);
        let mut agent = Td3::new(3, 2, small_config(), &mut rng);
        let b = random_batch(&mut rng, 9, 3, 2);
        for it in 1..=4u64 {
            let (actor0, at0, c1t0, c2t0) = (
                agent.actor.clone(),
                agent.actor_target.clone(),
                agent.critic1_target.clone(),
                agent.critic2_target.clone(),
            );
            let (c1_0, c2_0) = (agent.critic1.clone(), agent.critic2.clone());
            let stats = agent.update(&b, &mut rng);
            assert_eq!(agent.total_it, it);
            assert_ne!(agent.critic1, c1_0, "critics step every update");
            assert_ne!(agent.critic2, c2_0);
            if it % 2 == 1 {
                assert!(stats.actor_loss.is_none());
                assert_eq!(agent.actor, actor0);
                assert_eq!(agent.actor_target, at0);
                assert_eq!(agent.critic1_target, c1t0);
                assert_eq!(agent.critic2_target, c2t0);
            } else {
                assert!(stats.actor_loss.is_some());
                assert_ne!(agent.actor, actor0);
                // target = tau * online + (1 - tau) * target, with the online nets after their step.
                let tau = 0.005f32;
                for (new, old, online) in [
                    (&agent.actor_target, &at0, &agent.actor),
                    (&agent.critic1_target, &c1t0, &agent.critic1),
                    (&agent.critic2_target, &c2t0, &agent.critic2),
                ] {
                    for ((n, o), p) in new.parameters().iter().zip(old.parameters()).zip(online.parameters()) {
                        assert_eq!(*n, tau * p + (1.0 - tau) * o);
                    }
                }
            }
        }
    }

    #[test]
    fn same_seed_same_weights_any_thread_count() {
        let run = |threads: usize| {
            let mut rng = StdRng::seed_from_u64(11);
            let mut agent = Td3::new(5, 2, small_config(), &mut rng);
            agent.set_threads(threads);
            let mut stats = Vec::new();
            for _ in 0..6 {
                let b = random_batch(&mut rng, 33, 5, 2);
                stats.push(agent.update(&b, &mut rng));
            }
            (agent.named_parameters().into_iter().map(|(n, _, v)| (n, v.to_vec())).collect::<Vec<_>>(), stats)
        };
        let a = run(1);
        assert_eq!(a, run(1));
        assert_eq!(a, run(2));
    }

    #[test]
    fn actor_loss_value_and_descent_with_action_l2() {
        // The actor loss is -mean Q1(s, pi(s)) + l2 * mean((pi(s) / max_action)^2), evaluated with
        // critic 1 after its step, and one small actor step must lower it (checks the chain rule
        // through the critic, the max_action scaling and the penalty's gradient).
        let mut rng = StdRng::seed_from_u64(15);
        let cfg = Td3Config { action_l2: 0.7, max_action: 1.5, actor_lr: 1e-4, ..small_config() };
        let mut agent = Td3::new(3, 2, cfg, &mut rng);
        let b = random_batch(&mut rng, 40, 3, 2);
        agent.update(&b, &mut rng);
        let actor0 = agent.actor.clone();
        let stats = agent.update(&b, &mut rng);
        let loss_of = |actor: &Mlp| -> f64 {
            let u = actor.predict(&b.obs, b.len);
            let a: Vec<f32> = u.iter().map(|u| u * 1.5).collect();
            let mut cin = vec![0.0; b.len * 5];
            concat_rows(&b.obs, 3, &a, 2, &mut cin);
            let q = agent.critic1.predict(&cin, b.len);
            -q.iter().map(|&q| q as f64).sum::<f64>() / b.len as f64
                + 0.7 * u.iter().map(|&u| (u as f64).powi(2)).sum::<f64>() / (b.len * 2) as f64
        };
        let before = loss_of(&actor0);
        assert!((stats.actor_loss.unwrap() as f64 - before).abs() < 1e-5, "{stats:?} vs {before}");
        let after = loss_of(&agent.actor);
        assert!(after < before, "actor step raised the loss: {before} -> {after}");
    }

    #[test]
    fn single_transition_batch() {
        // One row: the second half is empty and must contribute nothing.
        let mut rng = StdRng::seed_from_u64(14);
        let mut agent = Td3::new(3, 2, small_config(), &mut rng);
        let b = random_batch(&mut rng, 1, 3, 2);
        agent.update(&b, &mut rng);
        let stats = agent.update(&b, &mut rng);
        assert!(stats.actor_loss.is_some_and(f32::is_finite) && stats.critic_loss.is_finite());
    }

    #[test]
    fn named_parameters_round_trip() {
        let mut rng = StdRng::seed_from_u64(12);
        let a = Td3::new(4, 2, small_config(), &mut rng);
        let mut b = Td3::new(4, 2, small_config(), &mut rng);
        for (name, shape, vals) in a.named_parameters() {
            b.load_parameter(&name, &shape, vals).unwrap();
        }
        assert_eq!(a.actor, b.actor);
        assert_eq!(a.critic2_target, b.critic2_target);
        assert!(a.named_parameters().iter().any(|t| t.0 == "critic2_target.l3.weight" && t.1 == [1, 16]));
    }

    #[test]
    fn learns_a_contextual_bandit() {
        // One-step task: state s ~ U(-1, 1), reward -(a - 0.5 s)^2, episode ends (not_done 0),
        // so Q(s, a) = r and the optimal action is 0.5 s.
        let mut rng = StdRng::seed_from_u64(13);
        let cfg = Td3Config { hidden: vec![64, 64], actor_lr: 1e-3, critic_lr: 1e-3, ..Default::default() };
        let mut agent = Td3::new(1, 1, cfg, &mut rng);
        let mut b = Batch::new(64, 1, 1);
        for _ in 0..1500 {
            for i in 0..b.len {
                let s: f32 = rng.random_range(-1.0..1.0);
                let a: f32 = rng.random_range(-1.0..1.0);
                b.obs[i] = s;
                b.next_obs[i] = s;
                b.actions[i] = a;
                b.rewards[i] = -(a - 0.5 * s).powi(2);
                b.not_done[i] = 0.0;
            }
            agent.update(&b, &mut rng);
        }
        let grid: Vec<f32> = (0..11).map(|i| -1.0 + 0.2 * i as f32).collect();
        let acts = agent.act(&grid);
        for (s, a) in grid.iter().zip(&acts) {
            assert!((a - 0.5 * s).abs() < 0.1, "pi({s}) = {a}, want {}", 0.5 * s);
        }
    }
}
