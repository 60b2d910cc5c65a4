//! The intent link between UAVs: what each UAV receives of `/fleet/intent` when the
//! link loses, delays or does not reach (`comm.*`, read by every node; the paper
//! assumes a perfect link, the default).
//!
//! - **Delay**: an intent stamped k arrives at step k + 1 + d, d = round(`delay_s`/T)
//!   (d = 0: the next step, as over a perfect link).
//! - **Range**: it reaches the UAVs within `range_m` of its sender, the sender's position
//!   being the one the intent carries (where it was sent from) and the receiver's the
//!   one it has when the intent arrives.
//! - **Loss**: each (intent, receiver) delivery is lost with probability
//!   `loss_probability`, independently, drawn from a counter-based stream of the run's
//!   seed, the step and both ids, so a run is the same whatever order or thread count
//!   the links are visited in.
//! - A receiver keeps the newest intent it received from each sender and forgets it once
//!   it is older than `max_age_s`; the layers predict a neighbour from that intent,
//!   however old ([`hcas_core::Intent::position_at`] extrapolates past its horizon at its
//!   last velocity). UAVs do not sense each other here, so a stale neighbour is not
//!   corrected by a sensed state.
//!
//! [`Links`] is the whole fleet's link (the in-process runner); [`Receiver`] is one
//! UAV's end of it (the DDS nodes, which hear every intent of `/fleet/intent` and keep
//! what the link would have delivered). Both decide each delivery by the same rule, so a
//! launch and an in-process run of the same seed hold the same intents.

use std::collections::{BTreeMap, VecDeque};
use std::sync::Arc;

use hcas_core::params::{ParamError, ParamSet};
use hcas_core::spatial::Grid;
use hcas_core::Intent;
use nalgebra::Point2;

/// `comm.*` (the `/**` section: the simulator and every per-UAV node read it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommParams {
    /// Probability that one delivery of one intent is lost, in [0, 1].
    pub loss_probability: f64,
    /// Delay of every intent \[s\] (rounded to whole steps).
    pub delay_s: f64,
    /// Reach of an intent from its sender \[m\].
    pub range_m: f64,
    /// A neighbour's newest intent older than this is forgotten \[s\].
    pub max_age_s: f64,
}

impl CommParams {
    /// Reads `comm.loss_probability`, `comm.delay_s`, `comm.range_m`, `comm.max_age_s`.
    pub fn from_params(p: &ParamSet) -> Result<Self, ParamError> {
        Ok(Self {
            loss_probability: p.probability("comm.loss_probability")?,
            delay_s: p.in_range("comm.delay_s", "s", 0.0, 60.0)?,
            range_m: p.positive("comm.range_m", "m")?,
            max_age_s: p.positive_at_most("comm.max_age_s", "s", 600.0)?,
        })
    }

    /// Whether every UAV receives every intent within `reach_m` of it on the next step,
    /// as over a perfect link (no loss, no delay, a range beyond `reach_m`).
    pub fn is_perfect_within(&self, reach_m: f64) -> bool {
        self.is_lossless_and_prompt() && self.range_m >= reach_m
    }

    /// Whether no intent is lost or late (whatever the range).
    pub fn is_lossless_and_prompt(&self) -> bool {
        self.loss_probability == 0.0 && self.delay_s == 0.0
    }

    /// The delay in steps of `period_s`.
    pub fn delay_steps(&self, period_s: f64) -> u64 {
        (self.delay_s / period_s).round() as u64
    }

    /// `max_age_s` in steps of `period_s`.
    pub fn max_age_steps(&self, period_s: f64) -> u64 {
        (self.max_age_s / period_s).round() as u64
    }
}

/// The link state of a run: intents in flight and what each UAV holds.
#[derive(Debug, Clone)]
pub struct Links {
    params: CommParams,
    seed: u64,
    delay_steps: u64,
    max_age_steps: u64,
    /// The intents sent at each of the last `delay_steps + 1` steps, oldest first.
    in_flight: VecDeque<Vec<Arc<Intent>>>,
    /// Each receiver's newest intent from each sender, by the sender's fleet index.
    held: Vec<BTreeMap<usize, Arc<Intent>>>,
}

impl Links {
    /// The links of a fleet of `uavs` UAVs flying at period `period_s`.
    pub fn new(params: CommParams, seed: u64, uavs: usize, period_s: f64) -> Self {
        Self {
            params,
            seed,
            delay_steps: params.delay_steps(period_s),
            max_age_steps: params.max_age_steps(period_s),
            in_flight: VecDeque::new(),
            held: vec![BTreeMap::new(); uavs],
        }
    }

