//! Inverse dynamics of a free-floating robot held by contacts: the joint torques τ and the
//! contact wrenches f_c with M q̈ + h = Sᵀ τ + Σ J_cᵀ f_c and the base unactuated
//! (Featherstone RBDA section 9.4; Pinocchio has no single call for it).
//!
//! The floating RNEA gives the generalized force of the motion, base wrench w and joint
//! part τ₀. The base rows say the contacts carry w: Σ X*_c f_c = w (X*_c moves a wrench
//! from the contact frame to the root's, Jbᵀ of the contact's LOCAL Jacobian). Each joint
//! row then gives τ_j = τ₀_j − Σ_c S_jᵀ X*_c f_c over the contacts below joint j, with S_j
//! the joint's motion subspace in the root frame.
//!
//! One 6-D contact: f = X*_c⁻¹ w, unique. Several (or 3-D point contacts): the
//! distribution of least Σ ‖f_c‖² (N² + (N·m)², each wrench in its own frame) among
//! those that carry w, f_c = A_cᵀ λ with (Σ A_c A_cᵀ) λ = w, A_c = X*_c restricted to the
//! contact's directions — the pseudo-inverse of the base rows. These paths do not
//! allocate. With friction and soles see [`crate::algorithm::contact_qp`].

use crate::multibody::data::{Data, Force};
use crate::error::Error;
use crate::algorithm::frame_jacobian::{check_frame, fill_support, FrameId};
use crate::algorithm::inverse_dynamics::{rnea_floating, BaseState};
use crate::multibody::robot::{JointType, Robot};
use crate::spatial::transform::Transform;
use nalgebra::{Matrix6, SymmetricEigen, Vector3, Vector6};

/// How a contact touches the ground.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ContactKind {
    /// A flat foot: a whole wrench, force and moment (6-D).
    Flat,
    /// A point foot: a force at the frame's origin, no moment (3-D).
    Point,
}

/// A sole: the rectangle of a flat contact, centred on the contact frame's origin in its
/// x–y plane, `length` along x and `width` along y (m). The frame's z is the ground's
/// normal, pointing into the robot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sole {
    pub length: f64,
    pub width: f64,
}

/// A contact: a frame of the robot touching the ground.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    pub frame: FrameId,
    pub kind: ContactKind,
    /// For the friction QP: the sole a flat contact's centre of pressure must stay in.
    pub sole: Option<Sole>,
}

impl Contact {
    pub fn flat(frame: FrameId) -> Contact {
        Contact { frame, kind: ContactKind::Flat, sole: None }
    }

    pub fn point(frame: FrameId) -> Contact {
        Contact { frame, kind: ContactKind::Point, sole: None }
    }

    pub(crate) fn dim(&self) -> usize {
        match self.kind {
            ContactKind::Flat => 6,
            ContactKind::Point => 3,
        }
    }
}

/// X*: a wrench in the frame at `pose` (about its origin) moved to the root frame.
#[inline(always)]
pub(crate) fn to_root(pose: &Transform, f: &Force) -> Force {
    let linear = pose.rotation * f.linear;
    Force { linear, angular: pose.rotation * f.angular + pose.translation.cross(&linear) }
}

/// X*⁻¹: a wrench at the root origin (root frame) moved to the frame at `pose`.
#[inline(always)]
fn from_root(pose: &Transform, w: &Force) -> Force {
    let angular = w.angular - pose.translation.cross(&w.linear);
    Force { linear: pose.rotation.tr_mul(&w.linear), angular: pose.rotation.tr_mul(&angular) }
}

/// The contact frames' poses in the root frame from the RNEA's joint transforms, and the
/// support of each (for the torques).
fn contact_poses(robot: &Robot, data: &mut Data, contacts: &[Contact]) {
    data.contact_pose.clear();
    for c in contacts {
        let link = &robot.links[c.frame];
        fill_support(robot, data, link.body);
        let mut pose = Transform::IDENTITY;
        for k in (0..data.support.len()).rev() {
            let b = data.support[k];
            pose = pose.compose(&data.joint_transform[b - 1]);
            data.body_pose[b] = pose;
        }
        let frame = if link.placement.is_identity() { pose } else { pose.compose(&link.placement) };
        data.contact_pose.push(frame);
    }
}

