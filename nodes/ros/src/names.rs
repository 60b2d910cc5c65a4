//! ROS 2 names: validation, expansion against a node's namespace and name, and
//! remapping, as rcl does it (REP 144 and the ROS 2 "Topic and Service name
//! mapping" design).
//!
//! - A name is absolute (`/a/b`), relative (`a/b`, resolved in the node's
//!   namespace) or private (`~/a`, resolved under the node's fully qualified name).
//! - Tokens match `[A-Za-z_][A-Za-z0-9_]*`; no empty token, no `__`, no trailing `/`.
//! - A remap rule `from:=to` has both sides expanded in the node's namespace; it
//!   applies when the expanded `from` equals the expanded name. The first matching
//!   rule wins, as in rcl. A rule may be limited to one node: `node:from:=to`.

/// Errors in names.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NameError {
    #[error("invalid ROS name '{name}': {reason}")]
    Invalid { name: String, reason: String },
}

fn invalid(name: &str, reason: &str) -> NameError {
    NameError::Invalid {
        name: name.to_string(),
        reason: reason.to_string(),
    }
}

/// Checks one token (a namespace, node or topic segment).
pub fn validate_token(name: &str, token: &str) -> Result<(), NameError> {
    let mut chars = token.chars();
    match chars.next() {
        None => return Err(invalid(name, "empty token")),
        Some(c) if c.is_ascii_digit() => return Err(invalid(name, "a token starts with a digit")),
        Some(c) if !(c.is_ascii_alphabetic() || c == '_') => {
            return Err(invalid(name, &format!("character '{c}' is not allowed")))
        }
        _ => {}
    }
    if let Some(c) = chars.find(|c| !(c.is_ascii_alphanumeric() || *c == '_')) {
        return Err(invalid(name, &format!("character '{c}' is not allowed")));
    }
    if token.contains("__") {
        return Err(invalid(name, "repeated underscores ('__') are reserved"));
    }
    Ok(())
}

/// Validates a fully qualified name (`/` alone, or `/tok/tok`).
pub fn validate_absolute(name: &str) -> Result<(), NameError> {
    if name == "/" {
        return Ok(());
    }
    let Some(rest) = name.strip_prefix('/') else {
        return Err(invalid(name, "not absolute"));
    };
    if rest.ends_with('/') {
        return Err(invalid(name, "ends with '/'"));
    }
    rest.split('/').try_for_each(|t| validate_token(name, t))
}

/// Validates a node namespace (absolute, possibly `/`).
pub fn validate_namespace(ns: &str) -> Result<(), NameError> {
    validate_absolute(ns)
}

/// Validates a node base name (one token).
pub fn validate_node_name(node: &str) -> Result<(), NameError> {
    validate_token(node, node)
}

/// Expands `name` for a node in `namespace` named `node` to a fully qualified name.
pub fn expand_name(name: &str, namespace: &str, node: &str) -> Result<String, NameError> {
    if name.is_empty() {
        return Err(invalid(name, "empty name"));
    }
    let join = |base: &str, rest: &str| {
        if base == "/" {
            format!("/{rest}")
        } else {
            format!("{base}/{rest}")
        }
    };
    let full = if name.starts_with('/') {
        name.to_string()
    } else if name == "~" {
        join(namespace, node)
    } else if let Some(rest) = name.strip_prefix("~/") {
        join(&join(namespace, node), rest)
    } else {
        join(namespace, name)
    };
    validate_absolute(&full)?;
    Ok(full)
}

/// One remap rule as given (`[node:]from:=to`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Remap {
    /// Only for this node name, if given.
    pub node: Option<String>,
    pub from: String,
    pub to: String,
}

