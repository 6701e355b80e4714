//! `biped_dynamics_node`: the ROS 2 face of the model.
//!
//! Subscribes `joint_states` (sensor_msgs/JointState, best-effort reader unless rclcpp's
//! qos_overrides parameters say otherwise: matches reliable and best-effort publishers) and publishes, stamped with each input's stamp, the link
//! poses, the whole-body CoM and its velocity, the inverted-pendulum pivot, coordinates
//! and rates, the capture point, RViz markers, TF (`/tf`, and `/tf_static` once,
//! transient-local) and the URDF on `robot_description` (once, transient-local; with
//! `description_source topic` it reads the URDF there instead, [`description`]). Offers the services
//! `~/pendulum_forces` and `~/joint_torques`, and the usual parameter services.
//!
//! Every robot (a URDF, the thesis robot, a YAML description) runs through the one engine
//! ([`engine`]): what the parameters select is a rigid-body tree ([`settings`]). This file
//! wires the parts to ros2-client; the DDS-free work is in `settings`, `input`, `engine`,
//! `markers`, `services` and `startup`, the plumbing both programs share in
//! [`crate::app`]. The inputs are handled on RustDDS's event-loop thread ([`hot`]);
//! services, parameters, /clock, signals and the watchdog run on the main thread's executor.

pub mod description;
pub mod engine;
pub mod feet;
pub mod gravity;
pub mod hot;
pub mod input;
pub mod markers;
pub mod offline;
pub mod publishers;
pub mod services;
pub mod settings;
pub mod stance;
pub mod standing;
pub mod startup;
pub mod support;

use crate::app::{self, Program, Spin, Start, STOPPED};
use crate::clock::Clock;
use crate::endpoints::{send, suppressed, try_best_effort_subscription, try_server, try_subscription_with, unless_denied};
use crate::logging::Logger;
use crate::msgs::*;
use crate::throttle::Throttle;
use engine::Core;
use futures::{FutureExt, StreamExt};
use hot::{lock, Hot};
use crate::security::Denied;
use publishers::{Make, Names, Publishers};
use ros2_client::{Message, Publisher, Server, Subscription};
use settings::{DescriptionSource, NodeParams, RobotSettings};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

const THROTTLE_PERIOD: Duration = Duration::from_secs(2);
const WATCHDOG_PERIOD: Duration = Duration::from_secs(1);

pub const PROGRAM: Program = Program { name: "biped_dynamics_node", usage: USAGE };

const USAGE: &str = "\
biped_dynamics_node: kinematics, CoM, inverted pendulum, TF and inverse dynamics of a
biped, as a ROS 2 node: the 7-link, 8-joint thesis robot by default, or any URDF tree.

usage: biped_dynamics_node [--ros-args [-r FROM:=TO] [-p NAME:=VALUE] [--params-file FILE]
                           [--log-level LEVEL] [--disable-rosout-logs] [--enclave /NAME] ... [--]]

