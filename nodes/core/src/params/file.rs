//! Parameter files: the YAML that rcl reads, parsed into sections of flattened keys.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use serde_yaml_ng::Value;

use super::error::{ParamError, ParamErrorKind};
use super::set::node_pattern_matches;
use super::value::ParamValue;

/// One `node-pattern: ros__parameters: {…}` section, keys flattened.
#[derive(Debug, Clone, PartialEq)]
pub struct Section {
    /// Node pattern with a leading '/', e.g. `/**`, `/uav1/arbiter`, `/**/arbiter`.
    pub pattern: String,
    pub values: BTreeMap<String, ParamValue>,
}

/// A parsed parameter file.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamFile {
    /// Where the text came from (a path, or a label such as `-p`), for messages.
    pub origin: String,
    pub sections: Vec<Section>,
}

impl ParamFile {
    pub fn load(path: &Path) -> Result<Self, ParamError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| {
            ParamError::from(ParamErrorKind::Io {
                file: origin.clone(),
                message: e.to_string(),
            })
        })?;
        Self::parse(&text, &origin)
    }

    pub fn parse(text: &str, origin: &str) -> Result<Self, ParamError> {
        let format = |message: String| {
            ParamError::from(ParamErrorKind::Format {
                file: origin.to_string(),
                message,
            })
        };
        let root: Value = serde_yaml_ng::from_str(text).map_err(|e| format(e.to_string()))?;
        let Value::Mapping(nodes) = root else {
            return Err(format(
                "expected a mapping of node names to 'ros__parameters'".into(),
            ));
        };
        let mut sections = Vec::new();
        for (node, body) in nodes {
            let Value::String(node) = node else {
                return Err(format(format!("node key {node:?} is not a string")));
            };
            let pattern = if node.starts_with('/') {
                node.clone()
            } else {
                format!("/{node}")
            };
            let params = match &body {
                Value::Mapping(m) if m.len() == 1 => m.get("ros__parameters"),
                _ => None,
            };
            let Some(params) = params else {
                return Err(format(format!(
                    "section '{node}' must contain exactly the key 'ros__parameters'"
                )));
            };
            let mut values = BTreeMap::new();
            flatten(params, "", &mut values).map_err(|(key, message)| {
                ParamError::from(ParamErrorKind::BadValue {
                    file: origin.to_string(),
                    section: node.clone(),
                    key,
                    message,
                })
            })?;
            sections.push(Section { pattern, values });
        }
        Ok(Self {
            origin: origin.to_string(),
            sections,
        })
    }

    /// Checks every key of every section against what the nodes read: a key that
    /// no node matching its section reads is a typo or a stale name.
    /// `nodes` pairs each node's fully qualified name with the keys it read.
    pub fn check_known(&self, nodes: &[(String, BTreeSet<String>)]) -> Result<(), ParamError> {
        for section in &self.sections {
            let matching: Vec<&(String, BTreeSet<String>)> = nodes
                .iter()
                .filter(|(fqn, _)| node_pattern_matches(&section.pattern, fqn))
                .collect();
            for key in section.values.keys() {
                if !matching.iter().any(|(_, keys)| keys.contains(key)) {
                    let names: Vec<&str> = matching.iter().map(|(n, _)| n.as_str()).collect();
                    return Err(ParamError::from(ParamErrorKind::Unknown {
                        file: self.origin.clone(),
                        section: section.pattern.clone(),
                        key: key.clone(),
                        nodes: if names.is_empty() {
                            "no node matches".into()
                        } else {
                            names.join(", ")
                        },
                    }));
                }
            }
        }
        Ok(())
    }
}

fn flatten(
    value: &Value,
    prefix: &str,
    out: &mut BTreeMap<String, ParamValue>,
) -> Result<(), (String, String)> {
    let Value::Mapping(map) = value else {
        return Err((
            prefix.to_string(),
            "expected a mapping of parameter names".into(),
        ));
    };
    for (k, v) in map {
        let name = match k {
            Value::String(s) => s.clone(),
            other => {
                return Err((
                    prefix.to_string(),
                    format!("parameter name {other:?} is not a string"),
                ))
            }
        };
        let key = if prefix.is_empty() {
            name
        } else {
            format!("{prefix}.{name}")
        };
        match v {
            Value::Mapping(_) => flatten(v, &key, out)?,
            _ => {
                let pv = ParamValue::from_yaml(v).map_err(|m| (key.clone(), m))?;
                out.insert(key, pv);
            }
        }
    }
    Ok(())
}

