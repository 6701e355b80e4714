//! The reusable workspace of the general engine (Pinocchio's `Data`): sized once for a
//! [`Robot`], filled by the algorithms without allocating.

use crate::multibody::robot::Robot;
use crate::spatial::transform::Transform;
use nalgebra::{DMatrix, DVector, Matrix3, Matrix3xX, Matrix6xX, Vector3};

// Where they were first defined; the robot's bodies carry them too.
pub use crate::spatial::{Force, Motion, SpatialInertia};
use crate::multibody::mimic::{FullCoordinates, MimicMap};

#[derive(Clone, Debug)]
pub struct Data {
    /// Per body, its pose in the root frame (body 0: the root, the identity).
    pub body_pose: Vec<Transform>,
    /// Per link (the robot's link order), its pose in the root frame; filled by
    /// `kinematics::update_link_poses`.
    pub link_pose: Vec<Transform>,
    /// Whole-body centre of mass in the root frame, every body's mass included.
    pub com: Vector3<f64>,
    /// ∂com/∂q, 3 × nq.
    pub com_jacobian: Matrix3xX<f64>,
    /// The same with a free-flying root, world frame, 3 × (6 + nq).
    pub com_jacobian_floating: Matrix3xX<f64>,
    /// Generalized forces of the last inverse dynamics or gravity call.
    pub tau: DVector<f64>,
    /// The base wrench of the last floating-base call (base frame, force first).
    pub base_wrench: [f64; 6],
    /// nq × nq joint-space mass matrix (fixed root).
    pub mass_matrix: DMatrix<f64>,
    /// (6 + nq)² mass matrix with a free-flying root, Pinocchio's velocity order.
    pub mass_matrix_floating: DMatrix<f64>,
    /// The centroidal momentum matrix A_G (h_G = A_G q̇, linear rows first, about the CoM):
    /// 6 × nq with the root fixed (root frame), filled by
    /// [`centroidal_map`](crate::algorithm::centroidal_map::centroidal_map).
    pub centroidal_map: Matrix6xX<f64>,
    /// The same with a free-flying root: 6 × (6 + nq), world frame, the base's velocity
    /// (base frame) first.
    pub centroidal_map_floating: Matrix6xX<f64>,
    /// h_G: linear momentum and angular momentum about the whole-body CoM.
    pub centroidal_momentum: Force,
    /// ḣ_G, its time derivative (gravity not included: the rate the external forces,
    /// gravity among them, must produce).
    pub centroidal_momentum_rate: Force,
    /// The composite (locked) rotational inertia about the CoM, in the frame of h_G; the
    /// locked spatial inertia is diag(total mass · 1, this).
    pub centroidal_inertia: Matrix3<f64>,
    /// A frame's 6 × nq Jacobian with the root fixed, filled by
    /// [`frame_jacobian`](crate::algorithm::frame_jacobian::frame_jacobian).
    pub frame_jacobian: Matrix6xX<f64>,
    /// The same with a free-flying root, 6 × (6 + nq).
    pub frame_jacobian_floating: Matrix6xX<f64>,
    /// The pose of the frame of the last frame Jacobian or contact call (root or world frame).
    pub frame_pose: Transform,
    /// Per contact of the last contact inverse dynamics call: the wrench the ground exerts
    /// on the robot, in the contact frame, about its origin.
    pub contact_wrench: Vec<Force>,
    /// Per joint: its transform from the parent body's frame to its body's (liMi).
    pub(crate) joint_transform: Vec<Transform>,
    pub(crate) velocity: Vec<Motion>,
    pub(crate) acceleration: Vec<Motion>,
    pub(crate) force: Vec<Force>,
    /// Per body, the momentum I v of its subtree (centroidal momentum rate).
    pub(crate) momentum: Vec<Force>,
    /// The bodies from a frame's body up to the root (exclusive), deepest first.
    pub(crate) support: Vec<usize>,
    /// Per contact: its wrench in the root frame about the root origin, and its pose.
    pub(crate) contact_root_wrench: Vec<Force>,
    pub(crate) contact_pose: Vec<Transform>,
    /// Per body: Σ m c (root frame) over its subtree, or its composite inertia.
    pub(crate) subtree_moment: Vec<Vector3<f64>>,
    pub(crate) composite: Vec<SpatialInertia>,
    /// Per joint, its motion subspace in the root frame (about the root origin).
    pub(crate) subspace: Vec<Motion>,
    /// The full-coordinate inputs and outputs for a robot with mimic joints (empty
    /// otherwise): see [`with_full`].
    pub full: crate::multibody::mimic::FullCoordinates,
}

