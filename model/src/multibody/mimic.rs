//! Mimic joints: a joint whose coordinate follows another's, q = m q_p + o (URDF
//! `<mimic joint= multiplier= offset=>`), so q̇ = m q̇_p and q̈ = m q̈_p.
//!
//! The algorithms run on the whole tree, in *full* coordinates (one per moving joint);
//! the robot's own coordinates are the *independent* ones (the joints that are not mimic
//! joints). With G the njoints × nv matrix of q̇_full = G q̇ (one nonzero per row: 1 for an
//! independent joint, m for a mimic joint in the column of the joint it follows, chains of
//! mimics resolved), the principle of virtual work gives the independent generalized
//! forces τ = Gᵀ τ_full, the mass matrix Gᵀ M G and the Jacobians J G — what Pinocchio's
//! mimic models compute, also where they cannot be built (a primary later in the tree).
//!
//! ```
//! use biped_model::urdf_import::robot_from_urdf;
//! let urdf = r#"<robot name="gripper">
//!   <link name="palm"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
//!   <link name="left"/><link name="right"/>
//!   <joint name="left_finger" type="prismatic"><parent link="palm"/><child link="left"/>
//!     <axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="20" velocity="0.2"/></joint>
//!   <joint name="right_finger" type="prismatic"><parent link="palm"/><child link="right"/>
//!     <axis xyz="0 -1 0"/><limit lower="0" upper="0.04" effort="20" velocity="0.2"/>
//!     <mimic joint="left_finger" multiplier="1" offset="0"/></joint>
//! </robot>"#;
//! let robot = robot_from_urdf(urdf).unwrap();
//! assert_eq!((robot.njoints(), robot.nv()), (2, 1));
//! let mut q_full = [0.0; 2];
//! robot.mimic.expand_positions(&[0.03], &mut q_full);
//! assert_eq!(q_full, [0.03, 0.03]);
//! ```

use crate::multibody::index::JointIndex;
use nalgebra::{DMatrix, DVector, Dim, Dyn, Matrix, Matrix3xX, RawStorage, RawStorageMut};

/// The index of an independent coordinate: an entry of `data.tau`, a column of a
/// Jacobian after the base's. A joint index (the tree's, mimic joints included) is a
/// [`JointIndex`]; the two differ as soon as a robot has a mimic joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Dof(pub usize);

/// How a joint's coordinate is obtained.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Coordinate {
    Independent(Dof),
    /// q = multiplier · q[primary] + offset, with `primary` independent (a chain of mimics
    /// is composed: following j2 = a j6 + b, j6 = c j10 + d gives j2 = ac j10 + (ad + b)).
    Mimic { primary: Dof, multiplier: f64, offset: f64 },
}

/// Per joint of the tree, its coordinate; per independent coordinate, its joint.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct MimicMap {
    per_joint: Vec<Coordinate>,
    dof_joint: Vec<usize>,
}

impl MimicMap {
    /// Every joint independent: G = I.
    pub fn identity(njoints: usize) -> MimicMap {
        MimicMap { per_joint: (0..njoints).map(|j| Coordinate::Independent(Dof(j))).collect(), dof_joint: (0..njoints).collect() }
    }

    /// From each joint's resolved coordinate (independent ones numbered in joint order).
    pub(crate) fn from_coordinates(per_joint: Vec<Coordinate>) -> MimicMap {
        let dof_joint = per_joint
            .iter()
            .enumerate()
            .filter_map(|(j, c)| matches!(c, Coordinate::Independent(_)).then_some(j))
            .collect();
        MimicMap { per_joint, dof_joint }
    }

    /// No mimic joint: the independent coordinates are the joints', and nothing needs
    /// expanding or folding.
    #[inline(always)]
    pub fn is_identity(&self) -> bool {
        self.dof_joint.len() == self.per_joint.len()
    }

    /// Number of independent coordinates.
    #[inline(always)]
    pub fn nv(&self) -> usize {
        self.dof_joint.len()
    }

    /// Number of joints of the tree (mimic joints included).
    #[inline(always)]
    pub fn njoints(&self) -> usize {
        self.per_joint.len()
    }

    #[inline(always)]
    pub fn coordinate(&self, joint: usize) -> Coordinate {
        self.per_joint[joint]
    }

