//! `hcas_ros`: the ROS 2 glue every hcas node binary uses, on `ros2-client` 0.12.1
//! (DDS backend, distro Kilted).
//!
//! What ros2-client lacks, written to the rules rcl follows: the `--ros-args` command
//! line ([`args`]), name expansion and remapping ([`names`]) and `ROS_DOMAIN_ID`. And
//! the node host built on them ([`RosNode`], see [`node`]): parameters declared and
//! validated through the node's typed parser ([`parameters`]), `/clock` as
//! `rosgraph_msgs/msg/Clock` driving the node's sim clock ([`clock`]), typed topics
//! with explicit QoS ([`topic`]), logging to the terminal and `/rosout`
//! ([`logging`]), clean shutdown on SIGINT/SIGTERM ([`shutdown`]), and which node
//! published a sample ([`graph`]).
//!
//! ```no_run
//! use hcas_msgs::msg::UavState;
//! use hcas_ros::{ros_info, RosError, RosNode};
//!
//! #[derive(Debug)]
//! struct Params { speed_m_s: f64 }
//! fn params(p: &hcas_core::params::ParamSet) -> Result<Params, hcas_core::params::ParamError> {
//!     Ok(Params { speed_m_s: p.positive("speed_m_s", "m/s")? })
//! }
//!
//! #[tokio::main]
//! async fn main() -> Result<(), RosError> {
//!     let mut node = RosNode::builder("echo").build(params)?;   // parses std::env::args()
//!     let sub = node.subscription::<UavState>("state", 10)?;       // /<ns>/state, remappable
//!     let out = node.publisher::<UavState>("state_echo", 10)?;
//!     let (log, shutdown) = (node.logger(), node.shutdown_signal());
//!     ros_info!(log, "speed {} m/s", node.params().speed_m_s);
//!     loop {
//!         tokio::select! {
//!             _ = shutdown.wait() => break,
//!             msg = sub.recv() => out.publish_async(msg?).await?,
//!         }
//!     }
//!     drop((sub, out));
//!     node.shutdown().await;
//!     Ok(())
//! }
//! ```
//!
//! DDS tests run in a private network namespace with only loopback: see
//! `tests/netns.sh` at the repository root.

pub mod args;
pub mod clock;
mod error;
pub mod graph;
pub mod logging;
pub mod names;
pub mod node;
pub mod parameters;
pub mod shutdown;
pub mod topic;

pub use args::{parse_ros_args, RosArgs, RosArgsError};
pub use clock::{ClockPublisher, SimClock};
pub use error::RosError;
pub use graph::WriterNames;
pub use logging::Logger;
pub use names::{expand_name, NameError, Remap};
pub use node::{
    loopback_multicast, open_context, until_matched, Network, RosNode, RosNodeBuilder,
    LOOPBACK_WITHOUT_MULTICAST,
};
pub use parameters::{ParamClient, ParamParser};
pub use shutdown::{Shutdown, ShutdownReason};
pub use topic::{latched, reliable, reliable_or_latched, Publisher, Subscription};

/// The ros2-client crate, re-exported for what the host does not wrap.
pub use ros2_client;
