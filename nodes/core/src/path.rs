//! Closed reference paths: a simple closed curve stored as a polyline sampled at
//! a uniform arc-length spacing (the project samples at V·T), with closest-point
//! queries through parry2d's polyline BVH.
//!
//! Arc length `s` \[m\] runs from vertex 0 in the path direction and wraps at
//! [`ClosedPath::length_m`]. The signed cross-track error is positive when the
//! point lies to the LEFT of the path direction.

use std::sync::Arc;

use nalgebra::{Point2, Vector2};
use parry2d_f64::query::{PointProjection, PointQueryWithLocation};
use parry2d_f64::shape::{CompositeShapeRef, Polyline, SegmentPointLocation};

use crate::angle::wrap_angle;

/// Errors building a path. The caller adds the file and key.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PathError {
    #[error("a closed path needs at least 3 distinct points, got {0}")]
    TooFewPoints(usize),
    #[error("corner {corner}: radius {radius_m} m needs {needed_m:.1} m of straight on each side, the shorter side gives {available_m:.1} m")]
    CornerTooTight {
        corner: usize,
        radius_m: f64,
        needed_m: f64,
        available_m: f64,
    },
    #[error("sample spacing must be > 0 m, got {0}")]
    BadSpacing(f64),
    #[error("point {0} is not finite")]
    NonFinite(usize),
    #[error("point {0} lies beyond {max:e} m of the origin", max = MAX_ABS_COORDINATE_M)]
    OutOfRange(usize),
    #[error("point {0} has a coordinate of magnitude below {min:e} m other than 0", min = MIN_ABS_COORDINATE_M)]
    Tiny(usize),
    #[error("{samples:.0} samples at a spacing of {spacing_m} m, more than {max} (a shorter path or a larger spacing)", max = MAX_SAMPLES)]
    TooManySamples { samples: f64, spacing_m: f64 },
}

/// Most samples of a path (a rounded corner's arc drawn at a quarter of the spacing
/// included): a `ReferencePath` message carries every sample, and a node refuses an
/// array of more than 100,000 elements (`hcas_stack::validate::MAX_ELEMENTS`).
pub const MAX_SAMPLES: usize = 100_000;

/// `samples` (a count computed in f64) if within [`MAX_SAMPLES`].
fn sample_count(samples: f64, spacing_m: f64) -> Result<usize, PathError> {
    if samples.is_finite() && samples <= MAX_SAMPLES as f64 {
        Ok(samples as usize)
    } else {
        Err(PathError::TooManySamples { samples, spacing_m })
    }
}

/// Largest |x|, |y| of a path point \[m\] (10,000 km: beyond any scenario; the
/// geometry library's bounding volumes overflow long before `f64::MAX`).
pub const MAX_ABS_COORDINATE_M: f64 = 1.0e7;

/// Smallest |x|, |y| of a path point other than 0 \[m\]: differences of smaller
/// (near-subnormal) coordinates overflow the bounding-volume build of the geometry
/// library, which then panics indexing its bins.
pub const MIN_ABS_COORDINATE_M: f64 = 1.0e-290;

/// Whether the geometry library can project `p` onto a path: finite and within
/// [`MAX_ABS_COORDINATE_M`] (it panics on others).
fn queryable(p: &Point2<f64>) -> bool {
    p.x.abs() <= MAX_ABS_COORDINATE_M && p.y.abs() <= MAX_ABS_COORDINATE_M
}

/// The first point that is not finite, lies beyond [`MAX_ABS_COORDINATE_M`] or has a
/// coordinate below [`MIN_ABS_COORDINATE_M`] other than 0: what the geometry library
/// cannot build a polyline of.
pub fn check_points(points: &[Point2<f64>]) -> Result<(), PathError> {
    let tiny = |v: f64| v != 0.0 && v.abs() < MIN_ABS_COORDINATE_M;
    for (i, p) in points.iter().enumerate() {
        if !(p.x.is_finite() && p.y.is_finite()) {
            return Err(PathError::NonFinite(i));
        }
        if p.x.abs() > MAX_ABS_COORDINATE_M || p.y.abs() > MAX_ABS_COORDINATE_M {
            return Err(PathError::OutOfRange(i));
        }
        if tiny(p.x) || tiny(p.y) {
            return Err(PathError::Tiny(i));
        }
    }
    Ok(())
}

