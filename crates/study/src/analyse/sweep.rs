//! The sweep's findings as values: each cell's numbers per scale (Fig. 6),
//! the weight each scale trained with, how much each form's final baseline
//! return moves over the scales, and where the worst case is.

use crate::analyse::data::RunData;
use crate::analyse::groups::{Group, spread};
use crate::analyse::inference::{Tested, one_way_anova};
use crate::analyse::stats::{SIGNIFICANCE, Spread};
use crate::analyse::verdict::{Finding, Verdict};
use crate::orchestrate::plan::PlannedRun;
use pbrsc_lang::check::Shaping;

/// A value per scale with its spread over seeds, for one sweep panel.
#[derive(Clone, Debug)]
pub(crate) struct SweepPoint {
    pub scale: f64,
    pub spread: Option<Spread>,
}

/// The sweep's part of the analysis.
#[derive(Debug)]
pub(crate) struct SweepAnalysis {
    pub term: String,
    pub forms: Vec<Shaping>,
    /// Each group's weight of the term (its first run's).
    pub weights: Vec<(String, Option<f64>)>,
    /// Final baseline return, base height and fall rate: per form, a point per scale.
    pub panels: [Vec<(Shaping, Vec<SweepPoint>)>; 3],
    pub sensitivity: Finding<Sensitivity>,
    /// Only for the orientation term (the paper's worst case is DRS orientation).
    pub worst_case: Option<Finding<Option<WorstCell>>>,
}

/// Each form's sensitivity (`None`: not computable) over the scales every
/// form has finished runs at.
#[derive(Debug)]
pub(crate) struct Sensitivity {
    pub forms: Vec<(Shaping, Option<f64>)>,
    pub common: Vec<f64>,
    /// Each form's one-way ANOVA of the final return over the common
    /// scales (the statistical plan's test of "far less sensitive").
    pub tests: Vec<(Shaping, Option<Tested>)>,
}

/// The cell of the lowest mean final return: form, scale, mean.
pub(crate) type WorstCell = (Shaping, f64, f64);

/// A number read off a run.
type RunValue = fn(&RunData) -> Option<f64>;

/// The sweep of `term` in `forms` over the groups of `planned`'s runs.
pub(crate) fn sweep_analysis(
    planned: &[PlannedRun],
    groups: &[Group],
    term: &str,
    forms: &[Shaping],
) -> SweepAnalysis {
    let weights = groups
        .iter()
        .map(|g| {
            let weight = g
                .runs
                .first()
                .and_then(|r| r.weights.iter().find(|(n, _)| n == term))
                .map(|(_, w)| *w);
            (g.label.clone(), weight)
        })
        .collect();
    let values: [RunValue; 3] = [
        |r| r.final_baseline,
        |r| Some(r.policy.mean_height),
        |r| Some(r.policy.fall_rate),
    ];
    let panels = values.map(|value| {
        forms
            .iter()
            .map(|&form| (form, points(planned, groups, form, value)))
            .collect()
    });
    let means: Vec<(Shaping, Vec<(f64, f64)>)> = forms
        .iter()
        .map(|&f| (f, form_means(planned, groups, f)))
        .collect();
    SweepAnalysis {
        term: term.to_string(),
        forms: forms.to_vec(),
        weights,
        panels,
        sensitivity: planned_sensitivity(sensitivity(&means), planned, groups),
        worst_case: (term == "orientation").then(|| worst_case(planned, groups)),
    }
}

/// One form's value at each of its scales, in the plan's order.
fn points(
    planned: &[PlannedRun],
    groups: &[Group],
    form: Shaping,
    value: RunValue,
) -> Vec<SweepPoint> {
    form_groups(planned, groups, form)
        .map(|(scale, g)| SweepPoint {
            scale,
            spread: spread(g, value),
        })
        .collect()
}

/// One form's groups with the scale each trained at, in the plan's order.
fn form_groups<'g, 'r>(
    planned: &'g [PlannedRun],
    groups: &'g [Group<'r>],
    form: Shaping,
) -> impl Iterator<Item = (f64, &'g Group<'r>)> {
    groups.iter().filter_map(move |g| {
        let run = planned.iter().find(|r| r.group == g.label)?;
        (run.shaping == form).then(|| (run.scale(), g))
    })
}

/// `(scale, mean final baseline return)` of one form's groups.
fn form_means(planned: &[PlannedRun], groups: &[Group], form: Shaping) -> Vec<(f64, f64)> {
    points(planned, groups, form, |r| r.final_baseline)
        .into_iter()
        .filter_map(|p| p.spread.map(|s| (p.scale, s.mean)))
        .collect()
}

