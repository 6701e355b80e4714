//! Rate-limited warnings: at most one line per reason per period, with the number of
//! occurrences that were not reported in between.

use std::time::{Duration, Instant};

#[derive(Clone, Debug)]
pub struct Throttle<const N: usize> {
    period: Duration,
    last: [Option<Instant>; N],
    suppressed: [u64; N],
}

impl<const N: usize> Throttle<N> {
    pub fn new(period: Duration) -> Throttle<N> {
        Throttle { period, last: [None; N], suppressed: [0; N] }
    }

    /// Whether to report an occurrence of `reason` at `now`: `Some(k)` with the number of
    /// occurrences swallowed since the last report, or `None` to stay quiet.
    pub fn check(&mut self, reason: usize, now: Instant) -> Option<u64> {
        let due = match self.last[reason] {
            None => true,
            Some(t) => now.saturating_duration_since(t) >= self.period,
        };
        if due {
            self.last[reason] = Some(now);
            Some(std::mem::take(&mut self.suppressed[reason]))
        } else {
            self.suppressed[reason] += 1;
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_report_per_period_per_reason() {
        let t0 = Instant::now();
        let ms = |n| t0 + Duration::from_millis(n);
        let mut t = Throttle::<2>::new(Duration::from_secs(2));
        assert_eq!(t.check(0, ms(0)), Some(0));
        assert_eq!(t.check(0, ms(10)), None);
        assert_eq!(t.check(0, ms(1999)), None);
        // another reason is independent
        assert_eq!(t.check(1, ms(500)), Some(0));
        assert_eq!(t.check(0, ms(2000)), Some(2));
        assert_eq!(t.check(0, ms(2001)), None);
        assert_eq!(t.check(0, ms(5000)), Some(1));
        assert_eq!(t.check(1, ms(5000)), Some(0));
    }
}
