//! `pbrsc check FILE...`: every diagnostic of every spec; exit 0 when none has an error.

use super::{CliError, Io};
use clap::Args;
use pbrsc_lang::driver::{CompileOptions, compile_with};
use pbrsc_run::robots::RobotLoader;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct CheckArgs {
    /// Spec files to check.
    #[arg(required = true)]
    pub files: Vec<PathBuf>,
}

fn count(n: usize, what: &str) -> String {
    format!("{n} {what}{}", if n == 1 { "" } else { "s" })
}

pub fn run(args: &CheckArgs, io: &mut Io) -> Result<ExitCode, CliError> {
    let mut failed = false;
    for path in &args.files {
        let name = path.display();
        match compile_with(&RobotLoader, path, &CompileOptions::default()) {
            Ok(compiled) => {
                if !compiled.warnings.is_empty() {
                    writeln!(io.err, "{}", compiled.render_warnings(io.color))?;
                }
                let terms = compiled.checked.n_terms();
                let mut summary = format!("{name}: ok, {}", count(terms, "term"));
                if !compiled.warnings.is_empty() {
                    summary += &format!(", {}", count(compiled.warnings.len(), "warning"));
                }
                writeln!(io.out, "{summary}")?;
            }
            Err(failure) => {
                failed = true;
                writeln!(io.err, "{}", failure.render(io.color))?;
                let errors = failure.errors().count();
                let warnings = failure.diagnostics.len() - errors;
                let mut summary = format!("{name}: {}", count(errors, "error"));
                if warnings > 0 {
                    summary += &format!(", {}", count(warnings, "warning"));
                }
                writeln!(io.out, "{summary}")?;
            }
        }
    }
    Ok(if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    })
}
