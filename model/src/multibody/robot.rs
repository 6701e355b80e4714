//! The general robot model: a kinematic tree of rigid bodies joined by revolute,
//! continuous and prismatic joints (the thesis's sequential rotations of sections 6.1–6.2,
//! on any tree), immutable once built. Links attached by fixed joints are merged into the
//! moving body that carries them, for the algorithms, and still reported by name.
//!
//! Indexing, as in Pinocchio: body 0 is the root; joint j moves body j + 1, whose parent
//! body has a smaller index, so one forward sweep and one backward sweep visit the tree.
//! Mimic joints are joints of the tree with no coordinate of their own: the robot's
//! coordinates ([`Dof`]) are the independent joints' (see [`mimic`](crate::multibody::mimic)).
//! Every algorithm's results live in a `Data` workspace sized for the robot.

use crate::error::Error;
use crate::multibody::index::{JointIndex, LinkIndex};
use crate::multibody::mimic::{Coordinate, Dof, MimicMap};
use crate::spatial::transform::{AxisKind, Transform};
use nalgebra::{Matrix3, Vector3};

pub const STANDARD_GRAVITY: f64 = 9.80665;

/// The largest derived quantity of a description accepted: total mass, the reach of the
/// tree (distance from the root along its joints), first moments m·c and inertias about
/// link origins and the root. Finite values can sum or multiply past f64::MAX (two
/// masses of 1e308); bounding the derived quantities at 1e300 keeps every algorithm's
/// products with ordinary inputs finite, and any real robot is far inside it.
pub const MAX_DERIVED: f64 = 1e300;

fn too_large(what: String, quantity: &str, value: f64, unit: &str) -> Error {
    Error::Config(format!("{what}: {quantity} must stay below {MAX_DERIVED:e} {unit} (got {value:e})"))
}

fn max_abs(m: &Matrix3<f64>) -> f64 {
    m.iter().fold(0.0f64, |a, v| a.max(v.abs()))
}

/// |x| + |y| + |z|: a bound on the length that, unlike the norm, does not overflow while
/// squaring components of 1e155 and more.
fn length_bound(v: &Vector3<f64>) -> f64 {
    v.x.abs() + v.y.abs() + v.z.abs()
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointType {
    Revolute,
    /// A revolute joint without limits; its coordinate is an angle as well.
    Continuous,
    Prismatic,
}

impl JointType {
    pub fn name(self) -> &'static str {
        match self {
            JointType::Revolute => "revolute",
            JointType::Continuous => "continuous",
            JointType::Prismatic => "prismatic",
        }
    }

    pub fn is_revolute(self) -> bool {
        !matches!(self, JointType::Prismatic)
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    pub lower: f64,
    pub upper: f64,
    pub effort: f64,
    pub velocity: f64,
}

/// Mass properties of a rigid body: mass, centre of mass and rotational inertia about the
/// centre of mass, both in the body's frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertial {
    pub mass: f64,
    pub com: Vector3<f64>,
    pub inertia: Matrix3<f64>,
}

impl Default for Inertial {
    fn default() -> Self {
        Inertial { mass: 0.0, com: Vector3::zeros(), inertia: Matrix3::zeros() }
    }
}

impl Inertial {
    pub fn point(mass: f64, com: Vector3<f64>) -> Inertial {
        Inertial { mass, com, inertia: Matrix3::zeros() }
    }

    pub fn is_massless(&self) -> bool {
        self.mass == 0.0 && self.inertia == Matrix3::zeros()
    }

    /// This inertial seen from a frame in which its own frame sits at `placement`.
    pub fn transformed(&self, placement: &Transform) -> Inertial {
        let r = placement.rotation;
        Inertial { mass: self.mass, com: placement.act(&self.com), inertia: r * self.inertia * r.transpose() }
    }

    /// The sum of two bodies rigidly joined, about the common centre of mass (parallel
    /// axes: I = Σ I_k + m_k ([d_k]×ᵀ[d_k]×), Featherstone RBDA eq 2.63).
    pub fn merged(&self, other: &Inertial) -> Inertial {
        let mass = self.mass + other.mass;
        if mass == 0.0 {
            return Inertial { mass: 0.0, com: Vector3::zeros(), inertia: self.inertia + other.inertia };
        }
        let com = (self.com * self.mass + other.com * other.mass) / mass;
        let shift = |i: &Inertial| {
            let d = i.com - com;
            i.inertia + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * i.mass
        };
        Inertial { mass, com, inertia: shift(self) + shift(other) }
    }
}

