//! The CSR kernels behind [`Dynamics`](crate::Dynamics), generic over the
//! storage of row pointers and probabilities so that [`Transition`]
//! (`usize`/`f64`) and [`CompactTransition`] (`u32`/`f32`) share one
//! implementation.
//!
//! [`Transition`]: crate::Transition
//! [`CompactTransition`]: crate::CompactTransition

use std::ops::Range;

/// A stored row pointer.
pub(crate) trait RowPtr: Copy + Send + Sync {
    fn get(self) -> usize;
}

impl RowPtr for usize {
    #[inline(always)]
    fn get(self) -> usize {
        self
    }
}

impl RowPtr for u32 {
    #[inline(always)]
    fn get(self) -> usize {
        self as usize
    }
}

/// A stored probability, widened to `f64` before any arithmetic.
pub(crate) trait Prob: Copy + Send + Sync + Into<f64> {}

impl Prob for f64 {}
impl Prob for f32 {}

/// How far ahead, in stored entries, the kernels ask the CPU to fetch the
/// transition's values and successors. Rows are short (a few entries), so
/// the hardware prefetcher, which learns a stream only after several misses
/// in a row, falls behind the kernels' pace; a hint one row at a time keeps
/// the next 2 KB of values (1 KB of successors) on their way. 256 entries
/// was the best of 64-1024 on the paper-scale model.
const PREFETCH_AHEAD: usize = 256;

