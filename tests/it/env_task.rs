//! The humanoid task: resets, terminations, observations, signals, batching,
//! determinism across threads, exact resumes, and its config file. What
//! depends on the joint model runs with both.

// Configs read best as edits of the study's defaults.
#![allow(clippy::field_reassign_with_default)]

use pbrsc_env::legged::PerJoint;
use pbrsc_env::{EnvConfig, EnvError, LeggedEnv};
use pbrsc_schema::SignalId;
use pbrsc_sim::{BaseState, Engine, RobotState};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::{Rotation, Vector};

/// No noise, no pushes, no reset randomization: states are exactly as built.
fn quiet() -> EnvConfig {
    let mut config = EnvConfig::default();
    config.observations.noise = false;
    config.pushes.enabled = false;
    config.reset.randomize_initial_episode_length = false;
    config.reset.max_rpy = 0.0;
    config.reset.max_lin_vel = 0.0;
    config.reset.max_ang_vel = 0.0;
    config.reset.max_joint_vel = 0.0;
    config.sim.robots_per_world = 4;
    config.threads = 1;
    config
}

const ENGINES: [Engine; 3] = [
    Engine::Articulated,
    Engine::RapierMultibody,
    Engine::RapierImpulse,
];

/// The study's defaults on `engine`.
fn defaults_with(engine: Engine) -> EnvConfig {
    let mut config = EnvConfig::default();
    config.sim.engine = engine;
    config
}

fn signal(env: &LeggedEnv, name: &str) -> SignalId {
    env.schema().lookup(name).unwrap()
}

fn value(env: &LeggedEnv, name: &str, component: usize, e: usize) -> f32 {
    env.signals().get(signal(env, name), component, e)
}

#[test]
fn reset_states_stay_inside_their_ranges() {
    let config = EnvConfig::default();
    let env = LeggedEnv::new(&config, 64, 3).unwrap();
    let r = &config.reset;
    let ranges = [
        [-0.1, 0.1],
        [-0.2, 0.2],
        [-0.2, 0.2],
        [0.6, 0.7],
        [-0.3, 0.3],
    ];
    for e in 0..64 {
        let base = env.base_state(e);
        assert!((base.position.z - 0.72).abs() < 1e-6);
        let (roll, pitch, yaw) = euler_xyz(base.rotation);
        for angle in [roll, pitch, yaw] {
            assert!(
                angle.abs() <= r.max_rpy as f32 + 1e-5,
                "env {e}: angle {angle}"
            );
        }
        for k in 0..3 {
            assert!(base.linvel[k].abs() <= 0.5 + 1e-5 && base.angvel[k].abs() <= 0.5 + 1e-5);
        }
        for j in 0..10 {
            let q = value(&env, "q", j, e);
            let [lo, hi] = ranges[j % 5];
            assert!(
                (lo - 1e-5..=hi + 1e-5).contains(&q),
                "env {e} joint {j}: {q}"
            );
            assert!(value(&env, "qd", j, e).abs() <= 0.1 + 1e-5);
            assert_eq!(value(&env, "a", j, e), 0.0);
            assert_eq!(value(&env, "tau", j, e), 0.0);
        }
        let phase = value(&env, "phase", 0, e);
        assert!((0.0..1.0).contains(&phase));
        let [vx, vy, yaw_rate] = [0, 1, 2].map(|k| value(&env, "cmd", k, e));
        assert!((0.0..=4.5).contains(&vx) && vy.abs() <= 0.75 && yaw_rate.abs() <= 2.0);
        assert!(
            vx.hypot(vy) == 0.0 || vx.hypot(vy) >= 0.5,
            "small commands are zeroed"
        );
        assert!(yaw_rate == 0.0 || yaw_rate.abs() >= 0.5);
        assert_eq!(value(&env, "done", 0, e), 0.0);
    }
}

/// Roll, pitch, yaw with R = Rz(yaw) Ry(pitch) Rx(roll).
fn euler_xyz(rotation: Rotation) -> (f32, f32, f32) {
    let (yaw, pitch, roll) = rotation.to_euler(rapier3d::glamx::EulerRot::ZYX);
    (roll, pitch, yaw)
}

/// Puts env 0 in a state, then steps `steps` times (0: reads the state back)
/// and says whether it failed.
fn failed_in(config: &EnvConfig, base: BaseState, steps: usize) -> bool {
    failed_env(config, base, steps).0
}

