//! The launcher behind `hcas launch`: every node of a scenario as its own process
//! (one DDS participant each: ros2-client delivers nothing between a publisher and
//! a subscription of one participant unless loopback has multicast, and separate
//! processes are what `ros2 launch` would start too), lockstep by default.
//!
//! Each node gets `--ros-args -r __ns:=/uav<i> --params-file <file>…` and its run
//! parameters with `-p` (`scenario_file`, `seed`; the per-UAV nodes also `uav_id`, the
//! simulator `steps`, `sensing.mode`, `summary_file`). Parameter overrides for the whole
//! fleet (`-p` of `hcas launch`, `--policy`, `--realtime`) go into one generated
//! parameter file with a `/**` section, after being checked against every node
//! (a node refuses a `-p` it does not read, rclcpp-style wildcard sections it
//! ignores). Extra ROS arguments (`--ros-args -r arbiter:cmd/reactive:=cmd/alt`)
//! go to every node, where node-targeted rules pick their node as in rcl.
//!
//! Discovery stays on loopback unless `network` is set (`HCAS_DDS_NETWORK=all`
//! in the nodes' environment). When the simulator has flown every step the other
//! nodes get SIGINT (then SIGKILL after 5 s), and the simulator's summary is read.
//! SIGINT or SIGTERM to the launcher stops every node the same way (a recorded
//! launch stops the simulator first, see [`Launch::stop`]); each node runs in a
//! process group of its own, so Ctrl-C in a terminal reaches the launcher only. The
//! two signal streams are created before the first node starts and live as long as
//! the launch (a `tokio::signal::ctrl_c()` made afresh on each loop iteration lost a
//! SIGINT that came between two polls).
//! A node that exits before the simulator has finished ends a lockstep launch with an
//! error naming it (the fleet would wait for it forever); in a realtime launch the run
//! goes on without it — the arbiter falls back to the layers still answering — and the
//! launcher logs a warning naming it.
//!
//! **A fleet over several hosts**: each host runs a launch of the same scenario and
//! parameters with `uavs` naming the UAVs whose nodes it runs; one of them runs the
//! simulator (and the recorder), the others run [`start_part`] (no simulator), which
//! serves its nodes until SIGINT/SIGTERM. All of them with `network` (every interface)
//! and the same `ROS_DOMAIN_ID`; lockstep makes the result that of one host.
//!
//! **Recording** ([`start_recorded`]): the launcher also runs the recorder node
//! `/hcas_recorder` ([`crate::recorder`]) in its own process, writing
//! `<bag dir>/<scenario>-<seed>-<UTC>.mcap`; the nodes get
//! `stepping.wait_for_recorder:=true`, so the simulator starts step 0 once the
//! recorder hears every topic, and exits (after which the other nodes are stopped)
//! only once the recorder holds every topic up to the final step (the end handshake
//! of [`crate::recorder`]). The bag is finished when the run ends, and also when the
//! launch fails or is stopped by SIGINT/SIGTERM.

use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::sync::Arc;
use std::time::Duration;

use anyhow::{anyhow, bail, Context, Result};
use hcas_core::params::{overrides_file_text, ParamFile, ParamValue};
use hcas_core::scenario::{ScenarioFile, SensingMode};
use hcas_stack::fleet_params::SteppingMode;
use hcas_stack::stack::neighbour_ranges_m;
use hcas_stack::FleetParams;
use tokio::io::{AsyncBufReadExt, BufReader};
use tokio::process::{Child, Command};
use tokio::signal::unix::{signal, Signal, SignalKind};

use crate::container::{self, Member};
use crate::recorder::{BagTarget, Recorder, RecorderConfig};
use crate::sensing_sim::STOP_DRAIN;
use crate::summary::RunSummary;
use crate::topic_filter::TopicFilter;
use crate::NodeKind;
use hcas_bag::{BagOptions, BagSummary, JudgeInfo, RunInfo};
use hcas_ros::Network;

/// How to run a node.
#[derive(Debug, Clone)]
pub enum NodeProgram {
    /// `program args… <node name> --ros-args …` (`hcas node <name>`).
    Dispatcher { program: PathBuf, args: Vec<String> },
    /// `<dir>/<node name> --ros-args …`: the six node binaries.
    Binaries { dir: PathBuf },
}

