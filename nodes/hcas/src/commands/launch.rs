//! `hcas launch`: every node of a scenario as a ROS 2 process over DDS.

use std::os::unix::process::CommandExt;

use anyhow::{bail, Context, Result};
use hcas_core::params::ParamValue;
use hcas_core::scenario::{ScenarioFile, MAX_LAUNCH_UAVS};
use hcas_experiment::table;
use hcas_ros_nodes::diagnostics;
use hcas_ros_nodes::launch::{self, LaunchConfig, LostNode, NodeProgram};

use crate::cli::{progress_bar, LaunchArgs};

/// `tests/netns.sh`: runs its arguments in a private network namespace whose only
/// interface is a loopback with multicast.
const NETNS_SCRIPT: &str = include_str!("../../../../tests/netns.sh");

/// Where `lo` lacks multicast, DDS bound to loopback discovers nothing
/// ([`hcas_ros::Network`]): `hcas launch` then runs again, with the same arguments,
/// inside a private network namespace (`tests/netns.sh`), where the fleet talks over
/// a loopback of its own. Returns only if that is not needed.
fn launch_in_private_namespace_if_needed(a: &LaunchArgs) -> Result<()> {
    if a.network
        || std::env::var_os("HCAS_NETNS").is_some_and(|v| v == "1")
        || hcas_ros::loopback_multicast() != Some(false)
    {
        return Ok(());
    }
    eprintln!(
        "note: the loopback interface has no multicast, which DDS discovery over 127.0.0.1 \
         needs; the fleet runs in a private network namespace instead (ROS 2 tools outside \
         it do not see it: enable multicast on lo as root with `ip link set lo multicast on; \
         ip route add 224.0.0.0/4 dev lo` to run on this machine's loopback)"
    );
    let exe = std::env::current_exe().context("locate the hcas executable")?;
    let err = std::process::Command::new("bash")
        .arg("-c")
        .arg(NETNS_SCRIPT)
        .arg("netns.sh")
        .arg(exe)
        .args(std::env::args_os().skip(1))
        .exec();
    Err(anyhow::Error::new(err)
        .context("run `hcas launch` in a private network namespace (needs bash, unshare and ip)"))
}

