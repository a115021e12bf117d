//! The per-rotation pipeline, with FFT plans and scratch buffers reused
//! across rotations (no plan or buffer is allocated after the first
//! rotation of a given length).
//!
//! Pipeline: normalise by `max |h|` (so huge or tiny inputs cannot overflow
//! the spectrum), remove the mean, real FFT, zero the tilt bins, estimate the
//! noise floor, detect the pattern from the largest band bin, estimate the
//! fractional wavenumber, low-pass (Gaussian, no ringing) and inverse-FFT for
//! crests, Fourier amplitude and patch envelope.

use crate::background::{ContinuumScratch, fit_continuum, line_test};
use crate::crests::detect_crests;
use crate::drift::refine_xcorr;
use crate::patch::{EnvelopeSettings, Patch, crest_gap_patch, envelope_patch};
use crate::spectrum::{
    PeakEstimator, candan_offset, fit_line, noise_var_from_differences, noise_var_from_spectrum,
    peak_tail_score, quinn2_offset, ripple_band,
};
use crate::{AnalysisParams, Profile, RotationMetrics};
use realfft::num_complex::Complex64;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use std::sync::Arc;

/// Smallest profile analysed.
pub(crate) const MIN_SAMPLES: usize = 16;
/// Noise floor in normalised units (heights divided by `max |h|`): below
/// this, residue of rounding is not taken for signal.
const NOISE_FLOOR_REL: f64 = 1e-12;

/// Normalised spectrum of one rotation, kept for the drift estimate.
#[derive(Debug, Clone, Default)]
pub(crate) struct SpectrumState {
    pub bins: Vec<Complex64>,
    pub noise_var: f64,
    pub noise_dof: f64,
    pub n: usize,
    pub circumference_m: f64,
    pub band: Option<(usize, usize)>,
    pub valid: bool,
}

/// Reusable analysis state: FFT plans for the current length and scratch.
pub struct RotationAnalyzer {
    planner: RealFftPlanner<f64>,
    n: usize,
    r2c: Option<Arc<dyn RealToComplex<f64>>>,
    c2r: Option<Arc<dyn ComplexToReal<f64>>>,
    fft_in: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    zh: Vec<f64>,
    zb: Vec<f64>,
    zspec: Vec<Complex64>,
    gains_c: Vec<f64>,
    gains_o: Vec<f64>,
    gains_d: Vec<f64>,
    zd: Vec<f64>,
    zdec: Vec<f64>,
    slope: Vec<f64>,
    spec_tmp: Vec<Complex64>,
    scratch: Vec<Complex64>,
    real_scratch: Vec<f64>,
    env: Vec<f64>,
    cross: Vec<(usize, Complex64)>,
    /// `ln k` for `k = 0..=N/2` (0 at `k = 0`), and the periodogram.
    ln_k: Vec<f64>,
    power: Vec<f64>,
    continuum: ContinuumScratch,
    pub(crate) last: SpectrumState,
}

impl std::fmt::Debug for RotationAnalyzer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RotationAnalyzer")
            .field("n", &self.n)
            .finish_non_exhaustive()
    }
}

impl Default for RotationAnalyzer {
    fn default() -> Self {
        Self::new()
    }
}

impl RotationAnalyzer {
    /// An analyzer with no plans yet (they are made for the first length seen).
    pub fn new() -> Self {
        Self {
            planner: RealFftPlanner::new(),
            n: 0,
            r2c: None,
            c2r: None,
            fft_in: Vec::new(),
            y: Vec::new(),
            z: Vec::new(),
            zh: Vec::new(),
            zb: Vec::new(),
            zspec: Vec::new(),
            gains_c: Vec::new(),
            gains_o: Vec::new(),
            gains_d: Vec::new(),
            zd: Vec::new(),
            zdec: Vec::new(),
            slope: Vec::new(),
            spec_tmp: Vec::new(),
            scratch: Vec::new(),
            real_scratch: Vec::new(),
            env: Vec::new(),
            cross: Vec::new(),
            ln_k: Vec::new(),
            power: Vec::new(),
            continuum: ContinuumScratch::default(),
            last: SpectrumState::default(),
        }
    }

