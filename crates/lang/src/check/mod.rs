//! Checking: names against the env's signal schema, shapes, arity and term kinds.
//!
//! [`check`] takes the items of a spec (its files, includes inlined in order)
//! and returns a [`CheckedSpec`] (every name resolved, every node typed) with
//! all the diagnostics found, or only diagnostics if there was an error. It
//! never panics. [`CheckedSpec::variant`] picks the terms of one variant
//! (baseline, DRS or PBRS), which both the IR and the reference interpreter use.

pub mod builtins;
mod context;
pub mod curriculum;
mod exprs;
mod functions;
pub mod hir;
mod items;
mod names;
mod select;
mod settings;
mod unit_rules;
pub mod units;
pub mod value;
mod whole;

#[cfg(test)]
mod tests;

pub use builtins::Builtin;
pub use curriculum::{Measure, Progress, Schedule};
pub use exprs::MAX_LAG;
pub use hir::{BinaryOp, ExprId, HKind, Hir, LetId, Ty, UnaryOp};
pub use names::{canonical, did_you_mean};
pub use value::{Leaves, Value, evaluate};

use crate::diag::Diagnostic;
use crate::source::{SourceId, Span};
use pbrsc_schema::{Schema, SignalId};

use crate::syntax::ast::{self, Broken, Item, TermKind};
use std::path::{Path, PathBuf};

/// How `shape` terms are compiled: the study's three variants. The one home
/// of their names: the spec keyword (`potential`), the folder tag (`pbrs`)
/// and the label of plots and reports (`PBRS`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Shaping {
    /// As rewards, `w * R(s')` (DRS).
    Direct,
    /// As potentials, `w * (gamma_s * R(s') - R(s))` (PBRS).
    Potential,
    /// Left out: the baseline.
    Off,
}

impl Shaping {
    /// The form used when neither the spec nor the command line chooses.
    pub const DEFAULT: Shaping = Shaping::Potential;

    /// Every variant, in report order: baseline, DRS, PBRS.
    pub const ALL: [Shaping; 3] = [Shaping::Off, Shaping::Direct, Shaping::Potential];

    /// The variant a spec keyword names (`shaping = direct|potential|off`).
    pub fn from_keyword(name: &str) -> Option<Shaping> {
        Shaping::ALL.into_iter().find(|s| s.keyword() == name)
    }

    /// The variant named by its keyword or its tag (`potential` or `pbrs`),
    /// as the command line takes it.
    pub fn parse(name: &str) -> Option<Shaping> {
        Shaping::ALL
            .into_iter()
            .find(|s| s.keyword() == name || s.tag() == name)
    }

    /// As the spec writes it: `direct`, `potential`, `off`.
    pub fn keyword(self) -> &'static str {
        match self {
            Shaping::Direct => "direct",
            Shaping::Potential => "potential",
            Shaping::Off => "off",
        }
    }

    /// In folder names: `drs`, `pbrs`, `baseline`.
    pub fn tag(self) -> &'static str {
        match self {
            Shaping::Direct => "drs",
            Shaping::Potential => "pbrs",
            Shaping::Off => "baseline",
        }
    }

    /// In plots and reports: `DRS`, `PBRS`, `baseline`.
    pub fn label(self) -> &'static str {
        match self {
            Shaping::Direct => "DRS",
            Shaping::Potential => "PBRS",
            Shaping::Off => "baseline",
        }
    }
}

/// Where the shaping form of a compiled variant came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShapingOrigin {
    Default,
    Spec,
    Override,
}

/// The form a term takes in a compiled program.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Form {
    /// `w * f(s')` (times `dt` when weights are scaled).
    Reward,
    /// `w * (gamma_s * Phi(s') - Phi(s))`, 0 on a step that ends an episode.
    Potential,
}

impl Form {
    pub fn name(self) -> &'static str {
        match self {
            Form::Reward => "reward",
            Form::Potential => "potential",
        }
    }
}

