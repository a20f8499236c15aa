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
