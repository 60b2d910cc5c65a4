//! `hcas_ros_nodes`: the six hcas ROS 2 nodes over DDS, each a thin adapter around its
//! layer's step in [`hcas_stack::stack`] / [`hcas_stack::sim`] (the very code the
//! in-process runner calls), hosted by [`hcas_ros::RosNode`] on ros2-client.
//!
//! | node | namespace | subscribes | publishes |
//! |---|---|---|---|
//! | `sensing_sim` | `/` | `/uav<i>/cmd` (all i), `/uav<i>/reference_path` (for `/viz`) | `/clock`, `/uav<i>/state`, `/uav<i>/detections`, `/world/truth`, `/viz` |
//! | `path_planner` | `/uav<i>` | `state`, `detections` | `reference_path`, `cmd/track` |
//! | `conflict_detector` | `/uav<i>` | `state`, `detections`, `cmd/track`, `reference_path`, `/fleet/intent` | `conflicts` |
//! | `dmpc_controller` | `/uav<i>` | `state`, `detections`, `conflicts`, `reference_path`, `/fleet/intent` | `cmd/dmpc` |
//! | `reactive_guard` | `/uav<i>` | `state`, `detections`, `conflicts`, `/fleet/intent` | `cmd/reactive` |
//! | `arbiter` | `/uav<i>` | `state`, `conflicts`, `cmd/track`, `cmd/dmpc`, `cmd/reactive` | `cmd`, `/fleet/intent` |
//!
//! Two departures from DESIGN.md's table, both because the layer needs the input:
//! the detector reads `reference_path` (the outer flag checks static obstacles
//! against the path in force), and the arbiter reads `state` (the intent it
//! broadcasts starts from the state at k).
//!
//! **Stepping** (parameter `stepping.mode`, see [`lockstep`]): in `lockstep` each
//! node runs step k once its inputs stamped k (intents k−1) are in, so a DDS run
//! computes exactly what the in-process runner does; an input missing
//! `stepping.timeout_s` after the first input of its step arrived is an error naming
//! the node, the topic and the step. The simulator resends a step whose commands are
//! slow to come, and a node receiving an input of a step it has done republishes
//! that step's outputs (the arbiter its intent of the step before too, which
//! neighbours need a step later), so messages lost while discovery completes cost a resend,
//! not the run. In `realtime` the simulator advances every T of wall time, the
//! layers answer each `state` with the newest data, and the arbiter publishes
//! `cmd` `stepping.deadline_s` after `state` with the best layer that answered,
//! falling back down the priority order (tracking answers always).
//!
//! **QoS**: reliable, volatile, keep-last on both ends; depths in [`topics`].
//!
//! Each binary (`sensing_sim`, `path_planner`, …) takes the ROS 2 command line
//! (`--ros-args -r __ns:=/uav1 --params-file params/paper.yaml -p uav_id:=1 …`);
//! `hcas launch` starts all of them for a scenario.

pub mod arbiter;
pub mod conflict_detector;
pub mod dmpc_controller;
pub mod inputs;
pub mod launch;
pub mod lockstep;
pub mod params;
pub mod path_planner;
pub mod reactive_guard;
pub mod recorder;
pub mod replay;
pub mod sensing_sim;
pub mod summary;
pub mod topics;
pub mod viz;

use std::process::ExitCode;

use hcas_ros::{RosNode, Shutdown};

use crate::lockstep::StepClock;

/// The six nodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodeKind {
    SensingSim,
    PathPlanner,
    ConflictDetector,
    DmpcController,
    ReactiveGuard,
    Arbiter,
}

impl NodeKind {
    pub const ALL: [NodeKind; 6] = [
        NodeKind::SensingSim,
        NodeKind::PathPlanner,
        NodeKind::ConflictDetector,
        NodeKind::DmpcController,
        NodeKind::ReactiveGuard,
        NodeKind::Arbiter,
    ];

    /// The per-UAV nodes, in the lockstep chain's order.
    pub const PER_UAV: [NodeKind; 5] = [
        NodeKind::PathPlanner,
        NodeKind::ConflictDetector,
        NodeKind::DmpcController,
        NodeKind::ReactiveGuard,
        NodeKind::Arbiter,
    ];