/// The largest dense mass matrix a workspace holds: 256 MiB, a (6 + nq)² matrix of f64
/// up to about 5 800 joints. Above it [`Data::new`] leaves the mass matrices empty and
/// [`crba`](crate::algorithm::crba::crba) refuses by name, instead of the allocation aborting the
/// process (10⁵ joints would take 80 GB per matrix).
pub const MAX_MASS_MATRIX_BYTES: usize = 1 << 28;

/// Whether the (6 + n)² floating mass matrix of n joints fits [`MAX_MASS_MATRIX_BYTES`].
fn fits(n: usize) -> bool {
    (n + 6).saturating_mul(n + 6).saturating_mul(std::mem::size_of::<f64>()) <= MAX_MASS_MATRIX_BYTES
}

impl Data {
    /// The whole workspace, mass matrices included when they fit
    /// [`MAX_MASS_MATRIX_BYTES`].
    ///
    /// ```
    /// use biped_model::{urdf_import::robot_from_urdf, Data};
    /// let robot = robot_from_urdf("<robot name='r'><link name='a'/><link name='b'><inertial><mass value='1'/>\
    ///     <inertia ixx='1' ixy='0' ixz='0' iyy='1' iyz='0' izz='1'/></inertial></link>\
    ///     <joint name='j' type='continuous'><parent link='a'/><child link='b'/></joint></robot>").unwrap();
    /// assert_eq!(Data::new(&robot).mass_matrix.shape(), (1, 1));
    /// assert_eq!(Data::without_mass_matrices(&robot).mass_matrix.shape(), (0, 0));
    /// ```
    pub fn new(robot: &Robot) -> Data {
        Data::for_robot(robot, true)
    }

    /// Everything but the dense mass matrices: memory linear in the robot's size, for
    /// programs that never call [`crba`](crate::algorithm::crba) (kinematics, CoM, RNEA).
    pub fn without_mass_matrices(robot: &Robot) -> Data {
        Data::for_robot(robot, false)
    }

    fn for_robot(robot: &Robot, dense: bool) -> Data {
        let (nj, nv) = (robot.njoints(), robot.nv());
        let dense = dense && fits(nj.max(nv));
        let mut data = Data::sized(nj, robot.bodies.len(), robot.links.len(), dense);
        if nv != nj {
            // The public results are in the independent coordinates.
            let (m, mf) = if dense { (nv, nv + 6) } else { (0, 0) };
            data.com_jacobian = Matrix3xX::zeros(nv);
            data.com_jacobian_floating = Matrix3xX::zeros(nv + 6);
            data.tau = DVector::zeros(nv);
            data.mass_matrix = DMatrix::zeros(m, m);
            data.mass_matrix_floating = DMatrix::zeros(mf, mf);
            data.centroidal_map = Matrix6xX::zeros(nv);
            data.centroidal_map_floating = Matrix6xX::zeros(nv + 6);
            data.frame_jacobian = Matrix6xX::zeros(nv);
            data.frame_jacobian_floating = Matrix6xX::zeros(nv + 6);
            data.full = crate::multibody::mimic::FullCoordinates::sized(&robot.mimic, dense);
        }
        data
    }

    /// A workspace for any robot of `n` joints (none of them a mimic joint), `nb` bodies
    /// and `nl` links.
    pub fn with_sizes(n: usize, nb: usize, nl: usize) -> Data {
        Data::sized(n, nb, nl, fits(n))
    }

