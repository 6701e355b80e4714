//! ROS 2 message and service types, laid out exactly as rosidl generates them (field
//! order and types are the CDR wire format). Incoming messages own their data; outgoing
//! ones use shared sequences, bounded arrays and shared frame names so that filling and
//! publishing them does not allocate.

pub use ros2_client::builtin_interfaces::{Duration, Time};
use ros2_client::Message;
use serde::ser::{SerializeSeq, Serializer};
use serde::de::{self, DeserializeSeed, Deserializer, SeqAccess, Visitor};
use serde::{Deserialize, Serialize};
use std::cell::RefCell;
use std::sync::Arc;

/// std_msgs/Header, as received.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

impl Default for Header {
    fn default() -> Self {
        Header { stamp: Time::ZERO, frame_id: String::new() }
    }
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
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OutHeader {
    pub stamp: Time,
    pub frame_id: FrameId,
}

impl Default for OutHeader {
    fn default() -> Self {
        OutHeader { stamp: Time::ZERO, frame_id: FrameId::default() }
    }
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

/// Deserialises a JointState into one kept from message to message: its name strings
/// and value vectors keep their capacity, so a stream of JointStates of the same joints
/// allocates nothing after the first (the node's per-message path). What the
/// reader yields is only [`Refilled`]; the message is in the buffer.
#[derive(Clone, Copy)]
pub struct JointStateInto<'a>(pub &'a RefCell<JointState>);

/// The value a [`JointStateInto`] take yields: the JointState itself is in its buffer.
pub struct Refilled;

impl<'de> DeserializeSeed<'de> for JointStateInto<'_> {
    type Value = Refilled;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Refilled, D::Error> {
        d.deserialize_struct("JointState", &["header", "name", "position", "velocity", "effort"], self)
    }
}

impl<'de> Visitor<'de> for JointStateInto<'_> {
    type Value = Refilled;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a sensor_msgs/JointState")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Refilled, A::Error> {
        let mut js = self.0.borrow_mut();
        let js = &mut *js;
        let missing = |i: usize| de::Error::invalid_length(i, &"the 5 fields of a JointState");
        seq.next_element_seed(HeaderInto(&mut js.header))?.ok_or_else(|| missing(0))?;
        seq.next_element_seed(StringsInto(&mut js.name))?.ok_or_else(|| missing(1))?;
        for (i, v) in [&mut js.position, &mut js.velocity, &mut js.effort].into_iter().enumerate() {
            seq.next_element_seed(FloatsInto(v))?.ok_or_else(|| missing(2 + i))?;
        }
        Ok(Refilled)
    }
}

/// As [`JointStateInto`], for sensor_msgs/Imu: only its frame_id could allocate.
#[derive(Clone, Copy)]
pub struct ImuInto<'a>(pub &'a RefCell<Imu>);

impl<'de> DeserializeSeed<'de> for ImuInto<'_> {
    type Value = Refilled;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Refilled, D::Error> {
        const FIELDS: &[&str] = &["header", "orientation", "orientation_covariance", "angular_velocity",
            "angular_velocity_covariance", "linear_acceleration", "linear_acceleration_covariance"];
        d.deserialize_struct("Imu", FIELDS, self)
    }
}

impl<'de> Visitor<'de> for ImuInto<'_> {
    type Value = Refilled;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a sensor_msgs/Imu")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Refilled, A::Error> {
        let mut m = self.0.borrow_mut();
        let m = &mut *m;
        let missing = |i: usize| de::Error::invalid_length(i, &"the 7 fields of an Imu");
        seq.next_element_seed(HeaderInto(&mut m.header))?.ok_or_else(|| missing(0))?;
        m.orientation = seq.next_element()?.ok_or_else(|| missing(1))?;
        m.orientation_covariance = seq.next_element()?.ok_or_else(|| missing(2))?;
        m.angular_velocity = seq.next_element()?.ok_or_else(|| missing(3))?;
        m.angular_velocity_covariance = seq.next_element()?.ok_or_else(|| missing(4))?;
        m.linear_acceleration = seq.next_element()?.ok_or_else(|| missing(5))?;
        m.linear_acceleration_covariance = seq.next_element()?.ok_or_else(|| missing(6))?;
        Ok(Refilled)
    }
}

