//! `pbrsc export RUN [--checkpoint N] [--out FILE | --mujoco DIR]`: a run's
//! policy as an ONNX model, or with what plays it in MuJoCo.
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
    /// Also write, into DIR, what plays the policy in MuJoCo: the model, the
    /// robot as MJCF with pbrsc's actuators, and `run_mujoco.py`.
    #[arg(long, value_name = "DIR", conflicts_with = "out")]
    pub mujoco: Option<PathBuf>,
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
    if let Some(dir) = &args.mujoco {
        let written =
            pbrsc_run::sim_to_sim::write_sim_to_sim(&loaded, iteration, &checkpoint, dir)?;
        writeln!(
            io.out,
            "wrote {}: {} (the policy of {} at iteration {iteration}: `obs` [batch, {}], `actions` \
             [batch, {}]; robot.xml's ground contact time constant {} s). Play it: python {}",
            written.dir.display(),
            pbrsc_run::sim_to_sim::FILES.join(", "),
            args.run.display(),
            written.obs_dim,
            written.action_dim,
            written.timeconst,
            written.dir.join("run_mujoco.py").display()
        )?;
        return Ok(ExitCode::SUCCESS);
    }
    let exported = pbrsc_run::export_policy(&loaded, iteration, &checkpoint)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_out(&args.run, iteration));
    pbrsc_files::write_atomic(&out, &exported.bytes)
        .with_context(|| format!("cannot write {}", out.display()))?;
    writeln!(
        io.out,
        "wrote {} ({} bytes): the policy of {} at iteration {iteration}, input `obs` [batch, {}], output `actions` [batch, {}]",
        out.display(),
        exported.bytes.len(),
        args.run.display(),
        exported.obs_dim,
        exported.action_dim
    )?;
    Ok(ExitCode::SUCCESS)
}
