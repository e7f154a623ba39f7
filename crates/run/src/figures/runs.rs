//! Learning curves of training runs: the baseline return over iterations,
//! env steps and wall time, the total return, failure rate and episode
//! length, and every reward term's mean return per episode; each as the mean
//! and a band of one standard deviation over the runs of one variant.
//!
//! Smoothing: an iteration's figures are means over the episodes that ended
//! in it, a handful early on and none in some iterations. Each run's curve
//! is therefore an episode-weighted, centred moving mean over a window of
//! iterations (about a twentieth of the run, odd, at most 51): the mean over
//! every episode that ended in the window. A failure rate smoothed so is the
//! fraction of the window's episodes that failed. The figures say the window.

use crate::MetricsRow;
use pbrsc_lang::Shaping;
use pbrsc_plot::{Figure, Panel, Series, mean_band};

/// One run's metrics, with the variant it is grouped under.
#[derive(Clone, Debug)]
pub struct RunCurves {
    /// The run folder, for labels and messages.
    pub name: String,
    /// Runs with the same variant are averaged together.
    pub variant: String,
    pub rows: Vec<MetricsRow>,
    /// Every reward term, with whether it is a baseline term.
    pub terms: Vec<(String, bool)>,
}

/// The same colour for a variant in every figure, whatever the order of the runs.
fn variant_colour(variant: &str, index: usize) -> usize {
    match Shaping::ALL.iter().position(|s| s.label() == variant) {
        // PBRS, DRS, baseline: the palette's first three colours.
        Some(at) => 2 - at,
        None => 3 + index,
    }
}

/// The moving-mean window for runs of up to `iterations` iterations: odd,
/// about a twentieth of the run, at most 51.
pub fn smoothing_window(iterations: usize) -> usize {
    2 * (iterations / 40).min(25) + 1
}

fn smoothing_note(window: usize) -> String {
    if window == 1 {
        "each iteration's episodes alone (no smoothing)".to_string()
    } else {
        format!("episode-weighted moving mean over {window} iterations")
    }
}

/// The centred, episode-weighted moving mean of `values` (weights: episodes
/// per iteration) over `window` entries; NaN where the window has no episode.
pub fn smooth(values: &[(usize, Option<f64>)], window: usize) -> Vec<f64> {
    let half = window / 2;
    (0..values.len())
        .map(|i| {
            let lo = i.saturating_sub(half);
            let hi = (i + half + 1).min(values.len());
            let (mut sum, mut weight) = (0.0, 0.0);
            for &(episodes, value) in &values[lo..hi] {
                if let Some(v) = value.filter(|v| v.is_finite() && episodes > 0) {
                    sum += episodes as f64 * v;
                    weight += episodes as f64;
                }
            }
            if weight > 0.0 { sum / weight } else { f64::NAN }
        })
        .collect()
}

/// Which x a curve is drawn over.
#[derive(Clone, Copy)]
enum Axis {
    Iteration,
    EnvSteps,
    WallMinutes,
}

impl Axis {
    fn of(self, row: &MetricsRow) -> f64 {
        match self {
            Axis::Iteration => row.iteration as f64,
            Axis::EnvSteps => row.env_steps as f64 / 1e6,
            Axis::WallMinutes => row.wall_seconds / 60.0,
        }
    }

    fn label(self) -> &'static str {
        match self {
            Axis::Iteration => "iteration",
            Axis::EnvSteps => "env steps (millions)",
            Axis::WallMinutes => "wall-clock time (min)",
        }
    }
}

/// Runs grouped by variant, in order of first appearance.
fn groups(runs: &[RunCurves]) -> Vec<(&str, Vec<&RunCurves>)> {
    let mut groups: Vec<(&str, Vec<&RunCurves>)> = Vec::new();
    for run in runs {
        match groups.iter_mut().find(|(v, _)| *v == run.variant) {
            Some((_, members)) => members.push(run),
            None => groups.push((&run.variant, vec![run])),
        }
    }
    groups
}

/// One series per variant: the mean over its runs of `metric`, smoothed per
/// run, over `axis`, with its band; runs are aligned by iteration and cut
/// to the shortest.
fn variant_series(
    runs: &[RunCurves],
    window: usize,
    axis: Axis,
    metric: &dyn Fn(&MetricsRow) -> Option<f64>,
) -> Vec<Series> {
    groups(runs)
        .into_iter()
        .enumerate()
        .map(|(index, (variant, members))| {
            let curves: Vec<Vec<(f64, f64)>> = members
                .iter()
                .map(|run| {
                    let values: Vec<(usize, Option<f64>)> =
                        run.rows.iter().map(|r| (r.episodes, metric(r))).collect();
                    let smoothed = smooth(&values, window);
                    run.rows.iter().map(|r| axis.of(r)).zip(smoothed).collect()
                })
                .collect();
            let (mean, band) = mean_band(&curves);
            let mut label = match members.len() {
                1 => format!("{variant} (1 run)"),
                n => format!("{variant} ({n} runs)"),
            };
            // Kept in the legend, so a variant is never silently missing.
            if mean.is_empty() {
                label.push_str(": no value yet");
            }
            Series::new(label, mean)
                .with_band(band)
                .coloured(variant_colour(variant, index))
        })
        .collect()
}

