//! # irlf
//!
//! Inverse reinforcement learning from failure (Shiarlis, Messias &
//! Whiteson, AAMAS 2016, section 3 and Algorithm 1). Besides the successful
//! demonstrations `D`, failed demonstrations `F` add a second multiplier
//! `w^F`; the planner's reward is `(w^D . phi^D + w^F . phi^F)` and each
//! iteration
//!
//! ```text
//! w^D <- w^D - alpha (mu_pi|D - mu~D)              (eq. 36)
//! w^F <- (mu_pi|F - mu~F) / lambda                 (eq. 38)
//! lambda <- max(alpha_lambda * lambda, lambda_min)  while lambda > lambda_min
//! ```
//!
//! The dual (eq. 35 in its consistent form: eqs. 32 and 35 of the paper
//! carry a spurious extra `- lambda w^F` term, eq. 37 is consistent) is
//!
//! ```text
//! L*(w^D, w^F) = sum_s P(s) V_1(s; w^D + w^F) - w^D . mu~D - w^F . mu~F - (lambda/2) ||w^F||^2
//! ```
//!
//! exact when `P_D = P_F = P`, with `grad_{w^D} = mu_pi|D - mu~D` (eq. 36) and
//! `grad_{w^F} = mu_pi|F - mu~F - lambda w^F` (eq. 37), which eq. 38 zeroes.
//! For fixed `w^D`, `L*` is not convex in `w^F` (its curvature is
//! `d mu / d w - lambda I`), so eq. 38 is a saddle-point step and small
//! `lambda` can oscillate; annealing ([`Lambda::Annealed`]) starts large.
//!
//! Top of the algorithm stack (`mdp-core` ← `soft-planner` ←
//! `feature-expect` ← `irl-maxent` ← **`irlf`**). The loop, history and
//! observer are `irl-maxent`'s ([`irl_maxent::run`]); this crate supplies
//! the closed-form `w^F` as an [`irl_maxent::Auxiliary`]. `phi^F` may differ
//! from `phi^D` (section 3). Without failed demonstrations, or with
//! `lambda = inf`, the iterates are exactly MCE IRL's.
//!
//! The `w^D` step is the configured [`irl_maxent::Optimizer`]: the fixed step
//! of eq. (36) (the paper's, and the default) or Adam, with `w^F` always
//! eq. (38); L-BFGS is refused ([`IrlError::InvalidConfig`]), since `w^F` and
//! `lambda` change the objective between its line-search trials.
//!
//! `w^D` must move about as fast as eq. (38) follows the policy: while `w^D`
//! is near zero, a policy that visits the failures' states more than the
//! failures did makes `w^F` reward them, and the policy visits them more.
//! A fixed step of 0.01 or an Adam step of 0.1 per weight on features that
//! count visits over a long horizon let that happen (FrozenLake, where the
//! learned policy then falls into a hole 97 % of the time); the paper's
//! step, or Adam's default step for IRLF, relative to the first gradient
//! ([`irl_maxent::AdamScale`]), do not (`tests/frozen_lake.rs`). The loop's stop reasons, best iterate and L2
//! penalty ([`irl_maxent::LearnConfig`]) apply to IRLF as to MCE IRL, the
//! penalty on `w^D`.
//!
//! ## Several kinds of failure
//!
//! The paper pools every failed demonstration into one set `F`.
//! [`Irlf::fit_kinds`] takes `K` labelled sets instead ([`FailureKind`]:
//! a name, its demonstrations and feature map, and its own schedule of
//! `lambda_k`), which goes beyond the paper. Section 3's construction is
//! repeated per kind: kind `k` gets its own dissimilarity variables `z^k`,
//! `theta^k` (one constraint `|mu_pi|F_k - mu~^{F_k}| >= z^k` per feature)
//! and its own constant `lambda_k`, so the Lagrangian gains one term per
//! kind, and the steps of eqs. (29)-(38) go through term by term:
//!
//! ```text
//! L*(w^D, w^{F_1..K}) = sum_s P_D(s) V_1(s; w^D + sum_k w^{F_k})
//!                       - w^D . mu~D - sum_k ( w^{F_k} . mu~^{F_k} + (lambda_k/2) ||w^{F_k}||^2 )
//! grad_{w^{F_k}} L*   = mu_pi|F_k - mu~^{F_k} - lambda_k w^{F_k}
//! w^{F_k}             = (mu_pi|F_k - mu~^{F_k}) / lambda_k               (eq. 38, per kind)
//! ```
//!
//! where `mu_pi|F_k` is pushed from the kind's own start distribution
//! `P_{F_k}` (every kind's start goes through the same forward pass as
//! `P_D`'s, so `K` kinds cost one pass), the planner's reward is
//! `(w^D + sum_k w^{F_k}) . phi`, `w^D` moves by eq. (36) as before, and
//! each `lambda_k` follows its own schedule. The dual is exact when every
//! `P_{F_k} = P_D` ([`dual_and_gradients_kinds`]). With one kind, every
//! number is [`Irlf::fit`]'s, bit for bit.
//!
//! **What it changes, and what it cannot.** Eq. (38) is linear in
//! `mu_pi|F_k` and `mu~^{F_k}`, and the forward pass is linear in its start
//! distribution. If the pooled set is the kinds' union (`n_k` runs of kind
//! `k` out of `N`), then `P_F = sum_k (n_k/N) P_{F_k}`, `mu~F = sum_k (n_k/N)
//! mu~^{F_k}` and `mu_pi|F = sum_k (n_k/N) mu_pi|F_k`, so pooled IRLF's
//! multiplier is `w^F = sum_k (n_k/N) (mu_pi|F_k - mu~^{F_k}) / lambda`.
//! When the kinds share one feature map, per-kind IRLF therefore plans
//! with pooled IRLF's reward after reweighting: kind `k`'s term weighs
//! `1/lambda_k` instead of `n_k / (N lambda)`; with kinds of equal size and
//! `lambda_k = K lambda` the two follow the same iterates
//! (`tests/kinds.rs`). In particular two kinds that fail on opposite sides
//! of the successful behaviour cancel in `sum_k w^{F_k}` exactly as they
//! cancel in the pooled mean: each `w^{F_k}` points away from its kind, but
//! their sum does not. What per-kind IRLF adds is a `lambda_k` per kind
//! (weighing kinds apart from their counts), a feature map per kind, and
//! per-kind diagnostics: the history's
//! [`irl_maxent::IterationRecord::failure_kinds`] holds, per iteration and
//! kind, `lambda_k`, `||w^{F_k}||` and the kind's mismatch
//! `max_j |mu_pi|F_k,j - mu~^{F_k}_j|` (the multipliers themselves are in
//! `weights_failure`, one kind after another; [`irl_maxent::Fit`] splits
//! the returned ones in `weights_failure_kinds`).
//!
//! ## One dependency
//!
//! This crate re-exports the stack below it as modules ([`mdp_core`],
//! [`soft_planner`], [`feature_expect`], [`irl_maxent`]) and what a fit
//! needs in [`prelude`], so `irlf` is the only dependency a user of IRLF
//! needs; `use irlf::prelude::*;` brings the model types, the planner, the
//! forward pass, the demonstrations, the configurations, the fit, its
//! history and stop reasons into scope.
//!
//! ## Features
//!
//! None is on by default.
//!
//! - `serde`: serde derives on the configurations, the history, the fit's
//!   record and the model and data types below, and the model file of
//!   [`mdp_core::Mdp`] (`save` / `load`).
//! - `faer`, `sprs`: [`mdp_core`]'s conversions (`Features::as_faer`,
//!   `Transition::as_sprs`).
//!
//! `examples/successes_and_failures.rs` runs IRLF beside MCE IRL on a
//! corridor whose failures go the other way
//! (`cargo run -p irlf --example successes_and_failures`).
//!
//! ## Example
//! ```
//! use irlf::prelude::*;
//!
//! let mdp = SyntheticMdp::small(30, 3, 4, 2).build()?;
//! let (t, phi) = (mdp.transition(), mdp.features());
//! let start = StartDistribution::uniform(30);
//! let expect = |w: &[f64]| -> Result<Vec<f64>, Box<dyn std::error::Error>> {
//!     let pi = SoftPlanner::new(PlanSpec::time_indexed(5), Par::Seq).plan(t, &phi.reward(w))?;
//!     let occ = ForwardPass::new(Par::Seq).occupancy(t, &pi, &[&start], 1.0)?;
//!     Ok(feature_expectations(&occ, phi, Par::Seq)?.remove(0))
//! };
//! let d = Demonstrations::from_expectations(expect(&[1.0, -1.0, 0.5, 0.0])?, start.clone(), phi)?;
//! let f = Demonstrations::from_expectations(expect(&[-1.0, 1.0, 0.0, 0.0])?, start.clone(), phi)?;
//! let config = IrlfConfig {
//!     learn: LearnConfig { max_iterations: 20, ..LearnConfig::new(5) },
//!     lambda: Lambda::Annealed { initial: 5.0, decay: 0.9, min: 1.0 },
//! };
//! let fit = Irlf::new(config).fit(t, phi, &d, Some(Failures::new(phi, &f)))?;
//! assert_eq!(fit.history.len(), 20);
//! assert!(fit.weights_failure.is_some());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub use {feature_expect, irl_maxent, mdp_core, soft_planner};

