//! `agent plot` and `agent replay`: learning curves, the 3D replay page and the episodes' animation.

use super::fetch_task_of;
use crate::config::{Task, at_least, between};
use crate::error::{Error, Result};
use crate::io::checkpoint::Checkpoint;
use crate::io::csv::Table;
use crate::io::run_dir::read_config;
use clap::Args;
use sim::{FetchEnv, Named};
use std::path::PathBuf;

#[derive(Args, Debug)]
pub(super) struct PlotArgs {
    /// Run folders, each with config.json and progress.csv.
    #[arg(required = true)]
    pub(super) runs: Vec<PathBuf>,
    /// Output file; must end in .svg.
    #[arg(long, default_value = "curves.svg")]
    pub(super) out: PathBuf,
    /// A published curve to draw beside the runs, in grey (repeatable): a CSV whose first column is
    /// `epoch` (success rates) or `env_steps` (returns) and whose other columns are one seed each; the
    /// legend names it by the file's stem. `docs/data/sfujim-TD3-HalfCheetah-v1.csv` is TD3's own.
    #[arg(long = "reference", value_name = "FILE.csv")]
    pub(super) references: Vec<PathBuf>,
}

#[derive(Args, Debug)]
#[command(group(clap::ArgGroup::new("source").required(true).args(["run", "trace"])))]
#[command(group(clap::ArgGroup::new("output").required(true).multiple(true).args(["html", "gif"])))]
pub(super) struct ReplayArgs {
    /// Run folder whose policy to roll out.
    #[arg(long, conflicts_with = "trace")]
    pub(super) run: Option<PathBuf>,
    /// With --run: the policy where training stands (last) or that of the best-scoring epoch (best).
    #[arg(long, value_enum, default_value_t, requires = "run")]
    pub(super) checkpoint: Checkpoint,
    /// Episodes to roll out with --run.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true, value_parser = between::<u64>(1, 1000))]
    pub(super) episodes: u64,
    /// Seed of the first episode with --run.
    #[arg(long, default_value_t = 0, allow_negative_numbers = true, value_parser = at_least::<u64>(0))]
    pub(super) seed: u64,
    /// Trace CSV (t,obs_..,ag_..,dg_..,reward,success) to show instead, e.g. from `agent rollout`.
    #[arg(long, requires = "env")]
    pub(super) trace: Option<PathBuf>,
    /// Second trace drawn translucent beside the first (e.g. MuJoCo's).
    #[arg(long, requires = "trace")]
    pub(super) overlay: Option<PathBuf>,
    /// Task of --trace.
    #[arg(long, value_enum)]
    pub(super) env: Option<Task>,
    /// The HTML file to write: a 3D replay page.
    #[arg(long)]
    pub(super) html: Option<PathBuf>,
    /// With --run: an animated GIF to write, the episodes drawn from the task's default camera, one
    /// frame per step (25 frames a second for the Fetch tasks' 40 ms steps, 20 for the half-cheetah's
    /// 50 ms); the only output a half-cheetah run has.
    #[arg(long)]
    pub(super) gif: Option<PathBuf>,
    /// Width and height of the GIF's frames (pixels).
    #[arg(long, default_value_t = 480, allow_negative_numbers = true, value_parser = between::<u64>(1, 4096))]
    pub(super) size: u64,
    /// Half-cheetah runs: steps of each episode drawn into the GIF at most (its episodes run 1,000
    /// steps; a Fetch task's 50 are drawn whole).
    #[arg(long, allow_negative_numbers = true, value_parser = at_least::<u64>(1))]
    pub(super) steps: Option<u64>,
}

