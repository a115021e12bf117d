//! Localized patterns: where along the track does the ripple energy sit?
//!
//! Ripples appear "as small patches of travelling waves which eventually
//! spread to the entire circumference" (Taberlet et al. 2007). Two
//! estimates of the patch extent:
//!
//! - **windowed band energy** (fast, works before crests are clear): the
//!   tilt-free, low-passed profile is squared and averaged over a circular
//!   window of one dominant wavelength, so a periodic pattern gives a flat
//!   envelope whatever the ripple shape. The patch is the longest circular
//!   run above `max(fraction * p90_envelope, noise_factor * noise_power)`
//!   (the 90th percentile, robust to one tall ripple).
//!   A moving average of width `w` crosses `f` times an interior plateau
//!   `(1/2 - f) w` outside a sharp edge, so both ends are pulled in by that
//!   much; the edges are then good to about a quarter wavelength.
//! - **crest gaps** (robust once crests are detected): when the largest gap
//!   between consecutive crests exceeds twice the median gap, the pattern is
//!   the complement of that gap, widened by half a median spacing each side.

/// A localized ripple pattern on the periodic track.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Patch {
    /// Upstream end of the patch, in `[0, circumference)` metres.
    pub start_m: f64,
    /// Extent of the patch in the driving direction, metres (may wrap).
    pub length_m: f64,
}

impl Patch {
    /// Centre of the patch, wrapped into `[0, circumference_m)`.
    pub fn center_m(&self, circumference_m: f64) -> f64 {
        (self.start_m + 0.5 * self.length_m).rem_euclid(circumference_m)
    }
}

/// Result of the envelope method, in samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct EnvelopePatch {
    /// `(start, length)` in samples, or `None` when the pattern covers the track.
    pub extent: Option<(f64, f64)>,
    /// Sample of maximum local energy.
    pub peak_index: usize,
}

/// Settings of [`envelope_patch`] (see the `patch_*` fields of `AnalysisParams`).
#[derive(Debug, Clone, Copy)]
pub(crate) struct EnvelopeSettings {
    pub fraction: f64,
    pub noise_factor: f64,
    pub full_coverage: f64,
}

/// Envelope patch detection on `z` (tilt-free, band-passed), window of
/// `window` samples; `noise_power` is the per-sample noise variance of `z`.
pub(crate) fn envelope_patch(
    z: &[f64],
    window: usize,
    noise_power: f64,
    set: EnvelopeSettings,
    env: &mut Vec<f64>,
    scratch: &mut Vec<f64>,
) -> Option<EnvelopePatch> {
    let EnvelopeSettings {
        fraction,
        noise_factor,
        full_coverage,
    } = set;
    let n = z.len();
    if n < 3 {
        return None;
    }
    let w = window.clamp(1, n);
    // Circular moving average of z^2 centred on each sample.
    env.clear();
    env.resize(n, 0.0);
    let half = w / 2;
    let mut acc: f64 = (0..w).map(|j| z[(j + n - half) % n].powi(2)).sum();
    // Leaving and entering sample indices, wrapped by comparison (no
    // division in the loop).
    let mut out = (n - half % n) % n;
    let mut inn = (out + w) % n;
    for e in env.iter_mut() {
        *e = acc / w as f64;
        acc += z[inn] * z[inn] - z[out] * z[out];
        out += 1;
        if out == n {
            out = 0;
        }
        inn += 1;
        if inn == n {
            inn = 0;
        }
    }
    let (peak_index, max_e) = env
        .iter()
        .copied()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    // Reference level: the 90th percentile, so one tall ripple does not
    // push its smaller neighbours out of the pattern.
    // (On every `w/4`-th sample: the envelope is smooth over a window.)
    let stride = (w / 4).max(1);
    scratch.clear();
    scratch.extend(env.iter().step_by(stride).copied());
    let q = (9 * scratch.len()) / 10;
    let last = scratch.len() - 1;
    let (_, p90, _) = scratch.select_nth_unstable_by(q.min(last), f64::total_cmp);
    let thr = (fraction * *p90).max(noise_factor * noise_power);
    if !(max_e > thr) {
        return Some(EnvelopePatch {
            extent: None,
            peak_index,
        });
    }
    let Some(below) = (0..n).find(|&i| env[i] <= thr) else {
        return Some(EnvelopePatch {
            extent: None,
            peak_index,
        });
    };
    // Longest circular run above the threshold, scanning from a sample below it.
    let (mut best_start, mut best_len) = (0usize, 0usize);
    let mut run_start = None;
    let mut i = below;
    for step in 1..=n {
        i += 1;
        if i == n {
            i = 0;
        }
        if env[i] > thr {
            if run_start.is_none() {
                run_start = Some(step);
            }
        } else if let Some(s) = run_start.take() {
            let len = step - s;
            if len > best_len {
                best_len = len;
                best_start = (below + s) % n;
            }
        }
    }
    if best_len as f64 >= full_coverage * n as f64 {
        return Some(EnvelopePatch {
            extent: None,
            peak_index,
        });
    }
    let shrink = ((0.5 - fraction).max(0.0) * w as f64).min(0.5 * best_len as f64);
    let start = (best_start as f64 + shrink).rem_euclid(n as f64);
    let len = best_len as f64 - 2.0 * shrink;
    Some(EnvelopePatch {
        extent: Some((start, len.max(0.0))),
        peak_index,
    })
}

