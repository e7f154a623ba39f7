//! The built-in functions: names, arities, and their meaning on one number.
//!
//! The scalar semantics here are the language's definition; the checker's
//! constant folding, the IR's folding and the reference interpreter all use
//! them, and the compiled evaluator is tested against them.

use super::hir::{BinaryOp, UnaryOp};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Builtin {
    // elementwise, one argument
    Exp,
    Log,
    Sqrt,
    Abs,
    Sign,
    Sin,
    Cos,
    Tan,
    Tanh,
    Floor,
    // elementwise, broadcasting several arguments
    /// `sqexp(x, σ) = exp(-x^2 / σ)`
    Sqexp,
    /// `clamp(x, lo, hi) = min(max(x, lo), hi)`
    Clamp,
    /// `select(c, a, b)`: `a` where `c != 0`, else `b`
    Select,
    /// `min(a, b, ...)` of two or more arguments
    MinOf,
    MaxOf,
    // reductions to a scalar
    /// `min(v)` of one argument
    Min,
    Max,
    Sum,
    Mean,
    /// Euclidean norm
    Norm,
    Prod,
}

/// How a function is called.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Signature {
    /// One argument of any shape; the result has its shape.
    Map,
    /// Exactly this many arguments of compatible shapes (scalars broadcast).
    Broadcast(usize),
    /// One or more arguments, laid end to end and reduced to a scalar.
    Reduce,
    /// `min`/`max`: one argument reduces, two or more compare elementwise.
    MinMax,
    /// `prev(x)` or `prev(x, k)`.
    Prev,
}

/// A function name as the language knows it (before `min`/`max` are told apart by arity).
#[derive(Clone, Copy, Debug)]
pub(crate) struct FunctionDef {
    pub name: &'static str,
    pub signature: Signature,
    /// Argument names for arity messages.
    pub params: &'static str,
    builtin: Option<Builtin>,
}

const fn def(
    name: &'static str,
    signature: Signature,
    params: &'static str,
    builtin: Option<Builtin>,
) -> FunctionDef {
    FunctionDef {
        name,
        signature,
        params,
        builtin,
    }
}

#[rustfmt::skip]
pub const FUNCTIONS: &[FunctionDef] = &[
    def("exp", Signature::Map, "x", Some(Builtin::Exp)),
    def("log", Signature::Map, "x", Some(Builtin::Log)),
    def("sqrt", Signature::Map, "x", Some(Builtin::Sqrt)),
    def("abs", Signature::Map, "x", Some(Builtin::Abs)),
    def("sign", Signature::Map, "x", Some(Builtin::Sign)),
    def("sin", Signature::Map, "x", Some(Builtin::Sin)),
    def("cos", Signature::Map, "x", Some(Builtin::Cos)),
    def("tan", Signature::Map, "x", Some(Builtin::Tan)),
    def("tanh", Signature::Map, "x", Some(Builtin::Tanh)),
    def("floor", Signature::Map, "x", Some(Builtin::Floor)),
    def("sqexp", Signature::Broadcast(2), "x, σ", Some(Builtin::Sqexp)),
    def("clamp", Signature::Broadcast(3), "x, lo, hi", Some(Builtin::Clamp)),
    def("select", Signature::Broadcast(3), "condition, a, b", Some(Builtin::Select)),
    def("min", Signature::MinMax, "v, or a, b, ...", None),
    def("max", Signature::MinMax, "v, or a, b, ...", None),
    def("sum", Signature::Reduce, "x, ...", Some(Builtin::Sum)),
    def("mean", Signature::Reduce, "x, ...", Some(Builtin::Mean)),
    def("norm", Signature::Reduce, "x, ...", Some(Builtin::Norm)),
    def("prod", Signature::Reduce, "x, ...", Some(Builtin::Prod)),
    def("prev", Signature::Prev, "x, or x, k", None),
];

pub fn function(name: &str) -> Option<&'static FunctionDef> {
    FUNCTIONS.iter().find(|f| f.name == name)
}

impl FunctionDef {
    /// The builtin a call resolves to, given its number of arguments
    /// (`None` for `prev`, which is not a function of values).
    pub fn resolve(&self, n_args: usize) -> Option<Builtin> {
        match self.name {
            "min" if n_args == 1 => Some(Builtin::Min),
            "min" => Some(Builtin::MinOf),
            "max" if n_args == 1 => Some(Builtin::Max),
            "max" => Some(Builtin::MaxOf),
            _ => self.builtin,
        }
    }
}

impl Builtin {
    /// The one-argument elementwise function, if this is one.
    pub fn map(self, x: f64) -> Option<f64> {
        Some(match self {
            Builtin::Exp => x.exp(),
            Builtin::Log => x.ln(),
            Builtin::Sqrt => x.sqrt(),
            Builtin::Abs => x.abs(),
            Builtin::Sign => sign(x),
            Builtin::Sin => x.sin(),
            Builtin::Cos => x.cos(),
            Builtin::Tan => x.tan(),
            Builtin::Tanh => x.tanh(),
            Builtin::Floor => x.floor(),
            _ => return None,
        })
    }
}

/// `-1`, `0` or `1` (NaN stays NaN).
pub fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        x * 0.0
    }
}

pub(crate) fn truth(x: f64) -> bool {
    x != 0.0
}

fn flag(b: bool) -> f64 {
    if b { 1.0 } else { 0.0 }
}

pub(crate) fn unary(op: UnaryOp, x: f64) -> f64 {
    match op {
        UnaryOp::Neg => -x,
        UnaryOp::Not => flag(!truth(x)),
    }
}

/// `min`/`max` ignore a NaN operand (IEEE minNum/maxNum), like `f64::min`.
pub fn binary(op: BinaryOp, a: f64, b: f64) -> f64 {
    match op {
        BinaryOp::Add => a + b,
        BinaryOp::Sub => a - b,
        BinaryOp::Mul => a * b,
        BinaryOp::Div => a / b,
        BinaryOp::Pow => a.powf(b),
        BinaryOp::Lt => flag(a < b),
        BinaryOp::Le => flag(a <= b),
        BinaryOp::Gt => flag(a > b),
        BinaryOp::Ge => flag(a >= b),
        BinaryOp::Eq => flag(a == b),
        BinaryOp::Ne => flag(a != b),
        BinaryOp::And => flag(truth(a) && truth(b)),
        BinaryOp::Or => flag(truth(a) || truth(b)),
    }
}

pub fn sqexp(x: f64, sigma: f64) -> f64 {
    (-(x * x) / sigma).exp()
}

pub fn clamp(x: f64, lo: f64, hi: f64) -> f64 {
    x.max(lo).min(hi)
}
