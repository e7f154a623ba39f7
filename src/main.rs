//! The `pbrsc` binary: parse the command line, run it, turn the outcome into an exit code.
//!
//! The command line (clap types, one file per subcommand) lives on this side;
//! the library holds everything the commands do.

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
