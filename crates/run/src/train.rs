//! `pbrsc train`'s engine: start or resume a run, iterate, log, checkpoint,
//! stop cleanly on an interrupt or a numerical fault.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use super::events::EventsWriter;
use super::metrics::MetricsWriter;
use super::spec::{load_spec, save_spec, spec_copies};
use super::verify::{older_checkpoints_hint, verify_checkpoint};
use super::{MetricsRow, RunConfig, RunError, RunFolder, Which};
use crate::SpecEnv;
use crate::robots::RobotCopy;
use pbrsc_env::LeggedEnv;
use pbrsc_files::FileLock;
use pbrsc_lang::Shaping;
use pbrsc_lang::driver::Compiled;
use pbrsc_lang::ir::Program;
use pbrsc_ppo::{Precision, TrainError, Trainer};

/// What to train.
pub enum TrainOptions {
    /// A new run of `compiled` with `config`, in `out` (a default name when `None`).
    New {
        compiled: Box<Compiled>,
        shaping: Option<Shaping>,
        spec_path: PathBuf,
        config: Box<RunConfig>,
        out: Option<PathBuf>,
    },
    /// Continue the run in this folder, from its newest checkpoint or the
    /// one of iteration `checkpoint` (from iteration 0 when it has none);
    /// `iterations` changes its total.
    Resume {
        folder: PathBuf,
        iterations: Option<u64>,
        checkpoint: Option<u64>,
    },
}

/// How a run ended (errors aside).
#[derive(Debug, PartialEq)]
pub enum TrainOutcome {
    /// Trained from iteration `from` (exclusive) to `to`, the run's total.
    Finished {
        folder: PathBuf,
        from: u64,
        to: u64,
    },
    /// Nothing to do: the run is at its total already.
    AlreadyFinished {
        folder: PathBuf,
        iterations: u64,
    },
    Interrupted {
        folder: PathBuf,
        iteration: u64,
    },
}

/// The humanoid with `program` as its reward, as `config` describes it.
pub fn build_env(
    config: &RunConfig,
    program: &Program,
    n_envs: usize,
    seed: u64,
) -> Result<SpecEnv, RunError> {
    let env = LeggedEnv::new(&config.env, n_envs, seed).map_err(|source| RunError::Env {
        what: "cannot build the env".into(),
        source: Box::new(source),
    })?;
    SpecEnv::new(env, program).map_err(|source| RunError::Env {
        what: "the spec does not fit the env".into(),
        source: Box::new(source),
    })
}

/// The env's seed and the learner's seed are drawn apart from the run's seed
/// so the two never share a random stream.
fn env_seed(seed: u64) -> u64 {
    seed.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(1)
}

/// `runs/<spec>-<variant tag>-seed<seed>`, with the tag left out when the
/// spec is named after it: `runs/shaped-drs-seed1` for `specs/shaped.reward
/// --shaping direct`, `runs/pbrs-seed1` for `specs/pbrs.reward`.
fn default_folder(spec_path: &Path, variant: Shaping, seed: u64) -> PathBuf {
    let stem = spec_path
        .file_stem()
        .map_or_else(|| "run".into(), |s| s.to_string_lossy().into_owned());
    let name = if stem == variant.tag() {
        format!("{stem}-seed{seed}")
    } else {
        format!("{stem}-{}-seed{seed}", variant.tag())
    };
    PathBuf::from("runs").join(name)
}

struct Session {
    folder: RunFolder,
    /// Held while the session lives: one writer per run folder.
    _lock: FileLock,
    config: RunConfig,
    trainer: Trainer<SpecEnv>,
    metrics: MetricsWriter,
    events: EventsWriter,
    term_names: Vec<String>,
    /// Wall time of the run before this session (earlier sessions of a resumed run).
    wall_before: f64,
}