pub mod prelude;

use irl_maxent::{
    run, Auxiliary, Demonstrations, Evaluator, Fit, IrlError, LearnConfig, NoObserver, Observer,
    Result,
};
use mdp_core::{Dynamics, Features, StartDistribution};

/// The schedule of `lambda`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Lambda {
    /// A constant `lambda > 0` (`f64::INFINITY` ignores the failures).
    Fixed(f64),
    /// Starts at `initial`; after each iteration, while `lambda > min`,
    /// `lambda <- max(decay * lambda, min)` (never below `min`).
    Annealed {
        /// Starting value.
        initial: f64,
        /// `alpha_lambda` in `(0, 1]`.
        decay: f64,
        /// Floor `lambda_min > 0`.
        min: f64,
    },
}

/// `x` as `1/y` when that reads better (`1/0.7` rather than `1.4285714285714286`).
fn reads(x: f64) -> String {
    let direct = format!("{x}");
    let short = (1000.0 / x).round() / 1000.0;
    if direct.len() > 8 && x.is_finite() && (1.0 / short - x).abs() <= 1e-12 * x.abs() {
        format!("1/{short}")
    } else {
        direct
    }
}

/// As a reader would write it: `lambda 1/0.9` or `lambda 5 x 0.96 per
/// iteration, floor 1/0.7`.
impl std::fmt::Display for Lambda {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Lambda::Fixed(l) => write!(f, "lambda {}", reads(l)),
            Lambda::Annealed {
                initial,
                decay,
                min,
            } => write!(
                f,
                "lambda {} x {decay} per iteration, floor {}",
                reads(initial),
                reads(min)
            ),
        }
    }
}

