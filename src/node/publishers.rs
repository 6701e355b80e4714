//! The node's topic and service names, as resolved once at startup, and its publishers.

use super::markers::NUM_MARKERS;
use super::any::{AnyOutputs, AnySettings};
use super::outputs::{Outputs, NUM_FIXED};
use super::settings::Settings;
use crate::endpoints::{latched, publisher, reliable_volatile, send_heard};
use crate::logging::Logger;
use crate::msgs::*;
use crate::names::Resolver;
use crate::throttle::Throttle;
use biped_model::NUM_LINKS;
use ros2_client::{Node, Publisher};

/// Every name the node uses, after namespace expansion and remapping.
pub struct Names {
    pub joint_states: String,
    pub link_poses: String,
    pub com: String,
    pub com_velocity: String,
    pub pivot: String,
    pub coordinates: String,
    pub rates: String,
    pub capture_point: String,
    pub markers: String,
    pub robot_description: String,
    pub tf: String,
    pub tf_static: String,
    pub pendulum_forces: String,
    pub joint_torques: String,
    pub imu: String,
}

impl Names {
    pub fn resolve(r: &Resolver) -> Result<Names, String> {
        Ok(Names {
            joint_states: r.resolve("joint_states")?,
            link_poses: r.resolve("link_poses")?,
            com: r.resolve("com")?,
            com_velocity: r.resolve("com_velocity")?,
            pivot: r.resolve("pendulum/pivot")?,
            coordinates: r.resolve("pendulum/coordinates")?,
            rates: r.resolve("pendulum/rates")?,
            capture_point: r.resolve("capture_point")?,
            markers: r.resolve("markers")?,
            robot_description: r.resolve("robot_description")?,
            // absolute, as robot_state_publisher's
            tf: r.resolve("/tf")?,
            tf_static: r.resolve("/tf_static")?,
            pendulum_forces: r.resolve("~/pendulum_forces")?,
            joint_torques: r.resolve("~/joint_torques")?,
            imu: r.resolve("imu")?,
        })
    }
}

/// The per-JointState outputs, and the two published once.
pub struct Publishers {
    link_poses: Publisher<PoseArray<NUM_LINKS>>,
    com: Publisher<PointStamped>,
    com_velocity: Publisher<Vector3Stamped>,
    pivot: Publisher<PointStamped>,
    coordinates: Publisher<Vector3Stamped>,
    rates: Publisher<Vector3Stamped>,
    capture_point: Publisher<PointStamped>,
    markers: Option<Publisher<MarkerArray<NUM_MARKERS>>>,
    tf: Option<Publisher<TfList>>,
    /// One message holding every static transform, as tf2_ros's StaticTransformBroadcaster.
    pub tf_static: Option<Publisher<TfMessage<NUM_FIXED>>>,
    pub robot_description: Option<Publisher<StringMsg>>,
}

impl Publishers {
    pub fn create(node: &mut Node, n: &Names, s: &Settings) -> Result<Publishers, String> {
        let q = || reliable_volatile(10);
        Ok(Publishers {
            link_poses: publisher(node, &n.link_poses, "geometry_msgs", "PoseArray", q())?,
            com: publisher(node, &n.com, "geometry_msgs", "PointStamped", q())?,
            com_velocity: publisher(node, &n.com_velocity, "geometry_msgs", "Vector3Stamped", q())?,
            pivot: publisher(node, &n.pivot, "geometry_msgs", "PointStamped", q())?,
            coordinates: publisher(node, &n.coordinates, "geometry_msgs", "Vector3Stamped", q())?,
            rates: publisher(node, &n.rates, "geometry_msgs", "Vector3Stamped", q())?,
            capture_point: publisher(node, &n.capture_point, "geometry_msgs", "PointStamped", q())?,
            markers: optional(s.publish_markers, node, &n.markers, "visualization_msgs", "MarkerArray", q())?,
            // tf2_ros's TransformBroadcaster keeps 100.
            tf: optional(s.publish_tf, node, &n.tf, "tf2_msgs", "TFMessage", reliable_volatile(100))?,
            tf_static: optional(s.publish_tf, node, &n.tf_static, "tf2_msgs", "TFMessage", latched())?,
            robot_description: optional(s.publish_robot_description, node, &n.robot_description, "std_msgs", "String", latched())?,
        })
    }

