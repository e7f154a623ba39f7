//! The meaning of a checked expression, by direct evaluation in f64.
//!
//! [`evaluate`] walks the tree; the caller supplies its leaves (signals,
//! `let` values, history) through [`Leaves`]. The checker uses it to fold
//! constants, and the reference interpreter in `eval::reference` to compute
//! rewards env by env, as the oracle the compiled evaluator is tested against.

use super::builtins::{self, Builtin, truth};

fn flag(b: bool) -> f64 {
    if b { 1.0 } else { 0.0 }
}
use super::hir::{ExprId, HKind, Hir, LetId, Ty};
use pbrsc_schema::SignalId;

#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Scalar(f64),
    Vector(Vec<f64>),
}

impl Value {
    pub fn zero(ty: Ty) -> Value {
        match ty {
            Ty::Scalar => Value::Scalar(0.0),
            Ty::Vector(n) => Value::Vector(vec![0.0; n as usize]),
        }
    }

    /// Component `i` (a scalar is its own every component: it broadcasts).
    pub fn at(&self, i: usize) -> f64 {
        match self {
            Value::Scalar(x) => *x,
            Value::Vector(v) => v[i],
        }
    }

    pub fn components(&self) -> &[f64] {
        match self {
            Value::Scalar(x) => std::slice::from_ref(x),
            Value::Vector(v) => v,
        }
    }

    pub fn as_scalar(&self) -> Option<f64> {
        match self {
            Value::Scalar(x) => Some(*x),
            Value::Vector(_) => None,
        }
    }

    pub fn is_finite(&self) -> bool {
        self.components().iter().all(|x| x.is_finite())
    }
}

/// Where an evaluation gets what the tree does not contain.
pub trait Leaves {
    /// The current value of these components of a signal.
    fn signal(&mut self, signal: SignalId, components: &[u16], ty: Ty) -> Value;
    /// The value of a `let`.
    fn let_value(&mut self, id: LetId) -> Value;
    /// The value that the `Prev` node `node`'s operand had `lag` steps ago.
    fn prev(&mut self, node: ExprId, lag: u32, ty: Ty) -> Value;
    /// The value `state` had `lag` steps ago.
    fn recur(&mut self, state: LetId, lag: u32, ty: Ty) -> Value;
    /// The factor of scheduled constant `k` now.
    fn param(&mut self, k: u16) -> f64;
}

/// Evaluates `id` and everything below it.
pub fn evaluate(hir: &Hir, id: ExprId, leaves: &mut dyn Leaves) -> Value {
    let expr = hir.get(id);
    match &expr.kind {
        HKind::Signal { signal, components } => leaves.signal(*signal, components, expr.ty),
        HKind::Let(l) => leaves.let_value(*l),
        HKind::Prev(_, lag) => leaves.prev(id, *lag, expr.ty),
        HKind::Recur(state, lag) => leaves.recur(*state, *lag, expr.ty),
        HKind::Param(k) => Value::Scalar(leaves.param(*k)),
        kind => {
            let args: Vec<Value> = children(kind)
                .iter()
                .map(|&c| evaluate(hir, c, leaves))
                .collect();
            apply(kind, expr.ty, &args)
        }
    }
}

/// The operands of a node, in the order [`apply`] takes their values.
pub fn children(kind: &HKind) -> Vec<ExprId> {
    match kind {
        HKind::Const(_)
        | HKind::Signal { .. }
        | HKind::Let(_)
        | HKind::Recur(..)
        | HKind::Param(_) => vec![],
        HKind::Pick { base, .. } => vec![*base],
        HKind::Unary(_, x) | HKind::Prev(x, _) => vec![*x],
        HKind::Binary(_, a, b) => vec![*a, *b],
        HKind::If(c, a, b) => vec![*c, *a, *b],
        HKind::Call(_, args) | HKind::Vector(args) => args.clone(),
    }
}

