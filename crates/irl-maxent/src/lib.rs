//! # irl-maxent
//!
//! Maximum causal entropy inverse reinforcement learning (Ziebart 2010;
//! eqs. 7-19 of Shiarlis, Messias & Whiteson, AAMAS 2016). The dual of the
//! problem "maximise causal entropy subject to `mu_pi|D = mu~D`" is
//!
//! ```text
//! g(w) = sum_s P_D(s) V_1(s; w) - w . mu~D,      grad g(w) = mu_pi|D - mu~D   (eq. 19)
//! ```
//!
//! where `V_1` comes from soft value iteration with `R = w . phi` (eq. 18)
//! and `mu_pi|D` from a forward pass from `P_D` (eq. 6). [`MaxEntIrl`]
//! descends it, by default with the paper's fixed step
//! `w <- w - alpha (mu_pi|D - mu~D)`.
//!
//! The dual is convex and smooth, so [`LearnConfig::optimizer`] offers two
//! faster ways to the same optimum ([`Optimizer`]):
//!
//! - [`Optimizer::Lbfgs`]: limited-memory BFGS with a backtracking line
//!   search on `g(w)` (every trial point is a planner call, counted in
//!   [`IterationRecord::planner_calls`]). The choice for MCE IRL when a
//!   converged reward is what you want: on the gridworld it reaches a
//!   mismatch of 1e-6 in about 80 planner calls, where the paper's step has
//!   not after 20,000 (`cargo xtask bench --models convergence`).
//! - [`Optimizer::Adam`]: Adam's step on the same gradient, one planner call
//!   per iteration, its step absolute for MCE IRL and in units of the first
//!   gradient's max-norm for IRLF by default ([`Adam`], [`AdamScale`]); also
//!   for IRLF's `w^D`, whose objective moves with `w^F` and `lambda` every
//!   iteration (L-BFGS is refused there).
//! - [`Optimizer::Fixed`]: the paper's rule, which every reproduction uses.
//!
//! [`LearnConfig::l2`] adds `(l2/2) ||w||^2` to the dual, which then always
//! has a minimiser, where `mu_pi|D - mu~D = -l2 w`.
//!
//! A run stops at the first of: the gradient (max-norm; the feature
//! mismatch when `l2 = 0`) below `tolerance`, a fit that cannot succeed
//! ([`StopReason::Unbounded`]: a point with `g(w) < 0` proves that no policy
//! of the model produces `mu~D`; [`StopReason::Diverged`]; see [`watch`] for
//! the tests and [`FitFailure`] for what is reported), the dual's relative
//! change at most `dual_tolerance`, the planner-call budget, the iteration
//! budget ([`StopReason`]). The fit returns its best iterate by gradient
//! ([`Fit::best_iteration`]) unless [`Returned::Last`] is asked for.
//! [`Demonstrations::from_dataset`] checks every step of the trajectories
//! against the model.
//!
//! ## Three sizes of the gradient, one name each
//!
//! The history ([`IterationRecord`]), the stop reasons
//! ([`StopReason::Converged`]), the `irlf` command's summaries and the
//! Python package's `history_` use the same names for the same numbers:
//!
//! | name | what | read by |
//! |---|---|---|
//! | `gradient_max` | `max_k \|mu_pi,k - mu~_k + l2 w_k\|`, the gradient's max-norm | the tolerance, the best iterate, `Converged` |
//! | `gradient_norm` | `\|\|mu_pi - mu~ + l2 w\|\|_2`, its Euclidean norm | the divergence tests |
//! | `feature_mismatch` | `max_k \|mu_pi,k - mu~_k\|`, the features matched worst | reports (equal to `gradient_max` when `l2 = 0`) |
//!
//! ## Features and re-exports
//!
//! The crates below are re-exported as [`mdp_core`], [`soft_planner`] and
//! [`feature_expect`], so a user needs no other dependency. The one feature,
//! `serde` (off by default), adds serde derives on the configuration, the
//! history, the stop reasons, the failure reports and the demonstrations,
//! and on the types of the crates below.
//!
//! `examples/from_sequences.rs` learns from `(state, action)` sequences
//! (`cargo run -p irl-maxent --example from_sequences`).
//!
//! Fourth in the stack (`mdp-core` ← `soft-planner` ← `feature-expect` ←
//! **`irl-maxent`** ← `irlf`). The loop ([`run`]) is shared with IRLF, which
//! plugs its closed-form multiplier in through [`Auxiliary`]; the per-
//! iteration [`IterationRecord`] history and the [`Observer`] hook (which
//! sees the current policy, so experiments evaluate test values without
//! planning again) are the same for both.
//!
//! Main types: [`MaxEntIrl`], [`LearnConfig`], [`Optimizer`],
//! [`Demonstrations`], [`Fit`], [`FitFailure`], [`Evaluator`].
//!
//! ## Example
//! ```
//! use irl_maxent::{Demonstrations, LearnConfig, MaxEntIrl};
//! use mdp_core::{StartDistribution, SyntheticMdp};
//! use soft_planner::{PlanSpec, SoftPlanner};
//! use feature_expect::{feature_expectations, ForwardPass};
//! use mdp_core::Par;
//!
//! // A random 30-state model and an "expert" with known weights.
//! let mdp = SyntheticMdp::small(30, 3, 4, 1).build()?;
//! let (t, phi) = (mdp.transition(), mdp.features());
//! let w_star = [1.0, -0.5, 0.25, 0.0];
//! let start = StartDistribution::uniform(30);
//! let expert = SoftPlanner::new(PlanSpec::time_indexed(5), Par::Seq).plan(t, &phi.reward(&w_star))?;
//! let occ = ForwardPass::new(Par::Seq).occupancy(t, &expert, &[&start], 1.0)?;
//! let mu_star = feature_expectations(&occ, phi, Par::Seq)?.remove(0);
//!
//! let demos = Demonstrations::from_expectations(mu_star, start, phi)?;
//! let mut config = LearnConfig::new(5);
//! config.learning_rate = 0.5;
//! config.max_iterations = 300;
//! let fit = MaxEntIrl::new(config.clone()).fit(t, phi, &demos)?;
//! assert!(fit.history.last().unwrap().feature_mismatch < 1e-4);
//!
//! // L-BFGS to a much tighter mismatch, in a fraction of the planner calls.
//! config.optimizer = irl_maxent::Optimizer::Lbfgs(Default::default());
//! config.tolerance = 1e-9;
//! let fast = MaxEntIrl::new(config).fit(t, phi, &demos)?;
//! assert!(matches!(fast.stop, irl_maxent::StopReason::Converged { .. }));
//! assert!(fast.history.last().unwrap().planner_calls < 100);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod config;
mod demos;
mod error;
mod evaluator;
mod history;
mod learner;
mod optim;
pub mod watch;

