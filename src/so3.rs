//! Rotations: Rodrigues' formula (eq 3), rotations about coordinate axes, and the
//! conversion to unit quaternions that ROS messages carry.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

/// The skew-symmetric matrix [u]× with [u]× v = u × v.
#[inline]
pub fn skew(u: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -u.z, u.y, u.z, 0.0, -u.x, -u.y, u.x, 0.0)
}

/// R(u, θ) = I + sin θ [u]× + (1 − cos θ) [u]×² (eq 3). `u` must be a unit vector.
#[inline]
pub fn rodrigues(u: &Vector3<f64>, theta: f64) -> Matrix3<f64> {
    let (s, c) = sin_cos(theta);
    rodrigues_sc(u, s, c)
}

/// Rodrigues with a precomputed (sin θ, cos θ).
#[inline]
pub fn rodrigues_sc(u: &Vector3<f64>, s: f64, c: f64) -> Matrix3<f64> {
    let k = skew(u);
    Matrix3::identity() + k * s + k * k * (1.0 - c)
}

/// The axis of a revolute joint in its parent link. Coordinate axes get a sparse product
/// on the hot path; anything else goes through Rodrigues.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Axis {
    X,
    Y,
    Z,
    /// A unit vector and its precomputed [u]× and [u]×².
    General { u: Vector3<f64>, k: Matrix3<f64>, k2: Matrix3<f64> },
}

impl Axis {
    /// Classifies a unit vector; callers normalise first.
    pub fn from_unit(u: Vector3<f64>) -> Axis {
        if u == Vector3::x() {
            Axis::X
        } else if u == Vector3::y() {
            Axis::Y
        } else if u == Vector3::z() {
            Axis::Z
        } else {
            let k = skew(&u);
            Axis::General { u, k, k2: k * k }
        }
    }

    pub fn unit(&self) -> Vector3<f64> {
        match self {
            Axis::X => Vector3::x(),
            Axis::Y => Vector3::y(),
            Axis::Z => Vector3::z(),
            Axis::General { u, .. } => *u,
        }
    }

    /// `o · axis`: the axis carried into the frame `o` (a column of `o` for coordinate axes).
    #[inline]
    pub fn rotated_by(&self, o: &Matrix3<f64>) -> Vector3<f64> {
        match self {
            Axis::X => o.column(0).into(),
            Axis::Y => o.column(1).into(),
            Axis::Z => o.column(2).into(),
            Axis::General { u, .. } => o * u,
        }
    }

    /// R(axis, θ) from (sin θ, cos θ).
    #[inline]
    pub fn rotation(&self, s: f64, c: f64) -> Matrix3<f64> {
        match self {
            Axis::X => Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c),
            Axis::Y => Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c),
            Axis::Z => Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0),
            Axis::General { k, k2, .. } => Matrix3::identity() + k * s + k2 * (1.0 - c),
        }
    }

    /// `o · R(axis, θ)` without forming R: a rotation about a coordinate axis mixes only
    /// two columns of `o`.
    #[inline]
    pub fn post_multiply(&self, o: &Matrix3<f64>, s: f64, c: f64) -> Matrix3<f64> {
        let (c0, c1, c2) = (o.column(0), o.column(1), o.column(2));
        match self {
            Axis::X => Matrix3::from_columns(&[c0.into(), c1 * c + c2 * s, c2 * c - c1 * s]),
            Axis::Y => Matrix3::from_columns(&[c0 * c - c2 * s, c1.into(), c0 * s + c2 * c]),
            Axis::Z => Matrix3::from_columns(&[c0 * c + c1 * s, c1 * c - c0 * s, c2.into()]),
            Axis::General { .. } => o * self.rotation(s, c),
        }
    }
}

/// (sin θ, cos θ) in one libm call where the platform has `sincos`: this is the dominant
/// cost of forward kinematics (8 joints), so halving it matters.
#[inline]
pub fn sin_cos(theta: f64) -> (f64, f64) {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        extern "C" {
            fn sincos(x: f64, s: *mut f64, c: *mut f64);
        }
        let (mut s, mut c) = (0.0, 0.0);
        // SAFETY: glibc's sincos writes two f64 through valid, exclusive pointers.
        unsafe { sincos(theta, &mut s, &mut c) };
        (s, c)
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    {
        theta.sin_cos()
    }
}

/// Unit quaternion of a rotation matrix, as ROS orders it: [x, y, z, w], with w ≥ 0.
pub fn quaternion_xyzw(r: &Matrix3<f64>) -> [f64; 4] {
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*r));
    let sign = if q.w < 0.0 { -1.0 } else { 1.0 };
    [sign * q.i, sign * q.j, sign * q.k, sign * q.w]
}

/// Rotation matrix of a unit quaternion given as [x, y, z, w] (normalised here).
pub fn matrix_from_xyzw(q: &[f64; 4]) -> Matrix3<f64> {
    let uq = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[3], q[0], q[1], q[2]));
    uq.to_rotation_matrix().into_inner()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coordinate_axes_match_rodrigues() {
        let o = rodrigues(&Vector3::new(0.3, -0.5, 0.8).normalize(), 0.7);
        for (axis, u) in [(Axis::X, Vector3::x()), (Axis::Y, Vector3::y()), (Axis::Z, Vector3::z())] {
            let (s, c) = sin_cos(1.1);
            let expect = o * rodrigues(&u, 1.1);
            assert!((axis.post_multiply(&o, s, c) - expect).norm() < 1e-15);
            assert!((axis.rotation(s, c) - rodrigues(&u, 1.1)).norm() < 1e-15);
        }
    }

    #[test]
    fn quaternion_round_trip() {
        let r = rodrigues(&Vector3::new(1.0, 2.0, -0.5).normalize(), 2.9);
        let q = quaternion_xyzw(&r);
        assert!(q[3] >= 0.0);
        assert!((matrix_from_xyzw(&q) - r).norm() < 1e-14);
    }
}
