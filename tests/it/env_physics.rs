//! The simulation on its own: gravity, PD tracking with the base pinned,
//! contact forces, and the faster physics setting tracking the reference one.
//! Every test runs with both joint models (multibody and impulse joints).

use nalgebra::{Isometry3, Translation3};
use pbrsc_env::legged::MIT_HUMANOID_URDF;
use pbrsc_sim::urdf::{RobotModel, parse_urdf};
use pbrsc_sim::{BaseState, Engine, PdGains, RobotState, RobotWorld, SimSettings};
use rapier3d::prelude::{Rotation, Vector};

fn model() -> RobotModel {
    parse_urdf(MIT_HUMANOID_URDF).unwrap()
}

const ENGINES: [Engine; 3] = [
    Engine::Articulated,
    Engine::RapierMultibody,
    Engine::RapierImpulse,
];

/// The default physics on `engine`.
fn with(engine: Engine) -> SimSettings {
    SimSettings::default().with_engine(engine)
}

/// The accuracy reference: rapier's multibody at 4 solver iterations.
fn reference() -> SimSettings {
    SimSettings {
        solver_iterations: 4,
        ..with(Engine::RapierMultibody)
    }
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
    for joints in ENGINES {
        free_fall(joints);
    }
}

fn free_fall(joints: Engine) {
    let model = model();
    let mut world = RobotWorld::new(&model, &[base_at(5.0)], &with(joints)).expect("a world");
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
        "{joints:?}: vz {} after {t} s",
        base.linvel.z
    );
    assert!(base.linvel.x.abs() < 1e-3 && base.linvel.y.abs() < 1e-3);
    let drop = 5.0 - base.position.z;
    assert!(
        (drop - 0.5 * 9.81 * t * t).abs() < 0.02,
        "{joints:?}: dropped {drop} m in {t} s"
    );
    assert!(torques.iter().all(|&tau| tau == 0.0));
}

/// Joint trajectories of a pinned robot driven to `targets` for `steps` steps.
fn pinned_response(settings: &SimSettings, targets: &[f32], seconds: f32) -> Vec<Vec<f32>> {
    let model = model();
    let mut world = RobotWorld::new(&model, &[base_at(1.5)], settings).expect("a world");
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

/// Every joint angle in `q` is within `tolerance` (rad) of [`TARGETS`].
fn assert_near_targets(q: &[f32], tolerance: f32, joints: Engine) {
    for j in 0..10 {
        assert!(
            (q[j] - TARGETS[j]).abs() < tolerance,
            "{joints:?} joint {j}: {} vs {}",
            q[j],
            TARGETS[j]
        );
    }
}

#[test]
fn with_the_base_pinned_pd_drives_each_joint_to_its_target() {
    for joints in ENGINES {
        pinned_tracking(joints);
    }
}

fn pinned_tracking(joints: Engine) {
    let settings = SimSettings {
        gravity: 0.0,
        ..with(joints)
    };
    let trajectory = pinned_response(&settings, &TARGETS, 2.0);
    assert_near_targets(trajectory.last().unwrap(), 0.01, joints);
    // The response is damped: no joint overshoots its target by more than 30 %.
    for j in 0..10 {
        let peak = trajectory
            .iter()
            .map(|q| q[j] / TARGETS[j])
            .fold(f32::MIN, f32::max);
        assert!(
            peak < 1.3,
            "{joints:?} joint {j} overshoots to {peak:.2} of its target"
        );
    }
}

#[test]
fn under_gravity_pd_holds_the_legs_near_their_targets() {
    for joints in ENGINES {
        let trajectory = pinned_response(&with(joints), &TARGETS, 1.5);
        // Kp = 30 against the weight of the leg below the joint: a small sag.
        assert_near_targets(trajectory.last().unwrap(), 0.15, joints);
    }
}

#[test]
fn every_engine_tracks_the_reference_step_response() {
    let reference = pinned_response(&reference(), &TARGETS, 0.5);
    let settings = [
        ("articulated (default)", SimSettings::default(), 0.02),
        (
            "rapier multibody, 1 iteration",
            with(Engine::RapierMultibody),
            0.02,
        ),
        (
            "rapier multibody at 500 Hz",
            SimSettings {
                dt: 0.002,
                ..with(Engine::RapierMultibody)
            },
            0.02,
        ),
        // Without the rotor inertia the joints respond sooner.
        ("rapier impulse joints", with(Engine::RapierImpulse), 0.08),
    ];
    for (name, settings, tolerance) in settings {
        let worst = worst_deviation(&pinned_response(&settings, &TARGETS, 0.5), &reference);
        eprintln!("{name}: worst {worst:.4} rad from the reference");
        assert!(
            worst < tolerance,
            "{name}: worst joint deviation {worst:.4} rad from the 4-iteration reference"
        );
    }
}

/// The largest joint-angle difference (rad) between two sampled trajectories.
fn worst_deviation(trajectory: &[Vec<f32>], reference: &[Vec<f32>]) -> f32 {
    assert_eq!(trajectory.len(), reference.len());
    trajectory
        .iter()
        .zip(reference)
        .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs()))
        .fold(0.0f32, f32::max)
}

