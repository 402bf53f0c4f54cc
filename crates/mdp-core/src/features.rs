//! Reward features `phi_k(s, a)` (eq. 2) and the linear reward `R = w . phi`.
//!
//! A [`Features`] map has a [`Support`] (one row per state, or one row per
//! state-action `s * A + a`) and one of two storages:
//! - dense: a row-major `rows x K` array of reals (small models), viewable as
//!   a `faer` matrix;
//! - sparse binary: for each row, the sorted list of features that are `1`
//!   (large models: a few active features per row, never an `S x K` array);
//! - sparse valued: the same with a real value per stored entry (a CSR
//!   matrix, for example `scipy.sparse.csr_matrix` features).

use crate::error::{MdpError, Result};

mod rows;

/// Which rows a feature map has.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Support {
    /// One row per state: `phi(s, a) = phi(s)` for every action.
    State,
    /// One row per state-action pair, numbered `s * A + a`.
    StateAction,
}

impl Support {
    /// Rows a model of `n_states x n_actions` needs.
    pub fn rows(self, n_states: usize, n_actions: usize) -> usize {
        match self {
            Support::State => n_states,
            Support::StateAction => n_states * n_actions,
        }
    }

    /// `"per-state"` or `"per-state-action"`.
    pub fn name(self) -> &'static str {
        match self {
            Support::State => "per-state",
            Support::StateAction => "per-state-action",
        }
    }
}

/// Feature storage.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
enum Storage {
    Dense {
        values: Vec<f64>,
    },
    SparseBinary {
        indptr: Vec<usize>,
        indices: Vec<u32>,
    },
    Sparse {
        indptr: Vec<usize>,
        indices: Vec<u32>,
        values: Vec<f64>,
    },
}

/// A validated feature map.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Features {
    support: Support,
    rows: usize,
    n_features: usize,
    storage: Storage,
}

/// The serialised layout of [`Features`], before validation.
#[cfg(feature = "serde")]
#[derive(serde::Deserialize)]
pub(crate) struct RawFeatureParts {
    support: Support,
    rows: usize,
    n_features: usize,
    storage: Storage,
}

#[cfg(feature = "serde")]
impl RawFeatureParts {
    pub(crate) fn validate(self) -> Result<Features> {
        let f = match self.storage {
            Storage::Dense { values } => {
                Features::dense(self.support, self.rows, self.n_features, values)
            }
            Storage::SparseBinary { indptr, indices } => {
                Features::sparse_binary(self.support, self.n_features, indptr, indices)
            }
            Storage::Sparse {
                indptr,
                indices,
                values,
            } => Features::sparse(self.support, self.n_features, indptr, indices, values),
        }?;
        if f.rows != self.rows {
            return Err(MdpError::Length {
                what: "feature rows (declared vs stored)",
                expected: self.rows,
                found: f.rows,
            });
        }
        Ok(f)
    }
}

#[cfg(feature = "serde")]
impl<'de> serde::Deserialize<'de> for Features {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        <RawFeatureParts as serde::Deserialize>::deserialize(d)?
            .validate()
            .map_err(serde::de::Error::custom)
    }
}

impl Features {
    /// A dense map from row-major values (`values[row * n_features + k]`).
    ///
    /// # Errors
    /// [`MdpError::FeatureStorage`] on a size mismatch,
    /// [`MdpError::BadFeatureValue`] on a NaN or infinity.
    pub fn dense(
        support: Support,
        rows: usize,
        n_features: usize,
        values: Vec<f64>,
    ) -> Result<Self> {
        let expected = rows.saturating_mul(n_features);
        if values.len() != expected {
            return Err(MdpError::FeatureStorage {
                rows,
                n_features,
                expected,
                found: values.len(),
            });
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(MdpError::BadFeatureValue {
                row: i / n_features,
                feature: i % n_features,
                value: values[i],
            });
        }
        Ok(Features {
            support,
            rows,
            n_features,
            storage: Storage::Dense { values },
        })
    }

