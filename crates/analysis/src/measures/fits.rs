//! Least-squares fits: a straight line, a line through the origin, a
//! power law, and the hinge `y = b + a max(0, x - x_c)` whose corner is an
//! onset. Points are `(x, y)` pairs in whatever units the caller's names
//! say; pairs with a non-finite value are ignored. Every linear solve is a
//! QR factorisation (nalgebra), and every standard error is the naive
//! least-squares one, `s^2 (J^T J)^-1` with `s^2 = SSE / (n - p)`:
//! residuals taken as independent and of equal variance. Successive
//! passes of one run are not independent, so for a slope against pass it
//! is a lower bound.

use nalgebra::{DMatrix, DVector, Matrix3};

fn finite(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    points
        .iter()
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect()
}

/// Coefficients, sum of squared residuals and `(A^T A)^-1` of the least
/// squares `A c = y`; `None` when `A` has fewer rows than columns or is
/// rank deficient.
fn lstsq(a: DMatrix<f64>, y: &DVector<f64>) -> Option<(DVector<f64>, f64, DMatrix<f64>)> {
    let p = a.ncols();
    if a.nrows() < p || p == 0 {
        return None;
    }
    let qr = a.clone().qr();
    let r = qr.r();
    let scale = (0..p).map(|i| r[(i, i)].abs()).fold(0.0, f64::max);
    if !(scale > 0.0) || (0..p).any(|i| !(r[(i, i)].abs() > 1e-12 * scale)) {
        return None;
    }
    let qty = qr.q().transpose() * y;
    let c = r.solve_upper_triangular(&qty)?;
    let sse = (&a * &c - y).norm_squared();
    let r_inv = r.try_inverse()?;
    let cov = &r_inv * r_inv.transpose();
    (c.iter().all(|v| v.is_finite()) && sse.is_finite()).then_some((c, sse, cov))
}

/// A straight line fitted by least squares.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineFit {
    /// `y` at `x = 0`.
    pub intercept: f64,
    /// `dy/dx`.
    pub slope: f64,
    /// Naive standard error of the slope; `None` with two points.
    pub slope_standard_error: Option<f64>,
    /// RMS residual.
    pub residual_rms: f64,
}

/// The least-squares line `y = intercept + slope x`. `None` with fewer
/// than two points or when every `x` is the same.
pub fn fit_line(points: &[(f64, f64)]) -> Option<LineFit> {
    let pts = finite(points);
    let n = pts.len();
    if n < 2 {
        return None;
    }
    let a = DMatrix::from_fn(n, 2, |i, j| if j == 0 { 1.0 } else { pts[i].0 });
    let y = DVector::from_iterator(n, pts.iter().map(|p| p.1));
    let (c, sse, cov) = lstsq(a, &y)?;
    let se = (n > 2).then(|| (sse / (n - 2) as f64 * cov[(1, 1)]).sqrt());
    Some(LineFit {
        intercept: c[0],
        slope: c[1],
        slope_standard_error: se,
        residual_rms: (sse / n as f64).sqrt(),
    })
}

/// A line through the origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProportionalFit {
    /// `a` of `y = a x`: `sum x y / sum x^2`.
    pub slope: f64,
    /// `sqrt(mean((a x / y - 1)^2))`: how far the law is from each point,
    /// as a fraction of the point.
    pub relative_residual_rms: f64,
}

/// The least-squares `y = a x`, with its residuals relative to the data.
/// `None` without a point, when every `x` is 0 or when a `y` is 0 (its
/// relative residual is undefined).
pub fn fit_proportional(points: &[(f64, f64)]) -> Option<ProportionalFit> {
    let pts = finite(points);
    if pts.is_empty() || pts.iter().any(|p| p.1 == 0.0) {
        return None;
    }
    let n = pts.len();
    let a = DMatrix::from_fn(n, 1, |i, _| pts[i].0);
    let y = DVector::from_iterator(n, pts.iter().map(|p| p.1));
    let (c, _, _) = lstsq(a, &y)?;
    let slope = c[0];
    let rel = pts
        .iter()
        .map(|&(x, y)| (slope * x / y - 1.0).powi(2))
        .sum::<f64>()
        / n as f64;
    Some(ProportionalFit {
        slope,
        relative_residual_rms: rel.sqrt(),
    })
}

/// A power law `y = prefactor x^exponent`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PowerLawFit {
    /// `c` of `y = c x^q`.
    pub prefactor: f64,
    /// `q` of `y = c x^q`.
    pub exponent: f64,
    /// Naive standard error of the exponent (of the slope in log-log);
    /// `None` with two points.
    pub exponent_standard_error: Option<f64>,
    /// `sqrt(mean((c x^q / y - 1)^2))`.
    pub relative_residual_rms: f64,
}

