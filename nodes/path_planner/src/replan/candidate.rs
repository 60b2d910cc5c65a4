//! One candidate detour: the sub-targets for one side, group of obstacles and
//! attempt, the spline through them and the reference made from it, checked (the
//! placement rule and the admissibility of the [module doc](super)).

use hcas_core::kinematics::UavState;
use hcas_core::path::{check_points, ClosedPath, MAX_ABS_COORDINATE_M};
use nalgebra::{Point2, Vector2};
use parry2d_f64::query::PointQuery;
use parry2d_f64::shape::Polyline;

use super::detour::{Detour, Side};
use super::planner::PathPlanner;
use crate::bspline::CubicBSpline;

/// Why a candidate spline was rejected.
pub(super) enum Rejection {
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

/// Where a candidate rejoins the original path.
struct Rejoin {
    /// Its arc length on the original path \[m\].
    s_m: f64,
    point: Point2<f64>,
    /// The original path's direction there \[rad\].
    heading_rad: f64,
}

impl PathPlanner {
    /// Sub-targets, spline and reference for one side, group and attempt; checked.
    pub(super) fn candidate(
        &self,
        state: &UavState,
        leave_s_m: f64,
        side: Side,
        group: &[u32],
        standoff_m: f64,
        stretch_m: f64,
    ) -> Result<Detour, Rejection> {
        let p = state.position();
        let heading = Vector2::new(state.heading.cos(), state.heading.sin());
        let placed = self.place(leave_s_m, group, standoff_m);
        let rejoin = self.rejoin(leave_s_m, &placed, stretch_m)?;
        let targets = self.targets(&p, leave_s_m, side, &placed, &rejoin.point, stretch_m);
        let mut waypoints = thin(p, targets, &rejoin.point, self.min_gap_m());
        let subtargets = waypoints[1..].to_vec();
        waypoints.push(rejoin.point);
        let spline = CubicBSpline::interpolate(
            &waypoints,
            heading,
            Vector2::new(rejoin.heading_rad.cos(), rejoin.heading_rad.sin()),
        )
        .map_err(|_| Rejection::Infeasible)?;
        let (params, max_curvature) = self.curvature(&spline)?;
        let dense: Vec<Point2<f64>> = params.iter().map(|&u| spline.point(u)).collect();
        let min_clearance_m = self.clearance(&dense, group)?;
        let (path, spline_len) = self.reference_through(&dense, leave_s_m, rejoin.s_m)?;
        // The resampled spline part is what the tracker follows: check it too.
        let resampled = resampled_spline(&path, spline_len, rejoin.point);
        let resampled_clearance = self.clearance(&resampled, group)?;
        if let Some(id) = self.blocking_from(&path, 0.0, &p).into_iter().next() {
            return Err(Rejection::Obstacle(id));
        }
        Ok(Detour {
            path,
            spline,
            spline_end_s_m: spline_len,
            leave_s_m,
            rejoin_s_m: rejoin.s_m,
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

    /// The obstacles of `group`, each with its sub-target circle and the station and
    /// directions of its closest point on the original path.
    fn place(&self, leave_s_m: f64, group: &[u32], standoff_m: f64) -> Vec<Placed> {
        let pr = &self.params;
        group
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
            .collect()
    }

    /// The rejoin point, `rejoin_distance_m` + `stretch_m` beyond the last circle's far
    /// end; infeasible at half a lap or more.
    fn rejoin(
        &self,
        leave_s_m: f64,
        placed: &[Placed],
        stretch_m: f64,
    ) -> Result<Rejoin, Rejection> {
        let last_station = placed
            .iter()
            .map(|o| o.station_m + o.circle_m)
            .fold(f64::NEG_INFINITY, f64::max);
        let rejoin_station = last_station.max(0.0) + self.params.rejoin_distance_m + stretch_m;
        if rejoin_station >= self.original.length_m() / 2.0 {
            return Err(Rejection::Infeasible);
        }
        let s_m = (leave_s_m + rejoin_station).rem_euclid(self.original.length_m());
        Ok(Rejoin {
            s_m,
            point: self.original.point_at(s_m),
            heading_rad: self.original.heading_at(s_m),
        })
    }

    /// The smallest gap between waypoints \[m\]: `min_subtarget_gap_m`, V·T at least.
    fn min_gap_m(&self) -> f64 {
        self.params
            .min_subtarget_gap_m
            .max(self.vehicle.step_length_m())
    }

    /// The spline's interior waypoints with their stations, unordered: points of the
    /// original path every `min_gap` up to the departure point (when it lies ahead),
    /// then the sub-targets.
    fn targets(
        &self,
        p: &Point2<f64>,
        leave_s_m: f64,
        side: Side,
        placed: &[Placed],
        rejoin: &Point2<f64>,
        stretch_m: f64,
    ) -> Vec<(f64, Point2<f64>)> {
        let pr = &self.params;
        // Until the departure point the spline follows the original path through
        // its points, every `min_gap`; the entry tangents are seen from there.
        let min_gap = self.min_gap_m();
        let first_station = placed
            .iter()
            .map(|o| o.station_m - o.circle_m)
            .fold(f64::INFINITY, f64::min);
        let departure_station = first_station - pr.departure_distance_m - stretch_m;
        let from = if departure_station >= pr.min_subtarget_lead_m {
            self.original.point_at(leave_s_m + departure_station)
        } else {
            *p
        };
        let mut targets: Vec<(f64, Point2<f64>)> = Vec::new();
        let mut station = departure_station;
        while station >= pr.min_subtarget_lead_m {
            targets.push((station, self.original.point_at(leave_s_m + station)));
            station -= min_gap;
        }
        targets.extend(self.subtargets(leave_s_m, side, placed, &from, rejoin));
        targets
    }

    /// Each circle's entry (seen from `from`), abreast and exit (seen from `rejoin`)
    /// sub-targets on `side`, with their stations; those inside another circle or
    /// less than `min_subtarget_lead_m` ahead dropped.
    fn subtargets(
        &self,
        leave_s_m: f64,
        side: Side,
        placed: &[Placed],
        from: &Point2<f64>,
        rejoin: &Point2<f64>,
    ) -> Vec<(f64, Point2<f64>)> {
        let sigma = side.sign();
        let station_of = |g: &Point2<f64>| self.ahead_m(leave_s_m, self.original.project(g).s_m);
        let mut targets = Vec::new();
        for (k, o) in placed.iter().enumerate() {
            let side_normal = o.normal * sigma;
            let abreast = o.centre + side_normal * o.circle_m;
            let entry = tangent_point(&o.centre, o.circle_m, from, &side_normal)
                .filter(|g| (g - o.centre).dot(&o.tangent) < 0.0);
            let exit = tangent_point(&o.centre, o.circle_m, rejoin, &side_normal)
                .filter(|g| (g - o.centre).dot(&o.tangent) > 0.0);
            for g in [entry, Some(abreast), exit].into_iter().flatten() {
                let inside_other = placed
                    .iter()
                    .enumerate()
                    .any(|(m, q)| m != k && (g - q.centre).norm() < q.circle_m);
                let station = station_of(&g);
                if !inside_other && station >= self.params.min_subtarget_lead_m {
                    targets.push((station, g));
                }
            }
        }
        targets
    }

    /// The spline's sample parameters and its largest |κ|; infeasible when a sample
    /// is more curved than ω_max / V.
    fn curvature(&self, spline: &CubicBSpline) -> Result<(Vec<f64>, f64), Rejection> {
        let kappa_max = self.vehicle.max_heading_rate_rad_s / self.vehicle.speed_m_s;
        let params = spline
            .parameters(self.params.sample_step_m)
            .ok_or(Rejection::Infeasible)?;
        let mut max_curvature: f64 = 0.0;
        for &u in &params {
            let k = spline.curvature(u).abs();
            if k.is_nan() || k > kappa_max {
                return Err(Rejection::Infeasible);
            }
            max_curvature = max_curvature.max(k);
        }
        Ok((params, max_curvature))
    }

    /// The reference: the spline (its samples `dense`), then the original from the
    /// rejoin point around to where the detour leaves it; with the spline's length.
    fn reference_through(
        &self,
        dense: &[Point2<f64>],
        leave_s_m: f64,
        rejoin_s_m: f64,
    ) -> Result<(ClosedPath, f64), Rejection> {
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
        Ok((path, spline_len))
    }

    /// The smallest surface distance of the polyline through `points` from any
    /// known obstacle, or the violating obstacle (one outside `group` first).
    /// A polyline the geometry library cannot build or query (a point not finite, far
    /// or tiny) is infeasible; an obstacle at no finite place within
    /// [`MAX_ABS_COORDINATE_M`] is not measured (the library would panic on it).
    fn clearance(&self, points: &[Point2<f64>], group: &[u32]) -> Result<f64, Rejection> {
        let required = self.radius_safe_m + self.params.clearance_margin_m;
        if points.len() < 2 || check_points(points).is_err() {
            return Err(Rejection::Infeasible);
        }
        let polyline = Polyline::new(points.to_vec(), None);
        let placed = |p: &Point2<f64>| {
            p.x.abs() <= MAX_ABS_COORDINATE_M && p.y.abs() <= MAX_ABS_COORDINATE_M
        };
        let mut min = f64::INFINITY;
        let mut violator: Option<u32> = None;
        for o in self.known.values().filter(|o| placed(&o.position)) {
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

/// The waypoints from `p` through `targets` in station order: one closer than
/// `min_gap` to the previous waypoint is dropped (close pairs force curvature
/// reversals a cubic cannot make), and so are the last ones while closer than that
/// to `rejoin`.
fn thin(
    p: Point2<f64>,
    mut targets: Vec<(f64, Point2<f64>)>,
    rejoin: &Point2<f64>,
    min_gap: f64,
) -> Vec<Point2<f64>> {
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
    waypoints
}

/// The spline part of the reference `path` as resampled (its points up to
/// `spline_len`), ending at `rejoin`: what the tracker follows.
fn resampled_spline(path: &ClosedPath, spline_len: f64, rejoin: Point2<f64>) -> Vec<Point2<f64>> {
    path.points()
        .iter()
        .enumerate()
        .take_while(|(k, _)| *k as f64 * path.spacing_m() < spline_len)
        .map(|(_, q)| *q)
        .chain(std::iter::once(rejoin))
        .collect()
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
