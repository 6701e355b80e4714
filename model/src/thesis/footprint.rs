//! "Vertical" from gravity, not from the pelvis: the ground frame of REP-120
//! (`base_footprint`) from the base's measured orientation, and the inverted pendulum
//! (eqs 29–43) seen in it.
//!
//! The pendulum's α is an angle from the vertical (eq 32). Expressed in the pelvis frame,
//! a pitched or rolled pelvis tilts that vertical with it; here the base orientation
//! world_R_root (an IMU's, ENU as REP-103 has it) brings every point into a frame whose z
//! is against gravity. Assumed: flat, level ground under both feet, and the stance pivot
//! fixed on it (it neither slips nor rolls) for the velocities.
//!
//! The frame (REP-120, "base_footprint"): z up (against gravity), origin the barycentre of
//! the two soles' projections on the floor, the floor at the lower sole's height, and its
//! x axis the base's heading ([`Heading::Base`], REP-120's definition) or the world's
//! ([`Heading::World`]: x east as the IMU's world has it, so that φ is an azimuth in the
//! world and a yaw of the whole robot shows in it).

use crate::error::{check_overflow, Error};
use crate::thesis::pendulum::{spherical_rates, PendulumCoords};
use crate::spatial::transform::Transform;
use nalgebra::{Matrix3, Vector3};

/// Which way the footprint frame's x axis points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Heading {
    /// The base's yaw (REP-120's base_footprint): the frame turns with the robot.
    Base,
    /// The world's (the IMU's reference, east): the frame keeps its heading.
    World,
}

impl Heading {
    pub fn parse(s: &str) -> Result<Heading, Error> {
        match s {
            "base" => Ok(Heading::Base),
            "world" => Ok(Heading::World),
            other => Err(Error::InvalidValue {
                key: "footprint_heading".into(),
                value: format!("'{other}'"),
                reason: "must be 'base' (REP-120: the base's yaw) or 'world' (the IMU's heading)".into(),
            }),
        }
    }
}

/// The base's orientation in the world and its angular velocity (world axes; zero when
/// not measured).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Attitude {
    /// world_R_root
    pub rotation: Matrix3<f64>,
    pub angular_velocity: Vector3<f64>,
}

impl Attitude {
    /// From an IMU fixed to a link of the robot: its orientation world_R_imu, its angular
    /// velocity in its own axes (as sensor_msgs/Imu carries it), and root_R_imu from the
    /// forward kinematics. world_R_root = world_R_imu · (root_R_imu)ᵀ.
    pub fn from_imu(world_r_imu: &Matrix3<f64>, omega_imu: &Vector3<f64>, root_r_imu: &Matrix3<f64>) -> Attitude {
        Attitude { rotation: world_r_imu * root_r_imu.transpose(), angular_velocity: world_r_imu * omega_imu }
    }
}

/// The footprint frame at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footprint {
    /// root_M_footprint: the frame's pose in the root frame (TF: parent root, child
    /// footprint).
    pub pose: Transform,
    /// Heading angle of the frame's x axis in the world, and its rate.
    pub heading: f64,
    pub heading_rate: f64,
    world_r_root: Matrix3<f64>,
    /// footprint_R_world = Rz(heading)ᵀ
    footprint_r_world: Matrix3<f64>,
    /// The frame's origin from the root's, in world axes.
    origin: Vector3<f64>,
    omega: Vector3<f64>,
}

