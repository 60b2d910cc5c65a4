//! Parameters of every node of a run, resolved per node as ROS 2 resolves them:
//! `/sensing_sim` for the world and `/uav<id>/<node>` for each UAV's five nodes.

use std::collections::BTreeSet;

use crate::comm::CommParams;
use hcas_arbiter::Policy;
use hcas_conflict_detector::DetectorParams;
use hcas_core::avoidability::OracleParams;
use hcas_core::kinematics::VehicleParams;
use hcas_core::params::{ParamError, ParamErrorKind, ParamFile, ParamSet, ParamValue};
use hcas_core::perception::PerceptionParams;
use hcas_core::plos::PlosParams;
use hcas_core::regions::RegionParams;
use hcas_dmpc_controller::DmpcParams;
use hcas_path_planner::replan::PlannerParams;
use hcas_reactive_guard::ReactiveParams;
use hcas_sensing_sim::SensingParams;

/// A parameter error of a run.
pub type ParamsError = ParamError;

/// Parameters of the `sensing_sim` node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimParams {
    pub vehicle: VehicleParams,
    pub regions: RegionParams,
    pub sensing: SensingParams,
    /// How the metrics judge each failure's avoidability.
    pub oracle: OracleParams,
    /// The intent link between UAVs of an in-process run.
    pub comm: CommParams,
}

impl SimParams {
    /// Reads the simulator's keys (the vehicle, regions, `sensing.*`, `oracle.*`,
    /// `comm.*`).
    pub fn from_params(p: &ParamSet) -> Result<Self, ParamError> {
        Ok(Self {
            vehicle: VehicleParams::from_params(p)?,
            regions: RegionParams::from_params(p)?,
            sensing: SensingParams::from_params(p)?,
            oracle: OracleParams::from_params(p)?,
            comm: CommParams::from_params(p)?,
        })
    }
}

/// Parameters of one UAV's nodes (each read from that node's own `ParamSet`; the
/// vehicle and regions come from the arbiter's, every node reads the same keys).
#[derive(Debug, Clone, PartialEq)]
pub struct UavParams {
    pub vehicle: VehicleParams,
    pub regions: RegionParams,
    pub perception: PerceptionParams,
    pub plos: PlosParams,
    pub planner: PlannerParams,
    pub detector: DetectorParams,
    pub dmpc: DmpcParams,
    pub reactive: ReactiveParams,
    pub policy: Policy,
}

/// Every node's parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct FleetParams {
    pub sim: SimParams,
    /// How the DDS nodes step, as the simulator reads it.
    pub stepping: SteppingParams,
    /// Indexed like the scenario's `uavs`.
    pub uavs: Vec<UavParams>,
}

/// How the DDS nodes step (`stepping.*`). Every node reads it; the in-process runner
/// is lockstep by construction and checks it only.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteppingParams {
    pub mode: SteppingMode,
    /// Lockstep: an input of step k missing this long is an error; in both modes,
    /// `sensing_sim`'s longest wait at start for the arbiters (and the recorder) \[s\].
    pub timeout_s: f64,
    /// Realtime: the arbiter's deadline after `state` of step k \[s\].
    pub deadline_s: f64,
    /// `stepping.wait_for_recorder`: `sensing_sim` starts step 0 only once the
    /// recorder's handshake topic `/hcas/recording` has a subscriber (`hcas launch`
    /// sets it when it records: its recorder subscribes the handshake once it hears
    /// every topic, so no step is missed), and after the final state it exits only
    /// once the recorder answers on `/hcas/recorded` that it holds every topic up to
    /// that step (at most `timeout_s` later). Other nodes ignore it.
    pub wait_for_recorder: bool,
}

/// `stepping.mode`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SteppingMode {
    /// Each node waits for its inputs stamped k: deterministic, as fast as the machine.
    Lockstep,
    /// The simulator advances every T of wall time; nodes use the newest data.
    Realtime,
}

impl SteppingParams {
    pub fn from_params(p: &ParamSet) -> Result<Self, ParamError> {
        let mode = match p.choice("stepping.mode", &["lockstep", "realtime"])? {
            "lockstep" => SteppingMode::Lockstep,
            _ => SteppingMode::Realtime,
        };
        Ok(Self {
            mode,
            timeout_s: p.positive_at_most("stepping.timeout_s", "s", 3600.0)?,
            deadline_s: p.positive_at_most("stepping.deadline_s", "s", 3600.0)?,
            wait_for_recorder: p.bool("stepping.wait_for_recorder")?,
        })
    }
}

/// Fully qualified name of a UAV's node.
pub fn uav_node(uav_id: u32, node: &str) -> String {
    format!("/uav{uav_id}/{node}")
}

/// Fully qualified name of the world simulator.
pub const SIM_NODE: &str = "/sensing_sim";

/// The `policy` parameter (the arbiter's, also read by path_planner and
/// dmpc_controller: which layers the policy has).
pub fn policy_from_params(p: &ParamSet) -> Result<Policy, ParamError> {
    let name = p.choice("policy", &Policy::NAMES)?;
    Ok(name.parse().expect("NAMES parse"))
}