/// Asks the CPU to bring the cache line of `s[i]` into its caches; no
/// effect on any result. `i` may lie past the end of `s`: a prefetch hint
/// never faults, so the address is not checked (a compare and branch per
/// row of the kernels otherwise).
#[inline(always)]
fn prefetch<T>(s: &[T], i: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        let p = s.as_ptr().wrapping_add(i);
        #[allow(unsafe_code)]
        // SAFETY: SSE is part of the x86-64 baseline, and a prefetch hint
        // never faults, whatever the address; `wrapping_add` computes the
        // address without the in-bounds requirement of `add`.
        unsafe {
            std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(p.cast());
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (s, i);
}

/// Prefetches the entries [`PREFETCH_AHEAD`] past `q` of both arrays.
#[inline(always)]
fn prefetch_entries<V>(indices: &[u32], values: &[V], q: usize) {
    prefetch(values, q + PREFETCH_AHEAD);
    prefetch(indices, q + PREFETCH_AHEAD);
}

/// `out[k] = sum_q values[q] * v[indices[q]]` over the entries of row `k` of
/// the rows that `ptr` (their `len + 1` pointers) delimits.
///
/// The inner loop reads without bounds checks: they were three compares and
/// branches per stored entry, about a third of the loop's instructions, and
/// the validated CSR types guarantee what they would test.
///
/// # Safety
/// `ptr` is non-decreasing, its last pointer is at most `indices.len()` and
/// `values.len()`, and `indices[q] < v.len()` for every entry `q` of the
/// rows. [`Transition`](crate::Transition) and
/// [`CompactTransition`](crate::CompactTransition) hold these for any
/// sub-slice of their row pointers and a `v` of length `S`.
#[inline]
#[allow(unsafe_code)]
pub(crate) unsafe fn gather<P: RowPtr, V: Prob>(
    ptr: &[P],
    indices: &[u32],
    values: &[V],
    v: &[f64],
    out: &mut [f64],
) {
    debug_assert!(ptr.windows(2).all(|w| w[0].get() <= w[1].get()));
    debug_assert!(ptr.last().map_or(0, |p| p.get()) <= indices.len().min(values.len()));
    // Carrying the start from the previous row and indexing (rather than
    // zipping two sub-slices per row) was measured 1.3-2x faster on the
    // paper-scale model.
    let mut lo = ptr[0].get();
    for (o, &hi) in out.iter_mut().zip(&ptr[1..]) {
        let hi = hi.get();
        prefetch_entries(indices, values, lo);
        let mut acc = 0.0;
        for q in lo..hi {
            debug_assert!((indices[q] as usize) < v.len());
            // SAFETY: `q < hi <= ptr.last() <= len` of both arrays, and the
            // successor is below `v.len()` (the caller's contract).
            let (j, p) = unsafe { (*indices.get_unchecked(q) as usize, *values.get_unchecked(q)) };
            // SAFETY: `j < v.len()`, as above.
            acc += p.into() * unsafe { *v.get_unchecked(j) };
        }
        *o = acc;
        lo = hi;
    }
}

/// For the rows `ptr` delimits, adds `mass[k * n_dists + m] * values[q]` to
/// `out[indices[q] * n_dists + m]`; rows without mass are skipped. Returns
/// the range of successors written (rows are sorted, so a row's first and
/// last entries bound it). Reads and writes without bounds checks in its
/// inner loop, as [`gather`] does.
///
/// # Safety
/// As [`gather`], with `indices[q] < out.len() / n_dists` in place of
/// `indices[q] < v.len()`.
#[inline]
#[allow(unsafe_code)]
pub(crate) unsafe fn push<P: RowPtr, V: Prob>(
    ptr: &[P],
    indices: &[u32],
    values: &[V],
    mass: &[f64],
    n_dists: usize,
    out: &mut [f64],
) -> Range<usize> {
    debug_assert!(ptr.windows(2).all(|w| w[0].get() <= w[1].get()));
    debug_assert!(ptr.last().map_or(0, |p| p.get()) <= indices.len().min(values.len()));
    match n_dists {
        // SAFETY: `push_fixed` has this function's contract.
        1 => unsafe { push_fixed::<1, P, V>(ptr, indices, values, mass, out) },
        // SAFETY: as above.
        2 => unsafe { push_fixed::<2, P, V>(ptr, indices, values, mass, out) },
        // SAFETY: as above.
        3 => unsafe { push_fixed::<3, P, V>(ptr, indices, values, mass, out) },
        // SAFETY: as above.
        4 => unsafe { push_fixed::<4, P, V>(ptr, indices, values, mass, out) },
        _ => {
            let mut span = Span::new();
            let mut lo = ptr[0].get();
            for (m, &hi) in mass.chunks_exact(n_dists).zip(&ptr[1..]) {
                let hi = hi.get();
                prefetch_entries(indices, values, lo);
                if lo < hi && m.iter().any(|&x| x != 0.0) {
                    span.add(indices[lo] as usize, indices[hi - 1] as usize);
                    for q in lo..hi {
                        let j = indices[q] as usize * n_dists;
                        let p: f64 = values[q].into();
                        for (o, &x) in out[j..j + n_dists].iter_mut().zip(m) {
                            *o += x * p;
                        }
                    }
                }
                lo = hi;
            }
            span.range()
        }
    }
}

/// The push for `M` distributions known at compile time, so the inner loop
/// over distributions unrolls (the common cases: D alone, D and F, D, F and
/// a test set).
///
/// # Safety
/// As [`push`].
#[inline]
#[allow(unsafe_code)]
unsafe fn push_fixed<const M: usize, P: RowPtr, V: Prob>(
    ptr: &[P],
    indices: &[u32],
    values: &[V],
    mass: &[f64],
    out: &mut [f64],
) -> Range<usize> {
    let mut span = Span::new();
    let mut lo = ptr[0].get();
    for (m, &hi) in mass.chunks_exact(M).zip(&ptr[1..]) {
        let hi = hi.get();
        prefetch_entries(indices, values, lo);
        let m: &[f64; M] = m.try_into().expect("chunks_exact gives M");
        // SAFETY: `lo <= hi <= len` of both arrays and the successors' slots
        // lie inside `out` (the contract).
        unsafe { push_row(indices, values, lo, hi, m, out, &mut span) };
        lo = hi;
    }
    span.range()
}

/// Adds `m[k] * values[q]` to `out[indices[q] * M + k]` for the entries
/// `lo..hi` of one row and notes its successors in `span`; a row without
/// mass or entries is skipped.
///
/// # Safety
/// `lo <= hi <= ` the length of both arrays, and `(indices[q] + 1) * M <=
/// out.len()` for each entry `q` of the row.
#[inline(always)]
#[allow(unsafe_code)]
unsafe fn push_row<const M: usize, V: Prob>(
    indices: &[u32],
    values: &[V],
    lo: usize,
    hi: usize,
    m: &[f64; M],
    out: &mut [f64],
    span: &mut Span,
) {
    if lo < hi && m.iter().any(|&x| x != 0.0) {
        // SAFETY: `lo < hi <= len` of both arrays (the contract).
        let (first, last) = unsafe { (*indices.get_unchecked(lo), *indices.get_unchecked(hi - 1)) };
        span.add(first as usize, last as usize);
        for q in lo..hi {
            debug_assert!((indices[q] as usize + 1) * M <= out.len());
            // SAFETY: `q < hi <= len` of both arrays, and the successor's
            // `M` slots `j..j + M` lie inside `out` (the contract).
            unsafe {
                let j = *indices.get_unchecked(q) as usize * M;
                let p: f64 = (*values.get_unchecked(q)).into();
                let o = out.as_mut_ptr().add(j);
                for (k, &x) in m.iter().enumerate() {
                    *o.add(k) += x * p;
                }
            }
        }
    }
}

/// The push of the mass a policy sends on from a state distribution, for
/// `M` distributions known at compile time: row `(s, a)` (the `k`-th state
/// of the block) carries `d[k * M + m] * pi[k * A + a]`, computed as the row
/// is reached and pushed as [`push_fixed`] pushes it, with the same bits as
/// [`spread_mass`](crate::spread_mass) followed by `push_fixed`, without
/// storing the mass. States without mass are skipped whole.
///
/// # Safety
/// As [`push`], with `ptr` holding `A` rows per state of `d`.
#[inline]
#[allow(unsafe_code)]
pub(crate) unsafe fn push_policy<const M: usize, P: RowPtr, V: Prob>(
    ptr: &[P],
    indices: &[u32],
    values: &[V],
    d: &[f64],
    pi: &[f64],
    a_n: usize,
    out: &mut [f64],
) -> Range<usize> {
    debug_assert_eq!(ptr.len(), d.len() / M * a_n + 1);
    debug_assert!(ptr.windows(2).all(|w| w[0].get() <= w[1].get()));
    debug_assert!(ptr.last().map_or(0, |p| p.get()) <= indices.len().min(values.len()));
    let mut span = Span::new();
    for ((dm, p), rows) in d
        .chunks_exact(M)
        .zip(pi.chunks_exact(a_n))
        .zip(ptr.windows(a_n + 1).step_by(a_n))
    {
        let dm: &[f64; M] = dm.try_into().expect("chunks_exact gives M");
        if dm.iter().all(|&x| x == 0.0) {
            continue;
        }
        let mut lo = rows[0].get();
        for (&pa, &hi) in p.iter().zip(&rows[1..]) {
            let hi = hi.get();
            prefetch_entries(indices, values, lo);
            let mut m = [0.0; M];
            for (x, &dk) in m.iter_mut().zip(dm) {
                *x = dk * pa;
            }
            // SAFETY: as in `push_fixed`.
            unsafe { push_row(indices, values, lo, hi, &m, out, &mut span) };
            lo = hi;
        }
    }
    span.range()
}

/// The smallest and largest successor written so far (shared by every
/// `Dynamics` implementation of this crate).
pub(crate) struct Span {
    min: usize,
    max: usize,
}

impl Span {
    #[inline(always)]
    pub(crate) fn new() -> Self {
        Span {
            min: usize::MAX,
            max: 0,
        }
    }

    /// Notes that successors `first..=last` may have been written.
    #[inline(always)]
    pub(crate) fn add(&mut self, first: usize, last: usize) {
        self.min = self.min.min(first);
        self.max = self.max.max(last);
    }

    /// The range written (empty if nothing was).
    pub(crate) fn range(&self) -> Range<usize> {
        if self.min > self.max {
            0..0
        } else {
            self.min..self.max + 1
        }
    }
}

/// Panics unless a push's output holds `n_states * n_dists` values (what
/// the unchecked kernels rely on; a caller bug otherwise).
#[inline]
#[track_caller]
pub(crate) fn assert_push_output(len: usize, n_states: usize, n_dists: usize) {
    assert!(
        len >= n_states * n_dists,
        "out has {len} values for {n_states} states x {n_dists} distributions"
    );
}

/// `impl Dynamics` for a CSR type with fields `n_states`, `n_actions`,
/// `indptr: Vec<impl RowPtr>`, `indices: Vec<u32>`, `values: Vec<impl Prob>`
/// and a `memory_bytes()` method: one implementation for every storage.
macro_rules! csr_dynamics {
    ($ty:ty) => {
        impl $crate::dynamics::Dynamics for $ty {
            fn n_states(&self) -> usize {
                self.n_states
            }

            fn n_actions(&self) -> usize {
                self.n_actions
            }

            #[inline]
            fn expected_next(&self, v: &[f64], states: std::ops::Range<usize>, out: &mut [f64]) {
                let a_n = self.n_actions;
                assert!(
                    v.len() >= self.n_states,
                    "v has {} values for {} states",
                    v.len(),
                    self.n_states
                );
                debug_assert_eq!(out.len(), states.len() * a_n);
                let ptr = &self.indptr[states.start * a_n..=states.end * a_n];
                // SAFETY: the type's rows were validated on construction
                // (non-decreasing pointers ending at the entry count, every
                // successor below `n_states`), and `v` has `n_states` values.
                #[allow(unsafe_code)]
                unsafe {
                    $crate::kernels::gather(ptr, &self.indices, &self.values, v, out)
                };
            }

            fn probability(&self, s: usize, a: usize, s_next: usize) -> f64 {
                assert!(
                    s < self.n_states && a < self.n_actions && s_next < self.n_states,
                    "({s}, {a}, {s_next}) out of range"
                );
                let r = s * self.n_actions + a;
                let (lo, hi) = (
                    $crate::kernels::RowPtr::get(self.indptr[r]),
                    $crate::kernels::RowPtr::get(self.indptr[r + 1]),
                );
                match self.indices[lo..hi].binary_search(&(s_next as u32)) {
                    Ok(k) => self.values[lo + k].into(),
                    Err(_) => 0.0,
                }
            }

            #[inline]
            fn push(
                &self,
                states: std::ops::Range<usize>,
                mass: &[f64],
                n_dists: usize,
                out: &mut [f64],
            ) -> std::ops::Range<usize> {
                let a_n = self.n_actions;
                debug_assert_eq!(mass.len(), states.len() * a_n * n_dists);
                $crate::kernels::assert_push_output(out.len(), self.n_states, n_dists);
                let ptr = &self.indptr[states.start * a_n..=states.end * a_n];
                // SAFETY: as in `expected_next`, with `out` holding
                // `n_states * n_dists` values.
                #[allow(unsafe_code)]
                unsafe {
                    $crate::kernels::push(ptr, &self.indices, &self.values, mass, n_dists, out)
                }
            }

            #[inline]
            fn push_policy_partial(
                &self,
                states: std::ops::Range<usize>,
                d: &[f64],
                pi: &[f64],
                n_dists: usize,
                mass: &mut [f64],
                out: &mut [f64],
            ) -> std::ops::Range<usize> {
                let a_n = self.n_actions;
                assert!(
                    d.len() == states.len() * n_dists && pi.len() == states.len() * a_n,
                    "{} distribution values and {} policy values for {} states",
                    d.len(),
                    pi.len(),
                    states.len()
                );
                $crate::kernels::assert_push_output(out.len(), self.n_states, n_dists);
                let ptr = &self.indptr[states.start * a_n..=states.end * a_n];
                let (ix, vals) = (&self.indices[..], &self.values[..]);
                // SAFETY: as in `push`; `ptr` holds `A` rows for each of the
                // `states.len()` states of `d`.
                #[allow(unsafe_code)]
                unsafe {
                    match n_dists {
                        1 => {
                            $crate::kernels::push_policy::<1, _, _>(ptr, ix, vals, d, pi, a_n, out)
                        }
                        2 => {
                            $crate::kernels::push_policy::<2, _, _>(ptr, ix, vals, d, pi, a_n, out)
                        }
                        3 => {
                            $crate::kernels::push_policy::<3, _, _>(ptr, ix, vals, d, pi, a_n, out)
                        }
                        4 => {
                            $crate::kernels::push_policy::<4, _, _>(ptr, ix, vals, d, pi, a_n, out)
                        }
                        _ => {
                            $crate::spread_mass(d, pi, a_n, n_dists, mass);
                            $crate::kernels::push(ptr, ix, vals, mass, n_dists, out)
                        }
                    }
                }
            }

            fn sample_next(&self, s: usize, a: usize, rng: &mut dyn rand::RngCore) -> usize {
                assert!(
                    s < self.n_states && a < self.n_actions,
                    "row ({s}, {a}) out of range"
                );
                let r = s * self.n_actions + a;
                let lo = $crate::kernels::RowPtr::get(self.indptr[r]);
                let hi = $crate::kernels::RowPtr::get(self.indptr[r + 1]);
                let u: f64 = rand::Rng::random(rng);
                let k = $crate::dynamics::draw_index(&self.values[lo..hi], u);
                self.indices[lo + k] as usize
            }

            fn work_before(&self, s: usize) -> usize {
                // Each stored entry costs about as much as a row start.
                $crate::kernels::RowPtr::get(self.indptr[s * self.n_actions]) + s * self.n_actions
            }

            fn sweep_bytes(&self) -> usize {
                self.memory_bytes()
            }
        }
    };
}
pub(crate) use csr_dynamics;
