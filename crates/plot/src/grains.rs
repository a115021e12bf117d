//! Fig. 5: the DEM bed's internal structure, grains drawn to scale as
//! disks, one panel per colouring (size, packing fraction, displacement
//! over one pass), each with its colour bar.

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use crate::colormap::{Scale, viridis};
use crate::font::FAMILY;
use crate::spacetime::draw_colour_bar_raw;
use crate::{Error, Figure, Result};

/// A grain's centre and radius, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disk {
    pub x_m: f64,
    pub y_m: f64,
    pub radius_m: f64,
}

/// One colouring of the grains.
#[derive(Debug, Clone, PartialEq)]
pub struct Colouring {
    pub title: String,
    /// Colour-bar label with its unit.
    pub label: String,
    /// One value a grain, in the colour bar's units; NaN draws grey.
    pub values: Vec<f64>,
    /// Grains drawn in `flag_colour` instead (e.g. open surface cells).
    pub flagged: Vec<bool>,
    pub flag_label: String,
    pub flag_colour: RGBColor,
}

/// The grains and their colourings, stacked.
#[derive(Debug, Clone, PartialEq)]
pub struct GrainPanels {
    pub title: String,
    pub disks: Vec<Disk>,
    pub panels: Vec<Colouring>,
    /// The stretch of x drawn (a long bed is unreadable whole).
    pub window_m: (f64, f64),
    /// Figure width in pixels; panel heights follow the bed's aspect.
    pub width: u32,
    /// Big bodies (the wheel) drawn as outlines, clipped to the window;
    /// they take no colour and do not set the colour scales.
    pub outlines: Vec<Disk>,
    /// Period of the box in x, when it is periodic: an outline crossing
    /// the edge is drawn at both ends.
    pub period_m: Option<f64>,
    /// How the outlines are drawn. Default [`OutlineShape::Circle`].
    pub outline_shape: OutlineShape,
}

/// The shape of the big bodies' outlines.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OutlineShape {
    /// A circle of the body's radius (the disk wheel).
    #[default]
    Circle,
    /// A square with sides along the axes whose circumscribed radius is
    /// the body's radius (the DEM's non-rotating square wheel).
    Square,
}

impl OutlineShape {
    /// Point `k` of 360 around the outline of `d` (x, y in metres).
    fn point(self, d: &Disk, k: usize) -> (f64, f64) {
        let t = k as f64 * std::f64::consts::PI / 180.0;
        match self {
            OutlineShape::Circle => (d.x_m + d.radius_m * t.cos(), d.y_m + d.radius_m * t.sin()),
            OutlineShape::Square => {
                // The square's perimeter, walked at even steps from its
                // top-right corner (so the corners are vertices).
                let h = d.radius_m / std::f64::consts::SQRT_2;
                let u = (k % 360) as f64 / 90.0;
                let (side, f) = (u.floor() as usize, u.fract());
                let (x, y) = match side {
                    0 => (h - 2.0 * h * f, h),
                    1 => (-h, h - 2.0 * h * f),
                    2 => (-h + 2.0 * h * f, -h),
                    _ => (h, -h + 2.0 * h * f),
                };
                (d.x_m + x, d.y_m + y)
            }
        }
    }
}

const MISSING: RGBColor = RGBColor(190, 190, 190);
const BAR_WIDTH: u32 = 150;
const PANEL_MARGINS: u32 = 90;

impl GrainPanels {
    pub fn new(
        title: impl Into<String>,
        disks: Vec<Disk>,
        panels: Vec<Colouring>,
        window_m: (f64, f64),
    ) -> Result<GrainPanels> {
        let title = title.into();
        if disks.is_empty() {
            return Err(Error::NoData(format!("{title}: no grains")));
        }
        if panels.iter().any(|p| p.values.len() != disks.len()) {
            return Err(Error::NoData(format!(
                "{title}: a colouring does not have one value per grain"
            )));
        }
        if window_m.1.partial_cmp(&window_m.0) != Some(std::cmp::Ordering::Greater) {
            return Err(Error::NoData(format!(
                "{title}: the window {:?} m is empty",
                window_m
            )));
        }
        Ok(GrainPanels {
            title,
            disks,
            panels,
            window_m,
            width: 1200,
            outlines: Vec::new(),
            period_m: None,
            outline_shape: OutlineShape::default(),
        })
    }

    /// Vertical extent of the grains in the window, metres.
    fn y_range(&self) -> (f64, f64) {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for d in self.visible() {
            lo = lo.min(d.y_m - d.radius_m);
            hi = hi.max(d.y_m + d.radius_m);
        }
        // The lower part of an outline (the wheel on the bed) shows too.
        for d in &self.outlines {
            hi = hi.max((d.y_m - 0.4 * d.radius_m).min(hi + 2.0 * d.radius_m));
        }
        if lo > hi { (0.0, 1.0) } else { (lo, hi) }
    }

