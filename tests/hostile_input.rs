//! Hostile input to the model, the CLI and the node: scaled base
//! quaternions, descriptions whose derived quantities overflow, names that are XML, and
//! config and ROS parameter files that are devices, pipes, huge or nested without end. Each is either
//! handled exactly or refused with one line naming what is wrong.

use biped_model::inverse_dynamics;
use biped_model::thesis::rnea::{self, DynamicsWorkspace};
use biped_model::urdf_import::robot_from_urdf;
use biped_model::{centre_of_mass, thesis::chain, kinematics, so3, BaseState, Data, JointVector, Kinematics, Model, RobotDescription};
use std::process::Command;

const THESIS: &str = include_str!("../config/thesis.yaml");
const BOLT: &str = include_str!("data/gold/urdf/bolt.urdf");
const S: f64 = std::f64::consts::FRAC_1_SQRT_2;

fn biped(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_biped")).args(args).output().expect("biped runs");
    (out.status.code().unwrap_or(-1), String::from_utf8(out.stdout).unwrap(), String::from_utf8(out.stderr).unwrap())
}

/// Exit 2, nothing on stdout, one line on stderr containing every needle.
fn refused(args: &[&str], needles: &[&str]) {
    let (code, out, err) = biped(args);
    assert_eq!(code, 2, "biped {args:?}: exit {code}, stderr {err}");
    assert!(out.is_empty(), "biped {args:?}: stdout {out}");
    assert_eq!(err.lines().count(), 1, "one line: {err}");
    assert!(err.len() < 400, "a short line: {err}");
    for n in needles {
        assert!(err.contains(n), "biped {args:?}: {err:?} should mention {n:?}");
    }
}

fn json_ok(args: &[&str]) -> serde_json::Value {
    let (code, out, err) = biped(args);
    assert_eq!(code, 0, "biped {args:?} failed: {err}");
    serde_json::from_str(&out).unwrap()
}

fn assert_rel(what: &str, got: &[f64], want: &[f64], rel: f64) {
    assert_eq!(got.len(), want.len(), "{what}");
    let scale = want.iter().fold(1.0f64, |m, v| m.max(v.abs()));
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((g - w).abs() <= rel * scale, "{what}[{i}]: {g} vs {w}");
    }
}

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("biped_hostile_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

// ---- item 4: the base quaternion's scale ----

/// The same rotation (90° about x) at scales whose squared norm overflows, underflows or
/// is merely small.
fn scaled_quaternions() -> Vec<[f64; 4]> {
    let mut out = Vec::new();
    for k in [1e200, 1e300, f64::MAX, 1e-7, 1e-200, 1e-310] {
        out.push([k, 0.0, 0.0, k]);
        out.push([-k, 0.0, 0.0, -k]); // −q is the same rotation
    }
    out.push([S * 1e-7, 0.0, 0.0, S * 1e-7]);
    out
}

#[test]
fn scaled_quaternions_give_the_unit_quaternions_rotation() {
    let unit = so3::matrix_from_xyzw(&[S, 0.0, 0.0, S]);
    // Computed by hand: Rx(90°).
    let want = nalgebra::Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0);
    assert!((unit - want).norm() < 1e-15);
    for q in scaled_quaternions() {
        let r = so3::matrix_from_xyzw(&q);
        assert!((r - want).norm() < 1e-15, "{q:?}: {r}");
        let n = so3::normalized_xyzw(&q).unwrap_or_else(|e| panic!("{q:?}: {e}"));
        let sign = n[3].signum();
        assert_rel(&format!("{q:?}"), &n.map(|v| v * sign), &[S, 0.0, 0.0, S], 1e-15);
    }
}

#[test]
fn quaternions_without_a_direction_are_refused() {
    for q in [[0.0; 4], [f64::NAN, 0.0, 0.0, 1.0], [0.0, f64::INFINITY, 0.0, 0.0], [0.0, 0.0, f64::NEG_INFINITY, f64::NAN]] {
        let err = so3::normalized_xyzw(&q).unwrap_err().to_string();
        assert!(err.contains("base orientation"), "{q:?}: {err}");
        assert!(biped_model::Transform::from_position_xyzw([0.0; 3], &q).is_err(), "{q:?}");
    }
    let t = biped_model::Transform::from_position_xyzw([1.0, 2.0, 3.0], &[1e300, 0.0, 0.0, 1e300]).unwrap();
    assert!((t.rotation - so3::matrix_from_xyzw(&[S, 0.0, 0.0, S])).norm() < 1e-15);
    assert!(biped_model::Transform::from_position_xyzw([f64::NAN, 0.0, 0.0], &[0.0, 0.0, 0.0, 1.0]).is_err());
}

