//! Internal structure of a bed: the radical (Laguerre, power) tessellation
//! of poly-disperse disks in a box periodic in x, and from it each grain's
//! cell area and local packing fraction.
//!
//! The power distance of a point `p` to disk `i` is `|p - c_i|^2 - r_i^2`;
//! grain `i`'s cell is the set of points closer to it than to any other
//! disk in that sense. Unlike the plain Voronoi diagram, the boundary
//! between a big and a small grain passes closer to the small one (through
//! their contact point when they touch), so cells follow grain sizes and
//! the cells of touching disks never cut a disk.
//!
//! Each cell is computed on its own: a bounding polygon (one period wide,
//! centred on the grain; from the floor, or below the lowest grain, up to
//! the ceiling, or above the highest grain) clipped by the power bisector
//! of every neighbour within a cutoff, found in a cell list with periodic
//! images. The cutoff grows until no grain beyond it could cut the cell
//! (a bisector lies at least `(d^2 - r_max^2) / 2d` from the grain), so
//! the result does not depend on it.
//!
//! A cell that reaches the artificial top boundary is `open`: a surface
//! grain with nothing above it, whose cell is unbounded and whose packing
//! fraction means nothing. (So is a cell reaching the artificial bottom
//! when there is no floor.)

/// Where the box ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Period in x, metres.
    pub periodic_length_m: f64,
    /// A floor that closes the cells below (the DEM's flat wall); `None`:
    /// cells reaching below the lowest grain are open.
    pub floor_y_m: Option<f64>,
    /// A ceiling that closes the cells above; `None`: cells reaching above
    /// the highest grain are open (the surface).
    pub ceiling_y_m: Option<f64>,
}

/// One grain's cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cell {
    /// Area of the power cell, m^2 (for an open cell, cut at the box's
    /// artificial boundary).
    pub area_m2: f64,
    /// Disk area over cell area (NaN for an empty cell).
    pub packing_fraction: f64,
    /// The cell reaches an artificial boundary: a surface grain.
    pub open: bool,
}

/// What is wrong with the input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StructureError {
    /// The x, y and radius slices are not parallel.
    #[error("the coordinate slices differ in length (x {x}, y {y}, radius {r})")]
    Lengths {
        /// Length of the x slice.
        x: usize,
        /// Length of the y slice.
        y: usize,
        /// Length of the radius slice.
        r: usize,
    },
    /// A coordinate is not finite or a radius not positive.
    #[error("grain {index}: {what} is {value}, not a finite {bound} number")]
    BadValue {
        /// Index of the grain in the input.
        index: usize,
        /// Which value (`x`, `y` or `radius`).
        what: &'static str,
        /// The value found.
        value: f64,
        /// What it should be.
        bound: &'static str,
    },
    /// The period is not a positive finite length.
    #[error("the period {0} m is not positive")]
    BadPeriod(f64),
}

