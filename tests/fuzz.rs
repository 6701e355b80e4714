//! Robustness: the config parser and every model entry point take arbitrary input
//! (garbage YAML, mutated descriptions, NaN, infinities, huge angles) without panicking;
//! checked entry points refuse what is not finite.

use biped_model::thesis::pendulum::{self, PendulumCoords, Pivot, Stance};
use biped_model::thesis::rnea::{self, DynamicsWorkspace};
use biped_model::{thesis::chain, thesis::com, BaseState, JointVector, Kinematics, Model, RobotDescription};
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

/// The reference URDFs (tests/data/gold/urdf), the seeds of the URDF fuzzing below.
const GOLD_URDFS: [&str; 5] = [
    include_str!("data/gold/urdf/bolt.urdf"),
    include_str!("data/gold/urdf/random_tree_0.urdf"),
    include_str!("data/gold/urdf/random_tree_1.urdf"),
    include_str!("data/gold/urdf/random_tree_2.urdf"),
    include_str!("data/gold/urdf/simple_humanoid_classical.urdf"),
];

/// Number-like text as a hostile URDF would hold it.
fn number_text() -> impl Strategy<Value = String> {
    prop_oneof![
        any_f64().prop_map(|v| format!("{v:?}")),
        any_f64().prop_map(|v| format!("{v}")),
        prop::sample::select(vec![
            "1e400", "-1e400", "1e-400", "NaN", "nan", "inf", "-inf", "INF", "1e308", "-1e308", "1.7976931348623157e308",
            "1e155", "-1e155", "5e-324", "0", "-0", "", " ", "1 2", "0x10", "--1", "1e", ".", "+", "1,5", "&amp;", "<", "\"",
        ])
        .prop_map(str::to_string),
        "[0-9eE.+-]{1,10}",
    ]
}

#[derive(Clone, Debug)]
enum UrdfMutation {
    /// Replace one whitespace-separated token of the nth attribute value.
    Token { attribute: usize, token: usize, text: String },
    /// Replace the nth attribute value entirely.
    Attribute { attribute: usize, text: String },
    Byte { at: usize, byte: u8 },
    Delete { at: usize, len: usize },
    /// Change the nth joint's type.
    JointType { joint: usize, kind: &'static str },
}

fn urdf_mutation() -> impl Strategy<Value = UrdfMutation> {
    prop_oneof![
        6 => (any::<usize>(), any::<usize>(), number_text()).prop_map(|(attribute, token, text)| UrdfMutation::Token { attribute, token, text }),
        2 => (any::<usize>(), prop_oneof![number_text(), "\\PC{0,12}".prop_map(|s| s)]).prop_map(|(attribute, text)| UrdfMutation::Attribute { attribute, text }),
        2 => (any::<usize>(), prop::sample::select(b"<>\"'&/=0123456789-.eE x\n\0".to_vec())).prop_map(|(at, byte)| UrdfMutation::Byte { at, byte }),
        1 => (any::<usize>(), 1usize..200).prop_map(|(at, len)| UrdfMutation::Delete { at, len }),
        2 => (any::<usize>(), prop::sample::select(vec!["revolute", "continuous", "prismatic", "fixed", "floating", "planar", "", "x"]))
            .prop_map(|(joint, kind)| UrdfMutation::JointType { joint, kind }),
    ]
}

/// (start, end) of every attribute value (between its quotes).
fn attribute_values(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i + 1 < b.len() {
        if b[i] == b'=' && b[i + 1] == b'"' {
            if let Some(len) = b[i + 2..].iter().position(|&c| c == b'"') {
                out.push((i + 2, i + 2 + len));
                i += 2 + len;
            }
        }
        i += 1;
    }
    out
}

fn mutate(text: &str, m: &UrdfMutation) -> String {
    let values = attribute_values(text);
    let splice = |(s, e): (usize, usize), with: &str| format!("{}{with}{}", &text[..s], &text[e..]);
    match m {
        UrdfMutation::Token { attribute, token, text: t } => {
            let (s, e) = values[attribute % values.len()];
            let mut tokens: Vec<&str> = text[s..e].split_whitespace().collect();
            if tokens.is_empty() {
                return splice((s, e), t);
            }
            let k = token % tokens.len();
            tokens[k] = t;
            splice((s, e), &tokens.join(" "))
        }
        UrdfMutation::Attribute { attribute, text: t } => splice(values[attribute % values.len()], t),
        UrdfMutation::Byte { at, byte } => {
            let mut bytes = text.as_bytes().to_vec();
            let i = at % bytes.len();
            bytes[i] = *byte;
            String::from_utf8_lossy(&bytes).into_owned()
        }
        UrdfMutation::Delete { at, len } => {
            let bytes = text.as_bytes();
            let s = at % bytes.len();
            let e = (s + len).min(bytes.len());
            String::from_utf8_lossy(&[&bytes[..s], &bytes[e..]].concat()).into_owned()
        }
        UrdfMutation::JointType { joint, kind } => {
            let types: Vec<usize> = text.match_indices("type=\"").map(|(i, _)| i + 6).collect();
            let s = types[joint % types.len()];
            let e = s + text[s..].find('"').unwrap();
            splice((s, e), kind)
        }
    }
}

/// Finite joint values, ordinary to extreme.
fn finite_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => -4.0f64..4.0,
        2 => -1e6f64..1e6,
        1 => Just(1e300),
        1 => Just(-1e308),
        1 => Just(f64::MAX),
        1 => Just(5e-324),
        1 => proptest::num::f64::NORMAL,
    ]
}

