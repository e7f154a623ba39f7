//! Training runs on disk: the resolved settings, the spec and its IR, the
//! metrics, checkpoints and log of one run, and the loop that fills them.
//!
//! ```text
//!  RUN/
//!    config.toml        the resolved RunConfig (profile, env, ppo, seed, sizes)
//!    spec/              copies of the spec and every file it includes, manifest.json
//!    program.ir         the compiled IR of the variant being trained
//!    metrics.csv        one row per iteration (metrics.jsonl: the same as JSON lines)
//!    events.out.tfevents.pbrsc   the same figures for TensorBoard (`events.rs`)
//!    checkpoints/       iter_000050.ckpt ... (the newest `keep_checkpoints`, and the last)
//!    log.txt            what happened, in words
//!    .pbrsc-start       what the start wrote before config.toml (`owned.rs`)
//!    .lock              the writer's lock
//! ```
//!
//! A run folder is self-contained: `play`, `plot`, `--resume` and the study
//! reports need nothing outside it.

mod config;
pub mod errors;
mod events;
mod export;
pub mod figures;
mod folder;
mod metrics;
pub mod onnx;
mod owned;
mod play_outputs;
mod playback;
pub mod robots;
pub mod sim_to_sim;
mod spec;
pub mod spec_env;
mod train;
mod verify;

pub use spec_env::SpecEnv;

/// The git commit this pbrsc was built from: 12 hex digits, with
/// `-modified` when its sources differed from that commit (`unknown`
/// outside a checkout). Run logs and study reports name it.
pub const COMMIT: &str = env!("PBRSC_COMMIT");

/// What `pbrsc --version` prints after the name: the release and [`COMMIT`],
/// so that a binary says which sources it was built from.
pub const VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), " (", env!("PBRSC_COMMIT"), ")");

pub use config::{Overrides, Profile, RunConfig, parse_set, resolve};
pub use events::{EVENTS_FILE, scalars};
pub use export::{ExportedPolicy, export_policy};
pub use folder::{RunFolder, Which, checkpoint_name, run_label};
pub use folder::{foreign_entries, utc_now};
pub use metrics::{MetricsLog, MetricsRow, StepTerm, read_metrics, read_metrics_log};
pub use play_outputs::{AnimationInfo, PlayOutputs, PlayReport, describe_mode};
pub use playback::{
    PlayRecord, PlaySettings, PlaySummary, RobotPose, SETTLE_S, Settled, TraceRow, play,
};
pub use spec::{SpecRecord, load_spec, save_spec, spec_copies};
pub use train::{Lines, Progress, TrainOptions, TrainOutcome, build_env, train};
pub use verify::{intact_checkpoints_before, older_checkpoints_hint, verify_checkpoint};

use pbrsc_env::EnvError;
use pbrsc_ppo::{CheckpointError, ConfigError, PolicyError, TrainError};