/// The radical tessellation of disks at `(x_m, y_m)` with radii
/// `radius_m` (parallel slices) in `bounds`; one cell per grain, same
/// order.
pub fn radical_cells(
    x_m: &[f64],
    y_m: &[f64],
    radius_m: &[f64],
    bounds: &Bounds,
) -> Result<Vec<Cell>, StructureError> {
    let n = x_m.len();
    if y_m.len() != n || radius_m.len() != n {
        return Err(StructureError::Lengths {
            x: n,
            y: y_m.len(),
            r: radius_m.len(),
        });
    }
    let l = bounds.periodic_length_m;
    if !(l > 0.0 && l.is_finite()) {
        return Err(StructureError::BadPeriod(l));
    }
    for i in 0..n {
        for (what, v, bound) in [
            ("x", x_m[i], "finite"),
            ("y", y_m[i], "finite"),
            ("radius", radius_m[i], "positive"),
        ] {
            let good = v.is_finite() && (what != "radius" || v > 0.0);
            if !good {
                return Err(StructureError::BadValue {
                    index: i,
                    what,
                    value: v,
                    bound,
                });
            }
        }
    }
    if n == 0 {
        return Ok(Vec::new());
    }
    let r_max = radius_m.iter().copied().fold(0.0, f64::max);
    let (y_lo, y_hi) = y_m
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &y| {
            (a.min(y), b.max(y))
        });
    let margin = 2.0 * r_max;
    let bottom = bounds.floor_y_m.unwrap_or(y_lo - margin);
    let top = bounds.ceiling_y_m.unwrap_or(y_hi + margin);
    let x: Vec<f64> = x_m.iter().map(|v| v.rem_euclid(l)).collect();

    // Cell list: square bins about two mean diameters wide.
    let mean_r = radius_m.iter().sum::<f64>() / n as f64;
    let grid = Grid::new(&x, y_m, l, (4.0 * mean_r).max(l / 4096.0));
    let mut out = Vec::with_capacity(n);
    let mut near = Vec::new();
    for i in 0..n {
        let (xi, yi, ri) = (x[i], y_m[i], radius_m[i]);
        let mut cutoff = 4.0 * (mean_r + r_max);
        loop {
            let mut poly = vec![
                (xi - 0.5 * l, bottom),
                (xi + 0.5 * l, bottom),
                (xi + 0.5 * l, top),
                (xi - 0.5 * l, top),
            ];
            near.clear();
            grid.neighbours(xi, yi, cutoff, &mut near);
            for &(j, dx, dy) in &near {
                if j == i && dx == 0.0 && dy == 0.0 {
                    continue;
                }
                // |p - ci|^2 - ri^2 <= |p - cj|^2 - rj^2, with p relative
                // to ci:  2 p.d <= |d|^2 + ri^2 - rj^2.
                let rj = radius_m[j];
                let b = dx * dx + dy * dy + ri * ri - rj * rj;
                poly = clip(&poly, 2.0 * dx, 2.0 * dy, b, (xi, yi));
                if poly.is_empty() {
                    break;
                }
            }
            // Farthest vertex: no grain beyond 2R + r_max can cut the cell.
            let reach = poly
                .iter()
                .map(|p| ((p.0 - xi).powi(2) + (p.1 - yi).powi(2)).sqrt())
                .fold(0.0, f64::max);
            let needed = 2.0 * reach + r_max;
            if poly.is_empty() || needed <= cutoff || cutoff >= 2.0 * l + (top - bottom) {
                let area = polygon_area(&poly);
                let eps = 1e-9 * (l + (top - bottom));
                let touches = |edge: f64, axis_y: bool| {
                    poly.iter()
                        .any(|p| ((if axis_y { p.1 } else { p.0 }) - edge).abs() <= eps)
                };
                let open = (bounds.ceiling_y_m.is_none() && touches(top, true))
                    || (bounds.floor_y_m.is_none() && touches(bottom, true));
                let disk = std::f64::consts::PI * ri * ri;
                out.push(Cell {
                    area_m2: area,
                    packing_fraction: if area > 0.0 { disk / area } else { f64::NAN },
                    open,
                });
                break;
            }
            cutoff = needed.max(2.0 * cutoff);
        }
    }
    Ok(out)
}

/// Keeps the part of the convex polygon where `a.(p - c) <= b` (`c` the
/// grain's centre), Sutherland-Hodgman style.
fn clip(poly: &[(f64, f64)], ax: f64, ay: f64, b: f64, c: (f64, f64)) -> Vec<(f64, f64)> {
    let side = |p: &(f64, f64)| ax * (p.0 - c.0) + ay * (p.1 - c.1) - b;
    let mut out = Vec::with_capacity(poly.len() + 1);
    for k in 0..poly.len() {
        let (p, q) = (poly[k], poly[(k + 1) % poly.len()]);
        let (sp, sq) = (side(&p), side(&q));
        if sp <= 0.0 {
            out.push(p);
        }
        if (sp < 0.0 && sq > 0.0) || (sp > 0.0 && sq < 0.0) {
            let t = sp / (sp - sq);
            out.push((p.0 + t * (q.0 - p.0), p.1 + t * (q.1 - p.1)));
        }
    }
    out
}