fn panel(
    runs: &[RunCurves],
    window: usize,
    title: &str,
    y_label: &str,
    axis: Axis,
    metric: &dyn Fn(&MetricsRow) -> Option<f64>,
) -> Panel {
    let mut panel = Panel::lines(title, axis.label(), y_label);
    panel.series = variant_series(runs, window, axis, metric);
    panel
}

fn longest(runs: &[RunCurves]) -> usize {
    runs.iter().map(|r| r.rows.len()).max().unwrap_or(0)
}

/// Baseline return over iterations, env steps and wall time; total return,
/// failure rate and episode length over iterations.
pub fn learning_figure(runs: &[RunCurves]) -> Figure {
    let window = smoothing_window(longest(runs));
    let baseline = |r: &MetricsRow| r.baseline_return;
    let baseline_over = |axis| {
        panel(
            runs,
            window,
            "baseline return",
            "return per episode",
            axis,
            &baseline,
        )
    };
    let panels = [
        baseline_over(Axis::Iteration),
        baseline_over(Axis::EnvSteps),
        baseline_over(Axis::WallMinutes),
        panel(
            runs,
            window,
            "total return (shaping included)",
            "return per episode",
            Axis::Iteration,
            &|r| r.total_return,
        ),
        panel(
            runs,
            window,
            "failure rate",
            "episodes that ended in a fall (%)",
            Axis::Iteration,
            &|r| r.failure_rate.map(|f| 100.0 * f),
        ),
        panel(runs, window, "episode length", "s", Axis::Iteration, &|r| {
            r.episode_seconds
        }),
    ];
    let mut figure = Figure::new(
        format!(
            "learning curves: mean ± 1 std over the runs of each variant; {}",
            smoothing_note(window)
        ),
        3,
    );
    figure.panels = panels.into();
    figure
}

/// Every term of every run, in the first run's order, then new ones as they come.
fn all_terms(runs: &[RunCurves]) -> Vec<(String, bool)> {
    let mut terms: Vec<(String, bool)> = Vec::new();
    for run in runs {
        for term in &run.terms {
            if !terms.iter().any(|(n, _)| *n == term.0) {
                terms.push(term.clone());
            }
        }
    }
    terms
}

/// One panel per reward term: its mean return per episode over iterations.
pub fn term_figure(runs: &[RunCurves]) -> Figure {
    let window = smoothing_window(longest(runs));
    let mut figure = Figure::new(
        format!(
            "reward terms: mean return per episode; mean ± 1 std over runs; {}",
            smoothing_note(window)
        ),
        4,
    );
    figure.panel_size = (480, 320);
    for (name, baseline) in all_terms(runs) {
        let kind = if baseline { "baseline" } else { "shaping" };
        let having: Vec<RunCurves> = runs
            .iter()
            .filter(|r| r.terms.iter().any(|(n, _)| *n == name))
            .cloned()
            .collect();
        let title = format!("{name} ({kind})");
        figure.panels.push(panel(
            &having,
            window,
            &title,
            "return per episode",
            Axis::Iteration,
            &|r| r.term(&name),
        ));
    }
    figure
}

/// A variant's figures at the end of its runs.
#[derive(Clone, Debug, PartialEq)]
pub struct VariantSummary {
    pub variant: String,
    pub runs: usize,
    /// Iterations every run of the variant has (the curves' length).
    pub iterations: u64,
    /// The smoothed baseline return at the last common iteration: mean and std over runs.
    pub final_baseline_return: Option<(f64, f64)>,
    /// The smoothed failure rate there, mean over runs.
    pub final_failure_rate: Option<f64>,
}

