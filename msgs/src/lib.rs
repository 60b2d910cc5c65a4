//! `hcas_msgs`: the messages of hcas and the standard ROS 2 messages its nodes use.
//!
//! Every type is generated at build time (by `hcas_msggen`, see `build.rs`) from `.msg`
//! files, so the Rust structs cannot drift from what `rosidl` builds for rclpy and rclcpp:
//! - [`msg`]: package `hcas_msgs`, from `msgs/msg/*.msg` (the source of truth of
//!   DESIGN.md): [`msg::State2D`], [`msg::UavState`], [`msg::Obstacle`],
//!   [`msg::ObstacleArray`], [`msg::ReferencePath`], [`msg::ReferenceRevision`], [`msg::Conflict`],
//!   [`msg::ConflictStatus`], [`msg::HeadingRateCommand`], [`msg::Intent`];
//! - [`builtin_interfaces`], [`std_msgs`], [`rosgraph_msgs`], [`geometry_msgs`],
//!   [`sensor_msgs`], [`visualization_msgs`]: the official ROS 2 Kilted definitions,
//!   vendored verbatim under `msgs/ros_std/` (only the closure of `Header`, `Clock` and
//!   `MarkerArray`).
//!
//! Conventions of the hcas messages: positions in metres in the fleet's local ENU frame
//! (x east, y north), headings in radians from +x counter-clockwise, rates in rad/s,
//! times in seconds unless a field says otherwise; each field's doc gives its unit.
//!
//! Structs keep the `.msg` field order, which is the CDR wire layout, and derive
//! `Debug, Clone, PartialEq, Default, serde::Serialize, serde::Deserialize`; `.msg`
//! constants are associated consts (`Obstacle::DYNAMIC`); a field named like a Rust
//! keyword is a raw identifier (`Marker::r#type`). [`RosMessage`] gives each type's ROS
//! names and `ros2msg` schema; [`cdr`] encodes and decodes messages as ROS 2 does.
#![warn(missing_docs)]

include!(concat!(env!("OUT_DIR"), "/messages.rs"));

pub mod cdr;

/// A ROS 2 message type: its names and its schema. Implemented for every generated type.
pub trait RosMessage:
    serde::Serialize
    + serde::de::DeserializeOwned
    + Clone
    + std::fmt::Debug
    + PartialEq
    + Default
    + Send
    + Sync
    + 'static
{
    /// The ROS 2 package, e.g. `"hcas_msgs"`.
    const PACKAGE: &'static str;
    /// The type name inside the package, e.g. `"UavState"`.
    const NAME: &'static str;
    /// The full ROS 2 type name, `"<package>/msg/<name>"`, e.g. `"hcas_msgs/msg/UavState"`
    /// (what `ros2 topic info` shows and rosbag2 stores as the schema name).
    const TYPE_NAME: &'static str;
    /// The complete `ros2msg` schema, as rosbag2's MCAP storage writes it: the type's
    /// `.msg` text, then each message type it uses (transitively, once each, depth first,
    /// sorted by `pkg/Type` within a message) as a line of 80 `=`, a line
    /// `MSG: <pkg>/<Type>` and that type's `.msg` text.
    const DEFINITION: &'static str;

    /// The DDS topic type name ROS 2 uses on the wire, e.g.
    /// `"hcas_msgs::msg::dds_::UavState_"`.
    fn dds_type_name() -> String {
        format!("{}::msg::dds_::{}_", Self::PACKAGE, Self::NAME)
    }
}

/// Types generated from `tests/fixture/msg/*.msg`, which use every `.msg` feature.
#[cfg(test)]
#[allow(missing_docs)]
mod fixture {
    include!(concat!(env!("OUT_DIR"), "/fixture.rs"));
}

#[cfg(test)]
mod fixture_tests {
    use crate::cdr::{from_bytes, to_bytes};
    use crate::fixture::msg::{Everything, Inner, Nothing};
    use crate::RosMessage;

    #[test]
    fn defaults_come_from_the_msg_file() {
        let e = Everything::default();
        assert!(e.flag);
        assert_eq!((e.raw, e.letter, e.small, e.port), (7, 66, -128, 0x1F90));
        assert_eq!(e.huge, i64::MIN);
        assert_eq!(e.ratio, 0.1f32);
        assert_eq!(e.tiny, -2.5e-3);
        assert_eq!(e.unbounded_limit, f64::INFINITY);
        assert_eq!(e.name, "default name");
        assert_eq!(e.short_name, "abc");
        assert_eq!(e.bytes, vec![1, 2, 3]);
        assert_eq!(e.triple, [1, -2, 3]);
        assert_eq!(e.wide, [0.0; 40]);
        assert_eq!(e.words, vec!["a,b".to_string(), "c".to_string()]);
        assert!(e.short_words.is_empty());
        assert_eq!(e.pair, [false, true]);
        assert_eq!(e.inner.value, 1.5);
        assert_eq!(e.inner_pair[1].value, 1.5);
        assert_eq!(e.inner_wide.len(), 34);
        assert_eq!(e.inner_wide[33], Inner::default());
        assert_eq!((e.r#type, e.self_), (0, 0));
    }

    #[test]
    fn constants_have_their_types_and_values() {
        assert_eq!(Everything::NEG, -5i32);
        assert_eq!(Everything::MAX, u64::MAX);
        assert_eq!(Everything::RATIO, 2.5f64);
        assert_eq!(Everything::GREETING, "say \"hi\"");
        let yes: bool = Everything::YES;
        assert!(yes);
        assert_eq!(Everything::MASK, 0xffu8);
        assert_eq!(Everything::LETTER, b'A');
    }

    #[test]
    fn big_arrays_and_nested_arrays_round_trip() {
        let mut e = Everything::default();
        e.wide[39] = -1.25;
        e.inner_wide[20].label = "twenty".into();
        e.inner_some.push(Inner {
            value: 3.0,
            label: "x".into(),
        });
        e.short_words = vec!["ab".into()];
        let bytes = to_bytes(&e).unwrap();
        assert_eq!(from_bytes::<Everything>(&bytes).unwrap(), e);
    }

    #[test]
    fn a_message_without_fields_is_one_zero_byte() {
        assert_eq!(
            to_bytes(&Nothing::default()).unwrap(),
            [0x00, 0x01, 0x00, 0x00, 0x00]
        );
    }

    #[test]
    fn same_package_references_resolve_and_appear_in_the_definition() {
        let def = Everything::DEFINITION;
        assert!(def.contains("\nMSG: hcas_fixture_msgs/Inner\nfloat64 value 1.5"));
        assert!(def.contains("\nMSG: hcas_fixture_msgs/Nothing\n# A message without fields.\n"));
    }
}
