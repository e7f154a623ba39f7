//! The bodies of the two reports: the bench's variant comparison and the
//! sweep's sensitivity analysis, between the common header and run table.

use std::fmt::Write;
use std::path::Path;

use super::StudyError;
use super::figures::{Group, SweepPoint, sweep_figure};
use super::report::{
    ReportInput, curves_section, final_return_table, policy_table, save, shaping_section, spread,
};
use super::stats::fixed;
use crate::check::Shaping;

/// Final returns, the policies, learning curves (Fig. 3), shaping functions (Fig. 4).
pub(crate) fn bench_body(
    input: &ReportInput,
    groups: &[Group],
    dir: &Path,
    md: &mut String,
) -> Result<(), StudyError> {
    let _ = writeln!(
        md,
        "Variants: `baseline` (the `shape` terms left out), `drs` (added directly, \
         `w R(s')`), `pbrs` (as potentials, `w (gamma_s R(s') - R(s))`).\n"
    );
    let _ = writeln!(md, "## Final baseline return\n");
    final_return_table(input, groups, "variant", md);
    let _ = writeln!(md, "## Trained policies\n");
    policy_table(input, groups, "variant", md);
    let _ = writeln!(md, "## Learning curves (Fig. 3)\n");
    curves_section(input, groups, dir, md)?;
    let _ = writeln!(md, "## Shaping functions (Fig. 4)\n");
    shaping_section(groups, input.runs, dir, md)
}

/// The sensitivity table and plot (Fig. 6), then the policies and curves per scale.
pub(crate) fn sweep_body(
    input: &ReportInput,
    groups: &[Group],
    term: &str,
    form: Shaping,
    dir: &Path,
    md: &mut String,
) -> Result<(), StudyError> {
    let weight_of = |g: &Group| {
        g.runs
            .first()
            .and_then(|r| r.weights.iter().find(|(n, _)| n == term))
            .map(|(_, w)| *w)
    };
    let _ = writeln!(
        md,
        "The weight of `{term}` in its {} form times each scale; everything else as the \
         spec has it. The weight column is the weight the runs trained with.\n",
        form.keyword()
    );
    let _ = writeln!(md, "## Sensitivity (Fig. 6)\n");
    final_return_table(input, groups, "scale", md);
    let _ = writeln!(md, "| scale | weight of `{term}` |\n|---|---|");
    for group in groups {
        let _ = writeln!(md, "| {} | {} |", group.label, fixed(weight_of(group), 4));
    }
    md.push('\n');
    let point = |f: fn(&super::collect::RunData) -> Option<f64>| -> Vec<SweepPoint> {
        groups
            .iter()
            .map(|g| SweepPoint {
                scale: scale_of(input, &g.label),
                spread: spread(g, f),
            })
            .collect()
    };
    let panels = [
        (
            "final baseline return",
            "baseline return per episode",
            point(|r| r.final_baseline),
        ),
        ("base height", "m", point(|r| Some(r.policy.mean_height))),
        (
            "robots that fell",
            "fraction",
            point(|r| Some(r.policy.fall_rate)),
        ),
    ];
    let title = format!("Sweep of {term} ({})", form.keyword());
    save(&sweep_figure(&title, &panels), dir, "sweep")?;
    let _ = writeln!(
        md,
        "![Sweep](sweep.png)\n\nMean over seeds with error bars of one standard deviation, \
         the scale on a log axis. ([SVG](sweep.svg))\n"
    );
    let _ = writeln!(md, "## Trained policies\n");
    policy_table(input, groups, "scale", md);
    let _ = writeln!(md, "## Learning curves\n");
    curves_section(input, groups, dir, md)
}

/// The scale of a group, from the plan's weight scales.
fn scale_of(input: &ReportInput, group: &str) -> f64 {
    input
        .planned
        .iter()
        .find(|r| r.group == group)
        .and_then(|r| r.weight.as_ref())
        .map_or(1.0, |w| w.scale)
}
