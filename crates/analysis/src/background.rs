//! The bed's own background: a smooth continuum fitted to the periodogram,
//! against which a ripple line is tested.
//!
//! Why: a measured bed is not flat plus white profiler noise. Its texture
//! (grains, footprints, the unevenness left by filling the track) is red:
//! its power falls with wavenumber, roughly as `k^-1` to `k^-3`. A white
//! noise floor estimated from the high wavenumbers lies orders of magnitude
//! below that texture at ripple wavenumbers, so every rough bed passes a
//! white-noise test for a line. A washboard is a *line*: a wavenumber whose
//! power stands above its neighbours', not a band of power that merely
//! stands above the profiler noise.
//!
//! Method (per rotation, on the tilt-free spectrum `P_k = |X_k|^2`):
//! 1. the fit range `k_lo..=k_hi` (the first bin above the tilt to just
//!    below Nyquist) is cut into about [`GROUPS`] groups evenly spaced in
//!    `ln k` (one bin each at low `k`, many at high `k`);
//! 2. `ln S(k)` is a polynomial of degree [`DEGREE`] in `ln k` (a power law
//!    with curvature: it follows a red texture that bends into a white
//!    floor), fitted by weighted least squares to the log of each group's
//!    mean power. A group mean of `L` bins is `S Gamma(L)/L` under the
//!    null, so its log has mean `ln S + psi(L) - ln L` (corrected) and
//!    variance `psi'(L)` (the weight). Groups far above the fit are
//!    dropped one at a time, by their studentized deleted residual
//!    ([`CLIP_SIGMAS`]; [`LOW_OCTAVE_CLIP_SIGMAS`] in the lowest octave);
//! 3. bins more than `exp(`[`MASK_LN_RATIO`]`)` times above the fit, and
//!    two neighbours each side, are lines, not continuum: they are masked
//!    and the fit repeated ([`MASK_ROUNDS`] rounds), so a strong ripple
//!    line and its harmonics do not lift the background they are tested
//!    against;
//! 4. at each band bin the fit's `ln S` is combined (inverse-variance
//!    weights) with a second estimate, the mean power of the bins below it
//!    (`k/3 .. 0.75 k`), where that lies lower: a texture's power does not
//!    rise with wavenumber, while a pattern's own harmonics and the smear
//!    of uneven ripples do, above its line, and lift a smooth fit under it;
//! 5. each band bin's ratio `t_k = P_k / S(k)` is Exp(1) under the null
//!    when `S` is known. `S` is estimated: its log has the regression
//!    variance (from the fit's covariance) plus a floor [`MISFIT_LN_VAR`]
//!    for the polynomial's misfit to a real continuum; a log error of
//!    variance `v` is treated as a Gamma error with `nu = 1/v` degrees of
//!    freedom, so `P(t_k >= t) = (1 + t/nu)^-nu`. Each bin is also tested
//!    with its two neighbours summed (Gamma(3) under the null,
//!    [`ln_tail_gamma3`]): the line of a few uneven ripples is broader than
//!    a bin. The detection score is `-ln P(max >= observed)` over the
//!    band's `m` bins (the two widths overlap and count as one test),
//!    taken as independent: Exp(1) under the null, as for white noise, so
//!    the per-rotation false-alarm probability and the CUSUM onset
//!    detector keep their stated rates on red beds too;
//! 6. the pattern's fundamental is the strongest line (largest power) among
//!    the bins significant on their own: on a steep red bed a ripple's
//!    harmonic can stand further above the falling continuum than its
//!    fundamental does.
//!
//! The continuum is a property of the bed, not of the source: lab,
//! imported, DEM and reduced-model sessions go through the same test and
//! no amplitude floor is set per source.

use nalgebra::{SMatrix, SVector};

