//! A JointState in, every output message out: kinematics, CoM, pendulum, TF and markers,
//! filled in place so that the hot path does not allocate.

use super::gravity::Gravity;
use super::publishers::Heard;
use super::input::{check_outputs, classify, classify_joint_state, Reason, Rejected};
use super::markers::{init_markers, update_markers, NUM_MARKERS};
use super::settings::Settings;
use crate::msgs::*;
use biped_model::chain::{forward_kinematics, Kinematics};
use biped_model::com::com_velocity;
use biped_model::estimate::{FiniteDifferences, NoRates, Rates, Sample as Differenced};
use biped_model::frames::{FramePose, FrameTree, NUM_FRAMES};
use biped_model::footprint::{ground_pendulum, Attitude, Footprint};
use biped_model::pendulum::{capture_point, pendulum_rates_with, pivot_velocity, robot_pendulum, PendulumCoords, Stance};
use biped_model::rnea::DynamicsWorkspace;
use biped_model::so3::quaternion_xyzw;
use biped_model::urdf::urdf;
use biped_model::{JointVector, Link, Model, Side, NUM_LINKS};

/// Frames that move with a joint (on /tf) and fixed ones (on /tf_static).
pub const NUM_MOVABLE: usize = 8;
pub const NUM_FIXED: usize = NUM_FRAMES - 1 - NUM_MOVABLE;

/// The last JointState that was processed, with everything the services and the
/// finite differences need.
#[derive(Clone, Copy, Debug)]
pub(super) struct Sample {
    pub q: JointVector,
    /// Measured, or estimated by finite differences; None when unknown.
    pub qd: Option<JointVector>,
    /// (x_A, y_A, α, φ, l)
    pub coords: PendulumCoords,
    pub rates: Option<PendulumCoords>,
    /// With `use_imu`: the base attitude the sample was taken with.
    pub attitude: Option<(Attitude, bool)>,
}

/// Every message one JointState produces (rates only when known).
#[derive(Clone, Debug, Default)]
pub struct Outputs {
    pub link_poses: PoseArray<NUM_LINKS>,
    pub com: PointStamped,
    pub com_velocity: Vector3Stamped,
    pub pivot: PointStamped,
    pub coordinates: Vector3Stamped,
    pub rates: Vector3Stamped,
    /// The movable joints' transforms, then with an IMU the footprint frame's.
    pub tf: TfList,
    /// ξ = c + ċ/ω on the pivot's ground plane; known with the CoM velocity.
    pub capture_point: PointStamped,
    pub has_capture_point: bool,
    /// Filled only with `publish_markers`.
    pub markers: MarkerArray<NUM_MARKERS>,
    /// false: com_velocity and rates are not known for this sample (first sample
    /// without velocities, or stamps not increasing) and are not to be published.
    pub has_com_velocity: bool,
    pub has_rates: bool,
    /// Set when a JointState without velocities could not be differentiated because its
    /// stamp is not after the previous one's (worth a warning: rates never appear).
    pub stamp_not_increasing: bool,
}

pub struct Core {
    pub(super) settings: Settings,
    kin: Kinematics,
    tree: FrameTree,
    /// Published name of every frame (prefix applied; the root renamed to base_frame).
    frame_ids: Vec<FrameId>,
    movable: [usize; NUM_MOVABLE],
    fixed: [usize; NUM_FIXED],
    relative: [FramePose; NUM_FRAMES],
    out: Outputs,
    pub(super) latest: Option<Sample>,
    differences: FiniteDifferences,
    pub(super) ws: DynamicsWorkspace,
    /// With `use_imu`: the latest base orientation; the pendulum outputs are then in its
    /// footprint frame.
    pub(super) gravity: Option<Gravity>,
    /// The outputs to fill; the others are left as they were (nobody would get them).
    pub heard: Heard,
}

fn transform(p: &FramePose) -> Transform {
    Transform { translation: vector(&p.translation), rotation: Quaternion::from_xyzw(quaternion_xyzw(&p.rotation)) }
}

