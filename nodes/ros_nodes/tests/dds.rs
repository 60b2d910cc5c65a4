//! The six nodes over real DDS, launched as separate processes. Every test here opens
//! DDS participants, so each is ignored by default and runs inside a private
//! loopback-only network namespace:
//!
//! ```sh
//! bash tests/netns.sh cargo test -p hcas_ros_nodes -- --include-ignored
//! ```
//!
//! Each test uses its own DDS domain, so they may run in parallel.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use hcas_core::params::{ParamError, ParamFile, ParamSet, ParamValue};
use hcas_core::scenario::Scenario;
use hcas_core::Layer;
use hcas_experiment::{run, RunConfig};
use hcas_msgs::msg::{
    Conflict, ConflictStatus, HeadingRateCommand, Intent, Obstacle, ObstacleArray, ReferencePath,
    ReferenceRevision, State2D, UavState,
};
use hcas_ros::{Network, RosNode};
use hcas_ros_nodes::launch::{self, LaunchConfig, NodeProgram, Processes};
use hcas_ros_nodes::summary::RunSummary;
use hcas_stack::FleetParams;

const REPO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

fn repo(p: &str) -> PathBuf {
    Path::new(REPO).join(p)
}

fn binaries() -> NodeProgram {
    NodeProgram::Binaries {
        dir: Path::new(env!("CARGO_BIN_EXE_sensing_sim"))
            .parent()
            .unwrap()
            .to_path_buf(),
    }
}

fn config(scenario: &str, domain: u16, steps: u64, name: &str) -> LaunchConfig {
    LaunchConfig {
        steps: Some(steps),
        domain_id: Some(domain),
        ..LaunchConfig::new(
            binaries(),
            repo(scenario),
            vec![repo("params/paper.yaml")],
            std::env::temp_dir().join(format!("hcas-test-{name}-{}", std::process::id())),
        )
    }
}

fn in_process(
    scenario: &str,
    steps: u64,
    overrides: &[(String, ParamValue)],
) -> hcas_experiment::RunOutput {
    let files = [ParamFile::load(&repo("params/paper.yaml")).unwrap()];
    let spec = hcas_core::scenario::ScenarioFile::load(&repo(scenario)).unwrap();
    let params = FleetParams::resolve(&files, overrides, &spec.uav_ids()).unwrap();
    let scenario = Scenario::build(spec, scenario, &params.sim.vehicle).unwrap();
    let cfg = RunConfig {
        policy: None,
        sensing: scenario.spec.sensing,
        steps,
        seed: scenario.spec.seed,
        keep_frames: true,
    };
    run(&scenario, &params, &cfg, |_| {}).unwrap()
}

async fn launch_and_wait(cfg: &LaunchConfig, limit_s: u64) -> RunSummary {
    let l = launch::start(cfg).unwrap_or_else(|e| panic!("launch: {e:#}"));
    tokio::time::timeout(Duration::from_secs(limit_s), l.wait(|_| {}))
        .await
        .unwrap_or_else(|_| panic!("the launch did not finish within {limit_s} s"))
        .unwrap_or_else(|e| panic!("launch: {e:#}"))
}

/// Waits (at most 300 s) for launch `l` to finish, keeping `step` at the step reached.
async fn wait_watching(l: launch::Launch, step: &AtomicU64) -> RunSummary {
    tokio::time::timeout(
        Duration::from_secs(300),
        l.wait(|k| step.store(k, Ordering::Relaxed)),
    )
    .await
    .expect("the launch did not finish within 300 s")
    .unwrap_or_else(|e| panic!("launch: {e:#}"))
}

