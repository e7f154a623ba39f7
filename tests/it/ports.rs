//! The ported rewards (examples/legged_gym.reward, isaaclab_humanoid.reward,
//! periodic_biped.reward on the MIT Humanoid; g1_walk.reward and
//! xbot_g1.reward on the G1's robot file), term by term, against formulas written out here in f64 from
//! the sources' definitions, over random trajectories with resets: the
//! air-time timers run across steps and restart with episodes.

// Env, foot and joint indices are the subject of these formulas.
#![allow(clippy::needless_range_loop)]

use crate::support::batch::{random_batch, random_batch_of};
use pbrsc_eval::Evaluator;
use pbrsc_lang::driver::compile_with;
use pbrsc_lang::{CompileOptions, Shaping, compile_file};
use pbrsc_run::robots::RobotLoader;
use pbrsc_schema::{Schema, SignalBatch, humanoid};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::collections::HashMap;
use std::f64::consts::PI;
use std::path::Path;

const N_ENVS: usize = 130;
const STEPS: usize = 40;
const FEET: [usize; 2] = [5, 10];
const THIGHS_AND_SHINS: [usize; 4] = [3, 4, 8, 9];
const ANKLES: [usize; 2] = [4, 9];
const HIPS_YAW_ROLL: [usize; 4] = [0, 1, 5, 6];

/// One env's signals as f64.
struct S<'b> {
    schema: &'b Schema,
    b: &'b SignalBatch,
    e: usize,
}

impl S<'_> {
    fn get(&self, name: &str, c: usize) -> f64 {
        self.b.get(self.schema.lookup(name).unwrap(), c, self.e) as f64
    }

    fn vec(&self, name: &str) -> Vec<f64> {
        let id = self.schema.lookup(name).unwrap();
        (0..self.schema.width(id))
            .map(|c| self.get(name, c))
            .collect()
    }

    fn force(&self, body: usize) -> [f64; 3] {
        [0, 1, 2].map(|k| self.get("force", body * 3 + k))
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn sq_sum(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum()
}

/// What the formulas carry from step to step, per env (zero at an episode's start).
#[derive(Clone, Default)]
struct Memory {
    a: Vec<f64>,
    qd: Vec<f64>,
    /// legged_gym: last step's foot contact and the air timer.
    last_contact: [bool; 2],
    lg_air: [f64; 2],
    /// Isaac Lab's contact sensor timers.
    air: [f64; 2],
    contact: [f64; 2],
    /// XBot: the action two steps back, the last step's joint reference
    /// (left then right: hip pitch, knee, ankle pitch), contact mask, air
    /// timer, foot heights and lifts, and base velocities.
    a2: Vec<f64>,
    reference: [f64; 6],
    xbot_contact: [bool; 2],
    xbot_air: [f64; 2],
    foot_z: Option<[f64; 2]>,
    lift: [f64; 2],
    v_world: [f64; 3],
    omega_world: [f64; 3],
}

impl Memory {
    fn fresh(n_joints: usize) -> Memory {
        Memory {
            a: vec![0.0; n_joints],
            qd: vec![0.0; n_joints],
            a2: vec![0.0; n_joints],
            ..Memory::default()
        }
    }
}

/// legged_gym's `_reward_*` values for one env; updates its memory.
fn legged_gym(s: &S, m: &mut Memory) -> HashMap<&'static str, f64> {
    let (q, qd, a) = (s.vec("q"), s.vec("qd"), s.vec("a"));
    let (lo, hi) = (s.vec("q_lo"), s.vec("q_hi"));
    let (tau, tau_max, qd_max) = (s.vec("tau"), s.vec("tau_max"), s.vec("qd_max"));
    let dt = s.get("dt", 0);
    let cmd = s.vec("cmd");
    let moving = norm(&cmd[..2]) > 0.1;
    let mut r = HashMap::new();
    r.insert("tracking_lin_vel", {
        let e = (cmd[0] - s.get("v", 0)).powi(2) + (cmd[1] - s.get("v", 1)).powi(2);
        (-e / 0.25).exp()
    });
    r.insert(
        "tracking_ang_vel",
        (-(cmd[2] - s.get("omega", 2)).powi(2) / 0.25).exp(),
    );
    r.insert("lin_vel_z", s.get("v", 2).powi(2));
    r.insert(
        "ang_vel_xy",
        s.get("omega", 0).powi(2) + s.get("omega", 1).powi(2),
    );
    r.insert("orientation", s.get("g", 0).powi(2) + s.get("g", 1).powi(2));
    r.insert("base_height", (s.get("z", 0) - 1.0).powi(2));
    r.insert("torques", sq_sum(&tau));
    r.insert("dof_vel", sq_sum(&qd));
    let acc: Vec<f64> = (0..10).map(|j| (m.qd[j] - qd[j]) / dt).collect();
    r.insert("dof_acc", sq_sum(&acc));
    let rate: Vec<f64> = (0..10).map(|j| m.a[j] - a[j]).collect();
    r.insert("action_rate", sq_sum(&rate));
    let collisions = THIGHS_AND_SHINS
        .iter()
        .filter(|&&b| norm(&s.force(b)) > 0.1)
        .count();
    r.insert("collision", collisions as f64);
    r.insert("termination", s.get("failed", 0));
    let mut out_of_limits = 0.0;
    let mut vel_limits = 0.0;
    let mut torque_limits = 0.0;
    for j in 0..10 {
        let (mid, range) = ((lo[j] + hi[j]) / 2.0, hi[j] - lo[j]);
        let (soft_lo, soft_hi) = (mid - 0.5 * range, mid + 0.5 * range);
        out_of_limits += -(q[j] - soft_lo).min(0.0) + (q[j] - soft_hi).max(0.0);
        vel_limits += (qd[j].abs() - qd_max[j]).clamp(0.0, 1.0);
        torque_limits += (tau[j].abs() - tau_max[j]).max(0.0);
    }
    r.insert("dof_pos_limits", out_of_limits);
    r.insert("dof_vel_limits", vel_limits);
    r.insert("torque_limits", torque_limits);
    // feet_air_time, as legged_gym updates its buffers inside the reward.
    let mut air_reward = 0.0;
    for f in 0..2 {
        let contact = s.force(FEET[f])[2] > 1.0;
        let filtered = contact || m.last_contact[f];
        m.last_contact[f] = contact;
        let first_contact = m.lg_air[f] > 0.0 && filtered;
        m.lg_air[f] += dt;
        if first_contact {
            air_reward += m.lg_air[f] - 0.5;
        }
        if filtered {
            m.lg_air[f] = 0.0;
        }
    }
    r.insert("feet_air_time", if moving { air_reward } else { 0.0 });
    let stumble = FEET.iter().any(|&b| {
        let f = s.force(b);
        norm(&f[..2]) > 5.0 * f[2].abs()
    });
    r.insert("stumble", f64::from(u8::from(stumble)));
    let deviation: f64 = (0..10).map(|j| (q[j] - s.get("q_default", j)).abs()).sum();
    r.insert(
        "stand_still",
        if norm(&cmd[..2]) < 0.1 {
            deviation
        } else {
            0.0
        },
    );
    let excess: f64 = FEET
        .iter()
        .map(|&b| (norm(&s.force(b)) - 100.0).max(0.0))
        .sum();
    r.insert("feet_contact_forces", excess);
    r
}

