//! The node's topic and service names, as resolved once at startup, and its publishers.
//!
//! The per-JointState outputs are written from RustDDS's event-loop thread, which has no
//! `Node`: whether anyone listens is cached in each [`Output`] and refreshed by the async
//! side on graph events (`refresh`), instead of nine lookups per message.

use super::engine::{Heard, Outputs};
use super::settings::RobotSettings;
use crate::endpoints::{latched, reliable_volatile, send, try_publisher, unless_denied};
use crate::logging::LogSink;
use crate::msgs::*;
use crate::names::Resolver;
use crate::security::Denied;
use crate::throttle::Throttle;
use ros2_client::{Node, Publisher};

/// The history of every per-JointState output. KEEP_LAST writers repair only what they still
/// hold (vendored RustDDS patch 7), so at 1 kHz this is 100 ms in which a subscriber that
/// lost datagrams (a full socket buffer) gets them back, as tf2_ros keeps 100 for /tf.
const OUTPUT_DEPTH: usize = 100;

/// Every name the node uses, after namespace expansion and remapping.
#[derive(Clone)]
pub struct Names {
    pub joint_states: String,
    pub link_poses: String,
    pub com: String,
    pub com_velocity: String,
    pub pivot: String,
    pub coordinates: String,
    pub rates: String,
    pub capture_point: String,
    pub centroidal_momentum: String,
    pub zmp: String,
    pub support_polygon: String,
    pub balance_margins: String,
    pub standing_torques: String,
    pub markers: String,
    pub robot_description: String,
    pub tf: String,
    pub tf_static: String,
    pub pendulum_forces: String,
    pub joint_torques: String,
    pub imu: String,
    /// [left, right] foot force/torque sensors (with foot_wrenches).
    pub foot_wrench: [String; 2],
    pub contacts: String,
    /// [left, right]
    pub foot_cop: [String; 2],
}

impl Names {
    pub fn resolve(r: &Resolver) -> Result<Names, String> {
        let n = Names {
            joint_states: r.resolve("joint_states")?,
            link_poses: r.resolve("link_poses")?,
            com: r.resolve("com")?,
            com_velocity: r.resolve("com_velocity")?,
            pivot: r.resolve("pendulum/pivot")?,
            coordinates: r.resolve("pendulum/coordinates")?,
            rates: r.resolve("pendulum/rates")?,
            capture_point: r.resolve("capture_point")?,
            centroidal_momentum: r.resolve("centroidal_momentum")?,
            zmp: r.resolve("zmp")?,
            support_polygon: r.resolve("support_polygon")?,
            balance_margins: r.resolve("balance_margins")?,
            standing_torques: r.resolve("standing_torques")?,
            markers: r.resolve("markers")?,
            robot_description: r.resolve("robot_description")?,
            // absolute, as robot_state_publisher's
            tf: r.resolve("/tf")?,
            tf_static: r.resolve("/tf_static")?,
            pendulum_forces: r.resolve("~/pendulum_forces")?,
            joint_torques: r.resolve("~/joint_torques")?,
            imu: r.resolve("imu")?,
            foot_wrench: [r.resolve("left_foot/wrench")?, r.resolve("right_foot/wrench")?],
            contacts: r.resolve("contacts")?,
            foot_cop: [r.resolve("left_foot/cop")?, r.resolve("right_foot/cop")?],
        };
        n.check_types()?;
        Ok(n)
    }

