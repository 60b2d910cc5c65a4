//! The `conflict_detector` ROS 2 node: `conflict_detector [--ros-args …]` (see the crate docs of `hcas_nodes`).

fn main() -> std::process::ExitCode {
    hcas_nodes::node_main(
        hcas_nodes::NodeKind::ConflictDetector,
        std::env::args().skip(1).collect(),
    )
}
