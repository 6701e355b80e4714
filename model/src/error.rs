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
            Error::UnknownJoint(n) => write!(f, "unknown joint name {}", quoted(n)),
            Error::MissingJoint(n) => write!(f, "joint {} is missing", quoted(n)),
            Error::DuplicateJoint(n) => write!(f, "joint {} is given more than once", quoted(n)),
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

/// Characters of a name shown in a message: enough to recognise any real name, while a
/// hostile one (a 1 MB joint name in a request) is not echoed back whole.
pub const QUOTED_NAME_CHARS: usize = 64;

/// `'name'`, cut to [`QUOTED_NAME_CHARS`] characters with the length left out said.
///
/// ```
/// use biped_model::error::quoted;
/// assert_eq!(quoted("knee"), "'knee'");
/// assert_eq!(quoted(&"x".repeat(1000)), format!("'{}…' (1000 bytes)", "x".repeat(64)));
/// ```
pub fn quoted(name: &str) -> String {
    match name.char_indices().nth(QUOTED_NAME_CHARS) {
        None => format!("'{name}'"),
        Some((end, _)) => format!("'{}…' ({} bytes)", &name[..end], name.len()),
    }
}

/// Characters of a quoted value kept by [`short_quotes`].
pub const QUOTED_TOKEN_CHARS: usize = 16;

/// A parser's message as one short line that does not repeat the input: whitespace runs
/// made one space, every "double-quoted" or `backquoted` value cut to
/// [`QUOTED_TOKEN_CHARS`] characters (serde and XML parsers quote the offending value
/// whole, which can be a whole file), and the line to 300 bytes, each cut marked.
///
/// ```
/// use biped_model::error::short_quotes;
/// let e = "invalid type: string \"root:x:0:0:root:/root:/bin/bash daemon:x:1\", expected f64";
/// assert_eq!(short_quotes(e), "invalid type: string \"root:x:0:0:root:…\", expected f64");
/// ```
pub fn short_quotes(message: &str) -> String {
    const MAX: usize = 300;
    let line = message.split_whitespace().collect::<Vec<_>>().join(" ");
    let mut out = String::with_capacity(line.len().min(MAX + 32));
    let mut chars = line.chars();
    while let Some(c) = chars.next() {
        out.push(c);
        if c != '"' && c != '`' {
            continue;
        }
        let (mut kept, mut escaped, mut cut) = (0, false, false);
        for d in chars.by_ref() {
            if d == c && !escaped {
                if cut {
                    out.push('…');
                }
                out.push(d);
                break;
            }
            escaped = !escaped && d == '\\';
            if kept < QUOTED_TOKEN_CHARS {
                out.push(d);
                kept += 1;
            } else {
                cut = true;
            }
        }
    }
    if out.len() <= MAX {
        return out;
    }
    let mut end = MAX;
    while !out.is_char_boundary(end) {
        end -= 1;
    }
    format!("{}… [{} more bytes]", &out[..end], out.len() - end)
}

/// Up to `shown` names, comma-separated, "..." after them when there are more.
pub fn name_list<'a>(names: impl IntoIterator<Item = &'a str>, shown: usize) -> String {
    let mut names = names.into_iter();
    let mut v: Vec<&str> = names.by_ref().take(shown).collect();
    if names.next().is_some() {
        v.push("...");
    }
    v.join(", ")
}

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
