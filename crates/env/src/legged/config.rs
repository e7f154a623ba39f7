//! Settings of the humanoid task, with the study's values as defaults
//! (docs/study.md: "The robot", "Control and simulation", "Observations").
//!
//! Loaded from TOML: unknown keys are an error (serde's `deny_unknown_fields`,
//! reported by the toml crate with the key's line), and [`EnvConfig::validate`]
//! rejects out-of-range values naming the dotted key.

use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::EnvError;
use pbrsc_config::{Interval, Problem, SettingError, count, f32_in, f32_range, rule};
use pbrsc_sim::SimSettings;

pub use super::labels::{PartLabels, PerJoint};

/// Everything that defines a humanoid env.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnvConfig {
    pub robot: RobotConfig,
    pub sim: SimSettings,
    pub control: ControlConfig,
    pub commands: CommandConfig,
    pub pushes: PushConfig,
    pub reset: ResetConfig,
    pub terminations: TerminationConfig,
    pub observations: ObservationConfig,
    pub randomization: RandomizationConfig,
    /// Worker threads stepping the worlds; 0 means one per core.
    pub threads: usize,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotConfig {
    /// The robot's name (a built-in robot's, or its robot file's).
    pub name: String,
    /// The URDF file; `None`: the built-in robot `name`'s, compiled in.
    pub urdf: Option<PathBuf>,
    /// Where `package://NAME/...` paths of the URDF point.
    pub packages: BTreeMap<String, PathBuf>,
    /// The actuated joints' order and labels.
    pub joints: PartLabels,
    /// The bodies' labels (`order` is not used).
    pub bodies: PartLabels,
    /// The links whose ground contact is foot contact.
    pub feet: Vec<String>,
    /// The point of a foot that `foot_pos` and `foot_vel` follow.
    pub foot_point: FootPoint,
    /// Where a relative `urdf` or package path starts: the run folder that
    /// holds the robot's copy. Not a setting (never written); `None`: the
    /// working directory.
    #[serde(skip)]
    pub base: Option<PathBuf>,
}

impl RobotConfig {
    /// `path` as the robot's files are found: below `base` when relative.
    pub fn locate(&self, path: &std::path::Path) -> PathBuf {
        match &self.base {
            Some(base) if path.is_relative() => base.join(path),
            _ => path.to_path_buf(),
        }
    }
}

/// Which point of a foot its signals follow.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FootPoint {
    /// The centre of mass of the foot's body (the study's).
    Com,
    /// The origin of the foot link's frame (legged_gym's, for a foot
    /// welded to the shank it ends).
    Link,
}