    /// A sparse binary map: row `r` has the features `indices[indptr[r]..indptr[r+1]]`
    /// set to one (strictly increasing), all others zero.
    ///
    /// # Errors
    /// CSR structure errors as for transitions, [`MdpError::FeatureOutOfRange`]
    /// and [`MdpError::FeaturesNotSorted`].
    pub fn sparse_binary(
        support: Support,
        n_features: usize,
        indptr: Vec<usize>,
        indices: Vec<u32>,
    ) -> Result<Self> {
        if indptr.is_empty() {
            return Err(MdpError::IndptrLength {
                expected: 1,
                found: 0,
            });
        }
        let rows = indptr.len() - 1;
        if indptr[0] != 0 {
            return Err(MdpError::IndptrStart { found: indptr[0] });
        }
        for row in 0..rows {
            if indptr[row] > indptr[row + 1] {
                return Err(MdpError::IndptrNotMonotone {
                    row,
                    start: indptr[row],
                    end: indptr[row + 1],
                });
            }
        }
        if indptr[rows] != indices.len() {
            return Err(MdpError::IndptrEnd {
                last: indptr[rows],
                nnz: indices.len(),
            });
        }
        for row in 0..rows {
            let idx = &indices[indptr[row]..indptr[row + 1]];
            for (pos, &k) in idx.iter().enumerate() {
                if k as usize >= n_features {
                    return Err(MdpError::FeatureOutOfRange {
                        row,
                        feature: k as u64,
                        n_features,
                    });
                }
                if pos > 0 && idx[pos - 1] >= k {
                    return Err(MdpError::FeaturesNotSorted {
                        row,
                        position: pos,
                        previous: idx[pos - 1],
                        next: k,
                    });
                }
            }
        }
        Ok(Features {
            support,
            rows,
            n_features,
            storage: Storage::SparseBinary { indptr, indices },
        })
    }

    /// A sparse binary map from one list of active features per row (each
    /// list is sorted and de-duplicated here).
    ///
    /// # Errors
    /// [`MdpError::FeatureOutOfRange`].
    pub fn sparse_binary_from_rows<R: AsRef<[u32]>>(
        support: Support,
        n_features: usize,
        rows: &[R],
    ) -> Result<Self> {
        let mut indptr = Vec::with_capacity(rows.len() + 1);
        let mut indices = Vec::new();
        indptr.push(0);
        for r in rows {
            let mut v = r.as_ref().to_vec();
            v.sort_unstable();
            v.dedup();
            indices.extend_from_slice(&v);
            indptr.push(indices.len());
        }
        Features::sparse_binary(support, n_features, indptr, indices)
    }

    /// A sparse map with values: row `r` has `values[q]` at feature
    /// `indices[q]` for `q` in `indptr[r]..indptr[r+1]` (strictly increasing
    /// features), zero elsewhere. A map whose values are all one is stored as
    /// sparse binary.
    ///
    /// # Errors
    /// As [`Features::sparse_binary`], plus [`MdpError::IndicesValuesLength`]
    /// and [`MdpError::BadFeatureValue`] for a NaN or infinity.
    pub fn sparse(
        support: Support,
        n_features: usize,
        indptr: Vec<usize>,
        indices: Vec<u32>,
        values: Vec<f64>,
    ) -> Result<Self> {
        if indices.len() != values.len() {
            return Err(MdpError::IndicesValuesLength {
                indices: indices.len(),
                values: values.len(),
            });
        }
        let structure = Features::sparse_binary(support, n_features, indptr, indices)?;
        let Storage::SparseBinary { indptr, indices } = structure.storage else {
            unreachable!("sparse_binary builds sparse binary storage")
        };
        if let Some(q) = values.iter().position(|v| !v.is_finite()) {
            let row = indptr.partition_point(|&p| p <= q) - 1;
            return Err(MdpError::BadFeatureValue {
                row,
                feature: indices[q] as usize,
                value: values[q],
            });
        }
        let storage = if values.iter().all(|&v| v == 1.0) {
            Storage::SparseBinary { indptr, indices }
        } else {
            Storage::Sparse {
                indptr,
                indices,
                values,
            }
        };
        Ok(Features {
            support,
            rows: structure.rows,
            n_features,
            storage,
        })
    }

