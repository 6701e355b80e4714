//! Generator of `thesis_outputs.json`: the thesis/YAML robot's outputs as the node's
//! former per-message path (`src/node/outputs.rs`, removed since) computed them.
//!
//! It ran on the commit named in README.md, copied there as `tests/generate_old.rs`:
//!
//!     cp generate_old.rs <old checkout>/tests/ && cd <old checkout> &&
//!     NODE_REFERENCE_OUT=$PWD/thesis_outputs.json cargo test --release --test generate_old
//!
//! It does not build against the current tree (the types it names are gone); the
//! current code is compared with its output by `tests/node_reference.rs`.

use biped_dynamics::msgs::*;
use biped_dynamics::node::outputs::Core;
use biped_dynamics::node::settings::{NodeParams, Settings};
use serde_json::{json, Value};

const Q: [f64; 8] = [0.3, -0.2, 0.5, -0.4, -0.1, 0.15, 0.7, 0.2];
const QD: [f64; 8] = [0.5, -0.3, 0.2, 0.1, -0.4, 0.25, -0.6, 0.35];
const QDD: [f64; 8] = [0.1, 0.2, -0.3, 0.4, -0.5, 0.6, -0.7, 0.8];

fn v3(x: f64, y: f64, z: f64) -> Value {
    json!([x, y, z])
}

/// The JointState as the ROS tests send it: shuffled, with an unknown joint first.
fn joint_state(names: &[String], q: &[f64; 8], qd: Option<&[f64; 8]>, sec: i32, nanosec: u32) -> JointState {
    let order = [5usize, 2, 7, 0, 3, 6, 1, 4];
    let mut js = JointState::default();
    js.header.stamp = Time::new(sec, nanosec);
    js.name.push("gripper_joint".into());
    js.position.push(f64::NAN);
    if qd.is_some() {
        js.velocity.push(0.0);
    }
    for &i in &order {
        js.name.push(names[i].clone());
        js.position.push(q[i]);
        if let Some(qd) = qd {
            js.velocity.push(qd[i]);
        }
    }
    js
}

fn js_json(js: &JointState) -> Value {
    json!({"stamp_ns": js.header.stamp.to_nanos(), "name": js.name,
           "position": js.position.iter().map(|v| if v.is_finite() { json!(v) } else { json!("nan") }).collect::<Vec<_>>(),
           "velocity": js.velocity})
}

fn pose(p: &Pose) -> Value {
    let o = &p.orientation;
    json!([p.position.x, p.position.y, p.position.z, o.x, o.y, o.z, o.w])
}

fn transforms(ts: &[TransformStamped]) -> Value {
    ts.iter()
        .map(|t| {
            let (a, r) = (&t.transform.translation, &t.transform.rotation);
            json!([t.header.frame_id.as_str(), t.child_frame_id.as_str(), t.header.stamp.to_nanos(),
                   [a.x, a.y, a.z, r.x, r.y, r.z, r.w]])
        })
        .collect()
}

fn markers(ms: &[Marker]) -> Value {
    ms.iter()
        .map(|m| {
            let c = &m.color;
            json!({"ns": m.ns.as_str(), "id": m.id, "type": m.kind, "action": m.action, "frame": m.header.frame_id.as_str(),
                   "stamp": m.header.stamp.to_nanos(),
                   "color": [c.r, c.g, c.b, c.a], "scale": v3(m.scale.x, m.scale.y, m.scale.z),
                   "position": v3(m.pose.position.x, m.pose.position.y, m.pose.position.z),
                   "points": m.points.as_slice().iter().map(|p| v3(p.x, p.y, p.z)).collect::<Vec<_>>()})
        })
        .collect()
}

fn torques(r: &JointTorquesResponse) -> Value {
    json!({"success": r.success, "name": r.name, "effort": r.effort,
           "wrench": [r.base_wrench.force.x, r.base_wrench.force.y, r.base_wrench.force.z,
                      r.base_wrench.torque.x, r.base_wrench.torque.y, r.base_wrench.torque.z]})
}

fn forces(r: &PendulumForcesResponse) -> Value {
    json!({"success": r.success, "f": [r.f_x, r.f_y, r.q_alpha, r.q_phi, r.f_l], "q_used": r.q_used, "q_dot_used": r.q_dot_used})
}

enum Input {
    Js(JointState),
    Imu(Imu),
}

