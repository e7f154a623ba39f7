//! The evaluator benchmark: the PBRS variant of `specs/shaped.reward` over
//! 4096 envs, compiled evaluator vs a hand-written Rust loop of the same
//! formulas vs a per-env tree-walking interpretation of the checked AST.
//! Prints times and ratios measured in the same run.

#[path = "support/timing.rs"]
mod timing;

use pbrsc::eval::reference::TreeWalker;
use pbrsc::eval::{Evaluator, fast_exp};
use pbrsc::schema::{Schema, SignalBatch, SignalId, humanoid};
use pbrsc::{CompileOptions, Shaping, compile_file};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

const N_ENVS: usize = 4096;

fn random_batch(schema: &Schema, rng: &mut ChaCha8Rng) -> SignalBatch {
    let mut batch = SignalBatch::new(schema, N_ENVS);
    for (i, s) in schema.signals.iter().enumerate() {
        let id = SignalId(i as u32);
        for c in 0..schema.width(id) {
            for e in 0..N_ENVS {
                let v = match s.name {
                    "dt" => 0.01,
                    "q_lo" => -1.5,
                    "q_hi" => 1.5,
                    "tau_max" => 72.0,
                    "failed" | "timeout" => 0.0,
                    "done" => (rng.random::<f32>() < 0.01) as u8 as f32,
                    "tau" => rng.random_range(-90.0..90.0),
                    _ => rng.random_range(-1.5..1.5),
                };
                batch.set(id, c, e, v);
            }
        }
    }
    batch
}

/// The study's PBRS reward written by hand: one fused pass over the envs,
/// the terms of `specs/shaped.reward` in the same order, its own history
/// and potentials. Columns are sliced to `n` up front so that the loop has no
/// bounds checks; `exp` is the function to use (libm's, or the evaluator's).
struct HandWritten {
    prev_a: Vec<Vec<f32>>,
    prev_a2: Vec<Vec<f32>>,
    potentials: Vec<Vec<f32>>,
    terms: Vec<f32>,
    total: Vec<f32>,
    columns: Vec<usize>,
}

impl HandWritten {
    fn new(schema: &Schema) -> Self {
        let mut columns = Vec::new();
        let mut next = 0;
        for i in 0..schema.signals.len() {
            columns.push(next);
            next += schema.width(SignalId(i as u32));
        }
        HandWritten {
            prev_a: vec![vec![0.0; N_ENVS]; 10],
            prev_a2: vec![vec![0.0; N_ENVS]; 10],
            potentials: vec![vec![0.0; N_ENVS]; 3],
            terms: vec![0.0; 11 * N_ENVS],
            total: vec![0.0; N_ENVS],
            columns,
        }
    }

