//! The measured-bed fixtures (`fixtures/measured-beds/`, made by
//! `examples/measured_beds.rs`): each file read back as a profile gives
//! the verdict and count its table row states; flat red beds are not
//! patterns, and the white-floor test, kept for comparison, says they are.
#![allow(clippy::unwrap_used)]

use std::path::PathBuf;
use washboard_analysis::{AnalysisParams, PatternBackground, Profile, RotationAnalyzer};

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/measured-beds")
}

/// Heights of a two-column `x_m,height_m` CSV with a header.
fn heights(file: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(dir().join(file)).unwrap();
    text.lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().parse::<f64>().unwrap())
        .collect()
}

#[test]
fn fixtures_give_their_stated_verdicts() {
    let table = std::fs::read_to_string(dir().join("beds.csv")).unwrap();
    let mut an = RotationAnalyzer::new();
    let white = AnalysisParams {
        pattern_background: PatternBackground::WhiteFloor,
        ..AnalysisParams::default()
    };
    let mut rows = 0;
    for line in table.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let (file, count): (&str, u32) = (f[0], f[1].parse().unwrap());
        let h = heights(file);
        assert_eq!(h.len(), 4096, "{file}");
        let p = Profile::new(&h, 4.46);
        let m = an.analyze(&p, &AnalysisParams::default());
        if count == 0 {
            assert!(!m.pattern, "{file}: flat bed called a pattern");
            if f[4] != "0" {
                // a red bed: the white-floor test calls it rippled
                assert!(an.analyze(&p, &white).pattern, "{file}: white floor");
            }
        } else {
            assert!(m.pattern, "{file}: ripples missed");
            assert_eq!(m.ripple_count, Some(count), "{file}");
        }
        rows += 1;
    }
    assert_eq!(rows, 6);
}
