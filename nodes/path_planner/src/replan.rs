//! The outer layer: replanning the reference path around sensed static obstacles
//! with sub-targets and a cubic B-spline (after Shuai et al. 2014, "Real-time
//! obstacle avoidance method for mobile robots based on a sub-targets algorithm and
//! cubic B-spline", extended, as the paper says, to curved reference paths).
//!
//! Frame: planar ENU, metres; headings \[rad\] from +x, counter-clockwise. Distances
//! to obstacles are surface distances (centre distance − radius). "Left" and
//! "right" are relative to the direction of the ORIGINAL reference path.
//!
//! # When it replans
//!
//! A static obstacle **blocks** a reference path when its surface comes within
//! `R_s + path_margin_m` of the path within `check_length_m` of arc ahead of the
//! UAV's closest point ([`ClosedPath::closest_ahead`], the test the conflict
//! detector's outer flag uses). Every step [`PathPlanner::update`] runs that test
//! on the CURRENT reference against every static obstacle known so far (sensed
//! static obstacles are remembered by id: they do not move, and a probabilistic
//! sensor may miss them for a few cycles). Only when the current reference is
//! blocked does it plan; a failed attempt is retried after `retry_interval_s`, or
//! at once when the set of blocking obstacles changes.
//!
//! # Placement rule (the sub-targets)
//!
//! Stations are arc lengths along the original path, measured from the UAV's
//! closest point (a point off the path takes the station of its closest point).
//! Each obstacle to go around (centre `c`, radius `r`, station `s_c` of its closest
//! path point, where `t`, `n` are the path's unit tangent and left normal) gets a
//! **sub-target circle** of radius `D = r + R_s + clearance_margin_m + standoff`
//! around `c`, and up to three sub-targets on it, on the chosen side `σ` (+1 left,
//! −1 right):
//!
//! - **abreast**: `c + σ D n`;
//! - **entry**: the point where the line from the departure point (below) touches
//!   the circle on side σ (dropped if it is not before the abreast one);
//! - **exit**: the point where the line from the rejoin point touches the circle
//!   on side σ (dropped if it is not after the abreast one).
//!
//! The **rejoin point** is the original path point `rejoin_distance_m` beyond the
//! last circle's far end (`max(s_c + D) + rejoin_distance_m`), the **departure
//! point** the one `departure_distance_m` before the first circle's near end
//! (`min(s_c − D) − departure_distance_m`). When the departure point lies ahead
//! (the obstacle was known early), the spline first passes through original path
//! points every `min_subtarget_gap_m` up to it, so it follows the path (round a
//! corner, say) until it leaves; otherwise it leaves at once and the entry tangent
//! is seen from the UAV. Sub-targets inside another obstacle's circle or at a
//! station below `min_subtarget_lead_m` are dropped; the rest are ordered by
//! station, and one closer than `min_subtarget_gap_m` to the previous waypoint is
//! dropped (close pairs force curvature reversals a cubic cannot make).
//!
//! The spline ([`CubicBSpline::interpolate`]) starts at the UAV's position along
//! its heading, passes through these waypoints, and ends at the rejoin point along
//! the path direction there.
//!
//! # Which obstacles, which side, which attempt
//!
//! The obstacles gone around start as those blocking the current reference or the
//! original path ahead. A candidate that comes too close to another known obstacle
//! takes that obstacle in as well (its own circle, same side) and is rebuilt (the
//! recursive sub-target generation of Shuai et al.). Attempts widen the standoff
//! (`subtarget_standoff_m + i·standoff_step_m`, i < `standoff_attempts`) and
//! stretch the detour, moving the departure earlier and the rejoin point later by
//! `j·stretch_step_m` (j < `stretch_attempts`), smallest `i + j` first; the first
//! admissible attempt of each side is that side's detour. Both sides are tried and
//! the one with the smaller [`Detour::cost_m`] (spline length + largest distance
//! from the original path) wins; ties go to the side away from the nearest
//! obstacle's centre (right when the centre is on the path).
//!
//! # Admissibility (checked before a path is returned)
//!
//! On every point of the spline sampled `sample_step_m` apart in its parameter:
//! `|κ| ≤ ω_max / V` (the minimum turn radius V/ω_max); the surface distance of
//! the spline polyline and of the resampled reference's spline part from EVERY
//! known static obstacle `≥ R_s + clearance_margin_m` (parry2d point queries); and
//! the new reference is not blocked within `check_length_m` of its start. A
//! candidate that fails is never returned: with no admissible candidate the
//! current reference is kept and [`Outcome::Blocked`] reports it.
//!
//! # The replanned reference
//!
//! A [`ClosedPath`] sampled at V·T: the spline from the UAV's position to the
//! rejoin point, then the original path from the rejoin point around the lap to the
//! point where the detour left it (the UAV's closest point when it was planned),
//! closing back to the spline's start. When the UAV's closest point on it passes
//! the rejoin point, the planner reverts to the original path. Every change of
//! reference increments the revision.

use std::collections::BTreeMap;

