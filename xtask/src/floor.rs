//! The floor of an MCE IRL iteration on the machine the bench runs on: the
//! passes' memory traffic with no transition work and no exponentials, and
//! the exponentials alone.
//!
//! A plan of horizon `h` over `S` states and `A` actions must, at every
//! step, read the reward (`S A` values), read the next step's values (`S`),
//! write the step's policy (`S A`) and values (`S`), and evaluate `S A`
//! exponentials; a forward pass must, at every step, read the policy and the
//! state distribution, update the state-action occupancy and write the next
//! distribution. [`backward_floor`] and [`forward_floor`] do exactly that
//! streaming over the same arrays, with the same blocks in parallel, but
//! replace the transition's sums by a read of the same state's value and
//! the log-sum-exp by a row maximum; [`exp_only`] runs the planner's
//! exponential (compiled for the planner's instruction set) as many times
//! as a plan does, on values that stay in L1. `floor_s + exp_s` is what an
//! iteration would cost if the transition were free and nothing else
//! around the exponentials cost anything.

use rayon::prelude::*;
use soft_planner::Isa;

/// States per parallel block, as in the planner.
const BLOCK: usize = 64;

/// The arrays the floor passes stream: a reward, a policy of `h` steps, two
/// state vectors and an occupancy.
pub struct FloorArrays {
    n_actions: usize,
    horizon: usize,
    reward: Vec<f64>,
    policy: Vec<f64>,
    v: [Vec<f64>; 2],
    occupancy: Vec<f64>,
}

impl FloorArrays {
    /// Arrays for `n_states` states, `n_actions` actions and horizon `h`,
    /// first touched in parallel (the policy of the navigation-sized model
    /// at h = 30 takes 1.75 GB).
    pub fn new(n_states: usize, n_actions: usize, horizon: usize) -> Self {
        let sa = n_states * n_actions;
        let filled = |n: usize, x: f64| -> Vec<f64> {
            let mut v = Vec::with_capacity(n);
            v.par_extend((0..n).into_par_iter().map(|i| x * (i % 7) as f64));
            v
        };
        FloorArrays {
            n_actions,
            horizon,
            reward: filled(sa, -0.25),
            policy: filled(sa * horizon, 0.0),
            v: [filled(n_states, 0.0), filled(n_states, 0.0)],
            occupancy: filled(sa, 0.0),
        }
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        8 * (self.reward.len()
            + self.policy.len()
            + self.v[0].len()
            + self.v[1].len()
            + self.occupancy.len())
    }
}

/// The backward pass's streaming alone: at each step, `pi[s, a] = R(s, a) +
/// V_{t+1}(s)` and `V_t(s) = max_a pi[s, a]`, block by block in parallel.
pub fn backward_floor(w: &mut FloorArrays) {
    let a_n = w.n_actions;
    let sa = w.reward.len();
    let [v, v_next] = &mut w.v;
    for t in (0..w.horizon).rev() {
        let pi = &mut w.policy[t * sa..(t + 1) * sa];
        pi.par_chunks_mut(BLOCK * a_n)
            .zip(v.par_chunks_mut(BLOCK))
            .zip(w.reward.par_chunks(BLOCK * a_n))
            .zip(v_next.par_chunks(BLOCK))
            .for_each(|(((p, v), r), vn)| {
                for (((row, vs), r_row), &x) in p
                    .chunks_exact_mut(a_n)
                    .zip(v.iter_mut())
                    .zip(r.chunks_exact(a_n))
                    .zip(vn)
                {
                    let mut m = f64::NEG_INFINITY;
                    for (q, &r) in row.iter_mut().zip(r_row) {
                        *q = r + x;
                        if *q > m {
                            m = *q;
                        }
                    }
                    *vs = m;
                }
            });
        std::mem::swap(v, v_next);
    }
}

