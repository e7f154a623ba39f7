//! `pbrsc bench` and `pbrsc sweep` through the binary: tiny studies on the
//! local backend (and on Slurm when built with `PBRSC_TEST_SLURM=1`; ignored
//! otherwise, see `build.rs`), whose reports must carry the numbers of the
//! runs' own metrics and policies; errors. Resuming and records:
//! `study_resume.rs`.

use std::path::Path;

use pbrsc_lang::Shaping;
use pbrsc_run::{PlaySettings, Which, load_run, play, read_metrics};
use serde_json::Value;

use crate::support::binary::{Scratch, TINY_RUN, command, pbrsc, pbrsc_ok, str_of, text};

/// Tiny runs (`TINY_RUN`, 2 iterations) whose policies are played on 2
/// robots for 0.5 s.
const PROBES: [&str; 6] = [
    "--probe-envs",
    "2",
    "--probe-seconds",
    "0.5",
    "--poll",
    "0.5",
];

pub(crate) fn study_args<'a>(
    command: &'a str,
    spec: &'a str,
    out: &'a Path,
    extra: &[&'a str],
) -> Vec<&'a str> {
    let mut args = vec![command, spec, "--out", out.to_str().unwrap()];
    args.extend(TINY_RUN);
    args.extend(PROBES);
    args.extend(extra);
    if !extra.contains(&"--iterations") {
        args.extend(["--iterations", "2"]);
    }
    args
}

