//! Parser tests: precedence, items, recovery, and the limits that keep it from overflowing.

use super::ast::*;
use super::*;

fn parse_ok(text: &str) -> File {
    let (file, diagnostics) = parse(SourceId(0), text);
    assert!(diagnostics.is_empty(), "{diagnostics:#?}");
    file
}

/// A compact, fully bracketed rendering of an expression, to assert on structure.
fn show(e: &Expr) -> String {
    match &e.kind {
        ExprKind::Number(n) => format!("{n}"),
        ExprKind::Name(n) => n.clone(),
        ExprKind::Unary(UnaryOp::Neg, x) => format!("(-{})", show(x)),
        ExprKind::Unary(UnaryOp::Not, x) => format!("(not {})", show(x)),
        ExprKind::Binary(op, a, b) => format!("({} {} {})", show(a), op.symbol(), show(b)),
        ExprKind::Call { func, args } => {
            let args: Vec<_> = args.iter().map(show).collect();
            format!("{}({})", func.name, args.join(", "))
        }
        ExprKind::Vector(items) => {
            let items: Vec<_> = items.iter().map(show).collect();
            format!("[{}]", items.join(", "))
        }
        ExprKind::Member { base, member } => format!("{}.{}", show(base), member.name),
        ExprKind::Index { base, items } => format!("{}[{}]", show(base), items.len()),
        ExprKind::If {
            cond,
            then,
            otherwise,
        } => {
            format!(
                "(if {} then {} else {})",
                show(cond),
                show(then),
                show(otherwise)
            )
        }
        ExprKind::Quantity { value, unit } => format!("{value} {}", unit.name),
        ExprKind::Error => "<error>".into(),
    }
}

fn expr_of(text: &str) -> String {
    let file = parse_ok(&format!("let x = {text}"));
    match &file.items[0] {
        Item::Let(l) => show(&l.value),
        other => panic!("{other:?}"),
    }
}

#[test]
fn precedence_and_associativity() {
    let cases = [
        ("1 + 2 * 3", "(1 + (2 * 3))"),
        ("1 - 2 - 3", "((1 - 2) - 3)"),
        ("2 ^ 3 ^ 2", "(2 ^ (3 ^ 2))"),
        ("-x^2", "(-(x ^ 2))"),
        ("-x * y", "((-x) * y)"),
        ("2^-x", "(2 ^ (-x))"),
        (
            "a < b and not c > d or e",
            "(((a < b) and (not (c > d))) or e)",
        ),
        ("not a and b", "((not a) and b)"),
        ("v.xy[0] * 2", "(v.xy[1] * 2)"),
        ("exp(-(z - 1)^2 / s)", "exp(((-((z - 1) ^ 2)) / s))"),
        ("[a, b * 2][1]", "[a, (b * 2)][1]"),
    ];
    for (text, want) in cases {
        assert_eq!(expr_of(text), want, "{text}");
    }
}

#[test]
fn if_then_else_nests_and_extends_right() {
    assert_eq!(
        expr_of("if a then b else c + 1"),
        "(if a then b else (c + 1))"
    );
    assert_eq!(
        expr_of("if a then b else if c then d else e"),
        "(if a then b else (if c then d else e))"
    );
    assert_eq!(
        expr_of("1 + if a > 0 then if b then 1 else 2 else 3"),
        "(1 + (if (a > 0) then (if b then 1 else 2) else 3))"
    );
}

#[test]
fn items_of_every_kind() {
    let file = parse_ok(
        "env humanoid\ninclude \"base.reward\"\nshaping = potential\nonly_positive = true except termination, other\n\
         let σ = 0.5\nreward r -1e-3 sum(a)\nshape s (direct 5.0, potential 1.0) z\npotential p k\n  exp(z)\n\
         curriculum r = ramp(iteration, 0, 10, 0.5, 1)\n",
    );
    let kinds: Vec<&str> = file
        .items
        .iter()
        .map(|i| match i {
            Item::Env(_) => "env",
            Item::Include(_) => "include",
            Item::Let(_) => "let",
            Item::State(_) => "state",
            Item::Fn(_) => "fn",
            Item::Setting(_) => "setting",
            Item::Term(_) => "term",
            Item::Curriculum(_) => "curriculum",
        })
        .collect();
    assert_eq!(
        kinds,
        [
            "env",
            "include",
            "setting",
            "setting",
            "let",
            "term",
            "term",
            "term",
            "curriculum"
        ]
    );
    let Item::Setting(s) = &file.items[3] else {
        panic!()
    };
    assert_eq!(s.except.len(), 2);
    let Item::Term(t) = &file.items[5] else {
        panic!()
    };
    assert!(
        matches!(t.weight, Weight::Single(Expr { kind: ExprKind::Number(w), .. }) if w == -1e-3)
    );
    let Item::Term(t) = &file.items[6] else {
        panic!()
    };
    assert!(matches!(&t.weight, Weight::Forms { forms, .. } if forms.len() == 2));
    let Item::Term(t) = &file.items[7] else {
        panic!()
    };
    assert_eq!(show(&t.expr), "exp(z)");
}

