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
//! - **Lagged drift** over many passes ([`lagged_drift`]): the shift that
//!   best correlates the smoothed bed of pass `k` with that of pass
//!   `k + lag`, over the whole spectrum, with the wheel's fixed start and
//!   end masked out; the median over `k`, over the lag. It needs no
//!   pattern to be detected and sees the bed's texture move with it, so it
//!   reads a drift where the band-limited methods have no line to follow.
//!
//! Sign: the drift is positive when the pattern moves forward (towards
//! larger `x_m`), i.e. `next(x) = prev(x - d)`.

use crate::measures::roughness::{Smoothing, smoothed_profile_m};
use realfft::RealFftPlanner;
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

/// Median (mean of the two middle values for an even count); `None` when
/// empty.
pub(crate) fn median(v: &mut [f64]) -> Option<f64> {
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

/// How [`lagged_drift`] compares passes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaggedDriftParams {
    /// Passes between the two profiles compared. Default `3`: a shift of
    /// more than half a wavelength between them aliases to the opposite
    /// sign, and 8 mm DEM grains drift 15-25 mm a pass on wavelengths of
    /// about 300 mm, so three passes stay well inside half of one while
    /// averaging the pass-to-pass jitter of the shift.
    pub lag_passes: usize,
    /// The smoothing applied to each pass first. Default
    /// [`Smoothing::default`] (40 mm).
    pub smoothing: Smoothing,
    /// Track left out at either end of the box, metres, in the earlier
    /// pass of each pair: where the wheel starts and ends its pass it
    /// leaves a landing crater fixed in `x`, which would pull the shift to
    /// zero. Default `0.3` (the crater of a DEM wheel). `0` masks nothing
    /// (a rig's track has no fixed crater).
    pub crater_m: f64,
    /// The crater mask is at most this fraction of the box at either end.
    /// Default `0.1`, so a short box keeps 80 % of its bed.
    pub crater_max_fraction: f64,
    /// Sub-sample refinement of each pair's correlation peak; `None` keeps
    /// the best integer lag. Default `Some(SubsampleMethod::Newton)`:
    /// integer lags quantise each shift to a sample spacing and their
    /// median to half of one over the lag (1.3 mm a pass at 4 mm samples
    /// and three passes, a tenth of the drift measured).
    pub subsample: Option<SubsampleMethod>,
}

impl Default for LaggedDriftParams {
    fn default() -> Self {
        Self {
            lag_passes: 3,
            smoothing: Smoothing::default(),
            crater_m: 0.3,
            crater_max_fraction: 0.1,
            subsample: Some(SubsampleMethod::Newton),
        }
    }
}

/// Result of [`lagged_drift`].
#[derive(Debug, Clone, PartialEq)]
pub struct LaggedDrift {
    /// Median over the pairs of the shift, over the lag, metres per pass
    /// (forward positive).
    pub drift_m_per_pass: f64,
    /// The shift of each pair `(k, k + lag)`, metres over `lag` passes,
    /// in the order of `k`.
    pub shifts_m: Vec<f64>,
}

