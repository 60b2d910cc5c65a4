//! A run live in Foxglove: a server of the Foxglove WebSocket protocol
//! (`foxglove.sdk.v1`, Foxglove's own SDK for Rust, the `foxglove` crate) that the
//! Foxglove app, or any client of the protocol, connects to — no ROS installation.
//!
//! - **Channels**: one per topic, with its ROS 2 type as the schema name, its `ros2msg`
//!   definition (the text a bag's schema holds) and message encoding `cdr`: a client
//!   decodes the messages exactly as it decodes a bag's.
//! - **Time**: the server advertises the `time` capability and broadcasts the run's sim
//!   time ([`LiveServer::set_time`]); every message's log time is its sim time, so the
//!   app's clock and plots follow the simulation, not the wall clock.
//! - **Latched topics** (published when they change, `transient_local` in ROS 2: the
//!   reference paths): the newest message of such a channel is sent again to each
//!   client that subscribes, so a late client still draws every path.
//! - **Buffering**: each client has a queue of [`BACKLOG`] messages; a slow client loses
//!   the oldest, it never slows the run.
//!
//! The server runs on its own small tokio runtime, so it can be started from
//! synchronous code (`hcas simulate`) as well as from inside another runtime
//! (`hcas launch`, `hcas replay`).

use std::collections::HashMap;
use std::net::SocketAddr;
use std::sync::{Arc, Mutex, PoisonError};

use foxglove::websocket::{Capability, ChannelView, Client, ServerListener};
use foxglove::{
    ChannelId, Context, PartialMetadata, RawChannel, Schema, WebSocketServer, WebSocketServerHandle,
};

/// Messages queued per client before the oldest are dropped: two steps of a
/// 100-UAV fleet's topics.
pub const BACKLOG: usize = 4096;
/// Stopping: the longest wait for the clients' queues to drain.
pub const STOP_WAIT: std::time::Duration = std::time::Duration::from_secs(2);

/// Message encoding of every channel (the ROS 2 wire format, as in a bag).
pub const MESSAGE_ENCODING: &str = "cdr";
/// Schema encoding of every channel (`.msg` text with its dependencies, as in a bag).
pub const SCHEMA_ENCODING: &str = "ros2msg";

/// What went wrong starting the server or adding a channel.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// The tokio runtime of the server could not be created.
    #[error("Foxglove server: cannot create its runtime: {0}")]
    Runtime(#[source] std::io::Error),
    /// Binding or starting the server failed (address in use, not an address of this
    /// host, …).
    #[error("Foxglove server on {addr}: cannot start: {source}")]
    Start {
        addr: SocketAddr,
        #[source]
        source: foxglove::FoxgloveError,
    },
    /// The channel of `topic` could not be created.
    #[error("Foxglove server: cannot add the channel of {topic} ({type_name}): {source}")]
    Channel {
        topic: String,
        type_name: String,
        #[source]
        source: foxglove::FoxgloveError,
    },
    /// `topic` was added before with another type.
    #[error("Foxglove server: topic {topic} is already served as {existing}, cannot serve it as {type_name}")]
    TypeClash {
        topic: String,
        existing: String,
        type_name: String,
    },
}

/// A channel of the server ([`LiveServer::add_channel`]).
#[derive(Clone)]
pub struct LiveChannel {
    channel: Arc<RawChannel>,
    type_name: String,
    latched: bool,
}

impl std::fmt::Debug for LiveChannel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveChannel")
            .field("topic", &self.channel.topic())
            .field("type_name", &self.type_name)
            .field("latched", &self.latched)
            .finish()
    }
}

impl LiveChannel {
    /// The topic.
    pub fn topic(&self) -> &str {
        self.channel.topic()
    }

    /// Whether [`LiveServer::log`] needs the message now: a client is subscribed, or
    /// the channel is latched (its newest is kept for the next subscriber). A caller
    /// may skip encoding a message nobody needs.
    pub fn wanted(&self) -> bool {
        self.latched || self.channel.has_sinks()
    }
}

/// The newest message of each latched channel, by channel id.
type Latest = HashMap<ChannelId, (Arc<RawChannel>, Vec<u8>, u64)>;

