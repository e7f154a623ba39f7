//! `pbrsc compile FILE [--shaping direct|potential|off] [--weight NAME=SCALE]... [--emit ir|python] [--out FILE]`: the program's IR, or the reward as a Python module.

use super::{CliError, Io, ShapingArg, compile_reporting};
use anyhow::Context;
use clap::{Args, ValueEnum};
use pbrsc_lang::driver::{CompileOptions, WeightScale};
use pbrsc_python::{ModuleInfo, emit_python};
use std::path::PathBuf;
use std::process::ExitCode;

/// What `compile` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Emit {
    /// The optimised IR as text, and its fingerprint.
    Ir,
    /// A Python module computing the reward on NumPy arrays or PyTorch tensors.
    Python,
}

#[derive(Args, Debug)]
pub struct CompileArgs {
    /// The spec to compile.
    pub file: PathBuf,
    /// The form of `shape` terms, over the spec's own `shaping` setting.
    #[arg(long, value_enum)]
    pub shaping: Option<ShapingArg>,
    /// Multiply one term's weight in the chosen variant: `--weight height=2`.
    #[arg(long, value_name = "NAME=SCALE")]
    pub weight: Vec<WeightScale>,
    /// What to write.
    #[arg(long, value_enum, default_value = "ir")]
    pub emit: Emit,
    /// Write to this file (atomically) instead of standard output.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

pub fn run(args: &CompileArgs, io: &mut Io) -> Result<ExitCode, CliError> {
    let options = CompileOptions {
        shaping: args.shaping.map(|s| s.0),
        weight_scales: args.weight.clone(),
    };
    let Some(compiled) = compile_reporting(&args.file, &options, io)? else {
        return Ok(ExitCode::FAILURE);
    };
    let program = &compiled.program;
    let text = match args.emit {
        Emit::Ir => format!(
            "{}\nfingerprint {}\n",
            program.dump(),
            program.fingerprint()
        ),
        Emit::Python => {
            // The header names the spec without a machine's absolute path.
            let info = ModuleInfo::new(pbrsc_run::run_label(&args.file), &compiled.checked.schema);
            emit_python(program, &info)
        }
    };
    if let Some(out) = &args.out {
        pbrsc_run::check_out(out)?;
    }
    match &args.out {
        Some(out) => {
            pbrsc_files::write_atomic(out, text.as_bytes())
                .with_context(|| format!("cannot write {}", out.display()))?;
            writeln!(io.out, "wrote {}", out.display())?;
        }
        None => write!(io.out, "{text}")?,
    }
    Ok(ExitCode::SUCCESS)
}
