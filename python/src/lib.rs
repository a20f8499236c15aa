//! `fetch_rapier._core`: the Rust half of the `fetch_rapier` Python package.
//!
//! Three classes, each a thin shell over the project's own crates:
//! * [`SingleEnv`]: one `sim` environment (a Fetch task or the half-cheetah), stepped one action at a time.
//! * [`VectorEnv`]: `N` such environments stepped together in one call, on a pool of threads with the GIL
//!   released, with Gymnasium 1.x next-step autoreset and a step limit.
//! * [`Policy`]: a run folder's trained actor, evaluated by the `agent` crate's own code (`GoalAgent::act`
//!   for the Fetch tasks, `Td3::act` for the half-cheetah), so its actions are the `agent` binary's.
//!
//! The Python side (`fetch_rapier/*.py`) checks arguments first and gives the Gymnasium API; this module
//! checks them again, so that no input reaches a Rust `assert!`, and turns any panic that still happens
//! into a Python `RuntimeError` (the environment that panicked must then be reset).

mod goal_env;
mod train;

use agent::view::render::{Camera, Frame, Renderer};
use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyFileNotFoundError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use rayon::prelude::*;
use sim::{
    ContactSolve, Env, FetchEnv, FetchPhysics, FetchTask, GoalEnv, GoalObservation, HalfCheetahEnv, Named,
    PhysicsModel, TaskKind,
};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;
use std::sync::Mutex;

/// Name of the half-cheetah task, as the `agent` CLI and run folders spell it.
const CHEETAH: &str = "half-cheetah";

/// The text of a panic payload.
fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic".to_string()
    }
}

/// Why a call into the simulator or the agent failed.
#[derive(Debug, Clone)]
enum Failure {
    /// The input was refused (a block off the table, a malformed checkpoint): Python's `ValueError`.
    Input(String),
    /// A panic, caught: Python's `RuntimeError`.
    Internal(String),
}

impl Failure {
    fn context(self, what: &str) -> Failure {
        match self {
            Failure::Input(e) => Failure::Input(format!("{what}: {e}")),
            Failure::Internal(e) => Failure::Internal(format!("{what}: {e}")),
        }
    }
}

impl From<Failure> for PyErr {
    fn from(f: Failure) -> PyErr {
        match f {
            Failure::Input(e) => PyValueError::new_err(e),
            Failure::Internal(e) => PyRuntimeError::new_err(e),
        }
    }
}

/// Runs `f`, whose errors are refused input, turning a panic into a [`Failure::Internal`] naming `what`.
fn no_panic<T>(what: &str, f: impl FnOnce() -> Result<T, String>) -> Result<T, Failure> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(result) => result.map_err(Failure::Input),
        Err(payload) => {
            Err(Failure::Internal(format!("internal error in {what}: {}", panic_message(payload.as_ref()))))
        }
    }
}

/// A parsed task name, with its Fetch physics (what moves the gripper, how its contacts are solved).
#[derive(Debug, Clone, PartialEq)]
enum Task {
    Fetch(TaskKind, Box<FetchPhysics>),
    Cheetah,
}

impl Task {
    /// Parses `reach`, `push`, `pick-place`, `slide` or `half-cheetah`, and the Fetch tasks' `physics`
    /// (`arm`, the default, or `single-body`) and `contacts` (`with-weld`, the arm's default, or `rapier`),
    /// and `substeps` (rapier steps per action; the task's default, as the binary trains it), which the
    /// half-cheetah does not take.
    fn parse(name: &str, physics: Option<&str>, contacts: Option<&str>, substeps: Option<usize>) -> PyResult<Task> {
        if name == CHEETAH {
            return match (physics, contacts, substeps) {
                (None, None, None) => Ok(Task::Cheetah),
                (Some(p), _, _) => {
                    Err(PyValueError::new_err(format!("physics={p:?}: the half-cheetah has one physics model")))
                }
                (_, Some(c), _) => {
                    Err(PyValueError::new_err(format!("contacts={c:?}: the half-cheetah has one physics model")))
                }
                (_, _, Some(n)) => {
                    Err(PyValueError::new_err(format!("substeps={n}: the half-cheetah has one physics model")))
                }
            };
        }
        let kind = name.parse::<TaskKind>().map_err(|e| PyValueError::new_err(format!("{e}, or {CHEETAH}")))?;
        let model = physics.unwrap_or(PhysicsModel::Arm.name()).parse::<PhysicsModel>();
        let model = model.map_err(|e| PyValueError::new_err(format!("physics: {e}")))?;
        let solve = match contacts {
            None => FetchPhysics::of_model(model).contacts,
            Some(c) => c.parse::<ContactSolve>().map_err(|e| PyValueError::new_err(format!("contacts: {e}")))?,
        };
        let mut physics = FetchPhysics::of_model_with(model, solve).map_err(PyValueError::new_err)?.for_task(kind);
        if let Some(n) = substeps {
            physics = physics.with_substeps(n).map_err(|e| PyValueError::new_err(format!("substeps {e}")))?;
        }
        Ok(Task::Fetch(kind, Box::new(physics)))
    }

    fn build(&self) -> Sim {
        match self {
            Task::Fetch(kind, physics) => {
                Sim::Fetch(Box::new(FetchEnv::with_physics(FetchTask::new(*kind), (**physics).clone())))
            }
            Task::Cheetah => Sim::Cheetah(Box::new(HalfCheetahEnv::new())),
        }
    }
}

/// One simulated environment.
enum Sim {
    Fetch(Box<FetchEnv>),
    Cheetah(Box<HalfCheetahEnv>),
}

