//! The MuJoCo cross-check: traces recorded in MuJoCo by `tools/mujoco_traces/record.py` are replayed here
//! from the same start state with the same actions, and the trajectories compared. `agent crosscheck`
//! prints the table the README shows; `tests/mujoco_crosscheck.rs` holds the thresholds.

use crate::csvio::{read_actions, Table};
use crate::error::{CliError, CliResult};
use crate::rollout::rollout_fetch;
use serde::Deserialize;
use sim::{Env, FetchEnv, TaskKind};
use std::path::Path;

/// One recorded trace, as listed in `manifest.json`.
#[derive(Debug, Clone, Deserialize)]
pub struct TraceCase {
    /// File stem of `<name>.actions.csv` and `<name>.trace.csv`.
    pub name: String,
    /// Environment name (`reach`, `push`, `pick-place`, `slide`, `half-cheetah`).
    pub env: String,
    /// What the actions do: `free`, `push`, `pick-place`, `slide`, `stand`, `gait`.
    pub kind: String,
    /// The block's start x, y.
    pub object: Option<[f32; 2]>,
    /// The goal.
    pub goal: Option<[f32; 3]>,
    /// Whether the episode ended in success in MuJoCo.
    #[serde(default)]
    pub success: Option<bool>,
}

/// Reads `manifest.json` in `dir`.
pub fn load_manifest(dir: &Path) -> CliResult<Vec<TraceCase>> {
    let path = dir.join("manifest.json");
    let text = std::fs::read_to_string(&path).map_err(|e| CliError::file(&path, None, format!("cannot read: {e}")))?;
    serde_json::from_str(&text).map_err(|e| CliError::file(&path, Some(e.line() as u64), format!("bad manifest: {e}")))
}

/// How one Fetch trace replayed here compares with MuJoCo's.
#[derive(Debug, Clone)]
pub struct FetchComparison {
    /// The trace.
    pub case: TraceCase,
    /// Gripper position error (m) after each step.
    pub gripper_errors: Vec<f64>,
    /// Finger opening error (m) after each step (mean of the two fingers).
    pub finger_errors: Vec<f64>,
    /// Object position error (m) at the last step, with an object.
    pub final_object_error: Option<f64>,
    /// Success at the last step here.
    pub success_here: bool,
    /// Success at the last step in MuJoCo.
    pub success_mujoco: bool,
}

fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt()
}

fn columns(table: &Table, row: usize, names: &[String]) -> Vec<f64> {
    names.iter().map(|n| table.rows[row][table.column_index(n).expect("trace column")]).collect()
}

/// Replays one Fetch trace and compares it.
pub fn compare_fetch(dir: &Path, case: &TraceCase) -> CliResult<FetchComparison> {
    let kind: TaskKind = case.env.parse().map_err(CliError)?;
    let mut env = FetchEnv::new(kind);
    let actions = read_actions(&dir.join(format!("{}.actions.csv", case.name)), env.action_dim())?;
    let reference_path = dir.join(format!("{}.trace.csv", case.name));
    let reference = Table::read(&reference_path, false)?;
    let ours = rollout_fetch(&mut env, 0, case.object, case.goal, &actions)?;
    if reference.columns != ours.columns || reference.rows.len() != ours.rows.len() {
        return Err(CliError::file(&reference_path, None, "trace does not have this task's columns and rows"));
    }
    let grip: Vec<String> = (0..3).map(|i| format!("obs_{i}")).collect();
    let (f0, f1) = if env.observation_dim() == 25 { ("obs_9", "obs_10") } else { ("obs_3", "obs_4") };
    let fingers = vec![f0.to_string(), f1.to_string()];
    let achieved: Vec<String> = (0..3).map(|i| format!("ag_{i}")).collect();
    let steps = 1..reference.rows.len();
    let gripper_errors = steps.clone().map(|t| distance(&columns(&ours, t, &grip), &columns(&reference, t, &grip))).collect();
    let finger_errors = steps
        .map(|t| {
            let (a, b) = (columns(&ours, t, &fingers), columns(&reference, t, &fingers));
            ((a[0] - b[0]).abs() + (a[1] - b[1]).abs()) / 2.0
        })
        .collect();
    let last = reference.rows.len() - 1;
    let final_object_error = env
        .task()
        .has_object
        .then(|| distance(&columns(&ours, last, &achieved), &columns(&reference, last, &achieved)));
    let success_column = reference.column_index("success").expect("trace column");
    Ok(FetchComparison {
        case: case.clone(),
        gripper_errors,
        finger_errors,
        final_object_error,
        success_here: ours.rows[last][success_column] == 1.0,
        success_mujoco: reference.rows[last][success_column] == 1.0,
    })
}

