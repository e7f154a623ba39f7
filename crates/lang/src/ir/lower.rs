//! Lowering a checked spec to the IR: one variant's terms, builtins desugared, dead nodes removed.

use super::builder::Builder;
use super::node::{BinOp, Handle, Node, NodeData, ReduceOp, UnOp};
use super::{Program, SignalInfo, StateInfo, TermDef, TermMeta, WeightScale};
use crate::check::{
    BinaryOp, Builtin, CheckedSpec, ExprId, Form, HKind, LetId, Shaping, Ty, UnaryOp,
};
use pbrsc_schema::Layout;
use std::collections::HashMap;

struct Lowerer<'a> {
    spec: &'a CheckedSpec,
    b: Builder,
    /// Each HIR node is lowered once.
    memo: HashMap<ExprId, Handle>,
    lets: Vec<Handle>,
    /// The state index of each `state` let.
    state_index: HashMap<LetId, u16>,
}

impl Lowerer<'_> {
    /// Lowers every `let` in order, so that a `let` refers to the handles of
    /// earlier ones and lowering never recurses from one `let` into another;
    /// returns the state lets.
    fn lower_lets(&mut self) -> Vec<StateInfo> {
        let spec = self.spec;
        let mut states = Vec::new();
        for (i, def) in spec.lets.iter().enumerate() {
            if def.state {
                self.state_index
                    .insert(LetId(i as u32), states.len() as u16);
            }
            let h = self.expr(def.expr);
            self.lets.push(h);
            if def.state {
                self.b.state_values.insert(h, states.len() as u16);
                states.push(StateInfo {
                    name: def.name.clone(),
                    value: h,
                });
            }
        }
        states
    }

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
            HKind::Recur(l, lag) => {
                let state = self.state_index[l];
                self.b.recur(state, *lag as u8, ty)
            }
            HKind::Param(k) => self.b.param(*k),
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
            BinaryOp::Rem => (BinOp::Mod, a, b),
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
            Builtin::Atan2 => self.b.binary(BinOp::Atan2, args[0], args[1]),
            Builtin::Mod => self.b.binary(BinOp::Mod, args[0], args[1]),
            Builtin::Any | Builtin::All => {
                // The truth of each component (`x != 0`), then its max or min.
                let all = self.b.pack(args.to_vec());
                let zero = self.b.constant(0.0);
                let truth = self.b.binary(BinOp::Ne, all, zero);
                let op = if builtin == Builtin::Any {
                    ReduceOp::Max
                } else {
                    ReduceOp::Min
                };
                self.b.reduce(op, truth)
            }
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
        state_index: HashMap::new(),
    };
    let states = l.lower_lets();
    let values: Vec<Handle> = variant.terms.iter().map(|t| l.expr(t.expr)).collect();
    let (nodes, values, states) = compact(l.b.nodes, &values, states);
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
            curriculum: t.curriculum,
        })
        .collect();
    let has_potential = variant.terms.iter().any(|t| t.form == Form::Potential);
    Program {
        env: spec.schema.env.to_string(),
        signals: signal_infos(&spec.schema),
        nodes,
        terms,
        defs,
        states,
        params: spec.params.clone(),
        shaping: variant.shaping,
        shaping_origin: variant.origin,
        gamma_s: spec.settings.gamma_s,
        dt: spec.dt_signal.filter(|_| spec.settings.scale_by_dt),
        done: spec.done_signal.filter(|_| has_potential),
        only_positive: spec.settings.only_positive,
    }
}

/// The schema's signals as the program describes them to its callers.
fn signal_infos(schema: &pbrsc_schema::Schema) -> Vec<SignalInfo> {
    schema
        .signals
        .iter()
        .enumerate()
        .map(|(i, s)| SignalInfo {
            name: s.name.to_string(),
            width: schema.width(pbrsc_schema::SignalId(i as u32)),
            component_names: component_names(schema, &s.layout),
        })
        .collect()
}

fn component_names(schema: &pbrsc_schema::Schema, layout: &Layout) -> Option<Vec<String>> {
    use pbrsc_schema::Schema;
    match layout {
        Layout::Scalar => None,
        Layout::Named(names) => Some(names.iter().map(|n| n.to_string()).collect()),
        Layout::Joints => Some(schema.joints.iter().map(Schema::part_label).collect()),
        Layout::Bodies { bodies, axes } => Some(
            bodies
                .iter()
                .flat_map(|&b| {
                    let body = Schema::part_label(&schema.bodies[b as usize]);
                    axes.iter().map(move |a| format!("{body}.{a}"))
                })
                .collect(),
        ),
    }
}

/// Keeps only the nodes that the roots use (and the value nodes of the
/// states whose past they read), renumbered in their original order; states
/// nothing reads back are dropped and the rest renumbered.
fn compact(
    nodes: Vec<NodeData>,
    roots: &[Handle],
    states: Vec<StateInfo>,
) -> (Vec<NodeData>, Vec<Handle>, Vec<StateInfo>) {
    let mut live = vec![false; nodes.len()];
    let mut state_live = vec![false; states.len()];
    for r in roots {
        live[r.index()] = true;
    }
    // A state read back keeps its value node alive, which may read other
    // states: repeat until nothing new is live.
    loop {
        for i in (0..nodes.len()).rev() {
            if live[i] {
                for op in nodes[i].node.operands() {
                    live[op.index()] = true;
                }
                if let Node::Recur { state, .. } = nodes[i].node {
                    state_live[state as usize] = true;
                }
            }
        }
        let newly: Vec<usize> = (0..states.len())
            .filter(|&s| state_live[s] && !live[states[s].value.index()])
            .collect();
        if newly.is_empty() {
            break;
        }
        for s in newly {
            live[states[s].value.index()] = true;
        }
    }
    let mut state_number = vec![u16::MAX; states.len()];
    let mut kept_states = Vec::new();
    for (s, info) in states.into_iter().enumerate() {
        if state_live[s] {
            state_number[s] = kept_states.len() as u16;
            kept_states.push(info);
        }
    }
    let mut renumber = vec![Handle(u32::MAX); nodes.len()];
    let mut kept = Vec::new();
    for (i, data) in nodes.into_iter().enumerate() {
        if live[i] {
            renumber[i] = Handle(kept.len() as u32);
            let node = match data.node.map_operands(|h| renumber[h.index()]) {
                Node::Recur { state, lag } => Node::Recur {
                    state: state_number[state as usize],
                    lag,
                },
                other => other,
            };
            kept.push(NodeData { node, ty: data.ty });
        }
    }
    let roots = roots.iter().map(|r| renumber[r.index()]).collect();
    for info in &mut kept_states {
        info.value = renumber[info.value.index()];
    }
    (kept, roots, kept_states)
}
