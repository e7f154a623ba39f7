//! The crash-and-damage suite, through the binary: SIGKILL at seeded random
//! moments and at a checkpoint's rename, concurrent writers of one run or one
//! study, SIGINT twice, SIGTERM, a torn metrics line, a truncated config,
//! edited checkpoint metadata, an oversized `--envs`. Each case checks that
//! no iteration is duplicated or missing, that no damaged value is used
//! silently, that an error says what and why, and that the next ordinary
//! command works (ARCHITECTURE.md, "The durability contract").

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Stdio};
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

use pbrsc_run::{MetricsLog, RunFolder, read_metrics_log};

use crate::support::binary::{
    Scratch, TINY_RUN, command, outcome, pbrsc, pbrsc_ok, read_csv, str_of, text,
};

fn start_args(out: &Path, iterations: u64) -> Vec<String> {
    let mut args: Vec<String> = ["train", "specs/pbrs.reward", "--out", str_of(out)]
        .map(String::from)
        .to_vec();
    args.extend(TINY_RUN.map(String::from));
    args.push("--no-progress".into());
    args.extend(["--iterations".into(), iterations.to_string()]);
    args
}

fn resume_args(out: &Path, iterations: Option<u64>) -> Vec<String> {
    let mut args: Vec<String> = ["train", "--resume", str_of(out), "--no-progress"]
        .map(String::from)
        .to_vec();
    if let Some(n) = iterations {
        args.extend(["--iterations".into(), n.to_string()]);
    }
    args
}

/// What a user does next: resume a run folder, or start again one whose
/// start was killed before it had a config.
fn continue_args(out: &Path, iterations: u64) -> Vec<String> {
    if out.join("config.toml").exists() {
        resume_args(out, None)
    } else {
        start_args(out, iterations)
    }
}

fn refs(args: &[String]) -> Vec<&str> {
    args.iter().map(String::as_str).collect()
}

/// A running `pbrsc` whose standard error is read line by line as it comes.
struct Running {
    child: Child,
    lines: Receiver<String>,
    seen: Vec<String>,
}

impl Running {
    fn spawn(args: &[String], hook: Option<&str>) -> Running {
        let mut command = command(&refs(args));
        if let Some(point) = hook {
            command.env("PBRSC_TEST_HOOK", point);
        }
        let mut child = command
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("the binary starts");
        let stderr = child.stderr.take().unwrap();
        let (send, lines) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if send.send(line).is_err() {
                    break;
                }
            }
        });
        Running {
            child,
            lines,
            seen: Vec::new(),
        }
    }

    /// Waits up to `limit` for a line of standard error containing `needle`.
    fn wait_for(&mut self, needle: &str, limit: Duration) -> bool {
        let deadline = Instant::now() + limit;
        if self.seen.iter().any(|l| l.contains(needle)) {
            return true;
        }
        while let Some(left) = deadline.checked_duration_since(Instant::now()) {
            match self.lines.recv_timeout(left) {
                Ok(line) => {
                    let found = line.contains(needle);
                    self.seen.push(line);
                    if found {
                        return true;
                    }
                }
                Err(_) => return false,
            }
        }
        false
    }

    fn signal(&self, signal: i32) {
        // SAFETY: kill(2) on our own child's pid.
        unsafe {
            libc::kill(self.child.id() as libc::pid_t, signal);
        }
    }

    /// Waits for the end (up to `limit`); returns the exit code (128 + signal when killed).
    fn wait(&mut self, limit: Duration) -> i32 {
        let deadline = Instant::now() + limit;
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                use std::os::unix::process::ExitStatusExt;
                while let Ok(line) = self.lines.recv_timeout(Duration::from_millis(200)) {
                    self.seen.push(line);
                }
                return status
                    .code()
                    .unwrap_or_else(|| 128 + status.signal().unwrap());
            }
            assert!(
                Instant::now() < deadline,
                "still running after {limit:?}: {:?}",
                self.seen
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    fn kill(&mut self) {
        self.signal(libc::SIGKILL);
        self.wait(Duration::from_secs(10));
    }

    fn stderr(&self) -> String {
        self.seen.join("\n")
    }
}

fn has_checkpoint(run: &Path, iteration: u64) -> bool {
    run.join(format!(
        "checkpoints/{}",
        pbrsc_run::checkpoint_name(iteration)
    ))
    .is_file()
}

