//! The two services' answers, from a request and the node's latest state.

use super::gravity::base_state;
use super::outputs::Core;
use crate::msgs::*;
use biped_model::pendulum::{checked_generalized_forces, PendulumCoords};
use biped_model::rnea::{inverse_dynamics, inverse_dynamics_floating};
use biped_model::{JointVector, NUM_JOINTS};

fn fail_pendulum(message: String, q: [f64; 5], qd: [f64; 5]) -> PendulumForcesResponse {
    PendulumForcesResponse { q_used: q, q_dot_used: qd, success: false, message, ..Default::default() }
}

fn fail_torques(message: String) -> JointTorquesResponse {
    JointTorquesResponse { success: false, message, ..Default::default() }
}

/// PendulumForces for any robot. `current`: None before the first good JointState, else
/// the pendulum's coordinates and rates if known; `no_pendulum`: why the robot has none
/// (then only explicit coordinates are served).
/// The `message` of a successful JointTorques response.
pub fn torques_message(floating: bool, from_imu: bool) -> String {
    match (floating, from_imu) {
        (false, _) => "ok (fixed base)".into(),
        (true, false) => "ok (floating base)".into(),
        (true, true) => "ok (floating base, orientation from the IMU)".into(),
    }
}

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
    /// PendulumForces: q, q̇ from the request or from the current state; q̈ from the
    /// request; mass/gravity 0 = the robot's.
    pub fn pendulum_forces(&self, req: &PendulumForcesRequest) -> PendulumForcesResponse {
        let model = &self.settings.model;
        let current = self.latest.as_ref().map(|s| (Some(s.coords), s.rates));
        pendulum_forces_with(req, current, model.total_mass, model.gravity, None)
    }

    /// JointTorques: inverse dynamics with the pelvis fixed or floating.
    pub fn joint_torques(&mut self, req: &JointTorquesRequest) -> JointTorquesResponse {
        let model = &self.settings.model;
        let names: Vec<String>;
        let (q, qd, qdd) = if req.use_current_state {
            let Some(s) = &self.latest else {
                return fail_torques("use_current_state: no valid JointState has been received yet".into());
            };
            let Some(qd) = s.qd else {
                return fail_torques(
                    "use_current_state: the joint velocities are not known yet (the JointStates carry no \
                     velocities, and estimating them needs two samples with increasing stamps)"
                        .into(),
                );
            };
            let qdd = if req.acceleration.is_empty() {
                JointVector::ZERO
            } else {
                match JointVector::from_slice(&req.acceleration) {
                    Ok(v) => v,
                    Err(_) => {
                        return fail_torques(format!(
                            "rejected: with use_current_state, acceleration must be empty or hold {NUM_JOINTS} values \
                             in the configured joint order ({}), got {}",
                            model.joint_names().join(", "),
                            req.acceleration.len()
                        ))
                    }
                }
            };
            names = model.joint_names().to_vec();
            (s.q, qd, qdd)
        } else {
            let by_name = |values: &[f64], what: &'static str, optional: bool| -> Result<JointVector, String> {
                if optional && values.is_empty() {
                    return Ok(JointVector::ZERO);
                }
                model.joint_vector_from_names(&req.name, values, what, false).map_err(|e| format!("rejected: {e}"))
            };
            let parsed = by_name(&req.position, "position", false)
                .and_then(|q| Ok((q, by_name(&req.velocity, "velocity", true)?)))
                .and_then(|(q, qd)| Ok((q, qd, by_name(&req.acceleration, "acceleration", true)?)));
            match parsed {
                Ok(v) => {
                    names = req.name.clone();
                    v
                }
                Err(m) => return fail_torques(m),
            }
        };
        let (base, from_imu) = base_state(req, self.latest.as_ref().and_then(|s| s.attitude.as_ref()));
        let result = if req.floating_base {
            inverse_dynamics_floating(model, &mut self.ws, &base, &q, &qd, &qdd).map(|(t, w)| (t, Some(w)))
        } else {
            inverse_dynamics(model, &mut self.ws, &q, &qd, &qdd).map(|t| (t, None))
        };
        match result {
            Ok((tau, wrench)) => {
                // Every name is a configured joint here (checked above).
                let effort = names.iter().map(|n| model.joint_index(n).map_or(f64::NAN, |i| tau[i])).collect();
                let base_wrench = wrench
                    .map(|w| Wrench {
                        force: Vector3 { x: w[0], y: w[1], z: w[2] },
                        torque: Vector3 { x: w[3], y: w[4], z: w[5] },
                    })
                    .unwrap_or_default();
                JointTorquesResponse {
                    name: names,
                    effort,
                    base_wrench,
                    success: true,
                    message: torques_message(req.floating_base, from_imu),
                }
            }
            Err(e) => fail_torques(format!("rejected: {e}")),
        }
    }
}

