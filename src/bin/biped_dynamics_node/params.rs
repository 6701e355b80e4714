//! Node parameters: values from `-p name:=value` (YAML scalars/arrays, as rcl reads
//! them) and from ROS parameter files (`<node pattern>: ros__parameters: {...}`), merged
//! in command-line order into the node's typed settings.

use serde_yaml::Value;

/// A ROS parameter value (rcl_interfaces/ParameterValue without byte arrays).
#[derive(Clone, Debug, PartialEq)]
pub enum ParamValue {
    /// An empty value (`-p name:=`, or `name: ~` in a file).
    Null,
    Bool(bool),
    Int(i64),
    Double(f64),
    Str(String),
    BoolArray(Vec<bool>),
    IntArray(Vec<i64>),
    DoubleArray(Vec<f64>),
    StrArray(Vec<String>),
}

impl ParamValue {
    pub fn type_name(&self) -> &'static str {
        match self {
            ParamValue::Null => "an empty value",
            ParamValue::Bool(_) => "a bool",
            ParamValue::Int(_) => "an integer",
            ParamValue::Double(_) => "a double",
            ParamValue::Str(_) => "a string",
            ParamValue::BoolArray(_) => "a bool array",
            ParamValue::IntArray(_) => "an integer array",
            ParamValue::DoubleArray(_) => "a double array",
            ParamValue::StrArray(_) => "a string array",
        }
    }

    pub fn to_ros(&self) -> ros2_client::ParameterValue {
        use ros2_client::ParameterValue as P;
        match self {
            ParamValue::Null => P::NotSet,
            ParamValue::Bool(b) => P::Boolean(*b),
            ParamValue::Int(i) => P::Integer(*i),
            ParamValue::Double(d) => P::Double(*d),
            ParamValue::Str(s) => P::String(s.clone()),
            ParamValue::BoolArray(v) => P::BooleanArray(v.clone()),
            ParamValue::IntArray(v) => P::IntegerArray(v.clone()),
            ParamValue::DoubleArray(v) => P::DoubleArray(v.clone()),
            ParamValue::StrArray(v) => P::StringArray(v.clone()),
        }
    }
}

fn scalar(v: &Value) -> Option<ParamValue> {
    match v {
        Value::Null => Some(ParamValue::Null),
        Value::Bool(b) => Some(ParamValue::Bool(*b)),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                Some(ParamValue::Int(i))
            } else {
                n.as_f64().map(ParamValue::Double)
            }
        }
        Value::String(s) => Some(ParamValue::Str(s.clone())),
        Value::Tagged(t) => scalar(&t.value),
        _ => None,
    }
}

/// A YAML value as a parameter: scalars and homogeneous arrays (integers widen to doubles
/// in a double array, as rcl does not; we are lenient there).
pub fn from_yaml(v: &Value, name: &str) -> Result<ParamValue, String> {
    if let Some(s) = scalar(v) {
        return Ok(s);
    }
    let Value::Sequence(items) = v else {
        return Err(format!("parameter '{name}': a value must be a scalar or an array, not a mapping"));
    };
    let items: Vec<ParamValue> = items
        .iter()
        .map(|i| scalar(i).filter(|s| *s != ParamValue::Null))
        .collect::<Option<_>>()
        .ok_or_else(|| format!("parameter '{name}': array items must be non-empty scalars"))?;
    let all = |f: fn(&ParamValue) -> bool| items.iter().all(f);
    Ok(if items.is_empty() {
        ParamValue::StrArray(Vec::new())
    } else if all(|i| matches!(i, ParamValue::Bool(_))) {
        ParamValue::BoolArray(items.iter().map(|i| matches!(i, ParamValue::Bool(true))).collect())
    } else if all(|i| matches!(i, ParamValue::Int(_))) {
        ParamValue::IntArray(items.iter().map(|i| if let ParamValue::Int(v) = i { *v } else { 0 }).collect())
    } else if all(|i| matches!(i, ParamValue::Int(_) | ParamValue::Double(_))) {
        ParamValue::DoubleArray(
            items
                .iter()
                .map(|i| match i {
                    ParamValue::Int(v) => *v as f64,
                    ParamValue::Double(v) => *v,
                    _ => 0.0,
                })
                .collect(),
        )
    } else if all(|i| matches!(i, ParamValue::Str(_))) {
        ParamValue::StrArray(
            items.iter().map(|i| if let ParamValue::Str(s) = i { s.clone() } else { String::new() }).collect(),
        )
    } else {
        return Err(format!("parameter '{name}': array items must all have the same type"));
    })
}

