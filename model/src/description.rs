//! The robot description as users write it (YAML), with validation that names the key
//! and the value it refuses. The thesis robot is embedded as the default.

use crate::error::Error;
use crate::joints::{LegJoint, NUM_JOINTS};
use serde::{Deserialize, Serialize};

/// The largest robot description read (URDF or YAML): the 29-joint humanoid's URDF is
/// 16 KiB, a URDF with every mesh inlined a few MiB.
pub const MAX_DESCRIPTION_BYTES: u64 = 16 << 20;

/// A description file's text: a regular file (a FIFO or a device would block or never
/// end), at most [`MAX_DESCRIPTION_BYTES`], UTF-8.
pub fn read_text_file(path: &std::path::Path) -> Result<String, Error> {
    use std::io::Read;
    let cannot = |e: &dyn std::fmt::Display| Error::Config(format!("cannot read robot description '{}': {e}", path.display()));
    let meta = std::fs::metadata(path).map_err(|e| cannot(&e))?;
    if !meta.is_file() {
        return Err(cannot(&"not a regular file"));
    }
    if meta.len() > MAX_DESCRIPTION_BYTES {
        return Err(cannot(&format!("{} bytes, more than the maximum of {MAX_DESCRIPTION_BYTES}", meta.len())));
    }
    let mut text = String::new();
    let file = std::fs::File::open(path).map_err(|e| cannot(&e))?;
    // The size was checked, but a file can grow between the check and the read.
    file.take(MAX_DESCRIPTION_BYTES + 1).read_to_string(&mut text).map_err(|e| cannot(&e))?;
    if text.len() as u64 > MAX_DESCRIPTION_BYTES {
        return Err(cannot(&format!("more than the maximum of {MAX_DESCRIPTION_BYTES} bytes")));
    }
    Ok(text)
}

/// The thesis's example robot (appendix: P = 1, M = L = 2, F = 0.5, half-length CoMs,
/// feet of half mass), also shipped as `config/thesis.yaml`.
pub const THESIS_YAML: &str = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/../config/thesis.yaml"));

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Convention {
    /// u(i+1) = R_i x(i+1): the appendix algorithm, reproduces the printed results.
    Thesis,
    /// u(i+1) = R_i ⋯ R_1 x(i+1): every axis fixed in its parent link (URDF, Pinocchio, TF).
    #[default]
    Chained,
}

impl Convention {
    pub fn name(self) -> &'static str {
        match self {
            Convention::Thesis => "thesis",
            Convention::Chained => "chained",
        }
    }

    pub fn parse(s: &str) -> Result<Convention, Error> {
        match s {
            "thesis" => Ok(Convention::Thesis),
            "chained" => Ok(Convention::Chained),
            other => Err(Error::InvalidValue {
                key: "axis_convention".into(),
                value: format!("'{other}'"),
                reason: "must be 'thesis' or 'chained'".into(),
            }),
        }
    }
}

/// Lengths in metres (thesis symbols in brackets).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Geometry {
    /// [P] hip joint distance from the pelvis centre
    pub pelvis_half_width: f64,
    /// [M] hip → knee
    pub thigh_length: f64,
    /// [L] knee → ankle
    pub shank_length: f64,
    /// [F] ankle → toe
    pub foot_length: f64,
    /// [m] thigh CoM distance from the hip
    pub thigh_com: f64,
    /// [l] shank CoM distance from the knee
    pub shank_com: f64,
    /// [f] foot CoM distance from the ankle
    pub foot_com: f64,
}

/// Mass of each link in kg (one thigh, one shank, one foot).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Masses {
    pub pelvis: f64,
    pub thigh: f64,
    pub shank: f64,
    pub foot: f64,
}

/// Rotational inertia about the link's CoM, in the link frame, kg·m² (URDF's six numbers).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Inertia {
    #[serde(default)]
    pub ixx: f64,
    #[serde(default)]
    pub iyy: f64,
    #[serde(default)]
    pub izz: f64,
    #[serde(default)]
    pub ixy: f64,
    #[serde(default)]
    pub ixz: f64,
    #[serde(default)]
    pub iyz: f64,
}

/// Optional per-link inertias; absent links are point masses, as in the thesis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Inertias {
    #[serde(default)]
    pub pelvis: Inertia,
    #[serde(default)]
    pub thigh: Inertia,
    #[serde(default)]
    pub shank: Inertia,
    #[serde(default)]
    pub foot: Inertia,
}

/// Per joint type (same on both legs): the zero-angle axis in the parent link.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointAxes {
    #[serde(default = "axis_x")]
    pub hip_pitch: [f64; 3],
    #[serde(default = "axis_y")]
    pub hip_roll: [f64; 3],
    #[serde(default = "axis_x")]
    pub knee: [f64; 3],
    #[serde(default = "axis_x")]
    pub ankle: [f64; 3],
}

