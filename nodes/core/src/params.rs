//! ROS 2 parameter files (`--params-file` YAML) and typed parameter access.
//!
//! The format is the one rcl reads:
//!
//! ```yaml
//! /**:                     # node pattern: `/**` every node, `/uav1/arbiter` one node,
//!   ros__parameters:       # `/**/arbiter` every arbiter, `*` one name token
//!     period_s: 0.1
//!     uav:                 # nested maps flatten with '.', giving `uav.speed_m_s`
//!       speed_m_s: 19.0
//! ```
//!
//! Sections apply in file order, later ones overriding earlier ones, as rclcpp does.
//! Value types follow the YAML scalar: `true` bool, `3` integer, `3.0` double,
//! `"3"` string, and homogeneous sequences of those. A double parameter also
//! accepts an integer literal (`speed_m_s: 19`); nothing else converts.
//!
//! Defaults have one source: the files in `params/`. Code never invents a value; a
//! parameter a layer needs and no file gives is an error naming the key and files.

use std::cell::RefCell;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::path::Path;

use serde_yaml_ng::Value;

/// A parameter value, typed as ROS 2 types them.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    Bool(bool),
    Integer(i64),
    Double(f64),
    String(String),
    BoolArray(Vec<bool>),
    IntegerArray(Vec<i64>),
    DoubleArray(Vec<f64>),
    StringArray(Vec<String>),
}

impl ParamValue {
    /// The ROS 2 type name, for messages ("double", "string array", …).
    pub fn type_name(&self) -> &'static str {
        match self {
            ParamValue::Bool(_) => "bool",
            ParamValue::Integer(_) => "integer",
            ParamValue::Double(_) => "double",
            ParamValue::String(_) => "string",
            ParamValue::BoolArray(_) => "bool array",
            ParamValue::IntegerArray(_) => "integer array",
            ParamValue::DoubleArray(_) => "double array",
            ParamValue::StringArray(_) => "string array",
        }
    }

    /// The YAML value (inverse of the file and command-line parsing: a double stays
    /// a double, `19.0`, never `19`).
    pub fn to_yaml(&self) -> Value {
        fn seq<T: Clone>(v: &[T], f: impl Fn(T) -> Value) -> Value {
            Value::Sequence(v.iter().cloned().map(f).collect())
        }
        match self {
            ParamValue::Bool(b) => Value::Bool(*b),
            ParamValue::Integer(i) => Value::Number((*i).into()),
            ParamValue::Double(d) => Value::Number((*d).into()),
            ParamValue::String(s) => Value::String(s.clone()),
            ParamValue::BoolArray(v) => seq(v, Value::Bool),
            ParamValue::IntegerArray(v) => seq(v, |i| Value::Number(i.into())),
            ParamValue::DoubleArray(v) => seq(v, |d| Value::Number(d.into())),
            ParamValue::StringArray(v) => seq(v, Value::String),
        }
    }

    /// Parses a value written on the command line (`-p name:=value`) with YAML rules.
    pub fn parse_cli(text: &str) -> Result<Self, String> {
        let value: Value = serde_yaml_ng::from_str(text).map_err(|e| e.to_string())?;
        Self::from_yaml(&value)
    }

    fn from_yaml(value: &Value) -> Result<Self, String> {
        match value {
            Value::Bool(b) => Ok(ParamValue::Bool(*b)),
            Value::Number(n) => {
                if let Some(i) = n.as_i64() {
                    Ok(ParamValue::Integer(i))
                } else {
                    n.as_f64()
                        .map(ParamValue::Double)
                        .ok_or_else(|| format!("number {n} out of range"))
                }
            }
            Value::String(s) => Ok(ParamValue::String(s.clone())),
            Value::Sequence(items) => Self::array_from_yaml(items),
            Value::Null => Err("an empty value (null) has no parameter type".into()),
            Value::Mapping(_) => Err("a mapping is not a parameter value".into()),
            Value::Tagged(t) => Err(format!("tagged value !{} is not a parameter value", t.tag)),
        }
    }

    fn array_from_yaml(items: &[Value]) -> Result<Self, String> {
        let scalars: Vec<ParamValue> = items
            .iter()
            .map(Self::from_yaml)
            .collect::<Result<_, _>>()?;
        let first = scalars
            .first()
            .ok_or("an empty array has no parameter type")?;
        let mismatch = || {
            format!(
                "array elements must share one type (first is {})",
                first.type_name()
            )
        };
        let numeric = scalars
            .iter()
            .all(|v| matches!(v, ParamValue::Integer(_) | ParamValue::Double(_)));
        let any_double = scalars.iter().any(|v| matches!(v, ParamValue::Double(_)));
        // A numeric array with any double is a double array (integers widen).
        let first = if numeric && any_double {
            &ParamValue::Double(0.0)
        } else {
            first
        };
        Ok(match first {
            ParamValue::Bool(_) => ParamValue::BoolArray(
                scalars
                    .iter()
                    .map(|v| {
                        if let ParamValue::Bool(b) = v {
                            Ok(*b)
                        } else {
                            Err(mismatch())
                        }
                    })
                    .collect::<Result<_, _>>()?,
            ),
            ParamValue::Integer(_) => ParamValue::IntegerArray(
                scalars
                    .iter()
                    .map(|v| {
                        if let ParamValue::Integer(i) = v {
                            Ok(*i)
                        } else {
                            Err(mismatch())
                        }
                    })
                    .collect::<Result<_, _>>()?,
            ),
            ParamValue::Double(_) => ParamValue::DoubleArray(
                scalars
                    .iter()
                    .map(|v| match v {
                        ParamValue::Double(d) => Ok(*d),
                        ParamValue::Integer(i) => Ok(*i as f64),
                        _ => Err(mismatch()),
                    })
                    .collect::<Result<_, _>>()?,
            ),
            ParamValue::String(_) => ParamValue::StringArray(
                scalars
                    .iter()
                    .map(|v| {
                        if let ParamValue::String(s) = v {
                            Ok(s.clone())
                        } else {
                            Err(mismatch())
                        }
                    })
                    .collect::<Result<_, _>>()?,
            ),
            _ => return Err("arrays of arrays are not parameter values".into()),
        })
    }
}

