//! Logging: to the terminal through `tracing`, and to `/rosout` as ROS 2 nodes do.
//!
//! - [`init`] installs the process's `tracing` subscriber: human-readable lines on
//!   **stderr** (where rcutils writes by default), at the node's `--log-level`
//!   (default `info`). `RUST_LOG`, when set, replaces the whole filter. RustDDS and
//!   ros2-client internals are held at `warn` (their `info` level narrates every
//!   parameter request and discovery event), and ros2-client's `ROS_DISTRO` check at
//!   `error` (unset `ROS_DISTRO` is normal outside a ROS install).
//! - A node's [`Logger`] (from `RosNode::logger`) writes `rcl_interfaces/msg/Log` on
//!   `/rosout` (ros2-client's writer: reliable, transient-local, depth 1, lifespan
//!   10 s) and echoes the line to the terminal as `[rosout] (uav1.arbiter) …`. The
//!   `name` field is the rclcpp logger name: namespace and node joined with `.`.
//!   Messages below the node's level are dropped before either, as in rclcpp. The
//!   stamp is the wall clock (ros2-client's behaviour), not sim time.
//! - Use the macros [`ros_debug!`](crate::ros_debug), [`ros_info!`](crate::ros_info),
//!   [`ros_warn!`](crate::ros_warn), [`ros_error!`](crate::ros_error) and
//!   [`ros_fatal!`](crate::ros_fatal): `ros_info!(logger, "step {k} done")`. Plain
//!   `tracing::info!` goes to the terminal only.

use std::io::IsTerminal;
use std::sync::{Arc, OnceLock};

use ros2_client::ros2::LogLevel;
use ros2_client::{Context, NodeLoggingHandle, RosoutRaw};
use tracing_subscriber::fmt::format::{self, FormatEvent, FormatFields};
use tracing_subscriber::fmt::time::{FormatTime, SystemTime};
use tracing_subscriber::fmt::FmtContext;
use tracing_subscriber::layer::SubscriberExt;
use tracing_subscriber::registry::LookupSpan;
use tracing_subscriber::util::SubscriberInitExt;
use tracing_subscriber::EnvFilter;

/// ros2-client's log level, re-exported: `Debug`, `Info`, `Warn`, `Error`, `Fatal`.
pub use ros2_client::ros2::LogLevel as Level;

/// A ROS log level from its `--log-level` spelling (`debug`, `info`, `warn`, `error`,
/// `fatal`, any case).
pub fn parse_level(s: &str) -> Option<LogLevel> {
    match s.to_ascii_lowercase().as_str() {
        "debug" => Some(LogLevel::Debug),
        "info" => Some(LogLevel::Info),
        "warn" | "warning" => Some(LogLevel::Warn),
        "error" => Some(LogLevel::Error),
        "fatal" => Some(LogLevel::Fatal),
        _ => None,
    }
}

fn tracing_level(level: LogLevel) -> &'static str {
    match level {
        LogLevel::Debug => "debug",
        LogLevel::Info => "info",
        LogLevel::Warn => "warn",
        LogLevel::Error | LogLevel::Fatal => "error",
    }
}

/// The terminal filter used when `RUST_LOG` is unset.
pub fn default_filter(level: LogLevel) -> String {
    let l = tracing_level(level);
    // The rosout echo must pass at the node's level even though ros2_client is held
    // at warn: `ros2_client::rosout` is the more specific directive.
    let internals = if level > LogLevel::Warn { l } else { "warn" };
    // Held at error: rustdds::network::udp_sender warns about every datagram over
    // 1500 bytes (most discovery messages); ros2_client::service::wrappers warns on
    // every request from a ros2-client client (it sends no related_sample_identity,
    // and the server falls back to the sample identity, which is correct).
    format!(
        "{l},rustdds={internals},rustdds::network::udp_sender=error,ros2_client={internals},\
         ros2_client::rosout={l},ros2_client::distributions=error,\
         ros2_client::service::wrappers=error,mio={internals}"
    )
}

/// The terminal line: `<UTC time> <LEVEL> <message and fields>`, without the span list
/// (ros2-client's rosout echo runs inside a `rosout_raw` span) or the target.
struct Line;

impl<S, N> FormatEvent<S, N> for Line
where
    S: tracing::Subscriber + for<'a> LookupSpan<'a>,
    N: for<'a> FormatFields<'a> + 'static,
{
    fn format_event(
        &self,
        ctx: &FmtContext<'_, S, N>,
        mut writer: format::Writer<'_>,
        event: &tracing::Event<'_>,
    ) -> std::fmt::Result {
        SystemTime.format_time(&mut writer)?;
        write!(writer, " {:>5} ", event.metadata().level())?;
        ctx.field_format().format_fields(writer.by_ref(), event)?;
        writeln!(writer)
    }
}

