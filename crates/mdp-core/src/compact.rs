//! [`CompactTransition`]: the transition in 8 bytes per stored entry
//! (`u32` successor, `f32` probability) and `u32` row pointers, for the
//! memory-bound passes at the paper's scale.

use crate::error::{MdpError, Result};
use crate::kernels;
use crate::transition::Transition;

/// A [`Transition`] with its probabilities rounded to `f32` and its row
/// pointers narrowed to `u32`: 8 instead of 12 bytes per stored entry and
/// 4 instead of 8 per row, so a sweep over the model moves about 36 % fewer
/// bytes (422 -> 271 MB at the paper's scale, measured). The backup and the push widen
/// every probability to `f64` before any arithmetic, so values, policies and
/// visitations stay `f64`; only `P` itself is perturbed.
///
/// What rounding costs: each probability moves by at most `2^-24` of itself
/// (6e-8 relative), so a row sums to one within about `1e-7` instead of the
/// `1e-9` a [`Transition`] guarantees ([`CompactTransition::max_row_error`]
/// reports the worst row), and a horizon-`h` forward pass conserves mass to
/// about `h * 1e-7`. A probability below the smallest `f32` (1.4e-45) becomes
/// zero. Use it where that is below the precision of the model's own
/// estimates; the reference path is [`Transition`].
///
/// It is built from a validated [`Transition`] and not serialised (save the
/// transition instead; building takes one pass over it).
///
/// ```
/// use mdp_core::{CompactTransition, Dynamics, TransitionBuilder};
///
/// let mut b = TransitionBuilder::new(2, 1);
/// b.add(0, 0, 0, 0.3)?.add(0, 0, 1, 0.7)?.add(1, 0, 1, 1.0)?;
/// let t = b.build()?;
/// let c = CompactTransition::from_transition(&t)?;
/// let mut pv = [0.0; 2];
/// c.expected_next(&[1.0, 2.0], 0..2, &mut pv);
/// assert!((pv[0] - 1.7).abs() < 1e-7 && pv[1] == 2.0);
/// assert!(c.max_row_error() < 1e-7);
/// # Ok::<(), mdp_core::MdpError>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct CompactTransition {
    n_states: usize,
    n_actions: usize,
    indptr: Vec<u32>,
    indices: Vec<u32>,
    values: Vec<f32>,
    max_row_error: f64,
}

impl CompactTransition {
    /// The compact form of `t`.
    ///
    /// # Errors
    /// [`MdpError::TooManyEntries`] if `t` stores more than `u32::MAX`
    /// entries (about 34 GB as a [`Transition`]).
    pub fn from_transition(t: &Transition) -> Result<Self> {
        use rayon::prelude::*;
        let indptr = narrow_indptr(t.indptr())?;
        let values: Vec<f32> = t.values().par_iter().map(|&p| p as f32).collect();
        let a_n = t.n_actions();
        let max_row_error = (0..t.n_states() * a_n)
            .into_par_iter()
            .with_min_len(4096)
            .map(|row| {
                let (lo, hi) = (indptr[row] as usize, indptr[row + 1] as usize);
                let sum: f64 = values[lo..hi].iter().map(|&p| f64::from(p)).sum();
                (sum - 1.0).abs()
            })
            .reduce(|| 0.0, f64::max);
        Ok(CompactTransition {
            n_states: t.n_states(),
            n_actions: a_n,
            indptr,
            indices: t.indices().to_vec(),
            values,
            max_row_error,
        })
    }

    /// Number of stored non-zeros.
    pub fn nnz(&self) -> usize {
        self.indices.len()
    }

    /// The successors and rounded probabilities of `P(. | s, a)`.
    ///
    /// # Panics
    /// If `s` or `a` is out of range (a caller bug).
    #[track_caller]
    pub fn row(&self, s: usize, a: usize) -> (&[u32], &[f32]) {
        assert!(
            s < self.n_states && a < self.n_actions,
            "row ({s}, {a}) out of range"
        );
        let r = s * self.n_actions + a;
        let range = self.indptr[r] as usize..self.indptr[r + 1] as usize;
        (&self.indices[range.clone()], &self.values[range])
    }

    /// The largest `|sum_s' P(s'|s,a) - 1|` over rows after rounding.
    pub fn max_row_error(&self) -> f64 {
        self.max_row_error
    }

    /// Bytes held by the three arrays.
    pub fn memory_bytes(&self) -> usize {
        self.indptr.len() * 4 + self.indices.len() * 4 + self.values.len() * 4
    }
}

/// `indptr` as `u32`, if its last entry (the number of entries) fits.
fn narrow_indptr(indptr: &[usize]) -> Result<Vec<u32>> {
    let nnz = indptr.last().copied().unwrap_or(0);
    if u32::try_from(nnz).is_err() {
        return Err(MdpError::TooManyEntries {
            nnz,
            limit: u32::MAX as usize,
        });
    }
    // The pointers are non-decreasing (validated), so all fit.
    Ok(indptr.iter().map(|&p| p as u32).collect())
}

kernels::csr_dynamics!(CompactTransition);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn too_many_entries_is_an_error() {
        let limit = u32::MAX as usize;
        assert!(narrow_indptr(&[0, limit]).is_ok());
        let err = narrow_indptr(&[0, 5, limit + 1]).unwrap_err();
        assert!(matches!(err, MdpError::TooManyEntries { nnz, .. } if nnz == limit + 1));
        assert!(err.to_string().contains("4294967296"), "{err}");
    }
}