#[test]
fn floating_torques_do_not_depend_on_the_quaternions_scale() {
    let model = Model::thesis();
    let mut ws = DynamicsWorkspace::new();
    let q = JointVector([0.3, -0.2, 0.5, 0.1, -0.4, 0.3, -0.6, 0.2]);
    let qd = JointVector([0.1, 0.2, -0.1, 0.3, 0.0, -0.2, 0.1, 0.4]);
    let qdd = JointVector([0.5, -0.3, 0.2, 0.1, 0.4, -0.1, 0.3, -0.2]);
    let base = |orientation| BaseState { orientation, velocity: [0.1, 0.2, 0.3, -0.1, 0.2, 0.1], acceleration: [0.3, -0.2, 0.1, 0.2, 0.1, -0.3], ..BaseState::default() };
    let (tau_u, wrench_u) = rnea::inverse_dynamics_floating(&model, &mut ws, &base([S, 0.0, 0.0, S]), &q, &qd, &qdd).unwrap();
    // The orientation matters here (gravity turns with the pelvis), so ignoring it would show.
    let (tau_i, _) = rnea::inverse_dynamics_floating(&model, &mut ws, &base([0.0, 0.0, 0.0, 1.0]), &q, &qd, &qdd).unwrap();
    assert!((tau_u.0.iter().zip(&tau_i.0)).any(|(a, b)| (a - b).abs() > 1e-3), "{tau_u:?} vs {tau_i:?}");

    let robot = robot_from_urdf(BOLT).unwrap();
    let mut data = Data::new(&robot);
    let n = robot.nq();
    let rq: Vec<f64> = (0..n).map(|i| 0.1 * i as f64 - 0.3).collect();
    let rqd: Vec<f64> = (0..n).map(|i| 0.05 * i as f64).collect();
    let rw_u = inverse_dynamics::rnea_floating(&robot, &mut data, &base([S, 0.0, 0.0, S]), &rq, &rqd, &rqd).unwrap();
    let rtau_u = data.tau.as_slice().to_vec();

    for o in scaled_quaternions() {
        let (tau, wrench) = rnea::inverse_dynamics_floating(&model, &mut ws, &base(o), &q, &qd, &qdd).unwrap_or_else(|e| panic!("{o:?}: {e}"));
        assert_rel(&format!("thesis tau {o:?}"), &tau.0, &tau_u.0, 1e-13);
        assert_rel(&format!("thesis wrench {o:?}"), &wrench, &wrench_u, 1e-13);
        let w = inverse_dynamics::rnea_floating(&robot, &mut data, &base(o), &rq, &rqd, &rqd).unwrap_or_else(|e| panic!("{o:?}: {e}"));
        assert_rel(&format!("bolt tau {o:?}"), data.tau.as_slice(), &rtau_u, 1e-13);
        assert_rel(&format!("bolt wrench {o:?}"), &w, &rw_u, 1e-13);
        let g = inverse_dynamics::gravity_torques_floating(&robot, &mut data, &base(o), &rq).unwrap();
        let gu = inverse_dynamics::gravity_torques_floating(&robot, &mut data, &base([S, 0.0, 0.0, S]), &rq).unwrap();
        assert_rel(&format!("bolt gravity wrench {o:?}"), &g, &gu, 1e-13);
    }
    for bad in [[0.0; 4], [-0.0, 0.0, 0.0, -0.0]] {
        let err = rnea::inverse_dynamics_floating(&model, &mut ws, &base(bad), &q, &qd, &qdd).unwrap_err().to_string();
        assert!(err.contains("base orientation") && err.contains("zero"), "{err}");
        let err = inverse_dynamics::rnea_floating(&robot, &mut data, &base(bad), &rq, &rqd, &rqd).unwrap_err().to_string();
        assert!(err.contains("base orientation") && err.contains("zero"), "{err}");
    }
    let err = rnea::inverse_dynamics_floating(&model, &mut ws, &base([f64::INFINITY, 0.0, 0.0, 1.0]), &q, &qd, &qdd).unwrap_err().to_string();
    assert!(err.contains("base orientation"), "{err}");
}

