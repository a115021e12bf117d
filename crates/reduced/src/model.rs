//! The wheel and the height field, stepped one cell of travel at a time.

use std::ops::ControlFlow;

use crate::params::{ReducedParams, WheelShape};
use crate::{ReducedError, rng::Pcg};

/// The wheel along one pass, sampled every `cells / wheel_samples` steps.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct WheelTrack {
    /// Time since the pass began.
    pub t_s: Vec<f64>,
    /// Position of the wheel's axle (and lowest point) on the track.
    pub x_m: Vec<f64>,
    /// Height of the wheel's lowest point, in the bed's height coordinate.
    pub z_m: Vec<f64>,
    /// Whether the wheel penetrates the bed (penetration depth > 0).
    pub in_contact: Vec<bool>,
    /// Normal force of the bed on the wheel.
    pub force_n: Vec<f64>,
}

impl WheelTrack {
    fn clear(&mut self) {
        self.t_s.clear();
        self.x_m.clear();
        self.z_m.clear();
        self.in_contact.clear();
        self.force_n.clear();
    }
}

/// What an observer receives after each pass.
#[derive(Debug)]
pub struct PassRecord<'a> {
    /// Pass number, from 0.
    pub pass: u64,
    /// Model time at the start of the pass (`pass * C / v`).
    pub start_t_s: f64,
    /// Duration of a pass, `C / v`.
    pub period_s: f64,
    /// The even grid `x_i = i C / N`.
    pub x_m: &'a [f64],
    /// The bed profile of the pass on that grid, as a profiler riding
    /// with the wheel records it: each cell's height at the end of the
    /// step the wheel's axle (its lowest point) is over it, the bed the
    /// wheel leaves, at most the wheel's height [`WheelTrack::z_m`] there
    /// (the plow, see [`Model`]). As with the rig's laser, which records
    /// each rotation as the table turns under it, every cell is seen at
    /// the same time relative to the wheel's passage, so the wheel's own
    /// bow (ahead of it at the end of a pass) is not taken for a feature
    /// of the bed at the start cell. Behind the lowest point the bed
    /// still changes a little before the footprint leaves it (sand
    /// sliding into the rut, cut again by the rim): [`PassRecord::bed_m`]
    /// has the bed itself.
    pub height_m: &'a [f64],
    /// The bed itself at the end of the pass, wheel's bow and rut
    /// included: the sand the model conserves.
    pub bed_m: &'a [f64],
    /// The wheel during the pass.
    pub wheel: &'a WheelTrack,
    /// Mean normal force over the pass (equals the weight `m g` when the
    /// wheel neither gains nor loses height over the pass).
    pub mean_force_n: f64,
    /// Fraction of the steps in contact.
    pub contact_fraction: f64,
    /// Cross-section of sand (m^2: volume per unit width of the wheel)
    /// the wheel plowed forward from under its rear during the pass (the
    /// crate docs, **Plow**): the sand it moved rather than rode through.
    /// On a flat bed most of it is the bow, cut and poured again on every
    /// step as the wheel pushes it along.
    pub plowed_m2: f64,
}

/// Receives every pass; `ControlFlow::Break` stops the run after it.
pub trait PassObserver {
    fn pass(&mut self, record: &PassRecord<'_>) -> ControlFlow<()>;
}

impl<F: FnMut(&PassRecord<'_>) -> ControlFlow<()>> PassObserver for F {
    fn pass(&mut self, record: &PassRecord<'_>) -> ControlFlow<()> {
        self(record)
    }
}

/// What a run did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSummary {
    /// Passes completed by this call.
    pub passes: u64,
    /// Whether the observer stopped the run.
    pub stopped: bool,
}

/// The reduced model (see the crate docs for the equations).
#[derive(Debug, Clone)]
pub struct Model {
    p: ReducedParams,
    /// Bed heights, one per cell.
    h: Vec<f64>,
    /// Each cell's height as the wheel last left it (see
    /// [`PassRecord::height_m`]).
    left: Vec<f64>,
    x: Vec<f64>,
    /// Height of the wheel's lower contour above its lowest point, for the
    /// cells `-half..=half` around the axle.
    contour: Vec<f64>,
    half: usize,
    dx: f64,
    dt: f64,
    substeps: usize,
    tan_repose: f64,
    /// Upper bound of the slope factor of the flux (keeps the upwind
    /// update's Courant number `c f` at most 1).
    max_slope_factor: f64,
    /// Height of the wheel's lowest point, and its vertical velocity.
    y: f64,
    u: f64,
    /// Previous `max_j (h - contour)` under the wheel, for dz/dt.
    reach_prev: f64,
    pass: u64,
    /// Cell under the axle at the start of every pass: a pass is `cells`
    /// steps of a continuous ride from here back to here.
    start: usize,
    track: WheelTrack,
    /// Pairs waiting in [`Model::settle_behind`], and which are.
    queue: Vec<usize>,
    queued: Vec<bool>,
    window: Vec<f64>,
    flux: Vec<f64>,
    /// `window[k] - contour[k - 1]`, kept from the contact search for the
    /// flux (the same difference, computed once).
    overlap: Vec<f64>,
    /// `2 dx`, the central difference's span.
    two_dx: f64,
    /// Which step runs (see [`Kernel`]).
    kernel: Kernel,
}

