//! Full-body dynamics of the chain (beyond the thesis, section 6.3): recursive
//! Newton–Euler inverse dynamics τ = M(q) q̈ + C(q, q̇) q̇ + g(q) with the pelvis fixed or
//! floating, the joint-space mass matrix and the gravity vector.
//!
//! Floating-base quantities follow Pinocchio's free-flyer: the pelvis pose is a position
//! and a unit quaternion (x, y, z, w); its spatial velocity, the time derivative of that,
//! and the base wrench are in the pelvis frame, linear part first.
//!
//! Every vector is expressed in the pelvis frame; velocities and accelerations are the
//! absolute (inertial) ones. Gravity enters as an upward acceleration of the pelvis.

use crate::chain::{forward_kinematics, Kinematics};
use crate::description::Convention;
use crate::error::Error;
use crate::joints::{JointVector, Link, Side, NUM_JOINTS, NUM_LINKS};
use crate::model::Model;
use crate::so3::{matrix_from_xyzw, skew};
use nalgebra::{Matrix3, SMatrix, Vector3};

pub type MassMatrix = SMatrix<f64, 8, 8>;
pub type FloatingMassMatrix = SMatrix<f64, 14, 14>;

pub use crate::inverse_dynamics::{BaseState, Spatial};

/// Reusable storage for the dynamics algorithms.
#[derive(Clone, Debug, Default)]
pub struct DynamicsWorkspace {
    pub kin: Kinematics,
    /// World-frame rotational inertia of each link about its CoM.
    inertia_world: [Matrix3<f64>; NUM_LINKS],
}

impl DynamicsWorkspace {
    pub fn new() -> DynamicsWorkspace {
        DynamicsWorkspace::default()
    }
}

/// The motion of the pelvis as the recursion needs it (pelvis frame): angular velocity,
/// angular acceleration and the classical acceleration of its origin, gravity included.
struct BaseMotion {
    omega: Vector3<f64>,
    omega_dot: Vector3<f64>,
    accel: Vector3<f64>,
}

fn ensure_chained(model: &Model) -> Result<(), Error> {
    match model.convention {
        Convention::Chained => Ok(()),
        Convention::Thesis => Err(Error::NeedsChainedConvention),
    }
}

fn check_joint_inputs(q: &JointVector, qd: &JointVector, qdd: &JointVector) -> Result<(), Error> {
    for (what, v) in [("q", q), ("qd", qd), ("qdd", qdd)] {
        if let Some(i) = v.first_non_finite() {
            return Err(Error::NonFinite { what: what.into(), index: i, value: v[i] });
        }
    }
    Ok(())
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
    check_joint_inputs(q, qd, qdd)?;
    forward_kinematics(model, &mut ws.kin, q);
    let base = BaseMotion { omega: Vector3::zeros(), omega_dot: Vector3::zeros(), accel: Vector3::new(0.0, 0.0, model.gravity) };
    let (tau, _) = newton_euler(model, ws, &base, qd, qdd);
    crate::pendulum::check_result("joint torques", &tau.0)?;
    Ok(tau)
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
    check_joint_inputs(q, qd, qdd)?;
    base.check()?;
    forward_kinematics(model, &mut ws.kin, q);
    let rotation = matrix_from_xyzw(&base.orientation);
    let v = Vector3::new(base.velocity[0], base.velocity[1], base.velocity[2]);
    let omega = Vector3::new(base.velocity[3], base.velocity[4], base.velocity[5]);
    let a = Vector3::new(base.acceleration[0], base.acceleration[1], base.acceleration[2]);
    let omega_dot = Vector3::new(base.acceleration[3], base.acceleration[4], base.acceleration[5]);
    // The spatial acceleration's linear part is d/dt of the body-frame velocity; the
    // origin's classical acceleration adds ω × v. Gravity: −g in the world, seen from the pelvis.
    let gravity_up = rotation.transpose() * Vector3::new(0.0, 0.0, model.gravity);
    let motion = BaseMotion { omega, omega_dot, accel: a + omega.cross(&v) + gravity_up };
    let (tau, wrench) = newton_euler(model, ws, &motion, qd, qdd);
    crate::pendulum::check_result("joint torques", &tau.0)?;
    crate::pendulum::check_result("base wrench", &wrench)?;
    Ok((tau, wrench))
}

