//! The run metrics, defined once (DESIGN.md "Metrics") and used by the in-process
//! runner, the experiment tables and the bag reports.
//!
//! - **Failure**: an entry event: the distance between a UAV and an object goes from
//!   more than R_s to at most R_s (a pair that starts inside counts at its first sample). Counted per
//!   (UAV, object) pair; a UAV–UAV entry counts once for each of the two UAVs.
//!   Distance to a circular obstacle is centre distance − radius; between UAVs it is
//!   the centre distance.
//! - **Mean collision-free distance** (the paper's Table 3/4 column) = distance flown
//!   by one UAV in the run (the fleet mean) / failures of the whole fleet; the paper's
//!   9500 m / 43 = 220.93 m. `None` means no failure (reported "no failure").
//! - **Minimum separation**: the smallest UAV–object distance over the run, overall and
//!   UAV–UAV only.
//! - **Cross-track error**: mean |distance| from the UAV to its ORIGINAL reference path.
//! - **Path-length overhead**: distance flown / progress along the original
//!   reference − 1 (0 when the path is flown exactly).
//! - **Control effort**: ∫u² dt per UAV [rad²/s], fleet mean.
//! - **Time share per layer**: fraction of UAV-steps whose applied command came from
//!   each layer.
//! - **Layer switches**: steps whose layer in command differs from the UAV's last
//!   step's; a **one-step switch** is a layer in command for one step only between two
//!   steps of the same other layer (A, B, A): a hand-over that chatters. Both per
//!   1,000 UAV-steps in the tables.
//!
//! Samples are the states at t = k·T, fed one frame per step.

use std::collections::BTreeSet;

use nalgebra::Point2;
use serde::{Deserialize, Serialize};

use crate::avoidability::{Avoidability, Judge, OracleParams};
use crate::kinematics::{UavState, VehicleParams};
use crate::object::{Layer, ObjectKind, ObjectSnapshot};
use crate::path::ClosedPath;
use crate::spatial::Grid;

/// One UAV at one sample: its pose, the heading rate applied over the last step and
/// the layer that commanded it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UavSample {
    pub id: u32,
    pub state: UavState,
    pub heading_rate_rad_s: f64,
    pub layer: Layer,
}

/// Ground truth at one step: every UAV and every non-UAV object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TruthFrame {
    pub step: u64,
    pub uavs: Vec<UavSample>,
    /// Static and dynamic obstacles (UAVs are in `uavs`).
    pub obstacles: Vec<ObjectSnapshot>,
}

/// One failure entry event: at sample `step` the UAV came within R_s of the object.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FailureEvent {
    pub step: u64,
    pub uav_id: u32,
    pub object_id: u32,
    pub object_kind: ObjectKind,
    /// The UAV's position at that sample [m, world ENU].
    pub position: Point2<f64>,
    /// The distance then \[m\]: centre to centre from a UAV, to the surface of an
    /// obstacle.
    pub distance_m: f64,
    /// The layer that commanded the UAV over the step into it ([`UavSample::layer`]).
    pub layer: Layer,
}

/// Metrics of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunMetrics {
    /// Steps flown (frames − 1).
    pub steps: u64,
    pub uavs: usize,
    /// All failure entries of the fleet.
    pub failures: u64,
    /// Entries against other UAVs (each pair entry counted for both UAVs).
    pub uav_uav_failures: u64,
    pub static_failures: u64,
    pub dynamic_failures: u64,
    /// Distance flown by one UAV, fleet mean \[m\].
    pub distance_per_uav_m: f64,
    /// `distance_per_uav_m / failures`; `None` when there was no failure.
    pub mean_collision_free_distance_m: Option<f64>,
    pub min_separation_m: f64,
    pub min_uav_separation_m: f64,
    pub mean_cross_track_m: f64,
    pub path_length_overhead: f64,
    /// ∫u² dt per UAV, fleet mean [rad²/s].
    pub control_effort_rad2_s: f64,
    /// Share of UAV-steps per layer, in [`Layer::ALL`] order.
    pub layer_share: [f64; 5],
    /// UAV-steps whose layer in command differs from the UAV's last step's.
    #[serde(default)]
    pub layer_switches: u64,
    /// UAV-steps whose layer was in command for that step only, between two steps of
    /// one other layer (the middle step of A, B, A).
    #[serde(default)]
    pub one_step_switches: u64,
    pub failure_events: Vec<FailureEvent>,
    /// The avoidability oracle's verdict on each of `failure_events`, in order; empty
    /// when the run was not judged ([`MetricsAccumulator::with_oracle`]).
    #[serde(default)]
    pub avoidability: Vec<Avoidability>,
}

