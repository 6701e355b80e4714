//! Robot descriptions: the shipped files load, and every kind of broken file is refused
//! with a message that names the key and the value.

use biped_model::{Convention, Model, RobotDescription};

const THESIS: &str = include_str!("../config/thesis.yaml");

fn refuse(yaml: &str, needles: &[&str]) {
    let err = RobotDescription::from_yaml(yaml).expect_err("must be refused").to_string();
    for n in needles {
        assert!(err.contains(n), "error {err:?} should mention {n:?}");
    }
}

fn edit(from: &str, to: &str) -> String {
    assert!(THESIS.contains(from), "{from} in thesis.yaml");
    THESIS.replacen(from, to, 1)
}

#[test]
fn shipped_files_load() {
    let thesis = RobotDescription::thesis();
    assert_eq!(thesis.axis_convention, Convention::Chained);
    assert_eq!(thesis.total_mass(), 6.0);
    let small = Model::from_file(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/small_biped.yaml"))).unwrap();
    assert!(small.total_mass() > 1.0 && small.total_mass() < 3.0);
    let g = &small.description.geometry;
    let height = g.thigh_length + g.shank_length;
    assert!(height > 0.15 && height < 0.35, "legs of a ~0.35 m robot");
    // Round trip through YAML.
    assert_eq!(RobotDescription::from_yaml(&small.description.to_yaml()).unwrap(), small.description);
}

#[test]
fn minimal_file_takes_defaults() {
    let d = RobotDescription::from_yaml(
        "geometry: {pelvis_half_width: 0.1, thigh_length: 0.2, shank_length: 0.2, foot_length: 0.1,\n\
         thigh_com: 0.1, shank_com: 0.1, foot_com: 0.05}\nmasses: {pelvis: 1, thigh: 0.2, shank: 0.2, foot: 0.1}\n",
    )
    .unwrap();
    assert_eq!(d.gravity, 9.80665);
    assert_eq!(d.axis_convention, Convention::Chained);
    assert_eq!(d.joints[0], "right_hip_pitch");
    assert_eq!(d.joints[7], "left_ankle");
}

#[test]
fn broken_files_are_refused_by_key_and_value() {
    refuse(&edit("  thigh_length: 2.0        # M\n", ""), &["thigh_length", "missing"]);
    refuse(&edit("thigh_length: 2.0", "thigh_length: -2.0"), &["geometry.thigh_length", "-2", "positive"]);
    refuse(&edit("thigh_length: 2.0", "thigh_length: .nan"), &["geometry.thigh_length", "NaN"]);
    refuse(&edit("foot_com: 0.25", "foot_com: 0.75"), &["geometry.foot_com", "0.75", "geometry.foot_length = 0.5"]);
    refuse(&edit("shank_com: 1.0", "shank_com: -0.1"), &["geometry.shank_com", "-0.1"]);
    refuse(&edit("masses: {pelvis: 1.0, thigh: 1.0, shank: 1.0, foot: 0.5}", "masses: {pelvis: 0, thigh: 0, shank: 0, foot: 0}"), &["masses", "total mass"]);
    refuse(&edit("thigh: 1.0, shank", "thigh: -1.0, shank"), &["masses.thigh", "-1"]);
    refuse(&edit("axis_convention: chained", "axis_convention: diagonal"), &["axis_convention", "diagonal"]);
    refuse(&edit("right_knee, right_ankle,", "right_knee,"), &["joints", "7 names", "exactly 8"]);
    refuse(&edit("right_knee, right_ankle,", "right_knee, right_knee,"), &["joints[3]", "right_knee", "duplicate"]);
    refuse(&edit("gravity: 9.80665", "gravity: -9.8"), &["gravity", "-9.8"]);
    refuse(&edit("gravity: 9.80665", "gravity: lots"), &["gravity"]);
    refuse(&format!("{THESIS}inertia:\n  thigh: {{ixx: -1}}\n"), &["inertia.thigh", "not a physical inertia"]);
    refuse(&format!("{THESIS}inertia:\n  foot: {{ixx: 1, iyy: 1, izz: 5}}\n"), &["inertia.foot", "triangle"]);
    refuse(&format!("{THESIS}joint_axes:\n  knee: [0, 0, 0]\n"), &["joint_axes.knee", "non-zero"]);
    refuse(&format!("{THESIS}joint_limits:\n  knee: [1, -1]\n"), &["joint_limits.knee", "lower"]);
    refuse("geometry: [1, 2]\n", &["geometry"]);
    // A misspelt key is named, with what was expected, rather than silently ignored.
    refuse(&edit("thigh_length: 2.0", "thigh_lenght: 2.0"), &["unknown field `thigh_lenght`", "thigh_length"]);
    refuse(&format!("{THESIS}inertias: {{}}\n"), &["unknown field `inertias`", "inertia"]);
    refuse(&format!("{THESIS}joint_limits:\n  knees: [0, 1]\n"), &["unknown field `knees`", "knee"]);
    refuse(": : :", &["robot description"]);
    let err = Model::from_file(std::path::Path::new("/no/such/robot.yaml")).unwrap_err().to_string();
    assert!(err.contains("/no/such/robot.yaml"), "{err}");
}

#[test]
fn joint_names_map_by_name() {
    let model = Model::thesis();
    let names = ["left_ankle", "right_hip_pitch", "extra", "right_hip_roll", "right_knee", "right_ankle", "left_hip_pitch", "left_hip_roll", "left_knee"];
    let values = [8.0, 1.0, 99.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];
    let q = model.joint_vector_from_names(&names, &values, "position", true).unwrap();
    assert_eq!(q.0, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]);
    let err = model.joint_vector_from_names(&names, &values, "position", false).unwrap_err();
    assert_eq!(err.to_string(), "unknown joint name 'extra'");
    let err = model.joint_vector_from_names(&names[..4], &values[..4], "position", true).unwrap_err();
    assert_eq!(err.to_string(), "joint 'right_knee' is missing");
    let err = model.joint_vector_from_names(&names, &values[..3], "position", true).unwrap_err();
    assert!(err.to_string().contains("expected 9 values, got 3"));
    let mut nan = values;
    nan[0] = f64::NAN;
    let err = model.joint_vector_from_names(&names, &nan, "position", true).unwrap_err();
    assert_eq!(err.to_string(), "position of 'left_ankle': must be a finite number (got NaN)");
    let dup = ["right_hip_pitch", "right_hip_pitch"];
    assert!(model.joint_vector_from_names(&dup, &[0.0, 0.0], "position", true).is_err());
}
