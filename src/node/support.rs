//! How the robot stands on its feet, per JointState: the support polygon (the convex hull
//! of the soles of the feet in contact), the balance margins of the capture point and the
//! ZMP, the model ZMP itself (from the centroidal momentum rate), and the standing torques
//! (the static contact inverse dynamics). Everything in the frame `com` is published in;
//! buffers are sized at start-up.

use super::engine::Core;
use super::settings::{Feet, NodeParams};
use crate::msgs::*;
use biped_model::contact_inverse_dynamics::{contact_inverse_dynamics, Contact};
use biped_model::data::Force;
use biped_model::footprint::Footprint;
use biped_model::inverse_dynamics::BaseState;
use biped_model::so3::quaternion_xyzw;
use biped_model::support_polygon::{convex_hull, signed_distance, SupportPolygon};
use biped_model::zero_moment_point::zero_moment_point;
use biped_model::{Robot, Transform};
use nalgebra::Vector3 as V3;

/// A foot's sole in its link's frame: a rectangle (its four corners), or a point foot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SoleShape {
    Point(V3<f64>),
    Rectangle([V3<f64>; 4]),
}

impl Default for SoleShape {
    fn default() -> Self {
        SoleShape::Point(V3::zeros())
    }
}

impl SoleShape {
    fn corners(&self) -> &[V3<f64>] {
        match self {
            SoleShape::Point(p) => std::slice::from_ref(p),
            SoleShape::Rectangle(c) => c,
        }
    }

    /// For the start-up line.
    pub fn describe(&self) -> String {
        match self {
            SoleShape::Point(p) => format!("a point at {:?}", p.as_slice()),
            SoleShape::Rectangle(c) => {
                let (l, w) = ((c[0] - c[1]).norm(), (c[1] - c[2]).norm());
                format!("{l} x {w} m centred at {:?}", ((c[0] + c[2]) * 0.5).as_slice())
            }
        }
    }
}

fn rectangle(origin: &Transform, half_x: f64, half_y: f64, z: f64) -> [V3<f64>; 4] {
    [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)].map(|(sx, sy)| origin.act(&V3::new(sx * half_x, sy * half_y, z)))
}

/// Each foot's sole: from `sole_length`/`sole_width` (centred on `sole_offset`, else on
/// the contact point, in the foot frame's x–y plane), else the bottom face (−z) of the
/// foot link's first collision box in the URDF, else the contact point.
pub fn soles(p: &NodeParams, urdf: &str, robot: &Robot, feet: &Feet) -> Result<[SoleShape; 2], String> {
    if p.sole_length > 0.0 {
        return Ok([0, 1].map(|s| {
            let centre = if p.sole_offset.len() == 3 { V3::new(p.sole_offset[0], p.sole_offset[1], p.sole_offset[2]) } else { feet.contacts[s] };
            let at = Transform { rotation: nalgebra::Matrix3::identity(), translation: centre };
            SoleShape::Rectangle(rectangle(&at, 0.5 * p.sole_length, 0.5 * p.sole_width, 0.0))
        }));
    }
    if !p.sole_offset.is_empty() {
        return Err("parameter 'sole_offset': give sole_length and sole_width too (the sole is a rectangle around it)".into());
    }
    // The URDF has been read once already: a failure here is no new news, only no boxes.
    let doc = urdf_rs::read_from_string(urdf).ok();
    Ok([0, 1].map(|s| {
        let name = &robot.links[feet.links[s]].name;
        let boxed = doc.as_ref().and_then(|d| d.links.iter().find(|l| l.name == *name)).and_then(|l| {
            l.collision.iter().find_map(|c| match &c.geometry {
                urdf_rs::Geometry::Box { size } if size.0.iter().all(|x| x.is_finite() && *x > 0.0) => {
                    Some((Transform::from_xyz_rpy(c.origin.xyz.0, c.origin.rpy.0), size.0))
                }
                _ => None,
            })
        });
        match boxed {
            Some((origin, size)) => SoleShape::Rectangle(rectangle(&origin, 0.5 * size[0], 0.5 * size[1], -0.5 * size[2])),
            None => SoleShape::Point(feet.contacts[s]),
        }
    }))
}

/// The per-message state of this module, sized at start-up.
#[derive(Clone, Debug, Default)]
pub struct Balance {
    pub(super) polygon: SupportPolygon,
    /// The soles' corners on the floor (published frame, x–y).
    points: [[f64; 2]; biped_model::support_polygon::SUPPORT_CAPACITY],
    /// The feet as flat contacts at their links' frames (as `contacts: [LINK]` in
    /// JointTorques).
    contacts: [Option<Contact>; 2],
    /// For each published effort, its degree of freedom.
    dofs: Vec<usize>,
}

impl Balance {
    pub fn new(robot: &Robot, feet: Option<&Feet>) -> Balance {
        let frame = |l: usize| robot.frame_id(&robot.links[l].name).map(Contact::flat);
        let contacts = feet.map_or([None, None], |f| f.links.map(frame));
        Balance { contacts, dofs: (0..robot.nv()).collect(), ..Default::default() }
    }
}

