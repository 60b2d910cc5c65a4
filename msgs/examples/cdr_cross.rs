//! The Rust half of the CDR cross-check in `tests/interop/test_cdr_cross.py`: for each
//! line `<pkg/msg/Type> <hex CDR>` on stdin (bytes rclpy's `serialize_message` wrote),
//! decodes them with [`hcas_msgs::cdr::from_bytes`] and prints one line
//! `{"value": <the message as serde writes it>, "cdr": "<hex of to_bytes(value)>"}`
//! (or `{"error": "..."}`), so the test can check that this crate reads rclpy's bytes as
//! the values rclpy wrote, and writes them back byte for byte (padding aside).
//!
//! ```sh
//! echo "hcas_msgs/msg/State2D 00010000..." | cargo run -p hcas_msgs --example cdr_cross
//! ```

use std::io::{BufRead, Write};

use hcas_msgs::msg::{
    Conflict, ConflictStatus, HeadingRateCommand, Intent, Obstacle, ObstacleArray, ReferencePath,
    ReferenceRevision, State2D, UavState,
};
use hcas_msgs::rosgraph_msgs::msg::Clock;
use hcas_msgs::visualization_msgs::msg::MarkerArray;
use hcas_msgs::{cdr, RosMessage};

fn cross<M: RosMessage>(bytes: &[u8]) -> Result<serde_json::Value, String> {
    let value: M = cdr::from_bytes(bytes).map_err(|e| format!("decode {}: {e}", M::TYPE_NAME))?;
    let again = cdr::to_bytes(&value).map_err(|e| format!("encode {}: {e}", M::TYPE_NAME))?;
    Ok(serde_json::json!({
        "value": serde_json::to_value(&value).map_err(|e| e.to_string())?,
        "cdr": hex(&again),
    }))
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn unhex(text: &str) -> Result<Vec<u8>, String> {
    if !text.len().is_multiple_of(2) || !text.is_ascii() {
        return Err(format!(
            "not an even number of hex digits ({} bytes)",
            text.len()
        ));
    }
    (0..text.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&text[i..i + 2], 16).map_err(|e| format!("hex at {i}: {e}")))
        .collect()
}

fn line(text: &str) -> Result<serde_json::Value, String> {
    let (type_name, hex_cdr) = text
        .split_once(' ')
        .ok_or("expected `<pkg/msg/Type> <hex CDR>`")?;
    let bytes = unhex(hex_cdr.trim())?;
    macro_rules! dispatch {
        ($($t:ty),*) => {
            $(if type_name == <$t as RosMessage>::TYPE_NAME { return cross::<$t>(&bytes); })*
        };
    }
    dispatch!(
        Conflict,
        ConflictStatus,
        HeadingRateCommand,
        Intent,
        Obstacle,
        ObstacleArray,
        ReferencePath,
        ReferenceRevision,
        State2D,
        UavState,
        Clock,
        MarkerArray
    );
    Err(format!("unknown type {type_name:?}"))
}

fn main() {
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    for text in std::io::stdin().lock().lines() {
        let reply = match text.map_err(|e| e.to_string()).and_then(|t| line(&t)) {
            Ok(v) => v,
            Err(e) => serde_json::json!({ "error": e }),
        };
        if writeln!(out, "{reply}").is_err() {
            return;
        }
    }
}
