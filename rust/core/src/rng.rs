//! Counter-based randomness (docs/ALGORITHMS.md §0): every random decision is a pure function of
//! `(seed, stream, counter)`, so results do not depend on thread count or evaluation order.

/// Stream of the sample draw.
pub const STREAM_SAMPLES: u64 = 1;
/// Stream of the hand-family choice.
pub const STREAM_FAMILY: u64 = 2;
/// Stream of depth noise.
pub const STREAM_DEPTH_NOISE: u64 = 3;

/// SplitMix64 finaliser (Steele, Lea, Flood 2014).
#[inline]
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Hash of `(seed, stream, i)`.
#[inline]
pub fn mix(seed: u64, stream: u64, i: u64) -> u64 {
    splitmix64(splitmix64(splitmix64(seed) ^ stream) ^ i)
}

/// Uniform in `[0, 1)` from 53 bits of [`mix`].
#[inline]
pub fn unit(seed: u64, stream: u64, i: u64) -> f64 {
    (mix(seed, stream, i) >> 11) as f64 / (1u64 << 53) as f64
}

/// Standard normal by Box–Muller from counters `2k` and `2k + 1`.
#[inline]
pub fn normal(seed: u64, stream: u64, k: u64) -> f64 {
    let u1 = unit(seed, stream, 2 * k);
    let u2 = unit(seed, stream, 2 * k + 1);
    (-2.0 * (1.0 - u1).ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix_matches_published_first_output() {
        // The first output of the SplitMix64 generator seeded with 0 is 0xE220A8397B1DCDAF.
        assert_eq!(splitmix64(0), 0xE220_A839_7B1D_CDAF);
    }

    #[test]
    fn unit_in_range_and_roughly_uniform() {
        let n = 20_000;
        let mean: f64 = (0..n).map(|i| unit(7, 1, i)).sum::<f64>() / n as f64;
        assert!((mean - 0.5).abs() < 0.01, "mean {mean}");
        assert!((0..n).all(|i| (0.0..1.0).contains(&unit(7, 1, i))));
    }
}
