//! The robot as the task sees it: its model loaded (the built-in URDF of a
//! named robot, or the robot file's), its joints in the policy's order and
//! named by their labels, per-joint gains, limits, default pose and reset
//! ranges, its feet, and its signal schema.

use nalgebra::Vector3;

use super::config::{EnvConfig, FootPoint};
use super::labels::{matches, resolve};
use crate::EnvError;
use pbrsc_schema::{PartName, RobotParts, Schema, intern, legged};
use pbrsc_sim::PdGains;
use pbrsc_sim::urdf::{LoadOptions, RobotModel, load_urdf_with, parse_urdf};

/// The built-in MIT Humanoid, compiled in so the env needs no files at run time.
pub const MIT_HUMANOID_URDF: &str = include_str!("../../../../assets/mit_humanoid.urdf");

/// The compiled-in URDF of the built-in robot `name`.
fn builtin_urdf(name: &str) -> Option<&'static str> {
    match name {
        "humanoid" => Some(MIT_HUMANOID_URDF),
        _ => None,
    }
}

/// The most bodies a robot may have: the readout keeps their contact forces on the stack.
pub const MAX_BODIES: usize = 64;

/// A robot ready for the task: what its robot file and URDF say, resolved.
#[derive(Clone, Debug)]
pub struct Robot {
    /// The model, its joints in the policy's order.
    pub model: RobotModel,
    pub schema: Schema,
    pub q_default: Vec<f32>,
    pub gains: PdGains,
    pub q_lo: Vec<f32>,
    pub q_hi: Vec<f32>,
    /// Absolute reset ranges of the joints `reset.joint_positions` names.
    pub reset_ranges: Vec<Option<[f32; 2]>>,
    /// The model body of each of the schema's bodies, in schema order.
    pub schema_bodies: Vec<usize>,
    /// The bodies of the feet, in `robot.feet` order.
    pub feet: Vec<usize>,
    /// The point each foot's signals follow, in its body's frame.
    pub foot_points: Vec<Vector3<f64>>,
    /// Bodies whose contact is a failure.
    pub termination_bodies: Vec<usize>,
    /// Joint velocity limits (rad/s or m/s).
    pub qd_max: Vec<f32>,
    pub n_bodies: usize,
}

impl Robot {
    pub fn n_joints(&self) -> usize {
        self.model.joints.len()
    }

    /// The robot as MuJoCo's MJCF: its model, its PD gains and effort limits
    /// as position actuators, `config`'s physics step and ground friction,
    /// the base at its reset height; `solref` MuJoCo's contact time constant
    /// and damping ratio (`None`: MuJoCo's default).
    pub fn mjcf(&self, config: &EnvConfig, solref: Option<[f64; 2]>) -> String {
        let f64s = |v: &[f32]| v.iter().map(|&x| f64::from(x)).collect();
        let options = pbrsc_sim::mjcf::MjcfOptions {
            dt: config.sim.dt,
            friction: config.sim.friction,
            base_height: config.reset.height,
            kp: f64s(&self.gains.kp),
            kd: f64s(&self.gains.kd),
            effort: f64s(&self.gains.effort),
            solref,
        };
        pbrsc_sim::mjcf::write_mjcf(&self.model, &options)
            .expect("a robot's gains have one value per joint")
    }
}

/// The robot's model: the robot file's URDF, or a built-in robot's.
fn load_model(config: &EnvConfig) -> Result<RobotModel, EnvError> {
    let robot = &config.robot;
    Ok(match &robot.urdf {
        Some(path) => {
            let options = LoadOptions {
                package_dirs: (robot.packages.iter())
                    .map(|(name, dir)| (name.clone(), robot.locate(dir)))
                    .collect(),
                ..LoadOptions::default()
            };
            load_urdf_with(&robot.locate(path), &options)?
        }
        None => match builtin_urdf(&robot.name) {
            Some(text) => parse_urdf(text)?,
            None => {
                return Err(EnvError::setting(
                    "robot.name",
                    format!(
                        "`{}` is not a built-in robot (the built-in one is `humanoid`), and \
                         `robot.urdf` names no URDF",
                        robot.name
                    ),
                ));
            }
        },
    })
}

