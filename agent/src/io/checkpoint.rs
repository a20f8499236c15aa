//! Checkpoints as safetensors files that PyTorch's `safetensors` also opens: every network (online and
//! target), the Adam moments, the normaliser statistics as tensors; the step counters, generator states
//! and the run's configuration as string metadata. Written atomically (temporary file, flush, rename), so
//! the last good checkpoint survives a crash mid-write.

use crate::error::{Error, Result};
use crate::io::csv::write_atomic;
use crate::learn::normalizer::Normalizer;
use crate::learn::td3::Td3;
use crate::replay::StoredBuffer;
use safetensors::tensor::{Dtype, SafeTensors, TensorView};
use std::collections::HashMap;
use std::path::Path;

/// File name of the checkpoint inside a run folder.
pub const CHECKPOINT_FILE: &str = "checkpoint.safetensors";

/// File name of the best evaluation's checkpoint inside a run folder: the agent as it stood after the
/// epoch (or, for the half-cheetah, the evaluation) that scored highest, the latest of equal scores, as
/// openai/baselines' HER keeps `policy_best.pkl`. Its `epoch` and `score` metadata say which and how well;
/// the score comes from the training's own evaluation episodes, so it overstates what fresh episodes give.
pub const BEST_FILE: &str = "best.safetensors";

/// File name of a policy exported from a run (`agent export`): the actor and the normalisers, what
/// acting needs, without the critics, the targets and the optimiser state that only training needs.
pub const POLICY_FILE: &str = "policy.safetensors";

/// Whether `path` is an exported policy ([`POLICY_FILE`]) rather than a training checkpoint.
pub fn is_policy_file(path: &Path) -> bool {
    path.file_name().is_some_and(|name| name == POLICY_FILE)
}

/// Which of a run folder's checkpoints to load.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum Checkpoint {
    /// checkpoint.safetensors: where training stands (the last epoch's end, or where Ctrl-C stopped it).
    #[default]
    Last,
    /// best.safetensors: the epoch whose evaluation scored highest, the latest of equal scores.
    Best,
}

impl Checkpoint {
    /// The file inside a run folder.
    pub fn file_name(self) -> &'static str {
        match self {
            Checkpoint::Last => CHECKPOINT_FILE,
            Checkpoint::Best => BEST_FILE,
        }
    }

    /// This checkpoint of `run`, or the error that says why the run has none. A folder that holds an
    /// exported policy ([`POLICY_FILE`]) and no checkpoint gives that policy as its last checkpoint.
    pub fn path_in(self, run: &Path) -> Result<std::path::PathBuf> {
        let path = run.join(self.file_name());
        if path.exists() {
            return Ok(path);
        }
        let policy = run.join(POLICY_FILE);
        if policy.exists() {
            if self == Checkpoint::Last {
                return Ok(policy);
            }
            return Err(Error::file(run, None, format!("holds an exported policy ({POLICY_FILE}) and no {BEST_FILE}")));
        }
        if self == Checkpoint::Best && run.join(CHECKPOINT_FILE).exists() {
            let why = format!("has no {BEST_FILE} (runs trained before it existed have only {CHECKPOINT_FILE})");
            return Err(Error::file(run, None, why));
        }
        Err(Error::file(run, None, "has no checkpoint yet (no epoch finished)"))
    }
}

/// Parses `last` or `best`, as the command line's `--checkpoint` does (for callers without clap).
impl std::str::FromStr for Checkpoint {
    type Err = String;
    fn from_str(name: &str) -> std::result::Result<Self, String> {
        <Self as clap::ValueEnum>::from_str(name, false)
            .map_err(|_| format!("unknown checkpoint '{name}' (expected one of: last, best)"))
    }
}

/// The epoch and score a best checkpoint records ([`BEST_FILE`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BestScore {
    /// Epoch (for the half-cheetah, evaluation) after which it was written.
    pub epoch: usize,
    /// Its evaluation's score: success rate for the goal tasks, mean return for the half-cheetah.
    pub score: f64,
}

