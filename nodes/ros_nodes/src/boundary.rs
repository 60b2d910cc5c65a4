//! What a node does with a sample before any layer sees it: who published it
//! ([`Gate`], see [`crate::writers`]) and the count of what it dropped
//! ([`Rejections`]). Shared by the node host and the simulator.

use std::collections::{BTreeMap, VecDeque};
use std::sync::Arc;

use hcas_ros::ros2_client::gid::Gid;
use hcas_ros::{ros_info, ros_warn, Logger, WriterNames};

use crate::writers::{Verdict, Writers};

/// Whether the `n`-th of a kind of problem is due a warning: the 1st, 10th, 100th, …
pub fn warning_due(n: u64) -> bool {
    let mut due = 1u64;
    while due < n {
        due = due.saturating_mul(10);
    }
    due == n
}

/// Rejected messages counted by topic and reason. A warning is due at the 1st, 10th,
/// 100th, … of each (so a flood cannot flood the log).
#[derive(Debug, Default, Clone, PartialEq, Eq)]
pub struct Rejections {
    counts: BTreeMap<(String, &'static str), u64>,
}

impl Rejections {
    /// Counts one; the count so far when a warning is due.
    pub fn count(&mut self, topic: &str, reason: &'static str) -> Option<u64> {
        let n = self.counts.entry((topic.to_string(), reason)).or_default();
        *n = n.saturating_add(1);
        warning_due(*n).then_some(*n)
    }

    /// Counts a sample of `topic` dropped for `reason` and warns on `log` when due
    /// (the 1st, 10th, 100th, … of each topic and reason), with `detail`.
    pub fn reject(&mut self, log: &Logger, topic: &str, reason: &'static str, detail: &str) {
        if let Some(n) = self.count(topic, reason) {
            ros_warn!(
                log,
                "{topic}: message rejected ({reason}: {detail}); {n} so far"
            );
        }
    }

    /// `(topic, reason, count)`, by topic then reason.
    pub fn iter(&self) -> impl Iterator<Item = (&str, &'static str, u64)> + '_ {
        self.counts.iter().map(|((t, r), n)| (t.as_str(), *r, *n))
    }

    /// Every message rejected.
    pub fn total(&self) -> u64 {
        self.counts.values().fold(0, |a, n| a.saturating_add(*n))
    }

    /// `topic reason ×n, …`, or `None` when nothing was rejected.
    pub fn summary(&self) -> Option<String> {
        (!self.counts.is_empty()).then(|| {
            self.iter()
                .map(|(t, r, n)| format!("{t} {r} ×{n}"))
                .collect::<Vec<_>>()
                .join(", ")
        })
    }
}

/// Samples from writers the graph has not named yet, kept until it does: at most this
/// many (the oldest dropped past it, as `unidentified writer`).
pub const MAX_HELD: usize = 1024;

/// The reason a sample of a foreign writer is counted under.
pub const FOREIGN_WRITER: &str = "foreign writer";
/// The reason a sample held past [`MAX_HELD`] is counted under.
pub const UNIDENTIFIED_WRITER: &str = "unidentified writer";

/// What [`Gate::admit`] decided.
#[derive(Debug, PartialEq)]
pub enum Admit<T> {
    /// From its owner: use it.
    Pass(T),
    /// From the first publisher of a topic no fleet node publishes, now its owner
    /// (its node name): use it.
    Adopted(T, String),
    /// From another node (`writer`), not the owner (`owner`): dropped.
    Foreign { writer: String, owner: String },
    /// From a writer the graph has not named yet: held until it does.
    Held,
}

impl<T> Admit<T> {
    /// The sample to use, if any: an adopted owner is logged on `log`, a foreign
    /// writer's sample counted in `rejections` as [`FOREIGN_WRITER`] of `topic`, a held
    /// one waits (`None`).
    pub fn into_sample(self, topic: &str, rejections: &mut Rejections, log: &Logger) -> Option<T> {
        match self {
            Admit::Pass(m) => Some(m),
            Admit::Adopted(m, writer) => {
                ros_info!(
                    log,
                    "{topic}: no node of the fleet publishes it; {writer}, its first publisher, owns it"
                );
                Some(m)
            }
            Admit::Foreign { writer, owner } => {
                let detail = format!("published by {writer}, not by its owner {owner}");
                rejections.reject(log, topic, FOREIGN_WRITER, &detail);
                None
            }
            Admit::Held => None,
        }
    }
}

/// Which node declared a writer (the graph's answer, [`WriterNames`]).
pub trait WriterLookup {
    fn node_of(&self, writer: &Gid) -> Option<Arc<str>>;
}

impl WriterLookup for WriterNames {
    fn node_of(&self, writer: &Gid) -> Option<Arc<str>> {
        WriterNames::node_of(self, writer)
    }
}

impl WriterLookup for std::collections::HashMap<Gid, String> {
    fn node_of(&self, writer: &Gid) -> Option<Arc<str>> {
        self.get(writer).map(|n| Arc::from(n.as_str()))
    }
}

/// A sample the [`Gate`] holds: input index, UAV id, writer and the sample.
struct HeldSample<T> {
    input: usize,
    uav_id: u32,
    writer: Gid,
    sample: T,
}

/// Admits each sample by its publisher: the graph's name of its writer
/// ([`WriterLookup`]) checked against the input's owner ([`Writers`]).
pub struct Gate<T> {
    writers: Writers,
    held: VecDeque<HeldSample<T>>,
}

impl<T> Gate<T> {
    pub fn new(writers: Writers) -> Self {
        Self {
            writers,
            held: VecDeque::new(),
        }
    }

