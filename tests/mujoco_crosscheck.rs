//! The physics held against MuJoCo: every trace recorded by `tools/mujoco_traces/record.py` is replayed
//! from the same start with the same actions. The bounds are the measured levels (docs/physics.md), so a
//! physics change that makes the match worse fails here.

use agent::check::crosscheck::{FetchComparison, compare_all_fetch};
use sim::{ContactSolve, Env, FetchEnv, FetchPhysics, Named, TaskKind};
use std::path::Path;

fn comparisons_with(physics: FetchPhysics) -> Vec<FetchComparison> {
    compare_all_fetch(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/mujoco"), &physics)
        .expect("traces replay")
}

fn comparisons() -> Vec<FetchComparison> {
    comparisons_with(FetchPhysics::single_body())
}

#[test]
fn the_simulated_arm_stays_at_its_measured_distance_from_mujoco() {
    // The simulated arm (docs/physics.md) with rapier's contacts (the default until 2026-12-18), with
    // MuJoCo's constraint solve in joint space and no fitted term: measured 1.7 / 4.3 mm (reach) and 1.6 / 4.2 mm
    // (pick-and-place, read 2 ms back as gymnasium-robotics reads it, `FetchTask::observation_lag`; 4.3 / 9.5
    // before) free-space mean / max, joint angles 0.006 rad RMS; the edges 3.3 / 8.9 mm; the arm-limit
    // traces 9.8 / 130.3 mm (contact noise: 14.8 / 144.0 before the lag). A change that makes it worse
    // fails here; the target is 5 / 15 mm and 0.1 rad (10 / 30 mm at the limits). Since the object
    // got its own table contact (2026-12-18), 4 of 6 pushed blocks end within 3 cm of MuJoCo's (2 of 6
    // before) and 10 of 10 picked ones.
    let all = comparisons_with(FetchPhysics { contacts: ContactSolve::Rapier, ..FetchPhysics::arm() });
    let within_3cm = |kind: &str, count: usize| blocks_within_3cm(&all, kind, count);
    assert!(within_3cm("push", 6) >= 4, "arm: pushed block within 3 cm in {} of 6", within_3cm("push", 6));
    // Blocks carried 0.30-0.45 m above the table: measured 2.1 / 3.4 mm, every block within 8 mm.
    let (mean, max) = gripper_stats(of_kind(&all, "pick-high", 4).into_iter());
    assert!(mean <= 0.0022 && max <= 0.0035, "arm pick-high: mean {:.1} mm, max {:.1} mm", mean * 1e3, max * 1e3);
    assert_eq!(within_3cm("pick-high", 4), 4, "arm: blocks carried high within 3 cm");
    assert!(
        within_3cm("pick-place", 10) >= 10,
        "arm: picked block within 3 cm in {} of 10",
        within_3cm("pick-place", 10)
    );
    blocks_rest_where_mujocos_do(&all, "arm");
    let free = of_kind(&all, "free", 28);
    for (env, mean_bound, max_bound, rms_bound) in
        [("reach", 0.0018, 0.0044, 0.007), ("pick-place", 0.0017, 0.0043, 0.007)]
    {
        let cases: Vec<&FetchComparison> = free.iter().copied().filter(|c| c.case.env == env).collect();
        let (mean, max) = gripper_stats(cases.iter().copied());
        assert!(
            mean <= mean_bound && max <= max_bound,
            "{env} arm free-space error mean {:.1} mm, max {:.1} mm",
            mean * 1000.0,
            max * 1000.0
        );
        let rms: Vec<f64> = cases.iter().map(|c| c.joint_rms.expect("traces and the arm have joint angles")).collect();
        let rms = (rms.iter().map(|r| r * r).sum::<f64>() / rms.len() as f64).sqrt();
        assert!(rms <= rms_bound, "{env} arm joint angles {rms:.3} rad RMS from MuJoCo's");
    }
    for (kind, count, mean_bound, max_bound) in [("free-edge", 8, 0.0034, 0.0090), ("arm", 6, 0.0099, 0.1305)] {
        assert_gripper_within(&all, kind, count, [mean_bound, max_bound], "arm");
    }
}

#[test]
fn contacts_solved_with_the_weld_hold_the_arm_at_its_limits() {
    // The arm with every contact in MuJoCo's joint-space problem and MuJoCo's Euler step taken here
    // (docs/physics.md, "How a step is solved", "Why the defaults"): the arm-limit traces measured 3.6 / 15.2 mm
    // (the target 10 / 30; 3.8 / 39.5 with every point of rapier's manifolds, where `arm_fold_back`
    // slid down the robot's body too slowly; 9.8 / 130.3 with rapier's contacts), pressing into the table
    // 1.6 / 1.8 mm; free space 1.6 / 4.2 in both tasks, the edges 3.3 / 7.3; 6 of 6 pushed blocks within
    // 3 cm (the farthest at 24.0 mm).
    let all = comparisons_with(FetchPhysics { contacts: ContactSolve::WithWeld, ..FetchPhysics::arm() });
    for (kind, count, mean_bound, max_bound) in
        [("free", 28, 0.0017, 0.0043), ("free-edge", 8, 0.0034, 0.0074), ("arm", 6, 0.0037, 0.0153)]
    {
        assert_gripper_within(&all, kind, count, [mean_bound, max_bound], "with-weld");
    }
    let press = all.iter().find(|c| c.case.name == "arm_press_table").expect("the press trace");
    let press_max = press.gripper_errors.iter().copied().fold(0.0, f64::max);
    assert!(press_max <= 0.0019, "pressing into the table: {:.1} mm", press_max * 1000.0);
    blocks_rest_where_mujocos_do(&all, "with-weld");
    assert_eq!(blocks_within_3cm(&all, "pick-place", 10), 10, "with-weld: picked blocks within 3 cm");
    assert!(blocks_within_3cm(&all, "push", 6) >= 6, "with-weld: pushed blocks within 3 cm");
}

/// Asserts that the gripper error over the `count` traces of `kind` is within `[mean, max]` (m).
fn assert_gripper_within(
    all: &[FetchComparison],
    kind: &str,
    count: usize,
    [mean_bound, max_bound]: [f64; 2],
    label: &str,
) {
    let (mean, max) = gripper_stats(of_kind(all, kind, count).into_iter());
    assert!(
        mean <= mean_bound && max <= max_bound,
        "{kind} {label} error mean {:.1} mm, max {:.1} mm",
        mean * 1000.0,
        max * 1000.0
    );
}

/// How many of the `count` traces of `kind` end with the block within 3 cm of MuJoCo's.
fn blocks_within_3cm(all: &[FetchComparison], kind: &str, count: usize) -> usize {
    of_kind(all, kind, count).iter().filter(|c| c.final_object_error.unwrap() <= 0.03).count()
}

/// In the free-space traces the gripper never touches the block: its final position is where it rests,
/// and the table's sink compensation must put it at MuJoCo's height.
fn blocks_rest_where_mujocos_do(all: &[FetchComparison], model: &str) {
    let resting: Vec<_> =
        all.iter().filter(|c| c.case.kind.starts_with("free") && c.final_object_error.is_some()).collect();
    assert!(!resting.is_empty());
    for c in resting {
        let error = c.final_object_error.unwrap();
        assert!(error <= 0.001, "{model}: resting block {:.2} mm from MuJoCo's", error * 1000.0);
    }
}

/// The comparisons of one kind of trace, checking that all `count` of them are there.
fn of_kind<'a>(all: &'a [FetchComparison], kind: &str, count: usize) -> Vec<&'a FetchComparison> {
    let cases: Vec<_> = all.iter().filter(|c| c.case.kind == kind).collect();
    assert_eq!(cases.len(), count, "{kind} traces");
    cases
}