/// A run that cannot start, continue or be read. Each message says what
/// failed and where; the source, when there is one, says why (print the
/// chain with [`crate::errors::chain`]).
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// A file or folder that cannot be read, written, created or removed.
    #[error("{what}")]
    Io {
        what: String,
        #[source]
        source: std::io::Error,
    },
    /// A setting whose value is not one it accepts.
    #[error(transparent)]
    Setting(#[from] pbrsc_config::SettingError),
    /// Settings text (a config file, a `--set` pair) that does not parse or fit.
    #[error("{origin}: {message}")]
    Settings { origin: String, message: String },
    /// The env could not be built, or refused its settings.
    #[error("{what}")]
    Env {
        what: String,
        #[source]
        source: Box<EnvError>,
    },
    #[error(transparent)]
    Ppo(#[from] ConfigError),
    /// A robot file that cannot be used (its error names the file and line).
    #[error(transparent)]
    RobotFile(Box<pbrsc_env::RobotFileError>),
    /// The trainer could not start, resume or save.
    #[error("{what}")]
    Train {
        what: String,
        #[source]
        source: TrainError,
    },
    /// A checkpoint's policy could not be loaded.
    #[error("{what}")]
    Checkpoint {
        what: String,
        #[source]
        source: CheckpointError,
    },
    /// The policy failed on an observation.
    #[error("the policy failed")]
    Policy(#[source] PolicyError),
    /// A JSON file of the run that does not parse.
    #[error("{what}")]
    Json {
        what: String,
        #[source]
        source: serde_json::Error,
    },
    /// Another process writes the run folder (it holds its lock).
    #[error(
        "{} is being written by {holder}: a run folder has one writer at a time; wait for it to end, or stop it",
        folder.display()
    )]
    Busy {
        folder: std::path::PathBuf,
        holder: pbrsc_files::LockHolder,
    },
    /// `config.toml` no longer holds the settings a checkpoint was trained
    /// with: every checkpoint of the run disagrees alike, so no older one helps.
    #[error("{0}")]
    ConfigEdited(String),
    /// A figure or animation that cannot be drawn.
    #[error("cannot draw a figure")]
    Plot(#[from] pbrsc_plot::PlotError),
    /// A program for an environment pbrsc does not have.
    #[error("no signal schema for `{0}`")]
    UnknownEnv(String),
    /// A run whose memory this machine does not have free.
    #[error(
        "{what} needs about {need_gib:.1} GiB of memory; this machine has {available_gib:.1} GiB \
         available: use fewer --envs{}",
        if *many { " or fewer --jobs" } else { "" }
    )]
    Memory {
        what: String,
        need_gib: f64,
        available_gib: f64,
        many: bool,
    },
    /// `--out` names a run that exists.
    #[error(
        "the run folder {} already exists; continue it with `pbrsc train --resume {}` or choose another --out",
        .0.display(), .0.display()
    )]
    RunExists(std::path::PathBuf),
    /// A folder given as a run that is none.
    #[error("{}: no such run folder", .0.display())]
    NoSuchRun(std::path::PathBuf),
    /// A folder that exists but is not a run folder, and why.
    #[error("{} is not a run folder ({why})", root.display())]
    NotARun {
        root: std::path::PathBuf,
        why: String,
    },
    /// A checkpoint asked for that the run does not have.
    #[error("{} has no checkpoint {wanted}{}", root.display(), have.as_ref().map_or("; train it first".to_string(), |h| format!(" (it has: {h})")))]
    NoCheckpoint {
        root: std::path::PathBuf,
        /// `yet`, `of iteration N`, `at or before iteration N`.
        wanted: String,
        /// The iterations it has, `none` when it has none.
        have: Option<String>,
    },
    /// A `--out` that names a file of a run folder, which would replace it.
    #[error(
        "--out {}: it is a file inside the run folder {}, which pbrsc does not replace with \
         another command's output; choose a path outside it, or a new one",
        path.display(), root.display()
    )]
    OutInsideRun {
        path: std::path::PathBuf,
        root: std::path::PathBuf,
    },
    /// A `--out` that is not a regular file or a new path.
    #[error("--out {}: {source}", path.display())]
    BadOut {
        path: std::path::PathBuf,
        #[source]
        source: pbrsc_files::FileError,
    },
    /// A checkpoint that is not this run's, and why.
    #[error("the checkpoint {} does not belong to {}: {why}", path.display(), root.display())]
    ForeignCheckpoint {
        path: std::path::PathBuf,
        root: std::path::PathBuf,
        why: String,
    },
    /// A checkpoint that cannot be resumed from, and the older ones that can.
    #[error(
        "{problem}\n{hint}; the checkpoints after the one used are set aside (renamed *.discarded)"
    )]
    CheckpointUnusable { problem: String, hint: String },
    /// A resume that would train nothing.
    #[error("{flag}: {} starts at iteration {start}; give more --iterations to continue it (nothing was changed)", root.display())]
    NothingToTrain {
        flag: String,
        root: std::path::PathBuf,
        start: u64,
    },
    /// Training stopped on a fault (a non-finite number, a broken env), and
    /// what was saved.
    #[error("{0}")]
    Stopped(String),
    /// A metrics file whose rows cannot be trusted, and where.
    #[error("{}{}: {what}", path.display(), line.map_or(String::new(), |l| format!(":{l}")))]
    Metrics {
        path: std::path::PathBuf,
        line: Option<usize>,
        what: String,
    },
    /// `metrics.jsonl` gone from a run that has checkpoints.
    #[error(
        "{} is missing, but the run has a checkpoint of iteration {through}: the rows of \
         iterations 1-{through} would be lost (metrics.csv, left as it is, is made from it); \
         restore it",
        path.display()
    )]
    MetricsMissing {
        path: std::path::PathBuf,
        through: u64,
    },
    /// `metrics.jsonl` without some rows a checkpoint committed.
    #[error(
        "{} lacks the rows of iterations {missing} before the checkpoint of iteration \
         {through}; restore the file, or resume from a checkpoint its rows reach (`--checkpoint N`)",
        path.display()
    )]
    MetricsGap {
        path: std::path::PathBuf,
        missing: String,
        through: u64,
    },
    /// A policy whose sizes are not the env's.
    #[error("{} holds a policy for {obs} observations and {actions} actions; the env has {env_obs} and {env_actions}", checkpoint.display())]
    PolicyShape {
        checkpoint: std::path::PathBuf,
        obs: usize,
        actions: usize,
        env_obs: usize,
        env_actions: usize,
    },
    /// A command that works on humanoid runs only, given another.
    #[error("{root}: only humanoid policies are {what}; this run's spec is for `{env}`")]
    NotHumanoid {
        root: String,
        what: &'static str,
        env: String,
    },
    /// An ONNX model that cannot be made of the policy.
    #[error("{}: the policy cannot be exported: {why}", checkpoint.display())]
    Export {
        checkpoint: std::path::PathBuf,
        why: String,
    },
    /// The env lacks a signal the playback reads.
    #[error("the env has no `{0}` signal")]
    MissingSignal(String),
    /// An env to trace that the playback does not have.
    #[error("cannot trace env {env} of {n_envs} envs")]
    NoSuchEnv { env: usize, n_envs: usize },
    /// The run's spec copy and manifest do not agree with what was trained.
    #[error("{0}")]
    SpecCopy(String),
}

