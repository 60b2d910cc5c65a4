//! The `conflict_detector` ROS 2 node: `conflict_detector [--ros-args …]` (see the crate docs of `hcas_ros_nodes`).

fn main() -> std::process::ExitCode {
    hcas_ros_nodes::node_main(
        hcas_ros_nodes::NodeKind::ConflictDetector,
        std::env::args().skip(1).collect(),
    )
}