/// IRLF's terms of the dual at `w^F`: `- w^F . mu~F - (lambda / 2) |w^F|^2`
/// (eq. 35), with the quadratic term 0 (not NaN) at `lambda = inf`,
/// `w^F = 0`.
pub fn failure_dual_term(w_f: &[f64], mu_tilde_f: &[f64], lambda: f64) -> f64 {
    let lin: f64 = w_f.iter().zip(mu_tilde_f).map(|(w, m)| w * m).sum();
    let sq: f64 = w_f.iter().map(|w| w * w).sum();
    let quad = if sq == 0.0 { 0.0 } else { 0.5 * lambda * sq };
    -lin - quad
}

impl Lambda {
    /// The schedule `(initial, decay, min)` as the front ends take it: a
    /// decay of exactly 1 never moves `lambda`, so it is
    /// [`Lambda::Fixed`]`(initial)`; any other decay is annealed.
    ///
    /// ```
    /// use irlf::Lambda;
    /// assert_eq!(Lambda::from_schedule(5.0, 1.0, 2.0), Lambda::Fixed(5.0));
    /// assert_eq!(
    ///     Lambda::from_schedule(5.0, 0.96, 1.0 / 0.7),
    ///     Lambda::Annealed { initial: 5.0, decay: 0.96, min: 1.0 / 0.7 }
    /// );
    /// ```
    pub fn from_schedule(initial: f64, decay: f64, min: f64) -> Lambda {
        if decay == 1.0 {
            Lambda::Fixed(initial)
        } else {
            Lambda::Annealed {
                initial,
                decay,
                min,
            }
        }
    }

