//! Checkpoints: one safetensors file holding everything a run needs to continue exactly.
//!
//! Tensors: the model under rsl_rl's names (`actor.0.weight`, ..., `std`,
//! `critic.*`), Adam's moments (`optimizer.exp_avg.<name>`,
//! `optimizer.exp_avg_sq.<name>`), the trainer's current observation and
//! running episode sums (`trainer.*`), and the env's own saved state
//! (`env.state`, bytes). Metadata (string map): format and version, the
//! config as JSON, seed, spec hash, sizes and term names, iteration and step
//! counters, learning rate, Adam's step count, both RNG states, the run's
//! whole config (`run_config`, TOML, when the caller gives one), and a
//! checksum over everything else in the file: every tensor (name, dtype,
//! shape, data) and every metadata entry, so that no edited or damaged byte
//! that carries meaning goes unnoticed. Version 1 files (whose checksum
//! covered the tensors only) are still read. One file, written atomically: a
//! checkpoint is whole or absent, never half of an old one and half of a new one.

use std::collections::HashMap;
use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use safetensors::tensor::{Dtype, SafeTensors, TensorView};

use pbrsc_env::TermInfo;

use super::config::PpoConfig;
use super::error::CheckpointError;
use super::model::ActorCritic;
use super::stats::EpisodeTracker;
use pbrsc_nn::adam::Adam;

const FORMAT: &str = "pbrsc-ppo-checkpoint";
/// 2: the checksum covers the metadata too. 1: the tensors only (read, not written).
const VERSION: &str = "2";
const VERSION_TENSORS_ONLY: &str = "1";

/// Everything that determines how a run continues.
#[derive(Clone, Debug)]
pub(crate) struct Snapshot {
    pub model: ActorCritic,
    pub adam: Adam,
    pub learning_rate: f64,
    pub obs: Vec<f32>,
    pub tracker: EpisodeTracker,
    pub sample_rng: ChaCha8Rng,
    pub shuffle_rng: ChaCha8Rng,
    pub iteration: u64,
    pub total_env_steps: u64,
    pub env_state: Vec<u8>,
}

/// A snapshot with what identifies its run.
#[derive(Clone, Debug)]
pub(crate) struct Checkpoint {
    pub config: PpoConfig,
    pub seed: u64,
    pub spec_hash: String,
    pub n_envs: usize,
    pub terms: Vec<TermInfo>,
    /// The whole run's config (the run layer's `config.toml`), if it gave one.
    pub run_config: Option<String>,
    pub snapshot: Snapshot,
}

/// One tensor to write: name, dtype, shape, little-endian bytes.
struct Blob {
    name: String,
    dtype: Dtype,
    shape: Vec<usize>,
    bytes: Vec<u8>,
}

fn f32_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

fn f64_bytes(values: &[f64]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

fn u64_bytes(values: &[u64]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// FNV-style hash over 64-bit words. Each step is a bijection of the running
/// hash, so changing any single word of the input always changes the result.
struct Hasher(u64);

impl Hasher {
    fn new() -> Self {
        Hasher(0xcbf2_9ce4_8422_2325)
    }

    fn word(&mut self, word: u64) {
        self.0 = (self.0 ^ word).wrapping_mul(0x0000_0100_0000_01b3);
    }

    /// The bytes in words (the last padded with zeros), then their count.
    fn bytes(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut word = [0u8; 8];
            word[..chunk.len()].copy_from_slice(chunk);
            self.word(u64::from_le_bytes(word));
        }
        self.word(bytes.len() as u64);
    }

    fn finish(&self) -> String {
        format!("{:016x}", self.0)
    }
}

/// One tensor as the checksum sees it: name, dtype, shape, data.
type TensorParts<'a> = (&'a str, Dtype, &'a [usize], &'a [u8]);

