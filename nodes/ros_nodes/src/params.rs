//! Each node's parameters: the same typed parsers the in-process runner uses
//! (`hcas_stack::fleet_params` and the layer crates), plus what a node of a run
//! needs to know, which `hcas launch` passes with `-p`:
//!
//! | key | nodes | meaning |
//! |---|---|---|
//! | `scenario_file` | all | the scenario (fleet, paths, obstacles) |
//! | `uav_id` | the five per-UAV nodes | which UAV of the scenario the node serves |
//! | `seed` | all | the run's seed (the scenario's unless overridden): sensing, and the intent link's losses |
//! | `steps`, `sensing.mode` | sensing_sim | the run (the scenario's values unless overridden) |
//! | `summary_file` | sensing_sim | where to write the run's JSON summary (`""`: none) |
//!
//! Everything else comes from `params/paper.yaml` (or the file given instead).

use std::path::Path;

use hcas_arbiter::Policy;
use hcas_conflict_detector::DetectorParams;
use hcas_core::kinematics::VehicleParams;
use hcas_core::params::{ParamError, ParamSet};
use hcas_core::path::ClosedPath;
use hcas_core::perception::PerceptionParams;
use hcas_core::plos::PlosParams;
use hcas_core::regions::RegionParams;
use hcas_core::scenario::{Scenario, SensingMode, MAX_STEPS};
use hcas_dmpc_controller::DmpcParams;
use hcas_path_planner::replan::PlannerParams;
use hcas_reactive_guard::ReactiveParams;
use hcas_stack::comm::CommParams;
use hcas_stack::fleet_params::{policy_from_params, SimParams, SteppingParams, UavParams};

fn scenario(p: &ParamSet, vehicle: &VehicleParams) -> Result<Scenario, ParamError> {
    let file = p.string_where("scenario_file", "a scenario file path", |s| !s.is_empty())?;
    Scenario::load(Path::new(&file), vehicle)
        .map_err(|e| p.invalid_relation("scenario_file", &format!("a valid scenario ({e})")))
}

/// The run's `seed`.
fn seed(p: &ParamSet) -> Result<u64, ParamError> {
    Ok(p.i64_where("seed", "an integer ≥ 0", |s| s >= 0)? as u64)
}

/// What every per-UAV node knows: its UAV, the fleet, the vehicle, the stepping and
/// the intent link (`comm.*` and the run's `seed`).
#[derive(Debug, Clone)]
pub struct UavCommon {
    pub uav_id: u32,
    /// Every UAV id of the scenario, in scenario order (the order the in-process
    /// runner hands intents to the layers).
    pub fleet: Vec<u32>,
    pub vehicle: VehicleParams,
    pub regions: RegionParams,
    pub stepping: SteppingParams,
    pub comm: CommParams,
    pub seed: u64,
}

impl UavCommon {
    fn from_params(p: &ParamSet) -> Result<Self, ParamError> {
        Self::with_path(p).map(|(c, _)| c)
    }

    /// The common parameters and this UAV's original reference path.
    fn with_path(p: &ParamSet) -> Result<(Self, ClosedPath), ParamError> {
        let vehicle = VehicleParams::from_params(p)?;
        let regions = RegionParams::from_params(p)?;
        let stepping = SteppingParams::from_params(p)?;
        let comm = CommParams::from_params(p)?;
        let seed = seed(p)?;
        let scenario = scenario(p, &vehicle)?;
        let fleet = scenario.uav_ids();
        let id = p.i64_where("uav_id", "an integer ≥ 0", |i| {
            (0..=u32::MAX as i64).contains(&i)
        })? as u32;
        let index = fleet.iter().position(|&u| u == id).ok_or_else(|| {
            p.invalid_relation(
                "uav_id",
                &format!("one of the scenario's UAV ids {fleet:?}"),
            )
        })?;
        let path = scenario.paths[index].clone();
        Ok((
            Self {
                uav_id: id,
                fleet,
                vehicle,
                regions,
                stepping,
                comm,
                seed,
            },
            path,
        ))
    }

    /// UAV `uav_id`'s common parameters in a run of `fleet` with `params`, over the
    /// link `comm` of the run's `seed` (a replay's: the run's fleet, parameter files and
    /// seed, lockstep).
    pub fn of_run(
        uav_id: u32,
        fleet: Vec<u32>,
        params: &UavParams,
        stepping: SteppingParams,
        comm: CommParams,
        seed: u64,
    ) -> Self {
        Self {
            uav_id,
            fleet,
            vehicle: params.vehicle,
            regions: params.regions,
            stepping,
            comm,
            seed,
        }
    }
}

#[derive(Debug, Clone)]
pub struct SimNodeParams {
    pub sim: SimParams,
    pub stepping: SteppingParams,
    pub scenario: Scenario,
    pub seed: u64,
    pub steps: u64,
    pub sensing: SensingMode,
    pub summary_file: Option<String>,
}

