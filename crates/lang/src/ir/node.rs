//! IR nodes: the operations of a compiled reward, their types, and their meaning on one number.

use crate::check::builtins::{self, Builtin};
use crate::check::{BinaryOp as HirBinary, Ty, UnaryOp as HirUnary};
use pbrsc_schema::SignalId;

/// A node of the program's arena. Operands always come before their users.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Handle(pub u32);

impl Handle {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// An `f64` compared and hashed by its bits, so that constants can be keys.
#[derive(Clone, Copy, Debug)]
pub struct Number(pub f64);

impl PartialEq for Number {
    fn eq(&self, other: &Self) -> bool {
        self.0.to_bits() == other.0.to_bits()
    }
}
impl Eq for Number {}
impl std::hash::Hash for Number {
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        self.0.to_bits().hash(state)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum UnOp {
    Neg,
    /// 1 where the operand is 0, else 0.
    Not,
    Abs,
    Sqrt,
    Exp,
    Log,
    Sign,
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Tanh,
    Floor,
    Erf,
    /// An angle wrapped into (-pi, pi].
    Wrap,
    Square,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
    Pow,
    /// IEEE minNum: a NaN operand is ignored.
    Min,
    Max,
    Lt,
    Le,
    Eq,
    Ne,
    And,
    Or,
    /// `atan2(a, b)`: the angle of the point `(b, a)`.
    Atan2,
    /// The floored remainder `a - b floor(a / b)` (the sign of `b`).
    Mod,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ReduceOp {
    Sum,
    Prod,
    Min,
    Max,
}

#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub enum Node {
    Const(Number),
    ConstVec(Vec<Number>),
    /// Components of a signal, in this order.
    Load {
        signal: SignalId,
        components: Vec<u16>,
    },
    /// Components of a computed vector.
    Pick {
        src: Handle,
        components: Vec<u16>,
    },
    /// Operands laid end to end.
    Pack(Vec<Handle>),
    Unary(UnOp, Handle),
    /// Elementwise; a scalar operand broadcasts.
    Binary(BinOp, Handle, Handle),
    /// `a` where the condition is non-zero, else `b`; scalars broadcast.
    Select(Handle, Handle, Handle),
    /// All components to one scalar.
    Reduce(ReduceOp, Handle),
    /// The operand's value `lag` steps ago; 0 before the episode was that old.
    Prev {
        of: Handle,
        lag: u8,
    },
    /// The value state variable `state` had `lag` steps ago (0 before the
    /// episode was that old). The variable's value node is
    /// `Program::states[state]`, which may read this node: the recurrence
    /// goes through the history, not through an operand, so the arena stays
    /// ordered.
    Recur {
        state: u16,
        lag: u8,
    },
    /// The factor scheduled constant `k` (`Program::params`) has at the
    /// training progress the evaluator was last told: a scalar leaf that is
    /// never folded.
    Param(u16),
}

impl Node {
    /// The operands, in order.
    pub fn operands(&self) -> Vec<Handle> {
        match self {
            Node::Const(_)
            | Node::ConstVec(_)
            | Node::Load { .. }
            | Node::Recur { .. }
            | Node::Param(_) => vec![],
            Node::Pick { src, .. } => vec![*src],
            Node::Pack(parts) => parts.clone(),
            Node::Unary(_, x) | Node::Reduce(_, x) | Node::Prev { of: x, .. } => vec![*x],
            Node::Binary(_, a, b) => vec![*a, *b],
            Node::Select(c, a, b) => vec![*c, *a, *b],
        }
    }

    /// The same node with its operands renumbered.
    pub fn map_operands(&self, f: impl Fn(Handle) -> Handle) -> Node {
        match self {
            Node::Const(_)
            | Node::ConstVec(_)
            | Node::Load { .. }
            | Node::Recur { .. }
            | Node::Param(_) => self.clone(),
            Node::Pick { src, components } => Node::Pick {
                src: f(*src),
                components: components.clone(),
            },
            Node::Pack(parts) => Node::Pack(parts.iter().map(|&p| f(p)).collect()),
            Node::Unary(op, x) => Node::Unary(*op, f(*x)),
            Node::Reduce(op, x) => Node::Reduce(*op, f(*x)),
            Node::Prev { of, lag } => Node::Prev {
                of: f(*of),
                lag: *lag,
            },
            Node::Binary(op, a, b) => Node::Binary(*op, f(*a), f(*b)),
            Node::Select(c, a, b) => Node::Select(f(*c), f(*a), f(*b)),
        }
    }
}

/// A node with its type.
#[derive(Clone, Debug, PartialEq)]
pub struct NodeData {
    pub node: Node,
    pub ty: Ty,
}

impl UnOp {
    pub fn name(self) -> &'static str {
        match self {
            UnOp::Neg => "neg",
            UnOp::Not => "not",
            UnOp::Abs => "abs",
            UnOp::Sqrt => "sqrt",
            UnOp::Exp => "exp",
            UnOp::Log => "log",
            UnOp::Sign => "sign",
            UnOp::Sin => "sin",
            UnOp::Cos => "cos",
            UnOp::Tan => "tan",
            UnOp::Asin => "asin",
            UnOp::Acos => "acos",
            UnOp::Tanh => "tanh",
            UnOp::Floor => "floor",
            UnOp::Erf => "erf",
            UnOp::Wrap => "wrap",
            UnOp::Square => "square",
        }
    }