/// Which implementation of a step runs. Both give bit-identical runs
/// (test `fast_kernel_is_bit_identical_to_the_reference`); the reference
/// is kept as the plain statement of the step that the fast one is checked
/// and benchmarked against (`examples/reduced_speed.rs`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Kernel {
    /// Loops split so that the compiler vectorises them, the two repose
    /// sweeps interleaved and started at the first steep slope (default).
    #[default]
    Fast,
    /// One loop per stage, as the equations read.
    Reference,
}

impl Model {
    /// A flat bed with white roughness of `initial_roughness_m` (zero
    /// mean), the wheel set down on it over cell 0.
    pub fn new(params: &ReducedParams) -> Result<Model, ReducedError> {
        params.check()?;
        let p = params.clone();
        let n = p.cells;
        let mut rng = Pcg::new(p.seed);
        let mut h: Vec<f64> = (0..n)
            .map(|_| p.initial_roughness_m * rng.normal())
            .collect();
        let mean = h.iter().sum::<f64>() / n as f64;
        h.iter_mut().for_each(|v| *v -= mean);
        Ok(Model::build(p, h, 0))
    }

    /// The same model on a bed of the caller's (`heights_m`, one per
    /// cell, zero mean or not) with the wheel's axle over cell
    /// `start_cell`, where every pass starts and ends. Nothing in the
    /// model depends on absolute position: rolling the bed by `s` cells
    /// and starting the wheel `s` cells further on rolls every profile of
    /// the run by `s` cells and shifts the wheel track by `s dx`, to the
    /// bit (test `shifting_the_bed_and_the_start_shifts_the_whole_run`).
    pub fn with_bed(
        params: &ReducedParams,
        heights_m: Vec<f64>,
        start_cell: usize,
    ) -> Result<Model, ReducedError> {
        params.check()?;
        if heights_m.len() != params.cells {
            return Err(ReducedError::invalid(
                "heights_m",
                heights_m.len() as f64,
                "one height per cell (`cells` of them)",
            ));
        }
        if let Some(bad) = heights_m.iter().find(|h| !h.is_finite()) {
            return Err(ReducedError::invalid("heights_m", *bad, "finite"));
        }
        if start_cell >= params.cells {
            return Err(ReducedError::invalid(
                "start_cell",
                start_cell as f64,
                "below the number of cells",
            ));
        }
        Ok(Model::build(params.clone(), heights_m, start_cell))
    }

    /// The model on bed `h` with the wheel over `start`: the bed relaxed
    /// to the angle of repose (from the wheel's cell on, so that the
    /// result does not depend on where the grid begins), the wheel set
    /// down on it (touching, at rest) to sink to its depth as it rolls.
    /// (Set at its equilibrium depth, its first step would have to plow
    /// the whole rear half of its footprint at once.)
    fn build(p: ReducedParams, h: Vec<f64>, start: usize) -> Model {
        let n = p.cells;
        let dx = p.circumference_m / n as f64;
        let r = p.wheel_diameter_m / 2.0;
        let half = (r / dx).floor() as usize;
        let contour = (0..=2 * half)
            .map(|k| {
                let s = (k as f64 - half as f64) * dx;
                match p.wheel_shape {
                    WheelShape::Disk => r - (r * r - s * s).max(0.0).sqrt(),
                    WheelShape::Square => 0.0,
                }
            })
            .collect();
        // The wheel advances exactly one cell per step: the contour never
        // needs re-sampling, and the height-field update is an upwind
        // scheme with Courant number c (see `step`).
        let dt = dx / p.speed_m_s;
        // Resolve the fastest vertical oscillation (the dynamic spring
        // delta rho v^2 on the mass) with at least 20 substeps a radian.
        let omega =
            (p.force.dynamic * p.bed_density_kg_m2 * p.speed_m_s.powi(2) / p.wheel_mass_kg).sqrt();
        let substeps = ((omega * dt * 20.0).ceil() as usize).max(1);
        let tan_repose = p.repose_angle_deg.to_radians().tan();
        let max_slope_factor = if p.flux_coefficient > 0.0 {
            (1.0 / p.flux_coefficient).min(4.0)
        } else {
            4.0
        };
        let mut m = Model {
            x: (0..n).map(|i| i as f64 * dx).collect(),
            left: h.clone(),
            h,
            contour,
            half,
            dx,
            dt,
            substeps,
            tan_repose,
            max_slope_factor,
            y: 0.0,
            u: 0.0,
            reach_prev: 0.0,
            pass: 0,
            start,
            track: WheelTrack::default(),
            queue: Vec::new(),
            queued: vec![false; n],
            // The footprint and a cell either side, then `half / 2` cells more
            // ahead, where the plow pours the bow (see `plow`).
            window: vec![0.0; 2 * half + 3 + half / 2],
            flux: vec![0.0; 2 * half + 3],
            overlap: vec![0.0; 2 * half + 3],
            two_dx: 2.0 * dx,
            kernel: Kernel::Fast,
            p,
        };
        relax_periodic_from(&mut m.h, m.tan_repose * m.dx, start);
        let reach = m.reach(start);
        m.y = reach;
        m.reach_prev = reach;
        m
    }

