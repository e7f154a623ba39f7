//! `pbrsc play` through the binary: its files agree with each other and with
//! `pbrsc eval`, its switches reach the output, and bad input writes nothing.

use crate::support::binary::*;
use std::path::{Path, PathBuf};

/// A tiny trained run (checkpoints 1 and 2) inside `scratch`.
fn trained_run(scratch: &Scratch) -> PathBuf {
    let run = scratch.path("run");
    train_tiny(&run, &[]);
    run
}

const TRACKING_HEADER: &str = "step,time_s,robot,cmd_vx,cmd_vy,cmd_yaw_rate,vx,vy,vz,yaw_rate,height,failed,reward,\
term:lin_vel,term:ang_vel,term:action_rate,term:action_rate2,term:torques,term:torque_limits,\
term:joint_limits,term:termination,term:orientation,term:height,term:joint_reg";

fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

#[test]
fn play_writes_a_summary_that_its_tracking_csv_and_plot_agree_with() {
    let scratch = Scratch::new("play-files");
    let run = trained_run(&scratch);
    let out = scratch.path("play");
    let printed = pbrsc_ok(&[
        "play",
        str_of(&run),
        "--seconds",
        "1",
        "--envs",
        "3",
        "--out",
        str_of(&out),
    ]);
    assert!(
        printed.contains("forward velocity  commanded +1.000 m/s"),
        "{printed}"
    );
    // Its robots fall within the second played: nothing is settled.
    assert!(
        printed.contains("settled           none: every robot fell within 1 s"),
        "{printed}"
    );
    let summary = read_json(&out.join("summary.json"));
    assert_eq!(summary["iteration"], 2);
    assert_eq!(summary["steps"], 100);
    assert_eq!(summary["n_envs"], 3);
    assert_eq!(summary["seconds"], 1.0);
    assert_eq!(summary["command"], serde_json::json!([1.0, 0.0, 0.0]));
    assert_eq!(summary["sampled_actions"], false);
    assert_eq!(summary["observation_noise"], false);
    assert_eq!(summary["pushes"], false);
    assert_eq!(summary["variant"], "PBRS");
    assert!(
        summary["checkpoint"]
            .as_str()
            .unwrap()
            .ends_with("iter_000002.ckpt")
    );

    let (header, rows) = read_csv(&out.join("tracking.csv"));
    assert_eq!(header.join(","), TRACKING_HEADER);
    assert_eq!(rows.len(), 100 * 3);
    let vx: Vec<f64> = column(&header, &rows, "vx");
    let height: Vec<f64> = column(&header, &rows, "height");
    let failed: Vec<u8> = column(&header, &rows, "failed");
    let f = |key: &str| summary[key].as_f64().unwrap();
    assert!((mean(&vx) - f("mean_vx")).abs() < 1e-6);
    assert!((mean(&height) - f("mean_height")).abs() < 1e-6);
    let errors: Vec<f64> = vx.iter().map(|v| (v - 1.0).abs()).collect();
    assert!((mean(&errors) - f("mean_abs_vx_error")).abs() < 1e-6);
    let falls = failed.iter().filter(|&&x| x == 1).count();
    assert_eq!(summary["falls"], falls);

    // The plot's panel titles print the summary's figures.
    let svg = std::fs::read_to_string(out.join("tracking.svg")).unwrap();
    for title in [
        format!("forward velocity: mean {:.3} m/s", f("mean_vx")),
        format!("mean |error| {:.3} m/s", f("mean_abs_vx_error")),
        format!("mean |error| {:.3} rad/s", f("mean_abs_yaw_rate_error")),
        format!("base height: mean {:.3} m", f("mean_height")),
        format!("falls: {falls} ("),
    ] {
        assert!(svg.contains(&title), "the plot lacks `{title}`");
    }
    assert!(is_png(&out.join("tracking.png")));

    // One GIF image per 4th step (0.04 s at 100 Hz), and one per step robot 0 fell on.
    let animation = &summary["animation"];
    assert_eq!(animation["every_steps"], 4);
    let robot0_fell_off_grid = rows
        .iter()
        .zip(&failed)
        .filter(|(r, f)| r[2] == "0" && **f == 1 && (r[0].parse::<usize>().unwrap() - 1) % 4 != 0)
        .count();
    let frames = gif_frames(&out.join("robot.gif"));
    assert_eq!(frames, 25 + robot0_fell_off_grid);
    assert_eq!(animation["frames"], frames);
}

