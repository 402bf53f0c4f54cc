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
