//! Curricula: a term's weight, or a constant, times a factor that follows training progress, and their checks.
//!
//! `curriculum TERM = ramp(iteration, 200, 800, 0.1, 1)` holds the factor at
//! 0.1 until 200 iterations are done, takes it linearly to 1 at 800, and
//! holds it there; `step(env_step, 2e7, 1, 0)` switches it from 1 to 0 once
//! 2e7 env steps are done (Isaac Lab's `modify_reward_weight`). Naming a
//! `let` that writes a number (`let clearance = 0.08 m`) scales that
//! number instead, wherever the `let` is used (Isaac Lab's
//! `modify_term_cfg`): its value is built as the number times a leaf,
//! `HKind::Param`, which the evaluator sets. A schedule is a pure function
//! of the progress a checkpoint carries (iterations and env steps done), so
//! a resumed run continues it by construction.

use super::context::{Checker, Labels, Scheduled};
use super::hir::{ExprId, HKind, Ty};
use super::names::{canonical, unknown_term};
use super::{CheckedTerm, ParamDef, TermWeights};
use crate::diag::{Code, Diagnostic};
use crate::source::Span;
use crate::syntax::ast::{self, BinaryOp, ExprKind, Item, UnaryOp};
use std::collections::{HashMap, HashSet};

/// What a schedule counts: iterations done, or env steps done (all envs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Measure {
    Iteration,
    EnvStep,
}

impl Measure {
    pub fn name(self) -> &'static str {
        match self {
            Measure::Iteration => "iteration",
            Measure::EnvStep => "env_step",
        }
    }
}

/// How far training has gone when an iteration starts: what it has done before.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Progress {
    pub iterations: u64,
    pub env_steps: u64,
}

/// A factor on a term's weight as a function of training progress.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Schedule {
    /// `from` until `start`, linear to `to` at `end`, `to` after.
    Ramp {
        measure: Measure,
        start: f64,
        end: f64,
        from: f64,
        to: f64,
    },
    /// `before` until `at`, `after` from `at` on.
    Step {
        measure: Measure,
        at: f64,
        before: f64,
        after: f64,
    },
}

impl Schedule {
    pub fn measure(&self) -> Measure {
        match *self {
            Schedule::Ramp { measure, .. } | Schedule::Step { measure, .. } => measure,
        }
    }

    /// The factor when `progress` has been made.
    pub fn factor(&self, progress: Progress) -> f64 {
        let x = match self.measure() {
            Measure::Iteration => progress.iterations as f64,
            Measure::EnvStep => progress.env_steps as f64,
        };
        match *self {
            Schedule::Ramp {
                start,
                end,
                from,
                to,
                ..
            } => {
                let t = ((x - start) / (end - start)).clamp(0.0, 1.0);
                from + (to - from) * t
            }
            Schedule::Step {
                at, before, after, ..
            } => {
                if x < at {
                    before
                } else {
                    after
                }
            }
        }
    }

    /// The form a spec writes it in.
    pub fn text(&self) -> String {
        match *self {
            Schedule::Ramp {
                measure,
                start,
                end,
                from,
                to,
            } => format!("ramp({}, {start}, {end}, {from}, {to})", measure.name()),
            Schedule::Step {
                measure,
                at,
                before,
                after,
            } => format!("step({}, {at}, {before}, {after})", measure.name()),
        }
    }
}

const FORMS: &str = "`ramp(iteration, START, END, FROM, TO)` or `step(iteration, AT, BEFORE, AFTER)` \
     (`env_step` counts env steps instead)";

fn bad(span: Span, message: impl Into<String>, label: impl Into<String>) -> Diagnostic {
    Diagnostic::new(Code::BadCurriculum, message)
        .label(span, label)
        .help(format!("write {FORMS}"))
}

/// A plain number (a sign allowed), or why not.
fn number(e: &ast::Expr) -> Result<f64, Diagnostic> {
    let value = match &e.kind {
        ExprKind::Number(v) => Some(*v),
        ExprKind::Unary(UnaryOp::Neg, inner) => match inner.kind {
            ExprKind::Number(v) => Some(-v),
            _ => None,
        },
        ExprKind::Quantity { .. } => {
            return Err(bad(
                e.span,
                "a curriculum's figures are plain numbers",
                "has a unit",
            ));
        }
        _ => None,
    };
    match value {
        Some(v) if v.is_finite() => Ok(v),
        Some(_) => Err(bad(
            e.span,
            "a curriculum's figures must be finite",
            "not finite",
        )),
        None => Err(bad(
            e.span,
            "a curriculum's figures are numbers written out",
            "not a number",
        )),
    }
}

