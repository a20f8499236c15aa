//! Every hyper-parameter of a training run, in one struct with a default and a doc comment each (as
//! CleanRL does). It is written to the run's `config.json` and is what `--resume` and `agent eval` read.

use crate::learn::td3::Td3Config;
use serde::ser::{SerializeStruct, Serializer};
use serde::{Deserialize, Serialize};
use sim::{Named, TaskKind};

/// What `agent` trains on: the four Fetch tasks and the half-cheetah. Written to `config.json` by its
/// command-line name (`pick-place`, `half-cheetah`, ...).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Task {
    /// FetchReach.
    Reach,
    /// FetchPush.
    Push,
    /// FetchPickAndPlace.
    PickPlace,
    /// FetchSlide.
    Slide,
    /// The planar half-cheetah.
    HalfCheetah,
}

impl Task {
    /// Every task, in the order the command line lists them.
    pub const ALL: [Task; 5] = [Task::Reach, Task::Push, Task::PickPlace, Task::Slide, Task::HalfCheetah];

    /// The Fetch task, or `None` for the half-cheetah.
    pub fn fetch(self) -> Option<TaskKind> {
        match self {
            Task::Reach => Some(TaskKind::Reach),
            Task::Push => Some(TaskKind::Push),
            Task::PickPlace => Some(TaskKind::PickAndPlace),
            Task::Slide => Some(TaskKind::Slide),
            Task::HalfCheetah => None,
        }
    }

    /// Whether it is a goal task (trained with HER), that is a Fetch task.
    pub fn has_goals(self) -> bool {
        self.fetch().is_some()
    }

    /// Whether the task uses the setting `id` (a field of [`TrainConfig`] or of its TD3 part): the goal
    /// tasks use all but [`CHEETAH_ONLY`], the half-cheetah all but [`GOAL_ONLY`]. A setting a task does
    /// not use is refused as a flag and left out of its `config.json`.
    pub fn uses(self, id: &str) -> bool {
        let others: &[&str] = if self.has_goals() { &CHEETAH_ONLY } else { &GOAL_ONLY };
        !others.contains(&id)
    }
}

/// The settings that only the goal tasks use. (`--stop-at-success` and `--grasped-starts` apply to goal
/// tasks too, but are kept everywhere: [`TrainConfig::validate`] refuses them with messages of their own.)
pub const GOAL_ONLY: [&str; 13] = [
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

/// The settings that only the half-cheetah uses.
pub const CHEETAH_ONLY: [&str; 2] = ["steps", "eval_every"];

impl std::fmt::Display for Task {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl sim::Named for Task {
    const WHAT: &'static str = "task";
    const VALUES: &'static [Self] = &Task::ALL;

    /// The command-line name, also the subcommand that trains it.
    fn name(self) -> &'static str {
        match self.fetch() {
            Some(kind) => kind.name(),
            None => "half-cheetah",
        }
    }
}

impl std::str::FromStr for Task {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::from_name(s)
    }
}

