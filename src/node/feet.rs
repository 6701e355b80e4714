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
use biped_model::{Data, LinkIndex, Robot};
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
    link: LinkIndex,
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
    frames: [(String, Option<LinkIndex>); 2],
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
                std::hint::black_box((out.contacts.clone(), out.zmp.clone(), out.foot_cop.clone(), out.markers.clone()));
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

    fn v3(p: &crate::msgs::Point) -> V3<f64> {
        V3::new(p.x, p.y, p.z)
    }

    /// Wrenches that stop: once the latest is older than `foot_wrench_max_age` (or stamped
    /// that far after the JointState: another clock), nothing measured comes of it: the
    /// contacts are the kinematics', the ZMP the model's (at rest: the CoM's projection on
    /// the floor), no CoP and no CoP marker; fresh wrenches bring the measurement back.
    #[test]
    fn stale_wrenches_fall_back_to_the_model_and_fresh_ones_come_back() {
        use crate::msgs::marker;
        let g = gold();
        let case = &g["bolt"]["cases"][0];
        let q = standing(case);
        let mut zero = case["qd"].clone();
        zero.as_object_mut().unwrap().values_mut().for_each(|v| *v = 0.0.into());
        let js = |sec: i32, nanosec: u32| {
            let mut j = urdf_joint_state(&q, Some(&zero), sec);
            j.header.stamp = Time::new(sec, nanosec);
            j
        };
        let mut c = core_for("bolt.urdf", bolt_params());
        let send = |c: &mut crate::node::engine::Core, sec: i32| {
            c.foot_wrench(0, &wrench("FL_FOOT", [0.5, 0.2, 7.0], [0.02, -0.01, 0.0], sec)).unwrap();
            c.foot_wrench(1, &wrench("FR_FOOT", [-0.3, 0.1, 6.0], [-0.01, 0.03, 0.0], sec)).unwrap();
        };
        let cops = |m: &[crate::msgs::Marker]| {
            m.iter().filter(|k| matches!(k.ns.as_str(), "cop" | "force")).map(|k| k.action).collect::<Vec<_>>()
        };
        send(&mut c, 1);
        let measured = c.process(&js(1, 0)).unwrap().clone();
        assert_eq!((measured.contacts.source.as_str(), measured.contacts.zmp_source.as_str()), ("force", "force"));
        assert!(measured.has_zmp && measured.has_foot_cop == [true, true]);
        assert_eq!(cops(measured.markers.markers.as_slice()), [marker::ADD; 4]);
        // 2 s on, no new wrench: stale (0.5 s at most)
        c.process(&js(3, 0)).unwrap();
        let stale = c.process(&js(3, 1_000_000)).unwrap().clone();
        assert_eq!((stale.contacts.source.as_str(), stale.contacts.zmp_source.as_str()), ("kinematics", "model"));
        assert!(stale.contacts.left_normal_force.is_nan() && stale.has_foot_cop == [false, false]);
        for age in stale.wrench_stale {
            assert!((age.unwrap() - 2.001).abs() < 1e-9, "{:?}", stale.wrench_stale);
        }
        let (z, com) = (v3(&stale.zmp.point), v3(&stale.com.point));
        assert!(stale.has_zmp && (z.x - com.x).abs() < 1e-12 && (z.y - com.y).abs() < 1e-12, "{z} {com}");
        let feet = c.settings.feet.as_ref().unwrap();
        let floor = [0, 1].map(|s| c.data.link_pose[feet.links[s]].act(&feet.contacts[s]).z);
        assert!((z.z - floor[0].min(floor[1])).abs() < 1e-12);
        assert!((z - v3(&measured.zmp.point)).norm() > 1e-4, "the model's ZMP is not the measured one here");
        assert_eq!(cops(stale.markers.markers.as_slice()), [marker::DELETE; 4]);
        // the ZMP marker follows the model's
        let zm = stale.markers.markers.as_slice().iter().find(|m| m.ns.as_str() == "zmp").unwrap();
        assert_eq!((zm.action, zm.pose.position), (marker::ADD, stale.zmp.point));
        // fresh again: measured, as before
        send(&mut c, 4);
        let back = c.process(&js(4, 0)).unwrap().clone();
        assert_eq!((back.contacts.source.as_str(), back.contacts.zmp_source.as_str()), ("force", "force"));
        assert!(back.wrench_stale == [None, None] && back.has_foot_cop == [true, true]);
        assert!((v3(&back.zmp.point) - v3(&measured.zmp.point)).norm() < 1e-12);
        // stamped 2 s after the JointState: no measurement of it either
        send(&mut c, 7);
        let ahead = c.process(&js(5, 0)).unwrap().clone();
        assert_eq!(ahead.contacts.source.as_str(), "kinematics");
        assert!(ahead.wrench_stale.iter().all(|a| (a.unwrap() + 2.0).abs() < 1e-9), "{:?}", ahead.wrench_stale);
    }

    /// The markers of the feet, with the IMU (the published CoPs in the footprint frame,
    /// the markers in the root frame like the others): each loaded foot's CoP, and an arrow
    /// from it along the ground's force, the robot's weight as long as its longest line;
    /// a foot out of contact has neither.
    #[test]
    fn cop_and_force_markers_in_the_root_frame() {
        use crate::msgs::marker;
        let g = gold();
        let case = &g["bolt"]["cases"][2];
        let js = urdf_joint_state(&standing(case), None, 5);
        let mut c = core_for("bolt.urdf", NodeParams { use_imu: true, ..bolt_params() });
        c.imu(&Imu { orientation: Quaternion { x: 0.05, y: -0.1, z: 0.2, w: (1.0f64 - 0.0525).sqrt() }, ..Default::default() })
            .unwrap();
        let weight = c.robot().total_mass * 9.80665;
        let (fl, fr) = ([0.1 * weight, -0.05 * weight, 0.7 * weight], [0.0, 0.0, 0.01 * weight]);
        c.foot_wrench(0, &wrench("FL_LOWER_LEG", fl, [0.03, -0.02, 0.01], 5)).unwrap();
        c.foot_wrench(1, &wrench("FR_FOOT", fr, [0.0; 3], 5)).unwrap();
        let out = c.process(&js).unwrap().clone();
        assert!(out.contacts.left_in_contact && !out.contacts.right_in_contact);
        let m = out.markers.markers.as_slice();
        let n = m.iter().filter(|k| k.ns.as_str() == "joints").count();
        assert_eq!(m.len(), n + crate::node::markers::EXTRA_MARKERS + crate::node::markers::FOOT_MARKERS);
        let ids: Vec<(&str, i32, i32)> = m[m.len() - 4..].iter().map(|k| (k.ns.as_str(), k.id, k.kind)).collect();
        assert_eq!(ids, [("cop", 0, marker::SPHERE), ("cop", 1, marker::SPHERE), ("force", 0, marker::ARROW), ("force", 1, marker::ARROW)]);
        let by = |ns: &str, id: i32| m.iter().find(|k| k.ns.as_str() == ns && k.id == id).unwrap();
        assert!(m.iter().all(|k| k.header.frame_id.as_str() == "base_link"));
        // root → footprint, from TF
        let tf = &out.tf.transforms.as_slice().last().unwrap().transform;
        let qr = &tf.rotation;
        let (r, t) = (matrix_from_xyzw(&[qr.x, qr.y, qr.z, qr.w]), V3::new(tf.translation.x, tf.translation.y, tf.translation.z));
        let cop = r * v3(&out.foot_cop[0].point) + t;
        let (sphere, arrow) = (by("cop", 0), by("force", 0));
        assert_eq!((sphere.action, arrow.action), (marker::ADD, marker::ADD));
        assert!((v3(&sphere.pose.position) - cop).norm() < 1e-12);
        let ends = arrow.points.as_slice();
        assert!(ends.len() == 2 && (v3(&ends[0]) - cop).norm() < 1e-12);
        // the force in the root frame: the sensor's reading turned by the lower leg's pose
        let lower_leg = c.robot().link_index("FL_LOWER_LEG").unwrap();
        let force = c.data.link_pose[lower_leg].rotation * V3::from(fl);
        let longest = m[..n].iter().map(|k| (v3(&k.points.as_slice()[1]) - v3(&k.points.as_slice()[0])).norm()).fold(0.0, f64::max);
        let want = cop + force * (longest / weight);
        assert!((v3(&ends[1]) - want).norm() < 1e-12, "{:?} vs {want}", ends[1]);
        assert_eq!((by("cop", 1).action, by("force", 1).action), (marker::DELETE, marker::DELETE));
        // without the sensors, no such markers
        let plain = core_for("bolt.urdf", NodeParams { foot_wrenches: false, ..bolt_params() });
        assert_eq!(plain.out.markers.markers.as_slice().len(), n + crate::node::markers::EXTRA_MARKERS);
    }
}
