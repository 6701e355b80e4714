//! What goes in and out as text: URDF (as urdfdom reads it) and the thesis robot's YAML
//! description in, URDF out.

pub mod description;
pub mod urdf_export;
pub mod urdf_import;
