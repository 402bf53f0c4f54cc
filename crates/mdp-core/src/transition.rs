//! The sparse transition model `P(s' | s, a)` in CSR form.
//!
//! Rows are state-action pairs numbered `s * A + a`; columns are successor
//! states. For a model with `S = 2`, `A = 2`,
//!
//! ```text
//! row (s,a)   P(.|s,a)        indptr   indices   values
//! 0  (0,0)    [1.0, 0.0]      0        [0]       [1.0]
//! 1  (0,1)    [0.2, 0.8]      1        [0, 1]    [0.2, 0.8]
//! 2  (1,0)    [0.0, 1.0]      3        [1]       [1.0]
//! 3  (1,1)    [0.5, 0.5]      4        [0, 1]    [0.5, 0.5]
//!                             6
//! ```
//!
//! Column indices are `u32` (enough for 4e9 states), row pointers `usize`.
//! Every row must be a probability distribution: entries finite and
//! non-negative, summing to one within [`ROW_SUM_TOLERANCE`], successors
//! strictly increasing. There is no implicit terminal state: an absorbing
//! state is a row with a single self-loop of probability one.

use crate::error::{MdpError, Result};
use crate::kernels;

/// Largest allowed deviation of a transition row sum from one.
pub const ROW_SUM_TOLERANCE: f64 = 1e-9;

/// A validated sparse transition model with rows `s * A + a`.
///
/// For `S = 2`, `A = 2`:
///
/// ```text
/// row (s,a)   P(.|s,a)        indptr   indices   values
/// 0  (0,0)    [1.0, 0.0]      0        [0]       [1.0]
/// 1  (0,1)    [0.2, 0.8]      1        [0, 1]    [0.2, 0.8]
/// 2  (1,0)    [0.0, 1.0]      3        [1]       [1.0]
/// 3  (1,1)    [0.5, 0.5]      4        [0, 1]    [0.5, 0.5]
///                             6
/// ```
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Transition {
    n_states: usize,
    n_actions: usize,
    indptr: Vec<usize>,
    indices: Vec<u32>,
    values: Vec<f64>,
}

/// The raw, unvalidated parts of a [`Transition`]; deserialisation goes
/// through this so that a loaded model is validated like a constructed one.
#[cfg(feature = "serde")]
#[derive(serde::Deserialize)]
pub(crate) struct RawTransition {
    n_states: usize,
    n_actions: usize,
    indptr: Vec<usize>,
    indices: Vec<u32>,
    values: Vec<f64>,
}

#[cfg(feature = "serde")]
impl RawTransition {
    pub(crate) fn validate(self) -> Result<Transition> {
        Transition::from_csr(
            self.n_states,
            self.n_actions,
            self.indptr,
            self.indices,
            self.values,
        )
    }
}

#[cfg(feature = "serde")]
impl<'de> serde::Deserialize<'de> for Transition {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        <RawTransition as serde::Deserialize>::deserialize(d)?
            .validate()
            .map_err(serde::de::Error::custom)
    }
}

