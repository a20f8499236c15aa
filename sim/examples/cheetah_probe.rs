//! Tuning probe for the half-cheetah physics: replays the MuJoCo traces in `tests/data/mujoco` with a
//! `CheetahConfig` changed from the command line and prints the cross-check numbers, then times random
//! actions. Run from the workspace root:
//!
//! ```text
//! cargo run --release -p sim --example cheetah_probe -- [ps=N] [it=N] [creep=X] [mu=X] [cf=HZ] [cz=Z]
//!     [lf=HZ] [lz=Z] [pd=M] [implicit] [ccd] [short] [notime] [v] [steps=N]
//! ```
//!
//! `agent crosscheck` (agent::crosscheck::compare_cheetah) is the reference report; this is the quick loop.
use sim::cheetah::{CheetahConfig, HalfCheetahEnv};
use sim::Env;
use std::time::Instant;

fn read_csv(path: &str) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines().skip(1).map(|l| l.split(',').map(|c| c.trim().parse::<f64>().unwrap()).collect()).collect()
}

fn config_from_args() -> CheetahConfig {
    let mut c = CheetahConfig::default();
    for arg in std::env::args().skip(1) {
        let (k, v) = arg.split_once('=').unwrap_or((arg.as_str(), ""));
        let f = |v: &str| v.parse::<f32>().unwrap();
        match k {
            "ps" => c.physics_steps = v.parse().unwrap(),
            "ccd" => c.ccd = true,
            "mu" => c.friction = f(v),
            "creep" => c.creep = f(v),
            "pd" => c.prediction_distance = f(v),

            "it" => c.solver_iterations = v.parse().unwrap(),
            "cf" => c.contact_softness[0] = f(v),
            "cz" => c.contact_softness[1] = f(v),
            "lf" => c.limit_softness[0] = f(v),
            "lz" => c.limit_softness[1] = f(v),
            "implicit" => c.implicit_springs = true,
            _ => {}
        }
    }
    c
}

fn main() {
    let config = config_from_args();
    let dir = "tests/data/mujoco";
    let verbose = std::env::args().any(|a| a == "v");
    for case in ["cheetah_stand", "cheetah_gait_a", "cheetah_gait_b", "cheetah_random"] {
        let actions = read_csv(&format!("{dir}/{case}.actions.csv"));
        let reference = read_csv(&format!("{dir}/{case}.trace.csv"));
        let mut env = HalfCheetahEnv::with_config(config.clone());
        let mut rows = vec![];
        let obs = env.reset_to(0, false);
        rows.push((obs, 0.0f32, env.torso_x()));
        for a in &actions {
            let a: Vec<f32> = a.iter().map(|v| *v as f32).collect();
            let s = env.step(&a);
            rows.push((s.observation, s.reward, env.torso_x()));
        }
        let n = rows.len() - 1;
        let joint_rms = |steps: usize| {
            let mut s = 0.0;
            let mut k = 0;
            for t in 1..=steps.min(n) {
                for j in 2..8 {
                    let d = rows[t].0[j] as f64 - reference[t][1 + j];
                    s += d * d;
                    k += 1;
                }
            }
            (s / k as f64).sqrt()
        };
        let last = n;
        let dz = rows[last].0[0] as f64 - reference[last][1];
        let dp = rows[last].0[1] as f64 - reference[last][2];
        if std::env::args().any(|a| a == "short") {
            println!("{case:15} dz {dz:+.4} dp {dp:+.4} rms20 {:.3} ratio {:.2}", joint_rms(20), rows[last].2 as f64 / reference[last][19]);
            continue;
        }
        println!(
            "{case:16} z {:+.4} (mj {:+.4}, err {:+.4})  pitch {:+.4} (mj {:+.4}, err {:+.4})  rms20 {:.4} rms50 {:.4} rmsall {:.4}  x {:+.3} mj {:+.3} ratio {:.3}",
            rows[last].0[0], reference[last][1], dz, rows[last].0[1], reference[last][2], dp,
            joint_rms(20), joint_rms(50), joint_rms(n), rows[last].2, reference[last][19], rows[last].2 as f64 / reference[last][19]
        );
        if verbose {
            for t in [1, 2, 3, 5, 10, 13, 15, 20, 30, 50, 100, 200, 300] {
                if t <= n {
                    let r = &rows[t];
                    println!("  t={t:3} z {:+.4}/{:+.4} p {:+.4}/{:+.4} j {:?} mj {:?} x {:+.3}/{:+.3}", r.0[0], reference[t][1], r.0[1], reference[t][2],
                        r.0[2..8].iter().map(|v| (v * 1000.0).round() / 1000.0).collect::<Vec<_>>(),
                        reference[t][3..9].iter().map(|v| (v * 1000.0).round() / 1000.0).collect::<Vec<_>>(), r.2, reference[t][19]);
                }
            }
        }
    }
    if std::env::args().any(|a| a == "notime") { return; }
    // Timing: random actions.
    let mut env = HalfCheetahEnv::with_config(config.clone());
    env.reset(Some(0));
    let mut state = 12345u64;
    let mut rnd = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
    };
    let n: usize = std::env::args().find_map(|a| a.strip_prefix("steps=").and_then(|v| v.parse().ok())).unwrap_or(5000);
    let start = Instant::now();
    for _ in 0..n {
        let a: Vec<f32> = (0..6).map(|_| rnd()).collect();
        let s = env.step(&a);
        if s.truncated || s.terminated {
            env.reset(None);
        }
    }
    let el = start.elapsed().as_secs_f64();
    println!("{:.0} env steps/s ({:.1} us/step)", n as f64 / el, el / n as f64 * 1e6);
}
