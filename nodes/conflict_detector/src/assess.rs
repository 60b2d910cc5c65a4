//! One object judged at one step: its region by distance, its predicted minimum
//! distance against the own trajectory its region calls for (the tracking roll-out
//! or the plan being flown), and whether that makes a conflict (the rules of the
//! crate doc).

use hcas_core::conflict::Conflict;
use hcas_core::geometry;
use hcas_core::regions::{Region, RegionParams};
use hcas_core::{ObjectKind, UavState};
use nalgebra::Point2;

use crate::detect::DetectorInputs;
use crate::params::DetectorParams;

/// A prediction of an object's centre: `f(j)` at step k + j.
pub(crate) type Prediction<'a> = &'a dyn Fn(usize) -> Point2<f64>;

/// What every object of one step is judged against: the own trajectories, whether a
/// resolution is in force, and the thresholds.
pub(crate) struct Context<'a> {
    params: &'a DetectorParams,
    /// The layers' regions: Ω_i out to the method's R_i.
    regions: &'a RegionParams,
    period_s: f64,
    /// Own positions at k, k+1, …, k+τ_w/T along the tracking roll-out.
    tracking: Vec<Point2<f64>>,
    /// The same along the plan being flown (the tracking roll-out when there is none).
    plan: Vec<Point2<f64>>,
    /// Whether the plan being flown departs from the tracking roll-out.
    resolving: bool,
    /// A plan predicted below this separation fails \[m\].
    plan_threshold: f64,
}

/// One object as [`Context::assess`] judges it.
pub(crate) struct Object<'a> {
    pub id: u32,
    pub kind: ObjectKind,
    /// Current surface distance \[m\].
    pub distance_m: f64,
    pub radius_m: f64,
    /// Beyond R_o but within this range the object is in Ω_o \[m\].
    pub early_range_m: f64,
    /// Its predicted centre.
    pub at: Prediction<'a>,
    /// Other predictions that resuming tracking must clear in Ω_i (the keep test),
    /// each at steps 0..=[`Context::prediction_steps`].
    pub resumed: &'a [Prediction<'a>],
    /// Whether a neighbour's release margin applies.
    pub closing: bool,
}

impl Object<'_> {
    fn conflict(&self, region: Region, (d_min, t_min): (f64, f64)) -> Conflict {
        Conflict {
            object_id: self.id,
            kind: self.kind,
            region,
            distance_m: self.distance_m,
            predicted_min_distance_m: d_min,
            time_to_min_s: t_min,
            blocks_path: false,
        }
    }
}

impl<'a> Context<'a> {
    /// `regions` are the layers' regions (Ω_i out to the method's R_i).
    pub(crate) fn new(
        inputs: &DetectorInputs,
        params: &'a DetectorParams,
        regions: &'a RegionParams,
        period_s: f64,
    ) -> Self {
        let steps = ((params.warning_time_s / period_s).round() as usize).max(1);
        // Own trajectories at k, k+1, …, k+τ_w/T: tracking, and the plan being flown.
        let trajectory = |states: &[UavState]| -> Vec<Point2<f64>> {
            std::iter::once(inputs.own.position())
                .chain(states.iter().take(steps).map(|s| s.position()))
                .collect()
        };
        let tracking = trajectory(inputs.own_predicted);
        let plan = if inputs.own_plan.is_empty() {
            tracking.clone()
        } else {
            trajectory(inputs.own_plan)
        };
        // A resolution is in force when the plan being flown departs from the tracking
        // roll-out; then conflicts are released only with `release_margin_m` to spare.
        let resolving = plan
            .iter()
            .zip(&tracking)
            .any(|(a, b)| (a - b).norm() > params.resolution_deviation_m);
        Self {
            params,
            regions,
            period_s,
            tracking,
            plan,
            resolving,
            plan_threshold: regions.radius_safe_m + params.plan_margin_m,
        }
    }

    /// Steps of the predictions judged: k + 0..=this (τ_w/T).
    pub(crate) fn prediction_steps(&self) -> usize {
        self.tracking.len() - 1
    }

    /// The own position at k, which distances are measured from.
    pub(crate) fn own_position(&self) -> Point2<f64> {
        self.tracking[0]
    }