impl BestScore {
    /// Whether `score` at a later epoch replaces this one (the latest of equal scores wins).
    pub fn replaced_by(best: Option<BestScore>, score: f64) -> bool {
        best.is_none_or(|b| score >= b.score)
    }

    /// Adds the `best_epoch` and `best_score` keys to a checkpoint's metadata.
    pub fn record(best: Option<BestScore>, metadata: &mut Metadata) {
        if let Some(b) = best {
            metadata.insert("best_epoch".into(), b.epoch.to_string());
            metadata.insert("best_score".into(), format!("{:?}", b.score));
        }
    }

    /// Reads what [`BestScore::record`] wrote (none in checkpoints written before it existed).
    pub fn read(path: &Path, metadata: &Metadata) -> Result<Option<BestScore>> {
        if !metadata.contains_key("best_score") {
            return Ok(None);
        }
        Ok(Some(BestScore { epoch: meta(path, metadata, "best_epoch")?, score: meta(path, metadata, "best_score")? }))
    }
}

/// The best epoch and score a checkpoint file records (a best checkpoint records its own).
pub fn read_best(path: &Path) -> Result<Option<BestScore>> {
    BestScore::read(path, &read_metadata(path)?)
}

/// The string metadata of a checkpoint or exported policy.
pub fn read_metadata(path: &Path) -> Result<Metadata> {
    let bytes = std::fs::read(path).map_err(|e| Error::file(path, None, format!("cannot read checkpoint: {e}")))?;
    Ok(parse(path, &bytes)?.1)
}

/// Everything a checkpoint holds besides the tensors: counters and generator states, as JSON strings.
pub type Metadata = HashMap<String, String>;

/// The counters both trainers checkpoint (the half-cheetah's `epoch` counts its evaluations).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RunCounters {
    /// Epochs (or evaluations) completed.
    pub epoch: usize,
    /// Environment steps taken.
    pub env_steps: u64,
    /// Episodes started.
    pub episodes: u64,
    /// Gradient updates done.
    pub updates: u64,
}

/// The metadata of a training run's checkpoint: its configuration, counters and generator state.
pub fn run_metadata(
    config: &crate::config::TrainConfig,
    counters: RunCounters,
    rng: &rand::rngs::Xoshiro256PlusPlus,
) -> Metadata {
    let mut m = Metadata::new();
    m.insert("config".into(), serde_json::to_string(config).expect("config serialises"));
    m.insert("epoch".into(), counters.epoch.to_string());
    m.insert("env_steps".into(), counters.env_steps.to_string());
    m.insert("episodes".into(), counters.episodes.to_string());
    m.insert("updates".into(), counters.updates.to_string());
    m.insert("rng".into(), serde_json::to_string(rng).expect("rng serialises"));
    m
}

/// Reads back what [`run_metadata`] wrote: the counters and the generator state.
pub fn read_run_metadata(path: &Path, metadata: &Metadata) -> Result<(RunCounters, rand::rngs::Xoshiro256PlusPlus)> {
    let counters = RunCounters {
        epoch: meta(path, metadata, "epoch")?,
        env_steps: meta(path, metadata, "env_steps")?,
        episodes: meta(path, metadata, "episodes")?,
        updates: meta(path, metadata, "updates")?,
    };
    let rng = metadata.get("rng").ok_or_else(|| Error::file(path, None, "checkpoint lacks 'rng'"))?;
    let rng = serde_json::from_str(rng).map_err(|_| Error::file(path, None, "checkpoint has a malformed 'rng'"))?;
    Ok((counters, rng))
}

fn f32_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

fn f64_bytes(values: &[f64]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// The agent's learnable state: the TD3 networks and optimisers, and the normalisers (none for tasks
/// without goals: the cheetah feeds raw observations, as sfujim/TD3 does).
pub struct AgentState<'a> {
    /// Networks and optimisers.
    pub td3: &'a Td3,
    /// Normalisers by name (`obs`, `goal`).
    pub normalizers: Vec<(&'static str, &'a Normalizer)>,
}

