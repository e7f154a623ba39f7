//! `pbrsc train`'s engine: start or resume a run, iterate, log, checkpoint,
//! stop cleanly on an interrupt or a numerical fault.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};

use super::metrics::MetricsWriter;
use super::spec::save_spec;
use super::{MetricsRow, RunConfig, RunError, RunFolder, read_metrics};
use crate::driver::Compiled;
use crate::env::{HumanoidEnv, SpecEnv};
use crate::ir::Program;
use crate::train::{TrainError, Trainer};
use crate::{Shaping, fsutil};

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
    /// Continue the run in this folder; `iterations` raises its total.
    Resume {
        folder: PathBuf,
        iterations: Option<u64>,
    },
}

/// How a run ended (errors aside).
#[derive(Debug, PartialEq)]
pub enum TrainOutcome {
    Finished { folder: PathBuf, iterations: u64 },
    Interrupted { folder: PathBuf, iteration: u64 },
}

/// The humanoid with `program` as its reward, as `config` describes it.
pub fn build_env(
    config: &RunConfig,
    program: &Program,
    n_envs: usize,
    seed: u64,
) -> Result<SpecEnv, RunError> {
    let env = HumanoidEnv::new(&config.env, n_envs, seed).map_err(|source| RunError::Env {
        what: "cannot build the env".into(),
        source,
    })?;
    SpecEnv::new(env, program).map_err(|source| RunError::Env {
        what: "the spec does not fit the env".into(),
        source,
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
    config: RunConfig,
    trainer: Trainer<SpecEnv>,
    metrics: MetricsWriter,
    term_names: Vec<String>,
    /// Wall time of the run before this session (earlier sessions of a resumed run).
    wall_before: f64,
}

fn start_new(
    compiled: &Compiled,
    shaping: Option<Shaping>,
    spec_path: &Path,
    config: RunConfig,
    out: Option<PathBuf>,
) -> Result<Session, RunError> {
    let program = &compiled.program;
    let root = out.unwrap_or_else(|| default_folder(spec_path, program.variant(), config.seed));
    let folder = RunFolder::create(&root)?;
    write(&folder.config_path(), config.to_toml().as_bytes())?;
    let record = save_spec(&folder.spec_dir(), compiled, shaping)?;
    write(&folder.program_path(), program.dump().as_bytes())?;
    let trainer = Trainer::new(run_env(&config, program)?, &config.ppo, config.seed)
        .map_err(|source| RunError::Train {
            what: "cannot start training".into(),
            source,
        })?
        .with_spec_hash(record.fingerprint.clone());
    folder.log(&format!(
        "start: spec {} ({}, program {}), profile {}, {} envs, {} iterations, seed {}",
        spec_path.display(),
        program.variant().label(),
        record.fingerprint,
        config.profile,
        config.n_envs,
        config.iterations,
        config.seed
    ))?;
    Session::open(folder, config, trainer, None, 0.0)
}

fn resume(root: &Path, iterations: Option<u64>) -> Result<Session, RunError> {
    let super::LoadedRun {
        folder,
        mut config,
        compiled,
        spec: record,
    } = super::load_run(root)?;
    if let Some(n) = iterations {
        config.iterations = n;
        write(&folder.config_path(), config.to_toml().as_bytes())?;
    }
    let (iteration, checkpoint) = folder.latest_checkpoint().ok_or_else(|| {
        RunError::invalid(format!(
            "{} has no checkpoint to resume from; start it again with `pbrsc train`",
            root.display()
        ))
    })?;
    let env = run_env(&config, &compiled.program)?;
    let trainer = Trainer::resume(env, &checkpoint, &record.fingerprint).map_err(|source| {
        RunError::Train {
            what: format!("cannot resume from {}", checkpoint.display()),
            source,
        }
    })?;
    let wall_before = read_metrics(&folder)?
        .iter()
        .rfind(|r| r.iteration <= iteration)
        .map_or(0.0, |r| r.wall_seconds);
    folder.log(&format!(
        "resume: from {} (iteration {iteration}), to {} iterations",
        checkpoint.display(),
        config.iterations
    ))?;
    Session::open(folder, config, trainer, Some(iteration), wall_before)
}

/// The run's env: its config, its program, its env seed.
fn run_env(config: &RunConfig, program: &Program) -> Result<SpecEnv, RunError> {
    build_env(config, program, config.n_envs, env_seed(config.seed))
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), RunError> {
    fsutil::write_atomic(path, bytes)
        .map_err(|e| RunError::io(format!("cannot write {}", path.display()), e))
}

impl Session {
    /// A trainer at work on `folder`, its metrics opened (and cut back to
    /// `resumed_at`, the checkpoint's iteration, when resuming).
    fn open(
        folder: RunFolder,
        config: RunConfig,
        trainer: Trainer<SpecEnv>,
        resumed_at: Option<u64>,
        wall_before: f64,
    ) -> Result<Session, RunError> {
        let term_names: Vec<String> = trainer.terms().iter().map(|t| t.name.clone()).collect();
        let metrics = MetricsWriter::open(&folder, &term_names, resumed_at)?;
        Ok(Session {
            folder,
            config,
            trainer,
            metrics,
            term_names,
            wall_before,
        })
    }
    fn checkpoint(&self) -> Result<PathBuf, RunError> {
        let path = self.folder.checkpoint_path(self.trainer.iterations_done());
        (self.trainer.save_checkpoint(&path)).map_err(|source| RunError::Train {
            what: format!("cannot write the checkpoint {}", path.display()),
            source,
        })?;
        self.folder
            .prune_checkpoints(self.config.keep_checkpoints)?;
        Ok(path)
    }

    /// One line of live figures.
    fn summary(row: &MetricsRow) -> String {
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

fn progress_bar(show: bool, done: u64, total: u64) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(total).with_position(done);
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:30} {pos}/{len} it  {elapsed_precise} eta {eta_precise}  {msg}",
        )
        .expect("a valid template"),
    );
    bar
}

