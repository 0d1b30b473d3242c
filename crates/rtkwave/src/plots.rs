//! The figures of `rtkwave compare` (plotters; PNG and SVG), with the DejaVu Sans font compiled into the binary
//! (`assets/DejaVuSans.ttf`, Bitstream Vera licence in `assets/DejaVuSans-LICENSE.txt`): no system font is read.
//!
//! Figures (de Souza, Monico & Pagamisse 2009, §4):
//! - `residuals_<freq>_<PR|CP>`: the DD residuals per pair, Standard against WAV (the paper's Figs. 18–27);
//! - `observations_<freq>_<PR|CP>`: the DD observations o − c per pair, at the truth (or at the Standard
//!   solution without truth), the float ambiguity removed for phase, with WAV's multipath estimate (Figs. 8–17);
//! - `lom`: the LOM statistic per epoch of both strategies with its critical value (Fig. 28);
//! - `enu_error` (with truth): east, north and up error of both over time; `track`: the horizontal track
//!   relative to the base; `baseline_length`: |b̂| over time with the known length.
//!
//! A figure is first built as data ([`Figure`]: panels of series, testable without drawing), then drawn by one
//! generic renderer for both backends. Series longer than twice the panel width in pixels are reduced to the
//! minimum and maximum of each pixel column (the drawn envelope is unchanged), so 3600 epochs render in
//! milliseconds and the SVG files stay small.

use crate::engine::EpochOutcome;
use crate::output::write_atomic;
use crate::report::{enu_error_m, freq_name, kind_name, pair_name, EpochRecord};
use crate::truth::Truth;
use crate::Error;
use plotters::coord::Shift;
use plotters::prelude::*;
use rtkwave_core::{coords::ecef_vector_to_enu, Ecef, Geodetic, GpsTime};
use rtkwave_differencing::{DdKind, PairId};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The bundled font (DejaVu Sans 2.37, Bitstream Vera licence).
pub static FONT_TTF: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
/// The family name every text style uses; the bundled font is registered under it.
const FONT: &str = "sans-serif";
/// At most this many pair panels per figure (the pairs with the most epochs).
pub const MAX_PANELS: usize = 36;
/// Panel size, px.
const PANEL_W: u32 = 420;
const PANEL_H: u32 = 230;
const TITLE_H: u32 = 36;

/// Standard strategy colour.
pub const STANDARD: RGBColor = RGBColor(31, 119, 180);
/// WAV strategy colour.
pub const WAVELET: RGBColor = RGBColor(214, 39, 40);
/// Truth, critical values, known lengths.
pub const REFERENCE: RGBColor = RGBColor(40, 40, 40);

/// Output formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// PNG (RGB, 8 bit).
    Png,
    /// SVG.
    Svg,
}

impl Format {
    fn ext(self) -> &'static str {
        match self {
            Format::Png => "png",
            Format::Svg => "svg",
        }
    }
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// A line (broken at NaN points).
    Line,
    /// A dashed line.
    Dashed,
    /// Dots.
    Dots,
    /// Large hollow circles (a few reference points over a cloud of dots).
    Marker,
}

/// One series of a panel.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Colour.
    pub color: RGBColor,
    /// Drawing style.
    pub style: Style,
    /// (x, y) points; a NaN point breaks a line (a data gap).
    pub points: Vec<(f64, f64)>,
}

/// One panel (one chart).
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Caption.
    pub title: String,
    /// X-axis label.
    pub x_label: String,
    /// Y-axis label.
    pub y_label: String,
    /// Series, drawn in order (later on top).
    pub series: Vec<Series>,
    /// Same scale on both axes (the horizontal track).
    pub equal_aspect: bool,
}

/// A figure: a title over a grid of panels.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// File stem (`residuals_L1_PR`, ...).
    pub name: String,
    /// Title line.
    pub title: String,
    /// Panels, row by row.
    pub panels: Vec<Panel>,
    /// Grid columns.
    pub cols: usize,
    /// Panel size, px.
    pub panel_px: (u32, u32),
}

