//! Bed roughness: the rms of a pass's profile about its mean, raw and
//! smoothed, and how the smoothed rms grows over passes.
//!
//! The raw rms carries the grain texture, which scales with the grain and
//! is there on a bed that has not grown; the smoothed rms, after a
//! periodic running mean over [`Smoothing::window_m`], mostly keeps the
//! ripples. Neither depends on the pattern test finding a pattern, which
//! is why onset and saturation are read off them too.

/// The running mean that turns a bed profile into the "smoothed bed".
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Smoothing {
    /// Length of the periodic running mean, metres. Default `0.04`: five
    /// 8 mm grains, two and a half 16 mm grains, so grain-scale texture is
    /// mostly averaged away while a 0.3 m undulation keeps 97 % of its
    /// amplitude. The window holds `max(1, round(window_m / dx))` samples
    /// (ties to even), at most the whole profile.
    pub window_m: f64,
}

impl Default for Smoothing {
    fn default() -> Self {
        Self { window_m: 0.04 }
    }
}

impl Smoothing {
    /// Samples in the window for sample spacing `dx_m` and `n` samples.
    pub(crate) fn samples(&self, dx_m: f64, n: usize) -> usize {
        let k = (self.window_m / dx_m).round_ties_even();
        if k.is_finite() && k >= 1.0 {
            (k as usize).min(n.max(1))
        } else {
            1
        }
    }
}

/// The profile about its mean, or `None` for fewer than two samples or a
/// non-finite one.
pub(crate) fn detrended(heights_m: &[f64]) -> Option<Vec<f64>> {
    if heights_m.len() < 2 || heights_m.iter().any(|h| !h.is_finite()) {
        return None;
    }
    let mean = heights_m.iter().sum::<f64>() / heights_m.len() as f64;
    Some(heights_m.iter().map(|h| h - mean).collect())
}

fn rms(about_mean: &[f64]) -> f64 {
    (about_mean.iter().map(|h| h * h).sum::<f64>() / about_mean.len() as f64).sqrt()
}

/// The smoothed bed: the profile about its mean, then a periodic running
/// mean of `k` samples (see [`Smoothing::window_m`]), then about its mean
/// again. The window is centred (`i - (k-1)/2 ..= i + k/2`, rounded
/// down), so features stay where they are; a trailing window would give
/// the same rms, mode amplitudes and lags, only shifted by `(k-1)/2`
/// samples. `None` for fewer than two samples, a non-finite one, or a
/// circumference that is not finite and positive.
pub fn smoothed_profile_m(
    heights_m: &[f64],
    circumference_m: f64,
    smoothing: &Smoothing,
) -> Option<Vec<f64>> {
    if !(circumference_m > 0.0 && circumference_m.is_finite()) {
        return None;
    }
    let h = detrended(heights_m)?;
    let n = h.len();
    let k = smoothing.samples(circumference_m / n as f64, n);
    let back = (k - 1) / 2;
    // Sliding sum over the window [i - back, i - back + k).
    let mut sum: f64 = (0..k).map(|j| h[(j + n - back) % n]).sum();
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        out.push(sum / k as f64);
        sum += h[(i + k - back) % n] - h[(i + n - back) % n];
    }
    let mean = out.iter().sum::<f64>() / n as f64;
    out.iter_mut().for_each(|s| *s -= mean);
    Some(out)
}

/// The bed's rms about its mean, metres: the population standard
/// deviation of the heights (divided by N, not N - 1). `None` for fewer
/// than two samples or a non-finite one.
pub fn bed_rms_m(heights_m: &[f64]) -> Option<f64> {
    detrended(heights_m).map(|h| rms(&h))
}

/// The rms of the smoothed bed ([`smoothed_profile_m`]), metres: the
/// roughness of the ripples with the grain texture mostly removed.
pub fn smoothed_rms_m(
    heights_m: &[f64],
    circumference_m: f64,
    smoothing: &Smoothing,
) -> Option<f64> {
    smoothed_profile_m(heights_m, circumference_m, smoothing).map(|s| rms(&s))
}

