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
    assert!(n >= 8, "bolt, the humanoid, panda, talos_reduced, four random trees: {n} URDFs");
}

// ---- Random trees with mimic joints -------------------------------------------------
//
// Each tree is written twice: with its <mimic> tags and without (every joint independent,
// the engine checked against Pinocchio in urdf_gold.rs). G and the offsets are composed
// here from the tags, independently of the engine's resolution; then the mimic robot's
// results in independent coordinates must be the plain robot's at q_full = G q + o,
// folded with G.

use biped_model::{centre_of_mass, crba};
use common::Rng;
use nalgebra::{DMatrix, DVector};

struct MimicTree {
    with_tags: String,
    without: String,
    /// Per joint name: (primary, multiplier, offset) as written.
    tags: std::collections::HashMap<String, (String, f64, f64)>,
}

fn random_mimic_tree(rng: &mut Rng, n_links: usize) -> MimicTree {
    let mut links = String::new();
    let mut joints = Vec::new();
    for l in 0..n_links {
        let (a, b) = (rng.uniform(0.01, 0.4), rng.uniform(0.01, 0.4));
        let c = rng.uniform((a - b).abs() + 1e-3, a + b);
        links += &format!(
            "<link name=\"l{l}\"><inertial><origin xyz=\"{:?} {:?} {:?}\" rpy=\"{:?} {:?} {:?}\"/><mass value=\"{:?}\"/>\
             <inertia ixx=\"{a:?}\" ixy=\"0\" ixz=\"0\" iyy=\"{b:?}\" iyz=\"0\" izz=\"{c:?}\"/></inertial></link>\n",
            rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2),
            rng.uniform(-3.0, 3.0), rng.uniform(-1.5, 1.5), rng.uniform(-3.0, 3.0), rng.uniform(0.2, 3.0)
        );
        if l == 0 {
            continue;
        }
        let kind = ["revolute", "revolute", "continuous", "prismatic", "fixed"][(rng.next_u64() % 5) as usize];
        let axis = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0) + 1.5];
        let parent = (rng.next_u64() % l as u64) as usize;
        joints.push((format!("j{l}"), kind, format!(
            "<parent link=\"l{parent}\"/><child link=\"l{l}\"/><origin xyz=\"{:?} {:?} {:?}\" rpy=\"{:?} {:?} {:?}\"/>\
             <axis xyz=\"{:?} {:?} {:?}\"/><limit lower=\"-3\" upper=\"3\" effort=\"10\" velocity=\"5\"/>",
            rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5),
            rng.uniform(-3.0, 3.0), rng.uniform(-1.5, 1.5), rng.uniform(-3.0, 3.0), axis[0], axis[1], axis[2]
        )));
    }
    // Mimics follow joints earlier in a random permutation: chains, primaries later in the
    // file, never a cycle; a tag on a fixed joint (ignored) now and then.
    let mut order: Vec<usize> = (0..joints.len()).collect();
    for i in (1..order.len()).rev() {
        order.swap(i, (rng.next_u64() % (i as u64 + 1)) as usize);
    }
    let mut tags = std::collections::HashMap::new();
    let mut tag_text = vec![String::new(); joints.len()];
    for k in 1..order.len() {
        let j = order[k];
        let candidates: Vec<usize> = order[..k].iter().copied().filter(|&p| joints[p].1 != "fixed").collect();
        if candidates.is_empty() || rng.next_u64() % 5 >= 2 {
            continue;
        }
        let p = candidates[(rng.next_u64() % candidates.len() as u64) as usize];
        let (m, o) = (rng.uniform(-2.0, 2.0), rng.uniform(-0.5, 0.5));
        tag_text[j] = format!("<mimic joint=\"{}\" multiplier=\"{m:?}\" offset=\"{o:?}\"/>", joints[p].0);
        if joints[j].1 != "fixed" {
            tags.insert(joints[j].0.clone(), (joints[p].0.clone(), m, o));
        }
    }
    let write = |with: bool| {
        let mut s = format!("<robot name=\"mimic_tree\">\n{links}");
        for (i, (name, kind, body)) in joints.iter().enumerate() {
            s += &format!("<joint name=\"{name}\" type=\"{kind}\">{body}{}</joint>\n", if with { tag_text[i].as_str() } else { "" });
        }
        s + "</robot>\n"
    };
    MimicTree { with_tags: write(true), without: write(false), tags }
}

