//! Synthetic bed profiles with known truth, deterministic from a seed.
//!
//! Ripple shape (`Shape::Asymmetric`): each ripple is a gentle stoss rise
//! and a steep lee drop, both raised-cosine flanks, separated by flat
//! troughs. The lee flank's width is set so its steepest slope is
//! `tan(lee_slope_deg)` (angle-of-repose faces near 30-35 degrees), the flat
//! part takes `flat_fraction` of the spacing, the stoss the rest. By
//! default the steep face is downstream (`lee_forward`), as for ripples
//! pushed forward by the wheel. `Shape::Sinusoid` (with optional
//! harmonics) is the textbook case for the Cramer-Rao tests; its wavenumber
//! may be fractional.
//!
//! On top: a patch (ripples only inside `[start, start + length)`),
//! spacing jitter and amplitude spread (drawn once per session, because
//! ripples persist), once-per-rotation tilt (table run-out, k = 1 and 2),
//! white Gaussian noise (drawn per rotation), drift per rotation, growth,
//! and merges (a ripple's height ramps to zero over `decay_rotations`
//! rotations and it is gone from `rotation` on).
//!
//! The PRNG is SplitMix64 (Steele, Lea, Flood 2014), normal deviates by
//! Box-Muller; both written here to avoid a dependency.

use crate::patch::Patch;
use crate::spectrum::dtft;
use std::f64::consts::PI;

/// SplitMix64 generator.
#[derive(Debug, Clone)]
pub struct SplitMix64 {
    state: u64,
    spare: Option<f64>,
}

