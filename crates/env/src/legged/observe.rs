//! From an env's readout to its signals (columnar, schema order) and its
//! observation row (the blocks `observations.layout` lists, scaled, with
//! noise and clipping).

use rand::Rng;

use super::config::{ObservationBlock, ObservationConfig};
use super::robot::Robot;
use super::task::{EnvTask, smooth_square_wave};
use pbrsc_schema::{Schema, SignalBatch, SignalId};

/// The observation row, part by part: (what it holds, width), in order, for
/// a robot of `joints` joints and `feet` feet (the study's row is 38 wide).
pub fn observation_layout(
    config: &ObservationConfig,
    joints: usize,
    feet: usize,
) -> Vec<(&'static str, usize)> {
    let mut out = Vec::new();
    for &block in &config.layout {
        if block == ObservationBlock::Clock {
            // Three values of three kinds: said one by one.
            out.push(("smooth square wave of the phase", 1));
            out.push(("sin(2 pi phase)", 1));
            out.push(("cos(2 pi phase)", 1));
        } else {
            out.push((block.describe(), block.width(joints, feet)));
        }
    }
    out
}

pub(crate) fn obs_dim(config: &ObservationConfig, joints: usize, feet: usize) -> usize {
    config.layout.iter().map(|b| b.width(joints, feet)).sum()
}

/// The schema's signals, resolved once.
#[derive(Clone, Debug)]
pub(crate) struct SignalIds {
    z: SignalId,
    v: SignalId,
    omega: SignalId,
    g: SignalId,
    cmd: SignalId,
    q: SignalId,
    qd: SignalId,
    q_lo: SignalId,
    q_hi: SignalId,
    tau: SignalId,
    tau_max: SignalId,
    a: SignalId,
    contact: SignalId,
    phase: SignalId,
    dt: SignalId,
    failed: SignalId,
    timeout: SignalId,
    done: SignalId,
    q_default: SignalId,
    qd_max: SignalId,
    v_world: SignalId,
    omega_world: SignalId,
    v_yaw: SignalId,
    omega_yaw: SignalId,
    heading: SignalId,
    force: SignalId,
    foot_pos: SignalId,
    foot_vel: SignalId,
    quat: SignalId,
    rpy: SignalId,
    body_pos: SignalId,
    body_vel: SignalId,
    body_omega: SignalId,
    body_quat: SignalId,
    body_pos_yaw: SignalId,
    episode_step: SignalId,
    episode_time: SignalId,
}

/// How many signals the env fills (every one of the schema).
const N_SIGNALS: usize = 37;

impl SignalIds {
    /// Resolves every signal the env fills; `None` names a missing one.
    pub fn resolve(schema: &Schema) -> Result<Self, String> {
        let id = |name: &str| {
            schema
                .lookup(name)
                .ok_or_else(|| format!("the schema has no signal `{name}`"))
        };
        let ids = SignalIds {
            z: id("z")?,
            v: id("v")?,
            omega: id("omega")?,
            g: id("g")?,
            cmd: id("cmd")?,
            q: id("q")?,
            qd: id("qd")?,
            q_lo: id("q_lo")?,
            q_hi: id("q_hi")?,
            tau: id("tau")?,
            tau_max: id("tau_max")?,
            a: id("a")?,
            contact: id("contact")?,
            phase: id("phase")?,
            dt: id("dt")?,
            failed: id("failed")?,
            timeout: id("timeout")?,
            done: id("done")?,
            q_default: id("q_default")?,
            qd_max: id("qd_max")?,
            v_world: id("v_world")?,
            omega_world: id("omega_world")?,
            v_yaw: id("v_yaw")?,
            omega_yaw: id("omega_yaw")?,
            heading: id("heading")?,
            force: id("force")?,
            foot_pos: id("foot_pos")?,
            foot_vel: id("foot_vel")?,
            quat: id("quat")?,
            rpy: id("rpy")?,
            body_pos: id("body_pos")?,
            body_vel: id("body_vel")?,
            body_omega: id("body_omega")?,
            body_quat: id("body_quat")?,
            body_pos_yaw: id("body_pos_yaw")?,
            episode_step: id("episode_step")?,
            episode_time: id("episode_time")?,
        };
        if schema.signals.len() != N_SIGNALS {
            return Err(format!(
                "the env fills {N_SIGNALS} signals, the schema has {}",
                schema.signals.len()
            ));
        }
        Ok(ids)
    }
}

