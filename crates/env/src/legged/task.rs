//! The locomotion task on one shard (one rapier world and its envs): actions
//! to PD targets, physics substeps, commands, pushes, resets, terminations,
//! and each env's readout of the post-step state.
//!
//! Every random draw of an env comes from that env's own generator, so a
//! shard's results depend only on its envs, never on which thread runs it.

use std::f32::consts::TAU;

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use pbrsc_sim::Vector;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::robot::Robot;
use pbrsc_sim::{RobotState, RobotWorld};

/// The task's numbers, resolved from the config for fast use in the hot loop.
#[derive(Clone, Debug)]
pub(crate) struct TaskSpec {
    pub decimation: usize,
    pub control_dt: f32,
    pub action_scale: f32,
    pub action_clip: f32,
    pub episode_steps: u32,
    pub resample_steps: u32,
    pub command_ranges: [[f32; 2]; 3],
    pub min_xy: f32,
    pub min_yaw: f32,
    pub push_steps: u64,
    pub push_max: [f32; 2],
    pub reset_height: f32,
    pub reset_rpy: f32,
    pub reset_lin_vel: f32,
    pub reset_ang_vel: f32,
    pub reset_joint_vel: f32,
    /// Joints without a reset range start at default times a factor in this.
    pub reset_joint_scale: [f32; 2],
    /// Each robot's friction is drawn in this range at each reset.
    pub friction_range: Option<[f32; 2]>,
    /// Each robot's added base mass (kg) is drawn in this range at each reset.
    pub added_mass_range: Option<[f32; 2]>,
    pub random_initial_length: bool,
    /// The phase starts uniformly in [0, 1) at a reset, else at 0.
    pub random_phase: bool,
    pub contact_force: f32,
    pub foot_contact_force: f32,
    pub max_lin_vel: f32,
    pub max_ang_vel: f32,
    pub max_tilt: f32,
    pub min_height: f32,
    pub phase_frequency: f32,
}

/// What the signals and observations are made of, for one env after a step
/// or a reset.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub(crate) struct Readout {
    pub z: f32,
    /// Base linear velocity (centre of mass) in the base frame.
    pub v: [f32; 3],
    /// Base angular velocity in the base frame.
    pub omega: [f32; 3],
    /// Unit gravity direction in the base frame.
    pub g: [f32; 3],
    pub q: Vec<f32>,
    pub qd: Vec<f32>,
    /// Per foot: 1 in contact, else 0.
    pub contact: Vec<f32>,
    /// Base velocities in the world frame and in the yaw-aligned frame.
    pub v_world: [f32; 3],
    pub omega_world: [f32; 3],
    pub v_yaw: [f32; 3],
    pub omega_yaw: [f32; 3],
    /// Base yaw in the world frame, in (-pi, pi].
    pub heading: f32,
    /// Contact force on each body (N, world frame), in the schema's body
    /// order; zero after a reset.
    pub forces: Vec<[f32; 3]>,
    /// Each foot's point (`robot.foot_point`), and its velocity (world frame).
    pub foot_pos: Vec<[f32; 3]>,
    pub foot_vel: Vec<[f32; 3]>,
    /// Per schema body: its frame's origin, that point's velocity, its
    /// angular velocity, its orientation (w, x, y, z), all world frame, and
    /// its origin relative to the base's in the yaw-aligned frame. Saved
    /// states from before these existed read them empty.
    #[serde(default)]
    pub body_pos: Vec<[f32; 3]>,
    #[serde(default)]
    pub body_vel: Vec<[f32; 3]>,
    #[serde(default)]
    pub body_omega: Vec<[f32; 3]>,
    #[serde(default)]
    pub body_quat: Vec<[f32; 4]>,
    #[serde(default)]
    pub body_pos_yaw: Vec<[f32; 3]>,
    /// The base's orientation (w, x, y, z) and roll, pitch, yaw.
    #[serde(default)]
    pub quat: [f32; 4],
    #[serde(default)]
    pub rpy: [f32; 3],
    pub failed: bool,
    pub timeout: bool,
}