/// Closest point of a path to a query point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    /// Arc length \[m\] of the closest point, in [0, length).
    pub s_m: f64,
    pub point: Point2<f64>,
    /// Path direction at the closest point [rad, from +x, CCW].
    pub heading_rad: f64,
    /// Signed distance \[m\]; positive left of the path direction.
    pub cross_track_m: f64,
}

/// A closed path sampled uniformly in arc length. Cloning is cheap: the samples and
/// their BVH are shared (a fleet's paths are held by the world, the metrics and each
/// UAV's planner).
#[derive(Debug, Clone)]
pub struct ClosedPath {
    spacing_m: f64,
    length_m: f64,
    /// The samples (its vertices, in order) and their segments' BVH.
    shape: Arc<Polyline>,
}

impl ClosedPath {
    /// Resamples the closed polygon through `vertices` (the last joins the first)
    /// at `spacing_m`, adjusted down so that the samples close evenly.
    pub fn from_polygon(vertices: &[Point2<f64>], spacing_m: f64) -> Result<Self, PathError> {
        if !(spacing_m.is_finite() && spacing_m > 0.0 && spacing_m <= MAX_ABS_COORDINATE_M) {
            return Err(PathError::BadSpacing(spacing_m));
        }
        check_points(vertices)?;
        let mut pts: Vec<Point2<f64>> = Vec::with_capacity(vertices.len());
        for v in vertices {
            if pts
                .last()
                .is_none_or(|p: &Point2<f64>| (p - v).norm() > 1e-9)
            {
                pts.push(*v);
            }
        }
        while pts.len() > 1 && (pts[0] - pts[pts.len() - 1]).norm() <= 1e-9 {
            pts.pop();
        }
        if pts.len() < 3 {
            return Err(PathError::TooFewPoints(pts.len()));
        }
        let n = pts.len();
        let mut cumulative = Vec::with_capacity(n + 1);
        let mut total = 0.0;
        cumulative.push(0.0);
        for i in 0..n {
            total += (pts[(i + 1) % n] - pts[i]).norm();
            cumulative.push(total);
        }
        let count = sample_count((total / spacing_m).round().max(3.0), spacing_m)?;
        let spacing = total / count as f64;
        let mut samples = Vec::with_capacity(count);
        let mut seg = 0;
        for k in 0..count {
            let s = k as f64 * spacing;
            while cumulative[seg + 1] < s {
                seg += 1;
            }
            let a = pts[seg];
            let b = pts[(seg + 1) % n];
            let len = cumulative[seg + 1] - cumulative[seg];
            let t = if len > 0.0 {
                (s - cumulative[seg]) / len
            } else {
                0.0
            };
            samples.push(a + (b - a) * t);
        }
        Ok(Self::from_samples(samples, spacing))
    }