/// The settings of one training run.
///
/// This is the one declaration of each setting: its type, its doc comment (which is also its flag's
/// help) and its flag (`#[arg]`). [`TrainConfig::preset`] gives the defaults, [`TrainConfig::validate`]
/// the ranges, and `agent`'s `--help` shows each task's and preset's default from them.
///
/// Serialised (to `config.json`), it holds only the settings its task uses ([`Task::uses`]). A file
/// without the others takes for them the values every run of its task holds; one with them (runs saved
/// before they were left out) loads as well.
#[derive(Debug, Clone, PartialEq, Deserialize, clap::Args)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// The task trained on.
    #[arg(skip = Task::Reach)]
    pub task: Task,
    /// Seed of everything: networks, environments, exploration, replay sampling.
    #[arg(long, required = false, conflicts_with = "seeds", allow_negative_numbers = true)]
    #[arg(value_parser = at_least::<u64>(0))]
    pub seed: u64,
    /// Goal tasks: epochs to train (report: 2 for reach, 100 for pick-and-place).
    #[serde(default = "not_written::epochs")]
    #[arg(long, required = false, allow_negative_numbers = true, value_parser = at_least::<usize>(1))]
    pub epochs: usize,
    /// Goal tasks: cycles per epoch (report: 50; reach defaults to 10).
    #[serde(default = "not_written::cycles_per_epoch")]
    #[arg(long = "cycles", required = false, allow_negative_numbers = true, value_parser = at_least::<usize>(1))]
    pub cycles_per_epoch: usize,
    /// Goal tasks: episodes per cycle (report: 16).
    #[serde(default = "not_written::episodes_per_cycle")]
    #[arg(long, required = false, allow_negative_numbers = true, value_parser = at_least::<usize>(1))]
    pub episodes_per_cycle: usize,
    /// Goal tasks: optimisation steps P per collected episode (report: 40).
    #[serde(default = "not_written::updates_per_episode")]
    #[arg(long, required = false, allow_negative_numbers = true, value_parser = at_least::<usize>(0))]
    pub updates_per_episode: usize,
    /// Cheetah: environment steps to train (report: 200,000).
    #[serde(default = "not_written::steps")]
    #[arg(long, required = false, allow_negative_numbers = true, value_parser = at_least::<usize>(1))]
    pub steps: usize,
    /// Cheetah: environment steps between evaluations (TD3 protocol: 5,000).
    #[serde(default = "not_written::eval_every")]
    #[arg(long, required = false, allow_negative_numbers = true, value_parser = at_least::<usize>(1))]
    pub eval_every: usize,
    /// First environment steps with uniformly random actions ("random start"; report: 25,000).
    #[arg(long, required = false, allow_negative_numbers = true, value_parser = at_least::<usize>(0))]
    pub random_steps: usize,
    /// Episodes per evaluation with the deterministic policy (report: 10).
    #[arg(long, required = false, allow_negative_numbers = true, value_parser = at_least::<usize>(1))]
    pub eval_episodes: usize,
    /// HER: relabelled goals per real transition, `future` strategy (report: k = 4).
    #[serde(default = "not_written::her_k")]
    #[arg(long, required = false, allow_negative_numbers = true, value_parser = at_least::<usize>(0))]
    pub her_k: usize,
    /// Replay capacity in transitions (1e6).
    #[arg(long, required = false, allow_negative_numbers = true, value_parser = at_least::<usize>(1))]
    pub buffer_size: usize,
    /// Mini-batch size N (report: 256; 128 with HER).
    #[arg(long, required = false, allow_negative_numbers = true, value_parser = at_least::<usize>(1))]
    pub batch_size: usize,
    /// Normaliser floor eps of sigma (report: 1e-2).
    #[serde(default = "not_written::norm_eps")]
    #[arg(long, required = false, allow_negative_numbers = true)]
    pub norm_eps: f32,
    /// Normaliser clip z (report: 5).
    #[serde(default = "not_written::norm_clip")]
    #[arg(long, required = false, allow_negative_numbers = true)]
    pub norm_clip: f32,
    /// Environments stepped in lockstep, their actions computed in one forward pass. Episodes are
    /// collected this many at a time, followed by their `updates_per_episode` updates each.
    #[serde(default = "not_written::envs")]
    #[arg(long, required = false, allow_negative_numbers = true, value_parser = at_least::<usize>(1))]
    pub envs: usize,
    /// Worker threads for rollouts and updates (1 or 2 are used by the update).
    #[arg(long, required = false, allow_negative_numbers = true, value_parser = at_least::<usize>(1))]
    pub threads: usize,
    /// Goal tasks: also save the replay buffer with each checkpoint, so that a resumed run continues
    /// exactly as an uninterrupted one (costs disk: about 0.2 KB per stored transition).
    #[serde(default)]
    #[arg(long, required = false, num_args = 0..=1, default_missing_value = "true", action = clap::ArgAction::Set)]
    pub save_buffer: bool,
    /// Goal tasks: stop after the first epoch whose evaluation success rate reaches this (the
    /// end-to-end benchmark's rule); `None` trains all `epochs`.
    #[serde(default)]
    #[arg(long, value_name = "X", allow_negative_numbers = true)]
    pub stop_at_success: Option<f64>,
    /// Pick-and-place: share of training episodes that start with the block already in the gripper
    /// (the scripted expert grasps it, then the episode starts; evaluation always starts from the task's
    /// reset). The HER paper starts half of its pick-and-place training episodes that way.
    #[serde(default)]
    #[arg(long, required = false, value_name = "P", allow_negative_numbers = true)]
    pub grasped_starts: f32,
    /// Goal tasks: draw replayed episodes by the rank of how rare their achieved-goal trajectory is,
    /// with weight `rank^X` (MEP's rank-based prioritisation, Zhao, Sun and Tresp 2019, is X = 1; 0
    /// draws uniformly, as HER does). The fast preset uses 1 for push and slide and 0 for the other
    /// tasks. See `HerBuffer::refresh_priorities`.
    #[serde(default)]
    #[arg(long, required = false, value_name = "X", allow_negative_numbers = true)]
    pub rarity_priority: f32,
    /// Goal tasks: what moves the gripper, `arm` (the simulated 7-joint arm, `sim::fetch_robot`, the
    /// default) or `single-body` (the gripper alone, an approximation with the arm's effects fitted; faster). Training, evaluation and replay
    /// use the run's; a `config.json` without it is a run from before the arm, on `single-body` (a run's `gripper` is read as `single-body`, its earlier name).
    #[serde(default = "physics_before_the_arm", deserialize_with = "by_name::deserialize")]
    #[arg(long, required = false, value_name = "PHYSICS", value_parser = parse_physics)]
    pub physics: sim::PhysicsModel,
    /// Goal tasks: how the contacts are solved, `with-weld` (in one joint-space problem with the arm's
    /// weld, MuJoCo's way, the arm's default; see docs/arm-physics.md) or `rapier` (rapier's solver
    /// after the weld's; the single-body model's only one). A `config.json` without it is a run on
    /// `rapier`, from before the field.
    #[serde(default = "contacts_before_the_weld", deserialize_with = "by_name::deserialize")]
    #[arg(long, required = false, value_name = "SOLVE", value_parser = parse_contacts)]
    pub contacts: sim::ContactSolve,
    /// Goal tasks: physics steps per action, each of 40 ms / N. MuJoCo's Fetch tasks take 20 of 2 ms,
    /// which replay closer to MuJoCo and step about half as fast (docs/arm-physics.md): the arm
    /// takes 10, except on slide, whose strike is chaotic, where it takes MuJoCo's 20; the single-body
    /// model takes 4. A `config.json` without it ran its model's default.
    #[serde(default)]
    #[arg(long, required = false, value_name = "N", allow_negative_numbers = true, value_parser = substeps_parser())]
    pub substeps: Option<usize>,
    /// The environment the run stepped in place of rapier's task (a Gymnasium id, given to the Python
    /// package's `train(env=...)`), the task giving the settings only; absent for rapier's own task.
    /// Not a flag: `agent` trains rapier's tasks.
    #[serde(default)]
    #[arg(skip)]
    pub env: Option<String>,
    /// TD3 (or DDPG) hyper-parameters.
    #[command(flatten)]
    pub td3: Td3Config,
}

