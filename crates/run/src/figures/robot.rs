//! A played robot drawn: the traced env's body poses from a [`PlayRecord`]
//! turned into animation frames (collision primitives, one bone chain per
//! leg, a caption), coloured by side and by foot contact.
//!
//! A leg is a chain of moving joints that starts at the base; its side is
//! where its first joint sits on the base (left at +y, the URDF's
//! convention), so a biped's two legs and a quadruped's four are found and
//! coloured without reading their names.

use crate::{PlayRecord, RobotPose};
use pbrsc_plot::{Chain, Frame, Solid, SolidShape};
use pbrsc_sim::urdf::{Geometry, RobotModel};
use pbrsc_sim::{Pose, Vector, to_pose};

/// Palette indices of the animation; [`ANIMATION_LEGEND`] says what they mean.
const TORSO_COLOUR: usize = 7;
const LEFT_COLOUR: usize = 0;
const RIGHT_COLOUR: usize = 3;
const CONTACT_COLOUR: usize = 1;

/// What the colours of a played robot's frames mean.
pub const ANIMATION_LEGEND: &str =
    "grey: base    blue: left legs    orange: right legs    red: foot on the ground";

/// One leg: the bodies its joints move, from the base outwards, and its colour.
struct Leg {
    bodies: Vec<usize>,
    colour: usize,
}

/// Every chain of moving joints that starts at the base (body 0), followed
/// through each body's first moving child; coloured by the side of the
/// base its first joint is on (a joint on the midline is drawn as the base).
fn legs(model: &RobotModel) -> Vec<Leg> {
    let first_child = |body: usize| model.joints.iter().find(|j| j.parent == body);
    let roots = model.joints.iter().filter(|j| j.parent == 0);
    roots
        .map(|root| {
            let mut bodies = vec![root.child];
            while let Some(next) = first_child(*bodies.last().expect("one body at least")) {
                bodies.push(next.child);
            }
            let y = root.origin.translation.y;
            let colour = match y {
                y if y > 1e-6 => LEFT_COLOUR,
                y if y < -1e-6 => RIGHT_COLOUR,
                _ => TORSO_COLOUR,
            };
            Leg { bodies, colour }
        })
        .collect()
}

/// One frame per recorded step of the traced robot (none without one).
pub fn robot_frames(record: &PlayRecord) -> Vec<Frame> {
    let (Some(model), Some(traced)) = (&record.robot, record.traced_env) else {
        return Vec::new();
    };
    let legs = legs(model);
    let mut side = vec![TORSO_COLOUR; model.bodies.len()];
    for leg in &legs {
        for &b in &leg.bodies {
            side[b] = leg.colour;
        }
    }
    let robot = Robot {
        model,
        legs: &legs,
        side: &side,
    };
    (record.poses.iter().enumerate())
        .map(|(step, pose)| Frame {
            caption: caption(record, step, traced),
            ..frame(&robot, &record.feet, pose)
        })
        .collect()
}

/// What every frame of one robot shares: its model, legs and body colours.
struct Robot<'a> {
    model: &'a RobotModel,
    legs: &'a [Leg],
    /// Each body's colour when it is not a foot on the ground.
    side: &'a [usize],
}

/// Time, command, forward velocity and height after `step`, and whether it fell.
fn caption(record: &PlayRecord, step: usize, env: usize) -> String {
    let i = record.at(step, env);
    let fell = if record.failed[i] { "   FELL" } else { "" };
    format!(
        "t {:.2} s   command {:.2} m/s   forward {:.2} m/s   height {:.2} m{fell}",
        (step + 1) as f64 * record.control_dt,
        record.command[i][0],
        record.lin_vel[i][0],
        record.height[i]
    )
}

/// The robot in `pose` as solids and leg chains (no caption).
fn frame(robot: &Robot, feet: &[usize], pose: &RobotPose) -> Frame {
    let (model, side) = (robot.model, robot.side);
    let colour = |b: usize| match feet.iter().position(|&f| f == b) {
        Some(k) if pose.feet_on_ground[k] => CONTACT_COLOUR,
        _ => side[b],
    };
    let mut solids = Vec::new();
    // The first shape of each body, for the sole at the end of a leg chain.
    let mut first_shape = vec![None; model.bodies.len()];
    for (b, body) in model.bodies.iter().enumerate() {
        for shape in &body.shapes {
            let (solid, centre) = solid_shape(&shape.geometry);
            let at = pose.bodies[b] * to_pose(&shape.pose) * centre;
            first_shape[b].get_or_insert([at.translation.x, at.translation.y, at.translation.z]);
            let q = at.rotation;
            solids.push(Solid {
                shape: solid,
                translation: [at.translation.x, at.translation.y, at.translation.z],
                rotation: [q.x, q.y, q.z, q.w],
                colour: colour(b),
            });
        }
    }
    let base = pose.bodies[0].translation;
    Frame {
        solids,
        chains: leg_chains(robot.legs, pose, &first_shape),
        focus: [base.x, base.y, base.z],
        caption: String::new(),
    }
}

