//! A generic x-y chart: lines and markers on linear or logarithmic axes,
//! an optional right-hand axis, vertical and horizontal rules, shaded
//! bands, labelled points and a legend placed where it hides the fewest
//! points. Every line chart of the crate is one of these, so a new
//! speed-against-accuracy chart is a few lines: a [`Series`] of labelled
//! points per method or model level.

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::colormap::palette;
use crate::font::FAMILY;
use crate::{Figure, Result};

/// How an axis maps values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Scale {
    #[default]
    Linear,
    /// Base-10 logarithmic; values at or below zero are left out.
    Log,
}

impl Scale {
    fn to_axis(self, v: f64) -> f64 {
        match self {
            Scale::Linear => v,
            Scale::Log if v > 0.0 => v.log10(),
            Scale::Log => f64::NAN,
        }
    }

    fn value_at(self, v: f64) -> f64 {
        match self {
            Scale::Linear => v,
            Scale::Log => 10f64.powf(v),
        }
    }
}

/// One axis: its label (quantity and unit), scale and optional fixed
/// range in data units (otherwise the data's, padded by 5 %).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Axis {
    pub label: String,
    pub scale: Scale,
    pub range: Option<(f64, f64)>,
    /// Counts (rotations, ripples): ticks between integers stay unlabelled.
    pub integer: bool,
}

impl Axis {
    pub fn linear(label: impl Into<String>) -> Axis {
        Axis {
            label: label.into(),
            ..Axis::default()
        }
    }

    pub fn log(label: impl Into<String>) -> Axis {
        Axis {
            label: label.into(),
            scale: Scale::Log,
            ..Axis::default()
        }
    }

    /// A linear axis of whole numbers.
    pub fn count(label: impl Into<String>) -> Axis {
        Axis {
            integer: true,
            ..Axis::linear(label)
        }
    }

    pub fn range(mut self, lo: f64, hi: f64) -> Axis {
        self.range = Some((lo, hi));
        self
    }
}

/// Marker drawn at each point of a series.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Marker {
    Circle,
    Square,
    Triangle,
    Cross,
}

/// Line drawn through the points of a series.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Line {
    None,
    Solid,
    Dashed,
}

/// Which y axis a series is measured on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Side {
    #[default]
    Left,
    Right,
}

/// Points with a line and/or markers. A non-finite coordinate breaks the
/// line (so gaps, or stretches drawn by another series, stay empty).
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend entry; `None` keeps the series out of the legend.
    pub name: Option<String>,
    pub points: Vec<(f64, f64)>,
    pub line: Line,
    pub marker: Option<Marker>,
    /// Colour; `None` takes the next palette colour.
    pub colour: Option<RGBColor>,
    /// Line width in pixels.
    pub width: u32,
    pub side: Side,
    /// Text beside each point (empty, or one per point; empty strings
    /// draw nothing).
    pub labels: Vec<String>,
}

impl Series {
    /// A solid line.
    pub fn line(name: impl Into<String>, points: Vec<(f64, f64)>) -> Series {
        Series {
            name: Some(name.into()),
            points,
            line: Line::Solid,
            marker: None,
            colour: None,
            width: 2,
            side: Side::Left,
            labels: Vec::new(),
        }
    }

    /// Markers only.
    pub fn markers(name: impl Into<String>, points: Vec<(f64, f64)>, marker: Marker) -> Series {
        Series {
            line: Line::None,
            marker: Some(marker),
            ..Series::line(name, points)
        }
    }

    pub fn colour(mut self, c: RGBColor) -> Series {
        self.colour = Some(c);
        self
    }

    pub fn dashed(mut self) -> Series {
        self.line = Line::Dashed;
        self
    }

    pub fn with_line(mut self) -> Series {
        self.line = Line::Solid;
        self
    }

    pub fn marker(mut self, m: Marker) -> Series {
        self.marker = Some(m);
        self
    }

    pub fn width(mut self, w: u32) -> Series {
        self.width = w;
        self
    }

    pub fn right(mut self) -> Series {
        self.side = Side::Right;
        self
    }

    pub fn unnamed(mut self) -> Series {
        self.name = None;
        self
    }

    pub fn labelled(mut self, labels: Vec<String>) -> Series {
        self.labels = labels;
        self
    }
}

