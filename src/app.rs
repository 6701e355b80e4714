//! What the node and the demo gait share around their own work: the command line
//! (`--help`, `--version`, the rcl behaviour they refuse), names and parameters, the
//! logger, the ROS context and node on the domain the environment asks for, the /clock
//! input, SIGINT/SIGTERM, and spinning until a stop.

use crate::args::{self, CommandLine, ParamSource};
use crate::clock::Clock;
use crate::environment;
use crate::logging::{self, format_line, logger_name, LogLevel, Logger};
use crate::msgs::ClockMsg;
use crate::names::{self, Resolver};
use crate::params::{params_from_file, parse_override, read_params_file, ParameterValue};
use crate::security::{self, Security};
use futures::future::Either;
use futures::stream::FusedStream;
use ros2_client::qos::{Durability, History, Reliability};
use ros2_client::{MessageInfo, MessageTypeName, Name, Node, NodeName, QosProfile, ReadResult, Subscription};
use std::future::Future;

/// A program's fixed facts.
pub struct Program {
    /// Its default node name, also the logger name until the real one is known.
    pub name: &'static str,
    pub usage: &'static str,
}

/// Everything the command line decides before any DDS entity exists.
pub struct Start {
    pub cl: CommandLine,
    pub node_name: NodeName,
    pub resolver: Resolver,
    /// Every parameter value from files and `-p`, in command-line order (later wins).
    pub values: Vec<(String, ParameterValue)>,
    /// SROS2, as rcl decides it from the environment and `--enclave`.
    pub security: Security,
}

/// Marks an error after startup: logged as it is, not as "cannot start".
pub const STOPPED: &str = "stopped";

/// Runs a program: `plan` turns the command line into its settings (its errors are one
/// line under the program's name, as nothing else is known yet), then `serve` runs it
/// with a logger. Returns the exit status.
pub fn main<P>(
    program: &Program,
    argv: &[String],
    plan: impl FnOnce(&Start) -> Result<(P, Vec<String>), String>,
    serve: impl FnOnce(Start, P, async_signal::Signals, &mut Logger) -> Result<(), String>,
) -> i32 {
    let fatal = |msg: &str, code: i32| {
        crate::logging::write_stderr(&format_line(LogLevel::Fatal, program.name, msg));
        code
    };
    let cl = match args::parse(argv) {
        Ok(cl) => cl,
        Err(e) => return fatal(&format!("invalid command line: {e} (see --help)"), 2),
    };
    if cl.help {
        print!("{}", program.usage);
        return 0;
    }
    if cl.version {
        println!("{} {}", program.name, env!("CARGO_PKG_VERSION"));
        return 0;
    }
    // rcl's rules (crate::security): a bad enclave name, or Enforce with a missing enclave,
    // stops here, before any DDS entity exists.
    let security = match security::decide(&security::Env::from_process(), cl.enclave.as_deref(), security::COMPILED) {
        Ok(s) => s,
        Err(e) => return fatal(&format!("cannot start: {e}"), 2),
    };
    // Before any thread exists, so that every thread inherits the mask.
    let signals = match async_signal::Signals::new([async_signal::Signal::Term, async_signal::Signal::Int]) {
        Ok(s) => s,
        Err(e) => return fatal(&format!("cannot install the SIGINT/SIGTERM handlers: {e}"), 1),
    };
    let (start, (settings, warnings)) = match prepare(cl, security, program.name).and_then(|s| {
        let p = plan(&s)?;
        Ok((s, p))
    }) {
        Ok(v) => v,
        // Bad input (command line, parameters, robot): 2, as the `biped` CLI's.
        Err(e) => return fatal(&format!("cannot start: {e}"), 2),
    };
    let log_name = logger_name(start.node_name.namespace(), start.node_name.base_name());
    let level = start.cl.log_level(&log_name).unwrap_or(LogLevel::Info);
    let mut log = Logger::new(log_name, level, start.cl.stdout_logs);
    if let Some(w) = logging::init_library_logging() {
        log.warn(&w);
    }
    for w in &warnings {
        log.warn(w);
    }
    if let security::Security::Unsecured { warning } = &start.security {
        log.warn(warning);
    }
    match serve(start, settings, signals, &mut log) {
        Ok(()) => 0,
        Err(e) if e.starts_with(STOPPED) => {
            log.log(LogLevel::Fatal, &e);
            1
        }
        Err(e) => {
            log.log(LogLevel::Fatal, &format!("cannot start: {e}"));
            1
        }
    }
}

