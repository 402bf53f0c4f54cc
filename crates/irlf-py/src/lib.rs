//! # irlf-py
//!
//! The native part of the Python package `irlf` (`import irlf`), at the top
//! of the crate stack beside `irlf-cli`. It holds no algorithm code: it
//! converts NumPy arrays to the Rust crates' types and back, checks
//! arguments, releases the GIL while Rust computes and turns every Rust error
//! into a Python exception (`irlf.Error`, a `ValueError`, and its
//! subclasses). The Pythonic API (`irlf.Model`, `irlf.MaxEntIRL`,
//! `irlf.IRLF`, SciPy input, dtype conversion) is the pure-Python layer in
//! `python/irlf/__init__.py`, over this module (`irlf._irlf`).
//!
//! Main types: [`PyModel`] (`_irlf.Model`, a CSR or factored transition
//! with its features), [`PyPolicy`] (`_irlf.Policy`, whose `probs` and
//! `values` are NumPy arrays over the policy's own memory, read-only, never
//! copied), [`PyDemos`] (`_irlf.Demonstrations`), `fit` (MCE IRL and IRLF)
//! and [`PySocialNav`] (`_irlf.SocialNav`, the social-navigation domain).
//!
//! ## Example (Python)
//! ```text
//! import irlf, numpy as np, scipy.sparse as sp
//! model = irlf.Model(P, F, n_actions=A)        # P: CSR (S*A, S); F: (S, K)
//! pol = model.plan(w, horizon=15)
//! mu = model.feature_expectations(pol, start)
//! fit = irlf.MaxEntIRL(horizon=15).fit(model, irlf.Demonstrations(mu, start))
//! ```
// One use of unsafe: NumPy arrays that borrow a policy's buffers (see
// `borrowed`).
#![allow(unsafe_code)]

use irl_maxent::{
    Adam, Demonstrations, InitialWeights, IrlError, IterationView, Lbfgs, LearnConfig, MaxEntIrl,
    Observer, Optimizer,
};
use irlf::{Failures, Irlf, IrlfConfig, Lambda};
use mdp_core::{
    Dataset, FactoredTransition, Features, Mdp, Par, StartDistribution, Support, Trajectory,
    Transition,
};
use numpy::ndarray::{ArrayView1, ArrayView2, ArrayView3};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2,
    PyUntypedArrayMethods,
};
use rand_chacha::rand_core::SeedableRng;
use std::sync::{Arc, Mutex, Weak};

