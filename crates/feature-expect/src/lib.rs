//! # feature-expect
//!
//! Feature expectations, the statistics IRL matches (section 2 of Shiarlis,
//! Messias & Whiteson, AAMAS 2016):
//!
//! - empirical, eq. (5): `mu~_k = (1/N) sum_tau sum_t phi_k(s_t, a_t)`, from a
//!   dataset ([`empirical`], which is [`mdp_core::Dataset::feature_expectations`]);
//! - of a policy, eq. (6): `mu_k^pi|D = sum_s P_D(s_1 = s) mu_k^pi|s_1=s`,
//!   from a forward propagation of the start distribution under `pi_t` for
//!   `h` steps ([`ForwardPass`], [`Occupancy`], [`feature_expectations`]);
//! - the value of a policy, eq. (4): `V = w . mu` ([`value`]).
//!
//! For the common single-start case, [`of_policy`] runs the forward pass and
//! the expectations in one call, and [`of_weights`] also plans the soft
//! policy of a reward `w . phi` first (an expert's exact expectations).
//!
//! Third in the stack (`mdp-core` ← `soft-planner` ← **`feature-expect`** ←
//! `irl-maxent` ← `irlf`). Several start distributions (D's, F's, a test
//! set's) are pushed together: one read of the model per step serves all of
//! them. The forward pass reaches the model only through
//! [`mdp_core::Dynamics::push`]; it scatters into a fixed number of per-chunk
//! buffers summed in a fixed order, so it is parallel, free of atomics and
//! races, and bit-identical for any thread count.
//!
//! ## Features
//!
//! One feature, `serde` (off by default): serde derives on [`Occupancy`]
//! and [`Granularity`] (and on the types of the crates below).
//!
//! ## Example
//! ```
//! use mdp_core::{Features, Par, StartDistribution, Support, TransitionBuilder};
//! use feature_expect::{feature_expectations, ForwardPass};
//! use soft_planner::{PlanSpec, SoftPlanner};
//!
//! // Two states; action 0 stays, action 1 switches. Feature: "in state 1".
//! let mut b = TransitionBuilder::new(2, 2);
//! for s in 0..2 {
//!     b.add(s, 0, s, 1.0)?.add(s, 1, 1 - s, 1.0)?;
//! }
//! let t = b.build()?;
//! let phi = Features::sparse_binary_from_rows(Support::State, 1, &[vec![], vec![0u32]])?;
//! // Zero reward: the max-ent policy is uniform.
//! let pi = SoftPlanner::new(PlanSpec::time_indexed(3), Par::Seq).plan(&t, &phi.reward(&[0.0]))?;
//! let start = StartDistribution::from_states(&[0], 2)?;
//! let occ = ForwardPass::new(Par::Seq).occupancy(&t, &pi, &[&start], 1.0)?;
//! assert!((occ.total(0) - 3.0).abs() < 1e-12); // h units of mass
//! let mu = feature_expectations(&occ, &phi, Par::Seq)?;
//! // P(state 1) is 0 at t = 1, then 1/2 at t = 2 and t = 3.
//! assert!((mu[0][0] - 1.0).abs() < 1e-12);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod error;
mod expect;
mod forward;

pub use error::{ExpectError, Result};
pub use expect::{feature_expectations, value};
pub use forward::{ForwardPass, Granularity, Occupancy, DEFAULT_CHUNKS};

use mdp_core::{Dataset, Dynamics, Features, Par, StartDistribution};
use soft_planner::{PlanSpec, Policy, SoftPlanner};

/// `mu^pi` of eq. (6) for one start distribution: `policy` pushed from
/// `start` for its horizon ([`ForwardPass::occupancy`], discounted by
/// `discount^(t-1)`), then [`feature_expectations`].
///
/// # Errors
/// Those of [`ForwardPass::occupancy`] and [`feature_expectations`].
pub fn of_policy<D: Dynamics + ?Sized>(
    dynamics: &D,
    features: &Features,
    policy: &Policy,
    start: &StartDistribution,
    discount: f64,
    par: Par,
) -> Result<Vec<f64>> {
    let occ = ForwardPass::new(par).occupancy(dynamics, policy, &[start], discount)?;
    Ok(feature_expectations(&occ, features, par)?.swap_remove(0))
}

/// The feature expectations of the soft-optimal policy for the reward
/// `weights . phi`: planned by `spec` ([`SoftPlanner`]), then
/// [`of_policy`] from `start` with the spec's discount. This is what an
/// expert of those weights demonstrates exactly.
///
/// # Errors
/// [`ExpectError::Model`] for weights that do not fit the features,
/// [`ExpectError::Planner`] for a plan that fails, and those of
/// [`of_policy`].
pub fn of_weights<D: Dynamics + ?Sized>(
    dynamics: &D,
    features: &Features,
    weights: &[f64],
    spec: PlanSpec,
    start: &StartDistribution,
    par: Par,
) -> Result<Vec<f64>> {
    features.check_weights("weights", weights)?;
    let pi = SoftPlanner::new(spec, par).plan(dynamics, &features.reward(weights))?;
    of_policy(dynamics, features, &pi, start, spec.discount, par)
}

/// The empirical feature expectation of eq. (5) (discounted by `gamma^(t-1)`
/// when `discount < 1`).
///
/// # Errors
/// [`mdp_core::MdpError::FeatureRows`] if the features do not fit the model.
pub fn empirical(
    data: &Dataset,
    features: &Features,
    n_states: usize,
    n_actions: usize,
    discount: f64,
) -> Result<Vec<f64>> {
    Ok(data.feature_expectations(features, n_states, n_actions, discount)?)
}

/// The crate's README, its example compiled and run as a doctest.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