    /// No remapping may bring two of the node's endpoints of different types together.
    fn check_types(&self) -> Result<(), String> {
        use crate::names::{check_types, Endpoint};
        let (topic, service) = (Endpoint::topic, Endpoint::service);
        let (rosout, events, clock) = ("/rosout".to_string(), "/parameter_events".to_string(), "/clock".to_string());
        check_types(&[
            // every node's, under fixed names
            topic("/rosout", &rosout, "rcl_interfaces/msg/Log"),
            topic("/parameter_events", &events, "rcl_interfaces/msg/ParameterEvent"),
            topic("/clock", &clock, "rosgraph_msgs/msg/Clock"),
            topic("joint_states", &self.joint_states, "sensor_msgs/msg/JointState"),
            topic("imu", &self.imu, "sensor_msgs/msg/Imu"),
            topic("left_foot/wrench", &self.foot_wrench[0], "geometry_msgs/msg/WrenchStamped"),
            topic("right_foot/wrench", &self.foot_wrench[1], "geometry_msgs/msg/WrenchStamped"),
            topic("contacts", &self.contacts, "biped_dynamics_interfaces/msg/Contacts"),
            topic("left_foot/cop", &self.foot_cop[0], "geometry_msgs/msg/PointStamped"),
            topic("right_foot/cop", &self.foot_cop[1], "geometry_msgs/msg/PointStamped"),
            topic("link_poses", &self.link_poses, "geometry_msgs/msg/PoseArray"),
            topic("com", &self.com, "geometry_msgs/msg/PointStamped"),
            topic("com_velocity", &self.com_velocity, "geometry_msgs/msg/Vector3Stamped"),
            topic("pendulum/pivot", &self.pivot, "geometry_msgs/msg/PointStamped"),
            topic("pendulum/coordinates", &self.coordinates, "geometry_msgs/msg/Vector3Stamped"),
            topic("pendulum/rates", &self.rates, "geometry_msgs/msg/Vector3Stamped"),
            topic("capture_point", &self.capture_point, "geometry_msgs/msg/PointStamped"),
            topic("centroidal_momentum", &self.centroidal_momentum, "biped_dynamics_interfaces/msg/CentroidalMomentum"),
            topic("zmp", &self.zmp, "geometry_msgs/msg/PointStamped"),
            topic("support_polygon", &self.support_polygon, "geometry_msgs/msg/PolygonStamped"),
            topic("balance_margins", &self.balance_margins, "biped_dynamics_interfaces/msg/BalanceMargins"),
            topic("standing_torques", &self.standing_torques, "sensor_msgs/msg/JointState"),
            topic("markers", &self.markers, "visualization_msgs/msg/MarkerArray"),
            topic("robot_description", &self.robot_description, "std_msgs/msg/String"),
            topic("/tf", &self.tf, "tf2_msgs/msg/TFMessage"),
            topic("/tf_static", &self.tf_static, "tf2_msgs/msg/TFMessage"),
            service("~/pendulum_forces", &self.pendulum_forces, "biped_dynamics_interfaces/srv/PendulumForces"),
            service("~/joint_torques", &self.joint_torques, "biped_dynamics_interfaces/srv/JointTorques"),
        ])
    }
}

/// A per-JointState output, written only while a subscriber is matched: the outputs are
/// volatile, so a message nobody has matched is lost anyway, and serialising the nine
/// outputs of every JointState is most of the node's CPU (tests/bench/README.md).
/// Without a publisher (access control denied the topic) it is never heard.
pub struct Output<M: serde::Serialize> {
    publisher: Option<Publisher<M>>,
    heard: bool,
}

impl<M: serde::Serialize> Output<M> {
    fn new(publisher: Option<Publisher<M>>) -> Output<M> {
        Output { publisher, heard: false }
    }

    /// Re-reads the matched subscriber count (ros2-client's, kept by the node's spinner).
    pub fn refresh(&mut self, node: &Node) {
        self.heard = self.publisher.as_ref().is_some_and(|p| p.get_subscription_count(node) > 0);
    }

    pub fn send(&self, m: impl FnOnce() -> M, topic: &str, th: &mut Throttle<1>, log: &dyn LogSink) {
        if let (true, Some(p)) = (self.heard, &self.publisher) {
            send(p, m(), topic, th, log);
        }
    }
}

/// What creating the publishers needs besides the topic: the node, and where access
/// control's refusals are noted.
pub struct Make<'a> {
    pub node: &'a mut Node,
    pub denied: &'a mut Denied,
}

impl Make<'_> {
    /// A publisher, or None when access control denies it.
    fn publisher<M: serde::Serialize>(
        &mut self,
        topic: &str,
        package: &str,
        ty: &str,
        qos: ros2_client::QosProfile,
    ) -> Result<Option<Publisher<M>>, String> {
        unless_denied(try_publisher(self.node, topic, package, ty, qos), self.denied, || format!("publish {topic}"))
    }

    fn output<M: serde::Serialize>(
        &mut self,
        topic: &str,
        package: &str,
        ty: &str,
        qos: ros2_client::QosProfile,
    ) -> Result<Output<M>, String> {
        Ok(Output::new(self.publisher(topic, package, ty, qos)?))
    }

    /// An output that a setting (or the robot) may switch off.
    fn optional_output<M: serde::Serialize>(
        &mut self,
        on: bool,
        topic: &str,
        package: &str,
        ty: &str,
        qos: ros2_client::QosProfile,
    ) -> Result<Option<Output<M>>, String> {
        if on {
            Ok(Some(self.output(topic, package, ty, qos)?))
        } else {
            Ok(None)
        }
    }

    /// A publisher that a setting may switch off.
    fn optional<M: serde::Serialize>(
        &mut self,
        on: bool,
        topic: &str,
        package: &str,
        ty: &str,
        qos: ros2_client::QosProfile,
    ) -> Result<Option<Publisher<M>>, String> {
        if on {
            self.publisher(topic, package, ty, qos)
        } else {
            Ok(None)
        }
    }
}

