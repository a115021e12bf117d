//! Bed making: place poly-disperse grains without overlap, then let them
//! settle under gravity until the kinetic energy is tiny.

use crate::error::DemError;
use crate::params::{Floor, GrainParams};
use crate::rng::Rng;
use crate::sim::{DemParams, GrainInit, Simulation};

/// What the bed rests on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Base {
    /// The flat frictional floor at y = 0.
    Flat,
    /// One row of touching fixed grains (same size distribution) resting on
    /// the flat floor at y = 0: a rough base.
    FixedGrains,
}

/// How grains are placed before settling.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Placement {
    /// Random sequential placement without overlap in a box of packing
    /// fraction `random_packing_fraction` (a loose gas that falls).
    Random,
    /// A triangular lattice of pitch 1.1 largest diameters with a small
    /// random jitter (fast to settle; for benchmarks and big beds).
    Lattice,
}

/// Bed-making parameters. The bed length is `DemParams::sim.length_m`.
#[derive(Debug, Clone, PartialEq)]
pub struct BedParams {
    /// Thickness of the free grains, in mean diameters, estimated from the
    /// count with `packing_fraction`. Default 20 (the paper's).
    pub thickness_diameters: f64,
    /// Settled 2D packing fraction used to turn thickness into a grain
    /// count: `N = phi L H / <pi r^2>`. Default 0.82.
    pub packing_fraction: f64,
    /// The base. Default [`Base::Flat`].
    pub base: Base,
    /// Placement. Default [`Placement::Random`].
    pub placement: Placement,
    /// Packing fraction of the random gas. Default 0.35.
    pub random_packing_fraction: f64,
    /// Seed of the placement PRNG. Default 1.
    pub seed: u64,
    /// Drag rate during settling (1/s; force `-b m v`). Default 20.
    pub settle_damping_1_s: f64,
    /// Settling stops when the kinetic energy per free grain is below this
    /// times `m g d` of a mean grain. Default 1e-7.
    pub settle_ke_fraction: f64,
    /// Longest settling time (s); exceeding it is an error. Default 5.
    pub settle_max_time_s: f64,
    /// After settling with drag, run this long without drag (s), so the bed
    /// is in equilibrium under the real contact law. Default 0.01.
    pub relax_time_s: f64,
}

impl Default for BedParams {
    fn default() -> Self {
        BedParams {
            thickness_diameters: 20.0,
            packing_fraction: 0.82,
            base: Base::Flat,
            placement: Placement::Random,
            random_packing_fraction: 0.35,
            seed: 1,
            settle_damping_1_s: 20.0,
            settle_ke_fraction: 1e-7,
            settle_max_time_s: 5.0,
            relax_time_s: 0.01,
        }
    }
}

/// What bed making did.
#[derive(Debug, Clone, PartialEq)]
pub struct BedReport {
    /// Free grains.
    pub free_grains: usize,
    /// Fixed base grains.
    pub fixed_grains: usize,
    /// Simulated settling time (s).
    pub settle_time_s: f64,
    /// Mean surface height after settling (m), profile bins of d/4.
    pub mean_height_m: f64,
    /// Kinetic energy at the end (J).
    pub kinetic_energy_j: f64,
}

fn diameters(rng: &mut Rng, g: &GrainParams, n: usize) -> Vec<f64> {
    (0..n)
        .map(|_| g.diameter_m * rng.range(1.0 - g.size_spread, 1.0 + g.size_spread))
        .collect()
}

/// Number of free grains for a bed of this length and thickness.
pub fn grain_count(bed: &BedParams, g: &GrainParams, length_m: f64) -> usize {
    let s = g.size_spread;
    let area = std::f64::consts::PI * 0.25 * g.diameter_m.powi(2) * (1.0 + s * s / 3.0);
    let h = bed.thickness_diameters * g.diameter_m;
    (bed.packing_fraction * length_m * h / area).round() as usize
}

/// The fixed base row: touching grains along y = r on the floor.
fn base_row(rng: &mut Rng, g: &GrainParams, length_m: f64) -> Vec<GrainInit> {
    let mut ds = Vec::new();
    let mut total = 0.0;
    while total < length_m {
        let d = diameters(rng, g, 1)[0];
        total += d;
        ds.push(d);
    }
    if total - length_m > 0.5 * ds.last().copied().unwrap_or(0.0)
        && ds.len() > 1
        && let Some(d) = ds.pop()
    {
        total -= d;
    }
    let scale = length_m / total;
    let mut x = 0.0;
    ds.iter()
        .map(|&d| {
            let r = 0.5 * d;
            let gi = GrainInit {
                x_m: (x + r) * scale,
                y_m: r,
                radius_m: r,
                fixed: true,
                ..GrainInit::default()
            };
            x += d;
            gi
        })
        .collect()
}

