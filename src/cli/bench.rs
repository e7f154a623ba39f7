//! `pbrsc bench SPEC --seeds N ...`: the spec's baseline, DRS and PBRS
//! variants over seeds, locally or on Slurm, then the report. Also the flags
//! `pbrsc sweep` shares, and the hidden `pbrsc study-job` a backend runs per run.

use super::train::RunSettingsArgs;
use super::{CliError, Io, VariantArg};
use anyhow::Context;
use anyhow::anyhow;
use clap::{Args, ValueEnum};
use pbrsc_study::{
    self, Backend, JobSpec, ReportOptions, SlurmOptions, Study, StudyKind, StudyOptions,
    StudyOutcome, TrainSettings,
};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// What `bench` and `sweep` share: the runs' settings, the backend, the report.
#[derive(Args, Debug)]
pub struct StudyArgs {
    /// The reward spec.
    pub spec: PathBuf,
    /// Seeds per variant (or per scale): FIRST..FIRST+N-1.
    #[arg(long, default_value_t = 3)]
    pub seeds: u64,
    #[arg(long, default_value_t = 1)]
    pub first_seed: u64,
    #[command(flatten)]
    pub run: RunSettingsArgs,
    /// The study folder (runs/, logs/, report/).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Where the runs run.
    #[arg(long, value_enum, default_value_t = BackendArg::Local)]
    pub backend: BackendArg,
    /// Local: runs at a time (default: one per core, at most one per run).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Local: threads per run (default: the cores left over, shared out).
    #[arg(long)]
    pub threads_per_job: Option<usize>,
    /// Slurm: the partition (default: the cluster's).
    #[arg(long)]
    pub partition: Option<String>,
    /// Slurm: the time limit of each task (`HH:MM:SS`); runs save a checkpoint 2 minutes before it.
    #[arg(long)]
    pub time: Option<String>,
    /// Slurm: CPUs per task, also each run's thread count.
    #[arg(long, default_value_t = 1)]
    pub cpus_per_task: usize,
    /// Slurm: at most this many tasks at once.
    #[arg(long)]
    pub max_parallel: Option<usize>,
    /// Slurm: one more sbatch option, verbatim (`--sbatch-arg=--qos=long`).
    #[arg(long = "sbatch-arg", value_name = "OPTION", allow_hyphen_values = true)]
    pub sbatch_args: Vec<String>,
    /// Slurm: seconds between looks at the queue.
    #[arg(long, default_value_t = 10.0)]
    pub poll: f64,
    /// Run the jobs under `nice -n N`.
    #[arg(long, value_name = "N")]
    pub nice: Option<i32>,
    /// Build the report from the runs as they are (partial ones as far as they got); train nothing.
    #[arg(long, conflicts_with = "no_report")]
    pub report_only: bool,
    /// Train, and record each finished run (its policies played), but make no report (for running a study in parts).
    #[arg(long)]
    pub no_report: bool,
    /// Report: robots each policy is played on.
    #[arg(long, default_value_t = 16)]
    pub probe_envs: usize,
    /// Report: seconds each policy is played for.
    #[arg(long, default_value_t = 5.0)]
    pub probe_seconds: f64,
    /// Report: the iteration whose policies the shaping distributions show (default: the last).
    #[arg(long, value_name = "ITERATION")]
    pub shaping_iteration: Option<u64>,
    /// Report: iterations a run's final baseline return is averaged over (default: the last 5 %).
    #[arg(long, value_name = "N")]
    pub final_window: Option<u64>,
    /// Report: iterations each learning curve is smoothed over (default: 2 % of the run).
    #[arg(long, value_name = "N")]
    pub smooth: Option<usize>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum BackendArg {
    Local,
    Slurm,
}

#[derive(Args, Debug)]
pub struct BenchArgs {
    #[command(flatten)]
    pub study: StudyArgs,
    /// The variants to train (comma-separated; for running a study in parts).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "baseline,drs,pbrs",
        value_enum
    )]
    pub variants: Vec<VariantArg>,
}

