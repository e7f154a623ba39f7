//! The articulated engine's rigid-body dynamics against Pinocchio's, in f64
//! through `pbrsc_sim::dynamics_f64`: mass matrix (CRBA), bias forces (RNEA
//! at zero acceleration) and forward dynamics on random states (any base
//! orientation, joints within their limits, random velocities and joint
//! torques, no contact), to 1e-9 relative, for every robot in
//! [`robot_urdfs`]. Pinocchio runs in the test venv (`pin` in
//! tests/requirements.txt).
//!
//! Conventions bridged here: Pinocchio's free-flyer velocity is the base
//! origin's velocity and the angular velocity, both in the base frame
//! (linear first), where the engine's is (angular, origin velocity) in
//! world axes; joints are matched by name; a continuous joint is
//! (cos, sin) in Pinocchio's configuration.

use std::path::{Path, PathBuf};

use nalgebra::{DMatrix, DVector, Matrix3, UnitQuaternion, Vector3};
use pbrsc_sim::urdf::{JointKind, RobotModel, load_urdf};
use pbrsc_sim::{GeneralizedState, dynamics_f64};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::json;

use crate::support::binary::Scratch;
use crate::support::python::run_python;

/// Random states per robot.
pub(crate) const STATES: usize = 40;
/// The agreement asked for: relative to the largest entry of each quantity.
const TOLERANCE: f64 = 1e-9;

/// Per job: Pinocchio's mass matrix, bias forces and ABA accelerations,
/// in Pinocchio's base convention with the joints in the job's order.
const DRIVER: &str = r#"
import json, sys
import numpy as np
import pinocchio as pin

job = json.load(open(sys.argv[1]))
model = pin.buildModelFromUrdf(job["urdf"], pin.JointModelFreeFlyer())
data = model.createData()
joints = [model.joints[model.getJointId(name)] for name in job["joints"]]
assert all(j.nv == 1 for j in joints), "one-DoF joints only"
order = list(range(6)) + [j.idx_v for j in joints]
for j, armature in zip(joints, job["armature"]):
    model.armature[j.idx_v] = armature
out = []
for s in job["states"]:
    q = np.zeros(model.nq)
    q[:3] = s["position"]
    q[3:7] = s["quaternion_xyzw"]
    for j, value in zip(joints, s["q"]):
        if j.nq == 2:
            q[j.idx_q:j.idx_q + 2] = [np.cos(value), np.sin(value)]
        else:
            q[j.idx_q] = value
    v = np.zeros(model.nv)
    v[order] = s["v"]
    tau = np.zeros(model.nv)
    tau[[j.idx_v for j in joints]] = s["tau"]
    m = pin.crba(model, data, q)
    m = np.triu(m) + np.triu(m, 1).T
    b = pin.nle(model, data, q, v)
    a = pin.aba(model, data, q, v, tau)
    out.append({
        "mass": m[np.ix_(order, order)].tolist(),
        "bias": b[order].tolist(),
        "accel": a[order].tolist(),
    })
json.dump(out, open(sys.argv[2], "w"))
"#;