impl Default for RobotConfig {
    fn default() -> Self {
        let sides = |left: &str, right: &str| {
            [("L", left), ("R", right)]
                .map(|(g, p)| (g.to_string(), p.to_string()))
                .into()
        };
        RobotConfig {
            name: "humanoid".into(),
            urdf: None,
            packages: BTreeMap::new(),
            joints: PartLabels {
                order: Vec::new(),
                groups: sides("left_*", "right_*"),
                kinds: BTreeMap::new(),
            },
            bodies: PartLabels {
                order: Vec::new(),
                groups: sides("left_*", "right_*"),
                kinds: [("thigh", "*_upper_leg"), ("shin", "*_lower_leg")]
                    .map(|(k, p)| (k.to_string(), p.to_string()))
                    .into(),
            },
            feet: vec!["left_foot".into(), "right_foot".into()],
            foot_point: FootPoint::Com,
            base: None,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlConfig {
    /// Physics steps per control step.
    pub decimation: usize,
    /// Proportional gain (N m/rad): one for every joint, or per joint.
    pub kp: PerJoint,
    /// Derivative gain (N m s/rad): one for every joint, or per joint.
    pub kd: PerJoint,
    /// Target = default pose + action_scale * clipped action.
    pub action_scale: f64,
    /// Actions are clipped to +-action_clip.
    pub action_clip: f64,
    /// Default joint positions (rad). Keys are joint names (`left_knee`) or
    /// side-less names (`knee`, both sides); joints not named are 0.
    pub default_pose: BTreeMap<String, f64>,
    /// Effort limits (N m or N) instead of the URDF's, per joint.
    pub effort: BTreeMap<String, f64>,
    /// Velocity limits (rad/s or m/s) instead of the URDF's, per joint.
    pub velocity: BTreeMap<String, f64>,
    /// Reflected rotor inertias (kg m^2) instead of the URDF's `rotor_inertia`.
    pub armature: BTreeMap<String, f64>,
}

impl Default for ControlConfig {
    fn default() -> Self {
        ControlConfig {
            decimation: 10,
            kp: PerJoint::All(30.0),
            kd: PerJoint::All(5.0),
            action_scale: 1.0,
            action_clip: 10.0,
            default_pose: [("hip_pitch", -0.2), ("knee", 0.25)]
                .into_iter()
                .map(|(k, v)| (k.to_string(), v))
                .collect(),
            effort: BTreeMap::new(),
            velocity: BTreeMap::new(),
            armature: BTreeMap::new(),
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CommandConfig {
    /// Seconds between command draws (also drawn at every reset).
    pub resampling_s: f64,
    /// Forward velocity range (m/s).
    pub vx: [f64; 2],
    /// Lateral velocity range (m/s).
    pub vy: [f64; 2],
    /// Yaw rate range (rad/s).
    pub yaw: [f64; 2],
    /// A drawn planar command with norm below this is set to 0 (both components).
    pub min_xy: f64,
    /// A drawn yaw command with magnitude below this is set to 0.
    pub min_yaw: f64,
}

impl Default for CommandConfig {
    fn default() -> Self {
        CommandConfig {
            resampling_s: 5.0,
            vx: [0.0, 4.5],
            vy: [-0.75, 0.75],
            yaw: [-2.0, 2.0],
            min_xy: 0.5,
            min_yaw: 0.5,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PushConfig {
    pub enabled: bool,
    /// Seconds between pushes (all envs at once, on the global step counter).
    pub interval_s: f64,
    /// A push sets the base's world x velocity uniformly in +-max_vx (m/s).
    pub max_vx: f64,
    /// ... and its world y velocity in +-max_vy (0: y is left alone).
    pub max_vy: f64,
}

impl Default for PushConfig {
    fn default() -> Self {
        PushConfig {
            enabled: true,
            interval_s: 2.5,
            max_vx: 0.5,
            max_vy: 0.0,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ResetConfig {
    /// Episode length (s); an episode that reaches it times out.
    pub episode_s: f64,
    /// Draw the first episode counters uniformly in [0, episode length), so
    /// that time-outs are spread over time (legged_gym's `init_at_random_ep_len`).
    pub randomize_initial_episode_length: bool,
    /// Base height at reset (m).
    pub height: f64,
    /// Roll, pitch and yaw are drawn uniformly in +-this (rad).
    pub max_rpy: f64,
    /// Base linear velocity components, uniformly in +-this (m/s, world frame).
    pub max_lin_vel: f64,
    /// Base angular velocity components, uniformly in +-this (rad/s, world frame).
    pub max_ang_vel: f64,
    /// Joint position ranges at reset (rad, absolute, not offsets from the
    /// default pose). Keys as in `control.default_pose`; joints not named start
    /// at their default position.
    pub joint_positions: BTreeMap<String, [f64; 2]>,
    /// Joint velocities, uniformly in +-this (rad/s).
    pub max_joint_vel: f64,
    /// Joints not named in `joint_positions` start at their default
    /// position times a factor drawn uniformly in this range (legged_gym's
    /// `[0.5, 1.5]`; `[1, 1]`: at their default position).
    pub joint_scale: [f64; 2],
    /// The gait clock's phase starts uniformly in [0, 1) (else at 0, as
    /// humanoid-gym and unitree_rl_gym start it); a spec's `clock_start` sets it.
    pub random_phase: bool,
}

impl Default for ResetConfig {
    fn default() -> Self {
        ResetConfig {
            episode_s: 5.0,
            randomize_initial_episode_length: true,
            height: 0.72,
            max_rpy: PI / 10.0,
            max_lin_vel: 0.5,
            max_ang_vel: 0.5,
            joint_positions: [
                ("hip_yaw", [-0.1, 0.1]),
                ("hip_abad", [-0.2, 0.2]),
                ("hip_pitch", [-0.2, 0.2]),
                ("knee", [0.6, 0.7]),
                ("ankle", [-0.3, 0.3]),
            ]
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect(),
            max_joint_vel: 0.1,
            joint_scale: [1.0, 1.0],
            random_phase: true,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TerminationConfig {
    /// Links whose contact ends the episode. A link welded to another (the
    /// arms, to the torso) shares that body's contacts.
    pub contact_links: Vec<String>,
    /// Contact force (N) above which a contact counts.
    pub contact_force: f64,
    /// Feet count as in contact above this vertical force (N).
    pub foot_contact_force: f64,
    /// Failure when the base speed exceeds this (m/s).
    pub max_lin_vel: f64,
    /// Failure when the base angular speed exceeds this (rad/s).
    pub max_ang_vel: f64,
    /// Failure when |g_x| or |g_y| (projected gravity) exceeds this.
    pub max_tilt: f64,
    /// Failure when the base is lower than this (m).
    pub min_height: f64,
}

impl Default for TerminationConfig {
    fn default() -> Self {
        let links = [
            "base",
            "left_upper_leg",
            "left_lower_leg",
            "right_upper_leg",
            "right_lower_leg",
            "left_upper_arm",
            "left_lower_arm",
            "left_hand",
            "right_upper_arm",
            "right_lower_arm",
            "right_hand",
        ];
        TerminationConfig {
            contact_links: links.iter().map(|s| s.to_string()).collect(),
            contact_force: 1.0,
            foot_contact_force: 1.0,
            max_lin_vel: 10.0,
            max_ang_vel: 5.0,
            max_tilt: 0.7,
            min_height: 0.3,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObservationConfig {
    /// The observation row: these blocks, in this order.
    pub layout: Vec<ObservationBlock>,
    /// A block's values are multiplied by its scale (1 when not named; the
    /// height's is `height_scale`).
    pub scale: BTreeMap<ObservationBlock, f64>,
    /// The commands' scales, forward, lateral and yaw rate (legged_gym's
    /// `commands_scale`).
    pub commands_scale: [f64; 3],
    /// Add uniform noise (half-widths below, in the observation's units,
    /// after scaling) to the observations.
    pub noise: bool,
    /// The base height is observed as z * height_scale.
    pub height_scale: f64,
    pub noise_height: f64,
    pub noise_lin_vel: f64,
    pub noise_ang_vel: f64,
    pub noise_gravity: f64,
    pub noise_q: f64,
    pub noise_qd: f64,
    pub noise_contact: f64,
    /// Observations are clipped to +-clip.
    pub clip: f64,
    /// Gait clock frequency (Hz).
    pub phase_frequency: f64,
}

/// One block of an observation row.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObservationBlock {
    /// Base height above the ground (1).
    Height,
    /// Base linear velocity, base frame (3).
    LinVel,
    /// Base angular velocity, base frame (3).
    AngVel,
    /// Projected gravity (3).
    Gravity,
    /// Commands vx, vy, yaw rate (3).
    Commands,
    /// The gait clock: a smooth square wave of the phase, its sine and cosine (3).
    Clock,
    /// Joint positions (one per joint).
    JointPos,
    /// Joint positions less the default pose (one per joint; legged_gym's).
    JointPosRel,
    /// Joint velocities (one per joint).
    JointVel,
    /// The last action, after clipping (one per joint).
    Actions,
    /// Foot contacts (one per foot).
    Contacts,
}

impl ObservationBlock {
    /// Its values for a robot of `joints` joints and `feet` feet.
    pub fn width(self, joints: usize, feet: usize) -> usize {
        use ObservationBlock::*;
        match self {
            Height => 1,
            LinVel | AngVel | Gravity | Commands | Clock => 3,
            JointPos | JointPosRel | JointVel | Actions => joints,
            Contacts => feet,
        }
    }

    /// What it holds, in words (the ONNX metadata and `pbrsc export` say it).
    pub fn describe(self) -> &'static str {
        use ObservationBlock::*;
        match self {
            Height => "base height * height_scale",
            LinVel => "base linear velocity, base frame",
            AngVel => "base angular velocity, base frame",
            Gravity => "projected gravity",
            Commands => "commands vx vy yaw",
            Clock => "smooth square wave of the phase, sin(2 pi phase), cos(2 pi phase)",
            JointPos => "joint positions",
            JointPosRel => "joint positions - default pose",
            JointVel => "joint velocities",
            Actions => "last actions",
            Contacts => "foot contacts",
        }
    }
}

/// The study's observation row: 38 values for 10 joints and 2 feet.
pub const STUDY_LAYOUT: [ObservationBlock; 9] = [
    ObservationBlock::Height,
    ObservationBlock::LinVel,
    ObservationBlock::AngVel,
    ObservationBlock::Gravity,
    ObservationBlock::Commands,
    ObservationBlock::Clock,
    ObservationBlock::JointPos,
    ObservationBlock::JointVel,
    ObservationBlock::Contacts,
];

impl Default for ObservationConfig {
    fn default() -> Self {
        ObservationConfig {
            layout: STUDY_LAYOUT.to_vec(),
            scale: BTreeMap::new(),
            commands_scale: [1.0; 3],
            noise: true,
            height_scale: 1.0 / 0.6565,
            noise_height: 0.05,
            noise_lin_vel: 0.1,
            noise_ang_vel: 0.05,
            noise_gravity: 0.05,
            noise_q: 0.005,
            noise_qd: 0.01,
            noise_contact: 0.1,
            clip: 100.0,
            phase_frequency: 1.0,
        }
    }
}

/// Domain randomisation at each reset: off unless asked for.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RandomizationConfig {
    /// Each robot's ground friction coefficient, drawn uniformly in this
    /// range at every reset; `None`: `sim.friction` for every robot.
    pub friction: Option<[f64; 2]>,
    /// Mass (kg) added to each robot's base at its centre of mass, drawn
    /// uniformly in this range at every reset (legged_gym's
    /// `added_mass_range`; negative takes mass away); `None`: the URDF's.
    pub added_mass: Option<[f64; 2]>,
}

/// A finite non-negative f32.
fn non_negative(value: f64, key: &str) -> Result<(), SettingError> {
    f32_in(key, value, Interval::NON_NEGATIVE).map(drop)
}

/// A finite positive f32.
fn positive(value: f64, key: &str) -> Result<(), SettingError> {
    f32_in(key, value, Interval::POSITIVE).map(drop)
}

/// A finite f32 range `[low, high]`.
fn range(value: [f64; 2], key: &str) -> Result<(), SettingError> {
    f32_range(key, value, Interval::FINITE).map(drop)
}

/// A finite f32.
fn finite(value: f64, key: &str) -> Result<(), SettingError> {
    f32_in(key, value, Interval::FINITE).map(drop)
}

impl EnvConfig {
    /// Reads a TOML file (see [`EnvConfig::from_toml_str`]).
    pub fn load(path: &std::path::Path) -> Result<Self, EnvError> {
        let text = std::fs::read_to_string(path).map_err(|e| EnvError::ConfigFile {
            message: format!("cannot read `{}`: {e}", path.display()),
        })?;
        Self::from_toml_str(&text).map_err(|e| match e {
            EnvError::Setting(e) => EnvError::SettingIn {
                file: path.to_path_buf(),
                source: e,
            },
            other => other,
        })
    }

    /// Parses TOML (every key optional) and validates it.
    pub fn from_toml_str(text: &str) -> Result<Self, EnvError> {
        let config: EnvConfig = toml::from_str(text).map_err(|e| EnvError::ConfigFile {
            message: e.to_string(),
        })?;
        config.validate()?;
        Ok(config)
    }

    /// Control steps in one episode.
    pub(crate) fn episode_steps(&self) -> usize {
        (self.reset.episode_s / self.control_dt()).round().max(1.0) as usize
    }

    /// Control time step (s).
    pub fn control_dt(&self) -> f64 {
        self.sim.dt * self.control.decimation as f64
    }

    /// Checks every value; the error names the first bad key.
    pub fn validate(&self) -> Result<(), EnvError> {
        self.validate_robot()?;
        self.validate_sim()?;
        self.validate_control()?;
        self.validate_reset()?;
        self.validate_terminations()?;
        count("threads", self.threads, 0, 256)?;
        Ok(())
    }

    fn validate_robot(&self) -> Result<(), EnvError> {
        let r = &self.robot;
        rule(!r.name.is_empty(), "robot.name", "must not be empty")?;
        rule(
            !r.feet.is_empty(),
            "robot.feet",
            "names no foot: a legged robot has at least one",
        )?;
        let mut seen = std::collections::BTreeSet::new();
        for foot in &r.feet {
            rule(
                seen.insert(foot),
                "robot.feet",
                format!("names `{foot}` twice"),
            )?;
        }
        Ok(())
    }

    fn validate_sim(&self) -> Result<(), EnvError> {
        let s = &self.sim;
        if s.joints.is_some() {
            return Err(SettingError::new(
                "sim.joints",
                Problem::Renamed(
                    "use `sim.engine = \"articulated\"` (the default), \
                     `\"rapier-multibody\"` or `\"rapier-impulse\"`"
                        .to_string(),
                ),
            )
            .into());
        }
        count("sim.contact_iterations", s.contact_iterations, 1, 256)?;
        f32_in("sim.dt", s.dt, Interval::left_open(0.0, 0.05))?;
        non_negative(s.gravity, "sim.gravity")?;
        count("sim.solver_iterations", s.solver_iterations, 1, 64)?;
        count("sim.pgs_iterations", s.pgs_iterations, 1, 64)?;
        count(
            "sim.stabilization_iterations",
            s.stabilization_iterations,
            0,
            64,
        )?;
        non_negative(s.friction, "sim.friction")?;
        count("sim.robots_per_world", s.robots_per_world, 1, 4096)?;
        positive(s.spacing, "sim.spacing")?;
        Ok(())
    }

    fn validate_control(&self) -> Result<(), EnvError> {
        let c = &self.control;
        count("control.decimation", c.decimation, 1, 1000)?;
        for (gain, key) in [(&c.kp, "control.kp"), (&c.kd, "control.kd")] {
            for (selector, v) in gain.written() {
                non_negative(v, &format!("{key}{selector}"))?;
            }
        }
        for (table, key, allowed) in [
            (&c.effort, "control.effort", Interval::POSITIVE),
            (&c.velocity, "control.velocity", Interval::POSITIVE),
            (&c.armature, "control.armature", Interval::NON_NEGATIVE),
        ] {
            for (selector, v) in table {
                f32_in(&format!("{key}.{selector}"), *v, allowed)?;
            }
        }
        positive(c.action_scale, "control.action_scale")?;
        positive(c.action_clip, "control.action_clip")?;
        for (name, v) in &c.default_pose {
            finite(*v, &format!("control.default_pose.{name}"))?;
        }
        let m = &self.commands;
        positive(m.resampling_s, "commands.resampling_s")?;
        range(m.vx, "commands.vx")?;
        range(m.vy, "commands.vy")?;
        range(m.yaw, "commands.yaw")?;
        non_negative(m.min_xy, "commands.min_xy")?;
        non_negative(m.min_yaw, "commands.min_yaw")?;
        let p = &self.pushes;
        positive(p.interval_s, "pushes.interval_s")?;
        non_negative(p.max_vx, "pushes.max_vx")?;
        non_negative(p.max_vy, "pushes.max_vy")?;
        Ok(())
    }

    fn validate_terminations(&self) -> Result<(), EnvError> {
        let t = &self.terminations;
        non_negative(t.contact_force, "terminations.contact_force")?;
        non_negative(t.foot_contact_force, "terminations.foot_contact_force")?;
        positive(t.max_lin_vel, "terminations.max_lin_vel")?;
        positive(t.max_ang_vel, "terminations.max_ang_vel")?;
        f32_in(
            "terminations.max_tilt",
            t.max_tilt,
            Interval::left_open(0.0, 1.0),
        )?;
        finite(t.min_height, "terminations.min_height")?;
        let o = &self.observations;
        positive(o.height_scale, "observations.height_scale")?;
        for (v, key) in [
            (o.noise_height, "observations.noise_height"),
            (o.noise_lin_vel, "observations.noise_lin_vel"),
            (o.noise_ang_vel, "observations.noise_ang_vel"),
            (o.noise_gravity, "observations.noise_gravity"),
            (o.noise_q, "observations.noise_q"),
            (o.noise_qd, "observations.noise_qd"),
            (o.noise_contact, "observations.noise_contact"),
        ] {
            non_negative(v, key)?;
        }
        rule(
            !o.layout.is_empty(),
            "observations.layout",
            "needs at least one block",
        )?;
        for (block, v) in &o.scale {
            let name = toml::Value::try_from(block).map_or(String::new(), |v| v.to_string());
            finite(
                *v,
                &format!("observations.scale.{}", name.trim_matches('"')),
            )?;
        }
        for v in o.commands_scale {
            finite(v, "observations.commands_scale")?;
        }
        positive(o.clip, "observations.clip")?;
        positive(o.phase_frequency, "observations.phase_frequency")?;
        Ok(())
    }

    fn validate_reset(&self) -> Result<(), EnvError> {
        let r = &self.reset;
        positive(r.episode_s, "reset.episode_s")?;
        rule(
            r.episode_s >= self.control_dt(),
            "reset.episode_s",
            "must last at least one control step",
        )?;
        finite(r.height, "reset.height")?;
        f32_in("reset.max_rpy", r.max_rpy, Interval::closed(0.0, PI))?;
        non_negative(r.max_lin_vel, "reset.max_lin_vel")?;
        non_negative(r.max_ang_vel, "reset.max_ang_vel")?;
        non_negative(r.max_joint_vel, "reset.max_joint_vel")?;
        for (name, v) in &r.joint_positions {
            range(*v, &format!("reset.joint_positions.{name}"))?;
        }
        f32_range("reset.joint_scale", r.joint_scale, Interval::NON_NEGATIVE)?;
        if let Some(mu) = self.randomization.friction {
            f32_range("randomization.friction", mu, Interval::NON_NEGATIVE)?;
        }
        if let Some(mass) = self.randomization.added_mass {
            range(mass, "randomization.added_mass")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_round_trip_through_toml() {
        let config = EnvConfig::default();
        config.validate().unwrap();
        let text = toml::to_string(&config).unwrap();
        assert_eq!(EnvConfig::from_toml_str(&text).unwrap(), config);
        assert_eq!(config.episode_steps(), 500);
    }
}
