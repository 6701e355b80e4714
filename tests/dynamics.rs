//! Full-body dynamics checked against physics rather than against a copy of itself:
//! energy balance, the mass matrix as the Hessian of kinetic energy, the pendulum's
//! Lagrangian by finite differences, and ballistic flight under RK4.

mod common;

use biped_model::thesis::pendulum::{self, PendulumCoords, PendulumInputs, PendulumState};
use biped_model::thesis::rnea::{self, DynamicsWorkspace};
use biped_model::{thesis::chain, BaseState, Convention, Error, JointVector, Kinematics, Model};
use common::Rng;
use nalgebra::SVector;

fn models() -> Vec<Model> {
    let small = Model::from_file(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/config/small_biped.yaml"))).unwrap();
    assert!(small.has_inertia(), "the small biped exercises rotational inertia");
    vec![Model::thesis(), small]
}

fn sv(v: &JointVector) -> SVector<f64, 8> {
    SVector::from(v.0)
}

/// Kinetic energy Σ ½ m |ċ|² + ½ ωᵀ I ω from the kinematics alone: each link's CoM
/// velocity and angular velocity by central differences of forward kinematics along q̇
/// (ω from Ṙ Rᵀ), so that nothing of the mass matrix or of RNEA enters it.
fn kinetic_energy_from_kinematics(model: &Model, q: &JointVector, qd: &JointVector) -> f64 {
    let h = 1e-6;
    let at = |s: f64| {
        let mut qs = *q;
        for i in 0..8 {
            qs[i] += s * qd[i];
        }
        let mut kin = Kinematics::new();
        chain::forward_kinematics(model, &mut kin, &qs);
        kin
    };
    let (plus, minus, now) = (at(h), at(-h), at(0.0));
    let mut t = 0.0;
    for i in biped_model::Link::ALL {
        let v = (plus.link_com[i] - minus.link_com[i]) / (2.0 * h);
        let r = now.link_rotation[i];
        let w = (plus.link_rotation[i] - minus.link_rotation[i]) / (2.0 * h) * r.transpose();
        let omega = nalgebra::Vector3::new(w[(2, 1)] - w[(1, 2)], w[(0, 2)] - w[(2, 0)], w[(1, 0)] - w[(0, 1)]) * 0.5;
        let inertia = r * model.inertia(i) * r.transpose();
        t += 0.5 * model.mass(i) * v.norm_squared() + 0.5 * omega.dot(&(inertia * omega));
    }
    t
}

/// Total energy with the kinetic part from the kinematics alone (see above).
fn energy_from_kinematics(model: &Model, q: &JointVector, qd: &JointVector) -> f64 {
    let mut kin = Kinematics::new();
    chain::forward_kinematics(model, &mut kin, q);
    let potential: f64 = biped_model::Link::ALL.iter().map(|&i| model.mass(i) * model.gravity() * kin.link_com[i].z).sum();
    kinetic_energy_from_kinematics(model, q, qd) + potential
}

/// Along q(t) = q + q̇ t + ½ q̈ t², the power of the joint forces equals dE/dt, with E
/// from the kinematics alone (no mass matrix, no RNEA).
#[test]
fn joint_power_equals_rate_of_energy() {
    let mut rng = Rng(11);
    let mut ws = DynamicsWorkspace::new();
    for model in models() {
        for _ in 0..50 {
            let (q, qd, qdd) = (rng.joints(2.0), rng.joints(1.5), rng.joints(3.0));
            let tau = rnea::inverse_dynamics(&model, &mut ws, &q, &qd, &qdd).unwrap();
            let at = |t: f64, ws: &mut DynamicsWorkspace| {
                let mut qt = q;
                let mut qdt = qd;
                for i in 0..8 {
                    qt[i] += qd[i] * t + 0.5 * qdd[i] * t * t;
                    qdt[i] += qdd[i] * t;
                }
                let _ = ws;
                energy_from_kinematics(&model, &qt, &qdt)
            };
            let h = 1e-4;
            let de_dt = (at(h, &mut ws) - at(-h, &mut ws)) / (2.0 * h);
            let power = tau.dot(&qd);
            let scale = 1.0 + power.abs() + de_dt.abs();
            assert!((power - de_dt).abs() < 1e-5 * scale, "τ·q̇ = {power}, dE/dt = {de_dt}");
            // The library's own energy (from its mass matrix) agrees with the kinematic one.
            let e_lib = rnea::energy(&model, &mut ws, &q, &qd).unwrap();
            let e_kin = energy_from_kinematics(&model, &q, &qd);
            assert!((e_lib - e_kin).abs() < 1e-7 * (1.0 + e_kin.abs()), "E = {e_lib} vs {e_kin}");
        }
    }
}

#[test]
fn mass_matrix_gravity_and_rnea_are_consistent() {
    let mut rng = Rng(5);
    let mut ws = DynamicsWorkspace::new();
    for model in models() {
        for _ in 0..30 {
            let (q, qd, qdd) = (rng.joints(3.0), rng.joints(1.0), rng.joints(2.0));
            let mm = rnea::mass_matrix(&model, &mut ws, &q).unwrap();
            assert!((mm - mm.transpose()).norm() < 1e-12);
            assert!(mm.clone().cholesky().is_some(), "M(q) is positive definite");
            let gravity = rnea::gravity_torques(&model, &mut ws, &q).unwrap();
            let at_rest = rnea::inverse_dynamics(&model, &mut ws, &q, &JointVector::ZERO, &JointVector::ZERO).unwrap();
            common::assert_rel("g(q)", &gravity.0, &at_rest.0, 1e-12);
            // τ(q, 0, q̈) = M q̈ + g.
            let tau = rnea::inverse_dynamics(&model, &mut ws, &q, &JointVector::ZERO, &qdd).unwrap();
            let predicted = mm * sv(&qdd) + sv(&gravity);
            common::assert_rel("M q̈ + g", &tau.0, predicted.as_slice(), 1e-12);
            // ½ q̇ᵀ M q̇ is the kinetic energy Σ ½ m |ċ|² + ½ ωᵀ I ω of the links, whose
            // velocities come from differences of forward kinematics, not from M.
            let from_m = 0.5 * (sv(&qd).transpose() * mm * sv(&qd))[0];
            let from_kinematics = kinetic_energy_from_kinematics(&model, &q, &qd);
            assert!((from_m - from_kinematics).abs() < 1e-7 * (1.0 + from_m.abs()), "½ q̇ᵀ M q̇ = {from_m}, kinematics {from_kinematics}");
        }
    }
}

/// The floating mass matrix's columns are the floating RNEA's response to unit
/// accelerations with no velocity and no gravity.
#[test]
fn floating_mass_matrix_matches_floating_rnea_columns() {
    let mut rng = Rng(17);
    let mut ws = DynamicsWorkspace::new();
    for model in models() {
        let model = model.with_gravity(0.0);
        for _ in 0..10 {
            let q = rng.joints(3.0);
            let mm = rnea::mass_matrix_floating(&model, &mut ws, &q).unwrap();
            assert!((mm - mm.transpose()).norm() < 1e-12);
            let orientation = {
                let v: [f64; 4] = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
                let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
                v.map(|x| x / n)
            };
            for col in 0..14 {
                let mut base = BaseState { orientation, ..BaseState::default() };
                let mut qdd = JointVector::ZERO;
                if col < 6 {
                    base.acceleration[col] = 1.0;
                } else {
                    qdd[col - 6] = 1.0;
                }
                let (tau, wrench) = rnea::inverse_dynamics_floating(&model, &mut ws, &base, &q, &JointVector::ZERO, &qdd).unwrap();
                let mut got = wrench.to_vec();
                got.extend_from_slice(&tau.0);
                let want: Vec<f64> = mm.column(col).iter().copied().collect();
                common::assert_rel(&format!("column {col}"), &got, &want, 1e-12);
            }
        }
    }
}

/// A free-flying robot with no joint torque applied and no gravity conserves momentum:
/// the base wrench of the floating RNEA at zero joint torque is zero only for the
/// accelerations the dynamics allow; here, the inverse check: τ = 0 and wrench = 0 for
/// the motionless robot in free fall (base accelerating at −g).
#[test]
fn free_fall_needs_no_forces() {
    let mut ws = DynamicsWorkspace::new();
    let mut rng = Rng(23);
    for model in models() {
        let q = rng.joints(2.0);
        let orientation = [0.3, -0.1, 0.2, 0.9];
        let n = orientation.iter().map(|x: &f64| x * x).sum::<f64>().sqrt();
        let orientation = orientation.map(|x| x / n);
        let r = biped_model::so3::matrix_from_xyzw(&orientation);
        let g_local = r.transpose() * nalgebra::Vector3::new(0.0, 0.0, -model.gravity());
        let base = BaseState { orientation, acceleration: [g_local.x, g_local.y, g_local.z, 0.0, 0.0, 0.0], ..BaseState::default() };
        let (tau, wrench) = rnea::inverse_dynamics_floating(&model, &mut ws, &base, &q, &JointVector::ZERO, &JointVector::ZERO).unwrap();
        assert!(tau.0.iter().all(|t| t.abs() < 1e-12), "{tau:?}");
        assert!(wrench.iter().all(|t| t.abs() < 1e-12), "{wrench:?}");
    }
}

#[test]
fn dynamics_refuse_the_thesis_convention_and_bad_numbers() {
    let mut ws = DynamicsWorkspace::new();
    let thesis = Model::thesis().with_convention(Convention::Thesis);
    let z = JointVector::ZERO;
    assert_eq!(rnea::inverse_dynamics(&thesis, &mut ws, &z, &z, &z), Err(Error::NeedsChainedConvention));
    assert!(Error::NeedsChainedConvention.to_string().contains("chained"));
    let model = Model::thesis();
    let mut bad = z;
    bad[3] = f64::NAN;
    let err = rnea::inverse_dynamics(&model, &mut ws, &z, &bad, &z).unwrap_err();
    assert!(err.to_string().contains("qd[3]"), "{err}");
    let base = BaseState { orientation: [0.0; 4], ..BaseState::default() };
    assert!(rnea::inverse_dynamics_floating(&model, &mut ws, &base, &z, &z, &z).is_err());
}

fn lagrangian(q: &[f64; 5], qd: &[f64; 5], mass: f64, g: f64) -> f64 {
    let s = PendulumState { q: PendulumCoords::from_array(*q), qd: PendulumCoords::from_array(*qd) };
    // energy() is T + V; L = T − V.
    let v = mass * g * q[4] * q[2].cos();
    pendulum::energy(&s, mass, g) - 2.0 * v
}

/// Q_k = d/dt ∂L/∂q̇_k − ∂L/∂q_k by finite differences of L = ½M|Ṙ|² − M g l cosα.
#[test]
fn pendulum_forces_are_the_lagrangian_derivatives() {
    let mut rng = Rng(31);
    for _ in 0..40 {
        let q: [f64; 5] = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(0.1, 1.4), rng.uniform(-3.0, 3.0), rng.uniform(0.5, 3.0)];
        let qd: [f64; 5] = std::array::from_fn(|_| rng.uniform(-1.5, 1.5));
        let qdd: [f64; 5] = std::array::from_fn(|_| rng.uniform(-3.0, 3.0));
        let (mass, g) = (rng.uniform(1.0, 20.0), 9.80665);
        let exact = pendulum::generalized_forces(&PendulumCoords::from_array(q), &PendulumCoords::from_array(qd), &PendulumCoords::from_array(qdd), mass, g);
        let along = |t: f64| -> ([f64; 5], [f64; 5]) {
            (std::array::from_fn(|i| q[i] + qd[i] * t + 0.5 * qdd[i] * t * t), std::array::from_fn(|i| qd[i] + qdd[i] * t))
        };
        let h = 1e-4;
        let dl_dqd = |k: usize, t: f64| {
            let (qt, mut qdt) = along(t);
            let mut qdm = qdt;
            qdt[k] += h;
            qdm[k] -= h;
            (lagrangian(&qt, &qdt, mass, g) - lagrangian(&qt, &qdm, mass, g)) / (2.0 * h)
        };
        let fd: Vec<f64> = (0..5)
            .map(|k| {
                let ddt = (dl_dqd(k, h) - dl_dqd(k, -h)) / (2.0 * h);
                let (mut qp, mut qm) = (q, q);
                qp[k] += h;
                qm[k] -= h;
                let dl_dq = (lagrangian(&qp, &qd, mass, g) - lagrangian(&qm, &qd, mass, g)) / (2.0 * h);
                ddt - dl_dq
            })
            .collect();
        common::assert_rel("Lagrangian finite differences", &exact.to_array(), &fd, 1e-5);
    }
}