impl Figure {
    /// Size of the whole image, px.
    pub fn size_px(&self) -> (u32, u32) {
        let cols = self.cols.max(1).min(self.panels.len().max(1));
        let rows = self.panels.len().div_ceil(cols).max(1);
        (cols as u32 * self.panel_px.0, rows as u32 * self.panel_px.1 + TITLE_H)
    }
}

/// What the figures are made from.
#[derive(Debug, Clone, Copy)]
pub struct PlotInput<'a> {
    /// Standard run.
    pub standard: &'a [EpochRecord],
    /// WAV run.
    pub wavelet: &'a [EpochRecord],
    /// Base position, ECEF m.
    pub base_pos_m: Ecef,
    /// Rover truth, if any.
    pub truth: Option<&'a Truth>,
    /// Known baseline length, m (overrides the truth's).
    pub baseline_length_m: Option<f64>,
}

impl PlotInput<'_> {
    fn t0(&self) -> Option<GpsTime> {
        self.standard.first().or(self.wavelet.first()).map(|e| e.time)
    }

    fn time_label(&self) -> String {
        match self.t0() {
            Some(t) => {
                let (y, mo, d, h, mi, s) = t.to_calendar();
                format!("time since {y:04}-{mo:02}-{d:02} {h:02}:{mi:02}:{s:02.0} GPST, s")
            }
            None => "time, s".into(),
        }
    }

    /// The largest time step that is not a gap: 1.5 × the median epoch interval, s.
    fn gap_s(&self) -> f64 {
        let mut d: Vec<f64> = self.standard.windows(2).map(|w| w[1].time.diff_s(w[0].time)).collect();
        if d.is_empty() {
            return f64::INFINITY;
        }
        let mid = d.len() / 2;
        d.select_nth_unstable_by(mid, f64::total_cmp);
        1.5 * d[mid]
    }
}

/// Puts NaN points between samples further apart than `gap` in x.
fn with_breaks(points: Vec<(f64, f64)>, gap: f64) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(points.len() + 8);
    for p in points {
        if let Some(&(x, _)) = out.last() {
            if p.0 - x > gap {
                out.push((f64::NAN, f64::NAN));
            }
        }
        out.push(p);
    }
    out
}

fn series(label: &str, color: RGBColor, style: Style, points: Vec<(f64, f64)>) -> Series {
    Series { label: label.into(), color, style, points }
}

/// The pairs to draw for one (freq, kind): the [`MAX_PANELS`] with the most epochs, sorted by name.
fn chosen_pairs(counts: &BTreeMap<PairId, usize>) -> (Vec<PairId>, usize) {
    let mut v: Vec<(PairId, usize)> = counts.iter().map(|(p, n)| (*p, *n)).collect();
    v.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    let total = v.len();
    v.truncate(MAX_PANELS);
    let mut pairs: Vec<PairId> = v.into_iter().map(|x| x.0).collect();
    pairs.sort();
    (pairs, total)
}

/// Consecutive (t, value) samples of one pair without a slip or gap.
type Arc = Vec<(f64, f64)>;

type SeriesMap = BTreeMap<(u8, DdKind), BTreeMap<PairId, Vec<(f64, f64)>>>;

/// Per (band, kind), per pair: the points `(t, f(record))` of a run.
fn per_pair(
    epochs: &[EpochRecord],
    t0: GpsTime,
    mut f: impl FnMut(&EpochRecord, &crate::report::ResidualRecord) -> Option<f64>,
) -> SeriesMap {
    let mut m: SeriesMap = BTreeMap::new();
    for e in epochs {
        let t = e.time.diff_s(t0);
        for r in &e.residuals {
            if let Some(v) = f(e, r) {
                if v.is_finite() {
                    m.entry((r.pair.freq.band, r.kind)).or_default().entry(r.pair).or_default().push((t, v));
                }
            }
        }
    }
    m
}

