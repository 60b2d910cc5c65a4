//! One in-process run of a scenario.

use arbiter::Policy;
use hcas_core::intent::Intent;
use hcas_core::metrics::{MetricsAccumulator, RunMetrics, TruthFrame, UavSample};
use hcas_core::scenario::{Scenario, SensingMode};
use hcas_core::Layer;
use sensing_sim::{PlacementError, SensingModel, World};

use crate::fleet_params::FleetParams;
use crate::stack::{StackInputs, UavStack};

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
    Dmpc(#[from] dmpc_controller::DmpcError),
}

/// What the layers did during a run (not ground truth: runtime statistics).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LayerStats {
    /// Steps on which a selected layer had no valid answer and the next one flew.
    pub fallbacks: u64,
    /// DMPC steps solved, of which invalid (failed or over budget).
    pub dmpc_solves: u64,
    pub dmpc_invalid: u64,
    /// Longest DMPC step [s] (wall clock).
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

fn frame(world: &World, layers: &[Layer]) -> TruthFrame {
    TruthFrame {
        step: world.step(),
        uavs: world
            .uavs()
            .iter()
            .zip(layers)
            .map(|(u, &layer)| UavSample {
                id: u.id,
                state: u.state,
                heading_rate_rad_s: u.last_heading_rate_rad_s,
                layer,
            })
            .collect(),
        obstacles: world.obstacles(),
    }
}

/// Runs `config.steps` cycles; `progress(k)` is called after each step k.
pub fn run(
    scenario: &Scenario,
    params: &FleetParams,
    config: &RunConfig,
    mut progress: impl FnMut(u64),
) -> Result<RunOutput, RunError> {
    if params.uavs.len() != scenario.paths.len() {
        return Err(RunError::FleetMismatch {
            origin: scenario.origin.clone(),
            params: params.uavs.len(),
            scenario: scenario.paths.len(),
        });
    }
    let mut world = World::new(scenario, params.sim.vehicle, config.seed)?;
    let model = SensingModel {
        mode: config.sensing,
        probabilities: params.sim.sensing,
        regions: params.sim.regions,
        seed: config.seed,
    };
    let mut stacks = scenario
        .spec
        .uavs
        .iter()
        .zip(&scenario.paths)
        .zip(&params.uavs)
        .map(|((u, path), p)| {
            let mut p = p.clone();
            if let Some(policy) = config.policy {
                p.policy = policy;
            }
            UavStack::new(u.id, path.clone(), p)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut metrics = MetricsAccumulator::new(
        params.sim.regions.radius_safe_m,
        params.sim.vehicle.period_s,
        scenario.paths.clone(),
    );
    let mut stats = LayerStats::default();
    let mut layers = vec![Layer::None; stacks.len()];
    let mut frames = Vec::new();
    let mut intents: Vec<Intent> = Vec::new();
    let mut revisions = vec![0u32; stacks.len()];
    let first = frame(&world, &layers);
    metrics.add(&first);
    if config.keep_frames {
        frames.push(first);
    }
    for k in 0..config.steps {
        let obstacles = world.obstacles();
        let mut commands = Vec::with_capacity(stacks.len());
        let mut next_intents = Vec::with_capacity(stacks.len());
        for (i, (stack, uav)) in stacks.iter_mut().zip(world.uavs()).enumerate() {
            let detections = model.sense(k, uav.id, &uav.state, &obstacles);
            let out = stack.step(&StackInputs {
                step: k,
                state: &uav.state,
                last_heading_rate_rad_s: uav.last_heading_rate_rad_s,
                detections: &detections,
                intents: &intents,
            });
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
            next_intents.push(out.intent);
        }
        intents = next_intents;
        world.advance(&commands);
        let f = frame(&world, &layers);
        metrics.add(&f);
        if config.keep_frames {
            frames.push(f);
        }
        progress(k);
    }
    Ok(RunOutput {
        config: *config,
        metrics: metrics.finish(),
        stats,
        frames,
    })
}
