//! Events across rotations: pattern onset (CUSUM with a stated false-alarm
//! rate) and coarsening (merges and splits from crest tracks).
//!
//! **Onset.** Each rotation gives a score `s = -ln P0(max band bin >= t)`
//! (see [`crate::spectrum::peak_tail_score`]), which is exactly Exp(1) when
//! the profile is white noise. The one-sided CUSUM
//! `S_r = max(0, S_{r-1} + s_r - kappa)` alarms when `S_r >= h`. Because the
//! null law of `s` is known exactly, the in-control average run length
//! `ARL0(h)` (mean number of noise-only rotations between false alarms) is
//! computed, not guessed: by the Brook-Evans Markov chain (the interval
//! `[0, h]` cut into cells, transition probabilities from the Exp(1) CDF,
//! `ARL = (I - R)^{-1} 1`). `h` is chosen by bisection so that
//! `1 / ARL0 = onset_false_alarm_per_rotation`; the stated false-alarm rate
//! is that rate per noise-only rotation (the rate of alarms when the
//! detector is restarted after each). The change point reported is the
//! rotation after the last time `S` was zero before the alarm.
//!
//! **Coarsening.** A count change is an event when the new count is held
//! for `persistence` consecutive patterned rotations (so a flickering
//! crest near the threshold does not produce event pairs); its position is
//! where crest tracking between the two rotations found the crest that
//! vanished (merge) or appeared (split).

/// CDF of Exp(1).
fn exp_cdf(x: f64) -> f64 {
    if x <= 0.0 { 0.0 } else { -(-x).exp_m1() }
}

/// In-control average run length of the CUSUM with Exp(1) increments,
/// reference `kappa` and threshold `h`, from a start at zero (Brook-Evans
/// with 80 cells; checked against Monte Carlo in the tests).
pub fn cusum_arl0(kappa: f64, h: f64) -> f64 {
    if !(h > 0.0) || !kappa.is_finite() {
        return 1.0;
    }
    let m = 80usize;
    let w = h / m as f64;
    let dim = m + 1;
    // A = I - R, row-major; b = 1.
    let mut a = vec![0.0; dim * dim];
    let mut b = vec![1.0; dim];
    for i in 0..dim {
        let s = if i == 0 { 0.0 } else { (i as f64 - 0.5) * w };
        let base = kappa - s;
        a[i * dim] -= exp_cdf(base);
        for j in 1..dim {
            a[i * dim + j] -= exp_cdf(base + j as f64 * w) - exp_cdf(base + (j as f64 - 1.0) * w);
        }
        a[i * dim + i] += 1.0;
    }
    // Gaussian elimination with partial pivoting.
    for col in 0..dim {
        let piv = (col..dim)
            .max_by(|&x, &y| a[x * dim + col].abs().total_cmp(&a[y * dim + col].abs()))
            .unwrap_or(col);
        if a[piv * dim + col].abs() < 1e-300 {
            return f64::INFINITY;
        }
        if piv != col {
            for k in 0..dim {
                a.swap(col * dim + k, piv * dim + k);
            }
            b.swap(col, piv);
        }
        let d = a[col * dim + col];
        for r in col + 1..dim {
            let f = a[r * dim + col] / d;
            if f != 0.0 {
                for k in col..dim {
                    a[r * dim + k] -= f * a[col * dim + k];
                }
                b[r] -= f * b[col];
            }
        }
    }
    let mut x = vec![0.0; dim];
    for r in (0..dim).rev() {
        let mut s = b[r];
        for k in r + 1..dim {
            s -= a[r * dim + k] * x[k];
        }
        x[r] = s / a[r * dim + r];
    }
    x[0]
}

/// The CUSUM threshold `h` whose in-control ARL is `1 / false_alarm_per_rotation`.
/// Returns `None` for a rate outside `(0, 1)`. Results are cached per
/// `(kappa, rate)` for the process, since every session asks for the same one.
pub fn cusum_threshold(kappa: f64, false_alarm_per_rotation: f64) -> Option<f64> {
    use std::sync::Mutex;
    static CACHE: Mutex<Vec<(u64, u64, Option<f64>)>> = Mutex::new(Vec::new());
    let key = (kappa.to_bits(), false_alarm_per_rotation.to_bits());
    if let Ok(c) = CACHE.lock()
        && let Some(&(_, _, h)) = c.iter().find(|e| (e.0, e.1) == key)
    {
        return h;
    }
    let h = cusum_threshold_uncached(kappa, false_alarm_per_rotation);
    if let Ok(mut c) = CACHE.lock() {
        if c.len() > 64 {
            c.clear();
        }
        c.push((key.0, key.1, h));
    }
    h
}

