//! The evaluator's internals: the register file's size and the two
//! instruction-set builds of the kernels. Its behaviour against the
//! reference interpreter is tested in tests/it/eval_reference.rs.

use super::*;
use pbrsc_lang::Shaping;
use pbrsc_lang::diag::Code as DiagCode;
use pbrsc_lang::driver::{CompileOptions, compile_source};
use pbrsc_schema::humanoid;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

// The one random-batch helper, shared with the integration tests.
#[path = "../../../tests/it/support/batch.rs"]
mod batch;
use batch::random_batch;

const SHAPED: &str = include_str!("../../../specs/shaped.reward");
/// Where it is, so that its includes resolve from any working directory.
const SHAPED_PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../specs/shaped.reward");

/// The register code of the study's reward (its default, PBRS form).
pub(crate) fn study_code() -> Code {
    let compiled = compile_source(SHAPED_PATH, SHAPED, &CompileOptions::default()).unwrap();
    let roots: Vec<_> = compiled
        .program
        .term_defs()
        .iter()
        .map(|d| d.value)
        .collect();
    codegen::generate(&compiled.program, &roots, false, &[])
}

#[test]
fn the_study_programs_registers_fit_in_l1() {
    // A chunk's working set is its register file; it must stay in a 32 KiB L1.
    let code = study_code();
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
    let compiled = compile_source(SHAPED_PATH, SHAPED, &CompileOptions::default()).unwrap();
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

/// Every operation the native code generator has a form of, with values
/// kept live across terms (so registers are spilled), values one term
/// computes late and the next term it is interleaved with needs early
/// (`shared`, `live`), and history.
const EVERY_NATIVE_OP: &str = r#"
env humanoid
let s = q_lo + q_hi
reward arithmetic 1.0  sum(sign(g) + abs(g) - g * g / (1 + abs(g))) + sqrt(abs(g.x)) + floor(g.y * 3)
reward reductions 1.0  max(g) + min(g) + prod(g) + min(g.x, g.y, 0.3) + max(g.x, -g.y)
reward logic      1.0  (if g.x < g.y then 1 else 0) + (g.x <= 0.1) + (g.z == g.z) + (g.x != 0) + (g.x > 0 and g.y > 0) + (g.x > 0 or not g.y > 0)
reward choice     1.0  select(failed, 2, exp(-g.x^2)) + exp(g.z * 100) + exp(-g.y * 200)
reward shared     1.0  sum(s * a) + sum(s * q)
reward live       1.0  sum(s * q) * sum(s * a) + sum((s - q) * (s + a)) * sum(s * s)
reward history    1.0  sum((a - 2 * prev(a) + prev(a, 2)) / 0.1)
reward angle      1.0  sum(wrap(q * 7) * q)
potential keep    1.0  exp(-(z - 0.62 m)^2 / 0.25 m^2)
"#;

/// Runs `program` over consecutive batches with resets on both the native
/// code and the kernels, and asserts the same terms and totals, bit for bit.
fn assert_native_matches_kernels(name: &str, program: &pbrsc_lang::ir::Program, n: usize) {
    let schema = humanoid();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let batches: Vec<SignalBatch> = (0..6).map(|_| random_batch(&mut rng, n, 0.1)).collect();
    let mut native = Evaluator::new(program, &schema, n).unwrap();
    assert_eq!(native.backend(), "generated AVX2 code", "{name}");
    let mut kernels = Evaluator::new(program, &schema, n).unwrap();
    kernels.use_kernels();
    native.reset_all(&batches[0]);
    kernels.reset_all(&batches[0]);
    for (step, batch) in batches[1..].iter().enumerate() {
        let same = |x: &f32, y: &f32| x.to_bits() == y.to_bits();
        let (want, got) = (kernels.eval(batch), native.eval(batch));
        for (i, (x, y)) in got.terms.iter().zip(want.terms).enumerate() {
            assert!(
                same(x, y),
                "{name}, n {n}, step {step}, term cell {i}: native {x}, kernels {y}"
            );
        }
        assert!(
            got.total.iter().zip(want.total).all(|(x, y)| same(x, y)),
            "{name}: totals"
        );
        let ended: Vec<usize> = (0..n).filter(|&e| e % 7 == step % 7).collect();
        native.reset(&ended, batch);
        kernels.reset(&ended, batch);
    }
}

#[test]
fn native_code_gives_the_kernels_results() {
    if !cfg!(target_arch = "x86_64") || Isa::detect() != Isa::Avx2 {
        return; // no native code on this CPU
    }
    let programs = every_program();
    let mut native_programs = 0;
    for (name, program) in &programs {
        let probe = Evaluator::new(program, &humanoid(), 8).unwrap();
        if probe.native.is_none() {
            continue; // an operation without a native form: the kernels run it
        }
        native_programs += 1;
        let (narrow, wide) = probe.native.as_ref().map(|n| n.spill_slots()).unwrap();
        assert!(wide.is_some(), "{name}: no code for blocks of 16 lanes");
        if name == "every op" {
            assert!(narrow > 0, "the every-op program should spill registers");
            assert!(
                wide > Some(narrow),
                "two vectors a value: fewer places, more spills"
            );
        }
        for n in [256, 264, 280, 300] {
            assert_native_matches_kernels(name, program, n);
        }
    }
    assert!(
        native_programs >= 10,
        "only {native_programs} programs ran natively"
    );
}

/// Every term and total over consecutive batches with resets, as bits, and
/// the state left at the end.
fn bits_over_steps(evaluator: &mut Evaluator, batches: &[SignalBatch]) -> (Vec<u32>, Vec<u8>) {
    let n = evaluator.n_envs();
    let mut bits = Vec::new();
    evaluator.reset_all(&batches[0]);
    for (step, batch) in batches[1..].iter().enumerate() {
        let rewards = evaluator.eval(batch);
        bits.extend(
            rewards
                .terms
                .iter()
                .chain(rewards.total)
                .map(|x| x.to_bits()),
        );
        let ended: Vec<usize> = (0..n).filter(|&e| e % 5 == step % 5).collect();
        evaluator.reset(&ended, batch);
    }
    (bits, evaluator.save_state())
}

/// The programs of `specs/` and `examples/` in every form (those for the
/// humanoid), and the every-op one.
fn every_program() -> Vec<(String, pbrsc_lang::ir::Program)> {
    let every_op = compile_source(
        "every_op.reward",
        EVERY_NATIVE_OP,
        &CompileOptions::default(),
    )
    .unwrap_or_else(|f| panic!("{f}"));
    let mut programs = vec![("every op".to_string(), every_op.program)];
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    for dir in ["specs", "examples"] {
        for entry in std::fs::read_dir(root.join(dir)).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_none_or(|e| e != "reward") {
                continue;
            }
            for shaping in [Shaping::Off, Shaping::Direct, Shaping::Potential] {
                let options = CompileOptions {
                    shaping: Some(shaping),
                    ..CompileOptions::default()
                };
                let compiled = match pbrsc_lang::compile_file(&path, &options) {
                    Ok(compiled) => compiled,
                    // A spec for a robot file's robot (examples/go2_walk.reward):
                    // only the pbrsc command's loader reads robot files, and
                    // tests/it runs those specs on their own robot's schema.
                    Err(f)
                        if f.diagnostics
                            .iter()
                            .all(|d| d.code == DiagCode::BadRobotFile) =>
                    {
                        continue;
                    }
                    Err(f) => panic!("{f}"),
                };
                programs.push((
                    format!("{} ({shaping:?})", path.display()),
                    compiled.program,
                ));
            }
        }
    }
    programs
}

