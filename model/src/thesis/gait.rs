//! A demonstration walking motion: joint angles and velocities as smooth functions of
//! time, so the node has plausible live input without a robot. Legs alternate (half a
//! period apart); the knee bends only during its leg's swing; the ankle keeps the foot
//! roughly parallel to the ground; both hip rolls sway the pelvis over the stance foot.

use crate::thesis::joints::{JointVector, LegJoint, Side};
use std::f64::consts::{PI, TAU};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaitParams {
    /// Seconds per full stride (both legs).
    pub period: f64,
    /// Hip pitch amplitude (rad).
    pub hip_swing: f64,
    /// Peak knee bend during swing (rad, positive number; the knee bends backwards).
    pub knee_bend: f64,
    /// Hip roll amplitude of the lateral sway (rad).
    pub sway: f64,
}

impl Default for GaitParams {
    fn default() -> Self {
        GaitParams { period: 1.2, hip_swing: 0.35, knee_bend: 0.7, sway: 0.06 }
    }
}

/// (q, q̇) at time `t` seconds.
pub fn joint_state(p: &GaitParams, t: f64) -> (JointVector, JointVector) {
    let w = TAU / p.period;
    let mut q = JointVector::ZERO;
    let mut qd = JointVector::ZERO;
    for side in Side::BOTH {
        let phase = w * t + if side == Side::Left { PI } else { 0.0 };
        let (s, c) = phase.sin_cos();
        // Hip pitch leads the leg forward and back.
        let hip = p.hip_swing * s;
        let hip_d = p.hip_swing * w * c;
        // The knee bends in the swing half (while the hip moves forward: cos > 0),
        // smoothly: −k·max(0, cos)², whose derivative is continuous.
        let bend = c.max(0.0);
        let knee = -p.knee_bend * bend * bend;
        let knee_d = if c > 0.0 { 2.0 * p.knee_bend * c * s * w } else { 0.0 };
        // The ankle undoes the thigh and shank pitch so the sole stays level.
        let ankle = -(hip + knee);
        let ankle_d = -(hip_d + knee_d);
        // Sway: both rolls together, so the pelvis shifts sideways at the stride rate.
        let (ss, sc) = (w * t).sin_cos();
        let roll = p.sway * ss;
        let roll_d = p.sway * w * sc;
        for (joint, v, vd) in [
            (LegJoint::HipPitch, hip, hip_d),
            (LegJoint::HipRoll, roll, roll_d),
            (LegJoint::Knee, knee, knee_d),
            (LegJoint::Ankle, ankle, ankle_d),
        ] {
            q[joint.index(side)] = v;
            qd[joint.index(side)] = vd;
        }
    }
    (q, qd)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn velocities_are_the_derivatives_and_legs_alternate() {
        let p = GaitParams::default();
        for i in 0..500 {
            let t = i as f64 * 0.0137;
            let (_, qd) = joint_state(&p, t);
            let h = 1e-6;
            let (a, b) = (joint_state(&p, t + h).0, joint_state(&p, t - h).0);
            for k in 0..8 {
                assert!(((a[k] - b[k]) / (2.0 * h) - qd[k]).abs() < 1e-6, "joint {k} at {t}");
            }
            // Half a period later the legs have swapped.
            let (now, later) = (joint_state(&p, t).0, joint_state(&p, t + p.period / 2.0).0);
            assert!((now[0] - later[4]).abs() < 1e-12 && (now[2] - later[6]).abs() < 1e-12);
            // Knees never hyperextend.
            assert!(now[2] <= 0.0 && now[6] <= 0.0);
        }
    }
}
