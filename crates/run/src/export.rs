//! A run's policy as an ONNX file: the checkpoint's mean action, with what a
//! robot-side runtime needs to feed it and apply its actions in the metadata.
//!
//! Metadata keys (values are text; lists and tables are JSON):
//! `observation_layout` (name, offset, width of each block of `obs`),
//! `joint_order`, `default_pose` (rad, joint order), `action_scale`,
//! `action_clip`, `kp`, `kd`, `control_dt`, `observation_clip`,
//! `height_scale`, `phase_frequency`, and the run's `spec_fingerprint`,
//! `variant`, `spec`, `iteration`.

use std::path::Path;

use serde_json::json;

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
        .collect()
}
