//! Seeded random models for tests and benchmarks, built straight into CSR
//! (no dense intermediate), so a model of the paper's size (837,808 states x
//! 9 actions) takes seconds.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::error::Result;
use crate::features::{Features, Support};
use crate::model::Mdp;
use crate::transition::Transition;

/// Parameters of a random sparse MDP with sparse binary state features.
///
/// Each state-action row has `successors` distinct successors (clamped to
/// `S`) with probabilities proportional to uniform draws on `[0.05, 1]`;
/// each state has `active_features` distinct active features. Successors are
/// drawn uniformly from all states, or, with `successor_window = Some(w)`,
/// from the states `s - w ..= s + w` (clipped to the model): the locality of
/// structured models such as a navigation grid, where the successors of
/// neighbouring states are neighbours.
/// With `successors = 1` the model is deterministic. The same parameters give
/// the same model on every machine and thread count (rows are generated in
/// blocks, each from its own seeded ChaCha8 stream).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SyntheticMdp {
    /// Number of states.
    pub n_states: usize,
    /// Number of actions.
    pub n_actions: usize,
    /// Successors per state-action row.
    pub successors: usize,
    /// Number of features.
    pub n_features: usize,
    /// Active features per state (`<= n_features`).
    pub active_features: usize,
    /// If set, successors of `s` lie within `w` states of `s`.
    pub successor_window: Option<usize>,
    /// Whether features are dense (stored as a dense `S x K` array of 0/1);
    /// for small models and tests of the dense path.
    pub dense_features: bool,
    /// Seed.
    pub seed: u64,
}

const BLOCK: usize = 4096;

impl SyntheticMdp {
    /// The paper's scale: 837,808 states, 9 actions, 4 successors, 1401
    /// features with 8 active per state.
    pub fn paper_scale(seed: u64) -> Self {
        SyntheticMdp {
            n_states: 837_808,
            n_actions: 9,
            successors: 4,
            n_features: 1401,
            active_features: 8,
            successor_window: None,
            dense_features: false,
            seed,
        }
    }

    /// A small model.
    pub fn small(n_states: usize, n_actions: usize, n_features: usize, seed: u64) -> Self {
        SyntheticMdp {
            n_states,
            n_actions,
            successors: 3.min(n_states),
            n_features,
            active_features: 2.min(n_features),
            successor_window: None,
            dense_features: true,
            seed,
        }
    }

    /// Builds the model.
    ///
    /// # Errors
    /// As [`Transition::from_csr`] and [`Features`] constructors (for example
    /// zero states).
    pub fn build(&self) -> Result<Mdp> {
        let (s_n, a_n) = (self.n_states, self.n_actions);
        let window = self.successor_window.map(|w| w.min(s_n));
        let k = match window {
            Some(w) => self.successors.clamp(1, (2 * w + 1).min(s_n).max(1)),
            None => self.successors.clamp(1, s_n.max(1)),
        };
        let rows = s_n * a_n;
        let mut indices = vec![0u32; rows * k];
        let mut values = vec![0.0f64; rows * k];
        indices
            .par_chunks_mut(BLOCK * k)
            .zip(values.par_chunks_mut(BLOCK * k))
            .enumerate()
            .for_each(|(b, (idx, val))| {
                let mut rng = ChaCha8Rng::seed_from_u64(
                    self.seed ^ (b as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
                );
                for (r, (ri, rv)) in idx.chunks_mut(k).zip(val.chunks_mut(k)).enumerate() {
                    let s = (b * BLOCK + r) / a_n;
                    let (lo, hi) = match window {
                        Some(w) => (s.saturating_sub(w), (s + w + 1).min(s_n)),
                        None => (0, s_n),
                    };
                    fill_row(&mut rng, lo, hi, ri, rv);
                }
            });
        let indptr: Vec<usize> = (0..=rows).map(|r| r * k).collect();
        let transition = Transition::from_csr(s_n, a_n, indptr, indices, values)?;

        let f = self.active_features.min(self.n_features);
        let mut active = vec![0u32; s_n * f];
        active
            .par_chunks_mut((BLOCK * f).max(1))
            .enumerate()
            .for_each(|(b, chunk)| {
                let mut rng = ChaCha8Rng::seed_from_u64(
                    !self.seed ^ (b as u64).wrapping_mul(0xD1B5_4A32_D192_ED03),
                );
                for row in chunk.chunks_mut(f.max(1)) {
                    draw_distinct_sorted(&mut rng, self.n_features, row);
                }
            });
        let features = if self.dense_features {
            let mut dense = vec![0.0; s_n * self.n_features];
            for s in 0..s_n {
                for &j in &active[s * f..(s + 1) * f] {
                    dense[s * self.n_features + j as usize] = 1.0;
                }
            }
            Features::dense(Support::State, s_n, self.n_features, dense)?
        } else {
            let indptr = (0..=s_n).map(|s| s * f).collect();
            Features::sparse_binary(Support::State, self.n_features, indptr, active)?
        };
        Mdp::new(transition, features)
    }
}

fn fill_row(rng: &mut ChaCha8Rng, lo: usize, hi: usize, idx: &mut [u32], val: &mut [f64]) {
    draw_distinct_sorted(rng, hi - lo, idx);
    for j in idx.iter_mut() {
        *j += lo as u32;
    }
    let mut sum = 0.0;
    for v in val.iter_mut() {
        *v = rng.random_range(0.05..=1.0);
        sum += *v;
    }
    for v in val.iter_mut() {
        *v /= sum;
    }
}

/// Fills `out` with distinct values from `0..n`, sorted (rejection sampling;
/// `out.len()` is small).
fn draw_distinct_sorted(rng: &mut ChaCha8Rng, n: usize, out: &mut [u32]) {
    let mut filled = 0;
    while filled < out.len() {
        let x = rng.random_range(0..n) as u32;
        if !out[..filled].contains(&x) {
            out[filled] = x;
            filled += 1;
        }
    }
    out.sort_unstable();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windowed_successors_stay_in_the_window() {
        let spec = SyntheticMdp {
            successor_window: Some(3),
            ..SyntheticMdp::small(100, 2, 4, 5)
        };
        let m = spec.build().unwrap();
        for s in 0..100 {
            for a in 0..2 {
                let (idx, _) = m.transition().row(s, a);
                assert_eq!(idx.len(), 3);
                assert!(idx.iter().all(|&j| (j as i64 - s as i64).abs() <= 3));
            }
        }
    }

    #[test]
    fn same_seed_same_model_other_seed_other_model() {
        let a = SyntheticMdp::small(50, 3, 6, 7).build().unwrap();
        let b = SyntheticMdp::small(50, 3, 6, 7).build().unwrap();
        let c = SyntheticMdp::small(50, 3, 6, 8).build().unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
    }
}
