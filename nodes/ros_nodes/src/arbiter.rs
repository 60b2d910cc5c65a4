//! The `arbiter` node: [`hcas_stack::stack::ArbiterStage`] over DDS.
//!
//! Reads `state`, `conflicts`, `cmd/track`, `cmd/dmpc`, `cmd/reactive` of step k;
//! publishes `/fleet/intent` and `cmd` (the intent first: neighbours need it at k+1,
//! which starts once the simulator has every `cmd` of k). Realtime: at the latest
//! `stepping.deadline_s` after `state` of k it decides with what answered: a missing
//! layer counts as invalid, so the policy falls back to the next (a missing
//! `conflicts` or `cmd/track` is replaced by the newest one received).

use anyhow::Result;
use hcas_core::{Layer, LayerCommand};
use hcas_msgs::msg;
use hcas_ros::ros_debug;
use hcas_stack::convert;
use hcas_stack::stack::{ArbiterInputs, ArbiterStage};

use crate::diagnostics::{Counters, STEPS_FELL_BACK};
use crate::host::{
    Completion, Depth, Input, NodeSpec, Output, Outputs, Realtime, Role, StepInputs, StepNode,
};
use crate::params::ArbiterNodeParams;
use crate::topics;

const STATE: Input<msg::UavState> = Input::new(topics::STATE);
const CONFLICTS: Input<msg::ConflictStatus> = Input::new(topics::CONFLICTS);
const CMD_TRACK: Input<msg::HeadingRateCommand> = Input::new(topics::CMD_TRACK);
const CMD_DMPC: Input<msg::HeadingRateCommand> = Input::new(topics::CMD_DMPC);
const CMD_REACTIVE: Input<msg::HeadingRateCommand> = Input::new(topics::CMD_REACTIVE);
const FLEET_INTENT: Output<msg::Intent> = Output::new(topics::FLEET_INTENT);
const CMD: Output<msg::HeadingRateCommand> = Output::new(topics::CMD);

/// The declaration: `state` triggers the step and carries the simulator's resend;
/// the intent is a fleet output (a resend republishes the step before's too).
pub const SPEC: NodeSpec = NodeSpec {
    name: "arbiter",
    inputs: &[
        STATE.spec(Role::Step(Realtime::Trigger)).resend(),
        CONFLICTS.spec(Role::Step(Realtime::ThisStepElseNewest)),
        CMD_TRACK.spec(Role::Step(Realtime::ThisStepElseNewest)),
        CMD_DMPC.spec(Role::Step(Realtime::ThisStepOnly)),
        CMD_REACTIVE.spec(Role::Step(Realtime::ThisStepOnly)),
    ],
    outputs: &[
        FLEET_INTENT.spec(Depth::Fleet, true),
        CMD.spec(Depth::Step, false),
    ],
    completion: Completion::AllOrDeadline,
};

pub struct ArbiterNode {
    uav_id: u32,
    period_s: f64,
    stage: ArbiterStage,
    /// Steps whose decision fell back to a lower-priority layer.
    fallbacks: u64,
}

fn command_or_idle(m: Option<&msg::HeadingRateCommand>, layer: Layer) -> Result<LayerCommand> {
    Ok(match m {
        Some(m) => convert::command(m)?,
        None => LayerCommand::idle(layer),
    })
}

impl StepNode for ArbiterNode {
    type Params = ArbiterNodeParams;
    const SPEC: &'static NodeSpec = &SPEC;

    fn new(p: &ArbiterNodeParams) -> Result<Self> {
        let c = &p.common;
        Ok(Self {
            uav_id: c.uav_id,
            period_s: c.vehicle.period_s,
            stage: ArbiterStage::new(c.uav_id, p.policy, c.vehicle),
            fallbacks: 0,
        })
    }

    fn step(&mut self, inputs: &StepInputs<'_>) -> Result<Outputs> {
        let k = inputs.step();
        let own = convert::uav_state(&inputs.require(&STATE)?.pose);
        let status = match inputs.get(&CONFLICTS) {
            Some(m) => convert::conflict_status(m)?,
            None => Default::default(),
        };
        let track = command_or_idle(inputs.get(&CMD_TRACK), Layer::Track)?;
        let dmpc = command_or_idle(inputs.get(&CMD_DMPC), Layer::Dmpc)?;
        let reactive = command_or_idle(inputs.get(&CMD_REACTIVE), Layer::Reactive)?;
        let late = inputs.late();
        if let (false, Some(log)) = (late.is_empty(), inputs.logger()) {
            ros_debug!(
                log,
                "step {k}: deadline passed, deciding without {}",
                late.join(", ")
            );
        }
        let (decision, intent) = self.stage.step(
            k,
            &own,
            &ArbiterInputs {
                status: &status,
                track: &track,
                dmpc: &dmpc,
                reactive: &reactive,
            },
        );
        if decision.fallbacks > 0 {
            self.fallbacks += 1;
        }
        let mut out = Outputs::default();
        out.put(
            &FLEET_INTENT,
            convert::intent_msg(&intent, decision.command.heading_rate_rad_s),
        );
        out.put(
            &CMD,
            convert::command_msg(self.uav_id, k, self.period_s, &decision.command),
        );
        Ok(out)
    }

    fn counters(&self) -> Counters {
        vec![(STEPS_FELL_BACK, self.fallbacks)]
    }
}