/// The value of `-p name:=text`.
pub fn parse_override(name: &str, text: &str) -> Result<ParamValue, String> {
    if text.trim().is_empty() {
        return Ok(ParamValue::Null);
    }
    let v: Value = serde_yaml::from_str(text).map_err(|e| format!("-p {name}:={text}: not a YAML value: {e}"))?;
    from_yaml(&v, name)
}

/// rcl's node-name patterns in parameter files: tokens separated by '/', `*` matches one
/// token and `**` any number (zero included).
pub fn node_pattern_matches(pattern: &str, fqn: &str) -> bool {
    fn tokens(s: &str) -> Vec<&str> {
        s.split('/').filter(|t| !t.is_empty()).collect()
    }
    fn m(p: &[&str], n: &[&str]) -> bool {
        match p.split_first() {
            None => n.is_empty(),
            Some((&"**", rest)) => (0..=n.len()).any(|k| m(rest, &n[k..])),
            Some((&"*", rest)) => !n.is_empty() && m(rest, &n[1..]),
            Some((t, rest)) => n.first() == Some(t) && m(rest, &n[1..]),
        }
    }
    m(&tokens(pattern), &tokens(fqn))
}

/// The parameters a parameter file sets for the node `node_fqn`, in file order.
pub fn params_from_file(text: &str, path: &str, node_fqn: &str) -> Result<Vec<(String, ParamValue)>, String> {
    let doc: Value = serde_yaml::from_str(text).map_err(|e| format!("parameter file '{path}': not valid YAML: {e}"))?;
    let Value::Mapping(map) = doc else {
        return Err(format!("parameter file '{path}': expected a mapping of node names to 'ros__parameters'"));
    };
    let mut out = Vec::new();
    let mut found_any = false;
    walk(&map, &mut Vec::new(), path, node_fqn, &mut out, &mut found_any)?;
    if !found_any {
        return Err(format!(
            "parameter file '{path}': no 'ros__parameters' section (expected e.g. '/**: {{ros__parameters: {{...}}}}')"
        ));
    }
    Ok(out)
}

fn key_str<'a>(k: &'a Value, path: &str) -> Result<&'a str, String> {
    k.as_str().ok_or_else(|| format!("parameter file '{path}': key {k:?} is not a string"))
}

fn walk(
    map: &serde_yaml::Mapping,
    nodes: &mut Vec<String>,
    path: &str,
    fqn: &str,
    out: &mut Vec<(String, ParamValue)>,
    found_any: &mut bool,
) -> Result<(), String> {
    for (k, v) in map {
        let k = key_str(k, path)?;
        if k == "ros__parameters" {
            *found_any = true;
            let pattern = format!("/{}", nodes.join("/"));
            let Value::Mapping(params) = v else {
                return Err(format!("parameter file '{path}': '{pattern}: ros__parameters' must be a mapping"));
            };
            if nodes.is_empty() {
                return Err(format!(
                    "parameter file '{path}': 'ros__parameters' must be under a node name (e.g. '/**')"
                ));
            }
            if node_pattern_matches(&pattern, fqn) {
                flatten(params, "", path, out)?;
            }
        } else {
            let Value::Mapping(inner) = v else {
                return Err(format!(
                    "parameter file '{path}': '{k}' must map to 'ros__parameters' (or to a nested node name)"
                ));
            };
            nodes.push(k.trim_matches('/').to_string());
            walk(inner, nodes, path, fqn, out, found_any)?;
            nodes.pop();
        }
    }
    Ok(())
}

fn flatten(
    map: &serde_yaml::Mapping,
    prefix: &str,
    path: &str,
    out: &mut Vec<(String, ParamValue)>,
) -> Result<(), String> {
    for (k, v) in map {
        let name = format!("{prefix}{}", key_str(k, path)?);
        match v {
            Value::Mapping(inner) => flatten(inner, &format!("{name}."), path, out)?,
            _ => out.push((name.clone(), from_yaml(v, &name).map_err(|e| format!("parameter file '{path}': {e}"))?)),
        }
    }
    Ok(())
}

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

pub fn as_string(name: &str, v: &ParamValue) -> Result<String, String> {
    match v {
        ParamValue::Str(s) => Ok(s.clone()),
        ParamValue::Null => Ok(String::new()),
        other => Err(format!("parameter '{name}' must be a string, got {} ({other:?})", other.type_name())),
    }
}

