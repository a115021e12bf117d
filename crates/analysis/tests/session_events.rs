//! Session-level behaviour on synthetic sessions: drift, merges, onset,
//! false-alarm rate, critical-speed fit.
#![allow(clippy::unwrap_used)]

use std::f64::consts::PI;
use washboard_analysis::bounds::noise_sigma_for_snr_per_bin;
use washboard_analysis::events::{Cusum, cusum_threshold};
use washboard_analysis::synthetic::{
    Growth, Merge, RippleConfig, SessionConfig, Shape, SplitMix64, generate_rotation,
    generate_session,
};
use washboard_analysis::{
    AnalysisParams, CoarseningKind, Profile, RotationAnalyzer, analyze_session, fit_critical_speed,
};

fn run(
    cfg: &SessionConfig,
    params: &AnalysisParams,
) -> (
    Vec<washboard_analysis::synthetic::SyntheticRotation>,
    washboard_analysis::SessionAnalysis,
) {
    let rots = generate_session(cfg);
    let input: Vec<(u32, Profile<'_>, f64)> = rots
        .iter()
        .map(|r| {
            (
                r.rotation,
                Profile::new(&r.heights_m, cfg.ripple.circumference_m),
                cfg.period_s,
            )
        })
        .collect();
    let a = analyze_session(&input, params);
    (rots.clone(), a)
}

/// A line far above the noise but below the amplitude floor (as a DEM
/// bed's grain texture is) is neither a pattern nor evidence of an onset.
/// The onset detector sums per-rotation scores against a white-noise null;
/// before the floor reached those scores, a textured bed with no patterned
/// rotation still got an onset at rotation 0.
#[test]
fn texture_below_the_amplitude_floor_has_no_onset() {
    let cfg = SessionConfig {
        ripple: RippleConfig {
            amplitude_m: 0.002,
            ..RippleConfig::default()
        },
        rotations: 20,
        drift_m_per_rotation: 0.0,
        growth: None,
        merges: vec![],
        period_s: f64::NAN,
        seed: 3,
    };
    // Without the floor: a pattern from the first rotation, and an onset.
    let (_, seen) = run(&cfg, &AnalysisParams::default());
    assert!(seen.rotations.iter().all(|r| r.metrics.pattern));
    assert!(seen.onset.is_some());
    // With a floor above the ripples' amplitude: neither.
    let params = AnalysisParams {
        min_pattern_amplitude_m: 0.01,
        ..AnalysisParams::default()
    };
    let (_, floored) = run(&cfg, &params);
    assert!(floored.rotations.iter().all(|r| !r.metrics.pattern));
    assert!(floored.onset.is_none(), "{:?}", floored.onset);
}

/// 14 washboard ripples drifting 1.5 mm per rotation; two of them vanish
/// at rotations 10 and 20 (each ramps down over 2 rotations). Expected:
/// exactly two Merge events at rotation 10 +- 1 and 20 +- 1, counts 14 -> 13
/// -> 12, each positioned within half a wavelength of the crest that
/// vanished; per-rotation counts equal the truth away from the events.
/// Drift: cross-correlation within 0.2 mm per rotation of 1.5 mm (the
/// shift CRB here is ~0.01 mm; the margin covers the merging rotations);
/// crest tracking is less precise (the detection low-pass leaves crests
/// whose positions scatter by ~0.6 mm per crest at this noise, so the
/// median of 14 has a standard error ~0.15 mm): within 0.6 mm per
/// rotation, and its session mean within 0.1 mm.
#[test]
fn merges_and_drift_in_a_session() {
    let cfg = SessionConfig {
        ripple: RippleConfig {
            wavenumber: 14.0,
            spacing_jitter: 0.03,
            amplitude_spread: 0.1,
            ..RippleConfig::default()
        },
        rotations: 30,
        drift_m_per_rotation: 0.0015,
        growth: None,
        merges: vec![
            Merge {
                rotation: 10,
                ripple: 3,
                decay_rotations: 2,
            },
            Merge {
                rotation: 20,
                ripple: 9,
                decay_rotations: 2,
            },
        ],
        period_s: 1.6,
        seed: 42,
    };
    let (rots, a) = run(&cfg, &AnalysisParams::default());
    let lambda = PI / 14.0;
    assert_eq!(a.coarsening.len(), 2, "{:?}", a.coarsening);
    for (ev, (rot, before, after)) in a
        .coarsening
        .iter()
        .zip([(10u32, 14u32, 13u32), (20, 13, 12)])
    {
        assert_eq!(ev.kind, CoarseningKind::Merge);
        assert!(ev.rotation.abs_diff(rot) <= 1, "{ev:?}");
        assert_eq!((ev.count_before, ev.count_after), (before, after));
        // the vanished crest: present in truth at rot-1, absent at rot
        let prev = &rots[(rot - 1) as usize].truth.crest_positions_m;
        let next = &rots[rot as usize].truth.crest_positions_m;
        let gone: Vec<f64> = prev
            .iter()
            .copied()
            .filter(|x| {
                next.iter().all(|y| {
                    ((y - x).rem_euclid(PI)).min(PI - (y - x).rem_euclid(PI)) > 0.3 * lambda
                })
            })
            .collect();
        assert_eq!(gone.len(), 1);
        let p = ev.position_m.unwrap();
        let d = (p - gone[0]).rem_euclid(PI);
        assert!(
            d.min(PI - d) < 0.5 * lambda,
            "event at {p}, vanished crest at {}",
            gone[0]
        );
    }
    for (r, t) in a.rotations.iter().zip(&rots) {
        if [9u32, 10, 11, 19, 20, 21].contains(&r.rotation) {
            continue;
        }
        assert_eq!(
            r.metrics.ripple_count,
            Some(t.truth.count),
            "rotation {}",
            r.rotation
        );
    }
    let mut sum_t = 0.0;
    for r in a.rotations.iter().skip(1) {
        let d = r.drift_m_per_rotation.unwrap();
        let t = r.drift_tracking_m_per_rotation.unwrap();
        sum_t += t;
        assert!(
            (d - 0.0015).abs() < 2e-4,
            "rotation {}: xcorr {d}",
            r.rotation
        );
        assert!(
            (t - 0.0015).abs() < 6e-4,
            "rotation {}: tracking {t}",
            r.rotation
        );
        let v = r.drift_m_s.unwrap();
        assert!((v - d / 1.6).abs() < 1e-15);
    }
    let mean_t = sum_t / (a.rotations.len() - 1) as f64;
    assert!(
        (mean_t - 0.0015).abs() < 1e-4,
        "mean tracking drift {mean_t}"
    );
    assert!(a.rotations[0].drift_m_per_rotation.is_none());
}

/// The same merging session played backwards: every merge becomes a
/// split (a ripple appearing), at the mirrored rotation +- 1 and with the
/// counts swapped.
#[test]
fn reversed_merges_are_splits() {
    let cfg = SessionConfig {
        ripple: RippleConfig {
            wavenumber: 14.0,
            spacing_jitter: 0.03,
            amplitude_spread: 0.1,
            ..RippleConfig::default()
        },
        rotations: 30,
        drift_m_per_rotation: 0.0,
        growth: None,
        merges: vec![Merge {
            rotation: 10,
            ripple: 3,
            decay_rotations: 2,
        }],
        period_s: 1.6,
        seed: 43,
    };
    let rots = generate_session(&cfg);
    let input: Vec<(u32, Profile<'_>, f64)> = rots
        .iter()
        .rev()
        .enumerate()
        .map(|(i, r)| (i as u32, Profile::new(&r.heights_m, PI), 1.6))
        .collect();
    let a = analyze_session(&input, &AnalysisParams::default());
    assert_eq!(a.coarsening.len(), 1, "{:?}", a.coarsening);
    let ev = &a.coarsening[0];
    assert_eq!(ev.kind, CoarseningKind::Split);
    assert_eq!((ev.count_before, ev.count_after), (13, 14));
    // forward: gone from rotation 10 on; backward index of rotation 9 is 20
    assert!(ev.rotation.abs_diff(20) <= 1, "{ev:?}");
    let lambda = PI / 14.0;
    let wrapped = |d: f64| d.rem_euclid(PI).min(PI - d.rem_euclid(PI));
    let (with, without) = (
        &rots[9].truth.crest_positions_m,
        &rots[10].truth.crest_positions_m,
    );
    let new: Vec<f64> = with
        .iter()
        .copied()
        .filter(|x| without.iter().all(|y| wrapped(y - x) > 0.3 * lambda))
        .collect();
    assert_eq!(new.len(), 1);
    let p = ev.position_m.unwrap();
    assert!(
        wrapped(p - new[0]) < 0.5 * lambda,
        "split at {p}, new crest at {}",
        new[0]
    );
}

/// A localized patch that grows from rotation 30 (amplitude factor 0.02,
/// growth 0.2 per rotation, saturating at rotation 50). Expected: no alarm
/// before rotation 30 (the chance of a false alarm in 30 noise rotations at
/// the default 1e-4 per rotation is 0.3%, and the seed is fixed), an alarm no
/// later than the first rotation at which the pattern's Fourier line
/// reaches 13 dB per bin (there a single rotation's score alone, ~20 -
/// ln(150) = 15, exceeds the CUSUM threshold), an onset position inside the
/// patch, and per-rotation growth rates of 0.2 within 4 standard deviations:
/// the log-amplitude of a line at per-bin SNR `rho` has standard deviation
/// `1/sqrt(2 rho)`, so a difference of two rotations `sqrt(1/(2 rho_1) + 1/(2 rho_2))`.
#[test]
fn onset_of_a_growing_patch() {
    let ripple = RippleConfig {
        wavenumber: 30.0,
        patch: Some((2.0, 0.6)),
        noise_sigma_m: 0.0003,
        ..RippleConfig::default()
    };
    let cfg = SessionConfig {
        ripple,
        rotations: 60,
        drift_m_per_rotation: 0.0,
        growth: Some(Growth {
            start_rotation: 30,
            initial_fraction: 0.02,
            rate_per_rotation: 0.2,
        }),
        merges: vec![],
        period_s: f64::NAN,
        seed: 7,
    };
    let (rots, a) = run(&cfg, &AnalysisParams::default());
    let onset = a.onset.clone().unwrap();
    let n = cfg.ripple.n_samples as f64;
    let rho: Vec<f64> = rots
        .iter()
        .map(|r| r.truth.fourier_amplitude_m.powi(2) * n / (4.0 * cfg.ripple.noise_sigma_m.powi(2)))
        .collect();
    let first_13db = rots
        .iter()
        .zip(&rho)
        .find(|(_, s)| **s >= 10f64.powf(1.3))
        .unwrap()
        .0
        .rotation;
    eprintln!("{onset:?}, 13 dB at {first_13db}");
    assert!(
        onset.alarm_rotation >= 30,
        "false alarm at {}",
        onset.alarm_rotation
    );
    assert!(
        onset.alarm_rotation <= first_13db,
        "alarm {} after 13 dB at {first_13db}",
        onset.alarm_rotation
    );
    assert!(onset.rotation >= 30 && onset.rotation <= onset.alarm_rotation);
    let p = onset.position_m.unwrap();
    assert!((2.0..2.6).contains(&p), "onset position {p}");
    assert!(
        a.rotations.iter().all(|r| r.drift_m_s.is_none()),
        "no period, no m/s"
    );
    let mut checked = 0;
    for r in &a.rotations[(first_13db as usize + 1)..=50] {
        let i = r.rotation as usize;
        let sd = (0.5 / rho[i] + 0.5 / rho[i - 1]).sqrt();
        let g = r.growth_rate_per_rotation.unwrap();
        assert!(
            (g - 0.2).abs() < 4.0 * sd,
            "rotation {}: growth {g}, sd {sd}",
            r.rotation
        );
        checked += 1;
    }
    assert!(checked >= 5);
}

/// Pure white noise: the single-rotation detector fires at its stated
/// probability and the CUSUM alarms at its stated rate. 20000 rotations of
/// N = 512 at p = 0.01 give 200 expected events (Poisson sd 14); the
/// tolerance [0.6, 1.4] x stated also covers the ~10% conservatism of
/// treating band bins as independent given a shared noise estimate.
#[test]
fn false_alarm_rates_on_pure_noise() {
    let p = 0.01;
    let params = AnalysisParams {
        pattern_false_alarm: p,
        ..AnalysisParams::default()
    };
    let cfg = RippleConfig {
        n_samples: 512,
        amplitude_m: 0.0,
        tilt_m: 0.001,
        ..RippleConfig::default()
    };
    let mut an = RotationAnalyzer::new();
    let mut cusum = Cusum::new(2.0, p).unwrap();
    let h = cusum_threshold(2.0, p).unwrap();
    assert!((cusum.threshold - h).abs() < 1e-12);
    let rotations = 20_000;
    let (mut single, mut alarms) = (0u32, 0u32);
    let mut rng = SplitMix64::new(99);
    for _ in 0..rotations {
        let (hgt, _) = generate_rotation(&cfg, rng.next_u64());
        let m = an.analyze(&Profile::new(&hgt, PI), &params);
        single += u32::from(m.pattern);
        if cusum.push(m.detection_score) {
            alarms += 1;
            cusum.reset();
        }
    }
    let expected = p * rotations as f64;
    eprintln!("single {single}, cusum {alarms}, expected {expected}");
    for (name, k) in [("single-rotation", single), ("cusum", alarms)] {
        let r = f64::from(k) / expected;
        assert!(
            (0.6..=1.4).contains(&r),
            "{name}: {k} events, expected {expected}"
        );
    }
}

/// Critical speed: 16 speeds from 1.0 to 2.5 m/s, A^2 = 4e-5 (v - 1.5) + 1e-5 (noise floor) plus
/// Gaussian noise of 2e-6 m^2 in A^2, 300 datasets. The fitted v_c must be
/// nearly unbiased (mean error within a third of the typical reported
/// sigma; a hinge fit has a small bias from noise at the kink) and the
/// reported one-sigma uncertainty honest: |error| < 2 sigma in 85-99% of
/// the datasets (95% nominal).
#[test]
fn critical_speed_fit_is_calibrated() {
    let mut rng = SplitMix64::new(5);
    let (mut inside, mut sum_err, mut sum_sigma) = (0, 0.0, 0.0);
    let trials = 300;
    for _ in 0..trials {
        let pts: Vec<(f64, f64)> = (0..16)
            .map(|i| {
                let v = 1.0 + 0.1 * i as f64;
                let a2 = 4e-5 * (v - 1.5f64).max(0.0) + 1e-5 + 2e-6 * rng.gaussian();
                (v, a2.max(0.0).sqrt())
            })
            .collect();
        let f = fit_critical_speed(&pts).unwrap();
        let e = f.v_c_m_s - 1.5;
        sum_err += e;
        sum_sigma += f.uncertainty_m_s;
        if e.abs() < 2.0 * f.uncertainty_m_s {
            inside += 1;
        }
    }
    let frac = f64::from(inside) / trials as f64;
    let bias = sum_err / trials as f64;
    let sigma = sum_sigma / trials as f64;
    eprintln!("coverage {frac}, bias {bias}, mean sigma {sigma}");
    assert!(bias.abs() < sigma / 3.0, "bias {bias} vs sigma {sigma}");
    assert!((0.85..=0.99).contains(&frac), "coverage {frac}");
}

/// The same rotation analysed alone and inside a session gives the same metrics.
#[test]
fn session_metrics_match_single_rotation() {
    let cfg = RippleConfig {
        shape: Shape::washboard(),
        ..RippleConfig::default()
    };
    let (h, _) = generate_rotation(&cfg, 3);
    let p = Profile::new(&h, PI);
    let single = washboard_analysis::analyze_rotation(&p, &AnalysisParams::default());
    let s = analyze_session(&[(5, p, 1.0), (6, p, 1.0)], &AnalysisParams::default());
    assert_eq!(s.rotations[0].metrics, single);
    assert_eq!(s.rotations[0].rotation, 5);
    // identical profiles: zero drift by both methods
    assert!(s.rotations[1].drift_m_per_rotation.unwrap().abs() < 1e-9);
    assert!(s.rotations[1].drift_tracking_m_per_rotation.unwrap().abs() < 1e-9);
    let _ = noise_sigma_for_snr_per_bin(1.0, 4, 0.0);
}

/// A session is a washboard when its line stands out and also grew: the
/// same ripples present from the first rotation at full height are a
/// pattern in every rotation but not a washboard the session saw grow
/// (unless the growth requirement is lifted), while the same ripples
/// growing from a tenth of their height are one.
#[test]
fn a_washboard_is_a_pattern_that_grew() {
    let base = SessionConfig {
        ripple: RippleConfig::default(),
        rotations: 24,
        drift_m_per_rotation: 0.001,
        growth: None,
        merges: vec![],
        period_s: 1.6,
        seed: 11,
    };
    let (_, steady) = run(&base, &AnalysisParams::default());
    assert!(steady.rotations.iter().all(|r| r.metrics.pattern));
    let g = steady.growth.unwrap();
    assert!((g.ratio - 1.0).abs() < 0.2, "{g:?}");
    assert_eq!(steady.washboard, Some(false));
    let lifted = AnalysisParams {
        growth_min_ratio: 0.0,
        ..AnalysisParams::default()
    };
    assert_eq!(run(&base, &lifted).1.washboard, Some(true));
    let growing = SessionConfig {
        growth: Some(Growth {
            start_rotation: 0,
            initial_fraction: 0.1,
            rate_per_rotation: 0.15,
        }),
        ..base
    };
    let (_, grew) = run(&growing, &AnalysisParams::default());
    assert!(grew.growth.unwrap().ratio > 5.0, "{:?}", grew.growth);
    assert_eq!(grew.washboard, Some(true));
}
