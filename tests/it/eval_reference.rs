//! Evaluator tests: against the reference interpreter, across resets, chunk
//! boundaries and saved states.

use crate::support::batch::random_batch;
use pbrsc_eval::Evaluator;
use pbrsc_eval::reference::TreeWalker;
use pbrsc_lang::{CompileOptions, compile_source};
use pbrsc_schema::{SignalBatch, humanoid};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn close(got: f32, want: f64, scale: f64) -> bool {
    (got as f64 - want).abs() <= 2e-5 * (want.abs() + scale)
}

const SHAPED: &str = include_str!("../../specs/shaped.reward");

/// Runs the compiled evaluator and the tree walker side by side over a
/// random trajectory with resets, comparing every term of every env.
fn compare_with_reference(
    text: &str,
    shaping: Option<pbrsc_lang::Shaping>,
    n_envs: usize,
    steps: usize,
) {
    compare_along(text, shaping, n_envs, steps, &Along::default());
}

/// How a comparison moves: an iteration every `iteration_steps` steps (the
/// progress both are told; 0: never), on the kernels instead of machine code.
#[derive(Default)]
struct Along {
    iteration_steps: usize,
    kernels: bool,
}

fn compare_along(
    text: &str,
    shaping: Option<pbrsc_lang::Shaping>,
    n_envs: usize,
    steps: usize,
    along: &Along,
) {
    let options = CompileOptions {
        shaping,
        ..CompileOptions::default()
    };
    let compiled =
        compile_source("specs/shaped.reward", text, &options).unwrap_or_else(|f| panic!("{f}"));
    let schema = humanoid();
    let mut evaluator = Evaluator::new(&compiled.program, &schema, n_envs).unwrap();
    let mut walker = TreeWalker::new(&compiled.checked, shaping, n_envs);
    if along.kernels {
        evaluator.use_kernels();
    }
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let first = random_batch(&mut rng, n_envs, 0.0);
    evaluator.reset_all(&first);
    walker.reset_all(&first);
    for step in 0..steps {
        if along.iteration_steps > 0 && step % along.iteration_steps == 0 {
            let progress = pbrsc_lang::check::Progress {
                iterations: (step / along.iteration_steps) as u64,
                env_steps: (step * n_envs) as u64,
            };
            evaluator.set_progress(progress);
            walker.set_progress(progress);
        }
        let batch = random_batch(&mut rng, n_envs, 0.15);
        let want = walker.eval(&batch);
        let got = evaluator.eval(&batch);
        for e in 0..n_envs {
            assert!(
                close(got.total[e], want.total[e], 1.0),
                "step {step} env {e}: total {} vs {}",
                got.total[e],
                want.total[e]
            );
        }
        let program = &compiled.program;
        for (t, (meta, def)) in program.terms().iter().zip(program.term_defs()).enumerate() {
            for e in 0..n_envs {
                let (g, w) = (got.terms[t * n_envs + e], want.terms[t * n_envs + e]);
                assert!(
                    close(g, w, def.weight.abs() * 1e-2),
                    "step {step} env {e} term {}: {g} vs {w}",
                    meta.name
                );
            }
        }
        let ended: Vec<usize> = (0..n_envs)
            .filter(|&e| batch.get(schema.lookup("done").unwrap(), 0, e) != 0.0)
            .collect();
        let fresh = random_batch(&mut rng, n_envs, 0.0);
        evaluator.reset(&ended, &fresh);
        walker.reset(&ended, &fresh);
    }
}

#[test]
fn every_variant_of_the_study_matches_the_reference_across_chunks_and_resets() {
    for shaping in [
        pbrsc_lang::Shaping::Direct,
        pbrsc_lang::Shaping::Potential,
        pbrsc_lang::Shaping::Off,
    ] {
        // 300 envs: two full chunks and a partial one.
        compare_with_reference(SHAPED, Some(shaping), 300, 6);
    }
}

#[test]
fn saved_state_resumes_exactly() {
    let compiled =
        compile_source("specs/shaped.reward", SHAPED, &CompileOptions::default()).unwrap();
    let schema = humanoid();
    let n = 70;
    let mut a = Evaluator::new(&compiled.program, &schema, n).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let batches: Vec<SignalBatch> = (0..6).map(|_| random_batch(&mut rng, n, 0.1)).collect();
    a.reset_all(&batches[0]);
    a.eval(&batches[1]);
    a.eval(&batches[2]);
    let saved = a.save_state();
    let mut b = Evaluator::new(&compiled.program, &schema, n).unwrap();
    b.load_state(&saved).unwrap();
    for batch in &batches[3..] {
        let want: Vec<f32> = a.eval(batch).terms.to_vec();
        assert_eq!(b.eval(batch).terms, &want[..]);
    }
}