/// Drops the ERRORs RustDDS logs although nothing is wrong:
/// - `leave_multicast_group: … No such device` when a participant closes on a
///   loopback without multicast: the group was never joined;
/// - `Participant was updated, but DB does not have it. Strange.`: RustDDS's event
///   loop handling the update of a peer that left in the meantime (when a launch
///   ends and 26 participants go at once); there is nothing left to update;
/// - once the node shuts down ([`shutting_down`]), `Cannot remove Writer/Reader …
///   TrySendError::Full`: RustDDS queues entity removals in a channel of 4 with a
///   20 ms timeout, which a busy machine overflows when a participant and all its
///   entities (and the peers it saw) go at once; the participant removes them as it
///   closes anyway.
struct KnownNoise;

static SHUTTING_DOWN: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Marks the process as shutting down: from then on the subscriber of [`init`] drops
/// RustDDS's `Cannot remove Writer/Reader` errors of a closing participant as known
/// noise. [`crate::RosNode::shutdown`] calls it.
pub fn shutting_down() {
    SHUTTING_DOWN.store(true, std::sync::atomic::Ordering::Relaxed);
}

impl<S: tracing::Subscriber> tracing_subscriber::Layer<S> for KnownNoise {
    fn event_enabled(
        &self,
        event: &tracing::Event<'_>,
        _: tracing_subscriber::layer::Context<'_, S>,
    ) -> bool {
        if *event.metadata().level() != tracing::Level::ERROR {
            return true;
        }
        let mut message = MessageText(String::new());
        event.record(&mut message);
        let closing = SHUTTING_DOWN.load(std::sync::atomic::Ordering::Relaxed);
        !(is_known_noise(&message.0) || closing && is_shutdown_noise(&message.0))
    }
}

/// A removal RustDDS could not queue while the participant closes.
fn is_shutdown_noise(message: &str) -> bool {
    (message.starts_with("Cannot remove Writer") || message.starts_with("Cannot remove Reader"))
        && message.contains("TrySendError::Full")
}

/// Whether `message` is one of the harmless RustDDS errors [`KnownNoise`] drops.
fn is_known_noise(message: &str) -> bool {
    // ENODEV: leaving a multicast group that was never joined (loopback without
    // multicast), when the participant closes.
    let leave_unjoined =
        message.starts_with("leave_multicast_group:") && message.contains("code: 19,");
    // The update of a peer that has left since (see `KnownNoise`).
    let departed = message == "Participant was updated, but DB does not have it. Strange.";
    leave_unjoined || departed
}

struct MessageText(String);

impl tracing::field::Visit for MessageText {
    fn record_debug(&mut self, field: &tracing::field::Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            self.0 = format!("{value:?}");
        }
    }

    fn record_str(&mut self, field: &tracing::field::Field, value: &str) {
        if field.name() == "message" {
            self.0 = value.to_string();
        }
    }
}

static INSTALLED: OnceLock<LogLevel> = OnceLock::new();

/// Installs the terminal subscriber at `level` (see the module docs). Only the first
/// call in a process installs anything; it returns whether this call did. A
/// subscriber installed by someone else first is left alone.
pub fn init(level: LogLevel) -> bool {
    init_with(level, "")
}

/// [`init`] with `extra` directives appended to the default filter.
pub(crate) fn init_with(level: LogLevel, extra: &str) -> bool {
    let mut installed = false;
    INSTALLED.get_or_init(|| {
        let filter = std::env::var("RUST_LOG")
            .ok()
            .filter(|s| !s.trim().is_empty())
            .and_then(|s| EnvFilter::try_new(s).ok())
            .unwrap_or_else(|| EnvFilter::new(format!("{}{extra}", default_filter(level))));
        installed = tracing_subscriber::fmt()
            .with_env_filter(filter)
            .with_writer(std::io::stderr)
            .with_ansi(std::io::stderr().is_terminal())
            .event_format(Line)
            .finish()
            .with(KnownNoise)
            .try_init()
            .is_ok();
        level
    });
    installed
}

/// A node's logger: `/rosout` plus the terminal, filtered at the node's level.
/// Cheap to clone and `Send + Sync`, so tasks and threads can each hold one.
#[derive(Clone)]
pub struct Logger {
    // Field order is drop order: the /rosout writer goes before the participant.
    handle: Arc<NodeLoggingHandle>,
    name: Arc<str>,
    level: LogLevel,
    _context: Context,
}

impl std::fmt::Debug for Logger {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Logger")
            .field("name", &self.name)
            .field("level", &self.level)
            .finish()
    }
}

/// The rclcpp logger name of a node: `/uav1` + `arbiter` → `uav1.arbiter`.
pub fn logger_name(namespace: &str, node: &str) -> String {
    let ns = namespace.trim_matches('/');
    if ns.is_empty() {
        node.to_string()
    } else {
        format!("{}.{node}", ns.replace('/', "."))
    }
}

