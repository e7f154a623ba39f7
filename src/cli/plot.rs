//! `pbrsc plot RUN... [--out DIR]`: learning curves of training runs, grouped
//! by variant (PBRS, DRS, baseline), as PNG and SVG.
//!
//! Every run is read and both figures drawn before anything is written.

use super::{CliError, Io};
use anyhow::Context;
use clap::Args;
use pbrsc::plot::{self, runs};
use pbrsc::run::{self, RunError};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct PlotArgs {
    /// Run folders (made by `pbrsc train`); runs of the same variant are averaged.
    #[arg(required = true, value_name = "RUN")]
    pub runs: Vec<PathBuf>,
    /// The output folder (default: `plots/` next to the first run).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

/// A run's curves: its metrics and its spec's variant and terms.
fn read_run(path: &Path) -> Result<runs::RunCurves, RunError> {
    let loaded = run::load_run(path)?;
    let rows = run::read_metrics(&loaded.folder)?;
    if rows.is_empty() {
        return Err(RunError::Invalid(format!(
            "{} has no iterations recorded yet (metrics.jsonl is empty)",
            path.display()
        )));
    }
    let program = &loaded.compiled.program;
    Ok(runs::RunCurves {
        name: run::run_label(path),
        variant: program.variant().label().to_string(),
        rows,
        terms: program
            .terms()
            .iter()
            .map(|t| (t.name.clone(), t.baseline))
            .collect(),
    })
}

fn default_out(first_run: &Path) -> PathBuf {
    match first_run.parent() {
        Some(parent) => parent.join("plots"),
        None => PathBuf::from("plots"),
    }
}

fn print_table(io: &mut Io, curves: &[runs::RunCurves]) -> Result<(), CliError> {
    writeln!(
        io.out,
        "{:<10} {:>5} {:>10} {:>22} {:>14}",
        "variant", "runs", "iterations", "final baseline return", "final failures"
    )?;
    for v in runs::summarize(curves) {
        let baseline = v
            .final_baseline_return
            .map_or("-".to_string(), |(m, s)| format!("{m:.3} ± {s:.3}"));
        let failures = v
            .final_failure_rate
            .map_or("-".to_string(), |f| format!("{:.1}%", f * 100.0));
        writeln!(
            io.out,
            "{:<10} {:>5} {:>10} {:>22} {:>14}",
            v.variant, v.runs, v.iterations, baseline, failures
        )?;
    }
    let window = runs::smoothing_window(curves.iter().map(|c| c.rows.len()).max().unwrap_or(0));
    writeln!(
        io.out,
        "(final: the last iteration all runs of a variant reached; smoothed over {window} iteration{}; ± is 1 std over runs)",
        if window == 1 { "" } else { "s" }
    )?;
    Ok(())
}

pub fn run(args: &PlotArgs, io: &mut Io) -> Result<ExitCode, CliError> {
    let curves = args
        .runs
        .iter()
        .map(|path| read_run(path))
        .collect::<Result<Vec<_>, _>>()
        .map_err(anyhow::Error::new)?;
    let draw = |figure: &plot::Figure| plot::render(figure).map_err(anyhow::Error::new);
    let learning = draw(&runs::learning_figure(&curves))?;
    let terms = draw(&runs::term_figure(&curves))?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_out(&args.runs[0]));
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut written = Vec::new();
    for (stem, figure) in [("learning_curves", &learning), ("terms", &terms)] {
        let paths = figure.save(&out.join(stem)).map_err(anyhow::Error::new)?;
        written.extend(paths);
    }
    print_table(io, &curves)?;
    for path in written {
        writeln!(io.out, "wrote {}", path.display())?;
    }
    Ok(ExitCode::SUCCESS)
}