/// Per-spec settings, with the reference code's choices as defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// The spec's own choice of form for `shape` terms, and where it says so.
    pub shaping: Option<(Shaping, Span)>,
    /// Discount of the potential difference (default 1: the study found 0.99 unstable).
    pub gamma_s: f64,
    /// Multiply reward-form weights by the control time step `dt` (the
    /// reference code does). A potential's dt cancels: `w dt (Phi' - Phi) / dt`.
    pub scale_by_dt: bool,
    /// Clip the total at 0 (terms in `clip_exempt` are added after the clip).
    pub only_positive: bool,
    /// Canonical term names (`sigma` for `σ`).
    pub clip_exempt: Vec<String>,
    /// The gait clock the spec declares (`clock_period`, `clock_start`):
    /// the env's phase runs at it and the policy observes it.
    pub clock: Option<Clock>,
}

/// A gait clock: the phase advances by `dt / period` per control step and
/// wraps at 1; at a reset it starts at 0, or uniformly in [0, 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clock {
    /// Seconds per cycle.
    pub period: f64,
    pub random_start: bool,
}

impl Default for Clock {
    /// One cycle a second from phase 0, as `clock_start` alone declares.
    fn default() -> Self {
        Clock {
            period: 1.0,
            random_start: false,
        }
    }
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            shaping: None,
            gamma_s: 1.0,
            scale_by_dt: true,
            only_positive: false,
            clip_exempt: Vec::new(),
            clock: None,
        }
    }
}

/// Checks against a given schema, ignoring what the `env` line says (test
/// schemas are not registered in `schema::by_name`).
#[cfg(test)]
pub fn check_against(input: &Input, schema: &Schema) -> (Option<CheckedSpec>, Vec<Diagnostic>) {
    items::check_items(input, schema)
}

#[derive(Clone, Debug)]
pub struct LetDef {
    pub name: String,
    pub expr: ExprId,
    /// A `state`: its definition reads its own past (`HKind::Recur`).
    pub state: bool,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TermWeights {
    One(f64),
    PerForm { direct: f64, potential: f64 },
}

#[derive(Clone, Debug)]
pub struct CheckedTerm {
    pub name: String,
    pub kind: TermKind,
    pub weights: TermWeights,
    pub expr: ExprId,
    /// Span of the term's name.
    pub span: Span,
    /// Reads `failed`, `timeout` or `done`.
    pub reads_episode: bool,
    /// The factor on its weight over training, when a `curriculum` gives one.
    pub curriculum: Option<Schedule>,
}

/// A constant a `curriculum` schedules: its `let`'s value times the
/// schedule's factor, which the evaluator reads as `HKind::Param(index)`.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamDef {
    pub name: String,
    /// The number the `let` writes (the value at factor 1).
    pub value: f64,
    pub schedule: Schedule,
}

/// A spec that passed every check.
#[derive(Clone, Debug)]
pub struct CheckedSpec {
    pub schema: Schema,
    /// The robot file the `env` line names by path (`None`: a built-in environment).
    pub robot_file: Option<PathBuf>,
    pub hir: Hir,
    pub lets: Vec<LetDef>,
    pub terms: Vec<CheckedTerm>,
    /// The scheduled constants, by `HKind::Param` index.
    pub params: Vec<ParamDef>,
    pub settings: Settings,
    /// The control time step, when the schema has one.
    pub dt_signal: Option<SignalId>,
    /// The episode-end flag, when the schema has one.
    pub done_signal: Option<SignalId>,
}

/// One term of one variant.
#[derive(Clone, Debug, PartialEq)]
pub struct VariantTerm {
    pub name: String,
    pub form: Form,
    pub weight: f64,
    pub expr: ExprId,
    /// Part of the baseline (not shaping): the study compares variants by these alone.
    pub baseline: bool,
    /// Clipped with the total under `only_positive` (not exempt).
    pub clipped: bool,
    /// The factor on `weight` over training, when a `curriculum` gives one.
    pub curriculum: Option<Schedule>,
}

#[derive(Clone, Debug)]
pub struct Variant {
    pub shaping: Shaping,
    pub origin: ShapingOrigin,
    pub terms: Vec<VariantTerm>,
}

impl CheckedSpec {
    /// How many terms the spec defines (every kind, before variants drop any).
    pub fn n_terms(&self) -> usize {
        self.terms.len()
    }

