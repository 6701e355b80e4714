//! The robot as an inverted pendulum (eqs 29–43, 104–111): support point A = (x_A, y_A)
//! on the floor, leg polar angle α from the vertical, azimuth φ from +x, length l.
//! CoM (eq 32): (x_A + l sinα cosφ, y_A + l sinα sinφ, l cosα).

use crate::thesis::chain::{leg_differentials, Kinematics};
use crate::thesis::com::com_velocity;
use crate::error::{check_finite, Error};
use crate::thesis::joints::{JointVector, LegPoint, Side};
use crate::thesis::model::Model;
use crate::spatial::so3::sin_cos;
use nalgebra::Vector3;

/// q = (x_A, y_A, α, φ, l), or any of its time derivatives.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct PendulumCoords {
    pub x: f64,
    pub y: f64,
    pub alpha: f64,
    pub phi: f64,
    pub l: f64,
}

impl PendulumCoords {
    pub fn from_array(a: [f64; 5]) -> PendulumCoords {
        PendulumCoords { x: a[0], y: a[1], alpha: a[2], phi: a[3], l: a[4] }
    }
    pub fn to_array(self) -> [f64; 5] {
        [self.x, self.y, self.alpha, self.phi, self.l]
    }
    /// The CoM position (eq 32).
    pub fn com(&self) -> Vector3<f64> {
        let (sa, ca) = sin_cos(self.alpha);
        let (sp, cp) = sin_cos(self.phi);
        Vector3::new(self.x + self.l * sa * cp, self.y + self.l * sa * sp, self.l * ca)
    }
}

/// The generalized forces Q_k = d/dt ∂L/∂q̇_k − ∂L/∂q_k of L = ½M|Ṙ|² − M g l cosα.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct PendulumForces {
    pub f_x: f64,
    pub f_y: f64,
    pub q_alpha: f64,
    pub q_phi: f64,
    pub f_l: f64,
}

impl PendulumForces {
    pub fn to_array(self) -> [f64; 5] {
        [self.f_x, self.f_y, self.q_alpha, self.q_phi, self.f_l]
    }
}

/// The generalized forces for a trajectory point, with the corrected gravity terms:
/// F_x = eq 107, F_y = eq 108, Q_φ = eq 110 as printed; Q_α and F_l are eqs 109 and 111
/// with the potential M g l cosα (SPEC.md, errata).
///
/// Written as Q = M Jᵀ(R̈ + g ẑ) in the orthonormal frame (e, e_α, e_φ) of the leg, where
/// the CoM acceleration's components are the familiar spherical ones; this shares every
/// product between the five forces. Not checked here (the hot path): see
/// [`checked_generalized_forces`].
#[inline]
pub fn generalized_forces(q: &PendulumCoords, qd: &PendulumCoords, qdd: &PendulumCoords, mass: f64, g: f64) -> PendulumForces {
    let (sa, ca) = sin_cos(q.alpha);
    let (sp, cp) = sin_cos(q.phi);
    let l = q.l;
    let phid2 = qd.phi * qd.phi;
    // Support acceleration along the leg's horizontal direction and across it.
    let a_radial = qdd.x * cp + qdd.y * sp;
    let a_across = qdd.y * cp - qdd.x * sp;
    // CoM acceleration relative to A, along e, e_α, e_φ.
    let along_e = qdd.l - l * (qd.alpha * qd.alpha + sa * sa * phid2);
    let along_alpha = l * qdd.alpha + 2.0 * qd.l * qd.alpha - l * sa * ca * phid2;
    let along_phi = sa * (l * qdd.phi + 2.0 * qd.l * qd.phi) + 2.0 * l * qd.alpha * qd.phi * ca;
    // The relative part, back in x and y.
    let horizontal = sa * along_e + ca * along_alpha;
    PendulumForces {
        f_x: mass * (qdd.x + cp * horizontal - sp * along_phi),
        f_y: mass * (qdd.y + sp * horizontal + cp * along_phi),
        q_alpha: mass * l * (along_alpha + ca * a_radial - g * sa),
        q_phi: mass * l * sa * (along_phi + a_across),
        f_l: mass * (along_e + sa * a_radial + g * ca),
    }
}