    /// A polygon with every corner replaced by a circular arc of `corner_radius_m`
    /// (a fillet tangent to both sides), sampled at `spacing_m`.
    pub fn rounded_polygon(
        vertices: &[Point2<f64>],
        corner_radius_m: f64,
        spacing_m: f64,
    ) -> Result<Self, PathError> {
        let n = vertices.len();
        if n < 3 {
            return Err(PathError::TooFewPoints(n));
        }
        let mut dense = Vec::new();
        let mut arc_samples = 0.0;
        for i in 0..n {
            let prev = vertices[(i + n - 1) % n];
            let v = vertices[i];
            let next = vertices[(i + 1) % n];
            let d_in = (v - prev).normalize();
            let d_out = (next - v).normalize();
            let turn = d_in.perp(&d_out).atan2(d_in.dot(&d_out)); // signed, CCW positive
            let tangent = corner_radius_m * (turn.abs() / 2.0).tan();
            let available = ((v - prev).norm() / 2.0).min((next - v).norm() / 2.0);
            // A radius of exactly half the side (the arcs of two corners meeting at
            // its middle) is allowed, however the trigonometry rounds.
            if tangent > available * (1.0 + 1e-9) {
                return Err(PathError::CornerTooTight {
                    corner: i,
                    radius_m: corner_radius_m,
                    needed_m: tangent,
                    available_m: available,
                });
            }
            let start = v - d_in * tangent.min(available);
            if turn.abs() < 1e-9 {
                dense.push(v);
                continue;
            }
            let left = Vector2::new(-d_in.y, d_in.x) * turn.signum();
            let centre = start + left * corner_radius_m;
            let a0 = (start - centre).y.atan2((start - centre).x);
            let steps = (turn.abs() * corner_radius_m / (spacing_m / 4.0))
                .ceil()
                .max(2.0);
            arc_samples += steps;
            let steps = sample_count(arc_samples, spacing_m / 4.0).map(|_| steps as usize)?;
            for k in 0..=steps {
                let a = a0 + turn * k as f64 / steps as f64;
                dense.push(centre + Vector2::new(a.cos(), a.sin()) * corner_radius_m);
            }
        }
        Self::from_polygon(&dense, spacing_m)
    }

    /// The path through `points`, already uniformly `spacing_m` apart in arc length
    /// (the last joins the first): what [`ClosedPath::points`] and
    /// [`ClosedPath::spacing_m`] give back, so a path sent as a `ReferencePath`
    /// message is rebuilt exactly.
    pub fn from_uniform_samples(
        points: Vec<Point2<f64>>,
        spacing_m: f64,
    ) -> Result<Self, PathError> {
        if !(spacing_m.is_finite() && spacing_m > 0.0 && spacing_m <= MAX_ABS_COORDINATE_M) {
            return Err(PathError::BadSpacing(spacing_m));
        }
        if points.len() < 3 {
            return Err(PathError::TooFewPoints(points.len()));
        }
        check_points(&points)?;
        sample_count(points.len() as f64, spacing_m)?;
        Ok(Self::from_samples(points, spacing_m))
    }

    fn from_samples(points: Vec<Point2<f64>>, spacing_m: f64) -> Self {
        let n = points.len() as u32;
        let indices: Vec<[u32; 2]> = (0..n).map(|i| [i, (i + 1) % n]).collect();
        let length_m = spacing_m * points.len() as f64;
        let shape = Arc::new(Polyline::new(points, Some(indices)));
        Self {
            length_m,
            spacing_m,
            shape,
        }
    }

    /// Samples, uniformly `spacing_m` apart along the curve.
    pub fn points(&self) -> &[Point2<f64>] {
        self.shape.vertices()
    }

    pub fn spacing_m(&self) -> f64 {
        self.spacing_m
    }

    /// Length of one lap \[m\].
    pub fn length_m(&self) -> f64 {
        self.length_m
    }

    /// Point at arc length `s_m` (wrapped onto the lap).
    pub fn point_at(&self, s_m: f64) -> Point2<f64> {
        let (i, t) = self.segment_at(s_m);
        let a = self.points()[i];
        let b = self.points()[(i + 1) % self.points().len()];
        a + (b - a) * t
    }

    /// Path direction \[rad\] at arc length `s_m`: the direction of its segment.
    pub fn heading_at(&self, s_m: f64) -> f64 {
        let (i, _) = self.segment_at(s_m);
        self.segment_heading(i)
    }

    fn segment_heading(&self, i: usize) -> f64 {
        let d = self.points()[(i + 1) % self.points().len()] - self.points()[i];
        wrap_angle(d.y.atan2(d.x))
    }

