//! The ported rewards (examples/legged_gym.reward, isaaclab_humanoid.reward,
//! periodic_biped.reward on the MIT Humanoid; the G1's in ports_g1.rs), term by term, against formulas written out here in f64 from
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
pub(crate) struct S<'b> {
    pub(crate) schema: &'b Schema,
    b: &'b SignalBatch,
    e: usize,
}

impl S<'_> {
    pub(crate) fn get(&self, name: &str, c: usize) -> f64 {
        self.b.get(self.schema.lookup(name).unwrap(), c, self.e) as f64
    }

    pub(crate) fn vec(&self, name: &str) -> Vec<f64> {
        let id = self.schema.lookup(name).unwrap();
        (0..self.schema.width(id))
            .map(|c| self.get(name, c))
            .collect()
    }

    pub(crate) fn force(&self, body: usize) -> [f64; 3] {
        [0, 1, 2].map(|k| self.get("force", body * 3 + k))
    }
}

pub(crate) fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

pub(crate) fn sq_sum(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum()
}

/// What the formulas carry from step to step, per env (zero at an episode's start).
#[derive(Clone, Default)]
pub(crate) struct Memory {
    pub(crate) a: Vec<f64>,
    pub(crate) qd: Vec<f64>,
    /// legged_gym: last step's foot contact and the air timer.
    pub(crate) last_contact: [bool; 2],
    pub(crate) lg_air: [f64; 2],
    /// Isaac Lab's contact sensor timers.
    pub(crate) air: [f64; 2],
    pub(crate) contact: [f64; 2],
    /// XBot: the action two steps back, the last step's joint reference
    /// (left then right: hip pitch, knee, ankle pitch), contact mask, air
    /// timer, foot heights and lifts, and base velocities.
    pub(crate) a2: Vec<f64>,
    pub(crate) reference: [f64; 6],
    pub(crate) xbot_contact: [bool; 2],
    pub(crate) xbot_air: [f64; 2],
    pub(crate) foot_z: Option<[f64; 2]>,
    pub(crate) lift: [f64; 2],
    pub(crate) v_world: [f64; 3],
    pub(crate) omega_world: [f64; 3],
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

pub(crate) type Formula = fn(&S, &mut Memory) -> HashMap<&'static str, f64>;

/// Runs the spec's evaluator and the formulas side by side; every term of
/// every env must agree at every step.
fn compare(path: &str, formulas: Formula) {
    compare_in(path, None, |_, _| {}, formulas);
}

/// [`compare`] for the spec's own robot, its `shape` terms in `shaping`'s
/// form, each random batch made consistent by `fix` (as the env makes it).
pub(crate) fn compare_in(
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
