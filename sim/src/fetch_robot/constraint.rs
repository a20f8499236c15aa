//! MuJoCo's soft constraints: `solref`/`solimp`, the model constants their regulariser reads
//! (`invweight0`), and the rows of the weld, the limits and the contacts.

use super::*;

/// A MuJoCo soft-constraint setting: `solref = (timeconst, dampratio)` and
/// `solimp = (dmin, dmax, width, midpoint, power)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoftConstraint {
    /// `solref`: time constant (s) and damping ratio.
    pub solref: [f32; 2],
    /// `solimp`: impedance at zero error, impedance from `width` on, width (m or rad), midpoint, power.
    pub solimp: [f32; 5],
}

impl SoftConstraint {
    /// MuJoCo's default, which the Fetch weld (`fetch/shared.xml`: `solref="0.02 1"`,
    /// `solimp="0.9 0.95 0.001"`) and the arm's joint limits (no `solreflimit` set) both use.
    pub const MUJOCO_DEFAULT: SoftConstraint =
        SoftConstraint { solref: [0.02, 1.0], solimp: [0.9, 0.95, 0.001, 0.5, 2.0] };

    /// MuJoCo's reference-acceleration gains `(k, b)` in steps of `h` seconds, for `aref = -b J v - k d r`
    /// (`mj_makeImpedance`: the time constant no shorter than `2 h`, its `refsafe`).
    pub(super) fn gains(&self, h: f32) -> (f32, f32) {
        let [timeconst, dampratio] = self.solref;
        let tau = timeconst.max(2.0 * h);
        let dmax = self.solimp[1];
        (1.0 / (dmax * dmax * tau * tau * dampratio * dampratio), 2.0 / (dmax * tau))
    }

    /// MuJoCo's impedance `d` at error `r` (`mju_impedance` in `engine_core_constraint.c`).
    pub fn impedance(&self, r: f32) -> f32 {
        let [dmin, dmax, width, mid, power] = self.solimp;
        let x = r.abs() / width;
        if x >= 1.0 || width <= 0.0 {
            return dmax;
        }
        let y = if x <= mid {
            x.powf(power) / mid.powf(power - 1.0)
        } else {
            1.0 - (1.0 - x).powf(power) / (1.0 - mid).powf(power - 1.0)
        };
        dmin + y * (dmax - dmin)
    }
}

/// MuJoCo's `body_invweight0` of `gripper_link` (translation, rotation), the weld's `diagApprox`:
/// the mean inverse inertia at MuJoCo's `qpos0`, which scales the weld's regulariser `R = (1 - d) / d
/// diagApprox` (a constant, not the row's effective mass at the current pose). Read off the compiled model
/// by `tools/mujoco_traces/invweight.py`.
pub const MUJOCO_GRIPPER_INVWEIGHT0: [f32; 2] = [0.045_878_98, 0.758_539_9];

/// MuJoCo's `dof_invweight0` of the arm joints ([`ARM_JOINTS`] order): the joint limits' `diagApprox`.
/// Read off the compiled model by `tools/mujoco_traces/invweight.py`.
pub const MUJOCO_ARM_DOF_INVWEIGHT0: [f32; 7] =
    [0.073_663_71, 0.340_356_14, 0.856_391_7, 0.682_978_3, 0.344_622_9, 0.809_459_6, 0.862_377_6];

/// MuJoCo's `body_invweight0` (translation, rotation) of the robot's bodies, a contact's `diagApprox`
/// (its two bodies' sum). The fixed body's translation term is its base's slides, which MuJoCo keeps as
/// DoFs. Read off FetchPush-v4's compiled model.
pub(super) const MUJOCO_BODY_INVWEIGHT0: [(&str, [f32; 2]); 17] = [
    ("base_link", [0.0099526, 0.0]),
    ("torso_lift_link", [0.0208904, 0.0]),
    ("head_pan_link", [0.0212561, 0.318188]),
    ("head_tilt_link", [0.0279764, 0.650997]),
    ("shoulder_pan_link", [0.0204915, 0.0245546]),
    ("shoulder_lift_link", [0.0181363, 0.138007]),
    ("upperarm_roll_link", [0.0239231, 0.423471]),
    ("elbow_flex_link", [0.0253707, 0.431075]),
    ("forearm_roll_link", [0.034217, 0.512106]),
    ("wrist_flex_link", [0.0369736, 0.594985]),
    ("wrist_roll_link", [0.0402616, 0.75854]),
    ("gripper_link", [0.045879, 0.75854]),
    ("r_gripper_finger_link", [0.0567499, 0.75854]),
    ("l_gripper_finger_link", [0.0567246, 0.75854]),
    ("estop_link", [0.0099526, 0.0]),
    ("laser_link", [0.0099526, 0.0]),
    ("torso_fixed_link", [0.0099526, 0.0]),
];

/// The weld's six axes, translations then rotations.
pub(super) const WELD_AXES: [JointAxis; 6] =
    [JointAxis::LinX, JointAxis::LinY, JointAxis::LinZ, JointAxis::AngX, JointAxis::AngY, JointAxis::AngZ];

/// Whether the weld holds the gripper against contacts within a step (1) or not (0); for measuring.
pub(super) const WELD_HOLD: f64 = 1.0;

/// MuJoCo's `dof_invweight0` of the finger joints.
pub const MUJOCO_FINGER_DOF_INVWEIGHT0: f32 = 0.00972635;

/// The finger joints' limit softness, `solreflimit` and `solimplimit` of gymnasium-robotics'
/// `fetch/robot.xml` (as MuJoCo compiles them).
pub const FINGER_LIMITS: SoftConstraint = SoftConstraint { solref: [0.01, 1.0], solimp: [0.99, 0.999, 0.01, 0.5, 2.0] };

/// One row of MuJoCo's constraint problem.
#[derive(Debug, Clone)]
pub(super) struct Row {
    pub(super) j: Vec<f64>,
    /// MuJoCo's reference acceleration `-b J v - k d r`.
    pub(super) aref: f64,
    /// MuJoCo's regulariser `(1 - d) / d diagApprox`.
    pub(super) r: f64,
    pub(super) inequality: bool,
}

impl Row {
    /// The row of Jacobian `j` at velocities `v`: error `err` at impedance `imp`, regulariser `r`, and
    /// its softness's [`SoftConstraint::gains`] `(k, b)`.
    pub(super) fn new(j: Vec<f64>, err: f32, imp: f32, r: f64, (k, b): (f32, f32), v: &[f64], inequality: bool) -> Row {
        let vel: f64 = j.iter().zip(v).map(|(a, b)| a * b).sum();
        let aref = -(b as f64) * vel - (k * imp * err) as f64;
        Row { j, aref, r, inequality }
    }
}

/// MuJoCo's regulariser `(1 - d) / d diagApprox` of a row at impedance `imp`.
pub(super) fn regulariser(imp: f32, diag_approx: f32) -> f64 {
    ((1.0 - imp) / imp * diag_approx) as f64
}
