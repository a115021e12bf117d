//! Across sessions: the bifurcation diagram (saturated amplitude against
//! speed), the critical speed, and the scaling variables of the paper.
//!
//! **Critical speed.** Near a supercritical pitchfork the saturated
//! amplitude obeys `A^2 = a (v - v_c)` above `v_c` and `A = 0` below; the
//! measured amplitude below onset is the noise floor, so the model fitted
//! to `y = A^2` is the hinge `y = b + a max(0, v - v_c)`. For a trial `v_c`
//! the model is linear in `(b, a)`; the sum of squares is minimised over
//! `v_c` by a grid over the measured speeds then golden-section refinement.
//! The uncertainty is the Gauss-Newton (least-squares) covariance
//! `s^2 (J^T J)^{-1}` of `(b, a, v_c)` with `s^2 = SSE / (n - 3)`, i.e. a
//! one-sigma error assuming independent, equal-variance residuals in `A^2`.
//! At least one point below and two above the fitted `v_c` are required.
//! (A subcritical, hysteretic onset would violate the model; the residual
//! RMS is reported to spot that.)

/// Fitted critical speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CriticalSpeed {
    /// Critical speed, m/s.
    pub v_c_m_s: f64,
    /// One-sigma uncertainty of `v_c`, m/s.
    pub uncertainty_m_s: f64,
    /// Slope `a` of `A^2` against speed above onset, m^2 per (m/s).
    pub slope_m2_per_m_s: f64,
    /// Baseline `b` of `A^2` below onset (noise floor squared), m^2.
    pub baseline_m2: f64,
    /// RMS residual of `A^2`, m^2.
    pub residual_rms_m2: f64,
}

fn fit_fixed(points: &[(f64, f64)], vc: f64) -> Option<(f64, f64, f64)> {
    // y = b + a u, u = max(0, v - vc)
    let n = points.len() as f64;
    let (mut su, mut suu, mut sy, mut suy) = (0.0, 0.0, 0.0, 0.0);
    for &(v, y) in points {
        let u = (v - vc).max(0.0);
        su += u;
        suu += u * u;
        sy += y;
        suy += u * y;
    }
    let det = n * suu - su * su;
    if !(det.abs() > 1e-300) {
        return None;
    }
    let a = (n * suy - su * sy) / det;
    let b = (sy - a * su) / n;
    let sse: f64 = points
        .iter()
        .map(|&(v, y)| (y - b - a * (v - vc).max(0.0)).powi(2))
        .sum();
    Some((b, a, sse))
}

