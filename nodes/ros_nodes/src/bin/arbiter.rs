//! The `arbiter` ROS 2 node: `arbiter [--ros-args …]` (see the crate docs of `hcas_ros_nodes`).

fn main() -> std::process::ExitCode {
    hcas_ros_nodes::node_main(
        hcas_ros_nodes::NodeKind::Arbiter,
        std::env::args().skip(1).collect(),
    )
}
