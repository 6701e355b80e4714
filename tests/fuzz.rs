//! Robustness: the config parser and every model entry point take arbitrary input
//! (garbage YAML, mutated descriptions, NaN, infinities, huge angles) without panicking;
//! checked entry points refuse what is not finite.

use biped_model::pendulum::{self, PendulumCoords, Pivot, Stance};
use biped_model::rnea::{self, DynamicsWorkspace};
use biped_model::{chain, com, BaseState, JointVector, Kinematics, Model, RobotDescription};
use proptest::prelude::*;

const THESIS: &str = include_str!("../config/thesis.yaml");

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -10.0f64..10.0,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(0.0),
        1 => Just(1e300),
        1 => Just(-1e-300),
        1 => proptest::num::f64::ANY,
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 20_000, ..ProptestConfig::default() })]

    /// Any text: a description or an error, never a panic.
    #[test]
    fn parser_survives_any_text(text in "\\PC{0,200}") {
        let _ = RobotDescription::from_yaml(&text);
    }

    /// The thesis file with one value replaced by anything: valid descriptions build a
    /// model whose kinematics are finite at zero angles; invalid ones are refused.
    #[test]
    fn parser_survives_mutated_descriptions(line in 0usize..30, value in prop_oneof![
        any_f64().prop_map(|v| format!("{v}")),
        "[a-z_]{0,12}".prop_map(|s| s),
        Just("[1, 2, 3]".to_string()),
        Just("{}".to_string()),
        Just("~".to_string()),
        Just("-".to_string()),
    ]) {
        let lines: Vec<&str> = THESIS.lines().collect();
        let i = line % lines.len();
        let mutated: String = lines.iter().enumerate().map(|(k, l)| {
            if k == i {
                match l.split_once(':') {
                    Some((key, _)) => format!("{key}: {value}\n"),
                    None => format!("{value}\n"),
                }
            } else {
                format!("{l}\n")
            }
        }).collect();
        if let Ok(d) = RobotDescription::from_yaml(&mutated) {
            let model = Model::new(d).expect("a validated description builds");
            let mut kin = Kinematics::new();
            chain::forward_kinematics(&model, &mut kin, &JointVector::ZERO);
            prop_assert!(kin.com.iter().all(|v| v.is_finite()));
        }
    }

    /// Arbitrary numbers into every algorithm: no panic; checked ones reject non-finite input.
    #[test]
    fn model_entry_points_survive_any_numbers(
        q in proptest::array::uniform8(any_f64()),
        qd in proptest::array::uniform8(any_f64()),
        base in proptest::array::uniform6(any_f64()),
        p in proptest::array::uniform5(any_f64()),
    ) {
        let model = Model::thesis();
        let (q, qd) = (JointVector(q), JointVector(qd));
        let mut kin = Kinematics::new();
        chain::forward_kinematics(&model, &mut kin, &q);
        let _ = com::com_jacobian(&model, &kin);
        let _ = com::com_velocity(&model, &kin, &qd);
        if let Ok(robot) = pendulum::robot_pendulum(&kin, Stance::Auto, Pivot::FootCentre) {
            let _ = pendulum::robot_pendulum_rates(&model, &kin, &robot, &qd);
        }
        let mut ws = DynamicsWorkspace::new();
        let finite = q.first_non_finite().is_none() && qd.first_non_finite().is_none();
        match rnea::inverse_dynamics(&model, &mut ws, &q, &qd, &qd) {
            Ok(tau) => prop_assert!(finite && tau.first_non_finite().is_none()),
            Err(e) => prop_assert!(!finite || e.to_string().contains("overflow"), "{}", e),
        }
        let b = BaseState { orientation: [base[0], base[1], base[2], base[3]], velocity: base, acceleration: base, ..BaseState::default() };
        if let Ok((tau, wrench)) = rnea::inverse_dynamics_floating(&model, &mut ws, &b, &q, &qd, &qd) {
            prop_assert!(tau.first_non_finite().is_none() && wrench.iter().all(|v| v.is_finite()));
        }
        let _ = rnea::mass_matrix(&model, &mut ws, &q);
        let _ = rnea::mass_matrix_floating(&model, &mut ws, &q);
        let _ = rnea::gravity_torques(&model, &mut ws, &q);
        let c = PendulumCoords::from_array(p);
        let r = pendulum::checked_generalized_forces(&c, &c, &c, 6.0, 9.8);
        if p.iter().any(|v| !v.is_finite()) || !(p[4] > 0.0) {
            prop_assert!(r.is_err());
        } else if let Ok(f) = r {
            prop_assert!(f.to_array().iter().all(|v| v.is_finite()));
        }
        let _ = pendulum::forward_dynamics(&c, &c, &pendulum::PendulumInputs::default(), 6.0, 9.8);
        let _ = pendulum::capture_point(&kin.com, &kin.com, p[0], p[1]);
        let _ = model.joint_vector_from_names(&["right_knee", "x"], &[p[0], p[1]], "position", true);
    }
}
