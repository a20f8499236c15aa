//! Open-loop replays of action sequences into traces: what `agent rollout` writes and what the MuJoCo
//! cross-check compares. A trace is a [`Table`] with one row for the state after reset (`t = 0`) and one
//! after each step.

use crate::csvio::Table;
use crate::error::CliResult;
use sim::{Env, FetchEnv, GoalEnv, GoalObservation};

/// The columns of a Fetch trace: `t,obs_0..,ag_0..2,dg_0..2,reward,success`.
pub fn fetch_trace_columns(obs_dim: usize) -> Vec<String> {
    let mut columns = vec!["t".to_string()];
    columns.extend((0..obs_dim).map(|i| format!("obs_{i}")));
    columns.extend((0..3).map(|i| format!("ag_{i}")));
    columns.extend((0..3).map(|i| format!("dg_{i}")));
    columns.push("reward".into());
    columns.push("success".into());
    columns
}

fn fetch_row(env: &FetchEnv, t: usize, obs: &GoalObservation) -> Vec<f64> {
    let reward = env.compute_reward(&obs.achieved_goal, &obs.desired_goal);
    let mut row = vec![t as f64];
    row.extend(obs.observation.iter().map(|v| *v as f64));
    row.extend(obs.achieved_goal.iter().map(|v| *v as f64));
    row.extend(obs.desired_goal.iter().map(|v| *v as f64));
    row.push(reward as f64);
    row.push(if reward == 0.0 { 1.0 } else { 0.0 });
    row
}

/// Resets `env` (object and goal prescribed or sampled from `seed`) and replays `actions`.
pub fn rollout_fetch(
    env: &mut FetchEnv,
    seed: u64,
    object_xy: Option<[f32; 2]>,
    goal: Option<[f32; 3]>,
    actions: &[Vec<f32>],
) -> CliResult<Table> {
    let obs = env.reset_to(Some(seed), object_xy, goal)?;
    let mut table = Table::new(fetch_trace_columns(env.observation_dim()));
    table.rows.push(fetch_row(env, 0, &obs));
    for (t, action) in actions.iter().enumerate() {
        let step = env.step(action);
        table.rows.push(fetch_row(env, t + 1, &step.observation));
    }
    Ok(table)
}
