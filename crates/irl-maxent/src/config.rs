//! Learner configuration, shared by MCE IRL and IRLF.

use mdp_core::{Features, Par};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use soft_planner::PlanSpec;

use crate::error::{IrlError, Result};
use crate::optim::Optimizer;

/// Where the reward weights start.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum InitialWeights {
    /// All zero (a uniform policy at the first iteration).
    Zeros,
    /// These weights.
    Explicit(Vec<f64>),
    /// Uniform on `[-scale, scale]` from a ChaCha8 stream seeded with `seed`.
    Random {
        /// Seed.
        seed: u64,
        /// Half-width.
        scale: f64,
    },
}

/// As a reader would write it: `zero`, `given`, `uniform on [-0.5, 0.5]
/// (seed 3)`.
impl std::fmt::Display for InitialWeights {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            InitialWeights::Zeros => f.write_str("zero"),
            InitialWeights::Explicit(_) => f.write_str("given"),
            InitialWeights::Random { seed, scale } => {
                write!(f, "uniform on [-{scale}, {scale}] (seed {seed})")
            }
        }
    }
}

impl InitialWeights {
    /// The weights for `k` features.
    ///
    /// # Errors
    /// [`mdp_core::MdpError::FeatureCount`] for explicit weights of another
    /// length, [`mdp_core::MdpError::NotFinite`], or
    /// [`IrlError::InvalidConfig`] for a bad scale.
    pub fn materialise(&self, features: &Features) -> Result<Vec<f64>> {
        let k = features.n_features();
        let w = match self {
            InitialWeights::Zeros => mdp_core::try_zeros(k, "the initial weights")?,
            InitialWeights::Explicit(w) => w.clone(),
            InitialWeights::Random { seed, scale } => {
                if !(scale.is_finite() && *scale >= 0.0) {
                    return Err(IrlError::InvalidConfig {
                        name: "initial_weights.scale",
                        value: scale.to_string(),
                        expected: "finite and non-negative",
                    });
                }
                let mut rng = ChaCha8Rng::seed_from_u64(*seed);
                let mut w = mdp_core::try_zeros(k, "the initial weights")?;
                for x in &mut w {
                    *x = rng.random_range(-1.0..=1.0) * scale;
                }
                w
            }
        };
        features.check_weights("initial weights", &w)?;
        Ok(w)
    }
}

/// Which iterate a fit returns ([`LearnConfig::returned`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Returned {
    /// The iterate of smallest gradient (max-norm of `mu_pi|D - mu~D + l2
    /// w^D`, the feature mismatch when `l2 = 0`), the earliest on a tie;
    /// with IRLF, among the iterates of the final `lambda`.
    #[default]
    Best,
    /// The last iterate (the paper's protocol, which reads the policy after a
    /// fixed number of steps).
    Last,
}

/// What the loop does once it has shown that the fit cannot succeed
/// ([`crate::StopReason::Unbounded`], [`crate::StopReason::Diverged`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum OnFailure {
    /// Stop there (the default).
    #[default]
    Stop,
    /// Go on to the other stopping rules (an experiment that runs a fixed
    /// number of iterations); the stop reason still names the failure and
    /// the iterate where it was found.
    Continue,
}

/// Configuration of the gradient loop on `w^D` (eq. 19), shared by MCE IRL
/// and IRLF.
///
/// A run stops at the first of: the gradient (max-norm; the feature
/// mismatch when `l2 = 0`) below `tolerance`, the dual's relative change
/// below `dual_tolerance`, a proof that the dual is unbounded below or that
/// the iteration diverges (unless `on_failure` is [`OnFailure::Continue`]),
/// the planner-call budget spent, `max_iterations` iterates; the reason is
/// [`crate::Fit::stop`].
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct LearnConfig {
    /// Step size `alpha` of the fixed step `w <- w - alpha (mu_pi - mu~)`
    /// (Adam has its own step; L-BFGS finds its step by line search).
    pub learning_rate: f64,
    /// How the weights move: the paper's fixed step (the default), Adam or
    /// L-BFGS.
    #[cfg_attr(feature = "serde", serde(default))]
    pub optimizer: Optimizer,
    /// Number of iterates at most (each a planned policy in the history;
    /// with L-BFGS an iterate may cost several planner calls).
    pub max_iterations: usize,
    /// Stop when the feature mismatch `max_k |mu_pi,k - mu~_k|` (max-norm)
    /// is below this (0 never stops early).
    pub tolerance: f64,
    /// Stop when the dual's change between iterates, relative to its
    /// magnitude, `|g_{i-1} - g_i| / |g_{i-1}|`, is at most this (0 never
    /// stops early).
    #[cfg_attr(feature = "serde", serde(default))]
    pub dual_tolerance: f64,
    /// Stop before a planner call beyond this many (`None`: no budget).
    #[cfg_attr(feature = "serde", serde(default))]
    pub max_planner_calls: Option<usize>,
    /// Starting weights.
    pub initial_weights: InitialWeights,
    /// The planner: horizon, discount (also used to discount the model's and
    /// the empirical feature expectations, so the gradient is exact), mode.
    pub plan: PlanSpec,
    /// Threads.
    pub par: Par,
    /// Scatter chunks of the forward pass (results depend on it, not on threads).
    pub forward_chunks: usize,
    /// An L2 penalty `(l2 / 2) ||w^D||^2` added to the dual (0: none). With
    /// `l2 > 0` the dual is strongly convex and always has a minimiser,
    /// where `mu_pi|D - mu~D = -l2 w^D`; use it when the demonstrations'
    /// feature expectations may be out of the model's reach (sampled
    /// trajectories under stochastic dynamics).
    #[cfg_attr(feature = "serde", serde(default))]
    pub l2: f64,
    /// Which iterate the fit returns (the best by default).
    #[cfg_attr(feature = "serde", serde(default))]
    pub returned: Returned,
    /// Whether a fit that cannot succeed stops (the default) or goes on.
    #[cfg_attr(feature = "serde", serde(default))]
    pub on_failure: OnFailure,
}

