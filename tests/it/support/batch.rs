//! Random but plausible signal batches of the humanoid (or of any robot's
//! schema), seeded: the one helper the evaluator's integration tests draw
//! signals from.
//!
//! Flags are 0 or 1, limits bracket the positions and torques so that
//! limit terms are sometimes active, commands are sometimes zero, and a
//! foot is in contact (a force) or not (no force) about half the time.

use pbrsc_schema::{Schema, SignalBatch, SignalId, humanoid};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// A batch of `n_envs` envs; each env's episode ends with `done_rate`
/// (half of them by failure, half by time-out).
pub fn random_batch(rng: &mut ChaCha8Rng, n_envs: usize, done_rate: f64) -> SignalBatch {
    random_batch_of(&humanoid(), rng, n_envs, done_rate)
}

/// As [`random_batch`], of the robot whose schema is `schema`.
pub fn random_batch_of(
    schema: &Schema,
    rng: &mut ChaCha8Rng,
    n_envs: usize,
    done_rate: f64,
) -> SignalBatch {
    let mut b = SignalBatch::new(schema, n_envs);
    let id = |n: &str| schema.lookup(n).unwrap();
    for (i, s) in schema.signals.iter().enumerate() {
        let signal = SignalId(i as u32);
        for c in 0..schema.width(signal) {
            for e in 0..n_envs {
                let v: f32 = match s.name {
                    "failed" | "timeout" | "done" => 0.0,
                    "dt" => 0.02,
                    "contact" => f32::from(rng.random_bool(0.5)),
                    "phase" => rng.random_range(0.0..1.0),
                    "heading" => rng.random_range(-3.1..3.1),
                    "q_lo" => rng.random_range(-2.0..-0.5),
                    "q_hi" => rng.random_range(0.5..2.0),
                    "q" => rng.random_range(-2.3..2.3),
                    "qd" => rng.random_range(-60.0..60.0),
                    "qd_max" => 50.0,
                    "tau" => rng.random_range(-150.0..150.0),
                    "tau_max" => rng.random_range(30.0..150.0),
                    "force" => rng.random_range(-40.0..40.0),
                    "foot_pos" => rng.random_range(-0.5..0.5),
                    "z" => rng.random_range(0.3..1.2),
                    _ => rng.random_range(-1.5..1.5),
                };
                b.set(signal, c, e, v);
            }
        }
    }
    let force = id("force");
    let n_bodies = schema.bodies.len();
    for e in 0..n_envs {
        // A body touches the ground (a large upward force) or not (no force).
        for body in 0..n_bodies {
            let touching = rng.random_bool(0.5);
            for axis in 0..3 {
                let v = if !touching {
                    0.0
                } else if axis == 2 {
                    rng.random_range(0.0..400.0)
                } else {
                    b.get(force, body * 3 + axis, e)
                };
                b.set(force, body * 3 + axis, e, v);
            }
        }
        if rng.random_bool(0.2) {
            b.set(id("cmd"), 0, e, 0.0);
            b.set(id("cmd"), 1, e, 0.0);
        }
        if rng.random_bool(done_rate) {
            let by_failure = rng.random_bool(0.5);
            b.set(id(if by_failure { "failed" } else { "timeout" }), 0, e, 1.0);
            b.set(id("done"), 0, e, 1.0);
        }
    }
    b
}
