//! Checking expressions: names, operators, calls and their shapes.
//!
//! Each function checks all of its operands before giving up, so one run
//! reports every error of an expression; `None` means "already reported".

use super::builtins::{self, Builtin, Signature};
use super::context::{Binding, Checker, Labels};
use super::hir::{BinaryOp, ExprId, HKind, LetId, Ty, UnaryOp};
use super::names::{canonical, did_you_mean, suggest};
use super::value::Value;
use crate::diag::{Code, Diagnostic};
use crate::source::Span;
use crate::syntax::ast::{self, ExprKind};
use pbrsc_schema::{Layout, SignalId};

fn arity_ok(signature: Signature, n_args: usize) -> bool {
    match signature {
        Signature::Map => n_args == 1,
        Signature::Broadcast(n) => n_args == n,
        Signature::Reduce | Signature::MinMax => n_args > 0,
        Signature::Prev => matches!(n_args, 1 | 2),
    }
}

/// Deepest `prev` history a spec may ask for.
pub const MAX_LAG: u32 = 8;

impl Checker<'_> {
    pub fn expr(&mut self, e: &ast::Expr) -> Option<ExprId> {
        match &e.kind {
            ExprKind::Number(v) => {
                Some(self.add(HKind::Const(*v), Ty::Scalar, e.span, Labels::None))
            }
            ExprKind::Quantity { value, unit } => self.quantity(*value, unit, e.span),
            ExprKind::Name(name) => self.name(name, e.span),
            ExprKind::Unary(op, x) => {
                let x = self.expr(x)?;
                let op = match op {
                    ast::UnaryOp::Neg => UnaryOp::Neg,
                    ast::UnaryOp::Not => UnaryOp::Not,
                };
                let labels = self.facts(x).labels.clone();
                Some(self.add(HKind::Unary(op, x), self.ty(x), e.span, labels))
            }
            ExprKind::Binary(op, a, b) => {
                let (a, b) = (self.expr(a), self.expr(b));
                self.binary(*op, a?, b?, e.span)
            }
            ExprKind::Call { func, args } => self.call(func, args, e.span),
            ExprKind::Vector(items) => self.vector(items, e.span),
            ExprKind::Member { base, member } => {
                let base = self.expr(base)?;
                self.member(base, member, e.span)
            }
            ExprKind::Index { base, items } => {
                let base = self.expr(base)?;
                self.index(base, items, e.span)
            }
            ExprKind::If {
                cond,
                then,
                otherwise,
            } => {
                let parts = [self.expr(cond), self.expr(then), self.expr(otherwise)];
                let [c, a, b] = [parts[0]?, parts[1]?, parts[2]?];
                let (ty, labels) = self.broadcast(&[c, a, b])?;
                Some(self.add(HKind::If(c, a, b), ty, e.span, labels))
            }
            ExprKind::Error => None,
        }
    }

    /// The signal with this name (ASCII, alias, or Greek spelling).
    pub fn lookup_signal(&self, name: &str) -> Option<SignalId> {
        self.schema
            .lookup(name)
            .or_else(|| self.schema.lookup(&canonical(name)))
    }

    /// A signal read, with its type and component labels.
    pub fn signal_node(&mut self, signal: SignalId, span: Span) -> ExprId {
        let width = self.schema.width(signal);
        let (ty, labels) = match &self.schema.signal(signal).layout {
            Layout::Scalar => (Ty::Scalar, Labels::None),
            Layout::Named(names) => (Ty::Vector(width as u16), Labels::Components(names.clone())),
            Layout::Joints => (
                Ty::Vector(width as u16),
                Labels::Joints((0..width as u16).collect()),
            ),
            Layout::Bodies { bodies, axes } => (
                Ty::Vector(width as u16),
                Labels::Bodies {
                    bodies: bodies.clone(),
                    axes: axes.clone(),
                },
            ),
        };
        let components = (0..width as u16).collect();
        self.add(HKind::Signal { signal, components }, ty, span, labels)
    }

    fn name(&mut self, name: &str, span: Span) -> Option<ExprId> {
        let key = canonical(name).into_owned();
        match self.scope.get(&key) {
            Some(Binding::Let(id)) => {
                let id = *id;
                return Some(self.let_ref(id, span));
            }
            Some(Binding::Constant(v)) => {
                let v = *v;
                return Some(self.add(HKind::Const(v), Ty::Scalar, span, Labels::None));
            }
            Some(Binding::Poisoned) => return None,
            Some(Binding::Param(id)) => return Some(*id),
            Some(Binding::Defining { state }) => {
                let state = *state;
                self.reads_itself(name, state.is_some(), span);
                return None;
            }
            None => {}
        }
        if let Some(signal) = self.lookup_signal(name) {
            return Some(self.signal_node(signal, span));
        }
        if !self.poisoned.contains(&key) {
            self.report_unknown_name(name, &key, span);
        }
        None
    }

    fn let_ref(&mut self, id: LetId, span: Span) -> ExprId {
        let info = &mut self.lets[id.0 as usize];
        info.used = true;
        let expr = info.expr;
        let (ty, labels) = (self.ty(expr), self.facts(expr).labels.clone());
        self.add(HKind::Let(id), ty, span, labels)
    }

    fn report_unknown_name(&mut self, name: &str, key: &str, span: Span) {
        let env = self.schema.env;
        let mut d = Diagnostic::new(Code::UnknownName, format!("unknown name `{name}`")).label(
            span,
            format!("not a signal of `{env}`, a constant or a `let`"),
        );
        let mut candidates: Vec<&str> = self.schema.all_names().collect();
        let let_names: Vec<String> = self.lets.iter().map(|l| l.name.clone()).collect();
        candidates.extend(let_names.iter().map(String::as_str));
        candidates.push("pi");
        if let Some(later) = self.later_lets.get(key).copied() {
            self.used_before_definition.insert(key.to_string());
            let help = if self.later_states.contains(key) {
                format!(
                    "move `state {name}` above its first use: a state is read after it is \
                     defined, as `{name}` (this step's value) or `prev({name})` (the last step's)"
                )
            } else {
                format!("move `let {name}` above its first use")
            };
            d = d.label(later, "defined here, after its use").help(help);
        } else if builtins::function(name).is_some() {
            d = d.help(format!("`{name}` is a function: call it as `{name}(...)`"));
        } else if !self.schema.joints_named(name).is_empty()
            || self.schema.joint_index(None, name).is_some()
        {
            d = d.help(format!(
                "joint names select components of per-joint signals, as in `q[{name}]`"
            ));
        } else {
            let help = super::names::foreign_name(name)
                .or_else(|| did_you_mean(name, candidates))
                .or_else(|| self.signal_by_meaning(name));
            d = d.maybe_help(help);
        }
        self.report(d);
    }

    /// A signal whose meaning mentions a word close to `name` (`height` ->
    /// `z`, the base height above the ground).
    fn signal_by_meaning(&self, name: &str) -> Option<String> {
        let words: Vec<(&str, usize)> = self
            .schema
            .signals
            .iter()
            .enumerate()
            .flat_map(|(i, s)| {
                s.meaning
                    .split(|c: char| !c.is_alphanumeric())
                    .map(move |w| (w, i))
            })
            .filter(|(w, _)| w.len() >= 4)
            .collect();
        let word = suggest(name, words.iter().map(|(w, _)| *w))?;
        let &(_, i) = words.iter().find(|(w, _)| *w == word)?;
        let signal = &self.schema.signals[i];
        Some(format!(
            "did you mean `{}`, the {}?",
            signal.name, signal.meaning
        ))
    }

    /// The common shape of operands that combine elementwise (scalars broadcast).
    pub fn broadcast(&mut self, operands: &[ExprId]) -> Option<(Ty, Labels)> {
        let mut first_vector: Option<ExprId> = None;
        for &op in operands {
            let Ty::Vector(n) = self.ty(op) else { continue };
            match first_vector {
                None => first_vector = Some(op),
                Some(first) if self.ty(first) != Ty::Vector(n) => {
                    let rows = [first, op].into_iter().find(|&e| self.several_rows(e));
                    let d = Diagnostic::new(
                        Code::ShapeMismatch,
                        format!(
                            "shapes do not match: {} and {}",
                            self.ty(first).describe(),
                            self.ty(op).describe()
                        ),
                    )
                    .label(self.span(op), self.ty(op).describe())
                    .label(self.span(first), self.ty(first).describe())
                    .help("pick matching components with `[...]`, or reduce a vector with `sum(...)`; scalars combine with anything");
                    let d = match rows {
                        Some(rows) => d.help(format!(
                            "{} holds several components per body: one axis of each body is \
                             `.x`, `.y` or `.z` (`force[foot].z`, one value per foot)",
                            self.ty(rows).describe()
                        )),
                        None => d,
                    };
                    self.report(d);
                    return None;
                }
                Some(_) => {}
            }
        }
        let Some(first) = first_vector else {
            return Some((Ty::Scalar, Labels::None));
        };
        let labels = self.facts(first).labels.clone();
        for &op in operands {
            if self.ty(op) != Ty::Scalar && !self.labels_line_up(first, op) {
                return None;
            }
        }
        let same_labels = operands
            .iter()
            .filter(|&&op| self.ty(op) != Ty::Scalar)
            .all(|&op| self.facts(op).labels == labels);
        Some((
            self.ty(first),
            if same_labels { labels } else { Labels::None },
        ))
    }

    /// Joint- or body-labelled vectors combine component by component only
    /// when each position holds the same part, or its mirror on the other
    /// side (`q[L] - q[R]`); anything else would mix parts silently.
    fn labels_line_up(&mut self, a: ExprId, b: ExprId) -> bool {
        let schema = self.schema;
        let parts = |labels: &Labels| -> Option<(Vec<u16>, bool)> {
            match labels {
                Labels::Joints(j) => Some((j.clone(), true)),
                Labels::Bodies { bodies, axes } => Some((
                    bodies
                        .iter()
                        .flat_map(|&r| std::iter::repeat_n(r, axes.len()))
                        .collect(),
                    false,
                )),
                _ => None,
            }
        };
        let (Some((pa, ja)), Some((pb, jb))) =
            (parts(&self.facts(a).labels), parts(&self.facts(b).labels))
        else {
            return true;
        };
        let name = |joints: bool, i: u16| {
            let list = if joints {
                &schema.joints
            } else {
                &schema.bodies
            };
            &list[i as usize]
        };
        let mismatch = pa
            .iter()
            .zip(&pb)
            .position(|(&x, &y)| ja != jb || name(ja, x).kind != name(jb, y).kind);
        let Some(at) = mismatch else { return true };
        let show = |joints: bool, i: u16| pbrsc_schema::Schema::part_label(name(joints, i));
        let (x, y) = (show(ja, pa[at]), show(jb, pb[at]));
        self.report(
            Diagnostic::new(
                Code::LabelMismatch,
                format!("these vectors pair `{x}` with `{y}` at component {at}"),
            )
            .label(self.span(b), format!("`{y}` here"))
            .label(self.span(a), format!("`{x}` here"))
            .help("select the same joints or bodies in the same order on both sides, or name them one by one"),
        );
        false
    }

    pub(super) fn binary(
        &mut self,
        op: BinaryOp,
        a: ExprId,
        b: ExprId,
        span: Span,
    ) -> Option<ExprId> {
        let (ty, labels) = self.broadcast(&[a, b])?;
        let divides_by_zero = op == BinaryOp::Div
            && self.value(a).is_none()
            && self.value(b).is_some_and(|v| v.components().contains(&0.0));
        if divides_by_zero {
            self.report(
                Diagnostic::new(Code::DivisionByZero, "division by zero")
                    .label(self.span(b), "this is 0")
                    .help("the result is infinite or NaN wherever it is evaluated"),
            );
        }
        Some(self.add(HKind::Binary(op, a, b), ty, span, labels))
    }

    fn vector(&mut self, items: &[ast::Expr], span: Span) -> Option<ExprId> {
        let checked: Vec<Option<ExprId>> = items.iter().map(|i| self.expr(i)).collect();
        let parts: Vec<ExprId> = checked.into_iter().collect::<Option<_>>()?;
        let width: usize = parts.iter().map(|&p| self.ty(p).width()).sum();
        if width == 0 || width > u16::MAX as usize {
            let why = if width == 0 {
                "an empty vector"
            } else {
                "a vector too long"
            };
            self.report(
                Diagnostic::new(Code::ShapeMismatch, format!("{why} has no meaning here"))
                    .label(span, why)
                    .help("a vector literal lists one or more components, like `[v.x, v.y]`"),
            );
            return None;
        }
        Some(self.add(
            HKind::Vector(parts),
            Ty::Vector(width as u16),
            span,
            Labels::None,
        ))
    }

    fn call(&mut self, func: &ast::Ident, args: &[ast::Expr], span: Span) -> Option<ExprId> {
        if self.functions.contains_key(canonical(&func.name).as_ref()) {
            return self.inline_call(func, args, span);
        }
        let Some(def) = builtins::function(&func.name) else {
            self.unknown_function(func, args);
            return None;
        };
        if !arity_ok(def.signature, args.len()) {
            self.wrong_arity(def, args, span);
            return None;
        }
        if def.signature == Signature::Prev {
            return self.prev(args, span);
        }
        let checked: Vec<Option<ExprId>> = args.iter().map(|a| self.expr(a)).collect();
        let args: Vec<ExprId> = checked.into_iter().collect::<Option<_>>()?;
        let builtin = def
            .resolve(args.len())
            .expect("every function but prev resolves");
        let reduces = matches!(
            builtin,
            Builtin::Min
                | Builtin::Max
                | Builtin::Sum
                | Builtin::Mean
                | Builtin::Norm
                | Builtin::Prod
                | Builtin::Any
                | Builtin::All
        );
        let width: usize = args.iter().map(|&a| self.ty(a).width()).sum();
        if reduces && width > u16::MAX as usize {
            self.report(
                Diagnostic::new(
                    Code::ShapeMismatch,
                    format!("`{}` of {width} components", def.name),
                )
                .label(span, format!("more than {} components", u16::MAX))
                .help("a vector has at most 65535 components"),
            );
            return None;
        }
        if reduces && let Some(&rows) = args.iter().find(|&&a| self.several_rows(a)) {
            self.reduce_over_rows(def.name, rows, span);
            return None;
        }
        if reduces && args.len() == 1 && self.ty(args[0]) == Ty::Scalar {
            self.reduce_scalar(def.name, args[0], span);
        }
        let (ty, labels) = if reduces {
            (Ty::Scalar, Labels::None)
        } else {
            self.broadcast(&args)?
        };
        Some(self.add(HKind::Call(builtin, args), ty, span, labels))
    }

    /// A reduction of one scalar returns it (`norm`: its size): most often a
    /// vector became a scalar by mistake (`v.x` for `v.xy`).
    fn reduce_scalar(&mut self, name: &str, arg: ExprId, span: Span) {
        let gives = match name {
            "norm" => "its absolute value (`abs(...)` says so)",
            "any" | "all" => "whether it is non-zero",
            _ => "it unchanged",
        };
        self.report(
            Diagnostic::new(Code::ReduceScalar, format!("`{name}` of a scalar"))
                .label(self.span(arg), "one number")
                .label(span, format!("gives {gives}"))
                .help(format!(
                    "to reduce a vector, pass the vector (`{name}(v.xy^2)`, not `{name}(v.x^2)`); \
                     for a scalar, leave out `{name}`"
                )),
        );
    }

    /// Rows of several bodies with several components each (`force[foot]`).
    fn several_rows(&self, e: ExprId) -> bool {
        matches!(&self.facts(e).labels, Labels::Bodies { bodies, axes } if bodies.len() > 1 && axes.len() > 1)
    }

    /// A reduction would fold every component of several bodies' rows into
    /// one number, where the field means one per body: refused, with both idioms.
    fn reduce_over_rows(&mut self, name: &str, rows: ExprId, span: Span) {
        let Labels::Bodies { bodies, axes } = self.facts(rows).labels.clone() else {
            return;
        };
        let per_axis: Vec<String> = axes.iter().map(|a| format!("x.{a}^2")).collect();
        let d = Diagnostic::new(
            Code::ReduceOverRows,
            format!(
                "`{name}` would reduce the rows of {} bodies ({} components each) into one number",
                bodies.len(),
                axes.len()
            ),
        )
        .label(self.span(rows), "rows of several bodies")
        .label(span, "one number for all of them")
        .help(format!(
            "per body, combine its components first (each body's norm is `sqrt({})`, one value \
             per body), then reduce over the bodies; for every component of every body at once, \
             reduce each axis (`x.{}`, ...) and combine those",
            per_axis.join(" + "),
            axes[0]
        ));
        self.report(d);
    }

    fn unknown_function(&mut self, func: &ast::Ident, args: &[ast::Expr]) {
        let name = &func.name;
        let is_value =
            self.lookup_signal(name).is_some() || self.scope.contains_key(canonical(name).as_ref());
        let help = if is_value {
            Some(format!(
                "`{name}` is a value, not a function: to multiply, write `{name} * (...)`"
            ))
        } else if let Some(ours) = super::names::foreign_function(name) {
            Some(ours.to_string())
        } else {
            let mut known: Vec<&str> = builtins::FUNCTIONS.iter().map(|f| f.name).collect();
            known.extend(self.functions.values().map(|f| f.def.name.name.as_str()));
            super::names::nearest(name, &known, 3)
                .map(|near| format!("the nearest functions: {near}"))
        };
        // Check the arguments anyway, for their own errors.
        for a in args {
            self.expr(a);
        }
        self.report(
            Diagnostic::new(Code::UnknownFunction, format!("unknown function `{name}`"))
                .label(func.span, "no built-in function has this name")
                .maybe_help(help),
        );
    }

    fn wrong_arity(&mut self, def: &builtins::FunctionDef, args: &[ast::Expr], span: Span) {
        for a in args {
            self.expr(a);
        }
        let expected = match def.signature {
            Signature::Map => "1 argument".to_string(),
            Signature::Broadcast(n) => format!("{n} arguments"),
            Signature::Reduce | Signature::MinMax => "one or more arguments".to_string(),
            Signature::Prev => "1 or 2 arguments".to_string(),
        };
        let (given, label) = match args.len() {
            1 => ("1 was given".to_string(), "1 argument".to_string()),
            n => (format!("{n} were given"), format!("{n} arguments")),
        };
        let message = format!(
            "`{}` takes {expected} ({}), but {given}",
            def.name, def.params
        );
        self.report(Diagnostic::new(Code::WrongArity, message).label(span, label));
    }

    fn prev(&mut self, args: &[ast::Expr], span: Span) -> Option<ExprId> {
        if let ExprKind::Name(name) = &args[0].kind
            && let Some(Binding::Defining { state: Some(id) }) =
                self.scope.get(canonical(name).as_ref())
        {
            let id = *id;
            return self.recur(id, args, span);
        }
        let x = self.expr(&args[0]);
        let lag = match args.get(1) {
            None => Some(1),
            Some(k) => {
                let k_id = self.expr(k);
                k_id.and_then(|id| self.lag_value(id))
            }
        };
        let (x, lag) = (x?, lag?);
        let total = lag + self.facts(x).max_lag;
        if total > MAX_LAG {
            let inner = self.facts(x).max_lag;
            self.report(
                Diagnostic::new(
                    Code::BadPrev,
                    format!("`prev` looks {total} steps back; the limit is {MAX_LAG}"),
                )
                .label(
                    span,
                    format!("{lag} steps back of an expression that already looks {inner} back"),
                )
                .help(format!("history is kept for at most {MAX_LAG} steps")),
            );
            return None;
        }
        let labels = self.facts(x).labels.clone();
        let past = self.add(HKind::Prev(x, lag), self.ty(x), span, labels);
        // `prev` of a state with `from INIT` reads INIT until it has a past.
        let init = match self.hir.get(x).kind {
            HKind::Let(l) => self.lets[l.0 as usize].init,
            _ => None,
        };
        match init {
            Some(init) => self.started_or(past, init, lag, span),
            None => Some(past),
        }
    }

    /// `past` once the episode is `lag` steps old, `init` before: `prev(1,
    /// lag)` is 0 exactly then (history starts at 0 at each reset), so the
    /// choice is an ordinary `if`, the same in every evaluator.
    fn started_or(&mut self, past: ExprId, init: ExprId, lag: u32, span: Span) -> Option<ExprId> {
        let one = self.add(HKind::Const(1.0), Ty::Scalar, span, Labels::None);
        let old_enough = self.add(HKind::Prev(one, lag), Ty::Scalar, span, Labels::None);
        let (ty, labels) = self.broadcast(&[old_enough, past, init])?;
        Some(self.add(HKind::If(old_enough, past, init), ty, span, labels))
    }

    /// `prev(NAME, k)` inside the definition of `state NAME`: its own past.
    fn recur(&mut self, id: LetId, args: &[ast::Expr], span: Span) -> Option<ExprId> {
        let lag = match args.get(1) {
            None => 1,
            Some(k) => {
                let k_id = self.expr(k)?;
                self.lag_value(k_id)?
            }
        };
        let shape = self.state_shape.clone()?;
        let past = self.add_with_units(
            HKind::Recur(id, lag),
            shape.ty,
            span,
            shape.labels.clone(),
            shape.units.clone(),
        );
        match self.state_init {
            Some(init) => self.started_or(past, init, lag, span),
            None => Some(past),
        }
    }

    fn quantity(&mut self, value: f64, unit: &ast::Ident, span: Span) -> Option<ExprId> {
        match super::units::parse(&unit.name) {
            Ok(dim) => Some(self.add_with_units(
                HKind::Const(value),
                Ty::Scalar,
                span,
                Labels::None,
                vec![super::units::Unit::Of(dim)],
            )),
            Err(why) => {
                self.report(
                    Diagnostic::new(Code::UnitMismatch, format!("`{}` is not a unit", unit.name))
                        .label(unit.span, why)
                        .help("write units as `m`, `m/s`, `rad/s^2`, `N m`"),
                );
                None
            }
        }
    }

    /// A `let` or `state` that reads its own current value.
    fn reads_itself(&mut self, name: &str, is_state: bool, span: Span) {
        let help = if is_state {
            format!(
                "a state reads its last value as `prev({name})`; its current value is being defined here"
            )
        } else {
            format!(
                "to carry a value from step to step, write `state {name} = ... prev({name}) ...`: \
                 a state reads its own last value, zero when an episode starts"
            )
        };
        self.report(
            Diagnostic::new(Code::SelfReference, format!("`{name}` reads itself"))
                .label(span, "used inside its own definition")
                .help(help),
        );
    }

    /// The lag argument of `prev`: a constant whole number from 1 to [`MAX_LAG`].
    /// Whether `id` reads a constant a curriculum schedules (`HKind::Param`),
    /// directly or through `let`s.
    fn reads_schedule(&self, id: ExprId) -> bool {
        let mut stack = vec![id];
        let mut seen = std::collections::HashSet::new();
        while let Some(e) = stack.pop() {
            if !seen.insert(e) {
                continue;
            }
            match &self.hir.get(e).kind {
                HKind::Param(_) => return true,
                HKind::Let(l) => stack.push(self.lets[l.0 as usize].expr),
                kind => stack.extend(super::value::children(kind)),
            }
        }
        false
    }

    fn lag_value(&mut self, id: ExprId) -> Option<u32> {
        let span = self.span(id);
        let problem = match self.value(id) {
            None if self.reads_schedule(id) => {
                "a curriculum moves this value during training: the lag must be a constant"
                    .to_string()
            }
            None => "the lag must be a constant".to_string(),
            Some(Value::Vector(_)) => "the lag must be a scalar".to_string(),
            Some(Value::Scalar(k)) if k.fract() != 0.0 || *k < 1.0 || *k > MAX_LAG as f64 => {
                format!("the lag is {k}")
            }
            Some(Value::Scalar(k)) => return Some(*k as u32),
        };
        self.report(
            Diagnostic::new(
                Code::BadPrev,
                format!("the lag of `prev` must be a whole number from 1 to {MAX_LAG}"),
            )
            .label(span, problem)
            .help("write `prev(x)` for the previous step, `prev(x, 2)` for the one before"),
        );
        None
    }
}
