//! The Jacobian of any frame (a link, or a link fixed to another by a fixed joint), as
//! Pinocchio's `computeFrameJacobian`: 6 rows, linear velocity first, then angular, one
//! column per velocity coordinate, in one of three references ([`Reference`]).
//!
//! Only the frame's support (the bodies from its body up to the root) is visited: a joint
//! elsewhere in the tree does not move the frame, and its column is zero. With a
//! free-flying root the first six columns are the root's velocity in the root frame
//! (linear, angular), as Pinocchio's free-flyer orders them.

use crate::multibody::data::Data;
use crate::error::Error;
use crate::algorithm::kinematics::{check_input, child_pose, joint_transform};
use crate::multibody::data::with_full;
use crate::multibody::index::LinkIndex;
use crate::multibody::robot::{JointType, Robot};
use crate::spatial::transform::Transform;
use nalgebra::{Matrix6xX, Vector3};

/// A frame of a robot: one of its links (moving or fixed to another), by
/// [`Robot::frame_id`]; the frames are the links, so a frame is its link's index. Not a
/// body index: a link merged into its body has its own frame.
pub type FrameId = LinkIndex;

impl Robot {
    /// The frame of link `name`, moving or merged.
    ///
    /// ```
    /// use biped_model::Model;
    /// let robot = Model::thesis().robot;
    /// assert!(robot.frame_id("right_foot").is_some());
    /// assert!(robot.frame_id("no_such_link").is_none());
    /// ```
    pub fn frame_id(&self, name: &str) -> Option<FrameId> {
        self.link_index(name)
    }

    /// As [`Robot::frame_id`], with an error naming the link when there is none.
    pub fn frame(&self, name: &str) -> Result<FrameId, Error> {
        self.frame_id(name).ok_or_else(|| {
            Error::Domain(format!("robot '{}' has no link or frame '{name}' (see biped info for its links)", self.name))
        })
    }
}

/// Where a frame's velocity is expressed (Pinocchio's `ReferenceFrame`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reference {
    /// In the frame's own axes, the velocity of its origin.
    Local,
    /// In world axes, the spatial velocity at the world origin (the velocity of the point of
    /// the moving body that passes through the world origin).
    World,
    /// In world axes, the velocity of the frame's origin.
    LocalWorldAligned,
}

impl Reference {
    pub const ALL: [Reference; 3] = [Reference::Local, Reference::World, Reference::LocalWorldAligned];

    pub fn name(self) -> &'static str {
        match self {
            Reference::Local => "local",
            Reference::World => "world",
            Reference::LocalWorldAligned => "local_world_aligned",
        }
    }

    pub fn parse(text: &str) -> Result<Reference, Error> {
        Reference::ALL.into_iter().find(|r| r.name() == text).ok_or_else(|| Error::InvalidValue {
            key: "reference".into(),
            value: text.into(),
            reason: "must be local, world or local_world_aligned".into(),
        })
    }

    /// A motion of the frame given as (velocity of the frame origin, angular velocity) in
    /// world axes, in this reference for a frame at `pose`.
    #[inline(always)]
    pub(crate) fn express(self, pose: &Transform, linear: Vector3<f64>, angular: Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        match self {
            Reference::LocalWorldAligned => (linear, angular),
            // The point at the world origin: v_o = v_f + ω × (0 − p_f).
            Reference::World => (linear - angular.cross(&pose.translation), angular),
            Reference::Local => (pose.rotation.tr_mul(&linear), pose.rotation.tr_mul(&angular)),
        }
    }
}

/// The body poses along the support of `body` (root first), from the root's pose `root`;
/// `data.support` lists the support, deepest body first.
#[inline]
pub(crate) fn support_poses(robot: &Robot, data: &mut Data, root: &Transform, body: usize, q: &[f64]) {
    fill_support(robot, data, body);
    data.body_pose[0] = *root;
    let root_is_identity = root == &Transform::IDENTITY;
    for k in (0..data.support.len()).rev() {
        let b = data.support[k];
        let joint = &robot.joints[b - 1];
        data.body_pose[b] = if joint.parent == 0 && root_is_identity {
            joint_transform(joint, q[b - 1])
        } else {
            child_pose(joint, &data.body_pose[joint.parent], q[b - 1])
        };
    }
}

#[inline]
pub(crate) fn fill_support(robot: &Robot, data: &mut Data, body: usize) {
    data.support.clear();
    let mut b = body;
    while b != 0 {
        // Within the capacity reserved by Data::new: no allocation.
        data.support.push(b);
        b = robot.joints[b - 1].parent;
    }
}

/// The frame's pose from its body's, already in `data.body_pose`.
#[inline(always)]
pub(crate) fn frame_pose_of(robot: &Robot, data: &Data, frame: FrameId) -> Transform {
    let link = &robot.links[frame];
    let body = &data.body_pose[link.body];
    if robot.link_placement_free[frame] {
        *body
    } else {
        body.compose(&link.placement)
    }
}

pub(crate) fn check_frame(robot: &Robot, frame: FrameId) -> Result<(), Error> {
    if frame.index() < robot.links.len() {
        Ok(())
    } else {
        Err(Error::Domain(format!("frame {} is not a frame of robot '{}' (it has {} links)", frame, robot.name, robot.links.len())))
    }
}

