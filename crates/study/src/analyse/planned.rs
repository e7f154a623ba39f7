//! The statistical plan's tests (docs/study/plan.md) of the findings the
//! runs' returns decide: a slightly higher final baseline return, a lower
//! variance of it over seeds, and marginally faster convergence. Each is
//! numbers (per-variant figures, the test over the three variants, the two
//! pairs the claim is about, Holm-corrected, the size, the power at the
//! seeds run) and a verdict by the plan's rules, computed from the runs.

use crate::analyse::groups::{Group, by_variant};
use crate::analyse::inference::{
    Tested, f_power, holm, t_power, variance_smaller, welch_anova, welch_greater,
};
use crate::analyse::stats::{SIGNIFICANCE, Spread, brown_forsythe, smoothed};
use crate::analyse::verdict::Verdict;
use pbrsc_lang::check::Shaping;

/// "Slightly higher": a return below this share of DRS's mean above it.
pub(crate) const SLIGHT: f64 = 0.05;
/// "Marginally faster": fewer iterations, by less than this share of DRS's mean.
pub(crate) const MARGINAL: f64 = 0.20;
/// A run has converged, for its speed, once its smoothed baseline return
/// first reaches this share of its final value.
pub(crate) const CONVERGED_SHARE: f64 = 0.9;
/// The paper's variance ratio, DRS over PBRS (1.905 / 0.946).
pub(crate) const PAPER_VARIANCE_RATIO: f64 = 1.905 / 0.946;

/// One of the claim's pairs: PBRS against another variant.
#[derive(Debug)]
pub(crate) struct Pair {
    pub other: Shaping,
    /// The one-sided test in the paper's direction.
    pub test: Option<Tested>,
    /// Its p value after Holm's correction over the finding's pairs.
    pub adjusted: Option<f64>,
}

/// A finding tested as the plan says.
#[derive(Debug)]
pub(crate) struct PlannedTest {
    pub finding: &'static str,
    /// Each variant's per-seed values summarised (mean, variance, n).
    pub per_variant: Vec<(Shaping, Option<Spread>)>,
    /// The test over the three variants (Welch's ANOVA, or Brown-Forsythe).
    pub omnibus: Option<Tested>,
    pub pairs: Vec<Pair>,
    /// PBRS's difference from DRS as a share of DRS's mean (means only).
    pub size: Option<f64>,
    /// Each test's power at the seeds run, by the effect it is for.
    pub power: Vec<(String, Option<f64>)>,
    pub verdict: Verdict,
}

/// What a finding compares, and in which direction the paper has it.
#[derive(Clone, Copy, PartialEq)]
enum Claim {
    /// PBRS's mean above the others'.
    Higher,
    /// PBRS's mean below the others' (iterations to converge).
    Fewer,
    /// PBRS's variance below the others'.
    LessVariable,
}

/// The three planned tests, in the report's order.
pub(crate) fn planned_tests(groups: &[Group], smooth: usize) -> Vec<PlannedTest> {
    let values = |f: &dyn Fn(&Group) -> Vec<f64>| -> Vec<(Shaping, Vec<f64>)> {
        by_variant(groups)
            .into_iter()
            .map(|(v, g)| (v, f(g)))
            .collect()
    };
    let finals = values(&|g| g.runs.iter().filter_map(|r| r.final_baseline).collect());
    let speeds = values(&|g| {
        (g.runs.iter())
            .filter_map(|r| converged_iteration(r, smooth))
            .collect()
    });
    vec![
        test(
            "a slightly higher final baseline return",
            Claim::Higher,
            &finals,
        ),
        test(
            "a lower variance of it over seeds",
            Claim::LessVariable,
            &finals,
        ),
        test("marginally faster convergence", Claim::Fewer, &speeds),
    ]
}

/// The first iteration at which a run's smoothed baseline return reaches
/// `CONVERGED_SHARE` of its final value (`None` for a final at or below 0).
pub(crate) fn converged_iteration(
    run: &crate::analyse::data::RunData,
    smooth: usize,
) -> Option<f64> {
    let last = run.final_baseline.filter(|f| *f > 0.0)?;
    let curve = smoothed(&run.rows, smooth, |r| r.baseline_return);
    (curve.iter())
        .find(|(_, y)| y.is_finite() && *y >= CONVERGED_SHARE * last)
        .map(|&(x, _)| x)
}

