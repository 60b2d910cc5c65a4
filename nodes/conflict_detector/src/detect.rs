//! One step of detection: every neighbour and sensed object judged
//! (`assess`), the conflicts sorted, Algorithm 2's three flags raised.

use hcas_core::conflict::{Conflict, ConflictStatus};
use hcas_core::intent::Intent;
use hcas_core::path::ClosedPath;
use hcas_core::regions::{Region, RegionParams};
use hcas_core::{Layer, ObjectKind, ObjectSnapshot, UavState, VehicleParams};
use nalgebra::Point2;

use crate::assess::{Context, Object, Prediction};
use crate::blocking::blocking;
use crate::params::DetectorParams;

/// Everything the detector reads at step k.
#[derive(Debug, Clone, Copy)]
pub struct DetectorInputs<'a> {
    pub step: u64,
    pub own_id: u32,
    pub own: &'a UavState,
    /// The tracking roll-out: own states at k+1, k+2, … (`cmd/track`'s prediction).
    pub own_predicted: &'a [UavState],
    /// The plan being flown: own states at k+1, k+2, … of the command applied at
    /// k−1 (from the UAV's own intent); empty when there is none. Objects in Ω_i
    /// are judged against it, see the crate doc.
    pub own_plan: &'a [UavState],
    pub reference: &'a ClosedPath,
    /// Neighbours' intents stamped k−1 (the UAV's own intent, if present, is skipped).
    pub intents: &'a [Intent],
    /// Sensed static and dynamic obstacles.
    pub detections: &'a [ObjectSnapshot],
}

/// Runs the detection of one step.
pub fn detect(
    inputs: &DetectorInputs,
    params: &DetectorParams,
    regions: &RegionParams,
    vehicle: &VehicleParams,
) -> ConflictStatus {
    // The layers' regions: Ω_i out to the method's R_i.
    let regions = &RegionParams {
        radius_inner_m: params.inner_radius_m,
        ..*regions
    };
    let context = Context::new(inputs, params, regions, vehicle.period_s);
    let mut conflicts = neighbour_conflicts(&context, inputs, params, vehicle);
    conflicts.extend(object_conflicts(&context, inputs, params, regions, vehicle));
    conflicts.sort_by(|a, b| {
        a.time_to_min_s
            .total_cmp(&b.time_to_min_s)
            .then(a.object_id.cmp(&b.object_id))
    });
    status(conflicts)
}

/// The farthest a neighbour can be from the UAV at step k, its position at k read
/// from its intent (`Intent::position_at(k)`), and still be judged \[m\]: the
/// larger of R_o and `early_range_m` (beyond it a neighbour has no region, see
/// `Context::assess`). A caller may leave farther neighbours out of
/// [`DetectorInputs::intents`].
pub fn neighbour_range_m(params: &DetectorParams, regions: &RegionParams) -> f64 {
    regions.radius_outer_m.max(params.early_range_m)
}

/// The conflicts with the neighbours, each known through its intent of k−1 (the
/// UAV's own intent skipped).
fn neighbour_conflicts(
    context: &Context,
    inputs: &DetectorInputs,
    params: &DetectorParams,
    vehicle: &VehicleParams,
) -> Vec<Conflict> {
    let period_s = vehicle.period_s;
    let own = context.own_position();
    let own_velocity = inputs.own.velocity(vehicle.speed_m_s);
    let steps = context.prediction_steps();
    let mut conflicts = Vec::new();
    for intent in inputs.intents.iter().filter(|i| i.uav_id != inputs.own_id) {
        // The neighbour at k, as its intent of k−1 predicts it.
        let (p0, v0) = (
            intent.position_at(inputs.step),
            intent.velocity_at(inputs.step),
        );
        let at = |j: usize| intent.position_at(inputs.step + j as u64);
        let closing = (p0 - own).dot(&(v0 - own_velocity)) < 0.0;
        // A neighbour resolving a conflict may resume tracking when this UAV does:
        // its unknown roll-out is bounded by flying straight on from its state at k
        // and, while the pair closes, by turning back either way at ω_max.
        let resolving = matches!(intent.layer, Layer::Dmpc | Layer::Reactive);
        let straight = |j: usize| p0 + v0 * (j as f64 * period_s);
        let [left, right] = if resolving && closing {
            let start = UavState::new(p0.x, p0.y, v0.y.atan2(v0.x));
            [1.0, -1.0].map(|sign| {
                turning(
                    vehicle,
                    &start,
                    sign * vehicle.max_heading_rate_rad_s,
                    steps,
                )
            })
        } else {
            [Vec::new(), Vec::new()]
        };
        let on_left = |j: usize| left[j];
        let on_right = |j: usize| right[j];
        let predictions: [Prediction; 3] = [&straight, &on_left, &on_right];
        let resumed: &[Prediction] = match (resolving, closing) {
            (false, _) => &[],
            (true, false) => &predictions[..1],
            (true, true) => &predictions,
        };
        let neighbour = Object {
            id: intent.uav_id,
            kind: ObjectKind::Uav,
            distance_m: (p0 - own).norm(),
            radius_m: 0.0,
            early_range_m: params.early_range_m,
            at: &at,
            resumed,
            closing,
        };
        if let Some(c) = context.assess(&neighbour) {
            conflicts.push(c);
        }
    }
    conflicts
}