/// The physics steps per action a new run of `task` on `model` takes: the task's on a Fetch task
/// ([`sim::FetchPhysics::default_substeps`], MuJoCo's 20 for slide on the arm), the model's otherwise.
pub(crate) fn default_substeps(task: Task, model: sim::PhysicsModel) -> usize {
    match task.fetch() {
        Some(kind) => sim::FetchPhysics::default_substeps(kind, model),
        None => sim::FetchPhysics::of_model(model).substeps,
    }
}

/// The physics of runs saved before `physics` existed, which all trained on the single-body model.
fn physics_before_the_arm() -> sim::PhysicsModel {
    sim::PhysicsModel::SingleBody
}

/// The contact solve of runs saved before `contacts` existed, which all trained on rapier's.
fn contacts_before_the_weld() -> sim::ContactSolve {
    sim::ContactSolve::Rapier
}

/// Parses `--physics` (`arm` or `single-body`), for every command that takes it.
pub(crate) fn parse_physics(s: &str) -> Result<sim::PhysicsModel, String> {
    s.parse()
}

/// Parses `--contacts` (`rapier` or `with-weld`), for every command that takes it.
pub(crate) fn parse_contacts(s: &str) -> Result<sim::ContactSolve, String> {
    s.parse()
}

/// The unsigned integer types a [`WholeNumber`] flag parses to.
pub(crate) trait WholeNumberType: Copy + Send + Sync + 'static {
    /// The largest value of the type.
    const MAX: u64;
    /// `n`, which is at most [`Self::MAX`].
    fn from_u64(n: u64) -> Self;
}

impl WholeNumberType for u64 {
    const MAX: u64 = u64::MAX;
    fn from_u64(n: u64) -> Self {
        n
    }
}

impl WholeNumberType for usize {
    const MAX: u64 = usize::MAX as u64;
    fn from_u64(n: u64) -> Self {
        n as usize
    }
}

impl WholeNumberType for u32 {
    const MAX: u64 = u32::MAX as u64;
    fn from_u64(n: u64) -> Self {
        n as u32
    }
}

/// The value parser of a whole-number flag between `min` and `max`. It parses what `u64`'s `FromStr`
/// parses; anything else (a negative number, a fraction, a word, a number out of range) is refused with
/// one line that names the flag and its range: `--episodes must be at least 1`, `--epochs must be a
/// whole number of at least 1`. Give the flag `allow_negative_numbers`, so that `-1` reaches it as a
/// value rather than as an unknown flag.
#[derive(Debug)]
pub(crate) struct WholeNumber<T> {
    min: u64,
    max: u64,
    value: std::marker::PhantomData<fn() -> T>,
}

// Written out: derived, they would need `T: Clone` and `T: Copy`.
impl<T> Clone for WholeNumber<T> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<T> Copy for WholeNumber<T> {}

/// A whole-number flag of at least `min`.
pub(crate) fn at_least<T: WholeNumberType>(min: u64) -> WholeNumber<T> {
    WholeNumber { min, max: T::MAX, value: std::marker::PhantomData }
}

/// A whole-number flag from `min` to `max`.
pub(crate) fn between<T: WholeNumberType>(min: u64, max: u64) -> WholeNumber<T> {
    WholeNumber { min, max: max.min(T::MAX), value: std::marker::PhantomData }
}

