//! Studies: `pbrsc bench` (a spec's baseline, DRS and PBRS variants over
//! seeds) and `pbrsc sweep` (one term's weight over scales), run as jobs on
//! a backend (local processes or a Slurm job array), resumable, and
//! reported from the runs' own files.
//!
//! ```text
//!  Study ─ plan ─▶ PlannedRun per (group, seed) ─ state (finished? resume? new?)
//!    └─ backend: local pool │ Slurm array ─▶ pbrsc study-job ─▶ pbrsc train [--resume]
//!    └─ collect (metrics, policies played on a probe program) ─ report ─▶ OUT/report/
//! ```
//!
//! A study folder:
//!
//! ```text
//!  OUT/
//!    runs/<run>/        one `pbrsc train` run folder per (variant or scale, seed)
//!    logs/<run>.log     each local job's output, every attempt appended
//!    status/<run>.json  what the last job of the run found, did, and how it ended
//!    slurm/             the sbatch script, job.json, the tasks' logs
//!    report/            report.md, figures (PNG, SVG), summary.json
//! ```

mod backend;
mod collect;
mod execute;
mod figures;
mod job;
mod local;
mod plan;
mod report;
mod sections;
mod slurm;
mod state;
mod stats;

pub use backend::{JobResult, local_sizing};
pub use collect::{ProbeSettings, RunData, ShapingValues};
pub use execute::{Backend, ReportOptions, StudyOptions, StudyOutcome, run_study};
pub use job::{JobSpec, JobState, JobStatus, run_job};
pub use plan::{PlannedRun, Study, StudyKind, TrainSettings, scale_label};
pub use slurm::{SlurmJob, SlurmOptions};
pub use state::RunState;
pub use stats::Spread;

use std::fmt;

/// A study that cannot be planned, run or reported, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyError(pub String);

impl fmt::Display for StudyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for StudyError {}
