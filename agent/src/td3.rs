//! TD3 (Algorithm 1 of the report).