impl<T: WholeNumberType> WholeNumber<T> {
    /// The line that refuses `text` for `flag`.
    fn refusal(&self, flag: &str, text: &str) -> String {
        let unbounded = self.max == T::MAX;
        let range =
            if unbounded { format!("at least {}", self.min) } else { format!("between {} and {}", self.min, self.max) };
        let digits = text.strip_prefix('+').unwrap_or(text);
        if !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit()) {
            // A whole number out of range: below it, or above the largest value of the type.
            let too_large = digits.parse::<u128>().map_or(true, |n| n > u128::from(self.max));
            return if too_large && unbounded {
                format!("{flag} must be at most {}", self.max)
            } else {
                format!("{flag} must be {range}")
            };
        }
        match (self.min, unbounded) {
            (0, true) => format!("{flag} must be a whole number, 0 or more"),
            (_, true) => format!("{flag} must be a whole number of {range}"),
            _ => format!("{flag} must be a whole number {range}"),
        }
    }
}

impl<T: WholeNumberType> clap::builder::TypedValueParser for WholeNumber<T> {
    type Value = T;

    fn parse_ref(
        &self,
        _cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &std::ffi::OsStr,
    ) -> Result<T, clap::Error> {
        let text = value.to_string_lossy();
        match text.parse::<u64>() {
            Ok(n) if (self.min..=self.max).contains(&n) => Ok(T::from_u64(n)),
            _ => {
                let flag = arg.map_or("the value".to_string(), |a| match a.get_long() {
                    Some(long) => format!("--{long}"),
                    None => a.get_id().to_string(),
                });
                // A message of its own, printed as `error: <line>` without clap's context around it.
                Err(clap::Error::raw(
                    clap::error::ErrorKind::ValueValidation,
                    format!("{}\n", self.refusal(&flag, &text)),
                ))
            }
        }
    }
}

/// The value parser of `--substeps`: 1 to [`sim::MAX_SUBSTEPS`].
pub(crate) fn substeps_parser() -> WholeNumber<usize> {
    between(1, sim::MAX_SUBSTEPS as u64)
}

/// The physics that `--physics` and `--contacts` name, or the line that says why they do not go together.
pub(crate) fn physics_from_flags(
    model: sim::PhysicsModel,
    contacts: sim::ContactSolve,
) -> Result<sim::FetchPhysics, String> {
    sim::FetchPhysics::of_model_with(model, contacts)
        .map_err(|_| format!("--contacts {} applies to --physics arm", contacts.name()))
}

/// Serde for [`sim::Named`] settings: `config.json` stores them by their command-line names.
mod by_name {
    use serde::{Deserialize, Deserializer, Serialize, Serializer, de::Error};

    /// A setting serialised by its name.
    pub struct ByName<'a, T>(pub &'a T);

    impl<T: sim::Named> Serialize for ByName<'_, T> {
        fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
            serializer.serialize_str(self.0.name())
        }
    }

    pub fn deserialize<'de, T: sim::Named, D: Deserializer<'de>>(deserializer: D) -> Result<T, D::Error> {
        T::from_name(&String::deserialize(deserializer)?).map_err(D::Error::custom)
    }
}

/// The defaults of the settings that a `config.json` leaves out because its task does not use them: the
/// values that every run of that task holds (their flags are refused), from the preset of a task that
/// does not use them either, so that the file reads back as the config that wrote it. (`physics`,
/// `contacts` and `substeps` keep the defaults of goal-task runs saved before they existed; the
/// half-cheetah reads none of them.)
mod not_written {
    use super::{Task, TrainConfig};

    macro_rules! preset_values {
        ($task:ident: $($field:ident: $type:ty),* $(,)?) => {$(
            pub(super) fn $field() -> $type {
                TrainConfig::for_task(Task::$task).$field
            }
        )*};
    }

    // The goal tasks' settings, which the half-cheetah leaves out.
    preset_values!(HalfCheetah: epochs: usize, cycles_per_epoch: usize, episodes_per_cycle: usize,
        updates_per_episode: usize, her_k: usize, envs: usize, norm_eps: f32, norm_clip: f32);
    // The half-cheetah's, which the goal tasks leave out.
    preset_values!(Reach: steps: usize, eval_every: usize);
}

/// Serialises the named bindings (of a destructured struct) as the fields of a struct named `$name`,
/// leaving out those that `$task` does not use ([`Task::uses`]); `field as Wrapper` serialises
/// `Wrapper(field)`. The order is that of the list; the `Option`s after `; if_some` come last, written
/// only when they hold a value.
macro_rules! serialize_used_fields {
    (@value $field:ident) => {
        $field
    };
    (@value $field:ident $wrap:ident) => {
        $wrap($field)
    };
    ($serializer:expr, $name:literal, $task:expr; $($field:ident $(as $wrap:ident)?),* $(,)?
     $(; if_some $optional:ident)*) => {{
        let task: Task = $task;
        let len = 0 $(+ usize::from(task.uses(stringify!($field))))* $(+ usize::from($optional.is_some()))*;
        let mut out = $serializer.serialize_struct($name, len)?;
        $(
            if task.uses(stringify!($field)) {
                out.serialize_field(stringify!($field), &serialize_used_fields!(@value $field $($wrap)?))?;
            } else {
                out.skip_field(stringify!($field))?;
            }
        )*
        $(
            match $optional {
                Some(value) => out.serialize_field(stringify!($optional), value)?,
                None => out.skip_field(stringify!($optional))?,
            }
        )*
        out.end()
    }};
}