/// Builds one figure per (freq, kind) from two per-pair series maps.
#[allow(clippy::too_many_arguments)]
fn pair_figures(
    stem: &str,
    what: &str,
    a: (&str, RGBColor, SeriesMap),
    b: (&str, RGBColor, SeriesMap),
    input: &PlotInput<'_>,
) -> Vec<Figure> {
    let gap = input.gap_s();
    let mut keys: Vec<(u8, DdKind)> = a.2.keys().chain(b.2.keys()).copied().collect();
    keys.sort();
    keys.dedup();
    let mut figs = Vec::new();
    let empty = BTreeMap::new();
    for key in keys {
        let sa = a.2.get(&key).unwrap_or(&empty);
        let sb = b.2.get(&key).unwrap_or(&empty);
        let mut counts: BTreeMap<PairId, usize> = BTreeMap::new();
        for (p, v) in sa.iter().chain(sb.iter()) {
            let c = counts.entry(*p).or_default();
            *c = (*c).max(v.len());
        }
        let (pairs, total) = chosen_pairs(&counts);
        let (unit, scale) = if key.1 == DdKind::Code { ("m", 1.0) } else { ("mm", 1000.0) };
        let freq = format!("L{}", key.0 as char);
        let panels = pairs
            .iter()
            .map(|p| {
                let mut s = Vec::new();
                for (label, color, map) in [(a.0, a.1, sa), (b.0, b.1, sb)] {
                    if let Some(pts) = map.get(p) {
                        let pts = pts.iter().map(|&(t, v)| (t, v * scale)).collect();
                        s.push(series(label, color, Style::Line, with_breaks(pts, gap)));
                    }
                }
                Panel {
                    title: format!("{} {} {}", pair_name(p), freq_name(p), kind_name(key.1)),
                    x_label: input.time_label(),
                    y_label: unit.into(),
                    series: s,
                    equal_aspect: false,
                }
            })
            .collect::<Vec<_>>();
        let shown = if total > pairs.len() {
            format!(" ({} of {total} pairs: the longest)", pairs.len())
        } else {
            String::new()
        };
        figs.push(Figure {
            name: format!("{stem}_{freq}_{}", kind_name(key.1)),
            title: format!(
                "{what}, {freq} {}{shown}",
                if key.1 == DdKind::Code { "pseudorange" } else { "carrier phase" }
            ),
            panels,
            cols: 3,
            panel_px: (PANEL_W, PANEL_H),
        });
    }
    figs
}

/// DD residuals per pair, Standard vs WAV (the paper's Figs. 18–27).
pub fn residual_figures(input: &PlotInput<'_>) -> Vec<Figure> {
    let Some(t0) = input.t0() else { return Vec::new() };
    let f = |_: &EpochRecord, r: &crate::report::ResidualRecord| Some(r.corrected_residual_m);
    pair_figures(
        "residuals",
        "DD residuals per pair, Standard vs WAV",
        ("Standard", STANDARD, per_pair(input.standard, t0, f)),
        ("WAV", WAVELET, per_pair(input.wavelet, t0, f)),
        input,
    )
}

/// DD observations o − c per pair from the Standard run, with WAV's multipath estimate (the paper's
/// Figs. 8–17). The computed DD is taken at the truth, or at the Standard solution without truth. Phase: the raw
/// o − c (λ N + errors) less λ·round(median/λ) per continuous arc (between slips and gaps), i.e. the integer
/// ambiguity removed when the arc's errors stay below half a cycle.
pub fn observation_figures(input: &PlotInput<'_>) -> Vec<Figure> {
    let Some(t0) = input.t0() else { return Vec::new() };
    let truth = input.truth;
    let gap = input.gap_s();
    // Per (band, kind), per pair: arcs of (t, raw o − c).
    let mut arcs: BTreeMap<(u8, DdKind), BTreeMap<PairId, Vec<Arc>>> = BTreeMap::new();
    for e in input.standard {
        let Some(at) = (match truth {
            Some(t) => t.at(e.time),
            None => e.has_solution().then_some(e.pos_m),
        }) else {
            continue;
        };
        let t = e.time.diff_s(t0);
        for r in &e.residuals {
            let v = r.raw_omc_m(&e.float_pos_m, &at);
            if !v.is_finite() {
                continue;
            }
            let list = arcs.entry((r.pair.freq.band, r.kind)).or_default().entry(r.pair).or_default();
            let new_arc = match list.last().and_then(|a| a.last()) {
                None => true,
                Some(&(tl, _)) => r.slip || t - tl > gap,
            };
            if new_arc {
                list.push(Vec::new());
            }
            if let Some(a) = list.last_mut() {
                a.push((t, v));
            }
        }
    }
    let mut omc: SeriesMap = BTreeMap::new();
    for ((band, kind), pairs) in arcs {
        for (pair, list) in pairs {
            let lambda = pair.freq.wavelength_m().unwrap_or(f64::NAN);
            let out = omc.entry((band, kind)).or_default().entry(pair).or_default();
            for arc in list {
                let shift = if kind == DdKind::Phase && lambda.is_finite() {
                    let mut v: Vec<f64> = arc.iter().map(|p| p.1).collect();
                    let mid = v.len() / 2;
                    v.select_nth_unstable_by(mid, f64::total_cmp);
                    lambda * (v[mid] / lambda).round()
                } else {
                    0.0
                };
                out.extend(arc.into_iter().map(|(t, v)| (t, v - shift)));
            }
        }
    }
    let mp = per_pair(input.wavelet, t0, |_, r| Some(r.multipath_m));
    let what = if truth.is_some() {
        "DD observations o - c at the truth (phase: integer removed per arc), with WAV's multipath estimate"
    } else {
        "DD observations o - c at the Standard solution (phase: integer removed per arc), with WAV's multipath estimate"
    };
    pair_figures("observations", what, ("o - c", STANDARD, omc), ("WAV multipath estimate", WAVELET, mp), input)
}

