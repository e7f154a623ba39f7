//! Build script: turns `PBRSC_TEST_SLURM=1` into the `pbrsc_test_slurm` cfg
//! and `PBRSC_TEST_PYTHON=1` into `pbrsc_test_python`, so that the tests
//! which need a Slurm cluster, or Python with numpy and tensorboard, are
//! compiled as ignored without them (a plain `cargo test` lists them as
//! ignored, not as passed) and run with them (`.ci/run` sets both variables
//! before `cargo test`). It also records the git commit pbrsc is built from
//! (`PBRSC_COMMIT`, `unknown` outside a git checkout), which run logs and
//! study reports name so that a result can be traced to its code.

fn main() {
    commit();
    // The variables are the script's only inputs (this also stops Cargo
    // from rerunning it on every change to the package's files).
    for (variable, cfg) in [
        ("PBRSC_TEST_SLURM", "pbrsc_test_slurm"),
        ("PBRSC_TEST_PYTHON", "pbrsc_test_python"),
    ] {
        println!("cargo::rustc-check-cfg=cfg({cfg})");
        println!("cargo::rerun-if-env-changed={variable}");
        if std::env::var_os(variable).is_some_and(|v| v == "1") {
            println!("cargo::rustc-cfg={cfg}");
        }
    }
}

/// `PBRSC_COMMIT`: the short commit of HEAD, rerun when HEAD moves.
fn commit() {
    let git = |args: &[&str]| -> Option<String> {
        let out = std::process::Command::new("git").args(args).output().ok()?;
        let text = String::from_utf8(out.stdout).ok()?;
        (out.status.success() && !text.trim().is_empty()).then(|| text.trim().to_string())
    };
    let commit = git(&["rev-parse", "--short=12", "HEAD"]).unwrap_or_else(|| "unknown".into());
    println!("cargo::rustc-env=PBRSC_COMMIT={commit}");
    // Only files that exist: Cargo reruns a script on every build for a
    // watched path that is missing.
    let watch = |path: String| {
        if std::path::Path::new(&path).exists() {
            println!("cargo::rerun-if-changed={path}");
        }
    };
    if let Some(dir) = git(&["rev-parse", "--git-dir"]) {
        watch(format!("{dir}/HEAD"));
    }
    if let Some(common) = git(&["rev-parse", "--git-common-dir"]) {
        if let Some(head) = git(&["symbolic-ref", "-q", "HEAD"]) {
            watch(format!("{common}/{head}"));
        }
        watch(format!("{common}/packed-refs"));
    }
}
