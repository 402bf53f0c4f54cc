//! `_irlf.fit`: MCE IRL or IRLF with a Python observer (callback and
//! Ctrl-C between iterations).

use irl_maxent::{
    Adam, InitialWeights, IterationView, LearnConfig, MaxEntIrl, Observer, Optimizer,
};
use irlf::{FailureKind, Failures, Irlf, IrlfConfig, Lambda};
use numpy::{IntoPyArray, PyArray1, PyArrayMethods};
use std::sync::Weak;

use pyo3::exceptions::PyMemoryError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use soft_planner::PlanSpec;

use crate::demos::PyDemos;
use crate::errors::{irl_error, ConfigError};
use crate::model::{with_dynamics, PyModel};
use crate::policy::PyPolicy;

/// The observer of a fit from Python: checks for Ctrl-C and calls the
/// callback between iterations (taking the GIL only then).
pub(crate) struct PyObserver {
    pub(crate) callback: Option<Py<PyAny>>,
    pub(crate) error: Option<PyErr>,
    pub(crate) stop: bool,
}

impl Observer for PyObserver {
    fn observe(&mut self, view: &IterationView<'_>) {
        Python::attach(|py| {
            if let Err(e) = py.check_signals() {
                self.error = Some(e);
                return;
            }
            let Some(cb) = &self.callback else { return };
            let r = view.record;
            let info = PyDict::new(py);
            let result = (|| -> PyResult<Bound<'_, PyAny>> {
                info.set_item("iteration", r.iteration)?;
                info.set_item("weights", PyArray1::from_slice(py, &r.weights))?;
                if let Some(wf) = &r.weights_failure {
                    info.set_item("weights_failure", PyArray1::from_slice(py, wf))?;
                }
                info.set_item("feature_mismatch", r.feature_mismatch)?;
                info.set_item("gradient_norm", r.gradient_norm)?;
                info.set_item("gradient_max", r.gradient_max)?;
                info.set_item("dual", r.dual)?;
                info.set_item("planner_calls", r.planner_calls)?;
                cb.call1(py, (info,)).map(|x| x.into_bound(py))
            })();
            match result {
                Ok(x) if x.is(pyo3::types::PyBool::new(py, false).to_owned()) => self.stop = true,
                Ok(_) => {}
                Err(e) => self.error = Some(e),
            }
        });
    }

    fn interrupted(&mut self) -> bool {
        self.stop || self.error.is_some()
    }
}

/// One kind of failure as Python passes it: its name, demonstrations and
/// `lambda` schedule `(initial, decay, min)`.
type KindArg<'py> = (String, PyRef<'py, PyDemos>, (f64, f64, f64));