/// Isaac Lab's H1 reward terms for one env; updates its memory.
fn isaaclab(s: &S, m: &mut Memory) -> HashMap<&'static str, f64> {
    let (q, qd, a) = (s.vec("q"), s.vec("qd"), s.vec("a"));
    let (lo, hi) = (s.vec("q_lo"), s.vec("q_hi"));
    let dt = s.get("dt", 0);
    let cmd = s.vec("cmd");
    let mut r = HashMap::new();
    r.insert("termination_penalty", s.get("failed", 0));
    let e = (cmd[0] - s.get("v_yaw", 0)).powi(2) + (cmd[1] - s.get("v_yaw", 1)).powi(2);
    r.insert("track_lin_vel_xy_exp", (-e / 0.25).exp());
    r.insert(
        "track_ang_vel_z_exp",
        (-(cmd[2] - s.get("omega_world", 2)).powi(2) / 0.25).exp(),
    );
    r.insert(
        "ang_vel_xy_l2",
        s.get("omega", 0).powi(2) + s.get("omega", 1).powi(2),
    );
    let acc: Vec<f64> = (0..10).map(|j| (qd[j] - m.qd[j]) / dt).collect();
    r.insert("dof_acc_l2", sq_sum(&acc));
    let rate: Vec<f64> = (0..10).map(|j| a[j] - m.a[j]).collect();
    r.insert("action_rate_l2", sq_sum(&rate));
    // The contact sensor's timers, then feet_air_time_positive_biped.
    let mut in_contact = [false; 2];
    for f in 0..2 {
        let touching = norm(&s.force(FEET[f])) > 1.0;
        m.air[f] = if touching { 0.0 } else { m.air[f] + dt };
        m.contact[f] = if touching { m.contact[f] + dt } else { 0.0 };
        in_contact[f] = m.contact[f] > 0.0;
    }
    let single_stance = in_contact.iter().filter(|&&c| c).count() == 1;
    let in_mode = |f: usize| {
        if in_contact[f] {
            m.contact[f]
        } else {
            m.air[f]
        }
    };
    let reward = if single_stance {
        in_mode(0).min(in_mode(1))
    } else {
        0.0
    };
    let moving = norm(&cmd[..2]) > 0.1;
    r.insert("feet_air_time", if moving { reward.min(0.4) } else { 0.0 });
    let slide: f64 = (0..2)
        .map(|f| {
            let speed = s.get("foot_vel", f * 3).hypot(s.get("foot_vel", f * 3 + 1));
            if norm(&s.force(FEET[f])) > 1.0 {
                speed
            } else {
                0.0
            }
        })
        .sum();
    r.insert("feet_slide", slide);
    let limits: f64 = ANKLES
        .iter()
        .map(|&j| {
            let (mid, range) = ((lo[j] + hi[j]) / 2.0, hi[j] - lo[j]);
            let (soft_lo, soft_hi) = (mid - 0.5 * range * 0.9, mid + 0.5 * range * 0.9);
            -(q[j] - soft_lo).min(0.0) + (q[j] - soft_hi).max(0.0)
        })
        .sum();
    r.insert("dof_pos_limits", limits);
    let deviation: f64 = HIPS_YAW_ROLL
        .iter()
        .map(|&j| (q[j] - s.get("q_default", j)).abs())
        .sum();
    r.insert("joint_deviation_hip", deviation);
    r.insert(
        "flat_orientation_l2",
        s.get("g", 0).powi(2) + s.get("g", 1).powi(2),
    );
    r
}

