//! Jacobians of the RK2 (midpoint) unicycle step of
//! [`hcas_core::kinematics::VehicleParams::step`]:
//!
//! ```text
//! m  = φ + u·T/2                      (midpoint heading)
//! x⁺ = x + V·T·cos m,  y⁺ = y + V·T·sin m,  φ⁺ = φ + u·T
//!
//! ∂f/∂(x, y, φ) = ⎡1  0  −V·T·sin m⎤      ∂f/∂u = ⎡−V·T·(T/2)·sin m⎤
//!                 ⎢0  1   V·T·cos m⎥              ⎢ V·T·(T/2)·cos m⎥
//!                 ⎣0  0   1        ⎦              ⎣ T              ⎦
//! ```
//!
//! The step saturates u to ±ω_max, so at |u| = ω_max the derivative in u is the
//! one of the unsaturated map (the side the QP's bounds keep it on). Heading
//! wrapping does not change the derivatives.

use hcas_core::kinematics::{UavState, VehicleParams};
use nalgebra::{Matrix3, Vector3};

/// The linearised step `δx⁺ = A·δx + B·δu` around a nominal `(state, u)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepJacobian {
    /// ∂f/∂(x, y, φ).
    pub a: Matrix3<f64>,
    /// ∂f/∂u.
    pub b: Vector3<f64>,
}

impl StepJacobian {
    /// The Jacobians of one step of period T at `(state, u_rad_s)`.
    pub fn at(vehicle: &VehicleParams, state: &UavState, u_rad_s: f64) -> Self {
        let t = vehicle.period_s;
        let chord = vehicle.speed_m_s * t;
        let mid = state.heading + 0.5 * t * vehicle.saturate(u_rad_s);
        let (s, c) = mid.sin_cos();
        Self {
            a: Matrix3::new(1.0, 0.0, -chord * s, 0.0, 1.0, chord * c, 0.0, 0.0, 1.0),
            b: Vector3::new(-chord * 0.5 * t * s, chord * 0.5 * t * c, t),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hcas_core::angle::wrap_angle;

    use hcas_test_support::VEHICLE;

    fn diff(a: &UavState, b: &UavState) -> Vector3<f64> {
        Vector3::new(a.x - b.x, a.y - b.y, wrap_angle(a.heading - b.heading))
    }

    #[test]
    fn jacobians_match_central_differences_of_the_rk2_step() {
        let h = 1e-6;
        let mut worst = 0.0f64;
        for (i, heading) in [-3.1, -2.0, -0.7, 0.0, 0.4, 1.57, 2.9, std::f64::consts::PI]
            .into_iter()
            .enumerate()
        {
            for u in [-0.59, -0.3, 0.0, 0.12, 0.45, 0.59] {
                let x = UavState::new(10.0 * i as f64, -3.0, heading);
                let jac = StepJacobian::at(&VEHICLE, &x, u);
                for k in 0..3 {
                    let mut plus = x;
                    let mut minus = x;
                    match k {
                        0 => (plus.x, minus.x) = (x.x + h, x.x - h),
                        1 => (plus.y, minus.y) = (x.y + h, x.y - h),
                        _ => (plus.heading, minus.heading) = (x.heading + h, x.heading - h),
                    }
                    let fd = diff(&VEHICLE.step(&plus, u), &VEHICLE.step(&minus, u)) / (2.0 * h);
                    let err = (fd - jac.a.column(k)).amax();
                    worst = worst.max(err);
                    assert!(
                        err < 1e-7,
                        "∂f/∂x{k} at φ={heading}, u={u}: fd {fd:?} vs {:?}",
                        jac.a.column(k)
                    );
                }
                let fd = diff(&VEHICLE.step(&x, u + h), &VEHICLE.step(&x, u - h)) / (2.0 * h);
                let err = (fd - jac.b).amax();
                worst = worst.max(err);
                assert!(
                    err < 1e-7,
                    "∂f/∂u at φ={heading}, u={u}: fd {fd:?} vs {:?}",
                    jac.b
                );
            }
        }
        assert!(worst > 0.0);
    }

    #[test]
    fn linearised_roll_out_predicts_small_deviations_to_second_order() {
        // Over 20 steps, a 0.02 rad/s input deviation moves the nonlinear roll-out
        // where the linear model says, up to O(δu²).
        let x0 = UavState::new(0.0, 0.0, 0.3);
        let nominal = vec![0.1; 20];
        let du = 0.02;
        let perturbed: Vec<f64> = nominal.iter().map(|u| u + du).collect();
        let xs = VEHICLE.rollout(&x0, &nominal);
        let ys = VEHICLE.rollout(&x0, &perturbed);
        let mut dx = Vector3::zeros();
        let mut prev = x0;
        for (j, x) in xs.iter().enumerate() {
            let jac = StepJacobian::at(&VEHICLE, &prev, nominal[j]);
            dx = jac.a * dx + jac.b * du;
            let actual = diff(&ys[j], x);
            assert!(
                (actual - dx).norm() < 0.05,
                "step {j}: {actual:?} vs {dx:?}"
            );
            prev = *x;
        }
        assert!(dx.norm() > 0.5, "the deviation is not trivial: {dx:?}");
    }
}