/// The outputs [`Core::support`] fills: what engine.rs's Outputs holds for this module.
pub fn standing_torques_message(robot: &Robot) -> OutJointState {
    OutJointState {
        header: OutHeader::default(),
        name: SharedSeq::new(robot.dof_names().map(str::to_string).collect()),
        position: SharedSeq::new(Vec::new()),
        velocity: SharedSeq::new(Vec::new()),
        effort: SharedSeq::new(vec![0.0; robot.nv()]),
    }
}

/// What the engine knows of one accepted sample, as published.
pub(super) struct Standing<'a> {
    pub stamp: Time,
    pub ground: Option<&'a Footprint>,
    /// The contact points of both feet, root frame.
    pub contacts_root: [V3<f64>; 2],
    pub com: V3<f64>,
    pub capture_point: Option<V3<f64>>,
    /// ṗ and ḣ_G, published frame; None while q̈ is unknown.
    pub rate: Option<Force>,
}

fn f32_point(v: &V3<f64>) -> Point32 {
    Point32 { x: v.x as f32, y: v.y as f32, z: v.z as f32 }
}

impl Core {
    /// The feet in contact (0 left, 1 right): the pendulum's stance foot. The contacts
    /// state (force or kinematics) replaces this.
    pub(super) fn feet_in_contact(&self) -> [bool; 2] {
        let side = self.latest.as_ref().map_or(0, |l| l.side);
        [side == 0, side == 1]
    }

    /// The model ZMP, the support polygon and the margins of an accepted sample, into the
    /// outputs; for the markers, the ZMP and the polygon's vertices in the root frame.
    pub(super) fn support(&mut self, s: &Standing) -> Option<V3<f64>> {
        let robot = &self.settings.robot;
        let in_contact = self.feet_in_contact();
        let to_published = |p: &V3<f64>| s.ground.map_or(*p, |f| f.point(p));
        let contacts = s.contacts_root.map(|p| to_published(&p));
        // The floor: horizontal through the lower foot's contact point (up is z in both
        // published frames: the root's without the IMU, the footprint's with it).
        let floor = V3::new(0.0, 0.0, contacts[0].z.min(contacts[1].z));
        let zmp = s.rate.and_then(|r| zero_moment_point(robot, &s.com, &r, &V3::z(), &floor).ok());
        let b = &mut self.balance;
        let mut k = 0;
        if let Some(feet) = &self.settings.feet {
            for side in 0..2 {
                if !in_contact[side] {
                    continue;
                }
                let pose = &self.data.link_pose[feet.links[side]];
                for c in self.settings.soles[side].corners() {
                    let p = to_published(&pose.act(c));
                    b.points[k] = [p.x, p.y];
                    k += 1;
                }
            }
        }
        let out = &mut self.out;
        out.has_zmp = zmp.is_some();
        if let Some(z) = zmp {
            out.zmp.header.stamp = s.stamp;
            out.zmp.point = point(&z);
        }
        let hull = k > 0 && convex_hull(&b.points[..k], &mut b.polygon).is_ok();
        out.has_support_polygon = hull;
        if !hull {
            return zmp;
        }
        let poly = &mut out.support_polygon;
        poly.header.stamp = s.stamp;
        let v = b.polygon.vertices();
        for (slot, p) in poly.polygon.points.items.iter_mut().zip(v) {
            *slot = f32_point(&V3::new(p[0], p[1], floor.z));
        }
        poly.polygon.points.len = v.len();
        let margin = |p: Option<V3<f64>>| p.map_or(f64::NAN, |p| signed_distance(&b.polygon, [p.x, p.y]));
        let m = &mut out.balance_margins;
        m.header.stamp = s.stamp;
        m.capture_point_margin = margin(s.capture_point);
        m.zmp_margin = margin(zmp);
        zmp
    }

    /// `standing_torques`: the joint torques that hold the current pose with the feet in
    /// contact carrying the robot (q̇ = q̈ = 0, the base at rest, oriented by the IMU when
    /// there is one): JointTorques with `contacts` the feet in contact and
    /// `use_current_state` on a robot at rest. Overwrites the kinematics in `data`: call
    /// it last.
    pub(super) fn standing_torques(&mut self, stamp: Time) {
        let in_contact = self.feet_in_contact();
        let Some(any) = self.balance.contacts.iter().flatten().next().copied() else {
            self.out.has_standing_torques = false;
            return;
        };
        let mut contacts = [any; 2];
        let mut k = 0;
        for side in 0..2 {
            if let (true, Some(c)) = (in_contact[side], self.balance.contacts[side]) {
                contacts[k] = c;
                k += 1;
            }
        }
        let attitude = self.latest.as_ref().and_then(|l| l.attitude.as_ref());
        let base = BaseState {
            orientation: attitude.map_or([0.0, 0.0, 0.0, 1.0], |(a, _)| quaternion_xyzw(&a.rotation)),
            ..BaseState::default()
        };
        let robot = &self.settings.robot;
        let ok = k > 0
            && contact_inverse_dynamics(robot, &mut self.data, &base, &self.q, &self.zeros, &self.zeros, &contacts[..k]).is_ok()
            && self.balance.dofs.iter().all(|&d| self.data.tau[d].is_finite());
        self.out.has_standing_torques = ok;
        if ok {
            let t = &mut self.out.standing_torques;
            t.header.stamp = stamp;
            for (e, &d) in t.effort.fill().iter_mut().zip(&self.balance.dofs) {
                *e = self.data.tau[d];
            }
        }
    }
}
