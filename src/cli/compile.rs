//! `pbrsc compile FILE [--shaping direct|potential|off] [--weight NAME=SCALE]...`: print the program's IR.

use super::{CliError, Io, ShapingArg};
use clap::Args;
use pbrsc::driver::{CompileOptions, WeightScale, compile_file};
use std::path::PathBuf;
use std::process::ExitCode;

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
}

pub fn run(args: &CompileArgs, io: &mut Io) -> Result<ExitCode, CliError> {
    let options = CompileOptions {
        shaping: args.shaping.map(|s| s.0),
        weight_scales: args.weight.clone(),
    };
    match compile_file(&args.file, &options) {
        Ok(compiled) => {
            if !compiled.warnings.is_empty() {
                writeln!(io.err, "{}", compiled.render_warnings(io.color))?;
            }
            write!(io.out, "{}", compiled.program.dump())?;
            writeln!(io.out, "\nfingerprint {}", compiled.program.fingerprint())?;
            Ok(ExitCode::SUCCESS)
        }
        Err(failure) => {
            writeln!(io.err, "{}", failure.render(io.color))?;
            Ok(ExitCode::FAILURE)
        }
    }
}