/// `agent replay --run RUN --gif FILE` of a half-cheetah run: its episodes from Gymnasium's camera.
fn replay_cheetah(args: &ReplayArgs, run: &std::path::Path, config: &crate::config::TrainConfig) -> Result<()> {
    use crate::view::gif::write_gif;
    use crate::view::render::Renderer;
    use sim::Env;
    let Some(gif) = &args.gif else {
        return Err(Error::file(run, None, "is a half-cheetah run: --html replays the Fetch tasks; give --gif"));
    };
    if args.html.is_some() {
        return Err(Error::file(run, None, "is a half-cheetah run: --html replays the Fetch tasks only"));
    }
    let td3 = crate::train::flat::policy_from_run(run, config, args.checkpoint)?;
    let size = args.size as usize;
    let mut renderer = Renderer::new(size, size).map_err(Error)?;
    let mut frames = Vec::new();
    let mut env = sim::HalfCheetahEnv::new();
    for i in 0..args.episodes {
        let mut obs = env.reset(Some(args.seed + i));
        let steps = args.steps.map_or(env.max_episode_steps(), |s| (s as usize).min(env.max_episode_steps()));
        for t in 0..=steps {
            frames.push(renderer.render_task(None, &env.solids(), None).rgb.clone());
            if t < steps {
                let step = env.step(&td3.act(&obs));
                obs = step.observation;
                if step.terminated {
                    break;
                }
            }
        }
    }
    write_gif(gif, size, size, &frames, 5)?;
    println!("wrote {} ({} frames)", gif.display(), frames.len());
    Ok(())
}

pub(super) fn replay(args: ReplayArgs) -> Result<()> {
    if args.gif.is_some() && args.run.is_none() {
        return Err(Error("--gif draws a policy's episodes: give the run with --run (a trace holds no poses)".into()));
    }
    use crate::view::gif::write_gif;
    use crate::view::html::{replay_from_fetch_trace, write_replay_html};
    use crate::view::render::Renderer;
    let data = match (&args.run, &args.trace) {
        (Some(run), _) => {
            let config = read_config(run)?;
            if !config.task.has_goals() {
                return replay_cheetah(&args, run, &config);
            }
            if args.steps.is_some() {
                return Err(Error("--steps applies to half-cheetah runs (a Fetch episode is drawn whole)".into()));
            }
            let (agent, kind) = crate::train::goal::GoalAgent::from_run(run, &config, args.checkpoint)?;
            if let Some(env) = args.env
                && env.fetch() != Some(kind)
            {
                return Err(Error::file(run, None, format!("is a {} run, not --env {env}", kind.name())));
            }
            let mut env = FetchEnv::with_physics(sim::FetchTask::new(kind), config.fetch_physics());
            let seeds: Vec<u64> = (0..args.episodes).map(|i| args.seed + i).collect();
            let size = args.size as usize;
            let mut renderer = match &args.gif {
                Some(_) => Some(Renderer::new(size, size).map_err(Error)?),
                None => None,
            };
            let mut frames = Vec::new();
            let table = crate::check::rollout::rollout_policy(
                &mut env,
                &seeds,
                |obs| agent.act(std::slice::from_ref(obs)),
                |env| {
                    if let Some(renderer) = renderer.as_mut() {
                        frames.push(renderer.render_task(Some(kind), &env.solids(), None).rgb.clone());
                    }
                },
            );
            if let Some(gif) = &args.gif {
                write_gif(gif, size, size, &frames, 4)?;
                println!("wrote {} ({} frames)", gif.display(), frames.len());
            }
            replay_from_fetch_trace(&table, run, kind)?
        }
        (None, Some(trace)) => {
            let kind = fetch_task_of(args.env.expect("clap requires --env with --trace"))?;
            let table = Table::read(trace, false)?;
            let mut data = replay_from_fetch_trace(&table, trace, kind)?;
            if let Some(overlay) = &args.overlay {
                let other = replay_from_fetch_trace(&Table::read(overlay, false)?, overlay, kind)?;
                data = data.with_overlay(
                    other,
                    &overlay.file_name().map_or("overlay".into(), |n| n.to_string_lossy().to_string()),
                );
            }
            data
        }
        (None, None) => unreachable!("clap requires --run or --trace"),
    };
    if let Some(html) = &args.html {
        write_replay_html(&data, html)?;
        println!("wrote {}", html.display());
    }
    Ok(())
}
