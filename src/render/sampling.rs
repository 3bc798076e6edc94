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

/// The sample pattern of every sampled effect: `count` points over
/// `[0, 1)²`, point `k` at `((k + 1/2) / N, (row(k) + 1/2) / N)`, where `row`
/// is a permutation of `0..N`. Unlike an `m x m` grid every point has its
/// own column and its own row, so an edge close to horizontal or vertical
/// (most edges in a picture: floors, horizons, boxes, checkerboards) is
/// resolved in `N`, not `m`, steps. On the showcase at 8 x 8 pixel samples
/// the RMSE fell from 0.0065 (grid) to 0.0022 (`docs/performance.md`).
///
/// The rows are those of a rank-1 lattice, `row(k) = k g mod N` (Korobov's
/// construction), except for the few counts of [`SEARCHED`]. The generator
/// `g` maximises Zaremba's index, the smallest `max(1, |h1|) max(1, |h2|)`
/// over the non-zero dual vectors (`h1 + g h2 = 0 mod N`): the figure of
/// merit of a lattice for edges and other features along the axes. Ties go
/// to the longer shortest vector (the more even spread), then to the lower
/// centred discrepancy, then to the smaller `g`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Pattern {
    count: u32,
    rows: Rows,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Rows {
    /// `row(k) = k g mod N`.
    Lattice { generator: u32 },
    /// `row(k) = rows[k]`.
    Searched(&'static [u16]),
}

/// Rows searched for 9 and 16 points (3 x 3 and 4 x 4 pixel samples) by
/// `scripts/search-patterns.py`: from the lattice, row swaps that lower the
/// RMS coverage error over random half-planes at every angle (and over
/// random checkerboards), with the error near the axes held at the
/// lattice's. Few points leave a lattice little choice: on fresh random
/// edges at every angle these have 10% less error than the lattice (within
/// 2-3% of the grid's), near the axes the same, on checkerboards 3-4% less,
/// and shifted at random (jitter) no more (`cargo bench --bench patterns`).
/// At 2 x 2 the searched pattern's probes (below) are no longer on the
/// diagonal, and the Whitted scene's adaptive renders got worse; from 25
/// points on the search gained less on edges, and images got worse
/// (`docs/performance.md`, "Searched patterns").
const SEARCHED: [&[u16]; 2] =
    [&[6, 1, 4, 8, 2, 5, 0, 7, 3], &[10, 2, 14, 7, 4, 12, 0, 8, 13, 3, 9, 5, 15, 1, 11, 6]];

impl Pattern {
    /// The pattern of `count` points (at least one).
    pub fn new(count: u32) -> Pattern {
        let count = count.max(1);
        match SEARCHED.iter().find(|rows| rows.len() == count as usize) {
            Some(rows) => Pattern { count, rows: Rows::Searched(rows) },
            None => Pattern::lattice(count),
        }
    }

    /// The lattice of `count` points, for the counts of [`SEARCHED`] too
    /// (what their rows are measured against).
    pub fn lattice(count: u32) -> Pattern {
        let count = count.max(1);
        Pattern { count, rows: Rows::Lattice { generator: best_generator(count) } }
    }

    /// The number of points.
    #[inline]
    pub fn count(self) -> u32 {
        self.count
    }

    /// Point `k` of the pattern, moved by `shift` on the torus: the regular
    /// pattern with a zero shift; with jitter, one uniform random shift per
    /// pattern (Cranley and Patterson's rotation: every point is then
    /// uniform over the square, so the estimate is unbiased, and the points
    /// keep their spacing).
    #[inline]
    pub fn point(self, k: u32, shift: (f64, f64)) -> (f64, f64) {
        let row = match self.rows {
            Rows::Lattice { generator } => (k as u64 * generator as u64 % self.count as u64) as u32,
            Rows::Searched(rows) => rows[k as usize] as u32,
        };
        self.place(k, row, shift)
    }

    /// Every point in order, as [`Pattern::point`] gives them (bit for bit;
    /// tested); a lattice's row is stepped by `g` instead of a division per
    /// point.
    #[inline]
    pub fn points(self, shift: (f64, f64)) -> impl Iterator<Item = (f64, f64)> {
        let mut next = 0;
        (0..self.count).map(move |k| {
            let row = match self.rows {
                Rows::Lattice { generator } => {
                    let row = next;
                    next += generator;
                    if next >= self.count {
                        next -= self.count;
                    }
                    row
                }
                Rows::Searched(rows) => rows[k as usize] as u32,
            };
            self.place(k, row, shift)
        })
    }

    /// The point in column `k` and row `row`, moved by `shift` on the torus.
    #[inline(always)]
    fn place(self, k: u32, row: u32, shift: (f64, f64)) -> (f64, f64) {
        let inv = 1.0 / self.count as f64;
        let wrap = |x: f64| if x >= 1.0 { x - 1.0 } else { x };
        (wrap((k as f64 + 0.5) * inv + shift.0), wrap((row as f64 + 0.5) * inv + shift.1))
    }

    /// The point nearest to `(x, y)` (unshifted; the first one on a tie).
    pub fn nearest(self, x: f64, y: f64) -> u32 {
        let distance = |k: u32| {
            let (px, py) = self.point(k, (0.0, 0.0));
            (px - x).powi(2) + (py - y).powi(2)
        };
        (0..self.count).fold(0, |best, k| if distance(k) < distance(best) { k } else { best })
    }
}

/// The two points of an anti-aliasing pattern traced first (adaptive
/// mode's probes): the ones nearest to `(1/4, 1/4)` and `(3/4, 3/4)`, half a
/// pixel apart on the diagonal (distinct for every pattern of at least four
/// points; tested).
pub fn probe_points(pattern: Pattern) -> [u32; 2] {
    [pattern.nearest(0.25, 0.25), pattern.nearest(0.75, 0.75)]
}

/// The shift of one pattern: none for the regular pattern, one uniform
/// random offset with jitter (see [`Pattern::point`]).
#[inline]
pub fn shift(jitter: bool, rng: &mut Rng) -> (f64, f64) {
    if jitter { (rng.next_f64(), rng.next_f64()) } else { (0.0, 0.0) }
}

/// The lattice generator of [`Pattern::new`]'s choice for `count` points.
fn best_generator(count: u32) -> u32 {
    if count <= 2 {
        return 1;
    }
    let n = count as u64;
    // The generators of the largest Zaremba index (usually two to four).
    let mut best = 0;
    let mut tied = Vec::new();
    for g in (1..n).filter(|&g| gcd(g, n) == 1) {
        let Some(z) = zaremba_index(n, g, best) else { continue };
        if z > best {
            (best, tied) = (z, Vec::new());
        }
        tied.push(g);
    }
    // Among them the most even spread.
    let spread = |g: u64| shortest_squared(n, g);
    let widest = tied.iter().map(|&g| spread(g)).max().unwrap_or(0);
    tied.retain(|&g| spread(g) == widest);
    // The offset of the points by half a cell makes g and N - g different
    // patterns within the pixel (the pixel's edges are not periodic):
    // the one of lower centred discrepancy (Hickernell's, invariant under
    // the pixel's reflections) has the smaller error on edges at every
    // angle, as measured by coverage of random half-planes.
    let discrepancy =
        |g: u64| centred_discrepancy_squared(Pattern { count, rows: Rows::Lattice { generator: g as u32 } });
    // Then the smallest generator (the first of equal discrepancy).
    let mut choice = (f64::INFINITY, 1);
    for &g in &tied {
        let d = discrepancy(g);
        if d < choice.0 {
            choice = (d, g as u32);
        }
    }
    choice.1
}

/// Hickernell's centred L2 discrepancy of the lattice's points, squared.
fn centred_discrepancy_squared(pattern: Pattern) -> f64 {
    let points: Vec<[f64; 2]> = pattern.points((0.0, 0.0)).map(Into::into).collect();
    let n = points.len() as f64;
    let single = |p: &[f64; 2]| {
        p.iter().map(|&x| 1.0 + 0.5 * (x - 0.5).abs() - 0.5 * (x - 0.5).powi(2)).product::<f64>()
    };
    let pair = |p: &[f64; 2], q: &[f64; 2]| {
        (0..2)
            .map(|d| 1.0 + 0.5 * (p[d] - 0.5).abs() + 0.5 * (q[d] - 0.5).abs() - 0.5 * (p[d] - q[d]).abs())
            .product::<f64>()
    };
    let singles: f64 = points.iter().map(single).sum();
    let mut pairs = 0.0;
    for (i, p) in points.iter().enumerate() {
        pairs += pair(p, p);
        for q in &points[i + 1..] {
            pairs += 2.0 * pair(p, q);
        }
    }
    (13.0f64 / 12.0).powi(2) - 2.0 / n * singles + pairs / (n * n)
}

/// Zaremba's index of the lattice `(1, g) / N`, or `None` once it is known to
/// be below `floor`. A dual vector with `|h2| >= r` has `r(h) >= r`, so the
/// search stops at the running minimum.
fn zaremba_index(n: u64, g: u64, floor: u64) -> Option<u64> {
    let mut least = n; // h = (N, 0)
    let mut h2 = 1;
    while h2 < least && h2 < n {
        let h1 = (n - g * h2 % n) % n;
        let h1 = h1.min(n - h1);
        least = least.min(h1.max(1) * h2);
        if least < floor {
            return None;
        }
        h2 += 1;
    }
    Some(least)
}

/// The squared length of the shortest non-zero vector of the integer
/// lattice spanned by `(1, g)` and `(0, N)` (the points times N, on the
/// torus), by Lagrange's reduction.
fn shortest_squared(n: u64, g: u64) -> u64 {
    let norm = |v: (i64, i64)| (v.0 * v.0 + v.1 * v.1) as u64;
    let (mut u, mut v) = ((1i64, g as i64), (0i64, n as i64));
    if norm(u) > norm(v) {
        std::mem::swap(&mut u, &mut v);
    }
    loop {
        let dot = u.0 * v.0 + u.1 * v.1;
        let m = (dot as f64 / norm(u) as f64).round() as i64;
        v = (v.0 - m * u.0, v.1 - m * u.1);
        if norm(v) >= norm(u) {
            return norm(u);
        }
        std::mem::swap(&mut u, &mut v);
    }
}

fn gcd(mut a: u64, mut b: u64) -> u64 {
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a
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
    }
}

