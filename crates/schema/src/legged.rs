//! The signal schema of any legged robot, built from its parts: the signals
//! every robot has (base, joints, bodies, feet, commands, the clock, the
//! episode), laid out by the joints, bodies and feet its robot file names.
//!
//! A robot's names are only known at run time, while a schema names things
//! with `&'static str` (the checker and the IR keep them): [`intern`] keeps
//! one copy of each distinct name for the life of the process, so loading
//! the same robot again (a language server re-checking a spec) costs nothing.

use std::collections::HashSet;
use std::sync::{Mutex, OnceLock};

use super::{Layout, PartName, Schema, SignalDef, SignalKind};

/// `text` as a `&'static str`: the one copy this process keeps of it.
pub fn intern(text: &str) -> &'static str {
    static NAMES: OnceLock<Mutex<HashSet<&'static str>>> = OnceLock::new();
    let mut names = NAMES
        .get_or_init(Default::default)
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    if let Some(&known) = names.get(text) {
        return known;
    }
    let leaked: &'static str = Box::leak(text.to_string().into_boxed_str());
    names.insert(leaked);
    leaked
}

/// A robot as its schema sees it.
#[derive(Clone, Debug)]
pub struct RobotParts {
    /// The name a spec's `env` line gives (a built-in name or the robot file's).
    pub env: &'static str,
    /// Actuated joints, in the policy's order.
    pub joints: Vec<PartName>,
    /// Bodies (links welded by fixed joints are one body), in model order.
    pub bodies: Vec<PartName>,
    /// The feet, as indices into `bodies`.
    pub feet: Vec<u16>,
    /// A foot is in contact above this vertical force (N).
    pub foot_contact_force: f64,
    /// The gait clock's frequency (Hz).
    pub phase_frequency: f64,
}

/// A number as the meaning of a signal writes it: `1`, `0.5`.
fn figure(value: f64) -> String {
    format!("{value}")
}

impl RobotParts {
    /// How `contact`'s components are named: each foot's group (`L`, `FL`)
    /// when every foot has a group of its own, else the feet's body names.
    fn foot_labels(&self) -> Vec<&'static str> {
        let groups: Vec<Option<&'static str>> = self
            .feet
            .iter()
            .map(|&b| self.bodies[b as usize].group)
            .collect();
        let distinct: HashSet<_> = groups.iter().flatten().collect();
        if groups.iter().all(Option::is_some) && distinct.len() == groups.len() {
            groups.into_iter().flatten().collect()
        } else {
            self.feet
                .iter()
                .map(|&b| self.bodies[b as usize].full)
                .collect()
        }
    }
}

fn signal(
    name: &'static str,
    aliases: &'static [&'static str],
    layout: Layout,
    unit: &'static str,
    kind: SignalKind,
    meaning: &'static str,
) -> SignalDef {
    SignalDef {
        name,
        aliases,
        layout,
        unit,
        meaning,
        kind,
    }
}

