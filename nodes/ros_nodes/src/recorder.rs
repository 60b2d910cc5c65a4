//! The recorder behind `hcas launch`: a ROS 2 node `/hcas_recorder` that subscribes to
//! every topic of a run and writes each message into an MCAP bag ([`hcas_bag`]), like
//! `ros2 bag record` with a known topic list.
//!
//! - **Topics**: [`fleet_topics`] of the scenario's fleet (those its
//!   [`crate::topic_filter::TopicFilter`] keeps): `/clock`, `/world/truth`,
//!   `/viz`, `/fleet/intent` and per UAV `state`, `detections`, `reference_path`,
//!   `reference_revision`, `cmd/track`, `conflicts`, `cmd/dmpc`, `cmd/reactive`,
//!   `cmd`; last `/diagnostics` (what each node rejected, [`crate::diagnostics`]).
//! - **QoS**: the readers are reliable, volatile, keep-last like the nodes' (see
//!   [`crate::topics`]; transient-local for `reference_path`), with a deeper reader cache ([`READER_DEPTH`]) so that a
//!   recorder busy compressing a chunk never loses a sample; the channel metadata
//!   `offered_qos_profiles` carries the publishers' QoS (the nodes' depth; `/clock`
//!   as [`hcas_ros::clock::clock_publisher_qos`]).
//! - **Bytes**: each message is re-encoded with [`hcas_msgs::cdr::to_bytes`], which
//!   gives the publisher's CDR byte for byte (plain CDR, little endian).
//! - **Once per change**: `reference_path` is written once per revision of each
//!   publisher ([`Stamped::RECORDED_ON_CHANGE`]; so are the repeats of a resend, and
//!   of planners that published it every step); replays repeat it for the steps it
//!   stayed in force.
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
//! - **End** (the shutdown race): a node's reliable writer repairs a lost sample only
//!   while its process lives, so the run may not end before the recorder has every
//!   sample. With a handshake the simulator, after its final state (step N), publishes
//!   that step's sim time on [`topics::RECORDING`]; once every publisher of every
//!   recorded per-step topic has delivered a message stamped at least that
//!   ([`Stamped`]; reliable readers deliver each writer's samples in order, so
//!   nothing before it is missing), the recorder answers with the same stamp on [`topics::RECORDED`], and
//!   only then does the simulator exit and the launcher stop the other nodes.
//! - **Stop**: [`Recorder::finish`] keeps receiving until the topics are quiet
//!   ([`QUIET`]) and finishes the file (summary, indexes, footer); a topic that had not
//!   reached an announced end is logged by name.
//! - **Live** ([`RecorderConfig::live`]): every message is also served to Foxglove
//!   clients ([`hcas_live`]), with its sim time as log time and the newest sim time as
//!   the server's clock; topics with [`RecordTopic::in_bag`] `false` are served but
//!   not written (`/viz`, left out of the bag by default), and with
//!   [`BagTarget::None`] the recorder writes no bag at all.

use std::collections::HashMap;
use std::hash::Hash;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use anyhow::{anyhow, Context, Result};
use hcas_bag::{BagOptions, BagSummary, BagWriter, QosDescription, RunInfo};
use hcas_msgs::builtin_interfaces::msg::Time;
use hcas_msgs::diagnostic_msgs::msg::DiagnosticArray;
use hcas_msgs::std_msgs::msg::Header;
use hcas_msgs::RosMessage;
use hcas_ros::ros2_client::Gid;
use hcas_ros::{Network, Publisher, RosNode, Subscription};
use tokio::sync::{mpsc, watch};
use tokio::task::JoinHandle;

use crate::host::OutputSpec;
use crate::messages::{time_ns, with_type, Stamped, TypeVisitor};
use crate::topics::{self, uav_topic};
use crate::NodeKind;

/// Reader cache depth of every recorded topic.
pub const READER_DEPTH: usize = 1000;
/// How long the recorder waits after every topic has a publisher before it
/// subscribes the last topic (discovery of the readers by every writer).
pub const SETTLE: Duration = Duration::from_millis(500);
/// Stopping: the recorder finishes once no message has come for this long …
pub const QUIET: Duration = Duration::from_millis(500);
/// … or this long after the stop request at the latest.
pub const DRAIN_MAX: Duration = Duration::from_secs(5);

