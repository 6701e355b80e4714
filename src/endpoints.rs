//! Topics, publishers, subscriptions and service QoS under resolved names, and publishing
//! that reports failures without flooding the log.

use crate::logging::{LogLevel, LogSink};
use crate::throttle::Throttle;
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::{MessageTypeName, Name, Node, Publisher, QosProfile, Subscription};
use serde::Serialize;
use std::time::Instant;

/// A topic under its resolved (absolute) name.
pub fn topic(
    node: &Node,
    resolved: &str,
    package: &str,
    ty: &str,
    qos: &QosProfile,
) -> Result<ros2_client::dds::rustdds::Topic, String> {
    let name = Name::parse(resolved).map_err(|e| format!("topic name '{resolved}': {e}"))?;
    node.create_topic(&name, MessageTypeName::new(package, ty), qos).map_err(|e| format!("topic '{resolved}': {e}"))
}

pub fn publisher<M: Serialize>(
    node: &mut Node,
    resolved: &str,
    package: &str,
    ty: &str,
    qos: QosProfile,
) -> Result<Publisher<M>, String> {
    let t = topic(node, resolved, package, ty, &qos)?;
    node.create_publisher(&t, Some(qos)).map_err(|e| format!("publisher on '{resolved}': {e}"))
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
    let qos = QosProfile::subscription_default()
        .reliability(Reliability::BestEffort)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth });
    let t = topic(node, resolved, package, ty, &qos)?;
    node.create_subscription::<M>(&t, Some(qos)).map_err(|e| format!("subscription on '{resolved}': {e}"))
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