/// The power law through the points, fitted as the least-squares line of
/// `ln y` on `ln x` (equal relative errors). `None` with fewer than two
/// points, a non-positive `x` or `y`, or every `x` the same.
pub fn fit_power_law(points: &[(f64, f64)]) -> Option<PowerLawFit> {
    let pts = finite(points);
    if pts.iter().any(|&(x, y)| !(x > 0.0 && y > 0.0)) {
        return None;
    }
    let logs: Vec<(f64, f64)> = pts.iter().map(|&(x, y)| (x.ln(), y.ln())).collect();
    let line = fit_line(&logs)?;
    let c = line.intercept.exp();
    let q = line.slope;
    let rel = pts
        .iter()
        .map(|&(x, y)| (c * x.powf(q) / y - 1.0).powi(2))
        .sum::<f64>()
        / pts.len() as f64;
    Some(PowerLawFit {
        prefactor: c,
        exponent: q,
        exponent_standard_error: line.slope_standard_error,
        relative_residual_rms: rel.sqrt(),
    })
}

/// The hinge `y = baseline + slope max(0, x - onset)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HingeFit {
    /// `x` of the corner.
    pub onset: f64,
    /// Naive (Gauss-Newton) one-sigma standard error of the onset.
    pub onset_standard_error: f64,
    /// `dy/dx` above the onset, positive.
    pub slope: f64,
    /// `y` below the onset.
    pub baseline: f64,
    /// RMS residual.
    pub residual_rms: f64,
}

/// `(baseline, slope, SSE)` of the hinge with its corner at `onset`
/// (linear in the other two).
fn hinge_at(pts: &[(f64, f64)], onset: f64) -> Option<(f64, f64, f64)> {
    let n = pts.len();
    let a = DMatrix::from_fn(n, 2, |i, j| {
        if j == 0 {
            1.0
        } else {
            (pts[i].0 - onset).max(0.0)
        }
    });
    let y = DVector::from_iterator(n, pts.iter().map(|p| p.1));
    let (c, sse, _) = lstsq(a, &y)?;
    Some((c[0], c[1], sse))
}

