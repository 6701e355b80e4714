//! `biped_dynamics_node`: the ROS 2 face of the biped_dynamics library.
//!
//! Subscribes `joint_states` (sensor_msgs/JointState, best-effort reader: matches reliable
//! and best-effort publishers) and publishes, stamped with each input's stamp, the link
//! poses, the whole-body CoM and its velocity, the inverted-pendulum pivot, coordinates
//! and rates, the capture point, RViz markers, TF (`/tf`, and `/tf_static` once,
//! transient-local) and the URDF on `robot_description` (once, transient-local). Offers the services
//! `~/pendulum_forces` and `~/joint_torques`, and the usual parameter services.
//!
//! The DDS-free work is in `core` (JointState → messages, services), `args` (the ROS
//! command line), `params` (parameters and parameter files), `names` (name resolution and
//! remapping); this file only wires them to ros2-client.

mod args;
mod core;
mod environment;
mod logger;
// Shared with biped_demo_gait, which uses other parts of them.
#[allow(dead_code)]
mod msgs;
mod names;
#[allow(dead_code)]
mod params;
mod throttle;

use crate::args::{CommandLine, LogLevel, ParamSource};
use crate::core::{Core, Settings, NUM_MARKERS, NUM_REASONS};
use crate::logger::{format_line, logger_name, Logger};
use crate::msgs::*;
use crate::names::Resolver;
use crate::params::{params_from_file, parse_override, NodeParams};
use crate::throttle::Throttle;
use futures::{FutureExt, StreamExt};
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::{
    MessageTypeName, Name, Node, Publisher, QosProfile, ServiceMapping, ServiceTypeName,
};
use serde::Serialize;
use std::time::{Duration, Instant};

const DEFAULT_NODE_NAME: &str = "biped_dynamics_node";
const THROTTLE_PERIOD: Duration = Duration::from_secs(2);

const USAGE: &str = "\
biped_dynamics_node: kinematics, CoM, inverted pendulum, TF and inverse dynamics of the
7-link, 8-joint biped, as a ROS 2 node.

usage: biped_dynamics_node [--ros-args [-r FROM:=TO] [-p NAME:=VALUE] [--params-file FILE]
                           [--log-level LEVEL] [--disable-rosout-logs] ... [--]]

