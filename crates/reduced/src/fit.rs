//! Fitting the force law to measurements of the force on the wheel.
//!
//! The model is linear in its coefficients, `F = delta rho v^2 z + mu rho
//! g z^2` (PRL 2007, Eq. 1, for a penetrating wheel), so the fit is a 2x2
//! least-squares problem. Residuals are relative, `(F_fit - F) / F`:
//! measurements at different speeds and depths span a decade of force and each
//! should count the same.

use crate::ReducedError;

/// One measurement: the wheel at speed `speed_m_s` penetrating `z_m` into
/// a bed of 2D density `rho_kg_m2` carries `force_n`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceSample {
    pub z_m: f64,
    pub speed_m_s: f64,
    pub force_n: f64,
    pub rho_kg_m2: f64,
    pub gravity_m_s2: f64,
}

/// One equation of the fit in general form: `force_n = delta *
/// dynamic_n + mu * plastic_n`, where `dynamic_n` and `plastic_n` are the
/// two terms of the law with unit coefficients, possibly averaged over a
/// history of penetrations (`<rho v^2 z+>` and `<rho g z+^2 [dz/dt > 0]>`:
/// the mean force a wheel with that history gets from the law).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceRow {
    pub dynamic_n: f64,
    pub plastic_n: f64,
    pub force_n: f64,
}

impl From<&ForceSample> for ForceRow {
    fn from(s: &ForceSample) -> ForceRow {
        let z = s.z_m.max(0.0);
        ForceRow {
            dynamic_n: s.rho_kg_m2 * s.speed_m_s * s.speed_m_s * z,
            plastic_n: s.rho_kg_m2 * s.gravity_m_s2 * z * z,
            force_n: s.force_n,
        }
    }
}

/// The fitted coefficients and how well they fit.
#[derive(Debug, Clone, PartialEq)]
pub struct ForceFit {
    /// `delta`.
    pub dynamic: f64,
    /// `mu`.
    pub plastic: f64,
    /// Standard errors of the two (from the residual variance).
    pub dynamic_stderr: f64,
    pub plastic_stderr: f64,
    /// Root mean square of the relative residuals.
    pub rms_relative_residual: f64,
    /// Relative residual of each sample, in input order.
    pub relative_residuals: Vec<f64>,
}

/// Least-squares fit of `delta` and `mu`; needs at least three samples
/// with positive penetration and force, not all at one `z g / v^2`
/// (otherwise the two terms cannot be told apart).
pub fn fit_force_law(samples: &[ForceSample]) -> Result<ForceFit, ReducedError> {
    let rows: Vec<ForceRow> = samples.iter().map(ForceRow::from).collect();
    fit_force_rows(&rows)
}

/// The same fit on rows in general form ([`ForceRow`]); rows with a
/// non-positive force or no contact are left out of the fit (their
/// residual is still reported).
pub fn fit_force_rows(input: &[ForceRow]) -> Result<ForceFit, ReducedError> {
    let usable = |r: &ForceRow| {
        r.force_n > 0.0
            && r.force_n.is_finite()
            && r.dynamic_n.is_finite()
            && r.plastic_n.is_finite()
            && (r.dynamic_n > 0.0 || r.plastic_n > 0.0)
    };
    let used: Vec<&ForceRow> = input.iter().filter(|r| usable(r)).collect();
    if used.len() < 3 {
        return Err(ReducedError::Fit(format!(
            "{} usable samples (positive penetration and force); at least 3 needed",
            used.len()
        )));
    }
    // Relative residuals: divide each row by F.
    let rows: Vec<([f64; 2], f64)> = used
        .iter()
        .map(|r| ([r.dynamic_n / r.force_n, r.plastic_n / r.force_n], 1.0))
        .collect();
    let (mut s11, mut s12, mut s22, mut t1, mut t2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for ([a, b], y) in &rows {
        s11 += a * a;
        s12 += a * b;
        s22 += b * b;
        t1 += a * y;
        t2 += b * y;
    }
    let det = s11 * s22 - s12 * s12;
    if det.abs() <= 1e-12 * s11 * s22 || det.is_nan() {
        return Err(ReducedError::Fit(
            "the samples cannot tell the dynamic and plastic terms apart (all at one z g / v^2)"
                .into(),
        ));
    }
    let dynamic = (s22 * t1 - s12 * t2) / det;
    let plastic = (s11 * t2 - s12 * t1) / det;
    let relative_residuals = input
        .iter()
        .map(|r| (dynamic * r.dynamic_n + plastic * r.plastic_n - r.force_n) / r.force_n)
        .collect();
    let ss: f64 = rows
        .iter()
        .map(|([a, b], y)| (dynamic * a + plastic * b - y).powi(2))
        .sum();
    let dof = (rows.len() - 2).max(1) as f64;
    let sigma2 = ss / dof;
    Ok(ForceFit {
        dynamic,
        plastic,
        dynamic_stderr: (sigma2 * s22 / det).sqrt(),
        plastic_stderr: (sigma2 * s11 / det).sqrt(),
        rms_relative_residual: (ss / rows.len() as f64).sqrt(),
        relative_residuals,
    })
}

/// A power law through measurements, `F = A v^a z^b`, fitted by least
/// squares on `ln F` (so, like the force-law fit, every measurement counts
/// the same whatever its size). It says how the force grows with depth
/// without assuming Eq. 1's form: Eq. 1 wants `b` between 1 (the dynamic
/// term) and 2 (the plastic term).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PowerLawFit {
    /// `ln A`, with `F` in N, `v` in m/s and `z` in m.
    pub log_prefactor: f64,
    /// `a`: the exponent of the speed.
    pub speed_exponent: f64,
    /// `b`: the exponent of the depth.
    pub depth_exponent: f64,
    /// Standard errors of `a` and `b` (from the residual variance).
    pub speed_exponent_stderr: f64,
    pub depth_exponent_stderr: f64,
    /// Root mean square of the residuals of `ln F`.
    pub rms_log_residual: f64,
}

