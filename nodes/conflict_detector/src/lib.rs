//! The library behind the `conflict_detector` node: the paper's "conflict detection
//! based on motion prediction" and Algorithm 2's three flags.
//!
//! For each object of O_aug = neighbours ∪ sensed objects:
//! - its **region** by its current surface distance d (Ω_i, Ω_m, Ω_o; see
//!   [`hcas_core::regions`]), Ω_i reaching out to the method's R_i,
//!   `inner_radius_m` (70 m = R_m in `params/paper.yaml`, the paper's 55 m being
//!   `regions.radius_inner_m`, which the sensing model's probability bands keep:
//!   handing a threat to the reactive layer 15 m earlier is a choice of the
//!   method, the sensor is the paper's);
//! - its **predicted minimum distance** over the warning time τ_w: the UAV's own
//!   predicted trajectory (the tracking roll-out, `cmd/track`) against the neighbour's
//!   communicated intent of step k−1, or a constant-velocity prediction of a sensed
//!   object, both piecewise linear between steps and compared interval by interval in
//!   closed form, so a pass between two samples is not missed.
//!
//! A **conflict** (the paper's Definition 2) is an object whose predicted minimum
//! distance within τ_w is ≤ R_s + `conflict_margin_m`, or that is already within R_s.
//!
//! Which own trajectory is predicted depends on the region (a choice of this
//! project; the paper leaves it open): for Ω_o and Ω_m it is the tracking roll-out —
//! "would resuming the reference path conflict?", so a resolution stays engaged
//! until tracking is safe again; for Ω_i it is the plan being flown (the command
//! applied at k−1, from the UAV's own intent) — "is the resolution in force
//! failing?", so the reactive guard, the last guarantee, takes over from a middle
//! layer whose plan still keeps clear only when that plan is about to fail. With
//! no plan in force (or while tracking) the two are the same trajectory.
//! An obstacle in Ω_i whose plan in force keeps clear but to which resuming
//! tracking would conflict is reported as a **middle** conflict: the middle layer
//! keeps it (without this, tracking flew every other step and the layers
//! alternated cycle by cycle). A **neighbour** UAV in that case stays an
//! **inner** conflict: the reactive layer keeps the pair to the end of the
//! encounter. Handed back to the DMPC, the two UAVs' plans, each solved against
//! the other's plan of k−1, flipped sides from step to step (±ω_max) and the
//! reactive layer took over again later and closer (100 seeds, deterministic:
//! UAV–UAV failures 14 → 8 with this alone).
//!
//! **A failing pair farther out** (a choice of this project): a neighbour UAV beyond
//! R_i but within `neighbour_inner_radius_m` whose plan in force is predicted to fail
//! (below R_s + `plan_margin_m`, the Ω_i test) is an Ω_i conflict as well. Two DMPC
//! plans, each solved against the other's plan of k−1, can take opposite sides (one
//! UAV giving way to the right, the other turning left): the predicted minimum fell
//! from 39 m to 8 m in 1.4 s, and handed over at 67–70 m the reactive layer passed at
//! 29–30 m (held-out seeds 160 and 177). Other objects keep their region by distance.
//!
//! **A neighbour resolving too** (a choice of this project): in Ω_i, whether resuming
//! tracking would conflict with a neighbour whose intent of k−1 is a resolution
//! (DMPC or reactive) is judged against that intent and against the neighbour flying
//! straight on from its state at k: it may resume tracking at the step this UAV does,
//! when its intent (turning away) no longer holds. Judged on the intent alone, the two
//! UAVs of a pair released each other the step after both turned away, tracked into
//! conflict again, and alternated between the reactive layer and tracking step by step
//! for 17 s, 240 m off their paths (seed 1, UAVs 1 and 5).
//!
//! While a resolution is in force (the plan departs from the tracking roll-out by
//! more than `resolution_deviation_m`), tracking must clear R_s +
//! `conflict_margin_m` + `release_margin_m` to release a conflict, and +
//! `neighbour_release_margin_m` more for a neighbour UAV closing on this one (whose
//! own resolution reacts to this UAV's: releasing at the boundary made the pair's
//! conflict flicker). A pair not closing (range rate ≥ 0 on the current velocities)
//! is not held by that margin: two UAVs abreast at 39–40 m, each one's reactive law
//! answering ≈ 0 (relative velocity ⊥ line of sight), flew on side by side for 60 s,
//! 960 m off their paths (seed 75).
//! Its region sets a flag: inner (Ω_i or a collision), middle (Ω_m), outer (Ω_o).
//!
//! **Early warning of moving objects** (a choice of this project): a neighbour UAV
//! (known through its communicated intent, at any range) or a sensed dynamic
//! obstacle farther than R_o but within `early_range_m` whose predicted minimum
//! distance (tracking roll-out, `conflict_margin_m`) is a conflict is reported in
//! Ω_o too, so the layer that takes moving conflicts up (the DMPC) starts before
//! the object is inside R_o. At the paper's radii a head-on pair of UAVs closes at
//! 38 m/s: from R_o = 80 m it has 1.3 s to open 30 m, which turning at ω_max
//! cannot do. `early_range_m` ≤ R_o switches this off; sensed objects are only
//! known within R_d anyway. Other objects farther than R_o raise no flag.
//!
//! The **outer** flag also rises for a sensed static obstacle beyond R_m that blocks
//! the reference path ahead: the closest point of the path within
//! `path_check_length_m` ahead of the UAV lies within R_s + `path_margin_m` (the
//! tracking-error margin) of the obstacle's surface. That is what the path planner
//! replans around, long before the obstacle is close.