/// [`generalized_forces`] after checking the request: finite numbers, l > 0, M > 0, g ≥ 0.
pub fn checked_generalized_forces(
    q: &PendulumCoords,
    qd: &PendulumCoords,
    qdd: &PendulumCoords,
    mass: f64,
    g: f64,
) -> Result<PendulumForces, Error> {
    check_finite("q", &q.to_array())?;
    check_finite("q_dot", &qd.to_array())?;
    check_finite("q_ddot", &qdd.to_array())?;
    check_domain(q, mass, g)?;
    let forces = generalized_forces(q, qd, qdd, mass, g);
    check_result("pendulum forces", &forces.to_array())?;
    Ok(forces)
}

/// Finite inputs can still overflow (1e300 squared); say so rather than return inf/NaN.
pub(crate) fn check_result(what: &str, values: &[f64]) -> Result<(), Error> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(Error::Domain(format!("{what} overflow: the inputs are too large to give finite values")))
    }
}

fn check_domain(q: &PendulumCoords, mass: f64, g: f64) -> Result<(), Error> {
    if !(q.l > 0.0) {
        return Err(Error::Domain(format!("pendulum length l must be positive, got {}", q.l)));
    }
    if !(mass.is_finite() && mass > 0.0) {
        return Err(Error::Domain(format!("mass must be positive, got {mass}")));
    }
    if !(g.is_finite() && g >= 0.0) {
        return Err(Error::Domain(format!("gravity must be finite and not negative, got {g}")));
    }
    Ok(())
}

/// What drives the pendulum: the support's acceleration is prescribed (the point foot
/// rolls or stays put), the leg is driven by Q_α, Q_φ (ankle torques) and F_l (leg force).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct PendulumInputs {
    pub support_acceleration: [f64; 2],
    pub q_alpha: f64,
    pub q_phi: f64,
    pub f_l: f64,
}

/// q̈ under `inputs`, and the horizontal support forces (F_x, F_y) that motion needs.
/// The (α, φ, l) block of the mass matrix is M diag(l², l² sin²α, 1), so this inverts
/// [`generalized_forces`] exactly; it is singular at sinα = 0, where φ is undefined.
pub fn forward_dynamics(
    q: &PendulumCoords,
    qd: &PendulumCoords,
    inputs: &PendulumInputs,
    mass: f64,
    g: f64,
) -> Result<(PendulumCoords, [f64; 2]), Error> {
    check_domain(q, mass, g)?;
    let sa = q.alpha.sin();
    if sa.abs() < 1e-9 {
        return Err(Error::Domain(format!("the leg is vertical (sin α = {sa:e}): the azimuth φ is undefined")));
    }
    let mut qdd = PendulumCoords {
        x: inputs.support_acceleration[0],
        y: inputs.support_acceleration[1],
        ..Default::default()
    };
    // The forces are affine in (α̈, φ̈, l̈) with the diagonal mass block above, so the bias
    // is the force at zero leg acceleration.
    let bias = generalized_forces(q, qd, &qdd, mass, g);
    let l2 = q.l * q.l;
    qdd.alpha = (inputs.q_alpha - bias.q_alpha) / (mass * l2);
    qdd.phi = (inputs.q_phi - bias.q_phi) / (mass * l2 * sa * sa);
    qdd.l = (inputs.f_l - bias.f_l) / mass;
    let full = generalized_forces(q, qd, &qdd, mass, g);
    Ok((qdd, [full.f_x, full.f_y]))
}

/// (q, q̇) of the pendulum.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct PendulumState {
    pub q: PendulumCoords,
    pub qd: PendulumCoords,
}

/// One classical Runge–Kutta step of length `dt` under constant `inputs`.
pub fn rk4_step(state: &PendulumState, inputs: &PendulumInputs, mass: f64, g: f64, dt: f64) -> Result<PendulumState, Error> {
    let deriv = |s: &PendulumState| -> Result<([f64; 5], [f64; 5]), Error> {
        let (qdd, _) = forward_dynamics(&s.q, &s.qd, inputs, mass, g)?;
        Ok((s.qd.to_array(), qdd.to_array()))
    };
    let offset = |s: &PendulumState, k: &([f64; 5], [f64; 5]), h: f64| {
        let (mut q, mut qd) = (s.q.to_array(), s.qd.to_array());
        for i in 0..5 {
            q[i] += h * k.0[i];
            qd[i] += h * k.1[i];
        }
        PendulumState { q: PendulumCoords::from_array(q), qd: PendulumCoords::from_array(qd) }
    };
    let k1 = deriv(state)?;
    let k2 = deriv(&offset(state, &k1, dt / 2.0))?;
    let k3 = deriv(&offset(state, &k2, dt / 2.0))?;
    let k4 = deriv(&offset(state, &k3, dt))?;
    let (mut q, mut qd) = (state.q.to_array(), state.qd.to_array());
    for i in 0..5 {
        q[i] += dt / 6.0 * (k1.0[i] + 2.0 * k2.0[i] + 2.0 * k3.0[i] + k4.0[i]);
        qd[i] += dt / 6.0 * (k1.1[i] + 2.0 * k2.1[i] + 2.0 * k3.1[i] + k4.1[i]);
    }
    Ok(PendulumState { q: PendulumCoords::from_array(q), qd: PendulumCoords::from_array(qd) })
}

