//! The one host of the five per-UAV nodes. A node declares its inputs, outputs and
//! completion rule ([`NodeSpec`]) and one step function ([`StepNode::step`]); the host
//! does the rest, the same way for every node:
//!
//! - [`Inbox`] (no DDS): inputs by step, lockstep or realtime completion, the
//!   lockstep timeout, resends; unit-tested with fake input streams;
//! - [`run`]: the node over DDS: a subscription per input forwarding into the inbox,
//!   a publisher per output, the step loop, shutdown;
//! - [`crate::node_replay`]: the node over a bag's recorded inputs (`hcas replay
//!   --node`), its outputs compared with the recorded ones.
//!
//! A message that cannot be decoded is dropped with a warning and counted; it does
//! not stop the node.

mod dds;
mod inbox;
mod spec;

pub use dds::run;
pub use inbox::{Inbox, Offer, Outputs, StepInputs, Stepping, MAX_STEPS_AHEAD};
pub use spec::{Completion, Depth, Input, InputSpec, NodeSpec, Output, OutputSpec, Realtime, Role};

use std::time::Duration;

use anyhow::Result;

use crate::params::UavCommon;

/// A per-UAV node: its declaration and its step.
pub trait StepNode: Sized + Send {
    /// The node's parameters.
    type Params: UavNodeParams + Send + Sync + 'static;
    /// The node's declaration.
    const SPEC: &'static NodeSpec;
    /// The node's state before step 0.
    fn new(params: &Self::Params) -> Result<Self>;
    /// Step `inputs.step()`: what to publish, in order.
    fn step(&mut self, inputs: &StepInputs<'_>) -> Result<Outputs>;
    /// The node's own counters, reported on `/diagnostics` after each step (see
    /// [`crate::diagnostics`]) and logged when the node stops.
    fn counters(&self) -> crate::diagnostics::Counters {
        Vec::new()
    }
}

/// What the host needs of a node's parameters.
pub trait UavNodeParams {
    fn common(&self) -> &UavCommon;
}

/// The inbox stepping of a node with `common`'s parameters.
pub fn stepping(common: &UavCommon) -> Stepping {
    Stepping {
        lockstep: common.stepping.mode == hcas_stack::fleet_params::SteppingMode::Lockstep,
        timeout: Duration::from_secs_f64(common.stepping.timeout_s),
        deadline: Duration::from_secs_f64(common.stepping.deadline_s),
    }
}
