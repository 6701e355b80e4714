//! How the robot stands: the feet's force/torque sensors (`foot_wrenches`), which feet are
//! in contact, each loaded foot's centre of pressure and the measured ZMP.
//!
//! A sensor's message (geometry_msgs/WrenchStamped, as ros2_control's
//! force_torque_sensor_broadcaster publishes it) is the wrench the ground exerts on the
//! foot, expressed in its `frame_id` (a link or fixed frame of the robot) about that frame's
//! origin; `foot_wrench_sign: -1.0` takes sensors that report the foot's wrench on the
//! ground instead. The latest valid sample of each foot is kept; a JointState uses it when
//! its stamp is within `foot_wrench_max_age` of the JointState's, else the contacts of
//! that JointState come from the kinematics (and its ZMP from the model: nothing measured
//! is published from an old sample).

use super::input::Refused;
use super::settings::Feet;
pub use super::stance::ContactSettings;
use crate::msgs::InWrenchStamped;
use biped_model::centre_of_pressure::{centre_of_pressure, zero_moment_point, Plane, PointWrench};
use biped_model::{Data, Robot};
use nalgebra::Vector3 as V3;

/// Why a wrench was refused (one throttle slot per foot and reason).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WrenchReason {
    NonFinite = 0,
    UnknownFrame = 1,
    /// At a JointState: the latest sample is too old, or none has come.
    Stale = 2,
    /// At a JointState: the foot is pulled towards the ground (a sign convention reversed?).
    Pulling = 3,
}

pub const NUM_WRENCH_REASONS: usize = 4;

pub type WrenchRefused = Refused<WrenchReason>;

/// The latest valid sample of one foot, with the sign applied, in its sensor frame.
#[derive(Clone, Copy, Debug)]
struct Sample {
    stamp_ns: i64,
    link: usize,
    force: V3<f64>,
    torque: V3<f64>,
}

/// The sensors' latest samples and the contact state across JointStates.
#[derive(Clone, Debug)]
pub struct FeetState {
    pub settings: ContactSettings,
    latest: [Option<Sample>; 2],
    /// The last frame_id of each foot's messages and the link it names (None: unknown):
    /// a sensor repeats one frame, so each distinct name is looked up once.
    frames: [(String, Option<usize>); 2],
    /// The contact state of the latest accepted JointState (the hysteresis' memory).
    pub in_contact: [bool; 2],
    /// Whether that state came from the sensors.
    pub from_force: bool,
}

/// The contacts of one JointState, everything in the root frame.
#[derive(Clone, Copy, Debug)]
pub struct Stand {
    pub in_contact: [bool; 2],
    /// NaN from the kinematics.
    pub normal_force: [f64; 2],
    pub from_force: bool,
    /// Each loaded foot's wrench (root frame, about its sensor's origin).
    pub wrench: [Option<PointWrench>; 2],
    /// Each foot in contact: its CoP on its sole plane.
    pub cop: [Option<V3<f64>>; 2],
    /// With the sensors and a foot in contact: the ZMP on the floor.
    pub zmp: Option<V3<f64>>,
    /// Per foot: Some(age in seconds; infinite when none came, negative when stamped after
    /// the JointState) when its sample was too far from the JointState's stamp.
    pub stale: [Option<f64>; 2],
    /// Per foot: the (negative) normal force when the ground pulls it.
    pub pulling: [Option<f64>; 2],
}

impl FeetState {
    pub fn new(settings: ContactSettings) -> FeetState {
        FeetState { settings, latest: [None; 2], frames: Default::default(), in_contact: [false; 2], from_force: false }
    }

    /// Takes one foot's message (0 left, 1 right), or says what is wrong with it (the
    /// previous sample stays).
    pub fn update(&mut self, side: usize, m: &InWrenchStamped, robot: &Robot, prefix: &str) -> Result<(), WrenchRefused> {
        let (f, t) = (&m.wrench.force, &m.wrench.torque);
        if ![f.x, f.y, f.z, t.x, t.y, t.z].iter().all(|v| v.is_finite()) {
            return Err(WrenchRefused {
                reason: WrenchReason::NonFinite,
                message: format!(
                    "the wrench must be finite, got force ({}, {}, {}) and torque ({}, {}, {})",
                    f.x, f.y, f.z, t.x, t.y, t.z
                ),
            });
        }
        let cache = &mut self.frames[side];
        if cache.0 != m.header.frame_id || (cache.0.is_empty() && cache.1.is_none()) {
            let name = m.header.frame_id.strip_prefix(prefix).unwrap_or(&m.header.frame_id);
            cache.1 = robot.link_index(name);
            cache.0.clear();
            cache.0.push_str(&m.header.frame_id);
        }
        let Some(link) = cache.1 else {
            return Err(WrenchRefused {
                reason: WrenchReason::UnknownFrame,
                message: format!(
                    "frame_id {} is no frame of the robot (its links: {})",
                    biped_model::error::quoted(&m.header.frame_id),
                    super::settings::link_list(robot)
                ),
            });
        };
        let s = self.settings.sign;
        self.latest[side] = Some(Sample {
            stamp_ns: m.header.stamp.to_nanos(),
            link,
            force: V3::new(f.x, f.y, f.z) * s,
            torque: V3::new(t.x, t.y, t.z) * s,
        });
        Ok(())
    }

