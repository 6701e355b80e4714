//! The node without DDS: settings from parameters, a JointState in → the output messages
//! out, and the two services' answers. Every number comes from the library; this only
//! maps messages onto library calls and back.

use crate::msgs::*;
use crate::params::NodeParams;
use biped_model::chain::{forward_kinematics, Kinematics};
use biped_model::com::com_velocity;
use biped_model::frames::{FramePose, FrameTree, NUM_FRAMES};
use biped_model::pendulum::{
    capture_point, checked_generalized_forces, difference_rates, robot_pendulum, robot_pendulum_rates, PendulumCoords, Pivot,
    Stance,
};
use biped_model::rnea::{inverse_dynamics, inverse_dynamics_floating, BaseState, DynamicsWorkspace};
use biped_model::so3::quaternion_xyzw;
use biped_model::urdf::{urdf, SEGMENT_COLOURS};
use biped_model::{Convention, Error, JointVector, Link, Model, Side, NUM_JOINTS, NUM_LINKS};
use nalgebra::Vector3 as V3;

/// Frames that move with a joint (on /tf) and fixed ones (on /tf_static).
pub const NUM_MOVABLE: usize = 8;
pub const NUM_FIXED: usize = NUM_FRAMES - 1 - NUM_MOVABLE;

/// The markers on `markers`, in message order: one LINE_STRIP per link (ns `links`,
/// id = link index), the CoM (ns `com`), the pendulum's pivot and leg (ns `pendulum`, ids 0
/// and 1) and the capture point (ns `capture_point`).
pub const NUM_MARKERS: usize = NUM_LINKS + 4;
pub const MARKER_COM: usize = NUM_LINKS;
pub const MARKER_PIVOT: usize = NUM_LINKS + 1;
pub const MARKER_LEG: usize = NUM_LINKS + 2;
pub const MARKER_CAPTURE: usize = NUM_LINKS + 3;

/// Marker colours besides the links' (`urdf::SEGMENT_COLOURS`).
pub const COM_COLOUR: [f64; 4] = [1.0, 0.0, 0.0, 1.0];
pub const PIVOT_COLOUR: [f64; 4] = [1.0, 0.85, 0.1, 1.0];
pub const LEG_COLOUR: [f64; 4] = [0.9, 0.9, 0.9, 0.9];
pub const CAPTURE_COLOUR: [f64; 4] = [0.85, 0.2, 0.85, 1.0];

/// What the parameters select.
#[derive(Clone, Debug)]
pub struct Settings {
    pub model: Model,
    /// "embedded thesis robot" or the file's path.
    pub model_source: String,
    pub stance: Stance,
    pub pivot: Pivot,
    pub base_frame: String,
    pub frame_prefix: String,
    pub publish_tf: bool,
    pub publish_robot_description: bool,
    pub publish_markers: bool,
}

impl Settings {
    pub fn from_params(p: &NodeParams) -> Result<Settings, String> {
        let (model, model_source) = crate::params::load_robot(&p.config_file)?;
        let model = if p.axis_convention.trim().is_empty() {
            model
        } else {
            let c = Convention::parse(p.axis_convention.trim()).map_err(|e| format!("parameter {e}"))?;
            model.with_convention(c)
        };
        let stance = Stance::parse(&p.stance_side).map_err(|e| format!("parameter {e}"))?;
        let pivot = Pivot::parse(&p.pivot).map_err(|e| format!("parameter {e}"))?;
        Ok(Settings {
            model,
            model_source,
            stance,
            pivot,
            base_frame: p.base_frame.clone(),
            frame_prefix: p.frame_prefix.clone(),
            publish_tf: p.publish_tf,
            publish_robot_description: p.publish_robot_description,
            publish_markers: p.publish_markers,
        })
    }
}

/// Why a JointState was dropped (one throttle slot each).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reason {
    Lengths = 0,
    NonFinite = 1,
    MissingJoint = 2,
    DuplicateJoint = 3,
    Pendulum = 4,
    /// Not one of the names is a configured joint: most likely the wrong robot description.
    NoKnownJoint = 5,
}

pub const NUM_REASONS: usize = 6;

