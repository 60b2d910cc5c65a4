//! Pure pursuit + line of sight (PLOS) path following, after Sujit, Saripalli and
//! Sousa, "Unmanned aerial vehicle path following", IEEE Control Systems 34(1),
//! 2014, §"PLOS":
//!
//! ```text
//! p      closest point of the path to the UAV, at arc length s, cross-track e
//!        (signed, + left of the path direction)
//! q      the virtual target: the path point at arc length s + δ (δ = lookahead_m)
//! ψ_d    line-of-sight angle from the UAV to q
//! u      = sat( k₁·wrap(ψ_d − ψ) − sat_c(k₂·e) ),  |u| ≤ ω_max,  c = k₁·π/4
//! ```
//!
//! The cross-track pull is bounded by c = k₁·π/4 (a choice of this project): it
//! can then balance a heading error of at most 45° from the line of sight, which
//! still closes on the path. Unbounded, far off the path it balances errors
//! beyond 90°: a UAV pushed 100 m off its path, heading back along it, held
//! k₁·111° against k₂·100 m and flew backwards, parallel to its path (seen in the
//! paper scenario after an avoidance manoeuvre inside a corner: 800 m of path
//! flown twice). The bound only acts beyond |e| = c/k₂ (39 m at the defaults).
//!
//! `k₁ = heading_gain_per_s` turns the heading error into a rate; `k₂ =
//! cross_track_gain_rad_per_m_s` adds a direct pull onto the path. On a circle of
//! radius R flown at V, the steady-state cross-track error is, to first order,
//! `e ≈ (V/R − k₁δ/(2R)) / (k₁/δ + k₂ + V/R²)`, which vanishes for δ = 2V/k₁; the
//! defaults in `params/paper.yaml` sit there. Linearised on a straight line, the
//! error obeys `ë + k₁ė + V(k₁/δ + k₂)e = 0`.

use std::f64::consts::FRAC_PI_4;

use crate::kinematics::{UavState, VehicleParams};
use crate::params::{ParamError, ParamSet};
use crate::path::{ClosedPath, Projection};

/// PLOS gains (parameters `plos.*`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlosParams {
    /// δ: arc length from the closest point to the virtual target \[m\] (> 0).
    pub lookahead_m: f64,
    /// k₁ [1/s] (> 0).
    pub heading_gain_per_s: f64,
    /// k₂ [rad/(m·s)] (≥ 0).
    pub cross_track_gain_rad_per_m_s: f64,
    /// Length of the predicted roll-out published with the command \[s\] (> 0).
    pub prediction_horizon_s: f64,
}

impl PlosParams {
    pub fn from_params(p: &ParamSet) -> Result<Self, ParamError> {
        Ok(Self {
            lookahead_m: p.positive("plos.lookahead_m", "m")?,
            heading_gain_per_s: p.positive("plos.heading_gain_per_s", "1/s")?,
            cross_track_gain_rad_per_m_s: p
                .non_negative("plos.cross_track_gain_rad_per_m_s", "rad/(m·s)")?,
            prediction_horizon_s: p.positive_at_most("plos.prediction_horizon_s", "s", 600.0)?,
        })
    }

    /// Roll-out length in steps of period T (at least 1).
    pub fn prediction_steps(&self, vehicle: &VehicleParams) -> usize {
        ((self.prediction_horizon_s / vehicle.period_s).round() as usize).max(1)
    }
}

/// The tracking command and what following it would do.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackCommand {
    /// Heading rate to apply now [rad/s], |u| ≤ ω_max.
    pub heading_rate_rad_s: f64,
    /// States after each of the next steps if PLOS keeps tracking (the roll-out).
    pub predicted: Vec<UavState>,
    /// The PLOS inputs of the roll-out, one per predicted state.
    pub controls: Vec<f64>,
}

/// The PLOS heading rate for `state` following `path`.
pub fn heading_rate(
    state: &UavState,
    path: &ClosedPath,
    gains: &PlosParams,
    vehicle: &VehicleParams,
) -> f64 {
    heading_rate_from(
        state,
        &path.project(&state.position()),
        path,
        gains,
        vehicle,
    )
}

/// [`heading_rate`] with the state's projection onto the path already known.
fn heading_rate_from(
    state: &UavState,
    proj: &Projection,
    path: &ClosedPath,
    gains: &PlosParams,
    vehicle: &VehicleParams,
) -> f64 {
    let target = path.point_at(proj.s_m + gains.lookahead_m);
    let los = (target.y - state.y).atan2(target.x - state.x);
    let error = crate::angle::wrap_angle(los - state.heading);
    let pull_bound = gains.heading_gain_per_s * FRAC_PI_4;
    let pull =
        (gains.cross_track_gain_rad_per_m_s * proj.cross_track_m).clamp(-pull_bound, pull_bound);
    vehicle.saturate(gains.heading_gain_per_s * error - pull)
}