/// The text of a parameter file with one `/**` section setting `values` (dotted
/// names as keys, which rcl and [`ParamFile::parse`] read as nested ones): how
/// `hcas launch` hands `-p` overrides to every node, since a node refuses a `-p`
/// it does not read.
pub fn overrides_file_text(values: &[(String, ParamValue)]) -> String {
    let mut params = serde_yaml_ng::Mapping::new();
    for (k, v) in values {
        params.insert(Value::String(k.clone()), v.to_yaml());
    }
    let mut section = serde_yaml_ng::Mapping::new();
    section.insert(
        Value::String("ros__parameters".into()),
        Value::Mapping(params),
    );
    let mut root = serde_yaml_ng::Mapping::new();
    root.insert(Value::String("/**".into()), Value::Mapping(section));
    serde_yaml_ng::to_string(&Value::Mapping(root)).expect("a mapping of scalars serializes")
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::params::ParamSet;

    /// A file of every kind of section and value (also for the tests of [`super::super::set`]).
    pub(in crate::params) const FILE: &str = r#"
/**:
  ros__parameters:
    period_s: 0.1
    uav:
      speed_m_s: 19
      name: "a"
    flags: [true, false]
/**/arbiter:
  ros__parameters:
    policy: hierarchical
/uav2/arbiter:
  ros__parameters:
    policy: dmpc_only
sensing_sim:
  ros__parameters:
    gains: [1, 2.5]
"#;

    #[test]
    fn overrides_file_round_trips_every_type() {
        let values = vec![
            ("uav.speed_m_s".to_string(), ParamValue::Double(19.0)),
            ("steps".to_string(), ParamValue::Integer(600)),
            ("policy".to_string(), ParamValue::String("dmpc_only".into())),
            ("flag".to_string(), ParamValue::Bool(true)),
            ("ids".to_string(), ParamValue::IntegerArray(vec![1, 2])),
            ("gains".to_string(), ParamValue::DoubleArray(vec![1.0, 0.5])),
        ];
        let text = overrides_file_text(&values);
        let f = ParamFile::parse(&text, "generated.yaml").unwrap();
        let set = ParamSet::resolve(&[f], "/uav1/arbiter");
        for (k, v) in &values {
            assert_eq!(
                set.iter().find(|(n, _)| *n == k).map(|(_, x)| x),
                Some(v),
                "{k} in {text}"
            );
        }
    }

    #[test]
    fn rejects_malformed_files() {
        for (text, needle) in [
            ("- a\n- b\n", "expected a mapping"),
            ("/**:\n  params: {a: 1}\n", "ros__parameters"),
            ("/**:\n  ros__parameters:\n    a: ~\n", "'a'"),
            (
                "/**:\n  ros__parameters:\n    a: [1, x]\n",
                "share one type",
            ),
            ("/**: [\n", "not a ROS 2 parameter file"),
        ] {
            let e = ParamFile::parse(text, "bad.yaml").unwrap_err().to_string();
            assert!(
                e.contains("bad.yaml") && e.contains(needle),
                "{text:?} -> {e}"
            );
        }
    }

    #[test]
    fn unknown_keys_are_reported() {
        let f = ParamFile::parse(FILE, "test.yaml").unwrap();
        let p = ParamSet::resolve(std::slice::from_ref(&f), "/uav1/arbiter");
        p.positive("period_s", "s").unwrap();
        let nodes = vec![(p.node().to_string(), p.read_keys())];
        let e = f.check_known(&nodes).unwrap_err().to_string();
        assert!(
            e.contains("test.yaml") && e.contains("not a parameter"),
            "{e}"
        );
    }
}