subscribes   joint_states           sensor_msgs/JointState (mapped by joint name)
publishes    link_poses             geometry_msgs/PoseArray (pelvis, right thigh/shank/foot, left ...)
             com                    geometry_msgs/PointStamped
             com_velocity           geometry_msgs/Vector3Stamped
             pendulum/pivot         geometry_msgs/PointStamped
             pendulum/coordinates   geometry_msgs/Vector3Stamped (x = alpha, y = phi, z = l)
             pendulum/rates         geometry_msgs/Vector3Stamped (alpha', phi', l')
             capture_point          geometry_msgs/PointStamped (xi = c + c'/omega, omega = sqrt(g/h))
             markers                visualization_msgs/MarkerArray (links, CoM, pendulum, capture point)
             robot_description      std_msgs/String (URDF, chained convention; transient local, once)
             /tf, /tf_static        tf2_msgs/TFMessage
services     ~/pendulum_forces      biped_dynamics_interfaces/srv/PendulumForces
             ~/joint_torques        biped_dynamics_interfaces/srv/JointTorques
parameters   config_file (''), axis_convention ('' | thesis | chained), stance_side (auto),
             pivot (foot_centre | ankle | toe), base_frame (pelvis), frame_prefix (''),
             publish_tf (true), publish_robot_description (true), publish_markers (true)
environment  ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE (LOCALHOST keeps DDS on 127.0.0.1)
";

fn main() {
    let argv: Vec<String> = std::env::args_os().map(|a| a.to_string_lossy().into_owned()).collect();
    std::process::exit(run(&argv));
}

/// Everything decided before any DDS entity exists.
struct Plan {
    cl: CommandLine,
    node_name: String,
    namespace: String,
    resolver: Resolver,
    params: NodeParams,
    warnings: Vec<String>,
    settings: Settings,
}

fn plan(cl: CommandLine) -> Result<Plan, String> {
    let node_name = cl.node_name(DEFAULT_NODE_NAME);
    let namespace = cl.namespace(DEFAULT_NODE_NAME);
    names::validate_node_name(&node_name)?;
    names::validate_namespace(&namespace)?;
    let resolver = Resolver::new(&namespace, &node_name, cl.remaps_for(DEFAULT_NODE_NAME));
    let fqn = resolver.node_fqn();
    let mut values = Vec::new();
    for source in &cl.params {
        match source {
            ParamSource::File(path) => {
                let text =
                    std::fs::read_to_string(path).map_err(|e| format!("cannot read parameter file '{path}': {e}"))?;
                values.extend(params_from_file(&text, path, &fqn)?);
            }
            ParamSource::Override { name, value } => values.push((name.clone(), parse_override(name, value)?)),
        }
    }
    let (params, warnings) = NodeParams::from_values(&values)?;
    let settings = Settings::from_params(&params)?;
    Ok(Plan { cl, node_name, namespace, resolver, params, warnings, settings })
}

fn fatal(name: &str, msg: &str) -> i32 {
    eprintln!("{}", format_line(LogLevel::Fatal, name, msg));
    1
}

fn run(argv: &[String]) -> i32 {
    let (cl, signals) = match args::start(argv, DEFAULT_NODE_NAME, USAGE) {
        Ok(started) => started,
        Err(code) => return code,
    };
    let plan = match plan(cl) {
        Ok(p) => p,
        Err(e) => return fatal(DEFAULT_NODE_NAME, &format!("cannot start: {e}")),
    };
    let log_name = logger_name(&plan.namespace, &plan.node_name);
    let level = plan.cl.log_level(&log_name).unwrap_or(LogLevel::Info);
    let mut log = Logger::new(log_name.clone(), level, plan.cl.stdout_logs);
    if let Some(w) = logger::init_library_logging() {
        log.warn(&w);
    }
    for w in &plan.warnings {
        log.warn(w);
    }
    match serve(plan, signals, &mut log) {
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

/// The QoS of the outputs: reliable (which matches reliable and best-effort readers),
/// volatile, a short history; a full reliable window drops the sample instead of blocking.
fn output_qos(depth: usize) -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Fail)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth })
}

struct Outputs {
    link_poses: Publisher<PoseArray<{ biped_model::NUM_LINKS }>>,
    com: Publisher<PointStamped>,
    com_velocity: Publisher<Vector3Stamped>,
    pivot: Publisher<PointStamped>,
    coordinates: Publisher<Vector3Stamped>,
    rates: Publisher<Vector3Stamped>,
    capture_point: Publisher<PointStamped>,
    markers: Option<Publisher<MarkerArray<NUM_MARKERS>>>,
    tf: Option<Publisher<TfMessage<{ core::NUM_MOVABLE }>>>,
}

/// Creates a topic under its resolved (absolute) name.
fn topic(
    node: &Node,
    resolved: &str,
    package: &str,
    ty: &str,
    qos: &QosProfile,
) -> Result<ros2_client::dds::rustdds::Topic, String> {
    let name = Name::parse(resolved).map_err(|e| format!("topic name '{resolved}': {e}"))?;
    node.create_topic(&name, MessageTypeName::new(package, ty), qos).map_err(|e| format!("topic '{resolved}': {e}"))
}

fn publisher<M: Serialize>(
    node: &mut Node,
    resolved: &str,
    package: &str,
    ty: &str,
    qos: QosProfile,
) -> Result<Publisher<M>, String> {
    let t = topic(node, resolved, package, ty, &qos)?;
    node.create_publisher(&t, Some(qos)).map_err(|e| format!("publisher on '{resolved}': {e}"))
}

