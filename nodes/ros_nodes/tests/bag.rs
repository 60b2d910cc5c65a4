//! Recording over DDS: a lockstep launch's bag gives the launch's metrics,
//! and a replayed bag, re-recorded, gives the same messages. Every test opens DDS
//! participants, so each is ignored by default and runs inside the private
//! loopback-only network namespace:
//!
//! ```sh
//! bash tests/netns.sh cargo test -p hcas_ros_nodes --test bag -- --include-ignored
//! ```

use std::path::{Path, PathBuf};
use std::time::Duration;

use hcas_bag::{report, Bag, BagOptions, BagWriter, QosDescription};
use hcas_msgs::msg::{
    ConflictStatus, HeadingRateCommand, Intent, ObstacleArray, ReferencePath, UavState,
};
use hcas_msgs::rosgraph_msgs::msg::Clock;
use hcas_msgs::visualization_msgs::msg::MarkerArray;
use hcas_ros::{Network, Shutdown};
use hcas_ros_nodes::launch::{self, LaunchConfig, NodeProgram};
use hcas_ros_nodes::recorder::{BagTarget, RecordTopic, Recorder, RecorderConfig};
use hcas_ros_nodes::replay::{replay, ReplayConfig};

const REPO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

fn repo(p: &str) -> PathBuf {
    Path::new(REPO).join(p)
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hcas-bag-dds-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn config(domain: u16, steps: u64, work: &Path) -> LaunchConfig {
    let program = NodeProgram::Binaries {
        dir: Path::new(env!("CARGO_BIN_EXE_sensing_sim"))
            .parent()
            .unwrap()
            .to_path_buf(),
    };
    LaunchConfig {
        steps: Some(steps),
        domain_id: Some(domain),
        ..LaunchConfig::new(
            program,
            repo("params/scenarios/paper.yaml"),
            vec![repo("params/paper.yaml")],
            work.to_path_buf(),
        )
    }
}

/// The steps a topic's messages are of, in order, each once (lockstep resends dropped).
fn steps_of<M: hcas_msgs::RosMessage>(bag: &Bag, topic: &str, step: fn(&M) -> u64) -> Vec<u64> {
    let msgs = bag
        .decode::<M>(topic)
        .unwrap_or_else(|e| panic!("{topic}: {e}"));
    dedup(msgs.iter().map(|m| step(&m.msg)).collect())
}

fn dedup(mut steps: Vec<u64>) -> Vec<u64> {
    steps.dedup();
    steps
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "opens DDS participants: run inside tests/netns.sh"]
async fn a_recorded_lockstep_launch_reports_the_launch_metrics() {
    let dir = tmp("launch");
    let steps = 40;
    // `-a`: /viz too.
    let l = launch::start_recorded_with(
        &config(71, steps, &dir.join("work")),
        &dir.join("bags"),
        &hcas_ros_nodes::topic_filter::TopicFilter::default().with_all(true),
        BagOptions::default(),
    )
    .unwrap_or_else(|e| panic!("launch: {e:#}"));
    let path = l.bag_path().unwrap().to_path_buf();
    assert!(path.starts_with(dir.join("bags")));
    assert!(
        path.file_name()
            .unwrap()
            .to_str()
            .unwrap()
            .starts_with("paper-"),
        "{path:?}"
    );
    let (summary, bag) = tokio::time::timeout(Duration::from_secs(240), l.wait_recorded(|_| {}))
        .await
        .expect("the launch did not finish in 240 s")
        .unwrap_or_else(|e| panic!("launch: {e:#}"));
    let written = bag.expect("a bag summary");
    assert_eq!(written.path, path);
    let bag = Bag::open(&path).unwrap();
    let r = report(&bag).unwrap_or_else(|e| panic!("{e}"));
    assert!(r.complete);
    assert_eq!(r.frames, steps + 1);
    assert_eq!(
        r.metrics, summary.metrics,
        "the bag's metrics are the launch's"
    );
    assert_eq!(r.run.seed, summary.seed);
    // Every step of every topic from step 0 (the recorder did not miss the start) to
    // the final state N (the end handshake: no node stopped before the recorder had it).
    let every_step: Vec<u64> = (0..=steps).collect();
    for id in 1..=5 {
        let topic = |t: &str| format!("/uav{id}/{t}");
        assert_eq!(
            steps_of::<UavState>(&bag, &topic("state"), |m| m.step),
            every_step
        );
        assert_eq!(
            steps_of::<ObstacleArray>(&bag, &topic("detections"), |m| m.step),
            every_step
        );
        // Published every step, recorded once per revision.
        let paths: Vec<(u64, u32)> = bag
            .decode::<ReferencePath>(&topic("reference_path"))
            .unwrap()
            .into_iter()
            .map(|m| (m.msg.step, m.msg.revision))
            .collect();
        assert_eq!(paths[0], (0, 0), "UAV {id}: the original path at step 0");
        assert!(
            paths.windows(2).all(|w| w[0].0 < w[1].0 && w[0].1 < w[1].1),
            "UAV {id}: one message per revision: {paths:?}"
        );
        assert_eq!(
            steps_of::<ConflictStatus>(&bag, &topic("conflicts"), |m| m.step),
            every_step
        );
        for t in ["cmd", "cmd/dmpc", "cmd/reactive", "cmd/track"] {
            assert_eq!(
                steps_of::<HeadingRateCommand>(&bag, &topic(t), |m| m.step),
                every_step
            );
        }
        let intents: Vec<u64> = bag
            .decode::<Intent>("/fleet/intent")
            .unwrap()
            .into_iter()
            .filter(|m| m.msg.state.uav_id == id)
            .map(|m| m.msg.step)
            .collect();
        assert_eq!(dedup(intents), every_step, "/fleet/intent of UAV {id}");
    }
    // /clock and /viz carry the step as their stamp, k·T.
    let step_of = |stamp: &hcas_msgs::builtin_interfaces::msg::Time| {
        (hcas_ros_nodes::messages::time_ns(stamp) as f64 * 1e-9 / r.run.period_s).round() as u64
    };
    let clock = bag.decode::<Clock>("/clock").unwrap();
    assert_eq!(step_of(&clock.last().unwrap().msg.clock), steps, "/clock");
    let viz = bag.decode::<MarkerArray>("/viz").unwrap();
    let last_viz = &viz.last().unwrap().msg.markers[0].header.stamp;
    assert_eq!(step_of(last_viz), steps, "/viz");
    let truth = bag.decode::<ObstacleArray>("/world/truth").unwrap();
    assert_eq!(truth.first().unwrap().msg.step, 0);
    // Receive times are log times, in order; the frames match the summary's.
    let f = hcas_bag::run_frames(&bag).unwrap();
    assert_eq!(f.frames, summary.frames);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "opens DDS participants: run inside tests/netns.sh"]
async fn a_replayed_bag_rerecorded_gives_the_same_messages() {
    let dir = tmp("replay");
    let src = dir.join("source.mcap");
    let qos = QosDescription::reliable(10);
    {
        let mut w = BagWriter::create(&src, BagOptions::default()).unwrap();
        for k in 0..30u64 {
            let t = k * 20_000_000;
            w.write(
                "/clock",
                &QosDescription::reliable(1),
                t,
                t,
                &hcas_msgs::rosgraph_msgs::msg::Clock {
                    clock: hcas_stack::convert::step_time(k, 0.02),
                },
            )
            .unwrap();
            let s = UavState {
                uav_id: 1,
                step: k,
                speed: 19.0,
                heading_rate: k as f64 * 0.01,
                ..Default::default()
            };
            w.write("/uav1/state", &qos, t, t, &s).unwrap();
            let o = ObstacleArray {
                step: k,
                ..Default::default()
            };
            w.write("/world/truth", &qos, t + 1000, t + 1000, &o)
                .unwrap();
        }
        w.finish().unwrap();
    }
    let source = Bag::open(&src).unwrap();
    let topics: Vec<RecordTopic> = source
        .channels()
        .iter()
        .map(|c| RecordTopic {
            topic: if c.topic == "/uav1/state" {
                "/replayed/state".into()
            } else {
                c.topic.clone()
            },
            type_name: hcas_bag::known_type(&c.type_name).unwrap().type_name,
            offered: c.qos().unwrap()[0],
            per_step: true,
            in_bag: true,
        })
        .collect();
    let out = dir.join("rerecorded.mcap");
    let mut rc = RecorderConfig {
        target: BagTarget::File(out.clone()),
        run_info: None,
        topics,
        handshake: None,
        domain_id: Some(72),
        network: Network::Loopback,
        wait_timeout: Duration::from_secs(10),
        options: BagOptions::default(),
        live: None,
    };
    rc.options.zstd = false;
    let mut rec = Recorder::start(rc).unwrap();
    rec.ready().await.unwrap();
    let cfg = ReplayConfig {
        rate: 2.0,
        remaps: vec![("/uav1/state".into(), "/replayed/state".into())],
        wait_for_subscribers: Some(Duration::from_secs(20)),
        delay: Duration::from_millis(500),
        domain_id: Some(72),
        ..ReplayConfig::default()
    };
    let stats = replay(&source, &cfg, &Shutdown::manual()).await.unwrap();
    assert_eq!(stats.messages.get("/replayed/state"), Some(&30));
    assert!((stats.span_s - 0.58).abs() < 0.01, "{}", stats.span_s);
    let summary = rec.finish().await.unwrap().expect("a bag was written");
    assert_eq!(summary.messages, 90);
    let again = Bag::open(&out).unwrap();
    for (from, to) in [
        ("/clock", "/clock"),
        ("/uav1/state", "/replayed/state"),
        ("/world/truth", "/world/truth"),
    ] {
        let a: Vec<Vec<u8>> = source
            .messages(Some(&[from]))
            .unwrap()
            .map(|m| m.unwrap().data)
            .collect();
        let b: Vec<Vec<u8>> = again
            .messages(Some(&[to]))
            .unwrap()
            .map(|m| m.unwrap().data)
            .collect();
        assert_eq!(a, b, "{from} → {to}: the same bytes in the same order");
        assert_eq!(
            again.channel(to).unwrap().type_name,
            source.channel(from).unwrap().type_name
        );
    }
    // The replay's timing: 20 ms recorded steps at rate 2 are ~10 ms apart.
    let t: Vec<u64> = again
        .messages(Some(&["/replayed/state"]))
        .unwrap()
        .map(|m| m.unwrap().log_time_ns)
        .collect();
    let span = (t[t.len() - 1] - t[0]) as f64 * 1e-9;
    assert!(
        span > 0.2 && span < 1.5,
        "replayed span {span} s (recorded 0.58 s at rate 2)"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "opens DDS participants: run inside tests/netns.sh"]
async fn a_recording_without_detections_uncompressed_still_reports_the_launch_metrics() {
    let dir = tmp("filtered");
    let steps = 20;
    let filter =
        hcas_ros_nodes::topic_filter::TopicFilter::new(vec![], None, Some("/uav[0-9]+/detections"))
            .unwrap();
    let options = hcas_bag::StoragePreset::None.apply(BagOptions::default());
    let l = launch::start_recorded_with(
        &config(74, steps, &dir.join("work")),
        &dir.join("bags"),
        &filter,
        options,
    )
    .unwrap_or_else(|e| panic!("launch: {e:#}"));
    let (summary, written) =
        tokio::time::timeout(Duration::from_secs(240), l.wait_recorded(|_| {}))
            .await
            .expect("the launch did not finish in 240 s")
            .unwrap_or_else(|e| panic!("launch: {e:#}"));
    let bag = Bag::open(&written.expect("a bag").path).unwrap();
    assert!(bag.channel("/viz").is_none(), "/viz left out by default");
    assert!(bag.channel("/uav2/detections").is_none(), "-x left it out");
    assert!(bag.channel("/uav1/state").is_some());
    let compression = bag.chunk_compression().expect("indexed");
    assert_eq!(
        compression.keys().collect::<Vec<_>>(),
        [""],
        "{compression:?}"
    );
    let r = report(&bag).unwrap_or_else(|e| panic!("{e}"));
    assert!(r.complete);
    assert_eq!(r.metrics, summary.metrics);
}
