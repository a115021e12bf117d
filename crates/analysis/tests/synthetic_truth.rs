//! Estimators against synthetic truth, with tolerances derived from the
//! Cramer-Rao bounds (stated in each test).
#![allow(clippy::unwrap_used)]

use std::f64::consts::PI;
use washboard_analysis::bounds::{
    crb_shift_var_sinusoid_m2, crb_wavenumber_var, noise_sigma_for_snr_per_bin,
};
use washboard_analysis::synthetic::{RippleConfig, Shape, generate_rotation};
use washboard_analysis::{AnalysisParams, PeakEstimator, Profile, RotationAnalyzer, drift_xcorr};

fn sinusoid_cfg(n: usize, k: f64, snr_db: f64) -> RippleConfig {
    RippleConfig {
        n_samples: n,
        circumference_m: PI,
        shape: Shape::Sinusoid {
            harmonics: [0.0; 4],
        },
        wavenumber: k,
        amplitude_m: 0.003,
        phase_m: 0.05,
        noise_sigma_m: noise_sigma_for_snr_per_bin(0.003, n, snr_db),
        tilt_m: 0.002,
        tilt2_m: 0.0005,
        ..RippleConfig::default()
    }
}

fn rms_wavenumber_error(est: PeakEstimator, k: f64, snr_db: f64, trials: u64) -> (f64, f64) {
    let n = 1024;
    let cfg = sinusoid_cfg(n, k, snr_db);
    let params = AnalysisParams {
        peak_estimator: est,
        ..AnalysisParams::default()
    };
    let mut an = RotationAnalyzer::new();
    let mut se = 0.0;
    for seed in 0..trials {
        let (h, _) = generate_rotation(&cfg, 1000 + seed);
        let m = an.analyze(&Profile::new(&h, PI), &params);
        assert!(m.pattern, "20 dB per bin must be detected");
        let e = m.fft_wavenumber.unwrap() - k;
        se += e * e;
    }
    let rms = (se / trials as f64).sqrt();
    let crb = crb_wavenumber_var(cfg.amplitude_m, cfg.noise_sigma_m, n).sqrt();
    (rms, crb)
}

/// Tolerance: RMS error over 300 noise realisations of the ML estimator
/// within 1.5 sqrt(CRB) at 20 dB per-bin SNR, for on-bin, quarter-bin and
/// half-bin wavenumbers (the statistical error of an RMS over 300 trials is
/// about 4%, far inside the margin).
#[test]
fn ml_wavenumber_within_1p5_crb_at_20db() {
    for &k in &[20.0, 20.25, 20.5] {
        let (rms, crb) = rms_wavenumber_error(PeakEstimator::MaximumLikelihood, k, 20.0, 300);
        eprintln!(
            "ML k={k}: rms {rms:.5} sqrt(CRB) {crb:.5} ratio {:.3}",
            rms / crb
        );
        assert!(rms <= 1.5 * crb, "k {k}: rms {rms} > 1.5 x {crb}");
    }
}

/// The three-bin estimators are the cheap alternatives; Quinn's second
/// estimator is asymptotically efficient (1.5x), Candan's is allowed 2x
/// at the half-bin worst case (its known variance penalty there).
#[test]
fn three_bin_estimators_near_crb_at_20db() {
    for &k in &[20.0, 20.25, 20.5] {
        let (rq, crb) = rms_wavenumber_error(PeakEstimator::Quinn2, k, 20.0, 300);
        let (rc, _) = rms_wavenumber_error(PeakEstimator::Candan, k, 20.0, 300);
        eprintln!(
            "k={k}: quinn {:.3} candan {:.3} x sqrt(CRB)",
            rq / crb,
            rc / crb
        );
        assert!(rq <= 1.5 * crb, "quinn k {k}: {rq} vs {crb}");
        assert!(rc <= 2.0 * crb, "candan k {k}: {rc} vs {crb}");
    }
}

