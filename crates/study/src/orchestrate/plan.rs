//! A study's runs: which variants, seeds and weight scales it trains, the
//! settings and program each run must have, and the `pbrsc train` command
//! that starts it.

use std::path::{Path, PathBuf};

use crate::StudyError;
use pbrsc_lang::check::Shaping;
use pbrsc_lang::driver::{CompileOptions, Compiled, WeightScale, compile_with};
use pbrsc_run::{Overrides, Profile, RunConfig, resolve};

/// The `pbrsc train` flags every run of a study shares.
#[derive(Clone, Debug)]
pub struct TrainSettings {
    pub spec: PathBuf,
    pub profile: Profile,
    pub config: Option<PathBuf>,
    pub set: Vec<String>,
    pub n_envs: Option<usize>,
    pub iterations: Option<u64>,
}

/// What a study compares.
#[derive(Clone, Debug, PartialEq)]
pub enum StudyKind {
    /// The spec's shaping variants (baseline, DRS, PBRS).
    Bench { variants: Vec<Shaping> },
    /// One term's weight in each form, times each scale.
    Sweep {
        term: String,
        /// Direct, potential or both (the study's Fig. 6 compares them).
        forms: Vec<Shaping>,
        scales: Vec<f64>,
    },
}

/// A study: what to train, with which seeds, where.
#[derive(Clone, Debug)]
pub struct Study {
    pub kind: StudyKind,
    pub train: TrainSettings,
    pub seeds: Vec<u64>,
    /// The study folder: `runs/`, `logs/`, `status/`, `report/`, `slurm/`.
    pub out: PathBuf,
}

/// One run of a study, with what it must turn out to be.
#[derive(Clone, Debug)]
pub struct PlannedRun {
    /// `pbrs-seed1`, `pbrs-height-x0.5-seed2`: its folder's name.
    pub name: String,
    /// What the report groups over seeds: `pbrs`, `x0.5`.
    pub group: String,
    pub shaping: Shaping,
    pub seed: u64,
    /// The sweep's scaled weight; `None` in a bench and at scale 1 (the spec as it is).
    pub weight: Option<WeightScale>,
    pub folder: PathBuf,
    /// The resolved settings it trains with.
    pub config: RunConfig,
    /// `Program::fingerprint` of the program it trains on.
    pub fingerprint: String,
}

impl PlannedRun {
    /// The weight scale the run trains at: 1 in a bench and at a sweep's
    /// nominal weight.
    pub(crate) fn scale(&self) -> f64 {
        self.weight.as_ref().map_or(1.0, |w| w.scale)
    }

    /// How the settings a run was trained with (`found`, as the `what` of
    /// them says: "found", "recorded") differ from the planned ones, and the
    /// `--set` pairs that plan that run instead; `None` when they agree.
    pub(crate) fn settings_mismatch(&self, found: &RunConfig, what: &str) -> Option<String> {
        let differences = self.config.differences(found);
        if differences.is_empty() {
            return None;
        }
        let listed: Vec<String> = differences
            .iter()
            .map(|(key, asked, was)| format!("{key}: {asked} asked, {was} {what}"))
            .collect();
        let set: Vec<String> = differences
            .iter()
            .map(|(key, _, was)| shell_word(&format!("{key}={was}")))
            .map(|pair| format!("--set {pair}"))
            .collect();
        Some(format!(
            "other settings ({}); `{}` gives the {what} ones",
            listed.join(", "),
            set.join(" ")
        ))
    }
}

/// `word` as one shell word: quoted unless it is plain.
fn shell_word(word: &str) -> String {
    let plain = |c: char| c.is_ascii_alphanumeric() || "._-=+/".contains(c);
    if word.chars().all(plain) {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', r"'\''"))
    }
}

/// `x0.5`, `x10`: a sweep's scale label.
pub fn scale_label(scale: f64) -> String {
    format!("x{scale}")
}

/// A sweep's group label: the scale alone when one form is swept, the
/// form's tag and the scale (`drs-x10`) when both are.
pub(crate) fn sweep_group(forms: &[Shaping], form: Shaping, scale: f64) -> String {
    if forms.len() == 1 {
        scale_label(scale)
    } else {
        format!("{}-{}", form.tag(), scale_label(scale))
    }
}

impl Study {
    pub(crate) fn runs_dir(&self) -> PathBuf {
        self.out.join("runs")
    }

    pub(crate) fn report_dir(&self) -> PathBuf {
        self.out.join("report")
    }

