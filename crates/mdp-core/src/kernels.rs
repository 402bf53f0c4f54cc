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

/// Asks the CPU to bring `s[i]` into its caches, if there is such an
/// element; no effect on any result.
#[inline(always)]
fn prefetch<T>(s: &[T], i: usize) {
    #[cfg(target_arch = "x86_64")]
    if let Some(x) = s.get(i) {
        #[allow(unsafe_code)]
        // SAFETY: SSE is part of the x86-64 baseline, and a prefetch hint
        // never faults; the address is that of an element of `s`.
        unsafe {
            std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(
                (x as *const T).cast(),
            );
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
#[inline]
pub(crate) fn gather<P: RowPtr, V: Prob>(
    ptr: &[P],
    indices: &[u32],
    values: &[V],
    v: &[f64],
    out: &mut [f64],
) {
    // Carrying the start from the previous row and indexing (rather than
    // zipping two sub-slices per row) was measured 1.3-2x faster on the
    // paper-scale model.
    let mut lo = ptr[0].get();
    for (o, &hi) in out.iter_mut().zip(&ptr[1..]) {
        let hi = hi.get();
        prefetch_entries(indices, values, lo);
        let mut acc = 0.0;
        for q in lo..hi {
            acc += values[q].into() * v[indices[q] as usize];
        }
        *o = acc;
        lo = hi;
    }
}

/// For the rows `ptr` delimits, adds `mass[k * n_dists + m] * values[q]` to
/// `out[indices[q] * n_dists + m]`; rows without mass are skipped. Returns
/// the range of successors written (rows are sorted, so a row's first and
/// last entries bound it).
#[inline]
pub(crate) fn push<P: RowPtr, V: Prob>(
    ptr: &[P],
    indices: &[u32],
    values: &[V],
    mass: &[f64],
    n_dists: usize,
    out: &mut [f64],
) -> Range<usize> {
    match n_dists {
        1 => push_fixed::<1, P, V>(ptr, indices, values, mass, out),
        2 => push_fixed::<2, P, V>(ptr, indices, values, mass, out),
        3 => push_fixed::<3, P, V>(ptr, indices, values, mass, out),
        4 => push_fixed::<4, P, V>(ptr, indices, values, mass, out),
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
#[inline]
fn push_fixed<const M: usize, P: RowPtr, V: Prob>(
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
        if lo < hi && m.iter().any(|&x| x != 0.0) {
            span.add(indices[lo] as usize, indices[hi - 1] as usize);
            for q in lo..hi {
                let j = indices[q] as usize * M;
                let p: f64 = values[q].into();
                let o: &mut [f64; M] = (&mut out[j..j + M]).try_into().expect("M entries");
                for k in 0..M {
                    o[k] += m[k] * p;
                }
            }
        }
        lo = hi;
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
                debug_assert_eq!(v.len(), self.n_states);
                debug_assert_eq!(out.len(), states.len() * a_n);
                let ptr = &self.indptr[states.start * a_n..=states.end * a_n];
                $crate::kernels::gather(ptr, &self.indices, &self.values, v, out);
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
                debug_assert_eq!(out.len(), self.n_states * n_dists);
                let ptr = &self.indptr[states.start * a_n..=states.end * a_n];
                $crate::kernels::push(ptr, &self.indices, &self.values, mass, n_dists, out)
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
