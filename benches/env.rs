//! Humanoid env throughput: control steps/s and physics robot-steps/s with
//! random actions, for 64, 256 and 1024 envs on 1 and 2 threads.
//!
//! Settings, all at the study's physics (1 kHz, decimation 10), measured in
//! this run:
//! - `multibody`: rapier's multibody at 1 solver iteration, 32 robots per
//!   world (`sim.engine = "rapier-multibody"`), the baseline of the ratios;
//! - `articulated`: pbrsc's own engine, the default;
//! - `impulse`: rapier's impulse joints (`sim.engine = "rapier-impulse"`).
//!
//! Ratios are against `multibody` at the same size and thread count. A last
//! table compares what the robot does under `reference` (rapier multibody,
//! 4 solver iterations) and each engine.
//! Run: `cargo bench --bench env` (`-- --quick` for a short run,
//! `-- --fidelity` for the behaviour table alone); `cargo test` runs the
//! binary without `--bench`, which only checks every setting (`check`).
//! `PBRSC_BENCH_ROBOT=path/robot.toml` measures that robot instead of the
//! humanoid; `-- --mjcf OUT.xml META.json [SOLREF]` writes it as MuJoCo's
//! MJCF and what a peer needs to drive it as pbrsc does (benches/peers).

// Configs read best as edits of the study's defaults.
#![allow(clippy::field_reassign_with_default)]

#[path = "support/timing.rs"]
mod timing;

use std::time::Duration;

use pbrsc_env::{EnvConfig, LeggedEnv};
use pbrsc_sim::Engine;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The robot measured: `PBRSC_BENCH_ROBOT`'s robot file, else the humanoid.
fn robot_config() -> EnvConfig {
    match std::env::var("PBRSC_BENCH_ROBOT") {
        Ok(path) => pbrsc_env::robot_file::load_file(std::path::Path::new(&path))
            .unwrap_or_else(|e| panic!("{}", pbrsc_run::errors::chain(&e))),
        Err(_) => EnvConfig::default(),
    }
}

fn config(setting: &str, threads: usize) -> EnvConfig {
    let mut config = robot_config();
    config.threads = threads;
    match setting {
        "articulated" => config.sim.engine = Engine::Articulated,
        "multibody" => config.sim.engine = Engine::RapierMultibody,
        "impulse" => config.sim.engine = Engine::RapierImpulse,
        // The accuracy reference: four solver substeps per physics step.
        "reference" => {
            config.sim.engine = Engine::RapierMultibody;
            config.sim.solver_iterations = 4;
        }
        other => panic!("unknown setting {other}"),
    }
    config
}

/// (control steps/s, physics robot-steps/s)
fn measure(setting: &str, n_envs: usize, threads: usize, min_sample: Duration) -> (f64, f64) {
    let config = config(setting, threads);
    let mut env = LeggedEnv::new(&config, n_envs, 7).expect("the bench config is valid");
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut actions = vec![0.0f32; n_envs * env.action_dim()];
    let per_step = timing::median_time(3, min_sample, || {
        for a in actions.iter_mut() {
            *a = rng.random_range(-1.0..1.0);
        }
        env.step(&actions);
        env.reset_done();
    });
    let control = n_envs as f64 / per_step.as_secs_f64();
    (control, control * config.control.decimation as f64)
}