#[test]
fn play_reports_the_tracking_from_a_second_into_each_episode() {
    let scratch = Scratch::new("play-settled");
    // A tiny run's robots fall within a second; without terminations none
    // ends its episode, so a 2-s playback has settled steps.
    let run = scratch.path("run");
    train_tiny(
        &run,
        &[
            "--set",
            "env.terminations.contact_links=[]",
            "--set",
            "env.terminations.max_tilt=1.0",
            "--set",
            "env.terminations.min_height=-10",
        ],
    );
    let out = scratch.path("play");
    let printed = pbrsc_ok(&[
        "play",
        str_of(&run),
        "--seconds",
        "2",
        "--envs",
        "3",
        "--out",
        str_of(&out),
        "--no-animation",
        "--command",
        "0.5,0,0.3",
    ]);
    let summary = read_json(&out.join("summary.json"));
    let settled = &summary["settled"];
    let f = |key: &str| settled[key].as_f64().unwrap();
    assert!(
        printed.contains("settled, from 1 s into each episode"),
        "{printed}"
    );
    assert!(printed.contains(&format!("mean |error| {:.3} m/s", f("mean_abs_vx_error"))));

    // Recount from the tracking rows: a robot's episode restarts after the
    // step it fell on, and a step is settled from its 100th (1 s at 100 Hz).
    let (header, rows) = read_csv(&out.join("tracking.csv"));
    let vx: Vec<f64> = column(&header, &rows, "vx");
    let yaw_rate: Vec<f64> = column(&header, &rows, "yaw_rate");
    let failed: Vec<u8> = column(&header, &rows, "failed");
    let robot: Vec<usize> = column(&header, &rows, "robot");
    let mut into_episode = [0_usize; 3];
    let mut settled_rows = Vec::new();
    for i in 0..rows.len() {
        into_episode[robot[i]] += 1;
        if into_episode[robot[i]] >= 100 {
            settled_rows.push(i);
        }
        if failed[i] == 1 {
            into_episode[robot[i]] = 0;
        }
    }
    assert!(!settled_rows.is_empty(), "no robot stayed up for a second");
    let over =
        |g: &dyn Fn(usize) -> f64| mean(&settled_rows.iter().map(|&i| g(i)).collect::<Vec<_>>());
    assert_eq!(f("share"), settled_rows.len() as f64 / rows.len() as f64);
    assert!((over(&|i| vx[i]) - f("mean_vx")).abs() < 1e-6);
    assert!((over(&|i| (vx[i] - 0.5).abs()) - f("mean_abs_vx_error")).abs() < 1e-6);
    assert!((over(&|i| yaw_rate[i]) - f("mean_yaw_rate")).abs() < 1e-6);
    assert!((over(&|i| (yaw_rate[i] - 0.3).abs()) - f("mean_abs_yaw_rate_error")).abs() < 1e-6);
}

/// The rows of robot 0's trajectory that are played steps (not reset states),
/// by `eval`'s rule: a row after one with `done` set starts an episode.
fn played_rows(trajectory: &Path) -> Vec<bool> {
    let (header, rows) = read_csv(trajectory);
    let done: Vec<f32> = column(&header, &rows, "done");
    (0..rows.len())
        .map(|i| i > 0 && done[i - 1] == 0.0)
        .collect()
}