fn measure(e: &ast::Expr) -> Result<Measure, Diagnostic> {
    match &e.kind {
        ExprKind::Name(n) if n == "iteration" => Ok(Measure::Iteration),
        ExprKind::Name(n) if n == "env_step" => Ok(Measure::EnvStep),
        _ => Err(bad(
            e.span,
            "a curriculum follows `iteration` or `env_step`",
            "expected `iteration` or `env_step`",
        )),
    }
}

/// The schedule `e` writes, with every figure checked.
fn schedule(e: &ast::Expr) -> Result<Schedule, Diagnostic> {
    let ExprKind::Call { func, args } = &e.kind else {
        return Err(bad(
            e.span,
            "a curriculum is a `ramp` or a `step`",
            "not a schedule",
        ));
    };
    let want = match func.name.as_str() {
        "ramp" => 5,
        "step" => 4,
        _ => {
            return Err(bad(
                func.span,
                format!("`{}` is not a schedule", func.name),
                "expected `ramp` or `step`",
            ));
        }
    };
    if args.len() != want {
        return Err(bad(
            e.span,
            format!("`{}` takes {want} arguments, got {}", func.name, args.len()),
            "wrong number of arguments",
        ));
    }
    let measure = measure(&args[0])?;
    let figures = args[1..]
        .iter()
        .map(number)
        .collect::<Result<Vec<_>, _>>()?;
    let figure = Figures {
        values: &figures,
        args: &args[1..],
    };
    // The first figure is a point of progress; the last two are factors.
    figure.progress(0)?;
    figure.factor(want - 3)?;
    figure.factor(want - 2)?;
    if want == 5 {
        if figures[1] <= figures[0] {
            return Err(bad(
                args[1].span.to(args[2].span),
                "a ramp's end must come after its start",
                "the end is not after the start",
            ));
        }
        return Ok(Schedule::Ramp {
            measure,
            start: figures[0],
            end: figures[1],
            from: figures[2],
            to: figures[3],
        });
    }
    Ok(Schedule::Step {
        measure,
        at: figures[0],
        before: figures[1],
        after: figures[2],
    })
}

/// A schedule's numbers beside the arguments they were written as.
struct Figures<'a> {
    values: &'a [f64],
    args: &'a [ast::Expr],
}

impl Figures<'_> {
    /// Figure `i` is a point of progress: not before 0.
    fn progress(&self, i: usize) -> Result<(), Diagnostic> {
        if self.values[i] < 0.0 {
            return Err(bad(
                self.args[i].span,
                "progress is counted from 0",
                "a point before training starts",
            ));
        }
        Ok(())
    }

    /// Figure `i` is a factor: not negative.
    fn factor(&self, i: usize) -> Result<(), Diagnostic> {
        if self.values[i] < 0.0 {
            return Err(Diagnostic::new(
                Code::BadCurriculum,
                "a curriculum's factor must not be negative",
            )
            .label(self.args[i].span, "would flip the sign of what it scales")
            .help("give the sign in the term's weight or the constant; the curriculum scales it"));
        }
        Ok(())
    }
}

fn largest_factor(s: &Schedule) -> f64 {
    match *s {
        Schedule::Ramp { from, to, .. } => from.max(to),
        Schedule::Step { before, after, .. } => before.max(after),
    }
}

/// Whether every weight of the term, times the schedule's largest factor,
/// is a finite f32 (the evaluator's weights are f32).
fn finite_weights(weights: &TermWeights, s: &Schedule) -> bool {
    let largest = largest_factor(s);
    let ws = match *weights {
        TermWeights::One(w) => vec![w],
        TermWeights::PerForm { direct, potential } => vec![direct, potential],
    };
    ws.iter().all(|w| ((w * largest) as f32).is_finite())
}

