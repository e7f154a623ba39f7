//! Physics settings of a rapier world: time step, solver, contacts.

use serde::{Deserialize, Serialize};

/// How the physics is integrated. The defaults are the study's physics
/// (1 kHz) with the solver settings this project uses for training; see
/// ARCHITECTURE.md ("Environment") for what each knob costs and changes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimSettings {
    /// Physics time step (s).
    pub dt: f64,
    /// Gravity along -z (m/s^2).
    pub gravity: f64,
    /// rapier solver iterations per physics step. Each one is a substep of
    /// `dt / solver_iterations` with its own integration, so this is the
    /// main cost knob.
    pub solver_iterations: usize,
    /// Projected Gauss-Seidel passes inside each solver iteration.
    pub pgs_iterations: usize,
    /// Position-correction passes inside each solver iteration.
    pub stabilization_iterations: usize,
    /// Reuse a contact pair's points while it moved less than rapier's
    /// recycle distance, instead of recomputing them every step. Off: it
    /// saves nothing measurable here and leaves contact data stale.
    pub contact_recycling: bool,
    /// Friction coefficient of the ground and of the robot's shapes.
    pub friction: f64,
    /// Robots per rapier world. Robots in one world never touch each other
    /// (collision groups); more per world amortises rapier's per-world
    /// bookkeeping. The partition depends on this number alone, never on the
    /// thread count, so results do not depend on threads.
    pub robots_per_world: usize,
    /// Spacing (m) of the grid on which the robots of one world start.
    pub spacing: f64,
    /// How a robot's joints are simulated; see [`JointModel`].
    pub joints: JointModel,
}

/// How the joints of a robot are simulated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JointModel {
    /// One rapier multibody per robot: reduced coordinates, joints exact,
    /// each joint's rotor inertia as armature on its DoF (PhysX's
    /// articulations, which the study used, work the same way).
    #[default]
    Multibody,
    /// One rapier rigid body per link held together by impulse joints:
    /// maximal coordinates, solved with the contacts, so a joint can open by
    /// up to ~5 mm at one solver iteration. ~3.5x faster. A joint
    /// here carries no rotor inertia: rapier's impulse joints have no
    /// armature, and the two stand-ins measured (the rotor inertia added to
    /// the child body; an implicit velocity motor) were either wrong physics
    /// or as slow as the multibody (ARCHITECTURE.md, "Environment").
    Impulse,
}

impl Default for SimSettings {
    fn default() -> Self {
        SimSettings {
            dt: 0.001,
            gravity: 9.81,
            solver_iterations: 1,
            pgs_iterations: 1,
            stabilization_iterations: 1,
            contact_recycling: false,
            friction: 1.0,
            robots_per_world: 32,
            spacing: 3.0,
            joints: JointModel::default(),
        }
    }
}
