//! Properties of the general engine on randomly generated trees (the generator is here,
//! not a fixed file): every joint type, unaligned and aligned axes (negative ones too),
//! rotated joint origins and inertials, massless links, fixed joints anywhere.
//!
//! - FK equals the composition of the URDF's transforms, computed here with nalgebra's
//!   own Euler angles and axis–angle rotations;
//! - the CoM Jacobian equals central differences of the CoM;
//! - M(q) from the CRBA is symmetric positive definite, and RNEA(q, q̇, q̈) − RNEA(q, q̇, 0)
//!   = M q̈; the velocity terms RNEA(q, q̇, 0) − g(q) equal the Lagrangian's
//!   Ṁ q̇ − ½ ∂(q̇ᵀ M q̇)/∂q (finite differences of the CRBA), and g(q) from the CoM
//!   Jacobian equals RNEA(q, 0, 0);
//! - the floating RNEA's columns (unit base or joint accelerations, no velocity, no
//!   gravity) equal the floating CRBA's;
//! - the thesis robot read back from its own URDF gives the thesis model's results.

mod common;

use biped_model::inverse_dynamics::{self, BaseState};
use biped_model::urdf_import::robot_from_urdf;
use biped_model::{centre_of_mass, crba, kinematics, Data, Robot};
use common::random_tree::{random_tree, Tree};
use common::Rng;
use nalgebra::{DVector, Isometry3, Translation3, UnitQuaternion, Vector3};

/// Link l's pose by walking the URDF from the root: origin ∘ joint motion, composed.
fn reference_pose(tree: &Tree, robot: &Robot, q: &[f64], l: usize) -> Isometry3<f64> {
    let Some(spec) = &tree.joints[l] else { return Isometry3::identity() };
    let parent = reference_pose(tree, robot, q, spec.parent);
    let origin = Isometry3::from_parts(Translation3::from(Vector3::from(spec.xyz)), UnitQuaternion::from_euler_angles(spec.rpy[0], spec.rpy[1], spec.rpy[2]));
    let axis = nalgebra::Unit::new_normalize(Vector3::from(spec.axis));
    let motion = match spec.kind {
        "fixed" => Isometry3::identity(),
        kind => {
            let v = q[robot.joint_index(&format!("j{l}")).unwrap()];
            if kind == "prismatic" {
                Isometry3::from_parts(Translation3::from(axis.into_inner() * v), UnitQuaternion::identity())
            } else {
                Isometry3::from_parts(Translation3::identity(), UnitQuaternion::from_axis_angle(&axis, v))
            }
        }
    };
    parent * origin * motion
}

fn random_values(rng: &mut Rng, n: usize, a: f64) -> Vec<f64> {
    (0..n).map(|_| rng.uniform(-a, a)).collect()
}

fn trees() -> Vec<(Tree, Robot)> {
    let mut rng = Rng(2024);
    (0..40)
        .map(|k| {
            let tree = random_tree(&mut rng, 2 + k % 14, false);
            let robot = robot_from_urdf(&tree.urdf).unwrap_or_else(|e| panic!("tree {k}: {e}\n{}", tree.urdf));
            (tree, robot)
        })
        .collect()
}

#[test]
fn fk_is_the_composition_of_the_urdf_transforms() {
    let mut rng = Rng(5);
    for (tree, robot) in trees() {
        let mut data = Data::new(&robot);
        for _ in 0..5 {
            let q = random_values(&mut rng, robot.nq(), 3.0);
            kinematics::forward_kinematics(&robot, &mut data, &q).unwrap();
            kinematics::update_link_poses(&robot, &mut data);
            for l in 0..tree.joints.len() {
                let want = reference_pose(&tree, &robot, &q, l);
                let i = robot.link_index(&format!("l{l}")).unwrap();
                let got = &data.link_pose[i];
                assert!((got.translation - want.translation.vector).norm() < 1e-12, "link l{l} position");
                assert!((got.rotation - want.rotation.to_rotation_matrix().into_inner()).norm() < 1e-12, "link l{l} rotation");
            }
        }
    }
}

