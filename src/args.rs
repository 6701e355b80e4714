//! The ROS 2 command line (`--ros-args ... [--]`), as rcl parses it: remapping rules
//! (`-r from:=to`, `-r __ns:=/x`, `-r __node:=name`, node-specific `node:from:=to`),
//! parameter overrides (`-p name:=value`), parameter files (`--params-file FILE`) and the
//! logging flags. Everything outside `--ros-args` belongs to the program itself.

use ros2_client::log::LogLevel;
use std::fmt;

/// One `-r` rule. `node` restricts it to the node of that name (its name after any
/// `__node` rule, as rcl matches it).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Remap {
    pub node: Option<String>,
    pub from: String,
    pub to: String,
}

/// A parameter source, in command-line order (later sources override earlier ones).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ParamSource {
    File(String),
    /// `-p name:=value`, the value still as YAML text.
    Override {
        name: String,
        value: String,
    },
}

/// rcutils's level names; "warning" is accepted as rcl does.
pub fn parse_level(s: &str) -> Option<LogLevel> {
    match s.to_ascii_lowercase().as_str() {
        "debug" => Some(LogLevel::Debug),
        "info" => Some(LogLevel::Info),
        "warn" | "warning" => Some(LogLevel::Warn),
        "error" => Some(LogLevel::Error),
        "fatal" => Some(LogLevel::Fatal),
        _ => None,
    }
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CommandLine {
    /// Remapping rules other than `__ns` / `__node`, in order.
    pub remaps: Vec<Remap>,
    /// `__ns` and `__node` rules (node-specific ones included), in order.
    pub namespace_rules: Vec<(Option<String>, String)>,
    pub node_name_rules: Vec<(Option<String>, String)>,
    pub params: Vec<ParamSource>,
    /// `--log-level LEVEL` (for every logger) or `--log-level NAME:=LEVEL`, in order.
    pub log_levels: Vec<(Option<String>, LogLevel)>,
    pub rosout: bool,
    pub stdout_logs: bool,
    /// `-e` / `--enclave`: kept so that the program can refuse it (no security here).
    pub enclave: Option<String>,
    pub help: bool,
    pub version: bool,
}

impl Default for CommandLine {
    fn default() -> Self {
        CommandLine {
            remaps: Vec::new(),
            namespace_rules: Vec::new(),
            node_name_rules: Vec::new(),
            params: Vec::new(),
            log_levels: Vec::new(),
            rosout: true,
            stdout_logs: true,
            enclave: None,
            help: false,
            version: false,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ArgError(pub String);

impl fmt::Display for ArgError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

fn err<T>(msg: impl Into<String>) -> Result<T, ArgError> {
    Err(ArgError(msg.into()))
}

/// Splits `a:=b` (with an optional `node:` prefix on `a`) into (node, a, b).
fn split_rule<'a>(rule: &'a str, flag: &str) -> Result<(Option<&'a str>, &'a str, &'a str), ArgError> {
    let Some((lhs, rhs)) = rule.split_once(":=") else {
        return err(format!("{flag} '{rule}': expected NAME:=VALUE"));
    };
    let (node, lhs) = match lhs.split_once(':') {
        Some((node, rest)) => (Some(node), rest),
        None => (None, lhs),
    };
    if lhs.is_empty() {
        return err(format!("{flag} '{rule}': the name before ':=' is empty"));
    }
    if let Some(n) = node {
        if n.is_empty() {
            return err(format!("{flag} '{rule}': the node name before ':' is empty"));
        }
    }
    Ok((node, lhs, rhs))
}

/// Parses the whole argv (argv[0] included).
pub fn parse(argv: &[String]) -> Result<CommandLine, ArgError> {
    let mut cl = CommandLine::default();
    let mut i = 1;
    let mut in_ros = false;
    let next = |i: &mut usize, flag: &str| -> Result<String, ArgError> {
        *i += 1;
        match argv.get(*i) {
            Some(v) if !v.starts_with("--ros-args") => Ok(v.clone()),
            _ => err(format!("{flag} needs an argument")),
        }
    };
    while i < argv.len() {
        let a = argv[i].as_str();
        if a == "--ros-args" {
            in_ros = true;
        } else if in_ros {
            match a {
                "--" => in_ros = false,
                "-r" | "--remap" => {
                    let rule = next(&mut i, a)?;
                    let (node, from, to) = split_rule(&rule, a)?;
                    if to.is_empty() {
                        return err(format!("{a} '{rule}': the replacement after ':=' is empty"));
                    }
                    let node = node.map(str::to_string);
                    match from {
                        "__ns" => cl.namespace_rules.push((node, to.to_string())),
                        "__node" | "__name" => cl.node_name_rules.push((node, to.to_string())),
                        _ => cl.remaps.push(Remap { node, from: from.to_string(), to: to.to_string() }),
                    }
                }
                "-p" | "--param" => {
                    let rule = next(&mut i, a)?;
                    let Some((name, value)) = rule.split_once(":=") else {
                        return err(format!("{a} '{rule}': expected NAME:=VALUE"));
                    };
                    if name.is_empty() {
                        return err(format!("{a} '{rule}': the parameter name is empty"));
                    }
                    cl.params.push(ParamSource::Override { name: name.to_string(), value: value.to_string() });
                }
                "--params-file" => {
                    let file = next(&mut i, a)?;
                    cl.params.push(ParamSource::File(file));
                }
                "--log-level" => {
                    let v = next(&mut i, a)?;
                    let (name, level) = match v.split_once(":=") {
                        Some((n, l)) => (Some(n.to_string()), l.to_string()),
                        None => (None, v.clone()),
                    };
                    let Some(level) = parse_level(&level) else {
                        return err(format!("--log-level '{v}': unknown level (debug, info, warn, error, fatal)"));
                    };
                    cl.log_levels.push((name, level));
                }
                "--enable-rosout-logs" => cl.rosout = true,
                "--disable-rosout-logs" => cl.rosout = false,
                "--enable-stdout-logs" => cl.stdout_logs = true,
                "--disable-stdout-logs" => cl.stdout_logs = false,
                "--enable-external-lib-logs" | "--disable-external-lib-logs" => {}
                "-e" | "--enclave" => cl.enclave = Some(next(&mut i, a)?),
                "--log-config-file" | "--log-file-name" => {
                    next(&mut i, a)?;
                }
                other => return err(format!("unknown ROS argument '{other}'")),
            }
        } else {
            match a {
                "-h" | "--help" => cl.help = true,
                "-V" | "--version" => cl.version = true,
                other => {
                    return err(format!(
                        "unexpected argument '{other}' (the node takes only ROS arguments: --ros-args ...; see --help)"
                    ))
                }
            }
        }
        i += 1;
    }
    Ok(cl)
}

impl CommandLine {
    /// The node's name: the last `__node` rule that applies (plain, or for `default`).
    pub fn node_name(&self, default: &str) -> String {
        self.node_name_rules
            .iter()
            .rfind(|(node, _)| node.as_deref().is_none_or(|n| n == default))
            .map(|(_, n)| n.clone())
            .unwrap_or_else(|| default.to_string())
    }

    /// The node's namespace, made absolute as rcl does (a trailing slash is kept, for the
    /// name check to refuse as rcl does). `node_name` is the name after `__node` rules:
    /// rcl matches `name:__ns:=` against that one.
    pub fn namespace(&self, node_name: &str) -> String {
        let ns = self
            .namespace_rules
            .iter()
            .rfind(|(node, _)| node.as_deref().is_none_or(|n| n == node_name))
            .map(|(_, n)| n.clone())
            .unwrap_or_else(|| "/".to_string());
        if ns.starts_with('/') {
            ns
        } else {
            format!("/{ns}")
        }
    }

    /// The remapping rules that apply to the node now called `node_name` (after `__node`
    /// rules: `-r __node:=dyn -r dyn:com:=x` remaps, `biped_dynamics_node:com:=x` then does
    /// not, as in rcl).
    pub fn remaps_for(&self, node_name: &str) -> Vec<Remap> {
        self.remaps.iter().filter(|r| r.node.as_deref().is_none_or(|n| n == node_name)).cloned().collect()
    }

    /// The log level for `logger` (the last matching `--log-level`), if any.
    pub fn log_level(&self, logger: &str) -> Option<LogLevel> {
        self.log_levels.iter().rfind(|(name, _)| name.as_deref().is_none_or(|n| n == logger)).map(|(_, l)| *l)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn argv(s: &str) -> Vec<String> {
        std::iter::once("node").chain(s.split_whitespace()).map(String::from).collect()
    }

    #[test]
    fn empty_command_line() {
        let cl = parse(&argv("")).unwrap();
        assert_eq!(cl, CommandLine::default());
        assert_eq!(cl.node_name("biped_dynamics_node"), "biped_dynamics_node");
        assert_eq!(cl.namespace("biped_dynamics_node"), "/");
    }

    #[test]
    fn remaps_namespace_and_name() {
        let cl = parse(&argv(
            "--ros-args -r __ns:=/robot1 -r __node:=dyn -r joint_states:=/hw/joint_states --remap com:=com_raw",
        ))
        .unwrap();
        assert_eq!(cl.namespace("biped_dynamics_node"), "/robot1");
        assert_eq!(cl.node_name("biped_dynamics_node"), "dyn");
        assert_eq!(
            cl.remaps,
            vec![
                Remap { node: None, from: "joint_states".into(), to: "/hw/joint_states".into() },
                Remap { node: None, from: "com".into(), to: "com_raw".into() },
            ]
        );
    }

    #[test]
    fn node_specific_rules_apply_only_to_that_node() {
        let cl = parse(&argv("--ros-args -r other:__node:=x -r biped_dynamics_node:__ns:=/a -r other:com:=y")).unwrap();
        assert_eq!(cl.node_name("biped_dynamics_node"), "biped_dynamics_node");
        assert_eq!(cl.namespace("biped_dynamics_node"), "/a");
        assert!(cl.remaps_for("biped_dynamics_node").is_empty());
        assert_eq!(cl.remaps_for("other").len(), 1);
    }

    #[test]
    fn node_specific_rules_match_the_renamed_node() {
        let cl = parse(&argv(
            "--ros-args -r __node:=dyn -r dyn:com:=com_dyn -r biped_dynamics_node:link_poses:=lp -r dyn:__ns:=/r1",
        ))
        .unwrap();
        let name = cl.node_name("biped_dynamics_node");
        assert_eq!(name, "dyn");
        assert_eq!(cl.namespace(&name), "/r1");
        let remaps = cl.remaps_for(&name);
        assert_eq!(remaps, vec![Remap { node: Some("dyn".into()), from: "com".into(), to: "com_dyn".into() }]);
    }

    #[test]
    fn relative_namespace_is_made_absolute() {
        let cl = parse(&argv("--ros-args -r __ns:=robot1")).unwrap();
        assert_eq!(cl.namespace("n"), "/robot1");
        // rcl refuses a trailing slash: kept here for names::node_name to refuse
        let cl = parse(&argv("--ros-args -r __ns:=robot1/")).unwrap();
        assert_eq!(cl.namespace("n"), "/robot1/");
        assert!(crate::names::node_name(&cl.namespace("n"), "n").unwrap_err().contains("must not end with '/'"));
    }

    #[test]
    fn params_keep_their_order() {
        let cl =
            parse(&argv("--ros-args -p a:=1 --params-file f.yaml --param b:=x:=y -- --ros-args -p c:=[1,2]")).unwrap();
        assert_eq!(
            cl.params,
            vec![
                ParamSource::Override { name: "a".into(), value: "1".into() },
                ParamSource::File("f.yaml".into()),
                ParamSource::Override { name: "b".into(), value: "x:=y".into() },
                ParamSource::Override { name: "c".into(), value: "[1,2]".into() },
            ]
        );
    }

    #[test]
    fn empty_parameter_value_is_allowed() {
        let cl = parse(&argv("--ros-args -p config_file:=")).unwrap();
        assert_eq!(cl.params, vec![ParamSource::Override { name: "config_file".into(), value: "".into() }]);
    }

    #[test]
    fn logging_flags() {
        let cl = parse(&argv("--ros-args --log-level warn --log-level dyn:=debug --disable-rosout-logs --enclave /e"))
            .unwrap();
        assert!(!cl.rosout);
        assert_eq!(cl.enclave.as_deref(), Some("/e"));
        assert_eq!(cl.log_level("other"), Some(LogLevel::Warn));
        assert_eq!(cl.log_level("dyn"), Some(LogLevel::Debug));
    }

    #[test]
    fn errors_are_explained() {
        for (args, needle) in [
            ("--ros-args -r foo", "expected NAME:=VALUE"),
            ("--ros-args -r :=x", "empty"),
            ("--ros-args -r a:=", "replacement"),
            ("--ros-args -p", "needs an argument"),
            ("--ros-args --params-file", "needs an argument"),
            ("--ros-args --bogus", "unknown ROS argument '--bogus'"),
            ("--ros-args --log-level loud", "unknown level"),
            ("stray", "unexpected argument 'stray'"),
            ("--ros-args -- stray", "unexpected argument 'stray'"),
        ] {
            let e = parse(&argv(args)).unwrap_err();
            assert!(e.0.contains(needle), "{args}: {e}");
        }
    }

    #[test]
    fn help_and_version() {
        assert!(parse(&argv("--help")).unwrap().help);
        assert!(parse(&argv("-V")).unwrap().version);
    }
}
