//! The velocity-level constraint solve: projected Gauss-Seidel on the
//! Delassus matrix, contact by contact (normal row, then the friction pair
//! projected on the Coulomb disc `|lambda_t| <= mu lambda_n`), then joint
//! limits (one-sided), then joint friction (`|lambda| <= friction dt`),
//! warm started from the previous step's impulses (friction from zero).
//!
//! Rows are visited in a fixed order (shapes, then joints, as built, then
//! back), so the result depends on the state alone. Every row's velocity
//! is kept up to date as impulses change (a column of the Delassus matrix
//! per change, which vectorises), instead of a dot product per visit.

use super::contact::{Constraint, Rows};

/// Relative regularisation of each row's diagonal: keeps the solve well
/// posed when several contact points are redundant (a box face's corners).
const REGULARISATION: f64 = 1e-6;

/// Adds `delta` to row `i`'s impulse and its effect to every row's
/// velocity: `u += delta * A[:, i]` (the Delassus matrix is symmetric, so
/// its column `i` is its row `i`).
#[inline]
fn change(rows: &mut Rows, i: usize, delta: f64) {
    rows.impulse[i] += delta;
    if delta == 0.0 {
        return;
    }
    let m = rows.n_rows;
    let column = &rows.delassus[i * m..(i + 1) * m];
    for (u, a) in rows.row_velocity[..m].iter_mut().zip(column) {
        *u += a * delta;
    }
}

/// Solves for the impulses of `rows` (their `impulse` holds the warm start).
pub(super) fn solve(rows: &mut Rows, friction: f64, iterations: usize) {
    let m = rows.n_rows;
    for i in 0..m {
        rows.delassus[i * m + i] *= 1.0 + REGULARISATION;
    }
    // Each row's velocity under the warm start.
    rows.row_velocity[..m].copy_from_slice(&rows.velocity[..m]);
    for j in 0..m {
        let start = std::mem::replace(&mut rows.impulse[j], 0.0);
        change(rows, j, start);
    }
    let n = rows.constraints.len();
    for iteration in 0..iterations {
        for visit in 0..n {
            // Sweeps alternate direction (symmetric Gauss-Seidel), so no
            // contact is always solved first: a fixed order biases sliding
            // friction towards the last points and turns a sliding box.
            let c = if iteration % 2 == 0 {
                visit
            } else {
                n - 1 - visit
            };
            match rows.constraints[c] {
                Constraint::Contact { row, .. } => contact(rows, row, friction),
                Constraint::Limit { row, .. } => one_sided(rows, row),
                Constraint::Friction { row, bound } => bounded(rows, row, bound),
            }
        }
    }
}

/// One Gauss-Seidel update of a row whose impulse may only push (>= 0).
#[inline]
fn one_sided(rows: &mut Rows, i: usize) {
    let m = rows.n_rows;
    let residual = rows.target[i] - rows.row_velocity[i];
    let updated = rows.impulse[i] + residual / rows.delassus[i * m + i];
    change(rows, i, updated.max(0.0) - rows.impulse[i]);
}

/// One Gauss-Seidel update of a row whose impulse is bounded both ways.
#[inline]
fn bounded(rows: &mut Rows, i: usize, bound: f64) {
    let m = rows.n_rows;
    let residual = rows.target[i] - rows.row_velocity[i];
    let updated = rows.impulse[i] + residual / rows.delassus[i * m + i];
    change(rows, i, updated.clamp(-bound, bound) - rows.impulse[i]);
}

/// One update of a contact: the normal row, then both friction rows, whose
/// impulse is then scaled back into the friction disc.
#[inline]
fn contact(rows: &mut Rows, row: usize, friction: f64) {
    let m = rows.n_rows;
    one_sided(rows, row);
    let (tx, ty) = (row + 1, row + 2);
    let limit = friction * rows.impulse[row];
    if limit <= 0.0 {
        change(rows, tx, -rows.impulse[tx]);
        change(rows, ty, -rows.impulse[ty]);
        return;
    }
    // One step length for both directions: then a sliding contact's fixed
    // point has its friction exactly against its slip (maximal
    // dissipation); per-direction steps would skew it towards the lighter
    // direction and turn a sliding body.
    let step = 1.0 / rows.delassus[tx * m + tx].max(rows.delassus[ty * m + ty]);
    let (old_x, old_y) = (rows.impulse[tx], rows.impulse[ty]);
    let mut ix = old_x - rows.row_velocity[tx] * step;
    let mut iy = old_y - rows.row_velocity[ty] * step;
    let norm = (ix * ix + iy * iy).sqrt();
    if norm > limit {
        let scale = limit / norm;
        (ix, iy) = (ix * scale, iy * scale);
    }
    change(rows, tx, ix - old_x);
    change(rows, ty, iy - old_y);
}