/// MCE IRL (`failures` empty) or IRLF with one entry of `failures` per
/// kind of failure: `(name, demonstrations, lam)`, `lam` the kind's
/// `(initial, decay, min)` (decay 1: fixed `lambda = initial`); one entry
/// is the paper's IRLF. `optimizer` is `"fixed"`, `"adam"` or `"lbfgs"`;
/// `l2` the L2 penalty on `w^D`; `return_last` returns
/// the last iterate rather than the best; `adam_relative` measures Adam's
/// step in units of the initial gradient's max-norm (`None`: for IRLF
/// only); `max_memory` the budget of the fit's feature-sized vectors
/// (`None`: `IRLF_MAX_MEMORY`, else the memory available), beyond which it
/// is a `MemoryError` before they are allocated. Returns a dict: `weights`,
/// `weights_failure` (an array for one kind, a dict by name for several),
/// `history` (a dict of arrays; `failure_kinds` a dict by name of each
/// kind's `lambda`, `weights_norm` and `mismatch`), `stop` (a sentence),
/// `stop_reason` (a short name), `failure` (a sentence, or `None`),
/// `best_iteration`, `returned_iteration`, `planner_calls`, `policy`.
#[pyfunction]
#[pyo3(signature = (model, demos, failures, horizon, learning_rate, max_iter, tol, dual_tol, max_planner_calls, optimizer, adam, discount, callback, l2 = 0.0, return_last = false, adam_relative = None, max_memory = None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn fit<'py>(
    py: Python<'py>,
    model: &PyModel,
    demos: &PyDemos,
    failures: Vec<KindArg<'py>>,
    horizon: usize,
    learning_rate: f64,
    max_iter: usize,
    tol: f64,
    dual_tol: f64,
    max_planner_calls: Option<usize>,
    optimizer: &str,
    adam: (f64, f64, f64, f64),
    discount: f64,
    callback: Option<Py<PyAny>>,
    l2: f64,
    return_last: bool,
    adam_relative: Option<bool>,
    max_memory: Option<u64>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut optimizer: Optimizer = optimizer
        .parse()
        .map_err(|e: irl_maxent::UnknownOptimizer| ConfigError::new_err(e.to_string()))?;
    if let Optimizer::Adam(a) = &mut optimizer {
        *a = Adam {
            step: adam.0,
            beta1: adam.1,
            beta2: adam.2,
            epsilon: adam.3,
            scale: match adam_relative {
                None => irl_maxent::AdamScale::Auto,
                Some(true) => irl_maxent::AdamScale::Relative,
                Some(false) => irl_maxent::AdamScale::Absolute,
            },
        };
    }
    let learn = LearnConfig {
        learning_rate,
        optimizer,
        max_iterations: max_iter,
        tolerance: tol,
        dual_tolerance: dual_tol,
        max_planner_calls,
        l2,
        returned: if return_last {
            irl_maxent::Returned::Last
        } else {
            irl_maxent::Returned::Best
        },
        initial_weights: InitialWeights::Zeros,
        plan: PlanSpec::time_indexed(horizon).with_discount(discount),
        ..LearnConfig::new(horizon)
    };
    let phi = &model.features;
    // Refused before any buffer of the feature count is allocated.
    let budget = mdp_core::MemoryBudget::resolve(max_memory, "max_memory")
        .map_err(|e| ConfigError::new_err(e.to_string()))?;
    if let Some(budget) = budget {
        budget
            .check(
                "the fit",
                learn.feature_vectors_held_kinds(failures.len()),
                phi.n_features(),
            )
            .map_err(|e| PyMemoryError::new_err(e.to_string()))?;
    }
    let mut observer = PyObserver {
        callback,
        error: None,
        stop: false,
    };
    let d = &demos.demos;
    let kinds: Vec<FailureKind<'_>> = (failures.iter())
        .map(|(name, f, lam)| {
            let lambda = Lambda::from_schedule(lam.0, lam.1, lam.2);
            FailureKind::new(name, Failures::new(phi, &f.demos), lambda)
        })
        .collect();
    let result = py.detach(|| match kinds.first() {
        None => with_dynamics!(model, |t| MaxEntIrl::new(learn).fit_with(
            t,
            phi,
            d,
            &[],
            &mut observer
        )),
        Some(first) => {
            let irlf = Irlf::new(IrlfConfig {
                learn,
                lambda: first.lambda,
            });
            with_dynamics!(model, |t| irlf.fit_kinds_with(
                t,
                phi,
                d,
                &kinds,
                &[],
                &mut observer
            ))
        }
    });
    if let Some(e) = observer.error {
        return Err(e);
    }
    let fit = result.map_err(irl_error)?;
    let out = PyDict::new(py);
    let k = phi.n_features();
    let n = fit.history.len();
    let col = |f: &dyn Fn(&irl_maxent::IterationRecord) -> f64| -> Vec<f64> {
        fit.history.iter().map(f).collect()
    };
    let history = PyDict::new(py);
    history.set_item(
        "iteration",
        (0..n as i64).collect::<Vec<_>>().into_pyarray(py),
    )?;
    history.set_item(
        "feature_mismatch",
        col(&|r| r.feature_mismatch).into_pyarray(py),
    )?;
    history.set_item("gradient_norm", col(&|r| r.gradient_norm).into_pyarray(py))?;
    history.set_item("gradient_max", col(&|r| r.gradient_max).into_pyarray(py))?;
    history.set_item("dual", col(&|r| r.dual).into_pyarray(py))?;
    history.set_item(
        "planner_calls",
        fit.history
            .iter()
            .map(|r| r.planner_calls as i64)
            .collect::<Vec<_>>()
            .into_pyarray(py),
    )?;
    let weights: Vec<f64> = fit.history.iter().flat_map(|r| r.weights.clone()).collect();
    history.set_item("weights", weights.into_pyarray(py).reshape([n, k])?)?;
    let names: Vec<&str> = failures.iter().map(|(n, _, _)| n.as_str()).collect();
    if names.len() == 1 {
        history.set_item(
            "lambda",
            col(&|r| r.lambda.unwrap_or(f64::NAN)).into_pyarray(py),
        )?;
    }
    if !names.is_empty() {
        // Every kind's multipliers lie one after another in each record.
        let kk = names.len();
        let wf: Vec<f64> = fit
            .history
            .iter()
            .flat_map(|r| r.weights_failure.clone().unwrap_or_default())
            .collect();
        let wf = wf.into_pyarray(py).reshape([n, kk, k])?;
        let per_kind = PyDict::new(py);
        let by_name = PyDict::new(py);
        for (j, name) in names.iter().enumerate() {
            let kind = PyDict::new(py);
            let field = |f: &dyn Fn(&irl_maxent::FailureKindRecord) -> f64| -> Vec<f64> {
                fit.history.iter().map(|r| f(&r.failure_kinds[j])).collect()
            };
            kind.set_item("lambda", field(&|x| x.lambda).into_pyarray(py))?;
            kind.set_item("weights_norm", field(&|x| x.weights_norm).into_pyarray(py))?;
            kind.set_item("mismatch", field(&|x| x.mismatch).into_pyarray(py))?;
            per_kind.set_item(*name, kind)?;
            let wf_j: Vec<f64> = fit
                .history
                .iter()
                .flat_map(|r| {
                    r.weights_failure.as_deref().unwrap_or_default()[j * k..(j + 1) * k].to_vec()
                })
                .collect();
            by_name.set_item(*name, wf_j.into_pyarray(py).reshape([n, k])?)?;
        }
        history.set_item("failure_kinds", per_kind)?;
        if kk == 1 {
            history.set_item("weights_failure", wf.reshape([n, k])?)?;
        } else {
            history.set_item("weights_failure", by_name)?;
        }
    }
    out.set_item("weights", fit.weights.clone().into_pyarray(py))?;
    match names.len() {
        0 => out.set_item("weights_failure", py.None())?,
        1 => out.set_item(
            "weights_failure",
            fit.weights_failure.clone().map(|w| w.into_pyarray(py)),
        )?,
        _ => {
            let by_name = PyDict::new(py);
            for (name, w) in names.iter().zip(&fit.weights_failure_kinds) {
                by_name.set_item(*name, w.clone().into_pyarray(py))?;
            }
            out.set_item("weights_failure", by_name)?;
        }
    }
    out.set_item("history", history)?;
    out.set_item("stop", fit.stop.to_string())?;
    out.set_item("stop_reason", fit.stop.name())?;
    out.set_item("failure", fit.failure.as_ref().map(|f| f.to_string()))?;
    out.set_item("best_iteration", fit.best_iteration)?;
    out.set_item("returned_iteration", fit.returned_iteration)?;
    out.set_item("planner_calls", fit.planner_calls)?;
    out.set_item(
        "policy",
        Py::new(
            py,
            PyPolicy {
                policy: fit.policy,
                discount,
                has_values: true,
                spare: Weak::new(),
            },
        )?,
    )?;
    Ok(out)
}
