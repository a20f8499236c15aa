//! TD3 + HER on the Fetch tasks: Algorithm 2 of the report with TD3 (Algorithm 1) as the off-policy
//! learner, on the report's schedule (section 2.2): epochs of `cycles_per_epoch` cycles of
//! `episodes_per_cycle` episodes, `updates_per_episode` optimisation steps per episode, random actions
//! for the first `random_steps` steps, and an evaluation of the deterministic policy after each epoch.
//!
//! Episodes are collected `envs` at a time in lockstep, so one forward pass computes every
//! environment's action and the physics of the environments runs on all threads.
//!
//! The trainer steps any [`HerEnv`]: rapier's Fetch tasks ([`FetchEnv`]), or another implementation of
//! Gymnasium-Robotics' goal-env interface (the Python package steps Gymnasium's envs through it).

use crate::check::expert::grasp_start;
use crate::config::TrainConfig;
use crate::error::{Error, Result};
use crate::io::checkpoint::{self, AgentState, Checkpoint};
use crate::io::run_dir::{Progress, RunDir, UpdateTotals, weights_finite};
use crate::learn::normalizer::Normalizer;
use crate::learn::td3::{Batch, Td3};
use crate::replay::{Episode, GOAL_DIM, GoalBatch, HerBuffer};
use crate::train::StopSignal;
use crate::train::parallel;
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use sim::fetch::ACTION_DIM;
use sim::{Env, FetchEnv, FetchTask, GoalEnv, GoalObservation, Named, TaskKind};
use std::time::Instant;

/// What the HER trainer asks of a goal task beyond [`GoalEnv`]: fixed-length episodes of
/// [`Env::max_episode_steps`] steps (none ends early), 3-D goals, [`ACTION_DIM`]-D actions, and the
/// task-specific extras below, each with the default of a task that has none.
pub trait HerEnv: GoalEnv + Send {
    /// Whether several of these environments may step at once on the trainer's threads (false for one
    /// that steps through Python, whose interpreter lock lets one thread in at a time).
    const STEPS_IN_PARALLEL: bool = true;

    /// Whether [`HerEnv::grasped_start`] gives a start (`--grasped-starts` needs one).
    const HAS_GRASPED_START: bool = false;

    /// Drives the episode just begun at `obs` to the object grasped and lifted, and restarts the
    /// episode's clock there; `None` where the task has no such start.
    fn grasped_start(&mut self, obs: &GoalObservation) -> Option<GoalObservation> {
        let _ = obs;
        None
    }

    /// How far the goal of the episode begun at `obs` lies above the object's resting height (m); 0 for
    /// a task without an object or without goals in the air. Evaluation reports success by it.
    fn goal_height(&self, obs: &GoalObservation) -> f32 {
        let _ = obs;
        0.0
    }

    /// The command that replays a blown-up training episode from its reset `seed` and its `actions`
    /// file, in the physics the run trained in; `None` where there is none.
    fn replay_command(&self, config: &TrainConfig, seed: u64, actions: &std::path::Path) -> Option<String> {
        let _ = (config, seed, actions);
        None
    }
}

impl HerEnv for FetchEnv {
    const HAS_GRASPED_START: bool = true;

    fn grasped_start(&mut self, obs: &GoalObservation) -> Option<GoalObservation> {
        Some(grasp_start(self, obs.clone()))
    }

    fn goal_height(&self, obs: &GoalObservation) -> f32 {
        if self.task().has_object { obs.desired_goal[2] - self.height_offset() } else { 0.0 }
    }

    fn replay_command(&self, config: &TrainConfig, seed: u64, actions: &std::path::Path) -> Option<String> {
        let physics = self.physics();
        Some(format!(
            "agent rollout --env {} --seed {seed} --physics {} --contacts {} --substeps {} --actions {} --out trace.csv",
            config.task,
            config.physics.name(),
            physics.contacts.name(),
            physics.substeps,
            actions.display()
        ))
    }
}

/// The trained policy: TD3's actor behind the observation and goal normalisers.
pub struct GoalAgent {
    /// Networks and optimisers.
    pub td3: Td3,
    /// Normaliser of observations.
    pub obs_norm: Normalizer,
    /// Normaliser of goals (fed relabelled goals too).
    pub goal_norm: Normalizer,
    obs_dim: usize,
}

impl GoalAgent {
    /// A fresh agent for a task's dimensions.
    pub fn new(config: &TrainConfig, obs_dim: usize, action_dim: usize, rng: &mut Xoshiro256PlusPlus) -> Self {
        let mut td3 = Td3::new(obs_dim + GOAL_DIM, action_dim, config.td3.clone(), rng);
        td3.set_threads(config.threads.min(2));
        GoalAgent {
            td3,
            obs_norm: Normalizer::new(obs_dim, config.norm_eps, config.norm_clip),
            goal_norm: Normalizer::new(GOAL_DIM, config.norm_eps, config.norm_clip),
            obs_dim,
        }
    }

