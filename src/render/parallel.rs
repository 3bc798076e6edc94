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
use std::sync::Mutex;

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
    //
    // One scratch per worker thread for the whole pass, not one per job
    // (`map_init` makes one per row then): a fresh scratch's octree
    // mailbox alone is cleared over every object (40 kB on 10,000
    // spheres, 7 M instructions a 160 x 120 render), and its buffers grow
    // again. A worker only ever locks its own, so the lock never waits.
    let scratches: Vec<Mutex<Scratch>> =
        (0..rayon::current_num_threads()).map(|_| Mutex::new(Scratch::default())).collect();
    out.par_chunks_mut(width as usize)
        .enumerate()
        .with_max_len(1)
        .map(|(j, row)| {
            let slot = rayon::current_thread_index().unwrap_or(0) % scratches.len();
            let mut scratch = scratches[slot].lock().unwrap_or_else(|poisoned| poisoned.into_inner());
            let mut counters = Counters::default();
            for (i, value) in row.iter_mut().enumerate() {
                *value = shade(i as u32, j as u32, &mut scratch, &mut counters);
            }
            progress(width as u64);
            counters
        })
        .reduce(Counters::default, |a, b| a + b)
}