/// Drift from the lag that maximises the circular cross-correlation
/// `r[j] = sum_i w_i a_i b_(i+j)` of each pass `a` (smoothed, masked by
/// the crater window `w`) with the pass `lag_passes` later `b`
/// (smoothed), searched over all lags `(-N/2, N/2]`: the median shift
/// over the lag. `passes` are consecutive passes in order, profiles of
/// one length on the box of `circumference_m`. The mask's hard edges
/// move the correlation's peak by about `(a_L^2 - a_R^2) / (2 sum w a'^2)`
/// samples (`a_L`, `a_R` the heights at its two edges): on a red bed with
/// ripples a few percent of the shift, which the median over pairs does
/// not remove, since successive pairs share their edges' heights. `None` when there are no
/// more passes than the lag, the lag is 0, the profiles differ in length
/// or are unusable, or the mask leaves nothing.
pub fn lagged_drift<P: AsRef<[f64]>>(
    passes: &[P],
    circumference_m: f64,
    params: &LaggedDriftParams,
) -> Option<LaggedDrift> {
    let lag = params.lag_passes;
    let n = passes.first()?.as_ref().len();
    if lag == 0 || passes.len() <= lag || n < 4 || passes.iter().any(|p| p.as_ref().len() != n) {
        return None;
    }
    let dx = circumference_m / n as f64;
    let crater = params
        .crater_m
        .min(params.crater_max_fraction * circumference_m);
    let keep = |i: usize| {
        let x = i as f64 * dx;
        !(crater > 0.0) || (x > crater && x < circumference_m - crater)
    };
    if !(0..n).any(keep) {
        return None;
    }
    let mut planner = RealFftPlanner::<f64>::new();
    let r2c = planner.plan_fft_forward(n);
    let c2r = planner.plan_fft_inverse(n);
    let mut buf = r2c.make_input_vec();
    let spectrum = |s: &[f64], masked: bool, buf: &mut Vec<f64>| -> Option<Vec<Complex64>> {
        for (i, (o, v)) in buf.iter_mut().zip(s).enumerate() {
            *o = if !masked || keep(i) { *v } else { 0.0 };
        }
        let mut out = r2c.make_output_vec();
        r2c.process(buf, &mut out).ok()?;
        Some(out)
    };
    let smoothed: Vec<Vec<f64>> = passes
        .iter()
        .map(|p| smoothed_profile_m(p.as_ref(), circumference_m, &params.smoothing))
        .collect::<Option<_>>()?;
    let mut r = c2r.make_output_vec();
    let mut shifts_m = Vec::with_capacity(passes.len() - lag);
    for k in 0..passes.len() - lag {
        let a = spectrum(&smoothed[k], true, &mut buf)?;
        let b = spectrum(&smoothed[k + lag], false, &mut buf)?;
        let mut cross: Vec<Complex64> = a.iter().zip(&b).map(|(x, y)| x.conj() * y).collect();
        // A real signal's DC and (even N) Nyquist bins are real.
        cross[0].im = 0.0;
        if n % 2 == 0
            && let Some(last) = cross.last_mut()
        {
            last.im = 0.0;
        }
        c2r.process(&mut cross.clone(), &mut r).ok()?;
        let j = match params.subsample {
            Some(method) => {
                let bins: Vec<(usize, Complex64)> =
                    (1..n.div_ceil(2)).map(|q| (q, cross[q])).collect();
                refine_xcorr(&bins, &r, n / 2, method)?
            }
            None => {
                // The first maximum over 0..N, as an integer lag in (-N/2, N/2].
                let best = (0..n).fold(0, |b, i| if r[i] > r[b] { i } else { b });
                if best > n / 2 {
                    best as f64 - n as f64
                } else {
                    best as f64
                }
            }
        };
        shifts_m.push(j * dx);
    }
    let drift = median(&mut shifts_m.clone())? / lag as f64;
    drift.is_finite().then_some(LaggedDrift {
        drift_m_per_pass: drift,
        shifts_m,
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

    /// Passes of a red (1/k^2) bed with a 0.5 m ripple, moving forward by
    /// `step_m` a pass (shifted in Fourier space, so fractional shifts are
    /// exact), with a fixed crater at x = 0 and fresh white noise.
    fn drifting_bed(step_m: f64, passes: usize) -> Vec<Vec<f64>> {
        use crate::synthetic::{SplitMix64, red_background};
        let (n, c) = (750usize, 3.0);
        let mut base = red_background(n, 0.002, -2.0, 11);
        for (i, v) in base.iter_mut().enumerate() {
            *v += 0.004 * (2.0 * PI * 6.0 * i as f64 / n as f64).cos();
        }
        let mut planner = RealFftPlanner::<f64>::new();
        let r2c = planner.plan_fft_forward(n);
        let c2r = planner.plan_fft_inverse(n);
        let mut spec = r2c.make_output_vec();
        r2c.process(&mut base.clone(), &mut spec).unwrap();
        let mut rng = SplitMix64::new(5);
        (0..passes)
            .map(|p| {
                let d = step_m * p as f64 / c;
                let mut s: Vec<Complex64> = spec
                    .iter()
                    .enumerate()
                    .map(|(k, x)| x * Complex64::from_polar(1.0, -2.0 * PI * k as f64 * d))
                    .collect();
                if let Some(last) = s.last_mut() {
                    last.im = 0.0;
                }
                let mut out = c2r.make_output_vec();
                c2r.process(&mut s, &mut out).unwrap();
                out.iter_mut()
                    .enumerate()
                    .map(|(i, v)| {
                        let x = i as f64 * c / n as f64;
                        let crater = if !(0.1..=2.9).contains(&x) {
                            -0.03
                        } else {
                            0.0
                        };
                        *v / n as f64 + crater + 0.0002 * rng.gaussian()
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn lagged_drift_of_a_known_shift() {
        // 17.3 mm a pass: 4.3 samples, 52 mm over the lag of 3. The mask's
        // hard edges bias each shift by a few percent on this bed (see
        // `lagged_drift`), so 4e-4 m a pass (2.3 %) is asked.
        let passes = drifting_bed(0.0173, 12);
        let d = lagged_drift(&passes, 3.0, &LaggedDriftParams::default()).unwrap();
        assert_eq!(d.shifts_m.len(), 9);
        assert!((d.drift_m_per_pass - 0.0173).abs() < 4e-4, "{d:?}");
        // Integer lags: each shift is 13 samples (52 mm), so 17.33 mm a pass.
        let integer = LaggedDriftParams {
            subsample: None,
            ..LaggedDriftParams::default()
        };
        let d = lagged_drift(&passes, 3.0, &integer).unwrap();
        assert!((d.drift_m_per_pass - 0.052 / 3.0).abs() < 1e-12, "{d:?}");
        // Without the mask the fixed crater pulls the shift towards zero.
        let unmasked = LaggedDriftParams {
            crater_m: 0.0,
            ..LaggedDriftParams::default()
        };
        let d = lagged_drift(&passes, 3.0, &unmasked).unwrap();
        assert!(d.drift_m_per_pass.abs() < 0.01, "{d:?}");
        // Backwards drift reads negative.
        let back = drifting_bed(-0.011, 8);
        let d = lagged_drift(&back, 3.0, &LaggedDriftParams::default()).unwrap();
        assert!((d.drift_m_per_pass + 0.011).abs() < 4e-4, "{d:?}");
        assert!(lagged_drift(&passes[..3], 3.0, &LaggedDriftParams::default()).is_none());
    }
}