impl LearnConfig {
    /// Defaults for horizon `h`: the fixed step 0.1, 100 iterations,
    /// tolerance 1e-6, no dual tolerance or planner budget, zero start,
    /// exact time-indexed undiscounted planning, no L2 penalty, the best
    /// iterate returned, a stop on a fit that cannot succeed.
    pub fn new(horizon: usize) -> Self {
        LearnConfig {
            learning_rate: 0.1,
            optimizer: Optimizer::Fixed,
            max_iterations: 100,
            tolerance: 1e-6,
            dual_tolerance: 0.0,
            max_planner_calls: None,
            initial_weights: InitialWeights::Zeros,
            plan: PlanSpec::time_indexed(horizon),
            par: Par::Rayon,
            forward_chunks: feature_expect::DEFAULT_CHUNKS,
            l2: 0.0,
            returned: Returned::Best,
            on_failure: OnFailure::Stop,
        }
    }

    /// An upper estimate of how many vectors of length `K` (the feature
    /// count) a fit with this configuration holds at its peak: the history
    /// keeps each iterate's weights, `w^D` and with failures `w^F` (at most
    /// `max_iterations` iterates, and at most `max_planner_calls`), the
    /// loop its gradient, expectations and the optimizer's state (Adam's two
    /// moments, L-BFGS's curvature pairs), and the summary the returned
    /// weights and expectations. With `K` large and the model small these
    /// vectors are the fit's memory, whatever the model's size: a caller can
    /// refuse a declared feature count that cannot fit before it plans.
    ///
    /// The `irlf` command's memory tests check it against the measured peak
    /// of fits with each optimizer, with and without failures.
    pub fn feature_vectors_held(&self, with_failures: bool) -> u64 {
        self.feature_vectors_held_kinds(usize::from(with_failures))
    }

    /// As [`LearnConfig::feature_vectors_held`] for IRLF with `kinds` kinds
    /// of failure (0: MCE IRL), each with a feature map of `K` features:
    /// every kind adds its `w^{F_k}` to each iterate and its expectations
    /// and multiplier to the loop.
    pub fn feature_vectors_held_kinds(&self, kinds: usize) -> u64 {
        // Every iterate costs a planner call, so the call budget bounds the
        // history as well.
        let iterates = self
            .max_iterations
            .min(self.max_planner_calls.unwrap_or(usize::MAX)) as u64
            + 1;
        let optimizer = match &self.optimizer {
            Optimizer::Fixed => 0,
            Optimizer::Adam(_) => 2,
            Optimizer::Lbfgs(l) => 3 + 2 * (l.memory as u64).min(iterates),
        };
        let kinds = kinds as u64;
        let (fixed, per_iterate) = (5 + 3 * kinds, 1 + kinds);
        fixed + optimizer + per_iterate * iterates
    }

    /// Checks every parameter.
    ///
    /// # Errors
    /// [`IrlError::InvalidConfig`] or the planner's error.
    pub fn check(&self) -> Result<()> {
        if !(self.learning_rate.is_finite() && self.learning_rate > 0.0) {
            return Err(IrlError::InvalidConfig {
                name: "learning_rate",
                value: self.learning_rate.to_string(),
                expected: "finite and positive",
            });
        }
        if self.max_iterations == 0 {
            return Err(IrlError::InvalidConfig {
                name: "max_iterations",
                value: "0".into(),
                expected: "at least 1",
            });
        }
        if !(self.tolerance.is_finite() && self.tolerance >= 0.0) {
            return Err(IrlError::InvalidConfig {
                name: "tolerance",
                value: self.tolerance.to_string(),
                expected: "finite and non-negative",
            });
        }
        if !(self.dual_tolerance.is_finite() && self.dual_tolerance >= 0.0) {
            return Err(IrlError::InvalidConfig {
                name: "dual_tolerance",
                value: self.dual_tolerance.to_string(),
                expected: "finite and non-negative",
            });
        }
        if self.max_planner_calls == Some(0) {
            return Err(IrlError::InvalidConfig {
                name: "max_planner_calls",
                value: "0".into(),
                expected: "at least 1",
            });
        }
        if !(self.l2.is_finite() && self.l2 >= 0.0) {
            return Err(IrlError::InvalidConfig {
                name: "l2",
                value: self.l2.to_string(),
                expected: "finite and non-negative",
            });
        }
        self.optimizer.check()?;
        if self.forward_chunks == 0 {
            return Err(IrlError::InvalidConfig {
                name: "forward_chunks",
                value: "0".into(),
                expected: "at least 1",
            });
        }
        self.plan.check()?;
        Ok(())
    }
}