/// The newest sim time each publisher of each recorded topic has delivered: what the
/// end handshake checks (see the module docs). `P` identifies a publisher (its GID).
#[derive(Debug)]
struct Delivered<P> {
    newest: Vec<HashMap<P, i64>>,
}

impl<P: Hash + Eq> Delivered<P> {
    fn new(topics: usize) -> Self {
        Self {
            newest: (0..topics).map(|_| HashMap::new()).collect(),
        }
    }

    /// A message of `topic` from `publisher` stamped `stamp_ns` arrived.
    fn record(&mut self, topic: usize, publisher: P, stamp_ns: Option<i64>) {
        if let Some(t) = stamp_ns {
            let newest = self.newest[topic].entry(publisher).or_insert(t);
            *newest = (*newest).max(t);
        }
    }

    /// The topics on which fewer publishers than `publishers[topic]` (those matched
    /// now) have delivered a message stamped `end_ns` or later.
    fn behind(&self, end_ns: i64, publishers: &[usize]) -> Vec<usize> {
        (0..self.newest.len())
            .filter(|&i| self.newest[i].values().filter(|&&t| t >= end_ns).count() < publishers[i])
            .collect()
    }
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
    /// Its publishers publish every step, so the end handshake waits for the run's
    /// last step on it (not so `/diagnostics`, published when counts change, nor
    /// `reference_path`, published when the path changes).
    pub per_step: bool,
    /// Written to the bag; `false`: only served live.
    pub in_bag: bool,
}

impl RecordTopic {
    /// Output `o` on `topic`, in a fleet of `fleet_len` UAVs.
    fn declared(topic: String, o: &OutputSpec, fleet_len: usize) -> Self {
        let depth = o.depth.of(fleet_len) as u64;
        Self {
            topic,
            type_name: o.type_name,
            offered: if o.latched {
                QosDescription::transient_local(depth)
            } else {
                QosDescription::reliable(depth)
            },
            per_step: !o.latched,
            in_bag: true,
        }
    }

    /// Whether its publishers are transient-local (published when it changes): the
    /// recorder's reader is too, so it gets the message in force however late it
    /// matched.
    fn latched(&self) -> bool {
        self.offered.durability == hcas_bag::qos::Durability::TransientLocal
    }

    /// `/diagnostics`, which every node publishes ([`crate::diagnostics`]).
    pub fn diagnostics() -> Self {
        Self {
            topic: crate::diagnostics::TOPIC.to_string(),
            type_name: <DiagnosticArray as RosMessage>::TYPE_NAME,
            offered: QosDescription::reliable(topics::DEPTH as u64),
            per_step: false,
            in_bag: true,
        }
    }
}

/// Every topic of a run of the fleet `uav_ids` (in that order), from the nodes'
/// declarations: first the fleet-wide ones (the simulator's `/world/truth`, `/clock`,
/// `/viz`, then `/fleet/intent`), then per UAV the simulator's `state` and
/// `detections` and each per-UAV node's outputs, in the chain's order.
pub fn fleet_topics(uav_ids: &[u32]) -> Vec<RecordTopic> {
    let n = uav_ids.len();
    let outputs: Vec<&OutputSpec> = crate::sensing_sim::OUTPUTS
        .iter()
        .chain(
            NodeKind::PER_UAV
                .iter()
                .filter_map(|k| k.spec())
                .flat_map(|s| s.outputs.iter()),
        )
        .collect();
    let (fleet_wide, per_uav): (Vec<&OutputSpec>, Vec<&OutputSpec>) =
        outputs.into_iter().partition(|o| o.topic.starts_with('/'));
    let mut t: Vec<RecordTopic> = fleet_wide
        .iter()
        .map(|o| RecordTopic::declared(o.topic.to_string(), o, n))
        .collect();
    for &id in uav_ids {
        t.extend(
            per_uav
                .iter()
                .map(|o| RecordTopic::declared(uav_topic(id, o.topic), o, n)),
        );
    }
    t.push(RecordTopic::diagnostics());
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
    /// No bag: the recorder only serves the run live ([`RecorderConfig::live`]).
    None,
}