    /// Separation that resuming tracking must keep from an object of `kind`; a
    /// neighbour's release margin holds only while the pair closes.
    fn tracking_threshold(&self, kind: ObjectKind, closing: bool) -> f64 {
        let params = self.params;
        let release = match (self.resolving, kind) {
            (false, _) => 0.0,
            (true, ObjectKind::Uav) if closing => {
                params.release_margin_m + params.neighbour_release_margin_m
            }
            (true, _) => params.release_margin_m,
        };
        self.regions.radius_safe_m + params.conflict_margin_m + release
    }

    /// The predicted minimum distance of `object` along `other` from the own
    /// trajectory `own`, and when.
    fn min_of(&self, own: &[Point2<f64>], other: Prediction, object: &Object) -> (f64, f64) {
        let o: Vec<Point2<f64>> = (0..own.len()).map(other).collect();
        geometry::min_distance(own, &o, object.radius_m, self.period_s)
    }

    /// Resuming tracking, judged against every prediction of the object.
    fn min_tracking(&self, object: &Object) -> (f64, f64) {
        let on_intent = self.min_of(&self.tracking, object.at, object);
        object
            .resumed
            .iter()
            .map(|r| self.min_of(&self.tracking, *r, object))
            .fold(on_intent, |a, b| if b.0 < a.0 { b } else { a })
    }

    /// The object's region by its distance (Ω_o out to the early range), None beyond.
    fn region(&self, object: &Object) -> Option<Region> {
        let distance = object.distance_m;
        let mut region = self.regions.classify(distance);
        if distance > self.regions.radius_outer_m && distance <= object.early_range_m {
            region = Region::Outer;
        }
        matches!(
            region,
            Region::Collision | Region::Inner | Region::Middle | Region::Outer
        )
        .then_some(region)
    }

    /// The object's conflict, if it is one.
    pub(crate) fn assess(&self, object: &Object) -> Option<Conflict> {
        let region = self.region(object)?;
        if let Some(c) = self.failing_pair(object, region) {
            return Some(c);
        }
        if matches!(region, Region::Collision | Region::Inner) {
            return self.inner(object, region);
        }
        let on_tracking = self.min_of(&self.tracking, object.at, object);
        (on_tracking.0 <= self.tracking_threshold(object.kind, object.closing))
            .then(|| object.conflict(region, on_tracking))
    }

    /// A pair whose plans fail farther out than R_i: the reactive layer now.
    fn failing_pair(&self, object: &Object, region: Region) -> Option<Conflict> {
        if object.kind == ObjectKind::Uav
            && matches!(region, Region::Middle | Region::Outer)
            && object.distance_m <= self.params.neighbour_inner_radius_m
        {
            let on_plan = self.min_of(&self.plan, object.at, object);
            if on_plan.0 <= self.plan_threshold {
                return Some(object.conflict(Region::Inner, on_plan));
            }
        }
        None
    }

    /// An object in Ω_i (or already within R_s), judged on the plan being flown.
    fn inner(&self, object: &Object, region: Region) -> Option<Conflict> {
        let on_plan = self.min_of(&self.plan, object.at, object);
        if region == Region::Collision || on_plan.0 <= self.plan_threshold {
            return Some(object.conflict(region, on_plan));
        }
        // The plan in force keeps clear: while resuming tracking would still
        // conflict, the middle layer keeps an obstacle, the inner layer a
        // neighbour (see the crate doc).
        let on_tracking = self.min_tracking(object);
        let keep = if object.kind == ObjectKind::Uav {
            Region::Inner
        } else {
            Region::Middle
        };
        (on_tracking.0 <= self.tracking_threshold(object.kind, object.closing))
            .then(|| object.conflict(keep, on_tracking))
    }
}

#[cfg(test)]
mod tests {
    use crate::detect::tests::{
        intent, line, run, run_with_params, run_with_plan, straight, PARAMS, REGIONS, VEHICLE,
    };
    use crate::detect::{detect, DetectorInputs};
    use crate::params::DetectorParams;
    use hcas_core::intent::Intent;
    use hcas_core::regions::Region;
    use hcas_core::{Layer, ObjectKind, ObjectSnapshot, UavState};
    use nalgebra::{Point2, Vector2};
    use std::f64::consts::PI;

