//! How the robot stands, per accepted JointState: the ZMP (measured, or the model's from
//! the centroidal momentum rate), the support polygon of the soles in contact with the
//! balance margins, and the standing torques (the static contact inverse dynamics), into
//! the engine's outputs. The state they keep is [`support`](super::support)'s.

use super::engine::Core;
use super::support::Standing;
use crate::msgs::*;
use biped_model::contact_inverse_dynamics::contact_inverse_dynamics;
use biped_model::inverse_dynamics::BaseState;
use biped_model::so3::quaternion_xyzw;
use biped_model::support_polygon::{convex_hull, signed_distance};
use biped_model::zero_moment_point::zero_moment_point;
use nalgebra::Vector3 as V3;

fn f32_point(v: &V3<f64>) -> Point32 {
    Point32 { x: v.x as f32, y: v.y as f32, z: v.z as f32 }
}

impl Core {
    /// The ZMP (the feet's measured one while their wrenches are fresh, already in the
    /// outputs; else the model's), the support polygon and the margins of an accepted sample, into the
    /// outputs; for the markers, the ZMP and the polygon's vertices in the root frame.
    pub(super) fn support(&mut self, s: &Standing) -> Option<V3<f64>> {
        let robot = &self.settings.robot;
        let in_contact = self.feet_in_contact();
        let to_published = |p: &V3<f64>| s.ground.map_or(*p, |f| f.point(p));
        let contacts = s.contacts_root.map(|p| to_published(&p));
        // The floor: horizontal through the lower foot's contact point (up is z in both
        // published frames: the root's without the IMU, the footprint's with it).
        let floor = V3::new(0.0, 0.0, contacts[0].z.min(contacts[1].z));
        // Measured while the wrenches are fresh (the contacts' source "force"); the model's
        // without sensors and while they are stale.
        let zmp = if self.feet_measured() {
            let z = &self.out.zmp.point;
            self.out.has_zmp.then(|| V3::new(z.x, z.y, z.z))
        } else {
            s.rate.and_then(|r| zero_moment_point(robot, &s.com, &r, &V3::z(), &floor).ok())
        };
        let b = &mut self.balance;
        b.floor = floor.z;
        let mut k = 0;
        if let Some(feet) = &self.settings.feet {
            for side in 0..2 {
                if !in_contact[side] {
                    continue;
                }
                let pose = &self.data.link_pose[feet.links[side]];
                for c in self.settings.soles[side].corners() {
                    let p = to_published(&pose.act(c));
                    b.points[k] = [p.x, p.y];
                    k += 1;
                }
            }
        }
        let out = &mut self.out;
        out.has_zmp = zmp.is_some();
        if let Some(z) = zmp {
            out.zmp.header.stamp = s.stamp;
            out.zmp.point = point(&z);
        }
        let hull = k > 0 && convex_hull(&b.points[..k], &mut b.polygon).is_ok();
        out.has_support_polygon = hull;
        if !hull {
            return zmp;
        }
        let poly = &mut out.support_polygon;
        poly.header.stamp = s.stamp;
        let v = b.polygon.vertices();
        for (slot, p) in poly.polygon.points.items.iter_mut().zip(v) {
            *slot = f32_point(&V3::new(p[0], p[1], floor.z));
        }
        poly.polygon.points.len = v.len();
        let margin = |p: Option<V3<f64>>| p.map_or(f64::NAN, |p| signed_distance(&b.polygon, [p.x, p.y]));
        let m = &mut out.balance_margins;
        m.header.stamp = s.stamp;
        m.capture_point_margin = margin(s.capture_point);
        m.zmp_margin = margin(zmp);
        zmp
    }

