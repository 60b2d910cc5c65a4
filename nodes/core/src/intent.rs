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
    /// Period between predicted states [s].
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
    /// The sender's predicted position at step `at` ≥ `self.step`; past the end of
    /// the prediction it flies straight on along its last heading.
    pub fn position_at(&self, at: u64) -> Point2<f64> {
        let offset = at.saturating_sub(self.step) as usize;
        if offset == 0 {
            return self.state.position();
        }
        match self.predicted.get(offset - 1) {
            Some(s) => s.position(),
            None => {
                let last = self.predicted.last().unwrap_or(&self.state);
                let extra = (offset - self.predicted.len()) as f64 * self.dt_s;
                last.position() + last.velocity(self.speed_m_s) * extra
            }
        }
    }

    /// The sender's velocity [m/s] at step `at` (along its predicted heading there).
    pub fn velocity_at(&self, at: u64) -> Vector2<f64> {
        let offset = at.saturating_sub(self.step) as usize;
        let s = if offset == 0 {
            &self.state
        } else {
            self.predicted
                .get(offset - 1)
                .or(self.predicted.last())
                .unwrap_or(&self.state)
        };
        s.velocity(self.speed_m_s)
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
}
