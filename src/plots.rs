//! The paper's figures from our runs (Figs. 7–12), as PNG and SVG with `plotters`.
//! Text uses the Ubuntu font shipped in `epaint_default_fonts`, so no system font is needed.
//! Curves differ by colour (Okabe–Ito), dash pattern and marker shape, so identical curves
//! (k₁ and k₂) stay visible and the figures read in grey scale; legends go where they cover
//! no data, the y axis raised to make room if there is none.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::element::{Drawable, PointCollection};
use plotters::prelude::*;
use plotters_backend::DrawingErrorKind;

use crate::AppError;
use crate::reproduce::{METHODS, Report, RunMetrics, STRATEGIES, Variant};
use crate::runner::run_dir;
use crate::series::Series;

/// The Okabe–Ito palette (colour-blind safe) without its yellow, which is too faint on white:
/// blue, vermillion, bluish green, orange, reddish purple, sky blue, black.
const COLORS: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(230, 159, 0),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
];
/// Dash and gap lengths [px] by curve index (solid first), so curves differ without colour
/// too and a later curve drawn on an identical earlier one lets it show through its gaps.
const DASHES: [Option<(u32, u32)>; 4] = [None, Some((10, 6)), Some((3, 4)), Some((18, 5))];
/// Markers per curve, spread along it (phase-shifted per curve, so identical curves show both).
const MARKS_PER_CURVE: usize = 12;
const FONT: &str = "sans-serif";

fn register_font() -> Result<(), String> {
    static ONCE: Once = Once::new();
    let mut result = Ok(());
    ONCE.call_once(|| {
        result = plotters::style::register_font(
            FONT,
            FontStyle::Normal,
            epaint_default_fonts::UBUNTU_LIGHT,
        )
        .map_err(|_| "the embedded font is not a valid TrueType font".to_string());
    });
    result
}

/// One curve.
pub struct Curve {
    /// Legend entry.
    pub label: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates.
    pub y: Vec<f64>,
}

/// One panel of line plots, with optional point sets drawn as markers.
pub struct Panel {
    /// Caption.
    pub title: String,
    /// x axis label with its unit.
    pub x_label: String,
    /// y axis label with its unit.
    pub y_label: String,
    /// Lines.
    pub curves: Vec<Curve>,
    /// Point sets (one marker per point, no line).
    pub markers: Vec<Curve>,
    /// Where the legend goes; if `None`, where it covers the least data (none for one curve).
    pub legend: Option<SeriesLabelPosition>,
}

/// A bar chart of ours against the paper's.
struct Bars {
    title: String,
    y_label: String,
    labels: Vec<String>,
    ours: Vec<f64>,
    paper: Vec<Option<f64>>,
}

enum Chart {
    Lines(Panel),
    Bars(Bars),
}

/// A figure: a grid of charts.
struct Figure {
    title: String,
    columns: usize,
    charts: Vec<Chart>,
}

fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
            (l.min(v), h.max(v))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-9);
    (lo - pad, hi + pad)
}

