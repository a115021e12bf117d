//! Fitting the force law to measurements of the force on the wheel.
//!
//! The model is linear in its coefficients, `F = delta rho v^2 z + mu rho
//! g z^2` (PRL 2007, Eq. 1, for a penetrating wheel), so the fit is a 2x2
//! least-squares problem. Residuals are relative, `(F_fit - F) / F`:
//! measurements at different speeds and depths span a decade of force and each
//! should count the same.
//!
//! The normal equations are solved with `nalgebra` (Cholesky of the
//! symmetric positive definite `X^T X`, whose inverse also gives the
//! standard errors); a matrix that is not positive definite, or whose
//! condition number is beyond what the data can resolve, is refused.

use nalgebra::{DMatrix, DVector};

use crate::ReducedError;

/// Least squares through the normal equations: the coefficients and the
/// inverse of `X^T X` (for standard errors), or `None` when `X^T X` is
/// singular to rounding: its smallest eigenvalue below `1e-12` of its
/// largest once its columns are scaled to unit diagonal (so the test of
/// rank does not depend on the columns' units).
fn least_squares<const P: usize>(rows: &[([f64; P], f64)]) -> Option<(DVector<f64>, DMatrix<f64>)> {
    let x = DMatrix::from_fn(rows.len(), P, |i, j| rows[i].0[j]);
    let y = DVector::from_iterator(rows.len(), rows.iter().map(|r| r.1));
    let xtx = x.transpose() * &x;
    let xty = x.transpose() * y;
    let d = DVector::from_iterator(P, xtx.diagonal().iter().map(|v| 1.0 / v.sqrt()));
    if d.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
        return None;
    }
    let scale = DMatrix::from_diagonal(&d);
    let eig = (&scale * &xtx * &scale).symmetric_eigenvalues();
    let (lo, hi) = eig
        .iter()
        .fold((f64::INFINITY, 0.0_f64), |(a, b), &e| (a.min(e), b.max(e)));
    if !(lo.is_finite() && lo > 1e-12 * hi) {
        return None;
    }
    let chol = xtx.cholesky()?;
    Some((chol.solve(&xty), chol.inverse()))
}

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
    let Some((c, inv)) = least_squares(&rows) else {
        return Err(ReducedError::Fit(
            "the samples cannot tell the dynamic and plastic terms apart (all at one z g / v^2)"
                .into(),
        ));
    };
    let (dynamic, plastic) = (c[0], c[1]);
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
        dynamic_stderr: (sigma2 * inv[(0, 0)]).sqrt(),
        plastic_stderr: (sigma2 * inv[(1, 1)]).sqrt(),
        rms_relative_residual: (ss / rows.len() as f64).sqrt(),
        relative_residuals,
    })
}

/// Root mean square of the relative residuals of a fit grouped by the
/// samples' speed and by their depth, so a law that fits one end of the
/// grid and not the other shows where. Each list is `(value, rms, count)`
/// in increasing order of the value; samples whose residual is not finite
/// (left out of the fit) are not counted.
#[derive(Debug, Clone, PartialEq)]
pub struct ResidualsBy {
    pub speed_m_s: Vec<(f64, f64, usize)>,
    pub depth_m: Vec<(f64, f64, usize)>,
}

/// [`ResidualsBy`] for `samples` and their residuals in the same order
/// (e.g. [`ForceFit::relative_residuals`]).
pub fn residuals_by_speed_and_depth(samples: &[ForceSample], residuals: &[f64]) -> ResidualsBy {
    let group = |key: &dyn Fn(&ForceSample) -> f64| {
        let mut out: Vec<(f64, f64, usize)> = Vec::new();
        for (s, r) in samples.iter().zip(residuals) {
            if !r.is_finite() {
                continue;
            }
            let k = key(s);
            match out.iter_mut().find(|(v, _, _)| *v == k) {
                Some(g) => {
                    g.1 += r * r;
                    g.2 += 1;
                }
                None => out.push((k, r * r, 1)),
            }
        }
        for g in &mut out {
            g.1 = (g.1 / g.2 as f64).sqrt();
        }
        out.sort_by(|a, b| a.0.total_cmp(&b.0));
        out
    };
    ResidualsBy {
        speed_m_s: group(&|s| s.speed_m_s),
        depth_m: group(&|s| s.z_m),
    }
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
    let Some((c, inv)) = least_squares(&rows) else {
        return Err(ReducedError::PowerLaw(
            "the samples cannot separate the speed and depth exponents (one speed, one depth, or both varying together)"
                .into(),
        ));
    };
    let ss: f64 = rows
        .iter()
        .map(|(x, y)| (c[0] * x[0] + c[1] * x[1] + c[2] * x[2] - y).powi(2))
        .sum();
    let sigma2 = ss / (rows.len() - 3) as f64;
    Ok(PowerLawFit {
        log_prefactor: c[0],
        speed_exponent: c[1],
        depth_exponent: c[2],
        speed_exponent_stderr: (sigma2 * inv[(1, 1)]).sqrt(),
        depth_exponent_stderr: (sigma2 * inv[(2, 2)]).sqrt(),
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

    /// A law that is right at one speed and 10 % off at another shows it
    /// in the rms by speed, and equally at every depth.
    #[test]
    fn residuals_are_grouped_by_speed_and_depth() {
        let samples = synthetic(0.7, 12.0, 0.0);
        let residuals: Vec<f64> = samples
            .iter()
            .map(|s| if s.speed_m_s == 3.0 { 0.1 } else { 0.0 })
            .collect();
        let by = residuals_by_speed_and_depth(&samples, &residuals);
        assert_eq!(by.speed_m_s.len(), 4);
        assert_eq!(by.speed_m_s[0], (0.5, 0.0, 4));
        assert_eq!(by.speed_m_s[3], (3.0, 0.1, 4));
        assert_eq!(by.depth_m.len(), 4);
        for (_, rms, count) in &by.depth_m {
            assert!((rms - 0.05).abs() < 1e-12, "{rms}");
            assert_eq!(*count, 4);
        }
        // The fit's own residuals, grouped: zero everywhere on exact data.
        let fit = fit_force_law(&samples).unwrap();
        let by = residuals_by_speed_and_depth(&samples, &fit.relative_residuals);
        assert!(by.speed_m_s.iter().all(|g| g.1 < 1e-9), "{by:?}");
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
