//! The forward pass of eq. (6): state-action visitation of a policy from
//! one or more start distributions.

use std::ops::Range;

use mdp_core::{checked_len, try_resize_buffer, Dynamics, Par, StartDistribution};
use rayon::prelude::*;
use soft_planner::Policy;

use crate::error::{ExpectError, Result};

/// States per block inside a chunk (the unit of the mass scratch buffer).
const BLOCK: usize = 256;

/// Default number of scatter chunks (see [`ForwardPass::with_chunks`]).
pub const DEFAULT_CHUNKS: usize = 4;

/// What a forward pass accumulates.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Granularity {
    /// `D_m(s, a)`, needed for per-state-action features.
    #[default]
    StateAction,
    /// `D_m(s) = sum_a D_m(s, a)`, enough for per-state features; it skips
    /// reading and writing an `S * A` array at every step (about a fifth of
    /// the pass's memory traffic at the paper's scale).
    State,
}

impl Granularity {
    /// The coarsest granularity the feature maps can be evaluated on:
    /// [`Granularity::State`] if every map is per state.
    pub fn for_features(features: &[&mdp_core::Features]) -> Self {
        if features
            .iter()
            .all(|f| f.support() == mdp_core::Support::State)
        {
            Granularity::State
        } else {
            Granularity::StateAction
        }
    }
}

/// Discounted visitation counts for `n_dists` start distributions:
/// `D_m(s, a) = sum_{t=1..h} gamma^(t-1) P(s_t = s, a_t = a | s_1 ~ p_m)`,
/// laid out `(s * A + a) * n_dists + m`, or with [`Granularity::State`]
/// `D_m(s) = sum_a D_m(s, a)` laid out `s * n_dists + m`.
#[derive(Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Occupancy {
    granularity: Granularity,
    n_states: usize,
    n_actions: usize,
    n_dists: usize,
    data: Vec<f64>,
}

impl Occupancy {
    /// An empty occupancy, to be filled by [`ForwardPass::occupancy_into`].
    pub fn new() -> Self {
        Occupancy::default()
    }

    /// Number of start distributions.
    pub fn n_dists(&self) -> usize {
        self.n_dists
    }

    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.n_states
    }

    /// Number of actions.
    pub fn n_actions(&self) -> usize {
        self.n_actions
    }

    /// What was accumulated.
    pub fn granularity(&self) -> Granularity {
        self.granularity
    }

    /// `D_m(s, a)`.
    ///
    /// # Panics
    /// For a per-state occupancy (a caller bug).
    #[track_caller]
    pub fn get(&self, m: usize, s: usize, a: usize) -> f64 {
        assert_eq!(
            self.granularity,
            Granularity::StateAction,
            "per-state occupancy has no actions"
        );
        self.data[(s * self.n_actions + a) * self.n_dists + m]
    }

    /// The interleaved array, `(s * A + a) * n_dists + m` or `s * n_dists + m`.
    pub fn as_slice(&self) -> &[f64] {
        &self.data
    }

    /// The visitation of distribution `m` as a vector indexed `s * A + a`.
    ///
    /// # Panics
    /// For a per-state occupancy (a caller bug).
    #[track_caller]
    pub fn state_action(&self, m: usize) -> Vec<f64> {
        assert_eq!(
            self.granularity,
            Granularity::StateAction,
            "per-state occupancy has no actions"
        );
        self.data
            .iter()
            .skip(m)
            .step_by(self.n_dists)
            .copied()
            .collect()
    }

    /// The state visitation `sum_a D_m(s, a)` of distribution `m`.
    pub fn state(&self, m: usize) -> Vec<f64> {
        match self.granularity {
            Granularity::State => self
                .data
                .iter()
                .skip(m)
                .step_by(self.n_dists)
                .copied()
                .collect(),
            Granularity::StateAction => {
                let a_n = self.n_actions;
                (0..self.n_states)
                    .map(|s| (0..a_n).map(|a| self.get(m, s, a)).sum())
                    .collect()
            }
        }
    }

    /// Total mass of distribution `m`: `h` undiscounted, `(1 - gamma^h) / (1 - gamma)` discounted.
    pub fn total(&self, m: usize) -> f64 {
        self.data.iter().skip(m).step_by(self.n_dists).sum()
    }
}

