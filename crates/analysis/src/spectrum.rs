//! Spectral building blocks: the ripple band, the noise floor, the
//! single-rotation detection statistic with its false-alarm probability,
//! and interpolated peak estimators for the dominant wavenumber.
//!
//! All spectra here are the unnormalised real DFT `X_k = sum_n y_n
//! e^{-2 pi i k n / N}` for `k = 0..=N/2`, so `k` is directly a wavenumber
//! in cycles per circumference.

use realfft::num_complex::Complex64;
use std::f64::consts::PI;

/// How the fractional wavenumber of the spectral peak is estimated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PeakEstimator {
    /// Jacobsen's three-bin estimator with Candan's bias correction
    /// (`tan(pi/N)/(pi/N)`): closed form, three bins, nearly unbiased for
    /// a rectangular window; its variance rises to about 1.3x-2x the CRB
    /// when the true frequency falls halfway between bins.
    Candan,
    /// Quinn's second estimator (1997): also three bins, asymptotically
    /// efficient for a single complex sinusoid across the whole bin.
    Quinn2,
    /// Candan as a start, then Newton iterations on the periodogram of the
    /// tilt-free profile evaluated off-grid (exact DTFT and its first two
    /// derivatives). This is the maximum-likelihood estimator of a single
    /// sinusoid in white noise, which attains the CRB above threshold; it
    /// costs one O(N) pass per iteration. Default, because the target
    /// is "within 1.5x the bound" and the three-bin estimators do not
    /// guarantee that everywhere in the bin.
    #[default]
    MaximumLikelihood,
}

/// Inclusive range of DFT bins searched for ripples, or `None` when the
/// parameters leave no bin (too few samples, or an empty wavelength range).
///
/// `k_lo = max(tilt_harmonics + 1, ceil(C / max_wavelength))` and
/// `k_hi = min(floor(C / min_wavelength), floor(N / min_samples_per_wavelength), N/2 - 1)`.
pub fn ripple_band(
    n_samples: usize,
    circumference_m: f64,
    tilt_harmonics: usize,
    min_wavelength_m: f64,
    max_wavelength_m: f64,
    min_samples_per_wavelength: f64,
) -> Option<(usize, usize)> {
    if n_samples < 8 || !(circumference_m > 0.0) || !circumference_m.is_finite() {
        return None;
    }
    let half = n_samples / 2;
    let lo_wl = if max_wavelength_m > 0.0 {
        (circumference_m / max_wavelength_m).ceil()
    } else {
        0.0
    };
    let lo = (tilt_harmonics as f64 + 1.0).max(lo_wl);
    let hi_wl = if min_wavelength_m > 0.0 {
        (circumference_m / min_wavelength_m).floor()
    } else {
        f64::INFINITY
    };
    let hi_samples = if min_samples_per_wavelength > 0.0 {
        (n_samples as f64 / min_samples_per_wavelength).floor()
    } else {
        f64::INFINITY
    };
    let hi = hi_wl.min(hi_samples).min(half as f64 - 1.0);
    if !lo.is_finite() || !(hi >= lo) {
        return None;
    }
    Some((lo as usize, hi as usize))
}

/// Per-sample white-noise variance, and its effective degrees of freedom,
/// from the periodogram bins above the ripple band (`max(k_hi + 1, N/4) ..
/// N/2`, Nyquist excluded).
///
/// Under white noise `|X_k|^2 / (N sigma^2)` is Exp(1). The estimate is the
/// mean of the lowest 80% of those bins divided by its expectation
/// `1 - ln(5)/4 = 0.5976` (the trimmed top 20% makes it ignore the few
/// harmonic lines of steep lee faces that reach this band). Its relative
/// standard deviation is `1.154 / sqrt(M)` for `M` bins (measured by Monte
/// Carlo), the same as a chi-square mean over `0.75 M` bins, which is the
/// returned dof. `None` when fewer than 16 bins are available.
pub fn noise_var_from_spectrum(
    spec: &[Complex64],
    n_samples: usize,
    k_hi: usize,
    scratch: &mut Vec<f64>,
) -> Option<(f64, f64)> {
    let half = n_samples / 2;
    let start = (k_hi + 1).max(n_samples / 4);
    if half <= start + 16 || spec.len() < half {
        return None;
    }
    scratch.clear();
    scratch.extend(spec[start..half].iter().map(|c| c.norm_sqr()));
    let m = scratch.len();
    let keep = (m * 4) / 5;
    scratch.select_nth_unstable_by(keep, f64::total_cmp);
    let mean = scratch[..keep].iter().sum::<f64>() / keep as f64;
    let expect = 1.0 - 0.25 * 5f64.ln();
    Some((mean / expect / n_samples as f64, 0.75 * m as f64))
}