/// The periodic gait's terms for one env (no memory but the last action).
fn periodic(s: &S, m: &mut Memory) -> HashMap<&'static str, f64> {
    let kappa: f64 = 100.0;
    let passed = |x: f64, mu: f64| {
        // The normal approximation of the von Mises CDF, on the wrapped angle.
        let d = x - mu;
        let wrapped = d - 2.0 * PI * ((d + PI) / (2.0 * PI)).floor();
        let wrapped = if wrapped <= -PI {
            wrapped + 2.0 * PI
        } else {
            wrapped
        };
        0.5 * (1.0 + erf(wrapped * (kappa / 2.0).sqrt()))
    };
    let phase = s.get("phase", 0);
    let mut swing_force = 0.0;
    let mut stance_speed = 0.0;
    for f in 0..2 {
        let angle = 2.0 * PI * (phase + [0.0, 0.5][f]);
        let swinging = passed(angle, 0.0) * (1.0 - passed(angle, 2.0 * PI * 0.4));
        let force = 1.0 - (-(norm(&s.force(FEET[f])) / 100.0).powi(2)).exp();
        let v = [0, 1, 2].map(|k| s.get("foot_vel", f * 3 + k));
        let speed = 1.0 - (-(norm(&v) / 0.5).powi(2)).exp();
        swing_force += swinging * force;
        stance_speed += (1.0 - swinging) * speed;
    }
    let cmd = s.vec("cmd");
    let a = s.vec("a");
    let mut r = HashMap::new();
    r.insert("swing_force", swing_force);
    r.insert("stance_speed", stance_speed);
    let e = (cmd[0] - s.get("v", 0)).powi(2) + (cmd[1] - s.get("v", 1)).powi(2);
    r.insert("track_velocity", (-e / 0.25).exp());
    r.insert(
        "track_yaw",
        (-(cmd[2] - s.get("omega", 2)).powi(2) / 0.25).exp(),
    );
    r.insert(
        "upright",
        (-(s.get("g", 0).powi(2) + s.get("g", 1).powi(2)) / 0.1).exp(),
    );
    let rate: Vec<f64> = (0..10).map(|j| a[j] - m.a[j]).collect();
    r.insert("action_rate", sq_sum(&rate));
    r.insert("termination", s.get("failed", 0));
    r
}

/// erf by its Taylor series and continued fraction, written out here.
fn erf(x: f64) -> f64 {
    let a = x.abs();
    let v = if a < 3.0 {
        let (mut term, mut sum, mut n) = (a, a, 0.0);
        while term.abs() > 1e-18 {
            n += 1.0;
            term *= -a * a / n;
            sum += term / (2.0 * n + 1.0);
        }
        sum * 2.0 / PI.sqrt()
    } else {
        let mut cf = 0.0;
        for k in (1..80).rev() {
            cf = (k as f64 / 2.0) / (a + cf);
        }
        1.0 - (-a * a).exp() / PI.sqrt() / (a + cf)
    };
    v.copysign(x)
}

