//! The ports on the G1's robot file (examples/g1_walk.reward: unitree_rl_gym's
//! G1 reward; examples/xbot_g1.reward: humanoid-gym's XBot-L reward), term
//! by term against f64 formulas of their sources, through ports.rs's
//! comparison on random trajectories with resets.

// Env, foot and joint indices are the subject of these formulas.
#![allow(clippy::needless_range_loop)]

use crate::ports::{Memory, S, compare_in, norm, sq_sum};
use pbrsc_lang::Shaping;
use pbrsc_schema::{Schema, SignalBatch};
use std::collections::HashMap;
use std::f64::consts::PI;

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
