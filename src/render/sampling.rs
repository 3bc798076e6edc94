//! Deterministic random numbers for the effects that sample (anti-aliasing
//! jitter, lens, area lights, glossy lobes).
//!
//! There is no shared generator: every stream is derived from
//! `(seed, pixel, sample, dimension)` by a hash, so a pixel's samples are the
//! same whichever thread renders it and in whatever order, and the image is
//! bit-identical for every thread count.

/// SplitMix64's finaliser: a bijective mix of 64 bits.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A small counter-based generator (SplitMix64 over a hashed start).
#[derive(Clone, Debug)]
pub struct Rng {
    state: u64,
}

impl Rng {
    /// The stream of sample `sample` of pixel `pixel` (row-major index).
    pub fn new(seed: u64, pixel: u64, sample: u64) -> Rng {
        let h = mix64(seed ^ 0x9e37_79b9_7f4a_7c15);
        let h = mix64(h ^ pixel.wrapping_mul(0xd1b5_4a32_d192_ed03));
        let h = mix64(h ^ sample.wrapping_mul(0xa24b_aed4_963e_e407));
        Rng { state: h }
    }

    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        mix64(self.state)
    }

    /// Uniform in `[0, 1)` with 53 random bits.
    #[inline]
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: Vec<u64> = {
            let mut r = Rng::new(1, 2, 3);
            (0..4).map(|_| r.next_u64()).collect()
        };
        let b: Vec<u64> = {
            let mut r = Rng::new(1, 2, 3);
            (0..4).map(|_| r.next_u64()).collect()
        };
        let c: Vec<u64> = {
            let mut r = Rng::new(1, 2, 4);
            (0..4).map(|_| r.next_u64()).collect()
        };
        assert_eq!(a, b);
        assert_ne!(a, c);
        let mut r = Rng::new(0, 0, 0);
        let mean = (0..10_000).map(|_| r.next_f64()).sum::<f64>() / 10_000.0;
        assert!((mean - 0.5).abs() < 0.02);
    }
}
