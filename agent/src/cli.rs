//! Argument parsing (clap) and the dispatch of every `agent` subcommand.

use crate::check::expert::{PickPlaceExpert, PushExpert, run_episode};
use crate::check::rollout::rollout_fetch;
use crate::config::Task;
use crate::config::TrainConfig;
use crate::config::{flag_of, setting_args, setting_value};
use crate::error::{Error, Result};
use crate::io::checkpoint::Checkpoint;
use crate::io::csv::{Table, read_actions};
use crate::io::run_dir::{Progress, RunDir, read_config};
use clap::{Args, Parser, Subcommand, ValueEnum};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use sim::{Env, FetchEnv, HalfCheetahEnv, Named, TaskKind};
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
    /// Train TD3 + HER on FetchReach.
    Reach(TrainArgs),
    /// Train TD3 + HER on FetchPush.
    Push(TrainArgs),
    /// Train TD3 + HER on FetchPickAndPlace.
    PickPlace(TrainArgs),
    /// Train TD3 + HER on FetchSlide.
    Slide(TrainArgs),
    /// Train TD3 on the half-cheetah (TD3's protocol: random start, one update per step).
    HalfCheetah(TrainArgs),
    /// Evaluate a run's saved policy; the last line is `success_rate: X`.
    Eval(EvalArgs),
    /// Replay an action sequence open-loop and write the trace.
    Rollout(RolloutArgs),
    /// Run a scripted pick-and-place or push expert; the last line is `success_rate: X`.
    Expert(ExpertArgs),
    /// Draw learning curves of run folders (SVG), grouped by the settings in which the runs differ.
    Plot(PlotArgs),
    /// Write a 3D replay of a policy or a trace as one self-contained HTML page.
    Replay(ReplayArgs),
    /// Replay every MuJoCo reference trace here and print the comparison table.
    Crosscheck(CrosscheckArgs),
    /// Benchmarks: `env` (random-action physics) and `updates` (TD3 updates).
    #[command(subcommand)]
    Bench(BenchCommand),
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
    env: Task,
    /// The block's start x,y on the table (sampled from --seed if absent).
    #[arg(long, value_parser = parse_xy)]
    object: Option<[f32; 2]>,
    /// The goal x,y,z (sampled from --seed if absent).
    #[arg(long, value_parser = parse_xyz)]
    goal: Option<[f32; 3]>,
    /// Seed of the reset.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Half-cheetah: start exactly at MuJoCo's init_qpos / init_qvel.
    #[arg(long)]
    no_reset_noise: bool,
    #[command(flatten)]
    physics: PhysicsArg,
    /// Actions CSV: header a0,a1,a2,a3 (a0..a5 for the cheetah), one row per step.
    #[arg(long)]
    actions: PathBuf,
    /// Trace CSV to write: t,obs_*,ag_*,dg_*,reward,success (cheetah: t,obs_*,reward,x); row 0 is the
    /// state after reset.
    #[arg(long)]
    out: PathBuf,
}

#[derive(Args, Debug)]
struct ExpertArgs {
    /// pick-place or push.
    #[arg(long, value_enum)]
    env: Task,
    /// Episodes to run.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..))]
    episodes: u64,
    /// Seed of the first episode; episode i uses seed + i.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[command(flatten)]
    physics: PhysicsArg,
}

#[derive(Args, Debug)]
struct PlotArgs {
    /// Run folders, each with config.json and progress.csv.
    #[arg(required = true)]
    runs: Vec<PathBuf>,
    /// Output file; must end in .svg.
    #[arg(long, default_value = "curves.svg")]
    out: PathBuf,
    /// A published curve to draw beside the runs, in grey (repeatable): a CSV whose first column is
    /// `epoch` (success rates) or `env_steps` (returns) and whose other columns are one seed each; the
    /// legend names it by the file's stem. `docs/data/sfujim-TD3-HalfCheetah-v1.csv` is TD3's own.
    #[arg(long = "reference", value_name = "FILE.csv")]
    references: Vec<PathBuf>,
}