/// What to launch.
#[derive(Debug, Clone)]
pub struct LaunchConfig {
    pub program: NodeProgram,
    pub scenario_file: PathBuf,
    /// `--params-file` files, in order.
    pub params_files: Vec<PathBuf>,
    /// Fleet-wide overrides (`name:=value` already parsed).
    pub overrides: Vec<(String, ParamValue)>,
    pub seed: Option<u64>,
    pub steps: Option<u64>,
    pub sensing: Option<SensingMode>,
    /// More ROS arguments for every node (after `--ros-args`).
    pub ros_args: Vec<String>,
    /// Nodes not to start, as `/uav<i>/<node>` or `/sensing_sim` (another process
    /// provides them, e.g. a replacement layer).
    pub skip: Vec<String>,
    /// Every interface instead of loopback only.
    pub network: bool,
    /// `ROS_DOMAIN_ID` of the nodes (inherited when `None`).
    pub domain_id: Option<u16>,
    /// `--log-level` of the nodes.
    pub log_level: String,
    /// Where the generated parameter file and the summary go.
    pub work_dir: PathBuf,
    /// Realtime: start a node again [`RESPAWN_DELAY`] after it exits early, as
    /// `ros2 launch`'s `respawn=True` does (refused in lockstep, see the module docs).
    pub respawn: bool,
    /// How the per-UAV nodes are put into processes ([`Processes::default`]: per node).
    pub processes: Processes,
    /// Only the nodes of these UAVs (the others run on other hosts); `None`: every UAV.
    pub uavs: Option<Vec<u32>>,
}

impl LaunchConfig {
    /// A launch of `scenario_file` with `params_files` and nothing else set: the
    /// scenario's seed, steps and sensing, no overrides or extra ROS arguments, every
    /// node started, loopback only, the inherited `ROS_DOMAIN_ID`, log level `warn`.
    pub fn new(
        program: NodeProgram,
        scenario_file: PathBuf,
        params_files: Vec<PathBuf>,
        work_dir: PathBuf,
    ) -> Self {
        Self {
            program,
            scenario_file,
            params_files,
            overrides: vec![],
            seed: None,
            steps: None,
            sensing: None,
            ros_args: vec![],
            skip: vec![],
            network: false,
            domain_id: None,
            log_level: "warn".into(),
            work_dir,
            respawn: false,
            processes: Processes::default(),
            uavs: None,
        }
    }

    /// The run's seed: `seed`, else the scenario's.
    pub fn seed_of(&self, spec: &ScenarioFile) -> u64 {
        self.seed.unwrap_or(spec.seed)
    }

    /// The run's length in steps: `steps`, else the scenario's.
    pub fn steps_of(&self, spec: &ScenarioFile) -> u64 {
        self.steps.unwrap_or(spec.steps)
    }

    /// The run's sensing model: `sensing`, else the scenario's.
    pub fn sensing_of(&self, spec: &ScenarioFile) -> SensingMode {
        self.sensing.unwrap_or(spec.sensing)
    }
}

/// How `hcas launch` puts the per-UAV nodes into processes (the simulator always has
/// one of its own). Every node is a ROS 2 node of its own whichever is chosen
/// ([`crate::container`]); what differs is how many DDS participants the fleet has
/// (RustDDS allows at most 120 per domain on a host).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Processes {
    /// A process (and participant) per node: 5 per UAV. The default.
    #[default]
    PerNode,
    /// A component container per UAV holding its five nodes: 1 participant per UAV.
    /// The paper scenario runs lockstep about 1.5–1.8× as fast as
    /// [`Processes::PerNode`] (docs/benchmarks.md).
    PerUav,
    /// One component container holding every UAV's nodes.
    One,
}

impl Processes {
    pub const ALL: [Processes; 3] = [Processes::PerNode, Processes::PerUav, Processes::One];

    /// `per-node`, `per-uav`, `one` (the `--processes` values).
    pub fn name(self) -> &'static str {
        match self {
            Processes::PerNode => "per-node",
            Processes::PerUav => "per-uav",
            Processes::One => "one",
        }
    }

    pub fn parse(s: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| {
                format!(
                    "expected one of {}, found {s:?}",
                    Self::ALL.map(Processes::name).join(", ")
                )
            })
    }
}

/// A node process of a launch (the simulator excluded): one node, or a component
/// container of several.
#[derive(Debug)]
pub struct NodeProcess {
    /// Fully qualified name of its node; of a container, its nodes' names joined by
    /// ` + `.
    pub fqn: String,
    pub child: Child,
    /// Its nodes with their `--ros-args` (to start it again).
    members: Vec<Member>,
}

