//! The bench's findings against the paper, each as numbers and a verdict:
//! variance over seeds, convergence, base height, the shaping rewards during
//! training and the shaping functions under the policies, and the commands
//! reached (the fast turns are `turns.rs`). A verdict is computed from the
//! runs by a rule the report states, never written in by hand.

use crate::analyse::data::{PAPER_REACH_PROBE, RunData};
use crate::analyse::groups::{
    Group, by_variant, final_failure_rate, first_seen, pooled_spread, spread,
};
use crate::analyse::inference::welch_greater;
use crate::analyse::paper::PAPER;
use crate::analyse::planned::{PlannedTest, planned_tests};
use crate::analyse::shaping::TrainingTerm;
use crate::analyse::stats::{
    EqualVariances, SIGNIFICANCE, Spread, brown_forsythe, smoothed, variance_interval,
};
use crate::analyse::turns::{TurnFalls, turns_finding};
use crate::analyse::verdict::{Finding, Verdict};
use pbrsc_lang::check::Shaping;

/// A run has converged when its training failure rate over the final window
/// is below this (the criterion for a comparable study).
pub(crate) const CONVERGED_FAILURE_RATE: f64 = 0.10;

/// Resamples of the bootstrap interval of a variance; its seed.
pub(crate) const RESAMPLES: usize = 10_000;
const BOOTSTRAP_SEED: u64 = 2023;

/// A probed policy reaches the command when it keeps this share of it.
pub(crate) const REACHES: f64 = 0.9;

/// The bench's findings, in the report's order.
#[derive(Debug)]
pub(crate) struct BenchFindings {
    /// Every run of any variant that did not converge (`name`), in the variants' order.
    pub unconverged: Vec<String>,
    pub variance: Finding<VarianceMeasured>,
    pub convergence: Finding<Vec<Convergence>>,
    pub height: Finding<Vec<(Shaping, Option<f64>)>>,
    pub fast_turns: Finding<Vec<(Shaping, Option<TurnFalls>)>>,
    /// `None`: nothing to set side by side (shown as `-`).
    pub shaping_training: Finding<Option<Vec<TrainingTerm>>>,
    pub shaping_functions: Finding<Vec<ShapingTerm>>,
    pub reach: Finding<Vec<Reach>>,
    /// The statistical plan's tests: higher return, lower variance, faster
    /// convergence (`planned.rs`); the variance and convergence verdicts
    /// above are theirs.
    pub planned: Vec<PlannedTest>,
}

/// The variances of the final baseline return.
#[derive(Debug)]
pub(crate) struct VarianceMeasured {
    /// Variants shown but not ordered (a baseline that did not converge).
    pub left_out: Vec<(Shaping, Option<f64>)>,
    /// Each variant ordered: its variance and a bootstrap interval of it.
    pub compared: Vec<Compared>,
    /// Brown-Forsythe's test of equal variances over the compared variants.
    pub test: Option<EqualVariances>,
}

/// A variant, its variance, and a bootstrap interval of it.
pub(crate) type Compared = (Shaping, Option<f64>, Option<(f64, f64)>);

/// One variant's convergence.
#[derive(Debug)]
pub(crate) struct Convergence {
    pub variant: Shaping,
    pub runs: usize,
    /// Runs whose smoothed failure rate ends below the threshold.
    pub converged: usize,
    /// The mean iteration from which they stay below it (every run converged).
    pub mean_at: Option<f64>,
    pub mean_final: Option<f64>,
}

/// One shaping function under the final policies, DRS against PBRS.
#[derive(Debug)]
pub(crate) struct ShapingTerm {
    pub term: String,
    pub drs: (f64, f64),
    pub pbrs: (f64, f64),
}

/// One variant at the paper's reach: speed and yaw rate kept, falls (%).
#[derive(Debug)]
pub(crate) struct Reach {
    pub variant: Shaping,
    pub vx: f64,
    pub yaw: f64,
    pub fall_pct: Option<f64>,
}