/// g(q) for the fixed pelvis: τ at rest.
pub fn gravity_torques(model: &Model, ws: &mut DynamicsWorkspace, q: &JointVector) -> Result<JointVector, Error> {
    ensure_chained(model)?;
    if let Some(i) = q.first_non_finite() {
        return Err(Error::NonFinite { what: "q".into(), index: i, value: q[i] });
    }
    forward_kinematics(model, &mut ws.kin, q);
    // g(q) = ∂V/∂q with V = M g c_z: the CoM Jacobian's z row, scaled.
    let jac = crate::com::com_jacobian(model, &ws.kin);
    let weight = model.total_mass * model.gravity;
    Ok(JointVector(std::array::from_fn(|i| weight * jac[(2, i)])))
}

/// The recursion proper, on kinematics already in `ws.kin`.
fn newton_euler(model: &Model, ws: &mut DynamicsWorkspace, base: &BaseMotion, qd: &JointVector, qdd: &JointVector) -> (JointVector, Spatial) {
    let kin = &ws.kin;
    let mut tau = JointVector::ZERO;
    let mut base_force = Vector3::zeros();
    let mut base_moment = Vector3::zeros();
    let rotational = model.has_inertia;
    if rotational {
        for i in 0..NUM_LINKS {
            let r = kin.link_rotation[i];
            ws.inertia_world[i] = r * model.link_inertia[i] * r.transpose();
        }
    }
    let inertia = &ws.inertia_world;
    // Newton's and Euler's equations of one link: force, and moment about its CoM.
    let link_load = |link: usize, omega: &Vector3<f64>, omega_dot: &Vector3<f64>, com_accel: &Vector3<f64>| {
        let force = com_accel * model.link_mass[link];
        let moment = if rotational {
            inertia[link] * omega_dot + omega.cross(&(inertia[link] * omega))
        } else {
            Vector3::zeros()
        };
        (force, moment)
    };

    for side in Side::BOTH {
        let j0 = side.first_joint();
        let l = Link::of_leg(side, 0) as usize;
        let [hip, knee, ankle, _] = kin.points[side as usize];
        let s = [kin.joint_axis[j0], kin.joint_axis[j0 + 1], kin.joint_axis[j0 + 2], kin.joint_axis[j0 + 3]];
        // Forward: ω_j = ω_(j−1) + u_j q̇_j; ω̇_j = ω̇_(j−1) + u_j q̈_j + q̇_j ω_(j−1) × u_j.
        let mut omega = [Vector3::zeros(); 4];
        let mut omega_dot = [Vector3::zeros(); 4];
        let (mut w, mut wd) = (base.omega, base.omega_dot);
        for k in 0..4 {
            wd += s[k] * qdd[j0 + k] + w.cross(&s[k]) * qd[j0 + k];
            w += s[k] * qd[j0 + k];
            omega[k] = w;
            omega_dot[k] = wd;
        }
        // Point accelerations along the rigid links: a_Q = a_P + ω̇ × r + ω × (ω × r).
        let carry = |a: &Vector3<f64>, wd: &Vector3<f64>, w: &Vector3<f64>, r: Vector3<f64>| a + wd.cross(&r) + w.cross(&w.cross(&r));
        let a_hip = carry(&base.accel, &base.omega_dot, &base.omega, hip);
        let (w_t, wd_t) = (omega[1], omega_dot[1]);
        let (w_s, wd_s) = (omega[2], omega_dot[2]);
        let (w_f, wd_f) = (omega[3], omega_dot[3]);
        let a_knee = carry(&a_hip, &wd_t, &w_t, knee - hip);
        let a_ankle = carry(&a_knee, &wd_s, &w_s, ankle - knee);
        let (c_t, c_s, c_f) = (kin.link_com[l], kin.link_com[l + 1], kin.link_com[l + 2]);
        let (f_t, n_t) = link_load(l, &w_t, &wd_t, &carry(&a_hip, &wd_t, &w_t, c_t - hip));
        let (f_s, n_s) = link_load(l + 1, &w_s, &wd_s, &carry(&a_knee, &wd_s, &w_s, c_s - knee));
        let (f_f, n_f) = link_load(l + 2, &w_f, &wd_f, &carry(&a_ankle, &wd_f, &w_f, c_f - ankle));
        // Backward: the wrench each joint transmits, moments about the joint point.
        let f4 = f_f;
        let n4 = n_f + (c_f - ankle).cross(&f_f);
        let f3 = f_s + f4;
        let n3 = n_s + (c_s - knee).cross(&f_s) + n4 + (ankle - knee).cross(&f4);
        let f2 = f_t + f3;
        let n2 = n_t + (c_t - hip).cross(&f_t) + n3 + (knee - hip).cross(&f3);
        tau[j0] = s[0].dot(&n2);
        tau[j0 + 1] = s[1].dot(&n2);
        tau[j0 + 2] = s[2].dot(&n3);
        tau[j0 + 3] = s[3].dot(&n4);
        base_force += f2;
        base_moment += n2 + hip.cross(&f2);
    }
    // The pelvis itself: CoM at its origin.
    let (f_p, n_p) = link_load(Link::Pelvis as usize, &base.omega, &base.omega_dot, &base.accel);
    base_force += f_p;
    base_moment += n_p;
    (tau, [base_force.x, base_force.y, base_force.z, base_moment.x, base_moment.y, base_moment.z])
}

