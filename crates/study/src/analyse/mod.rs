//! Analysis: every number, test and verdict of a study's report, computed
//! from its runs' data (their folders, or their records) alone, as values
//! that `render` turns into words and figures.
//!
//! ```text
//!  PlannedRun ─ collect (folder, or record) ─▶ RunData ─ groups ─▶ Analysis
//!    Analysis: header facts, per-group numbers, per-run rows, figure data,
//!              the bench's or the sweep's findings (each numbers + verdict)
//! ```

pub(crate) mod bench;
pub(crate) mod collect;
pub(crate) mod data;
#[cfg(test)]
pub(crate) mod fixtures;
pub(crate) mod groups;
pub(crate) mod inference;
pub(crate) mod paper;
pub(crate) mod planned;
pub(crate) mod record;
pub(crate) mod shaping;
pub(crate) mod stats;
pub(crate) mod sweep;
pub(crate) mod turns;
pub(crate) mod verdict;

pub(crate) mod study;
pub(crate) mod tables;

pub(crate) use study::{Analysis, BenchAnalysis, Body, Header, Input, Kind, analyse};