/// A tick label without needless decimals: `20`, not `20.0`; `0.25` as is.
fn tick(v: &f64) -> String {
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

/// What series `i` draws at `at`: its marker, if `marker` (seven shapes: filled, then hollow
/// circle, triangle and square, then a cross, so curves are told apart in grey scale as well),
/// and, if `line` (in the legend), a 24 px sample of its dashed line through it.
struct Glyph<C> {
    at: C,
    i: usize,
    line: bool,
    marker: bool,
}

impl<C> Glyph<C> {
    /// The marker of series `i` at `at`.
    fn mark(at: C, i: usize) -> Self {
        Self {
            at,
            i,
            line: false,
            marker: true,
        }
    }
}

impl<'a, C: 'a> PointCollection<'a, C> for &'a Glyph<C> {
    type Point = &'a C;
    type IntoIter = std::iter::Once<&'a C>;
    fn point_iter(self) -> Self::IntoIter {
        std::iter::once(&self.at)
    }
}

impl<C, DB: DrawingBackend> Drawable<DB> for Glyph<C> {
    fn draw<I: Iterator<Item = (i32, i32)>>(
        &self,
        mut points: I,
        backend: &mut DB,
        _: (u32, u32),
    ) -> Result<(), DrawingErrorKind<DB::ErrorType>> {
        let Some((x, y)) = points.next() else {
            return Ok(());
        };
        if self.line {
            let (dash, gap) = DASHES[self.i % DASHES.len()].unwrap_or((24, 0));
            let mut s = -12;
            while s < 12 {
                let e = (s + dash as i32).min(12);
                backend.draw_path([(x + s, y), (x + e, y)], &line_style(self.i))?;
                s = e + gap as i32;
            }
        }
        if self.marker {
            draw_mark(backend, (x, y), self.i)?;
        }
        Ok(())
    }
}

/// Draws the marker of curve `i` at `(x, y)` [px].
fn draw_mark<DB: DrawingBackend>(
    backend: &mut DB,
    (x, y): (i32, i32),
    i: usize,
) -> Result<(), DrawingErrorKind<DB::ErrorType>> {
    let color = COLORS[i % COLORS.len()].filled();
    let shape = i % 7;
    // The hollow shapes: the filled one, 1 px larger, with a white one 2 px inside it.
    let (r, hole) = if (3..6).contains(&shape) {
        (5, Some(3))
    } else {
        (4, None)
    };
    let triangle = |r: i32| [(x, y - r - 1), (x - r - 1, y + r), (x + r + 1, y + r)];
    let inner = WHITE.filled();
    match shape {
        0 | 3 => {
            backend.draw_circle((x, y), r as u32, &color, true)?;
            if let Some(h) = hole {
                backend.draw_circle((x, y), h as u32, &inner, true)?;
            }
        }
        1 | 4 => {
            backend.fill_polygon(triangle(r), &color)?;
            if let Some(h) = hole {
                backend.fill_polygon(triangle(h - 1), &inner)?;
            }
        }
        2 | 5 => {
            backend.draw_rect((x - r, y - r), (x + r, y + r), &color, true)?;
            if let Some(h) = hole {
                backend.draw_rect((x - h, y - h), (x + h, y + h), &inner, true)?;
            }
        }
        _ => {
            let line = COLORS[i % COLORS.len()].stroke_width(2);
            backend.draw_path([(x - r, y - r), (x + r, y + r)], &line)?;
            backend.draw_path([(x - r, y + r), (x + r, y - r)], &line)?;
        }
    }
    Ok(())
}

/// The line style of curve `i`: its colour, 2 px.
fn line_style(i: usize) -> ShapeStyle {
    COLORS[i % COLORS.len()].stroke_width(2)
}

const LEGEND_FONT: (&str, u32) = (FONT, 13);
/// Padding of the legend box [px] (plotters' default) and its room for the line samples.
const LEGEND_MARGIN: i32 = 10;
const LEGEND_SAMPLE: i32 = 30;

/// The legend box of `labels` [px], as plotters lays it out.
fn legend_size(labels: &[&str]) -> Result<(i32, i32), String> {
    let font: TextStyle = LEGEND_FONT.into_font().into();
    let mut text = MultiLineText::<_, &str>::new((0, 0), &font);
    for l in labels {
        text.push_line(*l);
    }
    let (w, h) = text.estimate_dimension().map_err(err)?;
    Ok((w + LEGEND_SAMPLE + 2 * LEGEND_MARGIN, h + 2 * LEGEND_MARGIN))
}

/// Whether the segment a–b crosses the rectangle [x0, y0, x1, y1] (Liang–Barsky clipping).
fn crosses(a: (f64, f64), b: (f64, f64), r: [f64; 4]) -> bool {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for (p, q) in [
        (-dx, a.0 - r[0]),
        (dx, r[2] - a.0),
        (-dy, a.1 - r[1]),
        (dy, r[3] - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return false;
            }
        } else if p < 0.0 {
            t0 = t0.max(q / p);
        } else {
            t1 = t1.min(q / p);
        }
        if t0 > t1 {
            return false;
        }
    }
    true
}

