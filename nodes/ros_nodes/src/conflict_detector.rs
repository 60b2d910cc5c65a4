//! The `conflict_detector` node: [`hcas_stack::stack::DetectorStage`] over DDS.
//!
//! Reads `state`, `detections`, `cmd/track`, `reference_revision` (of step k), the
//! `reference_path` of that revision (published on change, transient-local) and
//! `/fleet/intent` (of k−1); publishes `conflicts`. Realtime: on each `state`, with
//! the newest of the others.

use anyhow::Result;
use hcas_msgs::msg;
use hcas_stack::convert;
use hcas_stack::stack::DetectorStage;

use crate::host::{
    Completion, Depth, Input, NodeSpec, Output, Outputs, Realtime, Role, StepInputs, StepNode,
};
use crate::inputs::{fleet_intents, IntentLink, ReferenceCache};
use crate::params::DetectorNodeParams;
use crate::topics;

const STATE: Input<msg::UavState> = Input::new(topics::STATE);
const DETECTIONS: Input<msg::ObstacleArray> = Input::new(topics::DETECTIONS);
const CMD_TRACK: Input<msg::HeadingRateCommand> = Input::new(topics::CMD_TRACK);
const REFERENCE_PATH: Input<msg::ReferencePath> = Input::new(topics::REFERENCE_PATH);
const REFERENCE_REVISION: Input<msg::ReferenceRevision> = Input::new(topics::REFERENCE_REVISION);
const FLEET_INTENT: Input<msg::Intent> = Input::new(topics::FLEET_INTENT);
const CONFLICTS: Output<msg::ConflictStatus> = Output::new(topics::CONFLICTS);

/// The declaration. Resends on `state` (the simulator's) and on `cmd/track` too: the
/// planner republishes its command on the simulator's resend, so a detector whose
/// copy of the resent `state` was lost still answers.
pub const SPEC: NodeSpec = NodeSpec {
    name: "conflict_detector",
    inputs: &[
        STATE.spec(Role::Step(Realtime::Trigger)).resend(),
        DETECTIONS.spec(Role::Step(Realtime::Newest)),
        CMD_TRACK.spec(Role::Step(Realtime::Newest)).resend(),
        REFERENCE_REVISION.spec(Role::Step(Realtime::NewestIfAny)),
        REFERENCE_PATH.spec(Role::Latched {
            revision: topics::REFERENCE_REVISION,
        }),
        FLEET_INTENT.spec(Role::FleetPrevious),
    ],
    outputs: &[CONFLICTS.spec(Depth::Step, false)],
    completion: Completion::AllInputs,
};

pub struct ConflictDetectorNode {
    uav_id: u32,
    period_s: f64,
    intents: IntentLink,
    stage: DetectorStage,
    reference: ReferenceCache,
}

impl StepNode for ConflictDetectorNode {
    type Params = DetectorNodeParams;
    const SPEC: &'static NodeSpec = &SPEC;

    fn new(p: &DetectorNodeParams) -> Result<Self> {
        let c = &p.common;
        Ok(Self {
            uav_id: c.uav_id,
            period_s: c.vehicle.period_s,
            intents: IntentLink::new(c),
            stage: DetectorStage::new(c.uav_id, p.detector, c.regions, c.vehicle, &p.perception),
            reference: ReferenceCache::default(),
        })
    }

    fn step(&mut self, inputs: &StepInputs<'_>) -> Result<Outputs> {
        let k = inputs.step();
        let own = convert::uav_state(&inputs.require(&STATE)?.pose);
        let objects = convert::obstacles(inputs.require(&DETECTIONS)?)?;
        let track = convert::command(inputs.require(&CMD_TRACK)?)?;
        let path = self.reference.get(
            inputs.require(&REFERENCE_PATH)?,
            inputs.topic(&REFERENCE_PATH),
        )?;
        let fleet = self
            .intents
            .read(k, &own, fleet_intents(inputs, &FLEET_INTENT)?);
        let status = self.stage.step(k, &own, &track, path, &fleet, &objects);
        let mut out = Outputs::default();
        out.put(
            &CONFLICTS,
            convert::conflict_status_msg(self.uav_id, k, self.period_s, &status),
        );
        Ok(out)
    }
}
