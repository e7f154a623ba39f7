//! A robot model as MuJoCo's MJCF: the same bodies (links welded by fixed
//! joints already one body), joints, inertias, armature, damping, friction
//! and collision shapes (a mesh as the points of its convex hull, which
//! MuJoCo hulls again), a free base over a ground plane, and one PD actuator
//! per joint, so that MuJoCo simulates the robot pbrsc simulates.
//!
//! What cannot be the same, and is written so: MuJoCo's contact is soft (its
//! `solref` time constant is an option: [`MjcfOptions::solref`]); MuJoCo
//! refuses an inertia that breaks the triangle inequality, so the compiler's
//! `balanceinertia` raises such a body's smaller moments (the URDF's MIT
//! Humanoid feet); robot shapes collide with the ground only, as pbrsc's.

use std::fmt::Write;

use nalgebra::{Isometry3, Matrix3, Vector3};

use crate::urdf::{Geometry, JointKind, RobotModel};

/// What the MJCF says beyond the model.
#[derive(Clone, Debug, PartialEq)]
pub struct MjcfOptions {
    /// Physics step (s).
    pub dt: f64,
    /// Ground friction coefficient (sliding).
    pub friction: f64,
    /// Height of the base's origin above the ground in the model's rest pose (m).
    pub base_height: f64,
    /// Per joint, in model order: PD gains and the torque clip.
    pub kp: Vec<f64>,
    pub kd: Vec<f64>,
    pub effort: Vec<f64>,
    /// MuJoCo's contact `solref` (time constant, damping ratio); `None`: MuJoCo's default (0.02, 1).
    pub solref: Option<[f64; 2]>,
}

/// Why a model cannot be written.
#[derive(Debug, thiserror::Error)]
pub enum MjcfError {
    #[error("{what} has {found} values, the robot {joints} joints")]
    Sizes {
        what: &'static str,
        found: usize,
        joints: usize,
    },
}

/// The MJCF document of `model` with `options`.
pub fn write_mjcf(model: &RobotModel, options: &MjcfOptions) -> Result<String, MjcfError> {
    let joints = model.joints.len();
    for (what, v) in [
        ("kp", &options.kp),
        ("kd", &options.kd),
        ("effort", &options.effort),
    ] {
        if v.len() != joints {
            return Err(MjcfError::Sizes {
                what,
                found: v.len(),
                joints,
            });
        }
    }
    let mut out = String::new();
    let name = escape(&model.name);
    let _ = writeln!(out, "<mujoco model=\"{name}\">");
    let _ = writeln!(
        out,
        "  <compiler angle=\"radian\" autolimits=\"true\" balanceinertia=\"true\"/>"
    );
    // Euler keeps the PD law explicit, as pbrsc applies it.
    let _ = writeln!(
        out,
        "  <option timestep=\"{}\" integrator=\"Euler\" gravity=\"0 0 -9.81\"/>",
        num(options.dt)
    );
    write_assets(&mut out, model);
    let _ = writeln!(out, "  <worldbody>");
    // The ground's priority makes its `solref` the contact's: between geoms
    // of equal priority MuJoCo averages the two (with the robot's default
    // 0.02 s, a time constant of 0.002 s would become 0.011 s).
    let solref = options.solref.map_or(String::new(), |s| {
        format!(" solref=\"{} {}\" priority=\"1\"", num(s[0]), num(s[1]))
    });
    let _ = writeln!(
        out,
        "    <geom name=\"ground\" type=\"plane\" size=\"0 0 1\" contype=\"0\" conaffinity=\"1\" \
         friction=\"{} 0.005 0.0001\"{solref}/>",
        num(options.friction)
    );
    write_body(&mut out, model, 0, options, 2);
    let _ = writeln!(out, "  </worldbody>");
    write_actuators(&mut out, model, options);
    let _ = writeln!(out, "</mujoco>");
    Ok(out)
}