#[test]
fn cli_floating_torques_do_not_depend_on_the_quaternions_scale() {
    let bolt = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/gold/urdf/bolt.urdf");
    let unit = format!("0.1,0.2,0.3,{S:?},0,0,{S:?}");
    for config in [None, Some(bolt)] {
        let run = |pose: &str| {
            let mut args = vec!["torques", "--q", "0.3,-0.2,0.5,0.1,-0.4,0.3", "--floating", "--base-pose", pose, "--base-velocity", "0.1,0.2,0.3,-0.1,0.2,0.1"];
            match config {
                Some(c) => args.extend(["--config", c]),
                None => args[2] = "0.3,-0.2,0.5,0.1,-0.4,0.3,-0.6,0.2",
            }
            let out = json_ok(&args);
            let mut v: Vec<f64> = out["tau"].as_object().unwrap().values().map(|t| t.as_f64().unwrap()).collect();
            v.extend(out["base_wrench"].as_array().unwrap().iter().map(|t| t.as_f64().unwrap()));
            v
        };
        let want = run(&unit);
        let identity = run("0.1,0.2,0.3,0,0,0,1");
        assert!(want.iter().zip(&identity).any(|(a, b)| (a - b).abs() > 1e-3), "the orientation matters");
        for pose in ["0.1,0.2,0.3,1e200,0,0,1e200", "0.1,0.2,0.3,1e300,0,0,1e300", "0.1,0.2,0.3,1e-7,0,0,1e-7", "0.1,0.2,0.3,-1e-200,0,0,-1e-200"] {
            assert_rel(&format!("{config:?} {pose}"), &run(pose), &want, 1e-13);
        }
        let mut args = vec!["torques", "--q", "0,0,0,0,0,0,0,0", "--floating", "--base-pose", "0,0,0,0,0,0,0"];
        if let Some(c) = config {
            args.extend(["--config", c]);
            args[2] = "0,0,0,0,0,0";
        }
        refused(&args, &["base orientation", "zero"]);
    }
}

// ---- item 5: descriptions whose derived quantities overflow ----

fn edit(from: &str, to: &str) -> String {
    assert!(THESIS.contains(from), "{from} in thesis.yaml");
    THESIS.replacen(from, to, 1)
}

fn refuse_yaml(yaml: &str, needles: &[&str]) {
    let err = RobotDescription::from_yaml(yaml).expect_err("must be refused").to_string();
    assert_eq!(err.lines().count(), 1, "{err}");
    for n in needles {
        assert!(err.contains(n), "{err:?} should mention {n:?}");
    }
}

#[test]
fn descriptions_whose_sums_overflow_are_refused() {
    // Each value is finite; the total mass (1e308 + 2·1e308), the reach, m·reach,
    // I + m·reach² or g·m·reach is not (or passes the documented 1e300).
    refuse_yaml(&edit("masses: {pelvis: 1.0, thigh: 1.0,", "masses: {pelvis: 1e308, thigh: 1e308,"), &["masses", "total mass", "inf"]);
    refuse_yaml(&edit("thigh_length: 2.0", "thigh_length: 1e308").replacen("shank_length: 2.0", "shank_length: 1e308", 1), &["geometry", "inf"]);
    refuse_yaml(&edit("masses: {pelvis: 1.0,", "masses: {pelvis: 1e200,").replacen("thigh_length: 2.0", "thigh_length: 1e200", 1), &["masses", "geometry"]);
    refuse_yaml(&edit("masses: {pelvis: 1.0,", "masses: {pelvis: 1e150,").replacen("thigh_length: 2.0", "thigh_length: 1e100", 1), &["inertia"]);
    refuse_yaml(&format!("{THESIS}inertia:\n  thigh: {{ixx: 1e308, iyy: 1e308, izz: 1e308}}\n"), &["inertia", "inf"]);
    refuse_yaml(&edit("gravity: 9.80665", "gravity: 1e306").replacen("masses: {pelvis: 1.0,", "masses: {pelvis: 100.0,", 1), &["gravity"]);
    // Large but not overflowing: accepted, and its kinematics are finite.
    let big = edit("masses: {pelvis: 1.0,", "masses: {pelvis: 1e90,").replacen("thigh_length: 2.0", "thigh_length: 1e100", 1);
    let model = Model::from_yaml(&big).unwrap();
    let mut kin = Kinematics::new();
    chain::forward_kinematics(&model, &mut kin, &JointVector([0.3; 8]));
    assert!(kin.com.iter().all(|v| v.is_finite()), "{}", kin.com);
}

