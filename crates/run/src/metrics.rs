//! Per-iteration metrics of a run: one CSV row and one JSON line per iteration.
//!
//! Both files are appended as the run goes (a crash tears at most the row
//! being written, the last); a checkpoint commits the rows before it (they
//! are synced first). On resume both are rewritten, atomically, from
//! `metrics.jsonl`'s rows up to the checkpoint's iteration, so that no
//! iteration appears twice or goes missing.

use serde::{Deserialize, Serialize};
use std::fs::OpenOptions;
use std::io::Write;
use std::path::Path;

use super::{RunError, RunFolder};
use pbrsc_ppo::IterationStats;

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
    /// Every reward term's per-step reward over all the iteration's env
    /// steps, in the spec's order (empty in rows written before pbrsc
    /// logged it).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub step_terms: Vec<StepTerm>,
    /// The weight of every term a curriculum moves, as applied in the
    /// iteration (empty when the spec has no curriculum).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub weights: Vec<(String, f64)>,
    /// The value of every constant a curriculum moves, as the iteration
    /// used it (empty when the spec schedules none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub constants: Vec<(String, f64)>,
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

/// One term's per-step reward over an iteration: its mean and standard deviation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepTerm {
    pub term: String,
    pub mean: f64,
    pub std: f64,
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
            step_terms: term_names
                .iter()
                .zip(&stats.step_terms)
                .map(|(name, m)| StepTerm {
                    term: name.clone(),
                    mean: m.mean,
                    std: m.std,
                })
                .collect(),
            weights: stats
                .weights
                .iter()
                .map(|&(t, w)| (term_names[t].clone(), w))
                .collect(),
            constants: stats.constants.clone(),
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

    fn csv_header(term_names: &[String], scheduled: &Scheduled) -> String {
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
        for n in term_names {
            cols.extend([format!("step_mean:{n}"), format!("step_std:{n}")]);
        }
        cols.extend(scheduled.weights.iter().map(|n| format!("weight:{n}")));
        cols.extend(scheduled.constants.iter().map(|n| format!("constant:{n}")));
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
        for t in 0..self.terms.len() {
            let step = self.step_terms.get(t);
            cells.push(opt(step.map(|s| s.mean)));
            cells.push(opt(step.map(|s| s.std)));
        }
        cells.extend(self.weights.iter().map(|(_, w)| w.to_string()));
        cells.extend(self.constants.iter().map(|(_, v)| v.to_string()));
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

/// A run's `metrics.jsonl` as read: its rows, and what was wrong with its end.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MetricsLog {
    /// Whether the file exists at all.
    pub present: bool,
    /// Its rows, iterations strictly increasing.
    pub rows: Vec<MetricsRow>,
    /// The line number of a last line that does not parse (a write cut
    /// short by a crash, or one in progress), left out of `rows`.
    pub torn_line: Option<usize>,
}

impl MetricsLog {
    /// Iterations missing between 1 and the last row, as ranges (`4-6`).
    pub fn gaps(&self) -> Vec<String> {
        let mut gaps = Vec::new();
        let mut next = 1;
        for row in &self.rows {
            if row.iteration > next {
                gaps.push(match row.iteration - 1 {
                    last if last == next => next.to_string(),
                    last => format!("{next}-{last}"),
                });
            }
            next = row.iteration + 1;
        }
        gaps
    }
}

/// Reads a run's metrics (from `metrics.jsonl`), a torn last line left out.
pub fn read_metrics(folder: &RunFolder) -> Result<Vec<MetricsRow>, RunError> {
    Ok(read_metrics_log(folder)?.rows)
}

/// Reads a run's `metrics.jsonl`. A last line that does not parse is
/// reported, not an error (a crash mid-write leaves one); any other bad line,
/// and an iteration out of order or repeated, is an error naming file and line.
pub fn read_metrics_log(folder: &RunFolder) -> Result<MetricsLog, RunError> {
    let path = folder.metrics_jsonl();
    let text = match pbrsc_files::read_input(&path, pbrsc_files::LOG_LIMIT, "a metrics log") {
        Ok(bytes) => String::from_utf8_lossy(&bytes).into_owned(),
        Err(pbrsc_files::FileError::Io(e)) if e.kind() == std::io::ErrorKind::NotFound => {
            return Ok(MetricsLog::default());
        }
        Err(e) => {
            return Err(RunError::io(
                format!("cannot read {}", path.display()),
                e.into(),
            ));
        }
    };
    let lines: Vec<(usize, &str)> = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| (i + 1, l))
        .collect();
    let mut log = MetricsLog {
        present: true,
        ..MetricsLog::default()
    };
    let mut lines_of: Vec<usize> = Vec::new();
    for (k, &(number, line)) in lines.iter().enumerate() {
        let row: MetricsRow = match serde_json::from_str(line) {
            Ok(row) => row,
            Err(_) if k + 1 == lines.len() => {
                log.torn_line = Some(number);
                break;
            }
            Err(source) => {
                return Err(RunError::Json {
                    what: format!(
                        "{}:{number}: not a metrics row, and not the last line (a torn last line is \
                         dropped; this one is damaged or edited)",
                        path.display()
                    ),
                    source,
                });
            }
        };
        if let Some(last) = log.rows.last()
            && row.iteration <= last.iteration
        {
            let earlier = log.rows.iter().position(|r| r.iteration == row.iteration);
            let what = match earlier {
                Some(at) => format!(
                    "iteration {} again (also line {}): two processes wrote this run at once",
                    row.iteration, lines_of[at]
                ),
                None => format!(
                    "iteration {} after iteration {}: rows out of order",
                    row.iteration, last.iteration
                ),
            };
            return Err(RunError::Metrics {
                path: path.to_path_buf(),
                line: Some(number),
                what: format!("{what}; remove the rows that do not belong"),
            });
        }
        lines_of.push(number);
        log.rows.push(row);
    }
    Ok(log)
}

