//! A parameter value, typed from YAML as ROS 2 types it.

use std::fmt;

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

    pub(super) fn from_yaml(value: &Value) -> Result<Self, String> {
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

#[cfg(test)]
mod tests {
    use super::*;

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
