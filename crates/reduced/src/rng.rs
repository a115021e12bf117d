//! A small deterministic generator (PCG-XSL-RR 128/64), so a run depends
//! only on its seed, without a `rand` dependency.

#[derive(Debug, Clone)]
pub(crate) struct Pcg {
    state: u128,
}

const MULTIPLIER: u128 = 0x2360_ED05_1FC6_5DA4_4385_DF64_9FCC_F645;
const INCREMENT: u128 = 0x5851_F42D_4C95_7F2D_1405_7B7E_F767_814F;

impl Pcg {
    pub(crate) fn new(seed: u64) -> Pcg {
        let mut g = Pcg {
            state: u128::from(seed).wrapping_add(INCREMENT),
        };
        g.next_u64();
        g
    }

    pub(crate) fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_mul(MULTIPLIER).wrapping_add(INCREMENT);
        let rot = (self.state >> 122) as u32;
        let xored = ((self.state >> 64) as u64) ^ (self.state as u64);
        xored.rotate_right(rot)
    }

    /// Uniform in (0, 1].
    fn open_uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    }

    /// Standard normal (Box-Muller; the second value is dropped, which
    /// keeps the stream simple).
    pub(crate) fn normal(&mut self) -> f64 {
        let r = (-2.0 * self.open_uniform().ln()).sqrt();
        r * (std::f64::consts::TAU * self.open_uniform()).cos()
    }
}