#[test]
fn pendulum_forward_dynamics_inverts_the_forces() {
    let mut rng = Rng(41);
    for _ in 0..100 {
        let q = PendulumCoords::from_array([rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(0.1, 3.0), rng.uniform(-3.0, 3.0), rng.uniform(0.2, 3.0)]);
        let qd = PendulumCoords::from_array(std::array::from_fn(|_| rng.uniform(-2.0, 2.0)));
        let qdd = PendulumCoords::from_array(std::array::from_fn(|_| rng.uniform(-2.0, 2.0)));
        let forces = pendulum::generalized_forces(&q, &qd, &qdd, 6.0, 9.80665);
        let inputs = PendulumInputs { support_acceleration: [qdd.x, qdd.y], q_alpha: forces.q_alpha, q_phi: forces.q_phi, f_l: forces.f_l };
        let (back, support) = pendulum::forward_dynamics(&q, &qd, &inputs, 6.0, 9.80665).unwrap();
        common::assert_rel("q̈", &back.to_array(), &qdd.to_array(), 1e-10);
        common::assert_rel("support forces", &support, &[forces.f_x, forces.f_y], 1e-10);
    }
}

/// With no leg force and no ankle torques the CoM flies ballistically:
/// RK4 must follow c(t) = c0 + v0 t − ½ g t² ẑ, and conserve energy.
#[test]
fn rk4_follows_a_ballistic_flight() {
    let (mass, g) = (5.0, 9.80665);
    let mut state = PendulumState {
        q: PendulumCoords { x: 0.0, y: 0.0, alpha: 0.6, phi: 0.4, l: 1.0 },
        qd: PendulumCoords { x: 0.0, y: 0.0, alpha: 0.3, phi: -0.2, l: 2.0 },
    };
    let c0 = state.q.com();
    let v0 = {
        let h = 1e-7;
        let mut ahead = state.q.to_array();
        for i in 0..5 {
            ahead[i] += state.qd.to_array()[i] * h;
        }
        (PendulumCoords::from_array(ahead).com() - c0) / h
    };
    let e0 = pendulum::energy(&state, mass, g);
    let dt = 1e-3;
    let steps = 200;
    for _ in 0..steps {
        state = pendulum::rk4_step(&state, &PendulumInputs::default(), mass, g, dt).unwrap();
    }
    let t = dt * steps as f64;
    let expected = c0 + v0 * t - nalgebra::Vector3::new(0.0, 0.0, 0.5 * g * t * t);
    assert!((state.q.com() - expected).norm() < 1e-6, "{:?} vs {:?}", state.q.com(), expected);
    assert!((pendulum::energy(&state, mass, g) - e0).abs() < 1e-8 * e0.abs().max(1.0));
}

