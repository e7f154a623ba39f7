//! pbrsc's own physics engine (`sim.engine = "articulated"`): reduced
//! coordinates for tree robots with one-DoF joints standing on flat ground,
//! which is what this project simulates.
//!
//! One step of one robot, one entry function per stage ([`step_robot`]):
//! 1. `dynamics::kinematics`: body poses, joint motion subspaces, body
//!    velocities, all in the step frame (world axes, base origin);
//! 2. `dynamics::mass_matrix` (composite rigid bodies, armature on the
//!    diagonal) and `dynamics::bias_forces` (recursive Newton-Euler);
//! 3. `dynamics::factor`: the tree-sparse `L^T D L` factorisation;
//! 4. free velocities `v + dt M^-1 (tau - C)`;
//! 5. `contact::build_rows`: contact rows for points in or near the ground,
//!    joint-limit rows near a limit, their Delassus matrix `J M^-1 J^T`;
//! 6. `solver::solve`: projected Gauss-Seidel with Coulomb friction, warm
//!    started from the last step's impulses of the same candidates;
//! 7. `v += M^-1 J^T lambda`, then semi-implicit Euler: positions from the
//!    new velocities, the base orientation on the quaternion manifold.
//!
//! Invariants:
//! - **Joints are exact.** The state is the base pose and joint
//!   coordinates; bodies are computed from them, so no joint ever opens.
//! - **f64 throughout**: the state and every stage; the API converts at
//!   its edge (the rest of pbrsc is f32).
//! - **No allocation per step**: buffers are sized from the model once.
//! - **The state is the configuration, velocities and last impulses**
//!   (the warm start and the reported contact forces); it is all
//!   serialised, so a saved world resumes bit for bit.
//! - **Robots never interact**; each is stepped alone, in index order.

mod contact;
mod dynamics;
mod model;
mod solver;
mod spatial;
#[cfg(test)]
mod tests;

use nalgebra::{Isometry3, Rotation3, UnitQuaternion};
use rapier3d::prelude::{Pose, Rotation, Vector};
use serde::{Deserialize, Serialize};

use super::{BaseState, BodyVelocity, PdGains, Physics, RobotState, SimSettings};
use crate::env::urdf::RobotModel;
use contact::{Constraint, Rows};
use dynamics::{Configuration, Workspace};
use model::{BASE_DOFS, Model};
use spatial::V3;

/// A robot's state: configuration, velocity and the last step's impulses.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Robot {
    config: Configuration,
    /// Per contact candidate: (normal, x, y) impulse of the last step, 0
    /// where it had no row.
    impulses: Vec<[f64; 3]>,
    /// Per joint: the lower and upper limit impulses of the last step.
    limit_impulses: Vec<[f64; 2]>,
}

/// The step's constants.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Constants {
    dt: f64,
    gravity: f64,
    friction: f64,
    iterations: usize,
}

/// Buffers of a step, rebuilt after a restore.
#[derive(Clone, Debug)]
struct Scratch {
    ws: Workspace,
    rows: Rows,
    /// Per joint: the torque applied.
    tau: Vec<f64>,
    /// Per DoF: free acceleration, free velocity, impulse velocity change.
    acceleration: Vec<f64>,
    v_free: Vec<f64>,
    dv: Vec<f64>,
}

impl Scratch {
    fn new(model: &Model) -> Scratch {
        Scratch {
            ws: Workspace::new(model),
            rows: Rows::new(model),
            tau: vec![0.0; model.n_joints()],
            acceleration: vec![0.0; model.n_dofs],
            v_free: vec![0.0; model.n_dofs],
            dv: vec![0.0; model.n_dofs],
        }
    }
}

/// Several robots, each simulated alone.
#[derive(Serialize, Deserialize)]
pub(crate) struct ArticulatedWorld {
    model: Model,
    constants: Constants,
    robots: Vec<Robot>,
    #[serde(skip)]
    scratch: Option<Box<Scratch>>,
}

