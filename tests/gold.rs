//! Every case of `tests/data/gold/reference.json`, both conventions: points and CoM to
//! 1e-12, torques, wrenches and pendulum forces to 1e-9 relative.

mod common;

use biped_model::thesis::pendulum::{generalized_forces, PendulumCoords};
use biped_model::thesis::rnea::{inverse_dynamics, inverse_dynamics_floating, DynamicsWorkspace};
use biped_model::{thesis::chain, BaseState, Convention, JointVector, Kinematics, LegPoint, Link, Side};
use common::*;

fn side_links(side: Side) -> [(Link, &'static str); 3] {
    [(Link::of_leg(side, 0), "thigh"), (Link::of_leg(side, 1), "shank"), (Link::of_leg(side, 2), "foot")]
}

#[test]
fn kinematics_match_gold_in_both_conventions() {
    let gold = gold();
    let cases = gold["kinematics"].as_array().unwrap();
    assert!(cases.len() >= 10);
    for (n, case) in cases.iter().enumerate() {
        let q = JointVector::from_slice(&vec_f64(&case["q"])).unwrap();
        for convention in [Convention::Thesis, Convention::Chained] {
            let model = model_of(&case["params"], convention);
            let mut kin = Kinematics::new();
            chain::forward_kinematics(&model, &mut kin, &q);
            let want = &case[convention.name()];
            for side in Side::BOTH {
                let w = &want[side.name()];
                for p in LegPoint::ALL {
                    let tag = format!("case {n} {} {} {}", convention.name(), side.name(), p.name());
                    assert_close(&tag, kin.point(side, p).as_slice(), &vec_f64(&w[p.name()]), 1e-12);
                }
                for (link, key) in side_links(side) {
                    let tag = format!("case {n} {} {}", convention.name(), link.name());
                    assert_close(&tag, kin.link_com[link as usize].as_slice(), &vec_f64(&w[key]), 1e-12);
                    let rows = w[format!("R_{key}")].as_array().unwrap();
                    let r = &kin.link_rotation[link as usize];
                    for (i, row) in rows.iter().enumerate() {
                        let got: Vec<f64> = (0..3).map(|j| r[(i, j)]).collect();
                        assert_close(&format!("{tag} R row {i}"), &got, &vec_f64(row), 1e-12);
                    }
                }
            }
            let tag = format!("case {n} {} com", convention.name());
            assert_close(&tag, kin.com.as_slice(), &vec_f64(&want["com"]), 1e-12);
        }
    }
}

#[test]
fn fixed_base_inverse_dynamics_matches_pinocchio() {
    let gold = gold();
    let mut ws = DynamicsWorkspace::new();
    for (n, case) in gold["kinematics"].as_array().unwrap().iter().enumerate() {
        let r = &case["rnea_fixed"];
        let model = model_of(&case["params"], Convention::Chained);
        let g = r["g"].as_f64().unwrap();
        assert_eq!(g, model.gravity());
        let q = JointVector::from_slice(&vec_f64(&case["q"])).unwrap();
        let qd = JointVector::from_slice(&vec_f64(&r["qd"])).unwrap();
        let qdd = JointVector::from_slice(&vec_f64(&r["qdd"])).unwrap();
        let tau = inverse_dynamics(&model, &mut ws, &q, &qd, &qdd).unwrap();
        assert_rel(&format!("case {n} tau"), &tau.0, &vec_f64(&r["tau"]), 1e-9);
    }
}

#[test]
fn floating_base_inverse_dynamics_matches_pinocchio() {
    let gold = gold();
    let mut ws = DynamicsWorkspace::new();
    for (n, case) in gold["kinematics"].as_array().unwrap().iter().enumerate() {
        let r = &case["rnea_floating"];
        let model = model_of(&case["params"], Convention::Chained);
        let pose = vec_f64(&r["base_q_xyz_qxyzw"]);
        let base = BaseState {
            position: [pose[0], pose[1], pose[2]],
            orientation: [pose[3], pose[4], pose[5], pose[6]],
            velocity: vec_f64(&r["base_v_local"]).try_into().unwrap(),
            acceleration: vec_f64(&r["base_a_local"]).try_into().unwrap(),
        };
        let q = JointVector::from_slice(&vec_f64(&case["q"])).unwrap();
        let qd = JointVector::from_slice(&vec_f64(&r["qd"])).unwrap();
        let qdd = JointVector::from_slice(&vec_f64(&r["qdd"])).unwrap();
        let (tau, wrench) = inverse_dynamics_floating(&model, &mut ws, &base, &q, &qd, &qdd).unwrap();
        assert_rel(&format!("case {n} tau"), &tau.0, &vec_f64(&r["tau"]), 1e-9);
        assert_rel(&format!("case {n} wrench"), &wrench, &vec_f64(&r["base_wrench_local"]), 1e-9);
    }
}

#[test]
fn pendulum_forces_match_gold() {
    let gold = gold();
    let cases = gold["pendulum"].as_array().unwrap();
    assert!(!cases.is_empty());
    for (n, case) in cases.iter().enumerate() {
        let c = |k: &str| PendulumCoords::from_array(vec_f64(&case[k]).try_into().unwrap());
        let forces = generalized_forces(&c("q"), &c("qd"), &c("qdd"), case["M"].as_f64().unwrap(), case["g"].as_f64().unwrap());
        assert_rel(&format!("pendulum case {n}"), &forces.to_array(), &vec_f64(&case["Q_correct"]), 1e-9);
    }
}
