//! What pbrsc may remove or replace, through the binary (issue 41, defects 1,
//! 2, 7, 14 and 16): a folder without `config.toml` that a start did not
//! make is never cleared, `--out` is a regular file or a new path, a
//! checkpoint of another run is never used, a set-aside checkpoint is never
//! overwritten, and a refused command leaves nothing behind
//! (ARCHITECTURE.md, "What pbrsc owns").

use std::io::{BufRead, BufReader};
use std::os::unix::fs::FileTypeExt;
use std::path::Path;

use crate::support::binary::{Scratch, TINY_RUN, command, pbrsc_ok, refused, str_of, text};

/// A tiny run of `iterations` in `run`, seeded `seed`.
fn tiny(run: &Path, iterations: u64, seed: u64) {
    let (it, seed) = (iterations.to_string(), format!("seed={seed}"));
    let mut args = vec!["train", "specs/pbrs.reward", "--out", str_of(run)];
    args.extend(TINY_RUN);
    args.extend(["--iterations", &it, "--set", &seed, "--no-progress"]);
    pbrsc_ok(&args);
}

#[test]
fn a_folder_a_start_did_not_make_is_never_cleared() {
    let scratch = Scratch::new("own-folder");
    let p = scratch.path("p");
    std::fs::create_dir_all(p.join("spec")).unwrap();
    std::fs::write(p.join("spec/notes.txt"), "x").unwrap();
    std::fs::write(p.join("spec/w.reward"), "env humanoid\nreward a 1 z/1 m\n").unwrap();
    std::fs::write(p.join("log.txt"), "mine").unwrap();
    let spec = p.join("spec/w.reward");
    let mut args = vec!["train", str_of(&spec), "--out", str_of(&p)];
    args.extend(TINY_RUN);
    args.extend(["--iterations", "1", "--no-progress"]);
    refused(&args, "not made by a start of pbrsc");
    assert_eq!(
        std::fs::read_to_string(p.join("spec/notes.txt")).unwrap(),
        "x"
    );
    assert_eq!(std::fs::read_to_string(p.join("log.txt")).unwrap(), "mine");
    assert!(spec.is_file() && !p.join("program.ir").exists());
    assert!(!p.join(".lock").exists(), "a refused start left its lock");
}

#[test]
fn a_killed_start_is_still_cleared_but_not_a_file_added_to_it() {
    let scratch = Scratch::new("own-killed");
    let run = scratch.path("run");
    let mut args: Vec<String> = ["train", "specs/pbrs.reward", "--out", str_of(&run)]
        .map(String::from)
        .to_vec();
    args.extend(TINY_RUN.map(String::from));
    args.extend(["--iterations", "1", "--no-progress"].map(String::from));
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    // Killed at the rename of its program: a start without config.toml.
    let mut child = command(&refs)
        .env("PBRSC_TEST_HOOK", "rename:program.ir")
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = BufReader::new(child.stderr.take().unwrap());
    let paused = stderr
        .lines()
        .map_while(Result::ok)
        .any(|l| l.contains("paused at"));
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(paused && !run.join("config.toml").exists());
    std::fs::write(run.join("spec/mine.txt"), "x").unwrap();
    refused(&refs, "spec/mine.txt");
    assert!(run.join("spec/mine.txt").is_file() && run.join("spec/manifest.json").is_file());
    std::fs::remove_file(run.join("spec/mine.txt")).unwrap();
    pbrsc_ok(&refs);
    assert!(run.join("config.toml").is_file());
}

/// Makes a FIFO at `path`.
fn mkfifo(path: &Path) {
    let c = std::ffi::CString::new(str_of(path)).unwrap();
    // SAFETY: a NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
}

/// Makes a character device like /dev/null at `path` (root only): whether it did.
fn mknod_null(path: &Path) -> bool {
    let c = std::ffi::CString::new(str_of(path)).unwrap();
    // SAFETY: a NUL-terminated path; makedev(1, 3) is /dev/null's number.
    unsafe { libc::mknod(c.as_ptr(), libc::S_IFCHR | 0o600, libc::makedev(1, 3)) == 0 }
}

