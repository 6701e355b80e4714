//! `biped_demo_gait`: a demonstration walking motion as live `sensor_msgs/JointState`, so
//! that biped_dynamics_node has plausible input without a robot. With `-p echo:=true` it
//! also prints what the node computes from it: the CoM, the pendulum coordinates and the
//! capture point, and, once a second, the joint torques from the node's
//! `~/joint_torques` service.
//!
//! It shares the node's command-line, parameter, name-resolution, logging and message
//! modules (src/bin/biped_dynamics_node/).

#[path = "biped_dynamics_node/args.rs"]
mod args;
#[path = "biped_dynamics_node/environment.rs"]
mod environment;
#[path = "biped_dynamics_node/logger.rs"]
mod logger;
#[allow(dead_code)]
#[path = "biped_dynamics_node/msgs.rs"]
mod msgs;
#[path = "biped_dynamics_node/names.rs"]
mod names;
#[allow(dead_code)]
#[path = "biped_dynamics_node/params.rs"]
mod params;
#[path = "biped_dynamics_node/throttle.rs"]
mod throttle;

use crate::args::{CommandLine, LogLevel, ParamSource};
use crate::logger::{format_line, logger_name, Logger};
use crate::msgs::*;
use crate::names::Resolver;
use crate::params::{as_bool, as_double, as_string, params_from_file, parse_override, ParamValue};
use crate::throttle::Throttle;
use biped_model::gait::{joint_state, GaitParams};
use biped_model::Model;
use futures::future::{Either, Fuse, FusedFuture};
use futures::{FutureExt, StreamExt};
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::{
    MessageTypeName, Name, Node, QosProfile, ServiceMapping, ServiceTypeName,
    Subscription,
};
use std::time::{Duration, Instant};

const DEFAULT_NODE_NAME: &str = "biped_demo_gait";
/// How long a torque request may take before it is given up.
const CALL_TIMEOUT: Duration = Duration::from_secs(2);
const TORQUE_PERIOD: Duration = Duration::from_secs(1);

const USAGE: &str = "\
biped_demo_gait: a demonstration walking gait as sensor_msgs/JointState, to drive
biped_dynamics_node without a robot; with echo, prints what the node computes from it.

usage: biped_demo_gait [--ros-args [-r __ns:=/NS] [-p NAME:=VALUE] [--params-file FILE] ... [--]]

publishes    joint_states           sensor_msgs/JointState (positions and velocities)
with echo    com, pendulum/coordinates, capture_point (subscribed, same namespace),
             <node_name>/joint_torques (called once a second with use_current_state)
parameters   config_file ('' = the embedded thesis robot: joint names), rate (100.0 Hz),
             period (1.2 s), hip_swing (0.35 rad), knee_bend (0.7 rad), sway (0.06 rad),
             duration (0 = until SIGINT/SIGTERM, s), echo (false), echo_period (0.5 s),
             node_name (biped_dynamics_node)
environment  ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE (LOCALHOST keeps DDS on 127.0.0.1)
";

const PARAMETER_NAMES: [&str; 11] = [
    "config_file",
    "rate",
    "period",
    "hip_swing",
    "knee_bend",
    "sway",
    "duration",
    "echo",
    "echo_period",
    "node_name",
    "use_sim_time",
];

#[derive(Clone, Debug, PartialEq)]
struct DemoParams {
    config_file: String,
    rate: f64,
    gait: GaitParams,
    duration: f64,
    echo: bool,
    echo_period: f64,
    node_name: String,
    use_sim_time: bool,
}

impl Default for DemoParams {
    fn default() -> Self {
        DemoParams {
            config_file: String::new(),
            rate: 100.0,
            gait: GaitParams::default(),
            duration: 0.0,
            echo: false,
            echo_period: 0.5,
            node_name: "biped_dynamics_node".into(),
            use_sim_time: false,
        }
    }
}