impl fmt::Display for ParamValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamValue::Bool(v) => write!(f, "{v}"),
            ParamValue::Integer(v) => write!(f, "{v}"),
            ParamValue::Double(v) => write!(f, "{v:?}"),
            ParamValue::String(v) => write!(f, "'{v}'"),
            ParamValue::BoolArray(v) => write!(f, "{v:?}"),
            ParamValue::IntegerArray(v) => write!(f, "{v:?}"),
            ParamValue::DoubleArray(v) => write!(f, "{v:?}"),
            ParamValue::StringArray(v) => write!(f, "{v:?}"),
        }
    }
}

/// An error reading or using parameters; it names the file (or origin) and key.
/// Boxed so that `Result<_, ParamError>` stays one pointer wide.
#[derive(Debug, thiserror::Error)]
#[error(transparent)]
pub struct ParamError(Box<ParamErrorKind>);

impl ParamError {
    pub fn kind(&self) -> &ParamErrorKind {
        &self.0
    }
}

impl From<ParamErrorKind> for ParamError {
    fn from(kind: ParamErrorKind) -> Self {
        Self(Box::new(kind))
    }
}

/// What went wrong with a parameter.
#[derive(Debug, thiserror::Error)]
pub enum ParamErrorKind {
    #[error("{file}: cannot read parameter file: {message}")]
    Io { file: String, message: String },
    #[error("{file}: not a ROS 2 parameter file: {message}")]
    Format { file: String, message: String },
    #[error("{file}: parameter '{key}' in section '{section}': {message}")]
    BadValue {
        file: String,
        section: String,
        key: String,
        message: String,
    },
    #[error("{origins}: parameter '{key}' (node {node}) is missing; expected {expected}")]
    Missing {
        origins: String,
        node: String,
        key: String,
        expected: String,
    },
    #[error("{origin}: parameter '{key}' (node {node}) is {found}; expected {expected}")]
    WrongType {
        origin: String,
        node: String,
        key: String,
        found: String,
        expected: String,
    },
    #[error("{origin}: parameter '{key}' (node {node}) = {value}: expected {expected}")]
    Invalid {
        origin: String,
        node: String,
        key: String,
        value: String,
        expected: String,
    },
    #[error("{file}: parameter '{key}' in section '{section}' is not a parameter of any node it matches ({nodes})")]
    Unknown {
        file: String,
        section: String,
        key: String,
        nodes: String,
    },
}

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

