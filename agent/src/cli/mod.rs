//! Argument parsing (clap) and the dispatch of every `agent` subcommand.

use crate::config::{Task, TrainConfig, setting_args, setting_value};
use crate::error::{Error, Result};
use clap::{Args, Parser, Subcommand};
use sim::{FetchEnv, Named, TaskKind};
use std::ffi::OsString;

mod bench;
mod check;
mod eval;
mod train;
mod view;

use bench::{BenchCommand, bench_env, bench_render, bench_updates};
use check::{CrosscheckArgs, ExpertArgs, RolloutArgs, crosscheck, expert, rollout};
use eval::{EvalArgs, ExportArgs, eval, export};
use train::{TrainArgs, train, train_with};
use view::{PlotArgs, ReplayArgs, replay};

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
    /// Write a run's policy alone (actor and normalisers, with config.json) as a folder that eval,
    /// replay and Python's load_policy read.
    Export(ExportArgs),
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
    /// Benchmarks: `env` (random-action physics), `updates` (TD3 updates) and `render` (frames).
    #[command(subcommand)]
    Bench(BenchCommand),
}

/// `--physics`, shared by the commands that step a Fetch task outside training.
#[derive(Args, Debug)]
struct PhysicsArg {
    /// What moves the Fetch gripper: `arm` (the simulated 7-joint arm behind MuJoCo's weld, the
    /// default) or `single-body` (the gripper alone, an approximation with the arm's effects fitted; faster).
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
    #[arg(long, value_name = "N", allow_negative_numbers = true, value_parser = crate::config::substeps_parser())]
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

/// All cores, capped at the two the update can use.
fn default_threads() -> u64 {
    std::thread::available_parallelism().map_or(1, |n| n.get().min(2) as u64)
}

/// All cores.
fn all_cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Why a command did not succeed.
#[derive(Debug)]
pub enum RunError {
    /// Bad usage (unknown subcommand or flag, a value out of range); clap prints it and exits with 2.
    Usage(clap::Error),
    /// A setting that parsed but is refused (out of range together with another, not used by the task,
    /// in conflict with a resumed run's record): `main` prints it as a failure and exits with 1; an
    /// embedder reports it as bad input.
    Setting(Error),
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
    dispatch(cli)
}

/// Trains as the command line `agent TASK FLAGS...` does, for an embedder (the Python package):
/// `args` are the task and its flags, parsed by the same parser, so every setting has its flag's name,
/// default and checks; `stop` ends the run at the next episode with a checkpoint, as Ctrl-C does; `on_row`
/// sees each row appended to `progress.csv`. Returns the run folders (one per seed of `--seeds`).
pub fn train_from_args(
    args: &[String],
    stop: &crate::train::StopSignal,
    on_row: Option<crate::io::run_dir::RowHook>,
) -> Result<Vec<std::path::PathBuf>, RunError> {
    let (task, args) = parse_training(args)?;
    train_with(task, args, stop, on_row, &train::RAPIER_ENVS)
}

/// The environments a run steps in place of rapier's task: their name, written to the run's
/// `config.json` as `env` (a resume must name the same), and the function that makes one.
pub struct GoalEnvSource<E> {
    /// What the environments are, e.g. a Gymnasium id.
    pub name: String,
    /// Makes one environment.
    pub make: crate::train::goal::MakeEnv<E>,
}

/// [`train_from_args`] on the environments of `envs`: the task (a goal task) gives the settings and
/// their defaults, `envs` the episodes.
pub fn train_from_args_on<E: crate::train::goal::HerEnv>(
    args: &[String],
    stop: &crate::train::StopSignal,
    on_row: Option<crate::io::run_dir::RowHook>,
    envs: &GoalEnvSource<E>,
) -> Result<Vec<std::path::PathBuf>, RunError> {
    let (task, args) = parse_training(args)?;
    let make_trainer = |config| crate::train::goal::HerTrainer::with_env(config, envs.make.clone());
    train_with(task, args, stop, on_row, &train::GoalEnvs { name: Some(&envs.name), make_trainer: &make_trainer })
}

/// Parses a training command line without its program name: the task and its flags.
fn parse_training(args: &[String]) -> Result<(Task, train::TrainArgs), RunError> {
    let argv = std::iter::once("agent".to_string()).chain(args.iter().cloned());
    let matches = with_defaults_in_help(<Cli as clap::CommandFactory>::command())
        .try_get_matches_from(argv)
        .and_then(|m| <Cli as clap::FromArgMatches>::from_arg_matches(&m))
        .map_err(RunError::Usage)?;
    matches.command.into_training().map_err(|_| {
        let tasks = "reach, push, pick-place, slide, half-cheetah";
        RunError::Setting(Error(format!("not a training task (expected one of: {tasks})")))
    })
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

fn dispatch(cli: Cli) -> Result<(), RunError> {
    let command = match cli.command.into_training() {
        Ok((task, args)) => return train(task, args),
        Err(command) => command,
    };
    match *command {
        Command::Reach(_) | Command::Push(_) | Command::PickPlace(_) | Command::Slide(_) | Command::HalfCheetah(_) => {
            unreachable!("into_training takes the training commands")
        }
        Command::Eval(args) => eval(args),
        Command::Export(args) => export(args),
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
        Command::Bench(BenchCommand::Render(args)) => bench_render(args),
    }
    .map_err(RunError::Failed)
}

impl Command {
    /// The task and flags of a training command; any other command back as it is.
    fn into_training(self) -> std::result::Result<(Task, TrainArgs), Box<Command>> {
        match self {
            Command::Reach(args) => Ok((Task::Reach, args)),
            Command::Push(args) => Ok((Task::Push, args)),
            Command::PickPlace(args) => Ok((Task::PickPlace, args)),
            Command::Slide(args) => Ok((Task::Slide, args)),
            Command::HalfCheetah(args) => Ok((Task::HalfCheetah, args)),
            other => Err(Box::new(other)),
        }
    }
}

fn fetch_task_of(env: Task) -> Result<TaskKind> {
    env.fetch().ok_or_else(|| Error("the HTML replay shows the Fetch tasks only".into()))
}
