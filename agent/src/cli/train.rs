//! `agent reach | push | pick-place | slide | half-cheetah`: the training flags, merged into a
//! [`TrainConfig`], and the runs they start (one, or one per seed with its summary table).

use super::RunError;
use crate::config::{CHEETAH_ONLY, GOAL_ONLY, Task, TrainConfig, at_least, flag_of, setting_args, setting_value};
use crate::error::{Error, Result};
use crate::io::csv::Table;
use crate::io::run_dir::{Progress, RowHook, RunDir};
use crate::train::goal::{HerEnv, HerTrainer};
use clap::{Args, ValueEnum};
use sim::{FetchEnv, HalfCheetahEnv};
use std::path::PathBuf;

/// Training flags: the run's own (folder, resume, preset, seeds), then every setting of [`TrainConfig`]
/// (and its TD3 part), which declares each flag once; a flag overrides the task's default, and all are
/// written to the run's `config.json`.
#[derive(Args, Debug, Default, Clone)]
pub(super) struct RunFlags {
    /// Run folder [runs/<task>-<seed>-<utc time>].
    #[arg(long, conflicts_with = "resume")]
    pub(super) out: Option<PathBuf>,
    /// Continue the run in this folder from its last checkpoint. Other flags must agree with its config,
    /// except its length: `--epochs` (`--steps` for half-cheetah) may extend a run, even a finished one.
    #[arg(long)]
    pub(super) resume: Option<PathBuf>,
    /// Defaults to start from: `fast` (the HER authors' settings on the report's schedule, see
    /// docs/design.md) or `report` (Table 1 and section 2.2 of the report exactly) [fast]
    #[arg(long, value_enum, conflicts_with = "resume")]
    pub(super) preset: Option<PresetName>,
    /// Several seeds, comma-separated: one run each, one after another (each in `--out DIR/seed-S`, or
    /// its own default folder), then a table of their median and range.
    #[arg(long, value_delimiter = ',', num_args = 1.., conflicts_with = "resume", allow_negative_numbers = true)]
    #[arg(value_parser = at_least::<u64>(0))]
    pub(super) seeds: Option<Vec<u64>>,
}

/// [`RunFlags`] and the parsed setting flags, applied to a [`TrainConfig`] by [`apply_flags`].
#[derive(Debug, Default, Clone)]
pub(super) struct TrainArgs {
    pub(super) run: RunFlags,
    pub(super) settings: clap::ArgMatches,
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
    pub(super) fn given(&self) -> Vec<String> {
        setting_args()
            .get_arguments()
            .map(|a| a.get_id().to_string())
            .filter(|id| self.settings.value_source(id) == Some(clap::parser::ValueSource::CommandLine))
            .collect()
    }

    pub(super) fn gives(&self, id: &str) -> bool {
        self.settings.value_source(id) == Some(clap::parser::ValueSource::CommandLine)
    }
}

/// Presets on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(super) enum PresetName {
    /// Baselines' HER settings on the report's schedule (the default).
    Fast,
    /// The report's settings exactly.
    Report,
}

/// The settings that only say how long a run trains: `--resume` may change them, since nothing else
/// depends on them (a run extended from N to M epochs equals one started with M).
pub(super) const RUN_LENGTH: [&str; 2] = ["epochs", "steps"];