    fn visible(&self) -> impl Iterator<Item = &Disk> {
        let (a, b) = self.window_m;
        self.disks
            .iter()
            .filter(move |d| d.x_m + d.radius_m >= a && d.x_m - d.radius_m <= b)
    }

    fn panel_height(&self) -> u32 {
        let (lo, hi) = self.y_range();
        let plot_w = self.width.saturating_sub(BAR_WIDTH + 100) as f64;
        let h = plot_w * (hi - lo) / (self.window_m.1 - self.window_m.0);
        (h as u32).clamp(60, 600) + PANEL_MARGINS
    }
}

impl GrainPanels {
    /// Each outline as a polyline, broken where it leaves the window (so
    /// it never spills over the axes), with its periodic images.
    fn draw_outlines<DB: DrawingBackend>(
        &self,
        plot: &DrawingArea<DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    ) -> Result<()> {
        let (a, b) = self.window_m;
        let (ylo, yhi) = self.y_range();
        for d in &self.outlines {
            let shifts: Vec<f64> = match self.period_m {
                Some(l) => vec![-l, 0.0, l],
                None => vec![0.0],
            };
            for shift in shifts {
                let pts: Vec<(f64, f64)> = (0..=360)
                    .map(|k| {
                        let (x, y) = self.outline_shape.point(d, k);
                        let x = x + shift;
                        if x >= a && x <= b && y >= ylo && y <= yhi {
                            (x, y * 1e3)
                        } else {
                            (f64::NAN, f64::NAN)
                        }
                    })
                    .collect();
                for run in pts.split(|p| p.0.is_nan()) {
                    if run.len() > 1 {
                        plot.draw(&PathElement::new(run.to_vec(), BLACK.stroke_width(2)))?;
                    }
                }
            }
        }
        Ok(())
    }
}

impl Figure for GrainPanels {
    fn size(&self) -> (u32, u32) {
        (
            self.width,
            40 + self.panel_height() * self.panels.len().max(1) as u32,
        )
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let (top, body) = root.split_vertically(40);
        top.titled(&self.title, (FAMILY, 22))?;
        let (ylo, yhi) = self.y_range();
        let areas = body.split_evenly((self.panels.len().max(1), 1));
        for (area, panel) in areas.iter().zip(&self.panels) {
            let (w, _) = area.dim_in_pixel();
            let (main, bar) = area.split_horizontally(w.saturating_sub(BAR_WIDTH));
            let mut chart = ChartBuilder::on(&main)
                .caption(&panel.title, (FAMILY, 17))
                .margin(8)
                .x_label_area_size(40)
                .y_label_area_size(70)
                .build_cartesian_2d(self.window_m.0..self.window_m.1, ylo * 1e3..yhi * 1e3)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc("x (m)")
                .y_desc("height (mm)")
                .x_label_formatter(&|v| crate::chart::format_number(*v))
                .y_label_formatter(&|v| crate::chart::format_number(*v))
                .label_style((FAMILY, 14))
                .axis_desc_style((FAMILY, 15))
                .draw()?;
            let plot = chart.plotting_area();
            let (xr, _) = plot.get_pixel_range();
            let px_per_m =
                (xr.end - xr.start) as f64 / (self.window_m.1 - self.window_m.0).max(1e-300);
            let scale =
                Scale::of(panel.values.iter().copied()).unwrap_or(Scale { lo: 0.0, hi: 1.0 });
            for (i, d) in self.disks.iter().enumerate() {
                if d.x_m + d.radius_m < self.window_m.0 || d.x_m - d.radius_m > self.window_m.1 {
                    continue;
                }
                let v = panel.values[i];
                let colour = if panel.flagged.get(i).copied().unwrap_or(false) {
                    panel.flag_colour
                } else if v.is_finite() {
                    scale.colour(v)
                } else {
                    MISSING
                };
                let r_px = ((d.radius_m * px_per_m).round() as i32).max(1);
                plot.draw(&Circle::new((d.x_m, d.y_m * 1e3), r_px, colour.filled()))?;
            }
            self.draw_outlines(plot)?;
            let (_, bh) = bar.dim_in_pixel();
            let (bar_top, bar_key) = bar.split_vertically(bh.saturating_sub(24));
            draw_colour_bar_raw(
                &bar_top,
                (scale.lo, scale.hi),
                (34, 24),
                &panel.label,
                &viridis,
            )?;
            if panel.flagged.iter().any(|&f| f) {
                bar_key.draw(&Rectangle::new(
                    [(6, 2), (20, 16)],
                    panel.flag_colour.filled(),
                ))?;
                bar_key.draw(&Text::new(
                    panel.flag_label.clone(),
                    (24, 1),
                    (FAMILY, 13).into_font().color(&BLACK),
                ))?;
            }
        }
        Ok(())
    }
}
