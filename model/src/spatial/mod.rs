//! Spatial algebra of the general engine (RBDA chapter 2): motions, forces and spatial
//! inertias, linear part first as Pinocchio orders them.

pub mod so3;
pub mod transform;

use nalgebra::{Matrix3, Vector3};

/// A spatial motion (velocity or acceleration) in some body's frame: the velocity of the
/// point at the frame origin and the angular velocity, linear part first (Pinocchio's order).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Motion {
    pub linear: Vector3<f64>,
    pub angular: Vector3<f64>,
}

/// A spatial force (wrench): force and moment about the frame origin.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Force {
    pub linear: Vector3<f64>,
    pub angular: Vector3<f64>,
}

impl Motion {
    pub fn to_array(&self) -> [f64; 6] {
        [self.linear.x, self.linear.y, self.linear.z, self.angular.x, self.angular.y, self.angular.z]
    }

    pub fn from_array(v: &[f64; 6]) -> Motion {
        Motion { linear: Vector3::new(v[0], v[1], v[2]), angular: Vector3::new(v[3], v[4], v[5]) }
    }
}

impl Force {
    pub fn from_array(v: &[f64; 6]) -> Force {
        Force { linear: Vector3::new(v[0], v[1], v[2]), angular: Vector3::new(v[3], v[4], v[5]) }
    }

    pub fn to_array(&self) -> [f64; 6] {
        [self.linear.x, self.linear.y, self.linear.z, self.angular.x, self.angular.y, self.angular.z]
    }
}

/// A spatial inertia about the origin of the frame it is expressed in: mass, first moment
/// m c, and rotational inertia about the origin. Composites add entry by entry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpatialInertia {
    pub mass: f64,
    pub first_moment: Vector3<f64>,
    pub rotational: Matrix3<f64>,
}

impl Default for SpatialInertia {
    fn default() -> Self {
        SpatialInertia { mass: 0.0, first_moment: Vector3::zeros(), rotational: Matrix3::zeros() }
    }
}

impl SpatialInertia {
    /// I · v (RBDA eq 2.62, linear part first): the momentum of a body moving with v.
    #[inline(always)]
    pub fn apply(&self, v: &Motion) -> Force {
        Force {
            linear: v.linear * self.mass + v.angular.cross(&self.first_moment),
            angular: self.rotational * v.angular + self.first_moment.cross(&v.linear),
        }
    }

    #[inline(always)]
    pub fn add(&mut self, other: &SpatialInertia) {
        self.mass += other.mass;
        self.first_moment += other.first_moment;
        self.rotational += other.rotational;
    }
}
