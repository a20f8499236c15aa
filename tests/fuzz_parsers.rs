//! Property-based fuzzing of every parser that reads a user's file: CSV tables and actions, URDF models,
//! `config.json`, safetensors checkpoints and replay buffers. Whatever the bytes, the answer is a value
//! or an error, never a panic.
//!
//! `cargo test` runs 256 cases of each. A timed campaign runs each target for `FUZZ_SECONDS` (default
//! 600) and prints how many inputs it tried:
//! `FUZZ_SECONDS=600 cargo test --test fuzz_parsers -- --ignored --nocapture fuzz_timed`
//! (`FUZZ_TARGETS=csv,urdf` picks targets).

use agent::config::TrainConfig;
use agent::io::checkpoint::{self, AgentState};
use agent::io::csv::{Table, read_actions};
use agent::learn::normalizer::Normalizer;
use agent::learn::td3::{Td3, Td3Config};
use agent::replay::{Episode, HerBuffer};
use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::TestRunner;
use rand::SeedableRng;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

fn scratch() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("agent-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A tiny valid checkpoint to mutate.
fn small_checkpoint() -> &'static [u8] {
    static BYTES: OnceLock<Vec<u8>> = OnceLock::new();
    BYTES.get_or_init(|| {
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(0);
        let config = Td3Config { hidden: vec![4], ..Td3Config::default() };
        let td3 = Td3::new(3, 2, config, &mut rng);
        let norm = Normalizer::new(3, 1e-2, 5.0);
        let path = scratch().join("valid.safetensors");
        checkpoint::save(&path, &AgentState { td3: &td3, normalizers: vec![("obs", &norm)] }, Default::default())
            .unwrap();
        std::fs::read(&path).unwrap()
    })
}

fn load_checkpoint(bytes: &[u8], name: &str) -> bool {
    let path = scratch().join(name);
    std::fs::write(&path, bytes).unwrap();
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(0);
    let mut td3 = Td3::new(3, 2, Td3Config { hidden: vec![4], ..Td3Config::default() }, &mut rng);
    let mut norm = Normalizer::new(3, 1e-2, 5.0);
    checkpoint::load(&path, &mut td3, &mut [("obs", &mut norm)]).is_ok()
}

/// A tiny valid replay buffer file (2 episodes of 3 steps) to mutate.
fn small_buffer() -> &'static [u8] {
    static BYTES: OnceLock<Vec<u8>> = OnceLock::new();
    BYTES.get_or_init(|| {
        let mut buffer = HerBuffer::new(2, 1, 3, 100);
        for e in 0..2 {
            let v = e as f32;
            let episode = Episode { obs: vec![v; 8], achieved: vec![v; 12], goals: vec![v; 9], actions: vec![v; 3] };
            buffer.store(&episode);
        }
        let path = scratch().join("buffer.safetensors");
        checkpoint::save_buffer(&path, &buffer).unwrap();
        std::fs::read(&path).unwrap()
    })
}

fn load_buffer(bytes: &[u8]) -> bool {
    let path = scratch().join("fuzzed-buffer.safetensors");
    std::fs::write(&path, bytes).unwrap();
    checkpoint::load_buffer(&path, &mut HerBuffer::new(2, 1, 3, 100)).is_ok()
}

// ---- the targets: one function per parser, fed by proptest below and by `fuzz_timed` ----

fn fuzz_tables(text: &str, raw: &[u8]) {
    let _ = Table::parse(Path::new("T.csv"), text, true);
    let _ = Table::parse(Path::new("T.csv"), &String::from_utf8_lossy(raw), false);
    let path = scratch().join("A.csv");
    std::fs::write(&path, format!("a0,a1,a2,a3\n{text}")).unwrap();
    if let Ok(actions) = read_actions(&path, 4) {
        assert!(actions.iter().all(|a| a.len() == 4 && a.iter().all(|v| v.is_finite())));
    }
}

fn fuzz_urdf(cut: usize, junk: &str) {
    let valid = robots::FETCH_URDF;
    let cut = cut.min(valid.len());
    let cut = (0..=cut).rev().find(|&i| valid.is_char_boundary(i)).unwrap();
    let mutated = format!("{}{}{}", &valid[..cut], junk, &valid[cut..]);
    let _ = sim::model::gripper_from_urdf("fetch.urdf", &mutated);
    let _ = sim::display_arm::DisplayArm::from_urdf("fetch.urdf", &mutated);
    let _ = sim::fetch_robot::RobotModel::from_urdf("fetch.urdf", &mutated);
    let _ = sim::model::rigid_from_urdf(
        "block.urdf",
        &format!("{}{}", &robots::BLOCK_URDF[..cut.min(robots::BLOCK_URDF.len())], junk),
    );
}

fn fuzz_config(text: &str, field: usize, value: &str) {
    if let Ok(config) = serde_json::from_str::<TrainConfig>(text) {
        let _ = config.validate();
    }
    // A valid config with one number replaced.
    let json = serde_json::to_string(&TrainConfig::for_task(agent::Task::Push)).unwrap();
    let numbers: Vec<(usize, usize)> = json
        .match_indices(':')
        .map(|(i, _)| (i + 1, json[i + 1..].find([',', '}']).map_or(json.len(), |e| i + 1 + e)))
        .collect();
    let (start, end) = numbers[field % numbers.len()];
    let mutated = format!("{}{}{}", &json[..start], value, &json[end..]);
    if let Ok(config) = serde_json::from_str::<TrainConfig>(&mutated) {
        let _ = config.validate();
    }
}

