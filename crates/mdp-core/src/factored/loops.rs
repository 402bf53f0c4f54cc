//! The inner loops of [`FactoredTransition`](super::FactoredTransition)'s
//! operators: the column pushes of the forward pass, the per-run sums of
//! the backup, and the instruction sets the policy push is compiled for.

/// `dst[k] += m[k * stride + a] * w` for every `k` of `dst`: one action's
/// column of a run's mass, pushed along one controlled successor. Out of
/// line so that its loop keeps the stride and pointers in registers whatever
/// the register pressure of the caller it would be inlined into (inlined in
/// the forward pass's block loop, the stride was reloaded from the stack at
/// every element, a loop-carried chain through memory: measured 0.35 ->
/// 0.40 s per navigation-scale forward pass at h = 30).
#[inline(never)]
pub(super) fn add_column(dst: &mut [f64], m: &[f64], stride: usize, a: usize, w: f64) {
    for (o, mm) in dst.iter_mut().zip(m.chunks_exact(stride)) {
        *o += mm[a] * w;
    }
}

/// [`add_column`] for `M` distributions at once: `dst[k * M + j] +=
/// m[k * row + a * M + j] * w`, with `M` known at compile time so that each
/// state's `M` values are one short vector operation rather than a loop of
/// `M` trips (the loop of `M = 2` cost three times the single
/// distribution's push: 4.2 against 1.2 s per navigation-scale forward pass
/// at h = 30). Each output is the same sum in the same order as the
/// loop's, so the bits do not change.
#[inline(never)]
pub(super) fn add_columns<const M: usize>(
    dst: &mut [f64],
    m: &[f64],
    row: usize,
    a: usize,
    w: f64,
) {
    for (o, mm) in dst.chunks_exact_mut(M).zip(m.chunks_exact(row)) {
        let o: &mut [f64; M] = o.try_into().expect("chunks of M");
        let y: &[f64; M] = mm[a * M..(a + 1) * M].try_into().expect("M values");
        for j in 0..M {
            o[j] += y[j] * w;
        }
    }
}

/// `dst[k] += src[k] * w`: one action's mass over a run, laid out
/// action-major and so contiguous, pushed along one controlled successor.
/// Each output is the same product added in the same order as
/// [`add_column`]'s, so the bits do not change.
#[inline(never)]
pub(super) fn add_contiguous(dst: &mut [f64], src: &[f64], w: f64) {
    add_contiguous_body(dst, src, w)
}

#[inline(always)]
pub(super) fn add_contiguous_body(dst: &mut [f64], src: &[f64], w: f64) {
    for (o, &x) in dst.iter_mut().zip(src) {
        *o += x * w;
    }
}

/// [`add_contiguous`] compiled with AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline(never)]
pub(super) fn add_contiguous_avx2(dst: &mut [f64], src: &[f64], w: f64) {
    add_contiguous_body(dst, src, w)
}

/// The instruction set the forward pass's policy push is compiled for:
/// [`Base`], the target's baseline, or on x86-64 [`Avx2`] where the CPU
/// reports it (chosen at each call; `std` caches the detection). The
/// kernels are additions and multiplications, which Rust never contracts
/// into fused multiply-adds, so both give the same bits; the wider one
/// runs 4 values per instruction rather than 2 (7-11 % off the
/// navigation-sized model's forward pass: `benchsuite/`).
pub(super) trait Width {
    /// [`add_contiguous`] for this instruction set.
    fn add_contiguous(dst: &mut [f64], src: &[f64], w: f64);
}

/// The target's baseline.
pub(super) struct Base;

impl Width for Base {
    #[inline(always)]
    fn add_contiguous(dst: &mut [f64], src: &[f64], w: f64) {
        add_contiguous(dst, src, w)
    }
}

/// AVX2: used only inside `FactoredTransition::push_policy_avx2`, which
/// runs only on a CPU that reports AVX2.
#[cfg(target_arch = "x86_64")]
pub(super) struct Avx2;

#[cfg(target_arch = "x86_64")]
impl Width for Avx2 {
    #[inline(always)]
    fn add_contiguous(dst: &mut [f64], src: &[f64], w: f64) {
        // SAFETY: `Avx2` runs only where the CPU has AVX2 (see above).
        #[allow(unsafe_code)]
        unsafe {
            add_contiguous_avx2(dst, src, w)
        }
    }
}

