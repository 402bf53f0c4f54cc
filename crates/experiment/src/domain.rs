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

/// A curve with its standard-error band.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CurveData {
    /// Legend label.
    pub label: String,
    /// Mean per iteration.
    pub mean: Vec<f64>,
    /// Standard error per iteration.
    pub sem: Vec<f64>,
    /// Each run's curve, drawn as a thin line under the mean and its band
    /// (empty: none drawn).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub runs: Vec<Vec<f64>>,
}

/// Curves over iterations and horizontal reference lines.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CurvePanel {
    /// Title.
    pub title: String,
    /// Y axis label.
    pub y_label: String,
    /// Curves.
    pub curves: Vec<CurveData>,
    /// `(label, value)` lines, drawn dashed; one outside `y_range` is
    /// written as an annotation instead.
    pub references: Vec<(String, f64)>,
    /// The y-axis range (`None`: fitted to the curves and references).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub y_range: Option<[f64; 2]>,
}

/// A path in the plane.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PathData {
    /// Points in order.
    pub points: Vec<[f64; 2]>,
    /// Colour index into the driver's palette (one per legend entry).
    pub series: usize,
    /// Draw dots that darken with time instead of a line.
    pub fade_dots: bool,
}

/// Paths in a rectangular arena with labelled markers.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PathPanel {
    /// Title.
    pub title: String,
    /// `[x_min, x_max]`.
    pub x_range: [f64; 2],
    /// `[y_min, y_max]`.
    pub y_range: [f64; 2],
    /// Paths.
    pub paths: Vec<PathData>,
    /// `(label, position)` markers (for example a target).
    pub markers: Vec<(String, [f64; 2])>,
}

/// A figure as data.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Figure {
    /// Value curves, `rows x cols` panels.
    Curves {
        /// Panels, row by row.
        panels: Vec<CurvePanel>,
        /// Rows of panels.
        rows: usize,
        /// Columns of panels.
        cols: usize,
    },
    /// Points with error bars over categories, one series per learner.
    ErrorBars {
        /// Title.
        title: String,
        /// X axis label.
        x_label: String,
        /// Y axis label.
        y_label: String,
        /// The categories along x.
        categories: Vec<String>,
        /// `(legend label, (mean, sem) per category)`.
        series: Vec<(String, Vec<(f64, f64)>)>,
    },
    /// Heatmaps side by side: `(title, values[y][x])`, `y = 0` at the
    /// bottom, the value written in each cell.
    Heatmaps {
        /// The maps.
        maps: Vec<(String, Vec<Vec<f64>>)>,
    },
    /// Trajectory plots, `cols` panels per row.
    Paths {
        /// Panels, row by row.
        panels: Vec<PathPanel>,
        /// Panels per row.
        cols: usize,
        /// Legend labels of the series (path colours).
        legend: Vec<String>,
    },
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