impl SimNodeParams {
    pub fn from_params(p: &ParamSet) -> Result<Self, ParamError> {
        let sim = SimParams::from_params(p)?;
        let stepping = SteppingParams::from_params(p)?;
        let scenario = scenario(p, &sim.vehicle)?;
        let seed = seed(p)?;
        let steps = p.i64_where("steps", &format!("an integer in [1, {MAX_STEPS}]"), |s| {
            u64::try_from(s).is_ok_and(|s| (1..=MAX_STEPS).contains(&s))
        })? as u64;
        let sensing = p
            .choice("sensing.mode", &SensingMode::NAMES)?
            .parse()
            .expect("NAMES parse");
        let summary = p.string_where("summary_file", "a file path or \"\"", |_| true)?;
        Ok(Self {
            sim,
            stepping,
            scenario,
            seed,
            steps,
            sensing,
            summary_file: (!summary.is_empty()).then_some(summary),
        })
    }
}

#[derive(Debug, Clone)]
pub struct PlannerNodeParams {
    pub common: UavCommon,
    /// This UAV's original reference path.
    pub path: ClosedPath,
    pub plos: PlosParams,
    pub planner: PlannerParams,
    pub policy: Policy,
}

impl PlannerNodeParams {
    pub fn from_params(p: &ParamSet) -> Result<Self, ParamError> {
        let (common, path) = UavCommon::with_path(p)?;
        Ok(Self {
            common,
            path,
            plos: PlosParams::from_params(p)?,
            planner: PlannerParams::from_params(p)?,
            policy: policy_from_params(p)?,
        })
    }

    pub fn of_run(common: UavCommon, path: ClosedPath, u: &UavParams) -> Self {
        Self {
            common,
            path,
            plos: u.plos,
            planner: u.planner,
            policy: u.policy,
        }
    }
}

#[derive(Debug, Clone)]
pub struct DetectorNodeParams {
    pub common: UavCommon,
    pub detector: DetectorParams,
    pub perception: PerceptionParams,
}

impl DetectorNodeParams {
    pub fn from_params(p: &ParamSet) -> Result<Self, ParamError> {
        Ok(Self {
            common: UavCommon::from_params(p)?,
            detector: DetectorParams::from_params(p)?,
            perception: PerceptionParams::from_params(p)?,
        })
    }

    pub fn of_run(common: UavCommon, u: &UavParams) -> Self {
        Self {
            common,
            detector: u.detector,
            perception: u.perception,
        }
    }
}

#[derive(Debug, Clone)]
pub struct DmpcNodeParams {
    pub common: UavCommon,
    pub dmpc: DmpcParams,
    pub plos: PlosParams,
    pub policy: Policy,
    pub perception: PerceptionParams,
}

impl DmpcNodeParams {
    pub fn from_params(p: &ParamSet) -> Result<Self, ParamError> {
        Ok(Self {
            common: UavCommon::from_params(p)?,
            dmpc: DmpcParams::from_params(p)?,
            perception: PerceptionParams::from_params(p)?,
            plos: PlosParams::from_params(p)?,
            policy: policy_from_params(p)?,
        })
    }

    pub fn of_run(common: UavCommon, u: &UavParams) -> Self {
        Self {
            common,
            dmpc: u.dmpc,
            plos: u.plos,
            policy: u.policy,
            perception: u.perception,
        }
    }
}

#[derive(Debug, Clone)]
pub struct ReactiveNodeParams {
    pub common: UavCommon,
    pub reactive: ReactiveParams,
    pub perception: PerceptionParams,
}

impl ReactiveNodeParams {
    pub fn from_params(p: &ParamSet) -> Result<Self, ParamError> {
        Ok(Self {
            common: UavCommon::from_params(p)?,
            reactive: ReactiveParams::from_params(p)?,
            perception: PerceptionParams::from_params(p)?,
        })
    }

    pub fn of_run(common: UavCommon, u: &UavParams) -> Self {
        Self {
            common,
            reactive: u.reactive,
            perception: u.perception,
        }
    }
}

#[derive(Debug, Clone)]
pub struct ArbiterNodeParams {
    pub common: UavCommon,
    pub policy: Policy,
}

impl ArbiterNodeParams {
    pub fn from_params(p: &ParamSet) -> Result<Self, ParamError> {
        Ok(Self {
            common: UavCommon::from_params(p)?,
            policy: policy_from_params(p)?,
        })
    }

    pub fn of_run(common: UavCommon, u: &UavParams) -> Self {
        Self {
            common,
            policy: u.policy,
        }
    }
}

macro_rules! uav_node_params {
    ($($t:ty),*) => {
        $(impl crate::host::UavNodeParams for $t {
            fn common(&self) -> &UavCommon {
                &self.common
            }
        })*
    };
}
uav_node_params!(
    PlannerNodeParams,
    DetectorNodeParams,
    DmpcNodeParams,
    ReactiveNodeParams,
    ArbiterNodeParams
);
