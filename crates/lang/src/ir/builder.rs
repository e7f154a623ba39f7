//! Building the arena: every node is folded as it is made, then shared if it already exists.
//!
//! Folding: operations on constants are evaluated (in f64); identities
//! (`x + 0`, `x * 1`, `x * 0`, `x ^ 2` -> `square x`, `x / c` -> `x * (1/c)`)
//! are simplified; commutative operands are put in a canonical order. Sharing:
//! a node equal to an existing one (same operation, operands and type) is
//! that node, so a subexpression used by several terms is computed once.

use super::node::{BinOp, Handle, Node, NodeData, Number, ReduceOp, UnOp};
use crate::check::Ty;
use pbrsc_schema::SignalId;
use std::collections::HashMap;

#[derive(Default)]
pub struct Builder {
    pub nodes: Vec<NodeData>,
    memo: HashMap<(Node, Ty), Handle>,
    /// The value node of each state, so that `prev` of it reads it back as `Recur`.
    pub state_values: HashMap<Handle, u16>,
}

fn broadcast(a: Ty, b: Ty) -> Ty {
    match (a, b) {
        (Ty::Vector(n), _) | (_, Ty::Vector(n)) => Ty::Vector(n),
        _ => Ty::Scalar,
    }
}

impl Builder {
    pub fn ty(&self, h: Handle) -> Ty {
        self.nodes[h.index()].ty
    }

    pub fn node(&self, h: Handle) -> &Node {
        &self.nodes[h.index()].node
    }

    fn intern(&mut self, node: Node, ty: Ty) -> Handle {
        if let Some(&h) = self.memo.get(&(node.clone(), ty)) {
            return h;
        }
        let h = Handle(self.nodes.len() as u32);
        self.nodes.push(NodeData {
            node: node.clone(),
            ty,
        });
        self.memo.insert((node, ty), h);
        h
    }

    /// The components of a constant node (one for a scalar).
    pub fn constant_of(&self, h: Handle) -> Option<Vec<f64>> {
        match self.node(h) {
            Node::Const(c) => Some(vec![c.0]),
            Node::ConstVec(v) => Some(v.iter().map(|c| c.0).collect()),
            _ => None,
        }
    }

    fn scalar_constant(&self, h: Handle) -> Option<f64> {
        match self.node(h) {
            Node::Const(c) => Some(c.0),
            _ => None,
        }
    }

    pub fn constant(&mut self, c: f64) -> Handle {
        self.intern(Node::Const(Number(c)), Ty::Scalar)
    }

    /// A constant of type `ty` whose component `i` is `values[i]` (one value broadcasts).
    fn constant_of_type(&mut self, ty: Ty, values: Vec<f64>) -> Handle {
        match ty {
            Ty::Scalar => self.constant(values[0]),
            Ty::Vector(n) => {
                let at = |i: usize| {
                    if values.len() == 1 {
                        values[0]
                    } else {
                        values[i]
                    }
                };
                let v = (0..n as usize).map(|i| Number(at(i))).collect();
                self.intern(Node::ConstVec(v), ty)
            }
        }
    }

    pub fn load(&mut self, signal: SignalId, components: Vec<u16>, ty: Ty) -> Handle {
        self.intern(Node::Load { signal, components }, ty)
    }

    pub fn pick(&mut self, src: Handle, components: Vec<u16>, ty: Ty) -> Handle {
        let src_width = self.ty(src).width();
        let identity = components.len() == src_width
            && components.iter().enumerate().all(|(i, &c)| c as usize == i)
            && ty == self.ty(src);
        if identity {
            return src;
        }
        match self.node(src).clone() {
            Node::Load {
                signal,
                components: have,
            } => {
                let picked = components.iter().map(|&c| have[c as usize]).collect();
                self.load(signal, picked, ty)
            }
            Node::Pick {
                src: inner,
                components: have,
            } => {
                let picked = components.iter().map(|&c| have[c as usize]).collect();
                self.pick(inner, picked, ty)
            }
            Node::ConstVec(v) => {
                let picked = components.iter().map(|&c| v[c as usize].0).collect();
                self.constant_of_type(ty, picked)
            }
            Node::Pack(parts) => self.pick_from_pack(&parts, &components, ty),
            _ => self.intern(Node::Pick { src, components }, ty),
        }
    }

    fn pick_from_pack(&mut self, parts: &[Handle], components: &[u16], ty: Ty) -> Handle {
        // Where each component of the pack comes from: (part, component of the part).
        let mut origin = Vec::new();
        for &p in parts {
            for c in 0..self.ty(p).width() {
                origin.push((p, c as u16));
            }
        }
        let pieces: Vec<Handle> = components
            .iter()
            .map(|&c| {
                let (part, sub) = origin[c as usize];
                match self.ty(part) {
                    Ty::Scalar => part,
                    Ty::Vector(_) => self.pick(part, vec![sub], Ty::Scalar),
                }
            })
            .collect();
        match ty {
            Ty::Scalar => pieces[0],
            Ty::Vector(_) => self.pack(pieces),
        }
    }