/// The per-JointState outputs (the pendulum's only for a robot with feet), and the two
/// published once, taken out by the node: they are written from the async side, never
/// under the engine's lock.
pub struct Publishers {
    link_poses: Output<PoseList>,
    com: Output<PointStamped>,
    com_velocity: Output<Vector3Stamped>,
    pivot: Option<Output<PointStamped>>,
    coordinates: Option<Output<Vector3Stamped>>,
    rates: Option<Output<Vector3Stamped>>,
    capture_point: Option<Output<PointStamped>>,
    centroidal_momentum: Output<CentroidalMomentum>,
    /// With feet: measured with foot_wrenches, else the model's.
    zmp: Option<Output<PointStamped>>,
    support_polygon: Option<Output<PolygonStamped>>,
    balance_margins: Option<Output<BalanceMargins>>,
    /// With feet and `publish_standing_torques`.
    standing_torques: Option<Output<OutJointState>>,
    markers: Option<Output<MarkerList>>,
    tf: Option<Output<TfList>>,
    /// With feet.
    contacts: Option<Output<Contacts>>,
    /// With foot_wrenches: [left, right] CoP.
    foot_cop: [Option<Output<PointStamped>>; 2],
    /// One message holding every static transform, as tf2_ros's StaticTransformBroadcaster.
    pub tf_static: Option<Publisher<TfList>>,
    pub robot_description: Option<Publisher<StringMsg>>,
}

impl Publishers {
    pub fn create(mut m: Make, n: &Names, s: &RobotSettings) -> Result<Publishers, String> {
        let q = || reliable_volatile(OUTPUT_DEPTH);
        let feet = s.feet.is_some();
        let sensed = feet && s.contacts.wrenches;
        Ok(Publishers {
            contacts: m.optional_output(feet, &n.contacts, "biped_dynamics_interfaces", "Contacts", q())?,
            foot_cop: [
                m.optional_output(sensed, &n.foot_cop[0], "geometry_msgs", "PointStamped", q())?,
                m.optional_output(sensed, &n.foot_cop[1], "geometry_msgs", "PointStamped", q())?,
            ],
            link_poses: m.output(&n.link_poses, "geometry_msgs", "PoseArray", q())?,
            com: m.output(&n.com, "geometry_msgs", "PointStamped", q())?,
            com_velocity: m.output(&n.com_velocity, "geometry_msgs", "Vector3Stamped", q())?,
            pivot: m.optional_output(feet, &n.pivot, "geometry_msgs", "PointStamped", q())?,
            coordinates: m.optional_output(feet, &n.coordinates, "geometry_msgs", "Vector3Stamped", q())?,
            rates: m.optional_output(feet, &n.rates, "geometry_msgs", "Vector3Stamped", q())?,
            capture_point: m.optional_output(feet, &n.capture_point, "geometry_msgs", "PointStamped", q())?,
            centroidal_momentum: m.output(&n.centroidal_momentum, "biped_dynamics_interfaces", "CentroidalMomentum", q())?,
            zmp: m.optional_output(feet, &n.zmp, "geometry_msgs", "PointStamped", q())?,
            support_polygon: m.optional_output(feet, &n.support_polygon, "geometry_msgs", "PolygonStamped", q())?,
            balance_margins: m.optional_output(feet, &n.balance_margins, "biped_dynamics_interfaces", "BalanceMargins", q())?,
            standing_torques: m.optional_output(feet && s.publish_standing_torques, &n.standing_torques, "sensor_msgs", "JointState", q())?,
            markers: m.optional_output(s.publish_markers, &n.markers, "visualization_msgs", "MarkerArray", q())?,
            // tf2_ros's TransformBroadcaster keeps 100.
            tf: m.optional_output(s.publish_tf, &n.tf, "tf2_msgs", "TFMessage", reliable_volatile(100))?,
            tf_static: m.optional(s.publish_tf, &n.tf_static, "tf2_msgs", "TFMessage", latched())?,
            robot_description: m.optional(s.publish_robot_description, &n.robot_description, "std_msgs", "String", latched())?,
        })
    }