/// `FactoredTransition::spread_action_major` for `M` distributions known
/// at compile time: the same products, added in the same order, so the same
/// bits, with each state's `M` values a fixed-size array the compiler keeps
/// in registers instead of a loop of unknown length.
#[inline(always)]
pub(super) fn spread_columns<const M: usize>(
    len: usize,
    a_n: usize,
    d: &[f64],
    pi: &[f64],
    occ: Option<(f64, &mut [f64])>,
    mass: &mut [f64],
) {
    let d: &[[f64; M]] = as_arrays(d);
    if let Some((g, occ)) = occ {
        let occ: &mut [[f64; M]] = as_arrays_mut(occ);
        for ((dk, pk), ok) in d
            .iter()
            .zip(pi.chunks_exact(a_n))
            .zip(occ.chunks_exact_mut(a_n))
        {
            for (&p, o) in pk.iter().zip(ok) {
                for m in 0..M {
                    o[m] += g * (dk[m] * p);
                }
            }
        }
    }
    let mass: &mut [[f64; M]] = as_arrays_mut(mass);
    for (a, col) in mass.chunks_exact_mut(len).enumerate() {
        for ((x, dk), pk) in col.iter_mut().zip(d).zip(pi.chunks_exact(a_n)) {
            let p = pk[a];
            for m in 0..M {
                x[m] = dk[m] * p;
            }
        }
    }
}

/// `v` as arrays of `M` (its length is a multiple of `M`).
pub(super) fn as_arrays<const M: usize>(v: &[f64]) -> &[[f64; M]] {
    let (arrays, rest) = v.as_chunks::<M>();
    debug_assert!(rest.is_empty());
    arrays
}

/// `v` as mutable arrays of `M` (its length is a multiple of `M`).
pub(super) fn as_arrays_mut<const M: usize>(v: &mut [f64]) -> &mut [[f64; M]] {
    let (arrays, rest) = v.as_chunks_mut::<M>();
    debug_assert!(rest.is_empty());
    arrays
}

/// `sum_q cv[q] U[ci[q] * n_p + p_lo + i]` for `i < LANES`, over the
/// entries `lo..hi` of one controlled row, in entry order, without bounds
/// checks: they were four compares and branches per entry around two
/// vector multiply-adds.
///
/// # Safety
/// `lo <= hi <= ci.len(), cv.len()`; for every entry `q` of `lo..hi`,
/// `(ci[q] + 1) * n_p <= u.len()`; and `p_lo + LANES <= n_p`.
#[inline(always)]
#[allow(unsafe_code)]
pub(super) unsafe fn lanes_dot(
    lo: usize,
    hi: usize,
    ci: &[u32],
    cv: &[f64],
    u: &[f64],
    n_p: usize,
    p_lo: usize,
) -> [f64; LANES] {
    debug_assert!(hi <= ci.len() && hi <= cv.len() && p_lo + LANES <= n_p);
    let mut acc = [0.0f64; LANES];
    for q in lo..hi {
        // SAFETY: `q < hi`, within both arrays (the caller's contract).
        let (c2, w) = unsafe { (*ci.get_unchecked(q) as usize, *cv.get_unchecked(q)) };
        let base = c2 * n_p + p_lo;
        debug_assert!(base + LANES <= u.len());
        // SAFETY: `base + LANES <= (c2 + 1) * n_p <= u.len()`.
        let line = unsafe { &*(u.as_ptr().add(base) as *const [f64; LANES]) };
        for i in 0..LANES {
            acc[i] += w * line[i];
        }
    }
    acc
}

/// States of a run computed in registers by the prepared backup (the
/// planner's sub-block).
pub(super) const LANES: usize = 8;

/// Values of the stack scratch of `FactoredTransition`'s prepared
/// backup: a run of up to `TMP / A` states at a time.
pub(super) const TMP: usize = 512;

/// The passive factor by column: for each successor `p'`, the states `p`
/// that reach it and `P_P(p' | p)`, sorted by `p` (the order a row-by-row
/// scatter adds them in), so the forward pass's passive stage can pull
/// each output as one sum instead of scattering into it. Built once with
/// the model; as large as the passive factor.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Incoming {
    ptr: Vec<usize>,
    from: Vec<u32>,
    prob: Vec<f64>,
}

impl Incoming {
    /// The columns of the CSR rows `(pp, pi, pv)` over `n` states (a
    /// validated factor: `pp` non-decreasing from 0, every `pi[q] < n`).
    pub(super) fn new(n: usize, pp: &[usize], pi: &[u32], pv: &[f64]) -> Self {
        let nnz = pp[pp.len() - 1];
        let mut ptr = vec![0usize; n + 1];
        for &j in &pi[..nnz] {
            ptr[j as usize + 1] += 1;
        }
        for j in 0..n {
            ptr[j + 1] += ptr[j];
        }
        let mut next = ptr[..n].to_vec();
        let (mut from, mut prob) = (vec![0u32; nnz], vec![0.0; nnz]);
        for p in 0..pp.len() - 1 {
            for q in pp[p]..pp[p + 1] {
                let slot = &mut next[pi[q] as usize];
                from[*slot] = p as u32;
                prob[*slot] = pv[q];
                *slot += 1;
            }
        }
        Incoming { ptr, from, prob }
    }

