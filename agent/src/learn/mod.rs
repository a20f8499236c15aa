//! What learns: the networks and Adam ([`nn`]), TD3 and its DDPG configuration ([`td3`]), and the
//! observation normaliser ([`normalizer`]).

pub mod nn;
pub mod normalizer;
pub mod td3;
