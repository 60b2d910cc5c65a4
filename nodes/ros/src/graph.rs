//! Which ROS 2 node owns a DDS writer, from the graph's `ros_discovery_info`.
//!
//! Every ROS 2 participant (rcl's RMW layers, ros2-client's `Context`) publishes
//! `ros_discovery_info` (`rmw_dds_common/msg/ParticipantEntitiesInfo`, reliable,
//! transient-local): for each of its nodes, the namespace, the name and the GIDs of
//! the node's readers and writers. [`WriterNames`] keeps a reader on it, transient-local
//! so that it also gets what was published before it started, and answers "which node
//! published this sample?" from the writer GID a sample carries
//! ([`crate::Subscription::recv_with_info`]).
//!
//! A writer that no `ros_discovery_info` names (a plain DDS participant, or a node
//! whose announcement has not arrived yet) is unknown: [`WriterNames::node_of`] returns
//! `None`, and [`WriterNames::changed`] says when the map grows. What this cannot
//! tell apart: a participant that announces a node name it does not own (that takes
//! DDS-Security, where each node's identity is a certificate).

use std::collections::HashMap;
use std::sync::{Arc, RwLock};

use ros2_client::{
    gid::Gid,
    qos::{Durability, History},
    MessageTypeName, QosProfile,
};
use serde::Deserialize;
use tokio::sync::watch;
use tokio::task::JoinHandle;

use crate::{RosError, RosNode};

/// `ros_discovery_info` as on the wire (`rmw_dds_common/msg/ParticipantEntitiesInfo`).
#[derive(Debug, Deserialize)]
struct ParticipantEntitiesInfo {
    _participant: Gid,
    nodes: Vec<NodeEntitiesInfo>,
}

/// `rmw_dds_common/msg/NodeEntitiesInfo`.
#[derive(Debug, Deserialize)]
struct NodeEntitiesInfo {
    namespace: String,
    name: String,
    _readers: Vec<Gid>,
    writers: Vec<Gid>,
}

impl NodeEntitiesInfo {
    /// `/ns/name` (`/name` in the root namespace).
    fn fully_qualified_name(&self) -> String {
        match self.namespace.trim_end_matches('/') {
            "" => format!("/{}", self.name),
            ns => format!("{ns}/{}", self.name),
        }
    }
}

/// The reader's history: enough for every participant of a large fleet to be kept
/// until the reading task takes it (the writers keep only their newest).
const HISTORY_DEPTH: usize = 4096;

/// Writer GID → the fully qualified name of the node that declared it, kept up to
/// date in the background (see the module docs).
pub struct WriterNames {
    names: Arc<RwLock<HashMap<Gid, Arc<str>>>>,
    changed: watch::Receiver<u64>,
    /// Owns the reader; `None` once closed.
    task: Option<JoinHandle<()>>,
}

impl WriterNames {
    /// Starts reading `ros_discovery_info` on `node`'s participant. Must run inside a
    /// tokio runtime.
    pub fn start<P: Send + Sync + 'static>(node: &mut RosNode<P>) -> Result<Self, RosError> {
        let qos = QosProfile::publisher_default()
            .reliability_reliable(ros2_client::qos::WhenFull::Wait(
                crate::topic::PUBLISH_BLOCK_TIMEOUT,
            ))
            .durability(Durability::TransientLocal)
            .history(History::KeepLast {
                depth: HISTORY_DEPTH,
            });
        let topic = node
            .context()
            .create_topic(
                ros2_client::builtin_topics::ros_discovery::TOPIC_NAME.to_string(),
                MessageTypeName::new("rmw_dds_common", "ParticipantEntitiesInfo"),
                &qos,
            )
            .map_err(|e| RosError::dds("create topic ros_discovery_info", e))?;
        let reader = node
            .node_mut()
            .create_subscription::<ParticipantEntitiesInfo>(&topic, Some(qos))
            .map_err(|e| RosError::dds("subscribe to ros_discovery_info", e))?;
        let names: Arc<RwLock<HashMap<Gid, Arc<str>>>> = Arc::default();
        let (tx, changed) = watch::channel(0u64);
        let map = Arc::clone(&names);
        let task = tokio::spawn(async move {
            loop {
                match reader.async_take().await {
                    Ok((info, _)) => {
                        let added = record(&map, &info);
                        if added > 0 {
                            tx.send_modify(|n| *n += added as u64);
                        }
                    }
                    Err(e) => {
                        tracing::warn!("ros_discovery_info: unreadable sample: {e}");
                        tokio::time::sleep(std::time::Duration::from_millis(10)).await;
                    }
                }
            }
        });
        Ok(Self {
            names,
            changed,
            task: Some(task),
        })
    }

    /// The node that declared writer `gid`, if an announcement has named it (shared,
    /// not copied: a node asks for every sample it reads).
    pub fn node_of(&self, gid: &Gid) -> Option<Arc<str>> {
        self.names.read().ok()?.get(gid).cloned()
    }

    /// Resolves once writers were added since the last call (or since start).
    pub async fn changed(&mut self) {
        if self.changed.changed().await.is_err() {
            // The reading task ended: no change will ever come.
            std::future::pending::<()>().await;
        }
    }
}