#[test]
fn cli_refuses_an_overflowing_description_instead_of_printing_null() {
    let path = tmp("heavy.yaml");
    std::fs::write(&path, edit("masses: {pelvis: 1.0, thigh: 1.0,", "masses: {pelvis: 1e308, thigh: 1e308,")).unwrap();
    let p = path.to_str().unwrap();
    refused(&["fk", "--q", "0,0,0,0,0,0,0,0", "--config", p], &["heavy.yaml", "masses", "total mass"]);
    refused(&["torques", "--q", "0,0,0,0,0,0,0,0", "--config", p], &["masses"]);
}

fn urdf_link(name: &str, mass: &str, xyz: &str, inertia: &str) -> String {
    format!(
        "<link name=\"{name}\"><inertial><origin xyz=\"{xyz}\"/><mass value=\"{mass}\"/>\
         <inertia ixx=\"{inertia}\" iyy=\"{inertia}\" izz=\"{inertia}\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/></inertial></link>"
    )
}

fn urdf_joint(name: &str, kind: &str, parent: &str, child: &str, xyz: &str) -> String {
    format!(
        "<joint name=\"{name}\" type=\"{kind}\"><parent link=\"{parent}\"/><child link=\"{child}\"/>\
         <origin xyz=\"{xyz}\"/><axis xyz=\"1 0 0\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint>"
    )
}

fn two_links(a: (&str, &str, &str), b: (&str, &str, &str), kind: &str, origin: &str) -> String {
    format!(
        "<robot name=\"r\">{}{}{}</robot>",
        urdf_link("a", a.0, a.1, a.2),
        urdf_link("b", b.0, b.1, b.2),
        urdf_joint("j", kind, "a", "b", origin)
    )
}

#[test]
fn urdfs_whose_sums_overflow_are_refused() {
    let cases: &[(String, &[&str])] = &[
        // m c overflows (the first moment), though m and c are finite.
        (two_links(("1e300", "1e10 0 0", "1"), ("1", "0 0 0", "1"), "revolute", "0 0 0"), &["link 'a'", "1e300"]),
        // I + m |c|² overflows.
        (two_links(("1e200", "1e60 0 0", "1"), ("1", "0 0 0", "1"), "revolute", "0 0 0"), &["link 'a'", "inertia"]),
        // Two fixed-merged inertias of 1e308 sum to infinity.
        (two_links(("1", "0 0 0", "6e299"), ("1", "0 0 0", "6e299"), "fixed", "0 0 0"), &["link 'b'", "merged into 'a'", "inertia"]),
        // The tree's reach: a chain of origins of 1e308.
        (format!(
            "<robot name=\"r\">{}{}{}{}{}</robot>",
            urdf_link("a", "1", "0 0 0", "1"), urdf_link("b", "1", "0 0 0", "1"), urdf_link("c", "1", "0 0 0", "1"),
            urdf_joint("j1", "revolute", "a", "b", "6e299 0 0"), urdf_joint("j2", "fixed", "b", "c", "6e299 0 0")
        ), &["joint 'j2'", "reach"]),
        // Masses whose total overflows.
        (two_links(("6e299", "0 0 0", "1"), ("6e299", "0 0 0", "1"), "revolute", "0 0 0"), &["total mass", "1.2e300"]),
        // One origin of 1e308 is refused on its own (any sum with it overflows).
        (two_links(("1", "0 0 0", "1"), ("1", "0 0 0", "1"), "revolute", "1e308 0 0"), &["joint 'j'", "reach", "1e308"]),
    ];
    for (urdf, needles) in cases {
        let err = robot_from_urdf(urdf).expect_err(urdf).to_string();
        assert_eq!(err.lines().count(), 1, "{err}");
        for n in *needles {
            assert!(err.contains(n), "{err:?} should mention {n:?}");
        }
    }
}

