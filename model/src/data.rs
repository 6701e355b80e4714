//! The reusable workspace of the general engine (Pinocchio's `Data`): sized once for a
//! [`Robot`], filled by the algorithms without allocating.

use crate::robot::Robot;
use crate::transform::Transform;
use nalgebra::{DMatrix, DVector, Matrix3, Matrix3xX, Matrix6xX, Vector3};

/// A spatial motion (velocity or acceleration) in some body's frame: the velocity of the
/// point at the frame origin and the angular velocity, linear part first (Pinocchio's order).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Motion {
    pub linear: Vector3<f64>,
    pub angular: Vector3<f64>,
}

/// A spatial force (wrench): force and moment about the frame origin.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Force {
    pub linear: Vector3<f64>,
    pub angular: Vector3<f64>,
}

impl Motion {
    pub fn to_array(&self) -> [f64; 6] {
        [self.linear.x, self.linear.y, self.linear.z, self.angular.x, self.angular.y, self.angular.z]
    }

    pub fn from_array(v: &[f64; 6]) -> Motion {
        Motion { linear: Vector3::new(v[0], v[1], v[2]), angular: Vector3::new(v[3], v[4], v[5]) }
    }
}

impl Force {
    pub fn from_array(v: &[f64; 6]) -> Force {
        Force { linear: Vector3::new(v[0], v[1], v[2]), angular: Vector3::new(v[3], v[4], v[5]) }
    }

    pub fn to_array(&self) -> [f64; 6] {
        [self.linear.x, self.linear.y, self.linear.z, self.angular.x, self.angular.y, self.angular.z]
    }
}

/// A spatial inertia about the origin of the frame it is expressed in: mass, first moment
/// m c, and rotational inertia about the origin. Composites add entry by entry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpatialInertia {
    pub mass: f64,
    pub first_moment: Vector3<f64>,
    pub rotational: Matrix3<f64>,
}

impl Default for SpatialInertia {
    fn default() -> Self {
        SpatialInertia { mass: 0.0, first_moment: Vector3::zeros(), rotational: Matrix3::zeros() }
    }
}

impl SpatialInertia {
    /// I · v (RBDA eq 2.62, linear part first): the momentum of a body moving with v.
    #[inline(always)]
    pub fn apply(&self, v: &Motion) -> Force {
        Force {
            linear: v.linear * self.mass + v.angular.cross(&self.first_moment),
            angular: self.rotational * v.angular + self.first_moment.cross(&v.linear),
        }
    }

    #[inline(always)]
    pub fn add(&mut self, other: &SpatialInertia) {
        self.mass += other.mass;
        self.first_moment += other.first_moment;
        self.rotational += other.rotational;
    }
}

#[derive(Clone, Debug)]
pub struct Data {
    /// Per body, its pose in the root frame (body 0: the root, the identity).
    pub body_pose: Vec<Transform>,
    /// Per link (the robot's link order), its pose in the root frame; filled by
    /// [`update_link_poses`](crate::kinematics::update_link_poses).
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
    /// [`centroidal_map`](crate::centroidal_map::centroidal_map).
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
    /// [`frame_jacobian`](crate::frame_jacobian::frame_jacobian).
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
    /// otherwise): see [`mimic::with_full`](crate::mimic::with_full).
    pub full: crate::mimic::FullCoordinates,
}

impl Data {
    pub fn new(robot: &Robot) -> Data {
        let mut data = Data::with_sizes(robot.njoints(), robot.bodies.len(), robot.links.len());
        let nv = robot.nv();
        if nv != robot.njoints() {
            // The public results are in the independent coordinates.
            data.com_jacobian = Matrix3xX::zeros(nv);
            data.com_jacobian_floating = Matrix3xX::zeros(nv + 6);
            data.tau = DVector::zeros(nv);
            data.mass_matrix = DMatrix::zeros(nv, nv);
            data.mass_matrix_floating = DMatrix::zeros(nv + 6, nv + 6);
            data.centroidal_map = Matrix6xX::zeros(nv);
            data.centroidal_map_floating = Matrix6xX::zeros(nv + 6);
            data.frame_jacobian = Matrix6xX::zeros(nv);
            data.frame_jacobian_floating = Matrix6xX::zeros(nv + 6);
            data.full = crate::mimic::FullCoordinates::new(robot);
        }
        data
    }

    /// A workspace for any robot of `n` joints (none of them a mimic joint), `nb` bodies
    /// and `nl` links.
    pub fn with_sizes(n: usize, nb: usize, nl: usize) -> Data {
        Data {
            body_pose: vec![Transform::IDENTITY; nb],
            link_pose: vec![Transform::IDENTITY; nl],
            com: Vector3::zeros(),
            com_jacobian: Matrix3xX::zeros(n),
            com_jacobian_floating: Matrix3xX::zeros(n + 6),
            tau: DVector::zeros(n),
            base_wrench: [0.0; 6],
            mass_matrix: DMatrix::zeros(n, n),
            mass_matrix_floating: DMatrix::zeros(n + 6, n + 6),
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

    /// True when this workspace was sized for `robot`.
    pub fn fits(&self, robot: &Robot) -> bool {
        self.body_pose.len() == robot.bodies.len()
            && self.link_pose.len() == robot.links.len()
            && self.tau.len() == robot.nv()
            && self.full.q.len() == if robot.mimic.is_identity() { 0 } else { robot.njoints() }
    }
}