/// Total energy ½M|Ṙ|² + M g l cosα: conserved when the inputs do no work.
pub fn energy(state: &PendulumState, mass: f64, g: f64) -> f64 {
    let (q, qd) = (&state.q, &state.qd);
    let (sa, ca) = (q.alpha.sin(), q.alpha.cos());
    let (sp, cp) = (q.phi.sin(), q.phi.cos());
    let e = Vector3::new(sa * cp, sa * sp, ca);
    let e_alpha = Vector3::new(ca * cp, ca * sp, -sa);
    let e_phi = Vector3::new(-sp, cp, 0.0);
    let v = Vector3::new(qd.x, qd.y, 0.0) + e * qd.l + e_alpha * (q.l * qd.alpha) + e_phi * (q.l * sa * qd.phi);
    0.5 * mass * v.norm_squared() + mass * g * q.l * ca
}

/// Which foot carries the robot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stance {
    Right,
    Left,
    /// The foot whose pivot is lower.
    Auto,
}

impl Stance {
    pub fn parse(s: &str) -> Result<Stance, Error> {
        match s {
            "right" => Ok(Stance::Right),
            "left" => Ok(Stance::Left),
            "auto" => Ok(Stance::Auto),
            other => Err(Error::InvalidValue {
                key: "stance_side".into(),
                value: format!("'{other}'"),
                reason: "must be 'left', 'right' or 'auto'".into(),
            }),
        }
    }
}

/// Where on the stance foot the pendulum pivots.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pivot {
    Ankle,
    Toe,
    /// Midpoint of ankle and toe (the default).
    FootCentre,
}

impl Pivot {
    pub fn parse(s: &str) -> Result<Pivot, Error> {
        match s {
            "ankle" => Ok(Pivot::Ankle),
            "toe" => Ok(Pivot::Toe),
            "foot_centre" | "foot_center" | "centre" | "center" => Ok(Pivot::FootCentre),
            other => Err(Error::InvalidValue {
                key: "pivot".into(),
                value: format!("'{other}'"),
                reason: "must be 'ankle', 'toe' or 'foot_centre'".into(),
            }),
        }
    }

    pub fn point(self, kin: &Kinematics, side: Side) -> Vector3<f64> {
        let ankle = kin.point(side, LegPoint::Ankle);
        let toe = kin.point(side, LegPoint::Toe);
        match self {
            Pivot::Ankle => ankle,
            Pivot::Toe => toe,
            Pivot::FootCentre => (ankle + toe) * 0.5,
        }
    }
}

/// The pendulum the robot is at `kin`: A on the stance foot, the CoM its bob.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotPendulum {
    pub stance: Side,
    /// A in the frame of `kin` (the ground frame shares its axes; z = 0 at A).
    pub pivot: Vector3<f64>,
    pub coords: PendulumCoords,
}

pub fn robot_pendulum(kin: &Kinematics, stance: Stance, pivot: Pivot) -> Result<RobotPendulum, Error> {
    let side = match stance {
        Stance::Right => Side::Right,
        Stance::Left => Side::Left,
        Stance::Auto => {
            if pivot.point(kin, Side::Left).z < pivot.point(kin, Side::Right).z {
                Side::Left
            } else {
                Side::Right
            }
        }
    };
    let a = pivot.point(kin, side);
    let d = kin.com - a;
    let l = d.norm();
    if !(l > 0.0) {
        return Err(Error::Domain("the CoM coincides with the pivot: the pendulum is undefined".into()));
    }
    let coords = PendulumCoords {
        x: a.x,
        y: a.y,
        alpha: (d.z / l).clamp(-1.0, 1.0).acos(),
        phi: d.y.atan2(d.x),
        l,
    };
    Ok(RobotPendulum { stance: side, pivot: a, coords })
}