    /// `standing_torques`: the joint torques that hold the current pose with the feet in
    /// contact carrying the robot (q̇ = q̈ = 0, the base at rest, oriented by the IMU when
    /// there is one): JointTorques with `contacts` the feet in contact and
    /// `use_current_state` on a robot at rest. Overwrites the kinematics in `data`: call
    /// it last.
    pub(super) fn standing_torques(&mut self, stamp: Time) {
        let in_contact = self.feet_in_contact();
        let Some(any) = self.balance.contacts.iter().flatten().next().copied() else {
            self.out.has_standing_torques = false;
            return;
        };
        let mut contacts = [any; 2];
        let mut k = 0;
        for side in 0..2 {
            if let (true, Some(c)) = (in_contact[side], self.balance.contacts[side]) {
                contacts[k] = c;
                k += 1;
            }
        }
        let attitude = self.latest.as_ref().and_then(|l| l.attitude.as_ref());
        let base = BaseState {
            orientation: attitude.map_or([0.0, 0.0, 0.0, 1.0], |(a, _)| quaternion_xyzw(&a.rotation)),
            ..BaseState::default()
        };
        let robot = &self.settings.robot;
        let ok = k > 0
            && contact_inverse_dynamics(robot, &mut self.data, &base, &self.q, &self.zeros, &self.zeros, &contacts[..k]).is_ok()
            && self.balance.dofs.iter().all(|&d| self.data.tau[d].is_finite());
        self.out.has_standing_torques = ok;
        if ok {
            let t = &mut self.out.standing_torques;
            t.header.stamp = stamp;
            for (e, &d) in t.effort.fill().iter_mut().zip(&self.balance.dofs) {
                *e = self.data.tau[d];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::node::engine::tests::counting::allocations;
    use crate::node::engine::tests::{core_for, floats, urdf_joint_state, GOLD};
    use crate::node::settings::{NodeParams, RobotSettings};
    use crate::node::stance::SoleShape;
    use serde_json::Value;

    fn gold2() -> Value {
        serde_json::from_str(&std::fs::read_to_string(format!("{GOLD}gold2.json")).unwrap()).unwrap()
    }

    fn feet(robot: &str) -> NodeParams {
        let (l, r) = if robot == "bolt" { ("FL_FOOT", "FR_FOOT") } else { ("l_ankle", "r_ankle") };
        NodeParams { left_foot_frame: l.into(), right_foot_frame: r.into(), ..Default::default() }
    }

    fn at(mut js: JointState, sec: i32, nanosec: u32) -> JointState {
        js.header.stamp = Time::new(sec, nanosec);
        js
    }

    fn v3(v: &Value) -> V3<f64> {
        let f = floats(v);
        V3::new(f[0], f[1], f[2])
    }

    /// Two samples 1 ms apart whose velocities differ by q̈ dt: the node's ZMP, against
    /// Pinocchio's momentum rate for that (q, q̇, q̈) (gold2 `momentum_fixed`): on the floor
    /// through the lower foot, and the ground's wrench has no horizontal moment about it.
    #[test]
    fn model_zmp_from_pinocchio_momentum_rates() {
        let g = gold2();
        for robot in ["bolt", "simple_humanoid_classical"] {
            let gold = &g[robot];
            let file = gold["file"].as_str().unwrap();
            let mut c = core_for(file, feet(robot));
            let mass = gold["mass"].as_f64().unwrap();
            for (k, case) in gold["cases"].as_array().unwrap().iter().enumerate() {
                let dt = 1e-3;
                let mut before = case["qd"].clone();
                for (name, v) in before.as_object_mut().unwrap().iter_mut() {
                    *v = (v.as_f64().unwrap() - dt * case["qdd"][name].as_f64().unwrap()).into();
                }
                let sec = 10 + 2 * k as i32;
                c.process(&at(urdf_joint_state(&case["q"], Some(&before), 0), sec, 0)).unwrap();
                let out = c.process(&at(urdf_joint_state(&case["q"], Some(&case["qd"]), 0), sec, 1_000_000)).unwrap();
                assert!(out.has_zmp, "{robot}");
                let p = V3::new(out.zmp.point.x, out.zmp.point.y, out.zmp.point.z);
                let (l, r) = (feet(robot).left_foot_frame, feet(robot).right_foot_frame);
                let floor = v3(&case["links"][&l]["position"]).z.min(v3(&case["links"][&r]["position"]).z);
                assert!((p.z - floor).abs() < 1e-12, "{robot}: {} vs {floor}", p.z);
                let m = &case["momentum_fixed"];
                let f = v3(&m["linear_rate"]) + V3::z() * mass * 9.80665;
                let n = v3(&m["angular_rate"]) + (v3(&case["com"]) - p).cross(&f);
                // The rates are the velocities' difference: exact to rounding over dt.
                let scale = mass * 9.80665 * 1e-9 / dt;
                assert!(n.x.abs() < scale && n.y.abs() < scale, "{robot} case {k}: moment about the ZMP {n:?}");
                assert_eq!(out.zmp.header.frame_id.as_str(), gold["root"].as_str().unwrap());
            }
            // A repeated stamp gives no new rate; the first sample of a new core none.
            let mut fresh = core_for(file, feet(robot));
            let case = &gold["cases"][0];
            assert!(!fresh.process(&urdf_joint_state(&case["q"], Some(&case["qd"]), 1)).unwrap().has_zmp);
            assert!(!fresh.process(&urdf_joint_state(&case["q"], Some(&case["qd"]), 1)).unwrap().has_zmp);
        }
    }

    /// The ZMP with the IMU: in the footprint frame, and at rest under the CoM.
    #[test]
    fn model_zmp_with_the_imu_at_rest_is_under_the_com() {
        let g = gold2();
        let case = &g["bolt"]["cases"][1];
        let mut zero = case["qd"].clone();
        zero.as_object_mut().unwrap().values_mut().for_each(|v| *v = 0.0.into());
        let mut c = core_for("bolt.urdf", NodeParams { use_imu: true, ..feet("bolt") });
        let b = floats(&case["base_pose"]);
        let imu = Imu { orientation: Quaternion { x: b[3], y: b[4], z: b[5], w: b[6] }, ..Default::default() };
        c.imu(&imu).unwrap();
        c.process(&urdf_joint_state(&case["q"], Some(&zero), 1)).unwrap();
        let out = c.process(&urdf_joint_state(&case["q"], Some(&zero), 2)).unwrap();
        assert!(out.has_zmp && out.zmp.header.frame_id.as_str() == "base_footprint");
        // the footprint frame's origin is on the lower foot, its z up
        assert!((out.zmp.point.x - out.com.point.x).abs() < 1e-12 && (out.zmp.point.y - out.com.point.y).abs() < 1e-12);
        assert!(out.zmp.point.z.abs() < 1e-12, "{:?}", out.zmp.point);
    }

    /// The standing torques equal ~/joint_torques with the feet in contact (the stance
    /// foot, and the other within the height band) on a robot at rest, with and without
    /// the IMU.
    #[test]
    fn standing_torques_equal_the_service() {
        let g = gold2();
        for (robot, imu) in [("bolt", false), ("simple_humanoid_classical", false), ("simple_humanoid_classical", true)] {
            let gold = &g[robot];
            let p = NodeParams { publish_standing_torques: true, use_imu: imu, stance_side: "left".into(), ..feet(robot) };
            let mut c = core_for(gold["file"].as_str().unwrap(), p.clone());
            if imu {
                let b = floats(&gold["cases"][2]["base_pose"]);
                c.imu(&Imu { orientation: Quaternion { x: b[3], y: b[4], z: b[5], w: b[6] }, ..Default::default() }).unwrap();
            }
            for (k, case) in gold["cases"].as_array().unwrap().iter().enumerate() {
                let mut zero = case["qd"].clone();
                zero.as_object_mut().unwrap().values_mut().for_each(|v| *v = 0.0.into());
                let out = c.process(&urdf_joint_state(&case["q"], Some(&zero), 1 + k as i32)).unwrap().clone();
                assert!(out.has_standing_torques, "{robot}");
                let t = &out.standing_torques;
                let names: Vec<String> = c.robot().dof_names().map(str::to_string).collect();
                assert_eq!(t.name.as_slice(), names.as_slice());
                // The feet the contacts state has on the ground (the stance foot, and the
                // other within the height band).
                let feet = [(out.contacts.left_in_contact, &p.left_foot_frame), (out.contacts.right_in_contact, &p.right_foot_frame)];
                let req = JointTorquesRequest {
                    use_current_state: true,
                    floating_base: true,
                    contacts: feet.iter().filter(|(on, _)| *on).map(|(_, f)| f.to_string()).collect(),
                    ..Default::default()
                };
                assert!(!req.contacts.is_empty() && out.contacts.left_in_contact, "{robot}");
                let want = c.joint_torques(&req);
                assert!(want.success && want.message.contains("orientation from the IMU") == imu, "{}", want.message);
                for (a, b) in t.effort.as_slice().iter().zip(&want.effort) {
                    assert!((a - b).abs() <= 1e-12 * (1.0 + b.abs()), "{robot}: {a} vs {b}");
                }
                // a pose is held: some joint works
                assert!(t.effort.as_slice().iter().any(|e| e.abs() > 1e-3), "{robot}");
            }
        }
    }

    /// Sole rectangles from the parameters, turned with the foot (gold link poses) and
    /// projected on the floor; the hull of one sole is its four corners.
    #[test]
    fn support_polygon_of_the_stance_sole() {
        let g = gold2();
        let gold = &g["simple_humanoid_classical"];
        let p = NodeParams {
            sole_length: 0.22,
            sole_width: 0.1,
            sole_offset: vec![0.03, 0.0, -0.05],
            stance_side: "right".into(),
            ..feet("simple_humanoid_classical")
        };
        let mut c = core_for(gold["file"].as_str().unwrap(), p);
        for (k, case) in gold["cases"].as_array().unwrap().iter().enumerate() {
            let out = c.process(&urdf_joint_state(&case["q"], Some(&case["qd"]), 1 + k as i32)).unwrap();
            assert!(out.has_support_polygon);
            let link = &case["links"]["r_ankle"];
            let o = floats(&link["orientation"]);
            let r = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(o[3], o[0], o[1], o[2]));
            let t = v3(&link["position"]);
            let floor = t.z.min(v3(&case["links"]["l_ankle"]["position"]).z);
            let got = out.support_polygon.polygon.points.as_slice();
            assert_eq!(got.len(), 4);
            for (dx, dy) in [(0.11, 0.05), (-0.11, 0.05), (-0.11, -0.05), (0.11, -0.05)] {
                let w = t + r * V3::new(0.03 + dx, dy, -0.05);
                assert!(
                    got.iter().any(|q| (f64::from(q.x) - w.x).abs() < 1e-6
                        && (f64::from(q.y) - w.y).abs() < 1e-6
                        && (f64::from(q.z) - floor).abs() < 1e-6),
                    "corner {w:?} not in {got:?}"
                );
            }
            // counter-clockwise
            let a = |i: usize| V3::new(f64::from(got[i].x), f64::from(got[i].y), 0.0);
            assert!((a(1) - a(0)).cross(&(a(2) - a(1))).z > 0.0);
            assert!(out.balance_margins.capture_point_margin.is_finite());
        }
    }

    /// A foot link with a collision box: its bottom face; bad sole parameters by name.
    #[test]
    fn soles_from_a_collision_box_or_refused() {
        let urdf = std::fs::read_to_string(format!("{GOLD}bolt.urdf")).unwrap();
        let mesh = r#"<mesh filename="package://example-robot-data/robots/bolt_description/meshes/stl/bolt_foot.stl"/>"#;
        let marker = "<!-- FOOT COLLISION -->";
        let mut boxed = String::new();
        for (i, part) in urdf.split(marker).enumerate() {
            if i > 0 {
                boxed += marker;
                boxed += &part.replacen(mesh, r#"<box size="0.2 0.08 0.02"/>"#, 1);
            } else {
                boxed += part;
            }
        }
        assert!(boxed.matches("<box size=\"0.2 0.08 0.02\"/>").count() >= 2);
        let s = RobotSettings::from_urdf(&feet("bolt"), boxed.clone(), "bolt".into()).unwrap();
        let SoleShape::Rectangle(c) = s.soles[0] else { panic!("{:?}", s.soles[0]) };
        assert_eq!(c, [V3::new(0.1, 0.04, -0.01), V3::new(-0.1, 0.04, -0.01), V3::new(-0.1, -0.04, -0.01), V3::new(0.1, -0.04, -0.01)]);
        // the gold URDF's feet are meshes: point feet at the contact point
        let s = RobotSettings::from_urdf(&NodeParams { left_foot_contact: vec![0.0, 0.0, -0.01], ..feet("bolt") }, urdf.clone(), "bolt".into()).unwrap();
        assert_eq!(s.soles[0], SoleShape::Point(V3::new(0.0, 0.0, -0.01)));
        let e = RobotSettings::from_urdf(&NodeParams { sole_offset: vec![0.1, 0.0, 0.0], ..feet("bolt") }, urdf, "bolt".into()).unwrap_err();
        assert!(e.contains("sole_offset") && e.contains("sole_length"), "{e}");
        let bad = |v: &[(&str, crate::params::ParameterValue)]| {
            let values: Vec<(String, crate::params::ParameterValue)> = v.iter().map(|(n, v)| (n.to_string(), v.clone())).collect();
            NodeParams::from_values(&values).unwrap_err()
        };
        use crate::params::ParameterValue::Double;
        let e = bad(&[("sole_length", Double(0.2))]);
        assert!(e.contains("sole_length") && e.contains("sole_width") && !e.contains('\n'), "{e}");
        let e = bad(&[("sole_length", Double(f64::NAN)), ("sole_width", Double(0.1))]);
        assert!(e.contains("finite"), "{e}");
    }

    /// Every new output on the per-message path: no allocation after the first samples.
    #[test]
    fn balance_outputs_do_not_allocate() {
        let g = gold2();
        let gold = &g["simple_humanoid_classical"];
        let p = NodeParams { publish_standing_torques: true, sole_length: 0.2, sole_width: 0.1, ..feet("simple_humanoid_classical") };
        let mut c = core_for(gold["file"].as_str().unwrap(), p);
        let cases = gold["cases"].as_array().unwrap();
        let js: Vec<JointState> = (0..40).map(|k| urdf_joint_state(&cases[k % 4]["q"], Some(&cases[k % 4]["qd"]), 1 + k as i32)).collect();
        c.process(&js[0]).unwrap();
        let n = allocations(|| {
            for j in &js[1..] {
                let out = c.process(j).unwrap();
                assert!(out.has_zmp && out.has_support_polygon && out.has_standing_torques);
                std::hint::black_box((out.zmp.clone(), out.support_polygon.clone(), out.balance_margins.clone(), out.standing_torques.clone(), out.markers.clone()));
            }
        });
        assert_eq!(n, 0, "allocations on the balance path");
    }
}
