//! Checks the CDR encoding against the hand-derived bytes of `tests/interop/golden_cdr.json`,
//! the same file the rclpy interop test checks `serialize_message` against.

use hcas_msgs::cdr::{from_bytes, to_bytes};
use hcas_msgs::msg::{Intent, Obstacle, ReferencePath, State2D, UavState};
use hcas_msgs::rosgraph_msgs::msg::Clock;
use hcas_msgs::std_msgs::msg::Header;
use hcas_msgs::visualization_msgs::msg::Marker;
use hcas_msgs::RosMessage;
use serde_json::Value;

const GOLDEN: &str = include_str!("../../tests/interop/golden_cdr.json");

/// The bytes of a case: its `[hex, explanation]` chunks joined.
fn case_bytes(case: &Value) -> Vec<u8> {
    let hex: String = case["bytes"]
        .as_array()
        .expect("`bytes` is a list")
        .iter()
        .map(|chunk| chunk[0].as_str().expect("a chunk is [hex, explanation]"))
        .collect::<Vec<_>>()
        .join(" ");
    hex.split_whitespace()
        .map(|b| u8::from_str_radix(b, 16).unwrap_or_else(|_| panic!("bad hex byte {b:?}")))
        .collect()
}

fn hex(bytes: &[u8]) -> String {
    bytes
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect::<Vec<_>>()
        .join(" ")
}

fn check<T: RosMessage>(case: &Value) {
    let name = case["name"].as_str().unwrap();
    let value: T = serde_json::from_value(case["value"].clone())
        .unwrap_or_else(|e| panic!("case {name}: value is not a {}: {e}", T::TYPE_NAME));
    let expected = case_bytes(case);
    let actual = to_bytes(&value).unwrap();
    assert_eq!(
        hex(&actual),
        hex(&expected),
        "case {name}: encoding differs (left: Rust, right: golden)"
    );
    assert_eq!(
        from_bytes::<T>(&expected).unwrap(),
        value,
        "case {name}: decoding differs"
    );
}

#[test]
fn encodings_match_the_golden_bytes() {
    let golden: Value = serde_json::from_str(GOLDEN).expect("golden_cdr.json is JSON");
    let cases = golden["cases"].as_array().expect("`cases` is a list");
    let mut types: Vec<&str> = Vec::new();
    for case in cases {
        let type_name = case["type"].as_str().expect("`type` is a string");
        macro_rules! dispatch {
            ($($t:ty),* $(,)?) => {
                $(if type_name == <$t>::TYPE_NAME {
                    check::<$t>(case);
                } else)* {
                    panic!("case {}: no Rust type for {type_name}", case["name"]);
                }
            };
        }
        dispatch!(
            State2D,
            Header,
            UavState,
            Obstacle,
            ReferencePath,
            Intent,
            Clock,
            Marker
        );
        types.push(type_name);
    }
    for required in [
        State2D::TYPE_NAME,
        Header::TYPE_NAME,
        Obstacle::TYPE_NAME,
        ReferencePath::TYPE_NAME,
    ] {
        assert!(types.contains(&required), "no golden case for {required}");
    }
}
