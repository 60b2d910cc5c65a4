//! The message types the hcas graph carries, as generic code sees them: dispatch by
//! type name ([`with_type`]), each message's sim time and step ([`Stamped`]), and a
//! message with its type erased ([`AnyMessage`]) for the node host, the recorder and
//! replay, which handle every topic alike.

use std::any::Any;
use std::fmt::Debug;
use std::sync::Arc;

use hcas_msgs::builtin_interfaces::msg::Time;
use hcas_msgs::RosMessage;
use hcas_stack::convert::ConvertError;
use hcas_stack::validate;

/// Calls `visit::<M>()` with the message type named `type_name` (`pkg/msg/Type`): the
/// types the hcas nodes publish. `None` for another type.
pub fn with_type<V: TypeVisitor>(type_name: &str, visit: V) -> Option<V::Output> {
    use hcas_msgs::msg;
    macro_rules! dispatch {
        ($($t:ty),*) => {
            $(if type_name == <$t as RosMessage>::TYPE_NAME { return Some(visit.visit::<$t>()); })*
        };
    }
    dispatch!(
        hcas_msgs::rosgraph_msgs::msg::Clock,
        msg::ObstacleArray,
        msg::UavState,
        msg::ReferencePath,
        msg::ReferenceRevision,
        msg::HeadingRateCommand,
        msg::ConflictStatus,
        msg::Intent,
        hcas_msgs::visualization_msgs::msg::MarkerArray,
        hcas_msgs::diagnostic_msgs::msg::DiagnosticArray
    );
    None
}

/// A generic action over a message type (see [`with_type`]).
pub trait TypeVisitor {
    type Output;
    fn visit<M: RosMessage + Stamped>(self) -> Self::Output;
}

/// Which step of which UAV a message is of: the `step` and `uav_id` fields of the
/// hcas messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StepKey {
    /// Simulation step k.
    pub step: u64,
    /// The UAV the message is about or from (0 on `/world/truth`).
    pub uav_id: u32,
}

/// The sim time a message is of: the header stamp of the hcas messages, `/clock`'s
/// time, the first marker's stamp of a `MarkerArray` (every marker of `/viz` carries
/// its step's stamp). `None` for a message that carries none (an empty
/// `MarkerArray`). The hcas messages also carry their [`StepKey`].
pub trait Stamped {
    fn stamp(&self) -> Option<&Time>;
    /// The step and UAV of an hcas message; `None` for the standard types.
    fn step_key(&self) -> Option<StepKey> {
        None
    }
    /// Whether a node may use the message ([`hcas_stack::validate`]): the first field
    /// at fault otherwise. The standard types are not read by the layers.
    fn check(&self) -> Result<(), ConvertError> {
        Ok(())
    }
    /// In force until the next one (`reference_path`): published and recorded once per
    /// change. The recorders write a message only when its [`Stamped::revision`]
    /// differs from the last one written from the same publisher (older bags, whose
    /// planners published the path every step, thus record it once per change too),
    /// and replays repeat each recorded message for the steps it stayed in force
    /// ([`Stamped::in_force_at`]).
    const RECORDED_ON_CHANGE: bool = false;
    /// What identifies the content of a [`Stamped::RECORDED_ON_CHANGE`] message (two
    /// messages with the same revision differ only in their step and stamp), and the
    /// revision a `reference_revision` message says is in force.
    fn revision(&self) -> Option<u32> {
        None
    }
    /// A [`Stamped::RECORDED_ON_CHANGE`] message as it was published at the later
    /// `step` of a run of period `period_s`, while unchanged: step and stamp set.
    fn in_force_at(&self, _step: u64, _period_s: f64) -> Option<Self>
    where
        Self: Sized,
    {
        None
    }
}

/// [`Stamped::stamp`] and [`Stamped::step_key`] of an hcas message: its header's
/// stamp, its `step` and `uav_id`.
macro_rules! header_and_step {
    () => {
        fn stamp(&self) -> Option<&Time> {
            Some(&self.header.stamp)
        }
        fn step_key(&self) -> Option<StepKey> {
            Some(StepKey {
                step: self.step,
                uav_id: self.uav_id,
            })
        }
    };
}

macro_rules! stamped_by_header {
    ($($t:ty => $check:path),*) => {
        $(impl Stamped for $t {
            header_and_step!();
            fn check(&self) -> Result<(), ConvertError> {
                $check(self)
            }
        })*
    };
}
stamped_by_header!(
    hcas_msgs::msg::ObstacleArray => validate::obstacle_array,
    hcas_msgs::msg::UavState => validate::uav_state,
    hcas_msgs::msg::HeadingRateCommand => validate::command,
    hcas_msgs::msg::ConflictStatus => validate::conflict_status,
    hcas_msgs::msg::Intent => validate::intent
);

