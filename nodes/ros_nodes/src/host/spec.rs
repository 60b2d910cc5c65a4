//! A node's declaration: which topics it reads and for what, which it writes, and
//! when a step is complete. Plain data, so the DDS host, `hcas replay --node` and the
//! recorder's topic list all read the same declaration.

use std::marker::PhantomData;

use hcas_msgs::RosMessage;

use crate::topics::{intent_depth, DEPTH};

/// How a node uses one input topic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// A message stamped k, for step k: lockstep waits for it; in realtime the rule
    /// says which message the step takes.
    Step(Realtime),
    /// One message per UAV of the fleet, stamped k−1 (`/fleet/intent`): lockstep waits
    /// for every UAV's (none at k = 0, as in the in-process runner); realtime takes
    /// each UAV's newest and never waits.
    FleetPrevious,
    /// A message in force until the next one (`reference_path`: published when it
    /// changes, transient-local), of the revision that the named per-step input
    /// (`reference_revision`, a [`Role::Step`] input of the same node) says is in
    /// force: lockstep step k waits for that revision; realtime takes the newest
    /// revision received (and waits for a first one).
    Latched {
        /// The per-step input naming the revision in force.
        revision: &'static str,
    },
}

/// Which message of a [`Role::Step`] input a realtime step takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Realtime {
    /// The input that starts a step: realtime steps follow it, jumping to its newest
    /// step (older ones are stale). Exactly one input of a node is the trigger.
    Trigger,
    /// The newest message received; the step waits for a first one.
    Newest,
    /// The newest message if one has come; the step does not wait for it.
    NewestIfAny,
    /// Step k's own message, waited for until the node's [`Completion::AllOrDeadline`]
    /// deadline; past it, the newest one received, if any.
    ThisStepElseNewest,
    /// Step k's own message, waited for until the deadline; past it, none.
    ThisStepOnly,
}

/// One input topic of a node.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InputSpec {
    /// Topic name, relative to the node's namespace (`state`) or absolute
    /// (`/fleet/intent`), before remapping.
    pub topic: &'static str,
    /// `pkg/msg/Type`.
    pub type_name: &'static str,
    pub role: Role,
    /// Lockstep: a copy of this input stamped with the step just done, or with the
    /// step waited for once that step's copy is in, is a resend from upstream (the
    /// simulator resends a step whose commands are slow to come): the node publishes
    /// again what it published for it (see [`crate::host::Inbox::resend`]).
    pub resend: bool,
}

impl InputSpec {
    /// Reader depth: [`DEPTH`], or three steps of the whole fleet for
    /// [`Role::FleetPrevious`].
    pub fn depth(&self, fleet_len: usize) -> usize {
        match self.role {
            Role::Step(_) | Role::Latched { .. } => DEPTH,
            Role::FleetPrevious => intent_depth(fleet_len),
        }
    }

    /// Whether the reader is transient-local ([`Role::Latched`]): it gets the writer's
    /// newest messages when it matches, however late.
    pub fn latched(&self) -> bool {
        matches!(self.role, Role::Latched { .. })
    }

    /// Declares the input's resends (see [`InputSpec::resend`]).
    pub const fn resend(mut self) -> Self {
        self.resend = true;
        self
    }
}

/// The writer depth of an output.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Depth {
    /// [`DEPTH`].
    Step,
    /// Three steps of the whole fleet ([`intent_depth`]).
    Fleet,
    /// Only the newest message (`/clock`, `/viz`).
    Newest,
}

impl Depth {
    pub fn of(self, fleet_len: usize) -> usize {
        match self {
            Depth::Step => DEPTH,
            Depth::Fleet => intent_depth(fleet_len),
            Depth::Newest => 1,
        }
    }
}

/// One output topic of a node.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OutputSpec {
    /// Relative to the node's namespace (per UAV) or absolute.
    pub topic: &'static str,
    pub type_name: &'static str,
    pub depth: Depth,
    /// Read by the other UAVs' nodes a step later (`/fleet/intent`): a resend
    /// republishes the step before's as well.
    pub fleet: bool,
    /// Published when it changes, transient-local (the ROS 2 convention for paths
    /// and maps), read as a [`Role::Latched`] input; see [`OutputSpec::latched`].
    pub latched: bool,
}