/// τ_j −= S_jᵀ W over the support of `body`, W a wrench in the root frame (root origin);
/// the body poses of the support are in `data.body_pose` (a body's root-frame pose is the
/// same whichever contact's support computed it).
#[inline]
fn subtract_along_support(robot: &Robot, data: &mut Data, body: usize, w: &Force) {
    let mut b = body;
    while b != 0 {
        let pose = &data.body_pose[b];
        let joint = &robot.joints[b - 1];
        let u = joint.axis_in(&pose.rotation);
        let power = match joint.kind {
            JointType::Prismatic => u.dot(&w.linear),
            // S = (p × u, u): its power against (f, n) is u·n + (p × u)·f = u·(n − p × f).
            _ => u.dot(&(w.angular - pose.translation.cross(&w.linear))),
        };
        // Gᵀ: a mimic joint's share goes to its primary, times the multiplier.
        let (dof, m) = robot.mimic.column_of(b - 1);
        data.tau[dof.0] -= m * power;
        b = joint.parent;
    }
}

fn check_contacts(robot: &Robot, contacts: &[Contact]) -> Result<(), Error> {
    if contacts.is_empty() {
        return Err(Error::Domain("contact inverse dynamics needs at least one contact".into()));
    }
    if contacts.len() > robot.links.len() {
        return Err(Error::Domain(format!("{} contacts for a robot of {} links", contacts.len(), robot.links.len())));
    }
    for (k, c) in contacts.iter().enumerate() {
        check_frame(robot, c.frame)?;
        if contacts[..k].iter().any(|o| o.frame == c.frame) {
            return Err(Error::Domain(format!("contact '{}' is given more than once", robot.links[c.frame].name)));
        }
    }
    Ok(())
}

/// The contact wrenches (root frame) from λ: W_c = A_c A_cᵀ λ; in the contact frame, A_cᵀ λ.
#[inline(always)]
fn wrench_from_multiplier(c: &Contact, pose: &Transform, lambda: &Force) -> Force {
    // With X* = [R 0; p̂R R], X*ᵀ (f, n) = (Rᵀ f − Rᵀ p̂ n, Rᵀ n) = (Rᵀ (f + n × p), Rᵀ n);
    // a point contact keeps the force rows only.
    let n = lambda.angular;
    let linear = pose.rotation.tr_mul(&(lambda.linear + n.cross(&pose.translation)));
    let angular = if c.kind == ContactKind::Point { Vector3::zeros() } else { pose.rotation.tr_mul(&n) };
    Force { linear, angular }
}

/// Σ_c A_c A_cᵀ, 6 × 6, root frame.
fn gram(contacts: &[Contact], poses: &[Transform]) -> Matrix6<f64> {
    let mut g = Matrix6::zeros();
    for (c, pose) in contacts.iter().zip(poses) {
        for i in 0..6 {
            let e = Force::from_array(&std::array::from_fn(|k| if k == i { 1.0 } else { 0.0 }));
            let col = to_root(pose, &wrench_from_multiplier(c, pose, &e)).to_array();
            for r in 0..6 {
                g[(r, i)] += col[r];
            }
        }
    }
    g
}

