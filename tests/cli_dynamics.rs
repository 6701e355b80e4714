//! `biped momentum`, `biped jacobian` and `biped torques --floating --contacts` against the
//! Pinocchio references of tests/data/gold/urdf/gold2.json (the JSON other programs read),
//! and their refusals: one line, exit 2.

use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

fn biped(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_biped")).args(args).output().expect("biped runs");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

fn json(args: &[&str]) -> Value {
    let (code, out, err) = biped(args);
    assert_eq!(code, 0, "biped {args:?}: {err}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"))
}

fn gold_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/gold/urdf")
}

fn f(v: &Value) -> Vec<f64> {
    v.as_array().expect("array").iter().map(|x| x.as_f64().expect("number")).collect()
}

fn close(what: &str, got: &[f64], want: &[f64]) {
    assert_eq!(got.len(), want.len(), "{what}");
    for (g, w) in got.iter().zip(want) {
        assert!((g - w).abs() <= 1e-9 * (1.0 + w.abs()), "{what}: got {got:?}, want {want:?}");
    }
}

fn pairs(v: &Value) -> String {
    v.as_object().unwrap().iter().map(|(k, x)| format!("{k}={:?}", x.as_f64().unwrap())).collect::<Vec<_>>().join(",")
}

fn list(v: &Value) -> String {
    f(v).iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(",")
}

/// (robot file, first case) of each robot of gold2.json (mimic joints included).
fn cases() -> Vec<(String, Value)> {
    let gold: Value = serde_json::from_str(&std::fs::read_to_string(gold_dir().join("gold2.json")).unwrap()).unwrap();
    ["bolt", "simple_humanoid_classical", "talos_reduced", "panda", "random_mimic_tree"]
        .iter()
        .map(|r| (gold_dir().join(gold[r]["file"].as_str().unwrap()).to_string_lossy().into_owned(), gold[r]["cases"][0].clone()))
        .collect()
}

#[test]
fn momentum_matches_pinocchio() {
    for (urdf, case) in cases() {
        let (q, qd, qdd) = (pairs(&case["q"]), pairs(&case["qd"]), pairs(&case["qdd"]));
        let out = json(&["momentum", "--config", &urdf, "--q", &q, "--qd", &qd, "--qdd", &qdd]);
        for key in ["linear", "angular", "linear_rate", "angular_rate"] {
            close(&format!("{urdf} fixed {key}"), &f(&out[key]), &f(&case["momentum_fixed"][key]));
        }
        assert_eq!(out.as_object().unwrap().len(), 4, "exactly the four keys: {out}");
        let out = json(&[
            "momentum", "--config", &urdf, "--q", &q, "--qd", &qd, "--qdd", &qdd, "--floating",
            "--base-pose", &list(&case["base_pose"]), "--base-velocity", &list(&case["base_velocity"]),
            "--base-acceleration", &list(&case["base_acceleration"]),
        ]);
        for key in ["linear", "angular", "linear_rate", "angular_rate"] {
            close(&format!("{urdf} floating {key}"), &f(&out[key]), &f(&case["momentum_floating"][key]));
        }
    }
}

#[test]
fn jacobian_matches_pinocchio() {
    for (urdf, case) in cases() {
        let q = pairs(&case["q"]);
        for jac in case["jacobians"].as_array().unwrap() {
            let (frame, reference) = (jac["frame"].as_str().unwrap(), jac["reference"].as_str().unwrap());
            let out = json(&["jacobian", "--config", &urdf, "--frame", frame, "--reference", reference, "--q", &q, "--floating", "--base-pose", &list(&case["base_pose"])]);
            assert_eq!(out["frame"], jac["frame"]);
            assert_eq!(out["reference"], jac["reference"]);
            assert_eq!(out["columns"], jac["columns"]);
            for (r, row) in jac["matrix"].as_array().unwrap().iter().enumerate() {
                close(&format!("{urdf} {frame} {reference} row {r}"), &f(&out["matrix"][r]), &f(row));
            }
        }
        // Root fixed: the joint columns alone, and the columns named.
        let jac = &case["jacobians"][0];
        let out = json(&["jacobian", "--config", &urdf, "--frame", jac["frame"].as_str().unwrap(), "--reference", "local", "--q", &q]);
        assert_eq!(out["columns"].as_array().unwrap()[..], jac["columns"].as_array().unwrap()[6..]);
        assert_eq!(out["matrix"].as_array().unwrap().len(), 6);
    }
}

