//! Open-loop replays of action sequences into traces: what `agent rollout` writes and what the MuJoCo
//! cross-check compares. A trace is a [`Table`] with one row for the state after reset (`t = 0`) and one
//! after each step.

use crate::error::{Error, Result};
use crate::io::csv::Table;
use sim::cheetah::{NQ, NV};
use sim::{Env, FetchEnv, GoalEnv, GoalObservation, HalfCheetahEnv};

/// The columns of a Fetch trace: `t,obs_0..,ag_0..2,dg_0..2,reward,success`, then, where the arm is
/// simulated, its joint angles `q_0..q_6` (rad, MuJoCo's order: shoulder pan, shoulder lift, upper-arm
/// roll, elbow flex, forearm roll, wrist flex, wrist roll).
pub fn fetch_trace_columns(env: &FetchEnv) -> Vec<String> {
    let mut columns = vec!["t".to_string()];
    columns.extend((0..env.observation_dim()).map(|i| format!("obs_{i}")));
    columns.extend((0..3).map(|i| format!("ag_{i}")));
    columns.extend((0..3).map(|i| format!("dg_{i}")));
    columns.push("reward".into());
    columns.push("success".into());
    if env.arm_joint_angles().is_some() {
        columns.extend((0..7).map(|i| format!("q_{i}")));
    }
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
    if let Some(q) = env.arm_joint_angles() {
        row.extend(q.iter().map(|v| *v as f64));
    }
    row
}

/// Runs `policy` closed-loop for one episode per seed, all rows in one trace (`t` restarts at 0 with
/// each episode): what `agent replay --run` shows. `each_state` sees the environment after each reset
/// and each step (`agent replay --gif` draws it there).
pub fn rollout_policy(
    env: &mut FetchEnv,
    seeds: &[u64],
    mut policy: impl FnMut(&GoalObservation) -> Vec<f32>,
    mut each_state: impl FnMut(&FetchEnv),
) -> Table {
    let mut table = Table::new(fetch_trace_columns(env));
    for &seed in seeds {
        let mut obs = env.reset(Some(seed));
        table.rows.push(fetch_row(env, 0, &obs));
        each_state(env);
        for t in 0..env.max_episode_steps() {
            let step = env.step(&policy(&obs));
            table.rows.push(fetch_row(env, t + 1, &step.observation));
            each_state(env);
            obs = step.observation;
        }
    }
    table
}

/// Resets `env` (object and goal prescribed or sampled from `seed`) and replays `actions`.
pub fn rollout_fetch(
    env: &mut FetchEnv,
    seed: u64,
    object_xy: Option<[f32; 2]>,
    goal: Option<[f32; 3]>,
    actions: &[Vec<f32>],
) -> Result<Table> {
    let obs = env.reset_to(Some(seed), object_xy, goal)?;
    let mut table = Table::new(fetch_trace_columns(env));
    table.rows.push(fetch_row(env, 0, &obs));
    for (t, action) in actions.iter().enumerate() {
        let step = env.step(action);
        table.rows.push(fetch_row(env, t + 1, &step.observation));
    }
    Ok(table)
}

/// The columns of a half-cheetah trace: `t,obs_0..obs_16,reward,x` (`x` is the torso's `qpos[0]`).
pub fn cheetah_trace_columns(obs_dim: usize) -> Vec<String> {
    let mut columns = vec!["t".to_string()];
    columns.extend((0..obs_dim).map(|i| format!("obs_{i}")));
    columns.push("reward".into());
    columns.push("x".into());
    columns
}

fn cheetah_row(t: usize, obs: &[f32], reward: f32, x: f32) -> Vec<f64> {
    let mut row = vec![t as f64];
    row.extend(obs.iter().map(|v| *v as f64));
    row.push(reward as f64);
    row.push(x as f64);
    row
}

/// Resets `env` from `seed` (without `reset_noise`: MuJoCo's `init_qpos`/`init_qvel` exactly) and replays
/// `actions`; row 0 is the reset state with reward 0, as in the MuJoCo traces.
pub fn rollout_cheetah(env: &mut HalfCheetahEnv, seed: u64, reset_noise: bool, actions: &[Vec<f32>]) -> Result<Table> {
    let dim = env.action_dim();
    if let Some((i, a)) = actions.iter().enumerate().find(|(_, a)| a.len() != dim) {
        return Err(Error(format!("action row {} has {} values; the half-cheetah takes {dim}", i + 1, a.len())));
    }
    env.reset_to(seed, reset_noise);
    let (qpos, qvel) = env.state();
    Ok(rollout_cheetah_from(env, &qpos, &qvel, actions))
}

/// [`rollout_cheetah`] from MuJoCo's `qpos` and `qvel` (actions of six values each).
pub fn rollout_cheetah_from(
    env: &mut HalfCheetahEnv,
    qpos: &[f32; NQ],
    qvel: &[f32; NV],
    actions: &[Vec<f32>],
) -> Table {
    env.set_state(qpos, qvel);
    let mut obs = qpos[1..].to_vec();
    obs.extend_from_slice(qvel);
    let mut table = Table::new(cheetah_trace_columns(env.observation_dim()));
    table.rows.push(cheetah_row(0, &obs, 0.0, env.torso_x()));
    for (t, action) in actions.iter().enumerate() {
        let step = env.step(action);
        table.rows.push(cheetah_row(t + 1, &step.observation, step.reward, env.torso_x()));
    }
    table
}