/// Prescribed parts of a reset: a Fetch task's block start and goal (`reset(options=...)`), or the
/// half-cheetah's start without reset noise.
#[derive(Debug, Clone, Copy, Default)]
struct ResetOptions {
    object_xy: Option<[f32; 2]>,
    goal: Option<[f32; 3]>,
    /// The half-cheetah at exactly MuJoCo's `init_qpos` / `init_qvel`.
    without_noise: bool,
}

/// The outcome of the last reset or step of one environment, in the layout the Python side returns.
#[derive(Debug, Clone, Default)]
struct Outcome {
    observation: Vec<f32>,
    achieved_goal: [f32; 3],
    desired_goal: [f32; 3],
    reward: f32,
    terminated: bool,
    truncated: bool,
    is_success: bool,
    unstable: bool,
    /// Half-cheetah: torso x after the step (Gymnasium's `info["x_position"]`).
    x_position: f32,
    /// Half-cheetah: forward velocity of the step (`info["x_velocity"]`).
    x_velocity: f32,
    /// Half-cheetah: `forward_reward_weight * x_velocity` (`info["reward_forward"]`).
    reward_forward: f32,
    /// Half-cheetah: `-ctrl_cost_weight * |a|²` (`info["reward_ctrl"]`).
    reward_ctrl: f32,
}

impl Outcome {
    /// The half-cheetah's info values: x position, x velocity, forward reward, control reward.
    fn cheetah_info(&self) -> [f64; 4] {
        [self.x_position, self.x_velocity, self.reward_forward, self.reward_ctrl].map(f64::from)
    }
}

/// One environment with its episode bookkeeping.
struct Slot {
    sim: Sim,
    /// Steps since the last reset.
    elapsed: usize,
    /// The last step ended the episode: the vector env resets this one at its next step.
    needs_reset: bool,
    /// A panic left the physics in an unknown state: only a reset may follow.
    broken: bool,
    /// Never reset yet (the vector env's first `reset` must come before `step`).
    fresh: bool,
    out: Outcome,
    /// Draws the scene, made at the first `render` (and again for another frame size).
    renderer: Option<Renderer>,
}

impl Slot {
    fn new(task: &Task) -> Slot {
        Slot {
            sim: task.build(),
            elapsed: 0,
            needs_reset: false,
            broken: false,
            fresh: true,
            out: Outcome::default(),
            renderer: None,
        }
    }

    /// The scene from `camera` (the task's default camera when None), `width` x `height`.
    fn draw(&mut self, width: usize, height: usize, camera: Option<&Camera>) -> Result<&Frame, String> {
        let (solids, task) = match &self.sim {
            Sim::Fetch(env) => (env.solids(), Some(env.task().kind)),
            Sim::Cheetah(env) => (env.solids(), None),
        };
        if self.renderer.as_ref().is_none_or(|r| r.size() != (width, height)) {
            self.renderer = Some(Renderer::new(width, height)?);
        }
        let renderer = self.renderer.as_mut().expect("made above");
        Ok(renderer.render_task(task, &solids, camera))
    }

    fn observe_fetch(out: &mut Outcome, obs: GoalObservation) {
        out.observation = obs.observation;
        out.achieved_goal = obs.achieved_goal;
        out.desired_goal = obs.desired_goal;
    }

    fn reset(&mut self, seed: Option<u64>, options: ResetOptions) -> Result<(), Failure> {
        let result = no_panic("reset", || {
            let mut out = Outcome::default();
            match &mut self.sim {
                Sim::Fetch(env) => {
                    let obs = env.reset_to(seed, options.object_xy, options.goal).map_err(|e| e.to_string())?;
                    Self::observe_fetch(&mut out, obs);
                }
                Sim::Cheetah(env) => {
                    out.observation = match (options.without_noise, seed) {
                        (true, Some(seed)) => env.reset_to(seed, false),
                        _ => env.reset(seed),
                    };
                    out.x_position = env.torso_x();
                }
            }
            Ok(out)
        });
        match result {
            Ok(out) => {
                self.out = out;
                self.elapsed = 0;
                self.needs_reset = false;
                self.broken = false;
                self.fresh = false;
                Ok(())
            }
            Err(e) => {
                self.broken = true;
                Err(e)
            }
        }
    }

    /// One step of `action` (already checked: right length, no NaN). `max_steps` truncates.
    fn step(&mut self, action: &[f32], max_steps: usize) -> Result<(), Failure> {
        if self.broken {
            return Err(Failure::Internal(
                "this environment failed earlier and must be reset before it steps again".into(),
            ));
        }
        let result = no_panic("step", || {
            let mut out = Outcome::default();
            match &mut self.sim {
                Sim::Fetch(env) => {
                    let step = env.step(action);
                    out.reward = step.reward;
                    out.terminated = step.terminated;
                    out.is_success = step.info.is_success;
                    out.unstable = step.info.unstable;
                    Self::observe_fetch(&mut out, step.observation);
                }
                Sim::Cheetah(env) => {
                    let x_before = env.torso_x();
                    let step = env.step(action);
                    let config = env.config();
                    out.x_position = env.torso_x();
                    out.x_velocity = (out.x_position - x_before) / config.control_dt();
                    let squared: f32 = action.iter().map(|v| v.clamp(-1.0, 1.0).powi(2)).sum();
                    out.reward_ctrl = -config.ctrl_cost_weight * squared;
                    out.reward_forward = config.forward_reward_weight * out.x_velocity;
                    out.reward = step.reward;
                    out.terminated = step.terminated;
                    out.unstable = step.info.unstable;
                    out.observation = step.observation;
                }
            }
            Ok(out)
        });
        match result {
            Ok(mut out) => {
                self.elapsed += 1;
                // The step limit is this wrapper's (Gymnasium's TimeLimit), not the simulator's fixed one,
                // so that `max_episode_steps` can be changed like any registered env's.
                out.truncated = self.elapsed >= max_steps;
                self.needs_reset = out.terminated || out.truncated;
                self.out = out;
                Ok(())
            }
            Err(e) => {
                self.broken = true;
                Err(e)
            }
        }
    }
}