    /// The one nonzero of row `joint` of G: the coordinate it moves with and the factor.
    #[inline(always)]
    pub fn column_of(&self, joint: usize) -> (Dof, f64) {
        match self.per_joint[joint] {
            Coordinate::Independent(d) => (d, 1.0),
            Coordinate::Mimic { primary, multiplier, .. } => (primary, multiplier),
        }
    }

    /// The joint of an independent coordinate.
    #[inline(always)]
    pub fn joint_of(&self, dof: Dof) -> JointIndex {
        JointIndex::new(self.dof_joint[dof.0])
    }

    /// The coordinate of an independent joint (None for a mimic joint).
    pub fn dof_of(&self, joint: JointIndex) -> Option<Dof> {
        match self.per_joint[joint] {
            Coordinate::Independent(d) => Some(d),
            Coordinate::Mimic { .. } => None,
        }
    }

    /// The joints that are mimic joints, with what they follow (resolved).
    pub fn mimic_joints(&self) -> impl Iterator<Item = (JointIndex, Dof, f64, f64)> + '_ {
        self.per_joint.iter().enumerate().filter_map(|(j, c)| match *c {
            Coordinate::Mimic { primary, multiplier, offset } => Some((JointIndex::new(j), primary, multiplier, offset)),
            Coordinate::Independent(_) => None,
        })
    }

    /// q_full = G q + o (`q`: nv values; `q_full`: njoints).
    #[inline]
    pub fn expand_positions(&self, q: &[f64], q_full: &mut [f64]) {
        for (out, c) in q_full.iter_mut().zip(&self.per_joint) {
            *out = match *c {
                Coordinate::Independent(d) => q[d.0],
                Coordinate::Mimic { primary, multiplier, offset } => multiplier * q[primary.0] + offset,
            };
        }
    }

    /// v_full = G v: velocities and accelerations (no offset).
    #[inline]
    pub fn expand_motion(&self, v: &[f64], v_full: &mut [f64]) {
        for (out, c) in v_full.iter_mut().zip(&self.per_joint) {
            *out = match *c {
                Coordinate::Independent(d) => v[d.0],
                Coordinate::Mimic { primary, multiplier, .. } => multiplier * v[primary.0],
            };
        }
    }

    /// Fills the mimic joints of a full joint vector that were not `given` from the
    /// joints they follow (`positions`: with the offset; velocities: without).
    #[inline]
    pub fn complete(&self, out: &mut [f64], given: &[bool], positions: bool) {
        for (j, c) in self.per_joint.iter().enumerate() {
            if let Coordinate::Mimic { primary, multiplier, offset } = *c {
                if !given[j] {
                    let p = out[self.dof_joint[primary.0]];
                    out[j] = multiplier * p + if positions { offset } else { 0.0 };
                }
            }
        }
    }

    /// τ = Gᵀ τ_full: a mimic joint's effort acts on the coordinate it follows, scaled by
    /// its multiplier (virtual work: τ_full · δq_full = τ_full · G δq).
    #[inline]
    pub fn fold_forces(&self, tau_full: &[f64], tau: &mut [f64]) {
        for (d, &j) in self.dof_joint.iter().enumerate() {
            tau[d] = tau_full[j];
        }
        for (j, c) in self.per_joint.iter().enumerate() {
            if let Coordinate::Mimic { primary, multiplier, .. } = *c {
                tau[primary.0] += multiplier * tau_full[j];
            }
        }
    }

    /// out = full · diag(I_skip, G): the first `skip` columns (a floating base's) copied,
    /// the joints' columns folded into the independent ones.
    pub fn fold_columns<R, S1, S2>(&self, full: &Matrix<f64, R, Dyn, S1>, out: &mut Matrix<f64, R, Dyn, S2>, skip: usize)
    where
        R: Dim,
        S1: RawStorage<f64, R, Dyn>,
        S2: RawStorageMut<f64, R, Dyn>,
    {
        for c in 0..skip {
            for r in 0..full.nrows() {
                out[(r, c)] = full[(r, c)];
            }
        }
        for (d, &j) in self.dof_joint.iter().enumerate() {
            for r in 0..full.nrows() {
                out[(r, skip + d)] = full[(r, skip + j)];
            }
        }
        for (j, c) in self.per_joint.iter().enumerate() {
            if let Coordinate::Mimic { primary, multiplier, .. } = *c {
                for r in 0..full.nrows() {
                    out[(r, skip + primary.0)] += multiplier * full[(r, skip + j)];
                }
            }
        }
    }

    /// out = diag(I_skip, G)ᵀ · full · diag(I_skip, G) for a symmetric `full` (a mass
    /// matrix: Gᵀ M G is the kinetic energy ½ q̇ᵀ Gᵀ M G q̇ in the independent coordinates).
    pub fn fold_symmetric(&self, full: &DMatrix<f64>, out: &mut DMatrix<f64>, skip: usize) {
        let n = skip + self.nv();
        out.fill(0.0);
        let index = |i: usize| if i < skip { (i, 1.0) } else { let (d, m) = self.column_of(i - skip); (skip + d.0, m) };
        for i in 0..full.nrows() {
            let (a, ma) = index(i);
            for k in 0..full.ncols() {
                let (b, mb) = index(k);
                out[(a, b)] += ma * mb * full[(i, k)];
            }
        }
        debug_assert!(out.nrows() == n && out.ncols() == n);
    }
}

