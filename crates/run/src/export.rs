//! A run's policy as an ONNX file: the checkpoint's mean action, with what a
//! robot-side runtime needs to feed it and apply its actions in the metadata.
//!
//! Metadata keys (values are text; lists and tables are JSON), version
//! [`METADATA_VERSION`] (`metadata_version`):
//! `observation_layout` (name, offset, width of each block of `obs`),
//! `observation_blocks` (per block, in row order: its key, as
//! `observations.layout` writes it, its width and the scale each value is
//! multiplied by), `observation_definitions` (what each block's values
//! are: frames, points, units), `observation_clip`, `clock` (the gait
//! clock's frequency, advance and form), `joint_order`, `default_pose` (rad,
//! joint order), `action_scale`, `action_clip`, `kp`, `kd`, `effort` (the
//! torque clip), `armature`, `physics_dt`, `decimation`, `control_dt`,
//! `feet` and `foot_contact_force` (a foot is in contact when the vertical
//! force on it on the last physics step exceeds it, N), `reset` (the reset
//! distribution: height, joint ranges or scale, velocities), `terminations`
//! (what ends an episode: bodies touching the ground, tilt, height),
//! `height_scale`,
//! `phase_frequency`, and the run's `robot`, `spec_fingerprint`, `variant`,
//! `spec`, `iteration`.

use std::path::Path;

use serde_json::{Value, json};

use super::{LoadedRun, RunError};
use crate::onnx::{self, ModelInfo};
use pbrsc_env::Robot;
use pbrsc_env::legged::observation_layout;

use pbrsc_ppo::Policy;

/// A policy as an ONNX model, and the sizes of its input and output rows.
pub struct ExportedPolicy {
    pub bytes: Vec<u8>,
    pub obs_dim: usize,
    pub action_dim: usize,
}

/// The run's policy at `checkpoint` (iteration `iteration`) as ONNX bytes.
pub fn export_policy(
    loaded: &LoadedRun,
    iteration: u64,
    checkpoint: &Path,
) -> Result<ExportedPolicy, RunError> {
    // How the run and its spec are named in the model: never a machine's absolute path.
    let root = loaded.folder.label();
    let robot = Robot::new(&loaded.config.env).map_err(|source| RunError::Env {
        what: format!("{root}: the run's robot"),
        source: Box::new(source),
    })?;
    let layout = observation_layout(
        &loaded.config.env.observations,
        robot.n_joints(),
        robot.feet.len(),
    );
    let policy = robot_policy(checkpoint, &robot, &layout)?;
    let info = ModelInfo {
        doc: format!(
            "pbrsc policy of {root} at iteration {iteration}: `{}` [batch, {}] \
             observation rows as `observation_layout` lays them out (no noise); `{}` \
             [batch, {}] the mean action. Joint targets are default_pose + action_scale * \
             clip(action, +-action_clip) in joint_order; torques kp (target - q) - kd qd.",
            onnx::INPUT,
            policy.obs_dim(),
            onnx::OUTPUT,
            policy.action_dim()
        ),
        metadata: metadata(loaded, &robot, &layout, iteration),
    };
    let bytes = onnx::policy_model(&policy.layers(), &info).map_err(|e| RunError::Export {
        checkpoint: checkpoint.to_path_buf(),
        why: e.to_string(),
    })?;
    Ok(ExportedPolicy {
        bytes,
        obs_dim: policy.obs_dim(),
        action_dim: policy.action_dim(),
    })
}

/// The checkpoint's policy, checked to map the robot's observations to its
/// joints.
fn robot_policy(
    checkpoint: &Path,
    robot: &Robot,
    layout: &[(&str, usize)],
) -> Result<Policy, RunError> {
    // The seed only drives sampled actions, which the export leaves out.
    let policy = Policy::from_checkpoint(checkpoint, 0).map_err(|source| RunError::Checkpoint {
        what: format!("cannot read the policy in {}", checkpoint.display()),
        source,
    })?;
    let obs_dim: usize = layout.iter().map(|(_, w)| w).sum();
    if policy.obs_dim() != obs_dim || policy.action_dim() != robot.n_joints() {
        return Err(RunError::PolicyShape {
            checkpoint: checkpoint.to_path_buf(),
            obs: policy.obs_dim(),
            actions: policy.action_dim(),
            env_obs: obs_dim,
            env_actions: robot.n_joints(),
        });
    }
    Ok(policy)
}

