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
//!
//! Generic over the number type ([`Real`]): `f64` for one robot (the
//! readout of body frames, the tests), [`F64x4`] for four robots stepped at
//! once. Every function is `#[inline(always)]` so that the step compiles
//! all of it for the vector width it picked.

use super::model::{BASE_DOFS, Model};
use super::spatial::{Force, Inertia, M3, Motion, V3, axis_angle, product, times};
use super::wide::{F64x4, Real};
use crate::urdf::JointKind;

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

/// What the dynamics reads of a configuration: the base rotation as a
/// matrix, joint positions and velocities; one robot's or one per lane.
pub(super) struct State<'a, T: Real = f64> {
    pub rotation: M3<T>,
    pub q: &'a [T],
    pub v: &'a [T],
    pub fixed: bool,
}

impl Configuration {
    pub fn state(&self) -> State<'_> {
        State {
            rotation: *self.rotation.to_rotation_matrix().matrix(),
            q: &self.q,
            v: &self.v,
            fixed: self.fixed,
        }
    }
}

/// Everything one step computes for one robot (or one per lane); reused,
/// never reallocated.
#[derive(Clone, Debug, Default)]
pub(super) struct Workspace<T: Real = f64> {
    /// Per body: world rotation, origin relative to the base origin,
    /// velocity, inertia; composite inertias, bias accelerations and forces.
    pub rotation: Vec<M3<T>>,
    pub position: Vec<V3<T>>,
    pub velocity: Vec<Motion<T>>,
    pub inertia: Vec<Inertia<T>>,
    composite: Vec<Inertia<T>>,
    acceleration: Vec<Motion<T>>,
    force: Vec<Force<T>>,
    /// Per DoF: motion subspace, bias force.
    pub subspace: Vec<Motion<T>>,
    pub bias: Vec<T>,
    /// The mass matrix, factorised in place by [`factor`].
    pub mass: Vec<T>,
}

impl<T: Real> Workspace<T> {
    pub fn new(model: &Model) -> Workspace<T> {
        let (nb, nd) = (model.bodies.len(), model.n_dofs);
        let mut subspace = vec![Motion::zero(); nd];
        for (k, s) in subspace.iter_mut().enumerate().take(BASE_DOFS) {
            // The base's DoFs are the unit motions: S = identity.
            if k < 3 {
                s.angular[k] = T::one();
            } else {
                s.linear[k - 3] = T::one();
            }
        }
        Workspace {
            rotation: vec![M3::identity(); nb],
            position: vec![V3::zeros(); nb],
            velocity: vec![Motion::zero(); nb],
            inertia: vec![Inertia::default(); nb],
            composite: vec![Inertia::default(); nb],
            acceleration: vec![Motion::zero(); nb],
            force: vec![Force::default(); nb],
            subspace,
            bias: vec![T::zero(); nd],
            mass: vec![T::zero(); nd * nd],
        }
    }
}

/// One robot of a workspace of four, read in place: what its contacts need.
#[derive(Clone, Copy)]
pub(super) struct Lane<'a> {
    pub ws: &'a Workspace<F64x4>,
    pub l: usize,
}

impl Lane<'_> {
    #[inline(always)]
    pub fn rotation(&self, b: usize) -> M3 {
        self.ws.rotation[b].map(|x| x.0[self.l])
    }

    #[inline(always)]
    pub fn position(&self, b: usize) -> V3 {
        self.ws.position[b].map(|x| x.0[self.l])
    }

    #[inline(always)]
    pub fn velocity(&self, b: usize) -> Motion {
        self.motion(&self.ws.velocity[b])
    }

    #[inline(always)]
    pub fn subspace(&self, k: usize) -> Motion {
        self.motion(&self.ws.subspace[k])
    }

    /// Entry `at` of the (factorised) mass matrix.
    #[inline(always)]
    pub fn mass(&self, at: usize) -> f64 {
        self.ws.mass[at].0[self.l]
    }

    #[inline(always)]
    fn motion(&self, m: &Motion<F64x4>) -> Motion {
        Motion {
            angular: m.angular.map(|x| x.0[self.l]),
            linear: m.linear.map(|x| x.0[self.l]),
        }
    }
}

/// A model constant in every lane.
#[inline(always)]
fn splat3<T: Real>(v: &V3) -> V3<T> {
    v.map(T::splat)
}

#[inline(always)]
fn splat33<T: Real>(m: &M3) -> M3<T> {
    m.map(T::splat)
}

/// Body poses, joint motion subspaces and body velocities of `state`.
#[inline(always)]
pub(super) fn kinematics<T: Real>(model: &Model, state: &State<T>, ws: &mut Workspace<T>) {
    ws.rotation[0] = state.rotation;
    ws.position[0] = V3::zeros();
    ws.velocity[0] = if state.fixed {
        Motion::zero()
    } else {
        let v = state.v;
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
        let frame = product(&ws.rotation[p], &splat33(&joint.origin_rotation));
        let origin = ws.position[p] + times(&ws.rotation[p], &splat3(&joint.origin_translation));
        let axis = times(&frame, &splat3(&joint.axis));
        let (rotation, position, s) = match joint.kind {
            JointKind::Revolute => {
                let rotation = product(&frame, &axis_angle(&joint.axis, state.q[j]));
                let s = Motion {
                    angular: axis,
                    linear: origin.cross(&axis),
                };
                (rotation, origin, s)
            }
            JointKind::Prismatic => {
                let s = Motion {
                    angular: V3::zeros(),
                    linear: axis,
                };
                (frame, origin + axis * state.q[j], s)
            }
        };
        ws.rotation[c] = rotation;
        ws.position[c] = position;
        ws.subspace[k] = s;
        ws.velocity[c] = ws.velocity[p].add(&s.scaled(state.v[k]));
    }
}