impl Serialize for TrainConfig {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use by_name::ByName;
        // Destructured, so that a new field cannot be left out of `config.json` by mistake.
        let TrainConfig {
            task,
            seed,
            epochs,
            cycles_per_epoch,
            episodes_per_cycle,
            updates_per_episode,
            steps,
            eval_every,
            random_steps,
            eval_episodes,
            her_k,
            buffer_size,
            batch_size,
            norm_eps,
            norm_clip,
            envs,
            threads,
            save_buffer,
            stop_at_success,
            grasped_starts,
            rarity_priority,
            physics,
            contacts,
            substeps,
            env,
            td3,
        } = self;
        let td3 = Td3Fields { td3, task: *task };
        serialize_used_fields!(serializer, "TrainConfig", *task;
            task, seed, epochs, cycles_per_epoch, episodes_per_cycle, updates_per_episode, steps, eval_every,
            random_steps, eval_episodes, her_k, buffer_size, batch_size, norm_eps, norm_clip, envs, threads,
            save_buffer, stop_at_success, grasped_starts, rarity_priority, physics as ByName, contacts as ByName,
            substeps, td3; if_some env)
    }
}

/// The TD3 part of a `config.json`: the fields of [`Td3Config`] (as its own `Serialize` writes them) that
/// the task uses.
struct Td3Fields<'a> {
    td3: &'a Td3Config,
    task: Task,
}

impl Serialize for Td3Fields<'_> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let Td3Config {
            hidden,
            actor_lr,
            critic_lr,
            discount,
            tau,
            policy_noise,
            noise_clip,
            policy_delay,
            exploration_noise,
            max_action,
            action_l2,
            clip_target,
            random_action_prob,
            algo,
        } = self.td3;
        serialize_used_fields!(serializer, "Td3Config", self.task;
            hidden, actor_lr, critic_lr, discount, tau, policy_noise, noise_clip, policy_delay, exploration_noise,
            max_action, action_l2, clip_target, random_action_prob, algo)
    }
}

/// A named set of defaults that a new run starts from (`--preset`); single flags then override it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Preset {
    /// The defaults: the report's algorithm and epoch structure with the HER authors' (baselines')
    /// settings for the goal tasks, which learn pick-and-place faster per wall-clock hour here.
    #[default]
    Fast,
    /// The report's settings exactly (Table 1, section 2.2; sfujim/TD3's learning rate).
    Report,
}

impl TrainConfig {
    /// The defaults for a task ([`Preset::Fast`]).
    pub fn for_task(task: Task) -> Self {
        Self::preset(task, Preset::Fast)
    }

