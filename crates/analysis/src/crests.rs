//! Circular crest detection with hysteresis and prominence pruning.
//!
//! Why not the FFT: the spectrum reports a wavenumber, which for a
//! localized patch or a pattern in the middle of a merge is not the number
//! of ripples present. Counting crests is exact whenever every ripple
//! stands out of the noise, whatever its shape (steep lee face, flat
//! troughs) or its neighbours.
//!
//! Method (on the tilt-free, low-passed profile):
//! 1. start at the global minimum, which is certainly a trough, and walk
//!    once around the track with a Schmitt trigger of width `hysteresis`:
//!    a maximum becomes a crest only after the profile has fallen
//!    `hysteresis` below it, a minimum becomes a trough only after the
//!    profile has risen `hysteresis` above it. Noise wiggles smaller than
//!    the hysteresis never toggle the state.
//! 2. prune: while the smallest crest's height above the mean of its two
//!    troughs is below `min_relative_height` times the largest, remove it
//!    and merge its two troughs into the lower one (so the neighbours'
//!    heights are recomputed against the right troughs);
//! 3. prune by prominence: while the least prominent crest (its height
//!    above the *higher* of its two troughs, the topographic prominence)
//!    is below `min_prominence_fraction` times the median height of the
//!    `expected_count` highest crests (the spectral wavenumber says how
//!    many a full track holds), remove it the same way. A shoulder on a ripple's flank is high above
//!    the mean of its troughs (one of them is the ripple's deep trough) but
//!    barely above the higher one: it is a bump on the flank, not a crest.

/// One detected crest, positions in (fractional) samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crest {
    /// Crest position in samples, parabolic sub-sample interpolation, in `[0, N)`.
    pub position: f64,
    /// Sample index of the crest.
    pub index: usize,
    /// Sample index of the trough before (upstream of) the crest.
    pub left_trough: usize,
    /// Sample index of the trough after (downstream of) the crest.
    pub right_trough: usize,
    /// Crest height above the mean of its two adjacent troughs (signal units).
    pub height: f64,
}

/// Detect crests on a periodic signal `z`. `hysteresis` and heights are in
/// the units of `z`; `expected_count` is the number of ripples a full
/// track would hold, when known. Returns crests in increasing position order.
pub fn detect_crests(
    z: &[f64],
    hysteresis: f64,
    min_relative_height: f64,
    min_prominence_fraction: f64,
    expected_count: Option<usize>,
) -> Vec<Crest> {
    let n = z.len();
    if n < 3 || !(hysteresis >= 0.0) {
        return Vec::new();
    }
    let g = (0..n).min_by(|&a, &b| z[a].total_cmp(&z[b])).unwrap_or(0);
    // Alternating extrema: troughs[i] precedes crests[i].
    let mut troughs: Vec<usize> = vec![g];
    let mut crests: Vec<usize> = Vec::new();
    let mut looking_for_max = true;
    let (mut ext_v, mut ext_i) = (z[g], g);
    let mut i = g;
    for _ in 1..=n {
        i += 1;
        if i == n {
            i = 0;
        }
        let v = z[i];
        if looking_for_max {
            if v > ext_v {
                ext_v = v;
                ext_i = i;
            } else if v < ext_v - hysteresis {
                crests.push(ext_i);
                looking_for_max = false;
                ext_v = v;
                ext_i = i;
            }
        } else if v < ext_v {
            ext_v = v;
            ext_i = i;
        } else if v > ext_v + hysteresis {
            troughs.push(ext_i);
            looking_for_max = true;
            ext_v = v;
            ext_i = i;
        }
    }
    // After the lap: if we were descending, the last valley ends at g (the
    // global minimum), which is troughs[0]. If we were ascending, the last
    // pushed trough and g are the same valley; keep g.
    if looking_for_max && troughs.len() > crests.len() {
        troughs.pop();
    }
    let k = crests.len();
    if k == 0 {
        return Vec::new();
    }
    // troughs.len() == k now: crest i lies between troughs[i] and troughs[(i+1)%k].
    let height = |c: usize, tl: usize, tr: usize| z[c] - 0.5 * (z[tl] + z[tr]);
    let prominence = |c: usize, tl: usize, tr: usize| z[c] - z[tl].max(z[tr]);
    let mut hs: Vec<f64> = Vec::with_capacity(k);
    loop {
        let k = crests.len();
        if k == 0 {
            break;
        }
        hs.clear();
        hs.extend((0..k).map(|i| height(crests[i], troughs[i], troughs[(i + 1) % k])));
        let max_h = hs.iter().copied().fold(f64::MIN, f64::max);
        let (imin, hmin) = hs
            .iter()
            .copied()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0, 0.0));
        let imin = if hmin < min_relative_height * max_h {
            imin
        } else {
            let (ip, pmin) = (0..k)
                .map(|i| (i, prominence(crests[i], troughs[i], troughs[(i + 1) % k])))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap_or((0, 0.0));
            // The pattern's height: the median of the `expected_count`
            // highest crests (all of them when not given), so that many
            // small bumps on a rough bed cannot drag the reference down.
            hs.sort_by(|a, b| b.total_cmp(a));
            let top = expected_count.map_or(k, |e| e.clamp(1, k));
            let median_h = hs[top / 2];
            if k > 1 && pmin < min_prominence_fraction * median_h {
                ip
            } else {
                break;
            }
        };
        // Remove crest imin; merge troughs imin and imin+1 into the lower.
        let j = (imin + 1) % k;
        let keep_left = z[troughs[imin]] <= z[troughs[j]];
        crests.remove(imin);
        if k == 1 {
            break;
        }
        if keep_left {
            troughs.remove(j);
        } else {
            troughs.remove(imin);
        }
        // Keep the invariant troughs[i] precedes crests[i]: when j wrapped
        // to 0 and trough 0 was removed, the last trough moves to the front.
        if j == 0 && keep_left {
            // removed troughs[0]; the kept one was troughs[imin] (last): it
            // now precedes crests[0].
            if let Some(t) = troughs.pop() {
                troughs.insert(0, t);
            }
        }
    }
    let k = crests.len();
    let mut out: Vec<Crest> = (0..k)
        .map(|i| {
            let c = crests[i];
            let (tl, tr) = (troughs[i], troughs[(i + 1) % k]);
            Crest {
                position: subsample_peak(z, c),
                index: c,
                left_trough: tl,
                right_trough: tr,
                height: height(c, tl, tr),
            }
        })
        .collect();
    out.sort_by(|a, b| a.position.total_cmp(&b.position));
    out
}