impl OutputSpec {
    /// Declares the output transient-local, published when it changes.
    pub const fn latched(mut self) -> Self {
        self.latched = true;
        self
    }
}

/// When a step is complete.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Completion {
    /// Once every input the step waits for is in (lockstep: all of step k).
    AllInputs,
    /// As [`Completion::AllInputs`] in lockstep; in realtime, at the latest
    /// `stepping.deadline_s` after the trigger of k, with what has come (the arbiter,
    /// whose missing layers count as invalid).
    AllOrDeadline,
}

/// A per-UAV node's declaration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NodeSpec {
    /// The node's (and its binary's) name.
    pub name: &'static str,
    pub inputs: &'static [InputSpec],
    pub outputs: &'static [OutputSpec],
    pub completion: Completion,
}

impl NodeSpec {
    /// The index of the input on `topic`.
    pub fn input(&self, topic: &str) -> Option<usize> {
        self.inputs.iter().position(|i| i.topic == topic)
    }

    /// The index of the output on `topic`.
    pub fn output(&self, topic: &str) -> Option<usize> {
        self.outputs.iter().position(|o| o.topic == topic)
    }

    /// The declaration's own consistency: one trigger, distinct topics. Checked by
    /// the host before it subscribes and by the unit tests of every node.
    pub fn check(&self) -> Result<(), String> {
        let triggers = self
            .inputs
            .iter()
            .filter(|i| i.role == Role::Step(Realtime::Trigger))
            .count();
        if triggers != 1 {
            return Err(format!(
                "{}: {triggers} trigger inputs, expected exactly one",
                self.name
            ));
        }
        for (i, a) in self.inputs.iter().enumerate() {
            if self.inputs[..i].iter().any(|b| b.topic == a.topic) {
                return Err(format!("{}: input {} declared twice", self.name, a.topic));
            }
        }
        for a in self.inputs {
            if let Role::Latched { revision } = a.role {
                let named = self.inputs.iter().find(|b| b.topic == revision);
                if !named.is_some_and(|b| matches!(b.role, Role::Step(_))) {
                    return Err(format!(
                        "{}: latched input {} names {revision} for its revision, which is not a per-step input",
                        self.name, a.topic
                    ));
                }
            }
        }
        for (i, a) in self.outputs.iter().enumerate() {
            if self.outputs[..i].iter().any(|b| b.topic == a.topic) {
                return Err(format!("{}: output {} declared twice", self.name, a.topic));
            }
        }
        Ok(())
    }
}

/// A typed handle on an input topic: the node's step reads its message with it
/// ([`crate::host::StepInputs::get`]).
#[derive(Debug)]
pub struct Input<M> {
    pub topic: &'static str,
    _type: PhantomData<fn() -> M>,
}

impl<M: RosMessage> Input<M> {
    pub const fn new(topic: &'static str) -> Self {
        Self {
            topic,
            _type: PhantomData,
        }
    }

    /// Declares the input with `role` (no resends).
    pub const fn spec(&self, role: Role) -> InputSpec {
        InputSpec {
            topic: self.topic,
            type_name: M::TYPE_NAME,
            role,
            resend: false,
        }
    }
}

/// A typed handle on an output topic ([`crate::host::Outputs::put`]).
#[derive(Debug)]
pub struct Output<M> {
    pub topic: &'static str,
    _type: PhantomData<fn() -> M>,
}

impl<M: RosMessage> Output<M> {
    pub const fn new(topic: &'static str) -> Self {
        Self {
            topic,
            _type: PhantomData,
        }
    }

    /// Declares the output.
    pub const fn spec(&self, depth: Depth, fleet: bool) -> OutputSpec {
        OutputSpec {
            topic: self.topic,
            type_name: M::TYPE_NAME,
            depth,
            fleet,
            latched: false,
        }
    }
}
