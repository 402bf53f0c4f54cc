//! The row kernels of [`Features`]: the reward of many rows at once and
//! the feature expectations of interleaved visitation vectors, written for
//! the paper-scale maps (millions of rows, a few features each).
//!
//! Both keep the order of every sum that the row-by-row definitions give
//! ([`Features::dot_row`], [`Features::for_each_in_row`]), so their results
//! are the same bits; they only overlap independent rows' work and drop
//! bounds checks that the map's construction already made.

use super::{Features, Storage};

/// The sums of `term(q)` over each row's entries `ptr[i]..ptr[i + 1]`,
/// passed to `f(i, sum)` in row order, four rows at a time: the four rows'
/// additions are interleaved so that their chains of dependent additions
/// overlap, while each row still adds its terms one by one from `-0.0` in
/// entry order (as `Iterator::sum`). Returns how many rows it did (all but
/// the last `len % 4`).
#[inline(always)]
fn interleaved_dots(
    ptr: &[usize],
    f: &mut impl FnMut(usize, f64),
    term: impl Fn(usize) -> f64,
) -> usize {
    let n = ptr.len().saturating_sub(1);
    let mut i = 0;
    while i + 4 <= n {
        let mut q = [ptr[i], ptr[i + 1], ptr[i + 2], ptr[i + 3]];
        let hi = [ptr[i + 1], ptr[i + 2], ptr[i + 3], ptr[i + 4]];
        let mut acc = [-0.0f64; 4];
        loop {
            let mut any = false;
            for j in 0..4 {
                if q[j] < hi[j] {
                    acc[j] += term(q[j]);
                    q[j] += 1;
                    any = true;
                }
            }
            if !any {
                break;
            }
        }
        for (j, &x) in acc.iter().enumerate() {
            f(i + j, x);
        }
        i += 4;
    }
    i
}

/// Rows per parallel task of [`Features::reward_into`].
const REWARD_CHUNK: usize = 4096;

impl Features {
    /// [`Features::dot_row`] for a `w` of `K` entries, which the caller has
    /// checked: the stored indices are then in range by construction (every
    /// constructor checks them against `K`), so the loads of `w` go without
    /// a bounds check. The terms are added in stored order, as `Iterator::sum`
    /// adds them, whatever the storage.
    #[inline(always)]
    #[allow(unsafe_code)]
    pub(super) fn dot_row_fitted(&self, row: usize, w: &[f64]) -> f64 {
        debug_assert_eq!(w.len(), self.n_features);
        match &self.storage {
            Storage::Dense { values } => {
                let k_n = self.n_features;
                values[row * k_n..(row + 1) * k_n]
                    .iter()
                    .zip(w)
                    .map(|(a, b)| a * b)
                    .sum()
            }
            Storage::SparseBinary { indptr, indices } => indices[indptr[row]..indptr[row + 1]]
                .iter()
                // SAFETY: every stored index is below K (checked when the
                // map was built) and `w` has K entries (the caller's check).
                .map(|&k| unsafe { *w.get_unchecked(k as usize) })
                .sum(),
            Storage::Sparse {
                indptr,
                indices,
                values,
            } => (indptr[row]..indptr[row + 1])
                // SAFETY: as above.
                .map(|q| values[q] * unsafe { *w.get_unchecked(indices[q] as usize) })
                .sum(),
        }
    }

