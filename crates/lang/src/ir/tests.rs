//! IR tests: folding, sharing, dead terms, history, and the dump's stability.

use crate::driver::{CompileOptions, compile_source};
use crate::{Shaping, ir::Program};

fn program(body: &str) -> Program {
    program_with(body, None)
}

fn program_with(body: &str, shaping: Option<Shaping>) -> Program {
    let text = format!("env humanoid\n{body}");
    compile_source(
        "test.reward",
        &text,
        &CompileOptions {
            shaping,
            ..CompileOptions::default()
        },
    )
    .unwrap_or_else(|f| panic!("{f}"))
    .program
}

/// The node lines of the dump (without header and terms).
fn nodes(p: &Program) -> Vec<String> {
    p.dump()
        .lines()
        .filter(|l| l.starts_with('%'))
        .map(str::to_string)
        .collect()
}

#[test]
fn constants_fold_and_simplify() {
    let cases = [
        (
            "z * (2 + 3)",
            vec!["%0 = load z : scalar", "%1 = mul %0, 5 : scalar"],
        ),
        (
            "z / 4",
            vec!["%0 = load z : scalar", "%1 = mul %0, 0.25 : scalar"],
        ),
        (
            "z^2 + 0",
            vec!["%0 = load z : scalar", "%1 = square %0 : scalar"],
        ),
        (
            "2 * (3 * z)",
            vec!["%0 = load z : scalar", "%1 = mul %0, 6 : scalar"],
        ),
        ("-(-z)", vec!["%0 = load z : scalar"]),
        (
            "exp(-z^2 / 0.5)",
            vec![
                "%0 = load z : scalar",
                "%1 = square %0 : scalar",
                "%2 = mul %1, -2 : scalar",
                "%3 = exp %2 : scalar",
            ],
        ),
        (
            "if 1 > 0 then z else v.x * 1 s",
            vec!["%0 = load z : scalar"],
        ),
        ("z * 1 + 0 * v.x * 1 s", vec!["%0 = load z : scalar"]),
        ("sum(q[0..2] * 0 m/rad) + z", vec!["%0 = load z : scalar"]),
    ];
    for (expr, want) in cases {
        let p = program(&format!("reward r 1 {expr}"));
        assert_eq!(nodes(&p), want, "{expr}");
    }
}

#[test]
fn a_constant_let_is_folded_into_its_uses() {
    let p = program("let σ = 0.25\nlet k = 2 * σ\nreward r 1 exp(-z^2 / k)");
    assert_eq!(nodes(&p)[2], "%2 = mul %1, -2 : scalar");
}

#[test]
fn subexpressions_are_shared_across_terms() {
    let p = program(
        "reward a 1 sum(tau^2)\nreward b 2 sqrt(sum(τ^2)) + z * 1 N\nreward c 3 q[L.knee] + q[3]",
    );
    let dump = p.dump();
    assert_eq!(dump.matches("load tau").count(), 1, "{dump}");
    assert_eq!(dump.matches("sum %").count(), 1, "{dump}");
    // `q[L.knee]` is `q[3]`: one load, added to itself.
    assert!(
        dump.contains("%6 = load q[L.knee] : scalar\n%7 = add %6, %6"),
        "{dump}"
    );
}

#[test]
fn unused_work_and_zero_weights_leave_no_trace() {
    let p = program("let unused = sum(qd^2)\nreward a 0 sum(tau^2)\nreward b 1 z");
    assert_eq!(p.terms().len(), 1);
    assert_eq!(nodes(&p), ["%0 = load z : scalar"]);
}

#[test]
fn nested_prev_looks_further_back() {
    let p = program("reward r 1 sum(prev(prev(a), 2))");
    assert_eq!(nodes(&p)[1], "%1 = prev %0, 3 : vec10");
}

#[test]
fn shaping_variants_lower_shape_terms_to_their_form() {
    let body = "reward base 1 z\nshape s (direct 5, potential 2) v.x";
    let meta = |shaping| {
        let p = program_with(body, Some(shaping));
        let defs: Vec<f64> = p.term_defs().iter().map(|d| d.weight).collect();
        (p.terms().to_vec(), defs)
    };
    let (terms, weights) = meta(Shaping::Direct);
    assert_eq!(terms[1].form, crate::check::Form::Reward);
    assert!(!terms[1].baseline && terms[0].baseline);
    assert_eq!(weights, [1.0, 5.0]);
    let (terms, weights) = meta(Shaping::Potential);
    assert_eq!(terms[1].form, crate::check::Form::Potential);
    assert_eq!(weights, [1.0, 2.0]);
    assert_eq!(meta(Shaping::Off).0.len(), 1);
}

#[test]
fn fingerprints_are_stable_and_sensitive() {
    let a = program("reward r 1 z");
    let b = program("# a comment changes nothing\nreward r 1 z");
    let c = program("reward r 2 z");
    assert_eq!(a.fingerprint(), b.fingerprint());
    assert_ne!(a.fingerprint(), c.fingerprint());
    assert_eq!(a.fingerprint().len(), 16);
    assert!(a.fingerprint().chars().all(|c| c.is_ascii_hexdigit()));
}

#[test]
fn signals_read_lists_loads_dt_and_done() {
    let p = program("reward r 1 z\npotential p 1 v.x");
    let schema = pbrsc_schema::humanoid();
    let names: Vec<&str> = p
        .signals_read()
        .iter()
        .map(|&s| schema.signal(s).name)
        .collect();
    assert_eq!(names, ["z", "v", "dt", "done"]);
}

#[test]
fn a_scheduled_constant_is_a_factor_leaf_that_nothing_folds() {
    let p = program(
        "let z_des = 0.62 m\n\
         curriculum z_des = ramp(iteration, 0, 100, 0.5, 1)\n\
         reward height 1 (z - z_des) * 2 / 1 m",
    );
    assert_eq!(
        nodes(&p),
        [
            "%0 = factor z_des : scalar",
            "%1 = mul %0, 0.62 : scalar",
            "%2 = load z : scalar",
            "%3 = sub %2, %1 : scalar",
            "%4 = mul %3, 2 : scalar",
        ]
    );
    assert!(
        p.dump()
            .contains("constant z_des = 0.62, times ramp(iteration, 0, 100, 0.5, 1)"),
        "{}",
        p.dump()
    );
    assert_eq!(p.params().len(), 1);
    // Unscheduled, the same `let` folds away.
    let folded = program("let z_des = 0.62 m\nreward height 1 (z - z_des) * 2 / 1 m");
    assert!(nodes(&folded).iter().all(|l| !l.contains("factor")));
    // The schedule changes the program: checkpoints of the two differ.
    assert_ne!(p.fingerprint(), folded.fingerprint());
}
