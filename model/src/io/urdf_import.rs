//! A [`Robot`] from URDF text. The XML is read by quick-xml; of the URDF, only what the
//! engine uses is read — each link's `<inertial>`, each joint's type, links, origin, axis,
//! limits and `<mimic>` — strictly: a missing name or link, an unknown joint type, a
//! malformed or non-finite number there is refused with one line naming the element.
//! Everything else (visual and collision geometry, materials and textures, transmissions,
//! `<gazebo>` and other extensions, a joint's dynamics, calibration and safety controller)
//! is skipped unread, so no defect in it can refuse a robot whose kinematics and dynamics
//! are sound — urdfdom itself ignores a `<texture>` without a filename, for one.
//!
//! ```
//! use biped_model::urdf_import::robot_from_urdf;
//! let robot = robot_from_urdf(r#"<robot name="r">
//!   <material name="grey"><texture/></material>
//!   <link name="base"><inertial><mass value="2"/>
//!     <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>
//!     <visual><geometry><mesh filename="package://r/base.dae"/></geometry></visual></link>
//!   <link name="arm"><inertial><mass value="1"/>
//!     <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
//!   <joint name="shoulder" type="revolute"><parent link="base"/><child link="arm"/>
//!     <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="5" velocity="2"/></joint>
//!   <transmission name="t"><joint name="shoulder"/></transmission>
//!   <gazebo reference="arm"><material>Gazebo/Grey</material></gazebo>
//! </robot>"#).unwrap();
//! assert_eq!((robot.nv(), robot.total_mass), (1, 3.0));
//! assert!(robot.warnings.is_empty());
//! ```

use crate::error::Error;
use crate::multibody::robot::{ChildOrder, Inertial, JointLimits, JointSpec, JointType, MimicSpec, Robot, RobotBuilder};
use crate::spatial::transform::Transform;
use nalgebra::{Matrix3, Vector3};
use quick_xml::events::{BytesStart, Event};
use quick_xml::Reader;

/// One XML element: its name, attributes and child elements (text is not used by URDF's
/// parts the engine reads).
#[derive(Debug)]
struct Element {
    name: String,
    attributes: Vec<(String, String)>,
    children: Vec<Element>,
}

impl Element {
    fn attribute(&self, key: &str) -> Option<&str> {
        self.attributes.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
    }

    fn child(&self, name: &str) -> Option<&Element> {
        self.children.iter().find(|c| c.name == name)
    }

    fn children<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a Element> + 'a {
        self.children.iter().filter(move |c| c.name == name)
    }
}

fn line_of(text: &str, byte: u64) -> usize {
    let end = (byte as usize).min(text.len());
    text.as_bytes()[..end].iter().filter(|&&b| b == b'\n').count() + 1
}

fn xml_error(text: &str, byte: u64, what: impl std::fmt::Display) -> Error {
    Error::Config(format!("not a valid URDF: line {}: {}", line_of(text, byte), crate::error::short_quotes(&what.to_string())))
}

fn element(text: &str, reader: &Reader<&[u8]>, start: &BytesStart) -> Result<Element, Error> {
    let name = String::from_utf8_lossy(start.name().as_ref()).into_owned();
    let mut attributes = Vec::new();
    for a in start.attributes() {
        let a = a.map_err(|e| xml_error(text, reader.buffer_position(), format!("<{name}>: {e}")))?;
        let key = String::from_utf8_lossy(a.key.as_ref()).into_owned();
        let value = a.unescape_value().map_err(|e| xml_error(text, reader.buffer_position(), format!("<{name} {key}>: {e}")))?;
        attributes.push((key, value.into_owned()));
    }
    Ok(Element { name, attributes, children: Vec::new() })
}

/// The document's root element with its descendants.
fn parse_xml(text: &str) -> Result<Element, Error> {
    let mut reader = Reader::from_str(text);
    let mut stack: Vec<Element> = Vec::new();
    let mut root: Option<Element> = None;
    loop {
        let event = reader.read_event().map_err(|e| xml_error(text, reader.error_position(), e))?;
        let done = match event {
            Event::Start(s) => {
                stack.push(element(text, &reader, &s)?);
                None
            }
            Event::Empty(s) => Some(element(text, &reader, &s)?),
            Event::End(_) => Some(stack.pop().ok_or_else(|| xml_error(text, reader.buffer_position(), "a closing tag without its opening tag"))?),
            Event::Eof => break,
            _ => None,
        };
        if let Some(e) = done {
            match stack.last_mut() {
                Some(parent) => parent.children.push(e),
                None if root.is_none() => root = Some(e),
                None => return Err(xml_error(text, reader.buffer_position(), format!("a second root element <{}> (the document's root is <{}>)", e.name, root.as_ref().unwrap().name))),
            }
        }
    }
    if let Some(open) = stack.last() {
        return Err(xml_error(text, reader.buffer_position(), format!("<{}> is never closed", open.name)));
    }
    root.ok_or_else(|| Error::Config("not a valid URDF: no <robot> element".into()))
}

