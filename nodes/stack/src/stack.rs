//! The step logic of one UAV's five nodes, one stage per node, and [`UavStack`], the
//! five stages stepped in the lockstep order: path_planner → conflict_detector →
//! dmpc_controller and reactive_guard → arbiter.
//!
//! A stage is exactly what its node does at step k with the inputs it received for
//! k: the DDS node binaries (crate `hcas_ros_nodes`) call the same stage with the same
//! inputs decoded from their topics, and the in-process runner calls them through
//! [`UavStack`]. The inputs of every stage are listed with the topic they come from.

use hcas_arbiter::{arbitrate, Candidates, Decision, Policy};
use hcas_conflict_detector::{detect, DetectorInputs, DetectorParams};
use hcas_core::conflict::ConflictStatus;
use hcas_core::intent::Intent;
use hcas_core::kinematics::VehicleParams;
use hcas_core::path::ClosedPath;
use hcas_core::perception::{DetectionMemory, PerceptionParams};
use hcas_core::plos::PlosParams;
use hcas_core::regions::RegionParams;
use hcas_core::{Layer, LayerCommand, ObjectSnapshot, UavState};
use hcas_dmpc_controller::{DmpcController, DmpcError, DmpcInputs};
use hcas_path_planner::replan::PathPlanner;
use hcas_reactive_guard::ReactiveParams;

use crate::fleet_params::{FleetParams, UavParams};

/// The intents of every UAV except `own_id`, in the order received (fleet order).
pub fn neighbour_intents(intents: &[Intent], own_id: u32) -> Vec<Intent> {
    intents
        .iter()
        .filter(|i| i.uav_id != own_id)
        .cloned()
        .collect()
}

/// The UAV's own intent stamped k−1 among `intents`, if it came: the plan in force
/// at step k (`predicted[0]` is now, `controls[0]` the command applied at k−1).
pub fn own_intent(intents: &[Intent], own_id: u32, step: u64) -> Option<&Intent> {
    intents
        .iter()
        .find(|i| i.uav_id == own_id && i.step + 1 == step)
}

/// What `path_planner` publishes at step k: `reference_path` (revision, detour or
/// not; the path itself is [`PlannerStage::reference`]) and `cmd/track`.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannerOutput {
    pub revision: u32,
    pub replanned: bool,
    /// PLOS tracking of the reference; layer `Path` on a detour, `Track` otherwise.
    pub track: LayerCommand,
}

/// The `path_planner` node: the outer layer (replanning around static obstacles,
/// only under the hierarchical policy: the baselines have no outer layer and track
/// the original path) and PLOS tracking of the path in force.
#[derive(Debug)]
pub struct PlannerStage {
    planner: PathPlanner,
    plos: PlosParams,
    vehicle: VehicleParams,
    replanning: bool,
}

impl PlannerStage {
    pub fn new(
        original: ClosedPath,
        plos: PlosParams,
        planner: hcas_path_planner::replan::PlannerParams,
        vehicle: VehicleParams,
        regions: &RegionParams,
        policy: Policy,
    ) -> Self {
        Self {
            planner: PathPlanner::new(original, planner, vehicle, regions.radius_safe_m),
            plos,
            vehicle,
            replanning: policy == Policy::Hierarchical,
        }
    }

    /// Inputs: `state` (k) and `detections` (k).
    pub fn step(&mut self, state: &UavState, detections: &[ObjectSnapshot]) -> PlannerOutput {
        let (revision, replanned) = if self.replanning {
            let update = self.planner.update(state, detections);
            (update.revision, update.replanned)
        } else {
            (0, false)
        };
        let tracked = hcas_core::plos::track(state, self.reference(), &self.plos, &self.vehicle);
        PlannerOutput {
            revision,
            replanned,
            track: LayerCommand {
                layer: if replanned { Layer::Path } else { Layer::Track },
                heading_rate_rad_s: tracked.heading_rate_rad_s,
                valid: true,
                predicted: tracked.predicted,
                controls: tracked.controls,
                solve_time_s: 0.0,
            },
        }
    }

    /// The path in force after the last step (the original one without replanning).
    pub fn reference(&self) -> &ClosedPath {
        if self.replanning {
            self.planner.reference()
        } else {
            self.planner.original()
        }
    }
}

/// The `conflict_detector` node.
#[derive(Debug, Clone)]
pub struct DetectorStage {
    id: u32,
    params: DetectorParams,
    regions: RegionParams,
    vehicle: VehicleParams,
    memory: DetectionMemory,
}

