//! Writes a bag holding one message (or a few) of every hcas_msgs type, plus
//! rosgraph_msgs/Clock and visualization_msgs/MarkerArray, with non-trivial values, and a
//! JSON file of exactly what was written. The third-party reader checks
//! (`tests/interop/test_bag_readers.py`, `tests/interop/foxglove/check_bag.mjs`) decode
//! the bag and compare every field with the JSON.
//!
//! ```sh
//! cargo run -p hcas_bag --example bag_fixture -- OUT.mcap OUT.json
//! ```
//!
//! JSON layout: `{"metadata": {name: {key: value}}, "messages": [{"topic", "type",
//! "log_time_ns", "publish_time_ns", "value"}]}` with `value` the message as serde
//! writes it (field names of the `.msg`, `uint8[]` as arrays of numbers). Every float
//! is exactly representable in its type (float32 fields hold multiples of 1/64), and
//! every integer is below 2^53, so a JavaScript reader compares them exactly too.

use std::process::ExitCode;

use hcas_bag::{BagOptions, BagWriter, QosDescription, RunInfo};
use hcas_msgs::builtin_interfaces::msg::{Duration, Time};
use hcas_msgs::geometry_msgs::msg::{Point, Pose, Quaternion, Vector3};
use hcas_msgs::msg::{
    Conflict, ConflictStatus, HeadingRateCommand, Intent, Obstacle, ObstacleArray, ReferencePath,
    ReferenceRevision, State2D, UavState,
};
use hcas_msgs::rosgraph_msgs::msg::Clock;
use hcas_msgs::sensor_msgs::msg::CompressedImage;
use hcas_msgs::std_msgs::msg::{ColorRGBA, Header};
use hcas_msgs::visualization_msgs::msg::{Marker, MarkerArray, MeshFile, UVCoordinate};
use hcas_msgs::RosMessage;

const T_NS: u64 = 100_000_000;

fn header(step: u64, frame: &str) -> Header {
    Header {
        stamp: Time {
            sec: (step / 10) as i32,
            nanosec: ((step % 10) * T_NS) as u32,
        },
        frame_id: frame.into(),
    }
}

fn s2(x: f64, y: f64, heading: f64) -> State2D {
    State2D { x, y, heading }
}

fn uav_state(step: u64) -> UavState {
    UavState {
        header: header(step, "world"),
        uav_id: 1,
        step,
        pose: s2(
            -1234.5678 + step as f64 * 1.9,
            987.654_321,
            -std::f64::consts::PI + 0.1,
        ),
        speed: 19.0,
        heading_rate: -0.6 + step as f64 * 1e-3,
    }
}

fn obstacle(id: u32, kind: u8) -> Obstacle {
    Obstacle {
        id,
        kind,
        cooperative: kind == Obstacle::UAV,
        x: 150.25 * id as f64,
        y: -75.125,
        vx: if kind == Obstacle::STATIC { 0.0 } else { 3.5 },
        vy: if kind == Obstacle::STATIC {
            0.0
        } else {
            -1.0e-3
        },
        radius: if kind == Obstacle::UAV { 0.0 } else { 12.5 },
    }
}

fn conflict() -> Conflict {
    Conflict {
        object_id: 201,
        kind: Obstacle::DYNAMIC,
        region: Conflict::MIDDLE,
        distance: 64.031_242_374_328_49,
        predicted_min_distance: 31.75,
        time_to_min: 2.3,
        blocks_path: true,
    }
}

fn marker(id: i32) -> Marker {
    Marker {
        header: header(3, "world"),
        ns: "fleet".into(),
        id,
        r#type: Marker::LINE_STRIP,
        action: Marker::MODIFY,
        pose: Pose {
            position: Point {
                x: 1.5,
                y: -2.5,
                z: 100.0,
            },
            orientation: Quaternion {
                x: 0.0,
                y: 0.0,
                z: std::f64::consts::FRAC_1_SQRT_2,
                w: std::f64::consts::FRAC_1_SQRT_2,
            },
        },
        scale: Vector3 {
            x: 2.0,
            y: 0.5,
            z: 0.25,
        },
        color: ColorRGBA {
            r: 0.25,
            g: 0.5,
            b: 1.0,
            a: 0.75,
        },
        lifetime: Duration {
            sec: -2,
            nanosec: 500_000_000,
        },
        frame_locked: true,
        points: vec![
            Point {
                x: 0.0,
                y: 1.0,
                z: 2.0,
            },
            Point {
                x: -3.0,
                y: 4.5,
                z: 6.0e10,
            },
        ],
        colors: vec![
            ColorRGBA {
                r: 1.0,
                g: 0.0,
                b: 0.0,
                a: 1.0,
            },
            ColorRGBA {
                r: 0.015_625,
                g: 0.125,
                b: 0.875,
                a: 0.5,
            },
        ],
        texture_resource: "embedded://texture".into(),
        texture: CompressedImage {
            header: header(3, "camera"),
            format: "png".into(),
            data: vec![0x89, b'P', b'N', b'G', 0, 255],
        },
        uv_coordinates: vec![UVCoordinate { u: 0.25, v: 0.75 }],
        text: "uav1 ✈ naïve".into(),
        mesh_resource: "package://hcas/plane.dae".into(),
        mesh_file: MeshFile {
            filename: "plane.stl".into(),
            data: vec![1, 2, 3, 250],
        },
        mesh_use_embedded_materials: true,
    }
}