    fn ensure(&mut self, n: usize) {
        if self.n == n && self.r2c.is_some() {
            return;
        }
        let r2c = self.planner.plan_fft_forward(n);
        let c2r = self.planner.plan_fft_inverse(n);
        let sl = r2c.get_scratch_len().max(c2r.get_scratch_len());
        self.scratch = vec![Complex64::new(0.0, 0.0); sl];
        self.fft_in = vec![0.0; n];
        self.y = vec![0.0; n];
        self.z = vec![0.0; n];
        self.zh = vec![0.0; n];
        self.zb = vec![0.0; n];
        self.gains_c = vec![0.0; n / 2 + 1];
        self.gains_o = vec![0.0; n / 2 + 1];
        self.gains_d = vec![0.0; n / 2 + 1];
        self.zd = vec![0.0; n];
        self.spec_tmp = vec![Complex64::new(0.0, 0.0); n / 2 + 1];
        self.ln_k = (0..=n / 2)
            .map(|k| if k == 0 { 0.0 } else { (k as f64).ln() })
            .collect();
        self.power = vec![0.0; n / 2 + 1];
        self.r2c = Some(r2c);
        self.c2r = Some(c2r);
        self.n = n;
    }

    /// Forward transform of `p` into `out` (normalised by `max |h|`, mean and
    /// tilt removed). Returns the state; `valid` false if unusable.
    fn spectrum_into(
        &mut self,
        p: &Profile<'_>,
        params: &AnalysisParams,
        out: &mut SpectrumState,
    ) -> f64 {
        let h = p.heights_m;
        let n = h.len();
        out.valid = false;
        out.n = n;
        out.circumference_m = p.circumference_m;
        out.band = None;
        out.noise_var = 0.0;
        if n < MIN_SAMPLES
            || !(p.circumference_m > 0.0 && p.circumference_m.is_finite())
            || h.iter().any(|v| !v.is_finite())
        {
            return 0.0;
        }
        self.ensure(n);
        let scale = h.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if !(scale > 0.0) {
            return 0.0;
        }
        let inv = 1.0 / scale;
        let inv = if inv.is_finite() { inv } else { return 0.0 };
        let mean: f64 = h.iter().map(|v| v * inv).sum::<f64>() / n as f64;
        for (yi, &hi) in self.y.iter_mut().zip(h) {
            *yi = hi * inv - mean;
        }
        self.fft_in.copy_from_slice(&self.y);
        out.bins.resize(n / 2 + 1, Complex64::new(0.0, 0.0));
        let Some(r2c) = self.r2c.as_ref() else {
            return 0.0;
        };
        if r2c
            .process_with_scratch(&mut self.fft_in, &mut out.bins, &mut self.scratch)
            .is_err()
        {
            return 0.0;
        }
        for b in out.bins.iter_mut().take(params.tilt_harmonics + 1) {
            *b = Complex64::new(0.0, 0.0);
        }
        out.band = ripple_band(
            n,
            p.circumference_m,
            params.tilt_harmonics,
            params.min_wavelength_m,
            params.max_wavelength_m,
            params.min_samples_per_wavelength,
        );
        let k_hi = out.band.map_or(n / 4, |b| b.1);
        // Fallback dof: the MAD is ~37% efficient for a Gaussian.
        let (nv, dof) = noise_var_from_spectrum(&out.bins, n, k_hi, &mut self.real_scratch)
            .unwrap_or_else(|| {
                (
                    noise_var_from_differences(&self.y, &mut self.real_scratch),
                    0.3 * n as f64,
                )
            });
        out.noise_var = nv.max(NOISE_FLOOR_REL * NOISE_FLOOR_REL);
        out.noise_dof = dof;
        out.valid = true;
        scale
    }

    /// Analyse one rotation.
    pub fn analyze(&mut self, p: &Profile<'_>, params: &AnalysisParams) -> RotationMetrics {
        let mut state = std::mem::take(&mut self.last);
        let m = self.analyze_with_state(p, params, &mut state);
        self.last = state;
        m
    }

