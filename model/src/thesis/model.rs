//! The immutable robot model: what the algorithms need from a description, precomputed
//! once (axes classified, inertias as matrices, subtree masses). Results live in
//! workspaces (`chain::Kinematics`, `rnea::DynamicsWorkspace`), never here.

use crate::io::description::{Convention, RobotDescription};
use crate::error::Error;
use crate::thesis::joints::{LegJoint, Link, Side, JOINTS_PER_LEG, NUM_JOINTS, NUM_LINKS};
use crate::spatial::so3::Axis;
use crate::thesis::frames::{FrameJoint, FrameTree};
use crate::multibody::robot::{Inertial, JointSpec, JointType, Robot, RobotBuilder};
use crate::multibody::index::LinkIndex;
use crate::spatial::transform::Transform;
use nalgebra::{Matrix3, Vector3};

/// The thesis robot's frame tree as a rigid-body tree: the frames are its links, the
/// revolute frames its joints in θ order, the toe and sole fixed links of the feet.
/// The description's masses and inertias are read here only: the robot is their one home.
fn tree_of(d: &RobotDescription, axes: &[Axis; JOINTS_PER_LEG], com_offset: &[Vector3<f64>; 3]) -> Result<Robot, Error> {
    let m = &d.masses;
    let link_mass = [m.pelvis, m.thigh, m.shank, m.foot, m.thigh, m.shank, m.foot];
    let inertia_of = |i: &crate::io::description::Inertia| Matrix3::new(i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz);
    let link_inertia = match &d.inertia {
        None => [Matrix3::zeros(); NUM_LINKS],
        Some(i) => {
            let (p, t, s, f) = (inertia_of(&i.pelvis), inertia_of(&i.thigh), inertia_of(&i.shank), inertia_of(&i.foot));
            [p, t, s, f, t, s, f]
        }
    };
    let frames = FrameTree::from_parts(d, axes);
    let mut b = RobotBuilder::new(&d.name);
    for frame in &frames.frames {
        let inertial = match Link::ALL.iter().find(|l| l.name() == frame.name || (frame.parent.is_none() && **l == Link::Pelvis)) {
            Some(&link) => {
                let com = if link == Link::Pelvis { Vector3::zeros() } else { com_offset[link.segment()] };
                Inertial { mass: link_mass[link], com, inertia: link_inertia[link] }
            }
            None => Inertial::default(),
        };
        b.link(&frame.name, inertial);
        let parent = match frame.parent {
            Some(p) => frames.frames[p].name.clone(),
            None => continue,
        };
        let (name, kind, origin, axis) = match &frame.joint {
            FrameJoint::Root => continue,
            FrameJoint::Revolute { name, axis, origin, .. } => (name.clone(), Some(JointType::Revolute), *origin, *axis),
            FrameJoint::Fixed { name, origin } => (name.clone(), None, *origin, Vector3::x()),
        };
        b.joint(JointSpec { name, kind, parent, child: frame.name.clone(), origin: Transform::from_translation(origin), axis, limits: None, mimic: None });
    }
    Ok(b.build()?.with_gravity(d.gravity))
}

#[derive(Clone, Debug)]
pub struct Model {
    pub description: RobotDescription,
    pub convention: Convention,
    /// Zero-angle joint axes within the leg, hip pitch to ankle (same for both legs).
    pub axes: [Axis; JOINTS_PER_LEG],
    /// Hip positions in the pelvis frame, [left, right] (indexed by a `Side`): (∓P, 0, 0).
    pub hips: [Vector3<f64>; 2],
    /// Link CoM offsets from the proximal joint, in the link frame: thigh, shank, foot.
    pub com_offset: [Vector3<f64>; 3],
    /// The same robot as a rigid-body tree for the general engine (body j + 1 moves with
    /// θ(j+1); links in frame-tree order), and the one home of its masses, inertias, total
    /// mass and gravity. Every `chained` algorithm runs on it.
    pub robot: Robot,
    /// Per thesis link, its index in `robot` (see [`Model::link_index`]).
    links: [LinkIndex; NUM_LINKS],
}

impl Model {
    pub fn new(description: RobotDescription) -> Result<Model, Error> {
        description.validate()?;
        let d = &description;
        let g = &d.geometry;
        let axes_cfg = d.joint_axes.clone().unwrap_or_default();
        let axes = LegJoint::ALL.map(|j| {
            let a = Vector3::from(axes_cfg.get(j));
            // Unit coordinate axes stay exact so the sparse products apply.
            let u = if (a.norm() - 1.0).abs() < 1e-15 { a } else { crate::spatial::so3::unit_direction(&a).expect("validated") };
            Axis::from_unit(u)
        });
        let com_offset = [
            Vector3::new(0.0, 0.0, -g.thigh_com),
            Vector3::new(0.0, 0.0, -g.shank_com),
            Vector3::new(0.0, g.foot_com, 0.0),
        ];
        let robot = tree_of(d, &axes, &com_offset)?;
        // The pelvis is the root, whatever its name; the other links are named as `Link`.
        let links = Link::ALL.map(|l| match l {
            Link::Pelvis => LinkIndex::new(0),
            _ => robot.link_index(l.name()).expect("the frame tree has every link"),
        });
        Ok(Model {
            convention: d.axis_convention,
            axes,
            hips: Side::BOTH.map(|side| Vector3::new(side.sign() * g.pelvis_half_width, 0.0, 0.0)),
            com_offset,
            robot,
            links,
            description,
        })
    }