/// Writes a checkpoint to `path` atomically.
pub fn save(path: &Path, state: &AgentState, metadata: Metadata) -> Result<()> {
    let mut tensors: Vec<(String, Dtype, Vec<usize>, Vec<u8>)> = Vec::new();
    for (name, shape, values) in state.td3.named_parameters() {
        tensors.push((name, Dtype::F32, shape, f32_bytes(values)));
    }
    for (name, opt) in
        [("actor", &state.td3.actor_opt), ("critic1", &state.td3.critic1_opt), ("critic2", &state.td3.critic2_opt)]
    {
        tensors.push((
            format!("adam.{name}.m"),
            Dtype::F32,
            vec![opt.first_moment().len()],
            f32_bytes(opt.first_moment()),
        ));
        tensors.push((
            format!("adam.{name}.v"),
            Dtype::F32,
            vec![opt.second_moment().len()],
            f32_bytes(opt.second_moment()),
        ));
    }
    let mut metadata = metadata;
    metadata.insert("total_it".into(), state.td3.total_it.to_string());
    for (name, opt) in
        [("actor", &state.td3.actor_opt), ("critic1", &state.td3.critic1_opt), ("critic2", &state.td3.critic2_opt)]
    {
        metadata.insert(format!("adam.{name}.step"), opt.step_count().to_string());
    }
    push_normalizers(state, &mut tensors, &mut metadata);
    write_tensors(path, &tensors, metadata)
}

/// Writes the policy of `state` to `path` atomically ([`POLICY_FILE`]): the actor's tensors and the
/// normalisers, named as in a checkpoint, so [`load`] reads either file.
pub fn save_policy(path: &Path, state: &AgentState, metadata: Metadata) -> Result<()> {
    let mut tensors: Vec<(String, Dtype, Vec<usize>, Vec<u8>)> = Vec::new();
    for (name, shape, values) in state.td3.named_parameters() {
        if name.starts_with("actor.") {
            tensors.push((name, Dtype::F32, shape, f32_bytes(values)));
        }
    }
    let mut metadata = metadata;
    push_normalizers(state, &mut tensors, &mut metadata);
    write_tensors(path, &tensors, metadata)
}

/// Adds the normalisers' sums as tensors and their counts as metadata.
fn push_normalizers(
    state: &AgentState,
    tensors: &mut Vec<(String, Dtype, Vec<usize>, Vec<u8>)>,
    metadata: &mut Metadata,
) {
    for (name, norm) in &state.normalizers {
        let (sum, sum_sq, count) = norm.sums();
        tensors.push((format!("norm.{name}.sum"), Dtype::F64, vec![sum.len()], f64_bytes(sum)));
        tensors.push((format!("norm.{name}.sum_sq"), Dtype::F64, vec![sum_sq.len()], f64_bytes(sum_sq)));
        metadata.insert(format!("norm.{name}.count"), format!("{count}"));
    }
}

/// Serialises named tensors and metadata as safetensors and writes them atomically.
fn write_tensors(path: &Path, tensors: &[(String, Dtype, Vec<usize>, Vec<u8>)], metadata: Metadata) -> Result<()> {
    let views: Vec<(String, TensorView)> = tensors
        .iter()
        .map(|(name, dtype, shape, bytes)| {
            (name.clone(), TensorView::new(*dtype, shape.clone(), bytes).expect("tensor sizes match their shapes"))
        })
        .collect();
    let bytes = safetensors::serialize(views, Some(metadata))
        .map_err(|e| Error::file(path, None, format!("cannot serialise checkpoint: {e}")))?;
    write_atomic(path, &bytes)
}

fn read_f32(path: &Path, view: &TensorView, name: &str) -> Result<Vec<f32>> {
    if view.dtype() != Dtype::F32 {
        return Err(Error::file(path, None, format!("tensor '{name}' must be F32, found {:?}", view.dtype())));
    }
    Ok(view.data().chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect())
}

