//! `hcas replay` over DDS: a node `/hcas_replay` that republishes a bag's messages
//! with their recorded timing, like `ros2 bag play`.
//!
//! - One publisher per replayed channel, typed by the channel's schema (the types
//!   of [`crate::messages::with_type`]); each message is decoded from its CDR and
//!   published, so the subscribers get the recorded bytes.
//! - QoS: reliable, keep-last with the depth and durability of the channel's
//!   `offered_qos_profiles` (volatile, 10 when it has none): `reference_path`, recorded
//!   transient-local, is replayed so.
//! - Timing: message i goes out at `start + (log_time_i − log_time_0) / rate`.
//! - `/clock`: replayed from the bag's `/clock` channel whenever it has one, also when
//!   `topics` leaves it out (the time of the replayed data), unless `clock` is false.
//! - `remaps`: `from:=to` renames a topic (exact, fully qualified names).

use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Duration;

use anyhow::{anyhow, bail, Context, Result};
use futures::future::BoxFuture;
use hcas_bag::Bag;
use hcas_msgs::RosMessage;
use hcas_ros::{Network, Publisher, RosNode, Shutdown};

use crate::messages::{with_type, Stamped, TypeVisitor};

/// How to replay.
#[derive(Debug, Clone)]
pub struct ReplayConfig {
    /// Playback speed (1 = recorded timing); > 0.
    pub rate: f64,
    /// Only these topics (recorded names); all when empty.
    pub topics: Vec<String>,
    /// `(from, to)` topic renames.
    pub remaps: Vec<(String, String)>,
    /// Replay `/clock` also when `topics` leaves it out.
    pub clock: bool,
    /// Wait this long after creating the publishers (discovery), as `ros2 bag play --delay`.
    pub delay: Duration,
    /// Before starting, wait (up to this long) until every publisher has a subscriber.
    pub wait_for_subscribers: Option<Duration>,
    pub domain_id: Option<u16>,
    pub network: Network,
    /// Also serve what is replayed to Foxglove clients, each message with its recorded
    /// log time, the server's clock following it.
    pub live: Option<Arc<hcas_live::LiveServer>>,
}

impl Default for ReplayConfig {
    fn default() -> Self {
        Self {
            rate: 1.0,
            topics: Vec::new(),
            remaps: Vec::new(),
            clock: true,
            delay: Duration::from_millis(500),
            wait_for_subscribers: None,
            domain_id: None,
            network: Network::Loopback,
            live: None,
        }
    }
}

/// What a replay published.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReplayStats {
    /// Messages per published topic (after remapping).
    pub messages: BTreeMap<String, u64>,
    /// Recorded time span replayed \[s\].
    pub span_s: f64,
    /// Stopped early by a shutdown request.
    pub interrupted: bool,
}

trait AnyPublisher: Send + Sync {
    fn publish<'a>(&'a self, cdr: &'a [u8]) -> BoxFuture<'a, Result<()>>;
    fn subscriber_count(&self, node: &hcas_ros::ros2_client::Node) -> usize;
    fn topic(&self) -> &str;
}

impl<M: RosMessage> AnyPublisher for Publisher<M> {
    fn publish<'a>(&'a self, cdr: &'a [u8]) -> BoxFuture<'a, Result<()>> {
        Box::pin(async move {
            let m: M = hcas_msgs::cdr::from_bytes(cdr).map_err(|e| {
                anyhow!(
                    "decode a {} message for {}: {e}",
                    M::TYPE_NAME,
                    self.topic()
                )
            })?;
            self.publish_async(m).await?;
            Ok(())
        })
    }

    fn subscriber_count(&self, node: &hcas_ros::ros2_client::Node) -> usize {
        self.inner().get_subscription_count(node)
    }

    fn topic(&self) -> &str {
        Publisher::topic(self)
    }
}

struct MakePublisher<'a> {
    node: &'a mut RosNode<()>,
    topic: &'a str,
    depth: usize,
    latched: bool,
}

impl TypeVisitor for MakePublisher<'_> {
    type Output = Result<Box<dyn AnyPublisher>>;
    fn visit<M: RosMessage + Stamped>(self) -> Self::Output {
        let p = self
            .node
            .publisher_with_qos::<M>(
                self.topic,
                hcas_ros::reliable_or_latched(self.depth, self.latched),
            )
            .with_context(|| format!("replay: publish on {} ({})", self.topic, M::TYPE_NAME))?;
        Ok(Box::new(p))
    }
}

/// Slowest and fastest `rate`.
pub const MIN_RATE: f64 = 0.001;
pub const MAX_RATE: f64 = 1000.0;
/// Longest time from a bag's first message to another that replay schedules \[s\]:
/// 10⁷ s, the longest run (`hcas_core::scenario::MAX_STEPS` steps of the longest
/// period, 10 s).
pub const MAX_SPAN_S: f64 = 1.0e7;

/// When a message logged `offset_ns` after the first goes out, at `rate`; `None`
/// past [`MAX_SPAN_S`] (a corrupted log time).
fn send_time(offset_ns: u64, rate: f64) -> Option<Duration> {
    let recorded_s = offset_ns as f64 * 1e-9;
    (recorded_s <= MAX_SPAN_S)
        .then(|| Duration::try_from_secs_f64(recorded_s / rate).ok())
        .flatten()
}

