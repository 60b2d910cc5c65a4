//! The ROS 2 command line (`ros2 run`, `ros2 launch` pass it), parsed as rcl does:
//!
//! ```text
//! node [user args] --ros-args [-r [node:]from:=to] [-r __ns:=/ns] [-r __node:=name]
//!      [-p [node:]name:=value] [--params-file FILE] [--log-level LEVEL] [--] [user args]
//! ```
//!
//! Several `--ros-args` sections may appear; each ends at `--` or at the end. Values
//! of `-p` are YAML, as in rcl (`3` integer, `3.0` double, `true` bool, `[1, 2]`
//! array, anything else a string). An unknown flag inside a `--ros-args` section is
//! an error, as rclcpp's `UnknownROSArgsError`.

use std::path::PathBuf;

use hcas_core::params::ParamValue;

use crate::names::{validate_namespace, validate_node_name, Remap};

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RosArgsError {
    #[error("--ros-args: {flag} needs a value ({expected})")]
    MissingValue { flag: String, expected: String },
    #[error("--ros-args: malformed {flag} '{value}': {reason}")]
    Malformed {
        flag: String,
        value: String,
        reason: String,
    },
    #[error("--ros-args: unknown ROS argument '{0}'")]
    Unknown(String),
    #[error("ROS_DOMAIN_ID='{value}': expected an integer from 0 to 232")]
    DomainId { value: String },
}

/// One `-p` override.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamOverride {
    /// Only for this node name, if given (`node:name:=value`).
    pub node: Option<String>,
    pub name: String,
    pub value: ParamValue,
}

/// The parsed command line.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RosArgs {
    /// `-r __ns:=` (the last one wins).
    pub namespace: Option<String>,
    /// `-r __node:=` (the last one wins).
    pub node_name: Option<String>,
    /// Topic and service remaps, in order (the first match applies).
    pub remaps: Vec<Remap>,
    pub params: Vec<ParamOverride>,
    pub params_files: Vec<PathBuf>,
    pub log_level: Option<String>,
    /// Everything outside `--ros-args` sections, in order.
    pub user_args: Vec<String>,
}

impl RosArgs {
    /// The `-p` overrides that apply to node `node`, in order.
    pub fn params_for<'a>(&'a self, node: &'a str) -> impl Iterator<Item = &'a ParamOverride> + 'a {
        self.params
            .iter()
            .filter(move |p| p.node.as_deref().is_none_or(|n| n == node))
    }
}

fn malformed(flag: &str, value: &str, reason: &str) -> RosArgsError {
    RosArgsError::Malformed {
        flag: flag.to_string(),
        value: value.to_string(),
        reason: reason.to_string(),
    }
}

/// Splits `[node:]lhs:=rhs`.
fn split_rule<'a>(
    flag: &str,
    rule: &'a str,
) -> Result<(Option<&'a str>, &'a str, &'a str), RosArgsError> {
    let (lhs, rhs) = rule
        .split_once(":=")
        .ok_or_else(|| malformed(flag, rule, "expected 'from:=to'"))?;
    let (node, lhs) = match lhs.split_once(':') {
        Some((n, l)) => (Some(n), l),
        None => (None, lhs),
    };
    if lhs.is_empty() || rhs.is_empty() {
        return Err(malformed(
            flag,
            rule,
            "both sides of ':=' must be non-empty",
        ));
    }
    if let Some(n) = node {
        validate_node_name(n).map_err(|e| malformed(flag, rule, &e.to_string()))?;
    }
    Ok((node, lhs, rhs))
}

/// Parses `argv` (without the program name).
pub fn parse_ros_args<S: AsRef<str>>(argv: &[S]) -> Result<RosArgs, RosArgsError> {
    let mut out = RosArgs::default();
    let mut in_ros = false;
    let mut it = argv.iter().map(|s| s.as_ref());
    while let Some(arg) = it.next() {
        if arg == "--ros-args" {
            in_ros = true;
            continue;
        }
        if !in_ros {
            out.user_args.push(arg.to_string());
            continue;
        }
        let mut value = |expected: &str| {
            it.next().ok_or_else(|| RosArgsError::MissingValue {
                flag: arg.to_string(),
                expected: expected.to_string(),
            })
        };
        match arg {
            "--" => in_ros = false,
            "-r" | "--remap" => {
                let rule = value("a remap rule from:=to")?;
                let (node, from, to) = split_rule(arg, rule)?;
                match from {
                    "__ns" => {
                        let ns = if to.starts_with('/') {
                            to.to_string()
                        } else {
                            format!("/{to}")
                        };
                        validate_namespace(&ns)
                            .map_err(|e| malformed(arg, rule, &e.to_string()))?;
                        out.namespace = Some(ns);
                    }
                    "__node" | "__name" => {
                        validate_node_name(to).map_err(|e| malformed(arg, rule, &e.to_string()))?;
                        out.node_name = Some(to.to_string());
                    }
                    _ if from.starts_with("__") => {
                        return Err(malformed(arg, rule, "unknown special rule"))
                    }
                    _ => out.remaps.push(Remap {
                        node: node.map(str::to_string),
                        from: from.to_string(),
                        to: to.to_string(),
                    }),
                }
            }
            "-p" | "--param" => {
                let rule = value("a parameter name:=value")?;
                let (node, name, text) = split_rule(arg, rule)?;
                let value = ParamValue::parse_cli(text).map_err(|e| malformed(arg, rule, &e))?;
                out.params.push(ParamOverride {
                    node: node.map(str::to_string),
                    name: name.to_string(),
                    value,
                });
            }
            "--params-file" => out
                .params_files
                .push(PathBuf::from(value("a YAML parameter file")?)),
            "--log-level" => {
                let level = value("a log level (debug, info, warn, error, fatal)")?;
                let name = level
                    .rsplit_once(":=")
                    .map_or(level, |(_, l)| l)
                    .to_ascii_lowercase();
                if !["debug", "info", "warn", "error", "fatal"].contains(&name.as_str()) {
                    return Err(malformed(
                        arg,
                        level,
                        "expected debug, info, warn, error or fatal",
                    ));
                }
                out.log_level = Some(name);
            }
            "--enable-rosout-logs"
            | "--disable-rosout-logs"
            | "--enable-stdout-logs"
            | "--disable-stdout-logs" => {}
            other => return Err(RosArgsError::Unknown(other.to_string())),
        }
    }
    Ok(out)
}