/// A reusable forward-pass workspace.
///
/// Each step scatters state-action mass to successors. The states are split
/// into a fixed number of chunks of equal work ([`Dynamics::work_before`]);
/// each chunk scatters into its own buffer, and the buffers are summed in
/// chunk order. Chunk boundaries depend only on the model and the chunk
/// count, never on the thread count, so results are bit-identical for any
/// number of threads; no atomics are used. Blocks are pushed with
/// [`Dynamics::push_partial`] (with [`Dynamics::push_policy_partial`] when
/// only state visitation is kept: the mass `d(s) pi(a|s)` is then pushed as
/// it is computed, never stored) and the summed buffers finished once per step
/// with [`Dynamics::finish_push`] (nothing for a CSR model; the passive
/// factor for a factored one). Per-chunk buffers avoid both atomics (whose
/// order would depend on the threads) and a gather over a stored transpose
/// of the model (which would double its memory).
#[derive(Clone, Debug)]
pub struct ForwardPass {
    par: Par,
    chunks: usize,
    granularity: Granularity,
    bufs: Vec<f64>,
    cur: Vec<f64>,
    mass: Vec<f64>,
    stage_work: Vec<f64>,
}

impl ForwardPass {
    /// A workspace using threads as `par` says, with [`DEFAULT_CHUNKS`] chunks.
    pub fn new(par: Par) -> Self {
        ForwardPass {
            par,
            chunks: DEFAULT_CHUNKS,
            granularity: Granularity::StateAction,
            bufs: Vec::new(),
            cur: Vec::new(),
            mass: Vec::new(),
            stage_work: Vec::new(),
        }
    }

    /// Sets what is accumulated (default [`Granularity::StateAction`]).
    pub fn with_granularity(mut self, granularity: Granularity) -> Self {
        self.granularity = granularity;
        self
    }

    /// Changes what is accumulated from the next pass on.
    pub fn set_granularity(&mut self, granularity: Granularity) {
        self.granularity = granularity;
    }

    /// Sets the number of scatter chunks: the largest useful parallelism.
    /// Results depend on it (summation order), never on the thread count.
    pub fn with_chunks(mut self, chunks: usize) -> Self {
        self.chunks = chunks;
        self
    }

    /// The number of scatter chunks.
    pub fn chunks(&self) -> usize {
        self.chunks
    }

    /// Bytes of workspace held.
    pub fn memory_bytes(&self) -> usize {
        (self.bufs.capacity()
            + self.cur.capacity()
            + self.mass.capacity()
            + self.stage_work.capacity())
            * 8
    }

    /// Pushes every start distribution through `policy` for its `h` steps.
    ///
    /// # Errors
    /// As [`ForwardPass::occupancy_into`].
    pub fn occupancy<D: Dynamics + ?Sized>(
        &mut self,
        dynamics: &D,
        policy: &Policy,
        starts: &[&StartDistribution],
        discount: f64,
    ) -> Result<Occupancy> {
        let mut occ = Occupancy::new();
        self.occupancy_into(dynamics, policy, starts, discount, &mut occ)?;
        Ok(occ)
    }

    /// Pushes every start distribution through `policy` for `h` steps in one
    /// pass over the model per step, writing the discounted state-action
    /// visitation to `out`.
    ///
    /// # Errors
    /// [`ExpectError::NoStarts`], [`ExpectError::StartSize`],
    /// [`ExpectError::PolicyShape`], [`ExpectError::InvalidDiscount`],
    /// [`ExpectError::NoChunks`].
    pub fn occupancy_into<D: Dynamics + ?Sized>(
        &mut self,
        dynamics: &D,
        policy: &Policy,
        starts: &[&StartDistribution],
        discount: f64,
        out: &mut Occupancy,
    ) -> Result<()> {
        self.pass(dynamics, policy, starts, discount, out, None)
    }

    /// The state marginals `P(s_t = s)` of every start distribution for
    /// `t = 0, ..., h`: the `h` states the policy acts in and the state
    /// reached after its last action. Laid out `(m * (h + 1) + t) * S + s`
    /// for start `m`; each step's row sums to one (up to rounding). They
    /// are the distributions the forward pass propagates, so the
    /// occupancy is their discounted sum over `t < h`.
    ///
    /// # Errors
    /// As [`ForwardPass::occupancy_into`], and [`mdp_core::MdpError::TooLarge`]
    /// for marginals the allocator cannot hold.
    pub fn state_marginals<D: Dynamics + ?Sized>(
        &mut self,
        dynamics: &D,
        policy: &Policy,
        starts: &[&StartDistribution],
    ) -> Result<Vec<f64>> {
        let len = checked_len(
            "the state marginals",
            &[starts.len(), policy.horizon() + 1, dynamics.n_states()],
        )?;
        let mut marginals = Vec::new();
        try_resize_buffer(&mut marginals, len, "the state marginals")?;
        let granularity = self.granularity;
        self.granularity = Granularity::State;
        let mut occ = Occupancy::new();
        let r = self.pass(
            dynamics,
            policy,
            starts,
            1.0,
            &mut occ,
            Some(&mut marginals),
        );
        self.granularity = granularity;
        r.map(|()| marginals)
    }