fn start_new(
    compiled: &Compiled,
    shaping: Option<Shaping>,
    spec_path: &Path,
    mut config: RunConfig,
    out: Option<PathBuf>,
) -> Result<Session, RunError> {
    let program = &compiled.program;
    config.check_memory(1)?;
    let root = out.unwrap_or_else(|| default_folder(spec_path, program.variant(), config.seed));
    // The robot's files are read before the folder is made: a robot that
    // cannot be copied leaves nothing behind.
    let robot_copy = RobotCopy::plan(&config.env)?;
    let (folder, lock) = RunFolder::create(&root)?;
    // Named in the start's marker before they are written: what it owns.
    folder.claim(
        &spec_copies(compiled),
        &robot_copy
            .as_ref()
            .map(RobotCopy::claims)
            .unwrap_or_default(),
    )?;
    if let Some(copy) = &robot_copy {
        copy.write(folder.root(), &mut config.env)?;
    }
    let record = save_spec(&folder.spec_dir(), compiled, shaping)?;
    // A run that trains can be resumed, played and exported: its copies
    // compile back to its program (or the start stops here, before config.toml).
    let robot_schema = compiled
        .checked
        .robot_file
        .as_ref()
        .map(|_| compiled.checked.schema.clone());
    load_spec(&folder.spec_dir(), robot_schema)?;
    write(&folder.program_path(), program.dump().as_bytes())?;
    let trainer = Trainer::new(run_env(&config, program)?, &config.ppo, config.seed)
        .map_err(|source| RunError::Train {
            what: "cannot start training".into(),
            source,
        })?
        .with_spec_hash(record.fingerprint.clone())
        .with_run_config(config.to_toml());
    let session = Session::open(folder, lock, config, trainer, &[])?;
    let (folder, config) = (&session.folder, &session.config);
    folder.log(&format!(
        "start: pbrsc {} ({}), spec {} ({}, program {}), profile {}, {} envs, {} iterations, seed {}, {}",
        env!("CARGO_PKG_VERSION"),
        crate::COMMIT,
        spec_path.display(),
        program.variant().label(),
        record.fingerprint,
        config.profile,
        config.n_envs,
        config.iterations,
        config.seed,
        precision_label(&session.trainer)
    ))?;
    // Last: a folder is a run folder once its config.toml exists.
    write(&folder.config_path(), config.to_toml().as_bytes())?;
    Ok(session)
}

fn term_names(trainer: &Trainer<SpecEnv>) -> Vec<String> {
    trainer.terms().iter().map(|t| t.name.clone()).collect()
}

/// Where a resume starts: a checkpoint checked against the folder, or
/// iteration 0 of a run that has none.
struct Start {
    iteration: u64,
    checkpoint: Option<PathBuf>,
}

/// Picks and checks the checkpoint a resume starts from.
fn resume_start(
    folder: &RunFolder,
    config: &RunConfig,
    asked: Option<u64>,
) -> Result<Start, RunError> {
    let root = folder.root().display().to_string();
    let (iteration, path) = match asked {
        Some(n) => folder.checkpoint(Which::Exactly(n))?,
        None => match folder.latest_checkpoint() {
            Some(found) => found,
            None => {
                return Ok(Start {
                    iteration: 0,
                    checkpoint: None,
                });
            }
        },
    };
    if let Err(e) = verify_checkpoint(folder, config, iteration, &path) {
        if let RunError::ConfigEdited(_) = e {
            return Err(e);
        }
        let how = |n: u64| format!("pbrsc train --resume {root} --checkpoint {n}");
        let hint = older_checkpoints_hint(folder, config, iteration, &how);
        return Err(RunError::CheckpointUnusable {
            problem: crate::errors::chain(&e),
            hint,
        });
    }
    Ok(Start {
        iteration,
        checkpoint: Some(path),
    })
}

/// The run's new total: `asked`, or the one it has; `None` when there is
/// nothing to do (the newest checkpoint is at the total); an error when the
/// total does not lie past the start.
fn resume_target(
    root: &Path,
    config: &RunConfig,
    start: u64,
    asked: Option<u64>,
    checkpoint_asked: bool,
) -> Result<Option<u64>, RunError> {
    let total = asked.unwrap_or(config.iterations);
    if total == start && total == config.iterations && !checkpoint_asked {
        return Ok(None);
    }
    if total <= start {
        let flag = match asked {
            Some(n) => format!("--iterations {n}"),
            None => format!("its config's {total} iterations"),
        };
        return Err(RunError::NothingToTrain {
            flag: flag.to_string(),
            root: root.to_path_buf(),
            start,
        });
    }
    Ok(Some(total))
}

/// A resume that goes ahead, or the total of a run that is finished already.
enum Resumed {
    Session(Box<Session>),
    Finished(u64),
}

/// What the forward and backward products run in, for the run log and the
/// terminal: `auto` says what it took on this machine, which a resume
/// elsewhere may not repeat.
fn precision_label<E: pbrsc_env::VecEnv>(trainer: &Trainer<E>) -> String {
    let (learner, config) = (trainer.learner(), trainer.config());
    let label = |taken: Precision, asked: Precision| match asked {
        Precision::Auto => format!("{} (auto)", taken.name()),
        _ => taken.name().to_string(),
    };
    format!(
        "forward products {}, backward products {}",
        label(learner.forward_precision(), config.forward_precision),
        label(learner.backward_precision(), config.backward_precision)
    )
}