/// Fit the critical speed to `(speed_m_s, saturated_amplitude_m)` points
/// (amplitude as crest height or Fourier amplitude, consistently). Points
/// with non-finite values are ignored. `None` when the fit is undetermined.
pub fn fit_critical_speed(points: &[(f64, f64)]) -> Option<CriticalSpeed> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(v, a)| v.is_finite() && a.is_finite())
        .map(|&(v, a)| (v, a * a))
        .collect();
    if pts.len() < 4 {
        return None;
    }
    let mut speeds: Vec<f64> = pts.iter().map(|p| p.0).collect();
    speeds.sort_by(f64::total_cmp);
    let (vmin, vmax) = (speeds[0], speeds[speeds.len() - 1]);
    if !(vmax > vmin) {
        return None;
    }
    // v_c must leave >= 1 point below and >= 2 above.
    let lo = speeds[0];
    let hi = speeds[speeds.len() - 2];
    let sse_at = |vc: f64| fit_fixed(&pts, vc).map_or(f64::INFINITY, |f| f.2);
    let steps = 400;
    let mut best = (lo, f64::INFINITY);
    for s in 0..=steps {
        let vc = lo + (hi - lo) * s as f64 / steps as f64;
        let e = sse_at(vc);
        if e < best.1 {
            best = (vc, e);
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
    let vc = 0.5 * (a + b);
    let (base, slope, sse) = fit_fixed(&pts, vc)?;
    let below = pts.iter().filter(|p| p.0 < vc).count();
    let above = pts.iter().filter(|p| p.0 > vc).count();
    if below < 1 || above < 2 || !(slope > 0.0) {
        return None;
    }
    // Gauss-Newton covariance of (b, a, vc).
    let mut jtj = [[0.0f64; 3]; 3];
    for &(v, _) in &pts {
        let u = (v - vc).max(0.0);
        let j = [1.0, u, if v > vc { -slope } else { 0.0 }];
        for (row, jr) in jtj.iter_mut().zip(j) {
            for (cell, jc) in row.iter_mut().zip(j) {
                *cell += jr * jc;
            }
        }
    }
    let inv = invert3(&jtj)?;
    let dof = pts.len() as f64 - 3.0;
    let s2 = if dof > 0.0 { sse / dof } else { return None };
    let var_vc = s2 * inv[2][2];
    if !(var_vc >= 0.0) || !var_vc.is_finite() {
        return None;
    }
    Some(CriticalSpeed {
        v_c_m_s: vc,
        uncertainty_m_s: var_vc.sqrt(),
        slope_m2_per_m_s: slope,
        baseline_m2: base,
        residual_rms_m2: (sse / pts.len() as f64).sqrt(),
    })
}

fn invert3(m: &[[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    if !(det.abs() > 1e-300) || !det.is_finite() {
        return None;
    }
    let mut r = [[0.0; 3]; 3];
    for (i, row) in r.iter_mut().enumerate() {
        for (j, out) in row.iter_mut().enumerate() {
            let (a0, a1) = ((j + 1) % 3, (j + 2) % 3);
            let (b0, b1) = ((i + 1) % 3, (i + 2) % 3);
            *out = (m[a0][b0] * m[a1][b1] - m[a0][b1] * m[a1][b0]) / det;
        }
    }
    Some(r)
}

/// Froude number of the paper, `Fr = (v^2 / g) sqrt(rho / m)`, with `rho`
/// the 2D bed density (3D density times wheel width, kg/m) and `m` the wheel
/// mass (kg). `None` for non-positive `g`, `rho` or `m`.
pub fn froude_number(
    speed_m_s: f64,
    g_m_s2: f64,
    rho_kg_per_m: f64,
    wheel_mass_kg: f64,
) -> Option<f64> {
    if !(g_m_s2 > 0.0 && rho_kg_per_m > 0.0 && wheel_mass_kg > 0.0 && speed_m_s.is_finite()) {
        return None;
    }
    let f = speed_m_s * speed_m_s / g_m_s2 * (rho_kg_per_m / wheel_mass_kg).sqrt();
    f.is_finite().then_some(f)
}

/// Wavelength in units of the kinematic length `v^2 / g`; the paper's
/// collapse plots this against [`froude_number`]. `None` for zero speed.
pub fn scaled_wavelength(wavelength_m: f64, speed_m_s: f64, g_m_s2: f64) -> Option<f64> {
    let l = speed_m_s * speed_m_s / g_m_s2;
    let s = wavelength_m / l;
    (l > 0.0 && s.is_finite()).then_some(s)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    #[allow(clippy::needless_range_loop)]
    fn invert3_identity_and_known() {
        let m = [[2.0, 1.0, 0.0], [1.0, 3.0, 1.0], [0.0, 1.0, 4.0]];
        let i = invert3(&m).unwrap();
        for r in 0..3 {
            for c in 0..3 {
                let p: f64 = (0..3).map(|k| m[r][k] * i[k][c]).sum();
                assert!((p - if r == c { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn exact_hinge_recovered() {
        let pts: Vec<(f64, f64)> = (0..16)
            .map(|i| {
                let v = 1.0 + 0.1 * i as f64;
                (v, (1e-4 * (v - 1.47).max(0.0) + 1e-8).sqrt())
            })
            .collect();
        let f = fit_critical_speed(&pts).unwrap();
        assert!((f.v_c_m_s - 1.47).abs() < 1e-4, "{f:?}");
        assert!(fit_critical_speed(&pts[..3]).is_none());
    }

    #[test]
    fn froude_and_scaling() {
        // v = 2 m/s, g = 9.81: L = 0.4077 m; rho/m = 4 -> Fr = 2 L.
        let fr = froude_number(2.0, 9.81, 4.0, 1.0).unwrap();
        assert!((fr - 2.0 * 4.0 / 9.81).abs() < 1e-12);
        assert!((scaled_wavelength(4.0 / 9.81, 2.0, 9.81).unwrap() - 1.0).abs() < 1e-12);
        assert!(froude_number(2.0, 9.81, 0.0, 1.0).is_none());
        assert!(scaled_wavelength(0.1, 0.0, 9.81).is_none());
    }
}
