//! One in-process run of a scenario.

use hcas_core::metrics::{MetricsAccumulator, RunMetrics, TruthFrame, UavSample};
use hcas_core::scenario::{Scenario, SensingMode};
use hcas_core::Layer;
use sensing_sim::world::SimUav;
use sensing_sim::{PlacementError, World};

use crate::fleet_params::FleetParams;
use crate::policy::Policy;

/// What to run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunConfig {
    pub policy: Policy,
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
}

/// The outcome of a run.
#[derive(Debug, Clone)]
pub struct RunOutput {
    pub config: RunConfig,
    pub metrics: RunMetrics,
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
            .map(|(u, &layer): (&SimUav, &Layer)| UavSample {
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
    let mut metrics = MetricsAccumulator::new(
        params.sim.regions.radius_safe_m,
        params.sim.vehicle.period_s,
        scenario.paths.clone(),
    );
    let mut layers = vec![Layer::None; scenario.paths.len()];
    let mut frames = Vec::new();
    let first = frame(&world, &layers);
    metrics.add(&first);
    if config.keep_frames {
        frames.push(first);
    }
    for k in 0..config.steps {
        let mut commands = Vec::with_capacity(layers.len());
        for (i, uav) in world.uavs().iter().enumerate() {
            let p = &params.uavs[i];
            let (u, layer) = match config.policy {
                Policy::TrackOnly => (
                    path_planner::plos::heading_rate(
                        &uav.state,
                        &scenario.paths[i],
                        &p.plos,
                        &p.vehicle,
                    ),
                    Layer::Track,
                ),
            };
            commands.push(u);
            layers[i] = layer;
        }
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
        frames,
    })
}