/// Crest-gap patch from sorted crest positions (metres) on a track of
/// `circumference_m`. `None` when fewer than two crests or no gap stands out.
pub fn crest_gap_patch(crests_m: &[f64], circumference_m: f64) -> Option<Patch> {
    let k = crests_m.len();
    if k < 2 || !(circumference_m > 0.0) {
        return None;
    }
    let mut gaps: Vec<(f64, usize)> = (0..k)
        .map(|i| {
            let next = if i + 1 < k {
                crests_m[i + 1]
            } else {
                crests_m[0] + circumference_m
            };
            (next - crests_m[i], i)
        })
        .collect();
    let (gmax, imax) = gaps.iter().copied().max_by(|a, b| a.0.total_cmp(&b.0))?;
    gaps.sort_by(|a, b| a.0.total_cmp(&b.0));
    let gmed = gaps[k / 2].0;
    // With two crests the "median" is the larger gap; use the smaller one.
    let gref = if k == 2 { gaps[0].0 } else { gmed };
    if !(gmax > 2.0 * gref) {
        return None;
    }
    let first = crests_m[(imax + 1) % k];
    let start = (first - 0.5 * gref).rem_euclid(circumference_m);
    let length = (circumference_m - gmax + gref).clamp(0.0, circumference_m);
    Some(Patch {
        start_m: start,
        length_m: length,
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use std::f64::consts::PI;

    const SET: EnvelopeSettings = EnvelopeSettings {
        fraction: 0.25,
        noise_factor: 4.0,
        full_coverage: 0.9,
    };

    #[test]
    fn envelope_finds_a_sinusoid_patch() {
        // 1000 samples, wavelength 50, pattern on [300, 600): the edges must
        // come back within a quarter wavelength (12.5 samples).
        let n = 1000;
        let z: Vec<f64> = (0..n)
            .map(|i| {
                if (300..600).contains(&i) {
                    (2.0 * PI * i as f64 / 50.0).sin()
                } else {
                    0.0
                }
            })
            .collect();
        let mut env = Vec::new();
        let p = envelope_patch(&z, 50, 0.0, SET, &mut env, &mut Vec::new()).unwrap();
        let (s, l) = p.extent.unwrap();
        assert!((s - 300.0).abs() < 12.5, "start {s}");
        assert!((l - 300.0).abs() < 25.0, "length {l}");
        let full: Vec<f64> = (0..n).map(|i| (2.0 * PI * i as f64 / 50.0).sin()).collect();
        assert_eq!(
            envelope_patch(&full, 50, 0.0, SET, &mut env, &mut Vec::new())
                .unwrap()
                .extent,
            None
        );
    }

    #[test]
    fn crest_gaps() {
        let c = [1.0, 1.1, 1.2, 1.3];
        let p = crest_gap_patch(&c, 3.0).unwrap();
        assert!((p.start_m - 0.95).abs() < 1e-9);
        assert!((p.length_m - 0.4).abs() < 1e-9);
        let even: Vec<f64> = (0..10).map(|i| i as f64 * 0.3).collect();
        assert_eq!(crest_gap_patch(&even, 3.0), None);
    }
}