fn time_series(
    input: &PlotInput<'_>,
    epochs: &[EpochRecord],
    f: impl Fn(&EpochRecord) -> Option<f64>,
) -> Vec<(f64, f64)> {
    let Some(t0) = input.t0() else { return Vec::new() };
    let pts = epochs.iter().filter_map(|e| f(e).filter(|v| v.is_finite()).map(|v| (e.time.diff_s(t0), v))).collect();
    with_breaks(pts, input.gap_s())
}

/// The LOM statistic per epoch of both strategies with its critical value (the paper's Fig. 28).
pub fn lom_figure(input: &PlotInput<'_>) -> Figure {
    let panel = Panel {
        title: "Local Overall Model statistic T = v' Q^-1 v / q".into(),
        x_label: input.time_label(),
        y_label: "T".into(),
        series: vec![
            series("Standard", STANDARD, Style::Line, time_series(input, input.standard, |e| Some(e.lom))),
            series("WAV", WAVELET, Style::Line, time_series(input, input.wavelet, |e| Some(e.lom))),
            series(
                "critical value (Standard)",
                REFERENCE,
                Style::Dashed,
                time_series(input, input.standard, |e| Some(e.lom_critical)),
            ),
        ],
        equal_aspect: false,
    };
    Figure {
        name: "lom".into(),
        title: "LOM per epoch, Standard vs WAV".into(),
        panels: vec![panel],
        cols: 1,
        panel_px: (1100, 420),
    }
}

/// East, north and up error against the truth over time (None without truth).
pub fn enu_error_figure(input: &PlotInput<'_>) -> Option<Figure> {
    let truth = input.truth?;
    let panels = ["east", "north", "up"]
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let f = |e: &EpochRecord| {
                if !e.has_solution() {
                    return None;
                }
                enu_error_m(truth, e.time, &e.pos_m).map(|d| d[k] * 100.0)
            };
            Panel {
                title: format!("{name} error"),
                x_label: input.time_label(),
                y_label: "cm".into(),
                series: vec![
                    series("Standard", STANDARD, Style::Line, time_series(input, input.standard, f)),
                    series("WAV", WAVELET, Style::Line, time_series(input, input.wavelet, f)),
                ],
                equal_aspect: false,
            }
        })
        .collect();
    Some(Figure {
        name: "enu_error".into(),
        title: "Position error against the truth".into(),
        panels,
        cols: 1,
        panel_px: (1100, 260),
    })
}