/// The topics of the handshake with the simulator (`std_msgs/Header`, the sim time in
/// `stamp`).
#[derive(Debug, Clone, PartialEq)]
pub struct Handshake {
    /// Subscribed once every recorded topic has a publisher: the simulator's start
    /// signal; the simulator then announces the run's end on it.
    pub recording: String,
    /// The recorder's answer to the end: every topic has reached it.
    pub recorded: String,
}

impl Default for Handshake {
    /// [`topics::RECORDING`] and [`topics::RECORDED`].
    fn default() -> Self {
        Self {
            recording: topics::RECORDING.to_string(),
            recorded: topics::RECORDED.to_string(),
        }
    }
}

/// What to record.
#[derive(Debug, Clone)]
pub struct RecorderConfig {
    pub target: BagTarget,
    /// Written first as the `hcas_run` metadata record.
    pub run_info: Option<RunInfo>,
    pub topics: Vec<RecordTopic>,
    /// The handshake with the simulator (see the module docs); `None` records
    /// whatever comes until [`Recorder::finish`].
    pub handshake: Option<Handshake>,
    pub domain_id: Option<u16>,
    pub network: Network,
    /// Longest wait for the topics' publishers before subscribing `handshake`.
    pub wait_timeout: Duration,
    pub options: BagOptions,
    /// Also serve every topic to Foxglove clients.
    pub live: Option<Arc<hcas_live::LiveServer>>,
}

impl RecorderConfig {
    /// The recorder of a run of the fleet `uav_ids`: every topic, then the handshake.
    pub fn fleet(target: BagTarget, run_info: RunInfo, uav_ids: &[u32]) -> Self {
        Self {
            target,
            run_info: Some(run_info),
            topics: fleet_topics(uav_ids),
            handshake: Some(Handshake::default()),
            domain_id: None,
            network: Network::Loopback,
            wait_timeout: Duration::from_secs(60),
            options: BagOptions::default(),
            live: None,
        }
    }
}

/// A received message, encoded.
struct Received {
    topic: usize,
    /// `None`: a [`Stamped::RECORDED_ON_CHANGE`] message of the revision its publisher
    /// sent last, not written again (it still counts as delivered).
    cdr: Option<Vec<u8>>,
    log_ns: u64,
    publish_ns: u64,
    publisher: Gid,
    /// Its sim time ([`Stamped`], [`time_ns`]).
    stamp_ns: Option<i64>,
}

/// A subscription of any type.
trait AnySubscription: Send + Sync {
    fn publisher_count(&self, node: &hcas_ros::ros2_client::Node) -> usize;
    /// Resolves once a publisher is matched ([`hcas_ros::until_matched`]).
    fn wait_publisher<'a>(
        &'a self,
        node: &'a hcas_ros::ros2_client::Node,
    ) -> futures::future::BoxFuture<'a, ()>;
    fn forward(&self, index: usize, tx: mpsc::UnboundedSender<Received>) -> JoinHandle<()>;
}

impl<M: RosMessage + Stamped> AnySubscription for Arc<Subscription<M>> {
    fn publisher_count(&self, node: &hcas_ros::ros2_client::Node) -> usize {
        self.inner().get_publisher_count(node)
    }

    fn wait_publisher<'a>(
        &'a self,
        node: &'a hcas_ros::ros2_client::Node,
    ) -> futures::future::BoxFuture<'a, ()> {
        Box::pin(hcas_ros::until_matched(
            self.inner().wait_for_publisher(node),
            || self.discovered_publishers(node),
            || self.inner().get_publisher_count(node),
            1,
        ))
    }

    fn forward(&self, index: usize, tx: mpsc::UnboundedSender<Received>) -> JoinHandle<()> {
        let sub = Arc::clone(self);
        tokio::spawn(async move {
            let mut unreadable = 0u64;
            // Of a type recorded on change: the last revision written, by publisher.
            let mut revisions: HashMap<Gid, u32> = HashMap::new();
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
                        let unchanged = M::RECORDED_ON_CHANGE
                            && m.revision().is_some_and(|r| {
                                revisions.insert(info.publisher_gid(), r) == Some(r)
                            });
                        let cdr = if unchanged {
                            Ok(None)
                        } else {
                            hcas_msgs::cdr::to_bytes(&m).map(Some)
                        };
                        match cdr {
                            Ok(cdr) => {
                                if tx
                                    .send(Received {
                                        topic: index,
                                        cdr,
                                        log_ns,
                                        publish_ns,
                                        publisher: info.publisher_gid(),
                                        stamp_ns: m.stamp().map(time_ns),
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
                        // Warned at the 1st, 10th, 100th, … (a flood of bad samples
                        // must not flood the log).
                        unreadable = unreadable.saturating_add(1);
                        if crate::boundary::warning_due(unreadable) {
                            tracing::warn!("recorder: {e} ({unreadable} unreadable so far)");
                        }
                    }
                }
            }
        })
    }
}

