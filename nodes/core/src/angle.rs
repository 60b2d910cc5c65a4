//! Angle helpers. Angles are in radians.

use std::f64::consts::{PI, TAU};

/// Wraps an angle to (−π, π].
pub fn wrap_angle(angle_rad: f64) -> f64 {
    let wrapped = (angle_rad + PI).rem_euclid(TAU) - PI;
    // rem_euclid maps +π to −π; keep the documented half-open interval (−π, π].
    if wrapped <= -PI {
        wrapped + TAU
    } else {
        wrapped
    }
}

/// Clamps a heading rate [rad/s] to ±`max_rad_s`; a NaN input yields 0 (no turn),
/// so a faulty layer can never command a NaN to the vehicle.
pub fn saturate(rate_rad_s: f64, max_rad_s: f64) -> f64 {
    if rate_rad_s.is_nan() {
        0.0
    } else {
        rate_rad_s.clamp(-max_rad_s, max_rad_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wraps_into_half_open_interval() {
        assert_eq!(wrap_angle(0.0), 0.0);
        assert!((wrap_angle(PI) - PI).abs() < 1e-15);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-15);
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(TAU + 0.5) - 0.5).abs() < 1e-12);
        assert!((wrap_angle(-TAU - 0.5) + 0.5).abs() < 1e-12);
        for i in -100..100 {
            let a = wrap_angle(i as f64 * 0.37);
            assert!(a > -PI && a <= PI, "{a}");
        }
    }

    #[test]
    fn saturates_and_rejects_nan() {
        assert_eq!(saturate(1.0, 0.6), 0.6);
        assert_eq!(saturate(-1.0, 0.6), -0.6);
        assert_eq!(saturate(0.3, 0.6), 0.3);
        assert_eq!(saturate(f64::NAN, 0.6), 0.0);
    }
}