pub fn as_bool(name: &str, v: &ParamValue) -> Result<bool, String> {
    match v {
        ParamValue::Bool(b) => Ok(*b),
        other => {
            Err(format!("parameter '{name}' must be a bool (true or false), got {} ({other:?})", other.type_name()))
        }
    }
}

/// The robot of the `config_file` parameter (empty: the embedded thesis robot), with a
/// description of where it came from; errors are one line that says what to do.
pub fn load_robot(config_file: &str) -> Result<(biped_model::Model, String), String> {
    if config_file.trim().is_empty() {
        return Ok((biped_model::Model::thesis(), "the embedded thesis robot".to_string()));
    }
    let path = std::path::Path::new(config_file);
    if !path.is_file() {
        let why = match std::fs::metadata(path) {
            Ok(_) => "it is not a file".to_string(),
            Err(e) => e.to_string(),
        };
        return Err(format!(
            "parameter 'config_file': cannot read robot description '{config_file}' ({why}): set config_file to a \
             robot description YAML (e.g. config/small_biped.yaml), or leave it empty for the embedded thesis robot"
        ));
    }
    let model = biped_model::Model::from_file(path).map_err(|e| format!("parameter 'config_file': {e}"))?;
    Ok((model, format!("'{config_file}'")))
}

/// A double parameter; an integer is accepted too (`-p rate:=100`).
pub fn as_double(name: &str, v: &ParamValue) -> Result<f64, String> {
    match v {
        ParamValue::Double(d) => Ok(*d),
        ParamValue::Int(i) => Ok(*i as f64),
        other => Err(format!("parameter '{name}' must be a number, got {} ({other:?})", other.type_name())),
    }
}

