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
    assert!((out["F_l"].as_f64().unwrap() - small.total_mass * 9.80665).abs() < 1e-12);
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