/// A moving joint of the tree.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    pub name: String,
    pub kind: JointType,
    /// Body index of the parent (smaller than this joint's own body, `index + 1`).
    pub parent: usize,
    /// The joint frame at q = 0 in the parent body's frame (the URDF origin, composed with
    /// the fixed joints merged above it).
    pub placement: Transform,
    /// Unit axis in the joint (= child body) frame.
    pub axis: Vector3<f64>,
    pub limits: Option<JointLimits>,
    /// The URDF links it joins.
    pub parent_link: String,
    pub child_link: String,
    /// The description's `<mimic>`, when the joint follows another (the resolved
    /// relation, chains composed, is in [`Robot::mimic`]).
    pub mimic: Option<MimicSpec>,
    pub(crate) axis_kind: AxisKind,
    /// No rotation in the placement: the joint rotation is the body's whole rotation.
    pub(crate) placement_rotation_free: bool,
    /// Some(i) when the joint's rotation relative to its parent is about coordinate axis i
    /// (revolute, aligned, no placement rotation): its transforms are sparse.
    pub(crate) sparse_rotation: Option<usize>,
}

impl Joint {
    /// The axis in the frame whose rotation is `r` (the body's): a column for an aligned one.
    #[inline(always)]
    pub(crate) fn axis_in(&self, r: &Matrix3<f64>) -> Vector3<f64> {
        match self.axis_kind {
            AxisKind::Aligned(i, sign) => r.column(i) * sign,
            AxisKind::General { .. } => r * self.axis,
        }
    }
}

/// A rigid body: one moving link and every link fixed to it.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    /// Name of the moving link (the root's for body 0).
    pub name: String,
    pub inertial: Inertial,
    /// Mass of this body and everything below it.
    pub subtree_mass: f64,
    /// Spatial inertia about the body origin: mass, first moment m c and rotational
    /// inertia about the origin, the form the recursions multiply with.
    pub(crate) spatial: crate::spatial::SpatialInertia,
    pub(crate) massless: bool,
    pub(crate) has_rotational_inertia: bool,
}

/// A URDF link as reported: the body carrying it and where it sits on that body.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkFrame {
    pub name: String,
    pub body: usize,
    pub placement: Transform,
    /// Attached by a fixed joint (so merged into `body`).
    pub merged: bool,
    /// The link's own mass properties as the description gives them (before merging), in
    /// its own frame.
    pub inertial: Inertial,
    /// The joint whose child this link is (None for the root), and its parent link.
    pub parent_joint: Option<String>,
    pub parent_link: Option<String>,
}

/// A fixed joint as the URDF gives it (for TF's static transforms).
#[derive(Clone, Debug, PartialEq)]
pub struct FixedJoint {
    pub name: String,
    pub parent_link: String,
    pub child_link: String,
    pub origin: Transform,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Robot {
    pub name: String,
    pub joints: Vec<Joint>,
    pub bodies: Vec<Body>,
    /// Every link, in the description's order.
    pub links: Vec<LinkFrame>,
    pub fixed_joints: Vec<FixedJoint>,
    pub total_mass: f64,
    /// Along −z of the root frame, m/s².
    pub gravity: f64,
    /// Per joint, its coordinate: independent, or following another (mimic joints).
    pub mimic: MimicMap,
    /// What the description holds that the engine keeps but a user should know (a
    /// physically impossible inertia, a mimic tag naming no joint): one line each, for
    /// the CLI and the node to print once.
    pub warnings: Vec<String>,
    /// Bodies whose placement on their body is the identity need no product in FK.
    pub(crate) link_placement_free: Vec<bool>,
    /// Link and joint indices by name: a lookup per name of a 10⁵-link tree made
    /// start-up quadratic.
    link_by_name: std::collections::HashMap<String, LinkIndex>,
    joint_by_name: std::collections::HashMap<String, JointIndex>,
}

impl Robot {
    /// Number of moving joints of the tree, mimic joints included: the length of a full
    /// joint vector, and of `joints`.
    #[inline(always)]
    pub fn njoints(&self) -> usize {
        self.joints.len()
    }

    /// Number of independent coordinates (= velocities: a continuous joint takes an angle;
    /// a mimic joint has none of its own). The length of q, q̇, q̈ and τ.
    #[inline(always)]
    pub fn nv(&self) -> usize {
        self.mimic.nv()
    }

