//! The zero-moment point of a robot's motion: the point of the floor about which the
//! ground's net wrench on the robot has no horizontal moment (Vukobratović; with the
//! centroidal momentum, Orin & Goswami 2013, section 5: the ZMP from ḣ_G).
//!
//! The Newton–Euler equations of the whole robot about its CoM G give the ground's net
//! wrench from the centroidal momentum rate alone: the force f = ṗ − m g (ṗ = m c̈) and the
//! moment about G, n_G = ḣ_G (gravity has none about G). About a point P the moment is
//! n_P = n_G + (G − P) × f; in axes (t₁, t₂, n) with n the upward normal and P − O
//! tangent to the floor through O, n_P's tangent components vanish at
//!
//!   u₁ = d₁ − (d_n f₁ + n_G·t₂) / f_n,   u₂ = d₂ − (d_n f₂ − n_G·t₁) / f_n,
//!
//! u = P − O, d = G − O (on flat ground the cart-table's x − z ẍ/(z̈ + g) − L̇_y/(m(z̈ + g))).
//! A ground that carries no weight (f_n ≤ 0: a jump, a fall) has no ZMP.

use crate::multibody::data::Force;
use crate::error::Error;
use crate::multibody::robot::Robot;
use nalgebra::Vector3;

/// Unit vectors t₁, t₂ with t₁ × t₂ = n (n a unit vector).
fn tangents(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    // The axis least aligned with n keeps the cross product well conditioned.
    let a = if n.x.abs() <= n.y.abs() && n.x.abs() <= n.z.abs() {
        Vector3::x()
    } else if n.y.abs() <= n.z.abs() {
        Vector3::y()
    } else {
        Vector3::z()
    };
    let t2 = n.cross(&a).normalize();
    (t2.cross(n), t2)
}

/// The ZMP of a motion of `robot` whose CoM is at `com` and whose centroidal momentum
/// changes at `rate` (linear: ṗ = m c̈, angular: ḣ_G about the CoM, both in one frame and
/// gravity left out, as [`crate::algorithm::centroidal_momentum_rate`] gives them): the point of the
/// plane through `floor` normal to `up` (the unit vector against gravity, in the same
/// frame) where the ground's moment has no component along the plane. Gravity is the
/// robot's, along −`up`. Refused when `up` is no unit vector, an input is not finite, or
/// the ground would have to pull (its normal force ≤ 0).
///
/// ```
/// use biped_model::data::Force;
/// use biped_model::zero_moment_point::zero_moment_point;
/// use biped_model::Model;
/// use nalgebra::Vector3;
/// let robot = Model::thesis().robot;
/// let (com, up, floor) = (Vector3::new(0.1, -0.2, 1.5), Vector3::z(), Vector3::new(0.0, 0.0, -0.5));
/// // At rest the ZMP is under the CoM.
/// let zmp = zero_moment_point(&robot, &com, &Force::default(), &up, &floor).unwrap();
/// assert!((zmp - Vector3::new(0.1, -0.2, -0.5)).norm() < 1e-12);
/// // Accelerating forward at a, it moves back by h a / g (the cart-table model).
/// let a = 1.0;
/// let rate = Force { linear: Vector3::new(robot.total_mass * a, 0.0, 0.0), angular: Vector3::zeros() };
/// let zmp = zero_moment_point(&robot, &com, &rate, &up, &floor).unwrap();
/// assert!((zmp.x - (0.1 - 2.0 * a / robot.gravity)).abs() < 1e-12);
/// ```
pub fn zero_moment_point(
    robot: &Robot,
    com: &Vector3<f64>,
    rate: &Force,
    up: &Vector3<f64>,
    floor: &Vector3<f64>,
) -> Result<Vector3<f64>, Error> {
    let finite = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
    if ![com, &rate.linear, &rate.angular, up, floor].into_iter().all(finite) {
        return Err(Error::Domain("zero-moment point: the CoM, the momentum rate, the floor and its normal must be finite".into()));
    }
    if (up.norm() - 1.0).abs() > 1e-9 {
        return Err(Error::Domain(format!("zero-moment point: the floor's normal must be a unit vector, its norm is {}", up.norm())));
    }
    let force = rate.linear + up * (robot.total_mass * robot.gravity);
    let (t1, t2) = tangents(up);
    let fz = force.dot(up);
    if !(fz > 1e-12 * robot.total_mass * robot.gravity.max(1.0)) {
        return Err(Error::Domain(format!(
            "zero-moment point: the ground carries no weight (normal force {fz} N): the ZMP is undefined"
        )));
    }
    let d = com - floor;
    let (dx, dy, dz) = (d.dot(&t1), d.dot(&t2), d.dot(up));
    let (fx, fy) = (force.dot(&t1), force.dot(&t2));
    let (nx, ny) = (rate.angular.dot(&t1), rate.angular.dot(&t2));
    // n_P · t₁ = n_x + (d − u)_y f_z − d_z f_y = 0, n_P · t₂ = n_y + d_z f_x − (d − u)_x f_z = 0
    let ux = dx - (dz * fx + ny) / fz;
    let uy = dy - (dz * fy - nx) / fz;
    let p = floor + t1 * ux + t2 * uy;
    if !finite(&p) {
        return Err(Error::Domain("zero-moment point: not finite (the momentum rate overflows)".into()));
    }
    Ok(p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::thesis::model::Model;

    /// The moment of the ground's wrench about the ZMP, computed directly: no part along
    /// the floor.
    #[test]
    fn no_tangential_moment_about_it_on_a_tilted_floor() {
        let robot = Model::thesis().robot;
        let up = Vector3::new(0.2, -0.3, 0.9).normalize();
        let com = Vector3::new(0.3, 0.1, 1.2);
        let floor = Vector3::new(-0.1, 0.2, 0.05);
        let rate = Force { linear: Vector3::new(3.0, -2.0, 5.0), angular: Vector3::new(0.7, -1.1, 0.4) };
        let p = zero_moment_point(&robot, &com, &rate, &up, &floor).unwrap();
        assert!((p - floor).dot(&up).abs() < 1e-12, "on the floor");
        let f = rate.linear + up * robot.total_mass * robot.gravity;
        let n = rate.angular + (com - p).cross(&f);
        let tangential = n - up * n.dot(&up);
        assert!(tangential.norm() < 1e-12, "{tangential:?}");
    }

    #[test]
    fn refused_without_weight_or_with_bad_input() {
        let robot = Model::thesis().robot;
        let fall = Force { linear: Vector3::new(0.0, 0.0, -robot.total_mass * robot.gravity), angular: Vector3::zeros() };
        let e = zero_moment_point(&robot, &Vector3::z(), &fall, &Vector3::z(), &Vector3::zeros()).unwrap_err();
        assert!(e.to_string().contains("no weight"), "{e}");
        let e = zero_moment_point(&robot, &Vector3::z(), &Force::default(), &Vector3::new(0.0, 0.0, 2.0), &Vector3::zeros()).unwrap_err();
        assert!(e.to_string().contains("unit vector"), "{e}");
        let e = zero_moment_point(&robot, &Vector3::new(f64::NAN, 0.0, 1.0), &Force::default(), &Vector3::z(), &Vector3::zeros()).unwrap_err();
        assert!(e.to_string().contains("finite"), "{e}");
    }
}
