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

/// The closed-form multiplier as the shared loop's [`Auxiliary`].
struct FailureTerm<'a> {
    failures: Failures<'a>,
    schedule: Lambda,
    /// The `lambda` the next update solves eq. (38) with.
    next_lambda: f64,
    /// The `lambda` that produced `weights` (the initial one for the
    /// initial zero weights), reported with them and used in the dual.
    lambda: f64,
    weights: Vec<f64>,
}

impl Auxiliary for FailureTerm<'_> {
    fn features(&self) -> &Features {
        self.failures.features
    }

    fn start(&self) -> &StartDistribution {
        self.failures.demos.start()
    }

    fn weights(&self) -> &[f64] {
        &self.weights
    }

    fn lambda(&self) -> f64 {
        self.lambda
    }

    fn dual_term(&self) -> f64 {
        failure_dual_term(&self.weights, self.failures.demos.mu_tilde(), self.lambda)
    }

    fn check(&self, n_states: usize, horizon: usize) -> Result<()> {
        let f = self.failures.features;
        let d = self.failures.demos;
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
        Ok(())
    }

    fn update(&mut self, mu_pi: &[f64]) {
        self.weights =
            closed_form_failure_weights(mu_pi, self.failures.demos.mu_tilde(), self.next_lambda);
        self.lambda = self.next_lambda;
        self.next_lambda = self.schedule.next(self.next_lambda);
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
        let mut term = failures.map(|f| FailureTerm {
            failures: f,
            schedule: self.config.lambda,
            next_lambda: self.config.lambda.initial(),
            lambda: self.config.lambda.initial(),
            weights: vec![0.0; f.features.n_features()],
        });
        let aux = term.as_mut().map(|t| t as &mut dyn Auxiliary);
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
    ev.plan(&[(features, w_d), (failures.features, w_f)])?;
    let v = ev.policy().expected_start_value(successes.start().probs());
    ev.push(
        &[successes.start(), failures.demos.start()],
        &[features, failures.features],
    )?;
    let mu_d = ev.expectations(features)?.swap_remove(0);
    let mu_f = ev.expectations(failures.features)?.swap_remove(1);
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let dual = v - dot(w_d, successes.mu_tilde())
        + failure_dual_term(w_f, failures.demos.mu_tilde(), lambda);
    let g_d = mu_d
        .iter()
        .zip(successes.mu_tilde())
        .map(|(a, b)| a - b)
        .collect();
    let g_f = failure_gradient(&mu_f, failures.demos.mu_tilde(), w_f, lambda);
    Ok((dual, g_d, g_f))
}

/// The crate's README, its example compiled and run as a doctest.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
