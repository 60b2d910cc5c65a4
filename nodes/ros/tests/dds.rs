//! The node host over real DDS. Every test that opens a DDS participant is ignored by
//! default and runs only inside a private loopback-only network namespace:
//!
//! ```sh
//! bash tests/netns.sh cargo test -p hcas_ros -- --include-ignored
//! ```
//!
//! Each test uses its own DDS domain, so the tests of this binary may run in parallel.

use std::collections::BTreeSet;
use std::io::{BufRead, BufReader, Read};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use hcas_core::params::{ParamError, ParamSet, ParamValue};
use hcas_msgs::builtin_interfaces::msg::Time;
use hcas_msgs::msg::{State2D, UavState};
use hcas_msgs::std_msgs::msg::Header;
use hcas_ros::clock::{time_from_secs, time_to_secs};
use hcas_ros::ros2_client::{Log, ParameterValue};
use hcas_ros::{ros_debug, ros_info, Network, RosNode};

const TEST_NODE: &str = env!("CARGO_BIN_EXE_hcas_ros_test_node");

fn no_params(_: &ParamSet) -> Result<(), ParamError> {
    Ok(())
}

fn node<P: Send + Sync + 'static>(
    name: &str,
    ns: &str,
    domain: u16,
    args: &[&str],
    parse: fn(&ParamSet) -> Result<P, ParamError>,
) -> RosNode<P> {
    RosNode::builder(name)
        .namespace(ns)
        .domain_id(domain)
        .network(Network::Loopback)
        .install_signals(false)
        .args(args.iter().copied())
        .build(parse)
        .unwrap_or_else(|e| panic!("node {ns}/{name}: {e}"))
}

async fn within<T>(secs: u64, what: &str, fut: impl std::future::Future<Output = T>) -> T {
    tokio::time::timeout(Duration::from_secs(secs), fut)
        .await
        .unwrap_or_else(|_| panic!("timed out after {secs} s: {what}"))
}

fn uav_state(step: u64) -> UavState {
    UavState {
        header: Header {
            stamp: Time {
                sec: 12,
                nanosec: 345_678_901,
            },
            frame_id: "world_enu".into(),
        },
        uav_id: 3,
        step,
        pose: State2D {
            x: -1234.5,
            y: 1e-300,
            heading: std::f64::consts::PI,
        },
        speed: 19.0,
        heading_rate: -0.6,
    }
}

/// The parameters of tests/bin/test_node.rs, with a relation across two keys.
#[derive(Debug)]
struct TestParams {
    gain: f64,
    count: i64,
    mode: &'static str,
}