    /// Network input rows `[norm(obs), norm(goal)]` for `n` observations and goals.
    pub fn inputs(&self, obs: &[f32], goals: &[f32], out: &mut Vec<f32>) {
        let (o, n) = (self.obs_dim, goals.len() / GOAL_DIM);
        out.resize(n * (o + GOAL_DIM), 0.0);
        for i in 0..n {
            let row = &mut out[i * (o + GOAL_DIM)..(i + 1) * (o + GOAL_DIM)];
            let (obs_part, goal_part) = row.split_at_mut(o);
            self.obs_norm.normalize_into(&obs[i * o..(i + 1) * o], obs_part);
            self.goal_norm.normalize_into(&goals[i * GOAL_DIM..(i + 1) * GOAL_DIM], goal_part);
        }
    }

    fn observation_inputs(&self, observations: &[GoalObservation]) -> Vec<f32> {
        let obs: Vec<f32> = observations.iter().flat_map(|o| o.observation.iter().copied()).collect();
        let goals: Vec<f32> = observations.iter().flat_map(|o| o.desired_goal).collect();
        let mut input = Vec::new();
        self.inputs(&obs, &goals, &mut input);
        input
    }

    /// Deterministic actions for a batch of goal observations.
    pub fn act(&self, observations: &[GoalObservation]) -> Vec<f32> {
        self.td3.act(&self.observation_inputs(observations))
    }

    /// [`GoalAgent::act`], and critic 1's value of each observation with that action.
    pub fn act_and_value(&self, observations: &[GoalObservation]) -> (Vec<f32>, Vec<f32>) {
        let input = self.observation_inputs(observations);
        let actions = self.td3.act(&input);
        let values = self.td3.value(&input, &actions);
        (actions, values)
    }

    /// The checkpoint view of this agent.
    pub fn state(&self) -> AgentState<'_> {
        AgentState { td3: &self.td3, normalizers: vec![("obs", &self.obs_norm), ("goal", &self.goal_norm)] }
    }

    /// The trained agent of a run folder (`config.json` and the `which` checkpoint), with its task. From
    /// an exported policy ([`checkpoint::POLICY_FILE`]) only the actor and normalisers are loaded: the
    /// agent acts as trained, its critics keep their initial weights.
    pub fn from_run_dir(run: &std::path::Path, which: Checkpoint) -> Result<(Self, TaskKind)> {
        Self::from_run(run, &crate::io::run_dir::read_config(run)?, which)
    }

    /// [`GoalAgent::from_run_dir`] with the run's `config.json` already read.
    pub fn from_run(run: &std::path::Path, config: &TrainConfig, which: Checkpoint) -> Result<(Self, TaskKind)> {
        let checkpoint = which.path_in(run)?;
        let kind =
            config.task.fetch().ok_or_else(|| Error::file(run, None, "is a half-cheetah run, not a goal task"))?;
        let probe = FetchEnv::new(kind);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
        let mut agent = GoalAgent::new(config, probe.observation_dim(), probe.action_dim(), &mut rng);
        agent.load(&checkpoint)?;
        Ok((agent, kind))
    }

    /// Loads a checkpoint written by [`GoalAgent::state`].
    pub fn load(&mut self, path: &std::path::Path) -> Result<checkpoint::Metadata> {
        checkpoint::load(path, &mut self.td3, &mut [("obs", &mut self.obs_norm), ("goal", &mut self.goal_norm)])
    }
}

/// Evaluation seeds are disjoint from training seeds and the same every epoch, so epochs compare.
const EVAL_SEED_BASE: u64 = 1 << 40;

/// One environment of the rollout, with its own generator for exploration.
struct Worker<E> {
    env: E,
    rng: Xoshiro256PlusPlus,
    obs: GoalObservation,
    episode: Episode,
    /// This episode's reset seed, and whether it began from a grasped start.
    seed: u64,
    grasped: bool,
    /// The step (from 0) at which the physics blew up, if it did.
    blown_up_at: Option<usize>,
}

/// A training episode whose physics blew up, dropped from the replay buffer and kept as the actions that
/// lead there: `agent rollout --seed SEED --actions FILE` replays it open-loop from the same reset.
#[derive(Debug, Clone, PartialEq)]
pub struct BlownUpEpisode {
    /// The episode's index in the run.
    pub index: u64,
    /// Its reset seed.
    pub seed: u64,
    /// Whether it began from a grasped start (driven there first, so the reset alone does not reach it).
    pub grasped: bool,
    /// Its actions up to and including the step that blew up, `ACTION_DIM` per step.
    pub actions: Vec<f32>,
}

