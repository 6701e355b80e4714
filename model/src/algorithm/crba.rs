//! The joint-space mass matrix by the composite-rigid-body algorithm (Featherstone, RBDA
//! table 6.2), fixed root and free-flying root. The composites are summed in root
//! coordinates about the root origin, where inertias add without transforms; each
//! column is then F = I_c S_j and M_ij = S_iᵀ F for j and its ancestors i.

use crate::multibody::data::{Data, Motion, SpatialInertia};
use crate::error::Error;
use crate::algorithm::kinematics::{body_poses, check_input};
use crate::multibody::data::with_full;
use crate::multibody::robot::{JointType, Robot};
use nalgebra::{DMatrix, Matrix3};

/// R S Rᵀ for a symmetric S: the upper triangle of (R S) Rᵀ, mirrored.
#[inline(always)]
fn rotate_symmetric(r: &Matrix3<f64>, s: &Matrix3<f64>) -> Matrix3<f64> {
    let a = r * s;
    let e = |i: usize, j: usize| a[(i, 0)] * r[(j, 0)] + a[(i, 1)] * r[(j, 1)] + a[(i, 2)] * r[(j, 2)];
    let (xx, xy, xz, yy, yz, zz) = (e(0, 0), e(0, 1), e(0, 2), e(1, 1), e(1, 2), e(2, 2));
    Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz)
}

/// Body poses, root-frame composite inertias and motion subspaces.
pub(crate) fn composites(robot: &Robot, data: &mut Data, q: &[f64]) {
    body_poses(robot, data, q);
    for (b, body) in robot.bodies.iter().enumerate() {
        let pose = &data.body_pose[b];
        data.composite[b] = if body.massless {
            SpatialInertia::default()
        } else {
            let m = body.inertial.mass;
            let c = pose.rotation * body.inertial.com + pose.translation;
            // m [c]×ᵀ[c]× written out: six distinct entries of a symmetric matrix.
            let (mx, my, mz) = (m * c.x, m * c.y, m * c.z);
            let (xy, xz, yz) = (-mx * c.y, -mx * c.z, -my * c.z);
            let mut rotational =
                Matrix3::new(my * c.y + mz * c.z, xy, xz, xy, mx * c.x + mz * c.z, yz, xz, yz, mx * c.x + my * c.y);
            if body.has_rotational_inertia {
                rotational += rotate_symmetric(&pose.rotation, &body.inertial.inertia);
            }
            SpatialInertia { mass: m, first_moment: c * m, rotational }
        };
    }
    for (j, joint) in robot.joints.iter().enumerate().rev() {
        let child = data.composite[j + 1];
        data.composite[joint.parent].add(&child);
    }
    for (j, joint) in robot.joints.iter().enumerate() {
        let pose = &data.body_pose[j + 1];
        let u = joint.axis_in(&pose.rotation);
        // About the root origin: a turn about the line (p, u) moves the origin with p × u.
        data.subspace[j] = match joint.kind {
            JointType::Prismatic => Motion { linear: u, angular: nalgebra::Vector3::zeros() },
            _ => Motion { linear: pose.translation.cross(&u), angular: u },
        };
    }
}

#[inline(always)]
fn power(s: &Motion, f: &crate::multibody::data::Force) -> f64 {
    s.linear.dot(&f.linear) + s.angular.dot(&f.angular)
}

/// The joint block of M into `mm` from row and column `off`; with `off` = 6 also the
/// root's columns (F_j itself is the coupling of joint j with the root's twist).
#[inline]
fn fill(robot: &Robot, composite: &[SpatialInertia], subspace: &[Motion], mm: &mut DMatrix<f64>, off: usize) {
    for j in 0..robot.njoints() {
        let f = composite[j + 1].apply(&subspace[j]);
        mm[(off + j, off + j)] = power(&subspace[j], &f);
        let mut b = robot.joints[j].parent;
        while b != 0 {
            let i = b - 1;
            let m = power(&subspace[i], &f);
            mm[(off + i, off + j)] = m;
            mm[(off + j, off + i)] = m;
            b = robot.joints[i].parent;
        }
        if off == 6 {
            for r in 0..3 {
                mm[(r, 6 + j)] = f.linear[r];
                mm[(6 + j, r)] = f.linear[r];
                mm[(3 + r, 6 + j)] = f.angular[r];
                mm[(6 + j, 3 + r)] = f.angular[r];
            }
        }
    }
}

