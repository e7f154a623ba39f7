//! `pbrsc export RUN [--checkpoint N] [--out FILE]`: a run's policy as an ONNX model.
//!
//! The checkpoint is chosen by the one rule (`RunFolder::checkpoint`); the
//! model is built in memory and then written atomically, so bad input writes
//! nothing.

use super::{CliError, Io};
use anyhow::Context;
use clap::Args;
use pbrsc_run::Which;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct ExportArgs {
    /// The run folder (made by `pbrsc train`).
    pub run: PathBuf,
    /// The iteration whose checkpoint to export (default: the newest).
    #[arg(long, value_name = "N")]
    pub checkpoint: Option<u64>,
    /// The ONNX file to write (default: RUN/policy_iter_NNNNNN.onnx).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

fn default_out(run: &Path, iteration: u64) -> PathBuf {
    let name = pbrsc_run::checkpoint_name(iteration).replace(".ckpt", ".onnx");
    run.join(format!("policy_{name}"))
}

pub fn run(args: &ExportArgs, io: &mut Io) -> Result<ExitCode, CliError> {
    if let Some(out) = &args.out {
        pbrsc_run::check_out(out)?;
    }
    let loaded = pbrsc_run::load_run(&args.run)?;
    let which = args.checkpoint.map_or(Which::Newest, Which::Exactly);
    // Checked to be this run's: a checkpoint copied in from another is refused.
    let (iteration, checkpoint) = loaded.checkpoint(which)?;
    let bytes = pbrsc_run::export_policy(&loaded, iteration, &checkpoint)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_out(&args.run, iteration));
    pbrsc_files::write_atomic(&out, &bytes)
        .with_context(|| format!("cannot write {}", out.display()))?;
    writeln!(
        io.out,
        "wrote {} ({} bytes): the policy of {} at iteration {iteration}, input `obs` [batch, 38], output `actions` [batch, 10]",
        out.display(),
        bytes.len(),
        args.run.display()
    )?;
    Ok(ExitCode::SUCCESS)
}
