//! The robots the repository ships (robots/go2, robots/g1): each loads, its
//! signal table lists its 12 joints with their labels, its example reward
//! checks clean, and with zero actions it settles on its feet, every joint
//! stable: the Go2 stands for 2 s without a failure, the G1 (which at its
//! gains needs a policy to balance) for 0.5 s. (Their dynamics
//! against Pinocchio: tests/it/dynamics_pinocchio.rs, which reads every
//! URDF under `robots/`.)

// Configs read best as edits of the robot file's.
#![allow(clippy::field_reassign_with_default)]

use std::path::Path;

use pbrsc_env::LeggedEnv;
use pbrsc_env::robot_file::load_file;

use crate::support::binary::pbrsc_ok;

const GO2_JOINTS: &str = "Joints, in order: FL.hip, FL.thigh, FL.calf, FR.hip, FR.thigh, \
     FR.calf, RL.hip, RL.thigh, RL.calf, RR.hip, RR.thigh, RR.calf.";
const G1_JOINTS: &str = "Joints, in order: L.hip_pitch, L.hip_roll, L.hip_yaw, L.knee, \
     L.ankle_pitch, L.ankle_roll, R.hip_pitch, R.hip_roll, R.hip_yaw, R.knee, R.ankle_pitch, \
     R.ankle_roll.";

#[test]
fn the_shipped_robots_list_their_twelve_joints_with_labels() {
    for (robot, joints) in [
        ("robots/go2/robot.toml", GO2_JOINTS),
        ("robots/g1/robot.toml", G1_JOINTS),
    ] {
        let table = pbrsc_ok(&["signals", robot]);
        assert!(table.contains(joints), "{robot}:\n{table}");
        assert!(
            table.contains("| `q` |  | per joint (12) | rad |"),
            "{robot}:\n{table}"
        );
    }
    let go2 = pbrsc_ok(&["signals", "robots/go2/robot.toml"]);
    assert!(
        go2.contains("Bodies, in order: base, FL.hip, FL.thigh, FL.calf,"),
        "{go2}"
    );
    // The G1's waist and arms are welded to the pelvis: one body.
    let g1 = pbrsc_ok(&["signals", "robots/g1/robot.toml"]);
    assert!(
        g1.contains("Bodies, in order: pelvis, L.hip_pitch,"),
        "{g1}"
    );
    assert!(!g1.contains("torso_link"), "{g1}");
}

#[test]
fn the_shipped_examples_check_clean() {
    for (spec, terms) in [
        ("examples/go2_walk.reward", "ok, 10 terms"),
        ("examples/g1_walk.reward", "ok, 16 terms"),
    ] {
        let out = pbrsc_ok(&["check", spec]);
        assert!(out.contains(terms), "{spec}: {out}");
        assert!(!out.contains("warning"), "{spec}: {out}");
    }
}

/// The robot file at `path` with noise, pushes and reset randomisation off.
fn quiet(path: &str) -> pbrsc_env::EnvConfig {
    let mut config = load_file(Path::new(path)).expect("the robot file loads");
    config.observations.noise = false;
    config.pushes.enabled = false;
    config.randomization.friction = None;
    config.randomization.added_mass = None;
    let reset = &mut config.reset;
    reset.randomize_initial_episode_length = false;
    reset.joint_scale = [1.0, 1.0];
    reset.max_rpy = 0.0;
    reset.max_lin_vel = 0.0;
    reset.max_ang_vel = 0.0;
    reset.max_joint_vel = 0.0;
    config.threads = 1;
    config
}

/// Zero actions (the default pose as PD targets) for 2 s from the reset.
/// Always: the base never rises above its reset height (the signature of
/// unstable joints, which throw the robot up) and no joint leaves its range
/// by more than 0.05 rad. For the first `up_s` seconds: no failure, and the
/// base is within `settle` m below its reset height at the end of them and
/// moved less than 2 cm in their last half, level within 11 degrees.
fn stands(path: &str, up_s: f32, settle: f32) {
    let config = quiet(path);
    let mut env = LeggedEnv::new(&config, 4, 7).unwrap();
    env.reset_all();
    let dt = env.control_dt();
    let steps = (2.0 / dt).round() as usize;
    let up = (up_s / dt).round() as usize;
    let zeros = vec![0.0; env.n_envs() * env.action_dim()];
    let height = config.reset.height as f32;
    let id = |name: &str| env.schema().lookup(name).unwrap();
    let (done, q, q_lo, q_hi) = (id("done"), id("q"), id("q_lo"), id("q_hi"));
    let mut halfway = vec![0.0; env.n_envs()];
    for step in 0..steps {
        env.step(&zeros);
        let signals = env.signals();
        for (e, halfway) in halfway.iter_mut().enumerate() {
            let base = env.base_state(e);
            let z = base.position.z;
            assert!(z.is_finite() && z < height + 0.02, "{path}: z {z}");
            for j in 0..env.action_dim() {
                let (x, lo, hi) = (
                    signals.get(q, j, e),
                    signals.get(q_lo, j, e),
                    signals.get(q_hi, j, e),
                );
                assert!(
                    x > lo - 0.05 && x < hi + 0.05,
                    "{path}: env {e} joint {j} at {x} outside [{lo}, {hi}] at step {step}"
                );
            }
            if step >= up {
                continue;
            }
            assert_eq!(
                signals.get(done, 0, e),
                0.0,
                "{path}: env {e} ended at step {step}, z {z}"
            );
            if step + 1 == up / 2 {
                *halfway = z;
            }
            if step + 1 == up {
                assert!(
                    z > height - settle,
                    "{path}: env {e} sank to {z} m (reset {height} m)"
                );
                assert!(
                    (z - *halfway).abs() < 0.02,
                    "{path}: env {e} still moving: {halfway} -> {z} m"
                );
                let up = base.rotation.inverse() * rapier3d::prelude::Vector::new(0.0, 0.0, 1.0);
                assert!(up.z > 0.98, "{path}: env {e} tilted, up {up:?}");
            }
        }
    }
}

#[test]
fn the_go2_stands_at_its_default_pose() {
    // legged_gym's A1/Go2 reset height (0.42 m) is above the standing
    // height: the robot drops onto its feet and its legs give under its
    // 16 kg at kp 25.
    stands("robots/go2/robot.toml", 2.0, 0.21);
}

#[test]
fn the_g1_lands_on_its_feet_and_its_joints_stay_stable() {
    // At unitree_rl_gym's gains the G1 cannot balance without a policy
    // (two ankles at kp 40 are far softer than its weight times its
    // height): it stands for a while, then topples as one rigid body. What
    // is asserted over 2 s is that nothing in it is unstable.
    stands("robots/g1/robot.toml", 0.5, 0.05);
}
