//! A Gymnasium goal env as the `agent` trainer steps it: [`PyGoalEnv`] implements the trainer's
//! [`HerEnv`] by calling a Python adapter (`fetch_rapier.train._GoalEnv`), which turns the env's dict
//! observations into one float32 array and its `compute_reward` into a batched call.
//!
//! Errors cannot travel through the trainer's env interface, which has none: a Python exception is kept in
//! [`PyEnvs::failure`] and raises the run's stop signal (the run stops at the next episode, as on
//! Ctrl-C), and the env answers with an unstable step, which the trainer never learns from.

use agent::replay::GOAL_DIM;
use agent::train::StopSignal;
use agent::train::goal::HerEnv;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyUntypedArrayMethods};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use sim::{Env, GoalEnv, GoalObservation, Info, Step};
use std::sync::{Arc, Mutex};

/// What every env of one run shares: the Python function that makes an adapter, the adapters not in use
/// (so that the evaluation's envs are made once, not every epoch), the first error and the stop signal.
pub(crate) struct PyEnvs {
    make: Py<PyAny>,
    idle: Mutex<Vec<Py<PyAny>>>,
    /// The first Python exception raised while stepping, raised again by `train` once the run stopped.
    pub(crate) failure: Mutex<Option<PyErr>>,
    stop: StopSignal,
    obs_dim: usize,
    action_dim: usize,
    horizon: usize,
}

impl PyEnvs {
    /// The envs of `make` (a Python callable returning an adapter) with the dimensions the adapter checked.
    pub(crate) fn new(make: Py<PyAny>, stop: StopSignal, obs_dim: usize, action_dim: usize, horizon: usize) -> Self {
        PyEnvs { make, idle: Mutex::new(Vec::new()), failure: Mutex::new(None), stop, obs_dim, action_dim, horizon }
    }

    /// An env: an idle adapter, or a new one.
    pub(crate) fn env(self: &Arc<Self>) -> PyGoalEnv {
        let idle = self.idle.lock().ok().and_then(|mut idle| idle.pop());
        let adapter = idle.or_else(|| Python::attach(|py| self.make.call0(py)).map_err(|e| self.fail(e)).ok());
        PyGoalEnv { adapter, envs: Arc::clone(self), steps: 0 }
    }

    /// Keeps the first error and stops the run.
    fn fail(&self, error: PyErr) {
        if let Ok(mut failure) = self.failure.lock() {
            failure.get_or_insert(error);
        }
        self.stop.stop();
    }

    /// The observation of a failed call: zeros, never learned from (its step is unstable).
    fn no_observation(&self) -> GoalObservation {
        GoalObservation {
            observation: vec![0.0; self.obs_dim],
            achieved_goal: [0.0; GOAL_DIM],
            desired_goal: [0.0; GOAL_DIM],
        }
    }

    /// The adapter's `[observation, achieved_goal, desired_goal]` array as a goal observation.
    fn flat_observation(&self, array: PyReadonlyArray1<'_, f32>) -> PyResult<GoalObservation> {
        let (flat, o) = (array.as_slice()?, self.obs_dim);
        if flat.len() != o + 2 * GOAL_DIM {
            let message =
                format!("the env's observation and goals changed length from {} to {}", o + 2 * GOAL_DIM, flat.len());
            return Err(PyRuntimeError::new_err(message));
        }
        let goal = |from: usize| std::array::from_fn(|i| flat[from + i]);
        Ok(GoalObservation {
            observation: flat[..o].to_vec(),
            achieved_goal: goal(o),
            desired_goal: goal(o + GOAL_DIM),
        })
    }
}

/// One Gymnasium goal env, stepped through its Python adapter.
pub(crate) struct PyGoalEnv {
    /// `None` only when making it failed (the run is stopping).
    adapter: Option<Py<PyAny>>,
    envs: Arc<PyEnvs>,
    steps: usize,
}

