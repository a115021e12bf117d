//! Contact forces: grain-grain pairs from the neighbour list, then a
//! per-body gather that adds walls and gravity.
//!
//! Pair stage: each listed pair is evaluated once (half list), in parallel
//! chunks; its force on the first member and its tangential force are
//! stored in the pair's slot, and its tangential spring is updated in
//! place. Gather stage: each body sums the slots of its own row and of its
//! transposed row in a fixed order. Nobody writes another body's force, so
//! the result is bit-identical for any number of threads. (A full list
//! would avoid the gather but evaluates every contact twice; the half list
//! plus gather costs one extra pass over 3 doubles per pair.)
//!
//! Force law (pair of reduced mass `m`, overlap `delta`, normal `n` from
//! `i` to `j`, approach speed `v_n = (v_i - v_j) . n`, slip speed
//! `v_t = (v_i - v_j) . t + r_i w_i + r_j w_j` with `t = (-n_y, n_x)`):
//! `F_n = k_n delta + c v_n`, `c = 2 sqrt(m k_n)(-ln e)/sqrt(pi^2 + ln^2 e)`;
//! `xi += v_t dt`, `F_t = -k_t xi`, and if `|F_t| > mu |F_n|` then
//! `F_t = mu |F_n| sign(F_t)`, `xi = -F_t / k_t`. Force on `i`:
//! `-F_n n + F_t t`; on `j` the opposite; torques `r_i F_t` and `r_j F_t`.
//! The normal force is not clipped at zero (as in LAMMPS), so the measured
//! restitution is exactly the oscillator's `e`; contact ends when the
//! overlap does.

use crate::neighbour::{NeighbourList, min_image};

/// Constants of the force law.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Law {
    pub k_n: f64,
    pub k_t: f64,
    pub mu: f64,
    /// `c = damp * sqrt(m k_n)`.
    pub damp: f64,
}

/// Read-only body data for the pair stage.
pub(crate) struct PairInput<'a> {
    pub pos: &'a [[f64; 2]],
    /// Velocities used by the dissipative terms (predicted full-step).
    pub vp: &'a [[f64; 3]],
    /// `[radius, inverse mass for the reduced mass (0 if fixed)]`.
    pub prop: &'a [[f64; 2]],
    pub length_m: f64,
    pub law: Law,
    /// Time increment for the tangential springs (0 for a force evaluation
    /// that must not advance them).
    pub dt_s: f64,
    /// Overlap fraction (of the smaller radius) above which a pair is
    /// reported.
    pub overlap_limit: f64,
}

/// Largest overlap fraction seen and where.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct MaxOverlap {
    pub fraction: f64,
    /// Body index (internal order).
    pub body: usize,
}

impl MaxOverlap {
    pub fn merge(self, o: MaxOverlap) -> MaxOverlap {
        if o.fraction > self.fraction || (o.fraction == self.fraction && o.body < self.body) {
            o
        } else {
            self
        }
    }
}

/// Pair stage on the rows `rows`; `pj`, `damping`, `hist` and `out` are the
/// slices of the slots of those rows, `start` the global row starts.
/// `row_force` (one entry per row) receives the sum over each row of the
/// force on its first member and of the tangential forces, in slot order.
#[allow(clippy::too_many_arguments)]
pub(crate) fn pair_rows(
    inp: &PairInput<'_>,
    rows: std::ops::Range<usize>,
    start: &[u32],
    pj: &[u32],
    damping: &[f64],
    hist: &mut [f64],
    out: &mut [[f64; 3]],
    row_force: &mut [[f64; 3]],
) -> MaxOverlap {
    let l = inp.length_m;
    let half = 0.5 * l;
    let Law { k_n, k_t, mu, .. } = inp.law;
    let inv_kt = 1.0 / k_t;
    let limit = inp.overlap_limit;
    let dt = inp.dt_s;
    let mut worst = MaxOverlap::default();
    let base = start[rows.start] as usize;
    let first = rows.start;
    for i in rows {
        let (a, b) = (start[i] as usize - base, start[i + 1] as usize - base);
        let (mut sfx, mut sfy, mut sft) = (0.0, 0.0, 0.0);
        if a == b {
            row_force[i - first] = [0.0; 3];
            continue;
        }
        let [xi, yi] = inp.pos[i];
        let ri = inp.prop[i][0];
        let [vxi, vyi, oi] = inp.vp[i];
        let rio = ri * oi;
        for s in a..b {
            let j = pj[s] as usize;
            let [xj, yj] = inp.pos[j];
            let dx = min_image(xj - xi, l, half);
            let dy = yj - yi;
            let rj = inp.prop[j][0];
            let rs = ri + rj;
            let d2 = dx * dx + dy * dy;
            if d2 >= rs * rs {
                hist[s] = 0.0;
                out[s] = [0.0; 3];
                continue;
            }
            let d = d2.sqrt();
            let delta = rs - d;
            // Blow-up watch without a division: only a pair beyond the limit
            // computes its fraction (d = 0 gives an infinite fraction).
            if delta > limit * ri.min(rj) {
                let frac = if d > 0.0 {
                    delta / ri.min(rj)
                } else {
                    f64::INFINITY
                };
                if frac > worst.fraction {
                    worst = MaxOverlap {
                        fraction: frac,
                        body: i,
                    };
                }
            }
            let inv_d = 1.0 / d;
            let (nx, ny) = (dx * inv_d, dy * inv_d);
            let [vxj, vyj, oj] = inp.vp[j];
            let (dvx, dvy) = (vxi - vxj, vyi - vyj);
            let vn = dvx * nx + dvy * ny;
            let vt = dvy * nx - dvx * ny + (rio + rj * oj);
            let f_n = k_n * delta + damping[s] * vn;
            // Coulomb cap, written as selects so sliding contacts cost no
            // branch mispredictions.
            let xi_trial = hist[s] + vt * dt;
            let f_trial = -k_t * xi_trial;
            let cap = mu * f_n.abs();
            let sliding = f_trial.abs() > cap;
            let f_t = if sliding {
                cap.copysign(f_trial)
            } else {
                f_trial
            };
            let xi_t = if sliding { -f_t * inv_kt } else { xi_trial };
            hist[s] = xi_t;
            let (fx, fy) = (-f_n * nx - f_t * ny, -f_n * ny + f_t * nx);
            out[s] = [fx, fy, f_t];
            sfx += fx;
            sfy += fy;
            sft += f_t;
        }
        row_force[i - first] = [sfx, sfy, sft];
    }
    worst
}