#[derive(Args, Debug)]
#[command(group(clap::ArgGroup::new("source").required(true).args(["run", "trace"])))]
struct ReplayArgs {
    /// Run folder whose policy to roll out.
    #[arg(long, conflicts_with = "trace")]
    run: Option<PathBuf>,
    /// With --run: the policy where training stands (last) or that of the best-scoring epoch (best).
    #[arg(long, value_enum, default_value_t, requires = "run")]
    checkpoint: Checkpoint,
    /// Episodes to roll out with --run.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=1000))]
    episodes: u64,
    /// Seed of the first episode with --run.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Trace CSV (t,obs_..,ag_..,dg_..,reward,success) to show instead, e.g. from `agent rollout`.
    #[arg(long, requires = "env")]
    trace: Option<PathBuf>,
    /// Second trace drawn translucent beside the first (e.g. MuJoCo's).
    #[arg(long, requires = "trace")]
    overlay: Option<PathBuf>,
    /// Task of --trace.
    #[arg(long, value_enum)]
    env: Option<Task>,
    /// The HTML file to write.
    #[arg(long)]
    html: PathBuf,
}

#[derive(Args, Debug)]
struct CrosscheckArgs {
    /// Folder with manifest.json and the recorded traces.
    #[arg(long, default_value = "tests/data/mujoco")]
    data: PathBuf,
    /// Also print one line per trace.
    #[arg(long)]
    details: bool,
    #[command(flatten)]
    physics: PhysicsArg,
}

/// `--physics`, shared by the commands that step a Fetch task outside training.
#[derive(Args, Debug)]
struct PhysicsArg {
    /// What moves the Fetch gripper: `arm` (the simulated 7-joint arm behind MuJoCo's weld, the
    /// default) or `gripper` (the single-body approximation, faster).
    #[arg(long = "physics", value_name = "PHYSICS", default_value = "arm", value_parser = crate::config::parse_physics)]
    model: sim::PhysicsModel,
    /// How the contacts are solved: `with-weld` (in one problem with the arm's weld, MuJoCo's way; see
    /// docs/arm-physics.md) or `rapier` (rapier's solver after the weld's) [default: with-weld on the
    /// arm, rapier on the single-body model]
    #[arg(long, value_name = "SOLVE", value_parser = crate::config::parse_contacts)]
    contacts: Option<sim::ContactSolve>,
    /// Physics steps per action, each of 40 ms / N (MuJoCo's Fetch tasks: 20 of 2 ms) [default: the task's,
    /// 10 on the arm (slide: 20), 4 on the single-body model; `crosscheck` replays every trace at the
    /// model's]
    #[arg(long, value_name = "N")]
    substeps: Option<usize>,
}

impl PhysicsArg {
    /// The physics these flags name; `--contacts with-weld` needs the arm.
    fn physics(&self) -> Result<sim::FetchPhysics, Error> {
        let contacts = self.contacts.unwrap_or(sim::FetchPhysics::of_model(self.model).contacts);
        let physics = crate::config::physics_from_flags(self.model, contacts).map_err(Error)?;
        match self.substeps {
            Some(n) => physics.with_substeps(n).map_err(|e| Error(format!("--substeps {e}"))),
            None => Ok(physics),
        }
    }

    /// A Fetch task with this physics, stepped as the task trains unless `--substeps` says otherwise.
    fn env(&self, kind: TaskKind) -> Result<FetchEnv, Error> {
        let physics = self.physics()?;
        let physics = if self.substeps.is_some() { physics } else { physics.for_task(kind) };
        Ok(FetchEnv::with_physics(sim::FetchTask::new(kind), physics))
    }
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
    env: Task,
    /// Environment steps to time.
    #[arg(long, default_value_t = 20_000, value_parser = clap::value_parser!(u64).range(1..))]
    steps: u64,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[command(flatten)]
    physics: PhysicsArg,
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

/// All cores.
fn all_cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Training flags: the run's own (folder, resume, preset, seeds), then every setting of [`TrainConfig`]
/// (and its TD3 part), which declares each flag once; a flag overrides the task's default, and all are
/// written to the run's `config.json`.
#[derive(Args, Debug, Default, Clone)]
struct RunFlags {
    /// Run folder [runs/<task>-<seed>-<utc time>].
    #[arg(long, conflicts_with = "resume")]
    out: Option<PathBuf>,
    /// Continue the run in this folder from its last checkpoint. Other flags must agree with its config,
    /// except its length: `--epochs` (`--steps` for half-cheetah) may extend a run, even a finished one.
    #[arg(long)]
    resume: Option<PathBuf>,
    /// Defaults to start from: `fast` (the HER authors' settings on the report's schedule, see the
    /// README) or `report` (Table 1 and section 2.2 of the report exactly) [fast]
    #[arg(long, value_enum, conflicts_with = "resume")]
    preset: Option<PresetName>,
    /// Several seeds, comma-separated: one run each, one after another (each in `--out DIR/seed-S`, or
    /// its own default folder), then a table of their median and range.
    #[arg(long, value_delimiter = ',', num_args = 1.., conflicts_with = "resume")]
    seeds: Option<Vec<u64>>,
}

/// [`RunFlags`] and the parsed setting flags, applied to a [`TrainConfig`] by [`apply_flags`].
#[derive(Debug, Default, Clone)]
struct TrainArgs {
    run: RunFlags,
    settings: clap::ArgMatches,
}

impl clap::FromArgMatches for TrainArgs {
    fn from_arg_matches(matches: &clap::ArgMatches) -> std::result::Result<Self, clap::Error> {
        Ok(TrainArgs { run: <RunFlags as clap::FromArgMatches>::from_arg_matches(matches)?, settings: matches.clone() })
    }

