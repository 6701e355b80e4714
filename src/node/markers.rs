//! The RViz markers: the robot's links as lines in their URDF colours, the CoM, the
//! pendulum and the capture point (for the thesis robot, the thesis's figure 17).
//! Everything but the points is set once.
//!
//! Each link of `link_poses` is one LINE_STRIP (ns `links`, id = its index there) along
//! the long axis of its visual when that is a box or a cylinder (the thesis robot's links
//! are), in the colour of its `<material>`; a link without one is drawn as the line from
//! its parent link's origin to its own (ns `joints`), as robot_state_publisher's frames
//! would be. Then the CoM (ns `com`), the pivot and the leg (ns `pendulum`, ids 0 and 1)
//! and the capture point (ns `capture_point`), hidden without feet; then the ZMP (ns `zmp`)
//! and the support polygon's closed outline on the floor (ns `support_polygon`), hidden
//! while unknown. With the feet's force/torque sensors, then each foot's CoP (ns `cop`,
//! ids 0 left, 1 right) and the ground's force on it as an arrow from the CoP (ns
//! `force`, same ids), hidden while the foot has no measured CoP. New markers of one
//! sample go after these, each in its own slot.

use crate::msgs::*;
use biped_model::{Data, LinkIndex, Robot, Transform};
use nalgebra::Vector3 as V3;

/// Marker colours besides the links'.
pub const COM_COLOUR: [f64; 4] = [1.0, 0.0, 0.0, 1.0];
pub const PIVOT_COLOUR: [f64; 4] = [1.0, 0.85, 0.1, 1.0];
pub const LEG_COLOUR: [f64; 4] = [0.9, 0.9, 0.9, 0.9];
pub const CAPTURE_COLOUR: [f64; 4] = [0.85, 0.2, 0.85, 1.0];
pub const ZMP_COLOUR: [f64; 4] = [0.1, 0.8, 0.3, 1.0];
pub const SUPPORT_COLOUR: [f64; 4] = [0.1, 0.6, 0.9, 1.0];
pub const COP_COLOUR: [f64; 4] = [1.0, 0.5, 0.0, 1.0];
pub const FORCE_COLOUR: [f64; 4] = [1.0, 0.5, 0.0, 0.8];
/// A link whose visual has no material.
pub const LINK_COLOUR: [f64; 4] = [0.2, 0.4, 0.9, 1.0];

/// How one link is drawn.
#[derive(Clone, Debug, PartialEq)]
enum Line {
    /// The two ends of its visual's long axis, in the link frame.
    Visual { link: LinkIndex, ends: [V3<f64>; 2] },
    /// From its parent link's origin to its own.
    Joint { parent: LinkIndex, child: LinkIndex },
}

/// What the markers draw, and their size.
#[derive(Clone, Debug, Default)]
pub struct Drawing {
    lines: Vec<(Line, [f64; 4], i32)>,
    /// The longest line at rest: the scale of every marker.
    size: f64,
    /// A force arrow's length per newton (m/N): the robot's weight m g is `size` long.
    per_newton: f64,
}

/// The marker slots after the links' lines.
const COM: usize = 0;
const PIVOT: usize = 1;
const LEG: usize = 2;
const CAPTURE: usize = 3;
const ZMP: usize = 4;
const SUPPORT: usize = 5;
/// How many markers follow the links' lines.
pub const EXTRA_MARKERS: usize = 6;
/// With the feet's sensors, after those: the left and right CoP, then their force arrows.
const COP: usize = EXTRA_MARKERS;
const FORCE: usize = EXTRA_MARKERS + 2;
/// How many markers the feet's sensors add.
pub const FOOT_MARKERS: usize = 4;

impl Drawing {
    /// The lines of the `published` links, from the URDF's visuals and materials; `rest`
    /// holds the link poses at the zero configuration.
    pub fn new(urdf: &str, robot: &Robot, published: &[LinkIndex], rest: &Data) -> Result<Drawing, String> {
        let doc = urdf_rs::read_from_string(urdf).map_err(|e| format!("the URDF's visuals: {e}"))?;
        let named: std::collections::HashMap<&str, [f64; 4]> =
            doc.materials.iter().filter_map(|m| Some((m.name.as_str(), m.color.as_ref()?.rgba.0))).collect();
        let mut lines = Vec::new();
        let mut size: f64 = 0.0;
        let mut joint_ids = 0;
        for (k, &l) in published.iter().enumerate() {
            let name = &robot.links[l].name;
            let visual = doc.links.iter().find(|u| u.name == *name).and_then(|u| u.visual.first());
            let colour = visual
                .and_then(|v| v.material.as_ref())
                .and_then(|m| m.color.as_ref().map(|c| c.rgba.0).or_else(|| named.get(m.name.as_str()).copied()))
                .unwrap_or(LINK_COLOUR);
            let line = match visual.and_then(long_axis) {
                Some(ends) => {
                    size = size.max((ends[0] - ends[1]).norm());
                    (Line::Visual { link: l, ends }, colour, k as i32)
                }
                None => {
                    let Some(parent) = robot.links[l].parent_link.as_deref().and_then(|p| robot.link_index(p)) else {
                        continue;
                    };
                    size = size.max((rest.link_pose[l].translation - rest.link_pose[parent].translation).norm());
                    joint_ids += 1;
                    (Line::Joint { parent, child: l }, colour, joint_ids - 1)
                }
            };
            lines.push(line);
        }
        if !(size > 0.0) {
            // Nothing to measure (a single link): from the mass, 1 kg a 0.7 m robot.
            size = 0.7 * robot.total_mass.max(1e-3).cbrt();
        }
        let weight = robot.total_mass * robot.gravity;
        // A robot without weight has no scale for forces: 1 mm per N.
        let per_newton = if weight > 0.0 && weight.is_finite() { size / weight } else { 1e-3 };
        Ok(Drawing { lines, size, per_newton })
    }