/// Before any item is checked: which curricula name a `let` rather than a
/// term, so that the `let`'s value is built with its factor. A name that is
/// both a term's and a `let`'s is reported (which one was meant is not
/// for pbrsc to guess); the keys of such names are returned.
pub fn plan(checker: &mut Checker, items: &[&Item]) -> HashSet<String> {
    let (mut terms, mut lets) = (HashSet::new(), HashSet::new());
    for item in items {
        match item {
            Item::Term(t) => terms.insert(canonical(&t.name.name).into_owned()),
            Item::Let(l) => lets.insert(canonical(&l.name.name).into_owned()),
            _ => false,
        };
    }
    let mut ambiguous = HashSet::new();
    for item in items {
        let Item::Curriculum(c) = item else { continue };
        let key = canonical(&c.term.name).into_owned();
        if !lets.contains(&key) || checker.scheduled.contains_key(&key) {
            continue;
        }
        if terms.contains(&key) {
            if ambiguous.insert(key) {
                checker.report(
                    Diagnostic::new(
                        Code::BadCurriculum,
                        format!("`{}` names both a term and a `let`", c.term.name),
                    )
                    .label(c.term.span, "which one this curriculum scales is unclear")
                    .help("rename the term or the `let`"),
                );
            }
            continue;
        }
        let index = checker.scheduled.len() as u16;
        let span = c.term.span;
        let s = Scheduled {
            index,
            span,
            value: None,
        };
        checker.scheduled.insert(key, s);
    }
    ambiguous
}

/// The number an expression writes out (a sign and a unit allowed).
fn written_number(e: &ast::Expr) -> Option<f64> {
    match &e.kind {
        ExprKind::Number(v) | ExprKind::Quantity { value: v, .. } => Some(*v),
        ExprKind::Unary(UnaryOp::Neg, inner) => written_number(inner).map(|v| -v),
        _ => None,
    }
}

/// The value of a `let` a curriculum schedules: its number times the
/// factor leaf. A `let` that does not write a number is reported and keeps
/// its value unscheduled.
pub fn scheduled_let(checker: &mut Checker, l: &ast::Let, key: &str, index: u16) -> Option<ExprId> {
    let value = checker.expr(&l.value)?;
    let Some(number) = written_number(&l.value) else {
        let at = checker.scheduled[key].span;
        checker.report(
            Diagnostic::new(
                Code::BadCurriculum,
                format!("a curriculum scales `{}`, which is not a number", l.name.name),
            )
            .label(l.value.span, "a curriculum scales a number written out")
            .label(at, "the curriculum")
            .help(format!(
                "write the number in the `let` (`let {} = 0.5`, a unit allowed) and compute from it elsewhere",
                l.name.name
            )),
        );
        return Some(value);
    };
    if let Some(s) = checker.scheduled.get_mut(key) {
        s.value = Some(number);
    }
    let factor = checker.add(HKind::Param(index), Ty::Scalar, l.value.span, Labels::None);
    checker.binary(BinaryOp::Mul, value, factor, l.value.span)
}

/// Gives each term the schedule its `curriculum` names, and each scheduled
/// `let` its schedule, reporting unknown names, second curricula of one
/// name and bad schedules.
pub fn attach(
    checker: &mut Checker,
    curricula: &[&ast::Curriculum],
    terms: &mut [CheckedTerm],
    ambiguous: &HashSet<String>,
) {
    let mut seen: HashMap<String, Span> = HashMap::new();
    for c in curricula {
        let key = canonical(&c.term.name).into_owned();
        if ambiguous.contains(&key) || second(checker, &mut seen, c, &key) {
            continue;
        }
        if let Some(s) = checker.scheduled.get(&key) {
            let value = s.value;
            if let Some(value) = value {
                match schedule(&c.schedule).and_then(|s| fits_constant(c, value, s)) {
                    Ok(schedule) => checker.params.push(ParamDef {
                        name: c.term.name.clone(),
                        value,
                        schedule,
                    }),
                    Err(d) => checker.report(d),
                }
            }
            continue;
        }
        let Some(term) = terms
            .iter_mut()
            .find(|t| canonical(&t.name) == key.as_str())
        else {
            let names = terms.iter().map(|t| t.name.as_str()).collect();
            checker.report(unknown_term(
                Code::BadCurriculum,
                &c.term,
                names,
                "a curriculum scales a term's weight or a `let`'s number",
            ));
            continue;
        };
        match schedule(&c.schedule).and_then(|s| fits(c, &term.weights, s)) {
            Ok(s) => term.curriculum = Some(s),
            Err(d) => checker.report(d),
        }
    }
}

