//! The two services' answers, from a request and the node's latest state.

use super::engine::Core;
use super::gravity::base_state;
use super::input::{read_joints, some_names};
use crate::msgs::*;
use biped_model::contact_inverse_dynamics::{contact_inverse_dynamics, Contact, ContactKind, Sole};
use biped_model::contact_qp::contact_inverse_dynamics_qp;
use biped_model::inverse_dynamics::{rnea, rnea_floating, BaseState};
use biped_model::frame_jacobian::{frame_jacobian_floating, Reference};
use biped_model::mimic::Dof;
use biped_model::{Data, Robot, Transform};
use nalgebra::{DMatrix, DVector};
use biped_model::thesis::pendulum::{checked_generalized_forces, PendulumCoords};

fn fail_pendulum(message: String, q: [f64; 5], qd: [f64; 5]) -> PendulumForcesResponse {
    PendulumForcesResponse { q_used: q, q_dot_used: qd, success: false, message, ..Default::default() }
}

fn fail_torques(message: String) -> JointTorquesResponse {
    JointTorquesResponse { success: false, message, ..Default::default() }
}

/// The `message` of a successful JointTorques response.
pub fn torques_message(floating: bool, from_imu: bool) -> String {
    match (floating, from_imu) {
        (false, _) => "ok (fixed base)".into(),
        (true, false) => "ok (floating base)".into(),
        (true, true) => "ok (floating base, orientation from the IMU)".into(),
    }
}

/// The contacts of a JointTorques request, their friction coefficient (None: no limit)
/// and sole, checked: one line naming what is wrong.
fn read_contacts(robot: &Robot, prefix: &str, req: &JointTorquesRequest) -> Result<(Vec<Contact>, Option<f64>), String> {
    if !req.floating_base {
        return Err("rejected: contacts need floating_base true (the contacts carry a free-floating base, whose state is \
                    base_pose, base_velocity and base_acceleration)"
            .into());
    }
    let mu = match req.mu {
        0.0 => None,
        m if m.is_finite() && m > 0.0 => Some(m),
        m => return Err(format!("rejected: mu must be a finite friction coefficient >= 0 (0 = no friction limit), got {m:?}")),
    };
    let sole = match (req.sole_length, req.sole_width) {
        (0.0, 0.0) => None,
        (l, w) if l.is_finite() && w.is_finite() && l > 0.0 && w > 0.0 => Some(Sole { length: l, width: w }),
        (l, w) => {
            return Err(format!(
                "rejected: sole_length and sole_width must both be finite and > 0 (m), or both 0 for no sole limit; got {l:?} x {w:?}"
            ))
        }
    };
    let mut contacts = Vec::with_capacity(req.contacts.len());
    for item in &req.contacts {
        let (name, kind) = match item.rsplit_once(':') {
            Some((n, k)) if k == "point" || k == "flat" => (n, k),
            _ => (item.as_str(), "flat"),
        };
        let bare = name.strip_prefix(prefix).filter(|_| !prefix.is_empty() && robot.frame_id(name).is_none()).unwrap_or(name);
        let Some(frame) = robot.frame_id(bare) else {
            return Err(format!(
                "rejected: contacts: '{}' is no link or frame of robot '{}' (a contact is LINK or LINK:point)",
                some_names(std::iter::once(item.as_str()), 1),
                robot.name
            ));
        };
        contacts.push(match kind {
            "point" => Contact::point(frame),
            _ => Contact { sole, ..Contact::flat(frame) },
        });
    }
    if sole.is_some() && contacts.iter().all(|c| c.kind == ContactKind::Point) {
        return Err("rejected: sole_length/sole_width: every contact is a point contact (a sole applies to flat contacts only)".into());
    }
    Ok((contacts, mu))
}

/// With `use_current_state`: the base's twist (root frame, linear first) that keeps every
/// contact at rest, J_c [v_b; q̇] = 0 solved for v_b with the joints' q̇ (each contact's
/// local Jacobian, RBDA 9.4: one flat contact fixes v_b; several, in least squares; a
/// base the contacts leave free in some direction gets no velocity in it). Allocates.
fn base_velocity_at_rest(robot: &Robot, data: &mut Data, q: &[f64], qd: &[f64], contacts: &[Contact]) -> Result<[f64; 6], String> {
    let nv = robot.nv();
    let qd: DVector<f64> = DVector::from_iterator(nv, (0..nv).map(|d| qd[robot.mimic.joint_of(Dof(d))]));
    let rows: usize = contacts.iter().map(|c| if c.kind == ContactKind::Point { 3 } else { 6 }).sum();
    let (mut a, mut b) = (DMatrix::zeros(rows, 6), DVector::zeros(rows));
    let mut k = 0;
    for c in contacts {
        frame_jacobian_floating(robot, data, &Transform::IDENTITY, c.frame, Reference::Local, q)
            .map_err(|e| format!("rejected: use_current_state: {e}"))?;
        let j = &data.frame_jacobian_floating;
        for r in 0..if c.kind == ContactKind::Point { 3 } else { 6 } {
            for col in 0..6 {
                a[(k, col)] = j[(r, col)];
            }
            b[k] = -(j.row(r).columns(6, nv) * &qd)[0];
            k += 1;
        }
    }
    let v = a.svd(true, true).solve(&b, 1e-12).map_err(|e| format!("rejected: use_current_state: base velocity: {e}"))?;
    let v: [f64; 6] = std::array::from_fn(|i| v[i]);
    if !v.iter().all(|x| x.is_finite()) {
        return Err("rejected: use_current_state: the base velocity that keeps the contacts at rest is not finite".into());
    }
    Ok(v)
}