/// Positions at k, k+1, …, k+`steps` of a UAV at `start` turning at the constant
/// rate `rate_rad_s` (the vehicle's RK2 roll-out).
fn turning(
    vehicle: &VehicleParams,
    start: &UavState,
    rate_rad_s: f64,
    steps: usize,
) -> Vec<Point2<f64>> {
    std::iter::once(start.position())
        .chain(
            vehicle
                .rollout(start, &vec![rate_rad_s; steps])
                .iter()
                .map(UavState::position),
        )
        .collect()
}

/// The conflicts with the sensed objects, predicted at constant velocity; a static
/// obstacle beyond R_m is one when it blocks the reference path ahead.
fn object_conflicts(
    context: &Context,
    inputs: &DetectorInputs,
    params: &DetectorParams,
    regions: &RegionParams,
    vehicle: &VehicleParams,
) -> Vec<Conflict> {
    let period_s = vehicle.period_s;
    let mut conflicts = Vec::new();
    for o in inputs.detections {
        let distance = o.distance_from(&context.own_position());
        let early = if o.kind == ObjectKind::Static {
            0.0
        } else {
            params.early_range_m
        };
        let at = |j: usize| o.position + o.velocity * (j as f64 * period_s);
        let object = Object {
            id: o.id,
            kind: o.kind,
            distance_m: distance,
            radius_m: o.radius_m,
            early_range_m: early,
            at: &at,
            resumed: &[],
            closing: true,
        };
        if let Some(c) = context.assess(&object) {
            conflicts.push(c);
        } else if o.kind == ObjectKind::Static && distance > regions.radius_middle_m {
            if let Some(c) = blocking(inputs, o, distance, params, regions, vehicle) {
                conflicts.push(c);
            }
        }
    }
    conflicts
}

/// The step's answer: Algorithm 2's flags from the regions of `conflicts`.
fn status(conflicts: Vec<Conflict>) -> ConflictStatus {
    let has = |r: &[Region]| conflicts.iter().any(|c| r.contains(&c.region));
    ConflictStatus {
        inner: has(&[Region::Inner, Region::Collision]),
        middle: has(&[Region::Middle]),
        outer: has(&[Region::Outer]),
        conflicts,
    }
}