/// Puts the model's joints in the order `robot.joints.order` names them
/// (every actuated joint once); the URDF's order when it names none.
fn reorder_joints(model: &mut RobotModel, order: &[String]) -> Result<(), EnvError> {
    if order.is_empty() {
        return Ok(());
    }
    let names: Vec<&str> = model.joints.iter().map(|j| j.name.as_str()).collect();
    let mut slots = Vec::with_capacity(order.len());
    for name in order {
        let Some(at) = names.iter().position(|n| n == name) else {
            return Err(EnvError::setting(
                "robot.joints.order",
                format!(
                    "`{name}` is not an actuated joint of the URDF (they are {})",
                    names.join(", ")
                ),
            ));
        };
        if slots.contains(&at) {
            return Err(EnvError::setting(
                "robot.joints.order",
                format!("names `{name}` twice"),
            ));
        }
        slots.push(at);
    }
    if slots.len() != names.len() {
        let missing: Vec<&str> = (0..names.len())
            .filter(|j| !slots.contains(j))
            .map(|j| names[j])
            .collect();
        return Err(EnvError::setting(
            "robot.joints.order",
            format!("lacks the actuated joints {}", missing.join(", ")),
        ));
    }
    let old = std::mem::take(&mut model.joints);
    let mut new_index = vec![0; old.len()];
    for (new, &at) in slots.iter().enumerate() {
        new_index[at] = new;
    }
    model.joints = slots.iter().map(|&at| old[at].clone()).collect();
    for body in &mut model.bodies {
        body.parent_joint = body.parent_joint.map(|j| new_index[j]);
    }
    Ok(())
}

/// The bodies in reading order: depth first from the base, each body's
/// children in the URDF's order of their joints (the body order the
/// schema's per-body signals use: the MIT Humanoid's left leg, then its right).
fn depth_first(model: &RobotModel) -> Vec<usize> {
    let mut children = vec![Vec::new(); model.bodies.len()];
    for joint in &model.joints {
        children[joint.parent].push(joint.child);
    }
    let mut order = Vec::with_capacity(model.bodies.len());
    let mut stack = vec![0];
    while let Some(body) = stack.pop() {
        order.push(body);
        stack.extend(children[body].iter().rev());
    }
    order
}

/// The bodies of the links `links` matches (names or patterns); `key` names
/// the setting in errors.
fn bodies_of(model: &RobotModel, links: &[String], key: &str) -> Result<Vec<usize>, EnvError> {
    let mut out = Vec::new();
    for link in links {
        let found: Vec<usize> = model
            .links
            .iter()
            .filter(|l| matches(link, &l.name).is_some())
            .map(|l| l.body)
            .collect();
        if found.is_empty() {
            return Err(EnvError::setting(
                key,
                format!("the robot has no link `{link}`"),
            ));
        }
        for body in found {
            if !out.contains(&body) {
                out.push(body);
            }
        }
    }
    Ok(out)
}

impl EnvConfig {
    /// The names of the robot's actuated joints, in the policy's order.
    fn joint_names(&self, model: &RobotModel) -> Result<Vec<PartName>, EnvError> {
        let labels = &self.robot.joints;
        Ok(model
            .joints
            .iter()
            .map(|j| labels.name(&j.name, "robot.joints"))
            .collect::<Result<_, _>>()?)
    }

    /// Every joint's default position (rad or m), in the policy's order:
    /// `control.default_pose` resolved over the robot's joints.
    pub fn default_pose(&self, schema: &Schema) -> Result<Vec<f64>, EnvError> {
        Ok(resolve(
            &self.control.default_pose,
            &schema.joints,
            "control.default_pose",
            |_| 0.0,
        )?)
    }
}

/// Each foot's point in its body's frame.
fn foot_points(model: &RobotModel, config: &EnvConfig, feet: &[usize]) -> Vec<Vector3<f64>> {
    feet.iter()
        .zip(&config.robot.feet)
        .map(|(&body, link)| match config.robot.foot_point {
            FootPoint::Com => model.bodies[body].com,
            FootPoint::Link => model
                .links
                .iter()
                .find(|l| matches(link, &l.name).is_some())
                .map_or(Vector3::zeros(), |l| l.offset.translation.vector),
        })
        .collect()
}

