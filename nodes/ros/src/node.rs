//! The node host: one ROS 2 node on its own DDS participant, set up the way every
//! hcas node binary needs it.
//!
//! [`RosNodeBuilder::build`] does, in order:
//! 1. parse the command line (`--ros-args`, see [`crate::args`]); `-r __ns:=` and
//!    `-r __node:=` replace the default namespace and name;
//! 2. install the terminal logger at `--log-level` ([`crate::logging`]) and the
//!    SIGINT/SIGTERM handlers ([`crate::shutdown`]);
//! 3. resolve, parse and check the node's parameters ([`crate::parameters`]);
//! 4. open a DDS participant on `ROS_DOMAIN_ID` (default 0), **bound to loopback**
//!    unless told otherwise (see [`Network`]);
//! 5. create the ros2-client node with every parameter declared, `use_sim_time`
//!    (default true) and the validator, and spawn its Spinner (parameter services,
//!    graph and match events) on the current tokio runtime;
//! 6. subscribe to `/clock` as `rosgraph_msgs/msg/Clock` for the node's
//!    [`SimClock`] ([`crate::clock`]).
//!
//! Topics are then created with [`RosNode::publisher`] and [`RosNode::subscription`]
//! by ROS name (`state`, `cmd/dmpc`, `/fleet/intent`, `~/debug`), expanded in the
//! node's namespace and remapped by the node's `-r` rules ([`crate::names`]), never
//! by ros2-client's own relative-name handling (which produces `rt//x` in namespace
//! `/`). Their QoS is explicit, see [`crate::topic`].
//!
//! # Shutdown order
//! RustDDS logs ERROR lines (`Cannot remove Writer …`, `Cannot notify spin task to
//! stop`) when a reader or writer outlives its participant or a Node outlives its
//! Spinner task. The host rules both out:
//! - every [`Publisher`], [`Subscription`] and [`ParamClient`] holds a clone of the
//!   participant's `Context`, dropped after its DDS entity, so entities always go
//!   first whatever order the node's code drops things in;
//! - [`RosNode::shutdown`] stops the `/clock` task, drops the ros2-client Node (which
//!   tells the Spinner to stop), waits for the Spinner to finish, and drops the
//!   Context last. Dropping a `RosNode` without calling it does the same without
//!   waiting; call it, so the participant says goodbye before the process exits.

use std::future::Future;
use std::net::Ipv4Addr;
use std::sync::Arc;
use std::time::Duration;

use hcas_core::params::ParamValue;
use hcas_msgs::builtin_interfaces::msg::Time;
use hcas_msgs::rosgraph_msgs::msg::Clock;
use hcas_msgs::RosMessage;
use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::ros2::LogLevel;
use ros2_client::{
    Context, ContextOptions, MessageTypeName, Name, Node, NodeName, NodeOptions, QosProfile,
};
use tokio::sync::watch;
use tokio::task::JoinHandle;

use crate::args::{self, parse_ros_args, RosArgs};
use crate::clock::{
    clock_publisher_qos, clock_subscription_qos, ClockPublisher, ClockTask, SimClock,
};
use crate::logging::{self, Logger};
use crate::names::{expand_name, validate_namespace, validate_node_name, Remap};
use crate::parameters::{self, to_ros_value, ParamBridge, ParamClient, ParamParser, USE_SIM_TIME};
use crate::shutdown::Shutdown;
use crate::topic::{reliable, Publisher, Subscription};
use crate::RosError;

