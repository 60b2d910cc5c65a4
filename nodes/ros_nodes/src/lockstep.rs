//! Inputs gathered per step, for lockstep stepping.
//!
//! A node keeps one [`Pending`] per input topic, filled as messages arrive (in any
//! order, early ones included) and emptied as steps complete. It runs step k once
//! every input of k is in. A copy of an input of a step already done (the
//! simulator resends its step when commands are slow to come: a node that joined
//! late, a message lost at discovery) makes the node republish that step's
//! outputs, so the chain completes; the computation itself runs once per step, so
//! the run stays deterministic.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

/// Messages of one topic by step: the first copy of a step wins.
#[derive(Debug)]
pub struct Pending<M> {
    by_step: BTreeMap<u64, M>,
}

impl<M> Default for Pending<M> {
    fn default() -> Self {
        Self {
            by_step: BTreeMap::new(),
        }
    }
}

impl<M> Pending<M> {
    pub fn insert(&mut self, step: u64, m: M) {
        self.by_step.entry(step).or_insert(m);
    }

    pub fn has(&self, step: u64) -> bool {
        self.by_step.contains_key(&step)
    }

    pub fn get(&self, step: u64) -> Option<&M> {
        self.by_step.get(&step)
    }

    pub fn take(&mut self, step: u64) -> Option<M> {
        self.by_step.remove(&step)
    }

    /// The newest message (realtime stepping uses the newest data).
    pub fn newest(&self) -> Option<(u64, &M)> {
        self.by_step.iter().next_back().map(|(k, m)| (*k, m))
    }

    /// Forgets every step before `step`.
    pub fn prune_before(&mut self, step: u64) {
        self.by_step = self.by_step.split_off(&step);
    }
}

/// `/fleet/intent` by step: one message per UAV of the fleet.
#[derive(Debug)]
pub struct FleetPending<M> {
    fleet: Vec<u32>,
    by_step: BTreeMap<u64, BTreeMap<u32, M>>,
}

impl<M: Clone> FleetPending<M> {
    pub fn new(fleet: Vec<u32>) -> Self {
        Self {
            fleet,
            by_step: BTreeMap::new(),
        }
    }

    /// Keeps the first copy of each (UAV, step); messages of UAVs outside the fleet
    /// are ignored.
    pub fn insert(&mut self, uav_id: u32, step: u64, m: M) {
        if self.fleet.contains(&uav_id) {
            self.by_step
                .entry(step)
                .or_default()
                .entry(uav_id)
                .or_insert(m);
        }
    }

    pub fn complete(&self, step: u64) -> bool {
        self.by_step
            .get(&step)
            .is_some_and(|m| m.len() == self.fleet.len())
    }

    /// UAV ids whose message of `step` is missing.
    pub fn missing(&self, step: u64) -> Vec<u32> {
        let have = self.by_step.get(&step);
        self.fleet
            .iter()
            .copied()
            .filter(|id| !have.is_some_and(|m| m.contains_key(id)))
            .collect()
    }

    /// The messages of `step` in fleet order (those present).
    pub fn in_fleet_order(&self, step: u64) -> Vec<M> {
        match self.by_step.get(&step) {
            Some(m) => self
                .fleet
                .iter()
                .filter_map(|id| m.get(id).cloned())
                .collect(),
            None => Vec::new(),
        }
    }

    /// For realtime stepping: each UAV's newest message, in fleet order.
    pub fn newest_each(&self) -> Vec<M> {
        self.fleet
            .iter()
            .filter_map(|id| self.by_step.values().rev().find_map(|m| m.get(id).cloned()))
            .collect()
    }

    pub fn prune_before(&mut self, step: u64) {
        self.by_step = self.by_step.split_off(&step);
    }
}

/// A node's outputs of its last two steps, for the simulator's resends. Neighbours
/// need at step k the intents of k−1, so the arbiter resends more than the step it
/// has done: when the resent step is the one done (k), the command of k and the
/// intents of k−1 and k (a neighbour still at k lacks k−1's, one at k+1 lacks k's);
/// when it is the step it waits for (k+1, its state already in), the intent of k
/// (the neighbour that lacks it holds up k+1 for the whole fleet, this UAV included).
#[derive(Debug)]
pub struct RecentOutputs<C, I> {
    previous: Option<(u64, I)>,
    last: Option<(u64, C, I)>,
}

