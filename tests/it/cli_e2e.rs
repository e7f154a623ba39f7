//! The main job end to end through the real binary: a tiny `pbrsc train`,
//! then `pbrsc play` and `pbrsc plot` on its run folder. Every file they
//! make is checked (present, non-empty, the right format, consistent with the
//! settings), the printed figures are checked against the files, and bad
//! input to `plot` is a clear error that writes nothing.

use crate::support::binary::*;
use std::collections::BTreeSet;
use std::path::Path;

/// The numbers in a printed line (`+1.000`, `0.176`, `3`, `(3`, `100%)`).
fn numbers_in(line: &str) -> Vec<f64> {
    line.split_whitespace()
        .filter_map(|word| word.trim_matches(|c: char| "(),%".contains(c)).parse().ok())
        .collect()
}

/// The numbers of the printed line that starts (after indentation) with `label`.
fn printed(stdout: &str, label: &str) -> Vec<f64> {
    let line = stdout
        .lines()
        .find(|l| l.trim_start().starts_with(label))
        .unwrap_or_else(|| panic!("no `{label}` line in:\n{stdout}"));
    numbers_in(line)
}

fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

/// `a` and `b` agree to the printed 3 decimals.
fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 5e-4 + 1e-9
}

fn non_empty(path: &Path) {
    let len = std::fs::metadata(path)
        .unwrap_or_else(|e| panic!("{} is missing: {e}", path.display()))
        .len();
    assert!(len > 0, "{} is empty", path.display());
}

fn is_svg(path: &Path) -> bool {
    std::fs::read_to_string(path)
        .is_ok_and(|s| s.starts_with("<svg") && s.trim_end().ends_with("</svg>"))
}

fn check_train_folder(run: &Path) {
    for file in ["config.toml", "program.ir", "log.txt", "spec/pbrs.reward"] {
        non_empty(&run.join(file));
    }
    for it in [1, 2] {
        non_empty(&run.join(format!("checkpoints/iter_00000{it}.ckpt")));
    }
    let (header, rows) = read_csv(&run.join("metrics.csv"));
    assert_eq!(header[..2], ["iteration", "env_steps"]);
    assert_eq!(rows.len(), 2);
    let jsonl = std::fs::read_to_string(run.join("metrics.jsonl")).unwrap();
    assert_eq!(jsonl.lines().count(), 2);
    // The cpu profile's `auto`, resolved on this CPU, as the log records it.
    let log = std::fs::read_to_string(run.join("log.txt")).unwrap();
    assert!(
        ["bf16", "f32"].iter().any(|p| log.contains(&format!(
            "seed 1, forward products {p} (auto), backward products {p} (auto)\n"
        ))),
        "{log}"
    );
}