    /// Bytes held.
    pub(super) fn memory_bytes(&self) -> usize {
        8 * self.ptr.len() + 4 * self.from.len() + 8 * self.prob.len()
    }

    /// `out[p'] = sum_p P_P(p' | p) w[p]` for every `p'`, each sum from
    /// `0.0` over `p` in increasing order: the bits of scattering `w` row by
    /// row into a zeroed `out`.
    pub(super) fn pull(&self, w: &[f64], out: &mut [f64]) {
        let n = self.ptr.len() - 1;
        assert!(w.len() == n && out.len() == n);
        // SAFETY: `ptr` is non-decreasing up to `from.len() == prob.len()`
        // and every `from[q]` is a row of the factor, below `w.len()`
        // (checked above): so `new` builds them.
        #[allow(unsafe_code)]
        unsafe {
            crate::kernels::gather(&self.ptr, &self.from, &self.prob, w, out)
        };
    }

    /// [`Self::pull`] for `M` distributions interleaved, `w[p * M + j]`
    /// into `out[p' * M + j]`.
    pub(super) fn pull_many<const M: usize>(&self, w: &[f64], out: &mut [f64]) {
        let n = self.ptr.len() - 1;
        let w: &[[f64; M]] = as_arrays(w);
        let out: &mut [[f64; M]] = as_arrays_mut(out);
        assert!(w.len() == n && out.len() == n);
        for (o, span) in out.iter_mut().zip(self.ptr.windows(2)) {
            let mut acc = [0.0f64; M];
            for q in span[0]..span[1] {
                // SAFETY: `q < ptr[n] == from.len() == prob.len()`, and
                // `from[q] < n <= w.len()`, by construction in `new`.
                #[allow(unsafe_code)]
                let (x, prob) = unsafe {
                    (
                        w.get_unchecked(*self.from.get_unchecked(q) as usize),
                        *self.prob.get_unchecked(q),
                    )
                };
                for k in 0..M {
                    acc[k] += prob * x[k];
                }
            }
            *o = acc;
        }
    }

    /// [`Self::pull_many`] for a count known only at run time.
    pub(super) fn pull_dyn(&self, m_n: usize, w: &[f64], out: &mut [f64]) {
        for (o, span) in out.chunks_exact_mut(m_n).zip(self.ptr.windows(2)) {
            o.fill(0.0);
            for q in span[0]..span[1] {
                let (p, prob) = (self.from[q] as usize, self.prob[q]);
                for (o, &x) in o.iter_mut().zip(&w[p * m_n..(p + 1) * m_n]) {
                    *o += prob * x;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_passive_pull_is_the_row_by_row_scatter_bit_for_bit() {
        // The passive factor of a small model, values spread over many
        // orders of magnitude so that a sum in another order rounds
        // differently: pulling each successor's column gives the bits of
        // scattering the rows in order into zeroed outputs, for 1 to 5
        // interleaved distributions.
        let (f, _) = crate::SyntheticFactored::small(9).build().unwrap();
        let passive = f.passive();
        let n = passive.n_states();
        let (pp, pi, pv) = passive.csr();
        let incoming = Incoming::new(n, pp, pi, pv);
        assert_eq!(incoming.from.len(), passive.nnz());
        for m_n in 1..=5 {
            let w: Vec<f64> = (0..n * m_n)
                .map(|i| ((i * 7919 % 1013) as f64 / 101.0).exp2() * 1e-9)
                .collect();
            let mut scattered = vec![0.0; n * m_n];
            for p in 0..n {
                for q in pp[p]..pp[p + 1] {
                    for k in 0..m_n {
                        scattered[pi[q] as usize * m_n + k] += pv[q] * w[p * m_n + k];
                    }
                }
            }
            let mut pulled = vec![f64::NAN; n * m_n];
            match m_n {
                1 => incoming.pull(&w, &mut pulled),
                2 => incoming.pull_many::<2>(&w, &mut pulled),
                3 => incoming.pull_many::<3>(&w, &mut pulled),
                4 => incoming.pull_many::<4>(&w, &mut pulled),
                _ => incoming.pull_dyn(m_n, &w, &mut pulled),
            }
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&pulled), bits(&scattered), "{m_n} distributions");
            if m_n == 3 {
                let mut dynamic = vec![f64::NAN; n * m_n];
                incoming.pull_dyn(m_n, &w, &mut dynamic);
                assert_eq!(bits(&dynamic), bits(&scattered));
            }
        }
    }
}