/// The full-coordinate copies of the inputs and outputs of the algorithms, for a robot
/// with mimic joints (empty otherwise). The algorithms swap these into `Data` while they
/// run on the whole tree, then fold the results into `Data`'s own (independent) buffers.
#[derive(Clone, Debug, Default)]
pub struct FullCoordinates {
    pub q: Vec<f64>,
    pub v: Vec<f64>,
    pub a: Vec<f64>,
    pub tau: DVector<f64>,
    pub com_jacobian: Matrix3xX<f64>,
    pub com_jacobian_floating: Matrix3xX<f64>,
    pub mass_matrix: DMatrix<f64>,
    pub mass_matrix_floating: DMatrix<f64>,
}

impl FullCoordinates {
    pub fn new(map: &MimicMap) -> FullCoordinates {
        FullCoordinates::sized(map, true)
    }

    /// With `dense` false, no mass matrices (see [`Data::without_mass_matrices`](crate::multibody::data::Data::without_mass_matrices)).
    pub fn sized(map: &MimicMap, dense: bool) -> FullCoordinates {
        if map.is_identity() {
            return FullCoordinates::default();
        }
        let n = map.njoints();
        let (m, mf) = if dense { (n, n + 6) } else { (0, 0) };
        FullCoordinates {
            q: vec![0.0; n],
            v: vec![0.0; n],
            a: vec![0.0; n],
            tau: DVector::zeros(n),
            com_jacobian: Matrix3xX::zeros(n),
            com_jacobian_floating: Matrix3xX::zeros(n + 6),
            mass_matrix: DMatrix::zeros(m, m),
            mass_matrix_floating: DMatrix::zeros(mf, mf),
        }
    }
}


#[cfg(test)]
mod tests {
    use super::*;

    fn map() -> MimicMap {
        // joint 0 independent, 1 = 2 q0 + 1, 2 independent, 3 = −q2.
        MimicMap::from_coordinates(vec![
            Coordinate::Independent(Dof(0)),
            Coordinate::Mimic { primary: Dof(0), multiplier: 2.0, offset: 1.0 },
            Coordinate::Independent(Dof(1)),
            Coordinate::Mimic { primary: Dof(1), multiplier: -1.0, offset: 0.0 },
        ])
    }

    fn g() -> DMatrix<f64> {
        DMatrix::from_row_slice(4, 2, &[1.0, 0.0, 2.0, 0.0, 0.0, 1.0, 0.0, -1.0])
    }

    #[test]
    fn folds_are_products_with_g() {
        let m = map();
        let mut q = [0.0; 4];
        m.expand_positions(&[0.5, -0.25], &mut q);
        assert_eq!(q, [0.5, 2.0, -0.25, 0.25]);
        let tau_full = [1.0, 2.0, 3.0, 4.0];
        let mut tau = [0.0; 2];
        m.fold_forces(&tau_full, &mut tau);
        let want = g().transpose() * DVector::from_row_slice(&tau_full);
        assert_eq!(tau.to_vec(), want.as_slice().to_vec());
        let full = DMatrix::from_fn(4, 4, |i, j| (1 + i + j) as f64 + if i == j { 10.0 } else { 0.0 });
        let mut out = DMatrix::zeros(2, 2);
        m.fold_symmetric(&full, &mut out, 0);
        assert_eq!(out, g().transpose() * &full * g());
        let jac = DMatrix::from_fn(3, 4, |i, j| (i * 4 + j) as f64);
        let mut jout = DMatrix::zeros(3, 2);
        m.fold_columns(&jac, &mut jout, 0);
        assert_eq!(jout, &jac * g());
    }
}
