//! The centroidal momentum matrix A_G, h_G = A_G q̇, and the composite (locked) inertia
//! at the centre of mass, by the composite-rigid-body recursion (Orin & Goswami 2008,
//! "Centroidal momentum matrix of a humanoid robot", and 2013 with Lee; Pinocchio's `ccrba`).
//!
//! h_G is the whole body's momentum about its centre of mass G (root link included):
//! linear momentum m ċ, then angular momentum Σ (I_k ω_k + m_k (c_k − G) × ċ_k). Column j
//! of A_G is the momentum of joint j's subtree, rigidly locked, moving with q̇_j = 1: the
//! composite inertia of the subtree times the joint's motion subspace (Orin & Goswami
//! eq 14), moved from the root origin to G. The composites are summed in the root frame,
//! where inertias add without transforms (as the CRBA does); with a free-flying root the
//! result is turned into the world frame, where the base's columns are the whole body's
//! locked inertia acting on the base's own velocity.

use crate::algorithm::crba::composites;
use crate::multibody::data::{Data, Force};
use crate::error::Error;
use crate::algorithm::frame_jacobian::set;
use crate::algorithm::inverse_dynamics::BaseState;
use crate::algorithm::kinematics::check_input;
use crate::multibody::data::with_full;
use crate::multibody::robot::Robot;
use nalgebra::{Matrix3, Vector3};

/// I_G = I_O − m([c]×ᵀ[c]×): the rotational inertia about the CoM from the one about the origin.
#[inline(always)]
fn about_com(rotational_at_origin: &Matrix3<f64>, mass: f64, c: &Vector3<f64>) -> Matrix3<f64> {
    rotational_at_origin - (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * mass
}

#[inline(always)]
fn put(map: &mut nalgebra::Matrix6xX<f64>, col: usize, lin: &Vector3<f64>, ang: &Vector3<f64>) {
    set(map, col, (*lin, *ang));
}

/// The joint columns in the root frame, about the CoM `c`, from column `off`, and Σ col q̇
/// (q̇ in full coordinates). A mimic joint's column adds, times its multiplier, to its
/// primary's: A_G G.
#[inline(always)]
fn joint_columns(robot: &Robot, data: &mut Data, c: &Vector3<f64>, qd: &[f64], floating: bool, rotation: &Matrix3<f64>) -> Force {
    let Data { composite, subspace, centroidal_map, centroidal_map_floating, .. } = data;
    let (map, off) = if floating { (centroidal_map_floating, 6) } else { (centroidal_map, 0) };
    let identity = robot.mimic.is_identity();
    if !identity {
        map.columns_mut(off, robot.nv()).fill(0.0);
    }
    let mut h = Force::default();
    for j in 0..robot.njoints() {
        let f = composite[j + 1].apply(&subspace[j]);
        // The moment about G of the momentum about the root origin: n_G = n_O − c × p.
        let mut lin = f.linear;
        let mut ang = f.angular - c.cross(&f.linear);
        if floating {
            lin = rotation * lin;
            ang = rotation * ang;
        }
        if identity {
            put(map, off + j, &lin, &ang);
        } else {
            let (dof, m) = robot.mimic.column_of(j);
            let mut col = map.column_mut(off + dof.0);
            for r in 0..3 {
                col[r] += m * lin[r];
                col[3 + r] += m * ang[r];
            }
        }
        h.linear += lin * qd[j];
        h.angular += ang * qd[j];
    }
    h
}

/// A_G with the root fixed, at rest (6 × nq, root frame, into `data.centroidal_map`), h_G
/// = A_G q̇ (`data.centroidal_momentum`), the locked inertia about the CoM
/// (`data.centroidal_inertia`) and the CoM (`data.com`).
///
/// ```
/// use biped_model::centroidal_map::centroidal_map;
/// use biped_model::{Data, Model};
/// let robot = Model::thesis().robot;
/// let mut data = Data::new(&robot);
/// let mut qd = [0.0; 8];
/// qd[2] = 1.0; // the right knee alone
/// centroidal_map(&robot, &mut data, &[0.0; 8], &qd).unwrap();
/// // The linear momentum is the total mass times the CoM velocity.
/// let h = data.centroidal_momentum.linear;
/// assert!((h - data.centroidal_map.column(2).fixed_rows::<3>(0)).norm() < 1e-12);
/// ```
pub fn centroidal_map(robot: &Robot, data: &mut Data, q: &[f64], qd: &[f64]) -> Result<(), Error> {
    check_input(robot, data, "q", q)?;
    check_input(robot, data, "qd", qd)?;
    with_full(robot, data, q, qd, &[], |data, q, qd, _| {
        composites(robot, data, q);
        let all = data.composite[0];
        let c = all.first_moment / all.mass;
        data.com = c;
        data.centroidal_inertia = about_com(&all.rotational, all.mass, &c);
        data.centroidal_momentum = joint_columns(robot, data, &c, qd, false, &Matrix3::identity());
    });
    crate::error::check_overflow("centroidal momentum matrix", data.centroidal_map.as_slice())?;
    check_momentum(&data.centroidal_momentum)
}

/// A_G with a free-flying root (6 × (6 + nq), world frame, into
/// `data.centroidal_map_floating`): the root's velocity (root frame, linear first) then the
/// joints; h_G for the base's velocity in `base` and q̇; the locked inertia about the CoM
/// and the CoM in the world frame. A_G does not depend on the base's position.
pub fn centroidal_map_floating(robot: &Robot, data: &mut Data, base: &BaseState, q: &[f64], qd: &[f64]) -> Result<(), Error> {
    check_input(robot, data, "q", q)?;
    check_input(robot, data, "qd", qd)?;
    base.check()?;
    let r = base.rotation()?;
    let (all, mut h) = with_full(robot, data, q, qd, &[], |data, q, qd, _| {
        composites(robot, data, q);
        let all = data.composite[0];
        let h = joint_columns(robot, data, &(all.first_moment / all.mass), qd, true, &r);
        (all, h)
    });
    let m = all.mass;
    let c = all.first_moment / m;
    let ig = about_com(&all.rotational, m, &c);
    // The base's own columns: the locked body moving with the root's twist, about G:
    // [m·1, −m[c]×; 0, I_G] in the root frame, then turned into the world.
    let map = &mut data.centroidal_map_floating;
    for k in 0..3 {
        let lin = r.column(k) * m;
        put(map, k, &lin, &Vector3::zeros());
        let e = Vector3::ith(k, 1.0);
        let lin = r * e.cross(&all.first_moment);
        let ang = r * ig.column(k);
        put(map, 3 + k, &lin, &ang);
    }
    let v = &base.velocity;
    let (vl, vw) = (Vector3::new(v[0], v[1], v[2]), Vector3::new(v[3], v[4], v[5]));
    // [m·1, −m[c]×; 0, I_G] (v, ω), turned: m (v + ω × c) and I_G ω.
    h.linear += r * ((vl + vw.cross(&c)) * m);
    h.angular += r * (ig * vw);
    data.centroidal_momentum = h;
    data.centroidal_inertia = r * ig * r.transpose();
    data.com = r * c + Vector3::from(base.position);
    crate::error::check_overflow("centroidal momentum matrix", data.centroidal_map_floating.as_slice())?;
    check_momentum(&data.centroidal_momentum)
}

pub(crate) fn check_momentum(h: &Force) -> Result<(), Error> {
    crate::error::check_overflow("centroidal momentum", &h.to_array())
}
