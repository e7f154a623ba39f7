//! pbrsc's own physics engine (`sim.engine = "articulated"`): reduced
//! coordinates for tree robots with one-DoF joints standing on flat ground,
//! which is what this project simulates.
//!
//! One step of four robots ([`step_group`]), one entry function per stage;
//! stages 1-4 and the solve of 7 run for the four at once, one robot per
//! lane of an [`F64x4`], stages 5-6 one robot at a time (their rows depend
//! on its contacts):
//! 1. `dynamics::kinematics`: body poses, joint motion subspaces, body
//!    velocities, all in the step frame (world axes, base origin);
//! 2. `dynamics::mass_matrix` (composite rigid bodies, armature on the
//!    diagonal) and `dynamics::bias_forces` (recursive Newton-Euler);
//! 3. `dynamics::factor`: the tree-sparse `L^T D L` factorisation;
//! 4. free velocities `v + dt M^-1 (tau - C)`;
//! 5. `contact::build_rows`: contact rows for points in or near the ground
//!    (at most [`contact::MAX_PER_SHAPE`] well-spread ones per shape, the
//!    deepest [`contact::MAX_CONTACTS`] in all), joint-limit rows near a
//!    limit, a Coulomb friction row per joint with friction, their
//!    Delassus matrix `J M^-1 J^T`;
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
//! - **Robots never interact, and a lane is its own robot's arithmetic**
//!   (`lanes`): a robot's step is the same bits in any group, so neither
//!   the grouping nor the thread count changes a trajectory.

mod contact;
mod dynamics;
mod model;
mod reference;
mod solver;
mod spatial;
#[cfg(test)]
mod tests;
mod wide;

pub use reference::{Dynamics, GeneralizedState, dynamics_f64};

use crate::math::{Pose, Rotation, Vector};
use nalgebra::{Isometry3, Rotation3, UnitQuaternion};
use serde::{Deserialize, Serialize};

use super::{BaseState, BodyVelocity, PdGains, Physics, RobotState, SimSettings};
use crate::urdf::RobotModel;
use contact::{Constraint, Rows};
use dynamics::{Configuration, Lane, State, Workspace};
use model::{BASE_DOFS, Model};
use num_traits::Zero;
use spatial::{M3, V3};
use wide::{F64x4, LANES, Real};

/// A robot's state: configuration, velocity and the last step's impulses.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Robot {
    config: Configuration,
    /// Per contact candidate: (normal, x, y) impulse of the last step, 0
    /// where it had no row.
    impulses: Vec<[f64; 3]>,
    /// Per joint: the lower and upper limit impulses of the last step.
    limit_impulses: Vec<[f64; 2]>,
    /// This robot's ground friction coefficient, when not the world's
    /// (domain randomisation); states saved before it existed have none.
    #[serde(default)]
    friction: Option<f64>,
    /// Mass (kg) added to the base body at its centre of mass, its
    /// rotational inertia unchanged (domain randomisation, as legged_gym's
    /// `added_mass_range`); states saved before it existed have none.
    #[serde(default)]
    added_mass: f64,
}

/// The step's constants.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Constants {
    dt: f64,
    gravity: f64,
    friction: f64,
    iterations: usize,
}

/// Buffers of a step of four robots (one per lane), rebuilt after a restore.
#[derive(Clone, Debug)]
struct Scratch {
    ws: Workspace<F64x4>,
    /// Per joint: positions and torques, gathered.
    q: Vec<F64x4>,
    tau: Vec<F64x4>,
    /// Per DoF: velocities (gathered), free accelerations, free velocities,
    /// impulse velocity changes.
    v: Vec<F64x4>,
    acceleration: Vec<F64x4>,
    v_free: Vec<F64x4>,
    dv: Vec<F64x4>,
    /// One robot's constraint rows at a time.
    rows: Rows,
    /// Robot indices, free ones first, in the groups they step in.
    order: Vec<usize>,
    /// Per lane: the base body's mass, added mass included.
    base_mass: F64x4,
}