/// geometry_msgs/WrenchStamped, as received (a foot's force/torque sensor).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct InWrenchStamped {
    pub header: Header,
    pub wrench: Wrench,
}
impl Message for InWrenchStamped {}

/// As [`JointStateInto`], for geometry_msgs/WrenchStamped: only its frame_id could
/// allocate, and a sensor repeats the same one.
#[derive(Clone, Copy)]
pub struct WrenchInto<'a>(pub &'a RefCell<InWrenchStamped>);

impl<'de> DeserializeSeed<'de> for WrenchInto<'_> {
    type Value = Refilled;
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Refilled, D::Error> {
        d.deserialize_struct("WrenchStamped", &["header", "wrench"], self)
    }
}

impl<'de> Visitor<'de> for WrenchInto<'_> {
    type Value = Refilled;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a geometry_msgs/WrenchStamped")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Refilled, A::Error> {
        let mut m = self.0.borrow_mut();
        let m = &mut *m;
        let missing = |i: usize| de::Error::invalid_length(i, &"the 2 fields of a WrenchStamped");
        seq.next_element_seed(HeaderInto(&mut m.header))?.ok_or_else(|| missing(0))?;
        m.wrench = seq.next_element()?.ok_or_else(|| missing(1))?;
        Ok(Refilled)
    }
}

struct HeaderInto<'a>(&'a mut Header);

impl<'de> DeserializeSeed<'de> for HeaderInto<'_> {
    type Value = ();
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_struct("Header", &["stamp", "frame_id"], self)
    }
}

impl<'de> Visitor<'de> for HeaderInto<'_> {
    type Value = ();
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a std_msgs/Header")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
        let missing = |i: usize| de::Error::invalid_length(i, &"the 2 fields of a Header");
        self.0.stamp = seq.next_element()?.ok_or_else(|| missing(0))?;
        seq.next_element_seed(CdrStringInto(&mut self.0.frame_id))?.ok_or_else(|| missing(1))
    }
}

/// A CDR string into an existing `String`, taken as the bytes it is on the wire (length,
/// content, NUL): a stream repeats its frame and joint names in every message, and bytes
/// equal to the ones already held need no copy and no UTF-8 check (they passed one when
/// first stored).
/// Only for CDR, where this reads exactly what `deserialize_str` reads: cdr-encoding's
/// `deserialize_str` drops the last byte as the NUL (warning if it is not one) and
/// refuses content that is not UTF-8, and so does this.
struct CdrStringInto<'a>(&'a mut String);

impl<'de> DeserializeSeed<'de> for CdrStringInto<'_> {
    type Value = ();
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_bytes(self)
    }
}

impl<'de> Visitor<'de> for CdrStringInto<'_> {
    type Value = ();
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a string")
    }
    fn visit_bytes<E: de::Error>(self, b: &[u8]) -> Result<(), E> {
        let content = b.split_last().map_or(b, |(_nul, content)| content);
        if content != self.0.as_bytes() {
            let s = std::str::from_utf8(content).map_err(|e| E::custom(format_args!("a string is not UTF-8: {e}")))?;
            self.0.clear();
            self.0.push_str(s);
        }
        Ok(())
    }
}

/// A sequence of strings into an existing `Vec<String>`, reusing its strings.
struct StringsInto<'a>(&'a mut Vec<String>);

impl<'de> DeserializeSeed<'de> for StringsInto<'_> {
    type Value = ();
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for StringsInto<'_> {
    type Value = ();
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a sequence of strings")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
        let v = self.0;
        let mut n = 0;
        loop {
            if n == v.len() {
                v.push(String::new()); // empty: no allocation yet
            }
            if seq.next_element_seed(CdrStringInto(&mut v[n]))?.is_none() {
                break;
            }
            n += 1;
        }
        v.truncate(n);
        Ok(())
    }
}

/// A sequence of doubles into an existing `Vec<f64>`.
struct FloatsInto<'a>(&'a mut Vec<f64>);

impl<'de> DeserializeSeed<'de> for FloatsInto<'_> {
    type Value = ();
    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for FloatsInto<'_> {
    type Value = ();
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a sequence of doubles")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
        self.0.clear();
        while let Some(x) = seq.next_element()? {
            self.0.push(x);
        }
        Ok(())
    }
}

