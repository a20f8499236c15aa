//! The MuJoCo cross-check: traces recorded in MuJoCo by `tools/mujoco_traces/record.py` are replayed here
//! from the same start state with the same actions, and the trajectories compared. `agent crosscheck`
//! prints the table docs/physics.md shows; `tests/mujoco_crosscheck.rs` holds the thresholds.

use crate::check::rollout::{cheetah_trace_columns, rollout_cheetah_from, rollout_fetch};
use crate::error::{Error, Result};
use crate::io::csv::{Table, read_actions};
use serde::Deserialize;
use sim::cheetah::{NQ, NV};
use sim::{CheetahConfig, Env, FetchEnv, FetchPhysics, FetchTask, HalfCheetahEnv, TaskKind};
use std::path::Path;

/// One recorded trace, as listed in `manifest.json`.
#[derive(Debug, Clone, Deserialize)]
pub struct TraceCase {
    /// File stem of `<name>.actions.csv` and `<name>.trace.csv`.
    pub name: String,
    /// Environment name (`reach`, `push`, `pick-place`, `slide`, `half-cheetah`).
    pub env: String,
    /// What the actions do: `free`, `free-path` (an expert's recorded actions with the block parked
    /// out of the way), `free-edge` (out past the goal range until the arm's reach stops the gripper),
    /// `push`, `pick-place`, `slide`, `stand`, `gait`.
    pub kind: String,
    /// The block's start x, y.
    pub object: Option<[f32; 2]>,
    /// The goal.
    pub goal: Option<[f32; 3]>,
    /// Whether the episode ended in success in MuJoCo.
    #[serde(default)]
    pub success: Option<bool>,
    /// Geom pairs that touched in MuJoCo during a free-space trace but not at its start (the arm
    /// against the robot's head, say), which the gripper model cannot reproduce.
    #[serde(default)]
    pub new_contacts: Vec<[String; 2]>,
}

