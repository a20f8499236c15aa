//! `agent bench env | updates | render`: environment, TD3-update and rendering throughput.

use super::{PhysicsArg, default_threads};
use crate::config::{Task, at_least, between};
use crate::error::{Error, Result};
use clap::{Args, Subcommand, ValueEnum};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use sim::{Env, HalfCheetahEnv};
use std::time::Instant;

#[derive(Subcommand, Debug)]
pub(super) enum BenchCommand {
    /// Random actions with resets at episode ends, on one core; last line `env_steps_per_sec: X`.
    Env(BenchEnvArgs),
    /// TD3 updates on random data; last line `updates_per_sec: X`.
    Updates(BenchUpdatesArgs),
    /// Frames of the task's scene from its default camera, along a random-action episode, on one core;
    /// last line `frames_per_sec: X`.
    Render(BenchRenderArgs),
}

#[derive(Args, Debug)]
pub(super) struct BenchRenderArgs {
    /// Environment.
    #[arg(long, value_enum)]
    pub(super) env: Task,
    /// Frames to time.
    #[arg(long, default_value_t = 500, allow_negative_numbers = true, value_parser = at_least::<u64>(1))]
    pub(super) frames: u64,
    /// Frame width (pixels).
    #[arg(long, default_value_t = 480, allow_negative_numbers = true, value_parser = between::<u64>(1, 8192))]
    pub(super) width: u64,
    /// Frame height (pixels).
    #[arg(long, default_value_t = 480, allow_negative_numbers = true, value_parser = between::<u64>(1, 8192))]
    pub(super) height: u64,
    #[command(flatten)]
    pub(super) physics: PhysicsArg,
}

#[derive(Args, Debug)]
pub(super) struct BenchEnvArgs {
    /// Environment.
    #[arg(long, value_enum)]
    pub(super) env: Task,
    /// Environment steps to time.
    #[arg(long, default_value_t = 20_000, allow_negative_numbers = true, value_parser = at_least::<u64>(1))]
    pub(super) steps: u64,
    /// Seed.
    #[arg(long, default_value_t = 0, allow_negative_numbers = true, value_parser = at_least::<u64>(0))]
    pub(super) seed: u64,
    #[command(flatten)]
    pub(super) physics: PhysicsArg,
}

#[derive(Args, Debug)]
pub(super) struct BenchUpdatesArgs {
    /// Mini-batch size N.
    #[arg(long, default_value_t = 256, allow_negative_numbers = true, value_parser = between::<u64>(1, 65536))]
    pub(super) batch: u64,
    /// Observation + goal width fed to the networks (FetchPickAndPlace: 25 + 3).
    #[arg(long, default_value_t = 28, allow_negative_numbers = true, value_parser = between::<u64>(1, 4096))]
    pub(super) obs_dim: u64,
    /// Action width.
    #[arg(long, default_value_t = 4, allow_negative_numbers = true, value_parser = between::<u64>(1, 256))]
    pub(super) action_dim: u64,
    /// Threads (1 or 2).
    #[arg(long, default_value_t = default_threads(), allow_negative_numbers = true)]
    #[arg(value_parser = between::<u64>(1, 2))]
    pub(super) threads: u64,
    /// Seconds to time.
    #[arg(long, default_value_t = 5.0, allow_negative_numbers = true)]
    pub(super) seconds: f64,
}

/// What a random-action run measured.
pub struct RandomRun {
    /// Environment steps per second.
    pub steps_per_sec: f64,
    /// Episodes ended by the physics guard (non-finite or runaway state).
    pub unstable_episodes: u64,
    /// Steps whose reward or observation held a non-finite number.
    pub non_finite_steps: u64,
}

/// Steps `env` with uniform random actions for `steps` steps, resetting at episode ends. Doubles as the
/// soak test: it counts physics blow-ups and non-finite values.
pub fn random_steps<E: Env>(env: &mut E, steps: u64, seed: u64, finite: impl Fn(&E::Observation) -> bool) -> RandomRun {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut action = vec![0.0f32; env.action_dim()];
    env.reset(Some(seed));
    let (mut unstable_episodes, mut non_finite_steps) = (0, 0);
    let start = Instant::now();
    for _ in 0..steps {
        for a in action.iter_mut() {
            *a = rng.random_range(-1.0..1.0);
        }
        let step = env.step(&action);
        if !(step.reward.is_finite() && finite(&step.observation)) {
            non_finite_steps += 1;
        }
        if step.info.unstable {
            unstable_episodes += 1;
        }
        if step.terminated || step.truncated {
            env.reset(None);
        }
    }
    RandomRun { steps_per_sec: steps as f64 / start.elapsed().as_secs_f64(), unstable_episodes, non_finite_steps }
}

