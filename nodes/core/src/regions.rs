//! The nested detection regions around a UAV (the paper's eq. for Ω_c):
//!
//! ```text
//! Ω_o: R_m < d ≤ R_o ≤ R_d    outer  → path_planner (priority 3)
//! Ω_m: R_i < d ≤ R_m          middle → dmpc_controller (priority 2)
//! Ω_i: R_s < d ≤ R_i          inner  → reactive_guard (priority 1, highest)
//! d ≤ R_s                     collision (a failure)
//! ```
//!
//! `d` is the surface distance \[m\] from the UAV to the object (centre distance −
//! radius; for a neighbour UAV the centre distance). R_d is the perceptible radius.

use serde::{Deserialize, Serialize};

use crate::params::{ParamError, ParamSet};

/// Region radii \[m\], validated: 0 < R_s < R_i < R_m < R_o ≤ R_d.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RegionParams {
    pub radius_safe_m: f64,
    pub radius_inner_m: f64,
    pub radius_middle_m: f64,
    pub radius_outer_m: f64,
    /// Perceptible radius R_d \[m\]: objects beyond it are never sensed.
    pub radius_detect_m: f64,
}

/// Where an object lies relative to a UAV.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Region {
    /// d ≤ R_s: a collision.
    Collision,
    /// Ω_i: R_s < d ≤ R_i. Message code `Conflict.INNER = 3`.
    Inner,
    /// Ω_m: R_i < d ≤ R_m. Message code `Conflict.MIDDLE = 2`.
    Middle,
    /// Ω_o: R_m < d ≤ R_o. Message code `Conflict.OUTER = 1`.
    Outer,
    /// R_o < d ≤ R_d: perceptible, outside the conflict detection region Ω_c.
    Perceptible,
    /// d > R_d.
    Beyond,
}

impl Region {
    /// Code in `hcas_msgs/msg/Conflict.region` (OUTER = 1, MIDDLE = 2, INNER = 3,
    /// COLLISION = 4); regions outside Ω_c have none.
    pub fn conflict_code(self) -> Option<u8> {
        match self {
            Region::Outer => Some(1),
            Region::Middle => Some(2),
            Region::Inner => Some(3),
            Region::Collision => Some(4),
            Region::Perceptible | Region::Beyond => None,
        }
    }

    /// The region of a `Conflict.region` code (the inverse of [`Region::conflict_code`]).
    pub fn from_conflict_code(code: u8) -> Option<Self> {
        match code {
            1 => Some(Region::Outer),
            2 => Some(Region::Middle),
            3 => Some(Region::Inner),
            4 => Some(Region::Collision),
            _ => None,
        }
    }
}

impl RegionParams {
    pub fn from_params(p: &ParamSet) -> Result<Self, ParamError> {
        let r = Self {
            radius_safe_m: p.positive("regions.radius_safe_m", "m")?,
            radius_inner_m: p.positive("regions.radius_inner_m", "m")?,
            radius_middle_m: p.positive("regions.radius_middle_m", "m")?,
            radius_outer_m: p.positive("regions.radius_outer_m", "m")?,
            radius_detect_m: p.positive("regions.radius_detect_m", "m")?,
        };
        let order = "radii ordered radius_safe_m < radius_inner_m < radius_middle_m < radius_outer_m ≤ radius_detect_m";
        if r.radius_inner_m <= r.radius_safe_m {
            return Err(p.invalid_relation(
                "regions.radius_inner_m",
                &format!("> radius_safe_m ({order})"),
            ));
        }
        if r.radius_middle_m <= r.radius_inner_m {
            return Err(p.invalid_relation(
                "regions.radius_middle_m",
                &format!("> radius_inner_m ({order})"),
            ));
        }
        if r.radius_outer_m <= r.radius_middle_m {
            return Err(p.invalid_relation(
                "regions.radius_outer_m",
                &format!("> radius_middle_m ({order})"),
            ));
        }
        if r.radius_detect_m < r.radius_outer_m {
            return Err(p.invalid_relation(
                "regions.radius_detect_m",
                &format!("≥ radius_outer_m ({order})"),
            ));
        }
        Ok(r)
    }

    /// The region of an object at surface distance `d_m`.
    pub fn classify(&self, d_m: f64) -> Region {
        if d_m <= self.radius_safe_m {
            Region::Collision
        } else if d_m <= self.radius_inner_m {
            Region::Inner
        } else if d_m <= self.radius_middle_m {
            Region::Middle
        } else if d_m <= self.radius_outer_m {
            Region::Outer
        } else if d_m <= self.radius_detect_m {
            Region::Perceptible
        } else {
            Region::Beyond
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::ParamFile;

    fn set(text: &str) -> ParamSet {
        ParamSet::resolve(&[ParamFile::parse(text, "r.yaml").unwrap()], "/uav1/x")
    }

    const PAPER: &str = "/**:\n  ros__parameters:\n    regions: {radius_safe_m: 30.0, radius_inner_m: 55.0, radius_middle_m: 70.0, radius_outer_m: 80.0, radius_detect_m: 100.0}\n";

    #[test]
    fn classifies_band_edges_as_the_paper_does() {
        let r = RegionParams::from_params(&set(PAPER)).unwrap();
        assert_eq!(r.classify(30.0), Region::Collision);
        assert_eq!(r.classify(30.001), Region::Inner);
        assert_eq!(r.classify(55.0), Region::Inner);
        assert_eq!(r.classify(55.1), Region::Middle);
        assert_eq!(r.classify(70.0), Region::Middle);
        assert_eq!(r.classify(80.0), Region::Outer);
        assert_eq!(r.classify(99.0), Region::Perceptible);
        assert_eq!(r.classify(100.5), Region::Beyond);
    }

    #[test]
    fn rejects_unordered_radii() {
        let text = PAPER.replace("radius_inner_m: 55.0", "radius_inner_m: 75.0");
        let e = RegionParams::from_params(&set(&text))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("r.yaml")
                && e.contains("regions.radius_middle_m")
                && e.contains("radius_safe_m <"),
            "{e}"
        );
        let text = PAPER.replace("radius_detect_m: 100.0", "radius_detect_m: 60.0");
        let e = RegionParams::from_params(&set(&text))
            .unwrap_err()
            .to_string();
        assert!(e.contains("regions.radius_detect_m"), "{e}");
    }
}