impl DemoParams {
    fn from_values(values: &[(String, ParamValue)]) -> Result<(DemoParams, Vec<String>), String> {
        let mut p = DemoParams::default();
        let mut warnings = Vec::new();
        for (name, v) in values {
            match name.as_str() {
                "config_file" => p.config_file = as_string(name, v)?,
                "rate" => p.rate = as_double(name, v)?,
                "period" => p.gait.period = as_double(name, v)?,
                "hip_swing" => p.gait.hip_swing = as_double(name, v)?,
                "knee_bend" => p.gait.knee_bend = as_double(name, v)?,
                "sway" => p.gait.sway = as_double(name, v)?,
                "duration" => p.duration = as_double(name, v)?,
                "echo" => p.echo = as_bool(name, v)?,
                "echo_period" => p.echo_period = as_double(name, v)?,
                "node_name" => p.node_name = as_string(name, v)?,
                "use_sim_time" => p.use_sim_time = as_bool(name, v)?,
                other => {
                    let w = format!("ignoring unknown parameter '{other}' (known: {})", PARAMETER_NAMES.join(", "));
                    if !warnings.contains(&w) {
                        warnings.push(w);
                    }
                }
            }
        }
        let positive = |name: &str, v: f64, what: &str| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("parameter '{name}' must be a positive number of {what}, got {v}"))
            }
        };
        positive("rate", p.rate, "Hz")?;
        if p.rate > 10_000.0 {
            return Err(format!("parameter 'rate' must be at most 10000 Hz, got {}", p.rate));
        }
        positive("period", p.gait.period, "seconds")?;
        positive("echo_period", p.echo_period, "seconds")?;
        for (name, v) in [("hip_swing", p.gait.hip_swing), ("knee_bend", p.gait.knee_bend), ("sway", p.gait.sway)] {
            if !v.is_finite() {
                return Err(format!("parameter '{name}' must be a finite angle in radians, got {v}"));
            }
        }
        if !(p.duration.is_finite() && p.duration >= 0.0) {
            return Err(format!(
                "parameter 'duration' must be 0 (run until SIGINT/SIGTERM) or a positive number of seconds, got {}",
                p.duration
            ));
        }
        if p.node_name.trim().is_empty() {
            return Err(
                "parameter 'node_name' must name the biped_dynamics_node to call (e.g. biped_dynamics_node)".into()
            );
        }
        Ok((p, warnings))
    }

    fn declared(&self) -> Vec<(&'static str, ParamValue)> {
        vec![
            ("config_file", ParamValue::Str(self.config_file.clone())),
            ("rate", ParamValue::Double(self.rate)),
            ("period", ParamValue::Double(self.gait.period)),
            ("hip_swing", ParamValue::Double(self.gait.hip_swing)),
            ("knee_bend", ParamValue::Double(self.gait.knee_bend)),
            ("sway", ParamValue::Double(self.gait.sway)),
            ("duration", ParamValue::Double(self.duration)),
            ("echo", ParamValue::Bool(self.echo)),
            ("echo_period", ParamValue::Double(self.echo_period)),
            ("node_name", ParamValue::Str(self.node_name.clone())),
            ("use_sim_time", ParamValue::Bool(self.use_sim_time)),
        ]
    }
}

/// Everything decided before any DDS entity exists.
struct Plan {
    cl: CommandLine,
    node_name: String,
    namespace: String,
    resolver: Resolver,
    params: DemoParams,
    warnings: Vec<String>,
    model: Model,
    model_source: String,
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
    let (params, warnings) = DemoParams::from_values(&values)?;
    let (model, model_source) = params::load_robot(&params.config_file)?;
    Ok(Plan { cl, node_name, namespace, resolver, params, warnings, model, model_source })
}

fn main() {
    let argv: Vec<String> = std::env::args_os().map(|a| a.to_string_lossy().into_owned()).collect();
    std::process::exit(run(&argv));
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
    let mut log = Logger::new(log_name, level, plan.cl.stdout_logs);
    if let Some(w) = logger::init_library_logging() {
        log.warn(&w);
    }
    for w in &plan.warnings {
        log.warn(w);
    }
    match serve(plan, signals, &mut log) {
        Ok(()) => 0,
        Err(e) => {
            log.log(LogLevel::Fatal, &format!("cannot start: {e}"));
            1
        }
    }
}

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

fn subscription<M: 'static>(
    node: &mut Node,
    resolved: &str,
    package: &str,
    ty: &str,
) -> Result<Subscription<M>, String> {
    // Best effort: never slows the node's reliable writers down.
    let qos = QosProfile::subscription_default()
        .reliability(Reliability::BestEffort)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 });
    let t = topic(node, resolved, package, ty, &qos)?;
    node.create_subscription::<M>(&t, Some(qos)).map_err(|e| format!("subscription on '{resolved}': {e}"))
}

/// The echo mode's state: the latest outputs of the node.
#[derive(Default)]
struct Latest {
    com: Option<Point>,
    coordinates: Option<Vector3>,
    capture: Option<Point>,
}

