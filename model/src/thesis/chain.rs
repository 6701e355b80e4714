//! Forward kinematics of the two legs (eqs 3–23): joint axes, link orientations, the
//! joint points C, R, T, D, the link centres of mass and the whole-body CoM (eq 28).

use crate::io::description::Convention;
use crate::thesis::joints::{JointVector, LegPoint, Link, Side, NUM_JOINTS, NUM_LINKS};
use crate::thesis::model::Model;
use crate::multibody::data::Data;
use crate::thesis::frames::{first_frame, FramePose, FrameTree, NUM_FRAMES};
use crate::{algorithm::centre_of_mass, algorithm::kinematics, spatial::so3};
use nalgebra::{Matrix3, Vector3};

/// Reusable results of forward kinematics, all in the pelvis frame (x right, y forward,
/// z up) unless produced by [`Kinematics::to_world`].
#[derive(Clone, Debug)]
pub struct Kinematics {
    pub convention: Convention,
    pub q: JointVector,
    /// Per side ([left, right], indexed by a `Side`), hip C, knee R, ankle T, toe D
    /// (indexed by a `LegPoint`).
    pub points: [[Vector3<f64>; 4]; 2],
    /// Per link, in `Link` order (indexed by a `Link`).
    pub link_com: [Vector3<f64>; NUM_LINKS],
    pub link_rotation: [Matrix3<f64>; NUM_LINKS],
    /// The axis u_i of each joint at q (θ1…θ8 order).
    pub joint_axis: [Vector3<f64>; NUM_JOINTS],
    /// R(u_i, θ_i) of each joint: needed by the `thesis` convention's Jacobians, whose
    /// axes depend on the previous joint's rotation alone. Left unset for `chained`.
    pub joint_rotation: [Matrix3<f64>; NUM_JOINTS],
    pub sin_cos: [(f64, f64); NUM_JOINTS],
    /// Orientation after the hip pitch joint alone (the massless link between the two
    /// hip joints), per side ([left, right]).
    pub hip_rotation: [Matrix3<f64>; 2],
    /// Whole-body centre of mass (eq 28).
    pub com: Vector3<f64>,
    /// The general engine's workspace on the model's tree (`chained` only): body poses
    /// and subtree moments, which the CoM Jacobian and the dynamics read.
    pub data: Data,
}

impl Default for Kinematics {
    fn default() -> Self {
        Kinematics {
            convention: Convention::Chained,
            q: JointVector::ZERO,
            points: [[Vector3::zeros(); 4]; 2],
            link_com: [Vector3::zeros(); NUM_LINKS],
            link_rotation: [Matrix3::identity(); NUM_LINKS],
            joint_axis: [Vector3::zeros(); NUM_JOINTS],
            joint_rotation: [Matrix3::identity(); NUM_JOINTS],
            sin_cos: [(0.0, 1.0); NUM_JOINTS],
            hip_rotation: [Matrix3::identity(); 2],
            com: Vector3::zeros(),
            data: Data::with_sizes(NUM_JOINTS, NUM_BODIES, NUM_FRAMES),
        }
    }
}

/// The pelvis and one body per joint.
const NUM_BODIES: usize = NUM_JOINTS + 1;

impl Kinematics {
    pub fn new() -> Kinematics {
        Kinematics::default()
    }

    pub fn point(&self, side: Side, point: LegPoint) -> Vector3<f64> {
        self.points[side][point]
    }

    /// The proximal joint point of a link: the link frame's origin (hip for the pelvis's
    /// children and for the pelvis itself its centre).
    pub fn link_origin(&self, link: Link) -> Vector3<f64> {
        match link {
            Link::Pelvis => Vector3::zeros(),
            Link::RightThigh => self.points[Side::Right][LegPoint::Hip],
            Link::RightShank => self.points[Side::Right][LegPoint::Knee],
            Link::RightFoot => self.points[Side::Right][LegPoint::Ankle],
            Link::LeftThigh => self.points[Side::Left][LegPoint::Hip],
            Link::LeftShank => self.points[Side::Left][LegPoint::Knee],
            Link::LeftFoot => self.points[Side::Left][LegPoint::Ankle],
        }
    }

    /// Every point, CoM and orientation carried into the world with the pelvis at
    /// `position` and oriented by `rotation` (eq 24: R_i = R + Q r_i).
    pub fn to_world(&self, rotation: &Matrix3<f64>, position: &Vector3<f64>) -> Kinematics {
        let mut w = self.clone();
        for side in 0..2 {
            for p in 0..4 {
                w.points[side][p] = rotation * self.points[side][p] + position;
            }
        }
        for i in 0..NUM_LINKS {
            w.link_com[i] = rotation * self.link_com[i] + position;
            w.link_rotation[i] = rotation * self.link_rotation[i];
        }
        for i in 0..NUM_JOINTS {
            w.joint_axis[i] = rotation * self.joint_axis[i];
            w.joint_rotation[i] = rotation * self.joint_rotation[i] * rotation.transpose();
        }
        for side in 0..2 {
            w.hip_rotation[side] = rotation * self.hip_rotation[side];
        }
        w.com = rotation * self.com + position;
        w
    }
}

