//! A layer's heading-rate command (the `HeadingRateCommand` message): what every
//! layer proposes each step and what the arbiter applies.

use serde::{Deserialize, Serialize};

use crate::kinematics::UavState;
use crate::object::Layer;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LayerCommand {
    pub layer: Layer,
    /// Heading rate to apply over the next step [rad/s], |u| ≤ ω_max.
    pub heading_rate_rad_s: f64,
    /// Whether the layer has an answer this step; `false` = nothing to propose
    /// (no conflict for it, or its solver failed / ran out of time).
    pub valid: bool,
    /// States at k+1, k+2, … if the layer's plan is followed.
    pub predicted: Vec<UavState>,
    /// Inputs of that plan [rad/s]; `controls[j]` flies k+j → k+j+1.
    pub controls: Vec<f64>,
    /// Wall time the layer took \[s\].
    pub solve_time_s: f64,
}

impl LayerCommand {
    /// The answer of a layer with nothing to do.
    pub fn idle(layer: Layer) -> Self {
        Self {
            layer,
            heading_rate_rad_s: 0.0,
            valid: false,
            predicted: Vec::new(),
            controls: Vec::new(),
            solve_time_s: 0.0,
        }
    }
}
