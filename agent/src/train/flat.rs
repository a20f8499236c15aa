//! TD3 alone on tasks without goals (the half-cheetah), on the TD3 authors' protocol that the report's
//! section 2.1 follows: `random_steps` uniformly random steps, then one update per environment step,
//! and every `eval_every` steps an evaluation of the deterministic policy over `eval_episodes` episodes.
//! Observations are fed raw, as in sfujim/TD3.

use crate::config::TrainConfig;
use crate::error::{Error, Result};
use crate::io::checkpoint::{self, AgentState, BestScore, Checkpoint};
use crate::io::run_dir::{Progress, RunDir, UpdateTotals, weights_finite};
use crate::learn::td3::{Batch, Td3};
use crate::replay::TransitionBuffer;
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use sim::Env;
use std::time::Instant;

/// Evaluation episodes use seeds from here on, disjoint from training.
const EVAL_SEED_BASE: u64 = 1 << 40;

/// The trained TD3 agent of a half-cheetah run folder (`config.json` and the `which` checkpoint; from an
/// exported policy, the actor alone, the critics at their initial weights).
pub fn policy_from_run_dir(run: &std::path::Path, which: Checkpoint) -> Result<Td3> {
    policy_from_run(run, &crate::io::run_dir::read_config(run)?, which)
}

/// [`policy_from_run_dir`] with the run's `config.json` already read.
pub fn policy_from_run(run: &std::path::Path, config: &TrainConfig, which: Checkpoint) -> Result<Td3> {
    let checkpoint = which.path_in(run)?;
    let env = sim::HalfCheetahEnv::new();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
    let mut td3 = Td3::new(env.observation_dim(), env.action_dim(), config.td3.clone(), &mut rng);
    checkpoint::load(&checkpoint, &mut td3, &mut [])?;
    Ok(td3)
}

/// Mean return of the deterministic policy over `episodes` episodes.
pub fn evaluate<E: Env<Observation = Vec<f32>>>(
    td3: &Td3,
    make_env: &impl Fn() -> E,
    episodes: usize,
    seed_base: u64,
) -> f64 {
    let mut total = 0.0;
    for i in 0..episodes {
        let mut env = make_env();
        let mut obs = env.reset(Some(seed_base + i as u64));
        for _ in 0..env.max_episode_steps() {
            let action = td3.act(&obs);
            let step = env.step(&action);
            total += step.reward as f64;
            obs = step.observation;
            if step.terminated {
                break;
            }
        }
    }
    total / episodes as f64
}

/// A TD3 run on a flat-observation task.
pub struct FlatTrainer<E: Env<Observation = Vec<f32>>, F: Fn() -> E> {
    config: TrainConfig,
    make_env: F,
    env: E,
    td3: Td3,
    buffer: TransitionBuffer,
    rng: Xoshiro256PlusPlus,
    obs: Vec<f32>,
    episode_steps: usize,
    episodes: u64,
    env_steps: u64,
    updates: u64,
    evaluations: usize,
    /// Wall time of the run when its checkpoint was written (resumed runs continue the clock).
    wall_at_checkpoint: Option<f64>,
    /// The evaluation with the highest mean return so far, kept in `best.safetensors`.
    best: Option<BestScore>,
}

impl<E: Env<Observation = Vec<f32>>, F: Fn() -> E> FlatTrainer<E, F> {
    /// A fresh run on environments made by `make_env`.
    pub fn new(config: TrainConfig, make_env: F) -> Self {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(config.seed);
        let mut env = make_env();
        let (obs_dim, action_dim) = (env.observation_dim(), env.action_dim());
        let mut td3 = Td3::new(obs_dim, action_dim, config.td3.clone(), &mut rng);
        td3.set_threads(config.threads.min(2));
        let obs = env.reset(Some(config.seed));
        FlatTrainer {
            buffer: TransitionBuffer::new(obs_dim, action_dim, config.buffer_size),
            config,
            make_env,
            env,
            td3,
            rng,
            obs,
            episode_steps: 0,
            episodes: 0,
            env_steps: 0,
            updates: 0,
            evaluations: 0,
            wall_at_checkpoint: None,
            best: None,
        }
    }

    /// The learner.
    pub fn td3(&self) -> &Td3 {
        &self.td3
    }

    /// Evaluations done (the `epoch` column of `progress.csv`).
    pub fn evaluations(&self) -> usize {
        self.evaluations
    }

    fn metadata(&self, wall: f64) -> checkpoint::Metadata {
        let mut m = checkpoint::run_metadata(
            &self.config,
            checkpoint::RunCounters {
                epoch: self.evaluations,
                env_steps: self.env_steps,
                episodes: self.episodes,
                updates: self.updates,
            },
            &self.rng,
        );
        m.insert("episode_steps".into(), self.episode_steps.to_string());
        m.insert("wall_s".into(), format!("{wall:?}"));
        BestScore::record(self.best, &mut m);
        m
    }

