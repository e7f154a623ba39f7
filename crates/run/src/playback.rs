//! Running a trained policy and recording what the robots do: commanded and
//! actual velocities, base height, falls, every reward term per step, and
//! the body poses and every signal of one robot (for an animation, which
//! `plot` draws, and for `pbrsc eval`). `play` and the study reports measure
//! policies through here.

use std::path::Path;

use super::{RunConfig, RunError, build_env};
use crate::SpecEnv;
use pbrsc_env::{LeggedEnv, VecEnv};
use pbrsc_lang::ir::Program;
use pbrsc_ppo::Policy;
use pbrsc_schema::{Schema, SignalBatch, SignalId};
use pbrsc_sim::Engine;
use pbrsc_sim::Pose;
use pbrsc_sim::urdf::RobotModel;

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
    /// Trace this env: its robot's solids after every step (for an
    /// animation) and its every signal (for `pbrsc eval`).
    pub frames_of_env: Option<usize>,
    /// The engine to play on; `None`: the one the run trained on if its
    /// joints are exact, else the articulated engine (`played_engine`).
    pub engine: Option<Engine>,
}

/// The engine a policy is played on: the one asked for, or the run's own
/// when its joints are exact, or else the exact default (a policy trained on
/// impulse joints is judged on the robot the study simulates).
pub(crate) fn played_engine(trained: Engine, asked: Option<Engine>) -> Engine {
    asked.unwrap_or(match trained {
        Engine::RapierImpulse => Engine::default(),
        exact => exact,
    })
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
            engine: None,
        }
    }
}

/// What happened, step by step. Per-step arrays are step-major:
/// `[step * n_envs + env]`; `terms` is `[(step * n_terms + term) * n_envs + env]`.
#[derive(Clone, Debug, Default)]
pub struct PlayRecord {
    /// The engine the run trained on, and the one this playback ran on.
    pub trained_engine: Engine,
    pub played_engine: Engine,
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
    /// The total reward of each step, `[step * n_envs + env]`.
    pub reward: Vec<f32>,
    /// The traced env ([`PlaySettings::frames_of_env`]).
    pub traced_env: Option<usize>,
    /// Its robot right after each step (fallen robots before their reset), one per step.
    pub poses: Vec<RobotPose>,
    /// The robot those poses are of (with the traced env only).
    pub robot: Option<RobotModel>,
    /// The bodies of its feet.
    pub feet: Vec<usize>,
    /// Its every signal, in order: the state each episode began in, then
    /// each step's outcome. The rows `pbrsc eval --trajectory` reads.
    pub trace: Vec<TraceRow>,
}

/// The traced robot at one instant.
#[derive(Clone, Debug)]
pub struct RobotPose {
    /// Every body's world pose, in [`RobotModel::bodies`] order.
    pub bodies: Vec<Pose>,
    /// Whether each foot touches the ground (`contact`).
    pub feet_on_ground: Vec<bool>,
}

/// One row of the traced env's signals.
#[derive(Clone, Debug)]
pub struct TraceRow {
    /// The step (index into the per-step arrays) whose outcome this is;
    /// `None` for the reset state an episode began in.
    pub step: Option<usize>,
    /// The env's signals, as a batch of one env.
    pub signals: SignalBatch,
}

/// Env `e`'s signals as a batch of one env.
fn one_env(schema: &Schema, signals: &SignalBatch, e: usize) -> SignalBatch {
    let mut row = SignalBatch::new(schema, 1);
    for s in 0..schema.signals.len() {
        let id = SignalId(s as u32);
        for c in 0..schema.width(id) {
            row.set(id, c, 0, signals.get(id, c, e));
        }
    }
    row
}

/// How long after its start (or its reset after a fall) a robot counts as
/// up to speed: every robot starts standing, and the study's policies reach
/// a 1 m/s walk within about a second, after which their error stays level
/// (docs/benchmarks.md). The settled figures leave these steps out.
pub const SETTLE_S: f64 = 1.0;

