//! The settings' validator family: every setting of pbrsc (the env's, the
//! physics', PPO's, a run's) is checked here, in the type it is used in, and
//! a wrong one is said in one wording: ``invalid setting `KEY`: PROBLEM``.
//!
//! Settings are read as TOML numbers (f64) and many are used as f32: a check
//! converts first and judges the converted value, so `1e300` (infinite as
//! f32) and `1e-320` (0 as f32) are refused where the f32 would be wrong,
//! not passed as a "finite positive" f64. Each check returns the value in
//! its used type, so the caller keeps what was checked.

use std::fmt;

/// A setting whose value is not one pbrsc takes: which key, and why.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("invalid setting `{key}`: {problem}")]
pub struct SettingError {
    /// The dotted key, as a config file or `--set` names it (`ppo.gamma`).
    pub key: String,
    /// Boxed: every error type that carries a setting stays small.
    pub problem: Box<Problem>,
}

/// What is wrong with a setting's value.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Problem {
    /// A number outside the values the setting takes.
    #[error("must be {allowed}, found {found}")]
    OutOfRange { allowed: String, found: String },
    /// A number that is not representable in the type it is used in.
    #[error("{found} does not fit in {ty}: must be {allowed}")]
    Unrepresentable {
        found: String,
        ty: &'static str,
        allowed: String,
    },
    /// A list of the wrong length or with a bad entry.
    #[error("{0}")]
    List(String),
    /// A rule between this setting and another one, in words.
    #[error("{0}")]
    Rule(String),
    /// A key that pbrsc no longer reads, and what replaced it.
    #[error("was renamed: {0}")]
    Renamed(String),
}

impl SettingError {
    pub fn new(key: impl Into<String>, problem: Problem) -> Self {
        SettingError {
            key: key.into(),
            problem: Box::new(problem),
        }
    }

    /// A rule the value breaks, said in words.
    pub fn rule(key: impl Into<String>, words: impl Into<String>) -> Self {
        SettingError::new(key, Problem::Rule(words.into()))
    }

    /// The same error for the setting as a wider configuration names it
    /// (`gamma` of the PPO section is `ppo.gamma` of a run).
    pub fn within(self, section: &str) -> Self {
        SettingError {
            key: format!("{section}.{}", self.key),
            problem: self.problem,
        }
    }
}

/// The values a number takes: an interval, each end open or closed or absent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    pub low: Bound,
    pub high: Bound,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bound {
    Unbounded,
    Closed(f64),
    Open(f64),
}

impl Interval {
    /// Every finite number.
    pub const FINITE: Interval = Interval {
        low: Bound::Unbounded,
        high: Bound::Unbounded,
    };
    /// `> 0`.
    pub const POSITIVE: Interval = Interval {
        low: Bound::Open(0.0),
        high: Bound::Unbounded,
    };
    /// `>= 0`.
    pub const NON_NEGATIVE: Interval = Interval {
        low: Bound::Closed(0.0),
        high: Bound::Unbounded,
    };
    /// `[0, 1]`.
    pub const UNIT: Interval = Interval::closed(0.0, 1.0);

    /// `[low, high]`.
    pub const fn closed(low: f64, high: f64) -> Interval {
        Interval {
            low: Bound::Closed(low),
            high: Bound::Closed(high),
        }
    }

    /// `(low, high]`.
    pub const fn left_open(low: f64, high: f64) -> Interval {
        Interval {
            low: Bound::Open(low),
            high: Bound::Closed(high),
        }
    }

    fn contains(&self, v: f64) -> bool {
        let above = match self.low {
            Bound::Unbounded => true,
            Bound::Closed(l) => v >= l,
            Bound::Open(l) => v > l,
        };
        let below = match self.high {
            Bound::Unbounded => true,
            Bound::Closed(h) => v <= h,
            Bound::Open(h) => v < h,
        };
        v.is_finite() && above && below
    }
}

impl fmt::Display for Interval {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.low, self.high) {
            (Bound::Unbounded, Bound::Unbounded) => write!(f, "a finite number"),
            (Bound::Open(l), Bound::Unbounded) => write!(f, "a finite number > {}", number(l)),
            (Bound::Closed(l), Bound::Unbounded) => write!(f, "a finite number >= {}", number(l)),
            (Bound::Unbounded, Bound::Open(h)) => write!(f, "a finite number < {}", number(h)),
            (Bound::Unbounded, Bound::Closed(h)) => write!(f, "a finite number <= {}", number(h)),
            (low, high) => {
                let n = number;
                let (open, l) = match low {
                    Bound::Open(l) => ('(', l),
                    Bound::Closed(l) => ('[', l),
                    Bound::Unbounded => unreachable!("matched above"),
                };
                let (close, h) = match high {
                    Bound::Open(h) => (')', h),
                    Bound::Closed(h) => (']', h),
                    Bound::Unbounded => unreachable!("matched above"),
                };
                write!(f, "in {open}{}, {}{close}", n(l), n(h))
            }
        }
    }
}