    fn initial(&self) -> f64 {
        match *self {
            Lambda::Fixed(l) => l,
            Lambda::Annealed { initial, .. } => initial,
        }
    }

    /// The value after one more iteration.
    pub fn next(&self, lambda: f64) -> f64 {
        match *self {
            Lambda::Fixed(l) => l,
            Lambda::Annealed { decay, min, .. } => {
                if lambda > min {
                    (decay * lambda).max(min)
                } else {
                    lambda
                }
            }
        }
    }

    /// Checks the schedule.
    ///
    /// # Errors
    /// [`IrlError::InvalidConfig`].
    pub fn check(&self) -> Result<()> {
        let bad = |name, value: f64, expected| {
            Err(IrlError::InvalidConfig {
                name,
                value: value.to_string(),
                expected,
            })
        };
        match *self {
            Lambda::Fixed(l) if l.is_nan() || l <= 0.0 => {
                bad("lambda", l, "positive (infinity allowed)")
            }
            Lambda::Annealed { initial, .. } if initial.is_nan() || initial <= 0.0 => {
                bad("lambda.initial", initial, "positive (infinity allowed)")
            }
            Lambda::Annealed { decay, .. } if !(decay > 0.0 && decay <= 1.0) => {
                bad("lambda.decay", decay, "in (0, 1]")
            }
            Lambda::Annealed { min, .. } if !(min > 0.0 && min.is_finite()) => {
                bad("lambda.min", min, "positive and finite")
            }
            _ => Ok(()),
        }
    }
}

/// Configuration of IRLF: the shared loop's settings and the `lambda` schedule.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct IrlfConfig {
    /// Step size, iterations, tolerance, initial `w^D`, planner, threads.
    pub learn: LearnConfig,
    /// `lambda`.
    pub lambda: Lambda,
}

/// The failed demonstrations and the features they are matched under.
#[derive(Clone, Copy, Debug)]
pub struct Failures<'a> {
    /// `phi^F` (may be the same map as `phi^D`).
    pub features: &'a Features,
    /// `mu~F` and `P_F`.
    pub demos: &'a Demonstrations,
}

impl<'a> Failures<'a> {
    /// Failed demonstrations matched under `features`.
    pub fn new(features: &'a Features, demos: &'a Demonstrations) -> Self {
        Failures { features, demos }
    }
}

/// Eq. (38): `w^F = (mu_pi|F - mu~F) / lambda`.
pub fn closed_form_failure_weights(mu_pi_f: &[f64], mu_tilde_f: &[f64], lambda: f64) -> Vec<f64> {
    mu_pi_f
        .iter()
        .zip(mu_tilde_f)
        .map(|(m, t)| (m - t) / lambda)
        .collect()
}

/// Eq. (37): `d L* / d w^F = mu_pi|F - mu~F - lambda w^F`.
pub fn failure_gradient(mu_pi_f: &[f64], mu_tilde_f: &[f64], w_f: &[f64], lambda: f64) -> Vec<f64> {
    mu_pi_f
        .iter()
        .zip(mu_tilde_f)
        .zip(w_f)
        .map(|((m, t), w)| m - t - lambda * w)
        .collect()
}

/// One kind of failed demonstrations, with its own `lambda_k` schedule:
/// its multiplier is `w^{F_k} = (mu_pi|F_k - mu~^{F_k}) / lambda_k`, with
/// `mu_pi|F_k` pushed from the kind's own start distribution.
#[derive(Clone, Copy, Debug)]
pub struct FailureKind<'a> {
    /// The kind's name (unique among the kinds of a fit; errors name it).
    pub name: &'a str,
    /// Its demonstrations and feature map.
    pub failures: Failures<'a>,
    /// Its schedule of `lambda_k`.
    pub lambda: Lambda,
}

impl<'a> FailureKind<'a> {
    /// A kind named `name` with its failures and schedule.
    pub fn new(name: &'a str, failures: Failures<'a>, lambda: Lambda) -> Self {
        FailureKind {
            name,
            failures,
            lambda,
        }
    }
}

