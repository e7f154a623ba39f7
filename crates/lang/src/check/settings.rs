//! Per-spec settings: `shaping`, `gamma_s`, `scale_by_dt`, `only_positive [except ...]`,
//! the gait clock's `clock_period` and `clock_start`.

use super::context::Checker;
use super::names::did_you_mean;
use super::{Clock, Settings, Shaping};
use crate::diag::{Code, Diagnostic};
use crate::source::Span;
use crate::syntax::ast::{Ident, Setting, SettingValue};
use std::collections::HashMap;

/// The values `gamma_s` takes: (0, 1].
const GAMMA: pbrsc_config::Interval = pbrsc_config::Interval::left_open(0.0, 1.0);

/// Every setting, with what it accepts (for messages).
pub const SETTINGS: &[(&str, &str)] = &[
    ("shaping", "`direct`, `potential` or `off`"),
    ("gamma_s", "a number in (0, 1]"),
    ("scale_by_dt", "`true` or `false`"),
    (
        "only_positive",
        "`true` or `false`, optionally followed by `except TERM, ...`",
    ),
    ("clock_period", "a period in seconds, from 0.01 to 100"),
    ("clock_start", "`zero` or `random`"),
];

/// The periods (s) `clock_period` takes.
const PERIOD: pbrsc_config::Interval = pbrsc_config::Interval::closed(0.01, 100.0);

