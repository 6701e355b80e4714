//! Rotations: Rodrigues' formula (eq 3), rotations about coordinate axes, and the
//! conversion to unit quaternions that ROS messages carry.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

/// The unit vector along `v`, or None when `v` is zero or not finite. Divided by its
/// largest component first, so that neither squaring [1e200, 0, 0] (overflow) nor
/// [5e-324, 0, 0] (underflow) loses the direction a description gives.
///
/// ```
/// use biped_model::so3::unit_direction;
/// use nalgebra::Vector3;
/// assert_eq!(unit_direction(&Vector3::new(1e200, 0.0, 0.0)), Some(Vector3::x()));
/// assert_eq!(unit_direction(&Vector3::new(0.0, 5e-324, 0.0)), Some(Vector3::y()));
/// assert_eq!(unit_direction(&Vector3::zeros()), None);
/// ```
pub fn unit_direction(v: &Vector3<f64>) -> Option<Vector3<f64>> {
    let scale = v.amax();
    if !(scale > 0.0 && scale.is_finite()) {
        return None;
    }
    if v.norm() == 1.0 {
        // Unit axes as given stay bit-exact (the sparse products test for them).
        return Some(*v);
    }
    let s = v / scale;
    Some(s / s.norm())
}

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
    #[inline(always)]
    pub fn rotated_by(&self, o: &Matrix3<f64>) -> Vector3<f64> {
        match self {
            Axis::X => o.column(0).into(),
            Axis::Y => o.column(1).into(),
            Axis::Z => o.column(2).into(),
            Axis::General { u, .. } => o * u,
        }
    }

    /// R(axis, θ) from (sin θ, cos θ).
    #[inline(always)]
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
    #[inline(always)]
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

/// (sin θ, cos θ) together. Forward kinematics spends most of its time here (eight
/// joints), so the common case gets a branch-light kernel: Cody–Waite reduction by π/2
/// and fdlibm's minimax polynomials on [−π/4, π/4] (error within about 1 ulp of the
/// correctly rounded value). Huge or non-finite angles go to the platform's libm.
#[inline]
pub fn sin_cos(theta: f64) -> (f64, f64) {
    if !(theta.abs() < REDUCTION_LIMIT) {
        return theta.sin_cos();
    }
    // θ = k π/2 + r, with π/2 split in three so that k·P1 is exact for |k| < 2^20.
    const TWO_OVER_PI: f64 = std::f64::consts::FRAC_2_PI;
    const P1: f64 = 1.570_796_326_734_125_614_17e0;
    const P2: f64 = 6.077_100_506_303_965_976_6e-11;
    const P3: f64 = 2.022_266_248_711_166_455_8e-21;
    // Round to nearest by the 1.5·2^52 trick: `f64::round` is a libm call on baseline x86-64.
    const SHIFTER: f64 = 6_755_399_441_055_744.0;
    let k = (theta * TWO_OVER_PI + SHIFTER) - SHIFTER;
    let r = ((theta - k * P1) - k * P2) - k * P3;
    let (s, c) = kernel_sin_cos(r);
    match (k as i64) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// Beyond this the three-part reduction loses exactness; libm reduces properly there.
const REDUCTION_LIMIT: f64 = 1.0e5;

/// fdlibm's __kernel_sin and __kernel_cos (tail term zero) for |r| ≤ π/4.
#[inline(always)]
fn kernel_sin_cos(r: f64) -> (f64, f64) {
    const S1: f64 = -1.666_666_666_666_663_243_48e-1;
    const S2: f64 = 8.333_333_333_322_489_461_24e-3;
    const S3: f64 = -1.984_126_982_985_794_931_34e-4;
    const S4: f64 = 2.755_731_370_707_006_767_89e-6;
    const S5: f64 = -2.505_076_025_340_686_341_95e-8;
    const S6: f64 = 1.589_690_995_211_550_102_21e-10;
    const C1: f64 = 4.166_666_666_666_660_190_37e-2;
    const C2: f64 = -1.388_888_888_887_410_957_49e-3;
    const C3: f64 = 2.480_158_728_947_672_941_78e-5;
    const C4: f64 = -2.755_731_435_139_066_330_35e-7;
    const C5: f64 = 2.087_572_321_298_174_827_90e-9;
    const C6: f64 = -1.135_964_755_778_819_482_65e-11;
    let z = r * r;
    let sr = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
    let sin = r + z * r * (S1 + z * sr);
    let cr = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let cos = w + (((1.0 - w) - hz) + z * cr);
    (sin, cos)
}

/// Unit quaternion of a rotation matrix, as ROS orders it: [x, y, z, w], with w ≥ 0.
pub fn quaternion_xyzw(r: &Matrix3<f64>) -> [f64; 4] {
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*r));
    let sign = if q.w < 0.0 { -1.0 } else { 1.0 };
    [sign * q.i, sign * q.j, sign * q.k, sign * q.w]
}