fn run(name: &str, params: &[(&str, ParamValue)], inputs: Vec<Input>) -> Value {
    let values: Vec<(String, biped_dynamics::params::ParameterValue)> =
        params.iter().map(|(k, v)| (k.to_string(), v.value())).collect();
    let (p, _) = NodeParams::from_values(&values).unwrap();
    let mut core = Core::new(Settings::from_params(&p).unwrap()).unwrap();
    let statics = core.static_transforms(Time::new(1, 2));
    let description = core.robot_description();
    let names = core.model().joint_names().to_vec();
    let mut steps = Vec::new();
    for input in inputs {
        match input {
            Input::Imu(m) => {
                let r = core.imu(&m);
                let o = &m.orientation;
                steps.push(json!({"imu": {"orientation": [o.x, o.y, o.z, o.w],
                    "angular_velocity": v3(m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z),
                    "angular_velocity_covariance0": m.angular_velocity_covariance[0]},
                    "accepted": r.is_ok()}));
            }
            Input::Js(js) => {
                let step = match core.process(&js) {
                    Err(e) => json!({"joint_state": js_json(&js), "refused": format!("{:?}", e.reason), "message": e.message}),
                    Ok(out) => {
                        let out = out.clone();
                        let opt = |has: bool, v: Value| if has { v } else { Value::Null };
                        let c = &out.com.point;
                        let cv = &out.com_velocity.vector;
                        let pv = &out.pivot.point;
                        let co = &out.coordinates.vector;
                        let r = &out.rates.vector;
                        let x = &out.capture_point.point;
                        json!({"joint_state": js_json(&js),
                            "link_poses": {"frame": out.link_poses.header.frame_id.as_str(),
                                           "poses": out.link_poses.poses.0.iter().map(pose).collect::<Vec<_>>()},
                            "com": v3(c.x, c.y, c.z), "com_frame": out.com.header.frame_id.as_str(),
                            "com_velocity": opt(out.has_com_velocity, v3(cv.x, cv.y, cv.z)),
                            "com_velocity_frame": out.com_velocity.header.frame_id.as_str(),
                            "pivot": v3(pv.x, pv.y, pv.z), "coordinates": v3(co.x, co.y, co.z),
                            "rates": opt(out.has_rates, v3(r.x, r.y, r.z)),
                            "capture_point": opt(out.has_capture_point, v3(x.x, x.y, x.z)),
                            "stamp_not_increasing": out.stamp_not_increasing,
                            "tf": transforms(out.tf.transforms.as_slice()),
                            "markers": markers(&out.markers.markers.0)})
                    }
                };
                let mut step = step;
                let tq = core.joint_torques(&JointTorquesRequest {
                    use_current_state: true,
                    acceleration: QDD.to_vec(),
                    ..Default::default()
                });
                let pf = core.pendulum_forces(&PendulumForcesRequest {
                    use_current_state: true,
                    q_ddot: [0.4, 0.0, -0.1, 0.2, 0.3],
                    ..Default::default()
                });
                step["torques_current"] = torques(&tq);
                step["forces_current"] = forces(&pf);
                steps.push(step);
            }
        }
    }
    // Requests with explicit values, in the shuffled order of the ROS tests.
    let order = [3usize, 0, 7, 1, 6, 2, 5, 4];
    let req = JointTorquesRequest {
        name: order.iter().map(|&i| names[i].clone()).collect(),
        position: order.iter().map(|&i| Q[i]).collect(),
        velocity: order.iter().map(|&i| QD[i]).collect(),
        acceleration: order.iter().map(|&i| QDD[i]).collect(),
        ..Default::default()
    };
    let fixed = core.joint_torques(&req);
    let floating = core.joint_torques(&JointTorquesRequest {
        floating_base: true,
        base_pose: Pose { position: Point { x: 0.5, y: -0.25, z: 4.2 },
                          orientation: Quaternion { x: 0.1, y: -0.2, z: 0.3, w: 0.9 } },
        base_velocity: Twist { linear: Vector3 { x: 0.3, y: -0.1, z: 0.2 }, angular: Vector3 { x: 0.05, y: -0.4, z: 0.25 } },
        base_acceleration: Accel { linear: Vector3 { x: -0.2, y: 0.6, z: 0.1 }, angular: Vector3 { x: 0.3, y: 0.2, z: -0.5 } },
        ..req.clone()
    });
    let explicit = core.pendulum_forces(&PendulumForcesRequest {
        q: [0.1, -0.2, 0.3, 0.8, 2.5],
        q_dot: [0.0, 0.1, 0.2, -0.3, 0.05],
        q_ddot: [0.4, 0.0, -0.1, 0.2, 0.3],
        ..Default::default()
    });
    json!({"name": name,
           "params": params.iter().map(|(k, v)| json!([k, v.json()])).collect::<Vec<_>>(),
           "static_transforms": transforms(statics.transforms.0.as_slice()),
           "robot_description": description,
           "steps": steps,
           "torques_fixed": torques(&fixed), "torques_floating": torques(&floating), "forces_explicit": forces(&explicit)})
}

