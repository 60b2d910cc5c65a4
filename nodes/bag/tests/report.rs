//! The run report from a bag alone, on a hand-built run whose metrics are derived by
//! hand: two UAVs, one dynamic obstacle, a failure at step 2.
//!
//! T = 0.1 s, R_s = 30 m, 6 frames (steps 0..=5).
//! - UAV 1 flies (100 + 2k, 0) along the bottom edge of its rectangle path
//!   (0,0)–(1000,0)–(1000,500)–(0,500), sampled every 2 m; heading rate 0.1 rad/s from
//!   frame 1 on. UAV 2 flies (100 + 2k, 100) along its own rectangle (y from 100),
//!   heading rate 0.2 rad/s.
//! - Obstacle 10 (dynamic, radius 5 m) at (110, 40 − 4k): its surface distance from
//!   UAV 1 is √((10 − 2k)² + (40 − 4k)²) − 5 = 36.23, 31.88, 27.56, 23.28, 19.08, 15 m:
//!   one entry (failure) at step 2, minimum separation 15 m at step 5. From UAV 2 it
//!   is 75 m or more.
//! - UAV–UAV: 100 m throughout. Distance flown: 5 × 2 = 10 m each. Cross-track 0,
//!   overhead 0. Effort: 5 × 0.1 × (0.1² + 0.2²) / 2 = 0.0125 rad²/s.
//! - Layers: frame 0 none (both); UAV 1's commands at steps 0..4 are TRACK, TRACK,
//!   DMPC, REACTIVE, REACTIVE (frames 1..5), UAV 2's all TRACK: shares
//!   [track 7, path 0, dmpc 1, reactive 2, none 2] / 12.
//!
//! /world/truth also lists both UAVs as kind UAV (as sensing_sim may): they must not
//! count as obstacles.

use std::path::PathBuf;

use hcas_bag::{report, run_frames, Bag, BagError, BagOptions, BagWriter, QosDescription, RunInfo};
use hcas_core::metrics::MetricsAccumulator;
use hcas_core::ObjectKind;
use hcas_msgs::msg::{
    HeadingRateCommand, Obstacle, ObstacleArray, ReferencePath, State2D, UavState,
};
use hcas_msgs::rosgraph_msgs::msg::Clock;

const T_NS: u64 = 100_000_000;

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hcas_bag_report_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn rectangle(y0: f64) -> Vec<State2D> {
    // Counter-clockwise, every 2 m, corners on samples.
    let mut pts = Vec::new();
    let edges: [((f64, f64), (f64, f64)); 4] = [
        ((0.0, y0), (1000.0, y0)),
        ((1000.0, y0), (1000.0, y0 + 500.0)),
        ((1000.0, y0 + 500.0), (0.0, y0 + 500.0)),
        ((0.0, y0 + 500.0), (0.0, y0)),
    ];
    for ((ax, ay), (bx, by)) in edges {
        let len: f64 = (bx - ax).hypot(by - ay);
        let n = (len / 2.0) as usize;
        let heading = (by - ay).atan2(bx - ax);
        for i in 0..n {
            let t = i as f64 / n as f64;
            pts.push(State2D {
                x: ax + (bx - ax) * t,
                y: ay + (by - ay) * t,
                heading,
            });
        }
    }
    pts
}

#[derive(Default)]
struct Run {
    steps: u64,
    skip_cmd: Option<(u32, u64)>,
    stop_after: Option<u64>,
    /// Hostile copies of step 2's messages before the genuine ones.
    hostile: bool,
    /// UAV 1's state of this step only as a hostile copy (x NaN).
    hostile_only: Option<u64>,
}

const CMD_LAYERS: [u8; 5] = [
    HeadingRateCommand::TRACK,
    HeadingRateCommand::TRACK,
    HeadingRateCommand::DMPC,
    HeadingRateCommand::REACTIVE,
    HeadingRateCommand::REACTIVE,
];

