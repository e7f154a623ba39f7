//! `pbrsc compile --emit python`: the generated module, run with NumPy on
//! random batches along trajectories with resets, gives the evaluator's
//! rewards for every spec in `specs/` and `examples/` (and a spec with
//! curricula, its weights moving along the way) and every variant; the
//! command's bad input is a clear error that writes nothing.

use crate::support::batch::random_batch_of;
use crate::support::binary::{Scratch, pbrsc, pbrsc_ok, str_of, text};
use crate::support::files::reward_files;
use crate::support::python::run_python;
use pbrsc_eval::Evaluator;
use pbrsc_lang::Shaping;
use pbrsc_lang::check::Progress;
use pbrsc_lang::driver::{CompileOptions, compile_with};
use pbrsc_python::{ModuleInfo, emit_python};
use pbrsc_run::robots::RobotLoader;
use pbrsc_schema::SignalBatch;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};

/// Runs every job of the manifest `argv[1]`: loads the module, replays the
/// recorded resets and steps on the recorded batches, writes total and terms
/// of every step as little-endian f32.
const DRIVER: &str = r#"
import importlib.util, json, sys
import numpy as np

for job in json.load(open(sys.argv[1])):
    spec = importlib.util.spec_from_file_location("reward", job["module"])
    reward = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(reward)
    n, widths = job["n_envs"], job["widths"]
    per_batch = sum(w for _, w in widths) * n
    data = np.fromfile(job["batches"], dtype="<f4")
    r = reward.Reward(n)
    out = []
    steps = 0
    for k, op in enumerate(job["ops"]):
        batch = data[k * per_batch:(k + 1) * per_batch]
        signals, column = {}, 0
        for name, w in widths:
            block = batch[column * n:(column + w) * n].reshape(w, n).T
            signals[name] = block[:, 0] if w == 1 else block
            column += w
        if op == "step":
            # The test's progress: an iteration every 4 steps, as the Rust side sets it.
            r.set_progress(steps // 4, steps * n)
            steps += 1
            total, terms = r.step(signals)
            out.append(total)
            out.extend(terms[t] for t in reward.TERMS)
        else:
            r.reset(None if op == "all" else op, signals)
    np.concatenate(out).astype("<f4").tofile(job["out"])
"#;

const N_ENVS: usize = 37;
const STEPS: usize = 40;

/// Every spec the project ships.
fn shipped_specs() -> Vec<PathBuf> {
    let curriculum = PathBuf::from("tests/data/curriculum.reward");
    [
        reward_files("specs"),
        reward_files("examples"),
        vec![curriculum],
    ]
    .concat()
}

/// One spec's variant: the module written, the batches and the operations
/// recorded, and the evaluator's rewards (per step: total, then each term).
struct Job {
    name: String,
    manifest: serde_json::Value,
    want: Vec<f32>,
    n_terms: usize,
}

fn record(batches: &mut Vec<f32>, batch: &SignalBatch) {
    batches.extend_from_slice(batch.as_slice());
}

/// Drives the evaluator along a random trajectory: ended envs are reset
/// from a fresh batch, as the env does.
fn job(dir: &Path, spec: &Path, shaping: Shaping, seed: u64) -> Job {
    let options = CompileOptions {
        shaping: Some(shaping),
        weight_scales: vec![],
    };
    // Through the loader that reads robot files: a spec's robot is its own.
    let compiled = compile_with(&RobotLoader, spec, &options)
        .unwrap_or_else(|f| panic!("{}", f.render_plain()));
    let program = &compiled.program;
    let name = format!(
        "{}-{}",
        spec.file_stem().unwrap().to_str().unwrap(),
        shaping.tag()
    );
    let module = dir.join(format!("{name}.py"));
    let info = ModuleInfo::new(spec.display().to_string(), &compiled.checked.schema);
    std::fs::write(&module, emit_python(program, &info)).unwrap();
    let schema = compiled.checked.schema.clone();
    let mut eval = Evaluator::new(program, &schema, N_ENVS).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut batches, mut ops, mut want) = (Vec::new(), Vec::new(), Vec::new());
    let first = random_batch_of(&schema, &mut rng, N_ENVS, 0.0);
    eval.reset_all(&first);
    record(&mut batches, &first);
    ops.push(serde_json::json!("all"));
    let done = schema.lookup("done").unwrap();
    for step in 0..STEPS {
        // Progress moves so that curricula change weights along the way.
        eval.set_progress(Progress {
            iterations: (step / 4) as u64,
            env_steps: (step * N_ENVS) as u64,
        });
        let batch = random_batch_of(&schema, &mut rng, N_ENVS, 0.15);
        let rewards = eval.eval(&batch);
        want.extend_from_slice(rewards.total);
        want.extend_from_slice(rewards.terms);
        record(&mut batches, &batch);
        ops.push(serde_json::json!("step"));
        let ended: Vec<usize> = (0..N_ENVS)
            .filter(|&e| batch.get(done, 0, e) != 0.0)
            .collect();
        if !ended.is_empty() {
            let fresh = random_batch_of(&schema, &mut rng, N_ENVS, 0.0);
            eval.reset(&ended, &fresh);
            record(&mut batches, &fresh);
            ops.push(serde_json::json!(ended));
        }
    }
    let data = dir.join(format!("{name}.f32"));
    let bytes: Vec<u8> = batches.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(&data, bytes).unwrap();
    let widths: Vec<(String, usize)> = schema
        .signals
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let id = pbrsc_schema::SignalId(i as u32);
            (s.name.to_string(), schema.width(id))
        })
        .collect();
    let manifest = serde_json::json!({
        "module": module, "batches": data, "out": dir.join(format!("{name}.out")),
        "n_envs": N_ENVS, "widths": widths, "ops": ops,
    });
    Job {
        name,
        manifest,
        want,
        n_terms: program.terms().len(),
    }
}

