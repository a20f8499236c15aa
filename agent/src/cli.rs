//! Argument parsing (clap) and the dispatch of every `agent` subcommand.

use crate::csvio::{read_actions, Table};
use crate::error::{CliError, CliResult};
use crate::expert::{run_episode, PickPlaceExpert, PushExpert};
use crate::rollout::rollout_fetch;
use clap::{Args, Parser, Subcommand, ValueEnum};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use sim::{Env, FetchEnv, TaskKind};
use std::ffi::OsString;
use std::path::PathBuf;
use std::time::Instant;

/// TD3 + Hindsight Experience Replay on rapier's Fetch arm and half-cheetah.
#[derive(Parser, Debug)]
#[command(name = "agent", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Replay an action sequence open-loop and write the trace.
    Rollout(RolloutArgs),
    /// Run a scripted pick-and-place or push expert; the last line is `success_rate: X`.
    Expert(ExpertArgs),
    /// Replay every MuJoCo reference trace here and print the comparison table.
    Crosscheck(CrosscheckArgs),
    /// Benchmarks: `env` (random-action physics) and `updates` (TD3 updates).
    #[command(subcommand)]
    Bench(BenchCommand),
}

/// The environments on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum EnvName {
    /// FetchReach.
    Reach,
    /// FetchPush.
    Push,
    /// FetchPickAndPlace.
    PickPlace,
    /// FetchSlide.
    Slide,
}

impl EnvName {
    fn task(self) -> TaskKind {
        match self {
            EnvName::Reach => TaskKind::Reach,
            EnvName::Push => TaskKind::Push,
            EnvName::PickPlace => TaskKind::PickAndPlace,
            EnvName::Slide => TaskKind::Slide,
        }
    }
}

fn parse_floats<const N: usize>(flag: &str, text: &str) -> Result<[f32; N], String> {
    let parts: Vec<&str> = text.split(',').collect();
    if parts.len() != N {
        return Err(format!("{flag} takes {N} comma-separated numbers, got '{text}'"));
    }
    let mut out = [0.0; N];
    for (slot, part) in out.iter_mut().zip(parts) {
        let value: f32 = part.trim().parse().map_err(|_| format!("{flag}: '{part}' is not a number"))?;
        if !value.is_finite() {
            return Err(format!("{flag}: '{part}' is not a finite number"));
        }
        *slot = value;
    }
    Ok(out)
}

fn parse_xy(text: &str) -> Result<[f32; 2], String> {
    parse_floats::<2>("--object", text)
}

fn parse_xyz(text: &str) -> Result<[f32; 3], String> {
    parse_floats::<3>("--goal", text)
}

#[derive(Args, Debug)]
struct RolloutArgs {
    /// Environment.
    #[arg(long, value_enum)]
    env: EnvName,
    /// The block's start x,y on the table (sampled from --seed if absent).
    #[arg(long, value_parser = parse_xy)]
    object: Option<[f32; 2]>,
    /// The goal x,y,z (sampled from --seed if absent).
    #[arg(long, value_parser = parse_xyz)]
    goal: Option<[f32; 3]>,
    /// Seed of the reset.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Actions CSV: header a0,a1,a2,a3, one row per step.
    #[arg(long)]
    actions: PathBuf,
    /// Trace CSV to write: t,obs_*,ag_*,dg_*,reward,success; row 0 is the state after reset.
    #[arg(long)]
    out: PathBuf,
}

#[derive(Args, Debug)]
struct ExpertArgs {
    /// pick-place or push.
    #[arg(long, value_enum)]
    env: EnvName,
    /// Episodes to run.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..))]
    episodes: u64,
    /// Seed of the first episode; episode i uses seed + i.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

#[derive(Args, Debug)]
struct CrosscheckArgs {
    /// Folder with manifest.json and the recorded traces.
    #[arg(long, default_value = "tests/data/mujoco")]
    data: PathBuf,
    /// Also print one line per trace.
    #[arg(long)]
    details: bool,
}

#[derive(Subcommand, Debug)]
enum BenchCommand {
    /// Random actions with resets at episode ends, on one core; last line `env_steps_per_sec: X`.
    Env(BenchEnvArgs),
    /// TD3 updates on random data; last line `updates_per_sec: X`.
    Updates(BenchUpdatesArgs),
}

#[derive(Args, Debug)]
struct BenchEnvArgs {
    /// Environment.
    #[arg(long, value_enum)]
    env: EnvName,
    /// Environment steps to time.
    #[arg(long, default_value_t = 20_000, value_parser = clap::value_parser!(u64).range(1..))]
    steps: u64,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

#[derive(Args, Debug)]
struct BenchUpdatesArgs {
    /// Mini-batch size N.
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u64).range(1..=65536))]
    batch: u64,
    /// Observation + goal width fed to the networks (FetchPickAndPlace: 25 + 3).
    #[arg(long, default_value_t = 28, value_parser = clap::value_parser!(u64).range(1..=4096))]
    obs_dim: u64,
    /// Action width.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u64).range(1..=256))]
    action_dim: u64,
    /// Threads (1 or 2).
    #[arg(long, default_value_t = default_threads(), value_parser = clap::value_parser!(u64).range(1..=2))]
    threads: u64,
    /// Seconds to time.
    #[arg(long, default_value_t = 5.0)]
    seconds: f64,
}