fn gripper_stats<'a>(cases: impl Iterator<Item = &'a FetchComparison>) -> (f64, f64) {
    let errors: Vec<f64> = cases.flat_map(|c| c.gripper_errors.iter().copied()).collect();
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    (mean, errors.iter().copied().fold(0.0, f64::max))
}

#[test]
fn free_space_gripper_follows_mujoco() {
    let all = comparisons();
    let free = of_kind(&all, "free", 28);
    // The single-body model's measured levels: 4.2 / 13.4 mm (reach) and 5.1 / 13.0 (pick-and-place; 4.3 /
    // 12.4 before the task read its poses 2 ms back, `FetchTask::observation_lag`: the fit of its drift
    // terms, `tools/mujoco_traces/fit_weld.py`, had absorbed part of that lag). The target for the
    // arm is 5 / 15 mm.
    for (env, mean_bound, max_bound) in [("reach", 0.0043, 0.0135), ("pick-place", 0.0052, 0.0131)] {
        let (mean, max) = gripper_stats(free.iter().copied().filter(|c| c.case.env == env));
        assert!(
            mean <= mean_bound && max <= max_bound,
            "{env} free-space gripper error mean {:.1} mm, max {:.1} mm",
            mean * 1000.0,
            max * 1000.0
        );
    }
    let fingers: Vec<f64> = free.iter().flat_map(|c| c.finger_errors.iter().copied()).collect();
    let finger_mean = fingers.iter().sum::<f64>() / fingers.len() as f64;
    let finger_max = fingers.iter().copied().fold(0.0, f64::max);
    // Measured: 0.2 mm mean, 10.7 mm at the worst step (a finger's overshoot one step early or late).
    assert!(
        finger_mean <= 0.001 && finger_max <= 0.012,
        "finger error mean {:.1} mm, max {:.1} mm",
        finger_mean * 1000.0,
        finger_max * 1000.0
    );
}