/// Publishes, reporting failures at most once per period.
/// Publishes on a per-message topic only when someone listens: the outputs are volatile,
/// so a message nobody has matched is lost anyway, and serialising the nine outputs of
/// every JointState is most of the node's CPU (tests/bench/README.md).
fn send_heard<M: Serialize>(
    node: &Node,
    p: &Publisher<M>,
    m: impl FnOnce() -> M,
    topic: &str,
    throttle: &mut Throttle<1>,
    log: &Logger,
) {
    if p.get_subscription_count(node) > 0 {
        send(p, m(), topic, throttle, log);
    }
}

fn send<M: Serialize>(p: &Publisher<M>, m: M, topic: &str, throttle: &mut Throttle<1>, log: &Logger) {
    if let Err(e) = p.publish(m) {
        if let Some(n) = throttle.check(0, Instant::now()) {
            log.warn(&format!("could not publish on {topic}: {e}{}", suppressed(n)));
        }
    }
}

fn suppressed(n: u64) -> String {
    if n == 0 {
        String::new()
    } else {
        format!(" ({n} similar messages suppressed)")
    }
}

fn serve(plan: Plan, signals: async_signal::Signals, log: &mut Logger) -> Result<(), String> {
    let Plan { cl, node_name, namespace, resolver, params, warnings: _, settings } = plan;
    let r = |n: &str| resolver.resolve(n);
    let t_joint_states = r("joint_states")?;
    let t_link_poses = r("link_poses")?;
    let t_com = r("com")?;
    let t_com_velocity = r("com_velocity")?;
    let t_pivot = r("pendulum/pivot")?;
    let t_coordinates = r("pendulum/coordinates")?;
    let t_rates = r("pendulum/rates")?;
    let t_capture = r("capture_point")?;
    let t_markers = r("markers")?;
    let t_description = r("robot_description")?;
    let t_tf = r("/tf")?;
    let t_tf_static = r("/tf_static")?;
    let s_pendulum = r("~/pendulum_forces")?;
    let s_torques = r("~/joint_torques")?;

    let publish_tf = settings.publish_tf;
    let publish_markers = settings.publish_markers;
    let publish_description = settings.publish_robot_description;
    let robot = settings.model.description.name.clone();
    let source = settings.model_source.clone();
    let convention = settings.model.convention.name();
    let mut core = Core::new(settings)?;

    let (context, mut node, joined) = environment::join(log, &namespace, &node_name, cl.rosout, params.declared())?;
    let (domain, range) = (joined.domain, joined.range);

    // Input: a best-effort reader matches both reliable and best-effort writers.
    let js_qos = QosProfile::subscription_default()
        .reliability(Reliability::BestEffort)
        .history(History::KeepLast { depth: 10 });
    let js_topic = topic(&node, &t_joint_states, "sensor_msgs", "JointState", &js_qos)?;
    let js_sub = node
        .create_subscription::<JointState>(&js_topic, Some(js_qos))
        .map_err(|e| format!("subscription on '{t_joint_states}': {e}"))?;

    let outputs = Outputs {
        link_poses: publisher(&mut node, &t_link_poses, "geometry_msgs", "PoseArray", output_qos(10))?,
        com: publisher(&mut node, &t_com, "geometry_msgs", "PointStamped", output_qos(10))?,
        com_velocity: publisher(&mut node, &t_com_velocity, "geometry_msgs", "Vector3Stamped", output_qos(10))?,
        pivot: publisher(&mut node, &t_pivot, "geometry_msgs", "PointStamped", output_qos(10))?,
        coordinates: publisher(&mut node, &t_coordinates, "geometry_msgs", "Vector3Stamped", output_qos(10))?,
        rates: publisher(&mut node, &t_rates, "geometry_msgs", "Vector3Stamped", output_qos(10))?,
        capture_point: publisher(&mut node, &t_capture, "geometry_msgs", "PointStamped", output_qos(10))?,
        markers: if publish_markers {
            Some(publisher(&mut node, &t_markers, "visualization_msgs", "MarkerArray", output_qos(10))?)
        } else {
            None
        },
        // tf2_ros's TransformBroadcaster: reliable, volatile, depth 100.
        tf: if publish_tf {
            Some(publisher(&mut node, &t_tf, "tf2_msgs", "TFMessage", output_qos(100))?)
        } else {
            None
        },
    };
    // tf2_ros's StaticTransformBroadcaster: reliable, transient local, keep last 1 message
    // holding every static transform.
    let static_qos = QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 });
    let tf_static: Option<Publisher<TfMessage<{ core::NUM_FIXED }>>> = if publish_tf {
        Some(publisher(&mut node, &t_tf_static, "tf2_msgs", "TFMessage", static_qos.clone())?)
    } else {
        None
    };
    // robot_state_publisher's robot_description: reliable, transient local, depth 1.
    let description: Option<Publisher<StringMsg>> = if publish_description {
        Some(publisher(&mut node, &t_description, "std_msgs", "String", static_qos)?)
    } else {
        None
    };

    // Services, mapped as rmw_fastrtps does (Enhanced).
    let service_qos = QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 });
    let service_name = |s: &str| Name::parse(s).map_err(|e| format!("service name '{s}': {e}"));
    let pf_server = node
        .create_server::<PendulumForcesRequest, PendulumForcesResponse>(
            ServiceMapping::Enhanced,
            &service_name(&s_pendulum)?,
            &ServiceTypeName::new("biped_dynamics_interfaces", "PendulumForces"),
            service_qos.clone(),
            service_qos.clone(),
        )
        .map_err(|e| format!("service '{s_pendulum}': {e}"))?;
    let jt_server = node
        .create_server::<JointTorquesRequest, JointTorquesResponse>(
            ServiceMapping::Enhanced,
            &service_name(&s_torques)?,
            &ServiceTypeName::new("biped_dynamics_interfaces", "JointTorques"),
            service_qos.clone(),
            service_qos,
        )
        .map_err(|e| format!("service '{s_torques}': {e}"))?;

    // The spinner (discovery bookkeeping, parameter services) on a local executor, so it
    // is gone before the node and the participant are dropped.
    let executor = smol::Executor::new();
    let spinner = node.spinner().map_err(|e| format!("cannot start the node's spinner: {e}"))?;
    executor
        .spawn(async move {
            if let Err(e) = spinner.spin().await {
                eprintln!("{}", format_line(LogLevel::Error, DEFAULT_NODE_NAME, &format!("node spinner stopped: {e}")));
            }
        })
        .detach();

    let m = core.model();
    log.info(&format!(
        "started {} on ROS domain {domain} (discovery {range}): robot '{robot}' from {source}, {} joints [{}], \
         total mass {} kg, gravity {} m/s^2, axis convention '{convention}', stance {}, pivot {}",
        resolver.node_fqn(),
        m.joint_names().len(),
        m.joint_names().join(", "),
        m.total_mass,
        m.gravity,
        params.stance_side,
        params.pivot,
    ));
    log.info(&format!(
        "subscribes {t_joint_states}; publishes {t_link_poses}, {t_com}, {t_com_velocity}, {t_pivot}, {t_coordinates}, \
         {t_rates}, {t_capture}, markers {}, URDF {}; TF {} (frames '{}', root '{}'); services {s_pendulum}, \
         {s_torques}",
        if publish_markers { format!("on {t_markers}") } else { "off (publish_markers false)".into() },
        if publish_description { format!("on {t_description}") } else { "off (publish_robot_description false)".into() },
        if publish_tf { format!("on {t_tf} and {t_tf_static}") } else { "off (publish_tf false)".into() },
        params.frame_prefix,
        core.base_frame_id().as_str(),
    ));

    if convention == "thesis" {
        log.warn(&format!(
            "axis_convention 'thesis': TF, link poses and markers follow the thesis's axes, but the URDF ({}) and so \
             robot_state_publisher and RViz's RobotModel fed by it follow 'chained' (the two differ at the ankles when \
             hip roll and knee are both bent)",
            if publish_description { t_description.as_str() } else { "`biped urdf`" }
        ));
    }

    let mut publish_throttle = Throttle::<1>::new(THROTTLE_PERIOD);
    if let Some(p) = &description {
        send(p, StringMsg { data: core.robot_description() }, &t_description, &mut publish_throttle, log);
    }
    if let Some(p) = &tf_static {
        send(p, core.static_transforms(Time::now()), &t_tf_static, &mut publish_throttle, log);
    }

    let log_ref: &Logger = log;
    let mut dds_died = false;
    let main_loop = async {
        let mut drop_throttle = Throttle::<NUM_REASONS>::new(THROTTLE_PERIOD);
        let mut read_throttle = Throttle::<3>::new(THROTTLE_PERIOD);
        let mut service_throttle = Throttle::<2>::new(THROTTLE_PERIOD);
        let mut rates_throttle = Throttle::<1>::new(THROTTLE_PERIOD);
        let mut first = true;
        let js_stream = js_sub.async_stream();
        let pf_stream = pf_server.receive_request_stream();
        let jt_stream = jt_server.receive_request_stream();
        let mut signals = signals.fuse();
        let mut watchdog = StreamExt::fuse(smol::Timer::interval(WATCHDOG_PERIOD));
        futures::pin_mut!(js_stream, pf_stream, jt_stream);
        loop {
            futures::select! {
                sample = js_stream.select_next_some() => match sample {
                    Ok((js, _info)) => match core.process(&js) {
                        Ok(out) => {
                            if first {
                                first = false;
                                log_ref.info(&format!(
                                    "first valid JointState (stamp {}.{:09}, {} velocities)",
                                    js.header.stamp.sec, js.header.stamp.nanosec,
                                    if js.velocity.is_empty() { "without" } else { "with" }
                                ));
                            }
                            let o = &outputs;
                            let th = &mut publish_throttle;
                            send_heard(&node, &o.link_poses, || out.link_poses.clone(), &t_link_poses, th, log_ref);
                            send_heard(&node, &o.com, || out.com.clone(), &t_com, th, log_ref);
                            if out.has_com_velocity {
                                send_heard(&node, &o.com_velocity, || out.com_velocity.clone(), &t_com_velocity, th, log_ref);
                            }
                            send_heard(&node, &o.pivot, || out.pivot.clone(), &t_pivot, th, log_ref);
                            send_heard(&node, &o.coordinates, || out.coordinates.clone(), &t_coordinates, th, log_ref);
                            if out.stamp_not_increasing {
                                if let Some(n) = rates_throttle.check(0, Instant::now()) {
                                    log_ref.warn(&format!(
                                        "JointState on {t_joint_states} without velocities and with a stamp ({}.{:09}) \
                                         not after the previous one: {t_com_velocity} and {t_rates} need velocities \
                                         or increasing stamps, none published for it{}",
                                        js.header.stamp.sec,
                                        js.header.stamp.nanosec,
                                        suppressed(n)
                                    ));
                                }
                            }
                            if out.has_rates {
                                send_heard(&node, &o.rates, || out.rates.clone(), &t_rates, th, log_ref);
                            }
                            if out.has_capture_point {
                                send_heard(&node, &o.capture_point, || out.capture_point.clone(), &t_capture, th, log_ref);
                            }
                            if let Some(mk) = &o.markers {
                                send_heard(&node, mk, || out.markers.clone(), &t_markers, th, log_ref);
                            }
                            if let Some(tf) = &o.tf {
                                send_heard(&node, tf, || out.tf.clone(), &t_tf, th, log_ref);
                            }
                        }
                        Err(rejected) => {
                            if let Some(n) = drop_throttle.check(rejected.reason as usize, Instant::now()) {
                                log_ref.warn(&format!("dropped a JointState on {t_joint_states}: {}{}", rejected.message, suppressed(n)));
                            }
                        }
                    },
                    Err(e) => {
                        if let Some(n) = read_throttle.check(0, Instant::now()) {
                            log_ref.warn(&format!("could not read a JointState on {t_joint_states}: {e}{}", suppressed(n)));
                        }
                    }
                },
                request = pf_stream.select_next_some() => match request {
                    Ok((id, req)) => {
                        let resp = core.pendulum_forces(&req);
                        if !resp.success {
                            if let Some(n) = service_throttle.check(0, Instant::now()) {
                                log_ref.warn(&format!("{s_pendulum}: {}{}", resp.message, suppressed(n)));
                            }
                        }
                        if let Err(e) = pf_server.async_send_response(id, resp).await {
                            log_ref.warn(&format!("{s_pendulum}: could not send the response: {e}"));
                        }
                    }
                    Err(e) => {
                        if let Some(n) = read_throttle.check(1, Instant::now()) {
                            log_ref.warn(&format!("{s_pendulum}: could not read a request: {e}{}", suppressed(n)));
                        }
                    }
                },
                request = jt_stream.select_next_some() => match request {
                    Ok((id, req)) => {
                        let resp = core.joint_torques(&req);
                        if !resp.success {
                            if let Some(n) = service_throttle.check(1, Instant::now()) {
                                log_ref.warn(&format!("{s_torques}: {}{}", resp.message, suppressed(n)));
                            }
                        }
                        if let Err(e) = jt_server.async_send_response(id, resp).await {
                            log_ref.warn(&format!("{s_torques}: could not send the response: {e}"));
                        }
                    }
                    Err(e) => {
                        if let Some(n) = read_throttle.check(2, Instant::now()) {
                            log_ref.warn(&format!("{s_torques}: could not read a request: {e}{}", suppressed(n)));
                        }
                    }
                },
                signal = signals.select_next_some() => {
                    let name = match signal {
                        Ok(async_signal::Signal::Term) => "SIGTERM",
                        Ok(async_signal::Signal::Int) => "SIGINT",
                        _ => "a signal",
                    };
                    log_ref.info(&format!("received {name}: shutting down"));
                    break;
                }
                _ = watchdog.select_next_some() => {
                    if let Some(missing) = missing_dds_thread() {
                        log_ref.error(&format!(
                            "the DDS '{missing}' thread has stopped (RustDDS ends it on a failed poll or a panic): \
                             the node can no longer receive or publish, \
                             exiting so that it can be restarted"
                        ));
                        dds_died = true;
                        break;
                    }
                }
            }
        }
    };
    smol::block_on(executor.run(main_loop.fuse()));
    node.stop_spinner();
    drop(executor);
    drop((js_sub, outputs, tf_static, description, pf_server, jt_server));
    drop(node);
    drop(context);
    if dds_died {
        return Err(format!("{STOPPED}: RustDDS's threads died (see the error above); restart the node"));
    }
    Ok(())
}

const WATCHDOG_PERIOD: Duration = Duration::from_secs(1);
/// Marks a failure after startup (the others are "cannot start").
const STOPPED: &str = "stopped";

/// RustDDS runs discovery and the participant's event loop on threads of their own; if
/// either has exited the node is deaf and mute while looking alive. Linux names them in
/// /proc; elsewhere nothing is checked.
fn missing_dds_thread() -> Option<&'static str> {
    let tasks = std::fs::read_dir("/proc/self/task").ok()?;
    let names: Vec<String> =
        tasks.flatten().filter_map(|t| std::fs::read_to_string(t.path().join("comm")).ok()).collect();
    ["RustDDS Partici", "RustDDS discove"].into_iter().find(|prefix| !names.iter().any(|n| n.starts_with(prefix)))
}
