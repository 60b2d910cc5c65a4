//! The `dmpc_controller` node: [`hcas_stack::stack::DmpcStage`] over DDS.
//!
//! Reads `state`, `detections`, `conflicts`, `reference_revision` (of step k), the
//! `reference_path` of that revision (published on change, transient-local) and
//! `/fleet/intent` (of k−1); publishes `cmd/dmpc` (`valid = false` while no conflict
//! is flagged, so the arbiter never waits for it). Realtime: on each `conflicts`
//! (it follows `state` of the same step), with the newest of the others.

use anyhow::Result;
use hcas_msgs::msg;
use hcas_stack::convert;
use hcas_stack::stack::DmpcStage;

use crate::host::{
    Completion, Depth, Input, NodeSpec, Output, Outputs, Realtime, Role, StepInputs, StepNode,
};
use crate::inputs::{fleet_intents, IntentLink, ReferenceCache};
use crate::params::DmpcNodeParams;
use crate::topics;

const STATE: Input<msg::UavState> = Input::new(topics::STATE);
const DETECTIONS: Input<msg::ObstacleArray> = Input::new(topics::DETECTIONS);
const CONFLICTS: Input<msg::ConflictStatus> = Input::new(topics::CONFLICTS);
const REFERENCE_PATH: Input<msg::ReferencePath> = Input::new(topics::REFERENCE_PATH);
const REFERENCE_REVISION: Input<msg::ReferenceRevision> = Input::new(topics::REFERENCE_REVISION);
const FLEET_INTENT: Input<msg::Intent> = Input::new(topics::FLEET_INTENT);
const CMD_DMPC: Output<msg::HeadingRateCommand> = Output::new(topics::CMD_DMPC);

/// The declaration: `conflicts` triggers the step and carries the resend.
pub const SPEC: NodeSpec = NodeSpec {
    name: "dmpc_controller",
    inputs: &[
        STATE.spec(Role::Step(Realtime::Newest)),
        DETECTIONS.spec(Role::Step(Realtime::Newest)),
        CONFLICTS.spec(Role::Step(Realtime::Trigger)).resend(),
        REFERENCE_REVISION.spec(Role::Step(Realtime::NewestIfAny)),
        REFERENCE_PATH.spec(Role::Latched {
            revision: topics::REFERENCE_REVISION,
        }),
        FLEET_INTENT.spec(Role::FleetPrevious),
    ],
    outputs: &[CMD_DMPC.spec(Depth::Step, false)],
    completion: Completion::AllInputs,
};

pub struct DmpcControllerNode {
    uav_id: u32,
    period_s: f64,
    intents: IntentLink,
    stage: DmpcStage,
    reference: ReferenceCache,
}

impl StepNode for DmpcControllerNode {
    type Params = DmpcNodeParams;
    const SPEC: &'static NodeSpec = &SPEC;

    fn new(p: &DmpcNodeParams) -> Result<Self> {
        let c = &p.common;
        Ok(Self {
            uav_id: c.uav_id,
            period_s: c.vehicle.period_s,
            intents: IntentLink::new(c),
            stage: DmpcStage::new(
                c.uav_id,
                p.dmpc,
                c.vehicle,
                &c.regions,
                p.plos,
                p.policy,
                &p.perception,
            )?,
            reference: ReferenceCache::default(),
        })
    }

    fn step(&mut self, inputs: &StepInputs<'_>) -> Result<Outputs> {
        let k = inputs.step();
        let state = inputs.require(&STATE)?;
        let own = convert::uav_state(&state.pose);
        let objects = convert::obstacles(inputs.require(&DETECTIONS)?)?;
        let status = convert::conflict_status(inputs.require(&CONFLICTS)?)?;
        let path = self.reference.get(
            inputs.require(&REFERENCE_PATH)?,
            inputs.topic(&REFERENCE_PATH),
        )?;
        let fleet = self
            .intents
            .read(k, &own, fleet_intents(inputs, &FLEET_INTENT)?);
        let cmd = self
            .stage
            .step(k, &own, state.heading_rate, &status, path, &fleet, &objects);
        let mut out = Outputs::default();
        out.put(
            &CMD_DMPC,
            convert::command_msg(self.uav_id, k, self.period_s, &cmd),
        );
        Ok(out)
    }
}
