//! Rendering: the report folder made from an analysis in one pass, its
//! words (`report.md`), its figures (PNG and SVG) and `summary.json`.
//! Nothing here computes a finding; every number comes from the analysis.
//!
//! ```text
//!  OUT/report/
//!    report.md            tables and figure links
//!    learning_curves.*    Fig. 3: baseline return, failures, episode length
//!    shaping_training.*   Fig. 4 (bench): the shaping rewards during training
//!    shaping_terms.*      Fig. 4 (bench): the shaping functions' distributions
//!    sweep.*              Fig. 6 (sweep): final return, height, falls per scale
//!    summary.json         the tables' numbers, per group and per run
//! ```

mod bench;
mod figures;
pub(crate) mod format;
mod summary;
mod sweep;
mod tables;

use std::fmt::Write;

/// The statistical plan, as docs/study/plan.md states it: printed at the
/// end of every report's findings.
const PLAN: &str = include_str!("../../../../docs/study/plan.md");
use std::path::{Path, PathBuf};

use crate::StudyError;
use crate::analyse::{Analysis, Body, Header, Kind};
use crate::render::format::{counted, fixed};

/// Writes the report folder `dir` of `analysis`; returns the path of `report.md`.
pub(crate) fn write_report(analysis: &Analysis, dir: &Path) -> Result<PathBuf, StudyError> {
    std::fs::create_dir_all(dir)
        .map_err(|e| StudyError::io(format!("cannot create {}", dir.display()), e))?;
    let mut md = header(&analysis.header);
    match &analysis.body {
        Body::Bench(bench) => bench::body(analysis, bench, dir, &mut md)?,
        Body::Sweep(sweep) => sweep::body(analysis, sweep, dir, &mut md)?,
    }
    runs_table(analysis, &mut md);
    let report = dir.join("report.md");
    write(&report, md.as_bytes())?;
    let summary = serde_json::to_string_pretty(&summary::summary(analysis)).expect("json");
    write(&dir.join("summary.json"), summary.as_bytes())?;
    Ok(report)
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), StudyError> {
    pbrsc_files::write_atomic(path, bytes)
        .map_err(|e| StudyError::io(format!("cannot write {}", path.display()), e))
}

fn header(h: &Header) -> String {
    let seeds: Vec<String> = h.seeds.iter().map(u64::to_string).collect();
    let (title, groups_shown) = match &h.kind {
        Kind::Bench => ("Bench".to_string(), counted(h.groups, "variant")),
        Kind::Sweep {
            term,
            forms,
            scales,
        } => {
            let keywords: Vec<&str> = forms.iter().map(|f| f.keyword()).collect();
            let title = format!("Sweep of `{term}` ({})", keywords.join(", "));
            // A sweep's groups are its cells, one per form and scale.
            let shown = format!(
                "{} ({} x {})",
                counted(h.groups, "cell"),
                counted(forms.len(), "form"),
                counted(*scales, "scale")
            );
            (title, shown)
        }
    };
    let mut md = format!("# {title}: `{}`\n\n", h.spec);
    let _ = writeln!(
        md,
        "{groups_shown} x {} ({}) of `{}`: profile `{}`, {} envs, {} iterations per run, \
         {}. Every number and figure here is computed from those runs' files \
         (`metrics.jsonl` and checkpoints in `runs/`, or the records made from them in \
         `records/`) by pbrsc {} (commit {}) at {}.{}\n",
        counted(h.seeds.len(), "seed"),
        seeds.join(", "),
        h.spec,
        h.profile,
        h.n_envs,
        h.target,
        counted(h.runs, "run"),
        h.version,
        h.commit,
        h.made_at,
        recorded_note(&h.recorded),
    );
    if !h.partial.is_empty() {
        let partial: Vec<String> = h
            .partial
            .iter()
            .map(|(name, done)| format!("`{name}` ({done} of {})", h.target))
            .collect();
        let _ = writeln!(
            md,
            "**Partial:** these runs have not reached the end yet and are reported as far as \
             they got: {}.\n",
            partial.join(", ")
        );
    }
    md
}

/// Which runs the report read from their records rather than their folders.
fn recorded_note(recorded: &[String]) -> String {
    if recorded.is_empty() {
        return String::new();
    }
    let names: Vec<String> = recorded.iter().map(|n| format!("`{n}`")).collect();
    format!(
        " The runs {} were read from their records in `records/` (the numbers their folders \
         gave when they were collected; the folders are not here).",
        names.join(", ")
    )
}

fn runs_table(analysis: &Analysis, md: &mut String) {
    let _ = writeln!(md, "## Runs\n");
    let _ = writeln!(
        md,
        "| run | seed | iterations | final baseline return | final training failure rate | \
         base height (m) | v_x error (m/s) | robots that fell | wall time (s) | trained by (commits) |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|");
    for row in &analysis.runs {
        let run = row.run;
        let last = run.rows.last();
        let failures = row.final_failure_rate.map(|f| f * 100.0);
        let _ = writeln!(
            md,
            "| [{}]({}) | {} | {} | {} | {} % | {} | {} | {} % | {} | {} |",
            run.name,
            match &run.record {
                Some(file) => format!("../records/{}", file.display()),
                None => format!("../runs/{}/", run.name),
            },
            run.seed,
            last.map_or(0, |r| r.iteration),
            fixed(run.final_baseline, 3),
            fixed(failures, 1),
            fixed(Some(run.policy.mean_height), 3),
            fixed(Some(run.policy.mean_abs_vx_error), 3),
            fixed(Some(run.policy.fall_rate * 100.0), 1),
            fixed(last.map(|r| r.wall_seconds), 0),
            run.commits.join(", "),
        );
    }
    if let Some(args) = &analysis.rerun {
        let _ = writeln!(
            md,
            "\nEach run is one `pbrsc train` (OUT is the study folder; the other runs \
             differ in `--shaping`, `--weight` and `--seed` as their names say). The \
             first run of this study:\n\n```sh\npbrsc {}\n```\n",
            args.join(" ")
        );
    }
}