/// One kind's closed-form multiplier and where its schedule stands.
struct KindTerm<'a> {
    kind: FailureKind<'a>,
    /// The `lambda` the next update solves eq. (38) with.
    next_lambda: f64,
    /// The `lambda` that produced `weights` (the initial one for the
    /// initial zero weights), reported with them and used in the dual.
    lambda: f64,
    weights: Vec<f64>,
}

/// Every kind's closed-form multiplier, as the shared loop's [`Auxiliary`]
/// (one block per kind).
struct FailureTerms<'a> {
    kinds: Vec<KindTerm<'a>>,
}

impl<'a> FailureTerms<'a> {
    fn new(kinds: &[FailureKind<'a>]) -> Self {
        let kinds = kinds
            .iter()
            .map(|&kind| KindTerm {
                kind,
                next_lambda: kind.lambda.initial(),
                lambda: kind.lambda.initial(),
                weights: vec![0.0; kind.failures.features.n_features()],
            })
            .collect();
        FailureTerms { kinds }
    }
}

impl Auxiliary for FailureTerms<'_> {
    fn blocks(&self) -> usize {
        self.kinds.len()
    }

    fn features(&self, k: usize) -> &Features {
        self.kinds[k].kind.failures.features
    }

    fn start(&self, k: usize) -> &StartDistribution {
        self.kinds[k].kind.failures.demos.start()
    }

    fn mu_tilde(&self, k: usize) -> &[f64] {
        self.kinds[k].kind.failures.demos.mu_tilde()
    }

    fn weights(&self, k: usize) -> &[f64] {
        &self.kinds[k].weights
    }

    fn lambda(&self, k: usize) -> f64 {
        self.kinds[k].lambda
    }

    fn dual_term(&self) -> f64 {
        self.kinds
            .iter()
            .map(|t| failure_dual_term(&t.weights, t.kind.failures.demos.mu_tilde(), t.lambda))
            .sum()
    }

    fn check(&self, n_states: usize, horizon: usize) -> Result<()> {
        for t in &self.kinds {
            let f = t.kind.failures.features;
            let d = t.kind.failures.demos;
            f.check_weights("failed demonstrations' feature expectation", d.mu_tilde())?;
            if d.start().n_states() != n_states {
                return Err(mdp_core::MdpError::Length {
                    what: "failed demonstrations' start distribution",
                    expected: n_states,
                    found: d.start().n_states(),
                }
                .into());
            }
            if let Some(data) = d.dataset() {
                let h = data.horizon()?;
                if h != horizon {
                    return Err(IrlError::HorizonMismatch {
                        which: "failed",
                        expected: horizon,
                        found: h,
                    });
                }
            }
        }
        Ok(())
    }

    fn update(&mut self, mu_pi: &[Vec<f64>]) {
        for (t, mu) in self.kinds.iter_mut().zip(mu_pi) {
            let mu_tilde = t.kind.failures.demos.mu_tilde();
            t.weights = closed_form_failure_weights(mu, mu_tilde, t.next_lambda);
            t.lambda = t.next_lambda;
            t.next_lambda = t.kind.lambda.next(t.next_lambda);
        }
    }
}

/// IRLF (Algorithm 1).
#[derive(Clone, Debug)]
pub struct Irlf {
    config: IrlfConfig,
}

impl Irlf {
    /// A learner with `config`.
    pub fn new(config: IrlfConfig) -> Self {
        Irlf { config }
    }

    /// The configuration.
    pub fn config(&self) -> &IrlfConfig {
        &self.config
    }