#[test]
fn threaded_evaluation_gives_the_one_threads_results() {
    // Tasks split the chunks unevenly (1000 envs: 8 chunks, the last one
    // partial; 300: 3) and each writes its own lanes of every output, potential
    // and history column: any lane written by the wrong task, or read after
    // another task pushed it, changes a bit somewhere.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .unwrap();
    let schema = humanoid();
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let mut tried = 0;
    for (name, program) in every_program() {
        for n in [300, 1000] {
            let batches: Vec<SignalBatch> =
                (0..6).map(|_| random_batch(&mut rng, n, 0.1)).collect();
            let mut one = Evaluator::new(&program, &schema, n).unwrap();
            let want = bits_over_steps(&mut one, &batches);
            for threads in [2, 3] {
                let mut many = Evaluator::new(&program, &schema, n).unwrap();
                many.set_threads(threads);
                assert_eq!(many.threads(), threads);
                let got = pool.install(|| bits_over_steps(&mut many, &batches));
                assert!(
                    got.0 == want.0,
                    "{name}, {n} envs, {threads} threads: rewards differ"
                );
                assert!(
                    got.1 == want.1,
                    "{name}, {n} envs, {threads} threads: state differs"
                );
                tried += 1;
            }
        }
    }
    assert!(tried >= 40, "only {tried} comparisons");
}

