//! Where the ground pushes: the centre of pressure of a contact wrench on a plane, and the
//! zero-moment point of several (Vukobratović & Borovac 2004, "Zero-moment point — thirty
//! five years of its life"; Sardain & Bessonnet 2004 for the CoP/ZMP equivalence on a
//! common plane).
//!
//! A wrench (force f, moment τ_o about a point o) acting on a body is, seen from a point c,
//! the same force with the moment τ_c = τ_o + (o − c) × f. On a plane through p with unit
//! normal n, the point c = p + r (r ⊥ n) about which the moment has no component in the
//! plane satisfies n × τ_c = 0, which gives
//!
//! r = n × τ_p / (n · f),   τ_p = τ_o + (o − p) × f,
//!
//! defined when the force presses on the plane (n · f > 0: the ground pushes, it never
//! pulls). The ZMP of several contacts is the same point for their sum about p. Pure
//! geometry: no model, no workspace, nothing allocated.

use nalgebra::Vector3;

/// A plane: a point on it and its unit normal (the side the ground pushes towards).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    pub point: Vector3<f64>,
    pub normal: Vector3<f64>,
}

/// A wrench the ground exerts: force and moment about `point`, all in one frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PointWrench {
    pub point: Vector3<f64>,
    pub force: Vector3<f64>,
    pub torque: Vector3<f64>,
}

impl PointWrench {
    /// The moment of the wrench about `c`: τ_c = τ_o + (o − c) × f.
    pub fn moment_about(&self, c: &Vector3<f64>) -> Vector3<f64> {
        self.torque + (self.point - c).cross(&self.force)
    }
}

/// The force along the plane's normal and the point of the plane about which a force `f`
/// with moment `tau_p` about the plane's point has no in-plane moment.
fn on_plane(plane: &Plane, f: &Vector3<f64>, tau_p: &Vector3<f64>) -> Option<Vector3<f64>> {
    let fn_ = plane.normal.dot(f);
    if !(fn_ > 0.0) {
        return None;
    }
    let c = plane.point + plane.normal.cross(tau_p) / fn_;
    c.iter().all(|x| x.is_finite()).then_some(c)
}

/// The centre of pressure of one contact wrench on `plane`; None when the force does not
/// press on the plane (n · f ≤ 0) or the result is not finite.
///
/// ```
/// use biped_model::centre_of_pressure::{centre_of_pressure, Plane, PointWrench};
/// use nalgebra::Vector3;
/// // 100 N up, measured at a sensor 5 cm above the floor, with a moment of 2 N·m about y:
/// // n × τ = z × (0, 2, 0) = (−2, 0, 0), so the pressure sits 2/100 m towards −x.
/// let floor = Plane { point: Vector3::zeros(), normal: Vector3::z() };
/// let w = PointWrench { point: Vector3::new(0.0, 0.0, 0.05), force: Vector3::new(0.0, 0.0, 100.0), torque: Vector3::new(0.0, 2.0, 0.0) };
/// let c = centre_of_pressure(&floor, &w).unwrap();
/// assert!((c - Vector3::new(-0.02, 0.0, 0.0)).norm() < 1e-15);
/// // A foot in the air (or a sensor with the wrong sign) has none.
/// assert!(centre_of_pressure(&floor, &PointWrench { force: -w.force, ..w }).is_none());
/// ```
pub fn centre_of_pressure(plane: &Plane, w: &PointWrench) -> Option<Vector3<f64>> {
    on_plane(plane, &w.force, &w.moment_about(&plane.point))
}

