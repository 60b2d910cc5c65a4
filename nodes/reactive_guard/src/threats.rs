//! The threats as the law sees them: every object predicted at constant velocity.

use hcas_core::conflict::Conflict;
use hcas_core::intent::Intent;
use hcas_core::{ObjectKind, ObjectSnapshot};
use nalgebra::{Point2, Vector2};

/// A threat as the law sees it: where it is and how it moves now.
#[derive(Debug, Clone, PartialEq)]
pub struct Threat {
    pub id: u32,
    pub kind: ObjectKind,
    pub radius_m: f64,
    /// Predicted centre positions at k, k+1, … (at least one).
    pub track: Vec<Point2<f64>>,
    /// Velocity now [m/s].
    pub velocity: Vector2<f64>,
}

/// Centre positions `samples` steps `period_s` apart from `position`, at constant
/// `velocity`.
fn constant_velocity_track(
    position: Point2<f64>,
    velocity: Vector2<f64>,
    samples: usize,
    period_s: f64,
) -> Vec<Point2<f64>> {
    (0..samples)
        .map(|j| position + velocity * (j as f64 * period_s))
        .collect()
}

impl Threat {
    /// A neighbour at constant velocity: its position and velocity at step `step`
    /// from its intent, `samples` positions `period_s` apart (see the crate doc,
    /// rule 2, for why not along its intent).
    fn neighbour(i: &Intent, step: u64, samples: usize, period_s: f64) -> Self {
        let position = i.position_at(step);
        let velocity = i.velocity_at(step);
        Threat {
            id: i.uav_id,
            kind: ObjectKind::Uav,
            radius_m: 0.0,
            track: constant_velocity_track(position, velocity, samples, period_s),
            velocity,
        }
    }

    /// A sensed object at constant velocity, `samples` positions `period_s` apart.
    fn object(o: &ObjectSnapshot, samples: usize, period_s: f64) -> Self {
        Threat {
            id: o.id,
            kind: o.kind,
            radius_m: o.radius_m,
            track: constant_velocity_track(o.position, o.velocity, samples, period_s),
            velocity: o.velocity,
        }
    }
}

/// Builds the threats of the conflicts (in their order) from intents and detections.
pub fn threats(
    step: u64,
    conflicts: &[Conflict],
    intents: &[Intent],
    detections: &[ObjectSnapshot],
    samples: usize,
    period_s: f64,
) -> Vec<Threat> {
    conflicts
        .iter()
        .filter_map(|c| match c.kind {
            ObjectKind::Uav => intents
                .iter()
                .find(|i| i.uav_id == c.object_id)
                .map(|i| Threat::neighbour(i, step, samples, period_s)),
            _ => detections
                .iter()
                .find(|o| o.id == c.object_id)
                .map(|o| Threat::object(o, samples, period_s)),
        })
        .collect()
}

/// The threats of every known object: every neighbour intent and every detection.
pub(crate) fn everything(
    step: u64,
    intents: &[Intent],
    detections: &[ObjectSnapshot],
    samples: usize,
    period_s: f64,
) -> Vec<Threat> {
    let neighbours = intents
        .iter()
        .map(|i| Threat::neighbour(i, step, samples, period_s));
    let objects = detections
        .iter()
        .map(|o| Threat::object(o, samples, period_s));
    neighbours.chain(objects).collect()
}
