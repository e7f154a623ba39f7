//! The units of each node, derived from its operands' (rules in `units.rs`
//! and ARCHITECTURE "Language"): sums and comparisons agree, products
//! multiply, `exp`-like functions take pure numbers, angles go into `sin`.

use super::builtins::Builtin;
use super::context::Checker;
use super::hir::{BinaryOp, ExprId, HKind, Ty, UnaryOp};
use super::units::{self, Dim, MAX_HALVES, PowerProblem, Unit};
use super::value::Value;
use crate::diag::{Code, Diagnostic};
use crate::source::Span;

/// A dimension in a message: `in m/s`, or `a pure number`.
fn show(d: Dim) -> String {
    if d.is_one() {
        "a pure number".to_string()
    } else {
        format!("in {d}")
    }
}

/// A dimension in a sentence: `m/s`, or `no unit`.
fn name(d: Dim) -> String {
    if d.is_one() {
        "no unit".to_string()
    } else {
        d.to_string()
    }
}

/// Component `i` of a unit list (one entry broadcasts).
fn at(units: &[Unit], i: usize) -> Unit {
    match units {
        [] => Unit::Bare,
        [one] => *one,
        many => many[i.min(many.len() - 1)],
    }
}

impl Checker<'_> {
    fn units_of(&self, id: ExprId) -> &[Unit] {
        &self.facts(id).units
    }

    /// The units of a node about to be added; a mismatch is reported at `span`.
    pub fn derive_units(&mut self, kind: &HKind, ty: Ty, span: Span) -> Vec<Unit> {
        let width = ty.width();
        match kind {
            HKind::Const(_) | HKind::Param(_) => vec![Unit::Bare],
            HKind::Signal { signal, components } => {
                let def = self.schema.signal(*signal);
                let all = units::parse_signal_units(def.unit, self.schema.width(*signal))
                    .unwrap_or_default();
                components.iter().map(|&c| at(&all, c as usize)).collect()
            }
            HKind::Let(l) => self.units_of(self.lets[l.0 as usize].expr).to_vec(),
            HKind::Recur(..) => self
                .state_shape
                .as_ref()
                .map(|s| s.units.clone())
                .unwrap_or_default(),
            HKind::Pick { base, components } => {
                let base = self.units_of(*base);
                components.iter().map(|&c| at(base, c as usize)).collect()
            }
            HKind::Prev(x, _) => self.units_of(*x).to_vec(),
            HKind::Vector(parts) => parts
                .iter()
                .flat_map(|&p| {
                    let w = self.ty(p).width();
                    let u = self.units_of(p);
                    (0..w).map(move |i| at(u, i))
                })
                .collect(),
            HKind::Unary(UnaryOp::Neg, x) => self.units_of(*x).to_vec(),
            HKind::Unary(UnaryOp::Not, _) => vec![Unit::ONE],
            HKind::If(_, a, b) => self.agreeing(&[*a, *b], width, span, "the branches"),
            HKind::Binary(op, a, b) => self.binary_units(*op, *a, *b, width, span),
            HKind::Call(builtin, args) => self.call_units(*builtin, args, width, span),
        }
    }

    /// The common unit of operands that must agree, component by component.
    fn agreeing(&mut self, ops: &[ExprId], width: usize, span: Span, what: &str) -> Vec<Unit> {
        let mut out = Vec::with_capacity(width);
        let mut reported = false;
        for i in 0..width {
            let mut unit = Unit::Bare;
            let mut first: Option<ExprId> = None;
            for &op in ops {
                let u = at(self.units_of(op), i);
                match Unit::agree(unit, u) {
                    Ok(agreed) => {
                        if agreed != Unit::Bare && first.is_none() {
                            first = Some(op);
                        }
                        unit = agreed;
                    }
                    Err((have, other)) => {
                        if !reported {
                            let first = first.unwrap_or(ops[0]);
                            self.unit_mismatch(first, op, have, other, span, what);
                            reported = true;
                        }
                    }
                }
            }
            out.push(unit);
        }
        out
    }

    fn unit_mismatch(
        &mut self,
        first: ExprId,
        other: ExprId,
        have: Dim,
        theirs: Dim,
        span: Span,
        what: &str,
    ) {
        let message = format!(
            "{what} have different units: {} and {}",
            name(have),
            name(theirs)
        );
        let d = Diagnostic::new(Code::UnitMismatch, message)
            .label(self.span(other), show(theirs))
            .label(self.span(first), show(have))
            .label(span, "combined here")
            .help(
                "only quantities of one unit add, compare or stand in for each other; \
             give a constant its unit (`0.6 m`), or scale by one that has the missing unit",
            );
        self.report(d);
    }

    fn binary_units(
        &mut self,
        op: BinaryOp,
        a: ExprId,
        b: ExprId,
        width: usize,
        span: Span,
    ) -> Vec<Unit> {
        match op {
            BinaryOp::Add | BinaryOp::Sub => self.agreeing(&[a, b], width, span, "the operands"),
            BinaryOp::Rem => self.agreeing(&[a, b], width, span, "the operands of `%`"),
            BinaryOp::Lt
            | BinaryOp::Le
            | BinaryOp::Gt
            | BinaryOp::Ge
            | BinaryOp::Eq
            | BinaryOp::Ne => {
                self.agreeing(&[a, b], width, span, "the compared values");
                vec![Unit::ONE]
            }
            BinaryOp::And | BinaryOp::Or => vec![Unit::ONE],
            BinaryOp::Mul | BinaryOp::Div => {
                let (ua, ub) = (self.units_of(a).to_vec(), self.units_of(b).to_vec());
                let units: Vec<Option<Unit>> = (0..width)
                    .map(|i| {
                        let (x, y) = (at(&ua, i), at(&ub, i));
                        if op == BinaryOp::Mul {
                            Unit::checked_times(x, y)
                        } else {
                            Unit::checked_over(x, y)
                        }
                    })
                    .collect();
                if units.iter().any(Option::is_none) {
                    self.unit_too_large(span, "this product or quotient");
                }
                units.into_iter().map(|u| u.unwrap_or(Unit::Bare)).collect()
            }
            BinaryOp::Pow => self.power_units(a, b, width),
        }
    }

    /// `x ^ c`: a constant power scales the exponents; any other power needs
    /// a pure number below it and a pure number as the power.
    fn power_units(&mut self, a: ExprId, b: ExprId, width: usize) -> Vec<Unit> {
        let ua = self.units_of(a).to_vec();
        self.expect_number(b, "a power");
        let power = match self.value(b) {
            Some(Value::Scalar(p)) => Some(*p),
            _ => None,
        };
        (0..width)
            .map(|i| match (at(&ua, i), power) {
                (Unit::Bare, _) => Unit::Bare,
                (Unit::Of(d), Some(p)) => match d.checked_pow(p) {
                    Ok(d) => Unit::Of(d),
                    Err(PowerProblem::Fractional) => {
                        self.expect_number(a, "the base of a fractional power");
                        Unit::ONE
                    }
                    Err(PowerProblem::TooLarge) => {
                        self.unit_too_large(self.span(b), "this power");
                        Unit::Bare
                    }
                },
                (Unit::Of(_), None) => {
                    self.expect_number(a, "the base of a computed power");
                    Unit::ONE
                }
            })
            .collect()
    }

    /// An error: the unit at `span` would pass the power 50 (`m^50`), the
    /// largest a unit is written or computed with.
    fn unit_too_large(&mut self, span: Span, what: &str) {
        let largest = MAX_HALVES / 2;
        self.report(
            Diagnostic::new(
                Code::UnitMismatch,
                format!("the unit of {what} is too large: a power beyond {largest}"),
            )
            .label(span, format!("a unit here would pass m^{largest}"))
            .help("divide by a constant with a unit (`x / 1 m`) before the power, or check the formula"),
        );
    }

    /// Warns when `id` is not a pure number (a bare number is one).
    fn expect_number(&mut self, id: ExprId, role: &str) -> bool {
        let bad = self.units_of(id).iter().copied().find(|u| !u.is_one());
        let Some(unit) = bad else { return true };
        self.report(
            Diagnostic::new(
                Code::UnitArgument,
                format!("{role} should be a pure number, but this is in {unit}"),
            )
            .label(self.span(id), format!("in {unit}"))
            .help(format!(
                "divide by a constant in {unit} (`x / 0.5 {unit}`), or check the formula"
            )),
        );
        false
    }

    fn expect_angle(&mut self, id: ExprId, role: &str) {
        let bad = self
            .units_of(id)
            .iter()
            .copied()
            .find(|u| !u.dim().is_angle_or_one());
        if let Some(unit) = bad {
            self.report(
                Diagnostic::new(
                    Code::UnitArgument,
                    format!("{role} takes an angle, but this is in {unit}"),
                )
                .label(self.span(id), format!("in {unit}"))
                .help("angles are in rad (or pure numbers)"),
            );
        }
    }

    fn call_units(
        &mut self,
        builtin: Builtin,
        args: &[ExprId],
        width: usize,
        span: Span,
    ) -> Vec<Unit> {
        let name = builtin.name();
        let first = self.units_of(args[0]).to_vec();
        let each = |f: &dyn Fn(Unit) -> Unit| (0..width).map(|i| f(at(&first, i))).collect();
        match builtin {
            Builtin::Exp | Builtin::Log | Builtin::Tanh | Builtin::Erf => {
                self.expect_number(args[0], &format!("the argument of `{name}`"));
                each(&Unit::number_like)
            }
            Builtin::Sin | Builtin::Cos | Builtin::Tan => {
                self.expect_angle(args[0], &format!("`{name}`"));
                each(&Unit::number_like)
            }
            Builtin::Asin | Builtin::Acos => {
                self.expect_number(args[0], &format!("the argument of `{name}`"));
                each(&|_| Unit::Of(Dim::RAD))
            }
            Builtin::Wrap => {
                self.expect_angle(args[0], "`wrap`");
                first
            }
            Builtin::Sign => each(&Unit::number_like),
            Builtin::Abs | Builtin::Floor => first,
            Builtin::Sqrt => each(&|u| match u {
                Unit::Bare => Unit::Bare,
                Unit::Of(d) => d.pow(0.5).map_or(Unit::ONE, Unit::Of),
            }),
            Builtin::Sqexp => {
                self.expect_sqexp_width(&first, args[1], width);
                vec![Unit::ONE]
            }
            Builtin::Atan2 => {
                self.agreeing(args, width, span, "the arguments of `atan2`");
                vec![Unit::Of(Dim::RAD)]
            }
            Builtin::Mod => self.agreeing(args, width, span, "the arguments of `mod`"),
            Builtin::Clamp | Builtin::MinOf | Builtin::MaxOf => {
                self.agreeing(args, width, span, &format!("the arguments of `{name}`"))
            }
            Builtin::Select => self.agreeing(&args[1..], width, span, "the choices of `select`"),
            Builtin::Any | Builtin::All => vec![Unit::ONE],
            Builtin::Min | Builtin::Max | Builtin::Sum | Builtin::Mean | Builtin::Norm => {
                vec![self.reduced_unit(args, span, name)]
            }
            Builtin::Prod => vec![self.product_unit(args)],
        }
    }

    /// `exp(-x^2 / σ)`: σ is in the square of x's unit.
    fn expect_sqexp_width(&mut self, x_units: &[Unit], sigma: ExprId, width: usize) {
        let sigma_units = self.units_of(sigma).to_vec();
        let bad = (0..width).find_map(|i| {
            let x = at(x_units, i);
            let ratio = Unit::over(Unit::times(x, x), at(&sigma_units, i));
            (!ratio.is_one()).then_some(ratio)
        });
        if let Some(ratio) = bad {
            self.report(
                Diagnostic::new(
                    Code::UnitArgument,
                    format!(
                        "`sqexp(x, σ)` needs σ in the square of x's unit; x^2 / σ is in {ratio}"
                    ),
                )
                .label(self.span(sigma), "the kernel width σ")
                .help("give σ the square of x's unit, as in `let σ = 0.5 m^2`"),
            );
        }
    }

    /// The unit of the product of every component of `args`.
    fn product_unit(&self, args: &[ExprId]) -> Unit {
        let mut unit = Unit::Bare;
        for &a in args {
            for i in 0..self.ty(a).width() {
                unit = Unit::times(unit, at(self.units_of(a), i));
            }
        }
        unit
    }

    /// The one unit of every component a reduction reads.
    fn reduced_unit(&mut self, args: &[ExprId], span: Span, name: &str) -> Unit {
        let mut unit = Unit::Bare;
        let mut first = args[0];
        for &a in args {
            for i in 0..self.ty(a).width() {
                match Unit::agree(unit, at(self.units_of(a), i)) {
                    Ok(u) => {
                        if unit == Unit::Bare && u != Unit::Bare {
                            first = a;
                        }
                        unit = u;
                    }
                    Err((have, other)) => {
                        let what = format!("the components `{name}` reduces");
                        self.unit_mismatch(first, a, have, other, span, &what);
                        return unit;
                    }
                }
            }
        }
        unit
    }
}
