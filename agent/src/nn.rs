//! Dense multilayer perceptrons with hand-written backward passes and Adam.
