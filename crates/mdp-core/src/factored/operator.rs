//! The operators of [`FactoredTransition`]: the [`Dynamics`]
//! implementation (backup, push, expected successor values) and the
//! column and spread kernels behind it.

use std::ops::Range;

use rand::RngCore;

use crate::dynamics::{BackupInput, Dynamics};
use crate::kernels::Span;
use crate::par::Par;

#[cfg(target_arch = "x86_64")]
use super::loops::Avx2;
use super::loops::{add_column, add_columns, lanes_dot, spread_columns, Base, Width, LANES, TMP};
use super::FactoredTransition;

impl FactoredTransition {
    /// Writes a block's mass action-major, `mass[(a * len + k) * M + m] =
    /// d[k * M + m] * pi[k * A + a]` for the block's `len` states, and, with
    /// `occ`, first adds `g` times each value to `occ[(k * A + a) * M + m]`
    /// (row-major, so that pass streams the policy and the occupancy once;
    /// the transposing pass then reads the block's policy from cache). The
    /// product is computed once in each pass, the same bits in both.
    #[inline(always)]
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
    #[inline(always)]
    fn push_action_major<W: Width>(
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
                    W::add_contiguous(&mut out[base..base + src.len()], src, cv[q]);
                }
            }
        }
        span.range()
    }

    /// The policy push of a block: the mass spread action-major (with the
    /// occupancy updated, given `occ`), then pushed, compiled for `W`.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn push_policy<W: Width>(
        &self,
        states: Range<usize>,
        d: &[f64],
        pi: &[f64],
        n_dists: usize,
        occ: Option<(f64, &mut [f64])>,
        mass: &mut [f64],
        out: &mut [f64],
    ) -> Range<usize> {
        self.spread_action_major(states.len(), d, pi, n_dists, occ, mass);
        self.push_action_major::<W>(states, mass, n_dists, out)
    }

    /// [`Self::push_policy`] compiled with AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[allow(clippy::too_many_arguments)]
    fn push_policy_avx2(
        &self,
        states: Range<usize>,
        d: &[f64],
        pi: &[f64],
        n_dists: usize,
        occ: Option<(f64, &mut [f64])>,
        mass: &mut [f64],
        out: &mut [f64],
    ) -> Range<usize> {
        self.push_policy::<Avx2>(states, d, pi, n_dists, occ, mass, out)
    }

    /// [`Self::push_policy`] for the widest instruction set the CPU has.
    #[allow(clippy::too_many_arguments)]
    fn push_policy_widest(
        &self,
        states: Range<usize>,
        d: &[f64],
        pi: &[f64],
        n_dists: usize,
        occ: Option<(f64, &mut [f64])>,
        mass: &mut [f64],
        out: &mut [f64],
    ) -> Range<usize> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU reports AVX2.
            #[allow(unsafe_code)]
            return unsafe { self.push_policy_avx2(states, d, pi, n_dists, occ, mass, out) };
        }
        self.push_policy::<Base>(states, d, pi, n_dists, occ, mass, out)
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
    /// of `out`: a run of 8 states (the planner's sub-block) is one
    /// accumulator per action, held in registers and stored whole. Every
    /// entry is `0 + sum_q P_C[q] U[..]` in row order, as
    /// [`Dynamics::expected_next_prepared`] computes it. Always inlined, as
    /// that one is.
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
        self.push_policy_widest(states, d, pi, n_dists, None, mass, out)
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
        self.push_policy_widest(states, d, pi, n_dists, Some((g, occ)), mass, out)
    }

    /// `out[c', p'] = sum_p P_P(p' | p) W[c', p]`, one controlled line at a
    /// time (lines in parallel), each output pulled from the passive
    /// factor's column of `p'` in increasing `p`: the sums a row-by-row
    /// scatter into a zeroed line would add, in its order, without its
    /// zeroing and its read-modify-write of every successor.
    fn finish_push(&self, staged: &mut [f64], n_dists: usize, work: &mut Vec<f64>, par: Par) {
        let (n_p, m_n) = (self.n_passive, n_dists);
        debug_assert_eq!(staged.len(), self.n_states * m_n);
        if work.len() != staged.len() {
            work.clear();
            work.resize(staged.len(), 0.0);
        }
        let line = n_p * m_n;
        let incoming = &self.incoming;
        par.for_each_block2(staged, line, work, line, |_, out, w| {
            w.copy_from_slice(out);
            match m_n {
                1 => incoming.pull(w, out),
                2 => incoming.pull_many::<2>(w, out),
                3 => incoming.pull_many::<3>(w, out),
                4 => incoming.pull_many::<4>(w, out),
                _ => incoming.pull_dyn(m_n, w, out),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_avx2_policy_push_is_the_baseline_push_bit_for_bit() {
        // The two instantiations of the forward pass's policy push, on
        // blocks of a small factored model, with and without the occupancy,
        // for 1 to 5 distributions: the same outputs, occupancy, mass and
        // spans, bit for bit.
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            let (f, _) = crate::SyntheticFactored::small(9).build().unwrap();
            let (s_n, a_n) = (f.n_states(), f.n_actions());
            let noise = |i: usize| ((i * 7919 % 1013) as f64 / 1013.0).max(0.0);
            for n in 1..=5 {
                let d: Vec<f64> = (0..s_n * n)
                    .map(|i| if i % 7 == 0 { 0.0 } else { noise(i) })
                    .collect();
                let pi: Vec<f64> = (0..s_n * a_n).map(|i| noise(i + 5)).collect();
                for with_occ in [false, true] {
                    let mut runs = Vec::new();
                    for avx2 in [false, true] {
                        let (mut out, mut occ) = (vec![0.0; s_n * n], vec![0.5; s_n * a_n * n]);
                        let mut masses = Vec::new();
                        let mut spans = Vec::new();
                        for lo in (0..s_n).step_by(53) {
                            let hi = (lo + 53).min(s_n);
                            let (dk, pk) = (&d[lo * n..hi * n], &pi[lo * a_n..hi * a_n]);
                            let o = &mut occ[lo * a_n * n..hi * a_n * n];
                            let occ = with_occ.then_some((0.7, o));
                            let mut mass = vec![f64::NAN; (hi - lo) * a_n * n];
                            let span = if avx2 {
                                // SAFETY: the CPU reports AVX2 (checked above).
                                #[allow(unsafe_code)]
                                unsafe {
                                    f.push_policy_avx2(lo..hi, dk, pk, n, occ, &mut mass, &mut out)
                                }
                            } else {
                                f.push_policy::<Base>(lo..hi, dk, pk, n, occ, &mut mass, &mut out)
                            };
                            masses.extend(mass.iter().map(|x| x.to_bits()));
                            spans.push(span);
                        }
                        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                        assert!(out.iter().any(|&x| x > 0.0));
                        runs.push((bits(&out), bits(&occ), masses, spans));
                    }
                    assert!(
                        runs[0] == runs[1],
                        "{n} distributions, occupancy {with_occ}"
                    );
                }
            }
        }
    }
}
