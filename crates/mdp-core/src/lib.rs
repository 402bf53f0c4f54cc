//! # mdp-core
//!
//! The model layer of irlf-rs, the bottom of the crate stack
//! (`mdp-core` ← `soft-planner` ← `feature-expect` ← `irl-maxent` ← `irlf`).
//! It holds the MDP/R of section 2 of *Inverse Reinforcement Learning from
//! Failure* (Shiarlis, Messias & Whiteson, AAMAS 2016) and the data learned
//! from:
//!
//! - [`Transition`]: `P(s' | s, a)` as a validated CSR matrix of shape
//!   `(S * A, S)`, rows numbered `s * A + a`, `u32` successor indices. It is
//!   never densified; `Transition::as_sprs` (the `sprs` feature) gives a
//!   zero-copy `sprs` view.
//! - [`CompactTransition`]: the same model with `f32` probabilities and
//!   `u32` row pointers (36 % fewer bytes per sweep), for the memory-bound
//!   passes at the paper's scale; see its documentation for what the
//!   rounding costs.
//! - [`FactoredTransition`]: a product `P_C(c' | c, a) P_P(p' | p)` of an
//!   action-dependent and an action-independent factor (a robot and a
//!   person), applied factor by factor without materialising the product;
//!   [`PassiveRestriction`] cuts it down to the passive states reachable
//!   from a seed set, on which plans and forward passes from starts inside
//!   it give the full model's results.
//! - [`Features`]: reward features `phi_k` (eq. 2), per state or per
//!   state-action, dense (viewable through `faer` with the `faer` feature)
//!   or sparse binary or valued, and the
//!   reward `R = w . phi` ([`Features::reward`], [`Reward`]).
//! - [`Mdp`]: a transition with its features, saved and loaded with
//!   `postcard` behind a checksummed header (`Mdp::save`, `Mdp::load`; the
//!   `serde` feature).
//! - [`Trajectory`], [`Dataset`]: demonstrations, from `(state, action)`
//!   sequences or recorded episodes checked against the model
//!   ([`Dataset::from_state_actions`], [`Dataset::from_episodes`]); the empirical feature
//!   expectation of eq. (5) and the start distribution `P_D(s_1) = N_1(s)/N`
//!   of eq. (6) ([`StartDistribution`]).
//! - [`Dynamics`]: the narrow operator interface (a backup `v -> P v` over a
//!   block of states, a push of state-action mass, a successor sampler, and
//!   optional once-per-sweep stages for factored models) through which every
//!   algorithm above reaches the transition. Storage details stay in this
//!   crate.
//! - [`SyntheticMdp`]: seeded random models, up to the paper's scale.
//! - [`Par`]: parallelism as an argument; every kernel is bit-identical for
//!   any thread count.
//! - [`MemoryBudget`]: the most bytes a computation may plan to hold (a
//!   setting, `IRLF_MAX_MEMORY`, or the memory the machine has available),
//!   so that a size a declared count sets, not data of that size, is
//!   refused before it is allocated ([`MdpError::OverBudget`]).
//!
//! Everything is validated on construction and every failure is a typed
//! [`MdpError`] naming what is wrong and where, such as
//! [`MdpError::RowNotStochastic`] with the state, action and sum.
//!
//! ## Features
//!
//! None is on by default: the crate then depends on `rayon`, `rand`,
//! `rand_chacha` and `thiserror` only.
//!
//! - `serde`: serde derives on the model and data types, and the model
//!   file (`Mdp::save`, `Mdp::load`, `Mdp::to_bytes`, `Mdp::from_bytes`;
//!   postcard, not bincode, which is unmaintained: RUSTSEC-2025-0141).
//! - `faer`: `Features::as_faer`, a faer view of a dense feature map
//!   ([`Features::dense_values`] gives the same values without it).
//! - `sprs`: `Transition::as_sprs`, a zero-copy sprs view of the CSR
//!   arrays ([`Transition::csr`] gives them without it).
//!
//! `rayon` is not optional: it is the engine of [`Par::Rayon`], and every
//! kernel's bit-identity across thread counts is tested through it; it is
//! pure Rust and builds in seconds.
//!
//! ## Examples
//!
//! `examples/csr_model.rs`: a model from your own CSR arrays, and the
//! error a bad row gets (`cargo run -p mdp-core --example csr_model`).
//!
//! ```
//! use mdp_core::{Dataset, Features, Support, Trajectory, TransitionBuilder};
//!
//! // Two states, two actions: action 0 stays, action 1 moves to the other state.
//! let mut b = TransitionBuilder::new(2, 2);
//! for s in 0..2 {
//!     b.add(s, 0, s, 1.0)?;
//!     b.add(s, 1, 1 - s, 1.0)?;
//! }
//! let transition = b.build()?;
//! // One binary feature: "in state 1".
//! let features = Features::sparse_binary_from_rows(Support::State, 1, &[vec![], vec![0u32]])?;
//! let data = Dataset::new(vec![Trajectory::new(vec![0, 1, 1], vec![1, 0, 0])], 2, 2)?;
//! let mu = data.feature_expectations(&features, 2, 2, 1.0)?;
//! assert_eq!(mu, vec![2.0]); // two of the three steps are in state 1
//! assert_eq!(data.start_distribution(2).probs(), &[1.0, 0.0]);
//!
//! // A row that does not sum to one is refused, with its state, action and sum.
//! let mut bad = TransitionBuilder::new(1, 1);
//! bad.add(0, 0, 0, 0.5)?;
//! let err = bad.build().unwrap_err();
//! assert!(err.to_string().contains("(state 0, action 0) sums to 0.5"));
//! # Ok::<(), mdp_core::MdpError>(())
//! ```

mod any;
mod budget;
mod buffers;
mod compact;
mod data;
mod dynamics;
mod error;
mod factored;
mod features;
pub mod hash;
mod kernels;
mod model;
mod par;
mod reach;
mod synthetic;
mod transition;

pub use any::AnyTransition;
pub use budget::{available_memory, MemoryBudget};
pub use buffers::{
    checked_len, resize_buffer, try_resize_buffer, try_zeros, write_atomic, AtomicFile,
};
pub use compact::CompactTransition;
pub use data::{Dataset, StartDistribution, Trajectory, START_SUM_TOLERANCE};
pub use dynamics::{spread_mass, BackupInput, Dynamics};
pub use error::{Factor, MdpError, Result};
pub use factored::{FactorCsr, FactoredTransition};
pub use features::{Features, Reward, Support};
pub use model::{Mdp, FORMAT_VERSION};
pub use par::Par;
pub use reach::PassiveRestriction;
pub use synthetic::{SyntheticFactored, SyntheticMdp};
pub use transition::{Transition, TransitionBuilder, ROW_SUM_TOLERANCE};

/// The crate's README, its example compiled and run as a doctest.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