/// Each mesh's hull points, once per body shape.
fn write_assets(out: &mut String, model: &RobotModel) {
    let meshes: Vec<String> = (model.bodies.iter().enumerate())
        .flat_map(|(b, body)| {
            body.shapes
                .iter()
                .enumerate()
                .filter_map(move |(s, shape)| {
                    let Geometry::Mesh { points, .. } = &shape.geometry else {
                        return None;
                    };
                    let vertex: Vec<String> = points
                        .iter()
                        .map(|p| format!("{} {} {}", num(p[0]), num(p[1]), num(p[2])))
                        .collect();
                    Some(format!(
                        "    <mesh name=\"{}\" vertex=\"{}\"/>",
                        mesh_name(b, s),
                        vertex.join(" ")
                    ))
                })
        })
        .collect();
    if !meshes.is_empty() {
        let _ = writeln!(out, "  <asset>\n{}\n  </asset>", meshes.join("\n"));
    }
}

fn mesh_name(body: usize, shape: usize) -> String {
    format!("mesh_b{body}_s{shape}")
}

fn write_body(out: &mut String, model: &RobotModel, b: usize, options: &MjcfOptions, depth: usize) {
    let pad = "  ".repeat(depth);
    let body = &model.bodies[b];
    let pose = match body.parent_joint {
        None => Isometry3::translation(0.0, 0.0, options.base_height),
        Some(j) => model.joints[j].origin,
    };
    let _ = writeln!(
        out,
        "{pad}<body name=\"{}\"{}>",
        escape(&body.name),
        pose_attrs(&pose)
    );
    match body.parent_joint {
        None => {
            let _ = writeln!(out, "{pad}  <freejoint name=\"root\"/>");
        }
        Some(j) => write_joint(out, &model.joints[j], &pad),
    }
    let _ = writeln!(
        out,
        "{pad}  <inertial pos=\"{}\" mass=\"{}\" fullinertia=\"{}\"/>",
        vec3(&body.com),
        num(body.mass),
        full_inertia(&body.inertia)
    );
    for (s, shape) in body.shapes.iter().enumerate() {
        let (kind, size) = match &shape.geometry {
            Geometry::Box { size } => ("box", size.map(|x| num(x / 2.0)).join(" ")),
            Geometry::Cylinder { radius, length } => (
                "cylinder",
                format!("{} {}", num(*radius), num(length / 2.0)),
            ),
            Geometry::Capsule { radius, length } => {
                ("capsule", format!("{} {}", num(*radius), num(length / 2.0)))
            }
            Geometry::Sphere { radius } => ("sphere", num(*radius)),
            Geometry::Mesh { .. } => ("mesh", String::new()),
        };
        let size = match kind {
            "mesh" => format!(" mesh=\"{}\"", mesh_name(b, s)),
            _ => format!(" size=\"{size}\""),
        };
        // Robot shapes touch the ground only (contype 1 meets the ground's conaffinity 1).
        let _ = writeln!(
            out,
            "{pad}  <geom type=\"{kind}\"{size}{} contype=\"1\" conaffinity=\"0\" friction=\"{} 0.005 0.0001\"/>",
            pose_attrs(&shape.pose),
            num(options.friction)
        );
    }
    for joint in model.joints.iter().filter(|j| j.parent == b) {
        write_body(out, model, joint.child, options, depth + 1);
    }
    let _ = writeln!(out, "{pad}</body>");
}

fn write_joint(out: &mut String, joint: &crate::urdf::Joint, pad: &str) {
    let kind = match joint.kind {
        JointKind::Revolute => "hinge",
        JointKind::Prismatic => "slide",
    };
    let range = if joint.lower.is_finite() && joint.upper.is_finite() {
        format!(" range=\"{} {}\"", num(joint.lower), num(joint.upper))
    } else {
        String::new()
    };
    let _ = writeln!(
        out,
        "{pad}  <joint name=\"{}\" type=\"{kind}\" axis=\"{}\"{range} armature=\"{}\" damping=\"{}\" frictionloss=\"{}\"/>",
        escape(&joint.name),
        vec3(joint.axis.as_ref()),
        num(joint.armature),
        num(joint.damping),
        num(joint.friction)
    );
}

/// A position actuator per joint: `kp (ctrl - q) - kd qd`, clipped to the effort.
fn write_actuators(out: &mut String, model: &RobotModel, options: &MjcfOptions) {
    let _ = writeln!(out, "  <actuator>");
    for (j, joint) in model.joints.iter().enumerate() {
        let e = options.effort[j];
        let _ = writeln!(
            out,
            "    <position name=\"{}\" joint=\"{}\" kp=\"{}\" kv=\"{}\" forcerange=\"{} {}\" forcelimited=\"true\"/>",
            escape(&joint.name),
            escape(&joint.name),
            num(options.kp[j]),
            num(options.kd[j]),
            num(-e),
            num(e)
        );
    }
    let _ = writeln!(out, "  </actuator>");
}

