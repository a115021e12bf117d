//! Modes of a periodic box: which wavelengths the smoothed bed carries.
//!
//! A periodic box of length `C` carries only the wavelengths `C / n`, so
//! one box cannot tell a wavelength of the bed from one the box imposes;
//! boxes of different lengths can, when their spectra are compared on a
//! common footing. Here mode `n` of a pass is the Fourier component of the
//! smoothed bed ([`smoothed_profile_m`]) at `n` cycles per box, and its
//! amplitude is `2 |X_n| / N` (a sinusoid `A cos(2 pi n x / C)` reads `A`,
//! in any box and at any sampling), so boxes of different lengths compare.
//! A spectrum over several passes ([`ModeSpectrum`]) holds the mean of
//! those amplitudes and the mean of their squares.

use super::roughness::{Smoothing, smoothed_profile_m};
use realfft::RealFftPlanner;

/// Which modes count as what.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeParams {
    /// Shortest wavelength the spectra look at (the highest mode is
    /// `floor(C / shortest_wavelength_m)`, and at most `N/2 - 1`: the
    /// Nyquist bin's amplitude is not `2 |X| / N`), metres. Default `0.1`:
    /// the 40 mm smoothing has taken the grain texture below that.
    pub shortest_wavelength_m: f64,
    /// The long undulation: modes of this wavelength and longer, metres.
    /// Default `0.3`: longer than the grain-scale ripples of a DEM bed
    /// (16 mm grains make ripples of 0.1-0.25 m), shorter than the
    /// undulation of the fast runs (1-2 m).
    pub long_wavelength_m: f64,
    /// A long mode whose mean amplitude is at least this fraction of the
    /// strongest one's is "close behind" it (an amplitude fraction: 0.7 is
    /// a power fraction of 0.49). Default `0.7`: a mode within that of the
    /// strongest is one a few more passes or another seed could make the
    /// strongest.
    pub close_fraction: f64,
}

impl Default for ModeParams {
    fn default() -> Self {
        Self {
            shortest_wavelength_m: 0.1,
            long_wavelength_m: 0.3,
            close_fraction: 0.7,
        }
    }
}

/// One mode of a box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mode {
    /// Cycles per box.
    pub n: usize,
    /// `C / n`, metres.
    pub wavelength_m: f64,
    /// Mean amplitude over the passes, metres.
    pub amplitude_m: f64,
}

/// The long modes of a spectrum, from [`ModeSpectrum::long_modes`].
#[derive(Debug, Clone, PartialEq)]
pub struct LongModes {
    /// The long mode with the largest mean amplitude (the lowest `n` on a tie).
    pub strongest: Mode,
    /// The long modes within `close_fraction` of it in amplitude, the
    /// strongest among them, by increasing `n`.
    pub close: Vec<Mode>,
    /// Shortest wavelength among `close`, metres.
    pub close_shortest_wavelength_m: f64,
    /// Longest wavelength among `close`, metres.
    pub close_longest_wavelength_m: f64,
    /// Power-weighted mean wavenumber of the long modes, `sum n P_n / sum
    /// P_n / C` with `P_n` the mean squared amplitude, cycles per metre.
    /// Not held to the box's `n / C`: between two modes, it tells two
    /// beds apart that share their strongest mode.
    pub centroid_wavenumber_per_m: f64,
    /// `1 / centroid_wavenumber_per_m`, metres (the wavelength of the
    /// mean wavenumber, not the mean wavelength).
    pub centroid_wavelength_m: f64,
}

/// Mean mode amplitudes of the smoothed bed over a set of passes.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeSpectrum {
    /// Box length, metres.
    pub circumference_m: f64,
    /// Samples per pass.
    pub n_samples: usize,
    /// Passes averaged.
    pub passes: usize,
    /// Mean over the passes of mode `n`'s amplitude `2 |X_n| / N`, metres,
    /// for `n = 0..=N/2` (entries 0 and `N/2` are not amplitudes of a
    /// sinusoid and no method here reads them).
    pub amplitude_m: Vec<f64>,
    /// Mean over the passes of the squared amplitude, m^2 (a mode's
    /// variance is half of it).
    pub power_m2: Vec<f64>,
}

