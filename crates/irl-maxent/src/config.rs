//! Learner configuration, shared by MCE IRL and IRLF.

use mdp_core::{Features, Par};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use soft_planner::PlanSpec;

use crate::error::{IrlError, Result};

/// Where the reward weights start.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
            InitialWeights::Zeros => vec![0.0; k],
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
                (0..k)
                    .map(|_| rng.random_range(-1.0..=1.0) * scale)
                    .collect()
            }
        };
        features.check_weights("initial weights", &w)?;
        Ok(w)
    }
}

/// Configuration of the gradient loop on `w^D` (eq. 19), shared by MCE IRL
/// and IRLF.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LearnConfig {
    /// Step size `alpha` of `w <- w - alpha (mu_pi - mu~)`.
    pub learning_rate: f64,
    /// Number of planning iterations at most.
    pub max_iterations: usize,
    /// Stop when `max_k |mu_pi,k - mu~_k| < tolerance` (0 never stops early).
    pub tolerance: f64,
    /// Starting weights.
    pub initial_weights: InitialWeights,
    /// The planner: horizon, discount (also used to discount the model's and
    /// the empirical feature expectations, so the gradient is exact), mode.
    pub plan: PlanSpec,
    /// Threads.
    pub par: Par,
    /// Scatter chunks of the forward pass (results depend on it, not on threads).
    pub forward_chunks: usize,
}

impl LearnConfig {
    /// Defaults for horizon `h`: step 0.1, 100 iterations, tolerance 1e-6,
    /// zero start, exact time-indexed undiscounted planning.
    pub fn new(horizon: usize) -> Self {
        LearnConfig {
            learning_rate: 0.1,
            max_iterations: 100,
            tolerance: 1e-6,
            initial_weights: InitialWeights::Zeros,
            plan: PlanSpec::time_indexed(horizon),
            par: Par::Rayon,
            forward_chunks: feature_expect::DEFAULT_CHUNKS,
        }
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