/// Joint torques with the contacts carrying the base, and each contact's wrench; the
/// response's message says how they were distributed.
#[allow(clippy::too_many_arguments)]
fn contact_torques(
    robot: &Robot,
    data: &mut Data,
    base: &BaseState,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    contacts: &[Contact],
    mu: Option<f64>,
) -> Result<(Vec<Wrench>, String), String> {
    let constrained = mu.is_some() || contacts.iter().any(|c| c.sole.is_some());
    let how = if constrained {
        let report = contact_inverse_dynamics_qp(robot, data, base, q, qd, qdd, contacts, mu).map_err(|e| format!("rejected: {e}"))?;
        match report.iterations {
            0 => "the least-norm wrenches meet every limit".to_string(),
            n => format!("friction/sole QP, {n} iterations"),
        }
    } else {
        contact_inverse_dynamics(robot, data, base, q, qd, qdd, contacts).map_err(|e| format!("rejected: {e}"))?;
        if contacts.len() == 1 && contacts[0].kind == ContactKind::Flat { "one flat contact: exact" } else { "least-norm distribution" }.into()
    };
    let wrenches = data
        .contact_wrench
        .iter()
        .map(|f| Wrench { force: vector(&f.linear), torque: vector(&f.angular) })
        .collect();
    Ok((wrenches, format!("{} contact{}, {how}", contacts.len(), if contacts.len() == 1 { "" } else { "s" })))
}

/// PendulumForces for any robot. `current`: None before the first good JointState, else
/// the pendulum's coordinates and rates if known; `no_pendulum`: why the robot has none
/// (then only explicit coordinates are served).
pub fn pendulum_forces_with(
    req: &PendulumForcesRequest,
    current: Option<(Option<PendulumCoords>, Option<PendulumCoords>)>,
    total_mass: f64,
    robot_gravity: f64,
    no_pendulum: Option<&str>,
) -> PendulumForcesResponse {
    let (q, qd) = if req.use_current_state {
        if let Some(why) = no_pendulum {
            return fail_pendulum(format!("use_current_state: this robot has no pendulum: {why}"), [0.0; 5], [0.0; 5]);
        }
        let Some((coords, rates)) = current else {
            return fail_pendulum(
                "use_current_state: no valid JointState has been received yet".into(),
                [0.0; 5],
                [0.0; 5],
            );
        };
        let coords = coords.unwrap_or_default();
        let Some(rates) = rates else {
            return fail_pendulum(
                "use_current_state: the pendulum rates are not known yet (the JointStates carry no \
                 velocities, and rates need two samples with increasing stamps on the same stance foot)"
                    .into(),
                coords.to_array(),
                [0.0; 5],
            );
        };
        (coords, rates)
    } else {
        (PendulumCoords::from_array(req.q), PendulumCoords::from_array(req.q_dot))
    };
    let qdd = PendulumCoords::from_array(req.q_ddot);
    let mass = if req.mass == 0.0 { total_mass } else { req.mass };
    let gravity = if req.gravity == 0.0 { robot_gravity } else { req.gravity };
    match checked_generalized_forces(&q, &qd, &qdd, mass, gravity) {
        Ok(f) => PendulumForcesResponse {
            f_x: f.f_x,
            f_y: f.f_y,
            q_alpha: f.q_alpha,
            q_phi: f.q_phi,
            f_l: f.f_l,
            q_used: q.to_array(),
            q_dot_used: qd.to_array(),
            success: true,
            message: format!("ok (mass {mass} kg, gravity {gravity} m/s^2)"),
        },
        Err(e) => fail_pendulum(format!("rejected: {e}"), q.to_array(), qd.to_array()),
    }
}

impl Core {
    /// PendulumForces on this robot: q, q̇ from the request or from the current pendulum
    /// state; q̈ from the request; mass/gravity 0 = the robot's.
    pub fn pendulum_forces(&self, req: &PendulumForcesRequest) -> PendulumForcesResponse {
        let current = self.latest.as_ref().map(|l| (l.coords, l.rates));
        let s = &self.settings;
        pendulum_forces_with(req, current, s.robot.total_mass, s.robot.gravity, s.pendulum.as_ref().err().map(String::as_str))
    }

