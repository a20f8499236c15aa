//! Replays MuJoCo's traces on the simulated arm at several step lengths and prints `agent crosscheck
//! --details`'s lines and table for each: `cargo run --release -p agent --example crosscheck_steps -- 10
//! 20` (rapier steps per action: 10 is the default's 4 ms, 20 MuJoCo's 2 ms).

use agent::check::crosscheck::{compare_all_fetch, fetch_details, fetch_report};
use sim::FetchPhysics;
use std::path::Path;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let counts: Vec<usize> = std::env::args().skip(1).map(|a| a.parse()).collect::<Result<_, _>>()?;
    if counts.is_empty() || counts.contains(&0) {
        return Err("usage: crosscheck_steps STEPS_PER_ACTION... (each at least 1)".into());
    }
    for substeps in counts {
        let physics = FetchPhysics { substeps, ..FetchPhysics::arm() };
        let all = compare_all_fetch(Path::new("tests/data/mujoco"), &physics)?;
        println!("{substeps} steps per action:\n{}\n{}", fetch_details(&all), fetch_report(&all));
    }
    Ok(())
}