/// Sends a latched channel's newest message to each client that subscribes to it.
struct Latch(Arc<Mutex<Latest>>);

impl ServerListener for Latch {
    fn on_subscribe(&self, client: Client, channel: ChannelView) {
        let latest = self.0.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some((raw, cdr, log_time)) = latest.get(&channel.id()) {
            raw.log_with_meta_to_sink(
                cdr,
                PartialMetadata::with_log_time(*log_time),
                client.sink_id(),
            );
        }
    }
}

/// A running Foxglove WebSocket server. Dropping it stops the server.
pub struct LiveServer {
    context: Arc<Context>,
    handle: Option<WebSocketServerHandle>,
    runtime: Option<tokio::runtime::Runtime>,
    addr: SocketAddr,
    channels: Mutex<HashMap<String, LiveChannel>>,
    latest: Arc<Mutex<Latest>>,
}

impl std::fmt::Debug for LiveServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveServer")
            .field("addr", &self.addr)
            .finish_non_exhaustive()
    }
}

impl LiveServer {
    /// Starts serving on `addr` (port 0: a free port, see [`LiveServer::addr`]), named
    /// `name` to clients.
    pub fn start(addr: SocketAddr, name: &str) -> Result<Self, LiveError> {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .thread_name("foxglove")
            .enable_all()
            .build()
            .map_err(LiveError::Runtime)?;
        let context = Context::new();
        let latest: Arc<Mutex<Latest>> = Arc::default();
        let server = WebSocketServer::new()
            .context(&context)
            .name(name)
            .bind(addr.ip().to_string(), addr.port())
            .capabilities([Capability::Time])
            .message_backlog_size(BACKLOG)
            .listener(Arc::new(Latch(Arc::clone(&latest))))
            .tokio_runtime(runtime.handle());
        // Blocking on the server's own runtime from a thread of its own: allowed
        // whether or not the caller is itself inside a runtime.
        let rt = runtime.handle().clone();
        let started = std::thread::scope(|s| {
            s.spawn(|| rt.block_on(server.start()))
                .join()
                .unwrap_or_else(|p| std::panic::resume_unwind(p))
        })
        .map_err(|source| LiveError::Start { addr, source })?;
        let bound = SocketAddr::new(addr.ip(), started.port());
        tracing::info!("Foxglove WebSocket server on ws://{bound}");
        Ok(Self {
            context,
            handle: Some(started),
            runtime: Some(runtime),
            addr: bound,
            channels: Mutex::new(HashMap::new()),
            latest,
        })
    }

    /// The address served (with the port chosen when 0 was asked for).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The URL a client connects to, `ws://ADDR`.
    pub fn url(&self) -> String {
        format!("ws://{}", self.addr)
    }

    /// The number of clients connected now.
    pub fn client_count(&self) -> usize {
        self.handle.as_ref().map_or(0, |h| h.client_count())
    }

    /// Serves `topic` with its ROS 2 type (`pkg/msg/Type`) and `ros2msg` `definition`.
    /// `latched`: the newest message is sent again to each new subscriber. Adding a
    /// topic again with the same type returns its channel.
    pub fn add_channel(
        &self,
        topic: &str,
        type_name: &str,
        definition: &str,
        latched: bool,
    ) -> Result<LiveChannel, LiveError> {
        let mut channels = self.channels.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some(c) = channels.get(topic) {
            if c.type_name == type_name {
                return Ok(c.clone());
            }
            return Err(LiveError::TypeClash {
                topic: topic.to_string(),
                existing: c.type_name.clone(),
                type_name: type_name.to_string(),
            });
        }
        let channel = self
            .context
            .channel_builder(topic)
            .message_encoding(MESSAGE_ENCODING)
            .schema(Schema::new(
                type_name,
                SCHEMA_ENCODING,
                definition.as_bytes().to_vec(),
            ))
            .build_raw()
            .map_err(|source| LiveError::Channel {
                topic: topic.to_string(),
                type_name: type_name.to_string(),
                source,
            })?;
        let c = LiveChannel {
            channel,
            type_name: type_name.to_string(),
            latched,
        };
        channels.insert(topic.to_string(), c.clone());
        Ok(c)
    }