/// Where a legend box of `size` [px] goes in a plotting area of `area` [px] over `paths`
/// (each a polyline in that area's pixels; a point set as one-point paths): the first of the
/// nine standard positions, corners first, that the fewest segments cross. Returns its upper
/// left corner and the number of segments crossing it.
fn legend_spot(
    paths: &[Vec<(f64, f64)>],
    size: (i32, i32),
    area: (i32, i32),
) -> ((i32, i32), usize) {
    let gap = 5;
    let (left, right) = (gap, area.0 - size.0 - gap);
    let (top, bottom) = (gap, area.1 - size.1 - gap);
    let (middle, centre) = ((area.0 - size.0) / 2, (area.1 - size.1) / 2);
    let spots = [
        (right, top),
        (left, top),
        (right, bottom),
        (left, bottom),
        (middle, top),
        (middle, bottom),
        (right, centre),
        (left, centre),
        (middle, centre),
    ];
    let count = |&(x, y): &(i32, i32)| -> usize {
        // With a clearance of 6 px (a marker's size) around the box.
        let r = [
            f64::from(x - 6),
            f64::from(y - 6),
            f64::from(x + size.0 + 6),
            f64::from(y + size.1 + 6),
        ];
        paths
            .iter()
            .map(|p| match p.as_slice() {
                [a] => usize::from(crosses(*a, *a, r)),
                _ => p.windows(2).filter(|w| crosses(w[0], w[1], r)).count(),
            })
            .sum()
    };
    spots
        .iter()
        .map(|s| (*s, count(s)))
        .min_by_key(|(_, n)| *n)
        .unwrap_or(((left, top), 0))
}