impl Transition {
    /// Builds a model from CSR arrays of shape `(S * A, S)`, validating every
    /// row.
    ///
    /// ```
    /// use mdp_core::{MdpError, Transition};
    ///
    /// // S = 2, A = 1: state 0 moves to 1 with probability 0.7, 1 is absorbing.
    /// let t = Transition::from_csr(2, 1, vec![0, 2, 3], vec![0, 1, 1], vec![0.3, 0.7, 1.0])?;
    /// assert_eq!(t.prob(0, 0, 1), 0.7);
    /// // A row that sums to 0.9 is refused, naming its state and action.
    /// let e = Transition::from_csr(2, 1, vec![0, 2, 3], vec![0, 1, 1], vec![0.2, 0.7, 1.0]);
    /// assert!(matches!(e, Err(MdpError::RowNotStochastic { state: 0, action: 0, .. })));
    /// # Ok::<(), MdpError>(())
    /// ```
    ///
    /// # Errors
    /// A typed [`MdpError`] naming the first problem found: wrong lengths,
    /// a non-monotone `indptr`, a successor out of range or unsorted, a
    /// negative or non-finite probability, or a row whose sum is not one
    /// ([`MdpError::RowNotStochastic`]).
    pub fn from_csr(
        n_states: usize,
        n_actions: usize,
        indptr: Vec<usize>,
        indices: Vec<u32>,
        values: Vec<f64>,
    ) -> Result<Self> {
        if n_states == 0 || n_actions == 0 {
            return Err(MdpError::EmptyModel {
                n_states,
                n_actions,
            });
        }
        let limit = u32::MAX as usize + 1;
        if n_states > limit {
            return Err(MdpError::TooManyStates { n_states, limit });
        }
        let n_rows = n_states
            .checked_mul(n_actions)
            .ok_or(MdpError::TooManyStates { n_states, limit })?;
        if indptr.len() != n_rows + 1 {
            return Err(MdpError::IndptrLength {
                expected: n_rows + 1,
                found: indptr.len(),
            });
        }
        if indptr[0] != 0 {
            return Err(MdpError::IndptrStart { found: indptr[0] });
        }
        if indices.len() != values.len() {
            return Err(MdpError::IndicesValuesLength {
                indices: indices.len(),
                values: values.len(),
            });
        }
        for row in 0..n_rows {
            if indptr[row] > indptr[row + 1] {
                return Err(MdpError::IndptrNotMonotone {
                    row,
                    start: indptr[row],
                    end: indptr[row + 1],
                });
            }
        }
        if indptr[n_rows] != indices.len() {
            return Err(MdpError::IndptrEnd {
                last: indptr[n_rows],
                nnz: indices.len(),
            });
        }
        let t = Transition {
            n_states,
            n_actions,
            indptr,
            indices,
            values,
        };
        t.check_rows()?;
        Ok(t)
    }

    fn check_rows(&self) -> Result<()> {
        use rayon::prelude::*;
        // Rows are checked in parallel, and the error of the lowest row wins,
        // so the reported problem does not depend on the thread count.
        let n_rows = self.n_states * self.n_actions;
        let first_bad = (0..n_rows)
            .into_par_iter()
            .with_min_len(4096)
            .find_first(|&row| self.check_row(row).is_err());
        match first_bad {
            Some(row) => self.check_row(row),
            None => Ok(()),
        }
    }

    fn check_row(&self, row: usize) -> Result<()> {
        let (state, action) = (row / self.n_actions, row % self.n_actions);
        let range = self.indptr[row]..self.indptr[row + 1];
        let idx = &self.indices[range.clone()];
        let val = &self.values[range];
        let mut sum = 0.0;
        for (pos, (&j, &p)) in idx.iter().zip(val).enumerate() {
            if j as usize >= self.n_states {
                return Err(MdpError::SuccessorOutOfRange {
                    state,
                    action,
                    successor: j as u64,
                    n_states: self.n_states,
                });
            }
            if pos > 0 && idx[pos - 1] >= j {
                return Err(MdpError::SuccessorsNotSorted {
                    state,
                    action,
                    position: pos,
                    previous: idx[pos - 1],
                    next: j,
                });
            }
            if !p.is_finite() || p < 0.0 {
                return Err(MdpError::BadProbability {
                    state,
                    action,
                    successor: j as usize,
                    value: p,
                });
            }
            sum += p;
        }
        if (sum - 1.0).abs() > ROW_SUM_TOLERANCE {
            return Err(MdpError::RowNotStochastic {
                state,
                action,
                sum,
                tolerance: ROW_SUM_TOLERANCE,
            });
        }
        Ok(())
    }

    /// Number of states `S`.
    pub fn n_states(&self) -> usize {
        self.n_states
    }

    /// Number of actions `A`.
    pub fn n_actions(&self) -> usize {
        self.n_actions
    }

    /// Number of stored non-zeros.
    pub fn nnz(&self) -> usize {
        self.indices.len()
    }

    /// The successors and probabilities of `P(. | s, a)`.
    ///
    /// # Panics
    /// If `s` or `a` is out of range (a caller bug).
    #[track_caller]
    pub fn row(&self, s: usize, a: usize) -> (&[u32], &[f64]) {
        assert!(
            s < self.n_states && a < self.n_actions,
            "row ({s}, {a}) out of range"
        );
        let r = s * self.n_actions + a;
        let range = self.indptr[r]..self.indptr[r + 1];
        (&self.indices[range.clone()], &self.values[range])
    }

