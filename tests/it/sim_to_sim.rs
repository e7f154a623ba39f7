//! `pbrsc export RUN --mujoco DIR` through the binary, then its runner in
//! MuJoCo (from the test venv) against pbrsc: on states pbrsc's env reached,
//! written into MuJoCo, the runner's observation rows equal pbrsc's (no
//! noise) and the MJCF's actuators give pbrsc's clipped PD torques, for the
//! humanoid, for a robot file's robot (the toy walker of `robots.rs`) and for
//! the shipped Go2 (mesh feet) and G1 (a declared gait clock).

use pbrsc_env::LeggedEnv;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::json;
use std::path::Path;

use crate::support::binary::{Scratch, pbrsc_ok, str_of, train_tiny};
use crate::support::python::run_python;

const DRIVER: &str = r#"
import json, sys
import numpy as np
import mujoco, onnxruntime
sys.path.insert(0, sys.argv[1])
import run_mujoco as rm

session = onnxruntime.InferenceSession(sys.argv[1] + "/policy.onnx", providers=["CPUExecutionProvider"])
meta = rm.read_metadata(session)
model = mujoco.MjModel.from_xml_path(sys.argv[1] + "/robot.xml")
ctl = rm.Controller(model, session, meta)
data = mujoco.MjData(model)
ground = model.geom("ground").id
out = {"obs": [], "torque": [], "contacts": 0, "solref_gap": 0.0}
for s in json.load(open(sys.argv[2])):
    rot = np.array(s["rotation"]).reshape(3, 3)
    w = np.array(s["angvel"])
    data.qpos[:3] = s["position"]
    mujoco.mju_mat2Quat(data.qpos[3:7], rot.flatten())
    data.qvel[:3] = np.array(s["linvel_com"]) - np.cross(w, rot @ model.body_ipos[1])
    data.qvel[3:6] = rot.T @ w
    data.qpos[ctl.qadr] = s["q"]
    data.qvel[ctl.vadr] = s["qd"]
    ctl.last_action[:] = s["action"]
    ctl.phase = s["phase"]
    data.ctrl[ctl.act_ids] = s["target"]
    mujoco.mj_forward(model, data)
    out["obs"].append(ctl.observe(data, np.array(s["cmd"]), np.array(s["contact"])).tolist())
    out["torque"].append(data.actuator_force[ctl.act_ids].tolist())
    for c in data.contact[:data.ncon]:
        out["contacts"] += 1
        out["solref_gap"] = max(out["solref_gap"], float(abs(c.solref - model.geom_solref[ground]).max()))
json.dump(out, open(sys.argv[3], "w"))
"#;

/// States of the run's env after 25 random steps, with pbrsc's observation
/// rows and the PD torques of random targets at them.
fn states(run: &Path) -> (Vec<serde_json::Value>, Vec<Vec<f32>>, Vec<Vec<f32>>) {
    let loaded = pbrsc_run::load_run(run).unwrap();
    let mut config = loaded.config.env.clone();
    config.observations.noise = false;
    let n = 6;
    let mut env = LeggedEnv::new(&config, n, 9).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let nj = env.action_dim();
    // Long enough for every shipped robot to land from its reset height.
    for _ in 0..25 {
        let actions: Vec<f32> = (0..n * nj).map(|_| rng.random_range(-1.0..1.0)).collect();
        env.step(&actions);
    }
    let schema = env.schema().clone();
    let id = |name: &str| schema.lookup(name).unwrap();
    let s = env.signals();
    let read = |name: &str, e: usize, w: usize| {
        (0..w).map(|k| s.get(id(name), k, e)).collect::<Vec<f32>>()
    };
    let robot = env.robot().clone();
    let obs_dim = env.obs_dim();
    let (mut out, mut obs, mut torques) = (Vec::new(), Vec::new(), Vec::new());
    for e in 0..n {
        let base = env.base_state(e);
        let m = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            f64::from(base.rotation.w),
            f64::from(base.rotation.x),
            f64::from(base.rotation.y),
            f64::from(base.rotation.z),
        ));
        let r = m.to_rotation_matrix();
        let (q, qd) = (read("q", e, nj), read("qd", e, nj));
        let target: Vec<f32> = (0..nj)
            .map(|j| robot.q_default[j] + rng.random_range(-0.5..0.5))
            .collect();
        torques.push(
            (0..nj)
                .map(|j| robot.gains.torque(j, target[j], q[j], qd[j]))
                .collect(),
        );
        out.push(json!({
            "position": base.position.to_array(),
            "rotation": r.matrix().transpose().as_slice(),
            "linvel_com": base.linvel.to_array(),
            "angvel": base.angvel.to_array(),
            "q": q, "qd": qd, "action": read("a", e, nj), "phase": read("phase", e, 1)[0],
            "cmd": read("cmd", e, 3), "contact": read("contact", e, robot.feet.len()),
            "target": target,
        }));
        obs.push(env.observations()[e * obs_dim..(e + 1) * obs_dim].to_vec());
    }
    (out, obs, torques)
}