use hcas_core::kinematics::{UavState, VehicleParams};
use hcas_core::params::{ParamError, ParamSet};
use hcas_core::path::ClosedPath;
use hcas_core::{ObjectKind, ObjectSnapshot};
use nalgebra::{Point2, Vector2};
use parry2d_f64::query::PointQuery;
use parry2d_f64::shape::Polyline;

use crate::bspline::CubicBSpline;

/// Outer-layer parameters (`path_planner.*`), all lengths in metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannerParams {
    /// Blocking test: an obstacle blocks the path when its surface comes within
    /// R_s + this of the path ahead \[m\] (≥ 0).
    pub path_margin_m: f64,
    /// Length of reference path ahead of the UAV checked for blocking \[m\] (> 0).
    pub check_length_m: f64,
    /// A replanned spline keeps surface distance ≥ R_s + this from every known
    /// obstacle \[m\] (> `path_margin_m`, so a fresh detour is never blocked by the
    /// obstacles it goes around).
    pub clearance_margin_m: f64,
    /// Sub-targets lie this far beyond the clearance circle R_s + clearance margin
    /// \[m\] (≥ 0).
    pub subtarget_standoff_m: f64,
    /// Sub-targets (and path waypoints) at a station less than this ahead of the
    /// UAV are dropped \[m\] (≥ 0).
    pub min_subtarget_lead_m: f64,
    /// A sub-target closer than this to the previous waypoint is dropped \[m\] (≥ 0;
    /// V·T at least): close pairs force curvature reversals a cubic cannot make.
    pub min_subtarget_gap_m: f64,
    /// The detour leaves the original path this far (along it) before the first
    /// obstacle's sub-target circle; before that the spline passes through points
    /// of the original path \[m\] (≥ 0).
    pub departure_distance_m: f64,
    /// Arc length of original path from the far end of the last sub-target circle
    /// to the rejoin point \[m\] (> 0).
    pub rejoin_distance_m: f64,
    /// Standoff added per attempt \[m\] (≥ 0).
    pub standoff_step_m: f64,
    /// Per attempt, the departure moves this much earlier and the rejoin point
    /// this much later \[m\] (≥ 0).
    pub stretch_step_m: f64,
    /// Standoffs tried per side (≥ 1).
    pub standoff_attempts: u32,
    /// Stretches tried per standoff (≥ 1).
    pub stretch_attempts: u32,
    /// Parameter step at which the spline is sampled for the checks and for the
    /// polygon the reference is resampled from \[m\] (> 0; a fraction of V·T).
    pub sample_step_m: f64,
    /// After a failed attempt, the next one waits this long unless the blocking
    /// obstacles change \[s\] (> 0).
    pub retry_interval_s: f64,
    /// A detour is abandoned (back to the original path, replanned from where the
    /// UAV is if still blocked) once the UAV is farther than this from its spline
    /// part \[m\] (> 0): another layer has taken it away, and its closed reference
    /// would lead it back to where the detour began.
    pub abandon_distance_m: f64,
}

impl PlannerParams {
    pub fn from_params(p: &ParamSet) -> Result<Self, ParamError> {
        let count = |key: &str| -> Result<u32, ParamError> {
            Ok(p.i64_where(key, "an integer in [1, 100]", |n| (1..=100).contains(&n))? as u32)
        };
        let params = Self {
            path_margin_m: p.non_negative("path_planner.path_margin_m", "m")?,
            check_length_m: p.positive("path_planner.check_length_m", "m")?,
            clearance_margin_m: p.non_negative("path_planner.clearance_margin_m", "m")?,
            subtarget_standoff_m: p.non_negative("path_planner.subtarget_standoff_m", "m")?,
            min_subtarget_lead_m: p.non_negative("path_planner.min_subtarget_lead_m", "m")?,
            min_subtarget_gap_m: p.non_negative("path_planner.min_subtarget_gap_m", "m")?,
            departure_distance_m: p.non_negative("path_planner.departure_distance_m", "m")?,
            rejoin_distance_m: p.positive("path_planner.rejoin_distance_m", "m")?,
            standoff_step_m: p.non_negative("path_planner.standoff_step_m", "m")?,
            stretch_step_m: p.non_negative("path_planner.stretch_step_m", "m")?,
            standoff_attempts: count("path_planner.standoff_attempts")?,
            stretch_attempts: count("path_planner.stretch_attempts")?,
            sample_step_m: p.positive("path_planner.sample_step_m", "m")?,
            retry_interval_s: p.positive("path_planner.retry_interval_s", "s")?,
            abandon_distance_m: p.positive("path_planner.abandon_distance_m", "m")?,
        };
        if params.clearance_margin_m <= params.path_margin_m {
            return Err(p.invalid_relation(
                "path_planner.clearance_margin_m",
                "> path_planner.path_margin_m (a fresh detour must not count as blocked)",
            ));
        }
        Ok(params)
    }
}

/// A side of the original path, seen along its direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Side {
    Left,
    Right,
}

impl Side {
    /// +1 left, −1 right (the sign of the left normal).
    pub fn sign(self) -> f64 {
        match self {
            Side::Left => 1.0,
            Side::Right => -1.0,
        }
    }

    fn other(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }
}