fn assert_overflow<T>(what: &str, r: Result<T, biped_model::Error>, finite: impl FnOnce(&T) -> bool) -> Result<(), TestCaseError> {
    match r {
        Ok(v) => prop_assert!(finite(&v), "{} returned Ok with a non-finite result", what),
        Err(e) => prop_assert!(e.to_string().contains("overflow"), "{}: finite input refused for another reason: {}", what, e),
    }
    Ok(())
}

fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 10_000, ..ProptestConfig::default() })]

    /// Mutated reference URDFs: refused with an error, or a robot whose every algorithm,
    /// on finite input, gives finite results or an overflow error. Never a panic.
    #[test]
    fn urdf_import_survives_mutated_urdfs(
        seed in 0usize..GOLD_URDFS.len(),
        mutations in prop::collection::vec(urdf_mutation(), 1..4),
        values in prop::collection::vec(finite_f64(), 32),
        base in proptest::array::uniform7(finite_f64()),
    ) {
        use biped_model::urdf_import::robot_from_urdf;
        use biped_model::{centre_of_mass, crba, inverse_dynamics, kinematics, Data};
        let mut text = GOLD_URDFS[seed].to_string();
        for m in &mutations {
            text = mutate(&text, m);
        }
        let Ok(robot) = robot_from_urdf(&text) else { return Ok(()) };
        prop_assert!(robot.total_mass.is_finite() && robot.total_mass > 0.0);
        let mut data = Data::new(&robot);
        let n = robot.nq();
        let q: Vec<f64> = (0..n).map(|i| values[i % 32]).collect();
        let qd: Vec<f64> = (0..n).map(|i| values[(i + 7) % 32]).collect();
        let qdd: Vec<f64> = (0..n).map(|i| values[(i + 13) % 32]).collect();
        let r = kinematics::forward_kinematics(&robot, &mut data, &q).map(|_| {
            all_finite(data.com.as_slice()) && data.body_pose.iter().all(|p| all_finite(p.translation.as_slice()) && all_finite(p.rotation.as_slice()))
        });
        assert_overflow("forward_kinematics", r, |ok| *ok)?;
        let r = centre_of_mass::com_velocity(&robot, &mut data, &q, &qd).map(|v| all_finite(v.as_slice()) && all_finite(data.com_jacobian.as_slice()));
        assert_overflow("com_velocity", r, |ok| *ok)?;
        assert_overflow("rnea", inverse_dynamics::rnea(&robot, &mut data, &q, &qd, &qdd).map(|_| all_finite(data.tau.as_slice())), |ok| *ok)?;
        let b = BaseState { position: [base[0], base[1], base[2]], orientation: [base[3], base[4], base[5], base[6]], velocity: [base[0]; 6], acceleration: [base[1]; 6] };
        match inverse_dynamics::rnea_floating(&robot, &mut data, &b, &q, &qd, &qdd) {
            Ok(w) => prop_assert!(all_finite(&w) && all_finite(data.tau.as_slice())),
            // A finite quaternion is refused only when it is zero.
            Err(e) => prop_assert!(e.to_string().contains("overflow") || b.orientation.iter().all(|v| *v == 0.0), "{}", e),
        }
        assert_overflow("gravity_torques", inverse_dynamics::gravity_torques(&robot, &mut data, &q).map(|_| all_finite(data.tau.as_slice())), |ok| *ok)?;
        assert_overflow("crba", crba::crba_floating(&robot, &mut data, &q).map(|_| all_finite(data.mass_matrix_floating.as_slice())), |ok| *ok)?;
    }

    /// Any text at all, and any text inside a URDF's skeleton: an error, never a panic.
    #[test]
    fn urdf_import_survives_any_text(text in "\\PC{0,300}", link in "\\PC{0,20}", value in number_text()) {
        use biped_model::urdf_import::robot_from_urdf;
        let _ = robot_from_urdf(&text);
        let _ = robot_from_urdf(&format!("<robot name=\"{link}\"><link name=\"{link}\"><inertial><mass value=\"{value}\"/></inertial></link></robot>"));
    }
}

