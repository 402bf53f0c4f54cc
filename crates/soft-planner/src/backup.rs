//! The soft Bellman backup of eq. (18) over blocks of states, with a
//! log-sum-exp whose `exp` runs over a whole block so that it vectorises.

use mdp_core::{BackupInput, Dynamics, Par, Reward, Support};

use crate::elementary::{exp_nonpositive, exp_nonpositive_fused, ln_normal};

/// States per block: the unit of parallel work, sized so a block's `Q`
/// values (`BLOCK * A` doubles) stay in L1.
pub(crate) const BLOCK: usize = 64;

/// In place over one state's row of `Q(s, .)`: writes `pi(a|s) = exp(Q - V)`
/// and returns `V(s) = log sum_a exp Q(s, a)`, subtracting the row maximum
/// first. A row whose maximum is `-inf` gets `V = -inf` and a uniform policy;
/// one whose maximum is `+inf` gets `V = +inf` and its `+inf` entries share
/// the mass.
///
/// The exponential is [`exp_nonpositive`], the baseline kernel's; the
/// AVX2 and AVX-512 kernels run the same steps with
/// [`exp_nonpositive_fused`].
#[inline]
pub fn softmax_in_place(row: &mut [f64]) -> f64 {
    softmax_with::<Unfused>(row)
}

/// [`softmax_in_place`] with the exponential of `E`.
#[inline(always)]
fn softmax_with<E: Variant>(row: &mut [f64]) -> f64 {
    let m = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if m == f64::NEG_INFINITY {
        let u = 1.0 / row.len() as f64;
        row.fill(u);
        return f64::NEG_INFINITY;
    }
    if m == f64::INFINITY {
        // The limit of the softmax: the `+inf` entries share the mass.
        let k = row.iter().filter(|&&q| q == f64::INFINITY).count() as f64;
        for q in row.iter_mut() {
            *q = if *q == f64::INFINITY { 1.0 / k } else { 0.0 };
        }
        return f64::INFINITY;
    }
    let mut sum = 0.0;
    for q in row.iter_mut() {
        *q = E::exp(*q - m);
        sum += *q;
    }
    let inv = 1.0 / sum;
    for q in row.iter_mut() {
        *q *= inv;
    }
    m + ln_normal(sum)
}

/// What differs between the block kernel's instruction-set variants: the
/// exponential ([`Unfused`] for the baseline kernel, [`Fused`] for the AVX2
/// and AVX-512 ones, as `Avx`) and, in `Avx`, the shuffles that move the
/// action-major sub-block between rows and columns. Every variant computes
/// each value by the same operations; the shuffles only move values.
trait Variant {
    /// `exp(x)` for `x <= 0`.
    fn exp(x: f64) -> f64;

    /// `t[a * SUB_BLOCK + k] = r[k * A + a] + gamma * t[a * SUB_BLOCK + k]`
    /// for the first actions, in groups of 4 transposed in registers;
    /// returns how many actions it did (the rest are the caller's).
    #[inline(always)]
    fn q_state_action(r: &[f64], gamma: f64, t: &mut [f64]) -> usize {
        let _ = (r, gamma, t);
        0
    }

    /// `pi[k * A + a] = t[a * SUB_BLOCK + k] * inv[k]` for the first
    /// actions, in groups of 4 transposed in registers; returns how many
    /// actions it did.
    #[inline(always)]
    fn normalised_rows(t: &[f64], inv: &[f64; SUB_BLOCK], pi: &mut [f64]) -> usize {
        let _ = (t, inv, pi);
        0
    }

    /// [`Variant::exp`] of every element of `x`, in place: a plain loop, which
    /// the compiler vectorises for the instruction set it is compiled for
    /// (the polynomial's short dependency chains, Estrin's scheme, leave
    /// enough independent work in each vector).
    #[inline(always)]
    fn slice(x: &mut [f64]) {
        for q in x.iter_mut() {
            *q = Self::exp(*q);
        }
    }
}

/// [`exp_nonpositive`].
struct Unfused;

impl Variant for Unfused {
    #[inline(always)]
    fn exp(x: f64) -> f64 {
        exp_nonpositive(x)
    }
}

