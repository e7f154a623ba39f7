//! A run's record: everything the report reads from a run (its curves, its
//! policies played back, its weights and commits), kept in
//! `OUT/records/<run>.json.gz` so that a study can be reported, and continued
//! with more seeds, where the run folder is not (run folders hold
//! checkpoints of megabytes each; a record is a few hundred kilobytes).
//!
//! A record is written whenever a run is collected from its folder: for a
//! report, as soon as its job finishes on the local backend, and for every
//! finished run when a study made with `--no-report` ends. It is read for a
//! planned run that has no folder. It is only taken for the run the
//! study plans: the same name, program, settings (but the thread count),
//! iteration count and probe settings; anything else is refused with the
//! difference named, never reported as if it were the planned run.
//!
//! # The format
//!
//! A record is one JSON object, gzip-compressed (`zcat` shows it):
//!
//! ```text
//!  {"format": 2, "fingerprint": "...", "config": {...}, "target": 2000,
//!   "probe": {...}, "data": {"name": ..., "rows": COLUMNS, "policy": {...},
//!   "shaping": [{"term": "height", "values": [0.955, ...]}], "limits": [...], ...}}
//!  COLUMNS: {"iteration": [1, 2, ...], "env_steps": [...], "wall_seconds": [...],
//!            "baseline_return": [...], "failure_rate": [...], "episode_seconds": [...],
//!            "shaping": [{"term": "height", "mean": [...], "std": [...]}]}
//! ```
//!
//! The metrics are columns, one array per field with an element per
//! iteration (`null` where a row has no value: an iteration that ended no
//! episode, a term the row did not log), not an array of objects that names
//! every field in every row; every number is written in the shortest form
//! that reads back to the same bits (serde_json's, with `float_roundtrip`),
//! so a record read back holds exactly what was written. Columns alone
//! halve a record; gzip takes the rest down by two thirds more, since the
//! per-iteration numbers at full precision and the per-step shaping values
//! leave nothing shorter to write as text (the committed records: 39.6 MB
//! as rows, 21.7 MB as columns, 6.9 MB as gzipped columns).
//!
//! Format 1, `<run>.json`, plain JSON with the metrics as an array of row
//! objects (`{"iteration": 1, "env_steps": ..., "shaping": [{"term", "mean",
//! "std"}]}`), is what pbrsc wrote before; it is still read, and
//! [`compact_records`] turns a folder of them into format 2. A file is read
//! as gzip when it starts with gzip's magic bytes, whatever its name. Git
//! shows a record's diff as text given `git config diff.gzip.textconv
//! "gzip -dc"` (`docs/study/.gitattributes` names the committed ones).

use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::analyse::data::{CurveRow, LimitProbe, ProbeSettings, RunData, ShapingValues};
use crate::orchestrate::plan::PlannedRun;
use crate::{RecordMismatch, StudyError};
use pbrsc_run::{PlaySummary, RunConfig, StepTerm};

/// The version of the record format written; 1 and 2 are read.
const FORMAT: u32 = 2;
/// The first version, rows as objects (read only).
const FORMAT_ROWS: u32 = 1;

/// The file a record is written to: `OUT/records/<run>.json.gz`.
pub(crate) fn record_path(records: &Path, run: &PlannedRun) -> PathBuf {
    records.join(format!("{}.json.gz", run.name))
}

/// A format 1 record's file, `OUT/records/<run>.json`.
fn old_record_path(records: &Path, run: &PlannedRun) -> PathBuf {
    records.join(format!("{}.json", run.name))
}

/// The record file of `run`, in either form (the current one first), if it has one.
pub(crate) fn existing_record(records: &Path, run: &PlannedRun) -> Option<PathBuf> {
    [record_path(records, run), old_record_path(records, run)]
        .into_iter()
        .find(|p| p.is_file())
}

/// What the file of a record of either format says of itself.
#[derive(Deserialize)]
struct Version {
    format: u32,
}

/// A record: the run's identity, then its data with the metrics as `R`
/// (rows in format 1, [`Columns`] in format 2).
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Record<D> {
    format: u32,
    /// `Program::fingerprint` of the program the run trained on.
    fingerprint: String,
    /// The run's resolved settings.
    config: RunConfig,
    /// The study's iteration count the run was collected at.
    target: u64,
    probe: ProbeSettings,
    data: D,
}

