//! `hcas`: launch the hierarchical collision avoidance system as ROS 2 nodes over
//! DDS, run it in-process, run seeded experiments and plot scenarios and runs.

mod cli;
mod commands;
mod drawing;
mod inputs;
mod sim_record;

use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::Parser;
use hcas_ros_nodes::NodeKind;

use crate::cli::{BenchCommand, Cli, Command, ScenarioCommand};

fn main() -> Result<ExitCode> {
    let cli = Cli::parse();
    if let Command::Node { name, args } = cli.command {
        // The node host installs its own logging (terminal and /rosout).
        if name == hcas_ros_nodes::container::NAME {
            return Ok(hcas_ros_nodes::container::main(args));
        }
        let kind = NodeKind::from_name(&name).with_context(|| {
            format!(
                "unknown node {name:?}: expected one of {} or {}",
                NodeKind::ALL.map(NodeKind::name).join(", "),
                hcas_ros_nodes::container::NAME
            )
        })?;
        return Ok(hcas_ros_nodes::node_main(kind, args));
    }
    restore_sigpipe();
    // The recorder and replay nodes run in this process: the nodes' terminal logging
    // (RustDDS's discovery chatter held back, its known harmless errors dropped).
    hcas_ros::logging::init(hcas_ros::logging::Level::Info);
    match cli.command {
        Command::Node { .. } => unreachable!("handled above"),
        Command::Launch(a) => commands::launch::launch(a)?,
        Command::Simulate(a) => commands::simulate::simulate(a)?,
        Command::Report(a) => commands::report::report_cmd(a)?,
        Command::Bag(c) => commands::bag::bag(c)?,
        Command::Replay(a) => return commands::replay::replay(a),
        Command::Experiment(a) => commands::experiment::experiment(a)?,
        Command::Compare(a) => commands::compare::compare(a)?,
        Command::Plot(a) => commands::plot::plot(a)?,
        Command::Scenario(ScenarioCommand::Grid(a)) => commands::scenario::grid(a)?,
        Command::Bench(BenchCommand::Scale(a)) => commands::bench::scale(a)?,
    }
    Ok(ExitCode::SUCCESS)
}

/// A command whose output is piped into a reader that stops early (`hcas bag info B |
/// head`) ends as other Unix tools do, by SIGPIPE, instead of panicking in `println!`
/// (Rust ignores SIGPIPE, so a write to the closed pipe fails). Not for `hcas node`:
/// a node keeps running if the reader of its output goes away.
fn restore_sigpipe() {
    // SAFETY: called once at the start of main, before any thread is spawned; setting
    // a signal's disposition to its default has no other effect on the process.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}
