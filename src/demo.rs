//! `biped_demo_gait`: a demonstration walking motion as live `sensor_msgs/JointState`, so
//! that biped_dynamics_node has plausible input without a robot. With `-p echo:=true` it
//! also prints what the node computes from it: the CoM, the pendulum coordinates and the
//! capture point, and, once a second, the joint torques from the node's
//! `~/joint_torques` service.
//!
//! With `use_sim_time` it stamps with /clock and walks on simulated time (nothing is
//! published before the first /clock).

use crate::app::{self, Program, Spin, Start};
use crate::clock::Clock;
use crate::endpoints::{best_effort_subscription, reliable_volatile, service_qos, suppressed, topic};
use crate::logging::Logger;
use crate::msgs::*;
use crate::params::{as_bool, as_double, as_string, load_robot, UnknownParameters, ParameterValue};
use crate::throttle::Throttle;
use biped_model::thesis::gait::{joint_state, GaitParams};
use biped_model::Model;
use futures::future::{Either, Fuse, FusedFuture};
use futures::{FutureExt, StreamExt};
use ros2_client::{Name, ServiceMapping, ServiceTypeName, Subscription};
use std::time::{Duration, Instant};

pub const PROGRAM: Program = Program { name: "biped_demo_gait", usage: USAGE };
/// How long a torque request may take before it is given up.
const CALL_TIMEOUT: Duration = Duration::from_secs(2);
const TORQUE_PERIOD: Duration = Duration::from_secs(1);

const USAGE: &str = "\
biped_demo_gait: a demonstration walking gait as sensor_msgs/JointState, to drive
biped_dynamics_node without a robot; with echo, prints what the node computes from it.

usage: biped_demo_gait [--ros-args [-r __ns:=/NS] [-p NAME:=VALUE] [--params-file FILE]
                       [--enclave /NAME] ... [--]]

publishes    joint_states           sensor_msgs/JointState (positions and velocities)
with echo    com, pendulum/coordinates, capture_point (subscribed, same namespace),
             <node_name>/joint_torques (called once a second with use_current_state)
parameters   config_file ('' = the embedded thesis robot: joint names), rate (100.0 Hz),
             period (1.2 s), hip_swing (0.35 rad), knee_bend (0.7 rad), sway (0.06 rad),
             duration (0 = until SIGINT/SIGTERM, s), echo (false), echo_period (0.5 s),
             node_name (biped_dynamics_node), use_sim_time (false; true: stamps and phase from /clock)
environment  ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE (LOCALHOST keeps DDS on 127.0.0.1);
             SROS2 (a build with --features security): ROS_SECURITY_ENABLE=true, ROS_SECURITY_KEYSTORE,
             ROS_SECURITY_ENCLAVE_OVERRIDE or --enclave, ROS_SECURITY_STRATEGY=Enforce (docs/security.md)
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
    fn from_values(values: &[(String, ParameterValue)]) -> Result<(DemoParams, Vec<String>), String> {
        let mut p = DemoParams::default();
        let mut warnings = Vec::new();
        let mut unknown = UnknownParameters::default();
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
                other => unknown.add(other),
            }
        }
        warnings.extend(unknown.warning(&PARAMETER_NAMES));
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

    fn declared(&self) -> Vec<(&'static str, ParameterValue)> {
        vec![
            ("config_file", ParameterValue::String(self.config_file.clone())),
            ("rate", ParameterValue::Double(self.rate)),
            ("period", ParameterValue::Double(self.gait.period)),
            ("hip_swing", ParameterValue::Double(self.gait.hip_swing)),
            ("knee_bend", ParameterValue::Double(self.gait.knee_bend)),
            ("sway", ParameterValue::Double(self.gait.sway)),
            ("duration", ParameterValue::Double(self.duration)),
            ("echo", ParameterValue::Boolean(self.echo)),
            ("echo_period", ParameterValue::Double(self.echo_period)),
            ("node_name", ParameterValue::String(self.node_name.clone())),
            ("use_sim_time", ParameterValue::Boolean(self.use_sim_time)),
        ]
    }
}

/// The demo's whole life; returns the exit status.
pub fn main(argv: &[String]) -> i32 {
    app::main(&PROGRAM, argv, plan, serve)
}

