//! The command-line interface: one file per subcommand, dispatched from here.
//!
//! Each subcommand is a clap `Args` struct and a `run` function that writes
//! to the [`Io`] it is given, so tests can run it in-process. Adding one is
//! adding a file and a line to [`Command`] and [`run`].

mod bench;
mod check;
mod compile;
mod eval;
mod explain;
mod export;
mod play;
mod plot;
mod signals;
mod sweep;
mod train;

use clap::{Parser, Subcommand, ValueEnum};
use std::io::{self, IsTerminal, Write};
use std::process::ExitCode;

/// Reward specs compiled to batched evaluators, a humanoid env and a PPO trainer.
#[derive(Parser, Debug)]
#[command(name = "pbrsc", version = pbrsc_run::VERSION, about)]
pub struct Cli {
    /// When to colour diagnostics.
    #[arg(long, global = true, value_enum, default_value_t = ColorChoice::Auto)]
    pub color: ColorChoice,
    /// On an error, print each of its causes on a line of its own.
    #[arg(long, global = true)]
    pub verbose: bool,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Check specs and print their diagnostics (exit 1 if any has an error).
    Check(check::CheckArgs),
    /// Compile a spec and print its IR.
    Compile(compile::CompileArgs),
    /// Evaluate a spec along a logged trajectory (CSV) of one env.
    Eval(eval::EvalArgs),
    /// Explain a diagnostic code: what it means, a spec that triggers it, the fix.
    Explain(explain::ExplainArgs),
    /// The signals an environment offers specs: name, aliases, shape, unit, meaning.
    Signals(signals::SignalsArgs),
    /// Train a policy on a reward spec (or continue a run with --resume).
    Train(train::TrainArgs),
    /// Export a run's policy (the mean action) as an ONNX model.
    Export(export::ExportArgs),
    /// Play a trained policy: velocity tracking, falls, a tracking plot and an animation.
    Play(play::PlayArgs),
    /// Plot learning curves of runs, grouped by variant (PBRS, DRS, baseline).
    Plot(plot::PlotArgs),
    /// Train a spec's baseline, DRS and PBRS variants over seeds and report them.
    Bench(bench::BenchArgs),
    /// Train one term's weight times each scale over seeds and report the sensitivity.
    Sweep(sweep::SweepArgs),
    /// One run of a bench or sweep, as its backend runs it.
    #[command(hide = true)]
    StudyJob(bench::StudyJobArgs),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ColorChoice {
    Auto,
    Always,
    Never,
}

/// `--shaping`, `--form`: a study variant by its spec keyword (`potential`),
/// or by its folder tag (`pbrs`) as an alias.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ShapingArg(pub pbrsc_lang::Shaping);

/// `--variants`: a study variant by its folder tag (`pbrs`), or by its spec
/// keyword as an alias.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct VariantArg(pub pbrsc_lang::Shaping);

const VARIANTS: [pbrsc_lang::Shaping; 3] = pbrsc_lang::Shaping::ALL;

fn variant_help(shaping: pbrsc_lang::Shaping) -> &'static str {
    match shaping {
        pbrsc_lang::Shaping::Direct => "shaping terms added directly (DRS)",
        pbrsc_lang::Shaping::Potential => "shaping terms as potential differences (PBRS)",
        pbrsc_lang::Shaping::Off => "shaping terms left out (the baseline)",
    }
}

impl ValueEnum for ShapingArg {
    fn value_variants<'a>() -> &'a [Self] {
        const ALL: [ShapingArg; 3] = [
            ShapingArg(VARIANTS[0]),
            ShapingArg(VARIANTS[1]),
            ShapingArg(VARIANTS[2]),
        ];
        &ALL
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        let value = clap::builder::PossibleValue::new(self.0.keyword());
        Some(value.alias(self.0.tag()).help(variant_help(self.0)))
    }
}

