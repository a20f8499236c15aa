//! TD3 and Hindsight Experience Replay for the `sim` tasks: networks, replay, normalisers,
//! training and evaluation. No physics lives here.

pub mod cli;
pub mod crosscheck;
pub mod csvio;
pub mod error;
pub mod expert;
pub mod nn;
pub mod rollout;
pub mod td3;
