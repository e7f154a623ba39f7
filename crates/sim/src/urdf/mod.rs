//! URDF -> [`RobotModel`]: read with urdf-rs, check, and merge fixed joints.
//!
//! Any tree robot whose joints are revolute, continuous, prismatic or fixed
//! loads; its collision shapes may be boxes, cylinders, capsules, spheres
//! and meshes (STL, OBJ), a mesh standing for its convex hull (`mesh.rs`).
//! Links joined by a fixed joint become one rigid body, as Isaac Gym's
//! `collapse_fixed_joints` does: the arms of the MIT Humanoid are part of the
//! torso body. Every problem is an error naming the element at fault; no
//! input panics.
//!
//! The one extension read here is `rotor_inertia` on `<dynamics>` (the joint's
//! reflected actuator inertia). urdf-rs does not model it, so it is read from
//! the same text with quick-xml's serde support. [`LoadOptions::armature`]
//! overrides it joint by joint.

mod checks;
mod mesh;
mod model;
mod tree;

pub use model::{Body, CollisionShape, Geometry, Joint, JointKind, LinkFrame, RobotModel};

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use nalgebra::Isometry3;
use serde::Deserialize;

use crate::SimError;
use checks::{inertial, pose};
use mesh::Meshes;
use model::MassAccumulator;
use tree::{build_tree, place_links};

/// The most contact points a mesh's hull keeps by default: a transform per
/// point per step near the ground, where a CAD mesh's hull has hundreds.
pub const DEFAULT_MAX_HULL_POINTS: usize = 64;

/// How a URDF is loaded, beyond its text.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadOptions {
    /// Where `package://NAME/...` meshes live: NAME -> the package's folder.
    /// A package not listed is looked for among the URDF's ancestor
    /// folders: the first one named NAME, or holding a folder NAME.
    pub package_dirs: BTreeMap<String, PathBuf>,
    /// The most vertices a mesh's convex hull keeps as contact points (at
    /// least 4). A hull with more is reduced by farthest-point sampling from
    /// its extreme points along each axis, and a warning says so.
    pub max_hull_points: usize,
    /// Armature (kg m^2, or kg for a prismatic joint) by joint name,
    /// replacing the URDF's `rotor_inertia` for those joints.
    pub armature: BTreeMap<String, f64>,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            package_dirs: BTreeMap::new(),
            max_hull_points: DEFAULT_MAX_HULL_POINTS,
            armature: BTreeMap::new(),
        }
    }
}

/// Reads and checks a URDF file; its meshes are found relative to its folder.
pub fn load_urdf(path: &Path) -> Result<RobotModel, SimError> {
    load_urdf_with(path, &LoadOptions::default())
}

/// The largest URDF read.
const MAX_URDF_BYTES: u64 = 16 << 20;

/// `path` is a regular file of at most `limit` bytes (never a device or a
/// FIFO that would be read without end), or why not.
pub(crate) fn bounded_file(path: &Path, limit: u64) -> Result<(), String> {
    let meta = std::fs::metadata(path).map_err(|e| format!("cannot read it: {e}"))?;
    if !meta.is_file() {
        return Err("it is not a regular file".into());
    }
    if meta.len() > limit {
        return Err(format!(
            "it is {} bytes, more than the {limit} read",
            meta.len()
        ));
    }
    Ok(())
}

/// Reads and checks a URDF file with `options`.
pub fn load_urdf_with(path: &Path, options: &LoadOptions) -> Result<RobotModel, SimError> {
    bounded_file(path, MAX_URDF_BYTES)
        .map_err(|why| SimError::urdf("file", why).in_file(path.to_path_buf()))?;
    let text = std::fs::read_to_string(path).map_err(|e| {
        SimError::urdf("file", format!("cannot read it: {e}")).in_file(path.to_path_buf())
    })?;
    let dir = path.parent().unwrap_or(Path::new("."));
    parse_urdf_with(&text, Some(dir), options).map_err(|e| e.in_file(path.to_path_buf()))
}

/// The collision meshes the URDF file at `path` names: each `filename` as
/// written, and the file it resolves to (which exists), once each, in the
/// URDF's order. What a copy of the robot must carry beside its URDF.
pub fn collision_mesh_files(
    path: &Path,
    options: &LoadOptions,
) -> Result<Vec<(String, PathBuf)>, SimError> {
    bounded_file(path, MAX_URDF_BYTES)
        .map_err(|why| SimError::urdf("file", why).in_file(path.to_path_buf()))?;
    let text = std::fs::read_to_string(path).map_err(|e| {
        SimError::urdf("file", format!("cannot read it: {e}")).in_file(path.to_path_buf())
    })?;
    let robot = urdf_rs::read_from_string(&text)
        .map_err(|e| SimError::urdf("robot", format!("malformed URDF: {e}")))?;
    let meshes = Meshes::new(Some(path.parent().unwrap_or(Path::new("."))), options);
    let mut files: Vec<(String, PathBuf)> = Vec::new();
    for link in &robot.links {
        for collision in &link.collision {
            if let urdf_rs::Geometry::Mesh { filename, .. } = &collision.geometry
                && !files.iter().any(|(written, _)| written == filename)
            {
                let element = format!("link `{}` collision", link.name);
                let file = meshes.resolve(&element, filename)?;
                files.push((filename.clone(), file));
            }
        }
    }
    Ok(files)
}

/// Parses and checks URDF text that names no mesh by a relative path.
pub fn parse_urdf(text: &str) -> Result<RobotModel, SimError> {
    parse_urdf_with(text, None, &LoadOptions::default())
}

