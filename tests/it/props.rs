//! Property tests: the parser and checker never panic on random or mutated
//! input, and the optimised evaluator agrees with the reference interpreter
//! on random well-typed expressions. Seeded, with modest case counts.

use pbrsc::eval::Evaluator;
use pbrsc::eval::reference::TreeWalker;
use pbrsc::schema::{SignalBatch, SignalId, humanoid};
use pbrsc::{CompileOptions, compile_source};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn config(cases: u32) -> Config {
    Config {
        cases,
        rng_seed: RngSeed::Fixed(0x5eed_2023),
        failure_persistence: None,
        ..Config::default()
    }
}

const TOKENS: &[&str] = &[
    "env",
    "humanoid",
    "reward",
    "potential",
    "shape",
    "let",
    "include",
    "\"nope.reward\"",
    "=",
    "(",
    ")",
    "[",
    "]",
    ",",
    ".",
    "..",
    "+",
    "-",
    "*",
    "/",
    "^",
    "<",
    "<=",
    "==",
    "!=",
    "if",
    "then",
    "else",
    "and",
    "or",
    "not",
    "q",
    "v",
    "z",
    "a",
    "τ",
    "σ",
    "ω",
    "cmd",
    "xy",
    "yaw",
    "L",
    "knee",
    "L.knee",
    "exp",
    "sum",
    "mean",
    "prev",
    "sqexp",
    "min",
    "max",
    "clamp",
    "1",
    "0",
    "2.5",
    "1e999",
    "-1e-3",
    "10",
    "#c\n",
    "\n",
    "direct",
    "shaping",
    "gamma_s",
    "only_positive",
    "scale_by_dt",
    "except",
    "true",
    "false",
    "🙂",
    "\u{0}",
    "\"",
    "x",
    "failed",
    "done",
];

fn random_batch(rng: &mut ChaCha8Rng, n_envs: usize) -> SignalBatch {
    let schema = humanoid();
    let mut b = SignalBatch::new(&schema, n_envs);
    for (i, s) in schema.signals.iter().enumerate() {
        let id = SignalId(i as u32);
        for c in 0..schema.width(id) {
            for e in 0..n_envs {
                let v = match s.name {
                    "failed" | "timeout" | "done" => 0.0,
                    "dt" => 0.01,
                    _ => rng.random_range(-2.0..2.0),
                };
                b.set(id, c, e, v);
            }
        }
    }
    b
}

/// Compiles `text`; if it compiles, runs the evaluator and the reference on
/// one step (neither may panic).
fn compile_and_run(name: &str, text: &str) {
    let Ok(compiled) = compile_source(name, text, &CompileOptions::default()) else {
        return;
    };
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let batch = random_batch(&mut rng, 3);
    let mut evaluator = Evaluator::new(&compiled.program, &humanoid(), 3).unwrap();
    evaluator.reset_all(&batch);
    evaluator.eval(&batch);
    let mut walker = TreeWalker::new(&compiled.checked, None, 3);
    walker.reset_all(&batch);
    walker.eval(&batch);
}

const SPECS: [(&str, &str); 5] = [
    (
        "specs/baseline.reward",
        include_str!("../../specs/baseline.reward"),
    ),
    (
        "specs/shaped.reward",
        include_str!("../../specs/shaped.reward"),
    ),
    ("specs/pbrs.reward", include_str!("../../specs/pbrs.reward")),
    (
        "examples/gait.reward",
        include_str!("../../examples/gait.reward"),
    ),
    (
        "examples/stand.reward",
        include_str!("../../examples/stand.reward"),
    ),
];

/// One edit of a text: where (a fraction of its length), what, and a token to insert.
fn mutate(text: &str, edits: &[(f64, u8, &str)]) -> String {
    let mut chars: Vec<char> = text.chars().collect();
    for &(at, op, token) in edits {
        let i = ((at * chars.len() as f64) as usize).min(chars.len());
        let end = (i + 1 + (op as usize % 7)).min(chars.len());
        match op % 4 {
            0 => {
                chars.drain(i..end);
            }
            1 => {
                chars.splice(i..i, token.chars());
            }
            2 => {
                let copy: Vec<char> = chars[i..end].to_vec();
                chars.splice(i..i, copy);
            }
            _ => {
                if i < chars.len() {
                    chars[i] = token.chars().next().unwrap_or(' ');
                }
            }
        }
    }
    chars.into_iter().collect()
}