/// A two-legged toy robot with every joint kind the engine takes: a
/// prismatic (telescoping) knee, a continuous wheel, revolute hips about
/// tilted axes, a fixed joint welding a mass to the base, off-diagonal
/// inertias and centres of mass off the joint axes, rotor inertias.
pub const TOY_BIPED_URDF: &str = r#"<robot name="toy_biped">
  <link name="base">
    <inertial><origin xyz="0.02 -0.01 0.05" rpy="0.1 0 0.2"/><mass value="6"/>
      <inertia ixx="0.08" ixy="0.004" ixz="-0.002" iyy="0.06" iyz="0.003" izz="0.05"/></inertial>
    <collision><geometry><box size="0.3 0.25 0.15"/></geometry></collision>
  </link>
  <link name="battery">
    <inertial><origin xyz="0 0 0.01"/><mass value="1.5"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.003" iyz="0" izz="0.005"/></inertial>
  </link>
  <joint name="battery_mount" type="fixed">
    <parent link="base"/><child link="battery"/><origin xyz="-0.05 0 0.1" rpy="0 0.3 0"/>
  </joint>
  <link name="left_thigh">
    <inertial><origin xyz="0.01 0.005 -0.12"/><mass value="1.2"/>
      <inertia ixx="0.012" ixy="0.0005" ixz="0.001" iyy="0.011" iyz="-0.0004" izz="0.002"/></inertial>
  </link>
  <joint name="left_hip" type="revolute">
    <parent link="base"/><child link="left_thigh"/>
    <origin xyz="0.0 0.1 -0.08" rpy="0.05 -0.1 0.0"/><axis xyz="0.1 1 0.05"/>
    <limit lower="-1.2" upper="1.4" effort="40" velocity="20"/>
    <dynamics damping="0" friction="0" rotor_inertia="0.02"/>
  </joint>
  <link name="left_shank">
    <inertial><origin xyz="0 0 -0.1"/><mass value="0.6"/>
      <inertia ixx="0.005" ixy="0" ixz="0.0002" iyy="0.005" iyz="0" izz="0.0006"/></inertial>
  </link>
  <joint name="left_knee" type="prismatic">
    <parent link="left_thigh"/><child link="left_shank"/>
    <origin xyz="0 0 -0.25" rpy="0 0.2 0"/><axis xyz="0 0 1"/>
    <limit lower="-0.08" upper="0.05" effort="200" velocity="1"/>
    <dynamics damping="0" rotor_inertia="0.5"/>
  </joint>
  <link name="left_wheel">
    <inertial><mass value="0.3"/>
      <inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.0007" iyz="0" izz="0.0004"/></inertial>
    <collision><geometry><cylinder radius="0.05" length="0.03"/></geometry></collision>
  </link>
  <joint name="left_wheel_spin" type="continuous">
    <parent link="left_shank"/><child link="left_wheel"/>
    <origin xyz="0 0.02 -0.22"/><axis xyz="0 1 0"/>
    <limit effort="5" velocity="50"/>
  </joint>
  <link name="right_thigh">
    <inertial><origin xyz="-0.01 0 -0.11"/><mass value="1.1"/>
      <inertia ixx="0.011" ixy="0" ixz="0" iyy="0.012" iyz="0.0003" izz="0.0025"/></inertial>
  </link>
  <joint name="right_hip" type="revolute">
    <parent link="base"/><child link="right_thigh"/>
    <origin xyz="0.0 -0.1 -0.08" rpy="-0.05 0 0.1"/><axis xyz="1 0 0"/>
    <limit lower="-0.6" upper="0.6" effort="40" velocity="20"/>
    <dynamics damping="0" rotor_inertia="0.015"/>
  </joint>
  <link name="right_shank">
    <inertial><origin xyz="0 0.01 -0.12"/><mass value="0.7"/>
      <inertia ixx="0.006" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.0007"/></inertial>
    <collision><origin xyz="0 0 -0.25"/><geometry><sphere radius="0.03"/></geometry></collision>
  </link>
  <joint name="right_knee" type="revolute">
    <parent link="right_thigh"/><child link="right_shank"/>
    <origin xyz="0 0 -0.24"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="2.2" effort="60" velocity="20"/>
  </joint>
</robot>"#;

/// Every robot checked: the MIT Humanoid, the toy biped, each URDF under
/// `robots/*/` and those `PBRSC_PINOCCHIO_URDFS` lists (`:`-separated; for
/// a check by hand of a robot the repository does not ship).
pub(crate) fn robot_urdfs(scratch: &Scratch) -> Vec<PathBuf> {
    let toy = scratch.path("toy_biped.urdf");
    std::fs::write(&toy, TOY_BIPED_URDF).unwrap();
    let mut urdfs = vec![PathBuf::from("assets/mit_humanoid.urdf"), toy];
    if let Ok(dirs) = std::fs::read_dir("robots") {
        let mut shipped: Vec<PathBuf> = (dirs.flatten())
            .flat_map(|dir| {
                std::fs::read_dir(dir.path())
                    .into_iter()
                    .flatten()
                    .flatten()
            })
            .map(|file| file.path())
            .filter(|path| path.extension().is_some_and(|e| e == "urdf"))
            .collect();
        shipped.sort();
        urdfs.extend(shipped);
    }
    if let Ok(extra) = std::env::var("PBRSC_PINOCCHIO_URDFS") {
        urdfs.extend(
            extra
                .split(':')
                .filter(|p| !p.is_empty())
                .map(PathBuf::from),
        );
    }
    urdfs
}