/// A node that exited before the run ended (realtime), and what became of it.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct LostNode {
    /// Fully qualified node name.
    pub node: String,
    /// How it exited (`exit status: 2`, `signal: 9 (SIGKILL)`).
    pub status: String,
    /// The step the simulator had reached when the launcher saw it gone.
    pub lost_at_step: u64,
    /// The step at which it was started again (`--respawn`), if it was.
    pub respawned_at_step: Option<u64>,
    /// Steps flown without it (to its respawn, or to the end).
    pub steps_without: u64,
}

/// A launched fleet.
pub struct Launch {
    pub sim: Child,
    /// The other nodes.
    pub nodes: Vec<NodeProcess>,
    pub summary_file: PathBuf,
    pub steps: u64,
    /// `stepping.mode` is `realtime`: a node other than the simulator may exit early.
    pub realtime: bool,
    /// Nodes that exited before the run ended (realtime only).
    pub lost: Vec<LostNode>,
    /// The recorder of [`start_recorded`].
    pub recorder: Option<Recorder>,
    /// What the nodes were started with (for `--respawn`).
    cfg: LaunchConfig,
    /// SIGINT/SIGTERM to the launcher.
    signals: Signals,
}

/// How long a respawning launch waits before starting a dead node again (the default
/// `respawn_delay` of a `ros2 launch` file is 0; a short delay keeps a node that dies
/// at once from spinning).
pub const RESPAWN_DELAY: Duration = Duration::from_secs(1);

/// How often the launcher checks its nodes: a node's death is seen within this (the
/// paper's period is 100 ms).
pub const CHECK_INTERVAL: Duration = Duration::from_millis(50);

/// The launcher's SIGINT and SIGTERM streams: registered when created, so a signal
/// that arrives while no one is polling is kept for the next poll.
struct Signals {
    interrupt: Signal,
    terminate: Signal,
}

impl Signals {
    fn install() -> Result<Self> {
        Ok(Self {
            interrupt: signal(SignalKind::interrupt()).context("install the SIGINT handler")?,
            terminate: signal(SignalKind::terminate()).context("install the SIGTERM handler")?,
        })
    }

    /// Resolves at the next SIGINT or SIGTERM (or one that came since the last call):
    /// the reason to stop.
    async fn next(&mut self) -> anyhow::Error {
        tokio::select! {
            _ = self.interrupt.recv() => anyhow!("interrupted"),
            _ = self.terminate.recv() => anyhow!("terminated (SIGTERM)"),
        }
    }
}

/// The node's fully qualified name.
pub fn node_fqn(uav: Option<u32>, kind: NodeKind) -> String {
    match uav {
        Some(i) => format!("/uav{i}/{}", kind.name()),
        None => format!("/{}", kind.name()),
    }
}

/// Checks the parameters against every node, writes the overrides file and starts
/// every node (the simulator last).
pub fn start(cfg: &LaunchConfig) -> Result<Launch> {
    let (signals, spec, fleet) = prepare(cfg)?;
    start_resolved(cfg, &spec, &fleet, signals)
}

/// What a launch does before it starts anything: installs the signal handlers,
/// checks that DDS can discover on the network chosen, and loads the scenario and
/// the fleet's parameters — the same resolution the in-process runner does
/// (unknown keys, bad values), once.
fn prepare(cfg: &LaunchConfig) -> Result<(Signals, ScenarioFile, FleetParams)> {
    let signals = Signals::install()?;
    if !cfg.network && hcas_ros::loopback_multicast() == Some(false) {
        bail!("{}", hcas_ros::LOOPBACK_WITHOUT_MULTICAST);
    }
    let (spec, fleet) = resolve(cfg)?;
    Ok((signals, spec, fleet))
}

/// [`start`] with what [`prepare`] returned.
fn start_resolved(
    cfg: &LaunchConfig,
    spec: &ScenarioFile,
    fleet: &FleetParams,
    signals: Signals,
) -> Result<Launch> {
    let realtime = fleet.stepping.mode == SteppingMode::Realtime;
    if cfg.respawn && !realtime {
        bail!(
            "--respawn needs a realtime launch (--realtime): in lockstep every step waits \
             for every node, so a node lost mid-run ends the run"
        );
    }
    let common = common_args(cfg)?;
    let nodes = spawn_uav_nodes(cfg, spec, &common)?;
    let summary_file = cfg.work_dir.join("summary.json");
    let _ = std::fs::remove_file(&summary_file);
    let steps = cfg.steps_of(spec);
    let mut args = common;
    args.extend(["-p".into(), format!("seed:={}", cfg.seed_of(spec))]);
    args.extend(["-p".into(), format!("steps:={steps}")]);
    args.extend([
        "-p".into(),
        format!("sensing.mode:={}", cfg.sensing_of(spec).name()),
    ]);
    args.extend([
        "-p".into(),
        format!("summary_file:={}", quoted(&summary_file)),
    ]);
    let sim_fqn = node_fqn(None, NodeKind::SensingSim);
    if cfg.skip.contains(&sim_fqn) {
        bail!("{sim_fqn} cannot be skipped: the launch ends when it has flown every step");
    }
    let sim = spawn(cfg, NodeKind::SensingSim.name(), node_argv(cfg, args), true)?;
    Ok(Launch {
        sim,
        nodes,
        summary_file,
        steps,
        realtime,
        lost: Vec::new(),
        recorder: None,
        cfg: cfg.clone(),
        signals,
    })
}

