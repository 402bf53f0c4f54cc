//! The narrow operator interface through which the planner, the forward
//! pass and the samplers reach the transition model.
//!
//! Algorithms never see CSR arrays: they ask a [`Dynamics`] for a backup of a
//! value vector over a block of states ([`Dynamics::expected_next`]), for a
//! push of state-action mass to successor states ([`Dynamics::push`]), and
//! for a sampled successor ([`Dynamics::sample_next`]). The CSR
//! [`Transition`](crate::Transition) and
//! [`CompactTransition`](crate::CompactTransition) implement it, and so does
//! the factored [`FactoredTransition`](crate::FactoredTransition), without
//! materialising `P`.
//!
//! ## Whole-sweep stages
//!
//! A factored model is cheap only if part of each operator is done once per
//! sweep rather than once per block. Two optional stages say so; their
//! defaults do nothing extra, so a CSR model runs exactly the block methods:
//!
//! - **Backup.** The planner calls [`Dynamics::prepare_backup`] once per
//!   sweep with `V_{t+1}`, then [`Dynamics::expected_next_prepared`] for
//!   every block with what it returned ([`BackupInput`]). The default
//!   prepares nothing and calls [`Dynamics::expected_next`].
//! - **Push.** The forward pass calls [`Dynamics::push_partial`] for every
//!   block (into per-chunk buffers laid out like a state vector), sums the
//!   buffers in a fixed order, then calls [`Dynamics::finish_push`] once on
//!   the sum. The default partial push is [`Dynamics::push`] and the default
//!   finish does nothing.
//!
//! For every implementation, the sum over blocks of `push_partial` followed
//! by `finish_push` equals (up to rounding) the sum over blocks of `push`,
//! and `expected_next_prepared` after `prepare_backup` equals (up to
//! rounding) `expected_next`.

use std::ops::Range;

use rand::RngCore;

use crate::par::Par;

/// The value vector of one backup sweep and what
/// [`Dynamics::prepare_backup`] derived from it once for the whole sweep
/// (empty for a model that prepares nothing).
#[derive(Clone, Copy, Debug)]
pub struct BackupInput<'a> {
    v: &'a [f64],
    prepared: &'a [f64],
}

impl<'a> BackupInput<'a> {
    /// `v` with nothing prepared.
    pub fn plain(v: &'a [f64]) -> Self {
        BackupInput { v, prepared: &[] }
    }

    /// `v` with the data a model derived from it for this sweep.
    pub fn new(v: &'a [f64], prepared: &'a [f64]) -> Self {
        BackupInput { v, prepared }
    }

    /// The value vector `V_{t+1}`, indexed by state.
    pub fn v(&self) -> &'a [f64] {
        self.v
    }

    /// What the model prepared from it (empty if nothing).
    pub fn prepared(&self) -> &'a [f64] {
        self.prepared
    }
}