impl NodeParams {
    /// Applies `values` in order (later wins). Unknown names are returned as warnings.
    pub fn from_values(values: &[(String, ParamValue)]) -> Result<(NodeParams, Vec<String>), String> {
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
                other => {
                    let w = format!("ignoring unknown parameter '{other}' (known: {})", PARAMETER_NAMES.join(", "));
                    if !warnings.contains(&w) {
                        warnings.push(w);
                    }
                }
            }
        }
        if p.base_frame.trim().is_empty() {
            return Err("parameter 'base_frame' must not be empty".into());
        }
        Ok((p, warnings))
    }

    /// (name, value) of every parameter, for declaring them on the node.
    pub fn declared(&self) -> Vec<(&'static str, ParamValue)> {
        vec![
            ("config_file", ParamValue::Str(self.config_file.clone())),
            ("axis_convention", ParamValue::Str(self.axis_convention.clone())),
            ("stance_side", ParamValue::Str(self.stance_side.clone())),
            ("pivot", ParamValue::Str(self.pivot.clone())),
            ("base_frame", ParamValue::Str(self.base_frame.clone())),
            ("frame_prefix", ParamValue::Str(self.frame_prefix.clone())),
            ("publish_tf", ParamValue::Bool(self.publish_tf)),
            ("publish_robot_description", ParamValue::Bool(self.publish_robot_description)),
            ("publish_markers", ParamValue::Bool(self.publish_markers)),
            ("use_sim_time", ParamValue::Bool(self.use_sim_time)),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn override_values_are_yaml() {
        assert_eq!(parse_override("a", "true").unwrap(), ParamValue::Bool(true));
        assert_eq!(parse_override("a", "3").unwrap(), ParamValue::Int(3));
        assert_eq!(parse_override("a", "-2.5").unwrap(), ParamValue::Double(-2.5));
        assert_eq!(parse_override("a", "robot1/").unwrap(), ParamValue::Str("robot1/".into()));
        assert_eq!(parse_override("a", "'3'").unwrap(), ParamValue::Str("3".into()));
        assert_eq!(parse_override("a", "").unwrap(), ParamValue::Null);
        assert_eq!(parse_override("a", "[1, 2]").unwrap(), ParamValue::IntArray(vec![1, 2]));
        assert_eq!(parse_override("a", "[1, 2.5]").unwrap(), ParamValue::DoubleArray(vec![1.0, 2.5]));
        assert_eq!(parse_override("a", "[a, b]").unwrap(), ParamValue::StrArray(vec!["a".into(), "b".into()]));
        assert!(parse_override("a", "[1, x]").unwrap_err().contains("same type"));
        assert!(parse_override("a", "{x: 1}").unwrap_err().contains("mapping"));
        assert!(parse_override("a", "[unclosed").is_err());
    }

    #[test]
    fn node_patterns() {
        assert!(node_pattern_matches("/**", "/biped_dynamics_node"));
        assert!(node_pattern_matches("/**", "/a/b/n"));
        assert!(node_pattern_matches("/biped_dynamics_node", "/biped_dynamics_node"));
        assert!(!node_pattern_matches("/biped_dynamics_node", "/robot1/biped_dynamics_node"));
        assert!(node_pattern_matches("/robot1/biped_dynamics_node", "/robot1/biped_dynamics_node"));
        assert!(node_pattern_matches("/*/biped_dynamics_node", "/robot1/biped_dynamics_node"));
        assert!(!node_pattern_matches("/*/biped_dynamics_node", "/biped_dynamics_node"));
        assert!(node_pattern_matches("/**/biped_dynamics_node", "/biped_dynamics_node"));
        assert!(node_pattern_matches("/**/biped_dynamics_node", "/a/b/biped_dynamics_node"));
        assert!(!node_pattern_matches("/**/other", "/a/biped_dynamics_node"));
    }

    const FILE: &str = r#"
/**:
  ros__parameters:
    frame_prefix: "all/"
    pivot: toe
biped_dynamics_node:
  ros__parameters:
    frame_prefix: "root/"
    publish_tf: false
    nested:
      deeper: [1, 2]
robot1:
  dyn:
    ros__parameters:
      stance_side: left
/other_node:
  ros__parameters:
    pivot: ankle
"#;

    #[test]
    fn params_file_sections_by_node() {
        let root = params_from_file(FILE, "f.yaml", "/biped_dynamics_node").unwrap();
        assert_eq!(
            root,
            vec![
                ("frame_prefix".to_string(), ParamValue::Str("all/".into())),
                ("pivot".to_string(), ParamValue::Str("toe".into())),
                ("frame_prefix".to_string(), ParamValue::Str("root/".into())),
                ("publish_tf".to_string(), ParamValue::Bool(false)),
                ("nested.deeper".to_string(), ParamValue::IntArray(vec![1, 2])),
            ]
        );
        let (p, warnings) = NodeParams::from_values(&root).unwrap();
        assert_eq!(p.frame_prefix, "root/");
        assert_eq!(p.pivot, "toe");
        assert!(!p.publish_tf);
        assert_eq!(warnings.len(), 1);
        assert!(warnings[0].contains("nested.deeper"));

        let ns = params_from_file(FILE, "f.yaml", "/robot1/dyn").unwrap();
        let (p, _) = NodeParams::from_values(&ns).unwrap();
        assert_eq!(p.frame_prefix, "all/");
        assert_eq!(p.stance_side, "left");
        assert!(p.publish_tf);
    }

    #[test]
    fn bad_params_files() {
        assert!(params_from_file("[1, 2]", "f", "/n").unwrap_err().contains("mapping"));
        assert!(params_from_file("a: [", "f", "/n").unwrap_err().contains("not valid YAML"));
        assert!(params_from_file("n: {x: 1}", "f", "/n").unwrap_err().contains("ros__parameters"));
        assert!(params_from_file("n: 3", "f", "/n").unwrap_err().contains("must map to"));
        assert!(params_from_file("/**: {ros__parameters: 3}", "f", "/n").unwrap_err().contains("must be a mapping"));
    }

    #[test]
    fn typed_parameters() {
        let (p, w) = NodeParams::from_values(&[]).unwrap();
        assert_eq!(p, NodeParams::default());
        assert!(w.is_empty());
        let bad = NodeParams::from_values(&[("publish_tf".into(), ParamValue::Str("yes".into()))]).unwrap_err();
        assert!(bad.contains("publish_tf") && bad.contains("bool"), "{bad}");
        let bad = NodeParams::from_values(&[("pivot".into(), ParamValue::Int(3))]).unwrap_err();
        assert!(bad.contains("must be a string"), "{bad}");
        let (p, _) = NodeParams::from_values(&[("config_file".into(), ParamValue::Null)]).unwrap();
        assert_eq!(p.config_file, "");
        assert!(NodeParams::from_values(&[("base_frame".into(), ParamValue::Str("".into()))]).is_err());
        assert_eq!(p.declared().len(), PARAMETER_NAMES.len());
    }
}