/// Writes the overrides file; the arguments every node gets (parameter files, log
/// level, the scenario).
fn common_args(cfg: &LaunchConfig) -> Result<Vec<String>> {
    std::fs::create_dir_all(&cfg.work_dir)
        .with_context(|| format!("create {}", cfg.work_dir.display()))?;
    let overrides_file = cfg.work_dir.join("launch-overrides.yaml");
    std::fs::write(&overrides_file, overrides_file_text(&cfg.overrides))
        .with_context(|| format!("write {}", overrides_file.display()))?;
    let scenario = absolute(&cfg.scenario_file)?;
    let mut common: Vec<String> = Vec::new();
    for f in &cfg.params_files {
        common.push("--params-file".into());
        common.push(absolute(f)?.display().to_string());
    }
    common.extend(["--params-file".into(), overrides_file.display().to_string()]);
    common.extend(["--log-level".into(), cfg.log_level.clone()]);
    common.extend([
        "-p".into(),
        format!("scenario_file:={}", scenario.display()),
    ]);
    Ok(common)
}

/// Starts every per-UAV node of the UAVs `cfg.uavs` names (all by default) that is
/// not skipped, grouped into processes by `cfg.processes`.
fn spawn_uav_nodes(
    cfg: &LaunchConfig,
    spec: &ScenarioFile,
    common: &[String],
) -> Result<Vec<NodeProcess>> {
    if let Some(ids) = &cfg.uavs {
        let known = spec.uav_ids();
        if let Some(id) = ids.iter().find(|id| !known.contains(id)) {
            bail!(
                "--uavs {id}: {} has no UAV {id} (its UAVs: {known:?})",
                cfg.scenario_file.display()
            );
        }
    }
    let mut groups: Vec<Vec<(String, Member)>> = Vec::new();
    for u in spec
        .uavs
        .iter()
        .filter(|u| cfg.uavs.as_ref().is_none_or(|ids| ids.contains(&u.id)))
    {
        let mut group = Vec::new();
        for kind in NodeKind::PER_UAV {
            let fqn = node_fqn(Some(u.id), kind);
            if cfg.skip.contains(&fqn) {
                continue;
            }
            let mut args = common.to_vec();
            args.extend(["-r".into(), format!("__ns:=/uav{}", u.id)]);
            args.extend(["-p".into(), format!("uav_id:={}", u.id)]);
            args.extend(["-p".into(), format!("seed:={}", cfg.seed_of(spec))]);
            group.push((fqn, Member { kind, argv: args }));
        }
        match cfg.processes {
            Processes::PerNode => groups.extend(group.into_iter().map(|m| vec![m])),
            Processes::PerUav => groups.push(group),
            Processes::One => match groups.first_mut() {
                Some(all) => all.extend(group),
                None => groups.push(group),
            },
        }
    }
    let mut nodes = Vec::new();
    for group in groups.into_iter().filter(|g| !g.is_empty()) {
        let (names, members): (Vec<String>, Vec<Member>) = group.into_iter().unzip();
        let child = spawn_members(cfg, &members)?;
        nodes.push(NodeProcess {
            fqn: names.join(" + "),
            child,
            members,
        });
    }
    Ok(nodes)
}

/// The per-UAV nodes of one host of a fleet over several hosts, without the
/// simulator, which runs on another host (see the module docs).
pub struct FleetPart {
    pub nodes: Vec<NodeProcess>,
    signals: Signals,
}

/// Starts the per-UAV nodes `cfg.uavs` names (all by default), and no simulator.
pub fn start_part(cfg: &LaunchConfig) -> Result<FleetPart> {
    let (signals, spec, _) = prepare(cfg)?;
    let common = common_args(cfg)?;
    let nodes = spawn_uav_nodes(cfg, &spec, &common)?;
    if nodes.is_empty() {
        bail!("no node to start: --uavs and --skip leave none");
    }
    Ok(FleetPart { nodes, signals })
}

