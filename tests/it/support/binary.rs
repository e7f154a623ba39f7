//! The one way the tests run the `pbrsc` binary, and what they share around
//! it: scratch folders, tiny runs, reading the files the runs make.

use std::path::Path;
use std::process::{Command, Output};

/// The real binary with `args`, to run from the crate root (so `specs/`
/// resolves); for tests that set its environment or spawn it.
pub fn command(args: &[&str]) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_pbrsc"));
    command.args(args).current_dir(env!("CARGO_MANIFEST_DIR"));
    command
}

/// Runs the real binary to its end and returns what it printed.
pub fn pbrsc(args: &[&str]) -> Output {
    command(args).output().expect("the binary runs")
}

pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// Runs `pbrsc args` and insists it succeeded; returns its standard output.
pub fn pbrsc_ok(args: &[&str]) -> String {
    let out = pbrsc(args);
    assert_eq!(
        out.status.code(),
        Some(0),
        "pbrsc {args:?} failed:\n{}\n{}",
        text(&out.stdout),
        text(&out.stderr)
    );
    text(&out.stdout)
}

/// Runs `pbrsc args`, insists it failed (exit 1, no panic) saying `needle`;
/// returns its standard error.
pub fn refused(args: &[&str], needle: &str) -> String {
    let out = pbrsc(args);
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    assert!(
        err.contains(needle),
        "{args:?}: expected `{needle}` in {err}"
    );
    err
}

pub use super::scratch::Scratch;

pub fn str_of(path: &Path) -> &str {
    path.to_str().expect("a UTF-8 temp path")
}

/// Trains a tiny run (8 robots, 2 iterations, a checkpoint after each) in
/// `out`: enough robots that some fall within the two iterations.
/// Settings small enough for a debug build: 4 robots, 8 steps per
/// iteration, small networks, 0.1 s episodes (so that episodes end and have
/// returns), a checkpoint after every iteration.
pub const TINY_RUN: [&str; 14] = [
    "--envs",
    "4",
    "--set",
    "ppo.num_steps_per_env=8",
    "--set",
    "ppo.num_mini_batches=2",
    "--set",
    "ppo.actor_hidden_dims=[32,32]",
    "--set",
    "ppo.critic_hidden_dims=[32,32]",
    "--set",
    "env.reset.episode_s=0.1",
    "--set",
    "checkpoint_every=1",
];

pub fn train_tiny(out: &Path, extra: &[&str]) {
    let mut args = vec![
        "train",
        "specs/pbrs.reward",
        "--envs",
        "8",
        "--iterations",
        "2",
        "--set",
        "checkpoint_every=1",
        "--no-progress",
        "--out",
        str_of(out),
    ];
    args.extend_from_slice(extra);
    pbrsc_ok(&args);
}

/// A CSV file as its header and rows of cells.
pub fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut reader = csv::Reader::from_path(path).expect("a readable CSV");
    let header = reader
        .headers()
        .expect("a header")
        .iter()
        .map(String::from)
        .collect();
    let rows = reader
        .records()
        .map(|r| {
            r.expect("a well-formed row")
                .iter()
                .map(String::from)
                .collect()
        })
        .collect();
    (header, rows)
}

/// The column named `name` of a CSV, parsed.
pub fn column<T: std::str::FromStr>(header: &[String], rows: &[Vec<String>], name: &str) -> Vec<T>
where
    T::Err: std::fmt::Debug,
{
    let at = header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column `{name}` in {header:?}"));
    rows.iter()
        .map(|r| r[at].parse().expect("a number"))
        .collect()
}

pub fn read_json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).expect("a readable JSON file");
    serde_json::from_str(&text).expect("valid JSON")
}

pub fn is_png(path: &Path) -> bool {
    std::fs::read(path).is_ok_and(|b| b.starts_with(b"\x89PNG\r\n\x1a\n"))
}

/// The number of images in a GIF (which must start with the GIF magic).
pub fn gif_frames(path: &Path) -> usize {
    let bytes = std::fs::read(path).expect("a readable GIF");
    assert!(bytes.starts_with(b"GIF89a") || bytes.starts_with(b"GIF87a"));
    let mut decoder = gif::DecodeOptions::new()
        .read_info(bytes.as_slice())
        .expect("a decodable GIF");
    let mut n = 0;
    while decoder
        .read_next_frame()
        .expect("a decodable frame")
        .is_some()
    {
        n += 1;
    }
    n
}

/// A run's metrics without the timings (which differ run to run): every
/// statistic of what was simulated and learned, bit for bit.
pub fn outcome(log: &pbrsc_run::MetricsLog) -> Vec<serde_json::Value> {
    let timings = [
        "wall_seconds",
        "env_steps_per_second",
        "rollout_seconds",
        "env_seconds",
        "learn_seconds",
    ];
    log.rows
        .iter()
        .map(|r| {
            let mut value = serde_json::to_value(r).unwrap();
            let object = value.as_object_mut().unwrap();
            object.retain(|k, _| !timings.contains(&k.as_str()));
            assert!(object.contains_key("entropy") && object.contains_key("terms"));
            value
        })
        .collect()
}
