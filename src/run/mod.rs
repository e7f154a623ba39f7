//! Training runs on disk: the resolved settings, the spec and its IR, the
//! metrics, checkpoints and log of one run, and the loop that fills them.
//!
//! ```text
//!  RUN/
//!    config.toml        the resolved RunConfig (profile, env, ppo, seed, sizes)
//!    spec/              copies of the spec and every file it includes, manifest.json
//!    program.ir         the compiled IR of the variant being trained
//!    metrics.csv        one row per iteration (metrics.jsonl: the same as JSON lines)
//!    checkpoints/       iter_000050.ckpt ... (the newest `keep_checkpoints`, and the last)
//!    log.txt            what happened, in words
//! ```
//!
//! A run folder is self-contained: `play`, `plot`, `--resume` and the study
//! reports need nothing outside it.

mod config;
mod folder;
mod metrics;
mod playback;
mod spec;
mod train;

pub use config::{Overrides, Profile, RunConfig, parse_set, resolve};
pub(crate) use folder::utc_now;
pub use folder::{RunFolder, Which, checkpoint_name};
pub use metrics::{MetricsRow, read_metrics};
pub use playback::{PlayRecord, PlaySettings, PlaySummary, RobotPose, TraceRow, play};
pub use spec::{SpecRecord, load_spec, save_spec};
pub use train::{TrainOptions, TrainOutcome, build_env, train};

use std::fmt;

/// A run that cannot start, continue or be read, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct RunError(pub String);

impl RunError {
    pub(crate) fn config(key: &str, why: impl fmt::Display) -> RunError {
        RunError(format!("invalid setting `{key}`: {why}"))
    }

    pub(crate) fn io(what: impl fmt::Display, e: std::io::Error) -> RunError {
        RunError(format!("{what}: {e}"))
    }
}

impl fmt::Display for RunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for RunError {}

/// A run folder read back: its settings and its compiled spec.
pub struct LoadedRun {
    pub folder: RunFolder,
    pub config: RunConfig,
    pub compiled: crate::driver::Compiled,
    pub spec: SpecRecord,
}

/// Opens a run folder and compiles its copy of the spec (checking it gives
/// the program the run was trained on).
pub fn load_run(root: &std::path::Path) -> Result<LoadedRun, RunError> {
    let folder = RunFolder::open(root)?;
    let path = folder.config_path();
    let text = std::fs::read_to_string(&path)
        .map_err(|e| RunError::io(format!("cannot read {}", path.display()), e))?;
    let config = RunConfig::from_toml(&text, &path.display().to_string())?;
    let (compiled, spec) = load_spec(&folder.spec_dir())?;
    Ok(LoadedRun {
        folder,
        config,
        compiled,
        spec,
    })
}
