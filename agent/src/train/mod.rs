//! Training and evaluation: the goal-task trainer with HER and its evaluation, profile and stop signal
//! ([`goal`]), the trainer for tasks without goals ([`flat`]), and the thread pool both use
//! ([`parallel`]).

pub mod flat;
pub mod goal;
pub mod parallel;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Asks a running trainer to stop: it finishes the episodes in flight, checkpoints the unfinished epoch
/// and returns. The command line raises it on Ctrl-C; clones share one flag.
#[derive(Debug, Clone, Default)]
pub struct StopSignal(Arc<AtomicBool>);

impl StopSignal {
    /// A signal not yet raised.
    pub fn new() -> Self {
        Self::default()
    }

    /// Raises the signal.
    pub fn stop(&self) {
        self.0.store(true, Ordering::SeqCst);
    }

    /// Whether the signal was raised.
    pub fn is_stopped(&self) -> bool {
        self.0.load(Ordering::SeqCst)
    }
}