/// Forward kinematics at `q` into `kin`, in the model's convention.
pub fn forward_kinematics(model: &Model, kin: &mut Kinematics, q: &JointVector) {
    kin.convention = model.convention;
    kin.q = *q;
    match model.convention {
        Convention::Chained => chained(model, kin),
        Convention::Thesis => {
            for side in Side::BOTH {
                thesis_leg(model, kin, side);
                leg_points(model, kin, side);
            }
            let mut weighted = Vector3::zeros();
            for link in &Link::ALL[1..] {
                weighted += kin.link_com[*link] * model.mass(*link);
            }
            kin.com = weighted / model.total_mass();
        }
    }
    kin.link_com[Link::Pelvis] = Vector3::zeros();
    kin.link_rotation[Link::Pelvis] = Matrix3::identity();
}

/// Each axis fixed in its parent link, O_j = O_(j−1) · R(x_j, θ_j): the general engine on
/// the model's tree, read back as the thesis's points (eqs 9–16) and link CoMs (17–23).
fn chained(model: &Model, kin: &mut Kinematics) {
    let robot = &model.robot;
    kinematics::body_poses(robot, &mut kin.data, &kin.q.0);
    centre_of_mass::subtree_moments(robot, &mut kin.data);
    kin.com = kin.data.subtree_moment[0] / robot.total_mass;
    let foot_length = model.description.geometry.foot_length;
    for side in Side::BOTH {
        let j0 = side.first_joint();
        let l = Link::of_leg(side, 0).index();
        // Body j + 1 moves with joint j: the hip's massless link, thigh, shank, foot.
        let pose = |k: usize| &kin.data.body_pose[j0 + k + 1];
        let (hip, thigh, shank, foot) = (*pose(0), *pose(1), *pose(2), *pose(3));
        for k in 0..4 {
            kin.joint_axis[j0 + k] = kin.data.body_pose[j0 + k + 1].rotation * robot.joints[j0 + k].axis;
        }
        kin.hip_rotation[side] = hip.rotation;
        kin.link_rotation[l] = thigh.rotation;
        kin.link_rotation[l + 1] = shank.rotation;
        kin.link_rotation[l + 2] = foot.rotation;
        let toe = foot.translation + foot.rotation.column(1) * foot_length;
        kin.points[side] = [thigh.translation, shank.translation, foot.translation, toe];
        for (seg, body) in [thigh, shank, foot].iter().enumerate() {
            kin.link_com[l + seg] = body.act(&model.com_offset[seg]);
        }
    }
}

/// The appendix algorithm: u(i+1) = R_i x(i+1), R(i+1) = R(u(i+1), θ(i+1)); link
/// orientations thigh R2R1, shank R3R2R1, foot R4R3R2R1.
fn thesis_leg(model: &Model, kin: &mut Kinematics, side: Side) {
    let j0 = side.first_joint();
    let mut orientation = Matrix3::identity();
    let mut previous = Matrix3::identity();
    let l = Link::of_leg(side, 0).index();
    for k in 0..4 {
        let (s, c) = so3::sin_cos(kin.q[j0 + k]);
        let u = if k == 0 { model.axes[0].unit() } else { previous * model.axes[k].unit() };
        let r = so3::rodrigues_sc(&u, s, c);
        orientation = r * orientation;
        kin.sin_cos[j0 + k] = (s, c);
        kin.joint_axis[j0 + k] = u;
        kin.joint_rotation[j0 + k] = r;
        if k == 0 {
            kin.hip_rotation[side] = orientation;
        } else {
            kin.link_rotation[l + k - 1] = orientation;
        }
        previous = r;
    }
}

/// Joint points (eqs 9–16) and link CoMs (eqs 17–23) from the link orientations. The
/// thesis's links are straight: thigh and shank along their −z, the foot along its +y,
/// so each point is a scaled column of the orientation.
#[inline]
fn leg_points(model: &Model, kin: &mut Kinematics, side: Side) {
    let l = Link::of_leg(side, 0).index();
    let g = &model.description.geometry;
    let (thigh, shank, foot) = (kin.link_rotation[l], kin.link_rotation[l + 1], kin.link_rotation[l + 2]);
    let hip = model.hips[side];
    let knee = hip - thigh.column(2) * g.thigh_length;
    let ankle = knee - shank.column(2) * g.shank_length;
    let toe = ankle + foot.column(1) * g.foot_length;
    kin.points[side] = [hip, knee, ankle, toe];
    kin.link_com[l] = hip - thigh.column(2) * g.thigh_com;
    kin.link_com[l + 1] = knee - shank.column(2) * g.shank_com;
    kin.link_com[l + 2] = ankle + foot.column(1) * g.foot_com;
}