/// The median of `series[first..=last]`, or `None` unless the series
/// covers that window and every value in it is finite: a window that runs
/// off a short run is not a window of it.
pub fn window_median(series: &[f64], first: usize, last: usize) -> Option<f64> {
    if last < first || last >= series.len() {
        return None;
    }
    let mut w = series[first..=last].to_vec();
    median(&mut w)
}

/// Median of finite values (mean of the two middle ones for an even
/// count); `None` when empty or any value is not finite.
pub(crate) fn median(v: &mut [f64]) -> Option<f64> {
    if v.iter().any(|x| !x.is_finite()) {
        return None;
    }
    crate::drift::median(v)
}

/// What counts as the smoothed rms starting to grow.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GrowthParams {
    /// First and last pass (inclusive) of the early window, the bed's
    /// reference roughness. Default `(0, 9)`: the settled bed after its
    /// first passes, the same bed at every speed for one seed.
    pub early_passes: (usize, usize),
    /// Passes of the centred running median the threshold is applied to.
    /// Default `9`: long enough that one rough pass does not count as
    /// growth, short against the 100-odd passes a bed takes to grow.
    pub running_median_passes: usize,
    /// Growth is a running median above this many times the early median.
    /// Default `1.25`: fixed from 2.0-3.0 m/s DEM runs, whose last 50
    /// passes sit 1.39-2.1 times above their early ones, before the slower
    /// runs were seen.
    pub threshold_ratio: f64,
}

impl Default for GrowthParams {
    fn default() -> Self {
        Self {
            early_passes: (0, 9),
            running_median_passes: 9,
            threshold_ratio: 1.25,
        }
    }
}

/// Growth of a bed's smoothed rms over a run, from [`roughness_growth`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoughnessGrowth {
    /// Median smoothed rms over the early passes, metres.
    pub early_median_m: f64,
    /// The first pass after the early window whose centred running median
    /// exceeds `threshold_ratio` times the early median; `None` when none
    /// does.
    pub growth_start_pass: Option<usize>,
    /// Of the passes after the early window that have a full running
    /// median, the fraction above the threshold (near onset a rough patch
    /// can grow and decay again); `None` when there are none.
    pub rough_fraction: Option<f64>,
}