/// Trains until the run's iteration count, an interrupt, or a fault.
/// `progress` shows a bar (on a terminal); otherwise a line per `report_every`
/// iterations goes to `out`.
pub fn train(
    options: TrainOptions,
    interrupt: &AtomicBool,
    progress: bool,
    out: &mut dyn Write,
) -> Result<TrainOutcome, RunError> {
    let mut session = match options {
        TrainOptions::New {
            compiled,
            shaping,
            spec_path,
            config,
            out,
        } => start_new(&compiled, shaping, &spec_path, *config, out)?,
        TrainOptions::Resume { folder, iterations } => resume(&folder, iterations)?,
    };
    let root = session.folder.root().to_path_buf();
    let _ = writeln!(out, "run folder: {}", root.display());
    let control_dt = session.trainer.env().humanoid().control_dt() as f64;
    let total = session.config.iterations;
    let bar = progress_bar(progress, session.trainer.iterations_done(), total);
    let report_every = (total / 20).clamp(1, 50);
    let started = Instant::now();
    while session.trainer.iterations_done() < total {
        if interrupt.load(Ordering::SeqCst) {
            bar.finish_and_clear();
            let path = session.checkpoint()?;
            let iteration = session.trainer.iterations_done();
            session
                .folder
                .log(&format!("interrupted: checkpoint {}", path.display()))?;
            return Ok(TrainOutcome::Interrupted {
                folder: root,
                iteration,
            });
        }
        let stats = match session.trainer.iteration() {
            Ok(stats) => stats,
            Err(e) => return Err(fault(&session, e, &bar)),
        };
        let wall = session.wall_before + started.elapsed().as_secs_f64();
        let row = MetricsRow::new(&stats, &session.term_names, wall, control_dt);
        session.metrics.append(&row)?;
        let line = format!(
            "iteration {}/{total}: {}",
            row.iteration,
            Session::summary(&row)
        );
        session.folder.log(&line)?;
        bar.set_position(row.iteration);
        bar.set_message(Session::summary(&row));
        if !progress && (row.iteration.is_multiple_of(report_every) || row.iteration == total) {
            let _ = writeln!(out, "{line}");
        }
        if row
            .iteration
            .is_multiple_of(session.config.checkpoint_every)
            && row.iteration < total
        {
            session.checkpoint()?;
        }
    }
    bar.finish_and_clear();
    let path = session.checkpoint()?;
    session
        .folder
        .log(&format!("finished: checkpoint {}", path.display()))?;
    Ok(TrainOutcome::Finished {
        folder: root,
        iterations: total,
    })
}

/// A numerical fault: the trainer has rolled back to the start of the bad
/// iteration, so its checkpoint is the last good state.
fn fault(session: &Session, error: TrainError, bar: &ProgressBar) -> RunError {
    bar.finish_and_clear();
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
    RunError::Invalid(message)
}
