//! From pest pairs to the AST: items, weights, and the precedence parser for expressions.
//!
//! The grammar leaves expressions flat (operands and operator tokens); this
//! file builds them into trees with an explicit operator stack, so no input
//! can make it recurse deeper than its bracket nesting.

use super::ast::*;
use super::{MAX_EXPR_DEPTH, Sink};
use crate::diag::{Code, Diagnostic};
use crate::source::{SourceId, Span};
use pest::iterators::Pair;

#[derive(pest_derive::Parser)]
#[grammar = "../../grammar/reward.pest"]
pub(super) struct RewardParser;

/// Builds AST nodes from the pairs of one chunk, whose text starts at `offset`
/// in the source file.
pub(super) struct Builder<'d> {
    pub source: SourceId,
    pub offset: usize,
    pub sink: &'d mut Sink,
}

impl Builder<'_> {
    fn span(&self, pair: &Pair<Rule>) -> Span {
        let s = pair.as_span();
        Span::new(self.source, self.offset + s.start(), self.offset + s.end())
    }

    fn ident(&self, pair: Pair<Rule>) -> Ident {
        Ident {
            name: pair.as_str().to_string(),
            span: self.span(&pair),
        }
    }

    pub fn items(&mut self, chunk: Pair<Rule>, out: &mut Vec<Item>) {
        for pair in chunk.into_inner() {
            let item = match pair.as_rule() {
                Rule::env_decl => Item::Env(self.env_name(pair)),
                Rule::include_decl => self.include(pair),
                Rule::let_decl => self.let_decl(pair),
                Rule::state_decl => match self.let_decl(pair) {
                    Item::Let(l) => Item::State(l),
                    other => other,
                },
                Rule::fn_decl => self.fn_decl(pair),
                Rule::setting => self.setting(pair),
                Rule::term_decl => self.term(pair),
                Rule::curriculum_decl => {
                    let mut inner = pair.into_inner();
                    inner.next(); // the keyword
                    let term = self.ident(inner.next().expect("curriculum has a term"));
                    let schedule = self.expr(inner.next().expect("curriculum has a schedule"));
                    Item::Curriculum(Curriculum { term, schedule })
                }
                _ => continue, // EOI
            };
            out.push(item);
        }
    }

    fn env_name(&self, pair: Pair<Rule>) -> EnvName {
        let named = pair
            .into_inner()
            .find(|p| matches!(p.as_rule(), Rule::string | Rule::name))
            .expect("an env line names its environment");
        let span = self.span(&named);
        match named.as_rule() {
            Rule::string => EnvName {
                name: named
                    .into_inner()
                    .next()
                    .map(|p| p.as_str().to_string())
                    .unwrap_or_default(),
                span,
                path: true,
            },
            _ => EnvName {
                name: named.as_str().to_string(),
                span,
                path: false,
            },
        }
    }

    fn include(&mut self, pair: Pair<Rule>) -> Item {
        let string = first_inner(pair, Rule::string);
        let span = self.span(&string);
        let path = string
            .into_inner()
            .next()
            .map(|p| p.as_str().to_string())
            .unwrap_or_default();
        Item::Include(Include { path, span })
    }

    /// `let` and `state`: a name, maybe (wrongly) parameters, a value.
    fn let_decl(&mut self, pair: Pair<Rule>) -> Item {
        let mut inner = pair
            .into_inner()
            .filter(|p| !matches!(p.as_rule(), Rule::kw_let | Rule::kw_state));
        let name = self.ident(inner.next().expect("let has a name"));
        let mut next = inner.next().expect("let has a value");
        let mut params = None;
        if next.as_rule() == Rule::params {
            params = Some(self.span(&next));
            next = inner.next().expect("let has a value");
        }
        let value = self.expr(next);
        let init = inner
            .find(|p| p.as_rule() != Rule::kw_from)
            .map(|p| self.expr(p));
        Item::Let(Let {
            name,
            value,
            params,
            init,
        })
    }

    fn fn_decl(&mut self, pair: Pair<Rule>) -> Item {
        let mut inner = pair.into_inner().filter(|p| p.as_rule() != Rule::kw_fn);
        let name = self.ident(inner.next().expect("fn has a name"));
        let params = inner
            .next()
            .expect("fn has parameters")
            .into_inner()
            .map(|p| self.ident(p))
            .collect();
        let body = self.expr(inner.next().expect("fn has a body"));
        Item::Fn(FnDef { name, params, body })
    }

    fn setting(&mut self, pair: Pair<Rule>) -> Item {
        let span = self.span(&pair);
        let mut inner = pair.into_inner();
        let name = self.ident(inner.next().expect("setting has a name"));
        let value_pair = inner
            .next()
            .and_then(|p| p.into_inner().next())
            .expect("setting has a value");
        let value = match value_pair.as_rule() {
            Rule::signed_number => {
                let span = self.span(&value_pair);
                SettingValue::Number(self.number_value(value_pair.as_str(), span), span)
            }
            _ => SettingValue::Word(self.ident(value_pair)),
        };
        let except = inner
            .next()
            .map(|list| {
                list.into_inner()
                    .filter(|p| p.as_rule() == Rule::name)
                    .map(|p| self.ident(p))
                    .collect()
            })
            .unwrap_or_default();
        Item::Setting(Setting {
            name,
            value,
            except,
            span,
        })
    }

    fn term(&mut self, pair: Pair<Rule>) -> Item {
        let mut inner = pair.into_inner();
        let kind_pair = inner.next().expect("term has a kind");
        let kind_span = self.span(&kind_pair);
        let kind = match kind_pair.into_inner().next().map(|p| p.as_rule()) {
            Some(Rule::kw_potential) => TermKind::Potential,
            Some(Rule::kw_shape) => TermKind::Shape,
            _ => TermKind::Reward,
        };
        let name = self.ident(inner.next().expect("term has a name"));
        let weight = self.weight(inner.next().expect("term has a weight"));
        let expr = self.expr(inner.next().expect("term has an expression"));
        Item::Term(Term {
            kind,
            kind_span,
            name,
            weight,
            expr,
        })
    }

    fn weight(&mut self, pair: Pair<Rule>) -> Weight {
        let inner = pair.into_inner().next().expect("weight has a body");
        match inner.as_rule() {
            Rule::weight_forms => {
                let span = self.span(&inner);
                let forms = inner
                    .into_inner()
                    .map(|form| {
                        let mut parts = form.into_inner();
                        let name = self.ident(parts.next().expect("form has a name"));
                        let value = self.weight_value(parts.next().expect("form has a weight"));
                        (name, value)
                    })
                    .collect();
                Weight::Forms { forms, span }
            }
            _ => Weight::Single(self.weight_value(inner)),
        }
    }

    fn weight_value(&mut self, pair: Pair<Rule>) -> Expr {
        let inner = pair.into_inner().next().expect("weight value has a body");
        let span = self.span(&inner);
        match inner.as_rule() {
            Rule::signed_number => self.number(inner.as_str(), span),
            Rule::paren_expr => self.expr(first_inner(inner, Rule::expr)),
            _ => Expr {
                kind: ExprKind::Name(inner.as_str().to_string()),
                span,
            },
        }
    }

    fn number_value(&mut self, text: &str, span: Span) -> f64 {
        match text.parse::<f64>() {
            Ok(v) if v.is_finite() => v,
            _ => {
                self.sink.push(
                    Diagnostic::new(Code::InvalidNumber, format!("number `{text}` is too large"))
                        .label(span, "this overflows a 64-bit float")
                        .help("weights and constants must be finite numbers"),
                );
                f64::NAN
            }
        }
    }

    fn number(&mut self, text: &str, span: Span) -> Expr {
        let value = self.number_value(text, span);
        let kind = if value.is_nan() {
            ExprKind::Error
        } else {
            ExprKind::Number(value)
        };
        Expr { kind, span }
    }

    /// An `expr` pair: operands and operators, built with an operator stack.
    pub fn expr(&mut self, pair: Pair<Rule>) -> Expr {
        self.expr_with_depth(pair).0
    }

    fn expr_with_depth(&mut self, pair: Pair<Rule>) -> (Expr, u32) {
        let (base, text) = (self.offset + pair.as_span().start(), pair.as_str());
        let built = self.climb(pair);
        warn_else_takes_in(&built.0, base, text, self.sink);
        built
    }

    fn climb(&mut self, pair: Pair<Rule>) -> (Expr, u32) {
        let mut climber = Climber::default();
        for token in pair.into_inner() {
            if token.as_rule() == Rule::operand {
                for part in token.into_inner() {
                    match part.as_rule() {
                        Rule::neg => climber.push_op(Op::Unary(UnaryOp::Neg, self.span(&part))),
                        Rule::not => climber.push_op(Op::Unary(UnaryOp::Not, self.span(&part))),
                        Rule::kw_if => climber.push_op(Op::If(self.span(&part))),
                        Rule::member | Rule::index => {
                            let base = climber.operands.pop().expect("postfix follows a primary");
                            let applied = self.postfix(base, part);
                            climber.push_operand(applied);
                        }
                        _ => {
                            let primary = self.primary(part);
                            climber.push_operand(primary);
                        }
                    }
                }
            } else {
                let span = self.span(&token);
                let result = match token.as_rule() {
                    Rule::kw_then => climber.then(span),
                    Rule::kw_else => climber.otherwise(span),
                    rule => climber.binary(binary_op(rule)),
                };
                if let Err(d) = result {
                    self.sink.push(d);
                    return (error_expr(span), 1);
                }
            }
        }
        match climber.finish() {
            Ok(done) => done,
            Err(d) => {
                let span = d.span().expect("climber errors have a span");
                self.sink.push(d);
                (error_expr(span), 1)
            }
        }
    }

    fn primary(&mut self, pair: Pair<Rule>) -> (Expr, u32) {
        let span = self.span(&pair);
        match pair.as_rule() {
            Rule::quantity => {
                let mut inner = pair.into_inner();
                let number = inner.next().expect("a quantity has a number");
                let number_span = self.span(&number);
                let value = self.number(number.as_str(), number_span);
                match (inner.next(), value.kind) {
                    (Some(unit), ExprKind::Number(value)) => {
                        let unit = self.ident(unit);
                        (node(ExprKind::Quantity { value, unit }, span), 1)
                    }
                    (_, kind) => (node(kind, number_span), 1),
                }
            }
            Rule::name => (
                Expr {
                    kind: ExprKind::Name(pair.as_str().to_string()),
                    span,
                },
                1,
            ),
            Rule::paren_expr => self.expr_with_depth(first_inner(pair, Rule::expr)),
            Rule::call => {
                let mut inner = pair.into_inner();
                let func = self.ident(inner.next().expect("call has a name"));
                let (args, depth) = self.list(inner);
                (node(ExprKind::Call { func, args }, span), depth + 1)
            }
            Rule::vector => {
                let (items, depth) = self.list(pair.into_inner());
                (node(ExprKind::Vector(items), span), depth + 1)
            }
            rule => unreachable!("primary rule {rule:?}"),
        }
    }

    fn list<'i>(&mut self, pairs: impl Iterator<Item = Pair<'i, Rule>>) -> (Vec<Expr>, u32) {
        let mut depth = 0;
        let items = pairs
            .map(|p| {
                let (e, d) = self.expr_with_depth(p);
                depth = depth.max(d);
                e
            })
            .collect();
        (items, depth)
    }

    fn postfix(&mut self, (base, depth): (Expr, u32), pair: Pair<Rule>) -> (Expr, u32) {
        let span = base.span.to(self.span(&pair));
        let kind = if pair.as_rule() == Rule::member {
            let member = self.ident(first_inner(pair, Rule::word));
            ExprKind::Member {
                base: Box::new(base),
                member,
            }
        } else {
            let items = pair.into_inner().map(|p| self.index_item(p)).collect();
            ExprKind::Index {
                base: Box::new(base),
                items,
            }
        };
        (node(kind, span), depth + 1)
    }

    fn index_item(&mut self, pair: Pair<Rule>) -> IndexItem {
        let span = self.span(&pair);
        match pair.as_rule() {
            Rule::int => IndexItem::Int(parse_index(pair.as_str()), span),
            Rule::index_range => {
                let mut ends = pair.into_inner().map(|p| parse_index(p.as_str()));
                let start = ends.next().unwrap_or(0);
                let end = ends.next().unwrap_or(0);
                IndexItem::Range(start, end, span)
            }
            Rule::joint_ref => {
                let mut words = pair.into_inner();
                let side = self.ident(words.next().expect("qualified joint has a side"));
                let name = self.ident(words.next().expect("qualified joint has a name"));
                IndexItem::Qualified { side, name }
            }
            _ => IndexItem::Name(self.ident(pair)),
        }
    }
}