impl SplitMix64 {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        Self {
            state: seed,
            spare: None,
        }
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in the open interval `(0, 1)`.
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// Standard normal deviate (Box-Muller, the second value cached).
    pub fn gaussian(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let (u1, u2) = (self.uniform(), self.uniform());
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (2.0 * PI * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}

/// Mix a seed with a stream index (for per-rotation noise).
pub fn sub_seed(seed: u64, stream: u64) -> u64 {
    SplitMix64::new(seed ^ stream.wrapping_mul(0xD1B5_4A32_D192_ED03)).next_u64()
}

/// Ripple shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// `A cos(phase) + sum_h harmonics[h-2] A cos(h phase)`, `h = 2..=5`.
    Sinusoid {
        /// Relative amplitudes of harmonics 2 to 5.
        harmonics: [f64; 4],
    },
    /// Asymmetric ripples with flat troughs.
    Asymmetric {
        /// Steepest slope of the lee face, degrees.
        lee_slope_deg: f64,
        /// Fraction of each spacing that is flat.
        flat_fraction: f64,
        /// The steep face is downstream (towards larger x).
        lee_forward: bool,
    },
}

impl Shape {
    /// Typical washboard ripple: 32 degree lee face, 40% flat, lee downstream.
    pub fn washboard() -> Self {
        Shape::Asymmetric {
            lee_slope_deg: 32.0,
            flat_fraction: 0.4,
            lee_forward: true,
        }
    }
}

/// One rotation's profile description.
#[derive(Debug, Clone, PartialEq)]
pub struct RippleConfig {
    /// Samples per rotation.
    pub n_samples: usize,
    /// Track length, metres.
    pub circumference_m: f64,
    /// Ripple shape.
    pub shape: Shape,
    /// Ripples per circumference at full coverage (rounded for `Asymmetric`).
    pub wavenumber: f64,
    /// Sinusoid: semi-amplitude; asymmetric: crest height above the flat, metres.
    pub amplitude_m: f64,
    /// Position of the first crest, metres.
    pub phase_m: f64,
    /// `(start_m, length_m)`: ripples only there (asymmetric shape only).
    pub patch: Option<(f64, f64)>,
    /// White noise per sample, metres.
    pub noise_sigma_m: f64,
    /// Amplitude of the once-per-rotation (k = 1) run-out, metres.
    pub tilt_m: f64,
    /// Amplitude of the k = 2 run-out, metres.
    pub tilt2_m: f64,
    /// Standard deviation of crest displacement, fraction of the spacing.
    pub spacing_jitter: f64,
    /// Standard deviation of crest height, fraction of the amplitude.
    pub amplitude_spread: f64,
}

impl Default for RippleConfig {
    /// 4096 samples on a 1 m diameter table (C = pi m), 20 washboard
    /// ripples 5 mm high, 0.2 mm noise, 2 mm run-out; no patch, jitter, spread.
    fn default() -> Self {
        Self {
            n_samples: 4096,
            circumference_m: PI,
            shape: Shape::washboard(),
            wavenumber: 20.0,
            amplitude_m: 0.005,
            phase_m: 0.1,
            patch: None,
            noise_sigma_m: 0.0002,
            tilt_m: 0.002,
            tilt2_m: 0.0005,
            spacing_jitter: 0.0,
            amplitude_spread: 0.0,
        }
    }
}

/// What the generator put in one rotation.
#[derive(Debug, Clone, PartialEq)]
pub struct RotationTruth {
    /// Number of ripples present.
    pub count: u32,
    /// Wavenumber at full coverage, cycles per circumference.
    pub wavenumber: f64,
    /// Crest positions, metres, increasing, in `[0, C)`.
    pub crest_positions_m: Vec<f64>,
    /// Crest heights above the adjacent troughs, metres.
    pub crest_heights_m: Vec<f64>,
    /// Mean crest height above the troughs, metres.
    pub amplitude_m: f64,
    /// Amplitude of the noise-free, tilt-free profile's component at the wavenumber.
    pub fourier_amplitude_m: f64,
    /// Patch extent, if any.
    pub patch: Option<Patch>,
    /// Cumulative drift applied, metres.
    pub shift_m: f64,
    /// Noise per sample, metres.
    pub noise_sigma_m: f64,
}

#[derive(Debug, Clone, Copy)]
struct Ripple {
    crest_m: f64,
    height_m: f64,
}

fn draw_ripples(cfg: &RippleConfig, rng: &mut SplitMix64) -> Vec<Ripple> {
    let c = cfg.circumference_m;
    let k = cfg.wavenumber.round().max(1.0) as usize;
    let lambda = c / k as f64;
    let mut v: Vec<Ripple> = (0..k)
        .map(|i| {
            let j = cfg.spacing_jitter * rng.gaussian();
            let s = cfg.amplitude_spread * rng.gaussian();
            Ripple {
                crest_m: (cfg.phase_m + (i as f64 + j) * lambda).rem_euclid(c),
                height_m: cfg.amplitude_m * (1.0 + s).max(0.1),
            }
        })
        .collect();
    if let Some((start, len)) = cfg.patch {
        v.retain(|r| (r.crest_m - start).rem_euclid(c) < len);
    }
    v
}

fn render(cfg: &RippleConfig, ripples: &[Ripple], shift_m: f64, amp_factor: f64, out: &mut [f64]) {
    let n = out.len();
    let c = cfg.circumference_m;
    let dx = c / n as f64;
    out.iter_mut().for_each(|v| *v = 0.0);
    match cfg.shape {
        Shape::Sinusoid { harmonics } => {
            let a = cfg.amplitude_m * amp_factor;
            for (i, o) in out.iter_mut().enumerate() {
                let ph = 2.0 * PI * cfg.wavenumber * (i as f64 * dx - cfg.phase_m - shift_m) / c;
                let mut v = ph.cos();
                for (h, r) in harmonics.iter().enumerate() {
                    v += r * ((h as f64 + 2.0) * ph).cos();
                }
                *o = a * v;
            }
        }
        Shape::Asymmetric {
            lee_slope_deg,
            flat_fraction,
            lee_forward,
        } => {
            let lambda = c / cfg.wavenumber.round().max(1.0);
            let body = (1.0 - flat_fraction.clamp(0.0, 0.95)) * lambda;
            let tan = lee_slope_deg.clamp(1.0, 89.0).to_radians().tan();
            for r in ripples {
                let h = r.height_m * amp_factor;
                if h <= 0.0 {
                    continue;
                }
                let lee = (PI * h / (2.0 * tan)).min(0.45 * body).max(dx);
                let stoss = (body - lee).max(0.05 * lambda);
                let (up, down) = if lee_forward {
                    (stoss, lee)
                } else {
                    (lee, stoss)
                };
                let crest = r.crest_m + shift_m;
                let i0 = ((crest - up) / dx).ceil() as i64;
                let i1 = ((crest + down) / dx).floor() as i64;
                for i in i0..=i1 {
                    let s = i as f64 * dx - crest;
                    let w = if s < 0.0 { up } else { down };
                    let v = 0.5 * h * (1.0 + (PI * s / w).cos());
                    let idx = i.rem_euclid(n as i64) as usize;
                    if v > out[idx] {
                        out[idx] = v;
                    }
                }
            }
        }
    }
}

fn truth_for(
    cfg: &RippleConfig,
    ripples: &[Ripple],
    shift_m: f64,
    amp_factor: f64,
    clean: &[f64],
) -> RotationTruth {
    let c = cfg.circumference_m;
    let n = clean.len();
    let (mut pos, heights): (Vec<f64>, Vec<f64>) = match cfg.shape {
        Shape::Sinusoid { .. } => {
            let k = cfg.wavenumber.round().max(1.0) as usize;
            let l = c / cfg.wavenumber;
            let a = 2.0 * cfg.amplitude_m * amp_factor;
            (
                (0..k)
                    .map(|i| (cfg.phase_m + shift_m + i as f64 * l).rem_euclid(c))
                    .collect(),
                vec![a; k],
            )
        }
        Shape::Asymmetric { .. } => ripples
            .iter()
            .filter(|r| r.height_m * amp_factor > 0.0)
            .map(|r| ((r.crest_m + shift_m).rem_euclid(c), r.height_m * amp_factor))
            .unzip(),
    };
    let mut order: Vec<usize> = (0..pos.len()).collect();
    order.sort_by(|&a, &b| pos[a].total_cmp(&pos[b]));
    let heights: Vec<f64> = order.iter().map(|&i| heights[i]).collect();
    pos = order.iter().map(|&i| pos[i]).collect();
    let mean: f64 = clean.iter().sum::<f64>() / n.max(1) as f64;
    let centred: Vec<f64> = clean.iter().map(|v| v - mean).collect();
    let fa = if n > 0 {
        2.0 * dtft(&centred, cfg.wavenumber).norm() / n as f64
    } else {
        0.0
    };
    let count = pos.len() as u32;
    let amplitude = if count > 0 {
        heights.iter().sum::<f64>() / count as f64
    } else {
        0.0
    };
    RotationTruth {
        count,
        wavenumber: cfg.wavenumber,
        crest_positions_m: pos,
        crest_heights_m: heights,
        amplitude_m: amplitude,
        fourier_amplitude_m: fa,
        patch: cfg.patch.map(|(s, l)| Patch {
            start_m: (s + shift_m).rem_euclid(c),
            length_m: l,
        }),
        shift_m,
        noise_sigma_m: cfg.noise_sigma_m,
    }
}

fn add_noise_and_tilt(cfg: &RippleConfig, rng: &mut SplitMix64, out: &mut [f64]) {
    let n = out.len() as f64;
    for (i, o) in out.iter_mut().enumerate() {
        let ph = 2.0 * PI * i as f64 / n;
        *o += cfg.tilt_m * (ph + 0.7).cos()
            + cfg.tilt2_m * (2.0 * ph + 1.9).cos()
            + cfg.noise_sigma_m * rng.gaussian();
    }
}

/// One rotation with its truth.
pub fn generate_rotation(cfg: &RippleConfig, seed: u64) -> (Vec<f64>, RotationTruth) {
    let mut rng = SplitMix64::new(seed);
    let ripples = draw_ripples(cfg, &mut rng);
    let mut h = vec![0.0; cfg.n_samples];
    render(cfg, &ripples, 0.0, 1.0, &mut h);
    let truth = truth_for(cfg, &ripples, 0.0, 1.0, &h);
    add_noise_and_tilt(cfg, &mut rng, &mut h);
    (h, truth)
}

/// Growth of the pattern: amplitude factor 0 before `start_rotation`, then
/// `min(1, initial_fraction * exp(rate_per_rotation * (r - start)))`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Growth {
    /// First rotation with ripples.
    pub start_rotation: u32,
    /// Amplitude factor at the start.
    pub initial_fraction: f64,
    /// Exponential growth rate of the amplitude, per rotation.
    pub rate_per_rotation: f64,
}