#[test]
fn outputs_that_overflow_are_errors_not_infinities() {
    // Two prismatic joints on one axis: each coordinate is finite, their sum is not.
    let urdf = format!(
        "<robot name=\"r\">{}{}{}{}{}</robot>",
        urdf_link("a", "1", "0 0 0", "1"), urdf_link("b", "1", "0 0 0", "1"), urdf_link("c", "1", "0 0 0", "1"),
        urdf_joint("p1", "prismatic", "a", "b", "0 0 0"), urdf_joint("p2", "prismatic", "b", "c", "0 0 0")
    );
    let robot = robot_from_urdf(&urdf).unwrap();
    let mut data = Data::new(&robot);
    let q = [1e308, 1e308];
    let err = kinematics::forward_kinematics(&robot, &mut data, &q).unwrap_err().to_string();
    assert!(err.contains("overflow"), "{err}");
    let base = biped_model::Transform::IDENTITY;
    assert!(kinematics::forward_kinematics_floating(&robot, &mut data, &base, &q).unwrap_err().to_string().contains("overflow"));
    assert!(centre_of_mass::com_jacobian(&robot, &mut data, &q).unwrap_err().to_string().contains("overflow"));
    assert!(biped_model::crba::crba(&robot, &mut data, &[1e200, 1e200]).unwrap_err().to_string().contains("overflow"));
    // A turn about a point pushed to infinity: the frame Jacobian's lever is not finite.
    let turned = format!(
        "<robot name=\"t\">{}{}{}{}{}{}{}</robot>",
        urdf_link("a", "1", "0 0 0", "1"), urdf_link("b", "1", "0 0 0", "1"), urdf_link("c", "1", "0 0 0", "1"),
        urdf_link("d", "1", "0 0 0", "1"),
        urdf_joint("p1", "prismatic", "a", "b", "0 0 0"), urdf_joint("p2", "prismatic", "b", "c", "0 0 0"),
        urdf_joint("r", "revolute", "c", "d", "0 1 0")
    );
    let turned = robot_from_urdf(&turned).unwrap();
    let mut turned_data = Data::new(&turned);
    let d = turned.frame("d").unwrap();
    use biped_model::frame_jacobian::{frame_jacobian, frame_jacobian_floating, Reference};
    for reference in Reference::ALL {
        let err = frame_jacobian(&turned, &mut turned_data, d, reference, &[1e308, 1e308, 0.3]).unwrap_err().to_string();
        assert!(err.starts_with("frame Jacobian[") && err.contains("overflows"), "{err}");
        let err = frame_jacobian_floating(&turned, &mut turned_data, &base, d, reference, &[1e308, 1e308, 0.3]).unwrap_err();
        assert!(err.to_string().contains("overflows"), "{err}");
        // and at ordinary values the same robot is served
        frame_jacobian(&turned, &mut turned_data, d, reference, &[0.5, 0.25, 0.3]).unwrap();
        assert!(turned_data.frame_jacobian.iter().all(|v| v.is_finite()));
    }
    // A finite Jacobian times a huge velocity.
    let lever = robot_from_urdf(&two_links(("1", "0 0 0", "1"), ("1", "0 10 0", "1"), "revolute", "0 0 0")).unwrap();
    let mut lever_data = Data::new(&lever);
    let v = centre_of_mass::com_velocity(&lever, &mut lever_data, &[0.0], &[2.0]).unwrap();
    // ċ = ω × (m_b c_b) / M = 2 x̂ × 10 ŷ / 2.
    assert!((v - nalgebra::Vector3::new(0.0, 0.0, 10.0)).norm() < 1e-14, "{v}");
    let err = centre_of_mass::com_velocity(&lever, &mut lever_data, &[0.0], &[1e308]).unwrap_err().to_string();
    assert!(err.contains("CoM velocity") && err.contains("overflow"), "{err}");
    // The same robot at ordinary values is fine.
    kinematics::forward_kinematics(&robot, &mut data, &[0.5, -0.25]).unwrap();
    assert!((data.com.x - (0.5 + 0.25) / 3.0).abs() < 1e-15, "{}", data.com);

    let path = tmp("prismatic.urdf");
    std::fs::write(&path, &urdf).unwrap();
    refused(&["fk", "--config", path.to_str().unwrap(), "--q", "p1=1e308,p2=1e308"], &["overflow"]);
}

// ---- item 7: names that are XML ----

