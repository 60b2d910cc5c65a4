//! The stepping of a node without DDS: messages go in as they arrive (in any order,
//! early ones and duplicates included), complete steps come out.
//!
//! - **Lockstep** (deterministic): step k runs once every [`Role::Step`] input
//!   stamped k and every UAV's [`Role::FleetPrevious`] message of k−1 are in; steps
//!   run in order from 0. Of each (input, step, UAV) the first copy wins. An input of
//!   step k missing `timeout` after the first input of k arrived (or, when inputs of k
//!   were in before k−1 was done, after k−1 was done) is an error ([`Inbox::timeout_at`]).
//! - **Realtime**: steps follow the trigger input's newest step; each input gives the
//!   message its [`Realtime`] rule names; with [`Completion::AllOrDeadline`] a step
//!   runs at the latest `deadline` after it could first have run.
//! - **Latched** inputs ([`Role::Latched`]): kept by revision, not by step; step k
//!   takes the revision its per-step revision input names (lockstep) or the newest
//!   (realtime). A node that joins late gets the revision in force from the writer's
//!   transient-local history.
//! - **Resends**: a resend of a step (see [`InputSpec::resend`]) is answered with what
//!   the node published for it, computed once ([`Inbox::resend`]); so a message lost
//!   while discovery completes costs a resend, and the run stays deterministic.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use anyhow::{anyhow, Result};
use hcas_msgs::RosMessage;
use hcas_ros::Logger;

use super::spec::{Completion, Input, NodeSpec, Output, Realtime, Role};
use crate::messages::{Message, StepKey};

/// How far past the step waited for an input may be stamped: no node runs more than
/// a step or two ahead of another, so a message further ahead is not of this run.
pub const MAX_STEPS_AHEAD: u64 = 1000;

/// What became of a message offered to the [`Inbox`].
#[derive(Debug, Clone, PartialEq)]
pub enum Offer {
    /// Kept for its step.
    Stored,
    /// A lockstep resend of this step: publish [`Inbox::resend`] again.
    Resend(u64),
    /// A later copy of a message already held (the first copy wins).
    Duplicate,
    /// Of a step already done.
    Stale,
    /// A fleet message from a UAV outside the fleet.
    NotInFleet,
    /// The message carries no step (not an hcas message type).
    NoStep,
    /// No input has this index.
    UnknownInput,
    /// Rejected: a field no node may use (non-finite, beyond physical bounds, an
    /// unknown code; [`hcas_stack::validate`]).
    Invalid(hcas_stack::convert::ConvertError),
    /// Rejected: a per-UAV input about another UAV.
    WrongUav(u32),
    /// Rejected: stamped more than [`MAX_STEPS_AHEAD`] past the step waited for.
    TooFarAhead(u64),
}

impl Offer {
    /// Why the message was rejected, as a short reason to count by; `None` for a
    /// message kept, or dropped as part of normal stepping (a duplicate, a stale copy,
    /// a resend).
    pub fn rejection(&self) -> Option<&'static str> {
        match self {
            Offer::Stored | Offer::Resend(_) | Offer::Duplicate | Offer::Stale => None,
            Offer::NotInFleet => Some("uav_id not in the fleet"),
            Offer::NoStep => Some("no step"),
            Offer::UnknownInput => Some("unknown input"),
            Offer::Invalid(_) => Some("invalid field"),
            Offer::WrongUav(_) => Some("another UAV's"),
            Offer::TooFarAhead(_) => Some("step too far ahead"),
        }
    }
}

/// What a step published, by output topic, in publishing order.
#[derive(Debug, Clone, Default)]
pub struct Outputs {
    items: Vec<(&'static str, Message)>,
}

impl Outputs {
    /// Adds `m` on `output` (published in the order added).
    pub fn put<M: RosMessage + crate::messages::Stamped>(&mut self, output: &Output<M>, m: M) {
        self.items.push((output.topic, std::sync::Arc::new(m)));
    }

