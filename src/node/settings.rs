//! The node's parameters and what they select.

use super::gravity::ImuSettings;
use crate::params::{as_bool, as_double, as_string, load_robot, ParameterValue, UnknownParameters};
use biped_model::thesis::pendulum::{Pivot, Stance};
use biped_model::io::urdf_export::urdf;
use biped_model::urdf_import::robot_from_urdf;
use biped_model::{Convention, Link, LinkIndex, Robot};

use nalgebra::Vector3;

/// The node's parameters, typed. Defaults are those of the issue.
#[derive(Clone, Debug, PartialEq)]
pub struct NodeParams {
    /// A robot description YAML or a `.urdf`; empty = `robot_description`, else the
    /// embedded thesis robot.
    pub config_file: String,
    /// The URDF itself, as robot_state_publisher takes it.
    pub robot_description: String,
    /// auto | topic: where the robot comes from ([`DescriptionSource`]).
    pub description_source: String,
    /// The pendulum's feet (URDF link names); empty = the robot's own (the thesis
    /// robot's left_foot and right_foot; none for a URDF).
    pub left_foot_frame: String,
    pub right_foot_frame: String,
    /// The contact point in each foot frame; empty = the foot frame's origin (the thesis
    /// robot: the point `pivot` names).
    pub left_foot_contact: Vec<f64>,
    pub right_foot_contact: Vec<f64>,
    /// thesis | chained; empty = the file's.
    pub axis_convention: String,
    /// left | right | auto
    pub stance_side: String,
    /// ankle | toe | foot_centre
    pub pivot: String,
    /// Name of the pelvis (root) frame.
    pub base_frame: String,
    /// Prepended to every frame name.
    pub frame_prefix: String,
    pub publish_tf: bool,
    /// The URDF on `robot_description` (transient local, once at startup).
    pub publish_robot_description: bool,
    /// RViz markers on `markers`.
    pub publish_markers: bool,
    /// Built into every ROS node (the node stamps outputs with the input's stamp anyway).
    pub use_sim_time: bool,
    /// Subscribe sensor_msgs/Imu on `imu`: CoM and pendulum in the gravity-aligned
    /// footprint frame.
    pub use_imu: bool,
    /// The link the IMU is fixed to; empty = the root link.
    pub imu_frame: String,
    /// The footprint frame's name (REP-120).
    pub footprint_frame: String,
    /// base (REP-120: the base's yaw) | world (the IMU's heading)
    pub footprint_heading: String,
    /// rclcpp's `qos_overrides.*` parameters as given, read against the resolved
    /// joint_states topic by [`joint_states_qos`].
    pub qos_overrides: Vec<(String, ParameterValue)>,
    /// Subscribe the feet's force/torque sensors (`left_foot/wrench`, `right_foot/wrench`).
    pub foot_wrenches: bool,
    /// 1.0: the sensors report the ground's wrench on the foot; -1.0: the foot's on the ground.
    pub foot_wrench_sign: f64,
    /// Seconds a wrench may be older than the JointState it is used with.
    pub foot_wrench_max_age: f64,
    /// Fractions of the robot's weight: a foot comes into contact above the first, leaves
    /// it below the second.
    pub contact_load_on: f64,
    pub contact_load_off: f64,
    /// Without sensors: both feet are in contact when their heights differ by at most this (m).
    pub contact_height_band: f64,
    /// With sensors: the pendulum's pivot is the stance foot's measured CoP.
    pub pivot_from_cop: bool,
    /// Each foot's sole (m), for the support polygon: 0 and 0 = the foot link's collision
    /// box in the URDF, else a point foot.
    pub sole_length: f64,
    pub sole_width: f64,
    /// The sole's centre in the foot frame; empty = the contact point.
    pub sole_offset: Vec<f64>,
    /// `standing_torques`: the static contact torques per JointState.
    pub publish_standing_torques: bool,
}

impl Default for NodeParams {
    fn default() -> Self {
        NodeParams {
            config_file: String::new(),
            robot_description: String::new(),
            description_source: "auto".into(),
            left_foot_frame: String::new(),
            right_foot_frame: String::new(),
            left_foot_contact: Vec::new(),
            right_foot_contact: Vec::new(),
            axis_convention: String::new(),
            stance_side: "auto".into(),
            pivot: "foot_centre".into(),
            base_frame: "pelvis".into(),
            frame_prefix: String::new(),
            publish_tf: true,
            publish_robot_description: true,
            publish_markers: true,
            use_sim_time: false,
            use_imu: false,
            imu_frame: String::new(),
            footprint_frame: "base_footprint".into(),
            footprint_heading: "base".into(),
            qos_overrides: Vec::new(),
            foot_wrenches: false,
            foot_wrench_sign: 1.0,
            foot_wrench_max_age: 0.1,
            contact_load_on: 0.1,
            contact_load_off: 0.05,
            contact_height_band: 0.005,
            pivot_from_cop: true,
            sole_length: 0.0,
            sole_width: 0.0,
            sole_offset: Vec::new(),
            publish_standing_torques: false,
        }
    }
}

