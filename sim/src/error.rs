//! The one error type of the simulator.

use std::fmt;

/// Why a model could not be built or a start state could not be set.
#[derive(Debug, Clone, PartialEq)]
pub enum SimError {
    /// A URDF model is malformed or lacks a link, joint or shape the simulator needs.
    Model {
        /// The model's name (e.g. `fetch.urdf`).
        model: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A requested start state is impossible (e.g. a block off the table).
    InvalidState(String),
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::Model { model, reason } => write!(f, "{model}: {reason}"),
            SimError::InvalidState(reason) => write!(f, "{reason}"),
        }
    }
}

impl std::error::Error for SimError {}
