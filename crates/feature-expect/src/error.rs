//! The error type of `feature-expect`.

/// Result alias for this crate.
pub type Result<T, E = ExpectError> = std::result::Result<T, E>;

/// What is wrong with a forward-pass request.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExpectError {
    /// No start distribution was given.
    #[error("no start distribution given: push at least one")]
    NoStarts,
    /// A start distribution has a different number of states from the model.
    #[error("start distribution {index} has {found} states, the model has {expected}")]
    StartSize {
        /// Which distribution.
        index: usize,
        /// Model states.
        expected: usize,
        /// Its length.
        found: usize,
    },
    /// The policy was planned for another model.
    #[error("policy is for {policy_states} states x {policy_actions} actions, the model has {model_states} x {model_actions}")]
    PolicyShape {
        /// Policy states.
        policy_states: usize,
        /// Policy actions.
        policy_actions: usize,
        /// Model states.
        model_states: usize,
        /// Model actions.
        model_actions: usize,
    },
    /// The discount must lie in `(0, 1]`.
    #[error("discount must lie in (0, 1], got {discount}")]
    InvalidDiscount {
        /// The discount.
        discount: f64,
    },
    /// Per-state-action features need a per-state-action occupancy.
    #[error("per-state-action features need an occupancy with Granularity::StateAction, got a per-state one")]
    NeedsActions,
    /// Zero chunks were requested.
    #[error("the forward pass needs at least one chunk")]
    NoChunks,
    /// The model or features are malformed or do not fit.
    #[error(transparent)]
    Model(#[from] mdp_core::MdpError),
    /// Planning the policy failed ([`crate::of_weights`]).
    #[error(transparent)]
    Planner(#[from] soft_planner::PlannerError),
}
