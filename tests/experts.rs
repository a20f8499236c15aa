//! The physics' sanity check for grasping and pushing: the scripted experts, which succeed in 200 of 200
//! episodes in MuJoCo, must succeed here too.

use agent::check::expert::{PickPlaceExpert, PushExpert, grasp_start, run_episode};
use sim::fetch::{OBS_GRIPPER_POS, OBS_OBJECT_POS};
use sim::{ContactSolve, Env, FetchEnv, FetchPhysics, FetchTask, Named, TaskKind};

/// The three physics the experts run on: the arm (its contacts solved with the weld, the default), the
/// arm with rapier's contacts, and the single-body model.
fn physics_to_check() -> [FetchPhysics; 3] {
    let arm = FetchPhysics::arm();
    assert_eq!(arm.contacts, ContactSolve::WithWeld, "the arm's default contacts");
    [arm.clone(), FetchPhysics { contacts: ContactSolve::Rapier, ..arm }, FetchPhysics::single_body()]
}

#[test]
fn pick_and_place_expert_succeeds() {
    // Measured 60 of 60 with each physics (1.000 over 200 episodes).
    for physics in physics_to_check() {
        let label = format!("{:?}, contacts {}", physics.model(), physics.contacts.name());
        let mut env = FetchEnv::with_physics(FetchTask::new(TaskKind::PickAndPlace), physics);
        let successes = (0..60).filter(|&seed| run_episode::<PickPlaceExpert>(&mut env, seed).1).count();
        assert!(successes >= 58, "pick-and-place expert, {label}: {successes} / 60");
    }
}

#[test]
fn push_expert_succeeds() {
    // Measured 60 of 60 on the arm (1.000 over 200 episodes), at least 50 with rapier's contacts (0.865) and 55
    // on the single-body model (0.910); the target is 0.90 (docs/physics.md, "Accuracy
    // against MuJoCo").
    for (physics, bound) in physics_to_check().into_iter().zip([58, 50, 52]) {
        let label = format!("{:?}, contacts {}", physics.model(), physics.contacts.name());
        let mut env = FetchEnv::with_physics(FetchTask::new(TaskKind::Push), physics);
        let successes = (0..60).filter(|&seed| run_episode::<PushExpert>(&mut env, seed).1).count();
        assert!(successes >= bound, "push expert, {label}: {successes} / 60");
    }
}

#[test]
fn grasped_starts_hold_the_block() {
    // A grasped start is only worth its steps if the block comes along when the arm rises: lift with
    // closed fingers and the block must follow the gripper at least 0.3 m up, the height no policy
    // reached without such starts.
    let mut env = FetchEnv::new(TaskKind::PickAndPlace);
    let mut lifted = 0;
    for seed in 0..20 {
        let reset = env.reset(Some(seed));
        let start = grasp_start(&mut env, reset);
        assert_eq!(start.desired_goal, env.goal(), "seed {seed}: the grasped start keeps the episode's goal");
        let mut obs = start;
        for _ in 0..10 {
            obs = env.step(&[0.0, 0.0, 1.0, -1.0]).observation;
        }
        let (gripper, block) = (&obs.observation[OBS_GRIPPER_POS..][..3], &obs.observation[OBS_OBJECT_POS..][..3]);
        let block_height = block[2] - env.height_offset();
        let gap = gripper.iter().zip(block).map(|(g, b)| (g - b).powi(2)).sum::<f32>().sqrt();
        if block_height > 0.3 && gap < 0.03 {
            lifted += 1;
        }
    }
    assert!(lifted >= 19, "grasped starts that lift the block 0.3 m: {lifted} / 20");
}
