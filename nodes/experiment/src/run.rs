//! One in-process run of a scenario.

use hcas_core::intent::Intent;
use hcas_core::metrics::{MetricsAccumulator, RunMetrics, TruthFrame};
use hcas_core::path::ClosedPath;
use hcas_core::scenario::{Scenario, SensingMode, MAX_STEPS};
use hcas_core::spatial::Grid;
use hcas_core::{Layer, ObjectKind, ObjectSnapshot, UavState};
use hcas_sensing_sim::PlacementError;
use hcas_stack::Policy;

use hcas_stack::comm::Links;
use hcas_stack::fleet_params::FleetParams;
use hcas_stack::sim::{SimStage, UavObservation};
use hcas_stack::stack::{neighbour_ranges_m, own_intent, StackInputs, StackOutputs, UavStack};
use nalgebra::Point2;
use rayon::prelude::*;

/// One UAV at step k, as [`RunObserver::on_step`] sees it.
#[derive(Debug, Clone, Copy)]
pub struct UavStep<'a> {
    pub id: u32,
    /// What the simulator sent it at k (`state`, `detections`).
    pub observation: &'a UavObservation,
    /// What its five nodes answered at k.
    pub outputs: &'a StackOutputs,
    /// Its reference path after the planner's step k (what `reference_path` of k carries).
    pub reference: &'a ClosedPath,
}

/// Everything that happened at step k of an in-process run: what the DDS nodes
/// would publish, before the fleet advances to k+1.
#[derive(Debug, Clone, Copy)]
pub struct StepRecord<'a> {
    pub step: u64,
    /// Every object exactly (`/world/truth` at k).
    pub truth: &'a [ObjectSnapshot],
    /// Fleet order.
    pub uavs: &'a [UavStep<'a>],
}

/// A per-step hook of [`run_observed`] (e.g. the bag writer of `hcas simulate`). It
/// sees the run, never changes it.
pub trait RunObserver {
    /// Step k: the simulator's outputs at k and each UAV's nodes' answers.
    fn on_step(&mut self, record: &StepRecord);
    /// After the last step: the state the fleet reached (step `steps`), which the
    /// simulator publishes once more (the final frame).
    fn on_end(&mut self, step: u64, truth: &[ObjectSnapshot], observations: &[UavObservation]);
}

/// The observer that does nothing ([`run`]).
#[derive(Debug, Clone, Copy, Default)]
pub struct NoObserver;

impl RunObserver for NoObserver {
    fn on_step(&mut self, _: &StepRecord) {}
    fn on_end(&mut self, _: u64, _: &[ObjectSnapshot], _: &[UavObservation]) {}
}

/// What to run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunConfig {
    /// Overrides every arbiter's `arbiter.policy` when set.
    pub policy: Option<Policy>,
    pub sensing: SensingMode,
    /// Control cycles to run.
    pub steps: u64,
    pub seed: u64,
    /// Keep every frame (for plots); metrics never need them.
    pub keep_frames: bool,
}

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Placement(#[from] PlacementError),
    #[error("{origin}: the parameters list {params} UAVs, the scenario {scenario}")]
    FleetMismatch {
        origin: String,
        params: usize,
        scenario: usize,
    },
    #[error(transparent)]
    Dmpc(#[from] hcas_dmpc_controller::DmpcError),
    #[error("an experiment needs at least one test (tests = 0)")]
    NoTests,
    #[error("seeds {first} + {tests} tests overflow the 64-bit seed (the last would be past {max})", max = u64::MAX)]
    SeedOverflow { first: u64, tests: usize },
    #[error("{tests} tests: an experiment runs at most {max}", max = crate::experiment::MAX_TESTS)]
    TooManyTests { tests: usize },
    #[error("{steps} steps: a run flies at most {max} (hcas_core::scenario::MAX_STEPS)", max = MAX_STEPS)]
    TooManySteps { steps: u64 },
}

/// What the layers did during a run (not ground truth: runtime statistics).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LayerStats {
    /// Steps on which a selected layer had no valid answer and the next one flew.
    pub fallbacks: u64,
    /// DMPC steps solved, of which invalid (failed or over budget).
    pub dmpc_solves: u64,
    pub dmpc_invalid: u64,
    /// Longest DMPC step \[s\] (wall clock).
    pub dmpc_max_solve_s: f64,
    /// Changes of reference path (detours planned and left).
    pub reference_changes: u64,
}

/// The outcome of a run.
#[derive(Debug, Clone)]
pub struct RunOutput {
    pub config: RunConfig,
    pub metrics: RunMetrics,
    pub stats: LayerStats,
    /// Frames k = 0..=steps when `keep_frames`, else empty.
    pub frames: Vec<TruthFrame>,
}

