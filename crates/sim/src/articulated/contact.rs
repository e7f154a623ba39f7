//! Constraint rows of one step: contact candidates of every shape against
//! the ground half-space z <= 0, joint limits and joint friction, each with its Jacobian,
//! its column of `L^-T J^T`, and the small Delassus matrix `J M^-1 J^T`.
//!
//! The ground is flat, so every contact has the same frame: normal +z,
//! tangents +x and +y. A contact is three rows (normal, x, y), a limit one.
//! Rows exist only for points in or near contact: a candidate becomes a
//! row when it will be within [`SPECULATIVE`] of the ground, or closer
//! than its approach covers in one step.

use super::dynamics::{Configuration, Lane, solve_lt};
use super::model::{Model, ShapeKind};
use super::spatial::{Force, V3};
use super::wide::F64x4;

/// Distance (m) above the ground within which a point gets a contact row.
pub(super) const SPECULATIVE: f64 = 0.002;
/// Penetration (m) left uncorrected, so resting contact does not jitter.
pub(super) const SLOP: f64 = 0.0005;
/// Share of the penetration beyond the slop removed per step.
pub(super) const CORRECTION: f64 = 0.2;
/// The fastest (m/s) a penetration is pushed out: a deep one (a robot
/// placed in the ground) comes out gently instead of being thrown.
pub(super) const MAX_CORRECTION_SPEED: f64 = 1.0;
/// The most contacts (of three rows each) one robot's step solves: past
/// it, the deepest are kept. A robot of many mesh hulls lying on its side
/// could otherwise ask for a Delassus matrix of thousands of rows, so its
/// buffer is sized for this many.
pub(super) const MAX_CONTACTS: usize = 128;
/// The most contacts one shape keeps per step. A convex shape on flat
/// ground touches over a convex polygon, and forces at its corners span
/// every wrench the polygon can bear; four well-spread corners, the deepest
/// among them, bear nearly all of it (MuJoCo's plane-convex collision also
/// keeps at most four). Without the cap a mesh hull lying flat gives a row
/// triple per hull vertex, and the Delassus matrix grows with their square.
pub(super) const MAX_PER_SHAPE: usize = 4;
/// Joint-limit rows start this close (rad or m) to a limit.
const LIMIT_MARGIN: f64 = 0.01;
/// The fastest approach (m/s) a shape's bounding sphere is checked for.
const MAX_APPROACH: f64 = 20.0;

/// What a group of rows stands for.
#[derive(Clone, Copy, Debug)]
pub(super) enum Constraint {
    /// A contact candidate: rows `row` (normal), `row + 1` (x), `row + 2` (y).
    Contact { candidate: usize, row: usize },
    /// A joint limit: one row pushing the joint away from `lower` or upper.
    Limit {
        joint: usize,
        row: usize,
        lower: bool,
    },
    /// A joint's Coulomb friction: one row, its impulse within `[-bound, bound]`.
    Friction { row: usize, bound: f64 },
}

/// The rows of one robot's step, in a buffer sized once for the most rows
/// the robot can have.
#[derive(Clone, Debug, Default)]
pub(super) struct Rows {
    pub n_rows: usize,
    pub constraints: Vec<Constraint>,
    /// The candidates that touch this step (a buffer for every candidate).
    touches: Vec<Touch>,
    /// Per row: the body whose support its Jacobian lives on.
    pub body: Vec<usize>,
    /// Per row, `n_dofs` each: the Jacobian, then `L^-T J^T`.
    pub jacobian: Vec<f64>,
    pub w: Vec<f64>,
    /// `n_rows x n_rows`, row-major: `J M^-1 J^T`.
    pub delassus: Vec<f64>,
    /// Per row: velocity along the row before the impulses, the velocity
    /// the row asks for, and the impulse.
    pub velocity: Vec<f64>,
    pub target: Vec<f64>,
    pub impulse: Vec<f64>,
    /// Per row: its velocity under the current impulses (the solver's).
    pub row_velocity: Vec<f64>,
    /// The robot's factorised mass matrix (entries along the tree) and
    /// `1 / D`, per DoF.
    pub mass: Vec<f64>,
    pub inverse_d: Vec<f64>,
    /// `W` transposed (`n_dofs` rows of `max_rows`): the Delassus matrix
    /// is built a row at a time from it, every entry of the row at once.
    w_by_dof: Vec<f64>,
    max_rows: usize,
}