/// The DDS run `dds` flew exactly the in-process run `local`: every UAV's layer,

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "opens DDS participants: run inside tests/netns.sh"]
async fn a_layer_node_paused_for_5_s_mid_run_changes_nothing() {
    const STEPS: u64 = 150;
    let mut cfg = config("params/scenarios/paper.yaml", 44, STEPS, "paused");
    // The paused process holds that one node.
    cfg.processes = Processes::PerNode;
    let l = launch::start(&cfg).unwrap_or_else(|e| panic!("launch: {e:#}"));
    let pid = l
        .nodes
        .iter()
        .find(|n| n.fqn == "/uav2/dmpc_controller")
        .and_then(|n| n.child.id())
        .expect("/uav2/dmpc_controller runs") as libc::pid_t;
    let step = Arc::new(AtomicU64::new(0));
    let seen = Arc::clone(&step);
    let pause = tokio::spawn(async move {
        while seen.load(Ordering::Relaxed) < 40 {
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        // SAFETY: kill(2) on a child of this process, with a valid signal.
        unsafe { libc::kill(pid, libc::SIGSTOP) };
        tokio::time::sleep(Duration::from_secs(5)).await;
        unsafe { libc::kill(pid, libc::SIGCONT) };
    });
    let dds = wait_watching(l, &step).await;
    pause.await.unwrap();
    let local = in_process("params/scenarios/paper.yaml", STEPS, &[]);
    assert_same_run(&dds, &local);
}

/// state and command at every step (to 1e-9), and the same metrics.
fn assert_same_run(dds: &RunSummary, local: &hcas_experiment::RunOutput) {
    assert_eq!(dds.frames.len(), local.frames.len());
    let mut worst = 0.0f64;
    for (a, b) in dds.frames.iter().zip(&local.frames) {
        assert_eq!(a.step, b.step);
        for (u, v) in a.uavs.iter().zip(&b.uavs) {
            assert_eq!(
                (u.id, u.layer),
                (v.id, v.layer),
                "step {}: layer of UAV {}",
                a.step,
                u.id
            );
            for (x, y) in [
                (u.state.x, v.state.x),
                (u.state.y, v.state.y),
                (u.state.heading, v.state.heading),
                (u.heading_rate_rad_s, v.heading_rate_rad_s),
            ] {
                worst = worst.max((x - y).abs());
                assert!(
                    (x - y).abs() <= 1e-9,
                    "step {} UAV {}: DDS {x} vs in-process {y}",
                    a.step,
                    u.id
                );
            }
        }
    }
    eprintln!(
        "largest difference over {} steps: {worst:e}",
        local.frames.len()
    );
    let (m, n) = (&dds.metrics, &local.metrics);
    assert_eq!(
        (
            m.failures,
            m.uav_uav_failures,
            m.static_failures,
            m.dynamic_failures,
            &m.failure_events
        ),
        (
            n.failures,
            n.uav_uav_failures,
            n.static_failures,
            n.dynamic_failures,
            &n.failure_events
        )
    );
    assert!((m.min_separation_m - n.min_separation_m).abs() <= 1e-9);
    assert!((m.distance_per_uav_m - n.distance_per_uav_m).abs() <= 1e-6);
    assert_eq!(m.layer_share, n.layer_share);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "opens DDS participants: run inside tests/netns.sh"]
async fn lockstep_dds_run_equals_the_in_process_run() {
    const STEPS: u64 = 600;
    let local = in_process("params/scenarios/paper.yaml", STEPS, &[]);
    // The run is not trivial: some layer other than tracking flew.
    assert!(
        local.metrics.layer_share[1..4].iter().sum::<f64>() > 0.0,
        "{:?}",
        local.metrics.layer_share
    );
    // However the nodes are put into processes: a process per node, a component
    // container per UAV (the default), one container for the whole fleet.
    for processes in Processes::ALL {
        let mut cfg = config(
            "params/scenarios/paper.yaml",
            41,
            STEPS,
            &format!("equal-{}", processes.name()),
        );
        cfg.processes = processes;
        let dds = launch_and_wait(&cfg, 600).await;
        assert_same_run(&dds, &local);
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "opens DDS participants: run inside tests/netns.sh"]
async fn a_lockstep_launch_over_a_lossy_late_link_equals_the_in_process_run() {
    // 30 % of intent deliveries lost and every intent 0.5 s late: each node keeps what
    // its UAV's end of the link delivers, from the run's seed, as the in-process
    // runner's links do.
    const STEPS: u64 = 600;
    let overrides = vec![
        ("comm.loss_probability".to_string(), ParamValue::Double(0.3)),
        ("comm.delay_s".to_string(), ParamValue::Double(0.5)),
    ];
    let local = in_process("params/scenarios/paper.yaml", STEPS, &overrides);
    // The link changes the run: some UAV flies otherwise than over a perfect link.
    let perfect = in_process("params/scenarios/paper.yaml", STEPS, &[]);
    let moved = perfect
        .frames
        .iter()
        .zip(&local.frames)
        .flat_map(|(a, b)| a.uavs.iter().zip(&b.uavs))
        .map(|(u, v)| (u.state.x - v.state.x).hypot(u.state.y - v.state.y))
        .fold(0.0, f64::max);
    assert!(moved > 1.0, "the lossy link moved no UAV: {moved} m");
    let mut cfg = config("params/scenarios/paper.yaml", 50, STEPS, "lossy-link");
    cfg.processes = Processes::PerUav;
    cfg.overrides = overrides;
    let dds = launch_and_wait(&cfg, 600).await;
    assert_same_run(&dds, &local);
}

fn no_params(_: &ParamSet) -> Result<(), ParamError> {
    Ok(())
}

/// A node of the test itself on `domain`, over loopback, with no parameters.
fn test_node(name: &str, domain: u16) -> RosNode<()> {
    RosNode::builder(name)
        .domain_id(domain)
        .network(Network::Loopback)
        .install_signals(false)
        .args(Vec::<String>::new())
        .build(no_params)
        .unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "opens DDS participants: run inside tests/netns.sh"]
async fn bad_messages_on_every_kind_of_input_change_nothing() {
    const DOMAIN: u16 = 45;
    const STEPS: u64 = 150;
    let cfg = config("params/scenarios/paper.yaml", DOMAIN, STEPS, "hostile");
    // A foreign node publishing, a few steps ahead of the run, on every kind of input
    // topic, messages no node may use: a NaN command marked valid (on a layer's, the
    // tracking and the applied command topics), an unknown layer, a state at NaN, a
    // state of another UAV, an intent "from UAV 3" with an infinite prediction, an
    // obstacle of NaN radius, a conflict in an unknown region, a path at 1e300 m.
    let mut node = test_node("hostile", DOMAIN);
    let dmpc = node
        .publisher::<HeadingRateCommand>("/uav1/cmd/dmpc", 10)
        .unwrap();
    let reactive = node
        .publisher::<HeadingRateCommand>("/uav1/cmd/reactive", 10)
        .unwrap();
    let state = node.publisher::<UavState>("/uav2/state", 10).unwrap();
    let intent = node.publisher::<Intent>("/fleet/intent", 30).unwrap();
    let track = node
        .publisher::<HeadingRateCommand>("/uav3/cmd/track", 10)
        .unwrap();
    let applied = node
        .publisher::<HeadingRateCommand>("/uav4/cmd", 10)
        .unwrap();
    let detections = node
        .publisher::<ObstacleArray>("/uav5/detections", 10)
        .unwrap();
    let conflicts = node
        .publisher::<ConflictStatus>("/uav1/conflicts", 10)
        .unwrap();
    // Transient-local like the planner's, so that it matches the readers.
    let reference = node
        .publisher_with_qos::<ReferencePath>("/uav2/reference_path", hcas_ros::latched(10))
        .unwrap();
    let revision = node
        .publisher::<ReferenceRevision>("/uav2/reference_revision", 10)
        .unwrap();
    let step = Arc::new(AtomicU64::new(0));
    let seen = Arc::clone(&step);
    let hostile = tokio::spawn(async move {
        let mut sent = 0u64;
        loop {
            let now = seen.load(Ordering::Relaxed);
            for k in now..now + 5 {
                let nan_cmd = HeadingRateCommand {
                    uav_id: 1,
                    step: k,
                    layer: HeadingRateCommand::DMPC,
                    heading_rate: f64::NAN,
                    valid: true,
                    ..Default::default()
                };
                let bad_layer = HeadingRateCommand {
                    uav_id: 1,
                    step: k,
                    layer: 9,
                    heading_rate: 0.3,
                    valid: true,
                    ..Default::default()
                };
                let mut nan_state = UavState {
                    uav_id: 2,
                    step: k,
                    speed: 25.0,
                    ..Default::default()
                };
                nan_state.pose.x = f64::NAN;
                let other_uav = UavState {
                    uav_id: 4,
                    step: k,
                    speed: 25.0,
                    ..Default::default()
                };
                let mut inf_intent = Intent {
                    uav_id: 3,
                    step: k,
                    dt: 0.1,
                    ..Default::default()
                };
                inf_intent.predicted.push(State2D {
                    x: f64::INFINITY,
                    ..Default::default()
                });
                let mut nan_obstacle = ObstacleArray {
                    uav_id: 5,
                    step: k,
                    ..Default::default()
                };
                nan_obstacle.obstacles.push(Obstacle {
                    radius: f64::NAN,
                    ..Default::default()
                });
                let bad_region = ConflictStatus {
                    uav_id: 1,
                    step: k,
                    inner: true,
                    conflicts: vec![Conflict {
                        region: 7,
                        ..Default::default()
                    }],
                    ..Default::default()
                };
                let mut huge_path = ReferencePath {
                    uav_id: 2,
                    step: k,
                    spacing: 1e300,
                    ..Default::default()
                };
                huge_path.points.push(State2D {
                    x: 1e300,
                    ..Default::default()
                });
                let _ = dmpc.publish_async(nan_cmd.clone()).await;
                let _ = reactive.publish_async(bad_layer).await;
                let _ = state.publish_async(nan_state).await;
                let _ = state.publish_async(other_uav).await;
                let _ = intent.publish_async(inf_intent).await;
                let _ = track
                    .publish_async(HeadingRateCommand {
                        uav_id: 3,
                        ..nan_cmd.clone()
                    })
                    .await;
                let _ = applied
                    .publish_async(HeadingRateCommand {
                        uav_id: 4,
                        ..nan_cmd
                    })
                    .await;
                let _ = detections.publish_async(nan_obstacle).await;
                let _ = conflicts.publish_async(bad_region).await;
                let _ = reference.publish_async(huge_path).await;
                let _ = revision
                    .publish_async(ReferenceRevision {
                        uav_id: 3,
                        step: k,
                        revision: 7,
                        ..Default::default()
                    })
                    .await;
                sent += 11;
            }
            if now >= STEPS {
                return sent;
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    });
    let dds = wait_watching(
        launch::start(&cfg).unwrap_or_else(|e| panic!("launch: {e:#}")),
        &step,
    )
    .await;
    step.store(STEPS, Ordering::Relaxed);
    let sent = hostile.await.unwrap();
    assert!(sent > 0);
    let local = in_process("params/scenarios/paper.yaml", STEPS, &[]);
    assert_same_run(&dds, &local);
    node.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "opens DDS participants: run inside tests/netns.sh"]
async fn foreign_writers_of_valid_messages_change_nothing_and_are_counted() {
    const DOMAIN: u16 = 46;
    const STEPS: u64 = 150;
    let cfg = config("params/scenarios/paper.yaml", DOMAIN, STEPS, "foreign");
    // A node that is not the owner of any of these topics publishing, a few steps
    // ahead, messages each owner could have sent: full turns for UAV 1 from its DMPC
    // layer and its arbiter, an intent "from UAV 3" turning through the fleet, and a
    // sample of another type (bytes that do not decode as a command).
    let mut node = test_node("foreign", DOMAIN);
    let dmpc = node
        .publisher::<HeadingRateCommand>("/uav1/cmd/dmpc", 10)
        .unwrap();
    let cmd = node
        .publisher::<HeadingRateCommand>("/uav1/cmd", 10)
        .unwrap();
    let intent = node.publisher::<Intent>("/fleet/intent", 30).unwrap();
    let garbage = node
        .publisher::<hcas_msgs::std_msgs::msg::Header>("/uav1/cmd/reactive", 10)
        .unwrap();
    let step = Arc::new(AtomicU64::new(0));
    let seen = Arc::clone(&step);
    let foreign = tokio::spawn(async move {
        let mut sent = 0u64;
        loop {
            let now = seen.load(Ordering::Relaxed);
            for k in now..now + 5 {
                let turn = |layer| HeadingRateCommand {
                    uav_id: 1,
                    step: k,
                    layer,
                    heading_rate: 0.6,
                    valid: true,
                    ..Default::default()
                };
                let mut fake = Intent {
                    uav_id: 3,
                    step: k,
                    dt: 0.1,
                    ..Default::default()
                };
                fake.predicted = (0..20)
                    .map(|i| State2D {
                        x: 100.0 + 2.5 * f64::from(i),
                        y: 0.0,
                        heading: 0.0,
                    })
                    .collect();
                let _ = dmpc.publish_async(turn(HeadingRateCommand::DMPC)).await;
                let _ = cmd.publish_async(turn(HeadingRateCommand::TRACK)).await;
                let _ = intent.publish_async(fake).await;
                let _ = garbage.publish_async(Default::default()).await;
                sent += 4;
            }
            if now >= STEPS {
                return sent;
            }
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    });
    let bag_dir = cfg.work_dir.join("bags");
    let l = launch::start_recorded(&cfg, &bag_dir).unwrap_or_else(|e| panic!("launch: {e:#}"));
    let (dds, bag) = tokio::time::timeout(
        Duration::from_secs(300),
        l.wait_recorded(|k| step.store(k, Ordering::Relaxed)),
    )
    .await
    .expect("the launch did not finish within 300 s")
    .unwrap_or_else(|e| panic!("launch: {e:#}"));
    step.store(STEPS, Ordering::Relaxed);
    assert!(foreign.await.unwrap() > 0);
    let local = in_process("params/scenarios/paper.yaml", STEPS, &[]);
    assert_same_run(&dds, &local);
    // Each owner's readers said what they dropped, and the bag holds it.
    let bag = hcas_bag::Bag::open(&bag.expect("recorded").path).unwrap();
    let nodes = hcas_ros_nodes::diagnostics::bag_reports(&bag)
        .unwrap()
        .expect("the bag has /diagnostics");
    let count = |node: &str, topic: &str, reason: &str| {
        nodes
            .iter()
            .filter(|n| n.node == node)
            .flat_map(|n| n.counts.iter())
            .filter(|(t, r, _)| t == topic && r == reason)
            .map(|(_, _, c)| *c)
            .sum::<u64>()
    };
    assert_eq!(nodes.len(), 26, "every node reports: {nodes:?}");
    assert!(
        count("/uav1/arbiter", "/uav1/cmd/dmpc", "foreign writer") > 0,
        "{nodes:?}"
    );
    assert!(
        count("/uav1/arbiter", "/uav1/cmd/reactive", "unreadable") > 0,
        "{nodes:?}"
    );
    assert!(
        count("/sensing_sim", "/uav1/cmd", "foreign writer") > 0,
        "{nodes:?}"
    );
    for i in 1..=5 {
        let node = format!("/uav{i}/conflict_detector");
        assert!(
            count(&node, "/fleet/intent", "foreign writer") > 0,
            "{node}: {nodes:?}"
        );
    }
    // The arbiters' fallbacks, summed, are those of the in-process run.
    let fell: u64 = nodes
        .iter()
        .map(|n| n.counter(hcas_ros_nodes::diagnostics::STEPS_FELL_BACK))
        .sum();
    assert_eq!(fell, local.stats.fallbacks, "{nodes:?}");
    node.shutdown().await;
}

/// The heading rate the replacement inner layer commands (no layer of ours gives it).
const SWAPPED_RATE: f64 = 0.4321;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "opens DDS participants: run inside tests/netns.sh"]
async fn a_remapped_inner_layer_is_the_one_applied() {
    const DOMAIN: u16 = 42;
    let mut cfg = config("params/scenarios/paper.yaml", DOMAIN, 600, "remap");
    cfg.ros_args = vec!["-r".into(), "arbiter:cmd/reactive:=cmd/reactive_alt".into()];
    // The replacement: answers every UAV's conflicts of step k with SWAPPED_RATE
    // (valid only in inner conflicts, as an inner layer does).
    let mut node = test_node("reactive_alt", DOMAIN);
    let ids = [1u32, 2, 3, 4, 5];
    let mut subs = Vec::new();
    let mut pubs = Vec::new();
    for id in ids {
        subs.push(
            node.subscription::<ConflictStatus>(&format!("/uav{id}/conflicts"), 10)
                .unwrap(),
        );
        pubs.push(
            node.publisher::<HeadingRateCommand>(&format!("/uav{id}/cmd/reactive_alt"), 10)
                .unwrap(),
        );
    }
    let replacement = tokio::spawn(async move {
        loop {
            let (m, i, _) =
                futures::future::select_all(subs.iter().map(|s| Box::pin(s.recv()))).await;
            let Ok(status) = m else { break };
            let cmd = HeadingRateCommand {
                header: status.header.clone(),
                uav_id: status.uav_id,
                step: status.step,
                layer: HeadingRateCommand::REACTIVE,
                heading_rate: SWAPPED_RATE,
                valid: status.inner,
                ..Default::default()
            };
            if pubs[i].publish_async(cmd).await.is_err() {
                break;
            }
        }
    });
    let summary = launch_and_wait(&cfg, 600).await;
    replacement.abort();
    let reactive: Vec<f64> = summary
        .frames
        .iter()
        .flat_map(|f| f.uavs.iter())
        .filter(|u| u.layer == Layer::Reactive)
        .map(|u| u.heading_rate_rad_s)
        .collect();
    assert!(
        !reactive.is_empty(),
        "no inner conflict was resolved in 600 steps"
    );
    assert!(
        reactive.iter().all(|&u| u == SWAPPED_RATE),
        "applied inner commands that are not the replacement's: {:?}",
        reactive
            .iter()
            .filter(|&&u| u != SWAPPED_RATE)
            .collect::<Vec<_>>()
    );
    node.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "opens DDS participants: run inside tests/netns.sh"]
async fn realtime_arbiter_falls_back_when_the_dmpc_dies() {
    const DOMAIN: u16 = 43;
    const STEPS: u64 = 300;
    let mut cfg = config(
        "tests/scenarios/head_on_pair.yaml",
        DOMAIN,
        STEPS,
        "realtime",
    );
    cfg.overrides = vec![(
        "stepping.mode".into(),
        ParamValue::String("realtime".into()),
    )];
    // The killed process holds that one node.
    cfg.processes = Processes::PerNode;
    let mut watcher = test_node("cmd_watch", DOMAIN);
    let cmds = watcher
        .subscription::<HeadingRateCommand>("/uav1/cmd", 50)
        .unwrap();
    let mut l = launch::start(&cfg).unwrap();
    let dmpc = l
        .nodes
        .iter_mut()
        .find(|n| n.fqn == "/uav1/dmpc_controller")
        .map(|n| n.child.id().unwrap())
        .unwrap();
    let mut arrivals: Vec<(Instant, HeadingRateCommand)> = Vec::new();
    let mut killed_at = None;
    let run = tokio::spawn(async move { l.wait(|_| {}).await });
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(STEPS / 10 + 20) {
        match tokio::time::timeout(Duration::from_millis(500), cmds.recv()).await {
            Ok(Ok(m)) => {
                if killed_at.is_none() && m.step >= 100 {
                    // SAFETY: kill(2) on our child's pid.
                    unsafe { libc::kill(dmpc as libc::pid_t, libc::SIGKILL) };
                    killed_at = Some((Instant::now(), m.step));
                }
                let last = m.step + 1 >= STEPS;
                arrivals.push((Instant::now(), m));
                if last {
                    break;
                }
            }
            Ok(Err(e)) => panic!("{e}"),
            Err(_) if run.is_finished() => break,
            Err(_) => {}
        }
    }
    let summary = tokio::time::timeout(Duration::from_secs(120), run)
        .await
        .expect("the launch did not end within 120 s of the watch")
        .unwrap()
        .unwrap_or_else(|e| panic!("launch: {e:#}"));
    let (t_kill, k_kill) = killed_at.expect("the run reached step 100");
    let after: Vec<&(Instant, HeadingRateCommand)> = arrivals
        .iter()
        .filter(|(t, _)| *t > t_kill + Duration::from_secs(1))
        .collect();
    assert!(
        after.len() > 100,
        "cmd kept coming after the kill: {} messages",
        after.len()
    );
    // Every period a cmd (gaps well under a second), and never from the dead DMPC.
    for w in after.windows(2) {
        assert!(
            w[1].0 - w[0].0 < Duration::from_millis(500),
            "cmd gap {:?} at step {}",
            w[1].0 - w[0].0,
            w[1].1.step
        );
    }
    assert!(after
        .iter()
        .all(|(_, m)| m.layer != HeadingRateCommand::DMPC));
    eprintln!(
        "killed at step {k_kill}; min UAV separation {:.1} m",
        summary.metrics.min_uav_separation_m
    );
    assert!(
        summary.metrics.min_uav_separation_m > 30.0,
        "{:?}",
        summary.metrics
    );
    assert_eq!(summary.metrics.failures, 0);
    // The launcher saw it go within a period or two, and says so.
    let [lost] = &summary.lost_nodes[..] else {
        panic!("lost nodes: {:?}", summary.lost_nodes)
    };
    assert_eq!(lost.node, "/uav1/dmpc_controller");
    assert!(
        lost.status.contains("SIGKILL") || lost.status.contains('9'),
        "{lost:?}"
    );
    assert!(
        (k_kill..=k_kill + 3).contains(&lost.lost_at_step),
        "killed at step {k_kill}, seen gone at {}",
        lost.lost_at_step
    );
    assert_eq!(lost.respawned_at_step, None);
    assert_eq!(lost.steps_without, STEPS - lost.lost_at_step);
    drop(cmds);
    watcher.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "opens DDS participants: run inside tests/netns.sh"]
async fn realtime_respawn_restarts_a_dead_node_and_it_rejoins() {
    const DOMAIN: u16 = 47;
    const STEPS: u64 = 250;
    let mut cfg = config(
        "tests/scenarios/head_on_pair.yaml",
        DOMAIN,
        STEPS,
        "respawn",
    );
    cfg.overrides = vec![(
        "stepping.mode".into(),
        ParamValue::String("realtime".into()),
    )];
    // The killed process holds that one node.
    cfg.processes = Processes::PerNode;
    cfg.respawn = true;
    let mut watcher = test_node("dmpc_watch", DOMAIN);
    let dmpc_out = watcher
        .subscription::<HeadingRateCommand>("/uav1/cmd/dmpc", 50)
        .unwrap();
    let diagnostics = watcher
        .subscription::<hcas_msgs::diagnostic_msgs::msg::DiagnosticArray>(
            hcas_ros_nodes::diagnostics::TOPIC,
            1000,
        )
        .unwrap();
    // Every status the nodes publish, until told to stop.
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let statuses = tokio::spawn(async move {
        let mut arrays = Vec::new();
        tokio::pin!(stopped);
        loop {
            tokio::select! {
                _ = &mut stopped => break,
                a = diagnostics.recv() => arrays.push(a.unwrap()),
            }
        }
        drop(diagnostics);
        arrays
    });
    let l = launch::start(&cfg).unwrap();
    let pid = l
        .nodes
        .iter()
        .find(|n| n.fqn == "/uav1/dmpc_controller")
        .and_then(|n| n.child.id())
        .unwrap();
    let run = tokio::spawn(async move { l.wait(|_| {}).await });
    let mut killed_at = None;
    let mut after_kill: Vec<u64> = Vec::new();
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(STEPS / 10 + 20) {
        match tokio::time::timeout(Duration::from_millis(500), dmpc_out.recv()).await {
            Ok(Ok(m)) => match killed_at {
                None if m.step >= 50 => {
                    // SAFETY: kill(2) on our child's pid.
                    unsafe { libc::kill(pid as libc::pid_t, libc::SIGKILL) };
                    killed_at = Some(m.step);
                }
                Some(_) => after_kill.push(m.step),
                None => {}
            },
            Ok(Err(e)) => panic!("{e}"),
            Err(_) if run.is_finished() => break,
            Err(_) => {}
        }
    }
    let summary = tokio::time::timeout(Duration::from_secs(120), run)
        .await
        .expect("the launch did not end within 120 s of the watch")
        .unwrap()
        .unwrap_or_else(|e| panic!("launch: {e:#}"));
    let k_kill = killed_at.expect("the run reached step 50");
    let [lost] = &summary.lost_nodes[..] else {
        panic!("lost nodes: {:?}", summary.lost_nodes)
    };
    let back = lost.respawned_at_step.expect("respawned");
    assert!(
        back > k_kill && back < k_kill + 40,
        "killed at {k_kill}, back at {back}"
    );
    assert_eq!(lost.steps_without, back - lost.lost_at_step);
    // The new process answers again, steps after its start.
    assert!(
        after_kill.iter().filter(|&&k| k > back + 10).count() > 50,
        "DMPC answers after the respawn at step {back}: {after_kill:?}"
    );
    // The arbiter counted the steps it decided without the DMPC it selected (killed
    // at step 50, while the pair's conflict is the DMPC's).
    tokio::time::sleep(Duration::from_secs(1)).await;
    stop.send(()).unwrap();
    let arrays = statuses.await.unwrap();
    let reports = hcas_ros_nodes::diagnostics::node_reports(&arrays);
    let arbiter = reports
        .iter()
        .find(|r| r.node == "/uav1/arbiter")
        .unwrap_or_else(|| panic!("no final status of /uav1/arbiter: {reports:?}"));
    assert!(
        arbiter.counter(hcas_ros_nodes::diagnostics::STEPS_FELL_BACK) > 0,
        "{arbiter:?}"
    );
    drop(dmpc_out);
    watcher.shutdown().await;
}

/// Runs `ip ARGS` (in the calling thread's network namespace), panicking on failure.
fn ip(args: &str) {
    let out = std::process::Command::new("ip")
        .args(args.split_whitespace())
        .output()
        .unwrap_or_else(|e| panic!("ip {args}: {e}"));
    assert!(
        out.status.success(),
        "ip {args}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Gives the calling thread a network namespace of its own, a "host" `n` of the
/// test's bridge `hcas-br0`: its end `h<n>` of a veth pair (moved in by the test's
/// namespace, which holds the other end on the bridge) as 10.77.0.<n>/24, multicast
/// routed to it. The processes the thread starts live there.
fn become_host(
    n: u8,
    moved: &std::sync::mpsc::Sender<libc::pid_t>,
    ready: &std::sync::mpsc::Receiver<()>,
) {
    // SAFETY: unshare(2) and gettid(2) affect only the calling thread.
    let rc = unsafe { libc::unshare(libc::CLONE_NEWNET) };
    assert_eq!(rc, 0, "unshare: {}", std::io::Error::last_os_error());
    let ns = |p: &str| std::fs::read_link(p).unwrap();
    assert_ne!(ns("/proc/thread-self/ns/net"), ns("/proc/self/ns/net"));
    moved.send(unsafe { libc::gettid() }).unwrap();
    ready.recv().unwrap();
    ip("link set lo up");
    ip(&format!("addr add 10.77.0.{n}/24 dev h{n}"));
    ip(&format!("link set h{n} multicast on"));
    ip(&format!("link set h{n} up"));
    ip(&format!("route add 224.0.0.0/4 dev h{n}"));
}

#[test]
#[ignore = "opens DDS participants: run inside tests/netns.sh (creates namespaces and a bridge)"]
fn a_fleet_over_three_hosts_flies_the_in_process_run() {
    const STEPS: u64 = 300;
    // Host 1 runs the simulator and UAVs 1–2, host 2 UAVs 3–4, host 3 UAV 5; they
    // discover each other over the bridge only (`network`: every interface).
    ip("link add hcas-br0 type bridge");
    ip("link set hcas-br0 up");
    let mut cfg = config("params/scenarios/paper.yaml", 48, STEPS, "hosts");
    cfg.network = true;
    let (stop_tx, stop_rx) = tokio::sync::watch::channel(false);
    let mut hosts = Vec::new();
    for (n, uavs) in [(1u8, vec![1, 2]), (2, vec![3, 4]), (3, vec![5])] {
        ip(&format!("link add v{n} type veth peer name h{n}"));
        ip(&format!("link set v{n} master hcas-br0"));
        ip(&format!("link set v{n} up"));
        let (moved_tx, moved_rx) = std::sync::mpsc::channel();
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let mut cfg = cfg.clone();
        cfg.uavs = Some(uavs);
        cfg.work_dir = cfg.work_dir.join(format!("host{n}"));
        let mut stop = stop_rx.clone();
        hosts.push(std::thread::spawn(move || {
            become_host(n, &moved_tx, &ready_rx);
            let rt = tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build()
                .unwrap();
            rt.block_on(async {
                if n == 1 {
                    Some(launch_and_wait(&cfg, 600).await)
                } else {
                    let part =
                        launch::start_part(&cfg).unwrap_or_else(|e| panic!("host {n}: {e:#}"));
                    part.serve_until(async {
                        let _ = stop.wait_for(|s| *s).await;
                    })
                    .await
                    .unwrap_or_else(|e| panic!("host {n}: {e:#}"));
                    None
                }
            })
        }));
        let tid = moved_rx.recv().unwrap();
        ip(&format!("link set h{n} netns {tid}"));
        ready_tx.send(()).unwrap();
    }
    let mut hosts = hosts.into_iter();
    let dds = hosts
        .next()
        .unwrap()
        .join()
        .unwrap()
        .expect("host 1's summary");
    stop_tx.send(true).unwrap();
    for h in hosts {
        h.join().unwrap();
    }
    let local = in_process("params/scenarios/paper.yaml", STEPS, &[]);
    assert_same_run(&dds, &local);
}
