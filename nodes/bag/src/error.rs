//! The one error type of the crate. Every variant names the bag file, and what was
//! expected where something was wrong.

use std::path::PathBuf;

/// Result of the bag functions.
pub type Result<T, E = BagError> = std::result::Result<T, E>;

/// What went wrong with a bag; every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    /// Opening, creating, reading or writing the file failed.
    #[error("{}: cannot {action}: {source}", path.display())]
    Io {
        /// The bag file (or directory for [`crate::BagWriter::create_in`]).
        path: PathBuf,
        /// What was being done, e.g. `"read the file"`.
        action: &'static str,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The file does not start with the MCAP magic bytes.
    #[error("{}: not an MCAP file (expected the 8 magic bytes 89 4D 43 41 50 30 0D 0A at the start, found {found})", path.display())]
    NotMcap {
        /// The bag file.
        path: PathBuf,
        /// The first bytes found, in hex (or "an empty file").
        found: String,
    },
    /// The MCAP header's profile is not `ros2`.
    #[error("{}: MCAP profile is {found:?}, expected \"ros2\" (a rosbag2 bag)", path.display())]
    Profile {
        /// The bag file.
        path: PathBuf,
        /// The profile the header names.
        found: String,
    },
    /// No summary or footer: the file was not finished (truncated, or its recorder was
    /// killed). [`crate::Bag::recover`] reads every complete chunk of such a file.
    #[error("{}: the file is not finished ({detail}): it was truncated or its recorder was killed; Bag::recover (`--recover`) reads every complete chunk of it", path.display())]
    Unfinished {
        /// The bag file.
        path: PathBuf,
        /// What is missing.
        detail: String,
    },
    /// The MCAP records are malformed (bad record, CRC, index, compression...).
    #[error("{}: malformed MCAP ({context}): {source}", path.display())]
    Mcap {
        /// The bag file.
        path: PathBuf,
        /// Where it was found, e.g. `"reading the summary"`.
        context: String,
        /// What the mcap crate reported.
        #[source]
        source: mcap::McapError,
    },
    /// The bag does not follow rosbag2's conventions (schema encoding, message encoding,
    /// a record that lies outside the file...).
    #[error("{}: {problem}", path.display())]
    Malformed {
        /// The bag file.
        path: PathBuf,
        /// What was wrong and what was expected.
        problem: String,
    },
    /// A topic asked for is not in the bag.
    #[error("{}: no topic {topic} in the bag (topics: {available})", path.display())]
    NoTopic {
        /// The bag file.
        path: PathBuf,
        /// The topic asked for.
        topic: String,
        /// The topics the bag has, comma-separated.
        available: String,
    },
    /// A topic's schema names another type than the one asked for.
    #[error("{}: topic {topic} has type {found}, expected {expected}", path.display())]
    TypeMismatch {
        /// The bag file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// The schema name in the bag.
        found: String,
        /// The type asked for.
        expected: &'static str,
    },
    /// A topic's schema is not one of the types hcas was built with.
    #[error("{}: topic {topic} has schema {schema:?}, which is not a type hcas knows (the hcas_msgs types and the standard types in hcas_msgs: {known})", path.display())]
    UnknownSchema {
        /// The bag file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// The schema name in the bag.
        schema: String,
        /// The known type names, comma-separated.
        known: String,
    },
    /// A topic's schema text differs from the definition this build has for that type.
    #[error("{}: topic {topic}: the {schema} definition in the bag differs from the one hcas was built with ({difference})", path.display())]
    SchemaMismatch {
        /// The bag file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// The type name.
        schema: String,
        /// The first differing line, e.g. `at line 3: bag has "float32 speed", expected
        /// "float64 speed"` (lines counted without comments and blank lines).
        difference: String,
    },
    /// A message's bytes did not decode as its type.
    #[error("{}: topic {topic}, message at log time {log_time_ns} ns: {source}", path.display())]
    Decode {
        /// The bag file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// The message's log time.
        log_time_ns: u64,
        /// What the CDR decoder reported.
        #[source]
        source: hcas_msgs::cdr::Error,
    },
    /// A message could not be encoded.
    #[error("{}: topic {topic}: {source}", path.display())]
    Encode {
        /// The bag file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// What the CDR encoder reported.
        #[source]
        source: hcas_msgs::cdr::Error,
    },
    /// A write call that does not fit what was written before (a topic registered with
    /// another type, an unknown channel id...).
    #[error("{}: {problem}", path.display())]
    Usage {
        /// The bag file.
        path: PathBuf,
        /// What was wrong.
        problem: String,
    },
    /// The `hcas_run` metadata record is missing or one of its keys is bad.
    #[error("{}: metadata record {record:?}: {problem}", path.display())]
    Metadata {
        /// The bag file.
        path: PathBuf,
        /// The metadata record name.
        record: String,
        /// What was missing or wrong, and what was expected.
        problem: String,
    },
    /// The topics a report needs are missing or inconsistent.
    #[error("{}: cannot compute the run report: {problem}", path.display())]
    Report {
        /// The bag file.
        path: PathBuf,
        /// What was missing or inconsistent.
        problem: String,
    },
}