/// [`RunData`] as format 2 keeps it: the same fields, the metrics as columns.
#[derive(Debug, Serialize, Deserialize)]
struct CompactData {
    name: String,
    group: String,
    seed: u64,
    rows: Columns,
    final_baseline: Option<f64>,
    policy_iteration: u64,
    policy: PlaySummary,
    shaping_iteration: u64,
    shaping: Vec<ShapingValues>,
    weights: Vec<(String, f64)>,
    limits: Vec<LimitProbe>,
    commits: Vec<String>,
}

/// The metrics rows as one array per field.
#[derive(Debug, Default, PartialEq, Serialize, Deserialize)]
pub(crate) struct Columns {
    iteration: Vec<u64>,
    env_steps: Vec<u64>,
    wall_seconds: Vec<f64>,
    baseline_return: Vec<Option<f64>>,
    failure_rate: Vec<Option<f64>>,
    episode_seconds: Vec<Option<f64>>,
    /// Each shaping term the rows logged, in their order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    shaping: Vec<TermColumns>,
}

/// One shaping term's per-step reward per row: `None` where the row did not log it.
#[derive(Debug, Default, PartialEq, Serialize, Deserialize)]
struct TermColumns {
    term: String,
    mean: Vec<Option<f64>>,
    std: Vec<Option<f64>>,
}

impl Columns {
    /// `rows` as columns, if the columns give them back exactly (every row
    /// names its terms in one order, and no logged value is one JSON cannot
    /// hold).
    pub(crate) fn of(rows: &[CurveRow]) -> Option<Columns> {
        let mut terms: Vec<String> = Vec::new();
        for step in rows.iter().flat_map(|r| &r.shaping) {
            if !terms.contains(&step.term) {
                terms.push(step.term.clone());
            }
        }
        let column = |f: fn(&StepTerm) -> f64, term: &str| {
            rows.iter().map(|r| r.step(term).map(f)).collect::<Vec<_>>()
        };
        let columns = Columns {
            iteration: rows.iter().map(|r| r.iteration).collect(),
            env_steps: rows.iter().map(|r| r.env_steps).collect(),
            wall_seconds: rows.iter().map(|r| r.wall_seconds).collect(),
            baseline_return: rows.iter().map(|r| r.baseline_return).collect(),
            failure_rate: rows.iter().map(|r| r.failure_rate).collect(),
            episode_seconds: rows.iter().map(|r| r.episode_seconds).collect(),
            shaping: terms
                .iter()
                .map(|term| TermColumns {
                    term: term.clone(),
                    mean: column(|s| s.mean, term),
                    std: column(|s| s.std, term),
                })
                .collect(),
        };
        let back = columns.rows().ok()?;
        same_json(back.as_slice(), rows).then_some(columns)
    }

    /// The rows back; an error names a column of another length.
    pub(crate) fn rows(&self) -> Result<Vec<CurveRow>, String> {
        let n = self.iteration.len();
        let lengths = [
            ("env_steps", self.env_steps.len()),
            ("wall_seconds", self.wall_seconds.len()),
            ("baseline_return", self.baseline_return.len()),
            ("failure_rate", self.failure_rate.len()),
            ("episode_seconds", self.episode_seconds.len()),
        ];
        let terms = self.shaping.iter().flat_map(|t| {
            [
                (t.term.as_str(), t.mean.len()),
                (t.term.as_str(), t.std.len()),
            ]
        });
        if let Some((column, len)) = lengths.into_iter().chain(terms).find(|c| c.1 != n) {
            return Err(format!(
                "its column `{column}` has {len} values for {n} iterations"
            ));
        }
        Ok((0..n)
            .map(|i| CurveRow {
                iteration: self.iteration[i],
                env_steps: self.env_steps[i],
                wall_seconds: self.wall_seconds[i],
                baseline_return: self.baseline_return[i],
                failure_rate: self.failure_rate[i],
                episode_seconds: self.episode_seconds[i],
                shaping: self
                    .shaping
                    .iter()
                    .filter_map(|t| {
                        Some(StepTerm {
                            term: t.term.clone(),
                            mean: t.mean[i]?,
                            std: t.std[i]?,
                        })
                    })
                    .collect(),
            })
            .collect())
    }
}

/// Whether `a` and `b` write the same JSON: for numbers, the same bits
/// (the shortest round-trip form names one number), but that JSON writes
/// every non-finite number as `null`.
pub(crate) fn same_json<T: Serialize + ?Sized>(a: &T, b: &T) -> bool {
    serde_json::to_string(a).ok() == serde_json::to_string(b).ok()
}