    fn segment_at(&self, s_m: f64) -> (usize, f64) {
        let s = s_m.rem_euclid(self.length_m);
        let x = s / self.spacing_m;
        let i = (x.floor() as usize).min(self.points().len() - 1);
        (i, x - i as f64)
    }

    /// The closest point of the path to `p`. A `p` that is not finite, or lies beyond
    /// [`MAX_ABS_COORDINATE_M`], has no closest point: its projection is the first
    /// sample with a NaN cross-track offset (the geometry library would panic on it).
    pub fn project(&self, p: &Point2<f64>) -> Projection {
        if !queryable(p) {
            return Projection {
                s_m: 0.0,
                point: self.points()[0],
                heading_rad: self.segment_heading(0),
                cross_track_m: f64::NAN,
            };
        }
        let (proj, (segment, location)) = self.shape.project_local_point_and_get_location(p, false);
        self.projection(p, &proj, segment, location)
    }

    /// [`Self::project`] for a `p` known to lie near `near`, a point of the path
    /// (the projection of a point a step earlier, say): the same answer, found
    /// faster because no part of the path farther from `p` than `near` is
    /// searched.
    pub fn project_near(&self, p: &Point2<f64>, near: &Point2<f64>) -> Projection {
        // Widened so that round-off cannot exclude `near`'s own segment; the
        // search keeps the first closest segment it meets, as the unbounded one.
        let bound_m = (p - near).norm() * (1.0 + 1e-9) + 1e-9;
        let found = queryable(p)
            .then(|| {
                CompositeShapeRef(&*self.shape)
                    .project_local_point_and_get_location(p, bound_m, false)
            })
            .flatten();
        match found {
            Some((segment, (proj, location))) => self.projection(p, &proj, segment, location),
            None => self.project(p),
        }
    }

    fn projection(
        &self,
        p: &Point2<f64>,
        proj: &PointProjection,
        segment: u32,
        location: SegmentPointLocation,
    ) -> Projection {
        let i = segment as usize;
        let t = match location {
            SegmentPointLocation::OnVertex(0) => 0.0,
            SegmentPointLocation::OnVertex(_) => 1.0,
            SegmentPointLocation::OnEdge([_, b]) => b,
        };
        let heading = self.segment_heading(i);
        let dir = Vector2::new(heading.cos(), heading.sin());
        let offset = p - proj.point;
        let side = dir.perp(&offset);
        Projection {
            s_m: ((i as f64 + t) * self.spacing_m).rem_euclid(self.length_m),
            point: proj.point,
            heading_rad: heading,
            cross_track_m: offset.norm() * if side < 0.0 { -1.0 } else { 1.0 },
        }
    }

    /// The closest sample to `p` within `length_m` of path ahead of arc length
    /// `from_s_m`: its distance from `p` \[m\] and how far ahead it lies \[m\].
    /// Beyond one lap the samples repeat: at most one lap is searched.
    pub fn closest_ahead(&self, from_s_m: f64, length_m: f64, p: &Point2<f64>) -> (f64, f64) {
        let samples = (length_m / self.spacing_m).ceil();
        let lap = self.points().len();
        let samples = if samples > lap as f64 {
            lap
        } else {
            samples as usize
        };
        (0..=samples)
            .map(|j| {
                let ahead = j as f64 * self.spacing_m;
                ((self.point_at(from_s_m + ahead) - p).norm(), ahead)
            })
            .fold(
                (f64::INFINITY, 0.0),
                |best, c| if c.0 < best.0 { c } else { best },
            )
    }

    /// Unsigned distance \[m\] from `p` to the path.
    pub fn distance(&self, p: &Point2<f64>) -> f64 {
        self.project(p).cross_track_m.abs()
    }
}

#[cfg(test)]
mod tests {