/// Shoelace formula.
fn polygon_area(poly: &[(f64, f64)]) -> f64 {
    let n = poly.len();
    if n < 3 {
        return 0.0;
    }
    let twice: f64 = (0..n)
        .map(|k| {
            let (p, q) = (poly[k], poly[(k + 1) % n]);
            p.0 * q.1 - q.0 * p.1
        })
        .sum();
    0.5 * twice.abs()
}

/// Square bins over the grains, periodic in x.
struct Grid {
    size: f64,
    nx: usize,
    ny: usize,
    y0: f64,
    period: f64,
    bins: Vec<Vec<usize>>,
    x: Vec<f64>,
    y: Vec<f64>,
}

impl Grid {
    fn new(x: &[f64], y: &[f64], period: f64, size: f64) -> Grid {
        let nx = ((period / size).floor() as usize).max(1);
        let size_x = period / nx as f64;
        let y0 = y.iter().copied().fold(f64::INFINITY, f64::min);
        let y1 = y.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let ny = (((y1 - y0) / size_x).floor() as usize + 1).max(1);
        let mut bins = vec![Vec::new(); nx * ny];
        for (i, (&xi, &yi)) in x.iter().zip(y).enumerate() {
            let (bx, by) = Self::bin(xi, yi, size_x, nx, ny, y0);
            bins[by * nx + bx].push(i);
        }
        Grid {
            size: size_x,
            nx,
            ny,
            y0,
            period,
            bins,
            x: x.to_vec(),
            y: y.to_vec(),
        }
    }

    fn bin(x: f64, y: f64, size: f64, nx: usize, ny: usize, y0: f64) -> (usize, usize) {
        let bx = ((x / size).floor() as usize).min(nx - 1);
        let by = (((y - y0) / size).floor().max(0.0) as usize).min(ny - 1);
        (bx, by)
    }

