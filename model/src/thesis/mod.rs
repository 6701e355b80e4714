//! The thesis's 7-link, 8-joint biped: its joints θ1…θ8 and axis conventions, the chain
//! kinematics, CoM and inverse dynamics in the thesis's closed forms, its frame tree,
//! its [`Model`](model::Model) (which builds the same robot as a general
//! [`Robot`](crate::Robot)), the inverted pendulum (eqs 29–43, 104–111) and its ground
//! frame, the demonstration gait, finite-difference rates and the SVG drawings.

pub mod chain;
pub mod com;
pub mod estimate;
pub mod footprint;
pub mod frames;
pub mod gait;
pub mod joints;
pub mod model;
pub mod pendulum;
pub mod render;
pub mod rnea;