#[test]
fn impulse_joints_settle_on_the_multibody_step_response() {
    let reference = pinned_response(&with(Engine::RapierMultibody), &TARGETS, 0.5);
    let impulse = pinned_response(&with(Engine::RapierImpulse), &TARGETS, 0.5);
    // The gap of the early response closes as both settle on their targets.
    let settled = worst_deviation(&impulse[40..], &reference[40..]);
    eprintln!("impulse vs multibody after 0.4 s: {settled:.4} rad");
    assert!(settled < 0.025, "after 0.4 s: {settled:.4} rad");
}

#[test]
fn a_robot_lying_still_on_the_ground_is_held_up_by_its_contacts() {
    for joints in ENGINES {
        held_up_by_contacts(joints);
    }
}

fn held_up_by_contacts(joints: Engine) {
    let model = model();
    let mut world = RobotWorld::new(&model, &[base_at(0.75)], &with(joints)).expect("a world");
    let stiff = gains(30.0, 5.0, &model);
    let mut torques = vec![0.0; 10];
    // Let it fall and settle with the legs held in the default pose.
    let pose = [0.0, 0.0, -0.2, 0.25, 0.0, 0.0, 0.0, -0.2, 0.25, 0.0];
    for _ in 0..2500 {
        world.step_pd(&pose, &stiff, &mut torques);
    }
    let settled = world.base_state(0).position;
    for _ in 0..500 {
        world.step_pd(&pose, &stiff, &mut torques);
    }
    let base = world.base_state(0);
    // At rest: no drift over the last half second, no sinking into the ground.
    let drift = (base.position - settled).length();
    assert!(drift < 0.001, "{joints:?}: drifted {drift} m in 0.5 s");
    let depth = deepest_corner(&world, &model);
    eprintln!(
        "{joints:?}: deepest point {:.2} mm below the ground",
        depth * 1000.0
    );
    assert!(depth < 0.001, "{joints:?}: sank {depth} m into the ground");
    assert!(
        base.linvel.length() < 0.05,
        "{joints:?}: still moving at {:?}",
        base.linvel
    );
    let mut forces = vec![Vector::ZERO; model.bodies.len()];
    world.contact_forces(0, &mut forces);
    let total: Vector = forces.iter().copied().sum();
    let weight = model.total_mass() as f32 * 9.81;
    assert!(
        (total.z - weight).abs() < 0.05 * weight,
        "{joints:?}: contacts carry {} N of {weight} N",
        total.z
    );
    assert!(total.z > 0.0, "contact forces push the robot up");
    let gap = world.largest_joint_gap(0);
    match joints {
        Engine::RapierImpulse => assert!(gap < 0.005, "a joint opened by {gap} m"),
        _ => assert_eq!(gap, 0.0, "reduced coordinates: joints are exact"),
    }
}

/// How deep (m) the lowest box corner of a robot is below the ground.
fn deepest_corner(world: &RobotWorld, model: &RobotModel) -> f32 {
    let mut poses = Vec::new();
    world.body_poses(0, &mut poses);
    let mut depth = f32::MIN;
    for (b, body) in model.bodies.iter().enumerate() {
        for shape in &body.shapes {
            let pbrsc_sim::urdf::Geometry::Box { size } = shape.geometry else {
                continue;
            };
            for corner in 0..8 {
                let sign = |bit: usize| if corner & (1 << bit) == 0 { -0.5 } else { 0.5 };
                let local =
                    nalgebra::Point3::new(sign(0) * size[0], sign(1) * size[1], sign(2) * size[2]);
                let p = shape.pose * local;
                let world_point = poses[b] * Vector::new(p.x as f32, p.y as f32, p.z as f32);
                depth = depth.max(-world_point.z);
            }
        }
    }
    depth
}