    /// The map of a model whose state `i` is state `states[i]` of this
    /// one (`n_actions` actions): each new row is a copy of the old row of
    /// that state (or state-action), in the same storage.
    ///
    /// # Errors
    /// [`MdpError::StateOutOfRange`] for a state this map has no row for.
    pub fn select_states(&self, states: &[u32], n_actions: usize) -> Result<Features> {
        let per = match self.support {
            Support::State => 1,
            Support::StateAction => n_actions,
        };
        let n_states = self.rows.checked_div(per).unwrap_or(0);
        if let Some(&s) = states.iter().find(|&&s| s as usize >= n_states) {
            return Err(MdpError::StateOutOfRange {
                context: "state selected from a feature map".into(),
                state: u64::from(s),
                n_states,
            });
        }
        let rows = states
            .iter()
            .flat_map(|&s| (s as usize * per)..(s as usize + 1) * per);
        let k = self.n_features;
        let pick_sparse = |indptr: &[usize], indices: &[u32], values: Option<&[f64]>| {
            let mut p = Vec::with_capacity(states.len() * per + 1);
            let mut i = Vec::new();
            let mut v = Vec::new();
            p.push(0);
            for r in rows.clone() {
                let span = indptr[r]..indptr[r + 1];
                i.extend_from_slice(&indices[span.clone()]);
                if let Some(values) = values {
                    v.extend_from_slice(&values[span]);
                }
                p.push(i.len());
            }
            (p, i, v)
        };
        let storage = match &self.storage {
            Storage::Dense { values } => Storage::Dense {
                values: rows
                    .clone()
                    .flat_map(|r| values[r * k..(r + 1) * k].iter().copied())
                    .collect(),
            },
            Storage::SparseBinary { indptr, indices } => {
                let (indptr, indices, _) = pick_sparse(indptr, indices, None);
                Storage::SparseBinary { indptr, indices }
            }
            Storage::Sparse {
                indptr,
                indices,
                values,
            } => {
                let (indptr, indices, values) = pick_sparse(indptr, indices, Some(values));
                Storage::Sparse {
                    indptr,
                    indices,
                    values,
                }
            }
        };
        Ok(Features {
            support: self.support,
            rows: states.len() * per,
            n_features: k,
            storage,
        })
    }

