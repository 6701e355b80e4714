//! Centroidal momentum and its rate, frame Jacobians in the three references, and contact
//! inverse dynamics with one and two contacts, against Pinocchio 4.1 (`gold2.json` in
//! tests/data/gold/urdf/, made by its `make_gold2.py`), to 1e-9, mimic joints included
//! (in the independent coordinates).

use biped_model::centroidal_map::{centroidal_map, centroidal_map_floating};
use biped_model::centroidal_momentum_rate::{centroidal_momentum_rate, centroidal_momentum_rate_floating};
use biped_model::contact_inverse_dynamics::{contact_inverse_dynamics, Contact};
use biped_model::frame_jacobian::{frame_jacobian_floating, Reference};
use biped_model::inverse_dynamics::BaseState;
use biped_model::urdf_import::robot_from_urdf_file;
use biped_model::{Data, Robot};
use serde_json::Value;
use std::path::PathBuf;

fn gold_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/gold/urdf")
}

fn gold() -> Value {
    let text = std::fs::read_to_string(gold_dir().join("gold2.json")).expect("tests/data/gold/urdf/gold2.json");
    serde_json::from_str(&text).expect("gold2.json is JSON")
}

fn f(v: &Value) -> Vec<f64> {
    v.as_array().expect("array").iter().map(|x| x.as_f64().expect("number")).collect()
}

fn by_name(robot: &Robot, values: &Value) -> Vec<f64> {
    let mut out = vec![0.0; robot.nq()];
    for (name, v) in values.as_object().expect("object") {
        let i = robot.dof_index(name).unwrap_or_else(|| panic!("gold names joint '{name}', which the model lacks"));
        out[i.0] = v.as_f64().unwrap();
    }
    out
}

fn close(what: &str, got: &[f64], want: &[f64], tol: f64) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((g - w).abs() <= tol * (1.0 + w.abs()), "{what}[{i}]: got {g}, want {w} (all: {got:?} vs {want:?})");
    }
}

fn base_of(case: &Value) -> BaseState {
    let p = f(&case["base_pose"]);
    BaseState {
        position: [p[0], p[1], p[2]],
        orientation: [p[3], p[4], p[5], p[6]],
        velocity: f(&case["base_velocity"]).try_into().unwrap(),
        acceleration: f(&case["base_acceleration"]).try_into().unwrap(),
    }
}

fn v3(v: &nalgebra::Vector3<f64>) -> Vec<f64> {
    vec![v.x, v.y, v.z]
}

/// Every robot of gold2.json: Panda has a mimic finger, Talos mimic tags on fixed joints
/// (ignored), the random tree a chain of mimics and a primary later in the file.
const ROBOTS: [&str; 5] = ["bolt", "simple_humanoid_classical", "talos_reduced", "panda", "random_mimic_tree"];

fn each_case(mut check: impl FnMut(&str, &Robot, &mut Data, &Value)) {
    let gold = gold();
    for name in ROBOTS {
        let g = &gold[name];
        let robot = robot_from_urdf_file(&gold_dir().join(g["file"].as_str().unwrap())).unwrap_or_else(|e| panic!("{name}: {e}"));
        let joints: Vec<&str> = g["joints"].as_array().unwrap().iter().map(|j| j.as_str().unwrap()).collect();
        assert_eq!(robot.dof_names().collect::<Vec<_>>(), joints, "{name}: independent joints in Pinocchio's order");
        let mut data = Data::new(&robot);
        for (k, case) in g["cases"].as_array().unwrap().iter().enumerate() {
            check(&format!("{name} case {k}"), &robot, &mut data, case);
        }
    }
}

fn momentum(what: &str, data: &Data, want: &Value) {
    close(&format!("{what} linear"), &v3(&data.centroidal_momentum.linear), &f(&want["linear"]), 1e-9);
    close(&format!("{what} angular"), &v3(&data.centroidal_momentum.angular), &f(&want["angular"]), 1e-9);
    close(&format!("{what} linear_rate"), &v3(&data.centroidal_momentum_rate.linear), &f(&want["linear_rate"]), 1e-9);
    close(&format!("{what} angular_rate"), &v3(&data.centroidal_momentum_rate.angular), &f(&want["angular_rate"]), 1e-9);
}