use pyo3::create_exception;
use pyo3::exceptions::{PyMemoryError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use soft_planner::{PlanSpec, PlannerError, Policy, SoftPlanner};

create_exception!(
    _irlf,
    Error,
    PyValueError,
    "Base class of every irlf error (a ValueError)."
);
create_exception!(
    _irlf,
    ModelError,
    Error,
    "A model, feature map, policy or data set that is malformed or does not fit the others."
);
create_exception!(
    _irlf,
    ConfigError,
    Error,
    "A learner or planner setting out of its range."
);

fn model_error(e: impl std::fmt::Display) -> PyErr {
    ModelError::new_err(e.to_string())
}

fn irl_error(e: IrlError) -> PyErr {
    match &e {
        IrlError::InvalidConfig { .. }
        | IrlError::Planner(
            PlannerError::InvalidHorizon { .. }
            | PlannerError::InvalidDiscount { .. }
            | PlannerError::InvalidSweeps { .. },
        ) => ConfigError::new_err(e.to_string()),
        _ => ModelError::new_err(e.to_string()),
    }
}

fn planner_error(e: PlannerError) -> PyErr {
    irl_error(IrlError::Planner(e))
}

/// A contiguous view of `a`, or an error naming `what`.
fn slice<'a, T: numpy::Element>(a: &'a PyReadonlyArray1<'_, T>, what: &str) -> PyResult<&'a [T]> {
    a.as_slice()
        .map_err(|_| Error::new_err(format!("{what}: the array must be C-contiguous")))
}

/// Indices from int64 values: each in `0..=max`, or an error naming `what`
/// and the entry.
fn indices<T: TryFrom<i64>>(v: &[i64], what: &str, max: i64) -> PyResult<Vec<T>> {
    let mut out = reserved(v.len(), what)?;
    for (i, &x) in v.iter().enumerate() {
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
fn reserved<T>(n: usize, what: &str) -> PyResult<Vec<T>> {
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
fn copied<T: Copy>(v: &[T], what: &str) -> PyResult<Vec<T>> {
    let mut out = reserved(v.len(), what)?;
    out.extend_from_slice(v);
    Ok(out)
}

/// A model: a validated transition (CSR with rows `s*A + a`, or factored as
/// the social-navigation domain builds it) and a feature map, with the
/// buffers of its last dropped policy kept for the next plan.
#[pyclass(frozen, module = "irlf._irlf", name = "Model")]
pub struct PyModel {
    dynamics: ModelDynamics,
    features: Features,
    spare: Arc<Spare>,
}

/// CSR arrays `(indptr, indices, data)` handed to Python.
type CsrArrays<'py> = (
    Bound<'py, PyArray1<i64>>,
    Bound<'py, PyArray1<i64>>,
    Bound<'py, PyArray1<f64>>,
);

/// `(w_d, w_f, info)` of a ground truth.
type GroundTruthArrays<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyDict>,
);

/// Runs as `(states, actions)`, each `(N, T)`.
type RunArrays<'py> = (Bound<'py, PyArray2<i64>>, Bound<'py, PyArray2<i64>>);

/// The two transition representations a model can hold.
enum ModelDynamics {
    Csr(Transition),
    Factored(FactoredTransition),
}

/// Evaluates `$body` with `$t` bound to the model's transition as its
/// concrete type, so that the planner's and forward pass's kernels stay
/// monomorphised for each representation (no virtual call per row block).
macro_rules! with_dynamics {
    ($model:expr, |$t:ident| $body:expr) => {
        match &$model.dynamics {
            ModelDynamics::Csr($t) => $body,
            ModelDynamics::Factored($t) => $body,
        }
    };
}

/// The buffers of the model's last dropped policy. A policy gives its
/// buffers back when Python drops it (its arrays hold it alive until then),
/// and the next `plan` of the same shape writes into them instead of
/// taking `h x S x A` fresh values from the system, whose page faults and
/// zeroing cost as much as a third of a plan at 10^5 states and more.
/// At most one policy's buffers are kept; `Model.release_memory` frees them.
/// The forward pass's workspace (its per-chunk scatter buffers, `4 x S`
/// values and more) is kept the same way between calls.
#[derive(Default)]
struct Spare {
    policy: Mutex<Option<Policy>>,
    forward: Mutex<Option<feature_expect::ForwardPass>>,
}

impl Spare {
    /// The spare policy if it has the shape of the plan asked for.
    /// The kept forward-pass workspace, or a new one.
    fn take_forward(&self) -> feature_expect::ForwardPass {
        self.forward
            .lock()
            .ok()
            .and_then(|mut f| f.take())
            .unwrap_or_else(|| feature_expect::ForwardPass::new(Par::Rayon))
    }

    /// Keeps `forward` for the next call.
    fn put_forward(&self, forward: feature_expect::ForwardPass) {
        if let Ok(mut slot) = self.forward.lock() {
            *slot = Some(forward);
        }
    }

    fn take(&self, horizon: usize, stationary: bool) -> Option<Policy> {
        let mut slot = self.policy.lock().ok()?;
        let fits = slot
            .as_ref()
            .is_some_and(|p| p.is_stationary() == stationary && p.horizon() == horizon);
        if fits {
            slot.take()
        } else {
            None
        }
    }
}

#[pymethods]
impl PyModel {
    /// A model from CSR arrays (int64 `indptr`, `indices`; float64 `data`)
    /// and features, dense (`features_dense`, shape `(rows, K)`) or CSR
    /// (`features_csr = (indptr, indices, data)` with `n_features`); `rows`
    /// is `S` (per state) or `S*A` (per state-action).
    #[new]
    #[pyo3(signature = (n_states, n_actions, indptr, indices, data, features_dense=None, features_csr=None, n_features=0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        n_states: usize,
        n_actions: usize,
        indptr: PyReadonlyArray1<'_, i64>,
        indices: PyReadonlyArray1<'_, i64>,
        data: PyReadonlyArray1<'_, f64>,
        features_dense: Option<PyReadonlyArray2<'_, f64>>,
        features_csr: Option<(
            PyReadonlyArray1<'_, i64>,
            PyReadonlyArray1<'_, i64>,
            PyReadonlyArray1<'_, f64>,
        )>,
        n_features: usize,
    ) -> PyResult<Self> {
        let ip = indices_usize(slice(&indptr, "transition.indptr")?, "transition.indptr")?;
        let ix = self::indices::<u32>(
            slice(&indices, "transition.indices")?,
            "transition.indices",
            u32::MAX as i64,
        )?;
        let t = Transition::from_csr(
            n_states,
            n_actions,
            ip,
            ix,
            copied(slice(&data, "transition.data")?, "transition.data")?,
        )
        .map_err(model_error)?;
        let support = |rows: usize| -> PyResult<Support> {
            if rows == n_states {
                Ok(Support::State)
            } else if Some(rows) == n_states.checked_mul(n_actions) {
                Ok(Support::StateAction)
            } else {
                Err(ModelError::new_err(format!(
                    "features have {rows} rows; expected S = {n_states} (per state) or S*A = {} (per state-action, rows s*A + a)",
                    n_states.saturating_mul(n_actions)
                )))
            }
        };
        let phi = match (features_dense, features_csr) {
            (Some(f), None) => {
                let shape = f.shape().to_vec();
                let mut values = reserved(f.len(), "features")?;
                values.extend(f.as_array().iter().copied());
                Features::dense(support(shape[0])?, shape[0], shape[1], values)
                    .map_err(model_error)?
            }
            (None, Some((fp, fi, fd))) => {
                let fp = indices_usize(slice(&fp, "features.indptr")?, "features.indptr")?;
                let rows = fp.len().saturating_sub(1);
                let fi = self::indices::<u32>(
                    slice(&fi, "features.indices")?,
                    "features.indices",
                    u32::MAX as i64,
                )?;
                Features::sparse(
                    support(rows)?,
                    n_features,
                    fp,
                    fi,
                    copied(slice(&fd, "features.data")?, "features.data")?,
                )
                .map_err(model_error)?
            }
            _ => return Err(Error::new_err("give the features either dense or as CSR")),
        };
        Ok(PyModel::from_mdp(Mdp::new(t, phi).map_err(model_error)?))
    }

    /// Number of states.
    #[getter]
    fn n_states(&self) -> usize {
        with_dynamics!(self, |t| t.n_states())
    }

    /// Number of actions.
    #[getter]
    fn n_actions(&self) -> usize {
        with_dynamics!(self, |t| t.n_actions())
    }

    /// Number of features.
    #[getter]
    fn n_features(&self) -> usize {
        self.features.n_features()
    }

    /// `"per-state"` or `"per-state-action"`.
    #[getter]
    fn support(&self) -> &'static str {
        self.features.support().name()
    }

    /// `"csr"` or `"factored"`.
    #[getter]
    fn kind(&self) -> &'static str {
        match self.dynamics {
            ModelDynamics::Csr(_) => "csr",
            ModelDynamics::Factored(_) => "factored",
        }
    }

    /// Stored transition entries: the CSR's, or both factors' together.
    #[getter]
    fn nnz(&self) -> usize {
        match &self.dynamics {
            ModelDynamics::Csr(t) => t.nnz(),
            ModelDynamics::Factored(t) => t.factor_nnz().iter().sum(),
        }
    }

    /// Entries of the transition as CSR (`nnz` for a CSR model; for a
    /// factored one, the product's entries it never stores).
    #[getter]
    fn nnz_equivalent(&self) -> usize {
        match &self.dynamics {
            ModelDynamics::Csr(t) => t.nnz(),
            ModelDynamics::Factored(t) => t.nnz_equivalent(),
        }
    }

    /// The transition as CSR arrays `(indptr, indices, data)` of the
    /// `(S*A, S)` matrix, rows `s*A + a` (a factored model's product is
    /// built for this; the GIL is released meanwhile).
    fn transition_csr<'py>(&self, py: Python<'py>) -> PyResult<CsrArrays<'py>> {
        let (ip, ix, v) = py
            .detach(|| {
                let product;
                let t = match &self.dynamics {
                    ModelDynamics::Csr(t) => t,
                    ModelDynamics::Factored(f) => {
                        product = f.to_csr()?;
                        &product
                    }
                };
                Ok::<_, mdp_core::MdpError>((
                    t.indptr().iter().map(|&x| x as i64).collect::<Vec<_>>(),
                    t.indices()
                        .iter()
                        .map(|&x| i64::from(x))
                        .collect::<Vec<_>>(),
                    t.values().to_vec(),
                ))
            })
            .map_err(model_error)?;
        Ok((ip.into_pyarray(py), ix.into_pyarray(py), v.into_pyarray(py)))
    }

    /// The features as CSR arrays `(indptr, indices, data)` of the
    /// `(rows, K)` matrix (rows per state or per state-action, as
    /// `support` says), whatever their storage.
    fn features_csr<'py>(&self, py: Python<'py>) -> CsrArrays<'py> {
        let phi = &self.features;
        let (ip, ix, v) = py.detach(|| {
            let mut ip = Vec::with_capacity(phi.rows() + 1);
            let (mut ix, mut v) = (Vec::new(), Vec::new());
            ip.push(0i64);
            for r in 0..phi.rows() {
                phi.for_each_in_row(r, |k, x| {
                    ix.push(k as i64);
                    v.push(x);
                });
                ip.push(ix.len() as i64);
            }
            (ip, ix, v)
        });
        (ip.into_pyarray(py), ix.into_pyarray(py), v.into_pyarray(py))
    }

    /// Soft value iteration for `R = w . phi` (the GIL released).
    fn plan(
        &self,
        py: Python<'_>,
        weights: PyReadonlyArray1<'_, f64>,
        horizon: usize,
        discount: f64,
        stationary: bool,
    ) -> PyResult<PyPolicy> {
        let w = slice(&weights, "weights")?.to_vec();
        let phi = &self.features;
        phi.check_weights("weights", &w).map_err(model_error)?;
        let spec = if stationary {
            PlanSpec::stationary(horizon, discount, horizon)
        } else {
            PlanSpec::time_indexed(horizon).with_discount(discount)
        };
        spec.check().map_err(planner_error)?;
        let mut policy = self
            .spare
            .take(horizon, stationary)
            .unwrap_or_else(Policy::empty);
        py.detach(|| {
            let planner = SoftPlanner::new(spec, Par::Rayon);
            let reward = phi.reward(&w);
            with_dynamics!(self, |t| planner.plan_into(t, &reward, &mut policy))
        })
        .map_err(planner_error)?;
        Ok(PyPolicy {
            policy,
            discount,
            spare: Arc::downgrade(&self.spare),
        })
    }

    /// Frees the buffers kept from the last dropped policy (at most one
    /// policy's `h x S x A` probabilities and `h x S` values) and the
    /// forward pass's workspace.
    fn release_memory(&self) {
        if let Ok(mut slot) = self.spare.policy.lock() {
            *slot = None;
        }
        if let Ok(mut slot) = self.spare.forward.lock() {
            *slot = None;
        }
    }

    /// Bytes held by the kept buffers of the last dropped policy and the
    /// forward pass's workspace.
    #[getter]
    fn spare_bytes(&self) -> usize {
        let policy = self
            .spare
            .policy
            .lock()
            .ok()
            .and_then(|p| p.as_ref().map(Policy::memory_bytes))
            .unwrap_or(0);
        let forward = self
            .spare
            .forward
            .lock()
            .ok()
            .and_then(|f| f.as_ref().map(feature_expect::ForwardPass::memory_bytes))
            .unwrap_or(0);
        policy + forward
    }

    /// Feature expectations `(M, K)` of `policy` from each row of `starts`
    /// `(M, S)`, discounted by the policy's discount.
    fn feature_expectations<'py>(
        &self,
        py: Python<'py>,
        policy: &PyPolicy,
        starts: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (mu, _) = self.push(py, policy, starts, false)?;
        let k = self.features.n_features();
        let m = mu.len() / k.max(1);
        mu.into_pyarray(py).reshape([m, k])
    }

    /// State-action visitation `(M, S*A)`: `sum_t P(s_t = s, a_t = a)` from
    /// each row of `starts`.
    fn visitation<'py>(
        &self,
        py: Python<'py>,
        policy: &PyPolicy,
        starts: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (_, d) = self.push(py, policy, starts, true)?;
        let sa = self.n_states() * self.n_actions();
        let m = d.len() / sa.max(1);
        d.into_pyarray(py).reshape([m, sa])
    }
}