    /// Parts laid end to end; nested packs are flattened, constant packs folded.
    pub fn pack(&mut self, parts: Vec<Handle>) -> Handle {
        let mut flat = Vec::new();
        for p in parts {
            match self.node(p) {
                Node::Pack(inner) => flat.extend(inner.iter().copied()),
                _ => flat.push(p),
            }
        }
        let width: usize = flat.iter().map(|&p| self.ty(p).width()).sum();
        let ty = Ty::Vector(width as u16);
        if flat.len() == 1 && self.ty(flat[0]) == ty {
            return flat[0];
        }
        let constants: Option<Vec<Vec<f64>>> = flat.iter().map(|&p| self.constant_of(p)).collect();
        if let Some(constants) = constants {
            return self.constant_of_type(ty, constants.concat());
        }
        self.intern(Node::Pack(flat), ty)
    }

    pub fn unary(&mut self, op: UnOp, x: Handle) -> Handle {
        let ty = self.ty(x);
        if let Some(values) = self.constant_of(x) {
            let folded = values.into_iter().map(|v| op.apply(v)).collect();
            return self.constant_of_type(ty, folded);
        }
        match (op, self.node(x).clone()) {
            (UnOp::Neg, Node::Unary(UnOp::Neg, inner)) => return inner,
            (UnOp::Neg, Node::Binary(BinOp::Mul, a, b)) if self.scalar_constant(b).is_some() => {
                let c = self.scalar_constant(b).expect("checked");
                let negated = self.constant(-c);
                return self.binary(BinOp::Mul, a, negated);
            }
            (UnOp::Square | UnOp::Abs, Node::Unary(UnOp::Neg, inner)) => {
                return self.unary(op, inner);
            }
            (UnOp::Abs, Node::Unary(UnOp::Square | UnOp::Abs, _)) => return x,
            // `norm(v)^2` is the sum of squares again (never negative, so
            // the square root loses nothing).
            (UnOp::Square, Node::Unary(UnOp::Sqrt, inner)) if self.is_sum_of_squares(inner) => {
                return inner;
            }
            _ => {}
        }
        self.intern(Node::Unary(op, x), ty)
    }

    fn is_sum_of_squares(&self, h: Handle) -> bool {
        match self.node(h) {
            Node::Reduce(ReduceOp::Sum, x) => matches!(self.node(*x), Node::Unary(UnOp::Square, _)),
            _ => false,
        }
    }

    pub fn binary(&mut self, op: BinOp, a: Handle, b: Handle) -> Handle {
        let ty = broadcast(self.ty(a), self.ty(b));
        if let (Some(va), Some(vb)) = (self.constant_of(a), self.constant_of(b)) {
            let at = |v: &Vec<f64>, i: usize| if v.len() == 1 { v[0] } else { v[i] };
            let folded = (0..ty.width())
                .map(|i| op.apply(at(&va, i), at(&vb, i)))
                .collect();
            return self.constant_of_type(ty, folded);
        }
        if let Some(h) = self.simplify(op, a, b, ty) {
            return h;
        }
        let (a, b) = self.canonical_order(op, a, b);
        self.intern(Node::Binary(op, a, b), ty)
    }

    /// Commutative operations take the constant second and otherwise the older node first.
    fn canonical_order(&self, op: BinOp, a: Handle, b: Handle) -> (Handle, Handle) {
        if !op.is_commutative() {
            return (a, b);
        }
        let (ca, cb) = (self.constant_of(a).is_some(), self.constant_of(b).is_some());
        if (ca && !cb) || (ca == cb && b < a) {
            (b, a)
        } else {
            (a, b)
        }
    }