/// The finite points of a panel's curves, through `to_px`, as polylines, and of its marker
/// sets as single points: what its legend must not cover.
fn panel_paths(p: &Panel, to_px: impl Fn(f64, f64) -> (f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let finite = |c: &Curve| {
        c.x.iter()
            .zip(&c.y)
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .map(|(&x, &y)| to_px(x, y))
            .collect::<Vec<_>>()
    };
    let lines = p.curves.iter().map(finite);
    let points = p.markers.iter().flat_map(finite).map(|pt| vec![pt]);
    lines.chain(points).collect()
}

fn draw_lines<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> Result<(), String> {
    let all = || p.curves.iter().chain(&p.markers);
    let (x0, x1) = range(all().flat_map(|c| c.x.iter().copied()));
    let (y0, mut y1) = range(all().flat_map(|c| c.y.iter().copied()));
    let labels: Vec<&str> = all().map(|c| c.label.as_str()).collect();
    // A legend for two or more series (one is named by the axis and the caption).
    let legend = labels.len() > 1 || p.legend.is_some();
    let size = legend_size(&labels)?;
    const MARGIN: i32 = 8;
    const X_LABELS: i32 = 36;
    const Y_LABELS: i32 = 60;
    let (_, caption_h) = area
        .estimate_text_size(&p.title, &(FONT, 18).into_font().into())
        .map_err(err)?;
    let caption_h = caption_h as i32 + 2 * (caption_h as i32 / 2).min(5);
    let (area_w, area_h) = area.dim_in_pixel();
    if legend && p.legend.is_none() {
        // With no free spot in the data's range, raise the top of the y axis to leave a band
        // as high as the legend box above the data.
        let plot = (
            area_w as i32 - 2 * MARGIN - Y_LABELS,
            area_h as i32 - 2 * MARGIN - X_LABELS - caption_h,
        );
        let to_px = |x: f64, y: f64| {
            (
                (x - x0) / (x1 - x0) * f64::from(plot.0),
                (y1 - y) / (y1 - y0) * f64::from(plot.1),
            )
        };
        let paths = panel_paths(p, to_px);
        let share = f64::from(size.1 + 18) / f64::from(plot.1.max(1));
        if legend_spot(&paths, size, plot).1 > 0 && share < 0.5 {
            y1 = y0 + (y1 - y0) / (1.0 - share);
        }
    }
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, (FONT, 18))
        .margin(MARGIN)
        .x_label_area_size(X_LABELS)
        .y_label_area_size(Y_LABELS)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(&p.x_label)
        .y_desc(&p.y_label)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .label_style((FONT, 13))
        .draw()
        .map_err(err)?;
    // Markers on the curves when there are two or more.
    let n = p.curves.len();
    let marked = n > 1;
    for (i, c) in p.curves.iter().enumerate() {
        let points = c.x.iter().copied().zip(c.y.iter().copied());
        let style = line_style(i);
        let drawn = match DASHES[i % DASHES.len()] {
            None => chart.draw_series(LineSeries::new(points, style)),
            Some((dash, gap)) => chart.draw_series(DashedLineSeries::new(points, dash, gap, style)),
        }
        .map_err(err)?;
        drawn.label(&c.label).legend(move |(x, y)| Glyph {
            at: (x + 12, y),
            i,
            line: true,
            marker: marked,
        });
    }
    // A few per curve, shifted along it from one curve to the next so that identical curves
    // show every curve's markers.
    if marked {
        for (i, c) in p.curves.iter().enumerate() {
            let len = c.x.len().min(c.y.len());
            chart
                .draw_series((0..MARKS_PER_CURVE).filter_map(|j| {
                    let at = ((j as f64 + (i as f64 + 0.5) / n as f64) / MARKS_PER_CURVE as f64
                        * len as f64) as usize;
                    let (x, y) = (*c.x.get(at)?, *c.y.get(at)?);
                    (x.is_finite() && y.is_finite()).then_some(Glyph::mark((x, y), i))
                }))
                .map_err(err)?;
        }
    }
    for (j, c) in p.markers.iter().enumerate() {
        let i = n + j;
        chart
            .draw_series(
                c.x.iter()
                    .zip(&c.y)
                    .map(move |(&x, &y)| Glyph::mark((x, y), i)),
            )
            .map_err(err)?
            .label(&c.label)
            .legend(move |(x, y)| Glyph::mark((x + 12, y), i));
    }
    if !legend {
        return Ok(());
    }
    let position = match &p.legend {
        Some(at) => at.clone(),
        None => {
            let base = chart.plotting_area().get_base_pixel();
            let (w, h) = chart.plotting_area().dim_in_pixel();
            let to_px = |x: f64, y: f64| {
                let (a, b) = chart.backend_coord(&(x, y));
                (f64::from(a - base.0), f64::from(b - base.1))
            };
            let paths = panel_paths(p, to_px);
            let ((x, y), _) = legend_spot(&paths, size, (w as i32, h as i32));
            SeriesLabelPosition::Coordinate(x, y)
        }
    };
    chart
        .configure_series_labels()
        .position(position)
        .margin(LEGEND_MARGIN)
        .legend_area_size(LEGEND_SAMPLE)
        .label_font(LEGEND_FONT)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(err)
}