#[test]
fn the_experts_paths_without_the_block_follow_mujoco() {
    // The tasks move low over the table and out to the arm's reach, where the free programs do not go.
    let all = comparisons();
    let paths = of_kind(&all, "free-path", 16);
    let (mean, _) = gripper_stats(paths.iter().copied());
    // Measured: 5.2 mm mean over all 16 (4.5 before the 2 ms lag of pick-and-place's poses); 20.8 mm max
    // over the 15 in which MuJoCo's arm touched nothing (pick 4's lift, which ends at the arm's full
    // stretch).
    assert!(mean <= 0.0053, "task-path mean gripper error {:.1} mm", mean * 1000.0);
    let (_, max) = gripper_stats(paths.iter().copied().filter(|c| c.case.new_contacts.is_empty()));
    assert!(max <= 0.022, "task-path max gripper error {:.1} mm", max * 1000.0);
    assert_eq!(
        paths.iter().filter(|c| !c.case.new_contacts.is_empty()).count(),
        1,
        "one pick path brushes the arm against the head"
    );
}

#[test]
fn the_gripper_stops_near_where_mujocos_arm_runs_out_of_reach() {
    // Past the goal range's corners, high and low, until the elbow is straight: the reach terms must
    // stop the gripper near MuJoCo's, not let it fly on (without them: 95 mm mean, 309 mm max).
    let all = comparisons();
    let edges = of_kind(&all, "free-edge", 8);
    let (mean, max) = gripper_stats(edges.iter().copied());
    // Measured: 10.2 mm mean, 27.5 mm max.
    assert!(mean <= 0.012 && max <= 0.035, "edge traces: mean {:.1} mm, max {:.1} mm", mean * 1000.0, max * 1000.0);
}

#[test]
fn scripted_pick_and_place_replays_open_loop_to_mujocos_block_position() {
    let all = comparisons();
    let picks = of_kind(&all, "pick-place", 10);
    let within = blocks_within_3cm(&all, "pick-place", 10);
    // Measured: 10 of 10 (9 of 10 before the arm's recoil and reach were modelled).
    assert!(within >= 9, "block within 3 cm of MuJoCo's in {within} of 10 pick-and-place replays");
    assert!(picks.iter().filter(|c| c.success_here).count() >= 9);
}

#[test]
fn pushes_replay_close_to_mujoco() {
    let within = blocks_within_3cm(&comparisons(), "push", 6);
    // Pushing is chaotic open-loop (a block that starts to rotate diverges); measured 6 of 6 with the
    // soft table contact (4 of 6 on rapier's stiff default).
    assert!(within >= 5, "block within 3 cm in {within} of 6 push replays");
}

#[test]
fn a_block_at_rest_sits_where_mujocos_does() {
    blocks_rest_where_mujocos_do(&comparisons(), "single body");
}

#[test]
fn on_table_goals_sit_where_the_object_rests_as_in_mujoco() {
    // gymnasium-robotics' `height_offset`, read in MuJoCo after its setup settles the object, as
    // tools/mujoco_traces/record.py wrote it: 0.4135 m for FetchSlide-v4's puck, which rests 6.5 mm deep on one
    // point of its rim, and 0.4247 m for the block of FetchPush-v4 and FetchPickAndPlace-v4.
    let facts: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/mujoco/facts.json"))
            .expect("facts.json is there"),
    )
    .expect("facts.json is JSON");
    for kind in [TaskKind::Slide, TaskKind::Push, TaskKind::PickAndPlace] {
        let mujoco = facts["fetch"][kind.name()]["height_offset"].as_f64().expect("object tasks have a height") as f32;
        let mut env = FetchEnv::new(kind);
        let height = env.height_offset();
        assert!((height - mujoco).abs() < 1.5e-3, "{kind:?}: goal height {height:.4} m, MuJoCo {mujoco:.4} m");
        let obs = env.reset(Some(3));
        assert_eq!(obs.achieved_goal[2], height, "{kind:?}: the object starts at the goal height");
        let still = vec![0.0; env.action_dim()];
        for _ in 0..20 {
            env.step(&still);
        }
        let rests = env.object_pos().unwrap()[2];
        assert!((rests - height).abs() < 5e-4, "{kind:?}: the object rests at {rests:.4} m, goals at {height:.4} m");
    }
}