fn pose_attrs(pose: &Isometry3<f64>) -> String {
    let t = pose.translation.vector;
    let q = pose.rotation;
    let mut attrs = String::new();
    if t.norm() > 0.0 {
        attrs += &format!(" pos=\"{}\"", vec3(&t));
    }
    if q.angle() > 0.0 {
        attrs += &format!(
            " quat=\"{} {} {} {}\"",
            num(q.w),
            num(q.i),
            num(q.j),
            num(q.k)
        );
    }
    attrs
}

fn full_inertia(i: &Matrix3<f64>) -> String {
    [
        i[(0, 0)],
        i[(1, 1)],
        i[(2, 2)],
        i[(0, 1)],
        i[(0, 2)],
        i[(1, 2)],
    ]
    .map(num)
    .join(" ")
}

fn vec3(v: &Vector3<f64>) -> String {
    format!("{} {} {}", num(v.x), num(v.y), num(v.z))
}

/// The shortest text that reads back as the same f64.
fn num(x: f64) -> String {
    format!("{x:?}")
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::urdf::parse_urdf;

    const TWO_LINKS: &str = r#"<robot name="r">
      <link name="base"><inertial><mass value="2"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>
        <collision><geometry><box size="0.2 0.2 0.2"/></geometry></collision></link>
      <link name="leg"><inertial><origin xyz="0 0 -0.1"/><mass value="1"/><inertia ixx="0.01" ixy="0.001" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
        <collision><origin xyz="0 0 -0.2"/><geometry><sphere radius="0.05"/></geometry></collision></link>
      <joint name="hip" type="revolute"><parent link="base"/><child link="leg"/><origin xyz="0 0.1 0" rpy="0 0 0.5"/>
        <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="20" velocity="10"/></joint>
    </robot>"#;

    fn options() -> MjcfOptions {
        MjcfOptions {
            dt: 0.005,
            friction: 1.0,
            base_height: 0.5,
            kp: vec![20.0],
            kd: vec![0.5],
            effort: vec![20.0],
            solref: Some([0.002, 1.0]),
        }
    }

    #[test]
    fn every_body_joint_shape_and_actuator_is_written_with_its_figures() {
        let model = parse_urdf(TWO_LINKS).unwrap();
        let xml = write_mjcf(&model, &options()).unwrap();
        assert!(xml.contains("<freejoint name=\"root\"/>"), "{xml}");
        assert!(
            xml.contains("<body name=\"base\" pos=\"0.0 0.0 0.5\">"),
            "{xml}"
        );
        assert!(
            xml.contains("type=\"hinge\" axis=\"0.0 1.0 0.0\" range=\"-1.0 1.0\""),
            "{xml}"
        );
        assert!(
            xml.contains("fullinertia=\"0.01 0.01 0.01 0.001 0.0 0.0\""),
            "{xml}"
        );
        assert!(
            xml.contains("type=\"sphere\" size=\"0.05\" pos=\"0.0 0.0 -0.2\""),
            "{xml}"
        );
        assert!(
            xml.contains("kp=\"20.0\" kv=\"0.5\" forcerange=\"-20.0 20.0\""),
            "{xml}"
        );
        assert!(xml.contains("solref=\"0.002 1.0\" priority=\"1\""), "{xml}");
        assert!(xml.contains("timestep=\"0.005\""), "{xml}");
        // The leg's frame turned by the joint origin's yaw of 0.5 rad.
        let w = (0.25f64).cos();
        assert!(xml.contains(&format!("quat=\"{w:?}")), "{xml}");
    }

    #[test]
    fn gains_that_do_not_fit_the_joints_are_refused() {
        let model = parse_urdf(TWO_LINKS).unwrap();
        let mut bad = options();
        bad.kd = vec![0.5, 0.5];
        let err = write_mjcf(&model, &bad).unwrap_err().to_string();
        assert_eq!(err, "kd has 2 values, the robot 1 joints");
    }
}
