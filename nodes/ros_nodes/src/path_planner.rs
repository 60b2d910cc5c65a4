//! The `path_planner` node: [`hcas_stack::stack::PlannerStage`] over DDS.
//!
//! Reads `state` and `detections` of step k; publishes `reference_path` when the path
//! changes (step 0 and each new revision; transient-local), `reference_revision` (the
//! revision in force) every step, and `cmd/track`. Realtime: on each `state`, with
//! the newest detections (none before the first).

use anyhow::Result;
use hcas_msgs::msg;
use hcas_stack::convert;
use hcas_stack::stack::PlannerStage;

use crate::host::{
    Completion, Depth, Input, NodeSpec, Output, Outputs, Realtime, Role, StepInputs, StepNode,
};
use crate::params::PlannerNodeParams;
use crate::topics;

const STATE: Input<msg::UavState> = Input::new(topics::STATE);
const DETECTIONS: Input<msg::ObstacleArray> = Input::new(topics::DETECTIONS);
const REFERENCE_PATH: Output<msg::ReferencePath> = Output::new(topics::REFERENCE_PATH);
const REFERENCE_REVISION: Output<msg::ReferenceRevision> = Output::new(topics::REFERENCE_REVISION);
const CMD_TRACK: Output<msg::HeadingRateCommand> = Output::new(topics::CMD_TRACK);

/// The declaration: `state` triggers the step and its resend starts the chain's.
pub const SPEC: NodeSpec = NodeSpec {
    name: "path_planner",
    inputs: &[
        STATE.spec(Role::Step(Realtime::Trigger)).resend(),
        DETECTIONS.spec(Role::Step(Realtime::NewestIfAny)),
    ],
    outputs: &[
        REFERENCE_PATH.spec(Depth::Step, false).latched(),
        REFERENCE_REVISION.spec(Depth::Step, false),
        CMD_TRACK.spec(Depth::Step, false),
    ],
    completion: Completion::AllInputs,
};

pub struct PathPlannerNode {
    uav_id: u32,
    period_s: f64,
    stage: PlannerStage,
    /// The revision of `reference_path` last published.
    published: Option<u32>,
}

impl StepNode for PathPlannerNode {
    type Params = PlannerNodeParams;
    const SPEC: &'static NodeSpec = &SPEC;

    fn new(p: &PlannerNodeParams) -> Result<Self> {
        let c = &p.common;
        Ok(Self {
            uav_id: c.uav_id,
            period_s: c.vehicle.period_s,
            stage: PlannerStage::new(
                p.path.clone(),
                p.plos,
                p.planner,
                c.vehicle,
                &c.regions,
                p.policy,
            ),
            published: None,
        })
    }

    fn step(&mut self, inputs: &StepInputs<'_>) -> Result<Outputs> {
        let k = inputs.step();
        let state = inputs.require(&STATE)?;
        let objects = match inputs.get(&DETECTIONS) {
            Some(d) => convert::obstacles(d)?,
            None => Vec::new(),
        };
        let o = self.stage.step(&convert::uav_state(&state.pose), &objects);
        let mut out = Outputs::default();
        if self.published != Some(o.revision) {
            out.put(
                &REFERENCE_PATH,
                convert::reference_path_msg(
                    self.uav_id,
                    k,
                    self.period_s,
                    o.revision,
                    o.replanned,
                    self.stage.reference(),
                ),
            );
            self.published = Some(o.revision);
        }
        out.put(
            &REFERENCE_REVISION,
            convert::reference_revision_msg(self.uav_id, k, self.period_s, o.revision),
        );
        out.put(
            &CMD_TRACK,
            convert::command_msg(self.uav_id, k, self.period_s, &o.track),
        );
        Ok(out)
    }
}