pub const PARAMETER_NAMES: [&str; 32] = [
    "config_file",
    "robot_description",
    "description_source",
    "left_foot_frame",
    "right_foot_frame",
    "left_foot_contact",
    "right_foot_contact",
    "link_names",
    "axis_convention",
    "stance_side",
    "pivot",
    "base_frame",
    "frame_prefix",
    "publish_tf",
    "publish_robot_description",
    "publish_markers",
    "use_sim_time",
    "use_imu",
    "imu_frame",
    "footprint_frame",
    "footprint_heading",
    "foot_wrenches",
    "foot_wrench_sign",
    "foot_wrench_max_age",
    "contact_load_on",
    "contact_load_off",
    "contact_height_band",
    "pivot_from_cop",
    "sole_length",
    "sole_width",
    "sole_offset",
    "publish_standing_torques",
];

impl NodeParams {
    /// Applies `values` in order (later wins). Unknown names are returned as warnings.
    pub fn from_values(values: &[(String, ParameterValue)]) -> Result<(NodeParams, Vec<String>), String> {
        let mut p = NodeParams::default();
        let mut warnings = Vec::new();
        let mut unknown = UnknownParameters::default();
        for (name, v) in values {
            match name.as_str() {
                "config_file" => p.config_file = as_string(name, v)?,
                "robot_description" => p.robot_description = as_string(name, v)?,
                "description_source" => p.description_source = as_string(name, v)?,
                "left_foot_frame" => p.left_foot_frame = as_string(name, v)?,
                "right_foot_frame" => p.right_foot_frame = as_string(name, v)?,
                "left_foot_contact" => p.left_foot_contact = as_point(name, v)?,
                "right_foot_contact" => p.right_foot_contact = as_point(name, v)?,
                "link_names" => warnings.push(
                    "parameter 'link_names' is read-only (the robot's links, in URDF order): the value given is ignored"
                        .into(),
                ),
                "axis_convention" => p.axis_convention = as_string(name, v)?,
                "stance_side" => p.stance_side = as_string(name, v)?,
                "pivot" => p.pivot = as_string(name, v)?,
                "base_frame" => p.base_frame = as_string(name, v)?,
                "frame_prefix" => p.frame_prefix = as_string(name, v)?,
                "publish_tf" => p.publish_tf = as_bool(name, v)?,
                "publish_robot_description" => p.publish_robot_description = as_bool(name, v)?,
                "publish_markers" => p.publish_markers = as_bool(name, v)?,
                "use_sim_time" => p.use_sim_time = as_bool(name, v)?,
                "use_imu" => p.use_imu = as_bool(name, v)?,
                "imu_frame" => p.imu_frame = as_string(name, v)?,
                "footprint_frame" => p.footprint_frame = as_string(name, v)?,
                "footprint_heading" => p.footprint_heading = as_string(name, v)?,
                "foot_wrenches" => p.foot_wrenches = as_bool(name, v)?,
                "foot_wrench_sign" => p.foot_wrench_sign = as_double(name, v)?,
                "foot_wrench_max_age" => p.foot_wrench_max_age = as_double(name, v)?,
                "contact_load_on" => p.contact_load_on = as_double(name, v)?,
                "contact_load_off" => p.contact_load_off = as_double(name, v)?,
                "contact_height_band" => p.contact_height_band = as_double(name, v)?,
                "pivot_from_cop" => p.pivot_from_cop = as_bool(name, v)?,
                "sole_length" => p.sole_length = as_double(name, v)?,
                "sole_width" => p.sole_width = as_double(name, v)?,
                "sole_offset" => p.sole_offset = as_point(name, v)?,
                "publish_standing_torques" => p.publish_standing_torques = as_bool(name, v)?,
                n if n.starts_with("qos_overrides.") => p.qos_overrides.push((n.to_string(), v.clone())),
                other => unknown.add(other),
            }
        }
        warnings.extend(unknown.warning(&PARAMETER_NAMES));
        if p.base_frame.trim().is_empty() {
            return Err("parameter 'base_frame' must not be empty".into());
        }
        if p.source()? == DescriptionSource::Topic {
            for (param, given) in [("robot_description", &p.robot_description), ("config_file", &p.config_file)] {
                if !given.trim().is_empty() {
                    return Err(format!(
                        "parameter 'description_source' is 'topic' but '{param}' is set too: the robot comes from \
                         one of them; leave '{param}' empty, or use description_source auto"
                    ));
                }
            }
        }
        match (p.sole_length, p.sole_width) {
            (0.0, 0.0) => {}
            (l, w) if l.is_finite() && w.is_finite() && l > 0.0 && w > 0.0 => {}
            (l, w) => {
                return Err(format!(
                    "parameters 'sole_length' and 'sole_width' must both be finite and > 0 (m), or both 0 (the foot's \
                     collision box, else a point foot); got {l:?} x {w:?}"
                ))
            }
        }
        Ok((p, warnings))
    }

    /// Where the robot comes from, checked.
    pub fn source(&self) -> Result<DescriptionSource, String> {
        match self.description_source.trim() {
            "auto" => Ok(DescriptionSource::Auto),
            "topic" => Ok(DescriptionSource::Topic),
            other => Err(format!("parameter 'description_source': expected auto or topic, got '{other}'")),
        }
    }