/// The horizontal track (east, north of the rover from the base), both strategies and the truth.
pub fn track_figure(input: &PlotInput<'_>) -> Figure {
    let geo = Geodetic::from_ecef(&input.base_pos_m);
    let en = |p: &Ecef| {
        let v = ecef_vector_to_enu(&(p - input.base_pos_m), &geo);
        (v.x, v.y)
    };
    let pts = |epochs: &[EpochRecord]| -> Vec<(f64, f64)> {
        epochs.iter().filter(|e| e.has_solution()).map(|e| en(&e.pos_m)).collect()
    };
    let mut s = vec![
        series("Standard", STANDARD, Style::Dots, pts(input.standard)),
        series("WAV", WAVELET, Style::Dots, pts(input.wavelet)),
    ];
    if let Some(t) = input.truth {
        let tp: Vec<(f64, f64)> = match t {
            Truth::Static(p) => vec![en(p)],
            Truth::Trajectory(_) => input.standard.iter().filter_map(|e| t.at(e.time)).map(|p| en(&p)).collect(),
        };
        s.push(series("truth", REFERENCE, Style::Marker, tp));
    }
    let panel = Panel {
        title: "horizontal track from the base".into(),
        x_label: "east, m".into(),
        y_label: "north, m".into(),
        series: s,
        equal_aspect: true,
    };
    Figure {
        name: "track".into(),
        title: "Horizontal track".into(),
        panels: vec![panel],
        cols: 1,
        panel_px: (720, 720),
    }
}

/// The estimated baseline length over time, with the known length.
pub fn baseline_figure(input: &PlotInput<'_>) -> Figure {
    let b = input.base_pos_m;
    let len = |e: &EpochRecord| e.has_solution().then(|| (e.pos_m - b).norm());
    let mut s = vec![
        series("Standard", STANDARD, Style::Line, time_series(input, input.standard, len)),
        series("WAV", WAVELET, Style::Line, time_series(input, input.wavelet, len)),
    ];
    let known = |e: &EpochRecord| {
        input.baseline_length_m.or_else(|| input.truth.and_then(|t| t.at(e.time)).map(|t| (t - b).norm()))
    };
    let k = time_series(input, input.standard, known);
    if !k.is_empty() {
        s.push(series("known", REFERENCE, Style::Dashed, k));
    }
    let panel = Panel {
        title: "baseline length |rover - base|".into(),
        x_label: input.time_label(),
        y_label: "m".into(),
        series: s,
        equal_aspect: false,
    };
    Figure {
        name: "baseline_length".into(),
        title: "Baseline length".into(),
        panels: vec![panel],
        cols: 1,
        panel_px: (1100, 420),
    }
}

/// Every figure of a comparison.
pub fn all_figures(input: &PlotInput<'_>) -> Vec<Figure> {
    let mut v = residual_figures(input);
    v.extend(observation_figures(input));
    v.push(lom_figure(input));
    v.extend(enu_error_figure(input));
    v.push(track_figure(input));
    v.push(baseline_figure(input));
    v
}

/// Whether the epoch is fixed (for callers that colour by status).
pub fn is_fixed(e: &EpochRecord) -> bool {
    e.outcome == EpochOutcome::Fixed
}

/// Min/max per pixel column: keeps the drawn envelope of a long series (NaN breaks are kept).
fn decimate(points: &[(f64, f64)], x_range: (f64, f64), width_px: usize) -> Vec<(f64, f64)> {
    if points.len() <= 2 * width_px
        || width_px == 0
        || x_range.1.partial_cmp(&x_range.0) != Some(std::cmp::Ordering::Greater)
    {
        return points.to_vec();
    }
    let bin = |x: f64| (((x - x_range.0) / (x_range.1 - x_range.0)) * width_px as f64) as i64;
    let mut out = Vec::with_capacity(4 * width_px);
    let mut i = 0;
    while i < points.len() {
        let p = points[i];
        if p.0.is_nan() {
            out.push(p);
            i += 1;
            continue;
        }
        let b = bin(p.0);
        let (mut lo, mut hi) = (p, p);
        let mut j = i + 1;
        while j < points.len() && !points[j].0.is_nan() && bin(points[j].0) == b {
            if points[j].1 < lo.1 {
                lo = points[j];
            }
            if points[j].1 > hi.1 {
                hi = points[j];
            }
            j += 1;
        }
        if lo.0 <= hi.0 {
            out.push(lo);
            if hi != lo {
                out.push(hi);
            }
        } else {
            out.push(hi);
            out.push(lo);
        }
        i = j;
    }
    out
}

