//! Probes the simulated arm against the single-body model: driving back into the robot, and speed.
use sim::{Env, FetchEnv, PhysicsModel, TaskKind};
use std::time::Instant;
fn main() {
    for model in [PhysicsModel::Gripper, PhysicsModel::Arm] {
        let mut env = FetchEnv::with_model(TaskKind::PickAndPlace, model);
        env.reset(Some(0));
        let mut last = [0.0; 3];
        for _ in 0..50 { last = env.gripper_pos(); env.step(&[-1.0, 0.0, 0.0, 0.0]); }
        println!("{}: after 50 steps of -x: grip {:?} arm q {:?}", model.name(), env.gripper_pos(), env.arm_joint_angles());
        let _ = last;
        let mut env = FetchEnv::with_model(TaskKind::PickAndPlace, model);
        let n = 20_000; let t = Instant::now(); let mut s: u64 = 1;
        for i in 0..n {
            if i % 50 == 0 { env.reset(Some(i as u64)); }
            let mut a = [0.0f32; 4];
            for v in &mut a { s ^= s << 13; s ^= s >> 7; s ^= s << 17; *v = (s % 2001) as f32 / 1000.0 - 1.0; }
            env.step(&a);
        }
        println!("{}: env_steps_per_sec {:.0}", model.name(), n as f64 / t.elapsed().as_secs_f64());
    }
}
