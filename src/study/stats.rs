//! The few statistics a study report needs: mean and variance over seeds,
//! a run's final value over its last iterations, and smoothed curves.

use crate::run::MetricsRow;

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

/// The mean of `value` over the rows of the last `window` iterations that
/// have one (an iteration in which no episode ended has none).
pub(crate) fn final_mean(
    rows: &[MetricsRow],
    window: u64,
    value: impl Fn(&MetricsRow) -> Option<f64>,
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
    rows: &[MetricsRow],
    window: usize,
    value: impl Fn(&MetricsRow) -> Option<f64>,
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

#[cfg(test)]
mod tests {
    use super::*;

    fn row(iteration: u64, baseline: Option<f64>) -> MetricsRow {
        MetricsRow {
            iteration,
            env_steps: 0,
            wall_seconds: 0.0,
            episodes: usize::from(baseline.is_some()),
            baseline_return: baseline,
            total_return: None,
            episode_seconds: None,
            failure_rate: None,
            terms: Vec::new(),
            env_steps_per_second: 0.0,
            rollout_seconds: 0.0,
            env_seconds: 0.0,
            learn_seconds: 0.0,
            surrogate_loss: 0.0,
            value_loss: 0.0,
            entropy: 0.0,
            kl: 0.0,
            learning_rate: 0.0,
            action_std: 0.0,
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
        let baseline = |r: &MetricsRow| r.baseline_return;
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
    fn fixed_numbers_have_no_negative_zero() {
        assert_eq!(fixed(Some(-0.0001), 3), "0.000");
        assert_eq!(fixed(Some(-1.23456), 3), "-1.235");
        assert_eq!(fixed(None, 3), "-");
        assert_eq!(fixed(Some(f64::NAN), 2), "-");
    }
}
