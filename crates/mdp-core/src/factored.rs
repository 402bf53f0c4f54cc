//! [`FactoredTransition`]: a transition that is the product of an
//! action-dependent factor and an action-independent one, applied without
//! materialising the product.
//!
//! The two-factor model, its validation, its operators (see the type's
//! documentation) and its materialisation as CSR.

use std::ops::Range;

use rand::RngCore;
use rayon::prelude::*;

use crate::dynamics::{BackupInput, Dynamics};
use crate::error::{Factor, MdpError, Result};
use crate::kernels::{self, Span};
use crate::par::Par;
use crate::transition::Transition;

/// The CSR arrays of one factor, validated by [`FactoredTransition::from_csr`]
/// as a [`Transition`] (rows `state * n_actions + action`).
#[derive(Clone, Debug, PartialEq)]
pub struct FactorCsr {
    /// States of the factor.
    pub n_states: usize,
    /// Actions (1 for the passive factor).
    pub n_actions: usize,
    /// Row pointer, `n_states * n_actions + 1` entries.
    pub indptr: Vec<usize>,
    /// Successors of each row, strictly increasing.
    pub indices: Vec<u32>,
    /// Probabilities; each row sums to one.
    pub values: Vec<f64>,
}

/// A validated two-factor transition model
/// `P(c' * n_P + p' | c * n_P + p, a) = P_C(c' | c, a) P_P(p' | p)`.
///
/// A robot that moves under the action and a person who ignores the robot
/// (section 4.3 of the paper) give
///
/// ```text
/// P(s' | s, a) = P_C(c' | c, a) * P_P(p' | p),   s = c * n_P + p,   S = n_C * n_P
/// ```
///
/// with `c` the controlled (robot) state and `p` the passive (person) state.
/// Stored as CSR the product has `nnz(P_C) * nnz(P_P)` entries (about 69 M for
/// the specified 810,000-state navigation model) and every pass streams all of them;
/// factored it is two small CSR matrices, and each operator is two sparse
/// products along one axis of the `n_C x n_P` grid of states:
///
/// - backup (once per sweep, [`Dynamics::prepare_backup`]):
///   `U[c', p] = sum_p' P_P(p' | p) v[c', p']`, then per block
///   `(P v)[c, p, a] = sum_c' P_C(c' | c, a) U[c', p]`;
/// - push (per block, [`Dynamics::push_partial`]):
///   `W[c', p] += sum_a P_C(c' | c, a) m[c, p, a]`, then once per step
///   ([`Dynamics::finish_push`]) `out[c', p'] = sum_p P_P(p' | p) W[c', p]`.
///
/// A backup costs `S * nnz_P/n_P + S * A * nnz_C/(n_C A)` multiply-adds
/// instead of `S * A` times the product's row length, and reads two
/// state-sized vectors instead of the product's arrays.
///
/// ## More factors
/// With several passive factors `P(s'|s,a) = P_C(c'|c,a) prod_k P_k(p_k'|p_k)`
/// and `s = ((c * n_1 + p_1) * n_2 + p_2) ...`, the backup applies each
/// passive factor along its own axis in turn (`U_k = (I (x) P_k (x) I) U_{k-1}`,
/// each a batch of small CSR products over contiguous or strided lines) and
/// the controlled factor last; the push runs the same steps in reverse
/// order, controlled first. This type builds the two-factor case, which is
/// what the navigation model needs; a product of passive factors can also be
/// given to it as one passive factor (its Kronecker product), since only the
/// controlled factor's size matters for the saving.
///
/// ## Example
///
/// ```
/// use mdp_core::{Dynamics, FactoredTransition, TransitionBuilder};
///
/// // Controlled: 2 cells, action 0 stays, action 1 moves to the other cell.
/// let mut c = TransitionBuilder::new(2, 2);
/// for x in 0..2 {
///     c.add(x, 0, x, 1.0)?.add(x, 1, 1 - x, 1.0)?;
/// }
/// // Passive: 2 states, each stays with 0.75 and switches with 0.25.
/// let mut p = TransitionBuilder::new(2, 1);
/// for y in 0..2 {
///     p.add(y, 0, y, 0.75)?.add(y, 0, 1 - y, 0.25)?;
/// }
/// let t = FactoredTransition::new(c.build()?, p.build()?)?;
/// assert_eq!((t.n_states(), t.n_actions(), t.nnz_equivalent()), (4, 2, 16));
/// // State 1 = (c 0, p 1); action 1 leads to c 1: state 2 (p 0) or 3 (p 1).
/// assert_eq!(t.prob(1, 1, 2), 0.25);
/// let v = [0.0, 0.0, 4.0, 8.0];
/// let mut pv = [0.0; 2];
/// t.expected_next(&v, 1..2, &mut pv);
/// assert_eq!(pv, [0.0, 0.25 * 4.0 + 0.75 * 8.0]);
/// // The product as CSR, for export and for checking.
/// assert_eq!(t.to_csr()?.nnz(), 16);
/// # Ok::<(), mdp_core::MdpError>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct FactoredTransition {
    n_states: usize,
    n_actions: usize,
    n_passive: usize,
    controlled: Transition,
    passive: Transition,
}

