//! `pbrsc signals [ROBOT]`: the signals a spec for ROBOT may read, as a table.

use super::{CliError, Io};
use anyhow::anyhow;
use clap::Args;
use pbrsc_lang::driver::SourceLoader;
use std::path::Path;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct SignalsArgs {
    /// A built-in robot (default: `humanoid`) or a robot file's path.
    #[arg(value_name = "ROBOT")]
    pub env: Option<String>,
}

pub fn run(args: &SignalsArgs, io: &mut Io) -> Result<ExitCode, CliError> {
    let name = args.env.as_deref().unwrap_or(pbrsc_schema::ENV_NAMES[0]);
    let schema = match pbrsc_schema::by_name(name) {
        Some(schema) => schema,
        // Anything else is a robot file, as in a spec's `env "PATH"` line.
        None if Path::new(name).exists() || name.ends_with(".toml") => {
            pbrsc_run::robots::RobotLoader
                .robot(Path::new(name))
                .map_err(|why| anyhow!("{why}"))?
        }
        None => {
            return Err(anyhow!(
                "unknown robot `{name}`: the built-in robots are {}; any other is named by \
                 its robot file's path",
                pbrsc_schema::ENV_NAMES.join(", ")
            ));
        }
    };
    write!(io.out, "{}", schema.table())?;
    Ok(ExitCode::SUCCESS)
}