/// When the smoothed rms (`smoothed_rms_m[pass]`, one value a pass from
/// pass 0) starts to grow against its early passes. The running median
/// at pass `p` is over `p - w/2 ..= p + w/2` for odd `w` (an even `w`
/// takes one more pass before than after) and exists only where the whole
/// window lies in the run. `None` when the run does not cover the early
/// window, a value is not finite, the early median is not positive or the
/// window is 0 passes long.
pub fn roughness_growth(smoothed_rms_m: &[f64], params: &GrowthParams) -> Option<RoughnessGrowth> {
    let (e0, e1) = params.early_passes;
    let early = window_median(smoothed_rms_m, e0, e1)?;
    let w = params.running_median_passes;
    if !(early > 0.0) || w == 0 || smoothed_rms_m.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let before = w / 2;
    let after = w - 1 - before;
    let threshold = params.threshold_ratio * early;
    let (mut start, mut rough, mut total) = (None, 0usize, 0usize);
    for p in (e1 + 1)..smoothed_rms_m.len() {
        if p < before || p + after >= smoothed_rms_m.len() {
            continue;
        }
        let Some(m) = window_median(smoothed_rms_m, p - before, p + after) else {
            continue;
        };
        total += 1;
        if m > threshold {
            rough += 1;
            start.get_or_insert(p);
        }
    }
    Some(RoughnessGrowth {
        early_median_m: early,
        growth_start_pass: start,
        rough_fraction: (total > 0).then(|| rough as f64 / total as f64),
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::synthetic::red_background;
    use std::f64::consts::PI;

    fn sinusoid(n: usize, cycles: f64, amp: f64, phase: f64) -> Vec<f64> {
        (0..n)
            .map(|i| amp * (2.0 * PI * cycles * i as f64 / n as f64 + phase).cos())
            .collect()
    }

    #[test]
    fn rms_of_a_sinusoid_on_an_offset() {
        // A sinusoid of semi-amplitude A has rms A / sqrt 2 whatever its mean.
        let h: Vec<f64> = sinusoid(1000, 7.0, 0.004, 0.3)
            .iter()
            .map(|v| v + 0.25)
            .collect();
        let r = bed_rms_m(&h).unwrap();
        assert!((r - 0.004 / 2f64.sqrt()).abs() < 1e-12, "{r}");
        assert!(bed_rms_m(&[1.0]).is_none());
        assert!(bed_rms_m(&[1.0, f64::NAN, 2.0]).is_none());
    }

    #[test]
    fn smoothing_keeps_the_ripple_and_removes_the_texture() {
        // 3 m box, 4 mm samples: a 0.5 m, 5 mm sinusoid on 2 mm of white
        // texture. The 10-sample running mean passes the sinusoid with gain
        // sin(pi k m / N) / (k sin(pi m / N)) and white texture with
        // variance 1/k, so the smoothed rms is known to about 1 % (unsmoothed it would be
        // 13 % higher).
        let (n, c) = (750, 3.0);
        let (k, m) = (10.0, 6.0);
        let ripple = sinusoid(n, m, 0.005, 1.0);
        let texture = red_background(n, 0.002, 0.0, 7);
        let h: Vec<f64> = ripple.iter().zip(&texture).map(|(a, b)| a + b).collect();
        let s = Smoothing::default();
        assert_eq!(s.samples(c / n as f64, n), 10);
        let gain = (PI * k * m / n as f64).sin() / (k * (PI * m / n as f64).sin());
        let expect = ((0.005 * gain).powi(2) / 2.0 + 0.002f64.powi(2) / k).sqrt();
        let got = smoothed_rms_m(&h, c, &s).unwrap();
        assert!((got / expect - 1.0).abs() < 0.02, "{got} vs {expect}");
        // The raw rms keeps all of the texture.
        let raw = bed_rms_m(&h).unwrap();
        assert!((raw - (0.005f64.powi(2) / 2.0 + 0.002f64.powi(2)).sqrt()).abs() < 2e-4);
        // A centred window leaves a symmetric feature in place.
        let mut spike = vec![0.0; n];
        spike[100] = 1.0;
        let sm = smoothed_profile_m(&spike, c, &Smoothing { window_m: 0.036 }).unwrap();
        // nine samples, 96..=104, carry it equally; none outside
        assert!(sm[96..=104].iter().all(|v| (v - sm[100]).abs() < 1e-15));
        assert!(sm[95] < sm[96] - 0.1 && sm[105] < sm[104] - 0.1);
        assert!(smoothed_rms_m(&h, 0.0, &s).is_none());
    }

    #[test]
    fn window_sample_count_rounds_ties_to_even() {
        let s = Smoothing { window_m: 0.04 };
        assert_eq!(s.samples(0.016, 100), 2); // 2.5 -> 2
        assert_eq!(s.samples(0.04 / 3.5, 100), 4); // 3.5 -> 4
        assert_eq!(s.samples(1.0, 100), 1);
        assert_eq!(s.samples(0.0001, 100), 100);
    }

    #[test]
    fn growth_starts_where_the_bed_roughens() {
        // Flat at 1 mm for 60 passes with one rough pass, then 2 mm.
        let mut rms = vec![0.001; 100];
        rms[30] = 0.005;
        for r in rms.iter_mut().skip(60) {
            *r = 0.002;
        }
        let g = roughness_growth(&rms, &GrowthParams::default()).unwrap();
        assert_eq!(g.early_median_m, 0.001);
        // the 9-pass median first exceeds 1.25 mm when 5 of its passes are
        // rough: at pass 60 (passes 56..=64); the lone pass 30 does not count
        assert_eq!(g.growth_start_pass, Some(60));
        // passes 10..=95 have a full window, 60..=95 are rough
        let f = g.rough_fraction.unwrap();
        assert!((f - 36.0 / 86.0).abs() < 1e-12, "{f}");
        assert!(roughness_growth(&rms[..5], &GrowthParams::default()).is_none());
        assert_eq!(window_median(&[3.0, 1.0, 2.0, 10.0], 0, 3), Some(2.5));
        assert_eq!(window_median(&[3.0, 1.0], 0, 2), None);
    }
}
