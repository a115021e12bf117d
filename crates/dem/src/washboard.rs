//! Washboard scenes: a wheel driven at constant horizontal speed along a
//! settled periodic bed, pass after pass.
//!
//! The wheel is a big body (a disk, by default 12.5 mean grain diameters
//! across with 1/5 of the grains' 2D density) with an imposed horizontal
//! velocity, free vertically and in rotation. It starts at `x = 0`, just
//! above the highest grain under it, rolling (`omega = -v / R`). The
//! other shape is the paper's non-rotating square ([`WheelShape::Square`]):
//! sides along x and z, angular velocity held at zero, free vertically,
//! started at rest in rotation with its bottom face just above the bed. Pass `k`
//! is the interval of steps `[b(k), b(k+1))` with `b(k) = round(k T / dt)`
//! and `T = L / v`: one traversal of the periodic box, the simulation's
//! rotation. Pass boundaries are step numbers, so a run resumed from a
//! checkpoint written at a boundary cuts its passes exactly where an
//! uninterrupted run does.
//!
//! Each pass yields the wheel track (samples at fixed step numbers within
//! the pass: time since the pass began, wheel x, height of its lowest
//! point, whether it touches a grain, and the force the bed exerts on it)
//! and the surface profile on the even grid `x_i = i L / n` (surface
//! definition: [`Profile`]), taken as [`ProfileTiming`] says: by default
//! each point half a box behind the wheel, as the rig's laser sees the bed.

use std::time::Instant;

use crate::error::DemError;
use crate::observe::Profile;
use crate::sim::{DemParams, GrainInit, Simulation};
use crate::state::State;

/// Shape of the wheel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WheelShape {
    /// A disk of diameter `diameter_m`, free to rotate (default).
    #[default]
    Disk,
    /// A square of side `diameter_m` with sides along x and z that never
    /// rotates (the paper's non-rotating square "wheel"). The side equals
    /// the disk's diameter so that both present the same height and length
    /// to the bed, as the reduced model's square does (a flat bottom one
    /// diameter long); the paper gives no size. With the same 2D density it
    /// is `4 / pi` = 1.27 times heavier than the disk.
    Square,
}

mod depth;
pub use depth::{ForceWindow, WheelVertical};

/// The wheel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelParams {
    /// Diameter of a disk, side of a square (m).
    pub diameter_m: f64,
    /// Mass (kg).
    pub mass_kg: f64,
    /// Imposed horizontal speed (m/s), in the +x direction; must be > 0.
    pub speed_m_s: f64,
    /// Default [`WheelShape::Disk`].
    pub shape: WheelShape,
}

impl WheelParams {
    /// A wheel sized against a grain population: `diameter_ratio` times the
    /// mean diameter `grain_diameter_m`, with `density_ratio` times the
    /// areal density `areal_density_kg_m2` (the paper's: 12.5 and 0.2).
    pub fn relative(
        grain_diameter_m: f64,
        areal_density_kg_m2: f64,
        diameter_ratio: f64,
        density_ratio: f64,
        speed_m_s: f64,
    ) -> WheelParams {
        let d = diameter_ratio * grain_diameter_m;
        WheelParams {
            diameter_m: d,
            mass_kg: density_ratio * areal_density_kg_m2 * std::f64::consts::PI * 0.25 * d * d,
            speed_m_s,
            shape: WheelShape::Disk,
        }
    }

    /// The same wheel with another shape, of the same size (`diameter_m`
    /// is a square's side) and the same 2D density: the mass follows the
    /// area (`pi d^2 / 4` for a disk, `d^2` for a square).
    pub fn with_shape(self, shape: WheelShape) -> WheelParams {
        let area = |s: WheelShape| match s {
            WheelShape::Disk => std::f64::consts::PI * 0.25,
            WheelShape::Square => 1.0,
        };
        WheelParams {
            mass_kg: self.mass_kg * area(shape) / area(self.shape),
            shape,
            ..self
        }
    }
}