/// rcl's node-name matching: `*` matches one name token, `**` zero or more.
pub fn node_pattern_matches(pattern: &str, node_fqn: &str) -> bool {
    fn tokens(s: &str) -> Vec<&str> {
        s.split('/').filter(|t| !t.is_empty()).collect()
    }
    fn matches(p: &[&str], n: &[&str]) -> bool {
        match p.first() {
            None => n.is_empty(),
            Some(&"**") => (0..=n.len()).any(|skip| matches(&p[1..], &n[skip..])),
            Some(&"*") => !n.is_empty() && matches(&p[1..], &n[1..]),
            Some(tok) => n.first() == Some(tok) && matches(&p[1..], &n[1..]),
        }
    }
    matches(&tokens(pattern), &tokens(node_fqn))
}

/// The parameters one node sees: every matching section of every file, in order,
/// then command-line overrides. Records which keys the node read.
#[derive(Debug)]
pub struct ParamSet {
    node: String,
    values: BTreeMap<String, (ParamValue, String)>,
    origins: Vec<String>,
    read: RefCell<BTreeSet<String>>,
}

impl ParamSet {
    pub fn resolve(files: &[ParamFile], node_fqn: &str) -> Self {
        let mut values = BTreeMap::new();
        for file in files {
            for section in file
                .sections
                .iter()
                .filter(|s| node_pattern_matches(&s.pattern, node_fqn))
            {
                for (k, v) in &section.values {
                    values.insert(k.clone(), (v.clone(), file.origin.clone()));
                }
            }
        }
        Self {
            node: node_fqn.to_string(),
            values,
            origins: files.iter().map(|f| f.origin.clone()).collect(),
            read: RefCell::new(BTreeSet::new()),
        }
    }

    /// Fully qualified name of the node these parameters are for.
    pub fn node(&self) -> &str {
        &self.node
    }

    /// Sets (overrides) one value, as `-p name:=value` does.
    pub fn set(&mut self, key: &str, value: ParamValue, origin: &str) {
        self.values
            .insert(key.to_string(), (value, origin.to_string()));
    }

    /// Every value, with its origin.
    pub fn iter(&self) -> impl Iterator<Item = (&String, &ParamValue)> {
        self.values.iter().map(|(k, (v, _))| (k, v))
    }

    /// The keys read so far through the typed getters.
    pub fn read_keys(&self) -> BTreeSet<String> {
        self.read.borrow().clone()
    }

    fn lookup(&self, key: &str, expected: &str) -> Result<(&ParamValue, &str), ParamError> {
        self.read.borrow_mut().insert(key.to_string());
        self.values
            .get(key)
            .map(|(v, o)| (v, o.as_str()))
            .ok_or_else(|| {
                ParamError::from(ParamErrorKind::Missing {
                    origins: if self.origins.is_empty() {
                        "no parameter file".into()
                    } else {
                        self.origins.join(", ")
                    },
                    node: self.node.clone(),
                    key: key.to_string(),
                    expected: expected.to_string(),
                })
            })
    }

    fn wrong_type(
        &self,
        key: &str,
        origin: &str,
        found: &ParamValue,
        expected: &str,
    ) -> ParamError {
        ParamError::from(ParamErrorKind::WrongType {
            origin: origin.to_string(),
            node: self.node.clone(),
            key: key.to_string(),
            found: format!("{} {}", found.type_name(), found),
            expected: expected.to_string(),
        })
    }

