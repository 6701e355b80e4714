//! The two services' answers, from a request and the node's latest state.

use super::engine::Core;
use super::gravity::base_state;
use super::input::{read_joints, some_names};
use crate::msgs::*;
use biped_model::inverse_dynamics::{rnea, rnea_floating};
use biped_model::pendulum::{checked_generalized_forces, PendulumCoords};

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
        let (base, from_imu) = base_state(req, self.latest.as_ref().and_then(|l| l.attitude.as_ref()));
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
        JointTorquesResponse { name: names, effort, base_wrench: wrench, success: true, message: torques_message(req.floating_base, from_imu) }
    }
}
