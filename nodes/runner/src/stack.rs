//! One UAV's five per-UAV nodes as libraries, stepped in the lockstep order:
//! path_planner → conflict_detector → dmpc_controller and reactive_guard → arbiter.
//! Each stage is the same library call the node makes with the same inputs.

use arbiter::{arbitrate, Candidates, Decision, Policy};
use conflict_detector::{detect, ConflictStatus, DetectorInputs};
use dmpc_controller::{DmpcController, DmpcError, DmpcInputs};
use hcas_core::intent::Intent;
use hcas_core::path::ClosedPath;
use hcas_core::{Layer, LayerCommand, ObjectSnapshot, UavState};
use path_planner::replan::PathPlanner;

use crate::fleet_params::UavParams;

/// What a UAV's nodes receive at step k.
#[derive(Debug, Clone, Copy)]
pub struct StackInputs<'a> {
    pub step: u64,
    /// `/uav<i>/state`: the state at k and the heading rate applied over k−1.
    pub state: &'a UavState,
    pub last_heading_rate_rad_s: f64,
    /// `/uav<i>/detections` at k.
    pub detections: &'a [ObjectSnapshot],
    /// `/fleet/intent` stamped k−1 (every UAV's, its own included).
    pub intents: &'a [Intent],
}

/// What a UAV's nodes publish at step k.
#[derive(Debug, Clone)]
pub struct StackOutputs {
    /// `reference_path`: revision and whether it is a detour.
    pub reference_revision: u32,
    pub replanned: bool,
    /// `cmd/track`, `conflicts`, `cmd/dmpc`, `cmd/reactive`.
    pub track: LayerCommand,
    pub status: ConflictStatus,
    pub dmpc: LayerCommand,
    pub reactive: LayerCommand,
    /// `cmd` and its arbitration.
    pub decision: Decision,
    /// `/fleet/intent` stamped k.
    pub intent: Intent,
}

/// One UAV's layers and their state.
#[derive(Debug)]
pub struct UavStack {
    pub id: u32,
    params: UavParams,
    planner: PathPlanner,
    dmpc: DmpcController,
}

impl UavStack {
    pub fn new(id: u32, original: ClosedPath, params: UavParams) -> Result<Self, DmpcError> {
        let planner = PathPlanner::new(
            original,
            params.planner,
            params.vehicle,
            params.regions.radius_safe_m,
        );
        let dmpc = DmpcController::new(params.dmpc, params.vehicle, &params.regions, params.plos)?;
        Ok(Self {
            id,
            params,
            planner,
            dmpc,
        })
    }

    /// The current reference path.
    pub fn reference(&self) -> &ClosedPath {
        self.planner.reference()
    }

    pub fn step(&mut self, inputs: &StackInputs) -> StackOutputs {
        let p = &self.params;
        let v = &p.vehicle;
        // path_planner: the reference (original or detour) and cmd/track.
        // Only the hierarchical policy has an outer layer: the baselines track the
        // original path.
        let (reference, revision, replanned) = if p.policy == Policy::Hierarchical {
            let update = self.planner.update(inputs.state, inputs.detections);
            (update.path, update.revision, update.replanned)
        } else {
            (self.planner.original(), 0, false)
        };
        let tracked = path_planner::plos::track(inputs.state, reference, &p.plos, v);
        let track = LayerCommand {
            layer: if replanned { Layer::Path } else { Layer::Track },
            heading_rate_rad_s: tracked.heading_rate_rad_s,
            valid: true,
            predicted: tracked.predicted,
            controls: tracked.controls,
            solve_time_s: 0.0,
        };
        // conflict_detector.
        let others: Vec<Intent> = inputs
            .intents
            .iter()
            .filter(|i| i.uav_id != self.id)
            .cloned()
            .collect();
        // The plan in force: this UAV's own intent of k−1 (its predicted[0] is now).
        let own_plan = inputs
            .intents
            .iter()
            .find(|i| i.uav_id == self.id && i.step + 1 == inputs.step)
            .map_or(&[][..], |i| i.predicted.get(1..).unwrap_or(&[]));
        let status = detect(
            &DetectorInputs {
                step: inputs.step,
                own_id: self.id,
                own: inputs.state,
                own_predicted: &track.predicted,
                own_plan,
                reference,
                intents: &others,
                detections: inputs.detections,
            },
            &p.detector,
            &p.regions,
            v,
        );
        // dmpc_controller: solves while any conflict is flagged, otherwise idle
        // (and forgets its plan, so a later engagement warm-starts from tracking).
        let dmpc = if status.any() && p.policy != Policy::TrackOnly {
            let out = self.dmpc.solve(&DmpcInputs {
                step: inputs.step,
                state: *inputs.state,
                applied_input_rad_s: inputs.last_heading_rate_rad_s,
                reference,
                neighbours: &others,
                obstacles: inputs.detections,
            });
            LayerCommand {
                layer: Layer::Dmpc,
                heading_rate_rad_s: out.heading_rate_rad_s,
                valid: out.valid,
                predicted: out.predicted,
                controls: out.controls,
                solve_time_s: out.solve_time_s,
            }
        } else {
            self.dmpc.reset();
            LayerCommand::idle(Layer::Dmpc)
        };
        // reactive_guard.
        let r = reactive_guard::command(
            inputs.step,
            inputs.state,
            &status,
            &others,
            inputs.detections,
            &p.reactive,
            v,
        );
        let reactive = LayerCommand {
            layer: Layer::Reactive,
            heading_rate_rad_s: r.heading_rate_rad_s,
            valid: r.valid,
            controls: vec![r.heading_rate_rad_s; r.predicted.len()],
            predicted: r.predicted,
            solve_time_s: 0.0,
        };
        // arbiter.
        let decision = arbitrate(
            p.policy,
            &status,
            &Candidates {
                track: &track,
                replanned,
                dmpc: &dmpc,
                reactive: &reactive,
            },
        );
        let intent = arbiter::intent(
            self.id,
            inputs.step,
            inputs.state,
            v.speed_m_s,
            v.period_s,
            &decision.command,
        );
        StackOutputs {
            reference_revision: revision,
            replanned,
            track,
            status,
            dmpc,
            reactive,
            decision,
            intent,
        }
    }
}