/// Peak resident memory of this process (Linux `VmHWM`), in MiB.
pub(super) fn peak_memory_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

pub(super) fn bench_env(args: BenchEnvArgs) -> Result<()> {
    let (run, name) = match args.env.fetch() {
        Some(kind) => (
            random_steps(&mut args.physics.env(kind)?, args.steps, args.seed, |o| {
                o.observation.iter().all(|v| v.is_finite())
            }),
            kind.gym_id(),
        ),
        None => (
            random_steps(&mut HalfCheetahEnv::new(), args.steps, args.seed, |o| o.iter().all(|v| v.is_finite())),
            "half-cheetah (HalfCheetah-v5)",
        ),
    };
    println!("env: {name}");
    println!("steps: {}", args.steps);
    println!("unstable_episodes: {}", run.unstable_episodes);
    println!("non_finite_steps: {}", run.non_finite_steps);
    if let Some(mib) = peak_memory_mib() {
        println!("peak_memory_mib: {mib:.1}");
    }
    println!("env_steps_per_sec: {:.0}", run.steps_per_sec);
    Ok(())
}

pub(super) fn bench_updates(args: BenchUpdatesArgs) -> Result<()> {
    if !(args.seconds.is_finite() && args.seconds > 0.0) {
        return Err(Error(format!("--seconds must be positive, got {}", args.seconds)));
    }
    let threads = args.threads as usize;
    let rate = crate::train::parallel::install(threads, || {
        crate::bench::updates_per_second(
            args.batch as usize,
            args.obs_dim as usize,
            args.action_dim as usize,
            threads,
            args.seconds,
        )
    });
    println!("batch: {}", args.batch);
    println!("threads: {}", args.threads);
    println!("updates_per_sec: {rate:.1}");
    Ok(())
}

/// The solids of `steps` random-action steps of `env` from its seeded reset.
fn random_action_states<E: Env>(
    mut env: E,
    steps: usize,
    solids: impl Fn(&E) -> Vec<sim::Solid>,
) -> Vec<Vec<sim::Solid>> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
    env.reset(Some(0));
    (0..steps)
        .map(|_| {
            let action: Vec<f32> = (0..env.action_dim()).map(|_| rng.random_range(-1.0..=1.0)).collect();
            env.step(&action);
            solids(&env)
        })
        .collect()
}

pub(super) fn bench_render(args: BenchRenderArgs) -> Result<()> {
    use crate::view::render::Renderer;
    let mut renderer = Renderer::new(args.width as usize, args.height as usize).map_err(Error)?;
    // The states: one random-action episode, its frames rendered over and over; stepping is not timed.
    let (task, states) = match args.env.fetch() {
        Some(kind) => {
            let env = args.physics.env(kind)?;
            let steps = env.max_episode_steps();
            (Some(kind), random_action_states(env, steps, sim::FetchEnv::solids))
        }
        None => (None, random_action_states(HalfCheetahEnv::new(), 100, HalfCheetahEnv::solids)),
    };
    let start = Instant::now();
    let mut covered = 0usize;
    for i in 0..args.frames as usize {
        let frame = renderer.render_task(task, &states[i % states.len()], None);
        covered += frame.mask.iter().filter(|&&m| m != 0).count();
    }
    let seconds = start.elapsed().as_secs_f64();
    println!("env: {}", args.env.to_possible_value().map_or("?".into(), |v| v.get_name().to_string()));
    println!("frame: {} x {}", args.width, args.height);
    println!("frames: {}", args.frames);
    println!("mean_covered_pixels: {:.0}", covered as f64 / args.frames as f64);
    println!("frames_per_sec: {:.1}", args.frames as f64 / seconds);
    Ok(())
}