/// A robot's joint positions and velocities are those of `state`.
fn assert_joints_in(world: &RobotWorld, robot: usize, state: &RobotState, joints: Engine) {
    let n = state.q.len();
    let (mut q, mut qd) = (vec![0.0; n], vec![0.0; n]);
    world.joint_state(robot, &mut q, &mut qd);
    for j in 0..n {
        assert!(
            (q[j] - state.q[j]).abs() < 1e-5 && (qd[j] - state.qd[j]).abs() < 1e-5,
            "{joints:?} joint {j}: q {} vs {}, qd {} vs {}",
            q[j],
            state.q[j],
            qd[j],
            state.qd[j]
        );
    }
}

#[test]
fn set_state_puts_the_robot_in_the_given_state() {
    for joints in ENGINES {
        set_state_round_trip(joints);
    }
}

fn set_state_round_trip(joints: Engine) {
    let model = model();
    let mut world =
        RobotWorld::new(&model, &[base_at(1.0), base_at(1.0)], &with(joints)).expect("a world");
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
    assert_joints_in(&world, 1, &state, joints);
    // The other robot in the world is untouched.
    assert!((world.base_state(0).position.z - 1.0).abs() < 1e-6);
}

#[test]
fn joint_angles_follow_the_urdf_convention() {
    for joints in ENGINES {
        urdf_convention(joints);
    }
}

fn urdf_convention(joints: Engine) {
    // Forward kinematics computed here from the model alone: the child frame is
    // the joint origin turned by q about the joint axis (URDF), right-handed.
    let model = model();
    let mut world = RobotWorld::new(&model, &[base_at(1.0)], &with(joints)).expect("a world");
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
            "{joints:?} body {b} position"
        );
        assert!(
            pose.rotation.angle_between(want.rotation) < 1e-4,
            "{joints:?} body {b} orientation"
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

/// A pinned base with a slider (prismatic along x) carrying an arm (revolute
/// about y): the joint kinds the humanoid lacks.
const SLIDER_ARM_URDF: &str = r#"<robot name="slider_arm">
  <link name="base">
    <inertial><origin xyz="0 0 0"/><mass value="5"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><box size="0.3 0.3 0.1"/></geometry></collision>
  </link>
  <link name="carriage">
    <inertial><origin xyz="0 0 0"/><mass value="1"/><inertia ixx="0.02" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="arm">
    <inertial><origin xyz="0 0 -0.2"/><mass value="0.5"/><inertia ixx="0.03" iyy="0.03" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="slide" type="prismatic">
    <parent link="base"/><child link="carriage"/>
    <origin xyz="0 0 -0.1"/><axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="0.5" effort="200" velocity="5"/>
  </joint>
  <joint name="swing" type="revolute">
    <parent link="carriage"/><child link="arm"/>
    <origin xyz="0 0 -0.05"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="50" velocity="10"/>
  </joint>
</robot>"#;

#[test]
fn prismatic_and_revolute_joints_track_pd_targets_and_take_states() {
    let model = parse_urdf(SLIDER_ARM_URDF).unwrap();
    let targets = [0.2f32, 0.5];
    for joints in ENGINES {
        let settings = SimSettings {
            gravity: 0.0,
            ..with(joints)
        };
        let mut world = RobotWorld::new(&model, &[base_at(2.0)], &settings).expect("a world");
        world.set_base_fixed(0, true);
        let pd = gains(30.0, 5.0, &model);
        let mut torques = vec![0.0; 2];
        // The slider is underdamped (zeta ~0.37): 5 s settles it.
        for _ in 0..5000 {
            world.step_pd(&targets, &pd, &mut torques);
        }
        let (mut q, mut qd) = (vec![0.0; 2], vec![0.0; 2]);
        world.joint_state(0, &mut q, &mut qd);
        for j in 0..2 {
            assert!(
                (q[j] - targets[j]).abs() < 0.01 && qd[j].abs() < 0.01,
                "{joints:?} joint {j}: q {} qd {} (target {})",
                q[j],
                qd[j],
                targets[j]
            );
        }
        // The slider moved the arm along x; the arm turned about y.
        let mut poses = Vec::new();
        world.body_poses(0, &mut poses);
        assert!((poses[1].translation.x - 0.2).abs() < 0.01, "{joints:?}");
        let state = RobotState {
            base: world.base_state(0),
            q: vec![-0.3, 1.2],
            qd: vec![0.4, -0.7],
        };
        world.set_state(0, &state);
        assert_joints_in(&world, 0, &state, joints);
    }
}

/// Total linear momentum and angular momentum about the world origin of a
/// robot, from its bodies' velocities and the model's masses alone.
fn momentum(
    world: &RobotWorld,
    model: &RobotModel,
) -> (nalgebra::Vector3<f64>, nalgebra::Vector3<f64>) {
    let (mut poses, mut velocities) = (Vec::new(), Vec::new());
    world.body_poses(0, &mut poses);
    world.body_velocities(0, &mut velocities);
    let v64 = |v: Vector| nalgebra::Vector3::new(v.x as f64, v.y as f64, v.z as f64);
    let (mut linear, mut angular) = (nalgebra::Vector3::zeros(), nalgebra::Vector3::zeros());
    for (b, body) in model.bodies.iter().enumerate() {
        let rotation = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            poses[b].rotation.w as f64,
            poses[b].rotation.x as f64,
            poses[b].rotation.y as f64,
            poses[b].rotation.z as f64,
        ));
        let lever = rotation * body.com;
        let com = v64(poses[b].translation) + lever;
        let w = v64(velocities[b].angular);
        let v_com = v64(velocities[b].linear) + w.cross(&lever);
        let r = rotation.to_rotation_matrix();
        let inertia = r.matrix() * body.inertia * r.matrix().transpose();
        linear += v_com * body.mass;
        angular += com.cross(&(v_com * body.mass)) + inertia * w;
    }
    (linear, angular)
}