/// A straight line across the plot at a value of x or y.
#[derive(Debug, Clone, PartialEq)]
pub struct Rule {
    pub at: RuleAt,
    pub label: Option<String>,
    pub colour: RGBColor,
    pub dashed: bool,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RuleAt {
    X(f64),
    /// On the left axis.
    Y(f64),
}

impl Rule {
    pub fn vertical(x: f64, label: impl Into<String>, colour: RGBColor) -> Rule {
        Rule {
            at: RuleAt::X(x),
            label: Some(label.into()),
            colour,
            dashed: true,
        }
    }

    pub fn horizontal(y: f64, label: impl Into<String>, colour: RGBColor) -> Rule {
        Rule {
            at: RuleAt::Y(y),
            label: Some(label.into()),
            colour,
            dashed: true,
        }
    }
}

/// A shaded stretch of x, full height.
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    pub x0: f64,
    pub x1: f64,
    pub label: Option<String>,
    pub colour: RGBColor,
}

/// A chart of x-y series.
#[derive(Debug, Clone, PartialEq)]
pub struct XyChart {
    pub title: String,
    pub x: Axis,
    pub y: Axis,
    /// A right-hand axis for series with [`Side::Right`].
    pub y2: Option<Axis>,
    pub series: Vec<Series>,
    pub rules: Vec<Rule>,
    pub bands: Vec<Band>,
    /// Whether to draw the legend (placed in the corner that hides the
    /// fewest points).
    pub legend: bool,
    /// Pixel size when drawn on its own.
    pub size: (u32, u32),
}

impl XyChart {
    pub fn new(title: impl Into<String>, x: Axis, y: Axis) -> XyChart {
        XyChart {
            title: title.into(),
            x,
            y,
            y2: None,
            series: Vec::new(),
            rules: Vec::new(),
            bands: Vec::new(),
            legend: true,
            size: (1000, 600),
        }
    }

    /// True when no series has a point that can be drawn.
    pub fn is_empty(&self) -> bool {
        !self.series.iter().any(|s| {
            let ys = match s.side {
                Side::Left => self.y.scale,
                Side::Right => self.y2.as_ref().map_or(Scale::Linear, |a| a.scale),
            };
            s.points
                .iter()
                .any(|&(x, y)| self.x.scale.to_axis(x).is_finite() && ys.to_axis(y).is_finite())
        })
    }
}

/// Several charts in a grid under one title.
#[derive(Debug, Clone, PartialEq)]
pub struct Panels {
    pub title: String,
    pub cols: usize,
    /// Pixel size of one panel.
    pub panel_size: (u32, u32),
    pub charts: Vec<XyChart>,
}

impl Figure for XyChart {
    fn size(&self) -> (u32, u32) {
        self.size
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        draw_chart(self, root)
    }
}

impl Figure for Panels {
    fn size(&self) -> (u32, u32) {
        let cols = self.cols.max(1);
        let rows = self.charts.len().div_ceil(cols).max(1);
        (
            self.panel_size.0 * cols as u32,
            self.panel_size.1 * rows as u32 + TITLE_HEIGHT,
        )
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let cols = self.cols.max(1);
        let rows = self.charts.len().div_ceil(cols).max(1);
        let (top, body) = root.split_vertically(TITLE_HEIGHT);
        top.titled(&self.title, (FAMILY, 22))?;
        for (area, chart) in body.split_evenly((rows, cols)).iter().zip(&self.charts) {
            draw_chart(chart, area)?;
        }
        Ok(())
    }
}

const TITLE_HEIGHT: u32 = 36;

/// Tick text for a value on an axis (the axis coordinate is log10 of the
/// value on log axes).
fn tick(scale: Scale, v: f64) -> String {
    format_number(scale.value_at(v))
}