fn fuzz_safetensors(cut: usize, flip: usize, byte: u8) {
    for (valid, load) in [
        (small_checkpoint(), &(|b: &[u8]| load_checkpoint(b, "fuzzed.safetensors")) as &dyn Fn(&[u8]) -> bool),
        (small_buffer(), &load_buffer),
    ] {
        let truncated = &valid[..cut.min(valid.len())];
        assert!(cut >= valid.len() || !load(truncated), "a truncated file loaded");
        let mut flipped = valid.to_vec();
        let at = flip % flipped.len();
        flipped[at] = byte;
        let _ = load(&flipped);
    }
}

/// Text that looks like CSV: digits, separators, signs, letters, quotes and newlines.
fn csv_like() -> impl Strategy<Value = String> {
    proptest::string::string_regex("(a[0-5]|[0-9.eE+-]{0,6}|nan|inf|\"|,|\n| |x){0,40}").unwrap()
}

fn config_text() -> impl Strategy<Value = String> {
    proptest::string::string_regex("[{}\":,a-z_0-9.\\[\\] -]{0,80}").unwrap()
}

fn number_text() -> impl Strategy<Value = String> {
    proptest::string::string_regex("-?[0-9]{0,4}(\\.[0-9]{0,3})?").unwrap()
}

fn urdf_junk() -> impl Strategy<Value = String> {
    proptest::string::string_regex("[<>/=\"a-z0-9 .-]{0,30}").unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn tables_and_action_files_never_panic(text in csv_like(), raw in proptest::collection::vec(any::<u8>(), 0..200)) {
        fuzz_tables(&text, &raw);
    }

    #[test]
    fn urdf_models_never_panic(cut in 0usize..4000, junk in urdf_junk()) {
        fuzz_urdf(cut, &junk);
    }

    #[test]
    fn configs_never_panic(text in config_text(), field in 0usize..20, value in number_text()) {
        fuzz_config(&text, field, &value);
    }

    #[test]
    fn checkpoints_and_buffers_never_panic(cut in 0usize..4000, flip in 0usize..4000, byte in any::<u8>()) {
        fuzz_safetensors(cut, flip, byte);
    }
}

/// Draws inputs from `strategy` and feeds them to `target` until `seconds` pass; returns the count.
/// A panic fails the test with the input that caused it.
fn campaign<S: Strategy>(name: &str, seconds: f64, strategy: S, target: impl Fn(&S::Value)) -> u64
where
    S::Value: std::fmt::Debug,
{
    let mut runner = TestRunner::default();
    let start = std::time::Instant::now();
    let mut cases = 0u64;
    while start.elapsed().as_secs_f64() < seconds {
        let input = strategy.new_tree(&mut runner).expect("strategy generates").current();
        if std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| target(&input))).is_err() {
            panic!("fuzz target {name} panicked on input {input:?}");
        }
        cases += 1;
    }
    println!("fuzz {name}: {cases} inputs in {:.0} s, no panic", start.elapsed().as_secs_f64());
    cases
}

#[test]
#[ignore = "a timed fuzz campaign: FUZZ_SECONDS per target (default 600)"]
fn fuzz_timed() {
    let seconds: f64 = std::env::var("FUZZ_SECONDS").ok().and_then(|v| v.parse().ok()).unwrap_or(600.0);
    let wanted = std::env::var("FUZZ_TARGETS").unwrap_or_else(|_| "csv,urdf,config,safetensors".into());
    for target in wanted.split(',') {
        match target.trim() {
            "csv" => {
                campaign("csv", seconds, (csv_like(), proptest::collection::vec(any::<u8>(), 0..200)), |(t, r)| {
                    fuzz_tables(t, r)
                })
            }
            "urdf" => campaign("urdf", seconds, (0usize..4000, urdf_junk()), |(c, j)| fuzz_urdf(*c, j)),
            "config" => campaign("config", seconds, (config_text(), 0usize..20, number_text()), |(t, f, v)| {
                fuzz_config(t, *f, v)
            }),
            "safetensors" => {
                campaign("safetensors", seconds, (0usize..4000, 0usize..4000, any::<u8>()), |(c, f, b)| {
                    fuzz_safetensors(*c, *f, *b)
                })
            }
            other => panic!("unknown fuzz target '{other}' (csv, urdf, config, safetensors)"),
        };
    }
}

#[test]
fn the_unmutated_checkpoint_loads() {
    // The metadata the trainers add is absent here, so only tensors and Adam state are checked.
    let valid = small_checkpoint();
    let path = scratch().join("roundtrip.safetensors");
    std::fs::write(&path, valid).unwrap();
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(1);
    let mut td3 = Td3::new(3, 2, Td3Config { hidden: vec![4], ..Td3Config::default() }, &mut rng);
    let mut norm = Normalizer::new(3, 1e-2, 5.0);
    checkpoint::load(&path, &mut td3, &mut [("obs", &mut norm)]).unwrap();
    let err = {
        let mut wrong = Td3::new(3, 2, Td3Config { hidden: vec![5], ..Td3Config::default() }, &mut rng);
        checkpoint::load(&path, &mut wrong, &mut []).unwrap_err().to_string()
    };
    assert!(err.contains("has shape [4, 5], this run needs [5, 5]") || err.contains("this run needs"), "{err}");
}
