//! The shaping terms' per-step rewards over training (the study's Fig. 4),
//! as values: each group's pooled curve per term, the summary the table and
//! `summary.json` show, and the reading the verdict takes of DRS against
//! PBRS (PBRS terms centred at zero with a wide spread, DRS terms quickly
//! maximised).
//!
//! A run logs, per iteration, the mean and standard deviation of every
//! term's per-step reward over all its robots' steps (`metrics.jsonl`'s
//! `step_terms`). Seeds (and the iterations a point smooths over) are pooled
//! as one distribution: the mean of the means, and the mean variance plus
//! the variance of the means.

use crate::analyse::data::CurveRow;
use crate::analyse::groups::Group;

/// "Quickly": DRS reaches 90 % of its final level within this fraction of the iterations.
pub(crate) const QUICK_FRACTION: f64 = 0.2;
/// "Centred at zero": PBRS's mean over training is within this fraction of its spread.
pub(crate) const CENTRED_FRACTION: f64 = 0.1;
/// The share of its final level a curve has reached when it counts as there.
pub(crate) const REACHED: f64 = 0.9;

/// A pooled distribution at one iteration (or over a stretch of them).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Pooled {
    pub iteration: f64,
    pub mean: f64,
    pub std: f64,
}

/// The shaping terms that a group's runs logged, in their order.
pub(crate) fn logged_terms(groups: &[Group]) -> Vec<String> {
    let mut terms: Vec<String> = Vec::new();
    for row in groups.iter().flat_map(|g| &g.runs).flat_map(|r| &r.rows) {
        for step in &row.shaping {
            if !terms.contains(&step.term) {
                terms.push(step.term.clone());
            }
        }
    }
    terms
}

/// The curves of the runs of a group that logged `term`.
pub(crate) fn logging<'a>(group: &Group<'a>, term: &str) -> Vec<&'a [CurveRow]> {
    group
        .runs
        .iter()
        .map(|r| r.rows.as_slice())
        .filter(|rows| rows.iter().any(|row| row.step(term).is_some()))
        .collect()
}

/// One distribution made of several, each given by its mean and standard
/// deviation and of equal weight: the mean of the means, and the mean
/// variance plus the variance of the means (not the mean second moment less
/// the squared mean, which cancels to noise when the spread is small against
/// the mean and the means are rounded).
fn pool(parts: &[(f64, f64)]) -> Option<(f64, f64)> {
    if parts.is_empty() {
        return None;
    }
    let n = parts.len() as f64;
    let mean = parts.iter().map(|p| p.0).sum::<f64>() / n;
    let within = parts.iter().map(|p| p.1 * p.1).sum::<f64>() / n;
    let between = parts.iter().map(|p| (p.0 - mean).powi(2)).sum::<f64>() / n;
    Some((mean, (within + between).sqrt()))
}

/// `term`'s logged moments in `rows`.
fn moments<'a>(rows: &'a [CurveRow], term: &'a str) -> impl Iterator<Item = (f64, f64)> + 'a {
    rows.iter()
        .filter_map(move |r| r.step(term))
        .filter(|s| s.mean.is_finite() && s.std.is_finite())
        .map(|s| (s.mean, s.std))
}

/// `term`'s per-step reward of a group over iterations: at each iteration
/// the pool of every run's last `smooth` iterations.
pub(crate) fn pooled_curve(runs: &[&[CurveRow]], term: &str, smooth: usize) -> Vec<Pooled> {
    let len = runs.iter().map(|r| r.len()).min().unwrap_or(0);
    let smooth = smooth.max(1);
    (0..len)
        .filter_map(|i| {
            let window = i.saturating_sub(smooth - 1)..i + 1;
            let parts: Vec<(f64, f64)> = runs
                .iter()
                .flat_map(|r| moments(&r[window.clone()], term))
                .collect();
            let (mean, std) = pool(&parts)?;
            Some(Pooled {
                iteration: runs[0][i].iteration as f64,
                mean,
                std,
            })
        })
        .collect()
}

/// The pooled distribution over the iterations in `[from, to]` (unsmoothed).
fn over(runs: &[&[CurveRow]], term: &str, from: f64, to: f64) -> Option<Pooled> {
    let parts: Vec<(f64, f64)> = runs
        .iter()
        .flat_map(|r| {
            let inside = r.iter().filter(|row| {
                let it = row.iteration as f64;
                it >= from && it <= to
            });
            inside
                .filter_map(|row| row.step(term))
                .map(|s| (s.mean, s.std))
        })
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    let (mean, std) = pool(&parts)?;
    Some(Pooled {
        iteration: to,
        mean,
        std,
    })
}

/// The first iteration from which the smoothed mean is within 10 % of its
/// final level (the last point) to the end.
fn reaches_final(curve: &[Pooled]) -> Option<f64> {
    let last = curve.last()?.mean;
    let near = |p: &Pooled| (p.mean - last).abs() <= (1.0 - REACHED) * last.abs();
    let from = curve.iter().rposition(|p| !near(p)).map_or(0, |i| i + 1);
    curve.get(from).map(|p| p.iteration)
}

/// What the table, `summary.json` and the verdict read of one group and term.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TermSummary {
    /// The group's runs that logged the term.
    pub runs: usize,
    /// The pooled distribution over all of training, its first and last tenth.
    pub whole: Option<Pooled>,
    pub early: Option<Pooled>,
    pub late: Option<Pooled>,
    /// At the iteration the paper's Fig. 4 shows ([`FIG4_ITERATION`]),
    /// when the runs reached it.
    pub at_fig4: Option<Pooled>,
    /// The iteration from which the smoothed mean stays within 10 % of its final level.
    pub reached: Option<f64>,
    /// The smoothed mean's highest point.
    pub peak: Option<f64>,
    pub last_iteration: f64,
}