    fn update_from_arg_matches(&mut self, matches: &clap::ArgMatches) -> std::result::Result<(), clap::Error> {
        clap::FromArgMatches::update_from_arg_matches(&mut self.run, matches)?;
        self.settings = matches.clone();
        Ok(())
    }
}

impl Args for TrainArgs {
    fn augment_args(cmd: clap::Command) -> clap::Command {
        TrainConfig::augment_args(RunFlags::augment_args(cmd))
    }

    fn augment_args_for_update(cmd: clap::Command) -> clap::Command {
        Self::augment_args(cmd)
    }
}

impl TrainArgs {
    /// The ids of the setting flags given on the command line.
    fn given(&self) -> Vec<String> {
        setting_args()
            .get_arguments()
            .map(|a| a.get_id().to_string())
            .filter(|id| self.settings.value_source(id) == Some(clap::parser::ValueSource::CommandLine))
            .collect()
    }

    fn gives(&self, id: &str) -> bool {
        self.settings.value_source(id) == Some(clap::parser::ValueSource::CommandLine)
    }
}

/// Presets on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum PresetName {
    /// Baselines' HER settings on the report's schedule (the default).
    Fast,
    /// The report's settings exactly.
    Report,
}

#[derive(Args, Debug)]
struct EvalArgs {
    /// Run folder holding config.json and checkpoint.safetensors.
    #[arg(long)]
    run: PathBuf,
    /// The policy where training stands (last: checkpoint.safetensors) or that of the epoch whose
    /// evaluation scored highest (best: best.safetensors; that score is biased upward by the choice, so
    /// evaluate it on fresh seeds, as the default --seed does).
    #[arg(long, value_enum, default_value_t)]
    checkpoint: Checkpoint,
    /// Episodes to evaluate.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..))]
    episodes: u64,
    /// Seed of the first evaluation episode.
    #[arg(long, default_value_t = 1 << 41)]
    seed: u64,
}

/// The settings that only say how long a run trains: `--resume` may change them, since nothing else
/// depends on them (a run extended from N to M epochs equals one started with M).
const RUN_LENGTH: [&str; 2] = ["epochs", "steps"];