    /// Identities with one constant operand; `None` when nothing applies.
    fn simplify(&mut self, op: BinOp, a: Handle, b: Handle, ty: Ty) -> Option<Handle> {
        let (a, b) = self.canonical_order(op, a, b);
        let same_type = |h: Handle, s: &Self| s.ty(h) == ty;
        let cb = self.scalar_constant(b);
        let ca = self.scalar_constant(a);
        match (op, ca, cb) {
            (BinOp::Add | BinOp::Sub, _, Some(c)) if c == 0.0 && same_type(a, self) => Some(a),
            (BinOp::Sub, Some(c), _) if c == 0.0 && same_type(b, self) => {
                Some(self.unary(UnOp::Neg, b))
            }
            (BinOp::Mul | BinOp::Div, _, Some(c)) if c == 1.0 && same_type(a, self) => Some(a),
            (BinOp::Mul, _, Some(0.0)) => Some(self.constant_of_type(ty, vec![0.0])),
            (BinOp::Mul, _, Some(c)) if c == -1.0 && same_type(a, self) => {
                Some(self.unary(UnOp::Neg, a))
            }
            (BinOp::Div, _, Some(c)) if c != 0.0 && (1.0 / c).is_finite() => {
                let reciprocal = self.constant(1.0 / c);
                Some(self.binary(BinOp::Mul, a, reciprocal))
            }
            (BinOp::Mul, _, Some(c)) => self.fold_scaled(a, c),
            (BinOp::Add, _, Some(c)) => match self.node(a).clone() {
                Node::Binary(BinOp::Add, x, inner) if self.scalar_constant(inner).is_some() => {
                    let sum = self.constant(c + self.scalar_constant(inner).expect("checked"));
                    Some(self.binary(BinOp::Add, x, sum))
                }
                _ => None,
            },
            (BinOp::Pow, _, Some(c)) => self.fold_power(a, c, ty),
            (BinOp::Mul, None, None) if a == b => Some(self.unary(UnOp::Square, a)),
            _ => None,
        }
    }

    /// `(x * c1) * c2` -> `x * (c1 c2)`; `(-x) * c` -> `x * (-c)`.
    fn fold_scaled(&mut self, a: Handle, c: f64) -> Option<Handle> {
        match self.node(a).clone() {
            Node::Binary(BinOp::Mul, x, inner) if self.scalar_constant(inner).is_some() => {
                let product = self.constant(c * self.scalar_constant(inner).expect("checked"));
                Some(self.binary(BinOp::Mul, x, product))
            }
            Node::Unary(UnOp::Neg, x) => {
                let negated = self.constant(-c);
                Some(self.binary(BinOp::Mul, x, negated))
            }
            _ => None,
        }
    }

    /// Small whole and half powers become multiplications, reciprocals and square roots.
    fn fold_power(&mut self, x: Handle, c: f64, ty: Ty) -> Option<Handle> {
        if self.ty(x) != ty {
            return None;
        }
        match c {
            0.0 => Some(self.constant_of_type(ty, vec![1.0])),
            1.0 => Some(x),
            2.0 => Some(self.unary(UnOp::Square, x)),
            3.0 => {
                let sq = self.unary(UnOp::Square, x);
                Some(self.binary(BinOp::Mul, sq, x))
            }
            4.0 => {
                let sq = self.unary(UnOp::Square, x);
                Some(self.unary(UnOp::Square, sq))
            }
            0.5 => Some(self.unary(UnOp::Sqrt, x)),
            -1.0 => {
                let unit = self.constant(1.0);
                Some(self.binary(BinOp::Div, unit, x))
            }
            -2.0 => {
                let unit = self.constant(1.0);
                let sq = self.unary(UnOp::Square, x);
                Some(self.binary(BinOp::Div, unit, sq))
            }
            _ => None,
        }
    }

    pub fn select(&mut self, cond: Handle, a: Handle, b: Handle) -> Handle {
        let ty = broadcast(self.ty(cond), broadcast(self.ty(a), self.ty(b)));
        if let Some(c) = self.scalar_constant(cond) {
            let chosen = if c != 0.0 { a } else { b };
            if self.ty(chosen) == ty {
                return chosen;
            }
        }
        if a == b && self.ty(a) == ty {
            return a;
        }
        self.intern(Node::Select(cond, a, b), ty)
    }

    pub fn reduce(&mut self, op: ReduceOp, x: Handle) -> Handle {
        if self.ty(x) == Ty::Scalar {
            return x;
        }
        if let Some(values) = self.constant_of(x) {
            return self.constant(op.apply(&values));
        }
        self.intern(Node::Reduce(op, x), Ty::Scalar)
    }

    /// `prev(prev(x, j), k)` is `prev(x, j + k)`: both are 0 until the episode is `j + k` steps old.
    pub fn prev(&mut self, x: Handle, lag: u8) -> Handle {
        let ty = self.ty(x);
        match self.node(x).clone() {
            Node::Prev { of, lag: inner } => return self.prev(of, inner + lag),
            Node::Recur { state, lag: inner } => return self.recur(state, inner + lag, ty),
            _ => {}
        }
        // A state's own value `lag` steps ago is what its `Recur` reads.
        if let Some(&state) = self.state_values.get(&x) {
            return self.recur(state, lag, ty);
        }
        self.intern(Node::Prev { of: x, lag }, ty)
    }

    /// Scheduled constant `k`'s factor now.
    pub fn param(&mut self, k: u16) -> Handle {
        self.intern(Node::Param(k), Ty::Scalar)
    }

    /// State `state`'s value `lag` steps ago.
    pub fn recur(&mut self, state: u16, lag: u8, ty: Ty) -> Handle {
        self.intern(Node::Recur { state, lag }, ty)
    }
}
