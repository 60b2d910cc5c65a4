//! The committed Foxglove layout (`docs/foxglove/hcas-layout.json`) loads as the
//! Foxglove app reads a layout file: its structure (`configById`, the panel tree of
//! `layout`, each panel id `Type!name` of a panel type the app has), and every topic and
//! message path its panels name resolves against the paper fleet's topics and the
//! `.msg` definitions the server advertises.

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;

use serde_json::Value;

fn layout() -> Value {
    let path = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .join("docs/foxglove/hcas-layout.json");
    let text = std::fs::read_to_string(&path).unwrap();
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The paper fleet's topics (UAVs 1–5) and their types, as the live server advertises.
fn topics() -> BTreeMap<String, &'static str> {
    hcas_ros_nodes::recorder::fleet_topics(&[1, 2, 3, 4, 5])
        .into_iter()
        .map(|t| (t.topic, t.type_name))
        .collect()
}

/// The fields (name → type) of each type of a `ros2msg` definition with its
/// dependencies: the type's own fields first, then `MSG: pkg/Type` sections.
fn fields_by_type(type_name: &str, definition: &str) -> BTreeMap<String, BTreeMap<String, String>> {
    let mut out: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
    let mut current = type_name.to_string();
    for line in definition.lines() {
        let line = line.split('#').next().unwrap_or("").trim();
        if let Some(t) = line.strip_prefix("MSG: ") {
            current = t.trim().to_string();
            continue;
        }
        if line.is_empty() || line.starts_with("===") || line.contains('=') {
            continue; // blank, separator or constant
        }
        let mut parts = line.split_whitespace();
        let (Some(ty), Some(name)) = (parts.next(), parts.next()) else {
            continue;
        };
        out.entry(current.clone())
            .or_default()
            .insert(name.to_string(), ty.to_string());
    }
    out
}

/// The type of the message path `path` (`field[:].field…`) in `type_name`, or what
/// does not resolve.
fn resolve(type_name: &str, path: &str) -> Result<String, String> {
    let known = hcas_bag::known_type(type_name).ok_or(format!("unknown type {type_name}"))?;
    let fields = fields_by_type(type_name, known.definition);
    let mut ty = type_name.to_string();
    for part in path.split('.') {
        let (name, indexed) = match part.find('[') {
            Some(i) => (&part[..i], true),
            None => (part, false),
        };
        // A field's type as written: `pkg/Type`, `Type` of the same package, or
        // `pkg/msg/Type` in the section names.
        let table = fields
            .iter()
            .find(|(k, _)| {
                **k == ty || k.replace("/msg/", "/") == ty || k.rsplit('/').next() == Some(&ty)
            })
            .map(|(_, v)| v)
            .ok_or(format!("no fields of {ty}"))?;
        let field = table.get(name).ok_or(format!(
            "{ty} has no field {name} (fields: {:?})",
            table.keys()
        ))?;
        let is_array = field.ends_with(']');
        if indexed && !is_array {
            return Err(format!("{name} of {ty} is not an array"));
        }
        ty = field.split('[').next().unwrap_or(field).to_string();
    }
    Ok(ty)
}

/// `topic.path` of a message path, split at the known topic it starts with.
fn split_message_path<'a>(
    value: &'a str,
    topics: &BTreeMap<String, &'static str>,
) -> Option<(&'a str, &'a str)> {
    topics
        .keys()
        .filter(|t| value.starts_with(t.as_str()) && value[t.len()..].starts_with('.'))
        .max_by_key(|t| t.len())
        .map(|t| (&value[..t.len()], &value[t.len() + 1..]))
}

fn panel_ids(node: &Value, out: &mut Vec<String>) {
    match node {
        Value::String(id) => out.push(id.clone()),
        Value::Object(o) => {
            assert!(
                o.contains_key("first") && o.contains_key("second") && o.contains_key("direction"),
                "a split of the layout tree needs first, second and direction: {node}"
            );
            let d = o["direction"].as_str().unwrap_or("");
            assert!(d == "row" || d == "column", "direction {d:?}");
            panel_ids(&o["first"], out);
            panel_ids(&o["second"], out);
        }
        _ => panic!("not a panel id or split: {node}"),
    }
}