/// The angular differentials of a leg's links with respect to each of its joints, and
/// the resulting differentials of the knee and ankle: enough to differentiate any point
/// of the leg. Exact in both conventions.
#[derive(Clone, Copy, Debug, Default)]
pub struct LegDifferentials {
    /// [joint k][segment: thigh, shank, foot]: δO·Oᵀ = [ω]× per unit δθ_k.
    pub omega: [[Vector3<f64>; 3]; 4],
    pub d_knee: [Vector3<f64>; 4],
    pub d_ankle: [Vector3<f64>; 4],
}

impl LegDifferentials {
    /// ∂p/∂θ_k of a point `p` fixed on the foot.
    pub fn foot_point(&self, kin: &Kinematics, side: Side, p: &Vector3<f64>, k: usize) -> Vector3<f64> {
        self.d_ankle[k] + self.omega[k][2].cross(&(p - kin.points[side][LegPoint::Ankle]))
    }
}

pub fn leg_differentials(kin: &Kinematics, side: Side) -> LegDifferentials {
    let j0 = side.first_joint();
    let mut d = LegDifferentials::default();
    let [hip, knee, ankle, _toe] = kin.points[side];
    for k in 0..4 {
        // Angular differential of each link's orientation O_j (j = 1..4 per joint) w.r.t. θ_k.
        let mut link_omega = [Vector3::zeros(); 4];
        match kin.convention {
            Convention::Chained => {
                for slot in link_omega.iter_mut().skip(k) {
                    *slot = kin.joint_axis[j0 + k];
                }
            }
            Convention::Thesis => {
                // R_j = R(u_j, θ_j) with u_j = R_(j−1) x_j. Its left differential is
                // ω_j = u_j δθ_j + sin θ_j δu_j + (1 − cos θ_j) u_j × δu_j, δu_j = ω_(j−1) × u_j;
                // and O_j = R_j O_(j−1) gives Ω_j = ω_j + R_j Ω_(j−1).
                let mut joint_omega = Vector3::zeros();
                let mut big_omega = Vector3::zeros();
                for j in k..4 {
                    let u = kin.joint_axis[j0 + j];
                    let (s, c) = kin.sin_cos[j0 + j];
                    joint_omega = if j == k {
                        u
                    } else {
                        let du = joint_omega.cross(&u);
                        du * s + u.cross(&du) * (1.0 - c)
                    };
                    big_omega = joint_omega + kin.joint_rotation[j0 + j] * big_omega;
                    link_omega[j] = big_omega;
                }
            }
        }
        d.omega[k] = [link_omega[1], link_omega[2], link_omega[3]];
        d.d_knee[k] = link_omega[1].cross(&(knee - hip));
        d.d_ankle[k] = d.d_knee[k] + link_omega[2].cross(&(ankle - knee));
    }
    d
}

/// Every frame's pose (in the frame tree's order) in the pelvis frame at the configuration
/// of `kin`.
pub fn frame_poses(kin: &Kinematics, out: &mut [FramePose; NUM_FRAMES]) {
    out[0] = FramePose::default();
    for side in Side::BOTH {
        let base = first_frame(side);
        let l = Link::of_leg(side, 0).index();
        let p = &kin.points[side];
        let foot = kin.link_rotation[l + 2];
        out[base] = FramePose { rotation: kin.hip_rotation[side], translation: p[0] };
        out[base + 1] = FramePose { rotation: kin.link_rotation[l], translation: p[0] };
        out[base + 2] = FramePose { rotation: kin.link_rotation[l + 1], translation: p[1] };
        out[base + 3] = FramePose { rotation: foot, translation: p[2] };
        out[base + 4] = FramePose { rotation: foot, translation: p[3] };
        out[base + 5] = FramePose { rotation: foot, translation: (p[2] + p[3]) * 0.5 };
    }
}

/// Parent → child transforms (TF) of `tree`, in frame order; the root's entry is the
/// identity.
pub fn relative_frame_poses(tree: &FrameTree, kin: &Kinematics, out: &mut [FramePose; NUM_FRAMES]) {
    let mut absolute = [FramePose::default(); NUM_FRAMES];
    frame_poses(kin, &mut absolute);
    for (i, frame) in tree.frames.iter().enumerate() {
        out[i] = match frame.parent {
            None => FramePose::default(),
            Some(p) => absolute[p].relative(&absolute[i]),
        };
    }
}
