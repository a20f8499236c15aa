//! The half-cheetah held against MuJoCo's `HalfCheetah-v5`: the traces recorded by
//! `tools/mujoco_traces/record.py` are replayed here with the same actions from the same first state.
//! Two measures: one action step from each of MuJoCo's states (the model's own error), and the whole
//! trajectory (which also shows how fast the run's own chaos grows the smallest difference).

use agent::check::crosscheck::{CheetahComparison, cheetah_report, compare_all_cheetah};
use std::path::Path;

fn comparisons() -> Vec<CheetahComparison> {
    compare_all_cheetah(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/mujoco")).expect("traces replay")
}

fn case<'a>(all: &'a [CheetahComparison], name: &str) -> &'a CheetahComparison {
    all.iter().find(|c| c.case.name == name).unwrap_or_else(|| panic!("no trace {name}"))
}

#[test]
fn every_step_from_mujocos_state_lands_on_mujocos_next_state() {
    let all = comparisons();
    println!("{}", cheetah_report(&all));
    assert!(all.len() >= 4);
    for c in &all {
        // The traces print 9 significant digits and the state here is read as f32: the bound is that
        // rounding's reach, not a model error.
        assert!(c.step_joint_max <= 1e-5, "{}: one-step joint error {:.1e} rad", c.case.name, c.step_joint_max);
        assert!(c.step_height_max <= 1e-5, "{}: one-step height error {:.1e} m", c.case.name, c.step_height_max);
    }
}

#[test]
fn standing_cheetah_settles_where_mujocos_does() {
    let all = comparisons();
    let stand = case(&all, "cheetah_stand");
    assert_eq!(stand.steps, 100);
    assert!(stand.height_error().abs() <= 1e-4, "settled height error {:+.2} mm", stand.height_error() * 1000.0);
    assert!(stand.pitch_error().abs() <= 1e-3, "settled pitch error {:+.4} rad", stand.pitch_error());
}

#[test]
fn gaits_follow_mujoco_until_chaos_parts_them() {
    let all = comparisons();
    for name in ["cheetah_gait_a", "cheetah_gait_b", "cheetah_random"] {
        let c = case(&all, name);
        assert!(c.joint_rms_20 <= 1e-3, "{name}: joint RMS over 20 steps {:.4} rad", c.joint_rms_20);
    }
    // gait_b stays on MuJoCo's limit cycle for all 300 steps and runs as far.
    let b = case(&all, "cheetah_gait_b");
    assert!(b.joint_rms_all <= 0.01, "gait_b joint RMS over the trace {:.4} rad", b.joint_rms_all);
    assert!((b.distance_ratio() - 1.0).abs() <= 0.02, "gait_b x {:.3} m against MuJoCo's {:.3} m", b.x[0], b.x[1]);
}

#[test]
fn gait_a_flips_as_mujocos_does_and_then_parts_by_chaos() {
    // gait_a flips the cheetah onto its back (rooty 3.3 rad) in both simulators. After the flip the
    // trajectory is chaotic in MuJoCo itself: replaying its actions with mj_step directly (MuJoCo 3.3.7,
    // no Gymnasium reset) ends at x = -3.6 m instead of +0.9 m, and a 1e-4 rad change of the bthigh start
    // angle gives +1.6 m. What is asserted is the flip, its pose at the end, and bounded joints.
    let all = comparisons();
    let a = case(&all, "cheetah_gait_a");
    assert!((a.rooty[0] - a.rooty[1]).abs() <= 0.05, "gait_a final pitch {:.3} against {:.3}", a.rooty[0], a.rooty[1]);
    assert!(a.x[0].abs() <= 30.0, "gait_a x {:.2} m", a.x[0]);
    assert!(a.joint_rms_all <= 0.3, "gait_a joint RMS over the trace {:.3} rad", a.joint_rms_all);
}
