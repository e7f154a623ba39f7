//! `pbrsc play RUN ...`: run a trained policy on a batch of robots and write
//! what they did: a summary, per-step tracking, robot 0's trajectory (which
//! `pbrsc eval` reads), a tracking plot and an animation.
//!
//! Every input is checked, and every file drawn in memory, before the output
//! folder is made; each file is written atomically.

use super::{CliError, Io};
use anyhow::anyhow;
use clap::Args;
use pbrsc_run::{
    LoadedRun, PlayOutputs, PlayReport, PlaySettings, PlaySummary, SETTLE_S, describe_mode,
};
use pbrsc_sim::Engine;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The longest playback: its records are held in memory.
const MAX_SECONDS: f64 = 600.0;
/// The most robots played at once (the study's batch): records grow with it.
pub(crate) const MAX_ENVS: usize = 4096;

#[derive(Args, Debug)]
pub struct PlayArgs {
    /// The run folder (made by `pbrsc train`).
    pub run: PathBuf,
    /// The iteration whose checkpoint to play (default: the newest).
    #[arg(long, value_name = "N")]
    pub checkpoint: Option<u64>,
    /// The command every robot follows: forward, lateral (m/s) and yaw rate (rad/s).
    #[arg(long, value_name = "VX,VY,WZ", default_value = "1.0,0,0",
          value_parser = parse_command, allow_hyphen_values = true)]
    pub command: [f32; 3],
    /// Simulated seconds.
    #[arg(long, value_name = "S", default_value_t = 5.0, value_parser = parse_seconds,
          allow_hyphen_values = true)]
    pub seconds: f64,
    /// Robots played at once.
    #[arg(long = "envs", value_name = "N", default_value_t = 16, value_parser = parse_envs,
          allow_hyphen_values = true)]
    pub n_envs: usize,
    /// Sample actions from the Gaussian policy instead of taking its mean.
    #[arg(long)]
    pub sample: bool,
    /// Observation noise as in training (off by default).
    #[arg(long)]
    pub noise: bool,
    /// Pushes as in training (off by default).
    #[arg(long)]
    pub pushes: bool,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The output folder (default: RUN/play/<checkpoint>-<command>[-<switches>]).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Skip the animation (robot.gif), the slowest output.
    #[arg(long)]
    pub no_animation: bool,
    /// The engine to play on (default: the run's own if its joints are
    /// exact, else `articulated`): `articulated`, `rapier-multibody` or
    /// `rapier-impulse`.
    #[arg(long, value_name = "ENGINE", value_parser = parse_engine)]
    pub engine: Option<Engine>,
}

fn parse_engine(text: &str) -> Result<Engine, String> {
    Engine::parse(text).ok_or_else(|| {
        let names: Vec<&str> = Engine::ALL.iter().map(|e| e.name()).collect();
        format!("not an engine; one of {}", names.join(", "))
    })
}

fn parse_command(text: &str) -> Result<[f32; 3], String> {
    let help = "expected three numbers `vx,vy,wz` (m/s, m/s, rad/s), e.g. `1.0,0,0`";
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!("{} parts; {help}", parts.len()));
    }
    let mut command = [0.0f32; 3];
    for (slot, part) in command.iter_mut().zip(&parts) {
        *slot = match part.parse::<f32>() {
            Ok(v) if v.is_finite() => v,
            _ => return Err(format!("`{part}` is not a finite number; {help}")),
        };
    }
    Ok(command)
}

fn parse_seconds(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(s) if s > 0.0 && s <= MAX_SECONDS => Ok(s),
        Ok(s) if s > MAX_SECONDS => Err(format!("at most {MAX_SECONDS} s")),
        _ => Err("expected a positive number of seconds".into()),
    }
}

fn parse_envs(text: &str) -> Result<usize, String> {
    match text.trim().parse::<usize>() {
        Ok(n) if (1..=MAX_ENVS).contains(&n) => Ok(n),
        Ok(n) if n > MAX_ENVS => Err(format!("at most {MAX_ENVS} robots")),
        _ => Err("expected a whole number of robots, at least 1".into()),
    }
}

fn run_error(e: pbrsc_run::RunError) -> CliError {
    anyhow::Error::new(e)
}

/// `iter_000100-vx1_vy0_wz0`, plus `-sample`, `-noise`, `-pushes`, `-seedN`
/// for what differs from the defaults, so different modes never share a folder.
fn default_out(run: &Path, iteration: u64, args: &PlayArgs) -> PathBuf {
    let [vx, vy, wz] = args.command;
    let mut name = format!(
        "{}-vx{vx}_vy{vy}_wz{wz}",
        pbrsc_run::checkpoint_name(iteration)
    );
    name = name.replace(".ckpt", "");
    for (on, tag) in [
        (args.sample, "-sample"),
        (args.noise, "-noise"),
        (args.pushes, "-pushes"),
    ] {
        if on {
            name.push_str(tag);
        }
    }
    if args.seed != 1 {
        name.push_str(&format!("-seed{}", args.seed));
    }
    run.join("play").join(name)
}