    /// Every marker, with all that does not change from one sample to the next; `sensed`:
    /// the feet's CoPs and force arrows too.
    pub fn markers(&self, header: &OutHeader, feet: bool, sensed: bool) -> Vec<Marker> {
        let size = self.size;
        let n = self.lines.len();
        let mut m = vec![Marker::default(); n + EXTRA_MARKERS + if sensed { FOOT_MARKERS } else { 0 }];
        for mk in m.iter_mut() {
            mk.header = header.clone();
            mk.action = marker::ADD;
        }
        let (links, joints) = (FrameId::new("links"), FrameId::new("joints"));
        for (mk, (line, colour, id)) in m.iter_mut().zip(&self.lines) {
            mk.ns = if matches!(line, Line::Visual { .. }) { links.clone() } else { joints.clone() };
            mk.id = *id;
            mk.kind = marker::LINE_STRIP;
            mk.scale = Vector3 { x: 0.04 * size, y: 0.0, z: 0.0 };
            mk.color = ColorRgba::from_rgba(*colour);
        }
        let com = &mut m[n + COM];
        com.ns = FrameId::new("com");
        com.kind = marker::SPHERE;
        com.scale = Vector3 { x: 0.15 * size, y: 0.15 * size, z: 0.15 * size };
        com.color = ColorRgba::from_rgba(COM_COLOUR);
        let pendulum = FrameId::new("pendulum");
        let pivot = &mut m[n + PIVOT];
        pivot.ns = pendulum.clone();
        pivot.kind = marker::CUBE;
        pivot.scale = Vector3 { x: 0.08 * size, y: 0.08 * size, z: 0.08 * size };
        pivot.color = ColorRgba::from_rgba(PIVOT_COLOUR);
        let leg = &mut m[n + LEG];
        leg.ns = pendulum;
        leg.id = 1;
        leg.kind = marker::LINE_STRIP;
        leg.scale = Vector3 { x: 0.015 * size, y: 0.0, z: 0.0 };
        leg.color = ColorRgba::from_rgba(LEG_COLOUR);
        let capture = &mut m[n + CAPTURE];
        capture.ns = FrameId::new("capture_point");
        capture.kind = marker::CYLINDER;
        capture.action = marker::DELETE;
        capture.scale = Vector3 { x: 0.15 * size, y: 0.15 * size, z: 0.01 * size };
        capture.color = ColorRgba::from_rgba(CAPTURE_COLOUR);
        let zmp = &mut m[n + ZMP];
        zmp.ns = FrameId::new("zmp");
        zmp.kind = marker::CYLINDER;
        zmp.action = marker::DELETE;
        zmp.scale = Vector3 { x: 0.1 * size, y: 0.1 * size, z: 0.01 * size };
        zmp.color = ColorRgba::from_rgba(ZMP_COLOUR);
        let support = &mut m[n + SUPPORT];
        support.ns = FrameId::new("support_polygon");
        support.kind = marker::LINE_STRIP;
        support.action = marker::DELETE;
        support.scale = Vector3 { x: 0.01 * size, y: 0.0, z: 0.0 };
        support.color = ColorRgba::from_rgba(SUPPORT_COLOUR);
        if !feet {
            for k in [PIVOT, LEG] {
                m[n + k].action = marker::DELETE;
            }
        }
        if sensed {
            let (cop, force) = (FrameId::new("cop"), FrameId::new("force"));
            for side in 0..2 {
                let style = |mk: &mut Marker, ns: &FrameId, kind: i32, scale: [f64; 3], colour: [f64; 4]| {
                    mk.ns = ns.clone();
                    mk.id = side as i32;
                    mk.kind = kind;
                    mk.action = marker::DELETE;
                    mk.scale = Vector3 { x: scale[0] * size, y: scale[1] * size, z: scale[2] * size };
                    mk.color = ColorRgba::from_rgba(colour);
                };
                style(&mut m[n + COP + side], &cop, marker::SPHERE, [0.06; 3], COP_COLOUR);
                // With two points, an arrow's scale is its shaft's and head's diameters and
                // the head's length.
                style(&mut m[n + FORCE + side], &force, marker::ARROW, [0.015, 0.04, 0.06], FORCE_COLOUR);
            }
        }
        m
    }