impl RunMetrics {
    /// Failures the oracle found an escape for.
    pub fn avoidable_failures(&self) -> u64 {
        self.avoidability
            .iter()
            .filter(|a| a.is_avoidable())
            .count() as u64
    }

    /// Failures the oracle found no escape for, or not perceived.
    pub fn unavoidable_failures(&self) -> u64 {
        self.avoidability
            .iter()
            .filter(|a| a.is_unavoidable())
            .count() as u64
    }

    /// UAV-steps flown: each UAV's steps, summed.
    pub fn uav_steps(&self) -> u64 {
        self.steps.saturating_mul(self.uavs as u64)
    }
}

/// `count` per 1,000 of `uav_steps`; 0 over no step.
pub fn per_thousand(count: u64, uav_steps: u64) -> f64 {
    match uav_steps {
        0 => 0.0,
        n => 1000.0 * count as f64 / n as f64,
    }
}

/// Accumulates [`RunMetrics`] frame by frame.
#[derive(Debug, Clone)]
pub struct MetricsAccumulator {
    radius_safe_m: f64,
    period_s: f64,
    /// Original reference path of each UAV, indexed like the frames' `uavs`.
    references: Vec<ClosedPath>,
    /// The (UAV, object) pairs within R_s at the last frame.
    inside: BTreeSet<(u32, u32)>,
    last: Option<Vec<(Point2<f64>, f64)>>,
    steps: u64,
    flown_m: Vec<f64>,
    progress_m: Vec<f64>,
    cross_track_sum_m: f64,
    effort: Vec<f64>,
    layer_counts: [u64; 5],
    /// Each UAV's layers in command over its last two steps (older first).
    recent_layers: Vec<[Option<Layer>; 2]>,
    layer_switches: u64,
    one_step_switches: u64,
    min_separation_m: f64,
    min_uav_separation_m: f64,
    events: Vec<FailureEvent>,
    /// The avoidability oracle, when the run is judged.
    judge: Option<Judge>,
}

impl MetricsAccumulator {
    /// `references[i]` is the original path of the i-th UAV of every frame.
    pub fn new(radius_safe_m: f64, period_s: f64, references: Vec<ClosedPath>) -> Self {
        let n = references.len();
        Self {
            radius_safe_m,
            period_s,
            references,
            inside: BTreeSet::new(),
            last: None,
            steps: 0,
            flown_m: vec![0.0; n],
            progress_m: vec![0.0; n],
            cross_track_sum_m: 0.0,
            effort: vec![0.0; n],
            layer_counts: [0; 5],
            recent_layers: vec![[None; 2]; n],
            layer_switches: 0,
            one_step_switches: 0,
            min_separation_m: f64::INFINITY,
            min_uav_separation_m: f64::INFINITY,
            events: Vec::new(),
            judge: None,
        }
    }

    /// Judges every failure with the avoidability oracle, the UAVs flying `vehicle` (the
    /// simulator's model). Feed it what the UAVs perceive ([`Self::perceived`]).
    pub fn with_oracle(mut self, params: &OracleParams, vehicle: VehicleParams) -> Self {
        self.judge = Some(Judge::new(params, self.radius_safe_m, vehicle));
        self
    }

    /// UAV `uav_id` perceived `object_id` at `step` (detected it; for a neighbour UAV,
    /// its conflict detector reported a conflict with it). Ignored without an oracle.
    pub fn perceived(&mut self, step: u64, uav_id: u32, object_id: u32) {
        if let Some(j) = &mut self.judge {
            j.perceived(step, uav_id, object_id);
        }
    }