#[derive(Clone, Debug, PartialEq)]
pub struct Rejected {
    pub reason: Reason,
    pub message: String,
}

fn classify(e: Error) -> Rejected {
    let reason = match &e {
        Error::WrongLength { .. } => Reason::Lengths,
        // joint_vector_from_names reports a non-finite value as InvalidValue (older
        // versions: NonFinite); it has no other InvalidValue.
        Error::NonFinite { .. } | Error::InvalidValue { .. } => Reason::NonFinite,
        Error::MissingJoint(_) | Error::UnknownJoint(_) => Reason::MissingJoint,
        Error::DuplicateJoint(_) => Reason::DuplicateJoint,
        _ => Reason::Pendulum,
    };
    let message = match &e {
        Error::WrongLength { what, expected, got } => {
            format!("{what} has {got} values but name has {expected} (the arrays must match)")
        }
        _ => e.to_string(),
    };
    Rejected { reason, message }
}

/// As `classify`, but a JointState none of whose names is a configured joint gets a
/// message saying what to do.
fn classify_joint_state(e: Error, model: &Model, names: &[String]) -> Rejected {
    if matches!(e, Error::MissingJoint(_)) && !names.is_empty() && names.iter().all(|n| model.joint_index(n).is_none())
    {
        const SHOWN: usize = 12;
        let given: Vec<&str> = names.iter().take(SHOWN).map(String::as_str).collect();
        let more = names.len().saturating_sub(SHOWN);
        let more = if more > 0 { format!(", ... ({more} more)") } else { String::new() };
        return Rejected {
            reason: Reason::NoKnownJoint,
            message: format!(
                "none of the {} configured joints ({}) is in this JointState (names: {}{more}): set config_file to \
                 a description whose `joints` list your robot's names",
                model.joint_names().len(),
                model.joint_names().join(", "),
                given.join(", "),
            ),
        };
    }
    classify(e)
}

/// The last JointState that was processed, with everything the services and the
/// finite differences need.
#[derive(Clone, Copy, Debug)]
struct Sample {
    stamp_ns: i64,
    q: JointVector,
    /// Measured, or estimated by finite differences; None when unknown.
    qd: Option<JointVector>,
    com: V3<f64>,
    com_velocity: Option<V3<f64>>,
    stance: Side,
    /// (x_A, y_A, α, φ, l)
    coords: PendulumCoords,
    rates: Option<PendulumCoords>,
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
    pub tf: TfMessage<NUM_MOVABLE>,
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
    settings: Settings,
    kin: Kinematics,
    tree: FrameTree,
    /// Published name of every frame (prefix applied; the root renamed to base_frame).
    frame_ids: Vec<FrameId>,
    movable: [usize; NUM_MOVABLE],
    fixed: [usize; NUM_FIXED],
    relative: [FramePose; NUM_FRAMES],
    out: Outputs,
    latest: Option<Sample>,
    ws: DynamicsWorkspace,
}

fn point(v: &V3<f64>) -> Point {
    Point { x: v.x, y: v.y, z: v.z }
}

fn vector(v: &V3<f64>) -> Vector3 {
    Vector3 { x: v.x, y: v.y, z: v.z }
}

fn transform(p: &FramePose) -> Transform {
    Transform { translation: vector(&p.translation), rotation: Quaternion::from_xyzw(quaternion_xyzw(&p.rotation)) }
}

/// A marker's points (at most MARKER_POINTS).
fn set_points(m: &mut Marker, pts: &[V3<f64>]) {
    let n = pts.len().min(MARKER_POINTS);
    for (slot, p) in m.points.items.iter_mut().zip(&pts[..n]) {
        *slot = point(p);
    }
    m.points.len = n;
}