/// (ẋ_A, ẏ_A, α̇, φ̇, l̇) from joint velocities: the CoM and pivot velocities through their
/// Jacobians, then the spherical coordinates' rates. φ̇ is 0 where the leg is vertical.
pub fn robot_pendulum_rates(model: &Model, kin: &Kinematics, pendulum: &RobotPendulum, qd: &JointVector) -> PendulumCoords {
    pendulum_rates_with(kin, pendulum, qd, &com_velocity(model, kin, qd))
}

/// As [`robot_pendulum_rates`], given the CoM velocity at the same state (a caller that
/// publishes it has it already: the CoM Jacobian is the larger half of the work).
pub fn pendulum_rates_with(
    kin: &Kinematics,
    pendulum: &RobotPendulum,
    qd: &JointVector,
    com_vel: &Vector3<f64>,
) -> PendulumCoords {
    let pivot_vel = pivot_velocity(kin, pendulum, qd);
    let mut rates = spherical_rates(&(kin.com - pendulum.pivot), &(com_vel - pivot_vel));
    rates.x = pivot_vel.x;
    rates.y = pivot_vel.y;
    rates
}

/// The pivot's velocity in the frame of `kin`, through its stance leg's joints.
pub fn pivot_velocity(kin: &Kinematics, pendulum: &RobotPendulum, qd: &JointVector) -> Vector3<f64> {
    let diff = leg_differentials(kin, pendulum.stance);
    let j0 = pendulum.stance.first_joint();
    let mut pivot_vel = Vector3::zeros();
    for k in 0..4 {
        pivot_vel += diff.foot_point(kin, pendulum.stance, &pendulum.pivot, k) * qd[j0 + k];
    }
    pivot_vel
}

/// Rates between two samples `dt` seconds apart (backward difference), for joint states
/// that carry no velocities. φ is an azimuth: its difference is wrapped into (−π, π], so a
/// leg passing φ = ±π does not read as a spin.
pub fn difference_rates(previous: &PendulumCoords, current: &PendulumCoords, dt: f64) -> PendulumCoords {
    let wrapped = (current.phi - previous.phi + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    PendulumCoords {
        x: (current.x - previous.x) / dt,
        y: (current.y - previous.y) / dt,
        alpha: (current.alpha - previous.alpha) / dt,
        phi: wrapped / dt,
        l: (current.l - previous.l) / dt,
    }
}

/// (α̇, φ̇, l̇) of d = l (sinα cosφ, sinα sinφ, cosα) moving at ḋ (x, y left zero).
pub fn spherical_rates(d: &Vector3<f64>, dd: &Vector3<f64>) -> PendulumCoords {
    let l2 = d.norm_squared();
    let l = l2.sqrt();
    let rho2 = d.x * d.x + d.y * d.y;
    let rho = rho2.sqrt();
    let l_dot = d.dot(dd) / l;
    // α = atan2(ρ, d_z) stays regular through the vertical, unlike acos(d_z / l).
    let (alpha_dot, phi_dot) = if rho > 1e-12 * l {
        let rho_dot = (d.x * dd.x + d.y * dd.y) / rho;
        ((d.z * rho_dot - rho * dd.z) / l2, (d.x * dd.y - d.y * dd.x) / rho2)
    } else {
        (Vector3::new(dd.x, dd.y, 0.0).norm() / l, 0.0)
    };
    PendulumCoords { x: 0.0, y: 0.0, alpha: alpha_dot, phi: phi_dot, l: l_dot }
}

/// The capture point of the linear inverted pendulum: ξ = c + ċ/ω with ω = √(g/h), h the
/// CoM height above the ground at `ground_z`. Returned on the ground (z = `ground_z`);
/// `None` when the CoM is not above the ground or g is zero.
pub fn capture_point(com: &Vector3<f64>, com_velocity: &Vector3<f64>, ground_z: f64, g: f64) -> Option<Vector3<f64>> {
    let h = com.z - ground_z;
    if !(h > 0.0 && g > 0.0) {
        return None;
    }
    let omega = (g / h).sqrt();
    Some(Vector3::new(com.x + com_velocity.x / omega, com.y + com_velocity.y / omega, ground_z))
}
