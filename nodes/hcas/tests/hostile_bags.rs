//! `hcas report`, `hcas report --recover` and `hcas replay --node` on copies of the
//! committed sample bag with hostile values, dropped steps, and its messages outside
//! chunks: a named outcome every time, never a panic, and never "no difference" about
//! steps that were not compared.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use hcas_bag::{Bag, BagMessage};
use hcas_msgs::msg::{HeadingRateCommand, ObstacleArray, ReferencePath, UavState};
use hcas_msgs::RosMessage;

const SAMPLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../bags/paper-sample.mcap");

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hcas-hostile-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn hcas(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hcas"))
        .args(args)
        .env("RUST_LOG", "warn")
        .output()
        .expect("run hcas")
}

/// (exit code, stdout, stderr); a panic fails the test.
fn run(args: &[&str]) -> (Option<i32>, String, String) {
    let o = hcas(args);
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(
        !err.contains("panicked") && o.status.code() != Some(101),
        "{args:?} panicked:\n{err}"
    );
    (o.status.code(), out, err)
}

fn decode<M: RosMessage>(m: &BagMessage<'_>) -> M {
    hcas_msgs::cdr::from_bytes::<M>(&m.data).unwrap()
}

fn encode<M: RosMessage>(m: &M) -> Vec<u8> {
    hcas_msgs::cdr::to_bytes(m).unwrap()
}