    pub(crate) fn analyze_with_state(
        &mut self,
        p: &Profile<'_>,
        params: &AnalysisParams,
        st: &mut SpectrumState,
    ) -> RotationMetrics {
        let mut m = RotationMetrics::default();
        let scale = self.spectrum_into(p, params, st);
        if !st.valid {
            m.input_ok = st.n >= MIN_SAMPLES
                && p.circumference_m > 0.0
                && p.circumference_m.is_finite()
                && p.heights_m.iter().all(|v| v.is_finite());
            return m;
        }
        m.input_ok = true;
        m.noise_floor_m = finite_or_zero(st.noise_var.sqrt() * scale);
        let Some((lo, hi)) = st.band else { return m };
        m.band = Some((lo as u32, hi as u32));
        let n = st.n;
        let nf = n as f64;
        let c = p.circumference_m;
        // The pattern test: the most significant band line against the
        // bed's own continuum (`background`), or against the white floor
        // when the spectrum is too short for a continuum fit.
        for (p, b) in self.power.iter_mut().zip(st.bins.iter()) {
            *p = b.norm_sqr();
        }
        let fit_hi = (n / 2).saturating_sub(1);
        let k_fit = params.tilt_harmonics + 1;
        let continuum = match params.pattern_background {
            crate::PatternBackground::Continuum => fit_continuum(
                &self.power,
                &self.ln_k,
                k_fit,
                fit_hi,
                None,
                &mut self.continuum,
            ),
            crate::PatternBackground::WhiteFloor => None,
        };
        let line = continuum.as_ref().and_then(|c| {
            line_test(
                &self.power,
                &self.ln_k,
                c,
                lo,
                hi,
                params.pattern_false_alarm,
                &mut self.continuum,
            )
        });
        let (kpk, score, ratio) = match line {
            Some(l) => (l.dominant_bin, l.score, l.ratio),
            None => {
                let (k, pmax) = (lo..=hi)
                    .map(|k| (k, self.power[k]))
                    .max_by(|a, b| a.1.total_cmp(&b.1))
                    .unwrap_or((lo, 0.0));
                let t = pmax / (nf * st.noise_var);
                (k, peak_tail_score(t, hi - lo + 1, st.noise_dof), t)
            }
        };
        let pmax = self.power[kpk];
        // The line's power over the white floor: what crest detection's
        // noise budget is set by.
        let t = pmax / (nf * st.noise_var);
        m.peak_power_ratio = finite_or_zero(ratio);
        m.detection_score = score;
        m.background_ln_slope = continuum
            .as_ref()
            .map(|c| c.ln_power(self.ln_k[kpk] + 0.05) - c.ln_power(self.ln_k[kpk] - 0.05))
            .map(|d| finite_or_zero(d / 0.1));
        // Amplitude of the strongest band line: |X_k| = A N / 2 for an
        // on-bin sinusoid of amplitude A (profile scaled by 1/scale). Off
        // bin, its power splits between two bins; adding the larger
        // neighbour's keeps the estimate within 0.9-1.0 A at any offset.
        let neighbour = self.power[kpk - 1].max(self.power[kpk + 1]);
        let line_amplitude_m = 2.0 * (pmax + neighbour).sqrt() / nf * scale;
        m.line_amplitude_m = finite_or_zero(line_amplitude_m);
        if line_amplitude_m < params.min_pattern_amplitude_m {
            // Below a user's amplitude floor the line is not evidence of a
            // pattern, for the onset detector either.
            m.detection_score = 0.0;
        }
        m.pattern = m.detection_score > -params.pattern_false_alarm.clamp(1e-300, 1.0).ln()
            && line_amplitude_m >= params.min_pattern_amplitude_m;
        if !m.pattern {
            return m;
        }
        let (xm, x0, xp) = (st.bins[kpk - 1], st.bins[kpk], st.bins[kpk + 1]);
        let coarse = match params.peak_estimator {
            PeakEstimator::Quinn2 => kpk as f64 + quinn2_offset(xm, x0, xp),
            _ => kpk as f64 + candan_offset(xm, x0, xp, n),
        };
        // Low-passed, tilt-free profile for the ML refinement and the
        // Fourier amplitude (cutoff `crest_lowpass_harmonics` x k0: flat
        // across the peak, so it neither biases nor widens it).
        let kc = (params.crest_lowpass_harmonics * kpk as f64).max(2.0);
        let gain = |k: f64| (-0.5 * (k / kc).powi(2)).exp();
        fill_gaussian(&mut self.gains_c, 0.0, kc, params.tilt_harmonics);
        for (o, (&b, &g)) in self
            .spec_tmp
            .iter_mut()
            .zip(st.bins.iter().zip(self.gains_c.iter()))
        {
            *o = b * g;
        }
        self.spec_tmp[0].im = 0.0;
        if n.is_multiple_of(2) {
            self.spec_tmp[n / 2].im = 0.0;
        }
        let Some(c2r) = self.c2r.as_ref() else {
            return m;
        };
        if c2r
            .process_with_scratch(&mut self.spec_tmp, &mut self.z, &mut self.scratch)
            .is_err()
        {
            return m;
        }
        for v in self.z.iter_mut() {
            *v /= nf;
        }
        let iters = match params.peak_estimator {
            PeakEstimator::MaximumLikelihood => params.ml_iterations,
            _ => 0,
        };
        // The low-passed profile has no content above ~5 kc, so the line fit
        // runs on every d-th sample (d divides N, N/d >= 10 kc): the DTFT of
        // the decimated record equals the full one over d, alias-free.
        let dmax = (nf / (10.0 * kc)).floor().max(1.0) as usize;
        let d = (1..=dmax).rev().find(|d| n.is_multiple_of(*d)).unwrap_or(1);
        self.zdec.clear();
        self.zdec.extend(self.z.iter().step_by(d));
        let (k_hat, line_amp) = fit_line(&self.zdec, coarse, iters);
        let k_hat = if k_hat.is_finite() {
            k_hat.clamp(lo as f64 - 0.5, hi as f64 + 0.5)
        } else {
            kpk as f64
        };
        m.fft_wavenumber = Some(k_hat);
        m.fft_wavelength_m = Some(c / k_hat);
        let fa = line_amp / gain(k_hat);
        m.fourier_amplitude_m = Some(finite_or_zero(fa * scale));

        let mut count = 0usize;
        let dx = c / nf;
        if params.crest_methods {
            // Detection low-pass: `crest_lowpass_harmonics` x k0 when the SNR
            // allows, narrower (down to 1.5 k0) when it does not. With noise
            // sigma per sample the low-passed noise has variance
            // `sigma^2 1.77 kc / N`, and a line of per-bin SNR `t` has
            // amplitude `2 sigma sqrt(t / N)`; `kc <= t / 7` keeps a crest
            // of twice that amplitude at least 8 noise sigmas high.
            let lo_det = (1.5 * kpk as f64).min(kc);
            let kc_det = (t / 7.0).max(lo_det).min(kc).max(2.0);
            fill_gaussian(&mut self.gains_d, 0.0, kc_det, params.tilt_harmonics);
            // ... and a Gaussian high-pass at a third of the dominant
            // wavenumber: a periodic pattern has nothing there, but a patch
            // of positive bumps has a broad low-wavenumber "mound", and
            // removing the run-out bins from that mound leaves broad humps
            // elsewhere on the track that would be taken for crests.
            let k_hp = kpk as f64 / 3.0;
            for (k, g) in self.gains_d.iter_mut().enumerate() {
                *g *= -(-0.5 * (k as f64 / k_hp).powi(2)).exp_m1();
            }
            let noise_var_det;
            {
                let mut gd2 = 0.0;
                for (k, (o, &b)) in self.spec_tmp.iter_mut().zip(st.bins.iter()).enumerate() {
                    let g = self.gains_d[k];
                    *o = b * (g / nf);
                    let wgt = if k == 0 || (n.is_multiple_of(2) && k == n / 2) {
                        1.0
                    } else {
                        2.0
                    };
                    gd2 += wgt * g * g;
                }
                self.spec_tmp[0].im = 0.0;
                if n.is_multiple_of(2) {
                    self.spec_tmp[n / 2].im = 0.0;
                }
                if c2r
                    .process_with_scratch(&mut self.spec_tmp, &mut self.zd, &mut self.scratch)
                    .is_err()
                {
                    return m;
                }
                noise_var_det = st.noise_var * gd2 / nf;
            }
            let zdet: &[f64] = &self.zd;
            let hyst = params.crest_hysteresis_sigmas * noise_var_det.sqrt();
            let crests = detect_crests(
                zdet,
                hyst,
                params.crest_min_relative_height,
                params.crest_min_prominence_fraction,
                Some(k_hat.round().max(1.0) as usize),
            );
            // Heights on a sharper profile: the detection low-pass rounds
            // steep crests. Sharp (`crest_height_smoothing_m`) when the noise
            // allows, smoother when not: the sharper profile's noise
            // (`sigma^2 1.77 kh / N`) is kept below 2% of the median crest
            // height, since the crest top is a maximum over noisy samples.
            let mut hs: Vec<f64> = crests.iter().map(|cr| cr.height).collect();
            hs.sort_by(f64::total_cmp);
            let h_med = hs.get(hs.len() / 2).copied().unwrap_or(0.0);
            let kh_noise = nf * (0.02 * h_med).powi(2) / (st.noise_var * 1.77);
            let kh_sharp = if params.crest_height_smoothing_m > 0.0 {
                c / (2.0 * std::f64::consts::PI * params.crest_height_smoothing_m)
            } else {
                f64::INFINITY
            };
            let kh = kh_sharp.min(kh_noise).max(kc_det);
            fill_gaussian(&mut self.gains_o, 0.0, kh, params.tilt_harmonics);
            for ((o, &b), &g) in self
                .spec_tmp
                .iter_mut()
                .zip(st.bins.iter())
                .zip(self.gains_o.iter())
            {
                *o = b * g;
            }
            self.spec_tmp[0].im = 0.0;
            if n.is_multiple_of(2) {
                self.spec_tmp[n / 2].im = 0.0;
            }
            let heights_ok = c2r
                .process_with_scratch(&mut self.spec_tmp, &mut self.zh, &mut self.scratch)
                .is_ok();
            // Search half-width: two standard deviations of the detection kernel.
            let w = (2.0 * nf / (2.0 * std::f64::consts::PI * kc_det))
                .ceil()
                .max(1.0) as i64;
            let zh = &self.zh;
            let inv_n = 1.0 / nf;
            let at = |i: i64| zh[i.rem_euclid(n as i64) as usize] * inv_n;
            // The crest on the sharper profile: its maximum within `w` samples
            // of the detected crest (the detection low-pass moves the crest of
            // an asymmetric ripple by up to about a kernel width).
            let top_in_window = |c0: usize| -> i64 {
                (-w..=w)
                    .map(|d| c0 as i64 + d)
                    .max_by(|&a, &b| at(a).total_cmp(&at(b)))
                    .unwrap_or(c0 as i64)
            };
            // Trough level: the sharper profile averaged over a quarter of the
            // window around the detected trough (troughs are flat or rounded).
            let wq = (w / 4).max(1);
            let floor = |t: usize| -> f64 {
                (-wq..=wq).map(|d| at(t as i64 + d)).sum::<f64>() / (2 * wq + 1) as f64
            };
            m.crest_heights_m = crests
                .iter()
                .map(|cr| {
                    let h = if heights_ok {
                        at(top_in_window(cr.index))
                            - 0.5 * (floor(cr.left_trough) + floor(cr.right_trough))
                    } else {
                        cr.height
                    };
                    finite_or_zero(h * scale)
                })
                .collect();
            // Sub-sample crest positions: Newton on the continuous band-limited
            // detection profile (its spectrum is known), from the parabolic
            // estimate, so the position has no sub-sample-phase error that would
            // leak into crest-tracking drift. (On the sharper profile the
            // rounded top of a ripple is flat within the noise over millimetres,
            // which makes positions noisier, not better.)
            let k_top = ((2.5 * kc_det).ceil() as usize).min(n / 2 - 1);
            self.zspec.clear();
            self.zspec
                .extend((0..=k_top).map(|k| st.bins[k] * self.gains_d[k]));
            let zspec = &self.zspec;
            m.crest_positions_m = crests
                .iter()
                .map(|cr| {
                    (refine_crest(zspec, params.tilt_harmonics + 1, n, cr.position) * dx)
                        .rem_euclid(c)
                })
                .collect();
            // Steep-face positions: on the sharper profile, the point of
            // extreme slope on each crest's steeper flank (the same flank for
            // every crest: the one steeper in the median). A steep face is a
            // much sharper feature than a rounded crest, so crest tracking
            // follows these.
            if heights_ok && !crests.is_empty() {
                let ni = n as i64;
                // central differences once, then plain indexing
                let zh = &self.zh;
                self.slope.clear();
                let half_inv = 0.5 / nf;
                self.slope.push((zh[1] - zh[n - 1]) * half_inv);
                self.slope
                    .extend(zh.windows(3).map(|w| (w[2] - w[0]) * half_inv));
                self.slope.push((zh[0] - zh[n - 2]) * half_inv);
                let sl = &self.slope;
                let slope = |i: i64| sl[i.rem_euclid(ni) as usize];
                // (position, extreme slope, half-maximum width in samples)
                let extreme = |from: usize, to: usize, down: bool| -> (f64, f64, usize) {
                    let len = (to as i64 - from as i64).rem_euclid(ni).max(1);
                    let sgn = if down { -1.0 } else { 1.0 };
                    let (mut bi, mut bv) = (from as i64, f64::MIN);
                    let mut idx = from % n;
                    for j in 0..=len {
                        let v = sgn * sl[idx];
                        if v > bv {
                            bv = v;
                            bi = from as i64 + j;
                        }
                        idx += 1;
                        if idx == n {
                            idx = 0;
                        }
                    }
                    let (a, b, cc) = (sgn * slope(bi - 1), bv, sgn * slope(bi + 1));
                    let den = a - 2.0 * b + cc;
                    let d = if den < 0.0 {
                        (0.5 * (a - cc) / den).clamp(-0.5, 0.5)
                    } else {
                        0.0
                    };
                    let mut width = 1;
                    for dir in [-1i64, 1] {
                        let mut i = bi + dir;
                        while width < n && sgn * slope(i) >= 0.5 * bv {
                            width += 1;
                            i += dir;
                        }
                    }
                    (bi as f64 + d, bv, width)
                };
                let down: Vec<(f64, f64, usize)> = crests
                    .iter()
                    .map(|cr| extreme(cr.index, cr.right_trough, true))
                    .collect();
                let up: Vec<(f64, f64, usize)> = crests
                    .iter()
                    .map(|cr| extreme(cr.left_trough, cr.index, false))
                    .collect();
                let mut ratio: Vec<f64> = down.iter().zip(&up).map(|(d, u)| d.1 - u.1).collect();
                ratio.sort_by(f64::total_cmp);
                let lee_down = ratio[ratio.len() / 2] >= 0.0;
                let pick = if lee_down { &down } else { &up };
                // Only when the slope peak is at least 4 samples wide (the
                // session's tracking also compares the consistency of faces
                // and crests, since an undersampled face made smooth by the
                // band limit still jumps by whole samples).
                let mut widths: Vec<usize> = pick.iter().map(|p| p.2).collect();
                widths.sort_unstable();
                let wmed = widths[widths.len() / 2] as f64;
                let resolved = wmed >= 4.0;
                if resolved {
                    m.steep_face_positions_m =
                        pick.iter().map(|p| (p.0 * dx).rem_euclid(c)).collect();
                }
            }
            count = crests.len();
            if count > 0 {
                m.ripple_count = Some(count as u32);
                m.amplitude_m = Some(m.crest_heights_m.iter().sum::<f64>() / count as f64);
            }
            m.mean_crest_spacing_m = mean_spacing(&m.crest_positions_m, c);
            m.crest_patch = crest_gap_patch(&m.crest_positions_m, c);
        }
        // Patch by windowed energy of the profile band-passed around the
        // dominant wavenumber (Gaussian in k, standard deviation a quarter of
        // it): the fundamental alone locates the pattern, and the narrow band
        // keeps the noise out of the envelope at low SNR.
        let bw = (0.25 * k_hat).max(2.0);
        let mut gb2 = 0.0;
        fill_gaussian(&mut self.gains_o, k_hat, bw, params.tilt_harmonics);
        for (k, (o, &b)) in self.spec_tmp.iter_mut().zip(st.bins.iter()).enumerate() {
            let g = self.gains_o[k];
            *o = b * (g / nf);
            let wgt = if k == 0 || (n.is_multiple_of(2) && k == n / 2) {
                1.0
            } else {
                2.0
            };
            gb2 += wgt * g * g;
        }
        self.spec_tmp[0].im = 0.0;
        if n.is_multiple_of(2) {
            self.spec_tmp[n / 2].im = 0.0;
        }
        let band_ok = c2r
            .process_with_scratch(&mut self.spec_tmp, &mut self.zb, &mut self.scratch)
            .is_ok();
        let noise_var_b = st.noise_var * gb2 / nf;
        let window = (params.patch_window_wavelengths * nf / k_hat)
            .round()
            .max(1.0) as usize;
        if band_ok
            && let Some(ep) = envelope_patch(
                &self.zb,
                window,
                noise_var_b,
                EnvelopeSettings {
                    fraction: params.patch_threshold_fraction,
                    noise_factor: params.patch_noise_factor,
                    full_coverage: params.patch_full_coverage,
                },
                &mut self.env,
                &mut self.real_scratch,
            )
        {
            m.energy_peak_position_m = Some(ep.peak_index as f64 * dx);
            m.patch = ep.extent.map(|(s, l)| Patch {
                start_m: (s * dx).rem_euclid(c),
                length_m: l * dx,
            });
        }
        m.wavelength_m = if m.patch.is_some() {
            m.mean_crest_spacing_m.or(m.fft_wavelength_m)
        } else if count > 0 {
            Some(c / count as f64)
        } else {
            m.fft_wavelength_m
        };
        m
    }

