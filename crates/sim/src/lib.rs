//! A world of several robots, stepped together: PD torques, physics steps,
//! state in and out, body velocities, contact forces. One API, three engines
//! behind it ([`Engine`]): pbrsc's own articulated-body engine
//! (`articulated/`, the default) and two rapier models (`rapier/`), each
//! reading as itself behind the `Physics` trait; [`RobotWorld`] dispatches
//! in one place.
//!
//! Conventions every engine keeps: world frame, z up, the ground the plane
//! z = 0; a base's linear velocity is that of its centre of mass; a body's
//! velocity ([`BodyVelocity`]) is the linear velocity of its frame's origin
//! and its angular velocity; the PD law is explicit,
//! `clip(Kp (target - q) - Kd qd, +-effort)`, and `torques` report exactly
//! the torque applied.

mod articulated;
mod error;
pub mod math;
pub mod mjcf;
#[cfg(feature = "rapier")]
mod rapier;
mod settings;
pub mod urdf;

pub use articulated::{Dynamics, GeneralizedState, dynamics_f64};
pub use error::SimError;
pub use math::{Pose, Rotation, Vector, to_pose};
use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};
pub use settings::{Engine, RetiredKey, SimSettings};

use crate::urdf::RobotModel;
use articulated::ArticulatedWorld;
#[cfg(feature = "rapier")]
use rapier::{ImpulseWorld, MultibodyWorld};

/// PD gains and limits, one entry per joint.
#[derive(Clone, Debug)]
pub struct PdGains {
    pub kp: Vec<f32>,
    pub kd: Vec<f32>,
    /// Torques are clipped to `[-effort, effort]`.
    pub effort: Vec<f32>,
}

impl PdGains {
    /// The clipped PD torque of joint `j`.
    #[inline]
    pub fn torque(&self, j: usize, target: f32, q: f32, qd: f32) -> f32 {
        let raw = self.kp[j] * (target - q) - self.kd[j] * qd;
        raw.clamp(-self.effort[j], self.effort[j])
    }
}

/// The base's state in the world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BaseState {
    /// Position of the base frame's origin.
    pub position: Vector,
    pub rotation: Rotation,
    /// Velocity of the base's centre of mass.
    pub linvel: Vector,
    pub angvel: Vector,
}

/// A robot's full state: what a reset sets.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotState {
    pub base: BaseState,
    pub q: Vec<f32>,
    pub qd: Vec<f32>,
}

/// A body's velocity in the world frame: the linear velocity of the body
/// frame's origin (the point where the URDF places the link, not its centre
/// of mass) and the body's angular velocity.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BodyVelocity {
    pub linear: Vector,
    pub angular: Vector,
}

/// What every engine does for a world of robots; [`RobotWorld`]'s methods
/// say what each means.
pub(crate) trait Physics {
    fn n_robots(&self) -> usize;
    fn n_joints(&self) -> usize;
    fn dt(&self) -> f32;
    fn joint_state(&self, robot: usize, q: &mut [f32], qd: &mut [f32]);
    fn base_state(&self, robot: usize) -> BaseState;
    fn largest_joint_gap(&self, robot: usize) -> f32;
    fn body_poses(&self, robot: usize, out: &mut Vec<Pose>);
    fn body_velocities(&self, robot: usize, out: &mut Vec<BodyVelocity>);
    fn set_state(&mut self, robot: usize, state: &RobotState);
    fn set_base_velocity(&mut self, robot: usize, linvel: Vector, angvel: Vector);
    fn set_base_fixed(&mut self, robot: usize, fixed: bool);
    /// Sets one robot's ground friction coefficient; `false` when the engine
    /// has no friction of its own per robot.
    fn set_friction(&mut self, _robot: usize, _friction: f64) -> bool {
        false
    }
    /// Sets the mass (kg) added to one robot's base at its centre of mass;
    /// `false` when the engine cannot.
    fn set_added_mass(&mut self, _robot: usize, _mass: f64) -> bool {
        false
    }
    fn step_pd(&mut self, targets: &[f32], gains: &PdGains, torques: &mut [f32]);
    fn contact_forces(&self, robot: usize, out: &mut [Vector]);
}

/// The engines' worlds, one variant each.
#[derive(Serialize, Deserialize)]
enum Worlds {
    Articulated(Box<ArticulatedWorld>),
    #[cfg(feature = "rapier")]
    RapierMultibody(Box<MultibodyWorld>),
    #[cfg(feature = "rapier")]
    RapierImpulse(Box<ImpulseWorld>),
}

/// Several robots in one world, stepped together. Serialisable: a saved
/// world resumes bit for bit.
#[derive(Serialize, Deserialize)]
pub struct RobotWorld {
    worlds: Worlds,
}