/// Drift: two independently noisy rotations of a sinusoid shifted by a
/// fractional number of samples; RMS error of the cross-correlation drift
/// over 300 pairs within 1.5 sqrt(CRB_shift) (two noisy copies) at 20 dB per bin.
#[test]
fn xcorr_drift_within_1p5_crb_at_20db() {
    let n = 1024;
    let k = 20.0;
    let base = sinusoid_cfg(n, k, 20.0);
    let dx = PI / n as f64;
    let params = AnalysisParams::default();
    let lambda = PI / k;
    for &d in &[0.0, 0.37 * dx, 3.61 * dx, 0.2 * lambda] {
        let mut se = 0.0;
        let trials = 300;
        for seed in 0..trials {
            let (a, _) = generate_rotation(&base, 2 * seed + 1);
            let cfg2 = RippleConfig {
                phase_m: base.phase_m + d,
                ..base.clone()
            };
            let (b, _) = generate_rotation(&cfg2, 2 * seed + 2);
            let est = drift_xcorr(
                &Profile::new(&a, PI),
                &Profile::new(&b, PI),
                lambda,
                &params,
            )
            .unwrap();
            se += (est - d).powi(2);
        }
        let rms = (se / trials as f64).sqrt();
        let crb = crb_shift_var_sinusoid_m2(base.amplitude_m, base.noise_sigma_m, k, n, PI).sqrt();
        eprintln!(
            "drift d={d:.5}: rms {rms:.3e} sqrt(CRB) {crb:.3e} ratio {:.3}",
            rms / crb
        );
        assert!(rms <= 1.5 * crb, "d {d}: rms {rms} vs {crb}");
    }
}

/// Washboard ripples (32 degree lee face, 40% flat troughs, 2 mm run-out,
/// 5% spacing jitter, 15% height spread): the crest count is exact, the
/// FFT wavenumber within 0.5 of the count, the mean crest height within 5%
/// of the truth (the Gaussian low-pass before detection rounds the crest
/// of a steep ripple), each detected crest within a tenth of a wavelength
/// of a true one.
/// Washboard ripples with 5 % spacing jitter, 15 % height spread and
/// 0.3 mm of noise on the default pi-metre track.
fn uneven_washboard(count: f64) -> RippleConfig {
    RippleConfig {
        wavenumber: count,
        spacing_jitter: 0.05,
        amplitude_spread: 0.15,
        noise_sigma_m: 0.0003,
        ..RippleConfig::default()
    }
}

#[test]
fn washboard_count_exact() {
    let params = AnalysisParams::default();
    let mut an = RotationAnalyzer::new();
    // 10 to 50 ripples on a pi-metre track: wavelengths 63-314 mm (fewer
    // uneven ripples: `few_uneven_ripples`).
    for &count in &[10.0, 14.0, 20.0, 33.0, 50.0] {
        for seed in 0..5 {
            let cfg = uneven_washboard(count);
            let (h, t) = generate_rotation(&cfg, seed);
            let m = an.analyze(&Profile::new(&h, PI), &params);
            assert!(
                m.pattern,
                "count {count} seed {seed}: score {} ratio {}",
                m.detection_score, m.peak_power_ratio
            );
            assert_eq!(m.ripple_count, Some(t.count), "count {count} seed {seed}");
            let k = m.fft_wavenumber.unwrap();
            assert!((k - count).abs() < 0.5, "fft {k} vs {count}");
            let a = m.amplitude_m.unwrap();
            assert!(
                (a / t.amplitude_m - 1.0).abs() < 0.05,
                "count {count} seed {seed}: amplitude {a} vs {}",
                t.amplitude_m
            );
            let lambda = PI / count;
            for &x in &m.crest_positions_m {
                let d = t
                    .crest_positions_m
                    .iter()
                    .map(|&y| {
                        let w = (x - y).rem_euclid(PI);
                        w.min(PI - w)
                    })
                    .fold(f64::MAX, f64::min);
                assert!(d < 0.1 * lambda, "crest at {x} is {d} from truth");
            }
            assert!(
                m.patch.is_none() && m.crest_patch.is_none(),
                "{:?} {:?}",
                m.patch,
                m.crest_patch
            );
            // steep faces: downstream of each crest (lee forward), within
            // the lee width plus the crest offset of the detection low-pass
            assert_eq!(m.steep_face_positions_m.len(), m.crest_positions_m.len());
            for (&f, &x) in m.steep_face_positions_m.iter().zip(&m.crest_positions_m) {
                let ahead = (f - x).rem_euclid(PI);
                assert!(
                    ahead < 0.2 * lambda,
                    "steep face {f} not just downstream of crest {x}"
                );
            }
            let wl = m.wavelength_m.unwrap();
            assert!((wl - PI / count).abs() < 1e-12);
        }
    }
}