pub fn launch(a: LaunchArgs) -> Result<()> {
    // The files are checked before anything starts (here, and again in the namespace).
    let files = a.common.files()?;
    launch_in_private_namespace_if_needed(&a)?;
    // The UAVs whose nodes this host starts.
    let uavs = match &a.uavs {
        Some(ids) => ids.len(),
        None => ScenarioFile::load(&files.scenario)?.uavs.len(),
    };
    if uavs > MAX_LAUNCH_UAVS {
        bail!(
            "{}: {uavs} UAVs; `hcas launch` starts at most {MAX_LAUNCH_UAVS} over DDS (five \
             processes each) on one host (`--uavs` splits a fleet over several); `hcas \
             simulate` runs larger fleets in-process",
            files.scenario.display()
        );
    }
    let mut overrides = files.overrides;
    if let Some(p) = a.policy {
        overrides.push(("policy".into(), ParamValue::String(p.name().into())));
    }
    if a.realtime {
        overrides.push((
            "stepping.mode".into(),
            ParamValue::String("realtime".into()),
        ));
    }
    let work_dir = match &a.work_dir {
        Some(d) => d.clone(),
        None => std::env::temp_dir().join(format!("hcas-launch-{}", std::process::id())),
    };
    let mut ros_args = a.ros_args;
    if ros_args.first().map(String::as_str) == Some("--ros-args") {
        ros_args.remove(0);
    }
    let cfg = LaunchConfig {
        program: NodeProgram::Dispatcher {
            program: std::env::current_exe().context("locate the hcas executable")?,
            args: vec!["node".into()],
        },
        scenario_file: files.scenario.clone(),
        params_files: vec![files.params],
        overrides,
        seed: a.seed,
        steps: a.steps,
        sensing: a.sensing,
        ros_args,
        skip: a.skip,
        network: a.network,
        domain_id: None,
        log_level: a.log_level,
        work_dir: work_dir.clone(),
        respawn: a.respawn,
        processes: a.processes,
        uavs: a.uavs.clone(),
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("start tokio")?;
    if a.no_simulator {
        return rt.block_on(async {
            let part = launch::start_part(&cfg)?;
            println!(
                "launched {} nodes in {} processes ({}) of {}, without the simulator; DDS on \
                 every interface; stop them with Ctrl-C",
                part.node_count(),
                part.nodes.len(),
                a.processes.name(),
                files.scenario.display(),
            );
            part.serve().await?;
            if a.work_dir.is_none() {
                let _ = std::fs::remove_dir_all(&work_dir);
            }
            println!("stopped");
            Ok(())
        });
    }
    let live = a.foxglove.start("hcas launch")?.map(std::sync::Arc::new);
    let (summary, bag) = rt.block_on(async {
        let filter = a.record.filter()?;
        let bag = (!a.bag.no_bag).then(|| {
            (
                a.bag.bag_dir.as_path(),
                &filter,
                a.record.options(hcas_bag::BagOptions::live_recorder()),
            )
        });
        let launched = launch::start_observed(&cfg, bag, live.clone())?;
        if let Some(p) = launched.bag_path() {
            println!("recording to {}", p.display());
        }
        println!(
            "launched {} nodes in {} processes ({}) of {} ({} steps, {}); DDS on {}",
            launched.node_count(),
            launched.nodes.len() + 1,
            a.processes.name(),
            files.scenario.display(),
            launched.steps,
            if a.realtime { "realtime" } else { "lockstep" },
            if a.network {
                "every interface"
            } else {
                "loopback"
            }
        );
        let bar = progress_bar(launched.steps, "launch");
        let out = launched.wait_recorded(|k| bar.set_position(k)).await;
        bar.finish_and_clear();
        out
    })?;
    if a.work_dir.is_none() {
        let _ = std::fs::remove_dir_all(&work_dir);
    }
    println!(
        "scenario {}, sensing {}, seed {}, {} steps, {} in {:.1} s ({:.0} steps/s)\n",
        summary.scenario,
        summary.sensing,
        summary.seed,
        summary.steps,
        summary.stepping,
        summary.wall_s,
        summary.steps as f64 / summary.wall_s.max(1e-9)
    );
    print!("{}", table::run_table(&summary.metrics));
    print!("\n{}", table::run_failures(&summary.metrics));
    if let Some(path) = a.summary {
        summary.write(&path)?;
        println!("\nsummary written to {}", path.display());
    }
    if let Some(b) = &bag {
        let bag_file = hcas_bag::Bag::open(&b.path)?;
        if let Some(nodes) = diagnostics::bag_reports(&bag_file)? {
            print!(
                "\n{}{}",
                diagnostics::rejections_table(&nodes),
                diagnostics::fallbacks_line(&nodes)
            );
        }
    }
    if !summary.lost_nodes.is_empty() {
        print!("\n{}", lost_table(&summary.lost_nodes));
    }
    if let Some(b) = bag {
        println!(
            "\nbag written to {} ({} messages, {} chunks)",
            b.path.display(),
            b.messages,
            b.chunks
        );
    }
    if !summary.lost_nodes.is_empty() {
        let names: Vec<&str> = summary.lost_nodes.iter().map(|l| l.node.as_str()).collect();
        anyhow::bail!(
            "{} node(s) exited before the run ended ({}): the figures above are of a fleet \
             that flew without them",
            names.len(),
            names.join(", ")
        );
    }
    Ok(())
}

/// The nodes a realtime run lost, when, and for how long.
fn lost_table(lost: &[LostNode]) -> String {
    let mut out = String::from(
        "| Node lost | Exit | At step | Respawned at step | Steps without it |\n|---|---|---|---|---|\n",
    );
    for l in lost {
        out.push_str(&format!(
            "| {} | {} | {} | {} | {} |\n",
            l.node,
            l.status,
            l.lost_at_step,
            l.respawned_at_step
                .map_or_else(|| "not respawned".to_string(), |k| k.to_string()),
            l.steps_without
        ));
    }
    out
}
