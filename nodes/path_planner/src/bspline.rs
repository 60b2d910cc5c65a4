//! Planar cubic B-splines: evaluation, first and second derivatives, signed
//! curvature, and interpolation through waypoints with prescribed end tangents.
//!
//! Frame: planar ENU, metres (`x` east, `y` north); directions and headings are
//! measured from +x, counter-clockwise positive.
//!
//! # Interpolation
//!
//! Given waypoints `Q₀ … Qₙ` and unit end directions `d₀`, `dₙ`, the curve
//! `C(u) = Σᵢ Nᵢ,₃(u) Pᵢ` (The NURBS Book, Piegl & Tiller, §9.2.2, "end derivatives
//! specified") is built with
//!
//! - the **chord-length parameter**: `ū₀ = 0`, `ū_k = ū_{k−1} + |Q_k − Q_{k−1}|`, so
//!   `u` runs over `[0, L_chord]` in metres and `|C′(u)| ≈ 1`;
//! - the **clamped knot vector** `[ū₀ ×4, ū₁, …, ū_{n−1}, ūₙ ×4]`, giving `n + 3`
//!   control points;
//! - the `n + 3` linear conditions `C(ū_k) = Q_k` (k = 0…n), `C′(ū₀) = v₀ d₀`,
//!   `C′(ūₙ) = vₙ dₙ`, solved at once for both coordinates by LU decomposition
//!   (nalgebra).
//!
//! The curve leaves `Q₀` exactly along `d₀` and arrives at `Qₙ` exactly along `dₙ`
//! (G¹ continuity with what comes before and after). The end speeds
//! `v = 1 / cos²(ψ/2)` (ψ: the angle between the end direction and the end chord,
//! capped at π/2) are the handles of the Bézier approximation of a circular arc:
//! two waypoints with end directions symmetric about their chord give that arc
//! (radial error < 0.03 % of the radius for a quarter circle), and in general an
//! end segment that must turn spreads the turn over the segment instead of
//! bending hard at its end. Along a straight chord (ψ = 0) the speed is 1, the
//! rate of the chord-length parameter.
//!
//! Curvature `κ = (x′y″ − y′x″) / |C′|³` [1/m] is signed: positive when the curve
//! turns left (counter-clockwise).

use hcas_core::path::MAX_SAMPLES;
use nalgebra::{DMatrix, Point2, Vector2};

/// Why an interpolating spline could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SplineError {
    #[error("interpolation needs at least 2 waypoints, got {0}")]
    TooFewPoints(usize),
    #[error("waypoint {0} is not finite")]
    NonFinitePoint(usize),
    #[error("waypoint {0} coincides with the next one")]
    CoincidentPoints(usize),
    #[error("the {0} direction must be a finite, non-zero vector")]
    BadDirection(&'static str),
    #[error("the interpolation system is singular")]
    Singular,
}

/// A clamped cubic B-spline in the plane, parameterised by `u` [m of chord length]
/// over [`CubicBSpline::domain`].
#[derive(Debug, Clone, PartialEq)]
pub struct CubicBSpline {
    curve: Curve,
    first: Curve,
    second: Curve,
}