/// Writes every signal of env `i`.
pub(crate) fn write_signals(
    batch: &mut SignalBatch,
    ids: &SignalIds,
    i: usize,
    env: &EnvTask,
    robot: &Robot,
    control_dt: f32,
) {
    let r = &env.readout;
    batch.set(ids.z, 0, i, r.z);
    for k in 0..3 {
        batch.set(ids.v, k, i, r.v[k]);
        batch.set(ids.omega, k, i, r.omega[k]);
        batch.set(ids.g, k, i, r.g[k]);
        batch.set(ids.cmd, k, i, env.command[k]);
        batch.set(ids.v_world, k, i, r.v_world[k]);
        batch.set(ids.omega_world, k, i, r.omega_world[k]);
        batch.set(ids.v_yaw, k, i, r.v_yaw[k]);
        batch.set(ids.omega_yaw, k, i, r.omega_yaw[k]);
        for (foot, (pos, vel)) in r.foot_pos.iter().zip(&r.foot_vel).enumerate() {
            batch.set(ids.foot_pos, foot * 3 + k, i, pos[k]);
            batch.set(ids.foot_vel, foot * 3 + k, i, vel[k]);
        }
    }
    for (b, f) in r.forces.iter().enumerate() {
        for (k, &value) in f.iter().enumerate() {
            batch.set(ids.force, b * 3 + k, i, value);
        }
    }
    batch.set(ids.heading, 0, i, r.heading);
    for j in 0..robot.n_joints() {
        batch.set(ids.q, j, i, r.q[j]);
        batch.set(ids.qd, j, i, r.qd[j]);
        batch.set(ids.q_lo, j, i, robot.q_lo[j]);
        batch.set(ids.q_hi, j, i, robot.q_hi[j]);
        batch.set(ids.tau, j, i, env.torque[j]);
        batch.set(ids.tau_max, j, i, robot.gains.effort[j]);
        batch.set(ids.a, j, i, env.action[j]);
        batch.set(ids.q_default, j, i, robot.q_default[j]);
        batch.set(ids.qd_max, j, i, robot.qd_max[j]);
    }
    for (foot, &c) in r.contact.iter().enumerate() {
        batch.set(ids.contact, foot, i, c);
    }
    batch.set(ids.phase, 0, i, env.phase);
    write_bodies(batch, ids, i, r);
    batch.set(ids.episode_step, 0, i, env.episode_step as f32);
    batch.set(ids.episode_time, 0, i, env.episode_step as f32 * control_dt);
    batch.set(ids.dt, 0, i, control_dt);
    batch.set(ids.failed, 0, i, f32::from(r.failed));
    batch.set(ids.timeout, 0, i, f32::from(r.timeout));
    batch.set(ids.done, 0, i, f32::from(r.failed || r.timeout));
}

/// The base's orientation and every body's pose and velocity.
fn write_bodies(batch: &mut SignalBatch, ids: &SignalIds, i: usize, r: &super::task::Readout) {
    for k in 0..4 {
        batch.set(ids.quat, k, i, r.quat[k]);
    }
    for k in 0..3 {
        batch.set(ids.rpy, k, i, r.rpy[k]);
    }
    let rows = [
        (ids.body_pos, &r.body_pos),
        (ids.body_vel, &r.body_vel),
        (ids.body_omega, &r.body_omega),
        (ids.body_pos_yaw, &r.body_pos_yaw),
    ];
    for (id, values) in rows {
        for (b, row) in values.iter().enumerate() {
            for (k, &x) in row.iter().enumerate() {
                batch.set(id, b * 3 + k, i, x);
            }
        }
    }
    for (b, row) in r.body_quat.iter().enumerate() {
        for (k, &x) in row.iter().enumerate() {
            batch.set(ids.body_quat, b * 4 + k, i, x);
        }
    }
}

/// Writes env `i`'s observation row, drawing its noise from the env's
/// generator: each block's values scaled, then the noise (in the
/// observation's units) added, then clipped.
pub(crate) fn write_observation(
    row: &mut [f32],
    env: &mut EnvTask,
    robot: &Robot,
    config: &ObservationConfig,
    noise: bool,
) {
    let r = &env.readout;
    let mut at = 0;
    let clip = config.clip as f32;
    let rng = &mut env.rng;
    let mut put = |values: &[f32], scale: &[f32], half_width: f64| {
        for (k, &v) in values.iter().enumerate() {
            let jitter = if noise && half_width > 0.0 {
                rng.random_range(-1.0f32..1.0) * half_width as f32
            } else {
                0.0
            };
            let scaled = v * scale[k.min(scale.len() - 1)];
            row[at] = (scaled + jitter).clamp(-clip, clip);
            at += 1;
        }
    };
    let scale = |block| [config.scale.get(&block).copied().unwrap_or(1.0) as f32];
    let p = std::f32::consts::TAU * env.phase;
    for &block in &config.layout {
        use ObservationBlock::*;
        match block {
            Height => {
                let s = config
                    .scale
                    .get(&Height)
                    .copied()
                    .unwrap_or(config.height_scale);
                put(&[r.z * s as f32], &[1.0], config.noise_height);
            }
            LinVel => put(&r.v, &scale(block), config.noise_lin_vel),
            AngVel => put(&r.omega, &scale(block), config.noise_ang_vel),
            Gravity => put(&r.g, &scale(block), config.noise_gravity),
            Commands => put(&env.command, &config.commands_scale.map(|v| v as f32), 0.0),
            Clock => put(
                &[smooth_square_wave(env.phase), p.sin(), p.cos()],
                &[1.0],
                0.0,
            ),
            JointPos => put(&r.q, &scale(block), config.noise_q),
            JointPosRel => {
                let offsets: Vec<f32> =
                    r.q.iter()
                        .zip(&robot.q_default)
                        .map(|(q, d)| q - d)
                        .collect();
                put(&offsets, &scale(block), config.noise_q);
            }
            JointVel => put(&r.qd, &scale(block), config.noise_qd),
            Actions => put(&env.action, &scale(block), 0.0),
            Contacts => put(&r.contact, &scale(block), config.noise_contact),
        }
    }
    debug_assert_eq!(at, row.len());
}