/// G (njoints × nv) and o of the plain robot's joints from the tags: q_full = G q + o.
fn g_and_offset(tree: &MimicTree, mimic: &Robot, plain: &Robot) -> (DMatrix<f64>, DVector<f64>) {
    fn resolve(tags: &std::collections::HashMap<String, (String, f64, f64)>, j: &str) -> (String, f64, f64) {
        match tags.get(j) {
            None => (j.to_string(), 1.0, 0.0),
            Some((p, m, o)) => {
                let (end, m2, o2) = resolve(tags, p);
                (end, m * m2, m * o2 + o)
            }
        }
    }
    let mut g = DMatrix::zeros(plain.njoints(), mimic.nv());
    let mut o = DVector::zeros(plain.njoints());
    for (i, joint) in plain.joints.iter().enumerate() {
        let (end, m, off) = resolve(&tree.tags, &joint.name);
        g[(i, mimic.dof_index(&end).expect("a chain ends at an independent joint").0)] = m;
        o[i] = off;
    }
    (g, o)
}

fn rel_close(what: &str, got: &[f64], want: &[f64], tol: f64) {
    let scale = want.iter().fold(1.0f64, |a, w| a.max(w.abs()));
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((g - w).abs() <= tol * scale, "{what}[{i}]: got {g}, want {w}");
    }
}

#[test]
fn random_mimic_trees_are_the_plain_trees_folded_with_g() {
    let mut rng = Rng(17);
    let mut mimic_trees = 0;
    for k in 0..30 {
        let tree = random_mimic_tree(&mut rng, 3 + k % 13);
        let mimic = biped_model::urdf_import::robot_from_urdf(&tree.with_tags).unwrap_or_else(|e| panic!("tree {k}: {e}\n{}", tree.with_tags));
        let plain = biped_model::urdf_import::robot_from_urdf(&tree.without).unwrap();
        assert_eq!(mimic.njoints(), plain.njoints());
        assert_eq!(mimic.nv(), plain.njoints() - tree.tags.len(), "tree {k}: one coordinate less per mimic joint");
        assert!(mimic.warnings.is_empty(), "tree {k}: {:?}", mimic.warnings);
        mimic_trees += usize::from(!tree.tags.is_empty());
        let (g, o) = g_and_offset(&tree, &mimic, &plain);
        let (mut dm, mut dp) = (Data::new(&mimic), Data::new(&plain));
        let nv = mimic.nv();
        for s in 0..3 {
            let what = format!("tree {k} state {s}");
            let v = |rng: &mut Rng, a: f64| DVector::from_fn(nv, |_, _| rng.uniform(-a, a));
            let (q, qd, qdd) = (v(&mut rng, 2.0), v(&mut rng, 2.0), v(&mut rng, 3.0));
            let (qf, qdf, qddf) = (&g * &q + &o, &g * &qd, &g * &qdd);

            kinematics::forward_kinematics(&mimic, &mut dm, q.as_slice()).unwrap();
            kinematics::update_link_poses(&mimic, &mut dm);
            kinematics::forward_kinematics(&plain, &mut dp, qf.as_slice()).unwrap();
            kinematics::update_link_poses(&plain, &mut dp);
            for (l, (a, b)) in dm.link_pose.iter().zip(&dp.link_pose).enumerate() {
                rel_close(&format!("{what} link {l}"), a.translation.as_slice(), b.translation.as_slice(), 1e-12);
                rel_close(&format!("{what} link {l} R"), a.rotation.as_slice(), b.rotation.as_slice(), 1e-12);
            }
            rel_close(&format!("{what} com"), dm.com.as_slice(), dp.com.as_slice(), 1e-12);

            inverse_dynamics::rnea(&mimic, &mut dm, q.as_slice(), qd.as_slice(), qdd.as_slice()).unwrap();
            inverse_dynamics::rnea(&plain, &mut dp, qf.as_slice(), qdf.as_slice(), qddf.as_slice()).unwrap();
            let tau = dm.tau.clone();
            rel_close(&format!("{what} rnea = Gᵀ rnea_full"), tau.as_slice(), (g.transpose() * &dp.tau).as_slice(), 1e-10);

            let base = BaseState {
                position: [0.1, -0.2, 0.3],
                orientation: [0.2, -0.1, 0.3, 0.9],
                velocity: [0.3, -0.1, 0.2, 0.5, -0.4, 0.1],
                acceleration: [-0.2, 0.4, 0.1, 0.3, 0.2, -0.5],
            };
            let wm = inverse_dynamics::rnea_floating(&mimic, &mut dm, &base, q.as_slice(), qd.as_slice(), qdd.as_slice()).unwrap();
            let wp = inverse_dynamics::rnea_floating(&plain, &mut dp, &base, qf.as_slice(), qdf.as_slice(), qddf.as_slice()).unwrap();
            rel_close(&format!("{what} floating tau"), dm.tau.as_slice(), (g.transpose() * &dp.tau).as_slice(), 1e-10);
            rel_close(&format!("{what} base wrench"), &wm, &wp, 1e-10);

            crba::crba(&mimic, &mut dm, q.as_slice()).unwrap();
            crba::crba(&plain, &mut dp, qf.as_slice()).unwrap();
            let m = dm.mass_matrix.clone();
            rel_close(&format!("{what} M symmetric"), m.as_slice(), m.transpose().as_slice(), 1e-14);
            rel_close(&format!("{what} M = Gᵀ M G"), m.as_slice(), (g.transpose() * &dp.mass_matrix * &g).as_slice(), 1e-10);
            // τ(q, q̇, q̈) − τ(q, q̇, 0) = M q̈ in the independent coordinates.
            inverse_dynamics::rnea(&mimic, &mut dm, q.as_slice(), qd.as_slice(), &vec![0.0; nv]).unwrap();
            rel_close(&format!("{what} rnea − bias = M q̈"), (&tau - &dm.tau).as_slice(), (&m * &qdd).as_slice(), 1e-9);

            crba::crba_floating(&mimic, &mut dm, q.as_slice()).unwrap();
            crba::crba_floating(&plain, &mut dp, qf.as_slice()).unwrap();
            let mut g6 = DMatrix::zeros(6 + plain.njoints(), 6 + nv);
            g6.view_mut((0, 0), (6, 6)).fill_with_identity();
            g6.view_mut((6, 6), (plain.njoints(), nv)).copy_from(&g);
            rel_close(&format!("{what} floating M"), dm.mass_matrix_floating.as_slice(), (g6.transpose() * &dp.mass_matrix_floating * &g6).as_slice(), 1e-10);

            inverse_dynamics::gravity_torques(&mimic, &mut dm, q.as_slice()).unwrap();
            let grav = dm.tau.clone();
            inverse_dynamics::rnea(&mimic, &mut dm, q.as_slice(), &vec![0.0; nv], &vec![0.0; nv]).unwrap();
            rel_close(&format!("{what} g(q) = rnea(q, 0, 0)"), grav.as_slice(), dm.tau.as_slice(), 1e-10);

            // The CoM Jacobian in independent coordinates: central differences of the CoM.
            centre_of_mass::com_jacobian(&mimic, &mut dm, q.as_slice()).unwrap();
            let jac = dm.com_jacobian.clone();
            let h = 1e-6;
            for d in 0..nv {
                let mut qp = q.clone();
                qp[d] += h;
                kinematics::forward_kinematics(&mimic, &mut dm, qp.as_slice()).unwrap();
                let cp = dm.com;
                qp[d] -= 2.0 * h;
                kinematics::forward_kinematics(&mimic, &mut dm, qp.as_slice()).unwrap();
                let fd = (cp - dm.com) / (2.0 * h);
                rel_close(&format!("{what} CoM Jacobian column {d}"), jac.column(d).as_slice(), fd.as_slice(), 1e-7);
            }
        }
    }
    assert!(mimic_trees >= 20, "only {mimic_trees} of the trees had a mimic joint");
}