/// A random state: any orientation, joints within their limits.
pub(crate) fn random_state(model: &RobotModel, rng: &mut ChaCha8Rng) -> GeneralizedState {
    let quaternion = nalgebra::Quaternion::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
    );
    let q = (model.joints.iter())
        .map(|j| {
            let (lo, hi) = if j.lower.is_finite() {
                (j.lower, j.upper)
            } else {
                (-std::f64::consts::PI, std::f64::consts::PI)
            };
            rng.random_range(lo..=hi)
        })
        .collect();
    GeneralizedState {
        position: Vector3::new(0.3, -0.2, 0.8),
        rotation: UnitQuaternion::from_quaternion(quaternion),
        q,
        v: (0..6 + model.joints.len())
            .map(|_| rng.random_range(-2.0..2.0))
            .collect(),
    }
}

/// `T` with `v_engine = T v_pinocchio`: the base's (linear, angular) in
/// its own frame to (angular, linear) in world axes; joints unchanged.
fn base_change(n: usize, r: &Matrix3<f64>) -> DMatrix<f64> {
    let mut t = DMatrix::identity(n, n);
    t.view_mut((0, 0), (6, 6)).fill(0.0);
    t.view_mut((0, 3), (3, 3)).copy_from(r);
    t.view_mut((3, 0), (3, 3)).copy_from(r);
    t
}

/// The largest relative difference of `ours` from `theirs`.
pub(crate) fn relative(ours: &[f64], theirs: &[f64]) -> f64 {
    let largest = theirs.iter().fold(0.0, |m: f64, x| m.max(x.abs()));
    let gap = (ours.iter().zip(theirs)).fold(0.0, |m: f64, (a, b)| m.max((a - b).abs()));
    gap / largest
}

/// The worst relative errors (M, b, qdd) of the engine against Pinocchio.
struct Agreement {
    mass: f64,
    bias: f64,
    accel: f64,
}

fn compare(
    model: &RobotModel,
    states: &[(GeneralizedState, Vec<f64>)],
    theirs: &[serde_json::Value],
) -> Agreement {
    let n = 6 + model.joints.len();
    let matrix = |v: &serde_json::Value| {
        let rows: Vec<Vec<f64>> = serde_json::from_value(v.clone()).unwrap();
        DMatrix::from_fn(rows.len(), rows[0].len(), |i, k| rows[i][k])
    };
    let vector = |v: &serde_json::Value| {
        let values: Vec<f64> = serde_json::from_value(v.clone()).unwrap();
        DVector::from_vec(values)
    };
    let mut worst = Agreement {
        mass: 0.0,
        bias: 0.0,
        accel: 0.0,
    };
    for ((state, tau), pin) in states.iter().zip(theirs) {
        let ours = dynamics_f64(model, state, 9.81);
        let r = *state.rotation.to_rotation_matrix().matrix();
        let t = base_change(n, &r);
        let m = DMatrix::from_row_slice(n, n, &ours.mass);
        // a_engine = T a_pin + c: the origin velocity's axes turn with the base.
        let w = Vector3::new(state.v[0], state.v[1], state.v[2]);
        let vo = Vector3::new(state.v[3], state.v[4], state.v[5]);
        let mut c = DVector::zeros(n);
        c.rows_mut(3, 3).copy_from(&w.cross(&vo));
        let b = DVector::from_column_slice(&ours.bias);
        let a = DVector::from_column_slice(&ours.forward(tau));
        let m_pin = t.transpose() * &m * &t;
        let b_pin = t.transpose() * (b + &m * &c);
        let a_pin = t.transpose() * (a - c);
        worst.mass = worst
            .mass
            .max(relative(m_pin.as_slice(), matrix(&pin["mass"]).as_slice()));
        worst.bias = worst
            .bias
            .max(relative(b_pin.as_slice(), vector(&pin["bias"]).as_slice()));
        worst.accel = worst
            .accel
            .max(relative(a_pin.as_slice(), vector(&pin["accel"]).as_slice()));
    }
    worst
}

