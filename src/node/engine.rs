//! A JointState in, every output message out, for any robot (a URDF, or the thesis robot
//! and its YAML descriptions as trees of the general engine): link poses, CoM and its
//! velocity, the pendulum when the robot has feet, TF as robot_state_publisher gives it,
//! and the markers. Everything is sized at startup and filled in place.

use super::feet::{FeetState, Stand, WrenchRefused};
use super::gravity::Gravity;
use super::input::{check_outputs, no_positions, read_joints, Reason, Rejected};
use super::markers::Drawing;
use super::settings::RobotSettings;
use crate::msgs::*;
use biped_model::centre_of_mass::com_velocity;
use biped_model::data::Force;
use biped_model::centroidal_momentum_rate::{centroidal_momentum_rate, centroidal_momentum_rate_floating};
use biped_model::inverse_dynamics::BaseState;
use biped_model::thesis::footprint::{ground_pendulum, Attitude, Footprint};
use biped_model::kinematics::{forward_kinematics, update_link_poses};
use biped_model::thesis::pendulum::{capture_point, difference_rates, spherical_rates, PendulumCoords, Stance};
use biped_model::robot::JointType;
use biped_model::{Data, LinkIndex, Robot};
use nalgebra::Vector3 as V3;

/// Which of the outputs that cost most to fill anyone listens to: the engine fills only
/// those (with only `com` heard, the relative poses of TF were a tenth of the node's
/// instructions per message). All true until the first refresh.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Heard {
    pub link_poses: bool,
    pub markers: bool,
    pub tf: bool,
    /// `centroidal_momentum`: a sweep of the whole tree.
    pub momentum: bool,
    /// `zmp`, `support_polygon`, `balance_margins` or the markers: the ZMP needs the
    /// momentum's sweep with the joint accelerations.
    pub balance: bool,
    /// `standing_torques` (with `publish_standing_torques`): a contact inverse dynamics.
    pub standing_torques: bool,
}

impl Default for Heard {
    fn default() -> Self {
        Heard { link_poses: true, markers: true, tf: true, momentum: true, balance: true, standing_torques: true }
    }
}

/// Every message one JointState produces; the `has_*` ones only when known.
#[derive(Clone, Debug, Default)]
pub struct Outputs {
    pub link_poses: PoseList,
    pub com: PointStamped,
    pub com_velocity: Vector3Stamped,
    pub has_com_velocity: bool,
    /// Only with feet.
    pub pivot: PointStamped,
    pub coordinates: Vector3Stamped,
    pub rates: Vector3Stamped,
    pub has_rates: bool,
    pub capture_point: PointStamped,
    pub has_capture_point: bool,
    /// With the joint velocities known, and heard.
    pub centroidal_momentum: CentroidalMomentum,
    pub has_centroidal_momentum: bool,
    /// Only with feet: which feet touch the ground.
    pub contacts: Contacts,
    pub has_contacts: bool,
    /// [left, right]: each foot's CoP on its sole plane, when measured and in contact.
    pub foot_cop: [PointStamped; 2],
    pub has_foot_cop: [bool; 2],
    /// The ZMP: with `foot_wrenches`, of the measured wrenches; else the model's (with
    /// feet, once two samples with velocities give the joint accelerations).
    pub zmp: PointStamped,
    pub has_zmp: bool,
    /// With `foot_wrenches`, per foot: Some(age, s; infinite when none came) when its
    /// latest wrench was too old for this JointState (the contacts are the kinematics').
    pub wrench_stale: [Option<f64>; 2],
    /// Per foot: the normal force when the ground pulls the foot (a reversed sign?).
    pub wrench_pulling: [Option<f64>; 2],
    /// With feet: the convex hull of the soles of the feet in contact, and the capture
    /// point's and the ZMP's signed distance to its boundary.
    pub support_polygon: PolygonStamped,
    pub balance_margins: BalanceMargins,
    pub has_support_polygon: bool,
    /// With `publish_standing_torques`: the static contact torques of the current pose.
    pub standing_torques: OutJointState,
    pub has_standing_torques: bool,
    /// The movable joints' transforms, then with an IMU the footprint frame's.
    pub tf: TfList,
    /// Filled only with `publish_markers`.
    pub markers: MarkerList,
    /// Set when a JointState without velocities could not be differentiated because its
    /// stamp is not after the previous one's (worth a warning: rates never appear).
    pub stamp_not_increasing: bool,
}

/// The latest accepted sample: what the services answer with, and what the next sample
/// without velocities is differenced against.
pub(super) struct Latest {
    stamp_ns: i64,
    /// `Core::qd` holds this sample's joint velocities (measured or differenced).
    pub(super) have_qd: bool,
    /// As published (the footprint frame with an IMU).
    com: V3<f64>,
    com_velocity: Option<V3<f64>>,
    /// The stance foot (0 left, 1 right); the pendulum's coordinates and rates.
    pub(super) side: usize,
    pub(super) coords: Option<PendulumCoords>,
    pub(super) rates: Option<PendulumCoords>,
    /// With `use_imu`: the base attitude the sample was taken with.
    pub(super) attitude: Option<(Attitude, bool)>,
}

/// How a sample's velocities are known.
enum Velocities {
    Measured,
    /// Backward differences with the latest sample, `dt` seconds before.
    Differenced(f64),
    /// The latest sample again (same stamp and positions): its velocities.
    Repeated,
    Unknown,
}

pub struct Core {
    pub(super) settings: RobotSettings,
    pub(super) data: Data,
    /// The latest accepted sample's joint positions and velocities (joint order).
    pub(super) q: Vec<f64>,
    pub(super) qd: Vec<f64>,
    /// The sample being processed: becomes `q`, `qd` only once it is accepted, so that a
    /// refused sample changes nothing.
    q_new: Vec<f64>,
    qd_new: Vec<f64>,
    /// Zero joint accelerations: the momentum's sweep computes its rate too.
    pub(super) zeros: Vec<f64>,
    /// The joint accelerations of the sample being processed: JointStates carry none, so
    /// the difference of two consecutive accepted samples' velocities (backward, as the
    /// velocities are of the positions). For the ZMP's momentum rate.
    qdd: Vec<f64>,
    pub(super) balance: super::support::Balance,
    pub(super) seen: Vec<bool>,
    /// (parent, child) link indices of every movable joint, in joint order.
    movable: Vec<(LinkIndex, LinkIndex)>,
    root_frame: FrameId,
    drawing: Drawing,
    pub(super) out: Outputs,
    pub(super) latest: Option<Latest>,
    /// With `use_imu`: the latest base orientation; the pendulum outputs are then in its
    /// footprint frame.
    gravity: Option<Gravity>,
    /// The feet's sensors and the contact state (`feet_in_contact`).
    feet_state: FeetState,
    /// `contacts.source` and `zmp_source`: "force", "kinematics", "model" (shared: no
    /// allocation per message).
    sources: [FrameId; 3],
    /// The outputs to fill; the others are left as they were (nobody would get them).
    pub heard: Heard,
}

impl Core {
    pub fn new(settings: RobotSettings) -> Result<Core, String> {
        let robot = &settings.robot;
        // Full joint vectors (mimic joints included): what JointStates name.
        let n = robot.njoints();
        let prefix = &settings.frame_prefix;
        let frame = |i: LinkIndex| FrameId::new(&format!("{prefix}{}", robot.links[i].name));
        let link = |name: &str| robot.link_index(name).expect("the engine names only its own links");
        let movable: Vec<(LinkIndex, LinkIndex)> =
            robot.joints.iter().map(|j| (link(&j.parent_link), link(&j.child_link))).collect();
        let root_frame = FrameId::new(&format!("{prefix}{}", robot.root_link()));
        let base = OutHeader { stamp: Time::ZERO, frame_id: root_frame.clone() };

        let gravity = settings.imu.as_ref().map(|(s, link)| Gravity::new(s.clone(), *link, prefix));
        let ground = OutHeader { stamp: Time::ZERO, frame_id: gravity.as_ref().map_or(root_frame.clone(), |g| g.frame_id.clone()) };
        let mut out = Outputs::default();
        out.link_poses.header = base.clone();
        out.link_poses.poses = SharedSeq::new(vec![Pose::default(); settings.published.len()]);
        out.contacts.header = ground.clone();
        out.contacts.source = FrameId::new("kinematics");
        out.contacts.zmp_source = FrameId::new(if settings.contacts.wrenches { "force" } else { "model" });
        for h in [&mut out.com.header, &mut out.pivot.header, &mut out.capture_point.header, &mut out.zmp.header] {
            *h = ground.clone();
        }
        for h in [&mut out.com_velocity.header, &mut out.coordinates.header, &mut out.rates.header, &mut out.centroidal_momentum.header] {
            *h = ground.clone();
        }
        for h in [&mut out.zmp.header, &mut out.support_polygon.header, &mut out.balance_margins.header] {
            *h = ground.clone();
        }
        out.standing_torques = super::support::standing_torques_message(robot);
        let mut tf: Vec<TransformStamped> = movable
            .iter()
            .map(|&(p, c)| TransformStamped {
                header: OutHeader { stamp: Time::ZERO, frame_id: frame(p) },
                child_frame_id: frame(c),
                transform: Transform::default(),
            })
            .collect();
        if let Some(g) = &gravity {
            tf.push(TransformStamped { header: base.clone(), child_frame_id: g.frame_id.clone(), transform: Default::default() });
        }
        for c in &mut out.foot_cop {
            c.header = ground.clone();
        }
        out.tf.transforms = SharedSeq::new(tf);
        let mut data = Data::without_mass_matrices(robot);
        let drawing = if settings.publish_markers {
            // The sizes of the drawing are those of the robot at rest.
            forward_kinematics(robot, &mut data, &vec![0.0; n]).map_err(|e| format!("robot at rest: {e}"))?;
            update_link_poses(robot, &mut data);
            Drawing::new(&settings.urdf, robot, &settings.published, &data)?
        } else {
            Drawing::default()
        };
        let sensed = settings.feet.is_some() && settings.contacts.wrenches;
        out.markers.markers = SharedSeq::new(drawing.markers(&base, settings.feet.is_some(), sensed));
        Ok(Core {
            data,
            q: vec![0.0; n],
            qd: vec![0.0; n],
            q_new: vec![0.0; n],
            qd_new: vec![0.0; n],
            zeros: vec![0.0; n],
            qdd: vec![0.0; n],
            balance: super::support::Balance::new(robot, settings.feet.as_ref()),
            seen: vec![false; n],
            movable,
            root_frame,
            drawing,
            out,
            latest: None,
            gravity,
            feet_state: FeetState::new(settings.contacts.clone()),
            sources: [FrameId::new("force"), FrameId::new("kinematics"), FrameId::new("model")],
            heard: Heard::default(),
            settings,
        })
    }