/// Checks play's files against the settings (3 robots, 0.5 s at 100 Hz)
/// and its printed summary against the tracking CSV.
fn check_play(out: &Path, stdout: &str) {
    for file in [
        "summary.json",
        "tracking.csv",
        "trajectory.csv",
        "tracking.svg",
    ] {
        non_empty(&out.join(file));
    }
    assert!(is_png(&out.join("tracking.png")));
    assert!(is_svg(&out.join("tracking.svg")));
    assert!(
        gif_frames(&out.join("robot.gif")) >= 13,
        "one image per 0.04 s at least"
    );

    let (header, rows) = read_csv(&out.join("tracking.csv"));
    let (n_steps, n_robots) = (50, 3);
    assert_eq!(rows.len(), n_steps * n_robots);
    let steps: Vec<usize> = column(&header, &rows, "step");
    let robots: Vec<usize> = column(&header, &rows, "robot");
    let times: Vec<f64> = column(&header, &rows, "time_s");
    for (i, ((&step, &robot), &time)) in steps.iter().zip(&robots).zip(&times).enumerate() {
        assert_eq!((step, robot), (i / n_robots + 1, i % n_robots), "row {i}");
        assert!((time - step as f64 * 0.01).abs() < 1e-9, "row {i}: {time}");
    }
    let col = |name: &str| -> Vec<f64> { column(&header, &rows, name) };
    let (cmd_vx, vx, cmd_wz, wz) = (
        col("cmd_vx"),
        col("vx"),
        col("cmd_yaw_rate"),
        col("yaw_rate"),
    );
    let abs_error = |a: &[f64], b: &[f64]| -> Vec<f64> {
        a.iter().zip(b).map(|(x, y)| (x - y).abs()).collect()
    };
    let expected = [
        (
            "forward velocity",
            vec![mean(&cmd_vx), mean(&vx), mean(&abs_error(&vx, &cmd_vx))],
        ),
        (
            "yaw rate",
            vec![mean(&cmd_wz), mean(&wz), mean(&abs_error(&wz, &cmd_wz))],
        ),
        ("base height", vec![mean(&col("height"))]),
    ];
    assert!(cmd_vx.iter().all(|&c| c == 0.5) && cmd_wz.iter().all(|&c| c == -0.25));
    for (label, want) in expected {
        let got = printed(stdout, label);
        assert_eq!(got.len(), want.len(), "{label}: {got:?}");
        for (g, w) in got.iter().zip(&want) {
            assert!(close(*g, *w), "{label}: printed {g}, the CSV gives {w}");
        }
    }
    let failed: Vec<u8> = column(&header, &rows, "failed");
    let falls = failed.iter().filter(|&&f| f == 1).count();
    let fallen: BTreeSet<usize> = robots
        .iter()
        .zip(&failed)
        .filter(|(_, f)| **f == 1)
        .map(|(r, _)| *r)
        .collect();
    let percent = (100.0 * fallen.len() as f64 / n_robots as f64).round();
    let want = [falls as f64, fallen.len() as f64, n_robots as f64, percent];
    assert_eq!(printed(stdout, "falls"), want);

    // Robot 0's trajectory: its start, then one row per step, plus a reset row per fall.
    let (traj_header, traj_rows) = read_csv(&out.join("trajectory.csv"));
    assert!(traj_header.iter().any(|h| h == "done") && traj_header[0] == "z");
    let robot0_falls = robots
        .iter()
        .zip(&failed)
        .filter(|(r, f)| **r == 0 && **f == 1)
        .count();
    assert_eq!(traj_rows.len(), 1 + n_steps + robot0_falls);
}

/// Checks plot's files and its printed table against the run's metrics.
fn check_plot(plots: &Path, stdout: &str, run: &Path) {
    for stem in ["learning_curves", "terms"] {
        assert!(is_png(&plots.join(format!("{stem}.png"))), "{stem}.png");
        assert!(is_svg(&plots.join(format!("{stem}.svg"))), "{stem}.svg");
    }
    let learning = std::fs::read_to_string(plots.join("learning_curves.svg")).unwrap();
    assert!(learning.contains("PBRS (1 run)") && learning.contains("baseline return"));
    let terms = std::fs::read_to_string(plots.join("terms.svg")).unwrap();
    for title in [
        "lin_vel (baseline)",
        "torques (baseline)",
        "height (shaping)",
        "joint_reg (shaping)",
    ] {
        assert!(terms.contains(title), "terms.svg lacks `{title}`");
    }
    let (header, rows) = read_csv(&run.join("metrics.csv"));
    let last = rows.last().unwrap();
    let cell = |name: &str| -> f64 {
        let at = header.iter().position(|h| h == name).unwrap();
        last[at].parse().unwrap()
    };
    // Two iterations: no smoothing, so the final figures are the last row's.
    let numbers = printed(stdout, "PBRS");
    assert_eq!(numbers[..2], [1.0, 2.0], "{stdout}");
    assert!(close(numbers[2], cell("baseline_return")), "{stdout}");
    assert_eq!(numbers[3], 0.0, "one run has no spread");
    assert!(
        (numbers[4] - 100.0 * cell("failure_rate")).abs() <= 0.05 + 1e-9,
        "{stdout}"
    );
}

