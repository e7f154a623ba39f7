//! Featherstone's algorithms on the robot's tree, in the step frame (world
//! axes, origin at the base origin): forward kinematics with motion
//! subspaces and body velocities, the joint-space mass matrix by the
//! composite-rigid-body algorithm (armature on the diagonal), bias forces by
//! recursive Newton-Euler, and the tree-sparse `L^T D L` factorisation with
//! its solves.
//!
//! The mass matrix is stored dense (`n_dofs x n_dofs`, row-major) but only
//! entries `(k, i)` with `i` an ancestor of `k` (or `k` itself) are written
//! or read: the factorisation keeps that sparsity (Featherstone, RBDA 6.5).
//! With a fixed base the base DoFs are left out of every loop.

use super::model::{BASE_DOFS, Model, joint_motion};
use super::spatial::{Force, Inertia, M3, Motion, V3};
use crate::env::urdf::JointKind;

/// A robot's configuration and velocity, as the engine integrates them.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub(super) struct Configuration {
    /// Base origin (world).
    pub position: V3,
    /// Base orientation.
    pub rotation: nalgebra::UnitQuaternion<f64>,
    /// Joint positions, in model joint order.
    pub q: Vec<f64>,
    /// Generalised velocity per DoF: base angular and origin velocity
    /// (world), then each body's joint velocity.
    pub v: Vec<f64>,
    /// The base is held still (its DoFs dropped).
    pub fixed: bool,
}

/// Everything one step computes for one robot; reused, never reallocated.
#[derive(Clone, Debug, Default)]
pub(super) struct Workspace {
    /// Per body: world rotation, origin relative to the base origin,
    /// velocity, inertia; composite inertias, bias accelerations and forces.
    pub rotation: Vec<M3>,
    pub position: Vec<V3>,
    pub velocity: Vec<Motion>,
    pub inertia: Vec<Inertia>,
    composite: Vec<Inertia>,
    acceleration: Vec<Motion>,
    force: Vec<Force>,
    /// Per DoF: motion subspace, bias force.
    pub subspace: Vec<Motion>,
    pub bias: Vec<f64>,
    /// The mass matrix, factorised in place by [`factor`].
    pub mass: Vec<f64>,
}

impl Workspace {
    pub fn new(model: &Model) -> Workspace {
        let (nb, nd) = (model.bodies.len(), model.n_dofs);
        let mut subspace = vec![Motion::ZERO; nd];
        for (k, s) in subspace.iter_mut().enumerate().take(BASE_DOFS) {
            // The base's DoFs are the unit motions: S = identity.
            if k < 3 {
                s.angular[k] = 1.0;
            } else {
                s.linear[k - 3] = 1.0;
            }
        }
        Workspace {
            rotation: vec![M3::identity(); nb],
            position: vec![V3::zeros(); nb],
            velocity: vec![Motion::ZERO; nb],
            inertia: vec![Inertia::default(); nb],
            composite: vec![Inertia::default(); nb],
            acceleration: vec![Motion::ZERO; nb],
            force: vec![Force::default(); nb],
            subspace,
            bias: vec![0.0; nd],
            mass: vec![0.0; nd * nd],
        }
    }
}

/// Body poses, joint motion subspaces and body velocities of `config`.
pub(super) fn kinematics(model: &Model, config: &Configuration, ws: &mut Workspace) {
    ws.rotation[0] = *config.rotation.to_rotation_matrix().matrix();
    ws.position[0] = V3::zeros();
    ws.velocity[0] = if config.fixed {
        Motion::ZERO
    } else {
        let v = &config.v;
        Motion {
            angular: V3::new(v[0], v[1], v[2]),
            linear: V3::new(v[3], v[4], v[5]),
        }
    };
    // Bodies in index order: every parent before its children.
    for (c, body) in model.bodies.iter().enumerate().skip(1) {
        let j = body.joint;
        let joint = &model.joints[j];
        let (p, k) = (joint.parent, joint.dof);
        let frame = ws.rotation[p] * joint.origin_rotation;
        let (turn, slide) = joint_motion(joint, config.q[j]);
        let rotation = frame * turn;
        let position = ws.position[p] + ws.rotation[p] * joint.origin_translation + frame * slide;
        let axis = frame * joint.axis;
        let s = match joint.kind {
            JointKind::Revolute => Motion {
                angular: axis,
                linear: position.cross(&axis),
            },
            JointKind::Prismatic => Motion {
                angular: V3::zeros(),
                linear: axis,
            },
        };
        ws.rotation[c] = rotation;
        ws.position[c] = position;
        ws.subspace[k] = s;
        ws.velocity[c] = ws.velocity[p].add(&s.scaled(config.v[k]));
    }
}

/// Spatial inertias of every body at its current pose.
pub(super) fn inertias(model: &Model, ws: &mut Workspace) {
    for (b, body) in model.bodies.iter().enumerate() {
        let r = &ws.rotation[b];
        let com = ws.position[b] + r * body.com;
        ws.inertia[b] = Inertia::new(body.mass, &com, &(r * body.inertia * r.transpose()));
    }
}

