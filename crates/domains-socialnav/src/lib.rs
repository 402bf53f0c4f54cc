//! # domains-socialnav
//!
//! The social-navigation experiment of section 4.3 of Shiarlis, Messias &
//! Whiteson (AAMAS 2016) on a synthetic stand-in. The paper learned from 47
//! teleoperated and 59 failed runs of a telepresence robot on a model of
//! 837,808 states built from private recordings; this crate generates its
//! data instead (specified in the repository's `docs/domains/socialnav.md`)
//! and builds a full product of similar size, **810,000 states**
//! (15^2 robot cells x 15^2 person cells x 16 person modes), 9 actions and
//! exactly 1,401 binary state-action features, on a factored transition
//! that is never materialised.
//!
//! - [`sim`]: the seeded continuous simulator (a holonomic robot, a standing
//!   or walking person, a 5 m x 5 m arena).
//! - [`generate`]: the scripted generators of D (expert runs) and F (three
//!   kinds of failure) with their acceptance rules.
//! - [`grid`]: the discretisation and the state numbering
//!   `s = r * n_P + p`.
//! - [`features`]: the 1,401 features, stored sparse.
//! - [`model`]: the factored transition counted from D, smoothed and
//!   symmetric, as a [`mdp_core::FactoredTransition`] that gives every
//!   demonstrated step of D and F non-zero probability.
//! - [`mod@ground_truth`]: `w^D*`, `w^F*` by MCE IRL with L-BFGS on D and on F
//!   to a max-norm mismatch of 0.05 (cached by configuration), and the
//!   learners' step chosen from the data.
//! - [`reach`]: [`Reachable`], the model restricted to the person states
//!   the starts and the data can reach (393,750 of the 810,000 states), on
//!   which the ground truth, the validation and the learners plan; states
//!   cross into it and back through its maps, so everything reported is in
//!   the grid's numbering.
//! - [`mod@behaviour`]: one measure of what a robot does (reach of the target
//!   region, contact, a walker's path, closest distance) for data and
//!   rollouts alike, and the ground truth's [`Validation`] against its data.
//! - [`SocialNav`]: the protocol of section 4.3 as this crate's
//!   [`irlf_experiment::domain::Domain`]: build, ground truth, validation, 100
//!   test starts, runs of IRL, IRLF and annealed IRLF, the claims of the
//!   section judged on paired runs, and Figures 6-8 as data.
//!
//! ```no_run
//! use domains_socialnav::{build, Settings};
//! use mdp_core::Dynamics;
//!
//! let built = build(&Settings::quick(2016)).unwrap();
//! assert_eq!(built.transition.n_states(), 9 * 9 * 9 * 9 * 16);
//! assert_eq!(built.features.n_features(), 1401);
//! ```

pub mod behaviour;
pub mod claims;
mod domain;
pub mod features;
mod figures;
pub mod generate;
pub mod grid;
pub mod ground_truth;
pub mod model;
pub mod reach;
mod report;
mod settings;
pub mod sim;

pub use behaviour::{
    behaviour, behaviour_in, draw_start_states, CellStats, Events, RolloutStats, Validation,
};
pub use domain::SocialNav;
pub use ground_truth::{
    choose_step, ground_truth, ground_truth_of, GroundTruth, GroundTruthFit, GroundTruthInput,
    StepChoice,
};
pub use reach::Reachable;
pub use settings::{build, Built, Settings, GROUND_TRUTH_L2};

/// What can go wrong in this domain.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A generated set would have no runs.
    #[error("the {set} set has no runs")]
    EmptyData {
        /// `"D"` or `"F"`.
        set: &'static str,
    },
    /// A scripted run was never accepted.
    #[error("run {index} ({kind}) was not accepted in {attempts} attempts")]
    Generation {
        /// The run's kind.
        kind: &'static str,
        /// Its index in the set.
        index: usize,
        /// Attempts made.
        attempts: usize,
    },
    /// The counted model is inconsistent.
    #[error("counted model: {0}")]
    Model(String),
    /// A transition, a feature map or a grid that do not fit each other.
    #[error("sizes do not fit: {0}")]
    Mismatch(String),
    /// Demonstrated steps the counted model gives probability zero.
    #[error(
        "{d} of D's and {f} of F's demonstrated steps have probability zero in the counted model"
    )]
    UnsupportedSteps {
        /// Steps of D.
        d: usize,
        /// Steps of F.
        f: usize,
    },
    /// A protocol result lacks what the claims are judged on.
    #[error("the result has no {0}")]
    IncompleteResult(String),
    /// A part of the summary could not be written as JSON.
    #[error("writing the summary as JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// A setting is out of range.
    #[error("setting {name} = {value}: expected {expected}")]
    Setting {
        /// The setting.
        name: &'static str,
        /// Its value.
        value: String,
        /// What it must be.
        expected: &'static str,
    },
    /// The caller interrupted a computation (nothing was cached).
    #[error("interrupted")]
    Interrupted,
    /// An option this domain does not know.
    #[error("{0}")]
    UnknownOption(#[from] irlf_experiment::domain::UnknownOption),
    /// A model error.
    #[error(transparent)]
    Mdp(#[from] mdp_core::MdpError),
    /// A learner error.
    #[error(transparent)]
    Learn(#[from] irl_maxent::IrlError),
    /// A planner error.
    #[error(transparent)]
    Plan(#[from] soft_planner::PlannerError),
    /// A claim could not be evaluated.
    #[error(transparent)]
    Claim(#[from] irlf_experiment::claims::ClaimError),
    /// Reading or writing the ground-truth cache.
    #[error("ground-truth cache {path}: {source}")]
    Cache {
        /// The file.
        path: std::path::PathBuf,
        /// The I/O or format error.
        source: std::io::Error,
    },
}

/// The crate's README, its example compiled and run as a doctest.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