#[test]
fn out_is_a_regular_file_or_a_new_path_and_nothing_else() {
    let scratch = Scratch::new("own-out");
    let run = scratch.path("run");
    tiny(&run, 1, 1);
    let trajectory = scratch.path("t.csv");
    std::fs::write(&trajectory, "z,dt,done\n0.9,0.02,0\n0.8,0.02,1\n").unwrap();
    let spec_path = scratch.path("w.reward");
    std::fs::write(&spec_path, "env humanoid\nreward a 1 z/1 m\n").unwrap();
    let fifo = scratch.path("fifo");
    mkfifo(&fifo);
    let link = scratch.path("link");
    std::os::unix::fs::symlink(scratch.path("elsewhere"), &link).unwrap();
    let dir = scratch.path("dir");
    std::fs::create_dir(&dir).unwrap();
    let mut targets = vec![(fifo.clone(), "a FIFO"), (link.clone(), "a symbolic link")];
    targets.push((dir.clone(), "a directory"));
    let device = scratch.path("null");
    if mknod_null(&device) {
        targets.push((device.clone(), "a device"));
    }
    let (spec, t) = (str_of(&spec_path), str_of(&trajectory));
    for (target, kind) in &targets {
        let out = str_of(target);
        refused(&["compile", spec, "--out", out], kind);
        refused(&["eval", spec, "--trajectory", t, "--out", out], kind);
        refused(&["export", str_of(&run), "--out", out], kind);
    }
    assert!(
        std::fs::symlink_metadata(&fifo)
            .unwrap()
            .file_type()
            .is_fifo()
    );
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert!(dir.is_dir() && std::fs::read_dir(&dir).unwrap().next().is_none());
    if device.exists() {
        let kind = std::fs::symlink_metadata(&device).unwrap().file_type();
        assert!(kind.is_char_device());
    }
    // A regular file is replaced, a new path made.
    let file = scratch.path("ir.txt");
    std::fs::write(&file, "old").unwrap();
    pbrsc_ok(&["compile", spec, "--out", str_of(&file)]);
    assert!(std::fs::read_to_string(&file).unwrap().contains("term"));
}

#[test]
fn a_file_inside_a_run_folder_is_not_an_out_and_a_refused_start_leaves_no_lock() {
    let scratch = Scratch::new("own-inside");
    let run = scratch.path("run");
    tiny(&run, 1, 1);
    let config = std::fs::read(run.join("config.toml")).unwrap();
    let inside = run.join("config.toml");
    refused(
        &["export", str_of(&run), "--out", str_of(&inside)],
        "inside the run folder",
    );
    refused(
        &["compile", "specs/pbrs.reward", "--out", str_of(&inside)],
        "inside the run folder",
    );
    assert_eq!(std::fs::read(run.join("config.toml")).unwrap(), config);
    // `--out .` in a folder of the user's: refused, and no `.lock` left.
    let mine = scratch.path("mine");
    std::fs::create_dir(&mine).unwrap();
    std::fs::write(mine.join("notes.md"), "mine").unwrap();
    let spec = std::fs::canonicalize("specs/pbrs.reward").unwrap();
    let mut args = vec!["train", str_of(&spec), "--out", "."];
    args.extend(TINY_RUN);
    let out = command(&args).current_dir(&mine).output().unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    let left: Vec<_> = std::fs::read_dir(&mine).unwrap().flatten().collect();
    assert_eq!(left.len(), 1, "{left:?}");
}

#[test]
fn export_and_play_refuse_a_checkpoint_of_another_run() {
    let scratch = Scratch::new("own-foreign");
    let (r1, r2) = (scratch.path("r1"), scratch.path("r2"));
    tiny(&r1, 1, 1);
    tiny(&r2, 1, 2);
    let name = "checkpoints/iter_000001.ckpt";
    std::fs::copy(r2.join(name), r1.join(name)).unwrap();
    let out = scratch.path("p.onnx");
    refused(
        &["export", str_of(&r1), "--out", str_of(&out)],
        "does not belong to",
    );
    assert!(!out.exists());
    let play = ["play", str_of(&r1), "--seconds", "0.1", "--envs", "1"];
    refused(&play, "does not belong to");
    assert!(!r1.join("play").exists());
}

#[test]
fn set_aside_checkpoints_are_never_overwritten() {
    let scratch = Scratch::new("own-aside");
    let run = scratch.path("run");
    tiny(&run, 3, 1);
    let resume = ["train", "--resume", str_of(&run), "--checkpoint", "2"];
    let resume = [&resume[..], &["--no-progress"]].concat();
    pbrsc_ok(&resume);
    let first = std::fs::read(run.join("checkpoints/iter_000003.ckpt.discarded")).unwrap();
    pbrsc_ok(&resume);
    let aside: Vec<Vec<u8>> = std::fs::read_dir(run.join("checkpoints"))
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().contains(".discarded"))
        .map(|e| std::fs::read(e.path()).unwrap())
        .collect();
    assert_eq!(aside.len(), 2, "both set-aside checkpoints are kept");
    assert!(aside.contains(&first));
}
