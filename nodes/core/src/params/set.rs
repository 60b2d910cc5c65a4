//! The parameters one node sees ([`ParamSet`]) and their typed accessors.

use std::cell::RefCell;
use std::collections::{BTreeMap, BTreeSet};

use super::error::{ParamError, ParamErrorKind};
use super::file::ParamFile;
use super::value::ParamValue;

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

    /// A double parameter in (0, `max`]: the upper bound keeps what the value sizes
    /// (samples, steps, memory) within what a run can hold.
    pub fn positive_at_most(&self, key: &str, unit: &str, max: f64) -> Result<f64, ParamError> {
        self.f64_where(key, &format!("a double in (0, {max}] [{unit}]"), |x| {
            x > 0.0 && x <= max
        })
    }

    /// A double parameter in \[`min`, `max`\].
    pub fn in_range(&self, key: &str, unit: &str, min: f64, max: f64) -> Result<f64, ParamError> {
        self.f64_where(key, &format!("a double in [{min}, {max}] [{unit}]"), |x| {
            (min..=max).contains(&x)
        })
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
    use crate::params::file::tests::FILE;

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
}