fn draw_bars<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, b: &Bars) -> Result<(), String> {
    let top = b
        .ours
        .iter()
        .copied()
        .chain(b.paper.iter().flatten().copied())
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max)
        * 1.4;
    // Regeneration can make an energy negative.
    let bottom = b
        .ours
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0, f64::min)
        * 1.4;
    let n = b.labels.len();
    let mut chart = ChartBuilder::on(area)
        .caption(&b.title, (FONT, 18))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..n as f64, bottom..top.max(bottom + 1e-9))
        .map_err(err)?;
    let labels = b.labels.clone();
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(n * 2 + 1)
        .x_label_formatter(&move |x| {
            let i = x.floor() as usize;
            if (x - x.floor() - 0.5).abs() < 0.26 && i < labels.len() {
                labels[i].clone()
            } else {
                String::new()
            }
        })
        .y_desc(&b.y_label)
        .y_label_formatter(&tick)
        .label_style((FONT, 13))
        .draw()
        .map_err(err)?;
    // Without the paper's values (a comparison of runs) each bar takes its slot alone.
    let alone = b.paper.iter().all(Option::is_none);
    let right = if alone { 0.9 } else { 0.48 };
    let ours = chart
        .draw_series(
            b.ours
                .iter()
                .enumerate()
                .filter(|(_, v)| v.is_finite())
                .map(|(i, v)| {
                    Rectangle::new(
                        [(i as f64 + 0.1, 0.0), (i as f64 + right, *v)],
                        COLORS[0].filled(),
                    )
                }),
        )
        .map_err(err)?;
    if alone {
        return Ok(());
    }
    ours.label("evsim")
        .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], COLORS[0].filled()));
    chart
        .draw_series(b.paper.iter().enumerate().filter_map(|(i, v)| {
            v.map(|v| {
                Rectangle::new(
                    [(i as f64 + 0.52, 0.0), (i as f64 + 0.9, v)],
                    COLORS[1].mix(0.7).filled(),
                )
            })
        }))
        .map_err(err)?
        .label("paper")
        .legend(|(x, y)| {
            Rectangle::new([(x, y - 5), (x + 14, y + 5)], COLORS[1].mix(0.7).filled())
        });
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font((FONT, 13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(err)
}

fn draw_figure<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, f: &Figure) -> Result<(), String> {
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(&f.title, (FONT, 22)).map_err(err)?;
    let rows = f.charts.len().div_ceil(f.columns);
    let areas = root.split_evenly((rows, f.columns));
    for (area, chart) in areas.iter().zip(&f.charts) {
        match chart {
            Chart::Lines(p) => draw_lines(area, p)?,
            Chart::Bars(b) => draw_bars(area, b)?,
        }
    }
    root.present().map_err(err)
}

/// Writes `stem.png` and `stem.svg`; returns the PNG path.
fn render(f: &Figure, stem: &Path) -> Result<PathBuf, AppError> {
    register_font().map_err(|message| AppError::Plot {
        path: stem.to_path_buf(),
        message,
    })?;
    let rows = f.charts.len().div_ceil(f.columns) as u32;
    let size = (640 * f.columns as u32, 40 + 330 * rows);
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    let plot_err = |path: &Path| {
        let path = path.to_path_buf();
        move |message: String| AppError::Plot { path, message }
    };
    draw_figure(BitMapBackend::new(&png, size).into_drawing_area(), f).map_err(plot_err(&png))?;
    draw_figure(SVGBackend::new(&svg, size).into_drawing_area(), f).map_err(plot_err(&svg))?;
    Ok(png)
}

/// Columns of one run.
struct Run<'a> {
    series: &'a Series,
}

impl Run<'_> {
    fn col(&self, name: &str) -> Result<Vec<f64>, AppError> {
        Ok(self.series.col(name)?.to_vec())
    }

    fn curve(&self, label: &str, x: &str, y: &str) -> Result<Curve, AppError> {
        Ok(Curve {
            label: label.to_string(),
            x: self.col(x)?,
            y: self.col(y)?,
        })
    }
}

fn lines(title: &str, y_label: &str, curves: Vec<Curve>) -> Chart {
    Chart::Lines(panel(title, y_label, curves))
}

/// A panel of `curves` against time, the legend where it covers the least data.
fn panel(title: &str, y_label: &str, curves: Vec<Curve>) -> Panel {
    Panel {
        title: title.to_string(),
        x_label: "time [s]".to_string(),
        y_label: y_label.to_string(),
        curves,
        markers: Vec::new(),
        legend: None,
    }
}