/// A patch of ripples at wavelength C/30 over a third of the track: the
/// FFT still reports wavenumber ~30 (the local wavenumber, not the number
/// present), crest detection gives the number present (10), both patch
/// estimates find the extent to within one wavelength at each end, and the
/// local spacing is the ripple spacing.
#[test]
fn patch_count_and_extent() {
    let params = AnalysisParams::default();
    let lambda = PI / 30.0;
    let cfg = RippleConfig {
        wavenumber: 30.0,
        patch: Some((1.2, PI / 3.0)),
        phase_m: 0.03,
        ..RippleConfig::default()
    };
    let (h, t) = generate_rotation(&cfg, 9);
    assert_eq!(t.count, 10);
    let m = RotationAnalyzer::new().analyze(&Profile::new(&h, PI), &params);
    assert!(m.pattern);
    assert_eq!(m.ripple_count, Some(10));
    let k = m.fft_wavenumber.unwrap();
    assert!((k - 30.0).abs() < 1.0, "fft wavenumber {k}");
    let s = m.mean_crest_spacing_m.unwrap();
    assert!((s - lambda).abs() < 0.05 * lambda, "spacing {s}");
    assert!((m.wavelength_m.unwrap() - lambda).abs() < 0.05 * lambda);
    let (ts, tl) = cfg.patch.unwrap();
    for (name, p) in [
        ("energy", m.patch.unwrap()),
        ("crests", m.crest_patch.unwrap()),
    ] {
        assert!(
            (p.start_m - ts).abs() < lambda,
            "{name} start {} vs {ts}",
            p.start_m
        );
        assert!(
            (p.length_m - tl).abs() < 2.0 * lambda,
            "{name} length {} vs {tl}",
            p.length_m
        );
    }
}

/// Short patches (3 and 6 ripples on a track that holds 30): the crest
/// count is still exact over 10 seeds each. These once failed two ways:
/// the patch's low-wavenumber mound outshone the ripple line, and removing
/// the run-out bins from that mound left a broad hump taken for a crest.
#[test]
fn short_patches_count_exact() {
    let params = AnalysisParams::default();
    let mut an = RotationAnalyzer::new();
    for &frac in &[0.1, 0.2] {
        for seed in 0..10 {
            let cfg = RippleConfig {
                wavenumber: 30.0,
                patch: Some((0.5, frac * PI)),
                spacing_jitter: 0.05,
                amplitude_spread: 0.15,
                noise_sigma_m: 0.0003,
                ..RippleConfig::default()
            };
            let (h, t) = generate_rotation(&cfg, 100 + seed);
            let m = an.analyze(&Profile::new(&h, PI), &params);
            assert_eq!(m.ripple_count, Some(t.count), "patch {frac} seed {seed}");
            assert!(m.patch.is_some() && m.crest_patch.is_some());
        }
    }
}

/// Odd and non-power-of-two lengths (the rig's sample count per rotation
/// is whatever the profiler delivered): counts stay exact, the FFT
/// wavenumber within 0.5 of the count, drift by both methods within 0.2 mm.
#[test]
fn odd_lengths() {
    let params = AnalysisParams::default();
    for &n in &[1001usize, 3001, 2500] {
        let cfg = RippleConfig {
            n_samples: n,
            wavenumber: 14.0,
            ..RippleConfig::default()
        };
        let (a, t) = generate_rotation(&cfg, 1);
        let moved = RippleConfig {
            phase_m: cfg.phase_m + 0.0013,
            ..cfg.clone()
        };
        let (b, _) = generate_rotation(&moved, 2);
        let s = washboard_analysis::analyze_session(
            &[
                (0, Profile::new(&a, PI), 1.0),
                (1, Profile::new(&b, PI), 1.0),
            ],
            &params,
        );
        for r in &s.rotations {
            assert_eq!(r.metrics.ripple_count, Some(t.count), "n {n}");
            assert!(
                (r.metrics.fft_wavenumber.unwrap() - 14.0).abs() < 0.5,
                "n {n}"
            );
        }
        let d = s.rotations[1].drift_m_per_rotation.unwrap();
        let dt = s.rotations[1].drift_tracking_m_per_rotation.unwrap();
        assert!((d - 0.0013).abs() < 2e-4, "n {n}: xcorr {d}");
        assert!((dt - 0.0013).abs() < 2e-4, "n {n}: tracking {dt}");
    }
}