    /// Calls `f(i, phi(rows.start + i) . w)` for every row of `rows`, in
    /// order, for a `w` of `K` entries (checked by the caller). A sparse
    /// map's rows go four at a time, their sums interleaved, so that the
    /// four chains of dependent additions overlap; each row's terms are
    /// still added one by one in stored order from `-0.0`, as
    /// [`Features::dot_row`] adds them (the same bits).
    #[inline(always)]
    #[allow(unsafe_code)]
    fn row_dots(&self, rows: std::ops::Range<usize>, w: &[f64], mut f: impl FnMut(usize, f64)) {
        debug_assert_eq!(w.len(), self.n_features);
        let (indptr, indices, values) = match &self.storage {
            Storage::Dense { .. } => {
                for (i, r) in rows.enumerate() {
                    f(i, self.dot_row_fitted(r, w));
                }
                return;
            }
            Storage::SparseBinary { indptr, indices } => (indptr, indices, None),
            Storage::Sparse {
                indptr,
                indices,
                values,
            } => (indptr, indices, Some(values)),
        };
        let ptr = &indptr[rows.start..=rows.end];
        // `interleaved_dots` calls `term(q)` only for `q` in a row of `rows`,
        // so below `indptr[rows.end] <= nnz`.
        let i = match values {
            None => interleaved_dots(ptr, &mut f, |q| {
                // SAFETY: `q < nnz` (above), and every stored index is below
                // K = `w.len()` (checked when the map was built).
                unsafe { *w.get_unchecked(*indices.get_unchecked(q) as usize) }
            }),
            Some(v) => interleaved_dots(ptr, &mut f, |q| {
                // SAFETY: as above; `v` has nnz entries.
                unsafe {
                    *v.get_unchecked(q) * *w.get_unchecked(*indices.get_unchecked(q) as usize)
                }
            }),
        };
        for (i, r) in (i..rows.len()).zip(rows.start + i..rows.end) {
            f(i, self.dot_row_fitted(r, w));
        }
    }

    /// As [`Features::reward`], into an existing buffer of length `rows`;
    /// adds nothing, overwrites.
    #[track_caller]
    pub fn reward_into(&self, w: &[f64], out: &mut [f64]) {
        assert_eq!(w.len(), self.n_features, "weight vector length");
        assert_eq!(out.len(), self.rows, "reward buffer length");
        use rayon::prelude::*;
        out.par_chunks_mut(REWARD_CHUNK)
            .enumerate()
            .for_each(|(b, chunk)| {
                let r0 = b * REWARD_CHUNK;
                self.row_dots(r0..r0 + chunk.len(), w, |i, x| chunk[i] = x);
            });
    }

    /// Adds each row's reward `phi(row) . w` to `repeat` consecutive
    /// entries of `out`: `out[i] += phi(first_row + i / repeat) . w`. With
    /// `repeat = A` a per-state map adds into a per-state-action reward
    /// (entry `s * A + a` gets row `s`); with `repeat = 1` row `first_row + i`
    /// goes to entry `i`. Serial: callers split `out` into blocks and call
    /// this per block.
    ///
    /// # Panics
    /// If `w.len() != K`, `repeat == 0`, or the rows run past the map's
    /// (a caller bug).
    #[track_caller]
    pub fn add_reward_into(&self, w: &[f64], first_row: usize, repeat: usize, out: &mut [f64]) {
        assert_eq!(w.len(), self.n_features, "weight vector length");
        assert!(repeat > 0, "repeat must be positive");
        assert!(
            first_row + out.len().div_ceil(repeat) <= self.rows,
            "rows {first_row}.. past the map's {}",
            self.rows
        );
        let n_rows = out.len().div_ceil(repeat);
        self.row_dots(first_row..first_row + n_rows, w, |i, x| {
            let end = ((i + 1) * repeat).min(out.len());
            for o in &mut out[i * repeat..end] {
                *o += x;
            }
        });
    }