/// `--steps SETTING ENVS THREADS STEPS`: run exactly that and print nothing
/// else, for profilers (`perf stat`, `perf record`).
fn fixed_run(args: &[String]) {
    // `cargo bench` appends `--bench` after the arguments.
    let [setting, n_envs, threads, steps, ..] = args else {
        panic!("--steps SETTING ENVS THREADS STEPS");
    };
    let (n_envs, threads, steps): (usize, usize, usize) = (
        n_envs.parse().unwrap(),
        threads.parse().unwrap(),
        steps.parse().unwrap(),
    );
    let config = config(setting, threads);
    let mut env = LeggedEnv::new(&config, n_envs, 7).expect("the bench config is valid");
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut actions = vec![0.0f32; n_envs * env.action_dim()];
    let start = std::time::Instant::now();
    for _ in 0..steps {
        for a in actions.iter_mut() {
            *a = rng.random_range(-1.0..1.0);
        }
        env.step(&actions);
        env.reset_done();
    }
    let robot_steps = (n_envs * steps * config.control.decimation) as f64;
    println!(
        "{setting} {n_envs} envs {threads} threads: {:.0} physics robot-steps/s (wall)",
        robot_steps / start.elapsed().as_secs_f64()
    );
}

/// `--mjcf OUT.xml META.json [SOLREF]`: the robot as MJCF (contact time
/// constant SOLREF s, else MuJoCo's default) and, as JSON, how pbrsc drives
/// it: joint order, default pose, action scale, rates, reset distribution.
fn write_mjcf(args: &[String]) {
    let [xml, meta, rest @ ..] = args else {
        panic!("--mjcf OUT.xml META.json [SOLREF]");
    };
    let solref = rest.first().filter(|a| !a.starts_with("--")).map(|t| {
        [
            t.parse::<f64>().expect("SOLREF is a number of seconds"),
            1.0,
        ]
    });
    let config = robot_config();
    let robot = pbrsc_env::Robot::new(&config).expect("the robot loads");
    std::fs::write(xml, robot.mjcf(&config, solref)).expect("the MJCF is written");
    let r = &config.reset;
    let info = serde_json::json!({
        "robot": config.robot.name,
        "joint_order": robot.model.joints.iter().map(|j| &j.name).collect::<Vec<_>>(),
        "default_pose": robot.q_default,
        "action_scale": config.control.action_scale,
        "dt": config.sim.dt,
        "decimation": config.control.decimation,
        "kp": robot.gains.kp,
        "kd": robot.gains.kd,
        "effort": robot.gains.effort,
        "armature": robot.model.joints.iter().map(|j| j.armature).collect::<Vec<_>>(),
        "bodies": robot.model.bodies.len(),
        "mass": robot.model.bodies.iter().map(|b| b.mass).sum::<f64>(),
        "feet": config.robot.feet,
        "feet_bodies": robot.feet.iter().map(|&b| &robot.model.bodies[b].name).collect::<Vec<_>>(),
        "terminations": {
            "bodies": (robot.termination_bodies.iter())
                .map(|&b| &robot.model.bodies[b].name)
                .collect::<Vec<_>>(),
            "contact_force": config.terminations.contact_force,
            "max_tilt": config.terminations.max_tilt,
            "min_height": config.terminations.min_height,
            "max_lin_vel": config.terminations.max_lin_vel,
            "max_ang_vel": config.terminations.max_ang_vel,
        },
        "reset": {
            "height": r.height, "max_rpy": r.max_rpy, "max_lin_vel": r.max_lin_vel,
            "max_ang_vel": r.max_ang_vel, "max_joint_vel": r.max_joint_vel,
            "joint_scale": r.joint_scale, "joint_ranges": robot.reset_ranges,
        },
    });
    std::fs::write(meta, serde_json::to_string_pretty(&info).expect("JSON")).expect("written");
    println!("wrote {xml} and {meta}");
}

/// `--behaviour`: what the robot does on the articulated engine, by the
/// protocol `benches/peers/mujoco_exported.py` repeats in MuJoCo, as JSON:
/// 64 robots from pbrsc's reset distribution, (1) 2 s at the default pose
/// (zero actions): base height and mean |q - q_default| at the end; (2) 4 s
/// of uniform random actions in [-1, 1], one per control step: each robot's
/// time to its first failure (4 s when none), the mean base height and the
/// mean vertical force on each foot before it.
fn behaviour() {
    let mut config = config("articulated", 1);
    config.pushes.enabled = false;
    config.observations.noise = false;
    config.reset.randomize_initial_episode_length = false;
    config.reset.episode_s = 100.0;
    let n = 64;
    let settle = run_protocol(&config, n, 2.0, false);
    let random = run_protocol(&config, n, 4.0, true);
    let out = serde_json::json!({ "settle": settle, "random": random });
    println!("{}", serde_json::to_string(&out).expect("JSON"));
}