impl<C, I> Default for RecentOutputs<C, I> {
    fn default() -> Self {
        Self {
            previous: None,
            last: None,
        }
    }
}

impl<C, I> RecentOutputs<C, I> {
    /// Step `step` is done with these outputs.
    pub fn push(&mut self, step: u64, cmd: C, intent: I) {
        self.previous = self.last.take().map(|(k, _, i)| (k, i));
        self.last = Some((step, cmd, intent));
    }

    /// What to publish again on a resend of `step`: the command (when `step` is the
    /// step done) and the intents, oldest first.
    pub fn for_resend(&self, step: u64) -> (Option<&C>, Vec<&I>) {
        let Some((k, cmd, intent)) = &self.last else {
            return (None, Vec::new());
        };
        if step == *k {
            let previous = self.previous.as_ref().map(|(_, i)| i);
            (Some(cmd), previous.into_iter().chain([intent]).collect())
        } else if step == k + 1 {
            (None, vec![intent])
        } else {
            (None, Vec::new())
        }
    }
}

/// The timeout of one lockstep step: an input missing `timeout` after the node
/// started waiting for step k is an error.
#[derive(Debug, Clone, Copy)]
pub struct StepClock {
    timeout: Duration,
    since: Instant,
}

impl StepClock {
    pub fn new(timeout_s: f64) -> Self {
        Self {
            timeout: Duration::from_secs_f64(timeout_s),
            since: Instant::now(),
        }
    }

    /// Starts waiting for the next step.
    pub fn restart(&mut self) {
        self.since = Instant::now();
    }

    /// The instant past which the current step has timed out.
    pub fn deadline(&self) -> tokio::time::Instant {
        tokio::time::Instant::from_std(self.since + self.timeout)
    }

    pub fn timeout_s(&self) -> f64 {
        self.timeout.as_secs_f64()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_copy_wins_and_pruning_forgets_old_steps() {
        let mut p = Pending::default();
        p.insert(3, "a");
        p.insert(3, "b");
        p.insert(5, "c");
        assert_eq!(p.get(3), Some(&"a"));
        assert_eq!(p.newest(), Some((5, &"c")));
        p.prune_before(4);
        assert!(!p.has(3) && p.has(5));
        assert_eq!(p.take(5), Some("c"));
        assert!(!p.has(5));
    }

    #[test]
    fn fleet_order_not_arrival_order() {
        let mut f = FleetPending::new(vec![3, 1, 2]);
        f.insert(2, 7, "two");
        f.insert(1, 7, "one");
        f.insert(9, 7, "stranger");
        assert!(!f.complete(7));
        assert_eq!(f.missing(7), vec![3]);
        f.insert(3, 7, "three");
        f.insert(3, 7, "three again");
        assert!(f.complete(7));
        assert_eq!(f.in_fleet_order(7), vec!["three", "one", "two"]);
        f.insert(1, 8, "one@8");
        assert_eq!(f.newest_each(), vec!["three", "one@8", "two"]);
        f.prune_before(8);
        assert!(f.in_fleet_order(7).is_empty());
    }

    #[test]
    fn a_resend_gives_the_intents_neighbours_may_still_lack() {
        let mut r = RecentOutputs::default();
        assert_eq!(r.for_resend(0), (None, vec![]));
        r.push(0, "cmd0", "intent0");
        // Step 0 resent: its command and intent (there is no step −1).
        assert_eq!(r.for_resend(0), (Some(&"cmd0"), vec![&"intent0"]));
        r.push(1, "cmd1", "intent1");
        // Step 1 done and resent: a neighbour may still wait for step 1 (needs intent 0)
        // or for step 2 (needs intent 1).
        assert_eq!(
            r.for_resend(1),
            (Some(&"cmd1"), vec![&"intent0", &"intent1"])
        );
        // Waiting for step 2 (its state resent): a neighbour lacking intent 1 holds it up.
        assert_eq!(r.for_resend(2), (None, vec![&"intent1"]));
        // Older or later steps: nothing of use.
        assert_eq!(r.for_resend(0), (None, vec![]));
        assert_eq!(r.for_resend(3), (None, vec![]));
    }
}
