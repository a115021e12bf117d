//! Colours: the viridis map for continuous values and a qualitative
//! palette for series.

use plotters::style::RGBColor;

/// matplotlib's viridis sampled at 0, 0.1, ..., 1 (the published table of
/// van der Walt and Smith, 2015); linear interpolation between these
/// eleven samples stays within a few levels of the full 256-entry map.
const VIRIDIS: [(u8, u8, u8); 11] = [
    (0x44, 0x01, 0x54),
    (0x48, 0x24, 0x75),
    (0x41, 0x44, 0x87),
    (0x35, 0x5f, 0x8d),
    (0x2a, 0x78, 0x8e),
    (0x21, 0x91, 0x8c),
    (0x22, 0xa8, 0x84),
    (0x44, 0xbf, 0x70),
    (0x7a, 0xd1, 0x51),
    (0xbd, 0xdf, 0x26),
    (0xfd, 0xe7, 0x25),
];

/// Viridis at `t` in [0, 1] (clamped; NaN gives the low end).
pub fn viridis(t: f64) -> RGBColor {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let s = t * (VIRIDIS.len() - 1) as f64;
    let i = (s.floor() as usize).min(VIRIDIS.len() - 2);
    let f = s - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let mix = |x: u8, y: u8| (x as f64 + (y as f64 - x as f64) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Maps values linearly onto viridis between `lo` and `hi`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scale {
    pub lo: f64,
    pub hi: f64,
}

impl Scale {
    /// The finite range of `values`, widened when it is a single value;
    /// `None` when no value is finite.
    pub fn of(values: impl IntoIterator<Item = f64>) -> Option<Scale> {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in values.into_iter().filter(|v| v.is_finite()) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
        if lo > hi {
            return None;
        }
        if hi - lo <= f64::EPSILON * hi.abs().max(1e-300) {
            let pad = if lo == 0.0 { 1.0 } else { 0.05 * lo.abs() };
            return Some(Scale {
                lo: lo - pad,
                hi: hi + pad,
            });
        }
        Some(Scale { lo, hi })
    }

    pub fn colour(&self, v: f64) -> RGBColor {
        viridis((v - self.lo) / (self.hi - self.lo))
    }
}

/// Distinct colours for series (the "tab10" palette of matplotlib).
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0xff, 0x7f, 0x0e),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x94, 0x67, 0xbd),
    RGBColor(0x8c, 0x56, 0x4b),
    RGBColor(0xe3, 0x77, 0xc2),
    RGBColor(0x7f, 0x7f, 0x7f),
    RGBColor(0xbc, 0xbd, 0x22),
    RGBColor(0x17, 0xbe, 0xcf),
];

/// The `i`-th palette colour, cycling.
pub fn palette(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Relative luminance (sRGB weights on linearised channels).
    fn luminance(c: RGBColor) -> f64 {
        let lin = |u: u8| {
            let v = u as f64 / 255.0;
            if v <= 0.04045 {
                v / 12.92
            } else {
                ((v + 0.055) / 1.055).powf(2.4)
            }
        };
        0.2126 * lin(c.0) + 0.7152 * lin(c.1) + 0.0722 * lin(c.2)
    }

    #[test]
    fn viridis_brightens_monotonically_and_hits_its_ends() {
        // What makes viridis readable (and greyscale-printable): lightness
        // rises all the way.
        let mut prev = -1.0;
        for i in 0..=200 {
            let l = luminance(viridis(i as f64 / 200.0));
            assert!(l > prev, "luminance falls at {i}: {l} after {prev}");
            prev = l;
        }
        assert_eq!(viridis(0.0), RGBColor(0x44, 0x01, 0x54));
        assert_eq!(viridis(1.0), RGBColor(0xfd, 0xe7, 0x25));
        assert_eq!(viridis(-3.0), viridis(0.0));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
        assert_eq!(viridis(7.0), viridis(1.0));
    }

    #[test]
    fn scale_widens_a_single_value_and_skips_non_finite() {
        let s = Scale::of([2.0, f64::NAN, 2.0]).expect("finite");
        assert!(s.lo < 2.0 && s.hi > 2.0);
        assert!(Scale::of([f64::NAN]).is_none());
        let s = Scale::of([1.0, 3.0]).expect("finite");
        assert_eq!(s.colour(1.0), viridis(0.0));
        assert_eq!(s.colour(3.0), viridis(1.0));
    }
}
