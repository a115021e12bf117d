//! Drift of the pattern between two rotations.
//!
//! - **Band-limited circular cross-correlation** (fast): the cross
//!   spectrum `conj(X_k) Y_k` is kept only on ripple-band bins whose power
//!   exceeds `drift_bin_snr_gate` times the noise in *both* rotations, then
//!   inverse-transformed. Noise-only bins would add noise-times-noise terms
//!   that dominate the estimate (at 20 dB per bin, a hundred noise bins
//!   carry more variance than the signal line); keeping only significant
//!   bins makes a single line's estimate the phase-difference estimator,
//!   which attains the shift CRB. The lag is searched within +-lambda/2 of
//!   zero (a shift of more than half a wavelength is indistinguishable from
//!   one of the opposite sign), then refined off-grid: by Newton iterations
//!   on the continuous band-limited correlation `r(tau) = sum_k Re(C_k
//!   e^{2 pi i k tau / N})` (default; exact for a band-limited signal), or by
//!   a parabola through the three samples around the maximum (biased
//!   towards integer lags; kept as the cheap baseline).
//! - **Crest tracking** (robust): crests of consecutive rotations are
//!   paired by mutual nearest neighbours within a gate, twice (the second
//!   time after removing the first median displacement, with half the
//!   gate); the drift is the median displacement of the pairs. It sees a
//!   pattern of which only part moves, and its leftovers are the crests
//!   that appeared or vanished (coarsening events).
//!
//! Sign: the drift is positive when the pattern moves forward (towards
//! larger `x_m`), i.e. `next(x) = prev(x - d)`.

use realfft::num_complex::Complex64;
use std::f64::consts::PI;

/// Sub-sample refinement of the cross-correlation peak.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SubsampleMethod {
    /// Parabola through the three correlation samples around the maximum.
    Parabolic,
    /// Newton iterations on the continuous band-limited correlation.
    #[default]
    Newton,
}

/// Refine the circular cross-correlation of two band-limited spectra.
/// `cross` holds `conj(X_k) Y_k` on the retained bins (zero elsewhere),
/// `r` the inverse transform of `cross` (N samples), `max_lag` the search
/// half-width in samples. Returns the shift in (fractional) samples.
pub(crate) fn refine_xcorr(
    cross: &[(usize, Complex64)],
    r: &[f64],
    max_lag: usize,
    method: SubsampleMethod,
) -> Option<f64> {
    let n = r.len();
    if n < 3 || cross.is_empty() {
        return None;
    }
    let l = max_lag.min(n / 2).max(1) as i64;
    let idx = |m: i64| m.rem_euclid(n as i64) as usize;
    let mut best = 0i64;
    let mut best_v = f64::MIN;
    for m in -l..=l {
        let v = r[idx(m)];
        if v > best_v {
            best_v = v;
            best = m;
        }
    }
    if !best_v.is_finite() {
        return None;
    }
    let nf = n as f64;
    let tau = match method {
        SubsampleMethod::Parabolic => {
            let (a, b, c) = (r[idx(best - 1)], r[idx(best)], r[idx(best + 1)]);
            let den = a - 2.0 * b + c;
            let d = if den < 0.0 {
                (0.5 * (a - c) / den).clamp(-0.5, 0.5)
            } else {
                0.0
            };
            best as f64 + d
        }
        SubsampleMethod::Newton => {
            let mut tau = best as f64;
            let w0 = 2.0 * PI / nf;
            for _ in 0..6 {
                let (mut d1, mut d2) = (0.0, 0.0);
                for &(k, c) in cross {
                    let w = w0 * k as f64;
                    let a = w * tau;
                    let e = c * Complex64::new(a.cos(), a.sin());
                    d1 -= w * e.im;
                    d2 -= w * w * e.re;
                }
                if !(d2 < 0.0) {
                    break;
                }
                let step = (-d1 / d2).clamp(-1.0, 1.0);
                if !step.is_finite() {
                    break;
                }
                tau += step;
                if step.abs() < 1e-10 {
                    break;
                }
            }
            tau.clamp(-(l as f64) - 0.5, l as f64 + 0.5)
        }
    };
    tau.is_finite().then_some(tau)
}

/// Result of pairing the crests of two rotations.
#[derive(Debug, Clone, PartialEq)]
pub struct CrestMatching {
    /// Median displacement of the matched pairs, metres (forward positive).
    pub drift_m: f64,
    /// `(index in prev, index in next)` of each matched pair.
    pub pairs: Vec<(usize, usize)>,
    /// Displacement of each pair, metres, same order as `pairs` (a pattern
    /// of which only part moves shows here as two groups).
    pub displacements_m: Vec<f64>,
    /// Crests of `prev` without a partner (vanished: merges).
    pub unmatched_prev: Vec<usize>,
    /// Crests of `next` without a partner (appeared: splits, new ripples).
    pub unmatched_next: Vec<usize>,
}