impl BlownUpEpisode {
    /// Writes the actions as an `agent rollout --actions` file (`a0..a3`, one row per step) into `dir`,
    /// named by the episode's index; returns its path.
    pub fn write_actions(&self, dir: &std::path::Path) -> Result<std::path::PathBuf> {
        std::fs::create_dir_all(dir).map_err(|e| Error::file(dir, None, format!("cannot create folder: {e}")))?;
        let path = dir.join(format!("episode-{}.csv", self.index));
        crate::io::csv::write_actions(&path, &self.actions, ACTION_DIM)?;
        Ok(path)
    }
}

/// How one evaluation episode ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvalEpisode {
    /// Whether the last step was within the success radius.
    pub success: bool,
    /// Sum of the episode's rewards.
    pub episode_return: f64,
    /// How far the goal is above the table's resting height for the object (m); 0 for goals on the table.
    pub goal_height: f32,
    /// Critic 1's value of the first state and action: the return it expects, from 0 (success at once) to
    /// about `-1/(1-gamma)` (never).
    pub start_value: f32,
}

/// The episodes of one evaluation.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Evaluation {
    /// One entry per episode, in seed order.
    pub episodes: Vec<EvalEpisode>,
}

/// Success over the evaluation episodes whose goal height falls in one band.
#[derive(Debug, Clone, PartialEq)]
pub struct HeightBand {
    /// Lowest goal height of the band (m), inclusive.
    pub from: f32,
    /// Highest goal height of the band (m), exclusive.
    pub to: f32,
    /// Episodes in the band.
    pub episodes: usize,
    /// Their success rate (0 when the band is empty).
    pub success_rate: f64,
    /// Mean of their [`EvalEpisode::start_value`] (0 when the band is empty).
    pub mean_start_value: f64,
}

impl Evaluation {
    /// Fraction of episodes that ended in success.
    pub fn success_rate(&self) -> f64 {
        self.episodes.iter().filter(|e| e.success).count() as f64 / self.episodes.len().max(1) as f64
    }

    /// Mean of the episode returns.
    pub fn mean_return(&self) -> f64 {
        self.episodes.iter().map(|e| e.episode_return).sum::<f64>() / self.episodes.len().max(1) as f64
    }

    /// Success by goal height, one band per pair of consecutive `edges` (ascending): where in the air a
    /// pick-and-place policy starts to miss, which one success rate hides.
    pub fn by_goal_height(&self, edges: &[f32]) -> Vec<HeightBand> {
        edges
            .windows(2)
            .map(|band| {
                let inside: Vec<&EvalEpisode> =
                    self.episodes.iter().filter(|e| e.goal_height >= band[0] && e.goal_height < band[1]).collect();
                let successes = inside.iter().filter(|e| e.success).count() as f64;
                let values: f64 = inside.iter().map(|e| e.start_value as f64).sum();
                let mean = |total: f64| if inside.is_empty() { 0.0 } else { total / inside.len() as f64 };
                HeightBand {
                    from: band[0],
                    to: band[1],
                    episodes: inside.len(),
                    success_rate: mean(successes),
                    mean_start_value: mean(values),
                }
            })
            .collect()
    }
}

/// Evaluates `agent` over `episodes` episodes (seeds `seed_base + i`, each in a fresh environment from
/// `make_env`) with the deterministic policy. Success is counted at the last step, as gymnasium-robotics
/// evaluations do.
pub fn evaluate<E: HerEnv>(
    agent: &GoalAgent,
    make_env: &dyn Fn() -> E,
    episodes: usize,
    threads: usize,
    seed_base: u64,
) -> Evaluation {
    let mut envs: Vec<(E, GoalObservation, EvalEpisode)> = (0..episodes)
        .map(|i| {
            let mut env = make_env();
            let obs = env.reset(Some(seed_base + i as u64));
            let goal_height = env.goal_height(&obs);
            (env, obs, EvalEpisode { success: false, episode_return: 0.0, goal_height, start_value: 0.0 })
        })
        .collect();
    let horizon = envs[0].0.max_episode_steps();
    for t in 0..horizon {
        let observations: Vec<GoalObservation> = envs.iter().map(|e| e.1.clone()).collect();
        let actions = if t == 0 {
            let (actions, values) = agent.act_and_value(&observations);
            envs.iter_mut().zip(values).for_each(|(e, value)| e.2.start_value = value);
            actions
        } else {
            agent.act(&observations)
        };
        parallel::for_each_mut(&mut envs, threads > 1 && E::STEPS_IN_PARALLEL, |i, (env, obs, outcome)| {
            let step = env.step(&actions[i * ACTION_DIM..(i + 1) * ACTION_DIM]);
            outcome.episode_return += step.reward as f64;
            outcome.success = step.info.is_success;
            *obs = step.observation;
        });
    }
    Evaluation { episodes: envs.into_iter().map(|e| e.2).collect() }
}

