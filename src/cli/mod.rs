//! The command-line interface: one file per subcommand, dispatched from here.

use clap::Parser;
use std::process::ExitCode;

/// Reward specs compiled to batched evaluators, a humanoid env and a PPO trainer.
#[derive(Parser, Debug)]
#[command(name = "pbrsc", version, about)]
pub struct Cli {}

/// Parses `std::env::args` and runs the chosen subcommand.
pub fn main() -> ExitCode {
    let _cli = Cli::parse();
    ExitCode::SUCCESS
}