/// The argv of this process, lossily as UTF-8 (ROS names and values are ASCII anyway).
pub fn argv() -> Vec<String> {
    std::env::args_os().map(|a| a.to_string_lossy().into_owned()).collect()
}

/// Names as rcl derives them (`__node` first, then `__ns` and node-prefixed rules for the
/// new name) and the parameters of the files and overrides that apply to this node.
fn prepare(cl: CommandLine, security: Security, default_name: &str) -> Result<Start, String> {
    let name = cl.node_name(default_name);
    let namespace = cl.namespace(&name);
    let node_name = names::node_name(&namespace, &name)?;
    let resolver = Resolver::new(&namespace, &name, cl.remaps_for(&name));
    let fqn = resolver.node_fqn();
    let mut values = Vec::new();
    for source in &cl.params {
        match source {
            ParamSource::File(path) => {
                let text = read_params_file(path)?;
                values.extend(params_from_file(&text, path, &fqn)?);
            }
            ParamSource::Override { name, value } => values.push((name.clone(), parse_override(name, value)?)),
        }
    }
    Ok(Start { cl, node_name, resolver, values, security })
}

/// Where a node joined: for its startup log line.
pub struct Joined {
    pub domain: u16,
    /// The discovery range and whether security is on (with which enclave).
    pub range: String,
    /// The participant under the context, for its event-loop hook (node::hot).
    pub participant: ros2_client::dds::rustdds::DomainParticipant,
}

/// The ROS context on the domain and discovery range the environment asks for
/// (ros2-client's `Context::new()` reads neither), and a node on it whose parameters
/// (`declared`) are listed by the parameter services (crate::param_services, returned for
/// [`Spin::start`] to serve) and read-only.
pub fn join(
    log: &mut Logger,
    start: &Start,
    declared: Vec<(&'static str, ParameterValue)>,
) -> Result<(ros2_client::Context, Node, Joined, crate::param_services::ParamServices), String> {
    use std::net::{IpAddr, Ipv4Addr};
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::Arc;
    let domain = environment::domain_id(std::env::var("ROS_DOMAIN_ID").ok().as_deref())?;
    let (localhost, range, range_warning) = environment::discovery_range(
        std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE").ok().as_deref(),
        std::env::var("ROS_LOCALHOST_ONLY").ok().as_deref(),
    );
    if let Some(w) = range_warning {
        log.warn(&w);
    }
    let mut builder = ros2_client::dds::rustdds::DomainParticipantBuilder::new(domain);
    if localhost {
        builder = builder.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
    }
    if let Security::On { dir, .. } = &start.security {
        #[cfg(feature = "security")]
        {
            builder = security::secure(builder, dir);
        }
        #[cfg(not(feature = "security"))]
        return Err(format!("enclave {}: this build has no DDS security", dir.display()));
    }
    let participant = builder.build().map_err(|e| match &start.security {
        Security::On { name, dir } => format!(
            "cannot create the secured DDS participant on domain {domain} with enclave '{name}' ({}): {e}",
            dir.display()
        ),
        _ => format!("cannot create the DDS participant on domain {domain}: {e}"),
    })?;
    let context = ros2_client::Context::from_domain_participant(participant.clone())
        .map_err(|e| format!("cannot create the ROS context: {e}"))?;
    // Parameters are fixed at startup: the validator refuses changes once running.
    let running = Arc::new(AtomicBool::new(false));
    let running_v = Arc::clone(&running);
    let mut options = ros2_client::NodeOptions::new()
        .enable_rosout(start.cl.rosout)
        // Served by crate::param_services, which refuses every set (ros2-client's own
        // accept use_sim_time whatever the validator says).
        .start_parameter_services(false)
        .parameter_validator(Box::new(move |name, _value| {
            if running_v.load(Ordering::SeqCst) {
                Err(format!("parameter '{name}' is read-only while the node runs: restart the node to change it"))
            } else {
                Ok(())
            }
        }));
    for (name, value) in &declared {
        options = options.declare_parameter(name, value.clone());
    }
    let mut node =
        context.new_node(start.node_name.clone(), options).map_err(|e| format!("cannot create the node: {e}"))?;
    running.store(true, Ordering::SeqCst);
    let mut frozen: Vec<(&str, ParameterValue)> = declared;
    if !frozen.iter().any(|(n, _)| *n == "use_sim_time") {
        frozen.push(("use_sim_time", ParameterValue::Boolean(false)));
    }
    let parameters = crate::param_services::ParamServices::new(&mut node, crate::param_services::Frozen::new(frozen))?;
    if start.cl.rosout {
        log.attach_rosout(node.logging_handle());
    }
    let range = format!("{range}; {}", start.security.describe());
    Ok((context, node, Joined { domain, range, participant }, parameters))
}

/// With `use_sim_time`, a reader of /clock (rosgraph_msgs/Clock, best effort, last one
/// only, as rclpy's TimeSource subscribes it); None otherwise.
pub fn clock_input(node: &mut Node, clock: &Clock) -> Result<Option<Subscription<ClockMsg>>, String> {
    if !clock.is_simulated() {
        return Ok(None);
    }
    let qos = QosProfile::subscription_default()
        .reliability(Reliability::BestEffort)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 1 });
    let name = Name::parse("/clock").map_err(|e| format!("topic name '/clock': {e}"))?;
    let topic = node
        .create_topic(&name, MessageTypeName::new("rosgraph_msgs", "Clock"), &qos)
        .map_err(|e| format!("topic '/clock': {e}"))?;
    let sub = node.create_subscription::<ClockMsg>(&topic, Some(qos)).map_err(|e| format!("subscription on '/clock': {e}"))?;
    Ok(Some(sub))
}