impl ValueEnum for VariantArg {
    fn value_variants<'a>() -> &'a [Self] {
        const ALL: [VariantArg; 3] = [
            VariantArg(VARIANTS[0]),
            VariantArg(VARIANTS[1]),
            VariantArg(VARIANTS[2]),
        ];
        &ALL
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        let value = clap::builder::PossibleValue::new(self.0.tag());
        Some(value.alias(self.0.keyword()).help(variant_help(self.0)))
    }
}

/// Where a subcommand writes, and whether diagnostics are coloured.
pub struct Io<'a> {
    pub out: &'a mut dyn Write,
    pub err: &'a mut dyn Write,
    pub color: bool,
}

/// A failure that is not a spec's diagnostics (those are printed as they
/// are): the library's typed error with the context the command adds.
pub type CliError = anyhow::Error;

/// Compiles `file` for a command that goes on with the program: its
/// warnings printed, or its errors printed and `None` (the command then
/// exits with failure, the diagnostics being the whole message).
fn compile_reporting(
    file: &std::path::Path,
    options: &pbrsc_lang::driver::CompileOptions,
    io: &mut Io,
) -> Result<Option<pbrsc_lang::driver::Compiled>, CliError> {
    match pbrsc_lang::driver::compile_with(&pbrsc_run::robots::RobotLoader, file, options) {
        Ok(compiled) => {
            if !compiled.warnings.is_empty() {
                writeln!(io.err, "{}", compiled.render_warnings(io.color))?;
            }
            Ok(Some(compiled))
        }
        Err(failure) => {
            writeln!(io.err, "{}", failure.render(io.color))?;
            Ok(None)
        }
    }
}

/// Runs a parsed command line.
pub fn run(cli: &Cli, io: &mut Io) -> Result<ExitCode, CliError> {
    match &cli.command {
        Command::Check(args) => check::run(args, io),
        Command::Compile(args) => compile::run(args, io),
        Command::Eval(args) => eval::run(args, io),
        Command::Explain(args) => explain::run(args, io),
        Command::Signals(args) => signals::run(args, io),
        Command::Train(args) => train::run(args, io),
        Command::Export(args) => export::run(args, io),
        Command::Play(args) => play::run(args, io),
        Command::Plot(args) => plot::run(args, io),
        Command::Bench(args) => bench::run(args, io),
        Command::Sweep(args) => sweep::run(args, io),
        Command::StudyJob(args) => bench::run_job(args, io),
    }
}

fn use_color(choice: ColorChoice) -> bool {
    match choice {
        ColorChoice::Always => true,
        ColorChoice::Never => false,
        ColorChoice::Auto => std::env::var_os("NO_COLOR").is_none() && io::stderr().is_terminal(),
    }
}

/// Parses `std::env::args` and runs the chosen subcommand.
pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    // Unlocked handles: each write takes the lock for itself, so a signal
    // handler on another thread can still print.
    let (mut out, mut err) = (io::stdout(), io::stderr());
    let mut io = Io {
        out: &mut out,
        err: &mut err,
        color: use_color(cli.color),
    };
    match run(&cli, &mut io) {
        Ok(code) => code,
        Err(e) => {
            let _ = report(&e, cli.verbose, io.err);
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes on one line, a cause its message already says
/// left out (so that no line reads "X: Y: X: Y").
fn one_line(error: &CliError) -> String {
    let mut text = String::new();
    for cause in error.chain() {
        let part = cause.to_string();
        if text.contains(&part) {
            continue;
        }
        if !text.is_empty() {
            text.push_str(": ");
        }
        text.push_str(&part);
    }
    text
}

/// `error: what: why` on one line; with `--verbose`, the error and then
/// each cause on a line of its own.
fn report(error: &CliError, verbose: bool, err: &mut dyn Write) -> io::Result<()> {
    if !verbose {
        return writeln!(err, "error: {}", one_line(error));
    }
    writeln!(err, "error: {error}")?;
    for cause in error.chain().skip(1) {
        writeln!(err, "  caused by: {cause}")?;
    }
    Ok(())
}
