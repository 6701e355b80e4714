//! Mimic joints and the robots of `tests/data/gold/urdf/gold2.json` (Pinocchio 4.1, see
//! the README there): Panda (a mimic finger), Talos reduced (mimic tags on fixed joints),
//! a random tree with a chain of mimics and a primary later in the file, Bolt and a
//! 29-joint humanoid. Link poses, CoM, RNEA fixed and floating in the independent
//! coordinates, to 1e-9, through the library and through the `biped` CLI; and every URDF
//! of that folder loads.

mod common;

use biped_model::inverse_dynamics::{self, BaseState};
use biped_model::kinematics;
use biped_model::urdf_import::robot_from_urdf_file;
use biped_model::{Data, Robot};
use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

fn gold_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/gold/urdf")
}

fn gold2() -> Value {
    let text = std::fs::read_to_string(gold_dir().join("gold2.json")).expect("tests/data/gold/urdf/gold2.json");
    serde_json::from_str(&text).expect("gold2.json is JSON")
}

fn f(v: &Value) -> Vec<f64> {
    v.as_array().expect("array").iter().map(|x| x.as_f64().expect("number")).collect()
}

/// Values named for the independent joints, in the robot's coordinate order.
fn independent(robot: &Robot, values: &Value) -> Vec<f64> {
    let mut out = vec![0.0; robot.nv()];
    for (name, v) in values.as_object().expect("object") {
        let d = robot.dof_index(name).unwrap_or_else(|| panic!("gold names '{name}', not an independent joint of the model"));
        out[d.0] = v.as_f64().unwrap();
    }
    out
}

fn close(what: &str, got: &[f64], want: &[f64], tol: f64) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((g - w).abs() <= tol * (1.0 + w.abs()), "{what}[{i}]: got {g}, want {w}");
    }
}

fn base_of(case: &Value) -> BaseState {
    let pose = f(&case["base_pose"]);
    BaseState {
        position: [pose[0], pose[1], pose[2]],
        orientation: [pose[3], pose[4], pose[5], pose[6]],
        velocity: f(&case["base_velocity"]).try_into().unwrap(),
        acceleration: f(&case["base_acceleration"]).try_into().unwrap(),
    }
}

fn check_orientation(what: &str, got: [f64; 4], want: &[f64]) {
    let flip = got.iter().zip(want).map(|(a, b)| a * b).sum::<f64>() < 0.0;
    let got = if flip { got.map(|x| -x) } else { got };
    close(what, &got, want, 1e-9);
}

#[test]
fn gold2_robots_match_pinocchio_in_independent_coordinates() {
    let gold = gold2();
    let robots = gold.as_object().unwrap();
    assert_eq!(robots.len(), 5, "five robots in gold2.json");
    let mut mimics_seen = 0;
    for (name, g) in robots {
        let robot = robot_from_urdf_file(&gold_dir().join(g["file"].as_str().unwrap())).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(robot.root_link(), g["root"].as_str().unwrap(), "{name}: root link");
        let joints: Vec<&str> = g["joints"].as_array().unwrap().iter().map(|j| j.as_str().unwrap()).collect();
        assert_eq!(robot.dof_names().collect::<Vec<_>>(), joints, "{name}: the independent joints, in Pinocchio's order");
        assert!((robot.total_mass - g["mass"].as_f64().unwrap()).abs() < 1e-12, "{name}: mass");
        // The mimic joints, each with the joint it follows, as the reference lists them.
        let want_mimic = g["mimic"].as_object().unwrap();
        let ours: Vec<(&str, &str, f64, f64)> = robot.mimic_joints().collect();
        assert_eq!(ours.len(), want_mimic.len(), "{name}: mimic joints {ours:?}");
        for (j, p, m, o) in ours {
            let w = &want_mimic[j];
            assert_eq!((p, m, o), (w[0].as_str().unwrap(), w[1].as_f64().unwrap(), w[2].as_f64().unwrap()), "{name}: mimic {j}");
            mimics_seen += 1;
        }
        let mut data = Data::new(&robot);
        for (k, case) in g["cases"].as_array().unwrap().iter().enumerate() {
            let what = format!("{name} case {k}");
            let (q, qd, qdd) = (independent(&robot, &case["q"]), independent(&robot, &case["qd"]), independent(&robot, &case["qdd"]));
            kinematics::forward_kinematics(&robot, &mut data, &q).unwrap();
            kinematics::update_link_poses(&robot, &mut data);
            let links = case["links"].as_object().unwrap();
            assert_eq!(links.len(), robot.links.len(), "{what}: every URDF link is reported");
            for (link, pose) in links {
                let p = &data.link_pose[robot.link_index(link).unwrap_or_else(|| panic!("{what}: link {link} missing"))];
                close(&format!("{what} {link} position"), p.translation.as_slice(), &f(&pose["position"]), 1e-9);
                check_orientation(&format!("{what} {link} orientation"), p.quaternion_xyzw(), &f(&pose["orientation"]));
            }
            close(&format!("{what} com"), data.com.as_slice(), &f(&case["com"]), 1e-9);
            inverse_dynamics::rnea(&robot, &mut data, &q, &qd, &qdd).unwrap();
            close(&format!("{what} tau_fixed"), data.tau.as_slice(), &independent(&robot, &case["tau_fixed"]), 1e-9);
            let wrench = inverse_dynamics::rnea_floating(&robot, &mut data, &base_of(case), &q, &qd, &qdd).unwrap();
            close(&format!("{what} tau_floating"), data.tau.as_slice(), &independent(&robot, &case["tau_floating"]), 1e-9);
            close(&format!("{what} base_wrench"), &wrench, &f(&case["base_wrench"]), 1e-9);
        }
    }
    assert_eq!(mimics_seen, 4, "Panda's finger and the random tree's three mimic joints");
}