fn read_f64(path: &Path, view: &TensorView, name: &str) -> Result<Vec<f64>> {
    if view.dtype() != Dtype::F64 {
        return Err(Error::file(path, None, format!("tensor '{name}' must be F64, found {:?}", view.dtype())));
    }
    Ok(view.data().chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes"))).collect())
}

/// A metadata value parsed as `T`, naming the checkpoint and key when missing or malformed.
pub fn meta<T: std::str::FromStr>(path: &Path, metadata: &Metadata, key: &str) -> Result<T> {
    metadata
        .get(key)
        .ok_or_else(|| Error::file(path, None, format!("checkpoint lacks '{key}'")))?
        .parse()
        .map_err(|_| Error::file(path, None, format!("checkpoint has a malformed '{key}'")))
}

/// The tensors and string metadata of a safetensors file's bytes.
fn parse<'a>(path: &Path, bytes: &'a [u8]) -> Result<(SafeTensors<'a>, Metadata)> {
    let invalid =
        |e: safetensors::SafeTensorError| Error::file(path, None, format!("not a valid safetensors file: {e}"));
    let tensors = SafeTensors::deserialize(bytes).map_err(invalid)?;
    let (_, header) = SafeTensors::read_metadata(bytes).map_err(invalid)?;
    Ok((tensors, header.metadata().clone().unwrap_or_default()))
}