/// The crates below, re-exported so that a user of this crate needs no
/// other dependency to build a model, plan and count features.
pub use {feature_expect, mdp_core, soft_planner};

pub use config::{InitialWeights, LearnConfig, OnFailure, Returned};
pub use demos::Demonstrations;
pub use error::{IrlError, Result};
pub use evaluator::Evaluator;
pub use history::{
    FailureKindRecord, Fit, IterationRecord, IterationView, NoObserver, Observer, StopReason,
};
pub use learner::{run, Auxiliary};
pub use optim::{Adam, AdamScale, Lbfgs, Optimizer, UnknownOptimizer};
pub use watch::{Divergence, DivergenceTest, FitFailure, Unbounded, UnboundedFeature};

use mdp_core::{Dynamics, Features, StartDistribution};

/// Maximum causal entropy IRL.
#[derive(Clone, Debug)]
pub struct MaxEntIrl {
    config: LearnConfig,
}

impl MaxEntIrl {
    /// A learner with `config`.
    pub fn new(config: LearnConfig) -> Self {
        MaxEntIrl { config }
    }

    /// The configuration.
    pub fn config(&self) -> &LearnConfig {
        &self.config
    }

    /// Learns `w` from `demos`.
    ///
    /// ```
    /// use irl_maxent::mdp_core::{Features, StartDistribution, Support, TransitionBuilder};
    /// use irl_maxent::{Demonstrations, LearnConfig, MaxEntIrl, Optimizer, StopReason};
    ///
    /// // One state, two self-loops, one feature per action. Demonstrations
    /// // that take action 1 three times in four over h = 1 step are matched
    /// // by the softmax policy of w = (0, ln 3): w_1 - w_0 = ln 3.
    /// let mut b = TransitionBuilder::new(1, 2);
    /// b.add(0, 0, 0, 1.0)?.add(0, 1, 0, 1.0)?;
    /// let t = b.build()?;
    /// let phi = Features::dense(Support::StateAction, 2, 2, vec![1.0, 0.0, 0.0, 1.0])?;
    /// let demos = Demonstrations::from_expectations(vec![0.25, 0.75], StartDistribution::uniform(1), &phi)?;
    /// let config = LearnConfig {
    ///     optimizer: Optimizer::Lbfgs(Default::default()),
    ///     tolerance: 1e-10,
    ///     ..LearnConfig::new(1)
    /// };
    /// let fit = MaxEntIrl::new(config).fit(&t, &phi, &demos)?;
    /// assert!(matches!(fit.stop, StopReason::Converged { .. }));
    /// assert!((fit.weights[1] - fit.weights[0] - 3f64.ln()).abs() < 1e-8);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    ///
    /// # Errors
    /// An invalid config, or model, features and data that do not fit.
    pub fn fit<D: Dynamics + ?Sized>(
        &self,
        dynamics: &D,
        features: &Features,
        demos: &Demonstrations,
    ) -> Result<Fit> {
        self.fit_with(dynamics, features, demos, &[], &mut NoObserver)
    }

    /// Learns `w`, also pushing `extra_starts` (for example a test set's
    /// start distribution) in every forward pass and calling `observer` at
    /// every iteration.
    ///
    /// # Errors
    /// As [`MaxEntIrl::fit`].
    pub fn fit_with<D: Dynamics + ?Sized, O: Observer + ?Sized>(
        &self,
        dynamics: &D,
        features: &Features,
        demos: &Demonstrations,
        extra_starts: &[StartDistribution],
        observer: &mut O,
    ) -> Result<Fit> {
        run(
            dynamics,
            features,
            &self.config,
            demos,
            None,
            extra_starts,
            observer,
        )
    }
}

/// The MCE IRL dual `g(w) = sum_s P_D(s) V_1(s; w) - w . mu~D` and its
/// gradient `mu_pi|D - mu~D` (eq. 19), at `w`, with the planning request of
/// `ev`.
///
/// # Errors
/// Any mismatch between model, features and data.
pub fn dual_and_gradient<D: Dynamics + ?Sized>(
    ev: &mut Evaluator<'_, D>,
    features: &Features,
    demos: &Demonstrations,
    w: &[f64],
) -> Result<(f64, Vec<f64>)> {
    ev.plan(&[(features, w)])?;
    let g0 = ev.policy().expected_start_value(demos.start().probs());
    ev.push(&[demos.start()], &[features])?;
    let mu = ev.expectations(features)?.remove(0);
    let grad = mu
        .iter()
        .zip(demos.mu_tilde())
        .map(|(a, b)| a - b)
        .collect();
    Ok((g0 - feature_expect::value(w, demos.mu_tilde()), grad))
}

/// The crate's README, its example compiled and run as a doctest.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