use hcas_core::conflict::{Conflict, ConflictStatus};
use hcas_core::geometry;
use hcas_core::intent::Intent;
use hcas_core::params::{ParamError, ParamSet};
use hcas_core::path::ClosedPath;
use hcas_core::regions::{Region, RegionParams};
use hcas_core::{Layer, ObjectKind, ObjectSnapshot, UavState, VehicleParams};
use nalgebra::Point2;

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
            warning_time_s: p.positive("conflict_detector.warning_time_s", "s")?,
            conflict_margin_m: p.non_negative("conflict_detector.conflict_margin_m", "m")?,
            plan_margin_m: p.non_negative("conflict_detector.plan_margin_m", "m")?,
            path_margin_m: p.non_negative("conflict_detector.path_margin_m", "m")?,
            path_check_length_m: p.positive("conflict_detector.path_check_length_m", "m")?,
            early_range_m: p.non_negative("conflict_detector.early_range_m", "m")?,
            resolution_deviation_m: p.positive("conflict_detector.resolution_deviation_m", "m")?,
            release_margin_m: p.non_negative("conflict_detector.release_margin_m", "m")?,
            neighbour_release_margin_m: p
                .non_negative("conflict_detector.neighbour_release_margin_m", "m")?,
        })
    }
}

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
    let period_s = vehicle.period_s;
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
    // Separation that resuming tracking must keep from an object of `kind`; a
    // neighbour's release margin holds only while the pair closes.
    let tracking_threshold = |kind: ObjectKind, closing: bool| {
        let release = match (resolving, kind) {
            (false, _) => 0.0,
            (true, ObjectKind::Uav) if closing => {
                params.release_margin_m + params.neighbour_release_margin_m
            }
            (true, _) => params.release_margin_m,
        };
        regions.radius_safe_m + params.conflict_margin_m + release
    };
    let plan_threshold = regions.radius_safe_m + params.plan_margin_m;
    // One object: `other(j)` is its predicted centre at step k + j; `resumed(j)`,
    // where given, another prediction that resuming tracking must clear in Ω_i (the
    // keep test); `closing`: whether a neighbour's release margin applies.
    let assess = |id: u32,
                  kind: ObjectKind,
                  distance: f64,
                  radius: f64,
                  early: f64,
                  other: &dyn Fn(usize) -> Point2<f64>,
                  resumed: Option<&dyn Fn(usize) -> Point2<f64>>,
                  closing: bool|
     -> Option<Conflict> {
        let mut region = regions.classify(distance);
        if distance > regions.radius_outer_m && distance <= early {
            region = Region::Outer;
        }
        if !matches!(
            region,
            Region::Collision | Region::Inner | Region::Middle | Region::Outer
        ) {
            return None;
        }
        let min_of = |own: &[Point2<f64>], other: &dyn Fn(usize) -> Point2<f64>| {
            let o: Vec<Point2<f64>> = (0..own.len()).map(other).collect();
            geometry::min_distance(own, &o, radius, period_s)
        };
        let min_along = |own: &[Point2<f64>]| min_of(own, other);
        // Resuming tracking, judged against both predictions of the object.
        let min_tracking = || {
            let on_intent = min_of(&tracking, other);
            resumed
                .map(|r| min_of(&tracking, r))
                .filter(|on_resumed| on_resumed.0 < on_intent.0)
                .unwrap_or(on_intent)
        };
        let make = |region: Region, (d_min, t_min): (f64, f64)| Conflict {
            object_id: id,
            kind,
            region,
            distance_m: distance,
            predicted_min_distance_m: d_min,
            time_to_min_s: t_min,
            blocks_path: false,
        };
        if kind == ObjectKind::Uav
            && matches!(region, Region::Middle | Region::Outer)
            && distance <= params.neighbour_inner_radius_m
        {
            // A pair whose plans fail farther out than R_i: the reactive layer now.
            let on_plan = min_along(&plan);
            if on_plan.0 <= plan_threshold {
                return Some(make(Region::Inner, on_plan));
            }
        }
        if matches!(region, Region::Collision | Region::Inner) {
            let on_plan = min_along(&plan);
            if region == Region::Collision || on_plan.0 <= plan_threshold {
                return Some(make(region, on_plan));
            }
            // The plan in force keeps clear: while resuming tracking would still
            // conflict, the middle layer keeps an obstacle, the inner layer a
            // neighbour (see the crate doc).
            let on_tracking = min_tracking();
            let keep = if kind == ObjectKind::Uav {
                Region::Inner
            } else {
                Region::Middle
            };
            return (on_tracking.0 <= tracking_threshold(kind, closing))
                .then(|| make(keep, on_tracking));
        }
        let on_tracking = min_along(&tracking);
        (on_tracking.0 <= tracking_threshold(kind, closing)).then(|| make(region, on_tracking))
    };
    let mut conflicts = Vec::new();

    let own_velocity = inputs.own.velocity(vehicle.speed_m_s);
    for intent in inputs.intents.iter().filter(|i| i.uav_id != inputs.own_id) {
        // The neighbour at k, as its intent of k−1 predicts it.
        let (p0, v0) = (
            intent.position_at(inputs.step),
            intent.velocity_at(inputs.step),
        );
        let distance = (p0 - tracking[0]).norm();
        let at = |j: usize| intent.position_at(inputs.step + j as u64);
        // A neighbour resolving a conflict may resume tracking when this UAV does:
        // straight on from its state at k stands for that unknown roll-out.
        let straight = |j: usize| p0 + v0 * (j as f64 * period_s);
        let resolving = matches!(intent.layer, Layer::Dmpc | Layer::Reactive);
        let closing = (p0 - tracking[0]).dot(&(v0 - own_velocity)) < 0.0;
        if let Some(c) = assess(
            intent.uav_id,
            ObjectKind::Uav,
            distance,
            0.0,
            params.early_range_m,
            &at,
            resolving.then_some(&straight as &dyn Fn(usize) -> Point2<f64>),
            closing,
        ) {
            conflicts.push(c);
        }
    }
    for o in inputs.detections {
        let distance = o.distance_from(&tracking[0]);
        let early = if o.kind == ObjectKind::Static {
            0.0
        } else {
            params.early_range_m
        };
        let at = |j: usize| o.position + o.velocity * (j as f64 * period_s);
        if let Some(c) = assess(o.id, o.kind, distance, o.radius_m, early, &at, None, true) {
            conflicts.push(c);
        } else if o.kind == ObjectKind::Static && distance > regions.radius_middle_m {
            if let Some(c) = blocking(inputs, o, distance, params, regions, vehicle) {
                conflicts.push(c);
            }
        }
    }
    conflicts.sort_by(|a, b| {
        a.time_to_min_s
            .total_cmp(&b.time_to_min_s)
            .then(a.object_id.cmp(&b.object_id))
    });
    let has = |r: &[Region]| conflicts.iter().any(|c| r.contains(&c.region));
    ConflictStatus {
        inner: has(&[Region::Inner, Region::Collision]),
        middle: has(&[Region::Middle]),
        outer: has(&[Region::Outer]),
        conflicts,
    }
}

