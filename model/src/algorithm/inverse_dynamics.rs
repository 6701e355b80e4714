//! Recursive Newton–Euler inverse dynamics on any tree (Featherstone, RBDA table 5.1),
//! in body coordinates as Pinocchio's `rnea`: τ = M(q) q̈ + C(q, q̇) q̇ + g(q), with the
//! root fixed (gravity along −z of the root) or free-flying.
//!
//! Floating-base quantities follow Pinocchio's free-flyer: the root pose as a position
//! and a unit quaternion (x, y, z, w) in a world whose z is up; its spatial velocity, the
//! time derivative of that and the base wrench in the root frame, linear part first.
//! Gravity enters as an upward acceleration of the root (RBDA section 5.3).

use crate::algorithm::centre_of_mass::{gravity_from_moments, subtree_moments};
use crate::multibody::data::{Data, Force, Motion};
use crate::error::Error;
use crate::algorithm::kinematics::{body_poses, check_input, joint_transform};
use crate::multibody::data::with_full;
use crate::multibody::robot::{JointType, Robot};
use crate::spatial::so3;
use crate::spatial::transform::{rotate, rotate_transposed};
use nalgebra::Vector3;

/// A spatial vector: linear part first, as Pinocchio prints them.
pub type Spatial = [f64; 6];

/// The free-flying root: pose in the world (z up), spatial velocity and acceleration in
/// the root frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BaseState {
    pub position: [f64; 3],
    /// Unit quaternion (x, y, z, w); normalised before use.
    pub orientation: [f64; 4],
    pub velocity: Spatial,
    pub acceleration: Spatial,
}

impl Default for BaseState {
    fn default() -> Self {
        BaseState { position: [0.0; 3], orientation: [0.0, 0.0, 0.0, 1.0], velocity: [0.0; 6], acceleration: [0.0; 6] }
    }
}

impl BaseState {
    pub fn check(&self) -> Result<(), Error> {
        crate::error::check_finite("base position", &self.position)?;
        crate::error::check_finite("base orientation", &self.orientation)?;
        crate::error::check_finite("base velocity", &self.velocity)?;
        crate::error::check_finite("base acceleration", &self.acceleration)?;
        so3::normalized_xyzw(&self.orientation).map(|_| ())
    }

    /// The root's orientation in the world (the quaternion normalised).
    pub fn rotation(&self) -> Result<nalgebra::Matrix3<f64>, Error> {
        let unit = so3::normalized_xyzw(&self.orientation)?;
        Ok(so3::matrix_from_xyzw(&unit))
    }

    /// The root's pose in the world.
    pub fn pose(&self) -> Result<crate::spatial::transform::Transform, Error> {
        crate::spatial::transform::Transform::from_position_xyzw(self.position, &self.orientation)
    }

    /// Gravity's upward acceleration seen from the root: Rᵀ (0, 0, g).
    pub(crate) fn gravity_up(&self, g: f64) -> Result<Vector3<f64>, Error> {
        let unit = so3::normalized_xyzw(&self.orientation)?;
        Ok(so3::matrix_from_xyzw(&unit).transpose() * Vector3::new(0.0, 0.0, g))
    }
}

#[inline(always)]
pub(crate) fn cross_motion_force(v: &Motion, f: &Force) -> Force {
    // v ×* f (RBDA eq 2.32, linear part first).
    Force { linear: v.angular.cross(&f.linear), angular: v.angular.cross(&f.angular) + v.linear.cross(&f.linear) }
}

/// The recursion proper: root motion (v0, a0 with gravity folded in) → data.tau, and the
/// root's total wrench.
fn newton_euler(robot: &Robot, data: &mut Data, q: &[f64], qd: &[f64], qdd: &[f64], v0: Motion, a0: Motion, with_root: bool) -> Force {
    forward_pass(robot, data, q, qd, qdd, v0, a0, with_root);
    backward_pass(robot, data)
}