/// The dense matrices are sized at workspace creation, or not at all for a robot whose
/// matrices would exceed the limit: refused here by name rather than aborted there.
fn check_dense(robot: &Robot, data: &Data) -> Result<(), Error> {
    if data.has_mass_matrices() {
        return Ok(());
    }
    let n = robot.njoints().max(robot.nv()) as u128 + 6;
    let bytes = n * n * 8;
    let limit = crate::multibody::data::MAX_MASS_MATRIX_BYTES;
    Err(Error::Domain(if bytes > limit as u128 {
        format!(
            "robot '{}' has {} joints: its mass matrix ({n} × {n}, {} MiB) is larger than the {} MiB a workspace holds",
            robot.name,
            robot.njoints(),
            bytes >> 20,
            limit >> 20
        )
    } else {
        "this workspace was made without mass matrices (Data::without_mass_matrices): use Data::new".to_string()
    }))
}

fn check_diagonal(what: &str, m: &DMatrix<f64>) -> Result<(), Error> {
    for i in 0..m.nrows() {
        crate::error::check_overflow(what, &[m[(i, i)]])?;
    }
    Ok(())
}

/// M(q) (nv × nv, independent coordinates: Gᵀ M G with mimic joints) for the fixed
/// root, into `data.mass_matrix`.
pub fn crba(robot: &Robot, data: &mut Data, q: &[f64]) -> Result<(), Error> {
    check_input(robot, data, "q", q)?;
    check_dense(robot, data)?;
    with_full(robot, data, q, &[], &[], |data, q, _, _| {
        composites(robot, data, q);
        let Data { composite, subspace, mass_matrix, .. } = data;
        fill(robot, composite, subspace, mass_matrix, 0);
    });
    if !robot.mimic.is_identity() {
        robot.mimic.fold_symmetric(&data.full.mass_matrix, &mut data.mass_matrix, 0);
    }
    let mass_matrix = &data.mass_matrix;
    // M is positive semi-definite, |M_ij| ≤ √(M_ii M_jj): a finite diagonal bounds the rest.
    check_diagonal("mass matrix", mass_matrix)
}

/// The (6 + nq)² mass matrix of the free-flying root, into `data.mass_matrix_floating`:
/// root linear velocity, root angular velocity (root frame), then the joints. It does
/// not depend on the root's pose.
pub fn crba_floating(robot: &Robot, data: &mut Data, q: &[f64]) -> Result<(), Error> {
    check_input(robot, data, "q", q)?;
    check_dense(robot, data)?;
    with_full(robot, data, q, &[], &[], |data, q, _, _| {
        composites(robot, data, q);
        let Data { composite, subspace, mass_matrix_floating: mm, .. } = data;
        fill(robot, composite, subspace, mm, 6);
        // The root's own block: the whole tree's composite inertia about the root origin.
        let all = &composite[0];
        let sx = crate::spatial::so3::skew(&all.first_moment);
        for r in 0..3 {
            for c in 0..3 {
                mm[(r, c)] = if r == c { all.mass } else { 0.0 };
                // f_lin for a unit ω_c is e_c × s = −[s]× e_c.
                mm[(r, 3 + c)] = -sx[(r, c)];
                mm[(3 + c, r)] = -sx[(r, c)];
                mm[(3 + r, 3 + c)] = all.rotational[(r, c)];
            }
        }
    });
    if !robot.mimic.is_identity() {
        robot.mimic.fold_symmetric(&data.full.mass_matrix_floating, &mut data.mass_matrix_floating, 6);
    }
    let mm = &data.mass_matrix_floating;
    check_diagonal("floating mass matrix", mm)
}
