//! A whole session: per-rotation metrics, drift, growth, onset and the
//! coarsening table. Rotations are analysed in the order given; drift and
//! growth compare each rotation with the one before it in that order.

use crate::analyzer::{RotationAnalyzer, SpectrumState};
use crate::drift::{CrestMatching, drift_tracking};
use crate::events::{CoarseningEvent, CountObservation, Cusum, coarsening_events};
use crate::{AnalysisParams, Profile, RotationMetrics};

/// One rotation of a session with everything that compares it with the
/// previous one.
#[derive(Debug, Clone, PartialEq)]
pub struct RotationRecord {
    /// Rotation number as given.
    pub rotation: u32,
    /// Per-rotation metrics.
    pub metrics: RotationMetrics,
    /// Drift since the previous rotation by cross-correlation, metres per
    /// rotation (divided by the rotation-number gap), forward positive.
    pub drift_m_per_rotation: Option<f64>,
    /// Drift since the previous rotation by crest tracking, metres per rotation.
    pub drift_tracking_m_per_rotation: Option<f64>,
    /// Cross-correlation drift over the rotation period, m/s (needs a
    /// finite positive period).
    pub drift_m_s: Option<f64>,
    /// `ln(A_r / A_{r-1})` per rotation from the Fourier amplitude.
    pub growth_rate_per_rotation: Option<f64>,
    /// CUSUM statistic after this rotation.
    pub cusum: f64,
}

/// Pattern onset.
#[derive(Debug, Clone, PartialEq)]
pub struct Onset {
    /// Estimated start of the change: first rotation after the CUSUM last sat at zero.
    pub rotation: u32,
    /// Rotation at which the CUSUM crossed its threshold.
    pub alarm_rotation: u32,
    /// Where the local ripple energy is largest at the alarm rotation (or
    /// the first later rotation with a pattern), metres.
    pub position_m: Option<f64>,
    /// First rotation whose single-rotation detector fired (`pattern`).
    pub first_pattern_rotation: Option<u32>,
    /// CUSUM threshold used.
    pub threshold: f64,
    /// Stated false-alarm rate per noise-only rotation.
    pub false_alarm_per_rotation: f64,
}

/// Result of [`analyze_session`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SessionAnalysis {
    /// One record per input rotation, same order.
    pub rotations: Vec<RotationRecord>,
    /// First onset, if the CUSUM alarmed.
    pub onset: Option<Onset>,
    /// Coarsening table.
    pub coarsening: Vec<CoarseningEvent>,
    /// How the strongest band line changed from the first usable rotation
    /// to the last, when the session has two or more.
    pub growth: Option<Growth>,
    /// The session's verdict: a washboard is a line above the bed's
    /// background in at least a quarter of the last quarter of the rotations,
    /// that also grew over the session
    /// (by `growth_min_ratio`, where there are two rotations or more to
    /// compare): a bed that does not grow is not a washboard, however
    /// rough. `None` for a session without a usable rotation.
    pub washboard: Option<bool>,
}

/// Growth of the strongest band line over a session.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Growth {
    /// First and last usable rotation.
    pub first_rotation: u32,
    pub last_rotation: u32,
    /// Their strongest band line's amplitude, metres (semi-amplitude).
    pub first_line_amplitude_m: f64,
    pub last_line_amplitude_m: f64,
    /// `last / first` (infinite from an exactly flat first rotation).
    pub ratio: f64,
}

/// Median absolute deviation of the pair displacements from their median.
fn spread(m: &CrestMatching) -> f64 {
    let mut d: Vec<f64> = m
        .displacements_m
        .iter()
        .map(|x| (x - m.drift_m).abs())
        .collect();
    if d.is_empty() {
        return f64::INFINITY;
    }
    d.sort_by(f64::total_cmp);
    d[d.len() / 2]
}

