//! What a fit records and reports: each iteration's record, the view an
//! observer gets, why a fit stopped and the fit itself.

use soft_planner::Policy;

// Named by the docs of `Fit`.
#[cfg(doc)]
use crate::config::{OnFailure, Returned};
use crate::watch::FitFailure;

/// What one iteration saw: the weights it planned with and the statistics of
/// the resulting policy.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct IterationRecord {
    /// Iteration index, from 0.
    pub iteration: usize,
    /// `w^D` the policy was planned with.
    pub weights: Vec<f64>,
    /// The failures' multipliers the policy was planned with (IRLF): `w^F`
    /// for one set of failures; for several kinds, every kind's `w^{F_k}`
    /// one after another in the kinds' order, each as long as its feature
    /// map ([`Fit::weights_failure_kinds`] splits the returned iterate's).
    pub weights_failure: Option<Vec<f64>>,
    /// The `lambda` that produced this iteration's `w^F` by eq. (38), the
    /// initial one at iteration 0 (IRLF with one set of failures); the dual
    /// uses it too.
    pub lambda: Option<f64>,
    /// `||mu_pi|D - mu~D + l2 w^D||_2`, the norm of the gradient of eq.
    /// (19)/(36) (with the L2 penalty's term, zero when `l2 = 0`).
    pub gradient_norm: f64,
    /// `max_k |mu_pi|D,k - mu~D,k|`.
    pub feature_mismatch: f64,
    /// `max_k |mu_pi|D,k - mu~D,k + l2 w^D_k|`, the max-norm of the gradient
    /// (the feature mismatch when `l2 = 0`): what the tolerance and the
    /// choice of the best iterate look at.
    #[cfg_attr(feature = "serde", serde(default))]
    pub gradient_max: f64,
    /// The dual objective: MCE IRL `g(w) = sum_s P_D(s) V_1(s) - w . mu~D`;
    /// IRLF adds `- w^F . mu~F - (lambda/2) ||w^F||^2` (eq. 35 in its
    /// consistent form, exact when `P_D = P_F`); both add `(l2/2)
    /// ||w^D||^2`.
    pub dual: f64,
    /// Mean log-likelihood of the successful demonstrations under the policy
    /// (when trajectories are known).
    pub log_likelihood: Option<f64>,
    /// Planner calls made so far, this iterate's included (equal to
    /// `iteration + 1` except with L-BFGS, whose line search plans at every
    /// trial point, and after probes of an unbounded dual, see
    /// [`crate::FitFailure`]).
    #[cfg_attr(feature = "serde", serde(default))]
    pub planner_calls: usize,
    /// Each kind of failure's multiplier at this iteration, in the order
    /// the kinds were given (IRLF; one entry for one set of failures, none
    /// for MCE IRL).
    #[cfg_attr(feature = "serde", serde(default))]
    pub failure_kinds: Vec<FailureKindRecord>,
}

impl IterationRecord {
    /// Whether every kind's `lambda` is the same at both iterations (they
    /// then solve the same objective).
    pub fn same_lambdas(&self, other: &IterationRecord) -> bool {
        self.failure_kinds.len() == other.failure_kinds.len()
            && (self.failure_kinds.iter())
                .zip(&other.failure_kinds)
                .all(|(a, b)| a.lambda == b.lambda)
    }
}

/// One kind of failure's multiplier `w^{F_k}` at one iteration (its
/// values are in [`IterationRecord::weights_failure`]).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct FailureKindRecord {
    /// `lambda_k`, the one `w^{F_k}` was solved with by eq. (38) (the
    /// initial one at iteration 0).
    pub lambda: f64,
    /// `||w^{F_k}||_2` of the `w^{F_k}` the policy was planned with.
    pub weights_norm: f64,
    /// `max_j |mu_pi|F_k,j - mu~^{F_k}_j|`: how far this iteration's policy,
    /// from the kind's own starts, is from the kind's demonstrations.
    pub mismatch: f64,
}

/// What an [`Observer`] is shown at each iteration, before the weights move.
pub struct IterationView<'a> {
    /// The record that goes into the history.
    pub record: &'a IterationRecord,
    /// The policy planned this iteration.
    pub policy: &'a Policy,
    /// `mu_pi|D`.
    pub mu_pi: &'a [f64],
    /// `mu_pi|F` under the failure features (IRLF with one set of
    /// failures).
    pub mu_pi_failure: Option<&'a [f64]>,
    /// `mu_pi|F_k` under each kind's features, in the kinds' order (IRLF;
    /// empty for MCE IRL).
    pub mu_pi_kinds: &'a [Vec<f64>],
    /// Feature expectations (under the success features) from each extra
    /// start distribution, pushed in the same forward pass.
    pub extra_mu: &'a [Vec<f64>],
}