/// Writes a figure of `panels` in `columns` columns as `stem.png` and `stem.svg` (the
/// manoeuvres' figures); returns the PNG path.
pub fn draw_panels(
    stem: &Path,
    title: &str,
    columns: usize,
    panels: Vec<Panel>,
) -> Result<PathBuf, AppError> {
    render(
        &Figure {
            title: title.to_string(),
            columns,
            charts: panels.into_iter().map(Chart::Lines).collect(),
        },
        stem,
    )
}

/// One bar chart of a comparison: a value per run.
pub struct BarChart {
    /// Caption.
    pub title: String,
    /// y axis label with its unit.
    pub y_label: String,
    /// One label per bar.
    pub labels: Vec<String>,
    /// One value per bar.
    pub values: Vec<f64>,
}

/// Writes a figure of bar `charts` in `columns` columns as `stem.png` and `stem.svg` (`evsim
/// compare`); returns the PNG path.
pub fn draw_bar_charts(
    stem: &Path,
    title: &str,
    columns: usize,
    charts: Vec<BarChart>,
) -> Result<PathBuf, AppError> {
    let charts = charts
        .into_iter()
        .map(|c| {
            Chart::Bars(Bars {
                title: c.title,
                y_label: c.y_label,
                paper: vec![None; c.values.len()],
                labels: c.labels,
                ours: c.values,
            })
        })
        .collect();
    render(
        &Figure {
            title: title.to_string(),
            columns,
            charts,
        },
        stem,
    )
}

fn energy_bars(title: &str, runs: &[RunMetrics]) -> Chart {
    Chart::Bars(Bars {
        title: title.to_string(),
        y_label: "energy [Wh]".to_string(),
        labels: runs.iter().map(|r| r.label.clone()).collect(),
        ours: runs.iter().map(|r| r.energy_wh).collect(),
        paper: runs.iter().map(|r| r.paper_energy_wh).collect(),
    })
}

/// k_i and I_od,i of one run over time (Figs. 9(b)-(c), 12), in panels `letters`.
fn ratios_and_flux(run: &Run, who: &str, letters: [char; 2]) -> Result<[Chart; 2], AppError> {
    let k = (1..=3)
        .map(|i| run.curve(&format!("k{i}"), "t_s", &format!("k{i}")))
        .collect::<Result<_, _>>()?;
    let iod = (1..=3)
        .map(|i| run.curve(&format!("I_od{i}"), "t_s", &format!("iod{i}_a")))
        .collect::<Result<_, _>>()?;
    Ok([
        lines(
            &format!("({}) {who}: torque distribution ratios", letters[0]),
            "k [-]",
            k,
        ),
        lines(
            &format!("({}) {who}: flux currents", letters[1]),
            "I_od [A]",
            iod,
        ),
    ])
}

/// The reference speed and the road friction under wheel 1 over time (Figs. 7(a)-(b), 10).
fn pattern_and_friction(run: &Run, reference: &str) -> Result<[Chart; 2], AppError> {
    Ok([
        lines(
            "(a) speed pattern",
            "v_ref [m/s]",
            vec![run.curve(reference, "t_s", "v_ref_mps")?],
        ),
        lines(
            "(b) road friction",
            "μ [-]",
            vec![run.curve("μ", "t_s", "mu1")?],
        ),
    ])
}

