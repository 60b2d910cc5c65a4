//! The controller's parameters (section `/**/dmpc_controller`, keys `dmpc.*` of
//! `params/paper.yaml`, the single source of their values).

use std::f64::consts::FRAC_PI_2;

use hcas_core::params::{ParamError, ParamSet};

/// Tuning of the DMPC layer. Units are in the names; the crate documentation
/// explains where each one enters the problem.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DmpcParams {
    /// N: prediction horizon in steps of the control period T (≥ 2).
    pub horizon_steps: usize,
    /// Most QPs (SCP iterations) solved per control step (≥ 1).
    pub scp_iterations: usize,
    /// SCP stops early once the largest input change between two iterates is
    /// below this [rad/s] (≥ 0; 0 always runs `scp_iterations`).
    pub scp_tolerance_rad_s: f64,
    /// τ_w: objects whose predicted conflict lies further ahead than this get no
    /// half-plane this step \[s\] (> 0, ≤ N·T).
    pub warning_time_s: f64,
    /// Neighbour half-planes keep R_s + this margin between centres, so the slack
    /// that softens them stays outside R_s \[m\] (≥ 0).
    pub separation_margin_m: f64,
    /// Static-obstacle half-planes keep R_s + this from the surface \[m\] (≥ 0). It
    /// may exceed the path planner's clearance margin: the side-keeping tilt
    /// (`static_normal_rotation_rad`) then widens a detour instead of crossing it.
    pub static_separation_margin_m: f64,
    /// Dynamic-obstacle half-planes keep R_s + this from the surface \[m\] (≥ 0):
    /// larger than the neighbours', a sensed object's constant-velocity
    /// prediction being less certain than a neighbour's communicated plan.
    pub dynamic_separation_margin_m: f64,
    /// Counter-clockwise rotation of every neighbour half-plane normal \[rad\]
    /// (|θ| < π/2): positive makes both UAVs of a head-on pair turn right.
    pub neighbour_normal_rotation_rad: f64,
    /// Most rotation of a neighbour's normal when it converges from ahead on the
    /// right: the UAV gives way, passing behind it \[rad\] (≥ the base rotation, < π/2).
    pub neighbour_give_way_rotation_max_rad: f64,
    /// The rotation of dynamic-obstacle half-plane normals \[rad\] (|θ| < π/2).
    pub obstacle_normal_rotation_rad: f64,
    /// The size of the rotation of static-obstacle half-plane normals \[rad\]
    /// (|θ| < π/2), towards the side of the building the nominal passes on (the
    /// right when it heads for the centre): a UAV on a detour keeps the detour's
    /// side instead of being turned across the building.
    pub static_normal_rotation_rad: f64,
    /// Neighbour slots of the fixed QP structure: the closest this many
    /// neighbours get half-planes.
    pub max_neighbours: usize,
    /// Obstacle slots of the fixed QP structure.
    pub max_obstacles: usize,
    /// Weight of the squared position error to the reference [1/m²] (> 0).
    pub position_weight_per_m2: f64,
    /// Weight of the squared heading error to the reference [1/rad²] (≥ 0).
    pub heading_weight_per_rad2: f64,
    /// Factor on the stage weights at the last horizon step (Q_f = factor·Q, ≥ 0).
    pub terminal_weight_factor: f64,
    /// Weight of (u − u_ref)², u_ref the reference path's own heading rate
    /// [s²/rad²] (≥ 0).
    pub input_weight_s2_per_rad2: f64,
    /// Weight of (u_j − u_{j−1})² [s²/rad²] (≥ 0).
    pub input_rate_weight_s2_per_rad2: f64,
    /// Weight of each squared half-plane slack [1/m²] (> 0).
    pub slack_weight_per_m2: f64,
    /// Wall-clock budget of one control step \[s\] (> 0): a step that takes longer
    /// returns `valid = false`.
    pub time_budget_s: f64,
}