impl RunError {
    pub(crate) fn io(what: impl std::fmt::Display, source: std::io::Error) -> RunError {
        RunError::Io {
            what: what.to_string(),
            source,
        }
    }

    pub(crate) fn settings(origin: &str, message: impl std::fmt::Display) -> RunError {
        RunError::Settings {
            origin: origin.to_string(),
            message: message.to_string().trim().to_string(),
        }
    }
}

/// A run folder read back: its settings and its compiled spec.
pub struct LoadedRun {
    pub folder: RunFolder,
    pub config: RunConfig,
    pub compiled: pbrsc_lang::driver::Compiled,
    pub spec: SpecRecord,
}

impl From<pbrsc_env::RobotFileError> for RunError {
    fn from(e: pbrsc_env::RobotFileError) -> Self {
        RunError::RobotFile(Box::new(e))
    }
}

/// Opens a run folder and compiles its copy of the spec (checking it gives
/// the program the run was trained on).
pub fn load_run(root: &std::path::Path) -> Result<LoadedRun, RunError> {
    let folder = RunFolder::open(root)?;
    let path = folder.config_path();
    let text = read_text(&path, "a run's config.toml")?;
    let mut config = RunConfig::from_toml(&text, &path.display().to_string())?;
    // The robot's copy in `robot/` is found below the run folder, wherever it is now.
    config.env.robot.base = Some(folder.root().to_path_buf());
    let robot = match config.env.robot.urdf {
        None => None,
        Some(_) => Some(
            pbrsc_env::Robot::new(&config.env)
                .map_err(|source| RunError::Env {
                    what: format!("{}: the run's robot", folder.root().display()),
                    source: Box::new(source),
                })?
                .schema,
        ),
    };
    let (compiled, spec) = load_spec(&folder.spec_dir(), robot)?;
    Ok(LoadedRun {
        folder,
        config,
        compiled,
        spec,
    })
}

/// The text of `path`, a regular file within the text limit.
pub(crate) fn read_text(path: &std::path::Path, what: &'static str) -> Result<String, RunError> {
    pbrsc_files::read_text(path, pbrsc_files::TEXT_LIMIT, what)
        .map_err(|e| RunError::io(format!("cannot read {}", path.display()), e.into()))
}

impl LoadedRun {
    /// The checkpoint `which` names, checked to be this run's (checksum,
    /// iteration, settings and program): what `play`, `export` and a study's
    /// report use, so that one copied in from another run is refused.
    pub fn checkpoint(&self, which: Which) -> Result<(u64, std::path::PathBuf), RunError> {
        let (iteration, path) = self.folder.checkpoint(which)?;
        let info = verify_checkpoint(&self.folder, &self.config, iteration, &path)?;
        if !info.spec_hash.is_empty() && info.spec_hash != self.spec.fingerprint {
            return Err(RunError::ForeignCheckpoint {
                path,
                root: self.folder.root().to_path_buf(),
                why: format!(
                    "it was trained on program {}, the run's spec is program {}",
                    info.spec_hash, self.spec.fingerprint
                ),
            });
        }
        Ok((iteration, path))
    }
}

/// Whether a command may write its output to `path`, a `--out` the user
/// named: a regular file or a new path (never a device, a FIFO, a directory
/// or a link), and not an existing file inside a run folder.
pub fn check_out(path: &std::path::Path) -> Result<(), RunError> {
    pbrsc_files::check_output(path).map_err(|source| RunError::BadOut {
        path: path.to_path_buf(),
        source,
    })?;
    if !path.exists() {
        return Ok(());
    }
    let absolute = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
    for dir in absolute.ancestors().skip(1) {
        let owned = ["config.toml", ".pbrsc-start"]
            .iter()
            .any(|f| dir.join(f).is_file());
        if owned && dir.join("spec").is_dir() {
            return Err(RunError::OutInsideRun {
                path: path.to_path_buf(),
                root: dir.to_path_buf(),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod commit_tests {
    #[test]
    fn the_commit_is_a_short_hash_marked_when_modified_or_unknown() {
        let hash = super::COMMIT
            .strip_suffix("-modified")
            .unwrap_or(super::COMMIT);
        let short_hash = hash.len() == 12 && hash.bytes().all(|b| b.is_ascii_hexdigit());
        assert!(
            short_hash || super::COMMIT == "unknown",
            "PBRSC_COMMIT is `{}`",
            super::COMMIT
        );
    }
}
