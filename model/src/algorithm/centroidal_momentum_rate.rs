//! The centroidal momentum h_G and its time variation ḣ_G for given accelerations
//! (Pinocchio's `computeCentroidalMomentumTimeVariation`; Orin & Goswami 2013, eq 7:
//! ḣ_G = A_G q̈ + Ȧ_G q̇).
//!
//! RNEA's forward sweep gives every body's momentum I v and its rate I a + v ×* I v
//! (body frame, gravity left out); one backward sweep sums them, and the subtrees' first
//! moments, into the root frame (in full coordinates: a mimic joint moves with its primary). About the moving CoM G the angular rate is the rate
//! about the root origin less c × ṗ: the term ċ × p vanishes, p = m ċ being parallel to ċ.

use crate::algorithm::centroidal_map::check_momentum;
use crate::multibody::data::{Data, Force, Motion};
use crate::error::Error;
use crate::algorithm::inverse_dynamics::{forward_pass, BaseState};
use crate::algorithm::kinematics::check_input;
use crate::multibody::data::with_full;
use crate::multibody::robot::Robot;
use crate::spatial::transform::rotate;
use nalgebra::{Matrix3, Vector3};

/// The wrench f (at the child's origin, child frame) at the parent's origin, parent frame.
#[inline(always)]
fn to_parent(sparse: Option<usize>, r: &Matrix3<f64>, t: &Vector3<f64>, f: &Force) -> Force {
    let linear = rotate(sparse, r, &f.linear);
    Force { linear, angular: rotate(sparse, r, &f.angular) + t.cross(&linear) }
}

/// h and ḣ about the root origin and the first moment m c, root frame.
fn sweep(robot: &Robot, data: &mut Data, q: &[f64], qd: &[f64], qdd: &[f64], v0: Motion, a0: Motion) -> (Force, Force, Vector3<f64>) {
    forward_pass(robot, data, q, qd, qdd, v0, a0, true);
    for (b, body) in robot.bodies.iter().enumerate() {
        data.momentum[b] = if body.massless { Force::default() } else { body.spatial.apply(&data.velocity[b]) };
        data.subtree_moment[b] = body.spatial.first_moment;
    }
    for (j, joint) in robot.joints.iter().enumerate().rev() {
        let b = j + 1;
        let x = data.joint_transform[j];
        let sp = joint.sparse_rotation;
        let f = to_parent(sp, &x.rotation, &x.translation, &data.force[b]);
        let h = to_parent(sp, &x.rotation, &x.translation, &data.momentum[b]);
        let s = rotate(sp, &x.rotation, &data.subtree_moment[b]) + x.translation * robot.bodies[b].subtree_mass;
        let p = joint.parent;
        data.force[p].linear += f.linear;
        data.force[p].angular += f.angular;
        data.momentum[p].linear += h.linear;
        data.momentum[p].angular += h.angular;
        data.subtree_moment[p] += s;
    }
    (data.momentum[0], data.force[0], data.subtree_moment[0])
}

#[inline(always)]
fn about(point: &Vector3<f64>, f: &Force, r: Option<&Matrix3<f64>>) -> Force {
    let angular = f.angular - point.cross(&f.linear);
    match r {
        None => Force { linear: f.linear, angular },
        Some(r) => Force { linear: r * f.linear, angular: r * angular },
    }
}

/// h_G and ḣ_G with the root fixed, at rest (root frame), into `data.centroidal_momentum`
/// and `data.centroidal_momentum_rate`; the CoM into `data.com`.
///
/// ```
/// use biped_model::centroidal_momentum_rate::centroidal_momentum_rate;
/// use biped_model::{Data, Model};
/// let robot = Model::thesis().robot;
/// let mut data = Data::new(&robot);
/// // At rest, accelerating: ḣ's linear part is the mass times the CoM acceleration.
/// let mut qdd = [0.0; 8];
/// qdd[0] = 1.0;
/// centroidal_momentum_rate(&robot, &mut data, &[0.0; 8], &[0.0; 8], &qdd).unwrap();
/// assert!(data.centroidal_momentum.linear.norm() == 0.0);
/// assert!(data.centroidal_momentum_rate.linear.norm() > 0.0);
/// ```
pub fn centroidal_momentum_rate(robot: &Robot, data: &mut Data, q: &[f64], qd: &[f64], qdd: &[f64]) -> Result<(), Error> {
    check_input(robot, data, "q", q)?;
    check_input(robot, data, "qd", qd)?;
    check_input(robot, data, "qdd", qdd)?;
    let (h, hd, s) = with_full(robot, data, q, qd, qdd, |data, q, qd, qdd| sweep(robot, data, q, qd, qdd, Motion::default(), Motion::default()));
    let c = s / robot.total_mass;
    data.com = c;
    data.centroidal_momentum = about(&c, &h, None);
    data.centroidal_momentum_rate = about(&c, &hd, None);
    check_momentum(&data.centroidal_momentum)?;
    crate::error::check_overflow("centroidal momentum rate", &data.centroidal_momentum_rate.to_array())
}

/// The same with a free-flying root: `base` gives its pose, velocity and acceleration
/// (root frame, as the floating RNEA takes them); h_G, ḣ_G and the CoM in the world frame.
pub fn centroidal_momentum_rate_floating(
    robot: &Robot,
    data: &mut Data,
    base: &BaseState,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
) -> Result<(), Error> {
    check_input(robot, data, "q", q)?;
    check_input(robot, data, "qd", qd)?;
    check_input(robot, data, "qdd", qdd)?;
    base.check()?;
    let r = base.rotation()?;
    let v0 = Motion::from_array(&base.velocity);
    let a0 = Motion::from_array(&base.acceleration);
    let (h, hd, s) = with_full(robot, data, q, qd, qdd, |data, q, qd, qdd| sweep(robot, data, q, qd, qdd, v0, a0));
    let c = s / robot.total_mass;
    data.com = r * c + Vector3::from(base.position);
    data.centroidal_momentum = about(&c, &h, Some(&r));
    data.centroidal_momentum_rate = about(&c, &hd, Some(&r));
    check_momentum(&data.centroidal_momentum)?;
    crate::error::check_overflow("centroidal momentum rate", &data.centroidal_momentum_rate.to_array())
}