/// The intents stamped k − 1 indexed by where they put their UAV at k
/// (`Intent::position_at(k)`), for each UAV's neighbour set.
struct Neighbours<'a> {
    intents: &'a [Intent],
    step: u64,
    positions: Vec<Point2<f64>>,
    grid: Grid,
}

impl<'a> Neighbours<'a> {
    /// `widest_m` is the largest range [`Self::near`] is asked for (the grid's cell).
    fn new(intents: &'a [Intent], step: u64, widest_m: f64) -> Self {
        let positions: Vec<Point2<f64>> = intents.iter().map(|i| i.position_at(step)).collect();
        let grid = Grid::new(positions.iter().copied(), widest_m);
        Self {
            intents,
            step,
            positions,
            grid,
        }
    }

    /// UAV `own_id`'s own intent stamped k − 1 (its own, never through a link): the
    /// intents are the fleet's of the last step, in fleet order, so it is at the UAV's
    /// index (searched for otherwise, as a node would).
    fn own(&self, index: usize, own_id: u32) -> Option<&'a Intent> {
        match self.intents.get(index) {
            Some(i) if i.uav_id == own_id && i.step + 1 == self.step => Some(i),
            _ => own_intent(self.intents, own_id, self.step),
        }
    }

    /// What UAV `own_id` at `own` holds of its neighbours through an imperfect link
    /// (`held`), within `range_m` at k as [`Self::near`] keeps them.
    fn held<'h>(
        &self,
        own_id: u32,
        own: &UavState,
        range_m: f64,
        held: impl Iterator<Item = &'h Intent>,
    ) -> Vec<Intent> {
        let own = own.position();
        held.filter(|i| reads(i, i.position_at(self.step), own_id, own, range_m))
            .cloned()
            .collect()
    }

    /// What UAV `own_id`, the `index`-th of the fleet, at `own` reads of
    /// `/fleet/intent`: its own intent stamped k − 1 ([`own_intent`]) and the others
    /// within `range_m` (or with a non-finite position), in fleet order. By
    /// [`neighbour_range_m`] the intents left out change none of its layers.
    fn near(
        &self,
        index: usize,
        own_id: u32,
        own: &UavState,
        range_m: f64,
        scratch: &mut Vec<usize>,
    ) -> (Option<&'a Intent>, Vec<Intent>) {
        let own_intent = self.own(index, own_id);
        let own = own.position();
        self.grid.candidates(&own, range_m, scratch);
        let others = scratch
            .iter()
            .filter(|&&i| reads(&self.intents[i], self.positions[i], own_id, own, range_m))
            .map(|&i| self.intents[i].clone())
            .collect();
        (own_intent, others)
    }
}

/// Whether UAV `own_id` at `own` reads `intent`, which puts its UAV at `at` at k: a
/// neighbour's within `range_m` (or at a non-finite position).
fn reads(intent: &Intent, at: Point2<f64>, own_id: u32, own: Point2<f64>, range_m: f64) -> bool {
    let distance_m = (at - own).norm();
    intent.uav_id != own_id && (distance_m <= range_m || distance_m.is_nan())
}

/// Every UAV's stack in fleet order, on its scenario path with its parameters,
/// `policy` (when set) replacing each arbiter's.
pub fn stacks(
    scenario: &Scenario,
    params: &FleetParams,
    policy: Option<Policy>,
) -> Result<Vec<UavStack>, hcas_dmpc_controller::DmpcError> {
    scenario
        .spec
        .uavs
        .iter()
        .zip(&scenario.paths)
        .zip(&params.uavs)
        .map(|((u, path), p)| {
            let mut p = p.clone();
            if let Some(policy) = policy {
                p.policy = policy;
            }
            UavStack::new(u.id, path.clone(), p)
        })
        .collect()
}

/// Runs `config.steps` cycles; `progress(k)` is called after each step k.
pub fn run(
    scenario: &Scenario,
    params: &FleetParams,
    config: &RunConfig,
    progress: impl FnMut(u64),
) -> Result<RunOutput, RunError> {
    run_observed(scenario, params, config, progress, &mut NoObserver)
}