/// Continues a run. Everything is read and checked first; the folder
/// changes only once the resume is sure to go ahead.
fn resume(
    root: &Path,
    iterations: Option<u64>,
    checkpoint: Option<u64>,
    out: &mut dyn Write,
) -> Result<Resumed, RunError> {
    let lock = RunFolder::open(root)?.lock()?;
    let super::LoadedRun {
        folder,
        mut config,
        compiled,
        spec: record,
    } = super::load_run(root)?;
    let start = resume_start(&folder, &config, checkpoint)?;
    let Some(total) = resume_target(
        root,
        &config,
        start.iteration,
        iterations,
        checkpoint.is_some(),
    )?
    else {
        return Ok(Resumed::Finished(config.iterations));
    };
    let before = config.iterations;
    config.iterations = total;
    config.validate()?;
    config.check_memory(1)?;
    let kept = MetricsWriter::keep_through(&folder, start.iteration)?;
    let trainer = resumed_trainer(&config, &compiled.program, &start, &record.fingerprint)?;
    // Committed from here on.
    let mut notices = kept.notices;
    notices.extend(tidy_for_resume(&folder, start.iteration)?);
    if total != before {
        write(&folder.config_path(), config.to_toml().as_bytes())?;
        notices.push(format!(
            "iterations: {before} -> {total} (config.toml updated)"
        ));
    }
    let session = Session::open(folder, lock, config, trainer, &kept.rows)?;
    announce_resume(
        &session.folder,
        root,
        &start,
        total,
        &notices,
        &session.trainer,
        out,
    )?;
    Ok(Resumed::Session(Box::new(session)))
}

/// Says where the resume starts and what it changed, on `out` and in the
/// run's log.
fn announce_resume(
    folder: &RunFolder,
    root: &Path,
    start: &Start,
    total: u64,
    notices: &[String],
    trainer: &Trainer<SpecEnv>,
    out: &mut dyn Write,
) -> Result<(), RunError> {
    let from = match &start.checkpoint {
        Some(path) => format!("{} (iteration {})", path.display(), start.iteration),
        None => {
            "iteration 0 (no checkpoint yet: a fresh start with the run's saved settings and spec)"
                .into()
        }
    };
    let _ = writeln!(
        out,
        "resuming {} from {from} to {total} iterations, with the settings in its config.toml",
        root.display()
    );
    for notice in notices {
        let _ = writeln!(out, "note: {notice}");
        folder.log(&format!("note: {notice}"))?;
    }
    folder.log(&format!(
        "resume: pbrsc {} ({}), from {from}, to {total} iterations, {}",
        env!("CARGO_PKG_VERSION"),
        crate::COMMIT,
        precision_label(trainer)
    ))?;
    Ok(())
}

/// The trainer a resume goes on with: restored from its checkpoint, or a
/// fresh one from the run's saved settings when it has none yet.
fn resumed_trainer(
    config: &RunConfig,
    program: &Program,
    start: &Start,
    fingerprint: &str,
) -> Result<Trainer<SpecEnv>, RunError> {
    let env = run_env(config, program)?;
    let trainer = match &start.checkpoint {
        Some(path) => {
            Trainer::resume(env, path, fingerprint).map_err(|source| {
                // The checkpoint named once: by the cause when it names it.
                let named = source.to_string().contains(&path.display().to_string());
                RunError::Train {
                    what: if named {
                        "cannot resume".into()
                    } else {
                        format!("cannot resume from {}", path.display())
                    },
                    source,
                }
            })?
        }
        None => Trainer::new(env, &config.ppo, config.seed)
            .map_err(|source| RunError::Train {
                what: "cannot start training".into(),
                source,
            })?
            .with_spec_hash(fingerprint.to_owned()),
    };
    Ok(trainer.with_run_config(config.to_toml()))
}

/// Removes the temporaries of killed writes and sets aside the checkpoints
/// after `start`; returns what it did, in words. The caller holds the lock.
fn tidy_for_resume(folder: &RunFolder, start: u64) -> Result<Vec<String>, RunError> {
    let mut notices = Vec::new();
    let cleaned = folder.remove_temporaries()?;
    if cleaned > 0 {
        notices.push(format!(
            "removed {cleaned} temporary file(s) of writes that were cut short"
        ));
    }
    for (it, path) in folder.checkpoints() {
        if it > start {
            set_aside(&path)?;
            notices.push(format!(
                "set aside the checkpoint of iteration {it} (after the start)"
            ));
        }
    }
    Ok(notices)
}

