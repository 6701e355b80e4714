//! The node's per-message work without DDS: the same parameters, the same engine and the
//! same rules for what is published, with the messages handed to a [`Sink`] instead of
//! publishers. `biped bag` runs recorded JointStates through it.

use super::engine::{Core, Heard};
use super::input::Rejected;
use super::settings::{self, NodeParams};
use crate::msgs::{Imu, JointState, StringMsg, Time};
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
    Markers,
    Tf,
    TfStatic,
    RobotDescription,
}

impl Topic {
    pub const ALL: [Topic; 12] = [
        Topic::LinkPoses,
        Topic::Com,
        Topic::ComVelocity,
        Topic::Pivot,
        Topic::Coordinates,
        Topic::Rates,
        Topic::CapturePoint,
        Topic::CentroidalMomentum,
        Topic::Markers,
        Topic::Tf,
        Topic::TfStatic,
        Topic::RobotDescription,
    ];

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
            Topic::Com | Topic::Pivot | Topic::CapturePoint => "geometry_msgs/msg/PointStamped",
            Topic::ComVelocity | Topic::Coordinates | Topic::Rates => "geometry_msgs/msg/Vector3Stamped",
            Topic::CentroidalMomentum => "biped_dynamics_interfaces/msg/CentroidalMomentum",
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
}

/// The node's engine for the parameters `values`, without DDS.
pub struct Offline {
    core: Core,
    params: NodeParams,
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
        Ok((Offline { core, params }, warnings))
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

    /// The topics this configuration publishes, as the node creates its publishers.
    pub fn topics(&self) -> Vec<Topic> {
        let p = &self.params;
        let feet = self.core.has_feet();
        Topic::ALL
            .into_iter()
            .filter(|t| match t {
                Topic::Pivot | Topic::Coordinates | Topic::Rates | Topic::CapturePoint => feet,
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

    /// An Imu, as the node's `imu` input (only with use_imu).
    pub fn imu(&mut self, m: &Imu) -> Result<(), String> {
        self.core.imu(m).map_err(|e| e.message)
    }

    /// One JointState: every message the node publishes for it, in the node's order, and
    /// the values a plot shows; the second value is true when the node would warn that
    /// rates cannot be differenced (no velocities and a stamp not after the previous one).
    pub fn joint_state(&mut self, js: &JointState, sink: &mut impl Sink) -> Result<(Sample, bool), Rejected> {
        let (markers, tf) = (self.params.publish_markers, self.params.publish_tf);
        let feet = self.core.has_feet();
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
        if markers {
            sink.put(Topic::Markers, &o.markers);
        }
        if tf {
            sink.put(Topic::Tf, &o.tf);
        }
        let sample = Sample {
            stamp: js.header.stamp,
            com: xyz(&o.com.point),
            pivot: feet.then(|| xyz(&o.pivot.point)),
            capture_point: (feet && o.has_capture_point).then(|| xyz(&o.capture_point.point)),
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
        assert_eq!(topics, [Topic::LinkPoses, Topic::Com, Topic::Pivot, Topic::Coordinates, Topic::Markers, Topic::Tf]);
        assert!(s.capture_point.is_none());
        // the CoM of the sample is the message's
        let (com, _): (InPointStamped, usize) =
            cdr_encoding::from_bytes::<InPointStamped, byteorder::LittleEndian>(&sink.0[1].1).unwrap();
        assert_eq!([com.point.x, com.point.y, com.point.z], s.com);
        sink.0.clear();
        let (s, _) = o.joint_state(&thesis_js(2, q, Some([0.1; 8])), &mut sink).unwrap();
        assert_eq!(sink.0.len(), 10);
        assert!(s.capture_point.is_some());
        assert_eq!(o.topics().len(), 12);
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