/// The joint-space mass matrix M(q) of the fixed-pelvis robot (block diagonal: the legs
/// do not couple through a fixed pelvis). M_ij = Σ_k m_k J_ki·J_kj + u_iᵀ I_k u_j.
pub fn mass_matrix(model: &Model, ws: &mut DynamicsWorkspace, q: &JointVector) -> Result<MassMatrix, Error> {
    ensure_chained(model)?;
    if let Some(i) = q.first_non_finite() {
        return Err(Error::NonFinite { what: "q".into(), index: i, value: q[i] });
    }
    forward_kinematics(model, &mut ws.kin, q);
    let mut mm = MassMatrix::zeros();
    for side in Side::BOTH {
        let block = leg_mass_block(model, ws, side);
        mm.fixed_view_mut::<4, 4>(side.first_joint(), side.first_joint()).copy_from(&block);
    }
    Ok(mm)
}

/// Per leg: the CoM Jacobian columns of its three links, J_sk = u_k × (c_s − p_k), and
/// their Gram matrix weighted by mass, plus uᵢᵀ I_s uⱼ for links with rotational inertia.
/// Written out per link: the sparsity (the thigh moves with two joints, the shank with
/// three, the foot with four) is the whole saving.
fn leg_mass_block(model: &Model, ws: &mut DynamicsWorkspace, side: Side) -> SMatrix<f64, 4, 4> {
    let kin = &ws.kin;
    let j0 = side.first_joint();
    let l = Link::of_leg(side, 0) as usize;
    let [hip, knee, ankle, _] = kin.points[side as usize];
    let [s0, s1, s2, s3] = [kin.joint_axis[j0], kin.joint_axis[j0 + 1], kin.joint_axis[j0 + 2], kin.joint_axis[j0 + 3]];
    let (c_t, c_s, c_f) = (kin.link_com[l], kin.link_com[l + 1], kin.link_com[l + 2]);
    let (m_t, m_s, m_f) = (model.link_mass[l], model.link_mass[l + 1], model.link_mass[l + 2]);
    let (r_t, r_s, r_f) = (c_t - hip, c_s - hip, c_f - hip);
    let (t0, t1) = (s0.cross(&r_t), s1.cross(&r_t));
    let (h0, h1, h2) = (s0.cross(&r_s), s1.cross(&r_s), s2.cross(&(c_s - knee)));
    let (f0, f1, f2, f3) = (s0.cross(&r_f), s1.cross(&r_f), s2.cross(&(c_f - knee)), s3.cross(&(c_f - ankle)));
    let mut b = SMatrix::<f64, 4, 4>::zeros();
    b[(0, 0)] = m_t * t0.dot(&t0) + m_s * h0.dot(&h0) + m_f * f0.dot(&f0);
    b[(0, 1)] = m_t * t0.dot(&t1) + m_s * h0.dot(&h1) + m_f * f0.dot(&f1);
    b[(1, 1)] = m_t * t1.dot(&t1) + m_s * h1.dot(&h1) + m_f * f1.dot(&f1);
    b[(0, 2)] = m_s * h0.dot(&h2) + m_f * f0.dot(&f2);
    b[(1, 2)] = m_s * h1.dot(&h2) + m_f * f1.dot(&f2);
    b[(2, 2)] = m_s * h2.dot(&h2) + m_f * f2.dot(&f2);
    b[(0, 3)] = m_f * f0.dot(&f3);
    b[(1, 3)] = m_f * f1.dot(&f3);
    b[(2, 3)] = m_f * f2.dot(&f3);
    b[(3, 3)] = m_f * f3.dot(&f3);
    if model.has_inertia {
        let s = [s0, s1, s2, s3];
        // Link `seg` spins with joints 0..=seg+1.
        for seg in 0..3 {
            let r = kin.link_rotation[l + seg];
            let inertia = r * model.link_inertia[l + seg] * r.transpose();
            for i in 0..seg + 2 {
                let is = inertia * s[i];
                for j in i..seg + 2 {
                    b[(i, j)] += is.dot(&s[j]);
                }
            }
        }
    }
    for i in 0..4 {
        for j in 0..i {
            b[(i, j)] = b[(j, i)];
        }
    }
    b
}

