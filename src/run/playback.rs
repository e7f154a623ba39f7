//! Running a trained policy and recording what the robots do: commanded and
//! actual velocities, base height, falls, every reward term per step, and
//! the link frames of one robot for an animation. `play` and the study
//! reports measure policies through here.

use std::path::Path;

use super::{RunConfig, RunError, build_env};
use crate::env::VecEnv;
use crate::env::urdf::Geometry;
use crate::ir::Program;
use crate::plot::{Frame, Solid, SolidShape};
use crate::schema::{SignalBatch, SignalId};
use crate::train::Policy;

/// How to run a policy.
#[derive(Clone, Debug)]
pub struct PlaySettings {
    pub n_envs: usize,
    pub seconds: f64,
    /// A fixed command `[vx, vy, yaw rate]`; `None` draws commands as in training.
    pub command: Option<[f32; 3]>,
    /// The policy's mean action (else a sample of the Gaussian policy).
    pub deterministic: bool,
    pub observation_noise: bool,
    pub pushes: bool,
    pub seed: u64,
    /// Record the link frames of this env at every step (for an animation).
    pub frames_of_env: Option<usize>,
}

impl Default for PlaySettings {
    fn default() -> Self {
        PlaySettings {
            n_envs: 16,
            seconds: 5.0,
            command: Some([1.0, 0.0, 0.0]),
            deterministic: true,
            observation_noise: false,
            pushes: false,
            seed: 1,
            frames_of_env: Some(0),
        }
    }
}

/// What happened, step by step. Per-step arrays are step-major:
/// `[step * n_envs + env]`; `terms` is `[(step * n_terms + term) * n_envs + env]`.
#[derive(Clone, Debug, Default)]
pub struct PlayRecord {
    pub control_dt: f64,
    pub n_envs: usize,
    pub n_steps: usize,
    pub term_names: Vec<String>,
    /// Commanded `[vx, vy, yaw rate]`.
    pub command: Vec<[f32; 3]>,
    /// Base linear velocity in the base frame.
    pub lin_vel: Vec<[f32; 3]>,
    /// Base yaw rate (angular velocity about the base's z).
    pub yaw_rate: Vec<f32>,
    pub height: Vec<f32>,
    /// The step ended the episode by a failure (the robot fell); it was reset.
    pub failed: Vec<bool>,
    pub terms: Vec<f32>,
    pub frames: Vec<Frame>,
}

/// The figures `play` reports.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PlaySummary {
    pub n_envs: usize,
    pub seconds: f64,
    /// Mean over envs and steps.
    pub mean_command_vx: f64,
    pub mean_vx: f64,
    /// Mean absolute forward-velocity error.
    pub mean_abs_vx_error: f64,
    pub mean_command_yaw_rate: f64,
    pub mean_yaw_rate: f64,
    pub mean_abs_yaw_rate_error: f64,
    pub mean_height: f64,
    /// Falls over the whole run (a fallen robot is reset and goes on).
    pub falls: usize,
    /// Fraction of robots that fell at least once.
    pub fall_rate: f64,
}

impl PlayRecord {
    pub fn at(&self, step: usize, env: usize) -> usize {
        step * self.n_envs + env
    }

    /// Term `term`'s reward of `env` at `step`.
    pub fn term(&self, step: usize, term: usize, env: usize) -> f32 {
        self.terms[(step * self.term_names.len() + term) * self.n_envs + env]
    }

    pub fn summary(&self) -> PlaySummary {
        let n = (self.n_steps * self.n_envs).max(1) as f64;
        let mean =
            |f: &dyn Fn(usize) -> f64| (0..self.n_steps * self.n_envs).map(f).sum::<f64>() / n;
        let fell: Vec<bool> = (0..self.n_envs)
            .map(|e| (0..self.n_steps).any(|s| self.failed[self.at(s, e)]))
            .collect();
        PlaySummary {
            n_envs: self.n_envs,
            seconds: self.n_steps as f64 * self.control_dt,
            mean_command_vx: mean(&|i| f64::from(self.command[i][0])),
            mean_vx: mean(&|i| f64::from(self.lin_vel[i][0])),
            mean_abs_vx_error: mean(&|i| {
                f64::from((self.lin_vel[i][0] - self.command[i][0]).abs())
            }),
            mean_command_yaw_rate: mean(&|i| f64::from(self.command[i][2])),
            mean_yaw_rate: mean(&|i| f64::from(self.yaw_rate[i])),
            mean_abs_yaw_rate_error: mean(&|i| {
                f64::from((self.yaw_rate[i] - self.command[i][2]).abs())
            }),
            mean_height: mean(&|i| f64::from(self.height[i])),
            falls: self.failed.iter().filter(|&&f| f).count(),
            fall_rate: fell.iter().filter(|&&f| f).count() as f64 / self.n_envs.max(1) as f64,
        }
    }
}

struct Columns {
    v: SignalId,
    omega: SignalId,
    z: SignalId,
    cmd: SignalId,
    failed: SignalId,
}