/// Shape facts of a task, shared by both env classes.
#[derive(Debug, Clone, Copy)]
struct Dims {
    obs_dim: usize,
    action_dim: usize,
    max_episode_steps: usize,
}

fn dims_of(sim: &Sim) -> Dims {
    match sim {
        Sim::Fetch(env) => Dims {
            obs_dim: env.observation_dim(),
            action_dim: env.action_dim(),
            max_episode_steps: env.max_episode_steps(),
        },
        Sim::Cheetah(env) => Dims {
            obs_dim: env.observation_dim(),
            action_dim: env.action_dim(),
            max_episode_steps: env.max_episode_steps(),
        },
    }
}

fn parse_options(object_xy: Option<Vec<f32>>, goal: Option<Vec<f32>>, task: &Task) -> PyResult<ResetOptions> {
    if matches!(task, Task::Cheetah) && (object_xy.is_some() || goal.is_some()) {
        return Err(PyValueError::new_err("HalfCheetah has no object or goal to prescribe"));
    }
    let object_xy = match object_xy {
        None => None,
        Some(v) => Some(<[f32; 2]>::try_from(v.as_slice()).map_err(|_| {
            PyValueError::new_err(format!("options['object_xy'] must hold 2 numbers (x, y), got {}", v.len()))
        })?),
    };
    let goal = match goal {
        None => None,
        Some(v) => Some(<[f32; 3]>::try_from(v.as_slice()).map_err(|_| {
            PyValueError::new_err(format!("options['goal'] must hold 3 numbers (x, y, z), got {}", v.len()))
        })?),
    };
    Ok(ResetOptions { object_xy, goal, without_noise: false })
}

/// Checks a `[rows, width]` float32 array and returns it as one contiguous slice.
fn rows<'a>(
    array: &'a PyReadonlyArray2<'_, f32>,
    what: &str,
    rows: Option<usize>,
    width: usize,
) -> PyResult<&'a [f32]> {
    let shape = array.shape();
    if shape[1] != width || rows.is_some_and(|n| n != shape[0]) {
        let want = rows.map_or("n".to_string(), |n| n.to_string());
        return Err(PyValueError::new_err(format!("{what} must have shape ({want}, {width}), got {shape:?}")));
    }
    let values = array.as_slice().map_err(|_| PyValueError::new_err(format!("{what} must be C-contiguous")))?;
    if values.iter().any(|v| v.is_nan()) {
        return Err(PyValueError::new_err(format!("{what} contains NaN")));
    }
    Ok(values)
}

/// Sparse goal rewards (0 within the task's distance threshold, -1 outside) of rows of goals, computed by
/// the simulator's own `GoalEnv::compute_rewards`, so they equal the rewards `step` returns.
fn goal_rewards(
    env: &FetchEnv,
    achieved: &PyReadonlyArray2<'_, f32>,
    desired: &PyReadonlyArray2<'_, f32>,
) -> PyResult<Vec<f32>> {
    let a = rows(achieved, "achieved_goal", None, 3)?;
    let d = rows(desired, "desired_goal", Some(a.len() / 3), 3)?;
    let mut out = vec![0.0f32; a.len() / 3];
    env.compute_rewards(a, d, &mut out);
    Ok(out)
}

/// The task settings the Python side needs for spaces and rendering: `(has_object, block_gripper,
/// distance_threshold, height_offset, table_center, table_urdf, object_urdf)`; `height_offset` is where
/// the object rests on the table, the height of on-table goals.
type FetchFacts = (bool, bool, f32, f32, [f32; 3], &'static str, &'static str);

/// The [`FetchFacts`] of an environment.
fn fetch_facts(env: &FetchEnv) -> FetchFacts {
    let t = env.task();
    (
        t.has_object,
        t.block_gripper,
        t.distance_threshold,
        env.height_offset(),
        t.table_center,
        t.table_urdf,
        t.object_urdf,
    )
}

/// One environment of a task (`reach`, `push`, `pick-place`, `slide` or `half-cheetah`).
///
/// Observations come back as float64 arrays (gymnasium-robotics' dtype; the simulator computes in
/// float32, so the values are float32 numbers exactly). Truncation at `max_episode_steps` is left to
/// Gymnasium's `TimeLimit`; `step` never reports it.
#[pyclass(module = "fetch_rapier._core")]
pub struct SingleEnv {
    task: Task,
    name: String,
    dims: Dims,
    slot: Mutex<Slot>,
}

type Observed<'py> = (Bound<'py, PyArray1<f64>>, Option<Bound<'py, PyArray1<f64>>>, Option<Bound<'py, PyArray1<f64>>>);

fn to_f64(values: &[f32]) -> Vec<f64> {
    values.iter().map(|&v| v as f64).collect()
}