impl Robot {
    /// Loads and resolves the robot `config.robot` describes.
    pub fn new(config: &EnvConfig) -> Result<Self, EnvError> {
        let mut model = load_model(config)?;
        if model.bodies.len() > MAX_BODIES {
            return Err(EnvError::setting(
                "robot.urdf",
                format!(
                    "the robot has {} bodies after fixed joints are fused; the env reads at most \
                     {MAX_BODIES} (weld the links a policy does not move with fixed joints)",
                    model.bodies.len()
                ),
            ));
        }
        let schema_bodies = depth_first(&model);
        reorder_joints(&mut model, &config.robot.joints.order)?;
        let joints = config.joint_names(&model)?;
        let bodies = schema_bodies
            .iter()
            .map(|&b| {
                config
                    .robot
                    .bodies
                    .name(&model.bodies[b].name, "robot.bodies")
            })
            .collect::<Result<Vec<_>, _>>()?;
        let feet = bodies_of(&model, &config.robot.feet, "robot.feet")?;
        if feet.len() != config.robot.feet.len() {
            return Err(EnvError::setting(
                "robot.feet",
                "two feet are on one body: a foot is a body of its own",
            ));
        }
        let row = |b: usize| {
            schema_bodies
                .iter()
                .position(|&s| s == b)
                .expect("every body")
        };
        let schema = legged(&RobotParts {
            env: intern(&config.robot.name),
            joints,
            bodies,
            feet: feet.iter().map(|&b| row(b) as u16).collect(),
            foot_contact_force: config.terminations.foot_contact_force,
            phase_frequency: config.observations.phase_frequency,
        });
        let c = &config.control;
        for (j, armature) in resolve(&c.armature, &schema.joints, "control.armature", |j| {
            model.joints[j].armature
        })?
        .into_iter()
        .enumerate()
        {
            model.joints[j].armature = armature;
        }
        let q_default = config.default_pose(&schema)?;
        let per_joint = |table, key, default: &dyn Fn(usize) -> f64| {
            resolve(table, &schema.joints, key, default)
        };
        let effort = per_joint(&c.effort, "control.effort", &|j| model.joints[j].effort)?;
        let velocity = per_joint(&c.velocity, "control.velocity", &|j| {
            model.joints[j].velocity
        })?;
        let named: std::collections::BTreeMap<String, Option<[f64; 2]>> = config
            .reset
            .joint_positions
            .iter()
            .map(|(k, v)| (k.clone(), Some(*v)))
            .collect();
        let reset_ranges = resolve(&named, &schema.joints, "reset.joint_positions", |_| None)?;
        let f32s = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<f32>>();
        let joint = |f: &dyn Fn(usize) -> f64| (0..model.joints.len()).map(f).collect::<Vec<_>>();
        Ok(Robot {
            gains: PdGains {
                kp: f32s(&c.kp.values(&schema.joints, "control.kp", 0.0)?),
                kd: f32s(&c.kd.values(&schema.joints, "control.kd", 0.0)?),
                effort: f32s(&effort),
            },
            q_lo: f32s(&joint(&|j| model.joints[j].lower)),
            q_hi: f32s(&joint(&|j| model.joints[j].upper)),
            qd_max: f32s(&velocity),
            q_default: f32s(&q_default),
            reset_ranges: reset_ranges
                .into_iter()
                .map(|r: Option<[f64; 2]>| r.map(|r| [r[0] as f32, r[1] as f32]))
                .collect(),
            foot_points: foot_points(&model, config, &feet),
            schema_bodies,
            feet,
            termination_bodies: bodies_of(
                &model,
                &config.terminations.contact_links,
                "terminations.contact_links",
            )?,
            n_bodies: model.bodies.len(),
            schema,
            model,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_humanoid_from_its_settings_has_the_study_schema() {
        let robot = Robot::new(&EnvConfig::default()).unwrap();
        assert_eq!(robot.schema, pbrsc_schema::humanoid());
        assert_eq!(robot.feet.len(), 2);
        let model_names: Vec<&str> = robot
            .schema_bodies
            .iter()
            .map(|&b| robot.model.bodies[b].name.as_str())
            .collect();
        let schema_names: Vec<&str> = robot.schema.bodies.iter().map(|b| b.full).collect();
        assert_eq!(model_names, schema_names);
    }
}