#[test]
fn com_jacobian_equals_finite_differences() {
    let mut rng = Rng(6);
    for (_, robot) in trees() {
        let n = robot.nq();
        if n == 0 {
            continue;
        }
        let mut data = Data::new(&robot);
        let q = random_values(&mut rng, n, 3.0);
        centre_of_mass::com_jacobian(&robot, &mut data, &q).unwrap();
        let jac = data.com_jacobian.clone();
        let h = 1e-6;
        for j in 0..n {
            let mut qp = q.clone();
            qp[j] += h;
            kinematics::forward_kinematics(&robot, &mut data, &qp).unwrap();
            let cp = data.com;
            qp[j] -= 2.0 * h;
            kinematics::forward_kinematics(&robot, &mut data, &qp).unwrap();
            let fd = (cp - data.com) / (2.0 * h);
            assert!((jac.column(j) - fd).norm() < 1e-8, "column {j}: {} vs {fd}", jac.column(j));
        }
        let qd = random_values(&mut rng, n, 1.0);
        let v = centre_of_mass::com_velocity(&robot, &mut data, &q, &qd).unwrap();
        assert!((v - &jac * DVector::from_column_slice(&qd)).norm() < 1e-12);
    }
}

fn mass_matrix(robot: &Robot, data: &mut Data, q: &[f64]) -> nalgebra::DMatrix<f64> {
    crba::crba(robot, data, q).unwrap();
    data.mass_matrix.clone()
}

#[test]
fn mass_matrix_is_spd_and_rnea_splits_into_its_terms() {
    let mut rng = Rng(7);
    for (_, robot) in trees() {
        let n = robot.nq();
        if n == 0 {
            continue;
        }
        let mut data = Data::new(&robot);
        for _ in 0..3 {
            let (q, qd, qdd) = (random_values(&mut rng, n, 3.0), random_values(&mut rng, n, 2.0), random_values(&mut rng, n, 2.0));
            let m = mass_matrix(&robot, &mut data, &q);
            assert!((&m - m.transpose()).norm() < 1e-12 * m.norm(), "symmetric");
            assert!(m.clone().cholesky().is_some(), "positive definite:\n{m}");
            let tau = |data: &mut Data, qd: &[f64], qdd: &[f64]| {
                inverse_dynamics::rnea(&robot, data, &q, qd, qdd).unwrap();
                data.tau.clone()
            };
            let zeros = vec![0.0; n];
            let full = tau(&mut data, &qd, &qdd);
            let bias = tau(&mut data, &qd, &zeros);
            let g_rnea = tau(&mut data, &zeros, &zeros);
            let scale = 1.0 + full.norm();
            assert!((&full - &bias - &m * DVector::from_column_slice(&qdd)).norm() < 1e-10 * scale, "RNEA − bias = M q̈");
            inverse_dynamics::gravity_torques(&robot, &mut data, &q).unwrap();
            assert!((&data.tau - &g_rnea).norm() < 1e-10 * (1.0 + g_rnea.norm()), "g(q) from the CoM Jacobian = RNEA(q, 0, 0)");
            // Lagrange: C q̇ = Ṁ q̇ − ½ ∂(q̇ᵀ M q̇)/∂q, by central differences of the CRBA.
            let h = 1e-6;
            let v = DVector::from_column_slice(&qd);
            let shifted = |data: &mut Data, dir: &[f64], s: f64| {
                let qs: Vec<f64> = q.iter().zip(dir).map(|(a, b)| a + s * b).collect();
                mass_matrix(&robot, data, &qs)
            };
            let m_dot = (shifted(&mut data, &qd, h) - shifted(&mut data, &qd, -h)) / (2.0 * h);
            let mut grad = DVector::zeros(n);
            for k in 0..n {
                let mut e = vec![0.0; n];
                e[k] = 1.0;
                let mp = shifted(&mut data, &e, h);
                let mm = shifted(&mut data, &e, -h);
                grad[k] = ((v.transpose() * mp * &v)[0] - (v.transpose() * mm * &v)[0]) / (2.0 * h);
            }
            let c_qd = &m_dot * &v - grad * 0.5;
            let velocity_terms = &bias - &g_rnea;
            assert!((&velocity_terms - &c_qd).norm() < 1e-6 * (1.0 + c_qd.norm()), "C q̇: {velocity_terms} vs {c_qd}");
        }
    }
}