/// Short text for a number: plain for moderate magnitudes, otherwise
/// scientific with one significant digit (tick values are round).
pub fn format_number(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        return "0".into();
    }
    if !(1e-3..1e5).contains(&a) {
        let s = format!("{v:.0e}");
        return s;
    }
    let digits = if a >= 100.0 {
        0
    } else {
        // Three significant digits at most.
        (2 - a.log10().floor() as i32).clamp(0, 6) as usize
    };
    let s = format!("{v:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Axis coordinate range of some values, padded, or the fixed range.
fn axis_range(axis: &Axis, values: impl Iterator<Item = f64>) -> (f64, f64) {
    if let Some((lo, hi)) = axis.range {
        let (a, b) = (axis.scale.to_axis(lo), axis.scale.to_axis(hi));
        if a.is_finite() && b.is_finite() && b > a {
            return (a, b);
        }
    }
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values
        .map(|v| axis.scale.to_axis(v))
        .filter(|v| v.is_finite())
    {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    // Values that coincide to a part in a thousand (runs at one speed
    // whose measured speeds differ in the fourth digit) are one value: a
    // range that narrow would print every tick with the same label.
    if span <= 1e-3 * hi.abs().max(lo.abs()).max(1e-300) {
        let pad = match axis.scale {
            Scale::Log => 0.5,
            Scale::Linear if lo == 0.0 => 1.0,
            Scale::Linear => 0.1 * lo.abs(),
        };
        return (lo - pad, hi + pad);
    }
    (lo - 0.05 * span, hi + 0.05 * span)
}

/// Tick positions (log10 of the value) for a log axis spanning `lo..hi`
/// in log10 units: every 1, 2 and 5 times a power of ten when the axis
/// spans under three decades, every power of ten (thinned to about eight
/// ticks) otherwise.
fn log_ticks((lo, hi): (f64, f64)) -> Vec<f64> {
    let (k0, k1) = (lo.floor() as i32, hi.ceil() as i32);
    let mantissas: &[f64] = if hi - lo < 3.0 {
        &[1.0, 2.0, 5.0]
    } else {
        &[1.0]
    };
    let step = ((k1 - k0) / 8 + 1).max(1);
    let mut out = Vec::new();
    for k in (k0..=k1).filter(|k| (k - k0) % step == 0) {
        for m in mantissas {
            let t = (m * 10f64.powi(k)).log10();
            if t >= lo && t <= hi {
                out.push(t);
            }
        }
    }
    if out.len() < 2 {
        // A narrow range inside one decade: fall back to evenly spaced.
        out = (0..=4).map(|i| lo + (hi - lo) * i as f64 / 4.0).collect();
    }
    out
}

type Cart = Cartesian2d<RangedCoordf64, RangedCoordf64>;

/// A legend entry: what its swatch shows.
struct Entry {
    text: String,
    colour: RGBColor,
    line: Line,
    marker: Option<Marker>,
    band: bool,
}

fn draw_chart<DB: DrawingBackend>(c: &XyChart, area: &DrawingArea<DB, Shift>) -> Result<()> {
    let y2 = c.y2.as_ref();
    let colours: Vec<RGBColor> = {
        let mut next = 0;
        c.series
            .iter()
            .map(|s| {
                s.colour.unwrap_or_else(|| {
                    next += 1;
                    palette(next - 1)
                })
            })
            .collect()
    };
    let rule_x = c.rules.iter().filter_map(|r| match r.at {
        RuleAt::X(x) => Some(x),
        RuleAt::Y(_) => None,
    });
    let rule_y = c.rules.iter().filter_map(|r| match r.at {
        RuleAt::Y(y) => Some(y),
        RuleAt::X(_) => None,
    });
    let xr = axis_range(
        &c.x,
        c.series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.0))
            .chain(rule_x),
    );
    let left = |side| c.series.iter().filter(move |s| s.side == side);
    let yr = axis_range(
        &c.y,
        left(Side::Left)
            .flat_map(|s| s.points.iter().map(|p| p.1))
            .chain(rule_y),
    );
    let y2_axis = y2.cloned().unwrap_or_default();
    let y2r = match y2 {
        Some(a) => axis_range(
            a,
            left(Side::Right).flat_map(|s| s.points.iter().map(|p| p.1)),
        ),
        None => yr,
    };

    // Many legend entries would hide the data: they go beside the plot.
    let font = (FAMILY, 14).into_font();
    let names: Vec<&str> = c
        .bands
        .iter()
        .filter_map(|b| b.label.as_deref())
        .chain(c.rules.iter().filter_map(|r| r.label.as_deref()))
        .chain(c.series.iter().filter_map(|s| s.name.as_deref()))
        .collect();
    let legend_w = legend_width(area, &names, &font);
    let outside = c.legend && names.len() > 6;
    let (w, _) = area.dim_in_pixel();
    let (area, legend_area) = if outside {
        let (a, b) = area.split_horizontally(w.saturating_sub(legend_w as u32 + 12));
        (a, Some(b))
    } else {
        (area.clone(), None)
    };
    let area = &area;
    let mut builder = ChartBuilder::on(area);
    builder
        .caption(&c.title, (FAMILY, 20))
        .margin(12)
        .x_label_area_size(52)
        .y_label_area_size(78);
    if y2.is_some() {
        builder.right_y_label_area_size(78);
    }
    let mut chart = builder
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)?
        .set_secondary_coord(xr.0..xr.1, y2r.0..y2r.1);
    let (xs, ys, y2s) = (c.x.scale, c.y.scale, y2_axis.scale);
    let whole = |integer: bool, v: f64| !integer || (v - v.round()).abs() < 1e-9;
    let (xi, yi, y2i) = (c.x.integer, c.y.integer, y2_axis.integer);
    let xfmt = move |v: &f64| {
        if whole(xi, *v) {
            tick(xs, *v)
        } else {
            String::new()
        }
    };
    let yfmt = move |v: &f64| {
        if whole(yi, *v) {
            tick(ys, *v)
        } else {
            String::new()
        }
    };
    let y2fmt = move |v: &f64| {
        if whole(y2i, *v) {
            tick(y2s, *v)
        } else {
            String::new()
        }
    };
    {
        let mut mesh = chart.configure_mesh();
        mesh.x_desc(c.x.label.as_str())
            .y_desc(c.y.label.as_str())
            .x_label_formatter(&xfmt)
            .y_label_formatter(&yfmt)
            .label_style((FAMILY, 15))
            .axis_desc_style((FAMILY, 17))
            .bold_line_style(RGBColor(220, 220, 220))
            .light_line_style(RGBColor(244, 244, 244));
        // Log axes get their ticks at 1, 2, 5 x 10^k below (plotters'
        // linear ticks on log10 values would land on 6.31, 15.8, ...).
        if xs == Scale::Log {
            mesh.x_labels(0);
        }
        if ys == Scale::Log {
            mesh.y_labels(0);
        }
        mesh.draw()?;
    }
    if let Some(a) = y2 {
        let mut axes = chart.configure_secondary_axes();
        axes.y_desc(a.label.as_str())
            .y_label_formatter(&y2fmt)
            .label_style((FAMILY, 15))
            .axis_desc_style((FAMILY, 17));
        if y2s == Scale::Log {
            axes.y_labels(0);
        }
        axes.draw()?;
    }
    let base = area.get_base_pixel();
    let rel = |p: (i32, i32)| (p.0 - base.0, p.1 - base.1);
    let tick_font = (FAMILY, 15).into_font().color(&BLACK);
    let grid = RGBColor(220, 220, 220);
    if xs == Scale::Log {
        for t in log_ticks(xr) {
            chart
                .plotting_area()
                .draw(&PathElement::new(vec![(t, yr.0), (t, yr.1)], grid))?;
            let (px, py) = rel(chart.backend_coord(&(t, yr.0)));
            area.draw(&PathElement::new(vec![(px, py), (px, py + 5)], BLACK))?;
            area.draw(&Text::new(
                tick(xs, t),
                (px, py + 8),
                tick_font.clone().pos(Pos::new(HPos::Center, VPos::Top)),
            ))?;
        }
    }
    if ys == Scale::Log {
        for t in log_ticks(yr) {
            chart
                .plotting_area()
                .draw(&PathElement::new(vec![(xr.0, t), (xr.1, t)], grid))?;
            let (px, py) = rel(chart.backend_coord(&(xr.0, t)));
            area.draw(&PathElement::new(vec![(px - 5, py), (px, py)], BLACK))?;
            area.draw(&Text::new(
                tick(ys, t),
                (px - 8, py),
                tick_font.clone().pos(Pos::new(HPos::Right, VPos::Center)),
            ))?;
        }
    }
    if y2.is_some() && y2s == Scale::Log {
        for t in log_ticks(y2r) {
            let (px, py) = rel(chart.borrow_secondary().backend_coord(&(xr.1, t)));
            area.draw(&PathElement::new(vec![(px, py), (px + 5, py)], BLACK))?;
            area.draw(&Text::new(
                tick(y2s, t),
                (px + 8, py),
                tick_font.clone().pos(Pos::new(HPos::Left, VPos::Center)),
            ))?;
        }
    }

    let primary = chart.plotting_area().clone();
    let secondary = chart.secondary_plotting_area().clone();
    let mut entries = Vec::new();
    for b in &c.bands {
        let x0 = xs.to_axis(b.x0).max(xr.0);
        let x1 = xs.to_axis(b.x1).min(xr.1);
        if x0 < x1 {
            primary.draw(&Rectangle::new(
                [(x0, yr.0), (x1, yr.1)],
                b.colour.mix(0.12).filled(),
            ))?;
        }
        if let Some(text) = &b.label {
            entries.push(Entry {
                text: text.clone(),
                colour: b.colour,
                line: Line::None,
                marker: None,
                band: true,
            });
        }
    }
    for r in &c.rules {
        let pts = match r.at {
            RuleAt::X(x) => vec![(xs.to_axis(x), yr.0), (xs.to_axis(x), yr.1)],
            RuleAt::Y(y) => vec![(xr.0, ys.to_axis(y)), (xr.1, ys.to_axis(y))],
        };
        if pts.iter().all(|p| p.0.is_finite() && p.1.is_finite()) {
            let style = r.colour.stroke_width(2);
            if r.dashed {
                primary.draw(&DashedPathElement::new(pts, 8, 6, style))?;
            } else {
                primary.draw(&PathElement::new(pts, style))?;
            }
        }
        if let Some(text) = &r.label {
            entries.push(Entry {
                text: text.clone(),
                colour: r.colour,
                line: if r.dashed { Line::Dashed } else { Line::Solid },
                marker: None,
                band: false,
            });
        }
    }
    let mut occupied = Vec::new();
    for (s, &colour) in c.series.iter().zip(&colours) {
        let (target, yscale) = match s.side {
            Side::Left => (&primary, ys),
            Side::Right => (&secondary, y2s),
        };
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .map(|&(x, y)| (xs.to_axis(x), yscale.to_axis(y)))
            .collect();
        draw_series(target, s, &pts, colour)?;
        occupied.extend(
            pts.iter()
                .filter(|p| p.0.is_finite() && p.1.is_finite())
                .map(|&p| target.map_coordinate(&p)),
        );
        if let Some(name) = &s.name {
            entries.push(Entry {
                text: name.clone(),
                colour,
                line: s.line,
                marker: s.marker,
                band: false,
            });
        }
    }
    if let Some(legend_area) = legend_area {
        let (lw, lh) = legend_area.dim_in_pixel();
        draw_legend(
            &legend_area,
            (0, 40, lw as i32, lh as i32),
            &entries,
            &[],
            legend_w,
        )?;
    } else if c.legend && !entries.is_empty() {
        let (xrange, yrange) = primary.get_pixel_range();
        let (ox, oy) = (xrange.start, yrange.start);
        let occupied: Vec<(i32, i32)> = occupied.iter().map(|p| (p.0 - ox, p.1 - oy)).collect();
        draw_legend(
            &primary.strip_coord_spec(),
            (0, 0, xrange.end - ox, yrange.end - oy),
            &entries,
            &occupied,
            legend_w,
        )?;
    }
    Ok(())
}