/// Whether `c` is a second curriculum of its name (reported), else notes it.
fn second(
    checker: &mut Checker,
    seen: &mut HashMap<String, Span>,
    c: &ast::Curriculum,
    key: &str,
) -> bool {
    if let Some(&first) = seen.get(key) {
        checker.report(
            Diagnostic::new(
                Code::BadCurriculum,
                format!("`{}` has two curricula", c.term.name),
            )
            .label(c.term.span, "the second")
            .label(first, "the first")
            .help("write one schedule per term or constant"),
        );
        return true;
    }
    seen.insert(key.to_string(), c.term.span);
    false
}

/// `s` if it can scale the constant `value`: not 0 (nothing to scale),
/// and no product beyond f32.
fn fits_constant(c: &ast::Curriculum, value: f64, s: Schedule) -> Result<Schedule, Diagnostic> {
    let name = &c.term.name;
    if value == 0.0 {
        return Err(Diagnostic::new(
            Code::BadCurriculum,
            format!("`{name}` is 0: its curriculum scales nothing"),
        )
        .label(c.term.span, "a factor on 0")
        .help("give the constant its full value; the curriculum sets the factor"));
    }
    if !((value * largest_factor(&s)) as f32).is_finite() {
        return Err(Diagnostic::new(
            Code::BadCurriculum,
            format!("`{name}` times the schedule's largest factor is not a finite f32"),
        )
        .label(
            c.schedule.span,
            "the factor the evaluator would multiply by",
        )
        .help("keep the product within f32's range"));
    }
    Ok(s)
}

/// `s` if it can scale `weights`: not a weight of 0 (the term is left
/// out), and no product beyond f32.
fn fits(c: &ast::Curriculum, weights: &TermWeights, s: Schedule) -> Result<Schedule, Diagnostic> {
    let name = &c.term.name;
    if matches!(weights, TermWeights::One(w) if *w == 0.0) {
        return Err(Diagnostic::new(
            Code::BadCurriculum,
            format!("`{name}` has a weight of 0: its curriculum scales nothing"),
        )
        .label(c.term.span, "a factor on a weight of 0")
        .help("give the term its full weight; the curriculum sets the factor"));
    }
    if !finite_weights(weights, &s) {
        return Err(Diagnostic::new(
            Code::BadCurriculum,
            format!("`{name}`'s weight times the schedule's largest factor is not a finite f32"),
        )
        .label(
            c.schedule.span,
            "the factor the evaluator would multiply by",
        )
        .help("a curriculum scales a weight; keep the product within f32's range"));
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(iterations: u64, env_steps: u64) -> Progress {
        Progress {
            iterations,
            env_steps,
        }
    }

    #[test]
    fn a_ramp_holds_then_rises_linearly_then_holds() {
        let s = Schedule::Ramp {
            measure: Measure::Iteration,
            start: 200.0,
            end: 800.0,
            from: 0.1,
            to: 1.0,
        };
        assert_eq!(s.factor(at(0, 0)), 0.1);
        assert_eq!(s.factor(at(200, 0)), 0.1);
        assert!((s.factor(at(500, 0)) - 0.55).abs() < 1e-12);
        assert_eq!(s.factor(at(800, 0)), 1.0);
        assert_eq!(s.factor(at(5000, 0)), 1.0);
        assert_eq!(s.text(), "ramp(iteration, 200, 800, 0.1, 1)");
    }

    #[test]
    fn a_step_switches_at_its_point_and_counts_what_it_names() {
        let s = Schedule::Step {
            measure: Measure::EnvStep,
            at: 1000.0,
            before: 1.0,
            after: 0.0,
        };
        assert_eq!(s.factor(at(5000, 999)), 1.0);
        assert_eq!(s.factor(at(0, 1000)), 0.0);
        assert_eq!(s.text(), "step(env_step, 1000, 1, 0)");
    }
}
