//! Criterion benchmark of one TD3 update (twin critics, delayed actor, Polyak averaging) at the goal
//! tasks' default shape: batch 256 of pick-and-place inputs (25 observations + 3 goal values), 4
//! actions, networks of `Td3Config::default()`, on 1 and 2 threads. `cargo bench --bench td3_update`;
//! `agent bench updates` gives the same figure as one line.

use agent::{Td3, Td3Config};
use criterion::{Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand::rngs::StdRng;

/// Pick-and-place's network input: the 25-value observation and the 3-value goal.
const INPUT_DIM: usize = 28;
/// The Fetch action: gripper displacement and finger command.
const ACTION_DIM: usize = 4;
/// The fast preset's mini-batch on the goal tasks.
const BATCH: usize = 256;

fn td3_update(c: &mut Criterion) {
    let mut group = c.benchmark_group("td3_update");
    for threads in [1, 2] {
        let mut rng = StdRng::seed_from_u64(0);
        let mut td3 = Td3::new(INPUT_DIM, ACTION_DIM, Td3Config::default(), &mut rng);
        td3.set_threads(threads);
        let batch = agent::bench::random_batch(BATCH, INPUT_DIM, ACTION_DIM, &mut rng);
        group
            .bench_function(format!("batch {BATCH}, {threads} thread(s)"), |b| b.iter(|| td3.update(&batch, &mut rng)));
    }
    group.finish();
}

criterion_group!(benches, td3_update);
criterion_main!(benches);
