//! The `biped` command line: JSON that agrees with the library and the gold values, and
//! one-line errors with a non-zero exit on bad input.

mod common;

use serde_json::Value;
use std::process::Command;

fn biped(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_biped")).args(args).output().expect("biped runs");
    (out.status.code().unwrap_or(-1), String::from_utf8(out.stdout).unwrap(), String::from_utf8(out.stderr).unwrap())
}

fn json_ok(args: &[&str]) -> Value {
    let (code, out, err) = biped(args);
    assert_eq!(code, 0, "biped {args:?} failed: {err}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("not JSON ({e}): {out}"))
}

fn floats(v: &Value) -> Vec<f64> {
    common::vec_f64(v)
}

fn csv(v: &[f64]) -> String {
    v.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(",")
}

#[test]
fn fk_reproduces_gold_in_both_conventions() {
    let gold = common::gold();
    for case in gold["kinematics"].as_array().unwrap().iter().take(9) {
        let q = csv(&floats(&case["q"]));
        for convention in ["thesis", "chained"] {
            let out = json_ok(&["fk", "--q", &q, "--convention", convention]);
            assert_eq!(out["convention"], convention);
            assert_eq!(out["total_mass"].as_f64(), Some(6.0));
            let want = &case[convention];
            for side in ["right", "left"] {
                for p in ["hip", "knee", "ankle", "toe"] {
                    common::assert_close(p, &floats(&out["joints"][format!("{side}_{p}")]), &floats(&want[side][p]), 1e-12);
                }
                for link in ["thigh", "shank", "foot"] {
                    common::assert_close(link, &floats(&out["link_coms"][format!("{side}_{link}")]), &floats(&want[side][link]), 1e-12);
                    let quat = floats(&out["link_orientations"][format!("{side}_{link}")]);
                    assert_eq!(quat.len(), 4);
                    let r = biped_model::so3::matrix_from_xyzw(&quat.try_into().unwrap());
                    for (i, row) in want[side][format!("R_{link}")].as_array().unwrap().iter().enumerate() {
                        common::assert_close("R", &[r[(i, 0)], r[(i, 1)], r[(i, 2)]], &floats(row), 1e-12);
                    }
                }
            }
            common::assert_close("com", &floats(&out["com"]), &floats(&want["com"]), 1e-12);
        }
    }
}

#[test]
fn torques_reproduce_pinocchio_fixed_and_floating() {
    let gold = common::gold();
    let case = &gold["kinematics"].as_array().unwrap()[7];
    let (q, fixed, floating) = (csv(&floats(&case["q"])), &case["rnea_fixed"], &case["rnea_floating"]);
    let out = json_ok(&["torques", "--q", &q, "--qd", &csv(&floats(&fixed["qd"])), "--qdd", &csv(&floats(&fixed["qdd"]))]);
    let names = ["right_hip_pitch", "right_hip_roll", "right_knee", "right_ankle", "left_hip_pitch", "left_hip_roll", "left_knee", "left_ankle"];
    let tau: Vec<f64> = names.iter().map(|n| out["tau"][n].as_f64().unwrap()).collect();
    common::assert_rel("tau", &tau, &floats(&fixed["tau"]), 1e-9);
    assert!(out.get("base_wrench").is_none());
    let out = json_ok(&[
        "torques", "--q", &q, "--qd", &csv(&floats(&floating["qd"])), "--qdd", &csv(&floats(&floating["qdd"])), "--floating",
        "--base-pose", &csv(&floats(&floating["base_q_xyz_qxyzw"])),
        "--base-velocity", &csv(&floats(&floating["base_v_local"])),
        "--base-acceleration", &csv(&floats(&floating["base_a_local"])),
    ]);
    let tau: Vec<f64> = names.iter().map(|n| out["tau"][n].as_f64().unwrap()).collect();
    common::assert_rel("tau", &tau, &floats(&floating["tau"]), 1e-9);
    common::assert_rel("wrench", &floats(&out["base_wrench"]), &floats(&floating["base_wrench_local"]), 1e-9);
}

#[test]
fn pendulum_forces_reproduce_gold() {
    let gold = common::gold();
    for case in gold["pendulum"].as_array().unwrap() {
        let mass = format!("{:?}", case["M"].as_f64().unwrap());
        let out = json_ok(&[
            "pendulum-forces", "--q", &csv(&floats(&case["q"])), "--qd", &csv(&floats(&case["qd"])),
            "--qdd", &csv(&floats(&case["qdd"])), "--mass", &mass, "--g", "9.80665",
        ]);
        let got: Vec<f64> = ["F_x", "F_y", "Q_alpha", "Q_phi", "F_l"].iter().map(|k| out[k].as_f64().unwrap()).collect();
        common::assert_rel("pendulum", &got, &floats(&case["Q_correct"]), 1e-9);
    }
    // The default mass is the robot's: 6 kg for the thesis robot, 2.42 kg for the small one.
    let args = ["pendulum-forces", "--q", "0,0,0,0,1", "--qd", "0,0,0,0,0", "--qdd", "0,0,0,0,0"];
    let out = json_ok(&args);
    assert!((out["F_l"].as_f64().unwrap() - 6.0 * 9.80665).abs() < 1e-12);
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/config/small_biped.yaml");
    let mut with_config = args.to_vec();
    with_config.extend(["--config", config]);
    let out = json_ok(&with_config);
    let small = biped_model::Model::from_file(std::path::Path::new(config)).unwrap();
    assert!((out["F_l"].as_f64().unwrap() - small.total_mass() * 9.80665).abs() < 1e-12);
}

#[test]
fn bad_input_gives_one_line_and_exit_2() {
    let cases: &[(&[&str], &str)] = &[
        (&["fk", "--q", "1,2,3"], "expected 8 values, got 3"),
        (&["fk", "--q", "a,b,c,d,e,f,g,h"], "not a comma-separated list"),
        (&["fk", "--q", "0,0,0,0,0,0,0,NaN"], "not finite"),
        (&["fk"], "--q is required"),
        (&["fk", "--q", "0,0,0,0,0,0,0,0", "--convention", "sideways"], "must be 'thesis' or 'chained'"),
        (&["fk", "--q", "0,0,0,0,0,0,0,0", "--config", "/nonexistent.yaml"], "cannot read robot description"),
        (&["fk", "--q", "0,0,0,0,0,0,0,0", "--colour", "red"], "unknown option --colour"),
        (&["pendulum-forces", "--q", "0,0,0.1,0,-1", "--qd", "0,0,0,0,0", "--qdd", "0,0,0,0,0"], "l must be positive"),
        (&["torques", "--q", "0,0,0,0,0,0,0,0", "--convention", "thesis"], "needs axis_convention 'chained'"),
        (&["torques", "--q", "0,0,0,0,0,0,0,0", "--base-pose", "0,0,0,0,0,0,1"], "needs --floating"),
        (&["walk"], "unknown command 'walk'"),
    ];
    for (args, needle) in cases {
        let (code, out, err) = biped(args);
        assert_eq!(code, 2, "biped {args:?}: exit {code}, stderr {err}");
        assert!(out.is_empty(), "nothing on stdout on error: {out}");
        assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
        assert!(err.starts_with("biped: error: ") && err.contains(needle), "biped {args:?}: {err}");
    }
}

#[test]
fn help_and_config_print() {
    let (code, out, _) = biped(&["--help"]);
    assert_eq!(code, 0);
    assert!(out.contains("pendulum-forces") && out.contains("torques"));
    let (code, out, _) = biped(&["config"]);
    assert_eq!(code, 0);
    let back = biped_model::RobotDescription::from_yaml(&out).unwrap();
    assert_eq!(back, biped_model::RobotDescription::thesis());
}

fn urdf_gold() -> (std::path::PathBuf, Value) {
    let dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/gold/urdf");
    let text = std::fs::read_to_string(dir.join("gold.json")).expect("tests/data/gold/urdf/gold.json");
    (dir, serde_json::from_str(&text).unwrap())
}

fn pairs(v: &Value) -> String {
    v.as_object().unwrap().iter().map(|(k, x)| format!("{k}={:?}", x.as_f64().unwrap())).collect::<Vec<_>>().join(",")
}

/// `biped fk` and `biped torques` on every URDF robot of the gold set reproduce
/// Pinocchio 4.1 to 1e-9: every link's pose, the CoM with the root link's mass, the mass,
/// RNEA with the root fixed and free-flying.
#[test]
fn fk_and_torques_on_urdf_robots_reproduce_pinocchio() {
    let (dir, gold) = urdf_gold();
    for (name, g) in gold.as_object().unwrap() {
        let file = dir.join(g["file"].as_str().unwrap());
        let file = file.to_str().unwrap();
        for (k, case) in g["cases"].as_array().unwrap().iter().enumerate() {
            let what = format!("{name} case {k}");
            let out = json_ok(&["fk", "--config", file, "--q", &pairs(&case["q"])]);
            common::assert_close(&format!("{what} mass"), &[out["mass"].as_f64().unwrap()], &[g["mass"].as_f64().unwrap()], 1e-12);
            common::assert_close(&format!("{what} com"), &floats(&out["com"]), &floats(&case["com"]), 1e-9);
            let links = case["links"].as_object().unwrap();
            assert_eq!(out["links"].as_object().unwrap().len(), links.len(), "{what}: every link");
            for (link, want) in links {
                let got = &out["links"][link];
                common::assert_close(&format!("{what} {link}"), &floats(&got["position"]), &floats(&want["position"]), 1e-9);
                let (mut qg, qw) = (floats(&got["orientation"]), floats(&want["orientation"]));
                if qg.iter().zip(&qw).map(|(a, b)| a * b).sum::<f64>() < 0.0 {
                    qg.iter_mut().for_each(|x| *x = -*x);
                }
                common::assert_close(&format!("{what} {link} orientation"), &qg, &qw, 1e-9);
            }
            let (q, qd, qdd) = (pairs(&case["q"]), pairs(&case["qd"]), pairs(&case["qdd"]));
            let fixed = json_ok(&["torques", "--config", file, "--q", &q, "--qd", &qd, "--qdd", &qdd]);
            assert!(fixed.get("base_wrench").is_none(), "{what}: no wrench with a fixed root");
            for (joint, want) in case["tau_fixed"].as_object().unwrap() {
                common::assert_rel(&format!("{what} tau_fixed {joint}"), &[fixed["tau"][joint].as_f64().unwrap()], &[want.as_f64().unwrap()], 1e-9);
            }
            let floating = json_ok(&[
                "torques", "--config", file, "--q", &q, "--qd", &qd, "--qdd", &qdd, "--floating",
                "--base-pose", &csv(&floats(&case["base_pose"])),
                "--base-velocity", &csv(&floats(&case["base_velocity"])),
                "--base-acceleration", &csv(&floats(&case["base_acceleration"])),
            ]);
            for (joint, want) in case["tau_floating"].as_object().unwrap() {
                common::assert_rel(&format!("{what} tau_floating {joint}"), &[floating["tau"][joint].as_f64().unwrap()], &[want.as_f64().unwrap()], 1e-9);
            }
            common::assert_rel(&format!("{what} base_wrench"), &floats(&floating["base_wrench"]), &floats(&case["base_wrench"]), 1e-9);
        }
    }
}

/// `biped info` lists the joints in Pinocchio's model order with their types, the links
/// with their masses, and which links are merged; bare `--q` values follow that order.
#[test]
fn info_lists_the_tree_and_bare_values_follow_its_order() {
    let (dir, gold) = urdf_gold();
    let g = &gold["random_tree_2"];
    let file = dir.join(g["file"].as_str().unwrap());
    let file = file.to_str().unwrap();
    let info = json_ok(&["info", "--config", file]);
    let names: Vec<&str> = info["joints"].as_array().unwrap().iter().map(|j| j["name"].as_str().unwrap()).collect();
    let want: Vec<&str> = g["joints"].as_array().unwrap().iter().map(|j| j.as_str().unwrap()).collect();
    assert_eq!(names, want);
    let text = std::fs::read_to_string(file).unwrap();
    for j in info["joints"].as_array().unwrap() {
        let decl = format!("<joint name=\"{}\" type=\"{}\"", j["name"].as_str().unwrap(), j["type"].as_str().unwrap());
        assert!(text.contains(&decl), "the URDF declares {decl}");
    }
    let types: std::collections::HashSet<&str> = info["joints"].as_array().unwrap().iter().map(|j| j["type"].as_str().unwrap()).collect();
    assert!(types.contains("prismatic") && types.contains("continuous") && types.contains("revolute"), "{types:?}");
    // Every link is listed; those hanging on fixed joints name their carrier.
    assert_eq!(info["links"].as_array().unwrap().len(), text.matches("<link ").count());
    let fixed = text.matches("type=\"fixed\"").count();
    assert_eq!(info["merged"].as_object().unwrap().len(), fixed, "one merged link per fixed joint");
    assert!((info["total_mass"].as_f64().unwrap() - g["mass"].as_f64().unwrap()).abs() < 1e-12);
    // The same case by name and by bare values in the listed order.
    let case = &g["cases"][0];
    let bare: Vec<f64> = names.iter().map(|n| case["q"][*n].as_f64().unwrap()).collect();
    let by_name = json_ok(&["fk", "--config", file, "--q", &pairs(&case["q"])]);
    let by_order = json_ok(&["fk", "--config", file, "--q", &csv(&bare)]);
    assert_eq!(by_name, by_order);
}

/// What the engine cannot model, and malformed input, get one line naming it and exit 2.
#[test]
fn bad_urdfs_and_joint_values_are_refused_by_name() {
    let dir = std::env::temp_dir().join(format!("biped-cli-bad-urdf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let link = |n: &str| format!("<link name=\"{n}\"/>");
    let joint = |n: &str, t: &str, p: &str, c: &str, extra: &str| {
        format!("<joint name=\"{n}\" type=\"{t}\"><parent link=\"{p}\"/><child link=\"{c}\"/>{extra}<limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint>")
    };
    let robot = |body: String| format!("<?xml version=\"1.0\"?><robot name=\"bad\">{body}</robot>");
    let mass = |n: &str, m: &str, i: &str| format!("<link name=\"{n}\"><inertial><mass value=\"{m}\"/><inertia {i}/></inertial></link>");
    let cases: Vec<(&str, String, &str)> = vec![
        // Floating is the free-flying root only from a massless root link (docs/urdf.md).
        ("floating", robot(format!("{}{}{}{}{}", link("a"), link("b"), link("c"), joint("i", "revolute", "a", "b", ""), joint("j", "floating", "b", "c", ""))), "joint 'j': type 'floating'"),
        ("planar", robot(format!("{}{}{}", link("a"), link("b"), joint("j", "planar", "a", "b", ""))), "joint 'j': type 'planar'"),
        ("mimic", robot(format!("{}{}{}{}{}", link("a"), link("b"), link("c"), joint("j", "revolute", "a", "b", "<mimic joint=\"k\"/>"), joint("k", "revolute", "b", "c", "<mimic joint=\"j\"/>"))), "mimic joints follow each other in a cycle ('j' follows 'k' follows 'j')"),
        ("two roots", robot(format!("{}{}{}{}", link("a"), link("b"), link("c"), joint("j", "revolute", "a", "b", ""))), "several root links (a, c)"),
        ("cycle", robot(format!("{}{}{}{}{}", link("a"), link("b"), link("c"), joint("j", "revolute", "a", "b", ""), joint("k", "revolute", "c", "b", ""))), "link 'b' is already the child of joint 'j'"),
        ("loop", robot(format!("{}{}{}{}{}{}", link("r"), link("a"), link("b"), joint("j0", "revolute", "r", "a", ""), joint("j", "revolute", "a", "b", ""), joint("k", "revolute", "b", "a", ""))), "link 'a' is already the child of joint"),
        ("missing link", robot(format!("{}{}", link("a"), joint("j", "revolute", "a", "nowhere", ""))), "joint 'j': child link 'nowhere' does not exist"),
        ("negative mass", robot(mass("a", "-1", "ixx=\"1\" iyy=\"1\" izz=\"1\" ixy=\"0\" ixz=\"0\" iyz=\"0\"")), "link 'a': inertial: mass must not be negative (got -1)"),
        // An impossible but finite inertia is kept with a warning (tests/urdf_lenient.rs).
        ("inertia", robot(mass("a", "1", "ixx=\"1\" iyy=\"1\" izz=\"nan\" ixy=\"0\" ixz=\"0\" iyz=\"0\"")), "link 'a': inertial inertia izz: must be a finite number"),
        ("zero axis", robot(format!("{}{}{}", mass("a", "1", "ixx=\"1\" iyy=\"1\" izz=\"1\" ixy=\"0\" ixz=\"0\" iyz=\"0\""), link("b"), joint("j", "revolute", "a", "b", "<axis xyz=\"0 0 0\"/>"))), "joint 'j': axis is zero"),
        ("not xml", "this is not a robot".to_string(), "not a valid URDF"),
    ];
    for (what, text, expect) in cases {
        let path = dir.join(format!("{}.urdf", what.replace(' ', "_")));
        std::fs::write(&path, text).unwrap();
        let (code, out, err) = biped(&["fk", "--config", path.to_str().unwrap(), "--q", ""]);
        assert_eq!(code, 2, "{what}: exit status ({err})");
        assert!(out.is_empty(), "{what}: nothing on stdout");
        assert_eq!(err.lines().count(), 1, "{what}: one line: {err}");
        assert!(err.contains(expect), "{what}: '{err}' should say '{expect}'");
    }
    let bolt = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/gold/urdf/bolt.urdf");
    let bolt = bolt.to_str().unwrap();
    for (args, expect) in [
        (vec!["fk", "--config", bolt, "--q", "NOPE=1"], "unknown joint name 'NOPE'"),
        (vec!["fk", "--config", bolt, "--q", "FL_HAA=one"], "'one' is not a number (joint 'FL_HAA')"),
        (vec!["torques", "--config", bolt, "--q", "FL_HAA=1,FL_HAA=2"], "joint 'FL_HAA' is given more than once"),
        (vec!["fk", "--config", bolt, "--q", "1,2"], "expected 6 values, got 2 (in model order"),
        (vec!["torques", "--config", bolt, "--q", "FL_HAA=1", "--qd", "FL_HFE=nan"], "'nan' is not finite"),
        (vec!["info", "--config", "/dev/zero"], "not a regular file"),
    ] {
        let (code, _, err) = biped(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: one line: {err}");
        assert!(err.contains(expect), "{args:?}: '{err}' should say '{expect}'");
    }
}

/// A write error is an error (a closed pipe is not): `biped urdf > /dev/full` fails.
#[test]
fn write_errors_are_reported() {
    let full = std::fs::OpenOptions::new().write(true).open("/dev/full").expect("/dev/full");
    let out = Command::new(env!("CARGO_BIN_EXE_biped")).arg("urdf").stdout(full).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot write the output"));
}