    pub fn settings(&self) -> &RobotSettings {
        &self.settings
    }

    pub fn robot(&self) -> &Robot {
        &self.settings.robot
    }

    pub fn root_frame(&self) -> &FrameId {
        &self.root_frame
    }

    pub fn has_feet(&self) -> bool {
        self.settings.feet.is_some()
    }

    /// The fixed joints, from their URDF origins, as robot_state_publisher's /tf_static.
    pub fn static_transforms(&self, stamp: Time) -> TfList {
        let prefix = &self.settings.frame_prefix;
        TfList {
            transforms: SharedSeq::new(
                self.settings
                    .robot
                    .fixed_joints
                    .iter()
                    .map(|j| TransformStamped {
                        header: OutHeader { stamp, frame_id: FrameId::new(&format!("{prefix}{}", j.parent_link)) },
                        child_frame_id: FrameId::new(&format!("{prefix}{}", j.child_link)),
                        transform: tf_transform(&j.origin),
                    })
                    .collect(),
            ),
        }
    }

    /// The URDF as published: TF frame names get the prefix, the description does not
    /// (RViz applies its own TF Prefix to it).
    pub fn robot_description(&self) -> String {
        self.settings.urdf.clone()
    }

    /// One JointState: every output, stamped with its stamp. A refused one changes no
    /// state: the next sample is differenced against the latest accepted one.
    pub fn process(&mut self, js: &JointState) -> Result<&Outputs, Rejected> {
        let robot = &self.settings.robot;
        if js.position.is_empty() {
            no_positions(&js.name)?;
        }
        read_joints(robot, &mut self.seen, &js.name, &js.position, "position", true, &mut self.q_new)?;
        let stamp_ns = js.header.stamp.to_nanos();
        let velocities = if !js.velocity.is_empty() {
            read_joints(robot, &mut self.seen, &js.name, &js.velocity, "velocity", true, &mut self.qd_new)?;
            Velocities::Measured
        } else {
            match &self.latest {
                Some(l) if stamp_ns > l.stamp_ns => Velocities::Differenced((stamp_ns - l.stamp_ns) as f64 * 1e-9),
                Some(l) if stamp_ns == l.stamp_ns && self.q_new == self.q => Velocities::Repeated,
                _ => Velocities::Unknown,
            }
        };
        let stamp_not_increasing = matches!(velocities, Velocities::Unknown) && self.latest.is_some();
        let have_qd = match velocities {
            Velocities::Measured => true,
            Velocities::Differenced(dt) => {
                for ((v, q), q0) in self.qd_new.iter_mut().zip(&self.q_new).zip(&self.q) {
                    *v = (q - q0) / dt;
                }
                true
            }
            Velocities::Repeated => {
                self.qd_new.copy_from_slice(&self.qd);
                self.latest.as_ref().is_some_and(|l| l.have_qd)
            }
            Velocities::Unknown => false,
        };
        let measured = matches!(velocities, Velocities::Measured);
        // q̈ for the ZMP: the velocities' backward difference with the latest sample.
        let feet = self.settings.feet.is_some();
        let rate_dt = match &self.latest {
            Some(l) if feet && self.heard.balance && have_qd && l.have_qd && stamp_ns > l.stamp_ns => {
                let dt = (stamp_ns - l.stamp_ns) as f64 * 1e-9;
                for ((a, v), v0) in self.qdd.iter_mut().zip(&self.qd_new).zip(&self.qd) {
                    *a = (v - v0) / dt;
                }
                Some(dt)
            }
            _ => None,
        };
        let data = &mut self.data;
        forward_kinematics(robot, data, &self.q_new).map_err(domain)?;
        update_link_poses(robot, data);
        let com_root = data.com;
        // Joint velocities go through the Jacobians when measured, and with an IMU when
        // differenced too: the footprint frame moves with the legs, so a difference of its
        // outputs would carry the frame's own motion, not the published definition.
        let through_jacobians = have_qd && (measured || self.gravity.is_some());
        let jacobian_com_velocity = if through_jacobians {
            Some(com_velocity(robot, data, &self.q_new, &self.qd_new).map_err(overflow)?)
        } else {
            None
        };

        // The pendulum: pivot on the stance foot, CoM relative to it. With an IMU, "lower"
        // and "vertical" are gravity's (the footprint frame); without, the root frame's.
        let mut pendulum = None;
        let mut ground = None;
        let mut attitude = None;
        let mut stand: Option<Stand> = None;
        if let Some(feet) = &self.settings.feet {
            let pivots = [0, 1].map(|s| data.link_pose[feet.links[s]].act(&feet.contacts[s]));
            if let Some(g) = &self.gravity {
                let att = g
                    .attitude(&data.link_pose[g.link].rotation)
                    .ok_or_else(|| Rejected { reason: Reason::NoImu, message: g.waiting() })?;
                attitude = Some(att);
            }
            // Against gravity with an IMU (the world's z in the root frame), else the root's z.
            let up = attitude.as_ref().map_or(V3::z(), |(a, _)| a.rotation.row(2).transpose());
            let fixed = match self.settings.stance {
                Stance::Left => Some(0),
                Stance::Right => Some(1),
                Stance::Auto => None,
            };
            let st = self.feet_state.stand(data, feet, &pivots, &up, stamp_ns, fixed);
            if let (Some(g), Some(att)) = (&self.gravity, &attitude) {
                // Measured single support puts the footprint under the foot that carries
                // the robot; otherwise it is between both soles (REP-120).
                let soles = match (st.from_force, st.in_contact) {
                    (true, [true, false]) => [pivots[0]; 2],
                    (true, [false, true]) => [pivots[1]; 2],
                    _ => pivots,
                };
                ground = Some(Footprint::new(&att.0, g.settings.heading, &soles));
            }
            let lower = usize::from(up.dot(&pivots[0]) >= up.dot(&pivots[1]));
            let side = st.stance(fixed, self.latest.as_ref().map(|l| l.side), lower);
            // The thesis's support point A is where the ground pushes: the measured CoP.
            let a = match st.cop[side] {
                Some(c) if st.from_force && self.settings.contacts.pivot_from_cop => c,
                _ => pivots[side],
            };
            stand = Some(st);
            let pivot_vel = || point_velocity(robot, data, robot.links[feet.links[side]].body, &a, &self.qd_new);
            pendulum = Some(match &ground {
                Some(f) => {
                    let gp = ground_pendulum(f, &com_root, &a, jacobian_com_velocity.map(|cv| (cv, pivot_vel())))
                        .map_err(domain)?;
                    Pendulum { side, pivot_root: a, pivot: gp.pivot, com: gp.com, coords: gp.coords, rates: gp.rates, com_velocity: gp.com_velocity }
                }
                None => {
                    let d = com_root - a;
                    let l = d.norm();
                    if !(l > 0.0) {
                        return Err(Rejected {
                            reason: Reason::Pendulum,
                            message: "the CoM coincides with the pivot: the pendulum is undefined".into(),
                        });
                    }
                    let coords =
                        PendulumCoords { x: a.x, y: a.y, alpha: (d.z / l).clamp(-1.0, 1.0).acos(), phi: d.y.atan2(d.x), l };
                    let rates = jacobian_com_velocity.map(|cv| {
                        let av = pivot_vel();
                        let mut r = spherical_rates(&d, &(cv - av));
                        r.x = av.x;
                        r.y = av.y;
                        r
                    });
                    Pendulum { side, pivot_root: a, pivot: a, com: com_root, coords, rates, com_velocity: jacobian_com_velocity }
                }
            });
        }
        // What is published: in the footprint frame with an IMU.
        let com_out = pendulum.as_ref().map_or(com_root, |p| p.com);
        let mut com_vel_out = pendulum.as_ref().map_or(jacobian_com_velocity, |p| p.com_velocity);
        let mut rates = pendulum.as_ref().and_then(|p| p.rates);
        let latest = self.latest.as_ref();
        let same_side = |l: &Latest| pendulum.as_ref().is_some_and(|p| p.side == l.side);
        match (&velocities, latest) {
            // Without an IMU the rates are differences of the published quantities: of
            // the CoM, and of the pendulum's coordinates (φ unwrapped) on one stance foot,
            // since across a change of foot the coordinates jump.
            (Velocities::Differenced(dt), Some(l)) if self.gravity.is_none() => {
                com_vel_out = Some((com_out - l.com) / *dt);
                rates = match (&pendulum, l.coords) {
                    (Some(p), Some(c)) if same_side(l) => Some(difference_rates(&c, &p.coords, *dt)),
                    _ => None,
                };
            }
            (Velocities::Differenced(_), Some(l)) => rates = rates.filter(|_| same_side(l)),
            (Velocities::Repeated, Some(l)) if self.gravity.is_none() => {
                com_vel_out = l.com_velocity;
                rates = l.rates;
            }
            (Velocities::Repeated, Some(l)) => rates = rates.filter(|_| l.rates.is_some()),
            _ => {}
        }
        let xi = pendulum
            .as_ref()
            .and_then(|p| com_vel_out.and_then(|v| capture_point(&p.com, &v, p.pivot.z, robot.gravity)));
        check_outputs(com_vel_out, rates, xi)?;
        let previous_com_velocity = latest.and_then(|l| l.com_velocity);
        let momentum = if have_qd && (self.heard.momentum || rate_dt.is_some()) {
            Some(self.momentum(pendulum.as_ref(), ground.as_ref(), attitude.as_ref(), rate_dt.is_some())?)
        } else {
            None
        };
        // ṗ and ḣ_G for the ZMP. With the IMU the published CoM velocity has the stance foot at
        // rest, not the root: ṗ is m times its difference (the footprint's own turning
        // during dt neglected); ḣ_G about the CoM does not depend on the base's linear
        // motion, and the base's angular acceleration is taken as zero.
        let rate = match (rate_dt, &momentum) {
            (Some(dt), Some((_, _, r))) if self.gravity.is_some() => match (com_vel_out, previous_com_velocity) {
                (Some(v), Some(v0)) => Some(Force { linear: (v - v0) * (self.settings.robot.total_mass / dt), angular: r.angular }),
                _ => None,
            },
            (Some(_), Some((_, _, r))) => Some(*r),
            _ => None,
        };
        let momentum = momentum.map(|(l, a, _)| (l, a));

        // Accepted: it becomes the latest sample.
        std::mem::swap(&mut self.q, &mut self.q_new);
        if have_qd {
            std::mem::swap(&mut self.qd, &mut self.qd_new);
        }
        self.latest = Some(Latest {
            stamp_ns,
            have_qd,
            com: com_out,
            com_velocity: com_vel_out,
            side: pendulum.as_ref().map_or(0, |p| p.side),
            coords: pendulum.as_ref().map(|p| p.coords),
            rates,
            attitude,
        });
        if let Some(st) = &stand {
            self.feet_state.commit(st);
        }

        let stamp = js.header.stamp;
        let data = &self.data;
        let out = &mut self.out;
        out.stamp_not_increasing = stamp_not_increasing;
        if self.heard.link_poses {
            out.link_poses.header.stamp = stamp;
            for (slot, &l) in out.link_poses.poses.fill().iter_mut().zip(&self.settings.published) {
                *slot = pose_of(&data.link_pose[l]);
            }
        }
        out.com.header.stamp = stamp;
        out.com.point = point(&com_out);
        out.has_com_velocity = com_vel_out.is_some();
        out.com_velocity.header.stamp = stamp;
        out.com_velocity.vector = vector(&com_vel_out.unwrap_or_default());
        out.has_centroidal_momentum = momentum.is_some();
        if let Some((linear, angular)) = momentum {
            let m = &mut out.centroidal_momentum;
            m.header.stamp = stamp;
            m.linear = vector(&linear);
            m.angular = vector(&angular);
        }
        if let Some(p) = &pendulum {
            let c = p.coords;
            out.pivot.header.stamp = stamp;
            out.pivot.point = point(&p.pivot);
            out.coordinates.header.stamp = stamp;
            out.coordinates.vector = Vector3 { x: c.alpha, y: c.phi, z: c.l };
            out.has_rates = rates.is_some();
            let r = rates.unwrap_or_default();
            out.rates.header.stamp = stamp;
            out.rates.vector = Vector3 { x: r.alpha, y: r.phi, z: r.l };
            out.has_capture_point = xi.is_some();
            out.capture_point.header.stamp = stamp;
            out.capture_point.point = point(&xi.unwrap_or_default());
        }
        out.has_contacts = stand.is_some();
        out.has_zmp = false;
        out.has_foot_cop = [false; 2];
        out.wrench_stale = [None; 2];
        out.wrench_pulling = [None; 2];
        if let Some(st) = &stand {
            // Published in the frame of `com`.
            let to_out = |p: &V3<f64>| ground.as_ref().map_or(*p, |f| f.point(p));
            let c = &mut out.contacts;
            c.header.stamp = stamp;
            [c.left_in_contact, c.right_in_contact] = st.in_contact;
            [c.left_normal_force, c.right_normal_force] = st.normal_force;
            c.source = if st.from_force { self.sources[0].clone() } else { self.sources[1].clone() };
            // Stale wrenches: the model's ZMP stands in for the measured one.
            c.zmp_source = if st.from_force { self.sources[0].clone() } else { self.sources[2].clone() };
            for side in 0..2 {
                if let Some(p) = &st.cop[side] {
                    out.foot_cop[side].header.stamp = stamp;
                    out.foot_cop[side].point = point(&to_out(p));
                    out.has_foot_cop[side] = true;
                }
            }
            if let Some(z) = &st.zmp {
                out.zmp.header.stamp = stamp;
                out.zmp.point = point(&to_out(z));
                out.has_zmp = true;
            }
            out.wrench_stale = st.stale;
            out.wrench_pulling = st.pulling;
        }
        if self.settings.publish_tf && self.heard.tf {
            let tf = out.tf.transforms.fill();
            for (t, &(p, c)) in tf.iter_mut().zip(&self.movable) {
                t.header.stamp = stamp;
                t.transform = tf_transform(&data.link_pose[p].relative(&data.link_pose[c]));
            }
            if let Some(f) = &ground {
                let t = &mut tf[self.movable.len()];
                t.header.stamp = stamp;
                t.transform = tf_transform(&f.pose);
            }
        }
        let zmp = match (&self.settings.feet, self.heard.balance) {
            (Some(f), true) => {
                let contacts_root = [0, 1].map(|s| self.data.link_pose[f.links[s]].act(&f.contacts[s]));
                let standing = super::support::Standing { stamp, ground: ground.as_ref(), contacts_root, com: com_out, capture_point: xi, rate };
                self.support(&standing)
            }
            _ => {
                self.out.has_zmp = false;
                self.out.has_support_polygon = false;
                None
            }
        };
        if self.settings.publish_markers && self.heard.markers {
            // Drawn with the links, in the root frame.
            let to_root = |x: V3<f64>| ground.as_ref().map_or(x, |f| f.pose.act(&x));
            let feet = pendulum.as_ref().map(|p| (p.pivot_root, xi.map(to_root)));
            let markers = self.out.markers.markers.fill();
            self.drawing.update(markers, stamp, &self.data, &com_root, feet);
            let polygon = if self.out.has_support_polygon { self.balance.polygon.vertices() } else { &[] };
            let z = self.balance.floor;
            let vertices = polygon.iter().map(|p| to_root(V3::new(p[0], p[1], z)));
            self.drawing.update_support(markers, zmp.map(to_root), vertices);
            if let (Some(st), true) = (&stand, self.settings.contacts.wrenches) {
                self.drawing.update_feet(markers, [0, 1].map(|s| st.cop[s].zip(st.wrench[s].map(|w| w.force))));
            }
        }
        if self.settings.publish_standing_torques && self.heard.standing_torques && self.settings.feet.is_some() {
            self.standing_torques(stamp);
        } else {
            self.out.has_standing_torques = false;
        }
        Ok(&self.out)
    }