#[test]
fn urdf_of_names_with_xml_metacharacters_reads_back_exactly() {
    let names = ["a\"b", "c<d", "e&f", "g-->h", "i'j", "k>l", "m---n", "&lt;", "o]]>p", "q--", "-r"];
    let robot_name = "robot \"<&'-->--- &amp;";
    let joints = names[..8].iter().map(|n| format!("'{}'", n.replace('\'', "''"))).collect::<Vec<_>>().join(", ");
    let yaml = edit("name: thesis_biped", &format!("name: '{}'", robot_name.replace('\'', "''")))
        .replacen(
            "joints: [right_hip_pitch, right_hip_roll, right_knee, right_ankle,\n         left_hip_pitch, left_hip_roll, left_knee, left_ankle]",
            &format!("joints: [{joints}]"),
            1,
        );
    let model = Model::from_yaml(&yaml).unwrap();
    assert_eq!(model.description.name, robot_name);
    assert_eq!(model.joint_names(), &names[..8]);
    for (prefix, root) in [("", "pelvis"), ("p\"<&>-", "base&\"'")] {
        let text = biped_model::io::urdf_export::urdf(&model, prefix, root);
        let parsed = urdf_rs::read_from_string(&text).unwrap_or_else(|e| panic!("{e}:\n{text}"));
        assert_eq!(parsed.name, robot_name);
        let revolute: Vec<&str> = parsed.joints.iter().filter(|j| matches!(j.joint_type, urdf_rs::JointType::Revolute)).map(|j| j.name.as_str()).collect();
        let mut want: Vec<&str> = names[..8].to_vec();
        let mut got = revolute.clone();
        want.sort();
        got.sort();
        assert_eq!(got, want);
        assert!(parsed.links.iter().any(|l| l.name == format!("{prefix}{root}")), "root link {prefix}{root}");
        assert!(parsed.links.iter().all(|l| l.name.starts_with(prefix)));
        // The model's own importer reads the same names, in θ order after its own sort.
        let back = robot_from_urdf(&text).unwrap();
        let mut imported: Vec<&str> = back.joint_names().collect();
        imported.sort();
        assert_eq!(imported, want);
        assert_eq!(back.name, robot_name);
        assert_eq!(back.root_link(), format!("{prefix}{root}"));
    }
    // The comment naming the robot stays a well-formed comment whatever the name.
    let text = biped_model::io::urdf_export::urdf(&model, "", "pelvis");
    let comment = text.lines().find(|l| l.starts_with("<!--")).unwrap();
    assert!(!comment["<!--".len()..comment.len() - "-->".len()].contains("--"), "{comment}");
}

#[test]
fn names_with_control_characters_are_refused() {
    let yaml = edit("right_knee, right_ankle,", "\"right\\u0001knee\", right_ankle,");
    refuse_yaml(&yaml, &["joints[2]", "control character"]);
    refuse_yaml(&edit("name: thesis_biped", "name: \"bad\\u0000name\""), &["name", "control character"]);
}

// ---- item 8: config files of any size and kind ----

#[test]
fn devices_pipes_and_huge_files_are_refused_at_once() {
    refused(&["config", "--config", "/dev/zero"], &["/dev/zero", "not a regular file"]);
    refused(&["info", "--config", "/dev/zero"], &["/dev/zero", "not a regular file"]);
    let fifo = tmp("robot.fifo");
    let _ = std::fs::remove_file(&fifo);
    let status = Command::new("mkfifo").arg(&fifo).status().expect("mkfifo runs");
    assert!(status.success());
    // Nobody writes to the FIFO: opening it for reading would block for ever.
    refused(&["config", "--config", fifo.to_str().unwrap()], &["robot.fifo", "not a regular file"]);
    let fifo_urdf = tmp("robot_fifo.urdf");
    let _ = std::fs::remove_file(&fifo_urdf);
    assert!(Command::new("mkfifo").arg(&fifo_urdf).status().unwrap().success());
    refused(&["info", "--config", fifo_urdf.to_str().unwrap()], &["robot_fifo.urdf", "not a regular file"]);
    let huge = tmp("huge.yaml");
    let mut text = THESIS.to_string();
    text.push_str(&"# padding\n".repeat(17 * 1024 * 1024 / 10 + 1));
    assert!(text.len() > 17 * 1024 * 1024);
    std::fs::write(&huge, &text).unwrap();
    refused(&["config", "--config", huge.to_str().unwrap()], &["huge.yaml", "maximum of 16777216"]);
    assert!(Model::from_file(&huge).unwrap_err().to_string().contains("maximum"));
    std::fs::remove_file(&huge).unwrap();
}

