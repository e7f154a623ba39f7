//! The checked tree: every name resolved, every node typed (scalar or n-vector).
//!
//! Nodes live in one arena ([`Hir`]) and refer to each other by [`ExprId`];
//! a `let` is stored once and referred to by [`LetId`], so a name used many
//! times is still one subtree.

use super::builtins::Builtin;
use crate::source::Span;
use pbrsc_schema::SignalId;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ExprId(pub u32);

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct LetId(pub u32);

/// The shape of a value: a scalar or a fixed-length vector.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Ty {
    Scalar,
    Vector(u16),
}

impl Ty {
    /// Number of components (1 for a scalar).
    pub fn width(self) -> usize {
        match self {
            Ty::Scalar => 1,
            Ty::Vector(n) => n as usize,
        }
    }

    /// `scalar`, `2-vector`, for messages.
    pub fn describe(self) -> String {
        match self {
            Ty::Scalar => "a scalar".into(),
            Ty::Vector(n) => format!("a {n}-vector"),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum UnaryOp {
    Neg,
    Not,
}

pub use crate::syntax::ast::BinaryOp;

#[derive(Clone, Debug, PartialEq)]
pub enum HKind {
    Const(f64),
    /// Components of a signal (all of them, or a selection); a scalar signal
    /// has the single component 0.
    Signal {
        signal: SignalId,
        components: Vec<u16>,
    },
    Let(LetId),
    /// Components of a computed vector.
    Pick {
        base: ExprId,
        components: Vec<u16>,
    },
    Unary(UnaryOp, ExprId),
    Binary(BinaryOp, ExprId, ExprId),
    Call(Builtin, Vec<ExprId>),
    If(ExprId, ExprId, ExprId),
    /// Components laid end to end.
    Vector(Vec<ExprId>),
    /// The value of the expression `lag` steps ago (0 before the episode had that many steps).
    Prev(ExprId, u32),
    /// Inside the definition of `state` `LetId`: its own value `lag` steps
    /// ago (0 before the episode had that many steps). A leaf: the
    /// recurrence goes through the history.
    Recur(LetId, u32),
    /// The factor scheduled constant `k` (`CheckedSpec::params`) has at the
    /// current training progress: a leaf the evaluator sets, never folded.
    Param(u16),
}

#[derive(Clone, Debug)]
pub struct HExpr {
    pub kind: HKind,
    pub ty: Ty,
    pub span: Span,
}

/// The arena of checked expressions.
#[derive(Clone, Debug, Default)]
pub struct Hir {
    exprs: Vec<HExpr>,
}

impl Hir {
    pub fn push(&mut self, expr: HExpr) -> ExprId {
        self.exprs.push(expr);
        ExprId(self.exprs.len() as u32 - 1)
    }

    pub fn get(&self, id: ExprId) -> &HExpr {
        &self.exprs[id.0 as usize]
    }

    pub fn len(&self) -> usize {
        self.exprs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.exprs.is_empty()
    }

    /// Drops the nodes from `len` on (a trial check's, which nothing refers to).
    pub fn truncate(&mut self, len: usize) {
        self.exprs.truncate(len);
    }

    /// Every node, in creation order (children before parents).
    pub fn iter(&self) -> impl Iterator<Item = (ExprId, &HExpr)> {
        self.exprs
            .iter()
            .enumerate()
            .map(|(i, e)| (ExprId(i as u32), e))
    }
}
