//! The few statistics a study report needs besides the plan's tests
//! (`inference.rs`): mean and variance over seeds, a bootstrap interval of a
//! variance, a test of equal variances, a run's final value over its last
//! iterations, and smoothed curves.

use crate::analyse::data::CurveRow;

/// Mean, variance and range of a sample (seeds of one variant).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Spread {
    pub n: usize,
    pub mean: f64,
    /// Sample variance (n - 1 in the denominator); `None` for one value.
    pub variance: Option<f64>,
    pub min: f64,
    pub max: f64,
}

impl Spread {
    /// `None` when there are no finite values.
    pub fn of(values: &[f64]) -> Option<Spread> {
        let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
        let n = finite.len();
        if n == 0 {
            return None;
        }
        let mean = finite.iter().sum::<f64>() / n as f64;
        let variance = (n > 1)
            .then(|| finite.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64);
        Some(Spread {
            n,
            mean,
            variance,
            min: finite.iter().copied().fold(f64::INFINITY, f64::min),
            max: finite.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        })
    }

    pub fn std(&self) -> Option<f64> {
        self.variance.map(f64::sqrt)
    }
}

/// A percentile bootstrap interval of the sample variance: `resamples`
/// samples of the same size drawn with replacement, seeded so that a report
/// rebuilt from the same runs gives the same interval. `None` below two
/// finite values. With five seeds the interval is wide; it says how little
/// five seeds pin a variance down, which is the point of printing it.
pub fn variance_interval(
    values: &[f64],
    level: f64,
    resamples: usize,
    seed: u64,
) -> Option<(f64, f64)> {
    use rand::{Rng, SeedableRng};
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    let n = finite.len();
    if n < 2 || resamples == 0 {
        return None;
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut sample = vec![0.0; n];
    let mut variances: Vec<f64> = (0..resamples)
        .map(|_| {
            for slot in sample.iter_mut() {
                *slot = finite[rng.random_range(0..n)];
            }
            Spread::of(&sample).and_then(|s| s.variance).unwrap_or(0.0)
        })
        .collect();
    variances.sort_by(f64::total_cmp);
    let tail = (1.0 - level) / 2.0;
    let at = |q: f64| variances[((q * resamples as f64).floor() as usize).min(resamples - 1)];
    Some((at(tail), at(1.0 - tail)))
}

/// The Brown-Forsythe test of equal variances (Levene's test on absolute
/// deviations from each group's median, robust to non-normal returns).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct EqualVariances {
    /// The F statistic.
    pub statistic: f64,
    /// Degrees of freedom: groups - 1 and values - groups.
    pub df: (usize, usize),
    /// The probability of an F at least this large if the variances are equal.
    pub p: f64,
}

/// `None` unless there are two groups or more, each of two finite values or
/// more, and some spread within them (all deviations zero leaves F undefined).
pub fn brown_forsythe(groups: &[Vec<f64>]) -> Option<EqualVariances> {
    use statrs::distribution::{ContinuousCDF, FisherSnedecor};
    // Each group needs two finite values (checked before any median: a
    // variant without a finite final return has none).
    let finite: Vec<Vec<f64>> = groups
        .iter()
        .map(|g| {
            let mut finite: Vec<f64> = g.iter().copied().filter(|v| v.is_finite()).collect();
            finite.sort_by(f64::total_cmp);
            finite
        })
        .collect();
    if finite.len() < 2 || finite.iter().any(|f| f.len() < 2) {
        return None;
    }
    let deviations: Vec<Vec<f64>> = finite
        .iter()
        .map(|f| {
            let median = median_of_sorted(f);
            f.iter().map(|v| (v - median).abs()).collect()
        })
        .collect();
    let k = deviations.len();
    let total: usize = deviations.iter().map(Vec::len).sum();
    let mean = |d: &[f64]| d.iter().sum::<f64>() / d.len() as f64;
    let grand = deviations.iter().flatten().sum::<f64>() / total as f64;
    let between: f64 = deviations
        .iter()
        .map(|d| d.len() as f64 * (mean(d) - grand).powi(2))
        .sum();
    let within: f64 = deviations
        .iter()
        .map(|d| {
            let m = mean(d);
            d.iter().map(|z| (z - m).powi(2)).sum::<f64>()
        })
        .sum();
    if within <= 0.0 {
        return None;
    }
    let df = (k - 1, total - k);
    let statistic = (between / df.0 as f64) / (within / df.1 as f64);
    let f = FisherSnedecor::new(df.0 as f64, df.1 as f64).ok()?;
    Some(EqualVariances {
        statistic,
        df,
        p: f.sf(statistic),
    })
}

/// The level below which a test's p counts as a difference, in every
/// verdict that rests on a test.
pub const SIGNIFICANCE: f64 = 0.05;

fn median_of_sorted(sorted: &[f64]) -> f64 {
    let n = sorted.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        sorted[n / 2]
    } else {
        (sorted[n / 2 - 1] + sorted[n / 2]) / 2.0
    }
}

/// The mean of `value` over the rows of the last `window` iterations that
/// have one (an iteration in which no episode ended has none).
pub(crate) fn final_mean(
    rows: &[CurveRow],
    window: u64,
    value: impl Fn(&CurveRow) -> Option<f64>,
) -> Option<f64> {
    let last = rows.last()?.iteration;
    let first = last.saturating_sub(window.max(1) - 1);
    let values: Vec<f64> = rows
        .iter()
        .filter(|r| r.iteration >= first)
        .filter_map(&value)
        .filter(|v| v.is_finite())
        .collect();
    (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64)
}