    /// `(output topic, message)` in publishing order.
    pub fn iter(&self) -> impl Iterator<Item = &(&'static str, Message)> {
        self.items.iter()
    }
}

#[derive(Debug)]
enum Buffer {
    Step(BTreeMap<u64, Message>),
    Fleet(BTreeMap<u64, BTreeMap<u32, Message>>),
    /// By revision.
    Latched(BTreeMap<u32, Message>),
}

impl Buffer {
    fn newest_step(&self) -> Option<u64> {
        match self {
            Buffer::Step(m) => m.keys().next_back().copied(),
            Buffer::Fleet(m) => m.keys().next_back().copied(),
            Buffer::Latched(_) => None,
        }
    }
}

/// Keeps `msg` in `entry` unless a copy is already there (the first copy wins).
fn first_copy<K: Ord>(
    entry: std::collections::btree_map::Entry<'_, K, Message>,
    msg: Message,
) -> Offer {
    match entry {
        std::collections::btree_map::Entry::Occupied(_) => Offer::Duplicate,
        std::collections::btree_map::Entry::Vacant(v) => {
            v.insert(msg);
            Offer::Stored
        }
    }
}

/// The outputs of the last two steps done, for resends.
#[derive(Debug, Default)]
struct Recent {
    previous: Option<(u64, Outputs)>,
    last: Option<(u64, Outputs)>,
}

/// A node's inputs by step, and its stepping state (see the module docs).
#[derive(Debug)]
pub struct Inbox {
    spec: &'static NodeSpec,
    lockstep: bool,
    /// The UAV this node serves: per-UAV inputs must be about it.
    uav_id: u32,
    fleet: Vec<u32>,
    /// Resolved topic names, by input (for errors and logs).
    names: Vec<String>,
    buffers: Vec<Buffer>,
    trigger: usize,
    next: Option<u64>,
    last_done: Option<u64>,
    /// Lockstep: when the wait for step `next` began.
    waiting_since: Option<Instant>,
    timeout: Duration,
    deadline: Duration,
    /// Realtime with [`Completion::AllOrDeadline`]: the step collected and its deadline.
    realtime_deadline: Option<(u64, Instant)>,
    recent: Recent,
}

/// The stepping parameters of an [`Inbox`].
#[derive(Debug, Clone, Copy)]
pub struct Stepping {
    pub lockstep: bool,
    /// Lockstep: how long an input of the step waited for may be missing.
    pub timeout: Duration,
    /// Realtime, [`Completion::AllOrDeadline`]: how long a step waits for its inputs.
    pub deadline: Duration,
}

impl Inbox {
    /// An inbox for `spec` of UAV `uav_id`, whose inputs resolve to `names` (in
    /// declaration order), for the fleet `fleet` (UAV ids in scenario order: the order
    /// fleet inputs are given).
    pub fn new(
        spec: &'static NodeSpec,
        stepping: Stepping,
        uav_id: u32,
        fleet: Vec<u32>,
        names: Vec<String>,
    ) -> Result<Self> {
        spec.check().map_err(|e| anyhow!(e))?;
        if names.len() != spec.inputs.len() {
            return Err(anyhow!(
                "{}: {} topic names for {} inputs",
                spec.name,
                names.len(),
                spec.inputs.len()
            ));
        }
        let trigger = spec
            .inputs
            .iter()
            .position(|i| i.role == Role::Step(Realtime::Trigger))
            .ok_or_else(|| anyhow!("{}: no trigger input", spec.name))?;
        Ok(Self {
            spec,
            lockstep: stepping.lockstep,
            uav_id,
            fleet,
            names,
            buffers: spec
                .inputs
                .iter()
                .map(|i| match i.role {
                    Role::Step(_) => Buffer::Step(BTreeMap::new()),
                    Role::FleetPrevious => Buffer::Fleet(BTreeMap::new()),
                    Role::Latched { .. } => Buffer::Latched(BTreeMap::new()),
                })
                .collect(),
            trigger,
            // Lockstep runs start at step 0; realtime nodes join wherever the sim is.
            next: stepping.lockstep.then_some(0),
            last_done: None,
            waiting_since: None,
            timeout: stepping.timeout,
            deadline: stepping.deadline,
            realtime_deadline: None,
            recent: Recent::default(),
        })
    }

    pub fn spec(&self) -> &'static NodeSpec {
        self.spec
    }

    /// The resolved topic name of input `index`.
    pub fn name(&self, index: usize) -> &str {
        self.names.get(index).map_or("?", String::as_str)
    }

    /// The step the node waits for (lockstep), or last jumped to (realtime).
    pub fn next_step(&self) -> Option<u64> {
        self.next
    }

    fn accepts(&self, step: u64) -> bool {
        !self.lockstep || self.next.is_none_or(|n| step >= n)
    }

    fn has(&self, input: usize, step: u64) -> bool {
        match &self.buffers[input] {
            Buffer::Step(m) => m.contains_key(&step),
            Buffer::Fleet(m) => m.contains_key(&step),
            Buffer::Latched(_) => false,
        }
    }

    /// The revision latched input `input` must have for step `k` (lockstep): the one
    /// its revision input's message of k names; `None` before that message is in.
    fn revision_wanted(&self, input: usize, k: u64) -> Option<u32> {
        let Role::Latched { revision } = self.spec.inputs[input].role else {
            return None;
        };
        let j = self.spec.input(revision)?;
        match &self.buffers[j] {
            Buffer::Step(m) => m.get(&k)?.revision(),
            _ => None,
        }
    }

    /// The message latched input `input` gives step `k`.
    fn latched(&self, input: usize, k: u64) -> Option<&Message> {
        let Buffer::Latched(m) = &self.buffers[input] else {
            return None;
        };
        if self.lockstep {
            m.get(&self.revision_wanted(input, k)?)
        } else {
            m.values().next_back()
        }
    }

    /// Offers message `msg` of input `input`, arrived at `now`. Every message is
    /// checked first: one that fails is rejected and never reaches a step.
    pub fn offer(&mut self, input: usize, msg: Message, now: Instant) -> Offer {
        let Some(spec) = self.spec.inputs.get(input) else {
            return Offer::UnknownInput;
        };
        let Some(StepKey { step, uav_id }) = msg.step_key() else {
            return Offer::NoStep;
        };
        if let Err(e) = msg.check() {
            return Offer::Invalid(e);
        }
        if self
            .next
            .is_some_and(|n| step > n.saturating_add(MAX_STEPS_AHEAD))
        {
            return Offer::TooFarAhead(step);
        }
        match spec.role {
            Role::Step(_) => {
                if uav_id != self.uav_id {
                    return Offer::WrongUav(uav_id);
                }
                if spec.resend
                    && self.lockstep
                    && (self.last_done == Some(step) || self.has(input, step))
                {
                    return Offer::Resend(step);
                }
                if !self.accepts(step) {
                    return Offer::Stale;
                }
                self.started(step, now);
                let Buffer::Step(m) = &mut self.buffers[input] else {
                    return Offer::UnknownInput;
                };
                first_copy(m.entry(step), msg)
            }
            Role::FleetPrevious => {
                if !step.checked_add(1).is_some_and(|s| self.accepts(s)) {
                    return Offer::Stale;
                }
                if !self.fleet.contains(&uav_id) {
                    return Offer::NotInFleet;
                }
                let Buffer::Fleet(m) = &mut self.buffers[input] else {
                    return Offer::UnknownInput;
                };
                first_copy(m.entry(step).or_default().entry(uav_id), msg)
            }
            Role::Latched { .. } => {
                if uav_id != self.uav_id {
                    return Offer::WrongUav(uav_id);
                }
                let Some(revision) = msg.revision() else {
                    return Offer::NoStep;
                };
                let Buffer::Latched(m) = &mut self.buffers[input] else {
                    return Offer::UnknownInput;
                };
                // Revisions older than the one the last step took are of no use.
                if self.last_done.is_some() && m.keys().next().is_some_and(|&r| revision < r) {
                    return Offer::Stale;
                }
                first_copy(m.entry(revision), msg)
            }
        }
    }