    /// A task's settings under `preset`.
    ///
    /// Why the fast preset differs from the report on the goal tasks, measured side by side on
    /// pick-and-place with one thread each (docs/design.md, "The learner"): baselines' HER settings
    /// (learning rates 1e-3, discount 0.98, action penalty 1, targets clipped to the return range,
    /// 30 % uniformly random exploration actions with noise 0.2) at batch 256 learned faster with 10
    /// updates per episode than with 20, at the same wall time; the report's 40 updates of 128 cost the
    /// same as 20 of 256. The cheetah keeps TD3's protocol in both.
    pub fn preset(task: Task, preset: Preset) -> Self {
        let cheetah = !task.has_goals();
        let mut config = TrainConfig {
            task,
            seed: 0,
            epochs: if task == Task::Reach { 2 } else { 100 },
            // The report's epoch: 50 cycles (the fast preset shortens reach's below).
            cycles_per_epoch: 50,
            episodes_per_cycle: 16,
            updates_per_episode: 40,
            steps: 200_000,
            eval_every: 5_000,
            random_steps: 25_000,
            eval_episodes: 10,
            her_k: 4,
            buffer_size: 1_000_000,
            batch_size: if cheetah { 256 } else { 128 },
            norm_eps: 1e-2,
            norm_clip: 5.0,
            envs: if cheetah { 1 } else { 16 },
            threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
            save_buffer: false,
            stop_at_success: None,
            grasped_starts: 0.0,
            rarity_priority: 0.0,
            physics: sim::PhysicsModel::Arm,
            contacts: sim::ContactSolve::WithWeld,
            substeps: Some(default_substeps(task, sim::PhysicsModel::Arm)),
            env: None,
            td3: Td3Config::default(),
        };
        if preset == Preset::Fast && task == Task::Reach {
            // Reach is solved within a few cycles (success 1.0 after 5 cycles, measured): a 10-cycle
            // epoch keeps `agent reach --epochs 1` under a minute.
            config.cycles_per_epoch = 10;
        }
        if preset == Preset::Fast && !cheetah {
            // 100 and not 20: the first 20 evaluation episodes hold 13 goals on the table and 1 above 0.30 m
            // (half and a third are expected), so they read 0.95 for pick-and-place policies that succeed in
            // 0.83 of 100 fresh episodes and miss every goal that high. 100 cost under 1 % of an epoch.
            config.eval_episodes = 100;
            if task == Task::PickPlace {
                // Without them three seeds placed 1 of 48 goals more than 0.30 m up after 44 to 58
                // epochs: the critic read -1/(1-gamma) for such goals, because no stored episode had
                // lifted the block that high, so the actor got no gradient there and sat still. Held
                // blocks, moved by exploration, fill that gap.
                config.grasped_starts = 0.5;
                // The block and gripper heights have small standard deviations (the block mostly rests
                // on the table), so the report's clip of 5 hides heights above about 0.38 m (`agent
                // eval` prints where). With grasped starts and clip 5, goals above 0.30 m scored 0.56
                // after 14 epochs; with clip 10, 0.93 to 0.96 after 5 or 6 (docs/design.md, "The normaliser clip").
                config.norm_clip = 10.0;
                // A 100-episode evaluation read 0.95 for a policy that placed 0.94 of 500 fresh goals,
                // and `--stop-at-success` stops on one reading. 500 episodes cost 2.3 % of an epoch.
                config.eval_episodes = 500;
            }
            if task == Task::Push || task == Task::Slide {
                // With uniform replay push's seed 0 sat near a still block's 0.03 for 9 epochs and read
                // 0.36 at epoch 14; drawing the rare episodes (those in which the block moved) more often,
                // seeds 0, 1 and 2 read 0.95 or more at epochs 8, 7 and 8 (docs/results.md, Push). Every
                // slide run in docs/results.md since 2026-12-18 drew them so too.
                config.rarity_priority = 1.0;
            }
            config.batch_size = 256;
            config.updates_per_episode = 10;
            let td3 = &mut config.td3;
            td3.actor_lr = 1e-3;
            td3.critic_lr = 1e-3;
            td3.discount = 0.98;
            td3.action_l2 = 1.0;
            td3.clip_target = true;
            td3.random_action_prob = 0.3;
            td3.exploration_noise = 0.2;
        }
        config
    }

    /// The Fetch physics this run trains and is evaluated on (goal tasks).
    pub fn fetch_physics(&self) -> sim::FetchPhysics {
        let model = sim::FetchPhysics::of_model(self.physics);
        sim::FetchPhysics { contacts: self.contacts, substeps: self.substeps.unwrap_or(model.substeps), ..model }
    }

    /// Checks ranges; the message names the offending flag.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("--epochs", self.epochs),
            ("--cycles", self.cycles_per_epoch),
            ("--episodes-per-cycle", self.episodes_per_cycle),
            ("--steps", self.steps),
            ("--eval-every", self.eval_every),
            ("--eval-episodes", self.eval_episodes),
            ("--buffer-size", self.buffer_size),
            ("--batch-size", self.batch_size),
            ("--envs", self.envs),
            ("--threads", self.threads),
        ];
        for (flag, value) in positive {
            if value == 0 {
                return Err(format!("{flag} must be at least 1"));
            }
        }
        let unit = [("--tau", self.td3.tau), ("--discount", self.td3.discount)];
        for (flag, value) in unit {
            if !(value > 0.0 && value <= 1.0) {
                return Err(format!("{flag} must be in (0, 1], got {value}"));
            }
        }
        let non_negative = [
            ("--exploration-noise", self.td3.exploration_noise),
            ("--policy-noise", self.td3.policy_noise),
            ("--noise-clip", self.td3.noise_clip),
            ("--action-l2", self.td3.action_l2),
        ];
        for (flag, value) in non_negative {
            if !(value >= 0.0 && value.is_finite()) {
                return Err(format!("{flag} must be a non-negative number, got {value}"));
            }
        }
        for (flag, value) in [("--actor-lr", self.td3.actor_lr), ("--critic-lr", self.td3.critic_lr)] {
            if !(value > 0.0 && value.is_finite()) {
                return Err(format!("{flag} must be positive, got {value}"));
            }
        }
        let p = self.td3.random_action_prob;
        if !(0.0..=1.0).contains(&p) {
            return Err(format!("--random-action-prob must be in [0, 1], got {p}"));
        }
        if !(self.norm_eps > 0.0 && self.norm_clip > 0.0) {
            return Err("--norm-eps and --norm-clip must be positive".into());
        }
        let x = self.rarity_priority;
        if !(x >= 0.0 && x.is_finite()) {
            return Err(format!("--rarity-priority must be a non-negative number, got {x}"));
        }
        let g = self.grasped_starts;
        if !(0.0..=1.0).contains(&g) {
            return Err(format!("--grasped-starts must be in [0, 1], got {g}"));
        }
        if g > 0.0 && self.task != Task::PickPlace {
            return Err(format!(
                "--grasped-starts applies to pick-place only (the gripper is blocked or absent in {})",
                self.task
            ));
        }
        if let Some(target) = self.stop_at_success {
            if !self.task.has_goals() {
                return Err("--stop-at-success applies to the goal tasks (the half-cheetah has no success rate)".into());
            }
            if !(target > 0.0 && target <= 1.0) {
                return Err(format!("--stop-at-success must be in (0, 1], got {target}"));
            }
        }
        physics_from_flags(self.physics, self.contacts)?;
        if let Some(n) = self.substeps {
            self.fetch_physics().with_substeps(n).map_err(|e| format!("--substeps {e}"))?;
        }
        if self.td3.policy_delay == 0 {
            return Err("--policy-delay must be at least 1".into());
        }
        if self.td3.hidden.is_empty() || self.td3.hidden.contains(&0) {
            return Err("--hidden needs one or more positive layer widths".into());
        }
        Ok(())
    }
}