/// Version 2: every tensor (name, dtype, shape, data) in name order, then
/// every metadata entry but the checksum itself in key order.
fn checksum<'a>(
    tensors: impl IntoIterator<Item = TensorParts<'a>>,
    metadata: &HashMap<String, String>,
) -> String {
    let mut sorted: Vec<_> = tensors.into_iter().collect();
    sorted.sort_by(|a, b| a.0.cmp(b.0));
    let mut h = Hasher::new();
    h.bytes(VERSION.as_bytes());
    for (name, dtype, shape, data) in sorted {
        h.bytes(name.as_bytes());
        h.bytes(format!("{dtype:?}").as_bytes());
        shape.iter().for_each(|&d| h.word(d as u64));
        h.bytes(data);
    }
    let mut entries: Vec<(&String, &String)> =
        metadata.iter().filter(|(k, _)| *k != "checksum").collect();
    entries.sort();
    for (key, value) in entries {
        h.bytes(key.as_bytes());
        h.bytes(value.as_bytes());
    }
    h.finish()
}

/// Version 1: the tensors alone (name, shape, data), in name order.
fn checksum_tensors_only<'a>(tensors: impl IntoIterator<Item = TensorParts<'a>>) -> String {
    let mut sorted: Vec<_> = tensors.into_iter().collect();
    sorted.sort_by(|a, b| a.0.cmp(b.0));
    let mut h = Hasher::new();
    for (name, _, shape, data) in sorted {
        for chunk in name.as_bytes().chunks(8).chain(data.chunks(8)) {
            let mut word = [0u8; 8];
            word[..chunk.len()].copy_from_slice(chunk);
            h.word(u64::from_le_bytes(word));
        }
        shape.iter().for_each(|&d| h.word(d as u64));
        h.word(data.len() as u64);
    }
    h.finish()
}

fn rng_to_string(rng: &ChaCha8Rng) -> String {
    let seed: String = rng.get_seed().iter().map(|b| format!("{b:02x}")).collect();
    format!("{seed}/{}/{}", rng.get_stream(), rng.get_word_pos())
}

fn rng_from_string(text: &str) -> Option<ChaCha8Rng> {
    let mut parts = text.split('/');
    let (seed_hex, stream, word_pos) = (parts.next()?, parts.next()?, parts.next()?);
    if seed_hex.len() != 64 || parts.next().is_some() {
        return None;
    }
    let mut seed = [0u8; 32];
    for (i, byte) in seed.iter_mut().enumerate() {
        *byte = u8::from_str_radix(seed_hex.get(2 * i..2 * i + 2)?, 16).ok()?;
    }
    let mut rng = ChaCha8Rng::from_seed(seed);
    rng.set_stream(stream.parse().ok()?);
    rng.set_word_pos(word_pos.parse().ok()?);
    Some(rng)
}

fn blobs_of(checkpoint: &Checkpoint) -> Vec<Blob> {
    let snap = &checkpoint.snapshot;
    let mut blobs = Vec::new();
    for t in snap.model.tensors() {
        let params = &snap.model.params[t.range.clone()];
        blobs.push(Blob {
            name: t.name.clone(),
            dtype: Dtype::F32,
            shape: t.shape.clone(),
            bytes: f32_bytes(params),
        });
        for (kind, moments) in [
            ("exp_avg", &snap.adam.exp_avg),
            ("exp_avg_sq", &snap.adam.exp_avg_sq),
        ] {
            blobs.push(Blob {
                name: format!("optimizer.{kind}.{}", t.name),
                dtype: Dtype::F32,
                shape: t.shape.clone(),
                bytes: f32_bytes(&moments[t.range.clone()]),
            });
        }
    }
    let n = checkpoint.n_envs;
    let tracker = &snap.tracker;
    blobs.push(Blob {
        name: "trainer.obs".into(),
        dtype: Dtype::F32,
        shape: vec![n, snap.model.obs_dim()],
        bytes: f32_bytes(&snap.obs),
    });
    blobs.push(Blob {
        name: "trainer.episode_return".into(),
        dtype: Dtype::F64,
        shape: vec![n],
        bytes: f64_bytes(&tracker.running_return),
    });
    blobs.push(Blob {
        name: "trainer.episode_terms".into(),
        dtype: Dtype::F64,
        shape: vec![checkpoint.terms.len(), n],
        bytes: f64_bytes(&tracker.running_terms),
    });
    blobs.push(Blob {
        name: "trainer.episode_length".into(),
        dtype: Dtype::U64,
        shape: vec![n],
        bytes: u64_bytes(&tracker.running_length),
    });
    blobs.push(Blob {
        name: "env.state".into(),
        dtype: Dtype::U8,
        shape: vec![snap.env_state.len()],
        bytes: snap.env_state.clone(),
    });
    blobs
}