/// The joint-space mass matrix (lower triangle along the tree), armature included.
pub(super) fn mass_matrix(model: &Model, fixed: bool, ws: &mut Workspace) {
    let n = model.n_dofs;
    ws.composite.copy_from_slice(&ws.inertia);
    for b in (1..model.bodies.len()).rev() {
        let child = ws.composite[b];
        ws.composite[model.bodies[b].parent].add_assign(&child);
    }
    for (b, body) in model.bodies.iter().enumerate().skip(1) {
        let k = model.body_dof[b];
        let f = ws.composite[b].apply(&ws.subspace[k]);
        ws.mass[k * n + k] = ws.subspace[k].dot(&f) + model.joints[body.joint].armature;
        for &i in model.ancestors(k, fixed) {
            ws.mass[k * n + i] = ws.subspace[i].dot(&f);
        }
    }
    if !fixed {
        // The base block: the whole robot's inertia about the base origin.
        for k in 0..BASE_DOFS {
            let f = ws.composite[0].apply(&ws.subspace[k]);
            for i in 0..=k {
                ws.mass[k * n + i] = ws.subspace[i].dot(&f);
            }
        }
    }
}

/// Bias forces `C(q, v)` (gravity, Coriolis, centrifugal) into `ws.bias`:
/// inverse dynamics with zero accelerations.
pub(super) fn bias_forces(model: &Model, config: &Configuration, gravity: f64, ws: &mut Workspace) {
    inverse_dynamics(model, config, None, gravity, ws);
}

/// Recursive Newton-Euler: the generalised forces `M(q) a + C(q, v)`
/// (armature excluded) that produce accelerations `a` (zero when `None`),
/// into `ws.bias`. Gravity acts as an upward acceleration of the base.
pub(super) fn inverse_dynamics(
    model: &Model,
    config: &Configuration,
    accelerations: Option<&[f64]>,
    gravity: f64,
    ws: &mut Workspace,
) {
    let qdd = |k: usize| accelerations.map_or(0.0, |a| a[k]);
    let up = V3::new(0.0, 0.0, gravity);
    // The base DoFs are the origin's classical acceleration; its spatial
    // acceleration about the fixed step frame adds -w x v_o.
    let v0 = ws.velocity[0];
    let mut a0 = Motion {
        angular: V3::zeros(),
        linear: up - v0.angular.cross(&v0.linear),
    };
    if !config.fixed {
        a0.angular += V3::new(qdd(0), qdd(1), qdd(2));
        a0.linear += V3::new(qdd(3), qdd(4), qdd(5));
    }
    ws.acceleration[0] = a0;
    for (b, body) in model.bodies.iter().enumerate() {
        if b > 0 {
            let k = model.body_dof[b];
            let joint_velocity = ws.subspace[k].scaled(config.v[k]);
            let coriolis = ws.velocity[b].cross_motion(&joint_velocity);
            let driven = ws.subspace[k].scaled(qdd(k));
            ws.acceleration[b] = ws.acceleration[body.parent].add(&coriolis).add(&driven);
        }
        let v = &ws.velocity[b];
        let inertia = &ws.inertia[b];
        let mut f = inertia.apply(&ws.acceleration[b]);
        f.add_assign(&v.cross_force(&inertia.apply(v)));
        ws.force[b] = f;
    }
    for b in (1..model.bodies.len()).rev() {
        let k = model.body_dof[b];
        let f = ws.force[b];
        ws.bias[k] = ws.subspace[k].dot(&f);
        ws.force[model.bodies[b].parent].add_assign(&f);
    }
    let root = ws.force[0];
    for k in 0..3 {
        ws.bias[k] = root.moment[k];
        ws.bias[3 + k] = root.force[k];
    }
}

/// Factorises the mass matrix in place as `L^T D L` (L unit lower
/// triangular along the tree): `D` on the diagonal, `L` below it. The
/// ancestors of an ancestor `i` of `k` are the rest of `k`'s list after `i`.
pub(super) fn factor(model: &Model, fixed: bool, m: &mut [f64]) {
    let n = model.n_dofs;
    let first = if fixed { BASE_DOFS } else { 0 };
    for k in (first..n).rev() {
        let dk = m[k * n + k];
        let list = model.ancestors(k, fixed);
        for (p, &i) in list.iter().enumerate() {
            let a = m[k * n + i] / dk;
            for &j in &list[p..] {
                m[i * n + j] -= a * m[k * n + j];
            }
            m[k * n + i] = a;
        }
    }
}

/// `x <- L^-T x` over the DoFs `dofs` (ascending, closed under parents;
/// `x` zero elsewhere).
#[inline]
pub(super) fn solve_lt(model: &Model, fixed: bool, m: &[f64], dofs: &[usize], x: &mut [f64]) {
    let n = model.n_dofs;
    for &k in dofs.iter().rev() {
        let xk = x[k];
        if xk == 0.0 {
            continue;
        }
        for &i in model.ancestors(k, fixed) {
            x[i] -= m[k * n + i] * xk;
        }
    }
}

/// `x <- L^-1 x` over the DoFs in use.
#[inline]
pub(super) fn solve_l(model: &Model, fixed: bool, m: &[f64], x: &mut [f64]) {
    let n = model.n_dofs;
    let first = if fixed { BASE_DOFS } else { 0 };
    for k in first..n {
        let mut xk = x[k];
        for &i in model.ancestors(k, fixed) {
            xk -= m[k * n + i] * x[i];
        }
        x[k] = xk;
    }
}

/// `x <- M^-1 x` with the factorised mass matrix.
pub(super) fn solve(model: &Model, fixed: bool, m: &[f64], x: &mut [f64]) {
    let n = model.n_dofs;
    let first = if fixed { BASE_DOFS } else { 0 };
    for k in (first..n).rev() {
        let xk = x[k];
        for &i in model.ancestors(k, fixed) {
            x[i] -= m[k * n + i] * xk;
        }
    }
    for k in first..n {
        x[k] /= m[k * n + k];
    }
    solve_l(model, fixed, m, x);
}