    /// A 500 m triangle with corners rounded at 60 m, sampled at V·T.
    fn rounded_triangle() -> ClosedPath {
        ClosedPath::rounded_polygon(
            &[
                Point2::new(0.0, 0.0),
                Point2::new(500.0, 0.0),
                Point2::new(250.0, 430.0),
            ],
            60.0,
            1.9,
        )
        .unwrap()
    }

    #[test]
    fn clones_share_the_samples_and_answer_alike() {
        let p = rounded_triangle();
        let c = p.clone();
        // A fleet's paths are held three times (world, metrics, planner): one copy.
        assert!(std::ptr::eq(p.points().as_ptr(), c.points().as_ptr()));
        let q = Point2::new(260.0, -35.0);
        assert_eq!(c.project(&q), p.project(&q));
        assert_eq!(
            (c.length_m(), c.points().len()),
            (p.length_m(), p.points().len())
        );
    }

    #[test]
    fn projecting_near_a_known_point_gives_the_unbounded_projection() {
        // A rounded triangle and a hairpin (two legs 40 m apart, so the closest
        // point jumps between legs), sampled over a grid around them; `near` is
        // the projection of the previous grid point, the UAV's last projection or
        // any point of the path: the answer must not depend on it.
        let triangle = rounded_triangle();
        let hairpin = ClosedPath::rounded_polygon(
            &[
                Point2::new(0.0, 0.0),
                Point2::new(600.0, 0.0),
                Point2::new(600.0, 40.0),
                Point2::new(0.0, 40.0),
            ],
            15.0,
            1.9,
        )
        .unwrap();
        for path in [&triangle, &hairpin] {
            let mut near = path.points()[0];
            let mut compared = 0;
            for i in -30..=70 {
                for j in -20..=60 {
                    let p = Point2::new(i as f64 * 9.7 - 30.0, j as f64 * 8.3 - 40.0);
                    let exact = path.project(&p);
                    assert_eq!(path.project_near(&p, &near), exact, "{p} near {near}");
                    assert_eq!(path.project_near(&p, &exact.point), exact, "{p}");
                    near = exact.point;
                    compared += 1;
                }
            }
            assert_eq!(compared, 101 * 81);
        }
        // Outside the coordinate range: the same NaN answer as `project`.
        let far = Point2::new(f64::INFINITY, 0.0);
        assert!(triangle
            .project_near(&far, &triangle.points()[3])
            .cross_track_m
            .is_nan());
    }

    #[test]
    fn more_samples_than_a_message_carries_are_an_error_before_any_allocation() {
        // A 10,000 km square at 1.9 m: 2·10⁷ samples (and a parry BVH over them).
        let huge = [
            Point2::new(-5e6, -5e6),
            Point2::new(5e6, -5e6),
            Point2::new(5e6, 5e6),
            Point2::new(-5e6, 5e6),
        ];
        assert!(matches!(
            ClosedPath::from_polygon(&huge, 1.9).unwrap_err(),
            PathError::TooManySamples { .. }
        ));
        // Corner arcs drawn at a quarter of a 1 µm spacing.
        let triangle = [
            Point2::new(0.0, 0.0),
            Point2::new(500.0, 0.0),
            Point2::new(250.0, 430.0),
        ];
        let e = ClosedPath::rounded_polygon(&triangle, 60.0, 1e-6).unwrap_err();
        assert!(e.to_string().contains("more than 100000"), "{e}");
        let line: Vec<Point2<f64>> = (0..=MAX_SAMPLES)
            .map(|i| Point2::new(i as f64, (i % 2) as f64))
            .collect();
        assert!(matches!(
            ClosedPath::from_uniform_samples(line, 1.0).unwrap_err(),
            PathError::TooManySamples { .. }
        ));
        // The same corners at V·T build.
        ClosedPath::rounded_polygon(&triangle, 60.0, 1.9).unwrap();
    }