type Formula = fn(&S, &mut Memory) -> HashMap<&'static str, f64>;

/// Runs the spec's evaluator and the formulas side by side; every term of
/// every env must agree at every step.
fn compare(path: &str, formulas: Formula) {
    compare_in(path, None, |_, _| {}, formulas);
}

/// [`compare`] for the spec's own robot, its `shape` terms in `shaping`'s
/// form, each random batch made consistent by `fix` (as the env makes it).
fn compare_in(
    path: &str,
    shaping: Option<Shaping>,
    fix: fn(&Schema, &mut SignalBatch),
    formulas: Formula,
) {
    let options = CompileOptions {
        shaping,
        weight_scales: vec![],
    };
    let compiled =
        compile_with(&RobotLoader, Path::new(path), &options).unwrap_or_else(|f| panic!("{f}"));
    assert!(
        compiled.warnings.is_empty(),
        "{}",
        compiled.render_warnings(false)
    );
    let program = &compiled.program;
    let schema = compiled.checked.schema.clone();
    let n_joints = schema.joints.len();
    let mut evaluator = Evaluator::new(program, &schema, N_ENVS).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let batch_of = |rng: &mut ChaCha8Rng, done_rate| {
        let mut b = random_batch_of(&schema, rng, N_ENVS, done_rate);
        fix(&schema, &mut b);
        b
    };
    let first = batch_of(&mut rng, 0.0);
    evaluator.reset_all(&first);
    let mut memory = vec![Memory::fresh(n_joints); N_ENVS];
    let done = schema.lookup("done").unwrap();
    let mut checked = 0;
    for step in 0..STEPS {
        let batch = batch_of(&mut rng, 0.1);
        let got = evaluator.eval(&batch);
        for e in 0..N_ENVS {
            let s = S {
                schema: &schema,
                b: &batch,
                e,
            };
            let want = formulas(&s, &mut memory[e]);
            let dt = s.get("dt", 0);
            for (t, (meta, def)) in program.terms().iter().zip(program.term_defs()).enumerate() {
                let f = want
                    .get(meta.name.as_str())
                    .unwrap_or_else(|| panic!("no formula for `{}`", meta.name));
                let want = def.weight * dt * f;
                let got = got.terms[t * N_ENVS + e] as f64;
                assert!(
                    (got - want).abs() <= 3e-5 * (want.abs() + def.weight.abs() * dt),
                    "{path} step {step} env {e} term {}: {got} vs {want}",
                    meta.name
                );
                checked += 1;
            }
            memory[e].a = s.vec("a");
            memory[e].qd = s.vec("qd");
        }
        // Ended episodes restart: the evaluator's state and the formulas' memory.
        let ended: Vec<usize> = (0..N_ENVS)
            .filter(|&e| batch.get(done, 0, e) != 0.0)
            .collect();
        for &e in &ended {
            memory[e] = Memory::fresh(n_joints);
        }
        let fresh = batch_of(&mut rng, 0.0);
        evaluator.reset(&ended, &fresh);
    }
    assert_eq!(checked, STEPS * N_ENVS * program.terms().len());
}

#[test]
fn legged_gym_terms_equal_their_formulas() {
    compare("examples/legged_gym.reward", legged_gym);
}

#[test]
fn isaaclab_humanoid_terms_equal_their_formulas() {
    compare("examples/isaaclab_humanoid.reward", isaaclab);
}

#[test]
fn periodic_biped_terms_equal_their_formulas() {
    compare("examples/periodic_biped.reward", periodic);
}

/// The G1's two feet (bodies `L.ankle_roll`, `R.ankle_roll`) and its hip
/// roll and yaw joints, by label.
fn g1_parts(schema: &Schema) -> ([usize; 2], Vec<usize>) {
    let body = |label: &str| {
        let found = schema
            .bodies
            .iter()
            .position(|b| Schema::part_label(b) == label);
        found.unwrap_or_else(|| panic!("no body {label}"))
    };
    let mut hips = schema.joints_named("hip_roll");
    hips.extend(schema.joints_named("hip_yaw"));
    hips.sort();
    ([body("L.ankle_roll"), body("R.ankle_roll")], hips)
}

