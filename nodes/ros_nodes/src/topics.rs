//! Topic names (relative ones resolve in the node's namespace, `/uav<i>`) and the
//! depth of each topic's QoS. Every topic is reliable, volatile, keep-last (see
//! `hcas_ros::topic`) but [`REFERENCE_PATH`], published when it changes and
//! transient-local (`hcas_ros::latched`); both ends use the same depth.
//!
//! Depths: the nodes drain their subscriptions continuously into per-step buffers,
//! so a reader cache never holds more than the messages of two or three steps; 10
//! per topic covers that with room. `/fleet/intent` carries one message per UAV per
//! step, so its depth grows with the fleet. `/viz` and `/clock` keep only the newest
//! sample. Each node declares its topics' depths ([`crate::host::Depth`]).

/// `sensing_sim` → per UAV: pose at k and the heading rate applied over k−1.
pub const STATE: &str = "state";
/// `sensing_sim` → per UAV: the objects it senses at k.
pub const DETECTIONS: &str = "detections";
/// `path_planner` → the reference path, when it changes (at step 0 and at each
/// replan), transient-local: a subscriber that joins late gets the path in force.
pub const REFERENCE_PATH: &str = "reference_path";
/// `path_planner` → which revision of [`REFERENCE_PATH`] is in force at k, every step
/// (what lockstep readers of the path wait for).
pub const REFERENCE_REVISION: &str = "reference_revision";
/// `path_planner` → PLOS tracking command and roll-out.
pub const CMD_TRACK: &str = "cmd/track";
/// `conflict_detector` → Algorithm 2's flags and the conflicts.
pub const CONFLICTS: &str = "conflicts";
/// `dmpc_controller` → the middle layer's command.
pub const CMD_DMPC: &str = "cmd/dmpc";
/// `reactive_guard` → the inner layer's command.
pub const CMD_REACTIVE: &str = "cmd/reactive";
/// `arbiter` → the applied command.
pub const CMD: &str = "cmd";
/// Every arbiter → every UAV: state and plan (the paper's communication channel).
pub const FLEET_INTENT: &str = "/fleet/intent";
/// `sensing_sim` → sim time (`rosgraph_msgs/Clock`).
pub const CLOCK: &str = "/clock";
/// `sensing_sim` → every object exactly, each step (ground truth).
pub const WORLD_TRUTH: &str = "/world/truth";
/// `sensing_sim` → `visualization_msgs/MarkerArray` for rviz2 and Foxglove.
pub const VIZ: &str = "/viz";
/// The recorder's handshake with the simulator (`std_msgs/Header`), start and end.
/// Start: `hcas launch`'s recorder subscribes it once it hears every recorded topic,
/// and with `stepping.wait_for_recorder` the simulator waits for that subscriber
/// before step 0, so the bag starts at step 0. A dedicated topic, so that another
/// subscriber (an rclpy tool, rviz2) cannot be taken for the recorder. End: after its
/// final state the simulator publishes that step's sim time (`stamp`) on it, every
/// second until [`RECORDED`] answers.
pub const RECORDING: &str = "/hcas/recording";
/// The recorder's answer to the end announced on [`RECORDING`] (`std_msgs/Header`,
/// the same `stamp`): every publisher of every recorded topic has delivered a message
/// of that sim time or later, so the run's nodes may stop (see [`crate::recorder`]).
pub const RECORDED: &str = "/hcas/recorded";

/// Depth of the per-UAV topics and `/world/truth`.
pub const DEPTH: usize = 10;

/// Depth of `/fleet/intent` for a fleet of `n` UAVs: three steps of every UAV's.
pub fn intent_depth(n: usize) -> usize {
    (3 * n).max(DEPTH)
}

/// `/uav<i>/<name>` for the simulator, which serves every UAV from namespace `/`.
pub fn uav_topic(uav_id: u32, name: &str) -> String {
    format!("/uav{uav_id}/{name}")
}
