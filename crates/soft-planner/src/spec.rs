//! What to plan: horizon, discount and policy mode.

use crate::error::{PlannerError, Result};

/// When discounted soft value iteration for a stationary policy stops.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Sweeps {
    /// Exactly this many sweeps from `V = 0` (the authors' code uses `h`
    /// sweeps with discount 0.9-0.95).
    Fixed(usize),
    /// Until `max_s |V_{k+1}(s) - V_k(s)| < tol`, at most `max_sweeps`.
    Tolerance {
        /// Sup-norm threshold.
        tol: f64,
        /// Upper bound on sweeps.
        max_sweeps: usize,
    },
}

/// The kind of policy to compute.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum PlanMode {
    /// The exact maximum causal entropy solution for horizon `h`: one policy
    /// `pi_t` per step `t = 1..h`, from the backward recursion with
    /// `V_{h+1} = 0`.
    TimeIndexed,
    /// One policy `pi` used at every step, from discounted soft value
    /// iteration.
    Stationary(Sweeps),
}

/// A planning request: horizon `h` (the number of decisions the policy is
/// applied for), discount `gamma` and mode.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PlanSpec {
    /// Number of decisions `h`.
    pub horizon: usize,
    /// Discount `gamma` in `(0, 1]`.
    pub discount: f64,
    /// Time-indexed or stationary.
    pub mode: PlanMode,
}

/// As a reader would write it: `time-indexed, h = 15, undiscounted` or
/// `stationary from 15 sweeps, gamma = 0.95, applied for h = 15 steps`.
impl std::fmt::Display for PlanSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let gamma = if self.discount == 1.0 {
            "undiscounted".to_string()
        } else {
            format!("gamma = {}", self.discount)
        };
        match self.mode {
            PlanMode::TimeIndexed => write!(f, "time-indexed, h = {}, {gamma}", self.horizon),
            PlanMode::Stationary(Sweeps::Fixed(n)) => write!(
                f,
                "stationary from {n} sweeps, {gamma}, applied for h = {} steps",
                self.horizon
            ),
            PlanMode::Stationary(Sweeps::Tolerance { tol, max_sweeps }) => write!(
                f,
                "stationary, sweeps until the change is below {tol:e} (at most {max_sweeps}), {gamma}, applied for h = {} steps",
                self.horizon
            ),
        }
    }
}

impl PlanSpec {
    /// The exact undiscounted finite-horizon policy (the paper's setting).
    pub fn time_indexed(horizon: usize) -> Self {
        PlanSpec {
            horizon,
            discount: 1.0,
            mode: PlanMode::TimeIndexed,
        }
    }

    /// A stationary policy from a fixed number of discounted sweeps.
    pub fn stationary(horizon: usize, discount: f64, sweeps: usize) -> Self {
        PlanSpec {
            horizon,
            discount,
            mode: PlanMode::Stationary(Sweeps::Fixed(sweeps)),
        }
    }

    /// The same request with another discount.
    pub fn with_discount(mut self, discount: f64) -> Self {
        self.discount = discount;
        self
    }

    /// Checks the request.
    ///
    /// # Errors
    /// [`PlannerError::InvalidHorizon`], [`PlannerError::InvalidDiscount`] or
    /// [`PlannerError::InvalidSweeps`].
    pub fn check(&self) -> Result<()> {
        if self.horizon == 0 {
            return Err(PlannerError::InvalidHorizon {
                horizon: self.horizon,
            });
        }
        if !(self.discount > 0.0 && self.discount <= 1.0) {
            return Err(PlannerError::InvalidDiscount {
                discount: self.discount,
            });
        }
        match self.mode {
            PlanMode::TimeIndexed => Ok(()),
            PlanMode::Stationary(Sweeps::Fixed(0)) => Err(PlannerError::InvalidSweeps {
                reason: "zero sweeps".to_string(),
            }),
            PlanMode::Stationary(Sweeps::Tolerance { tol, max_sweeps }) => {
                if !(tol > 0.0 && tol.is_finite()) {
                    Err(PlannerError::InvalidSweeps {
                        reason: format!("tolerance must be positive and finite, got {tol}"),
                    })
                } else if max_sweeps == 0 {
                    Err(PlannerError::InvalidSweeps {
                        reason: "max_sweeps is zero".to_string(),
                    })
                } else {
                    Ok(())
                }
            }
            PlanMode::Stationary(Sweeps::Fixed(_)) => Ok(()),
        }
    }
}