/// Places the grains of a bed (before settling): the fixed base row first
/// (if any), then the free grains above `y = base top`.
pub fn place_grains(bed: &BedParams, params: &DemParams) -> Result<Vec<GrainInit>, DemError> {
    let g = &params.grain;
    let l = params.sim.length_m;
    let mut rng = Rng::new(bed.seed);
    let mut out = Vec::new();
    let mut y0 = 0.0;
    if bed.base == Base::FixedGrains {
        out = base_row(&mut rng, g, l);
        y0 = out.iter().map(|b| 2.0 * b.radius_m).fold(0.0, f64::max);
    }
    let n = grain_count(bed, g, l);
    let ds = diameters(&mut rng, g, n);
    let dmax = g.diameter_m * (1.0 + g.size_spread);
    match bed.placement {
        Placement::Lattice => {
            let pitch0 = 1.1 * dmax;
            let per_row = ((l / pitch0).floor() as usize).max(1);
            let pitch = l / per_row as f64;
            let dy = pitch * 3f64.sqrt() / 2.0;
            let jit = 0.02 * pitch;
            for (k, &d) in ds.iter().enumerate() {
                let (row, col) = (k / per_row, k % per_row);
                let off = if row % 2 == 1 { 0.5 * pitch } else { 0.0 };
                out.push(GrainInit {
                    x_m: (col as f64 * pitch + off + rng.range(-jit, jit)).rem_euclid(l),
                    y_m: y0 + 0.5 * pitch + row as f64 * dy + rng.range(-jit, jit),
                    radius_m: 0.5 * d,
                    ..GrainInit::default()
                });
            }
        }
        Placement::Random => {
            let area: f64 = ds.iter().map(|d| std::f64::consts::PI * 0.25 * d * d).sum();
            let mut h = area / (bed.random_packing_fraction * l);
            let cell = dmax;
            let ncx = ((l / cell).floor() as usize).max(1);
            let cw = l / ncx as f64;
            let mut grid: std::collections::HashMap<(usize, i64), Vec<usize>> =
                std::collections::HashMap::new();
            let mut placed: Vec<(f64, f64, f64)> = Vec::with_capacity(n);
            for &d in &ds {
                let r = 0.5 * d;
                let mut tries = 0;
                loop {
                    tries += 1;
                    if tries % 500 == 0 {
                        h *= 1.1;
                    }
                    if tries > 100_000 {
                        return Err(DemError::Bed(format!(
                            "could not place grain {} of {n} without overlap",
                            placed.len()
                        )));
                    }
                    let x = rng.range(0.0, l);
                    let y = y0 + r + rng.range(0.0, (h - 2.0 * r).max(0.0));
                    let cx = ((x / cw) as usize).min(ncx - 1);
                    let cy = ((y - y0) / cell).floor() as i64;
                    let mut ok = true;
                    'scan: for ddx in [ncx - 1, 0, 1] {
                        let c = (cx + ddx) % ncx;
                        for ddy in -1..=1 {
                            if let Some(v) = grid.get(&(c, cy + ddy)) {
                                for &q in v {
                                    let (xq, yq, rq) = placed[q];
                                    let mut dx = (xq - x).abs();
                                    if dx > 0.5 * l {
                                        dx = l - dx;
                                    }
                                    let dyy = yq - y;
                                    if dx * dx + dyy * dyy < (r + rq) * (r + rq) {
                                        ok = false;
                                        break 'scan;
                                    }
                                }
                            }
                        }
                    }
                    if ok {
                        grid.entry((cx, cy)).or_default().push(placed.len());
                        placed.push((x, y, r));
                        break;
                    }
                }
            }
            out.extend(placed.iter().map(|&(x, y, r)| GrainInit {
                x_m: x,
                y_m: y,
                radius_m: r,
                ..GrainInit::default()
            }));
        }
    }
    Ok(out)
}

/// Makes a settled bed: places the grains ([`place_grains`]), settles them
/// with drag until the kinetic energy per grain is below
/// `settle_ke_fraction m g d`, relaxes without drag, and resets the clock.
/// The floor of `params.sim` is replaced by a flat floor at y = 0.
/// Deterministic for a given seed (and any thread count).
pub fn make_bed(bed: &BedParams, params: &DemParams) -> Result<(Simulation, BedReport), DemError> {
    let grains = place_grains(bed, params)?;
    let mut p = params.clone();
    p.sim.floor = Floor::Flat { y_m: 0.0 };
    p.sim.background_damping_1_s = bed.settle_damping_1_s;
    let mut sim = Simulation::new(&grains, &p)?;
    let g = &params.grain;
    let gmag = params.sim.gravity_m_s2[0].hypot(params.sim.gravity_m_s2[1]);
    let n_free = grains.iter().filter(|g| !g.fixed).count();
    let m = g.mass_of_diameter(g.diameter_m);
    let threshold = bed.settle_ke_fraction * m * gmag.max(1.0) * g.diameter_m * n_free as f64;
    let chunk = ((0.002 / sim.dt_s()).ceil() as u64).max(1);
    loop {
        sim.run_steps(chunk)?;
        let ke = sim.kinetic_energy_j();
        if ke < threshold {
            break;
        }
        if sim.time_s() > bed.settle_max_time_s {
            return Err(DemError::Bed(format!(
                "bed not settled after {:.3} s: kinetic energy {ke:.3e} J > {threshold:.3e} J",
                sim.time_s()
            )));
        }
    }
    let settle_time_s = sim.time_s();
    sim.set_background_damping(params.sim.background_damping_1_s);
    let relax = (bed.relax_time_s / sim.dt_s()).round() as u64;
    sim.run_steps(relax)?;
    sim.reset_clock();
    let report = BedReport {
        free_grains: n_free,
        fixed_grains: grains.len() - n_free,
        settle_time_s,
        mean_height_m: sim.surface_profile(0.25 * g.diameter_m).mean_m(),
        kinetic_energy_j: sim.kinetic_energy_j(),
    };
    Ok((sim, report))
}

/// Repeats a periodic bed `copies` times along x: the result is periodic
/// with length `copies * length_m` and seamless (every copy sees the same
/// neighbours as the original across its ends). Ids run copy by copy.
pub fn tile_grains(grains: &[GrainInit], length_m: f64, copies: usize) -> Vec<GrainInit> {
    let mut out = Vec::with_capacity(grains.len() * copies);
    for c in 0..copies {
        let dx = c as f64 * length_m;
        out.extend(grains.iter().map(|g| GrainInit {
            x_m: g.x_m + dx,
            ..*g
        }));
    }
    out
}
