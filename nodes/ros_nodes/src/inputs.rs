//! Decoding shared by the per-UAV nodes: the reference path (rebuilt only when its
//! revision changes), the fleet's intents of a step, and what of them the intent link
//! delivers.

use anyhow::{Context, Result};
use hcas_core::intent::Intent;
use hcas_core::path::ClosedPath;
use hcas_core::UavState;
use hcas_msgs::msg;
use hcas_stack::comm::Receiver;
use hcas_stack::convert;

use crate::host::{Input, StepInputs};
use crate::params::UavCommon;

/// The newest `reference_path`, decoded once per revision.
#[derive(Debug, Default)]
pub struct ReferenceCache {
    current: Option<(u32, ClosedPath)>,
}

impl ReferenceCache {
    pub fn get(&mut self, m: &msg::ReferencePath, topic: &str) -> Result<&ClosedPath> {
        let path = match self.current.take() {
            Some((r, path)) if r == m.revision => path,
            _ => convert::reference_path(m)
                .with_context(|| format!("{topic} step {} revision {}", m.step, m.revision))?,
        };
        Ok(&self.current.insert((m.revision, path)).1)
    }
}

/// The fleet's intents a step reads (of k−1 in lockstep, each UAV's newest in
/// realtime), in fleet order, decoded.
pub fn fleet_intents(inputs: &StepInputs<'_>, input: &Input<msg::Intent>) -> Result<Vec<Intent>> {
    inputs
        .fleet(input)
        .into_iter()
        .map(|m| {
            convert::intent(m).with_context(|| {
                format!(
                    "{} from UAV {} step {}",
                    inputs.topic(input),
                    m.uav_id,
                    m.step
                )
            })
        })
        .collect()
}

/// What a node's layers read of `/fleet/intent`: every intent heard over a perfect link
/// (`comm.*` as the paper's), else what this UAV's end of the link holds
/// ([`hcas_stack::comm::Receiver`]: loss and delay as the in-process runner's links,
/// from the run's seed, so a launch holds the intents an in-process run holds).
#[derive(Debug)]
pub struct IntentLink(Option<Receiver>);

impl IntentLink {
    pub fn new(c: &UavCommon) -> Self {
        let receiver = (!c.comm.is_lossless_and_prompt()).then(|| {
            Receiver::new(
                c.comm,
                c.seed,
                c.uav_id,
                c.fleet.clone(),
                c.vehicle.period_s,
            )
        });
        Self(receiver)
    }

    /// Step `step`, the UAV at `own`: the intents its layers read of those heard.
    pub fn read(&mut self, step: u64, own: &UavState, heard: Vec<Intent>) -> Vec<Intent> {
        match &mut self.0 {
            None => heard,
            Some(r) => r.receive(step, own.position(), heard),
        }
    }
}