/// Per-sample noise variance from the median absolute circular first
/// difference (the difference of white noise has variance `2 sigma^2`;
/// `1.4826 MAD` estimates a Gaussian standard deviation). Smooth ripples
/// barely change the median; steep lee faces are a minority of samples.
pub fn noise_var_from_differences(y: &[f64], scratch: &mut Vec<f64>) -> f64 {
    let n = y.len();
    if n < 2 {
        return 0.0;
    }
    scratch.clear();
    scratch.extend((0..n).map(|i| (y[(i + 1) % n] - y[i]).abs()));
    let mid = scratch.len() / 2;
    let (_, m, _) = scratch.select_nth_unstable_by(mid, f64::total_cmp);
    let s = 1.4826 * *m / std::f64::consts::SQRT_2;
    s * s
}

/// Single-rotation detection score from the largest band bin.
///
/// `t = max_k |X_k|^2 / (N sigma_hat^2)` over `m_bins` band bins. With the
/// true noise variance each bin is Exp(1) under white Gaussian noise; with
/// a noise variance estimated with `noise_dof` degrees of freedom a bin
/// exceeds `t` with probability `q(t) = (1 + t/nu)^(-nu)` (an Exp(1) over
/// an independent Gamma(nu)/nu; `e^{-t}` for infinite `nu`). Treating the
/// bins as independent, `P(max >= t) = 1 - (1 - q)^m`. The score is
/// `-ln P(max >= t)`, which is Exp(1) under the null (probability integral
/// transform; the shared noise estimate makes it slightly conservative);
/// a pattern is declared when `score > -ln p_fa`. The CUSUM onset detector
/// accumulates the same score, whose null law is therefore known.
pub fn peak_tail_score(t: f64, m_bins: usize, noise_dof: f64) -> f64 {
    if !(t > 0.0) || m_bins == 0 {
        return 0.0;
    }
    let m = m_bins as f64;
    let ln_q = if noise_dof.is_finite() && noise_dof > 0.0 {
        -noise_dof * (t / noise_dof).ln_1p()
    } else {
        -t
    };
    if !(ln_q > -700.0) {
        return (-ln_q - m.ln()).clamp(0.0, 1e300);
    }
    let q = ln_q.exp();
    let p = -(m * (-q).ln_1p()).exp_m1();
    if p <= 0.0 {
        return (-ln_q - m.ln()).clamp(0.0, 1e300);
    }
    (-p.ln()).clamp(0.0, 1e300)
}

/// Jacobsen's fractional offset with Candan's correction, in bins, from
/// the bins `k-1, k, k+1`. Returns 0 when the denominator vanishes.
pub fn candan_offset(xm: Complex64, x0: Complex64, xp: Complex64, n_samples: usize) -> f64 {
    let den = x0 * 2.0 - xm - xp;
    if den.norm_sqr() == 0.0 {
        return 0.0;
    }
    let r = ((xm - xp) / den).re;
    let a = PI / n_samples as f64;
    let d = r * a.tan() / a;
    if d.is_finite() {
        d.clamp(-0.5, 0.5)
    } else {
        0.0
    }
}

/// Quinn's second estimator (B. G. Quinn, IEEE Trans. SP 45, 1997): the
/// fractional offset in bins from `k-1, k, k+1`.
pub fn quinn2_offset(xm: Complex64, x0: Complex64, xp: Complex64) -> f64 {
    let p = x0.norm_sqr();
    if p == 0.0 {
        return 0.0;
    }
    let ap = (xp * x0.conj()).re / p;
    let am = (xm * x0.conj()).re / p;
    if (1.0 - ap).abs() < 1e-300 || (1.0 - am).abs() < 1e-300 {
        return 0.0;
    }
    let dp = -ap / (1.0 - ap);
    let dm = am / (1.0 - am);
    let d = (dp + dm) / 2.0 + quinn_tau(dp * dp) - quinn_tau(dm * dm);
    if d.is_finite() {
        d.clamp(-0.5, 0.5)
    } else {
        0.0
    }
}