    /// Each run's record: what the report reads of it (`record.rs`).
    pub(crate) fn records_dir(&self) -> PathBuf {
        self.out.join("records")
    }

    /// Every run, in report order (groups, then seeds). Compiles each
    /// variant and resolves each run's settings, so that a bad spec, flag or
    /// setting is reported before anything starts.
    pub(crate) fn plan(&self, threads_per_job: usize) -> Result<Vec<PlannedRun>, StudyError> {
        if let StudyKind::Sweep { term, forms, .. } = &self.kind {
            for &form in forms {
                require_term(&self.train.spec, term, form)?;
            }
        }
        let mut runs = Vec::new();
        for (group, shaping, weight) in self.groups() {
            let options = CompileOptions {
                shaping: Some(shaping),
                weight_scales: weight.iter().cloned().collect(),
            };
            let compiled = compile(&self.train.spec, &options)?;
            if matches!(self.kind, StudyKind::Bench { .. }) {
                require_shape_terms(&self.train.spec, &compiled)?;
            }
            let robot = (compiled.checked.robot_file.as_deref())
                .map(pbrsc_run::robots::read_robot_file)
                .transpose()?;
            for &seed in &self.seeds {
                let name = match &weight {
                    None => format!("{}-seed{seed}", shaping.tag()),
                    // The same name whether the form is swept alone or beside
                    // the other, so that a study of both picks up either's runs.
                    Some(w) => format!(
                        "{}-{}-{}-seed{seed}",
                        shaping.tag(),
                        w.term,
                        scale_label(w.scale)
                    ),
                };
                runs.push(PlannedRun {
                    folder: self.runs_dir().join(&name),
                    name,
                    group: group.clone(),
                    shaping,
                    seed,
                    weight: weight.clone(),
                    config: self.resolve(
                        seed,
                        threads_per_job,
                        robot.clone(),
                        compiled.checked.settings.clock,
                    )?,
                    fingerprint: compiled.program.fingerprint(),
                });
            }
        }
        Ok(runs)
    }

    fn groups(&self) -> Vec<(String, Shaping, Option<WeightScale>)> {
        match &self.kind {
            StudyKind::Bench { variants } => variants
                .iter()
                .map(|&v| (v.tag().to_string(), v, None))
                .collect(),
            StudyKind::Sweep {
                term,
                forms,
                scales,
            } => forms
                .iter()
                .flat_map(|&form| scales.iter().map(move |&scale| (form, scale)))
                .map(|(form, scale)| {
                    // Scale 1 is the spec as it is: the bench's run of that
                    // form, by name, program and settings, so that a sweep
                    // in a bench's folder takes those runs instead of
                    // training them again.
                    let weight = (scale != 1.0).then(|| WeightScale {
                        term: term.clone(),
                        scale,
                    });
                    (sweep_group(forms, form, scale), form, weight)
                })
                .collect(),
        }
    }

    /// The settings `pbrsc train` will resolve for this seed.
    fn resolve(
        &self,
        seed: u64,
        threads: usize,
        robot: Option<pbrsc_run::robots::EnvConfig>,
        clock: Option<pbrsc_lang::Clock>,
    ) -> Result<RunConfig, StudyError> {
        let overrides = Overrides {
            robot,
            clock,
            config_file: self.train.config.clone(),
            set: self.set_pairs(threads),
            seed: Some(seed),
            n_envs: self.train.n_envs,
            iterations: self.train.iterations,
        };
        Ok(resolve(self.train.profile, &overrides)?)
    }

    /// The user's `--set` pairs, then the thread count of a job.
    fn set_pairs(&self, threads: usize) -> Vec<String> {
        let mut set = self.train.set.clone();
        set.push(format!("env.threads={threads}"));
        set
    }

    /// `pbrsc train ...` (without the program name) that starts `run` afresh.
    pub fn train_args(&self, run: &PlannedRun, threads: usize) -> Result<Vec<String>, StudyError> {
        let mut args = vec![
            "train".to_string(),
            utf8(&self.train.spec)?,
            "--shaping".into(),
            run.shaping.keyword().into(),
            "--profile".into(),
            self.train.profile.name().into(),
        ];
        if let Some(config) = &self.train.config {
            args.extend(["--config".into(), utf8(config)?]);
        }
        for pair in self.set_pairs(threads) {
            args.extend(["--set".into(), pair]);
        }
        args.extend(["--seed".into(), run.seed.to_string()]);
        if let Some(n) = self.train.n_envs {
            args.extend(["--envs".into(), n.to_string()]);
        }
        if let Some(n) = self.train.iterations {
            args.extend(["--iterations".into(), n.to_string()]);
        }
        if let Some(w) = &run.weight {
            args.extend(["--weight".into(), format!("{}={}", w.term, w.scale)]);
        }
        args.extend(["--out".into(), utf8(&run.folder)?, "--no-progress".into()]);
        Ok(args)
    }
}

