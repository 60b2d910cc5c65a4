//! The generated types: names, schemas, constants, defaults, round trips and decoding errors.

use std::collections::BTreeSet;
use std::f64::consts::FRAC_1_SQRT_2;
use std::path::Path;

use hcas_msgs::builtin_interfaces::msg::{Duration, Time};
use hcas_msgs::cdr::{self, from_bytes, to_bytes};
use hcas_msgs::diagnostic_msgs::msg::{DiagnosticArray, DiagnosticStatus, KeyValue};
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

fn header(frame_id: &str) -> Header {
    Header {
        stamp: Time {
            sec: 42,
            nanosec: 100_000_000,
        },
        frame_id: frame_id.into(),
    }
}

fn pose(x: f64, y: f64, heading: f64) -> State2D {
    State2D { x, y, heading }
}

fn uav_state() -> UavState {
    UavState {
        header: header("world"),
        uav_id: 4,
        step: 421,
        pose: pose(-12.5, 800.25, -3.0),
        speed: 19.0,
        heading_rate: 0.6,
    }
}

fn obstacle(id: u32) -> Obstacle {
    Obstacle {
        id,
        kind: Obstacle::UAV,
        cooperative: true,
        x: 1.0,
        y: -1.0,
        vx: 19.0,
        vy: 0.0,
        radius: 0.0,
    }
}

fn marker() -> Marker {
    Marker {
        header: header("world"),
        ns: "paths".into(),
        id: 3,
        r#type: Marker::LINE_STRIP,
        action: Marker::ADD,
        pose: Pose::default(),
        scale: Vector3 {
            x: 2.0,
            y: 0.0,
            z: 0.0,
        },
        color: ColorRGBA {
            r: 0.0,
            g: 0.5,
            b: 1.0,
            a: 1.0,
        },
        lifetime: Duration { sec: 0, nanosec: 5 },
        frame_locked: true,
        points: vec![
            Point {
                x: 1.0,
                y: 2.0,
                z: 3.0,
            };
            3
        ],
        colors: vec![ColorRGBA::default(); 3],
        texture_resource: "embedded://tex".into(),
        texture: CompressedImage {
            header: header("camera"),
            format: "png".into(),
            data: vec![0x89, b'P', b'N', b'G'],
        },
        uv_coordinates: vec![UVCoordinate { u: 0.25, v: 0.75 }],
        text: "uav1 ✈".into(),
        mesh_resource: "embedded://mesh".into(),
        mesh_file: MeshFile {
            filename: "plane.stl".into(),
            data: vec![1, 2, 3],
        },
        mesh_use_embedded_materials: true,
    }
}

fn round_trip<T: RosMessage>(value: T) {
    let bytes = to_bytes(&value).unwrap();
    assert_eq!(bytes[..4], cdr::CDR_LE_HEADER, "{}", T::TYPE_NAME);
    assert_eq!(from_bytes::<T>(&bytes).unwrap(), value, "{}", T::TYPE_NAME);
    let default = T::default();
    assert_eq!(
        from_bytes::<T>(&to_bytes(&default).unwrap()).unwrap(),
        default,
        "{} (default)",
        T::TYPE_NAME
    );
}

