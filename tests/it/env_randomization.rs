//! What a reset draws, through the env: the added base mass weighs on the
//! ground, is drawn reproducibly in its range, and is refused where it
//! cannot hold (the exact weight on a resting box is in env_physics); the
//! gait clock starts at 0 or at random without moving any other draw.

// Configs read best as edits of the study's defaults.
#![allow(clippy::field_reassign_with_default)]

use pbrsc_env::{EnvConfig, LeggedEnv};
use pbrsc_sim::Engine;

/// The ground's total vertical force on robot `e`, averaged over the last
/// `steps` of `total` zero-action control steps.
fn mean_ground_force(env: &mut LeggedEnv, total: usize, steps: usize) -> Vec<f32> {
    let force = env.schema().lookup("force").unwrap();
    let n_bodies = env.schema().width(force) / 3;
    let zeros = vec![0.0; env.n_envs() * env.action_dim()];
    let mut sums = vec![0.0; env.n_envs()];
    for step in 0..total {
        env.step(&zeros);
        if step + steps >= total {
            for (e, sum) in sums.iter_mut().enumerate() {
                *sum += (0..n_bodies)
                    .map(|b| env.signals().get(force, 3 * b + 2, e))
                    .sum::<f32>();
            }
        }
    }
    sums.iter().map(|s| s / steps as f32).collect()
}

#[test]
fn added_base_mass_weighs_on_the_ground_and_is_drawn_in_its_range() {
    let mut config = EnvConfig::default();
    config.observations.noise = false;
    config.pushes.enabled = false;
    config.threads = 1;
    // The humanoid is not at rest 0.3 s after a reset, so the exact weight
    // is checked on a resting box (env_physics); here the heavier press harder.
    let plain = mean_ground_force(&mut LeggedEnv::new(&config, 2, 1).unwrap(), 30, 10);
    config.randomization.added_mass = Some([10.0, 10.0]);
    let heavier = mean_ground_force(&mut LeggedEnv::new(&config, 2, 1).unwrap(), 30, 10);
    for (p, h) in plain.iter().zip(&heavier) {
        assert!(h - p > 0.5 * 98.1, "10 kg added {} N", h - p);
    }
    // A range: each reset draws anew, reproducibly.
    config.randomization.added_mass = Some([-1.0, 3.0]);
    let a = mean_ground_force(&mut LeggedEnv::new(&config, 8, 4).unwrap(), 30, 10);
    let b = mean_ground_force(&mut LeggedEnv::new(&config, 8, 4).unwrap(), 30, 10);
    assert_eq!(a, b, "the same seed draws the same masses");
    let spread =
        a.iter().cloned().fold(f32::MIN, f32::max) - a.iter().cloned().fold(f32::MAX, f32::min);
    assert!(
        spread > 9.81,
        "eight draws in [-1, 3] kg differ by {spread} N"
    );
    // Refused where it cannot hold: on rapier, and below a massless base.
    config.sim.engine = Engine::RapierMultibody;
    let err = LeggedEnv::new(&config, 1, 1).err().unwrap().to_string();
    assert!(
        err.contains("randomization.added_mass") && err.contains("articulated"),
        "{err}"
    );
    config.sim.engine = Engine::Articulated;
    config.randomization.added_mass = Some([-1000.0, 0.0]);
    let err = LeggedEnv::new(&config, 1, 1).err().unwrap().to_string();
    assert!(
        err.contains("randomization.added_mass") && err.contains("positive mass"),
        "{err}"
    );
    config.randomization.added_mass = Some([2.0, 1.0]);
    let err = LeggedEnv::new(&config, 1, 1).err().unwrap().to_string();
    assert!(err.contains("randomization.added_mass"), "{err}");
}

#[test]
fn a_clock_started_at_zero_reads_zero_after_every_reset_and_runs_at_its_period() {
    let mut config = EnvConfig::default();
    config.threads = 1;
    config.reset.random_phase = false;
    config.observations.phase_frequency = 1.25;
    let mut env = LeggedEnv::new(&config, 8, 3).unwrap();
    let phase = env.schema().lookup("phase").unwrap();
    for e in 0..8 {
        assert_eq!(env.signals().get(phase, 0, e), 0.0);
    }
    let zeros = vec![0.0; env.n_envs() * env.action_dim()];
    env.step(&zeros);
    let dt = config.sim.dt as f32 * config.control.decimation as f32;
    for e in 0..8 {
        let got = env.signals().get(phase, 0, e);
        assert!(
            (got - 1.25 * dt).abs() < 1e-6,
            "env {e}: phase {got} after one step"
        );
    }
    // Started at random, the eight draws differ, and nothing else does.
    config.reset.random_phase = true;
    let random = LeggedEnv::new(&config, 8, 3).unwrap();
    let draws: Vec<f32> = (0..8).map(|e| random.signals().get(phase, 0, e)).collect();
    assert!(draws.iter().any(|&p| p > 0.05), "{draws:?}");
    let base = |env: &LeggedEnv| {
        (0..8)
            .map(|e| env.base_state(e).position.z)
            .collect::<Vec<_>>()
    };
    let zero = LeggedEnv::new(
        &EnvConfig {
            reset: pbrsc_env::legged::ResetConfig {
                random_phase: false,
                ..config.reset.clone()
            },
            ..config.clone()
        },
        8,
        3,
    )
    .unwrap();
    assert_eq!(
        base(&random),
        base(&zero),
        "the phase draw moves no other draw"
    );
}
