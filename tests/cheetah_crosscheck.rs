//! The half-cheetah held against MuJoCo's `HalfCheetah-v5`: the traces recorded by
//! `tools/mujoco_traces/record.py` are replayed here with the same actions from the same first state.
//! Two measures: one action step from each of MuJoCo's states (the model's own error), and the whole
//! trajectory, which a chaotic trace leaves where MuJoCo itself leaves it under the actions' rounding
//! (`tools/mujoco_traces/cheetah_chaos.py`).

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
    assert_eq!(all.len(), 8);
    for c in &all {
        // The traces print 9 significant digits and the state here is read as f32: the bound is that
        // rounding's reach, not a model error.
        assert!(c.step_joint_max <= 1e-5, "{}: one-step joint error {:.1e} rad", c.case.name, c.step_joint_max);
        assert!(c.step_height_max <= 1e-5, "{}: one-step height error {:.1e} m", c.case.name, c.step_height_max);
    }
}

#[test]
fn standing_falling_flipping_loaded_and_gait_b_cheetahs_follow_mujoco_to_the_end() {
    let all = comparisons();
    for name in ["cheetah_stand", "cheetah_fall", "cheetah_flip", "cheetah_load", "cheetah_gait_b"] {
        let c = case(&all, name);
        assert_eq!(c.tracked_steps, c.steps, "{name}: followed for {} of {} steps", c.tracked_steps, c.steps);
        assert!(c.height_error().abs() <= 1e-4, "{name}: height error {:+.2} mm", c.height_error() * 1000.0);
        assert!(c.pitch_error().abs() <= 1e-3, "{name}: pitch error {:+.4} rad", c.pitch_error());
        assert!((c.x[0] - c.x[1]).abs() <= 0.01, "{name}: x {:.3} m against MuJoCo's {:.3} m", c.x[0], c.x[1]);
    }
    // The flip lands on the back as MuJoCo's does.
    assert!(case(&all, "cheetah_flip").rooty[0] > 3.0);
}

#[test]
fn chaotic_traces_are_followed_as_far_as_mujoco_follows_itself() {
    // MuJoCo 3.3.7, replaying these traces' actions rounded to f32 as this replay reads them, leaves its own
    // trace after 67 (gait_a), 61 (random) and 64 (policy_run) steps (cheetah_chaos.py).
    let all = comparisons();
    for (name, mujoco_itself) in [("cheetah_gait_a", 67), ("cheetah_random", 61), ("cheetah_policy_run", 64)] {
        let c = case(&all, name);
        assert!(c.joint_rms_20 <= 1e-3, "{name}: joint RMS over 20 steps {:.4} rad", c.joint_rms_20);
        assert!(
            c.tracked_steps + 5 >= mujoco_itself,
            "{name}: followed for {} steps; MuJoCo follows itself for {mujoco_itself}",
            c.tracked_steps
        );
    }
}