#[test]
fn bad_states_are_errors_and_change_nothing() {
    let compiled =
        compile_source("specs/shaped.reward", SHAPED, &CompileOptions::default()).unwrap();
    let schema = humanoid();
    let mut a = Evaluator::new(&compiled.program, &schema, 4).unwrap();
    let saved = a.save_state();
    assert!(
        a.load_state(&saved[..saved.len() - 3])
            .unwrap_err()
            .to_string()
            .contains("truncated")
    );
    assert!(a.load_state(b"nonsense").is_err());
    let mut other = Evaluator::new(&compiled.program, &schema, 5).unwrap();
    assert!(
        other
            .load_state(&saved)
            .unwrap_err()
            .to_string()
            .contains("4 envs")
    );
    let drs = compile_source(
        "specs/shaped.reward",
        SHAPED,
        &CompileOptions {
            shaping: Some(pbrsc_lang::Shaping::Direct),
            ..CompileOptions::default()
        },
    )
    .unwrap();
    let mut drs_eval = Evaluator::new(&drs.program, &schema, 4).unwrap();
    assert!(
        drs_eval
            .load_state(&saved)
            .unwrap_err()
            .to_string()
            .contains("different reward program")
    );
}

/// States that start from a value (`from`), read in and outside their
/// definitions, with lags past the episode's age.
const STARTED: &str = "env humanoid
state ema = 0.5 * prev(ema) + 0.5 * z from z
state v_last = v from v
state slow = prev(slow, 3) + 1 from 10
reward smooth 1 ema
reward acc -0.01 sum(((v - prev(v_last)) / dt)^2)
reward slow 0.1 slow + prev(slow, 2)
";

#[test]
fn states_that_start_from_a_value_match_the_reference_across_resets() {
    compare_with_reference(STARTED, None, 70, 12);
}

/// Constants that curricula move, read directly, through `prev` (whose
/// history holds values made at an earlier progress), in a potential (its
/// reset code is compiled again too) and in a `state`.
const SCHEDULED: &str = "env humanoid
let clearance = 0.1 m
let band = 0.5 m
let k = 2
curriculum clearance = ramp(iteration, 1, 4, 0.5, 2)
curriculum band = step(env_step, 150, 1, 0.25)
curriculum k = ramp(iteration, 0, 6, 0, 1)
state lifted = prev(lifted) * 0.5 + (z - clearance) from z
reward near 1 exp(-((z - clearance) / band)^2)
reward lagged -0.1 (prev(z - clearance, 2) - (z - clearance))^2 / 1 m^2
reward memory 0.5 lifted / 1 m
potential level 2.0 -abs(z - clearance) * k / 1 m
";

#[test]
fn scheduled_constants_match_the_reference_as_progress_moves() {
    for kernels in [false, true] {
        let along = Along {
            iteration_steps: 3,
            kernels,
        };
        compare_along(SCHEDULED, None, 150, 24, &along);
    }
}

#[test]
fn a_state_from_a_value_reads_it_before_the_episode_has_a_past() {
    let compiled = compile_source("started.reward", STARTED, &CompileOptions::default()).unwrap();
    let schema = humanoid();
    let mut evaluator = Evaluator::new(&compiled.program, &schema, 1).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let first = random_batch(&mut rng, 1, 0.0);
    evaluator.reset_all(&first);
    let batch = random_batch(&mut rng, 1, 0.0);
    let out = evaluator.eval(&batch);
    let z = batch.get(schema.lookup("z").unwrap(), 0, 0);
    let dt = batch.get(schema.lookup("dt").unwrap(), 0, 0);
    let names: Vec<&str> = compiled
        .program
        .terms()
        .iter()
        .map(|t| t.name.as_str())
        .collect();
    let term = |name: &str| out.terms[names.iter().position(|n| *n == name).unwrap()];
    // The first step: the EMA is z itself (not half of it), the finite
    // difference against v itself is 0 (not v / dt), and `slow` is
    // 10 + 1 with `prev(slow, 2)` reading its start, 10.
    assert!(
        (term("smooth") - z * dt).abs() < 1e-6,
        "{} vs {}",
        term("smooth"),
        z * dt
    );
    assert_eq!(term("acc"), 0.0);
    assert!(
        (term("slow") - 0.1 * (11.0 + 10.0) * dt).abs() < 1e-5,
        "{}",
        term("slow")
    );
}