/// Called once per iteration; experiments use it to evaluate test values of
/// the current policy without planning again.
pub trait Observer {
    /// Sees one iteration.
    fn observe(&mut self, view: &IterationView<'_>);

    /// Asked after each [`Observer::observe`]: `true` ends the run there
    /// ([`StopReason::Interrupted`]; a Ctrl-C in a Python session, a
    /// callback that asks to stop). Never, by default.
    fn interrupted(&mut self) -> bool {
        false
    }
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
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum StopReason {
    /// The gradient (max-norm; the feature mismatch when `l2 = 0`) fell
    /// below the tolerance.
    Converged {
        /// The gradient's max-norm reached ([`IterationRecord::gradient_max`]).
        #[cfg_attr(feature = "serde", serde(alias = "mismatch"))]
        gradient_max: f64,
    },
    /// The dual's relative change between iterates fell to the dual
    /// tolerance.
    DualStalled {
        /// `|g_{i-1} - g_i| / |g_{i-1}|` at the last iterate.
        relative_change: f64,
    },
    /// The planner-call budget ran out.
    PlannerBudget,
    /// The iteration budget ran out.
    MaxIterations,
    /// The observer asked to stop ([`Observer::interrupted`]).
    Interrupted,
    /// L-BFGS's line search found no acceptable step within its trials
    /// (at the last iterate the dual cannot decrease measurably along the
    /// direction).
    LineSearchFailed,
    /// The dual is unbounded below: no policy of the model produces the
    /// successful demonstrations' feature expectations, so no fit matches
    /// them ([`Fit::failure`] holds the proof and the features involved).
    Unbounded {
        /// The iterate at which it was shown.
        iteration: usize,
    },
    /// The iteration diverged ([`Fit::failure`] says by which test).
    Diverged {
        /// The iterate at which it was found.
        iteration: usize,
    },
}

impl StopReason {
    /// Whether the fit failed: unbounded or diverged.
    pub fn is_failure(&self) -> bool {
        matches!(
            self,
            StopReason::Unbounded { .. } | StopReason::Diverged { .. }
        )
    }

    /// A short name for tables and files: `converged`, `dual_stalled`,
    /// `planner_budget`, `max_iterations`, `interrupted`,
    /// `line_search_failed`, `unbounded`, `diverged`.
    pub fn name(&self) -> &'static str {
        match self {
            StopReason::Converged { .. } => "converged",
            StopReason::DualStalled { .. } => "dual_stalled",
            StopReason::PlannerBudget => "planner_budget",
            StopReason::MaxIterations => "max_iterations",
            StopReason::Interrupted => "interrupted",
            StopReason::LineSearchFailed => "line_search_failed",
            StopReason::Unbounded { .. } => "unbounded",
            StopReason::Diverged { .. } => "diverged",
        }
    }
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StopReason::Converged { gradient_max } => {
                write!(f, "converged (gradient max-norm {gradient_max:.3e})")
            }
            StopReason::DualStalled { relative_change } => {
                write!(f, "dual stalled (relative change {relative_change:.3e})")
            }
            StopReason::PlannerBudget => f.write_str("planner-call budget spent"),
            StopReason::MaxIterations => f.write_str("iteration budget spent"),
            StopReason::LineSearchFailed => f.write_str("line search found no decrease"),
            StopReason::Interrupted => f.write_str("interrupted"),
            StopReason::Unbounded { iteration } => write!(
                f,
                "unbounded dual (shown at iteration {iteration}): no policy of the model \
                 matches the demonstrations"
            ),
            StopReason::Diverged { iteration } => {
                write!(f, "diverged (found at iteration {iteration})")
            }
        }
    }
}

/// The result of a run.
#[derive(Clone, Debug)]
pub struct Fit {
    /// `w^D` of the returned iterate ([`Fit::returned_iteration`]).
    pub weights: Vec<f64>,
    /// The failures' multipliers of the returned iterate (IRLF), laid out
    /// as [`IterationRecord::weights_failure`]: `w^F` for one set of
    /// failures, every kind's one after another for several.
    pub weights_failure: Option<Vec<f64>>,
    /// Each kind's `w^{F_k}` of the returned iterate, in the kinds' order
    /// (IRLF; one for one set of failures, none for MCE IRL).
    pub weights_failure_kinds: Vec<Vec<f64>>,
    /// The policy of the returned iterate.
    pub policy: Policy,
    /// One record per iteration.
    pub history: Vec<IterationRecord>,
    /// Why the run stopped.
    pub stop: StopReason,
    /// The iterate of smallest gradient max-norm (the earliest on a tie);
    /// with IRLF, among the iterates planned with the final `lambda` (while
    /// it anneals, each iterate solves another objective).
    pub best_iteration: usize,
    /// The iterate whose weights and policy are returned: the best, or the
    /// last with [`Returned::Last`].
    pub returned_iteration: usize,
    /// Why the fit cannot succeed, with what shows it, when it was found
    /// (with [`OnFailure::Continue`] the run went on after it).
    pub failure: Option<FitFailure>,
    /// Planner calls made in all: the history's, probes, and the one that
    /// plans the returned iterate again when the loop ended elsewhere.
    pub planner_calls: usize,
}