    /// As Pinocchio's `nq` with mimic joints: [`Robot::nv`].
    #[inline(always)]
    pub fn nq(&self) -> usize {
        self.nv()
    }

    /// The independent coordinate of an independent joint (None for a mimic joint or an
    /// unknown name).
    pub fn dof_index(&self, name: &str) -> Option<Dof> {
        self.joint_index(name).and_then(|j| self.mimic.dof_of(j))
    }

    /// The independent joints' names, in coordinate order.
    pub fn dof_names(&self) -> impl Iterator<Item = &str> {
        (0..self.nv()).map(move |d| self.joints[self.mimic.joint_of(Dof(d))].name.as_str())
    }

    /// The mimic joints: (mimic joint, the joint it follows as the description says,
    /// multiplier, offset).
    pub fn mimic_joints(&self) -> impl Iterator<Item = (&str, &str, f64, f64)> {
        self.joints.iter().filter_map(|j| j.mimic.as_ref().map(|m| (j.name.as_str(), m.joint.as_str(), m.multiplier, m.offset)))
    }

    pub fn root_link(&self) -> &str {
        &self.bodies[0].name
    }

    pub fn joint_index(&self, name: &str) -> Option<JointIndex> {
        self.joint_by_name.get(name).copied()
    }

    /// As [`Robot::joint_index`], trying `hint` first. JointStates mostly list the joints
    /// in the model's order: with `hint` = the index found for the previous name plus one,
    /// mapping a whole message costs one comparison per name instead of a scan.
    pub fn joint_index_from(&self, name: &str, hint: usize) -> Option<JointIndex> {
        match self.joints.get(hint) {
            Some(j) if j.name == name => Some(JointIndex::new(hint)),
            _ => self.joint_index(name),
        }
    }

    pub fn link_index(&self, name: &str) -> Option<LinkIndex> {
        self.link_by_name.get(name).copied()
    }

    /// Every link's index, in the description's order.
    pub fn link_indices(&self) -> impl Iterator<Item = LinkIndex> {
        (0..self.links.len()).map(LinkIndex::new)
    }

    /// Every moving joint's index, in tree order.
    pub fn joint_indices(&self) -> impl Iterator<Item = JointIndex> {
        (0..self.joints.len()).map(JointIndex::new)
    }

    /// Gives link `old` the name `new` everywhere it is named (its body, its children's
    /// parent links), keeping the name index right. Refuses an unknown `old` or a `new`
    /// another link has.
    ///
    /// ```
    /// let mut r = biped_model::urdf_import::robot_from_urdf(
    ///     "<robot name='r'><link name='base'/><link name='arm'><inertial><mass value='1'/>\
    ///      <inertia ixx='1' ixy='0' ixz='0' iyy='1' iyz='0' izz='1'/></inertial></link>\
    ///      <joint name='j' type='revolute'><parent link='base'/><child link='arm'/><axis xyz='0 0 1'/>\
    ///      <limit lower='-1' upper='1' effort='1' velocity='1'/></joint></robot>").unwrap();
    /// r.rename_link("base", "base_link").unwrap();
    /// assert_eq!(r.link_index("base_link").map(|l| l.index()), Some(0));
    /// assert_eq!(r.link_index("base"), None);
    /// assert_eq!(r.joints[0].parent_link, "base_link");
    /// assert!(r.rename_link("arm", "base_link").is_err());
    /// ```
    pub fn rename_link(&mut self, old: &str, new: &str) -> Result<(), String> {
        let Some(i) = self.link_index(old) else { return Err(format!("no link '{old}'")) };
        if old == new {
            return Ok(());
        }
        if self.link_index(new).is_some() {
            return Err(format!("'{new}' is already the name of another link"));
        }
        let rename = |s: &mut String| {
            if s == old {
                *s = new.to_string();
            }
        };
        for l in self.links.iter_mut() {
            rename(&mut l.name);
            if let Some(p) = l.parent_link.as_mut() {
                rename(p);
            }
        }
        for b in self.bodies.iter_mut() {
            rename(&mut b.name);
        }
        for j in self.joints.iter_mut() {
            rename(&mut j.parent_link);
        }
        for j in self.fixed_joints.iter_mut() {
            rename(&mut j.parent_link);
        }
        self.link_by_name.remove(old);
        self.link_by_name.insert(new.to_string(), i);
        Ok(())
    }