/// Appends rows to a run's metrics files.
pub(crate) struct MetricsWriter {
    csv: std::path::PathBuf,
    jsonl: std::path::PathBuf,
    term_names: Vec<String>,
    scheduled: Scheduled,
}

/// What a curriculum moves, by name: a `weight:` column for each term, a
/// `constant:` column for each constant.
#[derive(Clone, Debug, Default)]
pub(crate) struct Scheduled {
    pub weights: Vec<String>,
    pub constants: Vec<String>,
}

/// The rows a resume keeps, and what it drops, in words.
#[derive(Debug)]
pub(crate) struct KeptMetrics {
    pub rows: Vec<MetricsRow>,
    pub notices: Vec<String>,
}

impl MetricsWriter {
    pub fn new(folder: &RunFolder, term_names: &[String], scheduled: Scheduled) -> Self {
        MetricsWriter {
            csv: folder.metrics_csv(),
            jsonl: folder.metrics_jsonl(),
            term_names: term_names.to_vec(),
            scheduled,
        }
    }

    /// The rows a resume from iteration `through` keeps: exactly iterations
    /// 1 to `through` (rows after it were never committed: a checkpoint
    /// commits them). Reads only; the caller rewrites the files with
    /// [`MetricsWriter::rewrite`] once the resume is sure to go ahead.
    pub fn keep_through(folder: &RunFolder, through: u64) -> Result<KeptMetrics, RunError> {
        let path = folder.metrics_jsonl();
        let log = read_metrics_log(folder)?;
        if !log.present && through > 0 {
            return Err(RunError::MetricsMissing {
                path: path.to_path_buf(),
                through,
            });
        }
        let mut notices = Vec::new();
        let (rows, after): (Vec<MetricsRow>, Vec<MetricsRow>) =
            log.rows.into_iter().partition(|r| r.iteration <= through);
        let missing = !rows.iter().map(|r| r.iteration).eq(1..=through);
        if missing {
            let have = rows.last().map_or(0, |r| r.iteration);
            let gaps = MetricsLog {
                rows: rows.clone(),
                ..MetricsLog::default()
            }
            .gaps();
            let lost = if have < through {
                format!("{}-{through}", have + 1)
            } else {
                String::new()
            };
            let all: Vec<String> = gaps
                .into_iter()
                .chain([lost])
                .filter(|g| !g.is_empty())
                .collect();
            return Err(RunError::MetricsGap {
                path: path.to_path_buf(),
                missing: all.join(", "),
                through,
            });
        }
        if let (Some(first), Some(last)) = (after.first(), after.last()) {
            let which = match (first.iteration, last.iteration) {
                (a, b) if a == b => format!("iteration {a}"),
                (a, b) => format!("iterations {a}-{b}"),
            };
            notices.push(format!(
                "dropped the metrics of {which} (after the checkpoint; trained again)"
            ));
        }
        if let Some(line) = log.torn_line {
            notices.push(format!(
                "dropped a torn last line of {} (line {line}, a write cut short)",
                path.display()
            ));
        }
        Ok(KeptMetrics { rows, notices })
    }

