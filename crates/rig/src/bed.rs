//! A synthetic washboard bed for the emulated rig, standing in for the
//! reduced model until it lands: ripples appear above a critical speed as
//! a localized patch, spread downstream, grow, drift forward, and coarsen
//! because small ripples drift faster than big ones and run into them.
//!
//! This is a kinematic caricature with the paper's phenomenology (v_c,
//! forward drift, 14 -> 7 style coarsening), not physics: the emulated
//! rig exercises the drivers, the recorder and the analysis, and needs a
//! bed that behaves like one, not a prediction.

/// A deterministic pseudo-random generator (xorshift64*), so emulated
/// runs repeat exactly for a seed.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Standard normal (Box-Muller).
    pub fn normal(&mut self) -> f64 {
        let u = self.uniform().max(1e-300);
        let v = self.uniform();
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

#[derive(Debug, Clone, Copy)]
struct Ripple {
    /// Crest position on the track.
    x_m: f64,
    amplitude_m: f64,
}

/// The bed: a list of ripples on a periodic track, advanced once per
/// rotation.
#[derive(Debug, Clone)]
pub struct SyntheticBed {
    circumference_m: f64,
    speed_m_s: f64,
    critical_speed_m_s: f64,
    ripples: Vec<Ripple>,
    rotation: u32,
    /// The patch has spread round the whole track; from then on ripples
    /// only merge.
    covered: bool,
    rng: Rng,
}

/// Rotations of flat bed before the first ripple appears.
const ONSET_ROTATION: u32 = 8;
/// Initial wavelength over the saturated one (14 ripples becoming 7).
const INITIAL_OVER_SATURATED: f64 = 0.5;

impl SyntheticBed {
    pub fn new(circumference_m: f64, speed_m_s: f64, critical_speed_m_s: f64, seed: u64) -> Self {
        SyntheticBed {
            circumference_m,
            speed_m_s,
            critical_speed_m_s,
            ripples: Vec::new(),
            rotation: 0,
            covered: false,
            rng: Rng::new(seed),
        }
    }

    /// The saturated wavelength, scaling with v^2/g as in the paper, and
    /// rounded to fit the track a whole number of times.
    pub fn saturated_wavelength_m(&self) -> f64 {
        let raw = 1.2 * self.speed_m_s * self.speed_m_s / 9.81;
        let n = (self.circumference_m / raw).round().max(1.0);
        self.circumference_m / n
    }

    /// Saturated amplitude: zero below v_c, growing as sqrt(v - v_c).
    pub fn saturated_amplitude_m(&self) -> f64 {
        let excess = (self.speed_m_s - self.critical_speed_m_s) / self.critical_speed_m_s;
        if excess <= 0.0 {
            0.0
        } else {
            0.02 * excess.sqrt().min(1.5)
        }
    }

    pub fn ripple_count(&self) -> usize {
        self.ripples.len()
    }

    /// Advances the bed by one rotation.
    pub fn advance(&mut self) {
        self.rotation += 1;
        let a_sat = self.saturated_amplitude_m();
        if a_sat == 0.0 {
            return;
        }
        let lambda0 = self.saturated_wavelength_m() * INITIAL_OVER_SATURATED;
        let c = self.circumference_m;
        if self.rotation == ONSET_ROTATION {
            // A localized patch of three ripples at a random place.
            let x0 = self.rng.uniform() * c;
            for i in 0..3 {
                self.ripples.push(Ripple {
                    x_m: (x0 + f64::from(i) * lambda0).rem_euclid(c),
                    amplitude_m: 0.1 * a_sat,
                });
            }
        }
        if self.ripples.is_empty() {
            return;
        }
        // The patch spreads downstream: a new ripple ahead of the front
        // each rotation while there is room.
        self.ripples.sort_by(|a, b| a.x_m.total_cmp(&b.x_m));
        let gaps: Vec<f64> = (0..self.ripples.len())
            .map(|i| {
                let next = self.ripples[(i + 1) % self.ripples.len()].x_m;
                (next - self.ripples[i].x_m).rem_euclid(c)
            })
            .collect();
        self.covered |= gaps.iter().all(|&g| g <= 2.0 * lambda0);
        if let Some((i, &gap)) = gaps.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))
            && gap > 2.0 * lambda0
            && !self.covered
        {
            let jitter = 1.0 + 0.15 * (self.rng.uniform() - 0.5);
            self.ripples.push(Ripple {
                x_m: (self.ripples[i].x_m + lambda0 * jitter).rem_euclid(c),
                amplitude_m: 0.1 * a_sat,
            });
        }
        // Growth towards saturation, and forward drift that is slower for
        // bigger ripples (more sand to move at the same flux).
        for r in &mut self.ripples {
            r.amplitude_m += 0.08 * r.amplitude_m * (1.0 - r.amplitude_m / a_sat) + 0.002 * a_sat;
            r.amplitude_m = r.amplitude_m.min(a_sat * 1.2);
            let drift = 0.004 * (0.3 * a_sat / r.amplitude_m.max(1e-6)).min(3.0);
            r.x_m = (r.x_m + drift).rem_euclid(c);
        }
        // Coarsening, once the patch has spread round the track: a ripple
        // closer than 0.8 saturated wavelengths to the one ahead merges
        // into it now and then (3 % a rotation), keeping its sand.
        let lambda_sat = self.saturated_wavelength_m();
        let mut merged = true;
        while merged && self.ripples.len() > 1 {
            merged = false;
            self.ripples.sort_by(|a, b| a.x_m.total_cmp(&b.x_m));
            let n = self.ripples.len();
            for i in 0..n {
                let j = (i + 1) % n;
                let gap = (self.ripples[j].x_m - self.ripples[i].x_m).rem_euclid(c);
                if self.covered && gap < 0.8 * lambda_sat && self.rng.uniform() < 0.03 {
                    let small = self.ripples[i].amplitude_m;
                    let big = &mut self.ripples[j];
                    big.amplitude_m = (big.amplitude_m.powi(2) + small.powi(2)).sqrt();
                    self.ripples.remove(i);
                    merged = true;
                    break;
                }
            }
        }
    }

    /// Bed height at `x_m`: asymmetric ripples, a gentle stoss face over
    /// 60 % of the ripple width and a steep lee face over 12 %, flat
    /// between ripples.
    pub fn height_m(&self, x_m: f64) -> f64 {
        let width = self.saturated_wavelength_m() * INITIAL_OVER_SATURATED * 0.9;
        let (stoss, lee) = (0.6 * width, 0.12 * width);
        let c = self.circumference_m;
        let mut h: f64 = 0.0;
        for r in &self.ripples {
            // Signed distance from the crest, periodic.
            let u = (x_m - r.x_m + c / 2.0).rem_euclid(c) - c / 2.0;
            let bump = if (-stoss..=0.0).contains(&u) {
                r.amplitude_m * (1.0 + u / stoss)
            } else if (0.0..lee).contains(&u) {
                r.amplitude_m * (1.0 - u / lee)
            } else {
                0.0
            };
            h = h.max(bump);
        }
        h
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_below_critical_speed_rippled_and_coarsening_above() {
        let c = 3.0;
        let mut slow = SyntheticBed::new(c, 1.2, 1.5, 3);
        let mut fast = SyntheticBed::new(c, 2.0, 1.5, 3);
        let mut counts = Vec::new();
        for _ in 0..400 {
            slow.advance();
            fast.advance();
            counts.push(fast.ripple_count());
        }
        assert_eq!(slow.ripple_count(), 0);
        assert!((0..100).all(|i| slow.height_m(i as f64 * 0.03) == 0.0));
        let peak = counts.iter().copied().max().unwrap_or(0);
        let last = counts[counts.len() - 1];
        assert!(peak >= 8, "the patch spread to {peak} ripples");
        assert!(last < peak, "no coarsening: {peak} -> {last}");
        // Once spread, the count only falls.
        let top_at = counts.iter().position(|&n| n == peak).unwrap_or(0);
        assert!(
            counts[top_at..].windows(2).all(|w| w[1] <= w[0]),
            "{counts:?}"
        );
        let top = (0..3000)
            .map(|i| fast.height_m(i as f64 * 1e-3))
            .fold(0.0, f64::max);
        assert!(top > 0.5 * fast.saturated_amplitude_m());
    }
}
