//! The command line: subcommands and their arguments (clap), and what several
//! subcommands share.

use std::path::PathBuf;
use std::time::Duration;

use clap::{Args, Parser, Subcommand};
use hcas_core::scenario::{SensingMode, MAX_OBSTACLES, MAX_STEPS, MAX_UAVS};
use hcas_experiment::grid::SPACING_RANGE_M;
use hcas_ros_nodes::topic_filter::{TopicFilter, TopicFilterError};
use hcas_stack::Policy;
use indicatif::{ProgressBar, ProgressStyle};

use crate::commands::replay::parse_replay_node;
use crate::drawing;
use crate::inputs;

#[derive(Parser)]
#[command(
    name = "hcas",
    version,
    about = "Hierarchical collision avoidance for fixed-wing UAV fleets"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// Start every node of a scenario as a ROS 2 process over DDS (lockstep unless
    /// `--realtime`), show progress, and print the run's metrics at the end.
    Launch(LaunchArgs),
    /// Run one node (what `hcas launch` starts): `hcas node <name> [--ros-args …]`,
    /// the same as the node's own binary.
    #[command(hide = true)]
    Node {
        /// sensing_sim, path_planner, conflict_detector, dmpc_controller,
        /// reactive_guard or arbiter; or component_container (several of them in one
        /// process: `NODE ARGS… :: NODE ARGS…`).
        name: String,
        /// The node's command line (`--ros-args …`).
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<String>,
    },
    /// Run one scenario in-process and print its metrics.
    Simulate(SimulateArgs),
    /// Print the metrics table of a recorded run from its bag alone (and its plot).
    Report(ReportArgs),
    /// Republish a bag on DDS with its recorded timing, like `ros2 bag play`; or, with
    /// `--node`, feed one node's recorded inputs into its layer and report every step
    /// where its outputs differ from the recorded ones (exit code 1 if any do).
    Replay(ReplayArgs),
    /// Bag tools with ros2 bag's and the mcap CLI's verbs: `info`, `recover`.
    #[command(subcommand)]
    Bag(BagCommand),
    /// Run seeded tests (seed, seed+1, …) in parallel and print a table shaped like
    /// the paper's Tables 3 and 4.
    Experiment(ExperimentArgs),
    /// Run two policies on the same seeds and print the paper's Tables 3 and 4
    /// side by side (DMPC-only vs hierarchical by default).
    Compare(CompareArgs),
    /// Draw a scenario (reference paths, obstacles, initial positions) as SVG; with
    /// `--steps N` also fly it and draw the tracks.
    Plot(PlotArgs),
    /// Generate a scenario file.
    #[command(subcommand)]
    Scenario(ScenarioCommand),
    /// Measure the in-process runner and print a table (a benchmark, not a test).
    #[command(subcommand)]
    Bench(BenchCommand),
}

#[derive(Subcommand)]
pub enum ScenarioCommand {
    /// N UAVs at constant density: a square grid of cells, each UAV on a rounded
    /// triangle about its cell crossing its neighbours' paths, buildings on the
    /// paths, birds on random walks (nodes/experiment/src/grid.rs).
    Grid(GridArgs),
}

#[derive(Args)]
pub struct GridArgs {
    /// Number of UAVs.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=MAX_UAVS as u64))]
    pub uavs: u64,
    /// Distance between neighbouring cells, in metres.
    #[arg(long, default_value_t = 300.0, value_parser = parse_spacing)]
    pub spacing_m: f64,
    /// Buildings on the paths [default: one per UAV].
    #[arg(long, value_parser = clap::value_parser!(u64).range(0..=MAX_OBSTACLES as u64))]
    pub buildings: Option<u64>,
    /// Birds on random walks [default: one per two UAVs].
    #[arg(long, value_parser = clap::value_parser!(u64).range(0..=MAX_OBSTACLES as u64))]
    pub birds: Option<u64>,
    /// Control cycles.
    #[arg(long, default_value_t = 5000, value_parser = clap::value_parser!(u64).range(1..=MAX_STEPS))]
    pub steps: u64,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The scenario's name [default: `scale-N`, N the fleet size].
    #[arg(long)]
    pub name: Option<String>,
    /// Where to write the scenario YAML.
    #[arg(short, long, value_name = "FILE.yaml")]
    pub output: PathBuf,
}

