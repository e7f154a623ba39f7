//! Checker tests: data-driven (spec text in, codes or shapes out).

use super::*;
use crate::diag::Code;
use crate::source::SourceId;
use crate::syntax::parse;
use pbrsc_schema::{Layout, SignalDef, SignalKind};

/// Parses and checks one file against `schema` (the humanoid when `None`).
fn run(text: &str, schema: Option<&Schema>) -> (Option<CheckedSpec>, Vec<Diagnostic>) {
    let (file, mut diagnostics) = parse(SourceId(0), text);
    let input = Input {
        items: file.items.iter().collect(),
        broken: file.broken.iter().collect(),
        root: SourceId(0),
        locate: &|env| PathBuf::from(&env.name),
        robots: &no_robot_files,
    };
    let (spec, more) = match schema {
        Some(s) => check_against(&input, s),
        None => check(&input),
    };
    diagnostics.extend(more);
    (spec, diagnostics)
}

fn codes(text: &str) -> Vec<&'static str> {
    run(text, None).1.iter().map(|d| d.code.id()).collect()
}

fn spec(text: &str) -> CheckedSpec {
    let (spec, diagnostics) = run(text, None);
    spec.unwrap_or_else(|| panic!("{diagnostics:#?}"))
}

/// The type of `let x = EXPR`.
fn type_of(expr: &str) -> Ty {
    // `prod` multiplies units, so any mix of them is fine here.
    let s = spec(&format!("env humanoid\nlet x = {expr}\nreward r 1 prod(x)"));
    s.hir.get(s.lets[0].expr).ty
}

#[test]
fn selections_have_the_shapes_they_name() {
    let cases = [
        ("q", Ty::Vector(10)),
        ("q[L.knee]", Ty::Scalar),
        ("q[knee]", Ty::Vector(2)),
        ("q[left_knee]", Ty::Scalar),
        ("q[L]", Ty::Vector(5)),
        ("q[0..3]", Ty::Vector(3)),
        ("q[0, 5, L.ankle]", Ty::Vector(3)),
        ("cmd.xy", Ty::Vector(2)),
        ("cmd.yaw", Ty::Scalar),
        ("cmd[yaw]", Ty::Scalar),
        ("contact.L", Ty::Scalar),
        ("v.xy - cmd.xy", Ty::Vector(2)),
        ("(q_lo + q_hi) / 2", Ty::Vector(10)),
        ("[z, v.x, q[knee]]", Ty::Vector(4)),
        ("max(q, 0)", Ty::Vector(10)),
        ("max(q)", Ty::Scalar),
        ("prev(a, 2)", Ty::Vector(10)),
    ];
    for (expr, ty) in cases {
        assert_eq!(type_of(expr), ty, "{expr}");
    }
}

#[test]
fn greek_and_ascii_spellings_name_the_same_thing() {
    assert!(
        codes(
            "env humanoid\nlet σ = 0.5\nreward r 1 sum(tau^2) / sigma + sum(τ)^2\nreward s 1 omega.z + ω.x + π"
        )
        .is_empty()
    );
    assert_eq!(
        codes("env humanoid\nlet σ = 0.5\nlet sigma = 1\nreward r 1 σ * z"),
        ["E0016"]
    );
}

#[test]
fn constants_fold_in_the_checker_and_feed_weights_and_lags() {
    let s = spec(
        "env humanoid\nlet k = 2\nlet w = -k * 1e-3\nreward r (w * 10) sum((a - prev(a, k))^2)",
    );
    assert_eq!(s.terms[0].weights, TermWeights::One(-0.02));
    let (_, d) = run("env humanoid\nlet k = z\nreward r 1 sum(prev(a, k))", None);
    assert_eq!(d[0].code, Code::BadPrev);
}

