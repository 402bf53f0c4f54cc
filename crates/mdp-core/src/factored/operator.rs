//! The operators of [`FactoredTransition`]: the [`Dynamics`]
//! implementation (backup, push, expected successor values) and the
//! column and spread kernels behind it.

use std::ops::Range;

use rand::RngCore;

use crate::dynamics::{BackupInput, Dynamics};
use crate::kernels::Span;
use crate::par::Par;

use super::FactoredTransition;

/// `dst[k] += m[k * stride + a] * w` for every `k` of `dst`: one action's
/// column of a run's mass, pushed along one controlled successor. Out of
/// line so that its loop keeps the stride and pointers in registers whatever
/// the register pressure of the caller it would be inlined into (inlined in
/// the forward pass's block loop, the stride was reloaded from the stack at
/// every element, a loop-carried chain through memory: measured 0.35 ->
/// 0.40 s per navigation-scale forward pass at h = 30).
#[inline(never)]
fn add_column(dst: &mut [f64], m: &[f64], stride: usize, a: usize, w: f64) {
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
fn add_columns<const M: usize>(dst: &mut [f64], m: &[f64], row: usize, a: usize, w: f64) {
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
fn add_contiguous(dst: &mut [f64], src: &[f64], w: f64) {
    for (o, &x) in dst.iter_mut().zip(src) {
        *o += x * w;
    }
}

/// [`FactoredTransition::spread_action_major`] for `M` distributions known
/// at compile time: the same products, added in the same order, so the same
/// bits, with each state's `M` values a fixed-size array the compiler keeps
/// in registers instead of a loop of unknown length.
fn spread_columns<const M: usize>(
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
fn as_arrays<const M: usize>(v: &[f64]) -> &[[f64; M]] {
    let (arrays, rest) = v.as_chunks::<M>();
    debug_assert!(rest.is_empty());
    arrays
}

/// `v` as mutable arrays of `M` (its length is a multiple of `M`).
fn as_arrays_mut<const M: usize>(v: &mut [f64]) -> &mut [[f64; M]] {
    let (arrays, rest) = v.as_chunks_mut::<M>();
    debug_assert!(rest.is_empty());
    arrays
}

impl FactoredTransition {
    /// Writes a block's mass action-major, `mass[(a * len + k) * M + m] =
    /// d[k * M + m] * pi[k * A + a]` for the block's `len` states, and, with
    /// `occ`, first adds `g` times each value to `occ[(k * A + a) * M + m]`
    /// (row-major, so that pass streams the policy and the occupancy once;
    /// the transposing pass then reads the block's policy from cache). The
    /// product is computed once in each pass, the same bits in both.
    fn spread_action_major(
        &self,
        len: usize,
        d: &[f64],
        pi: &[f64],
        m_n: usize,
        occ: Option<(f64, &mut [f64])>,
        mass: &mut [f64],
    ) {
        let a_n = self.n_actions;
        debug_assert_eq!(mass.len(), len * a_n * m_n);
        if m_n == 1 {
            if let Some((g, occ)) = occ {
                for ((&dk, pk), ok) in d
                    .iter()
                    .zip(pi.chunks_exact(a_n))
                    .zip(occ.chunks_exact_mut(a_n))
                {
                    for (o, &p) in ok.iter_mut().zip(pk) {
                        *o += g * (dk * p);
                    }
                }
            }
            for (a, col) in mass.chunks_exact_mut(len).enumerate() {
                for ((x, &dk), pk) in col.iter_mut().zip(d).zip(pi.chunks_exact(a_n)) {
                    *x = dk * pk[a];
                }
            }
            return;
        }
        match m_n {
            2 => return spread_columns::<2>(len, a_n, d, pi, occ, mass),
            3 => return spread_columns::<3>(len, a_n, d, pi, occ, mass),
            4 => return spread_columns::<4>(len, a_n, d, pi, occ, mass),
            _ => {}
        }
        if let Some((g, occ)) = occ {
            for ((dk, pk), ok) in d
                .chunks_exact(m_n)
                .zip(pi.chunks_exact(a_n))
                .zip(occ.chunks_exact_mut(a_n * m_n))
            {
                for (&p, o) in pk.iter().zip(ok.chunks_exact_mut(m_n)) {
                    for (o, &dm) in o.iter_mut().zip(dk) {
                        *o += g * (dm * p);
                    }
                }
            }
        }
        for (a, col) in mass.chunks_exact_mut(len * m_n).enumerate() {
            for ((x, dk), pk) in col
                .chunks_exact_mut(m_n)
                .zip(d.chunks_exact(m_n))
                .zip(pi.chunks_exact(a_n))
            {
                let p = pk[a];
                for (x, &dm) in x.iter_mut().zip(dk) {
                    *x = dm * p;
                }
            }
        }
    }

    /// [`Dynamics::push_partial`] of mass laid out action-major by
    /// [`Self::spread_action_major`]: the same sums in the same order, with
    /// each action's mass over a run contiguous (one vectorised pass per
    /// controlled successor rather than a strided one).
    fn push_action_major(
        &self,
        states: Range<usize>,
        mass: &[f64],
        m_n: usize,
        out: &mut [f64],
    ) -> Range<usize> {
        let (a_n, n_p) = (self.n_actions, self.n_passive);
        let len = states.len();
        debug_assert_eq!(mass.len(), len * a_n * m_n);
        debug_assert_eq!(out.len(), self.n_states * m_n);
        let (cp, ci, cv) = self.controlled.csr();
        let mut span = Span::new();
        let s_start = states.start;
        for (c, p0, s0, s1) in self.runs(states) {
            let (k0, k1) = (s0 - s_start, s1 - s_start);
            let column = |a: usize| &mass[(a * len + k0) * m_n..(a * len + k1) * m_n];
            if (0..a_n).all(|a| column(a).iter().all(|&x| x == 0.0)) {
                continue;
            }
            for a in 0..a_n {
                let r = c * a_n + a;
                let (lo, hi) = (cp[r], cp[r + 1]);
                if lo == hi {
                    continue;
                }
                span.add(
                    ci[lo] as usize * n_p + p0,
                    ci[hi - 1] as usize * n_p + p0 + (s1 - s0) - 1,
                );
                let src = column(a);
                for q in lo..hi {
                    let base = (ci[q] as usize * n_p + p0) * m_n;
                    add_contiguous(&mut out[base..base + src.len()], src, cv[q]);
                }
            }
        }
        span.range()
    }
}

impl Dynamics for FactoredTransition {
    fn n_states(&self) -> usize {
        self.n_states
    }

    fn probability(&self, s: usize, a: usize, s_next: usize) -> f64 {
        assert!(
            s < self.n_states && a < self.n_actions && s_next < self.n_states,
            "({s}, {a}, {s_next}) out of range"
        );
        self.prob(s, a, s_next)
    }

    fn n_actions(&self) -> usize {
        self.n_actions
    }

    /// Without a prepared `U`: each entry computes the passive sums it
    /// needs, `sum_c' P_C(c'|c,a) sum_p' P_P(p'|p) v[c', p']`, in the same
    /// order as the prepared path (so both give the same bits), at
    /// `nnz_C * nnz_P` multiply-adds per entry.
    fn expected_next(&self, v: &[f64], states: Range<usize>, out: &mut [f64]) {
        let a_n = self.n_actions;
        debug_assert_eq!(v.len(), self.n_states);
        debug_assert_eq!(out.len(), states.len() * a_n);
        let (cp, ci, cv) = self.controlled.csr();
        let s_start = states.start;
        for (c, p0, s0, s1) in self.runs(states) {
            for (i, row) in out[(s0 - s_start) * a_n..(s1 - s_start) * a_n]
                .chunks_exact_mut(a_n)
                .enumerate()
            {
                for (a, o) in row.iter_mut().enumerate() {
                    let r = c * a_n + a;
                    let mut acc = 0.0;
                    for q in cp[r]..cp[r + 1] {
                        acc += cv[q] * self.passive_dot(v, ci[q] as usize, p0 + i);
                    }
                    *o = acc;
                }
            }
        }
    }

    fn prepare_backup<'a>(
        &self,
        v: &'a [f64],
        work: &'a mut Vec<f64>,
        par: Par,
    ) -> BackupInput<'a> {
        let n_p = self.n_passive;
        if work.len() != self.n_states {
            work.clear();
            work.resize(self.n_states, 0.0);
        }
        par.for_each_block(work, n_p, |c, u_line| {
            self.passive_gather(&v[c * n_p..(c + 1) * n_p], u_line);
        });
        BackupInput::new(v, work)
    }

    // Always inlined, so that it is compiled into each instruction-set
    // variant of the planner's block kernel (with AVX-512, a run of 8
    // states is one vector).
    #[inline(always)]
    fn expected_next_prepared(
        &self,
        input: &BackupInput<'_>,
        states: Range<usize>,
        out: &mut [f64],
    ) {
        let u = input.prepared();
        if u.len() != self.n_states {
            return self.expected_next(input.v(), states, out);
        }
        let (a_n, n_p) = (self.n_actions, self.n_passive);
        debug_assert_eq!(out.len(), states.len() * a_n);
        let (cp, ci, cv) = self.controlled.csr();
        // Each run of one controlled state is computed action by action
        // into `tmp` (laid out `a * len + i`, so the inner loop runs over
        // consecutive states and reads `U` contiguously), then transposed
        // into `out`. Every entry is `0 + sum_q P_C[q] U[..]` in row order,
        // as `expected_next` computes it.
        // Made (and zeroed) at the first run that needs it, so that a call
        // for one of the planner's runs of 8 states does not zero 4 KB.
        let mut scratch: Option<[f64; TMP]> = None;
        let chunk = (TMP / a_n).max(1);
        let s_start = states.start;
        for (c, p0, s0, s1) in self.runs(states) {
            let mut lo_s = s0;
            while lo_s < s1 {
                let len = chunk.min(s1 - lo_s);
                let p_lo = p0 + (lo_s - s0);
                let o = &mut out[(lo_s - s_start) * a_n..(lo_s - s_start + len) * a_n];
                if len == LANES {
                    // The planner's sub-blocks: a run of 8 states is one
                    // accumulator per action, held in registers.
                    for a in 0..a_n {
                        let r = c * a_n + a;
                        // SAFETY: `cp`, `ci` and `cv` are the validated
                        // controlled factor's arrays and `r` one of its rows
                        // (`c` < n_C, `a` < A), so every entry index lies
                        // within `ci` and `cv` and every successor below
                        // n_C; the run lies within one controlled state
                        // (`p_lo + LANES <= n_P`), and `u` has n_C * n_P
                        // values (checked above).
                        #[allow(unsafe_code)]
                        let acc = unsafe { lanes_dot(cp[r], cp[r + 1], ci, cv, u, n_p, p_lo) };
                        for i in 0..LANES {
                            o[i * a_n + a] = acc[i];
                        }
                    }
                } else if len * a_n > TMP {
                    // More actions than the scratch holds: entry by entry.
                    for (i, row) in o.chunks_exact_mut(a_n).enumerate() {
                        for (a, x) in row.iter_mut().enumerate() {
                            let r = c * a_n + a;
                            let mut acc = 0.0;
                            for q in cp[r]..cp[r + 1] {
                                acc += cv[q] * u[ci[q] as usize * n_p + p_lo + i];
                            }
                            *x = acc;
                        }
                    }
                } else {
                    let tmp = scratch.get_or_insert([0.0; TMP]);
                    for a in 0..a_n {
                        let t = &mut tmp[a * len..(a + 1) * len];
                        t.fill(0.0);
                        let r = c * a_n + a;
                        for q in cp[r]..cp[r + 1] {
                            let w = cv[q];
                            let base = ci[q] as usize * n_p + p_lo;
                            for (x, &y) in t.iter_mut().zip(&u[base..base + len]) {
                                *x += w * y;
                            }
                        }
                    }
                    for (i, row) in o.chunks_exact_mut(a_n).enumerate() {
                        for (a, x) in row.iter_mut().enumerate() {
                            *x = tmp[a * len + i];
                        }
                    }
                }
                lo_s += len;
            }
        }
    }

    fn backs_up_action_major(&self) -> bool {
        true
    }

    /// Run by run of one controlled state, action by action, each action's
    /// sums over the run's consecutive states written to consecutive places
    /// of `out`: a run of [`LANES`] states is one accumulator per action,
    /// held in registers and stored whole. Every entry is `0 + sum_q P_C[q]
    /// U[..]` in row order, as [`Dynamics::expected_next_prepared`]
    /// computes it. Always inlined, as that one is.
    #[inline(always)]
    fn expected_next_action_major(
        &self,
        input: &BackupInput<'_>,
        states: Range<usize>,
        out: &mut [f64],
    ) {
        let u = input.prepared();
        let (a_n, n_p, n) = (self.n_actions, self.n_passive, states.len());
        debug_assert_eq!(out.len(), n * a_n);
        let (cp, ci, cv) = self.controlled.csr();
        let s_start = states.start;
        let prepared = u.len() == self.n_states;
        for (c, p0, s0, s1) in self.runs(states) {
            let (k0, len) = (s0 - s_start, s1 - s0);
            for a in 0..a_n {
                let r = c * a_n + a;
                let o = &mut out[a * n + k0..a * n + k0 + len];
                if !prepared {
                    let v = input.v();
                    for (i, x) in o.iter_mut().enumerate() {
                        let mut acc = 0.0;
                        for q in cp[r]..cp[r + 1] {
                            acc += cv[q] * self.passive_dot(v, ci[q] as usize, p0 + i);
                        }
                        *x = acc;
                    }
                } else if len == LANES {
                    // SAFETY: as in `expected_next_prepared`: `r` is a row of
                    // the validated controlled factor, the run lies within
                    // one controlled state (`p0 + LANES <= n_P`) and `u` has
                    // n_C * n_P values (checked above).
                    #[allow(unsafe_code)]
                    let acc = unsafe { lanes_dot(cp[r], cp[r + 1], ci, cv, u, n_p, p0) };
                    o.copy_from_slice(&acc);
                } else {
                    o.fill(0.0);
                    for q in cp[r]..cp[r + 1] {
                        let w = cv[q];
                        let base = ci[q] as usize * n_p + p0;
                        for (x, &y) in o.iter_mut().zip(&u[base..base + len]) {
                            *x += w * y;
                        }
                    }
                }
            }
        }
    }

    fn push(
        &self,
        states: Range<usize>,
        mass: &[f64],
        n_dists: usize,
        out: &mut [f64],
    ) -> Range<usize> {
        let (a_n, n_p, m_n) = (self.n_actions, self.n_passive, n_dists);
        debug_assert_eq!(mass.len(), states.len() * a_n * m_n);
        debug_assert_eq!(out.len(), self.n_states * m_n);
        let (cp, ci, cv) = self.controlled.csr();
        let (pp, pi, pv) = self.passive.csr();
        let mut span = Span::new();
        let s_start = states.start;
        for (c, p0, s0, s1) in self.runs(states) {
            for s in s0..s1 {
                let p = p0 + (s - s0);
                let (plo, phi) = (pp[p], pp[p + 1]);
                for a in 0..a_n {
                    let k = ((s - s_start) * a_n + a) * m_n;
                    let m = &mass[k..k + m_n];
                    let r = c * a_n + a;
                    let (lo, hi) = (cp[r], cp[r + 1]);
                    if lo == hi || plo == phi || m.iter().all(|&x| x == 0.0) {
                        continue;
                    }
                    span.add(
                        ci[lo] as usize * n_p + pi[plo] as usize,
                        ci[hi - 1] as usize * n_p + pi[phi - 1] as usize,
                    );
                    for q in lo..hi {
                        let base = ci[q] as usize * n_p;
                        for q2 in plo..phi {
                            let w = cv[q] * pv[q2];
                            let j = (base + pi[q2] as usize) * m_n;
                            for (o, &x) in out[j..j + m_n].iter_mut().zip(m) {
                                *o += x * w;
                            }
                        }
                    }
                }
            }
        }
        span.range()
    }

    /// `W[c', p] += sum_a P_C(c' | c, a) mass[(c, p), a]` for the block,
    /// run by run of one controlled state: for each action and controlled
    /// successor, one pass over the run's consecutive person states, so the
    /// writes to `W` are contiguous (the mass is read with a stride of `A`;
    /// transposing it first into a scratch was measured slower: 15.5 against
    /// 12 ms per sweep at the navigation scale). Runs without mass are
    /// skipped.
    #[inline]
    fn push_partial(
        &self,
        states: Range<usize>,
        mass: &[f64],
        n_dists: usize,
        out: &mut [f64],
    ) -> Range<usize> {
        let (a_n, n_p, m_n) = (self.n_actions, self.n_passive, n_dists);
        debug_assert_eq!(mass.len(), states.len() * a_n * m_n);
        debug_assert_eq!(out.len(), self.n_states * m_n);
        let (cp, ci, cv) = self.controlled.csr();
        let mut span = Span::new();
        let s_start = states.start;
        let row = a_n * m_n;
        for (c, p0, s0, s1) in self.runs(states) {
            let len = s1 - s0;
            let m_run = &mass[(s0 - s_start) * row..(s1 - s_start) * row];
            if m_run.iter().all(|&x| x == 0.0) {
                continue;
            }
            for a in 0..a_n {
                let r = c * a_n + a;
                let (lo, hi) = (cp[r], cp[r + 1]);
                if lo == hi {
                    continue;
                }
                span.add(
                    ci[lo] as usize * n_p + p0,
                    ci[hi - 1] as usize * n_p + p0 + len - 1,
                );
                for q in lo..hi {
                    let w = cv[q];
                    let base = (ci[q] as usize * n_p + p0) * m_n;
                    let dst = &mut out[base..base + len * m_n];
                    match m_n {
                        1 => add_column(dst, m_run, a_n, a, w),
                        2 => add_columns::<2>(dst, m_run, row, a, w),
                        3 => add_columns::<3>(dst, m_run, row, a, w),
                        4 => add_columns::<4>(dst, m_run, row, a, w),
                        _ => {
                            for (o, mm) in dst.chunks_exact_mut(m_n).zip(m_run.chunks_exact(row)) {
                                for (x, &y) in o.iter_mut().zip(&mm[a * m_n..(a + 1) * m_n]) {
                                    *x += y * w;
                                }
                            }
                        }
                    }
                }
            }
        }
        span.range()
    }

    /// The mass written action-major (`spread_action_major`) and pushed
    /// from there (`push_action_major`), each action's column over a run
    /// contiguous: the same bits as the default's.
    fn push_policy_partial(
        &self,
        states: Range<usize>,
        d: &[f64],
        pi: &[f64],
        n_dists: usize,
        mass: &mut [f64],
        out: &mut [f64],
    ) -> Range<usize> {
        self.spread_action_major(states.len(), d, pi, n_dists, None, mass);
        self.push_action_major(states, mass, n_dists, out)
    }

    /// As [`Self::push_policy_partial`], with the occupancy updated while
    /// the mass is written.
    fn push_policy_occupancy_partial(
        &self,
        states: Range<usize>,
        d: &[f64],
        pi: &[f64],
        n_dists: usize,
        g: f64,
        occ: &mut [f64],
        mass: &mut [f64],
        out: &mut [f64],
    ) -> Range<usize> {
        self.spread_action_major(states.len(), d, pi, n_dists, Some((g, occ)), mass);
        self.push_action_major(states, mass, n_dists, out)
    }

    /// `out[c', p'] = sum_p P_P(p' | p) W[c', p]`, one controlled line at a
    /// time (lines in parallel; within a line the passive rows in order).
    fn finish_push(&self, staged: &mut [f64], n_dists: usize, work: &mut Vec<f64>, par: Par) {
        let (n_p, m_n) = (self.n_passive, n_dists);
        debug_assert_eq!(staged.len(), self.n_states * m_n);
        if work.len() != staged.len() {
            work.clear();
            work.resize(staged.len(), 0.0);
        }
        let (pp, pi, pv) = self.passive.csr();
        let line = n_p * m_n;
        par.for_each_block2(staged, line, work, line, |_, out, w| {
            w.copy_from_slice(out);
            out.fill(0.0);
            if m_n == 1 {
                for (p, &x) in w.iter().enumerate() {
                    for q in pp[p]..pp[p + 1] {
                        out[pi[q] as usize] += pv[q] * x;
                    }
                }
                return;
            }
            match m_n {
                2 => spread_passive::<2>(pp, pi, pv, w, out),
                3 => spread_passive::<3>(pp, pi, pv, w, out),
                4 => spread_passive::<4>(pp, pi, pv, w, out),
                _ => {
                    for (p, wp) in w.chunks_exact(m_n).enumerate() {
                        for q in pp[p]..pp[p + 1] {
                            let j = pi[q] as usize * m_n;
                            let prob = pv[q];
                            for (o, &x) in out[j..j + m_n].iter_mut().zip(wp) {
                                *o += prob * x;
                            }
                        }
                    }
                }
            }
        });
    }

    fn sample_next(&self, s: usize, a: usize, rng: &mut dyn RngCore) -> usize {
        assert!(
            s < self.n_states && a < self.n_actions,
            "row ({s}, {a}) out of range"
        );
        let (c, p) = self.split(s);
        let c2 = self.controlled.sample_next(c, a, rng);
        let p2 = self.passive.sample_next(p, 0, rng);
        c2 * self.n_passive + p2
    }

    fn sweep_bytes(&self) -> usize {
        self.memory_bytes()
    }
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
unsafe fn lanes_dot(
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

/// `out[p' * M + j] += P_P(p' | p) w[p * M + j]` over one controlled line,
/// passive rows in order, `M` known at compile time (as in [`add_columns`];
/// the same sums in the same order as the loop over `n_dists`).
#[inline(never)]
fn spread_passive<const M: usize>(
    pp: &[usize],
    pi: &[u32],
    pv: &[f64],
    w: &[f64],
    out: &mut [f64],
) {
    for (p, wp) in w.chunks_exact(M).enumerate() {
        let wp: &[f64; M] = wp.try_into().expect("chunks of M");
        for q in pp[p]..pp[p + 1] {
            let j = pi[q] as usize * M;
            let prob = pv[q];
            let o: &mut [f64; M] = (&mut out[j..j + M]).try_into().expect("M values");
            for k in 0..M {
                o[k] += prob * wp[k];
            }
        }
    }
}

/// States of a run computed in registers by the prepared backup (the
/// planner's sub-block).
const LANES: usize = 8;

/// Values of the stack scratch of [`FactoredTransition`]'s prepared
/// backup: a run of up to `TMP / A` states at a time.
const TMP: usize = 512;
