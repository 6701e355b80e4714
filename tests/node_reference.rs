//! The node's outputs for the thesis robot and its YAML descriptions, against those of the
//! former per-message path of these robots (a separate pipeline, removed when every robot
//! went through the general engine). The reference was written by that code
//! (tests/data/node_reference/: the generator, the commit it ran on, its output); this
//! test feeds the same inputs through today's engine and compares every output where the
//! behaviour was kept (docs/node.md says what changed: the first sample of a changed
//! stance has no pendulum rates on either path, and so on).

use biped_dynamics::msgs::*;
use biped_dynamics::node::engine::Core;
use biped_dynamics::node::settings::{NodeParams, RobotSettings};
use biped_dynamics::params::ParameterValue;
use serde_json::Value;

const REFERENCE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/node_reference/thesis_outputs.json");
/// Two pipelines of different arithmetic (chain formulas against the general tree)
/// agree to rounding; 1e-9 is far above it and far below any behaviour.
const TOL: f64 = 1e-9;

fn floats(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

fn close(got: &[f64], want: &[f64], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: lengths");
    for (g, w) in got.iter().zip(want) {
        assert!((g - w).abs() <= TOL * (1.0 + w.abs()), "{what}: {got:?} vs {want:?}");
    }
}

/// Position and quaternion: the quaternion up to its sign.
fn close_pose(got: &[f64], want: &[f64], what: &str) {
    close(&got[..3], &want[..3], what);
    let flipped: Vec<f64> = got[3..].iter().map(|x| -x).collect();
    let d = |a: &[f64]| a.iter().zip(&want[3..]).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    let q = if d(&got[3..]) <= d(&flipped) { got[3..].to_vec() } else { flipped };
    close(&q, &want[3..], what);
}

fn joint_state(v: &Value) -> JointState {
    let mut js = JointState::default();
    let ns = v["stamp_ns"].as_i64().unwrap();
    js.header.stamp = Time::new((ns / 1_000_000_000) as i32, (ns % 1_000_000_000) as u32);
    js.name = v["name"].as_array().unwrap().iter().map(|n| n.as_str().unwrap().to_string()).collect();
    js.position = v["position"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect();
    js.velocity = floats(&v["velocity"]);
    js
}

fn imu(v: &Value) -> Imu {
    let o = floats(&v["orientation"]);
    let w = floats(&v["angular_velocity"]);
    let mut m = Imu {
        orientation: Quaternion { x: o[0], y: o[1], z: o[2], w: o[3] },
        angular_velocity: Vector3 { x: w[0], y: w[1], z: w[2] },
        ..Default::default()
    };
    m.angular_velocity_covariance[0] = v["angular_velocity_covariance0"].as_f64().unwrap();
    m
}

fn transforms(got: &[TransformStamped], want: &Value, what: &str) {
    let want = want.as_array().unwrap();
    assert_eq!(got.len(), want.len(), "{what}: count");
    for (t, w) in got.iter().zip(want) {
        assert_eq!((t.header.frame_id.as_str(), t.child_frame_id.as_str()), (w[0].as_str().unwrap(), w[1].as_str().unwrap()), "{what}");
        assert_eq!(t.header.stamp.to_nanos(), w[2].as_i64().unwrap(), "{what}: stamp");
        let (a, r) = (&t.transform.translation, &t.transform.rotation);
        close_pose(&[a.x, a.y, a.z, r.x, r.y, r.z, r.w], &floats(&w[3]), &format!("{what} {}", w[1]));
    }
}

fn markers(got: &[Marker], want: &Value, what: &str) {
    let want = want.as_array().unwrap();
    // The former outputs' markers, then the two the support polygon added since (the ZMP
    // and the polygon), which the former code did not draw.
    assert_eq!(got.len(), want.len() + 2, "{what}: count");
    let added: Vec<&str> = got[want.len()..].iter().map(|m| m.ns.as_str()).collect();
    assert_eq!(added, ["zmp", "support_polygon"], "{what}: the added markers");
    for (m, w) in got.iter().zip(want) {
        let id = format!("{what} {}/{}", w["ns"], w["id"]);
        assert_eq!((m.ns.as_str(), m.id, m.kind, m.action), (w["ns"].as_str().unwrap(), w["id"].as_i64().unwrap() as i32,
                   w["type"].as_i64().unwrap() as i32, w["action"].as_i64().unwrap() as i32), "{id}");
        assert_eq!(m.header.frame_id.as_str(), w["frame"].as_str().unwrap(), "{id}");
        assert_eq!(m.header.stamp.to_nanos(), w["stamp"].as_i64().unwrap(), "{id}");
        let c = &m.color;
        close(&[c.r as f64, c.g as f64, c.b as f64, c.a as f64], &floats(&w["color"]), &format!("{id} colour"));
        close(&[m.scale.x, m.scale.y, m.scale.z], &floats(&w["scale"]), &format!("{id} scale"));
        if m.action == marker::ADD {
            let p = &m.pose.position;
            close(&[p.x, p.y, p.z], &floats(&w["position"]), &format!("{id} position"));
            let points: Vec<f64> = m.points.as_slice().iter().flat_map(|p| [p.x, p.y, p.z]).collect();
            let want: Vec<f64> = w["points"].as_array().unwrap().iter().flat_map(floats).collect();
            close(&points, &want, &format!("{id} points"));
        }
    }
}

fn optional(has: bool, got: [f64; 3], want: &Value, what: &str) {
    assert_eq!(has, !want.is_null(), "{what}: published");
    if has {
        close(&got, &floats(want), what);
    }
}

fn torques(got: &JointTorquesResponse, want: &Value, what: &str) {
    assert_eq!(got.success, want["success"].as_bool().unwrap(), "{what}: {}", got.message);
    if got.success {
        let names: Vec<&str> = want["name"].as_array().unwrap().iter().map(|n| n.as_str().unwrap()).collect();
        assert_eq!(got.name, names, "{what}");
        close(&got.effort, &floats(&want["effort"]), what);
        let w = &got.base_wrench;
        close(&[w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z], &floats(&want["wrench"]), what);
    }
}

fn forces(got: &PendulumForcesResponse, want: &Value, what: &str) {
    assert_eq!(got.success, want["success"].as_bool().unwrap(), "{what}: {}", got.message);
    if got.success {
        close(&[got.f_x, got.f_y, got.q_alpha, got.q_phi, got.f_l], &floats(&want["f"]), what);
        close(&got.q_used, &floats(&want["q_used"]), what);
        close(&got.q_dot_used, &floats(&want["q_dot_used"]), what);
    }
}

#[test]
fn thesis_and_yaml_robots_give_the_former_outputs() {
    let doc: Value = serde_json::from_str(&std::fs::read_to_string(REFERENCE).unwrap()).unwrap();
    assert_eq!(doc["generator"], "tests/data/node_reference/generate_old.rs");
    let cases = doc["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 6);
    let mut compared = 0;
    for case in cases {
        let name = case["name"].as_str().unwrap();
        let values: Vec<(String, ParameterValue)> = case["params"]
            .as_array()
            .unwrap()
            .iter()
            .map(|kv| {
                let v = match &kv[1] {
                    Value::Bool(b) => ParameterValue::Boolean(*b),
                    other => ParameterValue::String(other.as_str().unwrap().to_string()),
                };
                (kv[0].as_str().unwrap().to_string(), v)
            })
            .collect();
        let (p, _) = NodeParams::from_values(&values).unwrap();
        // config_file is relative to the repository
        let p = NodeParams {
            config_file: if p.config_file.is_empty() { p.config_file } else { format!("{}/{}", env!("CARGO_MANIFEST_DIR"), p.config_file) },
            ..p
        };
        let mut core = Core::new(RobotSettings::from_description(&p).unwrap()).unwrap();
        transforms(core.static_transforms(Time::new(1, 2)).transforms.as_slice(), &case["static_transforms"], &format!("{name} tf_static"));
        assert_eq!(core.robot_description(), case["robot_description"].as_str().unwrap(), "{name}: robot_description");
        for (k, step) in case["steps"].as_array().unwrap().iter().enumerate() {
            let what = format!("{name} step {k}");
            if let Some(m) = step.get("imu") {
                assert_eq!(core.imu(&imu(m)).is_ok(), step["accepted"].as_bool().unwrap(), "{what}");
                continue;
            }
            let js = joint_state(&step["joint_state"]);
            match core.process(&js) {
                Err(e) => {
                    let want = step["refused"].as_str().unwrap_or_else(|| panic!("{what}: refused ({}), was accepted", e.message));
                    assert_eq!(format!("{:?}", e.reason), want, "{what}: {}", e.message);
                }
                Ok(out) => {
                    assert!(step["refused"].is_null(), "{what}: accepted, was refused ({})", step["message"]);
                    let lp = &step["link_poses"];
                    assert_eq!(out.link_poses.header.frame_id.as_str(), lp["frame"].as_str().unwrap(), "{what}");
                    let want_poses = lp["poses"].as_array().unwrap();
                    assert_eq!(out.link_poses.poses.as_slice().len(), want_poses.len(), "{what}: link_poses");
                    for (i, (p, w)) in out.link_poses.poses.as_slice().iter().zip(want_poses).enumerate() {
                        let o = &p.orientation;
                        close_pose(&[p.position.x, p.position.y, p.position.z, o.x, o.y, o.z, o.w], &floats(w), &format!("{what} link {i}"));
                    }
                    let (c, cv, pv, co, r, x) =
                        (&out.com.point, &out.com_velocity.vector, &out.pivot.point, &out.coordinates.vector, &out.rates.vector, &out.capture_point.point);
                    close(&[c.x, c.y, c.z], &floats(&step["com"]), &format!("{what} com"));
                    assert_eq!(out.com.header.frame_id.as_str(), step["com_frame"].as_str().unwrap(), "{what}");
                    assert_eq!(out.com_velocity.header.frame_id.as_str(), step["com_velocity_frame"].as_str().unwrap(), "{what}");
                    optional(out.has_com_velocity, [cv.x, cv.y, cv.z], &step["com_velocity"], &format!("{what} com_velocity"));
                    close(&[pv.x, pv.y, pv.z], &floats(&step["pivot"]), &format!("{what} pivot"));
                    close(&[co.x, co.y, co.z], &floats(&step["coordinates"]), &format!("{what} coordinates"));
                    optional(out.has_rates, [r.x, r.y, r.z], &step["rates"], &format!("{what} rates"));
                    optional(out.has_capture_point, [x.x, x.y, x.z], &step["capture_point"], &format!("{what} capture point"));
                    assert_eq!(out.stamp_not_increasing, step["stamp_not_increasing"].as_bool().unwrap(), "{what}");
                    transforms(out.tf.transforms.as_slice(), &step["tf"], &format!("{what} tf"));
                    markers(out.markers.markers.as_slice(), &step["markers"], &format!("{what} markers"));
                    compared += 1;
                }
            }
            let tq = core.joint_torques(&JointTorquesRequest {
                use_current_state: true,
                acceleration: vec![0.1, 0.2, -0.3, 0.4, -0.5, 0.6, -0.7, 0.8],
                ..Default::default()
            });
            torques(&tq, &step["torques_current"], &format!("{what} joint_torques (current)"));
            let pf = core.pendulum_forces(&PendulumForcesRequest {
                use_current_state: true,
                q_ddot: [0.4, 0.0, -0.1, 0.2, 0.3],
                ..Default::default()
            });
            forces(&pf, &step["forces_current"], &format!("{what} pendulum_forces (current)"));
        }
        // The explicit requests of the ROS tests, in their shuffled order.
        let names = core.robot().joint_names().map(str::to_string).collect::<Vec<_>>();
        let (q, qd, qdd) = ([0.3, -0.2, 0.5, -0.4, -0.1, 0.15, 0.7, 0.2], [0.5, -0.3, 0.2, 0.1, -0.4, 0.25, -0.6, 0.35],
                            [0.1, 0.2, -0.3, 0.4, -0.5, 0.6, -0.7, 0.8]);
        let order = [3usize, 0, 7, 1, 6, 2, 5, 4];
        let req = JointTorquesRequest {
            name: order.iter().map(|&i| names[i].clone()).collect(),
            position: order.iter().map(|&i| q[i]).collect(),
            velocity: order.iter().map(|&i| qd[i]).collect(),
            acceleration: order.iter().map(|&i| qdd[i]).collect(),
            ..Default::default()
        };
        torques(&core.joint_torques(&req), &case["torques_fixed"], &format!("{name} joint_torques fixed"));
        let floating = JointTorquesRequest {
            floating_base: true,
            base_pose: Pose { position: Point { x: 0.5, y: -0.25, z: 4.2 }, orientation: Quaternion { x: 0.1, y: -0.2, z: 0.3, w: 0.9 } },
            base_velocity: Twist { linear: Vector3 { x: 0.3, y: -0.1, z: 0.2 }, angular: Vector3 { x: 0.05, y: -0.4, z: 0.25 } },
            base_acceleration: Accel { linear: Vector3 { x: -0.2, y: 0.6, z: 0.1 }, angular: Vector3 { x: 0.3, y: 0.2, z: -0.5 } },
            ..req
        };
        torques(&core.joint_torques(&floating), &case["torques_floating"], &format!("{name} joint_torques floating"));
        let explicit = core.pendulum_forces(&PendulumForcesRequest {
            q: [0.1, -0.2, 0.3, 0.8, 2.5],
            q_dot: [0.0, 0.1, 0.2, -0.3, 0.05],
            q_ddot: [0.4, 0.0, -0.1, 0.2, 0.3],
            ..Default::default()
        });
        forces(&explicit, &case["forces_explicit"], &format!("{name} pendulum_forces explicit"));
    }
    // every case and kind of input was compared, not skipped
    assert!(compared > 400, "{compared} samples compared");
}