fn rz(h: f64) -> Matrix3<f64> {
    let (s, c) = h.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

impl Footprint {
    /// The frame for `attitude` with the feet's soles at `soles` (root frame).
    pub fn new(attitude: &Attitude, heading: Heading, soles: &[Vector3<f64>; 2]) -> Footprint {
        let r = attitude.rotation;
        let w = attitude.angular_velocity;
        let (heading, heading_rate) = match heading {
            Heading::World => (0.0, 0.0),
            Heading::Base => {
                // The ZYX yaw atan2(R10, R00), and its rate from Ṙ = [ω]× R (the x column's
                // projection on the ground turning).
                let (r00, r10, r20) = (r[(0, 0)], r[(1, 0)], r[(2, 0)]);
                let d00 = w.y * r20 - w.z * r10;
                let d10 = w.z * r00 - w.x * r20;
                let rho2 = r00 * r00 + r10 * r10;
                let rate = if rho2 > 1e-24 { (r00 * d10 - r10 * d00) / rho2 } else { 0.0 };
                (r10.atan2(r00), rate)
            }
        };
        let world = [r * soles[0], r * soles[1]];
        let origin = Vector3::new(
            0.5 * (world[0].x + world[1].x),
            0.5 * (world[0].y + world[1].y),
            world[0].z.min(world[1].z),
        );
        let world_r_footprint = rz(heading);
        let rt = r.transpose();
        Footprint {
            pose: Transform { rotation: rt * world_r_footprint, translation: rt * origin },
            heading,
            heading_rate,
            world_r_root: r,
            footprint_r_world: world_r_footprint.transpose(),
            origin,
            omega: w,
        }
    }

    /// A point given in the root frame, in the footprint frame.
    pub fn point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.footprint_r_world * (self.world_r_root * p - self.origin)
    }

    /// The height of a root-frame point above the world's horizontal through the root:
    /// what "lower" means for choosing the stance foot.
    pub fn height(&self, p: &Vector3<f64>) -> f64 {
        self.world_r_root.row(2).dot(&p.transpose())
    }
}

/// The pendulum in the footprint frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GroundPendulum {
    pub com: Vector3<f64>,
    pub pivot: Vector3<f64>,
    /// (x_A, y_A, α, φ, l) with α from the vertical and φ from the frame's x axis.
    pub coords: PendulumCoords,
    /// With velocities: the CoM's velocity over the ground (footprint axes) and the rates
    /// of `coords` (ẋ_A = ẏ_A = 0: the pivot is the fixed point).
    pub com_velocity: Option<Vector3<f64>>,
    pub rates: Option<PendulumCoords>,
}

