//! `hcas_bag`: MCAP bags of hcas runs, written and read the way rosbag2's MCAP storage
//! does, so that `ros2 bag`, Foxglove, `mcap-ros2-support` and `rosbags` open them; and
//! the run report computed from a bag alone. No DDS here: the recorder node, `hcas
//! replay` and `hcas report` are built on this library.
//!
//! What a bag holds (the conventions of rosbag2, see `../shared/ros2-python-interop.md`):
//! - MCAP profile `ros2`, library string [`LIBRARY`];
//! - one schema per ROS 2 type, named `pkg/msg/Type`, encoding `ros2msg`, text
//!   [`hcas_msgs::RosMessage::DEFINITION`] (the `.msg`, then each dependency after a line
//!   of 80 `=` and `MSG: pkg/Type`);
//! - one channel per topic, message encoding `cdr`, metadata `offered_qos_profiles`
//!   ([`QosDescription`], YAML with integer policies);
//! - messages as CDR with the encapsulation header ([`hcas_msgs::cdr`]), log and
//!   publish times in ns;
//! - zstd chunks with message indexes, then chunk and metadata indexes, statistics and
//!   the summary; chunks reach the file at least once a second ([`BagWriter`]);
//! - the run parameters as the metadata record `hcas_run` ([`run_info`]).
//!
//! Reading: [`Bag::open`] (a finished bag; indexed, log-time order) or [`Bag::recover`]
//! (an unfinished one: every complete chunk, read sequentially). Nothing read from a
//! file panics: every problem is a [`BagError`] that names the file.
//!
//! ```no_run
//! use hcas_bag::{report, Bag, BagOptions, BagWriter, QosDescription, RunInfo};
//! use hcas_msgs::msg::UavState;
//!
//! # fn main() -> Result<(), hcas_bag::BagError> {
//! // Record: bags/paper-7-20261216T160500Z.mcap
//! let mut bag = BagWriter::create_in("bags", "paper", 7, BagOptions::default())?;
//! bag.write_run_info(&RunInfo {
//!     scenario: "paper".into(),
//!     seed: 7,
//!     policy: "hierarchical".into(),
//!     sensing: "deterministic".into(),
//!     radius_safe_m: 30.0,
//!     period_s: 0.1,
//!     steps: 5000,
//!     uav_ids: vec![1, 2, 3, 4, 5],
//!     judge: None,
//! })?;
//! let qos = QosDescription::default();
//! let state = UavState { uav_id: 1, ..Default::default() };
//! bag.write("/uav1/state", &qos, 0, 0, &state)?; // registers the topic on first use
//! // ... every message of the run; on SIGINT/SIGTERM:
//! let written = bag.finish()?;
//!
//! // Read back.
//! let bag = Bag::open(&written.path)?;
//! for c in bag.channels() {
//!     println!("{} [{}] {} messages", c.topic, c.type_name, c.message_count);
//! }
//! let states = bag.decode::<UavState>("/uav1/state")?; // log-time order
//! println!("first state at {} ns", states[0].log_time_ns);
//! let r = report(&bag)?; // RunMetrics from the bag alone
//! println!("failures: {}", r.metrics.failures);
//! # Ok(())
//! # }
//! ```
#![warn(missing_docs)]

mod error;
mod info;
pub mod qos;
mod read;
mod report;
pub mod run_info;
mod types;
mod write;

pub use error::{BagError, Result};
pub use info::{write_copy, BagInfo, TopicInfo};
pub use qos::QosDescription;
pub use read::{Bag, BagMessage, ChannelInfo, Messages, Recovery, Stamped};
pub use report::{
    report, run_frames, uav_topic, BagReport, InvalidMessage, RunFrames, TRUTH_TOPIC,
};
pub use run_info::{JudgeInfo, RunInfo, RUN_METADATA};
pub use types::{known_type, KnownType, KNOWN_TYPES};
pub use write::{
    bag_file_name, utc_stamp, BagOptions, BagSummary, BagWriter, ChannelId, StoragePreset, LIBRARY,
    MESSAGE_ENCODING, PROFILE, SCHEMA_ENCODING,
};