/// Which network interfaces the DDS participant uses.
///
/// The default is [`Network::Loopback`]: discovery and data stay on this machine
/// (RustDDS binds its multicast and advertised unicast locators to 127.0.0.1, the
/// equivalent of `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`). Two hcas processes, or
/// an rclpy tool started with `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`, still find
/// each other. [`Network::All`] opts out, for a fleet spread over several hosts.
/// Without an explicit choice the environment variable `HCAS_DDS_NETWORK`
/// (`loopback` or `all`) decides, so a launcher can pass it to every node.
///
/// A Linux `lo` has no multicast by default, and RustDDS (0.15) bound to 127.0.0.1
/// then discovers nothing: SPDP goes out, but SEDP finds no locator for the remote
/// readers (checked with 26 node processes in a loopback-only namespace), so no
/// topic ever matches. The node logs an error saying so; `hcas launch` runs the
/// fleet in a private network namespace in that case, and `tests/netns.sh` gives a
/// private `lo` with multicast.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Network {
    /// Only 127.0.0.1 (the default).
    Loopback,
    /// Every interface RustDDS finds.
    All,
}

impl Network {
    /// `HCAS_DDS_NETWORK`: unset or empty → `Loopback`, `loopback`, `all`.
    pub fn from_env() -> Result<Network, RosError> {
        match std::env::var("HCAS_DDS_NETWORK")
            .ok()
            .as_deref()
            .map(str::trim)
        {
            None | Some("") | Some("loopback") => Ok(Network::Loopback),
            Some("all") => Ok(Network::All),
            Some(other) => Err(RosError::Network(other.to_string())),
        }
    }
}

/// Whether the interface holding 127.0.0.1 has multicast enabled (`None` if there is
/// no such interface). RustDDS bound to loopback needs it to discover anything
/// ([`Network`]).
pub fn loopback_multicast() -> Option<bool> {
    netdev::get_interfaces()
        .iter()
        .find(|i| i.ipv4.iter().any(|n| n.addr() == Ipv4Addr::LOCALHOST))
        .map(|i| i.is_multicast())
}

/// What is wrong when [`loopback_multicast`] is `Some(false)` in [`Network::Loopback`],
/// and the ways out.
pub const LOOPBACK_WITHOUT_MULTICAST: &str =
    "the loopback interface has no multicast, and DDS discovery over 127.0.0.1 needs it: \
     no topic will match. Enable it (as root: `ip link set lo multicast on; \
     ip route add 224.0.0.0/4 dev lo`), run inside a private network namespace \
     (`bash tests/netns.sh …`), or discover over every interface (HCAS_DDS_NETWORK=all, \
     `hcas launch --network`)";

/// A ROS 2 context (one DDS participant) on `domain_id`, discovering on `network`:
/// what [`RosNodeBuilder::build`] opens for a node of its own, and what the nodes of
/// one process share ([`RosNodeBuilder::context`]).
pub fn open_context(network: Network, domain_id: u16) -> Result<Context, RosError> {
    match network {
        Network::Loopback => {
            let dp = DomainParticipantBuilder::new(domain_id)
                .with_only_networks([Ipv4Addr::LOCALHOST])
                .build()
                .map_err(|e| {
                    RosError::dds(
                        format!("open DDS participant on domain {domain_id} (loopback)"),
                        e,
                    )
                })?;
            Context::from_domain_participant(dp)
        }
        Network::All => Context::with_options(ContextOptions::new().domain_id(domain_id)),
    }
    .map_err(|e| RosError::dds(format!("create ROS 2 context on domain {domain_id}"), e))
}

/// Builds a [`RosNode`]: the defaults a node binary gives, then [`RosNodeBuilder::build`].
#[derive(Clone)]
pub struct RosNodeBuilder {
    name: String,
    namespace: String,
    argv: Option<Vec<String>>,
    network: Option<Network>,
    domain_id: Option<u16>,
    use_sim_time: bool,
    install_logging: bool,
    install_signals: bool,
    context: Option<Context>,
}

impl std::fmt::Debug for RosNodeBuilder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RosNodeBuilder")
            .field("name", &self.name)
            .field("namespace", &self.namespace)
            .field("argv", &self.argv)
            .field("network", &self.network)
            .field("domain_id", &self.domain_id)
            .field(
                "shared_context",
                &self.context.as_ref().map(Context::domain_id),
            )
            .finish_non_exhaustive()
    }
}