/// Axis ranges of a panel: the finite data with 5 % padding (at least ±1e-6 around a constant).
fn ranges(panel: &Panel) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for s in &panel.series {
        for &(x, y) in &s.points {
            if x.is_finite() && y.is_finite() {
                x0 = x0.min(x);
                x1 = x1.max(x);
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
        }
    }
    if !x0.is_finite() {
        return ((0.0, 1.0), (0.0, 1.0));
    }
    let pad = |a: f64, b: f64| {
        let span = (b - a).max(1e-6 * a.abs().max(b.abs()).max(1.0));
        (a - 0.05 * span, b + 0.05 * span)
    };
    let (mut xr, mut yr) = (pad(x0, x1), pad(y0, y1));
    if panel.equal_aspect {
        let half = 0.5 * (xr.1 - xr.0).max(yr.1 - yr.0);
        let (cx, cy) = (0.5 * (xr.0 + xr.1), 0.5 * (yr.0 + yr.1));
        xr = (cx - half, cx + half);
        yr = (cy - half, cy + half);
    }
    (xr, yr)
}

/// A tick label: at most 4 decimals, trailing zeros dropped.
fn tick(v: f64) -> String {
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

fn draw_err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// Draws `fig` on `root` (any plotters backend).
fn render<DB: DrawingBackend>(fig: &Figure, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
    root.fill(&WHITE).map_err(draw_err)?;
    let (title, body) = root.split_vertically(TITLE_H);
    title.draw_text(&fig.title, &TextStyle::from((FONT, 17).into_font()).color(&BLACK), (10, 9)).map_err(draw_err)?;
    let cols = fig.cols.max(1).min(fig.panels.len().max(1));
    let rows = fig.panels.len().div_ceil(cols).max(1);
    let areas = body.split_evenly((rows, cols));
    for (k, (panel, area)) in fig.panels.iter().zip(areas.iter()).enumerate() {
        let (xr, yr) = ranges(panel);
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, (FONT, 13))
            .margin(6)
            .x_label_area_size(34)
            .y_label_area_size(56)
            .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
            .map_err(draw_err)?;
        chart
            .configure_mesh()
            .x_labels(6)
            .y_labels(6)
            .x_label_formatter(&|v| tick(*v))
            .y_label_formatter(&|v| tick(*v))
            .x_desc(&panel.x_label)
            .y_desc(&panel.y_label)
            .label_style((FONT, 10))
            .axis_desc_style((FONT, 11))
            .light_line_style(RGBColor(235, 235, 235))
            .bold_line_style(RGBColor(210, 210, 210))
            .draw()
            .map_err(draw_err)?;
        let width_px = (area.dim_in_pixel().0 as usize).saturating_sub(62);
        let mut labelled = false;
        for s in &panel.series {
            let pts = decimate(&s.points, xr, width_px);
            let color = s.color;
            match s.style {
                Style::Line | Style::Dashed => {
                    let mut first = true;
                    for seg in pts.split(|p| p.0.is_nan() || p.1.is_nan()).filter(|seg| !seg.is_empty()) {
                        let seg = seg.to_vec();
                        let anno = if s.style == Style::Line {
                            chart.draw_series(LineSeries::new(seg, color.stroke_width(1))).map_err(draw_err)?
                        } else {
                            chart
                                .draw_series(DashedLineSeries::new(seg, 6, 4, color.stroke_width(1)))
                                .map_err(draw_err)?
                        };
                        if first && k == 0 {
                            anno.label(s.label.clone()).legend(move |(x, y)| {
                                PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2))
                            });
                            labelled = true;
                        }
                        first = false;
                    }
                }
                Style::Dots | Style::Marker => {
                    let (r, filled) = if s.style == Style::Dots { (1, true) } else { (5, false) };
                    let style = if filled { color.filled() } else { color.stroke_width(2) };
                    let anno = chart
                        .draw_series(pts.iter().filter(|p| p.0.is_finite()).map(|&p| Circle::new(p, r, style)))
                        .map_err(draw_err)?;
                    if k == 0 {
                        anno.label(s.label.clone()).legend(move |(x, y)| Circle::new((x + 8, y), 3, style));
                        labelled = true;
                    }
                }
            }
        }
        if labelled {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .label_font((FONT, 10))
                .background_style(WHITE.mix(0.85))
                .border_style(RGBColor(160, 160, 160))
                .draw()
                .map_err(draw_err)?;
        }
    }
    root.present().map_err(draw_err)?;
    Ok(())
}