/// Everything in the markers that does not change from one JointState to the next.
fn init_markers(markers: &mut MarkerArray<NUM_MARKERS>, header: &OutHeader, model: &Model) {
    let g = &model.description.geometry;
    let size = g.thigh_length.max(g.shank_length);
    let ns_links = FrameId::new("links");
    let ns_pendulum = FrameId::new("pendulum");
    let m = &mut markers.markers.0;
    for (k, mk) in m.iter_mut().enumerate() {
        mk.header = header.clone();
        mk.action = marker::ADD;
        mk.pose = Pose::default();
        if k < NUM_LINKS {
            let segment = if k == 0 { 0 } else { 1 + (k - 1) % 3 };
            mk.ns = ns_links.clone();
            mk.id = k as i32;
            mk.kind = marker::LINE_STRIP;
            mk.scale = Vector3 { x: 0.04 * size, y: 0.0, z: 0.0 };
            mk.color = ColorRgba::from_rgba(SEGMENT_COLOURS[segment].1);
        }
    }
    let com = &mut m[MARKER_COM];
    com.ns = FrameId::new("com");
    com.kind = marker::SPHERE;
    com.scale = Vector3 { x: 0.15 * size, y: 0.15 * size, z: 0.15 * size };
    com.color = ColorRgba::from_rgba(COM_COLOUR);
    let pivot = &mut m[MARKER_PIVOT];
    pivot.ns = ns_pendulum.clone();
    pivot.kind = marker::CUBE;
    pivot.scale = Vector3 { x: 0.08 * size, y: 0.08 * size, z: 0.08 * size };
    pivot.color = ColorRgba::from_rgba(PIVOT_COLOUR);
    let leg = &mut m[MARKER_LEG];
    leg.ns = ns_pendulum;
    leg.id = 1;
    leg.kind = marker::LINE_STRIP;
    leg.scale = Vector3 { x: 0.015 * size, y: 0.0, z: 0.0 };
    leg.color = ColorRgba::from_rgba(LEG_COLOUR);
    let capture = &mut m[MARKER_CAPTURE];
    capture.ns = FrameId::new("capture_point");
    capture.kind = marker::CYLINDER;
    capture.action = marker::DELETE;
    capture.scale = Vector3 { x: 0.15 * size, y: 0.15 * size, z: 0.01 * size };
    capture.color = ColorRgba::from_rgba(CAPTURE_COLOUR);
}

fn fail_pendulum(message: String, q: [f64; 5], qd: [f64; 5]) -> PendulumForcesResponse {
    PendulumForcesResponse { q_used: q, q_dot_used: qd, success: false, message, ..Default::default() }
}