// ---- ROS parameter files ----

/// One piece of a hostile parameter file.
fn params_piece() -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        3 => ("[a-z_]{1,12}", "\\PC{0,20}").prop_map(|(k, v)| format!("    {k}: {v}\n").into_bytes()),
        2 => (1usize..200).prop_map(|n| format!("    deep: {}\n", "[".repeat(n)).into_bytes()),
        1 => (1usize..200).prop_map(|n| format!("    deep: {}\n", "{a: ".repeat(n)).into_bytes()),
        1 => (1usize..120).prop_map(|n| (0..n).map(|i| format!("{}k{i}:\n", " ".repeat(4 + 2 * i))).collect::<String>().into_bytes()),
        1 => (1usize..100).prop_map(|n| format!("    seq:\n{}x\n", "    - ".repeat(n)).into_bytes()),
        1 => (1usize..3000).prop_map(|n| (0..n).map(|i| format!("    unknown_{i}: {i}\n")).collect::<String>().into_bytes()),
        1 => proptest::collection::vec(any::<u8>(), 0..64),
        1 => Just(b"/**:\n  ros__parameters:\n".to_vec()),
        1 => Just(b"    pivot: toe\n".to_vec()),
        1 => Just(b"    publish_tf: 3\n".to_vec()),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1_000, ..ProptestConfig::default() })]

    /// The node on any parameter file: refused with exit 2, or accepted and then stopped
    /// by the invalid ROS_DOMAIN_ID (exit 1, before any DDS entity exists, so no network
    /// is touched); either way one FATAL line, at most one warning, no panic.
    #[test]
    fn node_survives_hostile_params_files(pieces in proptest::collection::vec(params_piece(), 0..8)) {
        let mut text = b"/**:\n  ros__parameters:\n".to_vec();
        for p in &pieces {
            text.extend_from_slice(p);
        }
        let dir = std::env::temp_dir().join(format!("biped_fuzz_params_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("params.yaml");
        std::fs::write(&path, &text).unwrap();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_biped_dynamics_node"))
            .args(["--ros-args", "--params-file", path.to_str().unwrap()])
            .env("ROS_DOMAIN_ID", "not_a_domain")
            .output()
            .expect("the node runs");
        let err = String::from_utf8_lossy(&out.stderr);
        let code = out.status.code();
        prop_assert!(code == Some(1) || code == Some(2), "exit {:?}: {}", code, err);
        let lines: Vec<&str> = err.lines().collect();
        prop_assert_eq!(lines.iter().filter(|l| l.starts_with("[FATAL]")).count(), 1, "{}", err);
        prop_assert!(lines.len() <= 2 && lines.iter().all(|l| l.len() <= 2100), "{}", err);
        prop_assert!(!err.contains("panicked"), "{}", err);
        if code == Some(1) {
            prop_assert!(err.contains("ROS_DOMAIN_ID"), "{}", err);
        }
    }
}

/// A contact name: the robot's feet (flat or point), and what a caller gets wrong.
fn contact_name() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => Just("FL_FOOT".to_string()),
        3 => Just("FR_FOOT:point".to_string()),
        2 => Just("FR_FOOT".to_string()),
        1 => Just("FL_FOOT:edge".to_string()),
        1 => Just(String::new()),
        1 => Just(":point".to_string()),
        1 => "\\PC{0,12}",
    ]
}

