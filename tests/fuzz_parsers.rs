//! Property-based fuzzing of every parser that reads a user's file: CSV tables and actions, URDF models,
//! `config.json` and safetensors checkpoints. Whatever the bytes, the answer is a value or an error,
//! never a panic. `PROPTEST_CASES=100000 cargo test --release --test fuzz_parsers` runs a long session.

use agent::checkpoint::{self, AgentState};
use agent::config::TrainConfig;
use agent::csvio::{read_actions, Table};
use agent::normalizer::Normalizer;
use agent::td3::{Td3, Td3Config};
use proptest::prelude::*;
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
        checkpoint::save(&path, &AgentState { td3: &td3, normalizers: vec![("obs", &norm)] }, Default::default()).unwrap();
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

/// Text that looks like CSV: digits, separators, signs, letters, quotes and newlines.
fn csv_like() -> impl Strategy<Value = String> {
    proptest::string::string_regex("(a[0-5]|[0-9.eE+-]{0,6}|nan|inf|\"|,|\n| |x){0,40}").unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn tables_never_panic(text in csv_like(), raw in proptest::collection::vec(any::<u8>(), 0..200)) {
        let _ = Table::parse(Path::new("T.csv"), &text, true);
        let _ = Table::parse(Path::new("T.csv"), &String::from_utf8_lossy(&raw), false);
    }

    #[test]
    fn action_files_never_panic(body in csv_like()) {
        let path = scratch().join("A.csv");
        std::fs::write(&path, format!("a0,a1,a2,a3\n{body}")).unwrap();
        if let Ok(actions) = read_actions(&path, 4) {
            prop_assert!(actions.iter().all(|a| a.len() == 4 && a.iter().all(|v| v.is_finite())));
        }
    }

    #[test]
    fn urdf_models_never_panic(cut in 0usize..4000, junk in "[<>/=\"a-z0-9 .-]{0,30}") {
        let valid = robots::FETCH_URDF;
        let cut = cut.min(valid.len());
        let cut = (0..=cut).rev().find(|&i| valid.is_char_boundary(i)).unwrap();
        let mutated = format!("{}{}{}", &valid[..cut], junk, &valid[cut..]);
        let _ = sim::model::gripper_from_urdf("fetch.urdf", &mutated);
        let _ = sim::model::rigid_from_urdf("block.urdf", &format!("{}{}", &robots::BLOCK_URDF[..cut.min(robots::BLOCK_URDF.len())], junk));
    }

    #[test]
    fn configs_never_panic(text in "[{}\":,a-z_0-9.\\[\\] -]{0,80}", field in 0usize..20, value in "-?[0-9]{0,4}(\\.[0-9]{0,3})?") {
        if let Ok(config) = serde_json::from_str::<TrainConfig>(&text) {
            let _ = config.validate();
        }
        // A valid config with one number replaced.
        let json = serde_json::to_string(&TrainConfig::for_task("push")).unwrap();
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

    #[test]
    fn checkpoints_never_panic(cut in 0usize..4000, flip in 0usize..4000, byte in any::<u8>()) {
        let valid = small_checkpoint();
        let truncated = &valid[..cut.min(valid.len())];
        prop_assert!(cut >= valid.len() || !load_checkpoint(truncated, "truncated.safetensors"));
        let mut flipped = valid.to_vec();
        let at = flip % flipped.len();
        flipped[at] = byte;
        let _ = load_checkpoint(&flipped, "flipped.safetensors");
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