/// A replanned reference and how it was made.
#[derive(Debug, Clone)]
pub struct Detour {
    /// The replanned reference (spline, then the original path around the lap).
    pub path: ClosedPath,
    /// The spline, from the UAV's position at planning time to the rejoin point.
    pub spline: CubicBSpline,
    /// Arc length on [`Detour::path`] where the spline ends (the rejoin point) \[m\].
    pub spline_end_s_m: f64,
    /// Arc length on the original path where the detour leaves it (the UAV's
    /// closest point at planning time) \[m\].
    pub leave_s_m: f64,
    /// Arc length on the original path of the rejoin point \[m\].
    pub rejoin_s_m: f64,
    pub side: Side,
    /// The spline's interior waypoints in order \[m\]: original-path points up to
    /// the departure point (when it lay ahead), then the sub-targets.
    pub subtargets: Vec<Point2<f64>>,
    /// The obstacles it goes around.
    pub obstacle_ids: Vec<u32>,
    /// Smallest surface distance of the spline (and of the resampled reference's
    /// spline part) from a known obstacle \[m\].
    pub min_clearance_m: f64,
    /// Largest |κ| over the spline's samples [1/m].
    pub max_curvature_per_m: f64,
    /// Largest distance of the spline part of the reference (its samples, V·T
    /// apart) from the original path \[m\].
    pub max_deviation_m: f64,
}

/// What one [`PathPlanner::update`] did.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// The reference is not blocked; it is unchanged.
    Clear,
    /// A new detour was planned this step.
    Replanned,
    /// The UAV passed the rejoin point: the reference is the original path again.
    /// (When the original is blocked at once, the step reports `Replanned` or
    /// `Blocked` instead; the revision still counts the change.)
    Rejoined,
    /// The reference is blocked by `obstacle_ids` and no admissible detour exists
    /// (`attempted`) or the retry is not due yet; the reference is kept.
    Blocked {
        obstacle_ids: Vec<u32>,
        attempted: bool,
    },
}

/// The reference after one update (the `ReferencePath` message's content).
#[derive(Debug, Clone)]
pub struct ReferenceUpdate<'a> {
    pub path: &'a ClosedPath,
    /// Incremented at every change of reference (starts at 0, the original).
    pub revision: u32,
    /// Whether `path` is a replanned detour (false: the original path).
    pub replanned: bool,
    pub outcome: Outcome,
}

/// The outer layer of one UAV: its original path, its current reference and the
/// static obstacles it knows.
#[derive(Debug, Clone)]
pub struct PathPlanner {
    params: PlannerParams,
    vehicle: VehicleParams,
    radius_safe_m: f64,
    original: ClosedPath,
    detour: Option<Detour>,
    revision: u32,
    known: BTreeMap<u32, ObjectSnapshot>,
    step: u64,
    /// After a failed attempt: the step of the next one and the obstacles that
    /// blocked.
    retry: Option<(u64, Vec<u32>)>,
}

/// Why a candidate spline was rejected.
enum Rejection {
    /// It comes too close to this obstacle (or the new reference is blocked by it).
    Obstacle(u32),
    /// Too curved, or no spline or path could be built.
    Infeasible,
}

/// An obstacle placed for sub-target generation.
struct Placed {
    centre: Point2<f64>,
    circle_m: f64,
    station_m: f64,
    tangent: Vector2<f64>,
    normal: Vector2<f64>,
}

impl PathPlanner {
    /// A planner following `original`; `radius_safe_m` is R_s \[m\].
    pub fn new(
        original: ClosedPath,
        params: PlannerParams,
        vehicle: VehicleParams,
        radius_safe_m: f64,
    ) -> Self {
        Self {
            params,
            vehicle,
            radius_safe_m,
            original,
            detour: None,
            revision: 0,
            known: BTreeMap::new(),
            step: 0,
            retry: None,
        }
    }

    /// The original (pre-planned) path.
    pub fn original(&self) -> &ClosedPath {
        &self.original
    }

    /// The current reference: the detour's path while one is active.
    pub fn reference(&self) -> &ClosedPath {
        self.detour.as_ref().map_or(&self.original, |d| &d.path)
    }

    /// The active detour, if any.
    pub fn detour(&self) -> Option<&Detour> {
        self.detour.as_ref()
    }

    pub fn revision(&self) -> u32 {
        self.revision
    }

    /// The static obstacles known so far (the latest snapshot of each).
    pub fn known_obstacles(&self) -> impl Iterator<Item = &ObjectSnapshot> {
        self.known.values()
    }