impl DmpcParams {
    /// Reads the `dmpc.*` keys.
    pub fn from_params(p: &ParamSet) -> Result<Self, ParamError> {
        let count = |key: &str, expected: &str, min: i64, max: i64| -> Result<usize, ParamError> {
            Ok(p.i64_where(key, expected, |v| (min..=max).contains(&v))? as usize)
        };
        let rotation = |key: &str| {
            p.f64_where(key, "a double in (−π/2, π/2) [rad]", |x| {
                x.abs() < FRAC_PI_2
            })
        };
        let params = Self {
            horizon_steps: count(
                "dmpc.horizon_steps",
                "an integer in [2, 400] [steps]",
                2,
                400,
            )?,
            scp_iterations: count("dmpc.scp_iterations", "an integer in [1, 20]", 1, 20)?,
            scp_tolerance_rad_s: p.non_negative("dmpc.scp_tolerance_rad_s", "rad/s")?,
            warning_time_s: p.positive("dmpc.warning_time_s", "s")?,
            separation_margin_m: p.non_negative("dmpc.separation_margin_m", "m")?,
            static_separation_margin_m: p.non_negative("dmpc.static_separation_margin_m", "m")?,
            dynamic_separation_margin_m: p.non_negative("dmpc.dynamic_separation_margin_m", "m")?,
            neighbour_normal_rotation_rad: rotation("dmpc.neighbour_normal_rotation_rad")?,
            neighbour_give_way_rotation_max_rad: rotation(
                "dmpc.neighbour_give_way_rotation_max_rad",
            )?,
            obstacle_normal_rotation_rad: rotation("dmpc.obstacle_normal_rotation_rad")?,
            static_normal_rotation_rad: rotation("dmpc.static_normal_rotation_rad")?,
            max_neighbours: count("dmpc.max_neighbours", "an integer in [0, 64]", 0, 64)?,
            max_obstacles: count("dmpc.max_obstacles", "an integer in [0, 64]", 0, 64)?,
            position_weight_per_m2: p.positive("dmpc.position_weight_per_m2", "1/m²")?,
            heading_weight_per_rad2: p.non_negative("dmpc.heading_weight_per_rad2", "1/rad²")?,
            terminal_weight_factor: p.non_negative("dmpc.terminal_weight_factor", "1")?,
            input_weight_s2_per_rad2: p.non_negative("dmpc.input_weight_s2_per_rad2", "s²/rad²")?,
            input_rate_weight_s2_per_rad2: p
                .non_negative("dmpc.input_rate_weight_s2_per_rad2", "s²/rad²")?,
            slack_weight_per_m2: p.positive("dmpc.slack_weight_per_m2", "1/m²")?,
            time_budget_s: p.positive("dmpc.time_budget_s", "s")?,
        };
        if params.neighbour_give_way_rotation_max_rad < params.neighbour_normal_rotation_rad {
            return Err(p.invalid_relation(
                "dmpc.neighbour_give_way_rotation_max_rad",
                "≥ dmpc.neighbour_normal_rotation_rad [rad]",
            ));
        }
        Ok(params)
    }

    /// Half-plane slots per horizon step (neighbours first, then obstacles).
    pub fn slots(&self) -> usize {
        self.max_neighbours + self.max_obstacles
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hcas_core::params::ParamFile;
    use std::path::Path;

    fn paper_file() -> ParamFile {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../params/paper.yaml");
        ParamFile::load(&path).unwrap()
    }

    #[test]
    fn reads_the_paper_file() {
        let p = ParamSet::resolve(&[paper_file()], "/uav1/dmpc_controller");
        let d = DmpcParams::from_params(&p).unwrap();
        assert!(d.horizon_steps >= 2 && d.scp_iterations >= 1);
        assert!(d.slots() >= 1);
        // Every dmpc.* key of the file is read.
        let read = p.read_keys();
        for (key, _) in p.iter().filter(|(k, _)| k.starts_with("dmpc.")) {
            assert!(read.contains(key), "{key} is in the file but not read");
        }
    }

    #[test]
    fn bad_values_name_the_file_and_key() {
        let mut p = ParamSet::resolve(&[paper_file()], "/uav1/dmpc_controller");
        p.set(
            "dmpc.neighbour_normal_rotation_rad",
            hcas_core::params::ParamValue::Double(2.0),
            "-p",
        );
        let e = DmpcParams::from_params(&p).unwrap_err().to_string();
        assert!(
            e.contains("-p") && e.contains("dmpc.neighbour_normal_rotation_rad"),
            "{e}"
        );
        p.set(
            "dmpc.horizon_steps",
            hcas_core::params::ParamValue::Double(20.0),
            "-p",
        );
        let e = DmpcParams::from_params(&p).unwrap_err().to_string();
        assert!(
            e.contains("dmpc.horizon_steps") && e.contains("integer"),
            "{e}"
        );
        let p = ParamSet::resolve(&[paper_file()], "/uav1/arbiter");
        let e = DmpcParams::from_params(&p).unwrap_err().to_string();
        assert!(e.contains("missing") && e.contains("paper.yaml"), "{e}");
    }
}