#[test]
fn deeply_nested_yaml_is_refused_before_parsing() {
    for (what, text) in [
        ("flow sequences", "[".repeat(100_000)),
        ("flow mappings", "{a: ".repeat(100_000)),
        ("block sequences", format!("{}x\n", "- ".repeat(100_000))),
        ("indented mappings", (0..3000).map(|i| format!("{}k{i}:\n", " ".repeat(i))).collect()),
        ("flow after a block", format!("geometry:\n  a:\n    b: {}\n", "[".repeat(1000))),
    ] {
        let err = RobotDescription::from_yaml(&text).expect_err(what).to_string();
        assert!(err.contains("nested deeper than 64"), "{what}: {err}");
        assert_eq!(err.lines().count(), 1);
    }
    let deep = tmp("deep.yaml");
    std::fs::write(&deep, "[".repeat(100_000)).unwrap();
    refused(&["config", "--config", deep.to_str().unwrap()], &["deep.yaml", "nested deeper than 64"]);
    // Brackets in quotes and comments, and 64 real levels, are no reason to refuse.
    let fine = format!("{}\n# [[[[ ]]]] {}\n", THESIS.replacen("name: thesis_biped", "name: \"[[[{{{ ]]] \\\" [[\"", 1), "[".repeat(40));
    assert_eq!(RobotDescription::from_yaml(&fine).unwrap().name, "[[[{{{ ]]] \" [[");
    let nested_ok = format!("{}{}", "[".repeat(63), "]".repeat(63));
    let err = RobotDescription::from_yaml(&nested_ok).unwrap_err().to_string();
    assert!(!err.contains("nested"), "{err}");
}

#[test]
fn deeply_nested_urdf_is_refused_before_parsing() {
    let n = 100_000;
    let text = format!("<robot name=\"r\"><link name=\"l\">{}{}</link></robot>", "<a>".repeat(n), "</a>".repeat(n));
    let err = robot_from_urdf(&text).unwrap_err().to_string();
    assert!(err.contains("nested deeper than 64"), "{err}");
    let path = tmp("deep.urdf");
    std::fs::write(&path, &text).unwrap();
    refused(&["info", "--config", path.to_str().unwrap()], &["deep.urdf", "nested deeper than 64"]);
    // Read as YAML (`config` takes YAML only): the file is said to be no description, none
    // of its text quoted.
    refused(&["config", "--config", path.to_str().unwrap()], &["deep.urdf", "not a mapping of description keys"]);
    // Markup that only looks deep (comments, CDATA, attribute values, self-closing tags) is not.
    let looks_deep = format!(
        "<?xml version=\"1.0\"?><!-- {} --><robot name=\"a&lt;b>\"><link name=\"l\"><inertial><mass value=\"1\"/><inertia ixx=\"1\" iyy=\"1\" izz=\"1\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/></inertial>{}<![CDATA[{}]]></link></robot>",
        "<a>".repeat(200), "<a/>".repeat(200), "<a>".repeat(200)
    );
    let robot = robot_from_urdf(&looks_deep).unwrap();
    assert_eq!(robot.name, "a<b>");
}

// ---- item 8: ROS parameter files of any size and kind ----

/// The node on a parameter file, with `ROS_DOMAIN_ID` invalid: the domain is read after
/// the parameters (and their warnings) and before any DDS entity exists, so a file that
/// is accepted ends in that error instead of a node on the network. A virtual memory
/// limit keeps a binary that reads /dev/zero to the end from taking the machine with it,
/// and a generous deadline turns a hang (a FIFO nobody writes) into a failure.
fn node_on_params_file(file: &str) -> (i32, String) {
    use std::io::Read;
    let mut child = Command::new("sh")
        .args(["-c", "ulimit -v 4000000; exec \"$0\" \"$@\""])
        .arg(env!("CARGO_BIN_EXE_biped_dynamics_node"))
        .args(["--ros-args", "--params-file", file])
        .env("ROS_DOMAIN_ID", "not_a_domain")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("the node runs");
    let mut stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        stderr.read_to_string(&mut s).map(|_| s)
    });
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if std::time::Instant::now() > deadline {
            child.kill().unwrap();
            child.wait().unwrap();
            panic!("the node on --params-file {file} did not exit within 60 s");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let err = reader.join().unwrap().unwrap_or_else(|e| format!("stderr not UTF-8: {e}"));
    (status.code().unwrap_or(-1), err)
}

