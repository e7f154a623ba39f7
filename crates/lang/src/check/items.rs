//! Checking items: the `env` line, `let`s, terms and their weights, and the spec as a whole.

use super::context::{Binding, Checker, Forbidden, Labels, StateShape};
use super::hir::{ExprId, LetId, Ty};
use super::names::{canonical, did_you_mean};
use super::units::Unit;
use super::value::Value;
use super::{CheckedSpec, CheckedTerm, Input, LetDef, TermWeights};
use crate::diag::{Code, Diagnostic};
use crate::source::Span;
use crate::syntax::ast::{self, EnvName, Ident, Item, TermKind, Weight};
use pbrsc_schema::{self, Schema, SignalKind};
use std::collections::HashMap;
use std::path::PathBuf;

const FINITE: pbrsc_config::Interval = pbrsc_config::Interval::FINITE;

/// The columns `pbrsc eval` writes before the terms': no term may take their names.
pub const RESERVED_TERM_NAMES: [&str; 2] = ["step", "total"];

/// The schema named by the spec's `env` lines (and the robot file it was
/// read from, when a line names one by path), or the diagnostics that say
/// why there is none.
pub fn resolve_env(input: &Input) -> Result<(Schema, Option<PathBuf>), Vec<Diagnostic>> {
    if input.broken.iter().any(|b| b.keyword == "env") {
        // The `env` line did not parse; its error is reported, and nothing
        // can be checked without knowing the environment.
        return Err(Vec::new());
    }
    let envs: Vec<&EnvName> = input
        .items
        .iter()
        .filter_map(|i| match i {
            Item::Env(name) => Some(name),
            _ => None,
        })
        .collect();
    let Some(first) = envs.first() else {
        return Err(vec![missing_env(input)]);
    };
    // Two lines agree when they name the same built-in environment or the
    // same robot file (however each writes its path).
    let key = |env: &EnvName| match env.path {
        true => Some((input.locate)(env)),
        false => None,
    };
    let first_key = (key(first), &first.name);
    let errors: Vec<Diagnostic> = envs[1..]
        .iter()
        .filter(|other| {
            let k = key(other);
            k != first_key.0 || (k.is_none() && other.name != *first_key.1)
        })
        .map(|other| {
            Diagnostic::new(
                Code::ConflictingEnv,
                format!("the spec is for `{}` and for `{}`", first.name, other.name),
            )
            .label(other.span, "this `env` line")
            .label(first.span, "disagrees with this one")
            .help("a spec and every file it includes must be for the same environment")
        })
        .collect();
    if !errors.is_empty() {
        return Err(errors);
    }
    match first_key.0 {
        None => match pbrsc_schema::by_name(&first.name) {
            Some(schema) => Ok((schema, None)),
            None => Err(vec![unknown_env(first)]),
        },
        Some(path) => match (input.robots)(&path) {
            Ok(schema) => Ok((schema, Some(path))),
            Err(why) => Err(vec![bad_robot_file(first, why)]),
        },
    }
}

fn bad_robot_file(env: &EnvName, why: String) -> Diagnostic {
    Diagnostic::new(
        Code::BadRobotFile,
        format!("cannot use the robot file `{}`", env.name),
    )
    .label(env.span, "this robot file")
    .note(why)
    .help(
        "the path is relative to the file this `env` line is in; docs/robots.md describes \
         robot files",
    )
}

fn missing_env(input: &Input) -> Diagnostic {
    Diagnostic::new(
        Code::MissingEnv,
        "the spec does not say which environment it is for",
    )
    .label(
        Span::new(input.root, 0, 0),
        "no `env` line in this file or its includes",
    )
    .help(format!(
        "start the spec with `env {}`, or `env \"path/to/robot.toml\"` for a robot file",
        pbrsc_schema::ENV_NAMES[0]
    ))
}

fn unknown_env(name: &EnvName) -> Diagnostic {
    Diagnostic::new(
        Code::UnknownEnv,
        format!("unknown environment `{}`", name.name),
    )
    .label(name.span, "no environment has this name")
    .maybe_help(did_you_mean(
        &name.name,
        pbrsc_schema::ENV_NAMES.iter().copied(),
    ))
    .note(format!(
        "the built-in environments are {}; a robot file is named by its path, in quotes",
        pbrsc_schema::ENV_NAMES.join(", ")
    ))
}

