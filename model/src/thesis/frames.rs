//! The robot's frame tree as URDF, TF and RViz see it: the seven links, the massless
//! link between the two hip joints, and fixed frames at the toe tip and the sole centre.
//! The URDF printed by `biped urdf` (which the node publishes and runs) comes from here;
//! the poses of the frames at a configuration of the chain model are
//! [`chain::frame_poses`](crate::thesis::chain::frame_poses).

use crate::thesis::joints::{LegJoint, Link, Side};
use nalgebra::{Matrix3, Vector3};

/// How a frame hangs from its parent.
#[derive(Clone, Debug, PartialEq)]
pub enum FrameJoint {
    /// The pelvis: the model's reference frame.
    Root,
    /// Moves with joint `index` (θ order), rotating about `axis` (in the parent frame)
    /// around the point `origin` (in the parent frame).
    Revolute { name: String, index: usize, axis: Vector3<f64>, origin: Vector3<f64> },
    /// Rigidly attached at `origin` (in the parent frame), same axes.
    Fixed { name: String, origin: Vector3<f64> },
}

#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub name: String,
    pub parent: Option<usize>,
    pub joint: FrameJoint,
}

/// A frame's pose in the pelvis frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FramePose {
    pub rotation: Matrix3<f64>,
    pub translation: Vector3<f64>,
}

impl Default for FramePose {
    fn default() -> Self {
        FramePose { rotation: Matrix3::identity(), translation: Vector3::zeros() }
    }
}

impl FramePose {
    /// The pose of `child` seen from `self` (TF's parent → child transform).
    pub fn relative(&self, child: &FramePose) -> FramePose {
        let rt = self.rotation.transpose();
        FramePose { rotation: rt * child.rotation, translation: rt * (child.translation - self.translation) }
    }
}

/// Per leg: hip, thigh, shank, foot, toe, sole.
pub const FRAMES_PER_LEG: usize = 6;
pub const NUM_FRAMES: usize = 1 + 2 * FRAMES_PER_LEG;

/// Index of a leg's first frame (its hip) in the frame tree's order.
#[inline(always)]
pub(crate) fn first_frame(side: Side) -> usize {
    1 + side.thesis_leg() * FRAMES_PER_LEG
}

/// The frames in a fixed order: pelvis, then per leg (right first) `<side>_hip`,
/// `<side>_thigh`, `<side>_shank`, `<side>_foot`, `<side>_toe`, `<side>_sole`.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameTree {
    pub frames: Vec<Frame>,
}

impl FrameTree {
    /// The tree of a description whose joint axes are already classified
    /// ([`Model::frame_tree`](crate::thesis::model::Model::frame_tree) of a model).
    pub fn from_parts(description: &crate::io::description::RobotDescription, axes: &[crate::spatial::so3::Axis; 4]) -> FrameTree {
        let g = &description.geometry;
        let hip = |side: Side| Vector3::new(side.sign() * g.pelvis_half_width, 0.0, 0.0);
        let mut frames = vec![Frame { name: Link::Pelvis.name().into(), parent: None, joint: FrameJoint::Root }];
        for side in Side::THESIS_ORDER {
            let base = frames.len();
            let s = side.name();
            let revolute = |j: LegJoint, origin: Vector3<f64>| FrameJoint::Revolute {
                name: description.joints[j.index(side)].clone(),
                index: j.index(side),
                axis: axes[j].unit(),
                origin,
            };
            frames.push(Frame { name: format!("{s}_hip"), parent: Some(0), joint: revolute(LegJoint::HipPitch, hip(side)) });
            frames.push(Frame {
                name: Link::of_leg(side, 0).name().into(),
                parent: Some(base),
                joint: revolute(LegJoint::HipRoll, Vector3::zeros()),
            });
            frames.push(Frame {
                name: Link::of_leg(side, 1).name().into(),
                parent: Some(base + 1),
                joint: revolute(LegJoint::Knee, Vector3::new(0.0, 0.0, -g.thigh_length)),
            });
            frames.push(Frame {
                name: Link::of_leg(side, 2).name().into(),
                parent: Some(base + 2),
                joint: revolute(LegJoint::Ankle, Vector3::new(0.0, 0.0, -g.shank_length)),
            });
            frames.push(Frame {
                name: format!("{s}_toe"),
                parent: Some(base + 3),
                joint: FrameJoint::Fixed { name: format!("{s}_toe_joint"), origin: Vector3::new(0.0, g.foot_length, 0.0) },
            });
            frames.push(Frame {
                name: format!("{s}_sole"),
                parent: Some(base + 3),
                joint: FrameJoint::Fixed {
                    name: format!("{s}_sole_joint"),
                    origin: Vector3::new(0.0, 0.5 * g.foot_length, 0.0),
                },
            });
        }
        FrameTree { frames }
    }

    pub fn index(&self, name: &str) -> Option<usize> {
        self.frames.iter().position(|f| f.name == name)
    }

    /// True for frames that move with a joint (TF publishes those on /tf, the rest once
    /// on /tf_static).
    pub fn is_movable(&self, i: usize) -> bool {
        matches!(self.frames[i].joint, FrameJoint::Revolute { .. })
    }
}