fn in_factor(factor: Factor) -> impl Fn(MdpError) -> MdpError {
    move |e| MdpError::InFactor {
        factor,
        source: Box::new(e),
    }
}

impl FactoredTransition {
    /// The product of a controlled factor (`n_C` states, `A` actions) and a
    /// passive factor (`n_P` states, 1 action).
    ///
    /// # Errors
    /// [`MdpError::PassiveFactorActions`] if `passive` has more than one
    /// action; [`MdpError::TooManyStates`] if `n_C * n_P` exceeds the `u32`
    /// index space.
    pub fn new(controlled: Transition, passive: Transition) -> Result<Self> {
        if passive.n_actions() != 1 {
            return Err(MdpError::PassiveFactorActions {
                n_actions: passive.n_actions(),
            });
        }
        let limit = u32::MAX as usize + 1;
        let n_states = controlled
            .n_states()
            .checked_mul(passive.n_states())
            .filter(|&n| n <= limit)
            .ok_or(MdpError::TooManyStates {
                n_states: controlled.n_states().saturating_mul(passive.n_states()),
                limit,
            })?;
        n_states
            .checked_mul(controlled.n_actions())
            .ok_or(MdpError::TooManyStates { n_states, limit })?;
        Ok(FactoredTransition {
            n_states,
            n_actions: controlled.n_actions(),
            n_passive: passive.n_states(),
            controlled,
            passive,
        })
    }

    /// Validates both factors' CSR arrays (as [`Transition::from_csr`] does)
    /// and builds the product.
    ///
    /// # Errors
    /// [`MdpError::InFactor`] wrapping the first problem of a factor (for
    /// example a row that does not sum to one, with its state, action and
    /// sum), or as [`FactoredTransition::new`].
    pub fn from_csr(controlled: FactorCsr, passive: FactorCsr) -> Result<Self> {
        let build = |f: FactorCsr, factor| {
            Transition::from_csr(f.n_states, f.n_actions, f.indptr, f.indices, f.values)
                .map_err(in_factor(factor))
        };
        if passive.n_actions != 1 {
            return Err(MdpError::PassiveFactorActions {
                n_actions: passive.n_actions,
            });
        }
        FactoredTransition::new(
            build(controlled, Factor::Controlled)?,
            build(passive, Factor::Passive)?,
        )
    }

    /// Number of states `S = n_C * n_P`.
    pub fn n_states(&self) -> usize {
        self.n_states
    }

    /// Number of actions `A` (the controlled factor's).
    pub fn n_actions(&self) -> usize {
        self.n_actions
    }

    /// The controlled factor `P_C(c' | c, a)`: rows `c * A + a` over `n_C` states.
    pub fn controlled(&self) -> &Transition {
        &self.controlled
    }

    /// The passive factor `P_P(p' | p)`: rows `p` over `n_P` states.
    pub fn passive(&self) -> &Transition {
        &self.passive
    }

