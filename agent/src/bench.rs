//! The throughput benchmark behind `agent bench updates`: how many TD3 updates a second this machine
//! does, on random data of a task's shape. The criterion benchmark `benches/td3_update.rs` times the
//! same update on the same data.

use crate::learn::td3::{Batch, Td3, Td3Config};
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use std::time::Instant;

/// Updates per second of [`Td3::update`] with the default config on random data (`batch`
/// transitions, `obs_dim` observation, `action_dim` action) using `threads` (1 or 2) threads:
/// a few warm-up updates, then as many as fit in `seconds` (at least 10). Seeded: repeatable.
pub fn updates_per_second(batch: usize, obs_dim: usize, action_dim: usize, threads: usize, seconds: f64) -> f64 {
    let mut rng = rand::rngs::StdRng::seed_from_u64(0);
    let mut agent = Td3::new(obs_dim, action_dim, Td3Config::default(), &mut rng);
    agent.set_threads(threads);
    let b = random_batch(batch, obs_dim, action_dim, &mut rng);
    for _ in 0..4 {
        agent.update(&b, &mut rng);
    }
    let start = Instant::now();
    let mut done = 0u64;
    while done < 10 || start.elapsed().as_secs_f64() < seconds {
        agent.update(&b, &mut rng);
        done += 1;
    }
    done as f64 / start.elapsed().as_secs_f64()
}

/// A batch of `batch` transitions of random data: standard-normal observations (as normalised inputs
/// are), uniform actions, sparse rewards of 0 or -1, never done.
pub fn random_batch(batch: usize, obs_dim: usize, action_dim: usize, rng: &mut impl rand::Rng) -> Batch {
    let mut b = Batch::new(batch, obs_dim, action_dim);
    for v in b.obs.iter_mut().chain(b.next_obs.iter_mut()) {
        *v = rng.sample::<f32, _>(StandardNormal);
    }
    for v in &mut b.actions {
        *v = rng.random_range(-1.0..1.0);
    }
    for v in &mut b.rewards {
        *v = -(rng.random_range(0..2) as f32);
    }
    b.not_done.fill(1.0);
    b
}