    /// One function by nature: the point of a fused loop is one pass
    /// computing every term of an env.
    #[inline(always)]
    fn eval(&mut self, batch: &SignalBatch, schema: &Schema, exp: impl Fn(f32) -> f32) {
        let data = batch.as_slice();
        let n = N_ENVS;
        let col = |name: &str, c: usize| {
            let k = self.columns[schema.lookup(name).unwrap().index()] + c;
            &data[k * n..(k + 1) * n]
        };
        let joints = |name: &str| -> [&[f32]; 10] { std::array::from_fn(|j| col(name, j)) };
        let (cmd_x, cmd_y, cmd_yaw) = (col("cmd", 0), col("cmd", 1), col("cmd", 2));
        let (v_x, v_y, omega_z, g_x, g_y) = (
            col("v", 0),
            col("v", 1),
            col("omega", 2),
            col("g", 0),
            col("g", 1),
        );
        let (z, dt, failed, done) = (col("z", 0), col("dt", 0), col("failed", 0), col("done", 0));
        let (q, q_lo, q_hi, tau, tau_max, a) = (
            joints("q"),
            joints("q_lo"),
            joints("q_hi"),
            joints("tau"),
            joints("tau_max"),
            joints("a"),
        );
        let mut terms: Vec<&mut [f32]> = self.terms.chunks_exact_mut(n).collect();
        let (prev_a, prev_a2) = (&mut self.prev_a, &mut self.prev_a2);
        let potentials = &mut self.potentials;
        let total = &mut self.total[..n];
        // Every column has `n` lanes: said once here, so the loop needs no bounds checks.
        for column in [
            cmd_x, cmd_y, cmd_yaw, v_x, v_y, omega_z, g_x, g_y, z, dt, failed, done,
        ]
        .iter()
        .chain(&q)
        .chain(&q_lo)
        .chain(&q_hi)
        .chain(&tau)
        .chain(&tau_max)
        .chain(&a)
        {
            assert_eq!(column.len(), n);
        }
        for column in prev_a.iter().chain(prev_a2.iter()).chain(potentials.iter()) {
            assert_eq!(column.len(), n);
        }
        let sigma = 0.5f32;
        for i in 0..n {
            let ex = (cmd_x[i] - v_x[i]) / (1.0 + cmd_x[i].abs());
            let ey = (cmd_y[i] - v_y[i]) / (1.0 + cmd_y[i].abs());
            let lin_vel = exp(-(ex * ex + ey * ey) / sigma);
            let ew = (cmd_yaw[i] - omega_z[i]) * 2.0 / std::f32::consts::PI;
            let ang_vel = exp(-(ew * ew) / sigma);
            let (mut rate, mut rate2, mut torques, mut limits, mut joint_limits) =
                (0.0, 0.0, 0.0, 0.0, 0.0);
            for j in 0..10 {
                let (a0, a1, a2) = (a[j][i], prev_a[j][i], prev_a2[j][i]);
                let d1 = (a0 - a1) / 0.1;
                let d2 = (a0 - 2.0 * a1 + a2) / 0.1;
                rate += d1 * d1;
                rate2 += d2 * d2;
                let t = tau[j][i];
                torques += t * t;
                limits += (t.abs() - 0.8 * tau_max[j][i]).max(0.0);
                let middle = (q_lo[j][i] + q_hi[j][i]) / 2.0;
                let half = 0.9 * (q_hi[j][i] - q_lo[j][i]) / 2.0;
                joint_limits +=
                    (middle - half - q[j][i]).max(0.0) + (q[j][i] - (middle + half)).max(0.0);
                prev_a2[j][i] = a1;
                prev_a[j][i] = a0;
            }
            let rewards = [
                10.0 * lin_vel,
                5.0 * ang_vel,
                -1e-3 * rate,
                -1e-4 * rate2,
                -1e-4 * torques,
                -0.01 * limits,
                -10.0 * joint_limits,
                -100.0 * failed[i],
            ];
            let hz = (z[i] - 0.62) / 0.6565;
            let sq = |x: f32| exp(-(x * x) / sigma);
            let (q0, q1, q2, q5, q6, q7) = (q[0][i], q[1][i], q[2][i], q[5][i], q[6][i], q[7][i]);
            let phi = [
                exp(-(g_x[i] * g_x[i] + g_y[i] * g_y[i]) / sigma),
                exp(-(hz * hz) / sigma),
                (sq(q0) + sq(q5) + sq(q1 - q6) + sq(q2 + q7)) / 4.0,
            ];
            let mut sum = 0.0;
            for (t, r) in rewards.iter().enumerate() {
                let r = r * dt[i];
                terms[t][i] = r;
                sum += r;
            }
            for (k, &p) in phi.iter().enumerate() {
                let r = if done[i] != 0.0 {
                    0.0
                } else {
                    p - potentials[k][i]
                };
                potentials[k][i] = p;
                terms[8 + k][i] = r;
                sum += r;
            }
            total[i] = sum;
        }
    }
}

/// The same reward written by hand column by column: one simple loop per
/// term (per joint for the sums), each of which the compiler vectorises. The
/// best a person can reasonably do without SIMD intrinsics.
struct HandColumns {
    inner: HandWritten,
    scratch: Vec<Vec<f32>>,
}

impl HandColumns {
    fn new(schema: &Schema) -> Self {
        HandColumns {
            inner: HandWritten::new(schema),
            scratch: vec![vec![0.0; N_ENVS]; 5],
        }
    }

