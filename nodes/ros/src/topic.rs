//! Typed publishers and subscriptions over any [`RosMessage`], and the QoS they use.
//!
//! # QoS
//! ros2-client's defaults differ from ROS 2's (its default subscription is best-effort
//! with depth 1), and a reliable reader never matches a best-effort writer, so hcas
//! sets QoS explicitly on **both** ends of every topic with [`reliable`]:
//!
//! - **reliable**: lockstep stepping waits for every input stamped k, so a lost
//!   sample would stall the chain; reliable writers also match best-effort readers
//!   (`ros2 topic echo --qos-reliability best_effort`, Foxglove);
//! - **volatile**: a late joiner gets nothing old; each step's data is only
//!   meaningful at that step, and volatile readers match every writer;
//! - **keep-last, depth per topic**: the caller picks the depth (how many samples a
//!   slow reader may fall behind before the oldest is overwritten);
//! - a reliable `publish` whose send window is full waits up to
//!   [`PUBLISH_BLOCK_TIMEOUT`] for acknowledgements, then fails with an error.
//!
//! `/clock` is the exception, see [`crate::clock`].
//!
//! # Lifetime
//! Each wrapper keeps a clone of its node's [`Context`]: the DDS participant lives until
//! the last entity created on it is gone, so entities can never outlive their
//! participant (the cause of RustDDS's `Cannot remove Writer/Reader` errors).

use std::time::Duration;

use futures::{Stream, StreamExt};
use hcas_msgs::RosMessage;
use ros2_client::{
    qos::{Durability, History, WhenFull},
    Context, MessageInfo, QosProfile,
};

use crate::RosError;

/// How long a reliable `publish` waits for room in a full send window.
pub const PUBLISH_BLOCK_TIMEOUT: Duration = Duration::from_millis(100);

/// The QoS of every hcas topic: reliable, volatile, keep-last `depth` (see the module
/// docs). `depth` 0 is taken as 1.
pub fn reliable(depth: usize) -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Wait(PUBLISH_BLOCK_TIMEOUT))
        .durability(Durability::Volatile)
        .history(History::KeepLast {
            depth: depth.max(1),
        })
}

/// The QoS of a topic published when it changes (`reference_path`): as [`reliable`]
/// but transient-local, the ROS 2 convention for paths and maps, so that a reader
/// matched late still gets the writer's newest `depth` messages.
pub fn latched(depth: usize) -> QosProfile {
    reliable(depth).durability(Durability::TransientLocal)
}

/// [`latched`] where `latched`, else [`reliable`].
pub fn reliable_or_latched(depth: usize, latched: bool) -> QosProfile {
    if latched {
        self::latched(depth)
    } else {
        reliable(depth)
    }
}

/// A typed publisher on a resolved (namespaced, remapped) topic.
pub struct Publisher<M: RosMessage> {
    // Field order is drop order: the writer goes before the participant.
    inner: ros2_client::Publisher<M>,
    topic: String,
    qos: QosProfile,
    _context: Context,
}

impl<M: RosMessage> Publisher<M> {
    pub(crate) fn new(
        inner: ros2_client::Publisher<M>,
        topic: String,
        qos: QosProfile,
        context: Context,
    ) -> Self {
        Self {
            inner,
            topic,
            qos,
            _context: context,
        }
    }

    /// The fully qualified topic name after remapping, e.g. `/uav1/cmd`.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// The QoS this publisher was created with.
    pub fn qos(&self) -> &QosProfile {
        &self.qos
    }

    /// Publishes `msg`. On a reliable topic whose send window is full this blocks the
    /// thread for up to [`PUBLISH_BLOCK_TIMEOUT`]; inside async code prefer
    /// [`Publisher::publish_async`].
    pub fn publish(&self, msg: M) -> Result<(), RosError> {
        self.inner
            .publish(msg)
            .map_err(|e| RosError::io(format!("publish {} on {}", M::TYPE_NAME, self.topic), e))
    }

    /// Publishes `msg`, waiting asynchronously when the send window is full.
    pub async fn publish_async(&self, msg: M) -> Result<(), RosError> {
        self.inner
            .async_publish(msg)
            .await
            .map_err(|e| RosError::io(format!("publish {} on {}", M::TYPE_NAME, self.topic), e))
    }

    /// Readers on this topic that DDS discovery knows (`node`: the node that created
    /// it), matched or not yet. Unlike ros2-client's match count it can be read
    /// before a first match, which ros2-client logs as an error.
    pub fn discovered_subscriptions(&self, node: &ros2_client::Node) -> usize {
        node.subscription_count(&self.topic)
    }