fn v3(v: Vector) -> V3 {
    V3::new(v.x as f64, v.y as f64, v.z as f64)
}

fn vector(v: &V3) -> Vector {
    Vector::new(v.x as f32, v.y as f32, v.z as f32)
}

fn rotation(q: &UnitQuaternion<f64>) -> Rotation {
    let q = q.quaternion();
    Rotation::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize()
}

fn quaternion(r: Rotation) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        r.w as f64, r.x as f64, r.y as f64, r.z as f64,
    ))
}

impl ArticulatedWorld {
    pub(crate) fn new(
        model: &RobotModel,
        bases: &[Isometry3<f64>],
        settings: &SimSettings,
    ) -> Self {
        let model = Model::new(model);
        let robots = bases
            .iter()
            .map(|base| Robot {
                config: Configuration {
                    position: base.translation.vector,
                    rotation: base.rotation,
                    q: vec![0.0; model.n_joints()],
                    v: vec![0.0; model.n_dofs],
                    fixed: false,
                },
                impulses: vec![[0.0; 3]; model.n_candidates],
                limit_impulses: vec![[0.0; 2]; model.n_joints()],
            })
            .collect();
        ArticulatedWorld {
            constants: Constants {
                dt: settings.dt,
                gravity: settings.gravity,
                friction: settings.friction,
                iterations: settings.contact_iterations,
            },
            model,
            robots,
            scratch: None,
        }
    }

    /// Body poses and velocities of one robot, in a fresh workspace.
    fn frames(&self, robot: usize) -> Workspace {
        let mut ws = Workspace::new(&self.model);
        dynamics::kinematics(&self.model, &self.robots[robot].config, &mut ws);
        ws
    }

    /// Base origin velocity from a centre-of-mass velocity.
    fn origin_velocity(&self, config: &Configuration, linvel: Vector, angvel: Vector) -> V3 {
        let lever = config.rotation * self.model.bodies[0].com;
        v3(linvel) - v3(angvel).cross(&lever)
    }
}

/// One physics step of one robot under joint torques `tau`.
fn step_robot(model: &Model, c: &Constants, robot: &mut Robot, tau: &[f64], s: &mut Scratch) {
    let config = &mut robot.config;
    let fixed = config.fixed;
    let n = model.n_dofs;
    let first = if fixed { BASE_DOFS } else { 0 };
    dynamics::kinematics(model, config, &mut s.ws);
    dynamics::inertias(model, &mut s.ws);
    dynamics::mass_matrix(model, fixed, &mut s.ws);
    dynamics::bias_forces(model, config, c.gravity, &mut s.ws);
    dynamics::factor(model, fixed, &mut s.ws.mass);
    free_velocity(model, c, config, tau, s);
    contact::build_rows(model, config, &s.ws, &s.v_free, c.dt, &mut s.rows);
    warm_start(robot, &mut s.rows);
    solver::solve(&mut s.rows, c.friction, c.iterations);
    keep_impulses(robot, &s.rows);
    // v = v_free + M^-1 J^T lambda = v_free + L^-1 D^-1 (W lambda).
    let rows = &s.rows;
    s.dv.fill(0.0);
    for i in 0..rows.n_rows {
        let lambda = rows.impulse[i];
        if lambda != 0.0 {
            let w = &rows.w[i * n..(i + 1) * n];
            for &k in model.support(rows.body[i], fixed) {
                s.dv[k] += w[k] * lambda;
            }
        }
    }
    for k in first..n {
        s.dv[k] *= rows.inverse_d[k];
    }
    dynamics::solve_l(model, fixed, &s.ws.mass, &mut s.dv);
    let config = &mut robot.config;
    for k in first..n {
        config.v[k] = s.v_free[k] + s.dv[k];
    }
    integrate(model, c.dt, config);
}