impl Growth {
    /// Amplitude factor at rotation `r`.
    pub fn factor(&self, r: u32) -> f64 {
        if r < self.start_rotation {
            0.0
        } else {
            (self.initial_fraction
                * (self.rate_per_rotation * f64::from(r - self.start_rotation)).exp())
            .min(1.0)
        }
    }
}

/// A ripple that disappears (asymmetric shape only).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Merge {
    /// First rotation without the ripple.
    pub rotation: u32,
    /// Index of the ripple in generation order (before any patch filter).
    pub ripple: usize,
    /// Rotations over which its height ramps down linearly before it goes.
    pub decay_rotations: u32,
}

/// A synthetic session.
#[derive(Debug, Clone, PartialEq)]
pub struct SessionConfig {
    /// The per-rotation description (noise redrawn every rotation).
    pub ripple: RippleConfig,
    /// Number of rotations, numbered from 0.
    pub rotations: u32,
    /// Pattern drift per rotation, metres, forward positive.
    pub drift_m_per_rotation: f64,
    /// Growth schedule; `None` for a saturated pattern throughout.
    pub growth: Option<Growth>,
    /// Ripples that disappear.
    pub merges: Vec<Merge>,
    /// Rotation period, seconds.
    pub period_s: f64,
    /// Seed.
    pub seed: u64,
}

