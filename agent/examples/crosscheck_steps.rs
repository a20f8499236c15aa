//! Replays MuJoCo's traces on the simulated arm at several step lengths and prints the gripper error per
//! kind of trace (mean / max, mm) and each pushed or slid object's final error:
//! `cargo run --release -p agent --example crosscheck_steps -- 10 20` (rapier steps per action: 10 is
//! the default's 4 ms, 20 MuJoCo's 2 ms).

use agent::check::crosscheck::compare_all_fetch;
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
        let mut kinds: Vec<&str> = all.iter().map(|c| c.case.kind.as_str()).collect();
        kinds.sort();
        kinds.dedup();
        for kind in kinds {
            let of_kind: Vec<_> = all.iter().filter(|c| c.case.kind == kind).collect();
            let errors: Vec<f64> = of_kind.iter().flat_map(|c| c.gripper_errors.iter().copied()).collect();
            let mean = errors.iter().sum::<f64>() / errors.len() as f64;
            let max = errors.iter().copied().fold(0.0, f64::max);
            print!("{substeps} steps per action, {kind}: gripper {:.1} / {:.1} mm", mean * 1e3, max * 1e3);
            if kind == "push" || kind == "slide" {
                let objects: Vec<String> =
                    of_kind.iter().filter_map(|c| c.final_object_error).map(|e| format!("{:.1}", e * 1e3)).collect();
                print!("; objects end {} mm from MuJoCo's", objects.join(", "));
            }
            println!();
        }
    }
    Ok(())
}