impl Remap {
    /// Applies the first matching rule of `rules` to the fully qualified `name` of
    /// node `node` in `namespace`; returns `name` unchanged when none matches.
    pub fn apply(
        rules: &[Remap],
        name: &str,
        namespace: &str,
        node: &str,
    ) -> Result<String, NameError> {
        for r in rules
            .iter()
            .filter(|r| r.from != "__ns" && r.from != "__node" && r.from != "__name")
        {
            if r.node.as_deref().is_some_and(|n| n != node) {
                continue;
            }
            if expand_name(&r.from, namespace, node)? == name {
                return expand_name(&r.to, namespace, node);
            }
        }
        Ok(name.to_string())
    }

    /// The resolved name: expanded, then remapped.
    pub fn resolve(
        rules: &[Remap],
        name: &str,
        namespace: &str,
        node: &str,
    ) -> Result<String, NameError> {
        let full = expand_name(name, namespace, node)?;
        Self::apply(rules, &full, namespace, node)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expansion_follows_the_ros_rules() {
        assert_eq!(
            expand_name("state", "/uav1", "arbiter").unwrap(),
            "/uav1/state"
        );
        assert_eq!(
            expand_name("cmd/dmpc", "/uav1", "arbiter").unwrap(),
            "/uav1/cmd/dmpc"
        );
        assert_eq!(expand_name("state", "/", "sensing_sim").unwrap(), "/state");
        assert_eq!(
            expand_name("/fleet/intent", "/uav3", "arbiter").unwrap(),
            "/fleet/intent"
        );
        assert_eq!(
            expand_name("~/debug", "/uav1", "arbiter").unwrap(),
            "/uav1/arbiter/debug"
        );
        assert_eq!(
            expand_name("~/debug", "/", "arbiter").unwrap(),
            "/arbiter/debug"
        );
        assert_eq!(expand_name("~", "/a/b", "n").unwrap(), "/a/b/n");
    }

    #[test]
    fn invalid_names_are_rejected_with_a_reason() {
        for (name, reason) in [
            ("", "empty"),
            ("1abc", "digit"),
            ("a//b", "empty token"),
            ("a/", "ends with"),
            ("a-b", "'-'"),
            ("a__b", "repeated underscores"),
        ] {
            let e = expand_name(name, "/ns", "n").unwrap_err().to_string();
            assert!(e.contains(reason), "{name}: {e}");
        }
        assert!(validate_namespace("/uav1").is_ok());
        assert!(validate_namespace("uav1").is_err());
        assert!(validate_node_name("arbiter").is_ok());
        assert!(validate_node_name("arb/iter").is_err());
    }

    #[test]
    fn remaps_expand_both_sides_in_the_node_namespace() {
        let rules = vec![
            Remap {
                node: None,
                from: "cmd/reactive".into(),
                to: "cmd/reactive_alt".into(),
            },
            Remap {
                node: Some("dmpc_controller".into()),
                from: "/fleet/intent".into(),
                to: "/fleet/intent_delayed".into(),
            },
            Remap {
                node: None,
                from: "cmd/reactive".into(),
                to: "never".into(),
            },
        ];
        assert_eq!(
            Remap::resolve(&rules, "cmd/reactive", "/uav2", "arbiter").unwrap(),
            "/uav2/cmd/reactive_alt"
        );
        assert_eq!(
            Remap::resolve(&rules, "/uav2/cmd/reactive", "/uav2", "arbiter").unwrap(),
            "/uav2/cmd/reactive_alt"
        );
        assert_eq!(
            Remap::resolve(&rules, "cmd/track", "/uav2", "arbiter").unwrap(),
            "/uav2/cmd/track"
        );
        assert_eq!(
            Remap::resolve(&rules, "/fleet/intent", "/uav2", "arbiter").unwrap(),
            "/fleet/intent"
        );
        assert_eq!(
            Remap::resolve(&rules, "/fleet/intent", "/uav2", "dmpc_controller").unwrap(),
            "/fleet/intent_delayed"
        );
        assert_eq!(
            Remap::resolve(&rules, "state", "/", "sensing_sim").unwrap(),
            "/state"
        );
    }
}