#[cfg(test)]
mod pattern_tests {
    use super::*;

    #[test]
    fn generators_are_the_searched_ones() {
        // The choices of a brute-force search (every generator, Zaremba's
        // index by every dual vector, then the rules of `best_generator`),
        // done independently in Python when the rule was chosen.
        let chosen: Vec<(u32, u32)> =
            [4, 9, 16, 25, 36, 49, 64, 100, 144, 256].iter().map(|&n| (n, best_generator(n))).collect();
        assert_eq!(
            chosen,
            [
                (4, 3),
                (9, 4),
                (16, 7),
                (25, 7),
                (36, 11),
                (49, 19),
                (64, 19),
                (100, 37),
                (144, 89),
                (256, 157)
            ]
        );
    }

    #[test]
    fn every_point_has_a_column_and_a_row_of_its_own() {
        // So an edge along an axis is resolved in N steps, not sqrt(N).
        for count in (1..=300).chain((2..=64).map(|n| n * n)) {
            let pattern = Pattern::new(count);
            assert_eq!(pattern.count(), count);
            let (mut columns, mut rows) = (vec![false; count as usize], vec![false; count as usize]);
            for k in 0..count {
                let (x, y) = pattern.point(k, (0.0, 0.0));
                let (c, r) = ((x * count as f64) as usize, (y * count as f64) as usize);
                assert!(!columns[c] && !rows[r], "{count} points: point {k} shares a column or row");
                (columns[c], rows[r]) = (true, true);
            }
        }
    }