fn draw_series<DB: DrawingBackend>(
    area: &DrawingArea<DB, Cart>,
    s: &Series,
    pts: &[(f64, f64)],
    colour: RGBColor,
) -> Result<()> {
    let style = colour.stroke_width(s.width);
    if s.line != Line::None {
        for run in pts.split(|p| !(p.0.is_finite() && p.1.is_finite())) {
            if run.len() < 2 {
                continue;
            }
            match s.line {
                Line::Dashed => area.draw(&DashedPathElement::new(run.to_vec(), 8, 5, style))?,
                _ => area.draw(&PathElement::new(run.to_vec(), style))?,
            }
        }
    }
    for (i, &p) in pts.iter().enumerate() {
        if !(p.0.is_finite() && p.1.is_finite()) {
            continue;
        }
        if let Some(m) = s.marker {
            draw_marker(area, p, m, colour)?;
        }
        if let Some(text) = s.labels.get(i).filter(|t| !t.is_empty()) {
            // Beside the point, flipped left or below where it would run
            // out of the plot.
            let font = (FAMILY, 13).into_font();
            let (tw, _) = area
                .estimate_text_size(text, &TextStyle::from(font.clone()))
                .unwrap_or((8 * text.len() as u32, 13));
            let (px, py) = area.map_coordinate(&p);
            let (xr, yr) = area.get_pixel_range();
            let dx = if px + 7 + tw as i32 > xr.end {
                -7 - tw as i32
            } else {
                7
            };
            let dy = if py - 18 < yr.start { 6 } else { -18 };
            area.draw(
                &(EmptyElement::at(p) + Text::new(text.clone(), (dx, dy), font.color(&BLACK))),
            )?;
        }
    }
    Ok(())
}