/// Copies the sample bag to `name`, each message replaced by what `edit` returns for
/// it (nothing: dropped; hostile copies before the original: injected), in chunks or
/// with every message outside chunks.
fn copy_sample(
    name: &str,
    chunked: bool,
    mut edit: impl FnMut(&BagMessage<'_>) -> Vec<Vec<u8>>,
) -> PathBuf {
    let bag = Bag::open(SAMPLE).unwrap();
    let path = tmp(name);
    let file = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .use_chunks(chunked)
        .create(file)
        .unwrap();
    let mut ids = std::collections::BTreeMap::new();
    for c in bag.channels() {
        let schema = w
            .add_schema(&c.type_name, &c.schema_encoding, c.definition.as_bytes())
            .unwrap();
        let id = w
            .add_channel(schema, &c.topic, &c.message_encoding, &c.metadata)
            .unwrap();
        ids.insert(c.id, id);
    }
    for (name, map) in bag.metadata() {
        w.write_metadata(&mcap::records::Metadata {
            name: name.clone(),
            metadata: map.clone(),
        })
        .unwrap();
    }
    let mut sequence = 0;
    for m in bag.messages(None).unwrap() {
        let m = m.unwrap();
        for data in edit(&m) {
            sequence += 1;
            let header = mcap::records::MessageHeader {
                channel_id: ids[&m.channel.id],
                sequence,
                log_time: m.log_time_ns,
                publish_time: m.publish_time_ns,
            };
            w.write_to_known_channel(&header, &data).unwrap();
        }
    }
    w.finish().unwrap();
    path
}

/// The step of an hcas message of the sample.
fn step_of(m: &BagMessage<'_>) -> Option<u64> {
    match m.channel.type_name.as_str() {
        "hcas_msgs/msg/UavState" => Some(decode::<UavState>(m).step),
        "hcas_msgs/msg/HeadingRateCommand" => Some(decode::<HeadingRateCommand>(m).step),
        "hcas_msgs/msg/ObstacleArray" => Some(decode::<ObstacleArray>(m).step),
        _ => None,
    }
}

/// The sample's report table (after the header line).
fn table(report_stdout: &str) -> &str {
    &report_stdout[report_stdout.find("| Metric").expect("a table")..]
}

#[test]
fn hostile_copies_are_counted_and_skipped_by_report_and_replay() {
    let path = copy_sample("hostile.mcap", true, |m| {
        let mut out = Vec::new();
        match (m.channel.topic.as_str(), step_of(m)) {
            ("/uav1/state", Some(10)) => {
                let s: UavState = decode(m);
                let with = |f: &dyn Fn(&mut UavState)| {
                    let mut h = s.clone();
                    f(&mut h);
                    encode(&h)
                };
                out.push(with(&|h| h.pose.x = f64::NAN));
                out.push(with(&|h| h.pose.x = f64::INFINITY));
                out.push(with(&|h| h.pose.x = 1e300));
                out.push(with(&|h| h.pose.heading = f64::NAN));
                out.push(with(&|h| h.pose.heading = 1e300));
                out.push(with(&|h| h.uav_id = 9));
                out.push(with(&|h| h.step = 1_000_000_000_000_000_000));
                out.push(with(&|h| h.step = u64::MAX));
            }
            ("/world/truth", Some(12)) => {
                let a: ObstacleArray = decode(m);
                let with = |f: &dyn Fn(&mut ObstacleArray)| {
                    let mut h = a.clone();
                    f(&mut h);
                    encode(&h)
                };
                out.push(with(&|h| h.obstacles[0].radius = f64::NAN));
                out.push(with(&|h| h.obstacles[0].radius = 1e300));
                out.push(with(&|h| h.obstacles[0].kind = 9));
                out.push(with(&|h| h.obstacles[0].x = f64::NAN));
            }
            ("/uav2/cmd", Some(5)) => {
                let c: HeadingRateCommand = decode(m);
                out.push(encode(&HeadingRateCommand {
                    layer: 9,
                    ..c.clone()
                }));
                out.push(encode(&HeadingRateCommand {
                    heading_rate: f64::NAN,
                    valid: true,
                    ..c
                }));
            }
            ("/uav3/reference_path", _) => {
                let mut p: ReferencePath = decode(m);
                if p.revision == 0 && p.step == 0 {
                    p.points[4].y = f64::NAN;
                    out.push(encode(&p));
                }
            }
            _ => {}
        }
        out.push(m.data.clone());
        out
    });
    let p = path.to_str().unwrap();
    let (code, clean, _) = run(&["report", SAMPLE]);
    assert_eq!(code, Some(0));
    for recover in [false, true] {
        let mut args = vec!["report", p];
        if recover {
            args.insert(1, "--recover");
        }
        let (code, out, err) = run(&args);
        assert_eq!(code, Some(0), "{args:?}: {out}\n{err}");
        // The hostile copies change nothing: the metrics are the sample's.
        assert_eq!(table(&out), table(&clean), "{args:?}");
        assert!(
            out.contains("left out 15 invalid recorded message(s)"),
            "{out}"
        );
        for line in [
            "/uav1/state hcas_msgs/msg/UavState.pose.x: 3 (first at step 10: NaN is not finite)",
            "/uav1/state hcas_msgs/msg/UavState.pose.heading: 2",
            "/uav1/state uav_id: 1 (first at step 10: 9, expected 1",
            "/uav1/state step: 2 (first at step 1000000000000000000: 1000000000000000000 is past the run's last step 50)",
            "/world/truth hcas_msgs/msg/Obstacle.obstacles[0].radius: 2 (first at step 12: NaN is not finite",
            "/world/truth hcas_msgs/msg/Obstacle.obstacles[0].kind: 1",
            "/world/truth hcas_msgs/msg/Obstacle.obstacles[0].x: 1",
            "/uav2/cmd hcas_msgs/msg/HeadingRateCommand.layer: 1",
            "/uav2/cmd hcas_msgs/msg/HeadingRateCommand.heading_rate: 1",
            "/uav3/reference_path hcas_msgs/msg/ReferencePath.points[4].y: 1",
        ] {
            assert!(out.contains(line), "{args:?}: no {line:?} in\n{out}");
        }
    }
    // The node rejects them as the live node does; of a path recorded once per
    // revision, the valid copy is the one in force.
    for (node, uav) in [("arbiter", "1"), ("conflict_detector", "3")] {
        let (code, out, err) = run(&["replay", "--node", node, "--uav", uav, p]);
        assert_eq!(code, Some(0), "{node}: {out}\n{err}");
        assert!(
            out.contains("51 steps replayed, no difference from the recorded outputs"),
            "{node}: {out}"
        );
    }
}

#[test]
fn a_step_left_with_only_a_hostile_message_is_refused_by_report_and_skipped_by_replay() {
    let path = copy_sample("replaced.mcap", true, |m| {
        if m.channel.topic == "/uav1/state" && step_of(m) == Some(17) {
            let mut s: UavState = decode(m);
            s.pose.x = f64::NAN;
            return vec![encode(&s)];
        }
        vec![m.data.clone()]
    });
    let p = path.to_str().unwrap();
    let (code, _, err) = run(&["report", p]);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains(
            "step 17 is incomplete (missing /uav1/state step 17: its recorded message is \
             invalid, hcas_msgs/msg/UavState.pose.x: NaN is not finite)"
        ),
        "{err}"
    );
    let (code, out, err) = run(&["report", "--recover", p]);
    assert_eq!(code, Some(0), "{err}");
    assert!(out.contains("recovered: 16 of the run's 50 steps"), "{out}");
    assert!(
        out.contains("left out 1 invalid recorded message(s)"),
        "{out}"
    );

    let (code, out, err) = run(&["replay", "--node", "arbiter", "--uav", "1", p]);
    assert!(
        out.contains(
            "1 skipped: step 17 (no /uav1/state recorded; rejected: /uav1/state step 17: \
             hcas_msgs/msg/UavState.pose.x: NaN is not finite)"
        ),
        "{out}\n{err}"
    );
    // The arbiter holds no state a missed step changes: the other 50 match.
    assert!(
        out.contains("50 steps replayed and compared, no difference"),
        "{out}"
    );
    assert_eq!(code, Some(0), "{out}\n{err}");
}

