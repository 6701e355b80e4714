//! A [`Robot`] from URDF text, parsed by urdf-rs (the XML is not ours to parse). What the
//! engine cannot model is refused with one line naming the element.

use crate::error::Error;
use crate::robot::{ChildOrder, Inertial, JointLimits, JointSpec, JointType, Robot, RobotBuilder};
use crate::transform::Transform;
use nalgebra::{Matrix3, Vector3};

/// The robot of a URDF document.
pub fn robot_from_urdf(text: &str) -> Result<Robot, Error> {
    crate::description::check_xml_nesting(text)?;
    let urdf = urdf_rs::read_from_string(text).map_err(|e| Error::Config(format!("not a valid URDF: {}", crate::error::short_quotes(&e.to_string()))))?;
    let name = if urdf.name.is_empty() { "robot".to_string() } else { urdf.name.clone() };
    let mut b = RobotBuilder::new(&name);
    b.order = ChildOrder::JointName;
    for link in &urdf.links {
        let i = &link.inertial;
        let t = origin(&format!("link '{}': inertial origin", link.name), &i.origin)?;
        let n = &i.inertia;
        let local = Matrix3::new(n.ixx, n.ixy, n.ixz, n.ixy, n.iyy, n.iyz, n.ixz, n.iyz, n.izz);
        // The inertial frame may be rotated: carry the tensor into the link frame.
        let inertia = if t.rotation == Matrix3::identity() { local } else { t.rotation * local * t.rotation.transpose() };
        b.link(&link.name, Inertial { mass: i.mass.value, com: t.translation, inertia });
    }
    for j in &urdf.joints {
        let what = format!("joint '{}'", j.name);
        if j.mimic.is_some() {
            return Err(Error::Config(format!(
                "{what}: mimic joints are not supported (make it an independent joint, or fixed)"
            )));
        }
        let kind = match &j.joint_type {
            urdf_rs::JointType::Revolute => Some(JointType::Revolute),
            urdf_rs::JointType::Continuous => Some(JointType::Continuous),
            urdf_rs::JointType::Prismatic => Some(JointType::Prismatic),
            urdf_rs::JointType::Fixed => None,
            other => {
                let t = format!("{other:?}").to_lowercase();
                return Err(Error::Config(format!(
                    "{what}: type '{t}' is not supported (revolute, continuous, prismatic and fixed are; a floating base is the root itself)"
                )));
            }
        };
        let limits = match kind {
            Some(JointType::Revolute) | Some(JointType::Prismatic) => {
                let l = &j.limit;
                Some(JointLimits { lower: l.lower, upper: l.upper, effort: l.effort, velocity: l.velocity })
            }
            _ => None,
        };
        b.joint(JointSpec {
            name: j.name.clone(),
            kind,
            parent: j.parent.link.clone(),
            child: j.child.link.clone(),
            origin: origin(&format!("{what} origin"), &j.origin)?,
            axis: Vector3::from(j.axis.xyz.0),
            limits,
        });
    }
    b.build()
}

pub fn robot_from_urdf_file(path: &std::path::Path) -> Result<Robot, Error> {
    let text = crate::description::read_text_file(path)?;
    robot_from_urdf(&text).map_err(|e| Error::Config(format!("{}: {e}", path.display())))
}

/// A URDF `<origin>` as a transform; a non-finite value is reported as the file gives it
/// (three rpy angles), not as the rotation matrix they would make.
fn origin(what: &str, pose: &urdf_rs::Pose) -> Result<Transform, Error> {
    for (part, v) in [("xyz", pose.xyz.0), ("rpy", pose.rpy.0)] {
        if !v.iter().all(|x| x.is_finite()) {
            return Err(Error::Config(format!("{what} {part}: must be finite numbers (got {v:?})")));
        }
    }
    Ok(Transform::from_xyz_rpy(pose.xyz.0, pose.rpy.0))
}
