//! Node parameters: values from `-p name:=value` (YAML scalars/arrays, as rcl reads
//! them) and from ROS parameter files (`<node pattern>: ros__parameters: {...}`), merged
//! in command-line order. Each program turns them into its own typed settings.

pub use ros2_client::ParameterValue;
use serde_yaml::Value;

/// What a parameter holds, for error messages.
pub fn type_name(v: &ParameterValue) -> &'static str {
    match v {
        ParameterValue::NotSet => "an empty value",
        ParameterValue::Boolean(_) => "a bool",
        ParameterValue::Integer(_) => "an integer",
        ParameterValue::Double(_) => "a double",
        ParameterValue::String(_) => "a string",
        ParameterValue::ByteArray(_) => "a byte array",
        ParameterValue::BooleanArray(_) => "a bool array",
        ParameterValue::IntegerArray(_) => "an integer array",
        ParameterValue::DoubleArray(_) => "a double array",
        ParameterValue::StringArray(_) => "a string array",
    }
}

fn scalar(v: &Value) -> Option<ParameterValue> {
    match v {
        Value::Null => Some(ParameterValue::NotSet),
        Value::Bool(b) => Some(ParameterValue::Boolean(*b)),
        Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                Some(ParameterValue::Integer(i))
            } else {
                n.as_f64().map(ParameterValue::Double)
            }
        }
        Value::String(s) => Some(ParameterValue::String(s.clone())),
        Value::Tagged(t) => scalar(&t.value),
        _ => None,
    }
}

/// A YAML value as a parameter: scalars and homogeneous arrays (integers widen to doubles
/// in a double array, as rcl does not; we are lenient there).
pub fn from_yaml(v: &Value, name: &str) -> Result<ParameterValue, String> {
    if let Some(s) = scalar(v) {
        return Ok(s);
    }
    let Value::Sequence(items) = v else {
        return Err(format!("parameter '{name}': a value must be a scalar or an array, not a mapping"));
    };
    let items: Vec<ParameterValue> = items
        .iter()
        .map(|i| scalar(i).filter(|s| *s != ParameterValue::NotSet))
        .collect::<Option<_>>()
        .ok_or_else(|| format!("parameter '{name}': array items must be non-empty scalars"))?;
    let all = |f: fn(&ParameterValue) -> bool| items.iter().all(f);
    Ok(if items.is_empty() {
        ParameterValue::StringArray(Vec::new())
    } else if all(|i| matches!(i, ParameterValue::Boolean(_))) {
        ParameterValue::BooleanArray(items.iter().map(|i| matches!(i, ParameterValue::Boolean(true))).collect())
    } else if all(|i| matches!(i, ParameterValue::Integer(_))) {
        ParameterValue::IntegerArray(items.iter().map(|i| if let ParameterValue::Integer(v) = i { *v } else { 0 }).collect())
    } else if all(|i| matches!(i, ParameterValue::Integer(_) | ParameterValue::Double(_))) {
        ParameterValue::DoubleArray(
            items
                .iter()
                .map(|i| match i {
                    ParameterValue::Integer(v) => *v as f64,
                    ParameterValue::Double(v) => *v,
                    _ => 0.0,
                })
                .collect(),
        )
    } else if all(|i| matches!(i, ParameterValue::String(_))) {
        ParameterValue::StringArray(
            items.iter().map(|i| if let ParameterValue::String(s) = i { s.clone() } else { String::new() }).collect(),
        )
    } else {
        return Err(format!("parameter '{name}': array items must all have the same type"));
    })
}