/// [`exp_nonpositive_fused`].
struct Fused;

impl Variant for Fused {
    #[inline(always)]
    fn exp(x: f64) -> f64 {
        exp_nonpositive_fused(x)
    }
}

/// [`Fused`] with the AVX shuffles of the action-major sub-block: the
/// variant of the AVX2 and AVX-512 kernels, used only in the functions
/// compiled with those features (`block_avx2`, `block_avx512`), which run
/// only on a CPU that reports them ([`Supported`]).
#[cfg(target_arch = "x86_64")]
struct Avx;

#[cfg(target_arch = "x86_64")]
impl Variant for Avx {
    #[inline(always)]
    fn exp(x: f64) -> f64 {
        exp_nonpositive_fused(x)
    }

    #[inline(always)]
    fn q_state_action(r: &[f64], gamma: f64, t: &mut [f64]) -> usize {
        // SAFETY: `Avx` runs only where the CPU has AVX (see above).
        #[allow(unsafe_code)]
        unsafe {
            avx::q_state_action(r, gamma, t)
        }
    }

    #[inline(always)]
    fn normalised_rows(t: &[f64], inv: &[f64; SUB_BLOCK], pi: &mut [f64]) -> usize {
        // SAFETY: as above.
        #[allow(unsafe_code)]
        unsafe {
            avx::normalised_rows(t, inv, pi)
        }
    }
}

/// One backup for every state: with `v_next = None` meaning `V = 0`,
/// `Q(s,a) = R(s,a) + gamma * sum_s' P(s'|s,a) v_next(s')`,
/// `v_out(s) = logsumexp_a Q(s,a)` and `pi_out[s*A+a] = exp(Q(s,a) - v_out(s))`.
///
/// Each state is computed by itself, so the result does not depend on the
/// blocking, the number of threads or the instruction set the kernel was
/// compiled for (see [`Isa`]). A parallel block of [`BLOCK`] states is
/// worked through in sub-blocks of [`SUB_BLOCK`] states; within one, `Q` is
/// computed into the sub-block's slice of `pi_out`, the row maxima into
/// `v_out`, then one pass of the kernel's exponential runs over the whole
/// sub-block (it vectorises; the scalar `f64::exp` per entry was the
/// bottleneck of the pass), a pass normalises rows, and a last one writes
/// `V = max + ln(sum)` with [`ln_normal`] over the sub-block's sums (it
/// vectorises too, where the libm `log` per row was 7% of a plan at 10^5
/// states). Neither calls the platform's libm, so a plan's bits depend
/// only on its inputs, not on the machine's C library. Sub-blocks are short enough (a few hundred
/// instructions per phase) that the out-of-order core overlaps one
/// sub-block's `exp` with the next one's loads from the transition.
///
/// For a model that computes its sums action-major
/// ([`Dynamics::backs_up_action_major`], the factored one) a full sub-block
/// is worked through in a scratch laid out `a * SUB_BLOCK + k`
/// ([`sub_block_action_major`]): every phase is then an operation on one
/// vector of states per action, and the policy's rows are written once, at
/// the end (by 4 x 4 shuffles in the AVX kernels). The operations on each
/// value are the same, so are the bits.
pub(crate) fn soft_backup<D: Dynamics + ?Sized>(
    args: &BlockArgs<'_, D>,
    v_out: &mut [f64],
    pi_out: &mut [f64],
    par: Par,
    isa: Isa,
) {
    let a_n = args.dynamics.n_actions();
    let isa = Supported::of(isa);
    par.for_each_block2(pi_out, BLOCK * a_n, v_out, BLOCK, |b, pi, v| {
        let s0 = b * BLOCK;
        isa.run(args, s0, pi, v);
    });
}

/// Sub-block size in states (see [`soft_backup`]).
pub(crate) const SUB_BLOCK: usize = 8;

/// What a backup reads: the model, `R`, `gamma` and `V_{t+1}` with what the
/// model prepared from it for the sweep (`None`: `V_{t+1} = 0`).
pub(crate) struct BlockArgs<'a, D: ?Sized> {
    pub(crate) dynamics: &'a D,
    pub(crate) reward: &'a Reward,
    pub(crate) gamma: f64,
    pub(crate) v_next: Option<BackupInput<'a>>,
}

