//! Robot files: a robot described as data (its URDF, the joints in the
//! policy's order and their labels, gains, default pose, limits, rates, feet,
//! terminations, resets, commands, observations, domain randomisation), read
//! and checked into the env's settings.
//!
//! A robot file is a TOML file with the sections of the env's settings
//! (`[robot]`, `[control]`, `[reset]`, ...; docs/robots.md is the reference).
//! Keys it leaves out take legged_gym's defaults ([`generic`]), but for the
//! few that no robot shares (its URDF, feet, gains and standing height),
//! which it must give. Every error names the file, the line and the key.
//! The built-in robots (`humanoid`) are robot files compiled in.

use std::path::{Path, PathBuf};

use crate::EnvError;
use crate::legged::{EnvConfig, FootPoint, ObservationBlock, ObservationConfig, PerJoint, Robot};
use pbrsc_config::line_of;
use pbrsc_schema::Schema;

/// The largest robot file read: a robot file is a page of settings.
const MAX_BYTES: u64 = 1 << 20;

/// Keys every robot file gives itself: nothing general can stand for them.
const REQUIRED: [&str; 5] = [
    "robot.urdf",
    "robot.feet",
    "control.kp",
    "control.kd",
    "reset.height",
];

/// The robots compiled into pbrsc: name, robot file.
const BUILTIN: [(&str, &str); 1] = [(
    "humanoid",
    include_str!("../../../robots/humanoid/robot.toml"),
)];

/// The names of the built-in robots.
pub fn builtin_names() -> Vec<&'static str> {
    BUILTIN.iter().map(|(name, _)| *name).collect()
}

/// A robot file that cannot be used: where, and why.
#[derive(Debug, thiserror::Error)]
#[error("{}{}", file.display(), line.map_or(String::new(), |l| format!(":{l}")))]
pub struct RobotFileError {
    /// The robot file (`humanoid (built-in)` for a built-in one).
    pub file: PathBuf,
    /// The line of the key at fault, when it is written in the file.
    pub line: Option<usize>,
    #[source]
    pub source: EnvError,
}

/// legged_gym's defaults (its `LeggedRobotCfg`) for what a robot file leaves
/// out: 200 Hz physics with decimation 4, 20 s episodes, commands of +-1 in
/// every direction drawn every 10 s, no pushes (legged_gym's, when asked: up
/// to 1 m/s every 15 s), the
/// default pose scaled by 0.5-1.5 at reset, legged_gym's observation row and
/// scales, its noise (in the observation's units), no domain randomisation.
pub fn generic() -> EnvConfig {
    let mut config = EnvConfig::default();
    let robot = &mut config.robot;
    robot.name = "robot".into();
    robot.joints = Default::default();
    robot.bodies = Default::default();
    robot.feet = Vec::new();
    robot.foot_point = FootPoint::Link;
    config.sim.dt = 0.005;
    let control = &mut config.control;
    control.decimation = 4;
    control.kp = PerJoint::All(0.0);
    control.kd = PerJoint::All(0.0);
    control.action_scale = 0.25;
    control.action_clip = 100.0;
    control.default_pose = Default::default();
    let commands = &mut config.commands;
    commands.resampling_s = 10.0;
    commands.vx = [-1.0, 1.0];
    commands.vy = [-1.0, 1.0];
    commands.yaw = [-1.0, 1.0];
    commands.min_xy = 0.2;
    commands.min_yaw = 0.0;
    // Pushes are domain randomisation: off unless the robot file asks
    // (legged_gym pushes by default; its interval and speed are kept).
    config.pushes.enabled = false;
    config.pushes.interval_s = 15.0;
    config.pushes.max_vx = 1.0;
    config.pushes.max_vy = 1.0;
    let reset = &mut config.reset;
    reset.episode_s = 20.0;
    reset.max_rpy = 0.0;
    reset.joint_positions = Default::default();
    reset.max_joint_vel = 0.0;
    reset.joint_scale = [0.5, 1.5];
    let terminations = &mut config.terminations;
    // The root body's link, once the URDF is read (`parse`).
    terminations.contact_links = Vec::new();
    // No velocity, tilt or height terminations: legged_gym has none.
    terminations.max_lin_vel = 100.0;
    terminations.max_ang_vel = 100.0;
    terminations.max_tilt = 1.0;
    terminations.min_height = 0.0;
    config.observations = legged_gym_observations();
    config
}

fn legged_gym_observations() -> ObservationConfig {
    use ObservationBlock::*;
    ObservationConfig {
        layout: vec![
            LinVel,
            AngVel,
            Gravity,
            Commands,
            JointPosRel,
            JointVel,
            Actions,
        ],
        scale: [(LinVel, 2.0), (AngVel, 0.25), (JointVel, 0.05)].into(),
        commands_scale: [2.0, 2.0, 0.25],
        noise: true,
        height_scale: 1.0,
        noise_height: 0.0,
        noise_lin_vel: 0.1 * 2.0,
        noise_ang_vel: 0.2 * 0.25,
        noise_gravity: 0.05,
        noise_q: 0.01,
        noise_qd: 1.5 * 0.05,
        noise_contact: 0.0,
        clip: 100.0,
        phase_frequency: 1.0,
    }
}

/// `table` merged into `base` section by section: a key a section of `table`
/// gives replaces the default's whole value, tables included (a robot's
/// `default_pose` is its own, not added to another's).
fn merge(base: &mut toml::Table, table: toml::Table) {
    for (section, value) in table {
        match (base.get_mut(&section), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(t)) => {
                for (key, value) in t {
                    b.insert(key, value);
                }
            }
            (_, value) => {
                base.insert(section, value);
            }
        }
    }
}

