//! `hcas replay`: a bag republished on DDS with its recorded timing, like `ros2 bag
//! play`; with `--node`, one node's recorded inputs through its step, compared with
//! its recorded outputs ([`hcas_ros_nodes::node_replay`]).

use std::path::Path;
use std::time::Duration;

use anyhow::{anyhow, bail, Context, Result};
use hcas_core::scenario::{Scenario, ScenarioFile};
use hcas_ros_nodes::node_replay::{self, NodeReplay, RecordedRun};
use hcas_ros_nodes::NodeKind;
use hcas_stack::{FleetParams, Policy};

use crate::cli::ReplayArgs;
use crate::commands::report::open_bag;
use crate::inputs::InputFiles;

/// Longest `--delay` \[s\].
const MAX_DELAY_S: f64 = 3600.0;

pub fn replay(a: ReplayArgs) -> Result<std::process::ExitCode> {
    if let Some(node) = a.node {
        let uav = a
            .uav
            .context("--node needs --uav I (the UAV whose node to check)")?;
        let files = a.common.files()?;
        let r = replay_node(&a.bag, node, uav, &files)?;
        for (k, d) in &r.differences {
            println!("step {k}: {d}");
        }
        let skipped = skipped_summary(&r.skipped);
        if r.compared == 0 {
            bail!("{}: no step compared{skipped}", a.bag.display());
        }
        return Ok(match r.differences.first() {
            None => {
                let steps = if r.skipped.is_empty() {
                    "steps replayed"
                } else {
                    "steps replayed and compared"
                };
                println!(
                    "{}: {} {steps}, no difference from the recorded outputs{skipped}",
                    a.bag.display(),
                    r.compared
                );
                std::process::ExitCode::SUCCESS
            }
            Some((k, d)) => {
                println!(
                    "{}: {} of {} steps differ; first at step {k}: {d}{skipped}",
                    a.bag.display(),
                    r.differences.len(),
                    r.compared
                );
                std::process::ExitCode::from(1)
            }
        });
    }
    if a.uav.is_some() {
        anyhow::bail!("--uav is for --node");
    }
    let live = a.foxglove.start("hcas replay")?.map(std::sync::Arc::new);
    let remaps = a
        .remap
        .iter()
        .map(|r| {
            r.split_once(":=")
                .filter(|(f, t)| !f.is_empty() && !t.is_empty())
                .map(|(f, t)| (f.to_string(), t.to_string()))
                .with_context(|| format!("--remap {r}: expected FROM:=TO"))
        })
        .collect::<Result<Vec<_>>>()?;
    if !(0.0..=MAX_DELAY_S).contains(&a.delay) {
        anyhow::bail!(
            "--delay {}: expected seconds in [0, {MAX_DELAY_S}]",
            a.delay
        );
    }
    let bag = open_bag(&a.bag, false)?;
    let cfg = hcas_ros_nodes::replay::ReplayConfig {
        rate: a.rate,
        topics: a.topics,
        remaps,
        clock: true,
        delay: Duration::from_secs_f64(a.delay),
        wait_for_subscribers: None,
        domain_id: None,
        network: if a.network {
            hcas_ros::Network::All
        } else {
            hcas_ros::Network::Loopback
        },
        live,
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("start tokio")?;
    let stats = rt.block_on(async {
        let shutdown = hcas_ros::Shutdown::install()?;
        hcas_ros_nodes::replay::replay(&bag, &cfg, &shutdown).await
    })?;
    let total: u64 = stats.messages.values().sum();
    println!(
        "replayed {total} messages on {} topics ({:.1} s recorded, rate {}){}",
        stats.messages.len(),
        stats.span_s,
        cfg.rate,
        if stats.interrupted {
            ", interrupted"
        } else {
            ""
        }
    );
    Ok(std::process::ExitCode::SUCCESS)
}

/// `hcas replay --node NODE --uav I BAG`: runs the node's step over its recorded
/// inputs and compares each step's outputs with the recorded ones
/// ([`hcas_ros_nodes::node_replay`]).
pub fn replay_node(
    bag_path: &Path,
    node: NodeKind,
    uav: u32,
    files: &InputFiles,
) -> Result<NodeReplay> {
    let bag = open_bag(bag_path, false)?;
    let p = bag_path;
    let run = bag.run_info().map_err(|e| anyhow!("{e}"))?.ok_or_else(|| {
        anyhow!(
            "{}: no hcas_run record: the bag does not say its run",
            p.display()
        )
    })?;
    let index = run.uav_ids.iter().position(|&i| i == uav).ok_or_else(|| {
        anyhow!(
            "{}: no UAV {uav} in the run (its UAVs: {:?})",
            p.display(),
            run.uav_ids
        )
    })?;
    let param_files = vec![hcas_core::params::ParamFile::load(&files.params)?];
    let fleet = FleetParams::resolve(&param_files, &files.overrides, &run.uav_ids)?;
    let mut up = fleet.uavs[index].clone();
    if !files.overrides.iter().any(|(k, _)| k == "policy") {
        if let Ok(policy) = run.policy.parse::<Policy>() {
            up.policy = policy;
        }
    }
    let path = if node == NodeKind::PathPlanner {
        let spec = ScenarioFile::load(&files.scenario)?;
        if spec.name != run.scenario {
            bail!(
                "{}: recorded from scenario {:?}, but {} is {:?} (pass the run's --scenario)",
                p.display(),
                run.scenario,
                files.scenario.display(),
                spec.name
            );
        }
        let scenario = Scenario::build(
            spec,
            &files.scenario.display().to_string(),
            &fleet.sim.vehicle,
        )?;
        Some(scenario.paths[index].clone())
    } else {
        None
    };
    node_replay::replay_node(
        node,
        &RecordedRun {
            bag: &bag,
            uav,
            fleet: run.uav_ids.clone(),
            params: up,
            path,
            steps: run.steps,
            comm: fleet.sim.comm,
            seed: run.seed,
        },
    )
}

/// `; N skipped: step k (why), …` (the first ten named), or nothing.
fn skipped_summary(skipped: &[(u64, String)]) -> String {
    const NAMED: usize = 10;
    if skipped.is_empty() {
        return String::new();
    }
    let named: Vec<String> = skipped
        .iter()
        .take(NAMED)
        .map(|(k, why)| format!("step {k} ({why})"))
        .collect();
    let more = match skipped.len().saturating_sub(NAMED) {
        0 => String::new(),
        n => format!(", and {n} more"),
    };
    format!("; {} skipped: {}{more}", skipped.len(), named.join(", "))
}

/// `--node NODE`: a per-UAV node (the simulator has no recorded inputs).
pub fn parse_replay_node(s: &str) -> Result<NodeKind, String> {
    NodeKind::from_name(s)
        .filter(|k| k.spec().is_some())
        .ok_or_else(|| {
            let names: Vec<&str> = NodeKind::PER_UAV.iter().map(|k| k.name()).collect();
            format!("unknown node {s:?}: expected one of {}", names.join(", "))
        })
}