    /// Selects the step's implementation (default [`Kernel::Fast`]); the
    /// run does not depend on it.
    pub fn set_kernel(&mut self, kernel: Kernel) {
        self.kernel = kernel;
    }

    pub fn params(&self) -> &ReducedParams {
        &self.p
    }

    /// Bed heights now.
    pub fn heights_m(&self) -> &[f64] {
        &self.h
    }

    /// The grid `x_i = i C / N`.
    pub fn x_m(&self) -> &[f64] {
        &self.x
    }

    /// Passes done so far.
    pub fn passes(&self) -> u64 {
        self.pass
    }

    /// Time step: one cell of travel, `C / (N v)`.
    pub fn dt_s(&self) -> f64 {
        self.dt
    }

    /// Vertical substeps per step.
    pub fn substeps(&self) -> usize {
        self.substeps
    }

    /// `max_j (h_j - contour_j)` around cell `i`: the height the wheel's
    /// lowest point would have when just touching the bed.
    fn reach(&self, i: usize) -> f64 {
        let n = self.h.len();
        let mut best = f64::NEG_INFINITY;
        for (k, c) in self.contour.iter().enumerate() {
            let j = (i + n + k - self.half) % n;
            best = best.max(self.h[j] - c);
        }
        best
    }

    /// Runs `passes` passes, handing each to `observer`.
    pub fn run(&mut self, passes: u64, observer: &mut impl PassObserver) -> RunSummary {
        for done in 0..passes {
            let (mean_force_n, contact_fraction, plowed_m2) = self.one_pass();
            let period_s = self.p.circumference_m / self.p.speed_m_s;
            let record = PassRecord {
                pass: self.pass - 1,
                start_t_s: (self.pass - 1) as f64 * period_s,
                period_s,
                x_m: &self.x,
                height_m: &self.left,
                bed_m: &self.h,
                wheel: &self.track,
                mean_force_n,
                contact_fraction,
                plowed_m2,
            };
            if observer.pass(&record).is_break() {
                return RunSummary {
                    passes: done + 1,
                    stopped: true,
                };
            }
        }
        RunSummary {
            passes,
            stopped: false,
        }
    }

    /// One pass: `cells` steps from the start cell back to it, nothing
    /// else. The wheel's state (height, speed, the bed it last touched)
    /// carries over from the pass before, and no step is special: the
    /// end of a pass is only where the ride is sampled, so the bed has no
    /// seam at the start cell. (A relaxation of the whole bed once a pass,
    /// with the wheel always at the same place, left a heap there.)
    /// Returns the mean force, the contact fraction and the cross-section
    /// plowed.
    fn one_pass(&mut self) -> (f64, f64, f64) {
        let n = self.h.len();
        let stride = (n / self.p.wheel_samples).max(1);
        self.track.clear();
        let mut impulse = 0.0;
        let mut plowed = 0.0;
        let mut contact_steps = 0usize;
        for s in 0..n {
            let i = (self.start + s) % n;
            let (force, z, moved) = self.advance(i);
            impulse += force;
            plowed += moved;
            if z > 0.0 {
                contact_steps += 1;
            }
            if s % stride == 0 {
                self.track.t_s.push(s as f64 * self.dt);
                self.track.x_m.push(self.x[i]);
                self.track.z_m.push(self.y);
                self.track.in_contact.push(z > 0.0);
                self.track.force_n.push(force);
            }
        }
        self.pass += 1;
        (
            impulse / n as f64,
            contact_steps as f64 / n as f64,
            plowed * self.dx,
        )
    }

    /// The wheel's axle moves over cell `i`: one step (force, flux,
    /// relaxation, plow), the profile record of the cell it leaves, and
    /// the relaxation of the bed behind its footprint. Returns the step's
    /// mean force, penetration and heights plowed.
    fn advance(&mut self, i: usize) -> (f64, f64, f64) {
        let out = match self.kernel {
            Kernel::Fast => self.step(i),
            Kernel::Reference => self.step_reference(i),
        };
        // The bed the wheel's lowest point leaves, at most `y` (the
        // plow), and the wheel's height at the same step.
        self.left[i] = self.h[i];
        self.settle_behind(i);
        out
    }

    /// Runs `passes` passes as [`Model::run`] does, calling `check` after
    /// every step with the axle's cell, the bed, the wheel's lowest point
    /// `y`, the contour and `half` (tests of what holds at every step).
    #[cfg(test)]
    pub(crate) fn run_checking_steps(
        &mut self,
        passes: u64,
        check: &mut impl FnMut(usize, &[f64], f64, &[f64], usize),
    ) {
        let n = self.h.len();
        for _ in 0..passes {
            for s in 0..n {
                let i = (self.start + s) % n;
                self.advance(i);
                check(i, &self.h, self.y, &self.contour, self.half);
            }
            self.pass += 1;
        }
    }