impl Scratch {
    fn new(model: &Model) -> Scratch {
        let (nj, nd) = (model.n_joints(), model.n_dofs);
        let zeros = |n| vec![F64x4::zero(); n];
        Scratch {
            ws: Workspace::new(model),
            q: zeros(nj),
            tau: zeros(nj),
            v: zeros(nd),
            acceleration: zeros(nd),
            v_free: zeros(nd),
            dv: zeros(nd),
            rows: Rows::new(model),
            order: Vec::new(),
            base_mass: F64x4::zero(),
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
                friction: None,
                added_mass: 0.0,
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
        dynamics::kinematics(&self.model, &self.robots[robot].config.state(), &mut ws);
        ws
    }

    /// Base origin velocity from a centre-of-mass velocity.
    fn origin_velocity(&self, config: &Configuration, linvel: Vector, angvel: Vector) -> V3 {
        let lever = config.rotation * self.model.bodies[0].com;
        v3(linvel) - v3(angvel).cross(&lever)
    }
}

/// One physics step of the robots `group` (at most four, all fixed or all
/// free; a lane past the group's end repeats its last robot and is
/// dropped), their torques in `torques`. In 256-bit vectors where the
/// processor has them (the lane code is inlined into this function so that
/// it is compiled for them), else in 128-bit ones.
fn step_group(
    model: &Model,
    c: &Constants,
    robots: &mut [Robot],
    group: &[usize],
    torques: &[f32],
    s: &mut Scratch,
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor has AVX2, checked just above.
        return unsafe { step_group_avx2(model, c, robots, group, torques, s) };
    }
    step_group_inline(model, c, robots, group, torques, s)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn step_group_avx2(
    model: &Model,
    c: &Constants,
    robots: &mut [Robot],
    group: &[usize],
    torques: &[f32],
    s: &mut Scratch,
) {
    step_group_inline(model, c, robots, group, torques, s)
}

#[inline(always)]
fn step_group_inline(
    model: &Model,
    c: &Constants,
    robots: &mut [Robot],
    group: &[usize],
    torques: &[f32],
    s: &mut Scratch,
) {
    let fixed = robots[group[0]].config.fixed;
    let n = model.n_dofs;
    let first = if fixed { BASE_DOFS } else { 0 };
    let rotation = gather(model, robots, group, torques, s);
    let (q, v) = (std::mem::take(&mut s.q), std::mem::take(&mut s.v));
    let state = State {
        rotation,
        q: &q,
        v: &v,
        fixed,
    };
    free_motion(model, c, &state, s);
    (s.q, s.v) = (q, v);
    s.dv.fill(F64x4::zero());
    for (l, &r) in group.iter().enumerate() {
        constrain(model, c, &mut robots[r], l, s);
    }
    // v = v_free + M^-1 J^T lambda = v_free + L^-1 D^-1 (W lambda).
    for k in first..n {
        s.dv[k] = s.dv[k] / s.ws.mass[k * n + k];
    }
    dynamics::solve_l(model, fixed, &s.ws.mass, &mut s.dv);
    for (l, &r) in group.iter().enumerate() {
        let config = &mut robots[r].config;
        for k in first..n {
            config.v[k] = s.v_free[k].0[l] + s.dv[k].0[l];
        }
        integrate(model, c.dt, config);
    }
}

/// The group's joint positions, velocities and torques into the lanes;
/// returns their base rotations.
#[inline(always)]
fn gather(
    model: &Model,
    robots: &[Robot],
    group: &[usize],
    torques: &[f32],
    s: &mut Scratch,
) -> M3<F64x4> {
    let n_joints = model.n_joints();
    let mut rotation = M3::<F64x4>::zeros();
    for l in 0..LANES {
        let r = group[l.min(group.len() - 1)];
        let config = &robots[r].config;
        s.base_mass.0[l] = model.bodies[0].mass + robots[r].added_mass;
        let matrix = config.rotation.to_rotation_matrix();
        for (to, from) in rotation.iter_mut().zip(matrix.matrix().iter()) {
            to.0[l] = *from;
        }
        for j in 0..n_joints {
            s.q[j].0[l] = config.q[j];
            s.tau[j].0[l] = torques[r * n_joints + j] as f64;
        }
        for (to, from) in s.v.iter_mut().zip(&config.v) {
            to.0[l] = *from;
        }
    }
    rotation
}

/// Stages 1-4 of a step, four robots at once: the dynamics up to the free
/// velocities `v + dt M^-1 (tau - damping qd - C)`, base DoFs unforced.
#[inline(always)]
fn free_motion(model: &Model, c: &Constants, state: &State<F64x4>, s: &mut Scratch) {
    let fixed = state.fixed;
    dynamics::kinematics(model, state, &mut s.ws);
    dynamics::inertias(model, s.base_mass, &mut s.ws);
    dynamics::mass_matrix(model, fixed, &mut s.ws);
    dynamics::bias_forces(model, state, c.gravity, &mut s.ws);
    dynamics::factor(model, fixed, &mut s.ws.mass);
    let a = &mut s.acceleration;
    for (a, bias) in a.iter_mut().zip(&s.ws.bias) {
        *a = -*bias;
    }
    for (j, joint) in model.joints.iter().enumerate() {
        let damping = F64x4::splat(joint.damping) * state.v[joint.dof];
        a[joint.dof] += s.tau[j] - damping;
    }
    if fixed {
        a[..BASE_DOFS].fill(F64x4::zero());
    }
    dynamics::solve(model, fixed, &s.ws.mass, a);
    let dt = F64x4::splat(c.dt);
    for ((free, v), a) in s.v_free.iter_mut().zip(state.v).zip(a.iter()) {
        *free = *v + dt * *a;
    }
}

/// Stages 5-6 and the impulses' `W lambda` of lane `l`'s robot, one robot
/// at a time: its rows, their impulses, `dv` of its lane.
fn constrain(model: &Model, c: &Constants, robot: &mut Robot, l: usize, s: &mut Scratch) {
    let fixed = robot.config.fixed;
    let n = model.n_dofs;
    let ws = Lane { ws: &s.ws, l };
    contact::build_rows(model, &robot.config, ws, &s.v_free, c.dt, &mut s.rows);
    warm_start(robot, &mut s.rows);
    solver::solve(
        &mut s.rows,
        robot.friction.unwrap_or(c.friction),
        c.iterations,
    );
    keep_impulses(robot, &s.rows);
    let rows = &s.rows;
    for i in 0..rows.n_rows {
        let lambda = rows.impulse[i];
        if lambda != 0.0 {
            let w = &rows.w[i * n..(i + 1) * n];
            for &k in model.support(rows.body[i], fixed) {
                s.dv[k].0[l] += w[k] * lambda;
            }
        }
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
            // Not kept from step to step: a saved state stays as it was,
            // and one bounded row converges within the sweeps anyway.
            Constraint::Friction { row, .. } => rows.impulse[row] = 0.0,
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
            Constraint::Friction { .. } => {}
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

    fn set_friction(&mut self, robot: usize, friction: f64) -> bool {
        self.robots[robot].friction = Some(friction);
        true
    }

    fn set_added_mass(&mut self, robot: usize, mass: f64) -> bool {
        self.robots[robot].added_mass = mass;
        true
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
        for (r, robot) in self.robots.iter().enumerate() {
            let config = &robot.config;
            for (j, joint) in model.joints.iter().enumerate() {
                let (q, qd) = (config.q[j] as f32, config.v[joint.dof] as f32);
                let at = r * n_joints + j;
                torques[at] = gains.torque(j, targets[at], q, qd);
            }
        }
        // Four robots at a time, free and fixed ones apart: each lane is
        // its own robot's arithmetic, so neither the grouping nor the
        // sharding over threads changes any trajectory.
        let mut order = std::mem::take(&mut scratch.order);
        order.clear();
        let robots = &self.robots;
        order.extend((0..robots.len()).filter(|&r| !robots[r].config.fixed));
        let n_free = order.len();
        order.extend((0..robots.len()).filter(|&r| robots[r].config.fixed));
        let (free, fixed) = order.split_at(n_free);
        for group in free.chunks(LANES).chain(fixed.chunks(LANES)) {
            step_group(
                model,
                &self.constants,
                &mut self.robots,
                group,
                torques,
                scratch,
            );
        }
        scratch.order = order;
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
