//! `/diagnostics`: what a node dropped at its boundary, the ROS 2 way
//! (`diagnostic_msgs/msg/DiagnosticArray`, read by `ros2 topic echo`, rqt's robot
//! monitor and Foxglove's diagnostics panel).
//!
//! Every node publishes one `DiagnosticStatus` named after itself (its fully qualified
//! name): level `OK` while nothing was rejected, `WARN` once something was; message
//! `"<n> input messages rejected"`; one value per topic and reason
//! (key `"<topic>: <reason>"`, value the count) after the value `"step"` (the last step
//! the node had done, `"none"` before step 0) and the node's own counters (a key without
//! `": "`, such as the arbiter's [`STEPS_FELL_BACK`]). The header stamp is that step's
//! sim time. A node publishes when its counts changed, at most every [`MIN_INTERVAL`],
//! and once when it stops (even with nothing rejected), so a recorded run's bag holds
//! every node's final counts ([`node_reports`] reads them back).

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use hcas_msgs::diagnostic_msgs::msg::{DiagnosticArray, DiagnosticStatus, KeyValue};
use hcas_msgs::std_msgs::msg::Header;
use hcas_ros::{ros_warn, Logger, Publisher, RosError, RosNode};

use crate::boundary::Rejections;
use crate::topics::DEPTH;

/// The topic (absolute).
pub const TOPIC: &str = "/diagnostics";
/// The arbiter's counter of the steps whose decision fell back to a lower-priority
/// layer (the selected layer's command invalid or, in realtime, late).
pub const STEPS_FELL_BACK: &str = "steps fell back to a lower-priority layer";
/// The shortest time between two publications of a node's counts.
pub const MIN_INTERVAL: Duration = Duration::from_secs(1);
/// How long a stopping node waits after its final status, for reliable delivery
/// (ros2-client offers no wait for acknowledgements).
pub const FINAL_DELIVERY: Duration = Duration::from_millis(200);

