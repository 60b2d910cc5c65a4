//! The recorder behind `hcas launch`: a ROS 2 node `/hcas_recorder` that subscribes to
//! every topic of a run and writes each message into an MCAP bag ([`hcas_bag`]), like
//! `ros2 bag record` with a known topic list.
//!
//! - **Topics**: [`fleet_topics`] of the scenario's fleet: `/clock`, `/world/truth`,
//!   `/viz`, `/fleet/intent` and per UAV `state`, `detections`, `reference_path`,
//!   `cmd/track`, `conflicts`, `cmd/dmpc`, `cmd/reactive`, `cmd`.
//! - **QoS**: the readers are reliable, volatile, keep-last like the nodes' (see
//!   [`crate::topics`]), with a deeper reader cache ([`READER_DEPTH`]) so that a
//!   recorder busy compressing a chunk never loses a sample; the channel metadata
//!   `offered_qos_profiles` carries the publishers' QoS (the nodes' depth; `/clock`
//!   as [`hcas_ros::clock::clock_publisher_qos`]).
//! - **Bytes**: each message is re-encoded with [`hcas_msgs::cdr::to_bytes`], which
//!   gives the publisher's CDR byte for byte (plain CDR, little endian).
//! - **Times**: log time = when the recorder received it (wall clock, ns), publish
//!   time = the DDS source timestamp (the receive time when the writer sent none).
//! - **Start** (the startup race): every topic is subscribed first; once each has a
//!   matched publisher (every node is up) and [`SETTLE`] more has passed (the writers
//!   match the readers too), the recorder subscribes the `handshake` topic
//!   ([`topics::RECORDING`]). With `stepping.wait_for_recorder` the simulator waits
//!   for that subscriber before step 0, so the bag starts at step 0. A topic with no
//!   publisher after `wait_timeout` is reported and recording starts anyway.
//! - **Flushing**: [`hcas_bag::BagWriter::flush_if_due`] every 250 ms, so a chunk
//!   reaches the file at least once a second: a recorder killed with SIGKILL loses
//!   at most the last second ([`hcas_bag::Bag::recover`] reads the rest).
//! - **Stop**: [`Recorder::finish`] keeps receiving until the topics are quiet
//!   ([`QUIET`]) and finishes the file (summary, indexes, footer).

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use anyhow::{anyhow, Context, Result};
use hcas_bag::{BagOptions, BagSummary, BagWriter, QosDescription, RunInfo};
use hcas_msgs::RosMessage;
use hcas_ros::{Network, RosNode, Subscription};
use tokio::sync::{mpsc, watch};
use tokio::task::JoinHandle;

use crate::topics::{self, intent_depth, uav_topic, DEPTH, VIZ_DEPTH};

/// Reader cache depth of every recorded topic.
pub const READER_DEPTH: usize = 1000;
/// How long the recorder waits after every topic has a publisher before it
/// subscribes the last topic (discovery of the readers by every writer).
pub const SETTLE: Duration = Duration::from_millis(500);
/// Stopping: the recorder finishes once no message has come for this long …
pub const QUIET: Duration = Duration::from_millis(500);
/// … or this long after the stop request at the latest.
pub const DRAIN_MAX: Duration = Duration::from_secs(5);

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
        msg::HeadingRateCommand,
        msg::ConflictStatus,
        msg::Intent,
        hcas_msgs::visualization_msgs::msg::MarkerArray
    );
    None
}

/// A generic action over a message type (see [`with_type`]).
pub trait TypeVisitor {
    type Output;
    fn visit<M: RosMessage>(self) -> Self::Output;
}

/// One topic to record.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordTopic {
    /// Fully qualified topic name.
    pub topic: String,
    /// `pkg/msg/Type`.
    pub type_name: &'static str,
    /// The QoS its publishers offer (the channel's `offered_qos_profiles`).
    pub offered: QosDescription,
}

impl RecordTopic {
    fn of<M: RosMessage>(topic: impl Into<String>, depth: usize) -> Self {
        Self {
            topic: topic.into(),
            type_name: M::TYPE_NAME,
            offered: QosDescription::reliable(depth as u64),
        }
    }
}