    /// Writes both files afresh (atomically), holding `rows`. A resume calls
    /// this with the rows up to its checkpoint: any other per-iteration file
    /// written beside these (an events log for TensorBoard) must be cut back
    /// to the same rows here, or a resumed run would show iterations twice.
    pub fn rewrite(&self, rows: &[MetricsRow]) -> Result<(), RunError> {
        let mut csv = MetricsRow::csv_header(&self.term_names, &self.scheduled);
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

    /// Makes the appended rows durable: called before a checkpoint, which
    /// commits them, so that no power loss keeps a checkpoint and loses its rows.
    pub(crate) fn sync(&self) -> Result<(), RunError> {
        for path in [&self.csv, &self.jsonl] {
            std::fs::File::open(path)
                .and_then(|f| f.sync_all())
                .map_err(|e| RunError::io(format!("cannot sync {}", path.display()), e))?;
        }
        Ok(())
    }
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), RunError> {
    pbrsc_files::write_atomic(path, bytes)
        .map_err(|e| RunError::io(format!("cannot write {}", path.display()), e))
}

/// One `write` per line, so that a crash leaves at most one torn line, the last.
fn append(path: &Path, line: &str) -> Result<(), RunError> {
    let fail = |e| RunError::io(format!("cannot write {}", path.display()), e);
    let mut file = OpenOptions::new()
        .append(true)
        .open(path)
        .map_err(|e| RunError::io(format!("cannot open {}", path.display()), e))?;
    let text = format!("{line}\n");
    let name = path
        .file_name()
        .map_or(String::new(), |n| n.to_string_lossy().into_owned());
    let hook = format!("mid-append:{name}");
    if pbrsc_files::test_hook_pause(&hook).is_some() {
        let half = text.len() / 2;
        file.write_all(&text.as_bytes()[..half]).map_err(fail)?;
        pbrsc_files::test_hook(&hook);
    }
    file.write_all(text.as_bytes()).map_err(fail)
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
            step_terms: vec![
                StepTerm {
                    term: "height".into(),
                    mean: 0.1 / 3.0,
                    std: 0.0,
                },
                StepTerm {
                    term: "lin_vel".into(),
                    mean: -2.0 / 3.0,
                    std: 1.180_902_470_648_288_7,
                },
            ],
            weights: vec![("lin_vel".into(), -0.1 / 3.0)],
            constants: vec![("clearance".into(), 0.08 * 0.3)],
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
        let (folder, _lock) = RunFolder::create(&root).unwrap();
        let names = ["height".to_string(), "lin_vel".to_string()];
        let scheduled = Scheduled {
            weights: vec!["lin_vel".to_string()],
            constants: vec!["clearance".to_string()],
        };
        let writer = MetricsWriter::new(&folder, &names, scheduled);
        writer.rewrite(&[]).unwrap();
        for i in 1..=3 {
            writer.append(&row(i)).unwrap();
        }
        assert_eq!(read_metrics(&folder).unwrap(), [row(1), row(2), row(3)]);
        // A resume from iteration 2 rewrites the rows it keeps from what it read.
        let kept = MetricsWriter::keep_through(&folder, 2).unwrap();
        assert_eq!(kept.notices.len(), 1, "{:?}", kept.notices);
        writer.rewrite(&kept.rows).unwrap();
        assert_eq!(read_metrics(&folder).unwrap(), [row(1), row(2)]);
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn a_torn_last_line_is_dropped_and_a_torn_middle_line_is_an_error() {
        let root = std::env::temp_dir().join(format!("pbrsc-torn-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let (folder, _lock) = RunFolder::create(&root).unwrap();
        let line = |i| serde_json::to_string(&row(i)).unwrap();
        let torn = &line(3)[..40];
        std::fs::write(
            folder.metrics_jsonl(),
            format!("{}\n{}\n{torn}", line(1), line(2)),
        )
        .unwrap();
        let log = read_metrics_log(&folder).unwrap();
        assert_eq!((log.rows.len(), log.torn_line), (2, Some(3)));
        let kept = MetricsWriter::keep_through(&folder, 2).unwrap();
        assert!(kept.notices[0].contains("line 3"), "{:?}", kept.notices);
        assert!(
            MetricsWriter::keep_through(&folder, 3)
                .unwrap_err()
                .to_string()
                .contains("3-3")
        );
        std::fs::write(
            folder.metrics_jsonl(),
            format!("{}\n{torn}\n{}\n", line(1), line(2)),
        )
        .unwrap();
        let err = read_metrics_log(&folder).unwrap_err().to_string();
        assert!(err.contains("metrics.jsonl:2"), "{err}");
        std::fs::write(
            folder.metrics_jsonl(),
            format!("{}\n{}\n{}\n", line(1), line(2), line(2)),
        )
        .unwrap();
        let err = read_metrics_log(&folder).unwrap_err().to_string();
        assert!(err.contains(":3: iteration 2 again (also line 2)"), "{err}");
        std::fs::write(
            folder.metrics_jsonl(),
            format!("{}\n{}\n", line(1), line(4)),
        )
        .unwrap();
        assert_eq!(read_metrics_log(&folder).unwrap().gaps(), ["2-3"]);
        std::fs::remove_file(folder.metrics_jsonl()).unwrap();
        assert!(
            MetricsWriter::keep_through(&folder, 2)
                .unwrap_err()
                .to_string()
                .contains("missing")
        );
        assert!(
            MetricsWriter::keep_through(&folder, 0)
                .unwrap()
                .rows
                .is_empty()
        );
        std::fs::remove_dir_all(&root).unwrap();
    }
}
