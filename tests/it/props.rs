//! Property tests: the parser and checker never panic on random or mutated
//! input, and the optimised evaluator agrees with the reference interpreter
//! on random well-typed expressions. Seeded, with modest case counts.

use pbrsc_eval::Evaluator;
use pbrsc_eval::reference::TreeWalker;
use pbrsc_lang::{CompileOptions, compile_source};
use pbrsc_schema::{SignalBatch, humanoid};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use rand::SeedableRng;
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
    "state",
    "fn",
    "m",
    "s",
    "rad",
    "N",
    "m/s",
    "^2",
    "0.5 m",
    "force",
    "foot_vel",
    "foot_pos",
    "heading",
    "L.foot",
    "foot",
    "thigh",
    ".z",
    "q_default",
    "atan2",
    "erf",
    "asin",
    "%",
    "mod",
    "acos",
    "wrap",
    "any",
    "all",
    "acc",
    "prev(acc)",
    "f(x)",
    "x",
];

fn random_batch(rng: &mut ChaCha8Rng, n_envs: usize) -> SignalBatch {
    crate::support::batch::random_batch(rng, n_envs, 0.0)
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
    // Every leaf is a pure number, so that any combination checks clean.
    let leaf = prop::sample::select(vec![
        "z / 1 m",
        "v.x * 1 s/m",
        "v.y * 1 s/m",
        "ω.z * 1 s/rad",
        "cmd.yaw * 1 s/rad",
        "q[L.knee] / 1 rad",
        "q[3] / 1 rad",
        "a[0] / 1 rad",
        "phase",
        "0.5",
        "2",
        "-1.5",
        "prev(z) / 1 m",
        "prev(v.x, 2) * 1 s/m",
        "sum(q) / 1 rad",
        "mean(a) / 1 rad",
        "norm(v) * 1 s/m",
        "max(q) / 1 rad",
        "min(g)",
        "sum(prev(a) * 2) / 1 rad",
        "sum(q[knee]) / 1 rad",
        "mean(cmd.xy) * 1 s/m",
        "sum(contact)",
        "pi",
        "wrap(heading * 3) / 1 rad",
        "atan2(v.y, v.x) / 1 rad",
        "erf(g.x)",
        "asin(clamp(g.x, -1, 1)) / 1 rad",
        "mod(v.x * 1 s/m, 0.7)",
        "(z / 1 m - 0.2) % -0.3",
        "acos(clamp(-g.z, -1, 1)) / 1 rad",
        "any(force[foot].z > 1 N)",
        "sum(force[foot].z) / 100 N",
        "max(foot_vel.z) * 1 s/m",
        "sum(sqrt(force[L.foot].x^2 + force[L.foot].y^2)) / 1 N",
        "all(contact)",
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
            inner.clone().prop_map(|a| format!("sum(q * {a}) / 1 rad")),
            inner
                .clone()
                .prop_map(|a| format!("mean(max(a / 1 rad - {a}, 0))")),
            inner.prop_map(|a| format!("sum([{a}, v.z * 1 s/m, {a} * 2])")),
        ]
    })
}

proptest! {
    #![proptest_config(config(48))]

    #[test]
    fn optimised_evaluator_matches_the_reference(reward in scalar_expr(), potential in scalar_expr()) {
        // The potential may not read the action: swap it for joint positions.
        let potential = potential.replace("a[0]", "q[0]").replace("mean(a)", "mean(q)").replace("prev(a)", "prev(q)").replace("max(a /", "max(q /");
        // A user function and a state (a discounted sum of the reward) run too.
        let text = format!(
            "env humanoid\nfn twice(x) = 2 * x\nstate acc = 0.5 * prev(acc) + {reward}\n\
             reward r 1.5 {reward}\nreward s -2 twice({reward}) * z\nreward t 1 acc + prev(acc, 2)\n\
             potential p 3 {potential}\n"
        );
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