/// Registers the bundled font with plotters (idempotent; cheap: the font is parsed lazily).
pub fn register_font() -> Result<(), String> {
    plotters::style::register_font(FONT, FontStyle::Normal, FONT_TTF)
        .map_err(|_| "the bundled font is invalid".to_string())
}

/// The figure as PNG bytes.
pub fn png_bytes(fig: &Figure) -> Result<Vec<u8>, String> {
    register_font()?;
    let (w, h) = fig.size_px();
    let mut rgb = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        render(fig, &root)?;
    }
    let mut png = Vec::with_capacity(rgb.len() / 8);
    image::codecs::png::PngEncoder::new_with_quality(
        &mut png,
        image::codecs::png::CompressionType::Fast,
        image::codecs::png::FilterType::Sub,
    )
    .write_image(&rgb, w, h, image::ColorType::Rgb8)
    .map_err(draw_err)?;
    Ok(png)
}

/// The figure as SVG text.
pub fn svg_text(fig: &Figure) -> Result<String, String> {
    register_font()?;
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, fig.size_px()).into_drawing_area();
        render(fig, &root)?;
    }
    Ok(s)
}

use image::ImageEncoder as _;

/// Writes every figure in every format into `dir` (atomically, file by file); returns the paths written.
pub fn write_figures(dir: &Path, figures: &[Figure], formats: &[Format]) -> Result<Vec<PathBuf>, Error> {
    let mut written = Vec::new();
    for fig in figures {
        for &f in formats {
            let path = dir.join(format!("{}.{}", fig.name, f.ext()));
            let bytes = match f {
                Format::Png => png_bytes(fig),
                Format::Svg => svg_text(fig).map(String::into_bytes),
            }
            .map_err(|e| Error::Write { path: path.clone(), source: std::io::Error::other(format!("plot: {e}")) })?;
            write_atomic(&path, &bytes)?;
            written.push(path);
        }
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_the_envelope() {
        let pts: Vec<(f64, f64)> = (0..10_000).map(|i| (i as f64, ((i * 7919) % 1000) as f64)).collect();
        let d = decimate(&pts, (0.0, 10_000.0), 100);
        assert!(d.len() <= 200, "{}", d.len());
        let max = d.iter().map(|p| p.1).fold(f64::MIN, f64::max);
        let min = d.iter().map(|p| p.1).fold(f64::MAX, f64::min);
        assert_eq!((min, max), (0.0, 999.0));
        // x stays sorted (a line does not fold back).
        assert!(d.windows(2).all(|w| w[1].0 >= w[0].0));
        let short = vec![(0.0, 1.0), (f64::NAN, f64::NAN), (3.0, 2.0)];
        assert_eq!(decimate(&short, (0.0, 3.0), 100).len(), 3);
    }

    #[test]
    fn gaps_break_lines() {
        let v = with_breaks(vec![(0.0, 1.0), (1.0, 1.0), (5.0, 2.0)], 1.5);
        assert_eq!(v.len(), 4);
        assert!(v[2].0.is_nan());
    }

    #[test]
    fn renders_png_and_svg_with_the_bundled_font() {
        let fig = Figure {
            name: "t".into(),
            title: "test figure".into(),
            panels: vec![Panel {
                title: "G06-G10 L1 PR".into(),
                x_label: "s".into(),
                y_label: "m".into(),
                series: vec![series(
                    "a",
                    STANDARD,
                    Style::Line,
                    (0..100).map(|i| (i as f64, (i as f64).sin())).collect(),
                )],
                equal_aspect: false,
            }],
            cols: 3,
            panel_px: (400, 200),
        };
        assert_eq!(fig.size_px(), (400, 200 + TITLE_H));
        let png = png_bytes(&fig).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        let svg = svg_text(&fig).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("G06-G10 L1 PR"), "{}", &svg[..200.min(svg.len())]);
    }
}