impl SingleEnv {
    fn observed<'py>(&self, py: Python<'py>, out: &Outcome) -> Observed<'py> {
        let obs = to_f64(&out.observation).into_pyarray(py);
        match self.task {
            Task::Fetch(..) => (
                obs,
                Some(to_f64(&out.achieved_goal).into_pyarray(py)),
                Some(to_f64(&out.desired_goal).into_pyarray(py)),
            ),
            Task::Cheetah => (obs, None, None),
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Slot> {
        // Panics are caught inside the lock, so the mutex is never poisoned; recover anyway.
        self.slot.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// `part` of the picture `render(width, height, camera)` draws.
    fn drawn(
        &self,
        width: usize,
        height: usize,
        camera: Option<CameraTuple>,
        part: impl Fn(&Frame) -> Vec<u8>,
    ) -> PyResult<Vec<u8>> {
        let camera = camera.map(camera_of).transpose()?;
        Ok(part(self.lock().draw(width, height, camera.as_ref()).map_err(PyValueError::new_err)?))
    }
}

#[pymethods]
impl SingleEnv {
    /// A new environment of `task`, reset with seed 0; `physics` is what moves the Fetch gripper
    /// (`arm`, the simulated 7-joint arm and the default, or `single-body`: the gripper alone, an approximation),
    /// `contacts` how its contacts are solved (`with-weld`, the arm's default, or `rapier`, the
    /// single-body model's), `substeps` the rapier steps per action (None: the task's, as the binary
    /// trains it: 10 on the arm, 20 for slide on the arm, 4 on the single-body model; MuJoCo's 2 ms steps
    /// are 20).
    #[new]
    #[pyo3(signature = (task, physics=None, contacts=None, substeps=None))]
    fn new(task: &str, physics: Option<&str>, contacts: Option<&str>, substeps: Option<usize>) -> PyResult<Self> {
        let parsed = Task::parse(task, physics, contacts, substeps)?;
        let slot = Slot::new(&parsed);
        let dims = dims_of(&slot.sim);
        Ok(SingleEnv { task: parsed, name: task.to_string(), dims, slot: Mutex::new(slot) })
    }

    /// The task name.
    #[getter]
    fn task(&self) -> &str {
        &self.name
    }

    /// How the Fetch task's contacts are solved (`with-weld` or `rapier`); None for the half-cheetah.
    #[getter]
    fn contacts(&self) -> Option<&'static str> {
        match &self.task {
            Task::Fetch(_, physics) => Some(physics.contacts.name()),
            Task::Cheetah => None,
        }
    }

    /// What moves the Fetch task's gripper (`arm` or `single-body`); None for the half-cheetah.
    #[getter]
    fn physics(&self) -> Option<&'static str> {
        match &self.task {
            Task::Fetch(_, physics) => Some(physics.model().name()),
            Task::Cheetah => None,
        }
    }

    /// rapier steps per action of the Fetch task (each of 40 ms / N); None for the half-cheetah.
    #[getter]
    fn substeps(&self) -> Option<usize> {
        match &self.task {
            Task::Fetch(_, physics) => Some(physics.substeps),
            Task::Cheetah => None,
        }
    }

    /// Length of the flat observation (without goals).
    #[getter]
    fn obs_dim(&self) -> usize {
        self.dims.obs_dim
    }

    /// Length of the action.
    #[getter]
    fn action_dim(&self) -> usize {
        self.dims.action_dim
    }

    /// The simulator's episode length (Gymnasium's `max_episode_steps` for the task).
    #[getter]
    fn max_episode_steps(&self) -> usize {
        self.dims.max_episode_steps
    }

    /// The current state as a `height` x `width` x 3 `uint8` picture from `camera` (`(lookat,
    /// distance, azimuth, elevation, fovy)`, MuJoCo's free camera) or, when None, the task's default
    /// camera (gymnasium-robotics' for the Fetch tasks).
    #[pyo3(signature = (width=480, height=480, camera=None))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        width: usize,
        height: usize,
        camera: Option<CameraTuple>,
    ) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let rgb = self.drawn(width, height, camera, |frame| frame.rgb.clone())?;
        picture(py, rgb, width, height)
    }

    /// What each pixel of `render(width, height, camera)`'s picture shows, as a `height` x `width`
    /// `uint8` array: 0 nothing, 1 the robot, 2 the object, 3 the table, 4 the floor, 5 the goal marker
    /// (MuJoCo's segmentation rendering, by kind of solid).
    #[pyo3(signature = (width=480, height=480, camera=None))]
    fn render_mask<'py>(
        &self,
        py: Python<'py>,
        width: usize,
        height: usize,
        camera: Option<CameraTuple>,
    ) -> PyResult<Bound<'py, PyArray2<u8>>> {
        let mask = self.drawn(width, height, camera, |frame| frame.mask.clone())?;
        let array =
            Array2::from_shape_vec((height, width), mask).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Ok(array.into_pyarray(py))
    }

    /// Places the state where MuJoCo has it, for comparing the two simulators' pictures: the
    /// half-cheetah at `qpos` (9) and `qvel` (9), as Gymnasium's `set_state`; a Fetch task's object at
    /// `qpos[:3]` with orientation `qpos[3:7]` (`w, x, y, z`: its free joint's `qpos`), at rest.
    #[pyo3(signature = (qpos, qvel=None))]
    fn set_state(&self, qpos: Vec<f32>, qvel: Option<Vec<f32>>) -> PyResult<()> {
        let mut slot = self.lock();
        match &mut slot.sim {
            Sim::Cheetah(env) => {
                let qvel = qvel.unwrap_or_else(|| vec![0.0; 9]);
                let (Ok(q), Ok(v)) = (<[f32; 9]>::try_from(qpos.as_slice()), <[f32; 9]>::try_from(qvel.as_slice()))
                else {
                    return Err(PyValueError::new_err("the half-cheetah's qpos and qvel hold 9 numbers each"));
                };
                env.set_state(&q, &v);
            }
            Sim::Fetch(env) => {
                let Ok(q) = <[f32; 7]>::try_from(qpos.as_slice()) else {
                    return Err(PyValueError::new_err("the object's qpos holds 7 numbers (position, then w, x, y, z)"));
                };
                if !env.set_object_pose([q[0], q[1], q[2]], [q[3], q[4], q[5], q[6]]) {
                    return Err(PyValueError::new_err("this task has no object"));
                }
            }
        }
        Ok(())
    }

    /// The half-cheetah from exactly MuJoCo's `init_qpos` / `init_qvel` (no reset noise, as
    /// `agent rollout --no-reset-noise` and Gymnasium's `reset_noise_scale=0`), the generator reseeded
    /// from `seed`; returns the observation. For replaying MuJoCo's recorded traces.
    fn reset_exact<'py>(&self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyArray1<f64>>> {
        if !matches!(self.task, Task::Cheetah) {
            return Err(PyValueError::new_err("reset_exact is the half-cheetah's; the Fetch tasks take reset options"));
        }
        let mut slot = self.lock();
        slot.reset(Some(seed), ResetOptions { without_noise: true, ..ResetOptions::default() })?;
        Ok(to_f64(&slot.out.observation).into_pyarray(py))
    }

    /// Fetch tasks: `(has_object, block_gripper, distance_threshold, height_offset, table_center,
    /// table_urdf, object_urdf)`; `None` for the half-cheetah.
    fn fetch_task(&self) -> Option<FetchFacts> {
        match &self.lock().sim {
            Sim::Fetch(env) => Some(fetch_facts(env)),
            Sim::Cheetah(_) => None,
        }
    }

    /// Starts an episode: `seed` reseeds the generator (None continues its stream); `object_xy` and
    /// `goal` prescribe the Fetch block's start and the goal. Returns `(observation, achieved_goal,
    /// desired_goal)` (goals `None` for the half-cheetah).
    #[pyo3(signature = (seed=None, object_xy=None, goal=None))]
    fn reset<'py>(
        &self,
        py: Python<'py>,
        seed: Option<u64>,
        object_xy: Option<Vec<f32>>,
        goal: Option<Vec<f32>>,
    ) -> PyResult<Observed<'py>> {
        let options = parse_options(object_xy, goal, &self.task)?;
        let mut slot = self.lock();
        slot.reset(seed, options)?;
        Ok(self.observed(py, &slot.out))
    }

    /// One step. Returns `(observation, achieved_goal, desired_goal, reward, terminated, is_success,
    /// unstable, cheetah_info)`; `cheetah_info` is the half-cheetah's `(x_position, x_velocity,
    /// reward_forward, reward_ctrl)`, `None` for the Fetch tasks.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &self,
        py: Python<'py>,
        action: PyReadonlyArray1<'py, f32>,
    ) -> PyResult<(
        Bound<'py, PyArray1<f64>>,
        Option<Bound<'py, PyArray1<f64>>>,
        Option<Bound<'py, PyArray1<f64>>>,
        f64,
        bool,
        bool,
        bool,
        Option<[f64; 4]>,
    )> {
        let a = action.as_slice().map_err(|_| PyValueError::new_err("action must be C-contiguous"))?;
        if a.len() != self.dims.action_dim {
            return Err(PyValueError::new_err(format!(
                "action must have shape ({},), got ({},)",
                self.dims.action_dim,
                a.len()
            )));
        }
        if a.iter().any(|v| v.is_nan()) {
            return Err(PyValueError::new_err("action contains NaN"));
        }
        let mut slot = self.lock();
        slot.step(a, usize::MAX)?;
        let out = &slot.out;
        let (obs, ag, dg) = self.observed(py, out);
        let cheetah = matches!(self.task, Task::Cheetah).then(|| out.cheetah_info());
        Ok((obs, ag, dg, out.reward as f64, out.terminated, out.is_success, out.unstable, cheetah))
    }

    /// Half-cheetah: the torso's x (MuJoCo `qpos[0]`) after the last reset or step.
    fn x_position(&self) -> f64 {
        self.lock().out.x_position as f64
    }

    /// Fetch tasks: the sparse reward of each row of `achieved` against the same row of `desired`
    /// (`[n, 3]` float32 each), as `step` computes it.
    fn compute_reward<'py>(
        &self,
        py: Python<'py>,
        achieved: PyReadonlyArray2<'py, f32>,
        desired: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        match &self.lock().sim {
            Sim::Fetch(env) => Ok(to_f64(&goal_rewards(env, &achieved, &desired)?).into_pyarray(py)),
            Sim::Cheetah(_) => Err(PyValueError::new_err("HalfCheetah has no goals to compute a reward for")),
        }
    }
}

