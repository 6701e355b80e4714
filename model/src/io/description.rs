//! The robot description as users write it (YAML), with validation that names the key
//! and the value it refuses. The thesis robot is embedded as the default.

use crate::error::Error;
use crate::thesis::joints::{LegJoint, NUM_JOINTS};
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

/// The deepest nesting of collections (YAML) or elements (URDF) read. A description
/// needs three or four levels; libyaml's time grows with the square of the depth (43 s
/// for 100 000 `[`) and the XML reader urdf-rs uses recurses once per level until the
/// stack overflows, so depth is checked on the text before either parser sees it.
pub const MAX_NESTING: usize = 64;

/// More `[` or `{` than this anywhere in a YAML description (a description has about
/// twenty) is refused outright: the depth scan below cannot follow every YAML rule, and
/// this bounds libyaml's time whatever the scan misses.
pub const MAX_YAML_FLOW_OPENINGS: usize = 4096;

/// serde_yaml quotes the offending value whole (a URDF given as YAML is one 16 MiB
/// string; /etc/passwd is one string too): one line, each quoted value cut to a short
/// token (see [`crate::error::short_quotes`]).
fn shortened(message: &str) -> String {
    crate::error::short_quotes(message)
}

fn too_deep(format: &str, line: usize) -> Error {
    Error::Config(format!("robot description: {format} nested deeper than {MAX_NESTING} levels (at line {line})"))
}

fn check_yaml_nesting(text: &str) -> Result<(), Error> {
    yaml_nesting_problem(text, MAX_YAML_FLOW_OPENINGS).map_or(Ok(()), |p| Err(Error::Config(format!("robot description: {p}"))))
}

/// Why YAML text is refused before any parser sees it, if it is: nested deeper than
/// [`MAX_NESTING`] (flow collections `[`, `{` outside quoted scalars and comments, plus
/// block levels: indentation, and `- ` or `? ` that open a nested collection on the same
/// line), or more than `max_flow_openings` flow collections. Shared with the ROS
/// parameter files, which libyaml reads with the same quadratic cost.
pub fn yaml_nesting_problem(text: &str, max_flow_openings: usize) -> Option<String> {
    let too_deep = |line: usize| Some(format!("YAML nested deeper than {MAX_NESTING} levels (at line {line})"));
    let mut indents: Vec<usize> = Vec::new();
    let mut flow = 0usize;
    let mut quote: Option<u8> = None;
    for (n, line) in text.lines().enumerate() {
        let b = line.as_bytes();
        let mut i = 0;
        let mut block = indents.len();
        if quote.is_none() && flow == 0 {
            let indent = b.iter().take_while(|&&c| c == b' ').count();
            if indent == b.len() || b[indent] == b'#' {
                continue;
            }
            while indents.last().is_some_and(|&top| top >= indent) {
                indents.pop();
            }
            indents.push(indent);
            block = indents.len();
            i = indent;
            // "- - - x" nests a sequence per dash on one line.
            while i < b.len() && (b[i] == b'-' || b[i] == b'?') && b.get(i + 1).is_none_or(|&c| c == b' ' || c == b'\t') {
                block += 1;
                i += 1;
                while i < b.len() && (b[i] == b' ' || b[i] == b'\t') {
                    i += 1;
                }
            }
            if block > MAX_NESTING {
                return too_deep(n + 1);
            }
        }
        let mut prev = b' ';
        while i < b.len() {
            let c = b[i];
            match quote {
                Some(b'"') if c == b'\\' => i += 1,
                Some(q) if c == q => {
                    // '' inside a single-quoted scalar is a quote, not its end.
                    if q == b'\'' && b.get(i + 1) == Some(&b'\'') {
                        i += 1;
                    } else {
                        quote = None;
                    }
                }
                Some(_) => {}
                None => match c {
                    b'#' if prev == b' ' || prev == b'\t' => break,
                    b'"' | b'\'' if matches!(prev, b' ' | b'\t' | b'[' | b'{' | b',' | b':' | b'-' | b'?') => quote = Some(c),
                    b'[' | b'{' => {
                        flow += 1;
                        if block + flow > MAX_NESTING {
                            return too_deep(n + 1);
                        }
                    }
                    b']' | b'}' => flow = flow.saturating_sub(1),
                    _ => {}
                },
            }
            prev = c;
            i += 1;
        }
    }
    let openings = text.bytes().filter(|&b| b == b'[' || b == b'{').count();
    if openings > max_flow_openings {
        return Some(format!("{openings} flow collections ('[' or '{{'), more than the maximum of {max_flow_openings}"));
    }
    None
}