fn compile(spec: &Path, options: &CompileOptions) -> Result<Compiled, StudyError> {
    compile_with(&pbrsc_run::robots::RobotLoader, spec, options).map_err(|failure| {
        StudyError::Compile {
            diagnostics: failure.render_plain(),
        }
    })
}

/// The swept term must be one of the spec's terms in the form swept (said in
/// the sweep's words, before the compiler speaks of `--weight`).
fn require_term(spec: &Path, term: &str, form: Shaping) -> Result<(), StudyError> {
    let options = CompileOptions {
        shaping: Some(form),
        weight_scales: Vec::new(),
    };
    let compiled = compile(spec, &options)?;
    let names = compiled.checked.term_names();
    if names.clone().any(|name| name == term) {
        return Ok(());
    }
    let help = pbrsc_lang::check::did_you_mean(term, names.clone())
        .unwrap_or_else(|| format!("the spec's terms: {}", names.collect::<Vec<_>>().join(", ")));
    Err(StudyError::NoSuchTerm {
        term: term.to_string(),
        spec: spec.to_path_buf(),
        help,
    })
}

fn require_shape_terms(spec: &Path, compiled: &Compiled) -> Result<(), StudyError> {
    if compiled.checked.has_shape_terms() {
        return Ok(());
    }
    Err(StudyError::NoShapeTerms {
        spec: spec.to_path_buf(),
    })
}

/// Paths go into command lines and job scripts as text.
pub(crate) fn utf8(path: &Path) -> Result<String, StudyError> {
    path.to_str()
        .map(str::to_string)
        .ok_or_else(|| StudyError::NotUtf8 {
            path: path.to_path_buf(),
        })
}