/// Each form's sensitivity over the scales that every form swept has
/// finished runs at (so that a scale still training in one form does not
/// widen the other's range), and the verdict on them.
pub(crate) fn sensitivity(means: &[(Shaping, Vec<(f64, f64)>)]) -> Finding<Sensitivity> {
    let done_in_all = |scale: f64| means.iter().all(|(_, m)| m.iter().any(|c| c.0 == scale));
    let mut common: Vec<f64> = means
        .first()
        .map(|(_, m)| m.iter().map(|c| c.0).filter(|&s| done_in_all(s)).collect())
        .unwrap_or_default();
    common.sort_by(f64::total_cmp);
    let of = |form: Shaping| {
        let (_, m) = means.iter().find(|(f, _)| *f == form)?;
        let at: Vec<f64> = common
            .iter()
            .filter_map(|&s| m.iter().find(|c| c.0 == s).map(|c| c.1))
            .collect();
        let nominal = m.iter().find(|c| c.0 == 1.0)?.1;
        let (min, max) = at
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
        (common.len() >= 2 && common.contains(&1.0) && nominal != 0.0)
            .then(|| (max - min) / nominal.abs())
    };
    let both = [Shaping::Direct, Shaping::Potential]
        .iter()
        .all(|f| means.iter().any(|(g, _)| g == f));
    let verdict = match (of(Shaping::Potential), of(Shaping::Direct)) {
        (Some(p), Some(d)) if p < d => {
            Verdict::Reproduced(format!("PBRS {:.1}x less sensitive", d / p.max(1e-12)))
        }
        (Some(_), Some(_)) => Verdict::NotReproduced("PBRS is not less sensitive than DRS".into()),
        _ if !both => Verdict::NotComparable(
            "this sweep has one form; sweep both (`--form direct,potential`) to compare".into(),
        ),
        _ => Verdict::NotComparable(
            "the forms lack finished runs at the nominal weight (x1) and another scale in common"
                .into(),
        ),
    };
    let forms = means.iter().map(|(f, _)| (*f, of(*f))).collect();
    Finding {
        measured: Sensitivity {
            forms,
            common,
            tests: Vec::new(),
        },
        verdict,
    }
}

/// The plan's rule on top of the ranges: "far less sensitive" needs DRS's
/// scale effect significant (one-way ANOVA over the common scales, per
/// form) and PBRS's not; a smaller range without that is the direction only.
fn planned_sensitivity(
    mut finding: Finding<Sensitivity>,
    planned: &[PlannedRun],
    groups: &[Group],
) -> Finding<Sensitivity> {
    let common = finding.measured.common.clone();
    let tests: Vec<(Shaping, Option<Tested>)> = (finding.measured.forms.iter())
        .map(|&(form, _)| {
            let samples: Vec<Vec<f64>> = form_groups(planned, groups, form)
                .filter(|(scale, _)| common.contains(scale))
                .map(|(_, g)| g.runs.iter().filter_map(|r| r.final_baseline).collect())
                .collect();
            (form, one_way_anova(&samples))
        })
        .collect();
    let p = |form: Shaping| {
        let test = tests.iter().find(|(f, _)| *f == form).and_then(|(_, t)| *t);
        test.map(|t| t.p)
    };
    if let Verdict::Reproduced(why) = &finding.verdict {
        let (d, q) = (p(Shaping::Direct), p(Shaping::Potential));
        let ps = format!(
            "one-way ANOVA over the scales: DRS p = {}, PBRS p = {}",
            d.map_or("-".into(), |x| format!("{x:.3}")),
            q.map_or("-".into(), |x| format!("{x:.3}"))
        );
        finding.verdict = match (d, q) {
            (Some(d), Some(q)) if d < SIGNIFICANCE && q >= SIGNIFICANCE => {
                Verdict::Reproduced(format!("{why}; {ps}"))
            }
            _ => Verdict::SameDirection(format!("{why}; {ps}")),
        };
    }
    finding.measured.tests = tests;
    finding
}

/// Where the lowest mean final return is, over every form and scale, and
/// whether it is DRS at the highest weight the sweep planned.
fn worst_case(planned: &[PlannedRun], groups: &[Group]) -> Finding<Option<WorstCell>> {
    let mut cells: Vec<WorstCell> = Vec::new();
    for form in [Shaping::Direct, Shaping::Potential] {
        for (scale, mean) in form_means(planned, groups, form) {
            cells.push((form, scale, mean));
        }
    }
    let planned_top = planned
        .iter()
        .filter(|r| r.shaping == Shaping::Direct)
        .map(PlannedRun::scale)
        .max_by(f64::total_cmp);
    worst_verdict(&cells, planned_top)
}