/// Parses and checks URDF text; `dir` is the folder relative mesh paths
/// start from (the URDF's own), `None` when the text came from no file.
pub fn parse_urdf_with(
    text: &str,
    dir: Option<&Path>,
    options: &LoadOptions,
) -> Result<RobotModel, SimError> {
    if options.max_hull_points < 4 {
        return Err(SimError::urdf(
            "options",
            format!(
                "max_hull_points must be at least 4 (a solid's fewest vertices), found {}",
                options.max_hull_points
            ),
        ));
    }
    let robot = urdf_rs::read_from_string(text)
        .map_err(|e| SimError::urdf("robot", format!("malformed URDF: {e}")))?;
    let mut rotor_inertia = read_rotor_inertia(text)?;
    for (name, &value) in &options.armature {
        if !robot.joints.iter().any(|j| &j.name == name) {
            return Err(SimError::urdf(
                format!("joint `{name}`"),
                "has an armature given, but the URDF has no such joint",
            ));
        }
        checks::non_negative(&format!("joint `{name}`"), "armature", value)?;
        rotor_inertia.insert(name.clone(), value);
    }
    let mut meshes = Meshes::new(dir, options);
    build_model(&robot, &rotor_inertia, &mut meshes)
}

/// Only what urdf-rs leaves out: `<joint name><dynamics rotor_inertia/></joint>`.
#[derive(Deserialize)]
struct XmlRobot {
    #[serde(rename = "joint", default)]
    joints: Vec<XmlJoint>,
}

#[derive(Deserialize)]
struct XmlJoint {
    #[serde(rename = "@name")]
    name: String,
    dynamics: Option<XmlDynamics>,
}

#[derive(Deserialize)]
struct XmlDynamics {
    #[serde(rename = "@rotor_inertia")]
    rotor_inertia: Option<String>,
}

fn read_rotor_inertia(text: &str) -> Result<HashMap<String, f64>, SimError> {
    let robot: XmlRobot = quick_xml::de::from_str(text)
        .map_err(|e| SimError::urdf("robot", format!("malformed URDF: {e}")))?;
    let mut out = HashMap::new();
    for joint in robot.joints {
        let Some(raw) = joint.dynamics.and_then(|d| d.rotor_inertia) else {
            continue;
        };
        let element = format!("joint `{}`", joint.name);
        let value: f64 = raw.trim().parse().map_err(|_| {
            SimError::urdf(&element, format!("rotor_inertia `{raw}` is not a number"))
        })?;
        checks::non_negative(&element, "rotor_inertia", value)?;
        out.insert(joint.name, value);
    }
    Ok(out)
}

/// One body from its links: combined mass properties and every collision shape.
fn assemble_body(
    robot: &urdf_rs::Robot,
    members: &[usize],
    links: &[LinkFrame],
    parent_joint: Option<usize>,
    meshes: &mut Meshes<'_>,
    warnings: &mut Vec<String>,
) -> Result<Body, SimError> {
    let mut mass = MassAccumulator::new();
    let mut shapes = Vec::new();
    for &l in members {
        let link = &robot.links[l];
        let (m, frame, tensor) = inertial(link, warnings)?;
        mass.add(m, &(links[l].offset * frame), &tensor);
        for collision in &link.collision {
            let element = format!("link `{}` collision", link.name);
            let geometry = match &collision.geometry {
                urdf_rs::Geometry::Mesh { filename, scale } => {
                    meshes.hull(&element, filename, scale.as_ref(), warnings)?
                }
                primitive => checks::primitive(primitive, &element)?,
            };
            shapes.push(CollisionShape {
                link: l,
                pose: links[l].offset * pose(&collision.origin, &element)?,
                geometry,
            });
        }
    }
    let name = robot.links[members[0]].name.clone();
    if mass.mass() <= 0.0 {
        return Err(SimError::urdf(
            format!("link `{name}`"),
            "a moving body needs a positive mass",
        ));
    }
    let (com, inertia) = mass.finish();
    Ok(Body {
        name,
        mass: mass.mass(),
        com,
        inertia,
        shapes,
        parent_joint,
    })
}

fn build_model(
    robot: &urdf_rs::Robot,
    rotor_inertia: &HashMap<String, f64>,
    meshes: &mut Meshes<'_>,
) -> Result<RobotModel, SimError> {
    let tree = build_tree(robot)?;
    let mut placed = place_links(robot, &tree, rotor_inertia)?;
    // Bodies are numbered depth first, joints listed in file order.
    let mut joints = Vec::new();
    let mut joint_slot = HashMap::new();
    for j in 0..robot.joints.len() {
        if let Some(joint) = placed.moving.remove(&j) {
            joint_slot.insert(j, joints.len());
            joints.push(joint);
        }
    }
    let links: Vec<LinkFrame> = (placed.links.iter().enumerate())
        .map(|(i, place)| {
            let (body, offset): (usize, Isometry3<f64>) =
                place.expect("every link is reachable from the root");
            LinkFrame {
                name: robot.links[i].name.clone(),
                body,
                offset,
            }
        })
        .collect();
    let mut warnings = Vec::new();
    let bodies = (placed.bodies.iter().zip(&placed.body_joint))
        .map(|(members, joint)| {
            let parent_joint = joint.map(|j| joint_slot[&j]);
            assemble_body(robot, members, &links, parent_joint, meshes, &mut warnings)
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(RobotModel {
        name: robot.name.clone(),
        bodies,
        joints,
        links,
        warnings,
    })
}
