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
//! RMS is reported to spot that.) The fit itself is the general
//! [`fit_hinge`].
//!
//! Two onsets that need no model of the curve: the last rising zero
//! crossing of the bed's rms growth per pass against speed
//! ([`rising_zero_crossing`]), and the bracket between the fastest run
//! that stays flat and the slowest that grows ([`onset_bracket`]).

use crate::measures::fits::fit_hinge;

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

/// Fit the critical speed to `(speed_m_s, saturated_amplitude_m)` points
/// (amplitude as crest height or Fourier amplitude, consistently): the
/// hinge [`fit_hinge`] on `(v, A^2)`. Points with non-finite values are
/// ignored. `None` when the fit is undetermined.
pub fn fit_critical_speed(points: &[(f64, f64)]) -> Option<CriticalSpeed> {
    let squared: Vec<(f64, f64)> = points.iter().map(|&(v, a)| (v, a * a)).collect();
    let f = fit_hinge(&squared)?;
    Some(CriticalSpeed {
        v_c_m_s: f.onset,
        uncertainty_m_s: f.onset_standard_error,
        slope_m2_per_m_s: f.slope,
        baseline_m2: f.baseline,
        residual_rms_m2: f.residual_rms,
    })
}

/// Where a quantity that grows with speed (the rms slope per pass, say)
/// last turns from non-positive to positive, from [`rising_zero_crossing`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RisingCrossing {
    /// The crossing, linearly interpolated between the two speeds.
    pub x: f64,
    /// The speed below it, where the quantity is `<= 0`.
    pub below_x: f64,
    /// The speed above it, where the quantity is `> 0`.
    pub above_x: f64,
}

/// Why [`rising_zero_crossing`] found no crossing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NoCrossing {
    /// No finite point.
    Empty,
    /// The quantity is `<= 0` at the highest speed `top_x`: no rise.
    NoRise {
        /// The highest speed.
        top_x: f64,
    },
    /// The quantity is `> 0` from the lowest speed `bottom_x` on: the
    /// crossing is below the range.
    BelowRange {
        /// The lowest speed.
        bottom_x: f64,
    },
}

/// The last rising zero crossing of `y(x)` interpolated linearly between
/// points sorted by `x` (one point a speed: average replicates first):
/// searched from the top down, so above it `y > 0` at every point. This
/// is an onset that needs no model of the curve's shape, only that the
/// bed roughens above it.
pub fn rising_zero_crossing(points: &[(f64, f64)]) -> Result<RisingCrossing, NoCrossing> {
    let mut pts: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (&(bottom_x, _), &(top_x, top_y)) = match (pts.first(), pts.last()) {
        (Some(a), Some(b)) => (a, b),
        _ => return Err(NoCrossing::Empty),
    };
    if !(top_y > 0.0) {
        return Err(NoCrossing::NoRise { top_x });
    }
    pts.windows(2)
        .rev()
        .find(|w| w[0].1 <= 0.0 && w[1].1 > 0.0)
        .map(|w| {
            let ((x0, y0), (x1, y1)) = (w[0], w[1]);
            RisingCrossing {
                x: x0 + (x1 - x0) * (0.0 - y0) / (y1 - y0),
                below_x: x0,
                above_x: x1,
            }
        })
        .ok_or(NoCrossing::BelowRange { bottom_x })
}

/// Why [`onset_bracket`] could not bracket the onset.
#[derive(Debug, Clone, PartialEq)]
pub enum NoBracket {
    /// No finite speed.
    Empty,
    /// No speed grows, up to `top_m_s`.
    NoneGrows {
        /// The highest speed.
        top_m_s: f64,
    },
    /// Every speed grows, from `bottom_m_s`.
    AllGrow {
        /// The lowest speed.
        bottom_m_s: f64,
    },
    /// A speed that stays flat is as fast as or faster than one that
    /// grows (a speed run twice counts as both when the runs disagree).
    NotMonotonic {
        /// The speeds that stay flat, increasing.
        flat_m_s: Vec<f64>,
        /// The speeds that grow, increasing.
        growing_m_s: Vec<f64>,
    },
}

/// The critical speed bracketed by runs that each either grow or stay
/// flat (`(speed_m_s, grows)`, for one seed and one wheel): between the
/// fastest flat speed and the slowest growing one, when every speed above
/// the bracket grows and every one below stays flat. Returns `(fastest
/// flat, slowest growing)`, m/s.
pub fn onset_bracket(runs: &[(f64, bool)]) -> Result<(f64, f64), NoBracket> {
    let mut flat: Vec<f64> = runs
        .iter()
        .filter(|r| r.0.is_finite() && !r.1)
        .map(|r| r.0)
        .collect();
    let mut up: Vec<f64> = runs
        .iter()
        .filter(|r| r.0.is_finite() && r.1)
        .map(|r| r.0)
        .collect();
    flat.sort_by(f64::total_cmp);
    up.sort_by(f64::total_cmp);
    match (flat.last(), up.first()) {
        (None, None) => Err(NoBracket::Empty),
        (Some(&top), None) => Err(NoBracket::NoneGrows { top_m_s: top }),
        (None, Some(&bottom)) => Err(NoBracket::AllGrow { bottom_m_s: bottom }),
        (Some(&f), Some(&u)) if f >= u => Err(NoBracket::NotMonotonic {
            flat_m_s: flat,
            growing_m_s: up,
        }),
        (Some(&f), Some(&u)) => Ok((f, u)),
    }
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
    fn rising_crossing_and_bracket() {
        // rms slope against speed: rising through zero twice, with a dip
        // below zero at 2.0; the last rising crossing, between 2.0 and
        // 2.25, is the one above which every speed roughens.
        let pts = [
            (1.0, -0.2),
            (1.5, -0.1),
            (1.75, 0.3),
            (2.0, -0.05),
            (2.25, 0.15),
            (2.5, 0.4),
        ];
        let c = rising_zero_crossing(&pts).unwrap();
        assert_eq!((c.below_x, c.above_x), (2.0, 2.25));
        assert!((c.x - (2.0 + 0.25 * 0.05 / 0.2)).abs() < 1e-12, "{c:?}");
        assert_eq!(
            rising_zero_crossing(&pts[..2]),
            Err(NoCrossing::NoRise { top_x: 1.5 })
        );
        assert_eq!(
            rising_zero_crossing(&[(2.25, 0.15), (2.5, 0.4)]),
            Err(NoCrossing::BelowRange { bottom_x: 2.25 })
        );
        assert_eq!(rising_zero_crossing(&[]), Err(NoCrossing::Empty));
        let runs = [(1.25, false), (1.5, false), (2.0, true), (1.75, true)];
        assert_eq!(onset_bracket(&runs), Ok((1.5, 1.75)));
        assert!(matches!(
            onset_bracket(&[(1.5, false), (1.5, true), (2.0, true)]),
            Err(NoBracket::NotMonotonic { .. })
        ));
        assert_eq!(
            onset_bracket(&[(1.5, false), (1.25, false)]),
            Err(NoBracket::NoneGrows { top_m_s: 1.5 })
        );
        assert_eq!(
            onset_bracket(&[(2.0, true)]),
            Err(NoBracket::AllGrow { bottom_m_s: 2.0 })
        );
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