/// Everything about one env that is not physics.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct EnvTask {
    pub rng: ChaCha8Rng,
    /// Control steps since the episode began.
    pub episode_step: u32,
    pub command: [f32; 3],
    /// Gait clock in [0, 1).
    pub phase: f32,
    /// The last action after clipping (zero after a reset).
    pub action: Vec<f32>,
    /// Torques applied on the last physics substep (zero after a reset).
    pub torque: Vec<f32>,
    pub readout: Readout,
    /// Where this env's robot is reset to, in its world (x, y).
    pub origin: [f32; 2],
}

/// One rapier world with its envs.
#[derive(Serialize, Deserialize)]
pub(crate) struct Shard {
    pub world: RobotWorld,
    pub envs: Vec<EnvTask>,
    /// Scratch buffers reused by every step.
    #[serde(skip)]
    targets: Vec<f32>,
    #[serde(skip)]
    torques: Vec<f32>,
}

fn uniform(rng: &mut ChaCha8Rng, [lo, hi]: [f32; 2]) -> f32 {
    if hi > lo {
        rng.random_range(lo..hi)
    } else {
        lo
    }
}

fn symmetric(rng: &mut ChaCha8Rng, half_width: f32) -> f32 {
    uniform(rng, [-half_width, half_width])
}

/// Draws a command, zeroing small ones as the study does.
pub(crate) fn draw_command(rng: &mut ChaCha8Rng, task: &TaskSpec) -> [f32; 3] {
    let mut c = [0.0; 3];
    for (k, value) in c.iter_mut().enumerate() {
        *value = uniform(rng, task.command_ranges[k]);
    }
    if (c[0] * c[0] + c[1] * c[1]).sqrt() < task.min_xy {
        c[0] = 0.0;
        c[1] = 0.0;
    }
    if c[2].abs() < task.min_yaw {
        c[2] = 0.0;
    }
    c
}

impl Shard {
    pub fn new(world: RobotWorld, envs: Vec<EnvTask>) -> Self {
        Shard {
            world,
            envs,
            targets: Vec::new(),
            torques: Vec::new(),
        }
    }

    /// Advances every env one control step (no reset): `actions` and `torques`
    /// are this shard's rows.
    pub fn step(
        &mut self,
        actions: &[f32],
        robot: &Robot,
        task: &TaskSpec,
        fixed_command: Option<[f32; 3]>,
        push_now: bool,
    ) {
        let n_joints = robot.n_joints();
        self.targets.clear();
        self.targets.resize(actions.len(), 0.0);
        for (i, env) in self.envs.iter_mut().enumerate() {
            for j in 0..n_joints {
                let a = actions[i * n_joints + j];
                // A NaN action is treated as 0 rather than poisoning the physics.
                let a = if a.is_nan() {
                    0.0
                } else {
                    a.clamp(-task.action_clip, task.action_clip)
                };
                env.action[j] = a;
                self.targets[i * n_joints + j] = robot.q_default[j] + task.action_scale * a;
            }
        }
        self.torques.resize(actions.len(), 0.0);
        for _ in 0..task.decimation {
            self.world
                .step_pd(&self.targets, &robot.gains, &mut self.torques);
        }
        let torques = &self.torques;
        for (i, env) in self.envs.iter_mut().enumerate() {
            env.torque
                .copy_from_slice(&torques[i * n_joints..(i + 1) * n_joints]);
            env.episode_step += 1;
            env.phase = (env.phase + task.control_dt * task.phase_frequency).fract();
            env.readout = readout(&self.world, i, robot, task, true);
            let failed = env.readout.failed;
            env.readout.timeout = !failed && env.episode_step >= task.episode_steps;
            let done = failed || env.readout.timeout;
            if !done && env.episode_step.is_multiple_of(task.resample_steps) {
                env.command = fixed_command.unwrap_or_else(|| draw_command(&mut env.rng, task));
            }
        }
        if push_now {
            self.push(task);
        }
    }