impl CompactData {
    /// `None` when the rows cannot be columns (written as rows then).
    fn of(data: &RunData) -> Option<CompactData> {
        Some(CompactData {
            name: data.name.clone(),
            group: data.group.clone(),
            seed: data.seed,
            rows: Columns::of(&data.rows)?,
            final_baseline: data.final_baseline,
            policy_iteration: data.policy_iteration,
            policy: data.policy.clone(),
            shaping_iteration: data.shaping_iteration,
            shaping: data.shaping.clone(),
            weights: data.weights.clone(),
            limits: data.limits.clone(),
            commits: data.commits.clone(),
        })
    }

    fn into_data(self) -> Result<RunData, String> {
        Ok(RunData {
            rows: self.rows.rows()?,
            name: self.name,
            group: self.group,
            seed: self.seed,
            folder: PathBuf::new(),
            record: None,
            final_baseline: self.final_baseline,
            policy_iteration: self.policy_iteration,
            policy: self.policy,
            shaping_iteration: self.shaping_iteration,
            shaping: self.shaping,
            weights: self.weights,
            limits: self.limits,
            commits: self.commits,
        })
    }
}

/// A record as read, of either format: the rows are rows again.
type Recorded = Record<RunData>;

/// The bytes of `record` in the current format (gzip of its JSON; gzip's
/// header without a time or name, so the same record gives the same
/// bytes). Rows that columns cannot give back exactly stay rows (format 1).
fn encode(record: &Recorded) -> Vec<u8> {
    let json = match CompactData::of(&record.data) {
        Some(data) => serde_json::to_vec(&Record {
            format: FORMAT,
            fingerprint: record.fingerprint.clone(),
            config: record.config.clone(),
            target: record.target,
            probe: record.probe.clone(),
            data,
        }),
        None => serde_json::to_vec(&Record {
            format: FORMAT_ROWS,
            ..record.clone()
        }),
    };
    gzip(&json.expect("a record serialises"))
}

fn gzip(bytes: &[u8]) -> Vec<u8> {
    let mut encoder = flate2::GzBuilder::new()
        .mtime(0)
        .write(Vec::new(), flate2::Compression::best());
    encoder.write_all(bytes).expect("writing to memory");
    encoder.finish().expect("writing to memory")
}

/// `bytes`, unzipped if they are gzip's.
fn gunzip(bytes: Vec<u8>) -> std::io::Result<Vec<u8>> {
    if !bytes.starts_with(&[0x1f, 0x8b]) {
        return Ok(bytes);
    }
    let mut out = Vec::new();
    // Unzipped no further than the limit of a record read as it is.
    let limit = pbrsc_files::LOG_LIMIT;
    flate2::read::GzDecoder::new(bytes.as_slice())
        .take(limit + 1)
        .read_to_end(&mut out)?;
    if out.len() as u64 > limit {
        return Err(std::io::Error::other(format!(
            "it unzips to more than {limit} bytes, the limit for a study record"
        )));
    }
    Ok(out)
}

/// A record file's bytes: a regular file within the limit for records.
fn record_bytes(path: &Path) -> Result<Vec<u8>, StudyError> {
    pbrsc_files::read_input(path, pbrsc_files::LOG_LIMIT, "a study record")
        .map_err(|e| StudyError::io(format!("cannot read {}", path.display()), e.into()))
}

/// Parses a record file's bytes, of either format.
fn decode(path: &Path, bytes: Vec<u8>) -> Result<Recorded, StudyError> {
    let text =
        gunzip(bytes).map_err(|e| StudyError::io(format!("cannot unzip {}", path.display()), e))?;
    let json = |source| StudyError::Json {
        what: format!("{} is not a run record", path.display()),
        source,
    };
    let version: Version = serde_json::from_slice(&text).map_err(json)?;
    if version.format != FORMAT {
        return serde_json::from_slice(&text).map_err(json);
    }
    let r: Record<CompactData> = serde_json::from_slice(&text).map_err(json)?;
    let data = r
        .data
        .into_data()
        .map_err(|why| StudyError::RecordColumns {
            path: path.to_path_buf(),
            why,
        })?;
    Ok(Record {
        format: r.format,
        fingerprint: r.fingerprint,
        config: r.config,
        target: r.target,
        probe: r.probe,
        data,
    })
}

/// Writes the record of `data`, collected from `run`'s folder (atomically:
/// a crash leaves the old record or the new one), and removes a format 1
/// record of the run that it replaces.
pub(crate) fn write_record(
    records: &Path,
    run: &PlannedRun,
    target: u64,
    probe: &ProbeSettings,
    data: &RunData,
) -> Result<(), StudyError> {
    std::fs::create_dir_all(records)
        .map_err(|e| StudyError::io(format!("cannot create {}", records.display()), e))?;
    let record = Record {
        format: FORMAT,
        fingerprint: run.fingerprint.clone(),
        config: run.config.clone(),
        target,
        probe: probe.clone(),
        data: data.clone(),
    };
    let path = record_path(records, run);
    pbrsc_files::write_atomic(&path, &encode(&record))
        .map_err(|e| StudyError::io(format!("cannot write {}", path.display()), e))?;
    remove_old(&old_record_path(records, run))
}