/// A node's own counters: `(key, count)`, the key without `": "`.
pub type Counters = Vec<(&'static str, u64)>;

/// The status of node `fqn` with `rejections` and `counters`, after step `step` (sim
/// time `header`).
pub fn status_array(
    fqn: &str,
    rejections: &Rejections,
    counters: &[(&'static str, u64)],
    step: Option<u64>,
    header: Header,
) -> DiagnosticArray {
    let total = rejections.total();
    let mut values = vec![KeyValue {
        key: "step".into(),
        value: step.map_or_else(|| "none".into(), |k| k.to_string()),
    }];
    values.extend(counters.iter().map(|(key, n)| KeyValue {
        key: (*key).to_string(),
        value: n.to_string(),
    }));
    values.extend(rejections.iter().map(|(topic, reason, n)| KeyValue {
        key: format!("{topic}: {reason}"),
        value: n.to_string(),
    }));
    DiagnosticArray {
        header,
        status: vec![DiagnosticStatus {
            level: if total == 0 {
                DiagnosticStatus::OK
            } else {
                DiagnosticStatus::WARN
            },
            name: fqn.to_string(),
            message: format!("{total} input messages rejected"),
            hardware_id: String::new(),
            values,
        }],
    }
}

/// When a node's counts are due for publication (see the module docs).
#[derive(Debug)]
pub struct Schedule {
    published: (Rejections, Counters),
    last: Option<Instant>,
}

impl Default for Schedule {
    fn default() -> Self {
        Self::new()
    }
}

impl Schedule {
    pub fn new() -> Self {
        Self {
            published: (Rejections::default(), Counters::new()),
            last: None,
        }
    }

    fn changed(&self, rejections: &Rejections, counters: &[(&'static str, u64)]) -> bool {
        *rejections != self.published.0 || counters != self.published.1.as_slice()
    }

    /// Whether `rejections` or `counters` differ from those last published and
    /// [`MIN_INTERVAL`] has passed; if so, they count as published at `now`.
    pub fn due(
        &mut self,
        rejections: &Rejections,
        counters: &[(&'static str, u64)],
        now: Instant,
    ) -> bool {
        let changed = self.changed(rejections, counters);
        let waited = self
            .last
            .is_none_or(|t| now.duration_since(t) >= MIN_INTERVAL);
        if changed && waited {
            self.published = (rejections.clone(), counters.to_vec());
            self.last = Some(now);
        }
        changed && waited
    }

    /// When the next [`Schedule::due`] may be true for counts that changed.
    pub fn next_at(
        &self,
        rejections: &Rejections,
        counters: &[(&'static str, u64)],
    ) -> Option<Instant> {
        self.changed(rejections, counters)
            .then(|| self.last.map_or_else(Instant::now, |t| t + MIN_INTERVAL))
    }
}

/// A node's publisher of its counts on [`TOPIC`], on the [`Schedule`]: the rejections
/// it is given and the counters set on it.
pub struct Reporter {
    publisher: Publisher<DiagnosticArray>,
    schedule: Schedule,
    counters: Counters,
    fqn: String,
    period_s: f64,
}

impl Reporter {
    /// The reporter of `node`, whose step k is at sim time k·`period_s`.
    pub fn new<P: Send + Sync + 'static>(
        node: &mut RosNode<P>,
        period_s: f64,
    ) -> Result<Self, RosError> {
        Ok(Self {
            publisher: node.publisher::<DiagnosticArray>(TOPIC, DEPTH)?,
            schedule: Schedule::new(),
            counters: Counters::new(),
            fqn: node.fully_qualified_name().to_string(),
            period_s,
        })
    }

    /// Sets the node's counters (reported from the next publication on).
    pub fn set_counters(&mut self, counters: Counters) {
        self.counters = counters;
    }

    fn array(&self, rejections: &Rejections, last_done: Option<u64>) -> DiagnosticArray {
        let header = hcas_stack::convert::header(last_done.unwrap_or(0), self.period_s);
        status_array(&self.fqn, rejections, &self.counters, last_done, header)
    }

    /// Publishes `rejections` (after step `last_done`) if they are due. A failed
    /// publish is a warning on `log`: the counts are a report, never a reason to stop.
    pub async fn publish_if_due(
        &mut self,
        rejections: &Rejections,
        last_done: Option<u64>,
        log: &Logger,
    ) {
        if self
            .schedule
            .due(rejections, &self.counters, Instant::now())
        {
            if let Err(e) = self
                .publisher
                .publish_async(self.array(rejections, last_done))
                .await
            {
                ros_warn!(log, "{TOPIC}: {e}");
            }
        }
    }

    /// See [`Schedule::next_at`].
    pub fn next_at(&self, rejections: &Rejections) -> Option<Instant> {
        self.schedule.next_at(rejections, &self.counters)
    }

    /// Publishes the final counts, waits [`FINAL_DELIVERY`] and drops the publisher.
    pub async fn finish(self, rejections: &Rejections, last_done: Option<u64>, log: &Logger) {
        if let Some(summary) = rejections.summary() {
            ros_warn!(log, "messages rejected: {summary}");
        }
        for (key, n) in self.counters.iter().filter(|(_, n)| *n > 0) {
            ros_warn!(log, "{key}: {n}");
        }
        if let Err(e) = self
            .publisher
            .publish_async(self.array(rejections, last_done))
            .await
        {
            ros_warn!(log, "{TOPIC}: {e}");
        }
        tokio::time::sleep(FINAL_DELIVERY).await;
    }
}

/// One node's rejected inputs and counters as its last `/diagnostics` status said them.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeReport {
    /// Fully qualified node name.
    pub node: String,
    /// The last step the node had done (`None`: before step 0 or not said).
    pub step: Option<u64>,
    /// Rejected inputs: `(topic, reason, count)`.
    pub counts: Vec<(String, String, u64)>,
    /// The node's own counters: `(key, count)`.
    pub counters: Vec<(String, u64)>,
}

impl NodeReport {
    /// The count of counter `key` (0 when not said).
    pub fn counter(&self, key: &str) -> u64 {
        self.counters
            .iter()
            .find(|(k, _)| k == key)
            .map_or(0, |(_, n)| *n)
    }

    pub fn total(&self) -> u64 {
        self.counts
            .iter()
            .fold(0, |a, (_, _, n)| a.saturating_add(*n))
    }
}

/// The newest status of each node in `arrays` (in order of arrival), by node name. A
/// status this module did not write (another node's diagnostics on the same topic)
/// is read as far as it fits: values that are not `"<topic>: <reason>"` with a count
/// are left out.
pub fn node_reports<'a>(arrays: impl IntoIterator<Item = &'a DiagnosticArray>) -> Vec<NodeReport> {
    let mut newest: BTreeMap<String, NodeReport> = BTreeMap::new();
    for a in arrays {
        for s in &a.status {
            let mut r = NodeReport {
                node: s.name.clone(),
                step: None,
                counts: Vec::new(),
                counters: Vec::new(),
            };
            for kv in &s.values {
                if kv.key == "step" {
                    r.step = kv.value.parse().ok();
                    continue;
                }
                let Ok(n) = kv.value.parse::<u64>() else {
                    continue;
                };
                match kv.key.rsplit_once(": ") {
                    Some((topic, reason)) => {
                        r.counts.push((topic.to_string(), reason.to_string(), n));
                    }
                    None => r.counters.push((kv.key.clone(), n)),
                }
            }
            newest.insert(s.name.clone(), r);
        }
    }
    newest.into_values().collect()
}

/// The nodes' last counts recorded in `bag` (`None`: the bag has no [`TOPIC`], as a
/// bag of `hcas simulate`, where nothing crosses a node boundary).
pub fn bag_reports(bag: &hcas_bag::Bag) -> Result<Option<Vec<NodeReport>>, hcas_bag::BagError> {
    if bag.channel(TOPIC).is_none() {
        return Ok(None);
    }
    let arrays = bag.decode::<DiagnosticArray>(TOPIC)?;
    Ok(Some(node_reports(arrays.iter().map(|a| &a.msg))))
}

/// The table of [`node_reports`]' rejections for a run's final output: every node
/// with its total and counts, or one line when nothing was rejected.
pub fn rejections_table(nodes: &[NodeReport]) -> String {
    let total: u64 = nodes.iter().fold(0, |a, n| a.saturating_add(n.total()));
    if total == 0 {
        return format!("Inputs rejected: none ({} nodes reported)\n", nodes.len());
    }
    let mut out =
        String::from("| Node | Inputs rejected | Topic: reason ×count |\n|---|---|---|\n");
    for n in nodes.iter().filter(|n| n.total() > 0) {
        let what: Vec<String> = n
            .counts
            .iter()
            .map(|(t, r, c)| format!("{t}: {r} ×{c}"))
            .collect();
        out.push_str(&format!(
            "| {} | {} | {} |\n",
            n.node,
            n.total(),
            what.join(", ")
        ));
    }
    out
}

/// The arbiters' [`STEPS_FELL_BACK`] for a run's final output: one line with the
/// total and the arbiters that fell back.
pub fn fallbacks_line(nodes: &[NodeReport]) -> String {
    let fell: Vec<(&str, u64)> = nodes
        .iter()
        .map(|n| (n.node.as_str(), n.counter(STEPS_FELL_BACK)))
        .filter(|(_, c)| *c > 0)
        .collect();
    if fell.is_empty() {
        return "Steps that fell back to a lower-priority layer: none\n".to_string();
    }
    let total = fell.iter().fold(0u64, |a, (_, c)| a.saturating_add(*c));
    let each: Vec<String> = fell.iter().map(|(n, c)| format!("{n} {c}")).collect();
    format!(
        "Steps that fell back to a lower-priority layer: {total} ({})\n",
        each.join(", ")
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_status_round_trips_through_its_reader() {
        let mut r = Rejections::default();
        for _ in 0..3 {
            r.count("/uav1/cmd/dmpc", "foreign writer");
        }
        r.count("/fleet/intent", "invalid field");
        let a = status_array(
            "/uav1/arbiter",
            &r,
            &[(STEPS_FELL_BACK, 7)],
            Some(41),
            Header::default(),
        );
        let s = &a.status[0];
        assert_eq!(s.level, DiagnosticStatus::WARN);
        assert_eq!(s.message, "4 input messages rejected");
        assert_eq!(s.values[0].key, "step");
        assert_eq!(s.values[0].value, "41");
        let clean = status_array(
            "/uav2/arbiter",
            &Rejections::default(),
            &[(STEPS_FELL_BACK, 0)],
            None,
            Header::default(),
        );
        assert_eq!(clean.status[0].level, DiagnosticStatus::OK);
        let read = node_reports([&clean, &a]);
        assert_eq!(
            read,
            vec![
                NodeReport {
                    node: "/uav1/arbiter".into(),
                    step: Some(41),
                    counts: vec![
                        ("/fleet/intent".into(), "invalid field".into(), 1),
                        ("/uav1/cmd/dmpc".into(), "foreign writer".into(), 3),
                    ],
                    counters: vec![(STEPS_FELL_BACK.into(), 7)],
                },
                NodeReport {
                    node: "/uav2/arbiter".into(),
                    step: None,
                    counts: vec![],
                    counters: vec![(STEPS_FELL_BACK.into(), 0)],
                },
            ]
        );
        let table = rejections_table(&read);
        assert!(table.contains("| /uav1/arbiter | 4 | /fleet/intent: invalid field ×1, /uav1/cmd/dmpc: foreign writer ×3 |"), "{table}");
        assert!(!table.contains("/uav2/arbiter"));
        assert_eq!(
            rejections_table(&read[1..]),
            "Inputs rejected: none (1 nodes reported)\n"
        );
        assert_eq!(
            fallbacks_line(&read),
            "Steps that fell back to a lower-priority layer: 7 (/uav1/arbiter 7)\n"
        );
        assert_eq!(
            fallbacks_line(&read[1..]),
            "Steps that fell back to a lower-priority layer: none\n"
        );
    }

    #[test]
    fn counts_are_published_when_changed_at_most_once_a_second() {
        let mut s = Schedule::new();
        let mut r = Rejections::default();
        let t0 = Instant::now();
        assert!(!s.due(&r, &[], t0), "nothing to say");
        r.count("/uav1/state", "invalid field");
        assert!(s.due(&r, &[], t0));
        assert!(!s.due(&r, &[], t0), "already said");
        r.count("/uav1/state", "invalid field");
        assert!(!s.due(&r, &[], t0 + Duration::from_millis(500)));
        assert_eq!(s.next_at(&r, &[]), Some(t0 + MIN_INTERVAL));
        assert!(s.due(&r, &[], t0 + MIN_INTERVAL));
        assert_eq!(s.next_at(&r, &[]), None);
        let fell = [(STEPS_FELL_BACK, 1)];
        assert_eq!(
            s.next_at(&r, &fell),
            Some(t0 + 2 * MIN_INTERVAL),
            "a counter changed"
        );
        assert!(s.due(&r, &fell, t0 + 2 * MIN_INTERVAL));
        assert!(!s.due(&r, &fell, t0 + 3 * MIN_INTERVAL));
    }
}
