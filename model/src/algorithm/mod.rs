//! The algorithms of the general engine, one per file, each a free function
//! `algo(robot, data, …)` on any [`Robot`](crate::Robot) (RBDA; Orin & Goswami for the
//! centroidal quantities).

pub mod centre_of_mass;
pub mod centre_of_pressure;
pub mod centroidal_map;
pub mod centroidal_momentum_rate;
pub mod contact_inverse_dynamics;
pub mod contact_qp;
pub mod crba;
pub mod frame_acceleration;
pub mod frame_jacobian;
pub mod inverse_dynamics;
pub mod kinematics;
pub mod support_polygon;
pub mod zero_moment_point;