/// One protocol run: per robot, the time to failure, final height, final
/// joint error, mean height and mean foot force while alive.
fn run_protocol(config: &EnvConfig, n: usize, seconds: f64, random: bool) -> serde_json::Value {
    let mut env = LeggedEnv::new(config, n, 3).expect("valid config");
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let schema = env.schema().clone();
    let [z, q, failed, force] =
        ["z", "q", "failed", "force"].map(|name| schema.lookup(name).expect("schema signal"));
    let robot = env.robot().clone();
    let feet: Vec<usize> = (robot.schema_bodies.iter().enumerate())
        .filter(|(_, m)| robot.feet.contains(m))
        .map(|(b, _)| b)
        .collect();
    let nj = env.action_dim();
    let dt = f64::from(env.control_dt());
    let steps = (seconds / dt).round() as usize;
    let mut fail_time = vec![seconds; n];
    let (mut z_sum, mut f_sum, mut alive) = (vec![0.0; n], vec![0.0; n], vec![0usize; n]);
    let mut actions = vec![0.0f32; n * nj];
    for step in 0..steps {
        if random {
            actions
                .iter_mut()
                .for_each(|a| *a = rng.random_range(-1.0..1.0));
        }
        env.step(&actions);
        let s = env.signals();
        for e in 0..n {
            if fail_time[e] < seconds {
                continue;
            }
            if s.get(failed, 0, e) == 1.0 {
                fail_time[e] = (step + 1) as f64 * dt;
                continue;
            }
            z_sum[e] += f64::from(s.get(z, 0, e));
            // `force` is a row of x, y, z per body.
            f_sum[e] += feet
                .iter()
                .map(|&b| f64::from(s.get(force, 3 * b + 2, e)))
                .sum::<f64>()
                / feet.len() as f64;
            alive[e] += 1;
        }
    }
    let s = env.signals();
    let q_err: Vec<f64> = (0..n)
        .map(|e| {
            (0..nj)
                .map(|j| f64::from((s.get(q, j, e) - robot.q_default[j]).abs()))
                .sum::<f64>()
                / nj as f64
        })
        .collect();
    let per = |v: &[f64]| -> Vec<f64> { (0..n).map(|e| v[e] / alive[e].max(1) as f64).collect() };
    serde_json::json!({
        "fail_time": fail_time,
        "final_z": (0..n).map(|e| s.get(z, 0, e)).collect::<Vec<_>>(),
        "final_q_err": q_err,
        "mean_z": per(&z_sum),
        "mean_foot_force": per(&f_sum),
    })
}