    #[test]
    fn non_finite_or_far_points_are_errors_and_never_panic() {
        let far = vec![
            Point2::new(0.0, 0.0),
            Point2::new(1e300, 0.0),
            Point2::new(0.0, 10.0),
        ];
        assert_eq!(
            ClosedPath::from_uniform_samples(far.clone(), 1.0).unwrap_err(),
            PathError::OutOfRange(1)
        );
        assert_eq!(
            ClosedPath::from_polygon(&far, 1.0).unwrap_err(),
            PathError::OutOfRange(1)
        );
        let mut nan = far;
        nan[1].x = f64::NAN;
        assert_eq!(
            ClosedPath::from_polygon(&nan, 1.0).unwrap_err(),
            PathError::NonFinite(1)
        );
        let square = [
            Point2::new(0.0, 0.0),
            Point2::new(100.0, 0.0),
            Point2::new(100.0, 100.0),
            Point2::new(0.0, 100.0),
        ];
        let path = ClosedPath::from_polygon(&square, 1.0).unwrap();
        for p in [
            Point2::new(f64::NAN, 0.0),
            Point2::new(0.0, f64::INFINITY),
            Point2::new(1e300, -1e300),
        ] {
            let q = path.project(&p);
            assert!(q.cross_track_m.is_nan(), "{p:?}: {q:?}");
            assert!(path.distance(&p).is_nan());
        }
        // A finite point nearby projects as before.
        assert!((path.distance(&Point2::new(50.0, -3.0)) - 3.0).abs() < 1e-9);
    }
    use super::*;
    use std::f64::consts::PI;

    fn square() -> Vec<Point2<f64>> {
        vec![
            Point2::new(0.0, 0.0),
            Point2::new(100.0, 0.0),
            Point2::new(100.0, 100.0),
            Point2::new(0.0, 100.0),
        ]
    }

    #[test]
    fn polygon_samples_evenly_and_closes() {
        let p = ClosedPath::from_polygon(&square(), 1.9).unwrap();
        assert!((p.length_m() - 400.0).abs() < 1e-9);
        assert_eq!(p.points().len(), 211);
        assert!((p.spacing_m() - 400.0 / 211.0).abs() < 1e-12);
        assert!((p.point_at(400.0 + 50.0) - Point2::new(50.0, 0.0)).norm() < 1e-9);
        assert!((p.heading_at(150.0) - PI / 2.0).abs() < 1e-9);
    }

    #[test]
    fn projection_gives_arc_length_and_signed_offset() {
        let p = ClosedPath::from_polygon(&square(), 1.0).unwrap();
        let left = p.project(&Point2::new(30.0, 4.0)); // inside the CCW square: left
        assert!((left.s_m - 30.0).abs() < 1e-9 && (left.cross_track_m - 4.0).abs() < 1e-9);
        let right = p.project(&Point2::new(30.0, -4.0));
        assert!((right.cross_track_m + 4.0).abs() < 1e-9);
        assert!((p.project(&Point2::new(104.0, 20.0)).s_m - 120.0).abs() < 1e-9);
    }

    #[test]
    fn closest_ahead_looks_only_ahead() {
        let p = ClosedPath::from_polygon(&square(), 1.0).unwrap();
        // From s = 10 on the bottom edge, the point (60, 5) is closest at s = 60.
        let (d, ahead) = p.closest_ahead(10.0, 100.0, &Point2::new(60.0, 5.0));
        assert!((d - 5.0).abs() < 1e-9 && (ahead - 50.0).abs() < 1e-9);
        // The point (5, 5) lies behind s = 10: the best ahead is the first sample.
        let (d, ahead) = p.closest_ahead(10.0, 30.0, &Point2::new(5.0, 5.0));
        assert!((d - 50f64.sqrt()).abs() < 1e-9 && ahead == 0.0);
    }