/// sensor_msgs/Imu, as received (the covariances are fixed arrays of 9: no length on the
/// wire).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Imu {
    pub header: Header,
    pub orientation: Quaternion,
    pub orientation_covariance: [f64; 9],
    pub angular_velocity: Vector3,
    pub angular_velocity_covariance: [f64; 9],
    pub linear_acceleration: Vector3,
    pub linear_acceleration_covariance: [f64; 9],
}
impl Message for Imu {}

/// An engine transform as a message transform (TF's parent → child).
pub fn tf_transform(t: &biped_model::Transform) -> Transform {
    Transform { translation: vector(&t.translation), rotation: Quaternion::from_xyzw(t.quaternion_xyzw()) }
}

/// An engine transform as a message pose.
pub fn pose_of(t: &biped_model::Transform) -> Pose {
    Pose { position: point(&t.translation), orientation: Quaternion::from_xyzw(t.quaternion_xyzw()) }
}

/// A nalgebra vector as a message point.
pub fn point(v: &nalgebra::Vector3<f64>) -> Point {
    Point { x: v.x, y: v.y, z: v.z }
}

/// A nalgebra vector as a message vector.
pub fn vector(v: &nalgebra::Vector3<f64>) -> Vector3 {
    Vector3 { x: v.x, y: v.y, z: v.z }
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

/// biped_dynamics_interfaces/msg/CentroidalMomentum (msg/msg/CentroidalMomentum.msg).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct CentroidalMomentum {
    pub header: OutHeader,
    pub linear: Vector3,
    pub angular: Vector3,
}

/// biped_dynamics_interfaces/msg/Contacts (msg/msg/Contacts.msg). The two strings are
/// shared constants: filling the message does not allocate.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Contacts {
    pub header: OutHeader,
    pub left_in_contact: bool,
    pub right_in_contact: bool,
    pub left_normal_force: f64,
    pub right_normal_force: f64,
    pub source: FrameId,
    pub zmp_source: FrameId,
}

/// biped_dynamics_interfaces/msg/BalanceMargins (msg/msg/BalanceMargins.msg).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct BalanceMargins {
    pub header: OutHeader,
    pub capture_point_margin: f64,
    pub zmp_margin: f64,
}

/// geometry_msgs/Point32
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Point32 {
    pub x: f32,
    pub y: f32,
    pub z: f32,
}

/// Most vertices of a published support polygon (the model's hull capacity).
pub const POLYGON_POINTS: usize = biped_model::support_polygon::SUPPORT_CAPACITY;

/// geometry_msgs/Polygon, filled in place.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Polygon {
    pub points: BoundedSeq<Point32, POLYGON_POINTS>,
}

/// geometry_msgs/PolygonStamped
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PolygonStamped {
    pub header: OutHeader,
    pub polygon: Polygon,
}

/// sensor_msgs/JointState, as published: the names set once, the values refilled in place.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct OutJointState {
    pub header: OutHeader,
    pub name: SharedSeq<String>,
    pub position: SharedSeq<f64>,
    pub velocity: SharedSeq<f64>,
    pub effort: SharedSeq<f64>,
}

/// geometry_msgs/TransformStamped
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct TransformStamped {
    pub header: OutHeader,
    pub child_frame_id: FrameId,
    pub transform: Transform,
}

/// A CDR sequence of a length known only at startup (any robot's links and joints).
/// Publishing takes a clone, which only bumps a count; once the publisher has dropped it,
/// `fill` refills the same buffer, so steady-state publishing does not allocate.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SharedSeq<T>(pub Arc<Vec<T>>);

impl<T: Clone> SharedSeq<T> {
    pub fn new(items: Vec<T>) -> SharedSeq<T> {
        SharedSeq(Arc::new(items))
    }
    pub fn as_slice(&self) -> &[T] {
        &self.0
    }
    /// The items to refill; copies them only if a published clone is still alive.
    pub fn fill(&mut self) -> &mut [T] {
        Arc::make_mut(&mut self.0).as_mut_slice()
    }
}

impl<T: Serialize> Serialize for SharedSeq<T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut seq = s.serialize_seq(Some(self.0.len()))?;
        for item in self.0.iter() {
            seq.serialize_element(item)?;
        }
        seq.end()
    }
}