/// Read-only data for the gather stage.
pub(crate) struct GatherInput<'a> {
    pub nl: &'a NeighbourList,
    /// Per-body sums over its own row (see [`pair_rows`]).
    pub row_force: &'a [[f64; 3]],
    pub pos: &'a [[f64; 2]],
    pub vp: &'a [[f64; 3]],
    pub prop: &'a [[f64; 2]],
    pub mass: &'a [f64],
    pub inertia: &'a [f64],
    pub gravity: [f64; 2],
    pub floor_y: Option<f64>,
    pub ceiling_y: Option<f64>,
    pub law: Law,
    pub dt_s: f64,
    pub background_damping: f64,
}

/// One flat wall contact of a body of mass `m`; returns `(f_n, f_t, new xi)`.
#[inline]
fn wall(
    law: &Law,
    delta: f64,
    approach: f64,
    slip: f64,
    xi: f64,
    m: f64,
    dt: f64,
) -> (f64, f64, f64) {
    let c = law.damp * (m * law.k_n).sqrt();
    let f_n = law.k_n * delta + c * approach;
    let mut x = xi + slip * dt;
    let mut f_t = -law.k_t * x;
    let cap = law.mu * f_n.abs();
    if f_t.abs() > cap {
        f_t = cap.copysign(f_t);
        x = -f_t / law.k_t;
    }
    (f_n, f_t, x)
}

/// Gather stage for bodies `[first, first + force.len())`: pair forces,
/// walls (floor: index 0 of `wall_xi`, ceiling: index 1), gravity and
/// background drag; then the closing half kick of velocity Verlet
/// (`v += F inv dt/2`, fused here to save a pass over memory; skipped when
/// `kick_dt` is 0).
#[allow(clippy::too_many_arguments)]
pub(crate) fn gather_chunk(
    g: &GatherInput<'_>,
    first: usize,
    force: &mut [[f64; 3]],
    wall_xi: &mut [[f64; 2]],
    vel: &mut [[f64; 3]],
    inv: &[[f64; 3]],
    kick_dt: f64,
) -> MaxOverlap {
    let nl = g.nl;
    let dt = g.dt_s;
    let h = 0.5 * kick_dt;
    let mut worst = MaxOverlap::default();
    for (k, (((f, wx), v), im)) in force
        .iter_mut()
        .zip(wall_xi.iter_mut())
        .zip(vel.iter_mut())
        .zip(inv)
        .enumerate()
    {
        let i = first + k;
        let [ri, wi] = g.prop[i];
        let [mut fx, mut fy, sft] = g.row_force[i];
        let mut tq = ri * sft;
        let (a, b) = (nl.in_start[i] as usize, nl.in_start[i + 1] as usize);
        for &s in &nl.in_pair[a..b] {
            let o = nl.out[s as usize];
            fx -= o[0];
            fy -= o[1];
            tq += ri * o[2];
        }
        let m = g.mass[i];
        if wi > 0.0 {
            let y = g.pos[i][1];
            let [vx, vy, om] = g.vp[i];
            if let Some(yf) = g.floor_y {
                let delta = ri - (y - yf);
                if delta > 0.0 {
                    let (f_n, f_t, xi) = wall(&g.law, delta, -vy, vx + om * ri, wx[0], m, dt);
                    wx[0] = xi;
                    fy += f_n;
                    fx += f_t;
                    tq += ri * f_t;
                    let frac = delta / ri;
                    if frac > worst.fraction {
                        worst = MaxOverlap {
                            fraction: frac,
                            body: i,
                        };
                    }
                } else if wx[0] != 0.0 {
                    wx[0] = 0.0;
                }
            }
            if let Some(yc) = g.ceiling_y {
                let delta = ri - (yc - y);
                if delta > 0.0 {
                    let (f_n, f_t, xi) = wall(&g.law, delta, vy, vx - om * ri, wx[1], m, dt);
                    wx[1] = xi;
                    fy -= f_n;
                    fx += f_t;
                    tq -= ri * f_t;
                    let frac = delta / ri;
                    if frac > worst.fraction {
                        worst = MaxOverlap {
                            fraction: frac,
                            body: i,
                        };
                    }
                } else if wx[1] != 0.0 {
                    wx[1] = 0.0;
                }
            }
            if g.background_damping > 0.0 {
                fx -= g.background_damping * m * vx;
                fy -= g.background_damping * m * vy;
                tq -= g.background_damping * g.inertia[i] * om;
            }
        }
        fx += m * g.gravity[0];
        fy += m * g.gravity[1];
        *f = [fx, fy, tq];
        v[0] += h * fx * im[0];
        v[1] += h * fy * im[1];
        v[2] += h * tq * im[2];
    }
    worst
}
