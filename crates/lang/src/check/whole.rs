//! Checks of the spec as a whole, once every item is checked: clipping, settings, unused names.

use super::context::Checker;
use super::items::let_defs;
use super::{CheckedSpec, CheckedTerm, Settings, Shaping};
use crate::diag::{Code, Diagnostic, has_errors};
use crate::source::Span;
use crate::syntax::ast::{Ident, TermKind};
use pbrsc_schema::SignalKind;
use std::collections::HashMap;

pub fn finish(
    mut checker: Checker,
    terms: Vec<CheckedTerm>,
    mut settings: Settings,
    except: Vec<Ident>,
    term_names: &HashMap<String, Span>,
) -> (Option<CheckedSpec>, Vec<Diagnostic>) {
    settings.clip_exempt = exempt_terms(&mut checker, &except, term_names);
    warn_clipped_episode_terms(&mut checker, &terms, &settings);
    warn_clipped_potentials(&mut checker, &terms, &settings);
    if let Some((_, span)) = settings.shaping
        && !terms.iter().any(|t| t.kind == TermKind::Shape)
    {
        checker.report(
            Diagnostic::new(
                Code::SettingNoEffect,
                "`shaping` has no effect: the spec has no `shape` terms",
            )
            .label(span, "chooses the form of `shape` terms")
            .help("write shaping terms as `shape NAME (direct W, potential W) EXPR`"),
        );
    }
    let (dt_signal, done_signal) = required_signals(&mut checker, &terms, &settings);
    let mut unused_fns: Vec<(Span, String)> = checker
        .functions
        .values()
        .filter(|f| !f.used)
        .map(|f| (f.def.name.span, f.def.name.name.clone()))
        .collect();
    unused_fns.sort_by_key(|(span, _)| (span.source, span.start));
    for (span, name) in unused_fns {
        checker.diagnostics.push(
            Diagnostic::new(Code::UnusedFunction, format!("`{name}` is never called"))
                .label(span, "defined here")
                .help("remove it, or call it in a term"),
        );
    }
    for l in &checker.lets {
        if !l.used {
            let d = Diagnostic::new(Code::UnusedLet, format!("`{}` is never used", l.name))
                .label(l.name_span, "defined here")
                .help("remove it, or use it in a term");
            checker.diagnostics.push(d);
        }
    }
    if has_errors(&checker.diagnostics) {
        return (None, checker.diagnostics);
    }
    let lets = let_defs(&checker);
    let spec = CheckedSpec {
        schema: checker.schema.clone(),
        robot_file: None,
        hir: std::mem::take(&mut checker.hir),
        lets,
        terms,
        params: std::mem::take(&mut checker.params),
        settings,
        dt_signal,
        done_signal,
    };
    (Some(spec), checker.diagnostics)
}

fn exempt_terms(
    checker: &mut Checker,
    except: &[Ident],
    term_names: &HashMap<String, Span>,
) -> Vec<String> {
    let mut exempt = Vec::new();
    for ident in except {
        // Term names are keyed by their canonical spelling (`σ` is `sigma`).
        let key = super::names::canonical(&ident.name).into_owned();
        if term_names.contains_key(&key) {
            exempt.push(key);
            continue;
        }
        let names = term_names.keys().map(String::as_str).collect();
        checker.report(super::names::unknown_term(
            Code::UnknownTerm,
            ident,
            names,
            "not a term of this spec",
        ));
    }
    exempt
}

/// The reference code adds the termination penalty after clipping the total;
/// clipping it too would hide falls from the policy.
fn warn_clipped_episode_terms(checker: &mut Checker, terms: &[CheckedTerm], settings: &Settings) {
    warn_clipped(
        checker,
        terms,
        settings,
        Code::ClippedEpisodeTerm,
        |t| t.reads_episode,
        |name| format!("`{name}` reads an episode flag and is clipped with the total"),
        "clipped at 0 with the other terms",
    );
}

/// A potential's rewards `gamma Phi(s') - Phi(s)` sum to nearly nothing
/// along any path, which is what leaves the optimal policy unchanged; cut
/// at 0 with the total, the negative halves of an oscillation vanish and
/// the positive ones pay, so a policy can farm the potential by shaking.
fn warn_clipped_potentials(checker: &mut Checker, terms: &[CheckedTerm], settings: &Settings) {
    let potential_form = !matches!(settings.shaping, Some((Shaping::Direct | Shaping::Off, _)));
    warn_clipped(
        checker,
        terms,
        settings,
        Code::ClippedPotential,
        |t| match t.kind {
            TermKind::Potential => true,
            TermKind::Shape => potential_form,
            TermKind::Reward => false,
        },
        |name| format!("`{name}` is a potential and is clipped with the total"),
        "its rewards are cut at 0 with the other terms",
    );
}

/// `code` for every term that `only_positive` clips and `is_at_risk` picks,
/// with the `except` that adds it after the clip.
fn warn_clipped(
    checker: &mut Checker,
    terms: &[CheckedTerm],
    settings: &Settings,
    code: Code,
    is_at_risk: impl Fn(&CheckedTerm) -> bool,
    message: impl Fn(&str) -> String,
    label: &str,
) {
    if !settings.only_positive {
        return;
    }
    for t in terms {
        let key = super::names::canonical(&t.name).into_owned();
        if is_at_risk(t) && !settings.clip_exempt.contains(&key) {
            checker.report(
                Diagnostic::new(code, message(&t.name))
                    .label(t.span, label)
                    .help(format!(
                        "write `only_positive = true except {}` to add it after the clip",
                        t.name
                    )),
            );
        }
    }
}

/// `dt` (for scaling weights) and `done` (to zero potentials at episode ends),
/// when the spec needs them.
fn required_signals(
    checker: &mut Checker,
    terms: &[CheckedTerm],
    settings: &Settings,
) -> (
    Option<pbrsc_schema::SignalId>,
    Option<pbrsc_schema::SignalId>,
) {
    let schema = checker.schema;
    let done = schema
        .lookup("done")
        .filter(|&s| schema.signal(s).kind == SignalKind::Episode);
    let dt = schema.lookup("dt");
    let env = schema.env;
    if done.is_none()
        && let Some(t) = terms.iter().find(|t| t.kind != TermKind::Reward)
    {
        checker.report(
            Diagnostic::new(
                Code::MissingSignal,
                format!("`{env}` has no `done` signal, which potentials need"),
            )
            .label(t.span, "a potential is 0 on the step that ends an episode")
            .help("use `reward` terms with this environment"),
        );
    }
    if dt.is_none()
        && settings.scale_by_dt
        && let Some(t) = terms.first()
    {
        checker.report(
            Diagnostic::new(
                Code::MissingSignal,
                format!("`{env}` has no `dt` signal to scale weights by"),
            )
            .label(t.span, "weights are multiplied by the control time step")
            .help("write `scale_by_dt = false`"),
        );
    }
    (dt, done)
}