#[derive(Subcommand)]
pub enum BenchCommand {
    /// Fleets of growing size at constant density (`hcas scenario grid`),
    /// hierarchical policy, deterministic sensing: cost per UAV-step, steps per
    /// second against real time, peak memory.
    Scale(ScaleArgs),
}

#[derive(Args)]
pub struct ScaleArgs {
    /// Fleet sizes.
    #[arg(long, value_delimiter = ',', default_values_t = [10, 25, 100, 1000],
          value_parser = clap::value_parser!(u64).range(1..=MAX_UAVS as u64))]
    pub uavs: Vec<u64>,
    /// Control cycles per run.
    #[arg(long, default_value_t = 300, value_parser = clap::value_parser!(u64).range(1..=MAX_STEPS))]
    pub steps: u64,
    /// Runs per fleet size (the median is reported).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u64).range(1..=100))]
    pub runs: u64,
    /// ROS 2 parameter file used instead of params/paper.yaml.
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
}

#[derive(Args)]
pub struct LaunchArgs {
    #[command(flatten)]
    pub common: inputs::Common,
    /// Arbitration policy for every UAV (sets the `policy` parameter).
    #[arg(long, value_parser = parse_policy)]
    pub policy: Option<Policy>,
    /// Sensing model [default: the scenario's].
    #[arg(long, value_parser = parse_sensing)]
    pub sensing: Option<SensingMode>,
    /// Control cycles [default: the scenario's].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=MAX_STEPS))]
    pub steps: Option<u64>,
    /// Seed [default: the scenario's].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Step on the wall clock (period T) instead of lockstep.
    #[arg(long)]
    pub realtime: bool,
    /// Realtime: start a node that exits before the run ends again (after 1 s), as
    /// `ros2 launch`'s `respawn=True`.
    #[arg(long, requires = "realtime")]
    pub respawn: bool,
    /// Discover peers on every network interface (a fleet over several hosts);
    /// by default DDS stays on loopback.
    #[arg(long)]
    pub network: bool,
    /// How the per-UAV nodes are put into processes: `per-node` (a process, and a DDS
    /// participant, per node), `per-uav` (each UAV's five nodes in one component
    /// container) or `one` (every UAV's nodes in one container). Every node stays a
    /// ROS 2 node of its own.
    #[arg(long, value_name = "MODE", default_value = "per-node", value_parser = hcas_ros_nodes::launch::Processes::parse)]
    pub processes: hcas_ros_nodes::launch::Processes,
    /// A node not to start, e.g. `/uav1/dmpc_controller` (another process provides it).
    #[arg(long, value_name = "NODE")]
    pub skip: Vec<String>,
    /// Only the nodes of these UAVs (e.g. `--uavs 3,4`): a fleet over several hosts,
    /// each host a launch of the same scenario with `--network` and its UAVs.
    #[arg(long, value_name = "IDS", value_delimiter = ',', num_args = 1..)]
    pub uavs: Option<Vec<u32>>,
    /// Start no simulator (and record nothing): another host's launch runs it. The
    /// nodes run until SIGINT/SIGTERM.
    #[arg(long, requires = "network", conflicts_with_all = ["summary", "foxglove", "respawn"])]
    pub no_simulator: bool,
    /// The nodes' log level.
    #[arg(long, default_value = "warn")]
    pub log_level: String,
    /// Also write the run summary (metrics and ground-truth frames, JSON) here.
    #[arg(long, value_name = "FILE.json")]
    pub summary: Option<PathBuf>,
    /// Folder for the generated parameter file and the summary [default: a
    /// temporary folder].
    #[arg(long, value_name = "DIR")]
    pub work_dir: Option<PathBuf>,
    #[command(flatten)]
    pub bag: BagArgs,
    #[command(flatten)]
    pub record: RecordArgs,
    #[command(flatten)]
    pub foxglove: FoxgloveArgs,
    /// ROS arguments for every node, after `--ros-args` (e.g. `--ros-args -r
    /// arbiter:cmd/reactive:=cmd/reactive_alt`).
    #[arg(last = true, allow_hyphen_values = true)]
    pub ros_args: Vec<String>,
}

