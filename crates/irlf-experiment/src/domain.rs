//! The interface between a domain crate and the reproduction driver.
//!
//! A domain crate implements [`Domain`]: given a [`Request`] (preset, run
//! counts, seed, output folder, domain flags) it runs its protocol and
//! returns a [`Reproduction`]: the `summary.json` contents, its section of
//! REPORT.md and its figures as data ([`Figure`]: what to draw, not how).
//! The driver (`cargo xtask reproduce`) holds a registry of domains, renders
//! the figures and writes the files; it holds nothing specific to a domain.

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::Serialize;

pub use crate::figure::{CurveData, CurvePanel, Figure, PathData, PathPanel};
use crate::report::Summary;

/// Which protocol a request runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// A small version that runs in about a minute (CI and a first look).
    Quick,
    /// The paper's protocol.
    Full,
}

/// What the driver asks of a domain.
#[derive(Clone, Debug)]
pub struct Request {
    /// Quick or full.
    pub preset: Preset,
    /// Overrides the preset's number of runs.
    pub runs: Option<usize>,
    /// Overrides the preset's learner iterations.
    pub iterations: Option<usize>,
    /// Master seed.
    pub seed: u64,
    /// The domain's output folder (caches may live below it).
    pub dir: PathBuf,
    /// Flags the driver does not know, `--name value` as `name -> value`;
    /// a domain refuses the ones it does not know either.
    pub options: BTreeMap<String, String>,
}

/// An option value a domain does not accept.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("--{name} {value}: expected {expected}")]
pub struct BadOption {
    /// The option (without `--`).
    pub name: String,
    /// The value given.
    pub value: String,
    /// What it accepts.
    pub expected: &'static str,
}

/// The experts' options of the simulated domains, read from
/// [`Request::options`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ExpertOptions {
    /// `sampled`: trajectories per training start instead of exact
    /// expectations.
    pub sampled: Option<usize>,
    /// `beta`: the experts' inverse temperature (the protocol checks its
    /// range).
    pub beta: Option<f64>,
}

impl Request {
    /// Checks that every option is one `domain` takes
    /// ([`Domain::options`]).
    ///
    /// # Errors
    /// [`UnknownOption`] for the first that is not.
    pub fn check_options(&self, domain: &dyn Domain) -> Result<(), UnknownOption> {
        check_options(domain.name(), domain.options(), &self.options)
    }

    /// Reads `sampled` (an integer >= 1) and `beta` (a number); other
    /// options are left to the domain.
    ///
    /// # Errors
    /// [`BadOption`] for a value that does not parse.
    pub fn expert_options(&self) -> Result<ExpertOptions, BadOption> {
        let bad = |name: &str, value: &str, expected| BadOption {
            name: name.to_string(),
            value: value.to_string(),
            expected,
        };
        let mut out = ExpertOptions::default();
        if let Some(v) = self.options.get("sampled") {
            out.sampled = Some(
                v.parse::<usize>()
                    .ok()
                    .filter(|&n| n > 0)
                    .ok_or_else(|| bad("sampled", v, "a number of trajectories >= 1"))?,
            );
        }
        if let Some(v) = self.options.get("beta") {
            out.beta = Some(
                v.parse::<f64>()
                    .map_err(|_| bad("beta", v, "a finite inverse temperature > 0"))?,
            );
        }
        Ok(out)
    }
}

/// What a domain's reproduction produced.
#[derive(Clone, Debug)]
pub struct Reproduction {
    /// `summary.json`.
    pub summary: Summary,
    /// The domain's section of REPORT.md (also written as its own
    /// REPORT.md).
    pub report: String,
    /// `(file name, figure)`, for example `("fig8.png", ...)`.
    pub figures: Vec<(String, Figure)>,
    /// The subfolder of the domain's folder these files go to (`None`: the
    /// folder itself), for a domain that reproduces several presets.
    pub folder: Option<String>,
}

/// Progress of a reproduction, phase by phase (the driver shows a bar).
pub trait Progress: Sync {
    /// A phase named `name` with `total` steps begins.
    fn phase(&self, name: &str, total: u64);
    /// One step of the current phase is done.
    fn tick(&self);
    /// The current phase is over.
    fn finish(&self);
}

/// Progress that shows nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct Silent;

impl Progress for Silent {
    fn phase(&self, _: &str, _: u64) {}
    fn tick(&self) {}
    fn finish(&self) {}
}

/// The error a domain reports (its own error type, boxed).
pub type DomainError = Box<dyn std::error::Error + Send + Sync>;

/// What a front end asks of a domain's model ([`Domain::instance`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct InstanceRequest {
    /// The scenario (`None`: the domain's first, [`Domain::scenarios`]).
    pub scenario: Option<String>,
    /// Quick or full, for a domain whose model depends on it.
    pub preset: Preset,
    /// Seed of whatever the model is generated from.
    pub seed: u64,
    /// A folder to read a cached ground truth from and write it to.
    pub cache: Option<PathBuf>,
    /// Options as for [`Request::options`]; a domain refuses the ones it
    /// does not know.
    pub options: BTreeMap<String, String>,
}

impl InstanceRequest {
    /// The full preset's default scenario, seed 2016, no cache, no options.
    pub fn new() -> Self {
        InstanceRequest {
            scenario: None,
            preset: Preset::Full,
            seed: 2016,
            cache: None,
            options: BTreeMap::new(),
        }
    }