impl PyModel {
    fn from_mdp(mdp: Mdp) -> Self {
        let (transition, features) = mdp.into_parts();
        PyModel {
            dynamics: ModelDynamics::Csr(transition),
            features,
            spare: Arc::default(),
        }
    }

    /// A factored model (its features already checked against it).
    fn factored(transition: FactoredTransition, features: Features) -> Self {
        PyModel {
            dynamics: ModelDynamics::Factored(transition),
            features,
            spare: Arc::default(),
        }
    }

    /// One forward pass from the rows of `starts`: the flattened feature
    /// expectations and, if asked, the flattened visitation.
    fn push(
        &self,
        py: Python<'_>,
        policy: &PyPolicy,
        starts: PyReadonlyArray2<'_, f64>,
        with_visitation: bool,
    ) -> PyResult<(Vec<f64>, Vec<f64>)> {
        let s_n = self.n_states();
        let starts = start_rows(&starts.as_array(), s_n)?;
        let phi = &self.features;
        let pi = &policy.policy;
        let discount = policy.discount;
        py.detach(|| {
            let refs: Vec<&StartDistribution> = starts.iter().collect();
            // State visitation suffices for per-state features (the
            // learners' choice too); state-action only when it is asked for.
            let granularity = if with_visitation {
                feature_expect::Granularity::StateAction
            } else {
                feature_expect::Granularity::for_features(&[phi])
            };
            let mut forward = self.spare.take_forward();
            forward.set_granularity(granularity);
            let occ = with_dynamics!(self, |t| forward.occupancy(t, pi, &refs, discount));
            self.spare.put_forward(forward);
            let occ = occ.map_err(|e| e.to_string())?;
            let mu = feature_expect::feature_expectations(&occ, phi, Par::Rayon)
                .map_err(|e| e.to_string())?;
            let visitation = if with_visitation {
                (0..starts.len())
                    .flat_map(|m| occ.state_action(m))
                    .collect()
            } else {
                Vec::new()
            };
            Ok::<_, String>((mu.concat(), visitation))
        })
        .map_err(ModelError::new_err)
    }
}

