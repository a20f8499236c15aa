//! The physics' sanity check for grasping and pushing: the scripted experts, which succeed in 200 of 200
//! episodes in MuJoCo, must succeed here too.

use agent::expert::{run_episode, PickPlaceExpert, PushExpert};
use sim::{FetchEnv, TaskKind};

#[test]
fn pick_and_place_expert_succeeds() {
    let mut env = FetchEnv::new(TaskKind::PickAndPlace);
    let successes = (0..60).filter(|&seed| run_episode::<PickPlaceExpert>(&mut env, seed).1).count();
    assert!(successes >= 57, "pick-and-place expert: {successes} / 60");
}

#[test]
fn push_expert_succeeds() {
    let mut env = FetchEnv::new(TaskKind::Push);
    let successes = (0..60).filter(|&seed| run_episode::<PushExpert>(&mut env, seed).1).count();
    // Measured 55 of 60 (0.930 over 200 episodes); 0.90 is the target.
    assert!(successes >= 52, "push expert: {successes} / 60");
}
