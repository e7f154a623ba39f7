//! The sweep's report body: the sensitivity table and plot (Fig. 6), "Against
//! the paper" (how much each form's final return moves over the scales, and
//! where the worst case is), then the policies and curves per scale.

use std::fmt::Write;
use std::path::Path;

use crate::StudyError;
use crate::analyse::Analysis;
use crate::analyse::paper::PAPER;
use crate::analyse::sweep::{Sensitivity, SweepAnalysis, WorstCell};
use crate::render::bench::scale_line;
use crate::render::figures::{SweepPanel, save, sweep_figure};
use crate::render::format::{fixed, verdict_cell};
use crate::render::tables::{curves_section, final_return_table, policy_table};

pub(super) fn body(
    analysis: &Analysis,
    sweep: &SweepAnalysis,
    dir: &Path,
    md: &mut String,
) -> Result<(), StudyError> {
    let term = &sweep.term;
    let keywords: Vec<&str> = sweep.forms.iter().map(|f| f.keyword()).collect();
    let _ = writeln!(
        md,
        "The weight of `{term}` in its {} form times each scale; everything else as the \
         spec has it. The weight column is the weight the runs trained with.\n",
        keywords.join(" and ")
    );
    let _ = writeln!(md, "## Sensitivity (Fig. 6)\n");
    final_return_table(analysis, "scale", md);
    let _ = writeln!(md, "| scale | weight of `{term}` |\n|---|---|");
    for (label, weight) in &sweep.weights {
        let _ = writeln!(md, "| {label} | {} |", fixed(*weight, 4));
    }
    md.push('\n');
    let names = [
        ("final baseline return", "baseline return per episode"),
        ("base height", "m"),
        ("robots that fell", "fraction"),
    ];
    let panels: Vec<SweepPanel> = names
        .iter()
        .zip(&sweep.panels)
        .map(|(&(name, y_label), lines)| SweepPanel {
            name,
            y_label,
            lines: lines
                .iter()
                .map(|(form, points)| (form.label().to_string(), points.as_slice()))
                .collect(),
        })
        .collect();
    let title = format!("Sweep of {term} ({})", keywords.join(", "));
    save(&sweep_figure(&title, &panels), dir, "sweep")?;
    let _ = writeln!(
        md,
        "![Sweep](sweep.png)\n\nMean over seeds with error bars of one standard deviation, \
         the scale on a log axis. ([SVG](sweep.svg))\n"
    );
    against_the_paper(analysis, sweep, md);
    let _ = writeln!(md, "## Trained policies\n");
    policy_table(analysis, "scale", md);
    let _ = writeln!(md, "## Learning curves\n");
    curves_section(analysis, dir, md)?;
    md.push_str(super::PLAN);
    md.push('\n');
    Ok(())
}

/// How much each form's final return moves over the scales (Fig. 6), and
/// for the orientation term, where the worst case is.
fn against_the_paper(analysis: &Analysis, sweep: &SweepAnalysis, md: &mut String) {
    let _ = writeln!(md, "## Against the paper\n");
    md.push_str(&scale_line(&analysis.header));
    let _ = writeln!(
        md,
        "\nThe sensitivity of a form is the range of its mean final baseline return over \
         the scales that every form has finished runs at, divided by the magnitude of its \
         mean at the nominal weight (x1). As the statistical plan says, \"far less \
         sensitive\" is reproduced when PBRS's range is the smaller and a one-way ANOVA of \
         the final return over those scales, with the seed as the unit, finds DRS's scale \
         effect (p < 0.05) and not PBRS's; a smaller range alone is the same direction, not \
         established. The worst case is compared once the highest DRS \
         weight the sweep plans has finished runs. Unconverged runs are kept: falling at \
         some weights is what sensitivity means.\n"
    );
    let _ = writeln!(
        md,
        "| finding | paper | measured | verdict |\n|---|---|---|---|"
    );
    let _ = writeln!(
        md,
        "| weight sensitivity of `{}` | {} | {} | {} |",
        sweep.term,
        PAPER.sensitivity,
        sensitivity_cell(&sweep.sensitivity.measured),
        verdict_cell(&sweep.sensitivity.verdict)
    );
    if let Some(worst) = &sweep.worst_case {
        let _ = writeln!(
            md,
            "| worst case | {} | {} | {} |",
            PAPER.worst_case,
            worst_cell(worst.measured),
            verdict_cell(&worst.verdict)
        );
    }
    md.push('\n');
}