impl Default for JointAxes {
    /// The appendix's x1 = x̂, x2 = ŷ, x3 = x̂, x4 = x̂.
    fn default() -> Self {
        JointAxes { hip_pitch: axis_x(), hip_roll: axis_y(), knee: axis_x(), ankle: axis_x() }
    }
}

impl JointAxes {
    pub fn get(&self, joint: LegJoint) -> [f64; 3] {
        match joint {
            LegJoint::HipPitch => self.hip_pitch,
            LegJoint::HipRoll => self.hip_roll,
            LegJoint::Knee => self.knee,
            LegJoint::Ankle => self.ankle,
        }
    }
}

/// Per joint type: [lower, upper] in radians. Used for the URDF and for demo motions;
/// the model itself accepts any angle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointLimits {
    #[serde(default = "default_limit")]
    pub hip_pitch: [f64; 2],
    #[serde(default = "default_limit")]
    pub hip_roll: [f64; 2],
    #[serde(default = "default_limit")]
    pub knee: [f64; 2],
    #[serde(default = "default_limit")]
    pub ankle: [f64; 2],
    /// N·m, for the URDF's <limit effort>
    #[serde(default = "default_effort")]
    pub effort: f64,
    /// rad/s, for the URDF's <limit velocity>
    #[serde(default = "default_velocity")]
    pub velocity: f64,
}

impl Default for JointLimits {
    fn default() -> Self {
        JointLimits {
            hip_pitch: default_limit(),
            hip_roll: default_limit(),
            knee: default_limit(),
            ankle: default_limit(),
            effort: default_effort(),
            velocity: default_velocity(),
        }
    }
}

impl JointLimits {
    pub fn get(&self, joint: LegJoint) -> [f64; 2] {
        match joint {
            LegJoint::HipPitch => self.hip_pitch,
            LegJoint::HipRoll => self.hip_roll,
            LegJoint::Knee => self.knee,
            LegJoint::Ankle => self.ankle,
        }
    }
}

fn axis_x() -> [f64; 3] {
    [1.0, 0.0, 0.0]
}
fn axis_y() -> [f64; 3] {
    [0.0, 1.0, 0.0]
}
fn default_limit() -> [f64; 2] {
    [-std::f64::consts::PI, std::f64::consts::PI]
}
fn default_effort() -> f64 {
    100.0
}
fn default_velocity() -> f64 {
    10.0
}
fn default_gravity() -> f64 {
    9.80665
}
fn default_name() -> String {
    "biped".into()
}

pub const DEFAULT_JOINT_NAMES: [&str; NUM_JOINTS] = [
    "right_hip_pitch",
    "right_hip_roll",
    "right_knee",
    "right_ankle",
    "left_hip_pitch",
    "left_hip_roll",
    "left_knee",
    "left_ankle",
];

fn default_joints() -> Vec<String> {
    DEFAULT_JOINT_NAMES.iter().map(|s| s.to_string()).collect()
}

/// A robot description file. `geometry` and `masses` are required; the rest defaults to
/// the thesis's choices.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotDescription {
    #[serde(default = "default_name")]
    pub name: String,
    pub geometry: Geometry,
    pub masses: Masses,
    #[serde(default = "default_gravity")]
    pub gravity: f64,
    #[serde(default)]
    pub axis_convention: Convention,
    /// Names of θ1 … θ8, in the model's order (see `joints::JointVector`).
    #[serde(default = "default_joints")]
    pub joints: Vec<String>,
    #[serde(default)]
    pub inertia: Option<Inertias>,
    #[serde(default)]
    pub joint_axes: Option<JointAxes>,
    #[serde(default)]
    pub joint_limits: Option<JointLimits>,
}

impl RobotDescription {
    /// The embedded thesis robot.
    pub fn thesis() -> RobotDescription {
        RobotDescription::from_yaml(THESIS_YAML).expect("the embedded thesis.yaml is valid")
    }

    pub fn from_yaml(text: &str) -> Result<RobotDescription, Error> {
        let d: RobotDescription =
            serde_yaml::from_str(text).map_err(|e| Error::Config(format!("robot description: {e}")))?;
        d.validate()?;
        Ok(d)
    }

    pub fn from_file(path: &std::path::Path) -> Result<RobotDescription, Error> {
        let text = read_text_file(path)?;
        RobotDescription::from_yaml(&text)
            .map_err(|e| Error::Config(format!("{}: {e}", path.display())))
    }

    pub fn to_yaml(&self) -> String {
        serde_yaml::to_string(self).expect("a description always serialises")
    }

