//! `pbrsc train SPEC ...`: train a policy on a reward spec; `--resume RUN` continues a run.

use super::{CliError, Io, ShapingArg, compile_reporting};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use pbrsc_lang::driver::{CompileOptions, WeightScale};
use pbrsc_run::{Lines, MetricsRow, Overrides, Profile, Progress, TrainOptions, TrainOutcome};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

#[derive(Args, Debug)]
pub struct TrainArgs {
    /// The reward spec to train on.
    #[arg(required_unless_present = "resume")]
    pub spec: Option<PathBuf>,
    /// The form of `shape` terms, over the spec's own `shaping` setting.
    #[arg(long, value_enum)]
    pub shaping: Option<ShapingArg>,
    /// Multiply one term's weight in the form being trained: `--weight height=2`.
    #[arg(long, value_name = "NAME=SCALE")]
    pub weight: Vec<WeightScale>,
    #[command(flatten)]
    pub run: RunSettingsArgs,
    #[arg(long)]
    pub seed: Option<u64>,
    /// The run folder (default: runs/<spec>-<variant>-seed<seed>, e.g. runs/shaped-drs-seed1).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Continue the run in this folder from its newest checkpoint (from
    /// iteration 0, with its saved settings, when it has none yet).
    #[arg(long, value_name = "RUN", conflicts_with_all = ["spec", "shaping", "weight", "config", "set", "seed", "n_envs", "out"])]
    pub resume: Option<PathBuf>,
    /// With --resume: continue from the checkpoint of this iteration instead
    /// of the newest (the later ones are set aside as *.discarded).
    #[arg(long, value_name = "N", requires = "resume")]
    pub checkpoint: Option<u64>,
    /// Print a line per few iterations instead of a progress bar.
    #[arg(long)]
    pub no_progress: bool,
}