    pub fn joint_names(&self) -> impl Iterator<Item = &str> {
        self.joints.iter().map(|j| j.name.as_str())
    }

    /// The merged links: those attached by a fixed joint, with the moving link that carries them.
    pub fn merged_links(&self) -> impl Iterator<Item = (&str, &str)> {
        self.links.iter().filter(|l| l.merged).map(|l| (l.name.as_str(), self.bodies[l.body].name.as_str()))
    }

    /// Reads NAME=VALUE pairs into `out`, a full joint vector (njoints values, the
    /// algorithms take it as given): independent joints not named are 0; a mimic joint
    /// follows its primary (`positions`: with its offset; velocities and accelerations
    /// without), unless it is named itself — then its own value is used for it, as
    /// robot_state_publisher does.
    pub fn joint_values_from_pairs(&self, pairs: &[(&str, f64)], what: &str, positions: bool, out: &mut [f64]) -> Result<(), Error> {
        if out.len() != self.njoints() {
            return Err(Error::WrongLength { what: "joint values", expected: self.njoints(), got: out.len() });
        }
        let mut independent = vec![0.0; self.nv()];
        let mut given: Vec<Option<f64>> = vec![None; self.njoints()];
        for &(name, v) in pairs {
            let i = self.joint_index(name).ok_or_else(|| Error::UnknownJoint(name.to_string()))?;
            if given[i].is_some() {
                return Err(Error::DuplicateJoint(name.to_string()));
            }
            if !v.is_finite() {
                return Err(Error::InvalidValue { key: format!("{what} of '{name}'"), value: format!("{v}"), reason: "must be a finite number".into() });
            }
            given[i] = Some(v);
            if let Some(d) = self.mimic.dof_of(i) {
                independent[d.0] = v;
            }
        }
        if positions {
            self.mimic.expand_positions(&independent, out);
        } else {
            self.mimic.expand_motion(&independent, out);
        }
        for (o, g) in out.iter_mut().zip(&given) {
            if let Some(v) = g {
                *o = *v;
            }
        }
        Ok(())
    }

    pub fn with_gravity(mut self, gravity: f64) -> Robot {
        self.gravity = gravity;
        self
    }
}

/// The warning for an inertia no rigid body can have: principal moments below zero, or
/// one larger than the sum of the other two (the triangle inequality). Rounding in a
/// file's decimals is no defect: the tolerance is relative to the largest entry.
fn physical_inertia_warning(name: &str, inertia: &Matrix3<f64>) -> Option<String> {
    let scale = inertia.abs().max();
    if scale == 0.0 {
        return None;
    }
    let tol = 1e-9 * scale;
    let mut eig: Vec<f64> = nalgebra::SymmetricEigen::new(*inertia).eigenvalues.iter().copied().collect();
    eig.sort_by(|a, b| a.total_cmp(b));
    let moments = format!("principal moments {:e}, {:e}, {:e} kg·m²", eig[0], eig[1], eig[2]);
    let off = if eig[0] < -tol {
        format!("the smallest is {:e} kg·m² below zero", -eig[0])
    } else if eig[0] + eig[1] < eig[2] - tol {
        format!("the largest exceeds the sum of the other two by {:e} kg·m² (triangle inequality)", eig[2] - eig[0] - eig[1])
    } else {
        return None;
    };
    Some(format!("link '{name}': inertia is not physically possible ({moments}; {off}); kept as given, as Pinocchio does"))
}

/// What a description (URDF, YAML, the thesis robot) says, before it becomes a tree.
#[derive(Clone, Debug, Default)]
pub struct RobotBuilder {
    pub name: String,
    pub links: Vec<(String, Inertial)>,
    pub joints: Vec<JointSpec>,
    pub order: ChildOrder,
}

/// The order in which a link's children are numbered (the model's joint order is the
/// depth-first order of the tree).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ChildOrder {
    /// As the description lists the joints (the thesis robot: θ1…θ8).
    #[default]
    Declaration,
    /// By joint name, byte order: urdfdom keeps joints in a sorted map, so this is the
    /// order of Pinocchio's and KDL's URDF models.
    JointName,
}

/// A `<mimic>` element: this joint's coordinate is multiplier · q[joint] + offset.
#[derive(Clone, Debug, PartialEq)]
pub struct MimicSpec {
    pub joint: String,
    pub multiplier: f64,
    pub offset: f64,
}

