//! TensorBoard event files: every figure of a run's metrics as a scalar, so
//! that `tensorboard --logdir runs` shows runs side by side.
//!
//! One file per run folder, [`EVENTS_FILE`], beside `metrics.csv`. It is a
//! sequence of records (`u64` length, masked CRC32C of the length, an
//! `Event` protobuf, masked CRC32C of it; TFRecord framing), the first
//! holding the file version, then one `Event` per iteration (step = the
//! iteration) whose summary has a value per metric, tagged as rsl_rl tags
//! them ([`scalars`]). An event's wall time is the run's start plus the
//! row's `wall_seconds`, so the file is a function of the metrics rows alone:
//! a resume rewrites it (atomically) from the rows `metrics.jsonl` keeps and
//! then appends, and it never holds a step twice.

use std::fs::OpenOptions;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

use prost::Message;

use super::{MetricsRow, RunError, RunFolder};

/// The event file's name in a run folder (TensorBoard reads any file whose
/// name contains `tfevents`).
pub const EVENTS_FILE: &str = "events.out.tfevents.pbrsc";

/// The version string TensorBoard expects in a file's first event.
const FILE_VERSION: &str = "brain.Event:2";

/// `tensorflow.Event`, the fields pbrsc writes.
#[derive(Clone, PartialEq, prost::Message)]
struct Event {
    #[prost(double, tag = "1")]
    wall_time: f64,
    #[prost(int64, tag = "2")]
    step: i64,
    #[prost(string, optional, tag = "3")]
    file_version: Option<String>,
    #[prost(message, optional, tag = "5")]
    summary: Option<Summary>,
}

/// `tensorflow.Summary`.
#[derive(Clone, PartialEq, prost::Message)]
struct Summary {
    #[prost(message, repeated, tag = "1")]
    value: Vec<SummaryValue>,
}

/// `tensorflow.Summary.Value` with a `simple_value` (a float scalar).
#[derive(Clone, PartialEq, prost::Message)]
struct SummaryValue {
    #[prost(string, tag = "1")]
    tag: String,
    #[prost(float, optional, tag = "2")]
    simple_value: Option<f32>,
}

/// Every figure of a row that has a value, as (tag, value), grouped as
/// rsl_rl groups them (`Loss/`, `Train/`, `Episode/rew_<term>`, `Perf/`,
/// `Policy/`), and each term's per-step reward (`Step/rew_<term>_mean` and
/// `_std`). Figures without a value (no episode ended) are left out.
pub fn scalars(row: &MetricsRow) -> Vec<(String, f64)> {
    let mut out: Vec<(String, f64)> = Vec::new();
    let mut put = |tag: &str, value: Option<f64>| {
        if let Some(v) = value {
            out.push((tag.to_owned(), v));
        }
    };
    put("Loss/value_function", Some(row.value_loss));
    put("Loss/surrogate", Some(row.surrogate_loss));
    put("Loss/entropy", Some(row.entropy));
    put("Loss/kl", Some(row.kl));
    put("Loss/learning_rate", Some(row.learning_rate));
    put("Policy/mean_noise_std", Some(row.action_std));
    put("Train/mean_reward", row.total_return);
    put("Train/mean_baseline_reward", row.baseline_return);
    put("Train/mean_episode_seconds", row.episode_seconds);
    put("Train/failure_rate", row.failure_rate);
    put("Train/episodes", Some(row.episodes as f64));
    put("Train/env_steps", Some(row.env_steps as f64));
    put("Perf/total_fps", Some(row.env_steps_per_second));
    put("Perf/collection_time", Some(row.rollout_seconds));
    put("Perf/env_time", Some(row.env_seconds));
    put("Perf/learning_time", Some(row.learn_seconds));
    put("Perf/wall_seconds", Some(row.wall_seconds));
    for (name, value) in &row.terms {
        put(&format!("Episode/rew_{name}"), *value);
    }
    for step in &row.step_terms {
        put(&format!("Step/rew_{}_mean", step.term), Some(step.mean));
        put(&format!("Step/rew_{}_std", step.term), Some(step.std));
    }
    for (name, weight) in &row.weights {
        put(&format!("Curriculum/weight_{name}"), Some(*weight));
    }
    for (name, value) in &row.constants {
        put(&format!("Curriculum/constant_{name}"), Some(*value));
    }
    out
}

/// TFRecord's checksum: CRC32C, rotated and offset so that a CRC of data
/// holding CRCs stays well distributed.
fn masked_crc(bytes: &[u8]) -> u32 {
    let crc = crc32c::crc32c(bytes);
    crc.rotate_right(15).wrapping_add(0xa282_ead8)
}