/// Reads `manifest.json` in `dir`.
pub fn load_manifest(dir: &Path) -> Result<Vec<TraceCase>> {
    let path = dir.join("manifest.json");
    let text = std::fs::read_to_string(&path).map_err(|e| Error::file(&path, None, format!("cannot read: {e}")))?;
    serde_json::from_str(&text).map_err(|e| Error::file(&path, Some(e.line() as u64), format!("bad manifest: {e}")))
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
    /// RMS of the 7 arm joint angles' difference (rad) over the trace, where both sides have them.
    pub joint_rms: Option<f64>,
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
pub fn compare_fetch(dir: &Path, case: &TraceCase, physics: &FetchPhysics) -> Result<FetchComparison> {
    let kind: TaskKind = case.env.parse().map_err(Error)?;
    let mut env = FetchEnv::with_physics(FetchTask::new(kind), physics.clone());
    let actions = read_actions(&dir.join(format!("{}.actions.csv", case.name)), env.action_dim())?;
    let reference_path = dir.join(format!("{}.trace.csv", case.name));
    let reference = Table::read(&reference_path, false)?;
    let ours = rollout_fetch(&mut env, 0, case.object, case.goal, &actions)?;
    // MuJoCo's traces may carry the arm's joint angles where the model here has none: compare by name.
    let has = |table: &Table, name: &String| table.column_index(name).is_some();
    let shared: Vec<&String> = ours.columns.iter().filter(|c| !c.starts_with("q_")).collect();
    if !shared.iter().all(|c| has(&reference, c)) || reference.rows.len() != ours.rows.len() {
        return Err(Error::file(&reference_path, None, "trace does not have this task's columns and rows"));
    }
    let grip: Vec<String> = (0..3).map(|i| format!("obs_{i}")).collect();
    let (f0, f1) = if env.observation_dim() == 25 { ("obs_9", "obs_10") } else { ("obs_3", "obs_4") };
    let fingers = vec![f0.to_string(), f1.to_string()];
    let achieved: Vec<String> = (0..3).map(|i| format!("ag_{i}")).collect();
    let steps = 1..reference.rows.len();
    let gripper_errors =
        steps.clone().map(|t| distance(&columns(&ours, t, &grip), &columns(&reference, t, &grip))).collect();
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
    let joints: Vec<String> = (0..7).map(|i| format!("q_{i}")).collect();
    let joint_rms = joints.iter().all(|c| has(&ours, c) && has(&reference, c)).then(|| {
        let squares: Vec<f64> = (1..reference.rows.len())
            .flat_map(|t| {
                columns(&ours, t, &joints)
                    .into_iter()
                    .zip(columns(&reference, t, &joints))
                    .map(|(a, b)| (a - b) * (a - b))
            })
            .collect();
        mean(squares.into_iter()).sqrt()
    });
    let success_column = reference.column_index("success").expect("trace column");
    Ok(FetchComparison {
        case: case.clone(),
        gripper_errors,
        finger_errors,
        final_object_error,
        joint_rms,
        success_here: ours.rows[last][ours.column_index("success").expect("trace column")] == 1.0,
        success_mujoco: reference.rows[last][success_column] == 1.0,
    })
}

/// Replays every Fetch trace of the manifest.
pub fn compare_all_fetch(dir: &Path, physics: &FetchPhysics) -> Result<Vec<FetchComparison>> {
    load_manifest(dir)?.iter().filter(|c| c.env != "half-cheetah").map(|c| compare_fetch(dir, c, physics)).collect()
}

fn mean(values: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    if n == 0 { f64::NAN } else { sum / n as f64 }
}

/// The cross-check table of docs/physics.md, as markdown rows.
pub fn fetch_report(comparisons: &[FetchComparison]) -> String {
    let mut out = String::from(
        "| traces | kind | n | gripper error mean / max (mm) | finger error mean (mm) | arm joint RMS (rad) | final object error median / max (mm) | object within 3 cm | success here / MuJoCo |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    let mut groups: Vec<(String, String)> = Vec::new();
    for c in comparisons {
        let key = (c.case.env.clone(), c.case.kind.clone());
        if !groups.contains(&key) {
            groups.push(key);
        }
    }
    for (env, kind) in groups {
        let group: Vec<&FetchComparison> =
            comparisons.iter().filter(|c| c.case.env == env && c.case.kind == kind).collect();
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
        let rms: Vec<f64> = group.iter().filter_map(|c| c.joint_rms).collect();
        let joint_cell = if rms.is_empty() {
            "-".to_string()
        } else {
            format!("{:.3}", (rms.iter().map(|r| r * r).sum::<f64>() / rms.len() as f64).sqrt())
        };
        let here = group.iter().filter(|c| c.success_here).count();
        let mujoco = group.iter().filter(|c| c.success_mujoco).count();
        out.push_str(&format!(
            "| {env} | {kind} | {} | {grip_mean:.1} / {grip_max:.1} | {finger_mean:.1} | {joint_cell} | {object_cell} | {within_cell} | {here} / {mujoco} |\n",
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

/// How one half-cheetah trace replayed here compares with MuJoCo's (`HalfCheetah-v5`, reset noise 0).
#[derive(Debug, Clone)]
pub struct CheetahComparison {
    /// The trace.
    pub case: TraceCase,
    /// Steps replayed.
    pub steps: usize,
    /// Torso height offset `rootz` (m) at the last step, here and in MuJoCo.
    pub rootz: [f64; 2],
    /// Torso pitch `rooty` (rad) at the last step, here and in MuJoCo.
    pub rooty: [f64; 2],
    /// RMS of the six leg joint angles' difference (rad) over the first 20 steps (or fewer).
    pub joint_rms_20: f64,
    /// The same over the whole trace.
    pub joint_rms_all: f64,
    /// Torso x (m) at the last step, here and in MuJoCo.
    pub x: [f64; 2],
    /// One action step from each of MuJoCo's states: the largest difference of a leg joint angle (rad)
    /// after it, over the trace. Free of the chaos that grows a trajectory's difference, this is the
    /// model's own error.
    pub step_joint_max: f64,
    /// The same for the torso height `rootz` (m).
    pub step_height_max: f64,
    /// Steps the replay follows MuJoCo's trace from its start, every leg joint within
    /// [`TRACKING_TOLERANCE`] of MuJoCo's: where chaos has not yet parted the two.
    pub tracked_steps: usize,
}

/// A leg joint this far from MuJoCo's (rad) ends [`CheetahComparison::tracked_steps`].
pub const TRACKING_TOLERANCE: f64 = 0.05;

impl CheetahComparison {
    /// Settled torso height error (m), here minus MuJoCo.
    pub fn height_error(&self) -> f64 {
        self.rootz[0] - self.rootz[1]
    }

    /// Settled pitch error (rad), here minus MuJoCo.
    pub fn pitch_error(&self) -> f64 {
        self.rooty[0] - self.rooty[1]
    }

    /// Distance run here over MuJoCo's (negative: opposite directions).
    pub fn distance_ratio(&self) -> f64 {
        self.x[0] / self.x[1]
    }
}

/// Replays one half-cheetah trace with the default physics and compares it.
pub fn compare_cheetah(dir: &Path, case: &TraceCase) -> Result<CheetahComparison> {
    compare_cheetah_with(dir, case, CheetahConfig::default())
}

/// [`compare_cheetah`] with explicit settings (for tuning the physics).
pub fn compare_cheetah_with(dir: &Path, case: &TraceCase, config: CheetahConfig) -> Result<CheetahComparison> {
    if case.env != "half-cheetah" {
        return Err(Error(format!("trace '{}' is a {} trace, not half-cheetah", case.name, case.env)));
    }
    let mut env = HalfCheetahEnv::with_config(config);
    let actions = read_actions(&dir.join(format!("{}.actions.csv", case.name)), env.action_dim())?;
    let reference_path = dir.join(format!("{}.trace.csv", case.name));
    let reference = Table::read(&reference_path, false)?;
    let state_at = |t: usize| {
        let (x, obs) = (reference.column_index("x"), reference.column_index("obs_0"));
        let row = &reference.rows[t];
        let (x, obs) = (x.expect("trace column x"), obs.expect("trace column obs_0"));
        let qpos: [f32; NQ] = std::array::from_fn(|i| if i == 0 { row[x] } else { row[obs + i - 1] } as f32);
        let qvel: [f32; NV] = std::array::from_fn(|i| row[obs + NQ - 1 + i] as f32);
        (qpos, qvel)
    };
    if reference.columns != cheetah_trace_columns(env.observation_dim()) || reference.rows.len() != actions.len() + 1 {
        return Err(Error::file(&reference_path, None, "trace does not have the half-cheetah's columns and rows"));
    }
    // Each trace starts where MuJoCo's did: its first row.
    let (qpos, qvel) = state_at(0);
    let ours = rollout_cheetah_from(&mut env, &qpos, &qvel, &actions);
    let (mut step_joint_max, mut step_height_max) = (0.0f64, 0.0f64);
    for (t, action) in actions.iter().enumerate() {
        let (qpos, qvel) = state_at(t);
        env.set_state(&qpos, &qvel);
        env.step(action);
        let (after, mujoco) = (env.qpos(), state_at(t + 1).0);
        for i in 3..NQ {
            step_joint_max = step_joint_max.max((after[i] as f64 - mujoco[i] as f64).abs());
        }
        step_height_max = step_height_max.max((after[1] as f64 - mujoco[1] as f64).abs());
    }
    let last = reference.rows.len() - 1;
    let pair = |name: &str| {
        let i = reference.column_index(name).expect("trace column");
        [ours.rows[last][i], reference.rows[last][i]]
    };
    // obs_0 = rootz, obs_1 = rooty, obs_2..obs_7 = bthigh, bshin, bfoot, fthigh, fshin, ffoot.
    let joints: Vec<String> = (2..8).map(|i| format!("obs_{i}")).collect();
    let rms = |steps: usize| {
        let sq: Vec<f64> = (1..=steps.min(last))
            .flat_map(|t| {
                let (a, b) = (columns(&ours, t, &joints), columns(&reference, t, &joints));
                a.into_iter().zip(b).map(|(x, y)| (x - y) * (x - y)).collect::<Vec<_>>()
            })
            .collect();
        mean(sq.into_iter()).sqrt()
    };
    let tracked_steps = (1..=last)
        .find(|&t| {
            let (a, b) = (columns(&ours, t, &joints), columns(&reference, t, &joints));
            a.into_iter().zip(b).any(|(x, y)| (x - y).abs() > TRACKING_TOLERANCE)
        })
        .map_or(last, |t| t - 1);
    Ok(CheetahComparison {
        case: case.clone(),
        steps: last,
        rootz: pair("obs_0"),
        rooty: pair("obs_1"),
        joint_rms_20: rms(20),
        joint_rms_all: rms(last),
        x: pair("x"),
        step_joint_max,
        step_height_max,
        tracked_steps,
    })
}

/// Replays every half-cheetah trace of the manifest.
pub fn compare_all_cheetah(dir: &Path) -> Result<Vec<CheetahComparison>> {
    load_manifest(dir)?.iter().filter(|c| c.env == "half-cheetah").map(|c| compare_cheetah(dir, c)).collect()
}

/// The cheetah cross-check as markdown: one row per trace, with the steps the replay follows MuJoCo's
/// trajectory ([`CheetahComparison::tracked_steps`]), the state at the end here and in MuJoCo, and the
/// largest errors of one action step from MuJoCo's states.
pub fn cheetah_report(comparisons: &[CheetahComparison]) -> String {
    let mut out = String::from(
        "| trace | kind | steps | tracked | rootz here / MuJoCo (m) | rooty here / MuJoCo (rad) | joint RMS 20 steps / all (rad) | x here / MuJoCo (m) | one step: joint / height max |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for c in comparisons {
        out.push_str(&format!(
            "| {} | {} | {} | {} | {:.4} / {:.4} | {:.3} / {:.3} | {:.3} / {:.3} | {:.2} / {:.2} | {:.1e} rad / {:.1e} m |\n",
            c.case.name,
            c.case.kind,
            c.steps,
            c.tracked_steps,
            c.rootz[0],
            c.rootz[1],
            c.rooty[0],
            c.rooty[1],
            c.joint_rms_20,
            c.joint_rms_all,
            c.x[0],
            c.x[1],
            c.step_joint_max,
            c.step_height_max
        ));
    }
    out
}
