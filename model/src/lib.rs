//! # biped_dynamics
//!
//! The kinematics and dynamics of the 7-link, 8-joint biped of the thesis "Desarrollo de
//! un modelo dinámico de un robot bípedo" (see `SPEC.md`): forward kinematics in both
//! axis conventions, the whole-body centre of mass and its Jacobian, the inverted
//! pendulum with the corrected equations, and full-body inverse dynamics.
//!
//! The crate is split like Pinocchio: an immutable [`Model`] (the robot description)
//! and workspaces ([`Kinematics`], [`DynamicsWorkspace`]) that algorithms fill without
//! allocating. It knows nothing of ROS; the node and the `biped` CLI call into it.
//!
//! ```
//! use biped_model::{chain, Kinematics, Model, JointVector};
//! let model = Model::thesis();
//! let mut kin = Kinematics::new();
//! chain::forward_kinematics(&model, &mut kin, &JointVector::ZERO);
//! // Thighs at z = −1, shanks at −3, half-mass feet at −4: Σ m z / Σ m = −12 / 6.
//! assert!((kin.com.z + 2.0).abs() < 1e-12);
//! ```

pub mod centre_of_mass;
pub mod centre_of_pressure;
pub mod centroidal_map;
pub mod centroidal_momentum_rate;
pub mod chain;
pub mod com;
pub mod contact_inverse_dynamics;
pub mod contact_qp;
pub mod crba;
pub mod data;
pub mod description;
pub mod error;
pub mod estimate;
pub mod footprint;
pub mod frame_acceleration;
pub mod frame_jacobian;
pub mod frames;
pub mod gait;
pub mod inverse_dynamics;
pub mod joints;
pub mod kinematics;
pub mod mimic;
pub mod model;
pub mod pendulum;
pub mod render;
pub mod rnea;
pub mod robot;
pub mod so3;
pub mod support_polygon;
pub mod spatial;
pub mod transform;
pub mod urdf;
pub mod urdf_import;
pub mod zero_moment_point;

pub use chain::Kinematics;
pub use data::Data;
pub use inverse_dynamics::BaseState;
pub use robot::Robot;
pub use transform::Transform;
pub use description::{Convention, RobotDescription};
pub use error::Error;
pub use joints::{JointVector, LegJoint, LegPoint, Link, Side, NUM_JOINTS, NUM_LINKS};
pub use model::Model;
pub use rnea::DynamicsWorkspace;
