//! The `pbrsc` binary: `check`, `compile` and `eval`, their exit codes and outputs.

use pbrsc_eval::Evaluator;
use pbrsc_lang::{CompileOptions, compile_file};
use pbrsc_schema::{SignalBatch, SignalId, humanoid};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;

use crate::support::binary::{Scratch, pbrsc, str_of, text};

#[test]
fn check_exits_0_on_clean_specs_and_1_on_errors() {
    let ok = pbrsc(&["check", "specs/pbrs.reward", "specs/baseline.reward"]);
    assert_eq!(ok.status.code(), Some(0), "{}", text(&ok.stderr));
    assert_eq!(
        text(&ok.stdout),
        "specs/pbrs.reward: ok, 11 terms\nspecs/baseline.reward: ok, 8 terms\n"
    );
    let bad = pbrsc(&[
        "check",
        "--color",
        "never",
        "specs/pbrs.reward",
        "tests/data/bad/many_errors.reward",
    ]);
    assert_eq!(bad.status.code(), Some(1));
    assert!(text(&bad.stdout).contains("tests/data/bad/many_errors.reward: 6 errors"));
    let stderr = text(&bad.stderr);
    assert!(
        stderr.contains("[E0009] Error: shapes do not match"),
        "{stderr}"
    );
    assert!(!stderr.contains('\u{1b}'));
    let coloured = pbrsc(&[
        "check",
        "--color",
        "always",
        "tests/data/bad/unknown_name.reward",
    ]);
    assert!(text(&coloured.stderr).contains('\u{1b}'));
}