    /// Sets every base's world velocity to a random push, as the study does.
    fn push(&mut self, task: &TaskSpec) {
        for (i, env) in self.envs.iter_mut().enumerate() {
            let base = self.world.base_state(i);
            let mut linvel = base.linvel;
            linvel.x = symmetric(&mut env.rng, task.push_max[0]);
            if task.push_max[1] > 0.0 {
                linvel.y = symmetric(&mut env.rng, task.push_max[1]);
            }
            self.world.set_base_velocity(i, linvel, base.angvel);
        }
    }

    /// Resets env `i` of this shard to a random initial state.
    pub fn reset(
        &mut self,
        i: usize,
        robot: &Robot,
        task: &TaskSpec,
        fixed_command: Option<[f32; 3]>,
    ) {
        let env = &mut self.envs[i];
        let rng = &mut env.rng;
        let rpy = [0, 1, 2].map(|_| symmetric(rng, task.reset_rpy) as f64);
        let rotation = UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]);
        let base = Isometry3::from_parts(
            Translation3::new(
                env.origin[0] as f64,
                env.origin[1] as f64,
                task.reset_height as f64,
            ),
            rotation,
        );
        let pose = pbrsc_sim::to_pose(&base);
        let linvel = Vector::new(
            symmetric(rng, task.reset_lin_vel),
            symmetric(rng, task.reset_lin_vel),
            symmetric(rng, task.reset_lin_vel),
        );
        let angvel = Vector::new(
            symmetric(rng, task.reset_ang_vel),
            symmetric(rng, task.reset_ang_vel),
            symmetric(rng, task.reset_ang_vel),
        );
        // A joint without a range draws nothing unless scaled, so the study's
        // robot draws as it always did.
        let q: Vec<f32> = robot
            .reset_ranges
            .iter()
            .zip(&robot.q_default)
            .map(|(range, &default)| match range {
                Some(r) => uniform(rng, *r),
                // `uniform` of [1, 1] draws nothing, and 1 * default is default.
                None => default * uniform(rng, task.reset_joint_scale),
            })
            .collect();
        let qd: Vec<f32> = (0..robot.n_joints())
            .map(|_| symmetric(rng, task.reset_joint_vel))
            .collect();
        let state = RobotState {
            base: pbrsc_sim::BaseState {
                position: pose.translation,
                rotation: pose.rotation,
                linvel,
                angvel,
            },
            q,
            qd,
        };
        if let Some(range) = task.friction_range {
            let mu = uniform(rng, range);
            self.world.set_friction(i, f64::from(mu));
        }
        if let Some(range) = task.added_mass_range {
            let mass = uniform(rng, range);
            self.world.set_added_mass(i, f64::from(mass));
        }
        // Drawn either way, so the choice changes nothing else of the reset.
        let phase = rng.random_range(0.0..1.0);
        env.phase = if task.random_phase { phase } else { 0.0 };
        env.command = fixed_command.unwrap_or_else(|| draw_command(rng, task));
        env.episode_step = 0;
        env.action.fill(0.0);
        env.torque.fill(0.0);
        self.world.set_state(i, &state);
        // A fresh state has no contact yet: the contact caches belong to the old one.
        env.readout = readout(&self.world, i, robot, task, false);
    }
}

/// The readout of env `i` from the world; contacts and failures from the last
/// physics step when `after_step`, none otherwise.
pub(crate) fn readout(
    world: &RobotWorld,
    i: usize,
    robot: &Robot,
    task: &TaskSpec,
    after_step: bool,
) -> Readout {
    let base = world.base_state(i);
    let inverse = base.rotation.inverse();
    let v = inverse * base.linvel;
    let omega = inverse * base.angvel;
    let g = inverse * Vector::new(0.0, 0.0, -1.0);
    let n = robot.n_joints();
    let mut out = Readout {
        z: base.position.z,
        v: v.to_array(),
        omega: omega.to_array(),
        g: g.to_array(),
        q: vec![0.0; n],
        qd: vec![0.0; n],
        contact: vec![0.0; robot.feet.len()],
        ..Readout::default()
    };
    world.joint_state(i, &mut out.q, &mut out.qd);
    read_world_frame(&mut out, &base);
    read_feet(&mut out, world, i, robot);
    let mut contact_failure = false;
    let mut forces = [Vector::ZERO; super::robot::MAX_BODIES];
    let forces = &mut forces[..robot.n_bodies];
    if after_step {
        world.contact_forces(i, forces);
        for (foot, &body) in robot.feet.iter().enumerate() {
            out.contact[foot] = f32::from(forces[body].z.abs() > task.foot_contact_force);
        }
        contact_failure = robot
            .termination_bodies
            .iter()
            .any(|&b| forces[b].length() > task.contact_force);
    }
    out.forces = robot
        .schema_bodies
        .iter()
        .map(|&b| forces[b].to_array())
        .collect();
    out.failed = contact_failure
        || v.length() > task.max_lin_vel
        || omega.length() > task.max_ang_vel
        || g.x.abs() > task.max_tilt
        || g.y.abs() > task.max_tilt
        || base.position.z < task.min_height
        || !(v.is_finite() && omega.is_finite() && base.position.is_finite());
    out
}