#[derive(Args)]
pub struct BagArgs {
    /// Folder of the run's bag, `<scenario>-<seed>-<UTC>.mcap`.
    #[arg(long, value_name = "DIR", default_value = "bags")]
    pub bag_dir: PathBuf,
    /// Do not record the run.
    #[arg(long)]
    pub no_bag: bool,
}

/// What a run records, with `ros2 bag record`'s option names. By default every
/// topic but `/viz` and `/uav<i>/reference_revision` (drawn, or repeated, from the
/// other topics).
#[derive(Args)]
pub struct RecordArgs {
    /// Record every topic, `/viz` and `reference_revision` included.
    #[arg(short = 'a', long, conflicts_with_all = ["no_bag", "topics", "regex"])]
    pub all: bool,
    /// Record only these topics (with `--regex`, these and the matching ones).
    #[arg(long, num_args = 1.., value_name = "TOPIC", conflicts_with = "no_bag")]
    pub topics: Vec<String>,
    /// Record the topics whose whole name matches this regular expression.
    #[arg(short = 'e', long, value_name = "REGEX", conflicts_with = "no_bag")]
    pub regex: Option<String>,
    /// Leave out the topics whose whole name matches this regular expression
    /// (e.g. `-a -x '/uav[0-9]+/cmd/.*'`).
    #[arg(short = 'x', long, value_name = "REGEX", conflicts_with = "no_bag")]
    pub exclude_regex: Option<String>,
    /// Chunk compression: none, zstd_fast or zstd_small [default: zstd at its default
    /// level].
    #[arg(long, value_name = "PRESET", value_parser = hcas_bag::StoragePreset::parse, conflicts_with = "no_bag")]
    pub storage_preset_profile: Option<hcas_bag::StoragePreset>,
}

impl RecordArgs {
    /// The topic selection.
    pub fn filter(&self) -> Result<TopicFilter, TopicFilterError> {
        Ok(TopicFilter::new(
            self.topics.clone(),
            self.regex.as_deref(),
            self.exclude_regex.as_deref(),
        )?
        .with_all(self.all))
    }

    /// The bag's options: `default`, with the compression of
    /// `--storage-preset-profile` if given.
    pub fn options(&self, default: hcas_bag::BagOptions) -> hcas_bag::BagOptions {
        self.storage_preset_profile
            .map_or(default, |p| p.apply(default))
    }
}

#[derive(Args)]
pub struct ReplayArgs {
    /// The bag.
    pub bag: PathBuf,
    /// Playback speed (2 = twice as fast), in [0.001, 1000].
    #[arg(long, default_value_t = 1.0)]
    pub rate: f64,
    /// Only these topics (`/clock` is replayed too).
    #[arg(long, num_args = 1.., value_name = "TOPIC")]
    pub topics: Vec<String>,
    /// Rename a topic, `FROM:=TO` (fully qualified names).
    #[arg(long, value_name = "FROM:=TO")]
    pub remap: Vec<String>,
    /// Seconds to wait after creating the publishers, before the first message (at
    /// most 3600).
    #[arg(long, default_value_t = 0.5)]
    pub delay: f64,
    /// Discover peers on every network interface instead of loopback only.
    #[arg(long)]
    pub network: bool,
    #[command(flatten)]
    pub foxglove: FoxgloveArgs,
    /// Check this node's layer instead (path_planner, conflict_detector,
    /// dmpc_controller, reactive_guard, arbiter): no DDS.
    #[arg(long, value_name = "NODE", value_parser = parse_replay_node, conflicts_with = "foxglove")]
    pub node: Option<hcas_ros_nodes::NodeKind>,
    /// The UAV whose node `--node` checks.
    #[arg(long)]
    pub uav: Option<u32>,
    /// Parameters of the checked layer (`--params`, `-p`; `--scenario` for path_planner).
    #[command(flatten)]
    pub common: inputs::Common,
}