/// The instruction set the block kernel runs with, chosen once per backup
/// from what the CPU reports. The kernel's source is the same for every
/// variant; what differs is the width of its vectors and its exponential.
/// The AVX2 and AVX-512 variants fuse the exponential's multiply-adds
/// ([`exp_nonpositive_fused`]: 1.4 rather than 2.0 ns per value on a Zen 3
/// core) and give the same bits as each other. The baseline variant uses
/// [`exp_nonpositive`], whose last bit differs for about one exponential in
/// ten, so its plans differ from theirs by rounding (relative differences
/// of order 1e-15; tested). Everything else in the kernel is additions,
/// multiplications and divisions that Rust never contracts, the same in
/// every variant; so on one variant the bits depend only on the inputs,
/// never on the thread count or the machine. The wider variants run more
/// lanes at once (measured on a Sapphire Rapids core: 49 -> 23 ms per sweep
/// of 7.5 M values with AVX-512F). [`SoftPlanner::new`](crate::SoftPlanner::new)
/// uses [`Isa::detect`]; [`SoftPlanner::with_isa`](crate::SoftPlanner::with_isa)
/// picks another (for comparisons).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    /// The target's baseline (SSE2 on x86-64).
    Baseline,
    /// x86-64 with AVX2 and FMA.
    Avx2,
    /// x86-64 with AVX-512F (which implies FMA).
    Avx512,
}

impl Isa {
    /// The widest variant this CPU supports.
    pub fn detect() -> Isa {
        Isa::Avx512.or_supported()
    }

    /// Whether the variant's exponential is [`exp_nonpositive_fused`]
    /// (AVX2, AVX-512) rather than [`exp_nonpositive`] (the baseline): the
    /// variants with the same answer give the same bits.
    pub fn fuses_exp(self) -> bool {
        self != Isa::Baseline
    }