    /// The contacts of a JointState at `stamp_ns` whose forward kinematics are in `data`:
    /// `contacts` are the feet's contact points (root frame), `up` the direction against
    /// gravity (root frame), `stance` the stance side when fixed by a parameter.
    pub fn stand(
        &self,
        data: &Data,
        feet: &Feet,
        contacts: &[V3<f64>; 2],
        up: &V3<f64>,
        stamp_ns: i64,
        stance: Option<usize>,
    ) -> Stand {
        let mut st = Stand {
            in_contact: [false; 2],
            normal_force: [f64::NAN; 2],
            from_force: false,
            wrench: [None; 2],
            cop: [None; 2],
            zmp: None,
            stale: [None; 2],
            pulling: [None; 2],
        };
        let heights = [up.dot(&contacts[0]), up.dot(&contacts[1])];
        let lower = usize::from(heights[0] >= heights[1]);
        if self.settings.wrenches {
            let mut fresh = true;
            for side in 0..2 {
                match self.latest[side] {
                    // A sample stamped well after the JointState is no measurement of it
                    // either (another clock): it would stay "fresh" after the sensor stops.
                    Some(s) if (stamp_ns - s.stamp_ns).abs() <= self.settings.max_age_ns => {
                        let pose = &data.link_pose[s.link];
                        let w = PointWrench { point: pose.translation, force: pose.rotation * s.force, torque: pose.rotation * s.torque };
                        st.wrench[side] = Some(w);
                        st.normal_force[side] = w.force.dot(up);
                    }
                    Some(s) => {
                        st.stale[side] = Some((stamp_ns - s.stamp_ns) as f64 * 1e-9);
                        fresh = false;
                    }
                    None => {
                        st.stale[side] = Some(f64::INFINITY);
                        fresh = false;
                    }
                }
            }
            if fresh {
                st.from_force = true;
                for side in 0..2 {
                    let n = st.normal_force[side];
                    // Hysteresis, against the state of the latest sample measured.
                    let was = self.from_force && self.in_contact[side];
                    st.in_contact[side] = if was { n > self.settings.force_off } else { n > self.settings.force_on };
                    if n < -self.settings.force_on {
                        st.pulling[side] = Some(n);
                    }
                }
            } else {
                st.normal_force = [f64::NAN; 2];
                st.wrench = [None; 2];
            }
        }
        if !st.from_force {
            let first = stance.unwrap_or(lower);
            st.in_contact[first] = true;
            st.in_contact[1 - first] = (heights[0] - heights[1]).abs() <= self.settings.height_band;
        }
        // Each foot in contact: its CoP on its sole plane (through its contact point,
        // normal to the foot frame's z axis).
        for side in 0..2 {
            if let (true, Some(w)) = (st.in_contact[side], &st.wrench[side]) {
                let pose = &data.link_pose[feet.links[side]];
                let sole = Plane { point: contacts[side], normal: pose.rotation.column(2).into_owned() };
                st.cop[side] = centre_of_pressure(&sole, w);
            }
        }
        if st.from_force && (st.in_contact[0] || st.in_contact[1]) {
            let floor = Plane { point: contacts[lower], normal: *up };
            let ws = [st.wrench[0].unwrap_or_default(), st.wrench[1].unwrap_or_default()];
            st.zmp = zero_moment_point(&floor, &ws);
        }
        st
    }

    /// Remembers an accepted JointState's contacts: the next one's hysteresis starts from
    /// them when they were measured, from the on-threshold after the kinematics.
    pub fn commit(&mut self, st: &Stand) {
        self.in_contact = st.in_contact;
        self.from_force = st.from_force;
    }
}