/// The least-norm wrenches carrying `w` (root frame), into `data.contact_wrench` and
/// `data.contact_root_wrench`; an error when no wrench of the contacts can carry it.
pub(crate) fn least_norm(robot: &Robot, data: &mut Data, contacts: &[Contact], w: &Force) -> Result<(), Error> {
    data.contact_wrench.clear();
    data.contact_root_wrench.clear();
    if contacts.len() == 1 && contacts[0].kind == ContactKind::Flat {
        let pose = data.contact_pose[0];
        data.contact_wrench.push(from_root(&pose, w));
        data.contact_root_wrench.push(*w);
        return Ok(());
    }
    let g = gram(contacts, &data.contact_pose);
    let wv = Vector6::from(w.to_array());
    let lambda = match g.cholesky() {
        Some(ch) if ch.l().diagonal().min() > 1e-12 * g.diagonal().max().sqrt() => ch.solve(&wv),
        _ => {
            // Rank deficient (two point feet cannot resist a moment about the line through
            // them): the pseudo-inverse, and the motion only if w lies in the range.
            let eig = SymmetricEigen::new(g);
            let tol = 1e-12 * eig.eigenvalues.amax().max(1.0);
            let mut l = Vector6::zeros();
            for i in 0..6 {
                let ev = eig.eigenvalues[i];
                if ev > tol {
                    let u = eig.eigenvectors.column(i);
                    l += u * (u.dot(&wv) / ev);
                }
            }
            l
        }
    };
    let lambda = Force::from_array(&lambda.into());
    let mut carried = Force::default();
    for (c, pose) in contacts.iter().zip(&data.contact_pose) {
        let f = wrench_from_multiplier(c, pose, &lambda);
        let root = to_root(pose, &f);
        carried.linear += root.linear;
        carried.angular += root.angular;
        data.contact_wrench.push(f);
        data.contact_root_wrench.push(root);
    }
    let miss = (Vector6::from(carried.to_array()) - wv).amax();
    let scale = wv.amax().max(robot.total_mass * robot.gravity).max(1.0);
    if !(miss <= 1e-9 * scale) {
        let names: Vec<&str> = contacts.iter().map(|c| robot.links[c.frame].name.as_str()).collect();
        return Err(Error::Domain(format!(
            "the contacts {} cannot carry the base's wrench (they leave {miss:.3e} of it, in N or N·m, unbalanced: add a flat contact or a third point)",
            names.join(", ")
        )));
    }
    Ok(())
}

/// Joint torques with the contacts carrying the base: from `data.tau` (the floating
/// RNEA's) less each contact's wrench through the joints above it.
pub(crate) fn torques_from_contacts(robot: &Robot, data: &mut Data, contacts: &[Contact]) {
    for (k, c) in contacts.iter().enumerate() {
        let w = data.contact_root_wrench[k];
        subtract_along_support(robot, data, robot.links[c.frame].body, &w);
    }
}

/// The floating RNEA and the contact poses: the base wrench to carry (root frame).
pub(crate) fn motion_wrench(
    robot: &Robot,
    data: &mut Data,
    base: &BaseState,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    contacts: &[Contact],
) -> Result<Force, Error> {
    check_contacts(robot, contacts)?;
    let w = rnea_floating(robot, data, base, q, qd, qdd)?;
    contact_poses(robot, data, contacts);
    Ok(Force::from_array(&w))
}

/// Joint torques (`data.tau`) and contact wrenches (`data.contact_wrench`, one per
/// contact, in its frame about its origin: the ground's wrench on the robot) of a
/// free-floating robot at `base` moving with q̇, q̈ and the base's velocity and
/// acceleration, the base unactuated: the unique wrench for one flat contact, else the
/// least-norm distribution. At rest (all velocities and accelerations zero) these are the
/// torques that hold the pose.
///
/// ```
/// use biped_model::contact_inverse_dynamics::{contact_inverse_dynamics, Contact};
/// use biped_model::{BaseState, Data, Model};
/// let robot = Model::thesis().robot;
/// let mut data = Data::new(&robot);
/// let foot = Contact::flat(robot.frame("right_foot").unwrap());
/// let zero = [0.0; 8];
/// contact_inverse_dynamics(&robot, &mut data, &BaseState::default(), &zero, &zero, &zero, &[foot]).unwrap();
/// // Standing still on one foot, the ground carries the whole weight.
/// let f = data.contact_wrench[0].linear;
/// assert!((f.z - robot.total_mass * robot.gravity).abs() < 1e-9);
/// ```
pub fn contact_inverse_dynamics(
    robot: &Robot,
    data: &mut Data,
    base: &BaseState,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    contacts: &[Contact],
) -> Result<(), Error> {
    let w = motion_wrench(robot, data, base, q, qd, qdd, contacts)?;
    least_norm(robot, data, contacts, &w)?;
    torques_from_contacts(robot, data, contacts);
    Ok(())
}
