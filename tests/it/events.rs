//! TensorBoard event files read back by the `tensorboard` package's own
//! reader: every figure of metrics.jsonl is there once, under its rsl_rl-style
//! tag, also after a resume that cut the metrics back.

use crate::support::binary::{Scratch, pbrsc_ok, str_of};
use crate::support::python::run_python;
use std::collections::BTreeMap;
use std::path::Path;

/// Prints every scalar of every event file in the folder `argv[1]` as a JSON line.
const READER: &str = r#"
import json, os, sys
from tensorboard.backend.event_processing.event_file_loader import EventFileLoader
from tensorboard.util import tensor_util

run = sys.argv[1]
for name in sorted(n for n in os.listdir(run) if "tfevents" in n):
    for event in EventFileLoader(os.path.join(run, name)).Load():
        if event.HasField("file_version"):
            print(json.dumps({"file_version": event.file_version}))
        for value in event.summary.value:
            # The loader migrates simple values to scalar tensors, as TensorBoard shows them.
            if value.WhichOneof("value") == "simple_value":
                number = value.simple_value
            else:
                number = float(tensor_util.make_ndarray(value.tensor))
            print(json.dumps({"step": event.step, "wall_time": event.wall_time,
                              "tag": value.tag, "value": number}))
"#;

/// A metric's field in metrics.jsonl and the tag TensorBoard shows it under.
const TAGS: [(&str, &str); 17] = [
    ("value_loss", "Loss/value_function"),
    ("surrogate_loss", "Loss/surrogate"),
    ("entropy", "Loss/entropy"),
    ("kl", "Loss/kl"),
    ("learning_rate", "Loss/learning_rate"),
    ("action_std", "Policy/mean_noise_std"),
    ("total_return", "Train/mean_reward"),
    ("baseline_return", "Train/mean_baseline_reward"),
    ("episode_seconds", "Train/mean_episode_seconds"),
    ("failure_rate", "Train/failure_rate"),
    ("episodes", "Train/episodes"),
    ("env_steps", "Train/env_steps"),
    ("env_steps_per_second", "Perf/total_fps"),
    ("rollout_seconds", "Perf/collection_time"),
    ("env_seconds", "Perf/env_time"),
    ("learn_seconds", "Perf/learning_time"),
    ("wall_seconds", "Perf/wall_seconds"),
];

/// (step, tag) -> value of every figure of metrics.jsonl, rounded to f32 as
/// TensorBoard's scalars are.
fn expected(run: &Path) -> BTreeMap<(u64, String), f32> {
    let text = std::fs::read_to_string(run.join("metrics.jsonl")).unwrap();
    let mut want = BTreeMap::new();
    for line in text.lines() {
        let row: serde_json::Value = serde_json::from_str(line).unwrap();
        let step = row["iteration"].as_u64().unwrap();
        for (field, value) in row.as_object().unwrap() {
            if field == "iteration" || field == "terms" || field == "step_terms" {
                continue;
            }
            let tag = TAGS
                .iter()
                .find(|(f, _)| f == field)
                .unwrap_or_else(|| panic!("metric `{field}` has no TensorBoard tag in this test"))
                .1;
            if let Some(v) = value.as_f64() {
                want.insert((step, tag.to_owned()), v as f32);
            }
        }
        for term in row["terms"].as_array().unwrap() {
            let name = term[0].as_str().unwrap();
            if let Some(v) = term[1].as_f64() {
                want.insert((step, format!("Episode/rew_{name}")), v as f32);
            }
        }
        for step_term in row["step_terms"].as_array().unwrap() {
            let name = step_term["term"].as_str().unwrap();
            for moment in ["mean", "std"] {
                let v = step_term[moment].as_f64().unwrap();
                want.insert((step, format!("Step/rew_{name}_{moment}")), v as f32);
            }
        }
    }
    want
}

/// What TensorBoard's reader sees, each (step, tag) at most once.
fn read_back(run: &Path) -> BTreeMap<(u64, String), f32> {
    let out = run_python(READER, &[str_of(run)], run);
    let mut seen = BTreeMap::new();
    let mut versions = 0;
    for line in out.lines() {
        let event: serde_json::Value = serde_json::from_str(line).unwrap();
        if event.get("file_version").is_some() {
            versions += 1;
            continue;
        }
        let key = (
            event["step"].as_u64().unwrap(),
            event["tag"].as_str().unwrap().to_owned(),
        );
        let value = event["value"].as_f64().unwrap() as f32;
        assert!(seen.insert(key.clone(), value).is_none(), "{key:?} twice");
    }
    assert_eq!(versions, 1, "one event file with one version record");
    seen
}

#[test]
#[cfg_attr(
    not(pbrsc_test_python),
    ignore = "needs Python with tensorboard: set PBRSC_TEST_PYTHON=1 (.ci/run installs tests/requirements.txt)"
)]
fn tensorboard_reads_every_metric_once_also_after_a_resume() {
    let scratch = Scratch::new("events");
    let run = scratch.path("run");
    pbrsc_ok(&[
        "train",
        "specs/pbrs.reward",
        "--envs",
        "4",
        "--iterations",
        "3",
        "--set",
        "checkpoint_every=1",
        "--no-progress",
        "--out",
        str_of(&run),
    ]);
    let first = read_back(&run);
    assert_eq!(first, expected(&run));
    assert!(first.keys().any(|(step, _)| *step == 3));
    // Iteration 3's checkpoint lost: the resume repeats iteration 3 (and goes on to 4).
    std::fs::remove_file(run.join("checkpoints/iter_000003.ckpt")).unwrap();
    pbrsc_ok(&[
        "train",
        "--resume",
        str_of(&run),
        "--iterations",
        "4",
        "--no-progress",
    ]);
    let resumed = read_back(&run);
    let want = expected(&run);
    assert_eq!(resumed, want);
    let steps: std::collections::BTreeSet<u64> = want.keys().map(|(s, _)| *s).collect();
    assert_eq!(steps, [1, 2, 3, 4].into());
    // The iterations kept from before the resume are the same figures.
    for (key, value) in &first {
        if key.0 <= 2 {
            assert_eq!(resumed.get(key), Some(value), "{key:?}");
        }
    }
}