fn write_run(path: &PathBuf, run: &Run) {
    let mut w = BagWriter::create(path, BagOptions::default()).unwrap();
    w.write_run_info(&RunInfo {
        scenario: "hand".into(),
        seed: 1,
        policy: "hierarchical".into(),
        sensing: "deterministic".into(),
        radius_safe_m: 30.0,
        period_s: 0.1,
        steps: run.steps,
        uav_ids: vec![1, 2],
        judge: None,
    })
    .unwrap();
    let qos = QosDescription::default();
    for (id, y0) in [(1u32, 0.0), (2, 100.0)] {
        w.write(
            &format!("/uav{id}/reference_path"),
            &QosDescription::transient_local(1),
            0,
            0,
            &ReferencePath {
                uav_id: id,
                revision: 0,
                points: rectangle(y0),
                spacing: 2.0,
                ..Default::default()
            },
        )
        .unwrap();
    }
    for k in 0..=run.steps {
        let t = k * T_NS;
        let x = 100.0 + 2.0 * k as f64;
        w.write("/clock", &qos, t, t, &Clock::default()).unwrap();
        let mut truth = ObstacleArray {
            step: k,
            ..Default::default()
        };
        truth.obstacles.push(Obstacle {
            id: 10,
            kind: Obstacle::DYNAMIC,
            x: 110.0,
            y: 40.0 - 4.0 * k as f64,
            vx: 0.0,
            vy: -40.0,
            radius: 5.0,
            ..Default::default()
        });
        for (id, y) in [(1u32, 0.0), (2, 100.0)] {
            truth.obstacles.push(Obstacle {
                id,
                kind: Obstacle::UAV,
                cooperative: true,
                x,
                y,
                vx: 20.0,
                ..Default::default()
            });
        }
        if run.hostile && k == 2 {
            for o in [
                Obstacle {
                    radius: f64::NAN,
                    ..truth.obstacles[0].clone()
                },
                Obstacle {
                    radius: 1e300,
                    ..truth.obstacles[0].clone()
                },
                Obstacle {
                    kind: 7,
                    ..truth.obstacles[0].clone()
                },
            ] {
                let mut hostile = truth.clone();
                hostile.obstacles[0] = o;
                w.write("/world/truth", &qos, t, t, &hostile).unwrap();
            }
        }
        w.write("/world/truth", &qos, t, t, &truth).unwrap();
        for (id, y, u) in [(1u32, 0.0, 0.1), (2, 100.0, 0.2)] {
            let state = UavState {
                uav_id: id,
                step: k,
                pose: State2D { x, y, heading: 0.0 },
                speed: 20.0,
                heading_rate: if k == 0 { 0.0 } else { u },
                ..Default::default()
            };
            let topic = format!("/uav{id}/state");
            if run.hostile && k == 2 && id == 1 {
                let mut nan = state.clone();
                nan.pose.x = f64::NAN;
                let mut far = state.clone();
                far.step = u64::MAX;
                let mut other = state.clone();
                other.uav_id = 2;
                let mut huge = state.clone();
                huge.pose.heading = 1e300;
                for h in [nan, far, other, huge] {
                    w.write(&topic, &qos, t + 1, t, &h).unwrap();
                }
            }
            if run.hostile_only == Some(k) && id == 1 {
                let mut nan = state.clone();
                nan.pose.x = f64::NAN;
                w.write(&topic, &qos, t + 1, t, &nan).unwrap();
                continue;
            }
            w.write(&topic, &qos, t + 1, t, &state).unwrap();
        }
        if run.stop_after == Some(k) {
            // A recorder killed here: no summary (the file is cut below).
            w.flush().unwrap();
            std::mem::forget(w);
            return;
        }
        for id in [1u32, 2] {
            if run.skip_cmd == Some((id, k)) {
                continue;
            }
            let layer = if id == 1 {
                CMD_LAYERS.get(k as usize).copied().unwrap_or(0)
            } else {
                HeadingRateCommand::TRACK
            };
            let cmd = HeadingRateCommand {
                uav_id: id,
                step: k,
                layer,
                heading_rate: if id == 1 { 0.1 } else { 0.2 },
                valid: true,
                ..Default::default()
            };
            if run.hostile && k == 2 && id == 2 {
                let bad = HeadingRateCommand {
                    layer: 9,
                    ..cmd.clone()
                };
                w.write(&format!("/uav{id}/cmd"), &qos, t + 2, t + 2, &bad)
                    .unwrap();
            }
            w.write(&format!("/uav{id}/cmd"), &qos, t + 2, t + 2, &cmd)
                .unwrap();
        }
        if k == 2 {
            // A replanned path later in the run: not the metrics' reference.
            w.write(
                "/uav1/reference_path",
                &qos,
                t + 3,
                t + 3,
                &ReferencePath {
                    uav_id: 1,
                    revision: 1,
                    replanned: true,
                    points: rectangle(300.0),
                    spacing: 2.0,
                    ..Default::default()
                },
            )
            .unwrap();
        }
    }
    w.finish().unwrap();
}