    /// The ros2-client publisher, for what this wrapper does not offer.
    pub fn inner(&self) -> &ros2_client::Publisher<M> {
        &self.inner
    }
}

/// A typed subscription on a resolved (namespaced, remapped) topic.
pub struct Subscription<M: RosMessage> {
    inner: ros2_client::Subscription<M>,
    topic: String,
    qos: QosProfile,
    failures: ReadFailures,
    _context: Context,
}

/// Failed reads of a subscription in a row, and when to pause (see
/// [`Subscription::recv_with_info`]).
#[derive(Debug, Default)]
struct ReadFailures(std::sync::atomic::AtomicU32);

impl ReadFailures {
    /// Failures in a row before a pause.
    const PAUSE_AFTER: u32 = 1000;
    /// The pause.
    const PAUSE: std::time::Duration = std::time::Duration::from_millis(10);

    /// A read succeeded.
    fn succeeded(&self) {
        self.0.store(0, std::sync::atomic::Ordering::Relaxed);
    }

    /// A read failed: the pause due, if any.
    fn failed(&self) -> Option<std::time::Duration> {
        let n = self
            .0
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed)
            .wrapping_add(1);
        n.is_multiple_of(Self::PAUSE_AFTER).then_some(Self::PAUSE)
    }
}

impl<M: RosMessage> Subscription<M> {
    pub(crate) fn new(
        inner: ros2_client::Subscription<M>,
        topic: String,
        qos: QosProfile,
        context: Context,
    ) -> Self {
        Self {
            inner,
            topic,
            qos,
            failures: ReadFailures::default(),
            _context: context,
        }
    }

    /// The fully qualified topic name after remapping.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// The QoS this subscription was created with.
    pub fn qos(&self) -> &QosProfile {
        &self.qos
    }

    fn read_error(&self, e: impl std::fmt::Display) -> RosError {
        RosError::io(format!("receive {} on {}", M::TYPE_NAME, self.topic), e)
    }

    /// Waits for the next message. Cancel-safe: dropping the future (for instance in
    /// a `tokio::select!` branch that lost) loses no message.
    pub async fn recv(&self) -> Result<M, RosError> {
        self.recv_with_info().await.map(|(m, _)| m)
    }

    /// Waits for the next message and its DDS metadata (source timestamp, writer
    /// GID, sequence number).
    ///
    /// A sample that does not decode is an error and is consumed, so a flood of them
    /// is read at full speed (a pause at each would let them push the legitimate
    /// samples out of the reader's keep-last cache); only after 1000 failures in a
    /// row, a reader that may not be moving, does it pause 10 ms before returning the
    /// error, so a loop over it cannot spin.
    pub async fn recv_with_info(&self) -> Result<(M, MessageInfo), RosError> {
        match self.inner.async_take().await {
            Ok(m) => {
                self.failures.succeeded();
                Ok(m)
            }
            Err(e) => {
                if let Some(pause) = self.failures.failed() {
                    tokio::time::sleep(pause).await;
                }
                Err(self.read_error(e))
            }
        }
    }

    /// The next message if one is waiting, without blocking.
    pub fn try_recv(&self) -> Result<Option<M>, RosError> {
        self.inner
            .take()
            .map(|o| o.map(|(m, _)| m))
            .map_err(|e| self.read_error(e))
    }

    /// The messages as a stream (it never ends while the subscription lives).
    pub fn stream(&self) -> impl Stream<Item = Result<M, RosError>> + '_ {
        self.inner
            .async_stream()
            .map(move |r| r.map(|(m, _)| m).map_err(|e| self.read_error(e)))
    }

    /// Writers on this topic that DDS discovery knows (`node`: the node that created
    /// it); see [`Publisher::discovered_subscriptions`].
    pub fn discovered_publishers(&self, node: &ros2_client::Node) -> usize {
        node.publisher_count(&self.topic)
    }

    /// The ros2-client subscription, for what this wrapper does not offer.
    pub fn inner(&self) -> &ros2_client::Subscription<M> {
        &self.inner
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_a_long_run_of_failed_reads_pauses() {
        let f = ReadFailures::default();
        for _ in 1..ReadFailures::PAUSE_AFTER {
            assert_eq!(f.failed(), None);
        }
        assert_eq!(f.failed(), Some(ReadFailures::PAUSE));
        assert_eq!(f.failed(), None);
        f.succeeded();
        for _ in 1..ReadFailures::PAUSE_AFTER {
            assert_eq!(f.failed(), None);
        }
    }
}
