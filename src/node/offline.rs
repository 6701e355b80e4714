//! The node's per-message work without DDS: the same parameters, the same engine and the
//! same rules for what is published, with the messages handed to a [`Sink`] instead of
//! publishers. `biped bag` runs recorded JointStates through it.

use super::engine::{Core, Heard};
use super::feet::WrenchRefused;
use super::input::Rejected;
use super::settings::{self, NodeParams};
use crate::msgs::{Imu, InWrenchStamped, JointState, StringMsg, Time};
use crate::params::ParameterValue;
use serde::Serialize;

/// One output topic of the node: its name relative to the node's namespace (as the node
/// resolves it) and its ROS type.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Topic {
    LinkPoses,
    Com,
    ComVelocity,
    Pivot,
    Coordinates,
    Rates,
    CapturePoint,
    CentroidalMomentum,
    Contacts,
    LeftCop,
    RightCop,
    Zmp,
    SupportPolygon,
    BalanceMargins,
    StandingTorques,
    Markers,
    Tf,
    TfStatic,
    RobotDescription,
}

impl Topic {
    /// In the order the node publishes them for one JointState (then the two latched).
    pub const ALL: [Topic; 19] = [
        Topic::LinkPoses,
        Topic::Com,
        Topic::ComVelocity,
        Topic::Pivot,
        Topic::Coordinates,
        Topic::Rates,
        Topic::CapturePoint,
        Topic::CentroidalMomentum,
        Topic::Contacts,
        Topic::LeftCop,
        Topic::RightCop,
        Topic::Zmp,
        Topic::SupportPolygon,
        Topic::BalanceMargins,
        Topic::StandingTorques,
        Topic::Markers,
        Topic::Tf,
        Topic::TfStatic,
        Topic::RobotDescription,
    ];

    /// [left, right] foot's CoP.
    const COP: [Topic; 2] = [Topic::LeftCop, Topic::RightCop];

    /// The name the node gives it (`/tf` and `/tf_static` are absolute, as
    /// robot_state_publisher's).
    pub fn name(self) -> &'static str {
        match self {
            Topic::LinkPoses => "link_poses",
            Topic::Com => "com",
            Topic::ComVelocity => "com_velocity",
            Topic::Pivot => "pendulum/pivot",
            Topic::Coordinates => "pendulum/coordinates",
            Topic::Rates => "pendulum/rates",
            Topic::CapturePoint => "capture_point",
            Topic::CentroidalMomentum => "centroidal_momentum",
            Topic::Contacts => "contacts",
            Topic::LeftCop => "left_foot/cop",
            Topic::RightCop => "right_foot/cop",
            Topic::Zmp => "zmp",
            Topic::SupportPolygon => "support_polygon",
            Topic::BalanceMargins => "balance_margins",
            Topic::StandingTorques => "standing_torques",
            Topic::Markers => "markers",
            Topic::Tf => "/tf",
            Topic::TfStatic => "/tf_static",
            Topic::RobotDescription => "robot_description",
        }
    }

    /// package/msg/Type
    pub fn type_name(self) -> &'static str {
        match self {
            Topic::LinkPoses => "geometry_msgs/msg/PoseArray",
            Topic::Com | Topic::Pivot | Topic::CapturePoint | Topic::LeftCop | Topic::RightCop | Topic::Zmp => {
                "geometry_msgs/msg/PointStamped"
            }
            Topic::ComVelocity | Topic::Coordinates | Topic::Rates => "geometry_msgs/msg/Vector3Stamped",
            Topic::CentroidalMomentum => "biped_dynamics_interfaces/msg/CentroidalMomentum",
            Topic::Contacts => "biped_dynamics_interfaces/msg/Contacts",
            Topic::SupportPolygon => "geometry_msgs/msg/PolygonStamped",
            Topic::BalanceMargins => "biped_dynamics_interfaces/msg/BalanceMargins",
            Topic::StandingTorques => "sensor_msgs/msg/JointState",
            Topic::Markers => "visualization_msgs/msg/MarkerArray",
            Topic::Tf | Topic::TfStatic => "tf2_msgs/msg/TFMessage",
            Topic::RobotDescription => "std_msgs/msg/String",
        }
    }
}