    /// An input of `step` arrived: realtime nodes start at the first step they hear
    /// of; in lockstep the first input of the step waited for starts its timeout.
    fn started(&mut self, step: u64, now: Instant) {
        if self.next.is_none() {
            self.next = Some(step);
        }
        if self.lockstep && Some(step) == self.next && self.waiting_since.is_none() {
            self.waiting_since = Some(now);
        }
    }

    fn fleet_complete(&self, input: usize, step: u64) -> bool {
        match &self.buffers[input] {
            Buffer::Fleet(m) => m
                .get(&step)
                .is_some_and(|by_uav| self.fleet.iter().all(|id| by_uav.contains_key(id))),
            Buffer::Step(_) | Buffer::Latched(_) => false,
        }
    }

    /// Whether input `i` lets step `k` run.
    fn input_ready(&self, i: usize, k: u64) -> bool {
        match (self.spec.inputs[i].role, self.lockstep) {
            (Role::Step(_), true) => self.has(i, k),
            (Role::FleetPrevious, true) => k == 0 || self.fleet_complete(i, k - 1),
            (Role::Step(Realtime::Newest), false) => self.buffers[i].newest_step().is_some(),
            (Role::Step(Realtime::NewestIfAny), false) | (Role::FleetPrevious, false) => true,
            (Role::Step(_), false) => self.has(i, k),
            (Role::Latched { .. }, _) => self.latched(i, k).is_some(),
        }
    }

    /// The step that can run now, if any (call [`Inbox::done`] after running it).
    pub fn ready(&mut self, now: Instant) -> Option<u64> {
        if !self.lockstep {
            if let Some(n) = self.buffers[self.trigger].newest_step() {
                if self.next.is_none_or(|x| n > x) {
                    self.next = Some(n);
                }
            }
        }
        let k = self.next?;
        if !self.has(self.trigger, k) {
            return None;
        }
        if (0..self.buffers.len()).all(|i| self.input_ready(i, k)) {
            return Some(k);
        }
        if self.lockstep || self.spec.completion != Completion::AllOrDeadline {
            return None;
        }
        match self.realtime_deadline {
            Some((d, at)) if d == k => (now >= at).then_some(k),
            _ => {
                self.realtime_deadline = Some((k, now + self.deadline));
                None
            }
        }
    }

    /// What step `k`'s function reads (`logger`: where it may log).
    pub fn inputs<'a>(&'a self, k: u64, logger: Option<&'a Logger>) -> StepInputs<'a> {
        StepInputs {
            inbox: self,
            k,
            logger,
        }
    }

    /// Step `k` ran and published `outputs`: forget what no later step needs.
    pub fn done(&mut self, k: u64, outputs: Outputs, now: Instant) {
        self.last_done = Some(k);
        self.next = Some(k + 1);
        self.realtime_deadline = None;
        // Of each latched input: the revision step k took (lockstep) or the newest.
        let keep: Vec<Option<u32>> = (0..self.buffers.len())
            .map(|i| self.latched(i, k).and_then(|m| m.revision()))
            .collect();
        for (b, keep) in self.buffers.iter_mut().zip(keep) {
            match b {
                Buffer::Latched(m) => {
                    if let Some(r) = keep {
                        *m = m.split_off(&r);
                    }
                }
                Buffer::Step(m) if self.lockstep => *m = m.split_off(&(k + 1)),
                Buffer::Fleet(m) if self.lockstep => *m = m.split_off(&k),
                Buffer::Step(m) => {
                    // Realtime: the newest message stays (the next step may take it).
                    let newest = m.keys().next_back().copied();
                    m.retain(|&s, _| s > k || Some(s) == newest);
                }
                Buffer::Fleet(m) => {
                    // Realtime: each UAV's newest message stays.
                    let mut seen = Vec::new();
                    for by_uav in m.values_mut().rev() {
                        by_uav.retain(|id, _| {
                            let newest = !seen.contains(id);
                            seen.push(*id);
                            newest
                        });
                    }
                    m.retain(|_, by_uav| !by_uav.is_empty());
                }
            }
        }
        // Inputs of k+1 that came before k was done start its timeout now.
        self.waiting_since = (self.lockstep
            && (0..self.buffers.len())
                .any(|i| matches!(self.spec.inputs[i].role, Role::Step(_)) && self.has(i, k + 1)))
        .then_some(now);
        self.recent.previous = self.recent.last.take();
        self.recent.last = Some((k, outputs));
    }

    /// What to publish again for a resend of `step`: when `step` is the step done,
    /// its outputs, preceded by the fleet outputs of the step before (a neighbour
    /// still at `step` lacks those); when it is the step waited for (its resent
    /// input already in), the fleet outputs of the step done (a neighbour that lacks
    /// them holds that step up for the whole fleet, this UAV included).
    pub fn resend(&self, step: u64) -> Vec<(&'static str, Message)> {
        let fleet = |o: &Outputs| -> Vec<(&'static str, Message)> {
            o.iter()
                .filter(|(t, _)| {
                    self.spec
                        .output(t)
                        .is_some_and(|i| self.spec.outputs[i].fleet)
                })
                .cloned()
                .collect()
        };
        let Some((k, last)) = &self.recent.last else {
            return Vec::new();
        };
        if step == *k {
            let mut out = self
                .recent
                .previous
                .as_ref()
                .map(|(_, o)| fleet(o))
                .unwrap_or_default();
            out.extend(last.iter().cloned());
            out
        } else if Some(step) == k.checked_add(1) {
            fleet(last)
        } else {
            Vec::new()
        }
    }

