//! The bench's report body: final returns, the policies, the commands at
//! the limits (Fig. 5), learning curves (Fig. 3), the shaping rewards during
//! training and the shaping functions (Fig. 4), and "Against the paper",
//! each finding's cells written from its values.

use std::fmt::Write;
use std::path::Path;

use crate::StudyError;
use crate::analyse::bench::{
    BenchFindings, CONVERGED_FAILURE_RATE, Convergence, REACHES, RESAMPLES, Reach, ShapingTerm,
    VarianceMeasured,
};
use crate::analyse::paper::PAPER;
use crate::analyse::planned::{CONVERGED_SHARE, PlannedTest};
use crate::analyse::shaping::{
    CENTRED_FRACTION, FIG4_ITERATION, Pooled, QUICK_FRACTION, REACHED, TrainingTerm,
};
use crate::analyse::stats::SIGNIFICANCE;
use crate::analyse::tables::{LimitRow, PolicyFunctions, TrainingTable};
use crate::analyse::turns::TurnFalls;
use crate::analyse::verdict::Verdict;
use crate::analyse::{Analysis, BenchAnalysis, Header};
use crate::render::figures::{save, shaping_distributions, shaping_training};
use crate::render::format::{counted, fixed, mean_std, verdict_cell};
use crate::render::tables::{curves_section, final_return_table, policy_table};
use pbrsc_lang::check::Shaping;

pub(super) fn body(
    analysis: &Analysis,
    bench: &BenchAnalysis,
    dir: &Path,
    md: &mut String,
) -> Result<(), StudyError> {
    let _ = writeln!(
        md,
        "Variants: `baseline` (the `shape` terms left out), `drs` (added directly, \
         `w R(s')`), `pbrs` (as potentials, `w (gamma_s R(s') - R(s))`).\n"
    );
    let _ = writeln!(md, "## Final baseline return\n");
    final_return_table(analysis, "variant", md);
    let _ = writeln!(md, "## Trained policies\n");
    policy_table(analysis, "variant", md);
    let _ = writeln!(md, "## Commands at the limits (Fig. 5)\n");
    limits_table(&bench.limits, md);
    let _ = writeln!(md, "## Learning curves (Fig. 3)\n");
    curves_section(analysis, dir, md)?;
    let _ = writeln!(md, "## Shaping rewards during training (Fig. 4)\n");
    training_section(&bench.training, analysis.smooth, dir, md)?;
    let _ = writeln!(md, "## Shaping functions under the final policies\n");
    functions_section(&bench.functions, dir, md)?;
    planned_section(&bench.findings.planned, md);
    against_the_paper(analysis, bench, md);
    md.push('\n');
    md.push_str(super::PLAN);
    Ok(())
}

/// The plan's tests: per-variant figures, the test over the three, the
/// pairs (Holm-corrected), the size, the power, the verdict.
fn planned_section(tests: &[PlannedTest], md: &mut String) {
    let _ = writeln!(
        md,
        "## The planned tests

As the statistical plan (at the end) fixes them: the seed is the \
         unit; one-sided tests in the paper's direction; PBRS against DRS and against the \
         baseline, Holm-corrected; level {SIGNIFICANCE}. Converged means the smoothed baseline \
         return first reaching {:.0} % of the run's final value.\n",
        CONVERGED_SHARE * 100.0
    );
    let _ = writeln!(
        md,
        "| finding | per variant: mean ± std (seeds) | over the three | PBRS against (Holm) | size | power | verdict |\n|---|---|---|---|---|---|---|"
    );
    for t in tests {
        let variants: Vec<String> = (t.per_variant.iter())
            .map(|(v, s)| match s {
                Some(s) => format!(
                    "{} {} ± {} ({})",
                    v.label(),
                    fixed(Some(s.mean), 3),
                    fixed(s.std(), 3),
                    s.n
                ),
                None => format!("{} -", v.label()),
            })
            .collect();
        let omnibus = t.omnibus.map_or("-".into(), |o| format!("p = {:.3}", o.p));
        let pairs: Vec<String> = (t.pairs.iter())
            .map(|p| match (p.test, p.adjusted) {
                (Some(x), Some(q)) => {
                    format!("{}: {:.3} (p {:.3})", p.other.label(), x.statistic, q)
                }
                _ => format!("{}: -", p.other.label()),
            })
            .collect();
        let size = t
            .size
            .map_or("-".into(), |s| format!("{:+.1} % of DRS", s * 100.0));
        let power: Vec<String> = (t.power.iter())
            .map(|(effect, p)| format!("{} at {effect}", fixed(*p, 2)))
            .collect();
        let _ = writeln!(
            md,
            "| {} | {} | {omnibus} | {} | {size} | {} | {} |",
            t.finding,
            variants.join("; "),
            pairs.join("; "),
            power.join("; "),
            verdict_cell(&t.verdict)
        );
    }
    md.push('\n');
}