impl Core {
    pub fn new(settings: Settings) -> Result<Core, String> {
        let tree = FrameTree::new(&settings.model);
        let frame_ids: Vec<FrameId> = tree
            .frames
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let name = if i == 0 { settings.base_frame.as_str() } else { f.name.as_str() };
                FrameId::new(&format!("{}{}", settings.frame_prefix, name))
            })
            .collect();
        let movable_list: Vec<usize> = (1..tree.frames.len()).filter(|&i| tree.is_movable(i)).collect();
        let fixed_list: Vec<usize> = (1..tree.frames.len()).filter(|&i| !tree.is_movable(i)).collect();
        let movable: [usize; NUM_MOVABLE] = movable_list.try_into().map_err(|v: Vec<usize>| {
            format!("internal: the frame tree has {} movable frames, expected {NUM_MOVABLE}", v.len())
        })?;
        let fixed: [usize; NUM_FIXED] = fixed_list.try_into().map_err(|v: Vec<usize>| {
            format!("internal: the frame tree has {} fixed frames, expected {NUM_FIXED}", v.len())
        })?;

        let gravity = settings.imu.as_ref().map(|(s, link)| Gravity::new(s.clone(), *link as usize, &settings.frame_prefix));
        let mut out = Outputs::default();
        let base = OutHeader { stamp: Time::ZERO, frame_id: frame_ids[0].clone() };
        let ground = OutHeader { stamp: Time::ZERO, frame_id: gravity.as_ref().map_or(frame_ids[0].clone(), |g| g.frame_id.clone()) };
        out.link_poses.header = base.clone();
        init_markers(&mut out.markers, &base, &settings.model);
        for h in [&mut out.com.header, &mut out.pivot.header, &mut out.capture_point.header] {
            *h = ground.clone();
        }
        for h in [&mut out.com_velocity.header, &mut out.coordinates.header, &mut out.rates.header] {
            *h = ground.clone();
        }
        let mut tf: Vec<TransformStamped> = movable
            .iter()
            .map(|&i| TransformStamped {
                header: OutHeader { stamp: Time::ZERO, frame_id: frame_ids[tree.frames[i].parent.unwrap_or(0)].clone() },
                child_frame_id: frame_ids[i].clone(),
                transform: Transform::default(),
            })
            .collect();
        if let Some(g) = &gravity {
            tf.push(TransformStamped { header: base.clone(), child_frame_id: g.frame_id.clone(), transform: Transform::default() });
        }
        out.tf.transforms = SharedSeq::new(tf);
        Ok(Core {
            settings,
            kin: Kinematics::new(),
            tree,
            frame_ids,
            movable,
            fixed,
            relative: [FramePose::default(); NUM_FRAMES],
            out,
            latest: None,
            differences: FiniteDifferences::new(),
            gravity,
            heard: Heard::default(),
            ws: DynamicsWorkspace::new(),
        })
    }

    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    pub fn model(&self) -> &Model {
        &self.settings.model
    }

    pub fn base_frame_id(&self) -> &FrameId {
        &self.frame_ids[0]
    }

    /// (parent, child) of every transform on /tf, in message order.
    #[cfg(test)]
    pub fn movable_frames(&self) -> Vec<(String, String)> {
        self.movable
            .iter()
            .map(|&i| {
                let p = self.tree.frames[i].parent.unwrap_or(0);
                (self.frame_ids[p].as_str().to_string(), self.frame_ids[i].as_str().to_string())
            })
            .collect()
    }

    /// The transforms of the fixed frames (toe, sole), stamped `stamp`: constant, so
    /// computed at the zero configuration.
    pub fn static_transforms(&mut self, stamp: Time) -> TfMessage<NUM_FIXED> {
        forward_kinematics(&self.settings.model, &mut self.kin, &JointVector::ZERO);
        self.tree.relative_poses(&self.kin, &mut self.relative);
        let mut msg = TfMessage::<NUM_FIXED>::default();
        for (k, &i) in self.fixed.iter().enumerate() {
            let parent = self.tree.frames[i].parent.unwrap_or(0);
            msg.transforms.0[k] = TransformStamped {
                header: OutHeader { stamp, frame_id: self.frame_ids[parent].clone() },
                child_frame_id: self.frame_ids[i].clone(),
                transform: transform(&self.relative[i]),
            };
        }
        msg
    }

    /// Processes one JointState: joints mapped by name (unknown names ignored), then
    /// kinematics, CoM, pendulum and TF, all stamped with the message's stamp.
    pub fn process(&mut self, js: &JointState) -> Result<&Outputs, Rejected> {
        let model = &self.settings.model;
        let q = model
            .joint_vector_from_names(&js.name, &js.position, "position", true)
            .map_err(|e| classify_joint_state(e, model, &js.name))?;
        let measured = if js.velocity.is_empty() {
            None
        } else {
            Some(model.joint_vector_from_names(&js.name, &js.velocity, "velocity", true).map_err(classify)?)
        };
        forward_kinematics(model, &mut self.kin, &q);
        let kin = &self.kin;
        let com_root = kin.com;
        // With an IMU, "lower" and "vertical" are gravity's (the footprint frame); without,
        // the pelvis frame's.
        let attitude = match &self.gravity {
            None => None,
            Some(g) => Some(
                g.attitude(&kin.link_rotation[g.link])
                    .ok_or_else(|| Rejected { reason: Reason::NoImu, message: g.waiting() })?,
            ),
        };
        // [left, right] contact points: the footprint's soles and the stance candidates.
        let soles = [Side::Left, Side::Right].map(|s| self.settings.pivot.point(kin, s));
        let ground = attitude
            .as_ref()
            .zip(self.gravity.as_ref())
            .map(|((att, _), g)| Footprint::new(att, g.settings.heading, &soles));
        let stance = match (&ground, self.settings.stance) {
            (Some(f), Stance::Auto) => {
                if f.height(&soles[0]) < f.height(&soles[1]) { Stance::Left } else { Stance::Right }
            }
            (_, s) => s,
        };
        let pendulum = robot_pendulum(kin, stance, self.settings.pivot).map_err(classify)?;
        let (com, pivot, coords, measured_rates) = match &ground {
            None => (
                com_root,
                pendulum.pivot,
                pendulum.coords,
                measured.map(|qd| {
                    let v = com_velocity(model, kin, &qd);
                    (v, pendulum_rates_with(kin, &pendulum, &qd, &v))
                }),
            ),
            Some(f) => {
                let velocities =
                    measured.map(|qd| (com_velocity(model, kin, &qd), pivot_velocity(kin, &pendulum, &qd)));
                let gp = ground_pendulum(f, &com_root, &pendulum.pivot, velocities).map_err(classify)?;
                (gp.com, gp.pivot, gp.coords, gp.com_velocity.zip(gp.rates))
            }
        };
        let sample = Differenced { stamp_ns: js.header.stamp.to_nanos(), q, com, stance: pendulum.stance, coords };
        let mut stamp_not_increasing = false;
        let rates = match (&measured, measured_rates) {
            (Some(qd), Some((v, r))) => {
                let rates = Rates { qd: Some(*qd), com_velocity: Some(v), pendulum: Some(r) };
                self.differences.record(&sample, rates);
                rates
            }
            _ => match self.differences.update(&sample) {
                Ok(r) => r,
                Err(NoRates::StampNotIncreasing) => {
                    stamp_not_increasing = true;
                    Rates::default()
                }
                Err(NoRates::First) => Rates::default(),
            },
        };
        // Differenced joint velocities through the same formulas as measured ones: the CoM
        // over the ground with the pivot at rest, as the published definition says (a
        // difference of the footprint-frame CoM would carry the frame's own motion).
        let rates = match (&ground, &measured, rates.qd) {
            (Some(f), None, Some(qd)) => {
                let velocities = (com_velocity(model, kin, &qd), pivot_velocity(kin, &pendulum, &qd));
                let gp = ground_pendulum(f, &com_root, &pendulum.pivot, Some(velocities)).map_err(classify)?;
                Rates { qd: Some(qd), com_velocity: gp.com_velocity, pendulum: gp.rates.filter(|_| rates.pendulum.is_some()) }
            }
            _ => rates,
        };
        let (com_vel, rates_p) = (rates.com_velocity, rates.pendulum);
        let xi = com_vel.and_then(|v| capture_point(&com, &v, pivot.z, model.gravity));
        check_outputs(com_vel, rates_p, xi)?;
        self.latest = Some(Sample { q, qd: rates.qd, coords, rates: rates_p, attitude });
        let rates = rates_p;

        let stamp = js.header.stamp;
        let out = &mut self.out;
        if self.heard.link_poses {
            out.link_poses.header.stamp = stamp;
            for (k, link) in Link::ALL.iter().enumerate() {
                out.link_poses.poses.0[k] = Pose {
                    position: point(&kin.link_origin(*link)),
                    orientation: Quaternion::from_xyzw(quaternion_xyzw(&kin.link_rotation[*link as usize])),
                };
            }
        }
        out.com.header.stamp = stamp;
        out.com.point = point(&com);
        out.pivot.header.stamp = stamp;
        out.pivot.point = point(&pivot);
        out.coordinates.header.stamp = stamp;
        out.coordinates.vector = Vector3 { x: coords.alpha, y: coords.phi, z: coords.l };
        out.stamp_not_increasing = stamp_not_increasing;
        out.has_com_velocity = com_vel.is_some();
        out.com_velocity.header.stamp = stamp;
        out.com_velocity.vector = vector(&com_vel.unwrap_or_default());
        out.has_rates = rates.is_some();
        let r = rates.unwrap_or_default();
        out.rates.header.stamp = stamp;
        out.rates.vector = Vector3 { x: r.alpha, y: r.phi, z: r.l };
        out.has_capture_point = xi.is_some();
        out.capture_point.header.stamp = stamp;
        out.capture_point.point = point(&xi.unwrap_or_default());
        if self.settings.publish_markers && self.heard.markers {
            // Drawn with the links, in the root frame.
            let xi_root = match &ground {
                Some(f) => xi.map(|x| f.pose.act(&x)),
                None => xi,
            };
            update_markers(&mut out.markers, stamp, kin, &com_root, &pendulum.pivot, xi_root);
        }
        if self.settings.publish_tf && self.heard.tf {
            self.tree.relative_poses(kin, &mut self.relative);
            let tf = out.tf.transforms.fill();
            for (t, &i) in tf.iter_mut().zip(&self.movable) {
                t.header.stamp = stamp;
                t.transform = transform(&self.relative[i]);
            }
            if let Some(f) = &ground {
                let t = &mut tf[NUM_MOVABLE];
                t.header.stamp = stamp;
                t.transform = tf_transform(&f.pose);
            }
        }
        Ok(&self.out)
    }

    /// An Imu message: the base orientation for the next JointStates.
    pub fn imu(&mut self, m: &Imu) -> Result<(), String> {
        match &mut self.gravity {
            Some(g) => g.update(m),
            None => Err("use_imu is false".into()),
        }
    }

    /// The URDF of the `chained` model, its root link called `base_frame` as on TF. Without
    /// `frame_prefix`: consumers (robot_state_publisher, RViz's TF Prefix) add their own, as
    /// robot_state_publisher publishes the URDF unchanged.
    pub fn robot_description(&self) -> String {
        urdf(&self.settings.model, "", &self.settings.base_frame)
    }

    /// True once a good JointState has been processed.
    #[cfg(test)]
    pub fn has_state(&self) -> bool {
        self.latest.is_some()
    }

}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::node::input::Reason;
    use crate::node::markers::*;
    use crate::node::settings::NodeParams;
    use biped_model::pendulum::{generalized_forces, robot_pendulum_rates, Pivot, Stance};
    use biped_model::rnea::{inverse_dynamics, inverse_dynamics_floating, BaseState};
    use biped_model::urdf::SEGMENT_COLOURS;
    use nalgebra::Vector3 as V3;

    fn core() -> Core {
        Core::new(Settings::from_params(&NodeParams::default()).unwrap()).unwrap()
    }

    const Q: [f64; 8] = [0.3, -0.2, 0.5, -0.4, -0.1, 0.15, 0.7, 0.2];
    const QD: [f64; 8] = [0.5, -0.3, 0.2, 0.1, -0.4, 0.25, -0.6, 0.35];

    /// A JointState in a shuffled order with an extra unknown joint.
    fn joint_state(q: &[f64; 8], qd: Option<&[f64; 8]>, sec: i32, nanosec: u32) -> JointState {
        let model = Model::thesis();
        let order = [5usize, 2, 7, 0, 3, 6, 1, 4];
        let mut js = JointState::default();
        js.header.stamp = Time::new(sec, nanosec);
        js.name.push("gripper".into());
        js.position.push(f64::NAN); // unknown joints are ignored, even when not finite
        if qd.is_some() {
            js.velocity.push(1.0);
        }
        for &i in &order {
            js.name.push(model.joint_name(i).to_string());
            js.position.push(q[i]);
            if let Some(qd) = qd {
                js.velocity.push(qd[i]);
            }
        }
        js
    }

    #[test]
    fn maps_joints_by_name_and_fills_every_output() {
        let mut c = core();
        let model = Model::thesis();
        let out = c.process(&joint_state(&Q, Some(&QD), 12, 345)).unwrap().clone();
        let mut kin = Kinematics::new();
        forward_kinematics(&model, &mut kin, &JointVector(Q));
        assert_eq!(out.com.point, point(&kin.com));
        assert_eq!(out.com.header.stamp, Time::new(12, 345));
        assert_eq!(out.com.header.frame_id.as_str(), "pelvis");
        for (k, link) in Link::ALL.iter().enumerate() {
            assert_eq!(out.link_poses.poses.0[k].position, point(&kin.link_origin(*link)));
        }
        assert_eq!(out.link_poses.poses.0[0].orientation, Quaternion::default());
        let pend = robot_pendulum(&kin, Stance::Auto, Pivot::FootCentre).unwrap();
        assert_eq!(out.pivot.point, point(&pend.pivot));
        assert_eq!(out.coordinates.vector, Vector3 { x: pend.coords.alpha, y: pend.coords.phi, z: pend.coords.l });
        assert!(out.has_rates && out.has_com_velocity);
        let qd = JointVector(QD);
        assert_eq!(out.com_velocity.vector, vector(&com_velocity(&model, &kin, &qd)));
        let r = robot_pendulum_rates(&model, &kin, &pend, &qd);
        assert_eq!(out.rates.vector, Vector3 { x: r.alpha, y: r.phi, z: r.l });
        // TF: parent → child of each movable frame
        let frames = c.movable_frames();
        assert_eq!(frames[0], ("pelvis".to_string(), "right_hip".to_string()));
        assert_eq!(frames[1], ("right_hip".to_string(), "right_thigh".to_string()));
        assert_eq!(frames[3], ("right_shank".to_string(), "right_foot".to_string()));
        assert_eq!(frames[4], ("pelvis".to_string(), "left_hip".to_string()));
        assert_eq!(out.tf.transforms.0[0].header.stamp, Time::new(12, 345));
        assert_eq!(out.tf.transforms.0[0].transform.translation, Vector3 { x: 1.0, y: 0.0, z: 0.0 });
    }

    #[test]
    fn static_transforms_and_prefix() {
        let p = NodeParams { frame_prefix: "robot1/".into(), base_frame: "base_link".into(), ..NodeParams::default() };
        let mut c = Core::new(Settings::from_params(&p).unwrap()).unwrap();
        let s = c.static_transforms(Time::new(1, 2));
        let names: Vec<(&str, &str)> =
            s.transforms.0.iter().map(|t| (t.header.frame_id.as_str(), t.child_frame_id.as_str())).collect();
        assert_eq!(
            names,
            [
                ("robot1/right_foot", "robot1/right_toe"),
                ("robot1/right_foot", "robot1/right_sole"),
                ("robot1/left_foot", "robot1/left_toe"),
                ("robot1/left_foot", "robot1/left_sole")
            ]
        );
        assert_eq!(s.transforms.0[0].transform.translation, Vector3 { x: 0.0, y: 0.5, z: 0.0 });
        assert_eq!(s.transforms.0[1].transform.translation, Vector3 { x: 0.0, y: 0.25, z: 0.0 });
        assert_eq!(c.movable_frames()[0], ("robot1/base_link".to_string(), "robot1/right_hip".to_string()));
        assert_eq!(c.base_frame_id().as_str(), "robot1/base_link");
    }

    #[test]
    fn bad_joint_states_are_rejected_with_a_reason() {
        let mut c = core();
        let mut js = joint_state(&Q, Some(&QD), 1, 0);
        js.position.pop();
        let e = c.process(&js).unwrap_err();
        assert_eq!(e.reason, Reason::Lengths);
        assert!(e.message.contains("position has 8 values but name has 9"), "{}", e.message);

        let mut js = joint_state(&Q, Some(&QD), 1, 0);
        js.velocity.push(0.0);
        assert_eq!(c.process(&js).unwrap_err().reason, Reason::Lengths);

        let mut js = joint_state(&Q, Some(&QD), 1, 0);
        js.position[3] = f64::INFINITY;
        let e = c.process(&js).unwrap_err();
        assert_eq!(e.reason, Reason::NonFinite);
        assert!(e.message.contains("left_ankle") && e.message.contains("finite"), "{}", e.message);

        let mut js = joint_state(&Q, None, 1, 0);
        js.name.remove(2);
        js.position.remove(2);
        let e = c.process(&js).unwrap_err();
        assert_eq!(e.reason, Reason::MissingJoint);
        assert!(e.message.contains("right_knee"), "{}", e.message);

        let mut js = joint_state(&Q, None, 1, 0);
        js.name[1] = js.name[2].clone();
        assert_eq!(c.process(&js).unwrap_err().reason, Reason::DuplicateJoint);

        assert!(!c.has_state());
        assert!(c.process(&joint_state(&Q, None, 1, 0)).is_ok());
        assert!(c.has_state());
    }

    #[test]
    fn imu_outputs_from_differences_match_measured_velocities() {
        // Two samples dt apart without velocities give, to O(dt), what one sample with the
        // velocities gives: the same definitions, not a difference of the frame's motion.
        let params = NodeParams { use_imu: true, ..Default::default() };
        let imu = Imu { orientation: Quaternion { x: 0.1, y: -0.15, z: 0.4, w: 1.0 }, ..Default::default() };
        let mut measured = Core::new(Settings::from_params(&params).unwrap()).unwrap();
        measured.imu(&imu).unwrap();
        let want = measured.process(&joint_state(&Q, Some(&QD), 1, 0)).unwrap().clone();
        assert_eq!(want.com_velocity.header.frame_id.as_str(), "base_footprint");
        let mut differenced = Core::new(Settings::from_params(&params).unwrap()).unwrap();
        differenced.imu(&imu).unwrap();
        let dt = 1e-6;
        let before: [f64; 8] = std::array::from_fn(|i| Q[i] - dt * QD[i]);
        differenced.process(&joint_state(&before, None, 0, 999_999_000)).unwrap();
        let got = differenced.process(&joint_state(&Q, None, 1, 0)).unwrap();
        assert!(got.has_com_velocity && got.has_rates && got.has_capture_point);
        let near = |a: &Vector3, b: &Vector3, what: &str| {
            assert!((a.x - b.x).abs() + (a.y - b.y).abs() + (a.z - b.z).abs() < 1e-5, "{what}: {a:?} vs {b:?}");
        };
        near(&got.com_velocity.vector, &want.com_velocity.vector, "com velocity");
        near(&got.rates.vector, &want.rates.vector, "rates");
        let (a, b) = (&got.capture_point.point, &want.capture_point.point);
        assert!((a.x - b.x).abs() + (a.y - b.y).abs() < 1e-5, "capture point {a:?} vs {b:?}");
    }

    #[test]
    fn overflowing_velocities_are_refused_by_name() {
        // Finite input (issue 10 item 6): 1e308 rad/s gives an infinite CoM velocity.
        let mut c = core();
        let e = c.process(&joint_state(&Q, Some(&[1e308; 8]), 1, 0)).unwrap_err();
        assert_eq!(e.reason, Reason::Overflow, "{}", e.message);
        assert!(e.message.contains("not finite"), "{}", e.message);
        assert!(!c.has_state());
        assert!(c.process(&joint_state(&Q, Some(&QD), 2, 0)).unwrap().has_capture_point);
    }

    #[test]
    fn rates_by_finite_differences_without_velocities() {
        let mut c = core();
        let q2: [f64; 8] = std::array::from_fn(|i| Q[i] + 0.01 * QD[i]);
        let out1 = c.process(&joint_state(&Q, None, 10, 0)).unwrap().clone();
        assert!(!out1.has_rates && !out1.has_com_velocity);
        // use_current_state needs rates
        let r = c.pendulum_forces(&PendulumForcesRequest { use_current_state: true, ..Default::default() });
        assert!(!r.success && r.message.contains("rates"), "{}", r.message);
        let out2 = c.process(&joint_state(&q2, None, 10, 20_000_000)).unwrap().clone();
        assert!(out2.has_rates && out2.has_com_velocity);
        let dt = 0.02;
        let com_v = (V3::new(out2.com.point.x, out2.com.point.y, out2.com.point.z)
            - V3::new(out1.com.point.x, out1.com.point.y, out1.com.point.z))
            / dt;
        assert!(
            (V3::new(out2.com_velocity.vector.x, out2.com_velocity.vector.y, out2.com_velocity.vector.z) - com_v)
                .norm()
                < 1e-12
        );
        let alpha_dot = (out2.coordinates.vector.x - out1.coordinates.vector.x) / dt;
        assert!((out2.rates.vector.x - alpha_dot).abs() < 1e-12);
        // the same sample again keeps its rates
        let out3 = c.process(&joint_state(&q2, None, 10, 20_000_000)).unwrap().clone();
        assert!(out3.has_rates);
        assert_eq!(out3.rates.vector, out2.rates.vector);
        // a stamp going backwards: no rates
        let out4 = c.process(&joint_state(&Q, None, 9, 0)).unwrap().clone();
        assert!(!out4.has_rates && out4.stamp_not_increasing);
        assert!(!out2.stamp_not_increasing && !out1.stamp_not_increasing);
        // the joint velocity estimate feeds JointTorques' use_current_state
        c.process(&joint_state(&q2, None, 9, 20_000_000)).unwrap();
        let t = c.joint_torques(&JointTorquesRequest { use_current_state: true, ..Default::default() });
        assert!(t.success, "{}", t.message);
    }

    #[test]
    fn pendulum_service() {
        let c = core();
        let model = Model::thesis();
        let req = PendulumForcesRequest {
            use_current_state: false,
            q: [0.1, -0.2, 0.3, 0.8, 2.5],
            q_dot: [0.0, 0.1, 0.2, -0.3, 0.05],
            q_ddot: [0.4, 0.0, -0.1, 0.2, 0.3],
            mass: 0.0,
            gravity: 0.0,
        };
        let r = c.pendulum_forces(&req);
        assert!(r.success, "{}", r.message);
        let f = generalized_forces(
            &PendulumCoords::from_array(req.q),
            &PendulumCoords::from_array(req.q_dot),
            &PendulumCoords::from_array(req.q_ddot),
            model.total_mass,
            model.gravity,
        );
        assert_eq!([r.f_x, r.f_y, r.q_alpha, r.q_phi, r.f_l], f.to_array());
        assert_eq!(r.q_used, req.q);
        for (bad, needle) in [
            (PendulumForcesRequest { q: [0.0, 0.0, 0.1, 0.0, 0.0], ..req.clone() }, "length"),
            (PendulumForcesRequest { q: [0.0, 0.0, 0.1, 0.0, -1.0], ..req.clone() }, "length"),
            (PendulumForcesRequest { q_dot: [f64::NAN, 0.0, 0.0, 0.0, 0.0], ..req.clone() }, "q_dot"),
            (PendulumForcesRequest { mass: -1.0, ..req.clone() }, "mass"),
            (PendulumForcesRequest { use_current_state: true, ..req.clone() }, "no valid JointState"),
        ] {
            let r = c.pendulum_forces(&bad);
            assert!(!r.success);
            assert!(r.message.contains(needle), "{}", r.message);
        }
    }

    #[test]
    fn torque_service() {
        let mut c = core();
        let model = Model::thesis();
        let order = [3usize, 0, 7, 1, 6, 2, 5, 4];
        let name: Vec<String> = order.iter().map(|&i| model.joint_name(i).to_string()).collect();
        let req = JointTorquesRequest {
            name: name.clone(),
            position: order.iter().map(|&i| Q[i]).collect(),
            velocity: order.iter().map(|&i| QD[i]).collect(),
            acceleration: vec![],
            ..Default::default()
        };
        let r = c.joint_torques(&req);
        assert!(r.success, "{}", r.message);
        let mut ws = DynamicsWorkspace::new();
        let tau = inverse_dynamics(&model, &mut ws, &JointVector(Q), &JointVector(QD), &JointVector::ZERO).unwrap();
        assert_eq!(r.name, name);
        for (k, &i) in order.iter().enumerate() {
            assert_eq!(r.effort[k], tau[i]);
        }
        assert_eq!(r.base_wrench, Wrench::default());

        let floating = JointTorquesRequest {
            floating_base: true,
            base_pose: Pose { position: Point { x: 0.0, y: 0.0, z: 4.0 }, orientation: Quaternion::default() },
            base_velocity: Twist {
                linear: Vector3 { x: 0.1, y: 0.0, z: 0.0 },
                angular: Vector3 { x: 0.0, y: 0.2, z: 0.0 },
            },
            ..req.clone()
        };
        let r = c.joint_torques(&floating);
        assert!(r.success, "{}", r.message);
        let base = BaseState {
            position: [0.0, 0.0, 4.0],
            orientation: [0.0, 0.0, 0.0, 1.0],
            velocity: [0.1, 0.0, 0.0, 0.0, 0.2, 0.0],
            acceleration: [0.0; 6],
        };
        let (tau, w) =
            inverse_dynamics_floating(&model, &mut ws, &base, &JointVector(Q), &JointVector(QD), &JointVector::ZERO)
                .unwrap();
        assert_eq!(r.effort[0], tau[order[0]]);
        assert_eq!(r.base_wrench.force.z, w[2]);
        assert_eq!(r.base_wrench.torque.y, w[4]);

        let mut unknown = req.clone();
        unknown.name[0] = "elbow".into();
        let mut short = req.clone();
        short.position.pop();
        let mut missing = req.clone();
        missing.name.pop();
        missing.position.pop();
        missing.velocity.pop();
        let mut nan = req.clone();
        nan.velocity[2] = f64::NAN;
        let zero_quat = JointTorquesRequest {
            base_pose: Pose { orientation: Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 0.0 }, ..Pose::default() },
            ..floating.clone()
        };
        for (bad, needle) in [
            (unknown, "unknown joint name 'elbow'"),
            (short, "position: expected 8 values, got 7"),
            (missing, "is missing"),
            (nan, "finite"),
            (zero_quat, "quaternion"),
            (JointTorquesRequest { use_current_state: true, ..req.clone() }, "no valid JointState"),
        ] {
            let r = c.joint_torques(&bad);
            assert!(!r.success);
            assert!(r.message.contains(needle), "{}", r.message);
        }
        c.process(&joint_state(&Q, Some(&QD), 1, 0)).unwrap();
        let cur = c.joint_torques(&JointTorquesRequest { use_current_state: true, ..Default::default() });
        assert!(cur.success, "{}", cur.message);
        assert_eq!(cur.name, model.joint_names());
        for i in 0..8 {
            assert_eq!(cur.effort[i], tau_fixed(&model, i));
        }
        let bad_acc = c.joint_torques(&JointTorquesRequest {
            use_current_state: true,
            acceleration: vec![1.0],
            ..Default::default()
        });
        assert!(!bad_acc.success && bad_acc.message.contains("acceleration"), "{}", bad_acc.message);

        // the thesis convention has no dynamics
        let p = NodeParams { axis_convention: "thesis".into(), ..NodeParams::default() };
        let mut thesis = Core::new(Settings::from_params(&p).unwrap()).unwrap();
        let r = thesis.joint_torques(&req);
        assert!(!r.success && r.message.contains("chained"), "{}", r.message);
    }

    fn tau_fixed(model: &Model, i: usize) -> f64 {
        let mut ws = DynamicsWorkspace::new();
        inverse_dynamics(model, &mut ws, &JointVector(Q), &JointVector(QD), &JointVector::ZERO).unwrap()[i]
    }

    /// Counts this thread's allocations while armed (the global allocator of the node's
    /// unit-test binary).
    pub(crate) mod counting {
        use std::alloc::{GlobalAlloc, Layout, System};
        use std::cell::Cell;

        pub struct Counting;
        thread_local! {
            static ARMED: Cell<bool> = const { Cell::new(false) };
            static COUNT: Cell<usize> = const { Cell::new(0) };
        }
        unsafe impl GlobalAlloc for Counting {
            unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
                let _ = ARMED.try_with(|a| {
                    if a.get() {
                        COUNT.with(|c| c.set(c.get() + 1));
                    }
                });
                unsafe { System.alloc(layout) }
            }
            unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
                unsafe { System.dealloc(ptr, layout) }
            }
        }
        #[global_allocator]
        static GLOBAL: Counting = Counting;

        pub fn allocations(f: impl FnOnce()) -> usize {
            COUNT.with(|c| c.set(0));
            ARMED.with(|a| a.set(true));
            f();
            ARMED.with(|a| a.set(false));
            COUNT.with(|c| c.get())
        }
    }

    /// Outputs nobody hears are not filled (they keep the last filled values), and what
    /// is filled does not depend on what is heard.
    #[test]
    fn unheard_outputs_are_left_as_they_were() {
        let (mut all, mut some) = (core(), core());
        some.heard = Heard { link_poses: false, markers: false, tf: true };
        let first = joint_state(&Q, Some(&QD), 1, 0);
        let second = joint_state(&Q.map(|v| v + 0.2), Some(&QD), 2, 0);
        all.process(&first).unwrap();
        let old = some.process(&first).unwrap().clone();
        let want = all.process(&second).unwrap().clone();
        let got = some.process(&second).unwrap().clone();
        assert_eq!(got.link_poses, old.link_poses);
        // (no PartialEq for markers: Duration has none; Debug prints every field exactly)
        let dbg = |o: &Outputs| format!("{:?}", o.markers);
        assert_eq!(dbg(&got), dbg(&old));
        assert_ne!(want.link_poses, old.link_poses);
        assert_ne!(dbg(&want), dbg(&old));
        assert_eq!((got.tf, got.com, got.com_velocity), (want.tf.clone(), want.com, want.com_velocity));
        assert_eq!((got.pivot, got.coordinates, got.rates, got.capture_point),
                   (want.pivot, want.coordinates, want.rates, want.capture_point));
        some.heard = Heard { link_poses: true, markers: true, tf: false };
        let third = joint_state(&Q.map(|v| v - 0.1), Some(&QD), 3, 0);
        let want = all.process(&third).unwrap().clone();
        let got = some.process(&third).unwrap().clone();
        assert_eq!((&got.link_poses, dbg(&got)), (&want.link_poses, dbg(&want)));
        assert_ne!(got.tf, want.tf);
    }

    #[test]
    fn the_hot_path_does_not_allocate() {
        use counting::allocations;
        assert_eq!(allocations(|| drop(std::hint::black_box(vec![1u8; 16]))), 1);
        let mut c = core();
        let with_velocities = joint_state(&Q, Some(&QD), 1, 0);
        let positions: Vec<JointState> =
            (0..50).map(|k| joint_state(&Q.map(|v| v + 1e-3 * k as f64), None, 2, k * 1_000_000)).collect();
        c.process(&with_velocities).unwrap();
        let n = allocations(|| {
            for _ in 0..50 {
                // what the node does per message: process, then copy each message out to publish
                let out = c.process(&with_velocities).unwrap();
                std::hint::black_box((
                    out.link_poses.clone(),
                    out.com.clone(),
                    out.com_velocity.clone(),
                    out.tf.clone(),
                    out.capture_point.clone(),
                    out.markers.clone(),
                ));
            }
            for js in &positions {
                let out = c.process(js).unwrap();
                std::hint::black_box((
                    out.pivot.clone(),
                    out.coordinates.clone(),
                    out.rates.clone(),
                    out.tf.clone(),
                    out.markers.clone(),
                ));
            }
        });
        assert_eq!(n, 0, "allocations on the JointState path");
    }

    #[test]
    fn markers_and_capture_point() {
        let mut c = core();
        let model = Model::thesis();
        let mut kin = Kinematics::new();
        forward_kinematics(&model, &mut kin, &JointVector(Q));
        // without velocities the first sample has no CoM velocity, so no capture point
        let out = c.process(&joint_state(&Q, None, 4, 0)).unwrap().clone();
        assert!(!out.has_capture_point);
        assert_eq!(out.markers.markers.0[MARKER_CAPTURE].action, marker::DELETE);

        let out = c.process(&joint_state(&Q, Some(&QD), 5, 6)).unwrap().clone();
        let m = &out.markers.markers.0;
        let ids: Vec<(&str, i32)> = m.iter().map(|mk| (mk.ns.as_str(), mk.id)).collect();
        assert_eq!(
            ids,
            [
                ("links", 0),
                ("links", 1),
                ("links", 2),
                ("links", 3),
                ("links", 4),
                ("links", 5),
                ("links", 6),
                ("com", 0),
                ("pendulum", 0),
                ("pendulum", 1),
                ("capture_point", 0)
            ]
        );
        for mk in m {
            assert_eq!(mk.header.stamp, Time::new(5, 6));
            assert_eq!(mk.header.frame_id.as_str(), "pelvis");
            assert_eq!(mk.action, marker::ADD);
        }
        let p = |v: &V3<f64>| point(v);
        assert_eq!(m[0].points.as_slice(), [p(&kin.points[0][0]), p(&kin.points[1][0])]);
        assert_eq!(m[3].points.as_slice(), [p(&kin.points[0][2]), p(&kin.points[0][3])]);
        assert_eq!(m[5].points.as_slice(), [p(&kin.points[1][1]), p(&kin.points[1][2])]);
        for (k, segment) in [(0, 0), (1, 1), (2, 2), (3, 3), (4, 1), (5, 2), (6, 3)] {
            assert_eq!(m[k].kind, marker::LINE_STRIP);
            assert_eq!(m[k].color, ColorRgba::from_rgba(SEGMENT_COLOURS[segment].1));
        }
        assert_eq!(m[MARKER_COM].kind, marker::SPHERE);
        assert_eq!(m[MARKER_COM].color, ColorRgba { r: 1.0, g: 0.0, b: 0.0, a: 1.0 });
        assert_eq!(m[MARKER_COM].pose.position, out.com.point);
        assert_eq!(m[MARKER_PIVOT].pose.position, out.pivot.point);
        assert_eq!(m[MARKER_LEG].points.as_slice(), [out.pivot.point, out.com.point]);
        // ξ = c + ċ/ω, ω = √(g/h), on the pivot's plane
        assert!(out.has_capture_point);
        let v = com_velocity(&model, &kin, &JointVector(QD));
        let h = kin.com.z - out.pivot.point.z;
        let w = (model.gravity / h).sqrt();
        let xi = out.capture_point.point;
        assert!((xi.x - (kin.com.x + v.x / w)).abs() < 1e-12 && (xi.y - (kin.com.y + v.y / w)).abs() < 1e-12);
        assert_eq!(xi.z, out.pivot.point.z);
        assert_eq!(m[MARKER_CAPTURE].pose.position, xi);
        assert_eq!(out.capture_point.header.stamp, Time::new(5, 6));
    }

    #[test]
    fn joint_states_of_another_robot_say_what_to_do() {
        let mut c = core();
        let js =
            JointState { name: vec!["elbow".into(), "wrist".into()], position: vec![0.0, 1.0], ..Default::default() };
        let e = c.process(&js).unwrap_err();
        assert_eq!(e.reason, Reason::NoKnownJoint);
        assert!(
            e.message.starts_with("none of the 8 configured joints (right_hip_pitch, right_hip_roll,"),
            "{}",
            e.message
        );
        assert!(e.message.contains("(names: elbow, wrist)") && e.message.contains("set config_file"), "{}", e.message);
        // one known name: the usual "missing" message
        let js = JointState { name: vec!["right_knee".into()], position: vec![0.0], ..Default::default() };
        assert_eq!(c.process(&js).unwrap_err().reason, Reason::MissingJoint);
        // no names at all
        assert_eq!(c.process(&JointState::default()).unwrap_err().reason, Reason::MissingJoint);
        // many names are cut short
        let many: Vec<String> = (0..20).map(|i| format!("j{i}")).collect();
        let js = JointState { position: vec![0.0; 20], name: many, ..Default::default() };
        let e = c.process(&js).unwrap_err();
        assert!(e.message.contains("j11, ... (8 more)"), "{}", e.message);
    }

    #[test]
    fn robot_description_has_no_frame_prefix() {
        let p = NodeParams { frame_prefix: "robot1/".into(), base_frame: "base_link".into(), ..NodeParams::default() };
        let c = Core::new(Settings::from_params(&p).unwrap()).unwrap();
        let robot = urdf_rs::read_from_string(&c.robot_description()).unwrap();
        let links: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
        assert_eq!(links[0], "base_link");
        assert!(links.iter().all(|l| !l.contains("robot1/") && *l != "pelvis"), "{links:?}");
        let from_base: Vec<&str> =
            robot.joints.iter().filter(|j| j.parent.link == "base_link").map(|j| j.name.as_str()).collect();
        assert_eq!(from_base, ["right_hip_pitch", "left_hip_pitch"]);
        // the root link keeps the pelvis's mass
        assert_eq!(robot.links[0].inertial.mass.value, 1.0);
        // TF has the prefix
        assert!(c.movable_frames().iter().all(|(p, ch)| p.starts_with("robot1/") && ch.starts_with("robot1/")));
        // with the default names it is the library's URDF
        let c = core();
        assert_eq!(c.robot_description(), urdf(c.model(), "", "pelvis"));
    }
}
