//! Contact forces: grain-grain pairs from the neighbour list, walls,
//! drag and gravity, in one fused pass.
//!
//! Each listed pair is evaluated once (half list). On a processor with
//! x86-64-v3 (`washboard_cpu`) the pairs of a chunk are evaluated in
//! batches of consecutive slots ahead of the accumulation, four to a
//! vector instruction ([`PairBatch`]); elsewhere one at a time inside it.
//! Either way the operations and their order are the same. Bodies are processed in
//! fixed chunks of [`CHUNK`] consecutive rows (independent of the thread
//! count). Within a chunk, a pair's reaction on its second member `j` is
//! accumulated directly into `j`'s slot of a chunk-local accumulator when
//! `j` is in the same chunk; otherwise (the chunk boundary, the periodic
//! seam, the big bodies stored last) it is written to the pair's output slot
//! and `j` is *deferred*. At the end of row `i` every same-chunk reaction on
//! `i` has arrived (they come from rows `< i`), so a body that is not
//! deferred is finished on the spot: walls, drag, gravity, half kick. A
//! second pass finishes the deferred bodies by subtracting their cross-chunk
//! slots in slot order. The summation order of every force therefore
//! depends only on the neighbour list, never on which thread ran which
//! chunk: results are bit-identical for any number of threads, and chunks
//! run in parallel without sharing writable memory.
//!
//! Force on body `i`, in this order: `((0 - same-chunk reactions in slot
//! order) + own-row sum) - cross-chunk reactions in slot order`, then the
//! floor, the ceiling, drag and gravity; the torque is `r_i` times the same
//! sum of tangential forces, plus the walls'.
//!
//! Force law (pair of reduced mass `m`, overlap `delta`, normal `n` from
//! `i` to `j`, approach speed `v_n = (v_i - v_j) . n`, slip speed
//! `v_t = (v_i - v_j) . t + r_i w_i + r_j w_j` with `t = (-n_y, n_x)`):
//! `F_n = k_n delta + c v_n`, `c = 2 sqrt(m k_n)(-ln e)/sqrt(pi^2 + ln^2 e)`;
//! `xi += v_t dt`, `F_t = -k_t xi`, and if `|F_t| > mu |F_n|` then
//! `F_t = mu |F_n| sign(F_t)`, `xi = -F_t / k_t`. Force on `i`:
//! `-F_n n + F_t t`; on `j` the opposite; torques `r_i F_t` and `r_j F_t`.
//! The normal force is not clipped at zero (as in LAMMPS), so the measured
//! restitution is the oscillator's `e`; contact ends when the overlap
//! does. Unlike LAMMPS, the dashpot term `c v_n` of the steps around a
//! contact's start and end (and of the step just outside it) is weighted
//! by the share of the step spent in contact ([`dashpot_window`]), which
//! keeps the restitution error second order in `dt` whatever `t_c / dt`
//! and the contact's start phase. A pair with a square body (the square "wheel") uses the
//! offset to the square's stand-in disk (`square`), and then exactly this
//! law.

use crate::neighbour::min_image;
use crate::square::pair_offset;

/// Rows per chunk of the force pass (fixed, so results do not depend on
/// the number of threads).
pub(crate) const CHUNK: usize = 2048;

/// Constants of the force law.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Law {
    pub k_n: f64,
    pub k_t: f64,
    pub mu: f64,
    /// `c = damp * sqrt(m k_n)`.
    pub damp: f64,
}