/// The zero-moment point of the contact wrenches `ws` on `plane`: the point of the plane
/// about which their sum has no in-plane moment; None when the total force does not press
/// on the plane.
///
/// ```
/// use biped_model::centre_of_pressure::{zero_moment_point, Plane, PointWrench};
/// use nalgebra::Vector3;
/// // Two feet, 300 N at x = 0.1 and 100 N at x = −0.1, pushing straight up: the ZMP is
/// // their force-weighted mean, x = (300·0.1 − 100·0.1) / 400 = 0.05.
/// let floor = Plane { point: Vector3::zeros(), normal: Vector3::z() };
/// let up = |x: f64, f: f64| PointWrench { point: Vector3::new(x, 0.0, 0.0), force: Vector3::new(0.0, 0.0, f), torque: Vector3::zeros() };
/// let z = zero_moment_point(&floor, &[up(0.1, 300.0), up(-0.1, 100.0)]).unwrap();
/// assert!((z - Vector3::new(0.05, 0.0, 0.0)).norm() < 1e-15);
/// ```
pub fn zero_moment_point(plane: &Plane, ws: &[PointWrench]) -> Option<Vector3<f64>> {
    let mut f = Vector3::zeros();
    let mut tau = Vector3::zeros();
    for w in ws {
        f += w.force;
        tau += w.moment_about(&plane.point);
    }
    on_plane(plane, &f, &tau)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
        Vector3::new(x, y, z)
    }

    /// Worked by hand: a sensor at o = (0.1, −0.2, 0.3) reads f = (3, −4, 50) N and
    /// τ_o = (1, 2, 0.5) N·m; the plane z = 0.05 through p = (0.02, 0.01, 0.05).
    /// o − p = (0.08, −0.21, 0.25); (o − p) × f = (−0.21·50 − 0.25·(−4), 0.25·3 − 0.08·50,
    /// 0.08·(−4) − (−0.21)·3) = (−9.5, −3.25, 0.31); τ_p = (−8.5, −1.25, 0.81);
    /// z × τ_p = (1.25, −8.5, 0); r = that / 50 = (0.025, −0.17, 0); c = (0.045, −0.16, 0.05).
    #[test]
    fn centre_of_pressure_by_hand() {
        let plane = Plane { point: v(0.02, 0.01, 0.05), normal: Vector3::z() };
        let w = PointWrench { point: v(0.1, -0.2, 0.3), force: v(3.0, -4.0, 50.0), torque: v(1.0, 2.0, 0.5) };
        let c = centre_of_pressure(&plane, &w).unwrap();
        assert!((c - v(0.045, -0.16, 0.05)).norm() < 1e-14, "{c}");
        // About the CoP the in-plane moment vanishes, and the CoP lies on the plane.
        let m = w.moment_about(&c);
        assert!(m.x.abs() < 1e-13 && m.y.abs() < 1e-13, "{m}");
        assert!((c - plane.point).dot(&plane.normal).abs() < 1e-15);
    }

    /// A tilted sole: the plane's normal along (0, sin a, cos a). The CoP is on that
    /// plane and the moment about it is along the normal only.
    #[test]
    fn centre_of_pressure_on_a_tilted_plane() {
        let a: f64 = 0.3;
        let n = v(0.0, a.sin(), a.cos());
        let plane = Plane { point: v(0.5, 0.1, -0.9), normal: n };
        let w = PointWrench { point: v(0.45, 0.12, -0.8), force: v(5.0, 20.0, 200.0), torque: v(-3.0, 4.0, 1.0) };
        let c = centre_of_pressure(&plane, &w).unwrap();
        assert!((c - plane.point).dot(&n).abs() < 1e-14);
        let m = w.moment_about(&c);
        assert!(n.cross(&m).norm() < 1e-12, "{m}");
        // pulling: none; sideways only: none
        assert!(centre_of_pressure(&plane, &PointWrench { force: -w.force, ..w }).is_none());
        let side = n.cross(&Vector3::x()) * 10.0;
        assert!(centre_of_pressure(&plane, &PointWrench { force: side, ..w }).is_none());
        assert!(centre_of_pressure(&plane, &PointWrench { torque: v(f64::NAN, 0.0, 0.0), ..w }).is_none());
    }

    /// The ZMP of two wrenches is the CoP of their sum, and for two vertical pushes with
    /// no moments it is their force-weighted mean on the plane (by hand: feet at
    /// (0, 0.1, 0.02) with 300 N and (0.2, −0.1, 0.0) with 100 N, floor z = 0:
    /// ((0 · 300 + 0.2 · 100) / 400, (0.1 · 300 − 0.1 · 100) / 400) = (0.05, 0.05)).
    #[test]
    fn zmp_of_two_feet() {
        let floor = Plane { point: v(0.3, -0.4, 0.0), normal: Vector3::z() };
        let l = PointWrench { point: v(0.0, 0.1, 0.02), force: v(0.0, 0.0, 300.0), torque: Vector3::zeros() };
        let r = PointWrench { point: v(0.2, -0.1, 0.0), force: v(0.0, 0.0, 100.0), torque: Vector3::zeros() };
        let z = zero_moment_point(&floor, &[l, r]).unwrap();
        assert!((z - v(0.05, 0.05, 0.0)).norm() < 1e-15, "{z}");
        // With moments and shear: about the ZMP the total in-plane moment vanishes.
        let l = PointWrench { torque: v(3.0, -2.0, 1.0), force: v(10.0, -5.0, 300.0), ..l };
        let r = PointWrench { torque: v(-1.0, 4.0, 0.0), force: v(-2.0, 7.0, 100.0), ..r };
        let z = zero_moment_point(&floor, &[l, r]).unwrap();
        let m = l.moment_about(&z) + r.moment_about(&z);
        assert!(m.x.abs() < 1e-12 && m.y.abs() < 1e-12 && z.z == 0.0, "{m} {z}");
        // one foot: its CoP
        assert_eq!(zero_moment_point(&floor, &[l]), centre_of_pressure(&floor, &l));
        assert!(zero_moment_point(&floor, &[]).is_none());
    }
}
