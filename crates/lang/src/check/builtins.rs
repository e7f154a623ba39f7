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
    /// The inverse sine and cosine (radians; NaN outside [-1, 1]).
    Asin,
    Acos,
    Tanh,
    Floor,
    /// The error function.
    Erf,
    /// An angle wrapped into (-pi, pi].
    Wrap,
    // elementwise, broadcasting several arguments
    /// `sqexp(x, σ) = exp(-x^2 / σ)`
    Sqexp,
    /// `clamp(x, lo, hi) = min(max(x, lo), hi)`
    Clamp,
    /// `select(c, a, b)`: `a` where `c != 0`, else `b`
    Select,
    /// `atan2(y, x)`: the angle of the point `(x, y)`, in (-pi, pi]
    Atan2,
    /// `mod(a, b)`, written `a % b` too: the floored remainder, with the sign of `b`.
    Mod,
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
    /// 1 if any component is non-zero, else 0
    Any,
    /// 1 if every component is non-zero, else 0
    All,
}

/// How a function is called.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Signature {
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
pub struct FunctionDef {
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
    def("asin", Signature::Map, "x", Some(Builtin::Asin)),
    def("acos", Signature::Map, "x", Some(Builtin::Acos)),
    def("tanh", Signature::Map, "x", Some(Builtin::Tanh)),
    def("floor", Signature::Map, "x", Some(Builtin::Floor)),
    def("erf", Signature::Map, "x", Some(Builtin::Erf)),
    def("wrap", Signature::Map, "angle", Some(Builtin::Wrap)),
    def("atan2", Signature::Broadcast(2), "y, x", Some(Builtin::Atan2)),
    def("mod", Signature::Broadcast(2), "a, b", Some(Builtin::Mod)),
    def("sqexp", Signature::Broadcast(2), "x, σ", Some(Builtin::Sqexp)),
    def("clamp", Signature::Broadcast(3), "x, lo, hi", Some(Builtin::Clamp)),
    def("select", Signature::Broadcast(3), "condition, a, b", Some(Builtin::Select)),
    def("min", Signature::MinMax, "v, or a, b, ...", None),
    def("max", Signature::MinMax, "v, or a, b, ...", None),
    def("sum", Signature::Reduce, "x, ...", Some(Builtin::Sum)),
    def("mean", Signature::Reduce, "x, ...", Some(Builtin::Mean)),
    def("norm", Signature::Reduce, "x, ...", Some(Builtin::Norm)),
    def("prod", Signature::Reduce, "x, ...", Some(Builtin::Prod)),
    def("any", Signature::Reduce, "x, ...", Some(Builtin::Any)),
    def("all", Signature::Reduce, "x, ...", Some(Builtin::All)),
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
    /// The name as written in specs and in the IR dump.
    pub fn name(self) -> &'static str {
        match self {
            Builtin::Exp => "exp",
            Builtin::Log => "log",
            Builtin::Sqrt => "sqrt",
            Builtin::Abs => "abs",
            Builtin::Sign => "sign",
            Builtin::Sin => "sin",
            Builtin::Cos => "cos",
            Builtin::Tan => "tan",
            Builtin::Asin => "asin",
            Builtin::Acos => "acos",
            Builtin::Tanh => "tanh",
            Builtin::Floor => "floor",
            Builtin::Erf => "erf",
            Builtin::Wrap => "wrap",
            Builtin::Atan2 => "atan2",
            Builtin::Mod => "mod",
            Builtin::Sqexp => "sqexp",
            Builtin::Clamp => "clamp",
            Builtin::Select => "select",
            Builtin::MinOf | Builtin::Min => "min",
            Builtin::MaxOf | Builtin::Max => "max",
            Builtin::Sum => "sum",
            Builtin::Mean => "mean",
            Builtin::Norm => "norm",
            Builtin::Prod => "prod",
            Builtin::Any => "any",
            Builtin::All => "all",
        }
    }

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
            Builtin::Asin => x.asin(),
            Builtin::Acos => x.acos(),
            Builtin::Tanh => x.tanh(),
            Builtin::Floor => x.floor(),
            Builtin::Erf => erf(x),
            Builtin::Wrap => wrap(x),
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

pub fn truth(x: f64) -> bool {
    x != 0.0
}

fn flag(b: bool) -> f64 {
    if b { 1.0 } else { 0.0 }
}

pub fn unary(op: UnaryOp, x: f64) -> f64 {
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
        BinaryOp::Rem => floored_mod(a, b),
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

/// The error function, to within about 1e-15 (f64): a series near 0 and
/// a continued fraction of the complement further out.
pub fn erf(x: f64) -> f64 {
    if x.is_nan() {
        return x;
    }
    let a = x.abs();
    let value = if a < 2.5 {
        // erf(x) = 2/sqrt(pi) * sum (-1)^n x^(2n+1) / (n! (2n+1))
        let mut term = a;
        let mut sum = a;
        let x2 = a * a;
        let mut n = 0.0;
        while term.abs() > 1e-17 * sum.abs() {
            n += 1.0;
            term *= -x2 / n;
            sum += term / (2.0 * n + 1.0);
        }
        sum * std::f64::consts::FRAC_2_SQRT_PI
    } else if a < 27.0 {
        // erfc(x) = exp(-x^2)/sqrt(pi) / (x + 1/2/(x + 1/(x + 3/2/(x + ...))))
        let mut fraction = 0.0;
        for k in (1..60).rev() {
            fraction = (k as f64 / 2.0) / (a + fraction);
        }
        let erfc = (-a * a).exp() / std::f64::consts::PI.sqrt() / (a + fraction);
        1.0 - erfc
    } else {
        1.0
    };
    value.copysign(x)
}

/// `x` wrapped into (-pi, pi] by whole turns.
pub fn wrap(x: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let turned = x - TAU * ((x + PI) / TAU).floor();
    // `floor` puts -pi in [-pi, pi); the interval is closed at +pi.
    if turned <= -PI { turned + TAU } else { turned }
}

/// The floored remainder `a - b floor(a / b)`, computed from the truncated
/// one (exact where that is): the sign of `b`, as Python's `%`; NaN for `b = 0`.
pub fn floored_mod(a: f64, b: f64) -> f64 {
    let r = a % b;
    if r != 0.0 && (r < 0.0) != (b < 0.0) {
        r + b
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn erf_matches_known_values() {
        for (x, want) in [
            (0.0, 0.0),
            (0.5, 0.520_499_877_813_046_5),
            (1.0, 0.842_700_792_949_714_9),
            (2.0, 0.995_322_265_018_952_7),
            (3.0, 0.999_977_909_503_001_4),
            (-1.0, -0.842_700_792_949_714_9),
        ] {
            assert!((erf(x) - want).abs() < 1e-14, "erf({x}) = {}", erf(x));
        }
        assert_eq!(erf(40.0), 1.0);
    }

    #[test]
    fn wrap_lands_in_the_half_open_interval() {
        use std::f64::consts::PI;
        assert!((wrap(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap(-PI) - PI).abs() < 1e-12);
        assert!((wrap(0.5) - 0.5).abs() < 1e-15);
        assert!((wrap(-7.0) - (-7.0 + 2.0 * PI)).abs() < 1e-12);
    }
}
