//! `_irlf.Model`: a CSR or factored transition with its features, and the
//! buffers of its last dropped policy.

use mdp_core::{
    AnyTransition, FactoredTransition, Features, Mdp, Par, StartDistribution, Support, Transition,
};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2,
    PyUntypedArrayMethods,
};
use std::sync::{Arc, Mutex};

use pyo3::prelude::*;
use pyo3::types::PyDict;
use soft_planner::{PlanSpec, Policy, SoftPlanner};

use crate::convert::{copied, indices, indices_usize, reserved, slice, start_rows};
use crate::errors::{model_error, planner_error, Error, ModelError};
use crate::policy::PyPolicy;

/// A model: a validated transition (CSR with rows `s*A + a`, or factored as
/// the social-navigation domain builds it) and a feature map, with the
/// buffers of its last dropped policy kept for the next plan.
#[pyclass(frozen, module = "irlf._irlf", name = "Model")]
pub struct PyModel {
    pub(crate) dynamics: AnyTransition,
    pub(crate) features: Features,
    pub(crate) spare: Arc<Spare>,
}

/// CSR arrays `(indptr, indices, data)` handed to Python.
pub(crate) type CsrArrays<'py> = (
    Bound<'py, PyArray1<i64>>,
    Bound<'py, PyArray1<i64>>,
    Bound<'py, PyArray1<f64>>,
);

/// `(w_d, w_f, info)` of a ground truth.
pub(crate) type GroundTruthArrays<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyDict>,
);

/// Runs as `(states, actions)`, each `(N, T)`.
pub(crate) type RunArrays<'py> = (Bound<'py, PyArray2<i64>>, Bound<'py, PyArray2<i64>>);

/// Evaluates `$body` with `$t` bound to the model's transition as its
/// concrete type ([`mdp_core::with_transition!`]), so that the planner's and
/// forward pass's kernels stay monomorphised for each storage.
macro_rules! with_dynamics {
    ($model:expr, |$t:ident| $body:expr) => {
        mdp_core::with_transition!(&$model.dynamics, |$t| $body)
    };
}
pub(crate) use with_dynamics;

/// The buffers of the model's last dropped policy. A policy gives its
/// buffers back when Python drops it (its arrays hold it alive until then),
/// and the next `plan` of the same shape writes into them instead of
/// taking `h x S x A` fresh values from the system, whose page faults and
/// zeroing cost as much as a third of a plan at 10^5 states and more.
/// At most one policy's buffers are kept; `Model.release_memory` frees them.
/// The forward pass's workspace (its per-chunk scatter buffers, `4 x S`
/// values and more) is kept the same way between calls.
#[derive(Default)]
pub(crate) struct Spare {
    pub(crate) policy: Mutex<Option<Policy>>,
    pub(crate) forward: Mutex<Option<feature_expect::ForwardPass>>,
}

impl Spare {
    /// The spare policy if it has the shape of the plan asked for.
    /// The kept forward-pass workspace, or a new one.
    pub(crate) fn take_forward(&self) -> feature_expect::ForwardPass {
        self.forward
            .lock()
            .ok()
            .and_then(|mut f| f.take())
            .unwrap_or_else(|| feature_expect::ForwardPass::new(Par::Rayon))
    }

    /// Keeps `forward` for the next call.
    pub(crate) fn put_forward(&self, forward: feature_expect::ForwardPass) {
        if let Ok(mut slot) = self.forward.lock() {
            *slot = Some(forward);
        }
    }

    pub(crate) fn take(&self, horizon: usize, stationary: bool) -> Option<Policy> {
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
    pub(crate) fn new(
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
    pub(crate) fn n_states(&self) -> usize {
        self.dynamics.n_states()
    }

    /// Number of actions.
    #[getter]
    pub(crate) fn n_actions(&self) -> usize {
        self.dynamics.n_actions()
    }

    /// Number of features.
    #[getter]
    pub(crate) fn n_features(&self) -> usize {
        self.features.n_features()
    }

    /// `"per-state"` or `"per-state-action"`.
    #[getter]
    pub(crate) fn support(&self) -> &'static str {
        self.features.support().name()
    }

    /// `"csr"` or `"factored"`.
    #[getter]
    pub(crate) fn kind(&self) -> &'static str {
        self.dynamics.kind()
    }

    /// Stored transition entries: the CSR's, or both factors' together.
    #[getter]
    pub(crate) fn nnz(&self) -> usize {
        self.dynamics.nnz()
    }

    /// Entries of the transition as CSR (`nnz` for a CSR model; for a
    /// factored one, the product's entries it never stores).
    #[getter]
    pub(crate) fn nnz_equivalent(&self) -> usize {
        self.dynamics.nnz_equivalent()
    }