fn indices_usize(v: &[i64], what: &str) -> PyResult<Vec<usize>> {
    indices::<usize>(v, what, i64::MAX)
}

/// Start distributions from the rows of `a` `(M, S)`.
fn start_rows(a: &ArrayView2<'_, f64>, s_n: usize) -> PyResult<Vec<StartDistribution>> {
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
            StartDistribution::new(r.to_vec(), s_n)
                .map_err(|e| ModelError::new_err(format!("start distribution {i}: {e}")))
        })
        .collect()
}

/// A planned policy. `probs` and `values` are read-only NumPy arrays over
/// the policy's own buffers (no copy); they keep the policy alive.
#[pyclass(frozen, module = "irlf._irlf", name = "Policy")]
pub struct PyPolicy {
    policy: Policy,
    discount: f64,
    /// Where the buffers go when Python drops the policy: the planning
    /// model's spare (nothing if the model is gone or the policy came from
    /// a fit).
    spare: Weak<Spare>,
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
fn borrowed<'py, D: numpy::ndarray::Dimension>(
    view: numpy::ndarray::ArrayView<'_, f64, D>,
    owner: &Bound<'py, PyPolicy>,
) -> PyResult<Bound<'py, numpy::PyArray<f64, D>>> {
    // SAFETY: the data lives in the `Policy` of `owner`, a frozen pyclass
    // with no method that mutates or moves its buffers; the array holds a
    // reference to `owner` (its base object), so the buffers outlive it.
    let a = unsafe { numpy::PyArray::borrow_from_array(&view, owner.clone().into_any()) };
    a.call_method(
        "setflags",
        (),
        Some(&[("write", false)].into_py_dict(owner.py())?),
    )?;
    Ok(a)
}

use pyo3::types::IntoPyDict;

