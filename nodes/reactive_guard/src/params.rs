//! The layer's parameters (`reactive_guard.*`).

use hcas_core::params::{ParamError, ParamSet};

/// Reactive-guard parameters (`reactive_guard.*`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReactiveParams {
    /// k_ψ [1/s] (> 0).
    pub gain_per_s: f64,
    /// |θ| below this is "dead ahead": the right-of-way applies \[rad\] (≥ 0).
    pub head_on_tolerance_rad: f64,
    /// How far ahead candidates are scored \[s\] (> 0).
    pub lookahead_s: f64,
    /// Turn durations of the candidates are multiples of this \[s\] (> 0).
    pub hold_step_s: f64,
    /// A candidate whose predicted surface distance from every object stays at least
    /// R_s + this is safe \[m\] (≥ 0).
    pub safe_margin_m: f64,
}

impl ReactiveParams {
    pub fn from_params(p: &ParamSet) -> Result<Self, ParamError> {
        Ok(Self {
            gain_per_s: p.positive("reactive_guard.gain_per_s", "1/s")?,
            head_on_tolerance_rad: p.non_negative("reactive_guard.head_on_tolerance_rad", "rad")?,
            lookahead_s: p.positive_at_most("reactive_guard.lookahead_s", "s", 600.0)?,
            hold_step_s: p.positive_at_most("reactive_guard.hold_step_s", "s", 600.0)?,
            safe_margin_m: p.non_negative("reactive_guard.safe_margin_m", "m")?,
        })
    }
}

/// The parameters of this crate's unit tests.
#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_4;

    pub(crate) const PARAMS: ReactiveParams = ReactiveParams {
        gain_per_s: 0.6 / FRAC_PI_4,
        head_on_tolerance_rad: 0.02,
        lookahead_s: 3.0,
        hold_step_s: 0.5,
        safe_margin_m: 10.0,
    };
}