    /// The IMU parameters, checked; None without `use_imu`.
    pub fn imu(&self) -> Result<Option<ImuSettings>, String> {
        ImuSettings::from_params(self.use_imu, &self.imu_frame, &self.footprint_frame, &self.footprint_heading)
    }

    /// (name, value) of every parameter, for declaring them on the node.
    pub fn declared(&self) -> Vec<(&'static str, ParameterValue)> {
        vec![
            ("config_file", ParameterValue::String(self.config_file.clone())),
            ("robot_description", ParameterValue::String(self.robot_description.clone())),
            ("description_source", ParameterValue::String(self.description_source.clone())),
            ("left_foot_frame", ParameterValue::String(self.left_foot_frame.clone())),
            ("right_foot_frame", ParameterValue::String(self.right_foot_frame.clone())),
            ("left_foot_contact", ParameterValue::DoubleArray(self.left_foot_contact.clone())),
            ("right_foot_contact", ParameterValue::DoubleArray(self.right_foot_contact.clone())),
            ("axis_convention", ParameterValue::String(self.axis_convention.clone())),
            ("stance_side", ParameterValue::String(self.stance_side.clone())),
            ("pivot", ParameterValue::String(self.pivot.clone())),
            ("base_frame", ParameterValue::String(self.base_frame.clone())),
            ("frame_prefix", ParameterValue::String(self.frame_prefix.clone())),
            ("publish_tf", ParameterValue::Boolean(self.publish_tf)),
            ("publish_robot_description", ParameterValue::Boolean(self.publish_robot_description)),
            ("publish_markers", ParameterValue::Boolean(self.publish_markers)),
            ("use_sim_time", ParameterValue::Boolean(self.use_sim_time)),
            ("use_imu", ParameterValue::Boolean(self.use_imu)),
            ("imu_frame", ParameterValue::String(self.imu_frame.clone())),
            ("footprint_frame", ParameterValue::String(self.footprint_frame.clone())),
            ("footprint_heading", ParameterValue::String(self.footprint_heading.clone())),
            ("foot_wrenches", ParameterValue::Boolean(self.foot_wrenches)),
            ("foot_wrench_sign", ParameterValue::Double(self.foot_wrench_sign)),
            ("foot_wrench_max_age", ParameterValue::Double(self.foot_wrench_max_age)),
            ("contact_load_on", ParameterValue::Double(self.contact_load_on)),
            ("contact_load_off", ParameterValue::Double(self.contact_load_off)),
            ("contact_height_band", ParameterValue::Double(self.contact_height_band)),
            ("pivot_from_cop", ParameterValue::Boolean(self.pivot_from_cop)),
            ("sole_length", ParameterValue::Double(self.sole_length)),
            ("sole_width", ParameterValue::Double(self.sole_width)),
            ("sole_offset", ParameterValue::DoubleArray(self.sole_offset.clone())),
            ("publish_standing_torques", ParameterValue::Boolean(self.publish_standing_torques)),
        ]
    }
}

/// Where the node's robot comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DescriptionSource {
    /// `robot_description` or `config_file` when given, else the embedded thesis robot;
    /// the `robot_description` topic is not read (the node publishes its own there).
    Auto,
    /// The URDF on the `robot_description` topic (transient local), as Jazzy's
    /// controller_manager takes it: the node waits for the first valid one and rebuilds
    /// the robot on a different one.
    Topic,
}

/// The joint_states reader's QoS: the node's default (best effort, volatile, keep last
/// 10) with rclcpp's `qos_overrides.<resolved topic>.subscription.<policy>` parameters
/// applied, as robot_state_publisher takes them; a bad value is one line naming the
/// parameter. The other `qos_overrides.*` parameters give one warning naming them.
pub fn joint_states_qos(p: &NodeParams, resolved: &str) -> Result<(ReaderQos, Option<String>), String> {
    let mut qos = ReaderQos::default();
    let mut others = UnknownParameters::default();
    let prefix = format!("qos_overrides.{resolved}.subscription.");
    for (name, v) in &p.qos_overrides {
        let Some(policy) = name.strip_prefix(&prefix) else {
            others.add(name);
            continue;
        };
        let choice = |choices: &[&'static str]| -> Result<&'static str, String> {
            match v {
                ParameterValue::String(s) => choices.iter().copied().find(|c| *c == s.as_str()),
                _ => None,
            }
            .ok_or_else(|| {
                format!("parameter '{name}': expected one of {}, got {}", choices.join(", "), shown(v))
            })
        };
        match policy {
            "reliability" => qos.reliable = choice(&["reliable", "best_effort"])? == "reliable",
            "durability" => qos.transient_local = choice(&["volatile", "transient_local"])? == "transient_local",
            "history" => qos.keep_all = choice(&["keep_last", "keep_all"])? == "keep_all",
            "depth" => {
                qos.depth = match v {
                    ParameterValue::Integer(d) if (1..=ReaderQos::MAX_DEPTH as i64).contains(d) => *d as usize,
                    _ => {
                        return Err(format!(
                            "parameter '{name}': expected an integer from 1 to {}, got {}",
                            ReaderQos::MAX_DEPTH,
                            shown(v)
                        ))
                    }
                }
            }
            _ => {
                return Err(format!(
                    "parameter '{name}': unknown QoS policy '{policy}' (the joint_states subscription takes reliability, durability, history, depth)"
                ))
            }
        }
        qos.overridden = true;
    }
    let known = [format!("{prefix}{{reliability,durability,history,depth}}")];
    let known: Vec<&str> = known.iter().map(String::as_str).collect();
    Ok((qos, others.warning(&known)))
}

/// A parameter value as the user wrote it, shortened.
fn shown(v: &ParameterValue) -> String {
    let s = match v {
        ParameterValue::String(s) => format!("'{s}'"),
        ParameterValue::Integer(i) => i.to_string(),
        other => crate::params::type_name(other).to_string(),
    };
    if s.chars().count() > 64 {
        format!("{}…", s.chars().take(64).collect::<String>())
    } else {
        s
    }
}

pub use crate::endpoints::ReaderQos;

impl Default for ReaderQos {
    /// Best effort matches reliable and best-effort writers alike and never slows a
    /// reliable writer down.
    fn default() -> Self {
        ReaderQos { reliable: false, transient_local: false, keep_all: false, depth: 10, overridden: false }
    }
}

impl std::fmt::Display for ReaderQos {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let r = if self.reliable { "reliable" } else { "best_effort" };
        let d = if self.transient_local { "transient_local" } else { "volatile" };
        if self.keep_all {
            write!(f, "{r}, {d}, keep_all")
        } else {
            write!(f, "{r}, {d}, keep_last {}", self.depth)
        }
    }
}

