//! A frame's classical acceleration bias J̇ q̇: the acceleration of the frame with q̈ = 0
//! (and, for a free-flying root, the root's acceleration zero), so that the frame's
//! acceleration is J q̈ + J̇ q̇ — the term a task-space controller subtracts. As Pinocchio's
//! `getFrameClassicalAcceleration` after `forwardKinematics(q, v, 0)`: the spatial
//! acceleration (RBDA eq 2.43, along the frame's support only) plus ω × v in the linear
//! part, which makes it, in `Local` and `LocalWorldAligned`, the second derivative of the
//! frame origin's position (and in `World` the same correction applied to the motion at
//! the world origin, Pinocchio's convention).

use crate::multibody::data::{Data, Motion};
use crate::error::Error;
use crate::algorithm::frame_jacobian::{check_frame, fill_support, FrameId, Reference};
use crate::algorithm::inverse_dynamics::BaseState;
use crate::algorithm::kinematics::{check_input, joint_transform};
use crate::multibody::data::with_full;
use crate::multibody::robot::{JointType, Robot};
use crate::spatial::transform::Transform;
use nalgebra::Vector3;

fn bias(robot: &Robot, data: &mut Data, root: &Transform, v0: Motion, frame: FrameId, reference: Reference, q: &[f64], qd: &[f64]) -> Motion {
    let link = &robot.links[frame];
    fill_support(robot, data, link.body);
    data.body_pose[0] = *root;
    data.velocity[0] = v0;
    data.acceleration[0] = Motion::default();
    for k in (0..data.support.len()).rev() {
        let b = data.support[k];
        let j = b - 1;
        let joint = &robot.joints[j];
        let x = joint_transform(joint, q[j]);
        data.body_pose[b] = data.body_pose[joint.parent].compose(&x);
        let (vp, ap) = (data.velocity[joint.parent], data.acceleration[joint.parent]);
        let rt = |u: &Vector3<f64>| x.rotation.tr_mul(u);
        let mut v = Motion { linear: rt(&(vp.linear + vp.angular.cross(&x.translation))), angular: rt(&vp.angular) };
        let mut a = Motion { linear: rt(&(ap.linear + ap.angular.cross(&x.translation))), angular: rt(&ap.angular) };
        let w = joint.axis * qd[j];
        match joint.kind {
            JointType::Prismatic => {
                a.linear += v.angular.cross(&w);
                v.linear += w;
            }
            _ => {
                v.angular += w;
                a.linear += v.linear.cross(&w);
                a.angular += v.angular.cross(&w);
            }
        }
        data.velocity[b] = v;
        data.acceleration[b] = a;
    }
    let (vb, ab) = (data.velocity[link.body], data.acceleration[link.body]);
    let p = &link.placement;
    // Into the frame: X⁻¹ m = (Rᵀ(ν + ω × t), Rᵀ ω).
    let into = |m: &Motion| Motion {
        linear: p.rotation.tr_mul(&(m.linear + m.angular.cross(&p.translation))),
        angular: p.rotation.tr_mul(&m.angular),
    };
    let (vf, af) = (into(&vb), into(&ab));
    let pose = data.body_pose[link.body].compose(p);
    data.frame_pose = pose;
    match reference {
        Reference::Local => Motion { linear: af.linear + vf.angular.cross(&vf.linear), angular: af.angular },
        Reference::LocalWorldAligned => {
            let r = &pose.rotation;
            Motion { linear: r * (af.linear + vf.angular.cross(&vf.linear)), angular: r * af.angular }
        }
        Reference::World => {
            let (vl, vw) = Reference::World.express(&pose, pose.rotation * vf.linear, pose.rotation * vf.angular);
            let (al, aw) = Reference::World.express(&pose, pose.rotation * af.linear, pose.rotation * af.angular);
            Motion { linear: al + vw.cross(&vl), angular: aw }
        }
    }
}

/// J̇ q̇ of `frame` with the root fixed (root frame = world), linear part first.
///
/// ```
/// use biped_model::frame_acceleration::frame_acceleration_bias;
/// use biped_model::frame_jacobian::Reference;
/// use biped_model::{Data, Model};
/// let robot = Model::thesis().robot;
/// let mut data = Data::new(&robot);
/// let foot = robot.frame("right_foot").unwrap();
/// let mut qd = [0.0; 8];
/// qd[2] = 2.0; // the knee turning at 2 rad/s
/// let a = frame_acceleration_bias(&robot, &mut data, foot, Reference::LocalWorldAligned, &[0.0; 8], &qd).unwrap();
/// // The foot swings on a circle about the knee: a centripetal acceleration towards it, ω² r.
/// assert!(a.linear.z > 0.0 && a.angular.norm() == 0.0);
/// ```
pub fn frame_acceleration_bias(robot: &Robot, data: &mut Data, frame: FrameId, reference: Reference, q: &[f64], qd: &[f64]) -> Result<Motion, Error> {
    check_input(robot, data, "q", q)?;
    check_input(robot, data, "qd", qd)?;
    check_frame(robot, frame)?;
    let a = with_full(robot, data, q, qd, &[], |data, q, qd, _| bias(robot, data, &Transform::IDENTITY, Motion::default(), frame, reference, q, qd));
    crate::error::check_overflow("frame acceleration bias", &a.to_array())?;
    Ok(a)
}

/// The same with a free-flying root at `base` moving with `base.velocity` (its
/// acceleration, a part of q̈, is not used).
pub fn frame_acceleration_bias_floating(
    robot: &Robot,
    data: &mut Data,
    base: &BaseState,
    frame: FrameId,
    reference: Reference,
    q: &[f64],
    qd: &[f64],
) -> Result<Motion, Error> {
    check_input(robot, data, "q", q)?;
    check_input(robot, data, "qd", qd)?;
    check_frame(robot, frame)?;
    base.check()?;
    let root = base.pose()?;
    let v0 = Motion::from_array(&base.velocity);
    let a = with_full(robot, data, q, qd, &[], |data, q, qd, _| bias(robot, data, &root, v0, frame, reference, q, qd));
    crate::error::check_overflow("frame acceleration bias", &a.to_array())?;
    Ok(a)
}
