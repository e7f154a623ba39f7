//! Golden tests of diagnostics: every spec in `tests/data/bad` renders (without
//! colour) as its reviewed snapshot, and together they use every code.

use pbrsc_lang::CompileOptions;
use pbrsc_lang::diag::Code;
use pbrsc_lang::driver::compile_with;
use pbrsc_run::robots::RobotLoader;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

fn corpus() -> Vec<PathBuf> {
    crate::support::files::reward_files("tests/data/bad")
}

/// Every diagnostic of a spec, rendered plain, and their codes.
fn diagnose(path: &Path) -> (String, Vec<Code>) {
    // As `pbrsc check` compiles: robot files read.
    match compile_with(&RobotLoader, path, &CompileOptions::default()) {
        Ok(compiled) => (
            compiled.render_warnings(false),
            compiled.warnings.iter().map(|d| d.code).collect(),
        ),
        Err(failure) => (
            failure.render_plain(),
            failure.diagnostics.iter().map(|d| d.code).collect(),
        ),
    }
}

#[test]
fn every_bad_spec_renders_its_diagnostics() {
    let files = corpus();
    assert!(files.len() >= 30, "the corpus has {} specs", files.len());
    for path in &files {
        let (rendered, codes) = diagnose(path);
        assert!(
            !codes.is_empty(),
            "{} produced no diagnostic",
            path.display()
        );
        assert!(
            !rendered.contains('\u{1b}'),
            "colour codes in plain rendering"
        );
        // Each diagnostic's help ends with where to read more about its code.
        for code in &codes {
            let hint = format!("for more, run `pbrsc explain {}`", code.id());
            assert!(rendered.contains(&hint), "{}: {hint}", path.display());
        }
        let hints = rendered.matches("for more, run `pbrsc explain").count();
        assert_eq!(hints, codes.len(), "{}", path.display());
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        insta::assert_snapshot!(name, rendered);
    }
}

#[test]
fn the_corpus_uses_every_code() {
    let used: BTreeSet<Code> = corpus().iter().flat_map(|p| diagnose(p).1).collect();
    // E0029 needs a schema without `dt` or `done`; the humanoid has both, so
    // the checker's unit tests cover it with a test schema.
    let elsewhere = [Code::MissingSignal];
    let missing: Vec<&str> = Code::ALL
        .iter()
        .filter(|c| !used.contains(c) && !elsewhere.contains(c))
        .map(|c| c.id())
        .collect();
    assert!(missing.is_empty(), "no bad spec produces {missing:?}");
}

#[test]
fn the_codes_index_lists_every_code_with_its_summary() {
    let doc = std::fs::read_to_string("docs/diagnostics.md").unwrap();
    let rows: Vec<&str> = doc
        .lines()
        .filter(|l| l.starts_with("| E0") || l.starts_with("| W0"))
        .collect();
    let want: Vec<String> = Code::ALL
        .iter()
        .map(|c| format!("| {} | {} |", c.id(), c.summary()))
        .collect();
    assert_eq!(rows, want);
}