    /// Adds `weight[i * m + j] * phi(rows.start + i)` to `out[k * m + j]`
    /// for every row of `rows`, feature `k` and column `j < m`: the
    /// feature expectations of `m` visitation vectors stored interleaved
    /// (the layout of an occupancy with `m` distributions). Rows whose `m`
    /// weights are all zero are skipped; the others are added in row order,
    /// each row's features in stored order, so the sums are those of
    /// calling [`Features::for_each_in_row`] row by row (a binary feature's
    /// `weight * 1.0` is `weight`). `m` from 1 to 4 is compiled for its
    /// value.
    ///
    /// # Panics
    /// If `rows` runs past the map's, `weight.len() != rows.len() * m` or
    /// `out.len() != K * m` (a caller bug).
    #[track_caller]
    pub fn accumulate_interleaved(
        &self,
        rows: std::ops::Range<usize>,
        weight: &[f64],
        m: usize,
        out: &mut [f64],
    ) {
        assert!(
            rows.end <= self.rows,
            "rows {rows:?} past the map's {}",
            self.rows
        );
        assert_eq!(weight.len(), rows.len() * m, "row weight length");
        assert_eq!(out.len(), self.n_features * m, "output length");
        match m {
            0 => {}
            1 => self.accumulate_m::<1>(rows, weight, out),
            2 => self.accumulate_m::<2>(rows, weight, out),
            3 => self.accumulate_m::<3>(rows, weight, out),
            4 => self.accumulate_m::<4>(rows, weight, out),
            _ => {
                for (r, w) in rows.zip(weight.chunks_exact(m)) {
                    if w.iter().all(|&x| x == 0.0) {
                        continue;
                    }
                    self.for_each_in_row(r, |k, x| {
                        for (o, &wj) in out[k * m..(k + 1) * m].iter_mut().zip(w) {
                            *o += wj * x;
                        }
                    });
                }
            }
        }
    }