    /// Adds one frame. Frames must list the UAVs in the same order every time.
    pub fn add(&mut self, frame: &TruthFrame) {
        assert_eq!(
            frame.uavs.len(),
            self.references.len(),
            "frame UAV count differs from the reference paths"
        );
        let mut now = Vec::with_capacity(frame.uavs.len());
        for (i, u) in frame.uavs.iter().enumerate() {
            let p = u.state.position();
            let proj = self.references[i].project(&p);
            now.push((p, proj.s_m));
            self.cross_track_sum_m += proj.cross_track_m.abs();
            if let Some(last) = &self.last {
                self.flown_m[i] += (p - last[i].0).norm();
                let len = self.references[i].length_m();
                let ds = (proj.s_m - last[i].1 + len / 2.0).rem_euclid(len) - len / 2.0;
                self.progress_m[i] += ds;
                self.effort[i] += u.heading_rate_rad_s.powi(2) * self.period_s;
                // Frame 0 has no step into it: its layer is not a command's.
                let [older, last] = self.recent_layers[i];
                if last.is_some_and(|l| l != u.layer) {
                    self.layer_switches += 1;
                    if older.is_some_and(|o| o == u.layer) {
                        self.one_step_switches += 1;
                    }
                }
                self.recent_layers[i] = [last, Some(u.layer)];
            }
            self.layer_counts[u.layer.code() as usize] += 1;
        }
        // Only pairs that can count are visited: those within R_s (failures) and
        // those closer than the smallest separation so far (every pair on the
        // first frame), found through a grid in frame order, so the events and
        // minima are those of visiting every pair.
        let uav_reach_m = self.radius_safe_m.max(self.min_uav_separation_m);
        let largest_radius_m = frame
            .obstacles
            .iter()
            .map(|o| o.radius_m)
            .fold(0.0, f64::max);
        let obstacle_reach_m = self.radius_safe_m.max(self.min_separation_m) + largest_radius_m;
        let uavs = Grid::new(now.iter().map(|n| n.0), uav_reach_m);
        let obstacles = Grid::new(frame.obstacles.iter().map(|o| o.position), obstacle_reach_m);
        let mut inside = BTreeSet::new();
        let mut near = Vec::new();
        let events_before = self.events.len();
        for (i, u) in frame.uavs.iter().enumerate() {
            let p = now[i].0;
            uavs.candidates(&p, uav_reach_m, &mut near);
            for &j in near.iter().filter(|&&j| j != i) {
                let d = (now[j].0 - p).norm();
                self.min_uav_separation_m = self.min_uav_separation_m.min(d);
                let other = &frame.uavs[j];
                self.observe(&mut inside, frame.step, u, other.id, ObjectKind::Uav, p, d);
            }
            obstacles.candidates(&p, obstacle_reach_m, &mut near);
            for o in near.iter().map(|&j| &frame.obstacles[j]) {
                let d = o.distance_from(&p);
                self.observe(&mut inside, frame.step, u, o.id, o.kind, p, d);
            }
        }
        self.inside = inside;
        self.last = Some(now);
        self.steps += 1;
        if let Some(j) = &mut self.judge {
            j.add(frame, &self.events[events_before..]);
        }
    }

    /// One (UAV, object) pair at distance `d` of this frame: a failure event when it
    /// is within R_s and was not at the last frame; `inside` collects the pairs
    /// within R_s of this frame.
    #[allow(clippy::too_many_arguments)]
    fn observe(
        &mut self,
        inside: &mut BTreeSet<(u32, u32)>,
        step: u64,
        sample: &UavSample,
        object: u32,
        kind: ObjectKind,
        p: Point2<f64>,
        d: f64,
    ) {
        self.min_separation_m = self.min_separation_m.min(d);
        let uav = sample.id;
        if d <= self.radius_safe_m {
            inside.insert((uav, object));
            if !self.inside.contains(&(uav, object)) {
                self.events.push(FailureEvent {
                    step,
                    uav_id: uav,
                    object_id: object,
                    object_kind: kind,
                    position: p,
                    distance_m: d,
                    layer: sample.layer,
                });
            }
        }
    }

