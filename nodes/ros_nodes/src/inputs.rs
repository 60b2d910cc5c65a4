//! Decoding shared by the per-UAV nodes: the reference path (rebuilt only when its
//! revision changes) and the fleet's intents of a step.

use anyhow::{Context, Result};
use hcas_core::intent::Intent;
use hcas_core::path::ClosedPath;
use hcas_msgs::msg;
use hcas_stack::convert;

use crate::lockstep::FleetPending;

/// The newest `reference_path`, decoded once per revision.
#[derive(Debug, Default)]
pub struct ReferenceCache {
    current: Option<(u32, ClosedPath)>,
}

impl ReferenceCache {
    pub fn get(&mut self, m: &msg::ReferencePath, topic: &str) -> Result<&ClosedPath> {
        if self.current.as_ref().is_none_or(|(r, _)| *r != m.revision) {
            let path = convert::reference_path(m)
                .with_context(|| format!("{topic} step {} revision {}", m.step, m.revision))?;
            self.current = Some((m.revision, path));
        }
        Ok(&self.current.as_ref().expect("set above").1)
    }
}

/// Whether the intents a node needs at step k are in: those of k−1 from every UAV
/// (none at k = 0, as in the in-process runner).
pub fn intents_ready(intents: &FleetPending<msg::Intent>, step: u64) -> bool {
    step == 0 || intents.complete(step - 1)
}

/// The intents of step k−1 in fleet order, decoded (lockstep), or each UAV's newest
/// (realtime).
pub fn intents_for(
    intents: &FleetPending<msg::Intent>,
    step: u64,
    lockstep: bool,
    topic: &str,
) -> Result<Vec<Intent>> {
    let msgs = if !lockstep {
        intents.newest_each()
    } else if step == 0 {
        Vec::new()
    } else {
        intents.in_fleet_order(step - 1)
    };
    msgs.iter()
        .map(|m| {
            convert::intent(m)
                .with_context(|| format!("{topic} from UAV {} step {}", m.uav_id, m.step))
        })
        .collect()
}