/// `num_envs` environments of one task, stepped together: each `step` applies one action row to each
/// environment on a pool of `threads` threads (the GIL released), and resets, at the next step, every
/// environment whose episode ended (Gymnasium 1.x's next-step autoreset; the reset continues that
/// environment's generator, as `reset(seed=None)` does). Episodes are truncated after
/// `max_episode_steps` steps.
#[pyclass(module = "fetch_rapier._core")]
pub struct VectorEnv {
    task: Task,
    dims: Dims,
    max_episode_steps: usize,
    pool: Option<rayon::ThreadPool>,
    slots: Mutex<Vec<Slot>>,
}

/// What `VectorEnv.step` returns: observations, goals, rewards, terminations, truncations, successes,
/// instabilities, the autoreset mask and the half-cheetah's info rows (x position, x velocity, forward
/// reward, control reward).
type VectorStep<'py> = (
    Bound<'py, PyArray2<f64>>,
    Option<Bound<'py, PyArray2<f64>>>,
    Option<Bound<'py, PyArray2<f64>>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray2<f64>>,
);

type VectorObserved<'py> =
    (Bound<'py, PyArray2<f64>>, Option<Bound<'py, PyArray2<f64>>>, Option<Bound<'py, PyArray2<f64>>>);

fn matrix<'py>(py: Python<'py>, n: usize, width: usize, values: Vec<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_vec((n, width), values).expect("rows * width values").into_pyarray(py)
}