    /// The forward pass: the occupancy into `out` and, with `marginals`
    /// (of the length [`ForwardPass::state_marginals`] gives), each step's
    /// distribution, the one after the last action included.
    fn pass<D: Dynamics + ?Sized>(
        &mut self,
        dynamics: &D,
        policy: &Policy,
        starts: &[&StartDistribution],
        discount: f64,
        out: &mut Occupancy,
        mut marginals: Option<&mut Vec<f64>>,
    ) -> Result<()> {
        let (s_n, a_n) = (dynamics.n_states(), dynamics.n_actions());
        if policy.n_states() != s_n || policy.n_actions() != a_n {
            return Err(ExpectError::PolicyShape {
                policy_states: policy.n_states(),
                policy_actions: policy.n_actions(),
                model_states: s_n,
                model_actions: a_n,
            });
        }
        if starts.is_empty() {
            return Err(ExpectError::NoStarts);
        }
        for (index, p) in starts.iter().enumerate() {
            if p.n_states() != s_n {
                return Err(ExpectError::StartSize {
                    index,
                    expected: s_n,
                    found: p.n_states(),
                });
            }
        }
        if !(discount > 0.0 && discount <= 1.0) {
            return Err(ExpectError::InvalidDiscount { discount });
        }
        if self.chunks == 0 {
            return Err(ExpectError::NoChunks);
        }
        let m_n = starts.len();
        let h = policy.horizon();
        let chunks = self.chunks.min(s_n);

        let per_state = self.granularity == Granularity::State;
        let occ_row = if per_state { m_n } else { a_n * m_n };
        out.granularity = self.granularity;
        out.n_states = s_n;
        out.n_actions = a_n;
        out.n_dists = m_n;
        let occ_len = checked_len("the occupancy", &[s_n, occ_row])?;
        try_resize_buffer(&mut out.data, occ_len, "the occupancy")?;
        out.data.fill(0.0);
        try_resize_buffer(&mut self.cur, s_n * m_n, "the forward pass's distribution")?;
        for (m, p) in starts.iter().enumerate() {
            for (s, &x) in p.probs().iter().enumerate() {
                self.cur[s * m_n + m] = x;
            }
        }
        let bufs = checked_len("the forward pass's scatter buffers", &[chunks, s_n, m_n])?;
        try_resize_buffer(&mut self.bufs, bufs, "the forward pass's scatter buffers")?;
        let mass = checked_len(
            "the forward pass's mass scratch",
            &[chunks, BLOCK, a_n, m_n],
        )?;
        try_resize_buffer(&mut self.mass, mass, "the forward pass's mass scratch")?;

        let bounds = chunk_bounds(dynamics, chunks);
        // One (visitation, scatter buffer, mass scratch) triple per chunk,
        // split once and reused at every step.
        let mut parts: Vec<ChunkPart<'_>> = Vec::with_capacity(chunks);
        {
            let mut occ_rest = &mut out.data[..];
            let mut buf_rest = &mut self.bufs[..];
            let mut mass_rest = &mut self.mass[..];
            for r in &bounds {
                let (o, or) = occ_rest.split_at_mut(r.len() * occ_row);
                let (b, br) = buf_rest.split_at_mut(s_n * m_n);
                let (ms, mr) = mass_rest.split_at_mut(BLOCK * a_n * m_n);
                // Zeroed in full once per pass; afterwards only the span the
                // previous step wrote.
                b.fill(0.0);
                parts.push(ChunkPart {
                    states: r.clone(),
                    occ: o,
                    buf: b,
                    mass: ms,
                    written: 0..0,
                });
                occ_rest = or;
                buf_rest = br;
                mass_rest = mr;
            }
        }

        let cur = &mut self.cur;
        let mut g = 1.0;
        let record = |t: usize, cur: &[f64], marginals: &mut Option<&mut Vec<f64>>| {
            if let Some(mg) = marginals.as_deref_mut() {
                for m in 0..m_n {
                    let row = &mut mg[(m * (h + 1) + t) * s_n..(m * (h + 1) + t + 1) * s_n];
                    for (s, x) in row.iter_mut().enumerate() {
                        *x = cur[s * m_n + m];
                    }
                }
            }
        };
        // With marginals the last step pushes too: its result is s_h.
        let final_push = marginals.is_some();
        for t in 0..h {
            record(t, cur, &mut marginals);
            let pi = policy.at(t);
            let push = t + 1 < h || final_push;
            let step = |part: &mut ChunkPart<'_>| {
                let ChunkPart {
                    states: range,
                    occ,
                    buf,
                    mass,
                    written,
                } = part;
                if push {
                    buf[written.start * m_n..written.end * m_n].fill(0.0);
                    *written = 0..0;
                }
                let mut s0 = range.start;
                while s0 < range.end {
                    let s1 = (s0 + BLOCK).min(range.end);
                    let d = &cur[s0 * m_n..s1 * m_n];
                    let p = &pi[s0 * a_n..s1 * a_n];
                    let mass = &mut mass[..(s1 - s0) * a_n * m_n];
                    let o = &mut occ[(s0 - range.start) * occ_row..(s1 - range.start) * occ_row];
                    if per_state {
                        // sum_a d(s) pi(a|s) = d(s): no need to read pi here,
                        // and the mass need not be stored before it is pushed.
                        axpy(g, d, o);
                        if push {
                            let w = dynamics.push_policy_partial(s0..s1, d, p, m_n, mass, buf);
                            *written = union(written, &w);
                        }
                    } else {
                        if push {
                            let w = dynamics.push_policy_occupancy_partial(
                                s0..s1,
                                d,
                                p,
                                m_n,
                                g,
                                o,
                                mass,
                                buf,
                            );
                            *written = union(written, &w);
                        } else {
                            mdp_core::spread_mass(d, p, a_n, m_n, mass);
                            axpy(g, mass, o);
                        }
                    }
                    s0 = s1;
                }
            };
            match self.par {
                Par::Seq => parts.iter_mut().for_each(step),
                Par::Rayon => parts.par_iter_mut().for_each(step),
            }
            if push {
                // cur = sum of the chunk buffers, in chunk order, each over
                // the span it wrote: outside it a buffer holds +0.0, and
                // adding +0.0 to a sum of non-negative masses changes no bit,
                // so this equals the sum over every buffer everywhere.
                let parts_ref = &parts;
                let reduce = |(j, c): (usize, &mut [f64])| {
                    let lo = j * REDUCE_BLOCK;
                    let hi = lo + c.len();
                    c.fill(0.0);
                    for part in parts_ref {
                        let a = (part.written.start * m_n).max(lo);
                        let b = (part.written.end * m_n).min(hi);
                        if a < b {
                            for (x, &y) in c[a - lo..b - lo].iter_mut().zip(&part.buf[a..b]) {
                                *x += y;
                            }
                        }
                    }
                };
                match self.par {
                    Par::Seq => cur.chunks_mut(REDUCE_BLOCK).enumerate().for_each(reduce),
                    Par::Rayon => cur
                        .par_chunks_mut(REDUCE_BLOCK)
                        .enumerate()
                        .for_each(reduce),
                }
                // The once-per-step stage of a two-stage push (nothing for
                // a CSR model).
                dynamics.finish_push(cur, m_n, &mut self.stage_work, self.par);
            }
            g *= discount;
        }
        if final_push {
            record(h, cur, &mut marginals);
        }
        Ok(())
    }
}