/// One rotation of a synthetic session.
#[derive(Debug, Clone, PartialEq)]
pub struct SyntheticRotation {
    /// Rotation number.
    pub rotation: u32,
    /// Heights, metres.
    pub heights_m: Vec<f64>,
    /// Truth.
    pub truth: RotationTruth,
}

/// Generate a session.
pub fn generate_session(cfg: &SessionConfig) -> Vec<SyntheticRotation> {
    let mut rng = SplitMix64::new(cfg.seed);
    let all = {
        let mut c = cfg.ripple.clone();
        c.patch = None;
        draw_ripples(&c, &mut rng)
    };
    let c = cfg.ripple.circumference_m;
    let in_patch = |r: &Ripple| {
        cfg.ripple
            .patch
            .is_none_or(|(s, l)| (r.crest_m - s).rem_euclid(c) < l)
    };
    let mut out = Vec::with_capacity(cfg.rotations as usize);
    for r in 0..cfg.rotations {
        let ripples: Vec<Ripple> = all
            .iter()
            .enumerate()
            .filter(|(_, rp)| in_patch(rp))
            .filter_map(|(i, rp)| {
                let mut f = 1.0;
                for m in cfg.merges.iter().filter(|m| m.ripple == i) {
                    if r >= m.rotation {
                        return None;
                    }
                    let left = m.rotation - r; // rotations until it is gone
                    if left <= m.decay_rotations {
                        f = f64::from(left) / f64::from(m.decay_rotations + 1);
                    }
                }
                Some(Ripple {
                    crest_m: rp.crest_m,
                    height_m: rp.height_m * f,
                })
            })
            .collect();
        let amp = cfg.growth.map_or(1.0, |g| g.factor(r));
        let shift = cfg.drift_m_per_rotation * f64::from(r);
        let mut h = vec![0.0; cfg.ripple.n_samples];
        render(&cfg.ripple, &ripples, shift, amp, &mut h);
        let mut truth = truth_for(&cfg.ripple, &ripples, shift, amp, &h);
        if amp == 0.0 {
            truth.count = 0;
            truth.crest_positions_m.clear();
            truth.crest_heights_m.clear();
        }
        let mut nrng = SplitMix64::new(sub_seed(cfg.seed, u64::from(r) + 1));
        add_noise_and_tilt(&cfg.ripple, &mut nrng, &mut h);
        out.push(SyntheticRotation {
            rotation: r,
            heights_m: h,
            truth,
        });
    }
    out
}

