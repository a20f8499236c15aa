//! `agent eval`: a saved policy on fresh episodes (pick-and-place: also by goal height).

use super::all_cores;
use crate::config::at_least;
use crate::error::Result;
use crate::io::checkpoint::Checkpoint;
use crate::io::run_dir::read_config;
use clap::Args;
use sim::{FetchEnv, HalfCheetahEnv};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub(super) struct EvalArgs {
    /// Run folder holding config.json and checkpoint.safetensors (or an exported policy.safetensors).
    #[arg(long)]
    pub(super) run: PathBuf,
    /// The policy where training stands (last: checkpoint.safetensors) or that of the epoch whose
    /// evaluation scored highest (best: best.safetensors; that score is biased upward by the choice, so
    /// evaluate it on fresh seeds, as the default --seed does).
    #[arg(long, value_enum, default_value_t)]
    pub(super) checkpoint: Checkpoint,
    /// Episodes to evaluate.
    #[arg(long, default_value_t = 100, allow_negative_numbers = true, value_parser = at_least::<u64>(1))]
    pub(super) episodes: u64,
    /// Seed of the first evaluation episode.
    #[arg(long, default_value_t = 1 << 41, allow_negative_numbers = true, value_parser = at_least::<u64>(0))]
    pub(super) seed: u64,
}

/// Goal heights above the table (m) that `agent eval` reports success between: on the table (exactly 0),
/// then three equal bands up to the 0.45 m of gymnasium-robotics' air goals. The last edge sits a hair above
/// 0.45 because a goal drawn just under 0.45 m can round to 0.45 once the table height is subtracted in f32.
pub(super) const GOAL_HEIGHT_BANDS: [f32; 5] = [0.0, 0.001, 0.15, 0.30, 0.4501];

pub(super) fn eval(args: EvalArgs) -> Result<()> {
    let config = read_config(&args.run)?;
    if args.checkpoint == Checkpoint::Best {
        let path = Checkpoint::Best.path_in(&args.run)?;
        if let Some(best) = crate::io::checkpoint::read_best(&path)? {
            let score = if config.task.has_goals() { "success_rate" } else { "mean_return" };
            println!(
                "checkpoint: {} of epoch {}, chosen on the training's evaluation episodes ({score} {:.3} there)",
                path.display(),
                best.epoch,
                best.score
            );
        }
    }
    if !config.task.has_goals() {
        let td3 = crate::train::flat::policy_from_run(&args.run, &config, args.checkpoint)?;
        let mean_return = crate::train::flat::evaluate(&td3, &HalfCheetahEnv::new, args.episodes as usize, args.seed);
        println!("episodes: {}", args.episodes);
        println!("mean_return: {mean_return:.3}");
        return Ok(());
    }
    let (agent, kind) = crate::train::goal::GoalAgent::from_run(&args.run, &config, args.checkpoint)?;
    // An exported policy has no critic to value the start states with.
    let has_critic = !crate::io::checkpoint::is_policy_file(&args.checkpoint.path_in(&args.run)?);
    let physics = config.fetch_physics();
    let probe = FetchEnv::with_physics(sim::FetchTask::new(kind), physics.clone());
    let threads = all_cores();
    let evaluation = crate::train::parallel::install(threads, || {
        let make_env = || FetchEnv::with_physics(sim::FetchTask::new(kind), physics.clone());
        crate::train::goal::evaluate(&agent, &make_env, args.episodes as usize, threads, args.seed)
    });
    println!("episodes: {}", args.episodes);
    if probe.task().has_object && probe.task().target_in_the_air {
        // Half the goals are on the table and half up to 0.45 m above it; the bands say where it misses.
        for band in evaluation.by_goal_height(&GOAL_HEIGHT_BANDS) {
            let label = if band.from == 0.0 {
                "goal on the table".to_string()
            } else {
                format!("goal {:.2}-{:.2} m above the table", band.from, band.to)
            };
            let value =
                if has_critic { format!(", critic's start value {:.1}", band.mean_start_value) } else { String::new() };
            println!("{label}: success_rate {:.3} over {} episodes{value}", band.success_rate, band.episodes);
        }
        // The normaliser clips each observation at mean + clip * std: a gripper or block higher than that
        // reaches the networks as if it were there, so they cannot tell the heights above it apart.
        let (mean, std) = (agent.obs_norm.mean(), agent.obs_norm.std());
        let seen_up_to = |i: usize| mean[i] + config.norm_clip * std[i] - probe.height_offset();
        println!(
            "heights above the table where the observation normaliser starts clipping (the networks see every \
             higher position as that one): gripper {:.2} m, block {:.2} m",
            seen_up_to(sim::fetch::OBS_GRIPPER_POS + 2),
            seen_up_to(sim::fetch::OBS_OBJECT_POS + 2)
        );
    }
    println!("mean_return: {:.3}", evaluation.mean_return());
    println!("success_rate: {:.3}", evaluation.success_rate());
    Ok(())
}

