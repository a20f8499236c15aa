//! Criterion benchmarks of one environment step with random actions (resets at episode ends), per task
//! and physics model. `cargo bench --bench env_step`; `agent bench env` gives the same figure as one line.

use criterion::{Criterion, criterion_group, criterion_main};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use sim::{Env, FetchEnv, Named, PhysicsModel, TaskKind};

fn env_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("env_step");
    for (kind, physics) in
        TaskKind::ALL.into_iter().flat_map(|k| [(k, PhysicsModel::SingleBody), (k, PhysicsModel::Arm)])
    {
        let mut env = FetchEnv::with_model(kind, physics);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
        env.reset(Some(0));
        group.bench_function(format!("{} {}", kind.gym_id(), physics.name()), |b| {
            b.iter(|| {
                let action: [f32; 4] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
                let step = env.step(&action);
                if step.truncated || step.terminated {
                    env.reset(None);
                }
                step.reward
            })
        });
    }
    group.finish();
}

criterion_group!(benches, env_step);
criterion_main!(benches);