fn draw_marker<DB: DrawingBackend, C: CoordTranslate>(
    area: &DrawingArea<DB, C>,
    p: C::From,
    m: Marker,
    colour: RGBColor,
) -> Result<()>
where
    C::From: Clone,
{
    let fill = colour.filled();
    match m {
        Marker::Circle => area.draw(&Circle::new(p, 5, fill))?,
        Marker::Square => {
            area.draw(&(EmptyElement::at(p) + Rectangle::new([(-5, -5), (5, 5)], fill)))?
        }
        Marker::Triangle => area.draw(&TriangleMarker::new(p, 6, fill))?,
        Marker::Cross => area.draw(&Cross::new(p, 5, colour.stroke_width(2)))?,
    }
    Ok(())
}

/// Width in pixels of a legend holding `names`.
fn legend_width<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    names: &[&str],
    font: &FontDesc<'_>,
) -> i32 {
    let text_w = names
        .iter()
        .map(|t| {
            area.estimate_text_size(t, &TextStyle::from(font.clone()))
                .map_or(8 * t.len() as u32, |s| s.0)
        })
        .max()
        .unwrap_or(0) as i32;
    text_w + LEGEND_SWATCH + 3 * LEGEND_PAD
}

const LEGEND_SWATCH: i32 = 30;
const LEGEND_PAD: i32 = 8;