    /// A double parameter satisfying `valid`, described by `expected` (e.g.
    /// "a double > 0 [m/s]"), which is also what errors say was expected.
    pub fn f64_where(
        &self,
        key: &str,
        expected: &str,
        valid: impl Fn(f64) -> bool,
    ) -> Result<f64, ParamError> {
        let (value, origin) = self.lookup(key, expected)?;
        let x = match value {
            ParamValue::Double(d) => *d,
            ParamValue::Integer(i) => *i as f64,
            other => return Err(self.wrong_type(key, origin, other, expected)),
        };
        if x.is_finite() && valid(x) {
            Ok(x)
        } else {
            Err(self.invalid(key, origin, &format!("{x}"), expected))
        }
    }

    /// A double parameter > 0.
    pub fn positive(&self, key: &str, unit: &str) -> Result<f64, ParamError> {
        self.f64_where(key, &format!("a double > 0 [{unit}]"), |x| x > 0.0)
    }

    /// A double parameter ≥ 0.
    pub fn non_negative(&self, key: &str, unit: &str) -> Result<f64, ParamError> {
        self.f64_where(key, &format!("a double ≥ 0 [{unit}]"), |x| x >= 0.0)
    }

    /// A probability in [0, 1].
    pub fn probability(&self, key: &str) -> Result<f64, ParamError> {
        self.f64_where(key, "a probability in [0, 1]", |x| (0.0..=1.0).contains(&x))
    }

    /// An integer parameter satisfying `valid`.
    pub fn i64_where(
        &self,
        key: &str,
        expected: &str,
        valid: impl Fn(i64) -> bool,
    ) -> Result<i64, ParamError> {
        let (value, origin) = self.lookup(key, expected)?;
        match value {
            ParamValue::Integer(i) if valid(*i) => Ok(*i),
            ParamValue::Integer(i) => Err(self.invalid(key, origin, &i.to_string(), expected)),
            other => Err(self.wrong_type(key, origin, other, expected)),
        }
    }

    pub fn bool(&self, key: &str) -> Result<bool, ParamError> {
        let (value, origin) = self.lookup(key, "a bool")?;
        match value {
            ParamValue::Bool(b) => Ok(*b),
            other => Err(self.wrong_type(key, origin, other, "a bool")),
        }
    }

    /// A string parameter satisfying `valid`, described by `expected`.
    pub fn string_where(
        &self,
        key: &str,
        expected: &str,
        valid: impl Fn(&str) -> bool,
    ) -> Result<String, ParamError> {
        let (value, origin) = self.lookup(key, expected)?;
        match value {
            ParamValue::String(s) if valid(s) => Ok(s.clone()),
            ParamValue::String(s) => Err(self.invalid(key, origin, &format!("'{s}'"), expected)),
            other => Err(self.wrong_type(key, origin, other, expected)),
        }
    }