    /// One loop per term, in the spec's order (a table of loops, kept together).
    fn eval(&mut self, batch: &SignalBatch, schema: &Schema) {
        let data = batch.as_slice();
        let n = N_ENVS;
        let columns = &self.inner.columns;
        let col = |name: &str, c: usize| {
            let k = columns[schema.lookup(name).unwrap().index()] + c;
            &data[k * n..(k + 1) * n]
        };
        let dt = col("dt", 0);
        let done = col("done", 0);
        let mut terms: Vec<&mut [f32]> = self.inner.terms.chunks_exact_mut(n).collect();
        let s = 1.0 / 0.5f32;
        let (cx, cy, vx, vy) = (col("cmd", 0), col("cmd", 1), col("v", 0), col("v", 1));
        for i in 0..n {
            let ex = (cx[i] - vx[i]) / (1.0 + cx[i].abs());
            let ey = (cy[i] - vy[i]) / (1.0 + cy[i].abs());
            terms[0][i] = 10.0 * dt[i] * fast_exp(-(ex * ex + ey * ey) * s);
        }
        let (cw, wz) = (col("cmd", 2), col("omega", 2));
        for i in 0..n {
            let e = (cw[i] - wz[i]) * (2.0 / std::f32::consts::PI);
            terms[1][i] = 5.0 * dt[i] * fast_exp(-(e * e) * s);
        }
        let [rate, rate2, torques, limits, joint_limits] = &mut self.scratch[..] else {
            unreachable!()
        };
        for acc in [
            &mut *rate,
            &mut *rate2,
            &mut *torques,
            &mut *limits,
            &mut *joint_limits,
        ] {
            acc.fill(0.0);
        }
        for j in 0..10 {
            let (a, p1, p2) = (
                col("a", j),
                &mut self.inner.prev_a[j],
                &mut self.inner.prev_a2[j],
            );
            for i in 0..n {
                let d1 = (a[i] - p1[i]) * 10.0;
                let d2 = (a[i] - 2.0 * p1[i] + p2[i]) * 10.0;
                rate[i] += d1 * d1;
                rate2[i] += d2 * d2;
            }
            p2.copy_from_slice(p1);
            p1.copy_from_slice(a);
            let (tau, tau_max) = (col("tau", j), col("tau_max", j));
            for i in 0..n {
                torques[i] += tau[i] * tau[i];
                limits[i] += (tau[i].abs() - 0.8 * tau_max[i]).max(0.0);
            }
            let (q, lo, hi) = (col("q", j), col("q_lo", j), col("q_hi", j));
            for i in 0..n {
                let middle = (lo[i] + hi[i]) * 0.5;
                let half = (hi[i] - lo[i]) * 0.45;
                joint_limits[i] +=
                    (middle - half - q[i]).max(0.0) + (q[i] - (middle + half)).max(0.0);
            }
        }
        let failed = col("failed", 0);
        let weights = [-1e-3, -1e-4, -1e-4, -0.01, -10.0];
        for (t, (acc, w)) in [&*rate, &*rate2, &*torques, &*limits, &*joint_limits]
            .iter()
            .zip(weights)
            .enumerate()
        {
            for i in 0..n {
                terms[2 + t][i] = w * dt[i] * acc[i];
            }
        }
        for i in 0..n {
            terms[7][i] = -100.0 * dt[i] * failed[i];
        }
        let potentials = &mut self.inner.potentials;
        let (gx, gy, z) = (col("g", 0), col("g", 1), col("z", 0));
        let (q0, q1, q2, q5, q6, q7) = (
            col("q", 0),
            col("q", 1),
            col("q", 2),
            col("q", 5),
            col("q", 6),
            col("q", 7),
        );
        let sq = |x: f32| fast_exp(-(x * x) * s);
        for i in 0..n {
            let hz = (z[i] - 0.62) / 0.6565;
            let phi = [
                fast_exp(-(gx[i] * gx[i] + gy[i] * gy[i]) * s),
                fast_exp(-(hz * hz) * s),
                (sq(q0[i]) + sq(q5[i]) + sq(q1[i] - q6[i]) + sq(q2[i] + q7[i])) * 0.25,
            ];
            for k in 0..3 {
                terms[8 + k][i] = if done[i] != 0.0 {
                    0.0
                } else {
                    phi[k] - potentials[k][i]
                };
                potentials[k][i] = phi[k];
            }
        }
        let total = &mut self.inner.total;
        total.fill(0.0);
        for t in terms.iter() {
            for (sum, r) in total.iter_mut().zip(t.iter()) {
                *sum += r;
            }
        }
    }
}

/// Largest relative difference between two term arrays (values near 0 compared absolutely).
fn max_difference(a: &[f32], b: &[f32]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(&x, &y)| (x as f64 - y as f64).abs() / (y.abs() as f64).max(1e-3))
        .fold(0.0, f64::max)
}