#[pymethods]
impl PyPolicy {
    /// `pi_t(a | s)`: `(h, S, A)`, or `(S, A)` for a stationary policy.
    #[getter]
    fn probs<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, pyo3::PyAny>> {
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
    fn values<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, pyo3::PyAny>> {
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
    fn horizon(&self) -> usize {
        self.policy.horizon()
    }

    /// Whether the policy is stationary.
    #[getter]
    fn stationary(&self) -> bool {
        self.policy.is_stationary()
    }

    /// The discount it was planned with.
    #[getter]
    fn discount(&self) -> f64 {
        self.discount
    }
}

/// Demonstrations: `mu~` and the start distribution (and the trajectories,
/// when given).
#[pyclass(frozen, module = "irlf._irlf", name = "Demonstrations")]
pub struct PyDemos {
    demos: Demonstrations,
}

#[pymethods]
impl PyDemos {
    /// From known feature expectations and a start distribution `(S,)`.
    #[staticmethod]
    fn from_expectations(
        model: &PyModel,
        feature_expectations: PyReadonlyArray1<'_, f64>,
        start: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<Self> {
        let s_n = model.n_states();
        let start = StartDistribution::new(slice(&start, "start")?.to_vec(), s_n)
            .map_err(|e| ModelError::new_err(format!("start: {e}")))?;
        let mu = slice(&feature_expectations, "feature_expectations")?.to_vec();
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
    fn from_trajectories(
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
            let sv = indices::<u32>(&sr.to_vec(), &format!("states[{i}]"), u32::MAX as i64)?;
            let av = indices::<u32>(&ar.to_vec(), &format!("actions[{i}]"), u32::MAX as i64)?;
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
    fn feature_expectations<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.demos.mu_tilde())
    }

    /// The start distribution `(S,)`.
    #[getter]
    fn start<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.demos.start().probs())
    }

    /// Number of trajectories (0 when built from expectations).
    #[getter]
    fn n_trajectories(&self) -> usize {
        self.demos.dataset().map_or(0, |d| d.trajectories().len())
    }
}

/// The observer of a fit from Python: checks for Ctrl-C and calls the
/// callback between iterations (taking the GIL only then).
struct PyObserver {
    callback: Option<Py<PyAny>>,
    error: Option<PyErr>,
    stop: bool,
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

/// MCE IRL (`failures = None`) or IRLF. `optimizer` is `"fixed"`, `"adam"`
/// or `"lbfgs"`; `lam` is `(initial, decay, min)` (decay 1: fixed
/// `lambda = initial`); `l2` the L2 penalty on `w^D`; `return_last` returns
/// the last iterate rather than the best; `adam_relative` measures Adam's
/// step in units of the initial gradient's max-norm (`None`: for IRLF
/// only). Returns a dict: `weights`,
/// `weights_failure`, `history` (a dict of arrays), `stop` (a sentence),
/// `stop_reason` (a short name), `failure` (a sentence, or `None`),
/// `best_iteration`, `returned_iteration`, `planner_calls`, `policy`.
#[pyfunction]
#[pyo3(signature = (model, demos, failures, horizon, learning_rate, max_iter, tol, dual_tol, max_planner_calls, optimizer, adam, lam, discount, callback, l2 = 0.0, return_last = false, adam_relative = None))]
#[allow(clippy::too_many_arguments)]
fn fit<'py>(
    py: Python<'py>,
    model: &PyModel,
    demos: &PyDemos,
    failures: Option<&PyDemos>,
    horizon: usize,
    learning_rate: f64,
    max_iter: usize,
    tol: f64,
    dual_tol: f64,
    max_planner_calls: Option<usize>,
    optimizer: &str,
    adam: (f64, f64, f64, f64),
    lam: (f64, f64, f64),
    discount: f64,
    callback: Option<Py<PyAny>>,
    l2: f64,
    return_last: bool,
    adam_relative: Option<bool>,
) -> PyResult<Bound<'py, PyDict>> {
    let optimizer = match optimizer {
        "fixed" => Optimizer::Fixed,
        "adam" => Optimizer::Adam(Adam {
            step: adam.0,
            beta1: adam.1,
            beta2: adam.2,
            epsilon: adam.3,
            scale: match adam_relative {
                None => irl_maxent::AdamScale::Auto,
                Some(true) => irl_maxent::AdamScale::Relative,
                Some(false) => irl_maxent::AdamScale::Absolute,
            },
        }),
        "lbfgs" => Optimizer::Lbfgs(Lbfgs::default()),
        other => {
            return Err(ConfigError::new_err(format!(
                "optimizer must be 'fixed', 'adam' or 'lbfgs', not {other:?}"
            )))
        }
    };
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
    let mut observer = PyObserver {
        callback,
        error: None,
        stop: false,
    };
    let d = &demos.demos;
    let result = py.detach(|| match failures {
        None => with_dynamics!(model, |t| MaxEntIrl::new(learn).fit_with(
            t,
            phi,
            d,
            &[],
            &mut observer
        )),
        Some(f) => {
            let lambda = if lam.1 == 1.0 {
                Lambda::Fixed(lam.0)
            } else {
                Lambda::Annealed {
                    initial: lam.0,
                    decay: lam.1,
                    min: lam.2,
                }
            };
            let irlf = Irlf::new(IrlfConfig { learn, lambda });
            let failures = Some(Failures::new(phi, &f.demos));
            with_dynamics!(model, |t| irlf.fit_with(
                t,
                phi,
                d,
                failures,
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
    if failures.is_some() {
        history.set_item(
            "lambda",
            col(&|r| r.lambda.unwrap_or(f64::NAN)).into_pyarray(py),
        )?;
        let wf: Vec<f64> = fit
            .history
            .iter()
            .flat_map(|r| r.weights_failure.clone().unwrap_or_default())
            .collect();
        history.set_item("weights_failure", wf.into_pyarray(py).reshape([n, k])?)?;
    }
    out.set_item("weights", fit.weights.clone().into_pyarray(py))?;
    out.set_item(
        "weights_failure",
        fit.weights_failure.clone().map(|w| w.into_pyarray(py)),
    )?;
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
                spare: Weak::new(),
            },
        )?,
    )?;
    Ok(out)
}

/// A model with its ground-truth `w^D` and `w^F`.
type Domain<'py> = (
    PyModel,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
);

/// A model from an `.npz` bundle, read by the same loader as the `irlf`
/// command (`mdp-io`: headers first, each array decoded within its
/// declared size and the decoded-size limit, `max_decoded_bytes` or the
/// `IRLF_MAX_DECODED_BYTES` variable, 4 GiB by default).
#[pyfunction]
#[pyo3(signature = (path, max_decoded_bytes=None))]
fn read_bundle(
    py: Python<'_>,
    path: std::path::PathBuf,
    max_decoded_bytes: Option<u64>,
) -> PyResult<PyModel> {
    let limits = match max_decoded_bytes {
        Some(0) => {
            return Err(ConfigError::new_err(
                "max_decoded_bytes = 0: expected a positive number of bytes",
            ))
        }
        Some(b) => mdp_io::Limits {
            max_decoded_bytes: b,
        },
        None => mdp_io::Limits::from_env().map_err(|e| ConfigError::new_err(e.to_string()))?,
    };
    let mdp = py
        .detach(|| mdp_io::bundle::read_bundle(&path, &limits))
        .map_err(model_error)?;
    Ok(PyModel::from_mdp(mdp))
}

/// A built-in domain as `(model, w_d, w_f)`: `"grid"` (with `scenario`
/// `contrasting`, `overlapping` or `complementary`) or `"factory"`.
#[pyfunction]
#[pyo3(signature = (name, scenario=None))]
fn builtin<'py>(py: Python<'py>, name: &str, scenario: Option<&str>) -> PyResult<Domain<'py>> {
    let (mdp, w_d, w_f) = match name {
        "grid" => {
            let scenario = scenario.unwrap_or("contrasting");
            let Some((_, d, f)) = domains_grid::SCENARIOS.iter().find(|s| s.0 == scenario) else {
                return Err(ConfigError::new_err(format!(
                    "unknown gridworld scenario {scenario:?} (contrasting, overlapping, complementary)"
                )));
            };
            let g = domains_grid::Grid::default();
            let n = g.n_features() / 4;
            (
                g.build().map_err(model_error)?,
                domains_grid::weights(d, n).map_err(model_error)?,
                domains_grid::weights(f, n).map_err(model_error)?,
            )
        }
        "factory" => {
            if let Some(s) = scenario.filter(|s| *s != "factory") {
                return Err(ConfigError::new_err(format!(
                    "the factory has one scenario, `factory`, not {s:?}"
                )));
            }
            (
                domains_factory::build(Default::default()).map_err(model_error)?,
                domains_factory::W_D.to_vec(),
                domains_factory::W_F.to_vec(),
            )
        }
        other => {
            return Err(ConfigError::new_err(format!(
                "unknown domain {other:?} (grid, factory)"
            )))
        }
    };
    Ok((
        PyModel::from_mdp(mdp),
        w_d.into_pyarray(py),
        w_f.into_pyarray(py),
    ))
}