impl Rows {
    pub fn new(model: &Model) -> Rows {
        let per_shape: usize = (model.shapes.iter())
            .map(|shape| shape.n_candidates().min(MAX_PER_SHAPE))
            .sum();
        let contacts = per_shape.min(MAX_CONTACTS);
        // Per joint: two limit rows (a range narrower than the margin has
        // both) and a friction row.
        let max_rows = 3 * contacts + 3 * model.n_joints();
        let n = model.n_dofs;
        Rows {
            n_rows: 0,
            constraints: Vec::with_capacity(contacts + 3 * model.n_joints()),
            touches: Vec::with_capacity(model.n_candidates),
            body: vec![0; max_rows],
            jacobian: vec![0.0; max_rows * n],
            w: vec![0.0; max_rows * n],
            delassus: vec![0.0; max_rows * max_rows],
            velocity: vec![0.0; max_rows],
            target: vec![0.0; max_rows],
            impulse: vec![0.0; max_rows],
            row_velocity: vec![0.0; max_rows],
            mass: vec![0.0; n * n],
            inverse_d: vec![0.0; n],
            w_by_dof: vec![0.0; n * max_rows],
            max_rows,
        }
    }
}

/// The velocity a one-sided row asks for at `gap` (m or rad, negative
/// when violated): approach at most to the slop within this step, and
/// leave deeper penetration at a fraction per step, at most `max_speed`.
fn target_velocity(gap: f64, slop: f64, dt: f64, max_speed: f64) -> f64 {
    let beyond = gap + slop;
    if beyond >= 0.0 {
        -beyond / dt
    } else {
        (-CORRECTION * beyond / dt).min(max_speed)
    }
}

/// Calls `each(candidate, point relative to the base origin)` for every
/// contact candidate of `shape` whose world point is below `reach`.
fn candidates(
    shape: &super::model::ShapeModel,
    ws: Lane,
    base_z: f64,
    reach: f64,
    mut each: impl FnMut(usize, V3),
) {
    let (r, p) = (&ws.rotation(shape.body), &ws.position(shape.body));
    let center = p + r * shape.center;
    if base_z + center.z - shape.bound > reach {
        return;
    }
    match &shape.kind {
        ShapeKind::Points { points, radius } => {
            // Heights first (a hull has many points, few of them low); the
            // same sum as the z of `p + r * local`, so the same bits.
            let (rz, height) = (r.row(2), base_z + p.z - radius);
            for (k, local) in points.iter().enumerate() {
                if height + (rz[0] * local.x + rz[1] * local.y + rz[2] * local.z) >= reach {
                    continue;
                }
                let mut point = p + r * local;
                point.z -= radius;
                if base_z + point.z < reach {
                    each(shape.first + k, point);
                }
            }
        }
        ShapeKind::Cylinder { rims, axis, radius } => {
            let a = r * axis;
            // The rim's lowest direction: down, projected on the rim's plane.
            let mut down = V3::new(0.0, 0.0, -1.0) + a * a.z;
            if down.norm_squared() < 1e-12 {
                down = a.cross(&V3::x());
                if down.norm_squared() < 1e-12 {
                    down = a.cross(&V3::y());
                }
            }
            let down = down.normalize();
            let side = a.cross(&down);
            let directions = [down, side, -down, -side];
            for (rim, local) in rims.iter().enumerate() {
                let center = p + r * local;
                for (k, d) in directions.iter().enumerate() {
                    let point = center + d * *radius;
                    if base_z + point.z < reach {
                        each(shape.first + rim * 4 + k, point);
                    }
                }
            }
        }
    }
}

/// A contact candidate that will come within [`SPECULATIVE`] of the ground
/// this step: its index, its body, its point (relative to the base
/// origin) and its gap (m).
#[derive(Clone, Copy, Debug)]
pub(super) struct Touch {
    candidate: usize,
    body: usize,
    point: V3,
    gap: f64,
    /// The gap this step's approach would leave: the deepest are kept.
    reached: f64,
}