/// Every topic of a run of the fleet `uav_ids` (in that order), `/world/truth` first.
pub fn fleet_topics(uav_ids: &[u32]) -> Vec<RecordTopic> {
    use hcas_msgs::msg;
    let mut t = vec![
        RecordTopic::of::<msg::ObstacleArray>(topics::WORLD_TRUTH, DEPTH),
        // ClockPublisher: reliable, keep-last 1 (hcas_ros::clock::clock_publisher_qos).
        RecordTopic::of::<hcas_msgs::rosgraph_msgs::msg::Clock>("/clock", 1),
        RecordTopic::of::<hcas_msgs::visualization_msgs::msg::MarkerArray>(topics::VIZ, VIZ_DEPTH),
        RecordTopic::of::<msg::Intent>(topics::FLEET_INTENT, intent_depth(uav_ids.len())),
    ];
    for &id in uav_ids {
        t.push(RecordTopic::of::<msg::UavState>(
            uav_topic(id, topics::STATE),
            DEPTH,
        ));
        t.push(RecordTopic::of::<msg::ObstacleArray>(
            uav_topic(id, topics::DETECTIONS),
            DEPTH,
        ));
        t.push(RecordTopic::of::<msg::ReferencePath>(
            uav_topic(id, topics::REFERENCE_PATH),
            DEPTH,
        ));
        t.push(RecordTopic::of::<msg::HeadingRateCommand>(
            uav_topic(id, topics::CMD_TRACK),
            DEPTH,
        ));
        t.push(RecordTopic::of::<msg::ConflictStatus>(
            uav_topic(id, topics::CONFLICTS),
            DEPTH,
        ));
        t.push(RecordTopic::of::<msg::HeadingRateCommand>(
            uav_topic(id, topics::CMD_DMPC),
            DEPTH,
        ));
        t.push(RecordTopic::of::<msg::HeadingRateCommand>(
            uav_topic(id, topics::CMD_REACTIVE),
            DEPTH,
        ));
        t.push(RecordTopic::of::<msg::HeadingRateCommand>(
            uav_topic(id, topics::CMD),
            DEPTH,
        ));
    }
    t
}

/// Where the bag goes.
#[derive(Debug, Clone)]
pub enum BagTarget {
    /// `<dir>/<scenario>-<seed>-<UTC>.mcap` ([`hcas_bag::bag_file_name`]).
    Dir {
        dir: PathBuf,
        scenario: String,
        seed: u64,
    },
    /// This file (created or truncated).
    File(PathBuf),
}

/// What to record.
#[derive(Debug, Clone)]
pub struct RecorderConfig {
    pub target: BagTarget,
    /// Written first as the `hcas_run` metadata record.
    pub run_info: Option<RunInfo>,
    pub topics: Vec<RecordTopic>,
    /// Subscribed (as `std_msgs/Header`; nothing is published on it) once every
    /// recorded topic has a publisher: the simulator's start signal
    /// ([`topics::RECORDING`]).
    pub handshake: Option<String>,
    pub domain_id: Option<u16>,
    pub network: Network,
    /// Longest wait for the topics' publishers before subscribing `handshake`.
    pub wait_timeout: Duration,
    pub options: BagOptions,
}

impl RecorderConfig {
    /// The recorder of a run of the fleet `uav_ids`: every topic, then the handshake.
    pub fn fleet(target: BagTarget, run_info: RunInfo, uav_ids: &[u32]) -> Self {
        Self {
            target,
            run_info: Some(run_info),
            topics: fleet_topics(uav_ids),
            handshake: Some(topics::RECORDING.to_string()),
            domain_id: None,
            network: Network::Loopback,
            wait_timeout: Duration::from_secs(60),
            options: BagOptions::default(),
        }
    }
}

/// A received message, encoded.
struct Received {
    topic: usize,
    cdr: Vec<u8>,
    log_ns: u64,
    publish_ns: u64,
}

/// A subscription of any type.
trait AnySubscription: Send + Sync {
    fn publisher_count(&self, node: &hcas_ros::ros2_client::Node) -> usize;
    /// Resolves once a publisher is matched (ros2-client's match events; no polling).
    fn wait_publisher<'a>(
        &'a self,
        node: &'a hcas_ros::ros2_client::Node,
    ) -> futures::future::BoxFuture<'a, ()>;
    fn forward(&self, index: usize, tx: mpsc::UnboundedSender<Received>) -> JoinHandle<()>;
}

impl<M: RosMessage> AnySubscription for Arc<Subscription<M>> {
    fn publisher_count(&self, node: &hcas_ros::ros2_client::Node) -> usize {
        self.inner().get_publisher_count(node)
    }