#[derive(Clone, Debug)]
pub struct JointSpec {
    pub name: String,
    /// None: a fixed joint.
    pub kind: Option<JointType>,
    pub parent: String,
    pub child: String,
    pub origin: Transform,
    pub axis: Vector3<f64>,
    pub limits: Option<JointLimits>,
    /// Ignored on a fixed joint (a fixed joint has no coordinate to drive).
    pub mimic: Option<MimicSpec>,
}

fn invalid(what: String, reason: &str) -> Error {
    Error::Config(format!("{what}: {reason}"))
}

fn check_vector(what: &str, v: &[f64]) -> Result<(), Error> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(Error::Config(format!("{what}: must be finite numbers (got {v:?})")))
    }
}

impl RobotBuilder {
    pub fn new(name: &str) -> RobotBuilder {
        RobotBuilder { name: name.to_string(), ..RobotBuilder::default() }
    }

    pub fn link(&mut self, name: &str, inertial: Inertial) -> &mut Self {
        self.links.push((name.to_string(), inertial));
        self
    }

    pub fn joint(&mut self, spec: JointSpec) -> &mut Self {
        self.joints.push(spec);
        self
    }

    /// Finite numbers, a mass not below zero, sums that stay finite: refused otherwise.
    /// An inertia no body can have is kept (as Pinocchio and robot_state_publisher keep
    /// it: it does not stop the kinematics), with the warning returned.
    fn check_inertial(name: &str, i: &Inertial) -> Result<Option<String>, Error> {
        let what = format!("link '{name}': inertial");
        check_vector(&format!("{what} mass"), &[i.mass])?;
        check_vector(&format!("{what} origin"), i.com.as_slice())?;
        check_vector(&format!("{what} inertia"), i.inertia.as_slice())?;
        if i.is_massless() {
            return Ok(None);
        }
        // Zero is a massless link (Bolt's feet carry a rotational inertia with mass 0,
        // which Pinocchio keeps, and so do we); below zero is no body.
        if i.mass < 0.0 {
            return Err(invalid(what, &format!("mass must not be negative (got {})", i.mass)));
        }
        if i.mass > MAX_DERIVED {
            return Err(too_large(what, "mass", i.mass, "kg"));
        }
        let distance = length_bound(&i.com);
        let first_moment = i.mass * distance;
        if !(first_moment <= MAX_DERIVED) {
            return Err(too_large(what, &format!("mass × origin distance ({:e} kg at {distance:e} m)", i.mass), first_moment, "kg·m"));
        }
        let about_origin = max_abs(&i.inertia) + first_moment * distance;
        if !(about_origin <= MAX_DERIVED) {
            return Err(too_large(what, "inertia about the link origin (inertia + mass × origin distance²)", about_origin, "kg·m²"));
        }
        Ok(physical_inertia_warning(name, &i.inertia))
    }