#[inline(always)]
pub(crate) fn set(jac: &mut Matrix6xX<f64>, col: usize, (lin, ang): (Vector3<f64>, Vector3<f64>)) {
    let mut c = jac.column_mut(col);
    c[0] = lin.x;
    c[1] = lin.y;
    c[2] = lin.z;
    c[3] = ang.x;
    c[4] = ang.y;
    c[5] = ang.z;
}

fn fill(robot: &Robot, data: &mut Data, root: &Transform, frame: FrameId, reference: Reference, q: &[f64], floating: bool) {
    let body = robot.links[frame].body;
    with_full(robot, data, q, &[], &[], |data, q, _, _| support_poses(robot, data, root, body, q));
    let pose = frame_pose_of(robot, data, frame);
    data.frame_pose = pose;
    let p_f = pose.translation;
    let Data { frame_jacobian, frame_jacobian_floating, support, body_pose, .. } = data;
    let (jac, off) = if floating { (frame_jacobian_floating, 6) } else { (frame_jacobian, 0) };
    jac.fill(0.0);
    let identity = robot.mimic.is_identity();
    for &b in support.iter() {
        // A turn about the line (p, u) moves p_f with u × (p_f − p).
        let (lin, ang) = {
            let joint = &robot.joints[b - 1];
            let bp = &body_pose[b];
            let u = joint.axis_in(&bp.rotation);
            match joint.kind {
                JointType::Prismatic => (u, Vector3::zeros()),
                _ => (u.cross(&(p_f - bp.translation)), u),
            }
        };
        let (lin, ang) = reference.express(&pose, lin, ang);
        if identity {
            set(jac, off + b - 1, (lin, ang));
        } else {
            // J G: a mimic joint's column adds, times its multiplier, to its primary's.
            let (dof, m) = robot.mimic.column_of(b - 1);
            let mut col = jac.column_mut(off + dof.0);
            for r in 0..3 {
                col[r] += m * lin[r];
                col[3 + r] += m * ang[r];
            }
        }
    }
    if floating {
        let r = &root.rotation;
        let arm = p_f - root.translation;
        for k in 0..3 {
            let e: Vector3<f64> = r.column(k).into();
            set(jac, k, reference.express(&pose, e, Vector3::zeros()));
            set(jac, 3 + k, reference.express(&pose, e.cross(&arm), e));
        }
    }
}

/// The Jacobian of `frame` with the root fixed (the root frame is the world), 6 × nq, into
/// `data.frame_jacobian`; the frame's pose into `data.frame_pose`.
///
/// ```
/// use biped_model::frame_jacobian::{frame_jacobian, Reference};
/// use biped_model::{Data, Model};
/// let robot = Model::thesis().robot;
/// let mut data = Data::new(&robot);
/// let foot = robot.frame("right_foot").unwrap();
/// frame_jacobian(&robot, &mut data, foot, Reference::LocalWorldAligned, &[0.0; 8]).unwrap();
/// // The left leg's joints do not move the right foot.
/// assert!(data.frame_jacobian.columns(4, 4).iter().all(|v| *v == 0.0));
/// ```
pub fn frame_jacobian(robot: &Robot, data: &mut Data, frame: FrameId, reference: Reference, q: &[f64]) -> Result<(), Error> {
    check_input(robot, data, "q", q)?;
    check_frame(robot, frame)?;
    fill(robot, data, &Transform::IDENTITY, frame, reference, q, false);
    check_written(robot, data, false)
}

/// The Jacobian of `frame` with a free-flying root at `base` (its world pose), 6 × (6 + nq),
/// into `data.frame_jacobian_floating`: the root's linear and angular velocity (root frame)
/// first, then the joints.
pub fn frame_jacobian_floating(
    robot: &Robot,
    data: &mut Data,
    base: &Transform,
    frame: FrameId,
    reference: Reference,
    q: &[f64],
) -> Result<(), Error> {
    check_input(robot, data, "q", q)?;
    check_frame(robot, frame)?;
    crate::error::check_finite("base pose", base.rotation.as_slice())?;
    crate::error::check_finite("base pose", base.translation.as_slice())?;
    fill(robot, data, base, frame, reference, q, true);
    check_written(robot, data, true)
}

/// Overflow of the columns `fill` wrote (the base's and the support's; it zeroed the
/// rest): a foot of a 30-joint humanoid has 6 of them, and the whole matrix's check cost
/// as much as the Jacobian. The message is the whole matrix's, first offender first.
fn check_written(robot: &Robot, data: &Data, floating: bool) -> Result<(), Error> {
    let (jac, off) = if floating { (&data.frame_jacobian_floating, 6) } else { (&data.frame_jacobian, 0) };
    let identity = robot.mimic.is_identity();
    let finite = |c: usize| jac.column(c).iter().all(|v| v.is_finite());
    let column = |b: usize| off + if identity { b - 1 } else { robot.mimic.column_of(b - 1).0 .0 };
    if (0..off).all(finite) && data.support.iter().all(|&b| finite(column(b))) {
        return Ok(());
    }
    crate::error::check_overflow("frame Jacobian", jac.as_slice())
}