    /// One control step: remembers the static obstacles among `sensed`, reverts
    /// to the original path once the UAV is past the rejoin point, and replans
    /// when the current reference is blocked. Returns the reference to track.
    pub fn update(&mut self, state: &UavState, sensed: &[ObjectSnapshot]) -> ReferenceUpdate<'_> {
        self.step += 1;
        for o in sensed.iter().filter(|o| o.kind == ObjectKind::Static) {
            self.known.insert(o.id, *o);
        }
        let p = state.position();
        let mut changed = false;
        let mut outcome = Outcome::Clear;
        if self.detour.as_ref().is_some_and(|d| d.passed(&p)) {
            self.detour = None;
            changed = true;
            outcome = Outcome::Rejoined;
        } else if self
            .detour
            .as_ref()
            .is_some_and(|d| d.spline_distance_m(&p) > self.params.abandon_distance_m)
        {
            self.detour = None;
            changed = true;
        }
        let blocking = self.blocking(self.reference(), &p);
        if blocking.is_empty() {
            self.retry = None;
        } else {
            let due = self
                .retry
                .as_ref()
                .is_none_or(|(step, ids)| self.step >= *step || *ids != blocking);
            if due {
                match self.plan(state, &blocking) {
                    Some(d) => {
                        self.detour = Some(d);
                        self.retry = None;
                        changed = true;
                        outcome = Outcome::Replanned;
                    }
                    None => {
                        let wait = (self.params.retry_interval_s / self.vehicle.period_s).ceil();
                        self.retry = Some((self.step + (wait as u64).max(1), blocking.clone()));
                        outcome = Outcome::Blocked {
                            obstacle_ids: blocking,
                            attempted: true,
                        };
                    }
                }
            } else {
                outcome = Outcome::Blocked {
                    obstacle_ids: blocking,
                    attempted: false,
                };
            }
        }
        if changed {
            self.revision = self.revision.wrapping_add(1);
        }
        ReferenceUpdate {
            path: self.reference(),
            revision: self.revision,
            replanned: self.detour.is_some(),
            outcome,
        }
    }

    /// Ids of the known obstacles blocking `path` ahead of the closest point to `p`.
    fn blocking(&self, path: &ClosedPath, p: &Point2<f64>) -> Vec<u32> {
        let proj = path.project(p);
        self.blocking_from(path, proj.s_m, &proj.point)
    }

    fn blocking_from(&self, path: &ClosedPath, from_s_m: f64, at: &Point2<f64>) -> Vec<u32> {
        let limit = self.radius_safe_m + self.params.path_margin_m;
        let reach = self.params.check_length_m + limit;
        self.known
            .values()
            .filter(|o| o.distance_from(at) <= reach)
            .filter(|o| {
                let (d, _) = path.closest_ahead(from_s_m, self.params.check_length_m, &o.position);
                d - o.radius_m <= limit
            })
            .map(|o| o.id)
            .collect()
    }

    /// The best admissible detour around `trigger` (and whatever else it must go
    /// around), or None.
    fn plan(&self, state: &UavState, trigger: &[u32]) -> Option<Detour> {
        let p = state.position();
        let leave = self.original.project(&p);
        let mut seed: Vec<u32> = trigger.to_vec();
        for id in self.blocking_from(&self.original, leave.s_m, &leave.point) {
            if !seed.contains(&id) {
                seed.push(id);
            }
        }
        // The nearest obstacle ahead on the original path sets the preferred side.
        let nearest = seed.iter().map(|id| &self.known[id]).min_by(|a, b| {
            let sa = self.ahead_m(leave.s_m, self.original.project(&a.position).s_m);
            let sb = self.ahead_m(leave.s_m, self.original.project(&b.position).s_m);
            sa.total_cmp(&sb)
        })?;
        let preferred = if self.original.project(&nearest.position).cross_track_m >= 0.0 {
            Side::Right
        } else {
            Side::Left
        };
        let mut best: Option<Detour> = None;
        for side in [preferred, preferred.other()] {
            if let Some(d) = self.plan_side(state, leave.s_m, side, &seed) {
                if best.as_ref().is_none_or(|b| d.cost_m() < b.cost_m()) {
                    best = Some(d);
                }
            }
        }
        best
    }

    /// Signed arc length from `from_s_m` to `s_m` on the original, in (−L/2, L/2].
    fn ahead_m(&self, from_s_m: f64, s_m: f64) -> f64 {
        let l = self.original.length_m();
        let d = (s_m - from_s_m).rem_euclid(l);
        if d > l / 2.0 {
            d - l
        } else {
            d
        }
    }

    fn plan_side(
        &self,
        state: &UavState,
        leave_s_m: f64,
        side: Side,
        seed: &[u32],
    ) -> Option<Detour> {
        let pr = &self.params;
        let mut schedule: Vec<(u32, u32)> = (0..pr.standoff_attempts)
            .flat_map(|i| (0..pr.stretch_attempts).map(move |j| (i, j)))
            .collect();
        schedule.sort_by_key(|&(i, j)| (i + j, i));
        for (i, j) in schedule {
            let standoff = pr.subtarget_standoff_m + f64::from(i) * pr.standoff_step_m;
            let stretch = f64::from(j) * pr.stretch_step_m;
            let mut group = seed.to_vec();
            // Each pass either succeeds, fails, or takes one more obstacle in.
            while group.len() <= self.known.len() {
                match self.candidate(state, leave_s_m, side, &group, standoff, stretch) {
                    Ok(d) => return Some(d),
                    Err(Rejection::Obstacle(id)) if !group.contains(&id) => group.push(id),
                    Err(_) => break,
                }
            }
        }
        None
    }

    /// Sub-targets, spline and reference for one side, group and attempt; checked.
    fn candidate(
        &self,
        state: &UavState,
        leave_s_m: f64,
        side: Side,
        group: &[u32],
        standoff_m: f64,
        stretch_m: f64,
    ) -> Result<Detour, Rejection> {
        let pr = &self.params;
        let sigma = side.sign();
        let p = state.position();
        let heading = Vector2::new(state.heading.cos(), state.heading.sin());
        let placed: Vec<Placed> = group
            .iter()
            .map(|id| {
                let o = &self.known[id];
                let proj = self.original.project(&o.position);
                let tangent = Vector2::new(proj.heading_rad.cos(), proj.heading_rad.sin());
                Placed {
                    centre: o.position,
                    circle_m: o.radius_m + self.radius_safe_m + pr.clearance_margin_m + standoff_m,
                    station_m: self.ahead_m(leave_s_m, proj.s_m),
                    tangent,
                    normal: Vector2::new(-tangent.y, tangent.x),
                }
            })
            .collect();

        let last_station = placed
            .iter()
            .map(|o| o.station_m + o.circle_m)
            .fold(f64::NEG_INFINITY, f64::max);
        let rejoin_station = last_station.max(0.0) + pr.rejoin_distance_m + stretch_m;
        if rejoin_station >= self.original.length_m() / 2.0 {
            return Err(Rejection::Infeasible);
        }
        let rejoin_s_m = (leave_s_m + rejoin_station).rem_euclid(self.original.length_m());
        let rejoin = self.original.point_at(rejoin_s_m);
        let rejoin_heading = self.original.heading_at(rejoin_s_m);

        // Until the departure point the spline follows the original path through
        // its points, every `min_gap`; the entry tangents are seen from there.
        let min_gap = pr.min_subtarget_gap_m.max(self.vehicle.step_length_m());
        let station_of = |g: &Point2<f64>| self.ahead_m(leave_s_m, self.original.project(g).s_m);
        let first_station = placed
            .iter()
            .map(|o| o.station_m - o.circle_m)
            .fold(f64::INFINITY, f64::min);
        let departure_station = first_station - pr.departure_distance_m - stretch_m;
        let from = if departure_station >= pr.min_subtarget_lead_m {
            self.original.point_at(leave_s_m + departure_station)
        } else {
            p
        };
        let mut targets: Vec<(f64, Point2<f64>)> = Vec::new();
        let mut station = departure_station;
        while station >= pr.min_subtarget_lead_m {
            targets.push((station, self.original.point_at(leave_s_m + station)));
            station -= min_gap;
        }
        for (k, o) in placed.iter().enumerate() {
            let side_normal = o.normal * sigma;
            let abreast = o.centre + side_normal * o.circle_m;
            let entry = tangent_point(&o.centre, o.circle_m, &from, &side_normal)
                .filter(|g| (g - o.centre).dot(&o.tangent) < 0.0);
            let exit = tangent_point(&o.centre, o.circle_m, &rejoin, &side_normal)
                .filter(|g| (g - o.centre).dot(&o.tangent) > 0.0);
            for g in [entry, Some(abreast), exit].into_iter().flatten() {
                let inside_other = placed
                    .iter()
                    .enumerate()
                    .any(|(m, q)| m != k && (g - q.centre).norm() < q.circle_m);
                let station = station_of(&g);
                if !inside_other && station >= pr.min_subtarget_lead_m {
                    targets.push((station, g));
                }
            }
        }
        targets.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut waypoints = vec![p];
        for (_, g) in &targets {
            if waypoints.last().is_some_and(|w| (g - w).norm() >= min_gap) {
                waypoints.push(*g);
            }
        }
        while waypoints.len() > 1
            && waypoints
                .last()
                .is_some_and(|w| (rejoin - w).norm() < min_gap)
        {
            waypoints.pop();
        }
        let subtargets = waypoints[1..].to_vec();
        waypoints.push(rejoin);
        let spline = CubicBSpline::interpolate(
            &waypoints,
            heading,
            Vector2::new(rejoin_heading.cos(), rejoin_heading.sin()),
        )
        .map_err(|_| Rejection::Infeasible)?;

        // Curvature on every sample.
        let kappa_max = self.vehicle.max_heading_rate_rad_s / self.vehicle.speed_m_s;
        let params = spline.parameters(pr.sample_step_m);
        let mut max_curvature: f64 = 0.0;
        for &u in &params {
            let k = spline.curvature(u).abs();
            if k.is_nan() || k > kappa_max {
                return Err(Rejection::Infeasible);
            }
            max_curvature = max_curvature.max(k);
        }
        let dense: Vec<Point2<f64>> = params.iter().map(|&u| spline.point(u)).collect();
        let min_clearance_m = self.clearance(&dense, group)?;

        // The reference: spline, then the original from the rejoin point around to
        // where the detour leaves it.
        let spline_len: f64 = dense.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
        let mut vertices = dense[..dense.len() - 1].to_vec();
        let back = (leave_s_m - rejoin_s_m).rem_euclid(self.original.length_m());
        let spacing = self.original.spacing_m();
        let count = (back / spacing).ceil() as usize;
        vertices.extend((0..=count).map(|k| {
            self.original
                .point_at(rejoin_s_m + (k as f64 * spacing).min(back))
        }));
        let path = ClosedPath::from_polygon(&vertices, self.vehicle.step_length_m())
            .map_err(|_| Rejection::Infeasible)?;
        // The resampled spline part is what the tracker follows: check it too.
        let resampled: Vec<Point2<f64>> = path
            .points()
            .iter()
            .enumerate()
            .take_while(|(k, _)| *k as f64 * path.spacing_m() < spline_len)
            .map(|(_, q)| *q)
            .chain(std::iter::once(rejoin))
            .collect();
        let resampled_clearance = self.clearance(&resampled, group)?;
        if let Some(id) = self.blocking_from(&path, 0.0, &p).into_iter().next() {
            return Err(Rejection::Obstacle(id));
        }
        Ok(Detour {
            path,
            spline,
            spline_end_s_m: spline_len,
            leave_s_m,
            rejoin_s_m,
            side,
            subtargets,
            obstacle_ids: group.to_vec(),
            min_clearance_m: min_clearance_m.min(resampled_clearance),
            max_curvature_per_m: max_curvature,
            max_deviation_m: resampled
                .iter()
                .map(|q| self.original.distance(q))
                .fold(0.0, f64::max),
        })
    }

    /// The smallest surface distance of the polyline through `points` from any
    /// known obstacle, or the violating obstacle (one outside `group` first).
    fn clearance(&self, points: &[Point2<f64>], group: &[u32]) -> Result<f64, Rejection> {
        let required = self.radius_safe_m + self.params.clearance_margin_m;
        let polyline = Polyline::new(points.to_vec(), None);
        let mut min = f64::INFINITY;
        let mut violator: Option<u32> = None;
        for o in self.known.values() {
            let d = polyline.distance_to_local_point(&o.position, true) - o.radius_m;
            min = min.min(d);
            if d < required && violator.is_none_or(|v| group.contains(&v)) {
                violator = Some(o.id);
            }
        }
        match violator {
            Some(id) => Err(Rejection::Obstacle(id)),
            None => Ok(min),
        }
    }
}