/// Applies the given flags to `config`. With `strict`, a flag that differs from `config` is an error
/// (resuming a run must not change it), except the run's length ([`RUN_LENGTH`]).
fn apply_flags(args: &TrainArgs, config: &mut TrainConfig, strict: bool) -> Result<()> {
    // Flags a task does not use are refused rather than silently ignored.
    let goal_only = [
        "epochs",
        "cycles_per_epoch",
        "episodes_per_cycle",
        "updates_per_episode",
        "her_k",
        "envs",
        "norm_eps",
        "norm_clip",
        "random_action_prob",
        "rarity_priority",
        "physics",
        "contacts",
        "substeps",
    ];
    // (--stop-at-success and --grasped-starts have their own, more specific messages in validate.)
    let cheetah_only = ["steps", "eval_every"];
    if !config.task.has_goals() {
        if let Some(id) = goal_only.iter().find(|id| args.gives(id)) {
            return Err(Error(format!(
                "{} applies to the goal tasks (reach, push, pick-place, slide), not half-cheetah, which trains \
                 for --steps with one update per step",
                flag_of(id)
            )));
        }
    } else if let Some(id) = cheetah_only.iter().find(|id| args.gives(id)) {
        return Err(Error(format!(
            "{} applies to half-cheetah only; {} trains for --epochs of --cycles",
            flag_of(id),
            config.task
        )));
    }
    let before = serde_json::to_value(&*config).map_err(|e| Error(e.to_string()))?;
    clap::FromArgMatches::update_from_arg_matches(config, &args.settings).map_err(|e| Error(e.to_string()))?;
    if !strict && args.gives("physics") && !args.gives("contacts") {
        // A new run on another physics model takes that model's contact solve.
        config.contacts = sim::FetchPhysics::of_model(config.physics).contacts;
    }
    if !strict && args.gives("physics") && !args.gives("substeps") {
        config.substeps = Some(crate::config::default_substeps(config.task, config.physics));
    }
    if strict {
        let after = serde_json::to_value(&*config).map_err(|e| Error(e.to_string()))?;
        for id in args.given().into_iter().filter(|id| !RUN_LENGTH.contains(&id.as_str())) {
            let (old, new) = (setting_value(&before, &id), setting_value(&after, &id));
            if old != new {
                return Err(Error(format!(
                    "{} {} conflicts with the run's recorded value {}",
                    flag_of(&id),
                    new.unwrap_or_default(),
                    old.unwrap_or_default()
                )));
            }
        }
    }
    config.validate().map_err(Error)
}

/// `YYYYMMDD-HHMMSS` in UTC, for default run folder names.
fn utc_stamp() -> String {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let (days, rem) = (secs / 86_400, secs % 86_400);
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = days as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}{month:02}{day:02}-{:02}{:02}{:02}", rem / 3600, rem % 3600 / 60, rem % 60)
}

fn train(task: Task, args: TrainArgs) -> Result<()> {
    let stop = crate::train::StopSignal::new();
    let on_ctrl_c = stop.clone();
    let _ = ctrlc::set_handler(move || on_ctrl_c.stop());
    let Some(seeds) = args.run.seeds.clone() else {
        return train_one(task, args, &stop, None).map(|_| ());
    };
    if seeds.is_empty() {
        return Err(Error("--seeds needs at least one seed".into()));
    }
    let mut runs = Vec::with_capacity(seeds.len());
    for &seed in &seeds {
        let mut one = args.clone();
        one.run.seeds = None;
        one.run.out = args.run.out.as_ref().map(|dir| dir.join(format!("seed-{seed}")));
        runs.push((seed, train_one(task, one, &stop, Some(seed))?));
        if stop.is_stopped() {
            break;
        }
    }
    print!("{}", seeds_summary(&runs, args.settings.get_one::<f64>("stop_at_success").copied())?);
    Ok(())
}

/// The multi-seed table: each seed's last epoch, its success (or return) there and, with
/// `--stop-at-success`, when it first got there; then the median and range of each column.
fn seeds_summary(runs: &[(u64, PathBuf)], target: Option<f64>) -> Result<String> {
    let mut rows = Vec::new();
    for (seed, run) in runs {
        let file = run.join(crate::io::run_dir::PROGRESS_FILE);
        let table = Table::read(&file, true)?;
        let column =
            |name: &str| table.column(name).ok_or_else(|| Error::file(&file, Some(1), format!("no column '{name}'")));
        let (epochs, wall) = (column("epoch")?, column("wall_s")?);
        let score = match column("success_rate") {
            Ok(s) if s.iter().any(|v| v.is_finite()) => s,
            _ => column("mean_return")?,
        };
        let last = table.rows.len().checked_sub(1).ok_or_else(|| Error::file(&file, None, "no epoch finished"))?;
        let first = target.and_then(|t| score.iter().position(|s| *s >= t));
        rows.push((*seed, epochs[last], score[last], wall[last], first.map(|i| (epochs[i], wall[i]))));
    }
    let mut out = String::from("| seed | epochs | last score | wall_s |");
    if let Some(t) = target {
        out.push_str(&format!(" first >= {t}: epoch, wall_s |"));
    }
    out.push('\n');
    for (seed, epochs, score, wall, first) in &rows {
        out.push_str(&format!("| {seed} | {epochs} | {score:.3} | {wall:.1} |"));
        if target.is_some() {
            out.push_str(&first.map_or(" not reached |".to_string(), |(e, w)| format!(" {e}, {w:.1} |")));
        }
        out.push('\n');
    }
    let stats = |mut v: Vec<f64>| -> String {
        if v.is_empty() {
            return "-".into();
        }
        v.sort_by(f64::total_cmp);
        let median = if v.len() % 2 == 1 { v[v.len() / 2] } else { (v[v.len() / 2 - 1] + v[v.len() / 2]) / 2.0 };
        format!("median {median:.3}, range {:.3} to {:.3}", v[0], v[v.len() - 1])
    };
    out.push_str(&format!("last score: {}\n", stats(rows.iter().map(|r| r.2).collect())));
    out.push_str(&format!("wall_s: {}\n", stats(rows.iter().map(|r| r.3).collect())));
    if target.is_some() {
        let reached: Vec<f64> = rows.iter().filter_map(|r| r.4.map(|(_, w)| w)).collect();
        out.push_str(&format!("seeds that reached the target: {} of {}\n", reached.len(), rows.len()));
        out.push_str(&format!("wall_s to the target: {}\n", stats(reached)));
    }
    Ok(out)
}