    /// Lockstep: the instant past which the step waited for has timed out.
    pub fn timeout_at(&self) -> Option<Instant> {
        self.waiting_since.map(|s| s + self.timeout)
    }

    /// Realtime: the deadline of the step being collected.
    pub fn realtime_deadline_at(&self) -> Option<Instant> {
        self.realtime_deadline.map(|(_, at)| at)
    }

    /// The inputs step `k` still lacks (lockstep), named for an error: topic names,
    /// and for a fleet input the UAVs and step missing.
    pub fn missing(&self, k: u64) -> Vec<String> {
        (0..self.buffers.len())
            .filter(|&i| !self.input_ready(i, k))
            .map(|i| match self.spec.inputs[i].role {
                Role::Step(_) => self.names[i].clone(),
                Role::Latched { .. } => match self.revision_wanted(i, k) {
                    Some(r) => format!("{} (revision {r})", self.names[i]),
                    None => self.names[i].clone(),
                },
                Role::FleetPrevious => {
                    let have = match &self.buffers[i] {
                        Buffer::Fleet(m) => m.get(&(k - 1)),
                        _ => None,
                    };
                    let missing: Vec<u32> = self
                        .fleet
                        .iter()
                        .copied()
                        .filter(|id| !have.is_some_and(|m| m.contains_key(id)))
                        .collect();
                    format!("{} (from UAVs {missing:?}, step {})", self.names[i], k - 1)
                }
            })
            .collect()
    }

    /// The lockstep timeout error of node `fqn`: the topics and the step.
    pub fn timeout_error(&self, fqn: &str) -> anyhow::Error {
        let k = self.next.unwrap_or(0);
        anyhow!(
            "{fqn}: no message on {} for step {k} within {} s (lockstep; stepping.timeout_s)",
            self.missing(k).join(", "),
            self.timeout.as_secs_f64()
        )
    }
}

/// What one step reads: each input's message for step k, as its role and the
/// stepping mode say.
pub struct StepInputs<'a> {
    inbox: &'a Inbox,
    k: u64,
    logger: Option<&'a Logger>,
}

impl<'a> StepInputs<'a> {
    /// The step.
    pub fn step(&self) -> u64 {
        self.k
    }