fn cusum_threshold_uncached(kappa: f64, false_alarm_per_rotation: f64) -> Option<f64> {
    let rate_ok = false_alarm_per_rotation > 0.0 && false_alarm_per_rotation < 1.0;
    if !rate_ok || !(kappa > 0.0) {
        return None;
    }
    let target = 1.0 / false_alarm_per_rotation;
    let (mut lo, mut hi) = (1e-6, 1.0);
    while cusum_arl0(kappa, hi) < target {
        hi *= 2.0;
        if hi > 1e4 {
            return None;
        }
    }
    for _ in 0..30 {
        let mid = 0.5 * (lo + hi);
        if cusum_arl0(kappa, mid) < target {
            lo = mid
        } else {
            hi = mid
        }
    }
    Some(0.5 * (lo + hi))
}

/// A one-sided CUSUM on per-rotation Exp(1)-under-noise scores.
#[derive(Debug, Clone, PartialEq)]
pub struct Cusum {
    /// Reference value subtracted from each score.
    pub kappa: f64,
    /// Alarm threshold.
    pub threshold: f64,
    /// Current statistic.
    pub statistic: f64,
    /// Index (in the sequence fed) of the first score after the last zero.
    pub change_start: usize,
    fed: usize,
}

impl Cusum {
    /// A detector whose false-alarm rate per noise-only rotation is
    /// `false_alarm_per_rotation`; `None` for a rate outside `(0, 1)`.
    pub fn new(kappa: f64, false_alarm_per_rotation: f64) -> Option<Self> {
        Some(Self::with_threshold(
            kappa,
            cusum_threshold(kappa, false_alarm_per_rotation)?,
        ))
    }

    /// A detector with an explicit threshold.
    pub fn with_threshold(kappa: f64, threshold: f64) -> Self {
        Self {
            kappa,
            threshold,
            statistic: 0.0,
            change_start: 0,
            fed: 0,
        }
    }

    /// Feed one score; returns true on alarm (the statistic is not reset).
    pub fn push(&mut self, score: f64) -> bool {
        let s = if score.is_finite() {
            score
        } else if score > 0.0 {
            1e300
        } else {
            0.0
        };
        self.statistic = (self.statistic + s - self.kappa).max(0.0);
        self.fed += 1;
        if self.statistic == 0.0 {
            self.change_start = self.fed;
        }
        self.statistic >= self.threshold
    }

    /// Reset to the in-control state (after an alarm, to count false alarms).
    pub fn reset(&mut self) {
        self.statistic = 0.0;
        self.change_start = self.fed;
    }
}

/// Whether a coarsening event lowered or raised the number of ripples.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CoarseningKind {
    /// The count dropped (a ripple vanished or two merged).
    Merge,
    /// The count rose (a ripple split or a new one appeared, e.g. at the
    /// edge of a spreading patch).
    Split,
}

/// One row of the coarsening table.
#[derive(Debug, Clone, PartialEq)]
pub struct CoarseningEvent {
    /// First rotation with the new count.
    pub rotation: u32,
    /// The count in the patterned rotation just before this one (the held
    /// count, when that rotation showed the new count already).
    pub count_before: u32,
    /// Held count after.
    pub count_after: u32,
    /// Merge or split.
    pub kind: CoarseningKind,
    /// Position of the vanished (merge) or new (split) crest, metres, when
    /// crest tracking found one.
    pub position_m: Option<f64>,
}

/// Per-rotation input to [`coarsening_events`].
#[derive(Debug, Clone, Copy)]
pub struct CountObservation<'a> {
    /// Rotation number.
    pub rotation: u32,
    /// Crest count, `None` when no pattern.
    pub count: Option<u32>,
    /// Crest positions, metres.
    pub crests_m: &'a [f64],
    /// Track circumference, metres.
    pub circumference_m: f64,
    /// Dominant wavelength, metres (for the tracking gate).
    pub wavelength_m: Option<f64>,
}

