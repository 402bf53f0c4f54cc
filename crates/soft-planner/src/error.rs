//! The error type of `soft-planner`.

/// Result alias for this crate.
pub type Result<T, E = PlannerError> = std::result::Result<T, E>;

/// What is wrong with a planning request.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlannerError {
    /// The horizon must be at least one step.
    #[error("horizon must be at least 1 step, got {horizon}")]
    InvalidHorizon {
        /// The horizon given.
        horizon: usize,
    },
    /// The discount must lie in `(0, 1]`.
    #[error("discount must lie in (0, 1], got {discount}")]
    InvalidDiscount {
        /// The discount given.
        discount: f64,
    },
    /// A stationary policy needs at least one sweep, and a positive finite tolerance.
    #[error("invalid sweep setting: {reason}")]
    InvalidSweeps {
        /// What is wrong.
        reason: String,
    },
    /// A demonstration is longer than the policy's horizon.
    #[error("trajectory {trajectory} has {length} steps but the time-indexed policy covers only {horizon}")]
    TrajectoryTooLong {
        /// Index of the trajectory.
        trajectory: usize,
        /// Its length.
        length: usize,
        /// The policy's horizon.
        horizon: usize,
    },
    /// A given policy row is not a probability distribution.
    #[error("policy at step {step} (from 0), state {state} is not a distribution: entries must be finite and non-negative and sum to 1, they sum to {sum}")]
    PolicyRow {
        /// Step index.
        step: usize,
        /// State.
        state: usize,
        /// Row sum.
        sum: f64,
    },
    /// A soft value left the range of `f64`: the reward is too large in
    /// magnitude to plan with (its sum over the horizon overflows).
    #[error("the soft value at step {step} (from 0; for a stationary policy, the sweep), state {state} is {value}: the reward is too large in magnitude to plan with (its sum over the horizon overflows f64); scale it down")]
    ValueOverflow {
        /// Step (time-indexed) or sweep (stationary), from 0.
        step: usize,
        /// The first state whose value is not finite.
        state: usize,
        /// The value (`inf`, `-inf` or NaN).
        value: f64,
    },
    /// The model or the reward is malformed.
    #[error(transparent)]
    Model(#[from] mdp_core::MdpError),
}
