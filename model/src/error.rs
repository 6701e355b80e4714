//! The library's one error type: every message names what was wrong and the value seen.

use std::fmt;

#[derive(Clone, Debug, PartialEq)]
pub enum Error {
    /// The robot description could not be read or parsed.
    Config(String),
    /// A description key holds an impossible value.
    InvalidValue { key: String, value: String, reason: String },
    WrongLength { what: &'static str, expected: usize, got: usize },
    NonFinite { what: String, index: usize, value: f64 },
    UnknownJoint(String),
    MissingJoint(String),
    DuplicateJoint(String),
    /// A request outside the model's domain (a pendulum with l ≤ 0, say).
    Domain(String),
    /// Dynamics asked of the `thesis` convention, whose ankle axis is fixed in no link.
    NeedsChainedConvention,
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Config(m) => write!(f, "{m}"),
            Error::InvalidValue { key, value, reason } => write!(f, "{key}: {reason} (got {value})"),
            Error::WrongLength { what, expected, got } => {
                write!(f, "{what}: expected {expected} values, got {got}")
            }
            Error::NonFinite { what, index, value } => {
                write!(f, "{what}[{index}] is not a finite number (got {value})")
            }
            Error::UnknownJoint(n) => write!(f, "unknown joint name '{n}'"),
            Error::MissingJoint(n) => write!(f, "joint '{n}' is missing"),
            Error::DuplicateJoint(n) => write!(f, "joint '{n}' is given more than once"),
            Error::Domain(m) => write!(f, "{m}"),
            Error::NeedsChainedConvention => write!(
                f,
                "full-body dynamics needs axis_convention 'chained': in the 'thesis' convention the \
                 ankle axis is fixed in no link, so the legs are not a mechanical chain"
            ),
        }
    }
}

impl std::error::Error for Error {}

/// Checks that every entry of `values` is finite, naming the first offender.
pub fn check_finite(what: &str, values: &[f64]) -> Result<(), Error> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(index) => Err(Error::NonFinite { what: what.to_string(), index, value: values[index] }),
    }
}

/// An algorithm's output that is not finite although every input was (a prismatic
/// coordinate of 1e308 plus another): an error by name, never inf or NaN passed on.
pub(crate) fn check_overflow(what: &str, values: &[f64]) -> Result<(), Error> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(Error::Domain(format!("{what}[{i}] overflows (got {}): the inputs are too large", values[i]))),
    }
}