/// [`run`], showing every step to `observer` (the results are the same).
pub fn run_observed(
    scenario: &Scenario,
    params: &FleetParams,
    config: &RunConfig,
    mut progress: impl FnMut(u64),
    observer: &mut dyn RunObserver,
) -> Result<RunOutput, RunError> {
    if config.steps > MAX_STEPS {
        return Err(RunError::TooManySteps {
            steps: config.steps,
        });
    }
    if params.uavs.len() != scenario.paths.len() {
        return Err(RunError::FleetMismatch {
            origin: scenario.origin.clone(),
            params: params.uavs.len(),
            scenario: scenario.paths.len(),
        });
    }
    let mut sim = SimStage::new(scenario, &params.sim, config.sensing, config.seed)?;
    let mut stacks = stacks(scenario, params, config.policy)?;
    let mut metrics = MetricsAccumulator::new(
        params.sim.regions.radius_safe_m,
        params.sim.vehicle.period_s,
        scenario.paths.clone(),
    )
    .with_oracle(&params.sim.oracle, params.sim.vehicle);
    let mut stats = LayerStats::default();
    let mut layers = vec![Layer::None; stacks.len()];
    let mut frames = Vec::new();
    let mut intents: Vec<Intent> = Vec::new();
    let mut revisions = vec![0u32; stacks.len()];
    let first = sim.frame(&layers);
    metrics.add(&first);
    if config.keep_frames {
        frames.push(first);
    }
    let ranges_m = neighbour_ranges_m(params);
    let widest_m = ranges_m.iter().copied().fold(0.0, f64::max);
    // A perfect link delivers every intent in every layer's range on the next step:
    // the fleet's intents are read directly.
    let mut links = (!params.sim.comm.is_perfect_within(widest_m)).then(|| {
        Links::new(
            params.sim.comm,
            config.seed,
            stacks.len(),
            params.sim.vehicle.period_s,
        )
    });
    let ids: Vec<u32> = stacks.iter().map(|s| s.id).collect();
    for k in 0..config.steps {
        let observations = sim.observe();
        if let Some(links) = &mut links {
            let positions: Vec<Point2<f64>> =
                observations.iter().map(|o| o.state.position()).collect();
            links.deliver(k, &ids, &positions);
        }
        let neighbours = Neighbours::new(&intents, k, widest_m);
        let outputs: Vec<StackOutputs> = stacks
            .par_iter_mut()
            .zip(&observations)
            .zip(&ranges_m)
            .enumerate()
            .map_init(Vec::new, |near, (i, ((stack, uav), &range_m))| {
                let (own, others) = match &links {
                    None => neighbours.near(i, stack.id, &uav.state, range_m, near),
                    Some(l) => (
                        neighbours.own(i, stack.id),
                        neighbours.held(stack.id, &uav.state, range_m, l.held(i)),
                    ),
                };
                stack.step(&StackInputs {
                    step: k,
                    state: &uav.state,
                    last_heading_rate_rad_s: uav.last_heading_rate_rad_s,
                    detections: &uav.detections,
                    own_intent: own,
                    neighbour_intents: &others,
                })
            })
            .collect();
        let mut commands = Vec::with_capacity(stacks.len());
        let mut next_intents = Vec::with_capacity(stacks.len());
        for (i, out) in outputs.iter().enumerate() {
            let id = stacks[i].id;
            for d in &observations[i].detections {
                metrics.perceived(k, id, d.id);
            }
            for c in out
                .status
                .conflicts
                .iter()
                .filter(|c| c.kind == ObjectKind::Uav)
            {
                metrics.perceived(k, id, c.object_id);
            }
            stats.fallbacks += u64::from(out.decision.fallbacks > 0);
            if out.dmpc.solve_time_s > 0.0 {
                stats.dmpc_solves += 1;
                stats.dmpc_invalid += u64::from(!out.dmpc.valid);
                stats.dmpc_max_solve_s = stats.dmpc_max_solve_s.max(out.dmpc.solve_time_s);
            }
            if out.reference_revision != revisions[i] {
                revisions[i] = out.reference_revision;
                stats.reference_changes += 1;
            }
            commands.push(out.decision.command.heading_rate_rad_s);
            layers[i] = out.decision.command.layer;
            next_intents.push(out.intent.clone());
        }
        let truth = sim.truth();
        let uavs: Vec<UavStep> = observations
            .iter()
            .zip(&outputs)
            .zip(&stacks)
            .map(|((observation, outputs), stack)| UavStep {
                id: stack.id,
                observation,
                outputs,
                reference: stack.reference(),
            })
            .collect();
        observer.on_step(&StepRecord {
            step: k,
            truth: &truth,
            uavs: &uavs,
        });
        if let Some(links) = &mut links {
            links.send(&next_intents);
        }
        intents = next_intents;
        sim.advance(&commands);
        let f = sim.frame(&layers);
        metrics.add(&f);
        if config.keep_frames {
            frames.push(f);
        }
        progress(k);
    }
    observer.on_end(config.steps, &sim.truth(), &sim.observe());
    Ok(RunOutput {
        config: *config,
        metrics: metrics.finish(),
        stats,
        frames,
    })
}