/// The commands at the limits of the training ranges: one row per group and probe.
fn limits_table(rows: &[LimitRow], md: &mut String) {
    let _ = writeln!(
        md,
        "Each run's final policy played at fixed commands at the edges of the ranges it \
         trained on (the top forward speed; the largest yaw rate each way at half that \
         speed; and the paper's reach, {} m/s with {} rad/s, where those ranges hold it), \
         on the robots and for the time above. Mean ± std over seeds:\n",
        PAPER.reach[0], PAPER.reach[2]
    );
    let _ = writeln!(
        md,
        "| group | probe | command (v_x, yaw) | v_x (m/s) | yaw rate (rad/s) | robots that fell |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    for row in rows {
        let _ = writeln!(
            md,
            "| {} | {} | {:.2} m/s, {:.2} rad/s | {} | {} | {} % |",
            row.group,
            row.probe,
            row.command[0],
            row.command[2],
            mean_std(row.vx, 3),
            mean_std(row.yaw_rate, 3),
            mean_std(row.fall_pct, 1),
        );
    }
    md.push('\n');
}

fn pooled_cell(p: Option<Pooled>) -> String {
    p.map_or("-".into(), |p| {
        format!("{} ± {}", fixed(Some(p.mean), 4), fixed(Some(p.std), 4))
    })
}

/// The shaping rewards during training: what was logged, the table, the figure.
fn training_section(
    table: &TrainingTable,
    smooth: usize,
    dir: &Path,
    md: &mut String,
) -> Result<(), StudyError> {
    if table.terms.is_empty() {
        let _ = writeln!(
            md,
            "No run logged its shaping terms' per-step rewards (a spec without shaping terms, \
             or runs trained by a pbrsc that did not log them).\n"
        );
        return Ok(());
    }
    let _ = writeln!(
        md,
        "The per-step shaping reward each variant trained on (its weight and form applied: \
         `w dt R(s')` under DRS, `w (R(s') - R(s))` under PBRS), over all robots' steps of \
         each iteration, seeds pooled. Mean ± std of the distribution over all of training, \
         its first and last tenth, at iteration {} (where the paper's Fig. 4 shows it), \
         and the iteration from which its (smoothed) mean stays within 10 % of its final \
         level:\n",
        FIG4_ITERATION
    );
    let _ = writeln!(
        md,
        "| variant | term | runs | whole training | first tenth | last tenth | at iteration {FIG4_ITERATION} | at 90 % of final from |\n\
         |---|---|---|---|---|---|---|---|"
    );
    for (group, term, s) in &table.rows {
        let _ = writeln!(
            md,
            "| {group} | {term} | {} | {} | {} | {} | {} | {} |",
            s.runs,
            pooled_cell(s.whole),
            pooled_cell(s.early),
            pooled_cell(s.late),
            pooled_cell(s.at_fig4),
            fixed(s.reached, 0)
        );
    }
    save(
        &shaping_training("Shaping rewards during training", &table.curves),
        dir,
        "shaping_training",
    )?;
    let _ = writeln!(
        md,
        "\n![Shaping rewards during training](shaping_training.png)\n\nThe mean with a band of \
         one standard deviation of the per-step distribution (not of the seeds), each point \
         pooling every run's last {smooth} iteration(s). ([SVG](shaping_training.svg))\n"
    );
    Ok(())
}

