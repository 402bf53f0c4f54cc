//! What a fit needs, in one `use irlf::prelude::*;`: the model types, the
//! planner and the forward pass, the demonstrations, both learners with
//! their configurations, and what a fit returns (its history and why it
//! stopped).
//!
//! ```
//! use irlf::prelude::*;
//!
//! // A two-state model: action 0 stays, action 1 switches.
//! let mut b = TransitionBuilder::new(2, 2);
//! for s in 0..2 {
//!     b.add(s, 0, s, 1.0)?.add(s, 1, 1 - s, 1.0)?;
//! }
//! let t = b.build()?;
//! let phi = Features::sparse_binary_from_rows(Support::State, 1, &[vec![], vec![0u32]])?;
//! let pi = SoftPlanner::new(PlanSpec::time_indexed(3), Par::Seq).plan(&t, &phi.reward(&[1.0]))?;
//! // Rewarded in state 1, the policy switches there from state 0 more often than not.
//! assert!(pi.prob(0, 0, 1) > 0.5);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub use crate::{FailureKind, Failures, Irlf, IrlfConfig, Lambda};
pub use feature_expect::{feature_expectations, ForwardPass, Granularity, Occupancy};
pub use irl_maxent::{
    Adam, AdamScale, Demonstrations, FailureKindRecord, Fit, FitFailure, InitialWeights, IrlError,
    IterationRecord, Lbfgs, LearnConfig, MaxEntIrl, Observer, OnFailure, Optimizer, Returned,
    StopReason,
};
pub use mdp_core::{
    CompactTransition, Dataset, Dynamics, FactoredTransition, Features, Mdp, MdpError, Par,
    StartDistribution, Support, SyntheticMdp, Trajectory, Transition, TransitionBuilder,
};
pub use soft_planner::{PlanSpec, Policy, SoftPlanner};
