//! Decoding shared by the per-UAV nodes: the reference path (rebuilt only when its
//! revision changes) and the fleet's intents of a step.

use anyhow::{Context, Result};
use hcas_core::intent::Intent;
use hcas_core::path::ClosedPath;
use hcas_msgs::msg;
use hcas_stack::convert;

use crate::host::{Input, StepInputs};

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
