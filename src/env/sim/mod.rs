//! One rapier world holding several robots: PD torques, physics steps, state
//! in and out, contact forces.
//!
//! rapier has no joint-torque input, so a joint torque is applied as a pair of
//! equal and opposite torques on the joint's two bodies (forces plus a lever
//! correction for prismatic joints), which is exactly a generalized force on
//! that joint's DoF and on no other. The PD law is explicit; it is stable at
//! Kd = 5 and 1 kHz because each joint drives enough inertia: its rotor
//! inertia as multibody armature, or with impulse joints the links' own
//! (see ARCHITECTURE.md, "Environment"). The same API serves both joint
//! models ([`JointModel`]); the impulse one's state handling is in `impulse`.

mod build;
mod impulse;
mod settings;

pub use settings::{JointModel, SimSettings};

pub(crate) use build::to_pose;

use nalgebra::Isometry3;
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};

use crate::env::urdf::{JointKind, RobotModel};
use build::{Articulation, RobotHandles};

/// PD gains and limits, one entry per joint.
#[derive(Clone, Debug)]
pub struct PdGains {
    pub kp: Vec<f32>,
    pub kd: Vec<f32>,
    /// Torques are clipped to `[-effort, effort]`.
    pub effort: Vec<f32>,
}

/// The base's state in the world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BaseState {
    /// Position of the base frame's origin.
    pub position: Vector,
    pub rotation: Rotation,
    /// Velocity of the base's centre of mass.
    pub linvel: Vector,
    pub angvel: Vector,
}

/// A robot's full state: what a reset sets.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotState {
    pub base: BaseState,
    pub q: Vec<f32>,
    pub qd: Vec<f32>,
}

/// One joint of the model, in the terms the simulation needs.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct JointKinematics {
    kind: JointKind,
    /// Parent and child body indices in the model.
    parent: usize,
    child: usize,
    /// The joint frame in the parent body's frame (the child's frame at zero).
    origin: Pose,
    /// The joint's axis in the joint frame, which is also the child's frame.
    axis: Vector,
    /// rapier's joint frames on parent and child (x along the axis).
    frame1: Pose,
    frame2: Pose,
    /// Viscous damping (N m s/rad), applied explicitly with impulse joints.
    damping: f32,
}

/// The model's tree: what reading and writing joint states needs.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Kinematics {
    joints: Vec<JointKinematics>,
    /// Per body: centre of mass in the body frame.
    coms: Vec<Vector>,
}

impl Kinematics {
    fn new(model: &RobotModel) -> Self {
        let vector = |v: &nalgebra::Vector3<f64>| Vector::new(v.x as f32, v.y as f32, v.z as f32);
        let joints = model
            .joints
            .iter()
            .enumerate()
            .map(|(j, joint)| {
                let (frame1, frame2) = build::joint_frames(model, j);
                JointKinematics {
                    kind: joint.kind,
                    parent: joint.parent,
                    child: joint.child,
                    origin: to_pose(&joint.origin),
                    axis: vector(&joint.axis),
                    frame1,
                    frame2,
                    damping: joint.damping as f32,
                }
            })
            .collect();
        let coms = model.bodies.iter().map(|b| vector(&b.com)).collect();
        Kinematics { joints, coms }
    }
}

/// Several robots in one rapier world, stepped together.
#[derive(Serialize, Deserialize)]
pub struct RobotWorld {
    world: PhysicsWorld,
    robots: Vec<RobotHandles>,
    kinematics: Kinematics,
    /// Scratch: wrench per body of the robot being driven.
    #[serde(skip)]
    wrenches: Vec<(Vector, Vector)>,
    /// Scratch: world pose per body of the robot being driven.
    #[serde(skip)]
    poses: Vec<Pose>,
}