/// Saturates: an index too large for `u64` is out of range all the same.
fn parse_index(text: &str) -> u64 {
    text.parse().unwrap_or(u64::MAX)
}

fn first_inner(pair: Pair<Rule>, rule: Rule) -> Pair<Rule> {
    pair.into_inner()
        .find(|p| p.as_rule() == rule)
        .unwrap_or_else(|| panic!("grammar guarantees a {rule:?}"))
}

fn node(kind: ExprKind, span: Span) -> Expr {
    Expr { kind, span }
}

fn error_expr(span: Span) -> Expr {
    node(ExprKind::Error, span)
}

pub(super) fn too_deep(span: Span) -> Diagnostic {
    Diagnostic::new(Code::TooDeep, "expression is nested too deeply")
        .label(
            span,
            format!("more than {MAX_EXPR_DEPTH} levels of operations"),
        )
        .help("split the expression into named parts with `let`")
}

fn binary_op(rule: Rule) -> BinaryOp {
    match rule {
        Rule::add => BinaryOp::Add,
        Rule::sub => BinaryOp::Sub,
        Rule::mul => BinaryOp::Mul,
        Rule::div => BinaryOp::Div,
        Rule::rem => BinaryOp::Rem,
        Rule::pow => BinaryOp::Pow,
        Rule::lt => BinaryOp::Lt,
        Rule::le => BinaryOp::Le,
        Rule::gt => BinaryOp::Gt,
        Rule::ge => BinaryOp::Ge,
        Rule::eq => BinaryOp::Eq,
        Rule::ne => BinaryOp::Ne,
        Rule::and => BinaryOp::And,
        Rule::or => BinaryOp::Or,
        rule => unreachable!("infix rule {rule:?}"),
    }
}

