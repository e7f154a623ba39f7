//! Lowering a checked spec to the IR: one variant's terms, builtins desugared, dead nodes removed.

use super::builder::Builder;
use super::node::{BinOp, Handle, NodeData, ReduceOp, UnOp};
use super::{Program, SignalInfo, TermDef, TermMeta, WeightScale};
use crate::check::{BinaryOp, Builtin, CheckedSpec, ExprId, Form, HKind, Shaping, Ty, UnaryOp};
use crate::schema::Layout;
use std::collections::HashMap;

struct Lowerer<'a> {
    spec: &'a CheckedSpec,
    b: Builder,
    /// Each HIR node is lowered once.
    memo: HashMap<ExprId, Handle>,
    lets: Vec<Handle>,
}

impl Lowerer<'_> {
    fn expr(&mut self, id: ExprId) -> Handle {
        if let Some(&h) = self.memo.get(&id) {
            return h;
        }
        let e = self.spec.hir.get(id);
        let ty = e.ty;
        let h = match &e.kind {
            HKind::Const(c) => self.b.constant(*c),
            HKind::Signal { signal, components } => self.b.load(*signal, components.clone(), ty),
            HKind::Let(l) => self.lets[l.0 as usize],
            HKind::Pick { base, components } => {
                let base = self.expr(*base);
                self.b.pick(base, components.clone(), ty)
            }
            HKind::Unary(op, x) => {
                let x = self.expr(*x);
                let op = match op {
                    UnaryOp::Neg => UnOp::Neg,
                    UnaryOp::Not => UnOp::Not,
                };
                self.b.unary(op, x)
            }
            HKind::Binary(op, a, b) => {
                let (a, b) = (self.expr(*a), self.expr(*b));
                self.binary(*op, a, b)
            }
            HKind::If(c, a, b) => {
                let (c, a, b) = (self.expr(*c), self.expr(*a), self.expr(*b));
                self.b.select(c, a, b)
            }
            HKind::Vector(parts) => {
                let parts = parts.iter().map(|&p| self.expr(p)).collect();
                self.b.pack(parts)
            }
            HKind::Call(builtin, args) => {
                let args: Vec<Handle> = args.iter().map(|&a| self.expr(a)).collect();
                self.call(*builtin, &args, ty)
            }
            HKind::Prev(x, lag) => {
                let x = self.expr(*x);
                self.b.prev(x, *lag as u8)
            }
        };
        self.memo.insert(id, h);
        h
    }

    fn binary(&mut self, op: BinaryOp, a: Handle, b: Handle) -> Handle {
        let (op, a, b) = match op {
            BinaryOp::Add => (BinOp::Add, a, b),
            BinaryOp::Sub => (BinOp::Sub, a, b),
            BinaryOp::Mul => (BinOp::Mul, a, b),
            BinaryOp::Div => (BinOp::Div, a, b),
            BinaryOp::Pow => (BinOp::Pow, a, b),
            BinaryOp::Lt => (BinOp::Lt, a, b),
            BinaryOp::Le => (BinOp::Le, a, b),
            BinaryOp::Gt => (BinOp::Lt, b, a),
            BinaryOp::Ge => (BinOp::Le, b, a),
            BinaryOp::Eq => (BinOp::Eq, a, b),
            BinaryOp::Ne => (BinOp::Ne, a, b),
            BinaryOp::And => (BinOp::And, a, b),
            BinaryOp::Or => (BinOp::Or, a, b),
        };
        self.b.binary(op, a, b)
    }

    fn call(&mut self, builtin: Builtin, args: &[Handle], ty: Ty) -> Handle {
        if let Some(op) = UnOp::from_builtin(builtin) {
            return self.b.unary(op, args[0]);
        }
        match builtin {
            Builtin::Sqexp => {
                // exp(-x^2 / σ); with a constant σ this folds to exp(x^2 * (-1/σ)).
                let sq = self.b.unary(UnOp::Square, args[0]);
                let neg = self.b.unary(UnOp::Neg, sq);
                let scaled = self.b.binary(BinOp::Div, neg, args[1]);
                self.b.unary(UnOp::Exp, scaled)
            }
            Builtin::Clamp => {
                let low = self.b.binary(BinOp::Max, args[0], args[1]);
                self.b.binary(BinOp::Min, low, args[2])
            }
            Builtin::Select => self.b.select(args[0], args[1], args[2]),
            Builtin::MinOf | Builtin::MaxOf => {
                let op = if builtin == Builtin::MinOf {
                    BinOp::Min
                } else {
                    BinOp::Max
                };
                let mut acc = args[0];
                for &a in &args[1..] {
                    acc = self.b.binary(op, acc, a);
                }
                debug_assert_eq!(self.b.ty(acc), ty);
                acc
            }
            Builtin::Min | Builtin::Max | Builtin::Sum | Builtin::Prod => {
                let op = match builtin {
                    Builtin::Min => ReduceOp::Min,
                    Builtin::Max => ReduceOp::Max,
                    Builtin::Sum => ReduceOp::Sum,
                    _ => ReduceOp::Prod,
                };
                let all = self.b.pack(args.to_vec());
                self.b.reduce(op, all)
            }
            Builtin::Mean => {
                let all = self.b.pack(args.to_vec());
                let n = self.b.ty(all).width();
                let sum = self.b.reduce(ReduceOp::Sum, all);
                let scale = self.b.constant(1.0 / n as f64);
                self.b.binary(BinOp::Mul, sum, scale)
            }
            Builtin::Norm => {
                let all = self.b.pack(args.to_vec());
                let sq = self.b.unary(UnOp::Square, all);
                let sum = self.b.reduce(ReduceOp::Sum, sq);
                self.b.unary(UnOp::Sqrt, sum)
            }
            _ => unreachable!("one-argument builtins are handled above"),
        }
    }
}