/// The spec copy inside the run and the flag that compiles it as trained.
fn eval_hint(loaded: &LoadedRun, trajectory: &Path) -> Option<String> {
    let spec = &loaded.spec;
    let main = spec.files.iter().find(|f| f.path == spec.main)?;
    // The run's copy names its robot file by a path the copy does not carry
    // beside it: a robot file's run is evaluated from the spec it was trained from.
    let path = match loaded.config.env.robot.urdf {
        None => loaded.folder.spec_dir().join(&main.copy),
        Some(_) => spec.main.clone(),
    };
    let shaping = spec
        .shaping
        .as_ref()
        .map_or(String::new(), |s| format!(" --shaping {s}"));
    Some(format!(
        "pbrsc eval {}{shaping} --trajectory {}",
        path.display(),
        trajectory.display()
    ))
}

/// The tracking once the robots walk: the whole-run means above include
/// each start from standing.
fn print_settled(out: &mut dyn std::io::Write, summary: &PlaySummary) -> Result<(), CliError> {
    let Some(s) = &summary.settled else {
        let why = if summary.seconds < SETTLE_S {
            "the playback is shorter than"
        } else {
            "every robot fell within"
        };
        writeln!(out, "  settled           none: {why} {SETTLE_S} s")?;
        return Ok(());
    };
    writeln!(
        out,
        "  settled, from {SETTLE_S} s into each episode ({:.0}% of the steps):",
        s.share * 100.0
    )?;
    writeln!(
        out,
        "    forward velocity  actual {:+.3} m/s    mean |error| {:.3} m/s",
        s.mean_vx, s.mean_abs_vx_error
    )?;
    writeln!(
        out,
        "    yaw rate          actual {:+.3} rad/s  mean |error| {:.3} rad/s",
        s.mean_yaw_rate, s.mean_abs_yaw_rate_error
    )?;
    Ok(())
}

fn print_summary(io: &mut Io, report: &PlayReport, mode: &str) -> Result<(), CliError> {
    let s = &report.summary;
    let out = &mut io.out;
    writeln!(
        out,
        "played {} (iteration {}): {} robots x {:.2} s; {mode}",
        report.run, report.iteration, s.n_envs, s.seconds
    )?;
    writeln!(
        out,
        "  engine            trained on {}, played on {}",
        report.trained_engine, report.played_engine
    )?;
    writeln!(
        out,
        "  forward velocity  commanded {:+.3} m/s    actual {:+.3} m/s    mean |error| {:.3} m/s",
        s.mean_command_vx, s.mean_vx, s.mean_abs_vx_error
    )?;
    writeln!(
        out,
        "  yaw rate          commanded {:+.3} rad/s  actual {:+.3} rad/s  mean |error| {:.3} rad/s",
        s.mean_command_yaw_rate, s.mean_yaw_rate, s.mean_abs_yaw_rate_error
    )?;
    print_settled(&mut **out, s)?;
    writeln!(out, "  base height       mean {:.3} m", s.mean_height)?;
    let fallen = (s.fall_rate * s.n_envs as f64).round() as usize;
    writeln!(
        out,
        "  falls             {} ({fallen} of {} robots fell at least once, {:.0}%)",
        s.falls,
        s.n_envs,
        s.fall_rate * 100.0
    )?;
    writeln!(
        out,
        "  reward per step   {:.4}",
        report.mean_reward_per_step
    )?;
    Ok(())
}