    /// A string parameter that is one of `choices`.
    pub fn choice<'c>(&self, key: &str, choices: &[&'c str]) -> Result<&'c str, ParamError> {
        let expected = format!("one of {}", choices.join(", "));
        let (value, origin) = self.lookup(key, &expected)?;
        match value {
            ParamValue::String(s) => choices
                .iter()
                .find(|c| **c == s)
                .copied()
                .ok_or_else(|| self.invalid(key, origin, &format!("'{s}'"), &expected)),
            other => Err(self.wrong_type(key, origin, other, &expected)),
        }
    }

    /// An error for a value that breaks a rule spanning several parameters
    /// (e.g. radii out of order), attributed to `key`.
    pub fn invalid_relation(&self, key: &str, expected: &str) -> ParamError {
        let (value, origin) = self
            .values
            .get(key)
            .map(|(v, o)| (v.to_string(), o.clone()))
            .unwrap_or_else(|| ("<unset>".into(), self.origins.join(", ")));
        self.invalid(key, &origin, &value, expected)
    }

    fn invalid(&self, key: &str, origin: &str, value: &str, expected: &str) -> ParamError {
        ParamError::from(ParamErrorKind::Invalid {
            origin: origin.to_string(),
            node: self.node.clone(),
            key: key.to_string(),
            value: value.to_string(),
            expected: expected.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FILE: &str = r#"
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
    fn wildcards_follow_rcl() {
        assert!(node_pattern_matches("/**", "/uav1/arbiter"));
        assert!(node_pattern_matches("/**", "/arbiter"));
        assert!(node_pattern_matches("/**/arbiter", "/arbiter"));
        assert!(node_pattern_matches("/**/arbiter", "/a/b/arbiter"));
        assert!(node_pattern_matches("/*/arbiter", "/uav1/arbiter"));
        assert!(!node_pattern_matches("/*/arbiter", "/arbiter"));
        assert!(!node_pattern_matches("/uav1/arbiter", "/uav2/arbiter"));
        assert!(node_pattern_matches("/sensing_sim", "/sensing_sim"));
        assert!(!node_pattern_matches("/sensing_sim", "/uav1/sensing_sim"));
    }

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
    fn flattens_types_and_applies_sections_in_order() {
        let f = ParamFile::parse(FILE, "test.yaml").unwrap();
        let p1 = ParamSet::resolve(std::slice::from_ref(&f), "/uav1/arbiter");
        let p2 = ParamSet::resolve(std::slice::from_ref(&f), "/uav2/arbiter");
        assert_eq!(
            p1.choice("policy", &["hierarchical", "dmpc_only"]).unwrap(),
            "hierarchical"
        );
        assert_eq!(
            p2.choice("policy", &["hierarchical", "dmpc_only"]).unwrap(),
            "dmpc_only"
        );
        assert_eq!(p1.positive("uav.speed_m_s", "m/s").unwrap(), 19.0);
        let values: BTreeMap<String, ParamValue> =
            p1.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
        assert_eq!(values["flags"], ParamValue::BoolArray(vec![true, false]));
        assert_eq!(values["uav.name"], ParamValue::String("a".into()));
        let sim = ParamSet::resolve(&[f], "/sensing_sim");
        let values: BTreeMap<String, ParamValue> =
            sim.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
        assert_eq!(values["gains"], ParamValue::DoubleArray(vec![1.0, 2.5]));
    }

    #[test]
    fn errors_name_file_key_and_expectation() {
        let f = ParamFile::parse(FILE, "test.yaml").unwrap();
        let p = ParamSet::resolve(&[f], "/uav1/arbiter");
        let e = p.positive("uav.name", "m/s").unwrap_err().to_string();
        assert!(
            e.contains("test.yaml") && e.contains("uav.name") && e.contains("a double > 0"),
            "{e}"
        );
        let e = p.positive("uav.missing_m", "m").unwrap_err().to_string();
        assert!(
            e.contains("test.yaml") && e.contains("uav.missing_m") && e.contains("missing"),
            "{e}"
        );
        let e = p
            .f64_where("period_s", "a double > 1 [s]", |x| x > 1.0)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("period_s") && e.contains("0.1") && e.contains("> 1"),
            "{e}"
        );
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

    #[test]
    fn cli_values_use_yaml_typing() {
        assert_eq!(ParamValue::parse_cli("3").unwrap(), ParamValue::Integer(3));
        assert_eq!(
            ParamValue::parse_cli("3.5").unwrap(),
            ParamValue::Double(3.5)
        );
        assert_eq!(
            ParamValue::parse_cli("true").unwrap(),
            ParamValue::Bool(true)
        );
        assert_eq!(
            ParamValue::parse_cli("abc").unwrap(),
            ParamValue::String("abc".into())
        );
        assert_eq!(
            ParamValue::parse_cli("[1, 2]").unwrap(),
            ParamValue::IntegerArray(vec![1, 2])
        );
    }
}