    /// The fleet's intents (in fleet order) sent at the end of a step.
    pub fn send(&mut self, intents: &[Intent]) {
        self.in_flight
            .push_back(intents.iter().cloned().map(Arc::new).collect());
    }

    /// Step `step`: delivers the intents due now (sent `delay_steps` steps before the
    /// last send) to the receivers in range, `ids` and `positions` being the fleet's
    /// at `step`, then forgets what is too old.
    pub fn deliver(&mut self, step: u64, ids: &[u32], positions: &[Point2<f64>]) {
        if self.in_flight.len() as u64 > self.delay_steps {
            let due = self.in_flight.pop_front().unwrap_or_default();
            let receivers = Grid::new(positions.iter().copied(), self.params.range_m);
            let mut near = Vec::new();
            for (sender, intent) in due.iter().enumerate() {
                let from = intent.state.position();
                receivers.candidates(&from, self.params.range_m, &mut near);
                for &r in &near {
                    if r != sender
                        && delivered(&self.params, self.seed, step, ids[r], positions[r], intent)
                    {
                        self.held[r].insert(sender, Arc::clone(intent));
                    }
                }
            }
        }
        let oldest = step.saturating_sub(self.max_age_steps);
        for held in &mut self.held {
            held.retain(|_, i| i.step >= oldest);
        }
    }

    /// What receiver `index` holds, in fleet order.
    pub fn held(&self, index: usize) -> impl Iterator<Item = &Intent> {
        self.held[index].values().map(|i| i.as_ref())
    }
}

/// Whether `intent`, due at `step`, reaches UAV `receiver` at `at` then: within
/// `range_m` of where it was sent from, and not lost.
fn delivered(
    params: &CommParams,
    seed: u64,
    step: u64,
    receiver: u32,
    at: Point2<f64>,
    intent: &Intent,
) -> bool {
    (at - intent.state.position()).norm() <= params.range_m
        && !lost(params, seed, step, receiver, intent.uav_id)
}

/// Whether the delivery at `step` of `sender`'s intent to `receiver` is lost.
fn lost(params: &CommParams, seed: u64, step: u64, receiver: u32, sender: u32) -> bool {
    let p = params.loss_probability;
    if p <= 0.0 {
        return false;
    }
    let key =
        mix(mix(mix(seed ^ 0x636f_6d6d) ^ step) ^ u64::from(receiver) << 32 ^ u64::from(sender));
    // 53 random bits as a uniform draw in [0, 1).
    ((key >> 11) as f64) * (1.0 / (1u64 << 53) as f64) < p
}

/// One UAV's end of the link, for a node that hears every intent of `/fleet/intent`
/// as a perfect link brings it: it keeps what [`Links`] would have delivered to this
/// UAV. An intent stamped s is due at s + 1 + d; it is delivered at the first step at
/// or after that (the step itself in lockstep, where each step hears the fleet's
/// intents of k − 1), by the same rule as [`Links`], the draw keyed by the step it was
/// due.
#[derive(Debug, Clone)]
pub struct Receiver {
    params: CommParams,
    seed: u64,
    own_id: u32,
    /// The fleet's ids, in fleet order.
    fleet_ids: Vec<u32>,
    delay_steps: u64,
    max_age_steps: u64,
    /// Heard and not yet due, by (due step, sender).
    pending: BTreeMap<(u64, u32), Intent>,
    /// The newest stamp heard from each sender: an intent heard again (realtime keeps
    /// each sender's newest), or older than one heard, is not queued.
    heard: BTreeMap<u32, u64>,
    /// The newest intent delivered from each sender, by (the sender's fleet index, id):
    /// in fleet order, as [`Links::held`].
    held: BTreeMap<(usize, u32), Intent>,
}

impl Receiver {
    /// UAV `own_id`'s end of a link of `params`, in a run of `seed` of the fleet
    /// `fleet_ids` (in fleet order) flown at `period_s`.
    pub fn new(
        params: CommParams,
        seed: u64,
        own_id: u32,
        fleet_ids: Vec<u32>,
        period_s: f64,
    ) -> Self {
        Self {
            params,
            seed,
            own_id,
            fleet_ids,
            delay_steps: params.delay_steps(period_s),
            max_age_steps: params.max_age_steps(period_s),
            pending: BTreeMap::new(),
            heard: BTreeMap::new(),
            held: BTreeMap::new(),
        }
    }

