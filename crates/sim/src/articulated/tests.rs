//! Checks of the engine's dynamics against independent computations: the
//! mass matrix against inverse dynamics and against the bodies' kinetic
//! energy, the factorisation against the matrix it factors.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::dynamics::{self, Configuration, Workspace};
use super::model::{BASE_DOFS, Model};
use super::spatial::V3;
const MIT_HUMANOID_URDF: &str = include_str!("../../../../assets/mit_humanoid.urdf");
use crate::urdf::parse_urdf;

fn humanoid() -> Model {
    Model::new(&parse_urdf(MIT_HUMANOID_URDF).unwrap())
}

/// A random configuration and velocity of the humanoid.
fn random_state(model: &Model, rng: &mut ChaCha8Rng, fixed: bool) -> Configuration {
    let axis = V3::new(rng.random(), rng.random(), rng.random()) - V3::repeat(0.5);
    Configuration {
        position: V3::new(0.3, -0.2, 0.9),
        rotation: nalgebra::UnitQuaternion::from_scaled_axis(axis * 2.0),
        q: (0..model.n_joints())
            .map(|_| rng.random_range(-1.0..1.0))
            .collect(),
        v: (0..model.n_dofs)
            .map(|k| {
                if fixed && k < BASE_DOFS {
                    0.0
                } else {
                    rng.random_range(-2.0..2.0)
                }
            })
            .collect(),
        fixed,
    }
}

/// The full symmetric mass matrix (`n x n`) of `config`.
fn mass_matrix(model: &Model, config: &Configuration) -> (Vec<f64>, Workspace) {
    let mut ws = Workspace::new(model);
    dynamics::kinematics(model, &config.state(), &mut ws);
    dynamics::inertias(model, model.bodies[0].mass, &mut ws);
    dynamics::mass_matrix(model, config.fixed, &mut ws);
    let n = model.n_dofs;
    let first = if config.fixed { BASE_DOFS } else { 0 };
    let mut full = vec![0.0; n * n];
    for k in first..n {
        full[k * n + k] = ws.mass[k * n + k];
        for &i in model.ancestors(k, config.fixed) {
            full[k * n + i] = ws.mass[k * n + i];
            full[i * n + k] = ws.mass[k * n + i];
        }
    }
    (full, ws)
}

#[test]
fn the_mass_matrix_equals_inverse_dynamics_column_by_column() {
    let model = humanoid();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for fixed in [false, true] {
        let config = random_state(&model, &mut rng, fixed);
        let (full, mut ws) = mass_matrix(&model, &config);
        let n = model.n_dofs;
        let first = if fixed { BASE_DOFS } else { 0 };
        dynamics::inverse_dynamics(&model, &config.state(), None, 9.81, &mut ws);
        let bias = ws.bias.clone();
        for k in first..n {
            let mut unit = vec![0.0; n];
            unit[k] = 1.0;
            dynamics::inverse_dynamics(&model, &config.state(), Some(&unit), 9.81, &mut ws);
            for i in first..n {
                let armature = if i == k && k >= BASE_DOFS {
                    model.joints.iter().find(|j| j.dof == k).unwrap().armature
                } else {
                    0.0
                };
                let column = ws.bias[i] - bias[i] + armature;
                let entry = full[i * n + k];
                assert!(
                    (column - entry).abs() < 1e-9 * (1.0 + entry.abs()),
                    "fixed {fixed}: M[{i}][{k}] = {entry}, inverse dynamics {column}"
                );
            }
        }
    }
}

#[test]
fn the_kinetic_energy_of_the_mass_matrix_is_that_of_the_bodies() {
    let model = humanoid();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..5 {
        let config = random_state(&model, &mut rng, false);
        let (full, ws) = mass_matrix(&model, &config);
        let n = model.n_dofs;
        let v = &config.v;
        let mut from_matrix = 0.0;
        for i in 0..n {
            for k in 0..n {
                from_matrix += 0.5 * v[i] * full[i * n + k] * v[k];
            }
        }
        // Armature adds the rotors' energy, which no body carries.
        let rotors: f64 = (model.joints.iter())
            .map(|j| 0.5 * j.armature * v[j.dof] * v[j.dof])
            .sum();
        let mut from_bodies = 0.0;
        for (b, body) in model.bodies.iter().enumerate() {
            let r = &ws.rotation[b];
            let com = ws.position[b] + r * body.com;
            let velocity = ws.velocity[b];
            let w = velocity.angular;
            let inertia = r * body.inertia * r.transpose();
            from_bodies += 0.5 * body.mass * velocity.point_velocity(&com).norm_squared()
                + 0.5 * w.dot(&(inertia * w));
        }
        let expected = from_bodies + rotors;
        assert!(
            (from_matrix - expected).abs() < 1e-9 * expected,
            "{from_matrix} vs {expected}"
        );
    }
}

