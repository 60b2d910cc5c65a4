//! `hcas simulate` → bag → `hcas report` / `hcas replay --node`, and bad bags, through
//! the binary (no DDS).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const REPO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
const HEAD_ON: &str = "tests/scenarios/head_on_pair.yaml";

fn repo(p: &str) -> PathBuf {
    Path::new(REPO).join(p)
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hcas-bag-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn hcas(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hcas"))
        .args(args)
        .env("RUST_LOG", "warn")
        .output()
        .expect("run hcas")
}

fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Runs `hcas simulate` into `dir`, returning its metrics table and the bag.
fn simulate(dir: &Path, scenario: &str, steps: u64) -> (String, PathBuf) {
    simulate_with(dir, scenario, steps, &[])
}

/// [`simulate`] with more options.
fn simulate_with(dir: &Path, scenario: &str, steps: u64, extra: &[&str]) -> (String, PathBuf) {
    let steps = steps.to_string();
    let scenario = repo(scenario);
    let mut args = vec![
        "simulate",
        "--scenario",
        scenario.to_str().unwrap(),
        "--steps",
        &steps,
        "--bag-dir",
        dir.to_str().unwrap(),
    ];
    args.extend(extra);
    let o = hcas(&args);
    let (out, err) = text(&o);
    assert!(o.status.success(), "simulate failed:\n{out}\n{err}");
    let start = out.find("\n\n").expect("header line") + 2;
    let end = out.find("\nbag written to ").expect("bag line");
    let table = out[start..end].to_string();
    let bags: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
        .collect();
    assert_eq!(bags.len(), 1, "{bags:?}");
    assert!(out.contains(&bags[0].display().to_string()), "{out}");
    (table, bags[0].clone())
}

/// The layers `replay --node` checks.
const LAYERS: [&str; 5] = [
    "path_planner",
    "conflict_detector",
    "dmpc_controller",
    "reactive_guard",
    "arbiter",
];

/// `hcas replay --node N --uav U ARGS… BAG` for each node: every one of `steps` steps
/// replayed with no difference.
fn assert_replays_unchanged(nodes: &[&str], uav: u32, args: &[&str], bag: &str, steps: u64) {
    let uav = uav.to_string();
    for node in nodes {
        let mut all = vec!["replay", "--node", node, "--uav", &uav];
        all.extend(args);
        all.push(bag);
        let o = hcas(&all);
        let (out, err) = text(&o);
        assert!(o.status.success(), "{node}: {out}\n{err}");
        assert!(
            out.contains(&format!("{steps} steps replayed, no difference")),
            "{node}: {out}"
        );
    }
}

#[test]
fn report_judges_a_bags_failures_as_simulate_did() {
    // Tracking only, the head-on pair collides: both failures avoidable, and the report
    // rebuilds the same verdicts (the same escapes) from the bag's detections and
    // conflicts.
    let dir = tmp("report-judged");
    let (table, bag) = simulate_with(
        &dir,
        "params/scenarios/encounters/head-on.yaml",
        300,
        &["--policy", "track_only"],
    );
    let verdicts: Vec<&str> = table
        .lines()
        .filter(|l| l.contains("| avoidable: "))
        .collect();
    assert_eq!(verdicts.len(), 2, "{table}");
    let o = hcas(&["report", bag.to_str().unwrap()]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "report failed:\n{out}\n{err}");
    assert!(
        out.contains(&table),
        "report:\n{out}\nsimulate table:\n{table}"
    );
    assert!(
        out.contains("|   avoidable / unavoidable (oracle) | 2 / 0 |"),
        "{out}"
    );
}

#[test]
fn report_of_a_simulate_bag_gives_the_simulate_metrics_and_plot() {
    let dir = tmp("report");
    let (table, bag) = simulate(&dir, "params/scenarios/paper.yaml", 60);
    assert!(table.contains("failures") || table.len() > 100, "{table}");
    let svg = dir.join("run.svg");
    let o = hcas(&[
        "report",
        bag.to_str().unwrap(),
        "--plot",
        svg.to_str().unwrap(),
    ]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "report failed:\n{out}\n{err}");
    assert!(
        out.contains(&table),
        "report:\n{out}\nsimulate table:\n{table}"
    );
    assert!(out.contains("scenario paper"), "{out}");
    assert!(out.contains("60 steps"), "{out}");
    let svg_text = std::fs::read_to_string(&svg).unwrap();
    for panel in [
        "<svg",
        "UAV 1 reference",
        "distance to the nearest object",
        "R_s = 30 m",
        "layer in command",
        "heading rate",
    ] {
        assert!(svg_text.contains(panel), "the SVG lacks {panel:?}");
    }
    // The same plot as PNG: the map (900 px square) and the time panels beside it.
    let png = dir.join("run.png");
    let o = hcas(&[
        "report",
        bag.to_str().unwrap(),
        "--plot",
        png.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o).1);
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "not a PNG");
    assert_eq!(&bytes[12..16], b"IHDR");
    let width = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
    let height = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
    assert_eq!((width, height), (1660, 900));

    // The bag holds every topic the DDS nodes publish but /viz, one message per step;
    // reference_path once per revision.
    let b = hcas_bag::Bag::open(&bag).unwrap();
    for t in [
        "/clock",
        "/world/truth",
        "/fleet/intent",
        "/uav1/state",
        "/uav5/cmd",
        "/uav3/conflicts",
        "/uav4/reference_path",
    ] {
        assert!(b.channel(t).is_some(), "no {t}");
    }
    assert!(b.channel("/viz").is_none(), "/viz is left out by default");
    assert!(
        b.channel("/uav1/reference_revision").is_none(),
        "reference_revision is left out by default"
    );
    assert_eq!(b.channel("/uav1/state").unwrap().message_count, 61);
    assert_eq!(b.channel("/uav1/cmd").unwrap().message_count, 60);
    assert_eq!(b.channel("/fleet/intent").unwrap().message_count, 300);
    for id in 1..=5 {
        let paths = b
            .decode::<hcas_msgs::msg::ReferencePath>(&format!("/uav{id}/reference_path"))
            .unwrap();
        let revisions: Vec<(u64, u32)> =
            paths.iter().map(|p| (p.msg.step, p.msg.revision)).collect();
        assert_eq!(
            revisions[0],
            (0, 0),
            "UAV {id}: the original path at step 0"
        );
        assert!(
            revisions
                .windows(2)
                .all(|w| w[0].1 < w[1].1 && w[0].0 < w[1].0),
            "UAV {id}: one message per revision, in order: {revisions:?}"
        );
    }

    // `-a` records /viz too, one picture per step; the metrics are the same.
    let all_dir = tmp("report-all");
    let (all_table, all_bag) = simulate_with(&all_dir, "params/scenarios/paper.yaml", 60, &["-a"]);
    assert_eq!(all_table, table);
    let b = hcas_bag::Bag::open(&all_bag).unwrap();
    assert_eq!(b.channel("/viz").unwrap().message_count, 60);
    // and reference_revision: every step, the revision of the newest path recorded.
    let paths = b
        .decode::<hcas_msgs::msg::ReferencePath>("/uav3/reference_path")
        .unwrap();
    let revisions = b
        .decode::<hcas_msgs::msg::ReferenceRevision>("/uav3/reference_revision")
        .unwrap();
    assert_eq!(revisions.len(), 60);
    for (k, r) in revisions.iter().enumerate() {
        let newest = paths.iter().rfind(|p| p.msg.step <= k as u64).unwrap();
        assert_eq!(
            (r.msg.step, r.msg.revision),
            (k as u64, newest.msg.revision)
        );
    }
    assert!(revisions.last().unwrap().msg.revision > 0, "UAV 3 replans");
    // Replayed against the recorded revisions (not rebuilt ones), nothing differs.
    assert_replays_unchanged(&LAYERS[..3], 3, &[], all_bag.to_str().unwrap(), 60);
    let states = b.decode::<hcas_msgs::msg::UavState>("/uav2/state").unwrap();
    for (k, s) in states.iter().enumerate() {
        assert_eq!(s.msg.step, k as u64);
        assert_eq!(s.log_time_ns, (k as u64) * 100_000_000, "log time = k·T");
        assert_eq!(s.publish_time_ns, s.log_time_ns);
    }
}

