//! Curricula through the binary: the weights and constants a schedule gives
//! are the ones trained with, logged per iteration, and a resumed run
//! continues them exactly as the uninterrupted run does.

use crate::support::binary::{Scratch, TINY_RUN, outcome, pbrsc_ok, read_csv, str_of};
use pbrsc_run::{RunFolder, read_metrics_log};

const SPEC: &str = "tests/data/curriculum.reward";

fn train(out: &std::path::Path, iterations: u64) {
    let mut args = vec!["train", SPEC, "--out", str_of(out), "--no-progress"];
    args.extend(TINY_RUN);
    let n = iterations.to_string();
    args.extend(["--iterations", n.as_str()]);
    pbrsc_ok(&args);
}

/// Every row's statistics without timings (the shared `outcome`).
fn outcome_of(run: &std::path::Path) -> Vec<serde_json::Value> {
    outcome(&read_metrics_log(&RunFolder::open(run).unwrap()).unwrap())
}

#[test]
fn scheduled_weights_and_constants_are_logged_and_a_resume_continues_them() {
    let scratch = Scratch::new("curriculum");
    let straight = scratch.path("straight");
    train(&straight, 4);
    let (header, rows) = read_csv(&straight.join("metrics.csv"));
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let (steps, action_rate, upright) = (
        col("env_steps"),
        col("weight:action_rate"),
        col("weight:upright"),
    );
    assert!(!header.iter().any(|h| h == "weight:height"), "{header:?}");
    // TINY_RUN: 4 envs x 8 steps = 32 env steps an iteration.
    let got: Vec<(u64, f64, f64)> = rows
        .iter()
        .map(|r| {
            let f = |c: usize| r[c].parse::<f64>().unwrap();
            (r[steps].parse().unwrap(), f(action_rate), f(upright))
        })
        .collect();
    // action_rate: x0.25 until 1 iteration is done, x2 at 3, linear between;
    // upright (a potential here): x1 until 96 env steps are done, then x0.5.
    let want = [
        (32, -0.0025, -1.0),
        (64, -0.0025, -1.0),
        (96, -0.01125, -1.0),
        (128, -0.02, -0.5),
    ];
    for ((s, a, u), (ws, wa, wu)) in got.iter().zip(want) {
        assert_eq!(*s, ws);
        assert!((a - wa).abs() < 1e-8 && (u - wu).abs() < 1e-8, "{got:?}");
    }
    assert_eq!(got.len(), 4);
    // clearance (0.5 m): x0.5 at the start, linear to x1.5 at 4 iterations done.
    let clearance: Vec<f64> = rows
        .iter()
        .map(|r| r[col("constant:clearance")].parse().unwrap())
        .collect();
    for (got, want) in clearance.iter().zip([0.25, 0.375, 0.5, 0.625]) {
        assert!((got - want).abs() < 1e-7, "{clearance:?}");
    }
    // `pbrsc play` takes the checkpoint's progress: alive's factor is 2/4
    // at checkpoint 2 and 1 at checkpoint 4, times dt (0.01 s) per step.
    for (checkpoint, want) in [("2", 0.005), ("4", 0.01)] {
        let out = scratch.path(&format!("play-{checkpoint}"));
        pbrsc_ok(&[
            "play",
            str_of(&straight),
            "--checkpoint",
            checkpoint,
            "--seconds",
            "0.05",
            "--envs",
            "2",
            "--no-animation",
            "--out",
            str_of(&out),
        ]);
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        let alive = summary["mean_term_reward_per_step"]["alive"]
            .as_f64()
            .unwrap();
        assert!(
            (alive - want).abs() < 1e-7,
            "checkpoint {checkpoint}: {alive}"
        );
        // `pbrsc eval` takes the progress it is given (0 unless told).
        let trajectory = out.join("trajectory.csv");
        let rewards = out.join("rewards.csv");
        for (progress, factor) in [(None, 0.0), (Some(checkpoint), want / 0.01)] {
            let mut args = vec![
                "eval",
                SPEC,
                "--trajectory",
                str_of(&trajectory),
                "--out",
                str_of(&rewards),
            ];
            args.extend(progress.map(|p| ["--progress", p]).into_iter().flatten());
            pbrsc_ok(&args);
            let (header, rows) = read_csv(&rewards);
            let at = header.iter().position(|h| h == "alive").unwrap();
            for row in &rows {
                let value: f64 = row[at].parse().unwrap();
                assert!(
                    (value - 0.01 * factor).abs() < 1e-7,
                    "{progress:?}: {value}"
                );
            }
        }
    }
    let resumed = scratch.path("resumed");
    train(&resumed, 2);
    pbrsc_ok(&[
        "train",
        "--resume",
        str_of(&resumed),
        "--no-progress",
        "--iterations",
        "4",
    ]);
    assert_eq!(outcome_of(&straight), outcome_of(&resumed));
}