/// A point in a foot frame: three finite doubles (integers accepted), or empty.
fn as_point(name: &str, v: &ParameterValue) -> Result<Vec<f64>, String> {
    let values = match v {
        ParameterValue::DoubleArray(d) => d.clone(),
        ParameterValue::IntegerArray(i) => i.iter().map(|&x| x as f64).collect(),
        ParameterValue::NotSet => Vec::new(),
        ParameterValue::StringArray(s) if s.is_empty() => Vec::new(),
        other => return Err(format!("parameter '{name}' must be an array of 3 numbers [x, y, z], got {other:?}")),
    };
    if !(values.is_empty() || values.len() == 3) || values.iter().any(|x| !x.is_finite()) {
        return Err(format!("parameter '{name}' must be 3 finite numbers [x, y, z] (metres, in the foot frame), got {values:?}"));
    }
    Ok(values)
}

/// The URDF the parameters name, if any: (text, where from).
pub fn urdf_source(p: &NodeParams) -> Result<Option<(String, String)>, String> {
    let file = p.config_file.trim();
    if file.to_ascii_lowercase().ends_with(".urdf") {
        // Regular files of bounded size only, as for the YAML descriptions: a FIFO named
        // robot.urdf would otherwise hang the start-up.
        let text = biped_model::description::read_text_file(std::path::Path::new(file))
            .map_err(|e| format!("parameter 'config_file': {e}"))?;
        return Ok(Some((text, format!("'{file}'"))));
    }
    if file.is_empty() && !p.robot_description.trim().is_empty() {
        // The same limit as a file: a parameter file (at most twice that) could otherwise
        // bring a description no config_file may have.
        let max = biped_model::description::MAX_DESCRIPTION_BYTES;
        if p.robot_description.len() as u64 > max {
            return Err(format!(
                "parameter 'robot_description': {} bytes, more than the maximum of {max} bytes (16 MiB, as for config_file)",
                p.robot_description.len()
            ));
        }
        return Ok(Some((p.robot_description.clone(), "parameter robot_description".into())));
    }
    Ok(None)
}

/// The pendulum's feet: link indices and the contact point in each foot's frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Feet {
    /// [left, right]
    pub links: [LinkIndex; 2],
    pub contacts: [Vector3<f64>; 2],
}

/// What the parameters select: one rigid-body tree, whatever the robot came from (the
/// thesis robot and its YAML descriptions are trees of the general engine too).
#[derive(Clone, Debug)]
pub struct RobotSettings {
    pub robot: Robot,
    /// The URDF published on `robot_description`: a URDF robot's own text, unchanged, or
    /// the thesis/YAML robot's (`biped urdf`, root link named `base_frame`).
    pub urdf: String,
    /// Where the robot comes from, for the start-up line.
    pub source: String,
    /// The links of `link_poses`, in message order (indices into `robot.links`).
    pub published: Vec<LinkIndex>,
    pub feet: Option<Feet>,
    /// What the pendulum stands on (for the start-up line), or why there is none.
    pub pendulum: Result<String, String>,
    pub stance: Stance,
    pub frame_prefix: String,
    pub publish_tf: bool,
    pub publish_robot_description: bool,
    pub publish_markers: bool,
    /// With `use_imu`: the IMU parameters and the index of the IMU's link.
    pub imu: Option<(ImuSettings, LinkIndex)>,
    /// The feet's sensors and how contacts are decided (used only with feet).
    pub contacts: super::stance::ContactSettings,
    /// With feet: each foot's sole, for the support polygon.
    pub soles: [super::stance::SoleShape; 2],
    pub publish_standing_torques: bool,
}