/// Every finding of the bench; a finding is gated (not comparable) unless
/// every DRS and PBRS run converged.
pub(crate) fn bench_findings(groups: &[Group], window: u64, smooth: usize) -> BenchFindings {
    let unconverged = |variants: &[Shaping]| unconverged_runs(groups, window, variants);
    let shaped = unconverged(&[Shaping::Direct, Shaping::Potential]);
    let left_out = !unconverged(&[Shaping::Off]).is_empty();
    let planned = planned_tests(groups, smooth);
    let variance = Finding {
        measured: variance_measured(groups, left_out),
        verdict: planned[1].verdict.clone(),
    };
    let convergence = Finding {
        measured: convergence_measured(groups, smooth),
        verdict: both(&planned[2].verdict, &planned[0].verdict),
    };
    BenchFindings {
        unconverged: unconverged(&Shaping::ALL),
        variance: gated(variance, &shaped),
        convergence: gated(convergence, &shaped),
        height: gated(height_finding(groups), &shaped),
        fast_turns: gated(turns_finding(groups), &shaped),
        shaping_training: gated(training_finding(groups, smooth), &shaped),
        shaping_functions: gated(shaping_finding(groups), &shaped),
        reach: gated(reach_finding(groups), &shaped),
        planned,
    }
}

/// "Converges faster to a higher return": the weaker of the two verdicts,
/// with both reasons.
fn both(faster: &Verdict, higher: &Verdict) -> Verdict {
    let rank = |v: &Verdict| match v {
        Verdict::NotComparable(_) => 0,
        Verdict::NotReproduced(_) => 1,
        Verdict::SameDirection(_) | Verdict::LargerThanPaper(_) => 2,
        Verdict::Reproduced(_) => 3,
    };
    let why = |v: &Verdict| match v {
        Verdict::NotComparable(w)
        | Verdict::NotReproduced(w)
        | Verdict::SameDirection(w)
        | Verdict::LargerThanPaper(w)
        | Verdict::Reproduced(w) => w.clone(),
    };
    let text = format!("faster: {}; higher: {}", why(faster), why(higher));
    let weaker = if rank(faster) <= rank(higher) {
        faster
    } else {
        higher
    };
    match weaker {
        Verdict::NotComparable(_) => Verdict::NotComparable(text),
        Verdict::NotReproduced(_) => Verdict::NotReproduced(text),
        Verdict::SameDirection(_) => Verdict::SameDirection(text),
        Verdict::LargerThanPaper(_) => Verdict::LargerThanPaper(text),
        Verdict::Reproduced(_) => Verdict::Reproduced(text),
    }
}

/// `finding`, not comparable when some shaped run did not converge.
fn gated<M>(mut finding: Finding<M>, unconverged: &[String]) -> Finding<M> {
    if !unconverged.is_empty() {
        let why = format!("not converged: {}", unconverged.join(", "));
        finding.verdict = Verdict::NotComparable(why);
    }
    finding
}

/// The runs of these variants whose final failure rate is not below the
/// threshold, as code spans, in the variants' order.
fn unconverged_runs(groups: &[Group], window: u64, variants: &[Shaping]) -> Vec<String> {
    let converged =
        |r: &RunData| final_failure_rate(r, window).is_some_and(|f| f < CONVERGED_FAILURE_RATE);
    variants
        .iter()
        .flat_map(|&v| {
            by_variant(groups)
                .into_iter()
                .filter(move |(s, _)| *s == v)
                .flat_map(|(_, g)| g.runs.iter().filter(|r| !converged(r)))
                .map(|r| format!("`{}`", r.name))
        })
        .collect()
}

/// The iteration from which a run's smoothed training failure rate stays
/// below the convergence threshold to its end (`None` if it ends above).
/// Not the first iteration below it: the first iterations end few episodes,
/// most of them time-outs, before the policy has learned to fall.
fn converged_at(run: &RunData, smooth: usize) -> Option<u64> {
    stays_below(&smoothed(&run.rows, smooth, |r| r.failure_rate))
}

