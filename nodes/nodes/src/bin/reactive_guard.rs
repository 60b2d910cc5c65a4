//! The `reactive_guard` ROS 2 node: `reactive_guard [--ros-args …]` (see the crate docs of `hcas_nodes`).

fn main() -> std::process::ExitCode {
    hcas_nodes::node_main(
        hcas_nodes::NodeKind::ReactiveGuard,
        std::env::args().skip(1).collect(),
    )
}