fn failed_env(config: &EnvConfig, base: BaseState, steps: usize) -> (bool, LeggedEnv) {
    let mut env = LeggedEnv::new(config, 1, 0).unwrap();
    let (world, slot) = env.world_mut(0);
    let q = vec![0.0, 0.0, -0.2, 0.25, 0.0, 0.0, 0.0, -0.2, 0.25, 0.0];
    world.set_state(
        slot,
        &RobotState {
            base,
            q,
            qd: vec![0.0; 10],
        },
    );
    if steps == 0 {
        env.reread(0);
    }
    for _ in 0..steps {
        env.step(&[0.0; 10]);
    }
    (value(&env, "failed", 0, 0) == 1.0, env)
}

fn upright(z: f32) -> BaseState {
    BaseState {
        position: Vector::new(0.0, 0.0, z),
        rotation: Rotation::IDENTITY,
        linvel: Vector::ZERO,
        angvel: Vector::ZERO,
    }
}

#[test]
fn each_termination_condition_triggers_on_a_state_made_to_trigger_it() {
    let config = quiet();
    assert!(
        !failed_in(&config, upright(0.72), 0),
        "a fresh upright robot is fine"
    );
    let fast = BaseState {
        linvel: Vector::new(10.5, 0.0, 0.0),
        ..upright(0.72)
    };
    assert!(failed_in(&config, fast, 0), "base speed above 10 m/s");
    let spinning = BaseState {
        angvel: Vector::new(0.0, 0.0, 5.5),
        ..upright(0.72)
    };
    assert!(
        failed_in(&config, spinning, 0),
        "base angular speed above 5 rad/s"
    );
    let rolled = BaseState {
        rotation: Rotation::from_rotation_x(0.8),
        ..upright(0.72)
    };
    assert!(failed_in(&config, rolled, 0), "|g_y| = sin(0.8) > 0.7");
    let pitched = BaseState {
        rotation: Rotation::from_rotation_y(-0.8),
        ..upright(0.72)
    };
    assert!(failed_in(&config, pitched, 0), "|g_x| = sin(0.8) > 0.7");
    let slightly = BaseState {
        rotation: Rotation::from_rotation_y(0.7),
        ..upright(0.72)
    };
    assert!(
        !failed_in(&config, slightly, 0),
        "|g_x| = sin(0.7) < 0.7 is fine"
    );
    assert!(failed_in(&config, upright(0.25), 0), "base below 0.3 m");

    // Contacts: with every other condition off, a robot lying on its back fails
    // through its body's contacts, and one landing on its feet does not.
    let mut contact_only = quiet();
    contact_only.terminations.max_tilt = 1.0;
    contact_only.terminations.min_height = -10.0;
    let lying = BaseState {
        rotation: Rotation::from_rotation_y(-1.4),
        ..upright(0.03)
    };
    assert!(failed_in(&contact_only, lying, 1), "body contact");
    let (failed, landed) = failed_env(&contact_only, upright(0.70), 10);
    assert!(!failed, "feet are not termination bodies");
    let feet = value(&landed, "contact", 0, 0) + value(&landed, "contact", 1, 0);
    assert!(feet >= 1.0, "the robot landed on its feet");
    contact_only.terminations.contact_links.clear();
    assert!(
        !failed_in(&contact_only, lying, 1),
        "without contact links, lying is no failure"
    );
}

#[test]
fn time_outs_end_episodes_apart_from_failures() {
    let mut config = quiet();
    config.reset.episode_s = 0.05;
    let mut env = LeggedEnv::new(&config, 2, 0).unwrap();
    for step in 1..=5 {
        env.step(&[0.0; 20]);
        let timeout = value(&env, "timeout", 0, 0);
        assert_eq!(timeout, f32::from(step == 5), "step {step}");
        assert_eq!(value(&env, "failed", 0, 0), 0.0);
        assert_eq!(value(&env, "done", 0, 0), timeout);
    }
    assert_eq!(env.reset_done(), &[0, 1]);
    assert_eq!(value(&env, "timeout", 0, 0), 0.0);
    assert_eq!(value(&env, "done", 0, 1), 0.0);
}