/// The social-navigation domain of section 4.3 on its synthetic stand-in:
/// the factored model built from the generated runs, the runs of D and F
/// as `(N, T)` state and action arrays, and the ground truth `w^D*`, `w^F*`
/// (MCE IRL on D and on F, as `cargo xtask reproduce` learns it).
#[pyclass(frozen, module = "irlf._irlf", name = "SocialNav")]
pub struct PySocialNav {
    settings: domains_socialnav::Settings,
    d: Dataset,
    f: Dataset,
    /// What each run of D and of F demonstrates (`RunKind::key`).
    kinds: [Vec<&'static str>; 2],
    model: Py<PyModel>,
}

fn socialnav_error(e: domains_socialnav::Error) -> PyErr {
    match e {
        domains_socialnav::Error::Setting { .. } => ConfigError::new_err(e.to_string()),
        domains_socialnav::Error::Learn(e) => irl_error(e),
        e => ModelError::new_err(e.to_string()),
    }
}

/// `(states, actions)` of a dataset as `(N, T)` int64 arrays (every run of
/// the domain has the horizon's `T` decisions).
fn runs_arrays<'py>(py: Python<'py>, data: &Dataset, horizon: usize) -> PyResult<RunArrays<'py>> {
    let n = data.len();
    let mut states = Vec::with_capacity(n * horizon);
    let mut actions = Vec::with_capacity(n * horizon);
    for t in data.trajectories() {
        if t.len() != horizon {
            return Err(ModelError::new_err(format!(
                "a run has {} decisions, not the horizon's {horizon}",
                t.len()
            )));
        }
        states.extend(t.states.iter().map(|&x| i64::from(x)));
        actions.extend(t.actions.iter().map(|&x| i64::from(x)));
    }
    Ok((
        states.into_pyarray(py).reshape([n, horizon])?,
        actions.into_pyarray(py).reshape([n, horizon])?,
    ))
}

#[pymethods]
impl PySocialNav {
    /// The model (factored transition, 1,401 state-action features).
    #[getter]
    fn model(&self, py: Python<'_>) -> Py<PyModel> {
        self.model.clone_ref(py)
    }

    /// Decisions per run and the planners' horizon.
    #[getter]
    fn horizon(&self) -> usize {
        self.settings.data.horizon
    }

    /// Cells per side of the robot's and the person's grids.
    #[getter]
    fn grid(&self) -> usize {
        self.settings.grid.n
    }