/// Whether the dotted `key` is written in `table`.
fn has_key(table: &toml::Table, key: &str) -> bool {
    let mut at = table;
    let mut parts = key.split('.').peekable();
    while let Some(part) = parts.next() {
        match (at.get(part), parts.peek()) {
            (Some(_), None) => return true,
            (Some(toml::Value::Table(inner)), Some(_)) => at = inner,
            _ => return false,
        }
    }
    false
}

/// The settings a robot file's `text` says, over [`generic`], and the
/// schema of its robot; `dir` is where its relative paths start, `name` the
/// robot's name when the file gives none. Errors carry the key; [`load`]
/// adds the line.
fn parse(
    text: &str,
    dir: &Path,
    builtin: bool,
    name: Option<String>,
) -> Result<(EnvConfig, Schema), EnvError> {
    // Unknown keys and wrong types, as toml reports them (with their line).
    toml::from_str::<EnvConfig>(text).map_err(|e| EnvError::ConfigFile {
        message: e.to_string().trim().to_string(),
    })?;
    let written: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| EnvError::ConfigFile {
            message: e.to_string().trim().to_string(),
        })?;
    for key in REQUIRED {
        let builtin_urdf = builtin && key == "robot.urdf";
        if !(has_key(&written, key) || builtin_urdf) {
            return Err(EnvError::setting(
                key,
                "a robot file gives it: no default fits every robot",
            ));
        }
    }
    let root_terminates = !has_key(&written, "terminations.contact_links");
    let named = has_key(&written, "robot.name");
    let mut merged = toml::Table::try_from(generic()).expect("the defaults serialise");
    merge(&mut merged, written);
    let mut config: EnvConfig =
        toml::Value::Table(merged)
            .try_into()
            .map_err(|e: toml::de::Error| EnvError::ConfigFile {
                message: e.to_string().trim().to_string(),
            })?;
    let robot = &mut config.robot;
    if let Some(name) = name.filter(|_| !named) {
        robot.name = name;
    }
    robot.urdf = robot.urdf.take().map(|p| dir.join(p));
    for path in robot.packages.values_mut() {
        *path = dir.join(&*path);
    }
    if root_terminates {
        // legged_gym ends an episode when the base touches the ground,
        // whatever the URDF calls it: the root body's link.
        config.terminations.contact_links.clear();
    }
    config.validate()?;
    // The robot itself: its URDF loads, the labels, feet and per-joint keys fit it.
    let robot = Robot::new(&config)?;
    if root_terminates {
        config.terminations.contact_links = vec![robot.model.bodies[0].name.clone()];
    }
    Ok((config, robot.schema))
}

/// Reads the robot `reference` names: a built-in robot's name, or the path
/// of a robot file (relative to `relative_to`). The robot file's name is
/// `robot.name`, else the file's folder's name.
pub fn load(reference: &str, relative_to: &Path) -> Result<EnvConfig, RobotFileError> {
    if let Some((name, text)) = BUILTIN.iter().find(|(name, _)| *name == reference) {
        let file = PathBuf::from(format!("{name} (built-in)"));
        return parse(text, Path::new(""), true, None)
            .map(|(config, _)| config)
            .map_err(|source| located(file, text, source));
    }
    load_file(&relative_to.join(reference))
}

/// Reads the robot file at `path` (never a built-in robot, whatever its name).
pub fn load_file(path: &Path) -> Result<EnvConfig, RobotFileError> {
    load_file_with_schema(path).map(|(config, _)| config)
}

/// [`load_file`], and the schema of the robot, which reading the file
/// builds to check it (so that a caller needs not load the URDF again).
pub fn load_file_with_schema(path: &Path) -> Result<(EnvConfig, Schema), RobotFileError> {
    let path = path.to_path_buf();
    let text = read(&path).map_err(|source| RobotFileError {
        file: path.clone(),
        line: None,
        source,
    })?;
    let dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
    // Unnamed, a robot is named after its robot file's folder.
    let folder = match dir.as_os_str().is_empty() {
        true => Path::new("."),
        false => dir.as_path(),
    };
    let folder = std::path::absolute(folder).unwrap_or_else(|_| folder.to_path_buf());
    let name = folder
        .file_name()
        .map_or("robot".into(), |n| n.to_string_lossy().into_owned());
    parse(&text, &dir, false, Some(name)).map_err(|e| located(path.clone(), &text, e))
}

/// The robot file's text, refusing what is not a regular file or is too large.
fn read(path: &Path) -> Result<String, EnvError> {
    let refuse = |why: String| EnvError::ConfigFile {
        message: format!("cannot read the robot file: {why}"),
    };
    let meta = std::fs::metadata(path).map_err(|e| refuse(e.to_string()))?;
    if !meta.is_file() {
        return Err(refuse("not a regular file".into()));
    }
    if meta.len() > MAX_BYTES {
        return Err(refuse(format!(
            "{} bytes, more than a robot file's {MAX_BYTES}",
            meta.len()
        )));
    }
    std::fs::read_to_string(path).map_err(|e| refuse(e.to_string()))
}

/// `source` located in `file`: on the line of its key, where it has one.
fn located(file: PathBuf, text: &str, source: EnvError) -> RobotFileError {
    let line = match &source {
        EnvError::Setting(e) => line_of(text, &e.key),
        _ => None,
    };
    RobotFileError { file, line, source }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_builtin_humanoid_is_the_envs_defaults() {
        let loaded = load("humanoid", Path::new(".")).unwrap();
        assert_eq!(loaded, EnvConfig::default());
    }

    #[test]
    fn the_generic_defaults_are_valid_once_a_robot_has_its_feet() {
        let mut config = generic();
        config.robot.feet = vec!["foot".into()];
        config.validate().unwrap();
    }
}
