//! `_irlf.Policy`: a planned policy whose `probs` and `values` are
//! read-only NumPy views of its own buffers.

use numpy::ndarray::{ArrayView1, ArrayView2, ArrayView3};
use std::sync::Weak;

use pyo3::prelude::*;
use pyo3::types::IntoPyDict;
use soft_planner::Policy;

use crate::errors::model_error;
use crate::model::Spare;

/// A planned policy. `probs` and `values` are read-only NumPy arrays over
/// the policy's own buffers (no copy); they keep the policy alive.
#[pyclass(frozen, module = "irlf._irlf", name = "Policy")]
pub struct PyPolicy {
    pub(crate) policy: Policy,
    pub(crate) discount: f64,
    /// Where the buffers go when Python drops the policy: the planning
    /// model's spare (nothing if the model is gone or the policy came from
    /// a fit).
    pub(crate) spare: Weak<Spare>,
}

impl Drop for PyPolicy {
    fn drop(&mut self) {
        if let Some(spare) = self.spare.upgrade() {
            if let Ok(mut slot) = spare.policy.lock() {
                *slot = Some(std::mem::replace(&mut self.policy, Policy::empty()));
            }
        }
    }
}

/// A NumPy array over `view`, borrowing it from `owner` and read-only.
/// The crate's one `unsafe` block.
#[allow(unsafe_code)]
pub(crate) fn borrowed<'py, D: numpy::ndarray::Dimension>(
    view: numpy::ndarray::ArrayView<'_, f64, D>,
    owner: &Bound<'py, PyPolicy>,
) -> PyResult<Bound<'py, numpy::PyArray<f64, D>>> {
    // SAFETY: the data lives in the `Policy` of `owner`, a frozen pyclass
    // with no method that mutates or moves its buffers; the array holds a
    // reference to `owner` (its base object), so the buffers outlive it.
    // The array is made read-only below before Python sees it, and NumPy
    // refuses to make it writeable again (`setflags(write=True)` raises
    // ValueError): an array that does not own its data may become writeable
    // only if its base exposes a writeable buffer, and the base here is the
    // policy object, which exposes no buffer at all (tested in
    // `test_policy_arrays_are_views_of_the_policy_not_copies`).
    let a = unsafe { numpy::PyArray::borrow_from_array(&view, owner.clone().into_any()) };
    a.call_method(
        "setflags",
        (),
        Some(&[("write", false)].into_py_dict(owner.py())?),
    )?;
    Ok(a)
}

#[pymethods]
impl PyPolicy {
    /// `pi_t(a | s)`: `(h, S, A)`, or `(S, A)` for a stationary policy.
    #[getter]
    pub(crate) fn probs<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, pyo3::PyAny>> {
        let p = &slf.get().policy;
        let (s, a) = (p.n_states(), p.n_actions());
        if p.is_stationary() {
            let v = ArrayView2::from_shape((s, a), p.probs()).map_err(model_error)?;
            Ok(borrowed(v, slf)?.into_any())
        } else {
            let v = ArrayView3::from_shape((p.horizon(), s, a), p.probs()).map_err(model_error)?;
            Ok(borrowed(v, slf)?.into_any())
        }
    }

    /// Soft values `V_t(s)`: `(h, S)`, or `(S,)` for a stationary policy.
    #[getter]
    pub(crate) fn values<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, pyo3::PyAny>> {
        let p = &slf.get().policy;
        let s = p.n_states();
        if p.is_stationary() {
            let v = ArrayView1::from_shape(s, &p.values()[..s]).map_err(model_error)?;
            Ok(borrowed(v, slf)?.into_any())
        } else {
            let v = ArrayView2::from_shape((p.horizon(), s), p.values()).map_err(model_error)?;
            Ok(borrowed(v, slf)?.into_any())
        }
    }

    /// The horizon (a stationary policy is applied for this many steps).
    #[getter]
    pub(crate) fn horizon(&self) -> usize {
        self.policy.horizon()
    }

    /// Whether the policy is stationary.
    #[getter]
    pub(crate) fn stationary(&self) -> bool {
        self.policy.is_stationary()
    }

    /// The discount it was planned with.
    #[getter]
    pub(crate) fn discount(&self) -> f64 {
        self.discount
    }
}
