//! The learning loop shared by MCE IRL and IRLF: history, observers and the
//! hook ([`Auxiliary`]) through which IRLF adds its closed-form multiplier.

use mdp_core::{Dynamics, Features, StartDistribution};
use serde::{Deserialize, Serialize};
use soft_planner::Policy;

use crate::config::LearnConfig;
use crate::demos::Demonstrations;
use crate::error::Result;
use crate::evaluator::Evaluator;

/// What one iteration saw: the weights it planned with and the statistics of
/// the resulting policy.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IterationRecord {
    /// Iteration index, from 0.
    pub iteration: usize,
    /// `w^D` the policy was planned with.
    pub weights: Vec<f64>,
    /// `w^F` the policy was planned with (IRLF only).
    pub weights_failure: Option<Vec<f64>>,
    /// The `lambda` that produced this iteration's `w^F` by eq. (38), the
    /// initial one at iteration 0 (IRLF only); the dual uses it too.
    pub lambda: Option<f64>,
    /// `||mu_pi|D - mu~D||_2`, the norm of the gradient of eq. (19)/(36).
    pub gradient_norm: f64,
    /// `max_k |mu_pi|D,k - mu~D,k|`.
    pub feature_mismatch: f64,
    /// The dual objective: MCE IRL `g(w) = sum_s P_D(s) V_1(s) - w . mu~D`;
    /// IRLF adds `- w^F . mu~F - (lambda/2) ||w^F||^2` (eq. 35 in its
    /// consistent form, exact when `P_D = P_F`).
    pub dual: f64,
    /// Mean log-likelihood of the successful demonstrations under the policy
    /// (when trajectories are known).
    pub log_likelihood: Option<f64>,
}

/// What an [`Observer`] is shown at each iteration, before the weights move.
pub struct IterationView<'a> {
    /// The record that goes into the history.
    pub record: &'a IterationRecord,
    /// The policy planned this iteration.
    pub policy: &'a Policy,
    /// `mu_pi|D`.
    pub mu_pi: &'a [f64],
    /// `mu_pi|F` under the failure features (IRLF only).
    pub mu_pi_failure: Option<&'a [f64]>,
    /// Feature expectations (under the success features) from each extra
    /// start distribution, pushed in the same forward pass.
    pub extra_mu: &'a [Vec<f64>],
}