    /// `[n_C, n_P]`.
    pub fn factor_states(&self) -> [usize; 2] {
        [self.controlled.n_states(), self.n_passive]
    }

    /// The state `c * n_P + p`.
    ///
    /// # Panics
    /// If `c` or `p` is out of range (a caller bug).
    #[track_caller]
    pub fn state(&self, c: usize, p: usize) -> usize {
        assert!(
            c < self.controlled.n_states() && p < self.n_passive,
            "factor states ({c}, {p}) out of range"
        );
        c * self.n_passive + p
    }

    /// `(c, p)` of state `s`.
    pub fn split(&self, s: usize) -> (usize, usize) {
        (s / self.n_passive, s % self.n_passive)
    }

    /// Stored non-zeros of both factors, `[nnz(P_C), nnz(P_P)]`.
    pub fn factor_nnz(&self) -> [usize; 2] {
        [self.controlled.nnz(), self.passive.nnz()]
    }

    /// Non-zeros of the product as CSR: `nnz(P_C) * nnz(P_P)` (every row
    /// `(c, p, a)` has `nnz(P_C(.|c,a)) * nnz(P_P(.|p))` entries).
    pub fn nnz_equivalent(&self) -> usize {
        self.controlled.nnz() * self.passive.nnz()
    }

    /// Bytes held by both factors.
    pub fn memory_bytes(&self) -> usize {
        self.controlled.memory_bytes() + self.passive.memory_bytes()
    }

    /// Bytes the product would take as a [`Transition`]:
    /// `8 (S A + 1) + 12 nnz_equivalent`.
    pub fn csr_equivalent_bytes(&self) -> usize {
        8 * (self.n_states * self.n_actions + 1) + 12 * self.nnz_equivalent()
    }

    /// `P(s' | s, a)`.
    ///
    /// # Panics
    /// If a state or the action is out of range (a caller bug).
    pub fn prob(&self, s: usize, a: usize, s_next: usize) -> f64 {
        let ((c, p), (c2, p2)) = (self.split(s), self.split(s_next));
        assert!(
            c2 < self.controlled.n_states(),
            "state {s_next} out of range"
        );
        self.controlled.prob(c, a, c2) * self.passive.prob(p, 0, p2)
    }

    /// The product as a validated CSR [`Transition`] (rows `s * A + a`,
    /// successors sorted), for export, tests and comparisons. It holds
    /// [`FactoredTransition::nnz_equivalent`] entries.
    ///
    /// # Errors
    /// As [`Transition::from_csr`]: a product row sums to one within about
    /// twice the factors' tolerance, so factors whose rows are both off by
    /// nearly [`ROW_SUM_TOLERANCE`](crate::ROW_SUM_TOLERANCE) can give a
    /// product row that is refused.
    pub fn to_csr(&self) -> Result<Transition> {
        let (a_n, n_p) = (self.n_actions, self.n_passive);
        let n_c = self.controlled.n_states();
        let (ci, cv, cp) = (
            self.controlled.indices(),
            self.controlled.values(),
            self.controlled.indptr(),
        );
        let (pi, pv, pp) = (
            self.passive.indices(),
            self.passive.values(),
            self.passive.indptr(),
        );
        let rows = self.n_states * a_n;
        let mut indptr = Vec::with_capacity(rows + 1);
        indptr.push(0usize);
        let mut total = 0usize;
        for c in 0..n_c {
            for p in 0..n_p {
                let np = pp[p + 1] - pp[p];
                for a in 0..a_n {
                    total += (cp[c * a_n + a + 1] - cp[c * a_n + a]) * np;
                    indptr.push(total);
                }
            }
        }
        let mut indices = vec![0u32; total];
        let mut values = vec![0.0f64; total];
        // One slice of the output per controlled state, filled in parallel.
        let mut parts = Vec::with_capacity(n_c);
        {
            let (mut ir, mut vr) = (&mut indices[..], &mut values[..]);
            for c in 0..n_c {
                let len = indptr[(c + 1) * n_p * a_n] - indptr[c * n_p * a_n];
                let (i0, i1) = ir.split_at_mut(len);
                let (v0, v1) = vr.split_at_mut(len);
                parts.push((c, i0, v0));
                ir = i1;
                vr = v1;
            }
        }
        parts.into_par_iter().for_each(|(c, idx, val)| {
            let mut k = 0;
            for p in 0..n_p {
                for a in 0..a_n {
                    let r = c * a_n + a;
                    for q in cp[r]..cp[r + 1] {
                        for q2 in pp[p]..pp[p + 1] {
                            idx[k] = (ci[q] as usize * n_p + pi[q2] as usize) as u32;
                            val[k] = cv[q] * pv[q2];
                            k += 1;
                        }
                    }
                }
            }
        });
        Transition::from_csr(self.n_states, a_n, indptr, indices, values)
    }