/// How much a free-floating robot's linear and angular momentum change
/// (relative) over 0.5 s of random PD targets, without gravity, at step `dt`.
fn momentum_drift(dt: f64) -> (f64, f64) {
    let model = model();
    let settings = SimSettings {
        gravity: 0.0,
        dt,
        ..SimSettings::default()
    };
    let mut world = RobotWorld::new(&model, &[base_at(5.0)], &settings).expect("a world");
    let rotation = Rotation::from_euler(rapier3d::glamx::EulerRot::ZYX, 0.3, -0.4, 0.2);
    world.set_state(
        0,
        &RobotState {
            base: BaseState {
                position: Vector::new(0.0, 0.0, 5.0),
                rotation,
                linvel: Vector::new(0.4, -0.3, 0.2),
                angvel: Vector::new(0.5, 0.2, -0.6),
            },
            q: TARGETS.to_vec(),
            qd: vec![0.5; 10],
        },
    );
    let (p0, l0) = momentum(&world, &model);
    // Random PD targets held 10 ms each: large internal torques, no external force.
    let pd = gains(30.0, 1.0, &model);
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(9);
    let mut torques = vec![0.0; 10];
    let mut peak = 0.0f32;
    let per_target = (0.01 / dt).round() as usize;
    for _ in 0..50 {
        let targets: Vec<f32> = (0..10)
            .map(|_| rand::Rng::random_range(&mut rng, -1.0..1.0))
            .collect();
        for _ in 0..per_target {
            world.step_pd(&targets, &pd, &mut torques);
            peak = torques.iter().fold(peak, |m, t| m.max(t.abs()));
        }
    }
    assert!(peak > 10.0, "the joints were driven ({peak} N m)");
    let (p1, l1) = momentum(&world, &model);
    ((p1 - p0).norm() / p0.norm(), (l1 - l0).norm() / l0.norm())
}

#[test]
fn a_free_floating_robot_keeps_its_momentum_under_random_joint_torques() {
    // Semi-implicit Euler conserves momentum up to a drift of order dt: small
    // at the study's step, and shrinking with the step (a term that broke
    // conservation would not shrink).
    let (linear, angular) = momentum_drift(0.001);
    let (linear_fine, angular_fine) = momentum_drift(0.00025);
    eprintln!(
        "momentum drift at 1 ms: {linear:.2e} {angular:.2e}; 0.25 ms: {linear_fine:.2e} {angular_fine:.2e}"
    );
    assert!(linear < 0.01 && angular < 0.01, "{linear} {angular}");
    assert!(
        linear_fine < linear / 2.5,
        "linear {linear} -> {linear_fine}"
    );
    assert!(
        angular_fine < angular / 2.5,
        "angular {angular} -> {angular_fine}"
    );
}

/// A box lying on the ground with a carriage on a slider along x inside it:
/// the slider's force pushes the box sideways by reaction.
const BOX_SLIDER_URDF: &str = r#"<robot name="box_slider">
  <link name="box">
    <inertial><origin xyz="0 0 0"/><mass value="10"/><inertia ixx="0.2" iyy="0.2" izz="0.3" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><box size="0.4 0.4 0.1"/></geometry></collision>
  </link>
  <link name="carriage">
    <inertial><origin xyz="0 0 0"/><mass value="10"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="slide" type="prismatic">
    <parent link="box"/><child link="carriage"/>
    <origin xyz="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-2" upper="2" effort="1000" velocity="50"/>
  </joint>