proptest! {
    #![proptest_config(config(256))]

    #[test]
    fn token_soup_never_panics(tokens in prop::collection::vec(prop::sample::select(TOKENS), 0..60)) {
        compile_and_run("soup.reward", &tokens.join(" "));
    }

    #[test]
    fn arbitrary_text_never_panics(text in "\\PC{0,120}") {
        compile_and_run("text.reward", &text);
    }

    #[test]
    fn mutated_specs_never_panic(
        spec in 0..SPECS.len(),
        edits in prop::collection::vec((0.0..1.0f64, any::<u8>(), prop::sample::select(TOKENS)), 1..6),
    ) {
        let (name, text) = SPECS[spec];
        compile_and_run(name, &mutate(text, &edits));
    }
}

/// Scalar expressions over every kind of signal, operator and builtin, kept
/// bounded (no division by values near 0, no logs) so f32 and f64 agree.
fn scalar_expr() -> impl Strategy<Value = String> {
    let leaf = prop::sample::select(vec![
        "z",
        "v.x",
        "v.y",
        "ω.z",
        "cmd.yaw",
        "q[L.knee]",
        "q[3]",
        "a[0]",
        "phase",
        "0.5",
        "2",
        "-1.5",
        "prev(z)",
        "prev(v.x, 2)",
        "sum(q)",
        "mean(a)",
        "norm(v)",
        "max(q)",
        "min(g)",
        "sum(prev(a) * 2)",
        "sum(q[knee])",
        "mean(cmd.xy)",
        "sum(contact)",
        "pi",
    ])
    .prop_map(str::to_string);
    leaf.prop_recursive(4, 24, 3, |inner| {
        prop_oneof![
            (
                inner.clone(),
                prop::sample::select(vec!["+", "-", "*"]),
                inner.clone()
            )
                .prop_map(|(a, op, b)| format!("({a} {op} {b})")),
            inner.clone().prop_map(|a| format!("-({a})")),
            inner.clone().prop_map(|a| format!("abs({a})")),
            inner.clone().prop_map(|a| format!("exp(-abs({a}))")),
            inner.clone().prop_map(|a| format!("sqexp({a}, 0.7)")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("max({a}, {b})")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("min({a}, {b}, 1)")),
            inner.clone().prop_map(|a| format!("clamp({a}, -1, 1)")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a} / (1 + abs({b})))")),
            (inner.clone(), inner.clone(), inner.clone())
                .prop_map(|(c, a, b)| format!("(if {c} < 0.25 then {a} else {b})")),
            inner.clone().prop_map(|a| format!("prev({a})")),
            inner.clone().prop_map(|a| format!("sum(q * {a})")),
            inner.clone().prop_map(|a| format!("mean(max(a - {a}, 0))")),
            inner.prop_map(|a| format!("sum([{a}, v.z, {a} * 2])")),
        ]
    })
}

proptest! {
    #![proptest_config(config(48))]

    #[test]
    fn optimised_evaluator_matches_the_reference(reward in scalar_expr(), potential in scalar_expr()) {
        // The potential may not read the action: swap it for joint velocities.
        let potential = potential.replace("a[0]", "qd[0]").replace("(a", "(qd").replace("prev(a)", "prev(qd)");
        let text = format!("env humanoid\nreward r 1.5 {reward}\nreward s -2 {reward} * z\npotential p 3 {potential}\n");
        let compiled = compile_source("random.reward", &text, &CompileOptions::default());
        prop_assume!(compiled.is_ok(), "does not compile (prev deeper than the limit)");
        let compiled = compiled.unwrap();
        let n_envs = 130; // crosses a chunk boundary
        let mut evaluator = Evaluator::new(&compiled.program, &humanoid(), n_envs).unwrap();
        let mut walker = TreeWalker::new(&compiled.checked, None, n_envs);
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let first = random_batch(&mut rng, n_envs);
        evaluator.reset_all(&first);
        walker.reset_all(&first);
        for step in 0..5 {
            let batch = random_batch(&mut rng, n_envs);
            let want = walker.eval(&batch);
            let got = evaluator.eval(&batch);
            for (i, (&g, &w)) in got.terms.iter().zip(&want.terms).enumerate() {
                prop_assert!(
                    (g as f64 - w).abs() <= 1e-3 * (1.0 + w.abs()),
                    "step {step}, term {}, env {}: {g} vs {w}\n{text}", i / n_envs, i % n_envs
                );
            }
            if step == 2 {
                let some: Vec<usize> = (0..n_envs).step_by(3).collect();
                let fresh = random_batch(&mut rng, n_envs);
                evaluator.reset(&some, &fresh);
                walker.reset(&some, &fresh);
            }
        }
    }
}