    #[test]
    fn shifted_points_stay_in_the_square_and_keep_their_spacing() {
        let pattern = Pattern::new(64);
        let mut rng = Rng::new(5, 0, 0);
        for _ in 0..100 {
            let shift = super::shift(true, &mut rng);
            let moved: Vec<(f64, f64)> = (0..64).map(|k| pattern.point(k, shift)).collect();
            assert!(moved.iter().all(|&(x, y)| (0.0..1.0).contains(&x) && (0.0..1.0).contains(&y)));
            // Still one point per column of width 1/64 (the columns shifted).
            let mut columns: Vec<u64> =
                moved.iter().map(|&(x, _)| ((x - shift.0).rem_euclid(1.0) * 64.0) as u64).collect();
            columns.sort_unstable();
            assert_eq!(columns, (0..64).collect::<Vec<_>>());
        }
        assert_eq!(super::shift(false, &mut rng), (0.0, 0.0));
    }

    #[test]
    fn probes_are_two_points_half_a_pixel_apart_on_the_diagonal() {
        for n in 2..=64u32 {
            let pattern = Pattern::new(n * n);
            let [a, b] = probe_points(pattern);
            assert_ne!(a, b, "{n} x {n}");
            let ((ax, ay), (bx, by)) = (pattern.point(a, (0.0, 0.0)), pattern.point(b, (0.0, 0.0)));
            // Within a cell's spacing of the quarter points.
            let reach = 1.5 / n as f64;
            assert!((ax - 0.25).abs().max((ay - 0.25).abs()) <= reach, "{n}: ({ax}, {ay})");
            assert!((bx - 0.75).abs().max((by - 0.75).abs()) <= reach, "{n}: ({bx}, {by})");
        }
    }

    #[test]
    fn stepping_through_the_points_gives_each_point_bit_for_bit() {
        let mut rng = Rng::new(9, 0, 0);
        for count in [1, 2, 3, 7, 16, 64, 100, 257, 4096] {
            let pattern = Pattern::new(count);
            for shift in [(0.0, 0.0), super::shift(true, &mut rng), (0.999_999_999, 0.5)] {
                let stepped: Vec<(u64, u64)> =
                    pattern.points(shift).map(|(x, y)| (x.to_bits(), y.to_bits())).collect();
                let direct: Vec<(u64, u64)> = (0..count)
                    .map(|k| pattern.point(k, shift))
                    .map(|(x, y)| (x.to_bits(), y.to_bits()))
                    .collect();
                assert_eq!(stepped, direct, "{count} points, shift {shift:?}");
            }
        }
    }
}