    #[test]
    fn rounded_corners_are_tangent_arcs() {
        let r = 20.0;
        let p = ClosedPath::rounded_polygon(&square(), r, 0.5).unwrap();
        // Each 90° corner trades 2r of straight for a quarter circle.
        let expected = 400.0 - 4.0 * (2.0 * r - PI * r / 2.0);
        assert!((p.length_m() - expected).abs() < 0.05, "{}", p.length_m());
        // Points near the corner lie on the circle centred (r, r) inward from (0,0).
        let centre = Point2::new(100.0 - r, 100.0 - r);
        for q in p
            .points()
            .iter()
            .filter(|q| q.x > 100.0 - r + 1.0 && q.y > 100.0 - r + 1.0)
        {
            assert!(((q - centre).norm() - r).abs() < 0.01);
        }
        assert!(matches!(
            ClosedPath::rounded_polygon(&square(), 60.0, 1.0),
            Err(PathError::CornerTooTight { .. })
        ));
        assert_eq!(
            ClosedPath::from_polygon(&square()[..2], 1.0).unwrap_err(),
            PathError::TooFewPoints(2)
        );
    }

    #[test]
    fn a_corner_radius_of_exactly_half_the_side_is_a_circle() {
        // A square of side 120 m, turned so that its coordinates round: each arc of
        // radius 60 m ends in the middle of a side; the path is the 60 m circle.
        let (r, side) = (60.0, 120.0);
        let turned: Vec<Point2<f64>> = [(0.0, 0.0), (side, 0.0), (side, side), (0.0, side)]
            .iter()
            .map(|&(x, y)| {
                let (s, c) = (0.3f64).sin_cos();
                Point2::new(13.7 + c * x - s * y, -4.1 + s * x + c * y)
            })
            .collect();
        let p = ClosedPath::rounded_polygon(&turned, r, 0.5).expect("radius = half the side");
        assert!(
            (p.length_m() - 2.0 * PI * r).abs() < 0.05,
            "{}",
            p.length_m()
        );
        let centre = Point2::new(
            turned.iter().map(|q| q.x).sum::<f64>() / 4.0,
            turned.iter().map(|q| q.y).sum::<f64>() / 4.0,
        );
        for q in p.points() {
            assert!(((q - centre).norm() - r).abs() < 0.01, "{q}");
        }
        // A millimetre more is too tight.
        assert!(matches!(
            ClosedPath::rounded_polygon(&turned, r + 0.001, 0.5),
            Err(PathError::CornerTooTight { .. })
        ));
    }

    #[test]
    fn closest_ahead_searches_at_most_one_lap() {
        let p = ClosedPath::from_polygon(&square(), 1.0).unwrap();
        let q = Point2::new(60.0, 5.0);
        // 1.14e44 m ahead took for ever (a sample every metre).
        assert_eq!(
            p.closest_ahead(0.0, 1.14e44, &q),
            p.closest_ahead(0.0, 400.0, &q)
        );
        assert_eq!(
            p.closest_ahead(0.0, f64::INFINITY, &q),
            p.closest_ahead(0.0, 400.0, &q)
        );
        assert_eq!(
            p.closest_ahead(0.0, f64::NAN, &q),
            p.closest_ahead(0.0, 0.0, &q)
        );
    }

    #[test]
    fn near_subnormal_coordinates_are_an_error_not_a_panic() {
        // The geometry library's bounding-volume build indexed bin usize::MAX.
        let samples = vec![
            Point2::new(0.0, 0.0),
            Point2::new(0.0, 0.0),
            Point2::new(2.2250738585072014e-308, 0.0),
        ];
        assert_eq!(
            ClosedPath::from_uniform_samples(samples, 1.9).unwrap_err(),
            PathError::Tiny(2)
        );
        let mut v = square();
        v[1].y = -1e-300;
        assert_eq!(
            ClosedPath::from_polygon(&v, 1.0).unwrap_err(),
            PathError::Tiny(1)
        );
        v[1].y = -1e-17;
        assert!(ClosedPath::from_polygon(&v, 1.0).is_ok());
    }
}