/// `iter_000012.ckpt` -> `iter_000012.ckpt.discarded`: no longer a
/// checkpoint of the run (it lies after where the run goes on), but kept;
/// never over another set aside before (then `iter_000012.ckpt.2.discarded`, ...).
fn set_aside(path: &Path) -> Result<(), RunError> {
    let fail = |e| RunError::io(format!("cannot set aside {}", path.display()), e);
    for n in 1..=100_000u32 {
        let mut name = path.as_os_str().to_owned();
        if n > 1 {
            name.push(format!(".{n}"));
        }
        name.push(".discarded");
        let target = std::path::PathBuf::from(name);
        match std::fs::symlink_metadata(&target) {
            Ok(_) => continue,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(fail(e)),
        }
        // The run's lock is held: nothing else names a file here meanwhile.
        return std::fs::rename(path, &target).map_err(fail);
    }
    Err(fail(std::io::Error::other(
        "every name to set it aside under is taken",
    )))
}

/// The run's env: its config, its program, its env seed.
fn run_env(config: &RunConfig, program: &Program) -> Result<SpecEnv, RunError> {
    build_env(config, program, config.n_envs, env_seed(config.seed))
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), RunError> {
    pbrsc_files::write_atomic(path, bytes)
        .map_err(|e| RunError::io(format!("cannot write {}", path.display()), e))
}

impl Session {
    /// The session of `trainer` in `folder`, its metrics and event files
    /// rewritten to `rows` (the rows a resume keeps; none for a new run).
    fn open(
        folder: RunFolder,
        lock: FileLock,
        config: RunConfig,
        trainer: Trainer<SpecEnv>,
        rows: &[MetricsRow],
    ) -> Result<Session, RunError> {
        let term_names = term_names(&trainer);
        let weight_names: Vec<String> = (pbrsc_env::VecEnv::scheduled_weights(trainer.env())
            .iter())
        .map(|&(t, _)| term_names[t].clone())
        .collect();
        let constant_names = (pbrsc_env::VecEnv::scheduled_constants(trainer.env()).into_iter())
            .map(|(name, _)| name)
            .collect();
        let scheduled = crate::metrics::Scheduled {
            weights: weight_names,
            constants: constant_names,
        };
        let metrics = MetricsWriter::new(&folder, &term_names, scheduled);
        metrics.rewrite(rows)?;
        // The event file follows the metrics as they were just cut back.
        let events = EventsWriter::open(&folder, rows)?;
        Ok(Session {
            wall_before: rows.last().map_or(0.0, |r| r.wall_seconds),
            folder,
            _lock: lock,
            config,
            trainer,
            metrics,
            events,
            term_names,
        })
    }

    /// Writes a checkpoint, which commits the metrics rows before it.
    fn checkpoint(&self) -> Result<PathBuf, RunError> {
        self.metrics.sync()?;
        let path = self.folder.checkpoint_path(self.trainer.iterations_done());
        (self.trainer.save_checkpoint(&path)).map_err(|source| RunError::Train {
            what: format!("cannot write the checkpoint {}", path.display()),
            source,
        })?;
        self.folder
            .prune_checkpoints(self.config.keep_checkpoints)?;
        Ok(path)
    }

    /// Writes an iteration's row (metrics, events, log); returns its log line.
    fn record(&self, row: &MetricsRow, total: u64) -> Result<(), RunError> {
        self.metrics.append(row)?;
        self.events.append(row)?;
        self.folder.log(&line(row, total, &Session::summary(row)))
    }

    /// Saves a checkpoint on an interrupt and ends the session there.
    fn stop_interrupted(&self, folder: PathBuf) -> Result<TrainOutcome, RunError> {
        pbrsc_files::test_hook("interrupted");
        let path = self.checkpoint()?;
        self.folder
            .log(&format!("interrupted: checkpoint {}", path.display()))?;
        Ok(TrainOutcome::Interrupted {
            folder,
            iteration: self.trainer.iterations_done(),
        })
    }

    /// One line of live figures.
    pub fn summary(row: &MetricsRow) -> String {
        let fmt = |v: Option<f64>, f: &dyn Fn(f64) -> String| v.map_or("-".to_string(), f);
        format!(
            "fail {} | baseline {} | episode {} | {:.0} steps/s | lr {:.1e} | std {:.2}",
            fmt(row.failure_rate, &|v| format!("{:.0}%", v * 100.0)),
            fmt(row.baseline_return, &|v| format!("{v:.2}")),
            fmt(row.episode_seconds, &|v| format!("{v:.1}s")),
            row.env_steps_per_second,
            row.learning_rate,
            row.action_std
        )
    }
}

/// An iteration in the log's words.
fn line(row: &MetricsRow, total: u64, summary: &str) -> String {
    format!("iteration {}/{total}: {summary}", row.iteration)
}

