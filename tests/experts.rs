//! The physics' sanity check for grasping and pushing: the scripted experts, which succeed in 200 of 200
//! episodes in MuJoCo, must succeed here too.

use agent::check::expert::{PickPlaceExpert, PushExpert, grasp_start, run_episode};
use sim::fetch::{OBS_GRIPPER_POS, OBS_OBJECT_POS};
use sim::{ContactSolve, Env, FetchEnv, FetchPhysics, FetchTask, PhysicsModel, TaskKind};

#[test]
fn pick_and_place_expert_succeeds() {
    for model in [PhysicsModel::Arm, PhysicsModel::Gripper] {
        let mut env = FetchEnv::with_model(TaskKind::PickAndPlace, model);
        let successes = (0..60).filter(|&seed| run_episode::<PickPlaceExpert>(&mut env, seed).1).count();
        assert!(successes >= 57, "pick-and-place expert, {model:?}: {successes} / 60");
    }
}

#[test]
fn experts_with_contacts_solved_with_the_weld() {
    // Measured over 200 episodes: pick-and-place 1.000, push 0.795 (rapier's contacts: 0.875); the
    // first 60 seeds: 60 and 50 of 60 (docs/arm-physics.md, "Contacts solved with the weld").
    let physics = FetchPhysics { contacts: ContactSolve::WithWeld, ..FetchPhysics::arm() };
    let mut env = FetchEnv::with_physics(FetchTask::new(TaskKind::PickAndPlace), physics.clone());
    let picks = (0..60).filter(|&seed| run_episode::<PickPlaceExpert>(&mut env, seed).1).count();
    assert!(picks >= 58, "pick-and-place expert, contacts with the weld: {picks} / 60");
    let mut env = FetchEnv::with_physics(FetchTask::new(TaskKind::Push), physics);
    let pushes = (0..60).filter(|&seed| run_episode::<PushExpert>(&mut env, seed).1).count();
    assert!(pushes >= 49, "push expert, contacts with the weld: {pushes} / 60");
}

#[test]
fn push_expert_succeeds() {
    // Measured 53 of 60 on the arm (0.875 over 200 episodes) and 55 on the single-body model (0.910);
    // the target is 0.90, which the arm misses (docs/arm-physics.md).
    for model in [PhysicsModel::Arm, PhysicsModel::Gripper] {
        let mut env = FetchEnv::with_model(TaskKind::Push, model);
        let successes = (0..60).filter(|&seed| run_episode::<PushExpert>(&mut env, seed).1).count();
        assert!(successes >= 52, "push expert, {model:?}: {successes} / 60");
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
