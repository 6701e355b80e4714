//! Rigid transforms (SE(3) as a rotation matrix and a translation) and the joint axes
//! the engine rotates about. A transform `a_M_b` maps coordinates in frame b to frame a,
//! as Pinocchio's `SE3` does: p_a = R p_b + t.

use crate::spatial::so3;
use nalgebra::{Matrix3, Vector3};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    pub rotation: Matrix3<f64>,
    pub translation: Vector3<f64>,
}

impl Default for Transform {
    fn default() -> Self {
        Transform::IDENTITY
    }
}

impl Transform {
    pub const IDENTITY: Transform = Transform {
        rotation: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        translation: Vector3::new(0.0, 0.0, 0.0),
    };

    pub fn new(rotation: Matrix3<f64>, translation: Vector3<f64>) -> Transform {
        Transform { rotation, translation }
    }

    pub fn from_translation(translation: Vector3<f64>) -> Transform {
        Transform { rotation: Matrix3::identity(), translation }
    }

    /// URDF's `<origin xyz rpy>`: R = Rz(yaw) Ry(pitch) Rx(roll), fixed axes.
    pub fn from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Transform {
        let (sr, cr) = rpy[0].sin_cos();
        let (sp, cp) = rpy[1].sin_cos();
        let (sy, cy) = rpy[2].sin_cos();
        let rotation = Matrix3::new(
            cy * cp,
            cy * sp * sr - sy * cr,
            cy * sp * cr + sy * sr,
            sy * cp,
            sy * sp * sr + cy * cr,
            sy * sp * cr - cy * sr,
            -sp,
            cp * sr,
            cp * cr,
        );
        Transform { rotation, translation: Vector3::from(xyz) }
    }

    /// Position and quaternion (x, y, z, w; any non-zero scale), as ROS and Pinocchio's
    /// free-flyer carry them. A zero or non-finite quaternion, or a non-finite position,
    /// is refused by name.
    pub fn from_position_xyzw(position: [f64; 3], xyzw: &[f64; 4]) -> Result<Transform, crate::Error> {
        crate::error::check_finite("base position", &position)?;
        let unit = so3::normalized_xyzw(xyzw)?;
        Ok(Transform { rotation: so3::matrix_from_xyzw(&unit), translation: Vector3::from(position) })
    }

    /// self ∘ other: a_M_c = a_M_b · b_M_c.
    #[inline]
    pub fn compose(&self, other: &Transform) -> Transform {
        Transform { rotation: self.rotation * other.rotation, translation: self.rotation * other.translation + self.translation }
    }

    pub fn inverse(&self) -> Transform {
        let rt = self.rotation.transpose();
        Transform { rotation: rt, translation: -(rt * self.translation) }
    }

    /// The pose of `child` seen from `self` (TF's parent → child transform): self⁻¹ · child.
    pub fn relative(&self, child: &Transform) -> Transform {
        let rt = self.rotation.transpose();
        Transform { rotation: rt * child.rotation, translation: rt * (child.translation - self.translation) }
    }

    #[inline]
    pub fn act(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * p + self.translation
    }

    pub fn is_identity(&self) -> bool {
        self.rotation == Matrix3::identity() && self.translation == Vector3::zeros()
    }

    /// Orientation as a unit quaternion (x, y, z, w), w ≥ 0.
    pub fn quaternion_xyzw(&self) -> [f64; 4] {
        so3::quaternion_xyzw(&self.rotation)
    }
}

/// A joint axis, classified once so that the hot loops rotate about coordinate axes with
/// two columns of work instead of a full Rodrigues product (Pinocchio's RX/RY/RZ).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AxisKind {
    /// ±x, ±y, ±z: the coordinate index and the sign.
    Aligned(usize, f64),
    /// Any other unit vector with its precomputed [u]× and [u]×².
    General { k: Matrix3<f64>, k2: Matrix3<f64> },
}