/// Tracking over the settled steps only: those at least [`SETTLE_S`] into
/// their episode. What a velocity-tracking error means once the robot walks;
/// the whole-run means add the start from standing to it.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Settled {
    /// The settled share of all steps.
    pub share: f64,
    pub mean_vx: f64,
    pub mean_abs_vx_error: f64,
    pub mean_yaw_rate: f64,
    pub mean_abs_yaw_rate_error: f64,
}

/// The figures `play` reports.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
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
    /// `None` when no step is settled (a playback shorter than
    /// [`SETTLE_S`], or every robot fell sooner) and in summaries written
    /// before pbrsc measured it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settled: Option<Settled>,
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
            settled: self.settled(),
        }
    }

    /// Whether each step (`[step * n_envs + env]`) ended at least
    /// [`SETTLE_S`] after its episode began.
    fn settled_steps(&self) -> Vec<bool> {
        let settle_steps = (SETTLE_S / self.control_dt).round() as usize;
        let mut into_episode = vec![0_usize; self.n_envs];
        let mut settled = Vec::with_capacity(self.n_steps * self.n_envs);
        for step in 0..self.n_steps {
            for (env, steps) in into_episode.iter_mut().enumerate() {
                *steps += 1;
                settled.push(*steps >= settle_steps);
                if self.failed[self.at(step, env)] {
                    *steps = 0;
                }
            }
        }
        settled
    }

    fn settled(&self) -> Option<Settled> {
        let steps: Vec<usize> = (self.settled_steps().into_iter().enumerate())
            .filter_map(|(i, settled)| settled.then_some(i))
            .collect();
        if steps.is_empty() {
            return None;
        }
        let n = steps.len() as f64;
        let mean =
            |f: &dyn Fn(usize) -> f32| steps.iter().map(|&i| f64::from(f(i))).sum::<f64>() / n;
        Some(Settled {
            share: n / (self.n_steps * self.n_envs) as f64,
            mean_vx: mean(&|i| self.lin_vel[i][0]),
            mean_abs_vx_error: mean(&|i| (self.lin_vel[i][0] - self.command[i][0]).abs()),
            mean_yaw_rate: mean(&|i| self.yaw_rate[i]),
            mean_abs_yaw_rate_error: mean(&|i| (self.yaw_rate[i] - self.command[i][2]).abs()),
        })
    }
}

fn csv_bytes(header: &[String], rows: impl Iterator<Item = Vec<String>>) -> Vec<u8> {
    let mut writer = csv::Writer::from_writer(Vec::new());
    // Writing into memory cannot fail: the writer only reports io errors.
    let _ = writer.write_record(header);
    for row in rows {
        let _ = writer.write_record(&row);
    }
    writer.into_inner().unwrap_or_default()
}

impl PlayRecord {
    /// The traced env's signals as CSV, one row per [`TraceRow`], every
    /// component of `schema` a column: the format `pbrsc eval --trajectory`
    /// reads. Values are written in their shortest exact form.
    pub fn trajectory_csv(&self, schema: &Schema) -> Vec<u8> {
        pbrsc_eval::write_trajectory(schema, self.trace.iter().map(|row| &row.signals))
    }

