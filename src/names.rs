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

/// rcl's rules for a fully qualified topic name.
fn validate(name: &str) -> Result<(), &'static str> {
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
        validate(namespace).map_err(|why| format!("invalid namespace '{namespace}': {why}"))?;
    }
    NodeName::new(namespace, name).map_err(|e| match e {
        NameError::BadSlash(..) => format!("invalid namespace '{namespace}': {e}"),
        _ => format!("invalid node name '{name}': use letters, digits and '_', not starting with a digit ({e})"),
    })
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
}
