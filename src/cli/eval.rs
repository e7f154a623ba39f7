//! `pbrsc eval FILE [--shaping ...] --trajectory IN.csv [--out OUT.csv] [--progress N[,STEPS]]`: rewards along a logged trajectory.
//!
//! Each row is one control step of one env. The first row, and every row
//! after one with `done` = 1, starts an episode: the evaluator is reset with
//! that row's signals and then evaluates it, so no potential difference
//! crosses an episode boundary and the history starts at zero. Output:
//! `step,total,<term>...`, one row per input row; nothing is written on error.

use super::{CliError, Io, ShapingArg, compile_reporting};
use anyhow::Context;
use anyhow::anyhow;
use clap::Args;
use pbrsc_eval::{Evaluator, rewards_of_csv};
use pbrsc_lang::check::Progress;
use pbrsc_lang::driver::CompileOptions;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct EvalArgs {
    /// The spec to evaluate.
    pub file: PathBuf,
    /// The form of `shape` terms, over the spec's own `shaping` setting.
    #[arg(long, value_enum)]
    pub shaping: Option<ShapingArg>,
    /// The trajectory: CSV with a header of signal components.
    #[arg(long, value_name = "IN.csv")]
    pub trajectory: PathBuf,
    /// Where to write the rewards (standard output if left out).
    #[arg(long, value_name = "OUT.csv")]
    pub out: Option<PathBuf>,
    /// Write the rewards even if some are NaN or infinite (each is still warned about).
    #[arg(long)]
    pub allow_nonfinite: bool,
    /// The training progress a curriculum's weights and constants take
    /// (iterations done, and env steps done; default 0,0).
    #[arg(long, value_name = "ITERATIONS[,ENV_STEPS]", value_parser = parse_progress)]
    pub progress: Option<Progress>,
}

/// `200` or `200,2457600`: iterations done, and env steps done.
fn parse_progress(text: &str) -> Result<Progress, String> {
    let (iterations, env_steps) = text.split_once(',').unwrap_or((text, "0"));
    let count = |s: &str, what: &str| {
        s.trim()
            .parse::<u64>()
            .map_err(|_| format!("`{}`: {what} must be a whole number of 0 or more", s.trim()))
    };
    Ok(Progress {
        iterations: count(iterations, "iterations")?,
        env_steps: count(env_steps, "env steps")?,
    })
}

pub fn run(args: &EvalArgs, io: &mut Io) -> Result<ExitCode, CliError> {
    let options = CompileOptions {
        shaping: args.shaping.map(|s| s.0),
        ..CompileOptions::default()
    };
    let Some(compiled) = compile_reporting(&args.file, &options, io)? else {
        return Ok(ExitCode::FAILURE);
    };
    let program = &compiled.program;
    let schema = compiled.checked.schema.clone();
    if let Some(out) = &args.out {
        pbrsc_run::check_out(out)?;
    }
    let trajectory_name = args.trajectory.display();
    // A regular file within the data limit, streamed: one row in memory at a time.
    let file = pbrsc_files::open_input(&args.trajectory, pbrsc_files::DATA_LIMIT, "a trajectory")
        .map_err(|e| anyhow!("cannot read `{trajectory_name}`: {e}"))?;
    let mut required = program.signals_read();
    required.extend(schema.lookup("done"));
    let mut evaluator = Evaluator::new(program, &schema, 1).map_err(anyhow::Error::new)?;
    evaluator.set_progress(args.progress.unwrap_or_default());
    let input = std::io::BufReader::new(file);
    let rows = rewards_of_csv(input, &mut evaluator, &schema, &required)
        .with_context(|| format!("`{trajectory_name}`"))?;
    let names: Vec<&str> = std::iter::once("total")
        .chain(program.terms().iter().map(|t| t.name.as_str()))
        .collect();
    let nonfinite = warn_nonfinite(&rows, &names, io)?;
    if nonfinite > 0 && !args.allow_nonfinite {
        writeln!(
            io.err,
            "error: {nonfinite} reward value(s) are not finite; nothing was written \
             (`--allow-nonfinite` writes them anyway)"
        )?;
        return Ok(ExitCode::FAILURE);
    }
    let csv = to_csv(program.terms().iter().map(|t| t.name.as_str()), &rows)?;
    match &args.out {
        Some(path) => pbrsc_files::write_atomic(path, &csv)
            .with_context(|| format!("cannot write `{}`", path.display()))?,
        None => io.out.write_all(&csv)?,
    }
    Ok(ExitCode::SUCCESS)
}

/// Warns about every NaN or infinite value, naming its row (the step) and
/// term; returns how many there were.
fn warn_nonfinite(rows: &[Vec<f32>], names: &[&str], io: &mut Io) -> Result<usize, CliError> {
    let mut count = 0;
    for (step, values) in rows.iter().enumerate() {
        for (value, name) in values.iter().zip(names) {
            if !value.is_finite() {
                count += 1;
                writeln!(io.err, "warning: step {step}: `{name}` is {value}")?;
            }
        }
    }
    Ok(count)
}

fn to_csv<'a>(
    terms: impl Iterator<Item = &'a str>,
    rows: &[Vec<f32>],
) -> Result<Vec<u8>, CliError> {
    let fail = |e: csv::Error| anyhow!("cannot format the output: {e}");
    let mut writer = csv::Writer::from_writer(Vec::new());
    let header: Vec<&str> = ["step", "total"].into_iter().chain(terms).collect();
    writer.write_record(&header).map_err(fail)?;
    for (step, values) in rows.iter().enumerate() {
        let mut record = vec![step.to_string()];
        // `{}` of an f32 is its shortest round-trip form: reading it back is exact.
        record.extend(values.iter().map(|v| v.to_string()));
        writer.write_record(&record).map_err(fail)?;
    }
    writer.into_inner().context("cannot format the output")
}