    fn wait_publisher<'a>(
        &'a self,
        node: &'a hcas_ros::ros2_client::Node,
    ) -> futures::future::BoxFuture<'a, ()> {
        Box::pin(self.inner().wait_for_publisher(node))
    }

    fn forward(&self, index: usize, tx: mpsc::UnboundedSender<Received>) -> JoinHandle<()> {
        let sub = Arc::clone(self);
        tokio::spawn(async move {
            loop {
                match sub.recv_with_info().await {
                    Ok((m, info)) => {
                        let now = wall_ns();
                        let log_ns = info
                            .received_timestamp()
                            .map(|t| t.to_nanos())
                            .filter(|&t| t > 0)
                            .map_or(now, |t| t as u64);
                        let publish_ns = info
                            .source_timestamp()
                            .map(|t| t.to_nanos())
                            .filter(|&t| t > 0)
                            .map_or(log_ns, |t| t as u64);
                        match hcas_msgs::cdr::to_bytes(&m) {
                            Ok(cdr) => {
                                if tx
                                    .send(Received {
                                        topic: index,
                                        cdr,
                                        log_ns,
                                        publish_ns,
                                    })
                                    .is_err()
                                {
                                    return;
                                }
                            }
                            Err(e) => tracing::warn!(
                                "recorder: encode {} on {}: {e}",
                                M::TYPE_NAME,
                                sub.topic()
                            ),
                        }
                    }
                    Err(e) => {
                        tracing::warn!("recorder: {e}");
                        tokio::time::sleep(Duration::from_millis(50)).await;
                    }
                }
            }
        })
    }
}

struct Subscribe<'a> {
    node: &'a mut RosNode<()>,
    topic: &'a str,
}

impl TypeVisitor for Subscribe<'_> {
    type Output = Result<Box<dyn AnySubscription>>;
    fn visit<M: RosMessage>(self) -> Self::Output {
        let sub = self
            .node
            .subscription::<M>(self.topic, READER_DEPTH)
            .with_context(|| format!("recorder: subscribe to {} ({})", self.topic, M::TYPE_NAME))?;
        Ok(Box::new(Arc::new(sub)))
    }
}

fn wall_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// A running recorder.
pub struct Recorder {
    path: PathBuf,
    stop: watch::Sender<bool>,
    ready: watch::Receiver<bool>,
    task: JoinHandle<Result<BagSummary>>,
}

impl Recorder {
    /// Creates the bag, writes the run info, starts the node and subscribes (in the
    /// background: see the module docs for the order). Must run inside a tokio runtime.
    pub fn start(cfg: RecorderConfig) -> Result<Self> {
        for t in &cfg.topics {
            if with_type(t.type_name, Probe).is_none() {
                return Err(anyhow!(
                    "recorder: topic {} has type {}, which the recorder cannot decode",
                    t.topic,
                    t.type_name
                ));
            }
        }
        let mut bag = match &cfg.target {
            BagTarget::Dir {
                dir,
                scenario,
                seed,
            } => BagWriter::create_in(dir, scenario, *seed, cfg.options)?,
            BagTarget::File(p) => BagWriter::create(p, cfg.options)?,
        };
        if let Some(info) = &cfg.run_info {
            bag.write_run_info(info)?;
        }
        let mut b = RosNode::builder("hcas_recorder")
            .args(Vec::<String>::new())
            .network(cfg.network)
            .install_signals(false)
            .install_logging(false);
        if let Some(d) = cfg.domain_id {
            b = b.domain_id(d);
        }
        let node = b.build(|_| Ok(()))?;
        let path = bag.path().to_path_buf();
        let (stop, stop_rx) = watch::channel(false);
        let (ready_tx, ready) = watch::channel(false);
        let task = tokio::spawn(record(node, bag, cfg, stop_rx, ready_tx));
        Ok(Self {
            path,
            stop,
            ready,
            task,
        })
    }

    /// The bag being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Waits until every topic and the handshake are subscribed. An error if the
    /// recorder stopped first.
    pub async fn ready(&mut self) -> Result<()> {
        self.ready.wait_for(|r| *r).await.map(|_| ()).map_err(|_| {
            anyhow!(
                "the recorder of {} stopped before it was ready",
                self.path.display()
            )
        })
    }

    /// Whether the recording task has ended (by an error).
    pub fn is_finished(&self) -> bool {
        self.task.is_finished()
    }

    /// Receives what is still coming (until quiet), finishes the file and returns its
    /// summary.
    pub async fn finish(self) -> Result<BagSummary> {
        let _ = self.stop.send(true);
        self.task
            .await
            .map_err(|e| anyhow!("the recorder of {} failed: {e}", self.path.display()))?
    }
}