impl CubicBSpline {
    /// The cubic through `waypoints` (in order) leaving the first along
    /// `start_direction` and arriving at the last along `end_direction` (any
    /// length; only the direction is used). See the module doc.
    pub fn interpolate(
        waypoints: &[Point2<f64>],
        start_direction: Vector2<f64>,
        end_direction: Vector2<f64>,
    ) -> Result<Self, SplineError> {
        if waypoints.len() < 2 {
            return Err(SplineError::TooFewPoints(waypoints.len()));
        }
        if let Some(i) = waypoints
            .iter()
            .position(|q| !(q.x.is_finite() && q.y.is_finite()))
        {
            return Err(SplineError::NonFinitePoint(i));
        }
        let d0 = unit(start_direction).ok_or(SplineError::BadDirection("start"))?;
        let dn = unit(end_direction).ok_or(SplineError::BadDirection("end"))?;

        let n = waypoints.len() - 1;
        let mut params = Vec::with_capacity(n + 1);
        params.push(0.0);
        for k in 1..=n {
            let chord = (waypoints[k] - waypoints[k - 1]).norm();
            if chord <= 1e-9 {
                return Err(SplineError::CoincidentPoints(k - 1));
            }
            params.push(params[k - 1] + chord);
        }
        let end = params[n];
        let d0 = d0 * arc_speed(&d0, &(waypoints[1] - waypoints[0]));
        let dn = dn * arc_speed(&dn, &(waypoints[n] - waypoints[n - 1]));
        let mut knots = vec![0.0; 4];
        knots.extend_from_slice(&params[1..n]);
        knots.extend_from_slice(&[end; 4]);

        let count = n + 3;
        let mut a = DMatrix::<f64>::zeros(count, count);
        let mut b = DMatrix::<f64>::zeros(count, 2);
        let mut set_rhs = |row: usize, v: Vector2<f64>| {
            b[(row, 0)] = v.x;
            b[(row, 1)] = v.y;
        };
        // C(0) = Q₀ and C′(0) = 3 (P₁ − P₀) / (t₄ − t₁) = v₀ d₀.
        a[(0, 0)] = 1.0;
        set_rhs(0, waypoints[0].coords);
        let c0 = 3.0 / (knots[4] - knots[1]);
        a[(1, 0)] = -c0;
        a[(1, 1)] = c0;
        set_rhs(1, d0);
        // Interior waypoints: C(ū_k) = Q_k.
        for k in 1..n {
            let span = find_span(&knots, 3, count, params[k]);
            let basis = basis_functions(&knots, 3, span, params[k]);
            for (j, value) in basis.iter().enumerate() {
                a[(k + 1, span - 3 + j)] = *value;
            }
            set_rhs(k + 1, waypoints[k].coords);
        }
        // C′(L) = 3 (P_{N−1} − P_{N−2}) / (t_{N+2} − t_{N−1}) = vₙ dₙ and C(L) = Qₙ.
        let cn = 3.0 / (knots[count + 2] - knots[count - 1]);
        a[(count - 2, count - 2)] = -cn;
        a[(count - 2, count - 1)] = cn;
        set_rhs(count - 2, dn);
        a[(count - 1, count - 1)] = 1.0;
        set_rhs(count - 1, waypoints[n].coords);

        let solution = a.lu().solve(&b).ok_or(SplineError::Singular)?;
        if solution.iter().any(|v| !v.is_finite()) {
            return Err(SplineError::Singular);
        }
        let control = (0..count)
            .map(|i| Vector2::new(solution[(i, 0)], solution[(i, 1)]))
            .collect();
        Ok(Self::from_curve(Curve {
            degree: 3,
            knots,
            control,
        }))
    }

    fn from_curve(curve: Curve) -> Self {
        let first = curve.derivative();
        let second = first.derivative();
        Self {
            curve,
            first,
            second,
        }
    }

    /// The parameter range `(0, L_chord)` \[m\].
    pub fn domain(&self) -> (f64, f64) {
        let k = &self.curve.knots;
        (k[0], k[k.len() - 1])
    }

    /// The knot vector (clamped: the first and last four knots repeat).
    pub fn knots(&self) -> &[f64] {
        &self.curve.knots
    }

    /// The control points \[m\].
    pub fn control_points(&self) -> Vec<Point2<f64>> {
        self.curve
            .control
            .iter()
            .map(|c| Point2::from(*c))
            .collect()
    }

    /// `C(u)` \[m\]; `u` is clamped to the domain.
    pub fn point(&self, u: f64) -> Point2<f64> {
        Point2::from(self.curve.eval(u))
    }

    /// `C′(u)` [m/m, dimensionless].
    pub fn derivative(&self, u: f64) -> Vector2<f64> {
        self.first.eval(u)
    }

    /// `C″(u)` [1/m].
    pub fn second_derivative(&self, u: f64) -> Vector2<f64> {
        self.second.eval(u)
    }

    /// Direction of travel at `u` [rad, from +x, CCW].
    pub fn heading(&self, u: f64) -> f64 {
        let d = self.derivative(u);
        d.y.atan2(d.x)
    }

    /// Signed curvature at `u` [1/m], positive turning left (CCW).
    pub fn curvature(&self, u: f64) -> f64 {
        let d1 = self.derivative(u);
        let d2 = self.second_derivative(u);
        d1.perp(&d2) / d1.norm().powi(3)
    }

