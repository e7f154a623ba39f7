//! Build script: turns `PBRSC_TEST_SLURM=1` into the `pbrsc_test_slurm` cfg,
//! so that the tests which need a Slurm cluster are compiled as ignored
//! without it (a plain `cargo test` lists them as ignored, not as passed)
//! and run with it (`.ci/run` sets the variable before `cargo test`).

fn main() {
    println!("cargo::rustc-check-cfg=cfg(pbrsc_test_slurm)");
    // The variable is the script's only input (this also stops Cargo from
    // rerunning it on every change to the package's files).
    println!("cargo::rerun-if-env-changed=PBRSC_TEST_SLURM");
    if std::env::var_os("PBRSC_TEST_SLURM").is_some_and(|v| v == "1") {
        println!("cargo::rustc-cfg=pbrsc_test_slurm");
    }
}