    /// [`Model::step_reference`], computing the same numbers in the same
    /// order of operations (so runs are bit-identical) in less time:
    /// - the overlap `h - contour` is computed once, for the contact
    ///   search and for the flux;
    /// - the flux is computed without branches over the contact span, so
    ///   its three divisions run two at a time (`divpd`) instead of one
    ///   at a time behind a branch (the wheel is in contact over most of
    ///   its window: 120 of 135 cells on the paper scene);
    /// - the two repose sweeps run interleaved ([`relax_open_twice`]);
    /// - on a processor with x86-64-v3 a copy compiled for it runs
    ///   (`washboard_cpu`: the divisions four to an instruction; the same
    ///   numbers).
    fn step(&mut self, i: usize) -> (f64, f64, f64) {
        #[cfg(target_arch = "x86_64")]
        if washboard_cpu::x86_64_v3() {
            // SAFETY: `x86_64_v3()` checked that this processor has every
            // feature `step_v3` is compiled with.
            #[allow(unsafe_code)]
            return unsafe { self.step_v3(i) };
        }
        self.step_body(i)
    }

    /// [`Model::step_body`] compiled for x86-64-v3 (the features are
    /// `washboard_cpu::V3_FEATURES`).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx,avx2,fma,bmi1,bmi2,lzcnt,movbe,f16c")]
    fn step_v3(&mut self, i: usize) -> (f64, f64, f64) {
        self.step_body(i)
    }

    /// The fast step's operations (see [`Model::step`]).
    #[inline(always)]
    fn step_body(&mut self, i: usize) -> (f64, f64, f64) {
        let n = self.h.len();
        // The footprint and a cell either side (the window runs on, for
        // the plow).
        let w = 2 * self.half + 3;
        let first = (i + n - self.half - 1) % n;
        gather(&self.h, first, &mut self.window);
        for ((o, hv), c) in self.overlap[1..w - 1]
            .iter_mut()
            .zip(&self.window[1..w - 1])
            .zip(&self.contour)
        {
            *o = hv - c;
        }
        let reach = max4(&self.overlap[1..w - 1]);
        let rise = (reach - self.reach_prev) / self.dt;
        self.reach_prev = reach;
        let force = self.vertical(reach, rise);
        let y = self.y;
        // Contact span: first and last cell with z = overlap - y > 0.
        // Out of contact nothing under the wheel stands above its contour:
        // no flux, no plow, the bed is left as it is.
        let Some(lo) = (1..w - 1).find(|&k| self.overlap[k] - y > 0.0) else {
            return (force, reach - self.y, 0.0);
        };
        let hi = (lo..w - 1)
            .rev()
            .find(|&k| self.overlap[k] - y > 0.0)
            .unwrap_or(lo);
        let c = self.p.flux_coefficient;
        let (two_dx, tan, cap) = (self.two_dx, self.tan_repose, self.max_slope_factor);
        let before = &self.window[lo - 1..hi];
        let after = &self.window[lo + 1..hi + 2];
        for (((q, o), b), a) in self.flux[lo..=hi]
            .iter_mut()
            .zip(&self.overlap[lo..=hi])
            .zip(before)
            .zip(after)
        {
            let z = o - y;
            let slope = (a - b) / two_dx;
            let d = 1.0 + slope / tan;
            let f = if d * cap <= 1.0 { cap } else { 1.0 / d };
            let flux = c * z * f;
            *q = if z > 0.0 { flux } else { 0.0 };
        }
        self.flux[lo - 1] = 0.0;
        self.flux[hi + 1] = 0.0;
        for k in lo..=hi + 1 {
            self.window[k] -= self.flux[k] - self.flux[k - 1];
        }
        let a = lo.saturating_sub(2);
        let b = (hi + 3).min(w - 1);
        relax_open_twice(&mut self.window[a..=b], self.tan_repose * self.dx);
        let moved = plow(
            &mut self.window,
            &self.contour,
            self.half,
            y,
            self.tan_repose * self.dx,
        );
        scatter(&mut self.h, first, &self.window);
        (force, reach - self.y, moved)
    }

