//! What a report is computed from, read from each run's folder: its metrics,
//! and its policies played back (base height, velocity tracking, falls, the
//! per-step values of every shaping function, and the commands at the
//! limits of the ranges it trained on).
//!
//! The shaping functions are measured with a probe program: the run's own
//! spec compiled with every `shape` term direct. A direct term's per-step
//! reward is `w * dt * R(s')`, so dividing by `w * dt` gives `R(s')`, for
//! any variant's policy, the baseline's included (its own program has no
//! shaping terms).

use std::path::{Path, PathBuf};

use crate::StudyError;
use crate::analyse::data::{
    CurveRow, LIMIT_PROBES, LimitProbe, ProbeSettings, RunData, ShapingValues, significant,
};
use crate::analyse::paper::PAPER;
use crate::analyse::record::{read_record, record_path, write_record};
use crate::analyse::stats::final_mean;
use crate::orchestrate::plan::PlannedRun;
use crate::orchestrate::progress::RunState;
use pbrsc_lang::check::Shaping;
use pbrsc_run::{LoadedRun, PlaySettings, PlaySummary, Which, load_run, play, read_metrics};

/// The commits in a run log's `start:` and `resume:` lines, each once.
fn logged_commits(log: &str) -> Vec<String> {
    let mut commits: Vec<String> = Vec::new();
    for line in log.lines() {
        let Some(rest) = line.split_once(" start: ").or(line.split_once(" resume: ")) else {
            continue;
        };
        let commit = rest
            .1
            .strip_prefix("pbrsc ")
            .and_then(|r| r.split_once(" (").and_then(|(_, c)| c.split_once(')')))
            .map_or("unlogged".to_string(), |(c, _)| c.to_string());
        if !commits.contains(&commit) {
            commits.push(commit);
        }
    }
    commits
}

/// The commands of the limit probes: the top forward speed straight on, and
/// the largest yaw rates each way at half that speed; and the paper's
/// reach, where the ranges the run trained on hold it.
fn limit_commands(config: &pbrsc_run::RunConfig) -> Vec<[f32; 3]> {
    let ranges = &config.env.commands;
    let top = ranges.vx[1] as f32;
    let mut commands = vec![
        [top, 0.0, 0.0],
        [top / 2.0, 0.0, ranges.yaw[1] as f32],
        [top / 2.0, 0.0, ranges.yaw[0] as f32],
    ];
    let [vx, _, yaw] = PAPER.reach.map(f64::from);
    if ranges.vx[1] >= vx && ranges.yaw[1] >= yaw {
        commands.push(PAPER.reach);
    }
    commands
}

/// Reads every run and plays its policies, or, for a run without a
/// checkpoint in its folder, reads its record (`records`). Each run read
/// from its folder has its record written. `target` is the study's
/// iteration count: a longer run is read up to it.
pub fn collect(
    runs: &[PlannedRun],
    target: u64,
    settings: &ProbeSettings,
    records: &Path,
) -> Result<Vec<RunData>, StudyError> {
    runs.iter()
        .map(|run| {
            if has_checkpoint(run) {
                let data = collect_run(run, target, settings)?;
                write_record(records, run, target, settings, &data)?;
                return Ok(data);
            }
            read_record(records, run, target, settings)?.ok_or_else(|| StudyError::NothingOfRun {
                run: run.name.clone(),
                folder: run.folder.clone(),
                record: record_path(records, run),
            })
        })
        .collect()
}

/// Whether the run's folder has a checkpoint to read and play.
pub(crate) fn has_checkpoint(run: &PlannedRun) -> bool {
    matches!(
        RunState::of(&run.folder, u64::MAX),
        RunState::Partial { .. } | RunState::Finished { .. }
    )
}

fn collect_run(
    run: &PlannedRun,
    target: u64,
    settings: &ProbeSettings,
) -> Result<RunData, StudyError> {
    let fail = |source| StudyError::Run {
        what: run.name.clone(),
        source,
    };
    let loaded = load_run(&run.folder).map_err(fail)?;
    let shaping: Vec<String> = loaded
        .compiled
        .program
        .terms()
        .iter()
        .filter(|t| !t.baseline)
        .map(|t| t.name.clone())
        .collect();
    let rows: Vec<CurveRow> = read_metrics(&loaded.folder)
        .map_err(fail)?
        .iter()
        .filter(|r| r.iteration <= target)
        .map(|r| CurveRow::new(r, &shaping))
        .collect();
    let (policy_iteration, final_checkpoint) = checkpoint(&loaded, target)?;
    let shaping_at = settings.shaping_iteration.unwrap_or(target).min(target);
    let (shaping_iteration, shaping_checkpoint) = checkpoint(&loaded, shaping_at)?;
    let (policy, final_shaping) = probe(&loaded, &final_checkpoint, settings, None)?;
    let limits = limit_probes(&loaded, &final_checkpoint, settings)?;
    let shaping = if shaping_checkpoint == final_checkpoint {
        final_shaping
    } else {
        probe(&loaded, &shaping_checkpoint, settings, None)?.1
    };
    Ok(RunData {
        name: run.name.clone(),
        group: run.group.clone(),
        seed: run.seed,
        folder: run.folder.clone(),
        record: None,
        final_baseline: final_mean(&rows, settings.final_window, |r| r.baseline_return),
        rows,
        policy_iteration,
        policy,
        shaping_iteration,
        shaping,
        weights: weights(&loaded),
        limits,
        commits: logged_commits(
            &std::fs::read_to_string(loaded.folder.root().join("log.txt")).unwrap_or_default(),
        ),
    })
}