    /// The centroidal momentum (linear, angular about the CoM) of the sample in `q_new`,
    /// `qd_new`, as published: without an IMU the root at rest, in the root frame (Orin &
    /// Goswami 2013, h_G = A_G q̇); with one the base turning at the IMU's rate and the
    /// stance pivot at rest, in the footprint frame. The angular part about G does not
    /// depend on the base's linear velocity (a uniform translation adds m v at G), so only
    /// ω enters the sweep; the linear part is m ċ with ċ the published CoM velocity over
    /// the ground.
    ///
    /// With `with_rate` the sweep takes `qdd` (else zero accelerations): the third value is
    /// then ḣ (linear ṗ, angular ḣ_G) in the published frame, the root's linear motion
    /// left out.
    fn momentum(
        &mut self,
        pendulum: Option<&Pendulum>,
        ground: Option<&Footprint>,
        attitude: Option<&(Attitude, bool)>,
        with_rate: bool,
    ) -> Result<(V3<f64>, V3<f64>, Force), Rejected> {
        let qdd = if with_rate { &self.qdd } else { &self.zeros };
        let robot = &self.settings.robot;
        let data = &mut self.data;
        let refused = |e: biped_model::Error| Rejected {
            reason: Reason::Overflow,
            message: format!("the centroidal momentum is not finite ({e}); nothing published for it"),
        };
        match (ground, attitude, pendulum.and_then(|p| p.com_velocity)) {
            (Some(f), Some((att, _)), Some(com_velocity)) => {
                let w = att.rotation.tr_mul(&att.angular_velocity);
                let base = BaseState { velocity: [0.0, 0.0, 0.0, w.x, w.y, w.z], ..BaseState::default() };
                centroidal_momentum_rate_floating(robot, data, &base, &self.q_new, &self.qd_new, qdd).map_err(refused)?;
                let angular = f.pose.rotation.tr_mul(&data.centroidal_momentum.angular);
                let r = &data.centroidal_momentum_rate;
                let rate = Force { linear: f.pose.rotation.tr_mul(&r.linear), angular: f.pose.rotation.tr_mul(&r.angular) };
                Ok((com_velocity * robot.total_mass, angular, rate))
            }
            _ => {
                centroidal_momentum_rate(robot, data, &self.q_new, &self.qd_new, qdd).map_err(refused)?;
                Ok((data.centroidal_momentum.linear, data.centroidal_momentum.angular, data.centroidal_momentum_rate))
            }
        }
    }