/// The largest difference between the evaluator and the hand-written loops
/// after two common steps from zero history (the first sets the potentials).
fn agreement(
    program: &pbrsc::ir::Program,
    schema: &Schema,
    start: &SignalBatch,
    batch: &SignalBatch,
) -> f64 {
    let mut evaluator = Evaluator::new(program, schema, N_ENVS).unwrap();
    evaluator.reset_all(&SignalBatch::new(schema, N_ENVS));
    evaluator.eval(start);
    let want = evaluator.eval(batch).terms.to_vec();
    let mut fused = HandWritten::new(schema);
    fused.eval(start, schema, fast_exp);
    fused.eval(batch, schema, fast_exp);
    let mut columns = HandColumns::new(schema);
    columns.eval(start, schema);
    columns.eval(batch, schema);
    max_difference(&fused.terms, &want).max(max_difference(&columns.inner.terms, &want))
}

/// Median times of one step of each implementation.
struct Times {
    compiled: Duration,
    fused: Duration,
    fused_libm: Duration,
    columns: Duration,
    tree_walk: Duration,
}

fn measure(
    compiled: &pbrsc::Compiled,
    schema: &Schema,
    start: &SignalBatch,
    batch: &SignalBatch,
) -> Times {
    let min_sample = Duration::from_millis(200);
    let mut evaluator = Evaluator::new(&compiled.program, schema, N_ENVS).unwrap();
    evaluator.reset_all(start);
    let compiled_time = timing::median_time(9, min_sample, || {
        black_box(evaluator.eval(black_box(batch)));
    });
    let mut fused = HandWritten::new(schema);
    let fused_time = timing::median_time(9, min_sample, || {
        fused.eval(black_box(batch), schema, fast_exp);
        black_box(&fused.total);
    });
    let mut fused_libm = HandWritten::new(schema);
    let fused_libm_time = timing::median_time(9, min_sample, || {
        fused_libm.eval(black_box(batch), schema, f32::exp);
        black_box(&fused_libm.total);
    });
    let mut columns = HandColumns::new(schema);
    let columns_time = timing::median_time(9, min_sample, || {
        columns.eval(black_box(batch), schema);
        black_box(&columns.inner.total);
    });
    let mut walker = TreeWalker::new(&compiled.checked, Some(Shaping::Potential), N_ENVS);
    walker.reset_all(start);
    let tree_walk = timing::median_time(3, min_sample, || {
        black_box(walker.eval(black_box(batch)));
    });
    Times {
        compiled: compiled_time,
        fused: fused_time,
        fused_libm: fused_libm_time,
        columns: columns_time,
        tree_walk,
    }
}

fn main() {
    let schema = humanoid();
    let options = CompileOptions {
        shaping: Some(Shaping::Potential),
        ..CompileOptions::default()
    };
    let compiled =
        compile_file(Path::new("specs/shaped.reward"), &options).unwrap_or_else(|f| panic!("{f}"));
    let mut rng = ChaCha8Rng::seed_from_u64(2023);
    let start = random_batch(&schema, &mut rng);
    let batch = random_batch(&schema, &mut rng);
    let difference = agreement(&compiled.program, &schema, &start, &batch);
    let t = measure(&compiled, &schema, &start, &batch);

    let ratio = |a: Duration, b: Duration| a.as_secs_f64() / b.as_secs_f64();
    let row = |name: &str, t: Duration| {
        let per_env = t.as_secs_f64() * 1e9 / N_ENVS as f64;
        println!(
            "  {name:<36} {:>10}  {per_env:>7.1} ns/env",
            timing::pretty(t)
        );
    };
    println!(
        "eval: specs/shaped.reward, PBRS variant, {N_ENVS} envs, {} terms, chunks of {} lanes",
        compiled.program.terms().len(),
        pbrsc::eval::CHUNK
    );
    println!(
        "  the hand-written loops agree with the evaluator to {difference:.1e} (relative, f32 rounding)"
    );
    row("compiled evaluator", t.compiled);
    row("hand-written fused loop (fast exp)", t.fused);
    row("hand-written fused loop (libm exp)", t.fused_libm);
    row("hand-written column loops (fast exp)", t.columns);
    row("tree-walking AST (per env, f64)", t.tree_walk);
    let fused = ratio(t.compiled, t.fused);
    println!("  compiled / fused loop, fast exp:  {fused:.2}x   (goal: at most 1.25x)");
    println!(
        "  compiled / fused loop, libm exp:  {:.2}x",
        ratio(t.compiled, t.fused_libm)
    );
    println!(
        "  compiled / column loops:          {:.2}x",
        ratio(t.compiled, t.columns)
    );
    println!(
        "  tree walk / compiled:             {:.1}x   (goal: at least 8x)",
        ratio(t.tree_walk, t.compiled)
    );
}