    pub fn finish(&self) -> RunMetrics {
        let n = self.references.len().max(1) as f64;
        let count =
            |k: ObjectKind| self.events.iter().filter(|e| e.object_kind == k).count() as u64;
        let failures = self.events.len() as u64;
        let distance = self.flown_m.iter().sum::<f64>() / n;
        let progress = self.progress_m.iter().sum::<f64>() / n;
        let samples = (self.steps as f64 * self.references.len() as f64).max(1.0);
        let total_layers = self.layer_counts.iter().sum::<u64>().max(1) as f64;
        RunMetrics {
            steps: self.steps.saturating_sub(1),
            uavs: self.references.len(),
            failures,
            uav_uav_failures: count(ObjectKind::Uav),
            static_failures: count(ObjectKind::Static),
            dynamic_failures: count(ObjectKind::Dynamic),
            distance_per_uav_m: distance,
            mean_collision_free_distance_m: (failures > 0).then(|| distance / failures as f64),
            min_separation_m: self.min_separation_m,
            min_uav_separation_m: self.min_uav_separation_m,
            mean_cross_track_m: self.cross_track_sum_m / samples,
            path_length_overhead: if progress > 0.0 {
                distance / progress - 1.0
            } else {
                f64::NAN
            },
            control_effort_rad2_s: self.effort.iter().sum::<f64>() / n,
            layer_share: self.layer_counts.map(|c| c as f64 / total_layers),
            layer_switches: self.layer_switches,
            one_step_switches: self.one_step_switches,
            failure_events: self.events.clone(),
            avoidability: self.judge.as_ref().map(Judge::verdicts).unwrap_or_default(),
        }
    }
}