fn test(finding: &'static str, claim: Claim, values: &[(Shaping, Vec<f64>)]) -> PlannedTest {
    let of = |v: Shaping| {
        values
            .iter()
            .find(|(s, _)| *s == v)
            .map(|(_, x)| x.as_slice())
    };
    let per_variant = values.iter().map(|(v, x)| (*v, Spread::of(x))).collect();
    let mut planned = PlannedTest {
        finding,
        per_variant,
        omnibus: None,
        pairs: Vec::new(),
        size: None,
        power: Vec::new(),
        verdict: Verdict::NotComparable("needs the three variants".into()),
    };
    let (Some(pbrs), Some(drs), Some(base)) = (
        of(Shaping::Potential),
        of(Shaping::Direct),
        of(Shaping::Off),
    ) else {
        return planned;
    };
    let samples = [pbrs.to_vec(), drs.to_vec(), base.to_vec()];
    planned.omnibus = match claim {
        Claim::LessVariable => brown_forsythe(&samples).map(|t| Tested {
            statistic: t.statistic,
            df: (t.df.0 as f64, t.df.1 as f64),
            p: t.p,
        }),
        _ => welch_anova(&samples),
    };
    planned.pairs = pairs(claim, pbrs, [drs, base]);
    let mean = |x: &[f64]| Spread::of(x).map(|s| s.mean);
    planned.size = match (claim, mean(pbrs), mean(drs)) {
        (Claim::LessVariable, ..) => None,
        (_, Some(p), Some(d)) if d != 0.0 => Some((p - d) / d.abs()),
        _ => None,
    };
    planned.power = power(claim, pbrs.len(), drs.len());
    planned.verdict = verdict(claim, &planned, [pbrs, drs, base]);
    planned
}

/// PBRS against DRS and against the baseline: each one-sided test in the
/// paper's direction, and its p after Holm's correction over the two.
fn pairs(claim: Claim, pbrs: &[f64], [drs, base]: [&[f64]; 2]) -> Vec<Pair> {
    let one_sided = |other: &[f64]| match claim {
        Claim::Higher => welch_greater(pbrs, other),
        Claim::Fewer => welch_greater(other, pbrs),
        Claim::LessVariable => variance_smaller(pbrs, other),
    };
    let tests = [one_sided(drs), one_sided(base)];
    let adjusted = (tests.iter().all(Option::is_some)).then(|| {
        holm(
            &tests
                .iter()
                .map(|t| t.map_or(1.0, |t| t.p))
                .collect::<Vec<_>>(),
        )
    });
    [Shaping::Direct, Shaping::Off]
        .into_iter()
        .zip(tests)
        .enumerate()
        .map(|(i, (other, test))| Pair {
            other,
            test,
            adjusted: adjusted.as_ref().map(|a| a[i]),
        })
        .collect()
}

/// The power of the pair tests at these seeds, for the effects the plan names.
fn power(claim: Claim, n_pbrs: usize, n_drs: usize) -> Vec<(String, Option<f64>)> {
    let a = SIGNIFICANCE;
    match claim {
        Claim::LessVariable => vec![(
            format!("variance ratio {PAPER_VARIANCE_RATIO:.2} (the paper's)"),
            f_power(n_pbrs, n_drs, PAPER_VARIANCE_RATIO, a),
        )],
        _ => [1.0, 2.0]
            .into_iter()
            .map(|d| (format!("{d} sd"), t_power(n_pbrs, n_drs, d, a)))
            .collect(),
    }
}

