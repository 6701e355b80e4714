//! Topic and service name resolution as rcl does it: expansion of relative (`com`),
//! private (`~/pendulum_forces`) and absolute (`/tf`) names against the node's namespace
//! and name, then the first matching remapping rule.

use crate::args::Remap;
use ros2_client::names::NameError;
use ros2_client::NodeName;

#[derive(Clone, Debug)]
pub struct Resolver {
    namespace: String,
    node: String,
    remaps: Vec<Remap>,
}

impl Resolver {
    /// `namespace` absolute ("/" or "/a/b"), `node` the final node name.
    pub fn new(namespace: &str, node: &str, remaps: Vec<Remap>) -> Resolver {
        Resolver { namespace: namespace.to_string(), node: node.to_string(), remaps }
    }

    pub fn node_fqn(&self) -> String {
        if self.namespace == "/" {
            format!("/{}", self.node)
        } else {
            format!("{}/{}", self.namespace, self.node)
        }
    }

    /// The fully qualified form of `name` (no remapping).
    pub fn expand(&self, name: &str) -> Result<String, String> {
        if name.is_empty() {
            return Err("a topic or service name must not be empty".into());
        }
        let subst =
            name.replace("{node}", &self.node).replace("{ns}", &self.namespace).replace("{namespace}", &self.namespace);
        let expanded = if subst == "~" {
            self.node_fqn()
        } else if let Some(rest) = subst.strip_prefix("~/") {
            format!("{}/{rest}", self.node_fqn())
        } else if subst.starts_with('/') {
            subst
        } else if self.namespace == "/" {
            format!("/{subst}")
        } else {
            format!("{}/{subst}", self.namespace)
        };
        validate(&expanded).map_err(|why| format!("invalid name '{name}' (expands to '{expanded}'): {why}"))?;
        Ok(expanded)
    }

    /// The name the node really uses for `name`: expanded, then remapped by the first
    /// rule whose expanded `from` equals it.
    pub fn resolve(&self, name: &str) -> Result<String, String> {
        let expanded = self.expand(name)?;
        for rule in &self.remaps {
            let from =
                self.expand(&rule.from).map_err(|e| format!("remapping rule '{}:={}': {e}", rule.from, rule.to))?;
            if from == expanded {
                return self.expand(&rule.to).map_err(|e| format!("remapping rule '{}:={}': {e}", rule.from, rule.to));
            }
        }
        Ok(expanded)
    }
}

/// rmw's limit on a fully qualified topic or service name: 255 characters less 8 that
/// DDS prefixes ("rt/", "rq/", "rr/") and suffixes ("Request", "Reply") take.
pub const MAX_NAME_LENGTH: usize = 255 - 8;
/// rmw's limit on a namespace: a topic name less the shortest topic under it ("/x").
pub const MAX_NAMESPACE_LENGTH: usize = MAX_NAME_LENGTH - 2;
/// rmw's limit on a node's base name.
pub const MAX_NODE_NAME_LENGTH: usize = 255;
/// The longest service a node offers whatever it is: ros2-client's parameter service
/// `~/set_parameters_atomically`; its name bounds the node's fully qualified name.
pub const LONGEST_PARAMETER_SERVICE: &str = "~/set_parameters_atomically";

/// rcl's rules for a fully qualified topic name.
fn validate(name: &str) -> Result<(), String> {
    if name.len() > MAX_NAME_LENGTH {
        return Err(format!(
            "{} characters, more than rcl's {MAX_NAME_LENGTH} for a topic or service name (255 less 8 for the DDS \
             prefix and suffix)",
            name.len()
        ));
    }
    validate_tokens(name).map_err(str::to_string)
}

fn validate_tokens(name: &str) -> Result<(), &'static str> {
    if !name.starts_with('/') {
        return Err("not absolute");
    }
    if name.len() > 1 && name.ends_with('/') {
        return Err("must not end with '/'");
    }
    for token in name[1..].split('/') {
        if token.is_empty() {
            return Err("empty name token");
        }
        if !token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err("only letters, digits, '_' and '/' are allowed");
        }
        if token.starts_with(|c: char| c.is_ascii_digit()) {
            return Err("a name token must not start with a digit");
        }
        if token.contains("__") {
            return Err("repeated underscores are not allowed");
        }
    }
    Ok(())
}