    pub fn from_builtin(b: Builtin) -> Option<UnOp> {
        Some(match b {
            Builtin::Exp => UnOp::Exp,
            Builtin::Log => UnOp::Log,
            Builtin::Sqrt => UnOp::Sqrt,
            Builtin::Abs => UnOp::Abs,
            Builtin::Sign => UnOp::Sign,
            Builtin::Sin => UnOp::Sin,
            Builtin::Cos => UnOp::Cos,
            Builtin::Tan => UnOp::Tan,
            Builtin::Asin => UnOp::Asin,
            Builtin::Acos => UnOp::Acos,
            Builtin::Tanh => UnOp::Tanh,
            Builtin::Floor => UnOp::Floor,
            Builtin::Erf => UnOp::Erf,
            Builtin::Wrap => UnOp::Wrap,
            _ => return None,
        })
    }

    /// The language's meaning of the operation (see `check::builtins`).
    pub fn apply(self, x: f64) -> f64 {
        match self {
            UnOp::Neg => builtins::unary(HirUnary::Neg, x),
            UnOp::Not => builtins::unary(HirUnary::Not, x),
            UnOp::Square => x * x,
            UnOp::Abs => Builtin::Abs.map(x).expect("abs"),
            UnOp::Sqrt => Builtin::Sqrt.map(x).expect("sqrt"),
            UnOp::Exp => Builtin::Exp.map(x).expect("exp"),
            UnOp::Log => Builtin::Log.map(x).expect("log"),
            UnOp::Sign => Builtin::Sign.map(x).expect("sign"),
            UnOp::Sin => Builtin::Sin.map(x).expect("sin"),
            UnOp::Cos => Builtin::Cos.map(x).expect("cos"),
            UnOp::Tan => Builtin::Tan.map(x).expect("tan"),
            UnOp::Asin => Builtin::Asin.map(x).expect("asin"),
            UnOp::Acos => Builtin::Acos.map(x).expect("acos"),
            UnOp::Tanh => Builtin::Tanh.map(x).expect("tanh"),
            UnOp::Floor => Builtin::Floor.map(x).expect("floor"),
            UnOp::Erf => Builtin::Erf.map(x).expect("erf"),
            UnOp::Wrap => Builtin::Wrap.map(x).expect("wrap"),
        }
    }
}

impl BinOp {
    pub fn name(self) -> &'static str {
        match self {
            BinOp::Add => "add",
            BinOp::Sub => "sub",
            BinOp::Mul => "mul",
            BinOp::Div => "div",
            BinOp::Pow => "pow",
            BinOp::Min => "min",
            BinOp::Max => "max",
            BinOp::Lt => "lt",
            BinOp::Le => "le",
            BinOp::Eq => "eq",
            BinOp::Ne => "ne",
            BinOp::And => "and",
            BinOp::Or => "or",
            BinOp::Atan2 => "atan2",
            BinOp::Mod => "mod",
        }
    }

    pub fn is_commutative(self) -> bool {
        matches!(
            self,
            BinOp::Add
                | BinOp::Mul
                | BinOp::Min
                | BinOp::Max
                | BinOp::Eq
                | BinOp::Ne
                | BinOp::And
                | BinOp::Or
        )
    }

    pub fn apply(self, a: f64, b: f64) -> f64 {
        let hir = |op| builtins::binary(op, a, b);
        match self {
            BinOp::Add => hir(HirBinary::Add),
            BinOp::Sub => hir(HirBinary::Sub),
            BinOp::Mul => hir(HirBinary::Mul),
            BinOp::Div => hir(HirBinary::Div),
            BinOp::Pow => hir(HirBinary::Pow),
            BinOp::Min => a.min(b),
            BinOp::Max => a.max(b),
            BinOp::Lt => hir(HirBinary::Lt),
            BinOp::Le => hir(HirBinary::Le),
            BinOp::Eq => hir(HirBinary::Eq),
            BinOp::Ne => hir(HirBinary::Ne),
            BinOp::And => hir(HirBinary::And),
            BinOp::Or => hir(HirBinary::Or),
            BinOp::Atan2 => a.atan2(b),
            BinOp::Mod => builtins::floored_mod(a, b),
        }
    }
}

impl ReduceOp {
    pub fn name(self) -> &'static str {
        match self {
            ReduceOp::Sum => "sum",
            ReduceOp::Prod => "prod",
            ReduceOp::Min => "min",
            ReduceOp::Max => "max",
        }
    }

    pub fn apply(self, values: &[f64]) -> f64 {
        match self {
            ReduceOp::Sum => values.iter().sum(),
            ReduceOp::Prod => values.iter().product(),
            ReduceOp::Min => values.iter().copied().fold(f64::NAN, f64::min),
            ReduceOp::Max => values.iter().copied().fold(f64::NAN, f64::max),
        }
    }
}