/// The value of `-p name:=text`.
pub fn parse_override(name: &str, text: &str) -> Result<ParameterValue, String> {
    // The URDF itself (`-p robot_description:="$(cat robot.urdf)"`): XML is seldom valid
    // YAML (": " in a comment makes a mapping), and it is published as given.
    if name == "robot_description" {
        return Ok(ParameterValue::String(text.to_string()));
    }
    if text.trim().is_empty() {
        return Ok(ParameterValue::NotSet);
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

/// The largest parameter file read: twice the robot description's maximum, so that a
/// `robot_description` URDF at its own maximum still fits as an indented block scalar.
pub const MAX_PARAMS_FILE_BYTES: u64 = 2 * biped_model::description::MAX_DESCRIPTION_BYTES;

/// More flow collections than this in a parameter file are refused before parsing (each
/// array parameter written `[a, b]` is one; a real file has tens): with the depth check,
/// this bounds libyaml's time whatever the depth scan misses.
pub const MAX_PARAMS_FLOW_OPENINGS: usize = 65_536;

/// A parameter file's text, or one line saying why not: a regular file only (a FIFO
/// would block for ever, /dev/zero never ends), at most [`MAX_PARAMS_FILE_BYTES`], UTF-8,
/// nested at most [`biped_model::description::MAX_NESTING`] deep.
pub fn read_params_file(path: &str) -> Result<String, String> {
    use std::io::Read;
    let cannot = |why: &dyn std::fmt::Display| format!("cannot read parameter file '{path}': {why}");
    let meta = std::fs::metadata(path).map_err(|e| cannot(&e))?;
    if !meta.is_file() {
        return Err(cannot(&"not a regular file"));
    }
    let too_big = || cannot(&format!("more than the maximum of {MAX_PARAMS_FILE_BYTES} bytes"));
    if meta.len() > MAX_PARAMS_FILE_BYTES {
        return Err(too_big());
    }
    let mut text = String::new();
    let file = std::fs::File::open(path).map_err(|e| cannot(&e))?;
    // The size was checked, but a file can grow between the check and the read.
    file.take(MAX_PARAMS_FILE_BYTES + 1).read_to_string(&mut text).map_err(|e| cannot(&e))?;
    if text.len() as u64 > MAX_PARAMS_FILE_BYTES {
        return Err(too_big());
    }
    if let Some(problem) = biped_model::description::yaml_nesting_problem(&text, MAX_PARAMS_FLOW_OPENINGS) {
        return Err(format!("parameter file '{path}': {problem}"));
    }
    Ok(text)
}

/// The parameters a parameter file sets for the node `node_fqn`, in file order.
pub fn params_from_file(text: &str, path: &str, node_fqn: &str) -> Result<Vec<(String, ParameterValue)>, String> {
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
    out: &mut Vec<(String, ParameterValue)>,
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
    out: &mut Vec<(String, ParameterValue)>,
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

pub fn as_string(name: &str, v: &ParameterValue) -> Result<String, String> {
    match v {
        ParameterValue::String(s) => Ok(s.clone()),
        ParameterValue::NotSet => Ok(String::new()),
        other => Err(format!("parameter '{name}' must be a string, got {} ({other:?})", type_name(other))),
    }
}

pub fn as_bool(name: &str, v: &ParameterValue) -> Result<bool, String> {
    match v {
        ParameterValue::Boolean(b) => Ok(*b),
        other => {
            Err(format!("parameter '{name}' must be a bool (true or false), got {} ({other:?})", type_name(other)))
        }
    }
}

/// The parameters a program does not know, each once, in order: reported as one
/// warning however many there are (a file of 100 000 made one line each, and searching
/// the lines for duplicates made startup quadratic).
#[derive(Default)]
pub struct UnknownParameters {
    names: Vec<String>,
    seen: std::collections::HashSet<String>,
}

impl UnknownParameters {
    /// Names shown in the warning; the rest are counted.
    const SHOWN: usize = 10;
    /// Characters shown of one name (a name can be megabytes).
    const NAME_CHARS: usize = 64;

    pub fn add(&mut self, name: &str) {
        if self.seen.insert(name.to_string()) {
            self.names.push(name.to_string());
        }
    }

    /// The one warning line, if any name was unknown.
    pub fn warning(&self, known: &[&str]) -> Option<String> {
        let shown = |n: &String| {
            if n.chars().count() <= Self::NAME_CHARS {
                format!("'{n}'")
            } else {
                format!("'{}…'", n.chars().take(Self::NAME_CHARS).collect::<String>())
            }
        };
        let known = known.join(", ");
        match self.names.as_slice() {
            [] => None,
            [one] => Some(format!("ignoring unknown parameter {} (known: {known})", shown(one))),
            names => {
                let list: Vec<String> = names.iter().take(Self::SHOWN).map(shown).collect();
                let more = names.len().saturating_sub(Self::SHOWN);
                let more = if more > 0 { format!(" and {more} more") } else { String::new() };
                Some(format!(
                    "ignoring {} unknown parameters: {}{more} (known: {known})",
                    names.len(),
                    list.join(", ")
                ))
            }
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
pub fn as_double(name: &str, v: &ParameterValue) -> Result<f64, String> {
    match v {
        ParameterValue::Double(d) => Ok(*d),
        ParameterValue::Integer(i) => Ok(*i as f64),
        other => Err(format!("parameter '{name}' must be a number, got {} ({other:?})", type_name(other))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn override_values_are_yaml() {
        assert_eq!(parse_override("a", "true").unwrap(), ParameterValue::Boolean(true));
        assert_eq!(parse_override("a", "3").unwrap(), ParameterValue::Integer(3));
        assert_eq!(parse_override("a", "-2.5").unwrap(), ParameterValue::Double(-2.5));
        assert_eq!(parse_override("a", "robot1/").unwrap(), ParameterValue::String("robot1/".into()));
        assert_eq!(parse_override("a", "'3'").unwrap(), ParameterValue::String("3".into()));
        assert_eq!(parse_override("a", "").unwrap(), ParameterValue::NotSet);
        assert_eq!(parse_override("a", "[1, 2]").unwrap(), ParameterValue::IntegerArray(vec![1, 2]));
        assert_eq!(parse_override("a", "[1, 2.5]").unwrap(), ParameterValue::DoubleArray(vec![1.0, 2.5]));
        assert_eq!(parse_override("a", "[a, b]").unwrap(), ParameterValue::StringArray(vec!["a".into(), "b".into()]));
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
                ("frame_prefix".to_string(), ParameterValue::String("all/".into())),
                ("pivot".to_string(), ParameterValue::String("toe".into())),
                ("frame_prefix".to_string(), ParameterValue::String("root/".into())),
                ("publish_tf".to_string(), ParameterValue::Boolean(false)),
                ("nested.deeper".to_string(), ParameterValue::IntegerArray(vec![1, 2])),
            ]
        );
        let ns = params_from_file(FILE, "f.yaml", "/robot1/dyn").unwrap();
        assert_eq!(
            ns,
            vec![
                ("frame_prefix".to_string(), ParameterValue::String("all/".into())),
                ("pivot".to_string(), ParameterValue::String("toe".into())),
                ("stance_side".to_string(), ParameterValue::String("left".into())),
            ]
        );
    }

    #[test]
    fn unknown_parameters_make_one_warning() {
        let mut u = UnknownParameters::default();
        assert_eq!(u.warning(&["a"]), None);
        u.add("x");
        u.add("x");
        assert_eq!(u.warning(&["a", "b"]).unwrap(), "ignoring unknown parameter 'x' (known: a, b)");
        for i in 0..12 {
            u.add(&format!("p{i}"));
        }
        u.add(&"n".repeat(1000));
        assert_eq!(
            u.warning(&["a"]).unwrap(),
            format!(
                "ignoring 14 unknown parameters: 'x', 'p0', 'p1', 'p2', 'p3', 'p4', 'p5', 'p6', 'p7', 'p8' and 4 more (known: a)"
            )
        );
    }

    #[test]
    fn bad_params_files() {
        assert!(params_from_file("[1, 2]", "f", "/n").unwrap_err().contains("mapping"));
        assert!(params_from_file("a: [", "f", "/n").unwrap_err().contains("not valid YAML"));
        assert!(params_from_file("n: {x: 1}", "f", "/n").unwrap_err().contains("ros__parameters"));
        assert!(params_from_file("n: 3", "f", "/n").unwrap_err().contains("must map to"));
        assert!(params_from_file("/**: {ros__parameters: 3}", "f", "/n").unwrap_err().contains("must be a mapping"));
    }
}
