//! Figures drawn with plotters into PNG files, with the DejaVu Sans font
//! embedded (no system font library needed).

use std::path::Path;
use std::sync::Once;

use anyhow::{anyhow, Result};
use plotters::prelude::*;
use plotters::style::FontStyle;

/// One curve with its standard-error band.
pub struct Curve<'a> {
    /// Legend label.
    pub label: &'a str,
    /// Mean per iteration.
    pub mean: &'a [f64],
    /// Standard error per iteration.
    pub sem: &'a [f64],
    /// Each run's curve, drawn thin under the mean (may be empty).
    pub runs: &'a [Vec<f64>],
}

/// One panel: curves over iterations and horizontal reference lines.
pub struct Panel<'a> {
    /// Title.
    pub title: String,
    /// Y axis label.
    pub y_label: &'a str,
    /// Curves.
    pub curves: Vec<Curve<'a>>,
    /// `(label, value)` lines drawn dashed; outside `y_range`, an
    /// annotation.
    pub references: Vec<(&'a str, f64)>,
    /// The y-axis range (`None`: fitted to the curves and references).
    pub y_range: Option<[f64; 2]>,
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(0, 0, 0),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // Registration only fails for bytes that are not a font; these are.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

/// Height of the legend strip above the panels of [`curves_png`].
const LEGEND_STRIP: u32 = 36;

/// A tick label for a count: the integer at whole values, nothing between.
fn count_label(x: &f64) -> String {
    if (x - x.round()).abs() < 1e-9 {
        format!("{}", x.round() as i64)
    } else {
        String::new()
    }
}

/// A tick label with as many decimals as the axis range needs.
fn value_label(range: f64) -> impl Fn(&f64) -> String {
    let decimals = if range >= 20.0 {
        0
    } else if range >= 2.0 {
        1
    } else {
        2
    };
    move |y| format!("{y:.decimals$}")
}

/// Draws `panels` side by side (`rows x cols`) into `path`, with one legend
/// for all of them in a strip above (the panels share their curves'
/// labels), so no legend covers data.
pub fn curves_png(path: &Path, panels: &[Panel<'_>], rows: usize, cols: usize) -> Result<()> {
    register_font();
    let err = |e: &dyn std::fmt::Display| anyhow!("drawing {}: {e}", path.display());
    let root = BitMapBackend::new(path, (560 * cols as u32, 420 * rows as u32 + LEGEND_STRIP))
        .into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let (strip, body) = root.split_vertically(LEGEND_STRIP);
    if let Some(first) = panels.first() {
        let mut x = 20i32;
        let y = (LEGEND_STRIP / 2) as i32;
        let font = ("sans-serif", 15).into_font();
        let entries = first
            .curves
            .iter()
            .map(|c| (c.label, false))
            .chain(first.references.iter().map(|(l, _)| (*l, true)));
        for (i, (label, dashed)) in entries.enumerate() {
            let color = COLORS[i % COLORS.len()];
            let segments: Vec<(i32, i32)> = if dashed {
                vec![(x, x + 8), (x + 14, x + 22)]
            } else {
                vec![(x, x + 22)]
            };
            for (a, b) in segments {
                strip
                    .draw(&PathElement::new(
                        vec![(a, y), (b, y)],
                        color.stroke_width(3),
                    ))
                    .map_err(|e| err(&e))?;
            }
            strip
                .draw(&Text::new(label.to_string(), (x + 28, y - 8), font.clone()))
                .map_err(|e| err(&e))?;
            x += 40 + 8 * label.len() as i32;
        }
    }
    let areas = body.split_evenly((rows, cols));
    for (area, panel) in areas.iter().zip(panels) {
        let n = panel
            .curves
            .iter()
            .map(|c| c.mean.len())
            .max()
            .unwrap_or(1)
            .max(2);
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for c in &panel.curves {
            for (m, s) in c.mean.iter().zip(c.sem) {
                lo = lo.min(m - s);
                hi = hi.max(m + s);
            }
        }
        for (_, v) in &panel.references {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
        let mut pad = ((hi - lo) * 0.08).max(1e-6);
        if let Some([a, b]) = panel.y_range {
            (lo, hi, pad) = (a, b, 0.0);
        }
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(56)
            .build_cartesian_2d(0f64..(n - 1) as f64, (lo - pad)..(hi + pad))
            .map_err(|e| err(&e))?;
        let y_fmt = value_label(hi - lo + 2.0 * pad);
        chart
            .configure_mesh()
            .x_desc("iteration")
            .y_desc(panel.y_label)
            .x_label_formatter(&count_label)
            .y_label_formatter(&y_fmt)
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| err(&e))?;
        let inside = |v: f64| (lo - pad..=hi + pad).contains(&v);
        let clip = |v: f64| v.clamp(lo - pad, hi + pad);
        for (i, c) in panel.curves.iter().enumerate() {
            let color = COLORS[i % COLORS.len()];
            for run in c.runs {
                chart
                    .draw_series(LineSeries::new(
                        run.iter().enumerate().map(|(x, v)| (x as f64, clip(*v))),
                        color.mix(0.35).stroke_width(1),
                    ))
                    .map_err(|e| err(&e))?;
            }
            let mut band: Vec<(f64, f64)> = c
                .mean
                .iter()
                .zip(c.sem)
                .enumerate()
                .map(|(x, (m, s))| (x as f64, clip(m + s)))
                .collect();
            band.extend(
                c.mean
                    .iter()
                    .zip(c.sem)
                    .enumerate()
                    .rev()
                    .map(|(x, (m, s))| (x as f64, clip(m - s))),
            );
            chart
                .draw_series(std::iter::once(Polygon::new(band, color.mix(0.18))))
                .map_err(|e| err(&e))?;
            chart
                .draw_series(LineSeries::new(
                    c.mean.iter().enumerate().map(|(x, m)| (x as f64, clip(*m))),
                    color.stroke_width(2),
                ))
                .map_err(|e| err(&e))?;
        }
        let mut off_axis = 0;
        for (j, (label, v)) in panel.references.iter().enumerate() {
            let color = COLORS[(panel.curves.len() + j) % COLORS.len()];
            let last = (n - 1) as f64;
            if !inside(*v) {
                // Off the axis: its level as a note at the panel's top or
                // bottom edge.
                let (y, pos) = if *v > hi {
                    (
                        hi + pad - (hi - lo + 2.0 * pad) * (0.04 + 0.06 * off_axis as f64),
                        "above",
                    )
                } else {
                    (
                        lo - pad + (hi - lo + 2.0 * pad) * (0.04 + 0.06 * off_axis as f64),
                        "below",
                    )
                };
                off_axis += 1;
                chart
                    .draw_series(std::iter::once(Text::new(
                        format!("{label}: {v:.1} ({pos} the axis)"),
                        (0.3, y),
                        ("sans-serif", 14).into_font().color(&color),
                    )))
                    .map_err(|e| err(&e))?;
                continue;
            }
            chart
                .draw_series((0..n - 1).step_by(2).map(|x| {
                    PathElement::new(
                        vec![(x as f64, *v), ((x as f64 + 1.0).min(last), *v)],
                        color.stroke_width(2),
                    )
                }))
                .map_err(|e| err(&e))?;
        }
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// One heatmap: `values[y][x]` drawn with `y = 0` at the bottom.
pub struct Heatmap<'a> {
    /// Title.
    pub title: &'a str,
    /// Row-major values, `values[y][x]`.
    pub values: Vec<Vec<f64>>,
}

/// Heatmaps side by side, each with its own colour scale and the value
/// written in every cell.
pub fn heatmaps_png(path: &Path, maps: &[Heatmap<'_>]) -> Result<()> {
    register_font();
    let err = |e: &dyn std::fmt::Display| anyhow!("drawing {}: {e}", path.display());
    let root = BitMapBackend::new(path, (360 * maps.len() as u32, 400)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    for (area, map) in root.split_evenly((1, maps.len())).iter().zip(maps) {
        let ny = map.values.len();
        let nx = map.values.first().map_or(0, |r| r.len());
        let lo = map
            .values
            .iter()
            .flatten()
            .copied()
            .fold(f64::INFINITY, f64::min);
        let hi = map
            .values
            .iter()
            .flatten()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        let mut chart = ChartBuilder::on(area)
            .caption(map.title, ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(30)
            .build_cartesian_2d(0f64..nx as f64, 0f64..ny as f64)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(nx + 1)
            .y_labels(ny + 1)
            .x_label_formatter(&count_label)
            .y_label_formatter(&count_label)
            .x_desc("robot x")
            .y_desc("robot y")
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(|e| err(&e))?;
        for (y, row) in map.values.iter().enumerate() {
            for (x, &v) in row.iter().enumerate() {
                let t = if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
                // From dark blue (low) to yellow (high).
                let c = RGBColor(
                    (40.0 + 215.0 * t) as u8,
                    (40.0 + 180.0 * t) as u8,
                    (140.0 - 100.0 * t) as u8,
                );
                let (x0, y0) = (x as f64, y as f64);
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(x0, y0), (x0 + 1.0, y0 + 1.0)],
                        c.filled(),
                    )))
                    .map_err(|e| err(&e))?;
                let text_color = if t > 0.6 { BLACK } else { WHITE };
                chart
                    .draw_series(std::iter::once(Text::new(
                        format!("{v:.1}"),
                        (x0 + 0.18, y0 + 0.62),
                        ("sans-serif", 13).into_font().color(&text_color),
                    )))
                    .map_err(|e| err(&e))?;
            }
        }
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// Points with error bars over categories, one series per learner.
pub struct Series<'a> {
    /// Legend label.
    pub label: &'a str,
    /// `(mean, sem)` per category.
    pub points: Vec<(f64, f64)>,
}

/// A chart of `series` over the categories `x_labels`.
pub fn errorbars_png(
    path: &Path,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    x_labels: &[String],
    series: &[Series<'_>],
) -> Result<()> {
    register_font();
    let err = |e: &dyn std::fmt::Display| anyhow!("drawing {}: {e}", path.display());
    let root = BitMapBackend::new(path, (640, 440)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for s in series {
        for (m, e) in &s.points {
            lo = lo.min(m - e);
            hi = hi.max(m + e);
        }
    }
    let pad = ((hi - lo) * 0.1).max(1e-6);
    let n = x_labels.len();
    let labels = x_labels.to_vec();
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(-0.5f64..(n as f64 - 0.5), (lo - pad)..(hi + pad))
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .x_labels(n)
        .x_label_formatter(&|x| {
            let i = x.round() as i64;
            if (x - i as f64).abs() < 1e-6 && i >= 0 && (i as usize) < labels.len() {
                labels[i as usize].clone()
            } else {
                String::new()
            }
        })
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| err(&e))?;
    for (j, s) in series.iter().enumerate() {
        let color = COLORS[j % COLORS.len()];
        let offset = (j as f64 - (series.len() as f64 - 1.0) / 2.0) * 0.08;
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .enumerate()
            .map(|(i, (m, _))| (i as f64 + offset, *m))
            .collect();
        chart
            .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
            .map_err(|e| err(&e))?
            .label(s.label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
        chart
            .draw_series(s.points.iter().enumerate().map(|(i, (m, e))| {
                let x = i as f64 + offset;
                PathElement::new(vec![(x, m - e), (x, m + e)], color.stroke_width(2))
            }))
            .map_err(|e| err(&e))?;
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 4, color.filled())))
            .map_err(|e| err(&e))?;
    }
    let points: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| {
            s.points
                .iter()
                .enumerate()
                .flat_map(|(i, (m, e))| [(i as f64, m - e), (i as f64, *m), (i as f64, m + e)])
        })
        .collect();
    chart
        .configure_series_labels()
        .label_font(("sans-serif", 13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(emptiest_corner(
            &points,
            (-0.5, n as f64 - 0.5),
            (lo - pad, hi + pad),
        ))
        .draw()
        .map_err(|e| err(&e))?;
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// The corner of the plot holding the fewest of `points` (upper right on a
/// tie), for a legend that covers as little data as possible.
fn emptiest_corner(
    points: &[(f64, f64)],
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> SeriesLabelPosition {
    let (xm, ym) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let count = |right: bool, upper: bool| {
        points
            .iter()
            .filter(|&&(x, y)| (x >= xm) == right && (y >= ym) == upper)
            .count()
    };
    [
        (count(true, true), SeriesLabelPosition::UpperRight),
        (count(false, true), SeriesLabelPosition::UpperLeft),
        (count(true, false), SeriesLabelPosition::LowerRight),
        (count(false, false), SeriesLabelPosition::LowerLeft),
    ]
    .into_iter()
    .min_by_key(|(c, _)| *c)
    .map(|(_, p)| p)
    .unwrap_or(SeriesLabelPosition::UpperRight)
}

/// Draws a domain's figure (data from `irlf_experiment::domain::Figure`).
pub fn render(path: &Path, figure: &irlf_experiment::domain::Figure) -> Result<()> {
    use irlf_experiment::domain::Figure;
    match figure {
        Figure::Curves { panels, rows, cols } => {
            let borrowed: Vec<Panel<'_>> = panels
                .iter()
                .map(|p| Panel {
                    title: p.title.clone(),
                    y_label: &p.y_label,
                    curves: p
                        .curves
                        .iter()
                        .map(|c| Curve {
                            label: &c.label,
                            mean: &c.mean,
                            sem: &c.sem,
                            runs: &c.runs,
                        })
                        .collect(),
                    references: p.references.iter().map(|(l, v)| (l.as_str(), *v)).collect(),
                    y_range: p.y_range,
                })
                .collect();
            curves_png(path, &borrowed, *rows, *cols)
        }
        Figure::Paths {
            panels,
            cols,
            legend,
        } => paths_png(path, panels, *cols, legend),
        Figure::ErrorBars {
            title,
            x_label,
            y_label,
            categories,
            series,
        } => {
            let borrowed: Vec<Series<'_>> = series
                .iter()
                .map(|(label, points)| Series {
                    label,
                    points: points.clone(),
                })
                .collect();
            errorbars_png(path, title, x_label, y_label, categories, &borrowed)
        }
        Figure::Heatmaps { maps } => {
            let borrowed: Vec<Heatmap<'_>> = maps
                .iter()
                .map(|(title, values)| Heatmap {
                    title,
                    values: values.clone(),
                })
                .collect();
            heatmaps_png(path, &borrowed)
        }
    }
}

/// Path panels (an arena each, `cols` per row) with a legend strip above:
/// each path a line in its series' colour, or dots that darken with time.
pub fn paths_png(
    path: &Path,
    panels: &[irlf_experiment::domain::PathPanel],
    cols: usize,
    legend: &[String],
) -> Result<()> {
    register_font();
    let err = |e: &dyn std::fmt::Display| anyhow!("drawing {}: {e}", path.display());
    let cols = cols.max(1);
    let rows = panels.len().div_ceil(cols).max(1);
    let root = BitMapBackend::new(path, (420 * cols as u32, 440 * rows as u32 + LEGEND_STRIP))
        .into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let (strip, body) = root.split_vertically(LEGEND_STRIP);
    let font = ("sans-serif", 15).into_font();
    let mut x = 20i32;
    let y = (LEGEND_STRIP / 2) as i32;
    for (i, label) in legend.iter().enumerate() {
        strip
            .draw(&PathElement::new(
                vec![(x, y), (x + 22, y)],
                COLORS[i % COLORS.len()].stroke_width(3),
            ))
            .map_err(|e| err(&e))?;
        strip
            .draw(&Text::new(label.clone(), (x + 28, y - 8), font.clone()))
            .map_err(|e| err(&e))?;
        x += 40 + 8 * label.len() as i32;
    }
    let areas = body.split_evenly((rows, cols));
    for (area, panel) in areas.iter().zip(panels) {
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, ("sans-serif", 17))
            .margin(12)
            .x_label_area_size(32)
            .y_label_area_size(40)
            .build_cartesian_2d(
                panel.x_range[0]..panel.x_range[1],
                panel.y_range[0]..panel.y_range[1],
            )
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .light_line_style(WHITE)
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(|e| err(&e))?;
        for p in &panel.paths {
            let color = COLORS[p.series % COLORS.len()];
            let pts: Vec<(f64, f64)> = p.points.iter().map(|q| (q[0], q[1])).collect();
            if p.fade_dots {
                let n = pts.len().max(2) as f64;
                chart
                    .draw_series(pts.iter().enumerate().map(|(i, &q)| {
                        // From a pale tint at the start to the full colour.
                        let t = 0.15 + 0.85 * i as f64 / (n - 1.0);
                        Circle::new(q, 3, color.mix(t).filled())
                    }))
                    .map_err(|e| err(&e))?;
            } else {
                chart
                    // One pixel wide: a walker's 180-degree turn at a wall
                    // would draw a long mitre spike with a wider stroke.
                    .draw_series(LineSeries::new(pts.clone(), color.mix(0.8).stroke_width(1)))
                    .map_err(|e| err(&e))?;
                if let Some(&first) = pts.first() {
                    chart
                        .draw_series(std::iter::once(Circle::new(first, 4, color.filled())))
                        .map_err(|e| err(&e))?;
                }
            }
        }
        for (label, q) in &panel.markers {
            chart
                .draw_series(std::iter::once(Cross::new(
                    (q[0], q[1]),
                    7,
                    BLACK.stroke_width(3),
                )))
                .map_err(|e| err(&e))?;
            chart
                .draw_series(std::iter::once(Text::new(
                    label.clone(),
                    (q[0] + 0.12, q[1] + 0.12),
                    ("sans-serif", 13).into_font(),
                )))
                .map_err(|e| err(&e))?;
        }
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}
