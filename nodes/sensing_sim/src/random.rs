//! Seeded randomness. Each consumer draws from its own stream so that, for one
//! seed, obstacle motion and initial placement are identical whatever the policy
//! does, and a detection draw depends only on (seed, step, UAV, object) — common
//! random numbers across policies, and the same draws in-process and over DDS.

use rand::SeedableRng;
use rand_pcg::Pcg64;

/// Stream tags.
pub const PLACEMENT: u64 = 1;
pub const MOTION: u64 = 2;
pub const SENSING: u64 = 3;

/// SplitMix64 finaliser (Steele et al., 2014): a bijective 64-bit mixer. Hand-written
/// because it is five lines and the draw must be a pure function of its key, which
/// a stateful generator is not.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Hashes a key of words into one well-mixed word.
pub fn key(words: &[u64]) -> u64 {
    words
        .iter()
        .fold(0x6A09_E667_F3BC_C908, |h, w| mix(h ^ mix(*w)))
}

/// A generator for stream `stream` of `seed`, optionally keyed further (e.g. by id).
pub fn stream(seed: u64, stream: u64, sub: u64) -> Pcg64 {
    Pcg64::seed_from_u64(key(&[seed, stream, sub]))
}

/// A uniform draw in [0, 1) that is a pure function of the key.
pub fn uniform(words: &[u64]) -> f64 {
    (key(words) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_is_a_pure_function_in_unit_interval() {
        assert_eq!(uniform(&[1, 2, 3]), uniform(&[1, 2, 3]));
        assert_ne!(uniform(&[1, 2, 3]), uniform(&[1, 2, 4]));
        let n = 100_000;
        let mean: f64 = (0..n).map(|i| uniform(&[7, i])).sum::<f64>() / n as f64;
        assert!((mean - 0.5).abs() < 0.005, "{mean}");
        assert!((0..n)
            .map(|i| uniform(&[9, i]))
            .all(|u| (0.0..1.0).contains(&u)));
    }
}
