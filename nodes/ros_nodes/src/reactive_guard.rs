//! The `reactive_guard` node: [`hcas_stack::stack::ReactiveStage`] over DDS.
//!
//! Reads `state`, `detections`, `conflicts` (of step k) and `/fleet/intent` (of
//! k−1); publishes `cmd/reactive` (`valid = false` without an inner conflict).
//! Realtime: on each `conflicts`, with the newest of the others.

use anyhow::Result;
use hcas_msgs::msg;
use hcas_stack::convert;
use hcas_stack::stack::ReactiveStage;

use crate::host::{
    Completion, Depth, Input, NodeSpec, Output, Outputs, Realtime, Role, StepInputs, StepNode,
};
use crate::inputs::{fleet_intents, IntentLink};
use crate::params::ReactiveNodeParams;
use crate::topics;

const STATE: Input<msg::UavState> = Input::new(topics::STATE);
const DETECTIONS: Input<msg::ObstacleArray> = Input::new(topics::DETECTIONS);
const CONFLICTS: Input<msg::ConflictStatus> = Input::new(topics::CONFLICTS);
const FLEET_INTENT: Input<msg::Intent> = Input::new(topics::FLEET_INTENT);
const CMD_REACTIVE: Output<msg::HeadingRateCommand> = Output::new(topics::CMD_REACTIVE);

/// The declaration: `conflicts` triggers the step and carries the resend.
pub const SPEC: NodeSpec = NodeSpec {
    name: "reactive_guard",
    inputs: &[
        STATE.spec(Role::Step(Realtime::Newest)),
        DETECTIONS.spec(Role::Step(Realtime::Newest)),
        CONFLICTS.spec(Role::Step(Realtime::Trigger)).resend(),
        FLEET_INTENT.spec(Role::FleetPrevious),
    ],
    outputs: &[CMD_REACTIVE.spec(Depth::Step, false)],
    completion: Completion::AllInputs,
};

pub struct ReactiveGuardNode {
    uav_id: u32,
    period_s: f64,
    intents: IntentLink,
    stage: ReactiveStage,
}

impl StepNode for ReactiveGuardNode {
    type Params = ReactiveNodeParams;
    const SPEC: &'static NodeSpec = &SPEC;

    fn new(p: &ReactiveNodeParams) -> Result<Self> {
        let c = &p.common;
        Ok(Self {
            uav_id: c.uav_id,
            period_s: c.vehicle.period_s,
            intents: IntentLink::new(c),
            stage: ReactiveStage::new(c.uav_id, p.reactive, c.vehicle, c.regions, &p.perception),
        })
    }

    fn step(&mut self, inputs: &StepInputs<'_>) -> Result<Outputs> {
        let k = inputs.step();
        let own = convert::uav_state(&inputs.require(&STATE)?.pose);
        let objects = convert::obstacles(inputs.require(&DETECTIONS)?)?;
        let status = convert::conflict_status(inputs.require(&CONFLICTS)?)?;
        let fleet = self
            .intents
            .read(k, &own, fleet_intents(inputs, &FLEET_INTENT)?);
        let cmd = self.stage.step(k, &own, &status, &fleet, &objects);
        let mut out = Outputs::default();
        out.put(
            &CMD_REACTIVE,
            convert::command_msg(self.uav_id, k, self.period_s, &cmd),
        );
        Ok(out)
    }
}