#[test]
fn pendulum_requests_outside_the_domain_are_refused() {
    let q = PendulumCoords { l: 0.0, alpha: 0.3, ..Default::default() };
    let z = PendulumCoords::default();
    let err = pendulum::checked_generalized_forces(&q, &z, &z, 1.0, 9.8).unwrap_err();
    assert!(err.to_string().contains("l must be positive"), "{err}");
    let q = PendulumCoords { l: 1.0, alpha: f64::NAN, ..Default::default() };
    let err = pendulum::checked_generalized_forces(&q, &z, &z, 1.0, 9.8).unwrap_err();
    assert!(err.to_string().contains("q[2]"), "{err}");
    let q = PendulumCoords { l: 1.0, ..Default::default() };
    assert!(pendulum::checked_generalized_forces(&q, &z, &z, -1.0, 9.8).is_err());
    assert!(pendulum::forward_dynamics(&q, &z, &PendulumInputs::default(), 1.0, 9.8).is_err(), "vertical leg: φ undefined");
}

/// The robot's pendulum rates from joint velocities equal the time derivative of its
/// pendulum coordinates.
#[test]
fn robot_pendulum_rates_are_derivatives() {
    let mut rng = Rng(53);
    for convention in [Convention::Chained, Convention::Thesis] {
        for model in models() {
            let model = model.with_convention(convention);
            for pivot in [pendulum::Pivot::Ankle, pendulum::Pivot::Toe, pendulum::Pivot::FootCentre] {
                for stance in [pendulum::Stance::Left, pendulum::Stance::Right] {
                    let (q, qd) = (rng.joints(0.8), rng.joints(1.0));
                    let state = |q: &JointVector| {
                        let mut kin = Kinematics::new();
                        chain::forward_kinematics(&model, &mut kin, q);
                        (pendulum::robot_pendulum(&kin, stance, pivot).unwrap(), kin)
                    };
                    let (p, kin) = state(&q);
                    let rates = pendulum::robot_pendulum_rates(&model, &kin, &p, &qd);
                    let h = 1e-6;
                    let (mut qp, mut qm) = (q, q);
                    for i in 0..8 {
                        qp[i] += qd[i] * h;
                        qm[i] -= qd[i] * h;
                    }
                    let (a, b) = (state(&qp).0.coords.to_array(), state(&qm).0.coords.to_array());
                    let fd: Vec<f64> = (0..5).map(|i| (a[i] - b[i]) / (2.0 * h)).collect();
                    common::assert_rel("pendulum rates", &rates.to_array(), &fd, 1e-6);
                }
            }
        }
    }
}