impl VectorEnv {
    fn lock(&self) -> std::sync::MutexGuard<'_, Vec<Slot>> {
        self.slots.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn observed<'py>(&self, py: Python<'py>, slots: &[Slot]) -> VectorObserved<'py> {
        let n = slots.len();
        let obs: Vec<f64> = slots.iter().flat_map(|s| s.out.observation.iter().map(|&v| v as f64)).collect();
        let obs = matrix(py, n, self.dims.obs_dim, obs);
        match self.task {
            Task::Fetch(..) => {
                let ag: Vec<f64> = slots.iter().flat_map(|s| s.out.achieved_goal.map(f64::from)).collect();
                let dg: Vec<f64> = slots.iter().flat_map(|s| s.out.desired_goal.map(f64::from)).collect();
                (obs, Some(matrix(py, n, 3, ag)), Some(matrix(py, n, 3, dg)))
            }
            Task::Cheetah => (obs, None, None),
        }
    }

    /// Runs `f` on every slot, on the pool when there is one; the first error wins.
    fn for_each(
        pool: &Option<rayon::ThreadPool>,
        slots: &mut [Slot],
        f: impl Fn(usize, &mut Slot) -> Result<(), Failure> + Sync,
    ) -> Result<(), Failure> {
        let results: Vec<Result<(), Failure>> = match pool {
            Some(pool) => pool.install(|| slots.par_iter_mut().enumerate().map(|(i, s)| f(i, s)).collect()),
            None => slots.iter_mut().enumerate().map(|(i, s)| f(i, s)).collect(),
        };
        results.into_iter().enumerate().try_for_each(|(i, r)| r.map_err(|e| e.context(&format!("environment {i}"))))
    }
}