#[test]
fn every_type_round_trips() {
    let mut tested = BTreeSet::new();
    macro_rules! round_trips {
        ($($t:ty => $value:expr),* $(,)?) => {
            $(
                round_trip::<$t>($value);
                tested.insert(<$t>::TYPE_NAME.to_string());
            )*
        };
    }
    round_trips!(
        State2D => pose(1.0, 2.0, 3.0),
        UavState => uav_state(),
        Obstacle => obstacle(9),
        ObstacleArray => ObstacleArray {
            header: header("world"),
            uav_id: 0,
            step: u64::MAX,
            obstacles: vec![obstacle(1), obstacle(2)],
        },
        ReferencePath => ReferencePath {
            header: header("world"),
            uav_id: 1,
            step: 12,
            revision: 7,
            replanned: true,
            points: (0..100).map(|i| pose(f64::from(i) * 1.9, 0.0, 0.0)).collect(),
            spacing: 1.9,
        },
        Conflict => Conflict {
            object_id: 5,
            kind: Obstacle::STATIC,
            region: Conflict::INNER,
            distance: 40.0,
            predicted_min_distance: 31.5,
            time_to_min: 1.2,
            blocks_path: true,
        },
        ReferenceRevision => ReferenceRevision {
            header: header("world"),
            uav_id: 3,
            step: 91,
            revision: u32::MAX,
        },
        ConflictStatus => ConflictStatus {
            header: header(""),
            uav_id: 2,
            step: 3,
            outer: true,
            middle: false,
            inner: true,
            conflicts: vec![Conflict::default(); 2],
        },
        HeadingRateCommand => HeadingRateCommand {
            header: header("world"),
            uav_id: 3,
            step: 10,
            layer: HeadingRateCommand::REACTIVE,
            heading_rate: -0.6,
            valid: true,
            predicted: vec![pose(0.0, 1.0, 2.0)],
            controls: vec![-0.6],
            solve_time: 0.003,
        },
        Intent => Intent {
            header: header("world"),
            uav_id: 4,
            step: 421,
            layer: HeadingRateCommand::DMPC,
            dt: 0.1,
            state: uav_state(),
            predicted: vec![pose(1.0, 1.0, 0.1); 20],
            controls: vec![0.1; 20],
        },
        Time => Time { sec: -1, nanosec: 999_999_999 },
        Duration => Duration { sec: i32::MAX, nanosec: 1 },
        Header => header("uav1/base_link"),
        ColorRGBA => ColorRGBA { r: 0.1, g: 0.2, b: 0.3, a: 0.4 },
        Clock => Clock { clock: Time { sec: 5, nanosec: 0 } },
        Point => Point { x: 1.0, y: 2.0, z: 3.0 },
        Quaternion => Quaternion { x: 0.0, y: 0.0, z: FRAC_1_SQRT_2, w: FRAC_1_SQRT_2 },
        Vector3 => Vector3 { x: -1.0, y: 0.0, z: 1.0 },
        Pose => Pose::default(),
        CompressedImage => marker().texture,
        UVCoordinate => UVCoordinate { u: 1.0, v: 0.0 },
        MeshFile => marker().mesh_file,
        Marker => marker(),
        MarkerArray => MarkerArray { markers: vec![marker(), Marker::default()] },
        KeyValue => KeyValue { key: "/uav1/cmd: foreign writer".into(), value: "12".into() },
        DiagnosticStatus => DiagnosticStatus {
            level: DiagnosticStatus::WARN,
            name: "/uav1/arbiter".into(),
            message: "12 input messages rejected".into(),
            hardware_id: String::new(),
            values: vec![KeyValue { key: "step".into(), value: "41".into() }],
        },
        DiagnosticArray => DiagnosticArray {
            header: header(""),
            status: vec![DiagnosticStatus::default(); 2],
        },
    );

    // Every .msg file of the crate has a type above.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut on_disk = BTreeSet::new();
    let mut dirs = vec![("hcas_msgs".to_string(), root.join("msg"))];
    for entry in std::fs::read_dir(root.join("ros_std")).unwrap() {
        let dir = entry.unwrap().path();
        if !dir.is_dir() {
            continue;
        }
        let package = dir.file_name().unwrap().to_str().unwrap().to_string();
        dirs.push((package, dir.join("msg")));
    }
    for (package, dir) in dirs {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            let name = path.file_stem().unwrap().to_str().unwrap();
            on_disk.insert(format!("{package}/msg/{name}"));
        }
    }
    assert_eq!(tested, on_disk);
}