impl Checker<'_> {
    /// Why `name` cannot be defined, and where it was defined first, if it cannot.
    fn definition_conflict(&self, name: &Ident, key: &str) -> Option<(String, Option<Span>)> {
        match self.scope.get(key) {
            Some(Binding::Let(id)) => Some((
                format!("`{}` is already defined", name.name),
                Some(self.lets[id.0 as usize].name_span),
            )),
            Some(Binding::Constant(_)) => {
                Some((format!("`{}` is a built-in constant", name.name), None))
            }
            Some(_) => Some((format!("`{}` is already defined", name.name), None)),
            None => self.lookup_signal(&name.name).map(|s| {
                (
                    format!(
                        "`{}` is a signal of `{}`",
                        self.schema.signal(s).name,
                        self.schema.env
                    ),
                    None,
                )
            }),
        }
    }

    fn report_conflict(&mut self, name: &Ident, why: String, previous: Option<Span>) {
        let mut d = Diagnostic::new(
            Code::DuplicateDefinition,
            format!("`{}` cannot be defined here", name.name),
        )
        .label(name.span, why);
        if let Some(previous) = previous {
            d = d.label(previous, "first defined here");
        }
        self.report(d.help("choose another name"));
    }

    pub fn check_let(&mut self, l: &ast::Let) {
        let key = canonical(&l.name.name).into_owned();
        self.later_lets.remove(&key);
        if let Some(params) = l.params {
            self.report(
                Diagnostic::new(
                    Code::LetParameters,
                    format!("`let {}` takes no parameters", l.name.name),
                )
                .label(params, "parameters of a `let`")
                .help(format!(
                    "a function is written `fn {}(...) = ...`; a `let` names one value",
                    l.name.name
                )),
            );
            self.scope.insert(key, Binding::Poisoned);
            return;
        }
        // A use before the definition was reported; the `let` is not unused.
        let used_early = self.used_before_definition.contains(&key);
        let conflict = self.definition_conflict(&l.name, &key);
        if conflict.is_none() {
            self.scope
                .insert(key.clone(), Binding::Defining { state: None });
        }
        let value = match self.scheduled.get(&key).map(|s| s.index) {
            Some(index) => super::curriculum::scheduled_let(self, l, &key, index),
            None => self.expr(&l.value),
        };
        if let Some((why, previous)) = conflict {
            self.report_conflict(&l.name, why, previous);
            return;
        }
        self.bind(key, &l.name, value, used_early, false);
    }

    /// Puts a checked `let` or `state` in scope (or poisons its name).
    fn bind(&mut self, key: String, name: &Ident, value: Option<ExprId>, used: bool, state: bool) {
        let binding = match value {
            Some(expr) => {
                self.lets.push(super::context::LetInfo {
                    name: name.name.clone(),
                    name_span: name.span,
                    expr,
                    used,
                    state,
                    init: None,
                });
                Binding::Let(LetId(self.lets.len() as u32 - 1))
            }
            None => Binding::Poisoned,
        };
        self.scope.insert(key, binding);
    }

    /// `state NAME = EXPR`, where `prev(NAME)` reads NAME's last value. Its
    /// shape, labels and units are what EXPR makes of them, so EXPR is
    /// checked with a guess for `prev(NAME)` (a bare scalar), then again
    /// with what came out, until the two agree.
    pub fn check_state(&mut self, l: &ast::Let) {
        let key = canonical(&l.name.name).into_owned();
        self.later_lets.remove(&key);
        let used_early = self.used_before_definition.contains(&key);
        if let Some((why, previous)) = self.definition_conflict(&l.name, &key) {
            self.report_conflict(&l.name, why, previous);
            return;
        }
        // `from INIT` reads the signals of the step, not the state itself.
        let init = match &l.init {
            Some(e) => match self.expr(e) {
                Some(i) => Some(i),
                None => return,
            },
            None => None,
        };
        let id = LetId(self.lets.len() as u32);
        self.scope
            .insert(key.clone(), Binding::Defining { state: Some(id) });
        // The first guess for `prev(NAME)`: INIT's shape, else a bare scalar.
        let mut shape = match init {
            Some(i) => StateShape {
                ty: self.ty(i),
                labels: self.facts(i).labels.clone(),
                units: self.facts(i).units.clone(),
            },
            None => StateShape {
                ty: Ty::Scalar,
                labels: Labels::None,
                units: vec![Unit::Bare],
            },
        };
        self.state_init = init;
        let mut value = None;
        for pass in 0..3 {
            let marks = (self.hir.len(), self.facts.len(), self.diagnostics.len());
            self.state_shape = Some(shape.clone());
            let Some(v) = self.expr(&l.value) else { break };
            let got = StateShape {
                ty: self.ty(v),
                labels: self.facts(v).labels.clone(),
                units: self.facts(v).units.clone(),
            };
            if got == shape {
                value = Some(v);
                break;
            }
            if pass == 2 {
                self.report(unsettled_state(l, &shape, &got));
                break;
            }
            self.hir.truncate(marks.0);
            self.facts.truncate(marks.1);
            self.diagnostics.truncate(marks.2);
            shape = got;
        }
        self.state_shape = None;
        self.state_init = None;
        let bound = value.is_some();
        self.bind(key, &l.name, value, used_early, true);
        if bound && let Some(info) = self.lets.last_mut() {
            info.init = init;
        }
    }

    /// A weight: a constant, finite scalar.
    fn weight_value(&mut self, e: &ast::Expr) -> Option<f64> {
        let id = self.expr(e)?;
        let constant = self.value(id).is_some();
        if let Some(unit) = self.facts(id).units.iter().find(|u| !u.is_one())
            && constant
        {
            self.report(
                Diagnostic::new(Code::BadWeight, "a weight must be a pure number")
                    .label(e.span, format!("this is in {unit}"))
                    .help("units belong to the term's expression; the weight only scales it"),
            );
            return None;
        }
        let problem = match self.value(id) {
            None => "this depends on signals".to_string(),
            Some(Value::Vector(_)) => "this is a vector".to_string(),
            // A non-finite constant was reported where it arose.
            Some(Value::Scalar(w)) if !w.is_finite() => return None,
            // Judged as the f32 the evaluator multiplies by.
            Some(Value::Scalar(w)) => match pbrsc_config::f32_in("weight", *w, FINITE) {
                Ok(_) => return Some(*w),
                Err(e) => e.problem.to_string(),
            },
        };
        self.report(
            Diagnostic::new(Code::BadWeight, "a weight must be a finite constant")
                .label(e.span, problem)
                .help("write a number, a constant `let`, or a constant expression in parentheses"),
        );
        None
    }

    fn weights(&mut self, term: &ast::Term) -> Option<TermWeights> {
        match &term.weight {
            Weight::Single(e) => self.weight_value(e).map(TermWeights::One),
            Weight::Forms { forms, span } if term.kind == TermKind::Shape => {
                self.form_weights(forms, *span)
            }
            Weight::Forms { span, .. } => {
                let kind = term.kind.keyword();
                self.report(
                    Diagnostic::new(
                        Code::BadWeightForms,
                        "only `shape` terms take a weight per form",
                    )
                    .label(*span, format!("per-form weights on a `{kind}` term"))
                    .help(format!(
                        "give one weight, as in `{kind} {} 1.0 ...`",
                        term.name.name
                    )),
                );
                None
            }
        }
    }

    /// `(direct W, potential W)`: both forms, once each.
    fn form_weights(&mut self, forms: &[(Ident, ast::Expr)], span: Span) -> Option<TermWeights> {
        let mut slots: [Option<(f64, Span)>; 2] = [None, None];
        let mut ok = true;
        for (form, value) in forms {
            let w = self.weight_value(value);
            let Some(slot) = ["direct", "potential"].iter().position(|f| *f == form.name) else {
                self.report(
                    Diagnostic::new(
                        Code::BadWeightForms,
                        format!("unknown form `{}`", form.name),
                    )
                    .label(form.span, "not a form")
                    .maybe_help(did_you_mean(&form.name, ["direct", "potential"]))
                    .note("a `shape` term has a `direct` and a `potential` form"),
                );
                ok = false;
                continue;
            };
            if let Some((_, first)) = slots[slot] {
                self.report(
                    Diagnostic::new(
                        Code::BadWeightForms,
                        format!("the `{}` weight is given twice", form.name),
                    )
                    .label(form.span, "again here")
                    .label(first, "first here"),
                );
                ok = false;
                continue;
            }
            match w {
                Some(w) => slots[slot] = Some((w, form.span)),
                None => ok = false,
            }
        }
        match slots {
            _ if !ok => None,
            [Some((direct, _)), Some((potential, _))] => {
                Some(TermWeights::PerForm { direct, potential })
            }
            [direct, _] => {
                let missing = if direct.is_none() {
                    "direct"
                } else {
                    "potential"
                };
                self.report(
                    Diagnostic::new(
                        Code::BadWeightForms,
                        format!("no weight for the `{missing}` form"),
                    )
                    .label(span, format!("`{missing}` is missing"))
                    .help("write `(direct W, potential W)`, or one weight for both forms"),
                );
                None
            }
        }
    }

    pub fn check_term(
        &mut self,
        term: &ast::Term,
        names: &mut HashMap<String, Span>,
    ) -> Option<CheckedTerm> {
        let key = canonical(&term.name.name).into_owned();
        if RESERVED_TERM_NAMES.contains(&key.as_str()) {
            self.report(
                Diagnostic::new(
                    Code::ReservedTermName,
                    format!("a term cannot be named `{}`", term.name.name),
                )
                .label(
                    term.name.span,
                    "a column `pbrsc eval` writes beside the terms",
                )
                .help("`step` and `total` head eval's own columns; choose another name"),
            );
        }
        if let Some(&first) = names.get(&key) {
            self.report(
                Diagnostic::new(
                    Code::DuplicateTerm,
                    format!("a term named `{}` already exists", term.name.name),
                )
                .label(term.name.span, "defined again here")
                .label(first, "first defined here")
                .help("term names label logs and plots, so they must be unique"),
            );
        } else {
            names.insert(key, term.name.span);
        }
        let weights = self.weights(term);
        let expr = self.expr(&term.expr)?;
        if let Ty::Vector(n) = self.ty(expr) {
            self.report(
                Diagnostic::new(
                    Code::NotScalar,
                    format!("the expression of `{}` is a {n}-vector", term.name.name),
                )
                .label(self.span(expr), "a term must be a scalar")
                .help(
                    "reduce it with `sum(...)`, `mean(...)` or `norm(...)`, or pick one component",
                ),
            );
            return None;
        }
        if term.kind != TermKind::Reward
            && let Some(forbidden) = self.facts(expr).forbidden.clone()
        {
            self.forbidden_read(term, &forbidden);
        }
        self.warn_if_constant(term, expr);
        let weights = weights?;
        self.warn_zero_weights(term, &weights);
        Some(CheckedTerm {
            name: term.name.name.clone(),
            kind: term.kind,
            weights,
            expr,
            span: term.name.span,
            reads_episode: self.facts(expr).reads_episode,
            curriculum: None,
        })
    }

    fn forbidden_read(&mut self, term: &ast::Term, forbidden: &Forbidden) {
        let signal = self.schema.signal(forbidden.signal);
        let what = match signal.kind {
            SignalKind::Action => "the action signal",
            _ => "the episode flag",
        };
        let mut d = Diagnostic::new(
            Code::PotentialReads,
            format!(
                "{} `{}` reads {what} `{}`",
                term.kind.keyword(),
                term.name.name,
                signal.name
            ),
        )
        .label(forbidden.span, "read here");
        if let Some((name, span)) = &forbidden.via_let {
            d = d.label(*span, format!("through `let {name}`"));
        }
        if term.kind == TermKind::Shape {
            d = d.note("a `shape` term is a potential in the PBRS variant");
        }
        self.report(d.help(
            "a potential depends on the state alone: make this a `reward` term, or drop the read",
        ));
    }

    fn warn_if_constant(&mut self, term: &ast::Term, expr: ExprId) {
        let Some(Value::Scalar(c)) = self.value(expr).cloned() else {
            return;
        };
        let message = match term.kind {
            TermKind::Reward if c == 0.0 => "is always 0".to_string(),
            TermKind::Reward => return,
            TermKind::Potential => {
                "is a constant potential, whose difference is always 0".to_string()
            }
            TermKind::Shape => "is constant: as a potential it is always 0".to_string(),
        };
        self.report(
            Diagnostic::new(
                Code::NeverNonZero,
                format!("term `{}` {message}", term.name.name),
            )
            .label(self.span(expr), format!("this is the constant {c}"))
            .help("a reward term contributes when its expression depends on the signals"),
        );
    }

    fn warn_zero_weights(&mut self, term: &ast::Term, weights: &TermWeights) {
        let zero_forms: Vec<&str> = match *weights {
            TermWeights::One(0.0) => vec![""],
            TermWeights::PerForm { direct, potential } => {
                [("direct", direct), ("potential", potential)]
                    .into_iter()
                    .filter(|(_, w)| *w == 0.0)
                    .map(|(f, _)| f)
                    .collect()
            }
            _ => vec![],
        };
        let span = match &term.weight {
            Weight::Single(e) => e.span,
            Weight::Forms { span, .. } => *span,
        };
        for form in zero_forms {
            let (message, label) = if form.is_empty() {
                (
                    format!("`{}` has a weight of 0", term.name.name),
                    "the term is left out".to_string(),
                )
            } else {
                (
                    format!("the `{form}` weight of `{}` is 0", term.name.name),
                    format!("the term is left out of its `{form}` form"),
                )
            };
            self.report(
                Diagnostic::new(Code::ZeroWeight, message)
                    .label(span, label)
                    .help("remove the term, or comment it out, if this is intended"),
            );
        }
    }
}

