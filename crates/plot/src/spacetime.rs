//! Fig. 3: a space-time diagram, position along the track against
//! rotation, coloured by bed height or wheel height on the viridis map,
//! with a labelled colour bar.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::colormap::{Scale, viridis};
use crate::font::FAMILY;
use crate::{Error, Figure, Result};

/// One rotation's samples: positions (need not be even or shared between
/// rotations) and values in metres.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub rotation: u32,
    pub x_m: Vec<f64>,
    pub value_m: Vec<f64>,
}

/// The diagram. Each rotation's mean is subtracted, so a bed that settles
/// or a wheel arm that drifts does not wash out the ripples; the colour
/// range spans the 1st to 99th percentile of what remains (a few spikes do
/// not flatten the map).
#[derive(Debug, Clone, PartialEq)]
pub struct SpaceTime {
    pub title: String,
    /// Colour-bar label, e.g. "bed height about the rotation's mean (mm)".
    pub quantity: String,
    pub circumference_m: f64,
    pub rows: Vec<Row>,
    /// Columns the track is binned into (a cell is the mean of its
    /// samples); fewer keeps SVG output small.
    pub columns: usize,
    pub size: (u32, u32),
}

impl SpaceTime {
    pub fn new(
        title: impl Into<String>,
        quantity: impl Into<String>,
        circumference_m: f64,
        rows: Vec<Row>,
    ) -> Result<SpaceTime> {
        let title = title.into();
        let rows: Vec<Row> = rows
            .into_iter()
            .filter(|r| {
                r.x_m
                    .iter()
                    .zip(&r.value_m)
                    .any(|(x, v)| x.is_finite() && v.is_finite())
            })
            .collect();
        if rows.is_empty() {
            return Err(Error::NoData(format!("{title}: no rotation has samples")));
        }
        if !(circumference_m > 0.0 && circumference_m.is_finite()) {
            return Err(Error::NoData(format!(
                "{title}: the circumference {circumference_m} m is not positive"
            )));
        }
        Ok(SpaceTime {
            title,
            quantity: quantity.into(),
            circumference_m,
            rows,
            columns: 300,
            size: (1000, 650),
        })
    }

    /// Mean-removed binned values, one vector of `columns` cells per row
    /// (NaN where a cell has no sample).
    pub fn cells(&self) -> Vec<Vec<f64>> {
        let n = self.columns.max(1);
        self.rows
            .iter()
            .map(|r| {
                let mut sum = vec![0.0; n];
                let mut count = vec![0u32; n];
                for (&x, &v) in r.x_m.iter().zip(&r.value_m) {
                    if !(x.is_finite() && v.is_finite()) {
                        continue;
                    }
                    let f = (x / self.circumference_m).rem_euclid(1.0);
                    let j = ((f * n as f64) as usize).min(n - 1);
                    sum[j] += v;
                    count[j] += 1;
                }
                let cells: Vec<f64> = sum
                    .iter()
                    .zip(&count)
                    .map(|(&s, &c)| if c > 0 { s / c as f64 } else { f64::NAN })
                    .collect();
                // A cell between samples (coarse sampling) takes its
                // nearest neighbour within two cells.
                let cells: Vec<f64> = (0..n)
                    .map(|j| {
                        if cells[j].is_finite() {
                            return cells[j];
                        }
                        (1..=2)
                            .flat_map(|d| [(j + n - d) % n, (j + d) % n])
                            .map(|k| cells[k])
                            .find(|v| v.is_finite())
                            .unwrap_or(f64::NAN)
                    })
                    .collect();
                let finite: Vec<f64> = cells.iter().copied().filter(|v| v.is_finite()).collect();
                let mean = finite.iter().sum::<f64>() / finite.len().max(1) as f64;
                cells.iter().map(|v| v - mean).collect()
            })
            .collect()
    }
}

/// The 1st and 99th percentiles of the finite values.
fn robust_scale(cells: &[Vec<f64>]) -> Option<Scale> {
    let mut v: Vec<f64> = cells
        .iter()
        .flatten()
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    Scale::of([at(0.01), at(0.99)])
}

