//! Evaluator tests: against the reference interpreter, across resets, chunk
//! boundaries and saved states.

use super::reference::TreeWalker;
use super::*;
use crate::driver::{CompileOptions, compile_source};
use crate::schema::humanoid;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Random but plausible signals: flags are 0/1, everything else spread over
/// a range where the study's kernels are neither 0 nor 1.
fn random_batch(rng: &mut ChaCha8Rng, n_envs: usize, done_rate: f64) -> SignalBatch {
    let schema = humanoid();
    let mut batch = SignalBatch::new(&schema, n_envs);
    for (i, s) in schema.signals.iter().enumerate() {
        let id = SignalId(i as u32);
        for c in 0..schema.width(id) {
            for e in 0..n_envs {
                let v = match s.name {
                    "failed" | "timeout" | "done" => 0.0,
                    "dt" => 0.01,
                    "q_lo" => -1.0 - rng.random::<f32>(),
                    "q_hi" => 1.0 + rng.random::<f32>(),
                    "tau_max" => 30.0 + 100.0 * rng.random::<f32>(),
                    "tau" => rng.random_range(-150.0..150.0),
                    _ => rng.random_range(-1.5..1.5),
                };
                batch.set(id, c, e, v);
            }
        }
    }
    let (failed, timeout, done) = (
        schema.lookup("failed").unwrap(),
        schema.lookup("timeout").unwrap(),
        schema.lookup("done").unwrap(),
    );
    for e in 0..n_envs {
        if rng.random_bool(done_rate) {
            let by_failure = rng.random_bool(0.5);
            batch.set(if by_failure { failed } else { timeout }, 0, e, 1.0);
            batch.set(done, 0, e, 1.0);
        }
    }
    batch
}

fn close(got: f32, want: f64, scale: f64) -> bool {
    (got as f64 - want).abs() <= 2e-5 * (want.abs() + scale)
}

const SHAPED: &str = include_str!("../../specs/shaped.reward");

/// Runs the compiled evaluator and the tree walker side by side over a
/// random trajectory with resets, comparing every term of every env.
fn compare_with_reference(
    text: &str,
    shaping: Option<crate::Shaping>,
    n_envs: usize,
    steps: usize,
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
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let first = random_batch(&mut rng, n_envs, 0.0);
    evaluator.reset_all(&first);
    walker.reset_all(&first);
    for step in 0..steps {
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
        for (t, term) in walker.terms().iter().enumerate() {
            for e in 0..n_envs {
                let (g, w) = (got.terms[t * n_envs + e], want.terms[t * n_envs + e]);
                assert!(
                    close(g, w, term.weight.abs() * 1e-2),
                    "step {step} env {e} term {}: {g} vs {w}",
                    term.name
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
        crate::Shaping::Direct,
        crate::Shaping::Potential,
        crate::Shaping::Off,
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
            .0
            .contains("truncated")
    );
    assert!(a.load_state(b"nonsense").is_err());
    let mut other = Evaluator::new(&compiled.program, &schema, 5).unwrap();
    assert!(other.load_state(&saved).unwrap_err().0.contains("4 envs"));
    let drs = compile_source(
        "specs/shaped.reward",
        SHAPED,
        &CompileOptions {
            shaping: Some(crate::Shaping::Direct),
            ..CompileOptions::default()
        },
    )
    .unwrap();
    let mut drs_eval = Evaluator::new(&drs.program, &schema, 4).unwrap();
    assert!(
        drs_eval
            .load_state(&saved)
            .unwrap_err()
            .0
            .contains("different reward program")
    );
}

#[test]
fn the_study_programs_registers_fit_in_l1() {
    // A chunk's working set is its register file; it must stay in a 32 KiB L1.
    let compiled =
        compile_source("specs/shaped.reward", SHAPED, &CompileOptions::default()).unwrap();
    let roots: Vec<_> = compiled
        .program
        .term_defs()
        .iter()
        .map(|d| d.value)
        .collect();
    let code = codegen::generate(&compiled.program, &roots, false);
    let bytes = code.n_regs * CHUNK * std::mem::size_of::<f32>();
    assert!(
        bytes <= 32 << 10,
        "{} registers of {CHUNK} lanes: {bytes} bytes",
        code.n_regs
    );
}

#[test]
fn every_instruction_set_gives_bit_identical_rewards() {
    // The kernels use no fused multiply-add and no approximation, so the AVX2
    // build of the kernels must equal the baseline build bit for bit.
    if Isa::detect() == Isa::Baseline {
        return; // nothing else to compare on this CPU
    }
    let compiled =
        compile_source("specs/shaped.reward", SHAPED, &CompileOptions::default()).unwrap();
    let schema = humanoid();
    let n = 300;
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let batches: Vec<SignalBatch> = (0..4).map(|_| random_batch(&mut rng, n, 0.1)).collect();
    let mut wide = Evaluator::new(&compiled.program, &schema, n).unwrap();
    let mut baseline = Evaluator::new(&compiled.program, &schema, n).unwrap();
    baseline.isa = Isa::Baseline;
    wide.reset_all(&batches[0]);
    baseline.reset_all(&batches[0]);
    for batch in &batches[1..] {
        let want: Vec<u32> = baseline
            .eval(batch)
            .terms
            .iter()
            .map(|x| x.to_bits())
            .collect();
        let got: Vec<u32> = wide.eval(batch).terms.iter().map(|x| x.to_bits()).collect();
        assert_eq!(got, want);
    }
}
