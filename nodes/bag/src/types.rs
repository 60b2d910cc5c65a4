//! The message types this build knows: every type generated in `hcas_msgs` (package
//! `hcas_msgs` and the vendored standard types), with their `ros2msg` schemas.

use hcas_msgs::RosMessage;

/// A type a bag's schema can be checked against.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct KnownType {
    /// `pkg/msg/Type`.
    pub type_name: &'static str,
    /// The complete `ros2msg` schema text ([`RosMessage::DEFINITION`]).
    pub definition: &'static str,
}

macro_rules! known {
    ($($ty:path),* $(,)?) => {
        &[$(KnownType { type_name: <$ty as RosMessage>::TYPE_NAME, definition: <$ty as RosMessage>::DEFINITION }),*]
    };
}

/// Every type generated in `hcas_msgs`, sorted by type name.
pub const KNOWN_TYPES: &[KnownType] = known![
    hcas_msgs::builtin_interfaces::msg::Duration,
    hcas_msgs::builtin_interfaces::msg::Time,
    hcas_msgs::diagnostic_msgs::msg::DiagnosticArray,
    hcas_msgs::diagnostic_msgs::msg::DiagnosticStatus,
    hcas_msgs::diagnostic_msgs::msg::KeyValue,
    hcas_msgs::geometry_msgs::msg::Point,
    hcas_msgs::geometry_msgs::msg::Pose,
    hcas_msgs::geometry_msgs::msg::Quaternion,
    hcas_msgs::geometry_msgs::msg::Vector3,
    hcas_msgs::msg::Conflict,
    hcas_msgs::msg::ConflictStatus,
    hcas_msgs::msg::HeadingRateCommand,
    hcas_msgs::msg::Intent,
    hcas_msgs::msg::Obstacle,
    hcas_msgs::msg::ObstacleArray,
    hcas_msgs::msg::ReferencePath,
    hcas_msgs::msg::ReferenceRevision,
    hcas_msgs::msg::State2D,
    hcas_msgs::msg::UavState,
    hcas_msgs::rosgraph_msgs::msg::Clock,
    hcas_msgs::sensor_msgs::msg::CompressedImage,
    hcas_msgs::std_msgs::msg::ColorRGBA,
    hcas_msgs::std_msgs::msg::Header,
    hcas_msgs::visualization_msgs::msg::Marker,
    hcas_msgs::visualization_msgs::msg::MarkerArray,
    hcas_msgs::visualization_msgs::msg::MeshFile,
    hcas_msgs::visualization_msgs::msg::UVCoordinate,
];

/// The known type of a schema name, if any.
pub fn known_type(type_name: &str) -> Option<&'static KnownType> {
    KNOWN_TYPES.iter().find(|t| t.type_name == type_name)
}

/// The known type names, comma-separated (for error messages).
pub(crate) fn known_names() -> String {
    KNOWN_TYPES
        .iter()
        .map(|t| t.type_name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// The lines of a schema that carry meaning: comments, trailing blanks and empty lines
/// removed, inner runs of whitespace collapsed. Two schemas with the same lines describe
/// the same wire layout.
pub(crate) fn significant_lines(definition: &str) -> Vec<String> {
    definition
        .lines()
        .map(|l| {
            // `#` starts a comment except inside a string constant's value; the hcas and
            // vendored definitions have no `#` in string constants, and a difference there
            // only makes the check stricter.
            let code = l.split('#').next().unwrap_or_default();
            code.split_whitespace().collect::<Vec<_>>().join(" ")
        })
        .filter(|l| !l.is_empty())
        .collect()
}

/// The first differing significant line of two schemas (1-based index, bag's, build's).
pub(crate) fn first_difference(bag: &str, build: &str) -> Option<(usize, String, String)> {
    let a = significant_lines(bag);
    let b = significant_lines(build);
    let n = a.len().max(b.len());
    (0..n).find_map(|i| {
        let x = a.get(i).cloned().unwrap_or_else(|| "<end>".into());
        let y = b.get(i).cloned().unwrap_or_else(|| "<end>".into());
        (x != y).then_some((i + 1, x, y))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_is_sorted_unique_and_complete() {
        let names: Vec<_> = KNOWN_TYPES.iter().map(|t| t.type_name).collect();
        let mut sorted = names.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(names, sorted);
        // Every package-qualified type named in a definition is in the table.
        for t in KNOWN_TYPES {
            for line in t.definition.lines() {
                if let Some(dep) = line.strip_prefix("MSG: ") {
                    let (pkg, name) = dep.split_once('/').unwrap();
                    assert!(known_type(&format!("{pkg}/msg/{name}")).is_some(), "{dep}");
                }
            }
        }
    }

    #[test]
    fn comments_and_blanks_do_not_count() {
        let a = "# c\nfloat64 x  # m\n\nfloat64 y\n";
        assert_eq!(first_difference(a, "float64   x\nfloat64 y"), None);
        assert_eq!(
            first_difference(a, "float64 x\nfloat32 y"),
            Some((2, "float64 y".into(), "float32 y".into()))
        );
        assert_eq!(
            first_difference(a, "float64 x"),
            Some((2, "float64 y".into(), "<end>".into()))
        );
    }
}