/// The schema of the robot `parts` describes. The order of this table is the
/// order of columns in a [`super::SignalBatch`] and in trajectory CSVs.
pub fn legged(parts: &RobotParts) -> Schema {
    use Layout::{Joints, Scalar};
    use SignalKind::{Action, Constant, Episode, State, Task};
    let axes = || Layout::Named(vec!["x", "y", "z"]);
    let every_body = || Layout::Bodies {
        bodies: (0..parts.bodies.len() as u16).collect(),
        axes: vec!["x", "y", "z"],
    };
    let feet = || Layout::Bodies {
        bodies: parts.feet.clone(),
        axes: vec!["x", "y", "z"],
    };
    let contact = intern(&format!(
        "1 when the foot's vertical contact force is above {} N, else 0",
        figure(parts.foot_contact_force)
    ));
    let phase = intern(&format!(
        "gait clock in [0, 1), {} Hz, randomized at reset",
        figure(parts.phase_frequency)
    ));
    #[rustfmt::skip]
    let signals = vec![
        signal("z", &[], Scalar, "m", State, "base height above the ground"),
        signal("v", &[], axes(), "m/s", State, "base linear velocity in the base frame"),
        signal("omega", &["ω"], axes(), "rad/s", State, "base angular velocity in the base frame"),
        signal("g", &[], axes(), "1", State, "unit gravity direction in the base frame (projected gravity)"),
        signal("v_world", &[], axes(), "m/s", State, "base linear velocity in the world frame"),
        signal("omega_world", &["ω_world"], axes(), "rad/s", State, "base angular velocity in the world frame"),
        signal("v_yaw", &[], axes(), "m/s", State, "base linear velocity in the yaw-aligned frame (the world frame turned by the heading)"),
        signal("omega_yaw", &["ω_yaw"], axes(), "rad/s", State, "base angular velocity in the yaw-aligned frame"),
        signal("heading", &[], Scalar, "rad", State, "base yaw in the world frame, in (-pi, pi]"),
        signal("cmd", &[], Layout::Named(vec!["x", "y", "yaw"]), "m/s, m/s, rad/s", Task,
            "commanded forward and lateral velocity (base frame) and yaw rate"),
        signal("q", &[], Joints, "rad", State, "joint positions"),
        signal("qd", &["q̇"], Joints, "rad/s", State, "joint velocities"),
        signal("q_lo", &[], Joints, "rad", Constant, "lower joint position limits of the robot model"),
        signal("q_hi", &[], Joints, "rad", Constant, "upper joint position limits of the robot model"),
        signal("q_default", &[], Joints, "rad", Constant, "default joint positions: the pose the actions offset from"),
        signal("qd_max", &["q̇_max"], Joints, "rad/s", Constant, "joint velocity limits of the robot model"),
        signal("tau", &["τ"], Joints, "N m", Action, "joint torques applied on the last physics substep"),
        signal("tau_max", &["τ_max"], Joints, "N m", Constant, "joint effort limits of the robot model"),
        signal("a", &[], Joints, "rad", Action, "the policy's action: joint position offsets from the default pose, after clipping"),
        signal("force", &[], every_body(), "N", State, "contact force on each body from the ground, world frame (the robot's bodies touch nothing else)"),
        signal("foot_pos", &[], feet(), "m", State, "centre of mass of each foot in the world frame; `.z` is its height above the ground"),
        signal("foot_vel", &[], feet(), "m/s", State, "velocity of each foot's centre of mass in the world frame"),
        signal("contact", &[], Layout::Named(parts.foot_labels()), "1", State, contact),
        signal("phase", &[], Scalar, "1", Task, phase),
        signal("dt", &[], Scalar, "s", Constant, "control time step (physics dt times decimation)"),
        signal("failed", &[], Scalar, "1", Episode, "1 when this step ended the episode by a failure (not a time-out), else 0"),
        signal("timeout", &[], Scalar, "1", Episode, "1 when this step ended the episode by reaching its length, else 0"),
        signal("done", &[], Scalar, "1", Episode, "1 when this step ended the episode (failure or time-out), else 0"),
        // Added after the study's signals, so that their columns keep their places.
        signal("quat", &[], Layout::Named(vec!["w", "x", "y", "z"]), "1", State, "base orientation as a unit quaternion (w, x, y, z), world frame"),
        signal("rpy", &[], Layout::Named(vec!["roll", "pitch", "yaw"]), "rad", State,
            "base roll, pitch and yaw (intrinsic z-y-x: yaw, then pitch, then roll), in (-pi, pi]"),
        signal("body_pos", &[], every_body(), "m", State, "each body frame's origin in the world frame; `.z` is its height above the ground"),
        signal("body_vel", &[], every_body(), "m/s", State, "velocity of each body frame's origin in the world frame"),
        signal("body_omega", &["body_ω"], every_body(), "rad/s", State, "angular velocity of each body in the world frame"),
        signal("body_quat", &[], Layout::Bodies { bodies: (0..parts.bodies.len() as u16).collect(), axes: vec!["w", "x", "y", "z"] },
            "1", State, "each body's orientation as a unit quaternion (w, x, y, z), world frame"),
        signal("body_pos_yaw", &[], every_body(), "m", State,
            "each body frame's origin relative to the base's, in the yaw-aligned frame (forward, left, up)"),
        signal("episode_step", &[], Scalar, "1", Task, "control steps since the episode began (1 on its first evaluated step)"),
        signal("episode_time", &[], Scalar, "s", Task, "time since the episode began: episode_step times dt"),
    ];
    Schema {
        env: parts.env,
        signals,
        joints: parts.joints.clone(),
        bodies: parts.bodies.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_name_is_interned_once() {
        let a = intern(&String::from("FL_calf_joint"));
        let b = intern("FL_calf_joint");
        assert!(std::ptr::eq(a, b));
        assert_eq!(a, "FL_calf_joint");
    }
}
