//! `_irlf.Policy`: a planned policy whose `probs` and `values` are
//! read-only NumPy views of its own buffers.

use numpy::ndarray::{ArrayView1, ArrayView2, ArrayView3};
use numpy::PyArrayMethods;
use std::sync::Weak;

use pyo3::prelude::*;
use pyo3::types::IntoPyDict;
use soft_planner::Policy;

use crate::convert::{count, seed};
use crate::errors::{model_error, Error, ModelError};
use crate::model::{PyModel, RunArrays, Spare};

/// A planned policy. `probs` and `values` are read-only NumPy arrays over
/// the policy's own buffers (no copy); they keep the policy alive.
#[pyclass(frozen, module = "irlf._irlf", name = "Policy")]
pub struct PyPolicy {
    pub(crate) policy: Policy,
    pub(crate) discount: f64,
    /// Whether `values` holds the soft values of a plan (a policy made from
    /// given probabilities has none).
    pub(crate) has_values: bool,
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
        if !slf.get().has_values {
            return Err(crate::errors::Error::new_err(
                "this policy was made from probabilities (Policy.from_probs) and has no soft values",
            ));
        }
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

    /// `n` episodes of the policy in `model` from `start` (a state, or a
    /// distribution `(S,)`), seeded: `(states (n, h + 1), actions (n, h))`,
    /// int64, the state after the last action included. Episode `i` has
    /// its own random stream, so the same seed gives the same episodes on
    /// any thread count and episode `i` does not depend on `n`.
    #[pyo3(signature = (model, start, n, seed = None))]
    pub(crate) fn sample<'py>(
        &self,
        py: Python<'py>,
        model: &Bound<'py, PyAny>,
        start: &Bound<'py, PyAny>,
        n: &Bound<'py, PyAny>,
        seed: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<RunArrays<'py>> {
        let model = native_model(model)?;
        let model = model.get();
        let start = start_vector(py, start, model.n_states())?;
        let n = count(n, "n")?;
        let seed = seed.map(self::seed).transpose()?.unwrap_or(0);
        model.sample(py, self, start.readonly(), n, seed)
    }

    /// A policy from probabilities `probs[t, s, a] = pi_t(a | s)` of shape
    /// `(h, S, A)`, or a stationary one `(S, A)` applied for `horizon`
    /// steps. Every row must be a distribution (within 1e-9; float32 rows
    /// within their rounding, then renormalised in float64). The policy
    /// has no soft values.
    #[staticmethod]
    #[pyo3(signature = (model, probs, horizon = None, discount = 1.0))]
    pub(crate) fn from_probs(
        py: Python<'_>,
        model: &Bound<'_, PyAny>,
        probs: &Bound<'_, PyAny>,
        horizon: Option<&Bound<'_, PyAny>>,
        discount: f64,
    ) -> PyResult<Self> {
        let model = native_model(model)?;
        let model = model.get();
        let arr = py
            .import("irlf")?
            .getattr("_stochastic_rows")?
            .call1((probs, "probs"))?;
        let arr: Bound<'_, numpy::PyArrayDyn<f64>> = arr.extract()?;
        let shape = numpy::PyUntypedArrayMethods::shape(&arr).to_vec();
        let (s_n, a_n) = (model.n_states(), model.n_actions());
        let horizon = horizon.map(|h| count(h, "horizon")).transpose()?;
        let (h, stationary) = match shape[..] {
            [h, s, a] if (s, a) == (s_n, a_n) => {
                if horizon.is_some_and(|x| x != h) {
                    return Err(Error::new_err(format!(
                        "horizon = {} but probs has {h} steps",
                        horizon.unwrap_or(0)
                    )));
                }
                (h, false)
            }
            [s, a] if (s, a) == (s_n, a_n) => (
                horizon.ok_or_else(|| {
                    Error::new_err("a stationary policy (S, A) needs horizon=: the steps it is applied for")
                })?,
                true,
            ),
            _ => {
                return Err(ModelError::new_err(format!(
                    "probs has shape {shape:?}; expected (h, {s_n}, {a_n}) or ({s_n}, {a_n}) for this model"
                )))
            }
        };
        let flat = arr.reshape([numpy::PyUntypedArrayMethods::len(&arr)])?;
        model.policy_from_probs(flat.readonly(), h, stationary, discount)
    }

    /// Whether the policy has soft values (a planned one does; one made
    /// from probabilities does not).
    #[getter]
    pub(crate) fn has_values(&self) -> bool {
        self.has_values
    }

    /// The discount it was planned with.
    #[getter]
    pub(crate) fn discount(&self) -> f64 {
        self.discount
    }
}

/// `start` as a distribution `(S,)`: a state index becomes its one-hot
/// distribution; anything else is converted by the package's float rule.
fn start_vector<'py>(
    py: Python<'py>,
    start: &Bound<'py, PyAny>,
    s_n: usize,
) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
    if let Ok(s) = start.extract::<i64>() {
        if s < 0 || s as u64 >= s_n as u64 {
            return Err(ModelError::new_err(format!(
                "start state {s} is not one of the model's {s_n} states"
            )));
        }
        let mut p = vec![0.0; s_n];
        p[s as usize] = 1.0;
        return Ok(numpy::PyArray1::from_vec(py, p));
    }
    py.import("irlf")?
        .getattr("_float_array")?
        .call1((start, "start", 1))?
        .extract()
        .map_err(Into::into)
}

/// The native model of `model`: an `irlf.Model` (its `_native`) or an
/// `irlf._irlf.Model` itself.
fn native_model<'py>(model: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyModel>> {
    if let Ok(m) = model.cast::<PyModel>() {
        return Ok(m.clone());
    }
    model
        .getattr("_native")
        .ok()
        .and_then(|n| n.cast_into::<PyModel>().ok())
        .ok_or_else(|| {
            Error::new_err(format!(
                "model: expected an irlf.Model, got {}",
                model
                    .get_type()
                    .name()
                    .map_or_else(|_| "?".to_string(), |n| n.to_string())
            ))
        })
}