fn wrap(d: f64, c: f64) -> f64 {
    let w = d.rem_euclid(c);
    if w > 0.5 * c { w - c } else { w }
}

fn mutual_nn(prev: &[f64], next: &[f64], c: f64, shift: f64, gate: f64) -> Vec<(usize, usize)> {
    let nearest = |x: f64, set: &[f64], sh: f64| -> Option<(usize, f64)> {
        set.iter()
            .enumerate()
            .map(|(j, &y)| (j, wrap(y - sh - x, c).abs()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
    };
    let mut pairs = Vec::new();
    for (i, &x) in prev.iter().enumerate() {
        let Some((j, d)) = nearest(x, next, shift) else {
            continue;
        };
        if d > gate {
            continue;
        }
        // mutual: i must be the nearest prev crest to next[j]
        if let Some((ii, _)) = nearest(next[j], prev, -shift)
            && ii == i
        {
            pairs.push((i, j));
        }
    }
    pairs
}

fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    Some(if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    })
}

/// Pair crests (metres, any order) of two successive rotations and
/// estimate the drift as the median displacement. `gate_m` is the largest
/// displacement accepted in the first pass (a fraction of a wavelength).
/// `None` when either list is empty, the inputs are not finite, or nothing pairs.
pub fn drift_tracking(
    prev_crests_m: &[f64],
    next_crests_m: &[f64],
    circumference_m: f64,
    gate_m: f64,
) -> Option<CrestMatching> {
    if prev_crests_m.is_empty()
        || next_crests_m.is_empty()
        || !(circumference_m > 0.0 && circumference_m.is_finite())
        || !(gate_m > 0.0)
        || prev_crests_m
            .iter()
            .chain(next_crests_m)
            .any(|x| !x.is_finite())
    {
        return None;
    }
    let c = circumference_m;
    let disp = |pairs: &[(usize, usize)]| -> Vec<f64> {
        pairs
            .iter()
            .map(|&(i, j)| wrap(next_crests_m[j] - prev_crests_m[i], c))
            .collect()
    };
    let first = mutual_nn(prev_crests_m, next_crests_m, c, 0.0, gate_m);
    let d0 = median(&mut disp(&first))?;
    let pairs = mutual_nn(prev_crests_m, next_crests_m, c, d0, 0.5 * gate_m);
    let displacements_m = disp(&pairs);
    let drift = median(&mut displacements_m.clone())?;
    let unmatched_prev = (0..prev_crests_m.len())
        .filter(|i| !pairs.iter().any(|p| p.0 == *i))
        .collect();
    let unmatched_next = (0..next_crests_m.len())
        .filter(|j| !pairs.iter().any(|p| p.1 == *j))
        .collect();
    Some(CrestMatching {
        drift_m: drift,
        pairs,
        displacements_m,
        unmatched_prev,
        unmatched_next,
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn tracking_with_a_vanished_crest_and_wrap() {
        let c = 3.0;
        let prev = [0.05, 0.55, 1.05, 1.55, 2.05, 2.95];
        // all move forward 0.02; crest at 1.05 vanished; 2.95 wraps to 0.0 - 0.03 -> 2.97
        let next = [0.07, 0.57, 1.57, 2.07, 2.97];
        let m = drift_tracking(&prev, &next, c, 0.2).unwrap();
        assert!((m.drift_m - 0.02).abs() < 1e-12, "{}", m.drift_m);
        assert_eq!(m.unmatched_prev, vec![2]);
        assert_eq!(m.displacements_m.len(), m.pairs.len());
        assert!(m.displacements_m.iter().all(|d| (d - 0.02).abs() < 1e-12));
        assert!(m.unmatched_next.is_empty());
        assert!(drift_tracking(&[], &next, c, 0.2).is_none());
        assert!(drift_tracking(&[f64::NAN], &next, c, 0.2).is_none());
    }

    #[test]
    fn xcorr_refinement_of_a_single_line() {
        // r(tau) = cos(2 pi k (tau - d)/N): both refinements find d within the
        // search window, Newton exactly.
        let n = 256;
        let k = 8usize;
        let d = 3.3;
        let ph = -2.0 * PI * k as f64 * d / n as f64;
        let cross = vec![(k, Complex64::new(ph.cos(), ph.sin()))];
        let r: Vec<f64> = (0..n)
            .map(|m| (2.0 * PI * k as f64 * (m as f64 - d) / n as f64).cos())
            .collect();
        let t = refine_xcorr(&cross, &r, 16, SubsampleMethod::Newton).unwrap();
        assert!((t - d).abs() < 1e-9, "{t}");
        let t = refine_xcorr(&cross, &r, 16, SubsampleMethod::Parabolic).unwrap();
        assert!((t - d).abs() < 0.05, "{t}");
    }
}