/// When a pass's surface profile is taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ProfileTiming {
    /// Each point `x` is taken when the wheel is half a box ahead of it
    /// (at `x + L/2`), the bed that far from the wheel at rest again. This
    /// is how the rig sees its bed: the laser is fixed in the lab frame at
    /// a fixed angle from the wheel's arm, so it reads every point of the
    /// track the same time after the wheel went over it. The profile is
    /// assembled from [`PassOptions::profile_strips`] strips, each from the
    /// surface at the middle of its own stretch of the pass; the wheel has
    /// gone over the points in `[0, L/2)` once more than those in
    /// `[L/2, L)`, as the points a rig's laser reads late in a rotation
    /// have been passed once more than those it read early. Default.
    #[default]
    BehindWheel,
    /// The whole profile at the end of the pass, the wheel at `x = 0`:
    /// its footprint, the heap a square pushes and the grains in flight
    /// around it (left out of the surface, so a hole) are in the profile.
    PassEnd,
}

/// What each pass records.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PassOptions {
    /// Wheel-track samples per pass (at evenly spaced step numbers, the
    /// first at the start of the pass). Default 1000.
    pub samples_per_pass: usize,
    /// Points of the surface profile on the grid `x_i = i L / n`.
    /// Default 1024.
    pub profile_points: usize,
    /// When the profile is taken. Default [`ProfileTiming::BehindWheel`].
    pub profile_timing: ProfileTiming,
    /// Strips the behind-the-wheel profile is assembled from (each costs
    /// one surface computation, O(grains)). Default 64: each strip is
    /// then taken within `L/128` of wheel travel of its nominal time, a
    /// small fraction of a pass.
    pub profile_strips: usize,
}

impl Default for PassOptions {
    fn default() -> Self {
        PassOptions {
            samples_per_pass: 1000,
            profile_points: 1024,
            profile_timing: ProfileTiming::default(),
            profile_strips: 64,
        }
    }
}

/// One sample of the wheel track.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelSample {
    /// Time since the pass began (s).
    pub t_s: f64,
    /// Wheel centre x (m), in `[0, L)`.
    pub x_m: f64,
    /// Height of the wheel's lowest point (m).
    pub z_m: f64,
    /// The wheel touches a grain (or a wall).
    pub in_contact: bool,
    /// Horizontal force of the bed on the wheel (N; its weight excluded).
    pub fx_n: f64,
    /// Vertical force of the bed on the wheel (N; its weight excluded).
    pub fz_n: f64,
}

/// One pass of the wheel.
#[derive(Debug, Clone, PartialEq)]
pub struct Pass {
    /// Pass number, from 0.
    pub index: u32,
    /// Simulated time at the start of the pass (s).
    pub start_t_s: f64,
    /// Simulated duration (s), `(b(k+1) - b(k)) dt`.
    pub duration_s: f64,
    /// Wheel speed (m/s).
    pub speed_m_s: f64,
    /// Surface profile of the pass (when taken: [`PassOptions::profile_timing`]).
    pub profile: Profile,
    /// The wheel along the pass.
    pub track: Vec<WheelSample>,
    /// Wall-clock time the pass took (s).
    pub wall_s: f64,
}

/// A washboard run: the simulation with its wheel.
#[derive(Debug)]
pub struct Washboard {
    sim: Simulation,
    wheel: u32,
    speed: f64,
    steps_per_pass: f64,
}