    /// The robot's frame tree: its links, the massless link between the two hip joints,
    /// the toes and soles (the URDF's and the general tree's frames).
    pub fn frame_tree(&self) -> FrameTree {
        FrameTree::from_parts(&self.description, &self.axes)
    }

    /// The embedded thesis robot, `chained` convention.
    pub fn thesis() -> Model {
        Model::new(RobotDescription::thesis()).expect("the embedded description is valid")
    }

    pub fn from_yaml(text: &str) -> Result<Model, Error> {
        Model::new(RobotDescription::from_yaml(text)?)
    }

    pub fn from_file(path: &std::path::Path) -> Result<Model, Error> {
        Model::new(RobotDescription::from_file(path)?)
    }

    /// Total mass (kg), as the multibody model has it: the one place it is kept.
    pub fn total_mass(&self) -> f64 {
        self.robot.total_mass
    }

    /// Gravity (m/s², along the world's −z), as the multibody model has it.
    pub fn gravity(&self) -> f64 {
        self.robot.gravity
    }

    /// The same robot under another gravity.
    pub fn with_gravity(mut self, gravity: f64) -> Model {
        self.robot.gravity = gravity;
        self.description.gravity = gravity;
        self
    }

    /// The same robot under another axis convention.
    pub fn with_convention(mut self, convention: Convention) -> Model {
        self.convention = convention;
        self.description.axis_convention = convention;
        self
    }

    pub fn joint_names(&self) -> &[String] {
        &self.description.joints
    }

    pub fn joint_name(&self, index: usize) -> &str {
        &self.description.joints[index]
    }

    /// Model index (θ1…θ8 order) of a configured joint name.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.description.joints.iter().position(|n| n == name)
    }

    /// As [`Model::joint_index`], trying `hint` first (see `Robot::joint_index_from`).
    pub fn joint_index_from(&self, name: &str, hint: usize) -> Option<usize> {
        match self.description.joints.get(hint) {
            Some(n) if n == name => Some(hint),
            _ => self.joint_index(name),
        }
    }

    /// Maps (name, value) pairs onto a `JointVector`. Unknown names are an error when
    /// `ignore_unknown` is false; every configured joint must be present exactly once.
    pub fn joint_vector_from_names(
        &self,
        names: &[impl AsRef<str>],
        values: &[f64],
        what: &'static str,
        ignore_unknown: bool,
    ) -> Result<crate::thesis::joints::JointVector, Error> {
        if names.len() != values.len() {
            return Err(Error::WrongLength { what, expected: names.len(), got: values.len() });
        }
        let mut out = crate::thesis::joints::JointVector::ZERO;
        let mut seen = [false; NUM_JOINTS];
        let mut next = 0;
        for (name, &v) in names.iter().zip(values) {
            let name = name.as_ref();
            match self.joint_index_from(name, next) {
                Some(i) => {
                    next = i + 1;
                    if seen[i] {
                        return Err(Error::DuplicateJoint(name.to_string()));
                    }
                    if !v.is_finite() {
                        return Err(Error::InvalidValue {
                            key: format!("{what} of '{name}'"),
                            value: format!("{v}"),
                            reason: "must be a finite number".into(),
                        });
                    }
                    seen[i] = true;
                    out[i] = v;
                }
                None if ignore_unknown => {}
                None => return Err(Error::UnknownJoint(name.to_string())),
            }
        }
        if let Some(i) = seen.iter().position(|s| !s) {
            return Err(Error::MissingJoint(self.joint_name(i).to_string()));
        }
        Ok(out)
    }

    /// The robot's index of a thesis link: `model.robot.links[model.link_index(link)]` is
    /// that link, `data.link_pose[model.link_index(link)]` its pose.
    ///
    /// ```
    /// use biped_model::{Link, Model};
    /// let model = Model::thesis();
    /// let foot = model.link_index(Link::LeftFoot);
    /// assert_eq!(model.robot.links[foot].name, "left_foot");
    /// assert_eq!(model.robot.links[model.link_index(Link::Pelvis)].name, model.robot.root_link());
    /// ```
    #[inline(always)]
    pub fn link_index(&self, link: Link) -> LinkIndex {
        self.links[link]
    }

    /// A link's mass (kg), as the robot has it.
    #[inline(always)]
    pub fn mass(&self, link: Link) -> f64 {
        self.robot.links[self.links[link]].inertial.mass
    }

    /// A link's rotational inertia about its CoM, in its link frame, as the robot has it.
    pub fn inertia(&self, link: Link) -> Matrix3<f64> {
        self.robot.links[self.links[link]].inertial.inertia
    }

    /// True when some link has a rotational inertia (not only point masses).
    pub fn has_inertia(&self) -> bool {
        Link::ALL.iter().any(|&l| self.inertia(l).norm() > 0.0)
    }

    pub fn hip(&self, side: Side) -> Vector3<f64> {
        self.hips[side]
    }
}
