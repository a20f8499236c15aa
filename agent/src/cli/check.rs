//! `agent rollout`, `agent expert` and `agent crosscheck`: open-loop replays, the scripted experts and
//! the MuJoCo cross-check.

use super::PhysicsArg;
use crate::check::expert::{PickPlaceExpert, PushExpert, run_episode};
use crate::check::rollout::rollout_fetch;
use crate::config::{Task, at_least};
use crate::error::{Error, Result};
use crate::io::csv::{Table, read_actions};
use clap::{Args, ValueEnum};
use sim::{Env, HalfCheetahEnv};
use std::path::PathBuf;

pub(super) fn parse_floats<const N: usize>(flag: &str, text: &str) -> Result<[f32; N], String> {
    let parts: Vec<&str> = text.split(',').collect();
    if parts.len() != N {
        return Err(format!("{flag} takes {N} comma-separated numbers, got '{text}'"));
    }
    let mut out = [0.0; N];
    for (slot, part) in out.iter_mut().zip(parts) {
        let value: f32 = part.trim().parse().map_err(|_| format!("{flag}: '{part}' is not a number"))?;
        if !value.is_finite() {
            return Err(format!("{flag}: '{part}' is not a finite number"));
        }
        *slot = value;
    }
    Ok(out)
}

pub(super) fn parse_xy(text: &str) -> Result<[f32; 2], String> {
    parse_floats::<2>("--object", text)
}

pub(super) fn parse_xyz(text: &str) -> Result<[f32; 3], String> {
    parse_floats::<3>("--goal", text)
}

#[derive(Args, Debug)]
pub(super) struct RolloutArgs {
    /// Environment.
    #[arg(long, value_enum)]
    pub(super) env: Task,
    /// The block's start x,y on the table (sampled from --seed if absent).
    #[arg(long, value_parser = parse_xy)]
    pub(super) object: Option<[f32; 2]>,
    /// The goal x,y,z (sampled from --seed if absent).
    #[arg(long, value_parser = parse_xyz)]
    pub(super) goal: Option<[f32; 3]>,
    /// Seed of the reset.
    #[arg(long, default_value_t = 0, allow_negative_numbers = true, value_parser = at_least::<u64>(0))]
    pub(super) seed: u64,
    /// Half-cheetah: start exactly at MuJoCo's init_qpos / init_qvel.
    #[arg(long)]
    pub(super) no_reset_noise: bool,
    #[command(flatten)]
    pub(super) physics: PhysicsArg,
    /// Actions CSV: header a0,a1,a2,a3 (a0..a5 for the cheetah), one row per step.
    #[arg(long)]
    pub(super) actions: PathBuf,
    /// Trace CSV to write: t,obs_*,ag_*,dg_*,reward,success (cheetah: t,obs_*,reward,x); row 0 is the
    /// state after reset.
    #[arg(long)]
    pub(super) out: PathBuf,
}

#[derive(Args, Debug)]
pub(super) struct ExpertArgs {
    /// pick-place or push.
    #[arg(long, value_enum)]
    pub(super) env: Task,
    /// Episodes to run.
    #[arg(long, default_value_t = 100, allow_negative_numbers = true, value_parser = at_least::<u64>(1))]
    pub(super) episodes: u64,
    /// Seed of the first episode; episode i uses seed + i.
    #[arg(long, default_value_t = 0, allow_negative_numbers = true, value_parser = at_least::<u64>(0))]
    pub(super) seed: u64,
    #[command(flatten)]
    pub(super) physics: PhysicsArg,
}

#[derive(Args, Debug)]
pub(super) struct CrosscheckArgs {
    /// Folder with manifest.json and the recorded traces.
    #[arg(long, default_value = "tests/data/mujoco")]
    pub(super) data: PathBuf,
    /// Also print one line per trace.
    #[arg(long)]
    pub(super) details: bool,
    #[command(flatten)]
    pub(super) physics: PhysicsArg,
}

pub(super) fn rollout(args: RolloutArgs) -> Result<()> {
    let trace: Table = match args.env.fetch() {
        Some(kind) => {
            if args.no_reset_noise {
                return Err(Error("--no-reset-noise applies to --env half-cheetah only".into()));
            }
            let mut env = args.physics.env(kind)?;
            let actions = read_actions(&args.actions, env.action_dim())?;
            rollout_fetch(&mut env, args.seed, args.object, args.goal, &actions)?
        }
        None => {
            if args.object.is_some() || args.goal.is_some() {
                return Err(Error("--object and --goal apply to the Fetch tasks only".into()));
            }
            let mut env = HalfCheetahEnv::new();
            let actions = read_actions(&args.actions, env.action_dim())?;
            crate::check::rollout::rollout_cheetah(&mut env, args.seed, !args.no_reset_noise, &actions)?
        }
    };
    trace.write(&args.out)?;
    println!("wrote {} rows to {}", trace.rows.len(), args.out.display());
    Ok(())
}

pub(super) fn expert(args: ExpertArgs) -> Result<()> {
    let kind = args.env.fetch().ok_or_else(|| Error("--env half-cheetah has no scripted expert".into()))?;
    let mut env = args.physics.env(kind)?;
    let mut successes = 0u64;
    for i in 0..args.episodes {
        let seed = args.seed + i;
        let (_, success) = match args.env {
            Task::PickPlace => run_episode::<PickPlaceExpert>(&mut env, seed),
            Task::Push => run_episode::<PushExpert>(&mut env, seed),
            other => {
                return Err(Error(format!(
                    "--env {}: the scripted expert exists for pick-place and push only",
                    other.to_possible_value().map_or("?".into(), |v| v.get_name().to_string())
                )));
            }
        };
        successes += success as u64;
    }
    println!("episodes: {}", args.episodes);
    println!("success_rate: {:.3}", successes as f64 / args.episodes as f64);
    Ok(())
}

pub(super) fn crosscheck(args: CrosscheckArgs) -> Result<()> {
    let comparisons = crate::check::crosscheck::compare_all_fetch(&args.data, &args.physics.physics()?)?;
    if args.details {
        print!("{}", crate::check::crosscheck::fetch_details(&comparisons));
    }
    print!("{}", crate::check::crosscheck::fetch_report(&comparisons));
    println!();
    let cheetah = crate::check::crosscheck::compare_all_cheetah(&args.data)?;
    print!("{}", crate::check::crosscheck::cheetah_report(&cheetah));
    Ok(())
}