fn number(what: &str, text: &str) -> Result<f64, Error> {
    let v: f64 = text.trim().parse().map_err(|_| Error::Config(format!("{what}: {} is not a number", crate::error::quoted(text))))?;
    if !v.is_finite() {
        return Err(Error::Config(format!("{what}: must be a finite number (got {text})")));
    }
    Ok(v)
}

/// Three numbers; any problem is reported with the three as given (a NaN in an rpy is
/// the file's rpy, not the rotation matrix it would make).
fn triple(what: &str, text: &str) -> Result<[f64; 3], Error> {
    let bad = |why: &str| Error::Config(format!("{what}: {why} (got {})", crate::error::quoted(text)));
    let parts: Vec<&str> = text.split_whitespace().collect();
    if parts.len() != 3 {
        return Err(bad("expected 3 numbers"));
    }
    let mut v = [0.0f64; 3];
    for (x, p) in v.iter_mut().zip(&parts) {
        *x = p.parse::<f64>().map_err(|_| bad("expected 3 numbers"))?;
    }
    if !v.iter().all(|x| x.is_finite()) {
        return Err(bad("must be 3 finite numbers"));
    }
    Ok(v)
}

fn optional_number(what: &str, e: &Element, key: &str, default: f64) -> Result<f64, Error> {
    e.attribute(key).map_or(Ok(default), |t| number(&format!("{what} {key}"), t))
}

/// An `<origin xyz= rpy=>` (each defaults to zeros; no element: the identity).
fn origin(what: &str, e: Option<&Element>) -> Result<Transform, Error> {
    let Some(e) = e else { return Ok(Transform::IDENTITY) };
    let xyz = e.attribute("xyz").map_or(Ok([0.0; 3]), |t| triple(&format!("{what} origin xyz"), t))?;
    let rpy = e.attribute("rpy").map_or(Ok([0.0; 3]), |t| triple(&format!("{what} origin rpy"), t))?;
    Ok(Transform::from_xyz_rpy(xyz, rpy))
}

fn inertial(link: &str, e: Option<&Element>) -> Result<Inertial, Error> {
    let Some(e) = e else { return Ok(Inertial::default()) };
    let what = format!("link '{link}': inertial");
    let t = origin(&what, e.child("origin"))?;
    let mass = e.child("mass").ok_or_else(|| Error::Config(format!("{what}: no <mass> element")))?;
    let mass = number(&format!("{what} mass"), mass.attribute("value").ok_or_else(|| Error::Config(format!("{what}: <mass> has no value")))?)?;
    let n = e.child("inertia").ok_or_else(|| Error::Config(format!("{what}: no <inertia> element")))?;
    let mut k = [0.0; 6];
    for (v, key) in k.iter_mut().zip(["ixx", "ixy", "ixz", "iyy", "iyz", "izz"]) {
        let text = n.attribute(key).ok_or_else(|| Error::Config(format!("{what}: <inertia> has no {key}")))?;
        *v = number(&format!("{what} inertia {key}"), text)?;
    }
    let [ixx, ixy, ixz, iyy, iyz, izz] = k;
    let local = Matrix3::new(ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz);
    // The inertial frame may be rotated: carry the tensor into the link frame.
    let inertia = if t.rotation == Matrix3::identity() { local } else { t.rotation * local * t.rotation.transpose() };
    Ok(Inertial { mass, com: t.translation, inertia })
}

fn required<'a>(what: &str, e: &'a Element, key: &str) -> Result<&'a str, Error> {
    e.attribute(key).ok_or_else(|| Error::Config(format!("{what}: no {key} attribute")))
}

fn link_of(what: &str, e: &Element, role: &str) -> Result<String, Error> {
    let el = e.child(role).ok_or_else(|| Error::Config(format!("{what}: no <{role}> element")))?;
    Ok(required(&format!("{what} <{role}>"), el, "link")?.to_string())
}

struct Parsed {
    spec: JointSpec,
    floating: bool,
}