/// `path` made absolute against the working directory (jobs run elsewhere).
pub fn absolute(path: &Path) -> Result<PathBuf, StudyError> {
    std::path::absolute(path)
        .map(|p| pbrsc_lang::driver::normalize(&p))
        .map_err(|e| StudyError::io(format!("cannot resolve {}", path.display()), e))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A file of the repository, from any working directory.
    fn repository(path: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../..")
            .join(path)
    }
    use pbrsc_ppo::Precision;

    #[test]
    fn a_settings_mismatch_names_each_key_and_the_set_pairs_that_give_it_back() {
        let run = PlannedRun {
            name: "drs-seed1".into(),
            group: "drs".into(),
            shaping: Shaping::Direct,
            seed: 1,
            weight: None,
            folder: PathBuf::from("runs/drs-seed1"),
            config: RunConfig::for_profile(Profile::Cpu),
            fingerprint: String::new(),
        };
        let mut found = run.config.clone();
        // Neither the iteration count nor the threads change what a run is.
        found.iterations += 10;
        found.env.threads = 7;
        assert_eq!(run.settings_mismatch(&found, "found"), None);
        found.ppo.gamma = 0.5;
        found.ppo.backward_precision = Precision::F32;
        let message = run.settings_mismatch(&found, "recorded").unwrap();
        for part in [
            "other settings (",
            "ppo.gamma: 0.99 asked, 0.5 recorded",
            r#"ppo.backward_precision: "auto" asked, "f32" recorded"#,
            "--set ppo.gamma=0.5",
            r#"--set 'ppo.backward_precision="f32"'"#,
            "` gives the recorded ones",
        ] {
            assert!(message.contains(part), "`{part}` not in: {message}");
        }
        assert_eq!(shell_word("it's [0, 2]"), r"'it'\''s [0, 2]'");
    }

    fn study(kind: StudyKind) -> Study {
        Study {
            kind,
            train: TrainSettings {
                spec: repository("specs/shaped.reward"),
                profile: Profile::Cpu,
                config: None,
                set: vec!["ppo.num_mini_batches=2".into()],
                n_envs: Some(4),
                iterations: Some(3),
            },
            seeds: vec![1, 2],
            out: PathBuf::from("studies/demo"),
        }
    }

    #[test]
    fn a_bench_plans_each_variant_for_each_seed() {
        let s = study(StudyKind::Bench {
            variants: vec![Shaping::Off, Shaping::Potential],
        });
        let runs = s.plan(1).unwrap();
        let names: Vec<&str> = runs.iter().map(|r| r.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "baseline-seed1",
                "baseline-seed2",
                "pbrs-seed1",
                "pbrs-seed2"
            ]
        );
        assert_eq!(runs[1].config.seed, 2);
        assert_eq!(runs[1].config.n_envs, 4);
        assert_eq!(runs[1].config.env.threads, 1);
        assert_ne!(runs[0].fingerprint, runs[2].fingerprint);
        assert_eq!(runs[0].fingerprint, runs[1].fingerprint);
        let args = s.train_args(&runs[3], 1).unwrap().join(" ");
        let spec = repository("specs/shaped.reward");
        assert_eq!(
            args,
            format!(
                "train {} --shaping potential --profile cpu \
             --set ppo.num_mini_batches=2 --set env.threads=1 --seed 2 --envs 4 \
             --iterations 3 --out studies/demo/runs/pbrs-seed2 --no-progress",
                spec.display()
            )
        );
    }

    #[test]
    fn a_sweep_plans_each_scale_and_names_the_term() {
        let s = study(StudyKind::Sweep {
            term: "height".into(),
            forms: vec![Shaping::Direct],
            scales: vec![0.5, 10.0],
        });
        let runs = s.plan(2).unwrap();
        assert_eq!(runs[0].name, "drs-height-x0.5-seed1");
        assert_eq!(runs[3].group, "x10");
        // Both forms: groups name the form, folders are named as before.
        let both = study(StudyKind::Sweep {
            term: "height".into(),
            forms: vec![Shaping::Direct, Shaping::Potential],
            scales: vec![0.5, 10.0],
        });
        let runs = both.plan(2).unwrap();
        let groups: Vec<&str> = runs.iter().map(|r| r.group.as_str()).collect();
        assert_eq!(
            groups,
            [
                "drs-x0.5",
                "drs-x0.5",
                "drs-x10",
                "drs-x10",
                "pbrs-x0.5",
                "pbrs-x0.5",
                "pbrs-x10",
                "pbrs-x10"
            ]
        );
        assert_eq!(runs[7].name, "pbrs-height-x10-seed2");
        assert_eq!(runs[7].shaping, Shaping::Potential);
        let args = s.train_args(&runs[0], 2).unwrap();
        let at = args.iter().position(|a| a == "--weight").unwrap();
        assert_eq!(args[at + 1], "height=0.5");
        // Scale 1 is the bench's run of the form: its name, program and arguments.
        let unit = study(StudyKind::Sweep {
            term: "height".into(),
            forms: vec![Shaping::Potential],
            scales: vec![1.0, 2.0],
        });
        let runs = unit.plan(2).unwrap();
        let bench_study = study(StudyKind::Bench {
            variants: vec![Shaping::Potential],
        });
        let bench = bench_study.plan(2).unwrap();
        assert_eq!(
            (runs[0].name.as_str(), runs[0].group.as_str()),
            ("pbrs-seed1", "x1")
        );
        assert_eq!(runs[0].fingerprint, bench[0].fingerprint);
        assert_eq!(
            unit.train_args(&runs[0], 2).unwrap(),
            bench_study.train_args(&bench[0], 2).unwrap()
        );
        assert_eq!(runs[2].name, "pbrs-height-x2-seed1");
        // A term the variant lacks is the compiler's error, with its help.
        let bad = study(StudyKind::Sweep {
            term: "hieght".into(),
            forms: vec![Shaping::Direct],
            scales: vec![2.0],
        });
        let err = bad.plan(1).unwrap_err().to_string();
        assert!(err.contains("did you mean `height`?"), "{err}");
    }

    #[test]
    fn a_bench_needs_shape_terms_and_valid_settings() {
        let mut s = study(StudyKind::Bench {
            variants: vec![Shaping::Off],
        });
        s.train.spec = repository("specs/baseline.reward");
        assert!(
            s.plan(1)
                .unwrap_err()
                .to_string()
                .contains("no `shape` terms")
        );
        let mut s = study(StudyKind::Bench {
            variants: vec![Shaping::Off],
        });
        s.train.set.push("ppo.gama=0.9".into());
        assert!(s.plan(1).unwrap_err().to_string().contains("gama"));
    }
}