#[test]
fn observations_have_the_documented_layout() {
    let mut env = LeggedEnv::new(&quiet(), 3, 5).unwrap();
    env.step(&[0.3; 30]);
    assert_eq!((env.obs_dim(), env.action_dim()), (38, 10));
    let obs = env.observations().to_vec();
    for e in 0..3 {
        let row = &obs[e * 38..(e + 1) * 38];
        let v = |name: &str, k: usize| value(&env, name, k, e);
        assert!((row[0] - v("z", 0) / 0.6565).abs() < 1e-5);
        for k in 0..3 {
            assert_eq!(row[1 + k], v("v", k));
            assert_eq!(row[4 + k], v("omega", k));
            assert_eq!(row[7 + k], v("g", k));
            assert_eq!(row[10 + k], v("cmd", k));
        }
        let p = std::f32::consts::TAU * v("phase", 0);
        let square = p.sin() / (2.0 * (p.sin().powi(2) + 0.04).sqrt()) + 0.5;
        assert!((row[13] - square).abs() < 1e-5);
        assert!((row[14] - p.sin()).abs() < 1e-5 && (row[15] - p.cos()).abs() < 1e-5);
        for j in 0..10 {
            assert_eq!(row[16 + j], v("q", j));
            assert_eq!(row[26 + j], v("qd", j));
        }
        assert_eq!([row[36], row[37]], [v("contact", 0), v("contact", 1)]);
    }
}

#[test]
fn observation_noise_stays_in_its_documented_ranges() {
    let mut noisy = quiet();
    noisy.observations.noise = true;
    let mut env = LeggedEnv::new(&noisy, 8, 9).unwrap();
    let half_widths: Vec<f32> = [
        (0.05, 1),
        (0.1, 3),
        (0.05, 3),
        (0.05, 3),
        (0.0, 6),
        (0.005, 10),
        (0.01, 10),
        (0.1, 2),
    ]
    .iter()
    .flat_map(|&(w, n)| std::iter::repeat_n(w, n))
    .collect();
    assert_eq!(half_widths.len(), 38);
    let mut widest = [0.0f32; 38];
    for _ in 0..20 {
        env.step(&[0.0; 80]);
        let obs = env.observations().to_vec();
        for e in 0..8 {
            let exact = exact_row(&env, e);
            for k in 0..38 {
                let noise = obs[e * 38 + k] - exact[k];
                assert!(
                    noise.abs() <= half_widths[k] * 1.0001 + 1e-6,
                    "obs {k}: noise {noise}"
                );
                widest[k] = widest[k].max(noise.abs());
            }
        }
        env.reset_done();
    }
    for k in 0..38 {
        // 160 uniform draws reach well beyond half of each range.
        assert!(
            widest[k] >= 0.5 * half_widths[k],
            "obs {k}: widest noise {}",
            widest[k]
        );
    }
}

/// The noise-free observation of env `e`, rebuilt from its signals.
fn exact_row(env: &LeggedEnv, e: usize) -> Vec<f32> {
    let v = |name: &str, k: usize| value(env, name, k, e);
    let p = std::f32::consts::TAU * v("phase", 0);
    let mut row = vec![v("z", 0) / 0.6565];
    for name in ["v", "omega", "g", "cmd"] {
        row.extend((0..3).map(|k| v(name, k)));
    }
    row.push(p.sin() / (2.0 * (p.sin().powi(2) + 0.04).sqrt()) + 0.5);
    row.extend([p.sin(), p.cos()]);
    row.extend((0..10).map(|j| v("q", j)));
    row.extend((0..10).map(|j| v("qd", j)));
    row.extend([v("contact", 0), v("contact", 1)]);
    row
}

#[test]
fn signals_match_an_independent_reading_of_the_physics_state() {
    for joints in ENGINES {
        signals_match(joints);
    }
}