/// Removes a format 1 record that a format 2 one replaces.
fn remove_old(old: &Path) -> Result<(), StudyError> {
    match std::fs::remove_file(old) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(StudyError::io(
            format!("cannot remove {}", old.display()),
            e,
        )),
        _ => Ok(()),
    }
}

/// Reads `run`'s record, if it has one; refuses a record of another run,
/// program, settings, iteration count or probe.
pub(crate) fn read_record(
    records: &Path,
    run: &PlannedRun,
    target: u64,
    probe: &ProbeSettings,
) -> Result<Option<RunData>, StudyError> {
    let Some(path) = existing_record(records, run) else {
        return Ok(None);
    };
    let record = decode(&path, record_bytes(&path)?)?;
    if let Some(why) = mismatch(&record, run, target, probe) {
        return Err(StudyError::ForeignRecord { path, why });
    }
    let mut data = record.data;
    // A sweep's scale-1 run is a bench's run: the same run, in another group.
    data.group = run.group.clone();
    data.folder = run.folder.clone();
    data.record = path.file_name().map(PathBuf::from);
    Ok(Some(data))
}

/// Why `record` is not the record of `run` collected at `target` with
/// `probe` (`None` when it is).
fn mismatch(
    record: &Recorded,
    run: &PlannedRun,
    target: u64,
    probe: &ProbeSettings,
) -> Option<RecordMismatch> {
    if record.format != FORMAT && record.format != FORMAT_ROWS {
        return Some(RecordMismatch::Format {
            found: record.format,
            reads: format!("{FORMAT_ROWS} and {FORMAT}"),
        });
    }
    if record.data.name != run.name || record.data.seed != run.seed {
        return Some(RecordMismatch::Run {
            name: record.data.name.clone(),
            seed: record.data.seed,
        });
    }
    if record.fingerprint != run.fingerprint {
        return Some(RecordMismatch::Program {
            recorded: record.fingerprint.clone(),
            planned: run.fingerprint.clone(),
        });
    }
    if let Some(words) = run.settings_mismatch(&record.config, "recorded") {
        return Some(RecordMismatch::Settings(words));
    }
    if record.target != target {
        return Some(RecordMismatch::Target {
            recorded: record.target,
            asked: target,
        });
    }
    if record.probe != *probe {
        return Some(RecordMismatch::Probe {
            recorded: format!("{:?}", record.probe),
            asked: format!("{probe:?}"),
        });
    }
    None
}