#[test]
fn metrics_from_a_hand_built_bag() {
    let path = tmp("hand.mcap");
    write_run(
        &path,
        &Run {
            steps: 5,
            skip_cmd: None,
            stop_after: None,
            ..Run::default()
        },
    );
    let bag = Bag::open(&path).unwrap();
    let r = report(&bag).unwrap();
    assert!(r.complete);
    assert_eq!(r.frames, 6);
    assert_eq!(r.partial_steps, 0);
    assert_eq!(r.uav_ids, [1, 2]);
    assert_eq!(r.run.scenario, "hand");
    let m = &r.metrics;
    assert_eq!(m.steps, 5);
    assert_eq!(m.uavs, 2);
    assert_eq!(m.failures, 1);
    assert_eq!(m.dynamic_failures, 1);
    assert_eq!((m.uav_uav_failures, m.static_failures), (0, 0));
    let e = &m.failure_events[0];
    assert_eq!((e.step, e.uav_id, e.object_id), (2, 1, 10));
    assert_eq!(e.object_kind, ObjectKind::Dynamic);
    assert_eq!((e.position.x, e.position.y), (104.0, 0.0));
    assert!(
        (m.min_separation_m - 15.0).abs() < 1e-12,
        "{}",
        m.min_separation_m
    );
    assert!((m.min_uav_separation_m - 100.0).abs() < 1e-12);
    assert!((m.distance_per_uav_m - 10.0).abs() < 1e-12);
    assert!((m.mean_collision_free_distance_m.unwrap() - 10.0).abs() < 1e-12);
    assert!(
        m.mean_cross_track_m.abs() < 1e-9,
        "{}",
        m.mean_cross_track_m
    );
    assert!(
        m.path_length_overhead.abs() < 1e-9,
        "{}",
        m.path_length_overhead
    );
    assert!((m.control_effort_rad2_s - 0.0125).abs() < 1e-12);
    let share = [7.0, 0.0, 1.0, 2.0, 2.0].map(|c| c / 12.0);
    for (a, b) in m.layer_share.iter().zip(share) {
        assert!((a - b).abs() < 1e-12, "{:?}", m.layer_share);
    }

    // The same frames fed straight to the accumulator give the same metrics.
    let f = run_frames(&bag).unwrap();
    let mut acc = MetricsAccumulator::new(30.0, 0.1, f.references.clone());
    f.frames.iter().for_each(|fr| acc.add(fr));
    assert_eq!(acc.finish(), r.metrics);
    assert!(f.frames.iter().all(|fr| fr.obstacles.len() == 1));
}

#[test]
fn a_missing_command_is_an_error_naming_topic_and_step() {
    let path = tmp("missing_cmd.mcap");
    write_run(
        &path,
        &Run {
            steps: 5,
            skip_cmd: Some((2, 2)),
            stop_after: None,
            ..Run::default()
        },
    );
    let bag = Bag::open(&path).unwrap();
    let e = report(&bag).unwrap_err();
    let text = e.to_string();
    assert!(matches!(e, BagError::Report { .. }), "{text}");
    assert!(text.contains("/uav2/cmd step 2"), "{text}");
    assert!(text.contains("missing_cmd.mcap"), "{text}");
}

#[test]
fn a_killed_recording_reports_its_complete_steps() {
    let path = tmp("killed.mcap");
    write_run(
        &path,
        &Run {
            steps: 5,
            skip_cmd: None,
            stop_after: Some(3),
            ..Run::default()
        },
    );
    let e = Bag::open(&path).unwrap_err();
    assert!(matches!(e, BagError::Unfinished { .. }), "{e}");
    let bag = Bag::recover(&path).unwrap();
    let r = report(&bag).unwrap();
    // Frames 0..=3 are complete (the commands of step 3 were never written, but frame
    // 3 needs those of step 2 only).
    assert!(!r.complete);
    assert_eq!(r.frames, 4);
    assert_eq!(r.partial_steps, 0);
    assert_eq!(r.metrics.failures, 1);
    assert!((r.metrics.distance_per_uav_m - 6.0).abs() < 1e-12);
}