#[test]
fn train_then_play_then_plot_make_every_file_and_agree_with_it() {
    let scratch = Scratch::new("e2e");
    let run = scratch.path("run");
    train_tiny(&run, &[]);
    check_train_folder(&run);

    let out = scratch.path("play");
    let stdout = pbrsc_ok(&[
        "play",
        str_of(&run),
        "--command",
        "0.5,0,-0.25",
        "--seconds",
        "0.5",
        "--envs",
        "3",
        "--out",
        str_of(&out),
    ]);
    check_play(&out, &stdout);

    // Without --out, plot writes next to the run.
    let stdout = pbrsc_ok(&["plot", str_of(&run)]);
    check_plot(&scratch.path("plots"), &stdout, &run);
}

#[test]
fn plot_averages_runs_of_a_variant_and_keeps_variants_apart() {
    let scratch = Scratch::new("e2e-variants");
    let runs = [
        scratch.path("pbrs1"),
        scratch.path("pbrs2"),
        scratch.path("drs"),
    ];
    train_tiny(&runs[0], &[]);
    train_tiny(&runs[1], &["--seed", "2"]);
    train_tiny(&runs[2], &["--shaping", "direct"]);
    let plots = scratch.path("plots");
    let stdout = pbrsc_ok(&[
        "plot",
        str_of(&runs[0]),
        str_of(&runs[1]),
        str_of(&runs[2]),
        "--out",
        str_of(&plots),
    ]);
    assert_eq!(printed(&stdout, "PBRS")[..2], [2.0, 2.0], "{stdout}");
    assert_eq!(printed(&stdout, "DRS")[..2], [1.0, 2.0], "{stdout}");
    let learning = std::fs::read_to_string(plots.join("learning_curves.svg")).unwrap();
    assert!(learning.contains("PBRS (2 runs)") && learning.contains("DRS (1 run"));
}

#[test]
fn plot_rejects_missing_and_empty_runs_and_writes_nothing() {
    let scratch = Scratch::new("e2e-plot-errors");
    let run = scratch.path("run");
    train_tiny(&run, &[]);
    let not_a_run = scratch.path("empty");
    std::fs::create_dir_all(&not_a_run).unwrap();
    // A run that has not finished an iteration: no metrics yet.
    let fresh = scratch.path("fresh");
    std::fs::create_dir_all(fresh.join("spec")).unwrap();
    std::fs::copy(run.join("config.toml"), fresh.join("config.toml")).unwrap();
    for entry in std::fs::read_dir(run.join("spec")).unwrap() {
        let entry = entry.unwrap();
        std::fs::copy(entry.path(), fresh.join("spec").join(entry.file_name())).unwrap();
    }
    let missing = scratch.path("missing");
    let cases: [(Vec<&str>, &str); 4] = [
        (vec![str_of(&missing)], "missing: no such run folder"),
        (vec![str_of(&not_a_run)], "is not a run folder"),
        (vec![str_of(&fresh)], "has no iterations recorded yet"),
        // One bad run among good ones: still nothing is written.
        (
            vec![str_of(&run), str_of(&fresh)],
            "has no iterations recorded yet",
        ),
    ];
    for (i, (runs, message)) in cases.iter().enumerate() {
        let out = scratch.path(&format!("plots{i}"));
        let mut args = vec!["plot"];
        args.extend(runs);
        args.extend(["--out", str_of(&out)]);
        let result = pbrsc(&args);
        let stderr = text(&result.stderr);
        assert_ne!(result.status.code(), Some(0), "{args:?} succeeded");
        assert!(stderr.contains(message), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
    let result = pbrsc(&["plot"]);
    assert_eq!(result.status.code(), Some(2), "no run is a usage error");
}