    /// Rows are states or state-actions.
    pub fn support(&self) -> Support {
        self.support
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of features `K`.
    pub fn n_features(&self) -> usize {
        self.n_features
    }

    /// Whether the storage is sparse (binary or valued).
    pub fn is_sparse(&self) -> bool {
        !matches!(self.storage, Storage::Dense { .. })
    }

    /// Checks that the map has the rows a model of `n_states x n_actions` needs.
    ///
    /// # Errors
    /// [`MdpError::FeatureRows`].
    pub fn check_model(&self, n_states: usize, n_actions: usize) -> Result<()> {
        let expected = self.support.rows(n_states, n_actions);
        if self.rows != expected {
            return Err(MdpError::FeatureRows {
                expected,
                found: self.rows,
                support: self.support.name(),
                n_states,
                n_actions,
            });
        }
        Ok(())
    }

    /// Checks a weight (or expectation) vector has `K` entries, all finite.
    ///
    /// # Errors
    /// [`MdpError::FeatureCount`] or [`MdpError::NotFinite`].
    pub fn check_weights(&self, what: &'static str, w: &[f64]) -> Result<()> {
        if w.len() != self.n_features {
            return Err(MdpError::FeatureCount {
                what,
                expected: self.n_features,
                found: w.len(),
            });
        }
        if let Some(i) = w.iter().position(|x| !x.is_finite()) {
            return Err(MdpError::NotFinite {
                what,
                index: i,
                value: w[i],
            });
        }
        Ok(())
    }

    /// Calls `f(k, phi_k(row))` for every non-zero feature of `row`.
    #[inline]
    pub fn for_each_in_row(&self, row: usize, mut f: impl FnMut(usize, f64)) {
        match &self.storage {
            Storage::Dense { values } => {
                let k_n = self.n_features;
                for (k, &x) in values[row * k_n..(row + 1) * k_n].iter().enumerate() {
                    if x != 0.0 {
                        f(k, x);
                    }
                }
            }
            Storage::SparseBinary { indptr, indices } => {
                for &k in &indices[indptr[row]..indptr[row + 1]] {
                    f(k as usize, 1.0);
                }
            }
            Storage::Sparse {
                indptr,
                indices,
                values,
            } => {
                for q in indptr[row]..indptr[row + 1] {
                    f(indices[q] as usize, values[q]);
                }
            }
        }
    }

    /// `phi(row) . w`.
    ///
    /// # Panics
    /// If `row` is out of range or `w.len() != K` (a caller bug).
    #[inline]
    #[track_caller]
    pub fn dot_row(&self, row: usize, w: &[f64]) -> f64 {
        assert_eq!(w.len(), self.n_features, "weight vector length");
        self.dot_row_fitted(row, w)
    }

    /// The reward of eq. (2): `R(row) = sum_k w_k phi_k(row)`, one entry per
    /// row (so per state for [`Support::State`]).
    ///
    /// # Panics
    /// If `w.len() != K` (a caller bug; check with [`Features::check_weights`]).
    #[track_caller]
    pub fn reward(&self, w: &[f64]) -> Reward {
        let mut values = vec![0.0; self.rows];
        self.reward_into(w, &mut values);
        Reward {
            support: self.support,
            values,
        }
    }

    /// Adds `sum_row weight[row] * phi(row)` to `out` (length `K`), in row
    /// order: the feature expectation of a visitation vector.
    #[track_caller]
    pub fn accumulate(&self, weight: &[f64], out: &mut [f64]) {
        assert_eq!(weight.len(), self.rows, "row weight length");
        assert_eq!(out.len(), self.n_features, "output length");
        self.accumulate_interleaved(0..self.rows, weight, 1, out);
    }

    /// The values of a dense map, row-major (`values[row * K + k]`), or
    /// `None` for a sparse one.
    pub fn dense_values(&self) -> Option<&[f64]> {
        match &self.storage {
            Storage::Dense { values } => Some(values),
            Storage::SparseBinary { .. } | Storage::Sparse { .. } => None,
        }
    }

    /// A `faer` view of a dense map (`rows x K`), or `None` for a sparse one
    /// (the `faer` feature).
    #[cfg(feature = "faer")]
    pub fn as_faer(&self) -> Option<faer::MatRef<'_, f64>> {
        self.dense_values()
            .map(|values| faer::MatRef::from_row_major_slice(values, self.rows, self.n_features))
    }

    /// The sparse structure `(indptr, indices)` (binary or valued), or
    /// `None` for a dense map.
    pub fn sparse_parts(&self) -> Option<(&[usize], &[u32])> {
        match &self.storage {
            Storage::SparseBinary { indptr, indices }
            | Storage::Sparse {
                indptr, indices, ..
            } => Some((indptr, indices)),
            Storage::Dense { .. } => None,
        }
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        match &self.storage {
            Storage::Dense { values } => values.len() * 8,
            Storage::SparseBinary { indptr, indices } => indptr.len() * 8 + indices.len() * 4,
            Storage::Sparse {
                indptr,
                indices,
                values,
            } => indptr.len() * 8 + indices.len() * 4 + values.len() * 8,
        }
    }
}