/// Checks every item (in include order) against `schema`.
pub fn check_items(input: &Input, schema: &Schema) -> (Option<CheckedSpec>, Vec<Diagnostic>) {
    let mut checker = Checker::new(schema);
    let items = &input.items;
    for b in &input.broken {
        if let Some(name) = &b.name {
            checker.poisoned.insert(canonical(&name.name).into_owned());
        }
    }
    for item in items {
        if let Item::Let(l) | Item::State(l) = item {
            let key = canonical(&l.name.name).into_owned();
            if matches!(item, Item::State(_)) && !checker.later_lets.contains_key(&key) {
                checker.later_states.insert(key.clone());
            }
            checker.later_lets.entry(key).or_insert(l.name.span);
        }
    }
    let ambiguous = super::curriculum::plan(&mut checker, items);
    let mut terms = Vec::new();
    let mut term_names = HashMap::new();
    let mut settings = Vec::new();
    let mut any_term = false;
    let mut curricula = Vec::new();
    for item in items {
        match item {
            Item::Let(l) => checker.check_let(l),
            Item::State(l) => checker.check_state(l),
            Item::Fn(f) => checker.check_fn(f),
            Item::Term(t) => {
                any_term = true;
                if let Some(term) = checker.check_term(t, &mut term_names) {
                    terms.push(term);
                }
            }
            Item::Setting(s) => settings.push(s),
            Item::Curriculum(c) => curricula.push(c),
            Item::Env(_) | Item::Include(_) => {}
        }
    }
    super::curriculum::attach(&mut checker, &curricula, &mut terms, &ambiguous);
    let (settings, except) = checker.settings(&settings);
    let broken_term = input
        .broken
        .iter()
        .any(|b| matches!(b.keyword.as_str(), "reward" | "potential" | "shape"));
    if !any_term && !broken_term {
        checker.report(
            Diagnostic::new(Code::NoTerms, "the spec defines no terms")
                .label(Span::new(input.root, 0, 0), "nothing to reward here")
                .help("add a term, e.g. `reward alive 1.0 1`"),
        );
    }
    super::whole::finish(checker, terms, settings, except, &term_names)
}