/// The env's `contact`: each foot's vertical force above 1 N.
fn g1_contacts(schema: &Schema, b: &mut SignalBatch) {
    let (feet, _) = g1_parts(schema);
    let (force, contact) = (
        schema.lookup("force").unwrap(),
        schema.lookup("contact").unwrap(),
    );
    for e in 0..b.n_envs() {
        for (f, &body) in feet.iter().enumerate() {
            let touching = b.get(force, body * 3 + 2, e) > 1.0;
            b.set(contact, f, e, f32::from(u8::from(touching)));
        }
    }
}

/// unitree_rl_gym's G1 terms (g1_env.py over legged_robot.py) for one env.
fn g1(s: &S, m: &mut Memory) -> HashMap<&'static str, f64> {
    let (feet, hips) = g1_parts(s.schema);
    let (q, qd, a, tau) = (s.vec("q"), s.vec("qd"), s.vec("a"), s.vec("tau"));
    let (lo, hi) = (s.vec("q_lo"), s.vec("q_hi"));
    let (dt, cmd) = (s.get("dt", 0), s.vec("cmd"));
    let n = q.len();
    let mut r = HashMap::new();
    let e = (cmd[0] - s.get("v", 0)).powi(2) + (cmd[1] - s.get("v", 1)).powi(2);
    r.insert("tracking_lin_vel", (-e / 0.25).exp());
    let yaw_error = (cmd[2] - s.get("omega", 2)).powi(2);
    r.insert("tracking_ang_vel", (-yaw_error / 0.25).exp());
    r.insert("lin_vel_z", s.get("v", 2).powi(2));
    let tilt = s.get("omega", 0).powi(2) + s.get("omega", 1).powi(2);
    r.insert("ang_vel_xy", tilt);
    r.insert("orientation", s.get("g", 0).powi(2) + s.get("g", 1).powi(2));
    r.insert("base_height", (s.get("z", 0) - 0.78).powi(2));
    let acc: Vec<f64> = (0..n).map(|j| (m.qd[j] - qd[j]) / dt).collect();
    r.insert("dof_acc", sq_sum(&acc));
    r.insert("dof_vel", sq_sum(&qd));
    r.insert("torques", sq_sum(&tau));
    let rate: Vec<f64> = (0..n).map(|j| m.a[j] - a[j]).collect();
    r.insert("action_rate", sq_sum(&rate));
    let mut out_of_limits = 0.0;
    for j in 0..n {
        let (mid, range) = ((lo[j] + hi[j]) / 2.0, hi[j] - lo[j]);
        let (soft_lo, soft_hi) = (mid - 0.5 * range * 0.9, mid + 0.5 * range * 0.9);
        out_of_limits += (soft_lo - q[j]).max(0.0) + (q[j] - soft_hi).max(0.0);
    }
    r.insert("dof_pos_limits", out_of_limits);
    r.insert("alive", 1.0);
    r.insert("hip_pos", hips.iter().map(|&j| q[j] * q[j]).sum());
    let phase = s.get("phase", 0);
    let leg_phase = [phase, (phase + 0.5) % 1.0];
    let (mut no_vel, mut swing, mut pattern) = (0.0, 0.0, 0.0);
    for f in 0..2 {
        let force = s.force(feet[f]);
        let touching = norm(&force) > 1.0;
        let v = [0, 1, 2].map(|k| s.get("foot_vel", f * 3 + k));
        if touching {
            no_vel += sq_sum(&v);
        } else {
            swing += (s.get("foot_pos", f * 3 + 2) - 0.08).powi(2);
        }
        let stance = leg_phase[f] < 0.55;
        if (force[2] > 1.0) == stance {
            pattern += 1.0;
        }
    }
    r.insert("contact_no_vel", no_vel);
    r.insert("feet_swing_height", swing);
    r.insert("contact", pattern);
    r
}

/// The index of the part labelled `label` (`L.knee`) among `parts`.
fn part(parts: &[pbrsc_schema::PartName], label: &str) -> usize {
    let found = parts.iter().position(|p| Schema::part_label(p) == label);
    found.unwrap_or_else(|| panic!("no part {label}"))
}

/// `exp(-100 |clamp(d - lo, -0.5, 0)|)` and the same above `hi`, averaged (XBot's distance terms).
fn xbot_gap(d: f64, lo: f64, hi: f64) -> f64 {
    ((-100.0 * (d - lo).clamp(-0.5, 0.0).abs()).exp()
        + (-100.0 * (d - hi).clamp(0.0, 0.5).abs()).exp())
        / 2.0
}