/// Read-only data of the force pass.
pub(crate) struct ForceInput<'a> {
    pub pos: &'a [[f64; 2]],
    /// Velocities used by the dissipative terms (predicted full-step).
    pub vp: &'a [[f64; 3]],
    /// `[radius, inverse mass for the reduced mass (0 if fixed)]`.
    pub prop: &'a [[f64; 2]],
    pub mass: &'a [f64],
    pub inertia: &'a [f64],
    pub deferred: &'a [bool],
    /// Row starts of the neighbour list.
    pub start: &'a [u32],
    pub length_m: f64,
    pub law: Law,
    /// Time increment for the tangential springs (0 for a force evaluation
    /// that must not advance them).
    pub dt_s: f64,
    /// Overlap fraction (of the smaller radius) above which a pair is
    /// reported.
    pub overlap_limit: f64,
    /// Smallest radius of all bodies.
    pub min_radius: f64,
    /// Half-side of each square body (0 for a disk; see `square`).
    pub half_side: &'a [f64],
    /// Internal index of the first square body (the body count when there
    /// is none): pairs with a second member below it are two disks, so
    /// the hot loop pays one well-predicted comparison for the squares.
    pub first_square: usize,
    pub gravity: [f64; 2],
    pub floor_y: Option<f64>,
    pub ceiling_y: Option<f64>,
    pub background_damping: f64,
    /// Active zone: skip immobile rows without pairs (their forces are
    /// never read: zero inverse mass).
    pub skip_idle_rows: bool,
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
    fn note(&mut self, fraction: f64, body: usize) {
        if fraction > self.fraction {
            *self = MaxOverlap { fraction, body };
        }
    }
}

/// Writable slices of one chunk: slots `[start[a], start[b])`, bodies `[a, b)`.
pub(crate) struct ChunkMut<'a> {
    pub a: usize,
    pub b: usize,
    pub pj: &'a [u32],
    pub damping: &'a [f64],
    pub hist: &'a mut [f64],
    pub out: &'a mut [[f64; 3]],
    pub acc: &'a mut [[f64; 3]],
    pub partial: &'a mut [[f64; 3]],
    pub force: &'a mut [[f64; 3]],
    pub wall_xi: &'a mut [[f64; 2]],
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
    let f_d = c * approach * dashpot_window(delta, approach, dt);
    if delta <= 0.0 {
        // The step just before or after a contact: its share of the
        // dashpot, no spring.
        return (f_d, 0.0, 0.0);
    }
    let f_n = law.k_n * delta + f_d;
    let mut x = xi + slip * dt;
    let mut f_t = -law.k_t * x;
    let cap = law.mu * f_n.abs();
    if f_t.abs() > cap {
        f_t = cap.copysign(f_t);
        x = -f_t / law.k_t;
    }
    (f_n, f_t, x)
}

/// Share of a step's impulse window `[t - dt/2, t + dt/2]` that a pair
/// spends in contact, from its overlap `delta` now and its approach speed
/// `v_n` (the overlap's rate): 1 well inside a contact, 0 well outside,
/// and in between for the steps around the contact's start and end, which
/// are at `delta = 0`, `delta / |v_n|` from now.
///
/// Why: the kick applies each step's force for a whole step, which is the
/// midpoint rule for the impulse. The spring force is zero at both ends of
/// a contact, but the dashpot's `c v_n` jumps there (to `c v_in` at the
/// start, from `c v_out` at the end), and the midpoint rule misses or
/// adds up to half a step of it at each end: a first-order error in the
/// restitution, about `1.3 dt / t_c`, that depends on where between steps
/// the contact starts and ends (it cancels only when `t_c / dt` is a whole
/// number). Weighting the dashpot by this share, also on the step just
/// outside the contact, brings the error back to second order.
#[inline(always)]
pub(crate) fn dashpot_window(delta: f64, v_n: f64, dt: f64) -> f64 {
    // Overlap gained or lost in half a step.
    let reach = 0.5 * v_n.abs() * dt;
    if delta >= reach {
        1.0
    } else if delta <= -reach {
        0.0
    } else {
        0.5 + 0.5 * delta / reach
    }
}