fn triple(x: f64, y: f64, z: f64) -> String {
    format!("({x:6.3},{y:6.3},{z:6.3})")
}

fn echo_line(t: f64, l: &Latest, t_com: &str) -> String {
    let Some(c) = &l.com else {
        return format!("t={t:.2}s  waiting for the node's outputs on {t_com} (is biped_dynamics_node running?)");
    };
    let mut s = format!("t={t:.2}s  com={}", triple(c.x, c.y, c.z));
    match &l.coordinates {
        Some(v) => s += &format!("  alpha={:.3} phi={:.3} l={:.3}", v.x, v.y, v.z),
        None => s += "  alpha=? phi=? l=?",
    }
    match &l.capture {
        Some(p) => s += &format!("  capture={}", triple(p.x, p.y, p.z)),
        None => s += "  capture=?",
    }
    s
}

fn torque_line(t: f64, r: &JointTorquesResponse) -> String {
    if !r.success {
        return format!("t={t:.2}s  torques: not available: {}", r.message);
    }
    let parts: Vec<String> = r.name.iter().zip(&r.effort).map(|(n, e)| format!("{n}={e:.3}")).collect();
    format!("t={t:.2}s  torques [N m]  {}", parts.join(" "))
}

fn serve(plan: Plan, signals: async_signal::Signals, log: &mut Logger) -> Result<(), String> {
    let Plan { cl, node_name, namespace, resolver, params, warnings: _, model, model_source } = plan;
    let r = |n: &str| resolver.resolve(n);
    let t_joint_states = r("joint_states")?;
    let t_com = r("com")?;
    let t_coordinates = r("pendulum/coordinates")?;
    let t_capture = r("capture_point")?;
    let s_torques = r(&format!("{}/joint_torques", params.node_name.trim().trim_end_matches('/')))
        .map_err(|e| format!("parameter 'node_name': {e}"))?;

    let (context, mut node, joined) = environment::join(log, &namespace, &node_name, cl.rosout, params.declared())?;
    let (domain, range) = (joined.domain, joined.range);

    // As rclpy's default publisher: reliable, volatile, keep last 10.
    let js_qos = QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Fail)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 });
    let js_topic = topic(&node, &t_joint_states, "sensor_msgs", "JointState", &js_qos)?;
    let js_pub = node
        .create_publisher::<JointState>(&js_topic, Some(js_qos))
        .map_err(|e| format!("publisher on '{t_joint_states}': {e}"))?;

    let echo = params.echo;
    let com_sub: Option<Subscription<InPointStamped>> =
        if echo { Some(subscription(&mut node, &t_com, "geometry_msgs", "PointStamped")?) } else { None };
    let coord_sub: Option<Subscription<InVector3Stamped>> =
        if echo { Some(subscription(&mut node, &t_coordinates, "geometry_msgs", "Vector3Stamped")?) } else { None };
    let capture_sub: Option<Subscription<InPointStamped>> =
        if echo { Some(subscription(&mut node, &t_capture, "geometry_msgs", "PointStamped")?) } else { None };
    let client = if echo {
        let service_qos = QosProfile::publisher_default()
            .reliability_reliable(WhenFull::DEFAULT)
            .durability(Durability::Volatile)
            .history(History::KeepLast { depth: 10 });
        let name = Name::parse(&s_torques).map_err(|e| format!("service name '{s_torques}': {e}"))?;
        Some(
            node.create_client::<JointTorquesRequest, JointTorquesResponse>(
                ServiceMapping::Enhanced,
                &name,
                &ServiceTypeName::new("biped_dynamics_interfaces", "JointTorques"),
                service_qos.clone(),
                service_qos,
            )
            .map_err(|e| format!("service client '{s_torques}': {e}"))?,
        )
    } else {
        None
    };

    let executor = smol::Executor::new();
    let spinner = node.spinner().map_err(|e| format!("cannot start the node's spinner: {e}"))?;
    executor
        .spawn(async move {
            if let Err(e) = spinner.spin().await {
                eprintln!("{}", format_line(LogLevel::Error, DEFAULT_NODE_NAME, &format!("node spinner stopped: {e}")));
            }
        })
        .detach();

    let g = &params.gait;
    log.info(&format!(
        "started {} on ROS domain {domain} (discovery {range}): publishing {t_joint_states} at {} Hz for robot '{}' \
         from {model_source} ({} joints [{}]), gait period {} s, hip_swing {} rad, knee_bend {} rad, sway {} rad, {}{}",
        resolver.node_fqn(),
        params.rate,
        model.description.name,
        model.joint_names().len(),
        model.joint_names().join(", "),
        g.period,
        g.hip_swing,
        g.knee_bend,
        g.sway,
        if params.duration > 0.0 { format!("for {} s", params.duration) } else { "until SIGINT/SIGTERM".into() },
        if echo {
            format!("; echo every {} s of {t_com}, {t_coordinates}, {t_capture} and {s_torques}", params.echo_period)
        } else {
            String::new()
        },
    ));

    let mut js = JointState { name: model.joint_names().to_vec(), ..JointState::default() };
    let start = Instant::now();
    let mut sent: u64 = 0;
    let mut publish_throttle = Throttle::<1>::new(Duration::from_secs(2));
    let mut torque_throttle = Throttle::<1>::new(Duration::from_secs(5));
    let log_ref: &Logger = log;
    let node_ref = &node;
    let main_loop = async {
        let mut tick = StreamExt::fuse(smol::Timer::interval(Duration::from_secs_f64(1.0 / params.rate)));
        let mut echo_tick = StreamExt::fuse(smol::Timer::interval(Duration::from_secs_f64(params.echo_period)));
        let mut torque_tick = StreamExt::fuse(smol::Timer::interval(TORQUE_PERIOD));
        let mut signals = signals.fuse();
        fn stream<M: serde::de::DeserializeOwned + 'static>(
            s: &Option<Subscription<M>>,
        ) -> impl futures::stream::FusedStream<Item = ros2_client::ReadResult<(M, ros2_client::MessageInfo)>> + '_
        {
            match s {
                Some(s) => Either::Left(s.async_stream()),
                None => Either::Right(futures::stream::pending()),
            }
        }
        let com_stream = stream(&com_sub);
        let coord_stream = stream(&coord_sub);
        let capture_stream = stream(&capture_sub);
        // Resolves once the node's service is matched (never without echo).
        let ready = match &client {
            Some(c) => Either::Left(c.wait_for_service(node_ref)),
            None => Either::Right(futures::future::pending()),
        }
        .fuse();
        let call = Fuse::terminated();
        futures::pin_mut!(com_stream, coord_stream, capture_stream, ready, call);
        let mut service_ready_at: Option<Instant> = None;
        let mut latest = Latest::default();
        loop {
            futures::select! {
                _ = tick.select_next_some() => {
                    let t = start.elapsed().as_secs_f64();
                    if params.duration > 0.0 && t >= params.duration {
                        log_ref.info(&format!("duration of {} s reached: stopping", params.duration));
                        break;
                    }
                    let (q, qd) = joint_state(&params.gait, t);
                    js.header.stamp = Time::now();
                    js.position.clear();
                    js.position.extend_from_slice(&q.0);
                    js.velocity.clear();
                    js.velocity.extend_from_slice(&qd.0);
                    match js_pub.publish(js.clone()) {
                        Ok(()) => sent += 1,
                        Err(e) => {
                            if let Some(n) = publish_throttle.check(0, Instant::now()) {
                                let more = if n > 0 { format!(" ({n} similar messages suppressed)") } else { String::new() };
                                log_ref.warn(&format!("could not publish on {t_joint_states}: {e}{more}"));
                            }
                        }
                    }
                }
                m = com_stream.select_next_some() => if let Ok((m, _)) = m { latest.com = Some(m.point) },
                m = coord_stream.select_next_some() => if let Ok((m, _)) = m { latest.coordinates = Some(m.vector) },
                m = capture_stream.select_next_some() => if let Ok((m, _)) = m { latest.capture = Some(m.point) },
                _ = echo_tick.select_next_some() => if echo {
                    println!("{}", echo_line(start.elapsed().as_secs_f64(), &latest, &t_com));
                },
                _ = ready => {
                    // A request sent the instant the server is matched can reach it before
                    // it knows our writer: give discovery a moment.
                    service_ready_at = Some(Instant::now() + Duration::from_millis(300));
                }
                _ = torque_tick.select_next_some() => {
                    if let (Some(c), Some(at)) = (&client, service_ready_at) {
                        if Instant::now() >= at && call.is_terminated() {
                            let req = JointTorquesRequest { use_current_state: true, ..Default::default() };
                            call.set(async move {
                                futures::select! {
                                    r = c.async_call_service(req).fuse() => Some(r.map_err(|e| format!("{e:?}"))),
                                    _ = FutureExt::fuse(smol::Timer::after(CALL_TIMEOUT)) => None,
                                }
                            }.fuse());
                        }
                    } else if client.is_some() && service_ready_at.is_none() {
                        if let Some(_n) = torque_throttle.check(0, Instant::now()) {
                            println!(
                                "t={:.2}s  torques: waiting for the service {s_torques} (is biped_dynamics_node running \
                                 in this namespace? parameter node_name)",
                                start.elapsed().as_secs_f64()
                            );
                        }
                    }
                }
                result = call => {
                    let t = start.elapsed().as_secs_f64();
                    match result {
                        Some(Ok(resp)) => println!("{}", torque_line(t, &resp)),
                        Some(Err(e)) => log_ref.warn(&format!("{s_torques}: the call failed: {e}")),
                        None => {
                            if let Some(_n) = torque_throttle.check(0, Instant::now()) {
                                println!("t={t:.2}s  torques: no answer from {s_torques} within {} s", CALL_TIMEOUT.as_secs());
                            }
                        }
                    }
                }
                signal = signals.select_next_some() => {
                    let name = match signal {
                        Ok(async_signal::Signal::Term) => "SIGTERM",
                        Ok(async_signal::Signal::Int) => "SIGINT",
                        _ => "a signal",
                    };
                    log_ref.info(&format!("received {name}: shutting down"));
                    break;
                }
            }
        }
    };
    smol::block_on(executor.run(main_loop.fuse()));
    log.info(&format!("published {sent} JointStates in {:.2} s", start.elapsed().as_secs_f64()));
    node.stop_spinner();
    drop(executor);
    drop((js_pub, com_sub, coord_sub, capture_sub, client));
    drop(node);
    drop(context);
    Ok(())
}

