//! Per-iteration metrics of a run: one CSV row and one JSON line per iteration.
//!
//! Both files are appended as the run goes (a crash loses at most the row
//! being written); on resume they are cut back, atomically, to the
//! checkpoint's iteration so that repeated iterations never appear twice.

use serde::{Deserialize, Serialize};
use std::fs::OpenOptions;
use std::io::Write;
use std::path::Path;

use super::{RunError, RunFolder};
use crate::fsutil;
use crate::train::IterationStats;

/// What a run log records of one iteration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MetricsRow {
    pub iteration: u64,
    /// Env steps since the run began, all envs.
    pub env_steps: u64,
    /// Wall time since the run began (across resumes).
    pub wall_seconds: f64,
    /// Episodes that ended during the iteration; the episode means below
    /// are over them, and empty when there were none.
    pub episodes: usize,
    /// Mean return of the baseline terms alone: the study's comparison measure.
    pub baseline_return: Option<f64>,
    pub total_return: Option<f64>,
    /// Mean episode length (s).
    pub episode_seconds: Option<f64>,
    pub failure_rate: Option<f64>,
    /// Every reward term's mean return per episode, in the spec's order.
    pub terms: Vec<(String, Option<f64>)>,
    pub env_steps_per_second: f64,
    pub rollout_seconds: f64,
    pub env_seconds: f64,
    pub learn_seconds: f64,
    pub surrogate_loss: f64,
    pub value_loss: f64,
    pub entropy: f64,
    pub kl: f64,
    pub learning_rate: f64,
    pub action_std: f64,
}

impl MetricsRow {
    pub fn new(
        stats: &IterationStats,
        term_names: &[String],
        wall_seconds: f64,
        control_dt: f64,
    ) -> MetricsRow {
        let episodes = stats.episodes.as_ref();
        MetricsRow {
            iteration: stats.iteration,
            env_steps: stats.total_env_steps,
            wall_seconds,
            episodes: episodes.map_or(0, |e| e.finished),
            baseline_return: episodes.map(|e| e.mean_baseline_return),
            total_return: episodes.map(|e| e.mean_return),
            episode_seconds: episodes.map(|e| e.mean_length * control_dt),
            failure_rate: episodes.map(|e| e.failure_rate),
            terms: term_names
                .iter()
                .enumerate()
                .map(|(t, name)| (name.clone(), episodes.map(|e| e.mean_term_returns[t])))
                .collect(),
            env_steps_per_second: stats.env_steps_per_second,
            rollout_seconds: stats.rollout_seconds,
            env_seconds: stats.env_seconds,
            learn_seconds: stats.learn_seconds,
            surrogate_loss: stats.surrogate_loss,
            value_loss: stats.value_loss,
            entropy: stats.entropy,
            kl: stats.kl,
            learning_rate: stats.learning_rate,
            action_std: stats.mean_action_std,
        }
    }

    /// The value of a term's column, by name.
    pub fn term(&self, name: &str) -> Option<f64> {
        self.terms
            .iter()
            .find(|(n, _)| n == name)
            .and_then(|(_, v)| *v)
    }

    fn csv_header(term_names: &[String]) -> String {
        let mut cols: Vec<String> = [
            "iteration",
            "env_steps",
            "wall_seconds",
            "episodes",
            "baseline_return",
            "total_return",
            "episode_seconds",
            "failure_rate",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        cols.extend(term_names.iter().map(|n| format!("term:{n}")));
        cols.extend(
            [
                "env_steps_per_second",
                "rollout_seconds",
                "env_seconds",
                "learn_seconds",
                "surrogate_loss",
                "value_loss",
                "entropy",
                "kl",
                "learning_rate",
                "action_std",
            ]
            .iter()
            .map(|s| s.to_string()),
        );
        cols.join(",")
    }

    fn csv_line(&self) -> String {
        let opt = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
        let mut cells = vec![
            self.iteration.to_string(),
            self.env_steps.to_string(),
            format!("{:.3}", self.wall_seconds),
            self.episodes.to_string(),
            opt(self.baseline_return),
            opt(self.total_return),
            opt(self.episode_seconds),
            opt(self.failure_rate),
        ];
        cells.extend(self.terms.iter().map(|(_, v)| opt(*v)));
        cells.extend(
            [
                self.env_steps_per_second,
                self.rollout_seconds,
                self.env_seconds,
                self.learn_seconds,
                self.surrogate_loss,
                self.value_loss,
                self.entropy,
                self.kl,
                self.learning_rate,
                self.action_std,
            ]
            .iter()
            .map(|v| v.to_string()),
        );
        cells.join(",")
    }
}

/// Reads a run's metrics (from `metrics.jsonl`).
pub fn read_metrics(folder: &RunFolder) -> Result<Vec<MetricsRow>, RunError> {
    let path = folder.metrics_jsonl();
    let text = match std::fs::read_to_string(&path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(RunError::io(format!("cannot read {}", path.display()), e)),
    };
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, line)| {
            serde_json::from_str(line).map_err(|source| RunError::Json {
                what: format!("{}:{}: not a metrics row", path.display(), i + 1),
                source,
            })
        })
        .collect()
}