#[test]
fn index_items() {
    let file = parse_ok("let x = q[L.knee, knee, 0..3, 4]");
    let Item::Let(l) = &file.items[0] else {
        panic!()
    };
    let ExprKind::Index { items, .. } = &l.value.kind else {
        panic!()
    };
    assert!(matches!(items[0], IndexItem::Qualified { .. }));
    assert!(matches!(items[1], IndexItem::Name(_)));
    assert!(matches!(items[2], IndexItem::Range(0, 3, _)));
    assert!(matches!(items[3], IndexItem::Int(4, _)));
}

#[test]
fn every_broken_item_is_reported_and_good_items_survive() {
    let text = "env humanoid\nreward a 1 (z +\nreward b 1 z\nreward c 1 * z\nlet ok = 1\n";
    let (file, diagnostics) = parse(SourceId(0), text);
    assert_eq!(diagnostics.len(), 2, "{diagnostics:#?}");
    assert!(diagnostics.iter().all(|d| d.code == Code::Syntax));
    assert_eq!(file.items.len(), 3); // env, reward b, let ok
}

#[test]
fn limits_stop_deep_input_without_overflowing() {
    let deep_brackets = format!("let x = {}1{}", "(".repeat(10_000), ")".repeat(10_000));
    let (_, d) = parse(SourceId(0), &deep_brackets);
    assert_eq!(d[0].code, Code::TooDeep);

    let long_chain = format!("let x = 1{}", " + 1".repeat(50_000));
    let (_, d) = parse(SourceId(0), &long_chain);
    assert_eq!(d[0].code, Code::TooDeep);

    let many_minus = format!("let x = {}1", "- ".repeat(50_000));
    let (_, d) = parse(SourceId(0), &many_minus);
    assert_eq!(d[0].code, Code::TooDeep);

    let nested_ifs = format!("let x = {}1", "if a then 1 else ".repeat(20_000));
    let (_, d) = parse(SourceId(0), &nested_ifs);
    assert_eq!(d[0].code, Code::TooDeep);
}

#[test]
fn huge_numbers_are_errors_not_infinities() {
    let (_, d) = parse(SourceId(0), "let x = 1e999\nreward r 1e400 z");
    assert_eq!(d.len(), 2);
    assert!(d.iter().all(|d| d.code == Code::InvalidNumber));
}

#[test]
fn empty_and_comment_only_files_parse_to_nothing() {
    assert!(parse_ok("").items.is_empty());
    assert!(parse_ok("# nothing here\n   \n# at all").items.is_empty());
}

#[test]
fn units_states_and_functions_parse() {
    assert_eq!(expr_of("0.6 m + 2"), "(0.6 m + 2)");
    assert_eq!(expr_of("0.5 m^2 / x"), "(0.5 m^2 / x)");
    assert_eq!(expr_of("2 rad/s * t"), "(2 rad/s * t)");
    assert_eq!(expr_of("3 N m"), "3 N m");
    // A unit name after a `/` only continues the unit when it is a unit.
    assert_eq!(expr_of("2 m / s_max"), "(2 m / s_max)");
    let file = parse_ok("state air = prev(air) + dt\nfn half(x) = x / 2\nlet f(x) = x");
    let kinds: Vec<String> = file
        .items
        .iter()
        .map(|i| match i {
            Item::State(l) => format!("state {}", l.name.name),
            Item::Fn(f) => format!("fn {}/{}", f.name.name, f.params.len()),
            Item::Let(l) => format!("let {} {}", l.name.name, l.params.is_some()),
            _ => "other".into(),
        })
        .collect();
    assert_eq!(kinds, ["state air", "fn half/1", "let f true"]);
}

/// The grammar's `keyword` rule is the home of the reserved words; the
/// recovery and the diagnostics read them from these two lists.
#[test]
fn the_keyword_lists_are_the_grammars_reserved_words() {
    let grammar = include_str!("../../../../grammar/reward.pest");
    let rule = grammar
        .split("\nkeyword = @{")
        .nth(1)
        .and_then(|rest| rest.split('}').next())
        .expect("the grammar has a keyword rule");
    let mut reserved: Vec<&str> = rule.split('"').skip(1).step_by(2).collect();
    let mut listed: Vec<&str> = ITEM_KEYWORDS
        .iter()
        .chain(errors::EXPRESSION_KEYWORDS)
        .copied()
        .collect();
    reserved.sort_unstable();
    listed.sort_unstable();
    assert_eq!(listed, reserved);
}