/// `(iteration, value)` per row, each the mean of the finite values among
/// the last `window` rows; NaN where there is none yet.
pub fn smoothed(
    rows: &[CurveRow],
    window: usize,
    value: impl Fn(&CurveRow) -> Option<f64>,
) -> Vec<(f64, f64)> {
    let raw: Vec<Option<f64>> = rows
        .iter()
        .map(|r| value(r).filter(|v| v.is_finite()))
        .collect();
    let window = window.max(1);
    rows.iter()
        .enumerate()
        .map(|(i, row)| {
            let seen: Vec<f64> = raw[i.saturating_sub(window - 1)..=i]
                .iter()
                .flatten()
                .copied()
                .collect();
            let y = if seen.is_empty() {
                f64::NAN
            } else {
                seen.iter().sum::<f64>() / seen.len() as f64
            };
            (row.iteration as f64, y)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(iteration: u64, baseline: Option<f64>) -> CurveRow {
        CurveRow {
            iteration,
            baseline_return: baseline,
            ..CurveRow::default()
        }
    }

    #[test]
    fn spread_uses_the_sample_variance_and_skips_non_finite_values() {
        let s = Spread::of(&[1.0, 2.0, 3.0, f64::NAN]).unwrap();
        assert_eq!(
            (s.n, s.mean, s.variance, s.min, s.max),
            (3, 2.0, Some(1.0), 1.0, 3.0)
        );
        assert_eq!(Spread::of(&[5.0]).unwrap().variance, None);
        assert!(Spread::of(&[]).is_none());
    }

    #[test]
    fn the_final_mean_covers_the_last_iterations_that_have_a_value() {
        let rows = vec![
            row(1, Some(10.0)),
            row(2, Some(1.0)),
            row(3, None),
            row(4, Some(3.0)),
        ];
        let baseline = |r: &CurveRow| r.baseline_return;
        assert_eq!(final_mean(&rows, 1, baseline), Some(3.0));
        assert_eq!(final_mean(&rows, 3, baseline), Some(2.0));
        assert_eq!(final_mean(&rows, 100, baseline), Some(14.0 / 3.0));
        assert_eq!(final_mean(&rows[2..3], 1, baseline), None);
    }

    #[test]
    fn smoothing_is_a_trailing_mean_of_what_exists() {
        let rows = vec![row(1, None), row(2, Some(2.0)), row(3, Some(4.0))];
        let curve = smoothed(&rows, 2, |r| r.baseline_return);
        assert!(curve[0].1.is_nan());
        assert_eq!(&curve[1..], &[(2.0, 2.0), (3.0, 3.0)]);
    }

    #[test]
    fn brown_forsythe_matches_a_worked_example() {
        // Deviations from the medians: [1, 0, 1] and [10, 0, 10]; F by hand:
        // grand mean 11/3, between 3 (2/3 - 11/3)^2 + 3 (20/3 - 11/3)^2 = 54,
        // within 2/3 + 200/3 = 202/3, F = 54 / (202/3 / 4) = 648/202.
        let test = brown_forsythe(&[vec![1.0, 2.0, 3.0], vec![0.0, 10.0, 20.0]]).unwrap();
        assert!((test.statistic - 648.0 / 202.0).abs() < 1e-12, "{test:?}");
        assert_eq!(test.df, (1, 4));
        // F(1, 4) is t(4) squared: p = 2 (1 - T4(sqrt F)), T4 in closed form,
        // 0.1477669.
        assert!((test.p - 0.147_766_9).abs() < 1e-6, "{test:?}");
    }

    #[test]
    fn brown_forsythe_needs_two_groups_of_two_with_spread() {
        assert!(brown_forsythe(&[vec![1.0, 2.0]]).is_none());
        assert!(brown_forsythe(&[vec![1.0, 2.0], vec![3.0]]).is_none());
        // A group without a finite value (a variant with no final return).
        assert!(brown_forsythe(&[vec![1.0, 2.0], vec![f64::NAN]]).is_none());
        assert!(brown_forsythe(&[vec![1.0, 2.0], vec![]]).is_none());
        assert!(brown_forsythe(&[vec![1.0, 1.0], vec![2.0, 2.0]]).is_none());
        // Equal spreads around different centres: F = 0, p = 1.
        let same = brown_forsythe(&[vec![0.0, 1.0, 2.0], vec![10.0, 11.0, 12.0]]).unwrap();
        assert!(same.statistic.abs() < 1e-12 && (same.p - 1.0).abs() < 1e-9);
    }

    #[test]
    fn the_variance_interval_holds_the_variance_and_is_reproducible() {
        let values = [1.0, 2.0, 4.0, 8.0, 16.0];
        let variance = Spread::of(&values).unwrap().variance.unwrap();
        let (low, high) = variance_interval(&values, 0.95, 2000, 7).unwrap();
        assert!(low < variance && variance < high, "{low} {variance} {high}");
        assert!(low >= 0.0);
        assert_eq!(variance_interval(&values, 0.95, 2000, 7), Some((low, high)));
        assert!(variance_interval(&[1.0], 0.95, 100, 7).is_none());
        // Equal values have no spread to resample.
        assert_eq!(variance_interval(&[3.0; 4], 0.95, 100, 7), Some((0.0, 0.0)));
    }
}
