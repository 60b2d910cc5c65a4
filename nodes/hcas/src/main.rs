//! `hcas`: launch the hierarchical collision avoidance system as ROS 2 nodes over
//! DDS, run it in-process, run seeded experiments and plot scenarios and runs.

mod bag_cmds;
mod inputs;
mod plot;

use std::os::unix::process::CommandExt;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use hcas_core::params::ParamValue;
use hcas_core::scenario::SensingMode;
use hcas_experiment::run::run_observed;
use hcas_experiment::{run, run_experiment, table, RunConfig};
use hcas_ros_nodes::launch::{self, LaunchConfig, NodeProgram};
use hcas_ros_nodes::NodeKind;
use hcas_stack::Policy;
use indicatif::{ProgressBar, ProgressStyle};

#[derive(Parser)]
#[command(
    name = "hcas",
    version,
    about = "Hierarchical collision avoidance for fixed-wing UAV fleets"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Start every node of a scenario as a ROS 2 process over DDS (lockstep unless
    /// `--realtime`), show progress, and print the run's metrics at the end.
    Launch(LaunchArgs),
    /// Run one node (what `hcas launch` starts): `hcas node <name> [--ros-args …]`,
    /// the same as the node's own binary.
    #[command(hide = true)]
    Node {
        /// sensing_sim, path_planner, conflict_detector, dmpc_controller,
        /// reactive_guard or arbiter.
        name: String,
        /// The node's command line (`--ros-args …`).
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<String>,
    },
    /// Run one scenario in-process and print its metrics.
    Simulate {
        #[command(flatten)]
        common: inputs::Common,
        #[command(flatten)]
        run: RunArgs,
        /// Seed of the run [default: the scenario's].
        #[arg(long)]
        seed: Option<u64>,
        /// Write an SVG of the run (paths, tracks coloured by layer, obstacles, failures).
        #[arg(long, value_name = "FILE.svg")]
        plot: Option<PathBuf>,
        #[command(flatten)]
        bag: BagArgs,
    },
    /// Print the metrics table of a recorded run from its bag alone (and its plot).
    Report {
        /// The bag (`bags/<scenario>-<seed>-<UTC>.mcap`).
        bag: PathBuf,
        /// Also write an SVG of the run.
        #[arg(long, value_name = "FILE.svg")]
        plot: Option<PathBuf>,
        /// Read an unfinished bag (a recording that was killed): every complete chunk.
        #[arg(long)]
        recover: bool,
    },
    /// Republish a bag on DDS with its recorded timing, like `ros2 bag play`; or, with
    /// `--node`, feed one node's recorded inputs into its layer and report every step
    /// where its outputs differ from the recorded ones (exit code 1 if any do).
    Replay(ReplayArgs),
    /// Run seeded tests (seed, seed+1, …) in parallel and print a table shaped like
    /// the paper's Tables 3 and 4.
    Experiment {
        #[command(flatten)]
        common: inputs::Common,
        #[command(flatten)]
        run: RunArgs,
        /// Number of tests.
        #[arg(long, default_value_t = 5)]
        tests: usize,
    },
    /// Run two policies on the same seeds and print the paper's Tables 3 and 4
    /// side by side (DMPC-only vs hierarchical by default).
    Compare {
        #[command(flatten)]
        common: inputs::Common,
        /// Sensing model [default: the scenario's].
        #[arg(long, value_parser = parse_sensing)]
        sensing: Option<SensingMode>,
        /// Control cycles [default: the scenario's].
        #[arg(long)]
        steps: Option<u64>,
        #[arg(long, default_value_t = 5)]
        tests: usize,
        /// The two policies, baseline first.
        #[arg(long, value_parser = parse_policy, num_args = 2, default_values = ["dmpc_only", "hierarchical"])]
        policies: Vec<Policy>,
    },
    /// Draw a scenario (reference paths, obstacles, initial positions) as SVG; with
    /// `--steps N` also fly it and draw the tracks.
    Plot {
        #[command(flatten)]
        common: inputs::Common,
        #[arg(long, value_parser = parse_policy)]
        policy: Option<Policy>,
        #[arg(long, value_parser = parse_sensing)]
        sensing: Option<SensingMode>,
        /// Steps to fly before drawing [default: 0, the layout only].
        #[arg(long, default_value_t = 0)]
        steps: u64,
        #[arg(long)]
        seed: Option<u64>,
        /// Output file.
        #[arg(long, value_name = "FILE.svg")]
        out: PathBuf,
    },
}