impl Figure for SpaceTime {
    fn size(&self) -> (u32, u32) {
        self.size
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()> {
        let cells = self.cells();
        let scale = robust_scale(&cells).unwrap_or(Scale { lo: -1.0, hi: 1.0 });
        let (w, _) = root.dim_in_pixel();
        let (main, bar) = root.split_horizontally(w.saturating_sub(150));
        // Row edges halfway between successive rotation numbers, so sparse
        // rotations (an import of passes 5 and 80) still fill the plot.
        let rot: Vec<f64> = self.rows.iter().map(|r| r.rotation as f64).collect();
        let mut edges = Vec::with_capacity(rot.len() + 1);
        let first_gap = if rot.len() > 1 { rot[1] - rot[0] } else { 1.0 };
        edges.push(rot[0] - 0.5 * first_gap.clamp(0.5, 1.0));
        for p in rot.windows(2) {
            edges.push(0.5 * (p[0] + p[1]));
        }
        let last_gap = if rot.len() > 1 {
            rot[rot.len() - 1] - rot[rot.len() - 2]
        } else {
            1.0
        };
        edges.push(rot[rot.len() - 1] + 0.5 * last_gap.clamp(0.5, 1.0));
        let (y0, y1) = (edges[0], edges[edges.len() - 1]);
        let mut chart = ChartBuilder::on(&main)
            .caption(&self.title, (FAMILY, 20))
            .margin(12)
            .x_label_area_size(52)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..self.circumference_m, y0..y1)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("position along the track x (m)")
            .y_desc("rotation")
            .x_label_formatter(&|v| crate::chart::format_number(*v))
            .y_label_formatter(&|v| crate::chart::format_number(*v))
            .label_style((FAMILY, 15))
            .axis_desc_style((FAMILY, 17))
            .draw()?;
        let n = self.columns.max(1);
        let dx = self.circumference_m / n as f64;
        let area = chart.plotting_area();
        for (i, row) in cells.iter().enumerate() {
            let (ya, yb) = (edges[i], edges[i + 1]);
            // Runs of one colour become one rectangle (smaller SVG).
            let mut j = 0;
            while j < n {
                let c = row[j];
                let colour = if c.is_finite() {
                    scale.colour(c)
                } else {
                    RGBColor(255, 255, 255)
                };
                let mut k = j + 1;
                while k < n && {
                    let d = row[k];
                    (if d.is_finite() {
                        scale.colour(d)
                    } else {
                        RGBColor(255, 255, 255)
                    }) == colour
                } {
                    k += 1;
                }
                area.draw(&Rectangle::new(
                    [(j as f64 * dx, ya), (k as f64 * dx, yb)],
                    colour.filled(),
                ))?;
                j = k;
            }
        }
        draw_colour_bar(&bar, scale, &self.quantity)?;
        Ok(())
    }
}

/// A vertical colour bar with ticks in millimetres and its label.
pub(crate) fn draw_colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    scale: Scale,
    label: &str,
) -> Result<()> {
    let (lo, hi) = (scale.lo * 1e3, scale.hi * 1e3);
    draw_colour_bar_raw(area, (lo, hi), (46, 64), label, &viridis)
}

/// A vertical colour bar over `[lo, hi]` in display units, its ends
/// `margin_top` and `margin_bottom` pixels in from the area's (to line up
/// with the plot beside it), ticks and the label to its right.
pub(crate) fn draw_colour_bar_raw<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (lo, hi): (f64, f64),
    (margin_top, margin_bottom): (u32, u32),
    label: &str,
    colour: &dyn Fn(f64) -> RGBColor,
) -> Result<()> {
    let (w, h) = area.dim_in_pixel();
    let (x0, x1) = (8, 34);
    let (y0, y1) = (margin_top as i32, h as i32 - margin_bottom as i32);
    if y1 - y0 < 10 || hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
        return Ok(());
    }
    let steps = 128;
    let y_of = |v: f64| y1 - ((v - lo) / (hi - lo) * (y1 - y0) as f64).round() as i32;
    for i in 0..steps {
        let (a, b) = (y1 - (y1 - y0) * i / steps, y1 - (y1 - y0) * (i + 1) / steps);
        area.draw(&Rectangle::new(
            [(x0, b), (x1, a)],
            colour((i as f64 + 0.5) / steps as f64).filled(),
        ))?;
    }
    area.draw(&Rectangle::new([(x0, y0), (x1, y1)], BLACK.stroke_width(1)))?;
    let font = (FAMILY, 14).into_font().color(&BLACK);
    for t in nice_ticks(lo, hi) {
        let y = y_of(t);
        area.draw(&PathElement::new(vec![(x1, y), (x1 + 5, y)], BLACK))?;
        area.draw(&Text::new(
            crate::chart::format_number(t),
            (x1 + 8, y),
            font.clone().pos(Pos::new(HPos::Left, VPos::Center)),
        ))?;
    }
    area.draw(&Text::new(
        label.to_string(),
        (w as i32 - 24, (y0 + y1) / 2),
        (FAMILY, 15)
            .into_font()
            .transform(FontTransform::Rotate90)
            .color(&BLACK)
            .pos(Pos::new(HPos::Center, VPos::Center)),
    ))?;
    Ok(())
}

/// About five round tick values (1, 2 or 5 times a power of ten apart)
/// inside `[lo, hi]`.
pub(crate) fn nice_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = hi - lo;
    if !(span > 0.0 && span.is_finite()) {
        return Vec::new();
    }
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_bin_and_remove_each_rotations_mean() {
        let rows = vec![Row {
            rotation: 3,
            x_m: vec![0.05, 0.15, 0.55, 0.95],
            value_m: vec![1.0, 3.0, 5.0, 7.0],
        }];
        let mut st = SpaceTime::new("t", "q", 1.0, rows).expect("has data");
        st.columns = 2;
        let cells = st.cells();
        // Cells [0, 0.5) and [0.5, 1): means 2 and 6, about their mean 4.
        assert_eq!(cells, vec![vec![-2.0, 2.0]]);
    }

    #[test]
    fn colour_bar_ticks_are_round_and_inside() {
        let t = nice_ticks(-3.2, 5.1);
        assert_eq!(t, vec![-2.0, 0.0, 2.0, 4.0]);
        let t = nice_ticks(0.013, 0.021);
        assert!(
            t.len() >= 4 && t.iter().all(|v| (0.013..=0.021).contains(v)),
            "{t:?}"
        );
        assert!(nice_ticks(1.0, 1.0).is_empty());
    }

    #[test]
    fn no_samples_is_an_error() {
        let rows = vec![Row {
            rotation: 0,
            x_m: vec![],
            value_m: vec![],
        }];
        assert!(SpaceTime::new("t", "q", 1.0, rows).is_err());
    }
}
