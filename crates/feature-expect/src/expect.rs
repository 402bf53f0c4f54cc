//! Feature expectations `mu = sum_{s,a} D(s, a) phi(s, a)` and policy values
//! `V = w . mu`.

use mdp_core::{checked_len, try_zeros, Features, Par, Support};
use rayon::prelude::*;

use crate::error::{ExpectError, Result};
use crate::forward::{Granularity, Occupancy};

/// Number of partial sums (fixed, so the summation order never depends on
/// the thread count).
const PARTS: usize = 16;

/// The model feature expectations of eq. (6), one vector of length `K` per
/// start distribution of `occ`: `mu_m = sum_{s,a} D_m(s, a) phi(s, a)`.
///
/// Rows are split into a fixed number of ranges whose partial sums are added
/// in range order, so the result is the same for any thread count.
///
/// ```
/// use feature_expect::{feature_expectations, ForwardPass};
/// use mdp_core::{Features, Par, Reward, StartDistribution, Support, TransitionBuilder};
/// use soft_planner::{PlanSpec, SoftPlanner};
///
/// // Two states; the only action moves 0 -> 1 and keeps 1. From state 0
/// // over h = 3 steps the agent is in state 1 at steps 2 and 3.
/// let mut b = TransitionBuilder::new(2, 1);
/// b.add(0, 0, 1, 1.0)?.add(1, 0, 1, 1.0)?;
/// let t = b.build()?;
/// let phi = Features::sparse_binary_from_rows(Support::State, 1, &[vec![], vec![0u32]])?;
/// let pi = SoftPlanner::new(PlanSpec::time_indexed(3), Par::Seq)
///     .plan(&t, &Reward::per_state(vec![0.0, 0.0]))?;
/// let start = StartDistribution::from_states(&[0], 2)?;
/// let occ = ForwardPass::new(Par::Seq).occupancy(&t, &pi, &[&start], 1.0)?;
/// assert_eq!(feature_expectations(&occ, &phi, Par::Seq)?, vec![vec![2.0]]);
/// // Discounted by 0.5: 0.5 + 0.25.
/// let occ = ForwardPass::new(Par::Seq).occupancy(&t, &pi, &[&start], 0.5)?;
/// assert_eq!(feature_expectations(&occ, &phi, Par::Seq)?, vec![vec![0.75]]);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
/// [`mdp_core::MdpError::FeatureRows`] if `features` does not fit the model of `occ`.
pub fn feature_expectations(
    occ: &Occupancy,
    features: &Features,
    par: Par,
) -> Result<Vec<Vec<f64>>> {
    let (s_n, a_n, m_n) = (occ.n_states(), occ.n_actions(), occ.n_dists());
    features.check_model(s_n, a_n)?;
    let per_state = occ.granularity() == Granularity::State;
    if per_state && features.support() == Support::StateAction {
        return Err(ExpectError::NeedsActions);
    }
    let k_n = features.n_features();
    let d = occ.as_slice();
    let per = s_n.div_ceil(PARTS).max(1);
    // One block of partial sums per non-empty part (a model of fewer than
    // `PARTS` states has fewer; an empty part's sums would be zeros, which
    // change no bit of the total), allocated at once and checked (a feature
    // count too large for memory is an error, not an abort).
    let parts = s_n.div_ceil(per);
    let block = checked_len("the feature expectations", &[k_n, m_n])?;
    let mut partials = try_zeros(
        checked_len("the feature expectations' partial sums", &[parts, block])?,
        "the feature expectations' partial sums",
    )?;
    let part = |(p, acc): (usize, &mut [f64])| {
        let (s0, s1) = ((p * per).min(s_n), ((p + 1) * per).min(s_n));
        match features.support() {
            Support::State if per_state => {
                features.accumulate_interleaved(s0..s1, &d[s0 * m_n..s1 * m_n], m_n, acc);
            }
            Support::State => {
                let mut w = vec![0.0; m_n];
                for s in s0..s1 {
                    w.fill(0.0);
                    for a in 0..a_n {
                        let row = &d[(s * a_n + a) * m_n..(s * a_n + a + 1) * m_n];
                        for (x, &y) in w.iter_mut().zip(row) {
                            *x += y;
                        }
                    }
                    features.accumulate_interleaved(s..s + 1, &w, m_n, acc);
                }
            }
            Support::StateAction => {
                let (r0, r1) = (s0 * a_n, s1 * a_n);
                features.accumulate_interleaved(r0..r1, &d[r0 * m_n..r1 * m_n], m_n, acc);
            }
        }
    };
    if block > 0 {
        match par {
            Par::Seq => partials.chunks_mut(block).enumerate().for_each(part),
            Par::Rayon => partials.par_chunks_mut(block).enumerate().for_each(part),
        }
    }
    let mut mu = vec![vec![0.0; k_n]; m_n];
    for p in partials.chunks(block.max(1)) {
        for k in 0..k_n {
            for m in 0..m_n {
                mu[m][k] += p[k * m_n + m];
            }
        }
    }
    Ok(mu)
}

/// The value of a policy under reward weights `w`: `V = w . mu` (eq. 4).
///
/// # Panics
/// If the lengths differ (a caller bug).
#[track_caller]
pub fn value(w: &[f64], mu: &[f64]) -> f64 {
    assert_eq!(
        w.len(),
        mu.len(),
        "weights and expectations differ in length"
    );
    w.iter().zip(mu).map(|(a, b)| a * b).sum()
}