/// The point where a line from `from` touches the circle (`centre`, `radius_m`), on
/// the side of `side` (a unit vector from the centre); None from inside the circle.
fn tangent_point(
    centre: &Point2<f64>,
    radius_m: f64,
    from: &Point2<f64>,
    side: &Vector2<f64>,
) -> Option<Point2<f64>> {
    let to_from = from - centre;
    let dist = to_from.norm();
    if dist <= radius_m {
        return None;
    }
    let alpha = (radius_m / dist).acos();
    let u = to_from / dist;
    [alpha, -alpha]
        .map(|a| {
            let (sin, cos) = a.sin_cos();
            centre + Vector2::new(cos * u.x - sin * u.y, sin * u.x + cos * u.y) * radius_m
        })
        .into_iter()
        .max_by(|a, b| (a - centre).dot(side).total_cmp(&(b - centre).dot(side)))
}

impl Detour {
    /// What the side choice minimises: spline length + largest deviation \[m\].
    pub fn cost_m(&self) -> f64 {
        self.spline_end_s_m + self.max_deviation_m
    }

    /// Whether the closest point of `p` on the detour's path lies past the rejoin
    /// point (in the first half of the original part that follows it).
    /// Distance from `p` to the spline part of the detour's path (its samples up to
    /// the rejoin point) \[m\].
    fn spline_distance_m(&self, p: &Point2<f64>) -> f64 {
        let n = ((self.spline_end_s_m / self.path.spacing_m()).ceil() as usize + 1)
            .min(self.path.points().len());
        self.path.points()[..n]
            .iter()
            .map(|q| (q - p).norm())
            .fold(f64::INFINITY, f64::min)
    }