impl RosNodeBuilder {
    /// A node named `default_name` in namespace `/`, both replaceable by
    /// `-r __node:=` and `-r __ns:=`.
    pub fn new(default_name: &str) -> Self {
        RosNodeBuilder {
            name: default_name.to_string(),
            namespace: "/".to_string(),
            argv: None,
            network: None,
            domain_id: None,
            use_sim_time: true,
            install_logging: true,
            install_signals: true,
            context: None,
        }
    }

    /// The default namespace (absolute, e.g. `/uav1`).
    pub fn namespace(mut self, namespace: &str) -> Self {
        self.namespace = namespace.to_string();
        self
    }

    /// The command line to parse, without the program name. Default:
    /// `std::env::args().skip(1)`.
    pub fn args<I, S>(mut self, argv: I) -> Self
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        self.argv = Some(argv.into_iter().map(Into::into).collect());
        self
    }

    /// The network scope, overriding `HCAS_DDS_NETWORK` (see [`Network`]).
    pub fn network(mut self, network: Network) -> Self {
        self.network = Some(network);
        self
    }

    /// The DDS domain, overriding `ROS_DOMAIN_ID` (for tests that run several
    /// systems side by side).
    pub fn domain_id(mut self, domain_id: u16) -> Self {
        self.domain_id = Some(domain_id);
        self
    }

    /// The default of `use_sim_time` when neither a file nor `-p` sets it (default
    /// `true`: hcas nodes follow `/clock`).
    pub fn use_sim_time(mut self, on: bool) -> Self {
        self.use_sim_time = on;
        self
    }

    /// Whether `build` installs the terminal logger (default true; the first
    /// installation in a process wins anyway).
    pub fn install_logging(mut self, on: bool) -> Self {
        self.install_logging = on;
        self
    }

    /// Whether `build` installs the SIGINT/SIGTERM handlers (default true). Without
    /// them [`RosNode::shutdown_signal`] is set only by [`Shutdown::request`].
    pub fn install_signals(mut self, on: bool) -> Self {
        self.install_signals = on;
        self
    }

    /// Creates the node in `context` (a participant shared with other nodes of this
    /// process, as a ROS 2 component container does; see [`open_context`]) instead of
    /// a participant of its own. The node's domain is the context's.
    pub fn context(mut self, context: Context) -> Self {
        self.context = Some(context);
        self
    }

    /// Builds the node; `parse` is its typed parameter parser (for a node without
    /// parameters: `|_| Ok(())`). Must run inside a tokio runtime (the Spinner and
    /// the `/clock` task are spawned on it).
    pub fn build<P: Send + Sync + 'static>(
        self,
        parse: ParamParser<P>,
    ) -> Result<RosNode<P>, RosError> {
        let runtime = tokio::runtime::Handle::try_current().map_err(|_| {
            RosError::Runtime("RosNodeBuilder::build must be called inside a tokio runtime".into())
        })?;
        let argv = self
            .argv
            .unwrap_or_else(|| std::env::args().skip(1).collect());
        let ros_args = parse_ros_args(&argv)?;
        let level = ros_args
            .log_level
            .as_deref()
            .and_then(logging::parse_level)
            .unwrap_or(LogLevel::Info);
        let network = match self.network {
            Some(n) => n,
            None => Network::from_env()?,
        };
        let lo_without_multicast =
            network == Network::Loopback && loopback_multicast() == Some(false);
        if self.install_logging {
            // Without loopback multicast RustDDS warns at every participant start ("No
            // multicast joins succeeded") and every discovery send ("No locators for
            // RtpsReaderProxy"); the one explanation below replaces them.
            logging::init_with(
                level,
                if lo_without_multicast {
                    ",rustdds::rtps::writer=error,rustdds::network::udp_listener=error"
                } else {
                    ""
                },
            );
        }
        if lo_without_multicast {
            static ONCE: std::sync::Once = std::sync::Once::new();
            ONCE.call_once(|| tracing::error!("{LOOPBACK_WITHOUT_MULTICAST}"));
        }
        let shutdown = if self.install_signals {
            Shutdown::install()?
        } else {
            Shutdown::manual()
        };

        let name = ros_args.node_name.clone().unwrap_or(self.name);
        let namespace = ros_args.namespace.clone().unwrap_or(self.namespace);
        validate_node_name(&name)?;
        validate_namespace(&namespace)?;
        let fqn = expand_name("~", &namespace, &name)?;

        let resolved = parameters::resolve(parse, &ros_args, &name, &fqn, self.use_sim_time)?;

        let domain_id = match self.domain_id {
            Some(d) => d,
            None => args::domain_id(std::env::var("ROS_DOMAIN_ID").ok().as_deref())?,
        };
        let context = match self.context {
            Some(c) => c,
            None => open_context(network, domain_id)?,
        };
        let domain_id = context.domain_id();

        let bridge = ParamBridge::new(
            fqn.clone(),
            parse,
            resolved.declared.clone(),
            resolved.params,
        );
        let mut options = NodeOptions::new()
            .enable_rosout(true)
            .start_parameter_services(true)
            .declare_parameter(
                USE_SIM_TIME,
                ros2_client::ParameterValue::Boolean(resolved.use_sim_time),
            );
        for (k, v) in &resolved.declared {
            options = options.declare_parameter(k, to_ros_value(v));
        }
        let (validator, action) = (Arc::clone(&bridge), Arc::clone(&bridge));
        options = options
            .parameter_validator(Box::new(move |n, v| validator.validate(n, v)))
            .parameter_set_action(Box::new(move |n, v| action.apply(n, v)));

        let node_name = NodeName::new(&namespace, &name)
            .map_err(|e| RosError::dds(format!("node name {fqn}"), format!("{e:?}")))?;
        let mut node = context
            .new_node(node_name, options)
            .map_err(|e| RosError::dds(format!("create node {fqn}"), e))?;
        let spinner = node
            .spinner()
            .map_err(|e| RosError::dds(format!("create the Spinner of {fqn}"), e))?;
        // The Spinner drops its Context clone before its own writers, so the task keeps
        // one more clone until the Spinner is gone.
        let keep = context.clone();
        let spinner = runtime.spawn(async move {
            if let Err(e) = spinner.spin().await {
                tracing::warn!("Spinner stopped: {e}");
            }
            drop(keep);
        });

        let logger = Logger::new(
            node.logging_handle(),
            logging::logger_name(&namespace, &name),
            level,
            context.clone(),
        );
        let mut host = RosNode {
            clock_task: None,
            node: Some(node),
            spinner: Some(spinner),
            context: Some(context),
            name,
            namespace,
            fqn,
            ros_args,
            domain_id,
            network,
            bridge,
            logger,
            shutdown,
        };
        let clock_topic = host.resolve("/clock")?;
        let clock_sub = host.raw_subscription::<Clock>(&clock_topic, clock_subscription_qos())?;
        let ctx = host.context().clone();
        // The runtime handle is current here (checked above), so tokio::spawn works.
        host.clock_task = Some(ClockTask::spawn(clock_sub, clock_topic, ctx));
        Ok(host)
    }
}