impl WriterNames {
    /// Stops reading and drops the reader: call it before the node shuts down (a
    /// reader that outlives its participant makes RustDDS log errors).
    pub async fn close(mut self) {
        if let Some(task) = self.task.take() {
            task.abort();
            let _ = task.await;
        }
    }
}

impl Drop for WriterNames {
    fn drop(&mut self) {
        if let Some(task) = &self.task {
            task.abort();
        }
    }
}

/// Adds the writers of `info` to `map`; returns how many were new.
fn record(map: &RwLock<HashMap<Gid, Arc<str>>>, info: &ParticipantEntitiesInfo) -> usize {
    let Ok(mut map) = map.write() else {
        return 0;
    };
    let mut added = 0;
    for node in &info.nodes {
        let fqn: Arc<str> = node.fully_qualified_name().into();
        for w in &node.writers {
            if map.insert(*w, Arc::clone(&fqn)).as_ref() != Some(&fqn) {
                added += 1;
            }
        }
    }
    added
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gid(b: u8) -> Gid {
        Gid::from([b; 16])
    }

    fn node(ns: &str, name: &str, writers: &[u8]) -> NodeEntitiesInfo {
        NodeEntitiesInfo {
            namespace: ns.into(),
            name: name.into(),
            _readers: vec![],
            writers: writers.iter().map(|&b| gid(b)).collect(),
        }
    }

    #[test]
    fn writers_map_to_the_fully_qualified_name_of_their_node() {
        let map = RwLock::default();
        let info = ParticipantEntitiesInfo {
            _participant: gid(0),
            nodes: vec![
                node("/uav1", "dmpc_controller", &[1, 2]),
                node("/", "sensing_sim", &[3]),
            ],
        };
        assert_eq!(record(&map, &info), 3);
        // The same announcement again adds nothing.
        assert_eq!(record(&map, &info), 0);
        let map = map.into_inner().unwrap();
        assert_eq!(&*map[&gid(1)], "/uav1/dmpc_controller");
        assert_eq!(&*map[&gid(2)], "/uav1/dmpc_controller");
        assert_eq!(&*map[&gid(3)], "/sensing_sim");
        assert_eq!(map.get(&gid(4)), None);
    }

    #[test]
    fn the_wire_format_is_rmw_dds_common_s() {
        // ParticipantEntitiesInfo{gid, [NodeEntitiesInfo{"/uav1", "arbiter", [], [w]}]}
        // as CDR little-endian, written out by hand: uint8[16] gid; sequence length;
        // string (length incl. NUL, bytes); two sequences of uint8[16].
        let mut b: Vec<u8> = vec![0x00, 0x01, 0x00, 0x00];
        b.extend([9u8; 16]);
        b.extend(1u32.to_le_bytes());
        b.extend(6u32.to_le_bytes());
        b.extend(b"/uav1\0");
        b.extend([0, 0]); // align to 4
        b.extend(8u32.to_le_bytes());
        b.extend(b"arbiter\0");
        b.extend(0u32.to_le_bytes());
        b.extend(1u32.to_le_bytes());
        b.extend([7u8; 16]);
        let (info, _): (ParticipantEntitiesInfo, usize) =
            ros2_client::dds::rustdds::serialization::from_bytes::<
                ParticipantEntitiesInfo,
                byteorder::LittleEndian,
            >(&b[4..])
            .unwrap();
        assert_eq!(info.nodes.len(), 1);
        assert_eq!(info.nodes[0].fully_qualified_name(), "/uav1/arbiter");
        assert_eq!(info.nodes[0].writers, vec![gid(7)]);
    }
}
