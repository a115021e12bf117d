//! No panic and no NaN on any finite input (and a clean refusal of
//! non-finite input), by property tests and explicit edge cases.
#![allow(clippy::unwrap_used)]

use proptest::prelude::*;
use washboard_analysis::{
    AnalysisParams, Profile, RotationMetrics, analyze_rotation, analyze_session, drift_tracking,
    drift_xcorr, fit_critical_speed,
};

fn assert_clean(m: &RotationMetrics, c: f64) {
    let opts = [
        m.fft_wavenumber,
        m.wavelength_m,
        m.fft_wavelength_m,
        m.mean_crest_spacing_m,
        m.amplitude_m,
        m.fourier_amplitude_m,
        m.energy_peak_position_m,
    ];
    for v in opts.iter().flatten() {
        assert!(v.is_finite(), "non-finite metric in {m:?}");
    }
    assert!(m.noise_floor_m.is_finite() && m.noise_floor_m >= 0.0);
    assert!(m.detection_score.is_finite() && m.peak_power_ratio.is_finite());
    for &x in &m.crest_positions_m {
        assert!(
            x.is_finite() && x >= 0.0 && x < c,
            "crest {x} outside [0, {c})"
        );
    }
    assert!(m.crest_heights_m.iter().all(|h| h.is_finite()));
    assert!(
        m.steep_face_positions_m
            .iter()
            .all(|x| x.is_finite() && *x >= 0.0 && *x < c)
    );
    assert!(
        m.steep_face_positions_m.is_empty()
            || m.steep_face_positions_m.len() == m.crest_positions_m.len()
    );
    assert_eq!(m.crest_heights_m.len(), m.crest_positions_m.len());
    if let Some(n) = m.ripple_count {
        assert_eq!(n as usize, m.crest_positions_m.len());
        assert!(m.pattern);
    }
    for p in [m.patch, m.crest_patch].iter().flatten() {
        assert!(p.start_m.is_finite() && p.length_m.is_finite() && p.length_m >= 0.0);
    }
    if !m.pattern {
        assert!(m.ripple_count.is_none() && m.fft_wavenumber.is_none());
    }
}

fn heights() -> impl Strategy<Value = Vec<f64>> {
    let scale = prop_oneof![
        Just(1e-300),
        Just(1e-9),
        Just(1e-3),
        Just(1.0),
        Just(1e150),
        Just(1e300)
    ];
    (prop::collection::vec(-1.0f64..1.0, 0..300), scale)
        .prop_map(|(v, s)| v.into_iter().map(|x| x * s).collect())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn rotation_never_panics_or_nans(h in heights(), c in prop_oneof![Just(1e-6), Just(1.0), Just(2.5), Just(1e6)]) {
        let m = analyze_rotation(&Profile::new(&h, c), &AnalysisParams::default());
        assert_clean(&m, c);
        prop_assert_eq!(m.input_ok, h.len() >= 16);
    }

    #[test]
    fn drift_and_session_never_panic(a in heights(), b in heights(), wl in -1.0f64..2.0) {
        let pa = Profile::new(&a, 3.0);
        let pb = Profile::new(&b, 3.0);
        if let Some(d) = drift_xcorr(&pa, &pb, wl, &AnalysisParams::default()) {
            prop_assert!(d.is_finite() && d.abs() <= 0.5 * wl.abs() + 3.0 / a.len().max(1) as f64);
        }
        let s = analyze_session(&[(0, pa, 1.0), (1, pb, f64::NAN), (1, pb, 0.0)], &AnalysisParams::default());
        prop_assert_eq!(s.rotations.len(), 3);
        for r in &s.rotations {
            assert_clean(&r.metrics, 3.0);
            for v in [r.drift_m_per_rotation, r.drift_tracking_m_per_rotation, r.drift_m_s, r.growth_rate_per_rotation].iter().flatten() {
                prop_assert!(v.is_finite());
            }
            prop_assert!(r.cusum.is_finite());
        }
    }

    #[test]
    fn tracking_and_fit_never_panic(
        p in prop::collection::vec(-10.0f64..10.0, 0..20),
        q in prop::collection::vec(-10.0f64..10.0, 0..20),
        pts in prop::collection::vec((0.0f64..5.0, -1.0f64..1.0), 0..20),
    ) {
        if let Some(m) = drift_tracking(&p, &q, 3.0, 0.3) {
            prop_assert!(m.drift_m.is_finite() && m.drift_m.abs() <= 1.5);
            prop_assert_eq!(m.pairs.len() + m.unmatched_prev.len(), p.len());
            prop_assert_eq!(m.pairs.len() + m.unmatched_next.len(), q.len());
        }
        if let Some(f) = fit_critical_speed(&pts) {
            prop_assert!(f.v_c_m_s.is_finite() && f.uncertainty_m_s.is_finite() && f.uncertainty_m_s >= 0.0);
        }
    }
}