impl Stand {
    /// The stance (pivot) foot: the parameter's, else the one in contact (the previous
    /// stance while both are), else the lower.
    pub fn stance(&self, fixed: Option<usize>, previous: Option<usize>, lower: usize) -> usize {
        if let Some(s) = fixed {
            return s;
        }
        match self.in_contact {
            [true, false] => 0,
            [false, true] => 1,
            [true, true] if self.from_force => match previous {
                Some(p) => p,
                None => usize::from(self.normal_force[1] > self.normal_force[0]),
            },
            _ => lower,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::{Header, Imu, Quaternion, Time, Vector3, Wrench};
    use crate::node::engine::tests::counting::allocations;
    use crate::node::engine::tests::{core_for, gold, urdf_joint_state};
    use crate::node::settings::NodeParams;
    use biped_model::so3::matrix_from_xyzw;

    fn bolt_params() -> NodeParams {
        NodeParams {
            left_foot_frame: "FL_FOOT".into(),
            right_foot_frame: "FR_FOOT".into(),
            foot_wrenches: true,
            foot_wrench_max_age: 0.5,
            ..Default::default()
        }
    }

    /// Bolt standing: every joint a little off zero, the soles near level.
    fn standing(case: &serde_json::Value) -> serde_json::Value {
        let mut q = case["q"].clone();
        for (k, (_, v)) in q.as_object_mut().unwrap().iter_mut().enumerate() {
            *v = (0.15 * (1.7 * k as f64 + 0.4).sin()).into();
        }
        q
    }

    fn wrench(frame: &str, f: [f64; 3], t: [f64; 3], sec: i32) -> InWrenchStamped {
        InWrenchStamped {
            header: Header { stamp: Time::new(sec, 0), frame_id: frame.into() },
            wrench: Wrench { force: Vector3 { x: f[0], y: f[1], z: f[2] }, torque: Vector3 { x: t[0], y: t[1], z: t[2] } },
        }
    }

    #[test]
    fn contact_parameters_are_checked() {
        let ok = |sign, age, on, off, band| ContactSettings::from_params(true, sign, age, on, off, band, true, 100.0);
        let s = ok(1.0, 0.1, 0.3, 0.1, 0.0).unwrap();
        assert_eq!((s.force_on, s.force_off, s.max_age_ns), (30.0, 10.0, 100_000_000));
        for (e, needle) in [
            (ok(0.5, 0.1, 0.3, 0.1, 0.0), "foot_wrench_sign"),
            (ok(1.0, 0.0, 0.3, 0.1, 0.0), "foot_wrench_max_age"),
            (ok(1.0, f64::NAN, 0.3, 0.1, 0.0), "foot_wrench_max_age"),
            (ok(-1.0, 0.1, 0.1, 0.3, 0.0), "contact_load_off"),
            (ok(1.0, 0.1, 0.3, -0.1, 0.0), "contact_load_on"),
            (ok(1.0, 0.1, 0.3, 0.1, -1.0), "contact_height_band"),
        ] {
            let e = e.unwrap_err();
            assert!(e.contains(needle) && !e.contains('\n'), "{e}");
        }
        // the sensors are the feet's
        let p = NodeParams { foot_wrenches: true, ..Default::default() };
        let urdf = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/gold/urdf/bolt.urdf")).unwrap();
        let e = super::super::settings::RobotSettings::from_urdf(&p, urdf, "bolt".into()).unwrap_err();
        assert!(e.contains("foot_wrenches") && e.contains("left_foot_frame"), "{e}");
    }

    /// The steady state takes wrenches and JointStates without allocating; a sensor frame
    /// that changes is looked up again, once.
    #[test]
    fn the_foot_wrench_path_does_not_allocate() {
        let g = gold();
        let case = &g["bolt"]["cases"][0];
        let mut c = core_for("bolt.urdf", bolt_params());
        let js: Vec<_> = (1..30).map(|s| urdf_joint_state(&standing(case), Some(&case["qd"]), s)).collect();
        let w: Vec<_> = (1..30).map(|s| [wrench("FL_FOOT", [1.0, 2.0, 8.0], [0.1, 0.0, 0.0], s), wrench("FR_LOWER_LEG", [0.0, 0.0, 6.0], [0.0, 0.1, 0.0], s)]).collect();
        c.foot_wrench(0, &w[0][0]).unwrap();
        c.foot_wrench(1, &w[0][1]).unwrap();
        assert!(c.process(&js[0]).unwrap().contacts.source.as_str() == "force");
        let n = allocations(|| {
            for (js, w) in js.iter().zip(&w).skip(1) {
                c.foot_wrench(0, &w[0]).unwrap();
                c.foot_wrench(1, &w[1]).unwrap();
                let out = c.process(js).unwrap();
                assert!(out.has_zmp);
                std::hint::black_box((out.contacts.clone(), out.zmp.clone(), out.foot_cop.clone()));
            }
        });
        assert_eq!(n, 0, "allocations on the foot wrench path");
        assert_eq!(c.feet_in_contact(), [true, true]);
        // another frame: looked up, and the unknown one refused by name
        c.foot_wrench(0, &wrench("FL_LOWER_LEG", [0.0; 3], [0.0; 3], 40)).unwrap();
        let e = c.foot_wrench(0, &wrench("nowhere", [0.0; 3], [0.0; 3], 40)).unwrap_err();
        assert!(e.reason == WrenchReason::UnknownFrame && e.message.contains("'nowhere'"), "{e:?}");
        let e = c.foot_wrench(1, &wrench("FR_FOOT", [0.0, f64::INFINITY, 0.0], [0.0; 3], 40)).unwrap_err();
        assert_eq!(e.reason, WrenchReason::NonFinite);
    }

    /// With the IMU, "up" is gravity's: the normal force is the world z of the force, the
    /// CoP is the root-frame one seen in the footprint frame, and the ZMP lies on the
    /// horizontal through the lower foot with no horizontal moment about it.
    #[test]
    fn with_the_imu_the_floor_is_gravitys() {
        let g = gold();
        let case = &g["bolt"]["cases"][1];
        let js = urdf_joint_state(&standing(case), None, 5);
        let xyzw = {
            let (x, y, z, w) = (0.1, -0.2, 0.05, 1.0);
            let n = f64::sqrt(x * x + y * y + z * z + w * w);
            [x / n, y / n, z / n, w / n]
        };
        let world_r_root = matrix_from_xyzw(&xyzw);
        let mut plain = core_for("bolt.urdf", bolt_params());
        let mut tilted = core_for("bolt.urdf", NodeParams { use_imu: true, ..bolt_params() });
        tilted.imu(&Imu { orientation: Quaternion { x: xyzw[0], y: xyzw[1], z: xyzw[2], w: xyzw[3] }, ..Default::default() }).unwrap();
        let (fl, fr) = ([2.0, -1.0, 9.0], [-1.0, 0.5, 7.0]);
        let (tl, tr) = ([0.05, -0.02, 0.01], [-0.03, 0.04, 0.0]);
        for c in [&mut plain, &mut tilted] {
            c.foot_wrench(0, &wrench("FL_FOOT", fl, tl, 5)).unwrap();
            c.foot_wrench(1, &wrench("FR_FOOT", fr, tr, 5)).unwrap();
        }
        let a = plain.process(&js).unwrap().clone();
        let b = tilted.process(&js).unwrap().clone();
        assert_eq!(b.contacts.header.frame_id.as_str(), "base_footprint");
        let data = &tilted.data;
        let s = &tilted.settings;
        let feet = s.feet.as_ref().unwrap();
        let root_wrench = |side: usize, f: [f64; 3], t: [f64; 3]| {
            let pose = &data.link_pose[feet.links[side]];
            PointWrench { point: pose.translation, force: pose.rotation * V3::from(f), torque: pose.rotation * V3::from(t) }
        };
        let ws = [root_wrench(0, fl, tl), root_wrench(1, fr, tr)];
        let normal = [b.contacts.left_normal_force, b.contacts.right_normal_force];
        for k in 0..2 {
            assert!((normal[k] - (world_r_root * ws[k].force).z).abs() < 1e-12, "{normal:?}");
        }
        assert!((a.contacts.left_normal_force - ws[0].force.z).abs() < 1e-12);
        // the footprint's pose on TF (root → footprint)
        let tf = &b.tf.transforms.as_slice().last().unwrap().transform;
        let q = &tf.rotation;
        let (r, t) = (matrix_from_xyzw(&[q.x, q.y, q.z, q.w]), V3::new(tf.translation.x, tf.translation.y, tf.translation.z));
        let to_footprint = |p: &V3<f64>| r.transpose() * (p - t);
        for k in 0..2 {
            assert!(a.has_foot_cop[k] && b.has_foot_cop[k]);
            let (pa, pb) = (&a.foot_cop[k].point, &b.foot_cop[k].point);
            let want = to_footprint(&V3::new(pa.x, pa.y, pa.z));
            assert!((want - V3::new(pb.x, pb.y, pb.z)).norm() < 1e-12, "{want} {pb:?}");
        }
        // ZMP: on the floor through the lower foot, no horizontal moment about it
        let contacts = [0, 1].map(|k| to_footprint(&data.link_pose[feet.links[k]].translation));
        let z = V3::new(b.zmp.point.x, b.zmp.point.y, b.zmp.point.z);
        assert!((z.z - contacts[0].z.min(contacts[1].z)).abs() < 1e-12, "{z} {contacts:?}");
        let in_footprint = |w: &PointWrench| PointWrench { point: to_footprint(&w.point), force: r.transpose() * w.force, torque: r.transpose() * w.torque };
        let m = in_footprint(&ws[0]).moment_about(&z) + in_footprint(&ws[1]).moment_about(&z);
        assert!(m.x.abs() < 1e-12 && m.y.abs() < 1e-12, "{m}");
        // and the root frame's ZMP differs: its floor is the root's xy
        assert!((V3::new(a.zmp.point.x, a.zmp.point.y, a.zmp.point.z) - (r * z + t)).norm() > 1e-4);
    }
}