/// Where a run's wall time goes, accumulated over the run (`agent` prints it at the end).
#[derive(Debug, Clone, Default)]
pub struct Profile {
    /// Stepping the environments (rapier), resets included.
    pub physics: f64,
    /// The actor's forward pass for exploration actions.
    pub policy: f64,
    /// Storing episodes and feeding the normalisers.
    pub storage: f64,
    /// Drawing and relabelling mini-batches.
    pub sampling: f64,
    /// Normalising mini-batches into network inputs.
    pub normalisation: f64,
    /// TD3 updates: forward, backward, Adam, target updates.
    pub updates: f64,
    /// End-of-epoch evaluation.
    pub evaluation: f64,
    /// Checkpoint and progress writes.
    pub checkpoint: f64,
}

impl Profile {
    /// One line of percentages.
    pub fn summary(&self) -> String {
        let parts = [
            ("physics", self.physics),
            ("policy_forward", self.policy),
            ("episode_storage", self.storage),
            ("replay_sampling", self.sampling),
            ("normalisation", self.normalisation),
            ("td3_updates", self.updates),
            ("evaluation", self.evaluation),
            ("checkpoint", self.checkpoint),
        ];
        let total: f64 = parts.iter().map(|p| p.1).sum::<f64>().max(1e-9);
        let shares: Vec<String> = parts.iter().map(|(n, t)| format!("{n} {:.1}%", 100.0 * t / total)).collect();
        format!("profile ({total:.1} s): {}", shares.join(", "))
    }
}

fn timed<T>(slot: &mut f64, f: impl FnOnce() -> T) -> T {
    let start = Instant::now();
    let out = f();
    *slot += start.elapsed().as_secs_f64();
    out
}

/// Makes the environments of a run: one per worker, and one per evaluation episode.
pub type MakeEnv<E> = std::sync::Arc<dyn Fn() -> E + Send + Sync>;

/// Mutable state of a training run: everything a checkpoint restores. It trains on rapier's Fetch tasks
/// unless made [`HerTrainer::with_env`].
pub struct HerTrainer<E: HerEnv = FetchEnv> {
    config: TrainConfig,
    make_env: MakeEnv<E>,
    agent: GoalAgent,
    buffer: HerBuffer,
    workers: Vec<Worker<E>>,
    /// Replay sampling, update noise and normaliser relabelling.
    rng: Xoshiro256PlusPlus,
    env_steps: u64,
    episodes: u64,
    updates: u64,
    epoch: usize,
    /// Position inside the unfinished epoch: collections done, their update totals and unstable
    /// episodes (non-zero only between a Ctrl-C checkpoint and the end of that epoch).
    epoch_collects: usize,
    epoch_totals: UpdateTotals,
    epoch_unstable: usize,
    /// Wall time of the run when its checkpoint was written (resumed runs continue the clock).
    wall_at_checkpoint: Option<f64>,
    /// The epoch whose evaluation scored highest so far, kept in `best.safetensors`.
    best: Option<checkpoint::BestScore>,
    /// The last collection's blown-up episodes, not yet reported.
    blown_up: Vec<BlownUpEpisode>,
    profile: Profile,
}

/// Folder of a run folder that holds its blown-up episodes' actions ([`BlownUpEpisode`]).
pub const BLOWN_UP_DIR: &str = "blown-up";

