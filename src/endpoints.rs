//! Topics, publishers, subscriptions and service QoS under resolved names, and publishing
//! that reports failures without flooding the log.

use crate::logging::{LogLevel, LogSink};
use crate::security::Denied;
use crate::throttle::Throttle;
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::{MessageTypeName, Name, Node, Publisher, QosProfile, Subscription};
use serde::Serialize;
use std::time::Instant;

/// Why an endpoint was not created.
#[derive(Debug)]
pub enum Refused {
    /// Access control: the enclave's permissions do not grant it (SROS2).
    Denied(String),
    Failed(String),
}

impl Refused {
    fn of(e: ros2_client::CreateError, what: impl FnOnce() -> String) -> Refused {
        if crate::security::is_denied(&e) {
            Refused::Denied(format!("{}: denied by access control ({e})", what()))
        } else {
            Refused::Failed(format!("{}: {e}", what()))
        }
    }
}

impl From<Refused> for String {
    fn from(r: Refused) -> String {
        match r {
            Refused::Denied(m) | Refused::Failed(m) => m,
        }
    }
}

/// An endpoint, or None when access control denies it (noted in `denied` as `what`, e.g.
/// "publish /com"), so that a program serves what its permissions allow; other failures
/// stay errors.
pub fn unless_denied<T>(r: Result<T, Refused>, denied: &mut Denied, what: impl FnOnce() -> String) -> Result<Option<T>, String> {
    match r {
        Ok(t) => Ok(Some(t)),
        Err(Refused::Denied(_)) => {
            denied.push(what());
            Ok(None)
        }
        Err(Refused::Failed(m)) => Err(m),
    }
}

fn try_topic(
    node: &Node,
    resolved: &str,
    package: &str,
    ty: &str,
    qos: &QosProfile,
) -> Result<ros2_client::dds::rustdds::Topic, Refused> {
    let name = Name::parse(resolved).map_err(|e| Refused::Failed(format!("topic name '{resolved}': {e}")))?;
    node.create_topic(&name, MessageTypeName::new(package, ty), qos).map_err(|e| Refused::of(e, || format!("topic '{resolved}'")))
}

/// A topic under its resolved (absolute) name.
pub fn topic(
    node: &Node,
    resolved: &str,
    package: &str,
    ty: &str,
    qos: &QosProfile,
) -> Result<ros2_client::dds::rustdds::Topic, String> {
    Ok(try_topic(node, resolved, package, ty, qos)?)
}

pub fn try_publisher<M: Serialize>(
    node: &mut Node,
    resolved: &str,
    package: &str,
    ty: &str,
    qos: QosProfile,
) -> Result<Publisher<M>, Refused> {
    let t = try_topic(node, resolved, package, ty, &qos)?;
    node.create_publisher(&t, Some(qos)).map_err(|e| Refused::of(e, || format!("publisher on '{resolved}'")))
}

pub fn publisher<M: Serialize>(
    node: &mut Node,
    resolved: &str,
    package: &str,
    ty: &str,
    qos: QosProfile,
) -> Result<Publisher<M>, String> {
    Ok(try_publisher(node, resolved, package, ty, qos)?)
}

/// As [`best_effort_subscription`], telling access control's refusal apart.
pub fn try_best_effort_subscription<M: 'static>(
    node: &mut Node,
    resolved: &str,
    package: &str,
    ty: &str,
    depth: usize,
) -> Result<Subscription<M>, Refused> {
    let qos = QosProfile::subscription_default()
        .reliability(Reliability::BestEffort)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth });
    let t = try_topic(node, resolved, package, ty, &qos)?;
    node.create_subscription::<M>(&t, Some(qos)).map_err(|e| Refused::of(e, || format!("subscription on '{resolved}'")))
}

/// A subscription's QoS, in the terms of rclcpp's QoS-override parameters.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ReaderQos {
    pub reliable: bool,
    pub transient_local: bool,
    pub keep_all: bool,
    pub depth: usize,
    /// Some qos_overrides parameter applied.
    pub overridden: bool,
}

impl ReaderQos {
    /// Bounds what a keep-last reader may hold (each sample up to the input size limit).
    pub const MAX_DEPTH: usize = 10_000;
}

/// A reader with the QoS rclcpp's override parameters give it ([`ReaderQos`]), telling
/// access control's refusal apart.
pub fn try_subscription_with<M: 'static>(
    node: &mut Node,
    resolved: &str,
    package: &str,
    ty: &str,
    q: ReaderQos,
) -> Result<Subscription<M>, Refused> {
    let qos = QosProfile::subscription_default()
        .reliability(if q.reliable { Reliability::Reliable { when_full: WhenFull::DEFAULT } } else { Reliability::BestEffort })
        .durability(if q.transient_local { Durability::TransientLocal } else { Durability::Volatile })
        .history(if q.keep_all { History::KeepAll } else { History::KeepLast { depth: q.depth as _ } });
    let t = try_topic(node, resolved, package, ty, &qos)?;
    node.create_subscription::<M>(&t, Some(qos)).map_err(|e| Refused::of(e, || format!("subscription on '{resolved}'")))
}

/// A best-effort reader keeping the last `depth`: it matches reliable and best-effort
/// writers alike, and never slows a reliable writer down.
pub fn best_effort_subscription<M: 'static>(
    node: &mut Node,
    resolved: &str,
    package: &str,
    ty: &str,
    depth: usize,
) -> Result<Subscription<M>, String> {
    Ok(try_best_effort_subscription(node, resolved, package, ty, depth)?)
}

/// A service server mapped as rmw_fastrtps maps them (Enhanced), telling access
/// control's refusal apart.
pub fn try_server<Req, Resp>(
    node: &mut Node,
    resolved: &str,
    package: &str,
    ty: &str,
) -> Result<ros2_client::Server<Req, Resp>, Refused>
where
    Req: ros2_client::Message + Clone + 'static,
    Resp: ros2_client::Message + 'static,
{
    let name = Name::parse(resolved).map_err(|e| Refused::Failed(format!("service name '{resolved}': {e}")))?;
    node.create_server::<Req, Resp>(
        ros2_client::ServiceMapping::Enhanced,
        &name,
        &ros2_client::ServiceTypeName::new(package, ty),
        service_qos(),
        service_qos(),
    )
    .map_err(|e| Refused::of(e, || format!("service '{resolved}'")))
}

/// Reliable, volatile, keeping the last `depth` (rclpy's default publisher): a reader that
/// stops acknowledging (a crashed subscriber, until its lease ends) only misses old
/// samples, as with Fast DDS (vendored RustDDS patch 7), and a congested socket drops the
/// sample (`WhenFull::Fail`) instead of stalling the caller.
pub fn reliable_volatile(depth: usize) -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Fail)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth })
}

/// tf2_ros's StaticTransformBroadcaster and robot_state_publisher's robot_description:
/// reliable, transient local, the last message only.
pub fn latched() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
}

/// Services, as rmw_fastrtps maps them.
pub fn service_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

/// " (n similar messages suppressed)", or nothing.
pub fn suppressed(n: u64) -> String {
    if n == 0 {
        String::new()
    } else {
        format!(" ({n} similar messages suppressed)")
    }
}

/// Publishes, reporting failures at most once per throttle period.
pub fn send<M: Serialize>(p: &Publisher<M>, m: M, topic: &str, throttle: &mut Throttle<1>, log: &dyn LogSink) {
    if let Err(e) = p.publish(m) {
        if let Some(n) = throttle.check(0, Instant::now()) {
            log.log(LogLevel::Warn, &format!("could not publish on {topic}: {e}{}", suppressed(n)));
        }
    }
}