fn fail_torques(message: String) -> JointTorquesResponse {
    JointTorquesResponse { success: false, message, ..Default::default() }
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

        let mut out = Outputs::default();
        let base = OutHeader { stamp: Time::default(), frame_id: frame_ids[0].clone() };
        out.link_poses.header = base.clone();
        out.com.header = base.clone();
        out.com_velocity.header = base.clone();
        out.pivot.header = base.clone();
        out.coordinates.header = base.clone();
        out.capture_point.header = base.clone();
        init_markers(&mut out.markers, &base, &settings.model);
        out.rates.header = base;
        for (k, &i) in movable.iter().enumerate() {
            let parent = tree.frames[i].parent.unwrap_or(0);
            let t = &mut out.tf.transforms.0[k];
            t.header.frame_id = frame_ids[parent].clone();
            t.child_frame_id = frame_ids[i].clone();
        }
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
            ws: DynamicsWorkspace::new(),
        })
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
        let pendulum = robot_pendulum(&self.kin, self.settings.stance, self.settings.pivot).map_err(classify)?;
        let stamp_ns = js.header.stamp.as_nanos();
        let com = self.kin.com;
        let mut stamp_not_increasing = false;

        let (qd, com_vel, rates) = match (&measured, &self.latest) {
            (Some(qd), _) => (
                Some(*qd),
                Some(com_velocity(model, &self.kin, qd)),
                Some(robot_pendulum_rates(model, &self.kin, &pendulum, qd)),
            ),
            // Finite differences with the previous sample.
            (None, Some(prev)) if stamp_ns > prev.stamp_ns => {
                let dt = (stamp_ns - prev.stamp_ns) as f64 * 1e-9;
                let mut qd = JointVector::ZERO;
                for i in 0..NUM_JOINTS {
                    qd[i] = (q[i] - prev.q[i]) / dt;
                }
                // Across a change of stance foot the pendulum jumps: no rates there.
                let rates = (prev.stance == pendulum.stance).then(|| difference_rates(&prev.coords, &pendulum.coords, dt));
                (Some(qd), Some((com - prev.com) / dt), rates)
            }
            // The same sample again (e.g. from two publishers): keep its rates.
            (None, Some(prev)) if stamp_ns == prev.stamp_ns && q == prev.q => (prev.qd, prev.com_velocity, prev.rates),
            (None, Some(_)) => {
                stamp_not_increasing = true;
                (None, None, None)
            }
            (None, None) => (None, None, None),
        };
        self.latest = Some(Sample {
            stamp_ns,
            q,
            qd,
            com,
            com_velocity: com_vel,
            stance: pendulum.stance,
            coords: pendulum.coords,
            rates,
        });

        let stamp = js.header.stamp;
        let out = &mut self.out;
        out.link_poses.header.stamp = stamp;
        for (k, link) in Link::ALL.iter().enumerate() {
            out.link_poses.poses.0[k] = Pose {
                position: point(&self.kin.link_origin(*link)),
                orientation: Quaternion::from_xyzw(quaternion_xyzw(&self.kin.link_rotation[*link as usize])),
            };
        }
        out.com.header.stamp = stamp;
        out.com.point = point(&com);
        out.pivot.header.stamp = stamp;
        out.pivot.point = point(&pendulum.pivot);
        out.coordinates.header.stamp = stamp;
        let c = &pendulum.coords;
        out.coordinates.vector = Vector3 { x: c.alpha, y: c.phi, z: c.l };
        out.stamp_not_increasing = stamp_not_increasing;
        out.has_com_velocity = com_vel.is_some();
        out.com_velocity.header.stamp = stamp;
        out.com_velocity.vector = vector(&com_vel.unwrap_or_default());
        out.has_rates = rates.is_some();
        let r = rates.unwrap_or_default();
        out.rates.header.stamp = stamp;
        out.rates.vector = Vector3 { x: r.alpha, y: r.phi, z: r.l };
        let xi = com_vel.and_then(|v| capture_point(&com, &v, pendulum.pivot.z, model.gravity));
        out.has_capture_point = xi.is_some();
        out.capture_point.header.stamp = stamp;
        out.capture_point.point = point(&xi.unwrap_or_default());
        if self.settings.publish_markers {
            let m = &mut out.markers.markers.0;
            for mk in m.iter_mut() {
                mk.header.stamp = stamp;
            }
            let p = &self.kin.points;
            set_points(&mut m[0], &[p[0][0], p[1][0]]);
            for side in 0..2 {
                for seg in 0..3 {
                    set_points(&mut m[1 + 3 * side + seg], &[p[side][seg], p[side][seg + 1]]);
                }
            }
            m[MARKER_COM].pose.position = point(&com);
            m[MARKER_PIVOT].pose.position = point(&pendulum.pivot);
            set_points(&mut m[MARKER_LEG], &[pendulum.pivot, com]);
            let c = &mut m[MARKER_CAPTURE];
            match xi {
                Some(x) => {
                    c.action = marker::ADD;
                    c.pose.position = point(&x);
                }
                None => c.action = marker::DELETE,
            }
        }
        if self.settings.publish_tf {
            self.tree.relative_poses(&self.kin, &mut self.relative);
            for (k, &i) in self.movable.iter().enumerate() {
                let t = &mut out.tf.transforms.0[k];
                t.header.stamp = stamp;
                t.transform = transform(&self.relative[i]);
            }
        }
        Ok(&self.out)
    }

    /// The URDF of the `chained` model, with the node's frame names: `frame_prefix` on every
    /// link and the root link called `base_frame`, as on TF.
    pub fn robot_description(&self) -> String {
        urdf(&self.settings.model, &self.settings.frame_prefix, &self.settings.base_frame)
    }

    /// True once a good JointState has been processed.
    #[cfg(test)]
    pub fn has_state(&self) -> bool {
        self.latest.is_some()
    }

    /// PendulumForces: q, q̇ from the request or from the current state; q̈ from the
    /// request; mass/gravity 0 = the robot's.
    pub fn pendulum_forces(&self, req: &PendulumForcesRequest) -> PendulumForcesResponse {
        let model = &self.settings.model;
        let (q, qd) = if req.use_current_state {
            let Some(s) = &self.latest else {
                return fail_pendulum(
                    "use_current_state: no valid JointState has been received yet".into(),
                    [0.0; 5],
                    [0.0; 5],
                );
            };
            let Some(rates) = s.rates else {
                return fail_pendulum(
                    "use_current_state: the pendulum rates are not known yet (the JointStates carry no \
                     velocities, and rates need two samples with increasing stamps on the same stance foot)"
                        .into(),
                    s.coords.to_array(),
                    [0.0; 5],
                );
            };
            (s.coords, rates)
        } else {
            (PendulumCoords::from_array(req.q), PendulumCoords::from_array(req.q_dot))
        };
        let qdd = PendulumCoords::from_array(req.q_ddot);
        let mass = if req.mass == 0.0 { model.total_mass } else { req.mass };
        let gravity = if req.gravity == 0.0 { model.gravity } else { req.gravity };
        match checked_generalized_forces(&q, &qd, &qdd, mass, gravity) {
            Ok(f) => PendulumForcesResponse {
                f_x: f.f_x,
                f_y: f.f_y,
                q_alpha: f.q_alpha,
                q_phi: f.q_phi,
                f_l: f.f_l,
                q_used: q.to_array(),
                q_dot_used: qd.to_array(),
                success: true,
                message: format!("ok (mass {mass} kg, gravity {gravity} m/s^2)"),
            },
            Err(e) => fail_pendulum(format!("rejected: {e}"), q.to_array(), qd.to_array()),
        }
    }

    /// JointTorques: inverse dynamics with the pelvis fixed or floating.
    pub fn joint_torques(&mut self, req: &JointTorquesRequest) -> JointTorquesResponse {
        let model = &self.settings.model;
        let names: Vec<String>;
        let (q, qd, qdd) = if req.use_current_state {
            let Some(s) = &self.latest else {
                return fail_torques("use_current_state: no valid JointState has been received yet".into());
            };
            let Some(qd) = s.qd else {
                return fail_torques(
                    "use_current_state: the joint velocities are not known yet (the JointStates carry no \
                     velocities, and estimating them needs two samples with increasing stamps)"
                        .into(),
                );
            };
            let qdd = if req.acceleration.is_empty() {
                JointVector::ZERO
            } else {
                match JointVector::from_slice(&req.acceleration) {
                    Ok(v) => v,
                    Err(_) => {
                        return fail_torques(format!(
                            "rejected: with use_current_state, acceleration must be empty or hold {NUM_JOINTS} values \
                             in the configured joint order ({}), got {}",
                            model.joint_names().join(", "),
                            req.acceleration.len()
                        ))
                    }
                }
            };
            names = model.joint_names().to_vec();
            (s.q, qd, qdd)
        } else {
            let by_name = |values: &[f64], what: &'static str, optional: bool| -> Result<JointVector, String> {
                if optional && values.is_empty() {
                    return Ok(JointVector::ZERO);
                }
                model.joint_vector_from_names(&req.name, values, what, false).map_err(|e| format!("rejected: {e}"))
            };
            let parsed = by_name(&req.position, "position", false)
                .and_then(|q| Ok((q, by_name(&req.velocity, "velocity", true)?)))
                .and_then(|(q, qd)| Ok((q, qd, by_name(&req.acceleration, "acceleration", true)?)));
            match parsed {
                Ok(v) => {
                    names = req.name.clone();
                    v
                }
                Err(m) => return fail_torques(m),
            }
        };
        let result = if req.floating_base {
            let (p, o) = (&req.base_pose.position, &req.base_pose.orientation);
            let (v, a) = (&req.base_velocity, &req.base_acceleration);
            let base = BaseState {
                position: [p.x, p.y, p.z],
                orientation: [o.x, o.y, o.z, o.w],
                velocity: [v.linear.x, v.linear.y, v.linear.z, v.angular.x, v.angular.y, v.angular.z],
                acceleration: [a.linear.x, a.linear.y, a.linear.z, a.angular.x, a.angular.y, a.angular.z],
            };
            inverse_dynamics_floating(model, &mut self.ws, &base, &q, &qd, &qdd).map(|(t, w)| (t, Some(w)))
        } else {
            inverse_dynamics(model, &mut self.ws, &q, &qd, &qdd).map(|t| (t, None))
        };
        match result {
            Ok((tau, wrench)) => {
                // Every name is a configured joint here (checked above).
                let effort = names.iter().map(|n| model.joint_index(n).map_or(f64::NAN, |i| tau[i])).collect();
                let base_wrench = wrench
                    .map(|w| Wrench {
                        force: Vector3 { x: w[0], y: w[1], z: w[2] },
                        torque: Vector3 { x: w[3], y: w[4], z: w[5] },
                    })
                    .unwrap_or_default();
                JointTorquesResponse {
                    name: names,
                    effort,
                    base_wrench,
                    success: true,
                    message: format!("ok ({} base)", if req.floating_base { "floating" } else { "fixed" }),
                }
            }
            Err(e) => fail_torques(format!("rejected: {e}")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use biped_model::pendulum::generalized_forces;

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
        js.header.stamp = Time { sec, nanosec };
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
        assert_eq!(out.com.header.stamp, Time { sec: 12, nanosec: 345 });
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
        assert_eq!(out.tf.transforms.0[0].header.stamp, Time { sec: 12, nanosec: 345 });
        assert_eq!(out.tf.transforms.0[0].transform.translation, Vector3 { x: 1.0, y: 0.0, z: 0.0 });
    }

    #[test]
    fn static_transforms_and_prefix() {
        let p = NodeParams { frame_prefix: "robot1/".into(), base_frame: "base_link".into(), ..NodeParams::default() };
        let mut c = Core::new(Settings::from_params(&p).unwrap()).unwrap();
        let s = c.static_transforms(Time { sec: 1, nanosec: 2 });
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
    mod counting {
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
            assert_eq!(mk.header.stamp, Time { sec: 5, nanosec: 6 });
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
        assert_eq!(out.capture_point.header.stamp, Time { sec: 5, nanosec: 6 });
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
    fn robot_description_uses_the_tf_frame_names() {
        let p = NodeParams { frame_prefix: "robot1/".into(), base_frame: "base_link".into(), ..NodeParams::default() };
        let c = Core::new(Settings::from_params(&p).unwrap()).unwrap();
        let robot = urdf_rs::read_from_string(&c.robot_description()).unwrap();
        let links: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
        assert_eq!(links[0], "robot1/base_link");
        assert!(links[1..].iter().all(|l| l.starts_with("robot1/") && !l.ends_with("pelvis")), "{links:?}");
        for j in &robot.joints {
            assert!(j.parent.link.starts_with("robot1/"), "{}", j.parent.link);
        }
        let from_base: Vec<&str> =
            robot.joints.iter().filter(|j| j.parent.link == "robot1/base_link").map(|j| j.name.as_str()).collect();
        assert_eq!(from_base, ["right_hip_pitch", "left_hip_pitch"]);
        // the root link keeps the pelvis's mass
        assert_eq!(robot.links[0].inertial.mass.value, 1.0);
        // with the default names it is the library's URDF
        let c = core();
        assert_eq!(c.robot_description(), urdf(c.model(), "", "pelvis"));
    }

    #[test]
    fn settings_errors_are_clear() {
        let bad = |p: NodeParams| Settings::from_params(&p).unwrap_err();
        assert!(bad(NodeParams { axis_convention: "weird".into(), ..Default::default() }).contains("axis_convention"));
        assert!(bad(NodeParams { stance_side: "middle".into(), ..Default::default() }).contains("stance_side"));
        assert!(bad(NodeParams { pivot: "heel".into(), ..Default::default() }).contains("pivot"));
        let e = bad(NodeParams { config_file: "/nonexistent/robot.yaml".into(), ..Default::default() });
        assert!(e.contains("config_file") && e.contains("/nonexistent/robot.yaml"), "{e}");
        let s = Settings::from_params(&NodeParams { axis_convention: "thesis".into(), ..Default::default() }).unwrap();
        assert_eq!(s.model.convention, Convention::Thesis);
    }
}