/// A value given by name for a mimic joint is used for its kinematics (as
/// robot_state_publisher does): the full joint vector is taken as given.
#[test]
fn a_mimic_joint_named_keeps_its_own_value() {
    let urdf = std::fs::read_to_string(gold_dir().join("panda.urdf")).unwrap();
    let robot = biped_model::urdf_import::robot_from_urdf(&urdf).unwrap();
    let mut full = vec![0.0; robot.njoints()];
    robot.joint_values_from_pairs(&[("panda_finger_joint1", 0.03)], "q", true, &mut full).unwrap();
    let f2 = robot.joint_index("panda_finger_joint2").unwrap();
    assert_eq!(full[f2], 0.03, "not named: follows its primary");
    robot.joint_values_from_pairs(&[("panda_finger_joint1", 0.03), ("panda_finger_joint2", 0.01)], "q", true, &mut full).unwrap();
    assert_eq!(full[f2], 0.01, "named: its own value");
    // The finger's link moves along its axis by exactly the value given, through the CLI too.
    let fk = biped(&["fk", "--config", gold_dir().join("panda.urdf").to_str().unwrap(), "--q", "panda_finger_joint1=0.03,panda_finger_joint2=0.01"]);
    let fk0 = biped(&["fk", "--config", gold_dir().join("panda.urdf").to_str().unwrap(), "--q", "panda_finger_joint1=0.03,panda_finger_joint2=0"]);
    let (a, b) = (f(&fk["links"]["panda_rightfinger"]["position"]), f(&fk0["links"]["panda_rightfinger"]["position"]));
    let moved = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
    assert!((moved - 0.01).abs() < 1e-12, "the right finger moved {moved} m for 0.01 m");
    let left = |v: &Value| f(&v["links"]["panda_leftfinger"]["position"]);
    close("left finger unchanged", &left(&fk), &left(&fk0), 1e-15);
}