    /// Learns `w^D` and `w^F`; with `failures = None` this is MCE IRL.
    ///
    /// ```
    /// use irlf::prelude::*;
    ///
    /// // One state, two self-loops, one feature per action, h = 1. The
    /// // successes take action 1 three times in four, the failures always
    /// // take action 0: eq. (38) makes w^F_0 - w^F_1 = (mu_pi,0 - 1 - mu_pi,1) / lambda,
    /// // negative, so IRLF's planning reward turns away from action 0.
    /// let mut b = TransitionBuilder::new(1, 2);
    /// b.add(0, 0, 0, 1.0)?.add(0, 1, 0, 1.0)?;
    /// let t = b.build()?;
    /// let phi = Features::dense(Support::StateAction, 2, 2, vec![1.0, 0.0, 0.0, 1.0])?;
    /// let start = StartDistribution::uniform(1);
    /// let d = Demonstrations::from_expectations(vec![0.25, 0.75], start.clone(), &phi)?;
    /// let f = Demonstrations::from_expectations(vec![1.0, 0.0], start, &phi)?;
    /// let config = IrlfConfig {
    ///     learn: LearnConfig { max_iterations: 20, ..LearnConfig::new(1) },
    ///     lambda: Lambda::Fixed(2.0),
    /// };
    /// let fit = Irlf::new(config).fit(&t, &phi, &d, Some(Failures::new(&phi, &f)))?;
    /// let w_f = fit.weights_failure.as_ref().expect("IRLF learns w^F");
    /// assert!(w_f[0] < w_f[1]);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    ///
    /// # Errors
    /// An invalid config, or model, features and data that do not fit.
    pub fn fit<D: Dynamics + ?Sized>(
        &self,
        dynamics: &D,
        features: &Features,
        successes: &Demonstrations,
        failures: Option<Failures<'_>>,
    ) -> Result<Fit> {
        self.fit_with(
            dynamics,
            features,
            successes,
            failures,
            &[],
            &mut NoObserver,
        )
    }

    /// As [`Irlf::fit`], also pushing `extra_starts` in every forward pass
    /// and calling `observer` at every iteration.
    ///
    /// # Errors
    /// As [`Irlf::fit`].
    pub fn fit_with<D: Dynamics + ?Sized, O: Observer + ?Sized>(
        &self,
        dynamics: &D,
        features: &Features,
        successes: &Demonstrations,
        failures: Option<Failures<'_>>,
        extra_starts: &[StartDistribution],
        observer: &mut O,
    ) -> Result<Fit> {
        self.config.lambda.check()?;
        let kinds: Vec<FailureKind<'_>> = failures
            .map(|f| FailureKind::new("failed", f, self.config.lambda))
            .into_iter()
            .collect();
        self.fit_kinds_with(
            dynamics,
            features,
            successes,
            &kinds,
            extra_starts,
            observer,
        )
    }