    /// One foot's force/torque sensor message (0 left, 1 right): the latest wrench for
    /// the next JointStates.
    pub fn foot_wrench(&mut self, side: usize, m: &InWrenchStamped) -> Result<(), WrenchRefused> {
        self.feet_state.update(side, m, &self.settings.robot, &self.settings.frame_prefix)
    }

    /// Which feet ([left, right]) the latest accepted JointState had in contact: measured
    /// with `foot_wrenches` (hysteresis on the normal force), else from the kinematics.
    pub(super) fn feet_in_contact(&self) -> [bool; 2] {
        self.feet_state.in_contact
    }

    /// Whether those contacts were measured (both feet's wrenches fresh): the `zmp` is
    /// then the measured one, else the model's.
    pub(super) fn feet_measured(&self) -> bool {
        self.feet_state.from_force
    }

    /// An Imu message: the base orientation for the next JointStates.
    pub fn imu(&mut self, m: &Imu) -> Result<(), super::gravity::ImuRefused> {
        match &mut self.gravity {
            Some(g) => g.update(m),
            None => Err(super::gravity::ImuRefused::off()),
        }
    }
}

/// The pendulum of one sample: `pivot`, `com` and the rest as published (the footprint
/// frame with an IMU), `pivot_root` in the root frame for the markers.
struct Pendulum {
    side: usize,
    pivot_root: V3<f64>,
    pivot: V3<f64>,
    com: V3<f64>,
    coords: PendulumCoords,
    rates: Option<PendulumCoords>,
    com_velocity: Option<V3<f64>>,
}

fn domain(e: biped_model::Error) -> Rejected {
    Rejected { reason: Reason::Pendulum, message: e.to_string() }
}

/// The CoM velocity's refusal (velocities of 1e308 times a lever arm).
fn overflow(_: biped_model::Error) -> Rejected {
    check_outputs(Some(V3::repeat(f64::INFINITY)), None, None).expect_err("an infinite CoM velocity is refused")
}

