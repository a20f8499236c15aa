//! TD3 and Hindsight Experience Replay for the `sim` tasks: networks, replay, normalisers, training and
//! evaluation. No physics lives here.
//!
//! | module | what it holds |
//! | --- | --- |
//! | [`config`] | every hyper-parameter of a run ([`TrainConfig`]) |
//! | [`learn`] | networks and Adam, [`Td3`] (and DDPG), the observation [`Normalizer`] |
//! | [`replay`] | the HER episode buffer ([`HerBuffer`]) and the plain transition buffer |
//! | [`train`] | the goal-task trainer ([`HerTrainer`], [`GoalAgent`]), the flat trainer, evaluation, the thread pool |
//! | [`io`] | run folders, checkpoints, the CSV format |
//! | [`view`] | learning-curve plots and the 3D replay page |
//! | [`check`] | rollouts, the MuJoCo cross-check, the scripted experts |
//! | [`bench`](mod@bench) | the TD3-update throughput benchmark |
//! | [`cli`] | the `agent` command line (used by the binary only) |

#![warn(missing_docs)]
// Range checks are written `!(lo <= x)` on purpose: they reject NaN as well.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod bench;
pub mod check;
pub mod cli;
pub mod config;
pub mod error;
pub mod io;
pub mod learn;
pub mod replay;
pub mod train;
pub mod view;

pub use config::{Task, TrainConfig};
pub use error::{Error, Result};
pub use learn::normalizer::Normalizer;
pub use learn::td3::{Td3, Td3Config};
pub use replay::HerBuffer;
pub use train::flat::FlatTrainer;
pub use train::goal::{GoalAgent, HerTrainer};