/// Who watches a training loop: told where it starts and of every
/// iteration, and that it ended (finished, interrupted or faulted) before
/// the loop says anything else. The binary draws a progress bar;
/// [`Lines`] writes a line now and then.
pub trait Progress {
    fn start(&mut self, done: u64, total: u64);
    /// `summary`: the iteration's live figures in one line; `out`: where
    /// the training command writes its words.
    fn iteration(&mut self, row: &MetricsRow, summary: &str, out: &mut dyn Write);
    fn end(&mut self);
}

/// A line for every 1/20th of the run (at most every 50 iterations) and the
/// last: the progress of a run without a terminal (a log, a study's job).
#[derive(Default)]
pub struct Lines {
    total: u64,
}

impl Progress for Lines {
    fn start(&mut self, _done: u64, total: u64) {
        self.total = total;
    }

    fn iteration(&mut self, row: &MetricsRow, summary: &str, out: &mut dyn Write) {
        let every = (self.total / 20).clamp(1, 50);
        if row.iteration.is_multiple_of(every) || row.iteration == self.total {
            let _ = writeln!(out, "{}", line(row, self.total, summary));
        }
    }

    fn end(&mut self) {}
}

/// The session a training command works in, or the outcome of a resume
/// that has nothing to do.
fn open_session(
    options: TrainOptions,
    out: &mut dyn Write,
) -> Result<Result<Session, TrainOutcome>, RunError> {
    Ok(match options {
        TrainOptions::New {
            compiled,
            shaping,
            spec_path,
            config,
            out,
        } => Ok(start_new(&compiled, shaping, &spec_path, *config, out)?),
        TrainOptions::Resume {
            folder,
            iterations,
            checkpoint,
        } => match resume(&folder, iterations, checkpoint, out)? {
            Resumed::Session(session) => Ok(*session),
            Resumed::Finished(iterations) => {
                Err(TrainOutcome::AlreadyFinished { folder, iterations })
            }
        },
    })
}

/// Trains until the run's iteration count, an interrupt, or a fault;
/// `progress` is told of every iteration, `out` what happens in words.
pub fn train(
    options: TrainOptions,
    interrupt: &AtomicBool,
    progress: &mut dyn Progress,
    out: &mut dyn Write,
) -> Result<TrainOutcome, RunError> {
    let mut session = match open_session(options, out)? {
        Ok(session) => session,
        Err(finished) => return Ok(finished),
    };
    let root = session.folder.root().to_path_buf();
    let first = session.trainer.iterations_done();
    let _ = writeln!(out, "run folder: {}", root.display());
    let _ = writeln!(out, "{}", precision_label(&session.trainer));
    let control_dt = session.trainer.env().humanoid().control_dt() as f64;
    let total = session.config.iterations;
    progress.start(session.trainer.iterations_done(), total);
    let started = Instant::now();
    while session.trainer.iterations_done() < total {
        if interrupt.load(Ordering::SeqCst) {
            progress.end();
            return session.stop_interrupted(root);
        }
        let stats = match session.trainer.iteration() {
            Ok(stats) => stats,
            Err(e) => {
                progress.end();
                return Err(fault(&session, e));
            }
        };
        let wall = session.wall_before + started.elapsed().as_secs_f64();
        let row = MetricsRow::new(&stats, &session.term_names, wall, control_dt);
        if let Err(e) = session.record(&row, total) {
            progress.end();
            return Err(e);
        }
        progress.iteration(&row, &Session::summary(&row), out);
        if row
            .iteration
            .is_multiple_of(session.config.checkpoint_every)
            && row.iteration < total
        {
            session.checkpoint()?;
        }
    }
    progress.end();
    let path = session.checkpoint()?;
    session
        .folder
        .log(&format!("finished: checkpoint {}", path.display()))?;
    Ok(TrainOutcome::Finished {
        folder: root,
        from: first,
        to: total,
    })
}

/// A numerical fault: the trainer has rolled back to the start of the bad
/// iteration, so its checkpoint is the last good state.
fn fault(session: &Session, error: TrainError) -> RunError {
    let mut message = format!("training stopped: {}", crate::errors::chain(&error));
    if matches!(&error, TrainError::NonFinite(e) if e.rolled_back) {
        match session.checkpoint() {
            Ok(path) => message.push_str(&format!(
                "\nthe last good state is saved in {}",
                path.display()
            )),
            Err(e) => message.push_str(&format!(
                "\nand the last good state could not be saved: {}",
                crate::errors::chain(&e)
            )),
        }
    }
    let _ = session.folder.log(&message);
    RunError::Stopped(message)
}