#[cfg(test)]
mod demo_tests {
    use super::*;

    fn values(v: &[(&str, &str)]) -> Vec<(String, ParamValue)> {
        v.iter().map(|(n, t)| (n.to_string(), parse_override(n, t).unwrap())).collect()
    }

    #[test]
    fn parameters() {
        let (p, w) = DemoParams::from_values(&[]).unwrap();
        assert_eq!(p, DemoParams::default());
        assert!(w.is_empty());
        let (p, w) = DemoParams::from_values(&values(&[
            ("rate", "50"),
            ("period", "2.0"),
            ("hip_swing", "0.2"),
            ("echo", "true"),
            ("bogus", "1"),
        ]))
        .unwrap();
        assert_eq!(p.rate, 50.0);
        assert_eq!(p.gait.period, 2.0);
        assert_eq!(p.gait.hip_swing, 0.2);
        assert!(p.echo);
        assert_eq!(w.len(), 1);
        assert_eq!(p.declared().len(), PARAMETER_NAMES.len());
        for (bad, needle) in [
            (("rate", "-1"), "rate"),
            (("rate", "0"), "rate"),
            (("rate", "fast"), "must be a number"),
            (("period", "0"), "period"),
            (("echo_period", "-0.5"), "echo_period"),
            (("duration", "-1"), "duration"),
            (("echo", "yes"), "bool"),
            (("node_name", "''"), "node_name"),
        ] {
            let e = DemoParams::from_values(&values(&[bad])).unwrap_err();
            assert!(e.contains(needle), "{bad:?}: {e}");
        }
    }

    #[test]
    fn echo_and_torque_lines() {
        let l = Latest {
            com: Some(Point { x: 0.012, y: 0.041, z: -1.998 }),
            coordinates: Some(Vector3 { x: 0.31, y: 1.52, z: 2.41 }),
            capture: None,
        };
        assert_eq!(
            echo_line(3.5, &l, "/com"),
            "t=3.50s  com=( 0.012, 0.041,-1.998)  alpha=0.310 phi=1.520 l=2.410  capture=?"
        );
        assert!(echo_line(0.5, &Latest::default(), "/com").contains("waiting"));
        let r = JointTorquesResponse {
            name: vec!["a".into(), "b".into()],
            effort: vec![1.0, -2.5],
            success: true,
            ..Default::default()
        };
        assert_eq!(torque_line(1.0, &r), "t=1.00s  torques [N m]  a=1.000 b=-2.500");
    }
}