#[test]
fn eval_recomputes_the_rewards_recorded_during_play_bit_for_bit() {
    let scratch = Scratch::new("play-eval");
    let run = trained_run(&scratch);
    let out = scratch.path("play");
    pbrsc_ok(&[
        "play",
        str_of(&run),
        "--seconds",
        "1.2",
        "--envs",
        "2",
        "--out",
        str_of(&out),
        "--no-animation",
        "--command",
        "0.5,0,-0.5",
    ]);
    let spec = run.join("spec/pbrs.reward");
    let rewards = scratch.path("rewards.csv");
    pbrsc_ok(&[
        "eval",
        str_of(&spec),
        "--trajectory",
        str_of(&out.join("trajectory.csv")),
        "--out",
        str_of(&rewards),
    ]);
    let (eval_header, eval_rows) = read_csv(&rewards);
    let (header, rows) = read_csv(&out.join("tracking.csv"));
    let played = played_rows(&out.join("trajectory.csv"));
    assert_eq!(eval_rows.len(), played.len());
    let robot0: Vec<&Vec<String>> = rows.iter().filter(|r| r[2] == "0").collect();
    assert_eq!(played.iter().filter(|&&p| p).count(), robot0.len());
    assert_eq!(robot0.len(), 120);
    // Robot 0 falls at least once, so a reset row sits inside the trajectory.
    assert!(
        played.len() > 121,
        "robot 0 never fell: the reset path is untested"
    );
    let reward_at = header.iter().position(|h| h == "reward").unwrap();
    let eval_names: Vec<String> = eval_header[2..]
        .iter()
        .map(|n| format!("term:{n}"))
        .collect();
    assert_eq!(eval_names[..], header[reward_at + 1..]);
    let steps = eval_rows
        .iter()
        .zip(&played)
        .filter(|(_, p)| **p)
        .map(|(r, _)| r);
    for (eval_row, play_row) in steps.zip(&robot0) {
        let evaluated: Vec<f32> = eval_row[1..].iter().map(|v| v.parse().unwrap()).collect();
        let recorded: Vec<f32> = play_row[reward_at..]
            .iter()
            .map(|v| v.parse().unwrap())
            .collect();
        assert_eq!(evaluated, recorded, "step {}", play_row[0]);
    }
}

#[test]
fn switches_reach_the_summary_and_pick_their_own_folder() {
    let scratch = Scratch::new("play-switches");
    let run = trained_run(&scratch);
    pbrsc_ok(&[
        "play",
        str_of(&run),
        "--checkpoint",
        "1",
        "--sample",
        "--noise",
        "--pushes",
        "--seconds",
        "0.3",
        "--envs",
        "2",
        "--no-animation",
        "--seed",
        "3",
    ]);
    let out = run.join("play/iter_000001-vx1_vy0_wz0-sample-noise-pushes-seed3");
    let summary = read_json(&out.join("summary.json"));
    assert_eq!(summary["iteration"], 1);
    assert_eq!(summary["sampled_actions"], true);
    assert_eq!(summary["observation_noise"], true);
    assert_eq!(summary["pushes"], true);
    assert_eq!(summary["seed"], 3);
    assert!(summary["animation"].is_null());
    assert!(!out.join("robot.gif").exists());
    // Sampled actions are not the mean: the same start, other motion.
    let mean_out = run.join("play/mean");
    let mean_args = [
        "play",
        str_of(&run),
        "--checkpoint",
        "1",
        "--seconds",
        "0.3",
        "--envs",
        "2",
        "--no-animation",
        "--seed",
        "3",
        "--out",
        str_of(&mean_out),
    ];
    pbrsc_ok(&mean_args);
    let mean_summary = read_json(&mean_out.join("summary.json"));
    assert_ne!(mean_summary["mean_vx"], summary["mean_vx"]);
    // The same settings give the same figures.
    pbrsc_ok(&mean_args);
    assert_eq!(read_json(&mean_out.join("summary.json")), mean_summary);
}