fn signals_match(joints: Engine) {
    let mut env = LeggedEnv::new(&defaults_with(joints), 6, 21).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for _ in 0..15 {
        let actions: Vec<f32> = (0..60).map(|_| rng.random_range(-12.0..12.0)).collect();
        env.step(&actions);
        let model = env.model().clone();
        for e in 0..6 {
            let base = env.base_state(e);
            let inverse = base.rotation.inverse();
            let (world, slot) = env.world_mut(e);
            let (mut q, mut qd) = (vec![0.0; 10], vec![0.0; 10]);
            world.joint_state(slot, &mut q, &mut qd);
            let mut forces = vec![Vector::ZERO; model.bodies.len()];
            world.contact_forces(slot, &mut forces);
            let near = |name: &str, k: usize, expected: f32| {
                let got = value(&env, name, k, e);
                assert!(
                    (got - expected).abs() < 1e-5,
                    "{joints:?} {name}[{k}] env {e}: {got} vs {expected}"
                );
            };
            near("z", 0, base.position.z);
            for k in 0..3 {
                near("v", k, (inverse * base.linvel)[k]);
                near("omega", k, (inverse * base.angvel)[k]);
                near("g", k, (inverse * Vector::new(0.0, 0.0, -1.0))[k]);
            }
            let feet = [
                model.body_of_link("left_foot").unwrap(),
                model.body_of_link("right_foot").unwrap(),
            ];
            for j in 0..10 {
                near("q", j, q[j]);
                near("qd", j, qd[j]);
                near("q_lo", j, model.joints[j].lower as f32);
                near("q_hi", j, model.joints[j].upper as f32);
                near("tau_max", j, model.joints[j].effort as f32);
                near("a", j, actions[e * 10 + j].clamp(-10.0, 10.0));
                let tau = value(&env, "tau", j, e);
                assert!(
                    tau.abs() <= model.joints[j].effort as f32 + 1e-4,
                    "τ within the effort limit"
                );
            }
            for (side, &body) in feet.iter().enumerate() {
                near("contact", side, f32::from(forces[body].z.abs() > 1.0));
            }
            near("dt", 0, 0.01);
            let (failed, timeout) = (value(&env, "failed", 0, e), value(&env, "timeout", 0, e));
            near("done", 0, f32::from(failed == 1.0 || timeout == 1.0));
            assert!(
                !(failed == 1.0 && timeout == 1.0),
                "failures and time-outs are apart"
            );
            check_new_signals(&mut env, e, &base, &forces, &model);
        }
        env.reset_done();
    }
}

/// The per-body, world- and yaw-frame signals against a reading of the
/// world: forces by body name, velocities turned by the heading, the feet's
/// centres of mass from the body poses, the model's velocity limits.
fn check_new_signals(
    env: &mut LeggedEnv,
    e: usize,
    base: &BaseState,
    forces: &[Vector],
    model: &pbrsc_sim::urdf::RobotModel,
) {
    let mut poses = Vec::new();
    let (world, slot) = env.world_mut(e);
    world.body_poses(slot, &mut poses);
    let env = &*env;
    let near = |name: &str, k: usize, expected: f32, tolerance: f32| {
        let got = value(env, name, k, e);
        assert!(
            (got - expected).abs() <= tolerance * (1.0 + expected.abs()),
            "{name}[{k}] env {e}: {got} vs {expected}"
        );
    };
    let schema = pbrsc_schema::humanoid();
    for (row, body) in schema.bodies.iter().enumerate() {
        let b = model.body_of_link(body.full).unwrap();
        for (k, &component) in forces[b].to_array().iter().enumerate() {
            near("force", row * 3 + k, component, 1e-5);
        }
    }
    let forward = base.rotation * Vector::X;
    let heading = forward.y.atan2(forward.x);
    near("heading", 0, heading, 1e-5);
    let unyaw = Rotation::from_rotation_z(-heading);
    for k in 0..3 {
        near("v_world", k, base.linvel[k], 1e-5);
        near("omega_world", k, base.angvel[k], 1e-5);
        near("v_yaw", k, (unyaw * base.linvel)[k], 1e-5);
        near("omega_yaw", k, (unyaw * base.angvel)[k], 1e-5);
    }
    // The yaw frame keeps the vertical: the z components agree.
    near("v_yaw", 2, value(env, "v_world", 2, e), 1e-6);
    for (side, link) in ["left_foot", "right_foot"].iter().enumerate() {
        let b = model.body_of_link(link).unwrap();
        let com = model.bodies[b].com;
        let centre = poses[b] * Vector::new(com.x as f32, com.y as f32, com.z as f32);
        for k in 0..3 {
            near("foot_pos", side * 3 + k, centre[k], 1e-5);
            assert!(value(env, "foot_vel", side * 3 + k, e).is_finite());
        }
    }
    for j in 0..10 {
        near("qd_max", j, model.joints[j].velocity as f32, 0.0);
    }
    // The default pose: hip pitch -0.2, knee 0.25, others 0 (the study's).
    near("q_default", 2, -0.2, 1e-6);
    near("q_default", 3, 0.25, 1e-6);
    near("q_default", 0, 0.0, 0.0);
}

