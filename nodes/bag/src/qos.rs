//! The QoS of a recorded topic, stored the way rosbag2 stores it: the channel metadata key
//! `offered_qos_profiles` holds a YAML list with one profile per publisher seen, with the
//! policies as the integers of `rmw_qos_*_policy_e` (what every distro's rosbag2 reads)
//! and durations as `{sec, nsec}`:
//!
//! ```yaml
//! - history: 1
//!   depth: 10
//!   reliability: 1
//!   durability: 2
//!   deadline:
//!     sec: 9223372036
//!     nsec: 854775807
//!   lifespan:
//!     sec: 9223372036
//!     nsec: 854775807
//!   liveliness: 1
//!   liveliness_lease_duration:
//!     sec: 9223372036
//!     nsec: 854775807
//!   avoid_ros_namespace_conventions: false
//! ```
//!
//! Reading also accepts the policy names newer rosbag2 releases write (`keep_last`,
//! `reliable`, `volatile`, `automatic`...).

use serde::Deserialize;

/// The channel metadata key rosbag2 stores the QoS profiles under.
pub const QOS_METADATA_KEY: &str = "offered_qos_profiles";

/// `rmw_qos_history_policy_e`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum History {
    /// 0: the middleware's default.
    SystemDefault,
    /// 1: keep the last `depth` samples.
    KeepLast,
    /// 2: keep every sample.
    KeepAll,
    /// 3: unknown.
    Unknown,
}

/// `rmw_qos_reliability_policy_e`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reliability {
    /// 0: the middleware's default.
    SystemDefault,
    /// 1: reliable.
    Reliable,
    /// 2: best effort.
    BestEffort,
    /// 3: unknown.
    Unknown,
    /// 4: best available (matches whatever the other side offers).
    BestAvailable,
}

/// `rmw_qos_durability_policy_e`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Durability {
    /// 0: the middleware's default.
    SystemDefault,
    /// 1: late joiners get the last samples.
    TransientLocal,
    /// 2: no samples for late joiners.
    Volatile,
    /// 3: unknown.
    Unknown,
    /// 4: best available.
    BestAvailable,
}

/// `rmw_qos_liveliness_policy_e`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Liveliness {
    /// 0: the middleware's default.
    SystemDefault,
    /// 1: asserted by the middleware.
    Automatic,
    /// 3: asserted by the publisher on its topic.
    ManualByTopic,
    /// 4: unknown.
    Unknown,
    /// 5: best available.
    BestAvailable,
}

macro_rules! policy_codes {
    ($ty:ident { $($variant:ident = $code:literal, $name:literal;)* }) => {
        impl $ty {
            /// The `rmw` integer code rosbag2 writes.
            pub fn code(self) -> u8 {
                match self { $($ty::$variant => $code,)* }
            }

            /// The policy of an `rmw` integer code.
            pub fn from_code(code: u64) -> Option<Self> {
                match code { $($code => Some($ty::$variant),)* _ => None }
            }

            /// The policy of a name as newer rosbag2 releases write it (`keep_last`...).
            pub fn from_name(name: &str) -> Option<Self> {
                match name { $($name => Some($ty::$variant),)* _ => None }
            }

            fn parse(value: &PolicyValue, key: &str) -> Result<Self, String> {
                let found = match value {
                    PolicyValue::Code(c) => Self::from_code(*c),
                    PolicyValue::Name(n) => Self::from_name(n),
                };
                found.ok_or_else(|| {
                    format!(
                        "{key}: {value:?} is not one of {}",
                        [$(concat!($code, " (", $name, ")")),*].join(", ")
                    )
                })
            }
        }
    };
}