impl Drop for PyGoalEnv {
    fn drop(&mut self) {
        if let (Some(adapter), Ok(mut idle)) = (self.adapter.take(), self.envs.idle.lock()) {
            idle.push(adapter);
        }
    }
}

impl PyGoalEnv {
    fn call<T>(&self, f: impl FnOnce(Python<'_>, &Bound<'_, PyAny>) -> PyResult<T>) -> Option<T> {
        let adapter = self.adapter.as_ref()?;
        Python::attach(|py| f(py, adapter.bind(py))).map_err(|e| self.envs.fail(e)).ok()
    }
}

impl Env for PyGoalEnv {
    type Observation = GoalObservation;

    fn action_dim(&self) -> usize {
        self.envs.action_dim
    }

    fn observation_dim(&self) -> usize {
        self.envs.obs_dim
    }

    fn max_episode_steps(&self) -> usize {
        self.envs.horizon
    }

    fn reset(&mut self, seed: Option<u64>) -> GoalObservation {
        self.steps = 0;
        let observation = self.call(|_, adapter| {
            let flat = adapter.call_method1("reset", (seed,))?;
            self.envs.flat_observation(flat.extract()?)
        });
        observation.unwrap_or_else(|| self.envs.no_observation())
    }

    fn step(&mut self, action: &[f32]) -> Step<GoalObservation> {
        self.steps += 1;
        let last = self.steps >= self.envs.horizon;
        let step = self.call(|py, adapter| {
            let out = adapter.call_method1("step", (PyArray1::from_slice(py, action),))?;
            let (flat, reward, terminated, truncated, is_success): (PyReadonlyArray1<f32>, f32, bool, bool, bool) =
                out.extract()?;
            if (terminated || truncated) && !last {
                let message = format!(
                    "the env ended an episode after {} of its {} steps; the HER trainer needs episodes of fixed length",
                    self.steps, self.envs.horizon
                );
                return Err(PyRuntimeError::new_err(message));
            }
            let observation = self.envs.flat_observation(flat)?;
            // A non-finite state is a blow-up of the env's physics: dropped, as the trainer drops rapier's.
            let unstable = !observation.observation.iter().all(|x| x.is_finite());
            Ok(Step { observation, reward, terminated, truncated, info: Info { is_success, unstable } })
        });
        step.unwrap_or_else(|| Step {
            observation: self.envs.no_observation(),
            reward: -1.0,
            terminated: false,
            truncated: last,
            info: Info { is_success: false, unstable: true },
        })
    }
}

impl GoalEnv for PyGoalEnv {
    fn compute_reward(&self, achieved: &[f32], desired: &[f32]) -> f32 {
        let mut out = [0.0];
        self.compute_rewards(achieved, desired, &mut out);
        out[0]
    }

    /// One call of the env's own `compute_reward` for the whole batch.
    fn compute_rewards(&self, achieved: &[f32], desired: &[f32], out: &mut [f32]) {
        let n = out.len();
        let rewards = self.call(|py, adapter| {
            let goals = |g: &[f32]| PyArray1::from_slice(py, g).reshape([n, GOAL_DIM]);
            let (achieved, desired): (Bound<'_, PyArray2<f32>>, Bound<'_, PyArray2<f32>>) =
                (goals(achieved)?, goals(desired)?);
            let rewards: PyReadonlyArray1<f32> =
                adapter.call_method1("compute_reward", (achieved, desired))?.extract()?;
            if rewards.len() != n {
                return Err(PyRuntimeError::new_err(format!(
                    "compute_reward gave {} rewards for {n} goals",
                    rewards.len()
                )));
            }
            out.copy_from_slice(rewards.as_slice()?);
            Ok(())
        });
        if rewards.is_none() {
            out.fill(-1.0);
        }
    }
}

impl HerEnv for PyGoalEnv {
    /// One Python interpreter steps them all, one at a time.
    const STEPS_IN_PARALLEL: bool = false;
}