    #[test]
    fn collision_sets_inner_even_when_diverging() {
        let own = UavState::new(0.0, 0.0, 0.0);
        let s = run(own, &[intent(3, 100, UavState::new(-20.0, 5.0, PI))], &[]);
        assert!(s.inner);
        assert_eq!(s.conflicts[0].region, Region::Collision);
    }

    #[test]
    fn inner_region_is_judged_on_the_plan_being_flown() {
        // A building ahead-left: tracking straight on passes 25 m from its surface (an
        // inner conflict, 45 m away).
        let own = UavState::new(0.0, 0.0, 0.0);
        let building = ObjectSnapshot {
            id: 101,
            kind: ObjectKind::Static,
            position: Point2::new(40.0, 30.0),
            velocity: Vector2::zeros(),
            radius_m: 5.0,
        };
        assert!(run(own, &[], &[building]).inner);
        // A plan in force that turns away hard (right) keeps clear: no inner flag.
        let plan = VEHICLE.rollout(&own, &[-0.6; 50]);
        let s = run_with_plan(own, &plan, &[], &[building]);
        assert!(!s.inner, "{s:?}");
        // ... but resuming tracking would still conflict: the middle layer keeps it.
        assert!(s.middle && s.conflicts[0].region == Region::Middle, "{s:?}");
        // A neighbour flying the same line as the building stays an inner conflict:
        // the reactive layer keeps a pair to the end of the encounter.
        let neighbour = [intent(2, 100, UavState::new(40.0, 30.0, PI))];
        let n = run_with_plan(own, &plan, &neighbour, &[]);
        assert!(n.inner && !n.middle, "{n:?}");
        assert_eq!(
            (n.conflicts[0].object_id, n.conflicts[0].region),
            (2, Region::Inner)
        );
        // A plan that flies straight on fails: inner again.
        assert!(run_with_plan(own, &straight(own, 50), &[], &[building]).inner);
    }

    #[test]
    fn a_neighbour_whose_plan_fails_within_the_neighbour_inner_radius_is_inner() {
        // Head-on neighbours 60 m (Ω_m: 61–69 m away) and 72 m (Ω_o: 73–79 m) ahead;
        // the plan in force is tracking, straight on.
        let params = DetectorParams {
            neighbour_inner_radius_m: 90.0,
            ..PARAMS
        };
        let own = UavState::new(0.0, 0.0, 0.0);
        let region = |params: &DetectorParams, x: f64, y: f64| {
            let s = run_with_params(
                params,
                own,
                &[],
                &[intent(2, 100, UavState::new(x, y, PI))],
                &[],
            );
            assert_eq!(s.conflicts.len(), 1, "{s:?}");
            let r = s.conflicts[0].region;
            assert_eq!(
                (s.inner, s.middle, s.outer),
                (r == Region::Inner, r == Region::Middle, r == Region::Outer)
            );
            r
        };
        // 10 m abeam: the plan passes at 10 m ≤ R_s + 1 m (fails): inner out to 90 m.
        assert_eq!(region(&params, 60.0, 10.0), Region::Inner);
        assert_eq!(region(&params, 72.0, 10.0), Region::Inner);
        // 33 m abeam: a conflict (≤ R_s + 5 m) the plan keeps clear of (> R_s + 1 m):
        // the region's own layer.
        assert_eq!(region(&params, 60.0, 33.0), Region::Middle);
        assert_eq!(region(&params, 72.0, 33.0), Region::Outer);
        // Off (= inner_radius_m): by distance alone.
        assert_eq!(region(&PARAMS, 60.0, 10.0), Region::Middle);
        // Not for other moving objects: a bird on the same line stays in Ω_m.
        let bird = ObjectSnapshot {
            id: 7,
            kind: ObjectKind::Dynamic,
            position: Point2::new(60.0, 10.0),
            velocity: Vector2::new(-19.0, 0.0),
            radius_m: 0.0,
        };
        let s = run_with_params(&params, own, &[], &[], &[bird]);
        assert!(s.middle && !s.inner, "{s:?}");
    }

