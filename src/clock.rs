//! The time the programs stamp their own messages with: the system clock, or with
//! `use_sim_time` the latest /clock (rosgraph_msgs/Clock). rcl reads zero until the first
//! /clock arrives; here callers can ask whether one has, so as not to publish at zero.

use ros2_client::builtin_interfaces::Time;
use std::sync::atomic::{AtomicBool, AtomicI64, Ordering};
use std::sync::Arc;

#[derive(Clone, Debug, Default)]
pub struct Clock {
    simulated: Option<Arc<SimTime>>,
}

#[derive(Debug, Default)]
struct SimTime {
    nanos: AtomicI64,
    received: AtomicBool,
}

impl Clock {
    pub fn new(use_sim_time: bool) -> Clock {
        Clock { simulated: use_sim_time.then(Arc::default) }
    }

    pub fn is_simulated(&self) -> bool {
        self.simulated.is_some()
    }

    /// Whether `now` means anything: always with the system clock, after the first
    /// /clock otherwise.
    pub fn has_time(&self) -> bool {
        self.simulated.as_ref().is_none_or(|s| s.received.load(Ordering::Acquire))
    }

    pub fn now(&self) -> Time {
        match &self.simulated {
            None => Time::now(),
            Some(s) => Time::from_nanos(s.nanos.load(Ordering::Acquire)),
        }
    }

    /// A /clock message. Returns true for the first one. A system clock ignores it.
    pub fn set(&self, t: Time) -> bool {
        let Some(s) = &self.simulated else { return false };
        s.nanos.store(t.to_nanos(), Ordering::Release);
        !s.received.swap(true, Ordering::AcqRel)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn simulated_time_follows_clock_messages() {
        let c = Clock::new(true);
        assert!(c.is_simulated() && !c.has_time());
        assert_eq!(c.now(), Time::ZERO);
        assert!(c.set(Time::new(5, 7)));
        assert!(!c.set(Time::new(6, 0)));
        assert!(c.has_time());
        assert_eq!(c.now(), Time::new(6, 0));
        // clones share the time
        assert_eq!(c.clone().now(), Time::new(6, 0));
    }

    #[test]
    fn the_system_clock_ignores_clock_messages() {
        let c = Clock::new(false);
        assert!(c.has_time() && !c.is_simulated());
        assert!(!c.set(Time::new(1, 0)));
        assert!(c.now().to_nanos() > Time::new(1_700_000_000, 0).to_nanos());
    }
}