#[derive(Args)]
pub struct RunArgs {
    /// Arbitration policy (hierarchical, dmpc_only, track_only) [default: the
    /// `policy` parameter].
    #[arg(long, value_parser = parse_policy)]
    pub policy: Option<Policy>,
    /// Sensing model [default: the scenario's].
    #[arg(long, value_parser = parse_sensing)]
    pub sensing: Option<SensingMode>,
    /// Control cycles [default: the scenario's].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=MAX_STEPS))]
    pub steps: Option<u64>,
}

/// The run live in Foxglove.
#[derive(Args)]
pub struct FoxgloveArgs {
    /// Serve the run live over the Foxglove WebSocket protocol on ADDR (`--foxglove=host:port`;
    /// port 0 picks a free one), every topic with its ros2msg schema: open
    /// `ws://ADDR` in the Foxglove app ("Open connection", Foxglove WebSocket) [ADDR:
    /// 127.0.0.1:8765].
    #[arg(long, value_name = "ADDR", num_args = 0..=1, require_equals = true, default_missing_value = "127.0.0.1:8765", value_parser = parse_socket_addr)]
    pub foxglove: Option<std::net::SocketAddr>,
}

impl FoxgloveArgs {
    /// The server, if asked for; its URL is printed on stderr.
    pub fn start(&self, name: &str) -> anyhow::Result<Option<hcas_live::LiveServer>> {
        let Some(addr) = self.foxglove else {
            return Ok(None);
        };
        let server = hcas_live::LiveServer::start(addr, name)?;
        eprintln!("Foxglove WebSocket server on {}", server.url());
        Ok(Some(server))
    }
}

fn parse_socket_addr(s: &str) -> Result<std::net::SocketAddr, String> {
    s.parse()
        .map_err(|_| format!("expected an address host:port such as 127.0.0.1:8765, found {s:?}"))
}

/// `--rate`: a speed factor in [`hcas_ros_nodes::replay::MIN_RATE`, `MAX_RATE`].
fn parse_rate(s: &str) -> Result<f64, String> {
    use hcas_ros_nodes::replay::{MAX_RATE, MIN_RATE};
    match s.parse::<f64>() {
        Ok(r) if (MIN_RATE..=MAX_RATE).contains(&r) => Ok(r),
        _ => Err(format!(
            "expected a speed factor in [{MIN_RATE}, {MAX_RATE}], found {s:?}"
        )),
    }
}

#[derive(Args)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub common: inputs::Common,
    #[command(flatten)]
    pub run: RunArgs,
    /// Seed of the run [default: the scenario's].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Write a plot of the run, SVG or PNG by the name: the map (paths, tracks coloured
    /// by layer, obstacles, failures) and, over time, each UAV's distance to its nearest
    /// object, the layer in command and the heading rate.
    #[arg(long, value_name = "FILE.svg|FILE.png", value_parser = drawing::plot_file)]
    pub plot: Option<PathBuf>,
    #[command(flatten)]
    pub bag: BagArgs,
    #[command(flatten)]
    pub record: RecordArgs,
    #[command(flatten)]
    pub foxglove: FoxgloveArgs,
    /// Pace the run at this many times real time, in [0.001, 1000], so that a live
    /// view can follow it [default: as fast as it runs; 1 with `--foxglove`].
    #[arg(long, value_parser = parse_rate)]
    pub rate: Option<f64>,
}

#[derive(Args)]
pub struct ReportArgs {
    /// The bag (`bags/<scenario>-<seed>-<UTC>.mcap`).
    pub bag: PathBuf,
    /// Also write a plot of the run, SVG or PNG by the name (as `simulate --plot`).
    #[arg(long, value_name = "FILE.svg|FILE.png", value_parser = drawing::plot_file)]
    pub plot: Option<PathBuf>,
    /// Read an unfinished bag (a recording that was killed): every complete chunk.
    #[arg(long)]
    pub recover: bool,
}