/// Equal up to f32 rounding of differently ordered arithmetic (the
/// evaluator's `exp` is its own): NaN where the evaluator has NaN.
fn close(got: f32, want: f32) -> bool {
    if want.is_nan() || got.is_nan() {
        return want.is_nan() && got.is_nan();
    }
    if want.is_infinite() || got.is_infinite() {
        return want == got;
    }
    (got - want).abs() <= 1e-5 * want.abs().max(1.0)
}

#[test]
#[cfg_attr(
    not(pbrsc_test_python),
    ignore = "needs Python with numpy: set PBRSC_TEST_PYTHON=1 (.ci/run installs tests/requirements.txt)"
)]
fn the_python_module_equals_the_evaluator_for_every_shipped_spec() {
    let scratch = Scratch::new("python-reward");
    let mut jobs = Vec::new();
    for (k, spec) in shipped_specs().iter().enumerate() {
        for shaping in Shaping::ALL {
            jobs.push(job(&scratch.0, spec, shaping, 100 + k as u64));
        }
    }
    assert!(jobs.len() >= 30, "{} jobs", jobs.len());
    let manifest = scratch.path("jobs.json");
    let all: Vec<&serde_json::Value> = jobs.iter().map(|j| &j.manifest).collect();
    std::fs::write(&manifest, serde_json::to_string(&all).unwrap()).unwrap();
    run_python(DRIVER, &[str_of(&manifest)], &scratch.0);
    let mut worst = 0.0f32;
    for job in &jobs {
        let out = job.manifest["out"].as_str().unwrap();
        let bytes = std::fs::read(out).unwrap();
        let got: Vec<f32> = bytes
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
            .collect();
        assert_eq!(got.len(), job.want.len(), "{}", job.name);
        // Most rewards are finite and not all zero, so equality says something.
        let finite = job.want.iter().filter(|v| v.is_finite()).count();
        assert!(
            finite * 10 >= job.want.len() * 9,
            "{}: {finite} finite",
            job.name
        );
        assert!(
            job.want.iter().any(|&v| v != 0.0 && v.is_finite()),
            "{}",
            job.name
        );
        let per_step = (job.n_terms + 1) * N_ENVS;
        for (i, (&g, &w)) in got.iter().zip(&job.want).enumerate() {
            let (step, rest) = (i / per_step, i % per_step);
            let (column, env) = (rest / N_ENVS, rest % N_ENVS);
            if g.is_finite() && w.is_finite() {
                worst = worst.max((g - w).abs() / w.abs().max(1.0));
            }
            assert!(
                close(g, w),
                "{}: step {step}, env {env}, {}: python {g}, evaluator {w}",
                job.name,
                if column == 0 {
                    "total".to_string()
                } else {
                    format!("term {}", column - 1)
                }
            );
        }
    }
    eprintln!(
        "{} modules: largest difference from the evaluator {worst:.1e} (relative, at least 1 absolute)",
        jobs.len()
    );
}

