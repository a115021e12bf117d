//! The analysis on the repository's import fixtures (fixtures/import, made
//! by fixtures/make_import_fixtures.py, whose ripple parameters are the
//! truth here): sawtooth-like asymmetric ripples with a very steep lee face
//! (10% of the wavelength) and flat troughs.
#![allow(clippy::unwrap_used)]

use std::path::PathBuf;
use washboard_analysis::{AnalysisParams, Profile, analyze_rotation, analyze_session};

fn fixture(name: &str) -> String {
    let manifest_dir = std::env::var("CARGO_MANIFEST_DIR").unwrap();
    let p: PathBuf = [
        manifest_dir.as_str(),
        "..",
        "..",
        "fixtures",
        "import",
        name,
    ]
    .iter()
    .collect();
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// ripples.csv: 6 rotations of 512 samples, 8 ripples on C = 2 pi 0.48 m,
/// height 4 + r mm above the flat, drifting 12 mm per rotation, +-0.1 mm
/// uniform noise. Expected: 8 crests every rotation, crest height within
/// 10% of the truth (a 3.8 mm lee face is less than one 5.9 mm sample, so
/// the sampled crest can be lower by up to a sample's worth of the stoss
/// slope, 6%), drift within 1 mm per rotation by both methods (the
/// sampling of the steep face moves by a non-integer number of samples
/// each rotation), growth rate within 0.05 of ln((4 + r)/(3 + r)).
#[test]
fn ripples_csv() {
    let text = fixture("ripples.csv");
    let mut rot: Vec<Vec<f64>> = vec![Vec::new(); 6];
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let r: usize = f[0].parse().unwrap();
        rot[r].push(f[2].parse().unwrap());
    }
    let c = 2.0 * std::f64::consts::PI * 0.48;
    let input: Vec<(u32, Profile<'_>, f64)> = rot
        .iter()
        .enumerate()
        .map(|(i, h)| (i as u32, Profile::new(h, c), 1.5))
        .collect();
    let s = analyze_session(&input, &AnalysisParams::default());
    for (i, r) in s.rotations.iter().enumerate() {
        let m = &r.metrics;
        assert!(m.pattern, "rotation {i}");
        assert_eq!(m.ripple_count, Some(8), "rotation {i}");
        assert!((m.wavelength_m.unwrap() - c / 8.0).abs() < 1e-12);
        let truth = 0.004 + 0.001 * i as f64;
        let a = m.amplitude_m.unwrap();
        assert!(
            (a / truth - 1.0).abs() < 0.1,
            "rotation {i}: amplitude {a} vs {truth}"
        );
        if i > 0 {
            let d = r.drift_m_per_rotation.unwrap();
            let t = r.drift_tracking_m_per_rotation.unwrap();
            assert!((d - 0.012).abs() < 1e-3, "rotation {i}: xcorr drift {d}");
            assert!((t - 0.012).abs() < 1e-3, "rotation {i}: tracking drift {t}");
            assert!((r.drift_m_s.unwrap() - d / 1.5).abs() < 1e-15);
            let g = r.growth_rate_per_rotation.unwrap();
            let gt = ((4.0 + i as f64) / (3.0 + i as f64)).ln();
            assert!((g - gt).abs() < 0.05, "rotation {i}: growth {g} vs {gt}");
        }
    }
    assert!(s.coarsening.is_empty(), "{:?}", s.coarsening);
    assert_eq!(s.onset.as_ref().unwrap().alarm_rotation, 0);
}

/// pass-05.txt and pass-80.txt: 360 samples, 9 noise-free ripples of 2 mm
/// and 32 mm: 9 crests, heights within 10%.
#[test]
fn pass_files() {
    for (name, h) in [("pass-05.txt", 0.002), ("pass-80.txt", 0.032)] {
        let text = fixture(name);
        let heights: Vec<f64> = text
            .lines()
            .filter(|l| !l.trim_start().starts_with('#') && !l.trim().is_empty())
            .map(|l| l.split_whitespace().nth(1).unwrap().parse::<f64>().unwrap() * 1e-3)
            .collect();
        assert_eq!(heights.len(), 360);
        let c = 2.0 * std::f64::consts::PI * 0.48;
        let m = analyze_rotation(&Profile::new(&heights, c), &AnalysisParams::default());
        assert!(m.pattern, "{name}");
        assert_eq!(m.ripple_count, Some(9), "{name}");
        let a = m.amplitude_m.unwrap();
        assert!((a / h - 1.0).abs() < 0.1, "{name}: amplitude {a} vs {h}");
        assert!((m.fft_wavenumber.unwrap() - 9.0).abs() < 0.05, "{name}");
    }
}