fn metadata_of(checkpoint: &Checkpoint, blobs: &[Blob]) -> HashMap<String, String> {
    let snap = &checkpoint.snapshot;
    let terms: Vec<serde_json::Value> = checkpoint
        .terms
        .iter()
        .map(|t| serde_json::json!({ "name": t.name, "baseline": t.baseline }))
        .collect();
    let config = serde_json::to_string(&checkpoint.config).expect("a config always serializes");
    let mut metadata = HashMap::from([
        ("format".to_owned(), FORMAT.to_owned()),
        ("version".to_owned(), VERSION.to_owned()),
        ("config".to_owned(), config),
        ("seed".to_owned(), checkpoint.seed.to_string()),
        ("spec_hash".to_owned(), checkpoint.spec_hash.clone()),
        ("obs_dim".to_owned(), snap.model.obs_dim().to_string()),
        ("action_dim".to_owned(), snap.model.action_dim().to_string()),
        ("n_envs".to_owned(), checkpoint.n_envs.to_string()),
        (
            "terms".to_owned(),
            serde_json::Value::Array(terms).to_string(),
        ),
        ("iteration".to_owned(), snap.iteration.to_string()),
        (
            "total_env_steps".to_owned(),
            snap.total_env_steps.to_string(),
        ),
        // Rust prints the shortest decimal that parses back to the same f64.
        ("learning_rate".to_owned(), snap.learning_rate.to_string()),
        ("adam_step".to_owned(), snap.adam.step.to_string()),
        ("rng.sample".to_owned(), rng_to_string(&snap.sample_rng)),
        ("rng.shuffle".to_owned(), rng_to_string(&snap.shuffle_rng)),
    ]);
    if let Some(run_config) = &checkpoint.run_config {
        metadata.insert("run_config".to_owned(), run_config.clone());
    }
    let sum = checksum(
        blobs.iter().map(|b| {
            (
                b.name.as_str(),
                b.dtype,
                b.shape.as_slice(),
                b.bytes.as_slice(),
            )
        }),
        &metadata,
    );
    metadata.insert("checksum".to_owned(), sum);
    metadata
}

/// Writes `checkpoint` to `path` atomically.
pub(crate) fn write(path: &Path, checkpoint: &Checkpoint) -> Result<(), CheckpointError> {
    let blobs = blobs_of(checkpoint);
    let metadata = metadata_of(checkpoint, &blobs);
    let views: Vec<(String, TensorView<'_>)> = blobs
        .iter()
        .map(|b| {
            let view = TensorView::new(b.dtype, b.shape.clone(), &b.bytes)
                .expect("sizes match by construction");
            (b.name.clone(), view)
        })
        .collect();
    let bytes = safetensors::tensor::serialize(views, Some(metadata)).map_err(|e| {
        CheckpointError::Corrupt {
            path: path.to_owned(),
            reason: format!("cannot encode: {e}"),
        }
    })?;
    pbrsc_files::write_atomic(path, &bytes).map_err(|source| CheckpointError::Io {
        path: path.to_owned(),
        source,
    })
}

/// A parsed checkpoint file with the context its errors need.
struct Reader<'a> {
    path: &'a Path,
    tensors: SafeTensors<'a>,
    metadata: HashMap<String, String>,
}

