//! The frame tree behind TF and the URDF: each revolute joint's transform is its URDF
//! origin followed by a rotation about its axis, and composing the tree gives the
//! kinematics' own poses.

mod common;

use biped_model::thesis::frames::{FramePose, FrameJoint, NUM_FRAMES};
use biped_model::{thesis::chain, so3, Convention, Kinematics, Link, Model};

#[test]
fn chained_transforms_are_urdf_joints() {
    let model = Model::thesis();
    let tree = model.frame_tree();
    assert_eq!(tree.frames.len(), NUM_FRAMES);
    let names: Vec<&str> = tree.frames.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(
        names,
        ["pelvis", "right_hip", "right_thigh", "right_shank", "right_foot", "right_toe", "right_sole", "left_hip", "left_thigh", "left_shank", "left_foot", "left_toe", "left_sole"]
    );
    let mut rng = common::Rng(99);
    for _ in 0..50 {
        let q = rng.joints(3.0);
        let mut kin = Kinematics::new();
        chain::forward_kinematics(&model, &mut kin, &q);
        let mut rel = [FramePose::default(); NUM_FRAMES];
        chain::relative_frame_poses(&tree, &kin, &mut rel);
        for (i, frame) in tree.frames.iter().enumerate() {
            match &frame.joint {
                FrameJoint::Revolute { index, axis, origin, name } => {
                    assert_eq!(name, model.joint_name(*index));
                    assert!((rel[i].translation - origin).norm() < 1e-13, "{}", frame.name);
                    assert!((rel[i].rotation - so3::rodrigues(axis, q[*index])).norm() < 1e-13, "{}", frame.name);
                }
                FrameJoint::Fixed { origin, .. } => {
                    assert!((rel[i].translation - origin).norm() < 1e-13);
                    assert!((rel[i].rotation - nalgebra::Matrix3::identity()).norm() < 1e-13);
                }
                FrameJoint::Root => assert!(frame.parent.is_none()),
            }
        }
    }
}

#[test]
fn composing_the_tree_gives_the_link_poses_in_both_conventions() {
    for convention in [Convention::Chained, Convention::Thesis] {
        let model = Model::thesis().with_convention(convention);
        let tree = model.frame_tree();
        let q = common::Rng(5).joints(1.2);
        let mut kin = Kinematics::new();
        chain::forward_kinematics(&model, &mut kin, &q);
        let mut rel = [FramePose::default(); NUM_FRAMES];
        chain::relative_frame_poses(&tree, &kin, &mut rel);
        let mut absolute = [FramePose::default(); NUM_FRAMES];
        for i in 1..NUM_FRAMES {
            let p = absolute[tree.frames[i].parent.unwrap()];
            absolute[i] = FramePose { rotation: p.rotation * rel[i].rotation, translation: p.rotation * rel[i].translation + p.translation };
        }
        for link in Link::ALL {
            let i = tree.index(link.name()).unwrap();
            assert!((absolute[i].translation - kin.link_origin(link)).norm() < 1e-13);
            assert!((absolute[i].rotation - kin.link_rotation[link as usize]).norm() < 1e-13);
        }
        let toe = tree.index("left_toe").unwrap();
        assert!((absolute[toe].translation - kin.point(biped_model::Side::Left, biped_model::LegPoint::Toe)).norm() < 1e-13);
        assert!(tree.is_movable(tree.index("left_knee").unwrap_or(tree.index("left_shank").unwrap())));
        assert!(!tree.is_movable(toe));
    }
}