pub(crate) fn summary(out: &Path) -> Value {
    let text = std::fs::read_to_string(out.join("report/summary.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// A run's final baseline return as the report defines it for a 2-iteration
/// run (the last iteration's), read from its metrics.
fn final_baseline_from_metrics(run: &Path) -> f64 {
    let folder = pbrsc_run::RunFolder::open(run).unwrap();
    let rows = read_metrics(&folder).unwrap();
    assert_eq!(rows.len(), 2, "{}", run.display());
    rows[1]
        .baseline_return
        .expect("episodes ended in iteration 2")
}

fn mean_and_variance(values: &[f64]) -> (f64, f64) {
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (values.len() - 1) as f64;
    (mean, var)
}

/// `1.234`, as the report writes a number (without a negative zero).
fn three(v: f64) -> String {
    let s = format!("{v:.3}");
    if s == "-0.000" { "0.000".into() } else { s }
}

/// Every run's final return in summary.json equals its metrics'; each
/// group's row in report.md has the mean and variance of its seeds'.
fn check_final_returns(out: &Path, groups: &[&str], seeds: &[u64]) {
    let summary = summary(out);
    let report = std::fs::read_to_string(out.join("report/report.md")).unwrap();
    let runs = summary["runs"].as_array().unwrap();
    assert_eq!(runs.len(), groups.len() * seeds.len());
    for group in groups {
        let mut values = Vec::new();
        for run in runs.iter().filter(|r| r["group"] == *group) {
            let name = run["name"].as_str().unwrap();
            let from_metrics = final_baseline_from_metrics(&out.join("runs").join(name));
            assert_eq!(
                run["final_baseline_return"].as_f64(),
                Some(from_metrics),
                "{name}"
            );
            values.push(from_metrics);
        }
        assert_eq!(values.len(), seeds.len(), "{group}");
        let (mean, var) = mean_and_variance(&values);
        let row = format!(
            "| {group} | {} | {} | {} |",
            seeds.len(),
            three(mean),
            three(var)
        );
        assert!(report.contains(&row), "missing `{row}` in\n{report}");
    }
}

/// The report's base height and velocity error of `run` are those of its
/// final policy played again here, on the probe program, as the report says.
fn check_policy_numbers(out: &Path, run_name: &str) {
    let loaded = load_run(&out.join("runs").join(run_name)).unwrap();
    let (iteration, checkpoint) = loaded.folder.checkpoint(Which::Newest).unwrap();
    assert_eq!(iteration, 2);
    let probe = pbrsc_lang::ir::lower(&loaded.compiled.checked, Some(Shaping::Direct));
    let settings = PlaySettings {
        n_envs: 2,
        seconds: 0.5,
        command: None,
        deterministic: true,
        observation_noise: false,
        pushes: false,
        seed: 1,
        frames_of_env: None,
        engine: None,
    };
    let played = play(&loaded.config, &probe, &checkpoint, &settings)
        .unwrap()
        .summary();
    let summary = summary(out);
    let run = summary["runs"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["name"] == run_name)
        .unwrap();
    assert_eq!(
        run["policy"]["mean_height"].as_f64(),
        Some(played.mean_height)
    );
    assert_eq!(
        run["policy"]["mean_abs_vx_error"].as_f64(),
        Some(played.mean_abs_vx_error)
    );
    let report = std::fs::read_to_string(out.join("report/report.md")).unwrap();
    let row_start = format!("| [{run_name}](../runs/{run_name}/) | ");
    let row = report.lines().find(|l| l.starts_with(&row_start)).unwrap();
    assert!(
        row.contains(&format!(" {} |", three(played.mean_height))),
        "{row}"
    );
}

fn check_figures(out: &Path, stems: &[&str]) {
    for stem in stems {
        for ext in ["png", "svg"] {
            let path = out.join("report").join(format!("{stem}.{ext}"));
            let size = std::fs::metadata(&path).map_or(0, |m| m.len());
            assert!(size > 1000, "{} is missing or empty", path.display());
        }
    }
}

/// The tiny bench on a backend, in folder `out`, checked against its runs.
fn tiny_bench(backend: &str, out: &Path) {
    let args = study_args(
        "bench",
        "specs/shaped.reward",
        out,
        &["--seeds", "2", "--backend", backend],
    );
    let stdout = pbrsc_ok(&args);
    assert!(stdout.contains("report: "), "{stdout}");
    check_final_returns(out, &["baseline", "drs", "pbrs"], &[1, 2]);
    check_policy_numbers(out, "pbrs-seed2");
    check_figures(
        out,
        &["learning_curves", "shaping_training", "shaping_terms"],
    );
    check_shaping_during_training(out);
    // Fig. 4: every shaping function, measured at every step of every robot
    // of both seeds (0.5 s at 100 Hz on 2 robots), under every variant.
    let summary = summary(out);
    for group in summary["groups"].as_array().unwrap() {
        for term in ["orientation", "height", "joint_reg"] {
            let values = &group["shaping"][term];
            assert_eq!(values["n"].as_u64(), Some(2 * 2 * 50), "{group}");
            let mean = values["mean"].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&mean), "{term}: {mean}");
        }
    }
    check_against_the_paper(out);
}

/// Fig. 4 over training: each shaped variant's per-step shaping reward,
/// both seeds' iterations pooled, is the one its runs logged in
/// `metrics.jsonl`; the baseline has no shaping terms to log.
fn check_shaping_during_training(out: &Path) {
    let summary = summary(out);
    for group in summary["groups"].as_array().unwrap() {
        let label = group["group"].as_str().unwrap();
        let logged = group["shaping_training"].as_object().unwrap();
        if label == "baseline" {
            assert!(logged.is_empty(), "{group}");
            continue;
        }
        for term in ["orientation", "height", "joint_reg"] {
            let mut means = Vec::new();
            let mut variances = Vec::new();
            for seed in [1, 2] {
                let folder = pbrsc_run::RunFolder::open(
                    &out.join("runs").join(format!("{label}-seed{seed}")),
                )
                .unwrap();
                for row in read_metrics(&folder).unwrap() {
                    let step = row.step_terms.iter().find(|s| s.term == term).unwrap();
                    means.push(step.mean);
                    variances.push(step.std * step.std);
                }
            }
            assert_eq!(means.len(), 4);
            let mean = means.iter().sum::<f64>() / 4.0;
            // Equal parts: the mean variance plus the variance of the means.
            let between = means.iter().map(|m| (m - mean).powi(2)).sum::<f64>() / 4.0;
            let std = (variances.iter().sum::<f64>() / 4.0 + between).sqrt();
            let whole = &logged[term]["whole"];
            assert_eq!(logged[term]["runs"], 2, "{label} {term}");
            // The report keeps each logged moment to 4 significant digits,
            // so the spread of the means is known to a part in 1e3 of the mean.
            let near = |a: f64, b: f64| (a - b).abs() <= 1e-3 * (b.abs() + mean.abs());
            assert!(
                near(whole["mean"].as_f64().unwrap(), mean),
                "{label} {term}: {whole} vs {mean}"
            );
            assert!(
                near(whole["std"].as_f64().unwrap(), std),
                "{label} {term}: {whole} vs {std}"
            );
            assert!(std > 0.0, "{label} {term}: the robots' steps differ");
        }
    }
}

/// The report's section against the paper: every finding with the paper's
/// figure, a measured one and a verdict; the limits probes of every run.
fn check_against_the_paper(out: &Path) {
    let report = std::fs::read_to_string(out.join("report/report.md")).unwrap();
    let section = &report[report.find("## Against the paper").expect("the section")..];
    assert!(
        section.contains("Scale: the paper 10 seeds per variant, 4096 robots, 1000 iterations of 24 steps (98.3M steps per run); here 2 seeds, 4 robots, 2 iterations of 8 steps (0.0M steps per run)."),
        "{section}"
    );
    for (finding, paper) in [
        (
            "variance of the final baseline return over seeds",
            "PBRS 0.946, DRS 1.905, baseline 2.025 (PBRS least variable)",
        ),
        (
            "convergence",
            "PBRS converges marginally faster, to a slightly higher baseline return",
        ),
        (
            "mean base height",
            "DRS 0.596 m, PBRS 0.639 m (PBRS higher; the paper's target 0.60 m, the code's and these runs' 0.62 m)",
        ),
        (
            "falls in fast turns",
            "the baseline's policies often fall in fast turns",
        ),
        (
            "shaping rewards during training",
            "PBRS terms centred at zero with a wide spread; DRS terms quickly maximised",
        ),
        (
            "shaping functions under the policies",
            "DRS terms quickly maximised; PBRS terms spread widely",
        ),
    ] {
        let row = section
            .lines()
            .find(|l| l.starts_with(&format!("| {finding} | {paper} | ")))
            .unwrap_or_else(|| panic!("no row for {finding} in\n{section}"));
        assert!(
            [
                "**reproduced**",
                "**same direction, not established**",
                "**same direction, larger than the paper says**",
                "**not reproduced**",
                "**not comparable at this scale**"
            ]
            .iter()
            .any(|v| row.contains(v)),
            "{row}"
        );
    }
    // The cpu profile trains on forward commands up to 2 m/s: short of the paper's reach.
    assert!(
        section.contains("| commanded limits reached | about 3.5 m/s forward and 1.5 rad/s yaw | - | **not comparable at this scale**: "),
        "{section}"
    );
    // Two seeds are too few for the test; three or more get it (unit tests).
    assert!(section.contains("no test of equal variances"), "{section}");
    // Each run's final policy at three fixed commands at its ranges' edges
    // (the cpu profile's: forward up to 2 m/s, yaw rate +-2 rad/s).
    let summary = summary(out);
    for run in summary["runs"].as_array().unwrap() {
        let limits = run["limits"].as_array().unwrap();
        let commands: Vec<&Value> = limits.iter().map(|l| &l["command"]).collect();
        assert_eq!(
            commands,
            [
                &serde_json::json!([2.0, 0.0, 0.0]),
                &serde_json::json!([1.0, 0.0, 2.0]),
                &serde_json::json!([1.0, 0.0, -2.0])
            ],
            "{run}"
        );
        assert!(limits.iter().all(|l| l["summary"]["n_envs"] == 2), "{run}");
    }
    assert!(
        report.contains("| pbrs | fast turn left | 1.00 m/s, 2.00 rad/s | "),
        "{report}"
    );
}

#[test]
fn a_tiny_bench_reports_the_numbers_of_its_runs() {
    tiny_bench("local", &Scratch::new("study-bench").0);
}

#[test]
#[cfg_attr(
    not(pbrsc_test_slurm),
    ignore = "needs a Slurm cluster: set PBRSC_TEST_SLURM=1 (.ci/slurm-up starts one)"
)]
fn a_tiny_bench_on_slurm_reports_the_numbers_of_its_runs() {
    let scratch = Scratch::new("study-slurm");
    let out = scratch.0.as_path();
    tiny_bench("slurm", out);
    // A task that fails is named, with its Slurm log; the rest are kept.
    let run = out.join("runs/drs-seed1/checkpoints");
    std::fs::remove_file(run.join("iter_000002.ckpt")).unwrap();
    std::fs::write(run.join("iter_000001.ckpt"), b"not a checkpoint").unwrap();
    let args = study_args(
        "bench",
        "specs/shaped.reward",
        out,
        &["--seeds", "2", "--backend", "slurm"],
    );
    let failed = pbrsc(&args);
    let stderr = text(&failed.stderr);
    assert_eq!(failed.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("1 of 1 runs failed"), "{stderr}");
    assert!(
        stderr.contains("drs-seed1: exit code 1; job log"),
        "{stderr}"
    );
    assert!(stderr.contains("/slurm/logs/"), "{stderr}");
}