/// Builds every row of the step: contacts, then limits, then joint
/// friction. `ws` is the robot's lane of the dynamics, `v_free` the free
/// velocities of all lanes.
pub(super) fn build_rows(
    model: &Model,
    config: &Configuration,
    ws: Lane,
    v_free: &[F64x4],
    dt: f64,
    rows: &mut Rows,
) {
    rows.n_rows = 0;
    rows.constraints.clear();
    find_touches(model, config, ws, dt, &mut rows.touches);
    let mut touches = std::mem::take(&mut rows.touches);
    if touches.len() > MAX_CONTACTS {
        // The deepest first, the candidate's index breaking ties, so the
        // choice depends on the state alone; then back in candidate order.
        let deeper = |a: &Touch, b: &Touch| {
            (a.reached.total_cmp(&b.reached)).then(a.candidate.cmp(&b.candidate))
        };
        touches.select_nth_unstable_by(MAX_CONTACTS - 1, deeper);
        touches.truncate(MAX_CONTACTS);
        touches.sort_unstable_by_key(|t| t.candidate);
    }
    for touch in &touches {
        contact_rows(model, config, ws, dt, touch, rows);
    }
    rows.touches = touches;
    limit_rows(model, config, dt, rows);
    friction_rows(model, dt, rows);
    project(model, config.fixed, ws, v_free, rows);
}

/// Every candidate that will come within SPECULATIVE this step, at most
/// [`MAX_PER_SHAPE`] per shape, in candidate order.
fn find_touches(
    model: &Model,
    config: &Configuration,
    ws: Lane,
    dt: f64,
    touches: &mut Vec<Touch>,
) {
    touches.clear();
    let base_z = config.position.z;
    let reach = SPECULATIVE + MAX_APPROACH * dt;
    for shape in &model.shapes {
        let b = shape.body;
        let start = touches.len();
        candidates(shape, ws, base_z, reach, |candidate, point| {
            let vz = ws.velocity(b).point_velocity(&point).z;
            let gap = base_z + point.z;
            let reached = gap + dt * vz.min(0.0);
            if reached < SPECULATIVE {
                touches.push(Touch {
                    candidate,
                    body: b,
                    point,
                    gap,
                    reached,
                });
            }
        });
        if touches.len() - start > MAX_PER_SHAPE {
            let kept = spread(&touches[start..]);
            let mut n = start;
            for k in kept.into_iter().flatten() {
                touches[n] = touches[start + k];
                n += 1;
            }
            touches.truncate(n);
        }
    }
}

/// Which of one shape's touches to keep (indices ascending, so candidate
/// order holds). Among the touches within [`SLOP`] of the deepest (those
/// bearing the load): the deepest, the farthest from it across the ground,
/// the one spanning the largest triangle with those two, and the one adding
/// the most area outside that triangle; touches in a line give its two
/// ends. Slots left go to the deepest of the rest. So a face lying flat
/// rests on its corners and a rounded foot on its lowest points. Ties go to
/// the earlier touch, so the choice is the state's alone.
fn spread(touches: &[Touch]) -> [Option<usize>; MAX_PER_SHAPE] {
    let xy = |k: usize| (touches[k].point.x, touches[k].point.y);
    let argmax = |score: &dyn Fn(usize) -> f64| {
        let mut best = (0, f64::NEG_INFINITY);
        for k in 0..touches.len() {
            let s = score(k);
            if s > best.1 {
                best = (k, s);
            }
        }
        best
    };
    // Twice the signed area of the triangle (a, b, c) on the ground.
    let cross = |a: (f64, f64), b: (f64, f64), c: (f64, f64)| {
        (b.0 - a.0) * (c.1 - a.1) - (b.1 - a.1) * (c.0 - a.0)
    };
    let (first, _) = argmax(&|k| -touches[k].reached);
    let band = touches[first].reached + SLOP;
    let in_band = |k: usize, score: f64| {
        if touches[k].reached <= band {
            score
        } else {
            f64::NEG_INFINITY
        }
    };
    // Below a square micrometre of spread the touches are at one point.
    const TINY: f64 = 1e-12;
    let mut kept = [Some(first), None, None, None];
    let a = xy(first);
    let (second, far) = argmax(&|k| {
        let p = xy(k);
        in_band(k, (p.0 - a.0).powi(2) + (p.1 - a.1).powi(2))
    });
    if far > TINY {
        kept[1] = Some(second);
        let b = xy(second);
        let (third, area) = argmax(&|k| in_band(k, cross(a, b, xy(k)).abs()));
        if area > TINY {
            kept[2] = Some(third);
            let c = xy(third);
            // Counter-clockwise; a point's gain is the area it adds beyond
            // the edge it lies outside of.
            let (b, c) = if cross(a, b, c) > 0.0 { (b, c) } else { (c, b) };
            let (fourth, gain) = argmax(&|k| {
                let p = xy(k);
                let outside = [(a, b), (b, c), (c, a)].map(|(u, v)| -cross(u, v, p));
                in_band(k, outside.into_iter().fold(0.0, f64::max))
            });
            if gain > TINY {
                kept[3] = Some(fourth);
            }
        }
    }
    for slot in 1..MAX_PER_SHAPE {
        if kept[slot].is_none() {
            let taken = kept;
            let (next, _) = argmax(&|k| {
                if taken.contains(&Some(k)) {
                    f64::NEG_INFINITY
                } else {
                    -touches[k].reached
                }
            });
            kept[slot] = Some(next);
        }
    }
    kept.sort_unstable_by_key(|k| k.unwrap_or(usize::MAX));
    kept
}

