//! What a UAV's layers act on from its sensor: the detections of the step, plus the
//! objects it saw a moment ago and has missed since.
//!
//! The probabilistic sensor misses an object now and then (p = 0.70 in Ω_o, 0.85 in
//! Ω_m): a layer that forgot it at once would drop its conflict for that cycle and
//! the arbiter would hand the UAV to another layer and back. So each layer keeps a
//! [`DetectionMemory`]: an object last seen at most `perception.coast_time_s` ago is
//! kept, a dynamic one moved on at its last velocity (constant-velocity coasting),
//! a static one where it was. Every layer of a UAV gets the same detections, so
//! their memories agree.

use std::collections::BTreeMap;

use crate::params::{ParamError, ParamSet};
use crate::ObjectSnapshot;

/// Perception parameters (`perception.*`, every UAV node).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PerceptionParams {
    /// How long a missed object is kept \[s\] (≥ 0; 0: act on each step's detections alone).
    pub coast_time_s: f64,
}

impl PerceptionParams {
    pub fn from_params(p: &ParamSet) -> Result<Self, ParamError> {
        Ok(Self {
            coast_time_s: p.non_negative("perception.coast_time_s", "s")?,
        })
    }
}

/// The objects seen recently, by id: the step each was last seen and how it was.
#[derive(Debug, Clone)]
pub struct DetectionMemory {
    coast_steps: u64,
    period_s: f64,
    seen: BTreeMap<u32, (u64, ObjectSnapshot)>,
}

impl DetectionMemory {
    pub fn new(params: &PerceptionParams, period_s: f64) -> Self {
        Self {
            coast_steps: (params.coast_time_s / period_s + 1e-9).floor() as u64,
            period_s,
            seen: BTreeMap::new(),
        }
    }

    /// The objects to act on at step `step`: `detections`, then (ordered by id) every
    /// object missed at `step` but seen within the coast time, at its coasted
    /// position. A step earlier than one already seen (a restarted run) clears the
    /// memory first.
    pub fn update(&mut self, step: u64, detections: &[ObjectSnapshot]) -> Vec<ObjectSnapshot> {
        if self.seen.values().any(|(k, _)| *k > step) {
            self.seen.clear();
        }
        for o in detections {
            self.seen.insert(o.id, (step, *o));
        }
        let horizon = self.coast_steps;
        self.seen.retain(|_, (k, _)| step - *k <= horizon);
        let mut objects = detections.to_vec();
        for (k, o) in self.seen.values() {
            if *k == step {
                continue;
            }
            let dt = (step - k) as f64 * self.period_s;
            objects.push(ObjectSnapshot {
                position: o.position + o.velocity * dt,
                ..*o
            });
        }
        objects
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ObjectKind;
    use nalgebra::{Point2, Vector2};

    fn bird(x: f64) -> ObjectSnapshot {
        ObjectSnapshot {
            id: 7,
            kind: ObjectKind::Dynamic,
            position: Point2::new(x, 0.0),
            velocity: Vector2::new(10.0, 0.0),
            radius_m: 2.0,
        }
    }

    #[test]
    fn a_missed_object_coasts_at_its_last_velocity_then_is_forgotten() {
        let mut m = DetectionMemory::new(&PerceptionParams { coast_time_s: 0.3 }, 0.1);
        assert_eq!(m.update(10, &[bird(0.0)]), vec![bird(0.0)]);
        // Missed at 11..=13: 1 m per step at 10 m/s.
        for (k, x) in [(11, 1.0), (12, 2.0), (13, 3.0)] {
            let o = m.update(k, &[]);
            assert_eq!(o.len(), 1, "step {k}");
            assert!(
                (o[0].position.x - x).abs() < 1e-12,
                "step {k}: {}",
                o[0].position
            );
        }
        assert!(m.update(14, &[]).is_empty());
        // Seen again: as sensed, not coasted.
        assert_eq!(m.update(15, &[bird(50.0)]), vec![bird(50.0)]);
    }

    #[test]
    fn zero_coast_time_passes_detections_through_and_a_restart_forgets() {
        let mut m = DetectionMemory::new(&PerceptionParams { coast_time_s: 0.0 }, 0.1);
        m.update(5, &[bird(0.0)]);
        assert!(m.update(6, &[]).is_empty());
        let mut m = DetectionMemory::new(&PerceptionParams { coast_time_s: 1.0 }, 0.1);
        m.update(50, &[bird(0.0)]);
        assert!(m.update(0, &[]).is_empty());
    }
}
