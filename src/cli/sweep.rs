//! `pbrsc sweep SPEC --term NAME --form direct,potential --scales ... --seeds N`:
//! one term's weight times each scale in each form, over seeds, then the
//! sensitivity report.

use super::bench::{StudyArgs, file_stem, run_study};
use super::{CliError, Io, ShapingArg};
use anyhow::anyhow;
use clap::Args;
use pbrsc_study::StudyKind;
use std::process::ExitCode;

#[derive(Args, Debug)]
pub struct SweepArgs {
    #[command(flatten)]
    pub study: StudyArgs,
    /// The term whose weight is scaled.
    #[arg(long)]
    pub term: String,
    /// The forms the term is trained in (comma-separated; both to compare
    /// their sensitivity, as the study's Fig. 6 does).
    #[arg(long, value_enum, value_delimiter = ',', required = true)]
    pub form: Vec<ShapingArg>,
    /// Factors on the term's weight in that form (comma-separated).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0.1,0.5,1,2,5,10",
        allow_negative_numbers = true
    )]
    pub scales: Vec<f64>,
}

pub fn run(args: &SweepArgs, io: &mut Io) -> Result<ExitCode, CliError> {
    let mut scales = Vec::new();
    for &scale in &args.scales {
        // Checked as the f32 the evaluator multiplies by (1e39 is infinite there).
        pbrsc_config::f32_in("--scales", scale, pbrsc_config::Interval::POSITIVE)?;
        if scales.contains(&scale) {
            return Err(anyhow!("--scales: `{scale}` is given twice"));
        }
        scales.push(scale);
    }
    let mut forms = Vec::new();
    for form in args.form.iter().map(|f| f.0) {
        if form == pbrsc_lang::Shaping::Off {
            return Err(anyhow!(
                "--form off: a sweep scales a shaping term, so its form is direct or potential"
            ));
        }
        if forms.contains(&form) {
            return Err(anyhow!("--form: `{}` is given twice", form.keyword()));
        }
        forms.push(form);
    }
    let tags: Vec<&str> = forms.iter().map(|f| f.tag()).collect();
    let default_out = format!(
        "{}-sweep-{}-{}",
        file_stem(&args.study.spec),
        args.term,
        tags.join("-")
    );
    let kind = StudyKind::Sweep {
        term: args.term.clone(),
        forms,
        scales,
    };
    run_study(&args.study, kind, &default_out, io)
}
