//! The RViz markers: the links as line strips, the CoM, the pendulum and the capture point
//! (the thesis's figure 17). Everything but the points is set once.

use crate::msgs::*;
use biped_model::urdf::SEGMENT_COLOURS;
use biped_model::{Kinematics, Model, NUM_LINKS};
use nalgebra::Vector3 as V3;

/// The markers on `markers`, in message order: one LINE_STRIP per link (ns `links`,
/// id = link index), the CoM (ns `com`), the pendulum's pivot and leg (ns `pendulum`, ids 0
/// and 1) and the capture point (ns `capture_point`).
pub const NUM_MARKERS: usize = NUM_LINKS + 4;
pub const MARKER_COM: usize = NUM_LINKS;
pub const MARKER_PIVOT: usize = NUM_LINKS + 1;
pub const MARKER_LEG: usize = NUM_LINKS + 2;
pub const MARKER_CAPTURE: usize = NUM_LINKS + 3;

/// Marker colours besides the links' (`urdf::SEGMENT_COLOURS`).
pub const COM_COLOUR: [f64; 4] = [1.0, 0.0, 0.0, 1.0];
pub const PIVOT_COLOUR: [f64; 4] = [1.0, 0.85, 0.1, 1.0];
pub const LEG_COLOUR: [f64; 4] = [0.9, 0.9, 0.9, 0.9];
pub const CAPTURE_COLOUR: [f64; 4] = [0.85, 0.2, 0.85, 1.0];

/// A marker's points (at most MARKER_POINTS).
fn set_points(m: &mut Marker, pts: &[V3<f64>]) {
    let n = pts.len().min(MARKER_POINTS);
    for (slot, p) in m.points.items.iter_mut().zip(&pts[..n]) {
        *slot = point(p);
    }
    m.points.len = n;
}

/// Everything in the markers that does not change from one JointState to the next.
pub fn init_markers(markers: &mut MarkerArray<NUM_MARKERS>, header: &OutHeader, model: &Model) {
    let g = &model.description.geometry;
    let size = g.thigh_length.max(g.shank_length);
    let ns_links = FrameId::new("links");
    let ns_pendulum = FrameId::new("pendulum");
    let m = &mut markers.markers.0;
    for (k, mk) in m.iter_mut().enumerate() {
        mk.header = header.clone();
        mk.action = marker::ADD;
        mk.pose = Pose::default();
        if k < NUM_LINKS {
            let segment = if k == 0 { 0 } else { 1 + (k - 1) % 3 };
            mk.ns = ns_links.clone();
            mk.id = k as i32;
            mk.kind = marker::LINE_STRIP;
            mk.scale = Vector3 { x: 0.04 * size, y: 0.0, z: 0.0 };
            mk.color = ColorRgba::from_rgba(SEGMENT_COLOURS[segment].1);
        }
    }
    let com = &mut m[MARKER_COM];
    com.ns = FrameId::new("com");
    com.kind = marker::SPHERE;
    com.scale = Vector3 { x: 0.15 * size, y: 0.15 * size, z: 0.15 * size };
    com.color = ColorRgba::from_rgba(COM_COLOUR);
    let pivot = &mut m[MARKER_PIVOT];
    pivot.ns = ns_pendulum.clone();
    pivot.kind = marker::CUBE;
    pivot.scale = Vector3 { x: 0.08 * size, y: 0.08 * size, z: 0.08 * size };
    pivot.color = ColorRgba::from_rgba(PIVOT_COLOUR);
    let leg = &mut m[MARKER_LEG];
    leg.ns = ns_pendulum;
    leg.id = 1;
    leg.kind = marker::LINE_STRIP;
    leg.scale = Vector3 { x: 0.015 * size, y: 0.0, z: 0.0 };
    leg.color = ColorRgba::from_rgba(LEG_COLOUR);
    let capture = &mut m[MARKER_CAPTURE];
    capture.ns = FrameId::new("capture_point");
    capture.kind = marker::CYLINDER;
    capture.action = marker::DELETE;
    capture.scale = Vector3 { x: 0.15 * size, y: 0.15 * size, z: 0.01 * size };
    capture.color = ColorRgba::from_rgba(CAPTURE_COLOUR);
}


/// The points and positions of one sample; the capture point is hidden when unknown.
pub fn update_markers(
    markers: &mut MarkerArray<NUM_MARKERS>,
    stamp: Time,
    kin: &Kinematics,
    com: &V3<f64>,
    pivot: &V3<f64>,
    capture: Option<V3<f64>>,
) {
    let m = &mut markers.markers.0;
    for mk in m.iter_mut() {
        mk.header.stamp = stamp;
    }
    let p = &kin.points;
    set_points(&mut m[0], &[p[0][0], p[1][0]]);
    for side in 0..2 {
        for seg in 0..3 {
            set_points(&mut m[1 + 3 * side + seg], &[p[side][seg], p[side][seg + 1]]);
        }
    }
    m[MARKER_COM].pose.position = point(com);
    m[MARKER_PIVOT].pose.position = point(pivot);
    set_points(&mut m[MARKER_LEG], &[*pivot, *com]);
    let c = &mut m[MARKER_CAPTURE];
    match capture {
        Some(x) => {
            c.action = marker::ADD;
            c.pose.position = point(&x);
        }
        None => c.action = marker::DELETE,
    }
}