/// What the pair loop adds to a pair's normal force on a step around its
/// contact's start or end: the dashpot's share (`dashpot_window`) less what
/// the loop already gave it (all of it in contact, none out of it).
#[cold]
#[inline(never)]
fn dashpot_correction(delta: f64, v_n: f64, dt: f64, damping: f64, touching: bool) -> f64 {
    damping * v_n * (dashpot_window(delta, v_n, dt) - f64::from(touching))
}

/// Finishes body `i` (local index `k` in the chunk) from its summed pair
/// force `[fx, fy, sum of tangential forces]`: walls, drag, gravity, store.
#[inline(always)]
fn finish(
    g: &ForceInput<'_>,
    c: &mut ChunkMut<'_>,
    i: usize,
    k: usize,
    p: [f64; 3],
    worst: &mut MaxOverlap,
) {
    let [ri, wi] = g.prop[i];
    let [mut fx, mut fy, st] = p;
    let mut tq = ri * st;
    let m = g.mass[i];
    let dt = g.dt_s;
    // A square meets a flat wall with a face: half its side, not its
    // circumscribed radius.
    let ri = if i >= g.first_square && g.half_side[i] > 0.0 {
        g.half_side[i]
    } else {
        ri
    };
    if wi > 0.0 {
        let y = g.pos[i][1];
        let [vx, vy, om] = g.vp[i];
        let wx = &mut c.wall_xi[k];
        // Read for every body (a stream the prefetcher follows), though
        // only the few near a wall use it: read only for those, the sparse
        // loads miss the cache in a bed larger than it. A body more than a
        // radius away from a wall cannot have touched it on the previous
        // step, so its spring there is already zero and the test on the
        // spring first changes nothing but the memory access.
        let w = *wx;
        if let Some(yf) = g.floor_y
            && (w[0] != 0.0 || y - yf < 2.0 * ri)
        {
            let delta = ri - (y - yf);
            if delta > -0.5 * vy.abs() * dt {
                let (f_n, f_t, xi) = wall(&g.law, delta, -vy, vx + om * ri, wx[0], m, dt);
                wx[0] = xi;
                fy += f_n;
                fx += f_t;
                tq += ri * f_t;
                worst.note(delta / ri, i);
            } else if wx[0] != 0.0 {
                wx[0] = 0.0;
            }
        }
        if let Some(yc) = g.ceiling_y
            && (w[1] != 0.0 || yc - y < 2.0 * ri)
        {
            let delta = ri - (yc - y);
            if delta > -0.5 * vy.abs() * dt {
                let (f_n, f_t, xi) = wall(&g.law, delta, vy, vx - om * ri, wx[1], m, dt);
                wx[1] = xi;
                fy -= f_n;
                fx += f_t;
                tq -= ri * f_t;
                worst.note(delta / ri, i);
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
    c.force[k] = [fx, fy, tq];
}

/// The pass over one chunk (see the module docs): on a processor with
/// x86-64-v3 the batched pass compiled for it ([`force_chunk_batched`]),
/// else the fused one ([`force_chunk_fused`]); the same numbers.
pub(crate) fn force_chunk(g: &ForceInput<'_>, c: ChunkMut<'_>) -> MaxOverlap {
    #[cfg(target_arch = "x86_64")]
    if washboard_cpu::x86_64_v3() {
        // SAFETY: `x86_64_v3()` checked that this processor has every
        // feature `force_chunk_v3` is compiled with.
        #[allow(unsafe_code)]
        return unsafe { force_chunk_v3(g, c) };
    }
    force_chunk_fused(g, c)
}

/// [`force_chunk_batched`] compiled for x86-64-v3 (the features are
/// `washboard_cpu::V3_FEATURES`).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx,avx2,fma,bmi1,bmi2,lzcnt,movbe,f16c")]
fn force_chunk_v3(g: &ForceInput<'_>, c: ChunkMut<'_>) -> MaxOverlap {
    force_chunk_batched(g, c)
}

/// Listed pairs evaluated in one batch, ahead of the accumulation (a
/// power of two; see [`PairBatch`]).
const PAIR_BATCH: usize = 128;

/// Constants of the pair law in the pass.
#[derive(Clone, Copy)]
struct Kernel {
    k_n: f64,
    k_t: f64,
    inv_kt: f64,
    mu: f64,
    dt: f64,
    half_dt: f64,
    /// Overlap (m) below which no pair can exceed the blow-up limit.
    limit_abs: f64,
}

/// A pair's inputs to [`pair_law`], gathered from its two bodies: the
/// offset `(dx, dy)` from `i` to `j` (minimum image; a square's stand-in
/// disk), the contact distance `rs`, the relative velocity `(dvx, dvy)`
/// of `i` against `j` and `w = r_i w_i + r_j w_j`.
#[derive(Clone, Copy)]
struct PairInput {
    dx: f64,
    dy: f64,
    rs: f64,
    dvx: f64,
    dvy: f64,
    w: f64,
}

/// What a row's pairs need of its body `i`.
#[derive(Clone, Copy)]
struct Row {
    i: usize,
    x: f64,
    y: f64,
    r: f64,
    vx: f64,
    vy: f64,
    /// `r_i w_i`.
    rw: f64,
}

impl Row {
    #[inline(always)]
    fn of(g: &ForceInput<'_>, i: usize) -> Row {
        let [x, y] = g.pos[i];
        let r = g.prop[i][0];
        let [vx, vy, w] = g.vp[i];
        Row {
            i,
            x,
            y,
            r,
            vx,
            vy,
            rw: r * w,
        }
    }

    /// The inputs of the pair `(i, j)`.
    #[inline(always)]
    fn pair(&self, g: &ForceInput<'_>, j: usize, l: f64, half: f64) -> PairInput {
        let [xj, yj] = g.pos[j];
        let (mut dx, mut dy) = (min_image(xj - self.x, l, half), yj - self.y);
        let rj = g.prop[j][0];
        if j >= g.first_square {
            (dx, dy) = pair_offset(dx, dy, g.half_side[self.i], g.half_side[j], self.r, rj);
        }
        let [vxj, vyj, oj] = g.vp[j];
        PairInput {
            dx,
            dy,
            rs: self.r + rj,
            dvx: self.vx - vxj,
            dvy: self.vy - vyj,
            w: self.rw + rj * oj,
        }
    }
}

/// The blow-up watch on pair `(i, j)`: notes its overlap fraction when
/// beyond the limit. A division only for a pair beyond `limit_abs` (d = 0
/// gives an infinite fraction).
#[inline(always)]
fn watch(
    g: &ForceInput<'_>,
    k: &Kernel,
    p: &PairInput,
    i: usize,
    j: usize,
    worst: &mut MaxOverlap,
) {
    let d2 = p.dx * p.dx + p.dy * p.dy;
    let d = d2.sqrt();
    let delta = p.rs - d;
    if delta > k.limit_abs && d2 < p.rs * p.rs {
        let frac = if d > 0.0 {
            delta / g.prop[i][0].min(g.prop[j][0])
        } else {
            f64::INFINITY
        };
        if frac > g.overlap_limit {
            worst.note(frac, i);
        }
    }
}

/// One pair's force from its gathered inputs: the offset `(dx, dy)` from
/// `i` to `j`, the contact distance `rs`, the relative velocity
/// `(dvx, dvy)` of `i` against `j`, `w = r_i w_i + r_j w_j`, the pair's
/// damping and its tangential spring. Returns `[fx, fy, f_t, new spring]`
/// (the force on `i`) and whether the pair is *rare*: around a contact's
/// start or end (the dashpot's share, `dashpot_window`), or beyond the
/// blow-up watch's overlap. With `window = false` a rare pair's result is
/// not final; the caller evaluates it again with `window = true`.
///
/// Branch-free but for the window: a pair that does not touch gets zero
/// force and a reset spring through selects (the touching test is a coin
/// flip for the branch predictor in a dense bed), and so does the Coulomb
/// cap (sliding is one too).
#[inline(always)]
fn pair_law(
    k: &Kernel,
    p: &PairInput,
    damping: f64,
    spring: f64,
    window: bool,
) -> ([f64; 4], bool) {
    let PairInput {
        dx,
        dy,
        rs,
        dvx,
        dvy,
        w,
    } = *p;
    let d2 = dx * dx + dy * dy;
    let touching = d2 < rs * rs;
    let d = d2.sqrt();
    let delta = rs - d;
    let inv_d = 1.0 / d;
    let (nx, ny) = (dx * inv_d, dy * inv_d);
    let vn = dvx * nx + dvy * ny;
    let vt = dvy * nx - dvx * ny + w;
    let mut f_n = if touching {
        k.k_n * delta + damping * vn
    } else {
        0.0
    };
    let in_window = delta.abs() < vn.abs() * k.half_dt;
    if window && in_window {
        f_n += dashpot_correction(delta, vn, k.dt, damping, touching);
    }
    let xi_trial = if touching { spring + vt * k.dt } else { 0.0 };
    let f_trial = -k.k_t * xi_trial;
    let cap = k.mu * f_n.abs();
    let sliding = f_trial.abs() > cap;
    let f_t = if sliding {
        cap.copysign(f_trial)
    } else {
        f_trial
    };
    let spring = if sliding { -f_t * k.inv_kt } else { xi_trial };
    let (fx, fy) = (-f_n * nx - f_t * ny, -f_n * ny + f_t * nx);
    let rare = in_window | ((delta > k.limit_abs) & touching);
    ([fx, fy, f_t, spring], rare)
}

/// A batch of consecutive slots of a chunk, evaluated ahead of the
/// accumulation: first their inputs are gathered (loads from the pair's
/// two bodies, scattered in memory), then the pair law runs over the
/// batch, several pairs to a vector instruction.
struct PairBatch {
    /// Chunk-relative slots `[first, end)` are held.
    first: usize,
    end: usize,
    dx: [f64; PAIR_BATCH],
    dy: [f64; PAIR_BATCH],
    rs: [f64; PAIR_BATCH],
    dvx: [f64; PAIR_BATCH],
    dvy: [f64; PAIR_BATCH],
    w: [f64; PAIR_BATCH],
    damping: [f64; PAIR_BATCH],
    spring: [f64; PAIR_BATCH],
    fx: [f64; PAIR_BATCH],
    fy: [f64; PAIR_BATCH],
    ft: [f64; PAIR_BATCH],
    spring_new: [f64; PAIR_BATCH],
    rare: [u8; PAIR_BATCH],
}

impl PairBatch {
    fn new() -> PairBatch {
        PairBatch {
            first: 0,
            end: 0,
            dx: [0.0; PAIR_BATCH],
            dy: [0.0; PAIR_BATCH],
            rs: [0.0; PAIR_BATCH],
            dvx: [0.0; PAIR_BATCH],
            dvy: [0.0; PAIR_BATCH],
            w: [0.0; PAIR_BATCH],
            damping: [0.0; PAIR_BATCH],
            spring: [0.0; PAIR_BATCH],
            fx: [0.0; PAIR_BATCH],
            fy: [0.0; PAIR_BATCH],
            ft: [0.0; PAIR_BATCH],
            spring_new: [0.0; PAIR_BATCH],
            rare: [0; PAIR_BATCH],
        }
    }

    /// Evaluates the batch from chunk-relative slot `s` on, which is in
    /// row `i` of the chunk `[c.a, c.b)`.
    #[inline(always)]
    fn fill(&mut self, g: &ForceInput<'_>, k: &Kernel, c: &ChunkMut<'_>, mut i: usize, s: usize) {
        let (l, half) = (g.length_m, 0.5 * g.length_m);
        let base = g.start[c.a] as usize;
        let end = (g.start[c.b] as usize - base).min(s + PAIR_BATCH);
        let mut q = 0;
        let mut s0 = s;
        while s0 < end {
            while g.start[i + 1] as usize - base <= s0 {
                i += 1;
            }
            let s1 = (g.start[i + 1] as usize - base).min(end);
            let row = Row::of(g, i);
            for (&j, (&damping, &spring)) in c.pj[s0..s1]
                .iter()
                .zip(c.damping[s0..s1].iter().zip(&c.hist[s0..s1]))
            {
                let p = row.pair(g, j as usize, l, half);
                let k = q & (PAIR_BATCH - 1);
                self.dx[k] = p.dx;
                self.dy[k] = p.dy;
                self.rs[k] = p.rs;
                self.dvx[k] = p.dvx;
                self.dvy[k] = p.dvy;
                self.w[k] = p.w;
                self.damping[k] = damping;
                self.spring[k] = spring;
                q += 1;
            }
            s0 = s1;
        }
        let n = q.min(PAIR_BATCH);
        let (dx, dy, rs) = (&self.dx[..n], &self.dy[..n], &self.rs[..n]);
        let (dvx, dvy, w) = (&self.dvx[..n], &self.dvy[..n], &self.w[..n]);
        let (damping, spring) = (&self.damping[..n], &self.spring[..n]);
        let (fx, fy, ft) = (&mut self.fx[..n], &mut self.fy[..n], &mut self.ft[..n]);
        let (spring_new, rare) = (&mut self.spring_new[..n], &mut self.rare[..n]);
        for q in 0..n {
            let p = PairInput {
                dx: dx[q],
                dy: dy[q],
                rs: rs[q],
                dvx: dvx[q],
                dvy: dvy[q],
                w: w[q],
            };
            let (f, r) = pair_law(k, &p, damping[q], spring[q], false);
            fx[q] = f[0];
            fy[q] = f[1];
            ft[q] = f[2];
            spring_new[q] = f[3];
            rare[q] = u8::from(r);
        }
        self.first = s;
        self.end = end;
    }

    /// The final `[fx, fy, f_t, new spring]` of batch entry `q`, the pair
    /// of bodies `i` and `j`: a rare pair is evaluated again with the
    /// dashpot's window, and the blow-up watch notes its overlap.
    #[inline(always)]
    fn result(
        &self,
        g: &ForceInput<'_>,
        k: &Kernel,
        q: usize,
        i: usize,
        j: usize,
        worst: &mut MaxOverlap,
    ) -> [f64; 4] {
        if self.rare[q] == 0 {
            return [self.fx[q], self.fy[q], self.ft[q], self.spring_new[q]];
        }
        self.rare_result(g, k, q, i, j, worst)
    }

    #[cold]
    #[inline(never)]
    fn rare_result(
        &self,
        g: &ForceInput<'_>,
        k: &Kernel,
        q: usize,
        i: usize,
        j: usize,
        worst: &mut MaxOverlap,
    ) -> [f64; 4] {
        let p = PairInput {
            dx: self.dx[q],
            dy: self.dy[q],
            rs: self.rs[q],
            dvx: self.dvx[q],
            dvy: self.dvy[q],
            w: self.w[q],
        };
        watch(g, k, &p, i, j, worst);
        pair_law(k, &p, self.damping[q], self.spring[q], true).0
    }
}

/// The pass over one chunk with each pair evaluated in the accumulation
/// loop (the baseline code; [`force_chunk_batched`] is the v3 one). The
/// law is written out here as in [`pair_law`], in the same order of
/// operations; test
/// `the_v3_code_gives_the_portable_codes_sessions_bit_for_bit` keeps the
/// two equal. (Calling `pair_law` here instead cost the baseline 15 %.)
#[inline(always)]
fn force_chunk_fused(g: &ForceInput<'_>, mut c: ChunkMut<'_>) -> MaxOverlap {
    let l = g.length_m;
    let half = 0.5 * l;
    let Law { k_n, k_t, mu, .. } = g.law;
    let inv_kt = 1.0 / k_t;
    let limit = g.overlap_limit;
    // Below this no pair can exceed the limit (the smallest radius times it).
    let limit_abs = limit * g.min_radius;
    let dt = g.dt_s;
    let half_dt = 0.5 * dt;
    let mut worst = MaxOverlap::default();
    let (a, b) = (c.a, c.b);
    let base = g.start[a] as usize;
    for i in a..b {
        let (s0, s1) = (g.start[i] as usize - base, g.start[i + 1] as usize - base);
        if g.skip_idle_rows && s0 == s1 && g.prop[i][1] == 0.0 && !g.deferred[i] {
            // Reactions from earlier rows of the chunk may have arrived.
            c.acc[i - a] = [0.0; 3];
            continue;
        }
        let [xi, yi] = g.pos[i];
        let ri = g.prop[i][0];
        let [vxi, vyi, oi] = g.vp[i];
        let rio = ri * oi;
        let (mut sfx, mut sfy, mut sft) = (0.0, 0.0, 0.0);
        for s in s0..s1 {
            let j = c.pj[s] as usize;
            let [xj, yj] = g.pos[j];
            let (mut dx, mut dy) = (min_image(xj - xi, l, half), yj - yi);
            let rj = g.prop[j][0];
            if j >= g.first_square {
                (dx, dy) = pair_offset(dx, dy, g.half_side[i], g.half_side[j], ri, rj);
            }
            let rs = ri + rj;
            let d2 = dx * dx + dy * dy;
            // Branch-free: a pair that does not touch gets zero force and a
            // reset spring through selects (the touching test is a coin flip
            // for the branch predictor in a dense bed).
            let touching = d2 < rs * rs;
            let d = d2.sqrt();
            let delta = rs - d;
            // Blow-up watch without a division: only a pair beyond the limit
            // computes its fraction (d = 0 gives an infinite fraction).
            if delta > limit_abs && touching {
                let frac = if d > 0.0 {
                    delta / ri.min(rj)
                } else {
                    f64::INFINITY
                };
                if frac > limit {
                    worst.note(frac, i);
                }
            }
            let inv_d = 1.0 / d;
            let (nx, ny) = (dx * inv_d, dy * inv_d);
            let [vxj, vyj, oj] = g.vp[j];
            let (dvx, dvy) = (vxi - vxj, vyi - vyj);
            let vn = dvx * nx + dvy * ny;
            let vt = dvy * nx - dvx * ny + (rio + rj * oj);
            let mut f_n = if touching {
                k_n * delta + c.damping[s] * vn
            } else {
                0.0
            };
            // The steps around a contact's start and end take their share
            // of the dashpot (`dashpot_window`); rare, so a branch to code
            // kept out of the loop.
            if delta.abs() < vn.abs() * half_dt {
                f_n += dashpot_correction(delta, vn, dt, c.damping[s], touching);
            }
            // Coulomb cap, written as selects so sliding contacts cost no
            // branch mispredictions.
            let xi_trial = if touching { c.hist[s] + vt * dt } else { 0.0 };
            let f_trial = -k_t * xi_trial;
            let cap = mu * f_n.abs();
            let sliding = f_trial.abs() > cap;
            let f_t = if sliding {
                cap.copysign(f_trial)
            } else {
                f_trial
            };
            c.hist[s] = if sliding { -f_t * inv_kt } else { xi_trial };
            let (fx, fy) = (-f_n * nx - f_t * ny, -f_n * ny + f_t * nx);
            if j < b {
                let r = &mut c.acc[j - a];
                r[0] -= fx;
                r[1] -= fy;
                r[2] += f_t;
            } else {
                c.out[s] = [fx, fy, f_t];
            }
            sfx += fx;
            sfy += fy;
            sft += f_t;
        }
        let k = i - a;
        let r = c.acc[k];
        c.acc[k] = [0.0; 3];
        let p = [r[0] + sfx, r[1] + sfy, r[2] + sft];
        if g.deferred[i] {
            c.partial[k] = p;
        } else {
            finish(g, &mut c, i, k, p, &mut worst);
        }
    }
    worst
}

/// The pass over one chunk with its pairs evaluated in [`PairBatch`]es
/// (the v3 code). The batches pay when the law's loop runs four pairs to
/// an instruction: 1.25x the fused loop of [`force_chunk_fused`] on the
/// 24,732-disk bed with v3; with two (the baseline) the gathering and
/// storing cost more than they save (0.85x). The forces are the same.
#[inline(always)]
fn force_chunk_batched(g: &ForceInput<'_>, mut c: ChunkMut<'_>) -> MaxOverlap {
    let Law { k_n, k_t, mu, .. } = g.law;
    let kernel = Kernel {
        k_n,
        k_t,
        inv_kt: 1.0 / k_t,
        mu,
        dt: g.dt_s,
        half_dt: 0.5 * g.dt_s,
        limit_abs: g.overlap_limit * g.min_radius,
    };
    let mut worst = MaxOverlap::default();
    let (a, b) = (c.a, c.b);
    let base = g.start[a] as usize;
    let mut batch = PairBatch::new();
    for i in a..b {
        let (s0, s1) = (g.start[i] as usize - base, g.start[i + 1] as usize - base);
        if g.skip_idle_rows && s0 == s1 && g.prop[i][1] == 0.0 && !g.deferred[i] {
            // Reactions from earlier rows of the chunk may have arrived.
            c.acc[i - a] = [0.0; 3];
            continue;
        }
        let (mut sfx, mut sfy, mut sft) = (0.0, 0.0, 0.0);
        for s in s0..s1 {
            let j = c.pj[s] as usize;
            if s >= batch.end {
                batch.fill(g, &kernel, &c, i, s);
            }
            // In the batch by construction; the mask lets the compiler
            // drop the bounds checks.
            let q = (s - batch.first) & (PAIR_BATCH - 1);
            let [fx, fy, f_t, spring] = batch.result(g, &kernel, q, i, j, &mut worst);
            c.hist[s] = spring;
            if j < b {
                let r = &mut c.acc[j - a];
                r[0] -= fx;
                r[1] -= fy;
                r[2] += f_t;
            } else {
                c.out[s] = [fx, fy, f_t];
            }
            sfx += fx;
            sfy += fy;
            sft += f_t;
        }
        let k = i - a;
        let r = c.acc[k];
        c.acc[k] = [0.0; 3];
        let p = [r[0] + sfx, r[1] + sfy, r[2] + sft];
        if g.deferred[i] {
            c.partial[k] = p;
        } else {
            finish(g, &mut c, i, k, p, &mut worst);
        }
    }
    worst
}

/// Finishes the deferred bodies of one chunk: `def` lists them (global
/// indices, increasing) with their cross-chunk slots `def_slots[def_start]`.
pub(crate) fn deferred_chunk(
    g: &ForceInput<'_>,
    mut c: ChunkMut<'_>,
    out: &[[f64; 3]],
    def: &[u32],
    def_start: &[u32],
    def_slots: &[u32],
) -> MaxOverlap {
    let mut worst = MaxOverlap::default();
    for (q, &i) in def.iter().enumerate() {
        let i = i as usize;
        let k = i - c.a;
        let mut p = c.partial[k];
        for &s in &def_slots[def_start[q] as usize..def_start[q + 1] as usize] {
            let o = out[s as usize];
            p[0] -= o[0];
            p[1] -= o[1];
            p[2] += o[2];
        }
        finish(g, &mut c, i, k, p, &mut worst);
    }
    worst
}