    pub fn validate(&self) -> Result<(), Error> {
        let g = &self.geometry;
        let positive = [
            ("geometry.pelvis_half_width", g.pelvis_half_width),
            ("geometry.thigh_length", g.thigh_length),
            ("geometry.shank_length", g.shank_length),
            ("geometry.foot_length", g.foot_length),
        ];
        for (key, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(key, v, "must be a positive length in metres"));
            }
        }
        let offsets = [
            ("geometry.thigh_com", g.thigh_com, "geometry.thigh_length", g.thigh_length),
            ("geometry.shank_com", g.shank_com, "geometry.shank_length", g.shank_length),
            ("geometry.foot_com", g.foot_com, "geometry.foot_length", g.foot_length),
        ];
        for (key, v, len_key, len) in offsets {
            if !(v.is_finite() && (0.0..=len).contains(&v)) {
                return Err(invalid(key, v, &format!("must lie on its link, between 0 and {len_key} = {len}")));
            }
        }
        let m = &self.masses;
        for (key, v) in
            [("masses.pelvis", m.pelvis), ("masses.thigh", m.thigh), ("masses.shank", m.shank), ("masses.foot", m.foot)]
        {
            if !(v.is_finite() && v >= 0.0) {
                return Err(invalid(key, v, "must be a mass in kg, zero or more"));
            }
        }
        let total = m.pelvis + 2.0 * (m.thigh + m.shank + m.foot);
        if total <= 0.0 {
            return Err(invalid("masses", total, "the total mass must be positive"));
        }
        if !(self.gravity.is_finite() && self.gravity >= 0.0) {
            return Err(invalid("gravity", self.gravity, "must be a finite acceleration in m/s², zero or more"));
        }
        if self.joints.len() != NUM_JOINTS {
            return Err(Error::InvalidValue {
                key: "joints".into(),
                value: format!("{} names", self.joints.len()),
                reason: format!("must list exactly {NUM_JOINTS} joint names (θ1…θ8)"),
            });
        }
        for (i, name) in self.joints.iter().enumerate() {
            if name.trim().is_empty() {
                return Err(Error::InvalidValue {
                    key: format!("joints[{i}]"),
                    value: format!("'{name}'"),
                    reason: "a joint name must not be empty".into(),
                });
            }
            if self.joints[..i].contains(name) {
                return Err(Error::InvalidValue {
                    key: format!("joints[{i}]"),
                    value: format!("'{name}'"),
                    reason: "duplicate joint name".into(),
                });
            }
        }
        if let Some(inertias) = &self.inertia {
            for (link, inertia) in [
                ("pelvis", &inertias.pelvis),
                ("thigh", &inertias.thigh),
                ("shank", &inertias.shank),
                ("foot", &inertias.foot),
            ] {
                validate_inertia(link, inertia)?;
            }
        }
        if let Some(axes) = &self.joint_axes {
            for j in LegJoint::ALL {
                let a = axes.get(j);
                let norm = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
                if !(norm.is_finite() && norm > 1e-9) {
                    return Err(Error::InvalidValue {
                        key: format!("joint_axes.{}", j.name()),
                        value: format!("{a:?}"),
                        reason: "must be a non-zero 3-vector".into(),
                    });
                }
            }
        }
        if let Some(limits) = &self.joint_limits {
            for j in LegJoint::ALL {
                let [lo, hi] = limits.get(j);
                if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                    return Err(Error::InvalidValue {
                        key: format!("joint_limits.{}", j.name()),
                        value: format!("[{lo}, {hi}]"),
                        reason: "must be [lower, upper] in radians with lower ≤ upper".into(),
                    });
                }
            }
            for (key, v) in [("joint_limits.effort", limits.effort), ("joint_limits.velocity", limits.velocity)] {
                if !(v.is_finite() && v > 0.0) {
                    return Err(invalid(key, v, "must be positive"));
                }
            }
        }
        Ok(())
    }

    pub fn total_mass(&self) -> f64 {
        let m = &self.masses;
        m.pelvis + 2.0 * (m.thigh + m.shank + m.foot)
    }
}

fn invalid(key: &str, v: f64, reason: &str) -> Error {
    Error::InvalidValue { key: key.into(), value: format!("{v}"), reason: reason.into() }
}

fn validate_inertia(link: &str, i: &Inertia) -> Result<(), Error> {
    let vals = [i.ixx, i.iyy, i.izz, i.ixy, i.ixz, i.iyz];
    if let Some(k) = vals.iter().position(|v| !v.is_finite()) {
        let names = ["ixx", "iyy", "izz", "ixy", "ixz", "iyz"];
        return Err(invalid(&format!("inertia.{link}.{}", names[k]), vals[k], "must be finite"));
    }
    // A physical inertia tensor is positive semi-definite and obeys the triangle
    // inequality on its principal moments; checking the eigenvalues covers both.
    let m = nalgebra::Matrix3::new(i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz);
    let eig = m.symmetric_eigenvalues();
    let tol = 1e-12 * (1.0 + m.norm());
    let (a, b, c) = (eig[0], eig[1], eig[2]);
    if a < -tol || b < -tol || c < -tol || a + b < c - tol || b + c < a - tol || a + c < b - tol {
        return Err(Error::InvalidValue {
            key: format!("inertia.{link}"),
            value: format!("principal moments {a:.6}, {b:.6}, {c:.6}"),
            reason: "is not a physical inertia (moments must be ≥ 0 and obey the triangle inequality)".into(),
        });
    }
    Ok(())
}
