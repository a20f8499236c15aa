//! The robots and scenes of this project as URDF, embedded in the binary so that every command runs
//! from any folder. See `robots/README.md` for where each model comes from.

#![warn(missing_docs)]

/// The Fetch mobile manipulator's arm and parallel gripper, transcribed from gymnasium-robotics'
/// `fetch/robot.xml`: link frames, joint axes, limits, damping, masses and inertias as there; collision
/// shapes are the convex hulls of that model's collision meshes ([`FETCH_MESHES`]; the fingers are boxes
/// there too), visuals their bounding boxes.
pub const FETCH_URDF: &str = include_str!("../urdf/fetch.urdf");

/// The convex hulls MuJoCo collides the Fetch links with (`robots/meshes/<link>.obj`, vertices in the
/// link frame, written by `tools/mujoco_traces/fetch_hulls.py`), by the file name `fetch.urdf` gives.
pub const FETCH_MESHES: &[(&str, &str)] = &[
    ("meshes/base_link.obj", include_str!("../meshes/base_link.obj")),
    ("meshes/elbow_flex_link.obj", include_str!("../meshes/elbow_flex_link.obj")),
    ("meshes/estop_link.obj", include_str!("../meshes/estop_link.obj")),
    ("meshes/forearm_roll_link.obj", include_str!("../meshes/forearm_roll_link.obj")),
    ("meshes/gripper_link.obj", include_str!("../meshes/gripper_link.obj")),
    ("meshes/head_pan_link.obj", include_str!("../meshes/head_pan_link.obj")),
    ("meshes/head_tilt_link.obj", include_str!("../meshes/head_tilt_link.obj")),
    ("meshes/laser_link.obj", include_str!("../meshes/laser_link.obj")),
    ("meshes/shoulder_lift_link.obj", include_str!("../meshes/shoulder_lift_link.obj")),
    ("meshes/shoulder_pan_link.obj", include_str!("../meshes/shoulder_pan_link.obj")),
    ("meshes/torso_fixed_link.obj", include_str!("../meshes/torso_fixed_link.obj")),
    ("meshes/torso_lift_link.obj", include_str!("../meshes/torso_lift_link.obj")),
    ("meshes/upperarm_roll_link.obj", include_str!("../meshes/upperarm_roll_link.obj")),
    ("meshes/wrist_flex_link.obj", include_str!("../meshes/wrist_flex_link.obj")),
    ("meshes/wrist_roll_link.obj", include_str!("../meshes/wrist_roll_link.obj")),
];

/// The embedded mesh `fetch.urdf` names `filename`, if there is one.
pub fn fetch_mesh(filename: &str) -> Option<&'static str> {
    FETCH_MESHES.iter().find(|(name, _)| *name == filename).map(|(_, text)| *text)
}

/// The table of FetchReach, FetchPush and FetchPickAndPlace.
pub const TABLE_URDF: &str = include_str!("../urdf/table.urdf");

/// The long, slippery table of FetchSlide.
pub const SLIDE_TABLE_URDF: &str = include_str!("../urdf/slide_table.urdf");

/// The 5 cm, 2 kg block of FetchPush and FetchPickAndPlace.
pub const BLOCK_URDF: &str = include_str!("../urdf/block.urdf");

/// The puck of FetchSlide.
pub const PUCK_URDF: &str = include_str!("../urdf/puck.urdf");

/// Gymnasium's planar HalfCheetah (`HalfCheetah-v5`, `half_cheetah.xml`): torso with head, back and front thigh,
/// shin and foot, as capsules with the masses, centres of mass and inertias MuJoCo derives from them
/// (density 1000 scaled to 14 kg), joint ranges and damping, and the motor gears as each joint's `effort`. The
/// planar root is MuJoCo's `rootx`/`rootz`/`rooty` chain; the joint stiffness and armature URDF has no field for
/// are comments there and a table in `sim::cheetah`.
pub const HALF_CHEETAH_URDF: &str = include_str!("../urdf/half_cheetah.urdf");