    /// Cross-correlation drift between two profiles (see [`crate::drift_xcorr`]).
    pub fn drift_xcorr(
        &mut self,
        prev: &Profile<'_>,
        next: &Profile<'_>,
        expected_wavelength_m: f64,
        params: &AnalysisParams,
    ) -> Option<f64> {
        let mut a = SpectrumState::default();
        let mut b = SpectrumState::default();
        self.spectrum_into(prev, params, &mut a);
        self.spectrum_into(next, params, &mut b);
        self.drift_between(&a, &b, expected_wavelength_m, params)
    }

    pub(crate) fn drift_between(
        &mut self,
        a: &SpectrumState,
        b: &SpectrumState,
        expected_wavelength_m: f64,
        params: &AnalysisParams,
    ) -> Option<f64> {
        if !a.valid || !b.valid || a.n != b.n {
            return None;
        }
        let c = a.circumference_m;
        if !((b.circumference_m - c).abs() <= 1e-9 * c)
            || !(expected_wavelength_m > 0.0)
            || !expected_wavelength_m.is_finite()
        {
            return None;
        }
        let (lo, hi) = a.band?;
        let n = a.n;
        self.ensure(n);
        let nf = n as f64;
        let gate = params.drift_bin_snr_gate.max(0.0);
        self.cross.clear();
        for v in self.spec_tmp.iter_mut() {
            *v = Complex64::new(0.0, 0.0);
        }
        for k in lo..=hi {
            let (x, y) = (a.bins[k], b.bins[k]);
            if x.norm_sqr() > gate * nf * a.noise_var && y.norm_sqr() > gate * nf * b.noise_var {
                let cr = x.conj() * y;
                self.cross.push((k, cr));
                self.spec_tmp[k] = cr;
            }
        }
        if self.cross.is_empty() {
            return None;
        }
        let c2r = self.c2r.as_ref()?;
        c2r.process_with_scratch(&mut self.spec_tmp, &mut self.z, &mut self.scratch)
            .ok()?;
        let dx = c / nf;
        let max_lag = (0.5 * expected_wavelength_m / dx).floor().max(1.0) as usize;
        let tau = refine_xcorr(&self.cross, &self.z, max_lag, params.drift_subsample)?;
        let d = tau * dx;
        d.is_finite().then_some(d)
    }
}

