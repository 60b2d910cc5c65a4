//! The outer layer of one UAV ([`PathPlanner`]): the static obstacles it knows, when
//! the reference is blocked, and the choice of side and attempt.

use std::collections::BTreeMap;

use hcas_core::kinematics::{UavState, VehicleParams};
use hcas_core::path::ClosedPath;
use hcas_core::{ObjectKind, ObjectSnapshot};
use nalgebra::Point2;

use super::candidate::Rejection;
use super::detour::{Detour, Side};
use super::params::PlannerParams;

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
    pub(super) params: PlannerParams,
    pub(super) vehicle: VehicleParams,
    pub(super) radius_safe_m: f64,
    pub(super) original: ClosedPath,
    detour: Option<Detour>,
    revision: u32,
    pub(super) known: BTreeMap<u32, ObjectSnapshot>,
    step: u64,
    /// After a failed attempt: the step of the next one and the obstacles that
    /// blocked.
    retry: Option<(u64, Vec<u32>)>,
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

    pub(super) fn blocking_from(
        &self,
        path: &ClosedPath,
        from_s_m: f64,
        at: &Point2<f64>,
    ) -> Vec<u32> {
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
    pub(super) fn ahead_m(&self, from_s_m: f64, s_m: f64) -> f64 {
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::replan::params::tests::paper;
    use hcas_test_support::{building, line, object};
    use nalgebra::Vector2;

    fn planner() -> PathPlanner {
        let p = paper();
        PathPlanner::new(line(), p.params, p.vehicle, p.radius_safe_m)
    }

    /// The admissibility checks, independently of the planner's own.
    fn assert_admissible(planner: &PathPlanner, d: &Detour) {
        let kappa_max = planner.vehicle.max_heading_rate_rad_s / planner.vehicle.speed_m_s;
        let required = planner.radius_safe_m + planner.params.clearance_margin_m;
        for u in d.spline.parameters(0.05).unwrap() {
            assert!(d.spline.curvature(u).abs() <= kappa_max, "κ at {u}");
            let q = d.spline.point(u);
            for o in planner.known_obstacles() {
                assert!(o.distance_from(&q) >= required - 1e-9, "{} at {u}", o.id);
            }
        }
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
    fn buildings_at_no_finite_place_beside_a_blocking_one_change_nothing() {
        // Found by fuzzing: a known obstacle at 1e300 m (or NaN) made the clearance
        // query of every candidate panic in the geometry library.
        let mut clean = planner();
        let mut hostile = planner();
        let state = UavState::new(-115.0, 0.0, 0.0);
        let blocking = building(7, 0.0, 0.0, 15.0);
        let up = clean.update(&state, &[blocking]);
        let expected = (up.outcome, up.revision, up.path.points().to_vec());
        let up = hostile.update(
            &state,
            &[
                blocking,
                building(8, 1e300, 0.0, 15.0),
                building(9, f64::NAN, 0.0, 15.0),
            ],
        );
        assert_eq!(
            (up.outcome, up.revision, up.path.points().to_vec()),
            expected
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