#[derive(Subcommand)]
pub enum BagCommand {
    /// Print what `ros2 bag info` prints: size, duration, start and end, message count
    /// per topic with its type, compression. `--recover` reads an unfinished bag.
    Info {
        /// The bag.
        bag: PathBuf,
        /// Read an unfinished bag (a recording that was killed): every complete chunk.
        #[arg(long)]
        recover: bool,
    },
    /// Write a finished, indexed MCAP from an unfinished one (a recording that was
    /// killed), as `mcap recover` does: every message of its complete chunks, with
    /// summary, indexes and statistics. Also rewrites a finished bag.
    Recover {
        /// The bag to read.
        bag: PathBuf,
        /// The bag to write, which must not exist (default: `<bag>.recovered.mcap` beside
        /// the bag read).
        #[arg(short, long, value_name = "OUT.mcap")]
        output: Option<PathBuf>,
    },
}

#[derive(Args)]
pub struct ExperimentArgs {
    #[command(flatten)]
    pub common: inputs::Common,
    #[command(flatten)]
    pub run: RunArgs,
    /// Number of tests.
    #[arg(long, default_value_t = 5, value_parser = at_least_one)]
    pub tests: usize,
}

#[derive(Args)]
pub struct CompareArgs {
    #[command(flatten)]
    pub common: inputs::Common,
    /// Sensing model [default: the scenario's].
    #[arg(long, value_parser = parse_sensing)]
    pub sensing: Option<SensingMode>,
    /// Control cycles [default: the scenario's].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=MAX_STEPS))]
    pub steps: Option<u64>,
    #[arg(long, default_value_t = 5, value_parser = at_least_one)]
    pub tests: usize,
    /// The two policies, baseline first.
    #[arg(long, value_parser = parse_policy, num_args = 2, default_values = ["dmpc_only", "hierarchical"])]
    pub policies: Vec<Policy>,
}

#[derive(Args)]
pub struct PlotArgs {
    #[command(flatten)]
    pub common: inputs::Common,
    #[arg(long, value_parser = parse_policy)]
    pub policy: Option<Policy>,
    #[arg(long, value_parser = parse_sensing)]
    pub sensing: Option<SensingMode>,
    /// Steps to fly before drawing [default: 0, the layout only].
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u64).range(0..=MAX_STEPS))]
    pub steps: u64,
    #[arg(long)]
    pub seed: Option<u64>,
    /// Output file, SVG or PNG by the name.
    #[arg(long, value_name = "FILE.svg|FILE.png", value_parser = drawing::plot_file)]
    pub out: PathBuf,
}

/// The policy a run uses: the CLI's, else the arbiters' parameter.
pub fn policy_name(policy: Option<Policy>, inputs: &inputs::Inputs) -> String {
    match policy {
        Some(p) => p.to_string(),
        None => {
            let mut names: Vec<&str> = inputs.params.uavs.iter().map(|u| u.policy.name()).collect();
            names.dedup();
            names.join("/")
        }
    }
}

/// A count of 1 or more.
fn at_least_one(s: &str) -> Result<usize, String> {
    match s.parse::<usize>() {
        Ok(0) => Err("expected 1 or more".into()),
        Ok(n) => Ok(n),
        Err(e) => Err(format!("expected a whole number ≥ 1 ({e})")),
    }
}

/// A grid spacing within [`SPACING_RANGE_M`].
fn parse_spacing(s: &str) -> Result<f64, String> {
    let (min, max) = SPACING_RANGE_M;
    match s.parse::<f64>() {
        Ok(v) if (min..=max).contains(&v) => Ok(v),
        _ => Err(format!(
            "expected a spacing from {min} to {max} m, found {s:?}"
        )),
    }
}

pub fn parse_policy(s: &str) -> Result<Policy, String> {
    s.parse()
}

pub fn parse_sensing(s: &str) -> Result<SensingMode, String> {
    s.parse()
}

pub fn progress_bar(total: u64, label: &str) -> ProgressBar {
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

#[cfg(test)]
mod tests {
    use clap::CommandFactory;

    /// clap's own consistency checks of every subcommand (argument ids named in
    /// `conflicts_with`, duplicate flags…), which otherwise fire only when a debug
    /// build parses that subcommand.
    #[test]
    fn the_command_line_is_consistent() {
        super::Cli::command().debug_assert();
    }
}