/// Two Newton steps towards the maximum of the band-limited periodic
/// signal with half-spectrum `zs` (bins `k_from..zs.len()`), from `x0`
/// samples. Falls back to `x0` if the curvature is not that of a maximum
/// or the result moves more than one sample.
fn refine_crest(zs: &[Complex64], k_from: usize, n: usize, x0: f64) -> f64 {
    let nf = n as f64;
    let mut x = x0;
    for _ in 0..2 {
        let w0 = 2.0 * std::f64::consts::PI / nf;
        let a = w0 * x;
        let step = Complex64::new(a.cos(), a.sin());
        let mut ph = Complex64::new(0.0, a * k_from as f64).exp();
        let (mut d1, mut d2) = (0.0, 0.0);
        for (k, zk) in zs.iter().enumerate().skip(k_from) {
            let w = w0 * k as f64;
            let e = *zk * ph;
            d1 -= w * e.im;
            d2 -= w * w * e.re;
            ph *= step;
        }
        if !(d2 < 0.0) {
            return x0;
        }
        let dx = -d1 / d2;
        if !dx.is_finite() || dx.abs() > 1.0 {
            return x0;
        }
        x += dx;
    }
    if (x - x0).abs() <= 1.0 { x } else { x0 }
}

/// `out[k] = exp(-((k - center) / sigma)^2 / 2)` for `k > tilt`, 0 for
/// `k <= tilt` and beyond 25 sigma (below 1e-135); by the recurrence `G(k+1) = G(k) r_k`,
/// `r_{k+1} = r_k q` (multiplications only; one `exp` per call instead of
/// one per bin). An infinite sigma gives all ones.
fn fill_gaussian(out: &mut [f64], center: f64, sigma: f64, tilt: usize) {
    out.iter_mut().for_each(|g| *g = 0.0);
    let len = out.len();
    if !(sigma > 0.0) {
        return;
    }
    if sigma.is_infinite() {
        out.iter_mut().skip(tilt + 1).for_each(|g| *g = 1.0);
        return;
    }
    let sigma = sigma.max(0.5);
    let lo = ((center - 25.0 * sigma).ceil().max(0.0) as usize).max(tilt + 1);
    let hi = ((center + 25.0 * sigma).floor().max(0.0) as usize).min(len.saturating_sub(1));
    if lo > hi || lo >= len {
        return;
    }
    let d0 = lo as f64 - center;
    let mut g = (-0.5 * (d0 / sigma).powi(2)).exp();
    let mut r = (-(2.0 * d0 + 1.0) / (2.0 * sigma * sigma)).exp();
    let q = (-1.0 / (sigma * sigma)).exp();
    for o in &mut out[lo..=hi] {
        *o = g;
        g *= r;
        r *= q;
    }
}