impl DetectorStage {
    pub fn new(
        id: u32,
        params: DetectorParams,
        regions: RegionParams,
        vehicle: VehicleParams,
        perception: &PerceptionParams,
    ) -> Self {
        Self {
            id,
            params,
            regions,
            vehicle,
            memory: DetectionMemory::new(perception, vehicle.period_s),
        }
    }

    /// Inputs: `state`, `detections`, `cmd/track` and `reference_path` of step k, and
    /// `/fleet/intent` of step k−1 (every UAV's, this one's included: its own intent
    /// is the plan in force, whose `predicted[0]` is now).
    pub fn step(
        &mut self,
        step: u64,
        state: &UavState,
        track: &LayerCommand,
        reference: &ClosedPath,
        intents: &[Intent],
        detections: &[ObjectSnapshot],
    ) -> ConflictStatus {
        let others = neighbour_intents(intents, self.id);
        let own = own_intent(intents, self.id, step);
        self.step_split(step, state, track, reference, own, &others, detections)
    }

    /// [`Self::step`] with `/fleet/intent` already split into the UAV's own intent
    /// stamped k−1 ([`own_intent`]) and the others' ([`neighbour_intents`]).
    #[allow(clippy::too_many_arguments)]
    pub fn step_split(
        &mut self,
        step: u64,
        state: &UavState,
        track: &LayerCommand,
        reference: &ClosedPath,
        own: Option<&Intent>,
        others: &[Intent],
        detections: &[ObjectSnapshot],
    ) -> ConflictStatus {
        let detections = &self.memory.update(step, detections);
        let own_plan = own.map_or(&[][..], |i| i.predicted.get(1..).unwrap_or(&[]));
        detect(
            &DetectorInputs {
                step,
                own_id: self.id,
                own: state,
                own_predicted: &track.predicted,
                own_plan,
                reference,
                intents: others,
                detections,
            },
            &self.params,
            &self.regions,
            &self.vehicle,
        )
    }
}

/// The `dmpc_controller` node: solves while any conflict is flagged (and the policy
/// has a middle layer), otherwise answers `valid = false` and forgets its plan, so a
/// later engagement warm-starts from tracking.
#[derive(Debug)]
pub struct DmpcStage {
    id: u32,
    dmpc: DmpcController,
    enabled: bool,
    memory: DetectionMemory,
}

impl DmpcStage {
    pub fn new(
        id: u32,
        params: hcas_dmpc_controller::DmpcParams,
        vehicle: VehicleParams,
        regions: &RegionParams,
        plos: PlosParams,
        policy: Policy,
        perception: &PerceptionParams,
    ) -> Result<Self, DmpcError> {
        Ok(Self {
            id,
            dmpc: DmpcController::new(params, vehicle, regions, plos)?,
            enabled: policy != Policy::TrackOnly,
            memory: DetectionMemory::new(perception, vehicle.period_s),
        })
    }

    /// Inputs: `state` (k; its heading rate is the input applied over k−1),
    /// `conflicts`, `reference_path` and `detections` of step k, `/fleet/intent` of k−1.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        step: u64,
        state: &UavState,
        last_heading_rate_rad_s: f64,
        status: &ConflictStatus,
        reference: &ClosedPath,
        intents: &[Intent],
        detections: &[ObjectSnapshot],
    ) -> LayerCommand {
        // An idle step reads no intents: copy them only for a solve.
        let others = if self.engaged(status) {
            neighbour_intents(intents, self.id)
        } else {
            Vec::new()
        };
        self.step_split(
            step,
            state,
            last_heading_rate_rad_s,
            status,
            reference,
            &others,
            detections,
        )
    }

    /// Whether the layer solves at a step with `status`: a conflict is flagged and
    /// the policy has a middle layer.
    fn engaged(&self, status: &ConflictStatus) -> bool {
        status.any() && self.enabled
    }

    /// [`Self::step`] with the other UAVs' intents already picked out of
    /// `/fleet/intent` ([`neighbour_intents`]).
    #[allow(clippy::too_many_arguments)]
    pub fn step_split(
        &mut self,
        step: u64,
        state: &UavState,
        last_heading_rate_rad_s: f64,
        status: &ConflictStatus,
        reference: &ClosedPath,
        others: &[Intent],
        detections: &[ObjectSnapshot],
    ) -> LayerCommand {
        let detections = &self.memory.update(step, detections);
        if !self.engaged(status) {
            self.dmpc.reset();
            return LayerCommand::idle(Layer::Dmpc);
        }
        let out = self.dmpc.solve(&DmpcInputs {
            step,
            state: *state,
            applied_input_rad_s: last_heading_rate_rad_s,
            reference,
            neighbours: others,
            obstacles: detections,
        });
        LayerCommand {
            layer: Layer::Dmpc,
            heading_rate_rad_s: out.heading_rate_rad_s,
            valid: out.valid,
            predicted: out.predicted,
            controls: out.controls,
            solve_time_s: out.solve_time_s,
        }
    }
}