#[test]
fn centroidal_momentum_and_rate_match_pinocchio() {
    each_case(|what, robot, data, case| {
        let (q, qd, qdd) = (by_name(robot, &case["q"]), by_name(robot, &case["qd"]), by_name(robot, &case["qdd"]));
        centroidal_momentum_rate(robot, data, &q, &qd, &qdd).unwrap();
        momentum(&format!("{what} fixed"), data, &case["momentum_fixed"]);
        let base = base_of(case);
        centroidal_momentum_rate_floating(robot, data, &base, &q, &qd, &qdd).unwrap();
        momentum(&format!("{what} floating"), data, &case["momentum_floating"]);
    });
}

#[test]
fn centroidal_map_times_velocity_matches_pinocchio() {
    each_case(|what, robot, data, case| {
        let (q, qd) = (by_name(robot, &case["q"]), by_name(robot, &case["qd"]));
        centroidal_map(robot, data, &q, &qd).unwrap();
        let want = &case["momentum_fixed"];
        close(&format!("{what} fixed h linear"), &v3(&data.centroidal_momentum.linear), &f(&want["linear"]), 1e-9);
        close(&format!("{what} fixed h angular"), &v3(&data.centroidal_momentum.angular), &f(&want["angular"]), 1e-9);
        let base = base_of(case);
        centroidal_map_floating(robot, data, &base, &q, &qd).unwrap();
        let want = &case["momentum_floating"];
        close(&format!("{what} floating h linear"), &v3(&data.centroidal_momentum.linear), &f(&want["linear"]), 1e-9);
        close(&format!("{what} floating h angular"), &v3(&data.centroidal_momentum.angular), &f(&want["angular"]), 1e-9);
    });
}

#[test]
fn frame_jacobians_match_pinocchio() {
    let mut n = 0;
    each_case(|what, robot, data, case| {
        let q = by_name(robot, &case["q"]);
        let pose = base_of(case).pose().unwrap();
        for jac in case["jacobians"].as_array().unwrap() {
            let frame = robot.frame(jac["frame"].as_str().unwrap()).unwrap();
            let reference = Reference::parse(jac["reference"].as_str().unwrap()).unwrap();
            frame_jacobian_floating(robot, data, &pose, frame, reference, &q).unwrap();
            let rows = jac["matrix"].as_array().unwrap();
            assert_eq!(rows.len(), 6);
            for (r, row) in rows.iter().enumerate() {
                let got: Vec<f64> = data.frame_jacobian_floating.row(r).iter().copied().collect();
                close(&format!("{what} {} {} row {r}", jac["frame"], jac["reference"]), &got, &f(row), 1e-9);
            }
            n += 1;
        }
    });
    assert!(n >= 5 * 6 * 4, "every Jacobian of the gold file was checked ({n})");
}

fn contacts(what: &str, robot: &Robot, data: &mut Data, case: &Value, key: &str) {
    let want = &case[key];
    let (q, qd, qdd) = (by_name(robot, &case["q"]), by_name(robot, &case["qd"]), by_name(robot, &case["qdd"]));
    let frames: Vec<&str> = want["frames"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
    let cs: Vec<Contact> = frames.iter().map(|n| Contact::flat(robot.frame(n).unwrap())).collect();
    contact_inverse_dynamics(robot, data, &base_of(case), &q, &qd, &qdd, &cs).unwrap();
    close(&format!("{what} {key} tau"), data.tau.as_slice(), &by_name(robot, &want["tau"]), 1e-9);
    for (k, name) in frames.iter().enumerate() {
        let w = &want["contacts"][name];
        close(&format!("{what} {key} {name} force"), &v3(&data.contact_wrench[k].linear), &f(&w["force"]), 1e-9);
        close(&format!("{what} {key} {name} torque"), &v3(&data.contact_wrench[k].angular), &f(&w["torque"]), 1e-9);
    }
}

#[test]
fn contact_inverse_dynamics_matches_the_references() {
    each_case(|what, robot, data, case| {
        contacts(what, robot, data, case, "contact_one");
        contacts(what, robot, data, case, "contact_two");
    });
}