/// The first x of the final stretch of finite values below the threshold.
fn stays_below(curve: &[(f64, f64)]) -> Option<u64> {
    let finite: Vec<(f64, f64)> = curve.iter().copied().filter(|p| p.1.is_finite()).collect();
    let from = finite
        .iter()
        .rposition(|&(_, rate)| rate >= CONVERGED_FAILURE_RATE)
        .map_or(0, |i| i + 1);
    finite.get(from).map(|&(iteration, _)| iteration as u64)
}

/// The final baseline returns of a group's runs.
fn finals(group: &Group) -> Vec<f64> {
    group.runs.iter().filter_map(|r| r.final_baseline).collect()
}

/// The variances of the final baseline return, each with a bootstrap
/// interval, and Brown-Forsythe's test over the variants compared.
/// `baseline_left_out`: the baseline did not converge, so its variance is
/// shown but not compared.
fn variance_measured(groups: &[Group], baseline_left_out: bool) -> VarianceMeasured {
    let (left_out, variants): (Vec<_>, Vec<_>) = by_variant(groups)
        .into_iter()
        .partition(|(v, _)| baseline_left_out && *v == Shaping::Off);
    let left_out = left_out
        .iter()
        .map(|(v, g)| (*v, Spread::of(&finals(g)).and_then(|s| s.variance)))
        .collect();
    let compared = variants
        .iter()
        .map(|(v, g)| {
            let values = finals(g);
            let variance = Spread::of(&values).and_then(|s| s.variance);
            let interval = variance_interval(&values, 0.95, RESAMPLES, BOOTSTRAP_SEED);
            (*v, variance, interval)
        })
        .collect();
    let samples: Vec<Vec<f64>> = variants.iter().map(|(_, g)| finals(g)).collect();
    VarianceMeasured {
        left_out,
        compared,
        test: brown_forsythe(&samples),
    }
}

/// Each variant's runs: how many converged by their failure rate, from
/// which iteration on average, and their mean final return.
fn convergence_measured(groups: &[Group], smooth: usize) -> Vec<Convergence> {
    by_variant(groups)
        .into_iter()
        .map(|(variant, g)| {
            let at: Vec<f64> = g
                .runs
                .iter()
                .filter_map(|r| converged_at(r, smooth))
                .map(|i| i as f64)
                .collect();
            let mean_at = (at.len() == g.runs.len())
                .then(|| Spread::of(&at).map(|s| s.mean))
                .flatten();
            Convergence {
                variant,
                runs: g.runs.len(),
                converged: at.len(),
                mean_at,
                mean_final: spread(g, |r| r.final_baseline).map(|s| s.mean),
            }
        })
        .collect()
}

fn height_finding(groups: &[Group]) -> Finding<Vec<(Shaping, Option<f64>)>> {
    let heights: Vec<(Shaping, Option<f64>)> = by_variant(groups)
        .into_iter()
        .map(|(v, g)| (v, spread(g, |r| Some(r.policy.mean_height)).map(|s| s.mean)))
        .collect();
    let of = |s: Shaping| heights.iter().find(|h| h.0 == s).and_then(|h| h.1);
    // The seed is the unit: each run's mean height, PBRS's against DRS's.
    let per_seed = |s: Shaping| -> Vec<f64> {
        let group = by_variant(groups).into_iter().find(|(v, _)| *v == s);
        group.map_or(Vec::new(), |(_, g)| {
            g.runs.iter().map(|r| r.policy.mean_height).collect()
        })
    };
    let test = welch_greater(&per_seed(Shaping::Potential), &per_seed(Shaping::Direct));
    let p_text = test.map_or("untested (two seeds with spread needed)".into(), |t| {
        format!("one-sided Welch t per seed p = {:.3}", t.p)
    });
    let verdict = match (of(Shaping::Potential), of(Shaping::Direct)) {
        (Some(p), Some(d)) if p > d && test.is_some_and(|t| t.p < SIGNIFICANCE) => {
            Verdict::Reproduced(format!("PBRS {:.3} m above DRS, {p_text}", p - d))
        }
        (Some(p), Some(d)) if p > d => {
            Verdict::SameDirection(format!("PBRS {:.3} m above DRS, {p_text}", p - d))
        }
        (Some(p), Some(d)) => Verdict::NotReproduced(format!("PBRS {:.3} m below DRS", d - p)),
        _ => Verdict::NotComparable("needs DRS and PBRS runs".into()),
    };
    Finding {
        measured: heights,
        verdict,
    }
}

