use sim::{Env, FetchEnv, PhysicsModel, TaskKind};
fn main() {
    let name = std::env::args().nth(1).unwrap();
    let kind: TaskKind = std::env::args().nth(2).unwrap().parse().unwrap();
    let text = std::fs::read_to_string(format!("tests/data/mujoco/{name}.actions.csv")).unwrap();
    let mut env = FetchEnv::with_model(kind, PhysicsModel::Arm);
    env.reset(Some(0));
    for (t, line) in text.lines().skip(1).enumerate() {
        let a: Vec<f32> = line.split(',').map(|v| v.parse().unwrap()).collect();
        let s = env.step(&a);
        if (t + 1) % 3 == 0 {
            let q = env.arm_joint_angles().unwrap();
            let r = env.gripper_rotation();
            println!("{} {}  grip {:.4} {:.4} {:.4}  quat {:.4} {:.4} {:.4} {:.4}", t + 1, q.iter().map(|v| format!("{v:6.3}")).collect::<Vec<_>>().join(" "), s.observation.observation[0], s.observation.observation[1], s.observation.observation[2], r[0], r[1], r[2], r[3]);
        }
    }
}