#[derive(Args)]
struct LaunchArgs {
    #[command(flatten)]
    common: inputs::Common,
    /// Arbitration policy for every UAV (sets the `policy` parameter).
    #[arg(long, value_parser = parse_policy)]
    policy: Option<Policy>,
    /// Sensing model [default: the scenario's].
    #[arg(long, value_parser = parse_sensing)]
    sensing: Option<SensingMode>,
    /// Control cycles [default: the scenario's].
    #[arg(long)]
    steps: Option<u64>,
    /// Seed [default: the scenario's].
    #[arg(long)]
    seed: Option<u64>,
    /// Step on the wall clock (period T) instead of lockstep.
    #[arg(long)]
    realtime: bool,
    /// Discover peers on every network interface (a fleet over several hosts);
    /// by default DDS stays on loopback.
    #[arg(long)]
    network: bool,
    /// A node not to start, e.g. `/uav1/dmpc_controller` (another process provides it).
    #[arg(long, value_name = "NODE")]
    skip: Vec<String>,
    /// The nodes' log level.
    #[arg(long, default_value = "warn")]
    log_level: String,
    /// Also write the run summary (metrics and ground-truth frames, JSON) here.
    #[arg(long, value_name = "FILE.json")]
    summary: Option<PathBuf>,
    /// Folder for the generated parameter file and the summary [default: a
    /// temporary folder].
    #[arg(long, value_name = "DIR")]
    work_dir: Option<PathBuf>,
    #[command(flatten)]
    bag: BagArgs,
    /// ROS arguments for every node, after `--ros-args` (e.g. `--ros-args -r
    /// arbiter:cmd/reactive:=cmd/reactive_alt`).
    #[arg(last = true, allow_hyphen_values = true)]
    ros_args: Vec<String>,
}

#[derive(Args)]
struct BagArgs {
    /// Folder of the run's bag, `<scenario>-<seed>-<UTC>.mcap`.
    #[arg(long, value_name = "DIR", default_value = "bags")]
    bag_dir: PathBuf,
    /// Do not record the run.
    #[arg(long)]
    no_bag: bool,
}

#[derive(Args)]
struct ReplayArgs {
    /// The bag.
    bag: PathBuf,
    /// Playback speed (2 = twice as fast).
    #[arg(long, default_value_t = 1.0)]
    rate: f64,
    /// Only these topics (`/clock` is replayed too).
    #[arg(long, num_args = 1.., value_name = "TOPIC")]
    topics: Vec<String>,
    /// Rename a topic, `FROM:=TO` (fully qualified names).
    #[arg(long, value_name = "FROM:=TO")]
    remap: Vec<String>,
    /// Seconds to wait after creating the publishers, before the first message.
    #[arg(long, default_value_t = 0.5)]
    delay: f64,
    /// Discover peers on every network interface instead of loopback only.
    #[arg(long)]
    network: bool,
    /// Check this node's layer instead (path_planner, conflict_detector,
    /// dmpc_controller, reactive_guard, arbiter): no DDS.
    #[arg(long, value_name = "NODE")]
    node: Option<bag_cmds::ReplayNode>,
    /// The UAV whose node `--node` checks.
    #[arg(long)]
    uav: Option<u32>,
    /// Parameters of the checked layer (`--params`, `-p`; `--scenario` for path_planner).
    #[command(flatten)]
    common: inputs::Common,
}

#[derive(Args)]
struct RunArgs {
    /// Arbitration policy (hierarchical, dmpc_only, track_only) [default: the
    /// `policy` parameter].
    #[arg(long, value_parser = parse_policy)]
    policy: Option<Policy>,
    /// Sensing model [default: the scenario's].
    #[arg(long, value_parser = parse_sensing)]
    sensing: Option<SensingMode>,
    /// Control cycles [default: the scenario's].
    #[arg(long)]
    steps: Option<u64>,
}

/// The policy a run uses: the CLI's, else the arbiters' parameter.
fn policy_name(policy: Option<Policy>, inputs: &inputs::Inputs) -> String {
    match policy {
        Some(p) => p.to_string(),
        None => {
            let mut names: Vec<&str> = inputs.params.uavs.iter().map(|u| u.policy.name()).collect();
            names.dedup();
            names.join("/")
        }
    }
}

fn parse_policy(s: &str) -> Result<Policy, String> {
    s.parse()
}

fn parse_sensing(s: &str) -> Result<SensingMode, String> {
    s.parse()
}