impl Checker<'_> {
    /// Reads the settings of a spec (all files); unknown, repeated or
    /// malformed ones are reported and left at their defaults.
    pub fn settings(&mut self, settings: &[&Setting]) -> (Settings, Vec<Ident>) {
        let mut out = Settings::default();
        let mut except = Vec::new();
        let mut seen: HashMap<&str, Span> = HashMap::new();
        for s in settings {
            let name = s.name.name.as_str();
            let Some(&(_, accepts)) = SETTINGS.iter().find(|(n, _)| *n == name) else {
                self.unknown_setting(s);
                continue;
            };
            if let Some(&first) = seen.get(name) {
                self.report(
                    Diagnostic::new(Code::DuplicateSetting, format!("`{name}` is set twice"))
                        .label(s.name.span, "set again here")
                        .label(first, "first set here")
                        .help("a setting is given once per spec, including its included files"),
                );
                continue;
            }
            seen.insert(name, s.name.span);
            if !s.except.is_empty() && name != "only_positive" {
                self.bad_value(
                    s.except[0].span,
                    name,
                    accepts,
                    "`except` belongs to `only_positive`",
                );
            }
            self.apply(s, accepts, &mut out, &mut except);
        }
        (out, except)
    }

    /// Reads one known, first-time setting into `out`.
    fn apply(&mut self, s: &Setting, accepts: &str, out: &mut Settings, except: &mut Vec<Ident>) {
        let name = s.name.name.as_str();
        match name {
            "shaping" => out.shaping = self.shaping_value(&s.value, accepts),
            "gamma_s" => out.gamma_s = self.gamma_value(&s.value, accepts).unwrap_or(out.gamma_s),
            "scale_by_dt" => {
                out.scale_by_dt = self
                    .bool_value(&s.value, name, accepts)
                    .unwrap_or(out.scale_by_dt)
            }
            "clock_period" | "clock_start" if self.schema.lookup("phase").is_none() => {
                let env = self.schema.env;
                self.report(
                    Diagnostic::new(
                        Code::MissingSignal,
                        format!("`{env}` has no gait clock for `{name}` to set"),
                    )
                    .label(s.name.span, "sets the phase the policy observes")
                    .help("a gait clock needs a legged robot's env (its `phase` signal)"),
                );
            }
            "clock_period" => {
                if let Some(p) = self.period_value(&s.value, accepts) {
                    out.clock.get_or_insert_with(Clock::default).period = p;
                }
            }
            "clock_start" => {
                if let Some(random) = self.start_value(&s.value, accepts) {
                    out.clock.get_or_insert_with(Clock::default).random_start = random;
                }
            }
            _ => {
                let Some(b) = self.bool_value(&s.value, name, accepts) else {
                    return;
                };
                out.only_positive = b;
                if !b && !s.except.is_empty() {
                    self.report(
                        Diagnostic::new(
                            Code::SettingNoEffect,
                            "`except` has no effect when `only_positive = false`",
                        )
                        .label(s.except[0].span, "nothing is clipped, so nothing is exempt"),
                    );
                }
                *except = s.except.clone();
            }
        }
    }

    fn unknown_setting(&mut self, s: &Setting) {
        let name = &s.name.name;
        let help = did_you_mean(name, SETTINGS.iter().map(|(n, _)| *n)).or_else(|| {
            matches!(s.value, SettingValue::Number(..))
                .then(|| format!("to name a constant, write `let {name} = ...`"))
        });
        let known: Vec<&str> = SETTINGS.iter().map(|(n, _)| *n).collect();
        self.report(
            Diagnostic::new(Code::UnknownSetting, format!("unknown setting `{name}`"))
                .label(s.name.span, "not a setting")
                .maybe_help(help)
                .note(format!("the settings are {}", known.join(", "))),
        );
    }

    fn bad_value(&mut self, span: Span, name: &str, accepts: &str, problem: &str) {
        self.report(
            Diagnostic::new(Code::BadSettingValue, format!("invalid value for `{name}`"))
                .label(span, problem.to_string())
                .help(format!("`{name}` takes {accepts}")),
        );
    }

    fn shaping_value(&mut self, value: &SettingValue, accepts: &str) -> Option<(Shaping, Span)> {
        if let SettingValue::Word(w) = value
            && let Some(shaping) = Shaping::from_keyword(&w.name)
        {
            return Some((shaping, w.span));
        }
        let problem = match value {
            SettingValue::Word(w) => {
                let names = Shaping::ALL.map(Shaping::keyword);
                match did_you_mean(&w.name, names) {
                    Some(s) => format!("not a shaping form; {s}"),
                    None => "not a shaping form".to_string(),
                }
            }
            SettingValue::Number(..) => "a number, not a shaping form".to_string(),
        };
        self.bad_value(value.span(), "shaping", accepts, &problem);
        None
    }

    fn gamma_value(&mut self, value: &SettingValue, accepts: &str) -> Option<f64> {
        self.number_in(value, "gamma_s", accepts, GAMMA)
    }

    fn period_value(&mut self, value: &SettingValue, accepts: &str) -> Option<f64> {
        self.number_in(value, "clock_period", accepts, PERIOD)
    }

    /// A number in `interval`, judged as the f32 the evaluator and the env
    /// use (1e-320 is 0 there).
    fn number_in(
        &mut self,
        value: &SettingValue,
        name: &str,
        accepts: &str,
        interval: pbrsc_config::Interval,
    ) -> Option<f64> {
        match value {
            SettingValue::Number(x, span) if x.is_finite() => {
                match pbrsc_config::f32_in(name, *x, interval) {
                    Ok(_) => Some(*x),
                    Err(e) => {
                        self.bad_value(*span, name, accepts, &e.problem.to_string());
                        None
                    }
                }
            }
            SettingValue::Number(..) => None, // already reported as a bad number
            SettingValue::Word(w) => {
                self.bad_value(w.span, name, accepts, "not a number");
                None
            }
        }
    }

    /// `clock_start`: whether the phase starts at a random point.
    fn start_value(&mut self, value: &SettingValue, accepts: &str) -> Option<bool> {
        match value {
            SettingValue::Word(w) if w.name == "zero" => Some(false),
            SettingValue::Word(w) if w.name == "random" => Some(true),
            _ => {
                self.bad_value(
                    value.span(),
                    "clock_start",
                    accepts,
                    "not `zero` or `random`",
                );
                None
            }
        }
    }

    fn bool_value(&mut self, value: &SettingValue, name: &str, accepts: &str) -> Option<bool> {
        match value {
            SettingValue::Word(w) if w.name == "true" => Some(true),
            SettingValue::Word(w) if w.name == "false" => Some(false),
            _ => {
                self.bad_value(value.span(), name, accepts, "not `true` or `false`");
                None
            }
        }
    }
}