    fn passed(&self, p: &Point2<f64>) -> bool {
        let s = self.path.project(p).s_m;
        let tail = self.path.length_m() - self.spline_end_s_m;
        s >= self.spline_end_s_m && s < self.spline_end_s_m + tail / 2.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hcas_core::params::ParamFile;
    use hcas_core::regions::RegionParams;
    use std::path::Path;

    struct Paper {
        params: PlannerParams,
        vehicle: VehicleParams,
        radius_safe_m: f64,
    }

    fn paper_set(extra: &str) -> ParamSet {
        let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../params/paper.yaml");
        let mut files = vec![ParamFile::load(&file).unwrap()];
        if !extra.is_empty() {
            files.push(ParamFile::parse(extra, "override.yaml").unwrap());
        }
        ParamSet::resolve(&files, "/uav1/path_planner")
    }

    fn paper() -> Paper {
        let set = paper_set("");
        Paper {
            params: PlannerParams::from_params(&set).unwrap(),
            vehicle: VehicleParams::from_params(&set).unwrap(),
            radius_safe_m: RegionParams::from_params(&set).unwrap().radius_safe_m,
        }
    }

    /// A 10 km × 2 km loop whose bottom edge, the x axis, is flown eastwards.
    fn line() -> ClosedPath {
        let v = [
            [-5000.0, 0.0],
            [5000.0, 0.0],
            [5000.0, 2000.0],
            [-5000.0, 2000.0],
        ];
        ClosedPath::from_polygon(&v.map(|p| Point2::new(p[0], p[1])), 1.9).unwrap()
    }

    fn planner() -> PathPlanner {
        let p = paper();
        PathPlanner::new(line(), p.params, p.vehicle, p.radius_safe_m)
    }

    fn object(id: u32, kind: ObjectKind, x: f64, y: f64, radius_m: f64) -> ObjectSnapshot {
        ObjectSnapshot {
            id,
            kind,
            position: Point2::new(x, y),
            velocity: Vector2::zeros(),
            radius_m,
        }
    }

    fn building(id: u32, x: f64, y: f64, radius_m: f64) -> ObjectSnapshot {
        object(id, ObjectKind::Static, x, y, radius_m)
    }

    /// The admissibility checks, independently of the planner's own.
    fn assert_admissible(planner: &PathPlanner, d: &Detour) {
        let kappa_max = planner.vehicle.max_heading_rate_rad_s / planner.vehicle.speed_m_s;
        let required = planner.radius_safe_m + planner.params.clearance_margin_m;
        for u in d.spline.parameters(0.05) {
            assert!(d.spline.curvature(u).abs() <= kappa_max, "κ at {u}");
            let q = d.spline.point(u);
            for o in planner.known_obstacles() {
                assert!(o.distance_from(&q) >= required - 1e-9, "{} at {u}", o.id);
            }
        }
    }

    #[test]
    fn params_come_from_paper_yaml_and_are_validated() {
        let p = paper().params;
        assert_eq!(p.path_margin_m, 5.0);
        assert_eq!(p.clearance_margin_m, 6.0);
        assert_eq!(p.check_length_m, 200.0);
        assert_eq!((p.standoff_attempts, p.stretch_attempts), (3, 3));
        let bad = "/**:\n  ros__parameters:\n    path_planner: {clearance_margin_m: 5.0}\n";
        let e = PlannerParams::from_params(&paper_set(bad))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("path_planner.clearance_margin_m") && e.contains("override.yaml"),
            "{e}"
        );
        let bad = "/**:\n  ros__parameters:\n    path_planner: {stretch_attempts: 0}\n";
        let e = PlannerParams::from_params(&paper_set(bad))
            .unwrap_err()
            .to_string();
        assert!(e.contains("path_planner.stretch_attempts"), "{e}");
    }