/// The setting flags alone, as [`TrainConfig`] declares them.
pub fn setting_args() -> clap::Command {
    <TrainConfig as clap::Args>::augment_args(clap::Command::new("settings"))
}

/// The `--flag` of a setting's id.
pub fn flag_of(id: &str) -> String {
    let settings = setting_args();
    let long = settings.get_arguments().find(|a| a.get_id() == id).and_then(|a| a.get_long());
    format!("--{}", long.unwrap_or(id))
}

/// A setting's value in a config's JSON (top level or its `td3` part), as the user would type it.
pub fn setting_value(config: &serde_json::Value, id: &str) -> Option<String> {
    let v = config.get(id).or_else(|| config.get("td3").and_then(|t| t.get(id)))?;
    Some(match v {
        serde_json::Value::Number(n) if n.is_f64() => format!("{}", n.as_f64().unwrap_or(f64::NAN) as f32),
        serde_json::Value::String(text) => text.clone(),
        serde_json::Value::Null => "off".into(),
        serde_json::Value::Array(items) => items.iter().map(|i| i.to_string()).collect::<Vec<_>>().join(","),
        other => other.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::{Preset, Task, TrainConfig, WholeNumber, at_least, between, setting_args};
    use sim::Named;

    #[test]
    fn physics_and_contacts_are_saved_by_name_and_older_configs_load_as_they_trained() {
        let mut config = TrainConfig::for_task(Task::Push);
        config.contacts = sim::ContactSolve::WithWeld;
        let mut json = serde_json::to_value(&config).unwrap();
        assert_eq!(json["physics"], "arm");
        assert_eq!(json["contacts"], "with-weld");
        assert_eq!(serde_json::from_value::<TrainConfig>(json.clone()).unwrap().contacts, sim::ContactSolve::WithWeld);
        let fields = json.as_object_mut().unwrap();
        fields.remove("physics");
        fields.remove("contacts");
        let old: TrainConfig = serde_json::from_value(json).unwrap();
        assert_eq!((old.physics, old.contacts), (sim::PhysicsModel::SingleBody, sim::ContactSolve::Rapier));
    }

    #[test]
    fn substeps_are_saved_and_older_configs_take_their_models_default() {
        // Slide takes MuJoCo's 2 ms on the arm, the other tasks the arm's 4 ms.
        assert_eq!(TrainConfig::for_task(Task::PickPlace).substeps, Some(sim::FetchPhysics::arm().substeps));
        let mut config = TrainConfig::for_task(Task::Slide);
        assert_eq!(config.substeps, Some(20));
        assert_eq!(config.fetch_physics().substeps, 20);
        config.substeps = Some(5);
        assert_eq!(config.fetch_physics().substeps, 5);
        let mut json = serde_json::to_value(&config).unwrap();
        assert_eq!(json["substeps"], 5);
        json.as_object_mut().unwrap().remove("substeps");
        json["physics"] = "gripper".into();
        json["contacts"] = "rapier".into();
        let old: TrainConfig = serde_json::from_value(json).unwrap();
        assert_eq!(old.fetch_physics().substeps, sim::FetchPhysics::single_body().substeps);
        for n in [0, sim::MAX_SUBSTEPS + 1] {
            config.substeps = Some(n);
            assert!(config.validate().unwrap_err().starts_with("--substeps must be between 1 and"));
        }
    }

    /// The ids of the settings in a config's JSON, its TD3 part's included.
    fn written_ids(json: &serde_json::Value) -> Vec<String> {
        let td3 = json["td3"].as_object().unwrap().keys();
        json.as_object().unwrap().keys().chain(td3).cloned().collect()
    }

    #[test]
    fn config_json_holds_the_settings_its_task_uses_and_reads_back_as_written() {
        for task in Task::ALL {
            for preset in [Preset::Fast, Preset::Report] {
                let config = TrainConfig::preset(task, preset);
                let text = serde_json::to_string_pretty(&config).unwrap();
                let written = written_ids(&serde_json::from_str(&text).unwrap());
                for arg in setting_args().get_arguments() {
                    let id = arg.get_id().as_str();
                    assert_eq!(written.iter().any(|w| w == id), task.uses(id), "{task}: {id}");
                }
                let read: TrainConfig = serde_json::from_str(&text).unwrap();
                assert_eq!(read.validate(), Ok(()));
                assert_eq!(serde_json::to_string_pretty(&read).unwrap(), text, "{task}");
                if task.has_goals() {
                    assert_eq!(read, config, "{task}");
                } else {
                    // The Fetch physics keep the defaults of goal-task runs saved before they existed.
                    let fetch = TrainConfig {
                        physics: read.physics,
                        contacts: read.contacts,
                        substeps: None,
                        ..config.clone()
                    };
                    assert_eq!(read, fetch);
                }
                // The TD3 part as Td3Config's own serialisation writes it, less what the task does not use.
                let mut td3 = serde_json::to_value(&config.td3).unwrap();
                if !task.has_goals() {
                    td3.as_object_mut().unwrap().remove("random_action_prob");
                }
                assert_eq!(serde_json::to_value(&config).unwrap()["td3"], td3);
            }
        }
    }

    #[test]
    fn configs_saved_with_every_setting_still_load() {
        // Runs saved before config.json left out what their task does not use.
        for task in Task::ALL {
            let mut config = TrainConfig::for_task(task);
            config.substeps = Some(7);
            let mut json = serde_json::to_value(&config).unwrap();
            let fields = json.as_object_mut().unwrap();
            for (id, value) in [
                ("steps", serde_json::json!(config.steps)),
                ("eval_every", serde_json::json!(config.eval_every)),
                ("epochs", serde_json::json!(config.epochs)),
                ("cycles_per_epoch", serde_json::json!(config.cycles_per_epoch)),
                ("episodes_per_cycle", serde_json::json!(config.episodes_per_cycle)),
                ("updates_per_episode", serde_json::json!(config.updates_per_episode)),
                ("her_k", serde_json::json!(config.her_k)),
                ("envs", serde_json::json!(config.envs)),
                ("norm_eps", serde_json::json!(config.norm_eps)),
                ("norm_clip", serde_json::json!(config.norm_clip)),
                ("rarity_priority", serde_json::json!(config.rarity_priority)),
                ("physics", serde_json::json!(config.physics.name())),
                ("contacts", serde_json::json!(config.contacts.name())),
                ("substeps", serde_json::json!(config.substeps)),
            ] {
                fields.entry(id).or_insert(value);
            }
            let td3 = fields["td3"].as_object_mut().unwrap();
            td3.entry("random_action_prob").or_insert(serde_json::json!(config.td3.random_action_prob));
            assert_eq!(written_ids(&json).len(), 25 + 14, "{task}: every setting");
            let old: TrainConfig = serde_json::from_value(json).unwrap();
            assert_eq!(old, config, "{task}");
        }
    }

    #[test]
    fn whole_number_flags_take_what_u64_parses_and_name_their_range() {
        let parse = |parser: WholeNumber<u32>, value: &str| {
            let arg = clap::Arg::new("n").long("count").allow_negative_numbers(true).value_parser(parser);
            let matches = clap::Command::new("t").arg(arg).try_get_matches_from(["t", "--count", value]);
            matches.map(|m| m.get_one::<u32>("n").copied()).map_err(|e| e.to_string())
        };
        assert_eq!(parse(at_least(1), "+7"), Ok(Some(7)));
        assert_eq!(parse(at_least(1), "007"), Ok(Some(7)));
        assert_eq!(parse(between(1, 3), "3"), Ok(Some(3)));
        let refused = |parser: WholeNumber<u32>, value: &str| parse(parser, value).unwrap_err();
        assert_eq!(refused(at_least(1), "0"), "error: --count must be at least 1\n");
        assert_eq!(refused(at_least(1), "-1"), "error: --count must be a whole number of at least 1\n");
        assert_eq!(refused(at_least(0), "-1"), "error: --count must be a whole number, 0 or more\n");
        assert_eq!(refused(at_least(0), "1e3"), "error: --count must be a whole number, 0 or more\n");
        assert_eq!(refused(at_least(0), "4294967296"), "error: --count must be at most 4294967295\n");
        assert_eq!(refused(at_least(0), &"9".repeat(50)), "error: --count must be at most 4294967295\n");
        assert_eq!(refused(between(1, 3), "4"), "error: --count must be between 1 and 3\n");
        assert_eq!(refused(between(1, 3), ""), "error: --count must be a whole number between 1 and 3\n");
    }

    #[test]
    fn contacts_with_the_weld_need_the_arm() {
        let mut config = TrainConfig::for_task(Task::PickPlace);
        config.contacts = sim::ContactSolve::WithWeld;
        assert_eq!(config.validate(), Ok(()));
        assert_eq!(config.fetch_physics().contacts, sim::ContactSolve::WithWeld);
        config.physics = sim::PhysicsModel::SingleBody;
        assert_eq!(config.validate(), Err("--contacts with-weld applies to --physics arm".to_string()));
    }
}