impl FleetParams {
    /// Resolves and validates every node's parameters from `files` (in order) and
    /// `overrides` (`-p name:=value`, applied to every node, last), then checks that
    /// each key of each file is a parameter of some node its section matches.
    pub fn resolve(
        files: &[ParamFile],
        overrides: &[(String, ParamValue)],
        uav_ids: &[u32],
    ) -> Result<Self, ParamError> {
        let mut read: Vec<(String, BTreeSet<String>)> = Vec::new();
        let node = |fqn: String| {
            let mut p = ParamSet::resolve(files, &fqn);
            for (k, v) in overrides {
                p.set(k, v.clone(), "-p");
            }
            (fqn, p)
        };
        let mut done = |(fqn, p): (String, ParamSet)| read.push((fqn, p.read_keys()));

        let sim_set = node(SIM_NODE.to_string());
        let stepping = SteppingParams::from_params(&sim_set.1)?;
        let sim = SimParams::from_params(&sim_set.1)?;
        done(sim_set);

        let mut uavs = Vec::with_capacity(uav_ids.len());
        for &id in uav_ids {
            let planner = node(uav_node(id, "path_planner"));
            let detector = node(uav_node(id, "conflict_detector"));
            let dmpc = node(uav_node(id, "dmpc_controller"));
            let reactive = node(uav_node(id, "reactive_guard"));
            let arbiter = node(uav_node(id, "arbiter"));
            for (_, p) in [&planner, &detector, &dmpc, &reactive, &arbiter] {
                VehicleParams::from_params(p)?;
                RegionParams::from_params(p)?;
                SteppingParams::from_params(p)?;
            }
            // One policy per UAV: the in-process stack has one (the DDS nodes each
            // read theirs, so a file giving them different ones is refused here).
            for (_, p) in [&dmpc, &reactive] {
                PerceptionParams::from_params(p)?;
            }
            let policy = policy_from_params(&arbiter.1)?;
            for (_, p) in [&planner, &dmpc] {
                if policy_from_params(p)? != policy {
                    return Err(p.invalid_relation(
                        "policy",
                        &format!("the same as {}'s ({})", arbiter.0, policy.name()),
                    ));
                }
            }
            uavs.push(UavParams {
                vehicle: VehicleParams::from_params(&arbiter.1)?,
                regions: RegionParams::from_params(&arbiter.1)?,
                perception: PerceptionParams::from_params(&detector.1)?,
                plos: PlosParams::from_params(&planner.1)?,
                planner: PlannerParams::from_params(&planner.1)?,
                detector: DetectorParams::from_params(&detector.1)?,
                dmpc: DmpcParams::from_params(&dmpc.1)?,
                reactive: ReactiveParams::from_params(&reactive.1)?,
                policy,
            });
            // The DMPC warm-starts from the PLOS roll-out: it reads the tracking gains too.
            PlosParams::from_params(&dmpc.1)?;
            for n in [planner, detector, dmpc, reactive, arbiter] {
                done(n);
            }
        }
        for f in files {
            f.check_known(&read)?;
        }
        let known: BTreeSet<&String> = read.iter().flat_map(|(_, k)| k).collect();
        if let Some((key, _)) = overrides.iter().find(|(k, _)| !known.contains(k)) {
            return Err(ParamErrorKind::Unknown {
                file: "-p".into(),
                section: "(command line)".into(),
                key: key.clone(),
                nodes: "no node has it".into(),
            }
            .into());
        }
        Ok(Self {
            sim,
            stepping,
            uavs,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> ParamFile {
        ParamFile::load(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../params/paper.yaml"
        )))
        .unwrap()
    }

    #[test]
    fn paper_file_resolves_table_2() {
        let p = FleetParams::resolve(&[paper()], &[], &[1, 2]).unwrap();
        assert_eq!(
            p.sim.vehicle,
            VehicleParams {
                speed_m_s: 19.0,
                max_heading_rate_rad_s: 0.6,
                period_s: 0.1
            }
        );
        assert_eq!(p.sim.regions.radius_safe_m, 30.0);
        assert_eq!(p.sim.regions.radius_inner_m, 55.0);
        assert_eq!(p.sim.regions.radius_middle_m, 70.0);
        assert_eq!(p.sim.regions.radius_outer_m, 80.0);
        assert_eq!(p.sim.sensing.probability_middle, 0.85);
        assert_eq!(p.uavs.len(), 2);
        assert_eq!(p.uavs[0].policy, Policy::Hierarchical);
    }

    #[test]
    fn per_uav_sections_and_overrides_apply() {
        let extra = ParamFile::parse(
            "/uav2/path_planner:\n  ros__parameters:\n    plos: {lookahead_m: 50.0}\n/uav1/*:\n  ros__parameters:\n    policy: dmpc_only\n",
            "extra.yaml",
        )
        .unwrap();
        let p = FleetParams::resolve(
            &[paper(), extra],
            &[("uav.speed_m_s".into(), ParamValue::Double(20.0))],
            &[1, 2],
        )
        .unwrap();
        assert_eq!(p.uavs[0].plos.lookahead_m, 38.0);
        assert_eq!(p.uavs[1].plos.lookahead_m, 50.0);
        assert_eq!(p.uavs[0].policy, Policy::DmpcOnly);
        assert_eq!(p.uavs[1].policy, Policy::Hierarchical);
        assert_eq!(p.sim.vehicle.speed_m_s, 20.0);
    }

    #[test]
    fn unknown_keys_are_errors() {
        let typo = ParamFile::parse(
            "/**:\n  ros__parameters:\n    uav: {sped_m_s: 1.0}\n",
            "typo.yaml",
        )
        .unwrap();
        let e = FleetParams::resolve(&[paper(), typo], &[], &[1])
            .unwrap_err()
            .to_string();
        assert!(e.contains("typo.yaml") && e.contains("uav.sped_m_s"), "{e}");
        let e = FleetParams::resolve(&[paper()], &[("nope".into(), ParamValue::Bool(true))], &[1])
            .unwrap_err()
            .to_string();
        assert!(e.contains("nope"), "{e}");
    }
}
