//! What the URDF import accepts and refuses, on small hand-written URDFs: lenient on
//! the parts the engine does not use (a texture without a filename, transmissions,
//! `<gazebo>`, broken visual geometry), a physically impossible inertia kept with one
//! warning, mimic tags that name no joint or sit on a fixed joint, floating and planar
//! joints; and a real defect refused with one line (CLI: exit 2).

use biped_model::urdf_import::robot_from_urdf;
use biped_model::{inverse_dynamics, kinematics, Data};
use std::process::Command;

const INERTIA: &str = r#"<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>"#;

fn link(name: &str, extra: &str) -> String {
    format!(r#"<link name="{name}"><inertial><mass value="1"/>{INERTIA}</inertial>{extra}</link>"#)
}

fn revolute(name: &str, parent: &str, child: &str, extra: &str) -> String {
    format!(
        r#"<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/><origin xyz="0 0 0.5"/>
           <axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="10" velocity="3"/>{extra}</joint>"#
    )
}

/// base → a (j1) → b (j2), plus `extra` inside <robot>.
fn three_links(j2_extra: &str, extra: &str) -> String {
    format!(
        "<robot name=\"small\">{}{}{}{}{}{extra}</robot>",
        link("base", ""),
        link("a", ""),
        link("b", ""),
        revolute("j1", "base", "a", ""),
        revolute("j2", "a", "b", j2_extra)
    )
}

fn biped(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_biped")).args(args).output().expect("biped runs");
    (out.status.code().unwrap_or(-1), String::from_utf8(out.stdout).unwrap(), String::from_utf8(out.stderr).unwrap())
}

fn write(name: &str, text: &str) -> String {
    let dir = std::env::temp_dir().join(format!("biped_urdf_lenient_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_string()
}

#[test]
fn parts_the_engine_does_not_use_never_refuse_a_robot() {
    let visual = r#"<visual><origin xyz="0 0 0"/><geometry><mesh/></geometry><material name="m"><texture/></material></visual>
                    <visual><geometry/></visual><collision><geometry><box size="1 2"/></geometry></collision>"#;
    let extras = r#"<material name="grey"><color rgba="0.5 0.5"/><texture/></material>
        <transmission name="t1"><type>transmission_interface/SimpleTransmission</type>
          <joint name="j1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
          <actuator name="m1"><mechanicalReduction>50</mechanicalReduction></actuator></transmission>
        <gazebo reference="a"><material>Gazebo/Grey</material><mu1>0.9</mu1></gazebo>
        <gazebo><plugin name="p" filename="libp.so"><robotNamespace>/x</robotNamespace></plugin></gazebo>
        <ros2_control name="hw" type="system"><joint name="j1"><command_interface name="effort"/></joint></ros2_control>"#;
    let lenient = format!(
        "<?xml version=\"1.0\"?>\n<!-- a comment --><robot name=\"small\" xmlns:xacro=\"http://www.ros.org/wiki/xacro\">{}{}{}{}{}{extras}</robot>",
        link("base", visual),
        link("a", visual),
        link("b", ""),
        revolute("j1", "base", "a", r#"<dynamics damping="0.1" friction="x"/><safety_controller k_velocity="1"/><calibration rising="0"/>"#),
        revolute("j2", "a", "b", "")
    );
    let plain = three_links("", "");
    let (r1, r2) = (robot_from_urdf(&lenient).unwrap(), robot_from_urdf(&plain).unwrap());
    assert!(r1.warnings.is_empty(), "unused parts are skipped silently: {:?}", r1.warnings);
    assert_eq!(r1, r2, "the skipped parts change nothing");
    let path = write("lenient.urdf", &lenient);
    let (code, out, err) = biped(&["info", "--config", &path]);
    assert_eq!(code, 0, "{err}");
    assert!(err.is_empty(), "no warning: {err}");
    assert!(out.contains("\"j2\""));
}

#[test]
fn a_tiny_non_physical_inertia_is_kept_with_one_warning() {
    // Tiago's antenna: |ixy| > ixx at 1e-8 kg·m², not positive semi-definite.
    let antenna = r#"<link name="antenna"><inertial><mass value="0.01"/>
        <inertia ixx="1e-8" ixy="3e-8" ixz="0" iyy="1e-8" iyz="0" izz="2e-8"/></inertial></link>"#;
    let text = format!(
        "<robot name=\"r\">{}{antenna}<joint name=\"mount\" type=\"fixed\"><parent link=\"base\"/><child link=\"antenna\"/></joint>{}{}</robot>",
        link("base", ""),
        link("a", ""),
        revolute("j1", "base", "a", "")
    );
    let robot = robot_from_urdf(&text).unwrap();
    assert_eq!(robot.warnings.len(), 1, "{:?}", robot.warnings);
    let w = &robot.warnings[0];
    // Eigenvalues of [[1, 3], [3, 1]]·1e-8: −2e-8 and 4e-8.
    assert!(w.contains("antenna") && w.contains("below zero") && w.contains("2e-8"), "{w}");
    // Kept as given: the antenna's inertia is in the base body's, with its mass.
    assert!((robot.total_mass - 2.01).abs() < 1e-15);
    let mut data = Data::new(&robot);
    kinematics::forward_kinematics(&robot, &mut data, &[0.3]).unwrap();
    inverse_dynamics::rnea(&robot, &mut data, &[0.3], &[0.1], &[0.2]).unwrap();
    // A triangle inequality broken (principal moments 1, 1, 3): PSD but no body.
    let text = format!("<robot name=\"r\"><link name=\"rod\"><inertial><mass value=\"1\"/><inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"3\"/></inertial></link></robot>");
    let robot = robot_from_urdf(&text).unwrap();
    assert_eq!(robot.warnings.len(), 1);
    assert!(robot.warnings[0].contains("rod") && robot.warnings[0].contains("triangle") && robot.warnings[0].contains("by 1e0"), "{}", robot.warnings[0]);
    // Through the CLI: one warning line on stderr, the JSON on stdout.
    let path = write("antenna.urdf", &format!("<robot name=\"r\">{}{antenna}<joint name=\"mount\" type=\"fixed\"><parent link=\"base\"/><child link=\"antenna\"/></joint></robot>", link("base", "")));
    let (code, out, err) = biped(&["info", "--config", &path]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("biped: warning: link 'antenna'"), "{err}");
    assert!(serde_json::from_str::<serde_json::Value>(&out).is_ok());
}

#[test]
fn mimic_tags_that_cannot_apply() {
    // On a fixed joint: ignored, silently (Talos's grippers carry such tags).
    let fixed = format!(
        "<robot name=\"r\">{}{}{}{}<joint name=\"f\" type=\"fixed\"><parent link=\"a\"/><child link=\"c\"/><mimic joint=\"j1\"/></joint></robot>",
        link("base", ""), link("a", ""), link("c", ""), revolute("j1", "base", "a", "")
    );
    let robot = robot_from_urdf(&fixed).unwrap();
    assert_eq!((robot.nv(), robot.njoints()), (1, 1));
    assert!(robot.warnings.is_empty(), "{:?}", robot.warnings);
    // Naming a joint that does not exist: independent, one warning.
    let robot = robot_from_urdf(&three_links(r#"<mimic joint="nonexistent" multiplier="2"/>"#, "")).unwrap();
    assert_eq!(robot.nv(), 2, "j2 stays independent");
    assert_eq!(robot.warnings.len(), 1);
    assert!(robot.warnings[0].contains("'j2'") && robot.warnings[0].contains("nonexistent"), "{}", robot.warnings[0]);
    assert_eq!(robot.mimic_joints().count(), 0);
    // Naming a fixed joint: no coordinate to follow, independent with a warning.
    let text = format!(
        "<robot name=\"r\">{}{}{}{}{}<joint name=\"f\" type=\"fixed\"><parent link=\"a\"/><child link=\"c\"/></joint></robot>",
        link("base", ""), link("a", ""), link("c", ""), revolute("j1", "base", "a", ""), revolute("j2", "c", "b", r#"<mimic joint="f"/>"#).replace("<link name", "<link name")
    );
    let text = text.replace("</robot>", &format!("{}</robot>", link("b", "")));
    let robot = robot_from_urdf(&text).unwrap();
    assert_eq!(robot.nv(), 2);
    assert!(robot.warnings[0].contains("a fixed joint"), "{:?}", robot.warnings);
}

#[test]
fn mimic_cycles_and_real_defects_are_refused_with_one_line() {
    let cycle = format!(
        "<robot name=\"r\">{}{}{}{}{}{}{}</robot>",
        link("base", ""), link("a", ""), link("b", ""), link("c", ""),
        revolute("j1", "base", "a", r#"<mimic joint="j3"/>"#),
        revolute("j2", "a", "b", r#"<mimic joint="j1"/>"#),
        revolute("j3", "b", "c", r#"<mimic joint="j2" multiplier="-1"/>"#)
    );
    let myself = three_links(r#"<mimic joint="j2"/>"#, "");
    let bad = |from: &str, to: &str| three_links("", "").replacen(from, to, 1);
    let cases: Vec<(String, Vec<&str>)> = vec![
        (cycle, vec!["cycle", "'j1'", "'j2'", "'j3'"]),
        (myself, vec!["cycle", "'j2'"]),
        (three_links(r#"<mimic multiplier="2"/>"#, ""), vec!["joint 'j2' mimic", "no joint attribute"]),
        (three_links(r#"<mimic joint="j1" multiplier="nan"/>"#, ""), vec!["joint 'j2' mimic multiplier", "finite"]),
        (three_links(r#"<mimic joint="j1" offset="abc"/>"#, ""), vec!["joint 'j2' mimic offset", "not a number"]),
        (bad(r#"<mass value="1"/>"#, r#"<mass value="-1"/>"#), vec!["link 'base'", "mass must not be negative"]),
        (bad(r#"<origin xyz="0 0 0.5"/>"#, r#"<origin xyz="0 0 inf"/>"#), vec!["joint 'j1' origin xyz", "finite"]),
        (bad(r#"<origin xyz="0 0 0.5"/>"#, r#"<origin xyz="0 0.5"/>"#), vec!["joint 'j1' origin xyz", "3 numbers"]),
        (bad(r#"<axis xyz="0 1 0"/>"#, r#"<axis xyz="0 0 0"/>"#), vec!["joint 'j1'", "axis is zero"]),
        (bad(r#"type="revolute""#, r#"type="hinge""#), vec!["joint 'j1'", "'hinge' is not a URDF joint type"]),
        (bad(r#"<child link="a"/>"#, r#"<child link="nowhere"/>"#), vec!["joint 'j1'", "child link 'nowhere' does not exist"]),
        (bad(r#"<child link="a"/>"#, ""), vec!["joint 'j1'", "no <child>"]),
        (bad(r#"<limit lower="-2""#, r#"<limit lower="-2x""#), vec!["joint 'j1' limit lower", "not a number"]),
        (bad(r#"<mass value="1"/>"#, ""), vec!["link 'base'", "no <mass>"]),
        (bad(r#"ixx="0.1""#, ""), vec!["link 'base'", "no ixx"]),
        (bad(r#"type="revolute""#, r#"type="planar""#), vec!["joint 'j1'", "'planar' is not supported"]),
        (bad(r#"type="revolute""#, r#"type="floating""#), vec!["joint 'j1'", "'floating'", "root link 'base' has mass"]),
        (bad("</robot>", "</robo>"), vec!["not a valid URDF", "line"]),
        ("<robt name=\"x\"/>".to_string(), vec!["not a valid URDF", "<robt>"]),
    ];
    for (i, (text, needles)) in cases.iter().enumerate() {
        let err = robot_from_urdf(text).expect_err(&format!("case {i} should be refused:\n{text}")).to_string();
        assert_eq!(err.lines().count(), 1, "case {i}: one line: {err}");
        for n in needles {
            assert!(err.contains(n), "case {i}: '{n}' not in: {err}");
        }
        let path = write(&format!("defect_{i}.urdf"), text);
        let (code, out, stderr) = biped(&["info", "--config", &path]);
        assert_eq!(code, 2, "case {i}: exit 2 ({stderr})");
        assert!(out.is_empty(), "case {i}: nothing on stdout");
        assert_eq!(stderr.lines().count(), 1, "case {i}: {stderr}");
        assert!(stderr.starts_with("biped: error:") && stderr.contains(needles[0]), "case {i}: {stderr}");
    }
}

#[test]
fn a_floating_root_joint_is_the_free_flyer() {
    // world (massless) —floating→ base: the base is the root; Pinocchio would add a
    // free-flyer there, which is what the floating-base algorithms model.
    let with_world = format!(
        "<robot name=\"r\"><link name=\"world\"/>{}{}<joint name=\"root\" type=\"floating\"><parent link=\"world\"/><child link=\"base\"/><origin xyz=\"0 0 1\"/></joint>{}</robot>",
        link("base", ""), link("a", ""), revolute("j1", "base", "a", "")
    );
    let without = format!("<robot name=\"r\">{}{}{}</robot>", link("base", ""), link("a", ""), revolute("j1", "base", "a", ""));
    let robot = robot_from_urdf(&with_world).unwrap();
    assert_eq!(robot.root_link(), "base");
    assert_eq!(robot.warnings.len(), 1);
    assert!(robot.warnings[0].contains("'root'") && robot.warnings[0].contains("'world'"), "{}", robot.warnings[0]);
    let mut plain = robot_from_urdf(&without).unwrap();
    plain.warnings = robot.warnings.clone();
    assert_eq!(robot, plain, "the same tree as without the world link");
    // Not at the root: refused by name.
    let deep = format!(
        "<robot name=\"r\">{}{}{}{}<joint name=\"loose\" type=\"floating\"><parent link=\"a\"/><child link=\"b\"/></joint></robot>",
        link("base", ""), link("a", ""), link("b", ""), revolute("j1", "base", "a", "")
    );
    let err = robot_from_urdf(&deep).unwrap_err().to_string();
    assert!(err.contains("joint 'loose'") && err.contains("'floating'") && err.contains("not the root"), "{err}");
}