/// A contact's three rows: normal, then friction along x and y.
fn contact_rows(
    model: &Model,
    config: &Configuration,
    ws: Lane,
    dt: f64,
    touch: &Touch,
    rows: &mut Rows,
) {
    let n = model.n_dofs;
    let (b, point) = (touch.body, touch.point);
    let row = rows.n_rows;
    rows.constraints.push(Constraint::Contact {
        candidate: touch.candidate,
        row,
    });
    let forces = [V3::z(), V3::x(), V3::y()].map(|dir| Force::at_point(&point, &dir));
    let jacobian = &mut rows.jacobian[row * n..(row + 3) * n];
    jacobian.fill(0.0);
    for &k in model.support(b, config.fixed) {
        // Each subspace read once for the three rows.
        let s = ws.subspace(k);
        for (d, force) in forces.iter().enumerate() {
            jacobian[d * n + k] = s.dot(force);
        }
    }
    rows.body[row..row + 3].fill(b);
    rows.target[row..row + 3].fill(0.0);
    rows.target[row] = target_velocity(touch.gap, SLOP, dt, MAX_CORRECTION_SPEED);
    rows.n_rows += 3;
}

/// A joint's row: the unit Jacobian of its DoF, `sign` +1 or -1.
fn joint_row(model: &Model, j: usize, sign: f64, rows: &mut Rows) -> usize {
    let n = model.n_dofs;
    let joint = &model.joints[j];
    let row = rows.n_rows;
    let jac = &mut rows.jacobian[row * n..(row + 1) * n];
    jac.fill(0.0);
    jac[joint.dof] = sign;
    rows.body[row] = joint.child;
    rows.n_rows += 1;
    row
}

/// One-sided rows for the joints near a limit.
fn limit_rows(model: &Model, config: &Configuration, dt: f64, rows: &mut Rows) {
    for (j, joint) in model.joints.iter().enumerate() {
        let (q, qd) = (config.q[j], config.v[joint.dof]);
        let reach = LIMIT_MARGIN + dt * qd.abs();
        for (lower, gap) in [(true, q - joint.lower), (false, joint.upper - q)] {
            // Infinite limits have an infinite gap and never get a row.
            if gap >= reach || gap.is_nan() {
                continue;
            }
            let row = joint_row(model, j, if lower { 1.0 } else { -1.0 }, rows);
            rows.constraints.push(Constraint::Limit {
                joint: j,
                row,
                lower,
            });
            rows.target[row] = target_velocity(gap, 0.0, dt, f64::INFINITY);
        }
    }
}

/// A row per joint with Coulomb friction: it asks for zero joint velocity
/// with an impulse of at most `friction dt` either way, so friction holds
/// a joint whose other forces it can balance and brakes one it cannot.
fn friction_rows(model: &Model, dt: f64, rows: &mut Rows) {
    for (j, joint) in model.joints.iter().enumerate() {
        if joint.friction > 0.0 {
            let row = joint_row(model, j, 1.0, rows);
            rows.constraints.push(Constraint::Friction {
                row,
                bound: joint.friction * dt,
            });
            rows.target[row] = 0.0;
        }
    }
}

