//! The error type of `irl-maxent` (also used by `irlf`).

/// Result alias for this crate.
pub type Result<T, E = IrlError> = std::result::Result<T, E>;

/// What is wrong with a learning request.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IrlError {
    /// A configuration value is out of its range.
    #[error("invalid config: {name} = {value} ({expected})")]
    InvalidConfig {
        /// The parameter.
        name: &'static str,
        /// Its value, printed.
        value: String,
        /// What it must be.
        expected: &'static str,
    },
    /// Demonstrations of a length other than the planning horizon.
    #[error("{which} demonstrations have length {found} but the planner's horizon is {expected}")]
    HorizonMismatch {
        /// `"successful"` or `"failed"`.
        which: &'static str,
        /// Planner horizon.
        expected: usize,
        /// Trajectory length.
        found: usize,
    },
    /// The planner refused the request.
    #[error(transparent)]
    Planner(#[from] soft_planner::PlannerError),
    /// The forward pass refused the request.
    #[error(transparent)]
    Expect(#[from] feature_expect::ExpectError),
    /// The model, features or data are malformed or do not fit.
    #[error(transparent)]
    Model(#[from] mdp_core::MdpError),
}
