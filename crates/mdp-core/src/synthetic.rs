//! Seeded random models for tests and benchmarks, built straight into CSR
//! (no dense intermediate), so a model of the paper's size (837,808 states x
//! 9 actions) takes seconds.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::error::Result;
use crate::factored::FactoredTransition;
use crate::features::{Features, Support};
use crate::model::Mdp;
use crate::transition::{Transition, TransitionBuilder};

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

/// Parameters of a random factored model shaped like the social-navigation
/// domain: a robot on a grid with 8 moves and stop, times a person on a grid
/// with a mode (walking in one of 8 headings, or standing), with sparse
/// binary state-action features.
///
/// - Controlled factor, cells `c = x * ny + y`, 9 actions: move `a < 8`
///   heads `a * 45` degrees (0 = +x, counter-clockwise); its nominal cell
///   `(x + round(cos), y + round(sin))` (clamped to the grid) gets most of the
///   mass and 2 or 3 of {the two neighbouring headings' cells, staying,
///   overshooting by a cell} the rest, so 3-4 successors (fewer where
///   clamping merges them at a wall). Stop (`a = 8`) stays, 1 successor.
/// - Passive factor, states `p = (x * ny + y) * modes + m`: modes
///   `m < modes / 2` walk with heading `m % 8`, their nominal cell one step
///   ahead (clamped) plus 0-5 random neighbours of it, 1-6 successors in the
///   same mode; the other modes stand still (1 successor).
/// - Features: `n_features` binary features per state-action row, between
///   `active.0` and `active.1` of them active, drawn uniformly.
///
/// The same parameters give the same model on every machine and thread
/// count (feature rows are drawn in blocks, each from its own seeded stream).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SyntheticFactored {
    /// Controlled grid `(nx, ny)`.
    pub grid: (usize, usize),
    /// Passive space `(nx, ny, modes)`.
    pub passive: (usize, usize, usize),
    /// Number of features.
    pub n_features: usize,
    /// Fewest and most active features per state-action row (inclusive).
    pub active: (usize, usize),
    /// Seed.
    pub seed: u64,
}

/// Actions of the factored synthetic model: 8 moves and stop.
const FACTORED_ACTIONS: usize = 9;

impl SyntheticFactored {
    /// The navigation domain's size: a 15 x 15 robot grid times a
    /// 15 x 15 x 16 person space (810,000 states, 9 actions), 1401 features
    /// with 6-10 active per state-action pair.
    pub fn navigation_scale(seed: u64) -> Self {
        SyntheticFactored {
            grid: (15, 15),
            passive: (15, 15, 16),
            n_features: 1401,
            active: (6, 10),
            seed,
        }
    }

    /// A small model: a 5 x 5 robot grid times a 5 x 5 x 2 person space
    /// (1,250 states), 12 features with 2-4 active.
    pub fn small(seed: u64) -> Self {
        SyntheticFactored {
            grid: (5, 5),
            passive: (5, 5, 2),
            n_features: 12,
            active: (2, 4),
            seed,
        }
    }

