//! The URDF, read back by an independent parser (urdf-rs), gives the model's link poses
//! and CoM; the SVG pictures draw the model's points where the model puts them.

mod common;

use biped_model::thesis::frames::{FramePose, NUM_FRAMES};
use biped_model::thesis::pendulum::{robot_pendulum, Pivot, Stance};
use biped_model::thesis::render::{svg, View};
use biped_model::{thesis::chain, so3, Kinematics, LegPoint, Model, Side};
use nalgebra::{Matrix3, Vector3};
use std::collections::HashMap;

fn models() -> Vec<Model> {
    vec![Model::thesis(), Model::from_file(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/small_biped.yaml"))).unwrap()]
}

fn rpy(r: &[f64; 3]) -> Matrix3<f64> {
    so3::rodrigues(&Vector3::z(), r[2]) * so3::rodrigues(&Vector3::y(), r[1]) * so3::rodrigues(&Vector3::x(), r[0])
}

/// Forward kinematics of a parsed URDF: link name → pose in the root link's frame.
fn urdf_fk(robot: &urdf_rs::Robot, angle_of: &dyn Fn(&str) -> f64) -> HashMap<String, FramePose> {
    let mut poses = HashMap::new();
    let children: Vec<&str> = robot.joints.iter().map(|j| j.child.link.as_str()).collect();
    let root = robot.links.iter().find(|l| !children.contains(&l.name.as_str())).expect("a root link");
    poses.insert(root.name.clone(), FramePose::default());
    while poses.len() < robot.links.len() {
        for j in &robot.joints {
            if poses.contains_key(&j.child.link) {
                continue;
            }
            let Some(parent) = poses.get(&j.parent.link).copied() else { continue };
            let origin = Vector3::from(*j.origin.xyz);
            let mut rotation = rpy(&j.origin.rpy);
            if matches!(j.joint_type, urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous) {
                rotation *= so3::rodrigues(&Vector3::from(*j.axis.xyz).normalize(), angle_of(&j.name));
            }
            poses.insert(
                j.child.link.clone(),
                FramePose { rotation: parent.rotation * rotation, translation: parent.rotation * origin + parent.translation },
            );
        }
    }
    poses
}

#[test]
fn urdf_parsed_independently_gives_the_model_poses_and_com() {
    let mut rng = common::Rng(77);
    for model in models() {
        let text = biped_model::io::urdf_export::urdf(&model, "", "pelvis");
        let robot = urdf_rs::read_from_string(&text).expect("urdf-rs parses our URDF");
        assert_eq!(robot.name, model.description.name);
        let tree = model.frame_tree();
        assert_eq!(robot.links.len(), NUM_FRAMES);
        for frame in &tree.frames {
            assert!(robot.links.iter().any(|l| l.name == frame.name), "link {}", frame.name);
        }
        let revolute: Vec<&str> = robot.joints.iter().filter(|j| matches!(j.joint_type, urdf_rs::JointType::Revolute)).map(|j| j.name.as_str()).collect();
        assert_eq!(revolute.len(), 8);
        for name in model.joint_names() {
            assert!(revolute.contains(&name.as_str()), "joint {name}");
        }
        let limits = model.description.joint_limits.clone().unwrap_or_default();
        let knee = robot.joints.iter().find(|j| j.name == model.joint_names()[2]).unwrap();
        assert_eq!([knee.limit.lower, knee.limit.upper], limits.knee);
        for _ in 0..20 {
            let q = rng.joints(1.5);
            let mut kin = Kinematics::new();
            chain::forward_kinematics(&model, &mut kin, &q);
            let mut ours = [FramePose::default(); NUM_FRAMES];
            chain::frame_poses(&kin, &mut ours);
            let poses = urdf_fk(&robot, &|name| q[model.joint_index(name).expect("a configured joint")]);
            for (i, frame) in tree.frames.iter().enumerate() {
                let p = poses[&frame.name];
                assert!((p.translation - ours[i].translation).norm() < 1e-12, "{} position", frame.name);
                assert!((p.rotation - ours[i].rotation).norm() < 1e-12, "{} rotation", frame.name);
            }
            let toe = poses["right_toe"].translation;
            assert!((toe - kin.point(Side::Right, LegPoint::Toe)).norm() < 1e-12);
            // The CoM from the URDF's inertials.
            let (mut total, mut weighted) = (0.0, Vector3::zeros());
            for link in &robot.links {
                let m = link.inertial.mass.value;
                let pose = poses[&link.name];
                weighted += (pose.rotation * Vector3::from(*link.inertial.origin.xyz) + pose.translation) * m;
                total += m;
            }
            assert!((total - model.total_mass()).abs() < 1e-12);
            assert!((weighted / total - kin.com).norm() < 1e-12);
        }
        let prefixed = urdf_rs::read_from_string(&biped_model::io::urdf_export::urdf(&model, "robot1/", "base_link")).unwrap();
        assert!(prefixed.links.iter().all(|l| l.name.starts_with("robot1/")));
        assert_eq!(prefixed.links[0].name, "robot1/base_link");
        assert_eq!(prefixed.links[0].inertial.mass.value, model.description.masses.pelvis);
        let from_root: Vec<&str> = prefixed.joints.iter().filter(|j| j.parent.link == "robot1/base_link").map(|j| j.name.as_str()).collect();
        assert_eq!(from_root, [model.joint_name(0), model.joint_name(4)]);
        // Names are escaped, so any prefix still gives well-formed XML.
        assert!(urdf_rs::read_from_string(&biped_model::io::urdf_export::urdf(&model, "a<&\"b/", "pelvis")).is_ok());
    }
}

fn attr(element: &str, name: &str) -> f64 {
    let key = format!(" {name}=\"");
    let start = element.find(&key).unwrap_or_else(|| panic!("{name} in {element}")) + key.len();
    let end = element[start..].find('"').unwrap() + start;
    element[start..end].parse().unwrap()
}

fn element<'a>(svg: &'a str, id: &str) -> &'a str {
    let start = svg.find(&format!("id=\"{id}\"")).unwrap_or_else(|| panic!("element {id}"));
    let open = svg[..start].rfind('<').unwrap();
    let close = svg[start..].find('>').unwrap() + start;
    &svg[open..=close]
}