fn elementwise(ty: Ty, f: impl Fn(usize) -> f64) -> Value {
    match ty {
        Ty::Scalar => Value::Scalar(f(0)),
        Ty::Vector(n) => Value::Vector((0..n as usize).map(f).collect()),
    }
}

/// The value of one node whose operands have the values `args`. Leaves
/// (`Signal`, `Let`, `Prev`) are not handled here.
pub fn apply(kind: &HKind, ty: Ty, args: &[Value]) -> Value {
    match kind {
        HKind::Const(c) => Value::Scalar(*c),
        HKind::Pick { components, .. } => pick(&args[0], components, ty),
        HKind::Unary(op, _) => elementwise(ty, |i| builtins::unary(*op, args[0].at(i))),
        HKind::Binary(op, _, _) => {
            elementwise(ty, |i| builtins::binary(*op, args[0].at(i), args[1].at(i)))
        }
        HKind::If(..) => elementwise(ty, |i| {
            if truth(args[0].at(i)) {
                args[1].at(i)
            } else {
                args[2].at(i)
            }
        }),
        HKind::Vector(_) => Value::Vector(concat(args)),
        HKind::Call(builtin, _) => call(*builtin, ty, args),
        HKind::Signal { .. }
        | HKind::Let(_)
        | HKind::Prev(..)
        | HKind::Recur(..)
        | HKind::Param(_) => {
            unreachable!("leaves are evaluated by the caller")
        }
    }
}

fn pick(base: &Value, components: &[u16], ty: Ty) -> Value {
    match ty {
        Ty::Scalar => Value::Scalar(base.at(components[0] as usize)),
        Ty::Vector(_) => Value::Vector(components.iter().map(|&c| base.at(c as usize)).collect()),
    }
}

fn concat(args: &[Value]) -> Vec<f64> {
    args.iter()
        .flat_map(|a| a.components().iter().copied())
        .collect()
}

fn call(builtin: Builtin, ty: Ty, args: &[Value]) -> Value {
    let at = |a: usize, i: usize| args[a].at(i);
    match builtin {
        Builtin::Sqexp => elementwise(ty, |i| builtins::sqexp(at(0, i), at(1, i))),
        Builtin::Clamp => elementwise(ty, |i| builtins::clamp(at(0, i), at(1, i), at(2, i))),
        Builtin::Select => elementwise(ty, |i| if truth(at(0, i)) { at(1, i) } else { at(2, i) }),
        Builtin::MinOf => elementwise(ty, |i| {
            args.iter().map(|a| a.at(i)).fold(f64::NAN, f64::min)
        }),
        Builtin::MaxOf => elementwise(ty, |i| {
            args.iter().map(|a| a.at(i)).fold(f64::NAN, f64::max)
        }),
        Builtin::Min => Value::Scalar(concat(args).into_iter().fold(f64::NAN, f64::min)),
        Builtin::Max => Value::Scalar(concat(args).into_iter().fold(f64::NAN, f64::max)),
        Builtin::Sum => Value::Scalar(concat(args).iter().sum()),
        Builtin::Prod => Value::Scalar(concat(args).iter().product()),
        Builtin::Mean => {
            let all = concat(args);
            Value::Scalar(all.iter().sum::<f64>() / all.len() as f64)
        }
        Builtin::Norm => Value::Scalar(concat(args).iter().map(|x| x * x).sum::<f64>().sqrt()),
        Builtin::Atan2 => elementwise(ty, |i| at(0, i).atan2(at(1, i))),
        Builtin::Mod => elementwise(ty, |i| super::builtins::floored_mod(at(0, i), at(1, i))),
        Builtin::Any => Value::Scalar(flag(concat(args).into_iter().any(truth))),
        Builtin::All => Value::Scalar(flag(concat(args).into_iter().all(truth))),
        map => elementwise(ty, |i| map.map(at(0, i)).expect("a one-argument function")),
    }
}