/// `value`, used as an f64, if it lies in `allowed` and is not subnormal
/// (a subnormal setting is a 0 that lost its precision, never meant).
pub fn f64_in(key: &str, value: f64, allowed: Interval) -> Result<f64, SettingError> {
    if value.is_subnormal() {
        return Err(unrepresentable(key, value, "f64", allowed));
    }
    if allowed.contains(value) {
        Ok(value)
    } else {
        Err(out_of_range(key, allowed, value))
    }
}

/// `value` as the f32 it is used as, if that f32 lies in `allowed`: a value
/// too large for f32, or one that rounds to 0 where 0 is not allowed, is refused.
pub fn f32_in(key: &str, value: f64, allowed: Interval) -> Result<f32, SettingError> {
    let used = value as f32;
    let lost = used.is_subnormal() || (used == 0.0 && value != 0.0);
    if (!used.is_finite() && value.is_finite()) || lost {
        return Err(unrepresentable(key, value, "f32", allowed));
    }
    if allowed.contains(f64::from(used)) {
        Ok(used)
    } else if allowed.contains(value) {
        Err(SettingError::new(
            key,
            Problem::Unrepresentable {
                found: number(value),
                ty: "f32",
                allowed: allowed.to_string(),
            },
        ))
    } else {
        Err(out_of_range(key, allowed, value))
    }
}

/// A range `[low, high]` of f32 values, each end in `allowed` and `low <= high`.
pub fn f32_range(key: &str, value: [f64; 2], allowed: Interval) -> Result<[f32; 2], SettingError> {
    let [low, high] = value;
    let pair = [f32_in(key, low, allowed), f32_in(key, high, allowed)];
    match pair {
        [Ok(l), Ok(h)] if l <= h => Ok([l, h]),
        [Ok(_), Ok(_)] => Err(SettingError::new(
            key,
            Problem::OutOfRange {
                allowed: "a range [low, high] with low <= high".into(),
                found: format!("[{}, {}]", number(low), number(high)),
            },
        )),
        [Err(e), _] | [_, Err(e)] => Err(e),
    }
}

/// Every number of the TOML `table` (keys dotted below `prefix`), checked
/// before the table is read into settings, where an f32 field would take
/// `1e-320` as 0 and `1e39` as infinity unseen: a nonzero number must be
/// an f32 of normal size (|v| at least f32's smallest normal, 1.2e-38; at
/// most its largest, 3.4e38). A setting used as f64 is no wider in practice.
pub fn table_numbers(prefix: &str, table: &toml::Table) -> Result<(), SettingError> {
    for (name, value) in table {
        let key = if prefix.is_empty() {
            name.clone()
        } else {
            format!("{prefix}.{name}")
        };
        value_numbers(&key, value)?;
    }
    Ok(())
}

fn value_numbers(key: &str, value: &toml::Value) -> Result<(), SettingError> {
    match value {
        toml::Value::Float(v) => f32_in(key, *v, Interval::FINITE).map(drop),
        toml::Value::Array(items) => items.iter().try_for_each(|v| value_numbers(key, v)),
        toml::Value::Table(inner) => table_numbers(key, inner),
        _ => Ok(()),
    }
}

/// A whole number in `low..=high`.
pub fn count(key: &str, value: usize, low: usize, high: usize) -> Result<usize, SettingError> {
    if (low..=high).contains(&value) {
        Ok(value)
    } else {
        Err(SettingError::new(
            key,
            Problem::OutOfRange {
                allowed: format!("in {low}..={high}"),
                found: value.to_string(),
            },
        ))
    }
}

/// `Ok` if `ok`, else the rule said in `words`.
pub fn rule(ok: bool, key: &str, words: impl Into<String>) -> Result<(), SettingError> {
    if ok {
        Ok(())
    } else {
        Err(SettingError::rule(key, words))
    }
}

fn unrepresentable(key: &str, value: f64, ty: &'static str, allowed: Interval) -> SettingError {
    SettingError::new(
        key,
        Problem::Unrepresentable {
            found: number(value),
            ty,
            allowed: allowed.to_string(),
        },
    )
}

fn out_of_range(key: &str, allowed: Interval, value: f64) -> SettingError {
    SettingError::new(
        key,
        Problem::OutOfRange {
            allowed: allowed.to_string(),
            found: number(value),
        },
    )
}

/// A number as a person writes it: `0`, `-0.2`, `1e300`, `NaN`.
pub fn number(value: f64) -> String {
    if value.fract() == 0.0 && value.abs() < 1e16 {
        format!("{value}")
    } else {
        format!("{value:?}")
    }
}

