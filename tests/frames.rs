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
            assert!((absolute[i].rotation - kin.link_rotation[link]).norm() < 1e-13);
        }
        let toe = tree.index("left_toe").unwrap();
        assert!((absolute[toe].translation - kin.point(biped_model::Side::Left, biped_model::LegPoint::Toe)).norm() < 1e-13);
        assert!(tree.is_movable(tree.index("left_knee").unwrap_or(tree.index("left_shank").unwrap())));
        assert!(!tree.is_movable(toe));
    }
}

/// A thesis `Link` indexes the thesis's arrays (`kin.link_com[link]`); `Model::link_index`
/// gives the same link in the robot the general engine runs on. The two orders must name
/// the same bodies: at random configurations every thesis link's pose and CoM from the
/// thesis's kinematics equals the pose and CoM of its robot link from the general engine,
/// and its robot link has the description's mass for its segment.
#[test]
fn thesis_links_and_robot_links_are_the_same_bodies() {
    use biped_model::{kinematics, Data, LegPoint, Side};
    let small = Model::from_file(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/small_biped.yaml"))).unwrap();
    for model in [Model::thesis(), small] {
        let robot = &model.robot;
        let m = &model.description.masses;
        for (link, mass) in Link::ALL.into_iter().zip([m.pelvis, m.thigh, m.shank, m.foot, m.thigh, m.shank, m.foot]) {
            let l = &robot.links[model.link_index(link)];
            let name = if link == Link::Pelvis { robot.root_link() } else { link.name() };
            assert_eq!(l.name, name);
            assert_eq!(l.inertial.mass, mass, "{}", link.name());
            assert_eq!(model.mass(link), mass);
        }
        let mut data = Data::new(robot);
        let mut kin = Kinematics::new();
        let mut rng = common::Rng(17);
        for _ in 0..20 {
            let q = rng.joints(2.5);
            chain::forward_kinematics(&model, &mut kin, &q);
            kinematics::forward_kinematics(robot, &mut data, &q.0).unwrap();
            kinematics::update_link_poses(robot, &mut data);
            for link in Link::ALL {
                let i = model.link_index(link);
                let pose = &data.link_pose[i];
                assert!((pose.translation - kin.link_origin(link)).norm() < 1e-12, "{} origin", link.name());
                assert!((pose.rotation - kin.link_rotation[link]).norm() < 1e-12, "{} rotation", link.name());
                if link != Link::Pelvis {
                    assert!((pose.act(&robot.links[i].inertial.com) - kin.link_com[link]).norm() < 1e-12, "{} CoM", link.name());
                }
            }
        }
        // Per-side arrays are [left, right]; the pelvis frame's x points right.
        let p = model.description.geometry.pelvis_half_width;
        assert_eq!(model.hips, [nalgebra::Vector3::new(-p, 0.0, 0.0), nalgebra::Vector3::new(p, 0.0, 0.0)]);
        chain::forward_kinematics(&model, &mut kin, &biped_model::JointVector::ZERO);
        assert_eq!(kin.points[0][0].x, -p);
        assert_eq!(kin.point(Side::Right, LegPoint::Hip).x, p);
        // θ1…θ4 are the right leg's, in the robot's joint order as in the thesis's.
        assert_eq!(robot.joints[Side::Right.first_joint()].name, model.description.joints[0]);
        assert_eq!(robot.joints[Side::Left.first_joint()].child_link, "left_hip");
    }
}