/// Applies the given flags to `config`. With `strict`, a flag that differs from `config` is an error
/// (resuming a run must not change it), except the run's length ([`RUN_LENGTH`]).
pub(super) fn apply_flags(args: &TrainArgs, config: &mut TrainConfig, strict: bool) -> Result<()> {
    // Flags a task does not use are refused rather than silently ignored.
    if !config.task.has_goals() {
        if let Some(id) = GOAL_ONLY.iter().find(|id| args.gives(id)) {
            return Err(Error(format!(
                "{} applies to the goal tasks (reach, push, pick-place, slide), not half-cheetah, which trains \
                 for --steps with one update per step",
                flag_of(id)
            )));
        }
    } else if let Some(id) = CHEETAH_ONLY.iter().find(|id| args.gives(id)) {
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
pub(super) fn utc_stamp() -> String {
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

pub(super) fn train(task: Task, args: TrainArgs) -> Result<(), RunError> {
    let stop = crate::train::StopSignal::new();
    let on_ctrl_c = stop.clone();
    let _ = ctrlc::set_handler(move || on_ctrl_c.stop());
    train_with(task, args, &stop, None, &RAPIER_ENVS).map(|_| ())
}

/// The run (or, with `--seeds`, the runs one after another, then their table) of `args`, until `stop`;
/// `on_row` sees each row of each run's `progress.csv`. Returns the run folders.
/// The environments a goal-task run steps: their name for `config.json` (`None`: rapier's task, the
/// config's own) and the trainer on them for a config.
pub(super) struct GoalEnvs<'a, E: HerEnv> {
    pub(super) name: Option<&'a str>,
    pub(super) make_trainer: &'a dyn Fn(TrainConfig) -> Result<HerTrainer<E>>,
}

/// Rapier's Fetch tasks, as `agent` trains them.
pub(super) const RAPIER_ENVS: GoalEnvs<'static, FetchEnv> = GoalEnvs { name: None, make_trainer: &HerTrainer::new };

pub(super) fn train_with<E: HerEnv>(
    task: Task,
    args: TrainArgs,
    stop: &crate::train::StopSignal,
    on_row: Option<RowHook>,
    envs: &GoalEnvs<'_, E>,
) -> Result<Vec<PathBuf>, RunError> {
    let Some(seeds) = args.run.seeds.clone() else {
        return train_one(task, args, stop, None, on_row, envs).map(|run| vec![run]);
    };
    if seeds.is_empty() {
        return Err(RunError::Setting(Error("--seeds needs at least one seed".into())));
    }
    let mut runs = Vec::with_capacity(seeds.len());
    for &seed in &seeds {
        let mut one = args.clone();
        one.run.seeds = None;
        one.run.out = args.run.out.as_ref().map(|dir| dir.join(format!("seed-{seed}")));
        runs.push((seed, train_one(task, one, stop, Some(seed), on_row.clone(), envs)?));
        if stop.is_stopped() {
            break;
        }
    }
    print!("{}", seeds_summary(&runs, args.settings.get_one::<f64>("stop_at_success").copied())?);
    Ok(runs.into_iter().map(|(_, run)| run).collect())
}

/// The multi-seed table: each seed's last epoch, its success (or return) there and, with
/// `--stop-at-success`, when it first got there; then the median and range of each column.
pub(super) fn seeds_summary(runs: &[(u64, PathBuf)], target: Option<f64>) -> Result<String> {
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

/// One training run on `envs` (goal tasks); `seed` (from `--seeds`) overrides the config's; `on_row`
/// sees its progress rows.
pub(super) fn train_one<E: HerEnv>(
    task: Task,
    args: TrainArgs,
    stop: &crate::train::StopSignal,
    seed: Option<u64>,
    on_row: Option<RowHook>,
    envs: &GoalEnvs<'_, E>,
) -> Result<PathBuf, RunError> {
    if let (Some(name), false) = (envs.name, task.has_goals()) {
        return Err(RunError::Setting(Error(format!(
            "{name} cannot train {task}: only the goal tasks train on another env"
        ))));
    }
    let (run, config, resuming) = match &args.run.resume {
        Some(dir) => {
            let (run, mut config) = RunDir::open(dir)?;
            if config.task != task {
                return Err(RunError::Setting(Error::file(dir, None, format!("is a {} run, not {task}", config.task))));
            }
            if config.env.as_deref() != envs.name {
                let on = |env: Option<&str>| env.map_or("rapier's task".to_string(), |e| format!("env {e}"));
                let message = format!("is a run on {}, not on {}", on(config.env.as_deref()), on(envs.name));
                return Err(RunError::Setting(Error::file(dir, None, message)));
            }
            let recorded = config.clone();
            apply_flags(&args, &mut config, true).map_err(RunError::Setting)?;
            (run, config, Some(recorded))
        }
        None => {
            let preset = match args.run.preset {
                Some(PresetName::Report) => crate::config::Preset::Report,
                _ => crate::config::Preset::Fast,
            };
            let mut config = TrainConfig::preset(task, preset);
            apply_flags(&args, &mut config, false).map_err(RunError::Setting)?;
            if let Some(seed) = seed {
                config.seed = seed;
            }
            config.env = envs.name.map(str::to_string);
            let out = args
                .run
                .out
                .clone()
                .unwrap_or_else(|| PathBuf::from("runs").join(format!("{task}-{}-{}", config.seed, utc_stamp())));
            (RunDir::create(&out, &config)?, config, None)
        }
    };
    let mut run = run.with_row_hook(on_row);
    let checkpoint = run.path().join(crate::io::checkpoint::CHECKPOINT_FILE);
    if !task.has_goals() {
        let mut trainer = crate::train::flat::FlatTrainer::new(config.clone(), HalfCheetahEnv::new);
        if let Some(recorded) = resuming {
            if checkpoint.exists() {
                trainer.restore(&checkpoint)?;
            }
            let done = trainer.evaluations() * config.eval_every;
            if config.steps < done {
                let message = format!("--steps {}: the run has already trained {done} steps", config.steps);
                return Err(RunError::Setting(Error(message)));
            }
            run.truncate_progress(trainer.evaluations())?;
            run.update_config(&config, &recorded)?;
        }
        println!("run: {}", run.path().display());
        let evaluations = config.steps / config.eval_every;
        let mut progress = Progress::new(evaluations, 1, trainer.evaluations());
        let result = crate::train::parallel::install(config.threads, || trainer.train(&run, &mut progress, stop));
        progress.finish();
        return Ok(result.and_then(|()| write_curve(&run)).map(|()| run.path().to_path_buf())?);
    }
    // What the trainer refuses is a setting or an env that does not fit the task.
    let mut trainer = (envs.make_trainer)(config.clone()).map_err(RunError::Setting)?;
    if let Some(recorded) = resuming {
        if checkpoint.exists() {
            trainer.restore(&checkpoint)?;
        }
        if config.epochs < trainer.epoch() {
            let done = trainer.epoch();
            let message = format!("--epochs {}: the run has already trained {done} epochs", config.epochs);
            return Err(RunError::Setting(Error(message)));
        }
        run.truncate_progress(trainer.epoch())?;
        run.update_config(&config, &recorded)?;
    }
    println!("run: {}", run.path().display());
    let mut progress = Progress::new(config.epochs, config.cycles_per_epoch, trainer.epoch());
    let result = crate::train::parallel::install(config.threads, || trainer.train(&run, &mut progress, stop));
    progress.finish();
    println!("{}", trainer.profile().summary());
    Ok(result.and_then(|()| write_curve(&run)).map(|()| run.path().to_path_buf())?)
}

/// Draws the run's learning curve into `curve.svg` beside its `progress.csv`.
pub(super) fn write_curve(run: &RunDir) -> Result<()> {
    if run.path().join(crate::io::run_dir::PROGRESS_FILE).exists() {
        let out = run.path().join("curve.svg");
        crate::view::plot::plot_runs(&[run.path().to_path_buf()], &[], &out)?;
        println!("curve: {}", out.display());
    }
    Ok(())
}