    /// Where the step may log (`None` outside a DDS node).
    pub fn logger(&self) -> Option<&'a Logger> {
        self.logger
    }

    /// The resolved topic name of `input`.
    pub fn topic<M>(&self, input: &Input<M>) -> &'a str {
        self.inbox
            .spec
            .input(input.topic)
            .map_or(input.topic, |i| self.inbox.name(i))
    }

    fn message(&self, i: usize) -> Option<&'a Message> {
        if self.inbox.spec.inputs[i].latched() {
            return self.inbox.latched(i, self.k);
        }
        let Buffer::Step(m) = &self.inbox.buffers[i] else {
            return None;
        };
        let k = self.k;
        let newest = || m.values().next_back();
        match self.inbox.spec.inputs[i].role {
            _ if self.inbox.lockstep => m.get(&k),
            Role::Step(Realtime::Newest | Realtime::NewestIfAny) => newest(),
            Role::Step(Realtime::ThisStepElseNewest) => m.get(&k).or_else(newest),
            Role::Step(Realtime::Trigger | Realtime::ThisStepOnly) => m.get(&k),
            Role::FleetPrevious | Role::Latched { .. } => None,
        }
    }

    /// The message of a [`Role::Step`] input for this step; `None` where the rule
    /// allows none (realtime `NewestIfAny`, or past the deadline).
    pub fn get<M: 'static>(&self, input: &Input<M>) -> Option<&'a M> {
        let i = self.inbox.spec.input(input.topic)?;
        self.message(i)?.as_any().downcast_ref::<M>()
    }

    /// As [`StepInputs::get`], for an input the step cannot run without.
    pub fn require<M: 'static>(&self, input: &Input<M>) -> Result<&'a M> {
        self.get(input).ok_or_else(|| {
            anyhow!(
                "{}: no message on {} for step {}",
                self.inbox.spec.name,
                self.topic(input),
                self.k
            )
        })
    }

    /// The messages of a [`Role::FleetPrevious`] input, in fleet order: every UAV's of
    /// step k−1 (lockstep; none at k = 0), or each UAV's newest (realtime).
    pub fn fleet<M: 'static>(&self, input: &Input<M>) -> Vec<&'a M> {
        let Some(i) = self.inbox.spec.input(input.topic) else {
            return Vec::new();
        };
        let Buffer::Fleet(m) = &self.inbox.buffers[i] else {
            return Vec::new();
        };
        let pick = |id: &u32| -> Option<&'a Message> {
            if self.inbox.lockstep {
                m.get(&self.k.checked_sub(1)?)?.get(id)
            } else {
                m.values().rev().find_map(|by_uav| by_uav.get(id))
            }
        };
        self.inbox
            .fleet
            .iter()
            .filter_map(pick)
            .filter_map(|msg| msg.as_any().downcast_ref::<M>())
            .collect()
    }

    /// Realtime: the inputs of this step that had not come when it ran (past the
    /// deadline), by resolved name.
    pub fn late(&self) -> Vec<&'a str> {
        if self.inbox.lockstep {
            return Vec::new();
        }
        (0..self.inbox.buffers.len())
            .filter(|&i| {
                matches!(
                    self.inbox.spec.inputs[i].role,
                    Role::Step(Realtime::ThisStepElseNewest | Realtime::ThisStepOnly)
                ) && !self.inbox.has(i, self.k)
            })
            .map(|i| self.inbox.name(i))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use hcas_msgs::msg;

    use super::*;
    use crate::host::{Depth, Output, OutputSpec};
    use crate::topics;

    const STATE: Input<msg::UavState> = Input::new(topics::STATE);
    const CONFLICTS: Input<msg::ConflictStatus> = Input::new(topics::CONFLICTS);
    const CMD_DMPC: Input<msg::HeadingRateCommand> = Input::new(topics::CMD_DMPC);
    const FLEET_INTENT: Input<msg::Intent> = Input::new(topics::FLEET_INTENT);
    const INTENT_OUT: Output<msg::Intent> = Output::new(topics::FLEET_INTENT);
    const CMD_OUT: Output<msg::HeadingRateCommand> = Output::new(topics::CMD);

    /// A node reading a triggering `state`, `conflicts` (newest in realtime) and the
    /// fleet's intents, publishing an intent (fleet) and a command.
    static FOLLOWER: NodeSpec = NodeSpec {
        name: "follower",
        inputs: &[
            STATE.spec(Role::Step(Realtime::Trigger)).resend(),
            CONFLICTS.spec(Role::Step(Realtime::Newest)),
            FLEET_INTENT.spec(Role::FleetPrevious),
        ],
        outputs: &[
            INTENT_OUT.spec(Depth::Fleet, true),
            CMD_OUT.spec(Depth::Step, false),
        ],
        completion: Completion::AllInputs,
    };

    /// A node deciding at a deadline: `conflicts` falls back to the newest, `cmd/dmpc`
    /// to none.
    static DECIDER: NodeSpec = NodeSpec {
        name: "decider",
        inputs: &[
            STATE.spec(Role::Step(Realtime::Trigger)),
            CONFLICTS.spec(Role::Step(Realtime::ThisStepElseNewest)),
            CMD_DMPC.spec(Role::Step(Realtime::ThisStepOnly)),
        ],
        outputs: &[CMD_OUT.spec(Depth::Step, false)],
        completion: Completion::AllOrDeadline,
    };

    const TIMEOUT: Duration = Duration::from_secs(10);
    const DEADLINE: Duration = Duration::from_millis(50);

    fn inbox(spec: &'static NodeSpec, lockstep: bool) -> Inbox {
        let names = spec
            .inputs
            .iter()
            .map(|i| match i.topic.strip_prefix('/') {
                Some(_) => i.topic.to_string(),
                None => format!("/uav1/{}", i.topic),
            })
            .collect();
        let stepping = Stepping {
            lockstep,
            timeout: TIMEOUT,
            deadline: DEADLINE,
        };
        Inbox::new(spec, stepping, 1, vec![1, 2], names).unwrap()
    }

    fn state(step: u64) -> Message {
        Arc::new(msg::UavState {
            uav_id: 1,
            step,
            ..Default::default()
        })
    }

    fn conflicts(step: u64, stamp: i32) -> Message {
        let mut m = msg::ConflictStatus {
            uav_id: 1,
            step,
            ..Default::default()
        };
        m.header.stamp.sec = stamp;
        Arc::new(m)
    }

    fn dmpc(step: u64) -> Message {
        Arc::new(msg::HeadingRateCommand {
            uav_id: 1,
            step,
            ..Default::default()
        })
    }

    fn intent(uav_id: u32, step: u64) -> Message {
        Arc::new(msg::Intent {
            uav_id,
            step,
            dt: 0.1,
            ..Default::default()
        })
    }

    fn outputs(step: u64) -> Outputs {
        let mut o = Outputs::default();
        o.put(
            &INTENT_OUT,
            msg::Intent {
                uav_id: 1,
                step,
                dt: 0.1,
                ..Default::default()
            },
        );
        o.put(
            &CMD_OUT,
            msg::HeadingRateCommand {
                uav_id: 1,
                step,
                ..Default::default()
            },
        );
        o
    }

    /// `(topic, step)` of published messages.
    fn keys(v: &[(&'static str, Message)]) -> Vec<(&'static str, u64)> {
        v.iter()
            .map(|(t, m)| (*t, m.step_key().unwrap().step))
            .collect()
    }

    #[test]
    fn lockstep_runs_a_step_once_every_input_is_in_whatever_the_order() {
        let t0 = Instant::now();
        let mut b = inbox(&FOLLOWER, true);
        // Step 1's inputs before step 0's: held, not run.
        assert_eq!(b.offer(0, state(1), t0), Offer::Stored);
        assert_eq!(b.offer(1, conflicts(1, 0), t0), Offer::Stored);
        assert_eq!(b.ready(t0), None);
        assert_eq!(b.offer(1, conflicts(0, 0), t0), Offer::Stored);
        assert_eq!(b.ready(t0), None, "no state of step 0 yet");
        assert_eq!(b.offer(0, state(0), t0), Offer::Stored);
        // Step 0 needs no intents (there is no step −1).
        assert_eq!(b.ready(t0), Some(0));
        let i = b.inputs(0, None);
        assert_eq!(i.require(&STATE).unwrap().step, 0);
        assert_eq!(i.get(&CONFLICTS).unwrap().step, 0);
        assert!(i.fleet(&FLEET_INTENT).is_empty());
        b.done(0, outputs(0), t0);
        // Step 1 needs both UAVs' intents of step 0, given in fleet order.
        assert_eq!(b.ready(t0), None);
        assert_eq!(b.offer(2, intent(2, 0), t0), Offer::Stored);
        assert_eq!(b.ready(t0), None);
        assert_eq!(b.missing(1), vec!["/fleet/intent (from UAVs [1], step 0)"]);
        assert_eq!(b.offer(2, intent(1, 0), t0), Offer::Stored);
        assert_eq!(b.ready(t0), Some(1));
        let ids: Vec<u32> = b
            .inputs(1, None)
            .fleet(&FLEET_INTENT)
            .iter()
            .map(|m| m.uav_id)
            .collect();
        assert_eq!(ids, vec![1, 2]);
    }

    #[test]
    fn the_first_copy_wins_and_strangers_and_old_steps_are_dropped() {
        let t0 = Instant::now();
        let mut b = inbox(&FOLLOWER, true);
        assert_eq!(b.offer(1, conflicts(0, 7), t0), Offer::Stored);
        assert_eq!(b.offer(1, conflicts(0, 9), t0), Offer::Duplicate);
        assert_eq!(b.offer(2, intent(3, 0), t0), Offer::NotInFleet);
        assert_eq!(b.offer(9, state(0), t0), Offer::UnknownInput);
        let clock: Message = Arc::new(hcas_msgs::rosgraph_msgs::msg::Clock::default());
        assert_eq!(b.offer(0, clock, t0), Offer::NoStep);
        b.offer(0, state(0), t0);
        assert_eq!(b.ready(t0), Some(0));
        assert_eq!(
            b.inputs(0, None).get(&CONFLICTS).unwrap().header.stamp.sec,
            7
        );
        b.done(0, outputs(0), t0);
        assert_eq!(b.offer(1, conflicts(0, 8), t0), Offer::Stale);
        // Intents of step 0 are still wanted (for step 1), those of step −1 are not.
        assert_eq!(b.offer(2, intent(1, 0), t0), Offer::Stored);
    }

    #[test]
    fn a_missing_input_times_out_after_the_first_input_of_its_step() {
        let t0 = Instant::now();
        let mut b = inbox(&FOLLOWER, true);
        assert_eq!(
            b.timeout_at(),
            None,
            "nothing of step 0 yet: no timeout runs"
        );
        b.offer(0, state(0), t0);
        assert_eq!(b.timeout_at(), Some(t0 + TIMEOUT));
        // A later input of the same step does not restart the clock.
        b.offer(1, conflicts(1, 0), t0 + Duration::from_secs(3));
        assert_eq!(b.timeout_at(), Some(t0 + TIMEOUT));
        let e = b.timeout_error("/uav1/follower").to_string();
        assert_eq!(
            e,
            "/uav1/follower: no message on /uav1/conflicts for step 0 within 10 s (lockstep; stepping.timeout_s)"
        );
        // Done with step 0 while an input of step 1 is in: step 1's clock starts then.
        b.offer(1, conflicts(0, 0), t0);
        assert_eq!(b.ready(t0), Some(0));
        let t1 = t0 + Duration::from_secs(4);
        b.done(0, outputs(0), t1);
        assert_eq!(b.timeout_at(), Some(t1 + TIMEOUT));
        let e = b.timeout_error("/uav1/follower").to_string();
        assert!(
            e.contains("/uav1/state, /fleet/intent (from UAVs [1, 2], step 0) for step 1"),
            "{e}"
        );
    }

    #[test]
    fn a_resend_republishes_what_neighbours_may_still_lack() {
        let t0 = Instant::now();
        let mut b = inbox(&FOLLOWER, true);
        b.offer(0, state(0), t0);
        assert_eq!(
            b.offer(0, state(0), t0),
            Offer::Resend(0),
            "waited for, already in"
        );
        assert!(b.resend(0).is_empty(), "nothing published yet");
        b.offer(1, conflicts(0, 0), t0);
        assert_eq!(b.ready(t0), Some(0));
        b.done(0, outputs(0), t0);
        // Step 0 resent: its outputs (there is no step −1).
        assert_eq!(b.offer(0, state(0), t0), Offer::Resend(0));
        assert_eq!(
            keys(&b.resend(0)),
            vec![(topics::FLEET_INTENT, 0), (topics::CMD, 0)]
        );
        for m in [state(1), conflicts(1, 0), intent(1, 0), intent(2, 0)] {
            let i = match m.type_name() {
                "hcas_msgs/msg/UavState" => 0,
                "hcas_msgs/msg/ConflictStatus" => 1,
                _ => 2,
            };
            b.offer(i, m, t0);
        }
        assert_eq!(b.ready(t0), Some(1));
        b.done(1, outputs(1), t0);
        // Step 1 resent: a neighbour may still wait for step 1 (needs intent 0) or
        // for step 2 (needs intent 1).
        assert_eq!(
            keys(&b.resend(1)),
            vec![
                (topics::FLEET_INTENT, 0),
                (topics::FLEET_INTENT, 1),
                (topics::CMD, 1)
            ]
        );
        // Waiting for step 2 with its state in: a neighbour lacking intent 1 holds it up.
        b.offer(0, state(2), t0);
        assert_eq!(b.offer(0, state(2), t0), Offer::Resend(2));
        assert_eq!(keys(&b.resend(2)), vec![(topics::FLEET_INTENT, 1)]);
        // Older or later steps: nothing of use.
        assert!(b.resend(0).is_empty() && b.resend(3).is_empty());
        // `conflicts` carries no resend: its repeat is just stale.
        assert_eq!(b.offer(1, conflicts(1, 0), t0), Offer::Stale);
    }

    #[test]
    fn realtime_follows_the_newest_trigger_with_the_newest_inputs() {
        let t0 = Instant::now();
        let mut b = inbox(&FOLLOWER, false);
        b.offer(0, state(5), t0);
        assert_eq!(b.ready(t0), None, "no conflicts ever: the step waits");
        b.offer(1, conflicts(3, 0), t0);
        b.offer(0, state(6), t0);
        // Jumps to the newest state; conflicts of any step; intents never wait.
        assert_eq!(b.ready(t0), Some(6));
        let i = b.inputs(6, None);
        assert_eq!(i.get(&CONFLICTS).unwrap().step, 3);
        assert!(i.fleet(&FLEET_INTENT).is_empty());
        b.offer(2, intent(2, 4), t0);
        b.offer(2, intent(2, 5), t0);
        b.offer(2, intent(1, 2), t0);
        let ids: Vec<(u32, u64)> = b
            .inputs(6, None)
            .fleet(&FLEET_INTENT)
            .iter()
            .map(|m| (m.uav_id, m.step))
            .collect();
        assert_eq!(
            ids,
            vec![(1, 2), (2, 5)],
            "each UAV's newest, in fleet order"
        );
        b.done(6, Outputs::default(), t0);
        // The newest of each input stays for the next step, older ones go.
        b.offer(0, state(7), t0);
        assert_eq!(b.ready(t0), Some(7));
        assert_eq!(b.inputs(7, None).get(&CONFLICTS).unwrap().step, 3);
        assert_eq!(
            b.offer(0, state(7), t0),
            Offer::Duplicate,
            "no resends in realtime"
        );
    }

    #[test]
    fn realtime_deadline_decides_with_what_came() {
        let t0 = Instant::now();
        let mut b = inbox(&DECIDER, false);
        b.offer(1, conflicts(3, 0), t0);
        b.offer(0, state(4), t0);
        assert_eq!(
            b.ready(t0),
            None,
            "waits for conflicts and cmd/dmpc of step 4"
        );
        assert_eq!(b.realtime_deadline_at(), Some(t0 + DEADLINE));
        assert_eq!(b.ready(t0 + DEADLINE / 2), None);
        assert_eq!(b.ready(t0 + DEADLINE), Some(4));
        let i = b.inputs(4, None);
        assert_eq!(
            i.get(&CONFLICTS).unwrap().step,
            3,
            "falls back to the newest"
        );
        assert!(i.get(&CMD_DMPC).is_none(), "this step's only");
        assert_eq!(i.late(), vec!["/uav1/conflicts", "/uav1/cmd/dmpc"]);
        b.done(4, Outputs::default(), t0 + DEADLINE);
        assert_eq!(b.realtime_deadline_at(), None);
        // Everything of step 5 in time: no deadline needed.
        b.offer(0, state(5), t0);
        b.offer(1, conflicts(5, 0), t0);
        b.offer(2, dmpc(5), t0);
        assert_eq!(b.ready(t0), Some(5));
        assert!(b.inputs(5, None).late().is_empty());
    }

    #[test]
    fn a_bad_message_is_rejected_and_the_good_copy_after_it_is_kept() {
        let t0 = Instant::now();
        let mut b = inbox(&FOLLOWER, true);
        let mut nan = msg::UavState {
            uav_id: 1,
            step: 0,
            ..Default::default()
        };
        nan.pose.x = f64::NAN;
        let offer = b.offer(0, Arc::new(nan), t0);
        assert_eq!(offer.rejection(), Some("invalid field"));
        let Offer::Invalid(e) = offer else {
            panic!("{offer:?}")
        };
        assert_eq!(
            e.to_string(),
            "hcas_msgs/msg/UavState.pose.x: NaN is not finite"
        );
        let other = Arc::new(msg::UavState {
            uav_id: 2,
            step: 0,
            ..Default::default()
        });
        assert_eq!(b.offer(0, other, t0), Offer::WrongUav(2));
        assert_eq!(
            b.offer(0, state(MAX_STEPS_AHEAD + 1), t0),
            Offer::TooFarAhead(MAX_STEPS_AHEAD + 1)
        );
        let layer9: Message = Arc::new(msg::ConflictStatus {
            uav_id: 1,
            step: 0,
            conflicts: vec![msg::Conflict {
                region: 9,
                ..Default::default()
            }],
            ..Default::default()
        });
        assert!(matches!(b.offer(1, layer9, t0), Offer::Invalid(_)));
        // Nothing rejected started the step's clock or took its place.
        assert_eq!(b.timeout_at(), None);
        assert_eq!(b.offer(0, state(0), t0), Offer::Stored);
        assert_eq!(b.offer(1, conflicts(0, 0), t0), Offer::Stored);
        assert_eq!(b.ready(t0), Some(0));
        assert!(b
            .inputs(0, None)
            .require(&STATE)
            .unwrap()
            .pose
            .x
            .is_finite());
    }

    const REVISION: Input<msg::ReferenceRevision> = Input::new(topics::REFERENCE_REVISION);
    const PATH: Input<msg::ReferencePath> = Input::new(topics::REFERENCE_PATH);

    /// A node reading a triggering `state` and the reference path of the revision
    /// `reference_revision` names.
    static TRACKER: NodeSpec = NodeSpec {
        name: "tracker",
        inputs: &[
            STATE.spec(Role::Step(Realtime::Trigger)),
            REVISION.spec(Role::Step(Realtime::NewestIfAny)),
            PATH.spec(Role::Latched {
                revision: topics::REFERENCE_REVISION,
            }),
        ],
        outputs: &[CMD_OUT.spec(Depth::Step, false)],
        completion: Completion::AllInputs,
    };

    fn revision(step: u64, revision: u32) -> Message {
        Arc::new(msg::ReferenceRevision {
            uav_id: 1,
            step,
            revision,
            ..Default::default()
        })
    }

    /// Revision `revision` of UAV `uav_id`'s path, published at `step`.
    fn path(uav_id: u32, step: u64, revision: u32) -> Message {
        Arc::new(msg::ReferencePath {
            uav_id,
            step,
            revision,
            spacing: 1.0,
            ..Default::default()
        })
    }

    #[test]
    fn a_latched_input_gives_each_step_the_revision_in_force() {
        let t0 = Instant::now();
        let mut b = inbox(&TRACKER, true);
        // Revision 0, published at step 0, serves steps 0 and 1.
        assert_eq!(b.offer(2, path(1, 0, 0), t0), Offer::Stored);
        assert_eq!(b.offer(2, path(2, 0, 0), t0), Offer::WrongUav(2));
        for k in 0..2 {
            assert_eq!(b.offer(0, state(k), t0), Offer::Stored);
            assert_eq!(b.ready(t0), None, "step {k} waits for its revision");
            assert_eq!(b.offer(1, revision(k, 0), t0), Offer::Stored);
            assert_eq!(b.ready(t0), Some(k));
            let i = b.inputs(k, None);
            assert_eq!(i.require(&PATH).unwrap().revision, 0);
            assert_eq!(i.require(&PATH).unwrap().step, 0, "as published");
            b.done(k, Outputs::default(), t0);
        }
        // Step 2 is of revision 1: it waits for that path, however its messages come.
        assert_eq!(b.offer(1, revision(2, 1), t0), Offer::Stored);
        assert_eq!(b.offer(0, state(2), t0), Offer::Stored);
        assert_eq!(b.ready(t0), None, "revision 0 is not the one in force");
        assert_eq!(b.missing(2), vec!["/uav1/reference_path (revision 1)"]);
        assert_eq!(b.offer(2, path(1, 2, 1), t0), Offer::Stored);
        assert_eq!(b.offer(2, path(1, 2, 1), t0), Offer::Duplicate);
        assert_eq!(b.ready(t0), Some(2));
        assert_eq!(b.inputs(2, None).require(&PATH).unwrap().revision, 1);
        b.done(2, Outputs::default(), t0);
        // Revision 0 is forgotten once a step took 1; a late copy of it is stale.
        assert_eq!(b.offer(2, path(1, 0, 0), t0), Offer::Stale);
        // A revision published early (a step ahead) waits for its step.
        assert_eq!(b.offer(2, path(1, 4, 2), t0), Offer::Stored);
        assert_eq!(b.offer(0, state(3), t0), Offer::Stored);
        assert_eq!(b.offer(1, revision(3, 1), t0), Offer::Stored);
        assert_eq!(b.ready(t0), Some(3));
        assert_eq!(b.inputs(3, None).require(&PATH).unwrap().revision, 1);
    }

    #[test]
    fn realtime_takes_the_newest_revision_and_waits_only_for_a_first() {
        let t0 = Instant::now();
        let mut b = inbox(&TRACKER, false);
        assert_eq!(b.offer(0, state(5), t0), Offer::Stored);
        assert_eq!(b.ready(t0), None, "no path yet");
        // A node that joins late gets the path in force (transient-local), stamped
        // with the step it was published at.
        assert_eq!(b.offer(2, path(1, 0, 3), t0), Offer::Stored);
        assert_eq!(b.ready(t0), Some(5), "the revision input is not waited for");
        assert_eq!(b.inputs(5, None).require(&PATH).unwrap().revision, 3);
        b.done(5, Outputs::default(), t0);
        assert_eq!(b.offer(2, path(1, 6, 4), t0), Offer::Stored);
        assert_eq!(b.offer(0, state(6), t0), Offer::Stored);
        assert_eq!(b.ready(t0), Some(6));
        assert_eq!(b.inputs(6, None).require(&PATH).unwrap().revision, 4);
    }

    #[test]
    fn a_latched_input_must_name_a_per_step_revision_input() {
        static UNNAMED: NodeSpec = NodeSpec {
            name: "unnamed",
            inputs: &[
                STATE.spec(Role::Step(Realtime::Trigger)),
                PATH.spec(Role::Latched {
                    revision: topics::REFERENCE_REVISION,
                }),
            ],
            outputs: &[],
            completion: Completion::AllInputs,
        };
        let e = UNNAMED.check().unwrap_err();
        assert!(e.contains("reference_revision"), "{e}");
    }

    #[test]
    fn every_node_declaration_is_consistent() {
        for kind in crate::NodeKind::PER_UAV {
            let spec = kind.spec().unwrap();
            assert_eq!(spec.name, kind.name());
            spec.check().unwrap();
            for o in spec.outputs {
                let _: &OutputSpec = o;
                assert!(crate::messages::with_type(o.type_name, Probe).is_some());
            }
            for i in spec.inputs {
                assert!(crate::messages::with_type(i.type_name, Probe).is_some());
            }
        }
        struct Probe;
        impl crate::messages::TypeVisitor for Probe {
            type Output = ();
            fn visit<M: RosMessage + crate::messages::Stamped>(self) {}
        }
    }

    #[test]
    fn a_declaration_without_one_trigger_is_refused() {
        static NO_TRIGGER: NodeSpec = NodeSpec {
            name: "lost",
            inputs: &[STATE.spec(Role::Step(Realtime::Newest))],
            outputs: &[],
            completion: Completion::AllInputs,
        };
        let e = Inbox::new(
            &NO_TRIGGER,
            Stepping {
                lockstep: true,
                timeout: TIMEOUT,
                deadline: DEADLINE,
            },
            1,
            vec![1],
            vec!["/uav1/state".into()],
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "lost: 0 trigger inputs, expected exactly one"
        );
    }
}