/// Replays `bag` (see the module docs) until its last message or `shutdown`.
pub async fn replay(bag: &Bag, cfg: &ReplayConfig, shutdown: &Shutdown) -> Result<ReplayStats> {
    if !(MIN_RATE..=MAX_RATE).contains(&cfg.rate) {
        bail!(
            "--rate {}: expected a number in [{MIN_RATE}, {MAX_RATE}]",
            cfg.rate
        );
    }
    let path = bag.path().display().to_string();
    for t in &cfg.topics {
        if bag.channel(t).is_none() {
            let known: Vec<&str> = bag.channels().iter().map(|c| c.topic.as_str()).collect();
            bail!(
                "{path}: no topic {t} in the bag (it has {})",
                known.join(", ")
            );
        }
    }
    let selected: Vec<&hcas_bag::ChannelInfo> = bag
        .channels()
        .iter()
        .filter(|c| {
            cfg.topics.is_empty()
                || cfg.topics.contains(&c.topic)
                || (cfg.clock && c.topic == "/clock")
        })
        .collect();
    let mut b = RosNode::builder("hcas_replay")
        .args(Vec::<String>::new())
        .network(cfg.network)
        .install_signals(false)
        .install_logging(false);
    if let Some(d) = cfg.domain_id {
        b = b.domain_id(d);
    }
    let mut node = b.build(|_| Ok(()))?;
    let mut pubs: BTreeMap<u16, Box<dyn AnyPublisher>> = BTreeMap::new();
    let mut live_channels: BTreeMap<u16, hcas_live::LiveChannel> = BTreeMap::new();
    for c in &selected {
        let offered = c.qos().ok().and_then(|q| q.first().copied());
        let depth = offered
            .map(|q| q.depth as usize)
            .filter(|&d| d > 0)
            .unwrap_or(10);
        let latched =
            offered.is_some_and(|q| q.durability == hcas_bag::qos::Durability::TransientLocal);
        let topic = cfg
            .remaps
            .iter()
            .find(|(from, _)| *from == c.topic)
            .map_or(c.topic.as_str(), |(_, to)| to.as_str());
        let p = with_type(
            &c.type_name,
            MakePublisher {
                node: &mut node,
                topic,
                depth,
                latched,
            },
        )
        .ok_or_else(|| {
            anyhow!(
                "{path}: topic {} has type {}, which replay cannot publish",
                c.topic,
                c.type_name
            )
        })??;
        pubs.insert(c.id, p);
        if let Some(live) = &cfg.live {
            let ch = live.add_channel(
                topic,
                &c.type_name,
                &c.definition,
                crate::messages::recorded_on_change(&c.type_name),
            )?;
            live_channels.insert(c.id, ch);
        }
    }
    if let Some(limit) = cfg.wait_for_subscribers {
        let deadline = tokio::time::Instant::now() + limit;
        while pubs.values().any(|p| p.subscriber_count(node.node()) == 0) {
            if tokio::time::Instant::now() >= deadline {
                let missing: Vec<&str> = pubs
                    .values()
                    .filter(|p| p.subscriber_count(node.node()) == 0)
                    .map(|p| p.topic())
                    .collect();
                bail!(
                    "replay: no subscriber on {} within {limit:?}",
                    missing.join(", ")
                );
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }
    tokio::time::sleep(cfg.delay).await;
    let topics: Vec<&str> = selected.iter().map(|c| c.topic.as_str()).collect();
    let mut stats = ReplayStats::default();
    let start = tokio::time::Instant::now();
    let mut first: Option<u64> = None;
    let mut last = 0u64;
    for m in bag.messages(Some(&topics))? {
        let m = m?;
        let t0 = *first.get_or_insert(m.log_time_ns);
        let offset = m.log_time_ns.saturating_sub(t0);
        last = offset;
        let at = send_time(offset, cfg.rate)
            .and_then(|d| start.checked_add(d))
            .ok_or_else(|| {
                anyhow!(
                    "{path}: message {} on {} was logged {} s after the first, more than \
                     {MAX_SPAN_S} s: not a run's timing",
                    m.sequence,
                    m.channel.topic,
                    offset as f64 * 1e-9
                )
            })?;
        tokio::select! {
            _ = tokio::time::sleep_until(at) => {}
            _ = shutdown.wait() => { stats.interrupted = true; break; }
        }
        let p = &pubs[&m.channel.id];
        p.publish(&m.data)
            .await
            .with_context(|| format!("{path}: message {} on {}", m.sequence, m.channel.topic))?;
        if let (Some(live), Some(ch)) = (&cfg.live, live_channels.get(&m.channel.id)) {
            live.log(ch, &m.data, m.log_time_ns);
            live.set_time(m.log_time_ns);
        }
        *stats.messages.entry(p.topic().to_string()).or_default() += 1;
    }
    stats.span_s = last as f64 * 1e-9;
    // Let reliable writers deliver the last samples.
    tokio::time::sleep(Duration::from_millis(300)).await;
    drop(pubs);
    node.shutdown().await;
    Ok(stats)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn send_times_scale_and_a_corrupted_log_time_is_refused() {
        assert_eq!(send_time(2_000_000_000, 2.0), Some(Duration::from_secs(1)));
        // The longest span at the slowest rate still schedules.
        assert!(send_time(10_000_000_000_000_000, MIN_RATE).is_some());
        // A log time at u64::MAX ns (584 years) overflowed Duration::from_secs_f64.
        assert_eq!(send_time(u64::MAX, MIN_RATE), None);
    }
}