impl<'a> Reader<'a> {
    fn open(path: &'a Path, bytes: &'a [u8]) -> Result<Self, CheckpointError> {
        let corrupt = |reason: String| CheckpointError::Corrupt {
            path: path.to_owned(),
            reason,
        };
        let tensors = SafeTensors::deserialize(bytes)
            .map_err(|e| corrupt(format!("not a readable safetensors file ({e})")))?;
        let (_, header) = SafeTensors::read_metadata(bytes)
            .map_err(|e| corrupt(format!("unreadable header ({e})")))?;
        let metadata = header.metadata().clone().unwrap_or_default();
        let reader = Reader {
            path,
            tensors,
            metadata,
        };
        let format = reader.meta("format")?;
        if format != FORMAT {
            return Err(corrupt(format!(
                "format is `{format}`, not a pbrsc PPO checkpoint"
            )));
        }
        let version = reader.meta("version")?;
        let all = reader.tensors.tensors();
        let parts = all
            .iter()
            .map(|(name, view)| (name.as_str(), view.dtype(), view.shape(), view.data()));
        let (sum, covers) = match version {
            VERSION => (checksum(parts, &reader.metadata), "its contents"),
            VERSION_TENSORS_ONLY => (checksum_tensors_only(parts), "its tensors"),
            other => {
                return Err(corrupt(format!(
                    "format version {other}; this build reads versions \
                     {VERSION_TENSORS_ONLY} and {VERSION} (a newer pbrsc wrote it?)"
                )));
            }
        };
        if sum != reader.meta("checksum")? {
            return Err(corrupt(format!(
                "{covers} do not match their checksum (the file was damaged or edited)"
            )));
        }
        Ok(reader)
    }

    fn corrupt(&self, reason: String) -> CheckpointError {
        CheckpointError::Corrupt {
            path: self.path.to_owned(),
            reason,
        }
    }

    fn meta(&self, key: &str) -> Result<&str, CheckpointError> {
        self.metadata
            .get(key)
            .map(String::as_str)
            .ok_or_else(|| self.corrupt(format!("metadata `{key}` is missing")))
    }

    fn meta_parse<T: std::str::FromStr>(&self, key: &str) -> Result<T, CheckpointError> {
        let text = self.meta(key)?;
        text.parse()
            .map_err(|_| self.corrupt(format!("metadata `{key}` is not valid: `{text}`")))
    }