/// Fig. 4 and its table: the shaping functions under each group's policies.
fn functions_section(
    functions: &PolicyFunctions,
    dir: &Path,
    md: &mut String,
) -> Result<(), StudyError> {
    if functions.terms.is_empty() {
        let _ = writeln!(md, "The spec has no shaping terms to show.\n");
        return Ok(());
    }
    let its: Vec<String> = functions.iterations.iter().map(u64::to_string).collect();
    let _ = writeln!(
        md,
        "The per-step values of each shaping function R(s) (its expression, without its \
         weight) under each variant's policy at iteration {}, every step of every robot and \
         seed pooled (played as above). They are measured with a probe program, the spec \
         with every `shape` term direct, so the baseline's policy is measured too. \
         Mean ± std of the values:\n",
        its.join(", ")
    );
    let _ = writeln!(md, "| variant | {} |", functions.terms.join(" | "));
    let _ = writeln!(md, "|---|{}", "---|".repeat(functions.terms.len()));
    for (label, spreads) in &functions.cells {
        let cells: Vec<String> = spreads.iter().map(|s| mean_std(*s, 3)).collect();
        let _ = writeln!(md, "| {label} | {} |", cells.join(" | "));
    }
    save(
        &shaping_distributions("Shaping functions", &functions.histograms),
        dir,
        "shaping_terms",
    )?;
    let _ = writeln!(
        md,
        "\n![Shaping functions](shaping_terms.png)\n\n([SVG](shaping_terms.svg))\n"
    );
    Ok(())
}

/// "Scale: the paper ...; here ..." for both reports' "Against the paper".
pub(super) fn scale_line(h: &Header) -> String {
    let per_run = |envs: usize, iterations: u64, steps: usize| {
        envs as f64 * iterations as f64 * steps as f64 / 1e6
    };
    format!(
        "Scale: the paper {} seeds per variant, {} robots, {} iterations of {} steps ({:.1}M \
         steps per run); here {}, {} robots, {} iterations of {} steps ({:.1}M steps per run).\n",
        PAPER.seeds,
        PAPER.envs,
        PAPER.iterations,
        PAPER.steps,
        per_run(PAPER.envs, PAPER.iterations, PAPER.steps),
        counted(h.seeds.len(), "seed"),
        h.n_envs,
        h.target,
        h.steps,
        per_run(h.n_envs, h.target, h.steps),
    )
}

/// The bench's section: each finding's paper, measured and verdict cells.
fn against_the_paper(analysis: &Analysis, bench: &BenchAnalysis, md: &mut String) {
    let f = &bench.findings;
    let _ = writeln!(md, "## Against the paper\n");
    md.push_str(&scale_line(&analysis.header));
    let _ = writeln!(
        md,
        "\nA run counts as converged when its training failure rate over the final {} \
         iteration(s) is below {:.0} %. A finding is compared only if every DRS and PBRS run \
         converged; a baseline that did not is left out of the variance finding and counts \
         as converging last. Not converged: {}.\n",
        analysis.window,
        CONVERGED_FAILURE_RATE * 100.0,
        if f.unconverged.is_empty() {
            "none".to_string()
        } else {
            f.unconverged.join(", ")
        }
    );
    let _ = writeln!(
        md,
        "| finding | paper | measured | verdict |\n|---|---|---|---|"
    );
    for (finding, paper, measured, verdict) in finding_rows(f) {
        let _ = writeln!(
            md,
            "| {finding} | {paper} | {measured} | {} |",
            verdict_cell(verdict)
        );
    }
    md.push_str(&rules());
}