    /// Step `step`, the UAV at `at`: takes the intents heard (`fleet`, in fleet order),
    /// and returns the UAV's own intents among them and every neighbour intent it holds
    /// after this step's deliveries, in fleet order.
    pub fn receive(&mut self, step: u64, at: Point2<f64>, fleet: Vec<Intent>) -> Vec<Intent> {
        let mut own = Vec::new();
        for intent in fleet {
            if intent.uav_id == self.own_id {
                own.push(intent);
                continue;
            }
            match self.heard.get(&intent.uav_id) {
                Some(&newest) if newest >= intent.step => continue,
                _ => self.heard.insert(intent.uav_id, intent.step),
            };
            let due = intent.step + 1 + self.delay_steps;
            self.pending.insert((due, intent.uav_id), intent);
        }
        while let Some(entry) = self.pending.first_entry() {
            let (due, _) = *entry.key();
            if due > step {
                break;
            }
            let intent = entry.remove();
            if delivered(&self.params, self.seed, due, self.own_id, at, &intent) {
                let id = intent.uav_id;
                let index = self.fleet_ids.iter().position(|&f| f == id);
                self.held.insert((index.unwrap_or(usize::MAX), id), intent);
            }
        }
        let oldest = step.saturating_sub(self.max_age_steps);
        self.held.retain(|_, i| i.step >= oldest);
        own.extend(self.held.values().cloned());
        own
    }
}

