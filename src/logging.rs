//! Log lines to stderr (ROS console format) and to /rosout.

pub use ros2_client::log::LogLevel;
use ros2_client::rosout::{NodeLoggingHandle, RosoutRaw};
use std::time::{SystemTime, UNIX_EPOCH};

/// The longest message logged: a message quoting a hostile input (a 1 MB joint name)
/// is cut there, with a marker saying how much was left out.
pub const MAX_LOG_MESSAGE_BYTES: usize = 2048;

/// `msg` as one printable line, the form every log line takes at the sink: each control
/// character (C0, DEL, C1: a newline that would forge a second line, an escape sequence
/// that would rewrite the terminal) written as its Rust escape (`\n`, `\t`, `\u{1b}`),
/// then cut to [`MAX_LOG_MESSAGE_BYTES`] on a character boundary, marked.
pub fn printable(msg: &str) -> std::borrow::Cow<'_, str> {
    use std::fmt::Write;
    let msg = if msg.chars().any(char::is_control) {
        let mut out = String::with_capacity(msg.len() + 16);
        for c in msg.chars() {
            if c.is_control() {
                let _ = write!(out, "{}", c.escape_default());
            } else {
                out.push(c);
            }
        }
        std::borrow::Cow::Owned(out)
    } else {
        std::borrow::Cow::Borrowed(msg)
    };
    if msg.len() <= MAX_LOG_MESSAGE_BYTES {
        return msg;
    }
    let mut end = MAX_LOG_MESSAGE_BYTES;
    while !msg.is_char_boundary(end) {
        end -= 1;
    }
    std::borrow::Cow::Owned(format!("{}… [{} more bytes]", &msg[..end], msg.len() - end))
}

/// One line on stderr. A reader that went away (`node 2>&1 | head`) or a full disk must
/// not stop the node: `eprintln!` would panic there, so the error is dropped.
pub fn write_stderr(line: &str) {
    use std::io::Write;
    let mut err = std::io::stderr().lock();
    let _ = writeln!(err, "{line}");
}

/// Where a line goes: the [`Logger`] itself, or (node::hook) a queue to the thread
/// that owns it.
pub trait LogSink {
    fn log(&self, level: LogLevel, msg: &str);
}

impl LogSink for Logger {
    fn log(&self, level: LogLevel, msg: &str) {
        Logger::log(self, level, msg)
    }
}

pub struct Logger {
    /// The ROS logger name: the node's namespace and name joined by '.' ("robot1.dyn").
    name: String,
    level: LogLevel,
    stderr: bool,
    rosout: Option<NodeLoggingHandle>,
}

impl Logger {
    pub fn new(name: String, level: LogLevel, stderr: bool) -> Logger {
        Logger { name, level, stderr, rosout: None }
    }

    /// The logger name and whether lines go to stderr, for lines written from threads
    /// the logger cannot reach.
    pub fn stderr_name(&self) -> Option<&str> {
        self.stderr.then_some(self.name.as_str())
    }

    pub fn attach_rosout(&mut self, handle: NodeLoggingHandle) {
        self.rosout = Some(handle);
    }

    pub fn log(&self, level: LogLevel, msg: &str) {
        if level < self.level {
            return;
        }
        let msg = printable(msg);
        if self.stderr {
            write_stderr(&line(level, &self.name, &msg));
        }
        if let Some(h) = &self.rosout {
            // rcl stamps /rosout with the system clock even with use_sim_time.
            h.rosout_raw(ros2_client::builtin_interfaces::Time::now(), level, &self.name, &msg, file!(), "main", line!());
        }
    }

    pub fn info(&self, msg: &str) {
        self.log(LogLevel::Info, msg)
    }
    pub fn warn(&self, msg: &str) {
        self.log(LogLevel::Warn, msg)
    }
    pub fn error(&self, msg: &str) {
        self.log(LogLevel::Error, msg)
    }
}

/// The `log` records of the libraries underneath (RustDDS, ros2-client), on stderr when
/// RUST_LOG names a level (error, warn, info, debug, trace); silent otherwise.
struct LibraryLog;

impl log::Log for LibraryLog {
    fn enabled(&self, metadata: &log::Metadata) -> bool {
        metadata.level() <= log::max_level()
    }
    fn log(&self, record: &log::Record) {
        if self.enabled(record.metadata()) {
            let level = match record.level() {
                log::Level::Error => LogLevel::Error,
                log::Level::Warn => LogLevel::Warn,
                log::Level::Info => LogLevel::Info,
                log::Level::Debug | log::Level::Trace => LogLevel::Debug,
            };
            write_stderr(&format_line(level, record.target(), &record.args().to_string()));
        }
    }
    fn flush(&self) {}
}