    /// The same request for `scenario`.
    pub fn scenario(mut self, scenario: &str) -> Self {
        self.scenario = Some(scenario.to_string());
        self
    }
}

impl Default for InstanceRequest {
    fn default() -> Self {
        InstanceRequest::new()
    }
}

/// A domain's model with its ground truth: what `irlf export`, Python's
/// `irlf.builtin` and the convergence bench take from a domain.
#[derive(Clone, Debug)]
pub struct Instance {
    /// The scenario it is.
    pub scenario: String,
    /// The transition, in the storage the domain builds.
    pub transition: mdp_core::AnyTransition,
    /// The features.
    pub features: mdp_core::Features,
    /// The ground-truth weights of the successful demonstrations.
    pub w_d: Vec<f64>,
    /// The ground-truth weights of the failed demonstrations.
    pub w_f: Vec<f64>,
    /// The demonstrations `(D, F)`, for a domain that has data of its own.
    pub demonstrations: Option<(mdp_core::Dataset, mdp_core::Dataset)>,
}

/// A scenario a domain does not have.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("the {domain} domain has no scenario `{scenario}` (it has: {})", known.join(", "))]
pub struct UnknownScenario {
    /// The domain.
    pub domain: &'static str,
    /// The scenario asked for.
    pub scenario: String,
    /// The domain's scenarios.
    pub known: &'static [&'static str],
}

/// An option a domain does not take.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("--{name} does not apply to the {domain} domain (it takes: {})", if known.is_empty() { "no options".to_string() } else { known.join(", ") })]
pub struct UnknownOption {
    /// The domain.
    pub domain: &'static str,
    /// The option.
    pub name: String,
    /// The options the domain takes.
    pub known: &'static [&'static str],
}

impl InstanceRequest {
    /// Checks this request against `domain`: every option one of its
    /// [`Domain::instance_options`], and the scenario one of its
    /// [`Domain::scenarios`] (its first when none is given), which it returns.
    ///
    /// # Errors
    /// [`UnknownOption`] or [`UnknownScenario`].
    pub fn checked_scenario<D: Domain + ?Sized>(
        &self,
        domain: &D,
    ) -> Result<&'static str, DomainError> {
        check_options(domain.name(), domain.instance_options(), &self.options)?;
        Ok(scenario_of(
            domain.name(),
            domain.scenarios(),
            self.scenario.as_deref(),
        )?)
    }
}

/// `scenario`, or `domain`'s first scenario, checked against `known`.
///
/// # Errors
/// [`UnknownScenario`] for one not in `known`.
pub fn scenario_of(
    domain: &'static str,
    known: &'static [&'static str],
    scenario: Option<&str>,
) -> Result<&'static str, UnknownScenario> {
    match scenario {
        None => Ok(known[0]),
        Some(s) => known
            .iter()
            .copied()
            .find(|k| *k == s)
            .ok_or_else(|| UnknownScenario {
                domain,
                scenario: s.to_string(),
                known,
            }),
    }
}

/// Checks that every option in `options` is one of `known`.
///
/// # Errors
/// [`UnknownOption`] for the first that is not.
pub fn check_options(
    domain: &'static str,
    known: &'static [&'static str],
    options: &BTreeMap<String, String>,
) -> Result<(), UnknownOption> {
    match options.keys().find(|k| !known.contains(&k.as_str())) {
        Some(name) => Err(UnknownOption {
            domain,
            name: name.clone(),
            known,
        }),
        None => Ok(()),
    }
}

/// A domain's reproduction.
pub trait Domain: Sync {
    /// Name on the command line and of the output folder.
    fn name(&self) -> &'static str;
    /// One line for the driver's help.
    fn about(&self) -> &'static str;
    /// The options (flags without `--`) it accepts in
    /// [`Request::options`]; the driver passes each flag only to the
    /// domains that list it.
    fn options(&self) -> &'static [&'static str] {
        &[]
    }
    /// The scenarios [`Domain::instance`] builds, the default first.
    fn scenarios(&self) -> &'static [&'static str];
    /// Whether [`Domain::instance`] generates its model from the request's
    /// preset and seed and learns its ground truth (which the request's
    /// cache keeps); the other domains' instances ignore all three, and a
    /// front end refuses them there.
    fn instance_is_generated(&self) -> bool {
        false
    }
    /// The options [`Domain::instance`] takes in
    /// [`InstanceRequest::options`].
    fn instance_options(&self) -> &'static [&'static str] {
        &[]
    }
    /// The domain's model and ground truth for `request`; `progress` sees
    /// any phase that takes time (a ground truth learned).
    ///
    /// # Errors
    /// [`UnknownScenario`], [`UnknownOption`], or the domain's own errors.
    fn instance(
        &self,
        request: &InstanceRequest,
        progress: &dyn Progress,
    ) -> Result<Instance, DomainError>;
    /// Runs the reproduction: one [`Reproduction`] per part (most domains
    /// have one; each part names its folder).
    ///
    /// # Errors
    /// The domain's own errors (an unknown option, a failed protocol step).
    fn reproduce(
        &self,
        request: &Request,
        progress: &dyn Progress,
    ) -> Result<Vec<Reproduction>, DomainError>;
}