    fn tensor(
        &self,
        name: &str,
        dtype: Dtype,
        shape: &[usize],
    ) -> Result<&'a [u8], CheckpointError> {
        let view = self
            .tensors
            .tensor(name)
            .map_err(|_| self.corrupt(format!("tensor `{name}` is missing")))?;
        if view.dtype() != dtype || view.shape() != shape {
            return Err(self.corrupt(format!(
                "tensor `{name}` is {:?} {:?}, expected {dtype:?} {shape:?}",
                view.dtype(),
                view.shape()
            )));
        }
        Ok(view.data())
    }

    fn f32s(&self, name: &str, shape: &[usize], out: &mut [f32]) -> Result<(), CheckpointError> {
        let data = self.tensor(name, Dtype::F32, shape)?;
        for (o, c) in out.iter_mut().zip(data.chunks_exact(4)) {
            *o = f32::from_le_bytes(c.try_into().expect("chunks of 4"));
        }
        Ok(())
    }

    fn f64s(&self, name: &str, shape: &[usize]) -> Result<Vec<f64>, CheckpointError> {
        let data = self.tensor(name, Dtype::F64, shape)?;
        Ok(data
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("chunks of 8")))
            .collect())
    }

    fn u64s(&self, name: &str, shape: &[usize]) -> Result<Vec<u64>, CheckpointError> {
        let data = self.tensor(name, Dtype::U64, shape)?;
        Ok(data
            .chunks_exact(8)
            .map(|c| u64::from_le_bytes(c.try_into().expect("chunks of 8")))
            .collect())
    }

    fn rng(&self, key: &str) -> Result<ChaCha8Rng, CheckpointError> {
        rng_from_string(self.meta(key)?)
            .ok_or_else(|| self.corrupt(format!("metadata `{key}` is not an RNG state")))
    }

    fn config(&self) -> Result<PpoConfig, CheckpointError> {
        let config: PpoConfig = serde_json::from_str(self.meta("config")?)
            .map_err(|e| self.corrupt(format!("metadata `config` does not parse: {e}")))?;
        config
            .validate()
            .map_err(|e| self.corrupt(format!("metadata `config`: {e}")))?;
        Ok(config)
    }

    /// The model: shapes from the config, values from the tensors.
    fn model(&self, config: &PpoConfig) -> Result<ActorCritic, CheckpointError> {
        let obs_dim: usize = self.meta_parse("obs_dim")?;
        let action_dim: usize = self.meta_parse("action_dim")?;
        let mut model = ActorCritic::new(obs_dim, action_dim, config, 0);
        for t in model.tensors() {
            let range = t.range.clone();
            self.f32s(&t.name, &t.shape, &mut model.params[range])?;
        }
        Ok(model)
    }

    fn terms(&self) -> Result<Vec<TermInfo>, CheckpointError> {
        let bad = || self.corrupt("metadata `terms` is not a list of terms".into());
        let value: serde_json::Value =
            serde_json::from_str(self.meta("terms")?).map_err(|_| bad())?;
        let list = value.as_array().ok_or_else(bad)?;
        list.iter()
            .map(|t| {
                let name = t.get("name").and_then(|n| n.as_str()).ok_or_else(bad)?;
                let baseline = t
                    .get("baseline")
                    .and_then(|b| b.as_bool())
                    .ok_or_else(bad)?;
                Ok(TermInfo {
                    name: name.to_owned(),
                    baseline,
                })
            })
            .collect()
    }
}

/// A checkpoint's bytes: a regular file within the data limit (never a FIFO
/// or a device, never read past the limit).
fn read_bytes(path: &Path) -> Result<Vec<u8>, CheckpointError> {
    pbrsc_files::read_input(path, pbrsc_files::DATA_LIMIT, "a checkpoint").map_err(|e| {
        CheckpointError::Io {
            path: path.to_owned(),
            source: e.into(),
        }
    })
}

/// Reads only the model of the checkpoint at `path`.
pub(crate) fn read_model(path: &Path) -> Result<ActorCritic, CheckpointError> {
    let bytes = read_bytes(path)?;
    let reader = Reader::open(path, &bytes)?;
    let config = reader.config()?;
    reader.model(&config)
}

/// Reads the whole checkpoint at `path`.
pub(crate) fn read(path: &Path) -> Result<Checkpoint, CheckpointError> {
    let bytes = read_bytes(path)?;
    let r = Reader::open(path, &bytes)?;
    let config = r.config()?;
    let model = r.model(&config)?;
    let n_envs: usize = r.meta_parse("n_envs")?;
    let terms = r.terms()?;
    let mut adam = Adam::new(model.n_params());
    adam.step = r.meta_parse("adam_step")?;
    for t in model.tensors() {
        r.f32s(
            &format!("optimizer.exp_avg.{}", t.name),
            &t.shape,
            &mut adam.exp_avg[t.range.clone()],
        )?;
        r.f32s(
            &format!("optimizer.exp_avg_sq.{}", t.name),
            &t.shape,
            &mut adam.exp_avg_sq[t.range.clone()],
        )?;
    }
    let mut obs = vec![0.0; n_envs * model.obs_dim()];
    r.f32s("trainer.obs", &[n_envs, model.obs_dim()], &mut obs)?;
    let mut tracker = EpisodeTracker::new(n_envs, &terms);
    tracker.running_return = r.f64s("trainer.episode_return", &[n_envs])?;
    tracker.running_terms = r.f64s("trainer.episode_terms", &[terms.len(), n_envs])?;
    tracker.running_length = r.u64s("trainer.episode_length", &[n_envs])?;
    let env_view = r
        .tensors
        .tensor("env.state")
        .map_err(|_| r.corrupt("tensor `env.state` is missing".into()))?;
    let env_state = r
        .tensor(
            "env.state",
            Dtype::U8,
            &[env_view.shape().first().copied().unwrap_or(0)],
        )?
        .to_vec();
    let snapshot = Snapshot {
        model,
        adam,
        learning_rate: r.meta_parse("learning_rate")?,
        obs,
        tracker,
        sample_rng: r.rng("rng.sample")?,
        shuffle_rng: r.rng("rng.shuffle")?,
        iteration: r.meta_parse("iteration")?,
        total_env_steps: r.meta_parse("total_env_steps")?,
        env_state,
    };
    Ok(Checkpoint {
        config,
        seed: r.meta_parse("seed")?,
        spec_hash: r.meta("spec_hash")?.to_owned(),
        n_envs,
        terms,
        run_config: r.metadata.get("run_config").cloned(),
        snapshot,
    })
}