/// Analyse a session given as `(rotation number, profile, period_s)`, the
/// period NaN when unknown.
pub fn analyze_session(
    rotations: &[(u32, Profile<'_>, f64)],
    params: &AnalysisParams,
) -> SessionAnalysis {
    let mut an = RotationAnalyzer::new();
    let mut prev_state = SpectrumState::default();
    let mut cur_state = SpectrumState::default();
    let mut cusum = Cusum::new(
        params.onset_cusum_reference,
        params.onset_false_alarm_per_rotation,
    );
    let mut out = SessionAnalysis::default();
    let mut first_pattern = None;
    for (idx, (rot, prof, period)) in rotations.iter().enumerate() {
        let metrics = an.analyze_with_state(prof, params, &mut cur_state);
        let mut rec = RotationRecord {
            rotation: *rot,
            drift_m_per_rotation: None,
            drift_tracking_m_per_rotation: None,
            drift_m_s: None,
            growth_rate_per_rotation: None,
            cusum: 0.0,
            metrics,
        };
        if first_pattern.is_none() && rec.metrics.pattern {
            first_pattern = Some(*rot);
        }
        if let Some(prev) = idx.checked_sub(1).and_then(|i| out.rotations.get(i)) {
            let gap = rot
                .checked_sub(prev.rotation)
                .filter(|g| *g > 0)
                .map(f64::from);
            if let Some(gap) = gap {
                let m = &rec.metrics;
                let pm = &prev.metrics;
                if m.pattern && pm.pattern {
                    let wl = pm.wavelength_m.or(pm.fft_wavelength_m).or(m.wavelength_m);
                    if let Some(wl) = wl {
                        rec.drift_m_per_rotation = an
                            .drift_between(&prev_state, &cur_state, wl, params)
                            .map(|d| d / gap);
                        // Track crests, and steep faces where both rotations have
                        // them; keep whichever pairs up more consistently (smaller
                        // spread of displacements): a resolved steep face is sharper
                        // than a rounded crest, an unresolved one jumps by samples.
                        let gate = params.tracking_gate_wavelengths * wl;
                        let c = prof.circumference_m;
                        let by_crest =
                            drift_tracking(&pm.crest_positions_m, &m.crest_positions_m, c, gate);
                        let by_face = if !pm.steep_face_positions_m.is_empty()
                            && !m.steep_face_positions_m.is_empty()
                        {
                            drift_tracking(
                                &pm.steep_face_positions_m,
                                &m.steep_face_positions_m,
                                c,
                                gate,
                            )
                        } else {
                            None
                        };
                        let best = match (by_crest, by_face) {
                            (Some(a), Some(b)) => {
                                if b.pairs.len() >= a.pairs.len() && spread(&b) < spread(&a) {
                                    Some(b)
                                } else {
                                    Some(a)
                                }
                            }
                            (a, b) => a.or(b),
                        };
                        rec.drift_tracking_m_per_rotation = best.map(|t| t.drift_m / gap);
                    }
                }
                if let (Some(a), Some(b)) = (pm.fourier_amplitude_m, m.fourier_amplitude_m)
                    && a > 0.0
                    && b > 0.0
                {
                    let g = (b / a).ln() / gap;
                    rec.growth_rate_per_rotation = g.is_finite().then_some(g);
                }
            }
        }
        if let Some(d) = rec.drift_m_per_rotation
            && *period > 0.0
            && period.is_finite()
        {
            rec.drift_m_s = Some(d / period);
        }
        if let Some(c) = cusum.as_mut() {
            let alarm = c.push(rec.metrics.detection_score);
            rec.cusum = c.statistic.min(1e300);
            if alarm && out.onset.is_none() {
                let start = rotations.get(c.change_start).map_or(*rot, |r| r.0);
                out.onset = Some(Onset {
                    rotation: start.min(*rot),
                    alarm_rotation: *rot,
                    position_m: rec.metrics.energy_peak_position_m,
                    first_pattern_rotation: None,
                    threshold: c.threshold,
                    false_alarm_per_rotation: params.onset_false_alarm_per_rotation,
                });
            }
        }
        out.rotations.push(rec);
        std::mem::swap(&mut prev_state, &mut cur_state);
    }
    if let Some(o) = out.onset.as_mut() {
        o.first_pattern_rotation = first_pattern;
        // The CUSUM can alarm before any single rotation is a pattern; the
        // position is then taken from the first later rotation that has one.
        if o.position_m.is_none() {
            o.position_m = out
                .rotations
                .iter()
                .filter(|r| r.rotation >= o.alarm_rotation)
                .find_map(|r| r.metrics.energy_peak_position_m);
        }
    }
    let obs: Vec<CountObservation<'_>> = out
        .rotations
        .iter()
        .zip(rotations)
        .map(|(r, (_, p, _))| CountObservation {
            rotation: r.rotation,
            count: if r.metrics.pattern {
                r.metrics.ripple_count
            } else {
                None
            },
            crests_m: &r.metrics.crest_positions_m,
            circumference_m: p.circumference_m,
            wavelength_m: r.metrics.wavelength_m,
        })
        .collect();
    out.coarsening = coarsening_events(
        &obs,
        params.coarsening_persistence,
        params.tracking_gate_wavelengths,
    );
    let usable: Vec<&RotationRecord> = out
        .rotations
        .iter()
        .filter(|r| r.metrics.input_ok)
        .collect();
    if let (Some(first), Some(last)) = (usable.first(), usable.last())
        && usable.len() >= 2
    {
        let (a, b) = (
            first.metrics.line_amplitude_m,
            last.metrics.line_amplitude_m,
        );
        out.growth = Some(Growth {
            first_rotation: first.rotation,
            last_rotation: last.rotation,
            first_line_amplitude_m: a,
            last_line_amplitude_m: b,
            ratio: if a > 0.0 {
                b / a
            } else if b > 0.0 {
                f64::INFINITY
            } else {
                1.0
            },
        });
    }
    // The verdict weighs the last quarter of the usable rotations (at
    // least one): a pattern in a quarter of them or more, not necessarily
    // in the last, since a rotation of a few uneven ripples can fall below
    // the line test. Under a featureless bed a rotation is a pattern with
    // probability `pattern_false_alarm`, so a quarter of a tail is never
    // reached by chance; the growth test below guards against a steady
    // texture.
    out.washboard = (!usable.is_empty()).then(|| {
        let tail = usable.len().div_ceil(4).max(1);
        let patterned = usable[usable.len() - tail..]
            .iter()
            .filter(|r| r.metrics.pattern)
            .count();
        patterned >= 1
            && 4 * patterned >= tail
            && out
                .growth
                .is_none_or(|g| g.ratio >= params.growth_min_ratio)
    });
    out
}
