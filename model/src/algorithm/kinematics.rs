//! Forward kinematics of any tree (the thesis's sequential rotations, section 6.1, with
//! every axis fixed in its parent link): each body's pose in the root frame, then the
//! links fixed to it.

use crate::multibody::data::Data;
use crate::error::Error;
use crate::multibody::robot::{Joint, JointType, Robot};
use crate::multibody::data::with_full;
use crate::spatial::so3;
use crate::spatial::transform::Transform;
use nalgebra::Vector3;

/// Checks a workspace and a joint vector before an algorithm trusts them.
#[inline]
pub(crate) fn check_input(robot: &Robot, data: &Data, what: &str, values: &[f64]) -> Result<(), Error> {
    // One pass over the values on the good path; the slow path names what is wrong.
    // nv values are the independent coordinates; njoints values (a robot with mimic
    // joints) a full joint vector, taken as given.
    if (values.len() == robot.nv() || values.len() == robot.njoints()) && data.fits(robot) && values.iter().all(|v| v.is_finite()) {
        return Ok(());
    }
    explain_input(robot, data, what, values)
}

#[cold]
#[inline(never)]
fn explain_input(robot: &Robot, data: &Data, what: &str, values: &[f64]) -> Result<(), Error> {
    if !data.fits(robot) {
        return Err(Error::Domain(format!("the workspace was not made for robot '{}' (use Data::new(&robot))", robot.name)));
    }
    if values.len() != robot.nv() && values.len() != robot.njoints() {
        return Err(Error::WrongLength { what: static_name(what), expected: robot.nv(), got: values.len() });
    }
    crate::error::check_finite(what, values)
}

fn static_name(what: &str) -> &'static str {
    match what {
        "q" => "q",
        "qd" => "qd",
        "qdd" => "qdd",
        _ => "joint values",
    }
}

/// The joint's transform from its parent body to its body at coordinate `q` (liMi).
#[inline(always)]
pub(crate) fn joint_transform(joint: &Joint, q: f64) -> Transform {
    let p = &joint.placement;
    match joint.kind {
        JointType::Prismatic => Transform { rotation: p.rotation, translation: p.translation + p.rotation * (joint.axis * q) },
        _ => {
            let (s, c) = so3::sin_cos(q);
            let base = if joint.placement_rotation_free { None } else { Some(&p.rotation) };
            Transform { rotation: joint.axis_kind.post_rotate(base, s, c), translation: p.translation }
        }
    }
}

/// The pose of joint `joint`'s body in the root frame, given its parent's.
#[inline(always)]
pub(crate) fn child_pose(joint: &Joint, parent: &Transform, q: f64) -> Transform {
    let p = &joint.placement;
    let translation = parent.rotation * p.translation + parent.translation;
    // Fold the parent's rotation into the joint's own before turning about the axis:
    // an aligned axis then costs two columns, not a 3×3 product.
    let base = if joint.placement_rotation_free { parent.rotation } else { parent.rotation * p.rotation };
    match joint.kind {
        JointType::Prismatic => Transform { rotation: base, translation: translation + base * (joint.axis * q) },
        _ => {
            let (s, c) = so3::sin_cos(q);
            Transform { rotation: joint.axis_kind.post_rotate(Some(&base), s, c), translation }
        }
    }
}

/// Every body's pose in the root frame and the whole-body centre of mass (root link
/// included) at `q` (the independent coordinates, or a full joint vector: see
/// [`mimic`](crate::multibody::mimic)).
pub fn forward_kinematics(robot: &Robot, data: &mut Data, q: &[f64]) -> Result<(), Error> {
    check_input(robot, data, "q", q)?;
    with_full(robot, data, q, &[], &[], |data, q, _, _| body_poses(robot, data, q));
    data.com = weighted_com_sum(robot, data) / robot.total_mass;
    check_poses(robot, data)
}

/// Rotations stay orthonormal whatever the angles; positions add up prismatic
/// coordinates and can overflow, which a massless body would hide from the CoM.
pub(crate) fn check_poses(robot: &Robot, data: &Data) -> Result<(), Error> {
    for (body, pose) in robot.bodies.iter().zip(&data.body_pose) {
        if !pose.translation.iter().all(|v| v.is_finite()) {
            let t = pose.translation;
            return Err(Error::Domain(format!(
                "the position of link '{}' overflows (got [{}, {}, {}]): the joint values are too large",
                body.name, t.x, t.y, t.z
            )));
        }
    }
    crate::error::check_overflow("centre of mass", data.com.as_slice())
}

/// Forward kinematics of a free-flying root at `base` (the world pose of the root link):
/// body poses and CoM in the world frame, as Pinocchio's free-flyer model gives them.
pub fn forward_kinematics_floating(robot: &Robot, data: &mut Data, base: &Transform, q: &[f64]) -> Result<(), Error> {
    check_input(robot, data, "q", q)?;
    crate::error::check_finite("base pose", base.rotation.as_slice())?;
    crate::error::check_finite("base pose", base.translation.as_slice())?;
    with_full(robot, data, q, &[], &[], |data, q, _, _| body_poses_from(robot, data, base, q));
    data.com = weighted_com_sum(robot, data) / robot.total_mass;
    check_poses(robot, data)
}

/// The body poses alone (no checks): the first pass of every algorithm that needs them.
#[inline]
pub(crate) fn body_poses(robot: &Robot, data: &mut Data, q: &[f64]) {
    body_poses_from(robot, data, &Transform::IDENTITY, q)
}

#[inline]
fn body_poses_from(robot: &Robot, data: &mut Data, root: &Transform, q: &[f64]) {
    data.body_pose[0] = *root;
    let root_is_identity = root == &Transform::IDENTITY;
    for (j, joint) in robot.joints.iter().enumerate() {
        let pose = if joint.parent == 0 && root_is_identity {
            // The root is the identity: the body's pose is the joint transform itself.
            joint_transform(joint, q[j])
        } else {
            child_pose(joint, &data.body_pose[joint.parent], q[j])
        };
        data.body_pose[j + 1] = pose;
    }
}

/// Σ m_b c_b over the bodies, root frame.
#[inline]
pub(crate) fn weighted_com_sum(robot: &Robot, data: &Data) -> Vector3<f64> {
    let mut sum = Vector3::zeros();
    for (body, pose) in robot.bodies.iter().zip(&data.body_pose) {
        if body.inertial.mass != 0.0 {
            sum += pose.rotation * body.spatial.first_moment + pose.translation * body.inertial.mass;
        }
    }
    sum
}

/// Each link's pose from its body's (after [`forward_kinematics`]).
pub fn update_link_poses(robot: &Robot, data: &mut Data) {
    for (l, link) in robot.links.iter().enumerate() {
        let body = &data.body_pose[link.body];
        data.link_pose[l] = if robot.link_placement_free[l] { *body } else { body.compose(&link.placement) };
    }
}
