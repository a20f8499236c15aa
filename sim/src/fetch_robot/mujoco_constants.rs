//! The constants of gymnasium-robotics' compiled Fetch model that the constraint rows read: the
//! `invweight0` that scales their regularisers, and the fingers' limit softness.

use crate::constraint::SoftConstraint;
use rapier3d::prelude::JointAxis;

/// MuJoCo's `body_invweight0` of `gripper_link` (translation, rotation), the weld's `diagApprox`:
/// the mean inverse inertia at MuJoCo's `qpos0`, which scales the weld's regulariser `R = (1 - d) / d
/// diagApprox` (a constant, not the row's effective mass at the current pose). Read off the compiled model
/// by `tools/mujoco_traces/invweight.py`.
pub const MUJOCO_GRIPPER_INVWEIGHT0: [f32; 2] = [0.045_878_98, 0.758_539_9];

/// MuJoCo's `dof_invweight0` of the arm joints ([`ARM_JOINTS`](super::ARM_JOINTS) order): the joint limits' `diagApprox`.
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

/// MuJoCo's `dof_invweight0` of the finger joints.
pub const MUJOCO_FINGER_DOF_INVWEIGHT0: f32 = 0.00972635;

/// The finger joints' limit softness, `solreflimit` and `solimplimit` of gymnasium-robotics'
/// `fetch/robot.xml` (as MuJoCo compiles them).
pub const FINGER_LIMITS: SoftConstraint = SoftConstraint { solref: [0.01, 1.0], solimp: [0.99, 0.999, 0.01, 0.5, 2.0] };