/// The line (1-based) of `key`, dotted (`control.kp`, `control.default_pose.FL.hip`),
/// in the TOML `text`: where a setting that breaks a rule is written. A key's
/// parts may hold dots themselves (quoted keys): the longest part that is a
/// key of the table is taken at each level.
pub fn line_of(text: &str, key: &str) -> Option<usize> {
    let document = toml::de::DeTable::parse(text).ok()?;
    let mut table = document.get_ref();
    let mut rest = key;
    loop {
        let (found, value) = table
            .iter()
            .filter(|(k, _)| {
                let k = k.get_ref().as_ref();
                rest == k || rest.starts_with(&format!("{k}."))
            })
            .max_by_key(|(k, _)| k.get_ref().len())?;
        let name = found.get_ref().as_ref();
        rest = rest[name.len()..].trim_start_matches('.');
        match value.get_ref() {
            toml::de::DeValue::Table(inner) if !rest.is_empty() => table = inner,
            _ => {
                let at = if rest.is_empty() {
                    found.span().start
                } else {
                    value.span().start
                };
                return Some(text[..at].matches('\n').count() + 1);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_value_is_judged_in_the_type_it_is_used_in() {
        assert_eq!(f32_in("k", 0.5, Interval::POSITIVE), Ok(0.5));
        let overflow = f32_in("k", 1e300, Interval::POSITIVE).unwrap_err();
        assert_eq!(
            overflow.to_string(),
            "invalid setting `k`: 1e300 does not fit in f32: must be a finite number > 0"
        );
        let underflow = f32_in("g", 1e-320, Interval::left_open(0.0, 1.0)).unwrap_err();
        assert!(matches!(
            *underflow.problem,
            Problem::Unrepresentable { .. }
        ));
        assert_eq!(
            f64_in("g", 1e-300, Interval::left_open(0.0, 1.0)),
            Ok(1e-300)
        );
        // Subnormal: a 0 that lost its precision, in either type.
        assert!(f64_in("g", 1e-320, Interval::left_open(0.0, 1.0)).is_err());
        assert!(f32_in("g", 1e-40, Interval::FINITE).is_err());
        assert_eq!(f32_in("g", 0.0, Interval::FINITE), Ok(0.0));
    }

    #[test]
    fn every_problem_names_the_key_and_what_is_allowed() {
        let cases = [
            (
                f64_in("a", -0.2, Interval::POSITIVE),
                "must be a finite number > 0, found -0.2",
            ),
            (
                f64_in("a", f64::NAN, Interval::NON_NEGATIVE),
                "must be a finite number >= 0, found NaN",
            ),
            (
                f64_in("a", 1.5, Interval::UNIT),
                "must be in [0, 1], found 1.5",
            ),
            (
                f64_in("a", 0.0, Interval::left_open(0.0, 0.05)),
                "must be in (0, 0.05], found 0",
            ),
        ];
        for (result, want) in cases {
            assert_eq!(
                result.unwrap_err().to_string(),
                format!("invalid setting `a`: {want}")
            );
        }
        assert_eq!(
            count("n", 0, 1, 8).unwrap_err().to_string(),
            "invalid setting `n`: must be in 1..=8, found 0"
        );
        assert_eq!(
            f32_range("vx", [1.0, 0.0], Interval::FINITE)
                .unwrap_err()
                .to_string(),
            "invalid setting `vx`: must be a range [low, high] with low <= high, found [1, 0]"
        );
        assert_eq!(
            SettingError::rule("gamma", "x").within("ppo").to_string(),
            "invalid setting `ppo.gamma`: x"
        );
    }

    #[test]
    fn a_table_s_numbers_are_checked_before_f32_fields_take_them() {
        let table: toml::Table = "[ppo]\ngamma = 1e-320\n".parse().unwrap();
        let err = table_numbers("", &table).unwrap_err().to_string();
        assert!(
            err.starts_with("invalid setting `ppo.gamma`: 1e-320 does not fit in f32"),
            "{err}"
        );
        let table: toml::Table = "a = [0.0, 1e39]\nb = 0.5\n".parse().unwrap();
        assert!(
            table_numbers("env", &table)
                .unwrap_err()
                .to_string()
                .contains("`env.a`")
        );
        let fine: toml::Table = "a = [0.0, -2.5]\nb = { c = 1e-3 }\n".parse().unwrap();
        assert!(table_numbers("", &fine).is_ok());
    }

    #[test]
    fn a_key_is_found_on_its_line() {
        let text = "[control]\nkp = 3\n\n[control.default_pose]\n\"FL.hip\" = 0.1\nknee = 2\n\n[robot]\nfeet = [\"a\"]\n";
        assert_eq!(line_of(text, "control.kp"), Some(2));
        assert_eq!(line_of(text, "control.default_pose.FL.hip"), Some(5));
        assert_eq!(line_of(text, "control.default_pose.knee"), Some(6));
        assert_eq!(line_of(text, "robot.feet"), Some(9));
        assert_eq!(line_of(text, "robot.urdf"), None);
        assert_eq!(line_of("kp = = 1", "kp"), None);
    }
}