/// The fixtures of this crate's unit tests, and the tests of the whole step.
#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    pub(crate) use hcas_test_support::{line, REGIONS, VEHICLE};
    use nalgebra::{Point2, Vector2};
    use std::f64::consts::PI;

    pub(crate) const PARAMS: DetectorParams = DetectorParams {
        inner_radius_m: 55.0,
        neighbour_inner_radius_m: 55.0,
        warning_time_s: 5.0,
        conflict_margin_m: 5.0,
        plan_margin_m: 1.0,
        path_margin_m: 5.0,
        path_check_length_m: 150.0,
        early_range_m: 0.0,
        resolution_deviation_m: 1.0,
        release_margin_m: 0.0,
        neighbour_release_margin_m: 0.0,
    };

    pub(crate) fn straight(start: UavState, steps: usize) -> Vec<UavState> {
        VEHICLE.rollout(&start, &vec![0.0; steps])
    }

    /// The intent a neighbour flying straight from `start` sent at step k − 1.
    pub(crate) fn intent(id: u32, k: u64, start: UavState) -> Intent {
        let back = VEHICLE.step(&start, 0.0); // one step ahead is `start` advanced once
        let prev = UavState::new(
            2.0 * start.x - back.x,
            2.0 * start.y - back.y,
            start.heading,
        );
        Intent {
            uav_id: id,
            step: k - 1,
            layer: Layer::Track,
            dt_s: 0.1,
            speed_m_s: 19.0,
            state: prev,
            predicted: std::iter::once(start).chain(straight(start, 60)).collect(),
            controls: vec![0.0; 61],
        }
    }

    pub(crate) fn run(
        own: UavState,
        intents: &[Intent],
        detections: &[ObjectSnapshot],
    ) -> ConflictStatus {
        run_with_plan(own, &[], intents, detections)
    }

    pub(crate) fn run_with_plan(
        own: UavState,
        plan: &[UavState],
        intents: &[Intent],
        detections: &[ObjectSnapshot],
    ) -> ConflictStatus {
        run_with_params(&PARAMS, own, plan, intents, detections)
    }

    pub(crate) fn run_with_params(
        params: &DetectorParams,
        own: UavState,
        plan: &[UavState],
        intents: &[Intent],
        detections: &[ObjectSnapshot],
    ) -> ConflictStatus {
        let path = line();
        let predicted = straight(own, 60);
        let inputs = DetectorInputs {
            step: 100,
            own_id: 1,
            own: &own,
            own_predicted: &predicted,
            own_plan: plan,
            reference: &path,
            intents,
            detections,
        };
        detect(&inputs, params, &REGIONS, &VEHICLE)
    }

    #[test]
    fn head_on_neighbour_in_middle_region_is_a_middle_conflict() {
        let own = UavState::new(0.0, 0.0, 0.0);
        let s = run(own, &[intent(2, 100, UavState::new(65.0, 0.0, PI))], &[]);
        assert!(s.middle && !s.inner && !s.outer);
        let c = s.conflicts[0];
        assert_eq!(
            (c.object_id, c.kind, c.region),
            (2, ObjectKind::Uav, Region::Middle)
        );
        assert!((c.distance_m - 65.0).abs() < 1e-9);
        assert!(c.predicted_min_distance_m < 1e-9);
        assert!(
            (c.time_to_min_s - 65.0 / 38.0).abs() < 1e-9,
            "{}",
            c.time_to_min_s
        );
    }

    #[test]
    fn the_inner_radius_parameter_moves_the_inner_region_only() {
        // A head-on neighbour 60 m off: Ω_m at the paper's R_i = 55 m, Ω_i with the
        // method's R_i at 65 m (judged on the plan in force: tracking, head-on).
        let own = UavState::new(0.0, 0.0, 0.0);
        let other = [intent(2, 100, UavState::new(60.0, 0.0, PI))];
        let paper = run(own, &other, &[]);
        assert!(paper.middle && !paper.inner);
        let wider = DetectorParams {
            inner_radius_m: 65.0,
            ..PARAMS
        };
        let s = run_with_params(&wider, own, &[], &other, &[]);
        assert!(s.inner && !s.middle && !s.outer);
        assert_eq!(s.conflicts[0].region, Region::Inner);
        // 67 m is Ω_m either way; 75 m Ω_o either way.
        for (x, region) in [(67.0, Region::Middle), (75.0, Region::Outer)] {
            let other = [intent(2, 100, UavState::new(x, 0.0, PI))];
            let s = run_with_params(&wider, own, &[], &other, &[]);
            assert_eq!(s.conflicts[0].region, region, "{x} m");
        }
    }

    #[test]
    fn parallel_neighbour_is_no_conflict_and_own_intent_is_ignored() {
        let own = UavState::new(0.0, 0.0, 0.0);
        let s = run(
            own,
            &[
                intent(2, 100, UavState::new(0.0, 50.0, 0.0)),
                intent(1, 100, own),
            ],
            &[],
        );
        assert!(!s.any() && s.conflicts.is_empty());
    }

    #[test]
    fn crossing_bird_is_predicted_between_samples() {
        let own = UavState::new(0.0, 0.0, 0.0);
        // A bird 60 m ahead-left crossing southwards at 8 m/s: meets the UAV's line.
        let bird = ObjectSnapshot {
            id: 204,
            kind: ObjectKind::Dynamic,
            position: Point2::new(60.0, 10.0),
            velocity: Vector2::new(0.0, -8.0),
            radius_m: 2.0,
        };
        let s = run(own, &[], &[bird]);
        assert!(s.middle, "{s:?}");
        assert!(s.conflicts[0].predicted_min_distance_m < 30.0);
    }

    #[test]
    fn neighbours_beyond_the_range_are_never_judged() {
        let params = DetectorParams {
            early_range_m: 200.0,
            ..PARAMS
        };
        let range = neighbour_range_m(&params, &REGIONS);
        assert_eq!(range, 200.0);
        assert_eq!(neighbour_range_m(&PARAMS, &REGIONS), 80.0);
        // Head-on, closing at 38 m/s: 190 m off it meets the UAV within τ_w = 5 s.
        let own = UavState::new(0.0, 0.0, 0.0);
        let at = |x: f64| [intent(2, 100, UavState::new(x, 0.0, PI))];
        let near = run_with_params(&params, own, &[], &at(190.0), &[]);
        assert!(near.outer && near.conflicts.len() == 1, "{near:?}");
        let far = run_with_params(&params, own, &[], &at(range + 0.5), &[]);
        assert!(far.conflicts.is_empty(), "{far:?}");
    }

    #[test]
    fn objects_beyond_the_outer_region_raise_no_flag() {
        let own = UavState::new(0.0, 0.0, 0.0);
        let s = run(own, &[intent(2, 100, UavState::new(95.0, 0.0, PI))], &[]);
        assert!(!s.any());
    }
}
