//! The one error type of the node host.

use hcas_core::params::ParamError;

use crate::args::RosArgsError;
use crate::names::NameError;

/// What can go wrong while starting or running a node. Every message names what it
/// concerns (the argument, the parameter and its file, the topic, the node).
#[derive(Debug, thiserror::Error)]
pub enum RosError {
    /// A malformed `--ros-args` section or `ROS_DOMAIN_ID`.
    #[error(transparent)]
    Args(#[from] RosArgsError),
    /// An invalid node, namespace or topic name (after remapping).
    #[error(transparent)]
    Name(#[from] NameError),
    /// A parameter file that does not load, or a value the node's parameters reject.
    #[error(transparent)]
    Params(#[from] ParamError),
    /// A `-p name:=value` for a parameter the node does not have.
    #[error("-p {key}:={value}: node {node} has no parameter '{key}' (it has: {known})")]
    UnknownParameter {
        /// Fully qualified node name.
        node: String,
        /// The key given.
        key: String,
        /// The value given.
        value: String,
        /// The parameters the node reads, comma-separated.
        known: String,
    },
    /// A key in a parameter-file section written for exactly this node that the node
    /// does not read (a typo or a stale name).
    #[error("{file}: section '{section}' sets '{key}', which node {node} does not have (it has: {known})")]
    UnknownFileParameter {
        /// The parameter file.
        file: String,
        /// The section (the node's fully qualified name).
        section: String,
        /// Fully qualified node name.
        node: String,
        /// The key.
        key: String,
        /// The parameters the node reads, comma-separated.
        known: String,
    },
    /// `HCAS_DDS_NETWORK` has a value other than `loopback` or `all`.
    #[error("HCAS_DDS_NETWORK='{0}': expected 'loopback' (the default) or 'all'")]
    Network(String),
    /// The DDS layer refused something (participant, node, topic, reader, writer…).
    #[error("{what}: {message}")]
    Dds {
        /// What was being done, e.g. "create publisher on /uav1/cmd".
        what: String,
        /// What ros2-client or RustDDS reported.
        message: String,
    },
    /// Sending or receiving failed at run time.
    #[error("{what}: {message}")]
    Io {
        /// What was being done, e.g. "publish on /uav1/cmd".
        what: String,
        /// What ros2-client or RustDDS reported.
        message: String,
    },
    /// The node host was used outside a tokio runtime, or a background task died.
    #[error("{0}")]
    Runtime(String),
}

impl RosError {
    pub(crate) fn dds(what: impl Into<String>, e: impl std::fmt::Display) -> Self {
        RosError::Dds {
            what: what.into(),
            message: e.to_string(),
        }
    }

    pub(crate) fn io(what: impl Into<String>, e: impl std::fmt::Display) -> Self {
        RosError::Io {
            what: what.into(),
            message: e.to_string(),
        }
    }
}
