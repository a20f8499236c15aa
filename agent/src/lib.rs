//! TD3 and Hindsight Experience Replay for the `sim` tasks: networks, replay, normalisers,
//! training and evaluation. No physics lives here.

pub mod checkpoint;
pub mod cli;
pub mod config;
pub mod crosscheck;
pub mod csvio;
pub mod error;
pub mod expert;
pub mod flat;
pub mod her;
pub mod nn;
pub mod normalizer;
pub mod parallel;
pub mod plot;
pub mod replay;
pub mod replay_html;
pub mod rollout;
pub mod run;
pub mod td3;
