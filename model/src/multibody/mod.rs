//! The multibody model: the immutable [`Robot`](robot::Robot) (links, joints, mimic
//! joints, fixed frames, gravity and total mass) and its reusable workspace
//! [`Data`](data::Data).

pub mod data;
pub mod index;
pub mod mimic;
pub mod robot;