fn wild() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(0.0),
        Just(-1.0),
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(1e-300),
        Just(1e300),
        0.0f64..10.0,
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 150, ..ProptestConfig::default() })]

    /// Arbitrary (even nonsensical) parameters on a real washboard profile:
    /// no panic, no NaN.
    #[test]
    fn arbitrary_params_never_panic(
        a in wild(), b in wild(), c in wild(), d in wild(), e in wild(), f in wild(),
        g in wild(), h in wild(), tilt in 0usize..3000, iters in 0u32..10, crest in any::<bool>(),
    ) {
        let params = AnalysisParams {
            tilt_harmonics: tilt,
            min_wavelength_m: a,
            max_wavelength_m: b,
            min_samples_per_wavelength: c,
            pattern_false_alarm: d,
            min_pattern_amplitude_m: 0.0,
            ml_iterations: iters,
            crest_methods: crest,
            crest_lowpass_harmonics: e,
            crest_height_smoothing_m: f,
            crest_hysteresis_sigmas: g,
            crest_min_relative_height: h,
            patch_window_wavelengths: a,
            patch_threshold_fraction: b,
            patch_noise_factor: c,
            patch_full_coverage: d,
            drift_bin_snr_gate: e,
            tracking_gate_wavelengths: f,
            onset_false_alarm_per_rotation: g,
            onset_cusum_reference: h,
            ..AnalysisParams::default()
        };
        let cfg = washboard_analysis::synthetic::RippleConfig { n_samples: 512, ..Default::default() };
        let (p1, _) = washboard_analysis::synthetic::generate_rotation(&cfg, 1);
        let (p2, _) = washboard_analysis::synthetic::generate_rotation(&cfg, 2);
        let c0 = cfg.circumference_m;
        let s = analyze_session(&[(0, Profile::new(&p1, c0), 1.0), (1, Profile::new(&p2, c0), 1.0)], &params);
        for r in &s.rotations {
            assert_clean(&r.metrics, c0);
            for v in [r.drift_m_per_rotation, r.drift_tracking_m_per_rotation, r.growth_rate_per_rotation].iter().flatten() {
                prop_assert!(v.is_finite());
            }
        }
    }
}

#[test]
fn edge_cases() {
    let p = AnalysisParams::default();
    for h in [
        vec![],
        vec![1.0],
        vec![1.0, 2.0],
        vec![0.0; 4096],
        vec![0.37; 4096],
        vec![1e308; 64],
        vec![-1e308; 64],
    ] {
        let m = analyze_rotation(&Profile::new(&h, 3.0), &p);
        assert_clean(&m, 3.0);
        assert!(!m.pattern, "{} samples", h.len());
    }
    let mut bad = vec![0.0; 256];
    bad[7] = f64::NAN;
    let m = analyze_rotation(&Profile::new(&bad, 3.0), &p);
    assert!(!m.input_ok && !m.pattern);
    bad[7] = f64::INFINITY;
    assert!(!analyze_rotation(&Profile::new(&bad, 3.0), &p).input_ok);
    let ok = vec![0.0; 256];
    for c in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(
            !analyze_rotation(&Profile::new(&ok, c), &p).input_ok,
            "circumference {c}"
        );
    }
    // alternating +-1e308: huge, finite, valid
    let alt: Vec<f64> = (0..256)
        .map(|i| if i % 2 == 0 { 1e308 } else { -1e308 })
        .collect();
    assert_clean(&analyze_rotation(&Profile::new(&alt, 3.0), &p), 3.0);
    let s = analyze_session(&[], &p);
    assert!(s.rotations.is_empty() && s.onset.is_none() && s.coarsening.is_empty());
}