impl FleetPart {
    /// The nodes started (a container counts its nodes).
    pub fn node_count(&self) -> usize {
        member_count(&self.nodes)
    }

    /// Serves the nodes until SIGINT or SIGTERM (then stops them, as a launch stops
    /// its nodes), or until one of them exits, which is an error naming it.
    pub async fn serve(self) -> Result<()> {
        self.serve_until(std::future::pending()).await
    }

    /// [`FleetPart::serve`], stopping also when `stop` resolves.
    pub async fn serve_until(mut self, stop: impl std::future::Future<Output = ()>) -> Result<()> {
        let mut check = tokio::time::interval(CHECK_INTERVAL);
        check.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        tokio::pin!(stop);
        let outcome = loop {
            tokio::select! {
                _ = check.tick() => {
                    if let Some((i, status)) = first_exited(&mut self.nodes) {
                        break Err(anyhow!("{} exited with {status}", self.nodes[i].fqn));
                    }
                }
                _ = self.signals.next() => break Ok(()),
                _ = &mut stop => break Ok(()),
            }
        };
        stop_children(self.nodes.iter_mut().map(|n| &mut n.child).collect()).await;
        outcome
    }
}

/// The run parameters of a launch, as its bag's `hcas_run` record says them.
fn run_info(cfg: &LaunchConfig, spec: &ScenarioFile, fleet: &FleetParams) -> RunInfo {
    let mut policies: Vec<&str> = fleet.uavs.iter().map(|u| u.policy.name()).collect();
    policies.dedup();
    RunInfo {
        scenario: spec.name.clone(),
        seed: cfg.seed_of(spec),
        policy: policies.join("/"),
        sensing: cfg.sensing_of(spec).name().to_string(),
        radius_safe_m: fleet.sim.regions.radius_safe_m,
        period_s: fleet.sim.vehicle.period_s,
        steps: cfg.steps_of(spec),
        uav_ids: spec.uav_ids(),
        judge: Some(JudgeInfo {
            speed_m_s: fleet.sim.vehicle.speed_m_s,
            max_heading_rate_rad_s: fleet.sim.vehicle.max_heading_rate_rad_s,
            oracle: fleet.sim.oracle,
        }),
    }
}

/// The scenario and the fleet's parameters of a launch.
fn resolve(cfg: &LaunchConfig) -> Result<(ScenarioFile, FleetParams)> {
    let spec = ScenarioFile::load(&cfg.scenario_file)?;
    let files = cfg
        .params_files
        .iter()
        .map(|f| ParamFile::load(f))
        .collect::<Result<Vec<_>, _>>()?;
    let fleet = FleetParams::resolve(&files, &cfg.overrides, &spec.uav_ids())?;
    let reach_m = neighbour_ranges_m(&fleet).into_iter().fold(0.0, f64::max);
    let range_m = fleet.sim.comm.range_m;
    if range_m < reach_m {
        bail!(
            "comm.range_m {range_m}: below the layers' {reach_m:.1} m, a range that a DDS \
             launch does not model (its nodes model loss and delay); in-process runs \
             (`hcas simulate`, `hcas experiment`) do"
        );
    }
    Ok((spec, fleet))
}

/// [`start`], recording every topic into a new bag in `bag_dir` (see the module docs).
/// Must run inside a tokio runtime.
pub fn start_recorded(cfg: &LaunchConfig, bag_dir: &Path) -> Result<Launch> {
    start_recorded_with(cfg, bag_dir, &TopicFilter::default(), BagOptions::default())
}

/// [`start_recorded`], recording the topics `filter` keeps with `options`' chunking and
/// compression.
pub fn start_recorded_with(
    cfg: &LaunchConfig,
    bag_dir: &Path,
    filter: &TopicFilter,
    options: BagOptions,
) -> Result<Launch> {
    start_observed(cfg, Some((bag_dir, filter, options)), None)
}

