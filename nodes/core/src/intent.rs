//! A UAV's intent: what it broadcasts on `/fleet/intent` each step — its newest
//! state and the predicted trajectory of the command it applies — and what its
//! neighbours read one step later (the paper's X̃(k−1)).
//!
//! Timing: an intent stamped `step = k` carries `state` at k and `predicted[j]` at
//! k + 1 + j. A neighbour at step k reads the intents stamped k − 1, so for it
//! `predicted[j]` is the sender's state at k + j: `predicted[0]` is the sender's
//! state now.

use nalgebra::{Point2, Vector2};
use serde::{Deserialize, Serialize};

use crate::kinematics::UavState;
use crate::object::Layer;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Intent {
    pub uav_id: u32,
    /// Step k at which the intent was made.
    pub step: u64,
    /// Layer whose command the sender applied at k.
    pub layer: Layer,
    /// Period between predicted states \[s\].
    pub dt_s: f64,
    /// Cruise speed of the sender [m/s] (to extrapolate past the prediction).
    pub speed_m_s: f64,
    /// State at k.
    pub state: UavState,
    /// States at k+1, k+2, ….
    pub predicted: Vec<UavState>,
    /// Inputs [rad/s] that produce `predicted` (`controls[j]` flies k+j → k+j+1).
    pub controls: Vec<f64>,
}

impl Intent {
    /// The sender's planned position `t_s` seconds after the instant of `step`:
    /// piecewise linear between `state` and the predicted states (`dt_s` apart),
    /// and beyond the last one (or before `state`) continued at the velocity of
    /// the nearest planned segment. An intent without predictions (or with
    /// `dt_s ≤ 0` or NaN) continues `state` along its heading at `speed_m_s`.
    pub fn position_after(&self, t_s: f64) -> Point2<f64> {
        match self.segment(t_s) {
            Some((a, b, f)) => a + (b - a) * f,
            None => self.state.position() + self.state.velocity(self.speed_m_s) * t_s,
        }
    }

    /// The sender's predicted position at step `at`: [`Self::position_after`]
    /// (`at` − `step`)·`dt_s` — `state` at `step`, `predicted[j]` at
    /// `step` + 1 + j, and past the end of the prediction (or before `step`)
    /// straight on at the velocity of the last (first) planned segment.
    pub fn position_at(&self, at: u64) -> Point2<f64> {
        self.position_after(self.offset_s(at))
    }

    /// The sender's velocity [m/s] at step `at`, by the rule of
    /// [`Self::position_at`]: that of the planned segment the position is read
    /// from (the one starting at `at`, or the last / first one beyond the
    /// prediction); without a plan, `state`'s heading at `speed_m_s`.
    pub fn velocity_at(&self, at: u64) -> Vector2<f64> {
        match self.segment(self.offset_s(at)) {
            Some((a, b, _)) => (b - a) / self.dt_s,
            None => self.state.velocity(self.speed_m_s),
        }
    }

    /// Whether every number in the intent is finite.
    pub fn is_finite(&self) -> bool {
        self.dt_s.is_finite()
            && self.speed_m_s.is_finite()
            && self.state.is_finite()
            && self.predicted.iter().all(UavState::is_finite)
            && self.controls.iter().all(|u| u.is_finite())
    }

    /// Time from the instant of `step` to that of step `at` \[s\] (negative before).
    fn offset_s(&self, at: u64) -> f64 {
        (at as f64 - self.step as f64) * self.dt_s
    }

    /// The planned segment `t_s` seconds after `step` lies on — its end points
    /// (`state` is point 0, `predicted[i]` point i + 1) and the fraction along
    /// it (outside [0, 1) beyond the ends: the first and last segments are
    /// extended) — or `None` without a plan (no predictions, `dt_s` not > 0).
    fn segment(&self, t_s: f64) -> Option<(Point2<f64>, Point2<f64>, f64)> {
        if self.predicted.is_empty() || self.dt_s.is_nan() || self.dt_s <= 0.0 {
            return None;
        }
        let at = |i: usize| {
            if i == 0 {
                self.state.position()
            } else {
                self.predicted[i - 1].position()
            }
        };
        let f = t_s / self.dt_s;
        let i = (f.floor().max(0.0) as usize).min(self.predicted.len() - 1);
        Some((at(i), at(i + 1), f - i as f64))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn positions_follow_the_timing_convention() {
        let state = UavState::new(0.0, 0.0, 0.0);
        let predicted = vec![UavState::new(1.9, 0.0, 0.0), UavState::new(3.8, 0.0, 0.0)];
        let i = Intent {
            uav_id: 2,
            step: 10,
            layer: Layer::Track,
            dt_s: 0.1,
            speed_m_s: 19.0,
            state,
            predicted,
            controls: vec![0.0, 0.0],
        };
        assert_eq!(i.position_at(10), Point2::new(0.0, 0.0));
        assert_eq!(i.position_at(11), Point2::new(1.9, 0.0));
        assert_eq!(i.position_at(12), Point2::new(3.8, 0.0));
        assert!((i.position_at(14) - Point2::new(7.6, 0.0)).norm() < 1e-12);
        assert!((i.velocity_at(20) - Vector2::new(19.0, 0.0)).norm() < 1e-12);
    }

    fn straight() -> Intent {
        // Flies +x at 19 m/s from x = 0 at step 10, planned for 5 steps.
        Intent {
            uav_id: 7,
            step: 10,
            layer: Layer::Dmpc,
            dt_s: 0.1,
            speed_m_s: 19.0,
            state: UavState::new(0.0, 0.0, 0.0),
            predicted: (1..=5)
                .map(|i| UavState::new(1.9 * i as f64, 0.0, 0.0))
                .collect(),
            controls: vec![0.0; 5],
        }
    }

    #[test]
    fn interpolates_and_extrapolates_at_the_last_segment_velocity() {
        let i = straight();
        assert!((i.position_after(0.15) - Point2::new(2.85, 0.0)).norm() < 1e-12);
        assert!((i.position_after(1.0) - Point2::new(19.0, 0.0)).norm() < 1e-9);
        let bare = Intent {
            predicted: vec![],
            controls: vec![],
            speed_m_s: 10.0,
            ..i
        };
        assert!((bare.position_after(1.0) - Point2::new(10.0, 0.0)).norm() < 1e-12);
        let mut bad = straight();
        bad.predicted[2].x = f64::NAN;
        assert!(straight().is_finite() && !bad.is_finite());
    }
}