#[test]
#[cfg_attr(
    not(pbrsc_test_slurm),
    ignore = "needs a Slurm cluster: set PBRSC_TEST_SLURM=1 (.ci/slurm-up starts one)"
)]
fn a_slurm_task_told_to_stop_saves_a_checkpoint_and_the_study_continues_it() {
    let scratch = Scratch::new("study-slurm-signal");
    let out = scratch.0.as_path();
    let longer = [
        "--seeds",
        "1",
        "--variants",
        "pbrs",
        "--backend",
        "slurm",
        "--iterations",
        "150",
        "--set",
        "checkpoint_every=5",
    ];
    let args = study_args("bench", "specs/shaped.reward", out, &longer);
    let mut bench = command(&args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let checkpoints = out.join("runs/pbrs-seed1/checkpoints");
    let has_checkpoint = || std::fs::read_dir(&checkpoints).is_ok_and(|mut d| d.next().is_some());
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    while !has_checkpoint() {
        if let Some(early) = bench.try_wait().unwrap() {
            panic!("the bench ended before its first checkpoint: {early}");
        }
        assert!(
            std::time::Instant::now() < deadline,
            "no checkpoint after 120 s"
        );
        std::thread::sleep(std::time::Duration::from_millis(200));
    }
    let job: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("slurm/job.json")).unwrap())
            .unwrap();
    let task = format!("{}_0", job["job_id"].as_str().unwrap());
    // What Slurm does two minutes before a task's time limit (--signal=B:INT@120).
    let signalled = std::process::Command::new("scancel")
        .args(["--batch", "--signal=INT", &task])
        .status()
        .unwrap();
    assert!(signalled.success());
    assert_eq!(bench.wait().unwrap().code(), Some(130));
    let status = std::fs::read_to_string(out.join("status/pbrs-seed1.json")).unwrap();
    assert!(status.contains("\"state\": \"interrupted\""), "{status}");
    let stopped_at = pbrsc_run::RunFolder::open(&out.join("runs/pbrs-seed1"))
        .unwrap()
        .latest_checkpoint()
        .unwrap()
        .0;
    assert!(stopped_at < 150, "the run finished before the signal");
    pbrsc_ok(&args);
    let status = std::fs::read_to_string(out.join("status/pbrs-seed1.json")).unwrap();
    let resumed = format!("resumed from iteration {stopped_at}");
    assert!(status.contains(&resumed), "{status}");
    let rows =
        read_metrics(&pbrsc_run::RunFolder::open(&out.join("runs/pbrs-seed1")).unwrap()).unwrap();
    assert_eq!(rows.len(), 150);
}