/// A running ROS 2 node: its participant, Spinner, parameters, sim clock, logger and
/// shutdown flag. Create its topics (they need `&mut self`) before entering the node's
/// loop; everything a loop needs afterwards is a cheap clone ([`SimClock`],
/// [`Logger`], [`Shutdown`], the params watch).
pub struct RosNode<P> {
    // Drop order matters (see the module docs): clock task, Node, Spinner, Context.
    clock_task: Option<ClockTask>,
    node: Option<Node>,
    spinner: Option<JoinHandle<()>>,
    context: Option<Context>,
    name: String,
    namespace: String,
    fqn: String,
    ros_args: RosArgs,
    domain_id: u16,
    network: Network,
    bridge: Arc<ParamBridge<P>>,
    logger: Logger,
    shutdown: Shutdown,
}

impl RosNode<()> {
    /// Shorthand for [`RosNodeBuilder::new`] (`RosNode::builder("arbiter")`); the
    /// parameter type comes from the parser given to `build`.
    pub fn builder(default_name: &str) -> RosNodeBuilder {
        RosNodeBuilder::new(default_name)
    }
}

impl<P: Send + Sync + 'static> RosNode<P> {
    /// The node's base name (after `-r __node:=`).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The node's namespace (after `-r __ns:=`).
    pub fn namespace(&self) -> &str {
        &self.namespace
    }

    /// The fully qualified node name, e.g. `/uav1/arbiter`.
    pub fn fully_qualified_name(&self) -> &str {
        &self.fqn
    }

    /// The DDS domain in use.
    pub fn domain_id(&self) -> u16 {
        self.domain_id
    }

    /// The network scope in use.
    pub fn network(&self) -> Network {
        self.network
    }

    /// The parsed command line.
    pub fn ros_args(&self) -> &RosArgs {
        &self.ros_args
    }

    /// The arguments outside `--ros-args` sections, for the node's own flags.
    pub fn user_args(&self) -> &[String] {
        &self.ros_args.user_args
    }

    /// `name` expanded in the node's namespace and remapped by its `-r` rules.
    pub fn resolve(&self, name: &str) -> Result<String, RosError> {
        Ok(Remap::resolve(
            &self.ros_args.remaps,
            name,
            &self.namespace,
            &self.name,
        )?)
    }

    /// The newest accepted parameters (updated by accepted `set_parameters` calls).
    pub fn params(&self) -> Arc<P> {
        self.bridge.current()
    }

    /// A watch that changes whenever a `set_parameters` call is accepted.
    pub fn params_watch(&self) -> watch::Receiver<Arc<P>> {
        self.bridge.subscribe()
    }

    /// The current raw value of a declared parameter (not `use_sim_time`).
    pub fn parameter(&self, name: &str) -> Option<ParamValue> {
        self.bridge.value(name)
    }

    /// The node's sim clock (fed by `/clock`).
    pub fn clock(&self) -> SimClock {
        self.clock_task
            .as_ref()
            .expect("the clock task lives as long as the node")
            .clock
            .clone()
    }

    /// The node's time: the sim clock when `use_sim_time` is true (0 before the first
    /// `/clock`), the wall clock otherwise.
    pub fn now(&self) -> Time {
        let sim = matches!(
            self.node().get_parameter(USE_SIM_TIME),
            Some(ros2_client::ParameterValue::Boolean(true))
        );
        if sim {
            self.clock().now_or_zero()
        } else {
            let t = ros2_client::builtin_interfaces::Time::now();
            crate::clock::time_from_nanos(t.to_nanos())
        }
    }

    /// The node's logger (`/rosout` and terminal).
    pub fn logger(&self) -> Logger {
        self.logger.clone()
    }

    /// The shutdown flag (SIGINT, SIGTERM, or [`Shutdown::request`]).
    pub fn shutdown_signal(&self) -> Shutdown {
        self.shutdown.clone()
    }

    /// The ros2-client node, for what this host does not wrap (services, actions).
    pub fn node(&self) -> &Node {
        self.node.as_ref().expect("the Node lives until shutdown")
    }

    /// The ros2-client node, mutably (entity creation).
    pub fn node_mut(&mut self) -> &mut Node {
        self.node.as_mut().expect("the Node lives until shutdown")
    }

    /// The ROS 2 context (one DDS participant).
    pub fn context(&self) -> &Context {
        self.context
            .as_ref()
            .expect("the Context lives until shutdown")
    }

    fn raw_topic<M: RosMessage>(
        &mut self,
        topic: &str,
        qos: &QosProfile,
    ) -> Result<ros2_client::dds::rustdds::Topic, RosError> {
        let name = Name::parse(topic)
            .map_err(|e| RosError::dds(format!("topic name {topic}"), format!("{e:?}")))?;
        self.node_mut()
            .create_topic(&name, MessageTypeName::new(M::PACKAGE, M::NAME), qos)
            .map_err(|e| RosError::dds(format!("create topic {topic} ({})", M::TYPE_NAME), e))
    }

    fn raw_subscription<M: RosMessage>(
        &mut self,
        topic: &str,
        qos: QosProfile,
    ) -> Result<ros2_client::Subscription<M>, RosError> {
        let t = self.raw_topic::<M>(topic, &qos)?;
        self.node_mut()
            .create_subscription::<M>(&t, Some(qos))
            .map_err(|e| RosError::dds(format!("subscribe to {topic} ({})", M::TYPE_NAME), e))
    }

    /// A publisher of `M` on `name` (resolved, see [`RosNode::resolve`]), reliable,
    /// volatile, keep-last `depth`.
    pub fn publisher<M: RosMessage>(
        &mut self,
        name: &str,
        depth: usize,
    ) -> Result<Publisher<M>, RosError> {
        self.publisher_with_qos(name, reliable(depth))
    }

    /// A publisher of `M` on `name` with an explicit QoS.
    pub fn publisher_with_qos<M: RosMessage>(
        &mut self,
        name: &str,
        qos: QosProfile,
    ) -> Result<Publisher<M>, RosError> {
        let topic = self.resolve(name)?;
        let t = self.raw_topic::<M>(&topic, &qos)?;
        let inner = self
            .node_mut()
            .create_publisher::<M>(&t, Some(qos.clone()))
            .map_err(|e| {
                RosError::dds(format!("create publisher on {topic} ({})", M::TYPE_NAME), e)
            })?;
        Ok(Publisher::new(inner, topic, qos, self.context().clone()))
    }

    /// A subscription to `M` on `name` (resolved), reliable, volatile, keep-last `depth`.
    pub fn subscription<M: RosMessage>(
        &mut self,
        name: &str,
        depth: usize,
    ) -> Result<Subscription<M>, RosError> {
        self.subscription_with_qos(name, reliable(depth))
    }

    /// A subscription to `M` on `name` with an explicit QoS.
    pub fn subscription_with_qos<M: RosMessage>(
        &mut self,
        name: &str,
        qos: QosProfile,
    ) -> Result<Subscription<M>, RosError> {
        let topic = self.resolve(name)?;
        let inner = self.raw_subscription::<M>(&topic, qos.clone())?;
        Ok(Subscription::new(inner, topic, qos, self.context().clone()))
    }

    /// A publisher of `/clock` as `rosgraph_msgs/msg/Clock` (for `sensing_sim`).
    pub fn clock_publisher(&mut self) -> Result<ClockPublisher, RosError> {
        Ok(ClockPublisher::new(self.publisher_with_qos::<Clock>(
            "/clock",
            clock_publisher_qos(),
        )?))
    }

    /// A client of the parameter services of the node `target` (fully qualified,
    /// e.g. `/uav1/arbiter`), as `ros2 param` uses them.
    pub fn parameter_client(&mut self, target: &str) -> Result<ParamClient, RosError> {
        let ctx = self.context().clone();
        ParamClient::new(self.node_mut(), ctx, target)
    }

    /// Waits until `publisher` is matched with at least `n` subscriptions.
    pub async fn wait_for_subscribers<M: RosMessage>(&self, publisher: &Publisher<M>, n: usize) {
        let node = self.node();
        until_matched(
            publisher.inner().wait_for_subscription(node),
            || publisher.discovered_subscriptions(node),
            || publisher.inner().get_subscription_count(node),
            n,
        )
        .await;
    }

    /// Waits until `subscription` is matched with at least `n` publishers.
    pub async fn wait_for_publishers<M: RosMessage>(
        &self,
        subscription: &Subscription<M>,
        n: usize,
    ) {
        let node = self.node();
        until_matched(
            subscription.inner().wait_for_publisher(node),
            || subscription.discovered_publishers(node),
            || subscription.inner().get_publisher_count(node),
            n,
        )
        .await;
    }

    /// Shuts the node down in the order DDS needs (see the module docs): the `/clock`
    /// task, the ros2-client Node, its Spinner (waited for, up to 2 s), then the
    /// Context. Drop the node's publishers and subscriptions first when you can; the
    /// participant stays open until the last of them is gone either way.
    pub async fn shutdown(mut self) {
        logging::shutting_down();
        let timeout = Duration::from_secs(2);
        if let Some(mut clock) = self.clock_task.take() {
            clock.stop(timeout).await;
        }
        drop(self.node.take());
        if let Some(spinner) = self.spinner.take() {
            let _ = tokio::time::timeout(timeout, spinner).await;
        }
        drop(self.context.take());
    }
}