/// The worst-case verdict over `(form, scale, mean final return)` cells;
/// `planned_top` is the highest DRS scale the sweep planned, if any. The
/// paper's worst case is DRS at a high weight, so it is compared only when
/// the sweep planned a DRS scale above 1 and that cell has finished runs:
/// a lowest cell among the scales that happen to be done says nothing.
pub(crate) fn worst_verdict(
    cells: &[WorstCell],
    planned_top: Option<f64>,
) -> Finding<Option<WorstCell>> {
    let Some(&(form, scale, mean)) = cells.iter().min_by(|a, b| a.2.total_cmp(&b.2)) else {
        return Finding {
            measured: None,
            verdict: Verdict::NotComparable("no finished runs".into()),
        };
    };
    let has = |f: Shaping| cells.iter().any(|c| c.0 == f);
    let verdict = match planned_top {
        None => Verdict::NotComparable("the sweep has no DRS runs".into()),
        Some(top) if top <= 1.0 => {
            Verdict::NotComparable("the sweep has no DRS weight above the nominal one".into())
        }
        Some(top) if !cells.iter().any(|c| c.0 == Shaping::Direct && c.1 == top) => {
            Verdict::NotComparable(format!(
                "DRS at its highest weight (x{top}) has no finished runs"
            ))
        }
        Some(top) if form == Shaping::Direct && scale == top => {
            Verdict::Reproduced("the lowest return is DRS at its highest weight".into())
        }
        Some(_) if has(Shaping::Direct) && has(Shaping::Potential) => {
            Verdict::NotReproduced(format!("the lowest return is {} x{scale}", form.label()))
        }
        Some(_) => Verdict::NotComparable("needs both forms".into()),
    };
    Finding {
        measured: Some((form, scale, mean)),
        verdict,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analyse::fixtures::run;
    use pbrsc_lang::ir::WeightScale;

    /// Three seeds at x0.1, x1 and x10 of each form, the finals given.
    fn sweep(finals: [(Shaping, [[f64; 3]; 3]); 2]) -> (Vec<PlannedRun>, Vec<RunData>) {
        let mut planned = Vec::new();
        let mut runs = Vec::new();
        for (form, by_scale) in finals {
            for (scale, values) in [0.1, 1.0, 10.0].into_iter().zip(by_scale) {
                let group = format!("{}-x{scale}", form.label());
                for (seed, value) in (1..).zip(values) {
                    planned.push(PlannedRun {
                        name: format!("{group}-seed{seed}"),
                        group: group.clone(),
                        shaping: form,
                        seed,
                        weight: (scale != 1.0).then(|| WeightScale {
                            term: "orientation".into(),
                            scale,
                        }),
                        folder: Default::default(),
                        config: Default::default(),
                        fingerprint: String::new(),
                    });
                    runs.push(run(&group, seed, value));
                }
            }
        }
        (planned, runs)
    }

    fn verdict_of(finals: [(Shaping, [[f64; 3]; 3]); 2]) -> Verdict {
        let (planned, runs) = sweep(finals);
        let labels: Vec<String> = planned.iter().map(|r| r.group.clone()).collect();
        let mut groups: Vec<Group> = Vec::new();
        for label in labels {
            if groups.iter().all(|g| g.label != label) {
                let members = runs.iter().filter(|r| r.group == label).collect();
                groups.push(Group {
                    label,
                    runs: members,
                });
            }
        }
        let forms = [Shaping::Direct, Shaping::Potential];
        sweep_analysis(&planned, &groups, "height", &forms)
            .sensitivity
            .verdict
    }

    #[test]
    fn far_less_sensitive_needs_a_drs_effect_and_no_pbrs_effect() {
        let flat = [[58.0, 58.4, 57.8], [58.1, 58.3, 57.9], [57.9, 58.5, 58.0]];
        let drs_falls = [[52.0, 52.3, 51.8], [52.1, 52.4, 51.9], [30.0, 31.0, 29.5]];
        let pbrs_drifts = [[56.0, 56.1, 55.9], [58.1, 58.2, 58.0], [57.0, 57.1, 56.9]];
        let v = verdict_of([(Shaping::Direct, drs_falls), (Shaping::Potential, flat)]);
        assert!(
            matches!(&v, Verdict::Reproduced(why) if why.contains("ANOVA")),
            "{v:?}"
        );
        // PBRS's range is smaller, but its scale effect is significant too.
        let v = verdict_of([
            (Shaping::Direct, drs_falls),
            (Shaping::Potential, pbrs_drifts),
        ]);
        assert!(matches!(v, Verdict::SameDirection(_)), "{v:?}");
        // DRS flat and PBRS moving: not the paper's finding.
        let v = verdict_of([(Shaping::Direct, flat), (Shaping::Potential, drs_falls)]);
        assert!(matches!(v, Verdict::NotReproduced(_)), "{v:?}");
    }
}
