//! The robots and scenes of this project as URDF, embedded in the binary so that every command runs
//! from any folder. See `robots/README.md` for where each model comes from.

/// The Fetch mobile manipulator's arm and parallel gripper, transcribed from gymnasium-robotics'
/// `fetch/robot.xml`: link frames, joint axes, limits, damping, masses and inertias as there; collision
/// shapes are the bounding boxes of that model's collision meshes (the fingers are boxes there too).
pub const FETCH_URDF: &str = include_str!("../urdf/fetch.urdf");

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
