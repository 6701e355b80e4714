//! The whole-body centre of mass (eq 28) and its Jacobian: ċ = J(q) q̇.

use crate::thesis::chain::{leg_differentials, Kinematics};
use crate::io::description::Convention;
use crate::thesis::joints::{JointVector, Link, Side};
use crate::algorithm::centre_of_mass::weighted_column;
use crate::thesis::model::Model;
use nalgebra::{Matrix3x4, SMatrix, Vector3};

pub type ComJacobian = SMatrix<f64, 3, 8>;

/// ∂c/∂q (3×8) at the configuration of `kin` (which must come from `model`).
pub fn com_jacobian(model: &Model, kin: &Kinematics) -> ComJacobian {
    let mut jac = ComJacobian::zeros();
    for side in Side::BOTH {
        let block = match kin.convention {
            Convention::Chained => chained_leg_com_jacobian(model, kin, side),
            Convention::Thesis => generic_leg_com_jacobian(model, kin, side),
        };
        jac.fixed_view_mut::<3, 4>(0, side.first_joint()).copy_from(&block);
    }
    jac
}

/// ċ = J(q) q̇.
pub fn com_velocity(model: &Model, kin: &Kinematics, qd: &JointVector) -> Vector3<f64> {
    com_jacobian(model, kin) * nalgebra::SVector::<f64, 8>::from(qd.0)
}

/// The general engine's columns on the tree (body poses and subtree moments were left in
/// `kin.data` by the forward kinematics).
#[inline]
fn chained_leg_com_jacobian(model: &Model, kin: &Kinematics, side: Side) -> Matrix3x4<f64> {
    let j0 = side.first_joint();
    let inv = 1.0 / model.robot.total_mass;
    let mut out = Matrix3x4::zeros();
    for k in 0..4 {
        out.set_column(k, &(weighted_column(&model.robot, &kin.data, j0 + k) * inv));
    }
    out
}

/// Any convention, from the links' angular differentials.
fn generic_leg_com_jacobian(model: &Model, kin: &Kinematics, side: Side) -> Matrix3x4<f64> {
    let d = leg_differentials(kin, side);
    let l = Link::of_leg(side, 0).index();
    let m = [Link::of_leg(side, 0), Link::of_leg(side, 1), Link::of_leg(side, 2)].map(|link| model.mass(link));
    let [hip, knee, ankle, _] = kin.points[side];
    let mut out = Matrix3x4::zeros();
    for k in 0..4 {
        let thigh = d.omega[k][0].cross(&(kin.link_com[l] - hip));
        let shank = d.d_knee[k] + d.omega[k][1].cross(&(kin.link_com[l + 1] - knee));
        let foot = d.d_ankle[k] + d.omega[k][2].cross(&(kin.link_com[l + 2] - ankle));
        out.set_column(k, &((thigh * m[0] + shank * m[1] + foot * m[2]) / model.total_mass()));
    }
    out
}

/// The CoM Jacobian through the generic differentials, whatever the convention: the
/// reference the fast chained path is tested against.
pub fn com_jacobian_generic(model: &Model, kin: &Kinematics) -> ComJacobian {
    let mut jac = ComJacobian::zeros();
    for side in Side::BOTH {
        jac.fixed_view_mut::<3, 4>(0, side.first_joint()).copy_from(&generic_leg_com_jacobian(model, kin, side));
    }
    jac
}