#[test]
fn pictures_draw_the_model_geometry() {
    // The thesis's figures 18–21 poses: standing, a leg forward, knees bent, a side step.
    let poses = [
        [0.0; 8],
        [0.6, 0.0, -0.9, 0.3, -0.3, 0.0, 0.0, 0.3],
        [0.3, 0.2, -1.0, 0.7, 0.3, -0.2, -1.0, 0.7],
        [0.0, 0.4, 0.0, 0.0, 0.0, 0.1, 0.0, 0.0],
    ];
    for model in models() {
        for q in poses {
            let q = biped_model::JointVector(q);
            let mut kin = Kinematics::new();
            chain::forward_kinematics(&model, &mut kin, &q);
            let pendulum = robot_pendulum(&kin, Stance::Auto, Pivot::FootCentre).unwrap();
            let picture = svg(&kin, Some(&pendulum), "test");
            for view in [View::Front, View::Side] {
                let g = element(&picture, view.name());
                let (scale, ox, oy) = (attr(g, "data-scale"), attr(g, "data-origin-x"), attr(g, "data-origin-y"));
                let back = |e: &str, x: &str, y: &str| ((attr(e, x) - ox) / scale, (oy - attr(e, y)) / scale);
                let tol = 1e-3 / scale + 1e-9;
                let check = |what: &str, (u, z): (f64, f64), p: &Vector3<f64>| {
                    assert!((u - view.horizontal(p)).abs() < tol && (z - p.z).abs() < tol, "{} {what}: drawn ({u}, {z}), model {p:?}", view.name());
                };
                for side in Side::BOTH {
                    for point in LegPoint::ALL {
                        let e = element(&picture, &format!("{}-{}_{}", view.name(), side.name(), point.name()));
                        check(point.name(), back(e, "cx", "cy"), &kin.point(side, point));
                    }
                    let e = element(&picture, &format!("{}-{}_shank", view.name(), side.name()));
                    check("shank start", back(e, "x1", "y1"), &kin.point(side, LegPoint::Knee));
                    check("shank end", back(e, "x2", "y2"), &kin.point(side, LegPoint::Ankle));
                }
                let com = element(&picture, &format!("{}-com", view.name()));
                assert!(com.contains("fill=\"red\""));
                check("com", back(com, "cx", "cy"), &kin.com);
                check("pivot", back(element(&picture, &format!("{}-pivot", view.name())), "data-cx", "data-cy"), &pendulum.pivot);
            }
        }
    }
}

#[test]
fn render_command_writes_the_file() {
    let path = std::env::temp_dir().join(format!("biped_render_{}.svg", std::process::id()));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_biped"))
        .args(["render", "--q", "0.3,0,-0.6,0.3,0,0,0,0", "-o", path.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.starts_with("<svg") && text.contains("front-com") && text.contains("side-right_knee"));
    let _ = std::fs::remove_file(path);
}