/// geometry_msgs/PoseArray of any length.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PoseList {
    pub header: OutHeader,
    pub poses: SharedSeq<Pose>,
}

/// tf2_msgs/TFMessage of any length.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct TfList {
    pub transforms: SharedSeq<TransformStamped>,
}

/// visualization_msgs/MarkerArray of any length.
#[derive(Clone, Debug, Default, Serialize)]
pub struct MarkerList {
    pub markers: SharedSeq<Marker>,
}

/// std_msgs/String (the URDF on `robot_description`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StringMsg {
    pub data: String,
}
impl Message for StringMsg {}

/// geometry_msgs/PointStamped, as received.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct InPointStamped {
    pub header: Header,
    pub point: Point,
}
impl Message for InPointStamped {}

/// geometry_msgs/Vector3Stamped, as received.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct InVector3Stamped {
    pub header: Header,
    pub vector: Vector3,
}
impl Message for InVector3Stamped {}

/// rosgraph_msgs/Clock: the simulated time on /clock.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClockMsg {
    pub clock: Time,
}
impl Message for ClockMsg {}

/// A CDR sequence (`T[]`) of at most N elements held inline: serialised with its length
/// prefix like a `Vec<T>` of its first `len` elements, filled in place.
#[derive(Clone, Debug, PartialEq)]
pub struct BoundedSeq<T, const N: usize> {
    pub items: [T; N],
    pub len: usize,
}

impl<T: Default + Copy, const N: usize> Default for BoundedSeq<T, N> {
    fn default() -> Self {
        BoundedSeq { items: [T::default(); N], len: 0 }
    }
}

impl<T, const N: usize> BoundedSeq<T, N> {
    pub fn as_slice(&self) -> &[T] {
        &self.items[..self.len.min(N)]
    }
}

impl<T: Serialize, const N: usize> Serialize for BoundedSeq<T, N> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let items = self.as_slice();
        let mut seq = s.serialize_seq(Some(items.len()))?;
        for item in items {
            seq.serialize_element(item)?;
        }
        seq.end()
    }
}

/// std_msgs/ColorRGBA
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ColorRgba {
    pub r: f32,
    pub g: f32,
    pub b: f32,
    pub a: f32,
}

impl ColorRgba {
    pub fn from_rgba(c: [f64; 4]) -> ColorRgba {
        ColorRgba { r: c[0] as f32, g: c[1] as f32, b: c[2] as f32, a: c[3] as f32 }
    }
}

/// visualization_msgs/UVCoordinate
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct UvCoordinate {
    pub u: f32,
    pub v: f32,
}

/// sensor_msgs/CompressedImage (unused by our markers: always empty).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct CompressedImage {
    pub header: OutHeader,
    pub format: FrameId,
    pub data: InlineSeq<u8, 0>,
}

/// visualization_msgs/MeshFile (unused by our markers: always empty).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct MeshFile {
    pub filename: FrameId,
    pub data: InlineSeq<u8, 0>,
}

/// Most points a marker of ours carries (a link's polyline, the leg line, the support
/// polygon's closed outline).
pub const MARKER_POINTS: usize = POLYGON_POINTS + 1;

/// visualization_msgs/Marker (Jazzy field list), with at most MARKER_POINTS points and
/// no per-point colours, texture, UVs or mesh.
#[derive(Clone, Debug, Serialize)]
pub struct Marker {
    pub header: OutHeader,
    pub ns: FrameId,
    pub id: i32,
    #[serde(rename = "type")]
    pub kind: i32,
    pub action: i32,
    pub pose: Pose,
    pub scale: Vector3,
    pub color: ColorRgba,
    pub lifetime: Duration,
    pub frame_locked: bool,
    pub points: BoundedSeq<Point, MARKER_POINTS>,
    pub colors: InlineSeq<ColorRgba, 0>,
    pub texture_resource: FrameId,
    pub texture: CompressedImage,
    pub uv_coordinates: InlineSeq<UvCoordinate, 0>,
    pub text: FrameId,
    pub mesh_resource: FrameId,
    pub mesh_file: MeshFile,
    pub mesh_use_embedded_materials: bool,
}