</robot>"#;

/// How far (m) the box slides while the slider pushes with `force` for 0.1 s
/// (before the carriage is far enough out to tip the box), after it settled
/// on ground of friction `mu`.
fn slide_under_push(engine: Engine, mu: f64, force: f32) -> f32 {
    let model = parse_urdf(BOX_SLIDER_URDF).unwrap();
    let settings = SimSettings {
        friction: mu,
        ..with(engine)
    };
    let mut world = RobotWorld::new(&model, &[base_at(0.051)], &settings).expect("a world");
    let mut torques = vec![0.0; 1];
    let hold = PdGains {
        kp: vec![1000.0],
        kd: vec![100.0],
        effort: vec![1000.0],
    };
    for _ in 0..300 {
        world.step_pd(&[0.0], &hold, &mut torques);
    }
    let start = world.base_state(0).position.x;
    // A target far away with a large gain: the torque is the clip, `force`.
    let push = PdGains {
        kp: vec![1.0e5],
        kd: vec![0.0],
        effort: vec![force],
    };
    for _ in 0..100 {
        world.step_pd(&[1.5], &push, &mut torques);
    }
    assert_eq!(torques[0], force);
    let slid = start - world.base_state(0).position.x;
    // The ground's force on the box: the weight up, and friction along +x
    // against the slider's reaction (all of it while held, mu N while sliding).
    let mut forces = vec![Vector::ZERO; 2];
    world.contact_forces(0, &mut forces);
    let weight = 20.0 * 9.81;
    let friction = force.min(mu as f32 * weight);
    assert!(
        (forces[0].z - weight).abs() < 0.05 * weight,
        "{engine:?}: normal force {}",
        forces[0].z
    );
    assert!(
        (forces[0].x - friction).abs() < 0.1 * friction && forces[0].y.abs() < 0.05 * friction,
        "{engine:?}: friction force {:?}, expected {friction} along x",
        forces[0]
    );
    slid
}

#[test]
fn friction_holds_a_push_below_mu_n_and_lets_it_slide_above() {
    let weight = 20.0 * 9.81;
    // The contact forces include friction, world frame (checked inside).
    for engine in ENGINES {
        let mu = 0.5;
        let held = slide_under_push(engine, mu, (0.5 * mu * weight) as f32);
        assert!(
            held.abs() < 0.001,
            "{engine:?}: slid {held} m under half of mu N"
        );
        let slid = slide_under_push(engine, mu, (2.0 * mu * weight) as f32);
        // Above mu N the box accelerates at (F - mu N) / m = 9.8 m/s^2: 0.049 m in 0.1 s.
        assert!(
            slid > 0.04 && slid < 0.06,
            "{engine:?}: slid {slid} m under twice mu N"
        );
    }
}

#[test]
fn added_base_mass_rests_on_the_ground_with_the_rest() {
    let model = parse_urdf(BOX_SLIDER_URDF).unwrap();
    let settings = with(Engine::Articulated);
    let mut world = RobotWorld::new(&model, &[base_at(0.051); 2], &settings).expect("a world");
    assert!(world.set_added_mass(1, 10.0));
    let hold = PdGains {
        kp: vec![1000.0],
        kd: vec![100.0],
        effort: vec![1000.0],
    };
    let mut torques = vec![0.0; 2];
    for _ in 0..500 {
        world.step_pd(&[0.0, 0.0], &hold, &mut torques);
    }
    let mut forces = vec![Vector::ZERO; 2];
    let mut normal = [0.0; 2];
    for (r, n) in normal.iter_mut().enumerate() {
        world.contact_forces(r, &mut forces);
        *n = forces[0].z;
    }
    // 20 kg as the URDF has it; 30 kg with the 10 kg added to the box.
    for (n, mass) in normal.iter().zip([20.0, 30.0]) {
        assert!(
            (n - mass * 9.81).abs() < 0.01 * mass * 9.81,
            "{mass} kg: normal force {n}"
        );
    }
    // The rapier engines cannot: they say so instead of ignoring it.
    let mut rapier =
        RobotWorld::new(&model, &[base_at(0.051)], &with(Engine::RapierMultibody)).unwrap();
    assert!(!rapier.set_added_mass(0, 10.0));
}