/// [`start`] with the recorder writing a bag (`bag`: its folder, topic selection and
/// options) and/or serving every topic live (`live`); with neither, [`start`].
pub fn start_observed(
    cfg: &LaunchConfig,
    bag: Option<(&Path, &TopicFilter, BagOptions)>,
    live: Option<Arc<hcas_live::LiveServer>>,
) -> Result<Launch> {
    if bag.is_none() && live.is_none() {
        return start(cfg);
    }
    let (signals, spec, fleet) = prepare(cfg)?;
    let info = run_info(cfg, &spec, &fleet);
    let target = match bag {
        Some((dir, _, _)) => BagTarget::Dir {
            dir: dir.to_path_buf(),
            scenario: info.scenario.clone(),
            seed: info.seed,
        },
        None => BagTarget::None,
    };
    let mut rc = RecorderConfig::fleet(target, info.clone(), &info.uav_ids);
    // The simulator waits `stepping.timeout_s` for the recorder: a topic without a
    // publisher (a node skipped and not replaced) delays recording half of that.
    let (filter, options) = match bag {
        Some((_, filter, options)) => (filter.clone(), options),
        None => (TopicFilter::default(), BagOptions::default()),
    };
    rc.topics = if live.is_some() {
        // Served live: every topic; in the bag, those the filter keeps.
        let kept: std::collections::HashSet<String> = filter
            .select(rc.topics.clone())?
            .into_iter()
            .map(|t| t.topic)
            .collect();
        let mut all = rc.topics;
        for t in &mut all {
            t.in_bag = bag.is_some() && kept.contains(&t.topic);
        }
        all
    } else {
        filter.select(rc.topics)?
    };
    rc.live = live;
    rc.options = options;
    rc.wait_timeout = Duration::from_secs_f64(fleet.stepping.timeout_s / 2.0);
    rc.domain_id = cfg.domain_id;
    rc.network = if cfg.network {
        Network::All
    } else {
        Network::Loopback
    };
    let recorder = Recorder::start(rc)?;
    // The nodes' own parameters say to wait; of the launcher's resolution (`fleet`)
    // `start_resolved` reads only the stepping mode, which this does not change.
    let mut cfg = cfg.clone();
    cfg.overrides
        .push(("stepping.wait_for_recorder".into(), ParamValue::Bool(true)));
    let mut launch = start_resolved(&cfg, &spec, &fleet, signals)?;
    launch.recorder = Some(recorder);
    Ok(launch)
}

/// A string parameter value as `-p` takes it (YAML: quoted so that it stays a string).
fn quoted(p: &Path) -> String {
    format!("'{}'", p.display().to_string().replace('\'', "''"))
}

fn absolute(p: &Path) -> Result<PathBuf> {
    std::path::absolute(p).with_context(|| format!("resolve {}", p.display()))
}

/// A node's command line after its program: `--ros-args`, its arguments, then the
/// launch's ROS arguments.
fn node_argv(cfg: &LaunchConfig, node_args: Vec<String>) -> Vec<String> {
    let mut argv = vec!["--ros-args".to_string()];
    argv.extend(node_args);
    argv.extend(cfg.ros_args.iter().cloned());
    argv
}

/// Starts `members` (each with its `--ros-args` arguments): one node as its own
/// program, several in a component container.
fn spawn_members(cfg: &LaunchConfig, members: &[Member]) -> Result<Child> {
    match members {
        [one] => spawn(
            cfg,
            one.kind.name(),
            node_argv(cfg, one.argv.clone()),
            false,
        ),
        _ => {
            let full: Vec<Member> = members
                .iter()
                .map(|m| Member {
                    kind: m.kind,
                    argv: node_argv(cfg, m.argv.clone()),
                })
                .collect();
            spawn(cfg, container::NAME, container::command_line(&full), false)
        }
    }
}

/// Starts program `name` (a node's, or the container's) with `argv`.
fn spawn(cfg: &LaunchConfig, name: &str, argv: Vec<String>, sim: bool) -> Result<Child> {
    let mut cmd = match &cfg.program {
        NodeProgram::Dispatcher { program, args } => {
            let mut c = Command::new(program);
            c.args(args).arg(name);
            c
        }
        NodeProgram::Binaries { dir } => Command::new(dir.join(name)),
    };
    cmd.args(argv)
        .stdin(Stdio::null())
        .stdout(if sim { Stdio::piped() } else { Stdio::null() })
        .stderr(Stdio::inherit())
        .env(
            "HCAS_DDS_NETWORK",
            if cfg.network { "all" } else { "loopback" },
        )
        .kill_on_drop(true);
    if sim {
        cmd.env("HCAS_PROGRESS", "1");
    }
    if let Some(d) = cfg.domain_id {
        cmd.env("ROS_DOMAIN_ID", d.to_string());
    }
    // Each node in a process group of its own: Ctrl-C in a terminal interrupts the
    // launcher alone, which stops the nodes in order (see `Launch::stop`).
    cmd.process_group(0);
    // A launcher that dies without stopping its nodes (SIGKILL, a crash) must not leave
    // the fleet flying on: each node gets SIGINT, its clean shutdown, when the thread
    // that started it ends (Linux ties the parent-death signal to that thread).
    // `start` spawns every node on the thread that calls it, which runs the launch
    // (`hcas launch`: the main thread in `block_on`).
    // SAFETY: the closure runs in the child between fork and exec and only calls
    // async-signal-safe functions (prctl, getppid, kill).
    let launcher = std::process::id() as libc::pid_t;
    unsafe {
        cmd.pre_exec(move || {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGINT) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            // The launcher may have died before prctl took effect.
            if libc::getppid() != launcher {
                libc::kill(libc::getpid(), libc::SIGINT);
            }
            Ok(())
        });
    }
    cmd.spawn()
        .with_context(|| format!("start {name} ({:?})", cfg.program))
}