    /// The robot cell `rx * n + ry` that holds the target; states are
    /// numbered `s = r * n_P + p` with `n_P = n^2 * 16` person states, so
    /// the target's states are `target_cell * n_P` up to the next cell's.
    #[getter]
    fn target_cell(&self) -> usize {
        self.settings.grid.target_cell()
    }

    /// The robot cells of the target region `R_T` (centres within 0.5 m of
    /// the target), increasing: "at the target" everywhere in the domain.
    #[getter]
    fn target_region(&self) -> Vec<usize> {
        self.settings.grid.target_region()
    }

    /// Planner calls at most of each ground-truth fit.
    #[getter]
    fn ground_truth_planner_calls(&self) -> usize {
        self.settings.ground_truth_planner_calls
    }

    /// Person states `n_P = n^2 * 16` (cell and one of 16 modes).
    #[getter]
    fn n_person_states(&self) -> usize {
        self.settings.grid.n_person()
    }

    /// The seed of the generated runs and of the protocol's draws (the
    /// presets take one seed for both).
    #[getter]
    fn seed(&self) -> u64 {
        self.settings.seed
    }

    /// The protocol learners' fixed step, or `None` when the reproduction
    /// chooses it from the data.
    #[getter]
    fn learning_rate(&self) -> Option<f64> {
        self.settings.learning_rate
    }

    /// The ground-truth fits' tolerance on the max-norm feature mismatch.
    #[getter]
    fn ground_truth_tolerance(&self) -> f64 {
        self.settings.ground_truth_tolerance
    }

    /// The ground-truth fits' L2 penalty.
    #[getter]
    fn ground_truth_l2(&self) -> f64 {
        self.settings.ground_truth_l2
    }

    /// Iterates at most of each ground-truth fit (MCE IRL with L-BFGS).
    #[getter]
    fn ground_truth_iterations(&self) -> usize {
        self.settings.ground_truth_iterations
    }

    /// The successful runs D as `(states, actions)`, each `(N, T)`.
    fn runs_d<'py>(&self, py: Python<'py>) -> PyResult<RunArrays<'py>> {
        runs_arrays(py, &self.d, self.settings.data.horizon)
    }

    /// The failed runs F as `(states, actions)`, each `(N, T)`.
    fn runs_f<'py>(&self, py: Python<'py>) -> PyResult<RunArrays<'py>> {
        runs_arrays(py, &self.f, self.settings.data.horizon)
    }

    /// What each run of D (`"d"`) or F (`"f"`) demonstrates: `expert`,
    /// `run_into`, `follow` or `block`, in the order of `runs_d` / `runs_f`.
    fn run_kinds(&self, which: &str) -> PyResult<Vec<&'static str>> {
        match which {
            "d" => Ok(self.kinds[0].clone()),
            "f" => Ok(self.kinds[1].clone()),
            other => Err(ConfigError::new_err(format!(
                "which must be 'd' or 'f', not {other:?}"
            ))),
        }
    }

    /// `n` start states drawn from the simulator's start distribution
    /// (a ChaCha8 stream from `seed`), as the protocol draws its starts:
    /// `draw_starts(100, nav.seed)` are the reproduction's test starts.
    fn draw_starts<'py>(&self, py: Python<'py>, n: usize, seed: u64) -> Bound<'py, PyArray1<i64>> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        domains_socialnav::draw_start_states(&self.settings.grid, n, &mut rng)
            .into_iter()
            .map(i64::from)
            .collect::<Vec<_>>()
            .into_pyarray(py)
    }

    /// What `policy` does from each of `starts`: `per_start` seeded
    /// rollouts in the model (the GIL released). A dict of per-start arrays
    /// (`reach`, `contact`, `walker_path`, `reach_without_contact`: rates
    /// over the rollouts; `min_distance_m`: the mean closest robot-person
    /// distance) and `summary`, their means under the keys of the
    /// reproduction's `summary.json`.
    #[pyo3(signature = (policy, starts, per_start=20, seed=0))]
    fn behaviour<'py>(
        &self,
        py: Python<'py>,
        policy: &PyPolicy,
        starts: PyReadonlyArray1<'py, i64>,
        per_start: usize,
        seed: u64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let model = self.model.get();
        let (s_n, a_n) = (model.n_states(), model.n_actions());
        let pi = &policy.policy;
        if pi.n_states() != s_n || pi.n_actions() != a_n {
            return Err(ModelError::new_err(format!(
                "the policy has {} states and {} actions; the model {s_n} and {a_n}",
                pi.n_states(),
                pi.n_actions()
            )));
        }
        if per_start == 0 {
            return Err(ConfigError::new_err("per_start must be at least 1"));
        }
        let starts = indices::<u32>(slice(&starts, "starts")?, "starts", s_n as i64 - 1)?;
        if starts.is_empty() {
            return Err(ModelError::new_err("starts is empty"));
        }
        let ModelDynamics::Factored(transition) = &model.dynamics else {
            return Err(ModelError::new_err(
                "the social-navigation model is not factored",
            ));
        };
        let grid = &self.settings.grid;
        let stats = py.detach(|| {
            domains_socialnav::behaviour(grid, transition, pi, &starts, per_start, seed)
        });
        let out = PyDict::new(py);
        let summary = PyDict::new(py);
        for (k, v) in stats.summary() {
            summary.set_item(k, v)?;
        }
        out.set_item("reach", stats.reach.into_pyarray(py))?;
        out.set_item("contact", stats.contact.into_pyarray(py))?;
        out.set_item("walker_path", stats.path.into_pyarray(py))?;
        out.set_item(
            "reach_without_contact",
            stats.reach_without_contact.into_pyarray(py),
        )?;
        out.set_item("min_distance_m", stats.min_distance.into_pyarray(py))?;
        out.set_item("summary", summary)?;
        Ok(out)
    }

    /// `(w_d, w_f, info)`: the ground truth, learned (the GIL released;
    /// Ctrl-C interrupts it between iterations and caches nothing) or read
    /// from `cache_dir` when a run with the same configuration left it
    /// there (the reproduction keeps it in `results/socialnav/cache`).
    /// `info` holds `mismatch_d`, `mismatch_f` (max-norm feature mismatch
    /// of each fit), `converged` (both fits reached the tolerance on the
    /// penalised gradient), `planner_calls_d`, `planner_calls_f`, `stop_d`,
    /// `stop_f`, `key` and `cached`.
    #[pyo3(signature = (cache_dir=None))]
    fn ground_truth<'py>(
        &self,
        py: Python<'py>,
        cache_dir: Option<std::path::PathBuf>,
    ) -> PyResult<GroundTruthArrays<'py>> {
        let model = self.model.get();
        let ModelDynamics::Factored(transition) = &model.dynamics else {
            return Err(ModelError::new_err(
                "the social-navigation model is not factored",
            ));
        };
        let input = domains_socialnav::GroundTruthInput {
            settings: &self.settings,
            transition,
            features: &model.features,
            d: &self.d,
            f: &self.f,
        };
        let mut signal: Option<PyErr> = None;
        let result = py.detach(|| {
            let mut interrupt = || {
                Python::attach(|py| match py.check_signals() {
                    Ok(()) => false,
                    Err(e) => {
                        signal = Some(e);
                        true
                    }
                })
            };
            domains_socialnav::ground_truth_of(
                &input,
                cache_dir.as_deref(),
                &experiment::domain::Silent,
                &mut interrupt,
            )
        });
        if let Some(e) = signal {
            return Err(e);
        }
        let (gt, cached) = result.map_err(socialnav_error)?;
        let info = PyDict::new(py);
        info.set_item("mismatch_d", gt.mismatch_d())?;
        info.set_item("mismatch_f", gt.mismatch_f())?;
        info.set_item("converged", gt.converged())?;
        info.set_item("planner_calls_d", gt.fit_d.planner_calls)?;
        info.set_item("planner_calls_f", gt.fit_f.planner_calls)?;
        info.set_item("stop_d", gt.fit_d.stop.clone())?;
        info.set_item("stop_f", gt.fit_f.stop.clone())?;
        info.set_item("key", gt.key)?;
        info.set_item("cached", cached)?;
        Ok((gt.w_d.into_pyarray(py), gt.w_f.into_pyarray(py), info))
    }
}