/// Every schema body's pose and velocity, and the base's orientation.
fn read_bodies(
    out: &mut Readout,
    poses: &[pbrsc_sim::Pose],
    velocities: &[pbrsc_sim::BodyVelocity],
    robot: &Robot,
) {
    let quat = |r: pbrsc_sim::Rotation| [r.w, r.x, r.y, r.z];
    let base = poses[0];
    let unyaw = pbrsc_sim::Rotation::from_rotation_z(-out.heading);
    out.body_pos.clear();
    out.body_vel.clear();
    out.body_omega.clear();
    out.body_quat.clear();
    out.body_pos_yaw.clear();
    for &b in &robot.schema_bodies {
        out.body_pos.push(poses[b].translation.to_array());
        out.body_vel.push(velocities[b].linear.to_array());
        out.body_omega.push(velocities[b].angular.to_array());
        out.body_quat.push(quat(poses[b].rotation));
        out.body_pos_yaw
            .push((unyaw * (poses[b].translation - base.translation)).to_array());
    }
    let [w, x, y, z] = quat(base.rotation);
    out.quat = [w, x, y, z];
    out.rpy = [
        (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y)),
        (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin(),
        (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z)),
    ];
}

/// Heading and the base's world- and yaw-frame velocities.
fn read_world_frame(out: &mut Readout, base: &pbrsc_sim::BaseState) {
    // The heading of the base's forward axis, as legged_gym and Isaac Lab take it.
    let forward = base.rotation * Vector::X;
    let heading = forward.y.atan2(forward.x);
    let unyaw = pbrsc_sim::Rotation::from_rotation_z(-heading);
    out.heading = heading;
    out.v_world = base.linvel.to_array();
    out.omega_world = base.angvel.to_array();
    out.v_yaw = (unyaw * base.linvel).to_array();
    out.omega_yaw = (unyaw * base.angvel).to_array();
}

/// The feet's points and their velocities, from the bodies' poses and
/// velocities (of their frames' origins) and each foot's point on its body;
/// every body's pose and velocity in the schema's order; the base's
/// orientation.
fn read_feet(out: &mut Readout, world: &RobotWorld, i: usize, robot: &Robot) {
    let (mut poses, mut velocities) = (Vec::new(), Vec::new());
    world.body_poses(i, &mut poses);
    world.body_velocities(i, &mut velocities);
    read_bodies(out, &poses, &velocities, robot);
    out.foot_pos.clear();
    out.foot_vel.clear();
    for (&body, p) in robot.feet.iter().zip(&robot.foot_points) {
        let point = Vector::new(p.x as f32, p.y as f32, p.z as f32);
        let lever = poses[body].rotation * point;
        out.foot_pos
            .push((poses[body].translation + lever).to_array());
        let v = velocities[body];
        out.foot_vel
            .push((v.linear + v.angular.cross(lever)).to_array());
    }
}

/// The gait clock's smooth square wave, `sin(p) / (2 sqrt(sin(p)^2 + eps^2)) + 1/2`.
pub(crate) fn smooth_square_wave(phase: f32) -> f32 {
    let s = (TAU * phase).sin();
    s / (2.0 * (s * s + 0.04).sqrt()) + 0.5
}