    /// The tree, checked: one root, every link reached once, no cycle, every joint's links
    /// present, finite numbers, masses not below zero, non-zero axes, mimic joints that
    /// resolve to an independent joint. Each refusal names the element. An inertia no
    /// body can have is kept, with a line in [`Robot::warnings`].
    pub fn build(&self) -> Result<Robot, Error> {
        use std::collections::HashMap;
        if self.links.is_empty() {
            return Err(Error::Config(format!("robot '{}': no links", self.name)));
        }
        let mut warnings = Vec::new();
        let mut link_of: HashMap<&str, usize> = HashMap::new();
        for (i, (name, inertial)) in self.links.iter().enumerate() {
            if link_of.insert(name.as_str(), i).is_some() {
                return Err(Error::Config(format!("link '{name}': defined more than once")));
            }
            warnings.extend(Self::check_inertial(name, inertial)?);
        }
        let mut parent_joint: Vec<Option<usize>> = vec![None; self.links.len()];
        let mut joint_names = std::collections::HashSet::new();
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); self.links.len()];
        for (j, spec) in self.joints.iter().enumerate() {
            let what = format!("joint '{}'", spec.name);
            if !joint_names.insert(spec.name.as_str()) {
                return Err(invalid(what, "defined more than once"));
            }
            let p = *link_of.get(spec.parent.as_str()).ok_or_else(|| invalid(what.clone(), &format!("parent link '{}' does not exist", spec.parent)))?;
            let c = *link_of.get(spec.child.as_str()).ok_or_else(|| invalid(what.clone(), &format!("child link '{}' does not exist", spec.child)))?;
            if p == c {
                return Err(invalid(what, &format!("link '{}' is its own parent", spec.parent)));
            }
            if let Some(other) = parent_joint[c] {
                return Err(invalid(
                    what,
                    &format!("link '{}' is already the child of joint '{}' (a link has one parent; a closed loop is not a tree)", spec.child, self.joints[other].name),
                ));
            }
            check_vector(&format!("{what} origin xyz"), spec.origin.translation.as_slice())?;
            check_vector(&format!("{what} origin rotation"), spec.origin.rotation.as_slice())?;
            if spec.kind.is_some() {
                check_vector(&format!("{what} axis"), spec.axis.as_slice())?;
                if crate::spatial::so3::unit_direction(&spec.axis).is_none() {
                    let a = spec.axis;
                    return Err(invalid(what, &format!("axis is zero (got [{:?}, {:?}, {:?}])", a.x, a.y, a.z)));
                }
            }
            if let Some(l) = &spec.limits {
                check_vector(&format!("{what} limit"), &[l.lower, l.upper, l.effort, l.velocity])?;
            }
            parent_joint[c] = Some(j);
            children[p].push(j);
        }
        if self.order == ChildOrder::JointName {
            for c in children.iter_mut() {
                c.sort_by(|&a, &b| self.joints[a].name.cmp(&self.joints[b].name));
            }
        }
        let roots: Vec<usize> = (0..self.links.len()).filter(|&l| parent_joint[l].is_none()).collect();
        let root = match roots.as_slice() {
            [r] => *r,
            [] => return Err(Error::Config(format!("robot '{}': no root link (every link is a joint's child: the joints form a cycle)", self.name))),
            many => {
                let names: Vec<&str> = many.iter().map(|&l| self.links[l].0.as_str()).collect();
                return Err(Error::Config(format!(
                    "robot '{}': several root links ({}); a tree has one root, connect them with joints",
                    self.name,
                    names.join(", ")
                )));
            }
        };

        // Depth-first from the root, children in the description's order: bodies get
        // indices parent-first, and fixed links fall into the body that carries them.
        let mut joints = Vec::new();
        let mut bodies = vec![Body::new(&self.links[root].0, self.links[root].1)];
        let mut link_frames: Vec<Option<LinkFrame>> = vec![None; self.links.len()];
        let mut fixed_joints = Vec::new();
        link_frames[root] = Some(LinkFrame {
            name: self.links[root].0.clone(),
            body: 0,
            placement: Transform::IDENTITY,
            merged: false,
            inertial: self.links[root].1,
            parent_joint: None,
            parent_link: None,
        });
        // Per link, the length of the path from the root origin along the joint origins:
        // a bound on its distance from the root at any revolute angle.
        let mut reach = vec![0.0f64; self.links.len()];
        let mut max_reach = length_bound(&self.links[root].1.com);
        let mut stack: Vec<usize> = children[root].iter().rev().copied().collect();
        let mut visited = 1usize;
        while let Some(j) = stack.pop() {
            let spec = &self.joints[j];
            let p = link_of[spec.parent.as_str()];
            let c = link_of[spec.child.as_str()];
            let parent_frame = link_frames[p].clone().expect("parents are placed before their children");
            let placement = parent_frame.placement.compose(&spec.origin);
            let (inertial, name) = (&self.links[c].1, &self.links[c].0);
            visited += 1;
            reach[c] = reach[p] + length_bound(&spec.origin.translation);
            if !(reach[c] <= MAX_DERIVED) {
                return Err(too_large(
                    format!("joint '{}'", spec.name),
                    &format!("the reach of link '{name}' (the length of the joint origins from the root)"),
                    reach[c],
                    "m",
                ));
            }
            max_reach = max_reach.max(reach[c] + length_bound(&inertial.com));
            let frame = match spec.kind {
                None => {
                    fixed_joints.push(FixedJoint { name: spec.name.clone(), parent_link: spec.parent.clone(), child_link: spec.child.clone(), origin: spec.origin });
                    let b = parent_frame.body;
                    let merged = bodies[b].inertial.merged(&inertial.transformed(&placement));
                    let about_origin = max_abs(&merged.inertia) + merged.mass * merged.com.norm_squared();
                    if !(about_origin <= MAX_DERIVED) {
                        return Err(too_large(
                            format!("link '{name}'"),
                            &format!("merged into '{}' by fixed joint '{}', the inertia about its origin", bodies[b].name, spec.name),
                            about_origin,
                            "kg·m²",
                        ));
                    }
                    bodies[b].inertial = merged;
                    LinkFrame { name: name.clone(), body: b, placement, merged: true, inertial: *inertial, parent_joint: Some(spec.name.clone()), parent_link: Some(spec.parent.clone()) }
                }
                Some(kind) => {
                    let axis = crate::spatial::so3::unit_direction(&spec.axis).expect("checked above");
                    joints.push(Joint {
                        name: spec.name.clone(),
                        kind,
                        parent: parent_frame.body,
                        placement,
                        axis,
                        limits: spec.limits,
                        parent_link: spec.parent.clone(),
                        child_link: spec.child.clone(),
                        mimic: spec.mimic.clone(),
                        axis_kind: AxisKind::classify(&axis),
                        placement_rotation_free: placement.rotation == Matrix3::identity(),
                        sparse_rotation: if kind.is_revolute() && placement.rotation == Matrix3::identity() {
                            AxisKind::classify(&axis).aligned_index()
                        } else {
                            None
                        },
                    });
                    bodies.push(Body::new(name, *inertial));
                    LinkFrame {
                        name: name.clone(),
                        body: bodies.len() - 1,
                        placement: Transform::IDENTITY,
                        merged: false,
                        inertial: *inertial,
                        parent_joint: Some(spec.name.clone()),
                        parent_link: Some(spec.parent.clone()),
                    }
                }
            };
            link_frames[c] = Some(frame);
            stack.extend(children[c].iter().rev().copied());
        }
        if visited != self.links.len() {
            let lost: Vec<&str> = (0..self.links.len()).filter(|&l| link_frames[l].is_none()).map(|l| self.links[l].0.as_str()).collect();
            return Err(Error::Config(format!(
                "robot '{}': links {} are not reachable from the root '{}' (their joints form a cycle)",
                self.name,
                lost.join(", "),
                self.links[root].0
            )));
        }
        let mimic = self.resolve_mimics(&mut joints, &mut warnings)?;
        for b in bodies.iter_mut() {
            b.finish();
        }
        for b in (1..bodies.len()).rev() {
            let p = joints[b - 1].parent;
            let m = bodies[b].subtree_mass;
            bodies[p].subtree_mass += m;
        }
        let total_mass = bodies[0].subtree_mass;
        if !(total_mass > 0.0) || !total_mass.is_finite() {
            return Err(Error::Config(format!("robot '{}': total mass must be positive and finite (got {total_mass:e})", self.name)));
        }
        let what = || format!("robot '{}'", self.name);
        if total_mass > MAX_DERIVED {
            return Err(too_large(what(), "the total mass", total_mass, "kg"));
        }
        let moment = total_mass * max_reach;
        if !(moment <= MAX_DERIVED) {
            return Err(too_large(what(), &format!("the total mass {total_mass:e} kg × the reach {max_reach:e} m"), moment, "kg·m"));
        }
        let rotational: f64 = bodies.iter().map(|b| max_abs(&b.inertial.inertia)).sum();
        let about_root = rotational + moment * max_reach;
        if !(about_root <= MAX_DERIVED) {
            return Err(too_large(what(), "the inertia about the root (inertias + total mass × reach²)", about_root, "kg·m²"));
        }
        // Gravity can be changed later (`with_gravity`); standard gravity bounds the
        // weight's torque here, and the algorithms check their outputs anyway.
        let links: Vec<LinkFrame> = link_frames.into_iter().map(|l| l.expect("every link was placed")).collect();
        let link_placement_free = links.iter().map(|l| l.placement.is_identity()).collect();
        let link_by_name = links.iter().enumerate().map(|(i, l)| (l.name.clone(), LinkIndex::new(i))).collect();
        let joint_by_name = joints.iter().enumerate().map(|(i, j)| (j.name.clone(), JointIndex::new(i))).collect();
        Ok(Robot {
            name: self.name.clone(),
            joints,
            bodies,
            links,
            fixed_joints,
            total_mass,
            gravity: STANDARD_GRAVITY,
            mimic,
            warnings,
            link_placement_free,
            link_by_name,
            joint_by_name,
        })
    }

    /// Each moving joint's coordinate: chains of mimics composed down to an independent
    /// joint (whatever the order of the joints in the tree or the file), cycles refused by
    /// name. A mimic naming no moving joint leaves its joint independent, with a warning.
    fn resolve_mimics(&self, joints: &mut [Joint], warnings: &mut Vec<String>) -> Result<MimicMap, Error> {
        use std::collections::HashMap;
        let index: HashMap<&str, usize> = joints.iter().enumerate().map(|(j, joint)| (joint.name.as_str(), j)).collect();
        let n = joints.len();
        // Per joint: the joint it follows directly, with multiplier and offset.
        let mut direct: Vec<Option<(usize, f64, f64)>> = vec![None; n];
        let mut unknown = Vec::new();
        for j in 0..n {
            let Some(m) = joints[j].mimic.clone() else { continue };
            let what = format!("joint '{}'", joints[j].name);
            if !m.multiplier.is_finite() || !m.offset.is_finite() {
                return Err(invalid(what, &format!("mimic multiplier and offset must be finite numbers (got {}, {})", m.multiplier, m.offset)));
            }
            match index.get(m.joint.as_str()) {
                Some(&p) => direct[j] = Some((p, m.multiplier, m.offset)),
                None => {
                    let why = if self.joints.iter().any(|s| s.name == m.joint && s.kind.is_none()) {
                        "a fixed joint, which has no coordinate to follow"
                    } else {
                        "no joint of this robot"
                    };
                    warnings.push(format!("{what}: <mimic joint=\"{}\"> names {why}; '{}' is kept as an independent joint", m.joint, joints[j].name));
                    unknown.push(j);
                }
            }
        }
        drop(index);
        for j in unknown {
            joints[j].mimic = None;
        }
        if direct.iter().all(Option::is_none) {
            return Ok(MimicMap::identity(n));
        }
        // Resolve each chain to its independent end: (end, multiplier, offset).
        let mut resolved: Vec<Option<(usize, f64, f64)>> = vec![None; n];
        for start in 0..n {
            let mut path = Vec::new();
            let mut j = start;
            let (end, mut m, mut o) = loop {
                if let Some(r) = resolved[j] {
                    break r;
                }
                match direct[j] {
                    None => break (j, 1.0, 0.0),
                    Some((p, _, _)) => {
                        if let Some(k) = path.iter().position(|&x| x == j) {
                            let cycle: Vec<String> = path[k..].iter().chain(std::iter::once(&j)).map(|&x: &usize| format!("'{}'", joints[x].name)).collect();
                            return Err(Error::Config(format!(
                                "robot '{}': mimic joints follow each other in a cycle ({}), so none has a coordinate",
                                self.name,
                                cycle.join(" follows ")
                            )));
                        }
                        path.push(j);
                        j = p;
                    }
                }
            };
            // Compose back along the path: q_x = mx q_next + ox.
            for &x in path.iter().rev() {
                let (_, mx, ox) = direct[x].expect("on the path, a mimic joint");
                o = mx * o + ox;
                m *= mx;
                resolved[x] = Some((end, m, o));
            }
            resolved[start] = resolved[start].or(Some((end, m, o)));
        }
        let mut dof = vec![None; n];
        let mut next = 0;
        for j in 0..n {
            if direct[j].is_none() {
                dof[j] = Some(Dof(next));
                next += 1;
            }
        }
        let coordinates = (0..n)
            .map(|j| match direct[j] {
                None => Coordinate::Independent(dof[j].expect("numbered")),
                Some(_) => {
                    let (end, multiplier, offset) = resolved[j].expect("resolved");
                    Coordinate::Mimic { primary: dof[end].expect("a chain ends at an independent joint"), multiplier, offset }
                }
            })
            .collect();
        Ok(MimicMap::from_coordinates(coordinates))
    }
}

impl Body {

    fn new(name: &str, inertial: Inertial) -> Body {
        Body {
            name: name.to_string(),
            inertial,
            subtree_mass: 0.0,
            spatial: crate::spatial::SpatialInertia::default(),
            massless: true,
            has_rotational_inertia: false,
        }
    }

    fn finish(&mut self) {
        let i = &self.inertial;
        let c = i.com;
        self.spatial.mass = i.mass;
        self.spatial.first_moment = c * i.mass;
        // About the body origin: I_o = I_c + m [c]×ᵀ[c]× (RBDA eq 2.63).
        // A massless link may put its (meaningless) CoM anywhere: 0 × ∞ would be NaN.
        self.spatial.rotational =
            if i.mass == 0.0 { i.inertia } else { i.inertia + (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * i.mass };
        self.massless = i.is_massless();
        self.has_rotational_inertia = i.inertia != Matrix3::zeros();
        self.subtree_mass = i.mass;
    }
}
