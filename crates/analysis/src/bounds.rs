//! Cramer-Rao lower bounds for the two estimates whose accuracy the issue
//! targets (wavenumber and shift), and the per-bin SNR convention used by
//! the tests, the synthetic generator and the benchmark.
//!
//! Noise model throughout: additive white Gaussian noise of standard
//! deviation `sigma` per sample on `n` samples evenly spaced on the track.
//!
//! **Per-bin SNR.** For a real sinusoid of amplitude `A` exactly on a DFT
//! bin, the bin holds `A N / 2`; a noise bin has `E|W_k|^2 = N sigma^2`, so
//! `snr_per_bin = A^2 N / (4 sigma^2)`. "20 dB per bin" means 100.

use std::f64::consts::PI;

/// Per-bin SNR (linear power ratio) of a real sinusoid of amplitude
/// `amplitude_m` in white noise of `noise_sigma_m` per sample over
/// `n_samples` samples: `A^2 N / (4 sigma^2)`.
pub fn snr_per_bin(amplitude_m: f64, noise_sigma_m: f64, n_samples: usize) -> f64 {
    amplitude_m * amplitude_m * n_samples as f64 / (4.0 * noise_sigma_m * noise_sigma_m)
}

/// The per-sample noise standard deviation that gives a sinusoid of
/// amplitude `amplitude_m` a per-bin SNR of `snr_db` decibels over `n_samples`.
pub fn noise_sigma_for_snr_per_bin(amplitude_m: f64, n_samples: usize, snr_db: f64) -> f64 {
    let snr = 10f64.powf(snr_db / 10.0);
    amplitude_m * (n_samples as f64 / (4.0 * snr)).sqrt()
}

/// CRB on the variance of the frequency of a real sinusoid of amplitude
/// `amplitude` in white noise (`sigma` per sample), unknown amplitude and
/// phase, in (cycles per sample)^2 (Kay, Fundamentals of Statistical Signal
/// Processing I, eq. 3.41, `12 / ((2 pi)^2 eta N (N^2 - 1))` with the SNR
/// `eta = A^2 / (2 sigma^2)`):
/// `var(f) >= 24 sigma^2 / ((2 pi)^2 A^2 N (N^2 - 1))`.
///
/// (For a complex exponential of amplitude `A` in complex noise of total
/// variance `sigma^2` the constant is 6 instead of 24: the real sinusoid
/// has half its power, `A^2/2`, against noise `sigma^2`.) Derivation: the
/// Fisher information of `omega` is `(A^2 / (2 sigma^2)) sum n^2` less its
/// projection on the phase, `(A^2 / (2 sigma^2)) N (N^2 - 1) / 12`.
pub fn crb_frequency_var_cycles_per_sample(amplitude: f64, sigma: f64, n_samples: usize) -> f64 {
    let n = n_samples as f64;
    if n < 2.0 {
        return f64::INFINITY;
    }
    24.0 * sigma * sigma / ((2.0 * PI).powi(2) * amplitude * amplitude * n * (n * n - 1.0))
}

/// The same bound in the unit the analysis reports, cycles per
/// circumference (`k = f N`, so the variance scales by `N^2`).
/// For large `N` this is `3 / (2 pi^2 snr_per_bin)`.
pub fn crb_wavenumber_var(amplitude_m: f64, noise_sigma_m: f64, n_samples: usize) -> f64 {
    let n = n_samples as f64;
    crb_frequency_var_cycles_per_sample(amplitude_m, noise_sigma_m, n_samples) * n * n
}

/// CRB on the variance of the delay (shift, in samples) between two copies
/// of a known-shape signal, from the energy of its derivative
/// `slope_energy = sum_n (ds/dn)^2` (per-sample derivative, signal units^2).
///
/// One noisy copy against a noise-free template: `sigma^2 / slope_energy`.
/// Two independently noisy copies (the drift case: rotation r against r+1,
/// high-SNR limit where the noise-times-noise term is negligible):
/// `2 sigma^2 / slope_energy`.
pub fn crb_shift_var_samples(slope_energy: f64, sigma: f64, both_noisy: bool) -> f64 {
    if slope_energy <= 0.0 || !slope_energy.is_finite() {
        return f64::INFINITY;
    }
    let copies = if both_noisy { 2.0 } else { 1.0 };
    copies * sigma * sigma / slope_energy
}

/// Shift CRB for two noisy copies of a sinusoid of amplitude `A` and
/// wavenumber `k` (cycles per circumference) on `N` samples, in metres^2
/// for a track of `circumference_m`. The slope energy is
/// `A^2 (2 pi k / N)^2 N / 2`, so `var(d) = 4 sigma^2 N / (A^2 (2 pi k)^2)`
/// samples^2, times the sample spacing squared.
pub fn crb_shift_var_sinusoid_m2(
    amplitude_m: f64,
    noise_sigma_m: f64,
    wavenumber: f64,
    n_samples: usize,
    circumference_m: f64,
) -> f64 {
    let n = n_samples as f64;
    if n < 2.0 {
        return f64::INFINITY;
    }
    let slope_energy = amplitude_m * amplitude_m * (2.0 * PI * wavenumber / n).powi(2) * n / 2.0;
    let dx = circumference_m / n;
    crb_shift_var_samples(slope_energy, noise_sigma_m, true) * dx * dx
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn snr_round_trip() {
        let s = noise_sigma_for_snr_per_bin(0.003, 4096, 20.0);
        let snr = snr_per_bin(0.003, s, 4096);
        assert!((snr - 100.0).abs() < 1e-9, "snr {snr}");
    }

    #[test]
    fn wavenumber_crb_large_n_limit() {
        // 3 / (2 pi^2 snr) for large N, independent of N at fixed per-bin SNR.
        for &n in &[1024usize, 4096] {
            let sigma = noise_sigma_for_snr_per_bin(1.0, n, 20.0);
            let v = crb_wavenumber_var(1.0, sigma, n);
            let limit = 3.0 / (2.0 * PI * PI * 100.0);
            assert!((v / limit - 1.0).abs() < 1e-3, "n {n}: {v} vs {limit}");
        }
    }

    #[test]
    fn shift_crb_degenerate_inputs() {
        assert!(crb_shift_var_samples(0.0, 1.0, true).is_infinite());
        assert!(crb_wavenumber_var(1.0, 1.0, 1).is_infinite());
        assert_eq!(crb_shift_var_samples(2.0, 1.0, false), 0.5);
    }
}