/// Sends SIGINT to a child (the nodes' clean shutdown).
pub fn interrupt(child: &Child) {
    if let Some(pid) = child.id() {
        // SAFETY: kill(2) with a pid we own; no memory is involved.
        unsafe {
            libc::kill(pid as libc::pid_t, libc::SIGINT);
        }
    }
}

impl Launch {
    /// Waits for the simulator to fly every step (`progress(k)` after each), then
    /// stops the other nodes and reads the summary. A node that exits before the
    /// simulator has finished ends a lockstep launch with an error naming it and is
    /// logged in a realtime one (see the module docs); Ctrl-C stops every node.
    pub async fn wait(self, progress: impl FnMut(u64)) -> Result<RunSummary> {
        Ok(self.wait_recorded(progress).await?.0)
    }

    /// The nodes launched, the simulator included (a container counts its nodes).
    pub fn node_count(&self) -> usize {
        1 + member_count(&self.nodes)
    }

    /// The bag this launch records into ([`start_recorded`]).
    pub fn bag_path(&self) -> Option<&Path> {
        self.recorder.as_ref().and_then(|r| r.path())
    }

    /// [`Launch::wait`], then finishes the bag of a recorded launch (also when the
    /// run failed or was interrupted: the file is complete either way) and returns its
    /// summary.
    pub async fn wait_recorded(
        mut self,
        progress: impl FnMut(u64),
    ) -> Result<(RunSummary, Option<BagSummary>)> {
        let outcome = self.wait_inner(progress).await;
        let bag = match self.recorder.take() {
            Some(r) => {
                let what = r.path().map_or("stop the live recorder".to_string(), |p| {
                    format!("finish the bag {}", p.display())
                });
                match r.finish().await {
                    Ok(s) => s,
                    Err(e) if outcome.is_ok() => return Err(e.context(what)),
                    Err(e) => {
                        tracing::error!("{what}: {e:#}");
                        None
                    }
                }
            }
            None => None,
        };
        outcome?;
        let mut summary = RunSummary::read(&self.summary_file)?;
        summary.lost_nodes = std::mem::take(&mut self.lost);
        Ok((summary, bag))
    }

    async fn wait_inner(&mut self, mut progress: impl FnMut(u64)) -> Result<()> {
        let stdout = self
            .sim
            .stdout
            .take()
            .ok_or_else(|| anyhow!("no simulator stdout"))?;
        let mut lines = BufReader::new(stdout).lines();
        // One interval for the whole run: a sleep made afresh each iteration never
        // fired while step lines came faster than it.
        let mut check = tokio::time::interval(CHECK_INTERVAL);
        check.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        let mut step = 0u64;
        let mut respawns: Vec<(tokio::time::Instant, usize)> = Vec::new();
        let outcome: Result<()> = loop {
            tokio::select! {
                line = lines.next_line() => match line {
                    Ok(Some(l)) => {
                        if let Some(k) = l.strip_prefix("step ").and_then(|k| k.trim().parse().ok()) {
                            step = k;
                            progress(k);
                        }
                    }
                    // The simulator closed its stdout: it is exiting.
                    Ok(None) | Err(_) => {
                        let status = self.sim.wait().await.context("wait for sensing_sim")?;
                        break if status.success() { Ok(()) } else { Err(anyhow!("/sensing_sim exited with {status}")) };
                    }
                },
                _ = check.tick() => {
                    while let Some((i, status)) = self.exited_early() {
                        let fqn = self.nodes[i].fqn.clone();
                        tracing::warn!("{fqn} exited with {status} at step {step}; the realtime run goes on without it{}",
                            if self.cfg.respawn { format!(", restarting it in {RESPAWN_DELAY:?}") } else { String::new() });
                        self.lost.push(LostNode {
                            node: fqn,
                            status: status.to_string(),
                            lost_at_step: step,
                            respawned_at_step: None,
                            steps_without: 0,
                        });
                        if self.cfg.respawn {
                            respawns.push((tokio::time::Instant::now() + RESPAWN_DELAY, i));
                        }
                    }
                    if !self.realtime {
                        // Lockstep: the run cannot go on without it.
                        if let Some((i, status)) = first_exited(&mut self.nodes) {
                            break Err(anyhow!("{} exited with {status} at step {step}, before the run ended", self.nodes[i].fqn));
                        }
                    }
                    let now = tokio::time::Instant::now();
                    let (due, later): (Vec<_>, Vec<_>) = respawns.drain(..).partition(|(t, _)| *t <= now);
                    respawns = later;
                    for (_, i) in due {
                        if let Err(e) = self.respawn(i, step) {
                            tracing::error!("{e:#}");
                        }
                    }
                }
                e = self.signals.next() => break Err(e),
            }
        };
        for l in &mut self.lost {
            l.steps_without = l
                .respawned_at_step
                .unwrap_or(step)
                .saturating_sub(l.lost_at_step);
        }
        self.stop().await;
        outcome
    }