impl Columns {
    fn resolve(schema: &crate::schema::Schema) -> Result<Columns, RunError> {
        let get = |name: &str| {
            schema
                .lookup(name)
                .ok_or_else(|| RunError(format!("the env has no `{name}` signal")))
        };
        Ok(Columns {
            v: get("v")?,
            omega: get("omega")?,
            z: get("z")?,
            cmd: get("cmd")?,
            failed: get("failed")?,
        })
    }

    fn record(&self, signals: &SignalBatch, record: &mut PlayRecord) {
        for e in 0..signals.n_envs() {
            let vec3 = |id| {
                [
                    signals.get(id, 0, e),
                    signals.get(id, 1, e),
                    signals.get(id, 2, e),
                ]
            };
            record.command.push(vec3(self.cmd));
            record.lin_vel.push(vec3(self.v));
            record.yaw_rate.push(signals.get(self.omega, 2, e));
            record.height.push(signals.get(self.z, 0, e));
            record.failed.push(signals.get(self.failed, 0, e) != 0.0);
        }
    }
}

/// Runs the policy in `checkpoint` on the run's env and reward.
pub fn play(
    config: &RunConfig,
    program: &Program,
    checkpoint: &Path,
    settings: &PlaySettings,
) -> Result<PlayRecord, RunError> {
    let mut config = config.clone();
    // One episode covers the whole playback: no time-outs, no staggered starts.
    config.env.reset.episode_s = settings.seconds + 1.0;
    config.env.reset.randomize_initial_episode_length = false;
    let mut env = build_env(&config, program, settings.n_envs, settings.seed)?;
    let mut policy = Policy::from_checkpoint(checkpoint, settings.seed)
        .map_err(|e| RunError(format!("cannot load the policy: {e}")))?;
    if policy.obs_dim() != env.obs_dim() || policy.action_dim() != env.action_dim() {
        return Err(RunError(format!(
            "{} holds a policy for {} observations and {} actions; the env has {} and {}",
            checkpoint.display(),
            policy.obs_dim(),
            policy.action_dim(),
            env.obs_dim(),
            env.action_dim()
        )));
    }
    let humanoid = env.humanoid_mut();
    humanoid.set_fixed_command(settings.command);
    humanoid.set_observation_noise(settings.observation_noise);
    humanoid.set_pushes(settings.pushes);
    let columns = Columns::resolve(env.humanoid().schema())?;
    let mut record = PlayRecord {
        control_dt: f64::from(env.humanoid().control_dt()),
        n_envs: settings.n_envs,
        term_names: env.terms().iter().map(|t| t.name.clone()).collect(),
        ..PlayRecord::default()
    };
    let n_steps = (settings.seconds / record.control_dt).round() as usize;
    let mut obs = env.reset().to_vec();
    for _ in 0..n_steps {
        let actions = policy
            .act(&obs, settings.deterministic)
            .map_err(|e| RunError(format!("the policy failed: {e}")))?
            .to_vec();
        let step = env.step_recording(&actions, &mut |signals| {
            columns.record(signals, &mut record)
        });
        record.terms.extend_from_slice(step.terms);
        obs.copy_from_slice(step.obs);
        if let Some(e) = settings.frames_of_env {
            record.frames.push(frame_of(&env, e, &record));
        }
        record.n_steps += 1;
    }
    Ok(record)
}

/// The robot of env `e` as solids, captioned with the latest step's figures.
fn frame_of(env: &crate::env::SpecEnv, e: usize, record: &PlayRecord) -> Frame {
    let humanoid = env.humanoid();
    let solids = humanoid
        .collision_shapes(e)
        .into_iter()
        .map(|(pose, collision)| {
            let t = pose.translation;
            let q = pose.rotation;
            // Feet in the second colour, so the gait reads at a glance.
            let link = &humanoid.model().links[collision.link].name;
            let colour = usize::from(link.contains("foot"));
            let shape = match collision.geometry {
                Geometry::Box { size } => SolidShape::Box {
                    half_extents: size.map(|s| s as f32 / 2.0),
                },
                Geometry::Cylinder { radius, length } => SolidShape::Cylinder {
                    radius: radius as f32,
                    half_height: length as f32 / 2.0,
                },
                Geometry::Capsule { radius, length } => SolidShape::Cylinder {
                    radius: radius as f32,
                    half_height: length as f32 / 2.0 + radius as f32,
                },
                Geometry::Sphere { radius } => SolidShape::Sphere {
                    radius: radius as f32,
                },
            };
            Solid {
                shape,
                translation: [t.x, t.y, t.z],
                rotation: [q.x, q.y, q.z, q.w],
                colour,
            }
        })
        .collect();
    let base = humanoid.base_state(e);
    // Called after the step's signals were recorded, before n_steps counts it.
    let last = record.at(record.n_steps, e);
    let (cmd, vel) = (record.command[last], record.lin_vel[last]);
    Frame {
        solids,
        focus: [base.position.x, base.position.y, base.position.z],
        caption: format!(
            "t {:.2} s   command {:.2} m/s   forward {:.2} m/s   height {:.2} m",
            (record.n_steps + 1) as f64 * record.control_dt,
            cmd[0],
            vel[0],
            record.height[last]
        ),
    }
}