/// NodeParams has checked the values: empty or three finite numbers.
fn contact(v: &[f64]) -> Vector3<f64> {
    if v.len() == 3 {
        Vector3::new(v[0], v[1], v[2])
    } else {
        Vector3::zeros()
    }
}

/// Up to a dozen of the robot's link names, for messages.
pub fn link_list(robot: &Robot) -> String {
    const SHOWN: usize = 12;
    let mut s: Vec<&str> = robot.links.iter().take(SHOWN).map(|l| l.name.as_str()).collect();
    if robot.links.len() > SHOWN {
        s.push("...");
    }
    s.join(", ")
}

/// The robot the parameters select, and the warnings worth a line at start-up.
pub fn choose(p: &NodeParams) -> Result<(RobotSettings, Vec<String>), String> {
    let mut warnings = Vec::new();
    let settings = match urdf_source(p)? {
        Some((urdf, source)) => {
            if !p.config_file.trim().is_empty() && !p.robot_description.trim().is_empty() {
                warnings.push(format!(
                    "both config_file and robot_description are set: the robot is config_file's ({source})"
                ));
            }
            if p.base_frame != NodeParams::default().base_frame {
                warnings.push(format!(
                    "base_frame '{}' is ignored for a URDF robot: its frames are its link names",
                    p.base_frame
                ));
            }
            urdf_robot(p, urdf, source)?
        }
        None => {
            let s = RobotSettings::from_description(p)?;
            crate::names::check_frame_ids("parameter 'base_frame'", &p.frame_prefix, [p.base_frame.as_str()])?;
            check_servable(&s)?;
            s
        }
    };
    if p.use_imu {
        crate::names::check_frame_ids("parameter 'footprint_frame'", &p.frame_prefix, [p.footprint_frame.trim()])?;
    }
    Ok((settings, warnings))
}

/// A URDF robot as the node serves it: its links valid frame ids with the prefix, and a
/// JointState naming all its joints within what the node reads of one sample.
pub fn urdf_robot(p: &NodeParams, urdf: String, source: String) -> Result<RobotSettings, String> {
    let s = RobotSettings::from_urdf(p, urdf, source)?;
    crate::names::check_frame_ids("link", &p.frame_prefix, s.robot.links.iter().map(|l| l.name.as_str()))?;
    check_servable(&s)?;
    Ok(s)
}

fn check_servable(settings: &RobotSettings) -> Result<(), String> {
    let smallest = super::input::smallest_joint_state_bytes(settings.robot.joint_names());
    if smallest > u64::from(super::input::MAX_SAMPLE_BYTES) {
        return Err(format!(
            "robot '{}' has {} joints: a JointState naming them all takes at least {smallest} bytes, more than \
             the {} bytes (1 MiB) the node reads of one sample, so none could be served",
            settings.robot.name,
            settings.robot.njoints(),
            super::input::MAX_SAMPLE_BYTES
        ));
    }
    Ok(())
}

/// With description_source `topic`, the parameters' checks that need no robot, at
/// start-up (the rest are the received URDF's); the warnings worth a line.
pub fn check_for_topic(p: &NodeParams) -> Result<Vec<String>, String> {
    Stance::parse(&p.stance_side).map_err(|e| format!("parameter {e}"))?;
    p.imu()?;
    if p.use_imu {
        crate::names::check_frame_ids("parameter 'footprint_frame'", &p.frame_prefix, [p.footprint_frame.trim()])?;
    }
    let mut warnings = Vec::new();
    if p.base_frame != NodeParams::default().base_frame {
        warnings.push(format!("base_frame '{}' is ignored for a URDF robot: its frames are its link names", p.base_frame));
    }
    Ok(warnings)
}

/// The robot of a URDF received on the `robot_description` topic (`topic`, resolved),
/// checked as a `robot_description` parameter is: not empty, within the size limit, a
/// tree the node can serve with the node's parameters (feet, IMU link).
pub fn topic_robot(p: &NodeParams, urdf: &str, topic: &str) -> Result<RobotSettings, String> {
    if urdf.trim().is_empty() {
        return Err("the URDF is empty".into());
    }
    let max = biped_model::description::MAX_DESCRIPTION_BYTES;
    if urdf.len() as u64 > max {
        return Err(format!("the URDF is {} bytes, more than the maximum of {max} bytes (16 MiB, as for config_file)", urdf.len()));
    }
    urdf_robot(p, urdf.to_string(), format!("topic {topic}"))
}

impl RobotSettings {
    /// A URDF robot: every link published, feet from `left_foot_frame`/`right_foot_frame`.
    pub fn from_urdf(p: &NodeParams, urdf: String, source: String) -> Result<RobotSettings, String> {
        let robot = robot_from_urdf(&urdf).map_err(|e| format!("robot from {source}: {e}"))?;
        let (left, right) = (p.left_foot_frame.trim(), p.right_foot_frame.trim());
        let (feet, pendulum) = match (left.is_empty(), right.is_empty()) {
            (true, true) => (None, Err("no feet configured (set left_foot_frame and right_foot_frame to URDF links)".to_string())),
            (false, false) => {
                let find = |param: &str, name: &str| {
                    robot.link_index(name).ok_or_else(|| {
                        format!("parameter '{param}': the URDF has no link '{name}' (its links: {})", link_list(&robot))
                    })
                };
                let links = [find("left_foot_frame", left)?, find("right_foot_frame", right)?];
                if links[0] == links[1] {
                    return Err(format!("parameters 'left_foot_frame' and 'right_foot_frame' both name '{left}'"));
                }
                let contacts = [contact(&p.left_foot_contact), contact(&p.right_foot_contact)];
                let text = format!("contacts {:?} and {:?}", contacts[0].as_slice(), contacts[1].as_slice());
                (Some(Feet { links, contacts }), Ok(text))
            }
            _ => return Err("parameters 'left_foot_frame' and 'right_foot_frame': give both feet, or neither".into()),
        };
        let published = robot.link_indices().collect();
        RobotSettings::finish(p, robot, urdf, format!("{source} (URDF)"), published, feet, pendulum)
    }