subscribes   joint_states           sensor_msgs/JointState (mapped by joint name)
             imu                    sensor_msgs/Imu (only with use_imu: the base orientation, ENU)
             left_foot/wrench       geometry_msgs/WrenchStamped (only with foot_wrenches: the ground's wrench on the foot)
             right_foot/wrench      geometry_msgs/WrenchStamped (as left_foot/wrench)
publishes    link_poses             geometry_msgs/PoseArray (the links of parameter link_names, in its order)
             com                    geometry_msgs/PointStamped
             com_velocity           geometry_msgs/Vector3Stamped
             centroidal_momentum    biped_dynamics_interfaces/CentroidalMomentum (linear, angular about the CoM)
             pendulum/pivot         geometry_msgs/PointStamped
             pendulum/coordinates   geometry_msgs/Vector3Stamped (x = alpha, y = phi, z = l)
             pendulum/rates         geometry_msgs/Vector3Stamped (alpha', phi', l')
             capture_point          geometry_msgs/PointStamped (xi = c + c'/omega, omega = sqrt(g/h))
             contacts               biped_dynamics_interfaces/Contacts (which feet touch the ground, and from what)
             left_foot/cop          geometry_msgs/PointStamped (with foot_wrenches: the foot's centre of pressure)
             right_foot/cop         geometry_msgs/PointStamped (as left_foot/cop)
             zmp                    geometry_msgs/PointStamped (measured with foot_wrenches, else the model's)
             support_polygon        geometry_msgs/PolygonStamped (convex hull of the soles in contact)
             balance_margins        biped_dynamics_interfaces/BalanceMargins (capture point, ZMP: + inside)
             standing_torques       sensor_msgs/JointState (efforts holding the pose; publish_standing_torques)
             markers                visualization_msgs/MarkerArray (links, CoM, pendulum, capture point, ZMP, polygon, CoPs, foot forces)
             robot_description      std_msgs/String (the URDF, no frame_prefix, transient local; description_source topic: read)
             /tf, /tf_static        tf2_msgs/TFMessage
services     ~/pendulum_forces      biped_dynamics_interfaces/srv/PendulumForces
             ~/joint_torques        biped_dynamics_interfaces/srv/JointTorques
parameters   robot_description (URDF text), config_file ('' | FILE.urdf | FILE.yaml),
             description_source (auto: those, else the thesis robot | topic: wait for the URDF on
             robot_description, rebuild on a new one),
             left_foot_frame, right_foot_frame (URDF links), left_foot_contact, right_foot_contact
             ([x, y, z] in the foot frame), link_names (read-only),
             axis_convention ('' | chained; thesis is the CLI's), stance_side (auto),
             pivot (foot_centre | ankle | toe), base_frame (pelvis), frame_prefix (''),
             publish_tf (true), publish_robot_description (true), publish_markers (true),
             use_sim_time (false; true: /tf_static stamped with /clock),
             use_imu (false), imu_frame (root link), footprint_frame (base_footprint),
             footprint_heading (base | world),
             foot_wrenches (false), foot_wrench_sign (1.0 | -1.0), foot_wrench_max_age (0.1 s),
             contact_load_on (0.1), contact_load_off (0.05) (fractions of the robot's weight),
             contact_height_band (0.005 m), pivot_from_cop (true),
             sole_length, sole_width (0: the foot's URDF collision box, else a point foot),
             sole_offset ([x, y, z] sole centre in the foot frame), publish_standing_torques (false),
             qos_overrides.<joint_states topic>.subscription.{reliability,durability,history,depth}
             (rclcpp's, as robot_state_publisher's; default best_effort, volatile, keep_last 10)
environment  ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE (LOCALHOST keeps DDS on 127.0.0.1);
             SROS2 (a build with --features security): ROS_SECURITY_ENABLE=true, ROS_SECURITY_KEYSTORE,
             ROS_SECURITY_ENCLAVE_OVERRIDE or --enclave, ROS_SECURITY_STRATEGY=Enforce (docs/security.md);
             topics and services the enclave's permissions deny are left out, the rest is served
";

/// The node's whole life; returns the exit status.
pub fn main(argv: &[String]) -> i32 {
    app::main(&PROGRAM, argv, plan, serve)
}

/// The parameters, and the robot unless it comes from the `robot_description` topic.
type Plan = (NodeParams, Option<RobotSettings>);

fn plan(start: &Start) -> Result<(Plan, Vec<String>), String> {
    // Names first: a remapping that cannot work is bad input like a bad parameter.
    let names = Names::resolve(&start.resolver)?;
    let (mut params, mut warnings) = NodeParams::from_values(&start.values)?;
    // rclcpp reads the overrides under the resolved topic name.
    warnings.extend(settings::joint_states_qos(&params, &names.joint_states)?.1);
    if params.source()? == DescriptionSource::Topic {
        warnings.extend(settings::check_for_topic(&params)?);
        // The URDF's owner is whoever publishes it; publishing it back would be a second
        // owner, and the node would hear itself.
        if params.publish_robot_description && start.values.iter().any(|(name, _)| name == "publish_robot_description") {
            warnings.push(format!(
                "publish_robot_description true is ignored with description_source topic: the node reads {} and \
                 does not publish it",
                names.robot_description
            ));
        }
        params.publish_robot_description = false;
        return Ok(((params, None), warnings));
    }
    let (robot, more) = settings::choose(&params)?;
    warnings.extend(more);
    Ok(((params, Some(robot)), warnings))
}

/// The transient-local outputs, written from the async side only and never under the
/// engine's lock: a reliable write may wait for acknowledgements, which the event-loop
/// thread handles, and that thread may be waiting for the lock.
struct Latched {
    tf_static: Option<Publisher<TfList>>,
    /// Kept alive: a late subscriber gets the URDF from this writer's history.
    _robot_description: Option<Publisher<StringMsg>>,
}

impl Latched {
    /// Takes the latched publishers out of the engine's, sending the URDF once.
    fn take(core: &Core, p: &mut Publishers, topic: &str, th: &mut Throttle<1>, log: &Logger) -> Latched {
        let description = p.robot_description.take();
        if let Some(pb) = &description {
            send(pb, StringMsg { data: core.robot_description() }, topic, th, log);
        }
        Latched { tf_static: p.tf_static.take(), _robot_description: description }
    }

    fn send_static(&self, hot: &Mutex<Hot>, stamp: Time, topic: &str, th: &mut Throttle<1>, log: &Logger) {
        if let Some(pb) = &self.tf_static {
            let m = lock(hot).core.static_transforms(stamp);
            send(pb, m, topic, th, log);
        }
    }
}

/// One service: its server and the engine's answer, with its refusals logged (throttled).
/// No server when access control denies the service (SROS2): the node serves the rest.
struct Service<Req: Message + Clone + 'static, Resp: Message + 'static> {
    name: String,
    server: Option<Server<Req, Resp>>,
    answer: fn(&mut Core, &Req) -> Resp,
    /// The message of a refusal (`success: false`), None for a success.
    refusal: fn(&Resp) -> Option<&str>,
}

impl<Req: Message + Clone + 'static, Resp: Message + 'static> Service<Req, Resp> {
    fn create(
        m: Make,
        name: &str,
        ty: &str,
        answer: fn(&mut Core, &Req) -> Resp,
        refusal: fn(&Resp) -> Option<&str>,
    ) -> Result<Self, String> {
        // Mapped as rmw_fastrtps does (Enhanced).
        let server =
            unless_denied(try_server(m.node, name, "biped_dynamics_interfaces", ty), m.denied, || format!("service {name}"))?;
        Ok(Service { name: name.to_string(), server, answer, refusal })
    }

    /// The requests; a denied service's never come (and never end).
    fn requests(&self) -> impl futures::stream::FusedStream<Item = ros2_client::ReadResult<(ros2_client::RmwRequestId, Req)>> + '_ {
        match &self.server {
            Some(s) => futures::future::Either::Left(s.receive_request_stream()),
            None => futures::future::Either::Right(futures::stream::pending()),
        }
    }

    /// Answers one request (or says why it could not be read).
    async fn handle(
        &self,
        request: ros2_client::ReadResult<(ros2_client::RmwRequestId, Req)>,
        hot: &Mutex<Hot>,
        throttles: &mut Throttles,
        slot: usize,
        log: &Logger,
    ) {
        match request {
            Ok((id, req)) => {
                let resp = (self.answer)(&mut lock(hot).core, &req);
                if let Some(why) = (self.refusal)(&resp) {
                    if let Some(n) = throttles.refused.check(slot, Instant::now()) {
                        log.warn(&format!("{}: {why}{}", self.name, suppressed(n)));
                    }
                }
                // A request came through the server, so there is one.
                if let Some(Err(e)) = match &self.server {
                    Some(s) => Some(s.async_send_response(id, resp).await),
                    None => None,
                } {
                    log.warn(&format!("{}: could not send the response: {e}", self.name));
                }
            }
            Err(e) => {
                if let Some(n) = throttles.unread.check(slot, Instant::now()) {
                    log.warn(&format!("{}: could not read a request: {e}{}", self.name, suppressed(n)));
                }
            }
        }
    }
}

/// One slot per service.
struct Throttles {
    refused: Throttle<2>,
    unread: Throttle<2>,
}

/// Everything the node holds on the graph, created at start-up. Dropped in this order:
/// the engine and the outputs before the node, the node before its participant.
struct Wiring {
    hot: Arc<Mutex<Hot>>,
    latched: Latched,
    pendulum_forces: Service<PendulumForcesRequest, PendulumForcesResponse>,
    joint_torques: Service<JointTorquesRequest, JointTorquesResponse>,
    clock: Clock,
    clock_sub: Option<Subscription<ClockMsg>>,
    /// With description_source topic: the URDFs after the first.
    description: Option<Subscription<StringMsg>>,
    /// The values the parameter services answer with (`link_names` follows the robot).
    parameters: Arc<Mutex<crate::param_services::Frozen>>,
    spin: Spin,
    node: ros2_client::Node,
    joined: app::Joined,
    /// What the enclave's permissions left out, said once at start-up.
    denied: Denied,
    _context: ros2_client::Context,
}

impl Wiring {
    /// The node on the graph, its URDF sent; the inputs for the event-loop hook. Without
    /// a robot, waits for the first valid URDF on `robot_description` (None: a signal
    /// came first).
    fn create(
        start: &Start,
        params: &NodeParams,
        robot: Option<RobotSettings>,
        n: &Names,
        log: &mut Logger,
        signals: &mut futures::stream::Fuse<async_signal::Signals>,
    ) -> Result<Option<(Wiring, hot::Inputs)>, String> {
        // Read-only: the robot's links in link_poses order, for clients to name the poses.
        let mut declared = params.declared();
        let links = robot.as_ref().map_or_else(Vec::new, RobotSettings::link_names);
        declared.push(("link_names", crate::params::ParameterValue::StringArray(links)));
        let clock = Clock::new(params.use_sim_time);
        input::refuse_oversize_samples(log.stderr_name(), THROTTLE_PERIOD);
        let (context, mut node, joined, parameters) = app::join(log, start, declared)?;
        let values = parameters.values();
        // With SROS2, what the enclave's permissions deny is left out (and said once);
        // the node serves the rest.
        let mut denied = Denied::default();
        // `spin`: the spinner, started early when the node waits for its robot (so that
        // the parameter services answer meanwhile), or the services for it to start later.
        let (robot, description, spin): (_, _, Result<Spin, _>) = match robot {
            Some(robot) => (robot, None, Err(parameters)),
            None => {
                // As robot_state_publisher latches it: the one it sent is received.
                let qos = settings::ReaderQos { reliable: true, transient_local: true, keep_all: false, depth: 1, overridden: false };
                let sub = try_subscription_with::<StringMsg>(&mut node, &n.robot_description, "std_msgs", "String", qos)
                    .map_err(String::from)?;
                // The parameter services answer while the node waits.
                let spin = Spin::start(&mut node, PROGRAM.name, parameters)?;
                log.info(&format!(
                    "description_source topic: waiting for the robot's URDF on {} (std_msgs/String, transient local)",
                    n.robot_description
                ));
                let Some(robot) = spin.run(first_description(&sub, params, &n.robot_description, signals, log)) else {
                    node.stop_spinner();
                    return Ok(None);
                };
                values.lock().unwrap_or_else(std::sync::PoisonError::into_inner).update(
                    "link_names",
                    crate::params::ParameterValue::StringArray(robot.link_names()),
                );
                (robot, Some(sub), Ok(spin))
            }
        };
        // Input: a best-effort reader matches both reliable and best-effort writers, unless
        // rclcpp's QoS-override parameters say otherwise (as robot_state_publisher's).
        let (js_qos, _) = settings::joint_states_qos(params, &n.joint_states)?;
        if js_qos.overridden {
            log.info(&format!("{}: QoS from the qos_overrides parameters: {js_qos}", n.joint_states));
        }
        let joint_states = unless_denied(
            try_subscription_with(&mut node, &n.joint_states, "sensor_msgs", "JointState", js_qos),
            &mut denied,
            || format!("subscribe {}", n.joint_states),
        )?;
        // Sensor data: a best-effort reader matches both kinds of IMU drivers.
        let imu = match robot.imu {
            Some(_) => unless_denied(
                try_best_effort_subscription::<Refilled>(&mut node, &n.imu, "sensor_msgs", "Imu", 5),
                &mut denied,
                || format!("subscribe {}", n.imu),
            )?,
            None => None,
        };
        // Sensor data too: best effort matches both kinds of force/torque publishers.
        let mut wrenches = [None, None];
        if robot.contacts.wrenches && robot.feet.is_some() {
            for (slot, topic) in wrenches.iter_mut().zip(&n.foot_wrench) {
                *slot = unless_denied(
                    try_best_effort_subscription::<Refilled>(&mut node, topic, "geometry_msgs", "WrenchStamped", 5),
                    &mut denied,
                    || format!("subscribe {topic}"),
                )?;
            }
        }
        let core = Core::new(robot)?;
        let mut publishers = Publishers::create(Make { node: &mut node, denied: &mut denied }, n, core.settings())?;
        fn forces_refused(r: &PendulumForcesResponse) -> Option<&str> {
            (!r.success).then_some(r.message.as_str())
        }
        fn torques_refused(r: &JointTorquesResponse) -> Option<&str> {
            (!r.success).then_some(r.message.as_str())
        }
        let pendulum_forces =
            Service::create(Make { node: &mut node, denied: &mut denied }, &n.pendulum_forces, "PendulumForces", |c, r| c.pendulum_forces(r), forces_refused)?;
        let joint_torques =
            Service::create(Make { node: &mut node, denied: &mut denied }, &n.joint_torques, "JointTorques", |c, r| c.joint_torques(r), torques_refused)?;
        let clock_sub = app::clock_input(&mut node, &clock)?;
        let spin = match spin {
            Ok(spin) => spin,
            Err(parameters) => Spin::start(&mut node, PROGRAM.name, parameters)?,
        };
        let latched = Latched::take(&core, &mut publishers, &n.robot_description, &mut Throttle::new(THROTTLE_PERIOD), log);
        let mut hot = Hot::new(core, publishers, n.clone());
        hot.refresh(&node);
        let inputs = hot::Inputs {
            joint_states,
            buffer: Default::default(),
            imu,
            imu_buffer: Default::default(),
            wrenches,
            wrench_buffers: Default::default(),
        };
        let hot = Arc::new(Mutex::new(hot));
        let parameters = values;
        let w = Wiring { hot, latched, pendulum_forces, joint_torques, clock, clock_sub, description, parameters, spin, node, joined, denied, _context: context };
        Ok(Some((w, inputs)))
    }

    /// A URDF on `robot_description` after the first: the same is ignored, a bad one
    /// refused (the robot kept), a new one built outside the lock and swapped in between
    /// two JointStates, its fixed joints sent on /tf_static.
    fn new_description(&self, text: &str, params: &NodeParams, n: &Names, th: &mut Throttle<1>, log: &Logger) {
        let (same, name) = {
            let hot = lock(&self.hot);
            (hot.core.settings().urdf == text, hot.core.robot().name.clone())
        };
        if same {
            log.info(&format!("the URDF on {} is the one served (robot '{name}'): nothing to rebuild", n.robot_description));
            return;
        }
        let core = match settings::topic_robot(params, text, &n.robot_description).and_then(Core::new) {
            Ok(core) => core,
            Err(e) => {
                log.warn(&format!("refused the URDF on {}: {e}; still serving robot '{name}'", n.robot_description));
                return;
            }
        };
        let links = core.settings().link_names();
        let old = lock(&self.hot).rebuild(core, log);
        let change = description::changes(old.robot(), lock(&self.hot).core.robot());
        drop(old);
        self.parameters
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .update("link_names", crate::params::ParameterValue::StringArray(links));
        // Before the first /clock, that one sends them.
        if self.clock.has_time() {
            self.latched.send_static(&self.hot, self.clock.now(), &n.tf_static, th, log);
        }
        log.info(&format!("rebuilt the robot from a new URDF on {}: {change}", n.robot_description));
    }
}

/// The first URDF on `robot_description` that makes a robot; the bad ones before it are
/// refused, one line each. None when a signal comes first.
async fn first_description(
    sub: &Subscription<StringMsg>,
    params: &NodeParams,
    topic: &str,
    signals: &mut futures::stream::Fuse<async_signal::Signals>,
    log: &Logger,
) -> Option<RobotSettings> {
    let stream = sub.async_stream();
    futures::pin_mut!(stream);
    loop {
        futures::select! {
            m = stream.select_next_some() => match m {
                Ok((m, _)) => match settings::topic_robot(params, &m.data, topic) {
                    Ok(robot) => return Some(robot),
                    Err(e) => log.warn(&format!("refused the URDF on {topic}: {e}; still waiting for one")),
                },
                Err(e) => log.warn(&format!("could not read a URDF on {topic}: {e}")),
            },
            signal = signals.select_next_some() => {
                log.info(&format!("received {} while waiting for the URDF on {topic}: shutting down", app::signal_name(&signal)));
                return None;
            }
        }
    }
}

fn serve(start: Start, (params, robot): Plan, signals: async_signal::Signals, log: &mut Logger) -> Result<(), String> {
    let n = Names::resolve(&start.resolver)?;
    let mut signals = signals.fuse();
    let Some((w, inputs)) = Wiring::create(&start, &params, robot, &n, log, &mut signals)? else {
        return Ok(());
    };
    let (lines, warnings) = startup::lines(&start.resolver.node_fqn(), w.joined.domain, &w.joined.range, &lock(&w.hot).core, &params, &n);
    for line in lines {
        log.info(&line);
    }
    for line in warnings {
        log.warn(&line);
    }
    if let Some(w) = w.denied.warning() {
        log.warn(&w);
    }
    let mut publish_throttle = Throttle::<1>::new(THROTTLE_PERIOD);
    // With use_sim_time the fixed frames wait for the first /clock: stamped at zero they
    // would be older than any simulated lookup.
    if w.clock.is_simulated() {
        log.info("use_sim_time: stamping with /clock; /tf_static is published when the first /clock arrives");
    } else {
        w.latched.send_static(&w.hot, w.clock.now(), &n.tf_static, &mut publish_throttle, log);
    }

    // From here on JointStates and Imus are handled on RustDDS's event-loop thread (node::hot).
    let (queued_log, hook_log) = hot::log_queue();
    {
        let hot = Arc::clone(&w.hot);
        w.joined.participant.set_user_traffic_hook(Some(Box::new(move || hot::on_traffic(&hot, &inputs, &queued_log))));
    }

    let log_ref: &Logger = log;
    let mut dds_died = false;
    let main_loop = async {
        let mut throttles = Throttles { refused: Throttle::new(THROTTLE_PERIOD), unread: Throttle::new(THROTTLE_PERIOD) };
        let pf_stream = w.pendulum_forces.requests();
        let jt_stream = w.joint_torques.requests();
        let clock_stream = app::stream_of(&w.clock_sub);
        let description_stream = app::stream_of(&w.description);
        // Subscriber counts change only on graph events; the spinner updates them before
        // it sends the event. The channel drops events when full, so the watchdog's tick
        // refreshes too.
        let graph = futures::stream::iter(w.node.status_receiver()).flatten().fuse();
        let mut hook_log = hook_log.fuse();
        let mut watchdog = StreamExt::fuse(smol::Timer::interval(WATCHDOG_PERIOD));
        futures::pin_mut!(pf_stream, jt_stream, clock_stream, description_stream, graph);
        loop {
            futures::select! {
                line = hook_log.select_next_some() => log_ref.log(line.0, &line.1),
                _ = graph.select_next_some() => lock(&w.hot).refresh(&w.node),
                request = pf_stream.select_next_some() => w.pendulum_forces.handle(request, &w.hot, &mut throttles, 0, log_ref).await,
                request = jt_stream.select_next_some() => w.joint_torques.handle(request, &w.hot, &mut throttles, 1, log_ref).await,
                m = clock_stream.select_next_some() => if let Ok((m, _)) = m {
                    if w.clock.set(m.clock) {
                        w.latched.send_static(&w.hot, w.clock.now(), &n.tf_static, &mut publish_throttle, log_ref);
                    }
                },
                m = description_stream.select_next_some() => match m {
                    Ok((m, _)) => w.new_description(&m.data, &params, &n, &mut publish_throttle, log_ref),
                    Err(e) => log_ref.warn(&format!("could not read a URDF on {}: {e}", n.robot_description)),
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
                    lock(&w.hot).refresh(&w.node);
                }
            }
        }
    };
    w.spin.run_until(&w.node, main_loop.fuse());
    // The hook owns the input readers and a handle on the engine; removing it waits
    // for a running call, and drops them here, before the node and the participant.
    w.joined.participant.set_user_traffic_hook(None);
    drop(w);
    if dds_died {
        return Err(format!("{STOPPED}: RustDDS's threads died (see the error above); restart the node"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::names::Resolver;

    /// The node's interface as `Names` resolves it in the root namespace, relative as a
    /// user writes it: topics, `/tf`, `~/service`.
    fn interface() -> Vec<String> {
        let n = Names::resolve(&Resolver::new("/", PROGRAM.name, vec![])).unwrap();
        let service = |s: &str| format!("~/{}", s.rsplit('/').next().unwrap());
        let topic = |s: &str| if s.starts_with("/tf") { s.to_string() } else { s.trim_start_matches('/').to_string() };
        let mut v: Vec<String> = [
            &n.joint_states, &n.imu, &n.link_poses, &n.com, &n.com_velocity, &n.pivot, &n.coordinates, &n.rates,
            &n.capture_point, &n.centroidal_momentum, &n.markers, &n.robot_description, &n.tf, &n.tf_static,
            &n.foot_wrench[0], &n.foot_wrench[1], &n.contacts, &n.foot_cop[0], &n.foot_cop[1], &n.zmp,
            &n.support_polygon, &n.balance_margins, &n.standing_torques,
        ]
        .iter()
        .map(|s| topic(s))
        .collect();
        v.extend([service(&n.pendulum_forces), service(&n.joint_torques)]);
        v
    }

    /// The usage text (`--help`) and the user documentation (README.md, docs/) name the
    /// same topics, services and parameters as the code.
    #[test]
    fn usage_and_docs_name_the_same_interface() {
        let root = env!("CARGO_MANIFEST_DIR");
        let mut docs = std::fs::read_to_string(format!("{root}/README.md")).unwrap();
        for entry in std::fs::read_dir(format!("{root}/docs")).unwrap() {
            docs += &std::fs::read_to_string(entry.unwrap().path()).unwrap();
        }
        // The usage's topic columns: the first word after a section label, or on a
        // continuation line; "/tf, /tf_static" holds two.
        let mut listed = Vec::new();
        let mut section = "";
        for line in USAGE.lines() {
            let label = &line[..line.len().min(13)];
            if !label.trim().is_empty() {
                section = label.trim();
            }
            if ["subscribes", "publishes", "services"].contains(&section) && line.len() > 13 {
                let column = line[13..].split("  ").next().unwrap().trim();
                listed.extend(column.split(", ").map(str::to_string));
            }
        }
        let mut want = interface();
        want.sort();
        listed.sort();
        assert_eq!(listed, want, "the usage's topics and services");
        for name in interface() {
            assert!(docs.contains(&format!("`{name}`")), "the docs do not name `{name}`");
        }
        let parameters = &USAGE[USAGE.find("\nparameters").unwrap()..USAGE.find("\nenvironment").unwrap()];
        for p in settings::PARAMETER_NAMES {
            assert!(parameters.contains(p), "the usage does not name parameter {p}");
            assert!(docs.contains(&format!("`{p}`")), "the docs do not name parameter `{p}`");
        }
        // and the usage names no parameter the node does not have
        let words = parameters
            .split(|c: char| !(c.is_ascii_lowercase() || c == '_'))
            .filter(|w| w.contains('_') && !w.starts_with('_') && !w.ends_with('_'));
        for w in words {
            assert!(settings::PARAMETER_NAMES.contains(&w) || ["foot_centre", "base_footprint", "tf_static", "qos_overrides", "joint_states", "best_effort", "keep_last", "robot_state_publisher"].contains(&w), "the usage names '{w}'");
        }
    }
}