    /// `P(s' | s, a)` (zero where not stored), or `None` if `s`, `a` or
    /// `s'` is out of range.
    pub fn try_prob(&self, s: usize, a: usize, s_next: usize) -> Option<f64> {
        (s < self.n_states && a < self.n_actions && s_next < self.n_states)
            .then(|| self.prob(s, a, s_next))
    }

    /// `P(s' | s, a)` (zero where not stored), by binary search in the row.
    ///
    /// # Panics
    /// If `s` or `a` is out of range, naming them ([`Transition::try_prob`]
    /// returns `None` instead); an `s'` out of range has probability zero.
    #[track_caller]
    pub fn prob(&self, s: usize, a: usize, s_next: usize) -> f64 {
        let (idx, val) = self.row(s, a);
        // A successor past u32 is past every stored one (not wrapped onto one).
        let Ok(s_next) = u32::try_from(s_next) else {
            return 0.0;
        };
        match idx.binary_search(&s_next) {
            Ok(k) => val[k],
            Err(_) => 0.0,
        }
    }

    /// The row pointer, of length `S * A + 1`.
    pub fn indptr(&self) -> &[usize] {
        &self.indptr
    }

    /// The successor indices.
    pub fn indices(&self) -> &[u32] {
        &self.indices
    }

    /// The probabilities.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// The three CSR arrays at once, `(indptr, indices, values)`: row
    /// `s*A + a` holds successors `indices[indptr[r]..indptr[r + 1]]` with
    /// probabilities `values[..]` of the same range.
    pub fn csr(&self) -> (&[usize], &[u32], &[f64]) {
        (&self.indptr, &self.indices, &self.values)
    }

    /// A zero-copy `sprs` view of shape `(S * A, S)` (the `sprs` feature).
    #[cfg(feature = "sprs")]
    pub fn as_sprs(&self) -> sprs::CsMatViewI<'_, f64, u32, usize> {
        // The arrays were validated on construction (sorted, in range), so
        // the checked constructor cannot fail; it is used anyway rather than
        // an unchecked one.
        sprs::CsMatViewI::try_new(
            (self.n_states * self.n_actions, self.n_states),
            &self.indptr[..],
            &self.indices[..],
            &self.values[..],
        )
        .expect("validated CSR is a valid sprs matrix")
    }

    /// Bytes held by the three CSR arrays.
    pub fn memory_bytes(&self) -> usize {
        self.indptr.len() * std::mem::size_of::<usize>()
            + self.indices.len() * std::mem::size_of::<u32>()
            + self.values.len() * std::mem::size_of::<f64>()
    }

    /// Consumes the model and returns `(n_states, n_actions, indptr, indices, values)`.
    pub fn into_parts(self) -> (usize, usize, Vec<usize>, Vec<u32>, Vec<f64>) {
        (
            self.n_states,
            self.n_actions,
            self.indptr,
            self.indices,
            self.values,
        )
    }
}

kernels::csr_dynamics!(Transition);

/// Builds a [`Transition`] from `(s, a, s', p)` entries in any order; repeated
/// entries for the same `(s, a, s')` are added.
#[derive(Clone, Debug)]
pub struct TransitionBuilder {
    n_states: usize,
    n_actions: usize,
    entries: Vec<(u64, u32, f64)>,
}

impl TransitionBuilder {
    /// An empty builder for `n_states` states and `n_actions` actions.
    pub fn new(n_states: usize, n_actions: usize) -> Self {
        TransitionBuilder {
            n_states,
            n_actions,
            entries: Vec::new(),
        }
    }

    /// Reserves room for `n` more entries.
    pub fn reserve(&mut self, n: usize) {
        self.entries.reserve(n);
    }

    /// Adds probability `p` to `P(s_next | s, a)`.
    ///
    /// # Errors
    /// [`MdpError::StateOutOfRange`] or [`MdpError::ActionOutOfRange`].
    pub fn add(&mut self, s: usize, a: usize, s_next: usize, p: f64) -> Result<&mut Self> {
        for (what, st) in [("transition source", s), ("transition successor", s_next)] {
            if st >= self.n_states {
                return Err(MdpError::StateOutOfRange {
                    context: what.to_string(),
                    state: st as u64,
                    n_states: self.n_states,
                });
            }
        }
        if a >= self.n_actions {
            return Err(MdpError::ActionOutOfRange {
                context: "transition".to_string(),
                action: a as u64,
                n_actions: self.n_actions,
            });
        }
        let row = (s * self.n_actions + a) as u64;
        self.entries.push((row, s_next as u32, p));
        Ok(self)
    }

