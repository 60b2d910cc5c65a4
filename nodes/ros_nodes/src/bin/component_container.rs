//! `component_container NODE ARGS… :: NODE ARGS…`: several hcas nodes in one process on
//! one DDS participant (see `hcas_ros_nodes::container`).

fn main() -> std::process::ExitCode {
    hcas_ros_nodes::container::main(std::env::args().skip(1).collect())
}
