//! The node's parameters and what they select.

use crate::params::{as_bool, as_string, load_robot, unknown_parameter, ParameterValue};
use biped_model::pendulum::{Pivot, Stance};
use biped_model::{Convention, Model};

/// The node's parameters, typed. Defaults are those of the issue.
#[derive(Clone, Debug, PartialEq)]
pub struct NodeParams {
    /// Robot description YAML; empty = the embedded thesis robot.
    pub config_file: String,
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
}

impl Default for NodeParams {
    fn default() -> Self {
        NodeParams {
            config_file: String::new(),
            axis_convention: String::new(),
            stance_side: "auto".into(),
            pivot: "foot_centre".into(),
            base_frame: "pelvis".into(),
            frame_prefix: String::new(),
            publish_tf: true,
            publish_robot_description: true,
            publish_markers: true,
            use_sim_time: false,
        }
    }
}

pub const PARAMETER_NAMES: [&str; 10] = [
    "config_file",
    "axis_convention",
    "stance_side",
    "pivot",
    "base_frame",
    "frame_prefix",
    "publish_tf",
    "publish_robot_description",
    "publish_markers",
    "use_sim_time",
];

impl NodeParams {
    /// Applies `values` in order (later wins). Unknown names are returned as warnings.
    pub fn from_values(values: &[(String, ParameterValue)]) -> Result<(NodeParams, Vec<String>), String> {
        let mut p = NodeParams::default();
        let mut warnings = Vec::new();
        for (name, v) in values {
            match name.as_str() {
                "config_file" => p.config_file = as_string(name, v)?,
                "axis_convention" => p.axis_convention = as_string(name, v)?,
                "stance_side" => p.stance_side = as_string(name, v)?,
                "pivot" => p.pivot = as_string(name, v)?,
                "base_frame" => p.base_frame = as_string(name, v)?,
                "frame_prefix" => p.frame_prefix = as_string(name, v)?,
                "publish_tf" => p.publish_tf = as_bool(name, v)?,
                "publish_robot_description" => p.publish_robot_description = as_bool(name, v)?,
                "publish_markers" => p.publish_markers = as_bool(name, v)?,
                "use_sim_time" => p.use_sim_time = as_bool(name, v)?,
                other => unknown_parameter(other, &PARAMETER_NAMES, &mut warnings),
            }
        }
        if p.base_frame.trim().is_empty() {
            return Err("parameter 'base_frame' must not be empty".into());
        }
        Ok((p, warnings))
    }

    /// (name, value) of every parameter, for declaring them on the node.
    pub fn declared(&self) -> Vec<(&'static str, ParameterValue)> {
        vec![
            ("config_file", ParameterValue::String(self.config_file.clone())),
            ("axis_convention", ParameterValue::String(self.axis_convention.clone())),
            ("stance_side", ParameterValue::String(self.stance_side.clone())),
            ("pivot", ParameterValue::String(self.pivot.clone())),
            ("base_frame", ParameterValue::String(self.base_frame.clone())),
            ("frame_prefix", ParameterValue::String(self.frame_prefix.clone())),
            ("publish_tf", ParameterValue::Boolean(self.publish_tf)),
            ("publish_robot_description", ParameterValue::Boolean(self.publish_robot_description)),
            ("publish_markers", ParameterValue::Boolean(self.publish_markers)),
            ("use_sim_time", ParameterValue::Boolean(self.use_sim_time)),
        ]
    }
}

/// What the parameters select.
#[derive(Clone, Debug)]
pub struct Settings {
    pub model: Model,
    /// "embedded thesis robot" or the file's path.
    pub model_source: String,
    pub stance: Stance,
    pub pivot: Pivot,
    pub base_frame: String,
    pub frame_prefix: String,
    pub publish_tf: bool,
    pub publish_robot_description: bool,
    pub publish_markers: bool,
}

impl Settings {
    pub fn from_params(p: &NodeParams) -> Result<Settings, String> {
        let (model, model_source) = load_robot(&p.config_file)?;
        let model = if p.axis_convention.trim().is_empty() {
            model
        } else {
            let c = Convention::parse(p.axis_convention.trim()).map_err(|e| format!("parameter {e}"))?;
            model.with_convention(c)
        };
        let stance = Stance::parse(&p.stance_side).map_err(|e| format!("parameter {e}"))?;
        let pivot = Pivot::parse(&p.pivot).map_err(|e| format!("parameter {e}"))?;
        Ok(Settings {
            model,
            model_source,
            stance,
            pivot,
            base_frame: p.base_frame.clone(),
            frame_prefix: p.frame_prefix.clone(),
            publish_tf: p.publish_tf,
            publish_robot_description: p.publish_robot_description,
            publish_markers: p.publish_markers,
        })
    }
}


#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::params_from_file;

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
        assert_eq!(p.declared().len(), PARAMETER_NAMES.len());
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
    fn settings_errors_are_clear() {
        let bad = |p: NodeParams| Settings::from_params(&p).unwrap_err();
        assert!(bad(NodeParams { axis_convention: "weird".into(), ..Default::default() }).contains("axis_convention"));
        assert!(bad(NodeParams { stance_side: "middle".into(), ..Default::default() }).contains("stance_side"));
        assert!(bad(NodeParams { pivot: "heel".into(), ..Default::default() }).contains("pivot"));
        let e = bad(NodeParams { config_file: "/nonexistent/robot.yaml".into(), ..Default::default() });
        assert!(e.contains("config_file") && e.contains("/nonexistent/robot.yaml"), "{e}");
        let s = Settings::from_params(&NodeParams { axis_convention: "thesis".into(), ..Default::default() }).unwrap();
        assert_eq!(s.model.convention, Convention::Thesis);
    }
}
