//! Unicycle kinematics of a fixed-wing UAV in the plane, discretised with the
//! second-order Runge–Kutta (midpoint) method:
//!
//! ```text
//! ẋ = V cos φ,  ẏ = V sin φ,  φ̇ = u,   |u| ≤ ω_max
//! φ_mid = φ + u·T/2
//! x⁺ = x + T·V cos φ_mid,  y⁺ = y + T·V sin φ_mid,  φ⁺ = wrap(φ + u·T)
//! ```
//!
//! With u held over the step, the RK2 step is a chord of length `V·T` in the exact
//! chord's direction, so the iterates lie on a circle of radius
//! `V·T / (2 sin(u·T/2))`, larger than the true `V/u` by a relative `(u·T)²/24`.

use nalgebra::{Point2, Vector2};
use serde::{Deserialize, Serialize};

use crate::angle::{saturate, wrap_angle};

/// Pose of one UAV: position [m, ENU] and heading [rad, from +x, CCW, wrapped].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct UavState {
    /// East \[m\].
    pub x: f64,
    /// North \[m\].
    pub y: f64,
    /// Heading \[rad\] from +x, counter-clockwise, in (−π, π].
    pub heading: f64,
}

impl UavState {
    pub fn new(x: f64, y: f64, heading: f64) -> Self {
        Self {
            x,
            y,
            heading: wrap_angle(heading),
        }
    }

    pub fn position(&self) -> Point2<f64> {
        Point2::new(self.x, self.y)
    }

    /// Velocity [m/s] at speed `speed_m_s` along the heading.
    pub fn velocity(&self, speed_m_s: f64) -> Vector2<f64> {
        Vector2::new(self.heading.cos(), self.heading.sin()) * speed_m_s
    }

    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.heading.is_finite()
    }
}

/// The vehicle model and the control period, validated by [`crate::params`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VehicleParams {
    /// Constant cruise speed V [m/s] (> 0).
    pub speed_m_s: f64,
    /// Heading-rate bound ω_max [rad/s] (> 0).
    pub max_heading_rate_rad_s: f64,
    /// Control and sampling period T \[s\] (> 0).
    pub period_s: f64,
}

impl VehicleParams {
    /// Minimum turn radius V/ω_max \[m\].
    pub fn min_turn_radius_m(&self) -> f64 {
        self.speed_m_s / self.max_heading_rate_rad_s
    }

    /// Distance flown in one period, V·T \[m\] (the reference-path sample spacing).
    pub fn step_length_m(&self) -> f64 {
        self.speed_m_s * self.period_s
    }

    /// Saturates a heading-rate command to ±ω_max (NaN → 0).
    pub fn saturate(&self, rate_rad_s: f64) -> f64 {
        saturate(rate_rad_s, self.max_heading_rate_rad_s)
    }

    /// One RK2 (midpoint) step of duration `dt_s` with heading rate `u` held constant.
    /// `u` is saturated to ±ω_max first.
    pub fn step_for(&self, state: &UavState, u_rad_s: f64, dt_s: f64) -> UavState {
        let u = self.saturate(u_rad_s);
        let mid = state.heading + 0.5 * u * dt_s;
        let ds = self.speed_m_s * dt_s;
        UavState {
            x: state.x + ds * mid.cos(),
            y: state.y + ds * mid.sin(),
            heading: wrap_angle(state.heading + u * dt_s),
        }
    }

    /// One RK2 step of the control period T.
    pub fn step(&self, state: &UavState, u_rad_s: f64) -> UavState {
        self.step_for(state, u_rad_s, self.period_s)
    }

    /// Rolls the model out over `controls` (one per period), returning the states
    /// after each step (not including `start`).
    pub fn rollout(&self, start: &UavState, controls: &[f64]) -> Vec<UavState> {
        let mut state = *start;
        controls
            .iter()
            .map(|&u| {
                state = self.step(&state, u);
                state
            })
            .collect()
    }
}