/// Does a setting change the robot's behaviour? The same random-action
/// sequence from the same reset states, measured by what training sees.
fn fidelity() {
    println!("\nbehaviour under one random-action sequence (64 envs, 2 s, pushes on, no noise):");
    println!(
        "{:<10} {:>9} {:>16} {:>13} {:>11} {:>17}",
        "setting", "failures", "mean episode (s)", "mean z (m)", "mean |tau|", "max joint gap (mm)"
    );
    for setting in ["reference", "articulated", "multibody", "impulse"] {
        let mut config = config(setting, 1);
        config.observations.noise = false;
        config.reset.randomize_initial_episode_length = false;
        let n_envs = 64;
        let mut env = LeggedEnv::new(&config, n_envs, 3).expect("valid config");
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let [z, tau, failed] =
            ["z", "tau", "failed"].map(|name| env.schema().lookup(name).expect("schema signal"));
        let (mut failures, mut z_sum, mut tau_sum, mut samples) = (0usize, 0.0f64, 0.0f64, 0usize);
        let mut gap = 0.0f32;
        let steps = 200;
        for _ in 0..steps {
            let actions: Vec<f32> = (0..n_envs * env.action_dim())
                .map(|_| rng.random_range(-0.5..0.5))
                .collect();
            env.step(&actions);
            let s = env.signals();
            for e in 0..n_envs {
                z_sum += s.get(z, 0, e) as f64;
                let nj = env.action_dim();
                tau_sum += (0..nj).map(|j| s.get(tau, j, e).abs() as f64).sum::<f64>() / nj as f64;
                failures += (s.get(failed, 0, e) == 1.0) as usize;
                samples += 1;
            }
            for e in 0..n_envs {
                let (world, slot) = env.world_mut(e);
                gap = gap.max(world.largest_joint_gap(slot));
            }
            env.reset_done();
        }
        let episode = (steps * n_envs) as f64 * 0.01 / (failures.max(1)) as f64;
        println!(
            "{:<10} {:>9} {:>16.2} {:>13.3} {:>11.2} {:>17.2}",
            setting,
            failures,
            episode,
            z_sum / samples as f64,
            tau_sum / samples as f64,
            gap * 1000.0
        );
    }
}

/// What `cargo test` runs (no `--bench` flag): every setting the benchmark
/// times builds, steps and resets its robots with finite observations, so the
/// benchmark cannot rot into timing a setting that no longer works.
fn check() {
    for setting in ["reference", "articulated", "multibody", "impulse"] {
        let n_envs = 4;
        let mut env = LeggedEnv::new(&config(setting, 1), n_envs, 3).expect("valid config");
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut actions = vec![0.0f32; n_envs * env.action_dim()];
        for step in 0..10 {
            for a in actions.iter_mut() {
                *a = rng.random_range(-1.0..1.0);
            }
            env.step(&actions);
            assert!(
                env.observations().iter().all(|o| o.is_finite()),
                "{setting}: non-finite observation at step {step}"
            );
            env.reset_done();
        }
    }
    println!("env bench check: every setting steps 4 robots for 10 control steps");
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if !args.iter().any(|a| a == "--bench") {
        return check();
    }
    if let Some(at) = args.iter().position(|a| a == "--steps") {
        return fixed_run(&args[at + 1..]);
    }
    if let Some(at) = args.iter().position(|a| a == "--mjcf") {
        return write_mjcf(&args[at + 1..]);
    }
    if args.iter().any(|a| a == "--behaviour") {
        return behaviour();
    }
    let quick = args.iter().any(|a| a == "--quick");
    if args.iter().any(|a| a == "--fidelity") {
        return fidelity();
    }
    let min_sample = Duration::from_millis(if quick { 200 } else { 1000 });
    let sizes: &[usize] = if quick { &[64, 256] } else { &[64, 256, 1024] };
    println!("humanoid env, random actions in [-1, 1], step + reset_done per control step");
    println!(
        "{:<9} {:>6} {:>7} {:>14} {:>20} {:>9}",
        "setting", "envs", "threads", "control/s", "physics robot-st/s", "vs base"
    );
    for &threads in &[1usize, 2] {
        for &n_envs in sizes {
            let (base_control, _) = measure("multibody", n_envs, threads, min_sample);
            for setting in ["multibody", "articulated", "impulse"] {
                let (control, physics) = if setting == "multibody" {
                    (base_control, base_control * 10.0)
                } else {
                    measure(setting, n_envs, threads, min_sample)
                };
                println!(
                    "{:<9} {:>6} {:>7} {:>14.0} {:>20.0} {:>8.2}x",
                    setting,
                    n_envs,
                    threads,
                    control,
                    physics,
                    control / base_control
                );
            }
        }
    }
    fidelity();
}
