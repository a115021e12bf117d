//! The saturated state of a session: the amplitude and wavelength its
//! last rotations settle at, and whether the amplitude has levelled off.
//!
//! A washboard grows, then saturates (the paper's Fig. 4a). The tail of a
//! session (its last `tail_fraction` of rotations) is averaged as the
//! saturated state; it is *called* saturated only when the crest
//! amplitude across the tail changes by at most [`MAX_LEVELLED_CHANGE`]
//! of its mean (least-squares slope over the tail's patterned rotations
//! times their span). A bed still growing linearly from zero changes by
//! 29 % across the last quarter of its run (from 75 % to 100 % of its
//! final amplitude, over a mean of 87.5 %); a saturated bed's crest
//! amplitude scatters by a few per cent from rotation to rotation, so a
//! 10 % bound tells the two apart with room on both sides.

use crate::session::SessionAnalysis;

/// The largest relative change of the crest amplitude across the tail
/// for the amplitude to count as levelled off (see the module docs).
pub const MAX_LEVELLED_CHANGE: f64 = 0.10;

/// Fewest patterned rotations in the tail for the levelling test.
pub const MIN_TAIL_POINTS: usize = 4;

/// The saturated state of one session.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Saturation {
    /// Mean crest amplitude (peak to trough) over the tail's patterned
    /// rotations; zero for a session that is not a washboard (below v_c
    /// the amplitude is zero, not undefined: its lines are texture).
    pub amplitude_m: Option<f64>,
    /// Mean wavelength over the tail's rotations that have one.
    pub wavelength_m: Option<f64>,
    /// Change of the crest amplitude across the tail over its mean
    /// (signed: growing is positive); `None` with fewer than
    /// [`MIN_TAIL_POINTS`] patterned rotations.
    pub tail_change: Option<f64>,
    /// Whether the amplitude has levelled off: `|tail_change| <=
    /// MAX_LEVELLED_CHANGE`. `None` where the test cannot be made (too
    /// few patterned rotations) or does not apply (not a washboard).
    pub levelled: Option<bool>,
}

/// The saturated state over the last `tail_fraction` (in (0, 1]) of the
/// session's rotations.
pub fn saturation(analysis: &SessionAnalysis, tail_fraction: f64) -> Saturation {
    let n = analysis.rotations.len();
    let take = ((n as f64 * tail_fraction).ceil() as usize).clamp(usize::from(n > 0), n);
    let tail = &analysis.rotations[n - take..];
    let mean = |v: &[f64]| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
    let wavelength_m = mean(
        &tail
            .iter()
            .filter_map(|r| r.metrics.wavelength_m)
            .collect::<Vec<_>>(),
    );
    if tail.is_empty() {
        return Saturation {
            amplitude_m: None,
            wavelength_m,
            tail_change: None,
            levelled: None,
        };
    }
    if analysis.washboard == Some(false) {
        return Saturation {
            amplitude_m: Some(0.0),
            wavelength_m,
            tail_change: None,
            levelled: None,
        };
    }
    // Patterned rotations only, so that a rotation whose line dips under
    // the test does not count as a flat bed.
    let points: Vec<(f64, f64)> = tail
        .iter()
        .filter(|r| r.metrics.pattern)
        .filter_map(|r| Some((f64::from(r.rotation), r.metrics.amplitude_m?)))
        .collect();
    let amplitudes: Vec<f64> = points.iter().map(|p| p.1).collect();
    let amplitude_m = mean(&amplitudes).or(Some(0.0));
    let tail_change = (points.len() >= MIN_TAIL_POINTS)
        .then(|| relative_change(&points))
        .flatten();
    Saturation {
        amplitude_m,
        wavelength_m,
        tail_change,
        levelled: tail_change.map(|c| c.abs() <= MAX_LEVELLED_CHANGE),
    }
}

/// Least-squares slope of `y` on `x` times the span of `x`, over the mean
/// of `y`.
fn relative_change(points: &[(f64, f64)]) -> Option<f64> {
    let n = points.len() as f64;
    let (mx, my) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p.0 / n, b + p.1 / n));
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let span = points.last()?.0 - points.first()?.0;
    (sxx > 0.0 && my > 0.0).then(|| sxy / sxx * span / my)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::RotationMetrics;
    use crate::session::RotationRecord;

    fn session(amplitudes: &[f64]) -> SessionAnalysis {
        SessionAnalysis {
            rotations: amplitudes
                .iter()
                .enumerate()
                .map(|(i, &a)| RotationRecord {
                    rotation: i as u32,
                    metrics: RotationMetrics {
                        pattern: a > 0.0,
                        amplitude_m: (a > 0.0).then_some(a),
                        wavelength_m: Some(0.1),
                        ..RotationMetrics::default()
                    },
                    drift_m_per_rotation: None,
                    drift_tracking_m_per_rotation: None,
                    drift_m_s: None,
                    growth_rate_per_rotation: None,
                    cusum: 0.0,
                })
                .collect(),
            onset: None,
            coarsening: Vec::new(),
            growth: None,
            washboard: Some(true),
        }
    }

    #[test]
    fn a_linear_rise_is_not_saturated_and_a_plateau_is() {
        // Growing linearly from zero over 40 rotations: the last quarter
        // changes by about 29 % of its mean.
        let rising: Vec<f64> = (1..=40).map(|i| 1e-4 * f64::from(i)).collect();
        let s = saturation(&session(&rising), 0.25);
        let change = s.tail_change.expect("a change");
        assert!((change - 0.26).abs() < 0.05, "{change}");
        assert_eq!(s.levelled, Some(false));
        // Grown, then flat within +-3 %.
        let plateau: Vec<f64> = (0..40)
            .map(|i| {
                let i = f64::from(i);
                4e-3 * (1.0 - (-i / 5.0).exp()) * (1.0 + 0.03 * (1.7 * i).sin())
            })
            .collect();
        let s = saturation(&session(&plateau), 0.25);
        assert_eq!(s.levelled, Some(true), "{:?}", s.tail_change);
        assert!((s.amplitude_m.expect("amplitude") - 4e-3).abs() < 2e-4);
    }

    #[test]
    fn a_bed_that_is_not_a_washboard_has_zero_amplitude_and_no_verdict() {
        let mut a = session(&[1e-3; 20]);
        a.washboard = Some(false);
        let s = saturation(&a, 0.25);
        assert_eq!(s.amplitude_m, Some(0.0));
        assert_eq!(s.levelled, None);
        // Too few patterned rotations for the test.
        let s = saturation(&session(&[1e-3; 8]), 0.25);
        assert_eq!(s.levelled, None);
        assert_eq!(s.amplitude_m, Some(1e-3));
    }
}
