//! `hcas_ros_nodes`: the six hcas ROS 2 nodes over DDS, each a thin adapter around its
//! layer's step in [`hcas_stack::stack`] / [`hcas_stack::sim`] (the very code the
//! in-process runner calls), on [`hcas_ros::RosNode`] (ros2-client). The five per-UAV
//! nodes are a declaration and a step function each, run by one [`host`].
//!
//! | node | namespace | subscribes | publishes |
//! |---|---|---|---|
//! | `sensing_sim` | `/` | `/uav<i>/cmd` (all i), `/uav<i>/reference_path` (for `/viz`) | `/clock`, `/uav<i>/state`, `/uav<i>/detections`, `/world/truth`, `/viz` |
//! | `path_planner` | `/uav<i>` | `state`, `detections` | `reference_path` (on change), `reference_revision`, `cmd/track` |
//! | `conflict_detector` | `/uav<i>` | `state`, `detections`, `cmd/track`, `reference_revision`, `reference_path`, `/fleet/intent` | `conflicts` |
//! | `dmpc_controller` | `/uav<i>` | `state`, `detections`, `conflicts`, `reference_revision`, `reference_path`, `/fleet/intent` | `cmd/dmpc` |
//! | `reactive_guard` | `/uav<i>` | `state`, `detections`, `conflicts`, `/fleet/intent` | `cmd/reactive` |
//! | `arbiter` | `/uav<i>` | `state`, `conflicts`, `cmd/track`, `cmd/dmpc`, `cmd/reactive` | `cmd`, `/fleet/intent` |
//!
//! Three departures from DESIGN.md's table. Two because the layer needs the input:
//! the detector reads `reference_path` (the outer flag checks static obstacles
//! against the path in force), and the arbiter reads `state` (the intent it
//! broadcasts starts from the state at k). One for the size of a run's traffic and
//! bags: `reference_path` is published when it changes (transient-local, as ROS 2
//! publishes paths and maps), not every step, and the per-step `reference_revision`
//! (`hcas_msgs/msg/ReferenceRevision`) tells lockstep readers which revision step k
//! uses, so they know whether to wait for a new one.
//!
//! **Stepping** (parameter `stepping.mode`, see [`host`]): in `lockstep` each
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
//! **QoS**: reliable, volatile, keep-last on both ends (`reference_path`
//! transient-local); depths in [`topics`].
//!
//! Each binary (`sensing_sim`, `path_planner`, …) takes the ROS 2 command line
//! (`--ros-args -r __ns:=/uav1 --params-file params/paper.yaml -p uav_id:=1 …`);
//! `hcas launch` starts all of them for a scenario.

pub mod arbiter;
pub mod boundary;
pub mod conflict_detector;
pub mod container;
pub mod diagnostics;
pub mod dmpc_controller;
pub mod host;
pub mod inputs;
pub mod launch;
pub mod messages;
pub mod node_replay;
pub mod params;
pub mod path_planner;
pub mod reactive_guard;
pub mod recorder;
pub mod replay;
pub mod sensing_sim;
pub mod summary;
pub mod topic_filter;
pub mod topics;
pub mod viz;
pub mod writers;

use std::process::ExitCode;

use hcas_ros::RosNode;

use crate::host::NodeSpec;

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

    /// The declaration of a per-UAV node (`None` for the simulator, which drives
    /// the steps instead of following them).
    pub fn spec(self) -> Option<&'static NodeSpec> {
        match self {
            NodeKind::SensingSim => None,
            NodeKind::PathPlanner => Some(&path_planner::SPEC),
            NodeKind::ConflictDetector => Some(&conflict_detector::SPEC),
            NodeKind::DmpcController => Some(&dmpc_controller::SPEC),
            NodeKind::ReactiveGuard => Some(&reactive_guard::SPEC),
            NodeKind::Arbiter => Some(&arbiter::SPEC),
        }
    }
}

/// Runs one node with the command line `argv` (without the program name).
pub async fn run_node(kind: NodeKind, argv: Vec<String>) -> anyhow::Result<()> {
    run_node_in(kind, argv, None).await
}

/// [`run_node`], on the participant of `context` when given (the nodes of a
/// [`container`]) rather than on one of its own.
pub async fn run_node_in(
    kind: NodeKind,
    argv: Vec<String>,
    context: Option<hcas_ros::ros2_client::Context>,
) -> anyhow::Result<()> {
    let mut b = RosNode::builder(kind.name()).args(argv);
    if let Some(c) = context {
        b = b.context(c);
    }
    match kind {
        NodeKind::SensingSim => {
            sensing_sim::run(b.build(params::SimNodeParams::from_params)?).await
        }
        NodeKind::PathPlanner => {
            host::run::<path_planner::PathPlannerNode>(
                b.build(params::PlannerNodeParams::from_params)?,
            )
            .await
        }
        NodeKind::ConflictDetector => {
            host::run::<conflict_detector::ConflictDetectorNode>(
                b.build(params::DetectorNodeParams::from_params)?,
            )
            .await
        }
        NodeKind::DmpcController => {
            host::run::<dmpc_controller::DmpcControllerNode>(
                b.build(params::DmpcNodeParams::from_params)?,
            )
            .await
        }
        NodeKind::ReactiveGuard => {
            host::run::<reactive_guard::ReactiveGuardNode>(
                b.build(params::ReactiveNodeParams::from_params)?,
            )
            .await
        }
        NodeKind::Arbiter => {
            host::run::<arbiter::ArbiterNode>(b.build(params::ArbiterNodeParams::from_params)?)
                .await
        }
    }
}

/// `main` of a node binary: a tokio runtime, the node, exit code 0 on a clean
/// shutdown and 2 with the error on stderr otherwise.
pub fn node_main(kind: NodeKind, argv: Vec<String>) -> ExitCode {
    process_main(kind.name(), run_node(kind, argv))
}

/// `main` of a node process named `name` (a node, or a [`container`]): `work` on a
/// tokio runtime of two workers; exit code 0 when it ends cleanly, 1 when tokio cannot
/// start, 2 with the error on stderr otherwise.
pub fn process_main(
    name: &str,
    work: impl std::future::Future<Output = anyhow::Result<()>>,
) -> ExitCode {
    let rt = match tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("{name}: cannot start tokio: {e}");
            return ExitCode::from(1);
        }
    };
    match rt.block_on(work) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{name}: {e:#}");
            ExitCode::from(2)
        }
    }
}
