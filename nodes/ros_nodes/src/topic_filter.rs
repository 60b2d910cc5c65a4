//! Which of a launch's topics a recording keeps, with `ros2 bag record`'s options:
//! `--topics` (names), `-e`/`--regex` (a regular expression a name must match whole),
//! `-x`/`--exclude-regex` (names matching it are left out) and `-a`/`--all`. Without
//! `--topics` or `-e` every topic is kept but those [`left_out_by_default`] (`/viz` and
//! each UAV's `reference_revision`, which `--all` keeps too); `-x` applies to what the
//! others selected.

use regex_automata::meta::Regex;
use thiserror::Error;

use crate::recorder::RecordTopic;
use crate::topics;

/// Whether a recording leaves `topic` out unless `--all` or `--topics`/`-e` name it:
/// what the other topics already hold. `/viz` is a picture of them (drawn from
/// `state`, `/world/truth`, `cmd` and `reference_path` by [`crate::viz`]), about three
/// quarters of a bag that records it; `/uav<i>/reference_revision` repeats, every
/// step, the revision of the newest `reference_path` recorded (each is recorded with
/// the step it took force), and replays rebuild it from them.
pub fn left_out_by_default(topic: &str) -> bool {
    topic == topics::VIZ
        || topic
            .strip_suffix(topics::REFERENCE_REVISION)
            .and_then(|ns| ns.strip_suffix('/'))
            .and_then(|ns| ns.strip_prefix("/uav"))
            .is_some_and(|id| !id.is_empty() && id.bytes().all(|b| b.is_ascii_digit()))
}

/// A recording's topic selection.
#[derive(Debug, Clone, Default)]
pub struct TopicFilter {
    topics: Vec<String>,
    include: Option<Regex>,
    exclude: Option<Regex>,
    all: bool,
}

/// Why a selection cannot be used.
#[derive(Debug, Error, PartialEq, Eq)]
pub enum TopicFilterError {
    #[error("{option} {pattern:?} is not a regular expression: {problem}")]
    Regex {
        option: &'static str,
        pattern: String,
        problem: String,
    },
    #[error("--topics {topic}: not a topic of this launch (its topics: {known})")]
    UnknownTopic { topic: String, known: String },
    #[error("the topic selection leaves nothing to record")]
    Empty,
}

/// `pattern` anchored at both ends; the error is of the pattern as the user wrote it.
fn whole(option: &'static str, pattern: &str) -> Result<Regex, TopicFilterError> {
    let error = |e: regex_automata::meta::BuildError| TopicFilterError::Regex {
        option,
        pattern: pattern.to_string(),
        problem: e
            .syntax_error()
            .map_or_else(|| e.to_string(), ToString::to_string),
    };
    Regex::new(pattern).map_err(error)?;
    Regex::new(&format!("^(?:{pattern})$")).map_err(error)
}

impl TopicFilter {
    /// The selection of `topics` (exact names), `include` (`-e`) and `exclude` (`-x`).
    pub fn new(
        topics: Vec<String>,
        include: Option<&str>,
        exclude: Option<&str>,
    ) -> Result<Self, TopicFilterError> {
        Ok(Self {
            topics,
            include: include.map(|p| whole("--regex", p)).transpose()?,
            exclude: exclude.map(|p| whole("--exclude-regex", p)).transpose()?,
            all: false,
        })
    }

    /// With `all` (`-a`/`--all`), no names or expression select every topic, those
    /// [`left_out_by_default`] included.
    pub fn with_all(self, all: bool) -> Self {
        Self { all, ..self }
    }

    /// Whether `topic` is recorded.
    pub fn keeps(&self, topic: &str) -> bool {
        let everything = self.topics.is_empty() && self.include.is_none();
        let chosen = (everything && (self.all || !left_out_by_default(topic)))
            || self.topics.iter().any(|t| t == topic)
            || self.include.as_ref().is_some_and(|r| r.is_match(topic));
        chosen && !self.exclude.as_ref().is_some_and(|r| r.is_match(topic))
    }

