//! How far one level of the model hierarchy (full DEM, active zone,
//! coarse grains, reduced model) lies from the level above it, on the
//! ripple metrics of the pattern analysis.
//!
//! Single passes of a short DEM run are too noisy to compare (the count
//! jumps between 3 and 13 from one pass to the next), so each level is
//! summarised by the means over the patterned passes of the second half
//! of its run ([`late_pattern_means`]), and the errors are relative so
//! that one chart holds them all ([`level_errors`]).

/// One pass's ripple metrics, as the pattern analysis reports them
/// (`None` where it has no value for the pass).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PassMetrics {
    /// Pass (rotation) number.
    pub pass: u32,
    /// A pattern was detected.
    pub pattern: bool,
    /// Crest count.
    pub ripple_count: Option<f64>,
    /// Wavelength, metres.
    pub wavelength_m: Option<f64>,
    /// Crest height, metres.
    pub amplitude_m: Option<f64>,
    /// Drift since the previous pass, metres per pass.
    pub drift_m_per_pass: Option<f64>,
}

/// The late, patterned means of a run, from [`late_pattern_means`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PatternMeans {
    /// Passes in the run.
    pub passes: usize,
    /// Passes of its second half.
    pub late_passes: usize,
    /// Of those, the passes with a pattern.
    pub patterned_passes: usize,
    /// Mean crest count over them (each mean over the passes that have a
    /// finite value); `None` without one.
    pub ripple_count: Option<f64>,
    /// Mean wavelength, metres.
    pub wavelength_m: Option<f64>,
    /// Mean crest height, metres.
    pub amplitude_m: Option<f64>,
    /// Mean drift, metres per pass.
    pub drift_m_per_pass: Option<f64>,
}

fn mean(v: impl Iterator<Item = Option<f64>>) -> Option<f64> {
    let (mut s, mut n) = (0.0, 0usize);
    for x in v.flatten().filter(|x| x.is_finite()) {
        s += x;
        n += 1;
    }
    (n > 0).then(|| s / n as f64)
}

/// The means of the ripple metrics over the patterned passes of the
/// second half of a run: the passes numbered at least half the highest
/// pass number.
pub fn late_pattern_means(passes: &[PassMetrics]) -> PatternMeans {
    let last = passes.iter().map(|p| p.pass).max().unwrap_or(0);
    let late: Vec<&PassMetrics> = passes
        .iter()
        .filter(|p| 2 * u64::from(p.pass) >= u64::from(last))
        .collect();
    let pat: Vec<&PassMetrics> = late.iter().copied().filter(|p| p.pattern).collect();
    PatternMeans {
        passes: passes.len(),
        late_passes: late.len(),
        patterned_passes: pat.len(),
        ripple_count: mean(pat.iter().map(|p| p.ripple_count)),
        wavelength_m: mean(pat.iter().map(|p| p.wavelength_m)),
        amplitude_m: mean(pat.iter().map(|p| p.amplitude_m)),
        drift_m_per_pass: mean(pat.iter().map(|p| p.drift_m_per_pass)),
    }
}

/// A level's errors against the level above, from [`level_errors`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LevelErrors {
    /// `(count - above) / above`.
    pub ripple_count: Option<f64>,
    /// `(wavelength - above) / above`.
    pub wavelength: Option<f64>,
    /// `(amplitude - above) / above`.
    pub amplitude: Option<f64>,
    /// `|drift - above| / above's wavelength`: the error in the pattern's
    /// advance per pass, in wavelengths (a relative drift error would blow
    /// up where the level above barely drifts).
    pub drift_wavelengths: Option<f64>,
}

/// The errors of `level` against `above`; each `None` where either lacks
/// the metric or the divisor is 0.
pub fn level_errors(level: &PatternMeans, above: &PatternMeans) -> LevelErrors {
    let rel = |a: Option<f64>, b: Option<f64>| match (a, b) {
        (Some(a), Some(b)) if b != 0.0 => Some((a - b) / b),
        _ => None,
    };
    let drift = match (
        level.drift_m_per_pass,
        above.drift_m_per_pass,
        above.wavelength_m,
    ) {
        (Some(a), Some(b), Some(w)) if w != 0.0 => Some((a - b).abs() / w),
        _ => None,
    };
    LevelErrors {
        ripple_count: rel(level.ripple_count, above.ripple_count),
        wavelength: rel(level.wavelength_m, above.wavelength_m),
        amplitude: rel(level.amplitude_m, above.amplitude_m),
        drift_wavelengths: drift,
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn run(count: f64, wavelength: f64, drift: f64) -> Vec<PassMetrics> {
        (0..10)
            .map(|p| PassMetrics {
                pass: p,
                // pass 7 has no pattern and wild values, which must not count
                pattern: p != 7,
                ripple_count: Some(if p == 7 { 99.0 } else { count }),
                wavelength_m: Some(wavelength),
                amplitude_m: if p == 6 { None } else { Some(0.01) },
                // the early passes differ: only passes 5..=9 count
                drift_m_per_pass: Some(if p < 5 { 1.0 } else { drift }),
            })
            .collect()
    }

    #[test]
    fn late_patterned_means_and_errors() {
        let above = late_pattern_means(&run(10.0, 0.3, 0.02));
        // passes 5..=9 (5 >= 9 / 2), pass 7 unpatterned
        assert_eq!(
            (above.passes, above.late_passes, above.patterned_passes),
            (10, 5, 4)
        );
        assert_eq!(above.ripple_count, Some(10.0));
        assert_eq!(above.amplitude_m, Some(0.01));
        assert_eq!(above.drift_m_per_pass, Some(0.02));
        let level = late_pattern_means(&run(8.0, 0.375, 0.05));
        let e = level_errors(&level, &above);
        assert!((e.ripple_count.unwrap() + 0.2).abs() < 1e-12);
        assert!((e.wavelength.unwrap() - 0.25).abs() < 1e-12);
        assert_eq!(e.amplitude, Some(0.0));
        assert!((e.drift_wavelengths.unwrap() - 0.1).abs() < 1e-12);
        let empty = late_pattern_means(&[]);
        assert_eq!(empty.ripple_count, None);
        assert_eq!(level_errors(&level, &empty).wavelength, None);
    }
}
