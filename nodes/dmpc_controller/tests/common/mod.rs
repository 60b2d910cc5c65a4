//! Shared set-up of the integration tests: the paper's parameters, straight
//! reference paths, and an in-process fleet that exchanges intents at k − 1.
#![allow(dead_code)] // each test binary uses its own part of this module

use std::path::Path;

use hcas_core::intent::Intent;
use hcas_core::kinematics::{UavState, VehicleParams};
use hcas_core::params::{ParamFile, ParamSet};
use hcas_core::path::ClosedPath;
use hcas_core::plos::{self, PlosParams};
use hcas_core::regions::RegionParams;
use hcas_core::{Layer, ObjectSnapshot};
use hcas_dmpc_controller::{DmpcController, DmpcInputs, DmpcOutput, DmpcParams};
use nalgebra::Point2;

/// Everything `params/paper.yaml` gives the layer.
#[derive(Debug, Clone, Copy)]
pub struct Setup {
    pub dmpc: DmpcParams,
    pub vehicle: VehicleParams,
    pub regions: RegionParams,
    pub plos: PlosParams,
}

impl Setup {
    /// The paper's values. The time budget is raised to 1 s: these tests check
    /// what the controller computes, not how fast a loaded CI machine runs a
    /// debug build (the budget itself is tested on its own).
    pub fn paper() -> Self {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../params/paper.yaml");
        let file = ParamFile::load(&path).unwrap();
        let dmpc_node = ParamSet::resolve(std::slice::from_ref(&file), "/uav1/dmpc_controller");
        let planner = ParamSet::resolve(std::slice::from_ref(&file), "/uav1/path_planner");
        let mut dmpc = DmpcParams::from_params(&dmpc_node).unwrap();
        dmpc.time_budget_s = 1.0;
        Self {
            dmpc,
            vehicle: VehicleParams::from_params(&dmpc_node).unwrap(),
            regions: RegionParams::from_params(&dmpc_node).unwrap(),
            plos: PlosParams::from_params(&planner).unwrap(),
        }
    }

    pub fn controller(&self) -> DmpcController {
        DmpcController::new(self.dmpc, self.vehicle, &self.regions, self.plos).unwrap()
    }
}

/// A circle of `radius_m` about the origin, flown counter-clockwise.
pub fn circle_path(radius_m: f64, spacing_m: f64) -> ClosedPath {
    let v: Vec<_> = (0..3000)
        .map(|i| std::f64::consts::TAU * i as f64 / 3000.0)
        .map(|a| Point2::new(radius_m * a.cos(), radius_m * a.sin()))
        .collect();
    ClosedPath::from_polygon(&v, spacing_m).unwrap()
}

/// One UAV of the in-process fleet.
pub struct Agent {
    pub id: u32,
    pub state: UavState,
    pub path: ClosedPath,
    pub controller: DmpcController,
    pub applied_rad_s: f64,
}

/// What a flight measured.
#[derive(Debug, Clone, Default)]
pub struct Flight {
    /// Smallest centre distance of any UAV pair, sampled `substeps` times per step.
    pub min_separation_m: f64,
    /// Smallest surface distance to an obstacle (∞ without obstacles).
    pub min_obstacle_distance_m: f64,
    pub max_slack_m: f64,
    pub max_abs_input_rad_s: f64,
    pub invalid_outputs: usize,
    pub outputs: usize,
    /// Summed wall-clock time of the DMPC steps, and clarabel's share [s].
    pub solve_time_s: f64,
    pub qp_time_s: f64,
    /// Per UAV, the extreme signed lateral offsets from its path [m] (right < 0).
    pub min_cross_track_m: Vec<f64>,
    pub max_cross_track_m: Vec<f64>,
    /// Per UAV, |cross-track| at the end [m].
    pub final_cross_track_m: Vec<f64>,
}