/// Parabolic interpolation of a maximum at sample `i` of a periodic signal.
fn subsample_peak(z: &[f64], i: usize) -> f64 {
    let n = z.len();
    let (a, b, c) = (z[(i + n - 1) % n], z[i], z[(i + 1) % n]);
    let den = a - 2.0 * b + c;
    let d = if den < 0.0 {
        (0.5 * (a - c) / den).clamp(-0.5, 0.5)
    } else {
        0.0
    };
    let p = i as f64 + d;
    let p = p.rem_euclid(n as f64);
    if p.is_finite() && p < n as f64 {
        p
    } else {
        i as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn counts_sinusoid_crests() {
        let n = 500;
        for k in [1usize, 2, 7, 13] {
            let z: Vec<f64> = (0..n)
                .map(|i| (2.0 * PI * (k * i) as f64 / n as f64 + 0.3).sin())
                .collect();
            let c = detect_crests(&z, 0.5, 0.2, 0.0, None);
            assert_eq!(c.len(), k, "k {k}");
            // sampling can miss the true extremum by half a sample of phase
            let tol = 2.0 * (1.0 - (PI * k as f64 / n as f64).cos()) + 1e-9;
            for cr in &c {
                assert!((cr.height - 2.0).abs() <= tol, "height {}", cr.height);
            }
        }
    }

    #[test]
    fn small_bump_pruned_relative() {
        let n = 400;
        let mut z = vec![0.0; n];
        for (c, h) in [(50usize, 1.0), (150, 1.0), (250, 0.1), (350, 1.0)] {
            for (i, v) in z.iter_mut().enumerate() {
                let d = i as f64 - c as f64;
                *v += h * (-d * d / 50.0).exp();
            }
        }
        assert_eq!(detect_crests(&z, 0.05, 0.0, 0.0, None).len(), 4);
        let c = detect_crests(&z, 0.05, 0.3, 0.0, None);
        assert_eq!(c.len(), 3);
        assert!(c.iter().all(|c| (c.position - 250.0).abs() > 10.0));
        assert!(detect_crests(&z, 2.0, 0.0, 0.0, None).is_empty());
        assert!(detect_crests(&[], 0.1, 0.1, 0.3, None).is_empty());
    }

    #[test]
    fn a_shoulder_on_a_flank_is_not_a_crest() {
        // Five sinusoidal ripples of height 2 and a shoulder on the falling
        // flank of one. Its height above the mean of its troughs is about
        // 1, so only prominence can prune it.
        let n = 1000;
        let mut z: Vec<f64> = (0..n)
            .map(|i| (2.0 * PI * 5.0 * i as f64 / n as f64).cos())
            .collect();
        // A Gaussian bump of 0.4 (sigma 2.8 samples) on the falling flank,
        // where the slope is -0.031 per sample: steep enough to make a
        // local maximum, whose prominence is about 0.3.
        for (i, v) in z.iter_mut().enumerate() {
            let d = (i as f64 - 50.0) / 4.0;
            *v += 0.4 * (-d * d).exp();
        }
        assert_eq!(
            detect_crests(&z, 0.01, 0.25, 0.0, Some(5)).len(),
            6,
            "the bump is an extremum"
        );
        let c = detect_crests(&z, 0.01, 0.25, 0.3, Some(5));
        assert_eq!(c.len(), 5);
        assert!(c.iter().all(|c| (c.position - 50.0).abs() > 15.0));
    }
}