    /// The thesis robot or a YAML description, `chained` convention: its frame tree, the
    /// root named `base_frame`, its 7 links published, its feet's contact point from `pivot`.
    pub fn from_description(p: &NodeParams) -> Result<RobotSettings, String> {
        let (model, source) = load_robot(&p.config_file)?;
        let convention = match p.axis_convention.trim() {
            "" => model.convention,
            c => Convention::parse(c).map_err(|e| format!("parameter {e}"))?,
        };
        if convention == Convention::Thesis {
            let from = if p.axis_convention.trim().is_empty() { source.clone() } else { "parameter axis_convention".into() };
            return Err(format!(
                "axis convention 'thesis' (from {from}) is not served by the node: its ankle axis moves with hip roll \
                 and knee, so it is no tree with fixed joint axes (and its TF would contradict its own URDF); use \
                 'chained' here, and the CLI for the thesis's own axes: `biped fk --convention thesis`"
            ));
        }
        let pivot = Pivot::parse(&p.pivot).map_err(|e| format!("parameter {e}"))?;
        // The description's pendulum knows its own feet and pivots only.
        for (param, value, foot) in
            [("left_foot_frame", &p.left_foot_frame, "left_foot"), ("right_foot_frame", &p.right_foot_frame, "right_foot")]
        {
            if !value.is_empty() && value != foot {
                return Err(format!(
                    "parameter '{param}': '{value}' is not a foot of the thesis/YAML robot (its feet are left_foot and \
                     right_foot); give a URDF (robot_description or a .urdf config_file) to use other links"
                ));
            }
        }
        if !p.left_foot_contact.is_empty() || !p.right_foot_contact.is_empty() {
            return Err("parameters 'left_foot_contact'/'right_foot_contact' apply to a URDF robot; the thesis/YAML \
                        robot's contact point is chosen by 'pivot' (foot_centre, ankle, toe)"
                .into());
        }
        let root = p.base_frame.trim();
        let robot = renamed_root(model.robot.clone(), root)?;
        let urdf = urdf(&model, "", root);
        let link = |name: &str| robot.link_index(name).expect("the frame tree has every link of the description");
        let published = Link::ALL.iter().map(|&l| model.link_index(l)).collect();
        // Each pivot is the origin of a frame of the foot: the sole's centre, the toe, the ankle.
        let frame = match pivot {
            Pivot::FootCentre => "sole",
            Pivot::Toe => "toe",
            Pivot::Ankle => "foot",
        };
        let links = [link(&format!("left_{frame}")), link(&format!("right_{frame}"))];
        let feet = Feet { links, contacts: [Vector3::zeros(); 2] };
        let pendulum = Ok(format!("pivot {}", p.pivot.trim()));
        RobotSettings::finish(p, robot, urdf, source, published, Some(feet), pendulum)
    }

    fn finish(
        p: &NodeParams,
        robot: Robot,
        urdf: String,
        source: String,
        published: Vec<LinkIndex>,
        feet: Option<Feet>,
        pendulum: Result<String, String>,
    ) -> Result<RobotSettings, String> {
        let stance = Stance::parse(&p.stance_side).map_err(|e| format!("parameter {e}"))?;
        let imu = match p.imu()? {
            None => None,
            Some(s) => {
                let link = if s.imu_frame.is_empty() {
                    robot.link_index(robot.root_link()).expect("the root is a link")
                } else {
                    robot.link_index(&s.imu_frame).ok_or_else(|| {
                        format!("parameter 'imu_frame': the robot has no link '{}' (its links: {})", s.imu_frame, link_list(&robot))
                    })?
                };
                if feet.is_none() {
                    return Err("parameter 'use_imu': the footprint frame stands on the feet; set left_foot_frame and \
                                right_foot_frame too"
                        .into());
                }
                Some((s, link))
            }
        };
        let contacts = super::stance::ContactSettings::from_params(
            p.foot_wrenches,
            p.foot_wrench_sign,
            p.foot_wrench_max_age,
            p.contact_load_on,
            p.contact_load_off,
            p.contact_height_band,
            p.pivot_from_cop,
            robot.total_mass * robot.gravity,
        )?;
        if p.foot_wrenches && feet.is_none() {
            return Err("parameter 'foot_wrenches': the sensors are the feet's; set left_foot_frame and right_foot_frame too".into());
        }
        let soles = match &feet {
            Some(f) => super::stance::soles((p.sole_length, p.sole_width, &p.sole_offset), &urdf, &robot, [0, 1].map(|s| (f.links[s], f.contacts[s])))?,
            None => Default::default(),
        };
        Ok(RobotSettings {
            contacts,
            robot,
            urdf,
            source,
            published,
            feet,
            pendulum,
            stance,
            frame_prefix: p.frame_prefix.clone(),
            publish_tf: p.publish_tf,
            publish_robot_description: p.publish_robot_description,
            publish_markers: p.publish_markers,
            imu,
            soles,
            publish_standing_torques: p.publish_standing_torques,
        })
    }