#[test]
fn variants_pick_forms_and_weights() {
    let s = spec(
        "env humanoid\nreward base 2 z\npotential p 3 z\nshape s (direct 5, potential 0) z\nshape t 4 v.x\n",
    );
    let names = |shaping| -> Vec<(String, Form, f64, bool)> {
        s.variant(Some(shaping))
            .terms
            .into_iter()
            .map(|t| (t.name, t.form, t.weight, t.baseline))
            .collect()
    };
    let direct = names(Shaping::Direct);
    assert_eq!(
        direct,
        [
            ("base".into(), Form::Reward, 2.0, true),
            ("p".into(), Form::Potential, 3.0, false),
            ("s".into(), Form::Reward, 5.0, false),
            ("t".into(), Form::Reward, 4.0, false),
        ]
    );
    // A zero weight leaves the term out of that form only.
    let potential = names(Shaping::Potential);
    assert_eq!(potential.len(), 3);
    assert_eq!(potential[2], ("t".into(), Form::Potential, 4.0, false));
    assert_eq!(names(Shaping::Off).len(), 2);
    assert_eq!(s.variant(None).shaping, Shaping::DEFAULT);
}

#[test]
fn settings_are_read_with_the_reference_defaults() {
    let s = spec("env humanoid\nreward r 1 z");
    assert_eq!(s.settings, Settings::default());
    assert!(s.settings.scale_by_dt);
    assert_eq!(s.settings.gamma_s, 1.0);
    let s = spec(
        "env humanoid\nshaping = off\ngamma_s = 0.99\nscale_by_dt = false\nonly_positive = true except t\n\
         reward t -1 failed\nshape u 1 z",
    );
    assert_eq!(s.settings.shaping.map(|(s, _)| s), Some(Shaping::Off));
    assert_eq!(s.settings.gamma_s, 0.99);
    assert!(!s.settings.scale_by_dt);
    assert_eq!(s.settings.clip_exempt, ["t"]);
    let clipped: Vec<bool> = s
        .variant(Some(Shaping::Direct))
        .terms
        .iter()
        .map(|t| t.clipped)
        .collect();
    assert_eq!(clipped, [false, true]);
}

/// A schema of one scalar state, `x`: no `dt`, `done` or `phase`.
fn mini_schema() -> Schema {
    Schema {
        env: "mini",
        signals: vec![SignalDef {
            name: "x",
            aliases: &[],
            layout: Layout::Scalar,
            unit: "1",
            meaning: "a state",
            kind: SignalKind::State,
        }],
        bodies: vec![],
        joints: vec![],
    }
}

#[test]
fn a_schema_without_dt_or_done_rejects_what_needs_them() {
    let mini = mini_schema();
    let found = |text: &str| -> Vec<&str> {
        run(text, Some(&mini))
            .1
            .iter()
            .map(|d| d.code.id())
            .collect()
    };
    assert_eq!(found("env mini\nreward r 1 x"), ["E0029"]);
    assert_eq!(
        found("env mini\nscale_by_dt = false\npotential p 1 x"),
        ["E0029"]
    );
    assert!(found("env mini\nscale_by_dt = false\nreward r 1 x").is_empty());
}

#[test]
fn errors_do_not_cascade() {
    // One error per real problem: a broken `let` silences the uses of its name,
    // a failed operand silences the operation around it.
    assert_eq!(
        codes("env humanoid\nlet w = (1 +\nreward r 1 w * z"),
        ["E0001"]
    );
    assert_eq!(
        codes("env humanoid\nreward r 1 exp(sum(hieght * q) + 1)"),
        ["E0006"]
    );
    assert_eq!(codes("env\nreward r 1 hieght"), ["E0001"]);
}

#[test]
fn potentials_may_read_state_task_and_history_but_not_actions() {
    assert!(
        codes("env humanoid\npotential p 1 z\npotential c 1 cmd.x\npotential h 1 phase\npotential q 1 sum(prev(q)) + sum(qd) * 1 s").is_empty()
    );
    assert_eq!(codes("env humanoid\npotential p 1 sum(prev(a))"), ["E0018"]);
    assert_eq!(codes("env humanoid\npotential p 1 done"), ["E0018"]);
    assert!(codes("env humanoid\nreward p 1 sum(a) * done").is_empty());
}