pub fn run(args: &PlayArgs, io: &mut Io) -> Result<ExitCode, CliError> {
    let loaded = pbrsc_run::load_run(&args.run).map_err(run_error)?;
    let which = args
        .checkpoint
        .map_or(pbrsc_run::Which::Newest, pbrsc_run::Which::Exactly);
    // Checked to be this run's: a checkpoint copied in from another is refused.
    let (iteration, checkpoint) = loaded.checkpoint(which).map_err(anyhow::Error::new)?;
    let control_dt = loaded.config.env.control_dt();
    if (args.seconds / control_dt).round() < 1.0 {
        return Err(anyhow!(
            "--seconds {} is shorter than one control step ({control_dt} s)",
            args.seconds
        ));
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_out(&args.run, iteration, args));
    let settings = PlaySettings {
        n_envs: args.n_envs,
        seconds: args.seconds,
        command: Some(args.command),
        deterministic: !args.sample,
        observation_noise: args.noise,
        pushes: args.pushes,
        seed: args.seed,
        frames_of_env: Some(0),
        engine: args.engine,
    };
    let record = pbrsc_run::play(
        &loaded.config,
        &loaded.compiled.program,
        &checkpoint,
        &settings,
    )
    .map_err(run_error)?;
    let outputs = PlayOutputs::draw(
        &record,
        &loaded,
        (iteration, &checkpoint),
        &settings,
        !args.no_animation,
    )
    .map_err(run_error)?;
    let files = outputs.write(&out).map_err(run_error)?;
    print_summary(io, &outputs.report, &describe_mode(&settings))?;
    writeln!(io.out, "wrote {}: {}", out.display(), files.join(", "))?;
    if let Some(hint) = eval_hint(&loaded, &out.join("trajectory.csv")) {
        writeln!(io.out, "robot 0's rewards again: {hint}")?;
    }
    if let Some(first) = first_nonfinite_reward(&record) {
        writeln!(
            io.err,
            "error: a reward was not finite while playing ({first}); the numbers above that \
             depend on it are not meaningful (files written for inspection)"
        )?;
        return Ok(ExitCode::FAILURE);
    }
    Ok(ExitCode::SUCCESS)
}

/// The first non-finite reward of a play, by step, term and robot
/// (`term height = NaN at step 12, robot 3`), or of the total.
fn first_nonfinite_reward(record: &pbrsc_run::PlayRecord) -> Option<String> {
    for step in 0..record.n_steps {
        for env in 0..record.n_envs {
            for (t, name) in record.term_names.iter().enumerate() {
                let value = record.term(step, t, env);
                if !value.is_finite() {
                    return Some(format!("term {name} = {value} at step {step}, robot {env}"));
                }
            }
            let total = record.reward[record.at(step, env)];
            if !total.is_finite() {
                return Some(format!("total = {total} at step {step}, robot {env}"));
            }
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_nonfinite_reward_is_found_by_step_term_and_robot() {
        let (n_steps, n_envs) = (3, 2);
        let mut record = pbrsc_run::PlayRecord {
            control_dt: 0.01,
            trained_engine: Default::default(),
            played_engine: Default::default(),
            n_envs,
            n_steps,
            term_names: vec!["height".into(), "lin_vel".into()],
            command: vec![[0.0; 3]; n_steps * n_envs],
            lin_vel: vec![[0.0; 3]; n_steps * n_envs],
            yaw_rate: vec![0.0; n_steps * n_envs],
            height: vec![0.6; n_steps * n_envs],
            failed: vec![false; n_steps * n_envs],
            terms: vec![0.5; n_steps * 2 * n_envs],
            reward: vec![1.0; n_steps * n_envs],
            traced_env: None,
            poses: Vec::new(),
            robot: None,
            feet: vec![0, 1],
            trace: Vec::new(),
        };
        assert_eq!(first_nonfinite_reward(&record), None);
        let at = record.at(2, 0);
        record.reward[at] = f32::INFINITY;
        assert_eq!(
            first_nonfinite_reward(&record).as_deref(),
            Some("total = inf at step 2, robot 0")
        );
        record.terms[(2 * 2 + 1) * n_envs] = f32::NAN;
        record.terms[(2 + 1) * n_envs + 1] = f32::NAN;
        assert_eq!(
            first_nonfinite_reward(&record).as_deref(),
            Some("term lin_vel = NaN at step 1, robot 1")
        );
    }

    #[test]
    fn commands_are_three_finite_numbers() {
        assert_eq!(parse_command("1.0,0,-0.5"), Ok([1.0, 0.0, -0.5]));
        assert_eq!(parse_command(" 0.5 , 0 , 0 "), Ok([0.5, 0.0, 0.0]));
        assert!(parse_command("1,0").unwrap_err().starts_with("2 parts"));
        assert!(
            parse_command("1,x,0")
                .unwrap_err()
                .contains("`x` is not a finite number")
        );
        assert!(parse_command("1,inf,0").is_err());
        assert!(parse_command("1,NaN,0").is_err());
    }

    #[test]
    fn seconds_and_envs_must_be_positive() {
        assert_eq!(parse_seconds("0.5"), Ok(0.5));
        for bad in ["0", "-1", "nan", "x", "inf"] {
            assert!(parse_seconds(bad).is_err(), "{bad}");
        }
        assert!(parse_seconds("601").unwrap_err().contains("at most"));
        assert_eq!(parse_envs("3"), Ok(3));
        assert!(parse_envs("0").is_err() && parse_envs("-2").is_err());
        assert!(parse_envs("4097").unwrap_err().contains("at most 4096"));
    }
}