/// The floating gravity vector (from the CoM columns) equals the floating RNEA at rest.
#[test]
fn floating_gravity_is_rnea_at_rest() {
    let mut rng = Rng(11);
    for (_, robot) in trees() {
        let n = robot.nq();
        let mut data = Data::new(&robot);
        let q = random_values(&mut rng, n, 3.0);
        let v = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
        let base = BaseState { orientation: v, position: [0.1, 0.2, 0.3], ..BaseState::default() };
        let zeros = vec![0.0; n];
        let wrench = inverse_dynamics::rnea_floating(&robot, &mut data, &base, &q, &zeros, &zeros).unwrap();
        let tau = data.tau.clone();
        let g_wrench = inverse_dynamics::gravity_torques_floating(&robot, &mut data, &base, &q).unwrap();
        for k in 0..6 {
            assert!((wrench[k] - g_wrench[k]).abs() < 1e-10 * (1.0 + wrench[k].abs()), "wrench {k}: {wrench:?} vs {g_wrench:?}");
        }
        assert!((&tau - &data.tau).norm() < 1e-10 * (1.0 + tau.norm()), "{tau} vs {}", data.tau);
    }
}

#[test]
fn floating_rnea_columns_are_the_floating_crba() {
    let mut rng = Rng(8);
    for (_, robot) in trees() {
        let robot = robot.with_gravity(0.0);
        let n = robot.nq();
        let mut data = Data::new(&robot);
        let q = random_values(&mut rng, n, 3.0);
        crba::crba_floating(&robot, &mut data, &q).unwrap();
        let m = data.mass_matrix_floating.clone();
        assert!((&m - m.transpose()).norm() < 1e-12 * m.norm());
        assert!(m.clone().cholesky().is_some(), "positive definite");
        let orientation = {
            let v = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
            let s = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            v.map(|x| x / s)
        };
        let zeros = vec![0.0; n];
        for col in 0..6 + n {
            let mut base = BaseState { orientation, position: [0.3, -0.2, 1.0], ..BaseState::default() };
            let mut qdd = zeros.clone();
            if col < 6 {
                base.acceleration[col] = 1.0;
            } else {
                qdd[col - 6] = 1.0;
            }
            let wrench = inverse_dynamics::rnea_floating(&robot, &mut data, &base, &q, &zeros, &qdd).unwrap();
            let got: Vec<f64> = wrench.iter().copied().chain(data.tau.iter().copied()).collect();
            for (r, g) in got.iter().enumerate() {
                assert!((g - m[(r, col)]).abs() < 1e-10 * (1.0 + m.norm()), "column {col} row {r}: {g} vs {}", m[(r, col)]);
            }
        }
    }
}