fn check_against_mujoco(run: &Path, scratch: &Scratch) {
    let dir = run.join("mujoco");
    let said = pbrsc_ok(&["export", str_of(run), "--mujoco", str_of(&dir)]);
    assert!(said.contains("run_mujoco.py"), "{said}");
    let (states, obs, torques) = states(run);
    let input = scratch.path("states.json");
    let output = scratch.path("mujoco.json");
    std::fs::write(&input, serde_json::to_string(&states).unwrap()).unwrap();
    run_python(
        DRIVER,
        &[str_of(&dir), str_of(&input), str_of(&output)],
        &scratch.0,
    );
    let theirs: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&output).unwrap()).unwrap();
    let (mut obs_gap, mut torque_gap) = (0.0f64, 0.0f64);
    for (e, (ours, tau)) in obs.iter().zip(&torques).enumerate() {
        let row: Vec<f64> = serde_json::from_value(theirs["obs"][e].clone()).unwrap();
        assert_eq!(row.len(), ours.len());
        for (a, b) in ours.iter().zip(&row) {
            obs_gap = obs_gap.max((f64::from(*a) - b).abs());
        }
        let mj: Vec<f64> = serde_json::from_value(theirs["torque"][e].clone()).unwrap();
        for (a, b) in tau.iter().zip(&mj) {
            torque_gap = torque_gap.max((f64::from(*a) - b).abs() / (1.0 + b.abs()));
        }
    }
    println!(
        "{}: observation gap {obs_gap:.1e}, torque gap {torque_gap:.1e}",
        run.display()
    );
    assert!(obs_gap < 1e-6, "observations differ by {obs_gap}");
    // The exported contact is the ground's, not a mix with the robot's
    // geoms' default (MuJoCo averages equal priorities).
    let contacts = theirs["contacts"].as_u64().unwrap();
    assert!(contacts > 0, "{}: no contact to check", run.display());
    let solref_gap = theirs["solref_gap"].as_f64().unwrap();
    assert!(
        solref_gap < 1e-12,
        "contacts' solref differs from the ground's by {solref_gap}"
    );
    assert!(torque_gap < 1e-6, "PD torques differ by {torque_gap}");
}

#[test]
#[cfg_attr(
    not(pbrsc_test_python),
    ignore = "needs Python with mujoco and onnxruntime: set PBRSC_TEST_PYTHON=1 (.ci/run installs tests/requirements.txt)"
)]
fn the_runner_observes_and_actuates_as_pbrsc_does() {
    let scratch = Scratch::new("sim-to-sim");
    let run = scratch.path("humanoid");
    train_tiny(&run, &[]);
    check_against_mujoco(&run, &scratch);
    // A robot file's robot.
    let toy = crate::robots::write_toy_in(&scratch.path("toy"));
    let toy_run = scratch.path("toy-run");
    let mut args = vec![
        "train",
        str_of(&toy),
        "--no-progress",
        "--out",
        str_of(&toy_run),
    ];
    args.extend_from_slice(&crate::robots::TINY);
    pbrsc_ok(&args);
    check_against_mujoco(&toy_run, &scratch);
}

#[test]
#[cfg_attr(
    not(pbrsc_test_python),
    ignore = "needs Python with mujoco and onnxruntime: set PBRSC_TEST_PYTHON=1 (.ci/run installs tests/requirements.txt)"
)]
fn the_runner_observes_and_actuates_as_pbrsc_does_on_the_shipped_robots() {
    let scratch = Scratch::new("sim-to-sim-shipped");
    for (name, spec) in [
        ("go2", "examples/go2_walk.reward"),
        ("g1", "examples/g1_walk.reward"),
    ] {
        let run = scratch.path(name);
        let mut args = vec!["train", spec, "--no-progress", "--out", str_of(&run)];
        args.extend_from_slice(&crate::robots::TINY);
        pbrsc_ok(&args);
        check_against_mujoco(&run, &scratch);
    }
}