/// Spatial inertias of every body at its current pose; the base body's
/// mass is `base_mass` (per lane: a robot's added mass).
#[inline(always)]
pub(super) fn inertias<T: Real>(model: &Model, base_mass: T, ws: &mut Workspace<T>) {
    for (b, body) in model.bodies.iter().enumerate() {
        let r = &ws.rotation[b];
        let com = ws.position[b] + times(r, &splat3(&body.com));
        let about_com = product(&product(r, &splat33(&body.inertia)), &r.transpose());
        let mass = if b == 0 {
            base_mass
        } else {
            T::splat(body.mass)
        };
        ws.inertia[b] = Inertia::new(mass, &com, &about_com);
    }
}

/// The joint-space mass matrix (lower triangle along the tree), armature included.
#[inline(always)]
pub(super) fn mass_matrix<T: Real>(model: &Model, fixed: bool, ws: &mut Workspace<T>) {
    let n = model.n_dofs;
    ws.composite.copy_from_slice(&ws.inertia);
    for b in (1..model.bodies.len()).rev() {
        let child = ws.composite[b];
        ws.composite[model.bodies[b].parent].add_assign(&child);
    }
    for (b, body) in model.bodies.iter().enumerate().skip(1) {
        let k = model.body_dof[b];
        let f = ws.composite[b].apply(&ws.subspace[k]);
        let armature = T::splat(model.joints[body.joint].armature);
        ws.mass[k * n + k] = ws.subspace[k].dot(&f) + armature;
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
#[inline(always)]
pub(super) fn bias_forces<T: Real>(
    model: &Model,
    state: &State<T>,
    gravity: f64,
    ws: &mut Workspace<T>,
) {
    inverse_dynamics(model, state, None, gravity, ws);
}

/// Recursive Newton-Euler: the generalised forces `M(q) a + C(q, v)`
/// (armature excluded) that produce accelerations `a` (zero when `None`),
/// into `ws.bias`. Gravity acts as an upward acceleration of the base.
#[inline(always)]
pub(super) fn inverse_dynamics<T: Real>(
    model: &Model,
    state: &State<T>,
    accelerations: Option<&[T]>,
    gravity: f64,
    ws: &mut Workspace<T>,
) {
    let qdd = |k: usize| accelerations.map_or(T::zero(), |a| a[k]);
    let up = V3::new(T::zero(), T::zero(), T::splat(gravity));
    // The base DoFs are the origin's classical acceleration; its spatial
    // acceleration about the fixed step frame adds -w x v_o.
    let v0 = ws.velocity[0];
    let mut a0 = Motion {
        angular: V3::zeros(),
        linear: up - v0.angular.cross(&v0.linear),
    };
    if !state.fixed && accelerations.is_some() {
        a0.angular += V3::new(qdd(0), qdd(1), qdd(2));
        a0.linear += V3::new(qdd(3), qdd(4), qdd(5));
    }
    ws.acceleration[0] = a0;
    for (b, body) in model.bodies.iter().enumerate() {
        if b > 0 {
            let k = model.body_dof[b];
            let joint_velocity = ws.subspace[k].scaled(state.v[k]);
            let coriolis = ws.velocity[b].cross_motion(&joint_velocity);
            let mut acceleration = ws.acceleration[body.parent].add(&coriolis);
            if accelerations.is_some() {
                acceleration = acceleration.add(&ws.subspace[k].scaled(qdd(k)));
            }
            ws.acceleration[b] = acceleration;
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
#[inline(always)]
pub(super) fn factor<T: Real>(model: &Model, fixed: bool, m: &mut [T]) {
    let n = model.n_dofs;
    let first = if fixed { BASE_DOFS } else { 0 };
    for k in (first..n).rev() {
        let dk = m[k * n + k];
        let list = model.ancestors(k, fixed);
        for (p, &i) in list.iter().enumerate() {
            let a = m[k * n + i] / dk;
            for &j in &list[p..] {
                let update = a * m[k * n + j];
                m[i * n + j] -= update;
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
#[inline(always)]
pub(super) fn solve_l<T: Real>(model: &Model, fixed: bool, m: &[T], x: &mut [T]) {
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
#[inline(always)]
pub(super) fn solve<T: Real>(model: &Model, fixed: bool, m: &[T], x: &mut [T]) {
    let n = model.n_dofs;
    let first = if fixed { BASE_DOFS } else { 0 };
    for k in (first..n).rev() {
        let xk = x[k];
        for &i in model.ancestors(k, fixed) {
            let update = m[k * n + i] * xk;
            x[i] -= update;
        }
    }
    for k in first..n {
        x[k] = x[k] / m[k * n + k];
    }
    solve_l(model, fixed, m, x);
}