    /// The channel of a topic added before.
    pub fn channel(&self, topic: &str) -> Option<LiveChannel> {
        self.channels
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .get(topic)
            .cloned()
    }

    /// Sends one message (its CDR bytes with the 4-byte encapsulation header, as on the
    /// wire and in a bag) to the clients subscribed to `channel`, with log time
    /// `sim_time_ns`. Never blocks: a client whose queue is full loses its oldest.
    pub fn log(&self, channel: &LiveChannel, cdr: &[u8], sim_time_ns: u64) {
        if channel.latched {
            self.latest
                .lock()
                .unwrap_or_else(PoisonError::into_inner)
                .insert(
                    channel.channel.id(),
                    (Arc::clone(&channel.channel), cdr.to_vec(), sim_time_ns),
                );
        }
        channel
            .channel
            .log_with_meta(cdr, PartialMetadata::with_log_time(sim_time_ns));
    }

    /// Tells the clients the run's sim time (ns).
    pub fn set_time(&self, sim_time_ns: u64) {
        if let Some(h) = &self.handle {
            h.broadcast_time(sim_time_ns);
        }
    }

    /// Stops the server (clients are disconnected).
    pub fn stop(mut self) {
        self.shut_down();
    }

    fn shut_down(&mut self) {
        if let (Some(h), Some(rt)) = (self.handle.take(), self.runtime.as_ref()) {
            // Clients are sent a close; what is queued for them goes first, for at
            // most STOP_WAIT.
            let stopped = h.stop();
            let rt = rt.handle().clone();
            std::thread::scope(|s| {
                s.spawn(|| {
                    rt.block_on(async { tokio::time::timeout(STOP_WAIT, stopped.wait()).await })
                });
            });
        }
        if let Some(rt) = self.runtime.take() {
            rt.shutdown_background();
        }
    }
}

impl Drop for LiveServer {
    fn drop(&mut self) {
        self.shut_down();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn server() -> LiveServer {
        LiveServer::start("127.0.0.1:0".parse().unwrap(), "test").unwrap()
    }

    #[test]
    fn port_0_serves_on_a_chosen_port_and_the_url_names_it() {
        let s = server();
        assert_ne!(s.addr().port(), 0);
        assert_eq!(s.url(), format!("ws://127.0.0.1:{}", s.addr().port()));
        assert_eq!(s.client_count(), 0);
    }

    #[test]
    fn a_topic_is_one_channel_of_one_type() {
        let s = server();
        let state = || {
            s.add_channel(
                "/uav1/state",
                "hcas_msgs/msg/UavState",
                "float64 x\n",
                false,
            )
        };
        let (a, b) = (state().unwrap(), state().unwrap());
        assert_eq!(a.channel.id(), b.channel.id());
        assert_eq!(s.channel("/uav1/state").unwrap().topic(), "/uav1/state");
        let e = s
            .add_channel("/uav1/state", "hcas_msgs/msg/Intent", "float64 x\n", false)
            .unwrap_err();
        assert!(matches!(e, LiveError::TypeClash { .. }), "{e}");
        assert!(e.to_string().contains("/uav1/state") && e.to_string().contains("Intent"));
        // Logging with no client connected is a no-op, latched or not.
        let l = s
            .add_channel(
                "/uav1/reference_path",
                "hcas_msgs/msg/ReferencePath",
                "uint32 r\n",
                true,
            )
            .unwrap();
        s.log(&l, &[0, 1, 0, 0, 7, 0, 0, 0], 5);
        s.log(&a, &[0, 1, 0, 0], 5);
        assert_eq!(
            s.latest.lock().unwrap().len(),
            1,
            "only the latched channel keeps its newest"
        );
    }

    #[test]
    fn an_address_in_use_is_a_named_error() {
        let s = server();
        let e = LiveServer::start(s.addr(), "second").unwrap_err();
        assert!(e.to_string().contains(&s.addr().to_string()), "{e}");
    }
}
