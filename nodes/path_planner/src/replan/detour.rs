//! A replanned reference ([`Detour`]) and the side of the path it goes round on.

use hcas_core::path::ClosedPath;
use nalgebra::Point2;

use crate::bspline::CubicBSpline;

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

    pub(super) fn other(self) -> Side {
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

impl Detour {
    /// What the side choice minimises: spline length + largest deviation \[m\].
    pub fn cost_m(&self) -> f64 {
        self.spline_end_s_m + self.max_deviation_m
    }

    /// Distance from `p` to the spline part of the detour's path (its samples up to
    /// the rejoin point) \[m\].
    pub(super) fn spline_distance_m(&self, p: &Point2<f64>) -> f64 {
        let n = ((self.spline_end_s_m / self.path.spacing_m()).ceil() as usize + 1)
            .min(self.path.points().len());
        self.path.points()[..n]
            .iter()
            .map(|q| (q - p).norm())
            .fold(f64::INFINITY, f64::min)
    }

    /// Whether the closest point of `p` on the detour's path lies past the rejoin
    /// point (in the first half of the original part that follows it).
    pub(super) fn passed(&self, p: &Point2<f64>) -> bool {
        let s = self.path.project(p).s_m;
        let tail = self.path.length_m() - self.spline_end_s_m;
        s >= self.spline_end_s_m && s < self.spline_end_s_m + tail / 2.0
    }
}