fn modes_up_to(circumference_m: f64, wavelength_m: f64, n_samples: usize) -> usize {
    // A relative 1e-9 lets a mode of exactly `wavelength_m` in (3 m /
    // 0.3 m, say) through whichever way the division rounds.
    let q = (circumference_m / wavelength_m * (1.0 + 1e-9)).floor();
    let cap = (n_samples / 2).saturating_sub(1);
    if q.is_finite() && q >= 0.0 {
        (q as usize).min(cap)
    } else {
        cap
    }
}

impl ModeSpectrum {
    /// The spectrum of `passes` (each a profile of the same length on the
    /// box of `circumference_m`), each smoothed by `smoothing` first.
    /// `None` when there is no pass, the passes differ in length, any is
    /// unusable for [`smoothed_profile_m`], or a pass has fewer than four
    /// samples.
    pub fn of_passes<P: AsRef<[f64]>>(
        passes: &[P],
        circumference_m: f64,
        smoothing: &Smoothing,
    ) -> Option<Self> {
        let n = passes.first()?.as_ref().len();
        if n < 4 || passes.iter().any(|p| p.as_ref().len() != n) {
            return None;
        }
        let r2c = RealFftPlanner::<f64>::new().plan_fft_forward(n);
        let mut input = r2c.make_input_vec();
        let mut spec = r2c.make_output_vec();
        let mut amplitude_m = vec![0.0; spec.len()];
        let mut power_m2 = vec![0.0; spec.len()];
        for p in passes {
            let s = smoothed_profile_m(p.as_ref(), circumference_m, smoothing)?;
            input.copy_from_slice(&s);
            r2c.process(&mut input, &mut spec).ok()?;
            for ((a, w), x) in amplitude_m.iter_mut().zip(&mut power_m2).zip(&spec) {
                let amp = 2.0 * x.norm() / n as f64;
                *a += amp;
                *w += amp * amp;
            }
        }
        let m = passes.len() as f64;
        amplitude_m.iter_mut().for_each(|a| *a /= m);
        power_m2.iter_mut().for_each(|w| *w /= m);
        Some(Self {
            circumference_m,
            n_samples: n,
            passes: passes.len(),
            amplitude_m,
            power_m2,
        })
    }

    fn mode(&self, n: usize) -> Mode {
        Mode {
            n,
            wavelength_m: self.circumference_m / n as f64,
            amplitude_m: self.amplitude_m[n],
        }
    }

    /// The `count` modes of largest mean amplitude among `n = 1 ..=`
    /// (the highest mode of `params.shortest_wavelength_m`, at least 1),
    /// strongest first.
    pub fn strongest(&self, count: usize, params: &ModeParams) -> Vec<Mode> {
        let top = modes_up_to(
            self.circumference_m,
            params.shortest_wavelength_m,
            self.n_samples,
        )
        .max(1)
        .min(self.amplitude_m.len().saturating_sub(1));
        let mut n: Vec<usize> = (1..=top).collect();
        n.sort_by(|&a, &b| {
            self.amplitude_m[b]
                .total_cmp(&self.amplitude_m[a])
                .then(a.cmp(&b))
        });
        n.into_iter().take(count).map(|k| self.mode(k)).collect()
    }

