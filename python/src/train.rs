//! `fetch_rapier._core.train`: the `agent` trainer run in-process, on a thread of its own, while the
//! calling thread waits with the GIL released; each `progress.csv` row goes to a Python callback, and
//! Ctrl-C (KeyboardInterrupt) or an exception in the callback stops the run with a checkpoint, as Ctrl-C
//! stops `agent`.

use crate::goal_env::PyEnvs;
use agent::cli::{GoalEnvSource, RunError, train_from_args, train_from_args_on};
use agent::io::run_dir::{PROGRESS_COLUMNS, RowHook};
use agent::train::StopSignal;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::{Arc, mpsc};
use std::time::Duration;

/// How often the waiting thread takes the GIL to look for a pending KeyboardInterrupt.
const SIGNAL_POLL: Duration = Duration::from_millis(100);

/// A `progress.csv` row as a dict of its columns: counts as ints, NaN (a column that does not apply) as
/// None.
fn row_dict<'py>(py: Python<'py>, row: &[f64]) -> PyResult<Bound<'py, PyDict>> {
    let dict = PyDict::new(py);
    for (name, &value) in PROGRESS_COLUMNS.iter().zip(row) {
        match *name {
            "epoch" | "env_steps" | "updates" => dict.set_item(*name, value as u64)?,
            _ if value.is_nan() => dict.set_item(*name, py.None())?,
            _ => dict.set_item(*name, value)?,
        }
    }
    Ok(dict)
}

/// The Gymnasium env a run steps in place of rapier's task, as `fetch_rapier.train` checked it: a callable
/// that makes an adapter (`fetch_rapier.train._GoalEnv`), the env's name, and its observation length,
/// action length and episode length.
type EnvArg = (Py<PyAny>, String, usize, usize, usize);

/// Trains as `agent ARGS...` (the task, then its flags) and returns the run folders; `callback`, when
/// given, is called with each `progress.csv` row as a dict; `env`, when given, is stepped in place of
/// rapier's task. A bad setting (unknown, unparsable, out of range, not for this task) raises ValueError
/// with the line that names it; a failed run RuntimeError; an exception of the env is raised again.
#[pyfunction]
#[pyo3(signature = (args, callback=None, env=None))]
pub(crate) fn train(
    py: Python<'_>,
    args: Vec<String>,
    callback: Option<Py<PyAny>>,
    env: Option<EnvArg>,
) -> PyResult<Vec<String>> {
    let stop = StopSignal::new();
    let (send, rows) = mpsc::channel::<Vec<f64>>();
    // Behind mutexes only so that the closures may borrow them (a receiver is not Sync).
    let rows = std::sync::Mutex::new(rows);
    // The trainer waits for the callback to return before it trains on, so that the run folder holds
    // the row's own checkpoint while the callback runs (a sweep may copy it as the trial's checkpoint).
    let (done, callback_returned) = mpsc::sync_channel::<()>(1);
    let callback_returned = std::sync::Mutex::new(callback_returned);
    let hook: RowHook = Arc::new(move |row: &[f64]| {
        // Both ends live until the run ends: a send or receive can only fail after that.
        if send.send(row.to_vec()).is_ok() {
            let _ = callback_returned.lock().map(|r| r.recv());
        }
    });
    let envs = env.map(|(make, name, obs_dim, action_dim, horizon)| {
        (Arc::new(PyEnvs::new(make, stop.clone(), obs_dim, action_dim, horizon)), name)
    });
    let trainer = {
        let (stop, envs) = (stop.clone(), envs.clone());
        std::thread::spawn(move || match envs {
            None => train_from_args(&args, &stop, Some(hook)),
            Some((envs, name)) => {
                let source = GoalEnvSource { name, make: Arc::new(move || envs.env()) };
                train_from_args_on(&args, &stop, Some(hook), &source)
            }
        })
    };
    // The first error of the caller's side (KeyboardInterrupt, the callback's), raised once the run has
    // stopped and written its checkpoint.
    let mut pending: Option<PyErr> = None;
    loop {
        let next = py.detach(|| rows.lock().map(|r| r.recv_timeout(SIGNAL_POLL)).map_err(|_| ()));
        match next.map_err(|()| PyRuntimeError::new_err("the progress channel is poisoned"))? {
            Ok(row) => {
                if let (Some(cb), None) = (&callback, &pending) {
                    let called = row_dict(py, &row).and_then(|d| cb.call1(py, (d,)));
                    if let Err(e) = called {
                        stop.stop();
                        pending = Some(e);
                    }
                }
                // The trainer is waiting for this, and only this: the slot is free.
                let _ = done.send(());
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {
                if let (Err(e), None) = (py.check_signals(), &pending) {
                    stop.stop();
                    pending = Some(e);
                }
            }
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        }
    }
    let result = py.detach(|| trainer.join()).map_err(|_| PyRuntimeError::new_err("the trainer panicked"))?;
    let env_failure = envs.and_then(|(envs, _)| envs.failure.lock().ok().and_then(|mut f| f.take()));
    if let Some(e) = env_failure.or(pending) {
        return Err(e);
    }
    match result {
        Ok(runs) => Ok(runs.iter().map(|p| p.display().to_string()).collect()),
        Err(RunError::Usage(e)) => Err(PyValueError::new_err(usage_line(&e.to_string()))),
        Err(RunError::Setting(e)) => Err(PyValueError::new_err(e.to_string())),
        Err(RunError::Failed(e)) => Err(PyRuntimeError::new_err(e.to_string())),
    }
}

/// The parser's message without its usage block: the line that names the setting.
fn usage_line(message: &str) -> String {
    let first = message.lines().find(|l| !l.trim().is_empty()).unwrap_or(message);
    first.trim_start_matches("error: ").to_string()
}
