//! The checker's working state: the arena being built, what is known about each node, the scope.

use super::hir::{ExprId, HExpr, HKind, Hir, LetId, Ty};
use super::units::Unit;
use super::value::{self, Value};
use crate::diag::{Code, Diagnostic};
use crate::source::Span;
use pbrsc_schema::{Schema, SignalId, SignalKind};
use std::collections::{HashMap, HashSet};

/// How a vector's components may be named in `.x` and `[L.knee]`.
#[derive(Clone, Debug, PartialEq)]
pub enum Labels {
    /// Numbers only.
    None,
    /// One component per joint, these joints (indices into the schema's joints) in this order.
    Joints(Vec<u16>),
    /// Named components (`x y z`, `x y yaw`, `L R`).
    Components(Vec<&'static str>),
    /// Rows of bodies (indices into the schema's bodies), each with these
    /// named components, body-major.
    Bodies {
        bodies: Vec<u16>,
        axes: Vec<&'static str>,
    },
}

/// A read of the action or the episode flags, which a potential may not make.
#[derive(Clone, Debug)]
pub struct Forbidden {
    pub signal: SignalId,
    pub span: Span,
    /// The `let` (name and definition span) the read came through, if any.
    pub via_let: Option<(String, Span)>,
}

/// What the checker knows about a node beyond its type.
#[derive(Clone, Debug)]
pub struct Facts {
    pub labels: Labels,
    /// The value, when the node is a constant.
    pub value: Option<Value>,
    pub forbidden: Option<Forbidden>,
    /// Reads `failed`, `timeout` or `done`.
    pub reads_episode: bool,
    /// How many steps of history the node needs.
    pub max_lag: u32,
    /// The unit of each component (one entry per component).
    pub units: Vec<Unit>,
}

pub struct LetInfo {
    pub name: String,
    pub name_span: Span,
    pub expr: ExprId,
    pub used: bool,
    /// A `state`: its definition may read its own past through `prev`.
    pub state: bool,
    /// A state's `from` value: what `prev` of it reads before it has a past.
    pub init: Option<ExprId>,
}

pub enum Binding {
    Let(LetId),
    Constant(f64),
    /// A `let` whose definition had errors: uses of it report nothing more.
    Poisoned,
    /// A parameter of the user function being inlined: its argument.
    Param(ExprId),
    /// The name of the `let` or `state` being defined, inside its own definition.
    Defining {
        state: Option<LetId>,
    },
}

/// A user function: checked once where it is defined, inlined where it is called.
pub struct FnInfo {
    pub def: crate::syntax::ast::FnDef,
    pub used: bool,
    /// Its definition had errors: calls of it report nothing more.
    pub broken: bool,
}

/// What `prev(NAME)` of the state being defined reads: its assumed type,
/// labels and units (see `Checker::check_state`).
#[derive(Clone, Debug, PartialEq)]
pub struct StateShape {
    pub ty: Ty,
    pub labels: Labels,
    pub units: Vec<Unit>,
}

pub struct Checker<'s> {
    pub schema: &'s Schema,
    pub hir: Hir,
    pub facts: Vec<Facts>,
    pub lets: Vec<LetInfo>,
    /// Names in scope, by canonical spelling.
    pub scope: HashMap<String, Binding>,
    /// `let`s and `state`s defined further down, for "defined later" notes.
    pub later_lets: HashMap<String, Span>,
    /// Which of `later_lets` are `state`s.
    pub later_states: HashSet<String>,
    /// Names of `let`s that did not parse: their uses report nothing more.
    pub poisoned: HashSet<String>,
    /// Names used (and reported) before their `let`.
    pub used_before_definition: HashSet<String>,
    pub diagnostics: Vec<Diagnostic>,
    /// User functions, by canonical name.
    pub functions: HashMap<String, FnInfo>,
    /// Functions being inlined, innermost last (to refuse recursion).
    pub inlining: Vec<String>,
    /// Expression nodes made inside inlined bodies so far, over the whole
    /// spec: bounded by `functions::MAX_INLINED_NODES`, so that functions
    /// calling functions several times cannot grow without end.
    pub inlined_nodes: usize,
    /// Whether the limit on inlined nodes was reported (it is, once).
    pub inline_limit_reported: bool,
    /// The assumed shape of the state being defined, while its definition is checked.
    pub state_shape: Option<StateShape>,
    /// The `from` value of the state being defined, if it has one.
    pub state_init: Option<ExprId>,
    /// The `let`s a `curriculum` schedules, by canonical name: each one's
    /// factor is the leaf `HKind::Param(index)`.
    pub scheduled: HashMap<String, Scheduled>,
    /// The scheduled constants that passed their checks, by index.
    pub params: Vec<super::ParamDef>,
}

/// A `let` that a `curriculum` names.
pub struct Scheduled {
    pub index: u16,
    /// The name in the `curriculum` line.
    pub span: crate::source::Span,
    /// The number its definition writes, once checked (`None` before, or
    /// when it writes something else).
    pub value: Option<f64>,
}

/// Built-in constants, by canonical name.
pub const CONSTANTS: &[(&str, f64)] = &[("pi", std::f64::consts::PI)];

impl<'s> Checker<'s> {
    pub fn new(schema: &'s Schema) -> Self {
        let scope = CONSTANTS
            .iter()
            .map(|&(name, v)| (name.to_string(), Binding::Constant(v)))
            .collect();
        Checker {
            schema,
            hir: Hir::default(),
            facts: Vec::new(),
            lets: Vec::new(),
            scope,
            later_lets: HashMap::new(),
            later_states: HashSet::new(),
            poisoned: HashSet::new(),
            used_before_definition: HashSet::new(),
            diagnostics: Vec::new(),
            functions: HashMap::new(),
            inlining: Vec::new(),
            inlined_nodes: 0,
            inline_limit_reported: false,
            state_shape: None,
            state_init: None,
            scheduled: HashMap::new(),
            params: Vec::new(),
        }
    }

