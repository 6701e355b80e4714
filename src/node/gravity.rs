//! The optional IMU input (`use_imu`): the base orientation that makes the pendulum's
//! vertical gravity's, and the REP-120 footprint frame it defines
//! ([`biped_model::thesis::footprint`]). Shared by both robot paths; each gives the rotation of
//! the IMU's link in its root frame.

use super::input::Refused;
use crate::msgs::{FrameId, Imu, JointTorquesRequest};
use biped_model::inverse_dynamics::BaseState;
use biped_model::LinkIndex;
use biped_model::so3::quaternion_xyzw;
use biped_model::thesis::footprint::{Attitude, Heading};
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

/// How far from 1 the squared norm of an Imu orientation may be: tf2 refuses the
/// rotation of a transform outside the same bound (its QUATERNION_NORMALIZATION_TOLERANCE).
/// A driver's quaternion normalised in single precision is within 1e-6 of it; one scaled
/// by a broken driver (to 1e-300, or denormal) is not a rotation the node should guess.
pub const UNIT_TOLERANCE: f64 = 0.01;

/// Why an Imu was refused: each reason is throttled on its own, so that one kind of
/// fault does not hide another.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImuReason {
    NoOrientation = 0,
    /// Zero or not finite.
    Quaternion = 1,
    NotUnit = 2,
    AngularVelocity = 3,
    /// `use_imu` is false (no reader: not reached).
    Off = 4,
}

pub const NUM_IMU_REASONS: usize = 5;

pub type ImuRefused = Refused<ImuReason>;

impl ImuRefused {
    fn new(reason: ImuReason, message: String) -> ImuRefused {
        ImuRefused { reason, message }
    }

    pub fn off() -> ImuRefused {
        ImuRefused::new(ImuReason::Off, "use_imu is false".into())
    }
}

/// The latest IMU reading, and the frame its outputs are published in.
#[derive(Clone, Debug)]
pub struct Gravity {
    pub settings: ImuSettings,
    /// Index of the IMU's link in the path's own link list.
    pub link: LinkIndex,
    pub frame_id: FrameId,
    world_r_imu: Option<Matrix3<f64>>,
    omega_imu: Vector3<f64>,
    omega_measured: bool,
}

impl Gravity {
    pub fn new(settings: ImuSettings, link: LinkIndex, frame_prefix: &str) -> Gravity {
        let frame_id = FrameId::new(&format!("{frame_prefix}{}", settings.footprint_frame));
        Gravity { settings, link, frame_id, world_r_imu: None, omega_imu: Vector3::zeros(), omega_measured: false }
    }