#[test]
fn a_reduction_over_several_bodies_rows_asks_which_is_meant() {
    // Rows of two feet, three axes each: refused for every reduction.
    for f in ["norm", "sum", "mean", "prod", "min", "max", "any", "all"] {
        let spec = format!("env humanoid\nreward r 1 {f}(force[foot]) / 1 N");
        assert!(codes(&spec).contains(&"E0042"), "{f}: {:?}", codes(&spec));
    }
    // One axis of several bodies, one body's row, and the per-body idiom reduce as vectors do.
    for ok in [
        "sum(force[foot].z) / 1 N",
        "norm(force[L.foot]) / 1 N",
        "sum(sqrt(force[foot].x^2 + force[foot].y^2 + force[foot].z^2)) / 1 N",
    ] {
        let spec = format!("env humanoid\nreward r 1 {ok}");
        assert!(!codes(&spec).contains(&"E0042"), "{ok}: {:?}", codes(&spec));
    }
}

#[test]
fn asin_and_acos_take_numbers_and_give_radians() {
    assert!(codes("env humanoid\nreward r 1 acos(clamp(-g.z, -1, 1)) / 1 rad").is_empty());
    assert!(codes("env humanoid\nreward r 1 asin(g.x) / 1 rad").is_empty());
    // An angle is not their argument; their result is one.
    assert!(!codes("env humanoid\nreward r 1 asin(heading) / 1 rad").is_empty());
    assert!(codes("env humanoid\nreward r 1 acos(g.z) + z").contains(&"E0030"));
}

#[test]
fn the_remainder_is_floored_and_its_operands_share_a_unit() {
    assert_eq!(super::builtins::floored_mod(-7.0, 3.0), 2.0);
    assert_eq!(super::builtins::floored_mod(7.0, -3.0), -2.0);
    assert_eq!(super::builtins::floored_mod(6.0, 3.0), 0.0);
    assert!(super::builtins::floored_mod(1.0, 0.0).is_nan());
    assert!(codes("env humanoid\nreward r 1 (episode_time % 0.8 s) / 1 s").is_empty());
    assert!(codes("env humanoid\nreward r 1 mod(heading, 2 rad) / 1 rad").is_empty());
    assert!(codes("env humanoid\nreward r 1 (episode_time % 2 m) / 1 s").contains(&"E0030"));
    // `%` binds as `*` and `/`: 1 + 7 % 3 is 1 + 1.
    let s = spec("env humanoid\nreward r 1 (1 + 7 % 3) * z / 1 m");
    assert_eq!(s.terms.len(), 1);
}

#[test]
fn a_gait_clock_is_declared_by_its_period_and_start() {
    let s = spec(
        "env humanoid\nclock_period = 0.8\nclock_start = random\nreward r 1 sin(2 * pi * phase)",
    );
    let clock = s.settings.clock.expect("declared");
    assert_eq!((clock.period, clock.random_start), (0.8, true));
    // The period alone starts the phase at 0, as the field's gait clocks do.
    let s = spec("env humanoid\nclock_period = 0.64\nreward r 1 phase");
    assert_eq!(s.settings.clock.map(|c| c.random_start), Some(false));
    assert_eq!(spec("env humanoid\nreward r 1 phase").settings.clock, None);
    for bad in [
        "clock_period = 0",
        "clock_period = -1",
        "clock_period = fast",
        "clock_start = now",
    ] {
        assert_eq!(
            codes(&format!("env humanoid\n{bad}\nreward r 1 z")),
            ["E0020"],
            "{bad}"
        );
    }
    // An env without a phase has no clock to set.
    let mini = mini_schema();
    let text = "env mini\nscale_by_dt = false\nclock_period = 0.8\nreward r 1 x";
    let found: Vec<&str> = run(text, Some(&mini))
        .1
        .iter()
        .map(|d| d.code.id())
        .collect();
    assert_eq!(found, ["E0029"]);
}