fn quinn_tau(x: f64) -> f64 {
    let s = (2.0f64 / 3.0).sqrt();
    let a = 3.0 * x * x + 6.0 * x + 1.0;
    let b = (x + 1.0 - s) / (x + 1.0 + s);
    if a <= 0.0 || b <= 0.0 {
        return 0.0;
    }
    0.25 * a.ln() - 6f64.sqrt() / 24.0 * b.ln()
}

/// The DTFT of `y` at wavenumber `f` (cycles per circumference) and its
/// first two derivatives with respect to `f`. One pass; the phasor is
/// advanced by multiplication and re-synchronised every 128 samples so the
/// rounding error stays at a few ulps.
pub fn dtft_with_derivatives(y: &[f64], f: f64) -> (Complex64, Complex64, Complex64) {
    let n = y.len();
    let nf = n as f64;
    let w = -2.0 * PI * f / nf;
    let inv_n = 1.0 / nf;
    let step = Complex64::new(w.cos(), w.sin());
    let mut x0 = Complex64::new(0.0, 0.0);
    let mut x1 = Complex64::new(0.0, 0.0);
    let mut x2 = Complex64::new(0.0, 0.0);
    let mut ph = Complex64::new(1.0, 0.0);
    for (i, &v) in y.iter().enumerate() {
        if i % 128 == 0 {
            let a = w * i as f64;
            ph = Complex64::new(a.cos(), a.sin());
        }
        let t = ph * v;
        let u = i as f64 * inv_n; // d/df of the phase is -2 pi i u
        x0 += t;
        x1 += t * u;
        x2 += t * (u * u);
        ph *= step;
    }
    // d/df e^{-2 pi i f u N/N}: factor (-2 pi i u) per derivative.
    let j2pi = Complex64::new(0.0, -2.0 * PI);
    (x0, x1 * j2pi, x2 * (j2pi * j2pi))
}

/// The DTFT of `y` at wavenumber `f`.
pub fn dtft(y: &[f64], f: f64) -> Complex64 {
    let nf = y.len() as f64;
    let w = -2.0 * PI * f / nf;
    let step = Complex64::new(w.cos(), w.sin());
    let mut x = Complex64::new(0.0, 0.0);
    for (c, chunk) in y.chunks(128).enumerate() {
        let a = w * (c * 128) as f64;
        let mut ph = Complex64::new(a.cos(), a.sin());
        for &v in chunk {
            x += ph * v;
            ph *= step;
        }
    }
    x
}

/// Dirichlet kernel `D(d) = sum_{n<N} e^{-2 pi i d n / N}` and its first two
/// derivatives, closed form (valid away from multiples of `N`).
fn dirichlet(d: f64, n: usize) -> (Complex64, Complex64, Complex64) {
    let nf = n as f64;
    let j2pi = Complex64::new(0.0, 2.0 * PI);
    let e1 = Complex64::new(0.0, -2.0 * PI * d).exp();
    let en = Complex64::new(0.0, -2.0 * PI * d / nf).exp();
    let u = Complex64::new(1.0, 0.0) - e1;
    let v = Complex64::new(1.0, 0.0) - en;
    if v.norm_sqr() < 1e-24 {
        return (
            Complex64::new(nf, 0.0),
            Complex64::new(0.0, 0.0),
            Complex64::new(0.0, 0.0),
        );
    }
    let u1 = j2pi * e1;
    let u2 = e1 * (4.0 * PI * PI);
    let v1 = j2pi * en / nf;
    let v2 = en * (4.0 * PI * PI / (nf * nf));
    let d0 = u / v;
    let num1 = u1 * v - u * v1;
    let d1 = num1 / (v * v);
    let d2 = (u2 * v - u * v2) / (v * v) - v1 * num1 * 2.0 / (v * v * v);
    (d0, d1, d2)
}

/// Newton iterations on the periodogram `P(f) = |X(f)|^2` from `f0`, with
/// the conjugate (negative-frequency) line of the real sinusoid subtracted
/// at each step: without it the image at `-f` tilts the periodogram and
/// biases the estimate by about `1/(2 pi^2 f N)`-ish amounts that exceed the
/// CRB at high SNR. Steps are limited to half a bin and only taken where
/// `P'' < 0`, so the iteration cannot leave the peak it started on.
pub fn refine_peak_ml(y: &[f64], f0: f64, iterations: u32) -> f64 {
    fit_line(y, f0, iterations).0
}