/// Per variant: the last point of the baseline-return and failure-rate curves.
pub fn summarize(runs: &[RunCurves]) -> Vec<VariantSummary> {
    let window = smoothing_window(longest(runs));
    let last = |metric: &dyn Fn(&MetricsRow) -> Option<f64>, members: &[RunCurves]| {
        let series = variant_series(members, window, Axis::Iteration, metric);
        series.first().and_then(|s| {
            let (i, &(_, mean)) = s.points.iter().enumerate().next_back()?;
            let (_, lo, hi) = s.band[i];
            Some((mean, (hi - lo) / 2.0))
        })
    };
    groups(runs)
        .into_iter()
        .map(|(variant, members)| {
            let members: Vec<RunCurves> = members.into_iter().cloned().collect();
            let iterations = members
                .iter()
                .map(|r| r.rows.last().map_or(0, |row| row.iteration))
                .min()
                .unwrap_or(0);
            VariantSummary {
                variant: variant.to_string(),
                runs: members.len(),
                iterations,
                final_baseline_return: last(&|r| r.baseline_return, &members),
                final_failure_rate: last(&|r| r.failure_rate, &members).map(|(m, _)| m),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(iteration: u64, episodes: usize, baseline: Option<f64>) -> MetricsRow {
        MetricsRow {
            iteration,
            env_steps: iteration * 100,
            wall_seconds: iteration as f64 * 6.0,
            episodes,
            baseline_return: baseline,
            total_return: baseline.map(|b| b + 1.0),
            episode_seconds: baseline.map(|_| 2.0),
            failure_rate: baseline.map(|_| 0.5),
            terms: vec![("lin_vel".into(), baseline)],
            step_terms: Vec::new(),
            weights: Vec::new(),
            constants: Vec::new(),
            env_steps_per_second: 1.0,
            rollout_seconds: 1.0,
            env_seconds: 1.0,
            learn_seconds: 1.0,
            surrogate_loss: 0.0,
            value_loss: 0.0,
            entropy: 0.0,
            kl: 0.0,
            learning_rate: 1e-3,
            action_std: 1.0,
        }
    }

    fn run(name: &str, variant: &str, baselines: &[Option<f64>]) -> RunCurves {
        RunCurves {
            name: name.into(),
            variant: variant.into(),
            rows: baselines
                .iter()
                .enumerate()
                .map(|(i, b)| row(i as u64 + 1, usize::from(b.is_some()) * 2, *b))
                .collect(),
            terms: vec![("lin_vel".into(), true)],
        }
    }

    #[test]
    fn smoothing_weights_iterations_by_their_episodes_and_skips_empty_ones() {
        let values = [(1, Some(0.0)), (3, Some(4.0)), (0, None), (2, Some(1.0))];
        let smoothed = smooth(&values, 3);
        assert_eq!(smoothed[0], 3.0); // (1*0 + 3*4) / 4
        assert_eq!(smoothed[1], 3.0); // (0 + 12) / 4, the empty iteration adds nothing
        assert_eq!(smoothed[2], (12.0 + 2.0) / 5.0);
        assert_eq!(smoothed[3], 1.0);
        assert!(smooth(&[(0, None)], 3)[0].is_nan());
        assert_eq!(smooth(&values, 1)[1], 4.0);
    }

    #[test]
    fn the_window_grows_with_the_run_and_stays_odd() {
        assert_eq!(smoothing_window(2), 1);
        assert_eq!(smoothing_window(100), 5);
        assert_eq!(smoothing_window(1000), 51);
        assert_eq!(smoothing_window(100_000), 51);
    }

    #[test]
    fn runs_of_a_variant_are_averaged_and_variants_kept_apart() {
        let runs = [
            run("a", "PBRS", &[Some(1.0), Some(3.0)]),
            run("b", "PBRS", &[Some(3.0), Some(5.0)]),
            run("c", "DRS", &[None, Some(-1.0)]),
        ];
        let figure = learning_figure(&runs);
        let first = &figure.panels[0];
        assert_eq!(first.series.len(), 2);
        assert_eq!(first.series[0].label, "PBRS (2 runs)");
        assert_eq!(first.series[0].points, vec![(1.0, 2.0), (2.0, 4.0)]);
        assert_eq!(first.series[0].band[0], (1.0, 1.0, 3.0));
        // DRS had no episode in its first iteration: its curve starts at the second.
        assert_eq!(first.series[1].points, vec![(2.0, -1.0)]);
        assert_eq!(first.series[1].colour, 1);
        // Over env steps (millions) and wall minutes, the same values.
        assert_eq!(figure.panels[1].series[0].points[1], (200.0 / 1e6, 4.0));
        assert_eq!(figure.panels[2].series[0].points[1], (0.2, 4.0));
        assert_eq!(figure.panels[4].series[0].points[0], (1.0, 50.0));
        assert!(figure.title.contains("no smoothing"));
        let summary = summarize(&runs);
        assert_eq!(summary[0].final_baseline_return, Some((4.0, 1.0)));
        assert_eq!(summary[1].final_failure_rate, Some(0.5));
        assert_eq!(summary[1].iterations, 2);
    }

    #[test]
    fn a_variant_without_values_stays_in_the_legend() {
        let runs = [
            run("a", "PBRS", &[Some(1.0)]),
            run("b", "DRS", &[None, None]),
        ];
        let series = &learning_figure(&runs).panels[0].series;
        assert_eq!(series[1].label, "DRS (1 run): no value yet");
        assert!(series[1].points.is_empty());
        assert_eq!(summarize(&runs)[1].final_baseline_return, None);
    }

    #[test]
    fn every_term_gets_a_panel_marked_baseline_or_shaping() {
        let mut shaped = run("a", "PBRS", &[Some(1.0)]);
        shaped.terms.push(("height".into(), false));
        shaped.rows[0].terms.push(("height".into(), Some(0.25)));
        let plain = run("b", "baseline", &[Some(2.0)]);
        let figure = term_figure(&[shaped, plain]);
        let titles: Vec<&str> = figure.panels.iter().map(|p| p.title.as_str()).collect();
        assert_eq!(titles, ["lin_vel (baseline)", "height (shaping)"]);
        assert_eq!(figure.panels[0].series.len(), 2);
        assert_eq!(figure.panels[1].series.len(), 1);
        assert_eq!(figure.panels[1].series[0].points, vec![(1.0, 0.25)]);
    }
}