#[test]
fn the_layout_has_a_panel_config_for_each_panel_of_its_tree_and_app_panel_types() {
    let l = layout();
    for key in [
        "configById",
        "layout",
        "globalVariables",
        "userNodes",
        "playbackConfig",
    ] {
        assert!(l.get(key).is_some(), "layout without {key}");
    }
    let mut ids = Vec::new();
    panel_ids(&l["layout"], &mut ids);
    let configured: BTreeSet<String> = l["configById"]
        .as_object()
        .unwrap()
        .keys()
        .cloned()
        .collect();
    assert_eq!(ids.iter().cloned().collect::<BTreeSet<_>>(), configured);
    assert_eq!(ids.len(), configured.len(), "a panel twice in the tree");
    let kinds: BTreeSet<&str> = ids.iter().map(|i| i.split('!').next().unwrap()).collect();
    // The asked-for panels: the 3D view of /viz, plots, the conflict status.
    assert!(kinds.is_superset(&BTreeSet::from(["3D", "Plot", "StateTransitions"])));
    for k in &kinds {
        assert!(
            ["3D", "Plot", "StateTransitions", "RawMessages"].contains(k),
            "panel type {k} is not one of the app's"
        );
    }
}

#[test]
fn every_topic_and_message_path_of_the_layout_resolves_against_the_fleet_s_messages() {
    let l = layout();
    let topics = topics();
    let cfg = l["configById"].as_object().unwrap();
    let mut resolved = 0;
    for (id, panel) in cfg {
        let kind = id.split('!').next().unwrap();
        match kind {
            "3D" => {
                for (topic, t) in panel["topics"].as_object().unwrap() {
                    assert_eq!(
                        topics.get(topic).copied(),
                        Some("visualization_msgs/msg/MarkerArray"),
                        "{id}: topic {topic}"
                    );
                    assert_eq!(t["visible"], Value::Bool(true));
                    resolved += 1;
                }
                assert_eq!(panel["followTf"], "world", "{id}: the fleet's frame");
            }
            "Plot" | "StateTransitions" => {
                for p in panel["paths"].as_array().unwrap() {
                    let value = p["value"].as_str().unwrap();
                    let (topic, path) = split_message_path(value, &topics)
                        .unwrap_or_else(|| panic!("{id}: {value} names no fleet topic"));
                    let ty = resolve(topics[topic], path)
                        .unwrap_or_else(|e| panic!("{id}: {value}: {e}"));
                    // Plots need numbers; state transitions numbers or booleans.
                    let numeric =
                        ["float64", "uint8", "uint32", "uint64", "bool"].contains(&ty.as_str());
                    assert!(numeric, "{id}: {value} is a {ty}");
                    resolved += 1;
                }
            }
            "RawMessages" => {
                let topic = panel["topicPath"].as_str().unwrap();
                assert!(topics.contains_key(topic), "{id}: {topic}");
                resolved += 1;
            }
            _ => unreachable!("checked by the other test"),
        }
    }
    assert!(resolved >= 3 * 5, "{resolved} paths");
}

#[test]
fn a_path_with_a_misspelt_field_or_an_index_into_a_scalar_does_not_resolve() {
    assert_eq!(
        resolve("hcas_msgs/msg/UavState", "heading_rate"),
        Ok("float64".into())
    );
    assert_eq!(
        resolve("hcas_msgs/msg/ConflictStatus", "conflicts[:].distance"),
        Ok("float64".into())
    );
    assert_eq!(
        resolve("hcas_msgs/msg/UavState", "pose.heading"),
        Ok("float64".into())
    );
    assert!(resolve("hcas_msgs/msg/UavState", "pose.theta").is_err());
    assert!(resolve("hcas_msgs/msg/UavState", "heading").is_err());
    assert!(resolve("hcas_msgs/msg/UavState", "speed[:]").is_err());
    assert!(resolve("hcas_msgs/msg/ConflictStatus", "conflicts[:].distanc").is_err());
}