/// Fits `F = A v^a z^b` to the samples with positive force and depth;
/// needs at least four, at two speeds and two depths or more, and speeds
/// and depths that vary independently (a grid).
pub fn fit_power_law(samples: &[ForceSample]) -> Result<PowerLawFit, ReducedError> {
    let rows: Vec<([f64; 3], f64)> = samples
        .iter()
        .filter(|s| s.force_n > 0.0 && s.z_m > 0.0 && s.speed_m_s > 0.0 && s.force_n.is_finite())
        .map(|s| ([1.0, s.speed_m_s.ln(), s.z_m.ln()], s.force_n.ln()))
        .filter(|(x, y)| x.iter().all(|v| v.is_finite()) && y.is_finite())
        .collect();
    if rows.len() < 4 {
        return Err(ReducedError::PowerLaw(format!(
            "{} samples with positive force and depth; a power law in speed and depth needs at least 4",
            rows.len()
        )));
    }
    // Normal equations (X^T X) c = X^T y, solved through the inverse,
    // which also gives the standard errors.
    let mut xtx = [[0.0; 3]; 3];
    let mut xty = [0.0; 3];
    for (x, y) in &rows {
        for i in 0..3 {
            xty[i] += x[i] * y;
            for j in 0..3 {
                xtx[i][j] += x[i] * x[j];
            }
        }
    }
    let Some(inv) = invert3(&xtx) else {
        return Err(ReducedError::PowerLaw(
            "the samples cannot separate the speed and depth exponents (one speed, one depth, or both varying together)"
                .into(),
        ));
    };
    let c: Vec<f64> = (0..3)
        .map(|i| (0..3).map(|j| inv[i][j] * xty[j]).sum())
        .collect();
    let ss: f64 = rows
        .iter()
        .map(|(x, y)| (c[0] * x[0] + c[1] * x[1] + c[2] * x[2] - y).powi(2))
        .sum();
    let sigma2 = ss / (rows.len() - 3) as f64;
    Ok(PowerLawFit {
        log_prefactor: c[0],
        speed_exponent: c[1],
        depth_exponent: c[2],
        speed_exponent_stderr: (sigma2 * inv[1][1]).sqrt(),
        depth_exponent_stderr: (sigma2 * inv[2][2]).sqrt(),
        rms_log_residual: (ss / rows.len() as f64).sqrt(),
    })
}

/// Least-squares slope of `ln y` against `ln x` over the points with both
/// positive (`F ~ z^b` at one speed); `None` with fewer than two distinct
/// `x`.
pub fn log_log_slope(points: &[(f64, f64)]) -> Option<f64> {
    let logs: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0 && x.is_finite() && y.is_finite())
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    let n = logs.len() as f64;
    let mx = logs.iter().map(|p| p.0).sum::<f64>() / n;
    let my = logs.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = logs.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = logs.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    (logs.len() >= 2 && sxx > 1e-12).then(|| sxy / sxx)
}

