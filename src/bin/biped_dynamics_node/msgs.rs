//! ROS 2 message and service types, laid out exactly as rosidl generates them (field
//! order and types are the CDR wire format). Incoming messages own their data; outgoing
//! ones use fixed-size arrays and shared frame names so that filling and publishing them
//! does not allocate.

use ros2_client::Message;
use serde::ser::{SerializeSeq, Serializer};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// builtin_interfaces/Time
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

impl Time {
    /// The system clock.
    pub fn now() -> Time {
        let d = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
        Time { sec: d.as_secs().min(i32::MAX as u64) as i32, nanosec: d.subsec_nanos() }
    }
    /// Nanoseconds since the epoch (exact, for differences).
    pub fn as_nanos(self) -> i64 {
        self.sec as i64 * 1_000_000_000 + self.nanosec as i64
    }
}

/// std_msgs/Header, as received.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

/// A frame name shared by every message that carries it: cloning it does not allocate.
/// Serialises as a CDR string.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FrameId(pub Arc<str>);

impl FrameId {
    pub fn new(s: &str) -> FrameId {
        FrameId(Arc::from(s))
    }
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl Default for FrameId {
    fn default() -> Self {
        FrameId::new("")
    }
}

impl Serialize for FrameId {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.0)
    }
}

/// std_msgs/Header, as published.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct OutHeader {
    pub stamp: Time,
    pub frame_id: FrameId,
}

/// A CDR sequence (`T[]`) of exactly N elements held inline: serialised with its length
/// prefix like a `Vec<T>`, but filled in place.
#[derive(Clone, Debug, PartialEq)]
pub struct InlineSeq<T, const N: usize>(pub [T; N]);

impl<T: Default + Copy, const N: usize> Default for InlineSeq<T, N> {
    fn default() -> Self {
        InlineSeq([T::default(); N])
    }
}

impl<T: Serialize, const N: usize> Serialize for InlineSeq<T, N> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut seq = s.serialize_seq(Some(N))?;
        for item in &self.0 {
            seq.serialize_element(item)?;
        }
        seq.end()
    }
}

/// geometry_msgs/Point
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// geometry_msgs/Vector3
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// geometry_msgs/Quaternion (x, y, z, w; the identity is w = 1)
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }
    }
}

impl Quaternion {
    pub fn from_xyzw(q: [f64; 4]) -> Quaternion {
        Quaternion { x: q[0], y: q[1], z: q[2], w: q[3] }
    }
}

/// geometry_msgs/Pose
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub position: Point,
    pub orientation: Quaternion,
}

/// geometry_msgs/Twist
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    pub linear: Vector3,
    pub angular: Vector3,
}

/// geometry_msgs/Accel
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Accel {
    pub linear: Vector3,
    pub angular: Vector3,
}

/// geometry_msgs/Wrench
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Wrench {
    pub force: Vector3,
    pub torque: Vector3,
}

/// geometry_msgs/Transform
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    pub translation: Vector3,
    pub rotation: Quaternion,
}

/// sensor_msgs/JointState
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    pub header: Header,
    pub name: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub effort: Vec<f64>,
}
impl Message for JointState {}

/// geometry_msgs/PoseArray with one pose per link.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PoseArray<const N: usize> {
    pub header: OutHeader,
    pub poses: InlineSeq<Pose, N>,
}

/// geometry_msgs/PointStamped
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PointStamped {
    pub header: OutHeader,
    pub point: Point,
}

/// geometry_msgs/Vector3Stamped
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Vector3Stamped {
    pub header: OutHeader,
    pub vector: Vector3,
}

/// geometry_msgs/TransformStamped
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct TransformStamped {
    pub header: OutHeader,
    pub child_frame_id: FrameId,
    pub transform: Transform,
}

/// tf2_msgs/TFMessage with a fixed number of transforms.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TfMessage<const N: usize> {
    pub transforms: InlineSeq<TransformStamped, N>,
}

impl<const N: usize> Default for TfMessage<N> {
    fn default() -> Self {
        TfMessage { transforms: InlineSeq(std::array::from_fn(|_| TransformStamped::default())) }
    }
}

/// biped_dynamics_interfaces/srv/PendulumForces request (msg/srv/PendulumForces.srv).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PendulumForcesRequest {
    pub use_current_state: bool,
    pub q: [f64; 5],
    pub q_dot: [f64; 5],
    pub q_ddot: [f64; 5],
    pub mass: f64,
    pub gravity: f64,
}
impl Message for PendulumForcesRequest {}

/// biped_dynamics_interfaces/srv/PendulumForces response.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PendulumForcesResponse {
    pub f_x: f64,
    pub f_y: f64,
    pub q_alpha: f64,
    pub q_phi: f64,
    pub f_l: f64,
    pub q_used: [f64; 5],
    pub q_dot_used: [f64; 5],
    pub success: bool,
    pub message: String,
}
impl Message for PendulumForcesResponse {}

/// biped_dynamics_interfaces/srv/JointTorques request (msg/srv/JointTorques.srv).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointTorquesRequest {
    pub use_current_state: bool,
    pub name: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub acceleration: Vec<f64>,
    pub floating_base: bool,
    pub base_pose: Pose,
    pub base_velocity: Twist,
    pub base_acceleration: Accel,
}
impl Message for JointTorquesRequest {}

/// biped_dynamics_interfaces/srv/JointTorques response.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointTorquesResponse {
    pub name: Vec<String>,
    pub effort: Vec<f64>,
    pub base_wrench: Wrench,
    pub success: bool,
    pub message: String,
}
impl Message for JointTorquesResponse {}

#[cfg(test)]
mod tests {
    use super::*;

    use rustdds::no_key::{DeserializerAdapter, SerializerAdapter};
    use rustdds::{CDRDeserializerAdapter, CDRSerializerAdapter, RepresentationIdentifier};

    /// Little-endian CDR body (no encapsulation header), as RustDDS writes it.
    fn cdr<T: Serialize>(v: &T) -> Vec<u8> {
        CDRSerializerAdapter::<T>::to_bytes(v).unwrap().to_vec()
    }

    #[test]
    fn inline_seq_serialises_like_a_vec() {
        let a = InlineSeq([Point { x: 1.0, y: 2.0, z: 3.0 }, Point { x: 4.0, y: 5.0, z: 6.0 }]);
        let v = vec![Point { x: 1.0, y: 2.0, z: 3.0 }, Point { x: 4.0, y: 5.0, z: 6.0 }];
        assert_eq!(cdr(&a), cdr(&v));
    }

    #[test]
    fn frame_id_serialises_like_a_string() {
        let h = OutHeader { stamp: Time { sec: 3, nanosec: 4 }, frame_id: FrameId::new("robot1/pelvis") };
        let g = Header { stamp: Time { sec: 3, nanosec: 4 }, frame_id: "robot1/pelvis".into() };
        assert_eq!(cdr(&h), cdr(&g));
    }

    #[test]
    fn pendulum_request_round_trip() {
        let r = PendulumForcesRequest {
            use_current_state: true,
            q: [1.0, 2.0, 3.0, 4.0, 5.0],
            q_dot: [0.1; 5],
            q_ddot: [0.2; 5],
            mass: 6.0,
            gravity: 9.8,
        };
        let bytes = cdr(&r);
        // bool (1) + pad to 8 (7) + 15 doubles + 2 doubles
        assert_eq!(bytes.len(), 8 + 17 * 8);
        let back: PendulumForcesRequest =
            CDRDeserializerAdapter::from_bytes(&bytes, RepresentationIdentifier::CDR_LE).unwrap();
        assert_eq!(back, r);
    }
}
