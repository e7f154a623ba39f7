//! The simulation on its own: gravity, PD tracking with the base pinned,
//! contact forces, and the faster physics setting tracking the reference one.

use nalgebra::{Isometry3, Translation3};
use pbrsc::env::humanoid::MIT_HUMANOID_URDF;
use pbrsc::env::sim::{BaseState, PdGains, RobotState, RobotWorld, SimSettings};
use pbrsc::env::urdf::{RobotModel, parse_urdf};
use rapier3d::prelude::{Rotation, Vector};

fn model() -> RobotModel {
    parse_urdf(MIT_HUMANOID_URDF).unwrap()
}

fn base_at(z: f64) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(0.0, 0.0, z), Default::default())
}

fn gains(kp: f32, kd: f32, model: &RobotModel) -> PdGains {
    let n = model.joints.len();
    PdGains {
        kp: vec![kp; n],
        kd: vec![kd; n],
        effort: model.joints.iter().map(|j| j.effort as f32).collect(),
    }
}

#[test]
fn a_free_falling_robot_follows_gravity() {
    let model = model();
    let mut world = RobotWorld::new(&model, &[base_at(5.0)], &SimSettings::default());
    let limp = gains(0.0, 0.0, &model);
    let mut torques = vec![0.0; 10];
    let steps = 500;
    for _ in 0..steps {
        world.step_pd(&[0.0; 10], &limp, &mut torques);
    }
    let t = steps as f32 * world.dt();
    let base = world.base_state(0);
    // The whole robot falls together: the base's centre of mass has v = -g t.
    assert!(
        (base.linvel.z + 9.81 * t).abs() < 0.02,
        "vz {} after {t} s",
        base.linvel.z
    );
    assert!(base.linvel.x.abs() < 1e-3 && base.linvel.y.abs() < 1e-3);
    let drop = 5.0 - base.position.z;
    assert!(
        (drop - 0.5 * 9.81 * t * t).abs() < 0.02,
        "dropped {drop} m in {t} s"
    );
    assert!(torques.iter().all(|&tau| tau == 0.0));
}

/// Joint trajectories of a pinned robot driven to `targets` for `steps` steps.
fn pinned_response(settings: &SimSettings, targets: &[f32], seconds: f32) -> Vec<Vec<f32>> {
    let model = model();
    let mut world = RobotWorld::new(&model, &[base_at(1.5)], settings);
    world.set_base_fixed(0, true);
    let pd = gains(30.0, 5.0, &model);
    let mut torques = vec![0.0; 10];
    let (mut q, mut qd) = (vec![0.0; 10], vec![0.0; 10]);
    let steps = (seconds / world.dt()).round() as usize;
    let mut trajectory = Vec::new();
    for step in 0..steps {
        world.step_pd(targets, &pd, &mut torques);
        // Sample every 10 ms whatever the time step.
        let elapsed_ms = ((step + 1) as f32 * world.dt() * 1000.0).round() as usize;
        if elapsed_ms.is_multiple_of(10) {
            world.joint_state(0, &mut q, &mut qd);
            trajectory.push(q.clone());
        }
    }
    trajectory
}

const TARGETS: [f32; 10] = [0.2, -0.15, -0.5, 0.9, 0.3, -0.2, 0.15, -0.3, 0.6, -0.4];

#[test]
fn with_the_base_pinned_pd_drives_each_joint_to_its_target() {
    let settings = SimSettings {
        gravity: 0.0,
        ..SimSettings::default()
    };
    let trajectory = pinned_response(&settings, &TARGETS, 2.0);
    let last = trajectory.last().unwrap();
    for j in 0..10 {
        assert!(
            (last[j] - TARGETS[j]).abs() < 0.01,
            "joint {j}: {} vs {}",
            last[j],
            TARGETS[j]
        );
    }
    // The response is damped: no joint overshoots its target by more than 30 %.
    for j in 0..10 {
        let peak = trajectory
            .iter()
            .map(|q| q[j] / TARGETS[j])
            .fold(f32::MIN, f32::max);
        assert!(
            peak < 1.3,
            "joint {j} overshoots to {peak:.2} of its target"
        );
    }
}

#[test]
fn under_gravity_pd_holds_the_legs_near_their_targets() {
    let trajectory = pinned_response(&SimSettings::default(), &TARGETS, 1.5);
    let last = trajectory.last().unwrap();
    for j in 0..10 {
        // Kp = 30 against the weight of the leg below the joint: a small sag.
        assert!(
            (last[j] - TARGETS[j]).abs() < 0.15,
            "joint {j}: {} vs {}",
            last[j],
            TARGETS[j]
        );
    }
}

#[test]
fn the_fast_and_accurate_settings_track_the_reference_step_response() {
    let reference = pinned_response(
        &SimSettings {
            solver_iterations: 4,
            ..SimSettings::default()
        },
        &TARGETS,
        0.5,
    );
    let settings = [
        ("default (1 kHz, 1 iteration)", SimSettings::default()),
        (
            "fast (500 Hz)",
            SimSettings {
                dt: 0.002,
                ..SimSettings::default()
            },
        ),
    ];
    for (name, settings) in settings {
        let trajectory = pinned_response(&settings, &TARGETS, 0.5);
        assert_eq!(trajectory.len(), reference.len(), "{name}");
        let worst = trajectory
            .iter()
            .zip(&reference)
            .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs()))
            .fold(0.0f32, f32::max);
        assert!(
            worst < 0.02,
            "{name}: worst joint deviation {worst:.4} rad from the 4-iteration reference"
        );
    }
}