    /// Parameters from the start to the end (both included), evenly spaced at most
    /// `max_step` [m of parameter] apart (at least the two ends); `None` when that
    /// takes more than [`MAX_SAMPLES`] (a spline no path message could carry, or a
    /// non-finite domain or step).
    pub fn parameters(&self, max_step: f64) -> Option<Vec<f64>> {
        let (u0, u1) = self.domain();
        let count = ((u1 - u0) / max_step).ceil();
        if count.is_nan() || count > MAX_SAMPLES as f64 {
            return None;
        }
        let count = count.max(1.0) as usize;
        let params = (0..=count)
            .map(|i| {
                if i == count {
                    u1
                } else {
                    u0 + (u1 - u0) * i as f64 / count as f64
                }
            })
            .collect();
        Some(params)
    }
}

/// The end speed `|C′|` that makes an end segment the Bézier approximation of the
/// circular arc tangent to `direction` through the chord: `1 / cos²(ψ/2)`, ψ the
/// angle between direction and chord (capped at π/2, speed ≤ 2).
fn arc_speed(direction: &Vector2<f64>, chord: &Vector2<f64>) -> f64 {
    let psi = direction
        .perp(chord)
        .atan2(direction.dot(chord))
        .abs()
        .min(std::f64::consts::FRAC_PI_2);
    1.0 / (psi / 2.0).cos().powi(2)
}

fn unit(v: Vector2<f64>) -> Option<Vector2<f64>> {
    let n = v.norm();
    (n.is_finite() && n > 1e-12).then(|| v / n)
}

/// A clamped B-spline of any degree with vector coefficients (the curve and its
/// hodographs).
#[derive(Debug, Clone, PartialEq)]
struct Curve {
    degree: usize,
    knots: Vec<f64>,
    control: Vec<Vector2<f64>>,
}

impl Curve {
    fn eval(&self, u: f64) -> Vector2<f64> {
        let n = self.control.len();
        let u = u.clamp(self.knots[0], self.knots[self.knots.len() - 1]);
        let span = find_span(&self.knots, self.degree, n, u);
        let basis = basis_functions(&self.knots, self.degree, span, u);
        basis[..=self.degree]
            .iter()
            .enumerate()
            .map(|(j, b)| self.control[span - self.degree + j] * *b)
            .sum()
    }

    /// The hodograph (degree ≥ 1): degree p − 1, knots without the first and the
    /// last, coefficients `p (P_{i+1} − P_i) / (t_{i+p+1} − t_{i+1})`.
    fn derivative(&self) -> Curve {
        let p = self.degree;
        debug_assert!(p >= 1, "the hodograph of a degree-0 curve");
        let control = (0..self.control.len() - 1)
            .map(|i| {
                let dt = self.knots[i + p + 1] - self.knots[i + 1];
                if dt > 0.0 {
                    (self.control[i + 1] - self.control[i]) * (p as f64 / dt)
                } else {
                    Vector2::zeros()
                }
            })
            .collect();
        Curve {
            degree: p - 1,
            knots: self.knots[1..self.knots.len() - 1].to_vec(),
            control,
        }
    }
}

/// The knot span `k` (p ≤ k < n) with `t_k ≤ u < t_{k+1}`; the last span for the
/// end of the domain (The NURBS Book, A2.1).
fn find_span(knots: &[f64], degree: usize, count: usize, u: f64) -> usize {
    if u >= knots[count] {
        return count - 1;
    }
    if u <= knots[degree] {
        return degree;
    }
    // The last k with t_k ≤ u, among k in [p, n).
    let k = knots[..count].partition_point(|t| *t <= u) - 1;
    k.max(degree)
}