/// Exit 2 before anything else, with one FATAL line containing every needle.
fn params_file_refused(file: &str, needles: &[&str]) {
    let (code, err) = node_on_params_file(file);
    assert_eq!(code, 2, "--params-file {file}: exit {code}, stderr {:.2000}", err);
    assert_eq!(err.lines().count(), 1, "one line: {:.2000}", err);
    assert!(err.starts_with("[FATAL]") && err.len() < 400, "{:.2000}", err);
    for n in needles {
        assert!(err.contains(n), "--params-file {file}: {err:?} should mention {n:?}");
    }
}

#[test]
fn params_files_that_are_devices_pipes_huge_or_deep_are_refused_at_once() {
    params_file_refused("/dev/zero", &["/dev/zero", "not a regular file"]);
    let fifo = tmp("params.fifo");
    let _ = std::fs::remove_file(&fifo);
    assert!(Command::new("mkfifo").arg(&fifo).status().expect("mkfifo runs").success());
    params_file_refused(fifo.to_str().unwrap(), &["params.fifo", "not a regular file"]);
    // 100 MB: a valid section, then comments.
    let huge = tmp("huge_params.yaml");
    let mut text = "/**:\n  ros__parameters:\n    pivot: toe\n".to_string();
    text.push_str(&"# padding\n".repeat(10_000_000));
    std::fs::write(&huge, &text).unwrap();
    drop(text);
    params_file_refused(huge.to_str().unwrap(), &["huge_params.yaml", &format!("maximum of {}", 32 << 20)]);
    std::fs::remove_file(&huge).unwrap();
    for (name, text) in [
        ("deep_flow.yaml", format!("/**:\n  ros__parameters:\n    a: {}\n", "[".repeat(100_000))),
        ("deep_block.yaml", format!("/**:\n  ros__parameters:\n{}", (0..3000).map(|i| format!("{}k{i}:\n", " ".repeat(i + 4))).collect::<String>())),
    ] {
        let path = tmp(name);
        std::fs::write(&path, text).unwrap();
        params_file_refused(path.to_str().unwrap(), &[name, "nested deeper than 64"]);
    }
    // A FIFO named like a URDF, as the node's config_file: refused, not waited on.
    let fifo_urdf = tmp("node_fifo.urdf");
    let _ = std::fs::remove_file(&fifo_urdf);
    assert!(Command::new("mkfifo").arg(&fifo_urdf).status().unwrap().success());
    let names_it = tmp("config_fifo.yaml");
    std::fs::write(&names_it, format!("/**:\n  ros__parameters:\n    config_file: {}\n", fifo_urdf.display())).unwrap();
    params_file_refused(names_it.to_str().unwrap(), &["config_file", "node_fifo.urdf", "not a regular file"]);
    // 64 levels of parameter namespaces and brackets in quotes are a valid file: refused
    // only for the domain, after the parameters were read.
    let nested_ok = tmp("nested_ok.yaml");
    let mut ok = "/**:\n  ros__parameters:\n    note: \"[[[[{{{{\"\n".to_string();
    for i in 0..60 {
        ok.push_str(&format!("{}n{i}:\n", " ".repeat(4 + 2 * i)));
    }
    ok.push_str(&format!("{}leaf: 1\n", " ".repeat(4 + 2 * 60)));
    std::fs::write(&nested_ok, ok).unwrap();
    let (code, err) = node_on_params_file(nested_ok.to_str().unwrap());
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("ROS_DOMAIN_ID") && !err.contains("nested"), "{err}");
}

#[test]
fn many_unknown_parameters_make_one_warning_line() {
    let n = 100_000;
    let path = tmp("unknown_params.yaml");
    let mut text = "/**:\n  ros__parameters:\n    pivot: toe\n".to_string();
    for i in 0..n {
        text.push_str(&format!("    unknown_{i}: {i}\n"));
    }
    std::fs::write(&path, text).unwrap();
    let (code, err) = node_on_params_file(path.to_str().unwrap());
    // Accepted: the node went on to read the (invalid) domain.
    assert_eq!(code, 1, "{:.2000}", err);
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 2, "one warning and the domain error: {:.2000}", err);
    assert!(lines[0].starts_with("[WARN]"), "{}", lines[0]);
    assert!(
        lines[0].contains(&format!("ignoring {n} unknown parameters: 'unknown_0', 'unknown_1'"))
            && lines[0].contains(&format!("and {} more", n - 10))
            && lines[0].contains("known: config_file"),
        "{}",
        lines[0]
    );
    assert!(lines[1].starts_with("[FATAL]") && lines[1].contains("ROS_DOMAIN_ID"), "{}", lines[1]);
}