const REDUCE_BLOCK: usize = 8192;

/// The smallest range holding both (an empty range holds nothing).
fn union(a: &Range<usize>, b: &Range<usize>) -> Range<usize> {
    match (a.is_empty(), b.is_empty()) {
        (true, _) => b.clone(),
        (_, true) => a.clone(),
        _ => a.start.min(b.start)..a.end.max(b.end),
    }
}

/// `y += g * x`, element by element.
#[inline]
fn axpy(g: f64, x: &[f64], y: &mut [f64]) {
    for (y, &x) in y.iter_mut().zip(x) {
        *y += g * x;
    }
}

/// One chunk's share of the work: its states, its slice of the occupancy,
/// its scatter buffer, its mass scratch, and the successor states its last
/// push may have written (the rest of `buf` is zero).
struct ChunkPart<'a> {
    states: Range<usize>,
    occ: &'a mut [f64],
    buf: &'a mut [f64],
    mass: &'a mut [f64],
    written: Range<usize>,
}

/// Splits `0..S` into `chunks` contiguous ranges of about equal work.
fn chunk_bounds<D: Dynamics + ?Sized>(dynamics: &D, chunks: usize) -> Vec<Range<usize>> {
    let s_n = dynamics.n_states();
    let total = dynamics.work_before(s_n);
    let mut bounds = Vec::with_capacity(chunks);
    let mut lo = 0;
    for c in 1..=chunks {
        let hi = if c == chunks {
            s_n
        } else {
            let target = total / chunks * c;
            // First state s with work_before(s) >= target.
            let (mut a, mut b) = (lo, s_n);
            while a < b {
                let mid = (a + b) / 2;
                if dynamics.work_before(mid) < target {
                    a = mid + 1;
                } else {
                    b = mid;
                }
            }
            a.max(lo)
        };
        bounds.push(lo..hi);
        lo = hi;
    }
    bounds
}