/// A static obstacle beyond R_m whose surface comes within R_s + `path_margin_m` of
/// the reference path ahead; reported in region Ω_o (even from up to R_d away).
fn blocking(
    inputs: &DetectorInputs,
    o: &ObjectSnapshot,
    distance: f64,
    params: &DetectorParams,
    regions: &RegionParams,
    vehicle: &VehicleParams,
) -> Option<Conflict> {
    let path = inputs.reference;
    let s0 = path.project(&inputs.own.position()).s_m;
    let (centre, ahead) = path.closest_ahead(s0, params.path_check_length_m, &o.position);
    let best = centre - o.radius_m;
    (best <= regions.radius_safe_m + params.path_margin_m).then(|| Conflict {
        object_id: o.id,
        kind: o.kind,
        region: Region::Outer,
        distance_m: distance,
        predicted_min_distance_m: best,
        time_to_min_s: ahead / vehicle.speed_m_s,
        blocks_path: true,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;
    use std::f64::consts::PI;

    const VEHICLE: VehicleParams = VehicleParams {
        speed_m_s: 19.0,
        max_heading_rate_rad_s: 0.6,
        period_s: 0.1,
    };
    const REGIONS: RegionParams = RegionParams {
        radius_safe_m: 30.0,
        radius_inner_m: 55.0,
        radius_middle_m: 70.0,
        radius_outer_m: 80.0,
        radius_detect_m: 100.0,
    };
    const PARAMS: DetectorParams = DetectorParams {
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

    /// A long loop whose bottom edge is the x axis, flown eastwards.
    fn line() -> ClosedPath {
        let v = [
            [-5000.0, 0.0],
            [5000.0, 0.0],
            [5000.0, 2000.0],
            [-5000.0, 2000.0],
        ];
        ClosedPath::from_polygon(&v.map(|p| Point2::new(p[0], p[1])), 1.9).unwrap()
    }

    fn straight(start: UavState, steps: usize) -> Vec<UavState> {
        VEHICLE.rollout(&start, &vec![0.0; steps])
    }

    /// The intent a neighbour flying straight from `start` sent at step k − 1.
    fn intent(id: u32, k: u64, start: UavState) -> Intent {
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

    fn run(own: UavState, intents: &[Intent], detections: &[ObjectSnapshot]) -> ConflictStatus {
        run_with_plan(own, &[], intents, detections)
    }

    fn run_with_plan(
        own: UavState,
        plan: &[UavState],
        intents: &[Intent],
        detections: &[ObjectSnapshot],
    ) -> ConflictStatus {
        run_with_params(&PARAMS, own, plan, intents, detections)
    }

    fn run_with_params(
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
    fn collision_sets_inner_even_when_diverging() {
        let own = UavState::new(0.0, 0.0, 0.0);
        let s = run(own, &[intent(3, 100, UavState::new(-20.0, 5.0, PI))], &[]);
        assert!(s.inner);
        assert_eq!(s.conflicts[0].region, Region::Collision);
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
    fn static_obstacle_on_the_path_ahead_raises_outer_from_afar() {
        let own = UavState::new(0.0, 0.0, 0.0);
        let building = |x: f64, y: f64| ObjectSnapshot {
            id: 101,
            kind: ObjectKind::Static,
            position: Point2::new(x, y),
            velocity: Vector2::zeros(),
            radius_m: 15.0,
        };
        // Centre 110 m ahead, 20 m off the path: surface 5 m from the path, 96 m from the
        // UAV (beyond R_o): the path is blocked, an outer conflict.
        let s = run(own, &[], &[building(110.0, 20.0)]);
        assert!(s.outer && !s.middle && !s.inner, "{s:?}");
        assert!(s.conflicts[0].blocks_path);
        assert!((s.conflicts[0].predicted_min_distance_m - 5.0).abs() < 0.05);
        // Far from the path: nothing.
        assert!(!run(own, &[], &[building(110.0, 80.0)]).any());
        // Behind the UAV: nothing (only the path ahead is checked).
        assert!(!run(own, &[], &[building(-110.0, 20.0)]).any());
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

    #[test]
    fn a_neighbour_resolving_too_is_released_only_if_its_straight_course_keeps_clear() {
        // A neighbour 45 m to the left (Ω_i) converging at 0.4 rad, and its intent of
        // k−1: turning away (left) at ω_max. Own plan in force: turning away (right).
        let own = UavState::new(0.0, 0.0, 0.0);
        let start = UavState::new(0.0, 45.0, -0.4);
        let away = |layer: Layer| Intent {
            uav_id: 2,
            step: 99,
            layer,
            dt_s: 0.1,
            speed_m_s: 19.0,
            state: start,
            predicted: VEHICLE.rollout(&start, &[0.6; 61]),
            controls: vec![0.6; 61],
        };
        let plan = VEHICLE.rollout(&own, &[-0.6; 50]);
        // Its intent tracking: the two turns keep both the plan and resuming tracking
        // clear (about 42 m > R_s + 5 m): released.
        let tracking = run_with_plan(own, &plan, &[away(Layer::Track)], &[]);
        assert!(!tracking.any(), "{tracking:?}");
        // Its intent a resolution (reactive or DMPC): it may resume tracking when this
        // UAV does; straight on from k it comes within about 16 m of the tracking
        // roll-out, so the pair stays with the reactive layer.
        for layer in [Layer::Reactive, Layer::Dmpc] {
            let s = run_with_plan(own, &plan, &[away(layer)], &[]);
            assert!(s.inner && !s.middle && !s.outer, "{layer:?}: {s:?}");
            let c = s.conflicts[0];
            assert_eq!((c.object_id, c.region), (2, Region::Inner));
            assert!(c.predicted_min_distance_m < 20.0, "{c:?}");
        }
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

    #[test]
    fn objects_beyond_the_outer_region_raise_no_flag() {
        let own = UavState::new(0.0, 0.0, 0.0);
        let s = run(own, &[intent(2, 100, UavState::new(95.0, 0.0, PI))], &[]);
        assert!(!s.any());
    }
}
