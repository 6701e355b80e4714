//! Velocities of a stream of stamped joint positions, by finite differences, for inputs
//! that carry no velocities (e.g. a `sensor_msgs/JointState` with positions only).
//!
//! Backward differences with the previous sample: one sample of lag, no filtering, so a
//! noisy input gives noisy rates; measured velocities, when there are any, are always
//! better.

use crate::thesis::joints::{JointVector, Side, NUM_JOINTS};
use crate::thesis::pendulum::{difference_rates, PendulumCoords};
use nalgebra::Vector3;

/// One sample of what the estimator differentiates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Nanoseconds on any monotonic clock shared by the samples (a message stamp).
    pub stamp_ns: i64,
    pub q: JointVector,
    pub com: Vector3<f64>,
    /// The stance foot the pendulum coordinates are taken on.
    pub stance: Side,
    pub coords: PendulumCoords,
}

/// What a sample's velocities are, as far as they can be told.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Rates {
    pub qd: Option<JointVector>,
    pub com_velocity: Option<Vector3<f64>>,
    pub pendulum: Option<PendulumCoords>,
}

/// Why a sample got no rates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NoRates {
    /// The first sample: there is nothing to differentiate against.
    First,
    /// Its stamp is not after the previous one's (and it is not the same sample again).
    StampNotIncreasing,
}

/// Backward differences of consecutive samples.
#[derive(Clone, Copy, Debug, Default)]
pub struct FiniteDifferences {
    previous: Option<(Sample, Rates)>,
}

impl FiniteDifferences {
    pub fn new() -> FiniteDifferences {
        FiniteDifferences::default()
    }

    /// Forgets the previous sample (the next one starts afresh).
    pub fn reset(&mut self) {
        self.previous = None;
    }

    /// The rates of `s` from the previous sample; `s` becomes the previous one.
    ///
    /// A sample repeated with the same stamp and positions (one state arriving twice,
    /// e.g. from two publishers) keeps the rates it had. Across a change of stance foot
    /// the pendulum coordinates jump, so there are no pendulum rates there (the joint and
    /// CoM rates stay).
    pub fn update(&mut self, s: &Sample) -> Result<Rates, NoRates> {
        let result = match &self.previous {
            None => Err(NoRates::First),
            Some((prev, _)) if s.stamp_ns > prev.stamp_ns => {
                let dt = (s.stamp_ns - prev.stamp_ns) as f64 * 1e-9;
                let mut qd = JointVector::ZERO;
                for i in 0..NUM_JOINTS {
                    qd[i] = (s.q[i] - prev.q[i]) / dt;
                }
                let pendulum = (prev.stance == s.stance).then(|| difference_rates(&prev.coords, &s.coords, dt));
                Ok(Rates { qd: Some(qd), com_velocity: Some((s.com - prev.com) / dt), pendulum })
            }
            Some((prev, rates)) if s.stamp_ns == prev.stamp_ns && s.q == prev.q => Ok(*rates),
            Some(_) => Err(NoRates::StampNotIncreasing),
        };
        self.previous = Some((*s, result.unwrap_or_default()));
        result
    }

    /// Records a sample whose rates are known otherwise (measured velocities), so that a
    /// later sample without them differentiates against it.
    pub fn record(&mut self, s: &Sample, rates: Rates) {
        self.previous = Some((*s, rates));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(stamp_ns: i64, q0: f64, com_x: f64, stance: Side, phi: f64) -> Sample {
        let mut q = JointVector::ZERO;
        q[0] = q0;
        Sample {
            stamp_ns,
            q,
            com: Vector3::new(com_x, 0.0, -2.0),
            stance,
            coords: PendulumCoords { x: 0.0, y: 0.0, alpha: 0.1, phi, l: 2.0 },
        }
    }

    #[test]
    fn backward_differences() {
        let mut fd = FiniteDifferences::new();
        assert_eq!(fd.update(&sample(0, 0.0, 0.0, Side::Right, 0.0)), Err(NoRates::First));
        let r = fd.update(&sample(10_000_000, 0.02, 0.001, Side::Right, 0.03)).unwrap();
        assert!((r.qd.unwrap()[0] - 2.0).abs() < 1e-12);
        assert!((r.com_velocity.unwrap().x - 0.1).abs() < 1e-12);
        assert!((r.pendulum.unwrap().phi - 3.0).abs() < 1e-12);
        assert_eq!(r.qd.unwrap()[1], 0.0);
    }

    #[test]
    fn phi_is_differenced_across_the_branch_cut() {
        let pi = std::f64::consts::PI;
        let mut fd = FiniteDifferences::new();
        let _ = fd.update(&sample(0, 0.0, 0.0, Side::Left, pi - 0.01));
        let r = fd.update(&sample(1_000_000_000, 0.0, 0.0, Side::Left, -pi + 0.01)).unwrap();
        assert!((r.pendulum.unwrap().phi - 0.02).abs() < 1e-12);
    }

    #[test]
    fn repeats_stance_changes_and_stamps_going_back() {
        let mut fd = FiniteDifferences::new();
        let _ = fd.update(&sample(0, 0.0, 0.0, Side::Right, 0.0));
        let a = sample(1_000_000, 0.001, 0.0, Side::Right, 0.0);
        let ra = fd.update(&a).unwrap();
        // the same sample again keeps its rates
        assert_eq!(fd.update(&a), Ok(ra));
        // a new stance foot: joint and CoM rates, no pendulum rates
        let r = fd.update(&sample(2_000_000, 0.002, 0.0, Side::Left, 0.0)).unwrap();
        assert!(r.qd.is_some() && r.com_velocity.is_some() && r.pendulum.is_none());
        // an older stamp with other positions
        assert_eq!(fd.update(&sample(1_500_000, 0.0, 0.0, Side::Left, 0.0)), Err(NoRates::StampNotIncreasing));
        fd.reset();
        assert_eq!(fd.update(&sample(5, 0.0, 0.0, Side::Left, 0.0)), Err(NoRates::First));
    }

    #[test]
    fn recorded_samples_are_differenced_against() {
        let mut fd = FiniteDifferences::new();
        fd.record(&sample(0, 0.0, 0.0, Side::Right, 0.0), Rates::default());
        let r = fd.update(&sample(500_000_000, 0.5, 0.0, Side::Right, 0.0)).unwrap();
        assert!((r.qd.unwrap()[0] - 1.0).abs() < 1e-12);
    }
}