fn training_finding(groups: &[Group], smooth: usize) -> Finding<Option<Vec<TrainingTerm>>> {
    let variants = by_variant(groups);
    let find = |v: Shaping| variants.iter().find(|(s, _)| *s == v).map(|(_, g)| *g);
    let not_comparable = |why: String| Finding {
        measured: None,
        verdict: Verdict::NotComparable(why),
    };
    let (Some(drs), Some(pbrs)) = (find(Shaping::Direct), find(Shaping::Potential)) else {
        return not_comparable("needs DRS and PBRS runs".to_string());
    };
    match crate::analyse::shaping::training_terms(drs, pbrs, smooth) {
        Err(why) => not_comparable(why),
        Ok((terms, holds)) => Finding {
            verdict: if holds {
                let why = "PBRS centred at zero, DRS at its level early";
                Verdict::Reproduced(why.into())
            } else {
                let why =
                    "some term is not centred under PBRS or not quickly at its peak under DRS";
                Verdict::NotReproduced(why.into())
            },
            measured: Some(terms),
        },
    }
}

fn shaping_finding(groups: &[Group]) -> Finding<Vec<ShapingTerm>> {
    let terms = first_seen(
        groups
            .iter()
            .flat_map(|g| g.runs.first())
            .flat_map(|r| r.shaping.iter().map(|v| v.term.as_str())),
    );
    let variants = by_variant(groups);
    let of = |v: Shaping, term: &str| {
        let g = variants.iter().find(|(s, _)| *s == v)?.1;
        pooled_spread(g, term)
    };
    let mut measured = Vec::new();
    let mut holds = true;
    for term in &terms {
        let (Some(d), Some(p)) = (of(Shaping::Direct, term), of(Shaping::Potential, term)) else {
            continue;
        };
        let (ds, ps) = (d.std().unwrap_or(0.0), p.std().unwrap_or(0.0));
        holds &= d.mean >= p.mean && ds <= ps;
        measured.push(ShapingTerm {
            term: term.clone(),
            drs: (d.mean, ds),
            pbrs: (p.mean, ps),
        });
    }
    let verdict = match (!measured.is_empty(), holds) {
        (false, _) => Verdict::NotComparable("needs DRS and PBRS runs with shaping terms".into()),
        (true, true) => Verdict::Reproduced("every term higher and tighter under DRS".into()),
        (true, false) => {
            Verdict::NotReproduced("some term is not higher and tighter under DRS".into())
        }
    };
    Finding { measured, verdict }
}