/// Draws every figure for the tests in `report` into `out/figures`; returns the PNG paths.
pub fn draw_all(
    out: &Path,
    report: &Report,
    data: &BTreeMap<String, Series>,
    window_s: [f64; 2],
    wheel_radius_m: f64,
) -> Result<Vec<PathBuf>, AppError> {
    let dir = out.join("figures");
    std::fs::create_dir_all(&dir).map_err(AppError::io(&dir))?;
    let run = |key: &str| -> Result<Run<'_>, AppError> {
        let series = data
            .get(key)
            .ok_or_else(|| AppError::Internal(format!("no data for `{key}`")))?;
        Ok(Run { series })
    };
    let mut pngs = Vec::new();
    if !report.test1.is_empty() {
        let first = run(METHODS[0].0)?;
        let mut charts = Vec::from(pattern_and_friction(&first, "reference")?);
        for ((key, label), letter) in METHODS.iter().zip('c'..) {
            let r = run(key)?;
            let t = r.col("t_s")?;
            let surface = |col: &str| -> Result<Vec<f64>, AppError> {
                Ok(r.col(col)?.iter().map(|w| w * wheel_radius_m).collect())
            };
            charts.push(lines(
                &format!("({letter}) {label}: body and wheel speeds"),
                "speed [m/s]",
                vec![
                    r.curve("body v_x", "t_s", "vx_mps")?,
                    Curve {
                        label: "r ω_w1 (front-left)".into(),
                        x: t.clone(),
                        y: surface("omega_w1_radps")?,
                    },
                    Curve {
                        label: "r ω_w3 (rear)".into(),
                        x: t,
                        y: surface("omega_w3_radps")?,
                    },
                ],
            ));
        }
        pngs.push(render(
            &Figure {
                title: "Fig. 7 — Test 1: speeds of the body and the wheels".into(),
                columns: 2,
                charts,
            },
            &dir.join("fig7"),
        )?);

        let mut curves = Vec::new();
        for (key, label) in METHODS {
            let r = run(key)?;
            let (x, y) = crate::reproduce::slip_index_in_window(r.series, window_s)?;
            curves.push(Curve {
                label: label.to_string(),
                x,
                y,
            });
        }
        pngs.push(render(
            &Figure {
                title: format!(
                    "Fig. 8 — Test 1: average slip ratio (33), {}–{} s, v ≥ 1 m/s",
                    window_s[0], window_s[1]
                ),
                columns: 1,
                charts: vec![lines("average slip ratio index", "mean slip λ [-]", curves)],
            },
            &dir.join("fig8"),
        )?);

        let m4 = run("m4")?;
        let [k, iod] = ratios_and_flux(&m4, "Method 4", ['b', 'c'])?;
        pngs.push(render(
            &Figure {
                title: "Fig. 9 — Test 1: energy; Method 4's ratios and flux currents".into(),
                columns: 3,
                charts: vec![energy_bars("(a) energy consumption", &report.test1), k, iod],
            },
            &dir.join("fig9"),
        )?);
    }
    if !report.test2.is_empty() {
        let s3 = run("s3")?;
        pngs.push(render(
            &Figure {
                title: "Fig. 10 — Test 2: the NEDC and its road friction".into(),
                columns: 2,
                charts: Vec::from(pattern_and_friction(&s3, "NEDC")?),
            },
            &dir.join("fig10"),
        )?);
        let soc = STRATEGIES
            .iter()
            .map(|(key, label)| run(key).and_then(|r| r.curve(label, "t_s", "soc")))
            .collect::<Result<Vec<_>, _>>()?;
        // The seven SOC curves lie within 1.2 % of each other: (c) shows them against S1-A's.
        let gain = soc
            .iter()
            .map(|c| Curve {
                label: c.label.clone(),
                x: c.x.clone(),
                y: c.y
                    .iter()
                    .zip(&soc[0].y)
                    .map(|(s, s1a)| 100.0 * (s - s1a))
                    .collect(),
            })
            .collect();
        pngs.push(render(
            &Figure {
                title: "Fig. 11 — Test 2: energy per strategy; state of charge".into(),
                columns: 3,
                charts: vec![
                    energy_bars("(a) energy consumption", &report.test2),
                    lines("(b) battery SOC", "SOC [-]", soc),
                    lines(
                        &format!("(c) SOC above {}'s", STRATEGIES[0].1),
                        "ΔSOC [percentage points]",
                        gain,
                    ),
                ],
            },
            &dir.join("fig11"),
        )?);
        let [k, iod] = ratios_and_flux(&s3, "S3", ['a', 'b'])?;
        pngs.push(render(
            &Figure {
                title: "Fig. 12 — Test 2: S3's ratios and flux currents".into(),
                columns: 2,
                charts: vec![k, iod],
            },
            &dir.join("fig12"),
        )?);
    }
    if let Some(png) = full_3d_figure(out, report, &dir)? {
        pngs.push(png);
    }
    Ok(pngs)
}