    /// The long modes (wavelength `params.long_wavelength_m` and longer):
    /// the strongest, those close behind it, and the power-weighted
    /// centroid. `None` when the box has no long mode or they carry no
    /// amplitude.
    pub fn long_modes(&self, params: &ModeParams) -> Option<LongModes> {
        let top = modes_up_to(
            self.circumference_m,
            params.long_wavelength_m,
            self.n_samples,
        );
        if top < 1 {
            return None;
        }
        let range = 1..=top;
        let peak = range.clone().fold(1, |best, k| {
            if self.amplitude_m[k] > self.amplitude_m[best] {
                k
            } else {
                best
            }
        });
        let peak_amp = self.amplitude_m[peak];
        if !(peak_amp > 0.0) {
            return None;
        }
        let close: Vec<Mode> = range
            .clone()
            .filter(|&k| self.amplitude_m[k] >= params.close_fraction * peak_amp)
            .map(|k| self.mode(k))
            .collect();
        let (mut sp, mut snp) = (0.0, 0.0);
        for k in range {
            sp += self.power_m2[k];
            snp += k as f64 * self.power_m2[k];
        }
        let centroid_n = snp / sp;
        let lo = close.iter().map(|m| m.n).max()?;
        let hi = close.iter().map(|m| m.n).min()?;
        Some(LongModes {
            strongest: self.mode(peak),
            close_shortest_wavelength_m: self.circumference_m / lo as f64,
            close_longest_wavelength_m: self.circumference_m / hi as f64,
            close,
            centroid_wavenumber_per_m: centroid_n / self.circumference_m,
            centroid_wavelength_m: self.circumference_m / centroid_n,
        })
    }

    /// Power spectral density of mode `n`, m^2 per cycle per metre, `n =
    /// 0..=N/2`: the mode's variance `P_n / 2` over the mode spacing
    /// `1 / C`. Unlike an amplitude it reads the same in boxes of
    /// different lengths for power spread over a band (a box twice as long
    /// has twice the modes in it); summed over the modes and times `1 / C`
    /// it is the smoothed bed's variance.
    pub fn power_spectral_density_m3(&self) -> Vec<f64> {
        self.power_m2
            .iter()
            .map(|p| 0.5 * p * self.circumference_m)
            .collect()
    }
}

