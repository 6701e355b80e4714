//! SROS2: whether the process joins the graph secured, with which enclave, as rcl decides
//! it (rcl `security.c`, rmw_dds_common's file names), and what access control denies.
//!
//! * Security is on only for `ROS_SECURITY_ENABLE=true` (exactly).
//! * The enclave is `ROS_SECURITY_ENCLAVE_OVERRIDE` when set and non-empty, else
//!   `--ros-args --enclave NAME`, else `/`; its directory is
//!   `$ROS_SECURITY_KEYSTORE/enclaves/NAME` (`/` is `enclaves` itself).
//! * A missing keystore variable, a missing directory, or a directory without one of the
//!   six readable files of an enclave: with `ROS_SECURITY_STRATEGY=Enforce` the program
//!   does not start; otherwise it runs without security and warns, naming what is missing.
//!
//! The plugins are RustDDS's (PKI-DH, Permissions, AES-GCM-GMAC), compiled only with the
//! `security` cargo feature; a build without it refuses `ROS_SECURITY_ENABLE=true`, since
//! running unsecured beside secured peers would leak in the clear what they protect.

use std::path::{Path, PathBuf};

/// The files of an enclave, as rmw_dds_common names them (`crl.pem` is optional).
pub const ENCLAVE_FILES: [&str; 6] =
    ["identity_ca.cert.pem", "cert.pem", "key.pem", "permissions_ca.cert.pem", "governance.p7s", "permissions.p7s"];

/// Whether this build has the DDS security plugins.
pub const COMPILED: bool = cfg!(feature = "security");

/// The security variables of the environment (unset = None).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Env {
    pub enable: Option<String>,
    pub strategy: Option<String>,
    pub enclave_override: Option<String>,
    pub keystore: Option<String>,
}

impl Env {
    pub fn from_process() -> Env {
        let var = |n: &str| std::env::var(n).ok();
        Env {
            enable: var("ROS_SECURITY_ENABLE"),
            strategy: var("ROS_SECURITY_STRATEGY"),
            enclave_override: var("ROS_SECURITY_ENCLAVE_OVERRIDE"),
            keystore: var("ROS_SECURITY_KEYSTORE"),
        }
    }
}

/// What the process does.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Security {
    /// ROS_SECURITY_ENABLE is not `true`.
    Off,
    /// Secured with the enclave `name`, whose files are in `dir`.
    On { name: String, dir: PathBuf },
    /// Asked for, but the enclave is missing and the strategy is not Enforce: unsecured,
    /// with this warning.
    Unsecured { warning: String },
}

impl Security {
    /// For the start-up line.
    pub fn describe(&self) -> String {
        match self {
            Security::Off => "security off".into(),
            Security::On { name, dir } => format!("security on, enclave '{name}' ({})", dir.display()),
            Security::Unsecured { .. } => "security off: enclave missing, see the warning".into(),
        }
    }
}

/// rcl's enclave name rules (those of a namespace): absolute, `/`-separated tokens of
/// letters, digits and `_`, none empty or starting with a digit, no trailing `/`.
pub fn validate_enclave(name: &str) -> Result<(), String> {
    let bad = |why: &str| Err(format!("invalid enclave name '{name}': {why}"));
    if !name.starts_with('/') {
        return bad("it must be absolute (start with '/')");
    }
    if name == "/" {
        return Ok(());
    }
    if name.ends_with('/') {
        return bad("it must not end with '/'");
    }
    for token in name[1..].split('/') {
        if token.is_empty() {
            return bad("empty name token ('//')");
        }
        if !token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return bad("only letters, digits, '_' and '/' are allowed");
        }
        if token.starts_with(|c: char| c.is_ascii_digit()) {
            return bad("a name token must not start with a digit");
        }
    }
    Ok(())
}

/// `$keystore/enclaves/NAME` as rcl's `exact_match_lookup` builds it: "/" is the
/// enclaves folder itself, any other name loses its first character (the leading '/').
pub fn enclave_dir(keystore: &str, name: &str) -> PathBuf {
    let enclaves = Path::new(keystore).join("enclaves");
    if name == "/" {
        enclaves
    } else {
        enclaves.join(name.get(1..).unwrap_or_default())
    }
}

/// What an enclave directory lacks: None when all six files are there and readable.
pub fn enclave_problem(dir: &Path) -> Option<String> {
    if !dir.is_dir() {
        return Some(format!("directory '{}' does not exist", dir.display()));
    }
    let mut missing = Vec::new();
    for f in ENCLAVE_FILES {
        if let Err(e) = std::fs::File::open(dir.join(f)) {
            missing.push(format!("{f} ({})", short_io(&e)));
        }
    }
    if missing.is_empty() {
        None
    } else {
        Some(format!("'{}' lacks readable {}", dir.display(), missing.join(", ")))
    }
}