struct Subscribe<'a> {
    node: &'a mut RosNode<()>,
    topic: &'a str,
    latched: bool,
}

impl TypeVisitor for Subscribe<'_> {
    type Output = Result<Box<dyn AnySubscription>>;
    fn visit<M: RosMessage + Stamped>(self) -> Self::Output {
        let sub = self
            .node
            .subscription_with_qos::<M>(
                self.topic,
                hcas_ros::reliable_or_latched(READER_DEPTH, self.latched),
            )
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
    path: Option<PathBuf>,
    stop: watch::Sender<bool>,
    ready: watch::Receiver<bool>,
    task: JoinHandle<Result<Option<BagSummary>>>,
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
            } => Some(BagWriter::create_in(dir, scenario, *seed, cfg.options)?),
            BagTarget::File(p) => Some(BagWriter::create(p, cfg.options)?),
            BagTarget::None => None,
        };
        if let (Some(bag), Some(info)) = (bag.as_mut(), &cfg.run_info) {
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
        let path = bag.as_ref().map(|b| b.path().to_path_buf());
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

    /// The bag being written (`None` with [`BagTarget::None`]).
    pub fn path(&self) -> Option<&Path> {
        self.path.as_deref()
    }

    /// What the recorder is, for its errors: its bag or its live server.
    fn what(&self) -> String {
        match &self.path {
            Some(p) => format!("the recorder of {}", p.display()),
            None => "the live recorder".to_string(),
        }
    }

    /// Waits until every topic and the handshake are subscribed. An error if the
    /// recorder stopped first.
    pub async fn ready(&mut self) -> Result<()> {
        let what = self.what();
        self.ready
            .wait_for(|r| *r)
            .await
            .map(|_| ())
            .map_err(|_| anyhow!("{what} stopped before it was ready"))
    }

    /// Whether the recording task has ended (by an error).
    pub fn is_finished(&self) -> bool {
        self.task.is_finished()
    }

    /// Receives what is still coming (until quiet), finishes the file and returns its
    /// summary (`None` without a bag).
    pub async fn finish(self) -> Result<Option<BagSummary>> {
        let _ = self.stop.send(true);
        let what = self.what();
        self.task.await.map_err(|e| anyhow!("{what} failed: {e}"))?
    }
}

struct Probe;
impl TypeVisitor for Probe {
    type Output = ();
    fn visit<M: RosMessage + Stamped>(self) {}
}