/// How tightly an operator binds; higher binds tighter.
fn binary_precedence(op: BinaryOp) -> u8 {
    match op {
        BinaryOp::Or => 1,
        BinaryOp::And => 2,
        BinaryOp::Lt | BinaryOp::Le | BinaryOp::Gt | BinaryOp::Ge | BinaryOp::Eq | BinaryOp::Ne => {
            4
        }
        BinaryOp::Add | BinaryOp::Sub => 5,
        BinaryOp::Mul | BinaryOp::Div | BinaryOp::Rem => 6,
        BinaryOp::Pow => 8,
    }
}

fn unary_precedence(op: UnaryOp) -> u8 {
    match op {
        UnaryOp::Not => 3, // `not a < b` is `not (a < b)`
        UnaryOp::Neg => 7, // `-x^2` is `-(x^2)`, `-x * y` is `(-x) * y`
    }
}

/// The trap of `if c then a else b` followed, on the next line, by `* gate`:
/// the `else` branch extends as far as it can, so the gate gates `b` alone,
/// though it reads as gating the whole `if`. A warning (W0009) where an
/// `else` branch is an operator whose right operand begins on a later line
/// than its left one ends. Walks the nodes this expression's operators made
/// (parenthesised parts and arguments were checked as expressions of their own).
fn warn_else_takes_in(expr: &Expr, base: usize, text: &str, sink: &mut Sink) {
    let mut stack = vec![expr];
    while let Some(e) = stack.pop() {
        match &e.kind {
            ExprKind::Unary(_, x) => stack.push(x),
            ExprKind::Binary(_, a, b) => stack.extend([&**a, &**b]),
            ExprKind::If {
                cond,
                then,
                otherwise,
            } => {
                if let ExprKind::Binary(op, lhs, rhs) = &otherwise.kind {
                    let (from, to) = (lhs.span.end as usize, rhs.span.start as usize);
                    let between = text.get(from.saturating_sub(base)..to.saturating_sub(base));
                    if between.is_some_and(|t| t.contains('\n')) {
                        sink.push(else_warning(*op, rhs.span, e.span));
                    }
                }
                stack.extend([&**cond, &**then, &**otherwise]);
            }
            _ => {}
        }
    }
}