impl Stamped for hcas_msgs::msg::ReferencePath {
    header_and_step!();
    fn check(&self) -> Result<(), ConvertError> {
        validate::reference_path(self)
    }
    const RECORDED_ON_CHANGE: bool = true;
    fn revision(&self) -> Option<u32> {
        Some(self.revision)
    }
    fn in_force_at(&self, step: u64, period_s: f64) -> Option<Self> {
        let mut m = self.clone();
        m.step = step;
        m.header.stamp = hcas_stack::convert::step_time(step, period_s);
        Some(m)
    }
}

impl Stamped for hcas_msgs::msg::ReferenceRevision {
    header_and_step!();
    fn revision(&self) -> Option<u32> {
        Some(self.revision)
    }
}

/// The `reference_revision` message of step `k` that names `path`'s revision: what
/// `path_planner` publishes at k while `path` is in force, and what replays give a
/// node when the bag did not record `reference_revision`.
pub fn revision_in_force(
    path: &hcas_msgs::msg::ReferencePath,
    k: u64,
    period_s: f64,
) -> hcas_msgs::msg::ReferenceRevision {
    hcas_stack::convert::reference_revision_msg(path.uav_id, k, period_s, path.revision)
}

impl Stamped for hcas_msgs::rosgraph_msgs::msg::Clock {
    fn stamp(&self) -> Option<&Time> {
        Some(&self.clock)
    }
}

impl Stamped for hcas_msgs::diagnostic_msgs::msg::DiagnosticArray {
    fn stamp(&self) -> Option<&Time> {
        Some(&self.header.stamp)
    }
}

impl Stamped for hcas_msgs::visualization_msgs::msg::MarkerArray {
    fn stamp(&self) -> Option<&Time> {
        self.markers.first().map(|m| &m.header.stamp)
    }
}

/// A ROS time in nanoseconds (ordered like the time).
pub fn time_ns(t: &Time) -> i64 {
    i64::from(t.sec) * 1_000_000_000 + i64::from(t.nanosec)
}

/// A message of any of the graph's types, its type erased.
pub trait AnyMessage: Any + Debug + Send + Sync {
    /// For downcasting to the concrete type.
    fn as_any(&self) -> &dyn Any;
    /// `pkg/msg/Type`.
    fn type_name(&self) -> &'static str;
    /// See [`Stamped::step_key`].
    fn step_key(&self) -> Option<StepKey>;
    /// See [`Stamped::check`].
    fn check(&self) -> Result<(), ConvertError>;
    /// The message as JSON (field names as in the `.msg` file), for comparisons.
    fn to_json(&self) -> serde_json::Value;
    /// See [`Stamped::in_force_at`].
    fn in_force_at(&self, step: u64, period_s: f64) -> Option<Message>;
    /// See [`Stamped::revision`].
    fn revision(&self) -> Option<u32>;
}

impl<M: RosMessage + Stamped> AnyMessage for M {
    fn as_any(&self) -> &dyn Any {
        self
    }
    fn type_name(&self) -> &'static str {
        M::TYPE_NAME
    }
    fn step_key(&self) -> Option<StepKey> {
        Stamped::step_key(self)
    }
    fn check(&self) -> Result<(), ConvertError> {
        Stamped::check(self)
    }
    fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap_or(serde_json::Value::Null)
    }
    fn in_force_at(&self, step: u64, period_s: f64) -> Option<Message> {
        Stamped::in_force_at(self, step, period_s).map(|m| Arc::new(m) as Message)
    }
    fn revision(&self) -> Option<u32> {
        Stamped::revision(self)
    }
}

/// Whether the type named `type_name` is [`Stamped::RECORDED_ON_CHANGE`].
pub fn recorded_on_change(type_name: &str) -> bool {
    struct OnChange;
    impl TypeVisitor for OnChange {
        type Output = bool;
        fn visit<M: RosMessage + Stamped>(self) -> bool {
            M::RECORDED_ON_CHANGE
        }
    }
    with_type(type_name, OnChange).unwrap_or(false)
}

/// A shared, type-erased message.
pub type Message = Arc<dyn AnyMessage>;

/// Decodes CDR bytes of the type named `type_name` into a [`Message`]: `None` for a
/// type the graph does not carry.
pub fn decode_cdr(type_name: &str, cdr: &[u8]) -> Option<Result<Message, String>> {
    struct Decode<'a>(&'a [u8]);
    impl TypeVisitor for Decode<'_> {
        type Output = Result<Message, String>;
        fn visit<M: RosMessage + Stamped>(self) -> Self::Output {
            hcas_msgs::cdr::from_bytes::<M>(self.0)
                .map(|m| Arc::new(m) as Message)
                .map_err(|e| e.to_string())
        }
    }
    with_type(type_name, Decode(cdr))
}
