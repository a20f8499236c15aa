//! Workspace root: owns the cross-crate tests and benchmarks.