/// The `reactive_guard` node.
#[derive(Debug, Clone)]
pub struct ReactiveStage {
    id: u32,
    params: ReactiveParams,
    vehicle: VehicleParams,
    regions: RegionParams,
    memory: DetectionMemory,
}

impl ReactiveStage {
    pub fn new(
        id: u32,
        params: ReactiveParams,
        vehicle: VehicleParams,
        regions: RegionParams,
        perception: &PerceptionParams,
    ) -> Self {
        Self {
            id,
            params,
            vehicle,
            regions,
            memory: DetectionMemory::new(perception, vehicle.period_s),
        }
    }

    /// Inputs: `state`, `conflicts` and `detections` of step k, `/fleet/intent` of k−1
    /// (every UAV's: its own gives the command applied at k−1).
    pub fn step(
        &mut self,
        step: u64,
        state: &UavState,
        status: &ConflictStatus,
        intents: &[Intent],
        detections: &[ObjectSnapshot],
    ) -> LayerCommand {
        let others = neighbour_intents(intents, self.id);
        let own = own_intent(intents, self.id, step);
        self.step_split(step, state, status, own, &others, detections)
    }

    /// [`Self::step`] with `/fleet/intent` already split into the UAV's own intent
    /// stamped k−1 ([`own_intent`]) and the others' ([`neighbour_intents`]).
    pub fn step_split(
        &mut self,
        step: u64,
        state: &UavState,
        status: &ConflictStatus,
        own: Option<&Intent>,
        others: &[Intent],
        detections: &[ObjectSnapshot],
    ) -> LayerCommand {
        let detections = &self.memory.update(step, detections);
        let previous = own.and_then(|i| i.controls.first().copied());
        let r = hcas_reactive_guard::command(
            step,
            state,
            previous,
            status,
            others,
            detections,
            &self.params,
            &self.vehicle,
            &self.regions,
        );
        LayerCommand {
            layer: Layer::Reactive,
            heading_rate_rad_s: r.heading_rate_rad_s,
            valid: r.valid,
            controls: r.controls,
            predicted: r.predicted,
            solve_time_s: 0.0,
        }
    }
}

/// The layers' answers the arbiter chooses from at step k.
#[derive(Debug, Clone, Copy)]
pub struct ArbiterInputs<'a> {
    pub status: &'a ConflictStatus,
    /// `cmd/track`; its layer `Path` says the reference is a detour.
    pub track: &'a LayerCommand,
    pub dmpc: &'a LayerCommand,
    pub reactive: &'a LayerCommand,
}

/// The `arbiter` node.
#[derive(Debug, Clone)]
pub struct ArbiterStage {
    id: u32,
    policy: Policy,
    vehicle: VehicleParams,
}

impl ArbiterStage {
    pub fn new(id: u32, policy: Policy, vehicle: VehicleParams) -> Self {
        Self {
            id,
            policy,
            vehicle,
        }
    }

    pub fn policy(&self) -> Policy {
        self.policy
    }

    /// Inputs: `state` (k) and the layers' answers of step k. Returns `cmd` with its
    /// arbitration and the `/fleet/intent` stamped k.
    pub fn step(&self, step: u64, state: &UavState, inputs: &ArbiterInputs) -> (Decision, Intent) {
        let decision = arbitrate(
            self.policy,
            inputs.status,
            &Candidates {
                track: inputs.track,
                replanned: inputs.track.layer == Layer::Path,
                dmpc: inputs.dmpc,
                reactive: inputs.reactive,
            },
        );
        let intent = hcas_arbiter::intent(
            self.id,
            step,
            state,
            self.vehicle.speed_m_s,
            self.vehicle.period_s,
            &decision.command,
        );
        (decision, intent)
    }
}

/// What a UAV's nodes receive at step k.
#[derive(Debug, Clone, Copy)]
pub struct StackInputs<'a> {
    pub step: u64,
    /// `/uav<i>/state`: the state at k and the heading rate applied over k−1.
    pub state: &'a UavState,
    pub last_heading_rate_rad_s: f64,
    /// `/uav<i>/detections` at k.
    pub detections: &'a [ObjectSnapshot],
    /// `/fleet/intent` stamped k−1: the UAV's own, if it came ([`own_intent`]) …
    pub own_intent: Option<&'a Intent>,
    /// … and the other UAVs' ([`neighbour_intents`]; a caller may leave out those
    /// beyond [`neighbour_range_m`]).
    pub neighbour_intents: &'a [Intent],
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

