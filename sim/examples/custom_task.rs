//! A new goal task as a small set of differences from a Fetch task, as gymnasium-robotics builds its
//! tasks: FetchPush with goals sampled from a wider square (25 cm each side of the gripper's start
//! instead of 15) and a 2 cm success radius instead of 5.
//! `cargo run --release -p sim --example custom_task`.

use sim::{Env, FetchEnv, FetchPhysics, FetchTask, GoalEnv, TaskKind};

fn main() {
    let task = FetchTask { distance_threshold: 0.02, target_range: 0.25, ..FetchTask::new(TaskKind::Push) };
    let mut env = FetchEnv::with_physics(task, FetchPhysics::default());
    for seed in 0..3 {
        let obs = env.reset(Some(seed));
        println!("seed {seed}: block {:?}, goal {:?}", obs.achieved_goal, obs.desired_goal);
    }
    // 3 cm away: a success in FetchPush, not in this task.
    let goal = env.goal();
    let near = [goal[0] + 0.03, goal[1], goal[2]];
    println!("reward 3 cm from the goal: {}", env.compute_reward(&near, &goal));
}
