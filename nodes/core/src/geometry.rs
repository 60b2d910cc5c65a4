//! Closest approach of two trajectories sampled at a common period and linear
//! between samples.

use nalgebra::Point2;

/// Minimum of |a(t) − b(t)| − `radius_m` over the sampled span, both trajectories
/// linear between samples `period_s` apart, and the time \[s\] from the first sample
/// at which it occurs. Uses the shorter of the two sample lists.
pub fn min_distance(
    a: &[Point2<f64>],
    b: &[Point2<f64>],
    radius_m: f64,
    period_s: f64,
) -> (f64, f64) {
    let n = a.len().min(b.len());
    if n == 0 {
        return (f64::INFINITY, 0.0);
    }
    let mut best = ((a[0] - b[0]).norm(), 0.0);
    for j in 0..n.saturating_sub(1) {
        let r0 = a[j] - b[j];
        let dr = (a[j + 1] - b[j + 1]) - r0;
        let dd = dr.norm_squared();
        let t = if dd > 0.0 {
            (-r0.dot(&dr) / dd).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let d = (r0 + dr * t).norm();
        if d < best.0 {
            best = (d, (j as f64 + t) * period_s);
        }
    }
    (best.0 - radius_m, best.1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_a_pass_between_samples() {
        // Head-on at 19 m/s each, offset 10 m laterally, abreast at t = 2.15 s: the
        // closest approach falls between samples 21 and 22.
        let a: Vec<_> = (0..30)
            .map(|k| Point2::new(-40.85 + 1.9 * k as f64, 0.0))
            .collect();
        let b: Vec<_> = (0..30)
            .map(|k| Point2::new(40.85 - 1.9 * k as f64, 10.0))
            .collect();
        let (d, t) = min_distance(&a, &b, 0.0, 0.1);
        assert!((d - 10.0).abs() < 1e-9, "{d}");
        assert!((t - 2.15).abs() < 1e-9, "{t}");
        // Sampled only at the steps, the minimum would be √(1.9² + 10²) ≈ 10.18 m.
        let (d, _) = min_distance(&a, &b, 2.0, 0.1);
        assert!((d - 8.0).abs() < 1e-9);
    }

    #[test]
    fn diverging_pair_minimum_is_now() {
        let a = [Point2::new(0.0, 0.0), Point2::new(-1.0, 0.0)];
        let b = [Point2::new(5.0, 0.0), Point2::new(6.0, 0.0)];
        assert_eq!(min_distance(&a, &b, 0.0, 0.1), (5.0, 0.0));
        assert_eq!(min_distance(&[], &b, 0.0, 0.1).0, f64::INFINITY);
    }
}