    /// The transition as CSR arrays `(indptr, indices, data)` of the
    /// `(S*A, S)` matrix, rows `s*A + a` (a factored model's product is
    /// built for this; the GIL is released meanwhile).
    pub(crate) fn transition_csr<'py>(&self, py: Python<'py>) -> PyResult<CsrArrays<'py>> {
        let (ip, ix, v) = py
            .detach(|| {
                let t = self.dynamics.to_csr()?;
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
    pub(crate) fn features_csr<'py>(&self, py: Python<'py>) -> CsrArrays<'py> {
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
    pub(crate) fn plan(
        &self,
        py: Python<'_>,
        weights: PyReadonlyArray1<'_, f64>,
        horizon: usize,
        discount: f64,
        stationary: bool,
    ) -> PyResult<PyPolicy> {
        let w = copied(slice(&weights, "weights")?, "weights")?;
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
            has_values: true,
            spare: Arc::downgrade(&self.spare),
        })
    }

    /// Frees the buffers kept from the last dropped policy (at most one
    /// policy's `h x S x A` probabilities and `h x S` values) and the
    /// forward pass's workspace.
    pub(crate) fn release_memory(&self) {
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
    pub(crate) fn spare_bytes(&self) -> usize {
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
    pub(crate) fn feature_expectations<'py>(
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

    /// State marginals `(M, h + 1, S)`: `P(s_t = s)` from each row of
    /// `starts` for `t = 0, ..., h` (the state after the last action
    /// included), undiscounted.
    pub(crate) fn state_marginals<'py>(
        &self,
        py: Python<'py>,
        policy: &PyPolicy,
        starts: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, numpy::PyArray3<f64>>> {
        let s_n = self.n_states();
        let starts = start_rows(&starts.as_array(), s_n)?;
        let pi = &policy.policy;
        let m = py
            .detach(|| {
                let refs: Vec<&StartDistribution> = starts.iter().collect();
                let mut forward = self.spare.take_forward();
                let m = with_dynamics!(self, |t| forward.state_marginals(t, pi, &refs));
                self.spare.put_forward(forward);
                m
            })
            .map_err(model_error)?;
        m.into_pyarray(py)
            .reshape([starts.len(), pi.horizon() + 1, s_n])
    }

    /// `n` episodes of `policy` from `start` `(S,)`, seeded: `(states (n,
    /// h + 1), actions (n, h))`, int64.
    pub(crate) fn sample<'py>(
        &self,
        py: Python<'py>,
        policy: &PyPolicy,
        start: PyReadonlyArray1<'py, f64>,
        n: usize,
        seed: u64,
    ) -> PyResult<RunArrays<'py>> {
        let s_n = self.n_states();
        let start = StartDistribution::new(copied(slice(&start, "start")?, "start")?, s_n)
            .map_err(|e| ModelError::new_err(format!("start: {e}")))?;
        let pi = &policy.policy;
        let ep = py
            .detach(|| with_dynamics!(self, |t| pi.sample(t, &start, n, seed, Par::Rayon)))
            .map_err(planner_error)?;
        let h = ep.horizon;
        let wide = |v: Vec<u32>, what: &str| -> PyResult<Vec<i64>> {
            let mut out = reserved(v.len(), what)?;
            out.extend(v.into_iter().map(i64::from));
            Ok(out)
        };
        let states = wide(ep.states, "the sampled states")?
            .into_pyarray(py)
            .reshape([n, h + 1])?;
        let actions = wide(ep.actions, "the sampled actions")?
            .into_pyarray(py)
            .reshape([n, h])?;
        Ok((states, actions))
    }

    /// `P(s_next | s, a)`.
    pub(crate) fn probability(&self, s: usize, a: usize, s_next: usize) -> PyResult<f64> {
        let (s_n, a_n) = (self.n_states(), self.n_actions());
        if s >= s_n || s_next >= s_n || a >= a_n {
            return Err(ModelError::new_err(format!(
                "probability({s}, {a}, {s_next}): the model has {s_n} states and {a_n} actions"
            )));
        }
        Ok(with_dynamics!(self, |t| mdp_core::Dynamics::probability(
            t, s, a, s_next
        )))
    }

    /// The reward `w . phi` of every row of the features: `(S,)` per state
    /// or `(S*A,)` per state-action (rows `s*A + a`).
    pub(crate) fn reward<'py>(
        &self,
        py: Python<'py>,
        weights: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let w = slice(&weights, "weights")?;
        self.features
            .check_weights("weights", w)
            .map_err(model_error)?;
        let mut out = reserved(self.features.rows(), "the reward")?;
        out.resize(self.features.rows(), 0.0);
        py.detach(|| self.features.reward_into(w, &mut out));
        Ok(out.into_pyarray(py))
    }

    /// A policy from its probabilities, laid out `t * S * A + s * A + a`
    /// (`horizon` steps, or one stationary step applied `horizon` times),
    /// each row checked to be a distribution (within 1e-9). It has no soft
    /// values.
    pub(crate) fn policy_from_probs(
        &self,
        probs: PyReadonlyArray1<'_, f64>,
        horizon: usize,
        stationary: bool,
        discount: f64,
    ) -> PyResult<PyPolicy> {
        if !(discount > 0.0 && discount <= 1.0) {
            return Err(planner_error(soft_planner::PlannerError::InvalidDiscount {
                discount,
            }));
        }
        let p = copied(slice(&probs, "probs")?, "probs")?;
        let policy = Policy::from_probs(self.n_states(), self.n_actions(), horizon, stationary, p)
            .map_err(planner_error)?;
        Ok(PyPolicy {
            policy,
            discount,
            has_values: false,
            spare: std::sync::Weak::new(),
        })
    }

    /// State-action visitation `(M, S*A)`: `sum_t P(s_t = s, a_t = a)` from
    /// each row of `starts`.
    pub(crate) fn visitation<'py>(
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
    pub(crate) fn from_mdp(mdp: Mdp) -> Self {
        let (transition, features) = mdp.into_parts();
        PyModel {
            dynamics: transition.into(),
            features,
            spare: Arc::default(),
        }
    }

    /// A factored model (its features already checked against it).
    pub(crate) fn factored(transition: FactoredTransition, features: Features) -> Self {
        PyModel {
            dynamics: transition.into(),
            features,
            spare: Arc::default(),
        }
    }

    /// One forward pass from the rows of `starts`: the flattened feature
    /// expectations and, if asked, the flattened visitation.
    pub(crate) fn push(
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