#[test]
fn the_applied_torque_is_the_clipped_pd_law_of_the_last_substep() {
    for joints in ENGINES {
        torque_law(joints);
    }
}

fn torque_law(joints: Engine) {
    let mut config = quiet();
    config.sim.engine = joints;
    config.control.decimation = 1;
    let mut env = LeggedEnv::new(&config, 1, 0).unwrap();
    let q0: Vec<f32> = (0..10).map(|j| value(&env, "q", j, 0)).collect();
    let qd0: Vec<f32> = (0..10).map(|j| value(&env, "qd", j, 0)).collect();
    let actions = [0.5, -0.5, 3.0, -9.0, 0.2, 0.0, 0.1, -3.0, 9.0, -0.2];
    env.step(&actions);
    let defaults = [0.0, 0.0, -0.2, 0.25, 0.0, 0.0, 0.0, -0.2, 0.25, 0.0];
    let efforts = [34.0, 34.0, 72.0, 144.0, 68.0, 34.0, 34.0, 72.0, 144.0, 68.0];
    for j in 0..10 {
        let raw = 30.0 * (actions[j] + defaults[j] - q0[j]) - 5.0 * qd0[j];
        let expected = raw.clamp(-efforts[j], efforts[j]);
        let tau = value(&env, "tau", j, 0);
        assert!(
            (tau - expected).abs() < 1e-3,
            "{joints:?} joint {j}: {tau} vs {expected}"
        );
    }
}

#[test]
fn no_nan_over_twenty_thousand_random_control_steps_with_resets() {
    // 400 envs x 50 steps: extreme random actions, resets, pushes, noise,
    // on the default engine at the study's physics.
    no_nan(EnvConfig::default());
}

#[test]
fn no_nan_on_the_rapier_engines() {
    // Impulse joints at 1 kHz; the slower multibody at 500 Hz, to keep the test short.
    no_nan(defaults_with(Engine::RapierImpulse));
    let mut config = defaults_with(Engine::RapierMultibody);
    config.sim.dt = 0.002;
    config.control.decimation = 5;
    no_nan(config);
}

/// 400 envs x 50 control steps of extreme random actions under `config`.
fn no_nan(mut config: EnvConfig) {
    config.sim.robots_per_world = 100;
    config.pushes.interval_s = 0.1;
    let mut env = LeggedEnv::new(&config, 400, 17).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut resets = 0;
    for _ in 0..50 {
        let actions: Vec<f32> = (0..4000).map(|_| rng.random_range(-15.0..15.0)).collect();
        env.step(&actions);
        assert!(
            env.signals().as_slice().iter().all(|v| v.is_finite()),
            "signals after step"
        );
        resets += env.reset_done().len();
        assert!(
            env.observations()
                .iter()
                .all(|v| v.is_finite() && v.abs() <= 100.0)
        );
        assert!(
            env.signals().as_slice().iter().all(|v| v.is_finite()),
            "signals after reset"
        );
    }
    assert!(resets > 0, "random actions make robots fall");
}

/// A fingerprint of a run: every signal and observation after each step.
fn run(joints: Engine, threads: usize, steps: usize, per_world: usize) -> Vec<f32> {
    let mut config = defaults_with(joints);
    config.threads = threads;
    config.sim.robots_per_world = per_world;
    config.pushes.interval_s = 0.05;
    let mut env = LeggedEnv::new(&config, 12, 99).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let mut trace = Vec::new();
    for _ in 0..steps {
        let actions: Vec<f32> = (0..120).map(|_| rng.random_range(-2.0..2.0)).collect();
        env.step(&actions);
        trace.extend_from_slice(env.signals().as_slice());
        env.reset_done();
        trace.extend_from_slice(env.observations());
    }
    trace
}