    /// One JointState's outputs, each only if known and heard.
    pub fn publish(&self, node: &Node, out: &Outputs, n: &Names, th: &mut Throttle<1>, log: &Logger) {
        send_heard(node, &self.link_poses, || out.link_poses.clone(), &n.link_poses, th, log);
        send_heard(node, &self.com, || out.com.clone(), &n.com, th, log);
        if out.has_com_velocity {
            send_heard(node, &self.com_velocity, || out.com_velocity.clone(), &n.com_velocity, th, log);
        }
        send_heard(node, &self.pivot, || out.pivot.clone(), &n.pivot, th, log);
        send_heard(node, &self.coordinates, || out.coordinates.clone(), &n.coordinates, th, log);
        if out.has_rates {
            send_heard(node, &self.rates, || out.rates.clone(), &n.rates, th, log);
        }
        if out.has_capture_point {
            send_heard(node, &self.capture_point, || out.capture_point.clone(), &n.capture_point, th, log);
        }
        if let Some(p) = &self.markers {
            send_heard(node, p, || out.markers.clone(), &n.markers, th, log);
        }
        if let Some(p) = &self.tf {
            send_heard(node, p, || out.tf.clone(), &n.tf, th, log);
        }
    }
}

/// A publisher that a setting (or the robot) may switch off.
fn optional<M: serde::Serialize>(
    on: bool,
    node: &mut Node,
    topic: &str,
    package: &str,
    ty: &str,
    qos: ros2_client::QosProfile,
) -> Result<Option<Publisher<M>>, String> {
    if on {
        Ok(Some(publisher(node, topic, package, ty, qos)?))
    } else {
        Ok(None)
    }
}

/// The publishers of a URDF robot: sized by the robot; the pendulum's only with feet.
pub struct AnyPublishers {
    link_poses: Publisher<PoseList>,
    com: Publisher<PointStamped>,
    com_velocity: Publisher<Vector3Stamped>,
    pivot: Option<Publisher<PointStamped>>,
    coordinates: Option<Publisher<Vector3Stamped>>,
    rates: Option<Publisher<Vector3Stamped>>,
    capture_point: Option<Publisher<PointStamped>>,
    markers: Option<Publisher<MarkerList>>,
    tf: Option<Publisher<TfList>>,
    pub tf_static: Option<Publisher<TfList>>,
    pub robot_description: Option<Publisher<StringMsg>>,
}

impl AnyPublishers {
    pub fn create(node: &mut Node, n: &Names, s: &AnySettings) -> Result<AnyPublishers, String> {
        let q = || reliable_volatile(10);
        let feet = s.feet.is_some();
        Ok(AnyPublishers {
            link_poses: publisher(node, &n.link_poses, "geometry_msgs", "PoseArray", q())?,
            com: publisher(node, &n.com, "geometry_msgs", "PointStamped", q())?,
            com_velocity: publisher(node, &n.com_velocity, "geometry_msgs", "Vector3Stamped", q())?,
            pivot: optional(feet, node, &n.pivot, "geometry_msgs", "PointStamped", q())?,
            coordinates: optional(feet, node, &n.coordinates, "geometry_msgs", "Vector3Stamped", q())?,
            rates: optional(feet, node, &n.rates, "geometry_msgs", "Vector3Stamped", q())?,
            capture_point: optional(feet, node, &n.capture_point, "geometry_msgs", "PointStamped", q())?,
            markers: optional(s.publish_markers, node, &n.markers, "visualization_msgs", "MarkerArray", q())?,
            tf: optional(s.publish_tf, node, &n.tf, "tf2_msgs", "TFMessage", reliable_volatile(100))?,
            tf_static: optional(s.publish_tf, node, &n.tf_static, "tf2_msgs", "TFMessage", latched())?,
            robot_description: optional(s.publish_robot_description, node, &n.robot_description, "std_msgs", "String", latched())?,
        })
    }

    pub fn publish(&self, node: &Node, out: &AnyOutputs, n: &Names, th: &mut Throttle<1>, log: &Logger) {
        send_heard(node, &self.link_poses, || out.link_poses.clone(), &n.link_poses, th, log);
        send_heard(node, &self.com, || out.com.clone(), &n.com, th, log);
        if out.has_com_velocity {
            send_heard(node, &self.com_velocity, || out.com_velocity.clone(), &n.com_velocity, th, log);
        }
        if let Some(p) = &self.pivot {
            send_heard(node, p, || out.pivot.clone(), &n.pivot, th, log);
        }
        if let Some(p) = &self.coordinates {
            send_heard(node, p, || out.coordinates.clone(), &n.coordinates, th, log);
        }
        if let (Some(p), true) = (&self.rates, out.has_rates) {
            send_heard(node, p, || out.rates.clone(), &n.rates, th, log);
        }
        if let (Some(p), true) = (&self.capture_point, out.has_capture_point) {
            send_heard(node, p, || out.capture_point.clone(), &n.capture_point, th, log);
        }
        if let Some(p) = &self.markers {
            send_heard(node, p, || out.markers.clone(), &n.markers, th, log);
        }
        if let Some(p) = &self.tf {
            send_heard(node, p, || out.tf.clone(), &n.tf, th, log);
        }
    }
}