/// Copies a run folder without its checkpoints.
fn copy_without_checkpoints(from: &Path, to: &Path) {
    std::fs::create_dir_all(to.join("spec")).unwrap();
    std::fs::copy(from.join("config.toml"), to.join("config.toml")).unwrap();
    for entry in std::fs::read_dir(from.join("spec")).unwrap() {
        let entry = entry.unwrap();
        std::fs::copy(entry.path(), to.join("spec").join(entry.file_name())).unwrap();
    }
}

#[test]
fn bad_input_is_a_clear_error_and_writes_nothing() {
    let scratch = Scratch::new("play-errors");
    let trained = trained_run(&scratch);
    let run = str_of(&trained);
    let bare = scratch.path("no-checkpoints");
    copy_without_checkpoints(&trained, &bare);
    let empty = scratch.path("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let cases: [(&[&str], &str); 9] = [
        (
            &[str_of(&empty)],
            "is not a run folder (it has no config.toml)",
        ),
        (&[str_of(&bare)], "has no checkpoint yet"),
        (
            &[run, "--checkpoint", "7"],
            "has no checkpoint of iteration 7 (it has: 1, 2)",
        ),
        (
            &[run, "--command", "1,0"],
            "2 parts; expected three numbers `vx,vy,wz`",
        ),
        (
            &[run, "--command", "1,fast,0"],
            "`fast` is not a finite number",
        ),
        (
            &[run, "--seconds", "0"],
            "expected a positive number of seconds",
        ),
        (
            &[run, "--seconds", "-1"],
            "expected a positive number of seconds",
        ),
        (
            &[run, "--seconds", "0.001"],
            "shorter than one control step",
        ),
        (&[run, "--envs", "0"], "at least 1"),
    ];
    for (i, (args, message)) in cases.iter().enumerate() {
        let out_dir = scratch.path(&format!("out{i}"));
        let mut full = vec!["play"];
        full.extend_from_slice(args);
        full.extend(["--out", str_of(&out_dir)]);
        let result = pbrsc(&full);
        let stderr = text(&result.stderr);
        assert_ne!(result.status.code(), Some(0), "{full:?} succeeded");
        assert!(stderr.contains(message), "{full:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
        assert!(!out_dir.exists(), "{full:?} wrote {}", out_dir.display());
    }
}

#[test]
fn play_says_which_engine_trained_and_which_played() {
    let scratch = Scratch::new("play-engines");
    let run = scratch.path("impulse");
    train_tiny(&run, &["--set", "env.sim.engine=rapier-impulse"]);
    let play = |extra: &[&str], out: &str| {
        let out = scratch.path(out);
        let mut args = vec![
            "play",
            str_of(&run),
            "--seconds",
            "0.1",
            "--envs",
            "2",
            "--no-animation",
            "--out",
            str_of(&out),
        ];
        args.extend_from_slice(extra);
        let printed = pbrsc_ok(&args);
        (printed, read_json(&out.join("summary.json")))
    };
    // Impulse joints are not the study's robot: judged on the exact engine.
    let (printed, summary) = play(&[], "exact");
    assert!(
        printed.contains("trained on rapier-impulse, played on articulated"),
        "{printed}"
    );
    assert_eq!(summary["trained_engine"], "rapier-impulse");
    assert_eq!(summary["played_engine"], "articulated");
    let (printed, summary) = play(&["--engine", "rapier-impulse"], "asked");
    assert!(printed.contains("played on rapier-impulse"), "{printed}");
    assert_eq!(summary["played_engine"], "rapier-impulse");
    let bad = pbrsc(&["play", str_of(&run), "--engine", "physx"]);
    let err = text(&bad.stderr);
    assert_eq!(bad.status.code(), Some(2), "{err}");
    assert!(
        err.contains("not an engine; one of articulated, rapier-multibody, rapier-impulse"),
        "{err}"
    );
}