/// One training run; `seed` (from `--seeds`) overrides the config's.
fn train_one(task: Task, args: TrainArgs, stop: &crate::train::StopSignal, seed: Option<u64>) -> Result<PathBuf> {
    let (mut run, config, resuming) = match &args.run.resume {
        Some(dir) => {
            let (run, mut config) = RunDir::open(dir)?;
            if config.task != task {
                return Err(Error::file(dir, None, format!("is a {} run, not {task}", config.task)));
            }
            let recorded = config.clone();
            apply_flags(&args, &mut config, true)?;
            (run, config, Some(recorded))
        }
        None => {
            let preset = match args.run.preset {
                Some(PresetName::Report) => crate::config::Preset::Report,
                _ => crate::config::Preset::Fast,
            };
            let mut config = TrainConfig::preset(task, preset);
            apply_flags(&args, &mut config, false)?;
            if let Some(seed) = seed {
                config.seed = seed;
            }
            let out = args
                .run
                .out
                .clone()
                .unwrap_or_else(|| PathBuf::from("runs").join(format!("{task}-{}-{}", config.seed, utc_stamp())));
            (RunDir::create(&out, &config)?, config, None)
        }
    };
    let checkpoint = run.path().join(crate::io::checkpoint::CHECKPOINT_FILE);
    if !task.has_goals() {
        let mut trainer = crate::train::flat::FlatTrainer::new(config.clone(), HalfCheetahEnv::new);
        if let Some(recorded) = resuming {
            if checkpoint.exists() {
                trainer.restore(&checkpoint)?;
            }
            let done = trainer.evaluations() * config.eval_every;
            if config.steps < done {
                return Err(Error(format!("--steps {}: the run has already trained {done} steps", config.steps)));
            }
            run.truncate_progress(trainer.evaluations())?;
            run.update_config(&config, &recorded)?;
        }
        println!("run: {}", run.path().display());
        let evaluations = config.steps / config.eval_every;
        let mut progress = Progress::new(evaluations, 1, trainer.evaluations());
        let result = crate::train::parallel::install(config.threads, || trainer.train(&run, &mut progress, stop));
        progress.finish();
        return result.and_then(|()| write_curve(&run)).map(|()| run.path().to_path_buf());
    }
    let mut trainer = crate::train::goal::HerTrainer::new(config.clone())?;
    if let Some(recorded) = resuming {
        if checkpoint.exists() {
            trainer.restore(&checkpoint)?;
        }
        if config.epochs < trainer.epoch() {
            let done = trainer.epoch();
            return Err(Error(format!("--epochs {}: the run has already trained {done} epochs", config.epochs)));
        }
        run.truncate_progress(trainer.epoch())?;
        run.update_config(&config, &recorded)?;
    }
    println!("run: {}", run.path().display());
    let mut progress = Progress::new(config.epochs, config.cycles_per_epoch, trainer.epoch());
    let result = crate::train::parallel::install(config.threads, || trainer.train(&run, &mut progress, stop));
    progress.finish();
    println!("{}", trainer.profile().summary());
    result.and_then(|()| write_curve(&run)).map(|()| run.path().to_path_buf())
}

/// Draws the run's learning curve into `curve.svg` beside its `progress.csv`.
fn write_curve(run: &RunDir) -> Result<()> {
    if run.path().join(crate::io::run_dir::PROGRESS_FILE).exists() {
        let out = run.path().join("curve.svg");
        crate::view::plot::plot_runs(&[run.path().to_path_buf()], &[], &out)?;
        println!("curve: {}", out.display());
    }
    Ok(())
}

