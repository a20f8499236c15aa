//! Loads a trained policy from a run folder and acts with it in its task:
//! `cargo run --release -p agent --example act -- RUN_DIR` (a run of `agent reach --epochs 1 --out RUN_DIR`
//! takes about 10 s).

use agent::GoalAgent;
use agent::io::checkpoint::Checkpoint;
use sim::{Env, FetchEnv, FetchTask};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let run = std::env::args().nth(1).ok_or("usage: act RUN_DIR")?;
    let config = agent::io::run_dir::read_config(run.as_ref())?;
    // The policy where training stands; `Checkpoint::Best` loads the best-scoring epoch's.
    let (agent, kind) = GoalAgent::from_run(run.as_ref(), &config, Checkpoint::Last)?;
    // The physics the run trained in: its model, contact solve and steps per action.
    let mut env = FetchEnv::with_physics(FetchTask::new(kind), config.fetch_physics());
    let mut successes = 0;
    let episodes = 10;
    for seed in 0..episodes {
        let mut obs = env.reset(Some(seed));
        loop {
            // One observation here; `act` takes a batch and returns the actions row after row.
            let action = agent.act(std::slice::from_ref(&obs));
            let step = env.step(&action);
            obs = step.observation;
            if step.terminated || step.truncated {
                successes += step.info.is_success as u64;
                break;
            }
        }
    }
    println!("{}: success_rate {:.2} over {episodes} episodes", kind.gym_id(), successes as f64 / episodes as f64);
    Ok(())
}