    /// The points of one sample, in the root frame: `feet` = the pivot and the capture
    /// point (hidden when unknown), for a robot with feet.
    pub fn update(&self, m: &mut [Marker], stamp: Time, data: &Data, com: &V3<f64>, feet: Option<(V3<f64>, Option<V3<f64>>)>) {
        for mk in m.iter_mut() {
            mk.header.stamp = stamp;
        }
        for (mk, (line, _, _)) in m.iter_mut().zip(&self.lines) {
            match line {
                Line::Visual { link, ends } => {
                    let pose = &data.link_pose[*link];
                    set_line(mk, &pose.act(&ends[0]), &pose.act(&ends[1]));
                }
                Line::Joint { parent, child } => {
                    set_line(mk, &data.link_pose[*parent].translation, &data.link_pose[*child].translation)
                }
            }
        }
        let n = self.lines.len();
        m[n + COM].pose.position = point(com);
        if let Some((pivot, capture)) = feet {
            m[n + PIVOT].pose.position = point(&pivot);
            set_line(&mut m[n + LEG], &pivot, com);
            let c = &mut m[n + CAPTURE];
            match capture {
                Some(x) => {
                    c.action = marker::ADD;
                    c.pose.position = point(&x);
                }
                None => c.action = marker::DELETE,
            }
        }
    }
}

impl Drawing {
    /// The ZMP and the support polygon's vertices (root frame) of one sample, hidden when
    /// unknown; the outline is closed (a point foot's is one point).
    pub fn update_support(&self, m: &mut [Marker], zmp: Option<V3<f64>>, polygon: impl Iterator<Item = V3<f64>>) {
        let n = self.lines.len();
        let z = &mut m[n + ZMP];
        match zmp {
            Some(p) => {
                z.action = marker::ADD;
                z.pose.position = point(&p);
            }
            None => z.action = marker::DELETE,
        }
        let s = &mut m[n + SUPPORT];
        let mut k = 0;
        for (slot, p) in s.points.items.iter_mut().zip(polygon) {
            *slot = point(&p);
            k += 1;
        }
        if k > 1 && k < MARKER_POINTS {
            s.points.items[k] = s.points.items[0];
            k += 1;
        }
        s.points.len = k;
        s.action = if k > 0 { marker::ADD } else { marker::DELETE };
    }
}

impl Drawing {
    /// Per foot, its measured CoP and the ground's force on it (root frame), hidden when
    /// it has none: the arrow goes from the CoP along the force, the robot's weight as
    /// long as its longest link.
    /// Only for markers made with `sensed`.
    pub fn update_feet(&self, m: &mut [Marker], feet: [Option<(V3<f64>, V3<f64>)>; 2]) {
        let n = self.lines.len();
        for (side, foot) in feet.iter().enumerate() {
            let [c, f] = [COP, FORCE].map(|k| n + k + side);
            match foot {
                Some((cop, force)) => {
                    m[c].action = marker::ADD;
                    m[c].pose.position = point(cop);
                    m[f].action = marker::ADD;
                    set_line(&mut m[f], cop, &(cop + force * self.per_newton));
                }
                None => {
                    m[c].action = marker::DELETE;
                    m[f].action = marker::DELETE;
                }
            }
        }
    }
}

/// The ends of a box's longest edge or a cylinder's axis, in the link frame: first the end
/// nearer the link's origin (where its joint is), on a tie the one along +axis.
fn long_axis(v: &urdf_rs::Visual) -> Option<[V3<f64>; 2]> {
    let (axis, length) = match &v.geometry {
        urdf_rs::Geometry::Box { size } => {
            let s = size.0;
            let k = (0..3).fold(0, |k, i| if s[i] > s[k] { i } else { k });
            (V3::ith(k, 1.0), s[k])
        }
        urdf_rs::Geometry::Cylinder { length, .. } | urdf_rs::Geometry::Capsule { length, .. } => (V3::z(), *length),
        _ => return None,
    };
    if !(length > 0.0 && length.is_finite()) {
        return None;
    }
    let origin = Transform::from_xyz_rpy(v.origin.xyz.0, v.origin.rpy.0);
    let half = origin.rotation * axis * (0.5 * length);
    let (a, b) = (origin.translation + half, origin.translation - half);
    Some(if b.norm() < a.norm() - 1e-12 * length { [b, a] } else { [a, b] })
}

fn set_line(m: &mut Marker, a: &V3<f64>, b: &V3<f64>) {
    m.points.items[0] = point(a);
    m.points.items[1] = point(b);
    m.points.len = 2;
}