    /// [`Features::accumulate_interleaved`] for `M` columns known at
    /// compile time: each row's weights are a fixed-size array, and the
    /// `M` sums of a feature are a fixed-size slice of `out`.
    #[inline(always)]
    #[allow(unsafe_code)]
    fn accumulate_m<const M: usize>(
        &self,
        rows: std::ops::Range<usize>,
        weight: &[f64],
        out: &mut [f64],
    ) {
        debug_assert_eq!(out.len(), self.n_features * M);
        let add = |out: &mut [f64], k: usize, w: &[f64; M], x: f64| {
            // SAFETY: `k < K` (every stored index was checked against K when
            // the map was built) and `out` has `K * M` entries (checked by
            // the caller), so `k * M + M <= out.len()`.
            let o = unsafe { &mut *(out.as_mut_ptr().add(k * M) as *mut [f64; M]) };
            for j in 0..M {
                o[j] += w[j] * x;
            }
        };
        let weights = weight
            .chunks_exact(M)
            .map(|w| <&[f64; M]>::try_from(w).expect("chunks_exact gives M values"));
        match &self.storage {
            Storage::SparseBinary { indptr, indices } => {
                for (r, w) in rows.zip(weights) {
                    if w.iter().all(|&x| x == 0.0) {
                        continue;
                    }
                    for &k in &indices[indptr[r]..indptr[r + 1]] {
                        add(out, k as usize, w, 1.0);
                    }
                }
            }
            Storage::Sparse {
                indptr,
                indices,
                values,
            } => {
                for (r, w) in rows.zip(weights) {
                    if w.iter().all(|&x| x == 0.0) {
                        continue;
                    }
                    for q in indptr[r]..indptr[r + 1] {
                        add(out, indices[q] as usize, w, values[q]);
                    }
                }
            }
            Storage::Dense { values } => {
                let k_n = self.n_features;
                for (r, w) in rows.zip(weights) {
                    if w.iter().all(|&x| x == 0.0) {
                        continue;
                    }
                    for (k, &x) in values[r * k_n..(r + 1) * k_n].iter().enumerate() {
                        if x != 0.0 {
                            add(out, k, w, x);
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::Support;
    use super::*;

    /// The same 23-row map (ragged rows of 0 to 6 features, so that the
    /// four-row groups meet unequal lengths and a remainder) in all three
    /// storages, with values that make the order of additions visible in
    /// the last bits.
    fn three_storages() -> [Features; 3] {
        let (rows, k_n) = (23, 7);
        let active: Vec<Vec<u32>> = (0..rows)
            .map(|r| {
                (0..k_n as u32)
                    .filter(|&k| (r * 5 + k as usize * 3) % 7 < (r % 7))
                    .collect()
            })
            .collect();
        let value = |r: usize, k: u32| 0.1 + (r as f64 * 0.37 + k as f64 * 1.3).sin();
        let mut dense = vec![0.0; rows * k_n];
        let (mut indptr, mut indices, mut values) = (vec![0], vec![], vec![]);
        for (r, ks) in active.iter().enumerate() {
            for &k in ks {
                dense[r * k_n + k as usize] = value(r, k);
                indices.push(k);
                values.push(value(r, k));
            }
            indptr.push(indices.len());
        }
        [
            Features::dense(Support::StateAction, rows, k_n, dense).unwrap(),
            Features::sparse_binary_from_rows(Support::StateAction, k_n, &active).unwrap(),
            Features::sparse(Support::StateAction, k_n, indptr, indices, values).unwrap(),
        ]
    }

    #[test]
    fn rewards_are_row_dots_bit_for_bit_in_every_storage() {
        let w: Vec<f64> = (0..7)
            .map(|k| (k as f64 * 0.77).cos() * 1e3_f64.powi(k % 3))
            .collect();
        for phi in three_storages() {
            let dots: Vec<f64> = (0..phi.rows()).map(|r| phi.dot_row(r, &w)).collect();
            // The reference: each row's terms summed one by one (a dense
            // row's zeros too).
            for (r, &d) in dots.iter().enumerate() {
                let mut want = -0.0;
                match phi.dense_values() {
                    Some(m) => (0..7).for_each(|k| want += m[r * 7 + k] * w[k]),
                    None => phi.for_each_in_row(r, |k, x| want += x * w[k]),
                }
                assert_eq!(d.to_bits(), want.to_bits(), "row {r}");
            }
            let mut out = vec![f64::NAN; phi.rows()];
            phi.reward_into(&w, &mut out);
            assert_eq!(
                out.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                dots.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
            );
            // Added to entries that already hold a value, from every first
            // row, each row repeated 1 or 3 times, and a last row cut short.
            for first in 0..6 {
                for repeat in [1, 3] {
                    let n = (phi.rows() - first) * repeat - (repeat - 1);
                    let mut out = vec![0.5; n];
                    phi.add_reward_into(&w, first, repeat, &mut out);
                    for (i, &x) in out.iter().enumerate() {
                        assert_eq!(x.to_bits(), (0.5 + dots[first + i / repeat]).to_bits());
                    }
                }
            }
        }
    }

    #[test]
    fn interleaved_accumulation_is_row_by_row_accumulation_bit_for_bit() {
        for phi in three_storages() {
            for m in 1..=5 {
                // Rows 3 and 10 have all-zero weights (skipped); others mix
                // signs and scales.
                let weight: Vec<f64> = (0..phi.rows() * m)
                    .map(|i| match i / m {
                        3 | 10 => 0.0,
                        r => ((i * 7919) % 13) as f64 * 0.3 - 1.7 + r as f64 * 1e-3,
                    })
                    .collect();
                for rows in [0..phi.rows(), 2..19, 5..5] {
                    let w = &weight[rows.start * m..rows.end * m];
                    let mut got = vec![0.25; phi.n_features() * m];
                    phi.accumulate_interleaved(rows.clone(), w, m, &mut got);
                    let mut want = vec![0.25; phi.n_features() * m];
                    for (i, r) in rows.clone().enumerate() {
                        let wr = &w[i * m..(i + 1) * m];
                        if wr.iter().all(|&x| x == 0.0) {
                            continue;
                        }
                        phi.for_each_in_row(r, |k, x| {
                            for j in 0..m {
                                want[k * m + j] += wr[j] * x;
                            }
                        });
                    }
                    assert_eq!(
                        got.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                        want.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                        "m = {m}, rows {rows:?}"
                    );
                }
            }
        }
    }
}