#[test]
fn auto_stance_picks_the_lower_foot() {
    let model = Model::thesis();
    let mut q = JointVector::ZERO;
    q[2] = -1.0; // right knee bent: the right foot rises
    let mut kin = Kinematics::new();
    chain::forward_kinematics(&model, &mut kin, &q);
    let p = pendulum::robot_pendulum(&kin, pendulum::Stance::Auto, pendulum::Pivot::FootCentre).unwrap();
    assert_eq!(p.stance, biped_model::Side::Left);
    // Standing straight, the CoM (x = 0) is above the pelvis centre, P = 1 beside the foot.
    q[2] = 0.0;
    chain::forward_kinematics(&model, &mut kin, &q);
    let p = pendulum::robot_pendulum(&kin, pendulum::Stance::Left, pendulum::Pivot::Ankle).unwrap();
    let d = kin.com - p.pivot;
    assert!((p.coords.l - d.norm()).abs() < 1e-14);
    // CoM (0, y_c, −2) with y_c = Σ m y / M = 2 · 0.5 · 0.25 / 6 (the feet point forward);
    // the left ankle at (−1, 0, −4): 1 m to the right of it, 2 m up.
    let y_c: f64 = 0.25 / 6.0;
    assert!((p.coords.phi - y_c.atan2(1.0)).abs() < 1e-14);
    assert!((p.coords.alpha - (1.0f64 + y_c * y_c).sqrt().atan2(2.0)).abs() < 1e-14);
}

#[test]
fn difference_rates_wrap_the_azimuth() {
    let a = PendulumCoords { x: 0.0, y: 1.0, alpha: 0.2, phi: 3.1, l: 2.0 };
    let b = PendulumCoords { x: 0.1, y: 0.9, alpha: 0.3, phi: -3.1, l: 2.2 };
    let r = pendulum::difference_rates(&a, &b, 0.1);
    let tau = std::f64::consts::TAU;
    common::assert_close("rates", &r.to_array(), &[1.0, -1.0, 1.0, (tau - 6.2) / 0.1, 2.0], 1e-9);
    let back = pendulum::difference_rates(&b, &a, 0.1);
    assert!((back.phi + r.phi).abs() < 1e-9);
    assert!((pendulum::difference_rates(&a, &PendulumCoords { phi: 3.35, ..a }, 1.0).phi - 0.25).abs() < 1e-12);
}