/// Reads a checkpoint into `td3` and the named normalisers (built with the run's configuration, so
/// shapes are checked); returns the metadata. From an exported policy ([`POLICY_FILE`]) it reads what
/// that holds, the actor and the normalisers: the critics, targets and optimiser state stay as they are.
pub fn load(path: &Path, td3: &mut Td3, normalizers: &mut [(&'static str, &mut Normalizer)]) -> Result<Metadata> {
    let actor_only = is_policy_file(path);
    let bytes = std::fs::read(path).map_err(|e| Error::file(path, None, format!("cannot read checkpoint: {e}")))?;
    let (tensors, metadata) = parse(path, &bytes)?;
    let tensor = |name: &str| {
        tensors.tensor(name).map_err(|_| Error::file(path, None, format!("checkpoint lacks tensor '{name}'")))
    };
    let names: Vec<(String, Vec<usize>)> = td3
        .named_parameters()
        .into_iter()
        .filter(|(name, _, _)| !actor_only || name.starts_with("actor."))
        .map(|(name, shape, _)| (name, shape))
        .collect();
    for (name, shape) in names {
        let view = tensor(&name)?;
        if view.shape() != shape.as_slice() {
            return Err(Error::file(
                path,
                None,
                format!("tensor '{name}' has shape {:?}, this run needs {:?}", view.shape(), shape),
            ));
        }
        let values = read_f32(path, &view, &name)?;
        td3.load_parameter(&name, &shape, &values).map_err(|e| Error::file(path, None, e.0))?;
    }
    if !actor_only {
        td3.total_it = meta(path, &metadata, "total_it")?;
        for name in ["actor", "critic1", "critic2"] {
            let m = read_f32(path, &tensor(&format!("adam.{name}.m"))?, name)?;
            let v = read_f32(path, &tensor(&format!("adam.{name}.v"))?, name)?;
            let step: u64 = meta(path, &metadata, &format!("adam.{name}.step"))?;
            let opt = match name {
                "actor" => &mut td3.actor_opt,
                "critic1" => &mut td3.critic1_opt,
                _ => &mut td3.critic2_opt,
            };
            opt.set_state(&m, &v, step).map_err(|e| Error::file(path, None, format!("adam.{name}: {}", e.0)))?;
        }
    }
    for (name, norm) in normalizers.iter_mut() {
        let sum = read_f64(path, &tensor(&format!("norm.{name}.sum"))?, name)?;
        let sum_sq = read_f64(path, &tensor(&format!("norm.{name}.sum_sq"))?, name)?;
        let count: f64 = meta(path, &metadata, &format!("norm.{name}.count"))?;
        if !norm.set_sums(&sum, &sum_sq, count) {
            return Err(Error::file(path, None, format!("normaliser '{name}' does not fit this task")));
        }
    }
    Ok(metadata)
}

/// Writes a run's checkpoint into `dir`, and first, when `buffer` is given (`--save-buffer`), its
/// replay buffer: written before the checkpoint, a checkpoint never refers to an older buffer.
pub fn save_run(dir: &Path, state: &AgentState, metadata: Metadata, buffer: Option<&impl StoredBuffer>) -> Result<()> {
    if let Some(buffer) = buffer {
        save_buffer(&dir.join(BUFFER_FILE), buffer)?;
    }
    save(&dir.join(CHECKPOINT_FILE), state, metadata)
}

/// File name of the saved replay buffer inside a run folder (`--save-buffer`).
pub const BUFFER_FILE: &str = "replay_buffer.safetensors";

/// Writes a replay buffer atomically.
pub fn save_buffer(path: &Path, buffer: &impl StoredBuffer) -> Result<()> {
    let (arrays, len, next) = buffer.arrays();
    let bytes: Vec<(String, Vec<u8>)> = arrays.iter().map(|(n, v)| (n.to_string(), f32_bytes(v))).collect();
    let views: Vec<(String, TensorView)> = bytes
        .iter()
        .map(|(n, b)| (n.clone(), TensorView::new(Dtype::F32, vec![b.len() / 4], b).expect("sizes match")))
        .collect();
    let metadata = HashMap::from([("len".to_string(), len.to_string()), ("next".to_string(), next.to_string())]);
    let out = safetensors::serialize(views, Some(metadata))
        .map_err(|e| Error::file(path, None, format!("cannot serialise replay buffer: {e}")))?;
    write_atomic(path, &out)
}

/// Reads a replay buffer written by [`save_buffer`] into `buffer` (built with the run's configuration).
pub fn load_buffer<B: StoredBuffer>(path: &Path, buffer: &mut B) -> Result<()> {
    let bytes = std::fs::read(path).map_err(|e| Error::file(path, None, format!("cannot read replay buffer: {e}")))?;
    let (tensors, metadata) = parse(path, &bytes)?;
    let len: usize = meta(path, &metadata, "len")?;
    let next: usize = meta(path, &metadata, "next")?;
    let mut arrays = Vec::new();
    for &name in B::ARRAYS {
        let view =
            tensors.tensor(name).map_err(|_| Error::file(path, None, format!("replay buffer lacks '{name}'")))?;
        arrays.push((name, read_f32(path, &view, name)?));
    }
    buffer.restore(arrays, len, next).map_err(|e| Error::file(path, None, e))
}

#[cfg(test)]
mod tests {
    use super::{RunCounters, read_run_metadata, run_metadata};
    use rand::SeedableRng;
    use std::path::Path;

    #[test]
    fn run_metadata_reads_back_and_names_what_is_missing() {
        let config = crate::config::TrainConfig::preset(crate::config::Task::Reach, crate::config::Preset::Fast);
        let counters = RunCounters { epoch: 3, env_steps: 24_000, episodes: 480, updates: 4_800 };
        let rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(7);
        let mut metadata = run_metadata(&config, counters, &rng);
        let path = Path::new("run/checkpoint.safetensors");
        let (read, read_rng) = read_run_metadata(path, &metadata).unwrap();
        assert_eq!((read, read_rng), (counters, rng));
        metadata.insert("updates".into(), "many".into());
        let error = read_run_metadata(path, &metadata).unwrap_err().to_string();
        assert!(error.contains("checkpoint.safetensors") && error.contains("malformed 'updates'"), "{error}");
        metadata.remove("rng");
        metadata.insert("updates".into(), "1".into());
        let error = read_run_metadata(path, &metadata).unwrap_err().to_string();
        assert!(error.contains("lacks 'rng'"), "{error}");
    }
}