fn else_warning(op: BinaryOp, rhs: Span, whole: Span) -> Diagnostic {
    Diagnostic::new(
        Code::ElseTakesIn,
        format!(
            "the `else` branch takes in the `{}` on the next line",
            op.symbol()
        ),
    )
    .label(rhs, "this is part of the `else` branch only")
    .label(whole, "not of this whole `if`")
    .help(
        "to apply it to the whole `if`, write `(if ... then ... else ...) * gate`; to keep it \
         in the branch, put it on the branch's line or in parentheses",
    )
}

/// An entry of the operator stack.
enum Op {
    Unary(UnaryOp, Span),
    Binary(BinaryOp),
    /// `if` seen, waiting for `then`.
    If(Span),
    /// `if c then` seen, waiting for `else`.
    Then {
        if_span: Span,
        cond: (Expr, u32),
    },
    /// `if c then a else` seen: the else branch extends as far as possible.
    Else {
        if_span: Span,
        cond: (Expr, u32),
        then: (Expr, u32),
    },
}

/// Operator-precedence parsing with explicit stacks (no recursion).
#[derive(Default)]
struct Climber {
    operands: Vec<(Expr, u32)>,
    ops: Vec<Op>,
    /// The first node that went over [`MAX_EXPR_DEPTH`]; it was replaced by
    /// an error node, so no tree deeper than the limit is ever built.
    too_deep: Option<Span>,
}