impl Washboard {
    /// Puts a wheel on a settled bed (its bodies keep their ids; the wheel
    /// gets the next id) and builds the run with `params` (which may differ
    /// from the bed's, e.g. to switch the active zone on). The clock starts
    /// at zero.
    pub fn new(
        bed: &Simulation,
        params: &DemParams,
        wheel: &WheelParams,
    ) -> Result<Washboard, DemError> {
        if !(wheel.speed_m_s > 0.0 && wheel.speed_m_s.is_finite()) {
            return Err(DemError::InvalidParameter {
                name: "speed_m_s",
                value: wheel.speed_m_s,
                reason: "the wheel speed must be positive and finite",
            });
        }
        for (name, v) in [("diameter_m", wheel.diameter_m), ("mass_kg", wheel.mass_kg)] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(DemError::InvalidParameter {
                    name,
                    value: v,
                    reason: "must be positive and finite",
                });
            }
        }
        let r = 0.5 * wheel.diameter_m;
        let l = params.sim.length_m;
        let mut grains = bed.to_grain_inits();
        // Highest grain top under the wheel's footprint |x| < R.
        let d = params.grain.diameter_m;
        let prof = settled_surface(bed, params);
        let top = prof
            .x_m
            .iter()
            .zip(&prof.height_m)
            .filter(|(x, _)| x.min(l - *x) < r)
            .map(|(_, h)| *h)
            .fold(f64::NEG_INFINITY, f64::max);
        let top = if top.is_finite() { top } else { 0.0 };
        grains.push(match wheel.shape {
            WheelShape::Disk => GrainInit {
                x_m: 0.0,
                y_m: top + r + 0.05 * d,
                radius_m: r,
                vx_m_s: wheel.speed_m_s,
                vy_m_s: 0.0,
                omega_rad_s: -wheel.speed_m_s / r,
                mass_kg: Some(wheel.mass_kg),
                fixed: false,
                square_side_m: None,
            },
            // Half the side is r; the footprint |x| < r is the same.
            WheelShape::Square => GrainInit {
                vx_m_s: wheel.speed_m_s,
                ..GrainInit::square(0.0, top + r + 0.05 * d, wheel.diameter_m, wheel.mass_kg)
            },
        });
        let id = (grains.len() - 1) as u32;
        let mut sim = Simulation::new(&grains, params)?;
        if sim.big_bodies() == 0 {
            return Err(DemError::InvalidParameter {
                name: "diameter_m",
                value: wheel.diameter_m,
                reason: "the wheel must be larger than big_body_radius_factor grain radii",
            });
        }
        sim.set_imposed_vx(id, Some(wheel.speed_m_s))?;
        sim.reset_clock();
        Ok(Washboard::around(sim, id, wheel.speed_m_s))
    }

    /// Continues a run from a checkpoint written at a pass boundary (or
    /// anywhere: the current pass is then finished from where it stopped).
    /// The wheel is the body with an imposed horizontal velocity.
    pub fn from_state(state: &State, params: &DemParams) -> Result<Washboard, DemError> {
        let mut wheels = state
            .imposed_vx_m_s
            .iter()
            .zip(&state.id)
            .filter_map(|(v, &id)| v.map(|v| (id, v)));
        let Some((id, v)) = wheels.next() else {
            return Err(DemError::Checkpoint {
                path: "<state>".into(),
                reason: "no body has an imposed velocity: not a washboard run".into(),
            });
        };
        if !(v > 0.0 && v.is_finite()) {
            return Err(DemError::Checkpoint {
                path: "<state>".into(),
                reason: format!("wheel speed {v} m/s is not positive"),
            });
        }
        let sim = Simulation::from_state(state, params)?;
        Ok(Washboard::around(sim, id, v))
    }

    fn around(sim: Simulation, wheel: u32, speed: f64) -> Washboard {
        let steps_per_pass = sim.params().sim.length_m / speed / sim.dt_s();
        Washboard {
            sim,
            wheel,
            speed,
            steps_per_pass,
        }
    }

    /// The simulation.
    pub fn sim(&self) -> &Simulation {
        &self.sim
    }

    /// Advances `steps` steps without recording (benchmarks; a later
    /// [`Washboard::run_pass`] finishes the pass it lands in).
    pub fn advance(&mut self, steps: u64) -> Result<(), DemError> {
        self.sim.run_steps(steps)
    }

    /// The wheel's id.
    pub fn wheel_id(&self) -> u32 {
        self.wheel
    }

    /// Wheel speed (m/s).
    pub fn speed_m_s(&self) -> f64 {
        self.speed
    }

    /// First step of pass `k`.
    pub fn pass_start_step(&self, k: u32) -> u64 {
        (k as f64 * self.steps_per_pass).round() as u64
    }

    /// Steps in one pass (mean; passes differ by at most one step).
    pub fn steps_per_pass(&self) -> f64 {
        self.steps_per_pass
    }

    /// Passes completed: the largest `k` with `b(k) <= step`.
    pub fn passes_done(&self) -> u32 {
        let s = self.sim.steps();
        let mut k = (s as f64 / self.steps_per_pass).floor().max(0.0) as u32;
        while self.pass_start_step(k + 1) <= s {
            k += 1;
        }
        while k > 0 && self.pass_start_step(k) > s {
            k -= 1;
        }
        k
    }

    /// One wheel-track sample now; `t0` is the pass's start time.
    fn sample(&self, t0: f64) -> Result<WheelSample, DemError> {
        let w = self.sim.grain(self.wheel)?;
        let f = self.sim.body_force(self.wheel)?;
        let g = self.sim.params().sim.gravity_m_s2;
        Ok(WheelSample {
            t_s: self.sim.time_s() - t0,
            x_m: w.x_m,
            z_m: self.sim.bottom_m(self.wheel)?,
            in_contact: self.sim.touching(self.wheel)?,
            fx_n: f[0] - w.mass_kg * g[0],
            fz_n: f[1] - w.mass_kg * g[1],
        })
    }

    /// Takes, from the surface now, the profile points half a box behind
    /// the wheel, within half a strip (`L / (2 strips)`) of it.
    fn take_strip(&self, heights: &mut [Option<f64>], strips: u64) -> Result<(), DemError> {
        let l = self.sim.params().sim.length_m;
        let behind_m = self.sim.grain(self.wheel)?.x_m - 0.5 * l;
        let half_strip_m = 0.5 * l / strips as f64;
        let now = self.sim.surface_profile_grid(heights.len());
        for ((h, &x), &z) in heights.iter_mut().zip(&now.x_m).zip(&now.height_m) {
            // Distance from the point to half a box behind the wheel, on
            // the ring; the first strip to reach a point keeps it.
            let d = (x - behind_m).rem_euclid(l);
            if h.is_none() && d.min(l - d) <= half_strip_m {
                *h = Some(z);
            }
        }
        Ok(())
    }

    /// Runs the current pass to its end; `progress` gets the fraction of
    /// the pass done after every sample.
    pub fn run_pass(
        &mut self,
        opts: &PassOptions,
        progress: &mut dyn FnMut(f64),
    ) -> Result<Pass, DemError> {
        let wall = Instant::now();
        let k = self.passes_done();
        let (b0, b1) = (self.pass_start_step(k), self.pass_start_step(k + 1));
        let dt = self.sim.dt_s();
        let t0 = self.sim.time_s() - (self.sim.steps() - b0) as f64 * dt;
        let span = b1 - b0;
        let samples = opts.samples_per_pass.max(1) as u64;
        let strips = match opts.profile_timing {
            ProfileTiming::BehindWheel => opts.profile_strips.max(1) as u64,
            ProfileTiming::PassEnd => 0,
        };
        let mut track = Vec::with_capacity(samples as usize);
        let mut strip_heights: Vec<Option<f64>> = vec![None; opts.profile_points.max(1)];
        let (mut next_sample, mut next_strip) = (0u64, 0u64);
        loop {
            // Track samples at `i span / samples`, strips at their middles,
            // `(j + 1/2) span / strips`, in step order.
            let sample_at = (next_sample < samples).then(|| b0 + next_sample * span / samples);
            let strip_at =
                (next_strip < strips).then(|| b0 + (2 * next_strip + 1) * span / (2 * strips));
            let Some(target) = [sample_at, strip_at].into_iter().flatten().min() else {
                break;
            };
            let now = self.sim.steps();
            // A run resumed inside a pass skips what came before its step.
            let reached = target >= now;
            if reached {
                self.sim.run_steps(target - now)?;
            }
            if sample_at == Some(target) {
                if reached {
                    track.push(self.sample(t0)?);
                    progress((target - b0) as f64 / span as f64);
                }
                next_sample += 1;
            }
            if strip_at == Some(target) {
                if reached {
                    self.take_strip(&mut strip_heights, strips)?;
                }
                next_strip += 1;
            }
        }
        let now = self.sim.steps();
        self.sim.run_steps(b1 - now)?;
        progress(1.0);
        // Points no strip covered (a pass resumed in its middle) are taken
        // now, at the end of the pass.
        let mut profile = self.sim.surface_profile_grid(opts.profile_points);
        for (h, s) in profile.height_m.iter_mut().zip(&strip_heights) {
            if let Some(s) = s {
                *h = *s;
            }
        }
        Ok(Pass {
            index: k,
            start_t_s: t0,
            duration_s: span as f64 * dt,
            speed_m_s: self.speed,
            profile,
            track,
            wall_s: wall.elapsed().as_secs_f64(),
        })
    }
}