/// Polynomial degree of `ln S` in `ln k`. Three: a straight line (a power
/// law) cannot follow a red texture bending into a white floor, and
/// degree two leaves false patterns at such a knee (7.5 % of flat 1/k^3
/// beds of 0.5 mm rms); degree four follows the broad peak of a few
/// uneven ripples and, at the fit's low end, is too uncertain to detect
/// nine ripples on a 4.46 m track reliably.
pub const DEGREE: usize = 3;
const NCOEF: usize = DEGREE + 1;
/// Target number of log-spaced groups over the fit range.
pub const GROUPS: usize = 48;
/// Bins above `e^4.5 = 90` times the continuum are masked as lines (an
/// Exp(1) bin exceeds 90 with probability `e^-90`: masking never bites
/// into the continuum, while any line worth detecting is masked).
pub const MASK_LN_RATIO: f64 = 4.5;
/// A group more than this many of its own standard deviations above the
/// fit is dropped before the fit is repeated. Under the null about 2 % of
/// groups of many bins lie beyond (their log-mean is nearly Gaussian), and
/// almost no single bins (the log of an Exp(1) has a short upper tail).
pub const CLIP_SIGMAS: f64 = 2.5;
/// The clipping threshold in the fit's lowest octave, which anchors its
/// low end: a polynomial left free there makes the continuum under a
/// long-wave line uncertain, so only a group far out (a strong line of
/// ripples longer than the band) is dropped.
pub const LOW_OCTAVE_CLIP_SIGMAS: f64 = 3.5;
/// Rounds of fit and mask after the first fit.
pub const MASK_ROUNDS: usize = 2;
/// Floor on the variance of `ln S`: a smooth polynomial is not the true
/// continuum. `0.01` is a 10 % systematic error; it raises a line's
/// detection threshold by about 8 % at the default false-alarm rate.
pub const MISFIT_LN_VAR: f64 = 0.01;

/// A fitted continuum.
#[derive(Debug, Clone, Default)]
pub struct Continuum {
    coef: [f64; NCOEF],
    /// `(X^T W X)^-1` of the last fit (regression covariance of `coef`).
    cov: [[f64; NCOEF]; NCOEF],
    ln_lo: f64,
    ln_hi: f64,
    /// First and last bin of the fit range.
    pub k_lo: usize,
    pub k_hi: usize,
    /// Bins used in the last fit (not masked).
    pub bins_used: usize,
}

impl Continuum {
    fn basis(&self, ln_k: f64) -> [f64; NCOEF] {
        legendre((2.0 * ln_k - self.ln_lo - self.ln_hi) / (self.ln_hi - self.ln_lo))
    }

    /// `ln S(k)` at a bin, in the units of `P_k`.
    pub fn ln_power(&self, ln_k: f64) -> f64 {
        dot(&self.coef, &self.basis(ln_k))
    }

    /// Variance of the estimated `ln S(k)`, misfit floor included.
    pub fn ln_var(&self, ln_k: f64) -> f64 {
        let f = self.basis(ln_k);
        let mut v = 0.0;
        for i in 0..NCOEF {
            for j in 0..NCOEF {
                v += f[i] * self.cov[i][j] * f[j];
            }
        }
        v.max(0.0) + MISFIT_LN_VAR
    }
}

/// Legendre polynomials `P_0..P_DEGREE` at `u` in `[-1, 1]` (well
/// conditioned normal equations, unlike powers of `ln k`).
fn legendre(u: f64) -> [f64; NCOEF] {
    let mut p = [0.0; NCOEF];
    p[0] = 1.0;
    if NCOEF > 1 {
        p[1] = u;
    }
    for n in 1..NCOEF - 1 {
        let nf = n as f64;
        p[n + 1] = ((2.0 * nf + 1.0) * u * p[n] - nf * p[n - 1]) / (nf + 1.0);
    }
    p
}