    /// The index and exit status of a node that exited and was not yet seen gone (it
    /// is marked seen).
    fn exited_early(&mut self) -> Option<(usize, std::process::ExitStatus)> {
        if !self.realtime {
            return None;
        }
        let seen: Vec<usize> = self
            .lost
            .iter()
            .filter(|l| l.respawned_at_step.is_none())
            .filter_map(|l| self.nodes.iter().position(|n| n.fqn == l.node))
            .collect();
        self.nodes.iter_mut().enumerate().find_map(|(i, n)| {
            if seen.contains(&i) {
                return None;
            }
            n.child.try_wait().ok().flatten().map(|s| (i, s))
        })
    }

    /// Starts node `i` again (`--respawn`) at step `step`.
    fn respawn(&mut self, i: usize, step: u64) -> Result<()> {
        let n = &mut self.nodes[i];
        n.child =
            spawn_members(&self.cfg, &n.members).with_context(|| format!("respawn {}", n.fqn))?;
        tracing::warn!("{} started again at step {step}", n.fqn);
        if let Some(l) = self
            .lost
            .iter_mut()
            .rev()
            .find(|l| l.node == n.fqn && l.respawned_at_step.is_none())
        {
            l.respawned_at_step = Some(step);
        }
        Ok(())
    }

    /// SIGINT to every node still running, SIGKILL after 5 s; returns once every node
    /// has exited. A recorded launch interrupts a simulator still running first and
    /// the other nodes once it has exited: it waits for the recorder to hold every
    /// topic up to the step it stopped at (at most [`STOP_DRAIN`]), and the nodes'
    /// writers must live until then to repair a lost sample (a bag of an interrupted
    /// launch once lacked `/uav4/cmd` of one step, later steps present).
    pub async fn stop(&mut self) {
        if self.recorder.is_some() && matches!(self.sim.try_wait(), Ok(None)) {
            interrupt(&self.sim);
            let bound = STOP_DRAIN + Duration::from_secs(5);
            if tokio::time::timeout(bound, self.sim.wait()).await.is_err() {
                tracing::warn!("sensing_sim still running {bound:?} after SIGINT: killing it");
                let _ = self.sim.kill().await;
            }
        }
        let sim = std::iter::once(&mut self.sim);
        stop_children(
            sim.chain(self.nodes.iter_mut().map(|n| &mut n.child))
                .collect(),
        )
        .await;
    }
}

/// SIGINT to every child still running, SIGKILL after 5 s; returns once every one
/// has exited.
async fn stop_children(mut children: Vec<&mut Child>) {
    for c in &children {
        interrupt(c);
    }
    let all = async {
        for c in children.iter_mut() {
            let _ = c.wait().await;
        }
    };
    if tokio::time::timeout(Duration::from_secs(5), all)
        .await
        .is_err()
    {
        tracing::warn!("nodes still running 5 s after SIGINT: killing them");
        for c in children.iter_mut() {
            let _ = c.kill().await;
        }
    }
}

/// The nodes `processes` hold (a container counts its nodes).
fn member_count(processes: &[NodeProcess]) -> usize {
    processes.iter().map(|n| n.members.len()).sum()
}

/// The index and exit status of a process of `processes` that has exited.
fn first_exited(processes: &mut [NodeProcess]) -> Option<(usize, std::process::ExitStatus)> {
    processes
        .iter_mut()
        .enumerate()
        .find_map(|(i, n)| n.child.try_wait().ok().flatten().map(|s| (i, s)))
}
