//! Full-body dynamics of the thesis robot (beyond the thesis, section 6.3) in its own
//! types: the general engine ([`inverse_dynamics`], [`crba`]) on the model's tree, with
//! θ1…θ8 in and out — recursive Newton–Euler τ = M(q) q̈ + C(q, q̇) q̇ + g(q) with the
//! pelvis fixed or floating, the joint-space mass matrix and the gravity vector.
//!
//! Floating-base quantities follow Pinocchio's free-flyer: the pelvis pose is a position
//! and a unit quaternion (x, y, z, w); its spatial velocity, the time derivative of that,
//! and the base wrench are in the pelvis frame, linear part first.
//!
//! Every vector is expressed in the pelvis frame; velocities and accelerations are the
//! absolute (inertial) ones. Gravity enters as an upward acceleration of the pelvis.

use crate::thesis::chain::{forward_kinematics, Kinematics};
use crate::io::description::Convention;
use crate::error::Error;
use crate::thesis::joints::{JointVector, Link, NUM_JOINTS};
use crate::thesis::model::Model;
use crate::{algorithm::crba, algorithm::inverse_dynamics};
use nalgebra::SMatrix;

pub type MassMatrix = SMatrix<f64, 8, 8>;
pub type FloatingMassMatrix = SMatrix<f64, 14, 14>;

pub use crate::algorithm::inverse_dynamics::{BaseState, Spatial};

/// Reusable storage for the dynamics algorithms.
#[derive(Clone, Debug, Default)]
pub struct DynamicsWorkspace {
    pub kin: Kinematics,
}

impl DynamicsWorkspace {
    pub fn new() -> DynamicsWorkspace {
        DynamicsWorkspace::default()
    }
}

fn ensure_chained(model: &Model) -> Result<(), Error> {
    match model.convention {
        Convention::Chained => Ok(()),
        Convention::Thesis => Err(Error::NeedsChainedConvention),
    }
}

fn tau_of(data: &crate::multibody::data::Data) -> JointVector {
    JointVector(std::array::from_fn(|i| data.tau[i]))
}

/// τ for a pelvis fixed in the world, with the world's z up.
pub fn inverse_dynamics(
    model: &Model,
    ws: &mut DynamicsWorkspace,
    q: &JointVector,
    qd: &JointVector,
    qdd: &JointVector,
) -> Result<JointVector, Error> {
    ensure_chained(model)?;
    inverse_dynamics::rnea(&model.robot, &mut ws.kin.data, &q.0, &qd.0, &qdd.0)?;
    Ok(tau_of(&ws.kin.data))
}

/// τ and the base wrench (pelvis frame, about its origin, force first) for a free-flying pelvis.
pub fn inverse_dynamics_floating(
    model: &Model,
    ws: &mut DynamicsWorkspace,
    base: &BaseState,
    q: &JointVector,
    qd: &JointVector,
    qdd: &JointVector,
) -> Result<(JointVector, Spatial), Error> {
    ensure_chained(model)?;
    let wrench = inverse_dynamics::rnea_floating(&model.robot, &mut ws.kin.data, base, &q.0, &qd.0, &qdd.0)?;
    Ok((tau_of(&ws.kin.data), wrench))
}

/// g(q) for the fixed pelvis: τ at rest.
pub fn gravity_torques(model: &Model, ws: &mut DynamicsWorkspace, q: &JointVector) -> Result<JointVector, Error> {
    ensure_chained(model)?;
    inverse_dynamics::gravity_torques(&model.robot, &mut ws.kin.data, &q.0)?;
    Ok(tau_of(&ws.kin.data))
}

/// The joint-space mass matrix M(q) of the fixed-pelvis robot, by the CRBA (block
/// diagonal: the legs do not couple through a fixed pelvis).
pub fn mass_matrix(model: &Model, ws: &mut DynamicsWorkspace, q: &JointVector) -> Result<MassMatrix, Error> {
    ensure_chained(model)?;
    crba::crba(&model.robot, &mut ws.kin.data, &q.0)?;
    Ok(MassMatrix::from_fn(|i, j| ws.kin.data.mass_matrix[(i, j)]))
}

/// The 14×14 mass matrix of the floating-pelvis robot, in Pinocchio's velocity order:
/// pelvis linear velocity, pelvis angular velocity (both in the pelvis frame), then θ̇1…θ̇8.
/// It does not depend on the pelvis pose.
pub fn mass_matrix_floating(model: &Model, ws: &mut DynamicsWorkspace, q: &JointVector) -> Result<FloatingMassMatrix, Error> {
    ensure_chained(model)?;
    crba::crba_floating(&model.robot, &mut ws.kin.data, &q.0)?;
    Ok(FloatingMassMatrix::from_fn(|i, j| ws.kin.data.mass_matrix_floating[(i, j)]))
}

/// Kinetic plus potential energy of the fixed-pelvis robot at (q, q̇): the check that
/// τ·q̇ = dE/dt uses it.
pub fn energy(model: &Model, ws: &mut DynamicsWorkspace, q: &JointVector, qd: &JointVector) -> Result<f64, Error> {
    let mm = mass_matrix(model, ws, q)?;
    forward_kinematics(model, &mut ws.kin, q);
    let v = nalgebra::SVector::<f64, 8>::from(qd.0);
    let kinetic = 0.5 * (v.transpose() * mm * v)[0];
    let potential: f64 = Link::ALL.iter().map(|&l| model.mass(l) * model.gravity() * ws.kin.link_com[l].z).sum();
    Ok(kinetic + potential)
}

pub const NUM_FLOATING_DOF: usize = 6 + NUM_JOINTS;
