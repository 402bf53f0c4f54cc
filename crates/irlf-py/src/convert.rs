//! NumPy arrays to the Rust crates' types: contiguous views, checked
//! indices, copies reserved fallibly, start distributions.

use mdp_core::StartDistribution;
use numpy::ndarray::ArrayView2;
use numpy::PyReadonlyArray1;

use pyo3::exceptions::PyMemoryError;
use pyo3::prelude::*;

use crate::errors::{Error, ModelError};

/// A contiguous view of `a`, or an error naming `what`.
pub(crate) fn slice<'a, T: numpy::Element>(
    a: &'a PyReadonlyArray1<'_, T>,
    what: &str,
) -> PyResult<&'a [T]> {
    a.as_slice()
        .map_err(|_| Error::new_err(format!("{what}: the array must be C-contiguous")))
}

/// Indices from int64 values: each in `0..=max`, or an error naming `what`
/// and the entry.
pub(crate) fn indices<'a, T: TryFrom<i64>>(
    v: impl IntoIterator<Item = &'a i64, IntoIter: ExactSizeIterator>,
    what: &str,
    max: i64,
) -> PyResult<Vec<T>> {
    let v = v.into_iter();
    let mut out = reserved(v.len(), what)?;
    for (i, &x) in v.enumerate() {
        if x < 0 || x > max {
            return Err(ModelError::new_err(format!(
                "{what}[{i}] = {x} is not a valid index"
            )));
        }
        out.push(
            T::try_from(x)
                .map_err(|_| ModelError::new_err(format!("{what}[{i}] = {x} is too large")))?,
        );
    }
    Ok(out)
}

/// An empty vector with room for `n` values, reserved fallibly: copying a
/// user's array is a `MemoryError` naming it when the memory cannot be had,
/// never an abort.
pub(crate) fn reserved<T>(n: usize, what: &str) -> PyResult<Vec<T>> {
    let mut out = Vec::new();
    out.try_reserve_exact(n).map_err(|_| {
        PyMemoryError::new_err(format!(
            "{what}: cannot allocate {} bytes for a copy of {n} values",
            n.saturating_mul(std::mem::size_of::<T>())
        ))
    })?;
    Ok(out)
}

/// `v` copied into memory reserved by [`reserved`].
pub(crate) fn copied<T: Copy>(v: &[T], what: &str) -> PyResult<Vec<T>> {
    let mut out = reserved(v.len(), what)?;
    out.extend_from_slice(v);
    Ok(out)
}

pub(crate) fn indices_usize(v: &[i64], what: &str) -> PyResult<Vec<usize>> {
    indices::<usize>(v, what, i64::MAX)
}

/// Start distributions from the rows of `a` `(M, S)`.
pub(crate) fn start_rows(a: &ArrayView2<'_, f64>, s_n: usize) -> PyResult<Vec<StartDistribution>> {
    if a.ncols() != s_n || a.nrows() == 0 {
        return Err(ModelError::new_err(format!(
            "start distributions have shape ({}, {}); expected (M, {s_n}) with M >= 1",
            a.nrows(),
            a.ncols()
        )));
    }
    a.rows()
        .into_iter()
        .enumerate()
        .map(|(i, r)| {
            let what = format!("start distribution {i}");
            let mut p = reserved(r.len(), &what)?;
            p.extend(r.iter().copied());
            StartDistribution::new(p, s_n)
                .map_err(|e| ModelError::new_err(format!("start distribution {i}: {e}")))
        })
        .collect()
}

/// A non-negative integer argument (a count, a horizon): anything else,
/// a negative number included, is an `irlf.ConfigError` naming it, not an
/// `OverflowError`.
pub(crate) fn count(x: &Bound<'_, PyAny>, what: &str) -> PyResult<usize> {
    let bad = || {
        crate::errors::ConfigError::new_err(format!(
            "{what} must be a non-negative integer, got {}",
            x.repr().map_or_else(|_| "?".to_string(), |r| r.to_string())
        ))
    };
    if x.is_instance_of::<pyo3::types::PyBool>() {
        return Err(bad());
    }
    let v: i128 = x.extract().map_err(|_| bad())?;
    usize::try_from(v).map_err(|_| bad())
}

/// A seed: an integer in `[0, 2^64)`, or an `irlf.ConfigError`.
pub(crate) fn seed(x: &Bound<'_, PyAny>) -> PyResult<u64> {
    let v = count(x, "seed")?;
    u64::try_from(v).map_err(|_| crate::errors::ConfigError::new_err("seed must be below 2^64"))
}