/// [`refine_peak_ml`] that also returns the amplitude of the real
/// sinusoid at the last evaluated wavenumber (`2 |a|`, with `a` the
/// complex amplitude of the positive-frequency line, image removed). With
/// zero iterations it only evaluates the amplitude at `f0` (one pass).
pub fn fit_line(y: &[f64], f0: f64, iterations: u32) -> (f64, f64) {
    let n = y.len();
    if n < 4 || !f0.is_finite() {
        return (f0, 0.0);
    }
    let nf = n as f64;
    let line = |x: Complex64, f: f64| -> (Complex64, (Complex64, Complex64, Complex64)) {
        // X = N a + conj(a) D(2f)  =>  one fixed-point step for a
        let img = dirichlet(2.0 * f, n);
        let a0 = x / nf;
        ((x - a0.conj() * img.0) / nf, img)
    };
    if iterations == 0 {
        let x = dtft(y, f0);
        let (a, _) = line(x, f0);
        return (f0, 2.0 * a.norm());
    }
    let mut f = f0;
    let mut amp = 0.0;
    for _ in 0..iterations {
        let (mut x, mut d1, mut d2) = dtft_with_derivatives(y, f);
        let (a, (i0, i1, i2)) = line(x, f);
        amp = 2.0 * a.norm();
        let ca = a.conj();
        x -= ca * i0;
        d1 -= ca * i1;
        d2 -= ca * i2;
        let p1 = 2.0 * (x.conj() * d1).re;
        let p2 = 2.0 * (d1.norm_sqr() + (x.conj() * d2).re);
        if !(p2 < 0.0) {
            break;
        }
        let step = (-p1 / p2).clamp(-0.5, 0.5);
        if !step.is_finite() {
            break;
        }
        f += step;
        if step.abs() < 1e-9 {
            break;
        }
    }
    if (f - f0).abs() > 1.0 || !f.is_finite() {
        (f0, amp)
    } else {
        (f, amp)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn dft(y: &[f64]) -> Vec<Complex64> {
        (0..=y.len() / 2).map(|k| dtft(y, k as f64)).collect()
    }

    fn sinusoid(n: usize, k: f64, phase: f64) -> Vec<f64> {
        (0..n)
            .map(|i| (2.0 * PI * k * i as f64 / n as f64 + phase).cos())
            .collect()
    }

    #[test]
    fn three_bin_estimators_are_accurate_without_noise() {
        // Noise-free fractional sinusoids: each estimator must land within
        // 0.02 bins (Candan's residual bias for real signals at k ~ 20 is
        // below 1e-2; the ML refinement below 1e-3).
        let n = 256;
        for &k in &[20.0, 20.13, 20.37, 20.5, 20.81] {
            let y = sinusoid(n, k, 0.4);
            let s = dft(&y);
            let kk = (3..n / 2)
                .max_by(|&a, &b| s[a].norm_sqr().total_cmp(&s[b].norm_sqr()))
                .unwrap();
            let c = kk as f64 + candan_offset(s[kk - 1], s[kk], s[kk + 1], n);
            let q = kk as f64 + quinn2_offset(s[kk - 1], s[kk], s[kk + 1]);
            let m = refine_peak_ml(&y, c, 4);
            assert!((c - k).abs() < 0.02, "candan {c} vs {k}");
            assert!((q - k).abs() < 0.02, "quinn {q} vs {k}");
            assert!((m - k).abs() < 1e-4, "ml {m} vs {k}");
        }
    }

    #[test]
    fn tail_score_matches_threshold() {
        // score > -ln p  <=>  P(max >= t) < p.
        let m = 100;
        let p = 1e-3;
        let t = -(1.0 - (1.0f64 - p).powf(1.0 / m as f64)).ln();
        let s = peak_tail_score(t, m, f64::INFINITY);
        assert!((s - (-p.ln())).abs() < 1e-6, "{s}");
        assert_eq!(peak_tail_score(0.0, m, 100.0), 0.0);
        assert!(peak_tail_score(1e6, m, 100.0).is_finite());
        // a noisier noise estimate makes the same t less significant
        assert!(peak_tail_score(12.0, m, 50.0) < peak_tail_score(12.0, m, f64::INFINITY));
    }

    #[test]
    fn band_limits() {
        assert_eq!(ripple_band(4, 1.0, 2, 0.01, f64::INFINITY, 4.0), None);
        let (lo, hi) =
            ripple_band(4096, std::f64::consts::PI, 2, 0.02, f64::INFINITY, 4.0).unwrap();
        assert_eq!(lo, 3);
        assert_eq!(hi, 157);
    }
}