#[pymethods]
impl VectorEnv {
    /// `num_envs` environments of `task`, episodes truncated after `max_episode_steps` steps (None: the
    /// task's own), stepped on `threads` threads (None: all cores; 1: the calling thread); `physics` and
    /// `contacts` and `substeps` as [`SingleEnv`]'s.
    #[new]
    #[pyo3(signature = (task, num_envs, max_episode_steps=None, threads=None, physics=None, contacts=None, substeps=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        task: &str,
        num_envs: usize,
        max_episode_steps: Option<usize>,
        threads: Option<usize>,
        physics: Option<&str>,
        contacts: Option<&str>,
        substeps: Option<usize>,
    ) -> PyResult<Self> {
        let parsed = Task::parse(task, physics, contacts, substeps)?;
        if num_envs == 0 {
            return Err(PyValueError::new_err("num_envs must be at least 1"));
        }
        if max_episode_steps == Some(0) {
            return Err(PyValueError::new_err("max_episode_steps must be at least 1"));
        }
        let threads = match threads {
            Some(0) => return Err(PyValueError::new_err("threads must be at least 1")),
            Some(t) => t,
            None => std::thread::available_parallelism().map_or(1, |n| n.get()),
        }
        .min(num_envs);
        let pool = if threads > 1 {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .thread_name(|i| format!("fetch-rapier-{i}"))
                .build()
                .map_err(|e| PyRuntimeError::new_err(format!("cannot start {threads} threads: {e}")))?;
            Some(pool)
        } else {
            None
        };
        let slots: Vec<Slot> = (0..num_envs).map(|_| Slot::new(&parsed)).collect();
        let dims = dims_of(&slots[0].sim);
        Ok(VectorEnv {
            task: parsed,
            dims,
            max_episode_steps: max_episode_steps.unwrap_or(dims.max_episode_steps),
            pool,
            slots: Mutex::new(slots),
        })
    }

    /// Every environment's current state as a `height` x `width` x 3 `uint8` picture (see
    /// `SingleEnv.render`), drawn on the pool with the GIL released.
    #[pyo3(signature = (width=480, height=480, camera=None))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        width: usize,
        height: usize,
        camera: Option<CameraTuple>,
    ) -> PyResult<Vec<Bound<'py, PyArray3<u8>>>> {
        let camera = camera.map(camera_of).transpose()?;
        let mut slots = self.lock();
        let slots_ref: &mut [Slot] = &mut slots;
        let draw = |s: &mut Slot| s.draw(width, height, camera.as_ref()).map(|f| f.rgb.clone());
        let frames: Vec<Result<Vec<u8>, String>> = py.detach(|| match &self.pool {
            Some(pool) => pool.install(|| slots_ref.par_iter_mut().map(draw).collect()),
            None => slots_ref.iter_mut().map(draw).collect(),
        });
        frames.into_iter().map(|f| picture(py, f.map_err(PyValueError::new_err)?, width, height)).collect()
    }

    /// Number of environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.lock().len()
    }

    /// The step limit of an episode.
    #[getter]
    fn max_episode_steps(&self) -> usize {
        self.max_episode_steps
    }

    /// Half-cheetah: each environment's torso x (MuJoCo `qpos[0]`) after its last reset or step.
    fn x_positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let x: Vec<f64> = self.lock().iter().map(|s| s.out.x_position as f64).collect();
        x.into_pyarray(py)
    }

    /// Threads that step the environments.
    #[getter]
    fn threads(&self) -> usize {
        self.pool.as_ref().map_or(1, |p| p.current_num_threads())
    }

    /// Resets the environments whose `mask` entry is true (all without a mask): `seeds[i]` reseeds
    /// environment `i` (None continues its stream); `object_xy` and `goal` prescribe the Fetch block's
    /// start and the goal. Returns `(observations, achieved_goals, desired_goals)` of all environments,
    /// one row each.
    #[pyo3(signature = (seeds, object_xy=None, goal=None, mask=None))]
    fn reset<'py>(
        &self,
        py: Python<'py>,
        seeds: Vec<Option<u64>>,
        object_xy: Option<Vec<f32>>,
        goal: Option<Vec<f32>>,
        mask: Option<Vec<bool>>,
    ) -> PyResult<VectorObserved<'py>> {
        let options = parse_options(object_xy, goal, &self.task)?;
        let mut slots = self.lock();
        let n = slots.len();
        if seeds.len() != n {
            return Err(PyValueError::new_err(format!("{} seeds given for {n} environments", seeds.len())));
        }
        let mask = mask.unwrap_or_else(|| vec![true; n]);
        if mask.len() != n {
            return Err(PyValueError::new_err(format!("reset_mask has {} entries for {n} environments", mask.len())));
        }
        if slots.iter().zip(&mask).any(|(s, m)| s.fresh && !m) {
            return Err(PyValueError::new_err("reset_mask leaves out environments that were never reset"));
        }
        let pool = &self.pool;
        let slots_ref: &mut [Slot] = &mut slots;
        py.detach(|| {
            Self::for_each(pool, slots_ref, |i, s| if mask[i] { s.reset(seeds[i], options) } else { Ok(()) })
        })?;
        Ok(self.observed(py, &slots))
    }

    /// Steps every environment with its row of `actions` (`[num_envs, action_dim]` float32). An
    /// environment whose episode ended at the previous step is reset instead and its action ignored; its
    /// row then holds the new episode's first observation, reward 0, and `True` in the autoreset mask.
    fn step<'py>(&self, py: Python<'py>, actions: PyReadonlyArray2<'py, f32>) -> PyResult<VectorStep<'py>> {
        let mut slots = self.lock();
        let n = slots.len();
        let a = rows(&actions, "actions", Some(n), self.dims.action_dim)?;
        if slots.iter().any(|s| s.fresh) {
            return Err(PyRuntimeError::new_err("call reset() before step()"));
        }
        let (width, limit) = (self.dims.action_dim, self.max_episode_steps);
        let pool = &self.pool;
        let slots_ref: &mut [Slot] = &mut slots;
        let autoreset: Vec<bool> = slots_ref.iter().map(|s| s.needs_reset).collect();
        py.detach(|| {
            Self::for_each(pool, slots_ref, |i, s| {
                if autoreset[i] {
                    s.reset(None, ResetOptions::default())
                } else {
                    s.step(&a[i * width..(i + 1) * width], limit)
                }
            })
        })?;
        let (obs, ag, dg) = self.observed(py, &slots);
        let column = |f: &dyn Fn(&Outcome) -> bool| -> Vec<bool> { slots.iter().map(|s| f(&s.out)).collect() };
        let rewards: Vec<f64> = slots.iter().map(|s| s.out.reward as f64).collect();
        let success: Vec<f64> = slots.iter().map(|s| if s.out.is_success { 1.0 } else { 0.0 }).collect();
        let cheetah: Vec<f64> = slots.iter().flat_map(|s| s.out.cheetah_info()).collect();
        Ok((
            obs,
            ag,
            dg,
            rewards.into_pyarray(py),
            column(&|o| o.terminated).into_pyarray(py),
            column(&|o| o.truncated).into_pyarray(py),
            // is_success as gymnasium-robotics' info holds it: a float.
            success.into_pyarray(py),
            column(&|o| o.unstable).into_pyarray(py),
            autoreset.into_pyarray(py),
            matrix(py, n, 4, cheetah),
        ))
    }

    /// Fetch tasks: the sparse reward of each row of `achieved` against the same row of `desired`.
    fn compute_reward<'py>(
        &self,
        py: Python<'py>,
        achieved: PyReadonlyArray2<'py, f32>,
        desired: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        match &self.lock()[0].sim {
            Sim::Fetch(env) => Ok(to_f64(&goal_rewards(env, &achieved, &desired)?).into_pyarray(py)),
            Sim::Cheetah(_) => Err(PyValueError::new_err("HalfCheetah has no goals to compute a reward for")),
        }
    }
}

/// The networks of a loaded run.
enum Actor {
    /// Fetch tasks: TD3's actor behind the observation and goal normalisers.
    Goal(Box<agent::train::goal::GoalAgent>),
    /// The half-cheetah: TD3's actor on raw observations.
    Flat(Box<agent::learn::td3::Td3>),
}

/// A run folder's trained policy (`config.json` + `checkpoint.safetensors`), evaluated by the `agent`
/// crate's own inference code.
#[pyclass(module = "fetch_rapier._core")]
pub struct Policy {
    task: String,
    obs_dim: usize,
    action_dim: usize,
    config_json: String,
    actor: Mutex<Actor>,
}