#[test]
fn torques_with_contacts_match_the_references() {
    for (urdf, case) in cases() {
        let (q, qd, qdd) = (pairs(&case["q"]), pairs(&case["qd"]), pairs(&case["qdd"]));
        for key in ["contact_one", "contact_two"] {
            let want = &case[key];
            let frames: Vec<&str> = want["frames"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
            let out = json(&[
                "torques", "--config", &urdf, "--q", &q, "--qd", &qd, "--qdd", &qdd, "--floating",
                "--base-pose", &list(&case["base_pose"]), "--base-velocity", &list(&case["base_velocity"]),
                "--base-acceleration", &list(&case["base_acceleration"]), "--contacts", &frames.join(","),
            ]);
            for (joint, tau) in want["tau"].as_object().unwrap() {
                close(&format!("{urdf} {key} tau {joint}"), &[out["tau"][joint].as_f64().unwrap()], &[tau.as_f64().unwrap()]);
            }
            for frame in &frames {
                let c = &out["contacts"][frame];
                close(&format!("{urdf} {key} {frame} force"), &f(&c["force"]), &f(&want["contacts"][frame]["force"]));
                close(&format!("{urdf} {key} {frame} torque"), &f(&c["torque"]), &f(&want["contacts"][frame]["torque"]));
                // The centre of pressure, where the contact pushes: −n_y/f_z, n_x/f_z.
                let (fz, n) = (f(&c["force"])[2], f(&c["torque"]));
                if fz > 0.0 {
                    close(&format!("{urdf} {key} {frame} cop"), &f(&c["cop"]), &[-n[1] / fz, n[0] / fz, 0.0]);
                } else {
                    assert!(c["cop"].is_null(), "{c}");
                }
            }
        }
    }
}

#[test]
fn standing_on_two_soles_with_friction() {
    // The thesis robot at rest on both feet: the QP's wrenches carry its weight, every
    // centre of pressure inside the sole.
    let out = json(&["torques", "--q", "0,0,0,0,0,0,0,0", "--floating", "--contacts", "right_foot,left_foot", "--mu", "0.7", "--sole", "0.2,0.1"]);
    let fz: f64 = ["right_foot", "left_foot"].iter().map(|c| f(&out["contacts"][c]["force"])[2]).sum();
    assert!((fz - 6.0 * 9.80665).abs() < 1e-6, "{out}");
    for c in ["right_foot", "left_foot"] {
        let cop = f(&out["contacts"][c]["cop"]);
        assert!(cop[0].abs() <= 0.1 + 1e-9 && cop[1].abs() <= 0.05 + 1e-9, "{c}: {cop:?}");
    }
    assert!(out["solver"]["iterations"].as_u64().is_some(), "{out}");
}

#[test]
fn refusals_are_one_line() {
    let urdf = gold_dir().join("bolt.urdf").to_string_lossy().into_owned();
    for (args, needle) in [
        (vec!["jacobian", "--config", &urdf, "--frame", "nope", "--reference", "local", "--q", "0,0,0,0,0,0"], "no link or frame 'nope'"),
        (vec!["jacobian", "--config", &urdf, "--frame", "FL_FOOT", "--reference", "body", "--q", "0,0,0,0,0,0"], "local, world or local_world_aligned"),
        (vec!["jacobian", "--config", &urdf, "--frame", "FL_FOOT", "--q", "0,0,0,0,0,0"], "--reference is required"),
        (vec!["torques", "--config", &urdf, "--q", "0,0,0,0,0,0", "--contacts", "FL_FOOT"], "needs --floating"),
        (vec!["torques", "--config", &urdf, "--q", "0,0,0,0,0,0", "--floating", "--contacts", "FL_FOOT:knee"], "not a contact kind"),
        (vec!["torques", "--config", &urdf, "--q", "0,0,0,0,0,0", "--floating", "--contacts", "FL_FOOT,FL_FOOT"], "more than once"),
        (vec!["torques", "--config", &urdf, "--q", "0,0,0,0,0,0", "--floating", "--contacts", "FL_FOOT", "--mu", "-1"], "must be a finite number ≥ 0"),
        (vec!["torques", "--config", &urdf, "--q", "0,0,0,0,0,0", "--floating", "--contacts", "FL_FOOT:point", "--sole", "0.1,0.05"], "flat contacts only"),
        (vec!["torques", "--config", &urdf, "--q", "0,0,0,0,0,0", "--floating", "--contacts", "FL_FOOT:point", "--mu", "0.5"], "cannot carry the base's wrench"),
        (vec!["torques", "--config", &urdf, "--q", "0,0,0,0,0,0", "--floating", "--contacts", "FL_FOOT:point,FR_FOOT:point"], "cannot carry the base's wrench"),
        (vec!["momentum", "--config", &urdf, "--q", "0,0,0,0,0,0", "--base-pose", "0,0,0,0,0,0,1"], "needs --floating"),
        (vec!["momentum", "--config", &urdf, "--q", "0,0,0,0,0,0", "--floating", "--base-pose", "0,0,0,0,0,0,0"], "quaternion"),
    ] {
        let (code, out, err) = biped(&args);
        assert_eq!(code, 2, "biped {args:?}: {out} {err}");
        assert!(out.is_empty(), "{out}");
        assert_eq!(err.lines().count(), 1, "one line: {err}");
        assert!(err.contains(needle), "biped {args:?}: {err} (want '{needle}')");
    }
}