/// A transition model `P(s' | s, a)` seen as two linear operators and a
/// sampler.
///
/// Layout conventions shared by every implementation:
/// - state-action rows are numbered `s * A + a`;
/// - a block `states = s0..s1` of per-state-action data is laid out
///   `(s - s0) * A + a`, and with `n` distributions side by side,
///   `((s - s0) * A + a) * n + m`;
/// - state vectors with `n` distributions are laid out `s * n + m`.
///
/// Implementations must be deterministic: the same inputs give the same bits
/// whatever thread calls them and whatever [`Par`] the whole-sweep stages are
/// given.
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

    /// `P(s' | s, a)`, zero where the model has no entry.
    ///
    /// The default backs up the indicator vector of `s'` (one state-sized
    /// vector per call); the CSR and factored storages look the entry up
    /// directly.
    ///
    /// # Panics
    /// If `s`, `a` or `s_next` is out of range (a caller bug).
    fn probability(&self, s: usize, a: usize, s_next: usize) -> f64 {
        let (s_n, a_n) = (self.n_states(), self.n_actions());
        assert!(
            s < s_n && a < a_n && s_next < s_n,
            "({s}, {a}, {s_next}) out of range"
        );
        let mut v = vec![0.0; s_n];
        v[s_next] = 1.0;
        let mut out = vec![0.0; a_n];
        self.expected_next(&v, s..s + 1, &mut out);
        out[a]
    }

    /// Draws a successor of `(s, a)` from `P(. | s, a)` with `rng`.
    ///
    /// # Panics
    /// If `s` or `a` is out of range (a caller bug).
    fn sample_next(&self, s: usize, a: usize, rng: &mut dyn RngCore) -> usize;

    /// The once-per-sweep stage of the backup (see the module docs): derives
    /// from `v` whatever the block backups of this sweep share, into `work`
    /// (the caller's buffer, reused across sweeps). The default prepares
    /// nothing.
    fn prepare_backup<'a>(
        &self,
        v: &'a [f64],
        work: &'a mut Vec<f64>,
        par: Par,
    ) -> BackupInput<'a> {
        let _ = (work, par);
        BackupInput::plain(v)
    }

    /// [`Dynamics::expected_next`] for a [`BackupInput`] returned by
    /// [`Dynamics::prepare_backup`]. The default ignores what was prepared.
    fn expected_next_prepared(
        &self,
        input: &BackupInput<'_>,
        states: Range<usize>,
        out: &mut [f64],
    ) {
        self.expected_next(input.v(), states, out)
    }

    /// Whether this model computes [`Dynamics::expected_next_action_major`]
    /// without a transposition of its own. The planner then runs a
    /// sub-block's backup action-major: `Q`, the row maxima, the sums and
    /// the normalisation become operations over one vector of states per
    /// action rather than over each state's row of `A` values. The default
    /// is `false`, and the planner calls [`Dynamics::expected_next_prepared`].
    fn backs_up_action_major(&self) -> bool {
        false
    }

    /// [`Dynamics::expected_next_prepared`] laid out action-major: with
    /// `n = states.len()` and `k = s - states.start`, writes to
    /// `out[a * n + k]` exactly the value `expected_next_prepared` writes to
    /// `out[k * A + a]` (the same bits). The default computes that into a
    /// buffer of its own and transposes it; a model whose
    /// [`Dynamics::backs_up_action_major`] is `true` overrides it.
    fn expected_next_action_major(
        &self,
        input: &BackupInput<'_>,
        states: Range<usize>,
        out: &mut [f64],
    ) {
        let (n, a_n) = (states.len(), self.n_actions());
        let mut rows = vec![0.0; out.len()];
        self.expected_next_prepared(input, states, &mut rows);
        for (k, row) in rows.chunks_exact(a_n).enumerate().take(n) {
            for (a, &x) in row.iter().enumerate() {
                out[a * n + k] = x;
            }
        }
    }

    /// The per-block stage of a two-stage push (see the module docs): like
    /// [`Dynamics::push`], into a buffer laid out like a state vector that
    /// [`Dynamics::finish_push`] turns into successor mass once the blocks'
    /// contributions are summed. Returns the range written, as `push` does.
    /// The default is `push` itself.
    fn push_partial(
        &self,
        states: Range<usize>,
        mass: &[f64],
        n_dists: usize,
        out: &mut [f64],
    ) -> Range<usize> {
        self.push(states, mass, n_dists, out)
    }

    /// [`Dynamics::push_partial`] of the mass a policy sends on from a
    /// state distribution: with `k = s - states.start`, row `(s, a)` carries
    /// `d[k * n_dists + m] * pi[k * A + a]` for each distribution `m`.
    /// `mass` is scratch of `states.len() * A * n_dists` values. The default
    /// writes the mass there with [`spread_mass`] and calls `push_partial`;
    /// an implementation may instead push each row's mass as it computes
    /// it, with the same bits.
    fn push_policy_partial(
        &self,
        states: Range<usize>,
        d: &[f64],
        pi: &[f64],
        n_dists: usize,
        mass: &mut [f64],
        out: &mut [f64],
    ) -> Range<usize> {
        spread_mass(d, pi, self.n_actions(), n_dists, mass);
        self.push_partial(states, mass, n_dists, out)
    }

    /// One block of a forward step that also keeps the state-action
    /// occupancy: each row's mass, `x = d[k * n_dists + m] * pi[k * A + a]`
    /// (as [`Dynamics::push_policy_partial`] computes it), is added times
    /// `g` to `occ[(k * A + a) * n_dists + m]` and pushed as
    /// `push_policy_partial` pushes it. `mass` is scratch of
    /// `states.len() * A * n_dists` values, laid out as the implementation
    /// needs. The default writes the mass with [`spread_mass`], adds it to
    /// `occ` and calls [`Dynamics::push_partial`]; an implementation may
    /// fuse the steps, with the same bits.
    #[allow(clippy::too_many_arguments)]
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
        spread_mass(d, pi, self.n_actions(), n_dists, mass);
        for (o, &x) in occ.iter_mut().zip(mass.iter()) {
            *o += g * x;
        }
        self.push_partial(states, mass, n_dists, out)
    }

    /// The once-per-step stage of a two-stage push: turns the summed output
    /// of [`Dynamics::push_partial`] (`S * n_dists` values) into successor
    /// mass in place, with `work` as the caller's scratch buffer. The
    /// default does nothing (the partial push was already the push).
    fn finish_push(&self, staged: &mut [f64], n_dists: usize, work: &mut Vec<f64>, par: Par) {
        let _ = (staged, n_dists, work, par);
    }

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