/// Called once per iteration; experiments use it to evaluate test values of
/// the current policy without planning again.
pub trait Observer {
    /// Sees one iteration.
    fn observe(&mut self, view: &IterationView<'_>);
}

impl<F: FnMut(&IterationView<'_>) + ?Sized> Observer for F {
    fn observe(&mut self, view: &IterationView<'_>) {
        self(view)
    }
}

/// An observer that does nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoObserver;

impl Observer for NoObserver {
    fn observe(&mut self, _: &IterationView<'_>) {}
}

/// Why a run stopped.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum StopReason {
    /// The feature mismatch fell below the tolerance.
    Converged {
        /// The mismatch reached.
        mismatch: f64,
    },
    /// The iteration budget ran out.
    MaxIterations,
}

/// The result of a run.
#[derive(Clone, Debug)]
pub struct Fit {
    /// `w^D` of the last planned policy.
    pub weights: Vec<f64>,
    /// `w^F` of the last planned policy (IRLF only).
    pub weights_failure: Option<Vec<f64>>,
    /// The last planned policy.
    pub policy: Policy,
    /// One record per iteration.
    pub history: Vec<IterationRecord>,
    /// Why the run stopped.
    pub stop: StopReason,
}

/// A second block of Lagrange multipliers solved in closed form each
/// iteration, planned with alongside `w^D` (IRLF's `w^F`, eq. 38).
pub trait Auxiliary {
    /// Its feature map (`phi^F`).
    fn features(&self) -> &Features;
    /// Its start distribution (`P_F`).
    fn start(&self) -> &StartDistribution;
    /// Its current weights.
    fn weights(&self) -> &[f64];
    /// The regulariser `lambda` in phase with [`Auxiliary::weights`]: the
    /// one they were solved with.
    fn lambda(&self) -> f64;
    /// Its terms of the dual at the current weights.
    fn dual_term(&self) -> f64;
    /// Checks it fits the model and horizon.
    ///
    /// # Errors
    /// Any mismatch.
    fn check(&self, n_states: usize, horizon: usize) -> Result<()>;
    /// Moves the weights given `mu_pi|F` of this iteration's policy.
    fn update(&mut self, mu_pi: &[f64]);
}

/// The loop: plan with `w^D . phi^D (+ w^F . phi^F)`, push `P_D` (`P_F`, the
/// extra starts) in one pass, record, observe, stop or step
/// `w^D <- w^D - alpha (mu_pi|D - mu~D)` and update the auxiliary.
/// The last iteration does not step, so the returned weights are those of
/// the returned policy.
///
/// # Errors
/// Invalid config or any mismatch between model, features and data.
pub fn run<D, O>(
    dynamics: &D,
    features: &Features,
    config: &LearnConfig,
    demos: &Demonstrations,
    mut aux: Option<&mut dyn Auxiliary>,
    extra_starts: &[StartDistribution],
    observer: &mut O,
) -> Result<Fit>
where
    D: Dynamics + ?Sized,
    O: Observer + ?Sized,
{
    config.check()?;
    let (s_n, a_n) = (dynamics.n_states(), dynamics.n_actions());
    features.check_model(s_n, a_n)?;
    let h = config.plan.horizon;
    demos.check("successful", features, s_n, h)?;
    if let Some(x) = aux.as_deref() {
        x.check(s_n, h)?;
    }
    for (i, p) in extra_starts.iter().enumerate() {
        if p.n_states() != s_n {
            return Err(feature_expect::ExpectError::StartSize {
                index: i,
                expected: s_n,
                found: p.n_states(),
            }
            .into());
        }
    }
    let mut w = config.initial_weights.materialise(features)?;
    let mut ev = Evaluator::new(dynamics, config.plan, config.par, config.forward_chunks);
    let mut history = Vec::with_capacity(config.max_iterations);
    let mut stop = StopReason::MaxIterations;
    let mut grad = vec![0.0; w.len()];

    for it in 0..config.max_iterations {
        let wf = aux.as_deref().map(|x| x.weights().to_vec());
        {
            let mut terms: Vec<(&Features, &[f64])> = vec![(features, &w)];
            if let (Some(x), Some(wf)) = (aux.as_deref(), wf.as_deref()) {
                terms.push((x.features(), wf));
            }
            ev.plan(&terms)?;
        }
        let mut starts: Vec<&StartDistribution> = vec![demos.start()];
        if let Some(x) = aux.as_deref() {
            starts.push(x.start());
        }
        let first_extra = starts.len();
        starts.extend(extra_starts.iter());
        let mut maps = vec![features];
        if let Some(x) = aux.as_deref() {
            maps.push(x.features());
        }
        ev.push(&starts, &maps)?;
        let mut mu_all = ev.expectations(features)?;
        let mu_failure = match aux.as_deref() {
            Some(x) if std::ptr::eq(x.features(), features) => Some(mu_all[1].clone()),
            Some(x) => Some(ev.expectations(x.features())?.swap_remove(1)),
            None => None,
        };
        let extra_mu = mu_all.split_off(first_extra);
        let mu = &mu_all[0];

        for ((g, m), t) in grad.iter_mut().zip(mu).zip(demos.mu_tilde()) {
            *g = m - t;
        }
        let gradient_norm = grad.iter().map(|g| g * g).sum::<f64>().sqrt();
        let feature_mismatch = grad.iter().fold(0.0f64, |a, g| a.max(g.abs()));
        let policy = ev.policy();
        let dual = policy.expected_start_value(demos.start().probs())
            - feature_expect::value(&w, demos.mu_tilde())
            + aux.as_deref().map_or(0.0, |x| x.dual_term());
        let log_likelihood = match demos.dataset() {
            Some(d) => Some(policy.log_likelihood(d)?),
            None => None,
        };
        let record = IterationRecord {
            iteration: it,
            weights: w.clone(),
            weights_failure: wf,
            lambda: aux.as_deref().map(|x| x.lambda()),
            gradient_norm,
            feature_mismatch,
            dual,
            log_likelihood,
        };
        observer.observe(&IterationView {
            record: &record,
            policy,
            mu_pi: mu,
            mu_pi_failure: mu_failure.as_deref(),
            extra_mu: &extra_mu,
        });
        history.push(record);
        if feature_mismatch < config.tolerance {
            stop = StopReason::Converged {
                mismatch: feature_mismatch,
            };
            break;
        }
        if it + 1 == config.max_iterations {
            break;
        }
        for (wk, g) in w.iter_mut().zip(&grad) {
            *wk -= config.learning_rate * g;
        }
        if let (Some(x), Some(mf)) = (aux.as_deref_mut(), mu_failure.as_deref()) {
            x.update(mf);
        }
    }
    let last = history.last().expect("at least one iteration ran");
    Ok(Fit {
        weights: last.weights.clone(),
        weights_failure: last.weights_failure.clone(),
        policy: ev.into_policy(),
        history,
        stop,
    })
}
