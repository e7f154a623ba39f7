//! The evaluator benchmark: the PBRS variant of `specs/shaped.reward` over
//! 4096 envs, compiled evaluator against the same reward written by hand as a
//! performance engineer would, and against a per-env tree walk of the
//! checked AST. Every hand-written variant must agree with the evaluator
//! (asserted); ratios are against the fastest of them, measured in this run.
//!
//! Run: `cargo bench --bench eval`; `-- --peers` prints only the compiled
//! evaluator's times as `peers compiled SECONDS` (one thread) and `peers
//! compiled_2 SECONDS` (two) for `benches/peers/run.py`.

#[path = "support/timing.rs"]
mod timing;

#[path = "support/hand_reward.rs"]
mod hand_reward;

// The one random-batch helper, shared with the integration tests.
#[path = "../tests/it/support/batch.rs"]
mod batch;

use hand_reward::{HandColumns, HandFused, Isa, Layout};
use pbrsc_eval::Evaluator;
use pbrsc_eval::reference::TreeWalker;
use pbrsc_lang::{CompileOptions, Shaping, compile_file};
use pbrsc_schema::{Schema, SignalBatch, humanoid};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

const N_ENVS: usize = 4096;

/// Largest relative difference between two term arrays (values near 0 compared absolutely).
fn max_difference(a: &[f32], b: &[f32]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(&x, &y)| (x as f64 - y as f64).abs() / (y.abs() as f64).max(1e-3))
        .fold(0.0, f64::max)
}

/// What one hand-written variant needs to be run and checked.
trait Variant {
    fn eval(&mut self, batch: &SignalBatch);
    fn terms(&self) -> &[f32];
    fn total(&self) -> &[f32];
}

impl Variant for HandFused {
    fn eval(&mut self, batch: &SignalBatch) {
        HandFused::eval(self, batch.as_slice());
    }
    fn terms(&self) -> &[f32] {
        &self.out.terms
    }
    fn total(&self) -> &[f32] {
        &self.out.total
    }
}

impl Variant for HandColumns {
    fn eval(&mut self, batch: &SignalBatch) {
        HandColumns::eval(self, batch.as_slice());
    }
    fn terms(&self) -> &[f32] {
        &self.out.terms
    }
    fn total(&self) -> &[f32] {
        &self.out.total
    }
}

/// Every hand-written variant, by name: fused and column loops, each built
/// for the baseline x86-64 target and, where the CPU has them, AVX2 and FMA.
fn variants(layout: &Layout) -> Vec<(String, Box<dyn Variant>)> {
    let mut out: Vec<(String, Box<dyn Variant>)> = Vec::new();
    for isa in Isa::available() {
        out.push((
            format!("hand-written fused loop ({})", isa.name()),
            Box::new(HandFused::new(layout.clone(), N_ENVS, isa)),
        ));
        out.push((
            format!("hand-written column loops ({})", isa.name()),
            Box::new(HandColumns::new(layout.clone(), N_ENVS, isa)),
        ));
    }
    out
}

/// Runs the evaluator and every variant over the batches as consecutive
/// steps from zero history and panics unless all agree on every term and
/// total of every env after the first step (which sets the potentials the
/// hand-written variants start without): a baseline that computes something
/// else measures nothing.
fn assert_agreement(
    program: &pbrsc_lang::ir::Program,
    schema: &Schema,
    layout: &Layout,
    batches: &[SignalBatch],
) {
    let mut evaluator = Evaluator::new(program, schema, N_ENVS).expect("the bench's program");
    evaluator.reset_all(&SignalBatch::new(schema, N_ENVS));
    let mut variants = variants(layout);
    for (step, batch) in batches.iter().enumerate() {
        let want = evaluator.eval(batch);
        for (name, v) in variants.iter_mut() {
            v.eval(batch);
            if step == 0 {
                continue;
            }
            let (terms, total) = (
                max_difference(v.terms(), want.terms),
                max_difference(v.total(), want.total),
            );
            assert!(
                terms.max(total) < 1e-5,
                "{name} disagrees with the evaluator at step {step}: terms {terms:.1e}, total {total:.1e} (relative)"
            );
        }
    }
}