    pub fn report(&mut self, diagnostic: Diagnostic) {
        self.diagnostics.push(diagnostic);
    }

    pub fn ty(&self, id: ExprId) -> Ty {
        self.hir.get(id).ty
    }

    pub fn span(&self, id: ExprId) -> Span {
        self.hir.get(id).span
    }

    pub fn facts(&self, id: ExprId) -> &Facts {
        &self.facts[id.0 as usize]
    }

    pub fn value(&self, id: ExprId) -> Option<&Value> {
        self.facts(id).value.as_ref()
    }

    /// Adds a node, working out its facts from its operands. Constants are
    /// folded here; one that is not finite is reported where it first appears.
    pub fn add(&mut self, kind: HKind, ty: Ty, span: Span, labels: Labels) -> ExprId {
        if !self.inlining.is_empty() {
            self.inlined_nodes += 1;
        }
        let units = self.derive_units(&kind, ty, span);
        self.add_with_units(kind, ty, span, labels, units)
    }

    /// Like [`Checker::add`], with the units given (a number with a unit).
    pub fn add_with_units(
        &mut self,
        kind: HKind,
        ty: Ty,
        span: Span,
        labels: Labels,
        units: Vec<Unit>,
    ) -> ExprId {
        let mut facts = self.derive_facts(&kind, ty, span, labels);
        facts.units = units;
        let newly_infinite = facts.value.as_ref().is_some_and(|v| !v.is_finite())
            && !matches!(kind, HKind::Let(_))
            && value::children(&kind)
                .iter()
                .all(|&c| self.value(c).is_some_and(Value::is_finite));
        if newly_infinite {
            let shown = facts.value.as_ref().map(show_value).unwrap_or_default();
            self.report(
                Diagnostic::new(
                    Code::NonFiniteConstant,
                    format!("this constant evaluates to {shown}"),
                )
                .label(span, "not a finite number")
                .help("rewards must stay finite: check for an overflow or a division by zero"),
            );
        }
        self.hir.push(HExpr { kind, ty, span });
        self.facts.push(facts);
        ExprId(self.hir.len() as u32 - 1)
    }

    fn signal_facts(&self, signal: SignalId, span: Span, labels: Labels) -> Facts {
        let kind = self.schema.signal(signal).kind;
        let forbidden =
            matches!(kind, SignalKind::Action | SignalKind::Episode).then(|| Forbidden {
                signal,
                span,
                via_let: None,
            });
        Facts {
            labels,
            value: None,
            forbidden,
            reads_episode: kind == SignalKind::Episode,
            max_lag: 0,
            units: Vec::new(),
        }
    }

    fn derive_facts(&self, kind: &HKind, ty: Ty, span: Span, labels: Labels) -> Facts {
        match kind {
            HKind::Const(c) => Facts {
                labels,
                value: Some(Value::Scalar(*c)),
                forbidden: None,
                reads_episode: false,
                max_lag: 0,
                units: Vec::new(),
            },
            // A scheduled constant's factor: not a constant, whatever it
            // starts at, so nothing that needs one (a lag, an exponent) takes it.
            HKind::Param(_) => Facts {
                labels,
                value: None,
                forbidden: None,
                reads_episode: false,
                max_lag: 0,
                units: Vec::new(),
            },
            HKind::Recur(_, lag) => Facts {
                labels,
                value: None,
                forbidden: None,
                reads_episode: false,
                max_lag: *lag,
                units: Vec::new(),
            },
            HKind::Signal { signal, .. } => self.signal_facts(*signal, span, labels),
            HKind::Let(l) => {
                let info = &self.lets[l.0 as usize];
                let mut facts = self.facts(info.expr).clone();
                if let Some(f) = &mut facts.forbidden {
                    f.via_let.get_or_insert((info.name.clone(), info.name_span));
                }
                facts.labels = labels;
                facts
            }
            _ => {
                let children = value::children(kind);
                let child_facts: Vec<&Facts> = children.iter().map(|&c| self.facts(c)).collect();
                let is_prev = matches!(kind, HKind::Prev(..));
                let value = if is_prev || child_facts.iter().any(|f| f.value.is_none()) {
                    None
                } else {
                    let args: Vec<Value> = child_facts
                        .iter()
                        .map(|f| f.value.clone().expect("checked"))
                        .collect();
                    Some(value::apply(kind, ty, &args))
                };
                let lag = if let HKind::Prev(_, lag) = kind {
                    *lag
                } else {
                    0
                };
                Facts {
                    labels,
                    value,
                    forbidden: child_facts.iter().find_map(|f| f.forbidden.clone()),
                    reads_episode: child_facts.iter().any(|f| f.reads_episode),
                    max_lag: lag + child_facts.iter().map(|f| f.max_lag).max().unwrap_or(0),
                    units: Vec::new(),
                }
            }
        }
    }
}

/// A constant for a message: `inf`, `NaN`, `[1, inf]`.
pub fn show_value(value: &Value) -> String {
    match value {
        Value::Scalar(x) => format!("{x}"),
        Value::Vector(v) => {
            let parts: Vec<String> = v.iter().map(|x| format!("{x}")).collect();
            format!("[{}]", parts.join(", "))
        }
    }
}