/// The pendulum from the CoM `com` to the pivot `pivot` (root frame), with their
/// velocities relative to the root when known, seen in `frame`.
pub fn ground_pendulum(
    frame: &Footprint,
    com: &Vector3<f64>,
    pivot: &Vector3<f64>,
    velocities: Option<(Vector3<f64>, Vector3<f64>)>,
) -> Result<GroundPendulum, Error> {
    let c = frame.point(com);
    let a = frame.point(pivot);
    let d = c - a;
    let l = d.norm();
    if !(l > 0.0) {
        return Err(Error::Domain("the CoM coincides with the pivot: the pendulum is undefined".into()));
    }
    let coords = PendulumCoords { x: a.x, y: a.y, alpha: (d.z / l).clamp(-1.0, 1.0).acos(), phi: d.y.atan2(d.x), l };
    let (mut com_velocity, mut rates) = (None, None);
    if let Some((com_dot, pivot_dot)) = velocities {
        // Over the ground, the pivot at rest: the base's rotation carries the leg too
        // (v = R(ċ − ȧ) + ω × R(c − a)).
        let r = frame.world_r_root;
        let d_world = r * (com - pivot);
        let v_world = r * (com_dot - pivot_dot) + frame.omega.cross(&d_world);
        let v = frame.footprint_r_world * v_world;
        // The leg seen from a frame turning at the heading rate.
        let turning = Vector3::z().cross(&d_world) * frame.heading_rate;
        let mut q = spherical_rates(&d, &(frame.footprint_r_world * (v_world - turning)));
        q.x = 0.0;
        q.y = 0.0;
        check_overflow("pendulum rates", &[q.alpha, q.phi, q.l, v.x, v.y, v.z])?;
        com_velocity = Some(v);
        rates = Some(q);
    }
    Ok(GroundPendulum { com: c, pivot: a, coords, com_velocity, rates })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spatial::so3::rodrigues;

    fn attitude(r: Matrix3<f64>, w: Vector3<f64>) -> Attitude {
        Attitude { rotation: r, angular_velocity: w }
    }

    #[test]
    fn level_base_keeps_the_pelvis_axes_and_drops_to_the_floor() {
        let soles = [Vector3::new(0.1, 0.0, -0.9), Vector3::new(-0.1, 0.2, -1.0)];
        let f = Footprint::new(&attitude(Matrix3::identity(), Vector3::zeros()), Heading::Base, &soles);
        assert_eq!(f.pose.rotation, Matrix3::identity());
        assert!((f.pose.translation - Vector3::new(0.0, 0.1, -1.0)).norm() < 1e-15);
        assert!((f.point(&Vector3::zeros()) - Vector3::new(0.0, -0.1, 1.0)).norm() < 1e-15);
    }

    #[test]
    fn heading_rate_is_the_derivative_of_the_heading() {
        let r0 = rodrigues(&Vector3::new(0.3, -0.4, 0.85).normalize(), 0.9);
        let w = Vector3::new(0.7, -0.2, 1.3);
        let soles = [Vector3::new(0.1, 0.0, -0.9), Vector3::new(-0.1, 0.2, -1.0)];
        let h = 1e-6;
        let at = |t: f64| {
            let r = rodrigues(&w.normalize(), w.norm() * t) * r0;
            Footprint::new(&attitude(r, w), Heading::Base, &soles)
        };
        let numeric = (at(h).heading - at(-h).heading) / (2.0 * h);
        assert!((at(0.0).heading_rate - numeric).abs() < 1e-7, "{} vs {numeric}", at(0.0).heading_rate);
    }

    #[test]
    fn rates_are_the_derivatives_of_the_coordinates() {
        // A base turning at ω, a CoM and pivot moving in the root frame: the rates must be
        // the time derivatives of what the coordinates read (central differences).
        let w = Vector3::new(0.4, -0.3, 0.9);
        let r0 = rodrigues(&Vector3::new(0.2, 0.5, 0.8).normalize(), 0.3);
        let (c0, cd) = (Vector3::new(0.05, 0.1, 0.0), Vector3::new(0.3, -0.2, 0.1));
        let (a0, ad) = (Vector3::new(0.1, 0.0, -1.0), Vector3::new(-0.05, 0.02, 0.0));
        for heading in [Heading::Base, Heading::World] {
            let at = |t: f64| {
                let r = rodrigues(&w.normalize(), w.norm() * t) * r0;
                let (a, c) = (a0 + ad * t, c0 + cd * t);
                let f = Footprint::new(&attitude(r, w), heading, &[a, a + Vector3::new(0.2, 0.0, 0.05)]);
                let world = (r * (c - a), f.heading);
                (ground_pendulum(&f, &c, &a, Some((cd, ad))).unwrap(), world)
            };
            let h = 1e-6;
            let ((p1, (d1, h1)), (p0, (d0, h0))) = (at(h), at(-h));
            let (now, _) = at(0.0);
            let r = now.rates.unwrap();
            let num = |f: fn(&PendulumCoords) -> f64| (f(&p1.coords) - f(&p0.coords)) / (2.0 * h);
            assert!((r.alpha - num(|q| q.alpha)).abs() < 1e-6, "{heading:?} α̇ {} vs {}", r.alpha, num(|q| q.alpha));
            assert!((r.phi - num(|q| q.phi)).abs() < 1e-6, "{heading:?} φ̇ {} vs {}", r.phi, num(|q| q.phi));
            assert!((r.l - num(|q| q.l)).abs() < 1e-6, "{heading:?} l̇");
            // The CoM's velocity over the ground, pivot at rest: d(R(c − a))/dt.
            let v_world = (d1 - d0) / (2.0 * h);
            let v = rz(0.5 * (h1 + h0)).transpose() * v_world;
            assert!((now.com_velocity.unwrap() - v).norm() < 1e-6, "{heading:?} v");
        }
    }

    #[test]
    fn parse_names_the_choices() {
        assert_eq!(Heading::parse("base").unwrap(), Heading::Base);
        assert!(Heading::parse("yaw").unwrap_err().to_string().contains("'base'"));
    }
}
