//! Beds as they are measured: red (1/k^n) texture, run-out, profiler
//! noise, shoulders on the ripples' flanks. The targets:
//! - flat beds with red backgrounds (spectral slope 0 to -3, rms 0.5-3
//!   mm, 4096 samples): false "pattern" rate <= 5 % per profile;
//! - ripples of amplitude >= 3x the background rms on those beds:
//!   detected >= 95 %, count exact >= 95 % with shoulders up to 20 % of the
//!   amplitude;
//! - the white-floor test, kept for comparison, does fail on them (so
//!   these tests can tell the two apart).
#![allow(clippy::unwrap_used)]

use washboard_analysis::synthetic::{MeasuredBed, generate_measured_bed};
use washboard_analysis::{AnalysisParams, PatternBackground, Profile, RotationAnalyzer};

const N: usize = 4096;
/// A 1.42 m diameter table's track, as measured beds come from.
const C_M: f64 = 4.46;
const SLOPES: [f64; 4] = [0.0, -1.0, -2.0, -3.0];
const RMS_M: [f64; 3] = [0.0005, 0.001, 0.003];

/// A flat bed: red texture, run-out, 50 um of white profiler noise.
fn flat_bed(rms_m: f64, slope: f64, seed: u64) -> Vec<f64> {
    let bed = MeasuredBed {
        n_samples: N,
        circumference_m: C_M,
        background_rms_m: rms_m,
        background_slope: slope,
        ..MeasuredBed::default()
    };
    generate_measured_bed(&bed, seed).0
}

fn false_pattern_rate(test: PatternBackground, slope: f64, rms_m: f64, trials: u64) -> f64 {
    let params = AnalysisParams {
        pattern_background: test,
        ..AnalysisParams::default()
    };
    let mut an = RotationAnalyzer::new();
    let hits = (0..trials)
        .filter(|&s| {
            let h = flat_bed(rms_m, slope, 1000 + s);
            an.analyze(&Profile::new(&h, C_M), &params).pattern
        })
        .count();
    hits as f64 / trials as f64
}

#[test]
fn flat_red_beds_are_not_patterns() {
    // 40 beds per cell; at the stated 1e-4 per profile none is expected, and
    // two (5 %) is the target's limit.
    for slope in SLOPES {
        for rms_m in RMS_M {
            let rate = false_pattern_rate(PatternBackground::Continuum, slope, rms_m, 40);
            eprintln!("slope {slope} rms {rms_m}: false pattern rate {rate}");
            assert!(rate <= 0.05, "slope {slope}, rms {rms_m} m: {rate}");
        }
    }
}

#[test]
fn the_white_floor_test_calls_red_beds_rippled() {
    // What the continuum test replaces: on a 1/k^2 bed of 1 mm rms every
    // profile is a "pattern" against the white floor.
    let rate = false_pattern_rate(PatternBackground::WhiteFloor, -2.0, 0.001, 10);
    assert!(rate >= 0.9, "white-floor false pattern rate {rate}");
}

/// Washboard ripples of crest height `height_m` on a red bed, with a
/// shoulder of `shoulder` x the height on every second ripple's stoss
/// flank. Returns the profile and the true count.
fn rippled_bed(
    k: f64,
    height_m: f64,
    rms_m: f64,
    slope: f64,
    shoulder: f64,
    seed: u64,
) -> (Vec<f64>, u32) {
    let bed = MeasuredBed {
        n_samples: N,
        circumference_m: C_M,
        background_rms_m: rms_m,
        background_slope: slope,
        ripples: Some((k, height_m)),
        shoulder_fraction: shoulder,
        ..MeasuredBed::default()
    };
    generate_measured_bed(&bed, seed)
}