/// Each UAV's [`neighbour_range_m`] in fleet order, its neighbours planned no faster
/// than the fleet's fastest cruise speed.
pub fn neighbour_ranges_m(params: &FleetParams) -> Vec<f64> {
    let fastest_m_s = params
        .uavs
        .iter()
        .map(|p| p.vehicle.speed_m_s)
        .fold(0.0, f64::max);
    params
        .uavs
        .iter()
        .map(|p| neighbour_range_m(p, fastest_m_s))
        .collect()
}

/// Added to the layers' neighbour ranges so that rounding never decides \[m\].
const RANGE_MARGIN_M: f64 = 1.0;

/// The farthest a neighbour can be from a UAV with parameters `p` at step k, its
/// position at k read from its intent stamped k − 1 (`Intent::position_at(k)`),
/// and still change any of the UAV's layers at k \[m\]: the largest of the
/// detector's, the DMPC's and the reactive guard's ranges (each derived where the
/// layer is, from its horizon, radii and the speeds) plus a metre. Neighbours
/// planned no faster than `neighbour_speed_m_s` (the arbiter's intents move at
/// their UAV's cruise speed); the UAV's own intent is never left out.
pub fn neighbour_range_m(p: &UavParams, neighbour_speed_m_s: f64) -> f64 {
    let detector = hcas_conflict_detector::neighbour_range_m(&p.detector, &p.regions);
    let dmpc = hcas_dmpc_controller::neighbour_range_m(
        &p.dmpc,
        &p.regions,
        &p.vehicle,
        neighbour_speed_m_s,
    );
    let reactive = hcas_reactive_guard::neighbour_range_m(
        &p.reactive,
        &p.regions,
        &p.vehicle,
        neighbour_speed_m_s,
    );
    detector.max(dmpc).max(reactive) + RANGE_MARGIN_M
}

/// One UAV's five stages and their state.
#[derive(Debug)]
pub struct UavStack {
    pub id: u32,
    pub planner: PlannerStage,
    pub detector: DetectorStage,
    pub dmpc: DmpcStage,
    pub reactive: ReactiveStage,
    pub arbiter: ArbiterStage,
}

impl UavStack {
    pub fn new(id: u32, original: ClosedPath, p: UavParams) -> Result<Self, DmpcError> {
        Ok(Self {
            id,
            planner: PlannerStage::new(
                original, p.plos, p.planner, p.vehicle, &p.regions, p.policy,
            ),
            detector: DetectorStage::new(id, p.detector, p.regions, p.vehicle, &p.perception),
            dmpc: DmpcStage::new(
                id,
                p.dmpc,
                p.vehicle,
                &p.regions,
                p.plos,
                p.policy,
                &p.perception,
            )?,
            reactive: ReactiveStage::new(id, p.reactive, p.vehicle, p.regions, &p.perception),
            arbiter: ArbiterStage::new(id, p.policy, p.vehicle),
        })
    }

    /// The current reference path.
    pub fn reference(&self) -> &ClosedPath {
        self.planner.reference()
    }

    pub fn step(&mut self, inputs: &StackInputs) -> StackOutputs {
        let k = inputs.step;
        let planned = self.planner.step(inputs.state, inputs.detections);
        let reference = self.planner.reference();
        let (own, others) = (inputs.own_intent, inputs.neighbour_intents);
        let status = self.detector.step_split(
            k,
            inputs.state,
            &planned.track,
            reference,
            own,
            others,
            inputs.detections,
        );
        let dmpc = self.dmpc.step_split(
            k,
            inputs.state,
            inputs.last_heading_rate_rad_s,
            &status,
            reference,
            others,
            inputs.detections,
        );
        let reactive =
            self.reactive
                .step_split(k, inputs.state, &status, own, others, inputs.detections);
        let (decision, intent) = self.arbiter.step(
            k,
            inputs.state,
            &ArbiterInputs {
                status: &status,
                track: &planned.track,
                dmpc: &dmpc,
                reactive: &reactive,
            },
        );
        StackOutputs {
            reference_revision: planned.revision,
            replanned: planned.replanned,
            track: planned.track,
            status,
            dmpc,
            reactive,
            decision,
            intent,
        }
    }
}
