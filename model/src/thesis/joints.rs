//! Joint indexing: which of the eight joints is which, and a vector type that holds one
//! value per joint in the model's order (θ1 … θ8 of the thesis).

use std::ops::{Index, IndexMut};

pub const NUM_JOINTS: usize = 8;
pub const JOINTS_PER_LEG: usize = 4;

/// A leg. Per-side arrays (`[T; 2]`) hold [left, right], as the node's feet and REP-120's
/// `l_`/`r_` pairs do, and are indexed by a `Side` (`points[Side::Left]`). The thesis numbers
/// the right leg first: θ1…θ4 are the right leg's joints, θ5…θ8 the left's
/// ([`Side::first_joint`]), and its links and frames follow that order ([`Side::THESIS_ORDER`]).
///
/// ```
/// use biped_model::Side;
/// let hips = ["left hip", "right hip"];
/// assert_eq!(hips[Side::Left], "left hip");
/// assert_eq!((Side::Right.first_joint(), Side::Left.first_joint()), (0, 4));
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Side {
    Left,
    Right,
}

impl Side {
    /// Both sides in array order: [left, right].
    pub const BOTH: [Side; 2] = [Side::Left, Side::Right];
    /// Both sides in the thesis's order (θ1…θ4 on the right leg first): the order of its
    /// joints, links, frames and printed outputs.
    pub const THESIS_ORDER: [Side; 2] = [Side::Right, Side::Left];

    /// The position in a per-side array: 0 left, 1 right.
    #[inline(always)]
    pub fn index(self) -> usize {
        match self {
            Side::Left => 0,
            Side::Right => 1,
        }
    }

    /// The leg's position in the thesis's numbering: 0 right, 1 left.
    #[inline(always)]
    pub(crate) fn thesis_leg(self) -> usize {
        match self {
            Side::Right => 0,
            Side::Left => 1,
        }
    }

    /// +1 for the right leg (the pelvis frame's x points right), −1 for the left.
    pub fn sign(self) -> f64 {
        match self {
            Side::Right => 1.0,
            Side::Left => -1.0,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Side::Right => "right",
            Side::Left => "left",
        }
    }

    pub fn other(self) -> Side {
        match self {
            Side::Right => Side::Left,
            Side::Left => Side::Right,
        }
    }

    /// Index of this leg's first joint in a [`JointVector`].
    #[inline(always)]
    pub fn first_joint(self) -> usize {
        self.thesis_leg() * JOINTS_PER_LEG
    }

    /// Index of this leg's first link (its thigh) in `Link` order.
    #[inline(always)]
    pub(crate) fn first_link(self) -> usize {
        1 + self.thesis_leg() * 3
    }
}

impl<T> Index<Side> for [T; 2] {
    type Output = T;
    #[inline(always)]
    fn index(&self, side: Side) -> &T {
        &self[side.index()]
    }
}

impl<T> IndexMut<Side> for [T; 2] {
    #[inline(always)]
    fn index_mut(&mut self, side: Side) -> &mut T {
        &mut self[side.index()]
    }
}

/// A joint's role within its leg, in chain order from the pelvis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum LegJoint {
    HipPitch = 0,
    HipRoll = 1,
    Knee = 2,
    Ankle = 3,
}

impl<T> Index<LegJoint> for [T; JOINTS_PER_LEG] {
    type Output = T;
    #[inline(always)]
    fn index(&self, joint: LegJoint) -> &T {
        &self[joint as usize]
    }
}

impl LegJoint {
    pub const ALL: [LegJoint; 4] = [LegJoint::HipPitch, LegJoint::HipRoll, LegJoint::Knee, LegJoint::Ankle];

    pub fn name(self) -> &'static str {
        match self {
            LegJoint::HipPitch => "hip_pitch",
            LegJoint::HipRoll => "hip_roll",
            LegJoint::Knee => "knee",
            LegJoint::Ankle => "ankle",
        }
    }

    pub fn index(self, side: Side) -> usize {
        side.first_joint() + self as usize
    }
}

/// One value per joint, in model order: right hip pitch, right hip roll, right knee,
/// right ankle, then the same for the left leg. Names are mapped to this order by the
/// model (`Model::joint_index`), never by position in a message.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct JointVector(pub [f64; NUM_JOINTS]);

impl JointVector {
    pub const ZERO: JointVector = JointVector([0.0; NUM_JOINTS]);

    pub fn from_slice(values: &[f64]) -> Result<JointVector, crate::Error> {
        let array: [f64; NUM_JOINTS] = values.try_into().map_err(|_| crate::Error::WrongLength {
            what: "joint vector",
            expected: NUM_JOINTS,
            got: values.len(),
        })?;
        Ok(JointVector(array))
    }