#[derive(Clone)]
enum ParamValue {
    S(&'static str),
    B(bool),
}

impl ParamValue {
    fn value(&self) -> biped_dynamics::params::ParameterValue {
        match self {
            ParamValue::S(s) => biped_dynamics::params::ParameterValue::String(s.to_string()),
            ParamValue::B(b) => biped_dynamics::params::ParameterValue::Boolean(*b),
        }
    }
    fn json(&self) -> Value {
        match self {
            ParamValue::S(s) => json!(s),
            ParamValue::B(b) => json!(b),
        }
    }
}

fn add(q: &[f64; 8], k: f64, d: &[f64; 8]) -> [f64; 8] {
    std::array::from_fn(|i| q[i] + k * d[i])
}

/// The JointStates of the former thesis-path tests (unit and ROS), in one stream.
fn stream(names: &[String]) -> Vec<Input> {
    let mut v = Vec::new();
    let js = |q: &[f64; 8], qd: Option<&[f64; 8]>, s: i32, n: u32| Input::Js(joint_state(names, q, qd, s, n));
    v.push(js(&Q, Some(&QD), 12, 345));
    v.push(js(&Q.map(|x| x + 0.2), Some(&QD), 13, 0));
    v.push(js(&Q.map(|x| x - 0.1), Some(&QD), 14, 0));
    // without velocities: differences, the same sample again, a stamp going back
    v.push(js(&Q, None, 20, 0));
    let q2 = add(&Q, 0.01, &QD);
    v.push(js(&q2, None, 20, 20_000_000));
    v.push(js(&q2, None, 20, 20_000_000));
    v.push(js(&Q, None, 19, 0));
    v.push(js(&q2, None, 19, 20_000_000));
    // bad ones (refused; the state is unchanged by them on the former path too)
    let mut bad = joint_state(names, &Q, Some(&QD), 21, 0);
    bad.position[3] = f64::INFINITY;
    v.push(Input::Js(bad));
    let mut bad = joint_state(names, &Q, None, 21, 0);
    bad.name.remove(2);
    bad.position.remove(2);
    v.push(Input::Js(bad));
    let mut bad = joint_state(names, &Q, None, 21, 0);
    bad.position.pop();
    v.push(Input::Js(bad));
    // a 1 kHz stream of the robustness tests, positions only, then with velocities
    for k in 0..30u32 {
        let q: [f64; 8] = std::array::from_fn(|i| Q[i] + 0.3 * (0.01 * k as f64 + i as f64).sin());
        v.push(js(&q, None, 1000, k * 1_000_000));
    }
    for k in 30..40u32 {
        let q: [f64; 8] = std::array::from_fn(|i| Q[i] + 0.3 * (0.01 * k as f64 + i as f64).sin());
        v.push(js(&q, Some(&QD), 1000, k * 1_000_000));
    }
    // large motions at 100 Hz without velocities: the stance foot changes on the way
    for k in 0..40u32 {
        let q: [f64; 8] = std::array::from_fn(|i| 0.8 * (0.25 * k as f64 + 1.3 * i as f64).sin());
        v.push(js(&q, None, 2000, k * 10_000_000));
    }
    v
}

fn imu(x: f64, y: f64, z: f64, w: f64, omega: Option<[f64; 3]>) -> Input {
    let n = (x * x + y * y + z * z + w * w).sqrt();
    let mut m = Imu { orientation: Quaternion { x: x / n, y: y / n, z: z / n, w: w / n }, ..Default::default() };
    match omega {
        Some(o) => m.angular_velocity = Vector3 { x: o[0], y: o[1], z: o[2] },
        None => m.angular_velocity_covariance[0] = -1.0,
    }
    Input::Imu(m)
}

#[test]
fn generate() {
    use ParamValue::*;
    let thesis: Vec<String> = biped_model::Model::thesis().joint_names().to_vec();
    let small = biped_model::Model::from_file(std::path::Path::new("config/small_biped.yaml")).unwrap();
    let small_names = small.joint_names().to_vec();
    let mut cases = Vec::new();
    cases.push(run("default", &[], stream(&thesis)));
    cases.push(run("toe_left", &[("pivot", S("toe")), ("stance_side", S("left"))], stream(&thesis)));
    cases.push(run(
        "ankle_right_prefixed",
        &[("pivot", S("ankle")), ("stance_side", S("right")), ("frame_prefix", S("robot1/")), ("base_frame", S("base_link"))],
        stream(&thesis),
    ));
    cases.push(run("small_biped", &[("config_file", S("config/small_biped.yaml"))], stream(&small_names)));
    let mut with_imu = vec![imu(0.1, -0.15, 0.4, 1.0, None)];
    with_imu.extend(stream(&thesis).into_iter().take(20));
    with_imu.push(imu(0.05, 0.1, -0.2, 1.0, Some([0.2, -0.35, 0.5])));
    with_imu.extend(stream(&thesis).into_iter().skip(20).take(30));
    cases.push(run("imu", &[("use_imu", B(true))], with_imu));
    let mut with_imu = vec![imu(-0.1, 0.2, 0.3, 1.0, Some([0.3, 0.1, -0.2]))];
    with_imu.extend(stream(&thesis).into_iter().take(25));
    cases.push(run(
        "imu_thigh_world",
        &[("use_imu", B(true)), ("imu_frame", S("right_thigh")), ("footprint_heading", S("world")), ("frame_prefix", S("r1/"))],
        with_imu,
    ));
    let commit = std::process::Command::new("git").args(["rev-parse", "HEAD"]).output().unwrap();
    let doc = json!({"generator": "tests/data/node_reference/generate_old.rs",
                     "commit": String::from_utf8_lossy(&commit.stdout).trim(),
                     "cases": cases});
    let out = std::env::var("NODE_REFERENCE_OUT").expect("NODE_REFERENCE_OUT names the file to write");
    std::fs::write(out, serde_json::to_string(&doc).unwrap()).unwrap();
}