#[test]
fn compile_emits_python_to_a_file_and_bad_input_writes_nothing() {
    let scratch = Scratch::new("emit-python");
    let out = scratch.path("reward.py");
    let printed = pbrsc_ok(&[
        "compile",
        "specs/pbrs.reward",
        "--emit",
        "python",
        "--out",
        str_of(&out),
    ]);
    assert!(printed.contains("wrote"), "{printed}");
    let module = std::fs::read_to_string(&out).unwrap();
    let ir = pbrsc_ok(&["compile", "specs/pbrs.reward"]);
    let fingerprint = ir
        .lines()
        .last()
        .unwrap()
        .strip_prefix("fingerprint ")
        .unwrap();
    assert!(module.contains(&format!("FINGERPRINT = \"{fingerprint}\"")));
    assert!(module.contains("VARIANT = \"PBRS\""));
    assert!(module.contains("def legged_gym_compute_reward(env, reward"));
    assert!(module.contains("def isaaclab_wire("));
    assert!(module.contains("def mjlab_wire("));
    // The robot's joints, in the order of per-joint signals, for the adapters to map by name.
    assert!(module.contains("ROBOT = \"humanoid\""));
    assert!(
        module.contains("JOINTS = (\"left_hip_yaw\", \"left_hip_abad\""),
        "{}",
        &module[..200]
    );
    // The variant follows --shaping; stdout without --out.
    let drs = pbrsc_ok(&[
        "compile",
        "specs/pbrs.reward",
        "--emit",
        "python",
        "--shaping",
        "direct",
    ]);
    assert!(drs.contains("VARIANT = \"DRS\""));
    // A spec that fails to compile, and an unwritable --out.
    let bad = scratch.path("bad.reward");
    std::fs::write(&bad, "env humanoid\nreward r 1.0 hieght\n").unwrap();
    let target = scratch.path("bad.py");
    let result = pbrsc(&[
        "compile",
        str_of(&bad),
        "--emit",
        "python",
        "--out",
        str_of(&target),
    ]);
    assert_eq!(result.status.code(), Some(1));
    assert!(
        text(&result.stderr).contains("E0006"),
        "{}",
        text(&result.stderr)
    );
    assert!(!target.exists());
    let nowhere = scratch.path("no-such-dir/reward.py");
    let result = pbrsc(&[
        "compile",
        "specs/pbrs.reward",
        "--emit",
        "python",
        "--out",
        str_of(&nowhere),
    ]);
    assert_eq!(result.status.code(), Some(1));
    assert!(
        text(&result.stderr).contains("cannot write"),
        "{}",
        text(&result.stderr)
    );
    assert!(!nowhere.exists());
}

#[test]
#[cfg_attr(
    not(pbrsc_test_python),
    ignore = "needs Python: set PBRSC_TEST_PYTHON=1 (.ci/run installs tests/requirements.txt)"
)]
fn the_adapters_map_a_frameworks_joints_by_name_and_refuse_a_mismatch_naming_both() {
    let dir = crate::support::binary::Scratch::new("adapter-names");
    let out = dir.path("reward.py");
    pbrsc_ok(&[
        "compile",
        "specs/pbrs.reward",
        "--emit",
        "python",
        "--out",
        str_of(&out),
    ]);
    let script = r#"
import sys
sys.path.insert(0, sys.argv[1])
import reward
theirs = list(reversed(reward.JOINTS))
order = reward._order(theirs, reward.JOINTS, "joints", "the asset", {})
assert [theirs[i] for i in order] == list(reward.JOINTS), order
renamed = ["L_" + j for j in reward.JOINTS]
order = reward._order(renamed, reward.JOINTS, "joints", "the asset", {j: "L_" + j for j in reward.JOINTS})
assert order == list(range(len(renamed)))
try:
    reward._order(["a", "b"], reward.JOINTS, "joints", "mjlab's `robot`", {})
except ValueError as e:
    print(e)
"#;
    let said = crate::support::python::run_python(script, &[str_of(&dir.0)], &dir.0);
    assert!(
        said.contains("the spec's robot `humanoid` has joints left_hip_yaw")
            && said.contains("that mjlab's `robot` lacks; it has: a, b"),
        "{said}"
    );
}
