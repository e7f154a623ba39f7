//! Spatial (6D) vectors and inertias in one frame with world axes: motion
//! `(angular, linear)` and force `(moment, force)` about the frame's origin,
//! as in Featherstone's "Rigid Body Dynamics Algorithms".
//!
//! Every quantity of a step is expressed in the same frame (world axes,
//! origin at the robot's base origin at the start of the step), so no
//! per-level coordinate transform is ever needed: parents and children add
//! their vectors and inertias directly.

use nalgebra::{Matrix3, Vector3};

pub(super) type V3 = Vector3<f64>;
pub(super) type M3 = Matrix3<f64>;

/// A spatial motion vector: angular velocity and the linear velocity of the
/// body point at the frame's origin.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Motion {
    pub angular: V3,
    pub linear: V3,
}

/// A spatial force vector: moment about the frame's origin and force.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Force {
    pub moment: V3,
    pub force: V3,
}

impl Motion {
    pub const ZERO: Motion = Motion {
        angular: V3::new(0.0, 0.0, 0.0),
        linear: V3::new(0.0, 0.0, 0.0),
    };

    #[inline]
    pub fn scaled(&self, s: f64) -> Motion {
        Motion {
            angular: self.angular * s,
            linear: self.linear * s,
        }
    }

    #[inline]
    pub(crate) fn add(&self, other: &Motion) -> Motion {
        Motion {
            angular: self.angular + other.angular,
            linear: self.linear + other.linear,
        }
    }

    /// `self x m`: the rate of change of `m` carried by a body moving at `self`.
    #[inline]
    pub(crate) fn cross_motion(&self, m: &Motion) -> Motion {
        Motion {
            angular: self.angular.cross(&m.angular),
            linear: self.angular.cross(&m.linear) + self.linear.cross(&m.angular),
        }
    }

    /// `self x* f`: the rate of change of `f` carried by a body moving at `self`.
    #[inline]
    pub(crate) fn cross_force(&self, f: &Force) -> Force {
        Force {
            moment: self.angular.cross(&f.moment) + self.linear.cross(&f.force),
            force: self.angular.cross(&f.force),
        }
    }

    /// The power `self . f`.
    #[inline]
    pub(crate) fn dot(&self, f: &Force) -> f64 {
        self.angular.dot(&f.moment) + self.linear.dot(&f.force)
    }

    /// Velocity of the material point at `r` (relative to the frame's origin).
    #[inline]
    pub(crate) fn point_velocity(&self, r: &V3) -> V3 {
        self.linear + self.angular.cross(r)
    }
}

impl Force {
    #[inline]
    pub(crate) fn add_assign(&mut self, other: &Force) {
        self.moment += other.moment;
        self.force += other.force;
    }

    /// A pure force `f` acting through the point `r`.
    #[inline]
    pub(crate) fn at_point(r: &V3, f: &V3) -> Force {
        Force {
            moment: r.cross(f),
            force: *f,
        }
    }
}

/// A rigid body's spatial inertia about the frame's origin: mass, first
/// moment `h = m c` and rotational inertia `I_o = I_c + m (|c|^2 1 - c c^T)`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct Inertia {
    pub mass: f64,
    pub h: V3,
    pub rotational: M3,
}

impl Inertia {
    /// A body of `mass` with centre of mass at `c` and inertia `about_com`
    /// about it (world axes).
    pub fn new(mass: f64, c: &V3, about_com: &M3) -> Inertia {
        let parallel = M3::identity() * c.norm_squared() - c * c.transpose();
        Inertia {
            mass,
            h: c * mass,
            rotational: about_com + parallel * mass,
        }
    }

    #[inline]
    pub(crate) fn add_assign(&mut self, other: &Inertia) {
        self.mass += other.mass;
        self.h += other.h;
        self.rotational += other.rotational;
    }

    /// The momentum `I v` of a body moving at `v`.
    #[inline]
    pub(crate) fn apply(&self, v: &Motion) -> Force {
        Force {
            moment: self.rotational * v.angular + self.h.cross(&v.linear),
            force: v.linear * self.mass - self.h.cross(&v.angular),
        }
    }
}

/// Rotation matrix of angle `angle` about unit `axis` (Rodrigues).
pub(super) fn axis_angle(axis: &V3, angle: f64) -> M3 {
    let (s, c) = angle.sin_cos();
    let k = axis.cross_matrix();
    M3::identity() + k * s + k * k * (1.0 - c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinetic_energy_of_a_spatial_inertia_is_that_of_the_body() {
        // A body of 2 kg at c, spinning and moving: 1/2 v.Iv equals
        // 1/2 m |v_c|^2 + 1/2 w.I_c w.
        let c = V3::new(0.3, -0.2, 0.5);
        let ic = M3::new(0.2, 0.01, 0.0, 0.01, 0.3, 0.02, 0.0, 0.02, 0.25);
        let inertia = Inertia::new(2.0, &c, &ic);
        let v = Motion {
            angular: V3::new(0.4, -1.0, 0.7),
            linear: V3::new(1.0, 0.5, -0.3),
        };
        let spatial = 0.5 * v.dot(&inertia.apply(&v));
        let vc = v.point_velocity(&c);
        let direct = 0.5 * 2.0 * vc.norm_squared() + 0.5 * v.angular.dot(&(ic * v.angular));
        assert!((spatial - direct).abs() < 1e-12, "{spatial} vs {direct}");
    }

    #[test]
    fn rodrigues_turns_x_onto_y_about_z() {
        let r = axis_angle(&V3::z(), std::f64::consts::FRAC_PI_2);
        assert!((r * V3::x() - V3::y()).norm() < 1e-12);
    }
}
