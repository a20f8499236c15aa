//! TD3 and Hindsight Experience Replay for the `sim` tasks: networks, replay, normalisers,
//! training and evaluation. No physics lives here.

pub mod nn;
pub mod td3;
