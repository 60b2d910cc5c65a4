//! The `dmpc_controller` ROS 2 node: `dmpc_controller [--ros-args …]` (see the crate docs of `hcas_ros_nodes`).

fn main() -> std::process::ExitCode {
    hcas_ros_nodes::node_main(
        hcas_ros_nodes::NodeKind::DmpcController,
        std::env::args().skip(1).collect(),
    )
}
