//! Parallel execution over image rows (rayon work stealing).
//!
//! Every pixel is computed independently from its own coordinates, with
//! per-thread scratch buffers that carry no state from one pixel to the
//! next, and the statistics are integer sums; so the image and the counts
//! are bit-identical for every thread count and every run.

use super::integrator::Counters;
use super::world::Scratch;
use glam::DVec3;
use rayon::prelude::*;

/// What the row loop adds up.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Totals {
    pub counters: Counters,
    /// Pixels whose value had a NaN or infinite channel (written as 0).
    pub nonfinite: u64,
}

/// Fills `pixels` (row-major, `width` per row) with `shade(i, j, ...)`,
/// calling `progress(width)` after each row.
pub fn render_rows<F>(
    width: u32,
    pixels: &mut [[f32; 3]],
    progress: &(dyn Fn(u64) + Sync),
    shade: F,
) -> Totals
where
    F: Fn(u32, u32, &mut Scratch, &mut Counters) -> DVec3 + Sync,
{
    pixels
        .par_chunks_mut(width as usize)
        .enumerate()
        .map_init(Scratch::default, |scratch, (j, row)| {
            let mut totals = Totals::default();
            for (i, out) in row.iter_mut().enumerate() {
                let c = shade(i as u32, j as u32, scratch, &mut totals.counters);
                let v = [c.x as f32, c.y as f32, c.z as f32];
                if v.iter().all(|x| x.is_finite()) {
                    *out = v;
                } else {
                    totals.nonfinite += 1;
                    *out = [0.0; 3];
                }
            }
            progress(width as u64);
            totals
        })
        .reduce(Totals::default, |a, b| Totals {
            counters: a.counters + b.counters,
            nonfinite: a.nonfinite + b.nonfinite,
        })
}
