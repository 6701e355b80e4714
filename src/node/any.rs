//! The node on any URDF robot, through the general engine: link poses, CoM, TF as
//! robot_state_publisher gives it, joint torques, and the pendulum when feet are named.
//! Everything is sized at startup and filled in place.

use super::gravity::{base_state, Gravity, ImuSettings};
use super::publishers::Heard;
use super::input::{check_outputs, Reason, Rejected};
use super::settings::NodeParams;
use crate::msgs::*;
use biped_model::centre_of_mass::com_velocity;
use biped_model::inverse_dynamics::{rnea, rnea_floating};
use biped_model::kinematics::{forward_kinematics, update_link_poses};
use biped_model::footprint::{ground_pendulum, Attitude, Footprint};
use biped_model::pendulum::{capture_point, spherical_rates, PendulumCoords, Stance};
use biped_model::robot::JointType;
use biped_model::urdf_import::robot_from_urdf;
use biped_model::{Data, Robot, Transform};
use nalgebra::Vector3 as V3;

/// The feet of the pendulum: link indices and contact points in each foot's frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Feet {
    /// [left, right]
    pub links: [usize; 2],
    pub contacts: [V3<f64>; 2],
}

/// What the parameters select for a URDF robot.
#[derive(Clone, Debug)]
pub struct AnySettings {
    pub robot: Robot,
    /// The URDF as given: published unchanged.
    pub urdf: String,
    pub source: String,
    pub feet: Option<Feet>,
    /// Why there is no pendulum, when there is none.
    pub no_feet: String,
    pub stance: Stance,
    pub frame_prefix: String,
    pub publish_tf: bool,
    pub publish_robot_description: bool,
    pub publish_markers: bool,
    /// With `use_imu`: the IMU parameters and the index of the IMU's link.
    pub imu: Option<(ImuSettings, usize)>,
}

/// NodeParams has checked the values: empty or three finite numbers.
fn contact(v: &[f64]) -> V3<f64> {
    if v.len() == 3 {
        V3::new(v[0], v[1], v[2])
    } else {
        V3::zeros()
    }
}

impl AnySettings {
    pub fn from_params(p: &NodeParams, urdf: String, source: String) -> Result<AnySettings, String> {
        let robot = robot_from_urdf(&urdf).map_err(|e| format!("robot from {source}: {e}"))?;
        let stance = Stance::parse(&p.stance_side).map_err(|e| format!("parameter {e}"))?;
        let (left, right) = (p.left_foot_frame.trim(), p.right_foot_frame.trim());
        let (feet, no_feet) = match (left.is_empty(), right.is_empty()) {
            (true, true) => (None, "no feet configured (set left_foot_frame and right_foot_frame to URDF links)".to_string()),
            (false, false) => {
                let find = |param: &str, name: &str| {
                    robot.link_index(name).ok_or_else(|| {
                        format!("parameter '{param}': the URDF has no link '{name}' (its links: {})", link_list(&robot))
                    })
                };
                let links = [find("left_foot_frame", left)?, find("right_foot_frame", right)?];
                if links[0] == links[1] {
                    return Err(format!("parameters 'left_foot_frame' and 'right_foot_frame' both name '{left}'"));
                }
                let contacts = [
                    contact(&p.left_foot_contact),
                    contact(&p.right_foot_contact),
                ];
                (Some(Feet { links, contacts }), String::new())
            }
            _ => {
                return Err("parameters 'left_foot_frame' and 'right_foot_frame': give both feet, or neither".into());
            }
        };
        let imu = match p.imu()? {
            None => None,
            Some(s) => {
                let link = if s.imu_frame.is_empty() {
                    0
                } else {
                    robot.link_index(&s.imu_frame).ok_or_else(|| {
                        format!("parameter 'imu_frame': the URDF has no link '{}' (its links: {})", s.imu_frame, link_list(&robot))
                    })?
                };
                if feet.is_none() {
                    return Err("parameter 'use_imu': the footprint frame stands on the feet; set left_foot_frame and \
                                right_foot_frame too"
                        .into());
                }
                Some((s, link))
            }
        };
        Ok(AnySettings {
            imu,
            robot,
            urdf,
            source,
            feet,
            no_feet,
            stance,
            frame_prefix: p.frame_prefix.clone(),
            publish_tf: p.publish_tf,
            publish_robot_description: p.publish_robot_description,
            publish_markers: p.publish_markers,
        })
    }