    /// Restores a run from the checkpoint of its last evaluation (weights, optimisers, counters,
    /// generator) and, with `save_buffer`, its replay buffer; otherwise the buffer starts empty.
    ///
    /// The environment is not in the checkpoint: a checkpoint taken on an episode boundary (the
    /// default, `eval_every` a multiple of the 1,000-step episode) continues exactly; one taken
    /// mid-episode restarts that episode from its reset.
    pub fn restore(&mut self, path: &std::path::Path) -> Result<()> {
        let metadata = checkpoint::load(path, &mut self.td3, &mut [])?;
        let (counters, rng) = checkpoint::read_run_metadata(path, &metadata)?;
        let checkpoint::RunCounters { epoch, env_steps, episodes, updates } = counters;
        (self.evaluations, self.env_steps, self.episodes, self.updates, self.rng) =
            (epoch, env_steps, episodes, updates, rng);
        self.wall_at_checkpoint = Some(checkpoint::meta(path, &metadata, "wall_s")?);
        self.best = BestScore::read(path, &metadata)?;
        self.episode_steps = 0;
        self.obs = self.env.reset(Some(self.config.seed.wrapping_add(self.episodes)));
        let buffer = path.with_file_name(checkpoint::BUFFER_FILE);
        if self.config.save_buffer && buffer.exists() {
            checkpoint::load_buffer(&buffer, &mut self.buffer)?;
        }
        Ok(())
    }

    /// Trains to `config.steps` environment steps.
    pub fn train(&mut self, run: &RunDir, progress: &mut Progress, stop: &super::StopSignal) -> Result<()> {
        let action_dim = self.env.action_dim();
        let obs_dim = self.env.observation_dim();
        let max_action = self.config.td3.max_action;
        let noise = self.config.td3.exploration_noise * max_action;
        let mut batch = Batch::new(self.config.batch_size, obs_dim, action_dim);
        let started = Instant::now();
        let wall_before = self.wall_at_checkpoint.unwrap_or(run.elapsed_before());
        let mut totals = UpdateTotals::default();
        while (self.env_steps as usize) < self.config.steps {
            let action: Vec<f32> = if (self.env_steps as usize) < self.config.random_steps {
                (0..action_dim).map(|_| self.rng.random_range(-max_action..max_action)).collect()
            } else {
                let mean = self.td3.act(&self.obs);
                mean.iter()
                    .map(|m| (m + noise * self.rng.sample::<f32, _>(StandardNormal)).clamp(-max_action, max_action))
                    .collect()
            };
            let step = self.env.step(&action);
            self.env_steps += 1;
            self.episode_steps += 1;
            if !step.info.unstable {
                // Time-limit truncation is not a terminal state: only `terminated` stops bootstrapping.
                self.buffer.push(&self.obs, &action, step.reward, &step.observation, !step.terminated);
            }
            self.obs = step.observation;
            if step.terminated || step.truncated {
                self.episodes += 1;
                self.episode_steps = 0;
                self.obs = self.env.reset(Some(self.config.seed.wrapping_add(self.episodes)));
            }
            if (self.env_steps as usize) >= self.config.random_steps {
                self.buffer.sample(&mut batch, &mut self.rng);
                totals.add(&self.td3.update(&batch, &mut self.rng));
                self.updates += 1;
            }
            if (self.env_steps as usize).is_multiple_of(self.config.eval_every) {
                let mean_return = evaluate(&self.td3, &self.make_env, self.config.eval_episodes, EVAL_SEED_BASE);
                self.evaluations += 1;
                let wall = wall_before + started.elapsed().as_secs_f64();
                let row =
                    totals.progress_row(self.evaluations, self.env_steps, self.updates, f64::NAN, mean_return, wall);
                if !(totals.finite() && weights_finite(&self.td3)) {
                    return Err(Error(format!(
                        "training diverged before evaluation {} (non-finite loss or weights); the last checkpoint is kept",
                        self.evaluations
                    )));
                }
                if BestScore::replaced_by(self.best, mean_return) {
                    self.best = Some(BestScore { epoch: self.evaluations, score: mean_return });
                    // Written before the checkpoint that names it, so that one never points past it.
                    let state = AgentState { td3: &self.td3, normalizers: vec![] };
                    checkpoint::save(&run.path().join(checkpoint::BEST_FILE), &state, self.metadata(wall))?;
                }
                let state = AgentState { td3: &self.td3, normalizers: vec![] };
                let buffer = self.config.save_buffer.then_some(&self.buffer);
                checkpoint::save_run(run.path(), &state, self.metadata(wall), buffer)?;
                run.append_progress(&row)?;
                let evals = self.config.steps / self.config.eval_every;
                progress.message(&format!(
                    "eval {}/{evals} mean_return {mean_return:.1} env_steps {} wall_s {wall:.1}",
                    self.evaluations, self.env_steps
                ));
                progress.tick(self.evaluations, 0);
                totals = UpdateTotals::default();
            }
            if stop.is_stopped() {
                // The environment's mid-episode state is not checkpointed (see `restore`).
                progress.message("interrupted: the last evaluation's checkpoint is kept");
                return Ok(());
            }
        }
        Ok(())
    }
}