    /// One step with the wheel's axle over cell `i`: vertical dynamics
    /// under the force law, then the flux `q = c z v` moves sand forward
    /// under the wheel, then local slopes relax, then the wheel plows the
    /// sand left above its contour behind its lowest point forward
    /// ([`plow`], shared with the fast step). Returns the mean force over
    /// the step, the penetration depth at its end and the heights plowed.
    fn step_reference(&mut self, i: usize) -> (f64, f64, f64) {
        let n = self.h.len();
        let w = 2 * self.half + 3;
        // Window: cells i - half - 1 ..= i + 2 half + 1; the footprint and
        // a cell either side are its first `w`; contour index k - 1.
        let first = (i + n - self.half - 1) % n;
        gather(&self.h, first, &mut self.window);
        let reach = contact_reach(&self.window[1..w - 1], &self.contour);
        // Rate at which the bed under the wheel rises (the wheel moving
        // into a slope), part of dz/dt.
        let rise = (reach - self.reach_prev) / self.dt;
        self.reach_prev = reach;
        let force = self.vertical(reach, rise);
        // Exner update in flux form on the window: face flux from cell k
        // to k + 1 is v Z_k (Z = c z_k f), so dh_k = -(Z_k - Z_{k-1})
        // (dt v / dx = 1). Telescoping: sand is moved, never created.
        let c = self.p.flux_coefficient;
        let (mut lo, mut hi) = (usize::MAX, 0usize);
        self.flux[0] = 0.0;
        self.flux[w - 1] = 0.0;
        for k in 1..w - 1 {
            let z = self.window[k] - self.contour[k - 1] - self.y;
            if z > 0.0 {
                let slope = (self.window[k + 1] - self.window[k - 1]) / (2.0 * self.dx);
                self.flux[k] = c * z * self.slope_factor(slope);
                // k only grows: the first contact cell is `lo`, the last `hi`.
                if lo == usize::MAX {
                    lo = k;
                }
                hi = k;
            } else {
                self.flux[k] = 0.0;
            }
        }
        if lo <= hi {
            for k in lo..=hi + 1 {
                self.window[k] -= self.flux[k] - self.flux[k - 1];
            }
            let a = lo.saturating_sub(2);
            let b = (hi + 3).min(w - 1);
            relax_open(&mut self.window[a..=b], self.tan_repose * self.dx);
            relax_open(&mut self.window[a..=b], self.tan_repose * self.dx);
            let moved = plow(
                &mut self.window,
                &self.contour,
                self.half,
                self.y,
                self.tan_repose * self.dx,
            );
            scatter(&mut self.h, first, &self.window);
            return (force, reach - self.y, moved);
        }
        (force, reach - self.y, 0.0)
    }

    /// Relaxes the bed where the wheel's footprint has just left it (the
    /// pairs either side of the cell behind its rear edge), to the angle
    /// of repose: moves are queued as in [`relax_periodic`] and may run
    /// any distance along the bed, except that no sand slides into the
    /// wheel (a cell under the footprint takes sand only up to the rim,
    /// `y + contour`). At most `half / 2` moves a step, which completes it
    /// below the onset of ripples (test
    /// `slopes_stay_within_the_angle_of_repose`) but not after the hard
    /// landings well above it. Under the wheel the local
    /// relaxation of each step is partial (two sweeps) and the rim holds
    /// walls steeper than repose (a landing's crater); once the wheel has
    /// passed, nothing holds them. Every cell leaves the footprint once a
    /// pass, so the bed behind the wheel is relaxed everywhere without a
    /// sweep of the whole bed, which, done once a pass with the wheel
    /// always at the start cell, made a seam there.
    fn settle_behind(&mut self, i: usize) {
        let n = self.h.len();
        let (half, y, max_drop) = (self.half, self.y, self.tan_repose * self.dx);
        let tol = max_drop * 1e-3;
        let h = &mut self.h;
        let contour = &self.contour;
        // Room a cell has for sand sliding in: up to the rim under the
        // footprint, any amount elsewhere.
        let room = |h: &[f64], j: usize| {
            let k = (j + n + half - i) % n;
            if k <= 2 * half {
                y + contour[k] - h[j]
            } else {
                f64::INFINITY
            }
        };
        let rear = (i + n - half - 1) % n;
        let steep = |h: &[f64], a: usize| (h[(a + 1) % n] - h[a]).abs() - max_drop > tol;
        let (queue, queued) = (&mut self.queue, &mut self.queued);
        for j in [(rear + n - 1) % n, rear] {
            if steep(h, j) {
                queue.push(j);
                queued[j] = true;
            }
        }
        let mut moves = 0usize;
        while let Some(a) = queue.pop() {
            queued[a] = false;
            let b = (a + 1) % n;
            let d = h[b] - h[a];
            let excess = d.abs() - max_drop;
            if excess <= tol {
                continue;
            }
            let (high, low) = if d > 0.0 { (b, a) } else { (a, b) };
            // A pair against the rim moves what room there is; a move
            // below the tolerance would only chase rounding (the room
            // left after filling it is a few ulps, never exactly 0).
            let shift = (0.5 * excess).min(room(h, low));
            if shift <= tol {
                continue;
            }
            h[high] -= shift;
            h[low] += shift;
            moves += 1;
            for k in [(a + n - 1) % n, b] {
                if !queued[k] && steep(h, k) {
                    queued[k] = true;
                    queue.push(k);
                }
            }
            // A budget of moves per step, so that a big avalanche (the
            // crater of a hard landing) costs no more than the step's
            // other work. Pairwise halving spreads a wall of height `H`
            // in about `(H / max_drop)^2` moves; what the budget leaves is
            // steeper than repose until the wheel comes back (carried
            // over to the next steps instead, it made a run at the paper's
            // speed twice as slow and no smoother). At `2 half` the moves
            // were 60 % of a run at the paper's speed.
            if moves >= half / 2 {
                while let Some(k) = queue.pop() {
                    queued[k] = false;
                }
                break;
            }
        }
    }