static LIBRARY_LOG: LibraryLog = LibraryLog;

/// Installs the `log` backend if RUST_LOG asks for one; returns a warning for a value
/// it does not understand.
pub fn init_library_logging() -> Option<String> {
    let value = std::env::var("RUST_LOG").ok()?;
    let filter = match value.trim().to_ascii_lowercase().as_str() {
        "" | "off" => return None,
        "error" => log::LevelFilter::Error,
        "warn" => log::LevelFilter::Warn,
        "info" => log::LevelFilter::Info,
        "debug" => log::LevelFilter::Debug,
        "trace" => log::LevelFilter::Trace,
        _ => {
            return Some(format!(
                "RUST_LOG='{value}': only a plain level (error, warn, info, debug, trace) is supported"
            ))
        }
    };
    if log::set_logger(&LIBRARY_LOG).is_ok() {
        log::set_max_level(filter);
    }
    None
}

/// rcutils's severity label.
pub fn label(level: LogLevel) -> &'static str {
    match level {
        LogLevel::Debug => "DEBUG",
        LogLevel::Info => "INFO",
        LogLevel::Warn => "WARN",
        LogLevel::Error => "ERROR",
        LogLevel::Fatal => "FATAL",
    }
}

/// `[LEVEL] [seconds.nanoseconds] [logger]: message`, as rcutils prints it, logger name
/// and message made [`printable`].
pub fn format_line(level: LogLevel, name: &str, msg: &str) -> String {
    line(level, name, &printable(msg))
}

/// As [`format_line`], for a message already made printable.
fn line(level: LogLevel, name: &str, msg: &str) -> String {
    let now = SystemTime::now().duration_since(UNIX_EPOCH).unwrap_or_default();
    format!("[{}] [{}.{:09}] [{}]: {}", label(level), now.as_secs(), now.subsec_nanos(), printable(name), msg)
}

/// The logger name of a node: "/robot1/dyn" → "robot1.dyn".
pub fn logger_name(namespace: &str, node: &str) -> String {
    let ns: Vec<&str> = namespace.split('/').filter(|s| !s.is_empty()).collect();
    if ns.is_empty() {
        node.to_string()
    } else {
        format!("{}.{}", ns.join("."), node)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_format() {
        assert_eq!(logger_name("/", "dyn"), "dyn");
        assert_eq!(logger_name("/robot1/sim", "dyn"), "robot1.sim.dyn");
        let l = format_line(LogLevel::Warn, "dyn", "hello");
        assert!(l.starts_with("[WARN] [") && l.ends_with("] [dyn]: hello"), "{l}");
    }
}

#[cfg(test)]
mod printable_tests {
    use super::*;

    #[test]
    fn long_messages_are_cut_on_a_character_boundary_with_a_marker() {
        assert_eq!(printable("short"), "short");
        let long = "é".repeat(MAX_LOG_MESSAGE_BYTES); // two bytes each
        let cut = printable(&long);
        assert!(cut.len() < MAX_LOG_MESSAGE_BYTES + 40, "{}", cut.len());
        assert!(cut.ends_with(&format!("… [{} more bytes]", long.len() - MAX_LOG_MESSAGE_BYTES)), "{}", &cut[cut.len() - 40..]);
        assert!(long.starts_with(cut.split('…').next().unwrap()));
    }

    #[test]
    fn control_characters_are_escaped_in_message_and_logger_name() {
        let forged = "link 'a\n[ERROR] [0.0] [x]: forged\tz\u{1b}[2J\u{7f}\u{85}'";
        assert_eq!(printable(forged), "link 'a\\n[ERROR] [0.0] [x]: forged\\tz\\u{1b}[2J\\u{7f}\\u{85}'");
        let l = format_line(LogLevel::Error, "dyn\r", forged);
        assert!(!l.chars().any(char::is_control), "{l:?}");
        assert!(l.contains("[dyn\\r]: link 'a\\n[ERROR]"), "{l}");
        // escaping happens before the cut: the marker counts escaped bytes, no escape is split
        let many = "\n".repeat(MAX_LOG_MESSAGE_BYTES);
        let cut = printable(&many);
        assert!(cut.starts_with("\\n\\n") && cut.ends_with(&format!("… [{} more bytes]", MAX_LOG_MESSAGE_BYTES)), "{}", &cut[cut.len() - 30..]);
    }
}
