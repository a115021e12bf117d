//! Device clocks: unwrapping counters that wrap, and mapping device time
//! onto host time by a running fit.

/// Turns a wrapping counter into a monotonic count.
///
/// A reading smaller than the last by more than half the modulus is a
/// wrap; a smaller step is jitter or reordering and is not (it would
/// otherwise add a whole period). Readings are assumed to arrive more
/// often than every half period (64 s for the profiler).
#[derive(Debug, Clone)]
pub struct Unwrapper {
    modulus: u64,
    last: Option<u64>,
    base: u64,
}

impl Unwrapper {
    pub fn new(modulus: u64) -> Self {
        Unwrapper {
            modulus,
            last: None,
            base: 0,
        }
    }

    /// The unwrapped value of `raw` (which must be below the modulus).
    pub fn unwrap(&mut self, raw: u64) -> u64 {
        let raw = raw % self.modulus;
        if let Some(last) = self.last {
            if raw < last && last - raw > self.modulus / 2 {
                self.base += self.modulus;
            } else if raw > last && raw - last > self.modulus / 2 && self.base >= self.modulus {
                // A late reading from before the last wrap.
                return self.base - self.modulus + raw;
            }
        }
        self.last = Some(raw);
        self.base + raw
    }
}

/// Maps device seconds onto host seconds: `host = offset + rate * device`,
/// fitted by least squares with exponential forgetting, so the map follows
/// a drifting crystal while averaging out the host's receive jitter.
/// Output is kept monotonic.
#[derive(Debug, Clone)]
pub struct ClockMap {
    /// Forgetting factor per observation (default 0.9999: a memory of
    /// ~10,000 frames, 5 to 100 s of the rig's streams, long enough to
    /// resolve a crystal's drift to a few ppm under millisecond jitter).
    lambda: f64,
    origin: Option<(f64, f64)>,
    sw: f64,
    sx: f64,
    sy: f64,
    sxx: f64,
    sxy: f64,
    last_out: f64,
}

impl Default for ClockMap {
    fn default() -> Self {
        Self::new(0.9999)
    }
}

impl ClockMap {
    pub fn new(lambda: f64) -> Self {
        ClockMap {
            lambda,
            origin: None,
            sw: 0.0,
            sx: 0.0,
            sy: 0.0,
            sxx: 0.0,
            sxy: 0.0,
            last_out: f64::NEG_INFINITY,
        }
    }

    /// Adds a pair (device time, host receive time), both in seconds.
    pub fn observe(&mut self, device_s: f64, host_s: f64) {
        // Work relative to the first pair to keep the sums well conditioned.
        let (x0, y0) = *self.origin.get_or_insert((device_s, host_s));
        let (x, y) = (device_s - x0, host_s - y0);
        let l = self.lambda;
        self.sw = l * self.sw + 1.0;
        self.sx = l * self.sx + x;
        self.sy = l * self.sy + y;
        self.sxx = l * self.sxx + x * x;
        self.sxy = l * self.sxy + x * y;
    }

    /// (offset, rate) in the origin-relative frame.
    fn fit(&self) -> (f64, f64) {
        let det = self.sw * self.sxx - self.sx * self.sx;
        if self.sw < 2.0 || det.abs() < 1e-12 * self.sw * self.sxx.max(1e-30) {
            // Too little spread yet: assume the nominal rate.
            let rate = 1.0;
            return ((self.sy - rate * self.sx) / self.sw.max(1.0), rate);
        }
        let rate = (self.sw * self.sxy - self.sx * self.sy) / det;
        let offset = (self.sy - rate * self.sx) / self.sw;
        (offset, rate)
    }

    /// Host seconds for a device time by the current fit (not clamped).
    pub fn map(&self, device_s: f64) -> f64 {
        let Some((x0, y0)) = self.origin else {
            return device_s;
        };
        let (offset, rate) = self.fit();
        y0 + offset + rate * (device_s - x0)
    }

    /// Host seconds for a device time; never earlier than the last answer.
    pub fn to_host(&mut self, device_s: f64) -> f64 {
        let t = self.map(device_s).max(self.last_out);
        self.last_out = t;
        t
    }

    /// The fitted rate of the host clock per device second (1 + drift).
    pub fn rate(&self) -> f64 {
        self.fit().1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_profiler_clock_unwraps_through_many_wraps_and_jitter() {
        let m = crate::protocol::PROFILER_CLOCK_MODULUS_US;
        let mut u = Unwrapper::new(m);
        let mut last = 0;
        // 1 kHz for 400 s: three wraps; every 7th reading 300 µs late.
        for i in 0..400_000u64 {
            let t = i * 1000 - if i % 7 == 3 { 300 } else { 0 };
            let got = u.unwrap(t % m);
            assert_eq!(got, t, "reading {i}");
            if i % 7 != 3 {
                assert!(got >= last);
                last = got;
            }
        }
    }

    #[test]
    fn the_clock_map_follows_drift_and_averages_jitter() {
        let mut map = ClockMap::default();
        let drift = 50e-6; // 50 ppm fast host
        let mut state = 12345u64;
        let mut max_err: f64 = 0.0;
        let mut last = f64::NEG_INFINITY;
        for i in 0..20_000 {
            let device = i as f64 * 1e-3;
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1);
            let jitter = (state >> 40) as f64 / (1u64 << 24) as f64 * 2e-3; // 0-2 ms late
            map.observe(device, 100.0 + device * (1.0 + drift) + jitter);
            let host = map.to_host(device);
            assert!(host >= last);
            last = host;
            if i > 2000 {
                // The truth plus the mean latency (1 ms).
                let truth = 100.0 + device * (1.0 + drift) + 1e-3;
                max_err = max_err.max((host - truth).abs());
            }
        }
        assert!(max_err < 2e-4, "max error {max_err} s");
        // Uniform 0-2 ms jitter (sigma 0.58 ms) over an effective ~10 s
        // window of 1 kHz points: sigma of the rate ~ 2e-6; 5 sigma.
        assert!(
            (map.rate() - (1.0 + drift)).abs() < 1e-5,
            "rate {}",
            map.rate()
        );
    }
}