/// Robustness of the decision: pure noise with tilt is not a pattern (with
/// the default 1e-4 false-alarm probability, 20 seeds all clean has
/// probability 0.998), and no metric is reported; the noise floor is the
/// generator's sigma within 10% (the trimmed-mean estimate over 1024 bins
/// has a relative standard deviation of ~2% in sigma).
#[test]
fn noise_is_not_a_pattern() {
    let params = AnalysisParams::default();
    let mut an = RotationAnalyzer::new();
    for seed in 0..20 {
        let cfg = RippleConfig {
            amplitude_m: 0.0,
            ..RippleConfig::default()
        };
        let (h, _) = generate_rotation(&cfg, seed);
        let m = an.analyze(&Profile::new(&h, PI), &params);
        assert!(!m.pattern, "seed {seed}: score {}", m.detection_score);
        assert!(m.ripple_count.is_none() && m.fft_wavenumber.is_none() && m.amplitude_m.is_none());
        assert!(
            (m.noise_floor_m / cfg.noise_sigma_m - 1.0).abs() < 0.1,
            "noise floor {}",
            m.noise_floor_m
        );
    }
}

/// The amplitude floor: a clean 3 mm sinusoid (40 dB per bin, so the noise
/// test alone always fires) is a pattern under a 2.5 mm floor and is not
/// under a 3.5 mm floor; the line amplitude it is compared with is within
/// 0.5 mm of the true 3 mm for every bin offset, or one of these fails.
#[test]
fn amplitude_floor_separates_ripples_from_texture() {
    let mut an = RotationAnalyzer::new();
    for &k in &[20.0, 20.25, 20.5] {
        let cfg = sinusoid_cfg(1024, k, 40.0);
        let (h, _) = generate_rotation(&cfg, 7);
        for (floor_m, expect) in [(0.0, true), (0.0025, true), (0.0035, false)] {
            let params = AnalysisParams {
                min_pattern_amplitude_m: floor_m,
                ..AnalysisParams::default()
            };
            let m = an.analyze(&Profile::new(&h, PI), &params);
            assert_eq!(m.pattern, expect, "k = {k}, floor {floor_m} m");
        }
    }
}

/// Seven and eight uneven ripples (5 % spacing jitter, 15 % height spread)
/// on a pi-metre track, 450 and 390 mm long: their line stands only 10-30
/// times above the continuum their own unevenness makes, and the first
/// bins above the run-out give the continuum fit little to stand on, so
/// a single rotation is not always called a pattern (measured 14 of 20
/// here); when it is, the count is exact. A limit of the continuum test,
/// charted in the failure map; a session's growth and onset test weigh
/// many rotations.
#[test]
fn few_uneven_ripples() {
    let params = AnalysisParams::default();
    let mut an = RotationAnalyzer::new();
    let mut found = 0;
    for &count in &[7.0, 8.0] {
        for seed in 0..10 {
            let cfg = uneven_washboard(count);
            let (h, t) = generate_rotation(&cfg, seed);
            let m = an.analyze(&Profile::new(&h, PI), &params);
            if m.pattern {
                found += 1;
                assert_eq!(m.ripple_count, Some(t.count), "count {count} seed {seed}");
            }
        }
    }
    eprintln!("few uneven ripples: {found} of 20 detected");
    assert!(found >= 12, "{found} of 20");
}
