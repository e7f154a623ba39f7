//! How the report writes a number, a spread, a count and a verdict.

use crate::analyse::stats::Spread;
use crate::analyse::verdict::Verdict;

/// A number for a report table: fixed decimals, `-` when missing.
pub fn fixed(value: Option<f64>, decimals: usize) -> String {
    match value {
        Some(v) if v.is_finite() => {
            let text = format!("{v:.decimals$}");
            // `-0.000` reads as a sign where there is none.
            if text
                .trim_start_matches('-')
                .chars()
                .all(|c| c == '0' || c == '.')
            {
                text.trim_start_matches('-').to_string()
            } else {
                text
            }
        }
        _ => "-".to_string(),
    }
}

/// `0.612 ± 0.010` (mean ± std over seeds), `0.612` for one seed, `-` for none.
pub(crate) fn mean_std(spread: Option<Spread>, decimals: usize) -> String {
    match spread {
        None => "-".into(),
        Some(s) => match s.std() {
            Some(std) => format!(
                "{} ± {}",
                fixed(Some(s.mean), decimals),
                fixed(Some(std), decimals)
            ),
            None => fixed(Some(s.mean), decimals),
        },
    }
}

/// `n` and the noun, plural unless `n` is one: "1 seed", "3 seeds".
pub(crate) fn counted(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

/// A verdict as its table cell.
pub(crate) fn verdict_cell(verdict: &Verdict) -> String {
    match verdict {
        Verdict::Reproduced(why) => format!("**reproduced**: {why}"),
        Verdict::NotReproduced(why) => format!("**not reproduced**: {why}"),
        Verdict::SameDirection(why) => format!("**same direction, not established**: {why}"),
        Verdict::LargerThanPaper(why) => {
            format!("**same direction, larger than the paper says**: {why}")
        }
        Verdict::NotComparable(why) => format!("**not comparable at this scale**: {why}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixed_numbers_have_no_negative_zero() {
        assert_eq!(fixed(Some(-0.0001), 3), "0.000");
        assert_eq!(fixed(Some(-1.23456), 3), "-1.235");
        assert_eq!(fixed(None, 3), "-");
        assert_eq!(fixed(Some(f64::NAN), 2), "-");
    }
}
