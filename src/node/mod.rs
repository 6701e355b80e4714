//! `biped_dynamics_node`: the ROS 2 face of the model.
//!
//! Subscribes `joint_states` (sensor_msgs/JointState, best-effort reader: matches reliable
//! and best-effort publishers) and publishes, stamped with each input's stamp, the link
//! poses, the whole-body CoM and its velocity, the inverted-pendulum pivot, coordinates
//! and rates, the capture point, RViz markers, TF (`/tf`, and `/tf_static` once,
//! transient-local) and the URDF on `robot_description` (once, transient-local). Offers the services
//! `~/pendulum_forces` and `~/joint_torques`, and the usual parameter services.
//!
//! This file wires the parts to ros2-client; the DDS-free work is in `settings`, `input`,
//! `outputs`, `markers` and `services`, the plumbing both programs share in [`crate::app`].

pub mod input;
pub mod markers;
pub mod outputs;
pub mod publishers;
pub mod services;
pub mod settings;

use crate::app::{self, Program, Spin, Start, STOPPED};
use crate::clock::Clock;
use crate::endpoints::{send, service_qos, suppressed, topic};
use crate::logging::Logger;
use crate::msgs::*;
use crate::throttle::Throttle;
use futures::{FutureExt, StreamExt};
use input::NUM_REASONS;
use outputs::Core;
use publishers::{Names, Publishers};
use ros2_client::qos::{History, Reliability};
use ros2_client::{Name, QosProfile, ServiceMapping, ServiceTypeName};
use settings::{NodeParams, Settings};
use std::time::{Duration, Instant};

const THROTTLE_PERIOD: Duration = Duration::from_secs(2);
const WATCHDOG_PERIOD: Duration = Duration::from_secs(1);

pub const PROGRAM: Program = Program { name: "biped_dynamics_node", usage: USAGE };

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
             publish_tf (true), publish_robot_description (true), publish_markers (true),
             use_sim_time (false; true: /tf_static stamped with /clock)
environment  ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE (LOCALHOST keeps DDS on 127.0.0.1);
             no DDS security: --enclave and ROS_SECURITY_ENABLE=true are refused
";

/// The node's whole life; returns the exit status.
pub fn main(argv: &[String]) -> i32 {
    app::main(&PROGRAM, argv, plan, serve)
}

fn plan(start: &Start) -> Result<((NodeParams, Settings), Vec<String>), String> {
    let (params, warnings) = NodeParams::from_values(&start.values)?;
    let settings = Settings::from_params(&params)?;
    Ok(((params, settings), warnings))
}

