//! Figures as data: what a domain asks the driver to draw (curves with
//! their bands, error bars, heatmaps, paths), never how.

use serde::Serialize;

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
