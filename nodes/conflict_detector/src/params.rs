//! The detector's parameters (`conflict_detector.*`).

use hcas_core::params::{ParamError, ParamSet};
use hcas_core::regions::RegionParams;

/// Detector parameters (`conflict_detector.*`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectorParams {
    /// R_i of the method: the detector's Ω_i is R_s < d ≤ this, Ω_m this < d ≤ R_m
    /// \[m\] (in (R_s, R_m]). It replaces `regions.radius_inner_m` (the paper's
    /// 55 m) for the layers only: the sensing model's probability bands, and the
    /// circles drawn, stay on `regions`.
    pub inner_radius_m: f64,
    /// A neighbour UAV beyond `inner_radius_m` but within this range whose plan in
    /// force is predicted to fail (below R_s + `plan_margin_m`) is an Ω_i conflict
    /// \[m\] (≥ `inner_radius_m`; equal: off). See the crate doc.
    pub neighbour_inner_radius_m: f64,
    /// τ_w: how far ahead a collision makes a conflict \[s\] (> 0).
    pub warning_time_s: f64,
    /// Predicted separation below R_s + this is a conflict \[m\] (≥ 0).
    pub conflict_margin_m: f64,
    /// For Ω_i, judged on the plan being flown: a predicted separation below
    /// R_s + this is a conflict \[m\] (≥ 0; keep it below the middle layer's own
    /// margin, or a plan that keeps clear by that margin counts as failing).
    pub plan_margin_m: f64,
    /// Tracking-error margin of the path-blocking test \[m\] (≥ 0).
    pub path_margin_m: f64,
    /// Length of reference path ahead checked for blocking static obstacles \[m\] (> 0).
    pub path_check_length_m: f64,
    /// Moving objects (neighbours, dynamic obstacles) beyond R_o but within this
    /// range are reported as Ω_o conflicts when predicted to conflict \[m\] (≥ 0;
    /// ≤ R_o: off). See the crate doc.
    pub early_range_m: f64,
    /// A resolution is in force when the plan being flown departs from the tracking
    /// roll-out by more than this anywhere within τ_w \[m\] (> 0).
    pub resolution_deviation_m: f64,
    /// While a resolution is in force, a conflict is released only once resuming
    /// tracking keeps R_s + `conflict_margin_m` + this \[m\] (≥ 0): hysteresis, so
    /// the layers do not alternate step by step at the boundary.
    pub release_margin_m: f64,
    /// Added to `release_margin_m` for a neighbour UAV closing on this one \[m\] (≥ 0).
    pub neighbour_release_margin_m: f64,
}

impl DetectorParams {
    pub fn from_params(p: &ParamSet) -> Result<Self, ParamError> {
        let regions = RegionParams::from_params(p)?;
        let inner_radius_m = p.positive("conflict_detector.inner_radius_m", "m")?;
        if inner_radius_m <= regions.radius_safe_m || inner_radius_m > regions.radius_middle_m {
            return Err(p.invalid_relation(
                "conflict_detector.inner_radius_m",
                &format!(
                    "in (regions.radius_safe_m, regions.radius_middle_m] = ({}, {}] [m]",
                    regions.radius_safe_m, regions.radius_middle_m
                ),
            ));
        }
        let neighbour_inner_radius_m =
            p.positive("conflict_detector.neighbour_inner_radius_m", "m")?;
        if neighbour_inner_radius_m < inner_radius_m {
            return Err(p.invalid_relation(
                "conflict_detector.neighbour_inner_radius_m",
                &format!("≥ conflict_detector.inner_radius_m = {inner_radius_m} [m]"),
            ));
        }
        Ok(Self {
            inner_radius_m,
            neighbour_inner_radius_m,
            warning_time_s: p.positive_at_most("conflict_detector.warning_time_s", "s", 600.0)?,
            conflict_margin_m: p.non_negative("conflict_detector.conflict_margin_m", "m")?,
            plan_margin_m: p.non_negative("conflict_detector.plan_margin_m", "m")?,
            path_margin_m: p.non_negative("conflict_detector.path_margin_m", "m")?,
            path_check_length_m: p.positive_at_most(
                "conflict_detector.path_check_length_m",
                "m",
                100_000.0,
            )?,
            early_range_m: p.non_negative("conflict_detector.early_range_m", "m")?,
            resolution_deviation_m: p.positive("conflict_detector.resolution_deviation_m", "m")?,
            release_margin_m: p.non_negative("conflict_detector.release_margin_m", "m")?,
            neighbour_release_margin_m: p
                .non_negative("conflict_detector.neighbour_release_margin_m", "m")?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_inner_radius_outside_the_safe_and_middle_radii_is_refused() {
        use hcas_core::params::{ParamFile, ParamValue};
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../params/paper.yaml");
        let file = ParamFile::load(&path).unwrap();
        let mut p = ParamSet::resolve(&[file], "/uav1/conflict_detector");
        assert!(DetectorParams::from_params(&p).is_ok());
        for bad in [30.0, 70.5] {
            p.set(
                "conflict_detector.inner_radius_m",
                ParamValue::Double(bad),
                "-p",
            );
            let e = DetectorParams::from_params(&p).unwrap_err().to_string();
            assert!(
                e.contains("conflict_detector.inner_radius_m") && e.contains("(30, 70]"),
                "{e}"
            );
        }
        p.set(
            "conflict_detector.inner_radius_m",
            ParamValue::Double(70.0),
            "-p",
        );
        assert_eq!(
            DetectorParams::from_params(&p).unwrap().inner_radius_m,
            70.0
        );
        p.set(
            "conflict_detector.neighbour_inner_radius_m",
            ParamValue::Double(69.0),
            "-p",
        );
        let e = DetectorParams::from_params(&p).unwrap_err().to_string();
        assert!(
            e.contains("conflict_detector.neighbour_inner_radius_m")
                && e.contains("≥ conflict_detector.inner_radius_m = 70"),
            "{e}"
        );
    }
}