/// The settled bed's surface on a grid of a quarter grain diameter: what
/// a wheel is placed on (on its highest point under the footprint when
/// free, below its mean when held at a depth).
fn settled_surface(bed: &Simulation, params: &DemParams) -> Profile {
    let n = ((params.sim.length_m / (0.25 * params.grain.diameter_m)).round() as usize).max(4);
    bed.surface_profile_grid(n)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::{ActiveZoneParams, BedParams, make_bed};

    fn small_bed(length_d: f64) -> (Simulation, DemParams) {
        let mut p = DemParams::default();
        p.sim.length_m = length_d * p.grain.diameter_m;
        let bed = BedParams {
            thickness_diameters: 4.0,
            seed: 3,
            ..BedParams::default()
        };
        let (sim, _) = make_bed(&bed, &p).unwrap();
        (sim, p)
    }

    fn wheel(p: &DemParams) -> WheelParams {
        WheelParams::relative(
            p.grain.diameter_m,
            p.grain.areal_density_kg_m2,
            12.5,
            0.2,
            1.0,
        )
    }

    #[test]
    fn a_pass_is_one_traversal_and_the_wheel_rides_on_the_bed() {
        let (bed, p) = small_bed(40.0);
        let mut wb = Washboard::new(&bed, &p, &wheel(&p)).unwrap();
        let opts = PassOptions {
            samples_per_pass: 50,
            profile_points: 64,
            ..PassOptions::default()
        };
        let mut last = 0.0;
        let pass = wb.run_pass(&opts, &mut |f| last = f).unwrap();
        assert_eq!(pass.index, 0);
        assert_eq!(last, 1.0);
        assert_eq!(wb.passes_done(), 1);
        let l = p.sim.length_m;
        assert!((pass.duration_s - l / 1.0).abs() < 2.0 * wb.sim().dt_s());
        assert_eq!(pass.track.len(), 50);
        // x grows at v (mod L) along the pass.
        for s in &pass.track {
            let expect = (s.t_s * 1.0).rem_euclid(l);
            let d = (s.x_m - expect).abs();
            assert!(d.min(l - d) < 1e-9, "x {} at t {}", s.x_m, s.t_s);
        }
        // The light wheel (1/5 of the grain density) hops along the bed:
        // it touches it now and then, and its lowest point stays within a
        // few diameters of the bed surface (neither sinking nor flying off).
        assert!(pass.track.iter().filter(|s| s.in_contact).count() >= 3);
        let bed_top = pass.profile.mean_m();
        for s in &pass.track[10..] {
            assert!(
                (s.z_m - bed_top).abs() < 3.0 * p.grain.diameter_m,
                "wheel bottom {} vs bed {bed_top}",
                s.z_m
            );
        }
        // No contact, no bed force.
        assert!(
            pass.track
                .iter()
                .filter(|s| !s.in_contact)
                .all(|s| s.fz_n == 0.0 && s.fx_n == 0.0)
        );
        let pr = &pass.profile;
        assert_eq!(pr.x_m.len(), 64);
        assert_eq!(pr.x_m[0], 0.0);
        assert!((pr.x_m[1] - l / 64.0).abs() < 1e-15);
        let bare = pr.height_m.iter().filter(|&&h| h <= 0.0).count();
        let hi = pr.height_m.iter().copied().fold(0.0, f64::max);
        // The wheel may dig a rut down to the floor of this thin bed: how
        // many of the 64 points it bares is chaotic (0 to 9 over runs that
        // differ only by rounding, e.g. dt changed by 1e-7 or a re-sort of
        // the grains), so a few bare points are allowed; none above the
        // settled 4 d bed plus a heap.
        assert!(bare <= 16 && hi < 0.06, "{bare} bare points, top {hi}");
    }

    #[test]
    fn resume_at_a_pass_boundary_is_bit_identical() {
        let (bed, mut p) = small_bed(40.0);
        p.sim.active_zone = Some(ActiveZoneParams {
            half_width_diameters: 10.0,
            ..ActiveZoneParams::default()
        });
        let opts = PassOptions {
            samples_per_pass: 10,
            profile_points: 32,
            ..PassOptions::default()
        };
        let mut a = Washboard::new(&bed, &p, &wheel(&p)).unwrap();
        a.run_pass(&opts, &mut |_| {}).unwrap();
        let st = State::decode(&{
            let mut b = Vec::new();
            a.sim().state().encode(&mut b);
            b
        })
        .unwrap();
        let pa = a.run_pass(&opts, &mut |_| {}).unwrap();
        let mut b = Washboard::from_state(&st, &p).unwrap();
        assert_eq!(b.passes_done(), 1);
        let pb = b.run_pass(&opts, &mut |_| {}).unwrap();
        assert_eq!(pa.index, 1);
        assert_eq!(pa.profile, pb.profile);
        assert_eq!(pa.track, pb.track);
        assert_eq!(a.sim().state(), b.sim().state());
        assert!(a.sim().frozen_count() > 0, "the active zone froze nothing");
    }

    #[test]
    fn behind_wheel_profile_is_taken_half_a_box_behind_and_leaves_the_run_unchanged() {
        let (bed, p) = small_bed(40.0);
        let at = |timing| PassOptions {
            samples_per_pass: 20,
            profile_points: 80,
            profile_timing: timing,
            profile_strips: 17,
        };
        let mut a = Washboard::new(&bed, &p, &wheel(&p)).unwrap();
        let mut b = Washboard::new(&bed, &p, &wheel(&p)).unwrap();
        let pa = a
            .run_pass(&at(ProfileTiming::BehindWheel), &mut |_| {})
            .unwrap();
        let pb = b
            .run_pass(&at(ProfileTiming::PassEnd), &mut |_| {})
            .unwrap();
        // Taking the strips splits the steps differently; the run must not
        // notice.
        assert_eq!(pa.track, pb.track);
        assert_eq!(a.sim().state(), b.sim().state());
        assert_eq!(pa.profile.x_m, pb.profile.x_m);
        // Each point is the surface when the wheel was nearest half a box
        // ahead of it, at the middle of one of the strips: rebuilt here by
        // stepping a third run to every strip's middle.
        let mut c = Washboard::new(&bed, &p, &wheel(&p)).unwrap();
        let (span, strips) = (c.pass_start_step(1), 17u64);
        let l = p.sim.length_m;
        let mut seen = Vec::new();
        for j in 0..strips {
            c.advance((2 * j + 1) * span / (2 * strips) - c.sim().steps())
                .unwrap();
            let x = c.sim().grain(c.wheel_id()).unwrap().x_m;
            seen.push((x, c.sim().surface_profile_grid(80).height_m));
        }
        let ring = |d: f64| {
            let d = d.rem_euclid(l);
            d.min(l - d)
        };
        for (i, &x) in pa.profile.x_m.iter().enumerate() {
            let (_, nearest) = seen
                .iter()
                .min_by(|u, v| ring(x + 0.5 * l - u.0).total_cmp(&ring(x + 0.5 * l - v.0)))
                .unwrap();
            assert_eq!(pa.profile.height_m[i], nearest[i], "point {i} at x = {x}");
        }
        assert_ne!(pa.profile.height_m, pb.profile.height_m);
    }

    #[test]
    fn frozen_grains_stay_put_and_hold_up_the_active_ones() {
        let (bed, mut p) = small_bed(60.0);
        p.sim.active_zone = Some(ActiveZoneParams {
            half_width_diameters: 8.0,
            ..ActiveZoneParams::default()
        });
        let mut wb = Washboard::new(&bed, &p, &wheel(&p)).unwrap();
        // The first refresh of the active set is at step 0, after that
        // step's drift.
        wb.advance(200).unwrap();
        let before = wb.sim().to_grain_inits();
        wb.advance(20_000).unwrap();
        let after = wb.sim().to_grain_inits();
        let l = p.sim.length_m;
        let xw = wb.sim().grain(wb.wheel_id()).unwrap().x_m;
        let d = p.grain.diameter_m;
        let (mut far_still, mut near_moved) = (0, 0);
        for (a, b) in before.iter().zip(&after).take(before.len() - 1) {
            let dx = (a.x_m - xw).rem_euclid(l);
            let dist = dx.min(l - dx);
            // Behind the wheel's start (x = 0 .. -) and far ahead of it
            // (the wheel travelled about 20 d): never in the window.
            let far = (a.x_m - 0.0).rem_euclid(l) > 0.5 * l && dist > 20.0 * d;
            if far && a.x_m == b.x_m && a.y_m == b.y_m {
                far_still += 1;
            }
            if dist < 4.0 * d && (a.x_m != b.x_m || a.y_m != b.y_m) {
                near_moved += 1;
            }
        }
        assert!(far_still > 50, "{far_still} far grains frozen in place");
        assert!(near_moved > 10, "{near_moved} grains near the wheel moved");
        // Frozen grains are obstacles: nothing sank into them.
        let mut worst: f64 = 0.0;
        for c in wb.sim().contacts() {
            worst = worst.max(c.overlap_m / d);
        }
        assert!(worst < 0.05, "largest overlap {worst} d");
    }
}