#[test]
fn a_killed_recording_ends_its_frames_at_the_first_incomplete_step() {
    // /uav2/cmd of step 2 was not written before the kill at step 4 (a re-sent sample
    // arriving after later steps' states, lost with the unflushed chunk): frames
    // 0..=2 are complete, steps 3 and 4 are partly recorded.
    let path = tmp("killed_gap.mcap");
    write_run(
        &path,
        &Run {
            steps: 5,
            skip_cmd: Some((2, 2)),
            stop_after: Some(4),
            ..Run::default()
        },
    );
    let r = report(&Bag::recover(&path).unwrap()).unwrap();
    assert!(!r.complete);
    assert_eq!(r.frames, 3);
    assert_eq!(r.partial_steps, 2);
    assert_eq!(r.metrics.failures, 1);
    assert!((r.metrics.distance_per_uav_m - 4.0).abs() < 1e-12);
}

#[test]
fn a_gap_in_a_finished_bag_is_an_error() {
    let path = tmp("finished_gap.mcap");
    write_run(
        &path,
        &Run {
            steps: 5,
            skip_cmd: Some((1, 1)),
            stop_after: None,
            ..Run::default()
        },
    );
    let e = report(&Bag::open(&path).unwrap()).unwrap_err();
    let text = e.to_string();
    assert!(
        text.contains(
            "step 2 is incomplete (missing /uav1/cmd step 1) but later steps are recorded"
        ),
        "{text}"
    );
}

#[test]
fn a_bag_without_run_metadata_is_an_error() {
    let path = tmp("no_meta.mcap");
    let mut w = BagWriter::create(&path, BagOptions::default()).unwrap();
    w.write(
        "/uav1/state",
        &QosDescription::default(),
        0,
        0,
        &UavState::default(),
    )
    .unwrap();
    w.finish().unwrap();
    let e = report(&Bag::open(&path).unwrap()).unwrap_err();
    assert!(matches!(e, BagError::Metadata { .. }), "{e}");
    assert!(e.to_string().contains("hcas_run"), "{e}");
}

#[test]
fn hostile_copies_are_left_out_named_and_counted() {
    let clean = tmp("clean.mcap");
    write_run(
        &clean,
        &Run {
            steps: 5,
            ..Run::default()
        },
    );
    let path = tmp("hostile.mcap");
    write_run(
        &path,
        &Run {
            steps: 5,
            hostile: true,
            ..Run::default()
        },
    );
    let expected = report(&Bag::open(&clean).unwrap()).unwrap();
    assert!(expected.invalid.is_empty());
    for bag in [Bag::open(&path).unwrap(), Bag::recover(&path).unwrap()] {
        let r = report(&bag).unwrap();
        // The genuine copies are used: the metrics are the clean run's.
        assert_eq!(r.metrics, expected.metrics);
        let found: Vec<(String, u64, String)> = r
            .invalid
            .iter()
            .map(|m| (m.topic.clone(), m.step, m.field.clone()))
            .collect();
        let want = [
            ("/uav1/state", 2, "hcas_msgs/msg/UavState.pose.x"),
            ("/uav1/state", u64::MAX, "step"),
            ("/uav1/state", 2, "uav_id"),
            ("/uav1/state", 2, "hcas_msgs/msg/UavState.pose.heading"),
            ("/uav2/cmd", 2, "hcas_msgs/msg/HeadingRateCommand.layer"),
            (
                "/world/truth",
                2,
                "hcas_msgs/msg/Obstacle.obstacles[0].radius",
            ),
            (
                "/world/truth",
                2,
                "hcas_msgs/msg/Obstacle.obstacles[0].radius",
            ),
            (
                "/world/truth",
                2,
                "hcas_msgs/msg/Obstacle.obstacles[0].kind",
            ),
        ]
        .map(|(t, k, f)| (t.to_string(), k, f.to_string()));
        assert_eq!(found, want);
        let far = &r.invalid[1];
        assert_eq!(
            far.to_string(),
            format!(
                "/uav1/state step {}: step: {} is past the run's last step 5",
                u64::MAX,
                u64::MAX
            )
        );
    }
}

#[test]
fn a_step_with_only_an_invalid_message_is_missing() {
    let path = tmp("hostile_only.mcap");
    write_run(
        &path,
        &Run {
            steps: 5,
            hostile_only: Some(3),
            ..Run::default()
        },
    );
    let e = report(&Bag::open(&path).unwrap()).unwrap_err().to_string();
    assert!(
        e.contains(
            "step 3 is incomplete (missing /uav1/state step 3: its recorded message is \
             invalid, hcas_msgs/msg/UavState.pose.x: NaN is not finite)"
        ),
        "{e}"
    );
    // Recovered, the frames end before it.
    let r = report(&Bag::recover(&path).unwrap()).unwrap();
    assert_eq!((r.frames, r.partial_steps, r.invalid.len()), (3, 3, 1));
}