/// Lowers the variant of `spec` chosen by `shaping` (or by the spec) to a program.
pub fn lower(spec: &CheckedSpec, shaping: Option<Shaping>) -> Program {
    lower_scaled(spec, shaping, &[])
}

/// Like [`lower`], with the weights of the terms `scales` names multiplied
/// by their factors (names the variant lacks are the driver's to reject).
pub fn lower_scaled(
    spec: &CheckedSpec,
    shaping: Option<Shaping>,
    scales: &[WeightScale],
) -> Program {
    let scale_of = |name: &str| {
        scales
            .iter()
            .filter(|s| s.term == name)
            .map(|s| s.scale)
            .product::<f64>()
    };
    let variant = spec.variant(shaping);
    let mut l = Lowerer {
        spec,
        b: Builder::default(),
        memo: HashMap::new(),
        lets: Vec::new(),
    };
    // In order, so that a `let` refers to the handles of earlier ones and
    // lowering never recurses from one `let` into another.
    for def in &spec.lets {
        let h = l.expr(def.expr);
        l.lets.push(h);
    }
    let values: Vec<Handle> = variant.terms.iter().map(|t| l.expr(t.expr)).collect();
    let (nodes, values) = compact(l.b.nodes, &values);
    let terms = variant
        .terms
        .iter()
        .map(|t| TermMeta {
            name: t.name.clone(),
            form: t.form,
            baseline: t.baseline,
        })
        .collect();
    let defs = variant
        .terms
        .iter()
        .zip(values)
        .map(|(t, value)| TermDef {
            weight: t.weight * scale_of(&t.name),
            scale: scale_of(&t.name),
            value,
            clipped: t.clipped,
        })
        .collect();
    let has_potential = variant.terms.iter().any(|t| t.form == Form::Potential);
    Program {
        env: spec.schema.env.to_string(),
        signals: spec
            .schema
            .signals
            .iter()
            .enumerate()
            .map(|(i, s)| SignalInfo {
                name: s.name.to_string(),
                width: spec.schema.width(crate::schema::SignalId(i as u32)),
                component_names: component_names(&spec.schema, &s.layout),
            })
            .collect(),
        nodes,
        terms,
        defs,
        shaping: variant.shaping,
        shaping_origin: variant.origin,
        gamma_s: spec.settings.gamma_s,
        dt: spec.dt_signal.filter(|_| spec.settings.scale_by_dt),
        done: spec.done_signal.filter(|_| has_potential),
        only_positive: spec.settings.only_positive,
    }
}

fn component_names(schema: &crate::schema::Schema, layout: &Layout) -> Option<Vec<String>> {
    match layout {
        Layout::Scalar => None,
        Layout::Named(names) => Some(names.iter().map(|n| n.to_string()).collect()),
        Layout::Joints => Some(
            schema
                .joints
                .iter()
                .map(|j| match j.side {
                    Some(side) => format!("{side}.{}", j.base),
                    None => j.full.to_string(),
                })
                .collect(),
        ),
    }
}

/// Keeps only the nodes that the roots use, renumbered in their original order.
fn compact(nodes: Vec<NodeData>, roots: &[Handle]) -> (Vec<NodeData>, Vec<Handle>) {
    let mut live = vec![false; nodes.len()];
    for r in roots {
        live[r.index()] = true;
    }
    for i in (0..nodes.len()).rev() {
        if live[i] {
            for op in nodes[i].node.operands() {
                live[op.index()] = true;
            }
        }
    }
    let mut renumber = vec![Handle(u32::MAX); nodes.len()];
    let mut kept = Vec::new();
    for (i, data) in nodes.into_iter().enumerate() {
        if live[i] {
            renumber[i] = Handle(kept.len() as u32);
            let node = data.node.map_operands(|h| renumber[h.index()]);
            kept.push(NodeData { node, ty: data.ty });
        }
    }
    let roots = roots.iter().map(|r| renumber[r.index()]).collect();
    (kept, roots)
}