/// All cores, capped at the two the update can use.
fn default_threads() -> u64 {
    std::thread::available_parallelism().map_or(1, |n| n.get().min(2) as u64)
}

/// Parses `args` and runs the subcommand.
pub fn run<I, T>(args: I) -> CliResult<()>
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) if e.use_stderr() => {
            // clap's usage errors end the process with its own message and exit code 2.
            e.exit();
        }
        Err(e) => {
            // --help and --version.
            print!("{e}");
            return Ok(());
        }
    };
    match cli.command {
        Command::Rollout(args) => rollout(args),
        Command::Expert(args) => expert(args),
        Command::Crosscheck(args) => crosscheck(args),
        Command::Bench(BenchCommand::Env(args)) => bench_env(args),
        Command::Bench(BenchCommand::Updates(args)) => bench_updates(args),
    }
}

fn rollout(args: RolloutArgs) -> CliResult<()> {
    let mut env = FetchEnv::new(args.env.task());
    let actions = read_actions(&args.actions, env.action_dim())?;
    let trace: Table = rollout_fetch(&mut env, args.seed, args.object, args.goal, &actions)?;
    trace.write(&args.out)?;
    println!("wrote {} rows to {}", trace.rows.len(), args.out.display());
    Ok(())
}

fn expert(args: ExpertArgs) -> CliResult<()> {
    let mut env = FetchEnv::new(args.env.task());
    let mut successes = 0u64;
    for i in 0..args.episodes {
        let seed = args.seed + i;
        let (_, success) = match args.env {
            EnvName::PickPlace => run_episode::<PickPlaceExpert>(&mut env, seed),
            EnvName::Push => run_episode::<PushExpert>(&mut env, seed),
            other => {
                return Err(CliError(format!(
                    "--env {}: the scripted expert exists for pick-place and push only",
                    other.to_possible_value().map_or("?".into(), |v| v.get_name().to_string())
                )));
            }
        };
        successes += success as u64;
    }
    println!("episodes: {}", args.episodes);
    println!("success_rate: {:.3}", successes as f64 / args.episodes as f64);
    Ok(())
}

/// Steps `env` with uniform random actions for `steps` steps, resetting at episode ends; returns steps/s.
pub fn time_random_steps<E: Env>(env: &mut E, steps: u64, seed: u64) -> f64 {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut action = vec![0.0f32; env.action_dim()];
    env.reset(Some(seed));
    let start = Instant::now();
    for _ in 0..steps {
        for a in action.iter_mut() {
            *a = rng.random_range(-1.0..1.0);
        }
        let step = env.step(&action);
        if step.terminated || step.truncated {
            env.reset(None);
        }
    }
    steps as f64 / start.elapsed().as_secs_f64()
}

fn bench_env(args: BenchEnvArgs) -> CliResult<()> {
    let mut env = FetchEnv::new(args.env.task());
    let rate = time_random_steps(&mut env, args.steps, args.seed);
    println!("env: {}", args.env.task().gym_id());
    println!("steps: {}", args.steps);
    println!("env_steps_per_sec: {rate:.0}");
    Ok(())
}

fn bench_updates(args: BenchUpdatesArgs) -> CliResult<()> {
    if !(args.seconds.is_finite() && args.seconds > 0.0) {
        return Err(CliError(format!("--seconds must be positive, got {}", args.seconds)));
    }
    let rate = crate::td3::bench_updates(
        args.batch as usize,
        args.obs_dim as usize,
        args.action_dim as usize,
        args.threads as usize,
        args.seconds,
    );
    println!("batch: {}", args.batch);
    println!("threads: {}", args.threads);
    println!("updates_per_sec: {rate:.1}");
    Ok(())
}

fn crosscheck(args: CrosscheckArgs) -> CliResult<()> {
    let comparisons = crate::crosscheck::compare_all_fetch(&args.data)?;
    if args.details {
        print!("{}", crate::crosscheck::fetch_details(&comparisons));
    }
    print!("{}", crate::crosscheck::fetch_report(&comparisons));
    Ok(())
}