#[test]
fn a_robot_lying_still_on_the_ground_is_held_up_by_its_contacts() {
    let model = model();
    let mut world = RobotWorld::new(&model, &[base_at(0.75)], &SimSettings::default());
    let stiff = gains(30.0, 5.0, &model);
    let mut torques = vec![0.0; 10];
    // Let it fall and settle with the legs held in the default pose.
    let pose = [0.0, 0.0, -0.2, 0.25, 0.0, 0.0, 0.0, -0.2, 0.25, 0.0];
    for _ in 0..3000 {
        world.step_pd(&pose, &stiff, &mut torques);
    }
    let base = world.base_state(0);
    assert!(
        base.linvel.length() < 0.05,
        "still moving at {:?}",
        base.linvel
    );
    let mut forces = vec![Vector::ZERO; model.bodies.len()];
    world.contact_forces(0, &mut forces);
    let total: Vector = forces.iter().copied().sum();
    let weight = model.total_mass() as f32 * 9.81;
    assert!(
        (total.z - weight).abs() < 0.05 * weight,
        "contacts carry {} N of {weight} N",
        total.z
    );
    assert!(total.z > 0.0, "contact forces push the robot up");
}

#[test]
fn set_state_puts_the_robot_in_the_given_state() {
    let model = model();
    let mut world = RobotWorld::new(
        &model,
        &[base_at(1.0), base_at(1.0)],
        &SimSettings::default(),
    );
    let rotation = Rotation::from_euler(rapier3d::glamx::EulerRot::ZYX, 0.3, -0.1, 0.2);
    let state = RobotState {
        base: BaseState {
            position: Vector::new(0.5, -0.25, 0.8),
            rotation,
            linvel: Vector::new(0.3, -0.2, 0.1),
            angvel: Vector::new(-0.4, 0.25, 0.5),
        },
        q: TARGETS.to_vec(),
        qd: (0..10).map(|j| 0.05 * j as f32 - 0.2).collect(),
    };
    world.set_state(1, &state);
    let base = world.base_state(1);
    assert!((base.position - state.base.position).length() < 1e-5);
    assert!(base.rotation.angle_between(rotation) < 1e-5);
    assert!((base.linvel - state.base.linvel).length() < 1e-5);
    assert!((base.angvel - state.base.angvel).length() < 1e-5);
    let (mut q, mut qd) = (vec![0.0; 10], vec![0.0; 10]);
    world.joint_state(1, &mut q, &mut qd);
    for j in 0..10 {
        assert!(
            (q[j] - state.q[j]).abs() < 1e-5 && (qd[j] - state.qd[j]).abs() < 1e-6,
            "joint {j}"
        );
    }
    // The other robot in the world is untouched.
    assert!((world.base_state(0).position.z - 1.0).abs() < 1e-6);
}

#[test]
fn joint_angles_follow_the_urdf_convention() {
    // Forward kinematics computed here from the model alone: the child frame is
    // the joint origin turned by q about the joint axis (URDF), right-handed.
    let model = model();
    let mut world = RobotWorld::new(&model, &[base_at(1.0)], &SimSettings::default());
    let q: Vec<f32> = TARGETS.to_vec();
    let base = Isometry3::from_parts(
        Translation3::new(0.1, -0.2, 1.1),
        nalgebra::UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3),
    );
    let base_pose = pbrsc_pose(&base);
    world.set_state(
        0,
        &RobotState {
            base: BaseState {
                position: base_pose.translation,
                rotation: base_pose.rotation,
                linvel: Vector::ZERO,
                angvel: Vector::ZERO,
            },
            q: q.clone(),
            qd: vec![0.0; 10],
        },
    );
    let mut expected = vec![base; model.bodies.len()];
    for (b, body) in model.bodies.iter().enumerate().skip(1) {
        let j = body.parent_joint.unwrap();
        let joint = &model.joints[j];
        let turn = nalgebra::UnitQuaternion::from_axis_angle(&joint.axis, q[j] as f64);
        expected[b] =
            expected[joint.parent] * joint.origin * Isometry3::from_parts(Default::default(), turn);
    }
    let mut poses = Vec::new();
    world.body_poses(0, &mut poses);
    for (b, pose) in poses.iter().enumerate() {
        let want = pbrsc_pose(&expected[b]);
        assert!(
            (pose.translation - want.translation).length() < 1e-5,
            "body {b} position"
        );
        assert!(
            pose.rotation.angle_between(want.rotation) < 1e-4,
            "body {b} orientation"
        );
    }
    // A positive knee angle bends the knee backwards: in the thigh's frame the
    // foot goes behind the knee.
    let thigh = model.joints[3].parent;
    let foot = model.joints[4].child;
    let in_thigh_frame = expected[thigh].inverse() * expected[foot];
    assert!(
        in_thigh_frame.translation.x < -0.1,
        "{:?}",
        in_thigh_frame.translation
    );
}

fn pbrsc_pose(iso: &Isometry3<f64>) -> rapier3d::prelude::Pose {
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion();
    rapier3d::prelude::Pose::from_parts(
        Vector::new(t.x as f32, t.y as f32, t.z as f32),
        Rotation::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32),
    )
}