/// The plan's verdict from the direction, the tests and the size.
fn verdict(claim: Claim, t: &PlannedTest, [pbrs, drs, base]: [&[f64]; 3]) -> Verdict {
    let figure = |x: &[f64]| {
        Spread::of(x).and_then(|s| match claim {
            Claim::LessVariable => s.variance,
            _ => Some(s.mean),
        })
    };
    let (Some(p), Some(d), Some(b)) = (figure(pbrs), figure(drs), figure(base)) else {
        return Verdict::NotComparable("a variant has too few finite values".into());
    };
    if t.pairs.iter().any(|pair| pair.adjusted.is_none()) || t.omnibus.is_none() {
        return Verdict::NotComparable(
            "a test cannot be computed (two seeds or more with spread needed)".into(),
        );
    }
    let direction = match claim {
        Claim::Higher => p > d && p > b,
        Claim::Fewer | Claim::LessVariable => p < d && p < b,
    };
    let significant = t.omnibus.is_some_and(|o| o.p < SIGNIFICANCE)
        && t.pairs
            .iter()
            .all(|pair| pair.adjusted.is_some_and(|q| q < SIGNIFICANCE));
    // A pair significant the other way (its one-sided p near 1).
    let against = t.pairs.iter().any(|pair| {
        pair.adjusted
            .is_some_and(|_| pair.test.is_some_and(|x| 1.0 - x.p < SIGNIFICANCE / 2.0))
    });
    let allowed = match claim {
        Claim::Higher => Some(SLIGHT),
        Claim::Fewer => Some(MARGINAL),
        Claim::LessVariable => None,
    };
    let within = match (allowed, t.size) {
        (Some(limit), Some(size)) => size.abs() < limit,
        _ => true,
    };
    let ps: Vec<String> = (t.pairs.iter())
        .map(|pair| {
            let q = pair.adjusted.unwrap_or(1.0);
            format!("vs {} p = {q:.3}", pair.other.label())
        })
        .collect();
    let why = format!(
        "over the three p = {:.3}; {}{}",
        t.omnibus.map_or(f64::NAN, |o| o.p),
        ps.join(", "),
        t.size.map_or(String::new(), |s| format!(
            "; PBRS {:+.1} % of DRS",
            s * 100.0
        ))
    );
    match (direction, significant, within) {
        _ if against => Verdict::NotReproduced(format!("a difference against the paper: {why}")),
        (true, true, true) => Verdict::Reproduced(why),
        (true, true, false) => Verdict::LargerThanPaper(why),
        (true, false, _) => Verdict::SameDirection(why),
        (false, ..) => Verdict::NotReproduced(format!("the opposite order: {why}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analyse::fixtures::{run, variant_groups};

    fn groups_of(finals: [(&str, &[f64]); 3]) -> Vec<crate::analyse::data::RunData> {
        finals
            .into_iter()
            .flat_map(|(g, values)| (1..).zip(values).map(move |(s, &f)| run(g, s, f)))
            .collect()
    }

    #[test]
    fn each_verdict_of_the_plan_is_reached() {
        let ten = |base: f64, spread: f64| -> Vec<f64> {
            (0..10).map(|i| base + spread * (i as f64 - 4.5)).collect()
        };
        let cases: [(Vec<f64>, &str); 4] = [
            // 2 % above DRS, clearly: slightly higher, reproduced.
            (ten(51.0, 0.02), "reproduced"),
            // 20 % above: significant, larger than "slightly".
            (ten(60.0, 0.02), "larger"),
            // 0.1 % above, within the noise: the direction only.
            (ten(50.05, 0.3), "same"),
            // Below DRS, clearly: not reproduced.
            (ten(45.0, 0.02), "not"),
        ];
        for (pbrs, want) in cases {
            let runs = groups_of([
                ("baseline", &ten(49.0, 0.3)),
                ("drs", &ten(50.0, 0.3)),
                ("pbrs", &pbrs),
            ]);
            let groups = variant_groups(&runs);
            let t = &planned_tests(&groups, 1)[0];
            let got = match &t.verdict {
                Verdict::Reproduced(_) => "reproduced",
                Verdict::LargerThanPaper(_) => "larger",
                Verdict::SameDirection(_) => "same",
                Verdict::NotReproduced(_) => "not",
                Verdict::NotComparable(_) => "not comparable",
            };
            assert_eq!(got, want, "{:?}", t.verdict);
            assert_eq!(t.pairs.len(), 2);
            assert!(t.power.iter().all(|(_, p)| p.is_some()), "{:?}", t.power);
        }
    }

    #[test]
    fn a_missing_variant_is_not_comparable() {
        let runs = groups_of([
            ("baseline", &[1.0, 2.0]),
            ("drs", &[1.0, 3.0]),
            ("x", &[1.0]),
        ]);
        let groups = variant_groups(&runs);
        for t in planned_tests(&groups, 1) {
            assert!(
                matches!(t.verdict, Verdict::NotComparable(_)),
                "{:?}",
                t.verdict
            );
        }
    }
}