    #[test]
    fn tangent_points_touch_the_circle_on_the_requested_side() {
        let c = Point2::new(0.0, 0.0);
        let from = Point2::new(-100.0, 0.0);
        for side in [1.0, -1.0] {
            let t = tangent_point(&c, 60.0, &from, &Vector2::new(0.0, side)).unwrap();
            assert!(((t - c).norm() - 60.0).abs() < 1e-9);
            assert!((t - c).dot(&(t - from)).abs() < 1e-6, "not a tangent");
            assert!(t.y * side > 0.0);
            // cos of the bearing from −x: 60/100.
            assert!((t.x + 36.0).abs() < 1e-9);
        }
        assert!(tangent_point(&c, 60.0, &Point2::new(-50.0, 0.0), &Vector2::y()).is_none());
    }

    #[test]
    fn nothing_blocking_leaves_the_reference_alone() {
        let mut pl = planner();
        let state = UavState::new(-100.0, 0.0, 0.0);
        // Surface 36 m from the path (R_s + path margin = 35 m), and a dynamic
        // object right on the path: neither is the outer layer's business.
        let sensed = [
            building(1, 0.0, 51.0, 15.0),
            object(2, ObjectKind::Dynamic, -30.0, 0.0, 5.0),
            object(3, ObjectKind::Uav, -40.0, 0.0, 0.0),
        ];
        let original: *const ClosedPath = pl.original();
        let up = pl.update(&state, &sensed);
        assert_eq!(up.outcome, Outcome::Clear);
        assert!(!up.replanned && up.revision == 0);
        assert!(std::ptr::eq(up.path, original));
        assert_eq!(
            pl.known_obstacles().map(|o| o.id).collect::<Vec<_>>(),
            vec![1]
        );
    }

    #[test]
    fn replans_once_then_keeps_the_detour_and_reverts_after_the_rejoin_point() {
        let mut pl = planner();
        let original: *const ClosedPath = pl.original();
        let sensed = [building(7, 0.0, 0.0, 15.0)];
        let mut state = UavState::new(-115.0, 0.0, 0.0);
        let up = pl.update(&state, &sensed);
        assert_eq!(up.outcome, Outcome::Replanned);
        assert!(up.replanned && up.revision == 1);
        let d = pl.detour().unwrap().clone();
        assert_admissible(&pl, &d);
        assert_eq!(d.obstacle_ids, vec![7]);
        // On a straight path both sides cost the same: the tie goes right.
        assert_eq!(d.side, Side::Right);
        assert!(d.subtargets.iter().all(|g| g.y < 0.0));
        // The reference starts at the UAV, along its heading.
        assert!((d.path.points()[0] - state.position()).norm() < 1e-9);
        assert!(d.spline.heading(0.0).abs() < 1e-12);
        // Following the detour: no replanning, the obstacle is remembered even
        // when not sensed.
        for k in 1..250 {
            let s = d.path.point_at(k as f64 * 1.9);
            state = UavState::new(s.x, s.y, d.path.heading_at(k as f64 * 1.9));
            let up = pl.update(&state, if k % 2 == 0 { &sensed } else { &[] });
            if k as f64 * 1.9 < d.spline_end_s_m {
                assert_eq!(up.outcome, Outcome::Clear, "step {k}");
                assert!(up.replanned && up.revision == 1);
            } else {
                assert_eq!(up.outcome, Outcome::Rejoined, "step {k}");
                assert!(!up.replanned && up.revision == 2);
                assert!(std::ptr::eq(up.path, original));
                return;
            }
        }
        panic!("never passed the rejoin point at s = {}", d.spline_end_s_m);
    }