/// The iteration at which the paper's Fig. 4 shows the shaping rewards'
/// distributions (the statistical plan's protocol for that figure).
pub(crate) const FIG4_ITERATION: f64 = 500.0;

pub(crate) fn term_summary(group: &Group, term: &str, smooth: usize) -> TermSummary {
    let runs = logging(group, term);
    let last_iteration = runs
        .iter()
        .filter_map(|r| r.last())
        .map(|r| r.iteration as f64)
        .fold(0.0, f64::max);
    let tenth = (last_iteration / 10.0).max(1.0);
    let curve = pooled_curve(&runs, term, smooth);
    TermSummary {
        runs: runs.len(),
        whole: over(&runs, term, 0.0, last_iteration),
        early: over(&runs, term, 0.0, tenth),
        late: over(&runs, term, last_iteration - tenth + 1.0, last_iteration),
        at_fig4: (last_iteration >= FIG4_ITERATION)
            .then(|| over(&runs, term, FIG4_ITERATION, FIG4_ITERATION))
            .flatten(),
        reached: reaches_final(&curve),
        peak: curve.iter().map(|p| p.mean).reduce(f64::max),
        last_iteration,
    }
}

/// One shaping term's reading during training, DRS against PBRS.
#[derive(Debug)]
pub(crate) struct TrainingTerm {
    pub term: String,
    pub pbrs: TermSummary,
    pub drs: TermSummary,
}

/// Each shaping term both groups logged, DRS against PBRS, and whether
/// every one reads as the paper's: PBRS centred at zero over all of
/// training, DRS at 90 % of its final level within the first fifth of the
/// iterations and ending at 90 % of its peak or more. `Err`: why there is
/// nothing to compare.
pub(crate) fn training_terms(
    drs: &Group,
    pbrs: &Group,
    smooth: usize,
) -> Result<(Vec<TrainingTerm>, bool), String> {
    let in_pbrs = logged_terms(std::slice::from_ref(pbrs));
    let terms: Vec<String> = logged_terms(std::slice::from_ref(drs))
        .into_iter()
        .filter(|t| in_pbrs.contains(t))
        .collect();
    if terms.is_empty() {
        return Err("the runs did not log their shaping terms' per-step rewards".into());
    }
    let mut measured = Vec::new();
    let mut holds = true;
    for term in &terms {
        let d = term_summary(drs, term, smooth);
        let p = term_summary(pbrs, term, smooth);
        let (Some(pw), Some(dl)) = (p.whole, d.late) else {
            return Err(format!("`{term}` has no logged values"));
        };
        let centred = pw.mean.abs() <= CENTRED_FRACTION * pw.std;
        let quick = d
            .reached
            .is_some_and(|at| at <= QUICK_FRACTION * d.last_iteration);
        let at_peak = d.peak.is_some_and(|peak| dl.mean >= REACHED * peak);
        holds &= centred && quick && at_peak;
        measured.push(TrainingTerm {
            term: term.clone(),
            pbrs: p,
            drs: d,
        });
    }
    Ok((measured, holds))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(iteration: f64, mean: f64) -> Pooled {
        Pooled {
            iteration,
            mean,
            std: 0.0,
        }
    }

    fn rows(moments: &[(f64, f64)]) -> Vec<CurveRow> {
        moments
            .iter()
            .enumerate()
            .map(|(i, &(mean, std))| CurveRow {
                iteration: i as u64 + 1,
                shaping: vec![pbrsc_run::StepTerm {
                    term: "height".into(),
                    mean,
                    std,
                }],
                ..CurveRow::default()
            })
            .collect()
    }

    #[test]
    fn seeds_pool_into_one_distribution() {
        let (a, b) = (
            rows(&[(1.0, 0.0), (1.0, 1.0)]),
            rows(&[(3.0, 0.0), (3.0, 1.0)]),
        );
        let curve = pooled_curve(&[&a, &b], "height", 1);
        // Half the steps at 1, half at 3: mean 2, std 1; then each run's own spread adds.
        assert_eq!(
            curve[0],
            Pooled {
                iteration: 1.0,
                mean: 2.0,
                std: 1.0
            }
        );
        assert_eq!(curve[1].mean, 2.0);
        assert!((curve[1].std - 2f64.sqrt()).abs() < 1e-12);
        let whole = over(&[&a, &b], "height", 0.0, 2.0).expect("logged");
        assert!((whole.std - 1.5f64.sqrt()).abs() < 1e-12);
        assert!(pooled_curve(&[&a], "orientation", 1).is_empty());
    }

    #[test]
    fn a_curve_reaches_its_final_level_where_it_stays_within_a_tenth_of_it() {
        let curve = [
            at(1.0, 0.0),
            at(2.0, 0.95),
            at(3.0, 0.5),
            at(4.0, 0.92),
            at(5.0, 1.0),
        ];
        assert_eq!(
            reaches_final(&curve),
            Some(4.0),
            "the dip at 3 does not count as there"
        );
        assert_eq!(reaches_final(&[at(1.0, -1.0), at(2.0, -0.95)]), Some(1.0));
        assert_eq!(reaches_final(&[]), None);
    }
}
