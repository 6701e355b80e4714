//! The whole-body centre of mass and its Jacobian on any tree: ċ = J(q) q̇.
//!
//! With every axis fixed in its parent link, column j is u_j × (Σ m_k c_k − m_sub p_j) / M
//! over the bodies below joint j (a revolute joint turns its subtree about the line
//! through p_j along u_j), or u_j m_sub / M for a prismatic one: one cross product per
//! joint once the subtrees' first moments are summed.

use crate::multibody::data::Data;
use crate::error::Error;
use crate::algorithm::kinematics::{body_poses, check_input};
use crate::multibody::data::with_full;
use crate::multibody::robot::{JointType, Robot};
use nalgebra::Vector3;

/// Per body, Σ m c over its subtree (root frame), after the body poses.
#[inline]
pub(crate) fn subtree_moments(robot: &Robot, data: &mut Data) {
    for (b, body) in robot.bodies.iter().enumerate() {
        let pose = &data.body_pose[b];
        data.subtree_moment[b] =
            if body.inertial.mass != 0.0 { pose.rotation * body.spatial.first_moment + pose.translation * body.inertial.mass } else { Vector3::zeros() };
    }
    for (j, joint) in robot.joints.iter().enumerate().rev() {
        let m = data.subtree_moment[j + 1];
        data.subtree_moment[joint.parent] += m;
    }
}

/// Column j of the CoM Jacobian, times the total mass.
#[inline(always)]
pub(crate) fn weighted_column(robot: &Robot, data: &Data, j: usize) -> Vector3<f64> {
    let joint = &robot.joints[j];
    let pose = &data.body_pose[j + 1];
    let m_sub = robot.bodies[j + 1].subtree_mass;
    let u = joint.axis_in(&pose.rotation);
    match joint.kind {
        JointType::Prismatic => u * m_sub,
        _ => u.cross(&(data.subtree_moment[j + 1] - pose.translation * m_sub)),
    }
}

/// Forward kinematics, the CoM and its Jacobian (3 × nv, independent coordinates, root
/// frame) into `data`.
pub fn com_jacobian(robot: &Robot, data: &mut Data, q: &[f64]) -> Result<(), Error> {
    check_input(robot, data, "q", q)?;
    with_full(robot, data, q, &[], &[], |data, q, _, _| {
        body_poses(robot, data, q);
        subtree_moments(robot, data);
        let inv = 1.0 / robot.total_mass;
        data.com = data.subtree_moment[0] * inv;
        for j in 0..robot.njoints() {
            let col = weighted_column(robot, data, j) * inv;
            data.com_jacobian.set_column(j, &col);
        }
    });
    if !robot.mimic.is_identity() {
        // J G: a mimic joint's column adds, scaled, to the one it follows.
        robot.mimic.fold_columns(&data.full.com_jacobian, &mut data.com_jacobian, 0);
    }
    crate::error::check_overflow("centre of mass", data.com.as_slice())?;
    crate::error::check_overflow("CoM Jacobian", data.com_jacobian.as_slice())
}

/// The CoM Jacobian of a free-flying root at `base` (world frame, 3 × (6 + nq), into
/// `data.com_jacobian_floating`): the root's local linear and angular velocity first, as
/// Pinocchio's free-flyer orders them, then the joints.
pub fn com_jacobian_floating(robot: &Robot, data: &mut Data, base: &crate::spatial::transform::Transform, q: &[f64]) -> Result<(), Error> {
    com_jacobian(robot, data, q)?;
    let r = base.rotation;
    crate::error::check_finite("base pose", r.as_slice())?;
    // ċ = R (v + ω × c + J q̇) with c in the root frame: the base columns are R and −R[c]×.
    let rc = r * crate::spatial::so3::skew(&data.com);
    let jac = &mut data.com_jacobian_floating;
    for k in 0..3 {
        jac.set_column(k, &r.column(k));
        jac.set_column(3 + k, &(-rc.column(k)));
    }
    for j in 0..robot.nv() {
        let col = r * data.com_jacobian.column(j);
        jac.set_column(6 + j, &col);
    }
    data.com = base.act(&data.com);
    crate::error::check_overflow("centre of mass", data.com.as_slice())
}

/// ċ = J(q) q̇ (also leaves the Jacobian in `data`).
pub fn com_velocity(robot: &Robot, data: &mut Data, q: &[f64], qd: &[f64]) -> Result<Vector3<f64>, Error> {
    check_input(robot, data, "qd", qd)?;
    com_jacobian(robot, data, q)?;
    // A full q̇ (njoints values, a robot with mimic joints) goes with the full Jacobian.
    let jac = if qd.len() == robot.nv() { &data.com_jacobian } else { &data.full.com_jacobian };
    let mut v = Vector3::zeros();
    for (j, &w) in qd.iter().enumerate() {
        v += jac.column(j) * w;
    }
    crate::error::check_overflow("CoM velocity", v.as_slice())?;
    Ok(v)
}

/// g(q) = ∂V/∂q with V = M g c_z: the z row of the weighted Jacobian, the fixed root's
/// gravity torques without a Newton–Euler pass.
pub(crate) fn gravity_from_moments(robot: &Robot, data: &mut Data, gravity: f64) {
    for j in 0..robot.njoints() {
        data.tau[j] = gravity * weighted_column(robot, data, j).z;
    }
}