#[test]
fn type_names() {
    assert_eq!(UavState::TYPE_NAME, "hcas_msgs/msg/UavState");
    assert_eq!(UavState::PACKAGE, "hcas_msgs");
    assert_eq!(UavState::NAME, "UavState");
    assert_eq!(UavState::dds_type_name(), "hcas_msgs::msg::dds_::UavState_");
    assert_eq!(Intent::TYPE_NAME, "hcas_msgs/msg/Intent");
    assert_eq!(
        HeadingRateCommand::TYPE_NAME,
        "hcas_msgs/msg/HeadingRateCommand"
    );
    assert_eq!(Header::TYPE_NAME, "std_msgs/msg/Header");
    assert_eq!(Time::TYPE_NAME, "builtin_interfaces/msg/Time");
    assert_eq!(Clock::TYPE_NAME, "rosgraph_msgs/msg/Clock");
    assert_eq!(Clock::dds_type_name(), "rosgraph_msgs::msg::dds_::Clock_");
    assert_eq!(MarkerArray::TYPE_NAME, "visualization_msgs/msg/MarkerArray");
}

fn msg_text(relative: &str) -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(relative)).unwrap()
}

/// The `MSG: ` lines of a schema, in order.
fn dependencies(definition: &str) -> Vec<&str> {
    definition
        .lines()
        .filter_map(|l| l.strip_prefix("MSG: "))
        .collect()
}

#[test]
fn intent_definition_is_the_rosbag2_schema() {
    let sep = "=".repeat(80);
    let expected = format!(
        "{}\n{sep}\nMSG: hcas_msgs/State2D\n{}\n{sep}\nMSG: hcas_msgs/UavState\n{}\n{sep}\nMSG: std_msgs/Header\n{}\n{sep}\nMSG: builtin_interfaces/Time\n{}",
        msg_text("msg/Intent.msg"),
        msg_text("msg/State2D.msg"),
        msg_text("msg/UavState.msg"),
        msg_text("ros_std/std_msgs/msg/Header.msg"),
        msg_text("ros_std/builtin_interfaces/msg/Time.msg"),
    );
    assert_eq!(Intent::DEFINITION, expected);
    assert!(Intent::DEFINITION.starts_with("# Broadcast on /fleet/intent"));
    // Each separator is a line of exactly 80 `=`, followed by the MSG: line.
    let lines: Vec<&str> = Intent::DEFINITION.lines().collect();
    for (i, line) in lines.iter().enumerate().filter(|(_, l)| l.starts_with('=')) {
        assert_eq!(*line, sep);
        assert!(lines[i + 1].starts_with("MSG: "));
    }
}

#[test]
fn definitions_name_each_dependency_once() {
    let marker = dependencies(Marker::DEFINITION);
    let unique: BTreeSet<_> = marker.iter().collect();
    assert_eq!(unique.len(), marker.len(), "{marker:?}");
    // Marker's own dependencies in sorted order, each followed at once by those of its
    // dependencies not seen yet (Pose brings Quaternion; CompressedImage brings Header, Time).
    assert_eq!(
        marker,
        [
            "builtin_interfaces/Duration",
            "geometry_msgs/Point",
            "geometry_msgs/Pose",
            "geometry_msgs/Quaternion",
            "geometry_msgs/Vector3",
            "sensor_msgs/CompressedImage",
            "std_msgs/Header",
            "builtin_interfaces/Time",
            "std_msgs/ColorRGBA",
            "visualization_msgs/MeshFile",
            "visualization_msgs/UVCoordinate",
        ]
    );
    assert_eq!(
        dependencies(MarkerArray::DEFINITION)[0],
        "visualization_msgs/Marker"
    );
    assert_eq!(dependencies(MarkerArray::DEFINITION).len(), 12);
    assert_eq!(dependencies(State2D::DEFINITION), Vec::<&str>::new());
    assert_eq!(State2D::DEFINITION, msg_text("msg/State2D.msg"));
    assert_eq!(dependencies(Clock::DEFINITION), ["builtin_interfaces/Time"]);
}

