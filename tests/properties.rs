//! Property tests: rotations are rotations, the legs mirror, Jacobians are derivatives.

mod common;

use biped_model::thesis::com::{com_jacobian, com_jacobian_generic};
use biped_model::{thesis::chain, so3, Convention, JointVector, Kinematics, LegPoint, Model, Side, NUM_LINKS};
use nalgebra::Vector3;
use proptest::prelude::*;

fn joints() -> impl Strategy<Value = JointVector> {
    proptest::array::uniform8(-3.2f64..3.2).prop_map(JointVector)
}

fn convention() -> impl Strategy<Value = Convention> {
    prop_oneof![Just(Convention::Thesis), Just(Convention::Chained)]
}

fn models() -> [Model; 2] {
    let small = Model::from_file(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/small_biped.yaml"))).unwrap();
    [Model::thesis(), small]
}

fn fk(model: &Model, q: &JointVector) -> Kinematics {
    let mut kin = Kinematics::new();
    chain::forward_kinematics(model, &mut kin, q);
    kin
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn rodrigues_is_a_rotation(x in -1.0f64..1.0, y in -1.0f64..1.0, z in -1.0f64..1.0, theta in -10.0f64..10.0) {
        let u = Vector3::new(x, y, z);
        prop_assume!(u.norm() > 1e-3);
        let r = so3::rodrigues(&u.normalize(), theta);
        prop_assert!((r.transpose() * r - nalgebra::Matrix3::identity()).norm() < 1e-14);
        prop_assert!((r.determinant() - 1.0).abs() < 1e-14);
        // The axis is fixed by its own rotation.
        prop_assert!((r * u.normalize() - u.normalize()).norm() < 1e-14);
    }

    #[test]
    fn link_orientations_are_rotations(q in joints(), c in convention()) {
        for model in models() {
            let kin = fk(&model.clone().with_convention(c), &q);
            for r in kin.link_rotation.iter().take(NUM_LINKS) {
                prop_assert!((r.transpose() * r - nalgebra::Matrix3::identity()).norm() < 1e-13);
                prop_assert!((r.determinant() - 1.0).abs() < 1e-13);
                let quat = so3::quaternion_xyzw(r);
                let norm: f64 = quat.iter().map(|v| v * v).sum();
                prop_assert!((norm - 1.0).abs() < 1e-14);
                prop_assert!((so3::matrix_from_xyzw(&quat) - r).norm() < 1e-13);
            }
            // Link lengths are preserved by any pose.
            let g = &model.description.geometry;
            for side in Side::BOTH {
                let p = kin.points[side];
                prop_assert!(((p[1] - p[0]).norm() - g.thigh_length).abs() < 1e-13);
                prop_assert!(((p[2] - p[1]).norm() - g.shank_length).abs() < 1e-13);
                prop_assert!(((p[3] - p[2]).norm() - g.foot_length).abs() < 1e-13);
            }
        }
    }

    #[test]
    fn mirrored_angles_give_mirrored_points(q in joints(), c in convention()) {
        for model in models() {
            let model = model.with_convention(c);
            let (a, b) = (fk(&model, &q), fk(&model, &q.mirrored()));
            let mirror = |v: Vector3<f64>| Vector3::new(-v.x, v.y, v.z);
            for side in Side::BOTH {
                for p in LegPoint::ALL {
                    prop_assert!((mirror(a.point(side, p)) - b.point(side.other(), p)).norm() < 1e-13);
                }
            }
            prop_assert!((mirror(a.com) - b.com).norm() < 1e-13);
        }
    }

    #[test]
    fn com_jacobian_matches_finite_differences(q in joints(), c in convention()) {
        for model in models() {
            let model = model.with_convention(c);
            let kin = fk(&model, &q);
            let jac = com_jacobian(&model, &kin);
            let scale = model.description.geometry.thigh_length;
            let h = 1e-6;
            for k in 0..8 {
                let (mut qp, mut qm) = (q, q);
                qp[k] += h;
                qm[k] -= h;
                let fd = (fk(&model, &qp).com - fk(&model, &qm).com) / (2.0 * h);
                prop_assert!((jac.column(k) - fd).norm() < 1e-8 * scale, "column {} {:?} vs {:?}", k, jac.column(k), fd);
            }
        }
    }

    #[test]
    fn fast_chained_jacobian_equals_generic(q in joints()) {
        for model in models() {
            let kin = fk(&model, &q);
            prop_assert!((com_jacobian(&model, &kin) - com_jacobian_generic(&model, &kin)).norm() < 1e-13);
        }
    }

    #[test]
    fn conventions_agree_on_hips_and_knees(q in joints()) {
        let model = Model::thesis();
        let (chained, thesis) = (fk(&model, &q), fk(&model.clone().with_convention(Convention::Thesis), &q));
        for side in Side::BOTH {
            for p in [LegPoint::Hip, LegPoint::Knee, LegPoint::Ankle] {
                prop_assert!((chained.point(side, p) - thesis.point(side, p)).norm() < 1e-13);
            }
        }
    }
}

/// The conventions do differ at the toe once hip roll and knee are both bent (SPEC: up
/// to ~0.35 m on the thesis robot within ±1.2 rad).
#[test]
fn conventions_differ_at_the_toe() {
    let model = Model::thesis();
    let thesis = model.clone().with_convention(Convention::Thesis);
    let mut rng = common::Rng(7);
    let mut largest = 0.0f64;
    for _ in 0..2000 {
        let q = rng.joints(1.2);
        let d = (fk(&model, &q).point(Side::Right, LegPoint::Toe) - fk(&thesis, &q).point(Side::Right, LegPoint::Toe)).norm();
        largest = largest.max(d);
    }
    // Only the ankle axis differs, so the toe moves on a circle of radius F = 0.5 about it.
    assert!(largest > 0.2 && largest < 1.0, "largest toe difference {largest}");
    let mut q = JointVector::ZERO;
    q[1] = 0.8;
    assert!((fk(&model, &q).point(Side::Right, LegPoint::Toe) - fk(&thesis, &q).point(Side::Right, LegPoint::Toe)).norm() < 1e-14);
}

#[test]
fn world_frame_is_a_rigid_motion_of_the_pelvis_frame() {
    let model = Model::thesis();
    let q = common::Rng(3).joints(1.0);
    let kin = fk(&model, &q);
    let rot = so3::rodrigues(&Vector3::new(0.2, -0.4, 0.9).normalize(), 0.7);
    let pos = Vector3::new(1.0, -2.0, 3.0);
    let world = kin.to_world(&rot, &pos);
    for side in Side::BOTH {
        for p in LegPoint::ALL {
            assert!((world.point(side, p) - (rot * kin.point(side, p) + pos)).norm() < 1e-13);
        }
    }
    assert!((world.com - (rot * kin.com + pos)).norm() < 1e-13);
    // Eq 24 without rotation: a plain translation.
    let shifted = kin.to_world(&nalgebra::Matrix3::identity(), &pos);
    assert!((shifted.com - kin.com - pos).norm() < 1e-14);
}