/// Goal heights above the table (m) that `agent eval` reports success between: on the table (exactly 0),
/// then three equal bands up to the 0.45 m of gymnasium-robotics' air goals. The last edge sits a hair above
/// 0.45 because a goal drawn just under 0.45 m can round to 0.45 once the table height is subtracted in f32.
const GOAL_HEIGHT_BANDS: [f32; 5] = [0.0, 0.001, 0.15, 0.30, 0.4501];

fn eval(args: EvalArgs) -> Result<()> {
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
    let physics = config.fetch_physics();
    let probe = FetchEnv::with_physics(sim::FetchTask::new(kind), physics.clone());
    let threads = all_cores();
    let evaluation = crate::train::parallel::install(threads, || {
        crate::train::goal::evaluate(&agent, kind, &physics, args.episodes as usize, threads, args.seed)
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
            println!(
                "{label}: success_rate {:.3} over {} episodes, critic's start value {:.1}",
                band.success_rate, band.episodes, band.mean_start_value
            );
        }
        // Past mean + clip * std the observation normaliser clips, so the networks cannot tell higher apart.
        let (mean, std) = (agent.obs_norm.mean(), agent.obs_norm.std());
        let seen_up_to = |i: usize| mean[i] + config.norm_clip * std[i] - probe.height_offset();
        println!(
            "heights the clipped observation tells apart, above the table: gripper up to {:.2} m, block up to {:.2} m",
            seen_up_to(sim::fetch::OBS_GRIPPER_POS + 2),
            seen_up_to(sim::fetch::OBS_OBJECT_POS + 2)
        );
    }
    println!("mean_return: {:.3}", evaluation.mean_return());
    println!("success_rate: {:.3}", evaluation.success_rate());
    Ok(())
}

/// Why a command did not succeed.
#[derive(Debug)]
pub enum RunError {
    /// Bad usage (unknown subcommand or flag, a value out of range); clap prints it and exits with 2.
    Usage(clap::Error),
    /// The command failed; `main` prints the one-line message and exits with 1.
    Failed(Error),
}

impl From<Error> for RunError {
    fn from(e: Error) -> Self {
        RunError::Failed(e)
    }
}

/// Parses `args` and runs the subcommand.
pub fn run<I, T>(args: I) -> Result<(), RunError>
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let parsed = with_defaults_in_help(<Cli as clap::CommandFactory>::command())
        .try_get_matches_from(args)
        .and_then(|m| <Cli as clap::FromArgMatches>::from_arg_matches(&m));
    let cli = match parsed {
        Ok(cli) => cli,
        Err(e) if e.use_stderr() => return Err(RunError::Usage(e)),
        Err(e) => {
            // --help and --version.
            print!("{e}");
            return Ok(());
        }
    };
    dispatch(cli).map_err(RunError::Failed)
}

/// Adds each training setting's defaults to its help, read from [`TrainConfig::preset`] for the task
/// (`[default: X]`, and `--preset report`'s where it differs), so that `--help` cannot drift from them.
fn with_defaults_in_help(cli: clap::Command) -> clap::Command {
    let ids: Vec<String> = setting_args().get_arguments().map(|a| a.get_id().to_string()).collect();
    let mut cli = cli;
    for task in Task::ALL {
        let fast = serde_json::to_value(TrainConfig::preset(task, crate::config::Preset::Fast)).unwrap_or_default();
        let report = serde_json::to_value(TrainConfig::preset(task, crate::config::Preset::Report)).unwrap_or_default();
        cli = cli.mut_subcommand(task.name(), |sub| {
            ids.iter().fold(sub, |sub, id| {
                let (f, r) = (setting_value(&fast, id), setting_value(&report, id));
                let Some(f) = f else { return sub };
                let note = match r {
                    Some(r) if r != f => format!("[default: {f}; --preset report: {r}]"),
                    _ => format!("[default: {f}]"),
                };
                sub.mut_arg(id, |arg| {
                    let help = arg.get_help().map(|h| h.to_string()).unwrap_or_default();
                    arg.help(format!("{help} {note}"))
                })
            })
        });
    }
    cli
}