/// The spectral wavelength of one pass, metres: the box over the mode of
/// the smoothed bed with the most power among `n = 1 ..=`
/// (the highest mode of `params.shortest_wavelength_m`), the only
/// wavelengths a periodic box can carry. `None` for an unusable profile.
pub fn spectral_wavelength_m(
    heights_m: &[f64],
    circumference_m: f64,
    smoothing: &Smoothing,
    params: &ModeParams,
) -> Option<f64> {
    let s = ModeSpectrum::of_passes(&[heights_m], circumference_m, smoothing)?;
    s.strongest(1, params).first().map(|m| m.wavelength_m)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::synthetic::red_background;
    use std::f64::consts::PI;

    const N: usize = 750;
    const C: f64 = 3.0;

    fn add_mode(h: &mut [f64], n: f64, amp: f64, phase: f64) {
        let len = h.len() as f64;
        for (i, v) in h.iter_mut().enumerate() {
            *v += amp * (2.0 * PI * n * i as f64 / len + phase).cos();
        }
    }

    /// The 10-sample running mean's gain at mode `n` of `N`.
    fn gain(n: f64) -> f64 {
        let k = 10.0;
        (PI * k * n / N as f64).sin() / (k * (PI * n / N as f64).sin())
    }

    fn passes() -> Vec<Vec<f64>> {
        // 0.6, 0.5 and 0.375 m modes of 4, 5 and 2 mm on 0.5 mm of red
        // (1/k^2) texture, fresh texture and phases each pass.
        (0..20)
            .map(|p| {
                let mut h = red_background(N, 0.0005, -2.0, 100 + p);
                add_mode(&mut h, 5.0, 0.004, 0.1 * p as f64);
                add_mode(&mut h, 6.0, 0.005, 1.0 + 0.3 * p as f64);
                add_mode(&mut h, 8.0, 0.002, 2.0);
                h
            })
            .collect()
    }

    #[test]
    fn strongest_close_and_centroid_of_known_modes() {
        let s = ModeSpectrum::of_passes(&passes(), C, &Smoothing::default()).unwrap();
        let p = ModeParams::default();
        let top: Vec<usize> = s.strongest(3, &p).iter().map(|m| m.n).collect();
        assert_eq!(top, vec![6, 5, 8]);
        let long = s.long_modes(&p).unwrap();
        assert_eq!(long.strongest.n, 6);
        assert!((long.strongest.wavelength_m - 0.5).abs() < 1e-12);
        let a = long.strongest.amplitude_m;
        assert!((a / (0.005 * gain(6.0)) - 1.0).abs() < 0.03, "{a}");
        // 4 mm is 0.8 of 5 mm: close; 2 mm (0.4) is not.
        let close: Vec<usize> = long.close.iter().map(|m| m.n).collect();
        assert_eq!(close, vec![5, 6]);
        assert!((long.close_shortest_wavelength_m - 0.5).abs() < 1e-12);
        assert!((long.close_longest_wavelength_m - 0.6).abs() < 1e-12);
        // Centroid of the three lines (the texture adds ~1 % of the power,
        // mostly at n = 1, pulling it down by ~0.04).
        let w = |n: f64, a: f64| (a * gain(n)).powi(2);
        let (p5, p6, p8) = (w(5.0, 0.004), w(6.0, 0.005), w(8.0, 0.002));
        let expect = (5.0 * p5 + 6.0 * p6 + 8.0 * p8) / (p5 + p6 + p8);
        let got = long.centroid_wavenumber_per_m * C;
        assert!((got - expect).abs() < 0.1, "{got} vs {expect}");
        assert!((long.centroid_wavelength_m * long.centroid_wavenumber_per_m - 1.0).abs() < 1e-12);
        // A stricter "close" keeps only the strongest.
        let strict = ModeParams {
            close_fraction: 0.9,
            ..p
        };
        assert_eq!(s.long_modes(&strict).unwrap().close.len(), 1);
    }

    #[test]
    fn long_modes_stop_at_the_long_wavelength() {
        // A strong 0.25 m mode is not long; the weaker 1 m mode is the
        // strongest long one.
        let mut h = red_background(N, 0.0002, -2.0, 3);
        add_mode(&mut h, 12.0, 0.01, 0.0);
        add_mode(&mut h, 3.0, 0.002, 0.5);
        let s =
            ModeSpectrum::of_passes(std::slice::from_ref(&h), C, &Smoothing::default()).unwrap();
        let long = s.long_modes(&ModeParams::default()).unwrap();
        assert_eq!(long.strongest.n, 3);
        // Exactly 0.3 m (n = 10 in 3 m) is long.
        assert_eq!(modes_up_to(C, 0.3, N), 10);
        assert_eq!(modes_up_to(0.7, 0.1, N), 7);
        let sw = spectral_wavelength_m(&h, C, &Smoothing::default(), &ModeParams::default());
        assert!((sw.unwrap() - 0.25).abs() < 1e-12);
        // Shorter than 0.1 m is out of the spectral wavelength's reach.
        add_mode(&mut h, 40.0, 0.05, 0.0);
        let sw = spectral_wavelength_m(&h, C, &Smoothing::default(), &ModeParams::default());
        assert!((sw.unwrap() - 0.25).abs() < 1e-12);
        // A flat bed has no long mode.
        let flat = vec![0.1; N];
        let s = ModeSpectrum::of_passes(&[flat], C, &Smoothing::default()).unwrap();
        assert!(s.long_modes(&ModeParams::default()).is_none());
        assert!(
            ModeSpectrum::of_passes(&[vec![0.0; 8], vec![0.0; 9]], C, &Smoothing::default())
                .is_none()
        );
    }

    #[test]
    fn density_sums_to_the_variance() {
        let h = red_background(N, 0.001, -1.0, 9);
        let sm = Smoothing::default();
        let s = ModeSpectrum::of_passes(std::slice::from_ref(&h), C, &sm).unwrap();
        let psd = s.power_spectral_density_m3();
        // Parseval: the variance is sum over n = 1..N/2 of A_n^2 / 2 (N
        // even: the Nyquist term is |X|^2 / N^2, half of its "A^2 / 2").
        let var: f64 = psd[1..N / 2].iter().sum::<f64>() / C + 0.5 * psd[N / 2] / C;
        let rms = super::super::roughness::smoothed_rms_m(&h, C, &sm).unwrap();
        assert!(
            (var / (rms * rms) - 1.0).abs() < 1e-9,
            "{var} vs {}",
            rms * rms
        );
    }
}
