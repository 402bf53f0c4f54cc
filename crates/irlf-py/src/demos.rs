//! `_irlf.Demonstrations`: feature expectations and start distribution,
//! from known values or from trajectories.

use irl_maxent::Demonstrations;
use mdp_core::{Dataset, StartDistribution, Trajectory};
use numpy::{PyArray1, PyReadonlyArray1, PyReadonlyArray2};

use pyo3::prelude::*;

use crate::convert::{copied, indices, reserved, slice};
use crate::errors::{irl_error, model_error, ModelError};
use crate::model::{with_dynamics, PyModel};

/// Demonstrations: `mu~` and the start distribution (and the trajectories,
/// when given).
#[pyclass(frozen, module = "irlf._irlf", name = "Demonstrations")]
pub struct PyDemos {
    pub(crate) demos: Demonstrations,
}

#[pymethods]
impl PyDemos {
    /// From known feature expectations and a start distribution `(S,)`.
    #[staticmethod]
    pub(crate) fn from_expectations(
        model: &PyModel,
        feature_expectations: PyReadonlyArray1<'_, f64>,
        start: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<Self> {
        let s_n = model.n_states();
        let start = StartDistribution::new(copied(slice(&start, "start")?, "start")?, s_n)
            .map_err(|e| ModelError::new_err(format!("start: {e}")))?;
        let mu = copied(
            slice(&feature_expectations, "feature_expectations")?,
            "feature_expectations",
        )?;
        let demos =
            Demonstrations::from_expectations(mu, start, &model.features).map_err(irl_error)?;
        Ok(PyDemos { demos })
    }

    /// From trajectories: int64 `states` and `actions` of shape `(N, T)`
    /// (`mu~` by eq. 5, the start distribution of their first states). With
    /// `check`, a step the model gives probability zero is an error naming
    /// trajectory, step, state, action and successor.
    #[staticmethod]
    #[pyo3(signature = (model, states, actions, discount, check = true))]
    pub(crate) fn from_trajectories(
        model: &PyModel,
        states: PyReadonlyArray2<'_, i64>,
        actions: PyReadonlyArray2<'_, i64>,
        discount: f64,
        check: bool,
    ) -> PyResult<Self> {
        let (s, a) = (states.as_array(), actions.as_array());
        if s.shape() != a.shape() {
            return Err(ModelError::new_err(format!(
                "states {:?} and actions {:?} must have the same shape (N, T)",
                s.shape(),
                a.shape()
            )));
        }
        let (s_n, a_n) = (model.n_states(), model.n_actions());
        let mut trajectories = reserved(s.nrows(), "trajectories")?;
        for (i, (sr, ar)) in s.rows().into_iter().zip(a.rows()).enumerate() {
            let sv = indices::<u32>(sr, &format!("states[{i}]"), u32::MAX as i64)?;
            let av = indices::<u32>(ar, &format!("actions[{i}]"), u32::MAX as i64)?;
            trajectories.push(Trajectory::new(sv, av));
        }
        let data = Dataset::new(trajectories, s_n, a_n).map_err(model_error)?;
        let demos = if check {
            with_dynamics!(model, |t| Demonstrations::from_dataset(
                data,
                &model.features,
                t,
                discount
            ))
        } else {
            Demonstrations::from_dataset_unchecked(data, &model.features, s_n, a_n, discount)
        }
        .map_err(irl_error)?;
        Ok(PyDemos { demos })
    }

    /// `mu~`.
    #[getter]
    pub(crate) fn feature_expectations<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.demos.mu_tilde())
    }

    /// The start distribution `(S,)`.
    #[getter]
    pub(crate) fn start<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.demos.start().probs())
    }

    /// Number of trajectories (0 when built from expectations).
    #[getter]
    pub(crate) fn n_trajectories(&self) -> usize {
        self.demos.dataset().map_or(0, |d| d.trajectories().len())
    }
}
