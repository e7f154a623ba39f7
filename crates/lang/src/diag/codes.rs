//! The table of diagnostic codes: every error and warning pbrsc can report.
//!
//! Codes are stable: tests, docs and users refer to them. A new diagnostic gets
//! the next free number; a retired one keeps its number unused. ARCHITECTURE.md
//! carries the same table. Each code's `pbrsc explain` page is the markdown file
//! `docs/codes/<id>.md`, compiled in here, so a code without a page does not build.

use super::Severity;

macro_rules! codes {
    ($($variant:ident $id:literal $severity:ident $summary:literal,)*) => {
        /// A diagnostic's stable code.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum Code { $($variant,)* }

        impl Code {
            /// Every code, in table order.
            pub const ALL: &'static [Code] = &[$(Code::$variant,)*];

            /// `E0006`, `W0001`, ...
            pub fn id(self) -> &'static str {
                match self { $(Code::$variant => $id,)* }
            }

            pub fn severity(self) -> Severity {
                match self { $(Code::$variant => Severity::$severity,)* }
            }

            /// What the code means, in a few words.
            pub fn summary(self) -> &'static str {
                match self { $(Code::$variant => $summary,)* }
            }

            /// The code's page, as `pbrsc explain` prints it: what it means, a
            /// spec that triggers it and the same spec fixed (markdown).
            pub fn explanation(self) -> &'static str {
                match self {
                    $(Code::$variant => include_str!(concat!("../../../../docs/codes/", $id, ".md")),)*
                }
            }
        }
    };
}

#[rustfmt::skip]
codes! {
    Syntax              "E0001" Error   "the text is not valid `.reward` syntax",
    InvalidNumber       "E0002" Error   "a number literal is too large to be finite",
    UnknownEnv          "E0003" Error   "the `env` line names no known environment",
    MissingEnv          "E0004" Error   "the spec has no `env` line",
    ConflictingEnv      "E0005" Error   "two `env` lines name different environments",
    UnknownName         "E0006" Error   "a name is neither a signal, a constant nor a `let`",
    UnknownFunction     "E0007" Error   "a call names no built-in function",
    WrongArity          "E0008" Error   "a function is called with the wrong number of arguments",
    ShapeMismatch       "E0009" Error   "operands have incompatible shapes",
    NotScalar           "E0010" Error   "a term's expression is a vector, not a scalar",
    UnknownComponent    "E0011" Error   "a `.component` that the vector does not have",
    BadIndex            "E0012" Error   "an index out of range, or a joint the robot does not have",
    NotAVector          "E0013" Error   "a component or index of a scalar",
    BadPrev             "E0014" Error   "a `prev` lag that is not a whole number from 1 to the limit",
    DuplicateTerm       "E0015" Error   "two terms have the same name",
    DuplicateDefinition "E0016" Error   "a name is defined twice, or shadows a signal or constant",
    BadWeight           "E0017" Error   "a weight that is not a finite constant",
    PotentialReads      "E0018" Error   "a potential reads the action or the episode flags",
    UnknownSetting      "E0019" Error   "a setting pbrsc does not have",
    BadSettingValue     "E0020" Error   "a setting's value is not one it accepts",
    DuplicateSetting    "E0021" Error   "a setting is given twice",
    BadWeightForms      "E0022" Error   "per-form weights that are unknown, repeated, missing or misplaced",
    UnreadableFile      "E0023" Error   "a spec or included file cannot be read",
    IncludeCycle        "E0024" Error   "files include each other in a cycle",
    NoTerms             "E0025" Error   "the spec defines no terms",
    NonFiniteConstant   "E0026" Error   "a constant expression evaluates to infinity or NaN",
    UnknownTerm         "E0027" Error   "a setting names a term the spec does not have",
    TooDeep             "E0028" Error   "brackets or expressions nested deeper than the limit",
    MissingSignal       "E0029" Error   "the environment lacks a signal the spec's settings need",
    UnitMismatch        "E0030" Error   "quantities of different units are added, compared or chosen between",
    LabelMismatch       "E0031" Error   "joint- or body-labelled vectors whose parts do not line up",
    SelfReference       "E0032" Error   "a `let` or `state` reads its own current value",
    LetParameters       "E0033" Error   "a `let` with parameters (functions are `fn`)",
    BadFunction         "E0034" Error   "a user function defined twice, with a repeated parameter, or recursive",
    StateShape          "E0035" Error   "a `state` whose shape depends on itself",
    BadRobotFile        "E0036" Error   "the robot file an `env` line names cannot be used",
    InlineLimit         "E0040" Error   "user functions that inline to more than the limit",
    ReservedTermName    "E0041" Error   "a term named after a column pbrsc writes beside the terms",
    ReduceOverRows      "E0042" Error   "a reduction over the rows of several bodies at once",
    BadCurriculum       "E0043" Error   "a curriculum that names no term or is not a schedule",
    ZeroWeight          "W0001" Warning "a weight of 0: the term is left out",
    NeverNonZero        "W0002" Warning "a term that can never be non-zero",
    UnusedLet           "W0003" Warning "a `let` that nothing uses",
    ClippedEpisodeTerm  "W0004" Warning "an episode-end term is clipped with the total",
    DivisionByZero      "W0005" Warning "a division by a constant zero",
    SettingNoEffect     "W0006" Warning "a setting that has no effect on this spec",
    UnitArgument        "W0007" Warning "a function's argument has a unit it does not take (`exp` of metres)",
    UnusedFunction      "W0008" Warning "a user function that nothing calls",
    ElseTakesIn         "W0009" Warning "an `else` branch continued by an operator on the next line",
    ClippedPotential    "W0010" Warning "a potential is clipped with the total",
    ReduceScalar        "W0011" Warning "a reduction (`sum`, `norm`, ...) of a single scalar",
}

impl Code {
    /// The code written `id` (`E0006`, in any case), if there is one.
    pub fn from_id(id: &str) -> Option<Code> {
        Code::ALL
            .iter()
            .copied()
            .find(|c| c.id().eq_ignore_ascii_case(id))
    }

    /// The last line of every diagnostic's help: where to read more.
    pub fn explain_hint(self) -> String {
        format!("for more, run `pbrsc explain {}`", self.id())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_are_unique_and_match_their_severity() {
        let mut ids: Vec<_> = Code::ALL.iter().map(|c| c.id()).collect();
        ids.sort();
        ids.dedup();
        assert_eq!(ids.len(), Code::ALL.len());
        for code in Code::ALL {
            let letter = match code.severity() {
                Severity::Error => 'E',
                Severity::Warning => 'W',
            };
            assert!(code.id().starts_with(letter), "{}", code.id());
        }
    }

    #[test]
    fn ids_read_back_to_their_code_and_pages_open_with_their_id() {
        for &code in Code::ALL {
            assert_eq!(Code::from_id(code.id()), Some(code));
            assert_eq!(Code::from_id(&code.id().to_lowercase()), Some(code));
            let title = code.explanation().lines().next().unwrap_or_default();
            assert!(title.starts_with(&format!("# {}: ", code.id())), "{title}");
        }
        assert_eq!(Code::from_id("E9999"), None);
        assert_eq!(Code::from_id(""), None);
    }
}