impl VehicleParams {
    /// Reads `uav.speed_m_s`, `uav.max_heading_rate_rad_s` and `period_s`.
    pub fn from_params(p: &crate::params::ParamSet) -> Result<Self, crate::params::ParamError> {
        Ok(Self {
            speed_m_s: p.in_range("uav.speed_m_s", "m/s", 1.0, 1000.0)?,
            max_heading_rate_rad_s: p.positive_at_most(
                "uav.max_heading_rate_rad_s",
                "rad/s",
                100.0,
            )?,
            period_s: p.in_range("period_s", "s", 0.001, 10.0)?,
        })
    }
}

/// The unit tests, with the UAV that this crate's other unit tests fly too (other
/// crates' tests take `hcas_test_support::VEHICLE`, which this crate's cannot use).
#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// The paper's UAV: 19 m/s, ω_max = 0.6 rad/s, T = 0.1 s.
    pub(crate) const VEHICLE: VehicleParams = VehicleParams {
        speed_m_s: 19.0,
        max_heading_rate_rad_s: 0.6,
        period_s: 0.1,
    };

    /// Circumcentre of three points.
    fn circumcentre(a: Point2<f64>, b: Point2<f64>, c: Point2<f64>) -> Point2<f64> {
        let d = 2.0 * (a.x * (b.y - c.y) + b.x * (c.y - a.y) + c.x * (a.y - b.y));
        let a2 = a.coords.norm_squared();
        let b2 = b.coords.norm_squared();
        let c2 = c.coords.norm_squared();
        Point2::new(
            (a2 * (b.y - c.y) + b2 * (c.y - a.y) + c2 * (a.y - b.y)) / d,
            (a2 * (c.x - b.x) + b2 * (a.x - c.x) + c2 * (b.x - a.x)) / d,
        )
    }

    #[test]
    fn constant_input_stays_on_the_circle_of_radius_v_over_u() {
        let v = VEHICLE;
        for &u in &[0.6, 0.3, -0.45, 0.05] {
            let start = UavState::new(10.0, -5.0, 0.3);
            let states = v.rollout(&start, &vec![u; 2000]);
            let centre = circumcentre(
                start.position(),
                states[10].position(),
                states[500].position(),
            );
            let exact = v.speed_m_s / f64::abs(u);
            // Derived in the module doc: RK2 iterates lie on a circle of radius
            // V·T/(2 sin(|u|T/2)) = (V/|u|)·(1 + (uT)²/24 + O((uT)⁴)).
            let rk2_radius =
                v.speed_m_s * v.period_s / (2.0 * (f64::abs(u) * v.period_s / 2.0).sin());
            let bound = exact * (u * v.period_s).powi(2) / 24.0 * 1.01;
            assert!((rk2_radius - exact).abs() <= bound);
            for s in &states {
                let r = (s.position() - centre).norm();
                assert!(
                    (r - rk2_radius).abs() < 1e-8,
                    "u={u} r={r} expected {rk2_radius}"
                );
                assert!((r - exact).abs() <= bound, "u={u} r={r} exact {exact}");
            }
            // Heading advances by exactly u·T per step (mod 2π).
            let expected = wrap_angle(start.heading + u * v.period_s * 2000.0);
            assert!(wrap_angle(states[1999].heading - expected).abs() < 1e-9);
        }
    }

    #[test]
    fn heading_is_wrapped() {
        let v = VEHICLE;
        let states = v.rollout(&UavState::new(0.0, 0.0, 3.1), &vec![0.6; 400]);
        assert!(states.iter().all(|s| s.heading > -PI && s.heading <= PI));
    }

    #[test]
    fn input_is_saturated() {
        let v = VEHICLE;
        let s = UavState::new(0.0, 0.0, 0.0);
        assert_eq!(v.step(&s, 5.0), v.step(&s, 0.6));
        assert_eq!(v.step(&s, -5.0), v.step(&s, -0.6));
        assert_eq!(v.step(&s, f64::NAN), v.step(&s, 0.0));
        let after = v.step(&s, 5.0);
        assert!((after.heading - 0.06).abs() < 1e-15);
    }

    #[test]
    fn straight_flight_covers_v_t() {
        let v = VEHICLE;
        let s = v.step(&UavState::new(1.0, 2.0, PI / 2.0), 0.0);
        assert!((s.x - 1.0).abs() < 1e-12 && (s.y - 3.9).abs() < 1e-12);
    }
}
