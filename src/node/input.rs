//! Which JointStates are refused, and the one line that says why.

use biped_model::{Error, Model};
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
}

pub const NUM_REASONS: usize = 8;

#[derive(Clone, Debug, PartialEq)]
pub struct Rejected {
    pub reason: Reason,
    pub message: String,
}

/// The velocity outputs of a sample, refused when finite inputs made them infinite or NaN
/// (a velocity of 1e308 times a lever arm): never published as inf/NaN.
pub fn check_outputs(
    com_velocity: Option<nalgebra::Vector3<f64>>,
    rates: Option<biped_model::pendulum::PendulumCoords>,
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

pub fn classify(e: Error) -> Rejected {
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
pub fn classify_joint_state(e: Error, model: &Model, names: &[String]) -> Rejected {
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