    /// The names of every term the spec defines, in its order.
    pub fn term_names(&self) -> impl Iterator<Item = &str> + Clone {
        self.terms.iter().map(|t| t.name.as_str())
    }

    /// Whether `name` is a `shape` term: one whose form the variant chooses.
    pub fn is_shape_term(&self, name: &str) -> bool {
        (self.terms.iter()).any(|t| t.name == name && t.kind == TermKind::Shape)
    }

    /// Whether the spec has any `shape` term, so that its variants differ.
    pub fn has_shape_terms(&self) -> bool {
        self.terms.iter().any(|t| t.kind == TermKind::Shape)
    }

    /// The terms of the variant chosen by `shaping` (the command line's
    /// override), else by the spec, else [`Shaping::DEFAULT`]. Terms whose
    /// weight in their form is 0 are left out.
    pub fn variant(&self, shaping: Option<Shaping>) -> Variant {
        let (shaping, origin) = match (shaping, self.settings.shaping) {
            (Some(s), _) => (s, ShapingOrigin::Override),
            (None, Some((s, _))) => (s, ShapingOrigin::Spec),
            (None, None) => (Shaping::DEFAULT, ShapingOrigin::Default),
        };
        let terms = self
            .terms
            .iter()
            .filter_map(|t| {
                let (form, weight, baseline) = match (t.kind, t.weights, shaping) {
                    (TermKind::Reward, TermWeights::One(w), _) => (Form::Reward, w, true),
                    (TermKind::Potential, TermWeights::One(w), _) => (Form::Potential, w, false),
                    (TermKind::Shape, _, Shaping::Off) => return None,
                    (TermKind::Shape, weights, Shaping::Direct) => {
                        (Form::Reward, direct_weight(weights), false)
                    }
                    (TermKind::Shape, weights, Shaping::Potential) => {
                        (Form::Potential, potential_weight(weights), false)
                    }
                    (_, TermWeights::PerForm { .. }, _) => {
                        unreachable!("the checker allows forms on shape terms only")
                    }
                };
                (weight != 0.0).then(|| VariantTerm {
                    name: t.name.clone(),
                    form,
                    weight,
                    expr: t.expr,
                    baseline,
                    curriculum: t.curriculum,
                    clipped: self.settings.only_positive
                        && !self
                            .settings
                            .clip_exempt
                            .contains(&names::canonical(&t.name).into_owned()),
                })
            })
            .collect();
        Variant {
            shaping,
            origin,
            terms,
        }
    }
}

fn direct_weight(w: TermWeights) -> f64 {
    match w {
        TermWeights::One(w) | TermWeights::PerForm { direct: w, .. } => w,
    }
}

fn potential_weight(w: TermWeights) -> f64 {
    match w {
        TermWeights::One(w) | TermWeights::PerForm { potential: w, .. } => w,
    }
}

/// What the checker reads: a spec's items with its includes inlined in order.
pub struct Input<'a> {
    pub items: Vec<&'a Item>,
    /// Items that did not parse (already reported).
    pub broken: Vec<&'a Broken>,
    /// The file being compiled, for diagnostics about the spec as a whole.
    pub root: SourceId,
    /// Where the robot file an `env` line names by its path is (resolved
    /// against the file the line is in).
    pub locate: &'a dyn Fn(&ast::EnvName) -> PathBuf,
    /// Reads the robot file at a located path: its schema, or why not.
    pub robots: &'a dyn Fn(&Path) -> Result<Schema, String>,
}

/// Input's `robots` where no robot file can be read (tests, built-in environments only).
pub fn no_robot_files(path: &Path) -> Result<Schema, String> {
    Err(format!(
        "`{}`: this compilation reads no robot files",
        path.display()
    ))
}

/// Checks a spec against the schema its `env` line names.
pub fn check(input: &Input) -> (Option<CheckedSpec>, Vec<Diagnostic>) {
    match items::resolve_env(input) {
        Ok((schema, robot_file)) => {
            let (spec, diagnostics) = items::check_items(input, &schema);
            let spec = spec.map(|spec| CheckedSpec { robot_file, ..spec });
            (spec, diagnostics)
        }
        Err(diagnostics) => (None, diagnostics),
    }
}