pub fn run(args: &BenchArgs, io: &mut Io) -> Result<ExitCode, CliError> {
    let kind = StudyKind::Bench {
        variants: dedup(&args.variants.iter().map(|v| v.0).collect::<Vec<_>>()),
    };
    let stem = file_stem(&args.study.spec);
    run_study(&args.study, kind, &format!("{stem}-bench"), io)
}

fn dedup(variants: &[pbrsc_lang::Shaping]) -> Vec<pbrsc_lang::Shaping> {
    let mut out = Vec::new();
    for &v in variants {
        if !out.contains(&v) {
            out.push(v);
        }
    }
    out
}

pub(super) fn file_stem(path: &Path) -> String {
    path.file_stem()
        .map_or_else(|| "study".into(), |s| s.to_string_lossy().into_owned())
}

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Ctrl-C or SIGTERM: this process passes it on to the jobs once (each in a
/// process group of its own), stops starting new ones and waits for them to
/// save their checkpoints. A report being built when it comes is finished
/// (it reads finished runs only). A second signal quits at once: the jobs die
/// with this process, their `train` saving a checkpoint if it can.
fn watch_for_interrupt() {
    let _ = ctrlc::set_handler(|| {
        if INTERRUPTED.swap(true, Ordering::SeqCst) {
            eprintln!("\ninterrupt again: quitting now; the runs stop too");
            std::process::exit(130);
        }
        eprintln!(
            "\ninterrupt: running jobs save a checkpoint and stop, no new job starts (a report \
             being built is finished); run the same command to continue (interrupt again to quit now)"
        );
    });
}

/// Builds the study from the flags and runs it.
pub(super) fn run_study(
    args: &StudyArgs,
    kind: StudyKind,
    default_out: &str,
    io: &mut Io,
) -> Result<ExitCode, CliError> {
    let (study, options) = study_from(args, kind, default_out)?;
    watch_for_interrupt();
    match pbrsc_study::run_study(&study, &options, &INTERRUPTED, io.out) {
        Ok(StudyOutcome::Done { .. }) => Ok(ExitCode::SUCCESS),
        Ok(StudyOutcome::Interrupted) => Ok(ExitCode::from(130)),
        Err(e) => Err(anyhow::Error::new(e)),
    }
}

/// A study plans (and compiles a program for) every run up front.
const MAX_SEEDS: u64 = 1000;

fn study_from(
    args: &StudyArgs,
    kind: StudyKind,
    default_out: &str,
) -> Result<(Study, StudyOptions), CliError> {
    let seeds_end = check_flags(args)?;
    let study = Study {
        kind,
        train: TrainSettings {
            spec: args.spec.clone(),
            profile: args.run.profile.into(),
            config: args.run.config.clone(),
            set: args.run.set.clone(),
            n_envs: args.run.n_envs,
            iterations: args.run.iterations,
        },
        seeds: (args.first_seed..seeds_end).collect(),
        out: args
            .out
            .clone()
            .unwrap_or_else(|| PathBuf::from("studies").join(default_out)),
    };
    let options = StudyOptions {
        backend: backend_from(args, default_out),
        nice: args.nice,
        train: !args.report_only,
        report: !args.no_report,
        report_options: ReportOptions {
            probe_envs: args.probe_envs,
            probe_seconds: args.probe_seconds,
            probe_seed: 1,
            shaping_iteration: args.shaping_iteration,
            final_window: args.final_window,
            smooth: args.smooth,
        },
        exe: None,
    };
    Ok((study, options))
}

/// The counts and durations clap cannot check; returns the end of the seed range.
fn check_flags(args: &StudyArgs) -> Result<u64, CliError> {
    if args.seeds == 0 {
        return Err(anyhow!("--seeds must be at least 1"));
    }
    let seeds_end = args
        .first_seed
        .checked_add(args.seeds)
        .filter(|_| args.seeds <= MAX_SEEDS)
        .ok_or_else(|| {
            anyhow!(
                "--seeds {} from --first-seed {}: at most {MAX_SEEDS} seeds, below 2^64",
                args.seeds,
                args.first_seed
            )
        })?;
    for (flag, value) in [
        ("--jobs", args.jobs),
        ("--threads-per-job", args.threads_per_job),
        ("--cpus-per-task", Some(args.cpus_per_task)),
        ("--max-parallel", args.max_parallel),
    ] {
        if value == Some(0) {
            return Err(anyhow!("{flag} must be at least 1"));
        }
    }
    // Checked as they are used: the poll as a duration, the probe as a
    // playback (seconds in f32, at most `play`'s 600 s; robots as `play --envs`).
    use pbrsc_config::{Interval, count, f32_in, f64_in};
    f64_in("--poll", args.poll, Interval::left_open(0.0, 3600.0))?;
    f32_in(
        "--probe-seconds",
        args.probe_seconds,
        Interval::left_open(0.0, 600.0),
    )?;
    count("--probe-envs", args.probe_envs, 1, super::play::MAX_ENVS)?;
    // A job's threads are its runs' `env.threads` (at most 256); nice(1) takes -20..=19.
    if let Some(n) = args.threads_per_job {
        count("--threads-per-job", n, 1, 256)?;
    }
    if let Some(n) = args.nice {
        pbrsc_config::rule(
            (-20..=19).contains(&n),
            "--nice",
            format!("must be in -20..=19 (nice's range), found {n}"),
        )?;
    }
    Ok(seeds_end)
}

fn backend_from(args: &StudyArgs, default_out: &str) -> Backend {
    match args.backend {
        BackendArg::Local => Backend::Local {
            jobs: args.jobs,
            threads_per_job: args.threads_per_job,
        },
        BackendArg::Slurm => Backend::Slurm(SlurmOptions {
            partition: args.partition.clone(),
            time: args.time.clone(),
            cpus_per_task: args.cpus_per_task,
            max_parallel: args.max_parallel,
            sbatch_args: args.sbatch_args.clone(),
            poll: Duration::from_secs_f64(args.poll),
            job_name: format!("pbrsc-{default_out}"),
        }),
    }
}

/// `pbrsc study-job`: what a backend runs for one run (not for users).
#[derive(Args, Debug)]
pub struct StudyJobArgs {
    /// The run folder.
    #[arg(long)]
    pub run: PathBuf,
    /// The run's iteration count.
    #[arg(long)]
    pub iterations: u64,
    /// The status file to write.
    #[arg(long)]
    pub status: PathBuf,
    /// `train ...`: the command that starts the run afresh.
    #[arg(last = true, required = true)]
    pub train: Vec<String>,
}

pub fn run_job(args: &StudyJobArgs, _io: &mut Io) -> Result<ExitCode, CliError> {
    if args.train.first().map(String::as_str) != Some("train") {
        return Err(anyhow!("study-job runs `train ...` after `--`"));
    }
    // Stay alive on Ctrl-C and SIGTERM: the train process saves its
    // checkpoint, and this waits for it. Ignored rather than handled, so
    // that this process keeps one thread: a parent-death signal is sent on
    // each thread of a dying parent the child is handed to, and `train`
    // must see the death of this process as one signal, not two.
    pbrsc_study::ignore_interrupts();
    let exe = std::env::current_exe().context("cannot find the pbrsc binary")?;
    let spec = JobSpec {
        run: args.run.clone(),
        iterations: args.iterations,
        status: args.status.clone(),
        train_args: args.train.clone(),
    };
    let code = pbrsc_study::run_job(&spec, &exe).map_err(anyhow::Error::new)?;
    Ok(ExitCode::from(u8::try_from(code).unwrap_or(1)))
}
