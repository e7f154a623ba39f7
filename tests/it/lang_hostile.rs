//! Issue 41's defects of the language, through the binary: exponential
//! inlining, CR-only line endings, unit powers that overflow, term names
//! that collide with eval's columns or differ only in spelling, errors that
//! do not say what is wrong, and the emitted Python module's names, strings
//! and first reset.

use std::path::Path;
use std::time::{Duration, Instant};

use crate::support::binary::{Scratch, command, pbrsc, pbrsc_ok, refused, str_of, text};

fn spec(scratch: &Scratch, name: &str, text: &str) -> String {
    let path = scratch.path(name);
    std::fs::write(&path, text).unwrap();
    str_of(&path).to_string()
}

#[test]
fn exponential_inlining_is_refused_quickly() {
    let scratch = Scratch::new("lang-inline");
    let mut source = String::from("env humanoid\nfn f0(x) = x + 1\n");
    for i in 1..12 {
        let p = i - 1;
        source += &format!("fn f{i}(x) = f{p}(x) + f{p}(x + 1) + f{p}(x + 2) + f{p}(x + 3)\n");
    }
    source += "reward r 1 f11(z / 1 m)\n";
    let path = spec(&scratch, "wide.reward", &source);
    let mut child = command(&["check", &path])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(20) {
            child.kill().unwrap();
            child.wait().unwrap();
            panic!("`check` still ran after 20 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().unwrap();
    let err = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("E0040") && err.contains("inlined"), "{err}");
    assert!(
        start.elapsed() < Duration::from_secs(5),
        "{:?}",
        start.elapsed()
    );
}

#[test]
fn carriage_returns_alone_end_lines_and_comments() {
    let scratch = Scratch::new("lang-cr");
    let text = "env humanoid\rreward a 1 z/1 m\r# note\rreward b 100 z/1 m\r";
    let path = spec(&scratch, "cr.reward", text);
    let out = pbrsc_ok(&["check", &path]);
    assert!(out.contains("ok, 2 terms"), "{out}");
}

#[test]
fn a_unit_power_that_overflows_is_an_error() {
    let scratch = Scratch::new("lang-unit");
    let path = spec(
        &scratch,
        "u.reward",
        "env humanoid\nreward a 1 z^50 * z^14 + z\n",
    );
    refused(&["check", &path], "too large");
}

#[test]
fn term_names_are_canonical_and_not_eval_s_columns() {
    let scratch = Scratch::new("lang-names");
    let both = spec(
        &scratch,
        "s.reward",
        "env humanoid\nreward σ 1 z/1 m\nreward sigma 1 z/1 m\n",
    );
    refused(&["check", &both], "E0015");
    let greek = spec(&scratch, "g.reward", "env humanoid\nreward σ 1 z/1 m\n");
    let ir = pbrsc_ok(&["compile", &greek, "--weight", "sigma=2"]);
    assert!(ir.contains('2'), "{ir}");
    for name in ["step", "total"] {
        let text = format!("env humanoid\nreward {name} 1 z/1 m\n");
        let path = spec(&scratch, &format!("{name}.reward"), &text);
        refused(&["check", &path], "E0041");
    }
}

#[test]
fn errors_say_what_is_wrong() {
    let scratch = Scratch::new("lang-errors");
    let mut chain = String::from("env humanoid\nfn f0(x) = x + 1\n");
    for i in 1..17 {
        chain += &format!("fn f{i}(x) = f{}(x) + 1\n", i - 1);
    }
    chain += "reward r 1 f16(z / 1 m)\n";
    let err = refused(&["check", &spec(&scratch, "chain.reward", &chain)], "E0028");
    assert!(!err.contains("calls itself"), "{err}");
    let bom = spec(
        &scratch,
        "bom.reward",
        "\u{feff}env humanoid\nreward a 1 z/1 m\n",
    );
    refused(&["check", &bom], "U+FEFF");
    let nul = spec(&scratch, "nul.reward", "env humanoid\nreward a 1 z/1 m\0\n");
    refused(&["check", &nul], "U+0000");
    let dot = spec(
        &scratch,
        "dot.reward",
        "env humanoid\ninclude \".\"\nreward a 1 z/1 m\n",
    );
    let err = refused(&["check", &dot], "not a regular file");
    assert!(!err.contains("looked for ``"), "{err}");
    let power = spec(
        &scratch,
        "pow.reward",
        "env humanoid\nreward a 1 z^1000000\n",
    );
    let out = pbrsc(&["check", &power]);
    let err = text(&out.stdout) + &text(&out.stderr);
    assert!(!err.contains("fractional"), "{err}");
    assert!(err.contains("too large"), "{err}");
    let state = "env humanoid\nstate s = prev(s) * z + 1\nreward a 1 s\n";
    let err = refused(&["check", &spec(&scratch, "state.reward", state)], "unit");
    assert!(!err.contains("shape of `s`"), "{err}");
}

/// `python -c "import NAME"` in `dir`, checked to work.
fn imports(dir: &Path, module: &str, script: &str) {
    let code = format!("import sys; sys.path.insert(0, '.'); import {module} as m\n{script}");
    crate::support::python::run_python(&code, &[], dir);
}

#[test]
#[cfg_attr(
    not(pbrsc_test_python),
    ignore = "needs Python with NumPy: build with PBRSC_TEST_PYTHON=1"
)]
fn the_emitted_module_imports_whatever_the_names_and_takes_a_first_reset_of_all_ids() {
    let scratch = Scratch::new("lang-python");
    let dir = scratch.path("odd\\N\u{7f}dir");
    std::fs::create_dir(&dir).unwrap();
    let path = dir.join("q.reward");
    std::fs::write(&path, "env humanoid\nreward q\u{307}_pen 1 z/1 m\n").unwrap();
    // A relative path, so that the module's docstring and SPEC name it whole.
    let relative = "odd\\N\u{7f}dir/q.reward";
    assert!(path.ends_with(relative));
    let out = command(&["compile", relative, "--emit", "python", "--out", "m.py"])
        .current_dir(&scratch.0)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let script = r#"
import numpy as np
assert m.TERMS == ("q\u0307_pen",), m.TERMS
assert m.SPEC == "odd\\N\x7fdir/q.reward", m.SPEC
assert "odd\\N\x7fdir" in m.__doc__, m.__doc__[:200]
n = 3
signals = {name: np.full((n, w), 0.5, dtype=np.float32) for name, w in m.SIGNALS.items()}
r = m.Reward(n)
r.reset(np.arange(n), signals)
total, terms = r.step(signals)
assert total.shape == (n,)
r2 = m.Reward(n)
try:
    r2.reset(np.arange(n - 1), signals)
    raise SystemExit("a first reset of some envs was taken")
except RuntimeError:
    pass
"#;
    imports(&scratch.0, "m", script);
}
