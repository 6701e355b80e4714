//! Which JointStates are refused, and the one line that says why.

use biped_model::error::quoted;
use biped_model::Robot;
use std::time::{Duration, Instant};

/// The largest serialized sample the node's best-effort readers (`joint_states`, and
/// `/clock` with use_sim_time) take: 1 MiB. A JointState of 10 000 joints with
/// 40-character names and positions, velocities and efforts is 0.7 MiB; the largest
/// robots have a few hundred. A larger sample is refused by RustDDS on its first
/// fragment, before the sample-sized buffer it announces is allocated (28 MB for 10⁶
/// names, of which up to 128 incomplete ones stayed allocated). Under this size the name
/// count is bounded too: a name takes at least 8 octets, so at most 131 072 names.
pub const MAX_SAMPLE_BYTES: u32 = 1 << 20;

/// The size on the wire (CDR, encapsulation header included) of the smallest JointState
/// that names every one of `names`: positions only, an empty frame_id. A robot whose
/// smallest JointState is over [`MAX_SAMPLE_BYTES`] could never be served.
pub fn smallest_joint_state_bytes<'a>(names: impl IntoIterator<Item = &'a str>) -> u64 {
    // CDR aligns each primitive to its size, counted from after the 4-byte header.
    fn align(at: u64, to: u64) -> u64 {
        at.div_ceil(to) * to
    }
    let mut at = 8 + 4 + 1; // stamp, frame_id length and its NUL
    at = align(at, 4) + 4; // name count
    let mut n = 0u64;
    for name in names {
        at = align(at, 4) + 4 + name.len() as u64 + 1;
        n += 1;
    }
    at = align(at, 4) + 4; // position count
    at = align(at, 8) + 8 * n;
    at += 4 + 4; // empty velocity and effort
    4 + at
}

/// Installs the limit, with one warning line per period (on stderr: the refusal happens
/// on RustDDS's receive thread, where the node's /rosout publisher is not).
pub fn refuse_oversize_samples(stderr_name: Option<&str>, period: Duration) {
    let name = stderr_name.map(str::to_string);
    let throttle = std::sync::Mutex::new(crate::throttle::Throttle::<1>::new(period));
    let hook = move |s: &ros2_client::dds::rustdds::OversizeSample<'_>| {
        let Some(name) = &name else { return };
        let due = throttle.lock().unwrap_or_else(|e| e.into_inner()).check(0, Instant::now());
        if let Some(n) = due {
            let topic = s.topic.strip_prefix("rt").unwrap_or(s.topic);
            crate::logging::write_stderr(&crate::logging::format_line(
                crate::logging::LogLevel::Warn,
                name,
                &format!(
                    "dropped a sample of {} bytes on {topic} unread: more than the maximum of {} bytes (1 MiB) \
                     the node reads (a JointState of 10 000 joints is 0.7 MiB){}",
                    s.size,
                    s.limit,
                    crate::endpoints::suppressed(n)
                ),
            ));
        }
    };
    ros2_client::dds::rustdds::limit_best_effort_sample_size(Some((MAX_SAMPLE_BYTES, Box::new(hook))));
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
    /// `use_imu` and no Imu yet.
    NoImu = 6,
    /// Finite inputs whose outputs are not (velocities of 1e308).
    Overflow = 7,
    /// Names but no positions (a velocity- or effort-only JointState).
    NoPositions = 8,
}

pub const NUM_REASONS: usize = 9;

/// As robot_state_publisher: a JointState that names joints but gives no positions
/// (velocities or efforts only) updates nothing. Every output here is a function of the
/// positions (TF, poses, CoM, pendulum; velocities are taken at a configuration), so the
/// sample is refused whole rather than published against stale positions.
pub fn no_positions(names: &[String]) -> Result<(), Rejected> {
    if names.is_empty() {
        return Ok(());
    }
    fail(
        Reason::NoPositions,
        format!(
            "no positions (a velocity- or effort-only JointState about {}): TF, link poses, CoM and the other outputs \
             need positions and are not updated",
            some_names(names.iter().map(String::as_str), names.len())
        ),
    )
}

/// An input refused: why (its throttle slot) and the line that says it.
#[derive(Clone, Debug, PartialEq)]
pub struct Refused<R> {
    pub reason: R,
    pub message: String,
}

pub type Rejected = Refused<Reason>;