impl RobotWorld {
    /// A world with `bases.len()` copies of `model`, bases at `bases`, every
    /// joint at zero. A rapier engine in a build without the `rapier`
    /// feature is [`SimError::EngineUnavailable`]; a robot with joint
    /// friction on a rapier engine is [`SimError::EngineLacks`] (rapier's
    /// joints have none).
    pub fn new(
        model: &RobotModel,
        bases: &[Isometry3<f64>],
        settings: &SimSettings,
    ) -> Result<Self, SimError> {
        let worlds = match settings.engine {
            Engine::Articulated => {
                Worlds::Articulated(Box::new(ArticulatedWorld::new(model, bases, settings)))
            }
            #[cfg(feature = "rapier")]
            Engine::RapierMultibody => {
                rapier::check_model(model, settings.engine)?;
                Worlds::RapierMultibody(Box::new(MultibodyWorld::new(model, bases, settings)))
            }
            #[cfg(feature = "rapier")]
            Engine::RapierImpulse => {
                rapier::check_model(model, settings.engine)?;
                Worlds::RapierImpulse(Box::new(ImpulseWorld::new(model, bases, settings)))
            }
            #[cfg(not(feature = "rapier"))]
            engine => {
                return Err(SimError::EngineUnavailable {
                    engine: engine.name(),
                });
            }
        };
        Ok(RobotWorld { worlds })
    }

    /// The one place that picks the engine.
    fn physics(&self) -> &dyn Physics {
        match &self.worlds {
            Worlds::Articulated(w) => w.as_ref(),
            #[cfg(feature = "rapier")]
            Worlds::RapierMultibody(w) => w.as_ref(),
            #[cfg(feature = "rapier")]
            Worlds::RapierImpulse(w) => w.as_ref(),
        }
    }

    fn physics_mut(&mut self) -> &mut dyn Physics {
        match &mut self.worlds {
            Worlds::Articulated(w) => w.as_mut(),
            #[cfg(feature = "rapier")]
            Worlds::RapierMultibody(w) => w.as_mut(),
            #[cfg(feature = "rapier")]
            Worlds::RapierImpulse(w) => w.as_mut(),
        }
    }

    pub fn n_robots(&self) -> usize {
        self.physics().n_robots()
    }

    /// Actuated joints per robot.
    pub fn n_joints(&self) -> usize {
        self.physics().n_joints()
    }

    /// The physics time step (s).
    pub fn dt(&self) -> f32 {
        self.physics().dt()
    }

    /// Joint positions and velocities of one robot.
    pub fn joint_state(&self, robot: usize, q: &mut [f32], qd: &mut [f32]) {
        self.physics().joint_state(robot, q, qd)
    }

    /// The base's pose and velocity in the world frame.
    pub fn base_state(&self, robot: usize) -> BaseState {
        self.physics().base_state(robot)
    }

    /// The largest opening (m) of any joint of a robot: 0 where joints are
    /// exact (reduced coordinates), what the solver left for impulse joints.
    pub fn largest_joint_gap(&self, robot: usize) -> f32 {
        self.physics().largest_joint_gap(robot)
    }

    /// World poses of every body of one robot, in model order.
    pub fn body_poses(&self, robot: usize, out: &mut Vec<Pose>) {
        self.physics().body_poses(robot, out)
    }

    /// World velocities of every body of one robot, in model order: the
    /// linear velocity of each body frame's origin and the angular velocity.
    pub fn body_velocities(&self, robot: usize, out: &mut Vec<BodyVelocity>) {
        self.physics().body_velocities(robot, out)
    }

    /// Puts a robot in `state`: base pose and velocity, joint positions and
    /// velocities; whatever the engine kept of its contacts is forgotten.
    pub fn set_state(&mut self, robot: usize, state: &RobotState) {
        self.physics_mut().set_state(robot, state)
    }

    /// Sets the base's world velocity (centre of mass, angular), keeping joint
    /// velocities. A fixed base stays still.
    pub fn set_base_velocity(&mut self, robot: usize, linvel: Vector, angvel: Vector) {
        self.physics_mut().set_base_velocity(robot, linvel, angvel)
    }

    /// Makes a robot's base immovable (or free again), e.g. to test joints alone.
    /// Sets robot `robot`'s ground friction coefficient (domain
    /// randomisation); `false` when the engine cannot (rapier's, whose
    /// friction belongs to the colliders).
    pub fn set_friction(&mut self, robot: usize, friction: f64) -> bool {
        self.physics_mut().set_friction(robot, friction)
    }

    /// Adds `mass` kg to robot `robot`'s base at its centre of mass (domain
    /// randomisation), replacing the last added mass; `false` when the
    /// engine cannot (rapier's).
    pub fn set_added_mass(&mut self, robot: usize, mass: f64) -> bool {
        self.physics_mut().set_added_mass(robot, mass)
    }

    pub fn set_base_fixed(&mut self, robot: usize, fixed: bool) {
        self.physics_mut().set_base_fixed(robot, fixed)
    }

    /// One physics step: PD torques towards `targets` (row-major `n_robots x
    /// n_joints`) computed from the current state, clipped, held through the
    /// step. The applied torques are written to `torques` (same layout).
    pub fn step_pd(&mut self, targets: &[f32], gains: &PdGains, torques: &mut [f32]) {
        self.physics_mut().step_pd(targets, gains, torques)
    }

    /// Contact force (N, world frame) on each body of a robot during the last
    /// physics step, written to `out` (one entry per body). The articulated
    /// engine gives normal and friction force; the rapier engines give the
    /// normal force and the friction of the last solver substep.
    pub fn contact_forces(&self, robot: usize, out: &mut [Vector]) {
        self.physics().contact_forces(robot, out)
    }
}
