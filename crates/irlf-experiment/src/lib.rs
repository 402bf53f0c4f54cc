//! # experiment
//!
//! The evaluation protocol of section 4 of Shiarlis, Messias & Whiteson
//! (AAMAS 2016), written once for every domain and for any transition model
//! behind [`mdp_core::Dynamics`] ([`Model`]: CSR, factored, or the
//! caller's own). A domain supplies its model,
//! ground-truth weights (`w^D*`, `w^F*`) and protocol defaults as a
//! [`Scenario`] and a [`Protocol`]; [`run_scenario`] then
//!
//! 1. draws the test initial states once (seeded) and computes the reference
//!    values of the soft-optimal policies of `R^D*` and `R^F*` on them;
//! 2. for every run (seeded, in parallel, aggregated in run order) draws the
//!    training initial states of D and F, computes the demonstrations'
//!    feature expectations exactly (a forward pass of the expert policy) or
//!    from sampled trajectories, and trains IRL (MCE IRL), IRLF with fixed
//!    `lambda` and IRLF with annealed `lambda`;
//! 3. records at every iteration `V_D,test = w^D* . mu_pi|test` and
//!    `V_F,test = w^F* . mu_pi|test` of the current policy (undiscounted,
//!    `h` steps, from the empirical distribution of the test states);
//! 4. aggregates mean and standard error over runs.
//!
//! [`write_outputs`] writes `summary.json` and `curves.csv`;
//! figures are drawn by `xtask` from the same results.
//!
//! [`stats`] holds the paired statistics claims are judged by (per-run
//! statistics of a curve and the exact sign-flip permutation test), and
//! [`claims`] the claims as data ([`claims::ClaimSpec`]: source, statement,
//! learner against learner or a reference, statistic, direction) with their
//! evaluation on a scenario's per-run curves.
//!
//! [`domain`] is the interface a domain crate implements for the
//! reproduction driver ([`domain::Domain`]: run a preset, return the summary,
//! a report section and the figures as data); [`Hooks`] let a domain draw
//! initial states its own way and measure the behaviour of policies.
//!
//! Sits above `irlf`, below the domain crates.

pub mod claims;
pub mod domain;
mod figure;
mod protocol;
mod report;
pub mod stats;

pub use protocol::{
    behaviour_seed, run_scenario, run_scenario_with, sample_dataset, Band, Behaviour,
    BehaviourProbe, Hooks, LearnerResult, Model, Protocol, Reference, RunConfig, RunFinal,
    Scenario, ScenarioConfig, ScenarioResult, StartRole, StartSampler, Stat, LEARNERS,
    PARALLEL_RUNS_MAX_POLICY_BYTES,
};
pub use report::{
    behaviour_table, claims_section, finals_table, peak_rss_bytes, settings_line, value_panels,
    write_outputs, Summary,
};

/// The crate's README, its example compiled and run as a doctest.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