    /// The topics of `all` it keeps. A `--topics` name that is not in `all` and an empty
    /// result are errors.
    pub fn select(&self, all: Vec<RecordTopic>) -> Result<Vec<RecordTopic>, TopicFilterError> {
        if let Some(t) = self
            .topics
            .iter()
            .find(|t| !all.iter().any(|a| &a.topic == *t))
        {
            return Err(TopicFilterError::UnknownTopic {
                topic: t.clone(),
                known: all
                    .iter()
                    .map(|a| a.topic.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        }
        let kept: Vec<RecordTopic> = all.into_iter().filter(|t| self.keeps(&t.topic)).collect();
        if kept.is_empty() {
            return Err(TopicFilterError::Empty);
        }
        Ok(kept)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recorder::fleet_topics;

    #[test]
    fn names_and_expressions_select_whole_names_and_exclusions_win() {
        let default = TopicFilter::default();
        assert!(!default.keeps("/viz") && default.keeps("/uav1/state"));
        assert!(!default.keeps("/uav12/reference_revision"));
        assert!(default.keeps("/uav1/reference_path"));
        assert!(
            default.keeps("/uav/reference_revision") && default.keeps("/x/reference_revision"),
            "only the fleet's own"
        );
        let all = TopicFilter::default().with_all(true);
        assert!(all.keeps("/viz") && all.keeps("/uav1/state"));
        let named = TopicFilter::new(vec!["/viz".into()], None, None).unwrap();
        assert!(named.keeps("/viz") && !named.keeps("/uav1/state"));
        let f = TopicFilter::new(
            vec!["/clock".into()],
            Some("/uav[0-9]+/state"),
            Some("/uav2/.*"),
        )
        .unwrap();
        assert!(f.keeps("/clock"));
        assert!(f.keeps("/uav1/state") && f.keeps("/uav10/state"));
        assert!(!f.keeps("/uav2/state"), "excluded");
        assert!(
            !f.keeps("/uav1/state_x"),
            "the expression matches the whole name"
        );
        assert!(!f.keeps("/viz"));
        let no_viz = TopicFilter::new(vec![], None, Some("/viz")).unwrap();
        assert!(!no_viz.keeps("/viz") && no_viz.keeps("/fleet/intent"));
    }

    #[test]
    fn a_selection_of_a_fleets_topics_names_what_is_wrong() {
        let fleet = fleet_topics(&[1, 2]);
        let n = fleet.len();
        let kept = TopicFilter::new(vec![], None, Some("/viz"))
            .unwrap()
            .with_all(true)
            .select(fleet.clone())
            .unwrap();
        assert_eq!(kept.len(), n - 1);
        assert!(kept.iter().all(|t| t.topic != "/viz"));
        let default = TopicFilter::default().select(fleet.clone()).unwrap();
        assert_eq!(
            default.len(),
            n - 3,
            "/viz and the two reference_revision are left out by default"
        );
        assert!(default
            .iter()
            .all(|t| t.topic != "/viz" && !t.topic.ends_with("/reference_revision")));
        let e = TopicFilter::new(vec!["/uav3/state".into()], None, None)
            .unwrap()
            .select(fleet.clone())
            .unwrap_err();
        assert!(
            matches!(&e, TopicFilterError::UnknownTopic { topic, known } if topic == "/uav3/state" && known.contains("/uav2/state")),
            "{e}"
        );
        assert_eq!(
            TopicFilter::new(vec![], Some("/nothing"), None)
                .unwrap()
                .select(fleet)
                .unwrap_err(),
            TopicFilterError::Empty
        );
        let bad = TopicFilter::new(vec![], Some("(unclosed"), None).unwrap_err();
        assert!(
            bad.to_string()
                .starts_with("--regex \"(unclosed\" is not a regular expression"),
            "{bad}"
        );
    }
}