/// A bed's red background: Gaussian, periodic, power spectrum `k^slope`
/// for `k = 1..N/2` (`slope` 0 is white, -2 a random walk's, -3 smoother
/// still), scaled to exactly `rms_m`. Deterministic from the seed. This is
/// the texture of a real bed below onset (grains, footprints, the
/// unevenness of a filled track), which a white-noise test takes for a
/// pattern.
pub fn red_background(n_samples: usize, rms_m: f64, slope: f64, seed: u64) -> Vec<f64> {
    let n = n_samples;
    if n < 4 || !(rms_m > 0.0) || !slope.is_finite() {
        return vec![0.0; n];
    }
    let mut rng = SplitMix64::new(seed);
    let mut planner = realfft::RealFftPlanner::<f64>::new();
    let c2r = planner.plan_fft_inverse(n);
    let mut spec = c2r.make_input_vec();
    for (k, b) in spec.iter_mut().enumerate() {
        if k == 0 || 2 * k >= n {
            continue;
        }
        let a = (k as f64).powf(0.5 * slope);
        *b = realfft::num_complex::Complex64::new(a * rng.gaussian(), a * rng.gaussian());
    }
    let mut out = c2r.make_output_vec();
    if c2r.process(&mut spec, &mut out).is_err() {
        return vec![0.0; n];
    }
    let ms = out.iter().map(|v| v * v).sum::<f64>() / n as f64;
    let f = if ms > 0.0 { rms_m / ms.sqrt() } else { 0.0 };
    out.iter_mut().for_each(|v| *v *= f);
    out
}

/// A shoulder: a Gaussian bump of `height_m` (standard deviation
/// `width_m`) added on the stoss flank of every second crest of `truth`,
/// `offset_fraction` of the crest spacing upstream of the crest. Returns
/// how many were added. The crest count is unchanged: a shoulder is part
/// of its ripple.
pub fn add_shoulders(
    heights_m: &mut [f64],
    truth: &RotationTruth,
    circumference_m: f64,
    height_m: f64,
    width_m: f64,
    offset_fraction: f64,
) -> usize {
    let n = heights_m.len();
    let k = truth.crest_positions_m.len();
    if n == 0 || k == 0 || !(width_m > 0.0) || !(circumference_m > 0.0) {
        return 0;
    }
    let dx = circumference_m / n as f64;
    let spacing = circumference_m / k as f64;
    let mut added = 0;
    for &crest in truth.crest_positions_m.iter().step_by(2) {
        let x0 = crest - offset_fraction * spacing;
        let reach = (5.0 * width_m / dx).ceil() as i64;
        let i0 = (x0 / dx).round() as i64;
        for i in i0 - reach..=i0 + reach {
            let d = (i as f64 * dx - x0) / width_m;
            heights_m[i.rem_euclid(n as i64) as usize] += height_m * (-0.5 * d * d).exp();
        }
        added += 1;
    }
    added
}

/// A bed as it is measured: red texture, run-out, white profiler noise,
/// and optionally washboard ripples with shoulders. Every default is on
/// its field.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredBed {
    /// Samples per profile. Default 4096.
    pub n_samples: usize,
    /// Track length, metres. Default 4.46 (a 1.42 m diameter table).
    pub circumference_m: f64,
    /// Rms of the red texture, metres. Default 0.001.
    pub background_rms_m: f64,
    /// Spectral exponent of the texture (power ~ k^slope). Default -2.
    pub background_slope: f64,
    /// White profiler noise per sample, metres. Default 5e-5.
    pub profiler_noise_m: f64,
    /// Ripples on the track and their crest height (peak to trough),
    /// metres; `None` for a flat bed. Default `None`.
    pub ripples: Option<(f64, f64)>,
    /// Shoulder height on every second ripple's stoss flank, a fraction of
    /// the crest height. Default 0.
    pub shoulder_fraction: f64,
    /// Spacing jitter and height spread of the ripples (fractions).
    /// Default 0.05 and 0.1.
    pub spacing_jitter: f64,
    pub amplitude_spread: f64,
}

impl Default for MeasuredBed {
    fn default() -> Self {
        Self {
            n_samples: 4096,
            circumference_m: 4.46,
            background_rms_m: 0.001,
            background_slope: -2.0,
            profiler_noise_m: 5e-5,
            ripples: None,
            shoulder_fraction: 0.0,
            spacing_jitter: 0.05,
            amplitude_spread: 0.1,
        }
    }
}