/// Inverse of a symmetric 3x3 matrix by cofactors; `None` when it is
/// singular to rounding.
fn invert3(m: &[[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let cof = |i: usize, j: usize| {
        let (r0, r1) = ((i + 1) % 3, (i + 2) % 3);
        let (c0, c1) = ((j + 1) % 3, (j + 2) % 3);
        m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0]
    };
    let det: f64 = (0..3).map(|j| m[0][j] * cof(0, j)).sum();
    let scale: f64 = (0..3).map(|i| m[i][i]).product();
    if det.is_nan() || det.abs() <= 1e-10 * scale.abs() {
        return None;
    }
    let mut inv = [[0.0; 3]; 3];
    for (i, row) in inv.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            // Inverse = adjugate / det; the adjugate is the transposed
            // cofactor matrix.
            *v = cof(j, i) / det;
        }
    }
    Some(inv)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::rng::Pcg;

    fn synthetic(delta: f64, mu: f64, noise: f64) -> Vec<ForceSample> {
        let mut rng = Pcg::new(7);
        let mut out = Vec::new();
        for &v in &[0.5, 1.0, 2.0, 3.0] {
            for &z in &[0.002, 0.005, 0.01, 0.02] {
                let (rho, g) = (2.6, 9.81);
                let f = delta * rho * v * v * z + mu * rho * g * z * z;
                out.push(ForceSample {
                    z_m: z,
                    speed_m_s: v,
                    force_n: f * (1.0 + noise * rng.normal()),
                    rho_kg_m2: rho,
                    gravity_m_s2: g,
                });
            }
        }
        out
    }

    #[test]
    fn recovers_known_coefficients_exactly_without_noise() {
        let fit = fit_force_law(&synthetic(0.7, 12.0, 0.0)).unwrap();
        assert!((fit.dynamic - 0.7).abs() < 1e-9, "{fit:?}");
        assert!((fit.plastic - 12.0).abs() < 1e-7, "{fit:?}");
        assert!(fit.rms_relative_residual < 1e-9);
    }

    #[test]
    fn recovers_known_coefficients_within_their_errors_with_noise() {
        let fit = fit_force_law(&synthetic(0.7, 12.0, 0.02)).unwrap();
        assert!(
            (fit.dynamic - 0.7).abs() < 3.0 * fit.dynamic_stderr + 1e-3,
            "{fit:?}"
        );
        assert!(
            (fit.plastic - 12.0).abs() < 3.0 * fit.plastic_stderr + 1e-2,
            "{fit:?}"
        );
        assert!(fit.rms_relative_residual > 0.005 && fit.rms_relative_residual < 0.05);
    }

    #[test]
    fn degenerate_samples_are_refused() {
        let one = synthetic(0.7, 12.0, 0.0)[..2].to_vec();
        assert!(fit_force_law(&one).is_err());
        // All at one z g / v^2: both columns proportional.
        let same: Vec<ForceSample> = (1..5)
            .map(|k| {
                let v = k as f64;
                let z = 0.001 * v * v;
                ForceSample {
                    z_m: z,
                    speed_m_s: v,
                    force_n: v * v * z,
                    rho_kg_m2: 1.0,
                    gravity_m_s2: 9.81,
                }
            })
            .collect();
        assert!(fit_force_law(&same).is_err());
    }

    #[test]
    fn the_power_law_recovers_known_exponents_and_refuses_one_speed() {
        let samples: Vec<ForceSample> = [0.5, 1.0, 2.0, 3.0]
            .iter()
            .flat_map(|&v| {
                [0.002, 0.004, 0.016].map(|z: f64| ForceSample {
                    z_m: z,
                    speed_m_s: v,
                    force_n: 0.3 * v.powf(1.1) * z.powf(0.26),
                    rho_kg_m2: 2.6,
                    gravity_m_s2: 9.81,
                })
            })
            .collect();
        let p = fit_power_law(&samples).unwrap();
        assert!((p.speed_exponent - 1.1).abs() < 1e-9, "{p:?}");
        assert!((p.depth_exponent - 0.26).abs() < 1e-9, "{p:?}");
        assert!((p.log_prefactor - 0.3_f64.ln()).abs() < 1e-9, "{p:?}");
        assert!(p.rms_log_residual < 1e-9);
        // Eq. 1 itself: between the two terms' exponents, 1 and 2.
        let eq1 = fit_power_law(&synthetic(0.7, 12.0, 0.0)).unwrap();
        assert!(
            eq1.depth_exponent > 1.0 && eq1.depth_exponent < 2.0,
            "{eq1:?}"
        );
        let one_speed: Vec<ForceSample> = samples[..3].to_vec();
        assert!(fit_power_law(&one_speed).is_err());
        let at_one_speed: Vec<(f64, f64)> = one_speed.iter().map(|s| (s.z_m, s.force_n)).collect();
        let b = log_log_slope(&at_one_speed).unwrap();
        assert!((b - 0.26).abs() < 1e-9, "{b}");
        assert_eq!(log_log_slope(&at_one_speed[..1]), None);
    }
}