/// `let`s as the checked spec keeps them.
pub fn let_defs(checker: &Checker) -> Vec<LetDef> {
    checker
        .lets
        .iter()
        .map(|l| LetDef {
            name: l.name.clone(),
            expr: l.expr,
            state: l.state,
        })
        .collect()
}

/// Why a state's shape or unit never settles: its expression, with
/// `prev(NAME)` taken as `was`, gives `got`. When only the unit moves
/// (`state s = prev(s) * z + 1`), the unit is blamed, not the shape.
fn unsettled_state(l: &ast::Let, was: &StateShape, got: &StateShape) -> Diagnostic {
    if was.ty == got.ty && was.labels == got.labels {
        let unit = |s: &StateShape| {
            s.units
                .iter()
                .find(|u| !matches!(u, Unit::Bare))
                .map_or_else(|| "a pure number".to_string(), |u| u.to_string())
        };
        return Diagnostic::new(
            Code::UnitMismatch,
            format!("the unit of `{}` depends on itself", l.name.name),
        )
        .label(
            l.value.span,
            format!(
                "with `prev({})` in {}, this is in {}",
                l.name.name,
                unit(was),
                unit(got)
            ),
        )
        .help("a state keeps one unit from step to step: check the formula's units");
    }
    Diagnostic::new(
        Code::StateShape,
        format!("the shape of `{}` depends on itself", l.name.name),
    )
    .label(l.value.span, format!("this is {}", got.ty.describe()))
    .help("make the value's shape clear without `prev`, e.g. by adding a vector of zeros")
}