policy_codes!(History {
    SystemDefault = 0, "system_default";
    KeepLast = 1, "keep_last";
    KeepAll = 2, "keep_all";
    Unknown = 3, "unknown";
});
policy_codes!(Reliability {
    SystemDefault = 0, "system_default";
    Reliable = 1, "reliable";
    BestEffort = 2, "best_effort";
    Unknown = 3, "unknown";
    BestAvailable = 4, "best_available";
});
policy_codes!(Durability {
    SystemDefault = 0, "system_default";
    TransientLocal = 1, "transient_local";
    Volatile = 2, "volatile";
    Unknown = 3, "unknown";
    BestAvailable = 4, "best_available";
});
policy_codes!(Liveliness {
    SystemDefault = 0, "system_default";
    Automatic = 1, "automatic";
    ManualByTopic = 3, "manual_by_topic";
    Unknown = 4, "unknown";
    BestAvailable = 5, "best_available";
});

/// A QoS duration as rosbag2 writes it (`rmw_time_t`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
pub struct QosDuration {
    /// Whole seconds.
    pub sec: u64,
    /// Nanoseconds, below 10⁹ except in [`QosDuration::INFINITE`].
    pub nsec: u64,
}

impl QosDuration {
    /// `RMW_DURATION_INFINITE` as rosbag2 writes it (the DDS default for deadline,
    /// lifespan and liveliness lease).
    pub const INFINITE: QosDuration = QosDuration {
        sec: 9_223_372_036,
        nsec: 854_775_807,
    };
    /// `RMW_DURATION_UNSPECIFIED`: the middleware's default.
    pub const UNSPECIFIED: QosDuration = QosDuration { sec: 0, nsec: 0 };
}

/// The QoS profile a topic was offered with: one entry of `offered_qos_profiles`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QosDescription {
    /// History kind.
    pub history: History,
    /// History depth (used with [`History::KeepLast`]).
    pub depth: u64,
    /// Reliability.
    pub reliability: Reliability,
    /// Durability.
    pub durability: Durability,
    /// Deadline.
    pub deadline: QosDuration,
    /// Lifespan.
    pub lifespan: QosDuration,
    /// Liveliness.
    pub liveliness: Liveliness,
    /// Liveliness lease duration.
    pub liveliness_lease_duration: QosDuration,
    /// `avoid_ros_namespace_conventions`.
    pub avoid_ros_namespace_conventions: bool,
}

impl Default for QosDescription {
    /// The QoS the hcas nodes use: reliable, volatile, keep last 10 (ROS 2's default
    /// profile), durations infinite as DDS reports them.
    fn default() -> Self {
        Self::reliable(10)
    }
}

impl QosDescription {
    /// Reliable, volatile, keep last `depth`.
    pub fn reliable(depth: u64) -> Self {
        Self {
            history: History::KeepLast,
            depth,
            reliability: Reliability::Reliable,
            durability: Durability::Volatile,
            deadline: QosDuration::INFINITE,
            lifespan: QosDuration::INFINITE,
            liveliness: Liveliness::Automatic,
            liveliness_lease_duration: QosDuration::INFINITE,
            avoid_ros_namespace_conventions: false,
        }
    }

    /// Reliable, transient local, keep last `depth` (latched topics such as a reference
    /// path that late joiners need).
    pub fn transient_local(depth: u64) -> Self {
        Self {
            durability: Durability::TransientLocal,
            ..Self::reliable(depth)
        }
    }

    /// Best effort, volatile, keep last `depth` (sensor-data style).
    pub fn best_effort(depth: u64) -> Self {
        Self {
            reliability: Reliability::BestEffort,
            ..Self::reliable(depth)
        }
    }

    /// The YAML of a list of profiles, as rosbag2 writes `offered_qos_profiles`.
    pub fn to_yaml_list(profiles: &[QosDescription]) -> String {
        if profiles.is_empty() {
            return "[]\n".to_string();
        }
        let duration = |name: &str, d: QosDuration| {
            format!("  {name}:\n    sec: {}\n    nsec: {}\n", d.sec, d.nsec)
        };
        let mut out = String::new();
        for p in profiles {
            out.push_str(&format!("- history: {}\n", p.history.code()));
            out.push_str(&format!("  depth: {}\n", p.depth));
            out.push_str(&format!("  reliability: {}\n", p.reliability.code()));
            out.push_str(&format!("  durability: {}\n", p.durability.code()));
            out.push_str(&duration("deadline", p.deadline));
            out.push_str(&duration("lifespan", p.lifespan));
            out.push_str(&format!("  liveliness: {}\n", p.liveliness.code()));
            out.push_str(&duration(
                "liveliness_lease_duration",
                p.liveliness_lease_duration,
            ));
            out.push_str(&format!(
                "  avoid_ros_namespace_conventions: {}\n",
                p.avoid_ros_namespace_conventions
            ));
        }
        out
    }

