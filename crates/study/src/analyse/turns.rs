//! The fast-turn finding (the study's Fig. 5 reading): the baseline's
//! policies fall in fast turns, the shaped ones less. The seed is the unit
//! (the statistical plan): each run's share of robots that fell in its
//! fast-turn probes, compared by one-sided Welch t tests of the baseline
//! against DRS and against PBRS, Holm-corrected. The pooled counts are
//! shown beside them.

use crate::analyse::data::{LimitProbe, RunData};
use crate::analyse::groups::{Group, by_variant};
use crate::analyse::inference::{holm, welch_greater};
use crate::analyse::stats::SIGNIFICANCE;
use crate::analyse::verdict::{Finding, Verdict};
use pbrsc_lang::check::Shaping;

/// Robots that fell at least once in the two fast-turn probes, and robots
/// played there.
pub(crate) type TurnFalls = (u64, u64);

/// The [`TurnFalls`] of some runs (a probe counts falls, and a fallen robot goes on).
fn turn_falls<'a>(runs: impl IntoIterator<Item = &'a RunData>) -> Option<TurnFalls> {
    let probes = runs.into_iter().flat_map(|r| r.limits.iter());
    let turns: Vec<_> = probes.filter(|l| l.name.starts_with("fast turn")).collect();
    let robots = |l: &&LimitProbe| l.summary.n_envs as u64;
    let fell = |l: &&LimitProbe| (l.summary.fall_rate * l.summary.n_envs as f64).round() as u64;
    let played = turns.iter().map(robots).sum();
    (played > 0).then(|| (turns.iter().map(fell).sum(), played))
}

/// Each run's share of robots that fell in its fast-turn probes.
fn seed_rates(group: &Group) -> Vec<f64> {
    (group.runs.iter())
        .filter_map(|&r| turn_falls([r]).map(|(fell, n)| fell as f64 / n as f64))
        .collect()
}

/// Reproduced when the baseline's runs fall more often than each shaped
/// variant's by the plan's tests (p below [`SIGNIFICANCE`] after Holm);
/// the direction alone is "same direction, not established".
pub(crate) fn turns_finding(groups: &[Group]) -> Finding<Vec<(Shaping, Option<TurnFalls>)>> {
    let variants = by_variant(groups);
    let falls: Vec<(Shaping, Option<TurnFalls>)> = variants
        .iter()
        .map(|(v, g)| (*v, turn_falls(g.runs.iter().copied())))
        .collect();
    let rates = |s: Shaping| {
        let group = variants.iter().find(|(v, _)| *v == s).map(|(_, g)| *g)?;
        Some(seed_rates(group)).filter(|r| !r.is_empty())
    };
    let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
    let verdict = match (
        rates(Shaping::Off),
        rates(Shaping::Direct),
        rates(Shaping::Potential),
    ) {
        (Some(b), Some(d), Some(p)) if mean(&b) > mean(&d) && mean(&b) > mean(&p) => {
            // No spread in either sample leaves t undefined: no evidence.
            let test = |s: &[f64]| welch_greater(&b, s).map_or(1.0, |t| t.p);
            let q = holm(&[test(&d), test(&p)]);
            let tests = format!(
                "per seed, one-sided Welch t against DRS p = {:.3}, PBRS p = {:.3} (Holm)",
                q[0], q[1]
            );
            if q.iter().all(|&q| q < SIGNIFICANCE) {
                Verdict::Reproduced(format!("the baseline falls most in fast turns ({tests})"))
            } else {
                Verdict::SameDirection(format!("the baseline falls most ({tests})"))
            }
        }
        (Some(_), Some(_), Some(_)) => {
            Verdict::NotReproduced("the baseline does not fall most in fast turns".into())
        }
        _ => Verdict::NotComparable("needs all three variants".into()),
    };
    Finding {
        measured: falls,
        verdict,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analyse::fixtures::{turning, variant_groups};

    fn finding(falls: [(u64, u64); 3]) -> Finding<Vec<(Shaping, Option<TurnFalls>)>> {
        turns_finding(&variant_groups(&turning(falls)))
    }

    #[test]
    fn the_seed_is_the_unit_of_the_fast_turn_test() {
        // Every seed of a variant falls alike in the fixture: the baseline
        // falls most, but two seeds with no spread are no evidence.
        let f = finding([(6, 4), (1, 0), (0, 0)]);
        assert_eq!(f.measured[0], (Shaping::Off, Some((20, 64))));
        assert!(
            matches!(&f.verdict, Verdict::SameDirection(why) if why.contains("per seed")),
            "{f:?}"
        );
        // Seeds that differ: three a variant, the baseline's far above.
        let mut runs = turning([(6, 4), (1, 0), (0, 0)]);
        runs.extend(turning([(7, 5), (0, 1), (1, 0)]).into_iter().map(|mut r| {
            r.seed += 2;
            r.name = format!("{}-seed{}", r.group, r.seed);
            r
        }));
        let f = turns_finding(&variant_groups(&runs));
        assert!(matches!(&f.verdict, Verdict::Reproduced(_)), "{f:?}");
        let f = finding([(0, 0), (1, 0), (0, 0)]);
        assert!(
            matches!(&f.verdict, Verdict::NotReproduced(why) if why.contains("does not fall most")),
            "{f:?}"
        );
    }
}
