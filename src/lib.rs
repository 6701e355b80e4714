//! # biped_dynamics
//!
//! The ROS 2 side of the project, as a library: the `biped_dynamics_node` ([`node`]) and
//! `biped_demo_gait` ([`demo`]) programs, whose binaries only call them, and the ROS
//! plumbing they share ([`app`] and the modules below it). The model itself (kinematics,
//! centre of mass, pendulum, dynamics, URDF) is the ROS-free crate [`biped_model`],
//! re-exported here as `model`.

pub use biped_model as model;

pub mod app;
pub mod args;
pub mod bag;
pub mod clock;
pub mod demo;
pub mod endpoints;
pub mod environment;
pub mod logging;
pub mod msgs;
pub mod names;
pub mod node;
pub mod param_services;
pub mod params;
pub mod security;
pub mod throttle;