/// Flies the fleet: step 0 every UAV tracks its path with PLOS and broadcasts
/// that roll-out; from step 1 on every UAV runs the DMPC with the intents of
/// step k − 1 and broadcasts its plan. Static `obstacles` are constraints of
/// every UAV. Distances are sampled `substeps` times per step along the exact
/// RK2 sub-steps (`step_for`).
pub fn fly(
    agents: &mut [Agent],
    obstacles: &[ObjectSnapshot],
    steps: u64,
    substeps: usize,
    setup: &Setup,
) -> Flight {
    let v = setup.vehicle;
    let t = v.period_s;
    let mut flight = Flight {
        min_separation_m: f64::INFINITY,
        min_obstacle_distance_m: f64::INFINITY,
        min_cross_track_m: vec![0.0; agents.len()],
        max_cross_track_m: vec![0.0; agents.len()],
        ..Flight::default()
    };
    let mut intents: Vec<Intent> = Vec::new();
    let mut inputs_now = vec![0.0; agents.len()];
    for k in 0..steps {
        let mut next = Vec::with_capacity(agents.len());
        for (i, a) in agents.iter_mut().enumerate() {
            if k == 0 {
                let track = plos::track(&a.state, &a.path, &setup.plos, &v);
                inputs_now[i] = track.heading_rate_rad_s;
                next.push(Intent {
                    uav_id: a.id,
                    step: k,
                    layer: Layer::Track,
                    dt_s: t,
                    speed_m_s: v.speed_m_s,
                    state: a.state,
                    predicted: track.predicted,
                    controls: track.controls,
                });
                continue;
            }
            let neighbours: Vec<Intent> = intents
                .iter()
                .filter(|n| n.uav_id != a.id)
                .cloned()
                .collect();
            let out: DmpcOutput = a.controller.solve(&DmpcInputs {
                step: k,
                state: a.state,
                applied_input_rad_s: a.applied_rad_s,
                reference: &a.path,
                neighbours: &neighbours,
                obstacles,
            });
            flight.outputs += 1;
            flight.solve_time_s += out.solve_time_s;
            flight.qp_time_s += out.qp_time_s;
            if std::env::var_os("DMPC_TRACE").is_some() {
                println!(
                    "k={k} id={} x=({:.1},{:.1},{:.2}) u={:.3} slack={:.2} scp={} it={} nb={} ob={} status={:?}",
                    a.id, a.state.x, a.state.y, a.state.heading, out.heading_rate_rad_s, out.max_slack_m,
                    out.scp_iterations, out.qp_iterations, out.constrained_neighbours, out.constrained_obstacles, out.status
                );
            }
            if !out.valid {
                flight.invalid_outputs += 1;
            }
            assert!(out
                .controls
                .iter()
                .all(|u| u.is_finite() && u.abs() <= v.max_heading_rate_rad_s));
            assert!(out.predicted.iter().all(UavState::is_finite));
            flight.max_slack_m = flight.max_slack_m.max(out.max_slack_m);
            flight.max_abs_input_rad_s =
                flight.max_abs_input_rad_s.max(out.heading_rate_rad_s.abs());
            inputs_now[i] = out.heading_rate_rad_s;
            next.push(out.intent(a.id, k, a.state, t, v.speed_m_s));
        }
        // Fine sampling over [k, k+1), then the step itself.
        for s in 0..substeps {
            let tau = t * s as f64 / substeps as f64;
            let at: Vec<UavState> = agents
                .iter()
                .zip(&inputs_now)
                .map(|(a, &u)| v.step_for(&a.state, u, tau))
                .collect();
            sample(&at, obstacles, &mut flight);
        }
        for (i, a) in agents.iter_mut().enumerate() {
            a.state = v.step(&a.state, inputs_now[i]);
            a.applied_rad_s = inputs_now[i];
            let e = a.path.project(&a.state.position()).cross_track_m;
            flight.min_cross_track_m[i] = flight.min_cross_track_m[i].min(e);
            flight.max_cross_track_m[i] = flight.max_cross_track_m[i].max(e);
        }
        intents = next;
    }
    let at: Vec<UavState> = agents.iter().map(|a| a.state).collect();
    sample(&at, obstacles, &mut flight);
    flight.final_cross_track_m = agents
        .iter()
        .map(|a| a.path.distance(&a.state.position()))
        .collect();
    flight
}

fn sample(at: &[UavState], obstacles: &[ObjectSnapshot], flight: &mut Flight) {
    for i in 0..at.len() {
        for j in i + 1..at.len() {
            flight.min_separation_m = flight
                .min_separation_m
                .min((at[i].position() - at[j].position()).norm());
        }
        for o in obstacles {
            flight.min_obstacle_distance_m = flight
                .min_obstacle_distance_m
                .min(o.distance_from(&at[i].position()));
        }
    }
}