/// The DDS domain from `ROS_DOMAIN_ID` (`None` or empty → 0), 0 to 232 as rmw allows.
pub fn domain_id(value: Option<&str>) -> Result<u16, RosArgsError> {
    match value.map(str::trim) {
        None | Some("") => Ok(0),
        Some(v) => v
            .parse::<u16>()
            .ok()
            .filter(|d| *d <= 232)
            .ok_or(RosArgsError::DomainId {
                value: v.to_string(),
            }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<RosArgs, RosArgsError> {
        parse_ros_args(&s.split_whitespace().collect::<Vec<_>>())
    }

    #[test]
    fn parses_what_ros2_launch_passes() {
        let a = parse("--ros-args -r __node:=arbiter -r __ns:=/uav1 --params-file /tmp/p.yaml -p policy:=dmpc_only").unwrap();
        assert_eq!(a.node_name.as_deref(), Some("arbiter"));
        assert_eq!(a.namespace.as_deref(), Some("/uav1"));
        assert_eq!(a.params_files, vec![PathBuf::from("/tmp/p.yaml")]);
        assert_eq!(
            a.params[0],
            ParamOverride {
                node: None,
                name: "policy".into(),
                value: ParamValue::String("dmpc_only".into())
            }
        );
    }

    #[test]
    fn sections_user_args_and_node_prefixes() {
        let a = parse("--scenario x.yaml --ros-args -r cmd/reactive:=cmd/alt -p arbiter:period_s:=0.2 -- --steps 3 --ros-args --remap arbiter:a:=b").unwrap();
        assert_eq!(a.user_args, vec!["--scenario", "x.yaml", "--steps", "3"]);
        assert_eq!(a.remaps.len(), 2);
        assert_eq!(
            a.remaps[1],
            Remap {
                node: Some("arbiter".into()),
                from: "a".into(),
                to: "b".into()
            }
        );
        assert_eq!(a.params[0].value, ParamValue::Double(0.2));
        assert_eq!(a.params_for("arbiter").count(), 1);
        assert_eq!(a.params_for("sensing_sim").count(), 0);
        assert_eq!(
            parse("--ros-args -r __ns:=uav2")
                .unwrap()
                .namespace
                .as_deref(),
            Some("/uav2")
        );
    }

    #[test]
    fn bad_input_gets_a_named_error() {
        for (args, needle) in [
            ("--ros-args -r cmd", "malformed -r 'cmd'"),
            ("--ros-args -r :=b", "non-empty"),
            ("--ros-args -r", "-r needs a value"),
            ("--ros-args -p x", "malformed -p 'x'"),
            ("--ros-args -p x:=[1, a", "malformed -p"),
            ("--ros-args -r __ns:=/9bad", "digit"),
            ("--ros-args -r __node:=a/b", "not allowed"),
            ("--ros-args -r __bogus:=x", "unknown special"),
            (
                "--ros-args --frobnicate",
                "unknown ROS argument '--frobnicate'",
            ),
            (
                "--ros-args --log-level loud",
                "malformed --log-level 'loud'",
            ),
            ("--ros-args --params-file", "--params-file needs a value"),
        ] {
            let e = parse(args).unwrap_err().to_string();
            assert!(e.contains(needle), "{args}: {e}");
        }
    }

    #[test]
    fn domain_id_follows_rmw() {
        assert_eq!(domain_id(None).unwrap(), 0);
        assert_eq!(domain_id(Some("")).unwrap(), 0);
        assert_eq!(domain_id(Some("42")).unwrap(), 42);
        assert_eq!(domain_id(Some("232")).unwrap(), 232);
        for bad in ["233", "-1", "x"] {
            assert!(domain_id(Some(bad))
                .unwrap_err()
                .to_string()
                .contains("0 to 232"));
        }
    }
}