fn finite_or_zero(v: f64) -> f64 {
    if v.is_finite() { v } else { 0.0 }
}

fn mean_spacing(crests_m: &[f64], c: f64) -> Option<f64> {
    let k = crests_m.len();
    if k < 2 {
        return None;
    }
    let gaps: Vec<f64> = (0..k)
        .map(|i| {
            if i + 1 < k {
                crests_m[i + 1] - crests_m[i]
            } else {
                crests_m[0] + c - crests_m[i]
            }
        })
        .collect();
    let mut sorted = gaps.clone();
    sorted.sort_by(f64::total_cmp);
    let med = sorted[(k - 1) / 2];
    let kept: Vec<f64> = gaps.into_iter().filter(|g| *g <= 1.5 * med).collect();
    if kept.is_empty() {
        return None;
    }
    let s = kept.iter().sum::<f64>() / kept.len() as f64;
    s.is_finite().then_some(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaussian_recurrence_matches_exp() {
        let mut g = vec![0.0; 2049];
        for &(c, s) in &[(0.0, 80.0), (30.0, 7.5), (500.0, 2.0), (0.0, 0.7)] {
            fill_gaussian(&mut g, c, s, 2);
            for (k, &v) in g.iter().enumerate() {
                let d = (k as f64 - c) / s.max(0.5);
                let want = if k <= 2 || d.abs() > 25.0 {
                    0.0
                } else {
                    (-0.5 * d * d).exp()
                };
                assert!(
                    (v - want).abs() <= 1e-12 + 1e-9 * want,
                    "k {k} c {c} s {s}: {v} vs {want}"
                );
            }
        }
        fill_gaussian(&mut g, 0.0, f64::INFINITY, 2);
        assert!(g[..3].iter().all(|v| *v == 0.0) && g[3..].iter().all(|v| *v == 1.0));
        fill_gaussian(&mut g, 0.0, f64::NAN, 2);
        assert!(g.iter().all(|v| *v == 0.0));
    }
}
