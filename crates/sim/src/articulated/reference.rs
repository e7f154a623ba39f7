//! The engine's rigid-body dynamics of one robot at one state, in f64, for
//! checks against other dynamics libraries (Pinocchio, in the tests): the
//! mass matrix by the composite-rigid-body algorithm, the bias forces by
//! recursive Newton-Euler, forward dynamics through the tree-sparse
//! factorisation. The step's own functions compute them, on `f64` instead
//! of four lanes; this entry point allocates and is never on the step's path.
//!
//! Coordinates are the engine's, with the joints in model order: the base
//! pose (origin and orientation, world), and velocities `v = (w, v_o, qd)`:
//! the base's angular velocity and its origin's velocity, both in world
//! axes, then one per joint of [`RobotModel::joints`].

use nalgebra::{UnitQuaternion, Vector3};

use super::dynamics::{self, Configuration, Workspace};
use super::model::{BASE_DOFS, Model};
use crate::urdf::RobotModel;

/// A robot's generalised position and velocity (see the module's header).
#[derive(Clone, Debug, PartialEq)]
pub struct GeneralizedState {
    /// The base frame's origin (world).
    pub position: Vector3<f64>,
    pub rotation: UnitQuaternion<f64>,
    /// Joint positions, in model joint order.
    pub q: Vec<f64>,
    /// `6 + n_joints`: base angular velocity and origin velocity (world),
    /// then the joint velocities in model joint order.
    pub v: Vec<f64>,
}

/// The dynamics at one state, in the state's coordinates.
#[derive(Clone, Debug)]
pub struct Dynamics {
    /// `6 + n_joints`.
    pub n: usize,
    /// The mass matrix (`n x n`, row-major, symmetric), armature included.
    pub mass: Vec<f64>,
    /// The bias forces `C(q, v) v + g(q)`: inverse dynamics at zero
    /// acceleration (gravity, Coriolis, centrifugal; no joint damping or
    /// friction).
    pub bias: Vec<f64>,
    model: Model,
    /// The engine's factorised mass matrix, in its DoF order.
    factor: Vec<f64>,
}

impl Dynamics {
    /// Accelerations `M^-1 (tau - bias)` with joint forces `tau` (one per
    /// joint, model order) and the base unforced, solved as the step
    /// solves them.
    pub fn forward(&self, tau: &[f64]) -> Vec<f64> {
        let n = self.n;
        let slot = engine_slots(&self.model);
        let mut x = vec![0.0; n];
        for (i, &k) in slot.iter().enumerate() {
            let force = if i < BASE_DOFS {
                0.0
            } else {
                tau[i - BASE_DOFS]
            };
            x[k] = force - self.bias[i];
        }
        dynamics::solve(&self.model, false, &self.factor, &mut x);
        slot.iter().map(|&k| x[k]).collect()
    }
}

/// Per public coordinate (base, then joints in model order): its DoF in
/// the engine, whose joint DoFs follow body order.
fn engine_slots(model: &Model) -> Vec<usize> {
    (0..BASE_DOFS)
        .chain(model.joints.iter().map(|j| j.dof))
        .collect()
}

/// The mass matrix and bias forces of `robot` at `state` under `gravity`
/// (m/s^2, along -z), free base.
///
/// # Panics
///
/// When `state` has not one position per joint and `6 + n_joints` velocities.
pub fn dynamics_f64(robot: &RobotModel, state: &GeneralizedState, gravity: f64) -> Dynamics {
    let model = Model::new(robot);
    let n = model.n_dofs;
    assert_eq!(state.q.len(), model.n_joints(), "one position per joint");
    assert_eq!(state.v.len(), n, "6 base velocities and one per joint");
    let slot = engine_slots(&model);
    let mut v = vec![0.0; n];
    for (i, &k) in slot.iter().enumerate() {
        v[k] = state.v[i];
    }
    let config = Configuration {
        position: state.position,
        rotation: state.rotation,
        q: state.q.clone(),
        v,
        fixed: false,
    };
    let mut ws = Workspace::new(&model);
    dynamics::kinematics(&model, &config.state(), &mut ws);
    dynamics::inertias(&model, model.bodies[0].mass, &mut ws);
    dynamics::mass_matrix(&model, false, &mut ws);
    dynamics::bias_forces(&model, &config.state(), gravity, &mut ws);
    // The engine writes the lower triangle along the tree; the rest is 0.
    let entry = |i: usize, k: usize| {
        let (a, b) = (slot[i], slot[k]);
        let (hi, lo) = if a >= b { (a, b) } else { (b, a) };
        if hi == lo || model.ancestors(hi, false).contains(&lo) {
            ws.mass[hi * n + lo]
        } else {
            0.0
        }
    };
    let mass = (0..n * n).map(|at| entry(at / n, at % n)).collect();
    let bias = slot.iter().map(|&k| ws.bias[k]).collect();
    let mut factor = ws.mass.clone();
    dynamics::factor(&model, false, &mut factor);
    Dynamics {
        n,
        mass,
        bias,
        model,
        factor,
    }
}