/// The samples of an optional subscription; never ending (and never yielding) without one.
pub fn stream_of<M: serde::de::DeserializeOwned + 'static>(
    s: &Option<Subscription<M>>,
) -> impl FusedStream<Item = ReadResult<(M, MessageInfo)>> + '_ {
    match s {
        Some(s) => Either::Left(s.async_stream()),
        None => Either::Right(futures::stream::pending()),
    }
}

/// What a stop signal is called in the log.
pub fn signal_name(signal: &std::io::Result<async_signal::Signal>) -> &'static str {
    match signal {
        Ok(async_signal::Signal::Term) => "SIGTERM",
        Ok(async_signal::Signal::Int) => "SIGINT",
        _ => "a signal",
    }
}

/// The node's spinner (discovery bookkeeping, parameter services) on a local executor,
/// so that it is gone before the node and the participant are dropped.
pub struct Spin {
    executor: smol::Executor<'static>,
}

impl Spin {
    pub fn start(node: &mut Node, program: &str, parameters: crate::param_services::ParamServices) -> Result<Spin, String> {
        let executor = smol::Executor::new();
        let spinner = node.spinner().map_err(|e| format!("cannot start the node's spinner: {e}"))?;
        let name = program.to_string();
        executor
            .spawn(async move {
                if let Err(e) = spinner.spin().await {
                    crate::logging::write_stderr(&format_line(LogLevel::Error, &name, &format!("node spinner stopped: {e}")));
                }
            })
            .detach();
        executor.spawn(parameters.serve()).detach();
        Ok(Spin { executor })
    }

    /// Runs `f` beside the spinner until it ends; the spinner keeps running.
    pub fn run<T>(&self, f: impl Future<Output = T>) -> T {
        smol::block_on(self.executor.run(f))
    }

    /// Runs `main_loop` beside the spinner until it ends, then stops the spinner.
    pub fn run_until(&self, node: &Node, main_loop: impl Future<Output = ()>) {
        smol::block_on(self.executor.run(main_loop));
        node.stop_spinner();
    }
}

/// RustDDS runs discovery and the participant's event loop on threads of their own; if
/// either has exited the node is deaf and mute while looking alive. Linux names them in
/// /proc; elsewhere nothing is checked.
pub fn missing_dds_thread() -> Option<&'static str> {
    let tasks = std::fs::read_dir("/proc/self/task").ok()?;
    let names: Vec<String> =
        tasks.flatten().filter_map(|t| std::fs::read_to_string(t.path().join("comm")).ok()).collect();
    ["RustDDS Partici", "RustDDS discove"].into_iter().find(|prefix| !names.iter().any(|n| n.starts_with(prefix)))
}
