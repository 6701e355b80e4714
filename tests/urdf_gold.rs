//! The general engine on the URDF robots of `tests/data/gold/urdf/` (provenance in its
//! README.md): Bolt, a 29-joint humanoid, three random trees with every joint
//! type, unaligned axes, rotated inertials and massless links) against Pinocchio 4.1:
//! every link's pose, the CoM, RNEA with the root fixed and free-flying, to 1e-9.

use biped_model::inverse_dynamics::{self, BaseState};
use biped_model::kinematics;
use biped_model::urdf_import::robot_from_urdf_file;
use biped_model::{Data, Robot};
use serde_json::Value;
use std::path::PathBuf;

fn gold_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/gold/urdf")
}

fn gold() -> Value {
    let text = std::fs::read_to_string(gold_dir().join("gold.json")).expect("tests/data/gold/urdf/gold.json");
    serde_json::from_str(&text).expect("gold.json is JSON")
}

fn f(v: &Value) -> Vec<f64> {
    v.as_array().expect("array").iter().map(|x| x.as_f64().expect("number")).collect()
}

fn by_name(robot: &Robot, values: &Value) -> Vec<f64> {
    let mut out = vec![0.0; robot.nq()];
    for (name, v) in values.as_object().expect("object") {
        let i = robot.joint_index(name).unwrap_or_else(|| panic!("gold names joint '{name}', which the model lacks"));
        out[i] = v.as_f64().unwrap();
    }
    out
}

fn close(what: &str, got: &[f64], want: &[f64], tol: f64) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((g - w).abs() <= tol * (1.0 + w.abs()), "{what}[{i}]: got {g}, want {w} (all: {got:?} vs {want:?})");
    }
}

#[test]
fn every_robot_matches_pinocchio() {
    let gold = gold();
    let robots = gold.as_object().unwrap();
    assert_eq!(robots.len(), 5, "five robots in the gold file");
    for (name, g) in robots {
        let robot = robot_from_urdf_file(&gold_dir().join(g["file"].as_str().unwrap())).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(robot.root_link(), g["root"].as_str().unwrap(), "{name}: root link");
        let joints: Vec<&str> = g["joints"].as_array().unwrap().iter().map(|j| j.as_str().unwrap()).collect();
        let ours: Vec<&str> = robot.joint_names().collect();
        assert_eq!(ours, joints, "{name}: the movable joints, in Pinocchio's order");
        assert!((robot.total_mass - g["mass"].as_f64().unwrap()).abs() < 1e-12, "{name}: mass {}", robot.total_mass);
        let mut data = Data::new(&robot);
        for (k, case) in g["cases"].as_array().unwrap().iter().enumerate() {
            let what = format!("{name} case {k}");
            let (q, qd, qdd) = (by_name(&robot, &case["q"]), by_name(&robot, &case["qd"]), by_name(&robot, &case["qdd"]));
            kinematics::forward_kinematics(&robot, &mut data, &q).unwrap();
            kinematics::update_link_poses(&robot, &mut data);
            let links = case["links"].as_object().unwrap();
            assert_eq!(links.len(), robot.links.len(), "{what}: every URDF link is reported");
            for (link, pose) in links {
                let l = robot.link_index(link).unwrap_or_else(|| panic!("{what}: link {link} missing"));
                let p = &data.link_pose[l];
                close(&format!("{what} {link} position"), p.translation.as_slice(), &f(&pose["position"]), 1e-9);
                let mut quat = p.quaternion_xyzw();
                let want = f(&pose["orientation"]);
                if quat.iter().zip(&want).map(|(a, b)| a * b).sum::<f64>() < 0.0 {
                    quat = quat.map(|x| -x);
                }
                close(&format!("{what} {link} orientation"), &quat, &want, 1e-9);
            }
            close(&format!("{what} com"), data.com.as_slice(), &f(&case["com"]), 1e-9);

            inverse_dynamics::rnea(&robot, &mut data, &q, &qd, &qdd).unwrap();
            let want = by_name(&robot, &case["tau_fixed"]);
            close(&format!("{what} tau_fixed"), data.tau.as_slice(), &want, 1e-9);

            let pose = f(&case["base_pose"]);
            let base = BaseState {
                position: [pose[0], pose[1], pose[2]],
                orientation: [pose[3], pose[4], pose[5], pose[6]],
                velocity: f(&case["base_velocity"]).try_into().unwrap(),
                acceleration: f(&case["base_acceleration"]).try_into().unwrap(),
            };
            let wrench = inverse_dynamics::rnea_floating(&robot, &mut data, &base, &q, &qd, &qdd).unwrap();
            close(&format!("{what} tau_floating"), data.tau.as_slice(), &by_name(&robot, &case["tau_floating"]), 1e-9);
            close(&format!("{what} base_wrench"), &wrench, &f(&case["base_wrench"]), 1e-9);
        }
    }
}