/// The reset seed of training episode `index` of a run (SplitMix64 of both, so nearby seeds and indices
/// give unrelated episodes).
fn episode_seed(seed: u64, index: u64) -> u64 {
    let mut z = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(index).wrapping_add(0x632B_E59B_D9B4_E019);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// What the HER trainer answers a config of the half-cheetah.
fn not_a_goal_task() -> Error {
    Error("the HER trainer trains the goal tasks, not half-cheetah".into())
}

impl HerTrainer<FetchEnv> {
    /// A fresh run on the config's Fetch task, in the config's physics.
    pub fn new(config: TrainConfig) -> Result<Self> {
        let kind = config.task.fetch().ok_or_else(not_a_goal_task)?;
        let physics = config.fetch_physics();
        Self::with_env(
            config,
            std::sync::Arc::new(move || FetchEnv::with_physics(FetchTask::new(kind), physics.clone())),
        )
    }
}

impl<E: HerEnv> HerTrainer<E> {
    /// A fresh run on the environments of `make_env` (the config's task gives the settings only).
    pub fn with_env(config: TrainConfig, make_env: MakeEnv<E>) -> Result<Self> {
        if !config.task.has_goals() {
            return Err(not_a_goal_task());
        }
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(config.seed);
        let probe = make_env();
        let (obs_dim, action_dim, horizon) = (probe.observation_dim(), probe.action_dim(), probe.max_episode_steps());
        if action_dim != ACTION_DIM {
            let message =
                format!("the HER trainer acts in {ACTION_DIM}-D actions; this environment's are {action_dim}-D");
            return Err(Error(message));
        }
        if config.grasped_starts > 0.0 && !E::HAS_GRASPED_START {
            return Err(Error("--grasped-starts needs a task with grasped starts; this environment has none".into()));
        }
        let agent = GoalAgent::new(&config, obs_dim, action_dim, &mut rng);
        let workers = (0..config.envs)
            .map(|i| {
                let mut env = make_env();
                let obs = env.reset(Some(episode_seed(config.seed, i as u64)));
                Worker {
                    env,
                    rng: Xoshiro256PlusPlus::seed_from_u64(0),
                    obs,
                    episode: Episode::default(),
                    seed: 0,
                    grasped: false,
                    blown_up_at: None,
                }
            })
            .collect();
        Ok(HerTrainer {
            buffer: HerBuffer::new(obs_dim, action_dim, horizon, config.buffer_size),
            make_env,
            agent,
            workers,
            rng,
            env_steps: 0,
            episodes: 0,
            updates: 0,
            epoch: 0,
            epoch_collects: 0,
            epoch_totals: UpdateTotals::default(),
            epoch_unstable: 0,
            wall_at_checkpoint: None,
            best: None,
            blown_up: Vec::new(),
            profile: Profile::default(),
            config,
        })
    }

    /// The agent being trained.
    pub fn agent(&self) -> &GoalAgent {
        &self.agent
    }

    /// Collects one episode in every worker; returns how many episodes were unstable (dropped).
    fn collect(&mut self) -> usize {
        let random = self.env_steps < self.config.random_steps as u64;
        let noise = self.config.td3.exploration_noise * self.config.td3.max_action;
        let max_action = self.config.td3.max_action;
        let random_prob = self.config.td3.random_action_prob;
        let horizon = self.workers[0].env.max_episode_steps();
        let physics_start = Instant::now();
        let (run_seed, first_episode, grasped_starts) = (self.config.seed, self.episodes, self.config.grasped_starts);
        let in_parallel = self.config.threads > 1 && E::STEPS_IN_PARALLEL;
        parallel::for_each_mut(&mut self.workers, in_parallel, |i, w| {
            // Each episode's start and exploration come from its index alone, so a resumed run
            // continues exactly and the thread count does not matter.
            let seed = episode_seed(run_seed, first_episode + i as u64);
            w.obs = w.env.reset(Some(seed));
            w.rng = Xoshiro256PlusPlus::seed_from_u64(seed ^ 0x9E37_79B9_7F4A_7C15);
            w.seed = seed;
            // Drawn only when the option is on, so runs without it keep their exploration streams.
            w.grasped = grasped_starts > 0.0 && w.rng.random::<f32>() < grasped_starts;
            if w.grasped {
                // HAS_GRASPED_START was checked when the run was made.
                w.obs = w.env.grasped_start(&w.obs).unwrap_or_else(|| w.obs.clone());
            }
            w.episode.clear();
            w.blown_up_at = None;
            w.episode.obs.extend_from_slice(&w.obs.observation);
            w.episode.achieved.extend_from_slice(&w.obs.achieved_goal);
        });
        let mut policy_time = 0.0;
        for t in 0..horizon {
            let means = if random {
                Vec::new()
            } else {
                let observations: Vec<GoalObservation> = self.workers.iter().map(|w| w.obs.clone()).collect();
                timed(&mut policy_time, || self.agent.act(&observations))
            };
            parallel::for_each_mut(&mut self.workers, in_parallel, |i, w| {
                // Algorithm 1 line 6 (a = clip(pi(s) + N(0, sigma))), or with probability
                // `random_action_prob` a uniform action, as baselines' HER explores.
                let uniform = random || (random_prob > 0.0 && w.rng.random::<f32>() < random_prob);
                let action: [f32; ACTION_DIM] = std::array::from_fn(|j| {
                    if uniform {
                        w.rng.random_range(-max_action..max_action)
                    } else {
                        let n: f32 = w.rng.sample(StandardNormal);
                        (means[i * ACTION_DIM + j] + noise * n).clamp(-max_action, max_action)
                    }
                });
                let step = w.env.step(&action);
                if step.info.unstable && w.blown_up_at.is_none() {
                    w.blown_up_at = Some(t);
                }
                w.episode.goals.extend_from_slice(&w.obs.desired_goal);
                w.episode.actions.extend_from_slice(&action);
                w.episode.obs.extend_from_slice(&step.observation.observation);
                w.episode.achieved.extend_from_slice(&step.observation.achieved_goal);
                w.obs = step.observation;
            });
        }
        self.env_steps += (horizon * self.workers.len()) as u64;
        self.episodes += self.workers.len() as u64;
        self.profile.policy += policy_time;
        self.profile.physics += physics_start.elapsed().as_secs_f64() - policy_time;
        let storage_start = Instant::now();
        let mut unstable = 0;
        let mut relabelled = GoalBatch::default();
        for (i, w) in self.workers.iter_mut().enumerate() {
            if let Some(t) = w.blown_up_at {
                // A physics blow-up never enters the replay buffer; its actions are kept to replay it.
                unstable += 1;
                self.blown_up.push(BlownUpEpisode {
                    index: first_episode + i as u64,
                    seed: w.seed,
                    grasped: w.grasped,
                    actions: w.episode.actions[..(t + 1) * ACTION_DIM].to_vec(),
                });
            } else {
                self.buffer.store(&w.episode);
                self.buffer.sample_latest(self.config.her_k, &w.env, &mut self.rng, &mut relabelled);
                self.agent.obs_norm.update(&relabelled.obs);
                self.agent.goal_norm.update(&relabelled.goals);
            }
        }
        self.agent.obs_norm.recompute();
        self.agent.goal_norm.recompute();
        self.buffer.refresh_priorities(self.config.rarity_priority);
        self.profile.storage += storage_start.elapsed().as_secs_f64();
        unstable
    }

    /// Writes a blown-up episode's actions into the run folder; returns the line that says how to replay it.
    fn report_blown_up(&self, run: &RunDir, episode: &BlownUpEpisode) -> Result<String> {
        let path = episode.write_actions(&run.path().join(BLOWN_UP_DIR))?;
        let (index, steps, seed) = (episode.index, episode.actions.len() / ACTION_DIM, episode.seed);
        let replay = match self.workers[0].env.replay_command(&self.config, seed, &path) {
            Some(command) => format!("replay it with `{command}`"),
            None => format!("its actions from the reset with seed {seed} are in {}", path.display()),
        };
        let mut line = format!("episode {index} blew up in step {steps} and was dropped; {replay}");
        if episode.grasped {
            line.push_str(" (it began from a grasped start, which the reset alone does not reach)");
        }
        Ok(line)
    }

    /// Runs `n` optimisation steps.
    fn optimise(&mut self, n: usize, sample: &mut GoalBatch, batch: &mut Batch, inputs: &mut Vec<f32>) -> UpdateTotals {
        let mut totals = UpdateTotals::default();
        if self.buffer.episodes() == 0 {
            return totals;
        }
        let input_dim = self.agent.obs_dim + GOAL_DIM;
        let profile = &mut self.profile;
        for _ in 0..n {
            timed(&mut profile.sampling, || {
                self.buffer.sample(
                    self.config.batch_size,
                    self.config.her_k,
                    &self.workers[0].env,
                    &mut self.rng,
                    sample,
                )
            });
            timed(&mut profile.normalisation, || {
                batch.resize(self.config.batch_size, input_dim, ACTION_DIM);
                self.agent.inputs(&sample.obs, &sample.goals, inputs);
                batch.obs.copy_from_slice(inputs);
                self.agent.inputs(&sample.next_obs, &sample.goals, inputs);
                batch.next_obs.copy_from_slice(inputs);
                batch.actions.copy_from_slice(&sample.actions);
                batch.rewards.copy_from_slice(&sample.rewards);
                // Fetch episodes end only by the time limit: always bootstrap.
                batch.not_done.fill(1.0);
            });
            let stats = timed(&mut profile.updates, || self.agent.td3.update(batch, &mut self.rng));
            totals.add(&stats);
            self.updates += 1;
        }
        totals
    }

    fn metadata(&self, wall: f64) -> checkpoint::Metadata {
        let mut m = checkpoint::run_metadata(&self.config, self.counters(), &self.rng);
        m.insert("epoch_collects".into(), self.epoch_collects.to_string());
        m.insert("epoch_unstable".into(), self.epoch_unstable.to_string());
        m.insert("epoch_totals".into(), serde_json::to_string(&self.epoch_totals).expect("totals serialise"));
        m.insert("wall_s".into(), format!("{wall:?}"));
        checkpoint::BestScore::record(self.best, &mut m);
        m
    }

    /// Writes the replay buffer (with `save_buffer`) and then the checkpoint.
    fn save(&mut self, run: &RunDir, wall: f64) -> Result<()> {
        let checkpoint_start = Instant::now();
        let buffer = self.config.save_buffer.then_some(&self.buffer);
        checkpoint::save_run(run.path(), &self.agent.state(), self.metadata(wall), buffer)?;
        self.profile.checkpoint += checkpoint_start.elapsed().as_secs_f64();
        Ok(())
    }

    /// Ctrl-C: checkpoints the unfinished epoch where it stands, so `--resume` continues from this
    /// cycle, unless the weights went non-finite (then the last good checkpoint stays).
    fn save_interrupted(&mut self, run: &RunDir, progress: &Progress, wall: f64) -> Result<()> {
        if !(self.epoch_totals.finite() && weights_finite(&self.agent.td3)) {
            progress.message("interrupted with non-finite weights: the last good checkpoint is kept");
            return Ok(());
        }
        self.save(run, wall)?;
        progress.message(&format!(
            "interrupted: checkpoint saved in epoch {} after {} of {} cycles; --resume {} continues from there",
            self.epoch + 1,
            self.epoch_collects / self.collects_per_cycle(),
            self.config.cycles_per_epoch,
            run.path().display()
        ));
        Ok(())
    }

    /// Lockstep collections of `envs` episodes that make up one cycle of `episodes_per_cycle`.
    fn collects_per_cycle(&self) -> usize {
        self.config.episodes_per_cycle.div_ceil(self.workers.len())
    }

    /// Trains from the current position to `config.epochs`, logging to `run` after each epoch.
    pub fn train(&mut self, run: &RunDir, progress: &mut Progress, stop: &StopSignal) -> Result<()> {
        let mut sample = GoalBatch::default();
        let mut batch = Batch::new(self.config.batch_size, self.agent.obs_dim + GOAL_DIM, ACTION_DIM);
        let mut inputs = Vec::new();
        let started = Instant::now();
        let wall_before = self.wall_at_checkpoint.unwrap_or(run.elapsed_before());
        let wall_now = || wall_before + started.elapsed().as_secs_f64();
        let collects_per_cycle = self.collects_per_cycle();
        let collects_per_epoch = self.config.cycles_per_epoch * collects_per_cycle;
        let updates = self.config.updates_per_episode * self.workers.len();
        while self.epoch < self.config.epochs {
            while self.epoch_collects < collects_per_epoch {
                self.epoch_unstable += self.collect();
                for episode in std::mem::take(&mut self.blown_up) {
                    progress.message(&self.report_blown_up(run, &episode)?);
                }
                let totals = self.optimise(updates, &mut sample, &mut batch, &mut inputs);
                self.epoch_totals.merge(&totals);
                self.epoch_collects += 1;
                if self.epoch_collects.is_multiple_of(collects_per_cycle) {
                    progress.tick(self.epoch, self.epoch_collects / collects_per_cycle);
                }
                if stop.is_stopped() {
                    return self.save_interrupted(run, progress, wall_now());
                }
            }
            let evaluation = timed(&mut self.profile.evaluation, || {
                let (threads, episodes) = (self.config.threads, self.config.eval_episodes);
                evaluate(&self.agent, &*self.make_env, episodes, threads, EVAL_SEED_BASE)
            });
            let (success, mean_return) = (evaluation.success_rate(), evaluation.mean_return());
            self.epoch += 1;
            let wall = wall_now();
            let totals = std::mem::take(&mut self.epoch_totals);
            let unstable = std::mem::take(&mut self.epoch_unstable);
            self.epoch_collects = 0;
            let row = totals.progress_row(self.epoch, self.env_steps, self.updates, success, mean_return, wall);
            if !(totals.finite() && weights_finite(&self.agent.td3)) {
                return Err(Error(format!(
                    "training diverged in epoch {} (non-finite loss or weights); the checkpoint of epoch {} is kept",
                    self.epoch,
                    self.epoch - 1
                )));
            }
            if checkpoint::BestScore::replaced_by(self.best, success) {
                self.best = Some(checkpoint::BestScore { epoch: self.epoch, score: success });
                // Written before the checkpoint that names it, so that one never points past it.
                let (best, metadata) = (run.path().join(checkpoint::BEST_FILE), self.metadata(wall));
                timed(&mut self.profile.checkpoint, || checkpoint::save(&best, &self.agent.state(), metadata))?;
            }
            self.save(run, wall)?;
            run.append_progress(&row)?;
            progress.epoch_done(self.epoch, self.config.epochs, success, mean_return, self.env_steps, wall, unstable);
            if self.config.stop_at_success.is_some_and(|target| success >= target) {
                progress.message(&format!(
                    "reached success_rate {success:.3} at epoch {}: wall_s {wall:.1} env_steps {} updates {}",
                    self.epoch, self.env_steps, self.updates
                ));
                break;
            }
        }
        Ok(())
    }

    /// Restores a run from its checkpoint (weights, optimisers, normalisers, counters, generator) and,
    /// with `save_buffer`, its replay buffer; otherwise the buffer starts empty.
    pub fn restore(&mut self, path: &std::path::Path) -> Result<()> {
        let metadata = self.agent.load(path)?;
        let (counters, rng) = checkpoint::read_run_metadata(path, &metadata)?;
        let checkpoint::RunCounters { epoch, env_steps, episodes, updates } = counters;
        (self.epoch, self.env_steps, self.episodes, self.updates, self.rng) =
            (epoch, env_steps, episodes, updates, rng);
        // Checkpoints of an epoch's end carry a zero position; those before this key existed too.
        if metadata.contains_key("epoch_collects") {
            self.epoch_collects = checkpoint::meta(path, &metadata, "epoch_collects")?;
            self.epoch_unstable = checkpoint::meta(path, &metadata, "epoch_unstable")?;
            let totals = metadata.get("epoch_totals").map(String::as_str).unwrap_or("");
            self.epoch_totals = serde_json::from_str(totals)
                .map_err(|_| Error::file(path, None, "checkpoint has a malformed 'epoch_totals'"))?;
            self.wall_at_checkpoint = Some(checkpoint::meta(path, &metadata, "wall_s")?);
            if self.epoch_collects > self.config.cycles_per_epoch * self.collects_per_cycle() {
                return Err(Error::file(path, None, "checkpoint's position lies past the end of its epoch"));
            }
        }
        self.best = checkpoint::BestScore::read(path, &metadata)?;
        let buffer = path.with_file_name(checkpoint::BUFFER_FILE);
        if self.config.save_buffer && buffer.exists() {
            checkpoint::load_buffer(&buffer, &mut self.buffer)?;
        }
        Ok(())
    }

    /// Where the wall time went so far.
    pub fn profile(&self) -> &Profile {
        &self.profile
    }

    /// Epochs completed.
    pub fn epoch(&self) -> usize {
        self.epoch
    }

    fn counters(&self) -> checkpoint::RunCounters {
        checkpoint::RunCounters {
            epoch: self.epoch,
            env_steps: self.env_steps,
            episodes: self.episodes,
            updates: self.updates,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{BLOWN_UP_DIR, BlownUpEpisode, EvalEpisode, Evaluation, HerTrainer, episode_seed};
    use crate::config::TrainConfig;
    use crate::io::run_dir::RunDir;
    use sim::fetch::ACTION_DIM;
    use sim::{Env, FetchEnv, FetchTask, TaskKind};

    #[test]
    fn a_blown_up_episode_is_kept_as_the_rollout_that_replays_it() {
        let dir = std::env::temp_dir().join(format!("agent-blown-up-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut config = TrainConfig::for_task(crate::Task::Slide);
        config.envs = 1;
        let trainer = HerTrainer::new(config.clone()).unwrap();
        let run = RunDir::create(&dir.join("run"), &config).unwrap();
        let actions: Vec<f32> = (0..3 * ACTION_DIM).map(|i| (i as f32 * 0.737).sin()).collect();
        let episode = BlownUpEpisode { index: 12, seed: episode_seed(0, 12), grasped: false, actions: actions.clone() };
        let line = trainer.report_blown_up(&run, &episode).unwrap();
        let file = dir.join("run").join(BLOWN_UP_DIR).join("episode-12.csv");
        assert_eq!(crate::io::csv::read_actions(&file, ACTION_DIM).unwrap().concat(), actions, "bit for bit");
        // The printed command replays it in the run's physics: the same states as the training env.
        let trace = dir.join("trace.csv");
        let command = line.split('`').nth(1).unwrap().replace("trace.csv", trace.to_str().unwrap());
        crate::cli::run(command.split_whitespace()).unwrap();
        let table = crate::io::csv::Table::read(&trace, false).unwrap();
        let mut env = FetchEnv::with_physics(FetchTask::new(TaskKind::Slide), config.fetch_physics());
        env.reset(Some(episode.seed));
        for (row, action) in table.rows[1..].iter().zip(actions.chunks_exact(ACTION_DIM)) {
            let obs = env.step(action).observation.observation;
            let first = table.column_index("obs_0").unwrap();
            let replayed: Vec<f32> = row[first..first + obs.len()].iter().map(|&x| x as f32).collect();
            assert_eq!(replayed, obs);
        }
        assert_eq!(table.rows.len(), 4, "the reset and three steps");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    fn episode(success: bool, goal_height: f32) -> EvalEpisode {
        let value = if success { -8.0 } else { -48.0 };
        EvalEpisode { success, episode_return: if success { -10.0 } else { -50.0 }, goal_height, start_value: value }
    }

    #[test]
    fn evaluation_splits_success_by_goal_height() {
        let evaluation = Evaluation {
            episodes: vec![
                episode(true, 0.0),
                episode(true, 0.0),
                episode(false, 0.0),
                episode(true, 0.05),
                episode(false, 0.40),
                episode(false, 0.44),
            ],
        };
        assert!((evaluation.success_rate() - 0.5).abs() < 1e-12);
        assert!((evaluation.mean_return() - (-30.0)).abs() < 1e-12);
        let bands = evaluation.by_goal_height(&[0.0, 0.001, 0.15, 0.30, 0.4501]);
        let summary: Vec<(usize, f64)> = bands.iter().map(|b| (b.episodes, b.success_rate)).collect();
        assert_eq!(summary, vec![(3, 2.0 / 3.0), (1, 1.0), (0, 0.0), (2, 0.0)]);
        let values: Vec<f64> = bands.iter().map(|b| b.mean_start_value).collect();
        assert_eq!(values, vec![(-8.0 - 8.0 - 48.0) / 3.0, -8.0, 0.0, -48.0]);
        assert_eq!((bands[3].from, bands[3].to), (0.30, 0.4501));
    }
}