#[test]
fn paths_recorded_once_per_revision_replay_as_published_every_step() {
    // UAV 3 of the paper scenario replans at steps 2 and 91.
    let dir = tmp("on-change");
    let steps = 120;
    let (_, bag) = simulate(&dir, "params/scenarios/paper.yaml", steps);
    let b = hcas_bag::Bag::open(&bag).unwrap();
    let paths = b
        .decode::<hcas_msgs::msg::ReferencePath>("/uav3/reference_path")
        .unwrap();
    let revisions: Vec<(u64, u32)> = paths.iter().map(|p| (p.msg.step, p.msg.revision)).collect();
    assert_eq!(revisions, [(0, 0), (2, 1), (91, 2)]);
    assert_replays_unchanged(&LAYERS[..3], 3, &[], bag.to_str().unwrap(), steps);
}

#[test]
fn a_bag_of_the_older_format_replays_and_reports() {
    // The committed sample records reference_path every step, /viz, and the reactive
    // layer's idle roll-out.
    let sample = repo("bags/paper-sample.mcap");
    let sample = sample.to_str().unwrap();
    let b = hcas_bag::Bag::open(sample).unwrap();
    assert_eq!(b.channel("/uav2/reference_path").unwrap().message_count, 51);
    assert_replays_unchanged(&LAYERS, 2, &[], sample, 51);
    let o = hcas(&["report", sample]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    assert!(out.contains("50 steps"), "{out}");
}

#[test]
fn replay_node_finds_no_difference_unchanged_and_the_first_one_changed() {
    let dir = tmp("replay-node");
    let (_, bag) = simulate(&dir, HEAD_ON, 250);
    let b = bag.to_str().unwrap();
    let sc = repo(HEAD_ON);
    assert_replays_unchanged(&LAYERS, 1, &["--scenario", sc.to_str().unwrap()], b, 250);
    // A changed layer: a shorter warning time flags conflicts later.
    let o = hcas(&[
        "replay",
        "--node",
        "conflict_detector",
        "--uav",
        "1",
        "-p",
        "conflict_detector.warning_time_s:=2.0",
        b,
    ]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(1), "{out}\n{err}");
    let summary = out.lines().last().unwrap();
    assert!(summary.contains("steps differ; first at step "), "{out}");
    assert!(summary.contains("/uav1/conflicts"), "{summary}");
    let first = out.lines().next().unwrap();
    assert!(
        first.starts_with("step ") && first.contains("recorded"),
        "{first}"
    );
    // Its first differing step is also the first line's.
    let k: &str = summary
        .split("first at step ")
        .nth(1)
        .unwrap()
        .split(':')
        .next()
        .unwrap();
    assert!(
        first.starts_with(&format!("step {k}: ")),
        "{first} / {summary}"
    );

    // Misuse: no --uav, a UAV not in the run.
    let o = hcas(&["replay", "--node", "arbiter", b]);
    assert!(!o.status.success());
    assert!(text(&o).1.contains("--uav"));
    let o = hcas(&["replay", "--node", "arbiter", "--uav", "9", b]);
    let (_, err) = text(&o);
    assert!(
        !o.status.success() && err.contains("no UAV 9") && err.contains(b),
        "{err}"
    );
}

#[test]
fn bad_bags_are_clear_errors_naming_the_file() {
    let dir = tmp("bad");
    // Enough steps for several chunks (the cut leaves complete ones).
    let (_, bag) = simulate(&dir, HEAD_ON, 300);
    let bytes = std::fs::read(&bag).unwrap();
    let check = |path: &Path, want: &str, extra: &[&str]| {
        let mut args = vec!["report", path.to_str().unwrap()];
        args.extend(extra);
        let o = hcas(&args);
        let (out, err) = text(&o);
        assert!(!o.status.success(), "{path:?} must fail: {out}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(
            err.contains(path.to_str().unwrap()),
            "the error names the file: {err}"
        );
        assert!(err.contains(want), "expected {want:?} in: {err}");
    };
    // Truncated: no summary; the error suggests --recover.
    let cut = dir.join("truncated.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    check(&cut, "--recover", &[]);
    // Recovered, it holds only the first steps: the report says so.
    let o = hcas(&["report", "--recover", cut.to_str().unwrap()]);
    let (out, err) = text(&o);
    if o.status.success() {
        assert!(out.contains("recovered"), "{out}");
        // Where and why the scan stopped (the cut-off chunk).
        assert!(out.contains("recovery stopped at "), "{out}");
    } else {
        assert!(
            err.contains(cut.to_str().unwrap()) && !err.contains("panicked"),
            "{err}"
        );
    }
    // Garbage.
    let garbage = dir.join("garbage.mcap");
    std::fs::write(&garbage, b"not a bag at all").unwrap();
    check(&garbage, "", &[]);
    // Wrong profile.
    let wrong = dir.join("profile.mcap");
    {
        let f = std::io::BufWriter::new(std::fs::File::create(&wrong).unwrap());
        let mut w = mcap::WriteOptions::new().profile("ros1").create(f).unwrap();
        w.finish().unwrap();
    }
    check(&wrong, "ros1", &[]);
    // An unknown schema on a topic the report needs.
    let odd = dir.join("unknown_schema.mcap");
    {
        let mut w = hcas_bag::BagWriter::create(&odd, hcas_bag::BagOptions::default()).unwrap();
        w.write_run_info(&hcas_bag::RunInfo {
            scenario: "x".into(),
            seed: 1,
            policy: "hierarchical".into(),
            sensing: "deterministic".into(),
            radius_safe_m: 30.0,
            period_s: 0.1,
            steps: 1,
            uav_ids: vec![1],
            judge: None,
        })
        .unwrap();
        let qos = hcas_bag::QosDescription::default();
        let id = w
            .add_channel("/uav1/state", "odd_msgs/msg/Thing", "float64 x\n", &qos)
            .unwrap();
        w.write_raw(id, 0, 0, &[0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0])
            .unwrap();
        w.finish().unwrap();
    }
    check(&odd, "odd_msgs/msg/Thing", &[]);
    // Missing file.
    check(&dir.join("missing.mcap"), "", &[]);
}

/// The `Count:` of `topic` in `hcas bag info`'s output.
fn info_count(info: &str, topic: &str) -> Option<u64> {
    let line = info
        .lines()
        .find(|l| l.contains(&format!("Topic: {topic} |")))?;
    line.split("Count: ")
        .nth(1)?
        .split(' ')
        .next()?
        .parse()
        .ok()
}

#[test]
fn bag_info_counts_every_step_and_recover_writes_a_finished_bag_of_the_complete_chunks() {
    let dir = tmp("recover");
    // Enough steps for several chunks (the cut leaves complete ones).
    let steps = 300;
    let (_, bag) = simulate(&dir, HEAD_ON, steps);
    let o = hcas(&["bag", "info", bag.to_str().unwrap()]);
    let (info, err) = text(&o);
    assert!(o.status.success(), "{err}");
    // A simulate bag: one state, command... per UAV and one /clock per frame k = 0..=steps.
    let frames = steps + 1;
    for topic in ["/clock", "/uav1/state", "/uav2/state"] {
        let n = info_count(&info, topic).unwrap_or_else(|| panic!("{topic} in {info}"));
        assert!(n == frames || n == steps, "{topic}: {n} messages\n{info}");
    }
    let total: u64 = info
        .lines()
        .filter_map(|l| l.split("Count: ").nth(1))
        .map(|c| c.split(' ').next().unwrap().parse::<u64>().unwrap())
        .sum();
    assert!(
        info.contains(&format!("Messages:          {total}\n")),
        "{info}"
    );
    assert!(info.contains("Compression:       zstd ("), "{info}");

    // Cut two thirds of the way: `info` needs --recover, `recover` writes a finished bag.
    let bytes = std::fs::read(&bag).unwrap();
    let cut = dir.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let o = hcas(&["bag", "info", cut.to_str().unwrap()]);
    let (_, err) = text(&o);
    assert!(
        !o.status.success() && err.contains("hcas bag recover"),
        "{err}"
    );
    let o = hcas(&["bag", "info", "--recover", cut.to_str().unwrap()]);
    let (cut_info, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(cut_info.contains("Recovered:         "), "{cut_info}");
    let o = hcas(&["bag", "recover", cut.to_str().unwrap()]);
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    let fixed = dir.join("cut.recovered.mcap");
    assert!(out.contains(&fixed.display().to_string()), "{out}");
    let reopened = hcas_bag::Bag::open(&fixed).expect("a finished, indexed bag");
    let recovered = hcas_bag::Bag::recover(&cut).unwrap();
    let count = |b: &hcas_bag::Bag| b.messages(None).unwrap().count();
    assert_eq!(count(&reopened), count(&recovered));
    assert!(count(&reopened) > 0 && count(&reopened) < total as usize);
    assert_eq!(reopened.run_info().unwrap(), recovered.run_info().unwrap());
    for (a, b) in reopened
        .messages(None)
        .unwrap()
        .zip(recovered.messages(None).unwrap())
    {
        let (a, b) = (a.unwrap(), b.unwrap());
        assert_eq!(
            (&a.channel.topic, a.log_time_ns, a.publish_time_ns, &a.data),
            (&b.channel.topic, b.log_time_ns, b.publish_time_ns, &b.data)
        );
    }
    // The copy reports the steps it holds as the recovered original does.
    let report = |b: &Path| {
        let o = hcas(&["report", "--recover", b.to_str().unwrap()]);
        let (out, err) = text(&o);
        assert!(o.status.success(), "{err}");
        out[out.find("| Metric").expect("a metrics table")..].to_string()
    };
    assert_eq!(report(&fixed), report(&cut));
    // Never over an existing file or the input.
    let o = hcas(&["bag", "recover", cut.to_str().unwrap()]);
    assert!(!o.status.success() && text(&o).1.contains("must not exist"));
    let o = hcas(&[
        "bag",
        "recover",
        cut.to_str().unwrap(),
        "-o",
        cut.to_str().unwrap(),
    ]);
    assert!(!o.status.success() && text(&o).1.contains("overwrite the bag"));
}

#[test]
fn viz_draws_each_reference_path_when_it_changes_and_again_every_ten_seconds() {
    let dir = tmp("viz-references");
    let (_, bag) = simulate_with(&dir, "params/scenarios/paper.yaml", 120, &["-a"]);
    let b = hcas_bag::Bag::open(&bag).unwrap();
    let viz = b
        .decode::<hcas_msgs::visualization_msgs::msg::MarkerArray>("/viz")
        .unwrap();
    for id in 1..=5u32 {
        // A revision published at step k is drawn by the /viz of k + 1 (sensing_sim
        // draws what it has received by then); and every UAV's path at steps 0, 100, …
        // once one exists.
        let revisions = b
            .decode::<hcas_msgs::msg::ReferencePath>(&format!("/uav{id}/reference_path"))
            .unwrap();
        let mut expected: Vec<u64> = revisions.iter().map(|r| r.msg.step + 1).collect();
        expected.push(100);
        expected.sort_unstable();
        expected.dedup();
        let drawn: Vec<u64> = viz
            .iter()
            .filter(|v| {
                v.msg
                    .markers
                    .iter()
                    .any(|m| m.ns == "reference" && m.id == id as i32)
            })
            .map(|v| v.log_time_ns / 100_000_000)
            .collect();
        assert_eq!(drawn, expected, "UAV {id}");
    }
}
