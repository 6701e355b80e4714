//! The JointState path (and the Imu input it depends on), run on RustDDS's event-loop thread.
//!
//! Handing each sample to the main thread and each output back costs two thread
//! wake-ups per JointState, more than the work itself. So the node installs
//! [`on_traffic`] as the participant's user-traffic hook
//! (`DomainParticipant::set_user_traffic_hook`, vendor/rustdds/PATCHES.md): it takes the
//! JointStates right where RustDDS has put them and its writes go out in the same loop
//! iteration. The async side (services, parameters, /clock, signals, the watchdog) shares
//! the engine through one mutex, which it takes only for a service call, a graph event or
//! /clock, so the hook almost never waits. The hook logs through a queue: a log line may
//! go to /rosout, and a write that can block does not belong on the event-loop thread.

use super::engine::Core;
use super::feet::{WrenchReason, NUM_WRENCH_REASONS};
use super::gravity::NUM_IMU_REASONS;
use super::input::{Rejected, NUM_REASONS};
use super::publishers::{Names, Publishers};
use crate::endpoints::suppressed;
use crate::logging::{LogLevel, LogSink};
use crate::msgs::{Imu, ImuInto, InWrenchStamped, JointState, JointStateInto, Refilled, Time, WrenchInto};
use crate::throttle::Throttle;
use futures::channel::mpsc::{UnboundedReceiver, UnboundedSender};
use ros2_client::Subscription;
use std::cell::RefCell;
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

const THROTTLE_PERIOD: Duration = Duration::from_secs(2);

/// The reader keeps the last 10; more takes than that in one wake-up would mean a
/// reader that keeps answering with errors, which must not hold the event loop.
const MAX_TAKES_PER_WAKE: usize = 64;

/// A JointState with more names than this is not kept as the buffer for the next one:
/// one huge message (the reader accepts up to 1 MiB) must not hold its memory for ever.
const KEEP_NAMES: usize = 256;

/// The engine and the state of its JointState path, behind the one lock both sides take.
pub struct Hot {
    pub core: Core,
    publishers: Publishers,
    names: Names,
    publish_throttle: Throttle<1>,
    drop_throttle: Throttle<NUM_REASONS>,
    rates_throttle: Throttle<1>,
    read_throttle: Throttle<4>,
    imu_throttle: Throttle<NUM_IMU_REASONS>,
    /// [left, right] × reason.
    wrench_throttle: [Throttle<NUM_WRENCH_REASONS>; 2],
    /// Since the latest measured contacts, a JointState had a stale wrench: the return to
    /// the sensors is worth a line (throttled, as the warnings are).
    stale: bool,
    fresh_throttle: Throttle<1>,
    first: bool,
    first_imu: bool,
}

/// The readers the hook takes from. The Imu (only with use_imu) and the foot wrenches
/// (only with foot_wrenches) come first in each wake-up: a JointState is resolved with
/// the latest orientation and wrenches.
pub struct Inputs {
    /// Taken into `buffer` ([`JointStateInto`]): no allocation per message.
    /// None when access control denies the subscription: the services still run.
    pub joint_states: Option<Subscription<Refilled>>,
    pub buffer: RefCell<JointState>,
    /// With use_imu; taken into `imu_buffer` ([`ImuInto`]).
    pub imu: Option<Subscription<Refilled>>,
    pub imu_buffer: RefCell<Imu>,
    /// With foot_wrenches: [left, right] sensors, taken into `wrench_buffers`.
    pub wrenches: [Option<Subscription<Refilled>>; 2],
    pub wrench_buffers: [RefCell<InWrenchStamped>; 2],
}

/// A poisoned lock means a panic on the other side, which already stops the node (the
/// watchdog sees the event-loop thread gone, or the main thread unwinds); the engine's
/// state is consistent between messages, so it is used as it is rather than panicking
/// again.
pub fn lock(hot: &Mutex<Hot>) -> MutexGuard<'_, Hot> {
    hot.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

impl Hot {
    pub fn new(core: Core, publishers: Publishers, names: Names) -> Hot {
        Hot {
            core,
            publishers,
            names,
            publish_throttle: Throttle::new(THROTTLE_PERIOD),
            drop_throttle: Throttle::new(THROTTLE_PERIOD),
            rates_throttle: Throttle::new(THROTTLE_PERIOD),
            read_throttle: Throttle::new(THROTTLE_PERIOD),
            imu_throttle: Throttle::new(THROTTLE_PERIOD),
            wrench_throttle: [Throttle::new(THROTTLE_PERIOD), Throttle::new(THROTTLE_PERIOD)],
            stale: false,
            fresh_throttle: Throttle::new(THROTTLE_PERIOD),
            first: true,
            first_imu: true,
        }
    }