    /// The paper: the flux "will also depend on the slope angle and should
    /// diverge as the surface angle approaches the angle of repose". Sand
    /// pushed down a slope steepening towards repose (`slope -> -tan
    /// theta` ahead of the wheel) flows ever more easily; up a slope, less.
    /// `f = 1 / (1 + slope / tan theta)`, capped so that `c f <= 1`.
    fn slope_factor(&self, slope: f64) -> f64 {
        let d = 1.0 + slope / self.tan_repose;
        if d * self.max_slope_factor <= 1.0 {
            self.max_slope_factor
        } else {
            1.0 / d
        }
    }

    /// Vertical motion of the wheel over one step, in substeps
    /// (semi-implicit Euler). The plastic term acts while the wheel
    /// penetrates and, at rest in the bed, as a yield force up to its
    /// maximum: it stops the penetration if it can. Returns the mean force.
    #[inline(always)]
    fn vertical(&mut self, reach: f64, rise_m_s: f64) -> f64 {
        let p = &self.p;
        let h = self.dt / self.substeps as f64;
        let (m, g, rho, v) = (
            p.wheel_mass_kg,
            p.gravity_m_s2,
            p.bed_density_kg_m2,
            p.speed_m_s,
        );
        let mut total = 0.0;
        for _ in 0..self.substeps {
            let z = reach - self.y;
            let dynamic = p.force.dynamic_n(z, v, rho);
            let u_trial = self.u + (dynamic / m - g) * h;
            // Penetration rate if only gravity and the dynamic term acted.
            let z_rate = rise_m_s - u_trial;
            let plastic = if z > 0.0 && z_rate > 0.0 {
                let stop = m * z_rate / h;
                p.force.plastic_max_n(z, rho, g).min(stop)
            } else {
                0.0
            };
            self.u = u_trial + plastic / m * h;
            self.y += self.u * h;
            total += dynamic + plastic;
        }
        total / self.substeps as f64
    }
}

/// Relaxes every slope of a periodic profile to at most `max_drop` per
/// cell, moving half the excess of each pair from the high cell to the
/// low one (mass conserved), until no pair exceeds the bound by more than
/// a part in 10^3. Pairs are worked from a queue: a move can only upset
/// the two neighbouring pairs, which are queued in turn, so the cost is
/// the number of moves, not sweeps over the whole bed. Returns the moves.
pub fn relax_periodic(h: &mut [f64], max_drop: f64) -> usize {
    let n = h.len();
    let tol = max_drop * 1e-3;
    let excess = |h: &[f64], i: usize| (h[(i + 1) % n] - h[i]).abs() - max_drop;
    let mut queued = vec![false; n];
    let mut queue: Vec<usize> = (0..n).filter(|&i| excess(h, i) > tol).collect();
    for &i in &queue {
        queued[i] = true;
    }
    let mut moves = 0;
    while let Some(i) = queue.pop() {
        queued[i] = false;
        let j = (i + 1) % n;
        let d = h[j] - h[i];
        let e = d.abs() - max_drop;
        if e <= tol {
            continue;
        }
        let shift = 0.5 * e * d.signum();
        h[j] -= shift;
        h[i] += shift;
        moves += 1;
        for k in [(i + n - 1) % n, j] {
            if !queued[k] && excess(h, k) > tol {
                queued[k] = true;
                queue.push(k);
            }
        }
    }
    moves
}

/// [`relax_periodic`] with the pairs first queued from cell `start` on
/// (`start`, `start + 1`, ... around the bed), so that the result depends
/// only on the bed as seen from `start`: rolling the bed and `start`
/// together rolls the result, to the bit.
pub fn relax_periodic_from(h: &mut [f64], max_drop: f64, start: usize) -> usize {
    let n = h.len();
    h.rotate_left(start % n.max(1));
    let moves = relax_periodic(h, max_drop);
    h.rotate_right(start % n.max(1));
    moves
}