    /// Every grain (with the offset of its nearest periodic image, and the
    /// farther images too when the cutoff exceeds half the period) within
    /// `cutoff` of `(x, y)`.
    fn neighbours(&self, x: f64, y: f64, cutoff: f64, out: &mut Vec<(usize, f64, f64)>) {
        let reach = (cutoff / self.size).ceil() as i64;
        let (bx, by) = Self::bin(x, y, self.size, self.nx, self.ny, self.y0);
        let (by_lo, by_hi) = (
            (by as i64 - reach).max(0) as usize,
            ((by as i64 + reach) as usize).min(self.ny - 1),
        );
        // Every x bin once when the reach covers the period.
        let xs: Vec<usize> = if 2 * reach + 1 >= self.nx as i64 {
            (0..self.nx).collect()
        } else {
            (-reach..=reach)
                .map(|d| (bx as i64 + d).rem_euclid(self.nx as i64) as usize)
                .collect()
        };
        let images = (cutoff / self.period).ceil() as i64;
        let c2 = cutoff * cutoff;
        for yb in by_lo..=by_hi {
            for &xb in &xs {
                for &j in &self.bins[yb * self.nx + xb] {
                    let dy = self.y[j] - y;
                    let base = self.x[j] - x;
                    let base = base - self.period * (base / self.period).round();
                    for k in -images..=images {
                        let dx = base + k as f64 * self.period;
                        if dx * dx + dy * dy <= c2 {
                            out.push((j, dx, dy));
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn lattice(
        rows: usize,
        cols: usize,
        r: f64,
        hex: bool,
    ) -> (Vec<f64>, Vec<f64>, Vec<f64>, Bounds) {
        let (dx, dy) = if hex {
            (2.0 * r, 3f64.sqrt() * r)
        } else {
            (2.0 * r, 2.0 * r)
        };
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for row in 0..rows {
            for col in 0..cols {
                let shift = if hex && row % 2 == 1 { r } else { 0.0 };
                x.push(col as f64 * dx + shift);
                y.push(r + row as f64 * dy);
            }
        }
        let n = x.len();
        (
            x,
            y,
            vec![r; n],
            Bounds {
                periodic_length_m: cols as f64 * dx,
                floor_y_m: Some(0.0),
                ceiling_y_m: None,
            },
        )
    }

    #[test]
    fn hexagonal_lattice_packs_at_pi_over_2_sqrt_3() {
        let (x, y, r, b) = lattice(8, 10, 0.004, true);
        let cells = radical_cells(&x, &y, &r, &b).unwrap();
        let want = PI / (2.0 * 3f64.sqrt());
        for (i, c) in cells.iter().enumerate() {
            let row = i / 10;
            if (1..=6).contains(&row) {
                assert!(!c.open, "interior cell {i} open");
                assert!(
                    (c.packing_fraction - want).abs() < 1e-9,
                    "cell {i}: {} vs {want}",
                    c.packing_fraction
                );
            }
            if row == 7 {
                assert!(c.open, "surface cell {i} closed");
            }
        }
    }

    #[test]
    fn square_lattice_packs_at_pi_over_4() {
        let (x, y, r, b) = lattice(5, 6, 0.5, false);
        let cells = radical_cells(&x, &y, &r, &b).unwrap();
        for (i, c) in cells.iter().enumerate().filter(|(i, _)| i / 6 < 4) {
            assert!((c.packing_fraction - PI / 4.0).abs() < 1e-12, "{i}: {c:?}");
            assert!((c.area_m2 - 1.0).abs() < 1e-12);
        }
        // The top row reaches the open surface.
        assert!(cells[24..].iter().all(|c| c.open));
    }

    #[test]
    fn closed_periodic_cells_tile_the_box() {
        // Random poly-disperse disks between a floor and a ceiling: the
        // cells partition the box exactly.
        let (l, h) = (0.3, 0.1);
        let mut s = 12345u64;
        let mut rand = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let n = 300;
        let x: Vec<f64> = (0..n).map(|_| rand() * l).collect();
        let y: Vec<f64> = (0..n).map(|_| rand() * h).collect();
        let r: Vec<f64> = (0..n).map(|_| 0.002 + 0.003 * rand()).collect();
        let b = Bounds {
            periodic_length_m: l,
            floor_y_m: Some(0.0),
            ceiling_y_m: Some(h),
        };
        let cells = radical_cells(&x, &y, &r, &b).unwrap();
        let total: f64 = cells.iter().map(|c| c.area_m2).sum();
        assert!((total - l * h).abs() < 1e-12, "{total} vs {}", l * h);
        assert!(cells.iter().all(|c| !c.open));
    }

    #[test]
    fn unequal_disks_split_at_their_radical_lines() {
        // Disks at x = 0.25 (r 0.1) and 0.75 (r 0.2), period 1: the radical
        // line lies (d^2 + r1^2 - r2^2) / 2d = 0.22 from the first centre,
        // at 0.47, and across the wrap 0.28 from the second, at 0.03.
        let b = Bounds {
            periodic_length_m: 1.0,
            floor_y_m: Some(0.0),
            ceiling_y_m: Some(1.0),
        };
        let cells = radical_cells(&[0.25, 0.75], &[0.5, 0.5], &[0.1, 0.2], &b).unwrap();
        assert!((cells[0].area_m2 - 0.44).abs() < 1e-12, "{cells:?}");
        assert!((cells[1].area_m2 - 0.56).abs() < 1e-12, "{cells:?}");
        assert!((cells[0].packing_fraction - PI * 0.01 / 0.44).abs() < 1e-12);
        // Plain Voronoi would give equal halves: the big disk's cell is
        // larger.
        assert!(cells[1].area_m2 > cells[0].area_m2);
    }

    #[test]
    fn bad_input_is_named() {
        let b = Bounds {
            periodic_length_m: 1.0,
            floor_y_m: None,
            ceiling_y_m: None,
        };
        let e = radical_cells(&[0.1, 0.2], &[0.0, 0.0], &[0.1, -1.0], &b).unwrap_err();
        assert!(e.to_string().contains("grain 1: radius"), "{e}");
        assert!(radical_cells(&[0.1], &[0.0, 0.0], &[0.1], &b).is_err());
        let b0 = Bounds {
            periodic_length_m: 0.0,
            ..b
        };
        assert!(radical_cells(&[0.1], &[0.0], &[0.1], &b0).is_err());
    }
}