struct Probe;
impl TypeVisitor for Probe {
    type Output = ();
    fn visit<M: RosMessage>(self) {}
}

async fn record(
    mut node: RosNode<()>,
    mut bag: BagWriter,
    cfg: RecorderConfig,
    mut stop: watch::Receiver<bool>,
    ready: watch::Sender<bool>,
) -> Result<BagSummary> {
    // Channels in the order of `topics`, so the file lists them that way.
    for t in &cfg.topics {
        let def = hcas_bag::known_type(t.type_name)
            .ok_or_else(|| anyhow!("recorder: no schema for {} ({})", t.type_name, t.topic))?
            .definition;
        bag.add_channel(&t.topic, t.type_name, def, &t.offered)?;
    }
    let channels: Vec<_> = cfg
        .topics
        .iter()
        .map(|t| bag.channel(&t.topic).expect("added above"))
        .collect();
    let (tx, mut rx) = mpsc::unbounded_channel::<Received>();
    let mut subs: Vec<(usize, Box<dyn AnySubscription>)> = Vec::new();
    let mut tasks = Vec::new();
    for (i, t) in cfg.topics.iter().enumerate() {
        let s = with_type(
            t.type_name,
            Subscribe {
                node: &mut node,
                topic: &t.topic,
            },
        )
        .expect("probed")?;
        tasks.push(s.forward(i, tx.clone()));
        subs.push((i, s));
    }
    let mut flush = tokio::time::interval(Duration::from_millis(250));
    let write = |bag: &mut BagWriter, r: Received| -> Result<()> {
        bag.write_raw(channels[r.topic], r.log_ns, r.publish_ns, &r.cdr)?;
        Ok(())
    };
    let stopped = 'run: {
        let mut _handshake = None;
        if let Some(handshake) = &cfg.handshake {
            // Every topic has a publisher (every node is up), then the handshake.
            {
                let all = futures::future::join_all(
                    subs.iter().map(|(_, s)| s.wait_publisher(node.node())),
                );
                tokio::pin!(all);
                let timeout = tokio::time::sleep(cfg.wait_timeout);
                tokio::pin!(timeout);
                loop {
                    tokio::select! {
                        _ = &mut all => break,
                        _ = &mut timeout => {
                            let missing: Vec<&str> = subs
                                .iter()
                                .filter(|(_, s)| s.publisher_count(node.node()) == 0)
                                .map(|(i, _)| cfg.topics[*i].topic.as_str())
                                .collect();
                            tracing::warn!(
                                "recorder: no publisher on {} after {:?}; recording anyway",
                                missing.join(", "),
                                cfg.wait_timeout
                            );
                            break;
                        }
                        _ = stop.wait_for(|s| *s) => break 'run true,
                        r = rx.recv() => if let Some(r) = r { write(&mut bag, r)? },
                        _ = flush.tick() => bag.flush_if_due()?,
                    }
                }
            }
            let settle = tokio::time::sleep(SETTLE);
            tokio::pin!(settle);
            loop {
                tokio::select! {
                    _ = stop.wait_for(|s| *s) => break 'run true,
                    r = rx.recv() => if let Some(r) = r { write(&mut bag, r)? },
                    _ = flush.tick() => bag.flush_if_due()?,
                    _ = &mut settle => break,
                }
            }
            _handshake = Some(
                node.subscription::<hcas_msgs::std_msgs::msg::Header>(handshake, 1)
                    .with_context(|| format!("recorder: subscribe to {handshake}"))?,
            );
        }
        let _ = ready.send(true);
        loop {
            tokio::select! {
                _ = stop.wait_for(|s| *s) => break 'run true,
                r = rx.recv() => if let Some(r) = r { write(&mut bag, r)? },
                _ = flush.tick() => bag.flush_if_due()?,
            }
        }
    };
    debug_assert!(stopped);
    // Drain: what is still on its way.
    let deadline = tokio::time::Instant::now() + DRAIN_MAX;
    loop {
        tokio::select! {
            r = rx.recv() => match r { Some(r) => write(&mut bag, r)?, None => break },
            _ = tokio::time::sleep(QUIET) => break,
            _ = tokio::time::sleep_until(deadline) => break,
        }
    }
    for t in &tasks {
        t.abort();
    }
    for t in tasks {
        let _ = t.await;
    }
    drop(subs);
    while let Ok(r) = rx.try_recv() {
        write(&mut bag, r)?;
    }
    let summary = bag.finish()?;
    node.shutdown().await;
    Ok(summary)
}
