//! # biped_dynamics
//!
//! The kinematics and dynamics of the 7-link, 8-joint biped of the thesis "Desarrollo de
//! un modelo dinámico de un robot bípedo" (see `SPEC.md`): forward kinematics in both
//! axis conventions, the whole-body centre of mass and its Jacobian, the inverted
//! pendulum with the corrected equations, and full-body inverse dynamics.
//!
//! The crate is split like Pinocchio: an immutable [`Robot`] (the multibody model, the one
//! home of gravity and total mass) and its workspace [`Data`], which the algorithms (one per
//! file, free functions `algo(robot, data, …)`) fill without allocating. The folders say
//! what they hold:
//!
//! - [`spatial`]: rotations, rigid transforms, spatial motions, forces and inertias;
//! - [`multibody`]: the [`Robot`] (links, joints, mimic joints, frames) and its [`Data`];
//! - [`algorithm`]: kinematics, centre of mass, inverse dynamics, CRBA, frame Jacobians,
//!   centroidal momentum, contact inverse dynamics, centre of pressure, ZMP and support
//!   polygon on any robot;
//! - [`io`]: URDF and YAML in, URDF out;
//! - [`thesis`]: the thesis's 7-link biped with its own conventions (θ1…θ8, its chain
//!   kinematics, CoM and RNEA in closed form), its [`Model`] (a factory of the same
//!   robot as a [`Robot`]), and its inverted pendulum.
//!
//! It knows nothing of ROS; the node and the `biped` CLI call into it. The general modules
//! are also at the crate root (`biped_model::inverse_dynamics`), as Pinocchio's namespace is
//! flat over its folders; the thesis's are only under [`thesis`], so that a path always
//! says whose algorithm it is (`thesis::rnea` beside `inverse_dynamics`).
//!
//! ```
//! use biped_model::{thesis::chain, Kinematics, Model, JointVector};
//! let model = Model::thesis();
//! let mut kin = Kinematics::new();
//! chain::forward_kinematics(&model, &mut kin, &JointVector::ZERO);
//! // Thighs at z = −1, shanks at −3, half-mass feet at −4: Σ m z / Σ m = −12 / 6.
//! assert!((kin.com.z + 2.0).abs() < 1e-12);
//! ```

pub mod algorithm;
pub mod error;
pub mod io;
pub mod multibody;
pub mod spatial;
pub mod thesis;

// Flat paths to the general modules, as Pinocchio's namespace is flat over its folders.
pub use algorithm::{
    centre_of_mass, centre_of_pressure, centroidal_map, centroidal_momentum_rate, contact_inverse_dynamics, contact_qp, crba,
    frame_acceleration, frame_jacobian, inverse_dynamics, kinematics, support_polygon, zero_moment_point,
};
pub use io::{description, urdf_export, urdf_import};
pub use multibody::{data, mimic, robot};
pub use spatial::{so3, transform};

pub use algorithm::inverse_dynamics::BaseState;
pub use error::Error;
pub use io::description::{Convention, RobotDescription};
pub use multibody::data::Data;
pub use multibody::index::{JointIndex, LinkIndex};
pub use multibody::robot::Robot;
pub use spatial::transform::Transform;
pub use thesis::chain::Kinematics;
pub use thesis::joints::{JointVector, LegJoint, LegPoint, Link, Side, NUM_JOINTS, NUM_LINKS};
pub use thesis::model::Model;
pub use thesis::rnea::DynamicsWorkspace;