/// Where the messages go.
pub trait Sink {
    fn put<M: Serialize>(&mut self, topic: Topic, message: &M);
}

/// What one JointState gave, for a plot: in the frame of `com` (the root link's, or
/// the footprint frame with `use_imu`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    pub stamp: Time,
    pub com: [f64; 3],
    /// With feet.
    pub pivot: Option<[f64; 3]>,
    /// With feet and a CoM velocity.
    pub capture_point: Option<[f64; 3]>,
    /// With feet: measured with foot_wrenches, else the model's once it is known.
    pub zmp: Option<[f64; 3]>,
    /// With a support polygon: the capture point's and the ZMP's margins (NaN unknown);
    /// the polygon itself is [`Offline::support_polygon`].
    pub margins: Option<[f64; 2]>,
    /// With foot_wrenches, per foot: Some(age, s; infinite when none came) when the
    /// latest wrench was too old for this JointState (the node warns).
    pub wrench_stale: [Option<f64>; 2],
    /// Per foot: the normal force when the ground pulls the foot (the node warns).
    pub wrench_pulling: [Option<f64>; 2],
}

/// The node's engine for the parameters `values`, without DDS.
pub struct Offline {
    core: Core,
    params: NodeParams,
    /// The latest JointState's support polygon (x, y, z), empty when it had none.
    polygon: Vec<[f64; 3]>,
}

fn xyz(p: &crate::msgs::Point) -> [f64; 3] {
    [p.x, p.y, p.z]
}

impl Offline {
    /// As the node starts: the same parameter checks, the same robot (returns the
    /// warnings the node would log).
    pub fn new(values: &[(String, ParameterValue)]) -> Result<(Offline, Vec<String>), String> {
        let (params, mut warnings) = NodeParams::from_values(values)?;
        if params.source()? == settings::DescriptionSource::Topic {
            return Err("parameter 'description_source' is 'topic', and there is no robot_description to read: \
                        give the robot (a URDF) as config_file or robot_description"
                .into());
        }
        let (robot, more) = settings::choose(&params)?;
        warnings.extend(more);
        let mut core = Core::new(robot)?;
        // Every output is written, as for a node whose every output is heard.
        core.heard = Heard::default();
        Ok((Offline { core, params, polygon: Vec::new() }, warnings))
    }

    /// The robot, in a few words: its name, where it came from, its joints.
    pub fn describe(&self) -> String {
        let r = self.core.robot();
        format!("robot '{}' from {} ({} joints)", r.name, self.core.settings().source, r.nv())
    }

    /// The frame of `com`, `capture_point` and the pivot: the root's, or with `use_imu`
    /// the footprint frame.
    pub fn com_frame(&self) -> String {
        if self.params.use_imu {
            return format!("{}{}", self.params.frame_prefix, self.params.footprint_frame);
        }
        self.core.root_frame().as_str().to_string()
    }

    pub fn uses_imu(&self) -> bool {
        self.params.use_imu
    }

    /// Whether the node would subscribe the feet's force/torque sensors (foot_wrenches,
    /// which needs the feet).
    pub fn uses_wrenches(&self) -> bool {
        self.core.has_feet() && self.core.settings().contacts.wrenches
    }

    /// foot_wrench_max_age, in seconds.
    pub fn foot_wrench_max_age(&self) -> f64 {
        self.core.settings().contacts.max_age_ns as f64 * 1e-9
    }

    /// The support polygon of the latest JointState (in the frame of `com`, the floor's
    /// height as z), empty when it had none.
    pub fn support_polygon(&self) -> &[[f64; 3]] {
        &self.polygon
    }

