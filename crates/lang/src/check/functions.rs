//! User functions: `fn NAME(PARAMS) = BODY`, checked once where defined and
//! inlined where called, so a call costs what its body costs and the IR
//! never sees a function.
//!
//! Where it is defined, the body's names are resolved (an unknown name is
//! reported once, there); shapes and units depend on the arguments, so they
//! are checked at each call, with the body's parameters bound to the
//! checked arguments.

use super::context::{Binding, Checker, FnInfo};
use super::hir::{ExprId, Ty};
use super::names::canonical;
use crate::diag::{Code, Diagnostic};
use crate::source::Span;
use crate::syntax::ast::{self, FnDef};

/// Deepest chain of user-function calls inside user functions.
pub const MAX_INLINE_DEPTH: usize = 16;
/// Most expression nodes all inlined bodies of a spec may make together:
/// without it, functions that call others several times grow exponentially
/// (twelve levels of four calls: 4^11 copies of the innermost body).
pub const MAX_INLINED_NODES: usize = 100_000;

/// Codes that do not depend on the arguments' shapes or units: the ones a
/// definition is checked for.
const NAME_CODES: &[Code] = &[
    Code::UnknownName,
    Code::UnknownFunction,
    Code::WrongArity,
    Code::SelfReference,
    Code::BadFunction,
    Code::TooDeep,
    Code::InlineLimit,
];

impl Checker<'_> {
    pub fn check_fn(&mut self, def: &FnDef) {
        let key = canonical(&def.name.name).into_owned();
        if let Some(d) = self.undefinable(def, &key) {
            self.report(d);
            return;
        }
        // The function is known inside its own body, so that a call of
        // itself is reported as recursion.
        self.functions.insert(
            key.clone(),
            FnInfo {
                def: def.clone(),
                used: false,
                broken: false,
            },
        );
        let kept = self.resolve_body(def, &key);
        let info = self.functions.get_mut(&key).expect("inserted above");
        info.broken = kept.iter().any(Diagnostic::is_error);
        info.used = false;
        self.diagnostics.extend(kept);
    }

    /// Why `def` cannot be defined: its name is taken, or a parameter is
    /// given twice.
    fn undefinable(&self, def: &FnDef, key: &str) -> Option<Diagnostic> {
        let clash = if self.functions.contains_key(key) {
            Some("a function of this name is already defined".to_string())
        } else if super::builtins::function(&def.name.name).is_some() {
            Some(format!("`{}` is a built-in function", def.name.name))
        } else {
            None
        };
        if let Some(why) = clash {
            return Some(
                Diagnostic::new(
                    Code::BadFunction,
                    format!("`{}` cannot be defined here", def.name.name),
                )
                .label(def.name.span, why)
                .help("choose another name"),
            );
        }
        let mut seen: Vec<&str> = Vec::new();
        for p in &def.params {
            if seen.contains(&p.name.as_str()) {
                return Some(
                    Diagnostic::new(
                        Code::BadFunction,
                        format!("the parameter `{}` is given twice", p.name),
                    )
                    .label(p.span, "again here")
                    .help("give each parameter its own name"),
                );
            }
            seen.push(&p.name);
        }
        None
    }

    /// Resolves the body's names once, with scalar stand-ins for the
    /// parameters, and returns only the diagnostics that do not depend on
    /// them; the HIR built on the way is dropped.
    fn resolve_body(&mut self, def: &FnDef, key: &str) -> Vec<Diagnostic> {
        self.inlining.push(key.to_string());
        let (hir_len, facts_len, diag_len) =
            (self.hir.len(), self.facts.len(), self.diagnostics.len());
        let stand_ins: Vec<ExprId> = def
            .params
            .iter()
            .map(|p| {
                self.add(
                    super::hir::HKind::Const(0.0),
                    Ty::Scalar,
                    p.span,
                    super::context::Labels::None,
                )
            })
            .collect();
        self.with_params(def, &stand_ins, |c| {
            c.expr(&def.body);
        });
        self.inlining.pop();
        self.hir.truncate(hir_len);
        self.facts.truncate(facts_len);
        let found: Vec<Diagnostic> = self.diagnostics.drain(diag_len..).collect();
        found
            .into_iter()
            .filter(|d| NAME_CODES.contains(&d.code))
            .collect()
    }

    /// Runs `f` with the parameters of `def` bound to `args`, then unbinds them.
    fn with_params<T>(
        &mut self,
        def: &FnDef,
        args: &[ExprId],
        f: impl FnOnce(&mut Self) -> T,
    ) -> T {
        let mut shadowed = Vec::new();
        for (p, &a) in def.params.iter().zip(args) {
            let key = canonical(&p.name).into_owned();
            let old = self.scope.insert(key.clone(), Binding::Param(a));
            shadowed.push((key, old));
        }
        let out = f(self);
        for (key, old) in shadowed.into_iter().rev() {
            match old {
                Some(b) => self.scope.insert(key, b),
                None => self.scope.remove(&key),
            };
        }
        out
    }

    /// A call of a user function: its body, checked with these arguments.
    pub fn inline_call(
        &mut self,
        func: &ast::Ident,
        args: &[ast::Expr],
        span: Span,
    ) -> Option<ExprId> {
        let key = canonical(&func.name).into_owned();
        let info = self.functions.get_mut(&key)?;
        info.used = true;
        let (def, broken) = (info.def.clone(), info.broken);
        let checked: Vec<Option<ExprId>> = args.iter().map(|a| self.expr(a)).collect();
        if args.len() != def.params.len() {
            self.report(arity_error(&def, args.len(), span));
            return None;
        }
        let args: Vec<ExprId> = checked.into_iter().collect::<Option<_>>()?;
        if broken {
            return None;
        }
        if let Err(refusal) = self.inlinable(&key, &def, span) {
            // `None`: the limit on inlined nodes, reported already.
            if let Some(d) = refusal {
                self.report(d);
            }
            return None;
        }
        self.inlining.push(key);
        let diag_len = self.diagnostics.len();
        let out = self.with_params(&def, &args, |c| c.expr(&def.body));
        self.inlining.pop();
        // Errors inside the body say which call they came from.
        for d in &mut self.diagnostics[diag_len..] {
            if !d.labels.iter().any(|l| l.span == span) {
                d.labels.push(crate::diag::Label {
                    span,
                    message: format!("in this call of `{}`", def.name.name),
                });
            }
        }
        out
    }
}