/// Velocity (root frame) of the point `p` fixed to `body`, from the joints above it.
fn point_velocity(robot: &Robot, data: &Data, body: usize, p: &V3<f64>, qd: &[f64]) -> V3<f64> {
    let mut v = V3::zeros();
    let mut b = body;
    while b != 0 {
        let j = b - 1;
        let joint = &robot.joints[j];
        let pose = &data.body_pose[b];
        let axis = pose.rotation * joint.axis;
        v += match joint.kind {
            JointType::Prismatic => axis * qd[j],
            _ => axis.cross(&(p - pose.translation)) * qd[j],
        };
        b = joint.parent;
    }
    v
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::node::input::Reason;
    use crate::node::settings::NodeParams;
    use biped_model::thesis::chain::{forward_kinematics as chain_fk, Kinematics};
    use biped_model::thesis::com::com_velocity as chain_com_velocity;
    use biped_model::thesis::pendulum::{generalized_forces, robot_pendulum, robot_pendulum_rates, Pivot};
    use biped_model::thesis::rnea::{inverse_dynamics, inverse_dynamics_floating, BaseState, DynamicsWorkspace};
    use biped_model::io::urdf_export::{urdf, SEGMENT_COLOURS};
    use biped_model::{JointVector, LegPoint, Link, Model, Side, Transform};
    use counting::allocations;
    use serde_json::Value;
    use std::collections::HashMap;

    fn core() -> Core {
        Core::new(RobotSettings::from_description(&NodeParams::default()).unwrap()).unwrap()
    }

    /// The general tree against the chain model's own formulas: equal to rounding.
    fn near<T: std::fmt::Debug>(a: T, b: T) {
        let (a, b) = (format!("{a:?}"), format!("{b:?}"));
        let nums = |s: &str| -> Vec<f64> {
            s.split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == 'e')).filter_map(|w| w.parse().ok()).collect()
        };
        let (x, y) = (nums(&a), nums(&b));
        assert!(x.len() == y.len() && x.iter().zip(&y).all(|(u, v)| (u - v).abs() <= 1e-12 * (1.0 + v.abs())), "{a} vs {b}");
    }

    /// A unit quaternion (x, y, z, w) of the direction given.
    fn unit(x: f64, y: f64, z: f64, w: f64) -> Quaternion {
        let n = (x * x + y * y + z * z + w * w).sqrt();
        Quaternion { x: x / n, y: y / n, z: z / n, w: w / n }
    }

    /// (parent, child) of every transform on /tf, in message order.
    fn tf_frames(out: &Outputs) -> Vec<(String, String)> {
        out.tf.transforms.as_slice().iter().map(|t| (t.header.frame_id.as_str().into(), t.child_frame_id.as_str().into())).collect()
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
        chain_fk(&model, &mut kin, &JointVector(Q));
        near(out.com.point, point(&kin.com));
        assert_eq!(out.com.header.stamp, Time::new(12, 345));
        assert_eq!(out.com.header.frame_id.as_str(), "pelvis");
        for (k, link) in Link::ALL.iter().enumerate() {
            near(out.link_poses.poses.as_slice()[k].position, point(&kin.link_origin(*link)));
        }
        assert_eq!(out.link_poses.poses.as_slice()[0].orientation, Quaternion::default());
        let pend = robot_pendulum(&kin, Stance::Auto, Pivot::FootCentre).unwrap();
        near(out.pivot.point, point(&pend.pivot));
        near(out.coordinates.vector, Vector3 { x: pend.coords.alpha, y: pend.coords.phi, z: pend.coords.l });
        assert!(out.has_rates && out.has_com_velocity);
        let qd = JointVector(QD);
        near(out.com_velocity.vector, vector(&chain_com_velocity(&model, &kin, &qd)));
        let r = robot_pendulum_rates(&model, &kin, &pend, &qd);
        near(out.rates.vector, Vector3 { x: r.alpha, y: r.phi, z: r.l });
        // TF: parent → child of each movable frame
        let frames = tf_frames(&out);
        assert_eq!(frames[0], ("pelvis".to_string(), "right_hip".to_string()));
        assert_eq!(frames[1], ("right_hip".to_string(), "right_thigh".to_string()));
        assert_eq!(frames[3], ("right_shank".to_string(), "right_foot".to_string()));
        assert_eq!(frames[4], ("pelvis".to_string(), "left_hip".to_string()));
        assert_eq!(out.tf.transforms.as_slice()[0].header.stamp, Time::new(12, 345));
        near(out.tf.transforms.as_slice()[0].transform.translation, Vector3 { x: 1.0, y: 0.0, z: 0.0 });
    }

    #[test]
    fn static_transforms_and_prefix() {
        let p = NodeParams { frame_prefix: "robot1/".into(), base_frame: "base_link".into(), ..NodeParams::default() };
        let mut c = Core::new(RobotSettings::from_description(&p).unwrap()).unwrap();
        let s = c.static_transforms(Time::new(1, 2));
        let names: Vec<(&str, &str)> =
            s.transforms.as_slice().iter().map(|t| (t.header.frame_id.as_str(), t.child_frame_id.as_str())).collect();
        assert_eq!(
            names,
            [
                ("robot1/right_foot", "robot1/right_toe"),
                ("robot1/right_foot", "robot1/right_sole"),
                ("robot1/left_foot", "robot1/left_toe"),
                ("robot1/left_foot", "robot1/left_sole")
            ]
        );
        assert_eq!(s.transforms.as_slice()[0].transform.translation, Vector3 { x: 0.0, y: 0.5, z: 0.0 });
        assert_eq!(s.transforms.as_slice()[1].transform.translation, Vector3 { x: 0.0, y: 0.25, z: 0.0 });
        let out = c.process(&joint_state(&Q, None, 1, 0)).unwrap().clone();
        assert_eq!(tf_frames(&out)[0], ("robot1/base_link".to_string(), "robot1/right_hip".to_string()));
        assert_eq!(c.root_frame().as_str(), "robot1/base_link");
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

        assert!(c.latest.is_none());
        assert!(c.process(&joint_state(&Q, None, 1, 0)).is_ok());
        assert!(c.latest.is_some());
    }

    #[test]
    fn imu_outputs_from_differences_match_measured_velocities() {
        // Two samples dt apart without velocities give, to O(dt), what one sample with the
        // velocities gives: the same definitions, not a difference of the frame's motion.
        let params = NodeParams { use_imu: true, ..Default::default() };
        let imu = Imu { orientation: unit(0.1, -0.15, 0.4, 1.0), ..Default::default() };
        let mut measured = Core::new(RobotSettings::from_description(&params).unwrap()).unwrap();
        measured.imu(&imu).unwrap();
        let want = measured.process(&joint_state(&Q, Some(&QD), 1, 0)).unwrap().clone();
        assert_eq!(want.com_velocity.header.frame_id.as_str(), "base_footprint");
        let mut differenced = Core::new(RobotSettings::from_description(&params).unwrap()).unwrap();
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
        // Finite input: 1e308 rad/s gives an infinite CoM velocity.
        let mut c = core();
        let e = c.process(&joint_state(&Q, Some(&[1e308; 8]), 1, 0)).unwrap_err();
        assert_eq!(e.reason, Reason::Overflow, "{}", e.message);
        assert!(e.message.contains("not finite"), "{}", e.message);
        assert!(c.latest.is_none());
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
            model.total_mass(),
            model.gravity(),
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
        some.heard = Heard { link_poses: false, markers: false, tf: true, momentum: true, ..Heard::default() };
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
        some.heard = Heard { link_poses: true, markers: true, tf: false, momentum: true, ..Heard::default() };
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
        chain_fk(&model, &mut kin, &JointVector(Q));
        // without velocities the first sample has no CoM velocity, so no capture point
        let out = c.process(&joint_state(&Q, None, 4, 0)).unwrap().clone();
        assert!(!out.has_capture_point);
        assert_eq!(out.markers.markers.as_slice()[10].action, marker::DELETE);

        let out = c.process(&joint_state(&Q, Some(&QD), 5, 6)).unwrap().clone();
        let m = out.markers.markers.as_slice();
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
                ("capture_point", 0),
                ("zmp", 0),
                ("support_polygon", 0)
            ]
        );
        for mk in m {
            assert_eq!(mk.header.stamp, Time::new(5, 6));
            assert_eq!(mk.header.frame_id.as_str(), "pelvis");
            // the ZMP needs two samples with velocities
            assert_eq!(mk.action, if mk.ns.as_str() == "zmp" { marker::DELETE } else { marker::ADD });
        }
        let p = |v: &V3<f64>| point(v);
        let at = |side, point| p(&kin.point(side, point));
        near(m[0].points.as_slice(), &[at(Side::Right, LegPoint::Hip), at(Side::Left, LegPoint::Hip)][..]);
        near(m[3].points.as_slice(), &[at(Side::Right, LegPoint::Ankle), at(Side::Right, LegPoint::Toe)][..]);
        near(m[5].points.as_slice(), &[at(Side::Left, LegPoint::Knee), at(Side::Left, LegPoint::Ankle)][..]);
        for (k, segment) in [(0, 0), (1, 1), (2, 2), (3, 3), (4, 1), (5, 2), (6, 3)] {
            assert_eq!(m[k].kind, marker::LINE_STRIP);
            assert_eq!(m[k].color, ColorRgba::from_rgba(SEGMENT_COLOURS[segment].1));
        }
        assert_eq!(m[7].kind, marker::SPHERE);
        assert_eq!(m[7].color, ColorRgba { r: 1.0, g: 0.0, b: 0.0, a: 1.0 });
        assert_eq!(m[7].pose.position, out.com.point);
        assert_eq!(m[8].pose.position, out.pivot.point);
        assert_eq!(m[9].points.as_slice(), [out.pivot.point, out.com.point]);
        // ξ = c + ċ/ω, ω = √(g/h), on the pivot's plane
        assert!(out.has_capture_point);
        let v = chain_com_velocity(&model, &kin, &JointVector(QD));
        let h = kin.com.z - out.pivot.point.z;
        let w = (model.gravity() / h).sqrt();
        let xi = out.capture_point.point;
        assert!((xi.x - (kin.com.x + v.x / w)).abs() < 1e-12 && (xi.y - (kin.com.y + v.y / w)).abs() < 1e-12);
        assert_eq!(xi.z, out.pivot.point.z);
        assert_eq!(m[10].pose.position, xi);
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
        let c = Core::new(RobotSettings::from_description(&p).unwrap()).unwrap();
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
        let mut c = c;
        let out = c.process(&joint_state(&Q, None, 1, 0)).unwrap().clone();
        assert!(tf_frames(&out).iter().all(|(p, ch)| p.starts_with("robot1/") && ch.starts_with("robot1/")));
        // with the default names it is the library's URDF
        let c = core();
        assert_eq!(c.robot_description(), urdf(&Model::thesis(), "", "pelvis"));
    }

    pub(crate) const GOLD: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/gold/urdf/");

    pub(crate) fn gold() -> Value {
        serde_json::from_str(&std::fs::read_to_string(format!("{GOLD}gold.json")).unwrap()).unwrap()
    }

    pub(crate) fn core_for(file: &str, p: NodeParams) -> Core {
        let urdf = std::fs::read_to_string(format!("{GOLD}{file}")).unwrap();
        Core::new(RobotSettings::from_urdf(&p, urdf, file.into()).unwrap()).unwrap()
    }

    /// The centroidal momentum per JointState against Pinocchio's (gold2.json): the root at
    /// rest without an IMU, on every gold2 robot (mimic joints included); with an IMU on
    /// the root, the angular part is the world's about the CoM for the IMU's rate, turned
    /// into the footprint frame (its heading the base's yaw), and the linear part the mass
    /// times the published CoM velocity.
    #[test]
    fn centroidal_momentum_matches_pinocchio() {
        let g2: Value = serde_json::from_str(&std::fs::read_to_string(format!("{GOLD}gold2.json")).unwrap()).unwrap();
        for (robot, gold) in g2.as_object().unwrap() {
            let file = gold["file"].as_str().unwrap();
            let mut c = core_for(file, NodeParams::default());
            for (k, case) in gold["cases"].as_array().unwrap().iter().enumerate() {
                let out = c.process(&urdf_joint_state(&case["q"], Some(&case["qd"]), 1 + k as i32)).unwrap();
                assert!(out.has_centroidal_momentum, "{robot}");
                let m = &out.centroidal_momentum;
                assert_eq!(m.header.frame_id.as_str(), gold["root"].as_str().unwrap(), "{robot}");
                assert_eq!(m.header.stamp, Time::new(1 + k as i32, 0));
                let want = &case["momentum_fixed"];
                for (got, want) in [(m.linear, &want["linear"]), (m.angular, &want["angular"])] {
                    let w = floats(want);
                    for (a, b) in [got.x, got.y, got.z].iter().zip(&w) {
                        assert!((a - b).abs() <= 1e-9 * (1.0 + b.abs()), "{robot} case {k}: {got:?} vs {w:?}");
                    }
                }
            }
            // without velocities a single sample has none
            let mut c = core_for(file, NodeParams::default());
            assert!(!c.process(&urdf_joint_state(&gold["cases"][0]["q"], None, 1)).unwrap().has_centroidal_momentum);
        }
        let gold = &g2["bolt"];
        let p = NodeParams { left_foot_frame: "FL_FOOT".into(), right_foot_frame: "FR_FOOT".into(), use_imu: true, ..Default::default() };
        let mut c = core_for("bolt.urdf", p);
        for (k, case) in gold["cases"].as_array().unwrap().iter().enumerate() {
            let (b, v) = (floats(&case["base_pose"]), floats(&case["base_velocity"]));
            let imu = Imu {
                orientation: Quaternion { x: b[3], y: b[4], z: b[5], w: b[6] },
                angular_velocity: Vector3 { x: v[3], y: v[4], z: v[5] },
                ..Default::default()
            };
            c.imu(&imu).unwrap();
            let out = c.process(&urdf_joint_state(&case["q"], Some(&case["qd"]), 1 + k as i32)).unwrap();
            let m = &out.centroidal_momentum;
            assert_eq!(m.header.frame_id.as_str(), "base_footprint");
            let r = rot([b[3], b[4], b[5], b[6]]);
            let yaw = r[(1, 0)].atan2(r[(0, 0)]);
            let world = V3::from_vec(floats(&case["momentum_floating"]["angular"]));
            let want = nalgebra::Rotation3::from_axis_angle(&V3::z_axis(), yaw).inverse() * world;
            for (a, b) in [m.angular.x, m.angular.y, m.angular.z].iter().zip(want.iter()) {
                assert!((a - b).abs() <= 1e-9 * (1.0 + b.abs()), "bolt IMU case {k}: {:?} vs {want:?}", m.angular);
            }
            let mass = gold["mass"].as_f64().unwrap();
            let cv = &out.com_velocity.vector;
            for (a, b) in [(m.linear.x, cv.x), (m.linear.y, cv.y), (m.linear.z, cv.z)] {
                assert!((a - mass * b).abs() <= 1e-12 * (1.0 + a.abs()), "bolt IMU case {k}: linear");
            }
        }
    }

    /// JointTorques with contacts against Pinocchio's contact inverse dynamics (gold2.json
    /// `contact_one`: exact, `contact_two`: least norm) on every gold2 robot, mimic
    /// joints and fixed frames included.
    #[test]
    fn contact_torques_match_pinocchio() {
        let g2: Value = serde_json::from_str(&std::fs::read_to_string(format!("{GOLD}gold2.json")).unwrap()).unwrap();
        for (robot, gold) in g2.as_object().unwrap() {
            let mut c = core_for(gold["file"].as_str().unwrap(), NodeParams::default());
            let names: Vec<String> = names_of(&gold["joints"]);
            let scale = 1e-9 * (1.0 + gold["mass"].as_f64().unwrap() * 9.80665);
            for (k, case) in gold["cases"].as_array().unwrap().iter().enumerate() {
                let (b, v, a) = (floats(&case["base_pose"]), floats(&case["base_velocity"]), floats(&case["base_acceleration"]));
                let values = |key: &str| names.iter().map(|n| case[key][n].as_f64().unwrap()).collect::<Vec<f64>>();
                for which in ["contact_one", "contact_two"] {
                    let want = &case[which];
                    let frames = names_of(&want["frames"]);
                    let req = JointTorquesRequest {
                        name: names.clone(),
                        position: values("q"),
                        velocity: values("qd"),
                        acceleration: values("qdd"),
                        floating_base: true,
                        base_pose: Pose { position: Point { x: b[0], y: b[1], z: b[2] }, orientation: Quaternion { x: b[3], y: b[4], z: b[5], w: b[6] } },
                        base_velocity: Twist { linear: Vector3 { x: v[0], y: v[1], z: v[2] }, angular: Vector3 { x: v[3], y: v[4], z: v[5] } },
                        base_acceleration: Accel { linear: Vector3 { x: a[0], y: a[1], z: a[2] }, angular: Vector3 { x: a[3], y: a[4], z: a[5] } },
                        contacts: frames.clone(),
                        ..Default::default()
                    };
                    let r = c.joint_torques(&req);
                    assert!(r.success, "{robot} {k} {which}: {}", r.message);
                    for (n, e) in names.iter().zip(&r.effort) {
                        let w = want["tau"][n].as_f64().unwrap();
                        assert!((e - w).abs() <= scale, "{robot} case {k} {which} {n}: {e} vs {w}");
                    }
                    assert_eq!(r.contact_wrenches.len(), frames.len());
                    for (f, got) in frames.iter().zip(&r.contact_wrenches) {
                        let (force, torque) = (floats(&want["contacts"][f]["force"]), floats(&want["contacts"][f]["torque"]));
                        let g = [got.force.x, got.force.y, got.force.z, got.torque.x, got.torque.y, got.torque.z];
                        for (x, y) in g.iter().zip(force.iter().chain(&torque)) {
                            assert!((x - y).abs() <= scale, "{robot} case {k} {which} {f}: {g:?} vs {force:?} {torque:?}");
                        }
                    }
                }
            }
        }
    }

    /// Contact names as TF has them (with the frame prefix) or as the URDF does; a name
    /// of no frame is refused by name, the prefix not stripped from a real frame.
    #[test]
    fn contact_names_with_or_without_the_frame_prefix() {
        let mut c = core_for("bolt.urdf", NodeParams { frame_prefix: "r1/".into(), ..Default::default() });
        let names: Vec<String> = c.robot().joint_names().map(str::to_string).collect();
        let req = |contacts: &[&str]| JointTorquesRequest {
            name: names.clone(),
            position: vec![0.1; names.len()],
            floating_base: true,
            contacts: contacts.iter().map(|s| s.to_string()).collect(),
            ..Default::default()
        };
        let (a, b) = (c.joint_torques(&req(&["r1/FL_FOOT"])), c.joint_torques(&req(&["FL_FOOT"])));
        assert!(a.success && b.success, "{} / {}", a.message, b.message);
        assert_eq!((a.effort, a.contact_wrenches), (b.effort, b.contact_wrenches));
        let e = c.joint_torques(&req(&["r2/FL_FOOT"]));
        assert!(!e.success && e.message.contains("'r2/FL_FOOT' is no link or frame of robot 'bolt'"), "{}", e.message);
        // two point feet cannot hold a moment about the line through them: said by name
        let e = c.joint_torques(&req(&["FL_FOOT:point", "FR_FOOT:point"]));
        assert!(!e.success && e.message.contains("FL_FOOT, FR_FOOT cannot carry"), "{}", e.message);
    }

    /// use_current_state with contacts and the IMU: the IMU's orientation, and the base at
    /// rest when the joints are (the feet then are): the explicit request's torques.
    #[test]
    fn contact_torques_from_the_current_state_take_the_imu_orientation() {
        let g = gold();
        let case = &g["bolt"]["cases"][1];
        let p = NodeParams { left_foot_frame: "FL_FOOT".into(), right_foot_frame: "FR_FOOT".into(), use_imu: true, ..Default::default() };
        let mut c = core_for("bolt.urdf", p);
        let o = unit(0.2, -0.1, 0.4, 1.0);
        c.imu(&Imu { orientation: o, ..Default::default() }).unwrap();
        let mut still = case["q"].clone();
        for v in still.as_object_mut().unwrap().values_mut() {
            *v = 0.0.into();
        }
        c.process(&urdf_joint_state(&case["q"], Some(&still), 5)).unwrap();
        let contacts = vec!["FL_FOOT".to_string(), "FR_FOOT".to_string()];
        let base_acceleration = Accel { linear: Vector3 { x: 0.3, y: 0.0, z: 0.0 }, ..Default::default() };
        let current = c.joint_torques(&JointTorquesRequest {
            use_current_state: true,
            floating_base: true,
            contacts: contacts.clone(),
            base_velocity: Twist { linear: Vector3 { x: 5.0, y: 0.0, z: 0.0 }, ..Default::default() },
            base_acceleration,
            ..Default::default()
        });
        assert!(current.success && current.message.contains("orientation from the IMU") && current.message.contains("at rest"), "{}", current.message);
        let names: Vec<String> = c.robot().joint_names().map(str::to_string).collect();
        let explicit = c.joint_torques(&JointTorquesRequest {
            name: names.clone(),
            position: names.iter().map(|n| case["q"][n].as_f64().unwrap()).collect(),
            floating_base: true,
            base_pose: Pose { orientation: o, ..Default::default() },
            base_acceleration,
            contacts,
            ..Default::default()
        });
        assert!(explicit.success, "{}", explicit.message);
        for (a, b) in current.effort.iter().zip(&explicit.effort) {
            assert!((a - b).abs() <= 1e-12, "{:?} vs {:?}", current.effort, explicit.effort);
        }
    }

    fn names_of(v: &Value) -> Vec<String> {
        v.as_array().unwrap().iter().map(|x| x.as_str().unwrap().to_string()).collect()
    }

    pub(crate) fn floats(v: &Value) -> Vec<f64> {
        v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
    }

    pub(crate) fn urdf_joint_state(values: &Value, velocities: Option<&Value>, sec: i32) -> JointState {
        let m = values.as_object().unwrap();
        let mut js = JointState::default();
        js.header.stamp = Time::new(sec, 0);
        // reversed, with an unknown joint: mapped by name
        js.name.push("gripper".into());
        js.position.push(f64::NAN);
        if velocities.is_some() {
            js.velocity.push(0.0);
        }
        for (k, v) in m.iter().rev() {
            js.name.push(k.clone());
            js.position.push(v.as_f64().unwrap());
            if let Some(qd) = velocities {
                js.velocity.push(qd[k].as_f64().unwrap());
            }
        }
        js
    }

    fn close(a: f64, b: f64, what: &str) {
        assert!((a - b).abs() <= 1e-9, "{what}: {a} vs {b}");
    }

    /// The quaternion's rotation matrix, for sign-free comparisons.
    fn rot(q: [f64; 4]) -> nalgebra::Matrix3<f64> {
        nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[3], q[0], q[1], q[2]))
            .to_rotation_matrix()
            .into_inner()
    }

    #[test]
    fn urdf_robots_match_pinocchio() {
        let g = gold();
        let g2: Value = serde_json::from_str(&std::fs::read_to_string(format!("{GOLD}gold2.json")).unwrap()).unwrap();
        // gold2: mimic joints (Panda's finger; a chain and a later primary in the random
        // tree), named by no JointState: they follow; torques of the independent joints.
        for (g, robot) in [(&g, "bolt"), (&g, "simple_humanoid_classical"), (&g, "random_tree_2"), (&g2, "panda"), (&g2, "random_mimic_tree")] {
            let r = &g[robot];
            let mut c = core_for(r["file"].as_str().unwrap(), NodeParams::default());
            let names: Vec<String> = c.settings.link_names();
            assert_eq!(names.len(), r["cases"][0]["links"].as_object().unwrap().len());
            let statics = c.static_transforms(Time::new(1, 0));
            for (i, case) in r["cases"].as_array().unwrap().iter().enumerate() {
                let out = c.process(&urdf_joint_state(&case["q"], Some(&case["qd"]), i as i32 + 1)).unwrap().clone();
                assert_eq!(out.link_poses.header.frame_id.as_str(), r["root"].as_str().unwrap());
                // TF edges composed from the root reproduce every link's pose
                let mut edges: HashMap<String, (String, Transform)> = HashMap::new();
                for t in out.tf.transforms.as_slice().iter().chain(statics.transforms.as_slice()) {
                    let tr = &t.transform;
                    let q = [tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w];
                    let pose = Transform::new(rot(q), V3::new(tr.translation.x, tr.translation.y, tr.translation.z));
                    edges.insert(t.child_frame_id.as_str().into(), (t.header.frame_id.as_str().into(), pose));
                }
                for (k, name) in names.iter().enumerate() {
                    let want = &case["links"][name];
                    let (p, q) = (floats(&want["position"]), floats(&want["orientation"]));
                    let got = &out.link_poses.poses.as_slice()[k];
                    let gq = &got.orientation;
                    let (gp, gr) = ([got.position.x, got.position.y, got.position.z], rot([gq.x, gq.y, gq.z, gq.w]));
                    let mut chain = Transform::IDENTITY;
                    let mut at = name.clone();
                    while let Some((parent, t)) = edges.get(&at) {
                        chain = t.compose(&chain);
                        at = parent.clone();
                    }
                    assert_eq!(at, r["root"].as_str().unwrap(), "{robot}: TF chain of {name}");
                    for a in 0..3 {
                        close(gp[a], p[a], &format!("{robot} {name} position"));
                        close(chain.translation[a], p[a], &format!("{robot} {name} TF chain"));
                    }
                    assert!((gr - rot([q[0], q[1], q[2], q[3]])).amax() <= 1e-9, "{robot} {name} rotation");
                    assert!((chain.rotation - rot([q[0], q[1], q[2], q[3]])).amax() <= 1e-9, "{robot} {name} TF rotation");
                }
                let com = floats(&case["com"]);
                close(out.com.point.x, com[0], "com x");
                close(out.com.point.y, com[1], "com y");
                close(out.com.point.z, com[2], "com z");
                assert!(out.has_com_velocity);

                // torques by name, fixed and floating
                let by_name = |key: &str| -> (Vec<String>, Vec<f64>) {
                    let m = case[key].as_object().unwrap();
                    (m.keys().cloned().collect(), m.values().map(|v| v.as_f64().unwrap()).collect())
                };
                let (jn, q) = by_name("q");
                let value = |key: &str| jn.iter().map(|n| case[key][n].as_f64().unwrap()).collect::<Vec<f64>>();
                let req = JointTorquesRequest {
                    name: jn.clone(),
                    position: q,
                    velocity: value("qd"),
                    acceleration: value("qdd"),
                    ..Default::default()
                };
                let resp = c.joint_torques(&req);
                assert!(resp.success, "{}", resp.message);
                for (n, t) in resp.name.iter().zip(&resp.effort) {
                    close(*t, case["tau_fixed"][n].as_f64().unwrap(), &format!("{robot} tau_fixed {n}"));
                }
                let (bp, bv, ba) = (floats(&case["base_pose"]), floats(&case["base_velocity"]), floats(&case["base_acceleration"]));
                let v3 = |v: &[f64]| Vector3 { x: v[0], y: v[1], z: v[2] };
                let floating = JointTorquesRequest {
                    floating_base: true,
                    base_pose: Pose {
                        position: Point { x: bp[0], y: bp[1], z: bp[2] },
                        orientation: Quaternion::from_xyzw([bp[3], bp[4], bp[5], bp[6]]),
                    },
                    base_velocity: Twist { linear: v3(&bv[..3]), angular: v3(&bv[3..]) },
                    base_acceleration: Accel { linear: v3(&ba[..3]), angular: v3(&ba[3..]) },
                    ..req
                };
                let resp = c.joint_torques(&floating);
                assert!(resp.success, "{}", resp.message);
                for (n, t) in resp.name.iter().zip(&resp.effort) {
                    close(*t, case["tau_floating"][n].as_f64().unwrap(), &format!("{robot} tau_floating {n}"));
                }
                let w = floats(&case["base_wrench"]);
                let rw = &resp.base_wrench;
                for (a, b) in [rw.force.x, rw.force.y, rw.force.z, rw.torque.x, rw.torque.y, rw.torque.z].iter().zip(&w) {
                    close(*a, *b, "base wrench");
                }
            }
        }
    }

    #[test]
    fn feet_pendulum_and_bad_input() {
        let g = gold();
        let case = &g["bolt"]["cases"][0];
        let p = NodeParams { left_foot_frame: "FL_FOOT".into(), right_foot_frame: "FR_FOOT".into(), ..Default::default() };
        let mut c = core_for("bolt.urdf", p.clone());
        let out = c.process(&urdf_joint_state(&case["q"], Some(&case["qd"]), 1)).unwrap().clone();
        // pivot = the lower foot's origin; α, φ, l of CoM − pivot
        let foot = |n: &str| floats(&case["links"][n]["position"]);
        let (l, r) = (foot("FL_FOOT"), foot("FR_FOOT"));
        let a = if l[2] < r[2] { l.clone() } else { r.clone() };
        close(out.pivot.point.z, a[2], "pivot z");
        let d = V3::new(out.com.point.x - a[0], out.com.point.y - a[1], out.com.point.z - a[2]);
        close(out.coordinates.vector.z, d.norm(), "l");
        close(out.coordinates.vector.x, (d.z / d.norm()).acos(), "alpha");
        close(out.coordinates.vector.y, d.y.atan2(d.x), "phi");
        assert!(out.has_rates && out.has_capture_point);
        // the rates agree with finite differences of the coordinates along q + t q̇
        let dt = 1e-6;
        let mut moved = case["q"].clone();
        for (k, v) in moved.as_object_mut().unwrap().iter_mut() {
            *v = (v.as_f64().unwrap() + dt * case["qd"][k].as_f64().unwrap()).into();
        }
        let mut c2 = core_for("bolt.urdf", NodeParams { stance_side: if l[2] < r[2] { "left" } else { "right" }.into(), ..p });
        let later = c2.process(&urdf_joint_state(&moved, Some(&case["qd"]), 2)).unwrap().clone();
        // J_com q̇ against the CoM's own finite difference
        for (v, a, b) in [
            (out.com_velocity.vector.x, out.com.point.x, later.com.point.x),
            (out.com_velocity.vector.y, out.com.point.y, later.com.point.y),
            (out.com_velocity.vector.z, out.com.point.z, later.com.point.z),
        ] {
            assert!((v - (b - a) / dt).abs() < 1e-5, "com velocity {v} vs {}", (b - a) / dt);
        }
        for (rate, a, b) in [
            (out.rates.vector.y, out.coordinates.vector.y, later.coordinates.vector.y),
            (out.rates.vector.x, out.coordinates.vector.x, later.coordinates.vector.x),
            (out.rates.vector.z, out.coordinates.vector.z, later.coordinates.vector.z),
        ] {
            assert!((rate - (b - a) / dt).abs() < 1e-5, "{rate} vs {}", (b - a) / dt);
        }

        // markers: a line per link (its visuals are meshes) from the parent link's origin
        // to its own, the CoM, the pivot, the leg and the capture point
        let m = out.markers.markers.as_slice();
        let r = c.robot();
        let n = r.links.len() - 1;
        assert_eq!(m.len(), n + crate::node::markers::EXTRA_MARKERS);
        assert!(m[..n].iter().all(|mk| mk.ns.as_str() == "joints" && mk.kind == marker::LINE_STRIP));
        // the URDF's material
        assert!(m[..n].iter().all(|mk| mk.color == ColorRgba::from_rgba([0.8, 0.8, 0.8, 1.0])), "{:?}", m[0].color);
        assert_eq!(m[n].pose.position, out.com.point);
        assert_eq!(m[n + 1].pose.position, out.pivot.point);
        assert_eq!(m[n + 2].points.as_slice(), [out.pivot.point, out.com.point]);
        assert_eq!((m[n + 3].action, m[n + 3].pose.position), (marker::ADD, out.capture_point.point));
        let knee = r.joints.iter().position(|j| j.child_link == "FL_LOWER_LEG").unwrap();
        let knee_link = r.link_index("FL_LOWER_LEG").unwrap();
        let at = |n: &str| {
            let p = floats(&case["links"][n]["position"]);
            (p[0], p[1], p[2])
        };
        let line = m[knee_link.index() - 1].points.as_slice();
        let (a, b) = (at(&r.joints[knee].parent_link), at("FL_LOWER_LEG"));
        for (got, want) in [(line[0], a), (line[1], b)] {
            close(got.x, want.0, "marker");
            close(got.y, want.1, "marker");
            close(got.z, want.2, "marker");
        }
        assert!(m.iter().all(|mk| mk.header.frame_id.as_str() == "base_link" && mk.header.stamp == Time::new(1, 0)));

        // feet must be links of the URDF, both or neither
        let urdf = std::fs::read_to_string(format!("{GOLD}bolt.urdf")).unwrap();
        let bad = |p: NodeParams| RobotSettings::from_urdf(&p, urdf.clone(), "bolt".into()).unwrap_err();
        let e = bad(NodeParams { left_foot_frame: "left_foot".into(), right_foot_frame: "FR_FOOT".into(), ..Default::default() });
        assert!(e.contains("left_foot_frame") && e.contains("no link 'left_foot'") && e.contains("FL_FOOT"), "{e}");
        let e = bad(NodeParams { left_foot_frame: "FL_FOOT".into(), ..Default::default() });
        assert!(e.contains("both feet"), "{e}");
        let e = RobotSettings::from_urdf(&NodeParams::default(), "<robot name='x'><link name='a'/>".into(), "text".into())
            .unwrap_err();
        assert!(e.starts_with("robot from text: ") && !e.contains('\n'), "{e}");
        // no feet: no pendulum, said why
        let c = core_for("bolt.urdf", NodeParams::default());
        assert!(!c.has_feet() && c.settings.pendulum.as_ref().unwrap_err().contains("left_foot_frame"));

        // JointStates of another robot, short and non-finite ones
        let mut c = core_for("bolt.urdf", NodeParams::default());
        let other = JointState { name: vec!["elbow".into()], position: vec![0.0], ..Default::default() };
        assert_eq!(c.process(&other).unwrap_err().reason, Reason::NoKnownJoint);
        let mut js = urdf_joint_state(&case["q"], None, 3);
        js.position.pop();
        assert_eq!(c.process(&js).unwrap_err().reason, Reason::Lengths);
        let mut js = urdf_joint_state(&case["q"], None, 3);
        js.position[1] = f64::INFINITY;
        assert_eq!(c.process(&js).unwrap_err().reason, Reason::NonFinite);
        let mut js = urdf_joint_state(&case["q"], None, 3);
        js.name.pop();
        js.position.pop();
        let e = c.process(&js).unwrap_err();
        assert!(e.reason == Reason::MissingJoint && e.message.contains("position: joint '") && e.message.contains("' is missing"), "{}", e.message);
        // and good input still works after bad
        assert!(c.process(&urdf_joint_state(&case["q"], None, 4)).is_ok());
    }

    #[test]
    fn overflowing_velocities_are_refused_and_the_imu_path_is_served_in_place() {
        let g = gold();
        let case = &g["bolt"]["cases"][0];
        let p = NodeParams { left_foot_frame: "FL_FOOT".into(), right_foot_frame: "FR_FOOT".into(), ..Default::default() };
        let mut c = core_for("bolt.urdf", p.clone());
        let mut huge = case["qd"].clone();
        for v in huge.as_object_mut().unwrap().values_mut() {
            *v = f64::MAX.into();
        }
        let e = c.process(&urdf_joint_state(&case["q"], Some(&huge), 1)).unwrap_err();
        assert_eq!(e.reason, Reason::Overflow, "{}", e.message);
        assert!(e.message.contains("not finite"), "{}", e.message);
        let out = c.process(&urdf_joint_state(&case["q"], Some(&case["qd"]), 2)).unwrap();
        assert!(out.has_capture_point && out.capture_point.point.x.is_finite());

        let mut c = core_for("bolt.urdf", NodeParams { use_imu: true, ..p });
        let js = urdf_joint_state(&case["q"], Some(&case["qd"]), 3);
        assert_eq!(c.process(&js).unwrap_err().reason, Reason::NoImu);
        let imu = Imu { orientation: unit(0.1, -0.2, 0.3, 1.0), ..Default::default() };
        c.imu(&imu).unwrap();
        let out = c.process(&js).unwrap();
        assert_eq!(out.com.header.frame_id.as_str(), "base_footprint");
        assert_eq!(out.tf.transforms.as_slice().last().unwrap().child_frame_id.as_str(), "base_footprint");
        let n = allocations(|| {
            for _ in 0..20 {
                c.imu(&imu).unwrap();
                let out = c.process(&js).unwrap();
                std::hint::black_box((out.tf.clone(), out.markers.clone(), out.com.clone()));
            }
        });
        assert_eq!(n, 0, "allocations on the IMU path");
    }

    /// As on the thesis path: unheard outputs are not filled, the rest is unchanged.
    #[test]
    fn urdf_unheard_outputs_are_left_as_they_were() {
        let g = gold();
        let cases = g["bolt"]["cases"].as_array().unwrap();
        let p = NodeParams { left_foot_frame: "FL_FOOT".into(), right_foot_frame: "FR_FOOT".into(), ..Default::default() };
        let (mut all, mut some) = (core_for("bolt.urdf", p.clone()), core_for("bolt.urdf", p));
        some.heard = Heard { link_poses: false, markers: false, tf: false, momentum: true, ..Heard::default() };
        let first = urdf_joint_state(&cases[0]["q"], Some(&cases[0]["qd"]), 1);
        let second = urdf_joint_state(&cases[1]["q"], Some(&cases[1]["qd"]), 2);
        all.process(&first).unwrap();
        let old = some.process(&first).unwrap().clone();
        let want = all.process(&second).unwrap().clone();
        let got = some.process(&second).unwrap().clone();
        let dbg = |o: &Outputs| format!("{:?} {:?} {:?}", o.link_poses, o.markers, o.tf);
        assert_eq!(dbg(&got), dbg(&old));
        assert_ne!(dbg(&want), dbg(&old));
        let rest = |o: &Outputs| format!("{:?} {:?} {:?} {:?} {:?} {:?}", o.com, o.com_velocity, o.pivot,
                                            o.coordinates, o.rates, o.capture_point);
        assert_eq!(rest(&got), rest(&want));
        some.heard = Heard::default();
        let third = urdf_joint_state(&cases[2]["q"], Some(&cases[2]["qd"]), 3);
        assert_eq!(dbg(all.process(&third).unwrap()), dbg(some.process(&third).unwrap()));
    }

    #[test]
    fn urdf_hot_path_does_not_allocate() {
        let g = gold();
        let case = &g["simple_humanoid_classical"]["cases"][0];
        let mut c = core_for("simple_humanoid_classical.urdf", NodeParams::default());
        let with_v = urdf_joint_state(&case["q"], Some(&case["qd"]), 1);
        let without: Vec<JointState> = (2..40).map(|s| urdf_joint_state(&case["q"], None, s)).collect();
        c.process(&with_v).unwrap();
        let n = allocations(|| {
            for js in std::iter::repeat(&with_v).take(20).chain(&without) {
                let out = c.process(js).unwrap();
                // what the publisher takes, dropped again before the next sample
                std::hint::black_box((out.link_poses.clone(), out.tf.clone(), out.markers.clone(), out.com.clone()));
            }
        });
        assert_eq!(n, 0, "allocations on the JointState path");
    }

    /// A refused JointState changes no state: A (q, 101 s) accepted; B (q + 0.5, velocities
    /// that overflow the outputs) refused; C (q, 103 s, no velocities) is differenced
    /// against A, so its CoM velocity and rates are 0, and the services answer with A's q.
    #[test]
    fn a_refused_sample_changes_no_state() {
        let g = gold();
        let bolt = || core_for("bolt.urdf", NodeParams { left_foot_frame: "FL_FOOT".into(), right_foot_frame: "FR_FOOT".into(), ..Default::default() });
        let thesis = || Core::new(RobotSettings::from_description(&NodeParams::default()).unwrap()).unwrap();
        let case = &g["bolt"]["cases"][0];
        let bolt_q = case["q"].clone();
        let mut bolt_b = bolt_q.clone();
        let mut huge = bolt_q.clone();
        for (k, v) in bolt_b.as_object_mut().unwrap().iter_mut() {
            *v = (v.as_f64().unwrap() + 0.5).into();
            huge[k] = f64::MAX.into();
        }
        let thesis_b = Q.map(|v| v + 0.5);
        let inputs: [(Core, JointState, JointState, JointState); 2] = [
            (bolt(), urdf_joint_state(&bolt_q, None, 101), urdf_joint_state(&bolt_b, Some(&huge), 102), urdf_joint_state(&bolt_q, None, 103)),
            (thesis(), joint_state(&Q, None, 101, 0), joint_state(&thesis_b, Some(&[f64::MAX; 8]), 102, 0), joint_state(&Q, None, 103, 0)),
        ];
        for (mut c, a, b, cc) in inputs {
            let name = c.robot().name.clone();
            let first = c.process(&a).unwrap().clone();
            assert!(!first.has_com_velocity, "{name}");
            let e = c.process(&b).unwrap_err();
            assert_eq!(e.reason, Reason::Overflow, "{name}: {}", e.message);
            let out = c.process(&cc).unwrap().clone();
            assert!(out.has_com_velocity && out.has_rates && !out.stamp_not_increasing, "{name}");
            assert_eq!(out.com_velocity.vector, Vector3::default(), "{name}");
            assert_eq!(out.rates.vector, Vector3::default(), "{name}");
            assert_eq!(out.com.point, first.com.point, "{name}");
            // the joint velocities are A's to C's: zero, at A's positions
            let t = c.joint_torques(&JointTorquesRequest { use_current_state: true, ..Default::default() });
            assert!(t.success, "{name}: {}", t.message);
            let mut fresh = if name == "bolt" { bolt() } else { thesis() };
            let names: Vec<String> = fresh.robot().joint_names().map(str::to_string).collect();
            let want = fresh.joint_torques(&JointTorquesRequest { name: names, position: c.q.clone(), ..Default::default() });
            assert!(want.success, "{}", want.message);
            assert_eq!(t.effort, want.effort, "{name}");
            // and those positions are A's
            let mut again = if name == "bolt" { bolt() } else { thesis() };
            again.process(&a).unwrap();
            assert_eq!(c.q, again.q, "{name}");
        }
    }

    /// Without velocities, a URDF robot's CoM velocity and rates are differences of the
    /// published CoM and coordinates, as for the thesis robot.
    #[test]
    fn urdf_rates_without_velocities_are_differences_of_the_outputs() {
        let g = gold();
        let cases = g["bolt"]["cases"].as_array().unwrap();
        let p = NodeParams { left_foot_frame: "FL_FOOT".into(), right_foot_frame: "FR_FOOT".into(), stance_side: "left".into(), ..Default::default() };
        let mut c = core_for("bolt.urdf", p);
        let first = c.process(&urdf_joint_state(&cases[0]["q"], None, 10)).unwrap().clone();
        let mut js = urdf_joint_state(&cases[1]["q"], None, 10);
        js.header.stamp = Time::new(10, 20_000_000);
        let second = c.process(&js).unwrap().clone();
        let dt = 0.02;
        let (a, b) = (&first.com.point, &second.com.point);
        let v = &second.com_velocity.vector;
        for (got, want) in [(v.x, (b.x - a.x) / dt), (v.y, (b.y - a.y) / dt), (v.z, (b.z - a.z) / dt)] {
            assert!((got - want).abs() <= 1e-12 * (1.0 + want.abs()), "{got} vs {want}");
        }
        let (a, b, r) = (&first.coordinates.vector, &second.coordinates.vector, &second.rates.vector);
        assert!((r.x - (b.x - a.x) / dt).abs() < 1e-9 && (r.z - (b.z - a.z) / dt).abs() < 1e-9, "{r:?}");
        let dphi = (b.y - a.y + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        assert!((r.y - dphi / dt).abs() < 1e-9, "{r:?}");
    }
}