/// Replays every Fetch trace of the manifest.
pub fn compare_all_fetch(dir: &Path) -> CliResult<Vec<FetchComparison>> {
    load_manifest(dir)?
        .iter()
        .filter(|c| c.env != "half-cheetah")
        .map(|c| compare_fetch(dir, c))
        .collect()
}

fn mean(values: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    if n == 0 { f64::NAN } else { sum / n as f64 }
}

/// The README's cross-check table, as markdown rows.
pub fn fetch_report(comparisons: &[FetchComparison]) -> String {
    let mut out = String::from(
        "| traces | kind | n | gripper error mean / max (mm) | finger error mean (mm) | final object error median / max (mm) | object within 3 cm | success here / MuJoCo |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    let mut groups: Vec<(String, String)> = Vec::new();
    for c in comparisons {
        let key = (c.case.env.clone(), c.case.kind.clone());
        if !groups.contains(&key) {
            groups.push(key);
        }
    }
    for (env, kind) in groups {
        let group: Vec<&FetchComparison> = comparisons.iter().filter(|c| c.case.env == env && c.case.kind == kind).collect();
        let grip_mean = mean(group.iter().flat_map(|c| c.gripper_errors.iter().copied())) * 1000.0;
        let grip_max = group.iter().flat_map(|c| c.gripper_errors.iter().copied()).fold(0.0, f64::max) * 1000.0;
        let finger_mean = mean(group.iter().flat_map(|c| c.finger_errors.iter().copied())) * 1000.0;
        let mut object: Vec<f64> = group.iter().filter_map(|c| c.final_object_error).collect();
        object.sort_by(f64::total_cmp);
        let (object_cell, within_cell) = if object.is_empty() {
            ("-".to_string(), "-".to_string())
        } else {
            let within = object.iter().filter(|e| **e <= 0.03).count();
            (
                format!("{:.1} / {:.1}", object[object.len() / 2] * 1000.0, object[object.len() - 1] * 1000.0),
                format!("{within} / {}", object.len()),
            )
        };
        let here = group.iter().filter(|c| c.success_here).count();
        let mujoco = group.iter().filter(|c| c.success_mujoco).count();
        out.push_str(&format!(
            "| {env} | {kind} | {} | {grip_mean:.1} / {grip_max:.1} | {finger_mean:.1} | {object_cell} | {within_cell} | {here} / {mujoco} |\n",
            group.len()
        ));
    }
    out
}

/// One line per trace: name, gripper error mean and max, final object error (mm).
pub fn fetch_details(comparisons: &[FetchComparison]) -> String {
    comparisons
        .iter()
        .map(|c| {
            let max = c.gripper_errors.iter().copied().fold(0.0, f64::max);
            format!(
                "{:<22} gripper mean {:6.1} max {:6.1}  object {:>6}\n",
                c.case.name,
                mean(c.gripper_errors.iter().copied()) * 1000.0,
                max * 1000.0,
                c.final_object_error.map_or("-".into(), |e| format!("{:.1}", e * 1000.0))
            )
        })
        .collect()
}
