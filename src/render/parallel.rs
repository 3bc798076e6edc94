//! Parallel execution over image rows (rayon work stealing).
//!
//! Every pixel is computed independently from its own coordinates (and, in
//! a second pass, from the first pass's finished buffer), with per-thread
//! scratch buffers that carry no state from one pixel to the next, and the
//! statistics are integer sums; so the image and the counts are
//! bit-identical for every thread count and every run.

use super::integrator::Counters;
use super::world::Scratch;
use rayon::prelude::*;

/// Fills `out` (row-major, `width` per row) with `shade(i, j, ...)`,
/// calling `progress(width)` after each row, and returns the summed
/// counters.
pub fn map_rows<T, F>(width: u32, out: &mut [T], progress: &(dyn Fn(u64) + Sync), shade: F) -> Counters
where
    T: Send,
    F: Fn(u32, u32, &mut Scratch, &mut Counters) -> T + Sync,
{
    // One job per row: rows differ widely in cost (sky against glass), and
    // rayon stops splitting a range that no thread has stolen, so without
    // the cap one thread can be left with a run of expensive rows while the
    // other idles (the showcase at 2 threads: 1.6x instead of 2x).
    out.par_chunks_mut(width as usize)
        .enumerate()
        .with_max_len(1)
        .map_init(Scratch::default, |scratch, (j, row)| {
            let mut counters = Counters::default();
            for (i, value) in row.iter_mut().enumerate() {
                *value = shade(i as u32, j as u32, scratch, &mut counters);
            }
            progress(width as u64);
            counters
        })
        .reduce(Counters::default, |a, b| a + b)
}
