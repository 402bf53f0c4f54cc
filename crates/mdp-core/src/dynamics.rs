//! The narrow operator interface through which the planner and the forward
//! pass reach the transition model.
//!
//! Algorithms never see CSR arrays: they ask a [`Dynamics`] for a backup of a
//! value vector over a block of states ([`Dynamics::expected_next`]) and for a
//! push of state-action mass to successor states ([`Dynamics::push`]). The CSR
//! [`Transition`](crate::Transition) implements it; a factored (Kronecker)
//! model can implement it without materialising `P`.

use std::ops::Range;

/// A transition model `P(s' | s, a)` seen as two linear operators.
///
/// Layout conventions shared by every implementation:
/// - state-action rows are numbered `s * A + a`;
/// - a block `states = s0..s1` of per-state-action data is laid out
///   `(s - s0) * A + a`, and with `n` distributions side by side,
///   `((s - s0) * A + a) * n + m`;
/// - state vectors with `n` distributions are laid out `s * n + m`.
///
/// Implementations must be deterministic: the same inputs give the same bits
/// whatever thread calls them.
pub trait Dynamics: Sync {
    /// Number of states `S`.
    fn n_states(&self) -> usize;

    /// Number of actions `A`.
    fn n_actions(&self) -> usize;

    /// The backup `(P v)(s, a) = sum_{s'} P(s' | s, a) v(s')` for every state of
    /// `states` and every action, written to `out[(s - states.start) * A + a]`.
    ///
    /// `v` has length `S`; `out` has length `states.len() * A`.
    fn expected_next(&self, v: &[f64], states: Range<usize>, out: &mut [f64]);

    /// The push of state-action mass: for every state `s` of `states`, action
    /// `a` and distribution `m < n_dists`, adds
    /// `mass[((s - states.start) * A + a) * n_dists + m] * P(s' | s, a)` to
    /// `out[s' * n_dists + m]`.
    ///
    /// `mass` has length `states.len() * A * n_dists`; `out` has length
    /// `S * n_dists`. Rows whose mass is zero for every distribution may be
    /// skipped.
    ///
    /// Returns a range of successor states outside which nothing was written
    /// (empty if nothing was; `0..S` is always a correct answer). The forward
    /// pass zeroes and sums its scatter buffers over these ranges only.
    fn push(
        &self,
        states: Range<usize>,
        mass: &[f64],
        n_dists: usize,
        out: &mut [f64],
    ) -> Range<usize>;

    /// Work (for example stored non-zeros) of the states `0..s`, a
    /// non-decreasing function of `s`, used to split states into chunks of
    /// equal cost. The default counts state-action rows.
    fn work_before(&self, s: usize) -> usize {
        s * self.n_actions()
    }

    /// Bytes of model data one full sweep of [`Dynamics::expected_next`] or
    /// [`Dynamics::push`] must read, for bandwidth reports.
    fn sweep_bytes(&self) -> usize {
        0
    }
}
