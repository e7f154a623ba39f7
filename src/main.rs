//! The `pbrsc` binary: parse the command line, run it, turn the outcome into an exit code.

fn main() -> std::process::ExitCode {
    pbrsc::cli::main()
}