/// XBot's gait state at one step: feet, knees, the stance mask of
/// `_get_gait_phase` and the 5 N contact mask.
struct Gait {
    feet: [usize; 2],
    knees: [usize; 2],
    sine: f64,
    double: bool,
    stance: [bool; 2],
    c: [bool; 2],
}

impl Gait {
    fn of(s: &S) -> Gait {
        let bodies = &s.schema.bodies;
        let feet = [part(bodies, "L.ankle_roll"), part(bodies, "R.ankle_roll")];
        let sine = (2.0 * PI * s.get("phase", 0)).sin();
        let double = sine.abs() < 0.1;
        Gait {
            feet,
            knees: [part(bodies, "L.knee"), part(bodies, "R.knee")],
            sine,
            double,
            stance: [sine >= 0.0 || double, sine < 0.0 || double],
            c: feet.map(|f| s.force(f)[2] > 5.0),
        }
    }
}

type Terms = HashMap<&'static str, f64>;

/// humanoid-gym's XBot-L terms (humanoid_env.py, XBotLFreeEnv) for one env
/// of the G1, with the port's resets (examples/xbot_g1.reward's header).
fn xbot(s: &S, m: &mut Memory) -> Terms {
    let gait = Gait::of(s);
    let mut r = HashMap::new();
    xbot_reference(s, m, &gait, &mut r);
    xbot_feet(s, m, &gait, &mut r);
    xbot_tracking(s, &mut r);
    xbot_posture(s, m, &gait, &mut r);
    xbot_effort(s, m, &mut r);
    r
}

/// joint_pos, against the last step's reference.
fn xbot_reference(s: &S, m: &mut Memory, gait: &Gait, r: &mut Terms) {
    let (joints, q) = (&s.schema.joints, s.vec("q"));
    let (sine, double) = (gait.sine, gait.double);
    // joint_pos against the last step's reference.
    let swing_joints = ["hip_pitch", "knee", "ankle_pitch"];
    let mut err2 = 0.0;
    for (side, offset) in [("L", 0), ("R", 3)] {
        for (k, kind) in swing_joints.iter().enumerate() {
            let j = part(joints, &format!("{side}.{kind}"));
            err2 += (q[j] - m.reference[offset + k]).powi(2);
        }
        for kind in ["hip_roll", "hip_yaw", "ankle_roll"] {
            err2 += q[part(joints, &format!("{side}.{kind}"))].powi(2);
        }
    }
    let d = err2.sqrt();
    r.insert("joint_pos", (-2.0 * d).exp() - 0.2 * d.clamp(0.0, 0.5));
    let k1 = if double { 0.0 } else { 0.17 };
    let (sl, sr) = (sine.min(0.0), sine.max(0.0));
    m.reference = [
        k1 * sl,
        2.0 * k1 * sl,
        k1 * sl,
        k1 * sr,
        2.0 * k1 * sr,
        k1 * sr,
    ];
}

/// The feet: clearance, contact pattern, air time, slip, distances, forces.
fn xbot_feet(s: &S, m: &mut Memory, gait: &Gait, r: &mut Terms) {
    let (feet, knees, stance, c) = (gait.feet, gait.knees, gait.stance, gait.c);
    let dt = s.get("dt", 0);
    let pos = |b: usize, k: usize| s.get("body_pos", b * 3 + k);
    // feet_clearance: lift since the last contact step.
    let z = feet.map(|f| pos(f, 2) - 0.05);
    let last_z = m.foot_z.unwrap_or(z);
    let mut clearance = 0.0;
    for f in 0..2 {
        let lift = m.lift[f] + z[f] - last_z[f];
        if (lift - 0.06).abs() < 0.01 && !stance[f] {
            clearance += 1.0;
        }
        m.lift[f] = if c[f] { 0.0 } else { lift };
    }
    m.foot_z = Some(z);
    r.insert("feet_clearance", clearance);
    let number: f64 = (0..2)
        .map(|f| if c[f] == stance[f] { 1.0 } else { -0.3 })
        .sum();
    r.insert("feet_contact_number", number / 2.0);
    let mut air_reward = 0.0;
    for f in 0..2 {
        let filtered = c[f] || stance[f] || m.xbot_contact[f];
        let first = m.xbot_air[f] > 0.0 && filtered;
        m.xbot_air[f] += dt;
        if first {
            air_reward += m.xbot_air[f].clamp(0.0, 0.5);
        }
        if filtered {
            m.xbot_air[f] = 0.0;
        }
    }
    m.xbot_contact = c;
    r.insert("feet_air_time", air_reward);
    let slip: f64 = (0..2)
        .filter(|&f| c[f])
        .map(|f| norm(&[0, 1].map(|k| s.get("body_vel", feet[f] * 3 + k))).sqrt())
        .sum();
    r.insert("foot_slip", slip);
    let xy_gap = |[b0, b1]: [usize; 2]| {
        ((pos(b0, 0) - pos(b1, 0)).powi(2) + (pos(b0, 1) - pos(b1, 1)).powi(2)).sqrt()
    };
    r.insert("feet_distance", xbot_gap(xy_gap(feet), 0.2, 0.5));
    r.insert("knee_distance", xbot_gap(xy_gap(knees), 0.2, 0.25));
    let excess: f64 = feet
        .iter()
        .map(|&f| (norm(&s.force(f)) - 700.0).clamp(0.0, 400.0))
        .sum();
    r.insert("feet_contact_forces", excess);
}