/// The unit quaternion of any finite, non-zero (x, y, z, w). Scaled by its largest
/// component first, so that neither 1e200 (whose squared norm overflows) nor 1e-200
/// (whose squared norm underflows) loses the direction.
pub fn normalized_xyzw(q: &[f64; 4]) -> Result<[f64; 4], crate::Error> {
    // f64::max skips NaN, so finiteness is checked on the components themselves.
    let scale = q.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if !q.iter().all(|v| v.is_finite()) {
        return Err(crate::Error::Domain(format!("base orientation: the quaternion is not finite (got {q:?})")));
    }
    if scale == 0.0 {
        return Err(crate::Error::Domain("base orientation: the quaternion is zero".into()));
    }
    let s = q.map(|v| v / scale);
    let n = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2] + s[3] * s[3]).sqrt();
    Ok(s.map(|v| v / n))
}

/// Rotation matrix of a quaternion given as [x, y, z, w], of any scale (normalised here
/// as [`normalized_xyzw`] does). A zero or non-finite quaternion has no rotation: the
/// result is then NaN, so callers that take a quaternion from outside check it with
/// [`normalized_xyzw`] first.
pub fn matrix_from_xyzw(q: &[f64; 4]) -> Matrix3<f64> {
    // nalgebra normalises by the plain norm, whose square overflows from about 1e154.
    let scale = q.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let q = q.map(|v| v / scale);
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
    fn sin_cos_matches_libm_to_an_ulp() {
        let mut x = 0.123_456_789f64;
        let mut worst = 0.0f64;
        for i in 0..200_000 {
            // A spread of magnitudes up to the reduction limit, both signs.
            x = (x * 1.618_033_988_749_895 + 0.318_309_886) % 1.0;
            let theta = (x - 0.5) * 2.0 * [1.0, 4.0, 100.0, 9.9e4][i % 4];
            let (s, c) = sin_cos(theta);
            worst = worst.max((s - theta.sin()).abs()).max((c - theta.cos()).abs());
        }
        assert!(worst <= 2.3e-16, "worst absolute error {worst:e}");
        for theta in [0.0, -0.0, 1e-300, std::f64::consts::FRAC_PI_4, std::f64::consts::PI, 1e5, -3e7, 1e300] {
            let (s, c) = sin_cos(theta);
            assert!((s - theta.sin()).abs() <= 2.3e-16 && (c - theta.cos()).abs() <= 2.3e-16, "{theta}");
        }
        let (s, c) = sin_cos(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
        assert!(sin_cos(f64::INFINITY).0.is_nan());
    }

    #[test]
    fn quaternion_round_trip() {
        let r = rodrigues(&Vector3::new(1.0, 2.0, -0.5).normalize(), 2.9);
        let q = quaternion_xyzw(&r);
        assert!(q[3] >= 0.0);
        assert!((matrix_from_xyzw(&q) - r).norm() < 1e-14);
    }
}