    /// The node's (and its binary's) name.
    pub fn name(self) -> &'static str {
        match self {
            NodeKind::SensingSim => "sensing_sim",
            NodeKind::PathPlanner => "path_planner",
            NodeKind::ConflictDetector => "conflict_detector",
            NodeKind::DmpcController => "dmpc_controller",
            NodeKind::ReactiveGuard => "reactive_guard",
            NodeKind::Arbiter => "arbiter",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// Runs one node with the command line `argv` (without the program name).
pub async fn run_node(kind: NodeKind, argv: Vec<String>) -> anyhow::Result<()> {
    let b = RosNode::builder(kind.name()).args(argv);
    match kind {
        NodeKind::SensingSim => {
            sensing_sim::run(b.build(params::SimNodeParams::from_params)?).await
        }
        NodeKind::PathPlanner => {
            path_planner::run(b.build(params::PlannerNodeParams::from_params)?).await
        }
        NodeKind::ConflictDetector => {
            conflict_detector::run(b.build(params::DetectorNodeParams::from_params)?).await
        }
        NodeKind::DmpcController => {
            dmpc_controller::run(b.build(params::DmpcNodeParams::from_params)?).await
        }
        NodeKind::ReactiveGuard => {
            reactive_guard::run(b.build(params::ReactiveNodeParams::from_params)?).await
        }
        NodeKind::Arbiter => arbiter::run(b.build(params::ArbiterNodeParams::from_params)?).await,
    }
}

/// `main` of a node binary: a tokio runtime, the node, exit code 0 on a clean
/// shutdown and 2 with the error on stderr otherwise.
pub fn node_main(kind: NodeKind, argv: Vec<String>) -> ExitCode {
    let rt = match tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("{}: cannot start tokio: {e}", kind.name());
            return ExitCode::from(1);
        }
    };
    match rt.block_on(run_node(kind, argv)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{}: {e:#}", kind.name());
            ExitCode::from(2)
        }
    }
}

/// Step bookkeeping of a node's loop: the next step to run, the last one done, and
/// whether some input of the next step has arrived (then its timeout runs).
#[derive(Debug)]
pub struct NodeLoop {
    pub next: Option<u64>,
    last_done: Option<u64>,
    partial: bool,
    lockstep: bool,
    pub fqn: String,
    pub shutdown: Shutdown,
}

impl NodeLoop {
    pub fn new<P: Send + Sync + 'static>(node: &RosNode<P>, lockstep: bool) -> Self {
        Self {
            // Lockstep runs start at step 0; realtime nodes join wherever the sim is.
            next: lockstep.then_some(0),
            last_done: None,
            partial: false,
            lockstep,
            fqn: node.fully_qualified_name().to_string(),
            shutdown: node.shutdown_signal(),
        }
    }

    /// Whether an input of `step` is still useful (not of a step already done).
    pub fn accepts(&self, step: u64) -> bool {
        self.next.is_none_or(|n| step >= n) || !self.lockstep
    }

    /// An input of `step` arrived: in lockstep the first one of the next step
    /// starts that step's timeout.
    pub fn started(&mut self, step: u64, clock: &mut StepClock) {
        if self.next.is_none() {
            self.next = Some(step);
        }
        if self.lockstep && Some(step) == self.next && !self.partial {
            self.partial = true;
            clock.restart();
        }
    }

    /// Realtime: jump to the newest trigger step (older ones are stale).
    pub fn catch_up(&mut self, newest: Option<u64>) {
        if let (false, Some(n)) = (self.lockstep, newest) {
            if self.next.is_none_or(|x| n > x) {
                self.next = Some(n);
            }
        }
    }

    /// Whether `step` is the step just done (an input repeated by a resend).
    pub fn is_repeat(&self, step: u64) -> bool {
        self.lockstep && self.last_done == Some(step)
    }

    pub fn done(&mut self, step: u64) {
        self.last_done = Some(step);
        self.next = Some(step + 1);
        self.partial = false;
    }

    /// Whether the next step's timeout is running.
    pub fn waiting(&self) -> bool {
        self.partial
    }
}

/// The lockstep timeout error: node, topics and step.
pub fn missing_error(lp: &NodeLoop, topics: &[&str], step: u64, timeout_s: f64) -> anyhow::Error {
    anyhow::anyhow!(
        "{}: no message on {} for step {step} within {timeout_s} s (lockstep; stepping.timeout_s)",
        lp.fqn,
        topics.join(", ")
    )
}
