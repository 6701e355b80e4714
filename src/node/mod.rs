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
//! The inputs are handled on RustDDS's event-loop thread ([`hot`]); services, parameters,
//! /clock, signals and the watchdog run on the main thread's executor.

pub mod any;
pub mod gravity;
pub mod hot;
pub mod input;
pub mod markers;
pub mod offline;
pub mod outputs;
pub mod publishers;
pub mod services;
pub mod settings;

use crate::app::{self, Program, Spin, Start, STOPPED};
use crate::clock::Clock;
use crate::endpoints::{best_effort_subscription, send, service_qos, suppressed};
use crate::logging::{LogSink, Logger};
use crate::msgs::*;
use crate::throttle::Throttle;
use futures::{FutureExt, StreamExt};
use any::{AnyCore, AnySettings};
use hot::{lock, Hot};
use input::Rejected;
use outputs::{Core, NUM_FIXED};
use publishers::{AnyPublishers, Names, Publishers};
use ros2_client::{Name, ServiceMapping, ServiceTypeName, Subscription};
use settings::{NodeParams, Settings};
use ros2_client::Publisher;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

const THROTTLE_PERIOD: Duration = Duration::from_secs(2);
const WATCHDOG_PERIOD: Duration = Duration::from_secs(1);

pub const PROGRAM: Program = Program { name: "biped_dynamics_node", usage: USAGE };

const USAGE: &str = "\
biped_dynamics_node: kinematics, CoM, inverted pendulum, TF and inverse dynamics of a
biped, as a ROS 2 node: the 7-link, 8-joint thesis robot by default, or any URDF tree.

usage: biped_dynamics_node [--ros-args [-r FROM:=TO] [-p NAME:=VALUE] [--params-file FILE]
                           [--log-level LEVEL] [--disable-rosout-logs] ... [--]]

subscribes   joint_states           sensor_msgs/JointState (mapped by joint name)
             imu                    sensor_msgs/Imu (only with use_imu: the base orientation, ENU)