/// SplitMix64's finaliser: a counter-based draw (no generator state to keep in order).
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;
    use hcas_core::{Layer, UavState};

    fn intent(uav_id: u32, step: u64, x: f64) -> Intent {
        Intent {
            uav_id,
            step,
            layer: Layer::Track,
            dt_s: 0.1,
            speed_m_s: 19.0,
            state: UavState::new(x, 0.0, 0.0),
            predicted: Vec::new(),
            controls: Vec::new(),
        }
    }

    fn params(loss: f64, delay_s: f64, range_m: f64) -> CommParams {
        CommParams {
            loss_probability: loss,
            delay_s,
            range_m,
            max_age_s: 1.0,
        }
    }

    fn held_steps(l: &Links, i: usize) -> Vec<(u32, u64)> {
        l.held(i).map(|x| (x.uav_id, x.step)).collect()
    }

    #[test]
    fn a_delay_of_two_steps_delivers_the_intent_of_three_steps_ago() {
        // 0.2 s at T = 0.1 s: the intent stamped k arrives at k + 3.
        let mut l = Links::new(params(0.0, 0.2, 1000.0), 1, 2, 0.1);
        let pos = [Point2::new(0.0, 0.0), Point2::new(100.0, 0.0)];
        for k in 0..6u64 {
            l.deliver(k, &[1, 2], &pos);
            let expected: Vec<(u32, u64)> = if k >= 3 { vec![(2, k - 3)] } else { vec![] };
            assert_eq!(held_steps(&l, 0), expected, "step {k}");
            l.send(&[intent(1, k, 0.0), intent(2, k, 100.0)]);
        }
    }

    #[test]
    fn intents_reach_only_receivers_in_range_and_age_out() {
        // UAV 3 is 150 m from UAV 1 (range 120 m): it never hears it; UAV 2 at 100 m
        // does. Once UAV 1 stops sending, UAV 2 forgets it after max_age_s = 1 s.
        let mut l = Links::new(params(0.0, 0.0, 120.0), 1, 3, 0.1);
        let pos = [
            Point2::new(0.0, 0.0),
            Point2::new(100.0, 0.0),
            Point2::new(150.0, 0.0),
        ];
        l.send(&[intent(1, 0, 0.0), intent(2, 0, 100.0), intent(3, 0, 150.0)]);
        l.deliver(1, &[1, 2, 3], &pos);
        assert_eq!(held_steps(&l, 1), vec![(1, 0), (3, 0)]);
        assert_eq!(held_steps(&l, 2), vec![(2, 0)]);
        for k in 1..=11 {
            l.send(&[]);
            l.deliver(k + 1, &[1, 2, 3], &pos);
        }
        // At step 11 the intent stamped 0 is 11 steps old (> 10): gone.
        assert!(held_steps(&l, 1).is_empty());
    }

    #[test]
    fn losses_follow_the_probability_and_the_seed_alone() {
        let run = |seed: u64| {
            let mut l = Links::new(params(0.3, 0.0, 1000.0), seed, 2, 0.1);
            let pos = [Point2::new(0.0, 0.0), Point2::new(10.0, 0.0)];
            let mut received = Vec::new();
            for k in 0..20_000u64 {
                l.send(&[intent(1, k, 0.0), intent(2, k, 10.0)]);
                l.deliver(k + 1, &[1, 2], &pos);
                received.push(held_steps(&l, 0).last().is_some_and(|h| h.1 == k));
            }
            received
        };
        let a = run(7);
        let share = a.iter().filter(|&&r| !r).count() as f64 / a.len() as f64;
        // 20,000 Bernoulli(0.3) draws: standard deviation 0.0032.
        assert!((share - 0.3).abs() < 0.015, "{share}");
        assert_eq!(a, run(7));
        assert_ne!(a, run(8));
    }

    #[test]
    fn each_receiver_holds_what_the_fleet_s_links_deliver_to_it() {
        // Four UAVs on circles of different radii, 150 m range, 30 % loss, 0.3 s delay,
        // 1 s memory: in and out of range, lost, delayed and aged out. Each receiver,
        // hearing the whole fleet's intents of k − 1 every step (lockstep), holds what
        // the fleet's links deliver to it, and its own intent of k − 1 comes first.
        let ids = [4, 1, 7, 2];
        let mut links = Links::new(params(0.3, 0.3, 150.0), 11, ids.len(), 0.1);
        let mut receivers: Vec<Receiver> = ids
            .iter()
            .map(|&id| Receiver::new(params(0.3, 0.3, 150.0), 11, id, ids.to_vec(), 0.1))
            .collect();
        let position = |i: usize, k: u64| {
            let a = k as f64 * 0.02 * (i + 1) as f64;
            let r = 40.0 + 60.0 * i as f64;
            Point2::new(r * a.cos(), r * a.sin())
        };
        let mut last: Vec<Intent> = Vec::new();
        let (mut held_total, mut compared) = (0, 0);
        for k in 0..400u64 {
            let pos: Vec<Point2<f64>> = (0..ids.len()).map(|i| position(i, k)).collect();
            links.deliver(k, &ids, &pos);
            for (i, r) in receivers.iter_mut().enumerate() {
                let got = r.receive(k, pos[i], last.clone());
                let (own, others) = got.split_at(usize::from(k > 0));
                if k > 0 {
                    assert_eq!((own[0].uav_id, own[0].step), (ids[i], k - 1));
                }
                let others: Vec<(u32, u64)> = others.iter().map(|x| (x.uav_id, x.step)).collect();
                assert_eq!(others, held_steps(&links, i), "step {k}, UAV {}", ids[i]);
                held_total += others.len();
                compared += 1;
            }
            last = (0..ids.len())
                .map(|i| {
                    let p = position(i, k);
                    let mut sent = intent(ids[i], k, 0.0);
                    sent.state = UavState::new(p.x, p.y, 0.0);
                    sent
                })
                .collect();
            links.send(&last);
        }
        // Neither always empty nor always full.
        assert!(
            held_total > compared / 2 && held_total < 3 * compared,
            "{held_total} of {compared}"
        );
    }

    #[test]
    fn a_receiver_queues_an_intent_heard_again_once() {
        // Realtime keeps each sender's newest: the same intent heard on three steps is
        // delivered once, at its due step, and an older one heard later is ignored.
        let mut r = Receiver::new(params(0.0, 0.2, 1000.0), 1, 1, vec![1, 2], 0.1);
        let at = Point2::new(0.0, 0.0);
        let i5 = intent(2, 5, 10.0);
        assert!(r.receive(6, at, vec![i5.clone()]).is_empty());
        assert!(r.receive(7, at, vec![i5.clone()]).is_empty());
        let got = r.receive(8, at, vec![i5.clone(), intent(2, 4, 10.0)]);
        assert_eq!(
            got.iter().map(|i| (i.uav_id, i.step)).collect::<Vec<_>>(),
            vec![(2, 5)]
        );
        assert!(r.pending.is_empty());
    }

    #[test]
    fn a_perfect_link_is_one_without_loss_delay_or_short_range() {
        assert!(params(0.0, 0.0, 2000.0).is_perfect_within(748.7));
        assert!(!params(0.0, 0.0, 500.0).is_perfect_within(748.7));
        assert!(!params(0.1, 0.0, 2000.0).is_perfect_within(748.7));
        assert!(!params(0.0, 0.04, 2000.0).is_perfect_within(748.7));
    }
}