#[test]
fn a_tiny_sweep_reports_each_scale_with_its_weight() {
    let scratch = Scratch::new("study-sweep");
    let out = scratch.0.as_path();
    let args = study_args(
        "sweep",
        "specs/shaped.reward",
        out,
        &[
            "--term",
            "height",
            "--form",
            "direct,potential",
            "--scales",
            "0.5,4",
            "--seeds",
            "2",
        ],
    );
    pbrsc_ok(&args);
    let groups = ["drs-x0.5", "drs-x4", "pbrs-x0.5", "pbrs-x4"];
    check_final_returns(out, &groups, &[1, 2]);
    check_figures(out, &["sweep", "learning_curves"]);
    // The spec's direct weight of `height` is 2.0, its potential weight 1.0.
    let report = std::fs::read_to_string(out.join("report/report.md")).unwrap();
    assert!(
        report.contains("4 cells (2 forms x 2 scales) x 2 seeds (1, 2) of `specs/shaped.reward`"),
        "{report}"
    );
    for row in [
        "| drs-x0.5 | 1.0000 |",
        "| drs-x4 | 8.0000 |",
        "| pbrs-x0.5 | 0.5000 |",
        "| pbrs-x4 | 4.0000 |",
    ] {
        assert!(report.contains(row), "missing `{row}` in\n{report}");
    }
    // Both forms are compared; without an x1 run neither has a sensitivity.
    assert!(
        report.contains("| weight sensitivity of `height` | PBRS terms far less sensitive than DRS terms | DRS -, PBRS - over x0.5, x4 | **not comparable at this scale**"),
        "{report}"
    );
    let run = out.join("runs/drs-height-x4-seed1");
    let ir = std::fs::read_to_string(run.join("program.ir")).unwrap();
    assert!(ir.contains("weight 8 (scaled x4)"), "{ir}");
}