/// One thread, as many as the pool the env is built in (that pool's threads
/// step it), and more (a pool of the env's own).
#[test]
fn the_same_seed_gives_identical_trajectories_on_any_threads() {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    for joints in ENGINES {
        let one = run(joints, 1, 30, 3);
        let shared = pool.install(|| run(joints, 2, 30, 3));
        assert!(one == shared, "{joints:?}: 1 and 2 (shared) threads differ");
        let own = pool.install(|| run(joints, 3, 30, 3));
        assert!(one == own, "{joints:?}: 1 and 3 (own pool) threads differ");
    }
}

#[test]
fn a_resumed_run_equals_a_straight_one() {
    for joints in ENGINES {
        resumed_equals_straight(joints);
    }
}

fn resumed_equals_straight(joints: Engine) {
    let mut config = defaults_with(joints);
    config.sim.robots_per_world = 3;
    config.pushes.interval_s = 0.05;
    let make = || LeggedEnv::new(&config, 6, 5).unwrap();
    let actions = |step: usize| -> Vec<f32> {
        let mut rng = ChaCha8Rng::seed_from_u64(step as u64);
        (0..60).map(|_| rng.random_range(-3.0..3.0)).collect()
    };
    let mut straight = make();
    let mut saved = None;
    for step in 0..40 {
        if step == 20 {
            saved = Some(straight.save_state().unwrap());
        }
        straight.step(&actions(step));
        straight.reset_done();
    }
    let mut resumed = make();
    resumed.load_state(&saved.unwrap()).unwrap();
    for step in 20..40 {
        resumed.step(&actions(step));
        resumed.reset_done();
    }
    assert_eq!(
        resumed.signals().as_slice(),
        straight.signals().as_slice(),
        "{joints:?}"
    );
    assert_eq!(
        resumed.observations(),
        straight.observations(),
        "{joints:?}"
    );
    // A state from a differently built env is refused, and the env is unchanged.
    let mut other = LeggedEnv::new(&config, 3, 5).unwrap();
    let before = other.observations().to_vec();
    assert!(matches!(
        other.load_state(&straight.save_state().unwrap()),
        Err(EnvError::State(_))
    ));
    assert!(matches!(
        other.load_state(b"garbage"),
        Err(EnvError::State(_))
    ));
    assert_eq!(other.observations(), before);
}

#[test]
fn fixed_commands_and_switches_for_play() {
    let mut env = LeggedEnv::new(&EnvConfig::default(), 2, 1).unwrap();
    env.set_fixed_command(Some([1.5, 0.0, -0.5]));
    env.set_observation_noise(false);
    env.set_pushes(false);
    for _ in 0..3 {
        env.step(&[0.0; 20]);
        env.reset_done();
        for e in 0..2 {
            assert_eq!(
                [0, 1, 2].map(|k| value(&env, "cmd", k, e)),
                [1.5, 0.0, -0.5]
            );
        }
    }
    assert_eq!(env.body_poses(0).len(), env.model().bodies.len());
    let shapes: usize = env.model().bodies.iter().map(|b| b.shapes.len()).sum();
    assert_eq!(shapes, 13, "torso, 4 leg cylinders, 2 feet, 6 arm shapes");
}

#[test]
fn config_files_reject_unknown_keys_and_out_of_range_values() {
    let ok = EnvConfig::from_toml_str(
        "[control]\nkp = 40.0\n[sim]\nsolver_iterations = 2\nengine = \"rapier-impulse\"\n",
    )
    .unwrap();
    assert_eq!(
        (ok.control.kp, ok.sim.solver_iterations, ok.control.kd),
        (PerJoint::All(40.0), 2, PerJoint::All(5.0))
    );
    assert_eq!(ok.sim.engine, Engine::RapierImpulse);
    let cases = [
        ("[control]\nkpp = 3.0\n", "kpp"),
        ("[sim]\ndt = -0.001\n", "sim.dt"),
        ("[commands]\nvx = [2.0, 1.0]\n", "commands.vx"),
        (
            "[reset.joint_positions]\nkneee = [0.1, 0.2]\n",
            "reset.joint_positions.kneee",
        ),
        (
            "[terminations]\ncontact_links = [\"tail\"]\n",
            "terminations.contact_links",
        ),
        ("threads = 1000\n", "threads"),
        ("[sim]\nsolver_iterations = 0\n", "sim.solver_iterations"),
        ("[sim]\nengine = \"maximal\"\n", "`maximal`"),
        // The old key names the new one.
        ("[sim]\njoints = \"impulse\"\n", "sim.engine"),
    ];
    let missing = EnvConfig::load(std::path::Path::new("tests/data/no_such_env.toml"));
    assert!(
        missing
            .expect_err("missing file")
            .to_string()
            .contains("no_such_env.toml")
    );
    for (text, key) in cases {
        let err = EnvConfig::from_toml_str(text)
            .and_then(|config| LeggedEnv::new(&config, 1, 0).map(|_| config))
            .expect_err(text);
        let message = err.to_string();
        assert!(message.contains(key), "`{message}` does not name `{key}`");
    }
}