publishes    link_poses             geometry_msgs/PoseArray (every link, in the order of parameter link_names)
             com                    geometry_msgs/PointStamped
             com_velocity           geometry_msgs/Vector3Stamped
             pendulum/pivot         geometry_msgs/PointStamped
             pendulum/coordinates   geometry_msgs/Vector3Stamped (x = alpha, y = phi, z = l)
             pendulum/rates         geometry_msgs/Vector3Stamped (alpha', phi', l')
             capture_point          geometry_msgs/PointStamped (xi = c + c'/omega, omega = sqrt(g/h))
             markers                visualization_msgs/MarkerArray (links, CoM, pendulum, capture point)
             robot_description      std_msgs/String (the URDF, without frame_prefix; transient local, once)
             /tf, /tf_static        tf2_msgs/TFMessage
services     ~/pendulum_forces      biped_dynamics_interfaces/srv/PendulumForces
             ~/joint_torques        biped_dynamics_interfaces/srv/JointTorques
parameters   robot_description (URDF text), config_file ('' | FILE.urdf | FILE.yaml),
             left_foot_frame, right_foot_frame (URDF links), left_foot_contact, right_foot_contact
             ([x, y, z] in the foot frame), link_names (read-only),
             axis_convention ('' | thesis | chained), stance_side (auto),
             pivot (foot_centre | ankle | toe), base_frame (pelvis), frame_prefix (''),
             publish_tf (true), publish_robot_description (true), publish_markers (true),
             use_sim_time (false; true: /tf_static stamped with /clock),
             use_imu (false), imu_frame (root link), footprint_frame (base_footprint),
             footprint_heading (base | world)
environment  ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE (LOCALHOST keeps DDS on 127.0.0.1);
             no DDS security: --enclave and ROS_SECURITY_ENABLE=true are refused
";

/// The node's whole life; returns the exit status.
pub fn main(argv: &[String]) -> i32 {
    app::main(&PROGRAM, argv, plan, serve)
}

/// The robot the parameters select: the chain model (thesis or YAML), or a URDF.
pub enum Chosen {
    Chain(Settings),
    Urdf(AnySettings),
}

fn plan(start: &Start) -> Result<((NodeParams, Chosen), Vec<String>), String> {
    choose(&start.values)
}

/// The parameters and the robot they select (also [`offline`]'s, for the same answers).
fn choose(values: &[(String, crate::params::ParameterValue)]) -> Result<((NodeParams, Chosen), Vec<String>), String> {
    let (params, mut warnings) = NodeParams::from_values(values)?;
    let chosen = match settings::urdf_source(&params)? {
        Some((urdf, source)) => {
            if !params.config_file.trim().is_empty() && !params.robot_description.trim().is_empty() {
                warnings.push(format!(
                    "both config_file and robot_description are set: the robot is config_file's ({source})"
                ));
            }
            if params.base_frame != NodeParams::default().base_frame {
                warnings.push(format!(
                    "base_frame '{}' is ignored for a URDF robot: its frames are its link names",
                    params.base_frame
                ));
            }
            Chosen::Urdf(AnySettings::from_params(&params, urdf, source)?)
        }
        None => Chosen::Chain(Settings::from_params(&params)?),
    };
    Ok(((params, chosen), warnings))
}

/// The node's work for the robot it runs: the chain model's or the general engine's.
pub enum Engine {
    Chain(Core, Publishers),
    Urdf(AnyCore, AnyPublishers),
}

impl Engine {
    /// One JointState through the engine, its outputs published; true when it had no
    /// velocities and a stamp not after the previous one.
    fn joint_state(
        &mut self,
        js: &JointState,
        n: &Names,
        th: &mut Throttle<1>,
        log: &dyn LogSink,
    ) -> Result<bool, Rejected> {
        match self {
            Engine::Chain(core, p) => {
                let out = core.process(js)?;
                p.publish(out, n, th, log);
                Ok(out.stamp_not_increasing)
            }
            Engine::Urdf(core, p) => {
                let out = core.process(js)?;
                p.publish(out, n, th, log);
                Ok(out.stamp_not_increasing)
            }
        }
    }

    fn imu(&mut self, m: &Imu) -> Result<(), String> {
        match self {
            Engine::Chain(core, _) => core.imu(m),
            Engine::Urdf(core, _) => core.imu(m),
        }
    }

    /// The IMU's frame and the footprint frame, for the startup line.
    fn imu_line(&self) -> Option<String> {
        let (s, link) = match self {
            Engine::Chain(core, _) => core.settings().imu.as_ref().map(|(s, l)| (s, l.name().to_string()))?,
            Engine::Urdf(core, _) => core.settings.imu.as_ref().map(|(s, l)| (s, core.robot().links[*l].name.clone()))?,
        };
        Some(format!(
            "use_imu: base orientation from sensor_msgs/Imu on {{imu}} (IMU fixed to '{link}'); com, com_velocity, pivot, \
             pendulum and capture point in the gravity-aligned frame '{}' (REP-120: z up, {}, origin between the feet on \
             the floor), published on TF as a child of the root; JointStates wait for the first Imu",
            s.footprint_frame,
            match s.heading {
                biped_model::footprint::Heading::Base => "x along the base's heading",
                biped_model::footprint::Heading::World => "x along the IMU world's east (footprint_heading world)",
            }
        ))
    }

    /// Which outputs have a subscriber, after a change of the graph.
    fn refresh(&mut self, node: &ros2_client::Node) {
        match self {
            Engine::Chain(core, p) => core.heard = p.refresh(node),
            Engine::Urdf(core, p) => core.heard = p.refresh(node),
        }
    }

    fn pendulum_forces(&self, req: &PendulumForcesRequest) -> PendulumForcesResponse {
        match self {
            Engine::Chain(core, _) => core.pendulum_forces(req),
            Engine::Urdf(core, _) => core.pendulum_forces(req),
        }
    }

    fn joint_torques(&mut self, req: &JointTorquesRequest) -> JointTorquesResponse {
        match self {
            Engine::Chain(core, _) => core.joint_torques(req),
            Engine::Urdf(core, _) => core.joint_torques(req),
        }
    }
}

/// The transient-local outputs, written from the async side only and never under the
/// engine's lock: a reliable write may wait for acknowledgements, which the event-loop
/// thread handles, and that thread may be waiting for the lock.
struct Latched {
    tf_static: StaticTf,
    /// Kept alive: a late subscriber gets the URDF from this writer's history.
    _robot_description: Option<Publisher<StringMsg>>,
}

enum StaticTf {
    Chain(Option<Publisher<TfMessage<NUM_FIXED>>>),
    Urdf(Option<Publisher<TfList>>),
}

impl Latched {
    /// Takes the latched publishers out of the engine, sending the URDF once.
    fn take(engine: &mut Engine, topic: &str, th: &mut Throttle<1>, log: &Logger) -> Latched {
        let (text, description, tf_static) = match engine {
            Engine::Chain(core, p) => {
                (core.robot_description(), p.robot_description.take(), StaticTf::Chain(p.tf_static.take()))
            }
            Engine::Urdf(core, p) => {
                (core.robot_description(), p.robot_description.take(), StaticTf::Urdf(p.tf_static.take()))
            }
        };
        if let Some(pb) = &description {
            send(pb, StringMsg { data: text }, topic, th, log);
        }
        Latched { tf_static, _robot_description: description }
    }

    fn send_static(&self, hot: &Mutex<Hot>, stamp: Time, topic: &str, th: &mut Throttle<1>, log: &Logger) {
        match &self.tf_static {
            StaticTf::Chain(Some(pb)) => {
                let m = match &mut lock(hot).engine {
                    Engine::Chain(core, _) => Some(core.static_transforms(stamp)),
                    Engine::Urdf(..) => None,
                };
                if let Some(m) = m {
                    send(pb, m, topic, th, log);
                }
            }
            StaticTf::Urdf(Some(pb)) => {
                let m = match &lock(hot).engine {
                    Engine::Urdf(core, _) => Some(core.static_transforms(stamp)),
                    Engine::Chain(..) => None,
                };
                if let Some(m) = m {
                    send(pb, m, topic, th, log);
                }
            }
            StaticTf::Chain(None) | StaticTf::Urdf(None) => {}
        }
    }
}

fn serve(
    start: Start,
    (params, chosen): (NodeParams, Chosen),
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
        imu: t_imu,
    } = &n;
    let resolver = &start.resolver;
    let (publish_tf, publish_markers, publish_description) = match &chosen {
        Chosen::Chain(s) => (s.publish_tf, s.publish_markers, s.publish_robot_description),
        Chosen::Urdf(s) => (s.publish_tf, s.publish_markers, s.publish_robot_description),
    };
    // Read-only: the robot's links in link_poses order, for clients to name the poses.
    let mut declared = params.declared();
    declared.push((
        "link_names",
        crate::params::ParameterValue::StringArray(match &chosen {
            Chosen::Chain(_) => biped_model::Link::ALL.iter().map(|l| l.name().to_string()).collect(),
            Chosen::Urdf(s) => s.link_names(),
        }),
    ));

    let clock = Clock::new(params.use_sim_time);
    input::refuse_oversize_samples(log.stderr_name(), THROTTLE_PERIOD);
    let (context, mut node, joined) = app::join(log, &start, declared)?;
    let (domain, range, participant) = (joined.domain, joined.range, joined.participant);

    // Input: a best-effort reader matches both reliable and best-effort writers.
    let js_sub: Subscription<Refilled> =
        best_effort_subscription(&mut node, &t_joint_states, "sensor_msgs", "JointState", 10)?;

    let mut engine = match chosen {
        Chosen::Chain(settings) => {
            let core = Core::new(settings)?;
            let p = Publishers::create(&mut node, &n, core.settings())?;
            Engine::Chain(core, p)
        }
        Chosen::Urdf(settings) => {
            let core = AnyCore::new(settings);
            let p = AnyPublishers::create(&mut node, &n, &core.settings)?;
            Engine::Urdf(core, p)
        }
    };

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

    let imu_sub = match engine.imu_line() {
        Some(_) => {
            // Sensor data: a best-effort reader matches both kinds of IMU drivers.
            Some(best_effort_subscription::<Refilled>(&mut node, &t_imu, "sensor_msgs", "Imu", 5)?)
        }
        None => None,
    };
    let clock_sub = app::clock_input(&mut node, &clock)?;
    let spin = Spin::start(&mut node, PROGRAM.name)?;

    let outputs_off = |what: &str| -> String {
        let m = if publish_markers { format!("on {t_markers}") } else { "off (publish_markers false)".into() };
        let d = if publish_description {
            format!("on {t_description}")
        } else {
            "off (publish_robot_description false)".into()
        };
        let tf = if publish_tf { format!("on {t_tf} and {t_tf_static}") } else { "off (publish_tf false)".into() };
        format!(
            "subscribes {t_joint_states}; publishes {t_link_poses}, {t_com}, {t_com_velocity}, {what}markers {m}, \
             URDF {d}; TF {tf}"
        )
    };
    match &engine {
        Engine::Chain(core, _) => {
            let m = core.model();
            let convention = m.convention.name();
            log.info(&format!(
                "started {} on ROS domain {domain} (discovery {range}): robot '{}' from {}, {} joints [{}], \
                 {} links, total mass {} kg, gravity {} m/s^2, axis convention '{convention}', stance {}, pivot {}",
                resolver.node_fqn(),
                m.description.name,
                core.settings().model_source,
                m.joint_names().len(),
                m.joint_names().join(", "),
                biped_model::NUM_LINKS,
                m.total_mass,
                m.gravity,
                params.stance_side,
                params.pivot,
            ));
            log.info(&format!(
                "{} (frames '{}', root '{}'); services {s_pendulum}, {s_torques}",
                outputs_off(&format!("{t_pivot}, {t_coordinates}, {t_rates}, {t_capture}, ")),
                params.frame_prefix,
                core.base_frame_id().as_str(),
            ));
            if convention == "thesis" {
                log.warn(&format!(
                    "axis_convention 'thesis': TF, link poses and markers follow the thesis's axes, but the URDF ({}) \
                     and so robot_state_publisher and RViz's RobotModel fed by it follow 'chained' (the two differ at \
                     the ankles when hip roll and knee are both bent)",
                    if publish_description { t_description.as_str() } else { "`biped urdf`" }
                ));
            }
        }
        Engine::Urdf(core, _) => {
            let r = core.robot();
            let s = &core.settings;
            let pendulum = match &s.feet {
                Some(f) => format!(
                    "pendulum on feet '{}' and '{}' (contacts {:?} and {:?}), stance {}",
                    r.links[f.links[0]].name,
                    r.links[f.links[1]].name,
                    f.contacts[0].as_slice(),
                    f.contacts[1].as_slice(),
                    params.stance_side
                ),
                None => format!("pendulum and capture point off: {}", s.no_feet),
            };
            log.info(&format!(
                "started {} on ROS domain {domain} (discovery {range}): robot '{}' from {} (URDF), {} joints, {} links \
                 (root '{}', {} fixed joints), total mass {} kg, gravity {} m/s^2; {pendulum}",
                resolver.node_fqn(),
                r.name,
                s.source,
                r.njoints(),
                r.links.len(),
                r.root_link(),
                r.fixed_joints.len(),
                r.total_mass,
                r.gravity,
            ));
            // What the model kept but the user should know (an impossible inertia, a
            // mimic tag naming no joint): once, at startup.
            for w in &r.warnings {
                log.warn(&format!("robot '{}': {w}", r.name));
            }
            if !r.mimic.is_identity() {
                let mimics: Vec<String> = r.mimic_joints().map(|(j, p, m, o)| format!("{j} = {m} * {p} + {o}")).collect();
                log.info(&format!("mimic joints (follow their joint unless a JointState names them): {}", mimics.join(", ")));
            }
            let pendulum_topics = if core.has_feet() {
                format!("{t_pivot}, {t_coordinates}, {t_rates}, {t_capture}, ")
            } else {
                String::new()
            };
            log.info(&format!(
                "{} (frames '{}' + link names, root '{}'); services {s_pendulum}, {s_torques}",
                outputs_off(&pendulum_topics),
                params.frame_prefix,
                core.root_frame().as_str(),
            ));
        }
    }

    if let Some(line) = engine.imu_line() {
        log.info(&line.replace("{imu}", t_imu));
    }
    let mut publish_throttle = Throttle::<1>::new(THROTTLE_PERIOD);
    let latched = Latched::take(&mut engine, &t_description, &mut publish_throttle, log);
    engine.refresh(&node);
    let hot = Arc::new(Mutex::new(Hot::new(engine, n.clone())));
    // With use_sim_time the fixed frames wait for the first /clock: stamped at zero they
    // would be older than any simulated lookup.
    if clock.is_simulated() {
        log.info("use_sim_time: stamping with /clock; /tf_static is published when the first /clock arrives");
    } else {
        latched.send_static(&hot, clock.now(), &t_tf_static, &mut publish_throttle, log);
    }

    // From here on JointStates and Imus are handled on RustDDS's event-loop thread (node::hot).
    let (queued_log, hook_log) = hot::log_queue();
    {
        let hot = Arc::clone(&hot);
        let inputs = hot::Inputs { joint_states: js_sub, buffer: Default::default(), imu: imu_sub, imu_buffer: Default::default() };
        participant.set_user_traffic_hook(Some(Box::new(move || hot::on_traffic(&hot, &inputs, &queued_log))));
    }

    let log_ref: &Logger = log;
    let mut dds_died = false;
    let main_loop = async {
        let mut read_throttle = Throttle::<2>::new(THROTTLE_PERIOD);
        let mut service_throttle = Throttle::<2>::new(THROTTLE_PERIOD);
        let pf_stream = pf_server.receive_request_stream();
        let jt_stream = jt_server.receive_request_stream();
        let clock_stream = app::stream_of(&clock_sub);
        // Subscriber counts change only on graph events; the spinner updates them before
        // it sends the event. The channel drops events when full, so the watchdog's tick
        // refreshes too.
        let graph = futures::stream::iter(node.status_receiver()).flatten().fuse();
        let mut hook_log = hook_log.fuse();
        let mut signals = signals.fuse();
        let mut watchdog = StreamExt::fuse(smol::Timer::interval(WATCHDOG_PERIOD));
        futures::pin_mut!(pf_stream, jt_stream, clock_stream, graph);
        loop {
            futures::select! {
                line = hook_log.select_next_some() => log_ref.log(line.0, &line.1),
                _ = graph.select_next_some() => lock(&hot).engine.refresh(&node),
                request = pf_stream.select_next_some() => match request {
                    Ok((id, req)) => {
                        let resp = lock(&hot).engine.pendulum_forces(&req);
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
                        if let Some(n) = read_throttle.check(0, Instant::now()) {
                            log_ref.warn(&format!("{s_pendulum}: could not read a request: {e}{}", suppressed(n)));
                        }
                    }
                },
                request = jt_stream.select_next_some() => match request {
                    Ok((id, req)) => {
                        let resp = lock(&hot).engine.joint_torques(&req);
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
                        if let Some(n) = read_throttle.check(1, Instant::now()) {
                            log_ref.warn(&format!("{s_torques}: could not read a request: {e}{}", suppressed(n)));
                        }
                    }
                },
                m = clock_stream.select_next_some() => if let Ok((m, _)) = m {
                    if clock.set(m.clock) {
                        latched.send_static(&hot, clock.now(), &t_tf_static, &mut publish_throttle, log_ref);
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
                    lock(&hot).engine.refresh(&node);
                }
            }
        }
    };
    spin.run_until(&node, main_loop.fuse());
    // The hook owns the input readers and a handle on the engine; removing it waits
    // for a running call, and drops them here, before the node and the participant.
    participant.set_user_traffic_hook(None);
    drop((hot, latched, pf_server, jt_server, clock_sub));
    drop(node);
    drop(participant);
    drop(context);
    if dds_died {
        return Err(format!("{STOPPED}: RustDDS's threads died (see the error above); restart the node"));
    }
    Ok(())
}