/// What identifies a checkpoint's run, read without its tensors' values
/// (the whole file is checked against its checksum all the same).
#[derive(Clone, Debug, PartialEq)]
pub struct CheckpointInfo {
    pub iteration: u64,
    /// Env steps done by then, all envs (with `iteration`, the training
    /// progress a curriculum follows).
    pub total_env_steps: u64,
    pub seed: u64,
    pub n_envs: usize,
    pub spec_hash: String,
    pub config: PpoConfig,
    /// The run's config as the run layer gave it (absent in version 1 files).
    pub run_config: Option<String>,
}

/// Reads and checks the checkpoint at `path`; returns what identifies its run.
pub fn read_info(path: &Path) -> Result<CheckpointInfo, CheckpointError> {
    let bytes = read_bytes(path)?;
    let r = Reader::open(path, &bytes)?;
    Ok(CheckpointInfo {
        iteration: r.meta_parse("iteration")?,
        total_env_steps: r.meta_parse("total_env_steps")?,
        seed: r.meta_parse("seed")?,
        n_envs: r.meta_parse("n_envs")?,
        spec_hash: r.meta("spec_hash")?.to_owned(),
        config: r.config()?,
        run_config: r.metadata.get("run_config").cloned(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngCore;

    #[test]
    fn rng_state_round_trips_mid_block() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        rng.set_stream(2);
        for _ in 0..37 {
            rng.next_u32();
        }
        let mut copy = rng_from_string(&rng_to_string(&rng)).expect("parses");
        let ahead: Vec<u64> = (0..50).map(|_| rng.next_u64()).collect();
        let again: Vec<u64> = (0..50).map(|_| copy.next_u64()).collect();
        assert_eq!(ahead, again);
        assert!(rng_from_string("zz/1/2").is_none());
    }

    #[test]
    fn checksum_sees_a_single_changed_word_of_data_or_metadata() {
        let data = vec![7u8; 64];
        let mut changed = data.clone();
        changed[17] ^= 1;
        let shape = [64usize];
        let meta = HashMap::from([("iteration".to_owned(), "2".to_owned())]);
        let sum =
            |d: &[u8], m: &HashMap<String, String>| checksum([("x", Dtype::U8, &shape[..], d)], m);
        assert_ne!(sum(&data, &meta), sum(&changed, &meta));
        let edited = HashMap::from([("iteration".to_owned(), "3".to_owned())]);
        assert_ne!(sum(&data, &meta), sum(&data, &edited));
        let mut with_sum = meta.clone();
        with_sum.insert("checksum".to_owned(), "anything".to_owned());
        assert_eq!(sum(&data, &meta), sum(&data, &with_sum));
        assert_ne!(
            checksum_tensors_only([("x", Dtype::U8, &shape[..], &data[..])]),
            checksum_tensors_only([("x", Dtype::U8, &shape[..], &changed[..])])
        );
    }
}