/// Roll, pitch and yaw of large reset orientations rebuild the base's rotation as z-y-x.
#[test]
fn roll_pitch_yaw_are_intrinsic_z_y_x() {
    let mut config = quiet();
    config.reset.max_rpy = 1.2;
    let env = LeggedEnv::new(&config, 16, 7).unwrap();
    let mut largest = 0.0f32;
    for e in 0..16 {
        let base = env.base_state(e).rotation;
        let [r, p, y] = [0, 1, 2].map(|k| value(&env, "rpy", k, e));
        largest = largest.max(r.abs()).max(p.abs());
        let rebuilt = Rotation::from_rotation_z(y)
            * Rotation::from_rotation_y(p)
            * Rotation::from_rotation_x(r);
        let base_r = Rotation::from_xyzw(base.x, base.y, base.z, base.w);
        assert!(
            1.0 - rebuilt.dot(base_r).abs() < 1e-6,
            "env {e}: {r} {p} {y}"
        );
    }
    assert!(largest > 0.5, "the resets drew no large angle ({largest})");
}

/// The body kinematics signals against the env's own poses: each body's
/// origin and orientation, the base's quaternion and roll/pitch/yaw, the
/// yaw-frame offsets, the episode's step and time.
#[test]
fn body_kinematics_signals_are_the_bodies_poses_and_velocities() {
    let mut env = LeggedEnv::new(&quiet(), 3, 5).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let n_bodies = env.schema().bodies.len();
    for step in 1..=6 {
        let actions: Vec<f32> = (0..3 * env.action_dim())
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        env.step(&actions);
        for e in 0..3 {
            let poses = env.body_poses(e);
            let schema_bodies = env.robot().schema_bodies.clone();
            for (b, &m) in schema_bodies.iter().enumerate().take(n_bodies) {
                for k in 0..3 {
                    let want = poses[m].translation.to_array()[k];
                    assert!((value(&env, "body_pos", 3 * b + k, e) - want).abs() < 1e-6);
                }
                let q = poses[m].rotation;
                let got: Vec<f32> = (0..4)
                    .map(|k| value(&env, "body_quat", 4 * b + k, e))
                    .collect();
                assert!(
                    (got[0] - q.w).abs() < 1e-6 && (got[1] - q.x).abs() < 1e-6,
                    "{got:?}"
                );
            }
            // The base's own offset in the yaw frame is zero; its quaternion is the base's.
            for k in 0..3 {
                assert!(value(&env, "body_pos_yaw", k, e).abs() < 1e-6);
            }
            let base = env.base_state(e).rotation;
            let quat: Vec<f32> = (0..4).map(|k| value(&env, "quat", k, e)).collect();
            assert!((quat[0] - base.w).abs() < 1e-6 && (quat[3] - base.z).abs() < 1e-6);
            // Roll, pitch, yaw rebuild the rotation (z-y-x).
            let [r, p, y] = [0, 1, 2].map(|k| value(&env, "rpy", k, e));
            let rebuilt = Rotation::from_rotation_z(y)
                * Rotation::from_rotation_y(p)
                * Rotation::from_rotation_x(r);
            let base_r = Rotation::from_xyzw(base.x, base.y, base.z, base.w);
            // (acos near 1 is coarse in f32: compare the quaternions' dot product.)
            assert!(1.0 - rebuilt.dot(base_r).abs() < 1e-6, "{r} {p} {y}");
            // The heading is the yaw.
            assert!((value(&env, "heading", 0, e) - y).abs() < 1e-4);
            let steps = value(&env, "episode_step", 0, e);
            assert_eq!(steps, step as f32);
            let dt = value(&env, "dt", 0, e);
            assert!((value(&env, "episode_time", 0, e) - steps * dt).abs() < 1e-6);
        }
    }
}