    /// Learns `w^D` and one `w^{F_k}` per kind of failure, each kind with
    /// its own demonstrations, feature map and `lambda_k` schedule (the
    /// configuration's `lambda` is not used); with no kinds this is MCE
    /// IRL, with one it is [`Irlf::fit`] with that kind's schedule.
    ///
    /// # Errors
    /// As [`Irlf::fit`]; [`IrlError::InvalidConfig`] for an invalid
    /// schedule or a name that is empty or given twice.
    pub fn fit_kinds<D: Dynamics + ?Sized>(
        &self,
        dynamics: &D,
        features: &Features,
        successes: &Demonstrations,
        kinds: &[FailureKind<'_>],
    ) -> Result<Fit> {
        self.fit_kinds_with(dynamics, features, successes, kinds, &[], &mut NoObserver)
    }

    /// As [`Irlf::fit_kinds`], also pushing `extra_starts` in every forward
    /// pass and calling `observer` at every iteration.
    ///
    /// # Errors
    /// As [`Irlf::fit_kinds`].
    pub fn fit_kinds_with<D: Dynamics + ?Sized, O: Observer + ?Sized>(
        &self,
        dynamics: &D,
        features: &Features,
        successes: &Demonstrations,
        kinds: &[FailureKind<'_>],
        extra_starts: &[StartDistribution],
        observer: &mut O,
    ) -> Result<Fit> {
        for (i, kind) in kinds.iter().enumerate() {
            kind.lambda.check()?;
            if kind.name.is_empty() || kinds[..i].iter().any(|k| k.name == kind.name) {
                return Err(IrlError::InvalidConfig {
                    name: "failure kind",
                    value: format!("{:?}", kind.name),
                    expected: "a name that is not empty and not given to another kind",
                });
            }
        }
        let mut terms = FailureTerms::new(kinds);
        let aux = (!kinds.is_empty()).then_some(&mut terms as &mut dyn Auxiliary);
        run(
            dynamics,
            features,
            &self.config.learn,
            successes,
            aux,
            extra_starts,
            observer,
        )
    }
}

/// The IRLF dual `L*(w^D, w^F)` and its gradients (eqs. 36, 37), at the
/// given weights, with the planning request of `ev`; the value term uses
/// `P_D`, so `L*` is the dual when `P_D = P_F`.
///
/// # Errors
/// Any mismatch between model, features and data.
#[allow(clippy::too_many_arguments)]
pub fn dual_and_gradients<D: Dynamics + ?Sized>(
    ev: &mut Evaluator<'_, D>,
    features: &Features,
    successes: &Demonstrations,
    failures: Failures<'_>,
    w_d: &[f64],
    w_f: &[f64],
    lambda: f64,
) -> Result<(f64, Vec<f64>, Vec<f64>)> {
    let (dual, g_d, mut g_f) = dual_and_gradients_kinds(
        ev,
        features,
        successes,
        &[failures],
        w_d,
        &[w_f.to_vec()],
        &[lambda],
    )?;
    Ok((dual, g_d, g_f.swap_remove(0)))
}

/// The dual with one multiplier per kind of failure (the crate's docs
/// derive it),
///
/// ```text
/// L*(w^D, w^{F_1..K}) = sum_s P_D(s) V_1(s; w^D + sum_k w^{F_k})
///                       - w^D . mu~D - sum_k (w^{F_k} . mu~^{F_k} + (lambda_k/2) ||w^{F_k}||^2)
/// ```
///
/// and its gradients `mu_pi|D - mu~D` and, per kind,
/// `mu_pi|F_k - mu~^{F_k} - lambda_k w^{F_k}` (`mu_pi|F_k` from the kind's
/// own start, so `L*` is the dual when every `P_{F_k} = P_D`), all from one
/// plan and one forward pass.
///
/// # Errors
/// Any mismatch between model, features and data.
///
/// # Panics
/// If `kinds`, `w_f` and `lambdas` differ in length.
#[allow(clippy::too_many_arguments)]
#[track_caller]
pub fn dual_and_gradients_kinds<D: Dynamics + ?Sized>(
    ev: &mut Evaluator<'_, D>,
    features: &Features,
    successes: &Demonstrations,
    kinds: &[Failures<'_>],
    w_d: &[f64],
    w_f: &[Vec<f64>],
    lambdas: &[f64],
) -> Result<(f64, Vec<f64>, Vec<Vec<f64>>)> {
    assert!(
        kinds.len() == w_f.len() && kinds.len() == lambdas.len(),
        "{} kinds, {} weight vectors, {} lambdas",
        kinds.len(),
        w_f.len(),
        lambdas.len()
    );
    let mut terms: Vec<(&Features, &[f64])> = vec![(features, w_d)];
    terms.extend(kinds.iter().zip(w_f).map(|(f, w)| (f.features, &w[..])));
    ev.plan(&terms)?;
    let v = ev.policy().expected_start_value(successes.start().probs());
    let mut starts = vec![successes.start()];
    starts.extend(kinds.iter().map(|f| f.demos.start()));
    let mut maps = vec![features];
    maps.extend(kinds.iter().map(|f| f.features));
    ev.push(&starts, &maps)?;
    let mu_d = ev.expectations(features)?.swap_remove(0);
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let mut dual = v - dot(w_d, successes.mu_tilde());
    let mut g_f = Vec::with_capacity(kinds.len());
    for (k, (f, w)) in kinds.iter().zip(w_f).enumerate() {
        dual += failure_dual_term(w, f.demos.mu_tilde(), lambdas[k]);
        let mu_f = ev.expectations(f.features)?.swap_remove(1 + k);
        g_f.push(failure_gradient(&mu_f, f.demos.mu_tilde(), w, lambdas[k]));
    }
    let g_d = mu_d
        .iter()
        .zip(successes.mu_tilde())
        .map(|(a, b)| a - b)
        .collect();
    Ok((dual, g_d, g_f))
}

/// The crate's README, its example compiled and run as a doctest.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