fn biped(args: &[&str]) -> Value {
    let out = Command::new(env!("CARGO_BIN_EXE_biped")).args(args).output().expect("biped runs");
    assert_eq!(out.status.code(), Some(0), "biped {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("biped {args:?}: not JSON ({e})"))
}

fn pairs(values: &Value) -> String {
    values.as_object().unwrap().iter().map(|(n, v)| format!("{n}={:?}", v.as_f64().unwrap())).collect::<Vec<_>>().join(",")
}

fn csv(v: &[f64]) -> String {
    v.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(",")
}

fn named(what: &str, got: &Value, want: &Value) {
    let (got, want) = (got.as_object().unwrap(), want.as_object().unwrap());
    assert_eq!(got.keys().collect::<Vec<_>>().len(), want.len(), "{what}: {:?}", got.keys().collect::<Vec<_>>());
    for (name, w) in want {
        let g = got.get(name).unwrap_or_else(|| panic!("{what}: no '{name}'"));
        close(&format!("{what} {name}"), &[g.as_f64().unwrap()], &[w.as_f64().unwrap()], 1e-9);
    }
}

#[test]
fn gold2_robots_through_the_cli() {
    let gold = gold2();
    for (name, g) in gold.as_object().unwrap() {
        let file = gold_dir().join(g["file"].as_str().unwrap());
        let config = file.to_str().unwrap();
        let info = biped(&["info", "--config", config]);
        let want_mimic = g["mimic"].as_object().unwrap();
        let listed = info["mimic"].as_object().unwrap();
        assert_eq!(listed.len(), want_mimic.len(), "{name}: info lists the mimic joints");
        for (j, w) in want_mimic {
            assert_eq!(listed[j]["follows"], w[0], "{name}: {j} follows");
            assert_eq!(listed[j]["multiplier"], w[1], "{name}: {j} multiplier");
            assert_eq!(listed[j]["offset"], w[2], "{name}: {j} offset");
        }
        assert_eq!(info["independent_joints"], g["joints"], "{name}: independent joints");
        for (k, case) in g["cases"].as_array().unwrap().iter().enumerate().take(2) {
            let what = format!("{name} case {k} (CLI)");
            let q = pairs(&case["q"]);
            let fk = biped(&["fk", "--config", config, "--q", &q]);
            for (link, pose) in case["links"].as_object().unwrap() {
                close(&format!("{what} {link}"), &f(&fk["links"][link]["position"]), &f(&pose["position"]), 1e-9);
                let o = f(&fk["links"][link]["orientation"]);
                check_orientation(&format!("{what} {link}"), o.try_into().unwrap(), &f(&pose["orientation"]));
            }
            close(&format!("{what} com"), &f(&fk["com"]), &f(&case["com"]), 1e-9);
            let (qd, qdd) = (pairs(&case["qd"]), pairs(&case["qdd"]));
            let fixed = biped(&["torques", "--config", config, "--q", &q, "--qd", &qd, "--qdd", &qdd]);
            named(&format!("{what} tau_fixed"), &fixed["tau"], &case["tau_fixed"]);
            let floating = biped(&[
                "torques", "--config", config, "--q", &q, "--qd", &qd, "--qdd", &qdd, "--floating",
                "--base-pose", &csv(&f(&case["base_pose"])),
                "--base-velocity", &csv(&f(&case["base_velocity"])),
                "--base-acceleration", &csv(&f(&case["base_acceleration"])),
            ]);
            named(&format!("{what} tau_floating"), &floating["tau"], &case["tau_floating"]);
            close(&format!("{what} base_wrench"), &f(&floating["base_wrench"]), &f(&case["base_wrench"]), 1e-9);
        }
    }
}

#[test]
fn every_urdf_of_the_gold_folder_loads() {
    let mut n = 0;
    for entry in std::fs::read_dir(gold_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "urdf") {
            let robot = robot_from_urdf_file(&path).unwrap_or_else(|e| panic!("{e}"));
            assert!(robot.nv() > 0 && robot.total_mass > 0.0, "{}", path.display());
            let out = Command::new(env!("CARGO_BIN_EXE_biped")).args(["info", "--config", path.to_str().unwrap()]).output().unwrap();
            assert_eq!(out.status.code(), Some(0), "biped info {}: {}", path.display(), String::from_utf8_lossy(&out.stderr));
            n += 1;
        }
    }
    assert_eq!(n, 8, "bolt, the humanoid, panda, talos_reduced, four random trees");
}