impl Logger {
    pub(crate) fn new(
        handle: NodeLoggingHandle,
        name: String,
        level: LogLevel,
        context: Context,
    ) -> Self {
        Logger {
            handle: Arc::new(handle),
            name: name.into(),
            level,
            _context: context,
        }
    }

    /// The logger name (`uav1.arbiter`).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The threshold from `--log-level`.
    pub fn level(&self) -> LogLevel {
        self.level
    }

    /// Whether a message at `level` would be logged.
    pub fn enabled(&self, level: LogLevel) -> bool {
        level >= self.level
    }

    /// Logs `msg` at `level` from `file:line` (the macros fill those in).
    pub fn log(&self, level: LogLevel, file: &str, line: u32, msg: std::fmt::Arguments<'_>) {
        if !self.enabled(level) {
            return;
        }
        let text = msg.to_string();
        self.handle.rosout_raw(
            ros2_client::builtin_interfaces::Time::now(),
            level,
            &self.name,
            &text,
            file,
            "<unknown>",
            line,
        );
    }
}

/// Logs at debug level to `/rosout` and the terminal: `ros_debug!(logger, "…", args)`.
#[macro_export]
macro_rules! ros_debug {
    ($logger:expr, $($arg:tt)+) => {
        $logger.log($crate::logging::Level::Debug, ::std::file!(), ::std::line!(), ::std::format_args!($($arg)+))
    };
}

/// Logs at info level to `/rosout` and the terminal: `ros_info!(logger, "…", args)`.
#[macro_export]
macro_rules! ros_info {
    ($logger:expr, $($arg:tt)+) => {
        $logger.log($crate::logging::Level::Info, ::std::file!(), ::std::line!(), ::std::format_args!($($arg)+))
    };
}

/// Logs at warn level to `/rosout` and the terminal: `ros_warn!(logger, "…", args)`.
#[macro_export]
macro_rules! ros_warn {
    ($logger:expr, $($arg:tt)+) => {
        $logger.log($crate::logging::Level::Warn, ::std::file!(), ::std::line!(), ::std::format_args!($($arg)+))
    };
}

/// Logs at error level to `/rosout` and the terminal: `ros_error!(logger, "…", args)`.
#[macro_export]
macro_rules! ros_error {
    ($logger:expr, $($arg:tt)+) => {
        $logger.log($crate::logging::Level::Error, ::std::file!(), ::std::line!(), ::std::format_args!($($arg)+))
    };
}

/// Logs at fatal level to `/rosout` and the terminal: `ros_fatal!(logger, "…", args)`.
#[macro_export]
macro_rules! ros_fatal {
    ($logger:expr, $($arg:tt)+) => {
        $logger.log($crate::logging::Level::Fatal, ::std::file!(), ::std::line!(), ::std::format_args!($($arg)+))
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_and_names_follow_ros() {
        assert_eq!(parse_level("DEBUG"), Some(LogLevel::Debug));
        assert_eq!(parse_level("fatal"), Some(LogLevel::Fatal));
        assert_eq!(parse_level("loud"), None);
        assert!(LogLevel::Fatal > LogLevel::Error && LogLevel::Info > LogLevel::Debug);
        assert_eq!(logger_name("/uav1", "arbiter"), "uav1.arbiter");
        assert_eq!(logger_name("/", "sensing_sim"), "sensing_sim");
        assert_eq!(logger_name("/a/b", "n"), "a.b.n");
        let f = default_filter(LogLevel::Debug);
        assert!(
            f.starts_with("debug,rustdds=warn") && f.contains("ros2_client::rosout=debug"),
            "{f}"
        );
        assert!(default_filter(LogLevel::Error).contains("ros2_client=error"));
        assert!(!is_known_noise(
            "Inconsistent topic update from GUID {0112 EntityId::PARTICIPANT}: type was: \
             \"hcas_msgs::msg::dds_::UavState_\" new type: \"rosgraph_msgs::msg::dds_::Clock_\""
        ));
        assert!(is_known_noise(
            r#"leave_multicast_group: Os { code: 19, kind: Uncategorized, message: "No such device" }"#
        ));
        assert!(!is_known_noise(
            r#"leave_multicast_group: Os { code: 1, kind: PermissionDenied, message: "x" }"#
        ));
        assert!(is_known_noise(
            "Participant was updated, but DB does not have it. Strange."
        ));
        assert!(!is_known_noise("Participant was updated"));
        assert!(is_shutdown_noise(
            "Cannot remove Reader GUID {0112 EntityId::P2P_BUILTIN_PARTICIPANT_MESSAGE_READER} : TrySendError::Full(..)"
        ));
        assert!(!is_shutdown_noise(
            "Cannot remove Writer GUID {0112} : TrySendError::Disconnected(..)"
        ));
        for l in [
            LogLevel::Debug,
            LogLevel::Info,
            LogLevel::Warn,
            LogLevel::Error,
            LogLevel::Fatal,
        ] {
            assert!(EnvFilter::try_new(default_filter(l)).is_ok());
        }
    }
}