/// The plow: the wheel cannot leave the bed inside itself. After the
/// step's flux and relaxation, every cell of the footprint at or behind
/// the axle (`window[1..=half + 1]`, contour `contour[..=half]`) whose
/// sand stands above the wheel's contour `y + contour` is cut down to it,
/// and the sand cut is poured ahead of the wheel, from the front edge of
/// its contact on ([`pour`]; `window` runs `half / 2` cells past the
/// footprint for the heap's toe).
/// Returns the heights moved (their sum; times `dx`, the cross-section).
///
/// Why this rule: the axle is over the lowest point of the disk, and the
/// cells behind it are the ones the wheel is leaving. A rigid wheel
/// rolling forward sweeps out the region below its rim; the sand it meets
/// there cannot stay (the wheel is in it), cannot go sideways (the track
/// is 1D) and does not go backwards (the rim moves forward), so it goes
/// ahead, where the wheel pushes a bow of sand, as in the DEM. So the bed
/// the wheel leaves is its trace, at most its contour: at the axle, at
/// most the wheel's lowest point `y` (test
/// `the_wheel_never_ends_a_step_inside_the_bed_it_leaves`). Ahead of the
/// axle the bed may stand above the contour: that overlap is the
/// penetration `z` of the force law, the sand the wheel is pressing into
/// and has not yet displaced. The sand moved is conserved to rounding
/// (test `sand_is_moved_not_created`); for the flat-bottomed square the
/// rule cuts the rear half of its bottom.
#[inline(always)]
fn plow(window: &mut [f64], contour: &[f64], half: usize, y: f64, max_drop: f64) -> f64 {
    // Four running sums, so the additions do not wait on each other; the
    // order is fixed, so every run gives the same bits.
    let mut cut = [0.0_f64; 4];
    let rear = &mut window[1..=half + 1];
    let mut hs = rear.chunks_exact_mut(4);
    let mut cs = contour[..=half].chunks_exact(4);
    for (hc, cc) in (&mut hs).zip(&mut cs) {
        for lane in 0..4 {
            let e = (hc[lane] - (y + cc[lane])).max(0.0);
            hc[lane] -= e;
            cut[lane] += e;
        }
    }
    for (hv, cv) in hs.into_remainder().iter_mut().zip(cs.remainder()) {
        let e = (*hv - (y + cv)).max(0.0);
        *hv -= e;
        cut[0] += e;
    }
    let moved = (cut[0] + cut[1]) + (cut[2] + cut[3]);
    if moved > 0.0 {
        // The front edge of the contact: the first cell ahead of the axle
        // whose sand is at or below the rim (the end of the footprint if
        // none is).
        let edge = (half + 2..=2 * half + 1)
            .find(|&k| window[k] <= y + contour[k - 1])
            .unwrap_or(2 * half + 2);
        pour(&mut window[edge..], moved, max_drop);
    }
    moved
}

/// Pours the heights `amount` (a sum of heights: a cross-section over
/// `dx`) onto `cells` as a heap at the angle of repose whose top is
/// `cells[0]`: the new surface is `max(h_j, T - j max_drop)`, with the
/// top `T` such that the heap holds exactly `amount`. The sand the plow
/// cuts behind the wheel's lowest point is pushed out in front of the
/// wheel, where the rim leaves the bed, and runs down the bow it pushes
/// at the angle of repose (poured on the rim's own contact the top would
/// jump under the wheel by the whole cut, a kick of metres per second
/// to the wheel every step); a heap
/// at the angle of repose needs no further relaxation, so the bow the
/// wheel carries forward is re-poured one cell on every step instead of
/// relaxed pair by pair.
///
/// `T` solves `f(T) = sum_j max(0, T - a_j) = amount`, `a_j = h_j + j
/// max_drop`: `f` is convex, piecewise linear and increasing, so Newton's
/// method from above (from `T = a_0 + amount`, where `f >= amount`) falls
/// monotonically onto the root and stops on its linear piece (two or
/// three rounds: the bow's face cells share one `a_j`). A heap longer
/// than `cells` is cut at their end (its volume is still `amount`).
/// Whatever rounding leaves over goes to the top cell: the sand poured is
/// exactly the sand cut, to rounding.
#[inline(always)]
fn pour(cells: &mut [f64], amount: f64, max_drop: f64) {
    let len = cells.len();
    if len == 0 {
        return;
    }
    let heap = |top: f64, cells: &[f64]| {
        // sum_j max(0, top - a_j) and the number of terms > 0, in four
        // lanes without branches (the compiler vectorises it).
        let (mut f, mut m) = ([0.0_f64; 4], [0.0_f64; 4]);
        let mut chunks = cells.chunks_exact(4);
        let mut j = 0.0;
        for c in &mut chunks {
            for lane in 0..4 {
                let d = top - (c[lane] + (j + lane as f64) * max_drop);
                f[lane] += d.max(0.0);
                m[lane] += f64::from(u8::from(d > 0.0));
            }
            j += 4.0;
        }
        for (lane, h) in chunks.remainder().iter().enumerate() {
            let d = top - (h + (j + lane as f64) * max_drop);
            f[0] += d.max(0.0);
            m[0] += f64::from(u8::from(d > 0.0));
        }
        ((f[0] + f[1]) + (f[2] + f[3]), (m[0] + m[1]) + (m[2] + m[3]))
    };
    let mut top = cells[0] + amount;
    for _ in 0..64 {
        let (f, m) = heap(top, cells);
        let step = (f - amount) / m;
        // On the root's piece (or no cell below the top: m = 0) Newton
        // has nothing left to take.
        if step.is_nan() || step <= f64::EPSILON * top.abs().max(max_drop) {
            break;
        }
        top -= step;
    }
    let mut added = 0.0;
    for (j, h) in cells.iter_mut().enumerate() {
        let d = (top - (*h + j as f64 * max_drop)).max(0.0);
        *h += d;
        added += d;
    }
    cells[0] += amount - added;
}