/// The velocity terms.
fn xbot_tracking(s: &S, r: &mut Terms) {
    let cmd = s.vec("cmd");
    let (v, w) = (s.vec("v"), s.vec("omega"));
    let lin2 = (cmd[0] - v[0]).powi(2) + (cmd[1] - v[1]).powi(2);
    r.insert("tracking_lin_vel", (-5.0 * lin2).exp());
    r.insert("tracking_ang_vel", (-5.0 * (cmd[2] - w[2]).powi(2)).exp());
    let mismatch_exp = ((-10.0 * v[2] * v[2]).exp() + (-5.0 * norm(&w[..2])).exp()) / 2.0;
    r.insert("vel_mismatch_exp", mismatch_exp);
    let (speed, want) = (v[0].abs(), cmd[0].abs());
    let mut low = if speed < 0.5 * want {
        -1.0
    } else if speed > 1.2 * want {
        0.0
    } else {
        1.2
    };
    if sign(v[0]) != sign(cmd[0]) {
        low = -2.0;
    }
    r.insert("low_speed", if want > 0.1 { low } else { 0.0 });
    let (e_lin, e_ang) = (lin2.sqrt(), (cmd[2] - w[2]).abs());
    let hard = ((-10.0 * e_lin).exp() + (-10.0 * e_ang).exp()) / 2.0 - 0.2 * (e_lin + e_ang);
    r.insert("track_vel_hard", hard);
}

/// Posture: hip deviation, orientation, base height and acceleration.
fn xbot_posture(s: &S, m: &mut Memory, gait: &Gait, r: &mut Terms) {
    let (joints, q, q0) = (&s.schema.joints, s.vec("q"), s.vec("q_default"));
    let (feet, stance) = (gait.feet, gait.stance);
    let pos = |b: usize, k: usize| s.get("body_pos", b * 3 + k);
    let e: Vec<f64> = (0..q.len()).map(|j| q[j] - q0[j]).collect();
    let hip = |side: &str| {
        let (roll, yaw) = (
            part(joints, &format!("{side}.hip_roll")),
            part(joints, &format!("{side}.hip_yaw")),
        );
        (e[roll].powi(2) + e[yaw].powi(2)).sqrt()
    };
    let deviation = (hip("L") + hip("R") - 0.1).clamp(0.0, 50.0);
    r.insert(
        "default_joint_pos",
        (-100.0 * deviation).exp() - 0.01 * norm(&e),
    );
    let (roll, pitch) = (s.get("rpy", 0), s.get("rpy", 1));
    let g = s.vec("g");
    let orientation =
        ((-10.0 * (roll.abs() + pitch.abs())).exp() + (-20.0 * norm(&g[..2])).exp()) / 2.0;
    r.insert("orientation", orientation);
    let standing: Vec<usize> = (0..2).filter(|&f| stance[f]).collect();
    let feet_z = standing.iter().map(|&f| pos(feet[f], 2)).sum::<f64>() / standing.len() as f64;
    let h = s.get("z", 0) - (feet_z - 0.05);
    r.insert("base_height", (-100.0 * (h - 0.89).abs()).exp());
    let (vw, ww) = (s.vec("v_world"), s.vec("omega_world"));
    let acc2: f64 = (0..3)
        .map(|k| (m.v_world[k] - vw[k]).powi(2) + (m.omega_world[k] - ww[k]).powi(2))
        .sum();
    r.insert("base_acc", (-3.0 * acc2.sqrt()).exp());
    m.v_world = [vw[0], vw[1], vw[2]];
    m.omega_world = [ww[0], ww[1], ww[2]];
}