/// The thesis model's URDF (`biped urdf`) read back by the URDF importer gives the same
/// link poses, CoM and torques as the thesis model itself (which the gold file checks).
#[test]
fn the_thesis_robot_read_back_from_its_urdf_agrees() {
    let small = biped_model::Model::from_file(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/small_biped.yaml"))).unwrap();
    let mut rng = Rng(9);
    for model in [biped_model::Model::thesis(), small] {
        let robot = robot_from_urdf(&biped_model::io::urdf_export::urdf(&model, "", "pelvis")).unwrap().with_gravity(model.gravity());
        let mut data = Data::new(&robot);
        let mut kin = biped_model::Kinematics::new();
        let mut ws = biped_model::DynamicsWorkspace::new();
        for _ in 0..10 {
            let q = rng.joints(2.0);
            let qd = rng.joints(1.0);
            let by_name = |values: &biped_model::JointVector| -> Vec<f64> {
                robot.joints.iter().map(|j| values[model.joint_index(&j.name).unwrap()]).collect()
            };
            biped_model::thesis::chain::forward_kinematics(&model, &mut kin, &q);
            kinematics::forward_kinematics(&robot, &mut data, &by_name(&q)).unwrap();
            kinematics::update_link_poses(&robot, &mut data);
            assert!((data.com - kin.com).norm() < 1e-12, "CoM");
            for side in biped_model::Side::BOTH {
                let foot = &data.link_pose[robot.link_index(&format!("{}_foot", side.name())).unwrap()];
                assert!((foot.translation - kin.point(side, biped_model::LegPoint::Ankle)).norm() < 1e-12, "ankle");
                let toe = &data.link_pose[robot.link_index(&format!("{}_toe", side.name())).unwrap()];
                assert!((toe.translation - kin.point(side, biped_model::LegPoint::Toe)).norm() < 1e-12, "toe");
            }
            let tau = biped_model::thesis::rnea::inverse_dynamics(&model, &mut ws, &q, &qd, &qd).unwrap();
            inverse_dynamics::rnea(&robot, &mut data, &by_name(&q), &by_name(&qd), &by_name(&qd)).unwrap();
            let want = by_name(&tau);
            for (g, w) in data.tau.iter().zip(&want) {
                assert!((g - w).abs() < 1e-10 * (1.0 + w.abs()), "torque {g} vs {w}");
            }
        }
    }
}

/// A free-flying root: FK in the world is the root pose composed with the root-frame FK,
/// and the floating CoM Jacobian (local base twist first, as Pinocchio's free-flyer) is
/// the derivative of the world CoM under each base motion and each joint.
#[test]
fn floating_fk_and_com_jacobian_match_differences() {
    use biped_model::Transform;
    let mut rng = Rng(10);
    for (tree, robot) in trees().into_iter().take(15) {
        let n = robot.nq();
        let mut data = Data::new(&robot);
        let q = random_values(&mut rng, n, 3.0);
        let rot = UnitQuaternion::from_euler_angles(rng.uniform(-3.0, 3.0), rng.uniform(-1.5, 1.5), rng.uniform(-3.0, 3.0));
        let base = Transform::new(rot.to_rotation_matrix().into_inner(), Vector3::new(0.4, -0.3, 1.2));
        kinematics::forward_kinematics_floating(&robot, &mut data, &base, &q).unwrap();
        kinematics::update_link_poses(&robot, &mut data);
        let base_iso = Isometry3::from_parts(Translation3::from(base.translation), rot);
        for l in 0..tree.joints.len() {
            let want = base_iso * reference_pose(&tree, &robot, &q, l);
            let got = &data.link_pose[robot.link_index(&format!("l{l}")).unwrap()];
            assert!((got.translation - want.translation.vector).norm() < 1e-12, "world link l{l}");
        }
        centre_of_mass::com_jacobian_floating(&robot, &mut data, &base, &q).unwrap();
        let jac = data.com_jacobian_floating.clone();
        let world_com = |data: &mut Data, b: &Transform, q: &[f64]| {
            kinematics::forward_kinematics_floating(&robot, data, b, q).unwrap();
            data.com
        };
        let h = 1e-6;
        for col in 0..6 + n {
            let moved = |s: f64| -> (Transform, Vec<f64>) {
                let mut b = base;
                let mut qs = q.clone();
                match col {
                    0..=2 => b.translation += base.rotation.column(col) * s,
                    3..=5 => {
                        let axis = nalgebra::Unit::new_normalize(Vector3::ith(col - 3, 1.0));
                        b.rotation = base.rotation * UnitQuaternion::from_axis_angle(&axis, s).to_rotation_matrix().into_inner();
                    }
                    _ => qs[col - 6] += s,
                }
                (b, qs)
            };
            let (bp, qp) = moved(h);
            let (bm, qm) = moved(-h);
            let fd = (world_com(&mut data, &bp, &qp) - world_com(&mut data, &bm, &qm)) / (2.0 * h);
            assert!((jac.column(col) - fd).norm() < 1e-8, "column {col}: {} vs {fd}", jac.column(col));
        }
    }
}

/// The order hint changes only the search, never the answer: every name (and names
/// the robot does not have) from every hint, against the plain scan.
#[test]
fn joint_lookup_with_a_hint_finds_what_the_scan_finds() {
    for (_, robot) in trees() {
        let mut names: Vec<String> = robot.joint_names().map(str::to_string).collect();
        names.push("no_such_joint".into());
        names.push(String::new());
        for name in &names {
            let want = robot.joints.iter().position(|j| &j.name == name);
            for hint in 0..robot.joints.len() + 2 {
                assert_eq!(robot.joint_index_from(name, hint).map(|j| j.index()), want, "{name} from {hint}");
            }
        }
    }
}