    /// Takes an Imu message, or says what is wrong with it (the previous reading stays).
    pub fn update(&mut self, m: &Imu) -> Result<(), ImuRefused> {
        // sensor_msgs/Imu: a first covariance element of -1 marks a field as not given.
        if m.orientation_covariance[0] == -1.0 {
            return Err(ImuRefused::new(ImuReason::NoOrientation, "it carries no orientation (orientation_covariance[0] = -1)".into()));
        }
        let o = &m.orientation;
        let xyzw = [o.x, o.y, o.z, o.w];
        let unit = normalized_xyzw(&xyzw).map_err(|e| {
            ImuRefused::new(ImuReason::Quaternion, e.to_string().replace("base orientation", "orientation"))
        })?;
        // Scaled first: the squares of a denormal-small quaternion underflow to zero.
        let largest = xyzw.iter().fold(0.0f64, |a, c| a.max(c.abs()));
        let norm = largest * xyzw.iter().map(|c| (c / largest).powi(2)).sum::<f64>().sqrt();
        if !((norm * norm - 1.0).abs() < UNIT_TOLERANCE) {
            return Err(ImuRefused::new(
                ImuReason::NotUnit,
                format!(
                    "orientation: the quaternion ({:e}, {:e}, {:e}, {:e}) has norm {}, not 1: an Imu orientation is a unit \
                     quaternion (accepted within |x²+y²+z²+w² − 1| < {UNIT_TOLERANCE}, tf2's tolerance)",
                    o.x,
                    o.y,
                    o.z,
                    o.w,
                    if (1e-3..1e3).contains(&norm) { format!("{norm}") } else { format!("{norm:e}") }
                ),
            ));
        }
        let w = &m.angular_velocity;
        let measured = m.angular_velocity_covariance[0] != -1.0;
        let omega = if !measured {
            Vector3::zeros()
        } else if [w.x, w.y, w.z].iter().all(|v| v.is_finite()) {
            Vector3::new(w.x, w.y, w.z)
        } else {
            return Err(ImuRefused::new(
                ImuReason::AngularVelocity,
                format!("angular_velocity must be finite, got ({}, {}, {})", w.x, w.y, w.z),
            ));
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
        let mut g = Gravity::new(s, LinkIndex::new(0), "r1/");
        assert_eq!(g.frame_id.as_str(), "r1/base_footprint");
        assert!(g.attitude(&Matrix3::identity()).is_none());
        let h = std::f64::consts::FRAC_1_SQRT_2;
        // 90° about z, as a driver in single precision gives it
        let mut m = Imu { orientation: Quaternion { x: 0.0, y: 0.0, z: h as f32 as f64, w: h as f32 as f64 }, ..Default::default() };
        g.update(&m).unwrap();
        let (a, _) = g.attitude(&Matrix3::identity()).unwrap();
        assert!((a.rotation * Vector3::x() - Vector3::y()).norm() < 1e-7);
        let refused = |g: &mut Gravity, m: &Imu| g.update(m).unwrap_err();
        m.orientation = Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 0.0 };
        let e = refused(&mut g, &m);
        assert!(e.reason == ImuReason::Quaternion && e.message.contains("zero"), "{e:?}");
        // a pitch of 0.3 rad scaled far from 1, down to a denormal: refused by name
        let (s, c) = (0.15f64.sin(), 0.15f64.cos());
        for scale in [3e-323, 1e-300, 1e-9, 0.99, 1.006, 1e300] {
            m.orientation = Quaternion { x: 0.0, y: s * scale, z: 0.0, w: c * scale };
            let e = refused(&mut g, &m);
            assert_eq!(e.reason, ImuReason::NotUnit, "{scale}: {e:?}");
            assert!(e.message.contains("not 1") && e.message.contains("0.01"), "{}", e.message);
        }
        // within the tolerance: normalised
        m.orientation = Quaternion { x: 0.0, y: s * 1.004, z: 0.0, w: c * 1.004 };
        g.update(&m).unwrap();
        let (a, _) = g.attitude(&Matrix3::identity()).unwrap();
        assert!((a.rotation * Vector3::z() - Vector3::new(0.3f64.sin(), 0.0, 0.3f64.cos())).norm() < 1e-12);
        g.update(&Imu { orientation: Quaternion { x: 0.0, y: 0.0, z: h, w: h }, ..Default::default() }).unwrap();
        m.orientation = Quaternion::default();
        m.orientation_covariance[0] = -1.0;
        let e = refused(&mut g, &m);
        assert!(e.reason == ImuReason::NoOrientation && e.message.contains("no orientation"), "{e:?}");
        m.orientation_covariance[0] = 0.0;
        m.angular_velocity.y = f64::NAN;
        let e = refused(&mut g, &m);
        assert!(e.reason == ImuReason::AngularVelocity && e.message.contains("angular_velocity"), "{e:?}");
        // the rejected readings left the last good one
        assert!((g.attitude(&Matrix3::identity()).unwrap().0.rotation * Vector3::x() - Vector3::y()).norm() < 1e-12);
        assert!(ImuSettings::from_params(true, "", "x", "north").unwrap_err().contains("footprint_heading"));
        assert_eq!(ImuSettings::from_params(false, "", "", "north").unwrap(), None);
    }
}