    /// JointTorques with the robot's own joint names: root fixed, or floating with the
    /// request's base state.
    pub fn joint_torques(&mut self, req: &JointTorquesRequest) -> JointTorquesResponse {
        let robot = &self.settings.robot;
        let n = robot.njoints();
        let nv = robot.nv();
        let names: Vec<String>;
        let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        if req.use_current_state {
            let Some(latest) = &self.latest else {
                return fail_torques("use_current_state: no valid JointState has been received yet".into());
            };
            if !latest.have_qd {
                return fail_torques(
                    "use_current_state: the joint velocities are not known yet (the JointStates carry no velocities, \
                     and estimating them needs two samples with increasing stamps)"
                        .into(),
                );
            }
            if !(req.acceleration.is_empty() || req.acceleration.len() == nv) {
                return fail_torques(format!(
                    "rejected: with use_current_state, acceleration must be empty or hold {nv} values in the robot's \
                     joint order ({}), got {}",
                    some_names(robot.dof_names(), nv),
                    req.acceleration.len()
                ));
            }
            q.copy_from_slice(&self.q);
            qd.copy_from_slice(&self.qd);
            if !req.acceleration.is_empty() {
                // The independent joints' accelerations; mimic joints follow.
                robot.mimic.expand_motion(&req.acceleration, &mut qdd);
            }
            names = robot.dof_names().map(str::to_string).collect();
        } else {
            let seen = &mut self.seen;
            let mut read = |values: &[f64], what: &str, optional: bool, out: &mut [f64]| -> Result<(), String> {
                if optional && values.is_empty() {
                    return Ok(());
                }
                if values.len() != req.name.len() {
                    return Err(format!("rejected: {what}: expected {} values, got {}", req.name.len(), values.len()));
                }
                read_joints(robot, seen, &req.name, values, what, false, out).map_err(|e| format!("rejected: {}", e.message))
            };
            let parsed = read(&req.position, "position", false, &mut q)
                .and_then(|_| read(&req.velocity, "velocity", true, &mut qd))
                .and_then(|_| read(&req.acceleration, "acceleration", true, &mut qdd));
            if let Err(m) = parsed {
                return fail_torques(m);
            }
            names = req.name.clone();
        }
        let data = &mut self.data;
        let (mut base, from_imu) = base_state(req, self.latest.as_ref().and_then(|l| l.attitude.as_ref()));
        if !req.contacts.is_empty() {
            let (contacts, mu) = match read_contacts(robot, &self.settings.frame_prefix, req) {
                Ok(c) => c,
                Err(m) => return fail_torques(m),
            };
            if req.use_current_state {
                match base_velocity_at_rest(robot, data, &q, &qd, &contacts) {
                    Ok(v) => base.velocity = v,
                    Err(m) => return fail_torques(m),
                }
            }
            let (contact_wrenches, how) = match contact_torques(robot, data, &base, &q, &qd, &qdd, &contacts, mu) {
                Ok(r) => r,
                Err(m) => return fail_torques(m),
            };
            let effort = names.iter().map(|n| robot.dof_index(n).map_or(f64::NAN, |d| data.tau[d.0])).collect();
            let at_rest = if req.use_current_state { ", base velocity from the contacts at rest" } else { "" };
            let message = format!("{}{at_rest}, {how}", torques_message(true, from_imu).trim_end_matches(')'));
            return JointTorquesResponse {
                name: names,
                effort,
                base_wrench: Wrench::default(),
                success: true,
                message: format!("{message})"),
                contact_wrenches,
            };
        }
        if req.mu != 0.0 || req.sole_length != 0.0 || req.sole_width != 0.0 {
            return fail_torques("rejected: mu, sole_length and sole_width apply to contacts, and contacts is empty".into());
        }
        let wrench = if req.floating_base {
            match rnea_floating(robot, data, &base, &q, &qd, &qdd) {
                Ok(w) => Wrench { force: Vector3 { x: w[0], y: w[1], z: w[2] }, torque: Vector3 { x: w[3], y: w[4], z: w[5] } },
                Err(e) => return fail_torques(format!("rejected: {e}")),
            }
        } else {
            if let Err(e) = rnea(robot, data, &q, &qd, &qdd) {
                return fail_torques(format!("rejected: {e}"));
            }
            Wrench::default()
        };
        // Generalized forces of the independent joints; a mimic joint has none of its own
        // (its effort is in its primary's): NaN.
        let effort = names.iter().map(|n| robot.dof_index(n).map_or(f64::NAN, |d| data.tau[d.0])).collect();
        JointTorquesResponse { name: names, effort, base_wrench: wrench, success: true, message: torques_message(req.floating_base, from_imu), contact_wrenches: vec![] }
    }
}