    pub fn link_names(&self) -> Vec<String> {
        self.robot.links.iter().map(|l| l.name.clone()).collect()
    }
}

fn link_list(robot: &Robot) -> String {
    const SHOWN: usize = 12;
    let mut s: Vec<&str> = robot.links.iter().take(SHOWN).map(|l| l.name.as_str()).collect();
    if robot.links.len() > SHOWN {
        s.push("...");
    }
    s.join(", ")
}

/// Every message one JointState produces.
#[derive(Clone, Debug, Default)]
pub struct AnyOutputs {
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
    pub tf: TfList,
    pub markers: MarkerList,
    pub stamp_not_increasing: bool,
}

/// The markers: one line per joint (parent link origin to child link origin), the CoM,
/// and with feet the pivot, the leg and the capture point.
pub const ANY_MARKER_COM: usize = 0;
pub const ANY_MARKER_PIVOT: usize = 1;
pub const ANY_MARKER_LEG: usize = 2;
pub const ANY_MARKER_CAPTURE: usize = 3;
const ANY_MARKER_FIRST_JOINT: usize = 4;

/// The latest good sample, for the services.
struct Latest {
    stamp_ns: i64,
    have_qd: bool,
    coords: Option<PendulumCoords>,
    rates: Option<PendulumCoords>,
    /// With `use_imu`: the base attitude the sample was taken with.
    attitude: Option<(Attitude, bool)>,
}

pub struct AnyCore {
    pub(super) settings: AnySettings,
    data: Data,
    /// Joints by index: q, q̇ (measured or differenced), the previous q for differences.
    q: Vec<f64>,
    qd: Vec<f64>,
    q_previous: Vec<f64>,
    seen: Vec<bool>,
    /// (parent, child) link indices of every movable joint, in joint order.
    movable: Vec<(usize, usize)>,
    /// (parent, child) link index of every joint, movable then fixed, for the markers.
    edges: Vec<(usize, usize)>,
    root_frame: FrameId,
    out: AnyOutputs,
    latest: Option<Latest>,
    /// With `use_imu`: the latest base orientation; the pendulum outputs are then in its
    /// footprint frame.
    gravity: Option<Gravity>,
    /// The outputs to fill; the others are left as they were (nobody would get them).
    pub heard: Heard,
}