async fn record(
    mut node: RosNode<()>,
    mut bag: Option<BagWriter>,
    cfg: RecorderConfig,
    mut stop: watch::Receiver<bool>,
    ready: watch::Sender<bool>,
) -> Result<Option<BagSummary>> {
    // Channels in the order of `topics`, so the file lists them that way.
    let mut channels = Vec::with_capacity(cfg.topics.len());
    let mut live_channels = Vec::with_capacity(cfg.topics.len());
    for t in &cfg.topics {
        let def = hcas_bag::known_type(t.type_name)
            .ok_or_else(|| anyhow!("recorder: no schema for {} ({})", t.type_name, t.topic))?
            .definition;
        channels.push(match bag.as_mut() {
            Some(b) if t.in_bag => Some(b.add_channel(&t.topic, t.type_name, def, &t.offered)?),
            _ => None,
        });
        live_channels.push(match &cfg.live {
            Some(l) => Some(l.add_channel(
                &t.topic,
                t.type_name,
                def,
                crate::messages::recorded_on_change(t.type_name),
            )?),
            None => None,
        });
    }
    // The newest sim time delivered (the live server's clock).
    let mut live_now: u64 = 0;
    let (tx, mut rx) = mpsc::unbounded_channel::<Received>();
    let mut subs: Vec<(usize, Box<dyn AnySubscription>)> = Vec::new();
    let mut tasks = Vec::new();
    for (i, t) in cfg.topics.iter().enumerate() {
        let s = with_type(
            t.type_name,
            Subscribe {
                node: &mut node,
                topic: &t.topic,
                latched: t.latched(),
            },
        )
        .expect("probed")?;
        tasks.push(s.forward(i, tx.clone()));
        subs.push((i, s));
    }
    let mut flush = tokio::time::interval(Duration::from_millis(250));
    let mut delivered = Delivered::<Gid>::new(cfg.topics.len());
    let mut write =
        |bag: &mut Option<BagWriter>, delivered: &mut Delivered<Gid>, r: Received| -> Result<()> {
            delivered.record(r.topic, r.publisher, r.stamp_ns);
            let Some(cdr) = &r.cdr else { return Ok(()) };
            if let (Some(bag), Some(c)) = (bag.as_mut(), channels[r.topic]) {
                bag.write_raw(c, r.log_ns, r.publish_ns, cdr)?;
            }
            if let (Some(live), Some(c)) = (&cfg.live, &live_channels[r.topic]) {
                let sim_ns = r
                    .stamp_ns
                    .map_or(live_now, |t| u64::try_from(t).unwrap_or(0));
                live.log(c, cdr, sim_ns);
                if sim_ns > live_now {
                    live_now = sim_ns;
                    live.set_time(sim_ns);
                }
            }
            Ok(())
        };
    // The answer to the simulator's end (created first, so that it is matched by then).
    let recorded: Option<Publisher<Header>> = match &cfg.handshake {
        Some(h) => Some(
            node.publisher::<Header>(&h.recorded, 1)
                .with_context(|| format!("recorder: publish {}", h.recorded))?,
        ),
        None => None,
    };
    // The end the simulator announced.
    let mut end: Option<Time> = None;
    // Of the topics the end handshake waits on (0: not waited on).
    let publishers = |subs: &[(usize, Box<dyn AnySubscription>)], node: &RosNode<()>| {
        subs.iter()
            .map(|(i, s)| {
                if cfg.topics[*i].per_step {
                    s.publisher_count(node.node())
                } else {
                    0
                }
            })
            .collect::<Vec<_>>()
    };
    let stopped = 'run: {
        let mut handshake = None;
        if let Some(h) = &cfg.handshake {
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
                        r = rx.recv() => if let Some(r) = r { write(&mut bag, &mut delivered, r)? },
                        _ = flush.tick() => flush_if_due(&mut bag)?,
                    }
                }
            }
            let settle = tokio::time::sleep(SETTLE);
            tokio::pin!(settle);
            loop {
                tokio::select! {
                    _ = stop.wait_for(|s| *s) => break 'run true,
                    r = rx.recv() => if let Some(r) = r { write(&mut bag, &mut delivered, r)? },
                    _ = flush.tick() => flush_if_due(&mut bag)?,
                    _ = &mut settle => break,
                }
            }
            handshake = Some(
                node.subscription::<Header>(&h.recording, 1)
                    .with_context(|| format!("recorder: subscribe to {}", h.recording))?,
            );
        }
        let _ = ready.send(true);
        loop {
            tokio::select! {
                _ = stop.wait_for(|s| *s) => break 'run true,
                r = rx.recv() => if let Some(r) = r {
                    match &end {
                        None => write(&mut bag, &mut delivered, r)?,
                        // After the end is announced: answer once this message completes it.
                        Some(e) => {
                            let counts = publishers(&subs, &node);
                            let was_behind = !delivered.behind(time_ns(e), &counts).is_empty();
                            write(&mut bag, &mut delivered, r)?;
                            if was_behind {
                                answer(recorded.as_ref(), &delivered, Some(e), &counts)?;
                            }
                        }
                    }
                },
                h = next_header(handshake.as_ref()) => {
                    end = Some(h?.stamp);
                    answer(recorded.as_ref(), &delivered, end.as_ref(), &publishers(&subs, &node))?;
                }
                _ = flush.tick() => flush_if_due(&mut bag)?,
            }
        }
    };
    debug_assert!(stopped);
    // Drain: what is still on its way.
    let deadline = tokio::time::Instant::now() + DRAIN_MAX;
    loop {
        tokio::select! {
            r = rx.recv() => match r { Some(r) => write(&mut bag, &mut delivered, r)?, None => break },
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
    while let Ok(r) = rx.try_recv() {
        write(&mut bag, &mut delivered, r)?;
    }
    if let Some(e) = &end {
        let late: Vec<&str> = delivered
            .behind(time_ns(e), &publishers(&subs, &node))
            .into_iter()
            .map(|i| cfg.topics[i].topic.as_str())
            .collect();
        if !late.is_empty() {
            tracing::warn!(
                "recorder: {} did not reach the run's end ({} s sim time) before the recording stopped",
                late.join(", "),
                time_ns(e) as f64 * 1e-9
            );
        }
    }
    drop(subs);
    let summary = bag.map(BagWriter::finish).transpose()?;
    node.shutdown().await;
    Ok(summary)
}

fn flush_if_due(bag: &mut Option<BagWriter>) -> Result<()> {
    if let Some(b) = bag {
        b.flush_if_due()?;
    }
    Ok(())
}

/// Answers the simulator's `end` on `recorded` if every topic has reached it
/// (`publishers`: the matched publishers of each topic).
fn answer(
    recorded: Option<&Publisher<Header>>,
    delivered: &Delivered<Gid>,
    end: Option<&Time>,
    publishers: &[usize],
) -> Result<()> {
    if let (Some(end), Some(p)) = (end, recorded) {
        if delivered.behind(time_ns(end), publishers).is_empty() {
            p.publish(Header {
                stamp: end.clone(),
                frame_id: String::new(),
            })?;
        }
    }
    Ok(())
}

/// The next message on the handshake topic; never resolves without one. Cancel-safe.
async fn next_header(sub: Option<&Subscription<Header>>) -> Result<Header> {
    match sub {
        Some(s) => Ok(s.recv().await?),
        None => std::future::pending().await,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hcas_msgs::visualization_msgs::msg::{Marker, MarkerArray};

    fn t(sec: i32, nanosec: u32) -> Time {
        Time { sec, nanosec }
    }

    #[test]
    fn times_order_as_nanoseconds() {
        assert_eq!(time_ns(&t(0, 0)), 0);
        assert_eq!(time_ns(&t(19, 900_000_000)), 19_900_000_000);
        assert!(time_ns(&t(20, 0)) > time_ns(&t(19, 999_999_999)));
        assert_eq!(
            time_ns(&t(i32::MAX, 999_999_999)),
            2_147_483_647_999_999_999
        );
    }

    #[test]
    fn the_stamp_of_each_recorded_type() {
        let mut state = hcas_msgs::msg::UavState::default();
        state.header.stamp = t(3, 100_000_000);
        assert_eq!(state.stamp(), Some(&t(3, 100_000_000)));
        let clock = hcas_msgs::rosgraph_msgs::msg::Clock { clock: t(7, 5) };
        assert_eq!(clock.stamp(), Some(&t(7, 5)));
        let mut marker = Marker::default();
        marker.header.stamp = t(2, 0);
        let viz = MarkerArray {
            markers: vec![marker, Marker::default()],
        };
        assert_eq!(viz.stamp(), Some(&t(2, 0)));
        assert_eq!(MarkerArray::default().stamp(), None);
    }

    #[test]
    fn a_topic_is_behind_until_each_matched_publisher_reaches_the_end() {
        // Topic 0 has one publisher, topic 1 two (like /fleet/intent), topic 2 none.
        let publishers = [1, 2, 0];
        let mut d = Delivered::<u32>::new(3);
        let end = 20_000_000_000;
        assert_eq!(d.behind(end, &publishers), vec![0, 1]);
        d.record(0, 7, Some(19_900_000_000));
        d.record(1, 8, Some(end));
        assert_eq!(
            d.behind(end, &publishers),
            vec![0, 1],
            "one of two publishers"
        );
        d.record(0, 7, Some(end));
        // An older sample arriving late does not lower the newest.
        d.record(0, 7, Some(1_000_000_000));
        d.record(1, 9, Some(end + 1));
        // A message without a stamp counts for nothing.
        d.record(2, 3, None);
        assert!(d.behind(end, &publishers).is_empty());
        // A publisher matched later (a second one on topic 0) is waited for too.
        assert_eq!(d.behind(end, &[2, 2, 0]), vec![0]);
    }
}