/// Turns every format 1 record in `records` (`<run>.json`) into format 2
/// (`<run>.json.gz`), each checked to read back to the same values, bit
/// for bit, before the old file is removed; returns the records written.
pub fn compact_records(records: &Path) -> Result<Vec<PathBuf>, StudyError> {
    let listing = std::fs::read_dir(records)
        .map_err(|e| StudyError::io(format!("cannot read {}", records.display()), e))?;
    let mut old: Vec<PathBuf> = listing
        .filter_map(|entry| entry.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    old.sort();
    old.iter().map(|path| compact_record(path)).collect()
}

fn compact_record(path: &Path) -> Result<PathBuf, StudyError> {
    let record = decode(path, record_bytes(path)?)?;
    let bytes = encode(&record);
    let back = decode(path, bytes.clone())?;
    let same_format = Record {
        format: back.format,
        ..record
    };
    if !same_json(&back, &same_format) {
        return Err(StudyError::RecordColumns {
            path: path.to_path_buf(),
            why: "its compact form would not read back to the same values".into(),
        });
    }
    let compact = path.with_extension("json.gz");
    pbrsc_files::write_atomic(&compact, &bytes)
        .map_err(|e| StudyError::io(format!("cannot write {}", compact.display()), e))?;
    remove_old(path)?;
    Ok(compact)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analyse::fixtures::run;

    /// A run with rows as a study logs them: shaping terms from iteration
    /// 2, an iteration that ended no episode, numbers of every magnitude.
    fn logged() -> RunData {
        let mut data = run("pbrs", 1, 57.25);
        data.rows = (1..=4)
            .map(|i| CurveRow {
                iteration: i,
                env_steps: i * 4096,
                wall_seconds: 0.1 * i as f64 + 1e-9,
                baseline_return: (i != 3).then(|| 1.0 / 3.0 * i as f64),
                failure_rate: Some(f64::EPSILON * i as f64),
                episode_seconds: Some(4.999_999_888_241_291),
                shaping: if i == 1 {
                    Vec::new()
                } else {
                    ["orientation", "height"]
                        .iter()
                        .map(|t| StepTerm {
                            term: t.to_string(),
                            mean: -2.5e-7 * i as f64,
                            std: 0.003705,
                        })
                        .collect()
                },
            })
            .collect();
        data.shaping = vec![ShapingValues {
            term: "height".into(),
            values: vec![0.955, -0.0001234, 1.0e-30, 0.0],
        }];
        data
    }

    fn recorded(data: RunData, format: u32) -> Recorded {
        Record {
            format,
            fingerprint: "97".into(),
            config: RunConfig::for_profile(pbrsc_run::Profile::Cpu),
            target: 4,
            probe: ProbeSettings {
                n_envs: 16,
                seconds: 5.0,
                seed: 1,
                shaping_iteration: None,
                final_window: 1,
            },
            data,
        }
    }

    #[test]
    fn columns_give_the_rows_back_bit_for_bit() {
        let rows = logged().rows;
        let columns = Columns::of(&rows).expect("one order of terms");
        assert_eq!(
            columns.shaping[0].mean[0], None,
            "iteration 1 logged no terms"
        );
        assert!(same_json(&columns.rows().unwrap(), &rows));
        // Terms in another order in some row cannot be columns.
        let mut swapped = rows.clone();
        swapped[2].shaping.reverse();
        assert!(Columns::of(&swapped).is_none());
        let mut short = columns;
        short.env_steps.pop();
        let why = short.rows().unwrap_err();
        assert_eq!(why, "its column `env_steps` has 3 values for 4 iterations");
    }

    #[test]
    fn a_record_of_either_format_reads_back_the_same_values() {
        let path = Path::new("records/pbrs-seed1.json");
        let old = recorded(logged(), FORMAT_ROWS);
        let plain = serde_json::to_vec(&old).unwrap();
        let from_old = decode(path, plain.clone()).unwrap();
        assert!(same_json(&from_old, &old));
        let compact = encode(&from_old);
        assert!(compact.starts_with(&[0x1f, 0x8b]), "gzip");
        let from_compact = decode(path, compact.clone()).unwrap();
        assert_eq!(from_compact.format, FORMAT);
        assert!(same_json(&from_compact.data, &old.data));
        assert!(same_json(&from_compact.config, &old.config));
        // The same record gives the same bytes; plain JSON of format 2 reads too.
        assert_eq!(encode(&from_compact), compact);
        let text = gunzip(compact).unwrap();
        assert!(text.len() < plain.len(), "columns are shorter than rows");
        assert!(same_json(&decode(path, text).unwrap().data, &old.data));
        let err = decode(path, b"{\"format\": 2".to_vec()).err().unwrap();
        assert!(
            err.to_string()
                .contains("pbrs-seed1.json is not a run record")
        );
    }

    #[test]
    fn every_committed_record_reads_back_bit_for_bit() {
        let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/study");
        let mut checked = 0;
        for study in std::fs::read_dir(&docs).unwrap() {
            let Ok(listing) = std::fs::read_dir(study.unwrap().path().join("records")) else {
                continue;
            };
            for file in listing {
                let path = file.unwrap().path();
                let bytes = std::fs::read(&path).unwrap();
                let record = decode(&path, bytes.clone()).unwrap();
                assert_eq!(record.format, FORMAT, "{} is compact", path.display());
                // Back to the old form (rows as objects, plain JSON), read, and
                // compacted again: the committed bytes.
                let rows = serde_json::to_vec(&Record {
                    format: FORMAT_ROWS,
                    ..record.clone()
                })
                .unwrap();
                let old = decode(&path, rows).unwrap();
                let as_compact = Record {
                    format: FORMAT,
                    ..old.clone()
                };
                assert!(same_json(&as_compact, &record), "{}", path.display());
                // Compacting again reads back the same values. (Not the same
                // bytes: a record holds its run's settings, which gain keys as
                // pbrsc grows, each read with its default.)
                let again = decode(&path, encode(&old)).unwrap();
                assert!(
                    same_json(&again, &record),
                    "{} compacts again",
                    path.display()
                );
                checked += 1;
            }
        }
        assert!(checked >= 50, "read only {checked} committed records");
    }
}