/// `v_free = v + dt M^-1 (tau - damping qd - C)`, base DoFs unforced.
fn free_velocity(
    model: &Model,
    c: &Constants,
    config: &Configuration,
    tau: &[f64],
    s: &mut Scratch,
) {
    let fixed = config.fixed;
    let a = &mut s.acceleration;
    for (a, bias) in a.iter_mut().zip(&s.ws.bias) {
        *a = -bias;
    }
    for (j, joint) in model.joints.iter().enumerate() {
        a[joint.dof] += tau[j] - joint.damping * config.v[joint.dof];
    }
    if fixed {
        a[..BASE_DOFS].fill(0.0);
    }
    dynamics::solve(model, fixed, &s.ws.mass, a);
    for ((free, v), a) in s.v_free.iter_mut().zip(&config.v).zip(a.iter()) {
        *free = v + c.dt * a;
    }
}

/// Loads each constraint's impulse of the last step as its starting guess.
fn warm_start(robot: &Robot, rows: &mut Rows) {
    for constraint in &rows.constraints {
        match *constraint {
            Constraint::Contact { candidate, row } => {
                rows.impulse[row..row + 3].copy_from_slice(&robot.impulses[candidate]);
            }
            Constraint::Limit { joint, row, lower } => {
                rows.impulse[row] = robot.limit_impulses[joint][usize::from(!lower)];
            }
        }
    }
}

/// Keeps this step's impulses (zero for constraints without a row).
fn keep_impulses(robot: &mut Robot, rows: &Rows) {
    robot.impulses.fill([0.0; 3]);
    robot.limit_impulses.fill([0.0; 2]);
    for constraint in &rows.constraints {
        match *constraint {
            Constraint::Contact { candidate, row } => {
                let impulse = &rows.impulse[row..row + 3];
                robot.impulses[candidate] = [impulse[0], impulse[1], impulse[2]];
            }
            Constraint::Limit { joint, row, lower } => {
                robot.limit_impulses[joint][usize::from(!lower)] = rows.impulse[row];
            }
        }
    }
}

/// Semi-implicit Euler: positions move with the new velocities; the base
/// turns by `exp(w dt)` on the left (world-frame angular velocity).
fn integrate(model: &Model, dt: f64, config: &mut Configuration) {
    for (j, joint) in model.joints.iter().enumerate() {
        config.q[j] += dt * config.v[joint.dof];
    }
    if !config.fixed {
        let v = &config.v;
        let w = V3::new(v[0], v[1], v[2]);
        config.position += V3::new(v[3], v[4], v[5]) * dt;
        let turn = UnitQuaternion::from_scaled_axis(w * dt);
        config.rotation = UnitQuaternion::new_normalize((turn * config.rotation).into_inner());
    }
}

impl Physics for ArticulatedWorld {
    fn n_robots(&self) -> usize {
        self.robots.len()
    }

    fn n_joints(&self) -> usize {
        self.model.n_joints()
    }

    fn dt(&self) -> f32 {
        self.constants.dt as f32
    }

    fn joint_state(&self, robot: usize, q: &mut [f32], qd: &mut [f32]) {
        let config = &self.robots[robot].config;
        for (j, joint) in self.model.joints.iter().enumerate() {
            q[j] = config.q[j] as f32;
            qd[j] = config.v[joint.dof] as f32;
        }
    }

    fn base_state(&self, robot: usize) -> BaseState {
        let config = &self.robots[robot].config;
        let v = &config.v;
        let (w, vo) = if config.fixed {
            (V3::zeros(), V3::zeros())
        } else {
            (V3::new(v[0], v[1], v[2]), V3::new(v[3], v[4], v[5]))
        };
        let lever = config.rotation * self.model.bodies[0].com;
        BaseState {
            position: vector(&config.position),
            rotation: rotation(&config.rotation),
            linvel: vector(&(vo + w.cross(&lever))),
            angvel: vector(&w),
        }
    }

    fn largest_joint_gap(&self, _robot: usize) -> f32 {
        0.0
    }

