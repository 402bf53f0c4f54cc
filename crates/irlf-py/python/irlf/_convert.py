"""NumPy and SciPy inputs to what the native module takes: exact integer
and float conversions that refuse anything else by name, non-negative
counts, float32 probability rows checked against their rounding and
renormalised in float64, and CSR parts of sparse or dense matrices."""

from __future__ import annotations

from typing import Any, Callable, Optional, Tuple

import numpy as np

from ._irlf import ConfigError, Error, ModelError


def _index_array(x: Any, name: str, ndim: int) -> np.ndarray:
    """``x`` as C-contiguous int64, converting exactly (any signed or
    unsigned integer type) and refusing anything else by name."""
    a = np.asarray(x)
    if a.dtype.kind not in "iu":
        if a.size == 0 and a.dtype.kind == "f":
            a = a.astype(np.int64)
        else:
            raise Error(f"{name}: expected an integer array, got dtype {a.dtype}")
    if a.dtype == np.uint64 and a.size and int(a.max()) > np.iinfo(np.int64).max:
        raise Error(f"{name}: a value above 2^63 is not a valid index")
    if a.ndim != ndim:
        raise Error(f"{name}: expected {ndim} dimension(s), got shape {a.shape}")
    return np.ascontiguousarray(a, dtype=np.int64)


def _trajectory_array(x: Any, name: str) -> np.ndarray:
    """Trajectories ``(N, T)`` as int64; episodes of different lengths are
    an :class:`irlf.Error` pointing at ``from_episodes``."""
    if isinstance(x, (list, tuple)) and x and all(hasattr(r, "__len__") for r in x):
        lengths = sorted({len(r) for r in x})
        if len(lengths) > 1:
            raise Error(
                f"{name}: trajectories of different lengths ({lengths[0]} to {lengths[-1]} "
                "steps); Demonstrations.from_episodes pads episodes to one horizon"
            )
    return _index_array(x, name, 2)


def _float_array(x: Any, name: str, ndim: Optional[int] = None) -> np.ndarray:
    """``x`` as C-contiguous float64: floats up to 64 bits and integers that
    convert exactly; anything else (complex, objects, strings) is refused."""
    a = np.asarray(x)
    if a.dtype.kind == "f" and a.dtype.itemsize <= 8:
        pass
    elif a.dtype.kind in "iub":
        b = a.astype(np.float64)
        if a.dtype.kind != "b" and not np.array_equal(b.astype(a.dtype), a):
            raise Error(f"{name}: integers too large to convert to float64 exactly")
        a = b
    else:
        raise Error(f"{name}: expected a float array, got dtype {a.dtype}")
    if ndim is not None and a.ndim != ndim:
        raise Error(f"{name}: expected {ndim} dimension(s), got shape {a.shape}")
    return np.ascontiguousarray(a, dtype=np.float64)


def _count(x: Any, name: str) -> int:
    """A non-negative integer argument (a horizon, a count), or an
    :class:`irlf.ConfigError` naming it (never an ``OverflowError``)."""
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, np.integer)):
        raise ConfigError(f"{name} must be a non-negative integer, got {x!r}")
    if int(x) < 0:
        raise ConfigError(f"{name} must be a non-negative integer, got {int(x)}")
    return int(x)


def _low_precision(dtype: np.dtype) -> bool:
    return dtype.kind == "f" and dtype.itemsize < 8


def _float32_tolerance(n: Any) -> Any:
    """How far from one a row of ``n`` float32 probabilities may sum: each
    entry rounded to float32 is off by at most 2^-24 of itself, so a row
    whose exact values sum to one sums to within ``n * 2^-24`` of it; twice
    that, and at least 1e-6, allows for a row normalised in float32
    arithmetic."""
    return np.maximum(1e-6, np.asarray(n) * 2.0 ** -23)


def _renormalised(data: np.ndarray, row_of: np.ndarray, n_rows: int, name: str,
                  describe: Callable[[int], str]) -> np.ndarray:
    """float32 probabilities (as float64) checked row by row against their
    rounding bound and divided by their row sums in float64; a row off by
    more is an :class:`irlf.ModelError` naming it."""
    bad = np.flatnonzero(~np.isfinite(data) | (data < 0))
    if bad.size:
        r = int(row_of[bad[0]])
        raise ModelError(f"{name}: {describe(r)} has the entry {data[bad[0]]}, not a probability")
    sums = np.bincount(row_of, weights=data, minlength=n_rows)
    counts = np.bincount(row_of, minlength=n_rows)
    off = np.flatnonzero(np.abs(sums - 1.0) > _float32_tolerance(np.maximum(counts, 1)))
    if off.size:
        r = int(off[0])
        raise ModelError(
            f"{name}: {describe(r)} sums to {sums[r]!r}, not 1 within float32 rounding "
            f"({float(_float32_tolerance(max(int(counts[r]), 1))):.1e} for its {int(counts[r])} "
            "entries)"
        )
    return data / sums[row_of]


def _stochastic_rows(x: Any, name: str) -> np.ndarray:
    """``x`` as float64 whose last axis holds distributions. float64 values
    are passed on as they are (the Rust checks allow 1e-9); float32 and
    float16 rows are checked against their rounding and renormalised in
    float64."""
    a = np.asarray(x)
    low = _low_precision(a.dtype)
    a = _float_array(a, name)
    if not low or a.size == 0:
        return a
    shape = a.shape
    flat = a.reshape(-1)
    width = shape[-1] if len(shape) else 1
    row_of = np.repeat(np.arange(flat.size // width), width)

    def describe(r: int) -> str:
        return f"row {np.unravel_index(r, shape[:-1]) if len(shape) > 1 else r}"

    return _renormalised(flat, row_of, flat.size // width, name, describe).reshape(shape)


def _is_sparse(x: Any) -> bool:
    return hasattr(x, "tocsr") and hasattr(x, "nnz")


def _csr_parts(x: Any, name: str) -> Tuple[np.ndarray, np.ndarray, np.ndarray, Tuple[int, int]]:
    """indptr, indices, data and shape of a SciPy sparse matrix or array, in
    canonical CSR form (sorted indices, no duplicates; the input is not
    modified)."""
    csr = x.tocsr()
    if csr is x:
        csr = csr.copy()
    csr.sum_duplicates()
    csr.sort_indices()
    return (
        _index_array(csr.indptr, f"{name}.indptr", 1),
        _index_array(csr.indices, f"{name}.indices", 1),
        _float_array(csr.data, f"{name}.data", 1),
        tuple(int(d) for d in csr.shape),
    )


def _dense_to_csr(a: np.ndarray) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    rows, cols = np.nonzero(a)
    indptr = np.zeros(a.shape[0] + 1, dtype=np.int64)
    np.add.at(indptr, rows + 1, 1)
    return np.cumsum(indptr), cols.astype(np.int64), np.ascontiguousarray(a[rows, cols])
