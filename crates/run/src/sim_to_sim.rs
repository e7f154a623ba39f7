//! A run's policy ready to play in MuJoCo (`pbrsc export RUN --mujoco DIR`):
//! the ONNX model, the robot as MJCF with pbrsc's actuators, and a runner
//! script that builds observations from MuJoCo's state as pbrsc builds them,
//! reading everything it needs from the model's metadata.
//!
//! Two MJCF files: `robot.xml`, whose ground contact is as stiff as MuJoCo
//! allows at the physics step (`solref` time constant 2 dt, critically
//! damped: pbrsc's contact is rigid, and MuJoCo's softer default holds the
//! feet's contact flags on longer), and `robot_default_contact.xml` with
//! MuJoCo's defaults, to show what the choice changes.

use std::path::{Path, PathBuf};

use crate::{LoadedRun, RunError, export_policy};
use pbrsc_env::Robot;

/// The runner, written beside the model.
pub const RUNNER: &str = include_str!("mujoco_runner.py");

/// The files `write_sim_to_sim` writes into its folder.
pub const FILES: [&str; 4] = [
    "policy.onnx",
    "robot.xml",
    "robot_default_contact.xml",
    "run_mujoco.py",
];

/// What was written, for the command to report.
pub struct SimToSim {
    pub dir: PathBuf,
    pub obs_dim: usize,
    pub action_dim: usize,
    /// The contact time constant of `robot.xml` (s).
    pub timeconst: f64,
}

/// Writes the policy at `checkpoint`, the MJCF files and the runner into `dir`.
pub fn write_sim_to_sim(
    loaded: &LoadedRun,
    iteration: u64,
    checkpoint: &Path,
    dir: &Path,
) -> Result<SimToSim, RunError> {
    let exported = export_policy(loaded, iteration, checkpoint)?;
    let env = &loaded.config.env;
    let robot = Robot::new(env).map_err(|source| RunError::Env {
        what: format!("{}: the run's robot", loaded.folder.label()),
        source: Box::new(source),
    })?;
    let timeconst = 2.0 * env.sim.dt;
    let stiff = robot.mjcf(env, Some([timeconst, 1.0]));
    let default = robot.mjcf(env, None);
    // Each file a regular file or a new path, and none of a run folder's:
    // checked for all before any is written.
    for name in FILES {
        crate::check_out(&dir.join(name))?;
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| RunError::io(format!("cannot create {}", dir.display()), e))?;
    for (name, bytes) in FILES.iter().zip([
        exported.bytes.as_slice(),
        stiff.as_bytes(),
        default.as_bytes(),
        RUNNER.as_bytes(),
    ]) {
        let path = dir.join(name);
        pbrsc_files::write_atomic(&path, bytes)
            .map_err(|e| RunError::io(format!("cannot write {}", path.display()), e))?;
    }
    Ok(SimToSim {
        dir: dir.to_path_buf(),
        obs_dim: exported.obs_dim,
        action_dim: exported.action_dim,
        timeconst,
    })
}