    fn sized(n: usize, nb: usize, nl: usize, dense: bool) -> Data {
        let (m, mf) = if dense { (n, n + 6) } else { (0, 0) };
        Data {
            body_pose: vec![Transform::IDENTITY; nb],
            link_pose: vec![Transform::IDENTITY; nl],
            com: Vector3::zeros(),
            com_jacobian: Matrix3xX::zeros(n),
            com_jacobian_floating: Matrix3xX::zeros(n + 6),
            tau: DVector::zeros(n),
            base_wrench: [0.0; 6],
            mass_matrix: DMatrix::zeros(m, m),
            mass_matrix_floating: DMatrix::zeros(mf, mf),
            joint_transform: vec![Transform::IDENTITY; n],
            velocity: vec![Motion::default(); nb],
            acceleration: vec![Motion::default(); nb],
            force: vec![Force::default(); nb],
            momentum: vec![Force::default(); nb],
            support: Vec::with_capacity(nb),
            contact_root_wrench: Vec::with_capacity(nl),
            contact_pose: Vec::with_capacity(nl),
            centroidal_map: Matrix6xX::zeros(n),
            centroidal_map_floating: Matrix6xX::zeros(n + 6),
            centroidal_momentum: Force::default(),
            centroidal_momentum_rate: Force::default(),
            centroidal_inertia: Matrix3::zeros(),
            frame_jacobian: Matrix6xX::zeros(n),
            frame_jacobian_floating: Matrix6xX::zeros(n + 6),
            frame_pose: Transform::IDENTITY,
            contact_wrench: Vec::with_capacity(nl),
            subtree_moment: vec![Vector3::zeros(); nb],
            composite: vec![SpatialInertia::default(); nb],
            subspace: vec![Motion::default(); n],
            full: Default::default(),
        }
    }

    /// Whether the mass matrices are there (see [`MAX_MASS_MATRIX_BYTES`]).
    pub fn has_mass_matrices(&self) -> bool {
        let full = &self.full;
        self.mass_matrix.nrows() == self.tau.len()
            && self.mass_matrix_floating.nrows() == self.tau.len() + 6
            && full.mass_matrix_floating.nrows() == if full.q.is_empty() { 0 } else { full.q.len() + 6 }
    }

    /// True when this workspace was sized for `robot`.
    pub fn fits(&self, robot: &Robot) -> bool {
        self.body_pose.len() == robot.bodies.len()
            && self.link_pose.len() == robot.links.len()
            && self.tau.len() == robot.nv()
            && self.full.q.len() == if robot.mimic.is_identity() { 0 } else { robot.njoints() }
    }
}

fn swap_outputs(full: &mut FullCoordinates, data: &mut Data) {
    std::mem::swap(&mut full.tau, &mut data.tau);
    std::mem::swap(&mut full.com_jacobian, &mut data.com_jacobian);
    std::mem::swap(&mut full.com_jacobian_floating, &mut data.com_jacobian_floating);
    std::mem::swap(&mut full.mass_matrix, &mut data.mass_matrix);
    std::mem::swap(&mut full.mass_matrix_floating, &mut data.mass_matrix_floating);
}


/// Fills `out` (njoints) from a joint vector of nv values (expanded) or njoints values
/// (taken as given: a mimic joint's own value, when one was named, is used).
#[inline]
fn fill(map: &MimicMap, values: &[f64], out: &mut [f64], positions: bool) {
    if values.len() == map.njoints() {
        out.copy_from_slice(values);
    } else if positions {
        map.expand_positions(values, out);
    } else {
        map.expand_motion(values, out);
    }
}

/// Runs `f` on the whole tree: with `q`, `v`, `a` in full coordinates (each nv values,
/// expanded, or njoints, as given; an empty one stays empty) and `data`'s output buffers
/// (τ, CoM Jacobians, mass matrices) swapped for full-size ones. Afterwards the full
/// results are in `data.full` and `data`'s own buffers are untouched: fold what `f`
/// computed. A robot without mimic joints runs `f` on the inputs directly.
///
/// The inputs must have been checked (length nv or njoints).
#[inline]
pub fn with_full<T>(robot: &Robot, data: &mut Data, q: &[f64], v: &[f64], a: &[f64], f: impl FnOnce(&mut Data, &[f64], &[f64], &[f64]) -> T) -> T {
    let map = &robot.mimic;
    if map.is_identity() {
        return f(data, q, v, a);
    }
    let mut full = std::mem::take(&mut data.full);
    let n = map.njoints();
    let len = |x: &[f64]| if x.is_empty() { 0 } else { n };
    fill(map, q, &mut full.q[..len(q)], true);
    fill(map, v, &mut full.v[..len(v)], false);
    fill(map, a, &mut full.a[..len(a)], false);
    swap_outputs(&mut full, data);
    let out = f(data, &full.q[..len(q)], &full.v[..len(v)], &full.a[..len(a)]);
    swap_outputs(&mut full, data);
    data.full = full;
    out
}