/// The mass each state-action sends on: `mass[(s*A + a)*M + m] = d[s*M + m] *
/// pi[s*A + a]` for the states of one block. Written with exact-size chunks
/// (and `M` known at compile time for 1 to 4 distributions) so that the loop
/// carries no bounds checks: the indexed version of this loop cost as much as
/// the push itself (measured: 41 of 100 ms per step on one thread at the
/// paper's scale). [`Dynamics::push_policy_partial`]'s default pushes what it
/// writes.
#[inline]
pub fn spread_mass(d: &[f64], pi: &[f64], a_n: usize, m_n: usize, mass: &mut [f64]) {
    match m_n {
        1 => spread_fixed::<1>(d, pi, a_n, mass),
        2 => spread_fixed::<2>(d, pi, a_n, mass),
        3 => spread_fixed::<3>(d, pi, a_n, mass),
        4 => spread_fixed::<4>(d, pi, a_n, mass),
        _ => {
            for ((d, p), ms) in d
                .chunks_exact(m_n)
                .zip(pi.chunks_exact(a_n))
                .zip(mass.chunks_exact_mut(a_n * m_n))
            {
                for (&pa, mm) in p.iter().zip(ms.chunks_exact_mut(m_n)) {
                    for (x, &dm) in mm.iter_mut().zip(d) {
                        *x = dm * pa;
                    }
                }
            }
        }
    }
}

#[inline]
fn spread_fixed<const M: usize>(d: &[f64], pi: &[f64], a_n: usize, mass: &mut [f64]) {
    if M == 1 {
        for ((&d, p), ms) in d
            .iter()
            .zip(pi.chunks_exact(a_n))
            .zip(mass.chunks_exact_mut(a_n))
        {
            for (x, &pa) in ms.iter_mut().zip(p) {
                *x = d * pa;
            }
        }
        return;
    }
    for ((d, p), ms) in d
        .chunks_exact(M)
        .zip(pi.chunks_exact(a_n))
        .zip(mass.chunks_exact_mut(a_n * M))
    {
        let d: &[f64; M] = d.try_into().expect("chunks_exact gives M");
        for (&pa, mm) in p.iter().zip(ms.chunks_exact_mut(M)) {
            for (x, &dm) in mm.iter_mut().zip(d) {
                *x = dm * pa;
            }
        }
    }
}

/// Index of the entry a uniform draw `u` in `[0, 1)` falls on in a row of
/// probabilities (their running sum first exceeding `u`); the last entry if
/// rounding leaves the row's sum at or below `u`. Shared by every sampler
/// so that the same draws give the same successors.
#[inline]
pub(crate) fn draw_index<V: Copy + Into<f64>>(values: &[V], u: f64) -> usize {
    let mut acc = 0.0;
    for (i, &p) in values.iter().enumerate() {
        acc += p.into();
        if u < acc {
            return i;
        }
    }
    values.len().saturating_sub(1)
}