/// The final policy played at each limit of its command ranges.
fn limit_probes(
    loaded: &LoadedRun,
    checkpoint: &Path,
    settings: &ProbeSettings,
) -> Result<Vec<LimitProbe>, StudyError> {
    LIMIT_PROBES
        .iter()
        .zip(limit_commands(&loaded.config))
        .map(|(name, command)| {
            let (summary, _) = probe(loaded, checkpoint, settings, Some(command))?;
            Ok(LimitProbe {
                name: name.to_string(),
                command,
                summary,
            })
        })
        .collect()
}

/// Each term's weight in the run's program, by name.
fn weights(loaded: &LoadedRun) -> Vec<(String, f64)> {
    let program = &loaded.compiled.program;
    program
        .terms()
        .iter()
        .zip(program.term_defs())
        .map(|(meta, def)| (meta.name.clone(), def.weight))
        .collect()
}

/// The newest checkpoint at or before `iteration`, checked to be the run's.
fn checkpoint(loaded: &LoadedRun, iteration: u64) -> Result<(u64, PathBuf), StudyError> {
    loaded
        .checkpoint(Which::AtOrBefore(iteration))
        .map_err(|e| StudyError::NoCheckpoint {
            why: pbrsc_run::errors::chain(&e),
        })
}

/// Plays the policy in `checkpoint` on the probe program, at `command` or
/// (`None`) at commands drawn as in training.
fn probe(
    loaded: &LoadedRun,
    checkpoint: &Path,
    settings: &ProbeSettings,
    command: Option<[f32; 3]>,
) -> Result<(PlaySummary, Vec<ShapingValues>), StudyError> {
    let checked = &loaded.compiled.checked;
    let program = pbrsc_lang::ir::lower(checked, Some(Shaping::Direct));
    let play_settings = PlaySettings {
        n_envs: settings.n_envs,
        seconds: settings.seconds,
        command,
        deterministic: true,
        observation_noise: false,
        pushes: false,
        seed: settings.seed,
        frames_of_env: None,
        engine: None,
    };
    let record = play(&loaded.config, &program, checkpoint, &play_settings).map_err(|source| {
        StudyError::Run {
            what: format!("cannot play {}", checkpoint.display()),
            source,
        }
    })?;
    let dt = if program.dt_signal().is_some() {
        record.control_dt
    } else {
        1.0
    };
    let mut shaping = Vec::new();
    for (t, (meta, def)) in program.terms().iter().zip(program.term_defs()).enumerate() {
        if !checked.is_shape_term(&meta.name) {
            continue;
        }
        let scale = (def.weight * dt) as f32;
        // A weight of 0 carries no trace of R(s) to divide back out.
        if scale == 0.0 || !scale.is_finite() {
            continue;
        }
        let values = (0..record.n_steps)
            .flat_map(|s| (0..record.n_envs).map(move |e| (s, e)))
            .map(|(s, e)| significant(f64::from(record.term(s, t, e) / scale)) as f32)
            .collect();
        shaping.push(ShapingValues {
            term: meta.name.clone(),
            values,
        });
    }
    Ok((record.summary(), shaping))
}

#[cfg(test)]
mod tests {
    use super::{logged_commits, significant};

    #[test]
    fn shaping_values_keep_four_significant_digits() {
        assert_eq!(significant(0.837_461_2), 0.8375);
        assert_eq!(significant(-12_345.6), -12_350.0);
        assert_eq!(significant(0.0), 0.0);
        assert!(significant(f64::NAN).is_nan());
        assert_eq!(significant(1.0), 1.0);
    }

    #[test]
    fn a_runs_commits_come_from_its_start_and_resume_lines() {
        let log = "2026-12-18T16:39:04Z start: spec s.reward (PBRS, program 97), profile cpu\n\
                   2026-12-18T16:39:10Z iteration 1/800: fail 0%\n\
                   2026-12-18T18:00:00Z resume: pbrsc 0.1.0 (abc123def456), from 800, to 1500 iterations\n\
                   2026-12-18T19:00:00Z resume: pbrsc 0.1.0 (abc123def456), from 1000, to 1500 iterations\n";
        assert_eq!(logged_commits(log), ["unlogged", "abc123def456"]);
        assert!(logged_commits("").is_empty());
    }
}