/// Draws the legend inside `rect` (x0, y0, x1, y1 in `px`'s pixels), in
/// the corner that covers the fewest of the `occupied` pixels.
fn draw_legend<DB: DrawingBackend>(
    px: &DrawingArea<DB, Shift>,
    rect: (i32, i32, i32, i32),
    entries: &[Entry],
    occupied: &[(i32, i32)],
    w: i32,
) -> Result<()> {
    let font = (FAMILY, 14).into_font();
    let (line_h, swatch, pad) = (20, LEGEND_SWATCH, LEGEND_PAD);
    let h = line_h * entries.len() as i32 + 2 * pad;
    let corners = [
        (rect.0 + 6, rect.1 + 6),
        (rect.2 - 6 - w, rect.1 + 6),
        (rect.0 + 6, rect.3 - 6 - h),
        (rect.2 - 6 - w, rect.3 - 6 - h),
    ];
    let (x0, y0) = corners
        .iter()
        .copied()
        .min_by_key(|&(cx, cy)| {
            occupied
                .iter()
                .filter(|&&(px, py)| px >= cx && px <= cx + w && py >= cy && py <= cy + h)
                .count()
        })
        .unwrap_or(corners[0]);
    px.draw(&Rectangle::new(
        [(x0, y0), (x0 + w, y0 + h)],
        WHITE.mix(0.85).filled(),
    ))?;
    px.draw(&Rectangle::new(
        [(x0, y0), (x0 + w, y0 + h)],
        RGBColor(160, 160, 160).stroke_width(1),
    ))?;
    for (i, e) in entries.iter().enumerate() {
        let cy = y0 + pad + line_h * i as i32 + line_h / 2;
        let (sx0, sx1) = (x0 + pad, x0 + pad + swatch);
        if e.band {
            px.draw(&Rectangle::new(
                [(sx0, cy - 6), (sx1, cy + 6)],
                e.colour.mix(0.25).filled(),
            ))?;
        }
        let style = e.colour.stroke_width(2);
        match e.line {
            Line::Solid => px.draw(&PathElement::new(vec![(sx0, cy), (sx1, cy)], style))?,
            Line::Dashed => px.draw(&DashedPathElement::new(
                vec![(sx0, cy), (sx1, cy)],
                6,
                4,
                style,
            ))?,
            Line::None => {}
        }
        if let Some(m) = e.marker {
            draw_marker(px, ((sx0 + sx1) / 2, cy), m, e.colour)?;
        }
        px.draw(&Text::new(
            e.text.clone(),
            (sx1 + pad, cy - 8),
            font.clone().color(&BLACK),
        ))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::{dark_pixels, grey_variance};
    use crate::render_rgb;

    #[test]
    fn log_ticks_fall_on_1_2_5() {
        let t: Vec<f64> = log_ticks((-3.2, -1.1))
            .iter()
            .map(|t| 10f64.powf(*t))
            .collect();
        let want = [1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 5e-2];
        assert_eq!(t.len(), want.len(), "{t:?}");
        for (a, b) in t.iter().zip(want) {
            assert!((a / b - 1.0).abs() < 1e-9, "{t:?}");
        }
        // Wide: powers of ten only.
        assert!(
            log_ticks((-8.0, 0.0))
                .iter()
                .all(|t| (t - t.round()).abs() < 1e-9)
        );
    }

    #[test]
    fn numbers_format_short() {
        assert_eq!(format_number(0.0), "0");
        assert_eq!(format_number(1.5), "1.5");
        assert_eq!(format_number(2.0), "2");
        assert_eq!(format_number(-0.25), "-0.25");
        assert_eq!(format_number(120.0), "120");
        assert_eq!(format_number(1e-4), "1e-4");
        assert_eq!(format_number(3e6), "3e6");
        assert_eq!(format_number(0.0123), "0.0123");
    }

    #[test]
    fn nearly_equal_values_get_a_readable_range() {
        let axis = Axis::linear("v (m/s)");
        let (lo, hi) = axis_range(&axis, [1.8095, 1.8096, 1.80958].into_iter());
        assert!(hi - lo > 0.3, "{lo}..{hi}");
        // Five ticks across it read as five numbers, not five "1.81".
        let labels: std::collections::BTreeSet<String> = (0..5)
            .map(|i| tick(Scale::Linear, lo + (hi - lo) * f64::from(i) / 4.0))
            .collect();
        assert_eq!(labels.len(), 5, "{labels:?}");
    }

    #[test]
    fn log_axes_leave_out_non_positive_values() {
        let mut c = XyChart::new("t", Axis::log("x"), Axis::linear("y"));
        c.series
            .push(Series::line("a", vec![(0.0, 1.0), (-1.0, 2.0)]));
        assert!(c.is_empty());
        c.series.push(Series::line("b", vec![(1.0, 1.0)]));
        assert!(!c.is_empty());
        let (lo, hi) = axis_range(&c.x, [0.0, 10.0, 1000.0].into_iter());
        assert!(lo < 1.0 && hi > 3.0 && lo > 0.5, "{lo} {hi}");
    }

    #[test]
    fn chart_draws_lines_text_and_legend() {
        let mut c = XyChart::new(
            "a test chart",
            Axis::linear("time t (s)"),
            Axis::log("error"),
        );
        c.y2 = Some(Axis::linear("speed (m/s)"));
        c.series.push(
            Series::line(
                "error",
                (1..50).map(|i| (i as f64, 1e-3 * i as f64)).collect(),
            )
            .marker(Marker::Circle),
        );
        c.series.push(
            Series::line(
                "speed",
                (1..50).map(|i| (i as f64, 50.0 - i as f64)).collect(),
            )
            .dashed()
            .right(),
        );
        c.rules
            .push(Rule::vertical(10.0, "limit", RGBColor(200, 0, 0)));
        let (w, h, rgb) = render_rgb(&c).expect("renders");
        assert_eq!((w, h), (1000, 600));
        assert!(grey_variance(&rgb) > 50.0);
        // Tick labels and the axis label under the plot, the title above.
        assert!(dark_pixels(&rgb, w, (150, h - 50), (850, h)) > 200);
        assert!(dark_pixels(&rgb, w, (300, 0), (700, 35)) > 100);
        // Left-axis labels.
        assert!(dark_pixels(&rgb, w, (0, 100), (80, 500)) > 200);
    }
}
