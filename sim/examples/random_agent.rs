//! A random agent on FetchPickAndPlace through the `Env` and `GoalEnv` traits, as Gymnasium's
//! `env.step(env.action_space.sample())` loop: `cargo run --release -p sim --example random_agent`.

use rand::{RngExt, SeedableRng};
use sim::{Env, FetchEnv, GoalEnv, TaskKind};

fn main() {
    let mut env = FetchEnv::new(TaskKind::PickAndPlace);
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(0);
    let (mut successes, episodes) = (0, 10);
    for episode in 0..episodes {
        let mut obs = env.reset(Some(episode));
        let mut episode_return = 0.0;
        loop {
            let action: Vec<f32> = (0..env.action_dim()).map(|_| rng.random_range(-1.0..1.0)).collect();
            let step = env.step(&action);
            // The reward can be recomputed for any goal: what HER relabelling does.
            assert_eq!(step.reward, env.compute_reward(&step.observation.achieved_goal, &obs.desired_goal));
            episode_return += step.reward;
            obs = step.observation;
            if step.terminated || step.truncated {
                successes += step.info.is_success as usize;
                break;
            }
        }
        println!("episode {episode}: return {episode_return}, block at {:?}", obs.achieved_goal);
    }
    println!("success_rate: {:.2}", successes as f64 / episodes as f64);
}