fn short_io(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::NotFound => "missing".into(),
        std::io::ErrorKind::PermissionDenied => "permission denied".into(),
        _ => e.to_string(),
    }
}

/// rcl's decision. `cli_enclave` is `--enclave`'s value; `compiled` whether this build
/// has the plugins. Err is a one-line reason not to start.
pub fn decide(env: &Env, cli_enclave: Option<&str>, compiled: bool) -> Result<Security, String> {
    // rcl_init checks the enclave's name whether or not security is on.
    if let Some(e) = cli_enclave {
        validate_enclave(e).map_err(|why| format!("--enclave: {why}"))?;
    }
    if env.enable.as_deref() != Some("true") {
        return Ok(Security::Off);
    }
    if !compiled {
        return Err("ROS_SECURITY_ENABLE=true, but this build has no DDS security: build it with `cargo build \
                    --release --features security` (docs/security.md), or unset ROS_SECURITY_ENABLE to run \
                    without security"
            .into());
    }
    let enforce = env.strategy.as_deref() == Some("Enforce");
    let override_name = env.enclave_override.as_deref().filter(|s| !s.is_empty());
    let (name, from) = match (override_name, cli_enclave) {
        (Some(n), _) => (n, "ROS_SECURITY_ENCLAVE_OVERRIDE"),
        (None, Some(n)) => (n, "--enclave"),
        (None, None) => ("/", "the default"),
    };
    let problem = match env.keystore.as_deref().filter(|s| !s.is_empty()) {
        None => Some("ROS_SECURITY_KEYSTORE is not set".to_string()),
        Some(ks) => {
            let dir = enclave_dir(ks, name);
            match enclave_problem(&dir) {
                None => return Ok(Security::On { name: name.to_string(), dir }),
                Some(p) => Some(format!("enclave '{name}' ({from}): {p}")),
            }
        }
    };
    let problem = problem.unwrap_or_default();
    if enforce {
        Err(format!("ROS_SECURITY_ENABLE=true and ROS_SECURITY_STRATEGY=Enforce, but {problem}"))
    } else {
        Ok(Security::Unsecured {
            warning: format!(
                "ROS_SECURITY_ENABLE=true but {problem}: running WITHOUT security (ROS_SECURITY_STRATEGY is not \
                 Enforce; set it to Enforce to refuse to start instead)"
            ),
        })
    }
}

/// Whether a creation error is access control's refusal (the permissions document does
/// not grant this topic), as ros2-client reports RustDDS's `NotAllowedBySecurity`.
pub fn is_denied(e: &ros2_client::CreateError) -> bool {
    matches!(e, ros2_client::CreateError::Middleware { reason } if reason.starts_with("not allowed by security"))
}

/// The participant builder with the enclave's security plugins.
#[cfg(feature = "security")]
pub fn secure(
    builder: ros2_client::dds::rustdds::DomainParticipantBuilder,
    dir: &Path,
) -> ros2_client::dds::rustdds::DomainParticipantBuilder {
    // SROS2's keys are not encrypted (RustDDS reads no password either).
    builder.builtin_security(ros2_client::dds::rustdds::DomainParticipantSecurityConfigFiles::with_ros_default_names(
        dir,
        String::new(),
    ))
}

/// The endpoints access control refused, collected while the program creates them, for
/// one start-up warning.
#[derive(Default, Debug)]
pub struct Denied(Vec<String>);