    /// Sorts, merges repeats and validates.
    ///
    /// # Errors
    /// As [`Transition::from_csr`].
    pub fn build(mut self) -> Result<Transition> {
        if self.n_states == 0 || self.n_actions == 0 {
            return Err(MdpError::EmptyModel {
                n_states: self.n_states,
                n_actions: self.n_actions,
            });
        }
        self.entries.sort_unstable_by_key(|&(r, j, _)| (r, j));
        let n_rows = self.n_states * self.n_actions;
        let mut indptr = vec![0usize; n_rows + 1];
        let mut indices = Vec::with_capacity(self.entries.len());
        let mut values: Vec<f64> = Vec::with_capacity(self.entries.len());
        let mut last: Option<(u64, u32)> = None;
        for &(r, j, p) in &self.entries {
            if last == Some((r, j)) {
                *values.last_mut().expect("a previous entry exists") += p;
                continue;
            }
            indptr[r as usize + 1] += 1;
            indices.push(j);
            values.push(p);
            last = Some((r, j));
        }
        for r in 0..n_rows {
            indptr[r + 1] += indptr[r];
        }
        Transition::from_csr(self.n_states, self.n_actions, indptr, indices, values)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Dynamics;

    fn two_state() -> Transition {
        Transition::from_csr(
            2,
            2,
            vec![0, 1, 3, 4, 6],
            vec![0, 0, 1, 1, 0, 1],
            vec![1.0, 0.2, 0.8, 1.0, 0.5, 0.5],
        )
        .unwrap()
    }

    #[test]
    fn module_example_is_valid_and_readable() {
        let t = two_state();
        assert_eq!(t.nnz(), 6);
        assert_eq!(t.prob(0, 1, 1), 0.8);
        assert_eq!(t.prob(1, 0, 0), 0.0);
        assert_eq!(t.prob(0, 1, 1 << 32), 0.0, "no wrap onto successor 0");
        assert_eq!(t.try_prob(0, 1, 1), Some(0.8));
        assert_eq!(t.try_prob(2, 0, 0), None);
        assert_eq!(t.try_prob(0, 2, 0), None);
        assert_eq!(t.try_prob(0, 0, 2), None);
        #[cfg(feature = "sprs")]
        {
            let m = t.as_sprs();
            assert_eq!(m.shape(), (4, 2));
            assert_eq!(m.get(3, 0), Some(&0.5));
        }
    }

    #[test]
    fn builder_merges_repeats_and_matches_csr() {
        let mut b = TransitionBuilder::new(2, 2);
        b.add(0, 0, 0, 1.0).unwrap();
        b.add(0, 1, 1, 0.5).unwrap();
        b.add(0, 1, 0, 0.2).unwrap();
        b.add(0, 1, 1, 0.3).unwrap();
        b.add(1, 0, 1, 1.0).unwrap();
        b.add(1, 1, 1, 0.5).unwrap().add(1, 1, 0, 0.5).unwrap();
        assert_eq!(b.build().unwrap(), two_state());
    }

    #[test]
    fn expected_next_and_push_are_adjoint() {
        // <P v, m> = <v, P^T m> for any v and m: the two operators are
        // transposes of each other.
        let t = two_state();
        let v = [3.0, -2.0];
        let m = [0.1, 0.7, 0.15, 0.05];
        let mut pv = [0.0; 4];
        t.expected_next(&v, 0..2, &mut pv);
        let mut ptm = [0.0; 2];
        t.push(0..2, &m, 1, &mut ptm);
        let lhs: f64 = pv.iter().zip(&m).map(|(a, b)| a * b).sum();
        let rhs: f64 = ptm.iter().zip(&v).map(|(a, b)| a * b).sum();
        assert!((lhs - rhs).abs() < 1e-12);
        // Hand values: P v for row (0,1) = 0.2*3 + 0.8*(-2) = -1.0.
        assert!((pv[1] + 1.0).abs() < 1e-15);
    }
}