/// The node's name, checked by ros2-client's own rules (which rcl shares for base names)
/// and the namespace by rcl's token rules, which ros2-client's check is looser about.
pub fn node_name(namespace: &str, name: &str) -> Result<NodeName, String> {
    if namespace != "/" {
        if namespace.len() > MAX_NAMESPACE_LENGTH {
            return Err(format!(
                "invalid namespace: {} characters, more than rcl's {MAX_NAMESPACE_LENGTH} (a topic name's {MAX_NAME_LENGTH} \
                 less the shortest topic under it)",
                namespace.len()
            ));
        }
        validate_tokens(namespace).map_err(|why| format!("invalid namespace '{namespace}': {why}"))?;
    }
    if name.len() > MAX_NODE_NAME_LENGTH {
        return Err(format!("invalid node name: {} characters, more than rcl's {MAX_NODE_NAME_LENGTH}", name.len()));
    }
    let node = NodeName::new(namespace, name).map_err(|e| match e {
        NameError::BadSlash(..) => format!("invalid namespace '{namespace}': {e}"),
        _ => format!("invalid node name '{name}': use letters, digits and '_', not starting with a digit ({e})"),
    })?;
    // Every node offers the parameter services under its own name: rclpy cannot make a
    // client for a name over the limit, so a node whose services would be is refused.
    let longest = Resolver::new(namespace, name, Vec::new()).expand(LONGEST_PARAMETER_SERVICE);
    longest.map_err(|e| format!("the node's namespace and name are too long together: {e}"))?;
    Ok(node)
}

/// One topic or service of a program, for [`check_types`]: the name in the code, the
/// resolved name and the ROS type.
pub struct Endpoint<'a> {
    pub name: &'a str,
    pub resolved: &'a str,
    pub type_name: &'a str,
    pub service: bool,
}