/// Effort: action smoothness, torques, joint velocity and acceleration, collision.
fn xbot_effort(s: &S, m: &mut Memory, r: &mut Terms) {
    let (qd, a, tau, dt) = (s.vec("qd"), s.vec("a"), s.vec("tau"), s.get("dt", 0));
    let pelvis = part(&s.schema.bodies, "pelvis");
    let n = a.len();
    let first: f64 = (0..n).map(|j| (a[j] - m.a[j]).powi(2)).sum();
    let second: f64 = (0..n)
        .map(|j| (a[j] - 2.0 * m.a[j] + m.a2[j]).powi(2))
        .sum();
    let size: f64 = a.iter().map(|x| x.abs()).sum();
    r.insert("action_smoothness", first + second + 0.05 * size);
    m.a2 = m.a.clone();
    r.insert("torques", sq_sum(&tau));
    r.insert("dof_vel", sq_sum(&qd));
    let acc: Vec<f64> = (0..n).map(|j| (m.qd[j] - qd[j]) / dt).collect();
    r.insert("dof_acc", sq_sum(&acc));
    r.insert(
        "collision",
        f64::from(u8::from(norm(&s.force(pelvis)) > 0.1)),
    );
}

/// -1, 0 or 1, as torch.sign.
fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

#[test]
fn xbot_terms_on_the_g1_equal_humanoid_gyms_formulas() {
    compare_in("examples/xbot_g1.reward", None, |_, _| {}, xbot);
}

#[test]
fn g1_walk_terms_equal_unitree_rl_gyms_formulas() {
    // The direct form: unitree_rl_gym's reward, base_height a reward term.
    compare_in(
        "examples/g1_walk.reward",
        Some(Shaping::Direct),
        g1_contacts,
        g1,
    );
}

#[test]
fn the_air_time_reward_pays_on_first_contact_after_a_flight() {
    // A hand-made trajectory of one env: the left foot lifts for 3 steps and
    // lands; the right stays down. legged_gym pays (air time - 0.5 s) on
    // landing.
    let compiled = compile_file(
        Path::new("examples/legged_gym.reward"),
        &CompileOptions::default(),
    )
    .unwrap();
    let program = &compiled.program;
    let schema = humanoid();
    let mut evaluator = Evaluator::new(program, &schema, 1).unwrap();
    let t = program
        .terms()
        .iter()
        .position(|m| m.name == "feet_air_time")
        .unwrap();
    let weight = program.term_defs()[t].weight;
    let (force, dt, cmd) = (
        schema.lookup("force").unwrap(),
        schema.lookup("dt").unwrap(),
        schema.lookup("cmd").unwrap(),
    );
    let mut batch = SignalBatch::new(&schema, 1);
    batch.set(dt, 0, 0, 0.02);
    batch.set(cmd, 0, 0, 1.0);
    evaluator.reset_all(&batch);
    let left_down = [true, false, false, false, true, true];
    let mut paid = Vec::new();
    for &down in &left_down {
        batch.set(force, 5 * 3 + 2, 0, if down { 200.0 } else { 0.0 });
        batch.set(force, 10 * 3 + 2, 0, 200.0);
        let r = evaluator.eval(&batch).terms[t] as f64 / (weight * 0.02);
        paid.push(r);
    }
    // The lift-off step is still filtered by the last step's contact, so the
    // timer counts the two steps in the air and the landing step: 0.06 s.
    let want = [0.0, 0.0, 0.0, 0.0, 0.06 - 0.5, 0.0];
    for (got, want) in paid.iter().zip(want) {
        assert!((got - want).abs() < 1e-5, "{paid:?}");
    }
}

#[test]
fn a_saved_state_resumes_the_timers_exactly() {
    let compiled = compile_file(
        Path::new("examples/isaaclab_humanoid.reward"),
        &CompileOptions::default(),
    )
    .unwrap();
    let schema = humanoid();
    let n = 20;
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let batches: Vec<SignalBatch> = (0..8).map(|_| random_batch(&mut rng, n, 0.0)).collect();
    let mut a = Evaluator::new(&compiled.program, &schema, n).unwrap();
    a.reset_all(&batches[0]);
    for batch in &batches[1..4] {
        a.eval(batch);
    }
    let mut b = Evaluator::new(&compiled.program, &schema, n).unwrap();
    b.load_state(&a.save_state()).unwrap();
    for batch in &batches[4..] {
        let want: Vec<f32> = a.eval(batch).terms.to_vec();
        assert_eq!(b.eval(batch).terms, &want[..]);
    }
}