/// The forward pass's streaming alone (one start distribution): at each
/// step, `D(s, a) += d(s) pi_t[s, a]` and `d'(s) = sum_a d(s) pi_t[s, a]`,
/// block by block in parallel.
pub fn forward_floor(w: &mut FloorArrays) {
    let a_n = w.n_actions;
    let sa = w.reward.len();
    let [d, d_next] = &mut w.v;
    for t in 0..w.horizon {
        let pi = &w.policy[t * sa..(t + 1) * sa];
        w.occupancy
            .par_chunks_mut(BLOCK * a_n)
            .zip(d_next.par_chunks_mut(BLOCK))
            .zip(pi.par_chunks(BLOCK * a_n))
            .zip(d.par_chunks(BLOCK))
            .for_each(|(((o, dn), p), d)| {
                for (((o_row, out), p_row), &x) in o
                    .chunks_exact_mut(a_n)
                    .zip(dn.iter_mut())
                    .zip(p.chunks_exact(a_n))
                    .zip(d)
                {
                    let mut sum = 0.0;
                    for (o, &p) in o_row.iter_mut().zip(p_row) {
                        let m = x * p;
                        *o += m;
                        sum += m;
                    }
                    *out = sum;
                }
            });
        std::mem::swap(d, d_next);
    }
}

/// The planner's exponentials alone: `count` evaluations of the
/// exponential of `isa`'s kernel ([`Isa::exp_nonpositive_in_place`]), in blocks of one
/// planner block's values (`BLOCK * A`) that stay in L1, blocks in
/// parallel. Between two passes over a block each value is shifted by -1
/// (one subtraction per value, as the planner subtracts the row maximum),
/// so the arguments stay in `[-1, 0]`. Returns a checksum.
pub fn exp_only(count: usize, n_actions: usize, isa: Isa) -> f64 {
    let block = BLOCK * n_actions;
    let n_blocks = count.div_ceil(block);
    // Two threads' worth of independent tasks, each a run of blocks.
    let tasks = 64.min(n_blocks.max(1));
    (0..tasks)
        .into_par_iter()
        .map(|k| {
            let lo = n_blocks * k / tasks;
            let hi = n_blocks * (k + 1) / tasks;
            let mut x: Vec<f64> = (0..block).map(|i| -((i % 17) as f64) / 17.0).collect();
            for _ in lo..hi {
                isa.exp_nonpositive_in_place(&mut x);
                for q in x.iter_mut() {
                    *q -= 1.0;
                }
            }
            x.iter().sum::<f64>()
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_floor_passes_compute_what_they_say() {
        // 3 states, 2 actions, h = 2: reward r(s, a) = -0.25 * ((2s + a) % 7).
        let mut w = FloorArrays::new(3, 2, 2);
        assert_eq!(w.bytes(), 8 * (6 + 12 + 3 + 3 + 6));
        backward_floor(&mut w);
        // Step 1 (last): pi = r, V_1(s) = max_a r. Step 0: pi = r + V_1(s).
        let r: Vec<f64> = (0..6).map(|i| -0.25 * (i % 7) as f64).collect();
        let v1: Vec<f64> = (0..3).map(|s| r[2 * s].max(r[2 * s + 1])).collect();
        assert_eq!(&w.policy[6..], &r[..]);
        for s in 0..3 {
            for a in 0..2 {
                assert_eq!(w.policy[2 * s + a], r[2 * s + a] + v1[s]);
            }
        }
        // The forward pass starts from whatever the backward left in v[0].
        let d0 = w.v[0].clone();
        forward_floor(&mut w);
        let d1: Vec<f64> = (0..3)
            .map(|s| d0[s] * w.policy[2 * s] + d0[s] * w.policy[2 * s + 1])
            .collect();
        for s in 0..3 {
            for a in 0..2 {
                let want = d0[s] * w.policy[2 * s + a] + d1[s] * w.policy[6 + 2 * s + a];
                assert!((w.occupancy[2 * s + a] - want).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn exp_only_gives_the_same_sum_on_every_variant_to_rounding() {
        // The baseline's exponential is unfused, the wider variants' fused:
        // the same values to the last bit or so.
        let base = exp_only(10_000, 9, Isa::Baseline);
        assert!(base.is_finite() && base < 0.0);
        let wide = exp_only(10_000, 9, Isa::detect());
        assert!(
            (wide - base).abs() <= 1e-12 * base.abs(),
            "{wide} against {base}"
        );
    }
}