    /// One row per step and robot: time, command, velocities, height, fall,
    /// total reward and every term's reward.
    pub fn tracking_csv(&self) -> Vec<u8> {
        let mut header: Vec<String> = [
            "step",
            "time_s",
            "robot",
            "cmd_vx",
            "cmd_vy",
            "cmd_yaw_rate",
            "vx",
            "vy",
            "vz",
            "yaw_rate",
            "height",
            "failed",
            "reward",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        header.extend(self.term_names.iter().map(|n| format!("term:{n}")));
        let rows = (0..self.n_steps).flat_map(|step| {
            (0..self.n_envs).map(move |env| {
                let i = self.at(step, env);
                let (cmd, v) = (self.command[i], self.lin_vel[i]);
                let mut row = vec![
                    (step + 1).to_string(),
                    format!("{:.4}", (step + 1) as f64 * self.control_dt),
                    env.to_string(),
                ];
                row.extend(cmd.iter().chain(&v).map(|x| x.to_string()));
                row.push(self.yaw_rate[i].to_string());
                row.push(self.height[i].to_string());
                row.push(u8::from(self.failed[i]).to_string());
                row.push(self.reward.get(i).map_or(String::new(), |r| r.to_string()));
                row.extend((0..self.term_names.len()).map(|t| self.term(step, t, env).to_string()));
                row
            })
        });
        csv_bytes(&header, rows)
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
    fn resolve(schema: &pbrsc_schema::Schema) -> Result<Columns, RunError> {
        let get = |name: &str| {
            schema
                .lookup(name)
                .ok_or_else(|| RunError::MissingSignal(name.to_string()))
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

/// The policy in `checkpoint`, checked to fit `env`.
fn load_policy(checkpoint: &Path, env: &SpecEnv, seed: u64) -> Result<Policy, RunError> {
    let policy =
        Policy::from_checkpoint(checkpoint, seed).map_err(|source| RunError::Checkpoint {
            what: "cannot load the policy".into(),
            source,
        })?;
    if policy.obs_dim() != env.obs_dim() || policy.action_dim() != env.action_dim() {
        return Err(RunError::PolicyShape {
            checkpoint: checkpoint.to_path_buf(),
            obs: policy.obs_dim(),
            actions: policy.action_dim(),
            env_obs: env.obs_dim(),
            env_actions: env.action_dim(),
        });
    }
    Ok(policy)
}

/// The env of a playback: the run's, with one episode covering the whole
/// playback and the settings' command, noise and pushes.
fn play_env(
    config: &RunConfig,
    program: &Program,
    settings: &PlaySettings,
) -> Result<SpecEnv, RunError> {
    if let Some(e) = settings.frames_of_env.filter(|&e| e >= settings.n_envs) {
        return Err(RunError::NoSuchEnv {
            env: e,
            n_envs: settings.n_envs,
        });
    }
    let mut config = config.clone();
    config.env.sim.engine = played_engine(config.env.sim.engine, settings.engine);
    // No time-outs, no staggered starts.
    config.env.reset.episode_s = settings.seconds + 1.0;
    config.env.reset.randomize_initial_episode_length = false;
    let mut env = build_env(&config, program, settings.n_envs, settings.seed)?;
    let humanoid = env.humanoid_mut();
    humanoid.set_fixed_command(settings.command);
    humanoid.set_observation_noise(settings.observation_noise);
    humanoid.set_pushes(settings.pushes);
    Ok(env)
}

/// Runs the policy in `checkpoint` on the run's env and reward.
pub fn play(
    config: &RunConfig,
    program: &Program,
    checkpoint: &Path,
    settings: &PlaySettings,
) -> Result<PlayRecord, RunError> {
    let mut env = play_env(config, program, settings)?;
    let mut policy = load_policy(checkpoint, &env, settings.seed)?;
    // A curriculum's weights and constants as the checkpoint's training had
    // them (what a resume from it would continue with).
    let info =
        pbrsc_ppo::read_checkpoint_info(checkpoint).map_err(|source| RunError::Checkpoint {
            what: "cannot read its progress".into(),
            source,
        })?;
    pbrsc_env::VecEnv::set_progress(&mut env, info.iteration, info.total_env_steps);
    let traced = settings.frames_of_env;
    let schema = env.humanoid().schema().clone();
    let columns = Columns::resolve(&schema)?;
    let mut record = PlayRecord {
        trained_engine: config.env.sim.engine,
        played_engine: played_engine(config.env.sim.engine, settings.engine),
        control_dt: config.env.control_dt(),
        n_envs: settings.n_envs,
        term_names: env.terms().iter().map(|t| t.name.clone()).collect(),
        traced_env: traced,
        robot: traced.map(|_| env.humanoid().model().clone()),
        feet: env.humanoid().feet().to_vec(),
        ..PlayRecord::default()
    };
    let n_steps = (settings.seconds / record.control_dt).round() as usize;
    let mut obs = env.reset().to_vec();
    // The state an episode of the traced env begins in.
    let reset_row = |env: &SpecEnv, e: usize| TraceRow {
        step: None,
        signals: one_env(&schema, env.humanoid().signals(), e),
    };
    record.trace.extend(traced.map(|e| reset_row(&env, e)));
    for _ in 0..n_steps {
        let actions = policy
            .act(&obs, settings.deterministic)
            .map_err(RunError::Policy)?
            .to_vec();
        let step = env.step_observing(&actions, &mut |humanoid| {
            columns.record(humanoid.signals(), &mut record);
            if let Some(e) = traced {
                record.trace.push(TraceRow {
                    step: Some(record.n_steps),
                    signals: one_env(&schema, humanoid.signals(), e),
                });
                record.poses.push(robot_pose(humanoid, e));
            }
        });
        record.terms.extend_from_slice(step.terms);
        record.reward.extend_from_slice(step.reward);
        obs.copy_from_slice(step.obs);
        let reset = traced.filter(|&e| step.failed[e] || step.timeout[e]);
        record.trace.extend(reset.map(|e| reset_row(&env, e)));
        record.n_steps += 1;
    }
    Ok(record)
}

/// Env `e`'s robot as it is now: body poses and feet on the ground.
fn robot_pose(humanoid: &LeggedEnv, e: usize) -> RobotPose {
    let contact = humanoid.schema().lookup("contact");
    let on_ground = |k: usize| contact.is_some_and(|c| humanoid.signals().get(c, k, e) != 0.0);
    RobotPose {
        bodies: humanoid.body_poses(e),
        feet_on_ground: (0..humanoid.feet().len()).map(on_ground).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two robots for six steps of 0.25 s (settled from the 4th step of an
    /// episode); robot 1 falls on its 2nd step and starts again.
    fn record() -> PlayRecord {
        let (n_steps, n_envs) = (6, 2);
        let mut record = PlayRecord {
            control_dt: 0.25,
            n_envs,
            n_steps,
            ..PlayRecord::default()
        };
        for step in 0..n_steps {
            for env in 0..n_envs {
                let vx = if env == 0 { 0.2 * step as f32 } else { -1.0 };
                record.command.push([1.0, 0.0, 0.5]);
                record.lin_vel.push([vx, 0.0, 0.0]);
                record.yaw_rate.push(0.25 * env as f32);
                record.height.push(0.6);
                record.failed.push(env == 1 && step == 1);
            }
        }
        record
    }

    #[test]
    fn settled_steps_restart_after_a_fall() {
        let settled = record().settled_steps();
        let of = |env: usize| (0..6).map(|s| settled[s * 2 + env]).collect::<Vec<_>>();
        assert_eq!(of(0), [false, false, false, true, true, true]);
        assert_eq!(of(1), [false, false, false, false, false, true]);
    }

    #[test]
    fn settled_figures_average_the_settled_steps_only() {
        let s = record().summary().settled.expect("four steps are settled");
        assert_eq!(s.share, 4.0 / 12.0);
        // Robot 0 at 0.6, 0.8 and 1.0 m/s, robot 1 at -1.0 m/s.
        assert!((s.mean_vx - (0.6 + 0.8 + 1.0 - 1.0) / 4.0).abs() < 1e-6);
        assert!((s.mean_abs_vx_error - (0.4 + 0.2 + 0.0 + 2.0) / 4.0).abs() < 1e-6);
        assert!((s.mean_yaw_rate - 0.25 / 4.0).abs() < 1e-6);
        assert!((s.mean_abs_yaw_rate_error - (0.5 * 3.0 + 0.25) / 4.0).abs() < 1e-6);
    }

    #[test]
    fn a_playback_too_short_to_settle_has_no_settled_figures() {
        let mut short = record();
        short.n_steps = 3;
        assert_eq!(short.summary().settled, None);
    }
}