impl Denied {
    /// `what` is e.g. "publish /com".
    pub fn push(&mut self, what: String) {
        self.0.push(what);
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// None when nothing was refused.
    pub fn warning(&self) -> Option<String> {
        if self.0.is_empty() {
            return None;
        }
        Some(format!(
            "access control (the enclave's permissions) denies {}: {} not served; everything else is",
            self.0.join(", "),
            if self.0.len() == 1 { "it is" } else { "they are" }
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(enable: &str, strategy: &str, over: &str, ks: Option<&str>) -> Env {
        let s = |v: &str| if v.is_empty() { None } else { Some(v.to_string()) };
        Env { enable: s(enable), strategy: s(strategy), enclave_override: s(over), keystore: ks.map(String::from) }
    }

    /// A keystore with one complete enclave `/a/b` and one without its key.
    fn keystore() -> PathBuf {
        let ks = std::env::temp_dir().join(format!("biped-sec-test-{}-{:?}", std::process::id(), std::thread::current().id()));
        let _ = std::fs::remove_dir_all(&ks);
        for (enclave, files) in [("a/b", &ENCLAVE_FILES[..]), ("nokey", &[ENCLAVE_FILES[0], ENCLAVE_FILES[1]][..])] {
            let d = ks.join("enclaves").join(enclave);
            std::fs::create_dir_all(&d).unwrap();
            for f in files {
                std::fs::write(d.join(f), "x").unwrap();
            }
        }
        ks
    }

    #[test]
    fn enable_is_exactly_true() {
        for v in ["", "false", "TRUE", "True", "1", "yes", " true"] {
            assert_eq!(decide(&env(v, "Enforce", "", None), None, true), Ok(Security::Off), "{v:?}");
        }
    }

    #[test]
    fn enclave_from_the_command_line_override_or_root() {
        let ks = keystore();
        let k = ks.to_str().unwrap();
        let on = |name: &str, dir: PathBuf| Ok(Security::On { name: name.into(), dir });
        assert_eq!(decide(&env("true", "", "", Some(k)), Some("/a/b"), true), on("/a/b", ks.join("enclaves/a/b")));
        // the override wins over --enclave; an empty override does not count
        assert_eq!(decide(&env("true", "", "/a/b", Some(k)), Some("/x"), true), on("/a/b", ks.join("enclaves/a/b")));
        // no enclave at all: "/", i.e. the enclaves folder, which lacks the files here
        let r = decide(&env("true", "Enforce", "", Some(k)), None, true).unwrap_err();
        assert!(r.contains("enclave '/' (the default)") && r.contains("lacks readable identity_ca.cert.pem"), "{r}");
        std::fs::remove_dir_all(&ks).unwrap();
    }

    #[test]
    fn missing_enclave_is_fatal_only_with_enforce() {
        let ks = keystore();
        let k = ks.to_str().unwrap();
        let e = decide(&env("true", "Enforce", "", Some(k)), Some("/nope"), true).unwrap_err();
        assert!(e.contains("enclave '/nope' (--enclave)") && e.contains("does not exist"), "{e}");
        let e = decide(&env("true", "Enforce", "", Some(k)), Some("/nokey"), true).unwrap_err();
        assert!(e.contains("key.pem (missing)") && e.contains("permissions.p7s (missing)") && !e.contains("cert.pem (missing), key"), "{e}");
        let e = decide(&env("true", "Enforce", "", None), Some("/a/b"), true).unwrap_err();
        assert!(e.contains("ROS_SECURITY_KEYSTORE is not set"), "{e}");
        let e = decide(&env("true", "Enforce", "", Some("")), Some("/a/b"), true).unwrap_err();
        assert!(e.contains("ROS_SECURITY_KEYSTORE is not set"), "{e}");
        // anything but "Enforce" (rcl compares exactly) runs unsecured with a warning
        for strategy in ["", "Permissive", "enforce", "ENFORCE"] {
            match decide(&env("true", strategy, "", Some(k)), Some("/nope"), true) {
                Ok(Security::Unsecured { warning }) => {
                    assert!(warning.contains("'/nope'") && warning.contains("WITHOUT security"), "{warning}")
                }
                other => panic!("{strategy:?}: {other:?}"),
            }
        }
        std::fs::remove_dir_all(&ks).unwrap();
    }

    #[test]
    fn a_build_without_the_plugins_refuses() {
        let e = decide(&env("true", "", "", Some("/ks")), None, false).unwrap_err();
        assert!(e.contains("--features security"), "{e}");
        assert_eq!(decide(&env("false", "", "", None), Some("/e"), false), Ok(Security::Off));
    }

    #[test]
    fn enclave_names_follow_rcl() {
        for good in ["/", "/a", "/biped/biped_dynamics_node", "/a_1/B2"] {
            assert!(validate_enclave(good).is_ok(), "{good}");
        }
        for bad in ["a", "/a/", "//a", "/a//b", "/1a", "/a-b", "/a b", ""] {
            assert!(validate_enclave(bad).is_err(), "{bad}");
            // checked even with security off, as rcl_init does
            assert!(decide(&Env::default(), Some(bad), true).unwrap_err().starts_with("--enclave: invalid enclave name"));
        }
    }

    #[test]
    fn lookup_paths() {
        assert_eq!(enclave_dir("/ks", "/"), PathBuf::from("/ks/enclaves"));
        assert_eq!(enclave_dir("/ks", "/a/b"), PathBuf::from("/ks/enclaves/a/b"));
    }

    #[test]
    fn denied_warning_names_each() {
        let mut d = Denied::default();
        assert_eq!(d.warning(), None);
        d.push("publish /com".into());
        d.push("service /n/joint_torques".into());
        let w = d.warning().unwrap();
        assert!(w.contains("publish /com, service /n/joint_torques") && w.contains("they are not served"), "{w}");
    }
}
