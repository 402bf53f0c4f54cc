//! [`FactoredTransition`]: a transition that is the product of an
//! action-dependent factor and an action-independent one, applied without
//! materialising the product.
//!
//! The two-factor model, its validation and its materialisation as CSR;
//! its operators (the [`Dynamics`] implementation and the kernels behind
//! it) are in `operator.rs`.

use std::ops::Range;

use rayon::prelude::*;

use crate::error::{Factor, MdpError, Result};
use crate::kernels::{self};
use crate::transition::Transition;
use loops::Incoming;
// Named by the docs of the operators.
#[cfg(doc)]
use crate::dynamics::Dynamics;

mod loops;
mod operator;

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
    /// The passive factor by column, for the forward pass's passive stage.
    incoming: Incoming,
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
        let (pp, pi, pv) = passive.csr();
        let incoming = Incoming::new(passive.n_states(), pp, pi, pv);
        Ok(FactoredTransition {
            n_states,
            n_actions: controlled.n_actions(),
            n_passive: passive.n_states(),
            controlled,
            passive,
            incoming,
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

    /// Bytes held by both factors (the passive one twice: by row, and by
    /// column for the forward pass).
    pub fn memory_bytes(&self) -> usize {
        self.controlled.memory_bytes() + self.passive.memory_bytes() + self.incoming.memory_bytes()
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
        let (cp, ci, cv) = self.controlled.csr();
        let (pp, pi, pv) = self.passive.csr();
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
        let (indptr, indices, values) = self.passive.csr();
        // SAFETY: the passive factor is a validated `Transition` (pointers
        // non-decreasing up to its entry count, successors below its state
        // count), and `v_line` has that many values.
        #[allow(unsafe_code)]
        unsafe {
            kernels::gather(indptr, indices, values, v_line, out)
        };
    }

    /// `sum_p' P_P(p' | p) v[c', p']` for one `(c', p)`.
    #[inline]
    fn passive_dot(&self, v: &[f64], c2: usize, p: usize) -> f64 {
        let (pp, pi, pv) = self.passive.csr();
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