// By hand: builtin_interfaces' Duration has no Default.
impl Default for Marker {
    fn default() -> Self {
        Marker {
            header: OutHeader::default(),
            ns: FrameId::default(),
            id: 0,
            kind: 0,
            action: 0,
            pose: Pose::default(),
            scale: Vector3::default(),
            color: ColorRgba::default(),
            lifetime: Duration::zero(),
            frame_locked: false,
            points: BoundedSeq::default(),
            colors: InlineSeq::default(),
            texture_resource: FrameId::default(),
            texture: CompressedImage::default(),
            uv_coordinates: InlineSeq::default(),
            text: FrameId::default(),
            mesh_resource: FrameId::default(),
            mesh_file: MeshFile::default(),
            mesh_use_embedded_materials: false,
        }
    }
}

/// visualization_msgs/Marker type and action constants.
pub mod marker {
    pub const ARROW: i32 = 0;
    pub const CUBE: i32 = 1;
    pub const SPHERE: i32 = 2;
    pub const CYLINDER: i32 = 3;
    pub const LINE_STRIP: i32 = 4;
    pub const LINE_LIST: i32 = 5;
    pub const ADD: i32 = 0;
    pub const DELETE: i32 = 2;
    pub const DELETEALL: i32 = 3;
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
    /// "NAME" (flat) or "NAME:point"; empty = no contacts.
    pub contacts: Vec<String>,
    /// 0 = no friction limit.
    pub mu: f64,
    /// Both 0 = no sole limit.
    pub sole_length: f64,
    pub sole_width: f64,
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
    /// One per requested contact, in its frame about its origin.
    pub contact_wrenches: Vec<Wrench>,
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
        let h = OutHeader { stamp: Time::new(3, 4), frame_id: FrameId::new("robot1/pelvis") };
        let g = Header { stamp: Time::new(3, 4), frame_id: "robot1/pelvis".into() };
        assert_eq!(cdr(&h), cdr(&g));
    }

    #[test]
    fn bounded_seq_serialises_its_first_len_elements() {
        let mut b = BoundedSeq::<Point, 3>::default();
        assert_eq!(cdr(&b), cdr(&Vec::<Point>::new()));
        b.items[0] = Point { x: 1.0, y: 2.0, z: 3.0 };
        b.items[1] = Point { x: 4.0, y: 5.0, z: 6.0 };
        b.items[2] = Point { x: 7.0, y: 8.0, z: 9.0 };
        b.len = 2;
        assert_eq!(cdr(&b), cdr(&b.items[..2].to_vec()));
    }

    /// visualization_msgs/Marker spelled with owned, growable types, field by field from
    /// Jazzy's Marker.msg.
    #[derive(Serialize)]
    struct GrowableMarker {
        header: Header,
        ns: String,
        id: i32,
        kind: i32,
        action: i32,
        pose: Pose,
        scale: Vector3,
        color: ColorRgba,
        lifetime: Duration,
        frame_locked: bool,
        points: Vec<Point>,
        colors: Vec<ColorRgba>,
        texture_resource: String,
        texture: (Header, String, Vec<u8>),
        uv_coordinates: Vec<UvCoordinate>,
        text: String,
        mesh_resource: String,
        mesh_file: (String, Vec<u8>),
        mesh_use_embedded_materials: bool,
    }

    #[test]
    fn marker_layout() {
        let mut m = Marker {
            header: OutHeader { stamp: Time::new(1, 2), frame_id: FrameId::new("pelvis") },
            ns: FrameId::new("links"),
            id: 3,
            kind: marker::LINE_STRIP,
            action: marker::ADD,
            scale: Vector3 { x: 0.1, y: 0.0, z: 0.0 },
            color: ColorRgba { r: 0.2, g: 0.45, b: 0.85, a: 1.0 },
            lifetime: Duration::from_nanos(5),
            frame_locked: true,
            mesh_use_embedded_materials: true,
            ..Default::default()
        };
        m.points.items[..2].copy_from_slice(&[Point { x: 1.0, y: 2.0, z: 3.0 }, Point { x: -1.0, y: 0.5, z: 0.0 }]);
        m.points.len = 2;
        let g = GrowableMarker {
            header: Header { stamp: Time::new(1, 2), frame_id: "pelvis".into() },
            ns: "links".into(),
            id: 3,
            kind: 4,
            action: 0,
            pose: Pose::default(),
            scale: Vector3 { x: 0.1, y: 0.0, z: 0.0 },
            color: ColorRgba { r: 0.2, g: 0.45, b: 0.85, a: 1.0 },
            lifetime: Duration::from_nanos(5),
            frame_locked: true,
            points: m.points.as_slice().to_vec(),
            colors: vec![],
            texture_resource: String::new(),
            texture: (Header::default(), String::new(), vec![]),
            uv_coordinates: vec![],
            text: String::new(),
            mesh_resource: String::new(),
            mesh_file: (String::new(), vec![]),
            mesh_use_embedded_materials: true,
        };
        assert_eq!(cdr(&m), cdr(&g));
        let array = MarkerList { markers: SharedSeq::new(vec![Marker::default(), m.clone()]) };
        assert_eq!(cdr(&array), cdr(&vec![Marker::default(), m]));
    }

    fn refill(buf: &RefCell<JointState>, bytes: &[u8]) -> Result<(), rustdds::serialization::Error> {
        rustdds::serialization::deserialize_from_cdr_with_decoder_and_rep_id(
            bytes,
            RepresentationIdentifier::CDR_LE,
            JointStateInto(buf),
        )
        .map(|_| ())
    }

    fn js(names: &[&str], sec: i32, frame: &str, velocities: bool, effort: bool) -> JointState {
        let p: Vec<f64> = (0..names.len()).map(|i| 0.1 * i as f64 + f64::from(sec)).collect();
        JointState {
            header: Header { stamp: Time::new(sec, 7), frame_id: frame.into() },
            name: names.iter().map(|n| n.to_string()).collect(),
            velocity: if velocities { p.iter().map(|v| -v).collect() } else { vec![] },
            effort: if effort { p.iter().map(|v| 2.0 * v).collect() } else { vec![] },
            position: p,
        }
    }

    /// The reused buffer ends up equal to what serde's own (allocating) derive reads, for
    /// a sequence of messages that grow, shrink and change; and a stream of the same
    /// joints costs no allocation after the first.
    #[test]
    fn joint_state_into_reads_what_the_derive_reads_and_reuses_its_buffer() {
        let eight = ["left_hip_roll", "left_hip_pitch", "left_knee", "left_ankle", "right_hip_roll",
            "right_hip_pitch", "right_knee", "right_ankle"];
        let cases = [
            js(&eight, 1, "base", true, false),
            js(&eight[..3], 2, "", false, true),
            js(&["a_much_longer_joint_name_than_before", "é"], 3, "ünïcode", true, true),
            js(&[], 4, "x", false, false),
            js(&eight, 5, "base", true, true),
        ];
        let buf = RefCell::new(JointState::default());
        for c in &cases {
            let bytes = cdr(c);
            refill(&buf, &bytes).unwrap();
            let derived: JointState =
                CDRDeserializerAdapter::from_bytes(&bytes, RepresentationIdentifier::CDR_LE).unwrap();
            assert_eq!(*buf.borrow(), derived);
            assert_eq!(*buf.borrow(), *c);
        }
        // Names of the same length that differ, and a name that is not UTF-8 (the derive
        // refuses it too); the next good message after it is read whole.
        let mut changed = cases[4].clone();
        changed.name[2] = "left_kned".into();
        let bytes = cdr(&changed);
        refill(&buf, &bytes).unwrap();
        assert_eq!(*buf.borrow(), changed);
        let mut bad = bytes.clone();
        let at = bad.windows(9).position(|w| w == b"left_kned").unwrap();
        bad[at + 8] = 0xff;
        assert!(CDRDeserializerAdapter::<JointState>::from_bytes(&bad, RepresentationIdentifier::CDR_LE).is_err());
        assert!(refill(&buf, &bad).is_err());
        refill(&buf, &cdr(&cases[4])).unwrap();
        assert_eq!(*buf.borrow(), cases[4]);
        // A truncated message is an error (no partial result used); the next one is whole.
        let good = cdr(&cases[0]);
        for cut in [3, 12, 40, good.len() - 4] {
            assert!(refill(&buf, &good[..cut]).is_err(), "cut at {cut}");
        }
        refill(&buf, &good).unwrap();
        assert_eq!(*buf.borrow(), cases[0]);

        let stream: Vec<Vec<u8>> = (10..60).map(|s| cdr(&js(&eight, s, "base", true, true))).collect();
        refill(&buf, &stream[0]).unwrap();
        let n = crate::node::engine::tests::counting::allocations(|| {
            for b in &stream {
                refill(&buf, b).unwrap();
            }
        });
        assert_eq!(n, 0, "allocations taking 50 JointStates of the same joints");
        assert_eq!(*buf.borrow(), js(&eight, 59, "base", true, true));
    }

    #[test]
    fn imu_into_reads_what_the_derive_reads_without_allocating() {
        let imu = |k: f64, frame: &str| Imu {
            header: Header { stamp: Time::new(k as i32, 3), frame_id: frame.into() },
            orientation: Quaternion { x: 0.1 * k, y: -0.2, z: 0.3, w: 0.9 },
            orientation_covariance: std::array::from_fn(|i| i as f64 * k),
            angular_velocity: Vector3 { x: k, y: 2.0, z: -3.0 },
            angular_velocity_covariance: std::array::from_fn(|i| -(i as f64)),
            linear_acceleration: Vector3 { x: 0.0, y: 0.5 * k, z: 9.81 },
            linear_acceleration_covariance: [-1.0; 9],
        };
        let buf = RefCell::new(Imu::default());
        let read = |bytes: &[u8]| {
            rustdds::serialization::deserialize_from_cdr_with_decoder_and_rep_id(
                bytes,
                RepresentationIdentifier::CDR_LE,
                ImuInto(&buf),
            )
            .map(|_| ())
        };
        for (k, frame) in [(1.0, "imu_link"), (2.0, ""), (3.0, "a_longer_frame_name")] {
            let bytes = cdr(&imu(k, frame));
            read(&bytes).unwrap();
            let derived: Imu = CDRDeserializerAdapter::from_bytes(&bytes, RepresentationIdentifier::CDR_LE).unwrap();
            assert_eq!(*buf.borrow(), derived);
        }
        let good = cdr(&imu(4.0, "imu_link"));
        assert!(read(&good[..good.len() - 8]).is_err());
        let stream: Vec<Vec<u8>> = (5..30).map(|k| cdr(&imu(k as f64, "imu_link"))).collect();
        read(&stream[0]).unwrap();
        let n = crate::node::engine::tests::counting::allocations(|| stream.iter().for_each(|b| read(b).unwrap()));
        assert_eq!(n, 0);
        assert_eq!(*buf.borrow(), imu(29.0, "imu_link"));
    }

    #[test]
    fn wrench_into_reads_what_the_derive_reads_without_allocating() {
        let w = |k: f64, frame: &str| InWrenchStamped {
            header: Header { stamp: Time::new(k as i32, 7), frame_id: frame.into() },
            wrench: Wrench { force: Vector3 { x: k, y: -2.0, z: 300.0 }, torque: Vector3 { x: 0.5, y: -k, z: 0.1 } },
        };
        let buf = RefCell::new(InWrenchStamped::default());
        let read = |bytes: &[u8]| {
            rustdds::serialization::deserialize_from_cdr_with_decoder_and_rep_id(
                bytes,
                RepresentationIdentifier::CDR_LE,
                WrenchInto(&buf),
            )
            .map(|_| ())
        };
        for (k, frame) in [(1.0, "FL_FOOT"), (2.0, ""), (3.0, "a_longer_sensor_frame")] {
            let bytes = cdr(&w(k, frame));
            read(&bytes).unwrap();
            let derived: InWrenchStamped = CDRDeserializerAdapter::from_bytes(&bytes, RepresentationIdentifier::CDR_LE).unwrap();
            assert_eq!(*buf.borrow(), derived);
        }
        let good = cdr(&w(4.0, "FL_FOOT"));
        assert!(read(&good[..good.len() - 8]).is_err());
        let stream: Vec<Vec<u8>> = (5..30).map(|k| cdr(&w(k as f64, "FL_FOOT"))).collect();
        read(&stream[0]).unwrap();
        let n = crate::node::engine::tests::counting::allocations(|| stream.iter().for_each(|b| read(b).unwrap()));
        assert_eq!(n, 0);
        assert_eq!(*buf.borrow(), w(29.0, "FL_FOOT"));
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
