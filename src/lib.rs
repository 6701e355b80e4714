//! # biped_dynamics
//!
//! The ROS 2 side of the project: the `biped_dynamics_node` and `biped_demo_gait`
//! binaries and the `biped` CLI. The model itself (kinematics, centre of mass, pendulum,
//! dynamics, URDF) is the ROS-free crate [`biped_model`], re-exported here as `model`.

pub use biped_model as model;
