//! The soft Bellman backup of eq. (18) over blocks of states.

use mdp_core::{Dynamics, Par, Reward, Support};

/// States per block: the unit of parallel work, sized so a block's `Q`
/// values (`BLOCK * A` doubles) stay in L1.
pub(crate) const BLOCK: usize = 64;

/// In place over one state's row of `Q(s, .)`: writes `pi(a|s) = exp(Q - V)`
/// and returns `V(s) = log sum_a exp Q(s, a)`, subtracting the row maximum
/// first. A row whose maximum is `-inf` gets `V = -inf` and a uniform policy.
#[inline]
pub fn softmax_in_place(row: &mut [f64]) -> f64 {
    let m = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if m == f64::NEG_INFINITY {
        let u = 1.0 / row.len() as f64;
        row.fill(u);
        return f64::NEG_INFINITY;
    }
    let mut sum = 0.0;
    for q in row.iter_mut() {
        *q = (*q - m).exp();
        sum += *q;
    }
    let inv = 1.0 / sum;
    for q in row.iter_mut() {
        *q *= inv;
    }
    m + sum.ln()
}

/// One backup for every state: with `v_next = None` meaning `V = 0`,
/// `Q(s,a) = R(s,a) + gamma * sum_s' P(s'|s,a) v_next(s')`,
/// `v_out(s) = logsumexp_a Q(s,a)` and `pi_out[s*A+a] = exp(Q(s,a) - v_out(s))`.
/// Returns `max_s |v_out(s) - v_prev(s)|` when `v_prev` is given.
///
/// Each state is computed by itself, so the result does not depend on the
/// blocking or the number of threads.
pub(crate) fn soft_backup<D: Dynamics + ?Sized>(
    dynamics: &D,
    reward: &Reward,
    gamma: f64,
    v_next: Option<&[f64]>,
    v_out: &mut [f64],
    pi_out: &mut [f64],
    par: Par,
) {
    let a_n = dynamics.n_actions();
    par.for_each_block2(pi_out, BLOCK * a_n, v_out, BLOCK, |b, pi, v| {
        let s0 = b * BLOCK;
        let s1 = s0 + v.len();
        match v_next {
            Some(vn) => dynamics.expected_next(vn, s0..s1, pi),
            None => pi.fill(0.0),
        }
        for (i, (row, vs)) in pi.chunks_exact_mut(a_n).zip(v.iter_mut()).enumerate() {
            let s = s0 + i;
            match reward.support {
                Support::State => {
                    let r = reward.values[s];
                    for q in row.iter_mut() {
                        *q = r + gamma * *q;
                    }
                }
                Support::StateAction => {
                    let r = &reward.values[s * a_n..(s + 1) * a_n];
                    for (q, &r) in row.iter_mut().zip(r) {
                        *q = r + gamma * *q;
                    }
                }
            }
            *vs = softmax_in_place(row);
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
