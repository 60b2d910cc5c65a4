//! The `sensing_sim` node's step logic: the world and every UAV's sensing.
//!
//! At step k the node publishes, for every UAV, its state and its detections
//! ([`SimStage::observe`]) and the exact objects (`/world/truth`); once every UAV's
//! `cmd` of step k is in, [`SimStage::advance`] flies the fleet to k+1.

use hcas_core::metrics::{TruthFrame, UavSample};
use hcas_core::scenario::{Scenario, SensingMode};
use hcas_core::spatial::Grid;
use hcas_core::{Layer, ObjectSnapshot, UavState};
use hcas_sensing_sim::{PlacementError, SensingModel, World};
use rayon::prelude::*;

use crate::fleet_params::SimParams;

/// What one UAV receives from the simulator at step k.
#[derive(Debug, Clone, PartialEq)]
pub struct UavObservation {
    pub id: u32,
    /// `state`: the pose at k …
    pub state: UavState,
    /// … and the heading rate applied over k−1 → k [rad/s] (0 at k = 0).
    pub last_heading_rate_rad_s: f64,
    /// `detections`: the objects it senses at k (never the other UAVs).
    pub detections: Vec<ObjectSnapshot>,
}

/// The simulated world and its sensing model.
#[derive(Debug, Clone)]
pub struct SimStage {
    world: World,
    model: SensingModel,
}

impl SimStage {
    pub fn new(
        scenario: &Scenario,
        params: &SimParams,
        sensing: SensingMode,
        seed: u64,
    ) -> Result<Self, PlacementError> {
        Ok(Self {
            world: World::new(scenario, params.vehicle, seed)?,
            model: SensingModel {
                mode: sensing,
                probabilities: params.sensing,
                regions: params.regions,
                seed,
            },
        })
    }

    /// The current step k.
    pub fn step(&self) -> u64 {
        self.world.step()
    }

    pub fn world(&self) -> &World {
        &self.world
    }

    /// Every object exactly (`/world/truth` at k).
    pub fn truth(&self) -> Vec<ObjectSnapshot> {
        self.world.obstacles()
    }

    /// Every UAV's state and detections at k, in fleet order. Each UAV's sensor is
    /// offered only the objects a grid finds within R_d + the largest radius of
    /// its position (a superset of those it can see, in world order), the UAVs
    /// sensed in parallel: the detections are those of offering every object.
    pub fn observe(&self) -> Vec<UavObservation> {
        let k = self.world.step();
        let truth = self.world.obstacles();
        let largest_radius_m = truth.iter().map(|o| o.radius_m).fold(0.0, f64::max);
        let reach_m = self.model.range_m() + largest_radius_m;
        let grid = Grid::new(truth.iter().map(|o| o.position), reach_m);
        self.world
            .uavs()
            .par_iter()
            .map_init(Vec::new, |near, u| {
                grid.candidates(&u.state.position(), reach_m, near);
                let offered: Vec<ObjectSnapshot> = near.iter().map(|&i| truth[i]).collect();
                UavObservation {
                    id: u.id,
                    state: u.state,
                    last_heading_rate_rad_s: u.last_heading_rate_rad_s,
                    detections: self.model.sense(k, u.id, &u.state, &offered),
                }
            })
            .collect()
    }

    /// Applies every UAV's heading rate (fleet order) over one period: k → k+1.
    pub fn advance(&mut self, heading_rates_rad_s: &[f64]) {
        self.world.advance(heading_rates_rad_s);
    }

    /// The ground truth of step k for the metrics; `layers[i]` is the layer UAV i
    /// applied over k−1 → k.
    pub fn frame(&self, layers: &[Layer]) -> TruthFrame {
        TruthFrame {
            step: self.world.step(),
            uavs: self
                .world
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
            obstacles: self.world.obstacles(),
        }
    }
}