fn dot(a: &[f64; NCOEF], b: &[f64; NCOEF]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `E[ln(mean of L Exp(1))]` and its variance (digamma and trigamma,
/// asymptotic series; exact enough at L = 1: -0.583 vs -0.577, 1.67 vs 1.64).
fn log_mean_moments(l: f64) -> (f64, f64) {
    let bias = -1.0 / (2.0 * l) - 1.0 / (12.0 * l * l);
    let var = 1.0 / l + 1.0 / (2.0 * l * l) + 1.0 / (6.0 * l * l * l);
    (bias, var)
}

/// Reusable scratch for [`fit_continuum`].
#[derive(Debug, Clone, Default)]
pub struct ContinuumScratch {
    masked: Vec<bool>,
    edges: Vec<usize>,
    groups: Vec<Group>,
    prefix: Vec<f64>,
}

#[derive(Debug, Clone, Copy)]
struct Group {
    lnk: f64,
    y: f64,
    f: [f64; NCOEF],
    var: f64,
    bins: usize,
    active: bool,
}

/// Fit the continuum of `power[k]` (`k = 0..=N/2`) over `k_lo..=k_hi`,
/// bins `exclude` (inclusive) left out. `ln_k[k] = ln k`. `None` when the range has fewer than `2 * NCOEF`
/// groups or the fit is singular.
pub fn fit_continuum(
    power: &[f64],
    ln_k: &[f64],
    k_lo: usize,
    k_hi: usize,
    exclude: Option<(usize, usize)>,
    scratch: &mut ContinuumScratch,
) -> Option<Continuum> {
    if k_lo == 0 || k_hi >= power.len() || k_hi >= ln_k.len() || k_hi < k_lo + 2 * NCOEF {
        return None;
    }
    // Group edges, log-spaced, at least one bin wide: group g is
    // edges[g]..edges[g+1].
    let edges = &mut scratch.edges;
    edges.clear();
    let (ln_lo, ln_hi) = (ln_k[k_lo], ln_k[k_hi]);
    let span = ln_hi - ln_lo;
    edges.push(k_lo);
    for g in 1..=GROUPS {
        let e = ((ln_lo + span * g as f64 / GROUPS as f64).exp().round() as usize)
            .clamp(k_lo, k_hi + 1);
        let last = *edges.last().unwrap_or(&k_lo);
        if e > last {
            edges.push(e);
        }
    }
    if *edges.last().unwrap_or(&0) != k_hi + 1 {
        edges.push(k_hi + 1);
    }
    if edges.len() < 2 * NCOEF + 1 {
        return None;
    }
    let masked = &mut scratch.masked;
    masked.clear();
    masked.resize(power.len(), false);
    if let Some((a, b)) = exclude {
        for m in masked.iter_mut().take(b.min(k_hi) + 1).skip(a) {
            *m = true;
        }
    }
    let mut cont = Continuum {
        ln_lo,
        ln_hi,
        k_lo,
        k_hi,
        ..Continuum::default()
    };
    for round in 0..=MASK_ROUNDS {
        if round > 0 {
            // Mask bins well above the current fit, and two neighbours on
            // each side (an off-bin line spreads over two bins, a line of
            // slightly uneven ripples over a few).
            let mut any = false;
            for k in k_lo..=k_hi {
                let ln_s = cont.ln_power(ln_k[k]);
                if power[k] > (ln_s + MASK_LN_RATIO).exp() {
                    let (a, b) = (k.saturating_sub(2).max(k_lo), (k + 2).min(k_hi));
                    for m in &mut masked[a..=b] {
                        if !*m {
                            *m = true;
                            any = true;
                        }
                    }
                }
            }
            if !any {
                break;
            }
        }
        // Group means of the unmasked bins.
        let groups = &mut scratch.groups;
        groups.clear();
        for w in edges.windows(2) {
            let (s, e) = (w[0], w[1]);
            let (mut sum, mut cnt, mut lnk) = (0.0, 0usize, 0.0);
            for k in s..e {
                if !masked[k] {
                    sum += power[k];
                    lnk += ln_k[k];
                    cnt += 1;
                }
            }
            if cnt == 0 || !(sum > 0.0) || !sum.is_finite() {
                continue;
            }
            let l = cnt as f64;
            let (bias, var) = log_mean_moments(l);
            groups.push(Group {
                lnk: lnk / l,
                y: (sum / l).ln() - bias,
                f: cont.basis(lnk / l),
                var,
                bins: cnt,
                active: true,
            });
        }
        // Weighted least squares, then one-sided clipping: the group
        // furthest above the fit (beyond CLIP_SIGMAS of its own scatter) is
        // dropped and the fit repeated; in the lowest octave, which
        // anchors the fit's low end, only when far out. A strong line in a one-bin group at
        // low k pulls a polynomial towards it; it still stands out most, so
        // it goes first, then its harmonics.
        loop {
            let mut a = SMatrix::<f64, NCOEF, NCOEF>::zeros();
            let mut b = SVector::<f64, NCOEF>::zeros();
            let mut n_active = 0usize;
            for g in groups.iter().filter(|g| g.active) {
                let f = SVector::<f64, NCOEF>::from(g.f);
                let wgt = 1.0 / g.var;
                a += f * f.transpose() * wgt;
                b += f * (g.y * wgt);
                n_active += 1;
            }
            if n_active < 2 * NCOEF {
                return None;
            }
            let chol = a.cholesky()?;
            let c = chol.solve(&b);
            if c.iter().any(|v| !v.is_finite()) {
                return None;
            }
            let inv = chol.inverse();
            for i in 0..NCOEF {
                cont.coef[i] = c[i];
                for j in 0..NCOEF {
                    cont.cov[i][j] = inv[(i, j)];
                }
            }
            let inv = &inv;
            let worst = groups
                .iter()
                .enumerate()
                .filter(|(_, g)| g.active)
                .map(|(i, g)| {
                    // Studentized deleted residual: the group against the
                    // fit made without it (`e / (1 - h)`, `h` its
                    // leverage). A one-bin group at the low end has high
                    // leverage and drags the polynomial to itself; left
                    // out, it stands out.
                    let f = SVector::<f64, NCOEF>::from(g.f);
                    let h = ((f.transpose() * inv * f)[(0, 0)] / g.var).clamp(0.0, 0.99);
                    let e = g.y - dot(&cont.coef, &g.f);
                    // The lowest octave anchors the fit's low end: its
                    // groups go only when far out (a strong line below the
                    // band), at LOW_OCTAVE_CLIP_SIGMAS.
                    let z = e / (g.var * (1.0 - h)).sqrt();
                    let low = g.lnk <= ln_lo + std::f64::consts::LN_2;
                    (
                        i,
                        if low {
                            z * CLIP_SIGMAS / LOW_OCTAVE_CLIP_SIGMAS
                        } else {
                            z
                        },
                    )
                })
                .max_by(|a, b| a.1.total_cmp(&b.1));
            match worst {
                Some((i, z)) if z > CLIP_SIGMAS && n_active > 3 * NCOEF => groups[i].active = false,
                _ => break,
            }
        }
        let used = groups.iter().filter(|g| g.active).map(|g| g.bins).sum();
        cont.bins_used = used;
    }
    Some(cont)
}

/// The band's lines against the continuum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineTest {
    /// Bin of the most significant line.
    pub bin: usize,
    /// `P_k / S(k)` at that bin.
    pub ratio: f64,
    /// `-ln P(max over the band >= observed)` under the null: Exp(1).
    pub score: f64,
    /// The strongest line (largest power) among the bins that are
    /// significant on their own at the family-wise level `ln_p_fa`, or
    /// `bin` when none is: the pattern's fundamental. On a steep red bed a
    /// ripple's harmonic can stand further above the falling continuum
    /// than its fundamental does, but it carries less power.
    pub dominant_bin: usize,
}

/// Test the band `lo..=hi` for a line above the continuum (see the module
/// documentation); a bin is significant on its own when its score exceeds
/// `-ln p_fa`; `scratch` is reused (as for [`fit_continuum`]). `None`
/// for an empty band.
pub fn line_test(
    power: &[f64],
    ln_k: &[f64],
    cont: &Continuum,
    lo: usize,
    hi: usize,
    p_fa: f64,
    scratch: &mut ContinuumScratch,
) -> Option<LineTest> {
    if hi < lo || lo == 0 || hi + 1 >= power.len() || hi >= ln_k.len() {
        return None;
    }
    let m_bins = hi - lo + 1;
    let threshold = -p_fa.clamp(1e-300, 1.0).ln();
    // Prefix sums of the power from the fit's first bin, for the mean of
    // the bins below each candidate.
    let k0 = cont.k_lo.min(lo);
    let prefix = &mut scratch.prefix;
    prefix.clear();
    prefix.push(0.0);
    for p in &power[k0..=hi] {
        let last = prefix.last().copied().unwrap_or(0.0);
        prefix.push(last + p);
    }
    let mut best: Option<(usize, f64, f64)> = None; // (bin, ratio, ln q)
    let mut dominant: Option<usize> = None;
    for k in lo..=hi {
        let mut ln_s = cont.ln_power(ln_k[k]);
        let mut var = cont.ln_var(ln_k[k]);
        // The fit's value is combined (inverse-variance weights on the
        // log) with the mean power of the bins below the candidate
        // (`k/3 .. 0.75 k`). Near the low end of the fit range a
        // polynomial has few bins to stand on, and above a line its own
        // harmonics and the smear of uneven ripples lift it; the bins
        // below are a second, independent estimate. It is used only where
        // it lies below the fit: on a red bed it lies above (a texture's
        // power does not rise with wavenumber) and would only blunt the
        // test.
        let (a, b) = ((k / 3).max(k0), ((3 * k) / 4).min(k + 1));
        if b > a {
            let l = (b - a) as f64;
            let mean = (prefix[b - k0] - prefix[a - k0]) / l;
            if mean > 0.0 && mean.is_finite() {
                let (bias, var_b) = log_mean_moments(l);
                let ln_b = mean.ln() - bias;
                if ln_b < ln_s {
                    let (w_f, w_b) = (1.0 / var, 1.0 / var_b);
                    ln_s = (w_f * ln_s + w_b * ln_b) / (w_f + w_b);
                    var = 1.0 / (w_f + w_b);
                }
            }
        }
        let t = power[k] / ln_s.exp();
        if !t.is_finite() {
            continue;
        }
        let nu = 1.0 / var;
        // One bin, and three (a line of a few uneven ripples is broader
        // than a bin). The two overlap (the three hold the one), so the
        // family is counted as the band's bins, not twice; the null test
        // below checks the resulting rate.
        let ln_q1 = -nu * (t.max(0.0) / nu).ln_1p();
        let t3 = (power[k - 1] + power[k] + power[k + 1]) / ln_s.exp();
        let ln_q = ln_q1.min(ln_tail_gamma3(t3, nu));
        if best.is_none_or(|b| ln_q < b.2) {
            best = Some((k, t, ln_q));
        }
        if max_tail_score(ln_q, m_bins) > threshold && dominant.is_none_or(|d| power[k] > power[d])
        {
            dominant = Some(k);
        }
    }
    let (bin, ratio, ln_q) = best?;
    Some(LineTest {
        bin,
        ratio,
        score: max_tail_score(ln_q, m_bins),
        dominant_bin: dominant.unwrap_or(bin),
    })
}

/// `ln P(G / W >= t)` for `G ~ Gamma(3, 1)` (three bins of a known
/// continuum summed) and `W ~ Gamma(nu, nu)` (the continuum's estimation
/// error): `E_W[e^{-tW} (1 + tW + t^2 W^2 / 2)]` in closed form, with
/// `E[W^j e^{-tW}] = (nu)_j / nu^j (nu / (nu + t))^(nu + j)`.
pub fn ln_tail_gamma3(t: f64, nu: f64) -> f64 {
    if !(t > 0.0) {
        return 0.0;
    }
    if !(nu.is_finite() && nu > 0.0) {
        return -t + (1.0 + t + 0.5 * t * t).ln();
    }
    let r = nu / (nu + t);
    let base = -nu * (t / nu).ln_1p();
    let poly = 1.0 + t * r + 0.5 * t * t * (nu + 1.0) / nu * r * r;
    base + poly.ln()
}

/// `-ln(1 - (1 - q)^m)` from `ln q`: the probability that the largest of
/// `m` independent bins is at least as extreme as one with tail `q`.
pub fn max_tail_score(ln_q: f64, m: usize) -> f64 {
    if m == 0 || !(ln_q < 0.0) {
        return 0.0;
    }
    let m = m as f64;
    if ln_q < -700.0 {
        return (-ln_q - m.ln()).clamp(0.0, 1e300);
    }
    let q = ln_q.exp();
    let p = -(m * (-q).ln_1p()).exp_m1();
    if !(p > 0.0) {
        return (-ln_q - m.ln()).clamp(0.0, 1e300);
    }
    (-p.ln()).clamp(0.0, 1e300)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::synthetic::SplitMix64;

    fn ln_table(n: usize) -> Vec<f64> {
        (0..=n / 2)
            .map(|k| if k == 0 { 0.0 } else { (k as f64).ln() })
            .collect()
    }

    /// A periodogram of Gaussian noise with spectrum `s(k)`: `s Exp(1)`.
    fn periodogram(n: usize, s: impl Fn(f64) -> f64, rng: &mut SplitMix64) -> Vec<f64> {
        (0..=n / 2)
            .map(|k| s(k as f64) * -rng.uniform().ln())
            .collect()
    }

    #[test]
    fn follows_red_and_white_continua() {
        // The fit's log error stays well inside the misfit floor on the
        // continua a bed has: white, k^-1 .. k^-3, and k^-3 bending into a
        // white floor two decades down.
        let n = 4096;
        let lk = ln_table(n);
        let mut rng = SplitMix64::new(7);
        let mut sc = ContinuumScratch::default();
        type Spectrum = Box<dyn Fn(f64) -> f64>;
        let cases: [(&str, Spectrum); 5] = [
            ("white", Box::new(|_| 1.0)),
            ("k^-1", Box::new(|k| 1.0 / k)),
            ("k^-2", Box::new(|k| 1.0 / (k * k))),
            ("k^-3", Box::new(|k| k.powi(-3))),
            ("k^-3 + floor", Box::new(|k| k.powi(-3) + 1e-7)),
        ];
        for (name, s) in cases {
            let p = periodogram(n, &s, &mut rng);
            let c = fit_continuum(&p, &lk, 3, n / 2 - 1, None, &mut sc).unwrap();
            // in units of the fit's stated standard error (misfit floor
            // included): the truth lies within ~3 of them
            let mut worst: f64 = 0.0;
            for (k, &l) in lk.iter().enumerate().take(n / 2).skip(3) {
                let e = c.ln_power(l) - s(k as f64).ln();
                worst = worst.max(e.abs() / c.ln_var(l).sqrt());
            }
            assert!(
                worst < 3.5,
                "{name}: worst ln error {worst} standard errors"
            );
        }
    }

    #[test]
    fn a_line_stands_out_and_does_not_lift_the_continuum() {
        let n = 4096;
        let lk = ln_table(n);
        let mut rng = SplitMix64::new(11);
        let mut sc = ContinuumScratch::default();
        let s = |k: f64| 1.0 / (k * k);
        let mut p = periodogram(n, s, &mut rng);
        p[40] += 1e3 * s(40.0);
        p[80] += 1e2 * s(80.0);
        let c = fit_continuum(&p, &lk, 3, n / 2 - 1, None, &mut sc).unwrap();
        let e = c.ln_power(lk[40]) - s(40.0).ln();
        assert!(
            e.abs() < 2.5 * c.ln_var(lk[40]).sqrt(),
            "ln error {e} under the line"
        );
        let t = line_test(&p, &lk, &c, 8, 200, 1e-4, &mut sc).unwrap();
        assert_eq!(t.bin, 40);
        assert!(t.score > 50.0, "{t:?}");
    }

    #[test]
    fn score_is_exp1_on_red_noise() {
        // The null law: P(score > s) ~ e^-s. At s = ln 20 (5 %) over 400
        // noise-only periodograms: 20 expected; 8-36 is a 3-sigma range
        // for a binomial, widened for the misfit floor's conservatism.
        let n = 2048;
        let lk = ln_table(n);
        let mut rng = SplitMix64::new(3);
        let mut sc = ContinuumScratch::default();
        let mut over = 0;
        for _ in 0..400 {
            let p = periodogram(n, |k| k.powf(-2.5), &mut rng);
            let c = fit_continuum(&p, &lk, 3, n / 2 - 1, None, &mut sc).unwrap();
            let t = line_test(&p, &lk, &c, 6, 150, 1e-4, &mut sc).unwrap();
            if t.score > 20f64.ln() {
                over += 1;
            }
        }
        assert!(
            (2..=36).contains(&over),
            "{over} of 400 above the 5 % level"
        );
    }

    #[test]
    fn gamma3_tail_matches_its_limits() {
        // known continuum: e^-t (1 + t + t^2/2)
        let t: f64 = 7.0;
        let exact = -t + (1.0 + t + 0.5 * t * t).ln();
        assert!((ln_tail_gamma3(t, 1e12) - exact).abs() < 1e-6);
        // an uncertain continuum makes the same sum less significant
        assert!(ln_tail_gamma3(t, 5.0) > exact);
        // Monte Carlo at nu = 20: P(G3 / W >= 12)
        let mut rng = SplitMix64::new(9);
        let (n, nu) = (200_000, 20.0);
        let hits = (0..n)
            .filter(|_| {
                let g: f64 = (0..3).map(|_| -rng.uniform().ln()).sum();
                let w: f64 = (0..20).map(|_| -rng.uniform().ln()).sum::<f64>() / nu;
                g / w >= 12.0
            })
            .count();
        let p = hits as f64 / n as f64;
        let want = ln_tail_gamma3(12.0, nu).exp();
        assert!((p / want - 1.0).abs() < 0.1, "{p} vs {want}");
    }

    #[test]
    fn degenerate_inputs() {
        let mut sc = ContinuumScratch::default();
        let lk = ln_table(64);
        assert!(fit_continuum(&[0.0; 33], &lk, 3, 31, None, &mut sc).is_none());
        assert!(fit_continuum(&[1.0; 33], &lk, 3, 8, None, &mut sc).is_none());
        assert!(fit_continuum(&[1.0; 10], &lk, 3, 31, None, &mut sc).is_none());
        assert_eq!(max_tail_score(0.0, 10), 0.0);
        assert!(max_tail_score(-1e6, 10).is_finite());
    }
}
