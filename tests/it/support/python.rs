//! Running Python from a test: the interpreter `PBRSC_PYTHON` names (`.ci/run`
//! points it at the venv it makes from `tests/requirements.txt`), else
//! `python3`. The tests that need it are ignored unless the tests were built
//! with `PBRSC_TEST_PYTHON=1` (see `build.rs`), so a missing Python is never
//! a silent pass.

use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};

/// Runs `script` (Python source, on standard input) with `args` from `dir`;
/// returns its standard output, or panics with its standard error.
pub fn run_python(script: &str, args: &[&str], dir: &Path) -> String {
    let python = std::env::var("PBRSC_PYTHON").unwrap_or_else(|_| "python3".into());
    let mut child = Command::new(&python)
        .arg("-")
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot run {python}: {e}"));
    child
        .stdin
        .take()
        .expect("piped")
        .write_all(script.as_bytes())
        .expect("the script is sent");
    let out = child.wait_with_output().expect("python ends");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{python} failed:\n{stderr}");
    String::from_utf8(out.stdout).expect("UTF-8 output")
}
