//! Build script: turns `PBRSC_TEST_SLURM=1` into the `pbrsc_test_slurm` cfg
//! and `PBRSC_TEST_PYTHON=1` into `pbrsc_test_python`, so that the tests
//! which need a Slurm cluster, or Python with numpy and tensorboard, are
//! compiled as ignored without them (a plain `cargo test` lists them as
//! ignored, not as passed) and run with them (`.ci/run` sets both variables
//! before `cargo test`). It also records the git commit pbrsc is built from
//! (`PBRSC_COMMIT`, `unknown` outside a git checkout), which run logs and
//! study reports name so that a result can be traced to its code; a build
//! from a tree whose sources differ from that commit says so
//! (`-modified`), since the commit alone would name code that did not run.

fn main() {
    commit();
    // Besides the sources and git's HEAD, the variables are the script's
    // inputs: once a script names what it reads, Cargo reruns it for those
    // alone, not for every change to the package.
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

/// What goes into the binary: a change to any of these marks the build as
/// differing from its commit (`include_str!` reads the assets, the specs
/// and the diagnostics' pages).
const SOURCES: [&str; 7] = [
    "src",
    "assets",
    "specs",
    "docs/codes",
    "Cargo.toml",
    "Cargo.lock",
    "build.rs",
];

/// `PBRSC_COMMIT`: the short commit of HEAD, with `-modified` when the
/// sources differ from it; rerun when HEAD moves or a source changes.
fn commit() {
    let git = |args: &[&str]| -> Option<String> {
        let out = std::process::Command::new("git").args(args).output().ok()?;
        let text = String::from_utf8(out.stdout).ok()?;
        out.status.success().then(|| text.trim().to_string())
    };
    let commit = match git(&["rev-parse", "--short=12", "HEAD"]).filter(|c| !c.is_empty()) {
        None => "unknown".to_string(),
        Some(head) => {
            // Without optional locks git does not refresh the index, which
            // would be a change of the checkout of its own.
            let mut status = vec!["--no-optional-locks", "status", "--porcelain", "--"];
            status.extend(SOURCES);
            // Untracked files count: a new module is compiled as soon as
            // it is declared.
            match git(&status) {
                Some(changes) if changes.is_empty() => head,
                _ => format!("{head}-modified"),
            }
        }
    };
    println!("cargo::rustc-env=PBRSC_COMMIT={commit}");
    // Only paths that exist: Cargo reruns a script on every build for a
    // watched path that is missing. A directory is watched as a whole.
    let watch = |path: String| {
        if std::path::Path::new(&path).exists() {
            println!("cargo::rerun-if-changed={path}");
        }
    };
    for source in SOURCES {
        watch(source.to_string());
    }
    if let Some(dir) = git(&["rev-parse", "--git-dir"]) {
        watch(format!("{dir}/HEAD"));
    }
    if let Some(common) = git(&["rev-parse", "--git-common-dir"]) {
        if let Some(head) = git(&["symbolic-ref", "-q", "HEAD"]).filter(|h| !h.is_empty()) {
            watch(format!("{common}/{head}"));
        }
        watch(format!("{common}/packed-refs"));
    }
}