impl Checker<'_> {
    /// Whether the call of `def` (canonical name `key`) at `span` can be
    /// inlined; if not, why: recursion, a chain of calls too deep, or the
    /// spec's inlined bodies too large already (said once, then `None`).
    fn inlinable(&mut self, key: &str, def: &FnDef, span: Span) -> Result<(), Option<Diagnostic>> {
        if self.inlining.iter().any(|k| k == key) {
            return Err(Some(
                Diagnostic::new(
                    Code::BadFunction,
                    format!("`{}` calls itself", def.name.name),
                )
                .label(span, "this call goes back into a function being expanded")
                .help("functions are inlined, so they cannot be recursive; write the steps out"),
            ));
        }
        if self.inlining.len() >= MAX_INLINE_DEPTH {
            let chain = self.inlining.join(" -> ");
            return Err(Some(
                Diagnostic::new(
                    Code::TooDeep,
                    format!("user functions call each other more than {MAX_INLINE_DEPTH} deep"),
                )
                .label(
                    span,
                    format!("this call of `{}` is one too many", def.name.name),
                )
                .note(format!("the calls: {chain} -> {}", def.name.name))
                .help("write some of the steps out, or name intermediate values with `let`"),
            ));
        }
        if self.inlined_nodes <= MAX_INLINED_NODES {
            return Ok(());
        }
        if std::mem::replace(&mut self.inline_limit_reported, true) {
            return Err(None);
        }
        Err(Some(
            Diagnostic::new(
                Code::InlineLimit,
                format!("user functions inlined to more than {MAX_INLINED_NODES} expression nodes"),
            )
            .label(
                span,
                format!(
                    "the spec's calls grow too large by this call of `{}`",
                    def.name.name
                ),
            )
            .help(
                "functions are inlined at every call, so one that calls another several times \
                 multiplies its size; compute a shared value once with `let`",
            ),
        ))
    }
}

/// A call of `def` with `given` arguments, not as many as it has parameters.
fn arity_error(def: &FnDef, given: usize, span: Span) -> Diagnostic {
    let names: Vec<&str> = def.params.iter().map(|p| p.name.as_str()).collect();
    Diagnostic::new(
        Code::WrongArity,
        format!(
            "`{}` takes {} argument{} ({}), but {} {} given",
            def.name.name,
            names.len(),
            if names.len() == 1 { "" } else { "s" },
            names.join(", "),
            given,
            if given == 1 { "was" } else { "were" }
        ),
    )
    .label(span, format!("{given} arguments"))
    .label(def.name.span, "defined here")
    .help(format!(
        "call it as `{}({})`",
        def.name.name,
        names.join(", ")
    ))
}
