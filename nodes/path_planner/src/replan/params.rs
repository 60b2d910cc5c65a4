//! The outer layer's parameters (`path_planner.*`).

use hcas_core::params::{ParamError, ParamSet};

/// Outer-layer parameters (`path_planner.*`), all lengths in metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannerParams {
    /// Blocking test: an obstacle blocks the path when its surface comes within
    /// R_s + this of the path ahead \[m\] (≥ 0).
    pub path_margin_m: f64,
    /// Length of reference path ahead of the UAV checked for blocking \[m\] (> 0).
    pub check_length_m: f64,
    /// A replanned spline keeps surface distance ≥ R_s + this from every known
    /// obstacle \[m\] (> `path_margin_m`, so a fresh detour is never blocked by the
    /// obstacles it goes around).
    pub clearance_margin_m: f64,
    /// Sub-targets lie this far beyond the clearance circle R_s + clearance margin
    /// \[m\] (≥ 0).
    pub subtarget_standoff_m: f64,
    /// Sub-targets (and path waypoints) at a station less than this ahead of the
    /// UAV are dropped \[m\] (≥ 0).
    pub min_subtarget_lead_m: f64,
    /// A sub-target closer than this to the previous waypoint is dropped \[m\] (≥ 0;
    /// V·T at least): close pairs force curvature reversals a cubic cannot make.
    pub min_subtarget_gap_m: f64,
    /// The detour leaves the original path this far (along it) before the first
    /// obstacle's sub-target circle; before that the spline passes through points
    /// of the original path \[m\] (≥ 0).
    pub departure_distance_m: f64,
    /// Arc length of original path from the far end of the last sub-target circle
    /// to the rejoin point \[m\] (> 0).
    pub rejoin_distance_m: f64,
    /// Standoff added per attempt \[m\] (≥ 0).
    pub standoff_step_m: f64,
    /// Per attempt, the departure moves this much earlier and the rejoin point
    /// this much later \[m\] (≥ 0).
    pub stretch_step_m: f64,
    /// Standoffs tried per side (≥ 1).
    pub standoff_attempts: u32,
    /// Stretches tried per standoff (≥ 1).
    pub stretch_attempts: u32,
    /// Parameter step at which the spline is sampled for the checks and for the
    /// polygon the reference is resampled from \[m\] (> 0; a fraction of V·T).
    pub sample_step_m: f64,
    /// After a failed attempt, the next one waits this long unless the blocking
    /// obstacles change \[s\] (> 0).
    pub retry_interval_s: f64,
    /// A detour is abandoned (back to the original path, replanned from where the
    /// UAV is if still blocked) once the UAV is farther than this from its spline
    /// part \[m\] (> 0): another layer has taken it away, and its closed reference
    /// would lead it back to where the detour began.
    pub abandon_distance_m: f64,
}

impl PlannerParams {
    pub fn from_params(p: &ParamSet) -> Result<Self, ParamError> {
        let count = |key: &str| -> Result<u32, ParamError> {
            Ok(p.i64_where(key, "an integer in [1, 100]", |n| (1..=100).contains(&n))? as u32)
        };
        let params = Self {
            path_margin_m: p.non_negative("path_planner.path_margin_m", "m")?,
            check_length_m: p.positive_at_most("path_planner.check_length_m", "m", 100_000.0)?,
            clearance_margin_m: p.non_negative("path_planner.clearance_margin_m", "m")?,
            subtarget_standoff_m: p.non_negative("path_planner.subtarget_standoff_m", "m")?,
            min_subtarget_lead_m: p.non_negative("path_planner.min_subtarget_lead_m", "m")?,
            min_subtarget_gap_m: p.non_negative("path_planner.min_subtarget_gap_m", "m")?,
            departure_distance_m: p.non_negative("path_planner.departure_distance_m", "m")?,
            rejoin_distance_m: p.positive("path_planner.rejoin_distance_m", "m")?,
            standoff_step_m: p.non_negative("path_planner.standoff_step_m", "m")?,
            stretch_step_m: p.non_negative("path_planner.stretch_step_m", "m")?,
            standoff_attempts: count("path_planner.standoff_attempts")?,
            stretch_attempts: count("path_planner.stretch_attempts")?,
            sample_step_m: p.in_range("path_planner.sample_step_m", "m", 0.01, 100.0)?,
            retry_interval_s: p.positive_at_most("path_planner.retry_interval_s", "s", 600.0)?,
            abandon_distance_m: p.positive("path_planner.abandon_distance_m", "m")?,
        };
        if params.clearance_margin_m <= params.path_margin_m {
            return Err(p.invalid_relation(
                "path_planner.clearance_margin_m",
                "> path_planner.path_margin_m (a fresh detour must not count as blocked)",
            ));
        }
        Ok(params)
    }
}

/// The paper's parameters (`params/paper.yaml`), for this module's unit tests.
#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use hcas_core::kinematics::VehicleParams;
    use hcas_core::params::ParamFile;
    use hcas_core::regions::RegionParams;
    use std::path::Path;

    pub(in crate::replan) struct Paper {
        pub(in crate::replan) params: PlannerParams,
        pub(in crate::replan) vehicle: VehicleParams,
        pub(in crate::replan) radius_safe_m: f64,
    }

    pub(in crate::replan) fn paper_set(extra: &str) -> ParamSet {
        let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../params/paper.yaml");
        let mut files = vec![ParamFile::load(&file).unwrap()];
        if !extra.is_empty() {
            files.push(ParamFile::parse(extra, "override.yaml").unwrap());
        }
        ParamSet::resolve(&files, "/uav1/path_planner")
    }

    pub(in crate::replan) fn paper() -> Paper {
        let set = paper_set("");
        Paper {
            params: PlannerParams::from_params(&set).unwrap(),
            vehicle: VehicleParams::from_params(&set).unwrap(),
            radius_safe_m: RegionParams::from_params(&set).unwrap().radius_safe_m,
        }
    }

    #[test]
    fn params_come_from_paper_yaml_and_are_validated() {
        let p = paper().params;
        assert_eq!(p.path_margin_m, 5.0);
        assert_eq!(p.clearance_margin_m, 6.0);
        assert_eq!(p.check_length_m, 200.0);
        assert_eq!((p.standoff_attempts, p.stretch_attempts), (3, 3));
        let bad = "/**:\n  ros__parameters:\n    path_planner: {clearance_margin_m: 5.0}\n";
        let e = PlannerParams::from_params(&paper_set(bad))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("path_planner.clearance_margin_m") && e.contains("override.yaml"),
            "{e}"
        );
        let bad = "/**:\n  ros__parameters:\n    path_planner: {stretch_attempts: 0}\n";
        let e = PlannerParams::from_params(&paper_set(bad))
            .unwrap_err()
            .to_string();
        assert!(e.contains("path_planner.stretch_attempts"), "{e}");
    }
}