fn joint(e: &Element) -> Result<Parsed, Error> {
    let name = e.attribute("name").ok_or_else(|| Error::Config("a <joint> has no name attribute".into()))?;
    let what = format!("joint '{name}'");
    let t = required(&what, e, "type")?;
    let (kind, floating) = match t {
        "revolute" => (Some(JointType::Revolute), false),
        "continuous" => (Some(JointType::Continuous), false),
        "prismatic" => (Some(JointType::Prismatic), false),
        "fixed" => (None, false),
        "floating" => (None, true),
        "planar" => {
            return Err(Error::Config(format!(
                "{what}: type 'planar' is not supported (three coordinates in a plane; Pinocchio's JointModelPlanar): \
                 revolute, continuous, prismatic and fixed joints are, and a floating root"
            )))
        }
        other => return Err(Error::Config(format!("{what}: type '{other}' is not a URDF joint type (revolute, continuous, prismatic, fixed, floating, planar)"))),
    };
    let axis = match e.child("axis").and_then(|a| a.attribute("xyz")) {
        Some(text) => Vector3::from(triple(&format!("{what} axis xyz"), text)?),
        None => Vector3::x(),
    };
    let limits = match (kind, e.child("limit")) {
        (Some(JointType::Revolute) | Some(JointType::Prismatic), Some(l)) => {
            let w = format!("{what} limit");
            Some(JointLimits {
                lower: optional_number(&w, l, "lower", 0.0)?,
                upper: optional_number(&w, l, "upper", 0.0)?,
                effort: optional_number(&w, l, "effort", 0.0)?,
                velocity: optional_number(&w, l, "velocity", 0.0)?,
            })
        }
        (Some(JointType::Revolute) | Some(JointType::Prismatic), None) => Some(JointLimits { lower: 0.0, upper: 0.0, effort: 0.0, velocity: 0.0 }),
        _ => None,
    };
    let mimic = match e.child("mimic") {
        // A fixed joint has no coordinate to drive: its <mimic> is ignored (Talos's grippers).
        Some(_) if kind.is_none() => None,
        Some(m) => {
            let w = format!("{what} mimic");
            Some(MimicSpec {
                joint: required(&w, m, "joint")?.to_string(),
                multiplier: optional_number(&w, m, "multiplier", 1.0)?,
                offset: optional_number(&w, m, "offset", 0.0)?,
            })
        }
        None => None,
    };
    let spec = JointSpec {
        name: name.to_string(),
        kind,
        parent: link_of(&what, e, "parent")?,
        child: link_of(&what, e, "child")?,
        origin: origin(&what, e.child("origin"))?,
        axis,
        limits,
        mimic,
    };
    Ok(Parsed { spec, floating })
}

/// The robot of a URDF document.
pub fn robot_from_urdf(text: &str) -> Result<Robot, Error> {
    crate::io::description::check_xml_nesting(text)?;
    let doc = parse_xml(text)?;
    if doc.name != "robot" {
        return Err(Error::Config(format!("not a valid URDF: the root element is <{}>, not <robot>", doc.name)));
    }
    let name = doc.attribute("name").filter(|n| !n.is_empty()).unwrap_or("robot");
    let mut b = RobotBuilder::new(name);
    b.order = ChildOrder::JointName;
    for link in doc.children("link") {
        let name = link.attribute("name").ok_or_else(|| Error::Config("a <link> has no name attribute".into()))?;
        b.link(name, inertial(name, link.child("inertial"))?);
    }
    let mut floating = Vec::new();
    for j in doc.children("joint") {
        let parsed = joint(j)?;
        if parsed.floating {
            floating.push(parsed.spec);
        } else {
            b.joint(parsed.spec);
        }
    }
    let mut warnings = Vec::new();
    for spec in floating {
        warnings.push(free_flyer(&mut b, &spec)?);
    }
    let mut robot = b.build()?;
    robot.warnings.splice(0..0, warnings);
    Ok(robot)
}

/// A `floating` joint from a massless root link that carries nothing else (the usual
/// `world` → base of a mobile robot) is the free-flying root itself: its child becomes
/// the root, whose pose the floating-base algorithms take, and the world link is left
/// out. Anywhere else it is refused by name: the engine's joints have one coordinate.
fn free_flyer(b: &mut RobotBuilder, spec: &JointSpec) -> Result<String, Error> {
    let what = format!("joint '{}'", spec.name);
    let refuse = |why: &str| {
        Err(Error::Config(format!(
            "{what}: type 'floating' is supported only as the free-flying root (from a massless root link that carries nothing else); {why}"
        )))
    };
    let parent_has_parent = b.joints.iter().any(|j| j.child == spec.parent);
    if parent_has_parent {
        return refuse(&format!("its parent '{}' is not the root", spec.parent));
    }
    let Some(i) = b.links.iter().position(|(n, _)| *n == spec.parent) else {
        return Err(Error::Config(format!("{what}: parent link '{}' does not exist", spec.parent)));
    };
    if !b.links[i].1.is_massless() {
        return refuse(&format!("the root link '{}' has mass", spec.parent));
    }
    if b.joints.iter().any(|j| j.parent == spec.parent) {
        return refuse(&format!("the root link '{}' carries other joints", spec.parent));
    }
    b.links.remove(i);
    Ok(format!(
        "{what} (floating) makes '{}' the free-flying root; the massless link '{}' is left out (its pose is the floating base's)",
        spec.child, spec.parent
    ))
}

pub fn robot_from_urdf_file(path: &std::path::Path) -> Result<Robot, Error> {
    let text = crate::io::description::read_text_file(path)?;
    robot_from_urdf(&text).map_err(|e| Error::Config(format!("{}: {e}", path.display())))
}
