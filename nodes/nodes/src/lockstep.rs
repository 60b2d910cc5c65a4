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
}