#[test]
fn constants_and_defaults_follow_the_msg_files() {
    assert_eq!(
        (Obstacle::STATIC, Obstacle::DYNAMIC, Obstacle::UAV),
        (0, 1, 2)
    );
    assert_eq!(
        (Conflict::OUTER, Conflict::MIDDLE, Conflict::INNER),
        (1, 2, 3)
    );
    assert_eq!(
        [
            HeadingRateCommand::TRACK,
            HeadingRateCommand::PATH,
            HeadingRateCommand::DMPC,
            HeadingRateCommand::REACTIVE,
            HeadingRateCommand::NONE,
        ],
        [0, 1, 2, 3, 4]
    );
    assert_eq!(
        (Marker::ARROW, Marker::ARROW_STRIP, Marker::DELETEALL),
        (0, 12, 3)
    );
    // geometry_msgs/Quaternion says `float64 w 1`: the identity rotation, as in rclpy.
    assert_eq!(Quaternion::default().w, 1.0);
    assert_eq!(Marker::default().pose.orientation.w, 1.0);
    assert_eq!(UavState::default().pose, State2D::default());
}

#[test]
fn big_endian_input_decodes() {
    let mut bytes = vec![0x00, 0x00, 0x00, 0x00];
    for v in [1.5f64, -2.0, 0.25] {
        bytes.extend_from_slice(&v.to_be_bytes());
    }
    assert_eq!(
        from_bytes::<State2D>(&bytes).unwrap(),
        pose(1.5, -2.0, 0.25)
    );
}

#[test]
fn decoding_errors_name_the_type_and_never_panic() {
    let good = to_bytes(&marker()).unwrap();
    for len in 0..good.len() {
        let e = from_bytes::<Marker>(&good[..len]).unwrap_err();
        assert!(
            e.to_string().contains("visualization_msgs/msg/Marker"),
            "{len}: {e}"
        );
    }
    // Flipping any byte either still decodes or fails cleanly.
    for i in 0..good.len() {
        let mut bad = good.clone();
        bad[i] ^= 0xff;
        let _ = from_bytes::<Marker>(&bad);
    }

    let e = from_bytes::<State2D>(&[0x00, 0x01]).unwrap_err();
    assert!(matches!(e, cdr::Error::TooShort { len: 2, .. }));
    assert_eq!(
        e.to_string(),
        "cannot decode hcas_msgs/msg/State2D: 2 bytes is too short for the 4-byte CDR header"
    );

    let e = from_bytes::<State2D>(&[0x00, 0x07, 0x00, 0x00]).unwrap_err();
    assert!(
        e.to_string().contains("encapsulation 00 07 is not CDR"),
        "{e}"
    );

    let mut padded = to_bytes(&pose(1.0, 2.0, 3.0)).unwrap();
    padded.extend_from_slice(&[0, 0, 0]);
    assert_eq!(from_bytes::<State2D>(&padded).unwrap(), pose(1.0, 2.0, 3.0));
    padded.push(0);
    let e = from_bytes::<State2D>(&padded).unwrap_err();
    assert!(
        matches!(e, cdr::Error::TrailingBytes { extra: 4, .. }),
        "{e}"
    );

    // A State2D is not a UavState, and a UavState is longer than a State2D.
    let state = to_bytes(&uav_state()).unwrap();
    assert!(from_bytes::<State2D>(&state).is_err());
    assert!(from_bytes::<UavState>(&to_bytes(&pose(0.0, 0.0, 0.0)).unwrap()).is_err());

    // bool must be 0 or 1; strings must be UTF-8.
    let mut command = to_bytes(&HeadingRateCommand::default()).unwrap();
    let valid_at = 4 + 8 + 4 + 1 + 3 + 4 + 4 + 8 + 1 + 7 + 8; // header, ids, step, layer, rate
    assert_eq!(command[valid_at], 0);
    command[valid_at] = 2;
    let e = from_bytes::<HeadingRateCommand>(&command).unwrap_err();
    assert!(e.to_string().contains("Boolean"), "{e}");
    let mut text = to_bytes(&header("ab")).unwrap();
    text[4 + 8 + 4] = 0xff;
    let e = from_bytes::<Header>(&text).unwrap_err();
    assert!(e.to_string().contains("UTF-8"), "{e}");
}