fn sensitivity_cell(m: &Sensitivity) -> String {
    let forms: Vec<String> = m
        .forms
        .iter()
        .map(|(f, s)| format!("{} {}", f.label(), fixed(*s, 3)))
        .collect();
    let scales: Vec<String> = m.common.iter().map(|s| format!("x{s}")).collect();
    format!(
        "{} over {}",
        forms.join(", "),
        if scales.is_empty() {
            "no common scale".into()
        } else {
            scales.join(", ")
        }
    )
}

fn worst_cell(m: Option<WorstCell>) -> String {
    match m {
        None => "-".into(),
        Some((form, scale, mean)) => {
            format!(
                "lowest: {} x{scale}, {}",
                form.label(),
                fixed(Some(mean), 3)
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analyse::sweep::{sensitivity, worst_verdict};
    use crate::analyse::verdict::Verdict;
    use pbrsc_lang::check::Shaping;

    const DRS: Shaping = Shaping::Direct;
    const PBRS: Shaping = Shaping::Potential;

    #[test]
    fn sensitivity_is_compared_over_the_scales_both_forms_finished() {
        let drs = vec![(0.1, 51.5), (1.0, 52.2)];
        let pbrs = vec![(0.1, 56.9), (1.0, 58.2), (10.0, 40.0)];
        // PBRS's x10 is left out while DRS's is still training.
        let f = sensitivity(&[(DRS, drs.clone()), (PBRS, pbrs.clone())]);
        assert_eq!(
            sensitivity_cell(&f.measured),
            "DRS 0.013, PBRS 0.022 over x0.1, x1"
        );
        assert!(
            matches!(f.verdict, Verdict::NotReproduced(_)),
            "{:?}",
            f.verdict
        );
        let mut drs10 = drs.clone();
        drs10.push((10.0, 26.6));
        let f = sensitivity(&[(DRS, drs10), (PBRS, pbrs.clone())]);
        assert_eq!(
            sensitivity_cell(&f.measured),
            "DRS 0.490, PBRS 0.313 over x0.1, x1, x10"
        );
        assert!(
            matches!(&f.verdict, Verdict::Reproduced(why) if why == "PBRS 1.6x less sensitive"),
            "{:?}",
            f.verdict
        );
        // No nominal weight in common: nothing to divide by.
        let f = sensitivity(&[(DRS, vec![(0.1, 51.5)]), (PBRS, pbrs.clone())]);
        assert!(
            matches!(&f.verdict, Verdict::NotComparable(why) if why.contains("in common")),
            "{:?}",
            f.verdict
        );
        let f = sensitivity(&[(PBRS, pbrs)]);
        assert_eq!(
            sensitivity_cell(&f.measured),
            "PBRS 0.313 over x0.1, x1, x10"
        );
        assert!(
            matches!(&f.verdict, Verdict::NotComparable(why) if why.contains("one form")),
            "{:?}",
            f.verdict
        );
    }

    #[test]
    fn the_worst_case_needs_the_planned_highest_drs_weight() {
        let done = [(DRS, 0.1, 51.5), (DRS, 1.0, 52.2), (PBRS, 1.0, 58.2)];
        // x10 planned but not finished: the lowest of the rest is not the worst case.
        let f = worst_verdict(&done, Some(10.0));
        assert_eq!(worst_cell(f.measured), "lowest: DRS x0.1, 51.500");
        assert!(
            matches!(&f.verdict, Verdict::NotComparable(why) if why.contains("(x10) has no finished runs")),
            "{:?}",
            f.verdict
        );
        let mut all = done.to_vec();
        all.extend([(DRS, 10.0, 26.6), (PBRS, 10.0, 55.1)]);
        let f = worst_verdict(&all, Some(10.0));
        assert_eq!(worst_cell(f.measured), "lowest: DRS x10, 26.600");
        assert!(
            matches!(f.verdict, Verdict::Reproduced(_)),
            "{:?}",
            f.verdict
        );
        // The lowest elsewhere is a finding against the paper.
        all[3].2 = 56.0;
        let f = worst_verdict(&all, Some(10.0));
        assert!(
            matches!(&f.verdict, Verdict::NotReproduced(why) if why == "the lowest return is DRS x0.1"),
            "{:?}",
            f.verdict
        );
        // A sweep that never goes above the nominal weight cannot show it.
        let f = worst_verdict(&done, Some(1.0));
        assert!(
            matches!(f.verdict, Verdict::NotComparable(_)),
            "{:?}",
            f.verdict
        );
        let f = worst_verdict(&[], Some(10.0));
        assert_eq!(worst_cell(f.measured), "-");
        assert!(
            matches!(f.verdict, Verdict::NotComparable(_)),
            "{:?}",
            f.verdict
        );
    }
}