impl RobotWorld {
    /// A world with `n_robots` copies of `model`, bases at `bases`.
    pub fn new(model: &RobotModel, bases: &[Isometry3<f64>], settings: &SimSettings) -> Self {
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, 0.0, -settings.gravity as f32);
        world.integration_parameters = build::integration_parameters(settings);
        build::add_ground(&mut world, settings);
        let robots = bases
            .iter()
            .map(|base| build::add_robot(&mut world, model, *base, settings))
            .collect();
        RobotWorld {
            world,
            robots,
            kinematics: Kinematics::new(model),
            wrenches: Vec::new(),
            poses: Vec::new(),
        }
    }

    pub fn n_robots(&self) -> usize {
        self.robots.len()
    }

    pub(crate) fn n_joints(&self) -> usize {
        self.kinematics.joints.len()
    }

    pub fn dt(&self) -> f32 {
        self.world.integration_parameters.dt
    }

    /// The robot's multibody and the link id of each body, if it is one.
    fn multibody(&self, robot: usize) -> Option<(&Multibody, &[usize])> {
        match &self.robots[robot].joints {
            Articulation::Multibody {
                multibody,
                body_links,
            } => Some((
                self.world
                    .multibody_joints
                    .get_multibody(*multibody)
                    .expect("robot multibody exists"),
                body_links,
            )),
            Articulation::Impulse(_) => None,
        }
    }

    /// Joint positions and velocities of one robot.
    pub fn joint_state(&self, robot: usize, q: &mut [f32], qd: &mut [f32]) {
        let Some((mb, body_links)) = self.multibody(robot) else {
            let bodies = &self.robots[robot].bodies;
            impulse::joint_state(&self.world.bodies, bodies, &self.kinematics, q, qd);
            return;
        };
        let velocities = mb.generalized_velocity();
        for (j, joint) in self.kinematics.joints.iter().enumerate() {
            let link = mb.link(body_links[joint.child]).expect("link");
            let coord = match joint.kind {
                JointKind::Revolute => 3,
                JointKind::Prismatic => 0,
            };
            q[j] = link.joint().coords()[coord];
            // Read the DoF index each time: it shifts when the base is fixed or freed.
            qd[j] = velocities[link.assembly_id()];
        }
    }

    /// The base's pose and velocity in the world frame.
    pub fn base_state(&self, robot: usize) -> BaseState {
        let Some((mb, _)) = self.multibody(robot) else {
            let base = &self.world.bodies[self.robots[robot].bodies[0]];
            return BaseState {
                position: base.translation(),
                rotation: *base.rotation(),
                linvel: base.linvel(),
                angvel: base.angvel(),
            };
        };
        let pose = mb.link(0).expect("root link").local_to_world();
        let v = mb.generalized_velocity();
        // The root's generalized velocity is that of the base frame's origin;
        // a fixed base has no DoFs of its own.
        let (origin_vel, angvel) = if self.base_is_free(mb) {
            (Vector::new(v[0], v[1], v[2]), Vector::new(v[3], v[4], v[5]))
        } else {
            (Vector::ZERO, Vector::ZERO)
        };
        let lever = pose.rotation * self.kinematics.coms[0];
        BaseState {
            position: pose.translation,
            rotation: pose.rotation,
            linvel: origin_vel + angvel.cross(lever),
            angvel,
        }
    }

    fn base_is_free(&self, mb: &Multibody) -> bool {
        mb.ndofs() == self.n_joints() + 6
    }

    /// The largest opening (m) of any joint of a robot: 0 for a multibody,
    /// whose joints are exact; what the solver left for impulse joints.
    pub fn largest_joint_gap(&self, robot: usize) -> f32 {
        match self.robots[robot].joints {
            Articulation::Multibody { .. } => 0.0,
            Articulation::Impulse(_) => {
                let bodies = &self.robots[robot].bodies;
                impulse::largest_joint_gap(&self.world.bodies, bodies, &self.kinematics)
            }
        }
    }

    /// World poses of every body of one robot, in model order.
    pub fn body_poses(&self, robot: usize, out: &mut Vec<Pose>) {
        out.clear();
        match self.multibody(robot) {
            Some((mb, body_links)) => out.extend(
                (body_links.iter()).map(|&link| *mb.link(link).expect("link").local_to_world()),
            ),
            None => out.extend(
                (self.robots[robot].bodies.iter()).map(|&body| *self.world.bodies[body].position()),
            ),
        }
    }

    /// Puts a robot in `state`: base pose and velocity, joint positions and velocities.
    pub fn set_state(&mut self, robot: usize, state: &RobotState) {
        let base_pose = Pose::from_parts(state.base.position, state.base.rotation);
        if let Articulation::Impulse(joints) = &self.robots[robot].joints {
            let base_velocity = if self.world.bodies[self.robots[robot].bodies[0]].is_dynamic() {
                (state.base.linvel, state.base.angvel)
            } else {
                (Vector::ZERO, Vector::ZERO)
            };
            let (poses, velocities) = impulse::forward_kinematics(
                &self.kinematics,
                base_pose,
                base_velocity,
                &state.q,
                &state.qd,
            );
            let bodies = &self.robots[robot].bodies;
            impulse::set_bodies(&mut self.world, bodies, joints, &poses, &velocities);
            return;
        }
        self.set_multibody_state(robot, base_pose, state);
    }

    fn set_multibody_state(&mut self, robot: usize, base_pose: Pose, state: &RobotState) {
        let n_joints = self.n_joints();
        let mut q_now = vec![0.0; n_joints];
        let mut qd_now = vec![0.0; n_joints];
        self.joint_state(robot, &mut q_now, &mut qd_now);
        let Some((mb, body_links)) = self.multibody(robot) else {
            unreachable!("called for multibody robots only");
        };
        let dofs: Vec<usize> = (self.kinematics.joints.iter())
            .map(|joint| {
                mb.link(body_links[joint.child])
                    .expect("link")
                    .assembly_id()
            })
            .collect();
        let free = self.base_is_free(mb);
        let lever = state.base.rotation * self.kinematics.coms[0];
        let handles = &self.robots[robot];
        let Articulation::Multibody { multibody, .. } = handles.joints else {
            unreachable!("called for multibody robots only");
        };
        let world = &mut self.world;
        (world.bodies.get_mut(handles.bodies[0]))
            .expect("root body")
            .set_position(base_pose, true);
        let mb = world
            .multibody_joints
            .get_multibody_mut(multibody)
            .expect("robot multibody exists");
        let mut displacement = vec![0.0; mb.ndofs()];
        for j in 0..n_joints {
            displacement[dofs[j]] = state.q[j] - q_now[j];
        }
        mb.apply_displacements(&displacement);
        mb.forward_kinematics(&world.bodies, true);
        mb.update_rigid_bodies(&mut world.bodies, true);
        let origin_vel = state.base.linvel - state.base.angvel.cross(lever);
        let mut v = mb.generalized_velocity_mut();
        v.fill(0.0);
        if free {
            for k in 0..3 {
                v[k] = origin_vel[k];
                v[3 + k] = state.base.angvel[k];
            }
        }
        for j in 0..n_joints {
            v[dofs[j]] = state.qd[j];
        }
        for &body in &handles.bodies {
            let rb = world.bodies.get_mut(body).expect("body");
            rb.reset_forces(false);
            rb.reset_torques(false);
        }
    }

    /// Sets the base's world velocity (centre of mass, angular), keeping joint
    /// velocities. A fixed base stays still.
    pub(crate) fn set_base_velocity(&mut self, robot: usize, linvel: Vector, angvel: Vector) {
        let bodies = &self.robots[robot].bodies;
        let Some((mb, _)) = self.multibody(robot) else {
            if self.world.bodies[bodies[0]].is_dynamic() {
                impulse::set_base_velocity(&mut self.world.bodies, bodies, linvel, angvel);
            }
            return;
        };
        if !self.base_is_free(mb) {
            return;
        }
        let rotation = self.base_state(robot).rotation;
        let lever = rotation * self.kinematics.coms[0];
        let origin_vel = linvel - angvel.cross(lever);
        let Articulation::Multibody { multibody, .. } = self.robots[robot].joints else {
            unreachable!("checked above");
        };
        let mb = (self.world.multibody_joints.get_multibody_mut(multibody))
            .expect("robot multibody exists");
        let mut v = mb.generalized_velocity_mut();
        for k in 0..3 {
            v[k] = origin_vel[k];
            v[3 + k] = angvel[k];
        }
    }

    /// Makes a robot's base immovable (or free again), e.g. to test joints alone.
    pub fn set_base_fixed(&mut self, robot: usize, fixed: bool) {
        let root = self.robots[robot].bodies[0];
        let body_type = if fixed {
            RigidBodyType::Fixed
        } else {
            RigidBodyType::Dynamic
        };
        let rb = self.world.bodies.get_mut(root).expect("root body");
        rb.set_body_type(body_type, true);
        if fixed {
            rb.set_linvel(Vector::ZERO, false);
            rb.set_angvel(Vector::ZERO, false);
        }
    }

    /// One physics step: PD torques towards `targets` (row-major `n_robots x
    /// n_joints`) computed from the current state, clipped, held through the
    /// step. The applied torques are written to `torques` (same layout).
    pub fn step_pd(&mut self, targets: &[f32], gains: &PdGains, torques: &mut [f32]) {
        let n_joints = self.n_joints();
        let mut q = [0.0f32; 32];
        let mut qd = [0.0f32; 32];
        let mut applied = [0.0f32; 32];
        assert!(n_joints <= q.len(), "at most 32 joints per robot");
        for robot in 0..self.robots.len() {
            self.joint_state(robot, &mut q[..n_joints], &mut qd[..n_joints]);
            let row = robot * n_joints..(robot + 1) * n_joints;
            let impulse = matches!(self.robots[robot].joints, Articulation::Impulse(_));
            for (j, (tau, target)) in torques[row.clone()]
                .iter_mut()
                .zip(&targets[row])
                .enumerate()
            {
                let raw = gains.kp[j] * (target - q[j]) - gains.kd[j] * qd[j];
                *tau = raw.clamp(-gains.effort[j], gains.effort[j]);
                // A multibody applies the joint's own damping itself.
                let damping = if impulse {
                    self.kinematics.joints[j].damping * qd[j]
                } else {
                    0.0
                };
                applied[j] = *tau - damping;
            }
            self.apply_joint_torques(robot, &applied[..n_joints]);
        }
        self.world.step();
    }

    /// Sets the user forces of a robot's bodies to the wrenches equivalent to `torques`.
    fn apply_joint_torques(&mut self, robot: usize, torques: &[f32]) {
        let mut wrenches = std::mem::take(&mut self.wrenches);
        wrenches.clear();
        wrenches.resize(self.kinematics.coms.len(), (Vector::ZERO, Vector::ZERO));
        let mut poses = std::mem::take(&mut self.poses);
        self.body_poses(robot, &mut poses);
        let bodies = &self.robots[robot].bodies;
        for (joint, &tau) in self.kinematics.joints.iter().zip(torques) {
            let (parent, child) = (joint.parent, joint.child);
            let axis = poses[child].rotation * joint.axis;
            match joint.kind {
                JointKind::Revolute => {
                    wrenches[child].1 += axis * tau;
                    wrenches[parent].1 -= axis * tau;
                }
                JointKind::Prismatic => {
                    // Forces at the two centres of mass, plus the torque that
                    // cancels their lever arm on the joints above.
                    let force = axis * tau;
                    let com = |b: usize| self.world.bodies[bodies[b]].center_of_mass();
                    let lever = com(child) - com(parent);
                    wrenches[child].0 += force;
                    wrenches[parent].0 -= force;
                    wrenches[parent].1 -= lever.cross(force);
                }
            }
        }
        for (b, (force, torque)) in wrenches.iter().enumerate() {
            let rb = self.world.bodies.get_mut(bodies[b]).expect("body");
            rb.reset_forces(false);
            rb.reset_torques(false);
            rb.add_force(*force, false);
            rb.add_torque(*torque, false);
        }
        self.wrenches = wrenches;
        self.poses = poses;
    }

    /// Centre-of-mass position and linear velocity (world frame) of each body
    /// of a robot, in model order. (The engine seam's `body_velocities`
    /// serves the same reading.)
    pub fn body_centres(&self, robot: usize, positions: &mut [Vector], velocities: &mut [Vector]) {
        for (b, &handle) in self.robots[robot].bodies.iter().enumerate() {
            let body = &self.world.bodies[handle];
            positions[b] = body.position() * self.kinematics.coms[b];
            velocities[b] = body.linvel();
        }
    }

    /// Net contact force (N, world frame) on each body of a robot during the last
    /// physics step, from the normal impulses of its contacts. Written to `out`.
    pub fn contact_forces(&self, robot: usize, out: &mut [Vector]) {
        out.fill(Vector::ZERO);
        let inv_dt = 1.0 / self.world.integration_parameters.dt;
        for &(collider, body) in &self.robots[robot].colliders {
            for pair in self.world.narrow_phase.contact_pairs_with(collider) {
                // The impulse pushes collider2 away from collider1 along the normal.
                let impulse = pair.total_impulse();
                let on_this = if pair.collider2 == collider {
                    impulse
                } else {
                    -impulse
                };
                out[body] += on_this * inv_dt;
            }
        }
    }
}
