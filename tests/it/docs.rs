//! The documents held to the code: every ```reward snippet under `docs/`
//! checks as its fence says, every diagnostic code has an explain page whose
//! spec triggers exactly that code and whose fix is clean, the signal tables
//! are the schema's, and the tutorial's commands run (on a tiny configuration).
//!
//! Fences are data. ```` ```reward ```` is a spec that checks clean (no error,
//! no warning); ```` ```reward E0006 ```` one whose diagnostics are exactly
//! those codes; `file=NAME` saves it under that name, so that other snippets
//! and commands of the same document can read it. In the tutorial, ```` ```sh ````
//! blocks hold `pbrsc` commands that must succeed, ```` ```sh exit=1 ```` ones
//! that must exit with 1.

use pbrsc_lang::diag::Code;
use pbrsc_lang::{CompileOptions, compile_file};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use crate::support::binary::{Scratch, command, pbrsc, text};

/// A fenced block of a document: its language, the rest of its info string,
/// the line it starts on and its text.
struct Fence {
    lang: String,
    info: Vec<String>,
    line: usize,
    text: String,
}

fn fences(doc: &str) -> Vec<Fence> {
    let mut out = Vec::new();
    let mut open: Option<Fence> = None;
    for (i, line) in doc.lines().enumerate() {
        match (&mut open, line.strip_prefix("```")) {
            (None, Some(info)) => {
                let mut words = info.split_whitespace().map(String::from);
                open = Some(Fence {
                    lang: words.next().unwrap_or_default(),
                    info: words.collect(),
                    line: i + 1,
                    text: String::new(),
                });
            }
            (Some(_), Some(_)) => out.extend(open.take()),
            (Some(f), None) => {
                f.text.push_str(line);
                f.text.push('\n');
            }
            (None, None) => {}
        }
    }
    assert!(open.is_none(), "a fence is never closed");
    out
}

/// What a ```reward fence says of its snippet.
struct Expect {
    codes: BTreeSet<String>,
    file: Option<String>,
}

fn expect(fence: &Fence) -> Expect {
    let mut codes = BTreeSet::new();
    let mut file = None;
    for word in &fence.info {
        if let Some(name) = word.strip_prefix("file=") {
            file = Some(name.to_string());
        } else {
            assert!(
                Code::from_id(word).is_some(),
                "line {}: `{word}` is not a code nor `file=NAME`",
                fence.line
            );
            codes.insert(word.clone());
        }
    }
    Expect { codes, file }
}

/// Every markdown file under `docs/`, sorted.
fn documents() -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                walk(&path, out);
            } else if path.extension().is_some_and(|e| e == "md") {
                out.push(path);
            }
        }
    }
    let mut out = Vec::new();
    walk(Path::new("docs"), &mut out);
    out.sort();
    out
}

/// A scratch folder holding the study's specs (so snippets may include
/// `baseline.reward`) and every `file=` snippet of `fences`.
fn workspace(tag: &str, fences: &[Fence]) -> Scratch {
    let scratch = Scratch::new(tag);
    for entry in std::fs::read_dir("specs").unwrap() {
        let path = entry.unwrap().path();
        std::fs::copy(
            &path,
            scratch.path(&path.file_name().unwrap().to_string_lossy()),
        )
        .unwrap();
    }
    for f in fences.iter().filter(|f| f.lang == "reward") {
        if let Some(name) = expect(f).file {
            std::fs::write(scratch.path(&name), &f.text).unwrap();
        }
    }
    scratch
}

/// The codes of every diagnostic of the spec at `path`.
fn codes_of(path: &Path) -> (BTreeSet<String>, String) {
    let codes =
        |ds: &[pbrsc_lang::diag::Diagnostic]| ds.iter().map(|d| d.code.id().into()).collect();
    match compile_file(path, &CompileOptions::default()) {
        Ok(c) => (codes(&c.warnings), c.render_warnings(false)),
        Err(f) => (codes(&f.diagnostics), f.render_plain()),
    }
}

#[test]
fn every_reward_snippet_in_the_docs_checks_as_its_fence_says() {
    let mut failures = Vec::new();
    let mut checked = 0;
    for doc in documents() {
        let all = fences(&std::fs::read_to_string(&doc).unwrap());
        let scratch = workspace("docs-snippets", &all);
        for f in all.iter().filter(|f| f.lang == "reward") {
            let want = expect(f);
            let path = match &want.file {
                Some(name) => scratch.path(name),
                None => {
                    let path = scratch.path(&format!("snippet-{}.reward", f.line));
                    std::fs::write(&path, &f.text).unwrap();
                    path
                }
            };
            let (got, rendered) = codes_of(&path);
            if got != want.codes {
                failures.push(format!(
                    "{}:{}: wanted {:?}, got {got:?}\n{rendered}",
                    doc.display(),
                    f.line,
                    want.codes
                ));
            }
            checked += 1;
        }
    }
    assert!(checked >= 100, "only {checked} snippets");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// E0029 needs a schema without `dt` or `done`; the humanoid has both (as
/// in the corpus test), so its page explains it without a spec to check.
const NO_TRIGGER: [Code; 1] = [Code::MissingSignal];

#[test]
fn every_code_has_a_page_with_a_trigger_of_exactly_its_code_and_a_clean_fix() {
    for &code in Code::ALL {
        let page = code.explanation();
        let path = format!("docs/codes/{}.md", code.id());
        let title = format!("# {}: {}", code.id(), code.summary());
        assert_eq!(page.lines().next(), Some(title.as_str()), "{path}");
        let snippets: Vec<Expect> = fences(page)
            .iter()
            .filter(|f| f.lang == "reward")
            .map(expect)
            .collect();
        let triggers: Vec<&Expect> = snippets.iter().filter(|e| !e.codes.is_empty()).collect();
        let fixes = snippets.len() - triggers.len();
        if NO_TRIGGER.contains(&code) {
            assert!(snippets.is_empty(), "{path}");
            continue;
        }
        assert!(
            !triggers.is_empty() && fixes >= 1,
            "{path}: a trigger and a fix"
        );
        for t in triggers {
            let only: BTreeSet<String> = [code.id().to_string()].into();
            assert_eq!(t.codes, only, "{path}: a trigger gives its code alone");
        }
    }
    // ... and no page without a code.
    for entry in std::fs::read_dir("docs/codes").unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        let id = name.strip_suffix(".md").unwrap_or(&name);
        assert!(Code::from_id(id).is_some_and(|c| c.id() == id), "{name}");
    }
}

