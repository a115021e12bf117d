//! The measures against golden values computed independently, with numpy
//! (FFT convolution for the running mean, `np.fft.rfft` for the modes,
//! `np.polyfit` for the power law), on the same deterministic inputs: a
//! drifting two-mode bed with a fixed crater, and a noisy hinge.
#![allow(clippy::unwrap_used)]

use std::f64::consts::PI;
use washboard_analysis::*;

const N: usize = 750;
const C: f64 = 3.0;

/// Pass `p`: 4 and 3 mm modes at 0.5 and 0.6 m drifting 17 mm a pass,
/// 1 mm of deterministic texture, a 20 mm crater over the first 90 mm.
fn bed(p: usize) -> Vec<f64> {
    (0..N)
        .map(|i| {
            let x = i as f64 / N as f64;
            let s = 0.017 * p as f64 / 3.0;
            0.004 * (2.0 * PI * 6.0 * (x - s)).cos()
                + 0.003 * (2.0 * PI * 5.0 * (x - s) + 0.4).cos()
                + 0.001 * ((i * i + 7 * p) as f64 * 0.37).sin()
                + if x < 0.03 { -0.02 } else { 0.0 }
        })
        .collect()
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs()
}

#[test]
fn bed_measures_match_the_golden_values() {
    let passes: Vec<Vec<f64>> = (0..12).map(bed).collect();
    let sm = Smoothing::default();
    let mp = ModeParams::default();
    assert!(close(
        bed_rms_m(&passes[0]).unwrap(),
        4.278525187563761e-3,
        1e-12
    ));
    assert!(close(
        smoothed_rms_m(&passes[0], C, &sm).unwrap(),
        4.010078187149045e-3,
        1e-12
    ));
    assert_eq!(spectral_wavelength_m(&passes[0], C, &sm, &mp), Some(0.5));
    let s = ModeSpectrum::of_passes(&passes, C, &sm).unwrap();
    let l = s.long_modes(&mp).unwrap();
    assert_eq!(l.strongest.n, 6);
    assert!(close(l.strongest.amplitude_m, 3.3420523190083964e-3, 1e-12));
    assert_eq!(
        (l.close_shortest_wavelength_m, l.close_longest_wavelength_m),
        (0.5, 0.5)
    );
    assert!(close(l.centroid_wavelength_m, 5.48757259589701e-1, 1e-12));
    let top: Vec<(usize, f64)> = s
        .strongest(3, &mp)
        .iter()
        .map(|m| (m.n, m.amplitude_m))
        .collect();
    let golden = [
        (6, 3.3420523190083964e-3),
        (5, 2.1141381156567053e-3),
        (1, 1.2246647166274359e-3),
    ];
    for ((n, a), (gn, ga)) in top.iter().zip(golden) {
        assert_eq!(*n, gn);
        assert!(close(*a, ga, 1e-12), "{a} vs {ga}");
    }
    // Integer lags: 12 samples (48 mm) over the 3 passes, against a
    // drift of 17 mm a pass: the fixed crater (left in the later pass of
    // each pair) and the texture pull the peak back.
    let int = LaggedDriftParams {
        subsample: None,
        ..LaggedDriftParams::default()
    };
    let d = lagged_drift(&passes, C, &int).unwrap();
    assert!(close(d.drift_m_per_pass, 0.016, 1e-12), "{d:?}");
}

#[test]
fn fits_match_the_golden_values() {
    let pts: Vec<(f64, f64)> = (0..12)
        .map(|i| {
            let v = 1.0 + 0.15 * i as f64;
            let y = 0.002 + 0.004 * (v - 1.6).max(0.0) + 0.0004 * ((i * 7) as f64).sin();
            (v, y.sqrt())
        })
        .collect();
    // The hinge's golden-section search stops within ~1e-9 of the minimum.
    let f = fit_critical_speed(&pts).unwrap();
    assert!(close(f.v_c_m_s, 1.808579564942, 1e-8), "{f:?}");
    assert!(close(f.uncertainty_m_s, 2.538649112217e-2, 1e-6), "{f:?}");
    assert!(close(f.slope_m2_per_m_s, 5.177298689345e-3, 1e-6));
    assert!(close(f.baseline_m2, 2.255131514759e-3, 1e-6));
    let l = fit_line(&pts).unwrap();
    assert!(close(l.slope, 2.202260583748e-2, 1e-10));
    assert!(close(
        l.slope_standard_error.unwrap(),
        2.832886924646e-3,
        1e-10
    ));
    let p = fit_power_law(&pts).unwrap();
    assert!(close(p.prefactor, 4.032054982354e-2, 1e-10));
    assert!(close(p.exponent, 5.990422572026e-1, 1e-10));
    assert!(close(p.relative_residual_rms, 9.415301109746e-2, 1e-10));
    let q = fit_proportional(&pts).unwrap();
    assert!(close(q.slope, 3.082104714287e-2, 1e-10));
    assert!(close(q.relative_residual_rms, 1.39540764578e-1, 1e-10));
}