/// The model's metadata (the keys of this module's doc), as text.
fn metadata(
    loaded: &LoadedRun,
    robot: &Robot,
    layout: &[(&str, usize)],
    iteration: u64,
) -> Vec<(String, String)> {
    let env = &loaded.config.env;
    let schema = &robot.schema;
    // As the settings write it (f64), not as the env holds it (f32).
    let default_pose = env.default_pose(schema).unwrap_or_default();
    let mut offset = 0;
    let layout: Vec<serde_json::Value> = layout
        .iter()
        .map(|&(name, width)| {
            offset += width;
            json!({ "name": name, "offset": offset - width, "width": width })
        })
        .collect();
    let joints: Vec<&str> = schema.joints.iter().map(|j| j.full).collect();
    let text = |v: f64| v.to_string();
    let deployment = deployment(env, robot);
    let metadata: [(&str, String); 16] = [
        ("robot", env.robot.name.clone()),
        (
            "observation_layout",
            serde_json::Value::from(layout).to_string(),
        ),
        ("joint_order", json!(joints).to_string()),
        ("default_pose", json!(default_pose).to_string()),
        ("action_scale", text(env.control.action_scale)),
        ("action_clip", text(env.control.action_clip)),
        ("kp", json!(robot.gains.kp).to_string()),
        ("kd", json!(robot.gains.kd).to_string()),
        ("control_dt", text(env.control_dt())),
        ("observation_clip", text(env.observations.clip)),
        ("height_scale", text(env.observations.height_scale)),
        ("phase_frequency", text(env.observations.phase_frequency)),
        ("spec_fingerprint", loaded.spec.fingerprint.clone()),
        (
            "variant",
            loaded.compiled.program.variant().label().to_owned(),
        ),
        ("spec", super::run_label(&loaded.spec.main)),
        ("iteration", iteration.to_string()),
    ];
    metadata
        .into_iter()
        .map(|(k, v)| (k.to_owned(), v))
        .chain(deployment)
        .collect()
}

/// The version of the metadata's keys and meanings: raised when one changes.
pub const METADATA_VERSION: u32 = 2;

/// What a controller needs beyond the first keys to build the observation
/// and apply the action, as pbrsc does (docs: README, "ONNX").
fn deployment(env: &pbrsc_env::EnvConfig, robot: &Robot) -> Vec<(String, String)> {
    use pbrsc_env::legged::ObservationBlock as B;
    let obs = &env.observations;
    let (n, feet) = (robot.n_joints(), robot.feet.len());
    let blocks: Vec<Value> = (obs.layout.iter())
        .map(|&b| {
            let scale: Vec<f64> = match b {
                B::Commands => obs.commands_scale.to_vec(),
                B::Height => vec![
                    obs.scale
                        .get(&B::Height)
                        .copied()
                        .unwrap_or(obs.height_scale),
                ],
                B::Clock => vec![1.0],
                _ => vec![obs.scale.get(&b).copied().unwrap_or(1.0)],
            };
            let key = serde_json::to_value(b).expect("a block serialises");
            json!({ "block": key, "width": b.width(n, feet), "scale": scale })
        })
        .collect();
    let definitions = json!({
        "height": "base frame origin's height above the ground (m)",
        "lin_vel": "velocity of the base body's centre of mass, in the base frame (m/s)",
        "ang_vel": "angular velocity of the base, in the base frame (rad/s)",
        "gravity": "unit gravity direction (0, 0, -1) in the base frame",
        "commands": "commanded forward and lateral velocity (m/s, base frame) and yaw rate (rad/s)",
        "clock": "smooth square wave sin(2 pi p) / (2 sqrt(sin(2 pi p)^2 + 0.04)) + 1/2, sin(2 pi p), cos(2 pi p) of the clock phase p",
        "joint_pos": "joint positions (rad), joint order",
        "joint_pos_rel": "joint positions less default_pose (rad), joint order",
        "joint_vel": "joint velocities (rad/s), joint order",
        "actions": "the previous action as the policy gave it, clipped to +-action_clip",
        "contacts": "1 per foot in contact (vertical force on the last physics step above foot_contact_force), else 0",
    });
    let clock = json!({
        "frequency_hz": obs.phase_frequency,
        "advance": "after each control step p <- fract(p + control_dt * frequency_hz), before the observation",
        "at_reset": "p drawn uniformly in [0, 1)",
    });
    let r = &env.reset;
    let reset = json!({
        "height": r.height, "max_rpy": r.max_rpy, "max_lin_vel": r.max_lin_vel,
        "max_ang_vel": r.max_ang_vel, "max_joint_vel": r.max_joint_vel,
        "joint_scale": r.joint_scale, "joint_ranges": robot.reset_ranges,
        "note": "joints with a range start uniformly in it; the others at default_pose times a factor drawn in joint_scale",
    });
    let feet_links: Vec<&str> = (robot.feet.iter())
        .map(|&b| robot.model.bodies[b].name.as_str())
        .collect();
    let armature: Vec<f64> = robot.model.joints.iter().map(|j| j.armature).collect();
    let t = &env.terminations;
    let terminations = json!({
        "bodies": (robot.termination_bodies.iter())
            .map(|&b| robot.model.bodies[b].name.as_str())
            .collect::<Vec<_>>(),
        "contact_force": t.contact_force, "max_tilt": t.max_tilt, "min_height": t.min_height,
        "max_lin_vel": t.max_lin_vel, "max_ang_vel": t.max_ang_vel,
    });
    [
        ("metadata_version", METADATA_VERSION.to_string()),
        ("observation_blocks", Value::from(blocks).to_string()),
        ("observation_definitions", definitions.to_string()),
        ("clock", clock.to_string()),
        ("effort", json!(robot.gains.effort).to_string()),
        ("armature", json!(armature).to_string()),
        ("physics_dt", env.sim.dt.to_string()),
        ("decimation", env.control.decimation.to_string()),
        ("feet", json!(feet_links).to_string()),
        (
            "foot_contact_force",
            env.terminations.foot_contact_force.to_string(),
        ),
        ("reset", reset.to_string()),
        ("terminations", terminations.to_string()),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_owned(), v))
    .collect()
}