/// Refuses XML nested deeper than [`MAX_NESTING`] elements. Comments, CDATA, processing
/// instructions and declarations hold no elements; attribute values may hold '>'.
pub(crate) fn check_xml_nesting(text: &str) -> Result<(), Error> {
    let b = text.as_bytes();
    let line = |i: usize| b[..i.min(b.len())].iter().filter(|&&c| c == b'\n').count() + 1;
    let skip_past = |from: usize, end: &[u8]| -> usize {
        b[from..].windows(end.len()).position(|w| w == end).map_or(b.len(), |p| from + p + end.len())
    };
    let mut depth = 0usize;
    let mut i = 0;
    while i < b.len() {
        if b[i] != b'<' {
            i += 1;
            continue;
        }
        let rest = &b[i..];
        if rest.starts_with(b"<!--") {
            i = skip_past(i + 4, b"-->");
        } else if rest.starts_with(b"<![CDATA[") {
            i = skip_past(i + 9, b"]]>");
        } else if rest.starts_with(b"<?") {
            i = skip_past(i + 2, b"?>");
        } else if rest.starts_with(b"<!") {
            // A declaration; an internal DTD subset in [...] may hold '>'.
            let mut k = i + 2;
            let mut bracket = 0usize;
            while k < b.len() && !(b[k] == b'>' && bracket == 0) {
                match b[k] {
                    b'[' => bracket += 1,
                    b']' => bracket = bracket.saturating_sub(1),
                    _ => {}
                }
                k += 1;
            }
            i = k + 1;
        } else {
            let closing = rest.get(1) == Some(&b'/');
            let mut k = i + 1;
            let mut quote = None;
            while k < b.len() {
                match (quote, b[k]) {
                    (None, b'>') => break,
                    (None, q @ (b'"' | b'\'')) => quote = Some(q),
                    (Some(q), c) if c == q => quote = None,
                    _ => {}
                }
                k += 1;
            }
            let self_closing = k > i + 1 && b[k - 1] == b'/';
            if closing {
                depth = depth.saturating_sub(1);
            } else if !self_closing {
                depth += 1;
                if depth > MAX_NESTING {
                    return Err(too_deep("XML", line(i)));
                }
            }
            i = k + 1;
        }
    }
    Ok(())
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
        check_yaml_nesting(text)?;
        let d: RobotDescription = serde_yaml::from_str(text).map_err(|e| {
            // A file that is no mapping at all (a text file, a URDF) is said to be so:
            // serde would quote its first value as the culprit.
            let kind = match serde_yaml::from_str::<serde_yaml::Value>(text) {
                Ok(serde_yaml::Value::Mapping(_)) | Err(_) => None,
                Ok(serde_yaml::Value::Null) => Some("empty"),
                Ok(serde_yaml::Value::Sequence(_)) => Some("a YAML sequence"),
                Ok(_) => Some("a single YAML scalar (plain text?)"),
            };
            match kind {
                Some(kind) => Error::Config(format!(
                    "robot description: the file is {kind}, not a mapping of description keys (name, geometry, masses, ...)"
                )),
                None => Error::Config(format!("robot description: {}", shortened(&e.to_string()))),
            }
        })?;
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
        check_name("name", &self.name)?;
        for (i, name) in self.joints.iter().enumerate() {
            check_name(&format!("joints[{i}]"), name)?;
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
                if !a.iter().all(|v| v.is_finite()) || crate::spatial::so3::unit_direction(&nalgebra::Vector3::from(a)).is_none() {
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
        // Last: each value is known finite here, so a refusal names a sum, not a typo.
        self.validate_derived()
    }

    /// Every value may be finite and a sum or product of them still overflow (two masses
    /// of 1e308); the algorithms multiply these, so each is bounded by
    /// [`MAX_DERIVED`](crate::multibody::robot::MAX_DERIVED), which leaves room for ordinary inputs.
    fn validate_derived(&self) -> Result<(), Error> {
        use crate::multibody::robot::MAX_DERIVED;
        let g = &self.geometry;
        let total = self.total_mass();
        let within = |v: f64| v <= MAX_DERIVED;
        if !within(total) {
            return Err(invalid_e("masses", total, &format!("the total mass (pelvis + 2 × (thigh + shank + foot)) must stay below {MAX_DERIVED:e} kg")));
        }
        // The farthest any point of the robot gets from the pelvis centre.
        let reach = g.pelvis_half_width + g.thigh_length + g.shank_length + g.foot_length;
        if !within(reach) {
            return Err(invalid_e("geometry", reach, &format!("the robot's reach (pelvis_half_width + thigh_length + shank_length + foot_length) must stay below {MAX_DERIVED:e} m")));
        }
        let moment = total * reach;
        if !within(moment) {
            return Err(invalid_e("masses", moment, &format!("the total mass {total:e} kg times the reach of the geometry {reach:e} m must stay below {MAX_DERIVED:e} kg·m")));
        }
        let rotational = self.inertia.as_ref().map_or(0.0, |i| {
            let sum = |i: &Inertia| [i.ixx, i.iyy, i.izz, i.ixy, i.ixz, i.iyz].iter().map(|v| v.abs()).sum::<f64>();
            sum(&i.pelvis) + 2.0 * (sum(&i.thigh) + sum(&i.shank) + sum(&i.foot))
        });
        let about_pelvis = rotational + total * reach * reach;
        if !within(about_pelvis) {
            return Err(invalid_e("inertia", about_pelvis, &format!("the inertia about the pelvis (link inertias + total mass × reach², masses and geometry) must stay below {MAX_DERIVED:e} kg·m²")));
        }
        let weight_torque = self.gravity * moment;
        if !within(weight_torque) {
            return Err(invalid_e("gravity", weight_torque, &format!("gravity × total mass × reach (the largest gravity torque) must stay below {MAX_DERIVED:e} N·m")));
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

/// `{:e}` keeps 1e300 short (Display writes out all 301 digits).
fn invalid_e(key: &str, v: f64, reason: &str) -> Error {
    Error::InvalidValue { key: key.into(), value: format!("{v:e}"), reason: reason.into() }
}

/// Names go into XML (the URDF), TF frames and log lines, where a control character is
/// either not representable (XML 1.0 has no NUL, not even as &#0;) or breaks the line.
fn check_name(key: &str, name: &str) -> Result<(), Error> {
    match name.chars().find(|c| c.is_control()) {
        None => Ok(()),
        Some(c) => Err(Error::InvalidValue {
            key: key.into(),
            value: format!("{name:?}"),
            reason: format!("a name must not contain a control character ({:?})", c),
        }),
    }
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
    // Scaled to its largest entry first: the norm of entries near 1e308 overflows, and
    // an infinite tolerance would pass any tensor.
    let scale = m.abs().max().max(f64::MIN_POSITIVE);
    let eig = (m / scale).symmetric_eigenvalues() * scale;
    let tol = 1e-12 * (1.0 + 3.0 * scale);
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
