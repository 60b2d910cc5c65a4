//! The `path_planner` ROS 2 node: `path_planner [--ros-args …]` (see the crate docs of `hcas_ros_nodes`).

fn main() -> std::process::ExitCode {
    hcas_ros_nodes::node_main(
        hcas_ros_nodes::NodeKind::PathPlanner,
        std::env::args().skip(1).collect(),
    )
}