/// A robot's states and Pinocchio's dynamics at them.
fn pinocchio(
    urdf: &Path,
    model: &RobotModel,
    scratch: &Scratch,
    seed: u64,
) -> (Vec<(GeneralizedState, Vec<f64>)>, Vec<serde_json::Value>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let states: Vec<(GeneralizedState, Vec<f64>)> = (0..STATES)
        .map(|_| {
            let state = random_state(model, &mut rng);
            let tau = (model.joints.iter())
                .map(|j| rng.random_range(-1.0..1.0) * j.effort.max(1.0))
                .collect();
            (state, tau)
        })
        .collect();
    let job = json!({
        "urdf": std::path::absolute(urdf).unwrap(),
        "joints": model.joints.iter().map(|j| &j.name).collect::<Vec<_>>(),
        "armature": model.joints.iter().map(|j| j.armature).collect::<Vec<_>>(),
        "states": states.iter().map(|(s, tau)| {
            let q = s.rotation.quaternion();
            // Pinocchio's base velocity: origin velocity, then angular, base frame.
            let r_t = s.rotation.inverse();
            let w = r_t * Vector3::new(s.v[0], s.v[1], s.v[2]);
            let vo = r_t * Vector3::new(s.v[3], s.v[4], s.v[5]);
            let mut v: Vec<f64> = vo.iter().chain(w.iter()).copied().collect();
            v.extend_from_slice(&s.v[6..]);
            json!({
                "position": s.position.as_slice(),
                "quaternion_xyzw": [q.i, q.j, q.k, q.w],
                "q": s.q, "v": v, "tau": tau,
            })
        }).collect::<Vec<_>>(),
    });
    let stem = urdf.file_stem().unwrap().to_string_lossy();
    let input = scratch.path(&format!("{stem}-{seed}.json"));
    let output = scratch.path(&format!("{stem}-{seed}-out.json"));
    std::fs::write(&input, job.to_string()).unwrap();
    let args = [input.to_str().unwrap(), output.to_str().unwrap()];
    run_python(DRIVER, &args, scratch.0.as_path());
    let theirs = serde_json::from_str(&std::fs::read_to_string(&output).unwrap()).unwrap();
    (states, theirs)
}

#[test]
#[cfg_attr(
    not(pbrsc_test_python),
    ignore = "needs Python with pin (Pinocchio): set PBRSC_TEST_PYTHON=1 (.ci/run installs tests/requirements.txt)"
)]
fn mass_matrix_bias_forces_and_accelerations_agree_with_pinocchio() {
    let scratch = Scratch::new("pinocchio");
    let mut failures = Vec::new();
    for (k, urdf) in robot_urdfs(&scratch).iter().enumerate() {
        let model = load_urdf(urdf).unwrap_or_else(|e| panic!("{e}"));
        let (states, theirs) = pinocchio(urdf, &model, &scratch, k as u64);
        let worst = compare(&model, &states, &theirs);
        let kinds = |kind| model.joints.iter().filter(|j| j.kind == kind).count();
        println!(
            "{}: {} bodies, {} revolute + {} prismatic joints; over {STATES} states the largest \
             relative errors are M {:.1e}, b {:.1e}, qdd {:.1e}",
            urdf.display(),
            model.bodies.len(),
            kinds(JointKind::Revolute),
            kinds(JointKind::Prismatic),
            worst.mass,
            worst.bias,
            worst.accel
        );
        for warning in &model.warnings {
            println!("  warning: {warning}");
        }
        if worst.mass.max(worst.bias).max(worst.accel) > TOLERANCE {
            failures.push(urdf.display().to_string());
        }
    }
    assert!(failures.is_empty(), "beyond {TOLERANCE:e}: {failures:?}");
}