/// The velocity outputs of a sample, refused when finite inputs made them infinite or NaN
/// (a velocity of 1e308 times a lever arm): never published as inf/NaN.
pub fn check_outputs(
    com_velocity: Option<nalgebra::Vector3<f64>>,
    rates: Option<biped_model::thesis::pendulum::PendulumCoords>,
    capture_point: Option<nalgebra::Vector3<f64>>,
) -> Result<(), Rejected> {
    let bad = |what: &str| Rejected {
        reason: Reason::Overflow,
        message: format!(
            "the {what} is not finite (the velocities are too large for finite results); nothing published for it"
        ),
    };
    if com_velocity.is_some_and(|v| !v.iter().all(|x| x.is_finite())) {
        return Err(bad("CoM velocity"));
    }
    if rates.is_some_and(|r| !r.to_array().iter().all(|x| x.is_finite())) {
        return Err(bad("pendulum rate"));
    }
    if capture_point.is_some_and(|v| !v.iter().all(|x| x.is_finite())) {
        return Err(bad("capture point"));
    }
    Ok(())
}

/// A name in a list of names: cut to a short prefix, unquoted.
fn short_name(name: &str) -> String {
    const KEEP: usize = 64;
    match name.char_indices().nth(KEEP) {
        None => name.to_string(),
        Some((end, _)) => format!("{}...", &name[..end]),
    }
}

fn fail<T>(reason: Reason, message: String) -> Result<T, Rejected> {
    Err(Rejected { reason, message })
}

/// A few names of a list, for messages: one huge name or list must not make one.
pub fn some_names<'a>(names: impl Iterator<Item = &'a str>, total: usize) -> String {
    const SHOWN: usize = 12;
    let mut s: Vec<String> = names.take(SHOWN).map(short_name).collect();
    if total > SHOWN {
        s.push(format!("... ({} more)", total - SHOWN));
    }
    s.join(", ")
}


/// Reads `values` by `names` into `out` (joint order, mimic joints included): every
/// independent joint of the robot named once, a mimic joint not named following its
/// joint; other names ignored when `ignore_unknown`, else refused. `seen` is scratch.
pub fn read_joints(
    robot: &Robot,
    seen: &mut [bool],
    names: &[String],
    values: &[f64],
    what: &str,
    ignore_unknown: bool,
    out: &mut [f64],
) -> Result<(), Rejected> {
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
        let Some(i) = robot.joint_index_from(name, next) else {
            if ignore_unknown {
                continue;
            }
            return fail(
                Reason::MissingJoint,
                format!("unknown joint name {} (this robot's joints: {})", quoted(name), some_names(robot.joint_names(), robot.njoints())),
            );
        };
        next = i.index() + 1;
        if seen[i] {
            return fail(Reason::DuplicateJoint, format!("joint {} is given more than once", quoted(name)));
        }
        if !v.is_finite() {
            return fail(Reason::NonFinite, format!("{what} of {} must be a finite number, got {v}", quoted(name)));
        }
        seen[i] = true;
        out[i] = v;
        if robot.mimic.dof_of(i).is_some() {
            known += 1;
        }
    }
    if known < robot.nv() {
        let mut missing = robot
            .joints
            .iter()
            .enumerate()
            .zip(seen.iter())
            .filter(|((j, _), s)| !**s && robot.mimic.dof_of(biped_model::JointIndex::new(*j)).is_some())
            .map(|((_, joint), _)| joint.name.as_str());
        let count = robot.nv() - known;
        if known == 0 && !names.is_empty() {
            return fail(
                Reason::NoKnownJoint,
                format!(
                    "none of the {} configured joints ({}) is in this JointState (names: {}): is this the robot '{}'? \
                     set config_file or robot_description to a description whose `joints` are your robot's names",
                    robot.nv(),
                    some_names(robot.dof_names(), robot.nv()),
                    some_names(names.iter().map(String::as_str), names.len()),
                    robot.name
                ),
            );
        }
        let message = if count == 1 {
            format!("{what}: joint {} is missing", quoted(missing.next().unwrap_or_default()))
        } else {
            format!("{what}: {count} of the robot's {} joints are missing ({})", robot.nv(), some_names(missing, count))
        };
        return fail(Reason::MissingJoint, message);
    }
    // A mimic joint not named follows its joint (as robot_state_publisher: a named one
    // keeps its own value).
    robot.mimic.complete(out, seen, what == "position");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::JointState;
    use rustdds::no_key::SerializerAdapter;
    use rustdds::CDRSerializerAdapter;

    /// Against RustDDS's own serializer (plus the 4-byte encapsulation header).
    #[test]
    fn smallest_joint_state_is_what_the_serializer_writes() {
        for names in [vec![], vec!["a".to_string()], vec!["hip".into(), "knee_joint".into(), "x".into()],
                      (0..1000).map(|i| format!("joint_{i}")).collect::<Vec<_>>()] {
            let js = JointState { position: vec![0.0; names.len()], name: names.clone(), ..Default::default() };
            let wire = 4 + CDRSerializerAdapter::<JointState>::to_bytes(&js).unwrap().len() as u64;
            assert_eq!(smallest_joint_state_bytes(names.iter().map(String::as_str)), wire, "{} names", names.len());
        }
    }
}