fn reach_finding(groups: &[Group]) -> Finding<Vec<Reach>> {
    let [vx, _, yaw] = PAPER.reach.map(f64::from);
    let mut measured = Vec::new();
    let mut holds = true;
    for (v, g) in by_variant(groups) {
        let probes: Vec<&pbrsc_run::PlaySummary> = g
            .runs
            .iter()
            .flat_map(|r| r.limits.iter().filter(|l| l.name == PAPER_REACH_PROBE))
            .map(|l| &l.summary)
            .collect();
        let mean = |f: fn(&pbrsc_run::PlaySummary) -> f64| {
            Spread::of(&probes.iter().map(|s| f(s)).collect::<Vec<_>>()).map(|s| s.mean)
        };
        let (Some(reached_vx), Some(reached_yaw)) =
            (mean(|s| s.mean_vx), mean(|s| s.mean_yaw_rate))
        else {
            continue;
        };
        holds &= reached_vx >= REACHES * vx && reached_yaw >= REACHES * yaw;
        measured.push(Reach {
            variant: v,
            vx: reached_vx,
            yaw: reached_yaw,
            fall_pct: mean(|s| s.fall_rate * 100.0),
        });
    }
    let verdict = match (measured.is_empty(), holds) {
        (true, _) => Verdict::NotComparable(format!(
            "no run trained on command ranges that hold {vx} m/s and {yaw} rad/s"
        )),
        (false, true) => Verdict::Reproduced(format!(
            "every variant probed keeps {:.0} % of both",
            REACHES * 100.0
        )),
        (false, false) => Verdict::NotReproduced(format!(
            "some variant probed falls short of {:.0} % of the speed or the yaw rate",
            REACHES * 100.0
        )),
    };
    Finding { measured, verdict }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analyse::fixtures::{converging, falling, three_variants, variant_groups};

    #[test]
    fn a_baseline_left_out_is_shown_but_not_compared() {
        let runs = three_variants();
        let groups = variant_groups(&runs);
        let measured = variance_measured(&groups, true);
        let baseline = measured.left_out[0];
        assert_eq!(baseline.0, Shaping::Off);
        assert!((baseline.1.unwrap() - 25.0).abs() < 1e-12, "{baseline:?}");
        let compared: Vec<Shaping> = measured.compared.iter().map(|c| c.0).collect();
        assert_eq!(compared, [Shaping::Direct, Shaping::Potential]);
        assert_eq!(measured.test.unwrap().df, (1, 4));
        // With the baseline in, three variants are compared.
        assert_eq!(variance_measured(&groups, false).compared.len(), 3);
    }

    #[test]
    fn the_variance_and_convergence_verdicts_are_the_planned_tests() {
        // Every run converged (its failure rate ends low), so nothing is gated.
        let runs: Vec<RunData> = three_variants()
            .into_iter()
            .map(|r| {
                let rows = falling(&r.group, r.seed, 0.0, &[0.5, 0.04]).rows;
                RunData { rows, ..r }
            })
            .collect();
        let groups = variant_groups(&runs);
        let findings = bench_findings(&groups, 1, 1);
        assert_eq!(findings.variance.verdict, findings.planned[1].verdict);
        // Three seeds: PBRS's variance is the lowest, but an F test of three
        // against three cannot establish it.
        assert!(
            matches!(&findings.variance.verdict, Verdict::SameDirection(_)),
            "{:?}",
            findings.variance.verdict
        );
    }

    #[test]
    fn convergence_counts_the_curves_that_end_above_the_threshold() {
        let runs = converging();
        let groups = variant_groups(&runs);
        let m = convergence_measured(&groups, 1);
        assert_eq!((m[0].runs, m[0].converged, m[0].mean_at), (2, 1, None));
        assert_eq!(m[0].mean_final, Some(51.0));
        assert_eq!((m[1].mean_at, m[2].mean_at), (Some(3.0), Some(2.0)));
    }

    #[test]
    fn convergence_is_where_the_failure_rate_stays_below_the_threshold() {
        // The first iterations end few episodes and few falls: not convergence.
        let curve = [
            (1.0, 0.05),
            (2.0, f64::NAN),
            (3.0, 1.0),
            (4.0, 0.08),
            (5.0, 0.12),
            (6.0, 0.09),
            (7.0, f64::NAN),
            (8.0, 0.07),
        ];
        assert_eq!(stays_below(&curve), Some(6));
        assert_eq!(stays_below(&curve[..5]), None, "ends above");
        assert_eq!(stays_below(&[(3.0, 0.01), (4.0, 0.02)]), Some(3));
        assert_eq!(stays_below(&[(1.0, f64::NAN)]), None);
    }
}