#[test]
fn replay_names_a_dropped_input_step_and_fails_when_nothing_is_compared() {
    let dropped = copy_sample("dropped.mcap", true, |m| {
        if m.channel.topic == "/uav1/cmd/dmpc" && step_of(m) == Some(17) {
            return Vec::new();
        }
        vec![m.data.clone()]
    });
    let (code, out, err) = run(&[
        "replay",
        "--node",
        "arbiter",
        "--uav",
        "1",
        dropped.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{out}\n{err}");
    assert!(
        out.contains(
            "50 steps replayed and compared, no difference from the recorded outputs; \
             1 skipped: step 17 (no /uav1/cmd/dmpc recorded)"
        ),
        "{out}"
    );

    let no_state = copy_sample("no_state.mcap", true, |m| {
        if m.channel.topic == "/uav1/state" {
            return Vec::new();
        }
        vec![m.data.clone()]
    });
    let (code, out, err) = run(&[
        "replay",
        "--node",
        "arbiter",
        "--uav",
        "1",
        no_state.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(1), "{out}\n{err}");
    assert!(
        err.contains("no step compared; 51 skipped: step 0 (no /uav1/state recorded)"),
        "{err}"
    );
    assert!(!out.contains("no difference"), "{out}");
}

#[test]
fn a_bag_with_its_messages_outside_chunks_is_read_whole() {
    let path = copy_sample("unchunked.mcap", false, |m| vec![m.data.clone()]);
    let p = path.to_str().unwrap();
    let bag = Bag::open(&path).unwrap();
    assert_eq!(bag.messages(None).unwrap().count(), 2448);
    let (_, clean, _) = run(&["report", SAMPLE]);
    let (code, out, err) = run(&["report", p]);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(table(&out), table(&clean));
    let (code, out, err) = run(&["replay", "--node", "arbiter", "--uav", "1", p]);
    assert_eq!(code, Some(0), "{out}\n{err}");
    assert!(
        out.contains("51 steps replayed, no difference from the recorded outputs"),
        "{out}"
    );
}

#[test]
fn replay_timing_arguments_out_of_range_are_named_errors() {
    for (args, needle) in [
        (&["--delay", "1e300"][..], "expected seconds in [0, 3600]"),
        (
            &["--rate", "1e-300"][..],
            "expected a number in [0.001, 1000]",
        ),
    ] {
        let mut all = vec!["replay"];
        all.extend(args);
        all.push(SAMPLE);
        let (code, _, err) = run(&all);
        assert_eq!(code, Some(1), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

#[test]
fn the_sample_copy_is_the_sample() {
    // The copying above changes nothing by itself.
    let path = copy_sample("same.mcap", true, |m| vec![m.data.clone()]);
    let (_, clean, _) = run(&["report", SAMPLE]);
    let (code, out, _) = run(&["report", path.to_str().unwrap()]);
    assert_eq!(code, Some(0));
    assert_eq!(table(&out), table(&clean));
    assert!(!out.contains("invalid"), "{out}");
    assert!(Path::new(SAMPLE).exists());
}