impl Climber {
    fn push_op(&mut self, op: Op) {
        self.ops.push(op);
    }

    fn push_operand(&mut self, (expr, depth): (Expr, u32)) {
        if depth > MAX_EXPR_DEPTH {
            self.too_deep.get_or_insert(expr.span);
            self.operands.push((error_expr(expr.span), 1));
        } else {
            self.operands.push((expr, depth));
        }
    }

    /// Applies stacked operators while `keep_going` says the top one binds
    /// tighter than what comes next.
    fn reduce_while(&mut self, keep_going: impl Fn(&Op) -> bool) {
        while self.ops.last().is_some_and(&keep_going) {
            let op = self.ops.pop().expect("checked above");
            let reduced = match op {
                Op::Unary(op, span) => {
                    let (operand, d) = self.operands.pop().expect("unary has an operand");
                    let span = span.to(operand.span);
                    (node(ExprKind::Unary(op, Box::new(operand)), span), d + 1)
                }
                Op::Binary(op) => {
                    let (rhs, dr) = self.operands.pop().expect("binary has a right operand");
                    let (lhs, dl) = self.operands.pop().expect("binary has a left operand");
                    let span = lhs.span.to(rhs.span);
                    let kind = ExprKind::Binary(op, Box::new(lhs), Box::new(rhs));
                    (node(kind, span), dl.max(dr) + 1)
                }
                Op::Else {
                    if_span,
                    cond,
                    then,
                } => {
                    let (otherwise, de) = self.operands.pop().expect("else has a branch");
                    let span = if_span.to(otherwise.span);
                    let depth = cond.1.max(then.1).max(de) + 1;
                    let kind = ExprKind::If {
                        cond: Box::new(cond.0),
                        then: Box::new(then.0),
                        otherwise: Box::new(otherwise),
                    };
                    (node(kind, span), depth)
                }
                Op::If(_) | Op::Then { .. } => unreachable!("barriers are never reduced"),
            };
            self.push_operand(reduced);
        }
    }