impl AnyCore {
    pub fn new(settings: AnySettings) -> AnyCore {
        let robot = &settings.robot;
        // Full joint vectors (mimic joints included): what JointStates name.
        let n = robot.njoints();
        let prefix = &settings.frame_prefix;
        let frame = |i: usize| FrameId::new(&format!("{prefix}{}", robot.links[i].name));
        let link = |name: &str| robot.link_index(name).expect("the engine names only its own links");
        let movable: Vec<(usize, usize)> =
            robot.joints.iter().map(|j| (link(&j.parent_link), link(&j.child_link))).collect();
        let mut edges = movable.clone();
        edges.extend(robot.fixed_joints.iter().map(|j| (link(&j.parent_link), link(&j.child_link))));
        let root_frame = FrameId::new(&format!("{prefix}{}", robot.root_link()));
        let base = OutHeader { stamp: Time::ZERO, frame_id: root_frame.clone() };

        let gravity = settings.imu.as_ref().map(|(s, link)| Gravity::new(s.clone(), *link, prefix));
        let ground = OutHeader { stamp: Time::ZERO, frame_id: gravity.as_ref().map_or(root_frame.clone(), |g| g.frame_id.clone()) };
        let mut out = AnyOutputs::default();
        out.link_poses.header = base.clone();
        out.link_poses.poses = SharedSeq::new(vec![Pose::default(); robot.links.len()]);
        for h in [&mut out.com.header, &mut out.pivot.header, &mut out.capture_point.header] {
            *h = ground.clone();
        }
        for h in [&mut out.com_velocity.header, &mut out.coordinates.header, &mut out.rates.header] {
            *h = ground.clone();
        }
        let mut tf: Vec<TransformStamped> = movable
            .iter()
            .map(|&(p, c)| TransformStamped {
                header: OutHeader { stamp: Time::ZERO, frame_id: frame(p) },
                child_frame_id: frame(c),
                transform: tf_transform(&Transform::IDENTITY),
            })
            .collect();
        if let Some(g) = &gravity {
            tf.push(TransformStamped { header: base.clone(), child_frame_id: g.frame_id.clone(), transform: Default::default() });
        }
        out.tf.transforms = SharedSeq::new(tf);
        out.markers.markers = SharedSeq::new(init_markers(&base, robot, edges.len(), settings.feet.is_some()));
        AnyCore {
            data: Data::new(robot),
            q: vec![0.0; n],
            qd: vec![0.0; n],
            q_previous: vec![0.0; n],
            seen: vec![false; n],
            movable,
            edges,
            root_frame,
            out,
            latest: None,
            gravity,
            heard: Heard::default(),
            settings,
        }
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

    /// The URDF as given: TF frame names get the prefix, the description does not (RViz
    /// applies its own TF Prefix to it).
    pub fn robot_description(&self) -> String {
        self.settings.urdf.clone()
    }

    /// Reads `values` by `names` into `out` (joint order, mimic joints included);
    /// unknown names are ignored, every independent joint must be named once; a mimic
    /// joint not named follows its joint (as robot_state_publisher: a named one keeps
    /// its own value).
    fn by_name(
        robot: &Robot,
        seen: &mut [bool],
        names: &[String],
        values: &[f64],
        what: &str,
        out: &mut [f64],
    ) -> Result<(), Rejected> {
        let fail = |reason, message| Err(Rejected { reason, message });
        if values.len() != names.len() {
            return fail(
                Reason::Lengths,
                format!("{what} has {} values but name has {} (the arrays must match)", values.len(), names.len()),
            );
        }
        seen.iter_mut().for_each(|s| *s = false);
        let mut known = 0;
        let mut next = 0;
        for (name, &v) in names.iter().zip(values) {
            let Some(i) = robot.joint_index_from(name, next) else { continue };
            next = i + 1;
            if seen[i] {
                return fail(Reason::DuplicateJoint, format!("joint '{name}' appears more than once"));
            }
            if !v.is_finite() {
                return fail(Reason::NonFinite, format!("{what} of '{name}' must be a finite number, got {v}"));
            }
            seen[i] = true;
            out[i] = v;
            if robot.mimic.dof_of(i).is_some() {
                known += 1;
            }
        }
        if known < robot.nv() {
            let missing: Vec<&str> = robot
                .joints
                .iter()
                .enumerate()
                .zip(seen.iter())
                .filter(|((j, _), s)| !**s && robot.mimic.dof_of(*j).is_some())
                .map(|((_, joint), _)| joint.name.as_str())
                .collect();
            let (reason, hint) = if known == 0 {
                (Reason::NoKnownJoint, format!(": is this the robot '{}' of the URDF?", robot.name))
            } else {
                (Reason::MissingJoint, String::new())
            };
            return fail(
                reason,
                format!(
                    "{what}: {} of the robot's {} joints are missing ({}{}){hint}",
                    missing.len(),
                    robot.nv(),
                    missing.iter().take(12).copied().collect::<Vec<_>>().join(", "),
                    if missing.len() > 12 { ", ..." } else { "" }
                ),
            );
        }
        robot.mimic.complete(out, seen, what == "position");
        Ok(())
    }

    /// One JointState: every output, stamped with its stamp.
    pub fn process(&mut self, js: &JointState) -> Result<&AnyOutputs, Rejected> {
        let robot = &self.settings.robot;
        std::mem::swap(&mut self.q, &mut self.q_previous);
        let read = Self::by_name(robot, &mut self.seen, &js.name, &js.position, "position", &mut self.q);
        if let Err(e) = read {
            std::mem::swap(&mut self.q, &mut self.q_previous);
            return Err(e);
        }
        let stamp_ns = js.header.stamp.to_nanos();
        let mut stamp_not_increasing = false;
        let have_qd = if !js.velocity.is_empty() {
            if let Err(e) = Self::by_name(robot, &mut self.seen, &js.name, &js.velocity, "velocity", &mut self.qd) {
                std::mem::swap(&mut self.q, &mut self.q_previous);
                return Err(e);
            }
            true
        } else {
            // Backward differences of q between samples with increasing stamps.
            match &self.latest {
                Some(l) if stamp_ns > l.stamp_ns => {
                    let dt = (stamp_ns - l.stamp_ns) as f64 * 1e-9;
                    for ((v, q), q0) in self.qd.iter_mut().zip(&self.q).zip(&self.q_previous) {
                        *v = (q - q0) / dt;
                    }
                    true
                }
                Some(l) => {
                    // The same sample again keeps the velocities it had.
                    let same = stamp_ns == l.stamp_ns && self.q == self.q_previous;
                    stamp_not_increasing = !same;
                    same && l.have_qd
                }
                None => false,
            }
        };
        let data = &mut self.data;
        forward_kinematics(robot, data, &self.q).map_err(domain)?;
        update_link_poses(robot, data);
        let com = data.com;
        let com_vel = if have_qd { Some(com_velocity(robot, data, &self.q, &self.qd).map_err(domain)?) } else { None };

        // The pendulum: pivot on the stance foot, CoM relative to it. With an IMU, "lower"
        // and "vertical" are gravity's (the footprint frame); without, the root frame's.
        let mut pendulum = None;
        let mut ground = None;
        let mut pivot_root = V3::zeros();
        let mut attitude = None;
        if let Some(feet) = &self.settings.feet {
            let pivots = [0, 1].map(|s| data.link_pose[feet.links[s]].act(&feet.contacts[s]));
            if let Some(g) = &self.gravity {
                let att = g
                    .attitude(&data.link_pose[g.link].rotation)
                    .ok_or_else(|| Rejected { reason: Reason::NoImu, message: g.waiting() })?;
                ground = Some(Footprint::new(&att.0, g.settings.heading, &pivots));
                attitude = Some(att);
            }
            let height = |p: &V3<f64>| ground.as_ref().map_or(p.z, |f| f.height(p));
            let side = match self.settings.stance {
                Stance::Left => 0,
                Stance::Right => 1,
                Stance::Auto => usize::from(height(&pivots[0]) >= height(&pivots[1])),
            };
            let a = pivots[side];
            pivot_root = a;
            let pivot_vel = || point_velocity(robot, data, robot.links[feet.links[side]].body, &a, &self.qd);
            pendulum = Some(match &ground {
                Some(f) => {
                    let gp = ground_pendulum(f, &com, &a, com_vel.map(|cv| (cv, pivot_vel()))).map_err(domain)?;
                    (gp.pivot, gp.com, gp.coords, gp.rates, gp.com_velocity)
                }
                None => {
                    let d = com - a;
                    let l = d.norm();
                    if !(l > 0.0) {
                        return Err(Rejected {
                            reason: Reason::Pendulum,
                            message: "the CoM coincides with the pivot: the pendulum is undefined".into(),
                        });
                    }
                    let coords = PendulumCoords {
                        x: a.x,
                        y: a.y,
                        alpha: (d.z / l).clamp(-1.0, 1.0).acos(),
                        phi: d.y.atan2(d.x),
                        l,
                    };
                    let rates = com_vel.map(|cv| {
                        let av = pivot_vel();
                        let mut r = spherical_rates(&d, &(cv - av));
                        r.x = av.x;
                        r.y = av.y;
                        r
                    });
                    (a, com, coords, rates, com_vel)
                }
            });
        }
        // What is published: in the footprint frame with an IMU.
        let (com_out, com_vel_out) = match &pendulum {
            Some((_, c, _, _, v)) => (*c, *v),
            None => (com, com_vel),
        };
        let xi = pendulum.and_then(|(a, c, _, _, v)| v.and_then(|v| capture_point(&c, &v, a.z, robot.gravity)));
        check_outputs(com_vel_out, pendulum.and_then(|p| p.3), xi)?;
        self.latest = Some(Latest {
            stamp_ns,
            have_qd,
            coords: pendulum.map(|p| p.2),
            rates: pendulum.and_then(|p| p.3),
            attitude,
        });

        let stamp = js.header.stamp;
        let out = &mut self.out;
        out.stamp_not_increasing = stamp_not_increasing;
        if self.heard.link_poses {
            out.link_poses.header.stamp = stamp;
            for (slot, p) in out.link_poses.poses.fill().iter_mut().zip(&data.link_pose) {
                *slot = pose_of(p);
            }
        }
        out.com.header.stamp = stamp;
        out.com.point = point(&com_out);
        out.has_com_velocity = com_vel_out.is_some();
        out.com_velocity.header.stamp = stamp;
        out.com_velocity.vector = vector(&com_vel_out.unwrap_or_default());
        if let Some((a, _, c, r, _)) = pendulum {
            out.pivot.header.stamp = stamp;
            out.pivot.point = point(&a);
            out.coordinates.header.stamp = stamp;
            out.coordinates.vector = Vector3 { x: c.alpha, y: c.phi, z: c.l };
            out.has_rates = r.is_some();
            let r = r.unwrap_or_default();
            out.rates.header.stamp = stamp;
            out.rates.vector = Vector3 { x: r.alpha, y: r.phi, z: r.l };
            out.has_capture_point = xi.is_some();
            out.capture_point.header.stamp = stamp;
            out.capture_point.point = point(&xi.unwrap_or_default());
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
        if self.settings.publish_markers && self.heard.markers {
            let m = out.markers.markers.fill();
            for mk in m.iter_mut() {
                mk.header.stamp = stamp;
            }
            // Drawn with the links, in the root frame.
            m[ANY_MARKER_COM].pose.position = point(&com);
            if pendulum.is_some() {
                m[ANY_MARKER_PIVOT].pose.position = point(&pivot_root);
                set_line(&mut m[ANY_MARKER_LEG], &pivot_root, &com);
                let c = &mut m[ANY_MARKER_CAPTURE];
                match xi.map(|x| ground.as_ref().map_or(x, |f| f.pose.act(&x))) {
                    Some(x) => {
                        c.action = marker::ADD;
                        c.pose.position = point(&x);
                    }
                    None => c.action = marker::DELETE,
                }
            }
            for (k, &(p, c)) in self.edges.iter().enumerate() {
                set_line(
                    &mut m[ANY_MARKER_FIRST_JOINT + k],
                    &data.link_pose[p].translation,
                    &data.link_pose[c].translation,
                );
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

    /// JointTorques with the robot's own joint names: root fixed, or floating with the
    /// request's base state.
    pub fn joint_torques(&mut self, req: &JointTorquesRequest) -> JointTorquesResponse {
        let fail = |message: String| JointTorquesResponse { success: false, message, ..Default::default() };
        let robot = &self.settings.robot;
        let n = robot.njoints();
        let nv = robot.nv();
        let names: Vec<String>;
        let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        if req.use_current_state {
            let Some(latest) = &self.latest else {
                return fail("use_current_state: no valid JointState has been received yet".into());
            };
            if !latest.have_qd {
                return fail(
                    "use_current_state: the joint velocities are not known yet (the JointStates carry no velocities, \
                     and estimating them needs two samples with increasing stamps)"
                        .into(),
                );
            }
            if !(req.acceleration.is_empty() || req.acceleration.len() == nv) {
                return fail(format!(
                    "rejected: with use_current_state, acceleration must be empty or hold {nv} values in the robot's \
                     joint order (see joint_torques without use_current_state for names), got {}",
                    req.acceleration.len()
                ));
            }
            q.copy_from_slice(&self.q);
            qd.copy_from_slice(&self.qd);
            if !req.acceleration.is_empty() {
                // The independent joints' accelerations; mimic joints follow.
                robot.mimic.expand_motion(&req.acceleration, &mut qdd);
            }
            names = robot.dof_names().map(str::to_string).collect();
        } else {
            for name in &req.name {
                if robot.joint_index(name).is_none() {
                    return fail(format!("rejected: unknown joint name '{name}' (this robot's joints: {})", {
                        let v: Vec<&str> = robot.joint_names().collect();
                        v.join(", ")
                    }));
                }
            }
            let mut seen = vec![false; n];
            let mut read = |values: &[f64], what: &str, optional: bool, out: &mut [f64]| -> Result<(), String> {
                if optional && values.is_empty() {
                    return Ok(());
                }
                if values.len() != req.name.len() {
                    return Err(format!("rejected: {what}: expected {} values, got {}", req.name.len(), values.len()));
                }
                Self::by_name(robot, &mut seen, &req.name, values, what, out).map_err(|e| format!("rejected: {}", e.message))
            };
            let parsed = read(&req.position, "position", false, &mut q)
                .and_then(|_| read(&req.velocity, "velocity", true, &mut qd))
                .and_then(|_| read(&req.acceleration, "acceleration", true, &mut qdd));
            if let Err(m) = parsed {
                return fail(m);
            }
            names = req.name.clone();
        }
        let data = &mut self.data;
        let (base, from_imu) = base_state(req, self.latest.as_ref().and_then(|l| l.attitude.as_ref()));
        let wrench = if req.floating_base {
            match rnea_floating(robot, data, &base, &q, &qd, &qdd) {
                Ok(w) => Wrench { force: Vector3 { x: w[0], y: w[1], z: w[2] }, torque: Vector3 { x: w[3], y: w[4], z: w[5] } },
                Err(e) => return fail(format!("rejected: {e}")),
            }
        } else {
            if let Err(e) = rnea(robot, data, &q, &qd, &qdd) {
                return fail(format!("rejected: {e}"));
            }
            Wrench::default()
        };
        // Generalized forces of the independent joints; a mimic joint has none of its own
        // (its effort is in its primary's): NaN.
        let effort = names.iter().map(|n| robot.dof_index(n).map_or(f64::NAN, |d| data.tau[d.0])).collect();
        JointTorquesResponse {
            name: names,
            effort,
            base_wrench: wrench,
            success: true,
            message: super::services::torques_message(req.floating_base, from_imu),
        }
    }

    /// PendulumForces on this robot: from the request, or the current pendulum state.
    pub fn pendulum_forces(&self, req: &PendulumForcesRequest) -> PendulumForcesResponse {
        let current = self.latest.as_ref().map(|l| (l.coords, l.rates));
        super::services::pendulum_forces_with(
            req,
            current,
            self.settings.robot.total_mass,
            self.settings.robot.gravity,
            if self.has_feet() { None } else { Some(self.settings.no_feet.as_str()) },
        )
    }
}

fn domain(e: biped_model::Error) -> Rejected {
    Rejected { reason: Reason::Pendulum, message: e.to_string() }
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

fn set_line(m: &mut Marker, a: &V3<f64>, b: &V3<f64>) {
    m.points.items[0] = point(a);
    m.points.items[1] = point(b);
    m.points.len = 2;
}

fn init_markers(header: &OutHeader, robot: &Robot, edges: usize, feet: bool) -> Vec<Marker> {
    use super::markers::{CAPTURE_COLOUR, COM_COLOUR, LEG_COLOUR, PIVOT_COLOUR};
    // Sized from the robot: its total height at rest is unknown, so from the mass's cube root
    // (1 kg: 0.1 m spheres) — a visual scale only.
    let size = 0.1 * robot.total_mass.max(1e-3).cbrt();
    let mut m = vec![Marker::default(); ANY_MARKER_FIRST_JOINT + edges];
    for mk in m.iter_mut() {
        mk.header = header.clone();
        mk.action = marker::ADD;
    }
    let ball = Vector3 { x: size, y: size, z: size };
    let com = &mut m[ANY_MARKER_COM];
    com.ns = FrameId::new("com");
    com.kind = marker::SPHERE;
    com.scale = ball;
    com.color = ColorRgba::from_rgba(COM_COLOUR);
    let pendulum = FrameId::new("pendulum");
    let pivot = &mut m[ANY_MARKER_PIVOT];
    pivot.ns = pendulum.clone();
    pivot.kind = marker::CUBE;
    pivot.scale = Vector3 { x: 0.5 * size, y: 0.5 * size, z: 0.5 * size };
    pivot.color = ColorRgba::from_rgba(PIVOT_COLOUR);
    let leg = &mut m[ANY_MARKER_LEG];
    leg.ns = pendulum;
    leg.id = 1;
    leg.kind = marker::LINE_STRIP;
    leg.scale = Vector3 { x: 0.1 * size, y: 0.0, z: 0.0 };
    leg.color = ColorRgba::from_rgba(LEG_COLOUR);
    let capture = &mut m[ANY_MARKER_CAPTURE];
    capture.ns = FrameId::new("capture_point");
    capture.kind = marker::CYLINDER;
    capture.scale = Vector3 { x: size, y: size, z: 0.05 * size };
    capture.color = ColorRgba::from_rgba(CAPTURE_COLOUR);
    capture.action = marker::DELETE;
    if !feet {
        for k in [ANY_MARKER_PIVOT, ANY_MARKER_LEG, ANY_MARKER_CAPTURE] {
            m[k].action = marker::DELETE;
        }
    }
    let joints = FrameId::new("joints");
    for (k, mk) in m[ANY_MARKER_FIRST_JOINT..].iter_mut().enumerate() {
        mk.ns = joints.clone();
        mk.id = k as i32;
        mk.kind = marker::LINE_STRIP;
        mk.scale = Vector3 { x: 0.2 * size, y: 0.0, z: 0.0 };
        mk.color = ColorRgba::from_rgba([0.2, 0.4, 0.9, 1.0]);
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::node::outputs::tests::counting::allocations;
    use serde_json::Value;
    use std::collections::HashMap;

    const GOLD: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/gold/urdf/");

    fn gold() -> Value {
        serde_json::from_str(&std::fs::read_to_string(format!("{GOLD}gold.json")).unwrap()).unwrap()
    }

    fn core_for(file: &str, p: NodeParams) -> AnyCore {
        let urdf = std::fs::read_to_string(format!("{GOLD}{file}")).unwrap();
        AnyCore::new(AnySettings::from_params(&p, urdf, file.into()).unwrap())
    }

    fn floats(v: &Value) -> Vec<f64> {
        v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
    }

    fn joint_state(values: &Value, velocities: Option<&Value>, sec: i32) -> JointState {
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
        for robot in ["bolt", "simple_humanoid_classical", "random_tree_2"] {
            let r = &g[robot];
            let mut c = core_for(r["file"].as_str().unwrap(), NodeParams::default());
            let names: Vec<String> = c.settings.link_names();
            assert_eq!(names.len(), r["cases"][0]["links"].as_object().unwrap().len());
            let statics = c.static_transforms(Time::new(1, 0));
            for (i, case) in r["cases"].as_array().unwrap().iter().enumerate() {
                let out = c.process(&joint_state(&case["q"], Some(&case["qd"]), i as i32 + 1)).unwrap().clone();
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
        let out = c.process(&joint_state(&case["q"], Some(&case["qd"]), 1)).unwrap().clone();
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
        let later = c2.process(&joint_state(&moved, Some(&case["qd"]), 2)).unwrap().clone();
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

        // markers: a line per joint from parent link origin to child link origin, the CoM,
        // the pivot, the leg and the capture point
        let m = out.markers.markers.as_slice();
        let r = c.robot();
        assert_eq!(m.len(), ANY_MARKER_FIRST_JOINT + r.nq() + r.fixed_joints.len());
        assert_eq!(m[ANY_MARKER_COM].pose.position, out.com.point);
        assert_eq!(m[ANY_MARKER_PIVOT].pose.position, out.pivot.point);
        assert_eq!(m[ANY_MARKER_LEG].points.as_slice(), [out.pivot.point, out.com.point]);
        assert_eq!((m[ANY_MARKER_CAPTURE].action, m[ANY_MARKER_CAPTURE].pose.position), (marker::ADD, out.capture_point.point));
        let knee = r.joints.iter().position(|j| j.child_link == "FL_LOWER_LEG").unwrap();
        let at = |n: &str| {
            let p = floats(&case["links"][n]["position"]);
            (p[0], p[1], p[2])
        };
        let line = m[ANY_MARKER_FIRST_JOINT + knee].points.as_slice();
        let (a, b) = (at(&r.joints[knee].parent_link), at("FL_LOWER_LEG"));
        for (got, want) in [(line[0], a), (line[1], b)] {
            close(got.x, want.0, "marker");
            close(got.y, want.1, "marker");
            close(got.z, want.2, "marker");
        }
        assert!(m.iter().all(|mk| mk.header.frame_id.as_str() == "base_link" && mk.header.stamp == Time::new(1, 0)));

        // feet must be links of the URDF, both or neither
        let urdf = std::fs::read_to_string(format!("{GOLD}bolt.urdf")).unwrap();
        let bad = |p: NodeParams| AnySettings::from_params(&p, urdf.clone(), "bolt".into()).unwrap_err();
        let e = bad(NodeParams { left_foot_frame: "left_foot".into(), right_foot_frame: "FR_FOOT".into(), ..Default::default() });
        assert!(e.contains("left_foot_frame") && e.contains("no link 'left_foot'") && e.contains("FL_FOOT"), "{e}");
        let e = bad(NodeParams { left_foot_frame: "FL_FOOT".into(), ..Default::default() });
        assert!(e.contains("both feet"), "{e}");
        let e = AnySettings::from_params(&NodeParams::default(), "<robot name='x'><link name='a'/>".into(), "text".into())
            .unwrap_err();
        assert!(e.starts_with("robot from text: ") && !e.contains('\n'), "{e}");
        // no feet: no pendulum, said why
        let c = core_for("bolt.urdf", NodeParams::default());
        assert!(!c.has_feet() && c.settings.no_feet.contains("left_foot_frame"));

        // JointStates of another robot, short and non-finite ones
        let mut c = core_for("bolt.urdf", NodeParams::default());
        let other = JointState { name: vec!["elbow".into()], position: vec![0.0], ..Default::default() };
        assert_eq!(c.process(&other).unwrap_err().reason, Reason::NoKnownJoint);
        let mut js = joint_state(&case["q"], None, 3);
        js.position.pop();
        assert_eq!(c.process(&js).unwrap_err().reason, Reason::Lengths);
        let mut js = joint_state(&case["q"], None, 3);
        js.position[1] = f64::INFINITY;
        assert_eq!(c.process(&js).unwrap_err().reason, Reason::NonFinite);
        let mut js = joint_state(&case["q"], None, 3);
        js.name.pop();
        js.position.pop();
        let e = c.process(&js).unwrap_err();
        assert!(e.reason == Reason::MissingJoint && e.message.contains("1 of the robot's 6 joints"), "{}", e.message);
        // and good input still works after bad
        assert!(c.process(&joint_state(&case["q"], None, 4)).is_ok());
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
        let e = c.process(&joint_state(&case["q"], Some(&huge), 1)).unwrap_err();
        assert_eq!(e.reason, Reason::Overflow, "{}", e.message);
        assert!(e.message.contains("not finite"), "{}", e.message);
        let out = c.process(&joint_state(&case["q"], Some(&case["qd"]), 2)).unwrap();
        assert!(out.has_capture_point && out.capture_point.point.x.is_finite());

        let mut c = core_for("bolt.urdf", NodeParams { use_imu: true, ..p });
        let js = joint_state(&case["q"], Some(&case["qd"]), 3);
        assert_eq!(c.process(&js).unwrap_err().reason, Reason::NoImu);
        let imu = Imu { orientation: Quaternion { x: 0.1, y: -0.2, z: 0.3, w: 1.0 }, ..Default::default() };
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
        some.heard = Heard { link_poses: false, markers: false, tf: false };
        let first = joint_state(&cases[0]["q"], Some(&cases[0]["qd"]), 1);
        let second = joint_state(&cases[1]["q"], Some(&cases[1]["qd"]), 2);
        all.process(&first).unwrap();
        let old = some.process(&first).unwrap().clone();
        let want = all.process(&second).unwrap().clone();
        let got = some.process(&second).unwrap().clone();
        let dbg = |o: &AnyOutputs| format!("{:?} {:?} {:?}", o.link_poses, o.markers, o.tf);
        assert_eq!(dbg(&got), dbg(&old));
        assert_ne!(dbg(&want), dbg(&old));
        let rest = |o: &AnyOutputs| format!("{:?} {:?} {:?} {:?} {:?} {:?}", o.com, o.com_velocity, o.pivot,
                                            o.coordinates, o.rates, o.capture_point);
        assert_eq!(rest(&got), rest(&want));
        some.heard = Heard::default();
        let third = joint_state(&cases[2]["q"], Some(&cases[2]["qd"]), 3);
        assert_eq!(dbg(all.process(&third).unwrap()), dbg(some.process(&third).unwrap()));
    }

    #[test]
    fn urdf_hot_path_does_not_allocate() {
        let g = gold();
        let case = &g["simple_humanoid_classical"]["cases"][0];
        let mut c = core_for("simple_humanoid_classical.urdf", NodeParams::default());
        let with_v = joint_state(&case["q"], Some(&case["qd"]), 1);
        let without: Vec<JointState> = (2..40).map(|s| joint_state(&case["q"], None, s)).collect();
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
}
