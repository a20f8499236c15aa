//! Physics (rapier) and Gymnasium-shaped tasks: Fetch Reach, Push, PickAndPlace and Slide, with a
//! mocap-style cartesian controller and the 5 cm sparse goal reward, and a planar half-cheetah.
//!
//! Every task implements [`Env`]; the Fetch tasks also implement [`GoalEnv`], whose
//! [`GoalEnv::compute_rewards`] scores relabelled goals in batches for Hindsight Experience Replay.
//! No neural network code lives here.

#![warn(missing_docs)]
// Range checks are written `!(lo <= x)` on purpose: they reject NaN as well.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod cheetah;
pub(crate) mod constraint;
pub mod display_arm;
pub mod env;
pub mod error;
pub mod fetch;
pub mod fetch_robot;
pub mod hull;
pub mod model;
pub mod named;
pub mod rotations;
pub mod solids;

pub use cheetah::{CheetahConfig, HalfCheetahEnv};
pub use env::{Env, GoalEnv, GoalObservation, Info, Step};
pub use error::SimError;
pub use fetch::{FetchEnv, FetchPhysics, FetchTask, MAX_SUBSTEPS, PhysicsModel, TaskKind};
pub use fetch_robot::ContactSolve;
pub use named::Named;
pub use solids::{Solid, SolidKind};