fn serve(
    start: Start,
    (params, settings): (NodeParams, Settings),
    signals: async_signal::Signals,
    log: &mut Logger,
) -> Result<(), String> {
    let n = Names::resolve(&start.resolver)?;
    let Names {
        joint_states: t_joint_states,
        link_poses: t_link_poses,
        com: t_com,
        com_velocity: t_com_velocity,
        pivot: t_pivot,
        coordinates: t_coordinates,
        rates: t_rates,
        capture_point: t_capture,
        markers: t_markers,
        robot_description: t_description,
        tf: t_tf,
        tf_static: t_tf_static,
        pendulum_forces: s_pendulum,
        joint_torques: s_torques,
    } = &n;
    let resolver = &start.resolver;
    let publish_tf = settings.publish_tf;
    let publish_markers = settings.publish_markers;
    let publish_description = settings.publish_robot_description;
    let robot = settings.model.description.name.clone();
    let source = settings.model_source.clone();
    let convention = settings.model.convention.name();
    let mut core = Core::new(settings)?;

    let clock = Clock::new(params.use_sim_time);
    let (context, mut node, joined) = app::join(log, &start, params.declared())?;
    let (domain, range) = (joined.domain, joined.range);

    // Input: a best-effort reader matches both reliable and best-effort writers.
    let js_qos = QosProfile::subscription_default()
        .reliability(Reliability::BestEffort)
        .history(History::KeepLast { depth: 10 });
    let js_topic = topic(&node, &t_joint_states, "sensor_msgs", "JointState", &js_qos)?;
    let js_sub = node
        .create_subscription::<JointState>(&js_topic, Some(js_qos))
        .map_err(|e| format!("subscription on '{t_joint_states}': {e}"))?;

    let publishers = Publishers::create(&mut node, &n, core.settings())?;

    // Services, mapped as rmw_fastrtps does (Enhanced).
    let service_name = |s: &str| Name::parse(s).map_err(|e| format!("service name '{s}': {e}"));
    let pf_server = node
        .create_server::<PendulumForcesRequest, PendulumForcesResponse>(
            ServiceMapping::Enhanced,
            &service_name(&s_pendulum)?,
            &ServiceTypeName::new("biped_dynamics_interfaces", "PendulumForces"),
            service_qos(),
            service_qos(),
        )
        .map_err(|e| format!("service '{s_pendulum}': {e}"))?;
    let jt_server = node
        .create_server::<JointTorquesRequest, JointTorquesResponse>(
            ServiceMapping::Enhanced,
            &service_name(&s_torques)?,
            &ServiceTypeName::new("biped_dynamics_interfaces", "JointTorques"),
            service_qos(),
            service_qos(),
        )
        .map_err(|e| format!("service '{s_torques}': {e}"))?;

    let clock_sub = app::clock_input(&mut node, &clock)?;
    let spin = Spin::start(&mut node, PROGRAM.name)?;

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
    if let Some(p) = &publishers.robot_description {
        send(p, StringMsg { data: core.robot_description() }, &t_description, &mut publish_throttle, log);
    }
    // With use_sim_time the fixed frames wait for the first /clock: stamped at zero they
    // would be older than any simulated lookup.
    if clock.is_simulated() {
        log.info("use_sim_time: stamping with /clock; /tf_static is published when the first /clock arrives");
    } else if let Some(p) = &publishers.tf_static {
        send(p, core.static_transforms(clock.now()), &t_tf_static, &mut publish_throttle, log);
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
        let clock_stream = app::stream_of(&clock_sub);
        let mut signals = signals.fuse();
        let mut watchdog = StreamExt::fuse(smol::Timer::interval(WATCHDOG_PERIOD));
        futures::pin_mut!(js_stream, pf_stream, jt_stream, clock_stream);
        loop {
            futures::select! {
                sample = js_stream.select_next_some() => match sample {
                    Ok((js, _info)) => match core.process(&js) {
                        Ok(out) => {
                            if first {
                                first = false;
                                log_ref.info(&format!(
                                    "first valid JointState (stamp {}, {} velocities)",
                                    stamp_text(js.header.stamp),
                                    if js.velocity.is_empty() { "without" } else { "with" }
                                ));
                            }
                            publishers.publish(&node, out, &n, &mut publish_throttle, log_ref);
                            if out.stamp_not_increasing {
                                if let Some(n) = rates_throttle.check(0, Instant::now()) {
                                    log_ref.warn(&format!(
                                        "JointState on {t_joint_states} without velocities and with a stamp ({}) \
                                         not after the previous one: {t_com_velocity} and {t_rates} need velocities \
                                         or increasing stamps, none published for it{}",
                                        stamp_text(js.header.stamp),
                                        suppressed(n)
                                    ));
                                }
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
                m = clock_stream.select_next_some() => if let Ok((m, _)) = m {
                    if clock.set(m.clock) {
                        if let Some(p) = &publishers.tf_static {
                            send(p, core.static_transforms(clock.now()), &t_tf_static, &mut publish_throttle, log_ref);
                        }
                    }
                },
                signal = signals.select_next_some() => {
                    log_ref.info(&format!("received {}: shutting down", app::signal_name(&signal)));
                    break;
                }
                _ = watchdog.select_next_some() => {
                    if let Some(missing) = app::missing_dds_thread() {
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
    spin.run_until(&node, main_loop.fuse());
    drop((js_sub, publishers, pf_server, jt_server, clock_sub));
    drop(node);
    drop(context);
    if dds_died {
        return Err(format!("{STOPPED}: RustDDS's threads died (see the error above); restart the node"));
    }
    Ok(())
}

/// `sec.nanosec` of a stamp, as rcl prints one.
fn stamp_text(t: Time) -> String {
    let n = t.to_nanos();
    format!("{}.{:09}", n.div_euclid(1_000_000_000), n.rem_euclid(1_000_000_000))
}