/// Coarsening table from per-rotation counts and crests. Rotations without
/// a pattern are skipped. `gate_wavelengths` sets the crest-tracking gate.
pub fn coarsening_events(
    obs: &[CountObservation<'_>],
    persistence: u32,
    gate_wavelengths: f64,
) -> Vec<CoarseningEvent> {
    let seq: Vec<&CountObservation<'_>> = obs.iter().filter(|o| o.count.is_some()).collect();
    let p = persistence.max(1) as usize;
    let held = |i: usize, c: u32| -> bool {
        i + p <= seq.len() && seq[i..i + p].iter().all(|o| o.count == Some(c))
    };
    let mut out = Vec::new();
    let mut stable: Option<u32> = None;
    for i in 0..seq.len() {
        let Some(c) = seq[i].count else { continue };
        match stable {
            None if held(i, c) => stable = Some(c),
            Some(s) if s != c && held(i, c) => {
                // The count just before the change, not the last held
                // one: counts that passed through unheld values (a train
                // growing crest by crest, 6 ... 15, then settling at 13)
                // changed from what the rotation before showed, and the
                // event says so.
                let before = match i.checked_sub(1).and_then(|j| seq[j].count) {
                    Some(b) if b != c => b,
                    _ => s,
                };
                let merge = c < before;
                let position_m = if i > 0 {
                    event_position(seq[i - 1], seq[i], merge, gate_wavelengths)
                } else {
                    None
                };
                out.push(CoarseningEvent {
                    rotation: seq[i].rotation,
                    count_before: before,
                    count_after: c,
                    kind: if merge {
                        CoarseningKind::Merge
                    } else {
                        CoarseningKind::Split
                    },
                    position_m,
                });
                stable = Some(c);
            }
            _ => {}
        }
    }
    out
}

fn event_position(
    prev: &CountObservation<'_>,
    next: &CountObservation<'_>,
    merge: bool,
    gate_wavelengths: f64,
) -> Option<f64> {
    let c = next.circumference_m;
    let wl = prev.wavelength_m.or(next.wavelength_m)?;
    let m = crate::drift::drift_tracking(prev.crests_m, next.crests_m, c, gate_wavelengths * wl)?;
    if merge {
        m.unmatched_prev.first().map(|&i| prev.crests_m[i])
    } else {
        m.unmatched_next.first().map(|&j| next.crests_m[j])
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn arl_monotone_and_matches_monte_carlo() {
        let a1 = cusum_arl0(2.0, 3.0);
        let a2 = cusum_arl0(2.0, 5.0);
        assert!(a2 > a1 && a1 > 1.0, "{a1} {a2}");
        // Monte Carlo with a small deterministic generator: mean run length
        // over 4000 runs at h = 3 (ARL ~ tens), within 10%.
        let mut st = 0x1234_5678_9abc_def0u64;
        let mut next = || {
            st = st.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = st;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        };
        let runs = 4000;
        let mut total = 0usize;
        for _ in 0..runs {
            let mut c = Cusum::with_threshold(2.0, 3.0);
            let mut len = 0;
            loop {
                len += 1;
                let u: f64 = next();
                if c.push(-(1.0 - u).ln()) {
                    break;
                }
            }
            total += len;
        }
        let mc = total as f64 / runs as f64;
        assert!((mc / a1 - 1.0).abs() < 0.1, "mc {mc} vs chain {a1}");
    }

    #[test]
    fn threshold_inverts_arl() {
        let h = cusum_threshold(2.0, 1e-3).unwrap();
        assert!((cusum_arl0(2.0, h) / 1000.0 - 1.0).abs() < 1e-3);
        assert!(cusum_threshold(2.0, 0.0).is_none());
        assert!(cusum_threshold(2.0, 1.5).is_none());
    }

    #[test]
    fn coarsening_needs_persistence() {
        let crests: Vec<Vec<f64>> = vec![
            vec![0.0, 1.0, 2.0],
            vec![0.0, 1.0, 2.0],
            vec![0.0, 2.0], // flicker, not held
            vec![0.0, 1.0, 2.0],
            vec![0.0, 1.0, 2.0],
            vec![0.0, 2.0],
            vec![0.0, 2.0],
        ];
        let obs: Vec<CountObservation<'_>> = crests
            .iter()
            .enumerate()
            .map(|(i, c)| CountObservation {
                rotation: i as u32,
                count: Some(c.len() as u32),
                crests_m: c,
                circumference_m: 3.0,
                wavelength_m: Some(1.0),
            })
            .collect();
        let ev = coarsening_events(&obs, 2, 0.4);
        assert_eq!(ev.len(), 1, "{ev:?}");
        assert_eq!(ev[0].rotation, 5);
        assert_eq!((ev[0].count_before, ev[0].count_after), (3, 2));
        assert_eq!(ev[0].kind, CoarseningKind::Merge);
        assert_eq!(ev[0].position_m, Some(1.0));
    }

    /// A train that grows crest by crest (each count held one rotation)
    /// and settles: the event names the count it changed from, and its
    /// kind follows that change, not the count held long before.
    #[test]
    fn an_event_after_unheld_counts_names_the_count_it_changed_from() {
        let counts = [6u32, 6, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 13, 13, 13];
        let crests: Vec<Vec<f64>> = counts
            .iter()
            .map(|&n| (0..n).map(|k| f64::from(k) * 0.1).collect())
            .collect();
        let obs: Vec<CountObservation<'_>> = counts
            .iter()
            .zip(&crests)
            .enumerate()
            .map(|(i, (&n, c))| CountObservation {
                rotation: i as u32,
                count: Some(n),
                crests_m: c,
                circumference_m: 2.0,
                wavelength_m: Some(0.1),
            })
            .collect();
        let ev = coarsening_events(&obs, 3, 0.4);
        assert_eq!(ev.len(), 1, "{ev:?}");
        assert_eq!((ev[0].count_before, ev[0].count_after), (15, 13));
        assert_eq!(ev[0].kind, CoarseningKind::Merge);
    }
}
