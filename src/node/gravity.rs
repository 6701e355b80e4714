//! The optional IMU input (`use_imu`): the base orientation that makes the pendulum's
//! vertical gravity's, and the REP-120 footprint frame it defines
//! ([`biped_model::footprint`]). Shared by both robot paths; each gives the rotation of
//! the IMU's link in its root frame.

use crate::msgs::{FrameId, Imu, JointTorquesRequest};
use biped_model::inverse_dynamics::BaseState;
use biped_model::so3::quaternion_xyzw;
use biped_model::footprint::{Attitude, Heading};
use biped_model::so3::{matrix_from_xyzw, normalized_xyzw};
use nalgebra::{Matrix3, Vector3};

/// What the IMU parameters select (checked against the robot's frames by each path).
#[derive(Clone, Debug, PartialEq)]
pub struct ImuSettings {
    /// The link the IMU is fixed to; empty = the root link.
    pub imu_frame: String,
    /// TF name of the footprint frame, without the prefix.
    pub footprint_frame: String,
    pub heading: Heading,
}

impl ImuSettings {
    /// None without `use_imu`.
    pub fn from_params(use_imu: bool, imu_frame: &str, footprint_frame: &str, heading: &str) -> Result<Option<ImuSettings>, String> {
        if !use_imu {
            return Ok(None);
        }
        let heading = Heading::parse(heading.trim()).map_err(|e| format!("parameter {e}"))?;
        if footprint_frame.trim().is_empty() {
            return Err("parameter 'footprint_frame' must not be empty".into());
        }
        Ok(Some(ImuSettings { imu_frame: imu_frame.trim().to_string(), footprint_frame: footprint_frame.trim().to_string(), heading }))
    }
}

/// The latest IMU reading, and the frame its outputs are published in.
#[derive(Clone, Debug)]
pub struct Gravity {
    pub settings: ImuSettings,
    /// Index of the IMU's link in the path's own link list.
    pub link: usize,
    pub frame_id: FrameId,
    world_r_imu: Option<Matrix3<f64>>,
    omega_imu: Vector3<f64>,
    omega_measured: bool,
}

impl Gravity {
    pub fn new(settings: ImuSettings, link: usize, frame_prefix: &str) -> Gravity {
        let frame_id = FrameId::new(&format!("{frame_prefix}{}", settings.footprint_frame));
        Gravity { settings, link, frame_id, world_r_imu: None, omega_imu: Vector3::zeros(), omega_measured: false }
    }

    /// Takes an Imu message, or says what is wrong with it (the previous reading stays).
    pub fn update(&mut self, m: &Imu) -> Result<(), String> {
        // sensor_msgs/Imu: a first covariance element of -1 marks a field as not given.
        if m.orientation_covariance[0] == -1.0 {
            return Err("it carries no orientation (orientation_covariance[0] = -1)".into());
        }
        let o = &m.orientation;
        let unit = normalized_xyzw(&[o.x, o.y, o.z, o.w]).map_err(|e| e.to_string().replace("base orientation", "orientation"))?;
        let w = &m.angular_velocity;
        let measured = m.angular_velocity_covariance[0] != -1.0;
        let omega = if !measured {
            Vector3::zeros()
        } else if [w.x, w.y, w.z].iter().all(|v| v.is_finite()) {
            Vector3::new(w.x, w.y, w.z)
        } else {
            return Err(format!("angular_velocity must be finite, got ({}, {}, {})", w.x, w.y, w.z));
        };
        self.world_r_imu = Some(matrix_from_xyzw(&unit));
        self.omega_imu = omega;
        self.omega_measured = measured;
        Ok(())
    }

    /// The base's attitude from the latest reading, given root_R_imu, and whether its
    /// angular velocity was measured; None before the first.
    pub fn attitude(&self, root_r_imu: &Matrix3<f64>) -> Option<(Attitude, bool)> {
        self.world_r_imu.map(|r| (Attitude::from_imu(&r, &self.omega_imu, root_r_imu), self.omega_measured))
    }

    pub fn waiting(&self) -> String {
        "use_imu is true and no valid Imu has arrived yet on imu: the gravity-aligned outputs need the base orientation"
            .into()
    }
}

/// The floating base of a JointTorques request. With `use_current_state` and an IMU, the
/// base orientation, and its angular velocity when the IMU measures one, are the IMU's at
/// that JointState (the request's are ignored); position, linear velocity and the
/// accelerations always come from the request. Velocities in the base frame, as
/// Pinocchio's free flyer has them.
pub fn base_state(req: &JointTorquesRequest, current: Option<&(Attitude, bool)>) -> (BaseState, bool) {
    let (p, o) = (&req.base_pose.position, &req.base_pose.orientation);
    let (v, a) = (&req.base_velocity, &req.base_acceleration);
    let mut base = BaseState {
        position: [p.x, p.y, p.z],
        orientation: [o.x, o.y, o.z, o.w],
        velocity: [v.linear.x, v.linear.y, v.linear.z, v.angular.x, v.angular.y, v.angular.z],
        acceleration: [a.linear.x, a.linear.y, a.linear.z, a.angular.x, a.angular.y, a.angular.z],
    };
    let from_imu = match current {
        Some((att, omega_measured)) if req.use_current_state => {
            base.orientation = quaternion_xyzw(&att.rotation);
            if *omega_measured {
                let local = att.rotation.transpose() * att.angular_velocity;
                base.velocity[3..].copy_from_slice(local.as_slice());
            }
            true
        }
        _ => false,
    };
    (base, from_imu)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::Quaternion;

    #[test]
    fn imu_readings_are_checked() {
        let s = ImuSettings::from_params(true, "", "base_footprint", "base").unwrap().unwrap();
        let mut g = Gravity::new(s, 0, "r1/");
        assert_eq!(g.frame_id.as_str(), "r1/base_footprint");
        assert!(g.attitude(&Matrix3::identity()).is_none());
        let mut m = Imu { orientation: Quaternion { x: 0.0, y: 0.0, z: 1e-9, w: 1e-9 }, ..Default::default() };
        g.update(&m).unwrap();
        let (a, _) = g.attitude(&Matrix3::identity()).unwrap();
        // 90° about z, from a quaternion of scale 1e-9
        assert!((a.rotation * Vector3::x() - Vector3::y()).norm() < 1e-12);
        m.orientation = Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 0.0 };
        assert!(g.update(&m).unwrap_err().contains("zero"));
        m.orientation = Quaternion::default();
        m.orientation_covariance[0] = -1.0;
        assert!(g.update(&m).unwrap_err().contains("no orientation"));
        m.orientation_covariance[0] = 0.0;
        m.angular_velocity.y = f64::NAN;
        assert!(g.update(&m).unwrap_err().contains("angular_velocity"));
        // the rejected readings left the last good one
        assert!((g.attitude(&Matrix3::identity()).unwrap().0.rotation * Vector3::x() - Vector3::y()).norm() < 1e-12);
        assert!(ImuSettings::from_params(true, "", "x", "north").unwrap_err().contains("footprint_heading"));
        assert_eq!(ImuSettings::from_params(false, "", "", "north").unwrap(), None);
    }
}
