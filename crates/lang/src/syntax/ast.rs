//! The abstract syntax tree of a `.reward` file, with a span on every node.
//!
//! The tree says what was written, not what it means: names are unresolved
//! strings, and shapes are unknown until the checker runs.

use crate::source::Span;

/// A name as written, with where it was written.
#[derive(Clone, Debug, PartialEq)]
pub struct Ident {
    pub name: String,
    pub span: Span,
}

/// What an `env` line names: a built-in environment (`env humanoid`) or a
/// robot file (`env "robots/go2/robot.toml"`, relative to the spec).
#[derive(Clone, Debug, PartialEq)]
pub struct EnvName {
    /// The name, or the path as written.
    pub name: String,
    pub span: Span,
    /// Written as a string: a robot file's path.
    pub path: bool,
}

/// One parsed file.
#[derive(Clone, Debug, Default)]
pub struct File {
    pub items: Vec<Item>,
    /// Items that did not parse (their errors are reported), so that the
    /// checker does not report what follows from their absence.
    pub broken: Vec<Broken>,
}

/// What is known of an item that did not parse: its keyword, and for a
/// `let` the name it was defining.
#[derive(Clone, Debug)]
pub struct Broken {
    pub keyword: String,
    pub name: Option<Ident>,
}

#[derive(Clone, Debug)]
pub enum Item {
    Env(EnvName),
    Include(Include),
    Let(Let),
    /// `state NAME = EXPR`: a value carried from step to step.
    State(Let),
    Fn(FnDef),
    Setting(Setting),
    Term(Term),
    Curriculum(Curriculum),
}

/// `curriculum TERM = SCHEDULE`: the term's weight times a factor that
/// follows training progress.
#[derive(Clone, Debug)]
pub struct Curriculum {
    pub term: Ident,
    pub schedule: Expr,
}

/// `fn NAME(PARAMS) = BODY`.
#[derive(Clone, Debug)]
pub struct FnDef {
    pub name: Ident,
    pub params: Vec<Ident>,
    pub body: Expr,
}

#[derive(Clone, Debug)]
pub struct Include {
    /// The path as written between the quotes.
    pub path: String,
    /// Span of the quoted path.
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct Let {
    pub name: Ident,
    pub value: Expr,
    /// `let f(x) = ...` was written: parameters belong to `fn` (reported by the checker).
    pub params: Option<Span>,
    /// `state NAME = EXPR from INIT`: what `prev(NAME)` reads before the
    /// episode has a past (else 0).
    pub init: Option<Expr>,
}

/// `name = value [except a, b]`.
#[derive(Clone, Debug)]
pub struct Setting {
    pub name: Ident,
    pub value: SettingValue,
    pub except: Vec<Ident>,
    #[allow(dead_code)] // see `Term::kind_span`
    pub span: Span,
}

#[derive(Clone, Debug)]
pub enum SettingValue {
    Number(f64, Span),
    Word(Ident),
}

impl SettingValue {
    pub fn span(&self) -> Span {
        match self {
            SettingValue::Number(_, span) => *span,
            SettingValue::Word(ident) => ident.span,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TermKind {
    Reward,
    Potential,
    Shape,
}

impl TermKind {
    pub fn keyword(self) -> &'static str {
        match self {
            TermKind::Reward => "reward",
            TermKind::Potential => "potential",
            TermKind::Shape => "shape",
        }
    }
}

#[derive(Clone, Debug)]
pub struct Term {
    pub kind: TermKind,
    // Every node carries its span (the AST's contract), whether or not a
    // diagnostic points at it yet.
    #[allow(dead_code)]
    pub kind_span: Span,
    pub name: Ident,
    pub weight: Weight,
    pub expr: Expr,
}

/// A term's weight: one value, or one per form (`(direct 5.0, potential 1.0)`).
#[derive(Clone, Debug)]
pub enum Weight {
    Single(Expr),
    Forms {
        forms: Vec<(Ident, Expr)>,
        span: Span,
    },
}

#[derive(Clone, Debug)]
pub struct Expr {
    pub kind: ExprKind,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UnaryOp {
    Neg,
    Not,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BinaryOp {
    Add,
    Sub,
    Mul,
    Div,
    /// `a % b`: the floored remainder, as `mod(a, b)`.
    Rem,
    Pow,
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
    And,
    Or,
}

impl BinaryOp {
    /// The operator as written (diagnostics, and the parser tests' trees).
    pub fn symbol(self) -> &'static str {
        match self {
            BinaryOp::Add => "+",
            BinaryOp::Sub => "-",
            BinaryOp::Mul => "*",
            BinaryOp::Div => "/",
            BinaryOp::Rem => "%",
            BinaryOp::Pow => "^",
            BinaryOp::Lt => "<",
            BinaryOp::Le => "<=",
            BinaryOp::Gt => ">",
            BinaryOp::Ge => ">=",
            BinaryOp::Eq => "==",
            BinaryOp::Ne => "!=",
            BinaryOp::And => "and",
            BinaryOp::Or => "or",
        }
    }
}

#[derive(Clone, Debug)]
pub enum ExprKind {
    Number(f64),
    /// A number with a unit written after it: `0.6 m`.
    Quantity {
        value: f64,
        unit: Ident,
    },
    Name(String),
    Unary(UnaryOp, Box<Expr>),
    Binary(BinaryOp, Box<Expr>, Box<Expr>),
    Call {
        func: Ident,
        args: Vec<Expr>,
    },
    /// `[a, b, c]`: components (scalars or vectors) laid end to end.
    Vector(Vec<Expr>),
    /// `base.x`, `base.xy`
    Member {
        base: Box<Expr>,
        member: Ident,
    },
    /// `base[3]`, `base[L.knee, 0..2]`
    Index {
        base: Box<Expr>,
        items: Vec<IndexItem>,
    },
    If {
        cond: Box<Expr>,
        then: Box<Expr>,
        otherwise: Box<Expr>,
    },
    /// Stands in for an expression whose error has been reported.
    Error,
}

#[derive(Clone, Debug)]
pub enum IndexItem {
    /// `3`
    Int(u64, Span),
    /// `0..5`, end exclusive
    Range(u64, u64, Span),
    /// `L.knee`
    Qualified { side: Ident, name: Ident },
    /// `knee` (both sides), `left_knee`, `L` (one side), or a component name
    Name(Ident),
}

impl IndexItem {
    pub fn span(&self) -> Span {
        match self {
            IndexItem::Int(_, span) | IndexItem::Range(_, _, span) => *span,
            IndexItem::Qualified { side, name } => side.span.to(name.span),
            IndexItem::Name(ident) => ident.span,
        }
    }
}