    /// One JointState through the engine, its outputs published, what is worth saying logged.
    pub fn joint_state(&mut self, js: &JointState, log: &dyn LogSink) {
        let n = &self.names;
        let max_age = self.core.settings().contacts.max_age_ns as f64 * 1e-9;
        match self.core.process(js) {
            Ok(out) => {
                self.publishers.publish(out, n, &mut self.publish_throttle, log);
                for side in 0..2 {
                    let topic = &n.foot_wrench[side];
                    if let Some(age) = out.wrench_stale[side] {
                        self.stale = true;
                        if let Some(k) = self.wrench_throttle[side].check(WrenchReason::Stale as usize, Instant::now()) {
                            log.log(LogLevel::Warn, &format!("{}{}", stale_line(topic, age, max_age), suppressed(k)));
                        }
                    }
                    if let Some(f) = out.wrench_pulling[side] {
                        if let Some(k) = self.wrench_throttle[side].check(WrenchReason::Pulling as usize, Instant::now()) {
                            log.log(LogLevel::Warn, &format!("{}{}", pulling_line(topic, f), suppressed(k)));
                        }
                    }
                }
                if self.stale && out.has_contacts && out.contacts.source.as_str() == "force" {
                    self.stale = false;
                    if let Some(k) = self.fresh_throttle.check(0, Instant::now()) {
                        log.log(
                            LogLevel::Info,
                            &format!(
                                "fresh wrenches on {} and {}: contacts, CoP and ZMP measured{}",
                                n.foot_wrench[0],
                                n.foot_wrench[1],
                                suppressed(k)
                            ),
                        );
                    }
                }
                if self.first {
                    self.first = false;
                    log.log(
                        LogLevel::Info,
                        &format!(
                            "first valid JointState (stamp {}, {} velocities)",
                            stamp_text(js.header.stamp),
                            if js.velocity.is_empty() { "without" } else { "with" }
                        ),
                    );
                }
                if out.stamp_not_increasing {
                    if let Some(k) = self.rates_throttle.check(0, Instant::now()) {
                        log.log(
                            LogLevel::Warn,
                            &format!(
                                "JointState on {} without velocities and with a stamp ({}) not after the previous \
                                 one: {} and {} need velocities or increasing stamps, none published for it{}",
                                n.joint_states,
                                stamp_text(js.header.stamp),
                                n.com_velocity,
                                n.rates,
                                suppressed(k)
                            ),
                        );
                    }
                }
            }
            Err(Rejected { reason, message }) => {
                if let Some(k) = self.drop_throttle.check(reason as usize, Instant::now()) {
                    log.log(
                        LogLevel::Warn,
                        &format!("dropped a JointState on {}: {message}{}", n.joint_states, suppressed(k)),
                    );
                }
            }
        }
    }

    /// A new robot, between two JointStates: the engine replaced (which outputs are heard
    /// is the graph's, kept), the old robot's markers cleared. Returns the old engine, to
    /// be dropped outside the lock.
    pub fn rebuild(&mut self, core: Core, log: &dyn LogSink) -> Core {
        let heard = self.core.heard;
        let old = std::mem::replace(&mut self.core, core);
        self.core.heard = heard;
        self.first = true;
        self.publishers.clear_markers(old.root_frame(), &self.names, &mut self.publish_throttle, log);
        old
    }

    /// Which outputs have a subscriber, after a change of the graph.
    pub fn refresh(&mut self, node: &ros2_client::Node) {
        self.core.heard = self.publishers.refresh(node);
    }

    /// One Imu: the base orientation for the JointStates that follow.
    pub fn imu(&mut self, m: &Imu, log: &dyn LogSink) {
        match self.core.imu(m) {
            Ok(()) => {
                if self.first_imu {
                    self.first_imu = false;
                    log.log(
                        LogLevel::Info,
                        &format!("first valid Imu on {} (stamp {})", self.names.imu, stamp_text(m.header.stamp)),
                    );
                }
            }
            Err(e) => {
                if let Some(k) = self.imu_throttle.check(e.reason as usize, Instant::now()) {
                    log.log(LogLevel::Warn, &format!("dropped an Imu on {}: {}{}", self.names.imu, e.message, suppressed(k)));
                }
            }
        }
    }

    /// One foot's wrench (0 left, 1 right): the latest for the JointStates that follow.
    pub fn foot_wrench(&mut self, side: usize, m: &InWrenchStamped, log: &dyn LogSink) {
        if let Err(e) = self.core.foot_wrench(side, m) {
            if let Some(k) = self.wrench_throttle[side].check(e.reason as usize, Instant::now()) {
                log.log(
                    LogLevel::Warn,
                    &format!("dropped a wrench on {}: {}{}", self.names.foot_wrench[side], e.message, suppressed(k)),
                );
            }
        }
    }