struct Fixture {
    bag: BagWriter,
    messages: Vec<serde_json::Value>,
}

impl Fixture {
    fn put<M: RosMessage>(
        &mut self,
        topic: &str,
        qos: &QosDescription,
        step: u64,
        msg: &M,
    ) -> Result<(), String> {
        let log = step * T_NS + 1_000; // recorded 1 µs after publication
        let publish = step * T_NS;
        self.bag
            .write(topic, qos, log, publish, msg)
            .map_err(|e| e.to_string())?;
        self.messages.push(serde_json::json!({
            "topic": topic,
            "type": M::TYPE_NAME,
            "log_time_ns": log,
            "publish_time_ns": publish,
            "value": serde_json::to_value(msg).map_err(|e| e.to_string())?,
        }));
        Ok(())
    }
}

fn run(bag_path: &str, json_path: &str) -> Result<(), String> {
    // Small chunks, so that the readers go through several chunks and their indexes.
    let options = BagOptions {
        chunk_size_bytes: 512,
        ..BagOptions::default()
    };
    let mut bag = BagWriter::create(bag_path, options).map_err(|e| e.to_string())?;
    let info = RunInfo {
        scenario: "fixture".into(),
        seed: 42,
        policy: "hierarchical".into(),
        sensing: "probabilistic".into(),
        radius_safe_m: 30.0,
        period_s: 0.1,
        steps: 3,
        uav_ids: vec![1, 2],
        judge: None,
    };
    bag.write_run_info(&info).map_err(|e| e.to_string())?;
    let mut f = Fixture {
        bag,
        messages: Vec::new(),
    };
    let reliable = QosDescription::default();
    let latched = QosDescription::transient_local(1);
    let sensor = QosDescription::best_effort(5);

    for step in 0..3u64 {
        let clock = Clock {
            clock: header(step, "").stamp,
        };
        f.put("/clock", &sensor, step, &clock)?;
        f.put(
            "/world/truth",
            &reliable,
            step,
            &ObstacleArray {
                header: header(step, "world"),
                uav_id: 0,
                step,
                obstacles: vec![
                    obstacle(1, Obstacle::UAV),
                    obstacle(101, Obstacle::STATIC),
                    obstacle(201, Obstacle::DYNAMIC),
                ],
            },
        )?;
        f.put("/uav1/state", &reliable, step, &uav_state(step))?;
    }
    f.put("/fixture/state2d", &reliable, 1, &s2(1.0e-300, -0.0, 1.5))?;
    f.put(
        "/fixture/obstacle",
        &reliable,
        1,
        &obstacle(7, Obstacle::DYNAMIC),
    )?;
    f.put("/fixture/conflict", &reliable, 1, &conflict())?;
    f.put(
        "/uav1/reference_path",
        &latched,
        0,
        &ReferencePath {
            header: header(0, "world"),
            uav_id: 1,
            step: 0,
            revision: 0,
            replanned: false,
            points: (0..40)
                .map(|i| s2(i as f64 * 1.9, 0.5 * i as f64, 0.25))
                .collect(),
            spacing: 2.046_338_193_854_653,
        },
    )?;
    f.put(
        "/uav1/reference_revision",
        &reliable,
        1,
        &ReferenceRevision {
            header: header(1, "world"),
            uav_id: 1,
            step: 1,
            revision: 4_000_000_000,
        },
    )?;
    f.put(
        "/uav1/conflicts",
        &reliable,
        1,
        &ConflictStatus {
            header: header(1, "world"),
            uav_id: 1,
            step: 1,
            outer: true,
            middle: true,
            inner: false,
            conflicts: vec![conflict(), Conflict::default()],
        },
    )?;
    f.put(
        "/uav1/cmd",
        &reliable,
        1,
        &HeadingRateCommand {
            header: header(1, "world"),
            uav_id: 1,
            step: 1,
            layer: HeadingRateCommand::DMPC,
            heading_rate: -0.412_345_678_9,
            valid: true,
            predicted: vec![s2(1.0, 2.0, 0.1), s2(2.9, 2.1, 0.15)],
            controls: vec![-0.412_345_678_9, 0.6],
            solve_time: 0.012_5,
        },
    )?;
    f.put(
        "/fleet/intent",
        &reliable,
        1,
        &Intent {
            header: header(1, "world"),
            uav_id: 1,
            step: 1,
            layer: HeadingRateCommand::REACTIVE,
            dt: 0.1,
            state: uav_state(1),
            predicted: vec![s2(3.0, 4.0, -0.5)],
            controls: vec![0.6, -0.6, 0.0, 1.0e-9],
        },
    )?;
    f.put(
        "/viz",
        &reliable,
        2,
        &MarkerArray {
            markers: vec![marker(0), marker(1)],
        },
    )?;

    let Fixture { bag, messages } = f;
    bag.finish().map_err(|e| e.to_string())?;
    let json = serde_json::json!({
        "metadata": { hcas_bag::RUN_METADATA: info.to_metadata() },
        "messages": messages,
    });
    let text = serde_json::to_string_pretty(&json).map_err(|e| e.to_string())?;
    std::fs::write(json_path, text).map_err(|e| format!("{json_path}: {e}"))?;
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [bag, json] = args.as_slice() else {
        eprintln!("usage: bag_fixture OUT.mcap OUT.json");
        return ExitCode::from(2);
    };
    match run(bag, json) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