/// Resolves once `matched()` reaches `n`. ros2-client's `wait` resolves on the graph
/// event of a first match, but its event channel (8 deep) drops events while full,
/// as at start-up when a fleet discovers itself: a waiter whose event was dropped
/// never wakes although the endpoint is matched. So every second the match count is
/// read as well — once `discovered()` (DDS discovery's count of the other side, e.g.
/// [`crate::Subscription::discovered_publishers`]) has reached `n` for a second, by
/// when a compatible endpoint is matched: before its first match ros2-client logs
/// each read of the count as an error.
pub async fn until_matched(
    wait: impl Future<Output = ()>,
    discovered: impl Fn() -> usize,
    matched: impl Fn() -> usize,
    n: usize,
) {
    const RECHECK: Duration = Duration::from_secs(1);
    tokio::pin!(wait);
    let mut recheck = tokio::time::interval_at(tokio::time::Instant::now() + RECHECK, RECHECK);
    let mut was_discovered = false;
    loop {
        tokio::select! {
            _ = &mut wait => break,
            _ = recheck.tick() => {
                let now_discovered = discovered() >= n;
                if was_discovered && now_discovered && matched() >= n {
                    return;
                }
                was_discovered = now_discovered;
            }
        }
    }
    while matched() < n {
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
}

impl<P> Drop for RosNode<P> {
    fn drop(&mut self) {
        // Without `shutdown`: same order, without waiting. The clock task, the Spinner
        // task and every entity and Logger hold a Context clone, so the participant
        // outlives all of their readers and writers.
        if let Some(clock) = self.clock_task.as_mut() {
            clock.signal_stop();
        }
        drop(self.node.take());
        drop(self.spinner.take());
        drop(self.context.take());
    }
}

#[cfg(test)]
mod tests {
    use std::sync::atomic::{AtomicUsize, Ordering};

    use super::*;

    #[tokio::test]
    async fn a_match_whose_event_was_lost_is_found_by_the_recheck() {
        // The waiter never wakes (its event was dropped). Discovery knows 3 endpoints
        // from its second read on; the match count is read only a second after that.
        let (discovered_reads, matched_reads) = (AtomicUsize::new(0), AtomicUsize::new(0));
        let discovered = || {
            if discovered_reads.fetch_add(1, Ordering::SeqCst) == 0 {
                0
            } else {
                3
            }
        };
        let matched = || {
            matched_reads.fetch_add(1, Ordering::SeqCst);
            3
        };
        tokio::time::timeout(
            Duration::from_secs(20),
            until_matched(std::future::pending(), discovered, matched, 3),
        )
        .await
        .expect("until_matched did not resolve");
        assert_eq!(discovered_reads.load(Ordering::SeqCst), 3);
        assert_eq!(matched_reads.load(Ordering::SeqCst), 1);
    }

    #[tokio::test]
    async fn the_wait_resolving_hands_over_to_the_count() {
        // The waiter resolves at once (a first match); `n` = 2 needs the count.
        let reads = AtomicUsize::new(0);
        let matched = || {
            if reads.fetch_add(1, Ordering::SeqCst) < 5 {
                1
            } else {
                2
            }
        };
        tokio::time::timeout(
            Duration::from_secs(20),
            until_matched(std::future::ready(()), || 2, matched, 2),
        )
        .await
        .expect("until_matched did not resolve");
        assert_eq!(reads.load(Ordering::SeqCst), 6);
    }
}