    /// The topics this configuration publishes, as the node creates its publishers.
    pub fn topics(&self) -> Vec<Topic> {
        let p = &self.params;
        let feet = self.core.has_feet();
        let sensed = self.uses_wrenches();
        let standing = feet && self.core.settings().publish_standing_torques;
        Topic::ALL
            .into_iter()
            .filter(|t| match t {
                Topic::Pivot | Topic::Coordinates | Topic::Rates | Topic::CapturePoint => feet,
                Topic::Contacts | Topic::Zmp | Topic::SupportPolygon | Topic::BalanceMargins => feet,
                Topic::LeftCop | Topic::RightCop => sensed,
                Topic::StandingTorques => standing,
                Topic::Markers => p.publish_markers,
                Topic::Tf | Topic::TfStatic => p.publish_tf,
                Topic::RobotDescription => p.publish_robot_description,
                _ => true,
            })
            .collect()
    }

    /// What the node publishes once, at startup: the URDF and the fixed frames, these
    /// stamped `stamp`.
    pub fn latched(&mut self, stamp: Time, sink: &mut impl Sink) {
        if self.params.publish_robot_description {
            sink.put(Topic::RobotDescription, &StringMsg { data: self.core.robot_description() });
        }
        if self.params.publish_tf {
            sink.put(Topic::TfStatic, &self.core.static_transforms(stamp));
        }
    }

    /// Before this robot is replaced by one from a new URDF, as the node: one DELETEALL
    /// marker in its root frame (RViz keeps markers until told, and the new robot may
    /// have fewer lines).
    pub fn clear_markers(&self, sink: &mut impl Sink) {
        use crate::msgs::{marker, Marker, MarkerList, OutHeader, SharedSeq};
        if self.params.publish_markers {
            let header = OutHeader { stamp: Time::ZERO, frame_id: self.core.root_frame().clone() };
            let clear = Marker { header, action: marker::DELETEALL, ..Marker::default() };
            sink.put(Topic::Markers, &MarkerList { markers: SharedSeq::new(vec![clear]) });
        }
    }

    /// An Imu, as the node's `imu` input (only with use_imu).
    pub fn imu(&mut self, m: &Imu) -> Result<(), String> {
        self.core.imu(m).map_err(|e| e.message)
    }

    /// One foot's wrench (0 left, 1 right), as the node's `left_foot/wrench` and
    /// `right_foot/wrench` inputs (only with foot_wrenches): the latest for the
    /// JointStates that follow, refused with the node's reason.
    pub fn foot_wrench(&mut self, side: usize, m: &InWrenchStamped) -> Result<(), WrenchRefused> {
        self.core.foot_wrench(side, m)
    }