/// One profile of a [`MeasuredBed`] and its true ripple count (0 when
/// flat). Deterministic from the seed.
pub fn generate_measured_bed(bed: &MeasuredBed, seed: u64) -> (Vec<f64>, u32) {
    let (k, height) = bed.ripples.unwrap_or((1.0, 0.0));
    let cfg = RippleConfig {
        n_samples: bed.n_samples,
        circumference_m: bed.circumference_m,
        wavenumber: k,
        amplitude_m: height,
        noise_sigma_m: bed.profiler_noise_m,
        spacing_jitter: bed.spacing_jitter,
        amplitude_spread: bed.amplitude_spread,
        ..RippleConfig::default()
    };
    let (mut h, truth) = generate_rotation(&cfg, seed);
    let count = if height > 0.0 { truth.count } else { 0 };
    if height > 0.0 && bed.shoulder_fraction > 0.0 {
        let lambda = bed.circumference_m / k.max(1.0);
        add_shoulders(
            &mut h,
            &truth,
            bed.circumference_m,
            bed.shoulder_fraction * height,
            0.04 * lambda,
            0.3,
        );
    }
    let bg = red_background(
        bed.n_samples,
        bed.background_rms_m,
        bed.background_slope,
        sub_seed(seed, 77),
    );
    for (v, b) in h.iter_mut().zip(bg) {
        *v += b;
    }
    (h, count)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn red_background_has_its_slope_and_rms() {
        let n = 4096;
        let h = red_background(n, 0.002, -2.0, 5);
        let rms = (h.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
        assert!((rms - 0.002).abs() < 1e-12, "{rms}");
        // log-log slope of the periodogram, averaged over octaves 8-512
        let mut planner = realfft::RealFftPlanner::<f64>::new();
        let r2c = planner.plan_fft_forward(n);
        let mut x = h.clone();
        let mut spec = r2c.make_output_vec();
        r2c.process(&mut x, &mut spec).unwrap_or(());
        let band =
            |a: usize, b: usize| (a..b).map(|k| spec[k].norm_sqr()).sum::<f64>() / (b - a) as f64;
        let slope = (band(512, 1024) / band(8, 16)).ln() / (64f64).ln();
        assert!((slope + 2.0).abs() < 0.2, "{slope}");
    }

    #[test]
    fn gaussian_moments() {
        let mut g = SplitMix64::new(7);
        let n = 200_000;
        let xs: Vec<f64> = (0..n).map(|_| g.gaussian()).collect();
        let m = xs.iter().sum::<f64>() / n as f64;
        let v = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n as f64;
        // standard errors: 1/sqrt(n) = 0.0022 for the mean, sqrt(2/n) = 0.0032 for the variance
        assert!(m.abs() < 0.01, "{m}");
        assert!((v - 1.0).abs() < 0.015, "{v}");
    }

    #[test]
    fn asymmetric_profile_has_the_stated_shape() {
        let cfg = RippleConfig {
            noise_sigma_m: 0.0,
            tilt_m: 0.0,
            tilt2_m: 0.0,
            ..RippleConfig::default()
        };
        let (h, t) = generate_rotation(&cfg, 1);
        assert_eq!(t.count, 20);
        let max = h.iter().copied().fold(f64::MIN, f64::max);
        assert!((max - 0.005).abs() < 1e-5, "{max}");
        // steepest slope close to tan(32 deg), and it is a downslope (lee forward)
        let dx = cfg.circumference_m / cfg.n_samples as f64;
        let slopes: Vec<f64> = (0..h.len() - 1).map(|i| (h[i + 1] - h[i]) / dx).collect();
        let min_s = slopes.iter().copied().fold(f64::MAX, f64::min);
        let max_s = slopes.iter().copied().fold(f64::MIN, f64::max);
        assert!((min_s + 32f64.to_radians().tan()).abs() < 0.05, "{min_s}");
        assert!(max_s < 0.3 * -min_s, "{max_s}");
        // at least 35% of samples on the flat
        let flat = h.iter().filter(|v| **v == 0.0).count() as f64 / h.len() as f64;
        assert!(flat > 0.35, "{flat}");
    }
}
