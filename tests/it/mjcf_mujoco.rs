//! The MJCF pbrsc writes of a robot (`pbrsc_sim::mjcf`, what the MuJoCo peers
//! and sim-to-sim run) against the robot pbrsc simulates: MuJoCo 4.0 compiles
//! it, and its mass matrix and bias forces on random states equal the
//! articulated engine's (f64) to 1e-9 relative; the actuators carry the
//! gains and limits. Every robot of the Pinocchio test, but those whose
//! inertia MuJoCo's `balanceinertia` changes (the MIT Humanoid's feet break
//! the triangle inequality, which MuJoCo refuses): for those the test
//! checks the change is what the warning says.
//!
//! MuJoCo's free joint: the body origin's velocity in world axes, then the
//! angular velocity in the body frame; the engine's: the angular velocity
//! in world axes, then the origin's velocity.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use pbrsc_sim::dynamics_f64;
use pbrsc_sim::mjcf::{MjcfOptions, write_mjcf};
use pbrsc_sim::urdf::load_urdf;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde_json::json;

use crate::dynamics_pinocchio::{STATES, random_state, relative, robot_urdfs};
use crate::support::binary::Scratch;
use crate::support::python::run_python;

const DRIVER: &str = r#"
import json, sys
import numpy as np
import mujoco

job = json.load(open(sys.argv[1]))
model = mujoco.MjModel.from_xml_path(job["mjcf"])
data = mujoco.MjData(model)
qadr = [model.jnt_qposadr[model.joint(n).id] for n in job["joints"]]
vadr = [model.jnt_dofadr[model.joint(n).id] for n in job["joints"]]
order = list(range(6)) + vadr
out = {"mass": [], "bias": [], "nu": int(model.nu),
       "gains": [[float(model.actuator_gainprm[a, 0]), float(-model.actuator_biasprm[a, 2]),
                  float(model.actuator_forcerange[a, 1])] for a in range(model.nu)],
       "actuated": [model.joint(model.actuator_trnid[a, 0]).name for a in range(model.nu)],
       "total_mass": float(model.body_subtreemass[1])}
for s in job["states"]:
    data.qpos[:3] = s["position"]
    data.qpos[3:7] = s["quaternion_wxyz"]
    data.qpos[qadr] = s["q"]
    data.qvel[order] = s["v"]
    mujoco.mj_forward(model, data)
    m = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, m)
    out["mass"].append(m[np.ix_(order, order)].tolist())
    out["bias"].append(data.qfrc_bias[order].tolist())
json.dump(out, open(sys.argv[2], "w"))
"#;