    /// Whether this CPU can run the variant.
    pub fn is_supported(self) -> bool {
        match self {
            Isa::Baseline => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => {
                std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
            }
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => {
                std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("fma")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// `self` if supported, else the next narrower variant that is.
    pub fn or_supported(self) -> Isa {
        match self {
            Isa::Avx512 if !self.is_supported() => Isa::Avx2.or_supported(),
            Isa::Avx2 if !self.is_supported() => Isa::Baseline,
            isa => isa,
        }
    }

    /// The variant's exponential ([`exp_nonpositive_fused`] for AVX2 and
    /// AVX-512, [`exp_nonpositive`] for the baseline) of every element of
    /// `x`, in place, compiled for this variant (or the next narrower one the
    /// CPU supports) exactly as the planner's block kernel runs it: the
    /// planner's exponentials alone, for measuring what they cost on a
    /// machine. The same bits as the scalar function.
    pub fn exp_nonpositive_in_place(self, x: &mut [f64]) {
        match Supported::of(self).0 {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: a `Supported` holds only a variant the CPU reports.
            #[allow(unsafe_code)]
            Isa::Avx512 => unsafe { exp_slice_avx512(x) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as above.
            #[allow(unsafe_code)]
            Isa::Avx2 => unsafe { exp_slice_avx2(x) },
            _ => Unfused::slice(x),
        }
    }
}

/// An [`Isa`] this CPU supports: the only way to run the block kernel with
/// one. Made only by [`Supported::of`], which checks the variant against
/// what the CPU reports, so holding one is the precondition of the
/// `target_feature` kernels, in the type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Supported(Isa);

impl Supported {
    /// `isa` if this CPU supports it, else the next narrower variant that
    /// it does ([`Isa::or_supported`]).
    pub(crate) fn of(isa: Isa) -> Supported {
        Supported(isa.or_supported())
    }

    #[inline]
    fn run<D: Dynamics + ?Sized>(
        self,
        args: &BlockArgs<'_, D>,
        s0: usize,
        pi: &mut [f64],
        v: &mut [f64],
    ) {
        match self.0 {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: a `Supported` holds only a variant the CPU reports.
            #[allow(unsafe_code)]
            Isa::Avx512 => unsafe { block_avx512(args, s0, pi, v) },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: as above.
            #[allow(unsafe_code)]
            Isa::Avx2 => unsafe { block_avx2(args, s0, pi, v) },
            _ => block::<Unfused, D>(args, s0, pi, v),
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,fma")]
fn block_avx512<D: Dynamics + ?Sized>(
    args: &BlockArgs<'_, D>,
    s0: usize,
    pi: &mut [f64],
    v: &mut [f64],
) {
    block::<Avx, D>(args, s0, pi, v)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn block_avx2<D: Dynamics + ?Sized>(
    args: &BlockArgs<'_, D>,
    s0: usize,
    pi: &mut [f64],
    v: &mut [f64],
) {
    block::<Avx, D>(args, s0, pi, v)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,fma")]
fn exp_slice_avx512(x: &mut [f64]) {
    Fused::slice(x)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn exp_slice_avx2(x: &mut [f64]) {
    Fused::slice(x)
}

/// The backup of states `s0..s0 + v.len()`, sub-block by sub-block, with
/// the exponential of `E`.
#[inline(always)]
fn block<E: Variant, D: Dynamics + ?Sized>(
    args: &BlockArgs<'_, D>,
    s0: usize,
    pi: &mut [f64],
    v: &mut [f64],
) {
    let a_n = args.dynamics.n_actions();
    let action_major = a_n <= MAX_ACTION_MAJOR && args.dynamics.backs_up_action_major();
    let mut t = [0.0; SUB_BLOCK * MAX_ACTION_MAJOR];
    for (j, (pi, v)) in pi
        .chunks_mut(SUB_BLOCK * a_n)
        .zip(v.chunks_mut(SUB_BLOCK))
        .enumerate()
    {
        let s = s0 + j * SUB_BLOCK;
        if action_major && v.len() == SUB_BLOCK {
            sub_block_action_major::<E, D>(args, s, &mut t[..SUB_BLOCK * a_n], pi, v);
        } else {
            sub_block::<E, D>(args, s, pi, v);
        }
    }
}

/// The most actions for which a model's action-major backup
/// ([`Dynamics::backs_up_action_major`]) is used: the sub-block's
/// action-major scratch is `SUB_BLOCK * MAX_ACTION_MAJOR` values on the
/// stack.
const MAX_ACTION_MAJOR: usize = 32;

/// [`sub_block`] for a full sub-block of a model that backs up
/// action-major: `Q` is computed into `t`, laid out `a * SUB_BLOCK + k`,
/// so the row maxima, the subtraction, the sums and the reciprocals run
/// over one vector of the sub-block's states per action, and the
/// normalised policy is written into its rows `pi[k * A + a]` by the last
/// pass, which is not read again in the backup. Each state's values are
/// the same operations in the same order as [`sub_block`]'s (the maximum
/// by `q > m` in action order, the sum from action 0 up), so the bits are
/// the same.
#[inline(always)]
fn sub_block_action_major<E: Variant, D: Dynamics + ?Sized>(
    args: &BlockArgs<'_, D>,
    s0: usize,
    t: &mut [f64],
    pi: &mut [f64],
    v: &mut [f64],
) {
    const N: usize = SUB_BLOCK;
    let BlockArgs {
        dynamics,
        reward,
        gamma,
        v_next,
    } = *args;
    let a_n = dynamics.n_actions();
    debug_assert_eq!((t.len(), pi.len(), v.len()), (N * a_n, N * a_n, N));
    match v_next {
        Some(vn) => dynamics.expected_next_action_major(&vn, s0..s0 + N, t),
        None => t.fill(0.0),
    }
    match reward.support {
        Support::State => {
            let r: &[f64; N] = reward.values[s0..s0 + N].try_into().expect("N rewards");
            for col in t.chunks_exact_mut(N) {
                for (q, &r) in col.iter_mut().zip(r) {
                    *q = r + gamma * *q;
                }
            }
        }
        Support::StateAction => {
            let r = &reward.values[s0 * a_n..(s0 + N) * a_n];
            let done = E::q_state_action(r, gamma, t);
            for (a, col) in t.chunks_exact_mut(N).enumerate().skip(done) {
                for (k, q) in col.iter_mut().enumerate() {
                    *q = r[k * a_n + a] + gamma * *q;
                }
            }
        }
    }
    let mut m = [f64::NEG_INFINITY; N];
    for col in t.chunks_exact(N) {
        for (m, &q) in m.iter_mut().zip(col) {
            // As in `sub_block`: `q > m` skips NaN as `f64::max` does.
            if q > *m {
                *m = q;
            }
        }
    }
    if !m.iter().all(|m| m.is_finite()) {
        // The careful per-row path, on the rows.
        for (a, col) in t.chunks_exact(N).enumerate() {
            for (k, &q) in col.iter().enumerate() {
                pi[k * a_n + a] = q;
            }
        }
        for (row, vs) in pi.chunks_exact_mut(a_n).zip(v.iter_mut()) {
            *vs = softmax_with::<E>(row);
        }
        return;
    }
    for col in t.chunks_exact_mut(N) {
        for (q, &m) in col.iter_mut().zip(&m) {
            *q -= m;
        }
    }
    E::slice(t);
    let (first, rest) = t.split_at(N);
    let mut sums: [f64; N] = first.try_into().expect("N values");
    for col in rest.chunks_exact(N) {
        for (sum, &p) in sums.iter_mut().zip(col) {
            *sum += p;
        }
    }
    let mut inv = [0.0; N];
    for (inv, &sum) in inv.iter_mut().zip(&sums) {
        *inv = 1.0 / sum;
    }
    let done = E::normalised_rows(t, &inv, pi);
    for (a, col) in t.chunks_exact(N).enumerate().skip(done) {
        for (k, (&p, &inv)) in col.iter().zip(&inv).enumerate() {
            pi[k * a_n + a] = p * inv;
        }
    }
    for ((vs, &m), &sum) in v.iter_mut().zip(&m).zip(&sums) {
        *vs = m + ln_normal(sum);
    }
}

#[inline(always)]
fn sub_block<E: Variant, D: Dynamics + ?Sized>(
    args: &BlockArgs<'_, D>,
    s0: usize,
    pi: &mut [f64],
    v: &mut [f64],
) {
    let BlockArgs {
        dynamics,
        reward,
        gamma,
        v_next,
    } = *args;
    let a_n = dynamics.n_actions();
    let s1 = s0 + v.len();
    match v_next {
        Some(vn) => dynamics.expected_next_prepared(&vn, s0..s1, pi),
        None => pi.fill(0.0),
    }
    // Q = R + gamma * P V over the whole sub-block at once (one contiguous
    // loop per reward layout, so it vectorises), then the row maxima.
    match reward.support {
        Support::State => {
            for (row, &r) in pi.chunks_exact_mut(a_n).zip(&reward.values[s0..s1]) {
                for q in row.iter_mut() {
                    *q = r + gamma * *q;
                }
            }
        }
        Support::StateAction => {
            for (q, &r) in pi.iter_mut().zip(&reward.values[s0 * a_n..s1 * a_n]) {
                *q = r + gamma * *q;
            }
        }
    }
    let mut all_finite = true;
    for (row, vs) in pi.chunks_exact_mut(a_n).zip(v.iter_mut()) {
        // `q > m` skips NaN exactly as `f64::max` does, without its NaN
        // test on the dependency chain of the row.
        let mut m = f64::NEG_INFINITY;
        for &q in row.iter() {
            if q > m {
                m = q;
            }
        }
        all_finite &= m.is_finite();
        *vs = m;
    }
    if !all_finite {
        // A row maximum of +-inf (rewards near f64::MAX, or -inf values):
        // the careful per-row path.
        for (row, vs) in pi.chunks_exact_mut(a_n).zip(v.iter_mut()) {
            *vs = softmax_with::<E>(row);
        }
        return;
    }
    for (row, &m) in pi.chunks_exact_mut(a_n).zip(v.iter()) {
        for q in row.iter_mut() {
            *q -= m;
        }
    }
    E::slice(pi);
    // Normalise the rows, keeping their sums for one vectorised pass of
    // `ln_normal` over the sub-block (each sum is at least 1: the row's
    // largest term is exp(0)).
    let mut sums = [1.0; SUB_BLOCK];
    for (row, sum) in pi.chunks_exact_mut(a_n).zip(sums.iter_mut()) {
        *sum = row.iter().sum();
        let inv = 1.0 / *sum;
        for q in row.iter_mut() {
            *q *= inv;
        }
    }
    for (vs, &sum) in v.iter_mut().zip(&sums) {
        *vs += ln_normal(sum);
    }
}

/// The AVX transpositions of the action-major sub-block: 4 states by 4
/// actions at a time, moved between rows and columns with shuffles, so a
/// state's 4 values are one load or store rather than 4.
#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
mod avx {
    use std::arch::x86_64::*;

    use super::SUB_BLOCK as N;

    /// The 4x4 transpose: `[x0, x1, x2, x3]` with `x_i[j]` becomes
    /// `[y0, y1, y2, y3]` with `y_j[i] = x_i[j]`.
    ///
    /// # Safety
    /// The CPU supports AVX.
    #[inline(always)]
    unsafe fn transpose(x: [__m256d; 4]) -> [__m256d; 4] {
        // SAFETY: register shuffles only; AVX is the caller's contract.
        unsafe {
            let t0 = _mm256_unpacklo_pd(x[0], x[1]);
            let t1 = _mm256_unpackhi_pd(x[0], x[1]);
            let t2 = _mm256_unpacklo_pd(x[2], x[3]);
            let t3 = _mm256_unpackhi_pd(x[2], x[3]);
            [
                _mm256_permute2f128_pd(t0, t2, 0x20),
                _mm256_permute2f128_pd(t1, t3, 0x20),
                _mm256_permute2f128_pd(t0, t2, 0x31),
                _mm256_permute2f128_pd(t1, t3, 0x31),
            ]
        }
    }

    /// [`super::Variant::q_state_action`] with AVX.
    ///
    /// # Safety
    /// The CPU supports AVX.
    #[inline(always)]
    pub(super) unsafe fn q_state_action(r: &[f64], gamma: f64, t: &mut [f64]) -> usize {
        let a_n = t.len() / N;
        assert!(r.len() == N * a_n);
        let groups = a_n / 4;
        // SAFETY: every load reads `r[k * A + a0..k * A + a0 + 4]` and every
        // store writes `t[a * N + k0..a * N + k0 + 4]` with `a0 + 4 <= A`,
        // `k < N`, `a < A`, `k0 + 4 <= N`: within both slices (asserted).
        unsafe {
            let g = _mm256_set1_pd(gamma);
            let (rp, tp) = (r.as_ptr(), t.as_mut_ptr());
            for a0 in (0..groups * 4).step_by(4) {
                for k0 in (0..N).step_by(4) {
                    let rows = [0, 1, 2, 3].map(|i| _mm256_loadu_pd(rp.add((k0 + i) * a_n + a0)));
                    let cols = transpose(rows);
                    for (j, c) in cols.into_iter().enumerate() {
                        let q = tp.add((a0 + j) * N + k0);
                        _mm256_storeu_pd(q, _mm256_add_pd(c, _mm256_mul_pd(g, _mm256_loadu_pd(q))));
                    }
                }
            }
        }
        groups * 4
    }

    /// [`super::Variant::normalised_rows`] with AVX.
    ///
    /// # Safety
    /// The CPU supports AVX.
    #[inline(always)]
    pub(super) unsafe fn normalised_rows(t: &[f64], inv: &[f64; N], pi: &mut [f64]) -> usize {
        let a_n = t.len() / N;
        assert!(pi.len() == N * a_n);
        let groups = a_n / 4;
        // SAFETY: as in `q_state_action`, with the roles of the slices
        // swapped.
        unsafe {
            let (tp, pp) = (t.as_ptr(), pi.as_mut_ptr());
            for k0 in (0..N).step_by(4) {
                let w = _mm256_loadu_pd(inv.as_ptr().add(k0));
                for a0 in (0..groups * 4).step_by(4) {
                    let cols = [0, 1, 2, 3]
                        .map(|j| _mm256_mul_pd(_mm256_loadu_pd(tp.add((a0 + j) * N + k0)), w));
                    for (i, row) in transpose(cols).into_iter().enumerate() {
                        _mm256_storeu_pd(pp.add((k0 + i) * a_n + a0), row);
                    }
                }
            }
        }
        groups * 4
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::elementary::MIN_ARG;

    #[test]
    fn softmax_is_stable_for_huge_and_degenerate_rows() {
        let mut row = [1000.0, 999.0, -1000.0];
        let v = softmax_in_place(&mut row);
        // V = 1000 + ln(1 + e^-1 + e^-2000).
        assert!((v - (1000.0 + (1.0 + (-1.0f64).exp()).ln())).abs() < 1e-12);
        assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        assert!(row.iter().all(|p| p.is_finite()));
        let mut neg = [f64::NEG_INFINITY; 4];
        assert_eq!(softmax_in_place(&mut neg), f64::NEG_INFINITY);
        assert_eq!(neg, [0.25; 4]);
    }

    #[test]
    fn exp_over_a_slice_is_the_scalar_exp_bit_for_bit() {
        // Every length around the group size, so both the groups and the
        // remainder are covered; arguments across the whole range and the
        // edges (0, the underflow bound, -inf).
        for n in [0, 1, 15, 16, 17, 33, 100] {
            let x: Vec<f64> = (0..n)
                .map(|i| match i % 7 {
                    0 => 0.0,
                    1 => MIN_ARG,
                    2 => MIN_ARG - 1e-9,
                    3 => f64::NEG_INFINITY,
                    _ => -709.0 * ((i * 37 % 101) as f64 / 101.0),
                })
                .collect();
            let mut y = x.clone();
            Unfused::slice(&mut y);
            let mut z = x.clone();
            Fused::slice(&mut z);
            for ((a, b), c) in x.iter().zip(&y).zip(&z) {
                assert_eq!(exp_nonpositive(*a).to_bits(), b.to_bits(), "x = {a:e}");
                assert_eq!(
                    exp_nonpositive_fused(*a).to_bits(),
                    c.to_bits(),
                    "x = {a:e}"
                );
            }
        }
    }

    #[test]
    fn exp_in_place_is_the_scalar_exp_on_every_supported_variant() {
        let x: Vec<f64> = (0..100).map(|i| -7.09 * i as f64).collect();
        // Only the variants this CPU runs: an unsupported one would fall
        // back to a narrower one and test it twice under another name.
        for isa in [Isa::Baseline, Isa::Avx2, Isa::Avx512]
            .into_iter()
            .filter(|isa| isa.is_supported())
        {
            assert_eq!(Supported::of(isa).0, isa);
            let mut y = x.clone();
            isa.exp_nonpositive_in_place(&mut y);
            // This test is compiled without FMA: `exp_nonpositive_fused`
            // here calls the C library's correctly rounded `fma`, an
            // independent path to the bits the vector kernels compute with
            // the instruction.
            let scalar = match isa {
                Isa::Baseline => exp_nonpositive,
                Isa::Avx2 | Isa::Avx512 => exp_nonpositive_fused,
            };
            for (a, b) in x.iter().zip(&y) {
                assert_eq!(scalar(*a).to_bits(), b.to_bits(), "{isa:?}, x = {a:e}");
            }
        }
    }

    #[test]
    fn the_fused_kernels_are_the_portable_kernel_with_the_fused_exp() {
        // One block of the planner on a small model, by the AVX2 (and
        // AVX-512) kernel and by the portable kernel compiled for the
        // baseline with `Fused` (its multiply-adds through the C library's
        // `fma`): the same bits, including rows of the careful path.
        use mdp_core::{Reward, SyntheticMdp};
        let mdp = SyntheticMdp::small(150, 5, 4, 3).build().unwrap();
        let t = mdp.transition();
        let mut values = mdp.features().reward(&[0.3, -1.2, 2.5, 0.7]).values;
        // Rows whose maximum is +-inf: the careful path, for their sub-block.
        values[17] = f64::INFINITY;
        values[18] = f64::NEG_INFINITY;
        let reward = Reward::per_state(values);
        let v_next: Vec<f64> = (0..150).map(|s| (s as f64 * 0.37).sin() * 3.0).collect();
        let mut work = Vec::new();
        let args = BlockArgs {
            dynamics: t,
            reward: &reward,
            gamma: 0.9,
            v_next: Some(t.prepare_backup(&v_next, &mut work, mdp_core::Par::Seq)),
        };
        let run = |f: &dyn Fn(&mut [f64], &mut [f64])| {
            let (mut pi, mut v) = (vec![0.0; 64 * 5], vec![0.0; 64]);
            f(&mut pi, &mut v);
            (
                pi.iter().chain(&v).map(|x| x.to_bits()).collect::<Vec<_>>(),
                v,
            )
        };
        let (portable, v) = run(&|pi, v| block::<Fused, _>(&args, 0, pi, v));
        assert_eq!((v[17], v[18]), (f64::INFINITY, f64::NEG_INFINITY));
        assert!(v[16].is_finite() && v[20].is_finite());
        let (unfused, _) = run(&|pi, v| block::<Unfused, _>(&args, 0, pi, v));
        assert_ne!(portable, unfused, "the two exponentials differ somewhere");
        for isa in [Isa::Avx2, Isa::Avx512]
            .into_iter()
            .filter(|i| i.is_supported())
        {
            let (got, _) = run(&|pi, v| Supported::of(isa).run(&args, 0, pi, v));
            assert_eq!(got, portable, "{isa:?}");
        }
    }

    #[test]
    fn the_avx_shuffles_move_the_action_major_sub_block_bit_for_bit() {
        // A factored model backs up action-major: the AVX2 (and AVX-512)
        // kernels move its sub-blocks between rows and columns with shuffles,
        // the portable kernel with `Fused` by element. The same bits, in
        // blocks with and without rows of the careful path, with
        // per-state-action rewards (the shuffled loads) and per-state ones.
        use mdp_core::{Reward, SyntheticFactored};
        let (f, phi) = SyntheticFactored::small(5).build().unwrap();
        let (s_n, a_n) = (f.n_states(), f.n_actions());
        assert!(f.backs_up_action_major() && s_n >= 128);
        let w: Vec<f64> = (0..phi.n_features())
            .map(|k| (k as f64 * 0.7).sin())
            .collect();
        let mut values = phi.reward(&w).values;
        values[70 * a_n + 3] = f64::INFINITY;
        let rewards = [
            Reward::per_state_action(values),
            Reward::per_state((0..s_n).map(|s| (s as f64 * 0.3).cos()).collect()),
        ];
        let v_next: Vec<f64> = (0..s_n).map(|s| (s as f64 * 0.37).sin() * 3.0).collect();
        let mut work = Vec::new();
        let prepared = f.prepare_backup(&v_next, &mut work, mdp_core::Par::Seq);
        let mut checked = 0;
        for reward in &rewards {
            let args = BlockArgs {
                dynamics: &f,
                reward,
                gamma: 0.9,
                v_next: Some(prepared),
            };
            for s0 in [0, 64] {
                let run = |f: &dyn Fn(&mut [f64], &mut [f64])| {
                    let (mut pi, mut v) = (vec![0.0; 64 * a_n], vec![0.0; 64]);
                    f(&mut pi, &mut v);
                    pi.iter().chain(&v).map(|x| x.to_bits()).collect::<Vec<_>>()
                };
                let portable = run(&|pi, v| block::<Fused, _>(&args, s0, pi, v));
                for isa in [Isa::Avx2, Isa::Avx512]
                    .into_iter()
                    .filter(|i| i.is_supported())
                {
                    let got = run(&|pi, v| Supported::of(isa).run(&args, s0, pi, v));
                    assert_eq!(got, portable, "{isa:?}, block at {s0}");
                    checked += 1;
                }
            }
        }
        #[cfg(target_arch = "x86_64")]
        assert!(checked > 0 || !std::arch::is_x86_feature_detected!("avx2"));
    }
}