/// The 14×14 mass matrix of the floating-pelvis robot, in Pinocchio's velocity order:
/// pelvis linear velocity, pelvis angular velocity (both in the pelvis frame), then θ̇1…θ̇8.
/// It does not depend on the pelvis pose.
pub fn mass_matrix_floating(model: &Model, ws: &mut DynamicsWorkspace, q: &JointVector) -> Result<FloatingMassMatrix, Error> {
    let fixed = mass_matrix(model, ws, q)?;
    let kin = &ws.kin;
    let mut mm = FloatingMassMatrix::zeros();
    mm.fixed_view_mut::<8, 8>(6, 6).copy_from(&fixed);
    // Each mass k moves with ċ_k = v + ω × c_k + Σ J_ki q̇_i and spins with ω + Σ u_i q̇_i.
    let mut ang = Matrix3::zeros();
    let mut weighted = Vector3::zeros();
    for i in 0..NUM_LINKS {
        let m = model.link_mass[i];
        let c = kin.link_com[i];
        weighted += c * m;
        ang += (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * m;
        if model.has_inertia {
            let r = kin.link_rotation[i];
            ang += r * model.link_inertia[i] * r.transpose();
        }
    }
    mm.fixed_view_mut::<3, 3>(0, 0).copy_from(&(Matrix3::identity() * model.total_mass));
    let lin_ang = -skew(&weighted);
    mm.fixed_view_mut::<3, 3>(0, 3).copy_from(&lin_ang);
    mm.fixed_view_mut::<3, 3>(3, 0).copy_from(&lin_ang.transpose());
    mm.fixed_view_mut::<3, 3>(3, 3).copy_from(&ang);
    for side in Side::BOTH {
        let j0 = side.first_joint();
        let l = Link::of_leg(side, 0) as usize;
        let [hip, knee, ankle, _] = kin.points[side as usize];
        let pivots = [hip, hip, knee, ankle];
        let first_seg = [0usize, 0, 1, 2];
        for k in 0..4 {
            let s = kin.joint_axis[j0 + k];
            let mut lin = Vector3::zeros();
            let mut rot = Vector3::zeros();
            for seg in first_seg[k]..3 {
                let m = model.link_mass[l + seg];
                let c = kin.link_com[l + seg];
                let jk = s.cross(&(c - pivots[k])) * m;
                lin += jk;
                rot += c.cross(&jk);
                if model.has_inertia {
                    let r = kin.link_rotation[l + seg];
                    rot += r * model.link_inertia[l + seg] * r.transpose() * s;
                }
            }
            for r in 0..3 {
                mm[(r, 6 + j0 + k)] = lin[r];
                mm[(6 + j0 + k, r)] = lin[r];
                mm[(3 + r, 6 + j0 + k)] = rot[r];
                mm[(6 + j0 + k, 3 + r)] = rot[r];
            }
        }
    }
    Ok(mm)
}

/// Kinetic plus potential energy of the fixed-pelvis robot at (q, q̇): the check that
/// τ·q̇ = dE/dt uses it.
pub fn energy(model: &Model, ws: &mut DynamicsWorkspace, q: &JointVector, qd: &JointVector) -> Result<f64, Error> {
    let mm = mass_matrix(model, ws, q)?;
    let v = nalgebra::SVector::<f64, 8>::from(qd.0);
    let kinetic = 0.5 * (v.transpose() * mm * v)[0];
    let potential: f64 = (0..NUM_LINKS).map(|i| model.link_mass[i] * model.gravity * ws.kin.link_com[i].z).sum();
    Ok(kinetic + potential)
}

pub const NUM_FLOATING_DOF: usize = 6 + NUM_JOINTS;
