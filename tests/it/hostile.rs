//! Issue 41's defects of input, through the binary: a bench report without a
//! finite return, numbers that are finite as f64 but not as the f32 they are
//! used as, inputs without a bound in size or type, a run whose spec cannot
//! be read back, a resume after a thread count was edited.

use std::io::Write;
use std::path::Path;
use std::time::{Duration, Instant};

use crate::study::study_args;
use crate::support::binary::{Scratch, TINY_RUN, command, pbrsc, pbrsc_ok, refused, str_of, text};

fn tiny_train<'a>(spec: &'a str, out: &'a Path, extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec!["train", spec, "--out", str_of(out)];
    args.extend(TINY_RUN);
    args.extend(["--iterations", "1", "--no-progress"]);
    args.extend(extra);
    args
}

#[test]
fn a_bench_of_one_seed_without_a_finished_episode_is_reported() {
    let scratch = Scratch::new("hostile-bench");
    let out = scratch.path("study");
    // 20 s episodes: no episode of one 8-step iteration ends, no final return.
    let extra = [
        "--seeds",
        "1",
        "--iterations",
        "1",
        "--set",
        "env.reset.episode_s=20",
    ];
    let args = study_args("bench", "specs/shaped.reward", &out, &extra);
    let ran = pbrsc(&args);
    let err = text(&ran.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(ran.status.code(), Some(0), "{err}");
    let again = pbrsc(&[&args[..], &["--report-only"]].concat());
    let err = text(&again.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(again.status.code(), Some(0), "{err}");
    assert!(out.join("report/summary.json").is_file());
}

#[test]
fn numbers_finite_as_f64_but_not_as_f32_are_refused_naming_where() {
    let scratch = Scratch::new("hostile-f32");
    let big = scratch.path("big.reward");
    std::fs::write(&big, "env humanoid\nreward r 1e300 z/1 m\n").unwrap();
    refused(&["check", str_of(&big)], "does not fit in f32");
    let tiny = scratch.path("gamma.reward");
    let text = "env humanoid\ngamma_s = 1e-320\nreward r 1 z/1 m\npotential p 1 z/1 m\n";
    std::fs::write(&tiny, text).unwrap();
    refused(&["check", str_of(&tiny)], "gamma_s");
    refused(
        &["compile", "specs/shaped.reward", "--weight", "height=1e39"],
        "height",
    );
    let out = scratch.path("sweep");
    for scales in ["1e39", "1e300"] {
        let extra = ["--term", "height", "--form", "direct", "--scales", scales];
        let mut args = study_args("sweep", "specs/shaped.reward", &out, &extra);
        args.extend(["--seeds", "1"]);
        refused(&args, "does not fit in f32");
        assert!(!out.exists(), "a refused sweep made {}", out.display());
    }
    let mut args = vec!["bench", "specs/shaped.reward", "--out", str_of(&out)];
    args.extend([
        "--seeds",
        "1",
        "--variants",
        "pbrs",
        "--probe-seconds",
        "1e300",
    ]);
    args.extend(TINY_RUN);
    refused(&args, "--probe-seconds");
    assert!(!out.exists(), "a refused bench made {}", out.display());
    for (flag, value) in [("--threads-per-job", "100000"), ("--nice", "100000")] {
        let mut args = vec!["bench", "specs/shaped.reward", "--out", str_of(&out)];
        args.extend(["--seeds", "1", "--variants", "pbrs", flag, value]);
        args.extend(TINY_RUN);
        refused(&args, flag);
        assert!(!out.exists(), "a refused bench made {}", out.display());
    }
    let run = scratch.path("run");
    let args = tiny_train("specs/pbrs.reward", &run, &["--set", "ppo.gamma=1e-320"]);
    refused(&args, "ppo.gamma");
}

/// Runs `pbrsc args` for at most `limit`; whether it failed with `needle`.
fn fails_within(args: &[&str], limit: Duration, needle: &str) {
    let mut child = command(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > limit {
            child.kill().unwrap();
            child.wait().unwrap();
            panic!("{args:?} still ran after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().unwrap();
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
    assert!(
        err.contains(needle),
        "{args:?}: expected `{needle}` in {err}"
    );
}

fn mkfifo(path: &Path) {
    let c = std::ffi::CString::new(str_of(path)).unwrap();
    // SAFETY: a NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
}

#[test]
fn every_input_is_a_regular_file_of_bounded_size() {
    let scratch = Scratch::new("hostile-inputs");
    let fifo = scratch.path("fifo");
    mkfifo(&fifo);
    let huge = scratch.path("huge");
    std::fs::File::create(&huge)
        .unwrap()
        .set_len(3 << 30)
        .unwrap();
    let spec = scratch.path("w.reward");
    std::fs::write(&spec, "env humanoid\nreward a 1 z/1 m\n").unwrap();
    let limit = Duration::from_secs(20);
    for (input, needle) in [(&fifo, "not a regular file"), (&huge, "larger than")] {
        let eval = ["eval", str_of(&spec), "--trajectory", str_of(input)];
        fails_within(&eval, limit, needle);
        let run = scratch.path("run");
        let train = tiny_train(str_of(&spec), &run, &["--config", str_of(input)]);
        fails_within(&train, limit, needle);
        assert!(!run.exists());
    }
}

/// The peak resident memory of `pbrsc args` (KiB), which must succeed.
// The child is reaped by wait4 (which also gives its resource usage), not `wait`.
#[allow(clippy::zombie_processes)]
fn peak_kib(args: &[&str]) -> i64 {
    let child = command(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut status = 0;
    // SAFETY: wait4 on our own child, with valid out-pointers.
    let usage = unsafe {
        let mut usage: libc::rusage = std::mem::zeroed();
        let pid = child.id() as libc::pid_t;
        assert_eq!(libc::wait4(pid, &mut status, 0, &mut usage), pid);
        usage
    };
    assert!(
        libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0,
        "{args:?}"
    );
    usage.ru_maxrss
}

#[test]
fn the_trajectory_is_streamed() {
    let scratch = Scratch::new("hostile-stream");
    let spec = scratch.path("w.reward");
    std::fs::write(&spec, "env humanoid\nreward a 1 z/1 m\n").unwrap();
    let csv = scratch.path("t.csv");
    let write_rows = |path: &std::path::Path, n: usize| {
        let mut file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
        writeln!(file, "z,dt,done").unwrap();
        for i in 0..n {
            writeln!(file, "0.{},0.02,{}", i % 10, u8::from(i % 50 == 49)).unwrap();
        }
    };
    write_rows(&csv, 300_000);
    let small = scratch.path("small.csv");
    write_rows(&small, 3_000);
    let out = scratch.path("r.csv");
    let peak = |trajectory: &std::path::Path| {
        let args = ["eval", str_of(&spec), "--trajectory", str_of(trajectory)];
        peak_kib(&[&args[..], &["--out", str_of(&out)]].concat())
    };
    // A child's peak includes the test process's own high-water mark (Linux
    // counts the memory a child shares before it execs), which the tests
    // running beside this one raise: the growth over a 3,000-row run is
    // what the trajectory's length costs.
    let base = peak(&small);
    let kib = peak(&csv);
    let rows = std::fs::read_to_string(&out).unwrap().lines().count();
    assert_eq!(rows, 300_001);
    assert!(
        kib - base < 64 * 1024,
        "eval of 300,000 rows peaked at {kib} KiB, of 3,000 at {base} KiB"
    );
}

#[test]
fn a_run_whose_spec_is_read_twice_or_named_manifest_json_is_resumed_played_and_exported() {
    let scratch = Scratch::new("hostile-copies");
    let dir = scratch.path("spec");
    std::fs::create_dir(&dir).unwrap();
    std::fs::write(dir.join("part.reward"), "reward b 1 z/1 m\n").unwrap();
    std::os::unix::fs::symlink("part.reward", dir.join("alias.reward")).unwrap();
    let main =
        "env humanoid\ninclude \"part.reward\"\ninclude \"alias.reward\"\nreward a 1 z/1 m\n";
    std::fs::write(dir.join("main.reward"), main).unwrap();
    std::fs::write(
        dir.join("manifest.json"),
        "env humanoid\nreward a 1 z/1 m\n",
    )
    .unwrap();
    for name in ["main.reward", "manifest.json"] {
        let run = scratch.path(&format!("run-{name}"));
        let spec = dir.join(name);
        pbrsc_ok(&tiny_train(str_of(&spec), &run, &[]));
        let r = str_of(&run);
        pbrsc_ok(&["train", "--resume", r, "--iterations", "2", "--no-progress"]);
        pbrsc_ok(&["export", r]);
        pbrsc_ok(&["play", r, "--seconds", "0.1", "--envs", "1"]);
    }
}

#[test]
fn an_edited_thread_count_does_not_block_a_resume() {
    let scratch = Scratch::new("hostile-threads");
    let run = scratch.path("run");
    pbrsc_ok(&tiny_train(
        "specs/pbrs.reward",
        &run,
        &["--set", "env.threads=1"],
    ));
    let path = run.join("config.toml");
    let config = std::fs::read_to_string(&path).unwrap();
    assert!(config.contains("threads = 1"), "{config}");
    std::fs::write(&path, config.replacen("threads = 1", "threads = 2", 1)).unwrap();
    let r = str_of(&run);
    pbrsc_ok(&["train", "--resume", r, "--iterations", "2", "--no-progress"]);
}

#[test]
fn a_resume_that_fails_names_its_checkpoint_once() {
    let scratch = Scratch::new("hostile-once");
    let (r1, r2) = (scratch.path("r1"), scratch.path("r2"));
    let other = scratch.path("w.reward");
    std::fs::write(&other, "env humanoid\nreward a 1 z/1 m\n").unwrap();
    pbrsc_ok(&tiny_train("specs/pbrs.reward", &r1, &[]));
    pbrsc_ok(&tiny_train(str_of(&other), &r2, &[]));
    // Same settings, another program: the trainer refuses it.
    let name = "checkpoints/iter_000001.ckpt";
    std::fs::copy(r2.join(name), r1.join(name)).unwrap();
    let resume = ["train", "--resume", str_of(&r1), "--iterations", "2"];
    let err = refused(&resume, "does not fit this run");
    assert_eq!(err.matches("iter_000001.ckpt").count(), 1, "{err}");
}