/// The command now and its roll-out over the prediction horizon.
pub fn track(
    state: &UavState,
    path: &ClosedPath,
    gains: &PlosParams,
    vehicle: &VehicleParams,
) -> TrackCommand {
    let steps = gains.prediction_steps(vehicle);
    let mut predicted = Vec::with_capacity(steps);
    let mut controls = Vec::with_capacity(steps);
    let mut s = *state;
    let mut proj = path.project(&s.position());
    for step in 0..steps {
        let u = heading_rate_from(&s, &proj, path, gains, vehicle);
        s = vehicle.step(&s, u);
        controls.push(u);
        predicted.push(s);
        if step + 1 < steps {
            // One step moves the UAV V·T: its new closest point is found near the last.
            proj = path.project_near(&s.position(), &proj.point);
        }
    }
    TrackCommand {
        heading_rate_rad_s: controls[0],
        predicted,
        controls,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point2;
    use std::f64::consts::PI;

    use crate::kinematics::tests::VEHICLE;
    const GAINS: PlosParams = PlosParams {
        lookahead_m: 38.0,
        heading_gain_per_s: 1.0,
        cross_track_gain_rad_per_m_s: 0.02,
        prediction_horizon_s: 4.0,
    };

    fn circle(r: f64) -> ClosedPath {
        let v: Vec<_> = (0..2000)
            .map(|i| 2.0 * PI * i as f64 / 2000.0)
            .map(|a| Point2::new(r * a.cos(), r * a.sin()))
            .collect();
        ClosedPath::from_polygon(&v, VEHICLE.step_length_m()).unwrap()
    }

    /// A 20 km long loop whose bottom edge, the line y = 0, is flown towards +x.
    fn long_loop() -> ClosedPath {
        let v = [
            [-10_000.0, 0.0],
            [10_000.0, 0.0],
            [10_000.0, 1000.0],
            [-10_000.0, 1000.0],
        ];
        ClosedPath::from_polygon(&v.map(|p| Point2::new(p[0], p[1])), 1.9).unwrap()
    }

    /// Flies `steps`, returns the max |e| over the last `tail` steps and the max |u|.
    fn fly(path: &ClosedPath, start: UavState, steps: usize, tail: usize) -> (f64, f64) {
        let mut s = start;
        let (mut worst_e, mut worst_u) = (0.0f64, 0.0f64);
        for k in 0..steps {
            let u = heading_rate(&s, path, &GAINS, &VEHICLE);
            worst_u = worst_u.max(u.abs());
            s = VEHICLE.step(&s, u);
            if k >= steps - tail {
                worst_e = worst_e.max(path.project(&s.position()).cross_track_m.abs());
            }
        }
        (worst_e, worst_u)
    }

    #[test]
    fn converges_onto_a_straight_line() {
        // Start 40 m off the bottom edge, 30° off its direction.
        let path = long_loop();
        let (e, u) = fly(&path, UavState::new(-9_000.0, -40.0, 0.5), 3000, 1000);
        assert!(e < 1.0, "steady-state cross-track {e} m");
        assert!(u <= VEHICLE.max_heading_rate_rad_s + 1e-12);
    }

    #[test]
    fn turns_back_onto_the_path_from_far_off_and_flying_the_wrong_way() {
        // 100 m left of the straight bottom edge (flown towards +x), heading −x: the
        // unbounded cross-track pull (k₂·e = 2 rad/s) would balance the heading
        // term (k₁·111° ≈ 1.94 rad/s) and the UAV would fly on backwards, parallel
        // to its path, for ever.
        let path = long_loop();
        let mut s = UavState::new(0.0, 100.0, PI);
        for _ in 0..600 {
            let u = heading_rate(&s, &path, &GAINS, &VEHICLE);
            assert!(u.abs() <= VEHICLE.max_heading_rate_rad_s + 1e-12 && u.is_finite());
            s = VEHICLE.step(&s, u);
        }
        // After 60 s: on the path, flying along it.
        let proj = path.project(&s.position());
        assert!(proj.cross_track_m.abs() < 1.0, "{s:?}");
        assert!(s.heading.abs() < 0.05 && s.y.abs() < 1.0, "{s:?}");
    }

    #[test]
    fn tracks_a_150_m_circle_within_a_metre() {
        let path = circle(150.0);
        for start in [
            UavState::new(150.0, 0.0, PI / 2.0),
            UavState::new(190.0, -20.0, 2.5),
            UavState::new(100.0, 0.0, -1.0),
        ] {
            let (e, u) = fly(&path, start, 3000, 1000);
            assert!(e < 1.0, "steady-state cross-track {e} m from {start:?}");
            assert!(u <= VEHICLE.max_heading_rate_rad_s + 1e-12);
        }
    }

    #[test]
    fn rollout_matches_stepping_with_the_same_law() {
        let path = circle(150.0);
        let start = UavState::new(160.0, 5.0, 1.4);
        let cmd = track(&start, &path, &GAINS, &VEHICLE);
        assert_eq!(cmd.predicted.len(), 40);
        assert_eq!(
            cmd.heading_rate_rad_s,
            heading_rate(&start, &path, &GAINS, &VEHICLE)
        );
        let replay = VEHICLE.rollout(&start, &cmd.controls);
        assert_eq!(replay, cmd.predicted);
        assert!(cmd.controls.iter().all(|u| u.abs() <= 0.6));
    }
}