fn main() {
    let peers = std::env::args().any(|a| a == "--peers");
    let schema = humanoid();
    let options = CompileOptions {
        shaping: Some(Shaping::Potential),
        ..CompileOptions::default()
    };
    let compiled =
        compile_file(Path::new("specs/shaped.reward"), &options).unwrap_or_else(|f| panic!("{f}"));
    let layout = Layout::new(&schema).unwrap_or_else(|e| panic!("{e}"));
    let mut rng = ChaCha8Rng::seed_from_u64(2023);
    let batches: Vec<SignalBatch> = (0..4)
        .map(|_| batch::random_batch(&mut rng, N_ENVS, 0.01))
        .collect();
    assert_agreement(&compiled.program, &schema, &layout, &batches);
    // `cargo test` runs the binary without `--bench`: the agreement is the test.
    if !std::env::args().any(|a| a == "--bench") {
        println!("eval bench check: the compiled evaluator and the hand loops agree on 4 batches");
        return;
    }
    let (start, batch) = (&batches[0], &batches[1]);

    let min_sample = Duration::from_millis(200);
    let mut evaluator = Evaluator::new(&compiled.program, &schema, N_ENVS).expect("program");
    evaluator.reset_all(start);
    let compiled_time = timing::median_time(9, min_sample, || {
        black_box(evaluator.eval(black_box(batch)));
    });
    let backend = evaluator.backend();
    // Two tasks in a pool of two threads (the physics' split in training).
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("a pool of 2 threads");
    evaluator.set_threads(2);
    let two_threads = pool.install(|| {
        timing::median_time(9, min_sample, || {
            black_box(evaluator.eval(black_box(batch)));
        })
    });
    evaluator.set_threads(1);
    evaluator.use_kernels();
    let kernels_time = timing::median_time(9, min_sample, || {
        black_box(evaluator.eval(black_box(batch)));
    });
    if peers {
        println!("peers compiled {:.9}", compiled_time.as_secs_f64());
        println!("peers compiled_2 {:.9}", two_threads.as_secs_f64());
        return;
    }
    let hand: Vec<(String, Duration)> = variants(&layout)
        .into_iter()
        .map(|(name, mut v)| {
            v.eval(start);
            let t = timing::median_time(9, min_sample, || {
                v.eval(black_box(batch));
                black_box(v.total());
            });
            (name, t)
        })
        .collect();
    let mut walker = TreeWalker::new(&compiled.checked, Some(Shaping::Potential), N_ENVS);
    walker.reset_all(start);
    let tree_walk = timing::median_time(3, min_sample, || {
        black_box(walker.eval(black_box(batch)));
    });
    let compiled = Timed {
        compiled: &compiled,
        backend,
        time: compiled_time,
        two_threads,
        kernels: kernels_time,
    };
    report(&compiled, &hand, tree_walk);
    scheduled_constant(&schema, start, batch, compiled_time, min_sample);
}

/// What a curriculum on a constant costs: the evaluator compiles its code
/// again whenever the constant moves (once per iteration at most), and the
/// constant is a factor the code multiplies by instead of a folded number.
fn scheduled_constant(
    schema: &Schema,
    start: &SignalBatch,
    batch: &SignalBatch,
    plain: Duration,
    min_sample: Duration,
) {
    let text = std::fs::read_to_string("specs/shaped.reward").expect("the study's spec")
        + "\ncurriculum z_des = ramp(iteration, 0, 1000000, 0.9, 1)\n";
    let options = CompileOptions {
        shaping: Some(Shaping::Potential),
        ..CompileOptions::default()
    };
    let compiled = pbrsc_lang::compile_source("specs/shaped.reward", &text, &options)
        .unwrap_or_else(|f| panic!("{f}"));
    let mut evaluator = Evaluator::new(&compiled.program, schema, N_ENVS).expect("program");
    evaluator.reset_all(start);
    let eval = timing::median_time(9, min_sample, || {
        black_box(evaluator.eval(black_box(batch)));
    });
    let mut iteration = 0;
    let set = timing::median_time(9, min_sample, || {
        iteration += 1;
        evaluator.set_progress(pbrsc_lang::check::Progress {
            iterations: iteration,
            env_steps: 0,
        });
    });
    println!(
        "  a constant on a curriculum (z_des): eval {} ({:.2}x the plain spec's); set_progress \
         when it moves (a compilation, once an iteration at most) {} = {:.2} % of the 24 \
         evaluations of an iteration (its physics and update, not measured here, take far longer)",
        timing::pretty(eval),
        eval.as_secs_f64() / plain.as_secs_f64(),
        timing::pretty(set),
        100.0 * set.as_secs_f64() / (24.0 * eval.as_secs_f64())
    );
}

/// The compiled evaluator's times: on what `eval` runs by default, and on the kernels.
struct Timed<'a> {
    compiled: &'a pbrsc_lang::Compiled,
    backend: &'static str,
    time: Duration,
    /// The default backend, in two tasks on two threads.
    two_threads: Duration,
    kernels: Duration,
}

fn report(timed: &Timed, hand: &[(String, Duration)], tree_walk: Duration) {
    let compiled_time = timed.time;
    let ratio = |a: Duration, b: Duration| a.as_secs_f64() / b.as_secs_f64();
    let row = |name: &str, t: Duration| {
        let per_env = t.as_secs_f64() * 1e9 / N_ENVS as f64;
        println!(
            "  {name:<52} {:>10}  {per_env:>7.1} ns/env",
            timing::pretty(t)
        );
    };
    println!(
        "eval: specs/shaped.reward, PBRS variant, {N_ENVS} envs, {} terms, chunks of {} lanes, evaluator: {}",
        timed.compiled.program.terms().len(),
        pbrsc_eval::CHUNK,
        timed.backend
    );
    println!("  every hand-written variant agrees with the evaluator (asserted, 1e-5 relative)");
    row(
        &format!("compiled evaluator ({})", timed.backend),
        compiled_time,
    );
    row(
        &format!("compiled evaluator ({}), 2 threads", timed.backend),
        timed.two_threads,
    );
    let kernels = format!("compiled evaluator ({})", pbrsc_eval::kernel_isa());
    row(&format!("{kernels} kernels"), timed.kernels);
    for (name, t) in hand {
        row(name, *t);
    }
    row("tree-walking AST (per env, f64)", tree_walk);
    let (fastest, best) = hand
        .iter()
        .min_by_key(|(_, t)| *t)
        .expect("at least one hand-written variant");
    println!(
        "  compiled / fastest hand-written ({fastest}): {:.2}x   (goal: at most 1.25x)",
        ratio(compiled_time, *best)
    );
    println!(
        "  1 thread / 2 threads: {:.2}x",
        ratio(compiled_time, timed.two_threads)
    );
    println!(
        "  tree walk / compiled: {:.1}x   (goal: at least 8x)",
        ratio(tree_walk, compiled_time)
    );
}