fn progress_bar(total: u64, label: &str) -> ProgressBar {
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix} [{bar:40}] {pos}/{len} steps ({per_sec}, eta {eta})",
        )
        .expect("static template")
        .progress_chars("=> "),
    );
    bar.set_prefix(label.to_string());
    bar.enable_steady_tick(Duration::from_millis(200));
    bar
}

fn main() -> Result<std::process::ExitCode> {
    let cli = Cli::parse();
    if let Command::Node { name, args } = cli.command {
        // The node host installs its own logging (terminal and /rosout).
        let kind = NodeKind::from_name(&name).with_context(|| {
            format!(
                "unknown node {name:?}: expected one of {}",
                NodeKind::ALL.map(NodeKind::name).join(", ")
            )
        })?;
        return Ok(hcas_ros_nodes::node_main(kind, args));
    }
    // The recorder and replay nodes run in this process: the nodes' terminal logging
    // (RustDDS's discovery chatter held back, its known harmless errors dropped).
    hcas_ros::logging::init(hcas_ros::logging::Level::Info);
    match cli.command {
        Command::Node { .. } => unreachable!("handled above"),
        Command::Launch(args) => launch(args)?,
        Command::Simulate {
            common,
            run: args,
            seed,
            plot,
            bag,
        } => {
            let inputs = common.load()?;
            let config = RunConfig {
                policy: args.policy,
                sensing: args.sensing.unwrap_or(inputs.scenario.spec.sensing),
                steps: args.steps.unwrap_or(inputs.scenario.spec.steps),
                seed: seed.unwrap_or(inputs.scenario.spec.seed),
                keep_frames: plot.is_some(),
            };
            let mut recorder = if bag.no_bag {
                None
            } else {
                let spec = &inputs.scenario.spec;
                let info = hcas_bag::RunInfo {
                    scenario: spec.name.clone(),
                    seed: config.seed,
                    policy: policy_name(config.policy, &inputs),
                    sensing: config.sensing.name().to_string(),
                    radius_safe_m: inputs.params.sim.regions.radius_safe_m,
                    period_s: inputs.params.sim.vehicle.period_s,
                    steps: config.steps,
                    uav_ids: spec.uav_ids(),
                };
                Some(bag_cmds::SimBagRecorder::create(
                    &bag.bag_dir,
                    &info,
                    &inputs.params,
                )?)
            };
            let bar = progress_bar(config.steps, "simulate");
            let out = match recorder.as_mut() {
                Some(r) => {
                    run_observed(&inputs.scenario, &inputs.params, &config, |_| bar.inc(1), r)?
                }
                None => run(&inputs.scenario, &inputs.params, &config, |_| bar.inc(1))?,
            };
            bar.finish_and_clear();
            let written = recorder.map(bag_cmds::SimBagRecorder::finish).transpose()?;
            println!(
                "scenario {} ({}), policy {}, sensing {}, seed {}, {} steps\n",
                inputs.scenario.spec.name,
                inputs.scenario.origin,
                policy_name(config.policy, &inputs),
                config.sensing.name(),
                config.seed,
                config.steps
            );
            print!("{}", table::run_table(&out.metrics));
            if let Some(path) = plot {
                plot::write(&path, &inputs.scenario, &out.frames, &out.metrics)
                    .with_context(|| format!("writing plot {}", path.display()))?;
                println!("\nplot written to {}", path.display());
            }
            if let Some(b) = written {
                println!(
                    "\nbag written to {} ({} messages)",
                    b.path.display(),
                    b.messages
                );
            }
        }
        Command::Report { bag, plot, recover } => {
            bag_cmds::report_cmd(&bag, plot.as_deref(), recover)?;
        }
        Command::Replay(a) => return replay(a),
        Command::Experiment {
            common,
            run: args,
            tests,
        } => {
            let inputs = common.load()?;
            let base = RunConfig {
                policy: args.policy,
                sensing: args.sensing.unwrap_or(inputs.scenario.spec.sensing),
                steps: args.steps.unwrap_or(inputs.scenario.spec.steps),
                seed: inputs.scenario.spec.seed,
                keep_frames: false,
            };
            let bar = progress_bar(base.steps * tests as u64, "experiment");
            let results = run_experiment(&inputs.scenario, &inputs.params, &base, tests, &|_| {
                bar.inc(1)
            })?;
            bar.finish_and_clear();
            println!(
                "scenario {} ({}), policy {}, sensing {}, {} tests × {} steps, seeds {}..={}\n",
                inputs.scenario.spec.name,
                inputs.scenario.origin,
                policy_name(base.policy, &inputs),
                base.sensing.name(),
                tests,
                base.steps,
                inputs.scenario.spec.seed,
                inputs.scenario.spec.seed + tests.saturating_sub(1) as u64
            );
            print!("{}", table::experiment_table(&results));
        }
        Command::Compare {
            common,
            sensing,
            steps,
            tests,
            policies,
        } => {
            let inputs = common.load()?;
            let spec = &inputs.scenario.spec;
            let mut all = Vec::new();
            for &policy in &policies {
                let base = RunConfig {
                    policy: Some(policy),
                    sensing: sensing.unwrap_or(spec.sensing),
                    steps: steps.unwrap_or(spec.steps),
                    seed: spec.seed,
                    keep_frames: false,
                };
                let bar = progress_bar(base.steps * tests as u64, policy.name());
                all.push(run_experiment(
                    &inputs.scenario,
                    &inputs.params,
                    &base,
                    tests,
                    &|_| bar.inc(1),
                )?);
                bar.finish_and_clear();
            }
            println!(
                "scenario {} ({}), sensing {}, {} tests × {} steps, seeds {}..={}\n",
                spec.name,
                inputs.scenario.origin,
                sensing.unwrap_or(spec.sensing).name(),
                tests,
                steps.unwrap_or(spec.steps),
                spec.seed,
                spec.seed + tests.saturating_sub(1) as u64
            );
            print!(
                "{}",
                table::compare_table([policies[0].name(), policies[1].name()], [&all[0], &all[1]])
            );
        }
        Command::Plot {
            common,
            policy,
            sensing,
            steps,
            seed,
            out,
        } => {
            let inputs = common.load()?;
            let config = RunConfig {
                policy,
                sensing: sensing.unwrap_or(inputs.scenario.spec.sensing),
                steps,
                seed: seed.unwrap_or(inputs.scenario.spec.seed),
                keep_frames: true,
            };
            let run_out = run(&inputs.scenario, &inputs.params, &config, |_| {})?;
            plot::write(&out, &inputs.scenario, &run_out.frames, &run_out.metrics)
                .with_context(|| format!("writing plot {}", out.display()))?;
            println!("plot written to {}", out.display());
        }
    }
    Ok(std::process::ExitCode::SUCCESS)
}