#[test]
fn the_mass_matrix_is_symmetric_positive_definite_and_its_factors_solve_it() {
    let model = humanoid();
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    for fixed in [false, true] {
        let config = random_state(&model, &mut rng, fixed);
        let (full, mut ws) = mass_matrix(&model, &config);
        let n = model.n_dofs;
        let first = if fixed { BASE_DOFS } else { 0 };
        dynamics::factor(&model, fixed, &mut ws.mass);
        // L^T D L with D > 0 is positive definite (and symmetric by construction).
        for k in first..n {
            assert!(ws.mass[k * n + k] > 0.0, "D[{k}] = {}", ws.mass[k * n + k]);
        }
        let b: Vec<f64> = (0..n)
            .map(|k| {
                if k < first {
                    0.0
                } else {
                    rng.random_range(-1.0..1.0)
                }
            })
            .collect();
        let mut x = b.clone();
        dynamics::solve(&model, fixed, &ws.mass, &mut x);
        for i in first..n {
            let mx: f64 = (first..n).map(|k| full[i * n + k] * x[k]).sum();
            assert!((mx - b[i]).abs() < 1e-9, "row {i}: {mx} vs {}", b[i]);
        }
    }
}

#[test]
fn body_rotations_are_orthonormal_so_their_closed_form_quaternions_are_exact() {
    // `body_poses` turns each body's rotation matrix into a quaternion in
    // closed form, which is exact only for an orthonormal matrix; the
    // iterative projection it replaced must give the same rotation.
    let model = humanoid();
    let mut rng = ChaCha8Rng::seed_from_u64(29);
    for _ in 0..20 {
        let config = random_state(&model, &mut rng, false);
        let mut ws = Workspace::new(&model);
        dynamics::kinematics(&model, &config.state(), &mut ws);
        for r in &ws.rotation {
            let drift = (r.transpose() * r - nalgebra::Matrix3::identity())
                .abs()
                .max();
            assert!(drift < 1e-13, "not orthonormal by {drift:e}");
            let closed = nalgebra::UnitQuaternion::from_rotation_matrix(
                &nalgebra::Rotation3::from_matrix_unchecked(*r),
            );
            let projected = nalgebra::UnitQuaternion::from_matrix(r);
            let angle = closed.angle_to(&projected);
            assert!(angle < 1e-12, "the two differ by {angle:e} rad");
        }
    }
}

/// Each lane of a group of four is its own robot's arithmetic: seven robots
/// stepped together (five free, two fixed: groups of four, one and two)
/// end bit for bit where each ends stepped alone, through falls and
/// contacts.
#[test]
fn a_robot_steps_the_same_alone_and_in_a_group() {
    use super::super::{PdGains, Physics, RobotState, SimSettings};
    use super::ArticulatedWorld;
    let urdf = parse_urdf(MIT_HUMANOID_URDF).unwrap();
    let settings = SimSettings::default();
    let bases: Vec<nalgebra::Isometry3<f64>> = (0..7)
        .map(|r| nalgebra::Isometry3::translation(0.1 * r as f64, 0.0, 0.62 + 0.02 * r as f64))
        .collect();
    let mut together = ArticulatedWorld::new(&urdf, &bases, &settings);
    let mut alone: Vec<ArticulatedWorld> = (bases.iter())
        .map(|base| ArticulatedWorld::new(&urdf, &[*base], &settings))
        .collect();
    let nj = together.n_joints();
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    for (r, world) in alone.iter_mut().enumerate() {
        let state = RobotState {
            base: together.base_state(r),
            q: (0..nj).map(|_| rng.random_range(-0.3..0.3)).collect(),
            qd: (0..nj).map(|_| rng.random_range(-1.0..1.0)).collect(),
        };
        together.set_state(r, &state);
        world.set_state(0, &state);
        if r == 2 || r == 5 {
            together.set_base_fixed(r, true);
            world.set_base_fixed(0, true);
        }
    }
    let gains = PdGains {
        kp: vec![30.0; nj],
        kd: vec![5.0; nj],
        effort: vec![60.0; nj],
    };
    let mut torques = vec![0.0; 7 * nj];
    let mut one = vec![0.0; nj];
    let mut contacts = 0;
    for _ in 0..400 {
        let targets: Vec<f32> = (0..7 * nj).map(|_| rng.random_range(-0.5..0.5)).collect();
        together.step_pd(&targets, &gains, &mut torques);
        for (r, world) in alone.iter_mut().enumerate() {
            world.step_pd(&targets[r * nj..(r + 1) * nj], &gains, &mut one);
        }
        let impulses = together.robots.iter().flat_map(|r| &r.impulses);
        contacts += impulses.filter(|i| i[0] != 0.0).count();
    }
    assert!(
        contacts > 1000,
        "only {contacts} contact steps: nothing was tested"
    );
    for (r, world) in alone.iter().enumerate() {
        let (a, b) = (&together.robots[r], &world.robots[0]);
        assert_eq!(format!("{a:?}"), format!("{b:?}"), "robot {r} differs");
    }
}
