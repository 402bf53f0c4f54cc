//! What the host can give: a STREAM-like read and a compute probe that
//! touches only L1.

use soft_planner::exp_nonpositive;

/// A 1 GiB array of f64 for the STREAM-like read, first touched in parallel.
pub(crate) fn stream_array() -> Vec<f64> {
    use rayon::prelude::*;
    let n = (1usize << 30) / 8;
    let mut a = vec![0.0f64; n];
    a.par_chunks_mut(1 << 16)
        .enumerate()
        .for_each(|(i, c)| c.fill(i as f64 * 1e-9));
    a
}

/// A STREAM-like read of `a` on the current pool, in fixed chunks; returns
/// the sum. Each chunk is summed into 8 independent accumulators: a single
/// running sum is a chain of dependent additions (4 cycles each) that caps
/// the read below what the memory delivers (measured: 5.7 against 8.7 GB/s
/// on one thread).
pub(crate) fn stream_read(a: &[f64]) -> f64 {
    use rayon::prelude::*;
    a.par_chunks(1 << 16).map(sum8).sum()
}

/// Tasks of the compute probe; a multiple of every thread count compared.
pub(crate) const PROBE_TASKS: usize = 16;
/// Values per probe task: 16 KiB, well inside a core's L1 data cache.
pub(crate) const PROBE_LEN: usize = 2048;
/// Sweeps of [`exp_nonpositive`] over a task's values.
pub(crate) const PROBE_SWEEPS: usize = 4000;

/// Work that reads no memory beyond L1: [`PROBE_TASKS`] independent tasks on
/// the current pool, each iterating `x <- exp(-x)` over its own
/// [`PROBE_LEN`] values `sweeps` times ([`PROBE_SWEEPS`] in the bench),
/// with the backward pass's [`exp_nonpositive`]. The total work does not
/// depend on the thread count, so its 1- / 2-thread time ratio is what the
/// host's second core delivers. Returns the sum of the values, each of
/// which tends to the fixed point of `x = exp(-x)` (the omega constant).
pub(crate) fn compute_probe(sweeps: usize) -> f64 {
    use rayon::prelude::*;
    (0..PROBE_TASKS)
        .into_par_iter()
        .map(|t| {
            let mut x: Vec<f64> = (0..PROBE_LEN)
                .map(|i| (t * PROBE_LEN + i) as f64 / (PROBE_TASKS * PROBE_LEN) as f64)
                .collect();
            for _ in 0..sweeps {
                for v in &mut x {
                    *v = exp_nonpositive(-*v);
                }
            }
            x.iter().sum::<f64>()
        })
        .sum()
}

/// The sum of `c` in 8 interleaved partial sums, so the additions do not
/// wait on each other and the loop vectorises.
pub(crate) fn sum8(c: &[f64]) -> f64 {
    let mut acc = [0.0f64; 8];
    let mut it = c.chunks_exact(8);
    for x in &mut it {
        for k in 0..8 {
            acc[k] += x[k];
        }
    }
    acc.iter().sum::<f64>() + it.remainder().iter().sum::<f64>()
}