/// Each UAV's distance to its nearest object at one frame \[m\], measured as failures
/// are: centre to centre to the other UAVs, to the surface of an obstacle.
/// `f64::INFINITY` where nothing lies within `reach_m`; indexed like `frame.uavs`.
pub fn nearest_distances_m(frame: &TruthFrame, reach_m: f64) -> Vec<f64> {
    let largest_radius_m = frame
        .obstacles
        .iter()
        .map(|o| o.radius_m)
        .fold(0.0, f64::max);
    let positions: Vec<Point2<f64>> = frame.uavs.iter().map(|u| u.state.position()).collect();
    let uavs = Grid::new(positions.iter().copied(), reach_m);
    let obstacles = Grid::new(
        frame.obstacles.iter().map(|o| o.position),
        reach_m + largest_radius_m,
    );
    let mut near = Vec::new();
    positions
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let mut nearest = f64::INFINITY;
            uavs.candidates(p, reach_m, &mut near);
            for &j in near.iter().filter(|&&j| j != i) {
                nearest = nearest.min((positions[j] - p).norm());
            }
            obstacles.candidates(p, reach_m + largest_radius_m, &mut near);
            for &j in &near {
                nearest = nearest.min(frame.obstacles[j].distance_from(p));
            }
            if nearest <= reach_m {
                nearest
            } else {
                f64::INFINITY
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    fn straight_path(y: f64) -> ClosedPath {
        // A long thin loop: the bottom edge is the line y = `y` from x = −10 km to 10 km.
        let v = [
            [-10_000.0, y],
            [10_000.0, y],
            [10_000.0, y + 5_000.0],
            [-10_000.0, y + 5_000.0],
        ];
        ClosedPath::from_polygon(&v.map(|p| Point2::new(p[0], p[1])), 1.9).unwrap()
    }

    fn uav(id: u32, x: f64, y: f64, u: f64, layer: Layer) -> UavSample {
        UavSample {
            id,
            state: UavState::new(x, y, 0.0),
            heading_rate_rad_s: u,
            layer,
        }
    }

    fn obstacle(id: u32, kind: ObjectKind, x: f64, y: f64, r: f64) -> ObjectSnapshot {
        ObjectSnapshot {
            id,
            kind,
            position: Point2::new(x, y),
            velocity: Vector2::zeros(),
            radius_m: r,
        }
    }

    #[test]
    fn layer_switches_and_one_step_switches_are_counted_per_uav() {
        // UAV 1's layer in command at frames 0..=7: T (frame 0: no step into it), then
        // P, T, P, P, D, P, T over steps 1..=7. Switches at steps 2, 3, 5, 6, 7: 5.
        // One-step layers: T at step 2 (P, T, P) and D at step 5 (P, D, P): 2; P at
        // step 6 is followed by T, not D. UAV 2 tracks throughout: none.
        use Layer::{Dmpc as D, Path as P, Track as T};
        let layers = [T, P, T, P, P, D, P, T];
        let mut acc =
            MetricsAccumulator::new(30.0, 0.1, vec![straight_path(0.0), straight_path(1000.0)]);
        for (k, &l) in layers.iter().enumerate() {
            acc.add(&TruthFrame {
                step: k as u64,
                uavs: vec![
                    uav(1, k as f64, 0.0, 0.0, l),
                    uav(2, k as f64, 1000.0, 0.0, T),
                ],
                obstacles: Vec::new(),
            });
        }
        let m = acc.finish();
        assert_eq!((m.layer_switches, m.one_step_switches), (5, 2));
        // 7 steps × 2 UAVs.
        assert_eq!(m.uav_steps(), 14);
        assert!((per_thousand(m.layer_switches, m.uav_steps()) - 5000.0 / 14.0).abs() < 1e-9);
    }

    #[test]
    fn nearest_distances_are_those_failures_count_within_the_reach() {
        // UAVs 1 and 2 are 50 m apart; UAV 3 is 85 m from UAV 2 and 60 m from the
        // centre of a 20 m building (40 m from its surface); UAV 4 is alone.
        let frame = TruthFrame {
            step: 0,
            uavs: vec![
                uav(1, 0.0, 0.0, 0.0, Layer::Track),
                uav(2, 50.0, 0.0, 0.0, Layer::Track),
                uav(3, 50.0, 85.0, 0.0, Layer::Track),
                uav(4, 5_000.0, 0.0, 0.0, Layer::Track),
            ],
            obstacles: vec![obstacle(9, ObjectKind::Static, 110.0, 85.0, 20.0)],
        };
        let d = nearest_distances_m(&frame, 100.0);
        assert_eq!(d.len(), 4);
        assert!((d[0] - 50.0).abs() < 1e-12, "{d:?}");
        assert!((d[1] - 50.0).abs() < 1e-12, "{d:?}");
        assert!((d[2] - 40.0).abs() < 1e-12, "{d:?}");
        assert_eq!(d[3], f64::INFINITY);
        // Beyond a 45 m reach only UAV 3's building is near.
        let d = nearest_distances_m(&frame, 45.0);
        assert_eq!(d[0], f64::INFINITY);
        assert!((d[2] - 40.0).abs() < 1e-12, "{d:?}");
    }

    /// Every pair of every frame visited, in frame order: the events and minima
    /// the grid must reproduce.
    fn brute_force(frames: &[TruthFrame], radius_safe_m: f64) -> (Vec<FailureEvent>, f64, f64) {
        let mut inside = BTreeSet::new();
        let (mut events, mut min_all, mut min_uav) = (Vec::new(), f64::INFINITY, f64::INFINITY);
        for f in frames {
            for u in &f.uavs {
                let p = u.state.position();
                let uavs = f.uavs.iter().filter(|o| o.id != u.id).map(|o| {
                    let d = (o.state.position() - p).norm();
                    min_uav = min_uav.min(d);
                    (o.id, ObjectKind::Uav, d)
                });
                let uavs: Vec<_> = uavs.collect();
                let obstacles = f
                    .obstacles
                    .iter()
                    .map(|o| (o.id, o.kind, o.distance_from(&p)));
                for (id, kind, d) in uavs.into_iter().chain(obstacles) {
                    min_all = min_all.min(d);
                    if d > radius_safe_m {
                        inside.remove(&(u.id, id));
                    } else if inside.insert((u.id, id)) {
                        events.push(FailureEvent {
                            step: f.step,
                            uav_id: u.id,
                            object_id: id,
                            object_kind: kind,
                            position: p,
                            distance_m: d,
                            layer: u.layer,
                        });
                    }
                }
            }
        }
        (events, min_all, min_uav)
    }

    #[test]
    fn the_grid_visits_every_pair_that_counts() {
        // 40 UAVs and 15 obstacles wandering in a 600 m square: many entries, exits
        // and re-entries, pairs far apart too.
        let mut next = crate::spatial::tests::uniform(0x9e37_79b9_7f4a_7c15);
        let mut positions: Vec<(f64, f64)> =
            (0..55).map(|_| (next() * 600.0, next() * 600.0)).collect();
        let mut frames = Vec::new();
        for step in 0..60 {
            for p in &mut positions {
                p.0 += (next() - 0.5) * 40.0;
                p.1 += (next() - 0.5) * 40.0;
            }
            frames.push(TruthFrame {
                step,
                uavs: (0..40)
                    .map(|i| {
                        uav(
                            i as u32 + 1,
                            positions[i].0,
                            positions[i].1,
                            0.1,
                            Layer::Track,
                        )
                    })
                    .collect(),
                obstacles: (40..55)
                    .map(|i| {
                        obstacle(
                            i as u32 + 100,
                            ObjectKind::Dynamic,
                            positions[i].0,
                            positions[i].1,
                            1.0 + (i % 4) as f64 * 5.0,
                        )
                    })
                    .collect(),
            });
        }
        let mut m = MetricsAccumulator::new(
            30.0,
            0.1,
            (0..40).map(|i| straight_path(i as f64)).collect(),
        );
        frames.iter().for_each(|f| m.add(f));
        let got = m.finish();
        let (events, min_all, min_uav) = brute_force(&frames, 30.0);
        assert!(events.len() > 50, "{} events", events.len());
        assert_eq!(got.failure_events, events);
        assert_eq!(
            (got.min_separation_m, got.min_uav_separation_m),
            (min_all, min_uav)
        );
    }

    /// The paper's Test 1 figure: 5 UAVs fly 5000 steps at 19 m/s (9500 m each) and
    /// the fleet records 43 entries → 9500 / 43 = 220.93 m.
    #[test]
    fn paper_mean_collision_free_distance() {
        let refs: Vec<_> = (0..5).map(|i| straight_path(i as f64 * 1000.0)).collect();
        let mut m = MetricsAccumulator::new(30.0, 0.1, refs);
        // A bird dips onto UAV 1's line for one sample every 100 steps, 43 times.
        for k in 0..=5000u64 {
            let x = -9_000.0 + 1.9 * k as f64;
            let uavs: Vec<_> = (0..5)
                .map(|i| uav(i + 1, x, i as f64 * 1000.0, 0.0, Layer::Track))
                .collect();
            let on = k % 100 == 50 && k / 100 < 43;
            let bird = obstacle(
                200,
                ObjectKind::Dynamic,
                x,
                if on { 10.0 } else { 500.0 },
                2.0,
            );
            m.add(&TruthFrame {
                step: k,
                uavs,
                obstacles: vec![bird],
            });
        }
        let r = m.finish();
        assert_eq!(r.failures, 43);
        assert_eq!(r.dynamic_failures, 43);
        assert!((r.distance_per_uav_m - 9500.0).abs() < 1e-6);
        let cfd = r.mean_collision_free_distance_m.unwrap();
        assert!((cfd - 220.930_232_558).abs() < 1e-6, "{cfd}");
        assert!((r.min_separation_m - 8.0).abs() < 1e-9);
        assert!(r.path_length_overhead.abs() < 1e-9);
        assert!(r.mean_cross_track_m.abs() < 1e-9);
    }

    /// Entries, not samples: staying inside counts once; leaving and re-entering twice;
    /// a UAV–UAV entry counts for both; the boundary d = R_s is a failure.
    #[test]
    fn counts_entry_events_per_pair() {
        let refs = vec![straight_path(0.0), straight_path(100.0)];
        let mut m = MetricsAccumulator::new(30.0, 0.1, refs);
        // (UAV-2 y, static obstacle distance from UAV 1's centre line)
        let schedule = [
            (100.0, 100.0),
            (30.0, 45.0),
            (25.0, 44.0),
            (31.0, 50.0),
            (29.0, 60.0),
            (100.0, 100.0),
        ];
        for (k, (y2, oy)) in schedule.iter().enumerate() {
            let uavs = vec![
                uav(1, 0.0, 0.0, 0.1, Layer::Dmpc),
                uav(2, 0.0, *y2, -0.2, Layer::Reactive),
            ];
            // Obstacle of radius 15 m at (0, oy): surface distance from UAV 1 is oy − 15.
            let obstacles = vec![obstacle(101, ObjectKind::Static, 0.0, *oy, 15.0)];
            m.add(&TruthFrame {
                step: k as u64,
                uavs,
                obstacles,
            });
        }
        let r = m.finish();
        // UAV pair: enters at step 1 (d = 30 exactly), stays at 2, leaves at 3, re-enters at 4.
        assert_eq!(r.uav_uav_failures, 4);
        // UAV 1 vs obstacle: d = 30 (1), 29 (2) inside, 35 out, 45 out → one entry.
        // UAV 2 vs obstacle: distances |y2 − oy| − 15: 0 out of... (step 0: −15 → entry).
        let uav2_static: Vec<_> = r
            .failure_events
            .iter()
            .filter(|e| e.uav_id == 2 && e.object_id == 101)
            .collect();
        let uav1_static: Vec<_> = r
            .failure_events
            .iter()
            .filter(|e| e.uav_id == 1 && e.object_id == 101)
            .collect();
        assert_eq!(uav1_static.len(), 1);
        assert_eq!(uav1_static[0].step, 1);
        // At its entry: 45 − 15 m from the surface, under the DMPC's command.
        assert!((uav1_static[0].distance_m - 30.0).abs() < 1e-12);
        assert_eq!(uav1_static[0].layer, Layer::Dmpc);
        let pair = r
            .failure_events
            .iter()
            .find(|e| e.uav_id == 2 && e.object_kind == ObjectKind::Uav)
            .unwrap();
        assert_eq!((pair.step, pair.object_id), (1, 1));
        assert!((pair.distance_m - 30.0).abs() < 1e-12 && pair.layer == Layer::Reactive);
        // UAV 2: step 0 d = −15 (entry), stays inside through step 5 (d ≤ 30 throughout).
        assert_eq!(uav2_static.len(), 1);
        assert_eq!(r.static_failures, 2);
        assert_eq!(r.failures, 6);
        assert!((r.min_uav_separation_m - 25.0).abs() < 1e-12);
        assert!((r.min_separation_m + 15.0).abs() < 1e-12);
        // Effort: 5 steps after the first sample, u² T each.
        assert!((r.control_effort_rad2_s - 5.0 * 0.1 * (0.01 + 0.04) / 2.0).abs() < 1e-12);
        assert_eq!(r.layer_share, [0.0, 0.0, 0.5, 0.5, 0.0]);
    }

    #[test]
    fn no_failure_reports_none() {
        let mut m = MetricsAccumulator::new(30.0, 0.1, vec![straight_path(0.0)]);
        for k in 0..10 {
            m.add(&TruthFrame {
                step: k,
                uavs: vec![uav(1, 1.9 * k as f64, 3.0, 0.0, Layer::Track)],
                obstacles: vec![],
            });
        }
        let r = m.finish();
        assert_eq!(r.failures, 0);
        assert_eq!(r.mean_collision_free_distance_m, None);
        assert!((r.mean_cross_track_m - 3.0).abs() < 1e-9);
    }
}