#[test]
fn a_run_trained_on_the_studys_ranges_is_played_at_the_papers_reach() {
    let scratch = Scratch::new("study-reach");
    let out = scratch.0.as_path();
    pbrsc_ok(&study_args(
        "bench",
        "specs/shaped.reward",
        out,
        &[
            "--variants",
            "pbrs",
            "--seeds",
            "1",
            "--set",
            "env.commands.vx=[0,4.5]",
        ],
    ));
    let summary = summary(out);
    let limits = summary["runs"][0]["limits"].as_array().unwrap().clone();
    let probes: Vec<(&str, &Value)> = limits
        .iter()
        .map(|l| (l["name"].as_str().unwrap(), &l["command"]))
        .collect();
    assert_eq!(
        probes,
        [
            ("top speed", &serde_json::json!([4.5, 0.0, 0.0])),
            ("fast turn left", &serde_json::json!([2.25, 0.0, 2.0])),
            ("fast turn right", &serde_json::json!([2.25, 0.0, -2.0])),
            ("the paper's reach", &serde_json::json!([3.5, 0.0, 1.5])),
        ]
    );
    let reach = &limits[3]["summary"];
    let report = std::fs::read_to_string(out.join("report/report.md")).unwrap();
    assert!(
        report.contains("1 variant x 1 seed (1) of") && report.contains("; here 1 seed, "),
        "{report}"
    );
    let row = format!(
        "| pbrs | the paper's reach | 3.50 m/s, 1.50 rad/s | {} | {} | ",
        three(reach["mean_vx"].as_f64().unwrap()),
        three(reach["mean_yaw_rate"].as_f64().unwrap())
    );
    assert!(report.contains(&row), "missing `{row}` in\n{report}");
    let finding = format!(
        "| commanded limits reached | about 3.5 m/s forward and 1.5 rad/s yaw | PBRS {:.2} m/s, {:.2} rad/s (",
        reach["mean_vx"].as_f64().unwrap(),
        reach["mean_yaw_rate"].as_f64().unwrap()
    );
    assert!(
        report.contains(&finding),
        "missing `{finding}` in\n{report}"
    );
}

