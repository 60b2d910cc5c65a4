//! Parameters of every node of a run, resolved per node as ROS 2 resolves them:
//! `/sensing_sim` for the world, `/uav<id>/path_planner` for each UAV's tracker.

use std::collections::BTreeSet;

use hcas_core::kinematics::VehicleParams;
use hcas_core::params::{ParamError, ParamErrorKind, ParamFile, ParamSet, ParamValue};
use hcas_core::regions::RegionParams;
use path_planner::PlosParams;
use sensing_sim::SensingParams;

/// A parameter error of a run.
pub type ParamsError = ParamError;

/// Parameters of the `sensing_sim` node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimParams {
    pub vehicle: VehicleParams,
    pub regions: RegionParams,
    pub sensing: SensingParams,
}

/// Parameters of one UAV's nodes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UavParams {
    pub vehicle: VehicleParams,
    pub regions: RegionParams,
    pub plos: PlosParams,
}

/// Every node's parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct FleetParams {
    pub sim: SimParams,
    /// Indexed like the scenario's `uavs`.
    pub uavs: Vec<UavParams>,
}

/// Fully qualified name of a UAV's node.
pub fn uav_node(uav_id: u32, node: &str) -> String {
    format!("/uav{uav_id}/{node}")
}

/// Fully qualified name of the world simulator.
pub const SIM_NODE: &str = "/sensing_sim";

impl FleetParams {
    /// Resolves and validates every node's parameters from `files` (in order) and
    /// `overrides` (`-p name:=value`, applied to every node, last), then checks that
    /// each key of each file is a parameter of some node its section matches.
    pub fn resolve(
        files: &[ParamFile],
        overrides: &[(String, ParamValue)],
        uav_ids: &[u32],
    ) -> Result<Self, ParamError> {
        let set = |fqn: &str| {
            let mut p = ParamSet::resolve(files, fqn);
            for (k, v) in overrides {
                p.set(k, v.clone(), "-p");
            }
            p
        };
        let mut read: Vec<(String, BTreeSet<String>)> = Vec::new();

        let sim_set = set(SIM_NODE);
        let sim = SimParams {
            vehicle: VehicleParams::from_params(&sim_set)?,
            regions: RegionParams::from_params(&sim_set)?,
            sensing: SensingParams::from_params(&sim_set)?,
        };
        read.push((SIM_NODE.to_string(), sim_set.read_keys()));

        let mut uavs = Vec::with_capacity(uav_ids.len());
        for &id in uav_ids {
            let fqn = uav_node(id, "path_planner");
            let p = set(&fqn);
            uavs.push(UavParams {
                vehicle: VehicleParams::from_params(&p)?,
                regions: RegionParams::from_params(&p)?,
                plos: PlosParams::from_params(&p)?,
            });
            read.push((fqn, p.read_keys()));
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
        Ok(Self { sim, uavs })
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
    }

    #[test]
    fn per_uav_sections_and_overrides_apply() {
        let extra = ParamFile::parse(
            "/uav2/path_planner:\n  ros__parameters:\n    plos: {lookahead_m: 50.0}\n",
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