/// One chain per leg: the base, then the origin of every body its joints
/// move (hip, knee, ankle), then the centre of the last body's first shape
/// (the sole).
fn leg_chains(legs: &[Leg], pose: &RobotPose, first_shape: &[Option<[f32; 3]>]) -> Vec<Chain> {
    let origin = |b: usize| {
        let t = pose.bodies[b].translation;
        [t.x, t.y, t.z]
    };
    let mut chains = Vec::new();
    for leg in legs {
        let Some(&last) = leg.bodies.last() else {
            continue;
        };
        let bodies = leg.bodies.iter().copied();
        let mut points: Vec<[f32; 3]> = std::iter::once(0).chain(bodies).map(origin).collect();
        points.extend(first_shape[last]);
        chains.push(Chain {
            points,
            colour: leg.colour,
        });
    }
    chains
}

/// The solid drawn for a shape, and where its centre is in the shape frame:
/// a mesh is drawn as the bounding box of its hull's points.
fn solid_shape(geometry: &Geometry) -> (SolidShape, Pose) {
    let solid = match *geometry {
        Geometry::Box { size } => SolidShape::Box {
            half_extents: size.map(|s| s as f32 / 2.0),
        },
        Geometry::Cylinder { radius, length } => SolidShape::Cylinder {
            radius: radius as f32,
            half_height: length as f32 / 2.0,
        },
        Geometry::Capsule { radius, length } => SolidShape::Cylinder {
            radius: radius as f32,
            half_height: length as f32 / 2.0 + radius as f32,
        },
        Geometry::Sphere { radius } => SolidShape::Sphere {
            radius: radius as f32,
        },
        Geometry::Mesh { .. } => {
            let (lo, hi) = geometry.bounding_box();
            let half = [0, 1, 2].map(|k| ((hi[k] - lo[k]) / 2.0) as f32);
            let centre = [0, 1, 2].map(|k| ((hi[k] + lo[k]) / 2.0) as f32);
            let solid = SolidShape::Box { half_extents: half };
            return (solid, Pose::from_translation(Vector::from(centre)));
        }
    };
    (solid, Pose::IDENTITY)
}

#[cfg(test)]
mod tests {
    use super::*;
    use pbrsc_sim::urdf::load_urdf;
    use std::path::Path;

    /// Each leg's joint names and colour.
    fn legs_of(urdf: &str) -> Vec<(Vec<String>, usize)> {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let model = load_urdf(&root.join(urdf)).expect("the URDF loads");
        let joint_of = |b: usize| {
            let j = model.bodies[b].parent_joint.expect("a leg body moves");
            model.joints[j].name.clone()
        };
        (legs(&model).iter())
            .map(|l| (l.bodies.iter().map(|&b| joint_of(b)).collect(), l.colour))
            .collect()
    }

    #[test]
    fn a_quadruped_has_four_legs_two_a_side() {
        let legs = legs_of("robots/go2/go2.urdf");
        let names: Vec<&str> = legs.iter().map(|(j, _)| j[0].as_str()).collect();
        assert_eq!(
            names,
            [
                "FL_hip_joint",
                "FR_hip_joint",
                "RL_hip_joint",
                "RR_hip_joint"
            ]
        );
        let colours: Vec<usize> = legs.iter().map(|&(_, c)| c).collect();
        assert_eq!(
            colours,
            [LEFT_COLOUR, RIGHT_COLOUR, LEFT_COLOUR, RIGHT_COLOUR]
        );
        assert!(legs.iter().all(|(j, _)| j.len() == 3), "{legs:?}");
        assert_eq!(legs[0].0[2], "FL_calf_joint");
    }

    #[test]
    fn a_biped_has_a_left_and_a_right_leg_to_the_ankle() {
        let legs = legs_of("assets/mit_humanoid.urdf");
        assert_eq!(legs.len(), 2, "{legs:?}");
        assert_eq!(
            (legs[0].0[0].as_str(), legs[0].1),
            ("left_hip_yaw", LEFT_COLOUR)
        );
        assert_eq!(
            (legs[1].0[0].as_str(), legs[1].1),
            ("right_hip_yaw", RIGHT_COLOUR)
        );
        assert_eq!(legs[0].0.len(), 5, "{legs:?}");
    }
}