    #[test]
    fn a_detour_the_uav_was_taken_away_from_is_abandoned() {
        let mut pl = planner();
        let original: *const ClosedPath = pl.original();
        let sensed = [building(7, 0.0, 0.0, 15.0)];
        let up = pl.update(&UavState::new(-115.0, 0.0, 0.0), &sensed);
        assert_eq!(up.outcome, Outcome::Replanned);
        let d = pl.detour().unwrap().clone();
        // Within abandon_distance_m of the spline: kept.
        let near = d.path.point_at(20.0) + Vector2::new(0.0, pl.params.abandon_distance_m - 5.0);
        let up = pl.update(&UavState::new(near.x, near.y, 0.0), &sensed);
        assert!(up.replanned && up.revision == 1, "{:?}", up.outcome);
        // Taken far to the left of it (another layer flew it away), past the
        // obstacle: back on the original path, which is no longer blocked ahead.
        let up = pl.update(&UavState::new(150.0, 120.0, 0.0), &sensed);
        assert!(!up.replanned && up.revision == 2, "{:?}", up.outcome);
        assert!(std::ptr::eq(up.path, original));
        // Taken away before the obstacle: abandoned and replanned from where it is.
        let mut pl = planner();
        pl.update(&UavState::new(-115.0, 0.0, 0.0), &sensed);
        let up = pl.update(&UavState::new(-100.0, 60.0, 0.0), &sensed);
        assert_eq!(up.outcome, Outcome::Replanned);
        let d2 = pl.detour().unwrap();
        assert!((d2.path.points()[0] - Point2::new(-100.0, 60.0)).norm() < 1e-9);
    }

    #[test]
    fn an_obstacle_beside_the_detour_is_gone_around_too() {
        let mut pl = planner();
        // A on the path; B just off it on the right, where a right detour round A
        // would pass (B alone does not block: surface 40 m from the path).
        let sensed = [building(1, 0.0, 0.0, 15.0), building(2, 10.0, -55.0, 15.0)];
        let up = pl.update(&UavState::new(-115.0, 0.0, 0.0), &sensed);
        assert_eq!(up.outcome, Outcome::Replanned);
        let d = pl.detour().unwrap();
        assert_admissible(&pl, d);
        assert!(d.min_clearance_m >= 30.0 + pl.params.clearance_margin_m);
        assert_eq!(d.side, Side::Left, "the right side is crowded");
    }

    #[test]
    fn obstacles_hit_by_every_simple_detour_join_the_group() {
        let mut pl = planner();
        // Neither side of A is free: B on the right, C on the left, each 25 m
        // (surface) from where a detour round A alone would pass.
        let sensed = [
            building(1, 0.0, 0.0, 15.0),
            building(2, 0.0, -100.0, 15.0),
            building(3, 0.0, 100.0, 15.0),
        ];
        let up = pl.update(&UavState::new(-190.0, 0.0, 0.0), &sensed);
        assert_eq!(up.outcome, Outcome::Replanned, "{:?}", up.outcome);
        let d = pl.detour().unwrap();
        assert_admissible(&pl, d);
        assert_eq!(d.obstacle_ids.len(), 2, "{:?}", d.obstacle_ids);
        assert!(
            d.max_deviation_m > 150.0,
            "round the outside of the second one"
        );
    }

    #[test]
    fn no_admissible_detour_keeps_the_reference_and_throttles_retries() {
        let mut pl = planner();
        // A wall across the path from y = −400 to 400 m.
        let wall: Vec<ObjectSnapshot> = (0..=20)
            .map(|i| building(i, 0.0, -400.0 + 40.0 * i as f64, 15.0))
            .collect();
        let state = UavState::new(-110.0, 0.0, 0.0);
        let up = pl.update(&state, &wall);
        assert!(
            matches!(
                up.outcome,
                Outcome::Blocked {
                    attempted: true,
                    ..
                }
            ),
            "{:?}",
            up.outcome
        );
        assert!(!up.replanned && up.revision == 0);
        let up = pl.update(&state, &wall);
        assert!(matches!(
            up.outcome,
            Outcome::Blocked {
                attempted: false,
                ..
            }
        ));
        // After retry_interval_s (1 s = 10 steps) it tries again.
        let attempts = (0..10)
            .map(|_| pl.update(&state, &wall).outcome)
            .filter(|o| {
                matches!(
                    o,
                    Outcome::Blocked {
                        attempted: true,
                        ..
                    }
                )
            })
            .count();
        assert_eq!(attempts, 1);
        assert!(pl.detour().is_none());
    }
}