fn record(event: &Event) -> Vec<u8> {
    let data = event.encode_to_vec();
    let len = (data.len() as u64).to_le_bytes();
    let mut out = Vec::with_capacity(data.len() + 16);
    out.extend_from_slice(&len);
    out.extend_from_slice(&masked_crc(&len).to_le_bytes());
    out.extend_from_slice(&data);
    out.extend_from_slice(&masked_crc(&data).to_le_bytes());
    out
}

fn row_event(run_start: f64, row: &MetricsRow) -> Event {
    Event {
        wall_time: run_start + row.wall_seconds,
        step: row.iteration as i64,
        file_version: None,
        summary: Some(Summary {
            value: scalars(row)
                .into_iter()
                .map(|(tag, v)| SummaryValue {
                    tag,
                    simple_value: Some(v as f32),
                })
                .collect(),
        }),
    }
}

/// The first event of an events file, if it is whole and checks out.
fn first_event(path: &Path) -> Option<Event> {
    let mut file = std::fs::File::open(path).ok()?;
    let mut head = [0u8; 12];
    file.read_exact(&mut head).ok()?;
    let (len, crc) = head.split_at(8);
    if masked_crc(len).to_le_bytes() != crc {
        return None;
    }
    let len = u64::from_le_bytes(len.try_into().ok()?);
    // The first event is the file version: a few dozen bytes.
    if len > 4096 {
        return None;
    }
    let mut data = vec![0u8; len as usize + 4];
    file.read_exact(&mut data).ok()?;
    let (data, crc) = data.split_at(len as usize);
    if masked_crc(data).to_le_bytes() != crc {
        return None;
    }
    Event::decode(data).ok()
}

fn unix_now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// Appends a run's iterations to its events file.
pub(crate) struct EventsWriter {
    path: PathBuf,
    /// Unix time at which the run's `wall_seconds` was 0.
    run_start: f64,
}

impl EventsWriter {
    /// Writes the events file anew from `rows` (the metrics a new or resumed
    /// run keeps), keeping the run's start time when an earlier file has it.
    pub fn open(folder: &RunFolder, rows: &[MetricsRow]) -> Result<Self, RunError> {
        let path = folder.root().join(EVENTS_FILE);
        let run_start = match first_event(&path) {
            Some(event) if event.file_version.is_some() => event.wall_time,
            // A run from before event files, or a damaged file: the start
            // as the kept rows imply it.
            _ => unix_now() - rows.last().map_or(0.0, |r| r.wall_seconds),
        };
        let version = Event {
            wall_time: run_start,
            step: 0,
            file_version: Some(FILE_VERSION.to_owned()),
            summary: None,
        };
        let mut bytes = record(&version);
        for row in rows {
            bytes.extend_from_slice(&record(&row_event(run_start, row)));
        }
        pbrsc_files::write_atomic(&path, &bytes)
            .map_err(|e| RunError::io(format!("cannot write {}", path.display()), e))?;
        Ok(EventsWriter { path, run_start })
    }

    /// Appends one iteration's event.
    pub fn append(&self, row: &MetricsRow) -> Result<(), RunError> {
        let mut file = OpenOptions::new()
            .append(true)
            .open(&self.path)
            .map_err(|e| RunError::io(format!("cannot open {}", self.path.display()), e))?;
        file.write_all(&record(&row_event(self.run_start, row)))
            .map_err(|e| RunError::io(format!("cannot write {}", self.path.display()), e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masked_crc_of_known_data() {
        // CRC32C("123456789") is 0xe3069283, the check value of the Castagnoli polynomial.
        assert_eq!(crc32c::crc32c(b"123456789"), 0xe306_9283);
        assert_eq!(
            masked_crc(b"123456789"),
            0xe306_9283u32.rotate_right(15).wrapping_add(0xa282_ead8)
        );
    }

    #[test]
    fn a_rewritten_file_keeps_its_start_and_reads_back() {
        let root = std::env::temp_dir().join(format!("pbrsc-events-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let (folder, _lock) = RunFolder::create(&root).unwrap();
        let first = EventsWriter::open(&folder, &[]).unwrap();
        let event = first_event(&root.join(EVENTS_FILE)).expect("a version event");
        assert_eq!(event.file_version.as_deref(), Some(FILE_VERSION));
        assert_eq!(event.wall_time, first.run_start);
        let again = EventsWriter::open(&folder, &[]).unwrap();
        assert_eq!(again.run_start, first.run_start);
        std::fs::remove_dir_all(&root).unwrap();
    }
}