    /// `sum_p' P_P(p' | p) v[c, p']` for every `p` of one controlled state's
    /// line of `v` (`n_P` values), into `out`.
    #[inline]
    fn passive_gather(&self, v_line: &[f64], out: &mut [f64]) {
        assert!(v_line.len() >= self.passive.n_states());
        // SAFETY: the passive factor is a validated `Transition` (pointers
        // non-decreasing up to its entry count, successors below its state
        // count), and `v_line` has that many values.
        #[allow(unsafe_code)]
        unsafe {
            kernels::gather(
                self.passive.indptr(),
                self.passive.indices(),
                self.passive.values(),
                v_line,
                out,
            )
        };
    }

    /// `sum_p' P_P(p' | p) v[c', p']` for one `(c', p)`.
    #[inline]
    fn passive_dot(&self, v: &[f64], c2: usize, p: usize) -> f64 {
        let (pp, pi, pv) = (
            self.passive.indptr(),
            self.passive.indices(),
            self.passive.values(),
        );
        let line = &v[c2 * self.n_passive..(c2 + 1) * self.n_passive];
        let mut acc = 0.0;
        for q in pp[p]..pp[p + 1] {
            acc += pv[q] * line[pi[q] as usize];
        }
        acc
    }

    /// Splits `states` into runs of one controlled state: `(c, p0, s0, s1)`.
    #[inline]
    fn runs(&self, states: Range<usize>) -> impl Iterator<Item = (usize, usize, usize, usize)> {
        let n_p = self.n_passive;
        let mut s = states.start;
        std::iter::from_fn(move || {
            if s >= states.end {
                return None;
            }
            let c = s / n_p;
            let end = states.end.min((c + 1) * n_p);
            let run = (c, s - c * n_p, s, end);
            s = end;
            Some(run)
        })
    }
}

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
        let (cp, ci, cv) = (
            self.controlled.indptr(),
            self.controlled.indices(),
            self.controlled.values(),
        );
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
        let (cp, ci, cv) = (
            self.controlled.indptr(),
            self.controlled.indices(),
            self.controlled.values(),
        );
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
        let (cp, ci, cv) = (
            self.controlled.indptr(),
            self.controlled.indices(),
            self.controlled.values(),
        );
        let (pp, pi, pv) = (
            self.passive.indptr(),
            self.passive.indices(),
            self.passive.values(),
        );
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
        let (cp, ci, cv) = (
            self.controlled.indptr(),
            self.controlled.indices(),
            self.controlled.values(),
        );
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

    /// `out[c', p'] = sum_p P_P(p' | p) W[c', p]`, one controlled line at a
    /// time (lines in parallel; within a line the passive rows in order).
    fn finish_push(&self, staged: &mut [f64], n_dists: usize, work: &mut Vec<f64>, par: Par) {
        let (n_p, m_n) = (self.n_passive, n_dists);
        debug_assert_eq!(staged.len(), self.n_states * m_n);
        if work.len() != staged.len() {
            work.clear();
            work.resize(staged.len(), 0.0);
        }
        let (pp, pi, pv) = (
            self.passive.indptr(),
            self.passive.indices(),
            self.passive.values(),
        );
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
