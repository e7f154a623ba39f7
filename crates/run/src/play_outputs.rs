//! What `pbrsc play` writes of a playback: `summary.json`, `tracking.csv`,
//! `trajectory.csv` (which `pbrsc eval` reads), the tracking figure and robot
//! 0's animation. Every file is drawn in memory first ([`PlayOutputs::draw`]),
//! so a playback that cannot be drawn writes nothing; each is then written
//! atomically ([`PlayOutputs::write`]).

use std::collections::BTreeMap;
use std::path::Path;

use pbrsc_plot::{AnimationOptions, Frame};
use serde::Serialize;

use crate::{LoadedRun, PlayRecord, PlaySettings, PlaySummary, RunError};

/// The animation's frame time: about 25 frames per second.
const ANIMATION_FRAME_S: f64 = 0.04;

/// How the animation samples the steps.
#[derive(Clone, Debug, Serialize)]
pub struct AnimationInfo {
    pub file: &'static str,
    pub frames: usize,
    /// One frame every this many control steps, plus every step robot 0 fell on.
    pub every_steps: usize,
    /// Display time of one frame: `every_steps` control steps, i.e. real time.
    pub frame_seconds: f64,
}

/// `summary.json`: what was played, and how it went.
#[derive(Debug, Serialize)]
pub struct PlayReport {
    pub run: String,
    pub checkpoint: String,
    pub iteration: u64,
    pub variant: &'static str,
    pub command: [f32; 3],
    pub sampled_actions: bool,
    pub observation_noise: bool,
    pub pushes: bool,
    pub seed: u64,
    pub control_dt: f64,
    pub steps: usize,
    pub trained_engine: &'static str,
    pub played_engine: &'static str,
    #[serde(flatten)]
    pub summary: PlaySummary,
    /// Mean over robots and steps.
    pub mean_reward_per_step: f64,
    pub mean_term_reward_per_step: BTreeMap<String, f64>,
    pub animation: Option<AnimationInfo>,
}

/// Robot 0's frames at every `k`-th step and at its falls; `k` makes the
/// GIF run in real time at about 25 frames per second.
fn animation_frames(record: &PlayRecord) -> (Vec<Frame>, usize) {
    let every = ((ANIMATION_FRAME_S / record.control_dt).round() as usize).max(1);
    let traced = record.traced_env.unwrap_or(0);
    let frames = crate::figures::robot_frames(record)
        .into_iter()
        .enumerate()
        .filter(|(step, _)| step % every == 0 || record.failed[record.at(*step, traced)])
        .map(|(_, frame)| frame)
        .collect();
    (frames, every)
}

/// Every output, drawn in memory.
pub struct PlayOutputs {
    pub report: PlayReport,
    tracking_csv: Vec<u8>,
    trajectory_csv: Vec<u8>,
    plot: pbrsc_plot::Rendered,
    gif: Option<Vec<u8>>,
}

fn mean_rewards(record: &PlayRecord) -> (f64, BTreeMap<String, f64>) {
    let n = (record.n_steps * record.n_envs).max(1) as f64;
    let total = record.reward.iter().map(|&r| f64::from(r)).sum::<f64>() / n;
    let terms = record
        .term_names
        .iter()
        .enumerate()
        .map(|(t, name)| {
            let sum: f64 = (0..record.n_steps)
                .flat_map(|s| (0..record.n_envs).map(move |e| (s, e)))
                .map(|(s, e)| f64::from(record.term(s, t, e)))
                .sum();
            (name.clone(), sum / n)
        })
        .collect();
    (total, terms)
}

/// How a playback was played, in words: the command and the policy's mode.
pub fn describe_mode(settings: &PlaySettings) -> String {
    let [vx, vy, wz] = settings.command.unwrap_or_default();
    format!(
        "command vx {vx} m/s, vy {vy} m/s, yaw {wz} rad/s; {}, {}, {}",
        if settings.deterministic {
            "mean action"
        } else {
            "sampled actions"
        },
        if settings.observation_noise {
            "observation noise"
        } else {
            "no observation noise"
        },
        if settings.pushes {
            "pushes"
        } else {
            "no pushes"
        },
    )
}