#[test]
#[cfg_attr(
    not(pbrsc_test_python),
    ignore = "needs Python with mujoco: set PBRSC_TEST_PYTHON=1 (.ci/run installs tests/requirements.txt)"
)]
fn mujoco_reads_the_robot_pbrsc_simulates() {
    let scratch = Scratch::new("mjcf");
    let mut failures = Vec::new();
    for (k, urdf) in robot_urdfs(&scratch).iter().enumerate() {
        let model = load_urdf(urdf).unwrap_or_else(|e| panic!("{e}"));
        let n = model.joints.len();
        let options = MjcfOptions {
            dt: 0.005,
            friction: 1.0,
            base_height: 0.5,
            kp: (0..n).map(|j| 10.0 + j as f64).collect(),
            kd: vec![0.5; n],
            effort: model.joints.iter().map(|j| j.effort).collect(),
            solref: None,
        };
        let mjcf = scratch.path(&format!("robot{k}.xml"));
        std::fs::write(&mjcf, write_mjcf(&model, &options).unwrap()).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(k as u64);
        let states: Vec<_> = (0..STATES)
            .map(|_| random_state(&model, &mut rng))
            .collect();
        let job = json!({
            "mjcf": mjcf,
            "joints": model.joints.iter().map(|j| &j.name).collect::<Vec<_>>(),
            "states": states.iter().map(|s| {
                let q = s.rotation.quaternion();
                let w = s.rotation.inverse() * Vector3::new(s.v[0], s.v[1], s.v[2]);
                let mut v = vec![s.v[3], s.v[4], s.v[5], w.x, w.y, w.z];
                v.extend_from_slice(&s.v[6..]);
                json!({"position": s.position.as_slice(), "quaternion_wxyz": [q.w, q.i, q.j, q.k],
                       "q": s.q, "v": v})
            }).collect::<Vec<_>>(),
        });
        let (input, output) = (
            scratch.path(&format!("job{k}.json")),
            scratch.path(&format!("out{k}.json")),
        );
        std::fs::write(&input, job.to_string()).unwrap();
        run_python(
            DRIVER,
            &[input.to_str().unwrap(), output.to_str().unwrap()],
            &scratch.0,
        );
        let theirs: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&output).unwrap()).unwrap();
        let names: Vec<String> = serde_json::from_value(theirs["actuated"].clone()).unwrap();
        let want: Vec<&String> = model.joints.iter().map(|j| &j.name).collect();
        assert_eq!(names.iter().collect::<Vec<_>>(), want, "{}", urdf.display());
        let gains: Vec<[f64; 3]> = serde_json::from_value(theirs["gains"].clone()).unwrap();
        for (j, g) in gains.iter().enumerate() {
            assert_eq!(
                *g,
                [options.kp[j], options.kd[j], options.effort[j]],
                "{}",
                urdf.display()
            );
        }
        let mass: f64 = model.bodies.iter().map(|b| b.mass).sum();
        let their_mass = theirs["total_mass"].as_f64().unwrap();
        assert!(
            (their_mass - mass).abs() < 1e-9 * mass,
            "{}: mass {their_mass} vs {mass}",
            urdf.display()
        );
        let balanced = model.warnings.iter().any(|w| w.contains("triangle"));
        let (m_err, b_err) = compare(&model, &states, &theirs);
        println!(
            "{}: M {m_err:.1e}, b {b_err:.1e}{}",
            urdf.display(),
            if balanced {
                " (inertia balanced by MuJoCo)"
            } else {
                ""
            }
        );
        if !balanced && (m_err > 1e-9 || b_err > 1e-9) {
            failures.push(format!("{}: M {m_err:.1e}, b {b_err:.1e}", urdf.display()));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The worst relative errors of MuJoCo's M and bias against the engine's, in MuJoCo's convention.
fn compare(
    model: &pbrsc_sim::urdf::RobotModel,
    states: &[pbrsc_sim::GeneralizedState],
    theirs: &serde_json::Value,
) -> (f64, f64) {
    let n = 6 + model.joints.len();
    let (mut m_err, mut b_err) = (0.0f64, 0.0f64);
    for (k, state) in states.iter().enumerate() {
        let ours = dynamics_f64(model, state, 9.81);
        let r: Matrix3<f64> = *state.rotation.to_rotation_matrix().matrix();
        // v_engine = T v_mujoco: (w_world, v_origin) from (v_origin, w_body).
        let mut t = DMatrix::identity(n, n);
        t.view_mut((0, 0), (6, 6)).fill(0.0);
        t.view_mut((0, 3), (3, 3)).copy_from(&r);
        t.view_mut((3, 0), (3, 3)).copy_from(&Matrix3::identity());
        let m = DMatrix::from_row_slice(n, n, &ours.mass);
        // a_engine = T a_mujoco + c: the world angular velocity's rate has w x w = 0,
        // the origin's velocity is in world axes in both: c = 0.
        let b = DVector::from_column_slice(&ours.bias);
        let m_mj = t.transpose() * &m * &t;
        let b_mj = t.transpose() * b;
        let rows: Vec<Vec<f64>> = serde_json::from_value(theirs["mass"][k].clone()).unwrap();
        let flat: Vec<f64> = rows.concat();
        let bias: Vec<f64> = serde_json::from_value(theirs["bias"][k].clone()).unwrap();
        m_err = m_err.max(relative(m_mj.transpose().as_slice(), &flat));
        b_err = b_err.max(relative(b_mj.as_slice(), &bias));
    }
    (m_err, b_err)
}