impl<'a> Endpoint<'a> {
    pub fn topic(name: &'a str, resolved: &'a str, type_name: &'a str) -> Endpoint<'a> {
        Endpoint { name, resolved, type_name, service: false }
    }

    pub fn service(name: &'a str, resolved: &'a str, type_name: &'a str) -> Endpoint<'a> {
        Endpoint { name, resolved, type_name, service: true }
    }
}

/// Remapping must not bring endpoints of different types onto one name (`-r
/// com:=joint_states` would make the node read its own PointStamped as JointState): a
/// DDS topic has one type, and endpoints of another do not match, so one of them would
/// silently hear nothing.
pub fn check_types(endpoints: &[Endpoint]) -> Result<(), String> {
    for (i, a) in endpoints.iter().enumerate() {
        for b in &endpoints[..i] {
            if a.resolved == b.resolved && a.service == b.service && a.type_name != b.type_name {
                let kind = if a.service { "service" } else { "topic" };
                return Err(format!(
                    "'{}' ({}) and '{}' ({}) are both the {kind} '{}' after remapping: a {kind} has one type (DDS \
                     endpoints of different types do not match); remap one of them elsewhere",
                    b.name, b.type_name, a.name, a.type_name, a.resolved
                ));
            }
        }
    }
    Ok(())
}

/// Why tf2 cannot use `frame` as a frame id, if it cannot: empty (tf2: "no frame id"), a
/// leading '/' (tf2 refuses it as an invalid argument; ROS 2 frame ids are relative), or a
/// control character (a newline in a frame id splits every line that names it).
pub fn frame_id_problem(frame: &str) -> Option<&'static str> {
    if frame.is_empty() {
        Some("is empty")
    } else if frame.starts_with('/') {
        Some("starts with '/' (tf2 refuses frame ids with a leading slash)")
    } else if frame.chars().any(char::is_control) {
        Some("holds a control character")
    } else {
        None
    }
}

/// Every TF frame the node will publish, `prefix` + each of `names` (`what` says what
/// they are: "link", "parameter 'base_frame'"), checked by tf2's rules; the first problem
/// as one line.
pub fn check_frame_ids<'a>(
    what: &str,
    prefix: &str,
    names: impl IntoIterator<Item = &'a str>,
) -> Result<(), String> {
    if let Some(why) = frame_id_problem(prefix).filter(|_| !prefix.is_empty()) {
        return Err(format!("parameter 'frame_prefix' '{prefix}' {why}: it starts every TF frame id"));
    }
    for name in names {
        let frame = format!("{prefix}{name}");
        if let Some(why) = frame_id_problem(&frame) {
            let shown: String = name.chars().take(64).collect();
            let cut = if shown.len() < name.len() { "…" } else { "" };
            return Err(format!("{what} '{shown}{cut}' cannot be a TF frame: the frame id '{prefix}{shown}{cut}' {why}"));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn remap(from: &str, to: &str) -> Remap {
        Remap { node: None, from: from.into(), to: to.into() }
    }

    #[test]
    fn expansion_in_the_root_namespace() {
        let r = Resolver::new("/", "dyn", vec![]);
        assert_eq!(r.expand("joint_states").unwrap(), "/joint_states");
        assert_eq!(r.expand("pendulum/pivot").unwrap(), "/pendulum/pivot");
        assert_eq!(r.expand("/tf").unwrap(), "/tf");
        assert_eq!(r.expand("~/pendulum_forces").unwrap(), "/dyn/pendulum_forces");
        assert_eq!(r.expand("~").unwrap(), "/dyn");
    }

    #[test]
    fn expansion_in_a_namespace() {
        let r = Resolver::new("/robot1/sim", "dyn", vec![]);
        assert_eq!(r.expand("com").unwrap(), "/robot1/sim/com");
        assert_eq!(r.expand("/tf_static").unwrap(), "/tf_static");
        assert_eq!(r.expand("~/joint_torques").unwrap(), "/robot1/sim/dyn/joint_torques");
        assert_eq!(r.expand("{node}/x").unwrap(), "/robot1/sim/dyn/x");
    }

    #[test]
    fn remapping_first_match_wins_and_matches_expanded_names() {
        let r = Resolver::new(
            "/robot1",
            "dyn",
            vec![
                remap("/robot1/joint_states", "/hw/js"),
                remap("joint_states", "other"),
                remap("com", "com_filtered"),
                remap("~/pendulum_forces", "/pf"),
            ],
        );
        assert_eq!(r.resolve("joint_states").unwrap(), "/hw/js");
        assert_eq!(r.resolve("com").unwrap(), "/robot1/com_filtered");
        assert_eq!(r.resolve("~/pendulum_forces").unwrap(), "/pf");
        assert_eq!(r.resolve("link_poses").unwrap(), "/robot1/link_poses");
        // A rule for /tf only matches /tf.
        let r = Resolver::new("/robot1", "dyn", vec![remap("tf", "x")]);
        assert_eq!(r.resolve("/tf").unwrap(), "/tf");
    }

    #[test]
    fn invalid_names_are_rejected() {
        let r = Resolver::new("/", "dyn", vec![remap("com", "9lives")]);
        assert!(r.resolve("com").unwrap_err().contains("digit"));
        assert!(r.expand("a b").is_err());
        assert!(r.expand("a/").is_err());
        assert!(r.expand("").is_err());
        assert!(node_name("/", "9x").unwrap_err().contains("invalid node name '9x'"));
        assert!(node_name("/", "a-b").is_err());
        assert_eq!(node_name("/a/b", "ok_name").unwrap().fully_qualified_name(), "/a/b/ok_name");
        assert!(node_name("/a//b", "n").unwrap_err().contains("invalid namespace"));
    }

    #[test]
    fn rcl_length_limits_and_trailing_slashes() {
        // 247 characters is the longest topic name
        let ok = format!("/{}", "a".repeat(246));
        assert!(Resolver::new("/", "n", vec![]).expand(&ok).is_ok());
        let e = Resolver::new("/", "n", vec![]).expand(&format!("{ok}b")).unwrap_err();
        assert!(e.contains("248 characters") && e.contains("247"), "{e}");
        // a node whose parameter services are too long: 1 + 240 + 1 + n + 26 > 247
        let e = node_name(&format!("/{}", "a".repeat(240)), "n").unwrap_err();
        assert!(e.contains("set_parameters_atomically") && e.contains("247"), "{e}");
        assert!(node_name(&format!("/{}", "a".repeat(200)), "n").is_ok());
        let e = node_name(&format!("/{}", "a".repeat(246)), "n").unwrap_err();
        assert!(e.contains("245"), "{e}");
        let e = node_name("/", &"n".repeat(256)).unwrap_err();
        assert!(e.contains("255"), "{e}");
        let e = node_name("/a/", "n").unwrap_err();
        assert!(e.contains("invalid namespace '/a/'") && e.contains("must not end with '/'"), "{e}");
    }

    #[test]
    fn endpoints_of_different_types_must_not_meet() {
        let ep = |name, resolved, type_name, service| Endpoint { name, resolved, type_name, service };
        let ok = [ep("com", "/com", "geometry_msgs/PointStamped", false), ep("pivot", "/com", "geometry_msgs/PointStamped", false)];
        assert!(check_types(&ok).is_ok());
        let service_and_topic = [ep("com", "/x", "geometry_msgs/PointStamped", false), ep("~/s", "/x", "a/S", true)];
        assert!(check_types(&service_and_topic).is_ok());
        let clash = [ep("joint_states", "/joint_states", "sensor_msgs/JointState", false),
                     ep("com", "/joint_states", "geometry_msgs/PointStamped", false)];
        let e = check_types(&clash).unwrap_err();
        assert!(e.contains("'joint_states' (sensor_msgs/JointState) and 'com' (geometry_msgs/PointStamped)"), "{e}");
    }

    #[test]
    fn frame_ids_tf2_cannot_use_are_refused() {
        assert!(check_frame_ids("link", "", ["base", "a/b", "é"]).is_ok());
        assert!(check_frame_ids("link", "r1/", ["base"]).is_ok());
        for (prefix, name, needle) in [
            ("", "", "'' cannot be a TF frame: the frame id '' is empty"),
            ("", "/base", "starts with '/'"),
            ("", "a\nb", "holds a control character"),
            ("", "a\tb", "holds a control character"),
            ("r1/", "x\u{7f}", "the frame id 'r1/x\u{7f}' holds a control character"),
            ("/r1/", "base", "parameter 'frame_prefix' '/r1/' starts with '/'"),
        ] {
            let e = check_frame_ids("link", prefix, [name]).unwrap_err();
            assert!(e.contains(needle), "{prefix:?} {name:?}: {e}");
        }
        let long = format!("{}\n", "n".repeat(1000));
        let e = check_frame_ids("link", "", [long.as_str()]).unwrap_err();
        assert!(e.len() < 300, "{e}");
    }
}