#[test]
fn explain_prints_a_codes_page_and_refuses_what_is_not_a_code() {
    for id in ["E0006", "w0003"] {
        let out = pbrsc(&["explain", id]);
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
        let code = Code::from_id(id).unwrap();
        assert_eq!(text(&out.stdout), code.explanation());
    }
    for bad in ["E9999", "hieght", ""] {
        let out = pbrsc(&["explain", bad]);
        assert_eq!(out.status.code(), Some(1), "{bad}");
        let err = text(&out.stderr);
        assert!(err.contains("is not a diagnostic code"), "{err}");
        assert!(
            err.contains("E0001-E0043") && err.contains("W0001-W0011"),
            "{err}"
        );
        assert!(out.stdout.is_empty());
    }
}

#[test]
fn the_reference_carries_the_humanoids_signal_table() {
    let table = pbrsc_schema::humanoid().table();
    let text = std::fs::read_to_string("docs/language.md").unwrap();
    assert!(
        text.contains(&table),
        "docs/language.md lacks `pbrsc signals`' table"
    );
}

/// The tutorial's sizes, cut down for a debug build: 4 robots, 2 iterations
/// of 8 steps, 0.1 s episodes, small networks; short playbacks; one seed.
fn tiny(args: &[&str]) -> Vec<String> {
    let replace =
        |flag: &str, value: &str, args: &mut Vec<String>| match args.iter().position(|a| a == flag)
        {
            Some(at) => args[at + 1] = value.into(),
            None => args.extend([flag.into(), value.into()]),
        };
    let mut out: Vec<String> = args.iter().map(|a| a.to_string()).collect();
    let sets = [
        "ppo.num_steps_per_env=8",
        "ppo.num_mini_batches=2",
        "ppo.actor_hidden_dims=[32,32]",
        "ppo.critic_hidden_dims=[32,32]",
        "env.reset.episode_s=0.1",
        "checkpoint_every=1",
    ];
    match args[0] {
        "train" | "bench" => {
            replace("--envs", "4", &mut out);
            replace("--iterations", "2", &mut out);
            for set in sets {
                out.extend(["--set".into(), set.into()]);
            }
            if args[0] == "train" {
                out.push("--no-progress".into());
            } else {
                replace("--seeds", "1", &mut out);
                for (flag, value) in [("--probe-envs", "2"), ("--probe-seconds", "0.5")] {
                    replace(flag, value, &mut out);
                }
                replace("--poll", "0.2", &mut out);
            }
        }
        "play" => {
            replace("--envs", "2", &mut out);
            replace("--seconds", "0.5", &mut out);
            out.push("--no-animation".into());
        }
        _ => {}
    }
    out
}

#[test]
fn the_tutorials_commands_run_in_order_on_a_tiny_configuration() {
    let doc = std::fs::read_to_string("docs/tutorial.md").unwrap();
    let all = fences(&doc);
    // A folder of the reader's own: nothing in it but what the tutorial writes.
    let scratch = Scratch::new("docs-tutorial");
    let mut ran = BTreeSet::new();
    for f in &all {
        if f.lang == "reward"
            && let Some(name) = expect(f).file
        {
            std::fs::write(scratch.path(&name), &f.text).unwrap();
        }
        if f.lang != "sh" {
            continue;
        }
        let want = match f.info.first().map(String::as_str) {
            None => 0,
            Some("exit=1") => 1,
            Some(other) => panic!("line {}: unknown fence info `{other}`", f.line),
        };
        for line in f.text.lines().filter(|l| !l.trim().is_empty()) {
            let Some(rest) = line.strip_prefix("pbrsc ") else {
                panic!("line {}: `{line}` is not a pbrsc command", f.line);
            };
            assert!(
                !rest.contains(['\'', '"', '|', '&', ';', '<', '>', '$', '*', '\\']),
                "`{line}` needs a shell to read it as written"
            );
            let args: Vec<&str> = rest.split_whitespace().collect();
            let run = tiny(&args);
            let out = command(&run.iter().map(String::as_str).collect::<Vec<_>>())
                .current_dir(&scratch.0)
                .output()
                .unwrap();
            assert_eq!(
                out.status.code(),
                Some(want),
                "`{line}` (as {run:?}):\n{}\n{}",
                text(&out.stdout),
                text(&out.stderr)
            );
            ran.insert(args[0].to_string());
        }
    }
    let steps = ["check", "eval", "train", "play", "bench", "explain"];
    for step in steps {
        assert!(ran.contains(step), "the tutorial never runs `pbrsc {step}`");
    }
}