    /// The first non-finite entry, if any: every algorithm's input must be finite.
    pub fn first_non_finite(&self) -> Option<usize> {
        self.0.iter().position(|v| !v.is_finite())
    }

    pub fn leg(&self, side: Side) -> [f64; JOINTS_PER_LEG] {
        let i = side.first_joint();
        [self.0[i], self.0[i + 1], self.0[i + 2], self.0[i + 3]]
    }

    pub fn dot(&self, other: &JointVector) -> f64 {
        self.0.iter().zip(other.0.iter()).map(|(a, b)| a * b).sum()
    }

    /// The joint angles of the mirrored pose (reflection through the sagittal plane x = 0):
    /// legs swap; pitch-type joints (axes along x) keep their angle, roll (along y) flips.
    pub fn mirrored(&self) -> JointVector {
        let mut m = JointVector::ZERO;
        for side in Side::BOTH {
            for j in LegJoint::ALL {
                let v = self.0[j.index(side.other())];
                m.0[j.index(side)] = if j == LegJoint::HipRoll { -v } else { v };
            }
        }
        m
    }
}

impl Index<usize> for JointVector {
    type Output = f64;
    fn index(&self, i: usize) -> &f64 {
        &self.0[i]
    }
}

impl IndexMut<usize> for JointVector {
    fn index_mut(&mut self, i: usize) -> &mut f64 {
        &mut self.0[i]
    }
}

impl Index<(Side, LegJoint)> for JointVector {
    type Output = f64;
    fn index(&self, (side, joint): (Side, LegJoint)) -> &f64 {
        &self.0[joint.index(side)]
    }
}

/// The seven massive links, in the order used by every per-link array (`[T; NUM_LINKS]`,
/// indexed by a `Link`: `kin.link_com[Link::LeftFoot]`). A position in the thesis's arrays,
/// not in the robot's: [`Model::link_index`](crate::thesis::model::Model::link_index) gives
/// a link's [`LinkIndex`](crate::multibody::index::LinkIndex) in `model.robot`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Link {
    Pelvis = 0,
    RightThigh = 1,
    RightShank = 2,
    RightFoot = 3,
    LeftThigh = 4,
    LeftShank = 5,
    LeftFoot = 6,
}

pub const NUM_LINKS: usize = 7;

impl Link {
    pub const ALL: [Link; NUM_LINKS] = [
        Link::Pelvis,
        Link::RightThigh,
        Link::RightShank,
        Link::RightFoot,
        Link::LeftThigh,
        Link::LeftShank,
        Link::LeftFoot,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Link::Pelvis => "pelvis",
            Link::RightThigh => "right_thigh",
            Link::RightShank => "right_shank",
            Link::RightFoot => "right_foot",
            Link::LeftThigh => "left_thigh",
            Link::LeftShank => "left_shank",
            Link::LeftFoot => "left_foot",
        }
    }

    /// The link of `side` at position `segment` (0 thigh, 1 shank, 2 foot).
    pub fn of_leg(side: Side, segment: usize) -> Link {
        Link::ALL[side.first_link() + segment]
    }

    /// The link's segment of its leg (0 thigh, 1 shank, 2 foot); 0 for the pelvis too.
    pub(crate) fn segment(self) -> usize {
        (self as usize).saturating_sub(1) % 3
    }

    /// The position in a per-link array (`Link` order).
    #[inline(always)]
    pub fn index(self) -> usize {
        self as usize
    }
}

impl<T> Index<Link> for [T; NUM_LINKS] {
    type Output = T;
    #[inline(always)]
    fn index(&self, link: Link) -> &T {
        &self[link as usize]
    }
}

impl<T> IndexMut<Link> for [T; NUM_LINKS] {
    #[inline(always)]
    fn index_mut(&mut self, link: Link) -> &mut T {
        &mut self[link as usize]
    }
}

/// Named points of a leg (thesis: C hip, R knee, T ankle, D toe).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum LegPoint {
    Hip = 0,
    Knee = 1,
    Ankle = 2,
    Toe = 3,
}

impl<T> Index<LegPoint> for [T; 4] {
    type Output = T;
    #[inline(always)]
    fn index(&self, point: LegPoint) -> &T {
        &self[point as usize]
    }
}

impl LegPoint {
    pub const ALL: [LegPoint; 4] = [LegPoint::Hip, LegPoint::Knee, LegPoint::Ankle, LegPoint::Toe];

    /// The position in a leg's points (`kin.points[side]`).
    #[inline(always)]
    pub fn index(self) -> usize {
        self as usize
    }

    pub fn name(self) -> &'static str {
        match self {
            LegPoint::Hip => "hip",
            LegPoint::Knee => "knee",
            LegPoint::Ankle => "ankle",
            LegPoint::Toe => "toe",
        }
    }
}