/// Appends rows to a run's metrics files.
pub(crate) struct MetricsWriter {
    csv: std::path::PathBuf,
    jsonl: std::path::PathBuf,
    term_names: Vec<String>,
}

impl MetricsWriter {
    /// Starts the files of a new run (headers only), or, resuming, cuts them
    /// back to the rows up to `keep_through`.
    pub fn open(
        folder: &RunFolder,
        term_names: &[String],
        keep_through: Option<u64>,
    ) -> Result<Self, RunError> {
        let writer = MetricsWriter {
            csv: folder.metrics_csv(),
            jsonl: folder.metrics_jsonl(),
            term_names: term_names.to_vec(),
        };
        let rows = match keep_through {
            None => Vec::new(),
            Some(last) => read_metrics(folder)?
                .into_iter()
                .filter(|r| r.iteration <= last)
                .collect(),
        };
        writer.rewrite(&rows)?;
        Ok(writer)
    }

    fn rewrite(&self, rows: &[MetricsRow]) -> Result<(), RunError> {
        let mut csv = MetricsRow::csv_header(&self.term_names);
        csv.push('\n');
        let mut jsonl = String::new();
        for row in rows {
            csv.push_str(&row.csv_line());
            csv.push('\n');
            jsonl.push_str(&serde_json::to_string(row).expect("metrics serialise"));
            jsonl.push('\n');
        }
        write(&self.csv, csv.as_bytes())?;
        write(&self.jsonl, jsonl.as_bytes())
    }

    pub(crate) fn append(&self, row: &MetricsRow) -> Result<(), RunError> {
        append(&self.csv, &row.csv_line())?;
        append(
            &self.jsonl,
            &serde_json::to_string(row).expect("metrics serialise"),
        )
    }
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), RunError> {
    fsutil::write_atomic(path, bytes)
        .map_err(|e| RunError::io(format!("cannot write {}", path.display()), e))
}

fn append(path: &Path, line: &str) -> Result<(), RunError> {
    let mut file = OpenOptions::new()
        .append(true)
        .open(path)
        .map_err(|e| RunError::io(format!("cannot open {}", path.display()), e))?;
    writeln!(file, "{line}")
        .map_err(|e| RunError::io(format!("cannot write {}", path.display()), e))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A row whose returns a float parser that is not correctly rounded
    /// (serde_json's default) reads back one ulp off.
    fn row(iteration: u64) -> MetricsRow {
        MetricsRow {
            iteration,
            env_steps: 96 * iteration,
            wall_seconds: 0.1 * iteration as f64,
            episodes: 2,
            baseline_return: Some(1.180_902_470_648_288_7),
            total_return: Some(-0.1 / 3.0),
            episode_seconds: Some(0.15),
            failure_rate: Some(0.5),
            terms: vec![
                ("height".into(), Some(1.180_902_470_648_288_7)),
                ("lin_vel".into(), None),
            ],
            env_steps_per_second: 1e3 / 7.0,
            rollout_seconds: 0.3,
            env_seconds: 0.2,
            learn_seconds: 0.1,
            surrogate_loss: -0.01,
            value_loss: 2.0 / 3.0,
            entropy: 14.189_385_332_046_726,
            kl: 0.253_072_974_904_744,
            learning_rate: 1e-5 * 1.5,
            action_std: 1.0 - 1e-3,
        }
    }

    #[test]
    fn metrics_read_back_bit_for_bit_and_keep_their_bits_through_a_resume() {
        let root = std::env::temp_dir().join(format!("pbrsc-metrics-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let folder = RunFolder::create(&root).unwrap();
        let names = ["height".to_string(), "lin_vel".to_string()];
        let writer = MetricsWriter::open(&folder, &names, None).unwrap();
        for i in 1..=3 {
            writer.append(&row(i)).unwrap();
        }
        assert_eq!(read_metrics(&folder).unwrap(), [row(1), row(2), row(3)]);
        // A resume from iteration 2 rewrites the rows it keeps from what it read.
        MetricsWriter::open(&folder, &names, Some(2)).unwrap();
        assert_eq!(read_metrics(&folder).unwrap(), [row(1), row(2)]);
        std::fs::remove_dir_all(&root).unwrap();
    }
}