#[test]
fn a_sweep_in_a_bench_folder_takes_the_bench_runs_as_its_scale_one() {
    let scratch = Scratch::new("study-sweep-unit");
    let out = scratch.0.as_path();
    let stdout = pbrsc_ok(&study_args(
        "bench",
        "specs/shaped.reward",
        out,
        &["--variants", "drs", "--seeds", "1"],
    ));
    assert!(
        stdout.contains("playing 1 policy for the report, reading 0 records"),
        "{stdout}"
    );
    let bench_final = final_baseline_from_metrics(&out.join("runs/drs-seed1"));
    let sweep = study_args(
        "sweep",
        "specs/shaped.reward",
        out,
        &[
            "--term", "height", "--form", "direct", "--scales", "1,2", "--seeds", "1",
        ],
    );
    let stdout = pbrsc_ok(&sweep);
    assert!(
        stdout.contains("drs-seed1: finished at iteration 2, kept"),
        "{stdout}"
    );
    assert!(!out.join("runs/drs-height-x1-seed1").exists());
    let reported = |out: &Path| -> Vec<(String, String, Option<f64>)> {
        let summary = summary(out);
        let runs = summary["runs"].as_array().unwrap().iter();
        runs.map(|r| {
            let field = |k: &str| r[k].as_str().unwrap().to_string();
            (
                field("name"),
                field("group"),
                r["final_baseline_return"].as_f64(),
            )
        })
        .collect()
    };
    let x2_final = final_baseline_from_metrics(&out.join("runs/drs-height-x2-seed1"));
    let want = vec![
        ("drs-seed1".to_string(), "x1".to_string(), Some(bench_final)),
        (
            "drs-height-x2-seed1".to_string(),
            "x2".to_string(),
            Some(x2_final),
        ),
    ];
    assert_eq!(reported(out), want);
    // Without its folder, the bench run's record stands in, in the sweep's group.
    std::fs::remove_dir_all(out.join("runs/drs-seed1")).unwrap();
    pbrsc_ok(&[&sweep[..], &["--report-only"]].concat());
    assert_eq!(reported(out), want);
}

/// Bad input: exit code, a message naming the problem, no panic, no folder.
/// `path` replaces PATH when given.
fn refused(args: &[&str], path: Option<&str>, message: &str) {
    let scratch = Scratch::new("study-refused");
    let out = scratch.path("study");
    let mut all = args.to_vec();
    all.extend(["--out", str_of(&out)]);
    let mut command = command(&all);
    if let Some(path) = path {
        command.env("PATH", path);
    }
    let output = command.output().expect("the binary runs");
    let stderr = text(&output.stderr);
    assert!(
        matches!(output.status.code(), Some(1 | 2)),
        "{args:?}: exit {:?}, {stderr}",
        output.status.code()
    );
    assert!(
        stderr.contains(message),
        "{args:?}: `{message}` not in\n{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(!out.exists(), "{args:?} created {}", out.display());
}

#[test]
fn bad_input_is_refused_before_any_work() {
    let sweep = ["sweep", "specs/shaped.reward", "--form", "potential"];
    let with = |extra: &[&'static str]| [&sweep[..], extra].concat();
    refused(&with(&["--term", "hieght"]), None, "--term `hieght`: ");
    refused(&with(&["--term", "hieght"]), None, "did you mean `height`?");
    refused(
        &with(&["--term", "height", "--scales", "0,1"]),
        None,
        "invalid setting `--scales`: must be a finite number > 0, found 0",
    );
    refused(
        &with(&["--term", "height", "--scales", "-1"]),
        None,
        "invalid setting `--scales`: must be a finite number > 0, found -1",
    );
    refused(
        &with(&["--term", "height", "--scales", "2,2"]),
        None,
        "`2` is given twice",
    );
    refused(
        &with(&["--term", "height", "--scales", "x"]),
        None,
        "invalid float",
    );
    refused(
        &["bench", "specs/baseline.reward"],
        None,
        "has no `shape` terms",
    );
    refused(
        &["bench", "specs/shaped.reward", "--seeds", "0"],
        None,
        "--seeds must be at least 1",
    );
    refused(
        &["bench", "specs/shaped.reward", "--jobs", "0"],
        None,
        "--jobs must be at least 1",
    );
    refused(
        &["bench", "specs/shaped.reward", "--variants", "pbrs,drz"],
        None,
        "invalid value 'drz' for '--variants <VARIANTS>'\n  [possible values: baseline, drs, pbrs]",
    );
    refused(
        &["bench", "specs/shaped.reward", "--set", "ppo.gama=0.9"],
        None,
        "gama",
    );
    refused(
        &["bench", "specs/shaped.reward", "--backend", "slurm"],
        Some("/nonexistent"),
        "`sbatch` is not on PATH",
    );
}