fn test_params(p: &ParamSet) -> Result<TestParams, ParamError> {
    let gain = p.positive("gain", "1")?;
    let count = p.i64_where("count", "an integer ≥ 1", |c| c >= 1)?;
    let mode = p.choice("mode", &["echo", "scale"])?;
    if mode == "scale" && gain > 10.0 {
        return Err(p.invalid_relation("gain", "at most 10 when mode is scale"));
    }
    Ok(TestParams { gain, count, mode })
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs a private network namespace: run through tests/netns.sh"]
async fn uav_state_crosses_two_participants_over_a_remapped_topic() {
    let mut sim = node(
        "sim",
        "/uav1",
        31,
        &["--ros-args", "-r", "state:=/fleet/state_remapped"],
        no_params,
    );
    let mut listener = node("listener", "/", 31, &[], no_params);
    let out = sim.publisher::<UavState>("state", 10).unwrap();
    assert_eq!(out.topic(), "/fleet/state_remapped");
    let sub = listener
        .subscription::<UavState>("fleet/state_remapped", 100)
        .unwrap();
    assert_eq!(sub.topic(), "/fleet/state_remapped");
    // A relative name in namespace "/" (ros2-client alone would make it "rt//plain").
    let plain_out = listener.publisher::<UavState>("plain", 10).unwrap();
    let plain_in = sim.subscription::<UavState>("/plain", 10).unwrap();

    let t0 = Instant::now();
    within(
        10,
        "discovery of the remapped subscription",
        sim.wait_for_subscribers(&out, 1),
    )
    .await;
    let matched = t0.elapsed();
    let msg = uav_state(u64::MAX - 1);
    out.publish_async(msg.clone()).await.unwrap();
    let got = within(5, "first UavState", sub.recv()).await.unwrap();
    let first = t0.elapsed() - matched;
    assert_eq!(got, msg);
    eprintln!("two participants: matched after {matched:?}, first message {first:?} later");

    for k in 0..50 {
        out.publish_async(uav_state(k)).await.unwrap();
    }
    for k in 0..50 {
        let got = within(5, "the burst", sub.recv()).await.unwrap();
        assert_eq!(got, uav_state(k), "message {k} arrives intact and in order");
    }
    assert!(sub.try_recv().unwrap().is_none());

    within(
        10,
        "discovery of /plain",
        listener.wait_for_subscribers(&plain_out, 1),
    )
    .await;
    plain_out.publish(uav_state(7)).unwrap();
    assert_eq!(
        within(5, "/plain", plain_in.recv()).await.unwrap(),
        uav_state(7)
    );

    drop((out, sub, plain_out, plain_in));
    sim.shutdown().await;
    listener.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs a private network namespace: run through tests/netns.sh"]
async fn parameters_are_listed_got_and_set_over_the_services_with_validation() {
    let dir = std::env::temp_dir().join(format!("hcas_ros_dds_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("params.yaml");
    std::fs::write(
        &file,
        "/**:\n  ros__parameters:\n    gain: 2\n    count: 3\n    mode: echo\n    meant_for_another_node: 1\n\
         /tst/param_node:\n  ros__parameters:\n    count: 4\n",
    )
    .unwrap();
    let file = file.display().to_string();
    let server = node(
        "param_node",
        "/tst",
        33,
        &["--ros-args", "--params-file", &file, "-p", "mode:=scale"],
        test_params,
    );
    assert_eq!(
        (
            server.params().gain,
            server.params().count,
            server.params().mode
        ),
        (2.0, 4, "scale")
    );
    let mut watch = server.params_watch();
    let mut client_node = node("param_client", "/", 33, &[], no_params);
    let client = client_node.parameter_client("/tst/param_node").unwrap();
    within(
        10,
        "parameter services",
        client.wait_for_service(client_node.node()),
    )
    .await;

    let names: BTreeSet<String> = client.list().await.unwrap().into_iter().collect();
    let expected: BTreeSet<String> = ["count", "gain", "mode", "use_sim_time"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    assert_eq!(
        names, expected,
        "exactly what the parser reads, plus use_sim_time"
    );

    let values = client
        .get(&["gain", "count", "mode", "use_sim_time", "nope"])
        .await
        .unwrap();
    assert_eq!(
        values,
        vec![
            ParameterValue::Double(2.0), // `gain: 2` in the file, declared double: the parser takes doubles
            ParameterValue::Integer(4),
            ParameterValue::String("scale".into()),
            ParameterValue::Boolean(true),
            ParameterValue::NotSet,
        ]
    );

    assert_eq!(
        client
            .set("gain", ParameterValue::Double(5.0))
            .await
            .unwrap(),
        Ok(())
    );
    assert_eq!(server.params().gain, 5.0);
    assert!(watch.has_changed().unwrap());
    assert_eq!(watch.borrow_and_update().gain, 5.0);

    let rejected = client
        .set("gain", ParameterValue::Double(-1.0))
        .await
        .unwrap()
        .unwrap_err();
    assert!(
        rejected.contains("gain") && rejected.contains("a double > 0"),
        "{rejected}"
    );
    let rejected = client
        .set("gain", ParameterValue::Double(20.0))
        .await
        .unwrap()
        .unwrap_err();
    assert!(
        rejected.contains("at most 10 when mode is scale"),
        "{rejected}"
    );
    let rejected = client
        .set("gain", ParameterValue::Integer(3))
        .await
        .unwrap()
        .unwrap_err();
    assert!(rejected.to_lowercase().contains("type"), "{rejected}");
    let rejected = client
        .set("nope", ParameterValue::Integer(1))
        .await
        .unwrap()
        .unwrap_err();
    assert!(rejected.contains("undeclared"), "{rejected}");
    assert_eq!(server.params().gain, 5.0, "rejected sets change nothing");
    assert!(!watch.has_changed().unwrap());

    // The relation follows the current values: in mode echo the same gain is fine.
    assert_eq!(
        client
            .set("mode", ParameterValue::String("echo".into()))
            .await
            .unwrap(),
        Ok(())
    );
    assert_eq!(
        client
            .set("gain", ParameterValue::Double(20.0))
            .await
            .unwrap(),
        Ok(())
    );
    assert_eq!(
        client.get(&["gain"]).await.unwrap(),
        vec![ParameterValue::Double(20.0)]
    );
    assert_eq!(server.parameter("gain"), Some(ParamValue::Double(20.0)));
    assert_eq!((server.params().gain, server.params().mode), (20.0, "echo"));

    drop(client);
    client_node.shutdown().await;
    server.shutdown().await;
    let _ = std::fs::remove_dir_all(&dir);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs a private network namespace: run through tests/netns.sh"]
async fn rosgraph_clock_drives_the_sim_clock() {
    let mut sim = node("clock_sim", "/", 34, &[], no_params);
    let clock_out = sim.clock_publisher().unwrap();
    assert_eq!(clock_out.topic(), "/clock");
    let follower = node("follower", "/uav1", 34, &[], no_params);
    let wall = node(
        "wall",
        "/uav1",
        34,
        &["--ros-args", "-p", "use_sim_time:=false"],
        no_params,
    );
    let mut clock = follower.clock();
    assert_eq!(clock.now(), None);
    assert_eq!(
        follower.now(),
        Time::default(),
        "sim time reads 0 before the first /clock"
    );
    assert!(
        time_to_secs(&wall.now()) > 1.0e9,
        "without use_sim_time the node's time is the wall clock"
    );

    // The /clock reader is best-effort: publish until the first sample lands.
    let t0 = Instant::now();
    let target = time_from_secs(1.5);
    within(10, "first /clock", async {
        loop {
            clock_out.publish(target.clone()).unwrap();
            if tokio::time::timeout(Duration::from_millis(50), clock.wait_until(&target))
                .await
                .is_ok()
            {
                break;
            }
        }
    })
    .await;
    eprintln!("first /clock after {:?}", t0.elapsed());
    assert_eq!(follower.now(), target);

    for k in 0..=10 {
        clock_out
            .publish(time_from_secs(2.0 + 0.1 * f64::from(k)))
            .unwrap();
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    let end = time_from_secs(3.0);
    let reached = within(5, "/clock reaching 3.0 s", clock.wait_until(&end))
        .await
        .unwrap();
    assert_eq!(reached, end);
    assert_eq!(follower.now(), end);
    assert_eq!(
        wall.clock().now(),
        Some(end),
        "the clock is kept either way; use_sim_time picks what now() reads"
    );

    // On the wire /clock is rosgraph_msgs/msg/Clock, the type Fast DDS and Cyclone match on.
    let writers = follower.context().domain_participant().discovered_writers();
    let clock_types: BTreeSet<String> = writers
        .iter()
        .filter(|w| w.publication_topic_data.topic_name == "rt/clock")
        .map(|w| w.publication_topic_data.type_name.clone())
        .collect();
    assert_eq!(
        clock_types,
        BTreeSet::from(["rosgraph_msgs::msg::dds_::Clock_".to_string()])
    );

    drop(clock_out);
    for n in [sim, follower, wall] {
        n.shutdown().await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs a private network namespace: run through tests/netns.sh"]
async fn logger_writes_rosout_above_the_log_level() {
    // A node without parameters may pass a closure as its parser.
    let talker = node(
        "log_node",
        "/tst",
        35,
        &["--ros-args", "--log-level", "info"],
        |_| Ok(()),
    );
    let mut reader = node("log_reader", "/", 35, &[], no_params);
    let rosout = reader.context().get_rosout_topic();
    let sub = reader
        .node_mut()
        .create_subscription::<Log>(&rosout, None)
        .unwrap();
    within(
        10,
        "a /rosout writer",
        sub.wait_for_publisher(reader.node()),
    )
    .await;
    let log = talker.logger();
    assert_eq!(log.name(), "tst.log_node");
    ros_debug!(log, "below the level: never sent");
    ros_info!(log, "hello {}", 42);
    let got = within(5, "the rosout message", async {
        loop {
            let (m, _) = sub.async_take().await.unwrap();
            if m.name == "tst.log_node" {
                break m;
            }
        }
    })
    .await;
    assert_eq!((got.level, got.msg.as_str()), (Log::INFO, "hello 42"));
    assert!(got.file.ends_with("dds.rs"), "{}", got.file);
    drop(sub);
    reader.shutdown().await;
    talker.shutdown().await;
}

/// A running tests/bin/test_node.rs with its stdout lines and its stderr.
struct Proc {
    child: Child,
    lines: mpsc::Receiver<String>,
    stderr: std::thread::JoinHandle<String>,
}

impl Proc {
    fn spawn(domain: u16, args: &[&str]) -> Proc {
        let mut child = Command::new(TEST_NODE)
            .args(args)
            .env("ROS_DOMAIN_ID", domain.to_string())
            .env_remove("RUST_LOG")
            .env_remove("HCAS_DDS_NETWORK")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start hcas_ros_test_node");
        let out = child.stdout.take().unwrap();
        let mut err = child.stderr.take().unwrap();
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(out).lines().map_while(Result::ok) {
                let _ = tx.send(line);
            }
        });
        let stderr = std::thread::spawn(move || {
            let mut s = String::new();
            let _ = err.read_to_string(&mut s);
            s
        });
        Proc {
            child,
            lines,
            stderr,
        }
    }

    fn expect_line(&self, prefix: &str, secs: u64) -> String {
        let deadline = Instant::now() + Duration::from_secs(secs);
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(l) if l.starts_with(prefix) => return l,
                Ok(_) => continue,
                Err(_) => panic!("no line starting with '{prefix}' within {secs} s"),
            }
        }
    }

    fn signal(&self, sig: &str) {
        let ok = Command::new("kill")
            .args([sig, &self.child.id().to_string()])
            .status()
            .unwrap()
            .success();
        assert!(ok, "kill {sig}");
    }

    /// Waits for the exit (at most `secs`), returns the status code and stderr.
    fn wait(mut self, secs: u64) -> (Option<i32>, String, Duration) {
        let t0 = Instant::now();
        let status = loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                break s;
            }
            if t0.elapsed() > Duration::from_secs(secs) {
                let _ = self.child.kill();
                panic!("the node did not exit within {secs} s");
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        (status.code(), self.stderr.join().unwrap(), t0.elapsed())
    }
}

fn assert_no_error_lines(stderr: &str) {
    let bad: Vec<&str> = stderr
        .lines()
        .filter(|l| l.contains("ERROR") || l.contains("panicked"))
        .collect();
    assert!(bad.is_empty(), "error lines on stderr:\n{}", bad.join("\n"));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs a private network namespace: run through tests/netns.sh"]
async fn a_node_process_echoes_over_remapped_topics_and_exits_cleanly_on_sigint() {
    let proc = Proc::spawn(
        36,
        &[
            "--ros-args",
            "-r",
            "__ns:=/uav7",
            "-r",
            "in:=/feed",
            "-p",
            "gain:=2.0",
            "-p",
            "count:=1",
            "-p",
            "mode:=scale",
        ],
    );
    let mut me = node("driver", "/", 36, &[], no_params);
    let feed = me.publisher::<UavState>("feed", 10).unwrap();
    let back = me.subscription::<UavState>("/uav7/out", 10).unwrap();
    let clock = me.clock_publisher().unwrap();
    assert_eq!(proc.expect_line("ready", 20), "ready /uav7/test_node");
    let t0 = Instant::now();
    within(
        10,
        "the node's subscription to /feed",
        me.wait_for_subscribers(&feed, 1),
    )
    .await;
    within(
        10,
        "the node's publisher of /uav7/out",
        me.wait_for_publishers(&back, 1),
    )
    .await;
    eprintln!(
        "separate processes matched {:?} after the node was ready",
        t0.elapsed()
    );
    // Give the node a sim time to stamp with.
    let stamp = time_from_secs(42.25);
    for _ in 0..20 {
        clock.publish(stamp.clone()).unwrap();
        tokio::time::sleep(Duration::from_millis(20)).await;
    }

    let sent = uav_state(9);
    feed.publish_async(sent.clone()).await.unwrap();
    let got = within(5, "the echo", back.recv()).await.unwrap();
    let mut expected = sent;
    expected.heading_rate *= 2.0;
    expected.header.stamp = stamp;
    assert_eq!(got, expected);

    proc.signal("-INT");
    let (code, stderr, took) = proc.wait(5);
    eprintln!("SIGINT to exit: {took:?}");
    assert_eq!(code, Some(0), "stderr:\n{stderr}");
    assert!(
        stderr.contains("shutting down (Interrupt)"),
        "stderr:\n{stderr}"
    );
    assert_no_error_lines(&stderr);
    drop((feed, back, clock));
    me.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "needs a private network namespace: run through tests/netns.sh"]
async fn sigterm_right_after_start_also_exits_cleanly() {
    let proc = Proc::spawn(
        37,
        &[
            "--ros-args",
            "-p",
            "gain:=1.0",
            "-p",
            "count:=1",
            "-p",
            "mode:=echo",
        ],
    );
    proc.expect_line("ready", 20);
    proc.signal("-TERM");
    let (code, stderr, _) = proc.wait(5);
    assert_eq!(code, Some(0), "stderr:\n{stderr}");
    assert!(
        stderr.contains("shutting down (Terminate)"),
        "stderr:\n{stderr}"
    );
    assert_no_error_lines(&stderr);
}

/// Bad parameters stop a node before it opens any DDS participant, so this runs
/// anywhere (no network namespace needed).
#[test]
fn bad_parameters_stop_the_node_with_a_named_error() {
    for (args, needles) in [
        (
            &["-p", "gain:=-1", "-p", "count:=1", "-p", "mode:=scale"][..],
            &["gain", "a double > 0"][..],
        ),
        (
            &["-p", "gain:=20.0", "-p", "count:=1", "-p", "mode:=scale"],
            &["gain", "at most 10"],
        ),
        (&["-p", "gain:=1.0", "-p", "count:=1"], &["mode", "missing"]),
        (
            &[
                "-p",
                "gain:=1.0",
                "-p",
                "count:=1",
                "-p",
                "mode:=echo",
                "-p",
                "gian:=2.0",
            ],
            &["gian", "no parameter"],
        ),
        (&["-r", "in"], &["malformed -r 'in'"]),
    ] {
        let out = Command::new(TEST_NODE)
            .arg("--ros-args")
            .args(args)
            .env("ROS_DOMAIN_ID", "38")
            .stdin(Stdio::null())
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        for n in needles {
            assert!(stderr.contains(n), "{args:?}: '{n}' not in: {stderr}");
        }
        assert!(
            String::from_utf8_lossy(&out.stdout).is_empty(),
            "{args:?}: it never got ready"
        );
    }
}