    fn binary(&mut self, op: BinaryOp) -> Result<(), Diagnostic> {
        let p = binary_precedence(op);
        let right_assoc = op == BinaryOp::Pow;
        self.reduce_while(|top| match top {
            Op::Unary(u, _) => unary_precedence(*u) >= p,
            Op::Binary(b) => {
                let q = binary_precedence(*b);
                q > p || (q == p && !right_assoc)
            }
            _ => false,
        });
        self.ops.push(Op::Binary(op));
        Ok(())
    }

    fn reduce_to_barrier(&mut self) {
        self.reduce_while(|top| matches!(top, Op::Unary(..) | Op::Binary(..) | Op::Else { .. }));
    }

    fn then(&mut self, span: Span) -> Result<(), Diagnostic> {
        self.reduce_to_barrier();
        match self.ops.pop() {
            Some(Op::If(if_span)) => {
                let cond = self.operands.pop().expect("if has a condition");
                self.ops.push(Op::Then { if_span, cond });
                Ok(())
            }
            Some(Op::Then { if_span, .. }) => Err(Diagnostic::new(
                Code::Syntax,
                "expected `else`, found `then`",
            )
            .label(span, "a second `then`")
            .label(if_span, "for this `if`")
            .help("write `if CONDITION then A else B`")),
            _ => Err(Diagnostic::new(Code::Syntax, "`then` without `if`")
                .label(span, "no `if` before this")
                .help("write `if CONDITION then A else B`")),
        }
    }

    fn otherwise(&mut self, span: Span) -> Result<(), Diagnostic> {
        self.reduce_to_barrier();
        match self.ops.pop() {
            Some(Op::Then { if_span, cond }) => {
                let then = self.operands.pop().expect("then has a branch");
                self.ops.push(Op::Else {
                    if_span,
                    cond,
                    then,
                });
                Ok(())
            }
            Some(Op::If(if_span)) => Err(Diagnostic::new(
                Code::Syntax,
                "expected `then`, found `else`",
            )
            .label(span, "`else` before any `then`")
            .label(if_span, "for this `if`")
            .help("write `if CONDITION then A else B`")),
            _ => Err(Diagnostic::new(Code::Syntax, "`else` without `if`")
                .label(span, "no `if ... then` before this")
                .help("write `if CONDITION then A else B`")),
        }
    }

    fn finish(mut self) -> Result<(Expr, u32), Diagnostic> {
        self.reduce_to_barrier();
        if let Some(span) = self.too_deep {
            return Err(too_deep(span));
        }
        match self.ops.pop() {
            None => Ok(self.operands.pop().expect("an expression has an operand")),
            Some(Op::If(span) | Op::Then { if_span: span, .. }) => {
                Err(Diagnostic::new(Code::Syntax, "`if` without `else`")
                    .label(span, "this `if` has no `else` branch")
                    .help("write `if CONDITION then A else B`: both branches are needed"))
            }
            Some(_) => unreachable!("reduced above"),
        }
    }
}