/// The `p + 1` non-zero basis functions `N_{k−p…k, p}(u)` (The NURBS Book, A2.2),
/// for degree p ≤ 3, in the first `p + 1` entries.
fn basis_functions(knots: &[f64], degree: usize, span: usize, u: f64) -> [f64; 4] {
    let mut n = [0.0; 4];
    let mut left = [0.0; 4];
    let mut right = [0.0; 4];
    n[0] = 1.0;
    for j in 1..=degree {
        left[j] = u - knots[span + 1 - j];
        right[j] = knots[span + j] - u;
        let mut saved = 0.0;
        for r in 0..j {
            let temp = n[r] / (right[r + 1] + left[j - r]);
            n[r] = saved + right[r + 1] * temp;
            saved = left[j - r] * temp;
        }
        n[j] = saved;
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn pts(v: &[[f64; 2]]) -> Vec<Point2<f64>> {
        v.iter().map(|p| Point2::new(p[0], p[1])).collect()
    }

    fn angle_between(a: Vector2<f64>, b: Vector2<f64>) -> f64 {
        a.perp(&b).atan2(a.dot(&b)).abs()
    }

    #[test]
    fn passes_through_waypoints_with_the_requested_end_tangents() {
        let waypoints = pts(&[
            [0.0, 0.0],
            [40.0, 15.0],
            [70.0, 45.0],
            [110.0, 40.0],
            [160.0, 0.0],
        ]);
        let d0 = Vector2::new(1.0, -0.2);
        let dn = Vector2::new(0.3, -1.0);
        let s = CubicBSpline::interpolate(&waypoints, d0 * 7.0, dn).unwrap();
        assert_eq!(s.control_points().len(), waypoints.len() + 2);
        // The chord-length parameters of the waypoints.
        let mut u = 0.0;
        for (k, q) in waypoints.iter().enumerate() {
            if k > 0 {
                u += (waypoints[k] - waypoints[k - 1]).norm();
            }
            assert!(
                (s.point(u) - q).norm() < 1e-9,
                "waypoint {k}: {}",
                s.point(u)
            );
        }
        let (u0, u1) = s.domain();
        assert_eq!(u0, 0.0);
        assert!((u1 - u).abs() < 1e-12);
        // End derivatives: the requested directions, at the arc speeds 1/cos²(ψ/2).
        let speed = |d: Vector2<f64>, chord: Vector2<f64>| {
            let psi = d.perp(&chord).atan2(d.dot(&chord)).abs();
            1.0 / (psi / 2.0).cos().powi(2)
        };
        let v0 = speed(d0, waypoints[1] - waypoints[0]);
        let vn = speed(dn, waypoints[4] - waypoints[3]);
        assert!(v0 > 1.0 && vn > 1.0);
        assert!((s.derivative(u0) - d0.normalize() * v0).norm() < 1e-9);
        assert!((s.derivative(u1) - dn.normalize() * vn).norm() < 1e-9);
        assert!(angle_between(s.derivative(u0), d0) < 1e-12);
        assert!(angle_between(s.derivative(u1), dn) < 1e-12);
        assert!((s.heading(u0) - d0.y.atan2(d0.x)).abs() < 1e-12);
        assert!((s.heading(u1) - dn.y.atan2(dn.x)).abs() < 1e-9);
    }

    #[test]
    fn a_spline_too_finely_sampled_has_no_parameters() {
        // Found by fuzzing: a sample step that makes the count overflow asked for
        // usize::MAX samples ("capacity overflow" inside the planner).
        let s = CubicBSpline::interpolate(
            &pts(&[[0.0, 0.0], [30.0, 0.0]]),
            Vector2::new(1.0, 0.0),
            Vector2::new(1.0, 0.0),
        )
        .unwrap();
        assert_eq!(s.parameters(1e-300), None);
        assert_eq!(s.parameters(f64::NAN), None);
        assert_eq!(s.parameters(0.0), None);
        let (u0, u1) = s.domain();
        let step = (u1 - u0) / MAX_SAMPLES as f64;
        let n = s.parameters(step * 1.001).map(|u| u.len()).unwrap();
        assert!(n > MAX_SAMPLES * 99 / 100 && n <= MAX_SAMPLES + 1, "{n}");
        assert_eq!(s.parameters(step / 2.0), None);
    }

    #[test]
    fn two_points_give_the_circular_arc() {
        // A quarter circle of radius 30/√2 from (0, 0) to (30, 0), centre (15, −15).
        let s = CubicBSpline::interpolate(
            &pts(&[[0.0, 0.0], [30.0, 0.0]]),
            Vector2::new(1.0, 1.0),
            Vector2::new(1.0, -1.0),
        )
        .unwrap();
        assert_eq!(s.control_points().len(), 4);
        let centre = Point2::new(15.0, -15.0);
        let r = 15.0 * 2f64.sqrt();
        for u in s.parameters(0.1).unwrap() {
            assert!(
                ((s.point(u) - centre).norm() - r).abs() < 3e-4 * r,
                "at {u}"
            );
            assert!((s.curvature(u) + 1.0 / r).abs() < 0.03 / r, "κ at {u}");
        }
        // Symmetric arch: apex at mid-parameter, heading 0 there.
        assert!(s.heading(15.0).abs() < 1e-9);
    }

    #[test]
    fn straight_waypoints_give_a_straight_line() {
        let s = CubicBSpline::interpolate(
            &pts(&[[0.0, 0.0], [10.0, 10.0], [25.0, 25.0], [40.0, 40.0]]),
            Vector2::new(1.0, 1.0),
            Vector2::new(2.0, 2.0),
        )
        .unwrap();
        for u in s.parameters(0.5).unwrap() {
            let p = s.point(u);
            assert!((p.x - p.y).abs() < 1e-9 && s.curvature(u).abs() < 1e-9);
            // Chord-length parameter at unit speed: u is arc length.
            assert!((p.coords.norm() - u).abs() < 1e-9);
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let s = CubicBSpline::interpolate(
            &pts(&[[0.0, 0.0], [25.0, 10.0], [50.0, 30.0], [90.0, 35.0]]),
            Vector2::new(1.0, 0.0),
            Vector2::new(1.0, 0.0),
        )
        .unwrap();
        let h = 1e-5;
        for &u in &[0.3, 10.0, 26.9, 27.0, 40.0, 70.0, 95.0] {
            let fd1 = (s.point(u + h) - s.point(u - h)) / (2.0 * h);
            let fd2 = (s.derivative(u + h) - s.derivative(u - h)) / (2.0 * h);
            assert!((fd1 - s.derivative(u)).norm() < 1e-6, "C′ at {u}");
            assert!((fd2 - s.second_derivative(u)).norm() < 1e-5, "C″ at {u}");
        }
    }

    #[test]
    fn curvature_of_a_near_circle_is_its_inverse_radius() {
        // Waypoints on a circle of radius 50, every 15°, tangents of the circle.
        let r = 50.0;
        let waypoints: Vec<Point2<f64>> = (0..=12)
            .map(|i| {
                let a = i as f64 * PI / 12.0;
                Point2::new(r * a.cos(), r * a.sin())
            })
            .collect();
        let s =
            CubicBSpline::interpolate(&waypoints, Vector2::new(0.0, 1.0), Vector2::new(0.0, -1.0))
                .unwrap();
        for u in s.parameters(0.5).unwrap() {
            let p = s.point(u);
            assert!((p.coords.norm() - r).abs() < 0.01, "radius at {u}");
            // Counter-clockwise: positive curvature.
            assert!(
                (s.curvature(u) - 1.0 / r).abs() < 2e-4,
                "κ at {u}: {}",
                s.curvature(u)
            );
        }
        // The mirrored (clockwise) arc has negative curvature.
        let mirrored: Vec<Point2<f64>> = waypoints.iter().map(|p| Point2::new(p.x, -p.y)).collect();
        let m =
            CubicBSpline::interpolate(&mirrored, Vector2::new(0.0, -1.0), Vector2::new(0.0, 1.0))
                .unwrap();
        assert!((m.curvature(40.0) + 1.0 / r).abs() < 2e-4);
    }

    #[test]
    fn parameters_cover_the_domain() {
        let s = CubicBSpline::interpolate(
            &pts(&[[0.0, 0.0], [10.0, 0.0], [20.0, 5.0]]),
            Vector2::new(1.0, 0.0),
            Vector2::new(1.0, 0.5),
        )
        .unwrap();
        let u = s.parameters(0.3).unwrap();
        let (u0, u1) = s.domain();
        assert_eq!((u[0], *u.last().unwrap()), (u0, u1));
        assert!(u
            .windows(2)
            .all(|w| w[1] > w[0] && w[1] - w[0] <= 0.3 + 1e-12));
    }

    #[test]
    fn rejects_bad_input() {
        let e = Vector2::new(1.0, 0.0);
        assert_eq!(
            CubicBSpline::interpolate(&pts(&[[0.0, 0.0]]), e, e).unwrap_err(),
            SplineError::TooFewPoints(1)
        );
        assert_eq!(
            CubicBSpline::interpolate(&pts(&[[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]]), e, e)
                .unwrap_err(),
            SplineError::CoincidentPoints(0)
        );
        assert_eq!(
            CubicBSpline::interpolate(&pts(&[[0.0, 0.0], [1.0, 0.0]]), Vector2::zeros(), e)
                .unwrap_err(),
            SplineError::BadDirection("start")
        );
        assert_eq!(
            CubicBSpline::interpolate(&pts(&[[0.0, 0.0], [f64::NAN, 0.0]]), e, e).unwrap_err(),
            SplineError::NonFinitePoint(1)
        );
    }
}