    #[test]
    fn a_resolution_in_force_keeps_a_closing_neighbour_with_the_neighbour_release_margin() {
        let own = UavState::new(0.0, 0.0, 0.0);
        // A neighbour 40 m to the left closing at 0.02 rad: in the 5 s of τ_w the
        // tracking roll-out comes to 40 − 95·sin 0.02 = 38.10 m of it, R_s + 8.1 m, clear
        // of R_s + 5 m. A building whose centre tracking passes 40 m from.
        let closing = [intent(2, 100, UavState::new(0.0, 40.0, -0.02))];
        let building = ObjectSnapshot {
            id: 101,
            kind: ObjectKind::Static,
            position: Point2::new(20.0, 40.0),
            velocity: Vector2::zeros(),
            radius_m: 0.0,
        };
        // A resolution in force: the plan turns right, away from both.
        let plan = VEHICLE.rollout(&own, &[-0.6; 50]);
        let detect_with = |neighbour_release_margin_m: f64, plan: &[UavState], n: &[Intent]| {
            let params = DetectorParams {
                neighbour_release_margin_m,
                ..PARAMS
            };
            run_with_params(&params, own, plan, n, &[building])
        };
        // Without hysteresis both are released: tracking keeps more than R_s + 5 m.
        assert!(!detect_with(0.0, &plan, &closing).any());
        // With 10 m for neighbours the neighbour is kept (38.1 ≤ 30 + 5 + 10), as an
        // inner conflict although the plan keeps clear (a neighbour stays with the
        // reactive layer); the building is still released.
        let s = detect_with(10.0, &plan, &closing);
        assert_eq!(s.conflicts.len(), 1, "{s:?}");
        let c = s.conflicts[0];
        assert_eq!((c.object_id, c.region), (2, Region::Inner));
        assert!(s.inner && !s.middle, "{s:?}");
        let expected = 40.0 - 95.0 * 0.02_f64.sin();
        assert!(
            (c.predicted_min_distance_m - expected).abs() < 0.05,
            "{c:?}"
        );
        // No resolution in force (tracking is flown): no hysteresis, no conflict.
        assert!(!detect_with(10.0, &[], &closing).any());
        // A neighbour abreast at 40 m, not closing: the margin does not hold it (a pair
        // abreast in the band, the reactive law answering ≈ 0, flew on side by side).
        let abreast = [intent(2, 100, UavState::new(0.0, 40.0, 0.0))];
        assert!(!detect_with(10.0, &plan, &abreast).any());
    }

    /// The intent of k−1 of neighbour 2 at `start` (its state at k) turning at
    /// `rate_rad_s` for 61 steps, flown by `layer`.
    fn turning_intent(start: UavState, rate_rad_s: f64, layer: Layer) -> Intent {
        Intent {
            uav_id: 2,
            step: 99,
            layer,
            dt_s: 0.1,
            speed_m_s: 19.0,
            state: start,
            predicted: VEHICLE.rollout(&start, &[rate_rad_s; 61]),
            controls: vec![rate_rad_s; 61],
        }
    }

    /// Asserts that the own UAV at the origin heading east, its plan in force a hard
    /// right turn, keeps neighbour 2 (intent by `intent(layer)`) with the reactive
    /// layer whatever resolution the neighbour's intent is, predicted within
    /// `below_m`, and releases it when the intent is tracking.
    fn assert_kept_only_while_resolving(intent: impl Fn(Layer) -> Intent, below_m: f64) {
        let own = UavState::new(0.0, 0.0, 0.0);
        let plan = VEHICLE.rollout(&own, &[-0.6; 50]);
        let tracking = run_with_plan(own, &plan, &[intent(Layer::Track)], &[]);
        assert!(!tracking.any(), "{tracking:?}");
        for layer in [Layer::Reactive, Layer::Dmpc] {
            let s = run_with_plan(own, &plan, &[intent(layer)], &[]);
            assert!(s.inner && !s.middle && !s.outer, "{layer:?}: {s:?}");
            let c = s.conflicts[0];
            assert_eq!((c.object_id, c.region), (2, Region::Inner));
            assert!(c.predicted_min_distance_m < below_m, "{c:?}");
        }
    }