fn dispatch(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Reach(args) => train(Task::Reach, args),
        Command::Push(args) => train(Task::Push, args),
        Command::PickPlace(args) => train(Task::PickPlace, args),
        Command::Slide(args) => train(Task::Slide, args),
        Command::HalfCheetah(args) => train(Task::HalfCheetah, args),
        Command::Eval(args) => eval(args),
        Command::Rollout(args) => rollout(args),
        Command::Expert(args) => expert(args),
        Command::Plot(args) => {
            crate::view::plot::plot_runs(&args.runs, &args.references, &args.out)?;
            println!("wrote {}", args.out.display());
            Ok(())
        }
        Command::Replay(args) => replay(args),
        Command::Crosscheck(args) => crosscheck(args),
        Command::Bench(BenchCommand::Env(args)) => bench_env(args),
        Command::Bench(BenchCommand::Updates(args)) => bench_updates(args),
    }
}

fn rollout(args: RolloutArgs) -> Result<()> {
    let trace: Table = match args.env.fetch() {
        Some(kind) => {
            if args.no_reset_noise {
                return Err(Error("--no-reset-noise applies to --env half-cheetah only".into()));
            }
            let mut env = args.physics.env(kind)?;
            let actions = read_actions(&args.actions, env.action_dim())?;
            rollout_fetch(&mut env, args.seed, args.object, args.goal, &actions)?
        }
        None => {
            if args.object.is_some() || args.goal.is_some() {
                return Err(Error("--object and --goal apply to the Fetch tasks only".into()));
            }
            let mut env = HalfCheetahEnv::new();
            let actions = read_actions(&args.actions, env.action_dim())?;
            crate::check::rollout::rollout_cheetah(&mut env, args.seed, !args.no_reset_noise, &actions)?
        }
    };
    trace.write(&args.out)?;
    println!("wrote {} rows to {}", trace.rows.len(), args.out.display());
    Ok(())
}

fn expert(args: ExpertArgs) -> Result<()> {
    let kind = args.env.fetch().ok_or_else(|| Error("--env half-cheetah has no scripted expert".into()))?;
    let mut env = args.physics.env(kind)?;
    let mut successes = 0u64;
    for i in 0..args.episodes {
        let seed = args.seed + i;
        let (_, success) = match args.env {
            Task::PickPlace => run_episode::<PickPlaceExpert>(&mut env, seed),
            Task::Push => run_episode::<PushExpert>(&mut env, seed),
            other => {
                return Err(Error(format!(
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
fn peak_memory_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

fn bench_env(args: BenchEnvArgs) -> Result<()> {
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

fn bench_updates(args: BenchUpdatesArgs) -> Result<()> {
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

fn crosscheck(args: CrosscheckArgs) -> Result<()> {
    let comparisons = crate::check::crosscheck::compare_all_fetch(&args.data, &args.physics.physics()?)?;
    if args.details {
        print!("{}", crate::check::crosscheck::fetch_details(&comparisons));
    }
    print!("{}", crate::check::crosscheck::fetch_report(&comparisons));
    println!();
    let cheetah = crate::check::crosscheck::compare_all_cheetah(&args.data)?;
    print!("{}", crate::check::crosscheck::cheetah_report(&cheetah));
    Ok(())
}

fn fetch_task_of(env: Task) -> Result<TaskKind> {
    env.fetch().ok_or_else(|| Error("the HTML replay shows the Fetch tasks only".into()))
}

fn replay(args: ReplayArgs) -> Result<()> {
    use crate::view::html::{replay_from_fetch_trace, write_replay_html};
    let data = match (&args.run, &args.trace) {
        (Some(run), _) => {
            let config = read_config(run)?;
            let (agent, kind) = crate::train::goal::GoalAgent::from_run(run, &config, args.checkpoint)?;
            if let Some(env) = args.env
                && env.fetch() != Some(kind)
            {
                return Err(Error::file(run, None, format!("is a {} run, not --env {env}", kind.name())));
            }
            let mut env = FetchEnv::with_physics(sim::FetchTask::new(kind), config.fetch_physics());
            let seeds: Vec<u64> = (0..args.episodes).map(|i| args.seed + i).collect();
            let table =
                crate::check::rollout::rollout_policy(&mut env, &seeds, |obs| agent.act(std::slice::from_ref(obs)));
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
    write_replay_html(&data, &args.html)?;
    println!("wrote {}", args.html.display());
    Ok(())
}
