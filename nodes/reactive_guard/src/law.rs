//! The paper's law for one threat (see the crate doc).

use hcas_core::{UavState, VehicleParams};
use nalgebra::{Point2, Vector2};
use std::f64::consts::FRAC_PI_4;

use crate::params::ReactiveParams;

/// The law for one threat: own state `own` at speed V, threat at `p_j` moving with `v_j`.
pub fn law(
    own: &UavState,
    speed_m_s: f64,
    p_j: &Point2<f64>,
    v_j: &Vector2<f64>,
    params: &ReactiveParams,
    vehicle: &VehicleParams,
) -> f64 {
    let p_ij = p_j - own.position();
    let v_ij = own.velocity(speed_m_s) - v_j;
    if p_ij.norm() == 0.0 || v_ij.norm() == 0.0 {
        return 0.0;
    }
    let theta = p_ij.perp(&v_ij).atan2(p_ij.dot(&v_ij));
    let rho = if theta.abs() < params.head_on_tolerance_rad {
        1.0
    } else {
        -theta.signum()
    };
    let cos = (v_ij.dot(&p_ij) / (v_ij.norm() * p_ij.norm())).clamp(-1.0, 1.0);
    vehicle.saturate(rho * params.gain_per_s * (0.5 * cos.acos() - FRAC_PI_4))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::tests::PARAMS;
    use hcas_test_support::VEHICLE;
    use std::f64::consts::PI;

    fn u(own: UavState, p: Point2<f64>, v: Vector2<f64>, params: &ReactiveParams) -> f64 {
        law(&own, 19.0, &p, &v, params, &VEHICLE)
    }

    #[test]
    fn zero_when_relative_velocity_is_perpendicular_to_the_line_of_sight() {
        // Threat due north, own heading east, threat still: v_ij ⊥ P_ij.
        let x = u(
            UavState::new(0.0, 0.0, 0.0),
            Point2::new(0.0, 50.0),
            Vector2::zeros(),
            &PARAMS,
        );
        assert!(x.abs() < 1e-12, "{x}");
    }

    #[test]
    fn extremes_are_k_pi_over_4() {
        let k = PARAMS.gain_per_s;
        // Dead ahead, closing: right-of-way, turn right at k·π/4.
        let dead = u(
            UavState::new(0.0, 0.0, 0.0),
            Point2::new(50.0, 0.0),
            Vector2::zeros(),
            &PARAMS,
        );
        assert!((dead + k * FRAC_PI_4).abs() < 1e-12, "{dead}");
        // Almost dead ahead but the threat lies slightly right (θ > 0 beyond the
        // tolerance): turn left, close to +k·π/4.
        let p = Point2::new(50.0 * 0.1f64.cos(), -50.0 * 0.1f64.sin());
        let left = u(UavState::new(0.0, 0.0, 0.0), p, Vector2::zeros(), &PARAMS);
        assert!((left - k * (FRAC_PI_4 - 0.05)).abs() < 1e-9, "{left}");
        // Moving straight apart: magnitude k·π/4 again.
        let apart = u(
            UavState::new(0.0, 0.0, PI),
            Point2::new(50.0, 1e-3),
            Vector2::zeros(),
            &PARAMS,
        );
        assert!((apart.abs() - k * FRAC_PI_4).abs() < 1e-4, "{apart}");
    }

    #[test]
    fn saturates_at_omega_max() {
        let strong = ReactiveParams {
            gain_per_s: 3.0,
            ..PARAMS
        };
        let x = u(
            UavState::new(0.0, 0.0, 0.0),
            Point2::new(50.0, 0.0),
            Vector2::zeros(),
            &strong,
        );
        assert_eq!(x, -0.6);
        // With k_ψ ≤ 0.76 the law never saturates.
        for i in 0..360 {
            let a = i as f64 * PI / 180.0;
            let x = u(
                UavState::new(0.0, 0.0, a),
                Point2::new(40.0, 7.0),
                Vector2::new(3.0, -1.0),
                &PARAMS,
            );
            assert!(x.abs() <= 0.6 + 1e-12 && x.is_finite());
        }
    }

    #[test]
    fn both_uavs_of_a_head_on_pair_turn_right() {
        let a = UavState::new(0.0, 0.0, 0.0);
        let b = UavState::new(50.0, 0.0, PI);
        let ua = u(a, b.position(), b.velocity(19.0), &PARAMS);
        let ub = u(b, a.position(), a.velocity(19.0), &PARAMS);
        assert!(ua < 0.0 && ub < 0.0, "{ua} {ub}");
        assert_eq!(ua, ub);
    }

    #[test]
    fn turns_away_from_the_side_the_threat_is_on() {
        // Threat ahead-left closing: v_ij points right of the line of sight, θ < 0 ⇒ turn right.
        let x = u(
            UavState::new(0.0, 0.0, 0.0),
            Point2::new(40.0, 15.0),
            Vector2::zeros(),
            &PARAMS,
        );
        assert!(x < 0.0);
        let y = u(
            UavState::new(0.0, 0.0, 0.0),
            Point2::new(40.0, -15.0),
            Vector2::zeros(),
            &PARAMS,
        );
        assert!(y > 0.0);
        assert!((x + y).abs() < 1e-12);
    }
}