fn plan(start: &Start) -> Result<((DemoParams, Model, String), Vec<String>), String> {
    let (params, warnings) = DemoParams::from_values(&start.values)?;
    let (model, model_source) = load_robot(&params.config_file)?;
    Ok(((params, model, model_source), warnings))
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

fn serve(
    start: Start,
    (params, model, model_source): (DemoParams, Model, String),
    signals: async_signal::Signals,
    log: &mut Logger,
) -> Result<(), String> {
    let resolver = &start.resolver;
    let r = |n: &str| resolver.resolve(n);
    let t_joint_states = r("joint_states")?;
    let t_com = r("com")?;
    let t_coordinates = r("pendulum/coordinates")?;
    let t_capture = r("capture_point")?;
    let s_torques = r(&format!("{}/joint_torques", params.node_name.trim().trim_end_matches('/')))
        .map_err(|e| format!("parameter 'node_name': {e}"))?;

    let clock = Clock::new(params.use_sim_time);
    let (context, mut node, joined, parameters) = app::join(log, &start, params.declared())?;
    let (domain, range) = (joined.domain, joined.range);

    // As rclpy's default publisher: reliable, volatile, keep last 10.
    let js_qos = reliable_volatile(10);
    let js_topic = topic(&node, &t_joint_states, "sensor_msgs", "JointState", &js_qos)?;
    let js_pub = node
        .create_publisher::<JointState>(&js_topic, Some(js_qos))
        .map_err(|e| format!("publisher on '{t_joint_states}': {e}"))?;

    let echo = params.echo;
    let com_sub: Option<Subscription<InPointStamped>> =
        if echo { Some(best_effort_subscription(&mut node, &t_com, "geometry_msgs", "PointStamped", 10)?) } else { None };
    let coord_sub: Option<Subscription<InVector3Stamped>> =
        if echo { Some(best_effort_subscription(&mut node, &t_coordinates, "geometry_msgs", "Vector3Stamped", 10)?) } else { None };
    let capture_sub: Option<Subscription<InPointStamped>> =
        if echo { Some(best_effort_subscription(&mut node, &t_capture, "geometry_msgs", "PointStamped", 10)?) } else { None };
    let client = if echo {
        let name = Name::parse(&s_torques).map_err(|e| format!("service name '{s_torques}': {e}"))?;
        Some(
            node.create_client::<JointTorquesRequest, JointTorquesResponse>(
                ServiceMapping::Enhanced,
                &name,
                &ServiceTypeName::new("biped_dynamics_interfaces", "JointTorques"),
                service_qos(),
                service_qos(),
            )
            .map_err(|e| format!("service client '{s_torques}': {e}"))?,
        )
    } else {
        None
    };

    let clock_sub = app::clock_input(&mut node, &clock)?;
    let spin = Spin::start(&mut node, PROGRAM.name, parameters)?;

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
    let started = Instant::now();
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
        let com_stream = app::stream_of(&com_sub);
        let coord_stream = app::stream_of(&coord_sub);
        let capture_stream = app::stream_of(&capture_sub);
        let clock_stream = app::stream_of(&clock_sub);
        // Resolves once the node's service is matched (never without echo).
        let ready = match &client {
            Some(c) => Either::Left(c.wait_for_service(node_ref)),
            None => Either::Right(futures::future::pending()),
        }
        .fuse();
        let call = Fuse::terminated();
        futures::pin_mut!(com_stream, coord_stream, capture_stream, clock_stream, ready, call);
        // With use_sim_time the gait's phase runs on simulated time from the first /clock.
        let mut sim_start: Option<Time> = None;
        let mut service_ready_at: Option<Instant> = None;
        let mut latest = Latest::default();
        loop {
            futures::select! {
                m = clock_stream.select_next_some() => if let Ok((m, _)) = m {
                    if clock.set(m.clock) {
                        sim_start = Some(m.clock);
                    }
                },
                _ = tick.select_next_some() => {
                    let t = match sim_start {
                        Some(t0) => (clock.now().to_nanos() - t0.to_nanos()) as f64 * 1e-9,
                        None if clock.is_simulated() => continue,
                        None => started.elapsed().as_secs_f64(),
                    };
                    if params.duration > 0.0 && t >= params.duration {
                        log_ref.info(&format!("duration of {} s reached: stopping", params.duration));
                        break;
                    }
                    let (q, qd) = joint_state(&params.gait, t);
                    js.header.stamp = clock.now();
                    js.position.clear();
                    js.position.extend_from_slice(&q.0);
                    js.velocity.clear();
                    js.velocity.extend_from_slice(&qd.0);
                    match js_pub.publish(js.clone()) {
                        Ok(()) => sent += 1,
                        Err(e) => {
                            if let Some(n) = publish_throttle.check(0, Instant::now()) {
                                log_ref.warn(&format!("could not publish on {t_joint_states}: {e}{}", suppressed(n)));
                            }
                        }
                    }
                }
                m = com_stream.select_next_some() => if let Ok((m, _)) = m { latest.com = Some(m.point) },
                m = coord_stream.select_next_some() => if let Ok((m, _)) = m { latest.coordinates = Some(m.vector) },
                m = capture_stream.select_next_some() => if let Ok((m, _)) = m { latest.capture = Some(m.point) },
                _ = echo_tick.select_next_some() => if echo {
                    println!("{}", echo_line(started.elapsed().as_secs_f64(), &latest, &t_com));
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
                                started.elapsed().as_secs_f64()
                            );
                        }
                    }
                }
                result = call => {
                    let t = started.elapsed().as_secs_f64();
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
                    log_ref.info(&format!("received {}: shutting down", app::signal_name(&signal)));
                    break;
                }
            }
        }
    };
    spin.run_until(&node, main_loop.fuse());
    log.info(&format!("published {sent} JointStates in {:.2} s", started.elapsed().as_secs_f64()));
    drop((js_pub, com_sub, coord_sub, capture_sub, client, clock_sub));
    drop(node);
    drop(context);
    Ok(())
}

#[cfg(test)]
mod demo_tests {
    use super::*;

    use crate::params::parse_override;

    fn values(v: &[(&str, &str)]) -> Vec<(String, ParameterValue)> {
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