impl PlayOutputs {
    /// Every output of `record`, the playback of `loaded`'s checkpoint
    /// `iteration` (file `checkpoint`) under `settings`, drawn in memory;
    /// the animation only when `animation` is asked for.
    pub fn draw(
        record: &PlayRecord,
        loaded: &LoadedRun,
        (iteration, checkpoint): (u64, &Path),
        settings: &PlaySettings,
        animation: bool,
    ) -> Result<PlayOutputs, RunError> {
        let program = &loaded.compiled.program;
        let schema = &loaded.compiled.checked.schema;
        let title = format!(
            "{} at iteration {iteration}: {}",
            loaded.folder.label(),
            describe_mode(settings)
        );
        let plot = pbrsc_plot::render(&crate::figures::tracking::tracking_figure(record, &title))?;
        let (gif, animation) = if animation {
            let (bytes, info) = animate(record)?;
            (Some(bytes), Some(info))
        } else {
            (None, None)
        };
        let (mean_reward_per_step, mean_term_reward_per_step) = mean_rewards(record);
        let report = PlayReport {
            run: loaded.folder.root().display().to_string(),
            checkpoint: checkpoint.display().to_string(),
            iteration,
            variant: program.variant().label(),
            command: settings.command.unwrap_or_default(),
            sampled_actions: !settings.deterministic,
            observation_noise: settings.observation_noise,
            pushes: settings.pushes,
            seed: settings.seed,
            control_dt: record.control_dt,
            steps: record.n_steps,
            trained_engine: record.trained_engine.name(),
            played_engine: record.played_engine.name(),
            summary: record.summary(),
            mean_reward_per_step,
            mean_term_reward_per_step,
            animation,
        };
        Ok(PlayOutputs {
            report,
            tracking_csv: record.tracking_csv(),
            trajectory_csv: record.trajectory_csv(schema),
            plot,
            gif,
        })
    }

    /// Writes every file into `dir`; returns their names.
    pub fn write(&self, dir: &Path) -> Result<Vec<&'static str>, RunError> {
        std::fs::create_dir_all(dir)
            .map_err(|e| RunError::io(format!("cannot create {}", dir.display()), e))?;
        let json = serde_json::to_string_pretty(&self.report).map_err(|source| RunError::Json {
            what: "cannot format the summary".to_string(),
            source,
        })?;
        let mut files: Vec<(&'static str, &[u8])> = vec![
            ("summary.json", json.as_bytes()),
            ("tracking.csv", &self.tracking_csv),
            ("trajectory.csv", &self.trajectory_csv),
            ("tracking.png", &self.plot.png),
            ("tracking.svg", self.plot.svg.as_bytes()),
        ];
        match &self.gif {
            Some(gif) => files.push(("robot.gif", gif)),
            // An animation of an earlier play in this folder would not show this one.
            None => remove_stale(&dir.join("robot.gif"))?,
        }
        for (name, bytes) in &files {
            let path = dir.join(name);
            pbrsc_files::write_atomic(&path, bytes)
                .map_err(|e| RunError::io(format!("cannot write {}", path.display()), e))?;
        }
        Ok(files.iter().map(|(name, _)| *name).collect())
    }
}

/// Robot 0's animation as a GIF, and how it samples the steps.
fn animate(record: &PlayRecord) -> Result<(Vec<u8>, AnimationInfo), RunError> {
    let (frames, every) = animation_frames(record);
    let frame_seconds = every as f64 * record.control_dt;
    let options = AnimationOptions {
        delay_cs: (frame_seconds * 100.0).round().max(2.0) as u16,
        legend: crate::figures::ANIMATION_LEGEND.to_string(),
        ..AnimationOptions::default()
    };
    let bytes = pbrsc_plot::encode_animation(&frames, &options)?;
    let info = AnimationInfo {
        file: "robot.gif",
        frames: frames.len(),
        every_steps: every,
        frame_seconds,
    };
    Ok((bytes, info))
}

fn remove_stale(path: &Path) -> Result<(), RunError> {
    match std::fs::remove_file(path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(RunError::io(
            format!("cannot remove the earlier {}", path.display()),
            e,
        )),
        _ => Ok(()),
    }
}