/// The least-squares hinge, the model of an onset: `y` flat at a floor
/// below `x_c`, rising linearly above (for a supercritical onset `y` is
/// the squared saturated amplitude and `x` the speed). For a trial onset
/// the model is linear in baseline and slope; the sum of squares is
/// minimised over the onset by a 400-step grid from the smallest `x` to
/// the second largest, then 60 golden-section steps within one grid step
/// of the best. The onset's standard error is the Gauss-Newton one of
/// `(baseline, slope, onset)`, `s^2 (J^T J)^-1` with `s^2 = SSE / (n -
/// 3)`. `None` with fewer than four points, a single `x`, fewer than one
/// point below and two above the onset, a slope that is not positive, or
/// a singular covariance.
pub fn fit_hinge(points: &[(f64, f64)]) -> Option<HingeFit> {
    let pts = finite(points);
    if pts.len() < 4 {
        return None;
    }
    let mut xs: Vec<f64> = pts.iter().map(|p| p.0).collect();
    xs.sort_by(f64::total_cmp);
    let (lo, hi) = (xs[0], xs[xs.len() - 2]);
    if !(xs[xs.len() - 1] > lo) {
        return None;
    }
    let sse_at = |x: f64| hinge_at(&pts, x).map_or(f64::INFINITY, |f| f.2);
    let steps = 400;
    let mut best = (lo, f64::INFINITY);
    for s in 0..=steps {
        let x = lo + (hi - lo) * s as f64 / steps as f64;
        let e = sse_at(x);
        if e < best.1 {
            best = (x, e);
        }
    }
    let h = (hi - lo) / steps as f64;
    let (mut a, mut b) = ((best.0 - h).max(lo), (best.0 + h).min(hi));
    let g = 0.618_033_988_749_895;
    for _ in 0..60 {
        let c = b - g * (b - a);
        let d = a + g * (b - a);
        if sse_at(c) < sse_at(d) { b = d } else { a = c }
    }
    let onset = 0.5 * (a + b);
    let (baseline, slope, sse) = hinge_at(&pts, onset)?;
    let below = pts.iter().filter(|p| p.0 < onset).count();
    let above = pts.iter().filter(|p| p.0 > onset).count();
    if below < 1 || above < 2 || !(slope > 0.0) {
        return None;
    }
    let mut jtj = Matrix3::<f64>::zeros();
    for &(x, _) in &pts {
        let u = (x - onset).max(0.0);
        let j = nalgebra::Vector3::new(1.0, u, if x > onset { -slope } else { 0.0 });
        jtj += j * j.transpose();
    }
    let inv = jtj.try_inverse()?;
    let dof = pts.len() as f64 - 3.0;
    let var = sse / dof * inv[(2, 2)];
    if !(dof > 0.0) || !(var >= 0.0) || !var.is_finite() {
        return None;
    }
    Some(HingeFit {
        onset,
        onset_standard_error: var.sqrt(),
        slope,
        baseline,
        residual_rms: (sse / pts.len() as f64).sqrt(),
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::synthetic::SplitMix64;

    #[test]
    fn line_with_its_standard_error() {
        // y = 2 - 0.5 x exactly, then with residuals +-e alternating: the
        // slope's standard error has a closed form.
        let exact: Vec<(f64, f64)> = (0..10).map(|i| (i as f64, 2.0 - 0.5 * i as f64)).collect();
        let f = fit_line(&exact).unwrap();
        assert!((f.slope + 0.5).abs() < 1e-12 && (f.intercept - 2.0).abs() < 1e-12);
        assert!(f.slope_standard_error.unwrap() < 1e-12);
        // residuals +-0.1 at x = -1, 0, 1 pattern (+, -2, +) have zero
        // mean and zero correlation with x: slope unchanged,
        // se = sqrt(SSE / (n - 2) / Sxx) = sqrt(0.06 / 1 / 2).
        let pts = [(-1.0, 0.1), (0.0, -0.2), (1.0, 0.1)];
        let f = fit_line(&pts).unwrap();
        assert!(f.slope.abs() < 1e-12, "{f:?}");
        assert!((f.slope_standard_error.unwrap() - 0.03f64.sqrt()).abs() < 1e-12);
        assert!(fit_line(&[(1.0, 1.0), (2.0, f64::NAN)]).is_none());
        assert!(fit_line(&[(1.0, 1.0), (1.0, 2.0), (1.0, 3.0)]).is_none());
        assert_eq!(fit_line(&exact[..2]).unwrap().slope_standard_error, None);
    }

    #[test]
    fn proportional_and_power_law() {
        // y = 1.6 x with +-5 % alternating: slope near 1.6, relative rms 5 %.
        let pts: Vec<(f64, f64)> = (1..=8)
            .map(|i| {
                let x = 0.1 * i as f64;
                (x, 1.6 * x * if i % 2 == 0 { 1.05 } else { 0.95 })
            })
            .collect();
        let f = fit_proportional(&pts).unwrap();
        let sxy: f64 = pts.iter().map(|p| p.0 * p.1).sum();
        let sxx: f64 = pts.iter().map(|p| p.0 * p.0).sum();
        assert!((f.slope - sxy / sxx).abs() < 1e-12);
        assert!((f.slope - 1.6).abs() < 0.05);
        assert!((f.relative_residual_rms - 0.05).abs() < 0.01, "{f:?}");
        assert!(fit_proportional(&[(1.0, 0.0)]).is_none());
        // An exact power law y = 0.35 x^2.
        let pts: Vec<(f64, f64)> = [1.25, 1.5, 2.0, 2.5, 3.0]
            .iter()
            .map(|&v| (v, 0.35 * v * v))
            .collect();
        let p = fit_power_law(&pts).unwrap();
        assert!((p.exponent - 2.0).abs() < 1e-12 && (p.prefactor - 0.35).abs() < 1e-12);
        assert!(p.relative_residual_rms < 1e-12);
        // A law with multiplicative noise: exponent within two of its errors.
        let mut rng = SplitMix64::new(4);
        let pts: Vec<(f64, f64)> = (1..=30)
            .map(|i| {
                let x = 0.5 + 0.1 * i as f64;
                (x, 2.0 * x.powf(-1.3) * (0.05 * rng.gaussian()).exp())
            })
            .collect();
        let p = fit_power_law(&pts).unwrap();
        let se = p.exponent_standard_error.unwrap();
        assert!(se > 0.0 && (p.exponent + 1.3).abs() < 2.5 * se, "{p:?}");
        assert!(fit_power_law(&[(1.0, 1.0), (-1.0, 2.0)]).is_none());
    }

    #[test]
    fn hinge_with_a_known_corner() {
        // Exact: the corner at 1.47.
        let pts: Vec<(f64, f64)> = (0..16)
            .map(|i| {
                let v = 1.0 + 0.1 * i as f64;
                (v, 1e-8 + 1e-4 * (v - 1.47).max(0.0))
            })
            .collect();
        let f = fit_hinge(&pts).unwrap();
        assert!((f.onset - 1.47).abs() < 1e-4, "{f:?}");
        assert!((f.slope - 1e-4).abs() < 1e-9 && (f.baseline - 1e-8).abs() < 1e-10);
        assert!(fit_hinge(&pts[..3]).is_none());
        // Noisy: over many draws the onset lies within two of its standard
        // errors in about 95 % of them (the Gauss-Newton error is
        // asymptotic, so 85-99 % is asked).
        let mut rng = SplitMix64::new(21);
        let mut inside = 0;
        let trials = 300;
        for _ in 0..trials {
            let pts: Vec<(f64, f64)> = (0..20)
                .map(|i| {
                    let v = 1.0 + 0.1 * i as f64;
                    (v, 0.2 + 1.0 * (v - 1.73).max(0.0) + 0.05 * rng.gaussian())
                })
                .collect();
            let f = fit_hinge(&pts).unwrap();
            if (f.onset - 1.73).abs() < 2.0 * f.onset_standard_error {
                inside += 1;
            }
        }
        let frac = inside as f64 / trials as f64;
        assert!((0.85..=0.99).contains(&frac), "{frac}");
        // A falling line has no onset.
        let down: Vec<(f64, f64)> = (0..8).map(|i| (i as f64, 1.0 - 0.1 * i as f64)).collect();
        assert!(fit_hinge(&down).is_none());
    }
}
