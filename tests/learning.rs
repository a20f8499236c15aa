//! End-to-end training on FetchReach (and a little pick-and-place): a small configuration learns within a
//! test's budget, and the same seed gives the same `progress.csv` (wall time aside), whatever the thread
//! count.

use agent::config::TrainConfig;
use agent::io::csv::Table;
use agent::io::run_dir::{PROGRESS_FILE, Progress, RunDir};
use agent::train::goal::HerTrainer;

/// A training run small enough for a test: `envs` episodes per cycle, one hidden width for both layers.
struct Small {
    epochs: usize,
    cycles: usize,
    envs: usize,
    updates_per_episode: usize,
    random_steps: usize,
    batch_size: usize,
    eval_episodes: usize,
    hidden: usize,
}

impl Small {
    fn config(&self, task: &str, seed: u64, threads: usize) -> TrainConfig {
        let mut config = TrainConfig::for_task(task.parse().unwrap());
        config.seed = seed;
        config.epochs = self.epochs;
        config.cycles_per_epoch = self.cycles;
        config.episodes_per_cycle = self.envs;
        config.envs = self.envs;
        config.updates_per_episode = self.updates_per_episode;
        config.random_steps = self.random_steps;
        config.batch_size = self.batch_size;
        config.eval_episodes = self.eval_episodes;
        config.threads = threads;
        config.td3.hidden = vec![self.hidden, self.hidden];
        config
    }
}

fn small_reach(seed: u64, threads: usize) -> TrainConfig {
    let small = Small {
        epochs: 2,
        cycles: 5,
        envs: 8,
        updates_per_episode: 40,
        random_steps: 1000,
        batch_size: 64,
        eval_episodes: 20,
        hidden: 64,
    };
    let mut config = small.config("reach", seed, threads);
    config.td3.actor_lr = 1e-3;
    config.td3.critic_lr = 1e-3;
    config
}

fn train(name: &str, config: TrainConfig) -> Table {
    let dir = std::env::temp_dir().join(format!("agent-learning-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let run = RunDir::create(&dir, &config).unwrap();
    let mut trainer = HerTrainer::new(config.clone()).unwrap();
    let mut progress = Progress::new(config.epochs, config.cycles_per_epoch, 0);
    trainer.train(&run, &mut progress, &agent::train::StopSignal::new()).unwrap();
    let table = Table::read(&dir.join(PROGRESS_FILE), true).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    table
}

fn without_wall_time(table: &Table) -> Vec<Vec<String>> {
    let wall = table.column_index("wall_s").unwrap();
    table
        .rows
        .iter()
        .map(|r| r.iter().enumerate().filter(|(i, _)| *i != wall).map(|(_, v)| format!("{v:?}")).collect())
        .collect()
}

#[test]
fn reach_learns_and_runs_are_reproducible() {
    let first = train("a", small_reach(5, 1));
    assert_eq!(first.rows.len(), 2);
    let success = first.column("success_rate").unwrap();
    assert!(success[1] >= 0.9, "success after 2 small epochs: {success:?}");
    let env_steps = first.column("env_steps").unwrap();
    assert_eq!(env_steps, vec![2000.0, 4000.0]);
    let again = train("b", small_reach(5, 2));
    assert_eq!(without_wall_time(&first), without_wall_time(&again), "same seed, same progress.csv");
    let other = train("c", small_reach(6, 1));
    assert_ne!(without_wall_time(&first), without_wall_time(&other));
}

#[test]
fn grasped_starts_keep_pick_and_place_runs_reproducible() {
    // Grasped starts step the physics before the episode, inside the parallel reset: the thread count
    // must still not matter.
    let small = Small {
        epochs: 1,
        cycles: 2,
        envs: 4,
        updates_per_episode: 2,
        random_steps: 200,
        batch_size: 32,
        eval_episodes: 10,
        hidden: 32,
    };
    let config = |threads: usize| small.config("pick-place", 3, threads);
    assert_eq!(config(1).grasped_starts, 0.5, "the pick-and-place default");
    let one = train("pp1", config(1));
    let two = train("pp2", config(2));
    assert_eq!(one.column("env_steps").unwrap(), vec![400.0]);
    assert_eq!(without_wall_time(&one), without_wall_time(&two), "same seed, same progress.csv");
    let mut without = config(1);
    without.grasped_starts = 0.0;
    assert_ne!(without_wall_time(&one), without_wall_time(&train("pp0", without)), "grasped starts change the run");
}