/// Generates the social-navigation domain's runs and builds its model
/// (the GIL released): preset `"full"` (15 x 15 cells, 810,000 states) or
/// `"quick"` (9 x 9, 104,976), optionally on another grid, with another
/// budget of ground-truth iterates or another ground-truth tolerance.
#[pyfunction]
#[pyo3(signature = (preset="full", seed=2016, grid=None, ground_truth_iterations=None, ground_truth_tolerance=None))]
fn socialnav(
    py: Python<'_>,
    preset: &str,
    seed: u64,
    grid: Option<usize>,
    ground_truth_iterations: Option<usize>,
    ground_truth_tolerance: Option<f64>,
) -> PyResult<PySocialNav> {
    let mut settings = match preset {
        "full" => domains_socialnav::Settings::full(seed),
        "quick" => domains_socialnav::Settings::quick(seed),
        other => {
            return Err(ConfigError::new_err(format!(
                "preset must be 'full' or 'quick', not {other:?}"
            )))
        }
    };
    if let Some(n) = grid {
        settings.grid.n = n;
    }
    if let Some(k) = ground_truth_iterations {
        settings.ground_truth_iterations = k;
    }
    if let Some(t) = ground_truth_tolerance {
        settings.ground_truth_tolerance = t;
    }
    let (built, d, f) = py
        .detach(|| {
            let built = domains_socialnav::build(&settings)?;
            let d = built.dataset(&built.d)?;
            let f = built.dataset(&built.f)?;
            Ok::<_, domains_socialnav::Error>((built, d, f))
        })
        .map_err(socialnav_error)?;
    let kinds = [&built.d, &built.f].map(|runs| runs.iter().map(|r| r.kind.key()).collect());
    let domains_socialnav::Built {
        settings,
        transition,
        features,
        ..
    } = built;
    let model = Py::new(py, PyModel::factored(transition, features))?;
    Ok(PySocialNav {
        settings,
        d,
        f,
        kinds,
        model,
    })
}

/// The module `irlf._irlf`.
#[pymodule]
fn _irlf(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyModel>()?;
    m.add_class::<PyPolicy>()?;
    m.add_class::<PyDemos>()?;
    m.add_function(wrap_pyfunction!(fit, m)?)?;
    m.add_function(wrap_pyfunction!(builtin, m)?)?;
    m.add_function(wrap_pyfunction!(read_bundle, m)?)?;
    m.add_class::<PySocialNav>()?;
    m.add_function(wrap_pyfunction!(socialnav, m)?)?;
    let py = m.py();
    m.add("Error", py.get_type::<Error>())?;
    m.add("ModelError", py.get_type::<ModelError>())?;
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    Ok(())
}