/// Waits for a checkpoint of `iteration` or later (older ones are pruned).
fn wait_for_checkpoint(running: &mut Running, run: &Path, iteration: u64) {
    let deadline = Instant::now() + Duration::from_secs(60);
    let reached = || {
        RunFolder::open(run)
            .ok()
            .and_then(|f| f.latest_checkpoint())
            .is_some_and(|(it, _)| it >= iteration)
    };
    while !reached() {
        assert!(
            running.child.try_wait().unwrap().is_none(),
            "ended before checkpoint {iteration}: {}",
            running.stderr()
        );
        assert!(Instant::now() < deadline, "no checkpoint {iteration}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Checks both metrics files hold iterations 1 to `n`, each once, the same
/// rows; returns the JSON log.
fn assert_metrics_complete(run: &Path, n: u64) -> MetricsLog {
    let log = read_metrics_log(&RunFolder::open(run).unwrap()).unwrap();
    assert_eq!(log.torn_line, None);
    let iterations: Vec<u64> = log.rows.iter().map(|r| r.iteration).collect();
    assert_eq!(iterations, (1..=n).collect::<Vec<_>>(), "{}", run.display());
    let (header, rows) = read_csv(&run.join("metrics.csv"));
    let at = header.iter().position(|h| h == "iteration").unwrap();
    let csv: Vec<u64> = rows.iter().map(|r| r[at].parse().unwrap()).collect();
    assert_eq!(csv, iterations, "metrics.csv and metrics.jsonl differ");
    log
}

fn straight_run(scratch: &Scratch, name: &str, n: u64, extra: &[&str]) -> MetricsLog {
    let run = scratch.path(name);
    let mut args = start_args(&run, n);
    args.extend(extra.iter().map(|s| s.to_string()));
    pbrsc_ok(&refs(&args));
    assert_metrics_complete(&run, n)
}

#[test]
fn identical_runs_log_identical_statistics_whatever_the_thread_count() {
    let scratch = Scratch::new("dur-same");
    let one = straight_run(&scratch, "one", 2, &["--set", "env.threads=1"]);
    let two = straight_run(&scratch, "two", 2, &["--set", "env.threads=2"]);
    assert_eq!(outcome(&one), outcome(&two));
}

/// A seeded sequence of moments (xorshift), so a failure can be replayed.
fn moments(seed: u64, count: usize, max_ms: u64) -> Vec<u64> {
    let mut state = seed;
    (0..count)
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            100 + state % max_ms
        })
        .collect()
}

#[test]
fn sigkill_at_seeded_moments_loses_and_repeats_nothing() {
    let scratch = Scratch::new("dur-kill");
    let run = scratch.path("run");
    // Killed four times at seeded moments measured from the run's own
    // progress (after it wrote a new checkpoint, so a fast machine cannot
    // finish the run first): mid-iteration, mid-checkpoint, anywhere.
    let n = 120;
    let mut killed_at = Vec::new();
    for ms in moments(14, 4, 60) {
        let before = RunFolder::open(&run)
            .ok()
            .and_then(|f| f.latest_checkpoint())
            .map(|c| c.0);
        let mut running = Running::spawn(&continue_args(&run, n), None);
        let deadline = Instant::now() + Duration::from_secs(120);
        while Instant::now() < deadline {
            let now = RunFolder::open(&run)
                .ok()
                .and_then(|f| f.latest_checkpoint())
                .map(|c| c.0);
            if now.is_some() && now != before {
                break;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        std::thread::sleep(Duration::from_millis(ms - 100));
        running.kill();
        let folder = RunFolder::open(&run).ok();
        killed_at.push(folder.and_then(|f| f.latest_checkpoint()).map(|c| c.0));
    }
    assert!(
        killed_at[0].is_none_or(|it| it < n),
        "the first kill came after the run had finished: {killed_at:?}"
    );
    pbrsc_ok(&refs(&continue_args(&run, n)));
    let killed = assert_metrics_complete(&run, n);
    assert_eq!(
        outcome(&killed),
        outcome(&straight_run(&scratch, "straight", n, &[]))
    );
    // Finished: the next resume has nothing to do and changes nothing.
    let before = std::fs::read(run.join("metrics.jsonl")).unwrap();
    let again = pbrsc_ok(&refs(&resume_args(&run, None)));
    assert!(again.contains("nothing to do"), "{again}");
    assert_eq!(std::fs::read(run.join("metrics.jsonl")).unwrap(), before);
}

#[test]
fn sigkill_at_the_checkpoint_rename_keeps_the_older_one_and_cleans_up() {
    let scratch = Scratch::new("dur-rename");
    let run = scratch.path("run");
    let hook = "rename:iter_000002.ckpt";
    let mut running = Running::spawn(&start_args(&run, 3), Some(hook));
    assert!(
        running.wait_for("paused at", Duration::from_secs(60)),
        "{}",
        running.stderr()
    );
    running.kill();
    assert!(has_checkpoint(&run, 1) && !has_checkpoint(&run, 2));
    let resumed = pbrsc_ok(&refs(&resume_args(&run, None)));
    assert!(
        resumed.contains("from") && resumed.contains("(iteration 1)"),
        "{resumed}"
    );
    assert!(resumed.contains("removed 1 temporary file"), "{resumed}");
    let left: Vec<_> = std::fs::read_dir(run.join("checkpoints"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(left.iter().all(|n| !n.contains(".tmp-")), "{left:?}");
    assert_metrics_complete(&run, 3);
}

#[test]
fn two_resumes_of_one_run_cannot_both_write_it() {
    let scratch = Scratch::new("dur-two-resumes");
    let run = scratch.path("run");
    pbrsc_ok(&refs(&start_args(&run, 1)));
    // The first holds the folder (paused before its checkpoint of iteration 2).
    let mut first = Running::spawn(&resume_args(&run, Some(3)), Some("rename:iter_000002.ckpt"));
    assert!(
        first.wait_for("paused at", Duration::from_secs(60)),
        "{}",
        first.stderr()
    );
    let second = pbrsc(&refs(&resume_args(&run, Some(3))));
    assert_eq!(second.status.code(), Some(1));
    let err = text(&second.stderr);
    assert!(
        err.contains("is being written by another pbrsc (pid ")
            && err.contains(&first.child.id().to_string()),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    first.kill();
    // The kernel released the lock with the process: the next resume works.
    pbrsc_ok(&refs(&resume_args(&run, Some(3))));
    assert_metrics_complete(&run, 3);
}

/// `bench` of one run, tiny, in `out`.
fn bench_args(out: &Path, iterations: u64) -> Vec<String> {
    let mut args: Vec<String> = [
        "bench",
        "specs/shaped.reward",
        "--out",
        str_of(out),
        "--seeds",
        "1",
        "--variants",
        "pbrs",
        "--no-report",
        "--iterations",
    ]
    .map(String::from)
    .to_vec();
    args.push(iterations.to_string());
    args.extend(TINY_RUN.iter().map(|s| s.to_string()));
    args
}

fn lock_is_free(path: &Path) -> bool {
    let file = std::fs::File::options().write(true).open(path).unwrap();
    file.try_lock().is_ok()
}

#[test]
fn two_benches_cannot_share_a_folder_and_a_killed_one_takes_its_runs_along() {
    let scratch = Scratch::new("dur-bench");
    let out = scratch.path("study");
    let run = out.join("runs/pbrs-seed1");
    let n = 40;
    // The study's train pauses 5 s before its checkpoint of iteration 3, so
    // that the study is surely running when the second one comes.
    let mut first = Running::spawn(&bench_args(&out, n), Some("rename:iter_000003.ckpt@5"));
    wait_for_checkpoint(&mut first, &run, 2);
    let second = pbrsc(&refs(&bench_args(&out, n)));
    assert_eq!(second.status.code(), Some(1));
    let err = text(&second.stderr);
    assert!(err.contains("is working on"), "{err}");
    // SIGKILL of the study: its job dies with it, and the job's train saves
    // a checkpoint and stops (the run folder's lock is released).
    first.kill();
    let deadline = Instant::now() + Duration::from_secs(30);
    while !lock_is_free(&run.join(".lock")) {
        assert!(Instant::now() < deadline, "the study's train outlived it");
        std::thread::sleep(Duration::from_millis(100));
    }
    let stopped = RunFolder::open(&run)
        .unwrap()
        .latest_checkpoint()
        .unwrap()
        .0;
    assert!(stopped < n, "the run finished before the kill");
    let log = std::fs::read_to_string(run.join("log.txt")).unwrap();
    let job_log = std::fs::read_to_string(out.join("logs/pbrs-seed1.log")).unwrap();
    assert!(
        log.contains("interrupted"),
        "{log}\n{job_log}\n{}",
        first.stderr()
    );
    // The same command again continues the run to its end.
    pbrsc_ok(&refs(&bench_args(&out, n)));
    assert_metrics_complete(&run, n);
}

#[test]
fn sigint_twice_quits_at_once_and_sigterm_saves_a_checkpoint() {
    let scratch = Scratch::new("dur-signals");
    let run = scratch.path("run");
    let n = 200;
    // The train pauses once it has seen the first signal, so that the
    // second one comes before its checkpoint (a tiny iteration ends at once).
    let mut running = Running::spawn(&start_args(&run, n), Some("interrupted"));
    wait_for_checkpoint(&mut running, &run, 1);
    running.signal(libc::SIGINT);
    assert!(
        running.wait_for("interrupt: saving a checkpoint", Duration::from_secs(10)),
        "{}",
        running.stderr()
    );
    running.signal(libc::SIGINT);
    assert_eq!(running.wait(Duration::from_secs(10)), 130);
    assert!(
        running.stderr().contains("quitting now"),
        "{}",
        running.stderr()
    );
    // SIGTERM (kill, systemd, Slurm) stops the resumed run with a checkpoint.
    let mut resumed = Running::spawn(&resume_args(&run, None), None);
    let from = RunFolder::open(&run)
        .unwrap()
        .latest_checkpoint()
        .unwrap()
        .0;
    wait_for_checkpoint(&mut resumed, &run, from + 1);
    resumed.signal(libc::SIGTERM);
    assert_eq!(resumed.wait(Duration::from_secs(30)), 130);
    let err = resumed.stderr();
    let at = RunFolder::open(&run)
        .unwrap()
        .latest_checkpoint()
        .unwrap()
        .0;
    assert!(
        err.contains(&format!(
            "interrupted after iteration {at}; checkpoint saved"
        )),
        "{err}"
    );
    // The next ordinary command: a shorter total than the run has done is
    // refused and changes nothing; one past it continues the run.
    let config = std::fs::read(run.join("config.toml")).unwrap();
    let short = pbrsc(&refs(&resume_args(&run, Some(at))));
    assert_eq!(short.status.code(), Some(1));
    assert!(text(&short.stderr).contains("nothing was changed"));
    assert_eq!(std::fs::read(run.join("config.toml")).unwrap(), config);
    let done = pbrsc_ok(&refs(&resume_args(&run, Some(at + 1))));
    assert!(
        done.contains(&format!(
            "trained iterations {}-{} (1 this time)",
            at + 1,
            at + 1
        )),
        "{done}"
    );
    assert_metrics_complete(&run, at + 1);
}

#[test]
fn a_torn_metrics_line_is_dropped_on_resume_and_a_torn_middle_is_named() {
    let scratch = Scratch::new("dur-torn");
    let run = scratch.path("run");
    // Continued from 2 to 4 iterations and killed in the middle of writing
    // the row of iteration 3.
    pbrsc_ok(&refs(&start_args(&run, 2)));
    let hook = Some("mid-append:metrics.jsonl");
    let mut running = Running::spawn(&resume_args(&run, Some(4)), hook);
    assert!(
        running.wait_for("paused at", Duration::from_secs(60)),
        "{}",
        running.stderr()
    );
    running.kill();
    let log = read_metrics_log(&RunFolder::open(&run).unwrap()).unwrap();
    assert!(log.torn_line.is_some(), "no torn line was left");
    // Plot reads the whole rows; resume drops the torn one and says so.
    pbrsc_ok(&[
        "plot",
        str_of(&run),
        "--out",
        str_of(&scratch.path("plots")),
    ]);
    let resumed = pbrsc_ok(&refs(&resume_args(&run, None)));
    assert!(resumed.contains("dropped a torn last line"), "{resumed}");
    assert_metrics_complete(&run, 4);
    // A damaged line that is not the last is an error naming file and line.
    let path = run.join("metrics.jsonl");
    let good = std::fs::read_to_string(&path).unwrap();
    let mut lines: Vec<&str> = good.lines().collect();
    let cut = &lines[1][..lines[1].len() / 2].to_string();
    lines[1] = cut;
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    let failed = pbrsc(&[
        "plot",
        str_of(&run),
        "--out",
        str_of(&scratch.path("plots")),
    ]);
    assert_eq!(failed.status.code(), Some(1));
    assert!(text(&failed.stderr).contains("metrics.jsonl:2: not a metrics row"));
    std::fs::write(&path, &good).unwrap();
    // A deleted metrics.jsonl is never the source of a rebuilt metrics.csv.
    let csv = std::fs::read(run.join("metrics.csv")).unwrap();
    std::fs::remove_file(&path).unwrap();
    let failed = pbrsc(&refs(&resume_args(&run, Some(5))));
    assert_eq!(failed.status.code(), Some(1));
    assert!(text(&failed.stderr).contains("metrics.jsonl is missing"));
    assert_eq!(std::fs::read(run.join("metrics.csv")).unwrap(), csv);
    std::fs::write(&path, &good).unwrap();
    pbrsc_ok(&refs(&resume_args(&run, Some(5))));
    assert_metrics_complete(&run, 5);
}

#[test]
fn a_truncated_config_and_edited_checkpoint_metadata_are_named_not_used() {
    let scratch = Scratch::new("dur-damage");
    let run = scratch.path("run");
    pbrsc_ok(&refs(&start_args(&run, 2)));
    let config_path = run.join("config.toml");
    let config = std::fs::read_to_string(&config_path).unwrap();
    let play = |run: &Path| {
        pbrsc(&[
            "play",
            str_of(run),
            "--seconds",
            "0.1",
            "--envs",
            "1",
            "--no-animation",
            "--out",
            str_of(&scratch.path("play")),
        ])
    };
    // Cut mid-line (not TOML), at a line's end (keys missing), emptied.
    let at_line = config[..config.len() / 2].rfind('\n').unwrap() + 1;
    for damaged in [&config[..config.len() / 2], &config[..at_line], ""] {
        std::fs::write(&config_path, damaged).unwrap();
        for out in [play(&run), pbrsc(&refs(&resume_args(&run, Some(3))))] {
            assert_eq!(out.status.code(), Some(1));
            let err = text(&out.stderr);
            let named = ["lacks", "is empty", "TOML parse error"];
            assert!(
                err.contains("config.toml") && named.iter().any(|n| err.contains(n)),
                "{err}"
            );
        }
    }
    // An edited setting is named against the one the checkpoint was trained with.
    let edited = config.replace("friction = ", "friction = 0.3 #");
    assert_ne!(edited, config);
    std::fs::write(&config_path, &edited).unwrap();
    let err = text(&pbrsc(&refs(&resume_args(&run, Some(3)))).stderr);
    assert!(
        err.contains("friction") && err.contains("when trained"),
        "{err}"
    );
    // Every checkpoint disagrees alike, so none is offered in its place.
    assert!(
        !err.contains("older checkpoint") && !err.contains("set aside"),
        "{err}"
    );
    std::fs::write(&config_path, &config).unwrap();
    assert_eq!(play(&run).status.code(), Some(0));
    // gamma 0.99 -> 0.09 in the newest checkpoint's metadata, same length.
    let newest = run.join("checkpoints/iter_000002.ckpt");
    let bytes = std::fs::read(&newest).unwrap();
    let needle = b"\\\"gamma\\\":0.99";
    let at = bytes
        .windows(needle.len())
        .position(|w| w == needle)
        .expect("gamma in the metadata");
    let mut edited = bytes.clone();
    edited[at + needle.len() - 2] = b'0';
    std::fs::write(&newest, &edited).unwrap();
    let out = pbrsc(&refs(&resume_args(&run, Some(3))));
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(err.contains("checksum"), "{err}");
    assert!(
        err.contains("the checkpoint of iteration 1 is intact") && err.contains("--checkpoint 1"),
        "{err}"
    );
    // The way out it names works.
    let mut args = resume_args(&run, Some(3));
    args.extend(["--checkpoint".into(), "1".into()]);
    let resumed = pbrsc_ok(&refs(&args));
    assert!(
        resumed.contains("set aside the checkpoint of iteration 2"),
        "{resumed}"
    );
    assert_metrics_complete(&run, 3);
}

#[test]
fn an_oversized_run_is_refused_before_any_work() {
    let scratch = Scratch::new("dur-size");
    let run = scratch.path("run");
    let cases: [(&[&str], &str); 3] = [
        (&["--envs", "100000000"], "1..=65536"),
        (
            &["--envs", "65536", "--set", "ppo.num_steps_per_env=10000"],
            "GiB of memory",
        ),
        (&["--iterations", "18446744073709551615"], "iterations"),
    ];
    for (extra, message) in cases {
        let mut args = vec!["train", "specs/pbrs.reward", "--out", str_of(&run)];
        args.extend_from_slice(extra);
        let out = pbrsc(&args);
        assert_eq!(out.status.code(), Some(1), "{extra:?}");
        let err = text(&out.stderr);
        assert!(err.contains(message) && !err.contains("panicked"), "{err}");
        assert!(!run.exists(), "{extra:?} left a folder");
    }
    // A study checks its jobs at once before it starts one.
    let study = scratch.path("study");
    let out = pbrsc(&[
        "bench",
        "specs/shaped.reward",
        "--out",
        str_of(&study),
        "--seeds",
        "1",
        "--envs",
        "65536",
        "--set",
        "ppo.num_steps_per_env=10000",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(
        err.contains("GiB of memory") && !err.contains("panicked"),
        "{err}"
    );
    assert!(!study.join("runs").exists(), "a run was started");
    // The next ordinary command works.
    pbrsc_ok(&refs(&start_args(&run, 1)));
    assert_metrics_complete(&run, 1);
}

#[test]
fn plot_refuses_a_run_given_twice_tells_specs_apart_and_warns_of_gaps() {
    let scratch = Scratch::new("dur-plot");
    let run = scratch.path("run");
    pbrsc_ok(&refs(&start_args(&run, 3)));
    let plots = scratch.path("plots");
    let twice = pbrsc(&["plot", str_of(&run), &format!("{}/.", str_of(&run))]);
    assert_eq!(twice.status.code(), Some(1));
    assert!(
        text(&twice.stderr).contains("is given twice"),
        "{}",
        text(&twice.stderr)
    );
    // Another spec of the same variant (a term's weight doubled): two groups.
    let other = scratch.path("other");
    let mut args = start_args(&other, 3);
    args.extend(["--weight".into(), "height=2".into()]);
    pbrsc_ok(&refs(&args));
    let table = pbrsc_ok(&[
        "plot",
        str_of(&run),
        str_of(&other),
        "--out",
        str_of(&plots),
    ]);
    assert_eq!(table.matches("PBRS (spec ").count(), 2, "{table}");
    // A row gone from the middle is warned of.
    let path = run.join("metrics.jsonl");
    let text_of = std::fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = text_of.lines().collect();
    std::fs::write(&path, format!("{}\n{}\n", lines[0], lines[2])).unwrap();
    let out = pbrsc(&["plot", str_of(&run), "--out", str_of(&plots)]);
    assert_eq!(out.status.code(), Some(0));
    let err = text(&out.stderr);
    assert!(err.contains("metrics.jsonl lacks iterations 2"), "{err}");
}

#[test]
fn a_huge_weight_is_blamed_on_its_term_in_the_iteration_counted_from_one() {
    let scratch = Scratch::new("dur-huge");
    let run = scratch.path("run");
    let mut args = start_args(&run, 2);
    args.extend(["--weight".into(), "height=1e30".into()]);
    let out = pbrsc(&refs(&args));
    assert_eq!(out.status.code(), Some(1));
    let err = text(&out.stderr);
    assert!(
        err.contains("reward term `height`") && err.contains("during iteration 1"),
        "{err}"
    );
    assert!(
        err.contains("is a weight too large?") && !err.contains("value loss in"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn a_start_killed_before_its_config_is_named_and_started_again() {
    let scratch = Scratch::new("dur-start");
    let run = scratch.path("run");
    let mut running = Running::spawn(&start_args(&run, 2), Some("rename:config.toml"));
    assert!(
        running.wait_for("paused at", Duration::from_secs(60)),
        "{}",
        running.stderr()
    );
    running.kill();
    assert!(!run.join("config.toml").exists() && run.join("spec").is_dir());
    let resumed = pbrsc(&refs(&resume_args(&run, None)));
    assert_eq!(resumed.status.code(), Some(1));
    let err = text(&resumed.stderr);
    assert!(
        err.contains("start it again with `pbrsc train SPEC --out"),
        "{err}"
    );
    // The way out it names: the start clears what the killed one left.
    pbrsc_ok(&refs(&start_args(&run, 2)));
    assert_metrics_complete(&run, 2);
}