#[test]
fn the_version_names_the_commit_built_from() {
    let out = pbrsc(&["--version"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let want = format!(
        "pbrsc {} ({})\n",
        env!("CARGO_PKG_VERSION"),
        pbrsc_run::COMMIT
    );
    assert_eq!(text(&out.stdout), want);
}

#[test]
fn check_reports_an_unreadable_file() {
    let out = pbrsc(&["check", "no/such/spec.reward"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(text(&out.stderr).contains("[E0023] Error: cannot read `no/such/spec.reward`"));
}

#[test]
fn compile_prints_the_ir_of_the_chosen_variant() {
    let out = pbrsc(&["compile", "specs/pbrs.reward"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let ir = text(&out.stdout);
    let compiled =
        compile_file(Path::new("specs/pbrs.reward"), &CompileOptions::default()).unwrap();
    assert!(ir.starts_with(&compiled.program.dump()));
    assert!(ir.ends_with(&format!("fingerprint {}\n", compiled.program.fingerprint())));
    assert!(ir.contains("shaping potential (set by the spec)"));

    let off = text(&pbrsc(&["compile", "specs/pbrs.reward", "--shaping", "off"]).stdout);
    assert!(off.contains("shaping off (set on the command line)"));
    assert!(!off.contains("term orientation"));

    let bad_flag = pbrsc(&["compile", "specs/pbrs.reward", "--shaping", "sometimes"]);
    assert_eq!(bad_flag.status.code(), Some(2));
    assert!(text(&bad_flag.stderr).contains("sometimes"));
    assert_eq!(pbrsc(&[]).status.code(), Some(2));
}

/// A short logged trajectory of one env with an episode boundary in it.
fn trajectory(rng: &mut ChaCha8Rng, rows: usize, end_at: usize) -> Vec<SignalBatch> {
    let schema = humanoid();
    (0..rows)
        .map(|r| {
            let mut b = SignalBatch::new(&schema, 1);
            for (i, s) in schema.signals.iter().enumerate() {
                let id = SignalId(i as u32);
                for c in 0..schema.width(id) {
                    let v: f32 = match s.name {
                        "dt" => 0.01,
                        "q_lo" => -1.0,
                        "q_hi" => 1.0,
                        "tau_max" => 50.0,
                        "failed" | "done" => (r == end_at) as u8 as f32,
                        "timeout" => 0.0,
                        _ => rng.random_range(-1.2..1.2),
                    };
                    b.set(id, c, 0, v);
                }
            }
            b
        })
        .collect()
}

/// CSV with one column per component; Greek headers where the schema has them.
fn to_csv(rows: &[SignalBatch]) -> String {
    let schema = humanoid();
    let mut headers = Vec::new();
    let mut columns = Vec::new();
    for (i, s) in schema.signals.iter().enumerate() {
        let id = SignalId(i as u32);
        let name = s.aliases.first().copied().unwrap_or(s.name);
        for c in 0..schema.width(id) {
            headers.push(if schema.width(id) == 1 {
                name.to_string()
            } else {
                format!("{name}[{c}]")
            });
            columns.push((id, c));
        }
    }
    let mut out = headers.join(",") + "\n";
    for row in rows {
        let cells: Vec<String> = columns
            .iter()
            .map(|&(id, c)| row.get(id, c, 0).to_string())
            .collect();
        out += &(cells.join(",") + "\n");
    }
    out
}

#[test]
fn eval_through_the_binary_matches_the_in_process_evaluator() {
    let dir = Scratch::new("cli-eval");
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let rows = trajectory(&mut rng, 12, 6);
    let input = dir.path("in.csv");
    std::fs::write(&input, to_csv(&rows)).unwrap();
    let output = dir.path("out.csv");
    let out = pbrsc(&[
        "eval",
        "specs/pbrs.reward",
        "--trajectory",
        str_of(&input),
        "--out",
        str_of(&output),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let written = std::fs::read_to_string(&output).unwrap();
    let mut lines = written.lines();
    let compiled =
        compile_file(Path::new("specs/pbrs.reward"), &CompileOptions::default()).unwrap();
    let names: Vec<&str> = compiled
        .program
        .terms()
        .iter()
        .map(|t| t.name.as_str())
        .collect();
    assert_eq!(
        lines.next().unwrap(),
        format!("step,total,{}", names.join(","))
    );

    // In process: reset at the first row and after the `done` row, then evaluate each row.
    let schema = humanoid();
    let mut evaluator = Evaluator::new(&compiled.program, &schema, 1).unwrap();
    let done = schema.lookup("done").unwrap();
    let mut new_episode = true;
    for (step, row) in rows.iter().enumerate() {
        if new_episode {
            evaluator.reset(&[0], row);
        }
        let rewards = evaluator.eval(row);
        let mut want = vec![step.to_string(), rewards.total[0].to_string()];
        want.extend(rewards.terms.iter().map(|v| v.to_string()));
        assert_eq!(lines.next().unwrap(), want.join(","), "step {step}");
        // The first step of each episode has no potential difference.
        if new_episode {
            assert!(rewards.terms[8..].iter().all(|&p| p == 0.0));
        }
        new_episode = row.get(done, 0, 0) != 0.0;
    }
    assert!(lines.next().is_none());
}

#[test]
fn eval_errors_name_the_column_and_write_nothing() {
    let dir = Scratch::new("cli-eval-errors");
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let csv = to_csv(&trajectory(&mut rng, 3, 99));
    let run = |name: &str, body: &str| {
        let input = dir.path(&format!("{name}.csv"));
        std::fs::write(&input, body).unwrap();
        let output = dir.path(&format!("{name}.out.csv"));
        let out = pbrsc(&[
            "eval",
            "specs/pbrs.reward",
            "--trajectory",
            str_of(&input),
            "--out",
            str_of(&output),
        ]);
        assert_eq!(out.status.code(), Some(1), "{name}");
        assert!(!output.exists(), "{name}: nothing is written on error");
        text(&out.stderr)
    };
    // Drop the column of `z` (the first one).
    let without_z: String = csv
        .lines()
        .map(|l| l.split_once(',').unwrap().1.to_string() + "\n")
        .collect();
    assert!(run("missing", &without_z).contains("column `z` is missing"));
    let malformed = csv.replacen("\n", "\nnot-a-number", 1);
    let err = run("malformed", &malformed);
    assert!(err.contains("line 2, column `z`: `not-a-number"), "{err}");
    let unknown = csv.replacen("z,", "hieght,", 1);
    assert!(run("unknown", &unknown).contains("column `hieght`: `hieght` is not a signal"));
}

#[test]
fn eval_needs_only_the_columns_a_spec_reads_and_refuses_nonfinite_rewards() {
    let dir = Scratch::new("eval-nonfinite");
    let spec = dir.path("log.reward");
    std::fs::write(&spec, "env humanoid\nreward height 1 log(z / 1 m)\n").unwrap();
    // Two columns suffice for a spec that reads `z` (and `dt`, `done`).
    let input = dir.path("in.csv");
    std::fs::write(&input, "z,dt,done\n0.6,0.01,0\n-0.5,0.01,0\n0.7,0.01,1\n").unwrap();
    let output = dir.path("out.csv");
    let args = |allow: bool| {
        let mut a = vec![
            "eval",
            spec.to_str().unwrap(),
            "--trajectory",
            input.to_str().unwrap(),
            "--out",
            output.to_str().unwrap(),
        ];
        if allow {
            a.push("--allow-nonfinite");
        }
        pbrsc(&a)
    };
    let refused = args(false);
    assert_eq!(refused.status.code(), Some(1));
    let err = text(&refused.stderr);
    assert!(err.contains("step 1: `height` is NaN"), "{err}");
    assert!(!output.exists(), "nothing is written");
    let allowed = args(true);
    assert_eq!(allowed.status.code(), Some(0), "{}", text(&allowed.stderr));
    assert!(std::fs::read_to_string(&output).unwrap().contains("NaN"));
}

#[test]
fn signals_lists_the_schema_with_units() {
    let out = pbrsc(&["signals"]);
    assert_eq!(out.status.code(), Some(0));
    let table = text(&out.stdout);
    assert!(
        table.contains("| `force` |  | per body (11) x (x, y, z) | N |"),
        "{table}"
    );
    assert!(table.contains("| `heading` |  | scalar | rad |"));
    let bad = pbrsc(&["signals", "quadruped"]);
    assert_ne!(bad.status.code(), Some(0));
    assert!(text(&bad.stderr).contains("unknown robot `quadruped`"));
}