/// RNEA's forward sweep: per body its velocity, acceleration and net force I a + v ×* I v
/// (body frame), and the joint transforms.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn forward_pass(robot: &Robot, data: &mut Data, q: &[f64], qd: &[f64], qdd: &[f64], v0: Motion, a0: Motion, with_root: bool) {
    data.velocity[0] = v0;
    data.acceleration[0] = a0;
    let root = &robot.bodies[0];
    data.force[0] = if with_root && !root.massless { body_force(&root.spatial, &v0, &a0) } else { Force::default() };
    for (j, joint) in robot.joints.iter().enumerate() {
        let b = j + 1;
        let x = joint_transform(joint, q[j]);
        data.joint_transform[j] = x;
        let (vp, ap) = (data.velocity[joint.parent], data.acceleration[joint.parent]);
        let sp = joint.sparse_rotation;
        let rt = |u: &Vector3<f64>| rotate_transposed(sp, &x.rotation, u);
        // Motion into the child frame: X⁻¹ v = (Rᵀ(ν + ω × t), Rᵀ ω).
        let mut v = Motion { linear: rt(&(vp.linear + vp.angular.cross(&x.translation))), angular: rt(&vp.angular) };
        let mut a = Motion { linear: rt(&(ap.linear + ap.angular.cross(&x.translation))), angular: rt(&ap.angular) };
        let s = joint.axis;
        match joint.kind {
            JointType::Prismatic => {
                let w = s * qd[j];
                // a = X a_p + S q̈ + v × S q̇, with v × (w, 0) = (ω × w, 0).
                a.linear += s * qdd[j] + v.angular.cross(&w);
                v.linear += w;
            }
            _ => {
                let w = s * qd[j];
                v.angular += w;
                // v × (0, w) = (ν × w, ω × w).
                a.linear += v.linear.cross(&w);
                a.angular += s * qdd[j] + v.angular.cross(&w);
            }
        }
        data.velocity[b] = v;
        data.acceleration[b] = a;
        let body = &robot.bodies[b];
        data.force[b] = if body.massless { Force::default() } else { body_force(&body.spatial, &v, &a) };
    }
}

/// RNEA's backward sweep: joint torques into `data.tau`, the root's total wrench returned.
#[inline(always)]
fn backward_pass(robot: &Robot, data: &mut Data) -> Force {
    for (j, joint) in robot.joints.iter().enumerate().rev() {
        let b = j + 1;
        let f = data.force[b];
        data.tau[j] = match joint.kind {
            JointType::Prismatic => joint.axis.dot(&f.linear),
            _ => joint.axis.dot(&f.angular),
        };
        // The wrench passed to the parent: X* f = (R f, R n + t × R f).
        let x = &data.joint_transform[j];
        let sp = joint.sparse_rotation;
        let lin = rotate(sp, &x.rotation, &f.linear);
        let ang = rotate(sp, &x.rotation, &f.angular) + x.translation.cross(&lin);
        let fp = &mut data.force[joint.parent];
        fp.linear += lin;
        fp.angular += ang;
    }
    data.force[0]
}

/// f = I a + v ×* I v (RBDA eq 5.9).
#[inline(always)]
pub(crate) fn body_force(inertia: &crate::multibody::data::SpatialInertia, v: &Motion, a: &Motion) -> Force {
    let h = inertia.apply(v);
    let ia = inertia.apply(a);
    let c = cross_motion_force(v, &h);
    Force { linear: ia.linear + c.linear, angular: ia.angular + c.angular }
}

/// τ = Gᵀ τ_full after a full-coordinate pass (nothing to do without mimic joints).
#[inline(always)]
fn fold_tau(robot: &Robot, data: &mut Data) {
    if !robot.mimic.is_identity() {
        robot.mimic.fold_forces(data.full.tau.as_slice(), data.tau.as_mut_slice());
    }
}