    #[test]
    fn a_neighbour_resolving_too_is_released_only_if_its_straight_course_keeps_clear() {
        // A neighbour 45 m to the left (Ω_i) converging at 0.4 rad, and its intent of
        // k−1: turning away (left) at ω_max. Own plan in force: turning away (right).
        // Its intent tracking: the two turns keep both the plan and resuming tracking
        // clear (about 42 m > R_s + 5 m): released. Its intent a resolution (reactive
        // or DMPC): it may resume tracking when this UAV does; straight on from k it
        // comes within about 16 m of the tracking roll-out, so the pair stays with the
        // reactive layer.
        let start = UavState::new(0.0, 45.0, -0.4);
        assert_kept_only_while_resolving(|layer| turning_intent(start, 0.6, layer), 20.0);
    }

    #[test]
    fn a_neighbour_resolving_too_is_released_only_if_no_turn_back_at_omega_max_conflicts() {
        // Opposite courses 36 m apart: the neighbour 40 m ahead and 36 m to the left
        // (Ω_i, 53.8 m away), flying west, its intent of k−1 turning away (right, north)
        // at ω_max. Own plan in force: turning away (right). Straight on, each UAV
        // resuming its course passes the other at 36 m, clear of R_s + 5 m; but the
        // neighbour resuming its path may turn back towards this UAV: at ω_max it
        // closes 31.7·(1 − cos(0.6·1.05 s)) = 6.1 m by the time the two are abeam.
        // Its intent tracking (no resolution to resume from): released; a resolution:
        // the turn back comes within R_s + 5 m of the tracking roll-out, so the pair
        // stays with the reactive layer.
        let start = UavState::new(40.0, 36.0, PI);
        assert_kept_only_while_resolving(|layer| turning_intent(start, -0.6, layer), 31.0);
        // Farther abeam (48 m), even the turn back clears: released.
        let own = UavState::new(0.0, 0.0, 0.0);
        let plan = VEHICLE.rollout(&own, &[-0.6; 50]);
        let far = turning_intent(UavState::new(40.0, 48.0, PI), -0.6, Layer::Reactive);
        let s = run_with_plan(own, &plan, &[far], &[]);
        assert!(!s.any(), "{s:?}");
    }

    #[test]
    fn moving_objects_predicted_to_conflict_are_outer_conflicts_within_the_early_range() {
        let own = UavState::new(0.0, 0.0, 0.0);
        let neighbour = [intent(2, 100, UavState::new(150.0, 0.0, PI))];
        let bird = ObjectSnapshot {
            id: 204,
            kind: ObjectKind::Dynamic,
            position: Point2::new(95.0, 0.0),
            velocity: Vector2::new(-8.0, 0.0),
            radius_m: 2.0,
        };
        let building = ObjectSnapshot {
            id: 101,
            kind: ObjectKind::Static,
            position: Point2::new(95.0, 60.0),
            velocity: Vector2::zeros(),
            radius_m: 15.0,
        };
        let early = DetectorParams {
            early_range_m: 200.0,
            ..PARAMS
        };
        let path = line();
        let predicted = straight(own, 60);
        let detect_with =
            |intents: &[Intent], detections: &[ObjectSnapshot], p: &DetectorParams| {
                detect(
                    &DetectorInputs {
                        step: 100,
                        own_id: 1,
                        own: &own,
                        own_predicted: &predicted,
                        own_plan: &[],
                        reference: &path,
                        intents,
                        detections,
                    },
                    p,
                    &REGIONS,
                    &VEHICLE,
                )
            };
        let s = detect_with(&neighbour, &[bird, building], &early);
        assert!(s.outer && !s.middle && !s.inner, "{s:?}");
        let ids: Vec<u32> = s.conflicts.iter().map(|c| c.object_id).collect();
        assert_eq!(ids.len(), 2, "{s:?}");
        assert!(ids.contains(&2) && ids.contains(&204), "{s:?}");
        assert!(s.conflicts.iter().all(|c| c.region == Region::Outer));
        // Switched off (range ≤ R_o): nothing beyond R_o.
        assert!(!detect_with(&neighbour, &[bird, building], &PARAMS).any());
        // Beyond the range: nothing.
        let far = [intent(2, 100, UavState::new(250.0, 0.0, PI))];
        assert!(!detect_with(&far, &[], &early).any());
    }
}