fn torques_request() -> impl Strategy<Value = biped_dynamics::msgs::JointTorquesRequest> {
    use biped_dynamics::msgs::{Accel, JointTorquesRequest, Pose, Quaternion, Twist, Vector3};
    let joints = ["FL_HAA", "FL_HFE", "FL_KFE", "FR_HAA", "FR_HFE", "FR_KFE"];
    let v3 = || {
        let c = || prop_oneof![6 => -2.0f64..2.0, 1 => any_f64()];
        (c(), c(), c()).prop_map(|(x, y, z)| Vector3 { x, y, z })
    };
    let feet = prop_oneof![
        Just(vec![]),
        Just(vec!["FL_FOOT".to_string()]),
        Just(vec!["FL_FOOT".to_string(), "FR_FOOT".to_string()]),
        Just(vec!["FL_FOOT:point".to_string(), "FR_FOOT".to_string()]),
        Just(vec!["FR_FOOT:point".to_string()]),
    ];
    (
        (
            prop_oneof![1 => Just(true), 7 => Just(false)],
            prop_oneof![4 => Just(true), 1 => Just(false)],
            prop_oneof![6 => Just(6usize), 1 => 0usize..8],
            prop_oneof![6 => proptest::collection::vec(-2.0f64..2.0, 6), 1 => proptest::collection::vec(any_f64(), 0..8)],
            prop_oneof![2 => Just(vec![]), 2 => proptest::collection::vec(-5.0f64..5.0, 6), 1 => proptest::collection::vec(any_f64(), 0..8)],
        ),
        (prop_oneof![3 => Just((0.0, 0.0, 0.0, 1.0)), 1 => (any_f64(), any_f64(), any_f64(), any_f64())], v3(), v3(), v3()),
        (prop_oneof![4 => feet, 1 => proptest::collection::vec(contact_name(), 0..4)], prop_oneof![3 => Just(0.0), 3 => 0.1f64..1.5, 1 => any_f64()]),
        (prop_oneof![3 => Just((0.0, 0.0)), 3 => (0.02f64..0.3, 0.02f64..0.2), 1 => (any_f64(), any_f64())]),
    )
        .prop_map(move |((current, floating, n, pos, vel), ((qx, qy, qz, qw), p, w, a), (contacts, mu), (sl, sw))| {
            let name: Vec<String> = joints.iter().cycle().take(n).map(|s| s.to_string()).collect();
            JointTorquesRequest {
                use_current_state: current,
                name,
                position: pos,
                velocity: vel,
                acceleration: vec![],
                floating_base: floating,
                base_pose: Pose { position: biped_dynamics::msgs::Point { x: p.x, y: p.y, z: p.z }, orientation: Quaternion { x: qx, y: qy, z: qz, w: qw } },
                base_velocity: Twist { linear: w.clone(), angular: a.clone() },
                base_acceleration: Accel { linear: a, angular: w },
                contacts,
                mu,
                sole_length: sl,
                sole_width: sw,
            }
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 10_000, ..ProptestConfig::default() })]

    /// Any JointTorques request (contacts named right or wrong, any friction and sole, any
    /// base pose): an answer with finite numbers, one per contact, or a refusal of one
    /// line; and the next good request is answered as by a node that never saw it.
    #[test]
    fn joint_torques_survives_any_request(req in torques_request()) {
        use biped_dynamics::msgs::JointTorquesRequest;
        use biped_dynamics::node::engine::Core;
        use biped_dynamics::node::settings::{NodeParams, RobotSettings};
        thread_local! {
            static CORES: std::cell::RefCell<Option<(Core, Vec<f64>)>> = const { std::cell::RefCell::new(None) };
        }
        let good = JointTorquesRequest {
            name: ["FL_HAA", "FL_HFE", "FL_KFE", "FR_HAA", "FR_HFE", "FR_KFE"].map(String::from).to_vec(),
            position: vec![0.1, 0.6, -1.2, -0.1, 0.5, -1.1],
            floating_base: true,
            base_pose: biped_dynamics::msgs::Pose { orientation: biped_dynamics::msgs::Quaternion { w: 1.0, ..Default::default() }, ..Default::default() },
            contacts: vec!["FL_FOOT".into(), "FR_FOOT".into()],
            ..Default::default()
        };
        CORES.with(|c| -> Result<(), TestCaseError> {
            let mut c = c.borrow_mut();
            let (core, want) = c.get_or_insert_with(|| {
                let urdf = include_str!("data/gold/urdf/bolt.urdf").to_string();
                let mut core = Core::new(RobotSettings::from_urdf(&NodeParams::default(), urdf, "fuzz".into()).unwrap()).unwrap();
                let r = core.joint_torques(&good);
                assert!(r.success, "{}", r.message);
                (core, r.effort)
            });
            let r = core.joint_torques(&req);
            if r.success {
                prop_assert_eq!(r.effort.len(), r.name.len());
                prop_assert!(all_finite(&r.effort), "efforts {:?} for {:?}", r.effort, req);
                prop_assert_eq!(r.contact_wrenches.len(), req.contacts.len());
                for w in &r.contact_wrenches {
                    prop_assert!(all_finite(&[w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z]), "{:?}", r.contact_wrenches);
                }
            } else {
                prop_assert!(!r.message.is_empty() && !r.message.contains('\n') && r.message.len() < 600, "{:?}", r.message);
            }
            let again = core.joint_torques(&good);
            prop_assert!(again.success, "{}", again.message);
            for (g, w) in again.effort.iter().zip(want.iter()) {
                prop_assert!((g - w).abs() <= 1e-9 * w.abs().max(1.0), "after {:?}: {:?} != {:?}", req, again.effort, want);
            }
            Ok(())
        })?;
    }
}