/// Each finding's row: its name, the paper's cell, the measured cell, the verdict.
fn finding_rows(f: &BenchFindings) -> [(&'static str, String, String, &Verdict); 7] {
    [
        (
            "variance of the final baseline return over seeds",
            paper_variance(),
            variance_cell(&f.variance.measured),
            &f.variance.verdict,
        ),
        (
            "convergence",
            PAPER.convergence.to_string(),
            convergence_cell(&f.convergence.measured),
            &f.convergence.verdict,
        ),
        (
            "mean base height",
            paper_height(),
            height_cell(&f.height.measured),
            &f.height.verdict,
        ),
        (
            "falls in fast turns",
            PAPER.fast_turns.to_string(),
            turns_cell(&f.fast_turns.measured),
            &f.fast_turns.verdict,
        ),
        (
            "shaping rewards during training",
            PAPER.shaping_training.to_string(),
            training_cell(f.shaping_training.measured.as_deref()),
            &f.shaping_training.verdict,
        ),
        (
            "shaping functions under the policies",
            PAPER.shaping_functions.to_string(),
            functions_cell(&f.shaping_functions.measured),
            &f.shaping_functions.verdict,
        ),
        (
            "commanded limits reached",
            paper_reach(),
            reach_cell(&f.reach.measured),
            &f.reach.verdict,
        ),
    ]
}

/// The paragraph under the bench's table: the rule behind every verdict.
fn rules() -> String {
    format!(
        "\nRules: variance and convergence, by the statistical plan's tests (the planned \
         tests above; the variance intervals are 95 % percentile bootstraps of {RESAMPLES} \
         resamples, the iteration from which the failure rate stays below {:.0} % is shown \
         beside them); height, when PBRS stands higher than DRS by a one-sided Welch t over \
         seeds at p < {SIGNIFICANCE} (the direction alone: same direction, not established); fast \
         turns, when the baseline's runs fall more often than both shaped variants' in the \
         fast-turn probes, by one-sided Welch t tests over seeds, Holm-corrected, at \
         p < {SIGNIFICANCE} (the pooled robots are shown); {}; shaping functions, when under DRS every shaping function \
         has a higher mean and a smaller spread than under PBRS (DRS maximises its terms, \
         PBRS leaves them free to move); limits reached, when every variant played at the \
         paper's reach keeps {:.0} % of its speed and of its yaw rate.\n\n",
        CONVERGED_FAILURE_RATE * 100.0,
        training_rule(),
        REACHES * 100.0
    )
}

/// The rule of the shaping rewards during training, for the rules line.
fn training_rule() -> String {
    format!(
        "shaping rewards during training, when for every shaping term PBRS's per-step reward \
         over all of training has a mean closer to zero than {:.0} % of its standard deviation, and \
         DRS's (smoothed) mean stays within 10 % of its final level from the first {:.0} % of \
         the iterations on, at {:.0} % of its peak or more",
        CENTRED_FRACTION * 100.0,
        QUICK_FRACTION * 100.0,
        REACHED * 100.0
    )
}

fn paper_variance() -> String {
    let paper: Vec<String> = PAPER
        .variance
        .iter()
        .map(|(v, x)| format!("{} {x}", v.label()))
        .collect();
    format!("{} (PBRS least variable)", paper.join(", "))
}

fn paper_height() -> String {
    let paper: Vec<String> = PAPER
        .height
        .iter()
        .map(|(v, x)| format!("{} {x} m", v.label()))
        .collect();
    // The spec's target is the code's 0.62 m, the paper's text 0.60 m.
    format!(
        "{} (PBRS higher; the paper's target 0.60 m, the code's and these runs' 0.62 m)",
        paper.join(", ")
    )
}

fn paper_reach() -> String {
    let [vx, _, yaw] = PAPER.reach.map(f64::from);
    format!("about {vx} m/s forward and {yaw} rad/s yaw")
}

fn variance_cell(m: &VarianceMeasured) -> String {
    let mut cells = Vec::new();
    for (v, variance) in &m.left_out {
        cells.push(format!(
            "{} {} (not converged, left out)",
            v.label(),
            fixed(*variance, 3)
        ));
    }
    for (v, variance, interval) in &m.compared {
        let interval = interval.map_or(String::new(), |(lo, hi)| {
            format!(" [{}, {}]", fixed(Some(lo), 3), fixed(Some(hi), 3))
        });
        cells.push(format!("{} {}{interval}", v.label(), fixed(*variance, 3)));
    }
    let test = m.test.map_or(
        "no test of equal variances (it needs the deviations from each variant's \
         median to spread, so three seeds or more)"
            .to_string(),
        |t| {
            format!(
                "Brown-Forsythe F({}, {}) = {:.2}, p = {:.3}",
                t.df.0, t.df.1, t.statistic, t.p
            )
        },
    );
    format!("{}; {test}", cells.join(", "))
}

fn convergence_cell(m: &[Convergence]) -> String {
    let cells: Vec<String> = m
        .iter()
        .map(|c| {
            let from = match c.mean_at {
                Some(_) => format!("from iteration {}", fixed(c.mean_at, 0)),
                None => format!(
                    "{} of {} runs whose smoothed failure rate ends above {:.0} %",
                    c.runs - c.converged,
                    c.runs,
                    CONVERGED_FAILURE_RATE * 100.0
                ),
            };
            format!(
                "{} {from}, final {}",
                c.variant.label(),
                fixed(c.mean_final, 3)
            )
        })
        .collect();
    cells.join("; ")
}

fn height_cell(m: &[(Shaping, Option<f64>)]) -> String {
    let cells: Vec<String> = m
        .iter()
        .map(|(v, h)| format!("{} {} m", v.label(), fixed(*h, 3)))
        .collect();
    cells.join(", ")
}

fn turns_cell(m: &[(Shaping, Option<TurnFalls>)]) -> String {
    let cells: Vec<String> = m
        .iter()
        .map(|(v, f)| match f {
            Some((fell, n)) => {
                let share = 100.0 * *fell as f64 / *n as f64;
                format!("{} {share:.1} % ({fell} of {n})", v.label())
            }
            None => format!("{} -", v.label()),
        })
        .collect();
    cells.join(", ")
}

fn training_cell(m: Option<&[TrainingTerm]>) -> String {
    let Some(terms) = m else {
        return "-".into();
    };
    let cells: Vec<String> = terms
        .iter()
        .map(|t| {
            let (pw, d) = (t.pbrs.whole, &t.drs);
            format!(
                "`{}` PBRS {} ± {}; DRS at 90 % of final from iteration {} of {}, final {} \
                 (peak {})",
                t.term,
                fixed(pw.map(|p| p.mean), 4),
                fixed(pw.map(|p| p.std), 4),
                fixed(d.reached, 0),
                d.last_iteration,
                fixed(d.late.map(|p| p.mean), 4),
                fixed(d.peak, 4)
            )
        })
        .collect();
    cells.join("; ")
}

fn functions_cell(m: &[ShapingTerm]) -> String {
    let cells: Vec<String> = m
        .iter()
        .map(|t| {
            format!(
                "`{}` DRS {:.3} ± {:.3}, PBRS {:.3} ± {:.3}",
                t.term, t.drs.0, t.drs.1, t.pbrs.0, t.pbrs.1
            )
        })
        .collect();
    cells.join("; ")
}

fn reach_cell(m: &[Reach]) -> String {
    if m.is_empty() {
        return "-".into();
    }
    let cells: Vec<String> = m
        .iter()
        .map(|r| {
            format!(
                "{} {:.2} m/s, {:.2} rad/s ({} % of its robots fell)",
                r.variant.label(),
                r.vx,
                r.yaw,
                fixed(r.fall_pct, 1)
            )
        })
        .collect();
    cells.join("; ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analyse::bench::bench_findings;
    use crate::analyse::fixtures::{converging, three_variants, turning, variant_groups};

    #[test]
    fn the_variance_cell_shows_a_baseline_left_out_first() {
        let runs = three_variants();
        let findings = bench_findings(&variant_groups(&runs), 1, 1);
        let cell = variance_cell(&findings.variance.measured);
        assert!(
            cell.starts_with("baseline 25.000 (not converged, left out), DRS 1.000 ["),
            "{cell}"
        );
    }

    #[test]
    fn the_convergence_cell_says_which_curves_end_above_the_threshold() {
        let runs = converging();
        let findings = bench_findings(&variant_groups(&runs), 1, 1);
        assert_eq!(
            convergence_cell(&findings.convergence.measured),
            "baseline 1 of 2 runs whose smoothed failure rate ends above 10 %, final 51.000; \
             DRS from iteration 3, final 53.000; PBRS from iteration 2, final 57.000"
        );
    }

    #[test]
    fn the_fast_turn_cell_counts_robots() {
        let runs = turning([(1, 1), (1, 0), (0, 0)]);
        let findings = bench_findings(&variant_groups(&runs), 1, 1);
        let cell = turns_cell(&findings.fast_turns.measured);
        assert_eq!(
            cell,
            "baseline 6.2 % (4 of 64), DRS 3.1 % (2 of 64), PBRS 0.0 % (0 of 64)"
        );
    }
}