    /// Parses an `offered_qos_profiles` YAML list. The error says which profile and key
    /// is wrong and what was expected.
    pub fn from_yaml_list(yaml: &str) -> Result<Vec<QosDescription>, String> {
        let raw: Vec<RawProfile> =
            serde_yaml_ng::from_str(yaml).map_err(|e| format!("offered_qos_profiles: {e}"))?;
        raw.iter()
            .enumerate()
            .map(|(i, r)| {
                r.convert()
                    .map_err(|e| format!("offered_qos_profiles[{i}].{e}"))
            })
            .collect()
    }
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum PolicyValue {
    Code(u64),
    Name(String),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawProfile {
    history: PolicyValue,
    depth: u64,
    reliability: PolicyValue,
    durability: PolicyValue,
    deadline: QosDuration,
    lifespan: QosDuration,
    liveliness: PolicyValue,
    liveliness_lease_duration: QosDuration,
    avoid_ros_namespace_conventions: bool,
}

impl RawProfile {
    fn convert(&self) -> Result<QosDescription, String> {
        Ok(QosDescription {
            history: History::parse(&self.history, "history")?,
            depth: self.depth,
            reliability: Reliability::parse(&self.reliability, "reliability")?,
            durability: Durability::parse(&self.durability, "durability")?,
            deadline: self.deadline,
            lifespan: self.lifespan,
            liveliness: Liveliness::parse(&self.liveliness, "liveliness")?,
            liveliness_lease_duration: self.liveliness_lease_duration,
            avoid_ros_namespace_conventions: self.avoid_ros_namespace_conventions,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaml_is_what_rosbag2_writes_and_round_trips() {
        let yaml = QosDescription::to_yaml_list(&[QosDescription::default()]);
        assert_eq!(
            yaml,
            "- history: 1\n  depth: 10\n  reliability: 1\n  durability: 2\n  deadline:\n    \
             sec: 9223372036\n    nsec: 854775807\n  lifespan:\n    sec: 9223372036\n    \
             nsec: 854775807\n  liveliness: 1\n  liveliness_lease_duration:\n    \
             sec: 9223372036\n    nsec: 854775807\n  avoid_ros_namespace_conventions: false\n"
        );
        let two = [
            QosDescription::transient_local(1),
            QosDescription::best_effort(5),
        ];
        let back = QosDescription::from_yaml_list(&QosDescription::to_yaml_list(&two)).unwrap();
        assert_eq!(back, two);
        assert_eq!(QosDescription::from_yaml_list("[]\n").unwrap(), vec![]);
    }

    #[test]
    fn reads_policy_names_and_rejects_bad_values() {
        let named = "- history: keep_last\n  depth: 3\n  reliability: best_effort\n  \
                     durability: transient_local\n  deadline: {sec: 0, nsec: 0}\n  \
                     lifespan: {sec: 0, nsec: 0}\n  liveliness: automatic\n  \
                     liveliness_lease_duration: {sec: 0, nsec: 0}\n  \
                     avoid_ros_namespace_conventions: false\n";
        let p = QosDescription::from_yaml_list(named).unwrap();
        assert_eq!(p[0].reliability, Reliability::BestEffort);
        assert_eq!(p[0].durability, Durability::TransientLocal);
        assert_eq!(p[0].deadline, QosDuration::UNSPECIFIED);
        let bad = named.replace("best_effort", "7");
        let e = QosDescription::from_yaml_list(&bad).unwrap_err();
        assert!(e.contains("offered_qos_profiles[0].reliability"), "{e}");
        assert!(QosDescription::from_yaml_list("not: [a list").is_err());
    }
}