    /// Re-reads every output's subscriber count; says which of the costly ones are heard.
    pub fn refresh(&mut self, node: &Node) -> Heard {
        for o in [Some(&mut self.com), self.pivot.as_mut(), self.capture_point.as_mut()].into_iter().flatten() {
            o.refresh(node);
        }
        for o in [Some(&mut self.com_velocity), self.coordinates.as_mut(), self.rates.as_mut()].into_iter().flatten() {
            o.refresh(node);
        }
        self.link_poses.refresh(node);
        self.centroidal_momentum.refresh(node);
        self.contacts.iter_mut().for_each(|o| o.refresh(node));
        let [l, r] = &mut self.foot_cop;
        for o in [l.as_mut(), r.as_mut()].into_iter().flatten() {
            o.refresh(node);
        }
        self.zmp.iter_mut().for_each(|o| o.refresh(node));
        self.support_polygon.iter_mut().for_each(|o| o.refresh(node));
        self.balance_margins.iter_mut().for_each(|o| o.refresh(node));
        self.standing_torques.iter_mut().for_each(|o| o.refresh(node));
        self.markers.iter_mut().for_each(|o| o.refresh(node));
        self.tf.iter_mut().for_each(|o| o.refresh(node));
        Heard {
            link_poses: self.link_poses.heard,
            markers: self.markers.as_ref().is_some_and(|o| o.heard),
            tf: self.tf.as_ref().is_some_and(|o| o.heard),
            momentum: self.centroidal_momentum.heard,
            balance: self.zmp.as_ref().is_some_and(|o| o.heard)
                || self.support_polygon.as_ref().is_some_and(|o| o.heard)
                || self.balance_margins.as_ref().is_some_and(|o| o.heard)
                || self.markers.as_ref().is_some_and(|o| o.heard),
            standing_torques: self.standing_torques.as_ref().is_some_and(|o| o.heard),
        }
    }

    /// One DELETEALL marker: RViz keeps every marker until told, and a new robot may have
    /// fewer lines than the one drawn.
    pub fn clear_markers(&self, frame: &FrameId, n: &Names, th: &mut Throttle<1>, log: &dyn LogSink) {
        if let Some(p) = &self.markers {
            let clear = Marker {
                header: OutHeader { stamp: Time::ZERO, frame_id: frame.clone() },
                action: marker::DELETEALL,
                ..Marker::default()
            };
            p.send(|| MarkerList { markers: SharedSeq::new(vec![clear]) }, &n.markers, th, log);
        }
    }

    pub fn publish(&self, out: &Outputs, n: &Names, th: &mut Throttle<1>, log: &dyn LogSink) {
        self.link_poses.send(|| out.link_poses.clone(), &n.link_poses, th, log);
        self.com.send(|| out.com.clone(), &n.com, th, log);
        if out.has_com_velocity {
            self.com_velocity.send(|| out.com_velocity.clone(), &n.com_velocity, th, log);
        }
        if let Some(p) = &self.pivot {
            p.send(|| out.pivot.clone(), &n.pivot, th, log);
        }
        if let Some(p) = &self.coordinates {
            p.send(|| out.coordinates.clone(), &n.coordinates, th, log);
        }
        if let (Some(p), true) = (&self.rates, out.has_rates) {
            p.send(|| out.rates.clone(), &n.rates, th, log);
        }
        if let (Some(p), true) = (&self.capture_point, out.has_capture_point) {
            p.send(|| out.capture_point.clone(), &n.capture_point, th, log);
        }
        if out.has_centroidal_momentum {
            self.centroidal_momentum.send(|| out.centroidal_momentum.clone(), &n.centroidal_momentum, th, log);
        }
        if let (Some(p), true) = (&self.contacts, out.has_contacts) {
            p.send(|| out.contacts.clone(), &n.contacts, th, log);
        }
        for side in 0..2 {
            if let (Some(p), true) = (&self.foot_cop[side], out.has_foot_cop[side]) {
                p.send(|| out.foot_cop[side].clone(), &n.foot_cop[side], th, log);
            }
        }
        if let (Some(p), true) = (&self.zmp, out.has_zmp) {
            p.send(|| out.zmp.clone(), &n.zmp, th, log);
        }
        if out.has_support_polygon {
            if let Some(p) = &self.support_polygon {
                p.send(|| out.support_polygon.clone(), &n.support_polygon, th, log);
            }
            if let Some(p) = &self.balance_margins {
                p.send(|| out.balance_margins.clone(), &n.balance_margins, th, log);
            }
        }
        if let (Some(p), true) = (&self.standing_torques, out.has_standing_torques) {
            p.send(|| out.standing_torques.clone(), &n.standing_torques, th, log);
        }
        if let Some(p) = &self.markers {
            p.send(|| out.markers.clone(), &n.markers, th, log);
        }
        if let Some(p) = &self.tf {
            p.send(|| out.tf.clone(), &n.tf, th, log);
        }
    }
}