/// `tests/netns.sh`: runs its arguments in a private network namespace whose only
/// interface is a loopback with multicast.
const NETNS_SCRIPT: &str = include_str!("../../../tests/netns.sh");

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

fn launch(a: LaunchArgs) -> Result<()> {
    launch_in_private_namespace_if_needed(&a)?;
    let files = a.common.files()?;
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
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("start tokio")?;
    let (summary, bag) = rt.block_on(async {
        let launched = if a.bag.no_bag {
            launch::start(&cfg)?
        } else {
            launch::start_recorded(&cfg, &a.bag.bag_dir)?
        };
        if let Some(p) = launched.bag_path() {
            println!("recording to {}", p.display());
        }
        println!(
            "launched {} nodes of {} ({} steps, {}); DDS on {}",
            launched.nodes.len() + 1,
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
    if let Some(path) = a.summary {
        summary.write(&path)?;
        println!("\nsummary written to {}", path.display());
    }
    if let Some(b) = bag {
        println!(
            "\nbag written to {} ({} messages, {} chunks)",
            b.path.display(),
            b.messages,
            b.chunks
        );
    }
    Ok(())
}

fn replay(a: ReplayArgs) -> Result<std::process::ExitCode> {
    if let Some(node) = a.node {
        let uav = a
            .uav
            .context("--node needs --uav I (the UAV whose node to check)")?;
        let files = a.common.files()?;
        let r = bag_cmds::replay_node(&a.bag, node, uav, &files)?;
        for (k, d) in &r.differences {
            println!("step {k}: {d}");
        }
        return Ok(match r.differences.first() {
            None => {
                println!(
                    "{}: {} steps replayed, no difference from the recorded outputs",
                    a.bag.display(),
                    r.steps
                );
                std::process::ExitCode::SUCCESS
            }
            Some((k, d)) => {
                println!(
                    "{}: {} of {} steps differ; first at step {k}: {d}",
                    a.bag.display(),
                    r.differences.len(),
                    r.steps
                );
                std::process::ExitCode::from(1)
            }
        });
    }
    if a.uav.is_some() {
        anyhow::bail!("--uav is for --node");
    }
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
    if !(a.delay >= 0.0 && a.delay.is_finite()) {
        anyhow::bail!("--delay {}: expected seconds ≥ 0", a.delay);
    }
    let bag = bag_cmds::open_bag(&a.bag, false)?;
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