#[test]
fn no_more_tasks_than_chunks() {
    let program = &every_program()[0].1;
    let mut evaluator = Evaluator::new(program, &humanoid(), CHUNK + 1).unwrap();
    evaluator.set_threads(8);
    assert_eq!(evaluator.threads(), 2);
    evaluator.set_threads(0);
    assert_eq!(evaluator.threads(), 1);
}

/// `min` and `max` with a constant, where a NaN rule or a tie rule would
/// show: the native code gives the kernels' bits on NaN and on zeros of
/// both signs, with the constant on either side and inside a chain of
/// arguments (and a reduction without one beside them), and a NaN argument
/// gives the other one (Rust's rule).
#[test]
fn min_and_max_with_a_constant_agree_on_nan_and_signed_zeros() {
    if !cfg!(target_arch = "x86_64") || Isa::detect() != Isa::Avx2 {
        return; // no native code on this CPU
    }
    const SPEC: &str = r#"
env humanoid
reward max_right  1.0  clamp(1 / max(g.x, 0), -1, 1)
reward max_left   1.0  clamp(1 / max(0, g.x), -1, 1)
reward min_right  1.0  clamp(1 / min(g.x, -0.0), -1, 1)
reward min_left   1.0  clamp(1 / min(0.5, g.x), -1, 1)
reward chain      1.0  clamp(1 / max(g.x, 0, g.y), -1, 1)
reward reduction  1.0  clamp(1 / min(g), -1, 1)
"#;
    let program = compile_source("extrema.reward", SPEC, &CompileOptions::default())
        .unwrap_or_else(|f| panic!("{f}"))
        .program;
    let schema = humanoid();
    let n = 64;
    let (g, dt) = (schema.lookup("g").unwrap(), schema.lookup("dt").unwrap());
    let edge = [-0.0, 0.0, f32::NAN, -1.0, 1.0, 0.5, -0.0, f32::NAN];
    let mut batch = SignalBatch::new(&schema, n);
    for e in 0..n {
        batch.set(g, 0, e, edge[e % edge.len()]);
        batch.set(g, 1, e, edge[(e / edge.len()) % edge.len()]);
        batch.set(g, 2, e, edge[(e + 3) % edge.len()]);
        // Terms are scaled by dt; 0 (the blank batch's) would hide them.
        batch.set(dt, 0, e, 1.0);
    }
    let mut native = Evaluator::new(&program, &schema, n).unwrap();
    assert_eq!(native.backend(), "generated AVX2 code");
    let mut kernels = Evaluator::new(&program, &schema, n).unwrap();
    kernels.use_kernels();
    native.reset_all(&batch);
    kernels.reset_all(&batch);
    let (want, got) = (kernels.eval(&batch), native.eval(&batch));
    for (i, (x, y)) in got.terms.iter().zip(want.terms).enumerate() {
        assert_eq!(
            x.to_bits(),
            y.to_bits(),
            "term {}, env {}: native {x}, kernels {y}",
            i / n,
            i % n
        );
    }
    // `1 / x` tells the zeros apart (clamped to ±1); which zero a tie of
    // `0` and `-0` gives, Rust leaves open. g.x is NaN in env 2.
    let at_nan: Vec<f32> = (0..4).map(|t| want.term(t)[2]).collect();
    assert_eq!(at_nan, [1.0, 1.0, -1.0, 1.0]);
}

#[test]
fn a_long_chain_of_lets_compiles_and_runs_without_deep_recursion() {
    // Each `let` is shallow, but together they make one deep IR chain.
    let mut body = String::from("env humanoid\nlet x0 = z\n");
    for i in 1..20_000 {
        body += &format!("let x{i} = x{} * 0.5 + v.x * 1 s\n", i - 1);
    }
    body += "reward r 1 x19999\n";
    let p = compile_source("chain.reward", &body, &CompileOptions::default())
        .unwrap()
        .program;
    let schema = pbrsc_schema::humanoid();
    let mut evaluator = crate::Evaluator::new(&p, &schema, 2).unwrap();
    let batch = pbrsc_schema::SignalBatch::new(&schema, 2);
    evaluator.reset_all(&batch);
    assert_eq!(evaluator.eval(&batch).total, [0.0, 0.0]);
}
