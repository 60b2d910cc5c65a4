//! A component container: several hcas nodes in one process, sharing one DDS
//! participant, as a ROS 2 component container holds components. Each node is still
//! a ROS 2 node of its own — its name, namespace, parameters, `/rosout`, parameter
//! services and graph entry, built from its own command line exactly as its binary
//! builds it — so `ros2 node list`, rclpy and remapping see what they see with one
//! process per node. What the nodes share is the participant (one of RustDDS's at
//! most 120 per domain and host, instead of one per node), the tokio runtime, the
//! log output and the signal handling.
//!
//! Command line (`component_container`, or `hcas node component_container`): the
//! nodes' command lines one after another, each the node's name then its arguments
//! as its binary takes them, separated by [`SEPARATOR`]:
//!
//! ```text
//! component_container path_planner --ros-args -r __ns:=/uav1 … :: arbiter --ros-args -r __ns:=/uav1 …
//! ```
//!
//! The participant is opened from the environment, as a node's is: `ROS_DOMAIN_ID`
//! and `HCAS_DDS_NETWORK`. The container ends when its nodes have ended; a node that
//! fails stops the others (a container is one unit for the launcher: its nodes are
//! lost together) and the container exits with status 2, each failure on stderr.

use std::process::ExitCode;

use anyhow::{anyhow, bail, Result};
use hcas_ros::{Network, Shutdown};

use crate::NodeKind;

/// The container's program name (`component_container`, as ROS 2's).
pub const NAME: &str = "component_container";

/// Separates the nodes' command lines.
pub const SEPARATOR: &str = "::";

/// One node of a container: which node, and its command line (without the program).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Member {
    pub kind: NodeKind,
    pub argv: Vec<String>,
}

/// The members of a container command line (see the module docs).
pub fn parse(argv: &[String]) -> Result<Vec<Member>> {
    let mut members = Vec::new();
    for (i, group) in argv.split(|a| a == SEPARATOR).enumerate() {
        let Some((name, rest)) = group.split_first() else {
            bail!(
                "component_container: node {} of the command line is empty (expected a node \
                 name after each `{SEPARATOR}`)",
                i + 1
            );
        };
        let kind = NodeKind::from_name(name).ok_or_else(|| {
            anyhow!(
                "component_container: {name:?} is not a node (expected one of {})",
                NodeKind::ALL.map(NodeKind::name).join(", ")
            )
        })?;
        members.push(Member {
            kind,
            argv: rest.to_vec(),
        });
    }
    Ok(members)
}

/// The command line of a container of `members` (what [`parse`] reads).
pub fn command_line(members: &[Member]) -> Vec<String> {
    let mut out = Vec::new();
    for (i, m) in members.iter().enumerate() {
        if i > 0 {
            out.push(SEPARATOR.to_string());
        }
        out.push(m.kind.name().to_string());
        out.extend(m.argv.iter().cloned());
    }
    out
}

/// Runs `members` in this process on one participant until all have ended.
pub async fn run(members: Vec<Member>) -> Result<()> {
    if members.is_empty() {
        bail!("component_container: no node to run");
    }
    let network = Network::from_env()?;
    let domain = hcas_ros::args::domain_id(std::env::var("ROS_DOMAIN_ID").ok().as_deref())?;
    let context = hcas_ros::open_context(network, domain)?;
    let shutdown = Shutdown::install()?;
    let nodes = members.into_iter().map(|m| {
        let (context, shutdown) = (context.clone(), shutdown.clone());
        async move {
            let outcome = crate::run_node_in(m.kind, m.argv, Some(context)).await;
            if outcome.is_err() {
                // The others stop too: the container is one unit.
                shutdown.request();
            }
            outcome.map_err(|e| e.context(m.kind.name()))
        }
    });
    let failures: Vec<anyhow::Error> = futures::future::join_all(nodes)
        .await
        .into_iter()
        .filter_map(Result::err)
        .collect();
    drop(context);
    match failures.len() {
        0 => Ok(()),
        _ => Err(anyhow!(
            "{}",
            failures
                .iter()
                .map(|e| format!("{e:#}"))
                .collect::<Vec<_>>()
                .join("; ")
        )),
    }
}

/// `main` of a container: its nodes on one tokio runtime, exit code 0 when every node
/// shut down cleanly and 2 with the failures on stderr otherwise.
pub fn main(argv: Vec<String>) -> ExitCode {
    match parse(&argv) {
        Ok(members) => crate::process_main(NAME, run(members)),
        Err(e) => {
            eprintln!("{e:#}");
            ExitCode::from(2)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn argv(s: &str) -> Vec<String> {
        s.split_whitespace().map(String::from).collect()
    }

    #[test]
    fn a_command_line_is_the_members_command_lines_in_order() {
        let line =
            argv("path_planner --ros-args -r __ns:=/uav1 :: arbiter --ros-args -p uav_id:=1");
        let members = parse(&line).unwrap();
        assert_eq!(
            members,
            [
                Member {
                    kind: NodeKind::PathPlanner,
                    argv: argv("--ros-args -r __ns:=/uav1"),
                },
                Member {
                    kind: NodeKind::Arbiter,
                    argv: argv("--ros-args -p uav_id:=1"),
                },
            ]
        );
        assert_eq!(command_line(&members), line);
    }

    #[test]
    fn an_unknown_node_or_an_empty_member_is_a_named_error() {
        let e = parse(&argv("path_planner :: planner --ros-args")).unwrap_err();
        assert!(e.to_string().contains("\"planner\" is not a node"), "{e}");
        let e = parse(&argv("path_planner :: :: arbiter")).unwrap_err();
        assert!(e.to_string().contains("node 2"), "{e}");
        assert!(parse(&[]).is_err());
    }
}
