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

/// The streams of one seed: [`Rng::new`] with the seed's round of the hash
/// done once (a render makes a stream per pixel sample, or per primary ray).
#[derive(Clone, Copy, Debug)]
pub struct SeedStreams {
    key: u64,
}

/// The streams of one pixel ([`SeedStreams::pixel`]).
#[derive(Clone, Copy, Debug)]
pub struct PixelStreams {
    key: u64,
}

impl SeedStreams {
    pub fn new(seed: u64) -> SeedStreams {
        SeedStreams { key: mix64(seed ^ 0x9e37_79b9_7f4a_7c15) }
    }

    /// The streams of pixel `pixel` (row-major index).
    #[inline]
    pub fn pixel(self, pixel: u64) -> PixelStreams {
        PixelStreams { key: mix64(self.key ^ pixel.wrapping_mul(0xd1b5_4a32_d192_ed03)) }
    }
}

impl PixelStreams {
    /// The stream of the pixel's sample `sample`.
    #[inline]
    pub fn sample(self, sample: u64) -> Rng {
        Rng { state: mix64(self.key ^ sample.wrapping_mul(0xa24b_aed4_963e_e407)) }
    }
}

impl Rng {
    /// The stream of sample `sample` of pixel `pixel` (row-major index).
    pub fn new(seed: u64, pixel: u64, sample: u64) -> Rng {
        SeedStreams::new(seed).pixel(pixel).sample(sample)
    }

    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        mix64(self.state)
    }

    /// Uniform in `[0, 1)` with 24 random bits: every value is exact in
    /// `f32` (test cases for the `f32` mesh code).
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 * (1.0 / (1u32 << 24) as f32)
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
    fn quarter_sine_and_cosine_match_libm() {
        let mut worst = 0.0f64;
        for i in 0..=100_000 {
            let phi = std::f64::consts::FRAC_PI_4 * (2.0 * i as f64 / 100_000.0 - 1.0);
            let (s, c) = sin_cos_quarter(phi);
            let (s0, c0) = phi.sin_cos();
            worst = worst.max((s - s0).abs() / f64::EPSILON).max((c - c0).abs() / f64::EPSILON);
        }
        assert!(worst <= 2.0, "{worst} units of 2^-52 off libm");
    }

    #[test]
    fn kept_rounds_of_the_hash_give_the_streams_of_one_hash() {
        // A stream's start as it was hashed in one go (every image's
        // samples depend on these bits).
        let in_one_go = |seed: u64, pixel: u64, sample: u64| {
            let h = mix64(seed ^ 0x9e37_79b9_7f4a_7c15);
            let h = mix64(h ^ pixel.wrapping_mul(0xd1b5_4a32_d192_ed03));
            Rng { state: mix64(h ^ sample.wrapping_mul(0xa24b_aed4_963e_e407)) }
        };
        for seed in [0, 1, 0x1e25, u64::MAX] {
            let streams = SeedStreams::new(seed);
            for pixel in [0, 1, 4799, u64::MAX] {
                let kept = streams.pixel(pixel);
                for sample in [0, 3, 1 << 40] {
                    let (mut a, mut b) = (kept.sample(sample), in_one_go(seed, pixel, sample));
                    assert_eq!((a.next_u64(), a.next_u64()), (b.next_u64(), b.next_u64()));
                }
            }
        }
    }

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

/// The point of stratum `(a, b)` of an `m x m` grid over `[0, 1)²`: its
/// centre, or (with `jitter`) a uniformly random point in it.
#[inline]
pub fn stratum(a: u32, b: u32, m: u32, jitter: bool, rng: &mut Rng) -> (f64, f64) {
    let (da, db) = if jitter { (rng.next_f64(), rng.next_f64()) } else { (0.5, 0.5) };
    ((a as f64 + da) / m as f64, (b as f64 + db) / m as f64)
}

/// Shirley and Chiu's concentric map of `[0, 1)²` onto the unit disk: strata
/// stay compact and areas are preserved, so a regular grid gives an even
/// pattern on the disk.
#[inline]
pub fn concentric_disk(u: f64, v: f64) -> (f64, f64) {
    let (x, y) = (2.0 * u - 1.0, 2.0 * v - 1.0);
    if x == 0.0 && y == 0.0 {
        return (0.0, 0.0);
    }
    let quarter = std::f64::consts::FRAC_PI_4;
    // The angle is `phi` or `pi/2 - phi` with |phi| <= pi/4, so one short
    // series gives both of its sine and cosine (libm's general `sin_cos`,
    // with its range reduction, was 7% of a depth-of-field render).
    if x.abs() > y.abs() {
        let (s, c) = sin_cos_quarter(quarter * (y / x));
        (x * c, x * s)
    } else {
        let (s, c) = sin_cos_quarter(quarter * (x / y));
        (y * s, y * c)
    }
}

/// The Taylor coefficients of sine and cosine: `SERIES[p]` is the
/// coefficient of `phi^p`, `+-1/p!` with the sign alternating every two
/// powers.
const SERIES: [f64; 19] = {
    let mut f = [1.0; 19];
    let mut p = 1;
    while p < 19 {
        f[p] = f[p - 1] / p as f64;
        p += 1;
    }
    let mut p = 0;
    while p < 19 {
        if p % 4 >= 2 {
            f[p] = -f[p];
        }
        p += 1;
    }
    f
};

/// `(sin phi, cos phi)` for `|phi| <= pi/4` by their Taylor series to the
/// 17th and 18th powers, whose first left-out terms are below 1e-19 there:
/// within a few units in the last place of `f64::sin_cos` (tested).
#[inline]
fn sin_cos_quarter(phi: f64) -> (f64, f64) {
    let z = phi * phi;
    // Horner in z over the odd powers (sine) and the even ones (cosine),
    // on constants.
    let mut s = SERIES[17];
    let mut c = SERIES[18];
    let mut k = 8;
    while k > 0 {
        k -= 1;
        s = SERIES[2 * k + 1] + z * s;
        c = SERIES[2 * k + 2] + z * c;
    }
    (phi * s, SERIES[0] + z * c)
}

/// Samples per axis for a requested total: the next square, `ceil(sqrt(n))`.
pub fn per_axis(n: u32) -> u32 {
    let mut m = (n as f64).sqrt().floor() as u32;
    while m * m < n {
        m += 1;
    }
    m.max(1)
}

/// Two unit vectors completing `w` (unit) to an orthonormal basis.
pub fn basis(w: glam::DVec3) -> (glam::DVec3, glam::DVec3) {
    let a = if w.x.abs() > 0.9 { glam::DVec3::Y } else { glam::DVec3::X };
    let u = w.cross(a).normalize();
    (u, w.cross(u))
}

#[cfg(test)]
mod disk_tests {
    use super::*;

    #[test]
    fn concentric_map_stays_in_the_disk_and_fills_it() {
        let mut inside = 0;
        for a in 0..32 {
            for b in 0..32 {
                let (x, y) = concentric_disk((a as f64 + 0.5) / 32.0, (b as f64 + 0.5) / 32.0);
                assert!(x * x + y * y <= 1.0 + 1e-12);
                if x * x + y * y <= 0.25 {
                    inside += 1;
                }
            }
        }
        // Area preserving: a quarter of the points within radius 1/2.
        assert!((inside as f64 / 1024.0 - 0.25).abs() < 0.02, "{inside}");
        assert_eq!((per_axis(16), per_axis(17), per_axis(1)), (4, 5, 1));
    }
}