/// R · Rot(e_I, θ): column I kept, columns A, B turned in their plane. Const indices let
/// the compiler lay the six products out without index arithmetic.
#[inline(always)]
fn turn_columns<const I: usize, const A: usize, const B: usize>(r: Option<&Matrix3<f64>>, s: f64, c: f64) -> Matrix3<f64> {
    match r {
        None => {
            let mut m = Matrix3::identity();
            m[(A, A)] = c;
            m[(B, A)] = s;
            m[(A, B)] = -s;
            m[(B, B)] = c;
            m
        }
        Some(r) => {
            let mut m = *r;
            for row in 0..3 {
                let (ca, cb) = (r[(row, A)], r[(row, B)]);
                m[(row, A)] = ca * c + cb * s;
                m[(row, B)] = cb * c - ca * s;
            }
            m
        }
    }
}

impl AxisKind {
    pub fn classify(u: &Vector3<f64>) -> AxisKind {
        for i in 0..3 {
            let (a, b) = ((i + 1) % 3, (i + 2) % 3);
            if u[a] == 0.0 && u[b] == 0.0 && u[i].abs() == 1.0 {
                return AxisKind::Aligned(i, u[i]);
            }
        }
        let k = so3::skew(u);
        AxisKind::General { k, k2: k * k }
    }

    /// The coordinate index of an aligned axis.
    pub fn aligned_index(&self) -> Option<usize> {
        match *self {
            AxisKind::Aligned(i, _) => Some(i),
            AxisKind::General { .. } => None,
        }
    }

    /// R · Rot(u, θ) from (sin θ, cos θ), with `r` = None standing for the identity.
    #[inline(always)]
    pub fn post_rotate(&self, r: Option<&Matrix3<f64>>, s: f64, c: f64) -> Matrix3<f64> {
        match *self {
            AxisKind::Aligned(0, sign) => turn_columns::<0, 1, 2>(r, s * sign, c),
            AxisKind::Aligned(1, sign) => turn_columns::<1, 2, 0>(r, s * sign, c),
            AxisKind::Aligned(_, sign) => turn_columns::<2, 0, 1>(r, s * sign, c),
            AxisKind::General { k, k2 } => {
                // Rodrigues (eq 3): I + sin θ [u]× + (1 − cos θ) [u]×².
                let rot = Matrix3::identity() + k * s + k2 * (1.0 - c);
                match r {
                    None => rot,
                    Some(r) => r * rot,
                }
            }
        }
    }
}

/// Rᵀ v and R v for a rotation about coordinate axis `i` (`sparse`), else the full
/// products: a joint whose placement has no rotation turns vectors with four products.
#[inline(always)]
pub(crate) fn rotate_transposed(sparse: Option<usize>, r: &Matrix3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
    match sparse {
        Some(0) => Vector3::new(v.x, r[(1, 1)] * v.y + r[(2, 1)] * v.z, r[(1, 2)] * v.y + r[(2, 2)] * v.z),
        Some(1) => Vector3::new(r[(0, 0)] * v.x + r[(2, 0)] * v.z, v.y, r[(0, 2)] * v.x + r[(2, 2)] * v.z),
        Some(_) => Vector3::new(r[(0, 0)] * v.x + r[(1, 0)] * v.y, r[(0, 1)] * v.x + r[(1, 1)] * v.y, v.z),
        None => r.tr_mul(v),
    }
}

#[inline(always)]
pub(crate) fn rotate(sparse: Option<usize>, r: &Matrix3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
    match sparse {
        Some(0) => Vector3::new(v.x, r[(1, 1)] * v.y + r[(1, 2)] * v.z, r[(2, 1)] * v.y + r[(2, 2)] * v.z),
        Some(1) => Vector3::new(r[(0, 0)] * v.x + r[(0, 2)] * v.z, v.y, r[(2, 0)] * v.x + r[(2, 2)] * v.z),
        Some(_) => Vector3::new(r[(0, 0)] * v.x + r[(0, 1)] * v.y, r[(1, 0)] * v.x + r[(1, 1)] * v.y, v.z),
        None => r * v,
    }
}