    /// The names of the links of `link_poses`, in message order.
    pub fn link_names(&self) -> Vec<String> {
        self.published.iter().map(|&l| self.robot.links[l].name.clone()).collect()
    }
}

/// The tree with its root link renamed (the thesis robot's `base_frame`).
fn renamed_root(mut robot: Robot, root: &str) -> Result<Robot, String> {
    let old = robot.root_link().to_string();
    if root == old {
        return Ok(robot);
    }
    if robot.link_index(root).is_some() {
        return Err(format!(
            "parameter 'base_frame': '{root}' is already the name of another link of the robot ({})",
            link_list(&robot)
        ));
    }
    robot.rename_link(&old, root).map_err(|e| format!("parameter 'base_frame': {e}"))?;
    Ok(robot)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::params_from_file;

    #[test]
    fn qos_overrides_from_a_parameter_file_under_the_resolved_topic() {
        let text = "/**:\n  ros__parameters:\n    qos_overrides:\n      /biped/joint_states:\n        subscription:\n          \
                    reliability: reliable\n          depth: 4\n          history: keep_all\n      /joint_states:\n        \
                    subscription:\n          depth: 3\n";
        let values = params_from_file(text, "p.yaml", "/biped/biped_dynamics_node").unwrap();
        let (p, w) = NodeParams::from_values(&values).unwrap();
        assert!(w.is_empty(), "{w:?}");
        let (q, warning) = joint_states_qos(&p, "/biped/joint_states").unwrap();
        assert_eq!(q, ReaderQos { reliable: true, transient_local: false, keep_all: true, depth: 4, overridden: true });
        assert!(warning.unwrap().contains("'qos_overrides./joint_states.subscription.depth'"));
        let (q, _) = joint_states_qos(&p, "/joint_states").unwrap();
        assert_eq!(q, ReaderQos { depth: 3, overridden: true, ..ReaderQos::default() });
        let (q, none) = joint_states_qos(&NodeParams::default(), "/joint_states").unwrap();
        assert_eq!((q, none), (ReaderQos::default(), None));
    }

    #[test]
    fn typed_parameters() {
        let (p, w) = NodeParams::from_values(&[]).unwrap();
        assert_eq!(p, NodeParams::default());
        assert!(w.is_empty());
        let bad = NodeParams::from_values(&[("publish_tf".into(), ParameterValue::String("yes".into()))]).unwrap_err();
        assert!(bad.contains("publish_tf") && bad.contains("bool"), "{bad}");
        let bad = NodeParams::from_values(&[("pivot".into(), ParameterValue::Integer(3))]).unwrap_err();
        assert!(bad.contains("must be a string"), "{bad}");
        let (p, _) = NodeParams::from_values(&[("config_file".into(), ParameterValue::NotSet)]).unwrap();
        assert_eq!(p.config_file, "");
        assert!(NodeParams::from_values(&[("base_frame".into(), ParameterValue::String("".into()))]).is_err());
        // link_names is the robot's, declared by the node
        assert_eq!(p.declared().len() + 1, PARAMETER_NAMES.len());
        let (p, _) =
            NodeParams::from_values(&[("left_foot_contact".into(), ParameterValue::DoubleArray(vec![0.1, 0.0, -0.02]))])
                .unwrap();
        assert_eq!(p.left_foot_contact, [0.1, 0.0, -0.02]);
        let bad = NodeParams::from_values(&[("right_foot_contact".into(), ParameterValue::DoubleArray(vec![1.0]))])
            .unwrap_err();
        assert!(bad.contains("right_foot_contact") && bad.contains("3"), "{bad}");
    }

    #[test]
    fn params_file_sections_by_node() {
        let file = "/**:\n  ros__parameters:\n    pivot: toe\n    nested:\n      deeper: [1, 2]\n\
                    robot1:\n  dyn:\n    ros__parameters:\n      stance_side: left\n      publish_tf: false\n";
        let (p, warnings) = NodeParams::from_values(&params_from_file(file, "f.yaml", "/robot1/dyn").unwrap()).unwrap();
        assert_eq!((p.pivot.as_str(), p.stance_side.as_str(), p.publish_tf), ("toe", "left", false));
        assert_eq!(warnings.len(), 1);
        assert!(warnings[0].contains("nested.deeper"), "{warnings:?}");
        let (p, _) = NodeParams::from_values(&params_from_file(file, "f.yaml", "/dyn").unwrap()).unwrap();
        assert_eq!((p.stance_side.as_str(), p.publish_tf), ("auto", true));
    }

    #[test]
    fn urdf_from_either_parameter() {
        let p = |config_file: &str, robot_description: &str| NodeParams {
            config_file: config_file.into(),
            robot_description: robot_description.into(),
            ..Default::default()
        };
        assert_eq!(urdf_source(&p("", "")).unwrap(), None);
        assert_eq!(urdf_source(&p("", "<robot/>")).unwrap(), Some(("<robot/>".into(), "parameter robot_description".into())));
        // a YAML config_file wins over robot_description, and is not a URDF
        assert_eq!(urdf_source(&p("config/thesis.yaml", "<robot/>")).unwrap(), None);
        let bolt = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/gold/urdf/bolt.urdf");
        let (text, source) = urdf_source(&p(bolt, "<robot/>")).unwrap().unwrap();
        assert!(text.contains("<robot name=\"bolt\"") && source.contains("bolt.urdf"));
        let e = urdf_source(&p("/nonexistent/r.URDF", "")).unwrap_err();
        assert!(e.contains("config_file") && e.contains("/nonexistent/r.URDF"), "{e}");
        // the thesis robot's feet are its own; contacts are chosen by `pivot`
        let e = RobotSettings::from_description(&NodeParams { left_foot_frame: "FL_FOOT".into(), ..Default::default() }).unwrap_err();
        assert!(e.contains("left_foot_frame") && e.contains("URDF"), "{e}");
        let same = NodeParams { left_foot_frame: "left_foot".into(), right_foot_frame: "right_foot".into(), ..Default::default() };
        assert!(RobotSettings::from_description(&same).is_ok());
        let e = RobotSettings::from_description(&NodeParams { right_foot_contact: vec![0.0; 3], ..Default::default() }).unwrap_err();
        assert!(e.contains("pivot"), "{e}");
    }

    #[test]
    fn settings_errors_are_clear() {
        let bad = |p: NodeParams| RobotSettings::from_description(&p).unwrap_err();
        assert!(bad(NodeParams { axis_convention: "weird".into(), ..Default::default() }).contains("axis_convention"));
        assert!(bad(NodeParams { stance_side: "middle".into(), ..Default::default() }).contains("stance_side"));
        assert!(bad(NodeParams { pivot: "heel".into(), ..Default::default() }).contains("pivot"));
        let e = bad(NodeParams { config_file: "/nonexistent/robot.yaml".into(), ..Default::default() });
        assert!(e.contains("config_file") && e.contains("/nonexistent/robot.yaml"), "{e}");
        let e = bad(NodeParams { base_frame: "left_thigh".into(), ..Default::default() });
        assert!(e.contains("base_frame") && e.contains("left_thigh"), "{e}");
    }

    /// The thesis convention is refused with one line that names the CLI, from the
    /// parameter and from a description that asks for it.
    #[test]
    fn the_thesis_convention_is_the_clis() {
        let e = RobotSettings::from_description(&NodeParams { axis_convention: "thesis".into(), ..Default::default() })
            .unwrap_err();
        assert!(e.contains("parameter axis_convention") && e.contains("`biped fk --convention thesis`") && !e.contains('\n'), "{e}");
        let dir = std::env::temp_dir().join(format!("biped_thesis_convention_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("robot.yaml");
        let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/config/small_biped.yaml")).unwrap();
        std::fs::write(&file, text.replace("axis_convention: chained", "axis_convention: thesis")).unwrap();
        let p = NodeParams { config_file: file.to_str().unwrap().into(), ..Default::default() };
        let e = RobotSettings::from_description(&p).unwrap_err();
        assert!(e.contains("robot.yaml") && e.contains("biped fk --convention thesis"), "{e}");
        // chained, named or not, is served
        let p = NodeParams { axis_convention: "chained".into(), ..p };
        assert!(RobotSettings::from_description(&p).is_ok());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// The thesis robot as a tree: the root named base_frame, its 7 links published in
    /// the thesis's order, the feet's frames chosen by `pivot`.
    #[test]
    fn the_thesis_robot_is_a_tree() {
        let p = NodeParams { base_frame: "base_link".into(), pivot: "toe".into(), ..Default::default() };
        let s = RobotSettings::from_description(&p).unwrap();
        assert_eq!(s.link_names(), ["base_link", "right_thigh", "right_shank", "right_foot", "left_thigh", "left_shank", "left_foot"]);
        let names: Vec<&str> = s.robot.joint_names().collect();
        assert_eq!(names, biped_model::Model::thesis().joint_names());
        let feet = s.feet.as_ref().unwrap();
        assert_eq!([s.robot.links[feet.links[0]].name.as_str(), s.robot.links[feet.links[1]].name.as_str()], ["left_toe", "right_toe"]);
        assert!(s.robot.joints.iter().filter(|j| j.parent_link == "base_link").count() == 2);
        assert!(s.urdf.contains("<link name=\"base_link\">") && !s.urdf.contains("<link name=\"pelvis\">"));
        for (pivot, frame) in [("foot_centre", "sole"), ("ankle", "foot")] {
            let s = RobotSettings::from_description(&NodeParams { pivot: pivot.into(), ..Default::default() }).unwrap();
            assert_eq!(s.robot.links[s.feet.unwrap().links[1]].name, format!("right_{frame}"));
        }
    }
}