    /// Admits `sample` of input `input` about UAV `uav_id` written by `writer`. Also
    /// returns the input of a held sample pushed out by [`MAX_HELD`] newer ones.
    pub fn admit(
        &mut self,
        names: &impl WriterLookup,
        input: usize,
        uav_id: u32,
        writer: Gid,
        sample: T,
    ) -> (Admit<T>, Option<usize>) {
        match names.node_of(&writer) {
            Some(name) => (
                decide(&mut self.writers, input, uav_id, &name, sample),
                None,
            ),
            None => {
                let dropped = if self.held.len() >= MAX_HELD {
                    self.held.pop_front().map(|h| h.input)
                } else {
                    None
                };
                self.held.push_back(HeldSample {
                    input,
                    uav_id,
                    writer,
                    sample,
                });
                (Admit::Held, dropped)
            }
        }
    }

    /// The held samples whose writer `names` names now, decided, in arrival order,
    /// with their input index (call it when the graph has changed).
    pub fn release(&mut self, names: &impl WriterLookup) -> Vec<(usize, Admit<T>)> {
        let mut out = Vec::new();
        let mut still = VecDeque::new();
        for h in self.held.drain(..) {
            match names.node_of(&h.writer) {
                Some(name) => out.push((
                    h.input,
                    decide(&mut self.writers, h.input, h.uav_id, &name, h.sample),
                )),
                None => still.push_back(h),
            }
        }
        self.held = still;
        out
    }

    /// How many samples are held.
    pub fn held(&self) -> usize {
        self.held.len()
    }

    /// `; N samples held from W writers that no ros_discovery_info names`, or "" when
    /// none is held: what a lockstep timeout error adds.
    pub fn held_note(&self) -> String {
        if self.held.is_empty() {
            return String::new();
        }
        let mut writers: Vec<&Gid> = self.held.iter().map(|h| &h.writer).collect();
        writers.sort();
        writers.dedup();
        format!(
            "; {} samples held from {} writer(s) that no ros_discovery_info names ({})",
            self.held.len(),
            writers.len(),
            writers
                .iter()
                .map(|w| format!("{w:?}"))
                .collect::<Vec<_>>()
                .join(", ")
        )
    }
}

fn decide<T>(writers: &mut Writers, input: usize, uav_id: u32, name: &str, sample: T) -> Admit<T> {
    match writers.check(input, uav_id, name) {
        Verdict::Owner => Admit::Pass(sample),
        Verdict::Adopted => Admit::Adopted(sample, name.to_string()),
        Verdict::Foreign { owner } => Admit::Foreign {
            writer: name.to_string(),
            owner,
        },
    }
}

#[cfg(test)]
mod tests {
    use std::collections::HashMap;

    use super::*;

    fn gid(b: u8) -> Gid {
        Gid::from([b; 16])
    }

    fn gate() -> Gate<&'static str> {
        let inputs = ["/uav1/cmd/dmpc".to_string(), "/fleet/intent".to_string()];
        Gate::new(Writers::new(&inputs, &[1, 2], &[]).unwrap())
    }

    #[test]
    fn samples_of_a_named_writer_are_decided_at_once() {
        let mut g = gate();
        let names = HashMap::from([
            (gid(1), "/uav1/dmpc_controller".to_string()),
            (gid(2), "/hostile".to_string()),
        ]);
        assert_eq!(g.admit(&names, 0, 1, gid(1), "a"), (Admit::Pass("a"), None));
        assert_eq!(
            g.admit(&names, 0, 1, gid(2), "b"),
            (
                Admit::Foreign {
                    writer: "/hostile".into(),
                    owner: "/uav1/dmpc_controller".into()
                },
                None
            )
        );
        assert_eq!(g.held(), 0);
    }

    #[test]
    fn samples_of_an_unnamed_writer_wait_for_its_name_in_order() {
        let mut g = gate();
        let mut names = HashMap::new();
        assert_eq!(g.admit(&names, 1, 2, gid(5), "first"), (Admit::Held, None));
        assert_eq!(g.admit(&names, 1, 2, gid(5), "second"), (Admit::Held, None));
        assert_eq!(g.admit(&names, 1, 1, gid(6), "other"), (Admit::Held, None));
        assert!(g.release(&names).is_empty());
        names.insert(gid(5), "/uav2/arbiter".to_string());
        assert_eq!(
            g.release(&names),
            vec![(1, Admit::Pass("first")), (1, Admit::Pass("second"))]
        );
        assert_eq!(g.held(), 1);
        names.insert(gid(6), "/uav2/arbiter".to_string());
        // UAV 2's arbiter speaking for UAV 1.
        assert!(matches!(
            g.release(&names)[..],
            [(1, Admit::Foreign { .. })]
        ));
        assert_eq!(g.held(), 0);
    }

    #[test]
    fn the_oldest_held_sample_goes_when_too_many_wait() {
        let mut g = gate();
        let names = HashMap::new();
        for _ in 0..MAX_HELD {
            assert_eq!(g.admit(&names, 1, 2, gid(5), "x").1, None);
        }
        assert_eq!(g.admit(&names, 0, 1, gid(5), "y"), (Admit::Held, Some(1)));
        assert_eq!(g.held(), MAX_HELD);
    }

    #[test]
    fn rejections_warn_at_the_first_tenth_and_hundredth_of_each() {
        let mut r = Rejections::default();
        let due: Vec<u64> = (0..150)
            .filter_map(|_| r.count("/uav1/cmd/dmpc", "invalid field"))
            .collect();
        assert_eq!(due, vec![1, 10, 100]);
        assert_eq!(r.count("/fleet/intent", "invalid field"), Some(1));
        assert_eq!(
            r.summary().unwrap(),
            "/fleet/intent invalid field ×1, /uav1/cmd/dmpc invalid field ×150"
        );
        assert_eq!(r.total(), 151);
        assert_eq!(Rejections::default().summary(), None);
    }
}