fn check_all(robot: &Robot, data: &Data, q: &[f64], qd: &[f64], qdd: &[f64]) -> Result<(), Error> {
    check_input(robot, data, "q", q)?;
    check_input(robot, data, "qd", qd)?;
    check_input(robot, data, "qdd", qdd)
}

fn check_output(what: &str, values: &[f64]) -> Result<(), Error> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(Error::Domain(format!("{what}[{i}] overflows (got {}): the inputs are too large", values[i]))),
    }
}

/// τ (into `data.tau`) for a root fixed in the world, the world's z up.
pub fn rnea(robot: &Robot, data: &mut Data, q: &[f64], qd: &[f64], qdd: &[f64]) -> Result<(), Error> {
    check_all(robot, data, q, qd, qdd)?;
    let a0 = Motion { linear: Vector3::new(0.0, 0.0, robot.gravity), angular: Vector3::zeros() };
    with_full(robot, data, q, qd, qdd, |data, q, qd, qdd| newton_euler(robot, data, q, qd, qdd, Motion::default(), a0, false));
    fold_tau(robot, data);
    check_output("joint torques", data.tau.as_slice())
}

/// τ (into `data.tau`) and the base wrench (returned, also in `data.base_wrench`) for a
/// free-flying root.
pub fn rnea_floating(robot: &Robot, data: &mut Data, base: &BaseState, q: &[f64], qd: &[f64], qdd: &[f64]) -> Result<Spatial, Error> {
    check_all(robot, data, q, qd, qdd)?;
    base.check()?;
    let v0 = Motion::from_array(&base.velocity);
    let mut a0 = Motion::from_array(&base.acceleration);
    a0.linear += base.gravity_up(robot.gravity)?;
    let wrench = with_full(robot, data, q, qd, qdd, |data, q, qd, qdd| newton_euler(robot, data, q, qd, qdd, v0, a0, true)).to_array();
    fold_tau(robot, data);
    data.base_wrench = wrench;
    check_output("joint torques", data.tau.as_slice())?;
    check_output("base wrench", &wrench)?;
    Ok(wrench)
}

/// g(q) (into `data.tau`) for the fixed root: the torques that hold the robot at rest.
pub fn gravity_torques(robot: &Robot, data: &mut Data, q: &[f64]) -> Result<(), Error> {
    check_input(robot, data, "q", q)?;
    with_full(robot, data, q, &[], &[], |data, q, _, _| {
        body_poses(robot, data, q);
        subtree_moments(robot, data);
        gravity_from_moments(robot, data, robot.gravity);
    });
    fold_tau(robot, data);
    check_output("gravity torques", data.tau.as_slice())
}

/// The generalized gravity of a free-flying root at rest in pose `base` (velocities and
/// accelerations ignored): τ into `data.tau`, the base part returned. As for the fixed
/// root, ∂V/∂q with V = −M γ·c, γ the upward gravity seen from the root: each joint's
/// weighted CoM column against γ, and the whole weight acting at the CoM for the base.
pub fn gravity_torques_floating(robot: &Robot, data: &mut Data, base: &BaseState, q: &[f64]) -> Result<Spatial, Error> {
    check_input(robot, data, "q", q)?;
    base.check()?;
    let up = base.gravity_up(robot.gravity)?;
    with_full(robot, data, q, &[], &[], |data, q, _, _| {
        body_poses(robot, data, q);
        subtree_moments(robot, data);
        for j in 0..robot.njoints() {
            data.tau[j] = crate::algorithm::centre_of_mass::weighted_column(robot, data, j).dot(&up);
        }
    });
    fold_tau(robot, data);
    let force = up * robot.total_mass;
    let moment = data.subtree_moment[0].cross(&up);
    let wrench = [force.x, force.y, force.z, moment.x, moment.y, moment.z];
    data.base_wrench = wrench;
    check_output("gravity torques", data.tau.as_slice())?;
    check_output("base wrench", &wrench)?;
    Ok(wrench)
}