    fn body_poses(&self, robot: usize, out: &mut Vec<Pose>) {
        let ws = self.frames(robot);
        let origin = self.robots[robot].config.position;
        out.clear();
        out.extend(ws.rotation.iter().zip(&ws.position).map(|(r, p)| {
            // A product of rotations, orthonormal to rounding: the closed
            // form is exact for it (`from_matrix` would re-orthonormalise it
            // by iteration from the identity, once the readout's largest cost).
            let r = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*r));
            Pose::from_parts(vector(&(origin + p)), rotation(&r))
        }));
    }

    fn body_velocities(&self, robot: usize, out: &mut Vec<BodyVelocity>) {
        let ws = self.frames(robot);
        out.clear();
        out.extend(
            ws.velocity
                .iter()
                .zip(&ws.position)
                .map(|(v, p)| BodyVelocity {
                    linear: vector(&v.point_velocity(p)),
                    angular: vector(&v.angular),
                }),
        );
    }

    fn set_state(&mut self, robot: usize, state: &RobotState) {
        let mut config = self.robots[robot].config.clone();
        config.position = v3(state.base.position);
        config.rotation = quaternion(state.base.rotation);
        config.v.fill(0.0);
        if !config.fixed {
            let origin = self.origin_velocity(&config, state.base.linvel, state.base.angvel);
            let w = v3(state.base.angvel);
            config.v[..3].copy_from_slice(w.as_slice());
            config.v[3..6].copy_from_slice(origin.as_slice());
        }
        for (j, joint) in self.model.joints.iter().enumerate() {
            config.q[j] = state.q[j] as f64;
            config.v[joint.dof] = state.qd[j] as f64;
        }
        let r = &mut self.robots[robot];
        r.config = config;
        r.impulses.fill([0.0; 3]);
        r.limit_impulses.fill([0.0; 2]);
    }

    fn set_base_velocity(&mut self, robot: usize, linvel: Vector, angvel: Vector) {
        if self.robots[robot].config.fixed {
            return;
        }
        let origin = self.origin_velocity(&self.robots[robot].config, linvel, angvel);
        let v = &mut self.robots[robot].config.v;
        v[..3].copy_from_slice(v3(angvel).as_slice());
        v[3..6].copy_from_slice(origin.as_slice());
    }

    fn set_base_fixed(&mut self, robot: usize, fixed: bool) {
        let config = &mut self.robots[robot].config;
        config.fixed = fixed;
        config.v[..BASE_DOFS].fill(0.0);
    }

    fn step_pd(&mut self, targets: &[f32], gains: &PdGains, torques: &mut [f32]) {
        let model = &self.model;
        let scratch = self
            .scratch
            .get_or_insert_with(|| Box::new(Scratch::new(model)));
        let n_joints = model.n_joints();
        let mut tau = std::mem::take(&mut scratch.tau);
        tau.resize(n_joints, 0.0);
        for (r, robot) in self.robots.iter_mut().enumerate() {
            let row = r * n_joints..(r + 1) * n_joints;
            let config = &robot.config;
            for (j, joint) in model.joints.iter().enumerate() {
                let (q, qd) = (config.q[j] as f32, config.v[joint.dof] as f32);
                let applied = gains.torque(j, targets[row.start + j], q, qd);
                torques[row.start + j] = applied;
                tau[j] = applied as f64;
            }
            step_robot(model, &self.constants, robot, &tau, scratch);
        }
        scratch.tau = tau;
    }

    fn contact_forces(&self, robot: usize, out: &mut [Vector]) {
        out.fill(Vector::ZERO);
        let inv_dt = 1.0 / self.constants.dt;
        let impulses = &self.robots[robot].impulses;
        for (candidate, impulse) in impulses.iter().enumerate() {
            if impulse[0] != 0.0 {
                let [n, x, y] = impulse.map(|i| (i * inv_dt) as f32);
                out[self.model.candidate_body[candidate]] += Vector::new(x, y, n);
            }
        }
    }
}