/// A reward vector `R = w . phi`, one entry per state or per state-action.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Reward {
    /// Whether `values` is indexed by state or by `s * A + a`.
    pub support: Support,
    /// The reward of each row.
    pub values: Vec<f64>,
}

impl Reward {
    /// A per-state reward.
    pub fn per_state(values: Vec<f64>) -> Self {
        Reward {
            support: Support::State,
            values,
        }
    }

    /// A per-state-action reward (`values[s * A + a]`).
    pub fn per_state_action(values: Vec<f64>) -> Self {
        Reward {
            support: Support::StateAction,
            values,
        }
    }

    /// `R(s, a)`.
    #[inline]
    pub fn get(&self, s: usize, a: usize, n_actions: usize) -> f64 {
        match self.support {
            Support::State => self.values[s],
            Support::StateAction => self.values[s * n_actions + a],
        }
    }

    /// Checks the length for a model and that every entry is finite.
    ///
    /// # Errors
    /// [`MdpError::Length`] or [`MdpError::NotFinite`].
    pub fn check_model(&self, n_states: usize, n_actions: usize) -> Result<()> {
        let expected = self.support.rows(n_states, n_actions);
        if self.values.len() != expected {
            return Err(MdpError::Length {
                what: "reward",
                expected,
                found: self.values.len(),
            });
        }
        if let Some(i) = self.values.iter().position(|x| !x.is_finite()) {
            return Err(MdpError::NotFinite {
                what: "reward",
                index: i,
                value: self.values[i],
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dense_and_sparse_give_the_same_reward_and_expectation() {
        let dense = Features::dense(
            Support::State,
            3,
            4,
            vec![1., 0., 1., 0., 0., 1., 0., 0., 1., 1., 0., 1.],
        )
        .unwrap();
        let sparse = Features::sparse_binary_from_rows(
            Support::State,
            4,
            &[vec![2u32, 0], vec![1], vec![3, 1, 0]],
        )
        .unwrap();
        let w = [0.5, -1.0, 2.0, 4.0];
        assert_eq!(dense.reward(&w), sparse.reward(&w));
        // Row 0: 0.5 + 2 = 2.5; row 1: -1; row 2: 0.5 - 1 + 4 = 3.5.
        assert_eq!(dense.reward(&w).values, vec![2.5, -1.0, 3.5]);
        let d = [0.2, 0.3, 0.5];
        let (mut a, mut b) = (vec![0.0; 4], vec![0.0; 4]);
        dense.accumulate(&d, &mut a);
        sparse.accumulate(&d, &mut b);
        assert_eq!(a, b);
        assert_eq!(a, vec![0.7, 0.8, 0.2, 0.5]);
        assert_eq!(dense.dense_values().unwrap()[2 * 4 + 3], 1.0);
        assert!(sparse.dense_values().is_none());
        #[cfg(feature = "faer")]
        {
            let m = dense.as_faer().unwrap();
            assert_eq!(m[(2, 3)], 1.0);
            assert!(sparse.as_faer().is_none());
        }
        // The same map with values: all ones is stored as binary; other
        // values scale the reward.
        let (ip, ix) = sparse.sparse_parts().unwrap();
        let ones =
            Features::sparse(Support::State, 4, ip.to_vec(), ix.to_vec(), vec![1.0; 6]).unwrap();
        assert_eq!(ones, sparse);
        let valued =
            Features::sparse(Support::State, 4, ip.to_vec(), ix.to_vec(), vec![2.0; 6]).unwrap();
        assert_eq!(valued.reward(&w).values, vec![5.0, -2.0, 7.0]);
        let e = Features::sparse(
            Support::State,
            4,
            ip.to_vec(),
            ix.to_vec(),
            vec![1.0, 1.0, f64::NAN, 1.0, 1.0, 1.0],
        )
        .unwrap_err();
        assert!(matches!(
            e,
            MdpError::BadFeatureValue {
                row: 1,
                feature: 1,
                ..
            }
        ));
    }
}