    fn wrench_read_error(&mut self, side: usize, e: &dyn std::fmt::Display, log: &dyn LogSink) {
        if let Some(k) = self.read_throttle.check(2 + side, Instant::now()) {
            log.log(LogLevel::Warn, &format!("could not read a wrench on {}: {e}{}", self.names.foot_wrench[side], suppressed(k)));
        }
    }

    fn read_error(&mut self, imu: bool, e: &dyn std::fmt::Display, log: &dyn LogSink) {
        let (slot, what, topic) =
            if imu { (1, "an Imu", &self.names.imu) } else { (0, "a JointState", &self.names.joint_states) };
        if let Some(k) = self.read_throttle.check(slot, Instant::now()) {
            log.log(LogLevel::Warn, &format!("could not read {what} on {topic}: {e}{}", suppressed(k)));
        }
    }
}

/// The warning of a JointState whose latest wrench on `topic` is `age` s old (infinite:
/// none came; negative: stamped after it), beyond `max_age` (also `biped bag`'s).
pub fn stale_line(topic: &str, age: f64, max_age: f64) -> String {
    let what = if age.is_infinite() {
        format!("no valid wrench has arrived on {topic}")
    } else if age < 0.0 {
        format!("the latest wrench on {topic} is stamped {:.3} s after the JointState (another clock?)", -age)
    } else {
        format!("the latest wrench on {topic} is {age:.3} s older than the JointState")
    };
    format!(
        "{what} (foot_wrench_max_age {max_age} s): contacts from the kinematics and the ZMP from the model until fresh \
         wrenches come, no CoP"
    )
}

/// The warning of a wrench on `topic` whose normal force `f` pulls the foot into the ground.
pub fn pulling_line(topic: &str, f: f64) -> String {
    format!(
        "the wrench on {topic} pulls the foot into the ground (normal force {f:.1} N): is the sensor mounted the other \
         way? (foot_wrench_sign flips it)"
    )
}

/// The hook: every Imu, then every JointState the readers hold, through the engine.
/// Locks only when there is one (the hook also runs for datagrams of other topics and
/// for ACKNACKs).
pub fn on_traffic(hot: &Mutex<Hot>, inputs: &Inputs, log: &QueuedLog) {
    let mut guard: Option<MutexGuard<'_, Hot>> = None;
    if let Some(imu) = &inputs.imu {
        for _ in 0..MAX_TAKES_PER_WAKE {
            match imu.take_seed(ImuInto(&inputs.imu_buffer)) {
                Ok(Some((Refilled, _info))) => guard.get_or_insert_with(|| lock(hot)).imu(&inputs.imu_buffer.borrow(), log),
                Ok(None) => break,
                Err(e) => guard.get_or_insert_with(|| lock(hot)).read_error(true, &e, log),
            }
        }
    }
    for (side, reader) in inputs.wrenches.iter().enumerate() {
        let Some(reader) = reader else { continue };
        for _ in 0..MAX_TAKES_PER_WAKE {
            match reader.take_seed(WrenchInto(&inputs.wrench_buffers[side])) {
                Ok(Some((Refilled, _info))) => {
                    guard.get_or_insert_with(|| lock(hot)).foot_wrench(side, &inputs.wrench_buffers[side].borrow(), log)
                }
                Ok(None) => break,
                Err(e) => guard.get_or_insert_with(|| lock(hot)).wrench_read_error(side, &e, log),
            }
        }
    }
    let Some(joint_states) = &inputs.joint_states else { return };
    for _ in 0..MAX_TAKES_PER_WAKE {
        match joint_states.take_seed(JointStateInto(&inputs.buffer)) {
            Ok(Some((Refilled, _info))) => {
                let mut js = inputs.buffer.borrow_mut();
                guard.get_or_insert_with(|| lock(hot)).joint_state(&js, log);
                if js.name.len() > KEEP_NAMES {
                    *js = JointState::default();
                }
            }
            Ok(None) => break,
            Err(e) => guard.get_or_insert_with(|| lock(hot)).read_error(false, &e, log),
        }
    }
}

/// Log lines from the event-loop thread, for the async side to write.
pub struct QueuedLog(UnboundedSender<(LogLevel, String)>);

/// The queue; every line the hook sends is throttled, so it stays short.
pub fn log_queue() -> (QueuedLog, UnboundedReceiver<(LogLevel, String)>) {
    let (tx, rx) = futures::channel::mpsc::unbounded();
    (QueuedLog(tx), rx)
}

impl LogSink for QueuedLog {
    fn log(&self, level: LogLevel, msg: &str) {
        // Gone only once the async side has stopped, and then nobody would read it.
        let _ = self.0.unbounded_send((level, msg.to_string()));
    }
}

/// `sec.nanosec` of a stamp, as rcl prints one.
pub fn stamp_text(t: Time) -> String {
    let n = t.to_nanos();
    format!("{}.{:09}", n.div_euclid(1_000_000_000), n.rem_euclid(1_000_000_000))
}
