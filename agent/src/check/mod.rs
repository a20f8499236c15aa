//! Checks of the physics against MuJoCo: open-loop rollouts into traces ([`rollout`]), the trace
//! cross-check ([`crosscheck`]) and the scripted experts ([`expert`]).

pub mod crosscheck;
pub mod expert;
pub mod rollout;