/// The settings of a run that `train`, `bench` and `sweep` take alike.
#[derive(Args, Debug)]
pub struct RunSettingsArgs {
    /// Embedded defaults: `cpu` (sized for a 2-core machine) or `paper` (the study exactly).
    #[arg(long, value_enum, default_value_t = ProfileArg::Cpu)]
    pub profile: ProfileArg,
    /// A TOML file with settings over the profile's (any subset of a run's config.toml).
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// One setting, over the profile and --config: `--set ppo.gamma=0.98`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Parallel simulated robots (of each run).
    #[arg(long = "envs", value_name = "N")]
    pub n_envs: Option<usize>,
    /// PPO iterations of each run (raising it continues a run: `--resume`, or a study again).
    #[arg(long)]
    pub iterations: Option<u64>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ProfileArg {
    Cpu,
    Paper,
}

impl From<ProfileArg> for Profile {
    fn from(arg: ProfileArg) -> Profile {
        match arg {
            ProfileArg::Cpu => Profile::Cpu,
            ProfileArg::Paper => Profile::Paper,
        }
    }
}

/// Set by Ctrl-C or SIGTERM; the training loop saves a checkpoint and stops when it sees it.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// SIGINT and SIGTERM (what `kill`, systemd and Slurm send) alike: the
/// `termination` feature of `ctrlc`. The handler runs on its own thread and
/// the main thread never holds the stderr lock for long, so the message
/// appears at once and a second signal is seen.
fn watch_for_interrupt() {
    // A second signal stops at once, for a user who will not wait for the iteration to end.
    let _ = ctrlc::set_handler(|| {
        if INTERRUPTED.swap(true, Ordering::SeqCst) {
            eprintln!(
                "\ninterrupt again: quitting now, without a checkpoint (the run resumes from its last one)"
            );
            std::process::exit(130);
        }
        eprintln!(
            "\ninterrupt: saving a checkpoint after this iteration (Ctrl-C again to quit now)"
        );
    });
}

pub fn run(args: &TrainArgs, io: &mut Io) -> Result<ExitCode, CliError> {
    let options = match &args.resume {
        Some(folder) => TrainOptions::Resume {
            folder: folder.clone(),
            iterations: args.run.iterations,
            checkpoint: args.checkpoint,
        },
        None => match new_run(args, io)? {
            Some(options) => options,
            None => return Ok(ExitCode::FAILURE),
        },
    };
    watch_for_interrupt();
    let mut progress: Box<dyn Progress> = if !args.no_progress && std::io::stderr().is_terminal() {
        Box::new(Bar::default())
    } else {
        Box::new(Lines::default())
    };
    let outcome = pbrsc_run::train(options, &INTERRUPTED, progress.as_mut(), io.out);
    match outcome {
        Ok(TrainOutcome::Finished { folder, from, to }) => {
            let trained = if from == 0 {
                format!("trained {to} iterations")
            } else {
                format!(
                    "trained iterations {}-{to} ({} this time)",
                    from + 1,
                    to - from
                )
            };
            writeln!(io.out, "{trained}; the run is in {}", folder.display())?;
            Ok(ExitCode::SUCCESS)
        }
        Ok(TrainOutcome::AlreadyFinished { folder, iterations }) => {
            writeln!(
                io.out,
                "{} is finished ({iterations} iterations); nothing to do (give more --iterations to continue it)",
                folder.display()
            )?;
            Ok(ExitCode::SUCCESS)
        }
        Ok(TrainOutcome::Interrupted { folder, iteration }) => {
            writeln!(
                io.err,
                "interrupted after iteration {iteration}; checkpoint saved. Continue with `pbrsc train --resume {}`",
                folder.display()
            )?;
            Ok(ExitCode::from(130))
        }
        Err(e) => Err(anyhow::Error::new(e)),
    }
}

/// Resolves the settings and compiles the spec, before any work starts.
/// `None` when the spec has errors (already printed).
fn new_run(args: &TrainArgs, io: &mut Io) -> Result<Option<TrainOptions>, CliError> {
    let spec = args
        .spec
        .clone()
        .expect("clap requires SPEC without --resume");
    let overrides = Overrides {
        robot: None,
        clock: None,
        config_file: args.run.config.clone(),
        set: args.run.set.clone(),
        seed: args.seed,
        n_envs: args.run.n_envs,
        iterations: args.run.iterations,
    };
    let shaping = args.shaping.map(|s| s.0);
    let options = CompileOptions {
        shaping,
        weight_scales: args.weight.clone(),
    };
    let Some(compiled) = compile_reporting(&spec, &options, io)? else {
        return Ok(None);
    };
    let robot = (compiled.checked.robot_file.as_deref())
        .map(pbrsc_run::robots::read_robot_file)
        .transpose()
        .map_err(anyhow::Error::new)?;
    let overrides = Overrides {
        robot,
        clock: compiled.checked.settings.clock,
        ..overrides
    };
    let config =
        pbrsc_run::resolve(args.run.profile.into(), &overrides).map_err(anyhow::Error::new)?;
    Ok(Some(TrainOptions::New {
        compiled: Box::new(compiled),
        shaping,
        spec_path: spec,
        config: Box::new(config),
        out: args.out.clone(),
    }))
}

/// The progress bar on a terminal: iterations, time, ETA and the live figures.
#[derive(Default)]
struct Bar(Option<ProgressBar>);

impl Progress for Bar {
    fn start(&mut self, done: u64, total: u64) {
        let bar = ProgressBar::new(total).with_position(done);
        bar.set_style(
            ProgressStyle::with_template(
                "{bar:30} {pos}/{len} it  {elapsed_precise} eta {eta_precise}  {msg}",
            )
            .expect("a valid template"),
        );
        self.0 = Some(bar);
    }

    fn iteration(&mut self, row: &MetricsRow, summary: &str, _out: &mut dyn std::io::Write) {
        if let Some(bar) = &self.0 {
            bar.set_position(row.iteration);
            bar.set_message(summary.to_string());
        }
    }

    fn end(&mut self) {
        if let Some(bar) = self.0.take() {
            bar.finish_and_clear();
        }
    }
}
