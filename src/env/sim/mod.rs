//! One rapier world holding several robots: PD torques, physics steps, state
//! in and out, contact forces.
//!
//! rapier has no joint-torque input, so a joint torque is applied as a pair of
//! equal and opposite torques on the joint's two bodies (forces plus a lever
//! correction for prismatic joints), which is exactly a generalized force on
//! that joint's DoF and on no other. The PD law is explicit; it is stable at
//! Kd = 5 and 1 kHz because each joint carries its rotor inertia as armature
//! (see ARCHITECTURE.md, "Environment").

mod build;
mod settings;

pub use settings::SimSettings;

pub(crate) use build::to_pose;

use nalgebra::Isometry3;
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};

use crate::env::urdf::{JointKind, RobotModel};
use build::RobotHandles;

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

/// Several robots in one rapier world, stepped together.
#[derive(Serialize, Deserialize)]
pub struct RobotWorld {
    world: PhysicsWorld,
    robots: Vec<RobotHandles>,
    /// Per joint: the joint's axis in the child body's frame.
    axes: Vec<Vector>,
    kinds: Vec<JointKind>,
    /// Per joint: (parent body, child body) indices in the model.
    joint_bodies: Vec<(usize, usize)>,
    /// Base centre of mass in the base frame.
    base_com: Vector,
    n_bodies: usize,
    /// Scratch: wrench per body of the robot being driven.
    #[serde(skip)]
    wrenches: Vec<(Vector, Vector)>,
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
        let com = model.bodies[0].com;
        RobotWorld {
            world,
            robots,
            axes: model
                .joints
                .iter()
                .map(|j| Vector::new(j.axis.x as f32, j.axis.y as f32, j.axis.z as f32))
                .collect(),
            kinds: model.joints.iter().map(|j| j.kind).collect(),
            joint_bodies: model.joints.iter().map(|j| (j.parent, j.child)).collect(),
            base_com: Vector::new(com.x as f32, com.y as f32, com.z as f32),
            n_bodies: model.bodies.len(),
            wrenches: Vec::new(),
        }
    }

    pub fn n_robots(&self) -> usize {
        self.robots.len()
    }

    pub fn n_joints(&self) -> usize {
        self.axes.len()
    }

    pub fn dt(&self) -> f32 {
        self.world.integration_parameters.dt
    }

    fn multibody(&self, robot: usize) -> &Multibody {
        self.world
            .multibody_joints
            .get_multibody(self.robots[robot].multibody)
            .expect("robot multibody exists")
    }

    /// Joint positions and velocities of one robot.
    pub fn joint_state(&self, robot: usize, q: &mut [f32], qd: &mut [f32]) {
        let handles = &self.robots[robot];
        let mb = self.multibody(robot);
        let velocities = mb.generalized_velocity();
        for j in 0..self.axes.len() {
            let link = mb
                .link(handles.body_links[self.joint_bodies[j].1])
                .expect("link");
            let coord = match self.kinds[j] {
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
        let mb = self.multibody(robot);
        let pose = mb.link(0).expect("root link").local_to_world();
        let v = mb.generalized_velocity();
        // The root's generalized velocity is that of the base frame's origin;
        // a fixed base has no DoFs of its own.
        let (origin_vel, angvel) = if Self::base_is_free(mb, self.axes.len()) {
            (Vector::new(v[0], v[1], v[2]), Vector::new(v[3], v[4], v[5]))
        } else {
            (Vector::ZERO, Vector::ZERO)
        };
        let lever = pose.rotation * self.base_com;
        BaseState {
            position: pose.translation,
            rotation: pose.rotation,
            linvel: origin_vel + angvel.cross(lever),
            angvel,
        }
    }

    fn base_is_free(mb: &Multibody, n_joints: usize) -> bool {
        mb.ndofs() == n_joints + 6
    }

    /// World poses of every body of one robot, in model order.
    pub fn body_poses(&self, robot: usize, out: &mut Vec<Pose>) {
        let handles = &self.robots[robot];
        let mb = self.multibody(robot);
        out.clear();
        out.extend(
            handles
                .body_links
                .iter()
                .map(|&l| *mb.link(l).expect("link").local_to_world()),
        );
    }

    /// Puts a robot in `state`: base pose and velocity, joint positions and velocities.
    pub fn set_state(&mut self, robot: usize, state: &RobotState) {
        let handles = &self.robots[robot];
        let root = handles.bodies[0];
        let mut q_now = vec![0.0; self.axes.len()];
        let mut qd_now = vec![0.0; self.axes.len()];
        self.joint_state(robot, &mut q_now, &mut qd_now);
        let world = &mut self.world;
        let base_pose = Pose::from_parts(state.base.position, state.base.rotation);
        world
            .bodies
            .get_mut(root)
            .expect("root body")
            .set_position(base_pose, true);
        let mb = world
            .multibody_joints
            .get_multibody_mut(handles.multibody)
            .expect("robot multibody exists");
        let n_joints = self.axes.len();
        let dofs: Vec<usize> = (0..n_joints)
            .map(|j| {
                mb.link(handles.body_links[self.joint_bodies[j].1])
                    .expect("link")
                    .assembly_id()
            })
            .collect();
        let mut displacement = vec![0.0; mb.ndofs()];
        for j in 0..n_joints {
            displacement[dofs[j]] = state.q[j] - q_now[j];
        }
        mb.apply_displacements(&displacement);
        mb.forward_kinematics(&world.bodies, true);
        mb.update_rigid_bodies(&mut world.bodies, true);
        let lever = state.base.rotation * self.base_com;
        let origin_vel = state.base.linvel - state.base.angvel.cross(lever);
        let free = Self::base_is_free(mb, n_joints);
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
    pub fn set_base_velocity(&mut self, robot: usize, linvel: Vector, angvel: Vector) {
        if !Self::base_is_free(self.multibody(robot), self.axes.len()) {
            return;
        }
        let rotation = self.base_state(robot).rotation;
        let lever = rotation * self.base_com;
        let origin_vel = linvel - angvel.cross(lever);
        let mb = self
            .world
            .multibody_joints
            .get_multibody_mut(self.robots[robot].multibody)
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
        self.world
            .bodies
            .get_mut(root)
            .expect("root body")
            .set_body_type(body_type, true);
    }

    /// One physics step: PD torques towards `targets` (row-major `n_robots x
    /// n_joints`) computed from the current state, clipped, held through the
    /// step. The applied torques are written to `torques` (same layout).
    pub fn step_pd(&mut self, targets: &[f32], gains: &PdGains, torques: &mut [f32]) {
        let n_joints = self.axes.len();
        let mut q = [0.0f32; 32];
        let mut qd = [0.0f32; 32];
        assert!(n_joints <= q.len(), "at most 32 joints per robot");
        for robot in 0..self.robots.len() {
            self.joint_state(robot, &mut q[..n_joints], &mut qd[..n_joints]);
            let row = robot * n_joints..(robot + 1) * n_joints;
            for (j, (tau, target)) in torques[row.clone()]
                .iter_mut()
                .zip(&targets[row])
                .enumerate()
            {
                let raw = gains.kp[j] * (target - q[j]) - gains.kd[j] * qd[j];
                *tau = raw.clamp(-gains.effort[j], gains.effort[j]);
            }
            self.apply_joint_torques(robot, &torques[robot * n_joints..(robot + 1) * n_joints]);
        }
        self.world.step();
    }

    /// Sets the user forces of a robot's bodies to the wrenches equivalent to `torques`.
    fn apply_joint_torques(&mut self, robot: usize, torques: &[f32]) {
        let mut wrenches = std::mem::take(&mut self.wrenches);
        wrenches.clear();
        wrenches.resize(self.n_bodies, (Vector::ZERO, Vector::ZERO));
        {
            let handles = &self.robots[robot];
            let mb = self.multibody(robot);
            for (j, &tau) in torques.iter().enumerate() {
                let (parent, child) = self.joint_bodies[j];
                let child_pose = mb
                    .link(handles.body_links[child])
                    .expect("link")
                    .local_to_world();
                let axis = child_pose.rotation * self.axes[j];
                match self.kinds[j] {
                    JointKind::Revolute => {
                        wrenches[child].1 += axis * tau;
                        wrenches[parent].1 -= axis * tau;
                    }
                    JointKind::Prismatic => {
                        // Forces at the two centres of mass, plus the torque that
                        // cancels their lever arm on the joints above.
                        let force = axis * tau;
                        let com = |b: usize| self.world.bodies[handles.bodies[b]].center_of_mass();
                        let lever = com(child) - com(parent);
                        wrenches[child].0 += force;
                        wrenches[parent].0 -= force;
                        wrenches[parent].1 -= lever.cross(force);
                    }
                }
            }
        }
        for (b, (force, torque)) in wrenches.iter().enumerate() {
            let rb = self
                .world
                .bodies
                .get_mut(self.robots[robot].bodies[b])
                .expect("body");
            rb.reset_forces(false);
            rb.reset_torques(false);
            rb.add_force(*force, false);
            rb.add_torque(*torque, false);
        }
        self.wrenches = wrenches;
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
