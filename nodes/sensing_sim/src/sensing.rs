//! The two sensing models of the paper.
//!
//! - Deterministic: every obstacle whose surface distance is ≤ R_d is seen.
//! - Probabilistic: each cycle an obstacle is seen with a probability set by its
//!   region: `probability_outer` (0.70) in Ω_o, `probability_middle` (0.85) in Ω_m,
//!   `probability_inner` (1.0) in Ω_i and inside R_s. The band R_o < d ≤ R_d,
//!   which the paper leaves open, uses `probability_outer`.
//!
//! A detection reports the object's true position, velocity and radius.

use hcas_core::params::{ParamError, ParamSet};
use hcas_core::regions::{Region, RegionParams};
use hcas_core::scenario::SensingMode;
use hcas_core::{ObjectSnapshot, UavState};

use crate::random;

/// Detection probabilities per region (parameters `sensing.probability_*`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensingParams {
    pub probability_outer: f64,
    pub probability_middle: f64,
    pub probability_inner: f64,
}

impl SensingParams {
    pub fn from_params(p: &ParamSet) -> Result<Self, ParamError> {
        Ok(Self {
            probability_outer: p.probability("sensing.probability_outer")?,
            probability_middle: p.probability("sensing.probability_middle")?,
            probability_inner: p.probability("sensing.probability_inner")?,
        })
    }
}

/// A sensing model: the mode, its probabilities and the region radii.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensingModel {
    pub mode: SensingMode,
    pub probabilities: SensingParams,
    pub regions: RegionParams,
    /// Seed of the run; detection draws are keyed by (seed, step, UAV, object).
    pub seed: u64,
}

impl SensingModel {
    /// Probability that an object at surface distance `d_m` is seen in one cycle.
    pub fn probability(&self, d_m: f64) -> f64 {
        let region = self.regions.classify(d_m);
        if region == Region::Beyond {
            return 0.0;
        }
        match self.mode {
            SensingMode::Deterministic => 1.0,
            SensingMode::Probabilistic => match region {
                Region::Collision | Region::Inner => self.probabilities.probability_inner,
                Region::Middle => self.probabilities.probability_middle,
                Region::Outer | Region::Perceptible => self.probabilities.probability_outer,
                Region::Beyond => 0.0,
            },
        }
    }

    /// The surface distance beyond which nothing is seen \[m\]: R_d.
    pub fn range_m(&self) -> f64 {
        self.regions.radius_detect_m
    }

    /// Whether `object` is seen at `step` by UAV `uav_id` at `uav`.
    pub fn detects(&self, step: u64, uav_id: u32, uav: &UavState, object: &ObjectSnapshot) -> bool {
        let p = self.probability(object.distance_from(&uav.position()));
        p >= 1.0
            || (p > 0.0
                && random::uniform(&[
                    self.seed,
                    random::SENSING,
                    step,
                    uav_id as u64,
                    object.id as u64,
                ]) < p)
    }

    /// The objects of `objects` seen at `step` by UAV `uav_id` at `uav`.
    pub fn sense(
        &self,
        step: u64,
        uav_id: u32,
        uav: &UavState,
        objects: &[ObjectSnapshot],
    ) -> Vec<ObjectSnapshot> {
        objects
            .iter()
            .filter(|o| self.detects(step, uav_id, uav, o))
            .copied()
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hcas_core::ObjectKind;
    use nalgebra::{Point2, Vector2};

    fn model(mode: SensingMode, seed: u64) -> SensingModel {
        SensingModel {
            mode,
            probabilities: SensingParams {
                probability_outer: 0.70,
                probability_middle: 0.85,
                probability_inner: 1.0,
            },
            regions: RegionParams {
                radius_safe_m: 30.0,
                radius_inner_m: 55.0,
                radius_middle_m: 70.0,
                radius_outer_m: 80.0,
                radius_detect_m: 100.0,
            },
            seed,
        }
    }

    fn object_at(id: u32, d: f64) -> ObjectSnapshot {
        ObjectSnapshot {
            id,
            kind: ObjectKind::Dynamic,
            position: Point2::new(d + 2.0, 0.0),
            velocity: Vector2::zeros(),
            radius_m: 2.0,
        }
    }

    fn rate(m: &SensingModel, d: f64) -> f64 {
        let uav = UavState::new(0.0, 0.0, 0.0);
        let o = object_at(7, d);
        (0..10_000u64)
            .filter(|&k| m.detects(k, 1, &uav, &o))
            .count() as f64
            / 10_000.0
    }

    #[test]
    fn probabilistic_rates_match_the_paper_within_two_percent() {
        let m = model(SensingMode::Probabilistic, 42);
        for (d, p) in [(75.0, 0.70), (62.0, 0.85), (40.0, 1.0), (90.0, 0.70)] {
            let r = rate(&m, d);
            assert!((r - p).abs() <= 0.02, "d = {d}: rate {r}, expected {p}");
        }
        assert_eq!(rate(&m, 120.0), 0.0);
    }

    #[test]
    fn deterministic_sees_everything_within_detect_radius() {
        let m = model(SensingMode::Deterministic, 1);
        assert_eq!(rate(&m, 99.0), 1.0);
        assert_eq!(rate(&m, 75.0), 1.0);
        assert_eq!(rate(&m, 100.5), 0.0);
    }

    #[test]
    fn same_seed_same_detections_other_seed_other_detections() {
        let uav = UavState::new(0.0, 0.0, 0.0);
        let objects: Vec<_> = (0..50)
            .map(|i| object_at(i, 60.0 + (i % 20) as f64))
            .collect();
        let a: Vec<_> = (0..200)
            .map(|k| {
                model(SensingMode::Probabilistic, 5)
                    .sense(k, 2, &uav, &objects)
                    .len()
            })
            .collect();
        let b: Vec<_> = (0..200)
            .map(|k| {
                model(SensingMode::Probabilistic, 5)
                    .sense(k, 2, &uav, &objects)
                    .len()
            })
            .collect();
        let c: Vec<_> = (0..200)
            .map(|k| {
                model(SensingMode::Probabilistic, 6)
                    .sense(k, 2, &uav, &objects)
                    .len()
            })
            .collect();
        assert_eq!(a, b);
        assert_ne!(a, c);
    }
}