/// The lateral deviation of every full-3D run on the μ-split (`--full-3d`), one panel per test;
/// `None` without such runs.
fn full_3d_figure(out: &Path, report: &Report, dir: &Path) -> Result<Option<PathBuf>, AppError> {
    let mut charts = Vec::new();
    for r in report
        .full_3d
        .iter()
        .filter(|r| r.variant == Variant::LaneSplit)
    {
        let mut curves = Vec::new();
        for run in r.runs.iter().filter(|run| run.metrics.is_some()) {
            let path = crate::series::file_in(&run_dir(out, &r.variant.folder(&r.test), &run.key))?;
            let series = Series::read(&path)?;
            let y = series.col("lateral_error_m")?;
            curves.push(Curve {
                label: run.label.clone(),
                x: series.col("t_s")?.to_vec(),
                y: y.iter().map(|e| 100.0 * e).collect(),
            });
        }
        let title = if r.test == "test1" {
            "(a) Test 1"
        } else {
            "(b) Test 2 (NEDC)"
        };
        // Lower left: before the first low-friction window, where every run is on its line.
        charts.push(Chart::Lines(Panel {
            legend: Some(SeriesLabelPosition::LowerLeft),
            ..panel(title, "lateral deviation [cm]", curves)
        }));
    }
    if charts.is_empty() {
        return Ok(None);
    }
    render(
        &Figure {
            title:
                "Full 3D, lane keeping, low friction only under the right front and the rear wheel"
                    .into(),
            columns: charts.len(),
            charts,
        },
        &dir.join("full_3d_split"),
    )
    .map(Some)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_carry_no_needless_decimals() {
        for (v, s) in [
            (20.0, "20"),
            (0.0, "0"),
            (-0.0, "0"),
            (0.25, "0.25"),
            (0.1 + 0.2, "0.3"),
            (-1.5, "-1.5"),
            (1200.0, "1200"),
        ] {
            assert_eq!(tick(&v), s, "{v}");
        }
    }

    #[test]
    fn segments_cross_a_rectangle_only_when_they_enter_it() {
        let r = [10.0, 10.0, 20.0, 20.0];
        assert!(crosses((0.0, 15.0), (30.0, 15.0), r)); // straight through
        assert!(crosses((15.0, 0.0), (15.0, 30.0), r)); // a vertical jump
        assert!(crosses((12.0, 12.0), (12.0, 12.0), r)); // a point inside
        assert!(!crosses((0.0, 0.0), (30.0, 5.0), r)); // above
        assert!(!crosses((0.0, 25.0), (5.0, 0.0), r)); // beside, diagonal
        assert!(!crosses((0.0, 0.0), (9.0, 30.0), r));
    }

    #[test]
    fn the_legend_goes_where_no_data_are() {
        // A rising line in a 200 x 100 px area (pixels grow downwards): from the lower left to
        // the upper right, so the upper left corner is free and the upper right is not.
        let line = vec![(0.0, 100.0), (200.0, 0.0)];
        let (at, n) = legend_spot(&[line], (40, 20), (200, 100));
        assert_eq!((at, n), ((5, 5), 0));
        // Data everywhere: the least crossed spot, with its count.
        let rows: Vec<_> = (0..=10)
            .map(|k| vec![(0.0, 10.0 * f64::from(k)), (200.0, 10.0 * f64::from(k))])
            .collect();
        assert!(legend_spot(&rows, (40, 20), (200, 100)).1 > 0);
        // A point set counts point by point.
        let points = vec![vec![(190.0, 10.0)]];
        assert_eq!(legend_spot(&points, (40, 20), (200, 100)), ((5, 5), 0));
    }
}