/// `out[k] = h[(first + k) % n]`, in at most two copies.
#[inline(always)]
fn gather(h: &[f64], first: usize, out: &mut [f64]) {
    let tail = (h.len() - first).min(out.len());
    out[..tail].copy_from_slice(&h[first..first + tail]);
    let rest = out.len() - tail;
    out[tail..].copy_from_slice(&h[..rest]);
}

/// `h[(first + k) % n] = values[k]`, in at most two copies.
#[inline(always)]
fn scatter(h: &mut [f64], first: usize, values: &[f64]) {
    let tail = (h.len() - first).min(values.len());
    h[first..first + tail].copy_from_slice(&values[..tail]);
    let rest = values.len() - tail;
    h[..rest].copy_from_slice(&values[tail..]);
}

/// One forward sweep of the same relaxation on an open stretch.
fn relax_open(h: &mut [f64], max_drop: f64) {
    for i in 0..h.len().saturating_sub(1) {
        let d = h[i + 1] - h[i];
        let excess = d.abs() - max_drop;
        if excess > 0.0 {
            let e = 0.5 * excess * d.signum();
            h[i + 1] -= e;
            h[i] += e;
        }
    }
}

/// The pair `(left, right)` of one sweep of [`relax_open`]: the two
/// heights after it. `copysign` gives the same number as the
/// multiplication by `signum` (the half-excess is positive and finite)
/// without a multiply on the sweep's serial chain.
#[inline(always)]
fn relax_pair(left: f64, right: f64, max_drop: f64) -> (f64, f64) {
    let d = right - left;
    let excess = d.abs() - max_drop;
    if excess > 0.0 {
        let e = (0.5 * excess).copysign(d);
        (left + e, right - e)
    } else {
        (left, right)
    }
}

/// `relax_open` twice, with the same result (the same operations on the
/// same values), in less time:
/// - pairs before the first steep one are left alone by the first sweep
///   and, but for the pair just before it, by the second;
/// - the second sweep's pair `(j - 1, j)` needs cell `j` only once the
///   first sweep is done with it, after its pair `(j, j + 1)`: so the two
///   sweeps run one pair apart in one loop, two serial chains the
///   processor overlaps instead of one after the other (the sweeps were
///   a quarter of a step);
/// - the cell each chain carries to its next pair stays in a register
///   (`c1`, `c2`) instead of going through memory, and each cell is
///   stored once, when both sweeps are done with it.
#[inline(always)]
fn relax_open_twice(h: &mut [f64], max_drop: f64) {
    let pairs = h.len().saturating_sub(1);
    let Some(first) = h
        .windows(2)
        .position(|p| (p[1] - p[0]).abs() - max_drop > 0.0)
    else {
        return;
    };
    // c1: the left cell of the first sweep's next pair; c2: the second's.
    let mut c1 = h[first];
    let mut c2 = h[first.saturating_sub(1)];
    for j in first..pairs {
        let (done_by_first, next) = relax_pair(c1, h[j + 1], max_drop);
        c1 = next;
        if j == 0 {
            c2 = done_by_first;
        } else {
            let (left, right) = relax_pair(c2, done_by_first, max_drop);
            h[j - 1] = left;
            c2 = right;
        }
    }
    let (left, right) = relax_pair(c2, c1, max_drop);
    h[pairs - 1] = left;
    h[pairs] = right;
}

/// `max_k (h[k] - contour[k])`: the height the wheel's lowest point would
/// have when just touching the bed. Four running maxima instead of one, so
/// the comparisons do not wait on each other (the serial chain was a sixth
/// of a run); a maximum does not depend on the order it is taken in.
fn contact_reach(h: &[f64], contour: &[f64]) -> f64 {
    let mut best = [f64::NEG_INFINITY; 4];
    let mut hs = h[..contour.len()].chunks_exact(4);
    let mut cs = contour.chunks_exact(4);
    for (hc, cc) in (&mut hs).zip(&mut cs) {
        for lane in 0..4 {
            best[lane] = best[lane].max(hc[lane] - cc[lane]);
        }
    }
    for (hv, cv) in hs.remainder().iter().zip(cs.remainder()) {
        best[0] = best[0].max(hv - cv);
    }
    best[0].max(best[1]).max(best[2].max(best[3]))
}

/// `max_k v[k]` in four running maxima, as [`contact_reach`].
#[inline(always)]
fn max4(v: &[f64]) -> f64 {
    let mut best = [f64::NEG_INFINITY; 4];
    let mut chunks = v.chunks_exact(4);
    for c in &mut chunks {
        for lane in 0..4 {
            best[lane] = best[lane].max(c[lane]);
        }
    }
    for x in chunks.remainder() {
        best[0] = best[0].max(*x);
    }
    best[0].max(best[1]).max(best[2].max(best[3]))
}