#[derive(Args, Debug)]
pub(super) struct ExportArgs {
    /// Run folder to export the policy of.
    #[arg(long)]
    pub(super) run: PathBuf,
    /// The policy where training stands (last) or that of the epoch whose evaluation scored highest
    /// (best).
    #[arg(long, value_enum, default_value_t)]
    pub(super) checkpoint: Checkpoint,
    /// Folder to write config.json and policy.safetensors to (created if missing; must not hold either).
    #[arg(long)]
    pub(super) out: PathBuf,
}

/// The metadata an exported policy keeps from its checkpoint: the configuration and where the run stood.
const EXPORTED_METADATA: [&str; 7] =
    ["config", "epoch", "env_steps", "episodes", "updates", "best_epoch", "best_score"];

/// `agent export`: a run's policy as a folder that `agent eval`, `agent replay` and `load_policy` read,
/// holding only what acting needs (the actor and normalisers: about a tenth of a checkpoint).
pub(super) fn export(args: ExportArgs) -> Result<()> {
    use crate::io::checkpoint::{self, AgentState, POLICY_FILE};
    use crate::io::run_dir::CONFIG_FILE;
    let config = read_config(&args.run)?;
    let source = args.checkpoint.path_in(&args.run)?;
    for file in [CONFIG_FILE, POLICY_FILE] {
        if args.out.join(file).exists() {
            return Err(crate::error::Error::file(&args.out, None, format!("already holds {file}")));
        }
    }
    let mut metadata = checkpoint::read_metadata(&source)?;
    metadata.retain(|key, _| EXPORTED_METADATA.contains(&key.as_str()));
    metadata.insert("exported_from".into(), source.file_name().map_or(String::new(), |n| n.to_string_lossy().into()));
    let config_file = args.run.join(CONFIG_FILE);
    let config_text = std::fs::read(&config_file)
        .map_err(|e| crate::error::Error::file(&config_file, None, format!("cannot read: {e}")))?;
    std::fs::create_dir_all(&args.out)
        .map_err(|e| crate::error::Error::file(&args.out, None, format!("cannot create: {e}")))?;
    let policy = args.out.join(POLICY_FILE);
    if config.task.has_goals() {
        let (agent, _) = crate::train::goal::GoalAgent::from_run(&args.run, &config, args.checkpoint)?;
        checkpoint::save_policy(&policy, &agent.state(), metadata)?;
    } else {
        let td3 = crate::train::flat::policy_from_run(&args.run, &config, args.checkpoint)?;
        checkpoint::save_policy(&policy, &AgentState { td3: &td3, normalizers: Vec::new() }, metadata)?;
    }
    crate::io::csv::write_atomic(&args.out.join(CONFIG_FILE), &config_text)?;
    let size = std::fs::metadata(&policy).map_or(0, |m| m.len());
    println!("wrote {} ({size} bytes, from {}) and {CONFIG_FILE}", policy.display(), source.display());
    Ok(())
}