/// Detection and exact-count rates over beds of every slope and rms in
/// the target's range, 12 beds per (rms, slope, shoulder) cell, for `k`
/// ripples of crest height (peak to trough) `height_over_rms` x the
/// background rms. Returns `(slope, shoulder, detected, exact)` rows.
fn rates(k: f64, height_over_rms: f64) -> Vec<(f64, f64, f64, f64)> {
    let params = AnalysisParams::default();
    let mut an = RotationAnalyzer::new();
    let mut rows = Vec::new();
    for slope in SLOPES {
        for shoulder in [0.0, 0.1, 0.2] {
            let (mut total, mut found, mut exact) = (0, 0, 0);
            for rms_m in RMS_M {
                for s in 0..12u64 {
                    let seed = 5000 + s + 100 * k as u64;
                    let (h, count) =
                        rippled_bed(k, height_over_rms * rms_m, rms_m, slope, shoulder, seed);
                    let m = an.analyze(&Profile::new(&h, C_M), &params);
                    total += 1;
                    found += usize::from(m.pattern);
                    exact += usize::from(m.ripple_count == Some(count));
                }
            }
            let (f, e) = (found as f64 / total as f64, exact as f64 / total as f64);
            eprintln!(
                "k {k} height/rms {height_over_rms} slope {slope} shoulder {shoulder}: detected {f:.3}, count exact {e:.3}"
            );
            rows.push((slope, shoulder, f, e));
        }
    }
    rows
}

#[test]
fn ripples_three_times_the_background_are_found_and_counted() {
    // The target, with "amplitude" read as the semi-amplitude (half the
    // crest height, a sinusoid's amplitude): crest height 6x the
    // background rms, 9 and 20 ripples on the track, shoulders up to 20 %
    // of the crest height. >= 95 % detected and counted exactly in every
    // (slope, shoulder) cell of 36 beds.
    for k in [9.0, 20.0] {
        for (slope, shoulder, f, e) in rates(k, 6.0) {
            assert!(
                f >= 0.95,
                "k {k} slope {slope} shoulder {shoulder}: detected {f}"
            );
            assert!(
                e >= 0.95,
                "k {k} slope {slope} shoulder {shoulder}: count exact {e}"
            );
        }
    }
}

#[test]
fn ripples_with_crests_three_times_the_background() {
    // The stricter reading, crest height 3x the rms: the target is missed
    // in places, and this test guards the measured rates (printed) against
    // regression. Exact counts of twenty ripples on a pink (1/k) bed fall
    // to about 89 %: at 3x, the background's wiggles at the ripples' own
    // scale make or merge a crest. Nine uneven ripples (5 % spacing
    // jitter, 10 % height spread) sometimes stand only 15-30 times above
    // the continuum made of the bed and of their own unevenness, near the
    // threshold for 4096 samples at the default false-alarm rate.
    for (slope, shoulder, f, e) in rates(20.0, 3.0) {
        assert!(
            f >= 0.95,
            "k 20 slope {slope} shoulder {shoulder}: detected {f}"
        );
        assert!(
            e >= 0.85,
            "k 20 slope {slope} shoulder {shoulder}: count exact {e}"
        );
    }
    for (slope, shoulder, f, e) in rates(9.0, 3.0) {
        assert!(
            f >= 0.6,
            "k 9 slope {slope} shoulder {shoulder}: detected {f}"
        );
        assert!(
            e >= 0.6,
            "k 9 slope {slope} shoulder {shoulder}: count exact {e}"
        );
    }
}

#[test]
fn a_bump_on_a_flank_is_not_a_crest() {
    // The measured case: nine clear crests 30 mm high and a 3.5 mm bump on
    // one ripple's flank, wherever it sits on the flank.
    let lambda = C_M / 9.0;
    let dx = C_M / N as f64;
    let mut an = RotationAnalyzer::new();
    for at in [0.1, 0.2, 0.3, 0.45] {
        let (mut h, count) = rippled_bed(9.0, 0.03, 0.0005, -2.0, 0.0, 3);
        // The first crest is at 0.1 m with its steep face forward: the
        // bump goes on its gentle (stoss) flank, `at` spacings upstream.
        for (i, v) in h.iter_mut().enumerate() {
            let d = (i as f64 * dx - (0.1 - at * lambda).rem_euclid(C_M)) / (0.03 * lambda);
            *v += 0.0035 * (-0.5 * d * d).exp();
        }
        let m = an.analyze(&Profile::new(&h, C_M), &AnalysisParams::default());
        assert_eq!(
            m.ripple_count,
            Some(count),
            "bump {at} spacings up the flank"
        );
    }
}