#[pymethods]
impl Policy {
    /// Loads the run folder `run_dir`: its `checkpoint` `"last"` (`checkpoint.safetensors`, where
    /// training stands) or `"best"` (`best.safetensors`, the epoch whose evaluation scored highest).
    #[new]
    #[pyo3(signature = (run_dir, checkpoint="last"))]
    fn new(run_dir: PathBuf, checkpoint: &str) -> PyResult<Self> {
        let which: agent::io::checkpoint::Checkpoint =
            checkpoint.parse().map_err(|e: String| PyValueError::new_err(format!("checkpoint: {e}")))?;
        agent::io::run_dir::check_run_folder(&run_dir).map_err(|e| PyFileNotFoundError::new_err(e.to_string()))?;
        let config_file = run_dir.join("config.json");
        if !config_file.is_file() {
            return Err(PyFileNotFoundError::new_err(format!(
                "{}: not a run folder (no config.json)",
                run_dir.display()
            )));
        }
        if let Err(e) = which.path_in(&run_dir) {
            return Err(PyFileNotFoundError::new_err(e.to_string()));
        }
        let loaded = no_panic("load_policy", || {
            let mut config = agent::io::run_dir::read_config(&run_dir).map_err(|e| e.to_string())?;
            if config.task != agent::Task::HalfCheetah {
                // Runs saved before the setting name none: they stepped as their physics model did then.
                config.substeps = Some(config.fetch_physics().substeps);
            }
            let config_json = serde_json::to_string(&config).map_err(|e| e.to_string())?;
            // The agent crate's own run-folder loaders, as `agent eval` uses them.
            if config.task == agent::Task::HalfCheetah {
                let td3 = agent::train::flat::policy_from_run(&run_dir, &config, which).map_err(|e| e.to_string())?;
                let (obs_dim, action_dim) = (td3.obs_dim, td3.action_dim);
                return Ok((config.task.to_string(), obs_dim, action_dim, config_json, Actor::Flat(Box::new(td3))));
            }
            let (goal_agent, kind) = agent::GoalAgent::from_run(&run_dir, &config, which).map_err(|e| e.to_string())?;
            let probe = FetchEnv::new(kind);
            let (obs_dim, action_dim) = (probe.observation_dim(), probe.action_dim());
            Ok((config.task.to_string(), obs_dim, action_dim, config_json, Actor::Goal(Box::new(goal_agent))))
        });
        let (task, obs_dim, action_dim, config_json, actor) = loaded?;
        Ok(Policy { task, obs_dim, action_dim, config_json, actor: Mutex::new(actor) })
    }

    /// The run's task (`reach`, `push`, `pick-place`, `slide` or `half-cheetah`).
    #[getter]
    fn task(&self) -> &str {
        &self.task
    }

    /// Length of the observation the actor reads (without the goal).
    #[getter]
    fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// Length of the action it returns.
    #[getter]
    fn action_dim(&self) -> usize {
        self.action_dim
    }

    /// Whether the actor also reads a goal (the Fetch tasks).
    #[getter]
    fn uses_goal(&self) -> bool {
        self.task != CHEETAH
    }

    /// The run's `config.json`, as JSON text.
    #[getter]
    fn config_json(&self) -> &str {
        &self.config_json
    }

    /// Deterministic actions `[n, action_dim]` for `n` observation rows and, for the Fetch tasks, `n`
    /// desired-goal rows (float32 each).
    #[pyo3(signature = (observation, desired_goal=None))]
    fn act<'py>(
        &self,
        py: Python<'py>,
        observation: PyReadonlyArray2<'py, f32>,
        desired_goal: Option<PyReadonlyArray2<'py, f32>>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let obs = rows(&observation, "observation", None, self.obs_dim)?;
        let n = obs.len() / self.obs_dim;
        let actor = self.actor.lock().unwrap_or_else(|p| p.into_inner());
        let actions = match (&*actor, desired_goal) {
            (Actor::Goal(goal_agent), Some(goals)) => {
                let goals = rows(&goals, "desired_goal", Some(n), 3)?;
                let observations: Vec<GoalObservation> = (0..n)
                    .map(|i| GoalObservation {
                        observation: obs[i * self.obs_dim..(i + 1) * self.obs_dim].to_vec(),
                        achieved_goal: [0.0; 3],
                        desired_goal: [goals[i * 3], goals[i * 3 + 1], goals[i * 3 + 2]],
                    })
                    .collect();
                no_panic("policy", || Ok(goal_agent.act(&observations)))
            }
            (Actor::Goal(_), None) => {
                return Err(PyValueError::new_err(format!("a {} policy needs the desired_goal", self.task)));
            }
            (Actor::Flat(td3), None) => no_panic("policy", || Ok(td3.act(obs))),
            (Actor::Flat(_), Some(_)) => return Err(PyValueError::new_err("a half-cheetah policy takes no goal")),
        }?;
        Ok(Array2::from_shape_vec((n, self.action_dim), actions).expect("n * action_dim actions").into_pyarray(py))
    }
}

/// The module: the three classes and the task names.
/// A camera from Python: `(lookat, distance, azimuth, elevation, fovy)`.
type CameraTuple = ([f32; 3], f32, f32, f32, f32);

/// The camera of a [`CameraTuple`], or a `ValueError` naming what is wrong with it.
fn camera_of((lookat, distance, azimuth, elevation, fovy): CameraTuple) -> PyResult<Camera> {
    let camera = Camera { lookat, distance, azimuth, elevation, fovy };
    camera.validate().map_err(PyValueError::new_err)?;
    Ok(camera)
}

/// `rgb` bytes as a `height` x `width` x 3 array.
fn picture<'py>(py: Python<'py>, rgb: Vec<u8>, width: usize, height: usize) -> PyResult<Bound<'py, PyArray3<u8>>> {
    let array = Array3::from_shape_vec((height, width, 3), rgb).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    Ok(array.into_pyarray(py))
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(train::train, m)?)?;
    m.add_class::<SingleEnv>()?;
    m.add_class::<VectorEnv>()?;
    m.add_class::<Policy>()?;
    let mut names: Vec<&str> = TaskKind::ALL.iter().map(|k| k.name()).collect();
    names.push(CHEETAH);
    m.add("TASKS", names)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