/// `W = L^-T J^T`, the Delassus matrix and each row's free velocity.
fn project(model: &Model, fixed: bool, ws: Lane, v_free: &[F64x4], rows: &mut Rows) {
    let n = model.n_dofs;
    let m = rows.n_rows;
    let first = if fixed { super::model::BASE_DOFS } else { 0 };
    if m == 0 {
        return;
    }
    // The robot's factors out of its lane once, for the solves of every row.
    for k in first..n {
        rows.mass[k * n + k] = ws.mass(k * n + k);
        rows.inverse_d[k] = 1.0 / rows.mass[k * n + k];
        for &i in model.ancestors(k, fixed) {
            rows.mass[k * n + i] = ws.mass(k * n + i);
        }
    }
    for i in 0..m {
        let support = model.support(rows.body[i], fixed);
        let jac = &rows.jacobian[i * n..(i + 1) * n];
        rows.velocity[i] = support.iter().map(|&k| jac[k] * v_free[k].0[ws.l]).sum();
        let w = &mut rows.w[i * n..(i + 1) * n];
        w.copy_from_slice(jac);
        solve_lt(model, fixed, &rows.mass, support, w);
        for (k, &wk) in w.iter().enumerate() {
            rows.w_by_dof[k * rows.max_rows + i] = wk;
        }
    }
    // Row i of J M^-1 J^T, entries 0..=i at once: the sum over i's support
    // of (W_ik W_jk) / D_k, in DoF order, as an entry-by-entry sum would
    // take it (W_jk is zero off j's support), so the bits are the same.
    for i in 0..m {
        let wi = &rows.w[i * n..(i + 1) * n];
        let row = &mut rows.delassus[i * m..i * m + i + 1];
        row.fill(0.0);
        for &k in model.support(rows.body[i], fixed) {
            let (a, d) = (wi[k], rows.inverse_d[k]);
            let column = &rows.w_by_dof[k * rows.max_rows..k * rows.max_rows + i + 1];
            for (entry, &b) in row.iter_mut().zip(column) {
                *entry += (a * b) * d;
            }
        }
        for j in 0..i {
            rows.delassus[j * m + i] = rows.delassus[i * m + j];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn touch(candidate: usize, x: f64, y: f64, gap: f64) -> Touch {
        Touch {
            candidate,
            body: 0,
            point: V3::new(x, y, 0.0),
            gap,
            reached: gap,
        }
    }

    fn kept(touches: &[Touch]) -> Vec<usize> {
        spread(touches).into_iter().flatten().collect()
    }

    #[test]
    fn a_face_lying_flat_keeps_its_corners() {
        // A 5 x 3 grid at one depth: the four corners span it.
        let grid: Vec<Touch> = (0..15)
            .map(|k| touch(k, (k % 5) as f64 * 0.1, (k / 5) as f64 * 0.1, -0.0001))
            .collect();
        assert_eq!(kept(&grid), vec![0, 4, 10, 14]);
    }

    #[test]
    fn a_rounded_shape_keeps_its_lowest_points() {
        // Two deep points in the middle, a ring of shallow ones far out:
        // the ring bears nothing, so the deep ones stay and the spread
        // among the ring fills what is left.
        let mut touches = vec![touch(0, 0.0, 0.0, -0.0010), touch(1, 0.001, 0.0, -0.0008)];
        for k in 0..6 {
            let angle = k as f64;
            touches.push(touch(2 + k, 0.01 * angle.cos(), 0.01 * angle.sin(), 0.0015));
        }
        let chosen = kept(&touches);
        assert_eq!(chosen.len(), MAX_PER_SHAPE);
        assert!(chosen.contains(&0) && chosen.contains(&1), "{chosen:?}");
    }

    #[test]
    fn touches_in_a_line_keep_its_ends_then_the_deepest() {
        let line: Vec<Touch> = (0..6)
            .map(|k| {
                touch(
                    k,
                    k as f64 * 0.01,
                    0.0,
                    if k == 3 { -0.0003 } else { -0.0001 },
                )
            })
            .collect();
        // The deepest (3), the farthest from it (0), then the deepest of
        // the rest: 1 and 2 tie with the others at -0.0001, the earlier wins.
        assert_eq!(kept(&line), vec![0, 1, 2, 3]);
    }
}