    /// Builds the model and its features.
    ///
    /// # Errors
    /// As [`FactoredTransition::new`] and [`Features::sparse_binary`] (for
    /// example an empty grid).
    pub fn build(&self) -> Result<(FactoredTransition, Features)> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let (nx, ny) = self.grid;
        let cell = |x: i64, y: i64| -> usize {
            let x = x.clamp(0, nx as i64 - 1) as usize;
            let y = y.clamp(0, ny as i64 - 1) as usize;
            x * ny + y
        };
        const DIR: [(i64, i64); 8] = [
            (1, 0),
            (1, 1),
            (0, 1),
            (-1, 1),
            (-1, 0),
            (-1, -1),
            (0, -1),
            (1, -1),
        ];
        let n_c = nx * ny;
        let mut c = TransitionBuilder::new(n_c, FACTORED_ACTIONS);
        for x in 0..nx as i64 {
            for y in 0..ny as i64 {
                let from = cell(x, y);
                c.add(from, 8, from, 1.0)?;
                for (a, &(dx, dy)) in DIR.iter().enumerate() {
                    let (lx, ly) = DIR[(a + 1) % 8];
                    let (rx, ry) = DIR[(a + 7) % 8];
                    let mut others = [
                        cell(x + lx, y + ly),
                        cell(x + rx, y + ry),
                        from,
                        cell(x + 2 * dx, y + 2 * dy),
                    ];
                    shuffle(&mut rng, &mut others);
                    let k = rng.random_range(2..=3);
                    let mut row = vec![(cell(x + dx, y + dy), rng.random_range(3.0..6.0))];
                    row.extend(others[..k].iter().map(|&o| (o, rng.random_range(0.1..1.0))));
                    add_normalised(&mut c, from, a, &row)?;
                }
            }
        }
        let (px, py, modes) = self.passive;
        let pcell = |x: i64, y: i64| -> (usize, usize) {
            (
                x.clamp(0, px as i64 - 1) as usize,
                y.clamp(0, py as i64 - 1) as usize,
            )
        };
        let pstate = |(x, y): (usize, usize), m: usize| (x * py + y) * modes + m;
        let mut p = TransitionBuilder::new(px * py * modes, 1);
        for x in 0..px as i64 {
            for y in 0..py as i64 {
                for m in 0..modes {
                    let from = pstate(pcell(x, y), m);
                    if m >= modes / 2 {
                        p.add(from, 0, from, 1.0)?;
                        continue;
                    }
                    let (dx, dy) = DIR[m % 8];
                    let (nx, ny) = (x + dx, y + dy);
                    let mut around: Vec<usize> = DIR
                        .iter()
                        .map(|&(ex, ey)| pstate(pcell(nx + ex, ny + ey), m))
                        .collect();
                    shuffle(&mut rng, &mut around);
                    let k = rng.random_range(0..=5);
                    let mut row = vec![(pstate(pcell(nx, ny), m), rng.random_range(3.0..6.0))];
                    row.extend(around[..k].iter().map(|&o| (o, rng.random_range(0.1..1.0))));
                    add_normalised(&mut p, from, 0, &row)?;
                }
            }
        }
        let transition = FactoredTransition::new(c.build()?, p.build()?)?;

        let rows = transition.n_states() * FACTORED_ACTIONS;
        let (lo, hi) = (
            self.active.0.min(self.n_features),
            self.active.1.min(self.n_features),
        );
        let lo = lo.min(hi);
        let blocks: Vec<(Vec<usize>, Vec<u32>)> = (0..rows.div_ceil(BLOCK))
            .into_par_iter()
            .map(|b| {
                let mut rng = ChaCha8Rng::seed_from_u64(
                    !self.seed ^ (b as u64).wrapping_mul(0xD1B5_4A32_D192_ED03),
                );
                let n = BLOCK.min(rows - b * BLOCK);
                let mut lens = Vec::with_capacity(n);
                let mut idx = Vec::with_capacity(n * hi);
                let mut row = vec![0u32; hi];
                for _ in 0..n {
                    let k = rng.random_range(lo..=hi);
                    draw_distinct_sorted(&mut rng, self.n_features, &mut row[..k]);
                    idx.extend_from_slice(&row[..k]);
                    lens.push(k);
                }
                (lens, idx)
            })
            .collect();
        let mut indptr = Vec::with_capacity(rows + 1);
        indptr.push(0usize);
        let mut indices = Vec::with_capacity(blocks.iter().map(|b| b.1.len()).sum());
        for (lens, idx) in blocks {
            for k in lens {
                indptr.push(indptr.last().copied().unwrap_or(0) + k);
            }
            indices.extend_from_slice(&idx);
        }
        let features =
            Features::sparse_binary(Support::StateAction, self.n_features, indptr, indices)?;
        Ok((transition, features))
    }
}

/// Adds the row `(successor, weight)` normalised to sum one (repeated
/// successors, as clamping at a wall makes them, are merged by the builder).
fn add_normalised(
    b: &mut TransitionBuilder,
    s: usize,
    a: usize,
    row: &[(usize, f64)],
) -> Result<()> {
    let sum: f64 = row.iter().map(|r| r.1).sum();
    for &(j, w) in row {
        b.add(s, a, j, w / sum)?;
    }
    Ok(())
}

/// Fisher-Yates.
fn shuffle<T>(rng: &mut ChaCha8Rng, v: &mut [T]) {
    for i in (1..v.len()).rev() {
        let j = rng.random_range(0..=i);
        v.swap(i, j);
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