    /// One JointState: every message the node publishes for it, in the node's order, and
    /// the values a plot shows; the second value is true when the node would warn that
    /// rates cannot be differenced (no velocities and a stamp not after the previous one).
    pub fn joint_state(&mut self, js: &JointState, sink: &mut impl Sink) -> Result<(Sample, bool), Rejected> {
        let (markers, tf) = (self.params.publish_markers, self.params.publish_tf);
        let feet = self.core.has_feet();
        let (sensed, standing) = (self.uses_wrenches(), feet && self.core.settings().publish_standing_torques);
        // As Publishers::publish with every output heard.
        let o = self.core.process(js)?;
        sink.put(Topic::LinkPoses, &o.link_poses);
        sink.put(Topic::Com, &o.com);
        if o.has_com_velocity {
            sink.put(Topic::ComVelocity, &o.com_velocity);
        }
        if feet {
            sink.put(Topic::Pivot, &o.pivot);
            sink.put(Topic::Coordinates, &o.coordinates);
            if o.has_rates {
                sink.put(Topic::Rates, &o.rates);
            }
            if o.has_capture_point {
                sink.put(Topic::CapturePoint, &o.capture_point);
            }
        }
        if o.has_centroidal_momentum {
            sink.put(Topic::CentroidalMomentum, &o.centroidal_momentum);
        }
        if feet && o.has_contacts {
            sink.put(Topic::Contacts, &o.contacts);
        }
        for side in 0..2 {
            if sensed && o.has_foot_cop[side] {
                sink.put(Topic::COP[side], &o.foot_cop[side]);
            }
        }
        if feet && o.has_zmp {
            sink.put(Topic::Zmp, &o.zmp);
        }
        if feet && o.has_support_polygon {
            sink.put(Topic::SupportPolygon, &o.support_polygon);
            sink.put(Topic::BalanceMargins, &o.balance_margins);
        }
        if standing && o.has_standing_torques {
            sink.put(Topic::StandingTorques, &o.standing_torques);
        }
        if markers {
            sink.put(Topic::Markers, &o.markers);
        }
        if tf {
            sink.put(Topic::Tf, &o.tf);
        }
        self.polygon.clear();
        if feet && o.has_support_polygon {
            let points = o.support_polygon.polygon.points.as_slice();
            self.polygon.extend(points.iter().map(|p| [f64::from(p.x), f64::from(p.y), f64::from(p.z)]));
        }
        let sample = Sample {
            stamp: js.header.stamp,
            com: xyz(&o.com.point),
            pivot: feet.then(|| xyz(&o.pivot.point)),
            capture_point: (feet && o.has_capture_point).then(|| xyz(&o.capture_point.point)),
            zmp: (feet && o.has_zmp).then(|| xyz(&o.zmp.point)),
            margins: (feet && o.has_support_polygon)
                .then(|| [o.balance_margins.capture_point_margin, o.balance_margins.zmp_margin]),
            wrench_stale: o.wrench_stale,
            wrench_pulling: o.wrench_pulling,
        };
        Ok((sample, o.stamp_not_increasing))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::{InPointStamped, Time};

    /// Collects the CDR of every message, by topic.
    #[derive(Default)]
    struct Collect(Vec<(Topic, Vec<u8>)>);
    impl Sink for Collect {
        fn put<M: Serialize>(&mut self, topic: Topic, message: &M) {
            self.0.push((topic, cdr_encoding::to_vec::<M, byteorder::LittleEndian>(message).unwrap()));
        }
    }

    fn thesis_js(stamp: i32, q: [f64; 8], qd: Option<[f64; 8]>) -> JointState {
        let model = biped_model::Model::thesis();
        JointState {
            header: crate::msgs::Header { stamp: Time::new(stamp, 0), frame_id: String::new() },
            name: model.joint_names().to_vec(),
            position: q.to_vec(),
            velocity: qd.map(|v| v.to_vec()).unwrap_or_default(),
            effort: vec![],
        }
    }

    /// A node's `description_source topic` has no topic here: the robot must be given,
    /// never silently the thesis robot.
    #[test]
    fn description_source_topic_needs_the_robot_given() {
        let s = |v: &str| ParameterValue::String(v.into());
        let e = Offline::new(&[("description_source".into(), s("topic"))]).err().unwrap();
        assert!(e.contains("'description_source' is 'topic'") && e.contains("config_file"), "{e}");
        let bolt = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/gold/urdf/bolt.urdf")).unwrap();
        let given = [("description_source".into(), s("topic")), ("robot_description".into(), s(&bolt)), ("description_source".into(), s("auto"))];
        let (o, _) = Offline::new(&given).unwrap();
        assert!(o.describe().starts_with("robot 'bolt' from parameter robot_description"), "{}", o.describe());
    }

    #[test]
    fn publishes_what_the_node_publishes_in_its_order() {
        let (mut o, warnings) = Offline::new(&[]).unwrap();
        assert!(warnings.is_empty(), "{warnings:?}");
        let mut sink = Collect::default();
        let q = [0.3, -0.2, 0.5, -0.4, -0.1, 0.15, 0.7, 0.2];
        // no velocities in the first: no com_velocity, rates or capture point yet
        let (s, _) = o.joint_state(&thesis_js(1, q, None), &mut sink).unwrap();
        let topics: Vec<Topic> = sink.0.iter().map(|(t, _)| *t).collect();
        // contacts from the kinematics, and the polygon of the feet in contact; no ZMP
        // without the joint accelerations
        use Topic::*;
        assert_eq!(topics, [LinkPoses, Com, Pivot, Coordinates, Contacts, SupportPolygon, BalanceMargins, Markers, Tf]);
        assert!(s.capture_point.is_none() && s.zmp.is_none());
        assert!(s.margins.is_some_and(|m| m[0].is_nan() && m[1].is_nan()));
        assert!(!o.support_polygon().is_empty());
        // the CoM of the sample is the message's
        let (com, _): (InPointStamped, usize) =
            cdr_encoding::from_bytes::<InPointStamped, byteorder::LittleEndian>(&sink.0[1].1).unwrap();
        assert_eq!([com.point.x, com.point.y, com.point.z], s.com);
        sink.0.clear();
        let (s, _) = o.joint_state(&thesis_js(2, q, Some([0.1; 8])), &mut sink).unwrap();
        let topics: Vec<Topic> = sink.0.iter().map(|(t, _)| *t).collect();
        let moving = [
            LinkPoses, Com, ComVelocity, Pivot, Coordinates, Rates, CapturePoint, CentroidalMomentum, Contacts,
            SupportPolygon, BalanceMargins, Markers, Tf,
        ];
        assert_eq!(topics, moving);
        assert!(s.capture_point.is_some());
        // two samples with velocities give the accelerations: the model's ZMP, in its place
        sink.0.clear();
        let (s, _) = o.joint_state(&thesis_js(3, q, Some([0.2; 8])), &mut sink).unwrap();
        let topics: Vec<Topic> = sink.0.iter().map(|(t, _)| *t).collect();
        let mut with_zmp = moving.to_vec();
        with_zmp.insert(9, Zmp);
        assert_eq!(topics, with_zmp);
        assert!(s.zmp.is_some() && s.margins.is_some_and(|m| m.iter().all(|v| v.is_finite())));
        assert_eq!(s.wrench_stale, [None; 2]);
        // without sensors and standing torques: every topic but the CoPs and the torques
        assert_eq!(o.topics().len(), Topic::ALL.len() - 3);
        assert!(!o.uses_wrenches());
    }

    fn bolt(more: &[(&str, ParameterValue)]) -> Offline {
        let s = |v: &str| ParameterValue::String(v.into());
        let urdf = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/gold/urdf/bolt.urdf")).unwrap();
        let mut values = vec![
            ("robot_description".to_string(), s(&urdf)),
            ("left_foot_frame".to_string(), s("FL_FOOT")),
            ("right_foot_frame".to_string(), s("FR_FOOT")),
        ];
        values.extend(more.iter().map(|(n, v)| (n.to_string(), v.clone())));
        Offline::new(&values).unwrap().0
    }

    fn wrench(frame: &str, fz: f64, sec: i32) -> InWrenchStamped {
        let mut w = InWrenchStamped::default();
        w.header.stamp = Time::new(sec, 0);
        w.header.frame_id = frame.into();
        w.wrench.force.z = fz;
        w
    }

    /// The contacts message as the node's schema orders it.
    #[derive(serde::Deserialize)]
    struct ContactsIn {
        _header: crate::msgs::Header,
        left_in_contact: bool,
        right_in_contact: bool,
        left_normal_force: f64,
        right_normal_force: f64,
        source: String,
        zmp_source: String,
    }

    /// With foot_wrenches and publish_standing_torques, every output of the node, in its
    /// order; stale wrenches fall back to the kinematics (no CoP, no ZMP), as in the node;
    /// a bad wrench is refused with the node's reason.
    #[test]
    fn foot_wrenches_give_the_standing_outputs() {
        let yes = ParameterValue::Boolean(true);
        let mut o = bolt(&[("foot_wrenches", yes.clone()), ("publish_standing_torques", yes)]);
        assert!(o.uses_wrenches());
        assert_eq!(o.topics(), Topic::ALL);
        let names: Vec<String> = o.core.robot().dof_names().map(str::to_string).collect();
        let js = |sec| JointState {
            header: crate::msgs::Header { stamp: Time::new(sec, 0), frame_id: String::new() },
            name: names.clone(),
            position: (0..names.len()).map(|k| 0.15 * (1.7 * k as f64 + 0.4).sin()).collect(),
            velocity: vec![],
            effort: vec![],
        };
        o.foot_wrench(0, &wrench("FL_FOOT", 8.0, 10)).unwrap();
        o.foot_wrench(1, &wrench("FR_FOOT", 6.0, 10)).unwrap();
        let mut sink = Collect::default();
        let (s, _) = o.joint_state(&js(10), &mut sink).unwrap();
        use Topic::*;
        let topics: Vec<Topic> = sink.0.iter().map(|(t, _)| *t).collect();
        let measured =
            [LinkPoses, Com, Pivot, Coordinates, Contacts, LeftCop, RightCop, Zmp, SupportPolygon, BalanceMargins, StandingTorques, Markers, Tf];
        assert_eq!(topics, measured);
        let (c, _) = cdr_encoding::from_bytes::<ContactsIn, byteorder::LittleEndian>(&sink.0[4].1).unwrap();
        assert!(c.left_in_contact && c.right_in_contact && c.source == "force" && c.zmp_source == "force");
        // the soles of Bolt are level here only nearly: the normal force is the root-z of the force
        assert!((c.left_normal_force - 8.0).abs() < 0.5 && (c.right_normal_force - 6.0).abs() < 0.5);
        assert!(s.zmp.is_some() && s.wrench_stale == [None; 2] && s.wrench_pulling == [None; 2]);
        // a second later: older than foot_wrench_max_age (0.1 s)
        sink.0.clear();
        let (s, _) = o.joint_state(&js(11), &mut sink).unwrap();
        let topics: Vec<Topic> = sink.0.iter().map(|(t, _)| *t).collect();
        assert_eq!(topics, [LinkPoses, Com, ComVelocity, Pivot, Coordinates, Rates, CapturePoint, CentroidalMomentum, Contacts, SupportPolygon, BalanceMargins, StandingTorques, Markers, Tf]);
        assert_eq!(s.wrench_stale, [Some(1.0), Some(1.0)]);
        // the model's ZMP instead, once two samples with velocities give the accelerations
        // (the first had none)
        assert!(s.zmp.is_none());
        let (c, _) = cdr_encoding::from_bytes::<ContactsIn, byteorder::LittleEndian>(&sink.0[8].1).unwrap();
        assert_eq!(c.source, "kinematics");
        // refused with the node's reasons; the latest good one stays
        let e = o.foot_wrench(0, &wrench("FL_FOOT", f64::NAN, 12)).unwrap_err();
        assert_eq!(e.reason, crate::node::feet::WrenchReason::NonFinite);
        let e = o.foot_wrench(1, &wrench("nowhere", 5.0, 12)).unwrap_err();
        assert!(e.message.contains("'nowhere'"), "{}", e.message);
        // a foot pulled into the ground is flagged
        o.foot_wrench(0, &wrench("FL_FOOT", -20.0, 13)).unwrap();
        o.foot_wrench(1, &wrench("FR_FOOT", 6.0, 13)).unwrap();
        let (s, _) = o.joint_state(&js(13), &mut sink).unwrap();
        assert!(s.wrench_pulling[0].is_some_and(|f| f < -15.0) && s.wrench_pulling[1].is_none());
    }

    #[test]
    fn the_parameters_switch_outputs_off_as_in_the_node() {
        let values = vec![
            ("publish_tf".to_string(), ParameterValue::Boolean(false)),
            ("publish_markers".to_string(), ParameterValue::Boolean(false)),
        ];
        let (mut o, _) = Offline::new(&values).unwrap();
        assert!(!o.topics().contains(&Topic::Tf) && !o.topics().contains(&Topic::TfStatic));
        let mut sink = Collect::default();
        o.latched(Time::new(1, 0), &mut sink);
        assert_eq!(sink.0.iter().map(|(t, _)| *t).collect::<Vec<_>>(), [Topic::RobotDescription]);
        // a bad JointState is refused with the node's reason
        let mut js = thesis_js(1, [0.0; 8], None);
        js.position[2] = f64::NAN;
        let e = o.joint_state(&js, &mut sink).unwrap_err();
        assert_eq!(e.reason, crate::node::input::Reason::NonFinite);
        // and a bad parameter is the node's one line
        let bad = vec![("pivot".to_string(), ParameterValue::String("heel".into()))];
        let e = Offline::new(&bad).err().unwrap();
        assert!(e.contains("pivot"), "{e}");
    }
}
